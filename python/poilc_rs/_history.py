"""The result of a run of the trial loop, shared by the Rust-backed and reference loops, and the
constants of the loop (read from the core)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from ._validation import FloatArray

DIVERGENCE_FACTOR: float = _core.DIVERGENCE_FACTOR
"""A run stops as "diverged" when ‖E_j‖ > DIVERGENCE_FACTOR · ‖E_0‖ (or an output is not finite)."""

CERTIFICATE_RTOL: float = _core.CERTIFICATE_RTOL
"""The Lemma (eq. 31) counts as held when ‖E_{j+1}‖² ≤ ρ²_{j+1} ‖E_j‖² (1 + CERTIFICATE_RTOL)."""

STOP_REASONS: tuple[str, ...] = _core.STOP_REASONS
"""Why a run stopped, as ``TrialHistory.stop_reason`` spells it (the core's names, in the
core's order: the updates ran out, ‖E_j‖ ≤ tol, ‖E_j‖ = 0, F_j = 0, diverged, the constrained
law's limits cannot all be met)."""

STOP_TRIALS, STOP_TOL, STOP_ZERO_ERROR, STOP_F_ZERO, STOP_DIVERGED, STOP_INFEASIBLE = STOP_REASONS


@dataclass(frozen=True, eq=False)
class TrialHistory:
    """What a run of the trial loop recorded.

    ``error_norm[j]`` = ‖E_j‖ for the measured trials j = 0 … K. The per-update arrays have K
    entries, entry j for the update made from trial j (E_j → E_{j+1}): ``beta`` = β_{j+1},
    ``rho_squared`` = ρ²_{j+1} (eq. 27), ``cost`` = J (eq. 26 for the adaptive law, eq. 10 with the
    measured E_{j+1} for Owens–Feng and gradient), ``f`` = F_j (the F in β_{j+1} and ρ_{j+1}),
    ``psi`` = Ψ_j, ``phi`` = Φ_j, ``ratio`` = ‖E_{j+1}‖/‖E_j‖, ``lemma_held`` (eq. 31:
    ‖E_{j+1}‖ ≤ ρ_{j+1}‖E_j‖, laws with ρ only) and ``theorem_held`` (eq. 37: ‖E_{j+1}‖ <
    ‖E_j‖). Arrays a law does not define are ``None``. ``stop_reason`` is one of "trials",
    "tol", "zero_error", "f_zero" (F_j = 0), "diverged" or "infeasible" (the QP of
    :class:`~poilc_rs.ConstrainedILC` has no input meeting every limit; ``message`` names the
    limits involved, and the final input is the last one, which met them). ``final_*`` are the
    signals of the last recorded trial, ``outputs`` (K+1, N) every Y_j when asked. For
    ``ConstrainedILC`` ``cost`` is J of its update (eq. C1) at the new input, from the model's
    prediction.
    """

    error_norm: FloatArray
    beta: FloatArray | None
    rho_squared: FloatArray | None
    cost: FloatArray | None
    f: FloatArray | None
    psi: FloatArray | None
    phi: FloatArray | None
    ratio: FloatArray
    lemma_held: np.ndarray | None
    theorem_held: np.ndarray
    stop_reason: str
    final_input: FloatArray
    final_output: FloatArray
    final_error: FloatArray
    outputs: FloatArray | None = None
    message: str | None = None

    @property
    def rho(self) -> FloatArray | None:
        """ρ_{j+1} = √ρ²_{j+1} (0 where eq. 27 gives ρ² < 0, which the Lemma then fails)."""
        return None if self.rho_squared is None else np.sqrt(np.maximum(self.rho_squared, 0.0))

    @property
    def updates(self) -> int:
        """K, the number of updates made."""
        return int(self.ratio.shape[0])

    @property
    def monotone(self) -> bool:
        """True when ‖E_{j+1}‖ < ‖E_j‖ in every update (Theorem 1, eq. 37)."""
        return bool(np.all(self.theorem_held))

    def __repr__(self) -> str:
        return (
            f"TrialHistory(updates={self.updates}, stop_reason={self.stop_reason!r}, "
            f"error_norm[0]={self.error_norm[0]:.6g}, error_norm[-1]={self.error_norm[-1]:.6g})"
        )


__all__ = [
    "CERTIFICATE_RTOL",
    "DIVERGENCE_FACTOR",
    "STOP_DIVERGED",
    "STOP_F_ZERO",
    "STOP_INFEASIBLE",
    "STOP_REASONS",
    "STOP_TOL",
    "STOP_TRIALS",
    "STOP_ZERO_ERROR",
    "TrialHistory",
]
