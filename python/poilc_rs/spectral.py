"""Spectral bounds of the lifted plant (S² of eq. 28, λ_min/λ_max of G + Gᵀ and the
sign-definiteness after eq. 25), backed by the Rust core (μ of eqs. 53–55 and the eq. 65
perturbation are in :mod:`poilc_rs.uncertainty`).

Matrix-free method: Lanczos over the O(N) operator gives the estimates (Ritz values are inner
bounds); the outer side comes from exact inertia counts (Sylvester's law: the negative LDLᵀ
pivots of M − σI count the eigenvalues below σ), which certify definiteness and bracket each
quantity to ``tol``:

* G built from a plant (at most 8 states; any m, p; time-varying too):
  ``inertia_method="state-space"``. G + Gᵀ and [I G; Gᵀ γ²I] are (block) semiseparable, and
  their pivots come from an n×n Riccati-like recursion in O(N n³) time (p, or p + m, scalar
  pivots a sample), so λ_min, λ_max *and* S² are certified at any N (N = 10⁶ in seconds);
* G from Markov parameters: ``inertia_method="levinson"``, the (block) Levinson–Durbin
  recursion on the symmetric (block) Toeplitz G + Gᵀ − σI and [I G; Gᵀ γ²I], O(N²) a count,
  for N ≤ ``inertia_max_dim``: λ_min, λ_max and S² certified;
* beyond that, the symbol alone (min/max of 2 Re ĝ, made rigorous between FFT grid points by a
  derivative bound): ``inertia_method="none"``.

Dense method: faer eigenvalues/singular values, N ≤ ``DENSE_MAX_DIM``. ``method="auto"``: dense
for N·max(m, p) ≤ ``AUTO_DENSE_MAX_DIM`` (256), matrix-free beyond.

λ(G + Gᵀ) needs a square G (m = p): :func:`spectral_bounds` refuses a non-square one with a
``ValueError`` naming m and p; :func:`s2_bounds` gives S² for every G.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from . import _core
from ._validation import as_count, as_float, as_real, as_unsigned, as_vector
from .lifted import LiftedOperator

if TYPE_CHECKING:  # the names of the core's enums, as the stub's Literal types
    from ._core import _Definiteness as Definiteness
    from ._core import _SpectralMethod as SpectralMethodName
else:
    Definiteness = SpectralMethodName = str

AUTO_DENSE_MAX_DIM: int = _core.AUTO_DENSE_MAX_DIM
DEFAULT_INERTIA_MAX_DIM: int = _core.DEFAULT_INERTIA_MAX_DIM
DEFAULT_MAX_ITERATIONS: int = _core.DEFAULT_MAX_ITERATIONS
DEFAULT_TOL: float = _core.DEFAULT_SPECTRAL_TOL

Bracket = _core.Bracket
"""An estimate with a bracket ``[lower, upper]`` that contains the exact value (``.width``,
``value in bracket``); a frozen class of the core."""

SpectralBounds = _core.SpectralBounds
"""What :func:`spectral_bounds` returns (a frozen class of the core; see its docstring)."""

NormBounds = _core.NormBounds
"""What :func:`s2_bounds` returns: S² with its bracket and how it was computed (``s2``,
``method``, ``operator_applications``, ``inertia_method``, ``inertia_counts``)."""


def _core_operator(G: Any) -> _core.LiftedOperator:
    """The core's operator behind ``G``: ``G`` itself, ``G._core`` (any m, p, time-varying
    too), or the FFT form of the Markov parameters ``G`` (one input, one output)."""
    if isinstance(G, _core.LiftedOperator):
        return G
    core = getattr(G, "_core", None)
    if isinstance(core, _core.LiftedOperator):
        return core
    if isinstance(G, np.ndarray) or isinstance(G, (list, tuple)):
        return LiftedOperator.from_markov(as_vector(G, "G"), method="fft")._core
    raise TypeError(
        f"G: expected a poilc_rs.LiftedOperator or the Markov parameters g_l … g_(l+N−1), got {type(G).__name__}"
    )


def spectral_options(
    method: Any = "auto",
    tol: Any = DEFAULT_TOL,
    max_iterations: Any = DEFAULT_MAX_ITERATIONS,
    inertia_max_dim: Any = DEFAULT_INERTIA_MAX_DIM,
    symbol_grid: Any = None,
) -> _core.SpectralOptions:
    """The core's options, its arguments converted to their types here and their values
    checked by the core (``tol`` in (0, 1), ``max_iterations`` > 0, ``symbol_grid`` even and,
    when used, ≥ N; ``method`` one of "auto", "dense", "matrix-free")."""
    return _core.SpectralOptions(
        method=method,
        tol=as_float(tol, "tol"),
        max_iterations=as_unsigned(max_iterations, "max_iterations"),
        inertia_max_dim=as_count(inertia_max_dim, "inertia_max_dim"),
        symbol_grid=None if symbol_grid is None else as_unsigned(symbol_grid, "symbol_grid"),
    )


def check_method(method: Any) -> SpectralMethodName:
    """``method`` if it is one of the core's spectral methods ("auto", "dense",
    "matrix-free")."""
    return spectral_options(method=method).method


def spectral_bounds(
    G: Any,
    method: str = "auto",
    tol: float = DEFAULT_TOL,
    *,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    inertia_max_dim: int = DEFAULT_INERTIA_MAX_DIM,
    symbol_grid: int | None = None,
) -> SpectralBounds:
    """S² = λ_max(GᵀG) (eq. 28) and λ_max, λ_min of G + Gᵀ, each with a bracket, and the
    sign-definiteness of G + Gᵀ (eq. 25).

    ``G``: a :class:`LiftedOperator` (or its first column, used with the FFT form).
    ``method``: "auto", "dense" or "matrix-free". ``tol``: relative width of the brackets
    certified by inertia counts (relative to max(|value|, 1e-6 ρ), ρ the spectral radius of
    G + Gᵀ); it also sets Lanczos' stagnation test. ``max_iterations``: Lanczos steps per run.
    ``inertia_max_dim``: largest N for the O(N²) Levinson counts (the O(N) state-space counts
    of a G built from a plant run at any N). ``symbol_grid``: FFT grid of the symbol (even,
    ≥ N, checked whatever the method); by default 2N (at least 4096) with state-space counts,
    else chosen from the decay of g.

    ``G`` may have several inputs and outputs, or be time-varying, if square (m = p); a
    non-square G raises ``ValueError`` naming m and p (its S² is in :func:`s2_bounds`).

    Matrix-free, S² and the bounds of G + Gᵀ (and within those, the counts below λ_min and
    above λ_max) are found side by side on two threads, with the GIL released
    (``RAYON_NUM_THREADS=1`` runs them in turn): the result is the same bits either way.

    Raises ``ValueError`` for an empty, non-finite or zero operator (F_j of eq. 28 would be 0),
    ``MemoryError`` for a dense request beyond ``DENSE_MAX_DIM``.
    """
    return _bounds(
        _core.spectral_bounds, G, spectral_options(method, tol, max_iterations, inertia_max_dim, symbol_grid)
    )


def _bounds(compute: Any, G: Any, options: _core.SpectralOptions) -> Any:
    """``compute(G, options)`` in the core, an overflow naming ``G``."""
    op = _core_operator(G)
    try:
        return compute(op, options)
    except FloatingPointError as exc:  # name the argument whose values overflowed
        raise FloatingPointError(f"G: {exc}") from None


def s2_bounds(
    G: Any,
    method: str = "auto",
    tol: float = DEFAULT_TOL,
    *,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    inertia_max_dim: int = DEFAULT_INERTIA_MAX_DIM,
    symbol_grid: int | None = None,
) -> NormBounds:
    """S² = σ_max(G)² (eq. 28) with a certified bracket, for every G: several inputs and
    outputs (m ≠ p allowed), time-varying too. Where λ(G + Gᵀ) is defined (m = p) it is also
    in :func:`spectral_bounds`; for a non-square G this is the entry point (λ undefined).

    Arguments as in :func:`spectral_bounds`; ``method="auto"`` is dense when N·max(m, p) ≤
    ``AUTO_DENSE_MAX_DIM``. Certified by the state-space count of K = [I G; Gᵀ γ²I] (a plant
    with at most 8 states, any N) or the block Levinson count of K (Markov parameters alone,
    N ≤ ``inertia_max_dim``; beyond it the upper side is Σ‖g_k‖_F²).
    """
    return _bounds(_core.s2_bounds, G, spectral_options(method, tol, max_iterations, inertia_max_dim, symbol_grid))


def toeplitz_inertia(t: Any, sigma: float) -> tuple[int, float]:
    """(number of eigenvalues below the shift, the shift used) of the symmetric Toeplitz
    matrix with first column ``t`` (for G + Gᵀ: 2g_l, g_(l+1), …), by the Levinson–Durbin
    recursion and Sylvester's law of inertia. The shift is ``sigma``, or ``sigma`` nudged down
    by about 1e−13 ‖T‖ after a near-zero pivot."""
    negative, shift = _core.toeplitz_inertia(as_vector(t, "t"), as_real(sigma, "sigma"))
    return int(negative), float(shift)


def symmetric_part_inertia(G: Any, sigma: float) -> tuple[int, float, str]:
    """(number of eigenvalues of G + Gᵀ below the shift, the shift used, the count used).

    ``G``: a :class:`LiftedOperator`, square (m = p), time-varying too. Built from a plant with
    at most 8 states, the count is the O(N) state-space LDLᵀ recursion ("state-space", p
    scalar pivots a sample); from Markov parameters, the O(N²) (block) Levinson–Durbin
    recursion ("levinson"). Either way, by Sylvester's law of inertia the
    number of negative pivots of G + Gᵀ − σI is the number of eigenvalues below σ. The shift is
    ``sigma``, or ``sigma`` nudged down by about 1e−13 ‖G + Gᵀ‖ after a near-zero pivot."""
    op = _core_operator(G)
    negative, shift, method = _core.symmetric_part_inertia(op, as_real(sigma, "sigma"))
    return int(negative), float(shift), str(method)


def singular_values_above(G: Any, gamma: float) -> tuple[int, float]:
    """(number of singular values of G above γ, the γ used): the negative pivots of
    K = [I G; Gᵀ γ²I] ordered per sample (y_i, u_i) (its inertia is N·p positive plus that of
    γ²I − GᵀG), by the O(N) state-space recursion for G built from a plant with at most 8
    states (SISO, MIMO or time-varying), else, for a G with several inputs or outputs known by
    its Markov matrices, by the O(N²) block Levinson recursion. ``gamma`` is nudged up by about
    1e−13 ‖G‖² after a near-zero pivot. So S² ≤ γ² exactly when the count is 0."""
    op = _core_operator(G)
    count, used = _core.singular_values_above(op, as_real(gamma, "gamma"))
    return int(count), float(used)


__all__ = [
    "AUTO_DENSE_MAX_DIM",
    "DEFAULT_INERTIA_MAX_DIM",
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_TOL",
    "Bracket",
    "Definiteness",
    "NormBounds",
    "SpectralBounds",
    "SpectralMethodName",
    "s2_bounds",
    "singular_values_above",
    "spectral_bounds",
    "spectral_options",
    "symmetric_part_inertia",
    "toeplitz_inertia",
]
