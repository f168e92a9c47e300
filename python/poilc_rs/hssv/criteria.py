"""The criteria of the reproduction: what counts as a claim of the paper holding.

The paper gives no number for "converges", "bounded" or "reaches"; each is a named threshold
here, printed with every claim it decides. :data:`OPEN_CHOICES` lists the choices the paper
leaves open as this reproduction makes them (REPORT.md prints them); :func:`claim` is one row
of the report. Theorem 2's μ ≤ ¼ is :data:`poilc_rs.uncertainty.THEOREM2_MU_BOUND`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..laws import AdaptiveWeightPOILC

#: ‖E_J‖/‖E_0‖ at or below this counts as "converged to zero" / "perfect tracking" within the
#: run (the paper gives no number; a named criterion of this reproduction).
CONVERGED_RATIO: float = 1e-2

#: β_j → 0 (Result 1, eq. 46) counts as held when |β_J| ≤ this times max_j |β_j|.
BETA_VANISHED_RATIO: float = 1e-2

#: "Kept bounded" (Case 3) counts as held when no run diverged and max_j ‖E_j‖ ≤ this · ‖E_0‖.
BOUNDED_FACTOR: float = 10.0

#: "reaches the desired output at t = 5" (Fig. 7 / 9) when |e_j(t = 5 s)| ≤ this · peak |q_com|.
END_POINT_TOLERANCE: float = 1e-2

#: "Monotone" is judged above the rounding floor: a trial counts as an increase only when
#: ‖E_(j+1)‖ − ‖E_j‖ > ROUNDING_FLOOR_FACTOR · N · ε · ‖E_0‖ (ε the double-precision epsilon,
#: N the horizon; N ε ‖E_0‖ bounds the rounding of E = r − G u). A run that has converged to
#: ‖E_j‖ ≈ 1e−13 or stalled at a fixed point wobbles by far less than that.
ROUNDING_FLOOR_FACTOR: float = 1.0

#: Printed precision test for μ (eqs. 66, 67): |μ − printed| ≤ half a unit of the last digit.
PAPER_MU_EQ66: tuple[float, float] = (0.2397, 0.5e-4)
PAPER_MU_EQ67: tuple[float, float] = (1.0274, 0.5e-4)

#: The default choice for Case 2 (the paper states neither): δ = +bounds, continuous matrices.
CASE2_DEFAULT_SIGNS: tuple[float, float, float] = (1.0, 1.0, 1.0)
CASE2_DEFAULT_DOMAIN: str = "continuous"

#: The open choices of the paper, as this reproduction makes them (printed in REPORT.md).
ADAPTIVE_DEFAULTS = AdaptiveWeightPOILC()
OPEN_CHOICES: list[str] = [
    f"adaptive law F_0 (paper: unstated): f0 = {ADAPTIVE_DEFAULTS.f0!r} (library default)",
    f"sign rule of eq. 28: f_sign = {ADAPTIVE_DEFAULTS.f_sign!r} (F_(j+1) = sign(-Phi_j) lambda_max(-(G+G^T) sign(-Phi_j)), as printed)",
    f"Psi_j: psi = {ADAPTIVE_DEFAULTS.psi!r} (eq. 30, ||E_j||^2 S^2; eq. 48 is the alternative)",
    "which F enters beta_(j+1) and rho_(j+1) (eqs. 27, 29): F_j, the one computed after trial j-1 (as printed)",
    "S^2, lambda_max, lambda_min of G + G^T: of the nominal model over the whole horizon N",
    "Case 2 perturbation: delta = +bounds (all positive), continuous A, B, C perturbed then ZOH; "
    "the 8 sign vertices and the discrete domain are reported as ranges",
    "Case 3: zero-mean Gaussian noise, variance 0.005, fresh every trial (situation 3) from the "
    "counter-based generator seeded with --seed; situation 1 draws one realisation for all trials",
    f"criteria: converged = ||E_J||/||E_0|| <= {CONVERGED_RATIO:g}; beta -> 0 = |beta_J| <= "
    f"{BETA_VANISHED_RATIO:g} max|beta|; bounded = max ||E_j|| <= {BOUNDED_FACTOR:g} ||E_0||; "
    f"end point reached = |e(5 s)| <= {END_POINT_TOLERANCE:g} peak|q_com|; monotone = no trial raises "
    "||E_j|| by more than the rounding floor N eps ||E_0||",
    "u_0 = 0, x0 = [0, 0.1] every trial; the lifted output grid is t = dt ... N dt (l = 1)",
]


def rounding_floor(error_norm: ArrayLike, horizon: int) -> float:
    """The rounding floor N ε ‖E_0‖ (times :data:`ROUNDING_FLOOR_FACTOR`) of a run's ‖E_j‖."""
    e = np.asarray(error_norm, dtype=float)
    return ROUNDING_FLOOR_FACTOR * horizon * float(np.finfo(float).eps) * float(e[0])


def rises_above_floor(error_norm: ArrayLike, horizon: int) -> int:
    """How many trials raised ‖E_j‖ by more than the rounding floor (0 = monotone)."""
    e = np.asarray(error_norm, dtype=float)
    return int(np.count_nonzero(np.diff(e) > rounding_floor(e, horizon)))


def claim(
    text: str,
    source: str,
    measured: str,
    held: bool | None,
    open_choice: str,
    *,
    label: str,
    number: str,
    decided_by: str,
) -> dict[str, Any]:
    """A row of the report: the paper's words (quoted), where they are, and what was measured.

    ``label`` names the claim in a few plain words, ``number`` is the measured number that
    decided it (with units) and ``decided_by`` the criterion or choice that decided it: these
    three are REPORT.md's verdict table; ``measured`` and ``open_choice`` are the full record
    (results.json).
    """
    return {
        "claim": text,
        "source": source,
        "measured": measured,
        "held": held,
        "open_choice": open_choice,
        "label": label,
        "number": number,
        "decided_by": decided_by,
    }


def preset_choice(preset: str) -> str:
    """The open choice a preset makes, as REPORT.md states it."""
    if preset == "physical":
        return (
            "preset `physical`: body-z forces taken z-down in eq. 1 as the moments are "
            "(the derivation of docs/vehicle-model.md from the Dzielski-Kurdila constants)"
        )
    return (
        "preset `paper-consistent`: sign of every force term of the alpha-dot row flipped "
        "(a hypothesis about the paper's unpublished model, not physics)"
    )


__all__ = [
    "ADAPTIVE_DEFAULTS",
    "BETA_VANISHED_RATIO",
    "BOUNDED_FACTOR",
    "CASE2_DEFAULT_DOMAIN",
    "CASE2_DEFAULT_SIGNS",
    "CONVERGED_RATIO",
    "END_POINT_TOLERANCE",
    "OPEN_CHOICES",
    "PAPER_MU_EQ66",
    "PAPER_MU_EQ67",
    "ROUNDING_FLOOR_FACTOR",
    "claim",
    "preset_choice",
    "rises_above_floor",
    "rounding_floor",
]
