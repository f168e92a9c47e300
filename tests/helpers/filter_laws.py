"""Random filter laws (hypothesis) for the filter-law and convergence tests."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
from hypothesis import strategies as st


def stable_filter(draw: Any, order: int) -> tuple[list[float], list[float]]:
    """A random stable, proper filter of the given order (poles inside radius 0.9)."""
    poles = [draw(st.floats(-0.9, 0.9)) for _ in range(order)]
    den = list(np.poly(poles)) if order else [1.0]
    num = [draw(st.floats(-1.0, 1.0)) for _ in range(draw(st.integers(1, order + 1)))]
    return num, den


@st.composite
def filter_laws(draw: Any, n: int, s2: float) -> Any:
    """Any filter law for a horizon of n samples on a model with ‖G‖² = s2."""
    q = draw(st.one_of(st.none(), st.builds(lambda p: ([1.0 - p], [1.0, -p]), st.floats(0.0, 0.9))))
    q_zero_phase = draw(st.sampled_from([True, False, "forward-backward", "backward-forward"]))
    kind = draw(st.sampled_from(["filter", "pd", "inverse", "gradient"]))
    if kind == "filter":
        lead = draw(st.integers(0, min(2, n - 1)))
        return poilc_rs.FilteredILC(
            stable_filter(draw, draw(st.integers(0, 2))), q, lead=lead, q_zero_phase=q_zero_phase
        )
    if kind == "pd":
        return poilc_rs.FilteredILC.pd_type(
            draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), Q=q, q_zero_phase=q_zero_phase
        )
    if kind == "inverse":
        return poilc_rs.InverseModelILC(draw(st.floats(0.1, 1.9)), q, q_zero_phase=q_zero_phase)
    return poilc_rs.GradientILC(draw(st.floats(0.1, 1.9)) / s2, q, q_zero_phase=q_zero_phase)


def inverse_radius(plant: poilc_rs.StateSpace) -> float:
    """ρ(A − B C A^l / g_l): the zeros of z^l G(z), whose modulus decides the inverse law."""
    A, B, C, D = plant.A, plant.B, plant.C, plant.D
    if D[0, 0] != 0.0:
        c_l, g_l = C, D[0, 0]
    else:
        g = [(C @ np.linalg.matrix_power(A, k) @ B).item() for k in range(A.shape[0])]
        l = 1 + next(k for k, v in enumerate(g) if v != 0.0)
        c_l, g_l = C @ np.linalg.matrix_power(A, l), g[l - 1]
    return float(np.max(np.abs(np.linalg.eigvals(A - B @ c_l / g_l))))


__all__ = ["filter_laws", "inverse_radius", "stable_filter"]
