"""NumPy reference of the filter laws (eqs. F1, L1–L4, I1, G1 of ``rust/filters``), dense.

A filter F(z) = num(z) / den(z) in descending powers of z (eq. L4) over N samples is the lower
triangular Toeplitz matrix T(h) of its impulse response h, found here from the difference
equation a_0 h(k) = b(k) − Σ_{i ≥ 1} a_i h(k − i) with b the numerator padded on the left to the
denominator's length (so both are polynomials in z⁻¹). The lifted operators:

* L advanced by k samples (eq. L2): T(h) with its first k rows removed and k zero rows appended;
* Q causal (eq. L1): T(h_Q); zero-phase forward-backward (eq. L3): T(h_Q)ᵀ T(h_Q), and
  backward-forward (eq. L3′): T(h_Q) T(h_Q)ᵀ;
* inverse-model ILC: L = γ G⁻¹ (a dense solve; the core refuses non-minimum-phase models);
* fixed-step gradient ILC: L = β Gᵀ.

The update is U_{j+1} = Q (U_j + L E_j) (eq. F1).
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from ..laws import FilteredILC, GradientILC, InverseModelILC
from .plant import lower_toeplitz


def impulse_response(num: FloatArray, den: FloatArray, n: int) -> FloatArray:
    """h(0) … h(n−1) of num(z)/den(z) (descending powers of z, deg num ≤ deg den)."""
    num = np.trim_zeros(np.asarray(num, dtype=np.float64), "f")
    num = num if num.size else np.zeros(1)
    den = np.asarray(den, dtype=np.float64)
    b = np.zeros(n + den.size)
    b[den.size - num.size : den.size] = num  # padded on the left: coefficients of z⁻¹
    h = np.zeros(n)
    for k in range(n):
        past = sum(den[i] * h[k - i] for i in range(1, min(k, den.size - 1) + 1))
        h[k] = (b[k] - past) / den[0]
    return h


def filter_matrix(coefficients: tuple[FloatArray, FloatArray], n: int, lead: int = 0) -> FloatArray:
    """The lifted filter T(h), advanced by ``lead`` samples (eqs. L1, L2)."""
    t = lower_toeplitz(impulse_response(*coefficients, n))
    advanced = np.zeros_like(t)
    advanced[: n - lead] = t[lead:]
    return advanced


def q_matrix(law: FilteredILC | InverseModelILC | GradientILC, n: int) -> FloatArray | None:
    """The lifted Q of a filter law: None, T(h_Q) (causal), T(h_Q)ᵀ T(h_Q) (zero-phase,
    forward-backward) or T(h_Q) T(h_Q)ᵀ (backward-forward)."""
    if law.Q is None:
        return None
    t = filter_matrix(law.Q, n)
    if law.q_zero_phase is False:
        return t
    return t @ t.T if law.q_zero_phase == "backward-forward" else t.T @ t


def learning_matrix(law: FilteredILC | InverseModelILC | GradientILC, G: FloatArray) -> FloatArray:
    """The lifted L of a filter law for the dense model G."""
    if isinstance(law, FilteredILC):
        return filter_matrix(law.L, G.shape[1], law.lead)
    if isinstance(law, InverseModelILC):
        return np.asarray(law.gain * np.linalg.inv(G), dtype=np.float64)
    return law.step * G.T


__all__ = ["filter_matrix", "impulse_response", "learning_matrix", "q_matrix"]
