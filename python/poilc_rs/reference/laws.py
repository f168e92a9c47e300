"""NumPy reference of the learning laws (eqs. 8, 10, 23, 26–30, 48 and the baselines), dense.

The law classes are the public ones (pure parameter objects, shared); this module holds the
dense update each law makes and the reference :func:`adaptive_f` (eq. 28).

Signals are flat and time-major (U has N·m entries, E N·p) and G is the dense (N·p, N·m)
lifted matrix, entry (i·p + r, k·m + c). The P-type gain matrix Γ (m×p) acts sample by sample:
U_{j+1} = U_j + (I_N ⊗ Γ) E_j, formed densely. Norm-optimal ILC with weights solves eq. N2 with
the dense block-diagonal Q and R of :func:`poilc_rs.reference.norm_optimal.dense_weights`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray, as_real
from ..laws import (
    FILTER_LAW_TYPES,
    AdaptiveWeightPOILC,
    FilteredILC,
    GradientILC,
    GradientPOILC,
    InverseModelILC,
    NormOptimalILC,
    OwensFengPOILC,
    PTypeILC,
    as_constants,
    dense_constants,
)
from .filters import learning_matrix, q_matrix
from .norm_optimal import dense_weights


def adaptive_f(bounds: Any, phi_sign: Any) -> float:
    """Eq. 28: F_{j+1} = sign(−Φ_j) λ_max{−(G+Gᵀ) sign(−Φ_j)} (−λ_min for Φ_j < 0, −λ_max for
    Φ_j > 0); ``ValueError`` for Φ_j = 0, ``FloatingPointError`` for a zero result."""
    _, lmax, lmin = as_constants(bounds)
    phi = as_real(phi_sign, "phi_sign")
    if phi == 0.0:
        raise ValueError("phi: Φ_j = 0: sign(−Φ_j) in eq. 28 is undefined")
    f = _eq28(lmax, lmin, -np.sign(phi))
    if f == 0.0:
        raise FloatingPointError("eq. 28 gives F = 0: the paper's condition F_j ≠ 0 fails")
    return f


def _eq28(lmax: float, lmin: float, s: float) -> float:
    return -lmin if s > 0 else -lmax


class LawState:
    """A law with its state (F_j of the adaptive law) over a dense model matrix G."""

    def __init__(self, law: Any, G: FloatArray, constants: tuple[float, float, float] | None):
        self.law = law
        self.G = G
        self.constants = constants
        if isinstance(law, AdaptiveWeightPOILC):
            if constants is None:
                raise ValueError("bounds: the adaptive-weight law needs (S², λ_max, λ_min)")
            self.f = law.initial_f(constants)
        else:
            self.f = 0.0
        self._noilc: tuple[FloatArray, FloatArray] | None = None
        self._weighted: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self._filtered: tuple[FloatArray, FloatArray | None] | None = None

    def step(self, u: FloatArray, e: FloatArray) -> tuple[FloatArray, dict[str, float]] | None:
        """(U_{j+1}, record) or None when the adaptive law's F_j = 0."""
        law, G = self.law, self.G
        rec: dict[str, float] = {}
        if isinstance(law, PTypeILC) and isinstance(law.gain, np.ndarray):
            m, p = law.gain.shape
            if G.shape[1] % m or G.shape[0] % p or G.shape[1] // m != G.shape[0] // p:
                raise ValueError(f"gain: is {m}×{p}, but G has shape {G.shape} (N·p, N·m)")
            u_next = u + np.kron(np.eye(G.shape[1] // m), law.gain) @ e
        elif isinstance(law, PTypeILC):
            gain = float(law.gain)
            u_next = u + gain * e
            rec["beta"] = gain
        elif isinstance(law, OwensFengPOILC):
            Ge = G @ e
            den = law.w + float(Ge @ Ge)
            beta = float(e @ Ge) / den if den > 0 else 0.0  # eq. 23
            u_next = u + beta * e  # eq. 8
            rec["beta"] = beta
        elif isinstance(law, GradientPOILC):
            d = G.T @ e
            GGd = G @ d
            den = law.w + float(GGd @ GGd)
            beta = float(d @ d) / den if den > 0 else 0.0
            u_next = u + beta * d
            rec["beta"] = beta
        elif isinstance(law, NormOptimalILC) and (law.Q is not None or law.R is not None):
            # (GᵀQG + R + ρI) u_{j+1} = (GᵀQG + R) u_j + GᵀQ e_j (eq. N2), dense, factored once.
            if self._weighted is None:
                Qd, Rd = dense_weights(1.0 if law.Q is None else law.Q, law.w if law.R is None else law.R, *G.shape)
                GtQG = G.T @ Qd @ G
                lhs = np.asarray(
                    np.linalg.cholesky(GtQG + Rd + law.input_weight * np.eye(G.shape[1])), dtype=np.float64
                )
                self._weighted = (lhs, GtQG + Rd, G.T @ Qd)
            chol, a, gtq = self._weighted
            rhs = a @ u + gtq @ e
            u_next = np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))
        elif isinstance(law, NormOptimalILC):
            # ((w + q) I + GᵀG) u_{j+1} = (w I + GᵀG) u_j + Gᵀ e_j — the equation of
            # reference.norm_optimal_update, solved with GᵀG = V Λ Vᵀ factored once per run.
            if self._noilc is None:
                lam, V = np.linalg.eigh(G.T @ G)
                self._noilc = (lam, V)
            lam, V = self._noilc
            rhs = law.w * u + G.T @ (G @ u) + G.T @ e
            u_next = V @ ((V.T @ rhs) / (law.w + law.input_weight + lam))
        elif isinstance(law, FILTER_LAW_TYPES):
            # U_{j+1} = Q (U_j + L E_j) (eq. F1) with the dense L and Q of reference.filters.
            if self._filtered is None:
                self._filtered = (learning_matrix(law, G), q_matrix(law, G.shape[1]))
            L, Q = self._filtered
            u_next = u + L @ e
            if Q is not None:
                u_next = Q @ u_next
            if isinstance(law, InverseModelILC):
                rec["beta"] = law.gain
            elif isinstance(law, GradientILC):
                rec["beta"] = law.step
        elif isinstance(law, AdaptiveWeightPOILC):
            s2, lmax, lmin = self.constants  # type: ignore[misc]
            f = self.f
            if f == 0.0:
                return None
            e2 = float(e @ e)
            phi = e2 * f  # eq. 30
            if law.psi == "norm":
                psi = e2 * s2  # eq. 30
            else:
                Ge = G @ e
                psi = float(Ge @ Ge)  # eq. 48
            beta = -phi / (2.0 * (law.w + psi))  # eq. 29
            rho2 = 1.0 + s2 * beta * beta + f * beta  # eq. 27
            cost = rho2 * e2 + law.w * beta * beta  # eq. 26
            s = -float(np.sign(phi)) if law.f_sign == "printed" else float(np.sign(phi))
            self.f = _eq28(lmax, lmin, s)  # eq. 28
            u_next = u + beta * e  # eq. 8
            rec.update(beta=beta, rho_squared=rho2, cost=cost, f=f, psi=psi, phi=phi)
        else:  # pragma: no cover
            raise TypeError(f"law: unknown {type(law).__name__}")
        if law.u_max is not None:
            u_next = np.clip(u_next, -law.u_max, law.u_max)
        return u_next, rec


__all__ = [
    "AdaptiveWeightPOILC",
    "FilteredILC",
    "GradientILC",
    "GradientPOILC",
    "InverseModelILC",
    "LawState",
    "NormOptimalILC",
    "OwensFengPOILC",
    "PTypeILC",
    "adaptive_f",
    "dense_constants",
]
