"""The lifted operator G of eq. 14, backed by the Rust core."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from . import _core
from ._operator_base import LiftedOperatorBase
from ._validation import FloatArray, as_choice, as_float_array, check_count
from .plant import StateSpace, TimeVaryingStateSpace, as_plant


class UnstablePlantWarning(UserWarning):
    """A time-invariant plant with a pole outside the unit circle: its lifted G (and the errors of
    a run on it) grow like ρ(A)^N over the horizon. Learning a finite-horizon input for such a
    plant can be intended; the warning says how large the numbers will get."""


def warn_if_unstable(plant: StateSpace, n: int, stacklevel: int = 3) -> None:
    """Warns (:class:`UnstablePlantWarning`) when the spectral radius ρ(A) exceeds 1."""
    rho = float(np.max(np.abs(np.linalg.eigvals(plant.A))))
    if rho > 1.0:
        decades = n * math.log10(rho)
        warnings.warn(
            f"plant: is unstable (spectral radius of A = {rho:.6g} > 1): over N = {n} samples its response "
            f"grows by up to ρ^N ≈ 1e{decades:.0f}, and so do G, its spectral bounds and a run's errors",
            UnstablePlantWarning,
            stacklevel=stacklevel,
        )


DENSE_MAX_DIM: int = _core.DENSE_MAX_DIM
"""Largest number of rows or columns for which a dense matrix is formed (8·N² bytes: 800 MB)."""


class LiftedOperator(LiftedOperatorBase):
    """The lifted plant G of eq. 14, applied without forming it: for a time-invariant plant the
    block lower-triangular Toeplitz matrix of the Markov matrices g_l … g_(l+N−1) (each p×m),
    for a time-varying plant block lower-triangular without Toeplitz structure.

    * ``LiftedOperator.from_plant(plant, n)``: ``G @ U`` is the plant simulated from zero state
      and ``G.T @ E`` the adjoint recursion backwards in time, O(N n (n + m + p)) — the default;
      a :class:`TimeVaryingStateSpace` gives its own horizon (``n`` may be omitted). From
      :data:`~poilc_rs.trials.CHUNKED_MIN_SAMPLES` (1000) samples on, a time-invariant
      plant's products run the chunked recursion of :func:`~poilc_rs.run_trials`'s
      ``simulation="chunked"`` (``G.T @ E`` as the transposed system run in reversed time),
      within rounding of the sequential recursion (a few dozen ulps of Σ_j |G_ij| |x_j|);
      the spectral bounds keep the sequential one (a chunked run's model products do not);
    * ``LiftedOperator.from_markov(g, method="fft")``: block circulant embedding with real FFTs,
      O(p m N log N), for plants known only by (measured) Markov parameters: g of shape (N,) or
      (N, p, m);
    * ``method="dense"``: the explicit matrix, O(N² p m) time and memory, at most
      ``DENSE_MAX_DIM`` rows and columns.

    Operands are signals of shape (N, m) (or (N,) for one input), stacked vectors or columns;
    see :mod:`poilc_rs._operator_base` for the time-major stacking of :meth:`to_dense`.
    """

    __slots__ = ("_core",)
    _apply_checks_finite = True

    def __init__(self, core: Any):
        if not isinstance(core, _core.LiftedOperator):
            raise TypeError("LiftedOperator: build it with from_plant(...) or from_markov(...)")
        self._core = core

    @classmethod
    def from_plant(cls, plant: Any, n: int | None = None, method: str = "recursion") -> LiftedOperator:
        """G over ``n`` samples of ``plant`` (a StateSpace, a duck-typed discrete system or
        transfer function, or a TimeVaryingStateSpace, whose horizon N = T − l is fixed;
        ``method`` "dense" forms its matrix)."""
        plant = as_plant(plant)
        if isinstance(plant, TimeVaryingStateSpace):
            if n is not None and check_count(n) != plant.horizon:
                raise ValueError(f"n: is {n}, but the time-varying plant's lifted horizon is N = {plant.horizon}")
            method = as_choice(method, "method", _core.TIME_VARYING_METHODS)
            return cls(_core.LiftedOperator.from_time_varying(plant._core, method))  # type: ignore[arg-type]
        if n is None:
            raise TypeError("n: the horizon N is needed for a time-invariant plant")
        if method != "recursion":
            raise ValueError(
                f"method: a time-invariant plant's operator is the recursion; got {method!r} (use from_markov)"
            )
        n = check_count(n)
        warn_if_unstable(plant, n)
        return cls(_core.LiftedOperator.from_plant(plant._core, n))

    @classmethod
    def from_markov(cls, g: Any, method: str = "fft") -> LiftedOperator:
        """G from its first (block) column ``g`` = g_l … g_(l+N−1): shape (N,) for one input and
        one output, (N, p, m) otherwise; ``method`` "fft" or "dense"."""
        g = as_float_array(g, "g")
        if g.ndim == 1:
            p, m = 1, 1
        elif g.ndim == 3:
            p, m = int(g.shape[1]), int(g.shape[2])
        else:
            raise ValueError(f"g: expected shape (N,) or (N, p, m), got {g.shape}")
        return cls(_core.LiftedOperator.from_markov(g.ravel(), method, p, m))  # type: ignore[arg-type]

    @property
    def horizon(self) -> int:
        """N, the number of samples."""
        return int(self._core.horizon)

    @property
    def inputs(self) -> int:
        """m, the number of inputs."""
        return int(self._core.inputs)

    @property
    def outputs(self) -> int:
        """p, the number of outputs."""
        return int(self._core.outputs)

    @property
    def method(self) -> str:
        """ "recursion", "fft" or "dense"."""
        return str(self._core.method)

    @property
    def markov_parameters(self) -> FloatArray:
        """The first block column g_l … g_(l+N−1) of G: (N,) for one input and one output, else
        (N, p, m). ``ValueError`` for a time-varying plant, whose G has none."""
        g = self._core.markov_parameters()
        if g is None:
            raise ValueError("G: is time-varying; it has no Markov parameters (use to_dense)")
        return g if (self.inputs, self.outputs) == (1, 1) else g.reshape(-1, self.outputs, self.inputs)

    @property
    def is_time_varying(self) -> bool:
        """True for the operator of a time-varying plant."""
        return bool(self._core.time_varying)

    def _apply(self, x: FloatArray, transpose: bool) -> FloatArray:
        try:
            return self._core.rmatvec(x) if transpose else self._core.matvec(x)
        except FloatingPointError as exc:  # name the operand whose product overflowed
            raise FloatingPointError(f"v: {exc}") from None

    def to_dense(self) -> FloatArray:
        """The (N·p)×(N·m) matrix (time-major stacking); ``MemoryError`` beyond
        ``DENSE_MAX_DIM`` rows or columns."""
        return self._core.to_dense()

    def __repr__(self) -> str:
        shape = "" if (self.inputs, self.outputs) == (1, 1) else f", inputs={self.inputs}, outputs={self.outputs}"
        return f"poilc_rs.LiftedOperator(n={self.horizon}{shape}, method={self.method!r})"


__all__ = ["DENSE_MAX_DIM", "LiftedOperator", "UnstablePlantWarning", "warn_if_unstable"]
