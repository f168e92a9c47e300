"""NumPy reference of the learning laws (eqs. 8, 10, 23, 26–30, 48 and the baselines), dense.

The law classes are the public ones (pure parameter objects, shared); this module holds the
dense update each law makes and the reference :func:`adaptive_f` (eq. 28).

Signals are flat and time-major (U has N·m entries, E N·p) and G is the dense (N·p, N·m)
lifted matrix, entry (i·p + r, k·m + c). The P-type gain matrix Γ (m×p) acts sample by sample:
U_{j+1} = U_j + (I_N ⊗ Γ) E_j, formed densely. Norm-optimal ILC with weights solves eq. N2 with
the dense block-diagonal Q and R of :func:`poilc_rs.reference.norm_optimal.dense_weights`.
Constrained ILC solves its QP (eq. C1) densely with :func:`poilc_rs.reference.constrained_update`.

The gradient-type laws' ``error_weight`` Q and ``change_weight`` R (eqs. W1–W6 of
``rust/filters/weights.rs``) are the diagonal matrices of :func:`entry_weights`, one entry per
flat signal entry: the direction is G* E = R⁻¹ Gᵀ Q E (W2), the norms ‖E‖²_Q = Eᵀ Q E and
‖Δ‖²_R = Δᵀ R Δ (W1).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .._validation import FloatArray, as_real
from ..laws import (
    FILTER_LAW_TYPES,
    AdaptiveWeightPOILC,
    ConstrainedILC,
    FilteredILC,
    GradientILC,
    GradientPOILC,
    InverseModelILC,
    ModelFreeILC,
    NormOptimalILC,
    OwensFengPOILC,
    PTypeILC,
    as_constants,
    dense_constants,
)
from .constrained import constrained_cost, constrained_update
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


def entry_weights(law: Any, rows: int, cols: int, horizon: int) -> tuple[FloatArray, FloatArray]:
    """The diagonals (N·p entries, N·m entries) of the error weight Q and the change weight R of
    a gradient-type law over ``horizon`` samples (ones where a law has none), a sample's weight
    repeated on its channels. ``ValueError`` naming the weight for a wrong length or a sign
    (Q ≥ 0, R > 0)."""
    out = []
    for name, size, strict in (("error_weight", rows, False), ("change_weight", cols, True)):
        value: Any = getattr(law, name, None)
        if np.ndim(value) == 1 and np.size(value) != horizon:
            raise ValueError(f"{name}: has {np.size(value)} entries, expected one per sample ({horizon})")
        w = np.ones(horizon) if value is None else np.broadcast_to(np.asarray(value, dtype=np.float64), (horizon,))
        if np.any(w < 0) or (strict and np.any(w == 0)):
            raise ValueError(f"{name}: must be {'> 0' if strict else '≥ 0'} at every sample")
        out.append(np.repeat(w, size // horizon))
    return out[0], out[1]


class LawState:
    """A law with its state (F_j of the adaptive law) over a dense model matrix G."""

    def __init__(
        self,
        law: Any,
        G: FloatArray,
        constants: tuple[float, float, float] | None,
        plant: FloatArray | None = None,
        horizon: int | None = None,
    ):
        self.law = law
        self.G = G
        self.horizon = horizon
        # Q and R of the gradient-type laws (eq. W1), as diagonals; ones for the other laws.
        rows, cols = G.shape
        self.q, self.r = entry_weights(law, rows, cols, cols if horizon is None else horizon)
        # The dense plant G_plant the model-free laws experiment on (default: the model).
        self.plant = G if plant is None else plant
        self._direction: FloatArray | None = None  # p_{j−1} of the conjugate-gradient law
        # (Q_{j,k}, Q_j) of experiment k = 1 (adjoint), 2 (step) of the coming model-free update,
        # or None when the noise cancels (eq. M5); set by run_trials before each update.
        self.experiment_noise: Callable[[int], tuple[FloatArray, FloatArray] | None] | None = None
        self._previous_g2 = 0.0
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

    def error_norm2(self, e: FloatArray) -> float:
        """‖e‖²_Q of (W1), ‖e‖² without an error weight."""
        return float(e @ (self.q * e))

    def _adjoint(self, G: FloatArray, e: FloatArray) -> FloatArray:
        """G* e = R⁻¹ Gᵀ Q e (W2) with the dense G."""
        return (G.T @ (self.q * e)) / self.r

    def step(
        self, u: FloatArray, e: FloatArray, y: FloatArray | None = None
    ) -> tuple[FloatArray, dict[str, float]] | None:
        """(U_{j+1}, record) or None when the adaptive law's F_j = 0. ``y`` is the measured Y_j
        (read by the constrained law only); when its limits are infeasible the record has
        ``infeasible`` = True and U_{j+1} = U_j."""
        law, G = self.law, self.G
        rec: dict[str, float] = {}
        if isinstance(law, ConstrainedILC):
            assert y is not None
            limits = {k: getattr(law, k) for k in ("u_min", "u_max", "du_max", "y_min", "y_max")}
            weights = (law.Q, law.R, law.input_weight)
            status, u_next = constrained_update(G, u, e, y, *weights, **limits, horizon=self.horizon)
            if status == "infeasible":
                return u, {"infeasible": True}
            rec["cost"] = constrained_cost(G, u, e, u_next - u, *weights, horizon=self.horizon)
            return u_next, rec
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
            d = self._adjoint(G, e)  # g = G* E_j (W2)
            GGd = G @ d
            den = law.w + float(GGd @ (self.q * GGd))
            beta = float(d @ (self.r * d)) / den if den > 0 else 0.0  # (W4)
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
            u_next = u + (L @ (self.q * e)) / self.r if isinstance(law, GradientILC) else u + L @ e  # (W3)
            if Q is not None:
                u_next = Q @ u_next
            if isinstance(law, InverseModelILC):
                rec["beta"] = law.gain
            elif isinstance(law, GradientILC):
                rec["beta"] = law.step
        elif isinstance(law, ModelFreeILC):
            # eqs. M1–M3, W5–W6: g = R⁻¹ rev(G_plant rev(Q e)) measured (eq. G2), then the step.
            # Each experiment's response is G_plant δ, plus (Q_{j,k} + …) − Q_j when the run's noise
            # changes between runs (eq. M5; run_trials sets experiment_noise).
            def measured(x: FloatArray, k: int) -> FloatArray:
                response = self.plant @ x
                noise = None if self.experiment_noise is None else self.experiment_noise(k)
                return response if noise is None else (response + noise[0]) - noise[1]

            g = measured((self.q * e)[::-1], 1)[::-1] / self.r
            g2 = float(g @ (self.r * g))
            if law.step is not None:
                beta, direction, count = law.step, g, 1  # (M1)
            else:
                if law.method == "conjugate-gradient":  # (M3)
                    gamma = g2 / self._previous_g2 if self._direction is not None and self._previous_g2 > 0 else 0.0
                    direction = g if self._direction is None else g + gamma * self._direction
                    self._direction, self._previous_g2 = direction, g2
                else:
                    direction = g  # (M2)
                q = measured(direction, 2)
                q2 = float(q @ (self.q * q))
                beta = float(g @ (self.r * direction)) / q2 if q2 > 0 else 0.0
                count = 2
            u_next = u + beta * direction
            rec.update(beta=beta, experiments=count)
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
    "ConstrainedILC",
    "FilteredILC",
    "GradientILC",
    "GradientPOILC",
    "InverseModelILC",
    "LawState",
    "ModelFreeILC",
    "NormOptimalILC",
    "OwensFengPOILC",
    "PTypeILC",
    "adaptive_f",
    "dense_constants",
]
