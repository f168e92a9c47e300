"""ConstrainedILC against its dense NumPy reference QP: one run of each and the comparison of
their histories (the single-input and the multi-input multi-output tests share it)."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
from poilc_rs import reference

__all__ = ["HISTORY_RTOL", "reference_system", "run_beside_the_dense_qp"]

#: Relative agreement of the constrained law's history with the dense reference QP (issue 16):
#: the Rust QP and the dense one agree to about 1e-9 per update (rust/constrained/mod.rs), and a
#: few updates keep the histories well inside this.
HISTORY_RTOL = 1e-6


def reference_system(system: poilc_rs.StateSpace) -> reference.StateSpace:
    """The NumPy reference's twin of a plant."""
    return reference.StateSpace(system.A, system.B, system.C, system.D)


def run_beside_the_dense_qp(plant: poilc_rs.StateSpace, r: Any, law: Any, trials: int) -> Any | None:
    """Runs ``law`` in Rust and in the reference (outputs recorded) and asserts they agree: the
    same stop reason; when infeasible, the input left at zero and the limits named (returns
    None); otherwise error norms, costs and the final input within :data:`HISTORY_RTOL`.
    Returns the Rust history."""
    fast = poilc_rs.run_trials(plant, r, law, trials, record_outputs=True)
    dense = reference.run_trials(reference_system(plant), r, law, trials, record_outputs=True)
    assert fast.stop_reason == dense.stop_reason, fast.message
    if fast.stop_reason == "infeasible":
        assert not np.any(fast.final_input)
        assert fast.message and "cannot all be met" in fast.message
        return None
    assert fast.stop_reason in ("trials", "zero_error")
    np.testing.assert_allclose(fast.error_norm, dense.error_norm, rtol=HISTORY_RTOL, atol=0)
    assert fast.cost is not None and dense.cost is not None
    np.testing.assert_allclose(fast.cost, dense.cost, rtol=HISTORY_RTOL, atol=1e-12 * fast.error_norm[0] ** 2)
    scale = max(float(np.max(np.abs(dense.final_input))), 1e-12)
    assert np.max(np.abs(fast.final_input - dense.final_input)) <= HISTORY_RTOL * scale
    return fast
