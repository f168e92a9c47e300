"""The matrix-product protocol of the lifted operator G (eq. 14), shared by the Rust-backed
:class:`poilc_rs.LiftedOperator` and its NumPy reference: ``G @ U``, ``G.T @ E``, ``G.shape``.
The numerics live in the subclasses.

G maps N samples of m inputs to N samples of p outputs. Its matrix is (N·p)×(N·m) in the
time-major stacking ``U = [u(0); …; u(N−1)]``: entry (i·p + r, k·m + c) is the response of
output r at lifted sample i to input c at sample k. Operands:

* an (N, m) array is a signal (row t is u(t)); ``G @ U`` is the (N, p) output signal;
* a 1-D array is a stacked vector of N·m entries; ``G @ v`` is the stacked N·p vector (for one
  input and one output, simply N samples);
* any other 2-D array of N·m rows is applied column by column (as scipy's ``LinearOperator``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._validation import FloatArray, as_float_array, ensure_finite_array


class LiftedOperatorBase:
    """The lifted plant G of eq. 14 as a linear operator: ``G @ U``, ``G.T @ E``, ``G.shape``."""

    def _apply(self, x: FloatArray, transpose: bool) -> FloatArray:  # pragma: no cover
        raise NotImplementedError

    @property
    def horizon(self) -> int:  # pragma: no cover
        """N, the number of samples."""
        raise NotImplementedError

    def to_dense(self) -> FloatArray:  # pragma: no cover
        """The (N·p)×(N·m) matrix."""
        raise NotImplementedError

    @property
    def inputs(self) -> int:
        """m, the number of inputs."""
        return 1

    @property
    def outputs(self) -> int:
        """p, the number of outputs."""
        return 1

    @property
    def dim(self) -> int:
        """N, the number of samples (the matrix is (N·p)×(N·m))."""
        return self.horizon

    @property
    def shape(self) -> tuple[int, int]:
        """(N·p, N·m)."""
        return (self.horizon * self.outputs, self.horizon * self.inputs)

    dtype = np.dtype(np.float64)

    #: True when ``_apply`` refuses a non-finite entry itself (the Rust core's vectorised check),
    #: so that :meth:`_product` need not check the operand in NumPy first.
    _apply_checks_finite = False

    def _product(self, other: Any, transpose: bool) -> FloatArray:
        array = as_float_array(other, "v", finite=not self._apply_checks_finite)
        try:
            return self._product_of(array, transpose)
        except ValueError:
            if self._apply_checks_finite:
                ensure_finite_array(array, "v")  # the entry by its index in the operand's shape
            raise

    def _product_of(self, array: FloatArray, transpose: bool) -> FloatArray:
        name = "v"
        n = self.horizon
        into, out = (self.outputs, self.inputs) if transpose else (self.inputs, self.outputs)
        if array.ndim == 1:
            if array.shape[0] != n * into:
                what = f"{n}" if into == 1 else f"N·{into} = {n * into} (a stacked signal; or pass ({n}, {into}))"
                raise ValueError(f"{name}: has length {array.shape[0]}, expected {what}")
            return self._apply(array, transpose)
        if array.ndim == 2 and array.shape == (n, into):
            return self._apply(array.ravel(), transpose).reshape(n, out)
        if array.ndim == 2 and array.shape[0] == n * into:
            return np.column_stack([self._apply(np.ascontiguousarray(c), transpose) for c in array.T])
        raise ValueError(
            f"{name}: has shape {array.shape}, expected a signal ({n}, {into}), a stacked vector ({n * into},) "
            f"or columns ({n * into}, k)"
        )

    def matvec(self, v: Any) -> FloatArray:
        """G v."""
        return self._product(v, False)

    def rmatvec(self, v: Any) -> FloatArray:
        """Gᵀ v."""
        return self._product(v, True)

    def __matmul__(self, other: Any) -> FloatArray:
        return self._product(other, False)

    @property
    def T(self) -> TransposedOperator:
        """Gᵀ as an operator (``G.T @ E``)."""
        return TransposedOperator(self)

    def as_linear_operator(self) -> Any:
        """The operator as a ``scipy.sparse.linalg.LinearOperator`` on stacked vectors (needs
        SciPy)."""
        from scipy.sparse.linalg import LinearOperator

        return LinearOperator(self.shape, matvec=self.matvec, rmatvec=self.rmatvec, dtype=np.float64)


class TransposedOperator:
    """Gᵀ of a lifted operator."""

    def __init__(self, parent: LiftedOperatorBase):
        self._parent = parent

    shape = property(lambda self: self._parent.shape[::-1])
    dtype = np.dtype(np.float64)

    def __matmul__(self, other: Any) -> FloatArray:
        return self._parent._product(other, True)

    @property
    def T(self) -> LiftedOperatorBase:
        return self._parent


__all__ = ["LiftedOperatorBase", "TransposedOperator"]
