"""NumPy reference of the convergence analysis (eq. C1 of ``rust/convergence``), dense.

The lifted map M = Q (I − L G_p) is formed as a matrix from the dense L and Q of
:mod:`poilc_rs.reference.filters` (L built from the model's G_m) and its 2-norm is the largest
singular value by ``numpy.linalg.svd``. For norm-optimal ILC (Q = q I, R = w I, ρ =
``input_weight``) M = I − H⁻¹ (ρ I + G_mᵀ Q G_p), H = G_mᵀ Q G_m + R + ρ I (eq. C3 of
``rust/convergence/noilc.rs``), by a dense solve. The frequency check evaluates every response from its
impulse response, Ĝ(e^{iω}) = Σ_{k<K} g_{l+k} e^{−iωk} and F(e^{iω}) = Σ_{k<K} h_k e^{−iωk}
(the lead as e^{iωk}, a zero-phase Q as |Q|², the inverse model as γ/Ĝ_m, the gradient as
β conj(Ĝ_m), norm-optimal ILC as 1 − (ρ + q conj(Ĝ_m) Ĝ_p)/(q |Ĝ_m|² + w + ρ)): for stable systems the truncation at K terms is exact to rounding once the
impulse responses have decayed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray
from ..laws import FilteredILC, InverseModelILC, NormOptimalILC, PTypeILC
from .filters import impulse_response, learning_matrix, q_matrix
from .plant import lower_toeplitz
from .spectral import lifted_realization


def markov(plant: Any, count: int) -> FloatArray:
    """g_l … g_(l+count−1) of a single-input single-output plant (eq. 14)."""
    A, b, c_l, g_l = lifted_realization(plant)
    g = np.empty(count)
    g[0] = g_l
    v = b.copy()
    for k in range(1, count):
        g[k] = c_l @ v
        v = A @ v
    return g


def _noilc_weights(law: NormOptimalILC) -> tuple[float, float, float]:
    """(q, w, ρ) of a norm-optimal law with number weights."""
    return (1.0 if law.Q is None else float(law.Q)), float(law.w), float(law.input_weight)


def input_map(model: Any, law: Any, plant: Any, n: int) -> FloatArray:
    """M = Q (I − L G_p) (eq. C1), or eq. C3 for norm-optimal ILC, as a dense N×N matrix."""
    Gm = lower_toeplitz(markov(model, n))
    Gp = lower_toeplitz(markov(plant, n))
    if isinstance(law, NormOptimalILC):
        q, w, rho = _noilc_weights(law)
        H = q * Gm.T @ Gm + (w + rho) * np.eye(n)
        return np.asarray(np.eye(n) - np.linalg.solve(H, rho * np.eye(n) + q * Gm.T @ Gp), dtype=np.float64)
    L = float(law.gain) * np.eye(n) if isinstance(law, PTypeILC) else learning_matrix(law, Gm)
    M = np.eye(n) - L @ Gp
    Q = None if isinstance(law, PTypeILC) else q_matrix(law, n)
    return M if Q is None else Q @ M


def lifted_norm(model: Any, law: Any, plant: Any, n: int) -> float:
    """‖M‖₂ of :func:`input_map` by the SVD."""
    return float(np.linalg.svd(input_map(model, law, plant, n), compute_uv=False)[0])


def _response(h: FloatArray, omega: FloatArray) -> np.ndarray:
    k = np.arange(len(h))
    return np.asarray(np.exp(-1j * np.outer(omega, k)) @ h)


def frequency_magnitude(model: Any, law: Any, plant: Any, omega: FloatArray, terms: int = 4096) -> FloatArray:
    """|Q(e^{iω}) (1 − L(e^{iω}) Ĝ_p(e^{iω}))| from the impulse responses (``terms`` samples)."""
    omega = np.asarray(omega, dtype=np.float64)
    gp = _response(markov(plant, terms), omega)
    if isinstance(law, NormOptimalILC):
        gm = _response(markov(model, terms), omega)
        q_weight, w, rho = _noilc_weights(law)
        ratio = (rho + q_weight * np.conj(gm) * gp) / (q_weight * np.abs(gm) ** 2 + w + rho)
        return np.asarray(np.abs(1.0 - ratio), dtype=np.float64)
    if isinstance(law, PTypeILC):
        learning: Any = float(law.gain)
    elif isinstance(law, FilteredILC):
        learning = _response(impulse_response(law.L[0], law.L[1], terms), omega) * np.exp(1j * omega * law.lead)
    elif isinstance(law, InverseModelILC):
        learning = law.gain / _response(markov(model, terms), omega)
    else:
        learning = law.step * np.conj(_response(markov(model, terms), omega))
    q: Any = 1.0
    if not isinstance(law, PTypeILC) and law.Q is not None:
        qz = _response(impulse_response(law.Q[0], law.Q[1], terms), omega)
        q = qz if law.q_zero_phase is False else np.abs(qz) ** 2
    return np.asarray(np.abs(q * (1.0 - learning * gp)), dtype=np.float64)


__all__ = ["frequency_magnitude", "input_map", "lifted_norm", "markov"]
