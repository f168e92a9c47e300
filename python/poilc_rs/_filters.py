"""The filters of the filter laws (L and Q of :class:`poilc_rs.FilteredILC`), as given by a user:
a number, a pair ``(num, den)`` or a discrete single-input single-output system, normalised to
one form, transfer-function coefficients in descending powers of z (eq. L4 of
``rust/filters/filter.rs``; the convention of MATLAB ``tf``, ``scipy.signal.dlti`` and
python-control).

A state-space system is converted by ``scipy.signal.ss2tf``, which is exact in exact arithmetic
and well conditioned for the low orders of learning filters. Properness and finiteness are
checked by the core when the law is built, with errors naming the argument.
"""

from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np

from ._plant_base import StateSpaceBase, _system_dt
from ._validation import FloatArray, as_float, as_float_array

Coefficients = tuple[FloatArray, FloatArray]
"""(num, den) of a filter, read-only 1-D float64 arrays, descending powers of z."""

FilterLike: TypeAlias = Any
"""What a filter argument takes: a number, a pair (num, den) of array-likes, or a discrete SISO
system object (:class:`poilc_rs.StateSpace`, scipy.signal, python-control); a law stores it as
:data:`Coefficients` (the alias is ``Any`` because the system objects are duck-typed)."""


def _frozen(value: Any, name: str, part: str) -> FloatArray:
    """The ``part`` ("numerator", "denominator") of filter ``name`` as a read-only 1-D array;
    errors name ``name`` first, then the part."""
    try:
        array = np.atleast_1d(as_float_array(value, name))
    except (TypeError, ValueError) as exc:
        detail = str(exc).removeprefix(f"{name}: ")
        raise type(exc)(f"{name}: the {part}: {detail}") from None
    if array.ndim != 1:
        raise ValueError(f"{name}: the {part} must be 1-D, got shape {array.shape}")
    array = array.copy()
    array.setflags(write=False)
    return array


def _system_coefficients(system: Any, name: str) -> tuple[Any, Any]:
    """(num, den) of a discrete SISO system object (state space or transfer function)."""
    kind = type(system).__name__
    if not isinstance(system, StateSpaceBase) and _system_dt(system) is None:
        raise ValueError(
            f"{name}: the {kind} is continuous-time; a learning filter acts on samples, so discretise it "
            "first (scipy.signal.cont2discrete, control.c2d)"
        )
    if all(hasattr(system, k) for k in "ABCD"):
        from scipy.signal import ss2tf

        A, B, C, D = (np.atleast_2d(np.asarray(getattr(system, k), dtype=np.float64)) for k in "ABCD")
        if B.shape[1] != 1 or C.shape[0] != 1:
            raise ValueError(
                f"{name}: a filter has one input and one output; the {kind} has {B.shape[1]} and {C.shape[0]}"
            )
        num, den = ss2tf(A, B, C, D)
        return num[0], den
    num, den = system.num, system.den
    if isinstance(num, list) and num and isinstance(num[0], list):  # python-control: p×m lists
        if len(num) != 1 or len(num[0]) != 1:
            raise ValueError(f"{name}: a filter has one input and one output; the {kind} is {len(num)}×{len(num[0])}")
        return num[0][0], den[0][0]
    return num, den


def as_filter(value: Any, name: str) -> Coefficients | None:
    """``value`` as (num, den): None stays None; a number k is the static gain k/1; a pair
    ``(num, den)`` of coefficient sequences is taken as given; a discrete system with ``A, B, C,
    D`` or ``num, den`` (ours, scipy.signal, python-control) is converted. ``TypeError`` or
    ``ValueError`` naming ``name`` otherwise."""
    if value is None:
        return None
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        return _frozen([as_float(value, name)], name, "gain"), _frozen([1.0], name, "denominator")
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise ValueError(
                f"{name}: expected a number, a pair (num, den) or a discrete system, got a sequence of "
                f"{len(value)} items"
            )
        return _frozen(value[0], name, "numerator"), _frozen(value[1], name, "denominator")
    if all(hasattr(value, k) for k in "ABCD") or (hasattr(value, "num") and hasattr(value, "den")):
        num, den = _system_coefficients(value, name)
        return _frozen(num, name, "numerator"), _frozen(den, name, "denominator")
    raise TypeError(f"{name}: expected a number, a pair (num, den) or a discrete system, got {type(value).__name__}")


__all__ = ["Coefficients", "FilterLike", "as_filter"]
