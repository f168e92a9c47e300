"""Argument conversions shared by the public API and the NumPy reference.

Every public function converts its arguments here, so that the wrong kind of object gets a
``TypeError`` that names the argument before anything reaches the Rust core. The rules on
values (ranges, non-zero weights, option names) live in the core, whose errors name the
argument too; what stays here are the checks that a conversion needs: arrays are read as
C-contiguous finite float64 arrays of the right number of dimensions (integer arrays are
converted, complex ones refused, non-contiguous ones copied), counts must fit an unsigned
integer.
"""

from __future__ import annotations

import numbers
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def as_float_array(value: Any, name: str, ndim: int | None = None, finite: bool = True) -> FloatArray:
    """``value`` as a C-contiguous float64 array with every entry finite.

    Raises ``TypeError`` for complex, boolean, object or string data and ``ValueError`` for a
    wrong number of dimensions, an empty array or a non-finite entry. ``finite=False`` leaves
    the entries to a caller whose Rust core checks them anyway (in one vectorised pass, where
    NumPy's ``min`` and ``max`` take two), and who calls :func:`ensure_finite_array` for the
    message when the core refuses.
    """
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name}: expected an array of real numbers, got a string")
    try:
        array = np.asarray(value)
    except Exception as exc:  # ragged nested sequences and the like
        raise ValueError(f"{name}: could not be read as an array ({exc})") from None
    kind = array.dtype.kind
    if kind == "c":
        raise TypeError(f"{name}: complex values are not supported (dtype {array.dtype})")
    if kind not in "fiu":
        raise TypeError(f"{name}: expected real numbers, got dtype {array.dtype}")
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"{name}: expected a {ndim}-D array, got shape {array.shape}")
    if array.size == 0:
        raise ValueError(f"{name}: is empty")
    array = np.ascontiguousarray(array, dtype=np.float64)
    if finite:
        ensure_finite_array(array, name)
    return array


def ensure_finite_array(array: FloatArray, name: str) -> None:
    """``ValueError`` naming ``name`` and the first entry of ``array`` (by its index in
    ``array``'s shape) that is not finite."""
    # min and max propagate NaN and reach ±inf: two allocation-free reductions decide
    # finiteness exactly (np.isfinite would allocate an N-element mask on every call).
    if not (np.isfinite(array.min()) and np.isfinite(array.max())):
        bad = int(np.flatnonzero(~np.isfinite(array.ravel()))[0])
        index = tuple(int(i) for i in np.unravel_index(bad, array.shape))
        where = str(index[0]) if len(index) == 1 else str(index)
        raise ValueError(f"{name}: entry {where} is {array.ravel()[bad]}; every entry must be finite")


def as_vector(value: Any, name: str, length: int | None = None) -> FloatArray:
    """A finite 1-D float64 vector, optionally of a given ``length``."""
    vector = as_float_array(value, name, ndim=1)
    if length is not None and vector.shape[0] != length:
        raise ValueError(f"{name}: has length {vector.shape[0]}, expected {length}")
    return vector


def as_signal(value: Any, name: str, channels: int, samples: int | None = None, what: str = "channels") -> FloatArray:
    """A lifted signal as an (N, ``channels``) array: one row per sample, time-major.

    A 1-D array means one channel (N samples) and is accepted only when ``channels`` is 1; an
    (N, ``channels``) array is taken as it is. ``samples`` fixes N when given. ``what`` names
    the channels in errors ("inputs", "outputs").
    """
    array = as_float_array(value, name)
    if array.ndim == 1:
        if channels != 1:
            raise ValueError(
                f"{name}: is 1-D with {array.shape[0]} entries, but the plant has {channels} {what}: "
                f"pass an (N, {channels}) array, one row per sample"
            )
        array = array.reshape(-1, 1)
    elif array.ndim != 2 or array.shape[1] != channels:
        raise ValueError(
            f"{name}: has shape {array.shape}, expected (N, {channels}) — N samples of {channels} {what}"
            + (" (or a 1-D array of N samples)" if channels == 1 else "")
        )
    if samples is not None and array.shape[0] != samples:
        raise ValueError(f"{name}: has {array.shape[0]} samples, expected N = {samples}")
    return array


def signal_out(flat: FloatArray, channels: int) -> FloatArray:
    """A flat time-major signal from the core as the API returns it: 1-D for one channel,
    (N, ``channels``) otherwise."""
    return flat if channels == 1 else flat.reshape(-1, channels)


def as_count(value: Any, name: str) -> int:
    """A positive integer number of samples (or trials); ``bool`` is refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected a positive integer, got {type(value).__name__}")
    value = int(value)
    if value <= 0:
        raise ValueError(f"{name}: must be a positive integer, got {value}")
    check_storable(value, name)
    return value


def check_storable(value: int, name: str) -> None:
    """``MemoryError`` naming the argument when a count cannot even index memory (the core
    refuses smaller but still impossible sizes itself, by a fallible allocation)."""
    if value > sys.maxsize:
        raise MemoryError(f"{name}: {value} is too large to be stored (the limit is {sys.maxsize})")


def as_float(value: Any, name: str) -> float:
    """A real number (or 0-d real array) as a float; ``TypeError`` naming ``name`` otherwise.
    Its value is the core's to judge."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        if isinstance(value, numbers.Complex):
            raise TypeError(f"{name}: complex values are not supported")
        if isinstance(value, np.ndarray) and value.shape == ():
            return as_float(value.item(), name)
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    return float(value)


def as_optional_float(value: Any, name: str) -> float | None:
    """``None``, or ``value`` as by :func:`as_float`."""
    return None if value is None else as_float(value, name)


def check_tol(tol: Any) -> float | None:
    """A tolerance (``tol`` of the trial loop and of the spectral bounds) as a float, or
    ``None``; its range is the core's rule (≥ 0 for a stopping tolerance, (0, 1) for a
    bracket's)."""
    return as_optional_float(tol, "tol")


def as_unsigned(value: Any, name: str) -> int:
    """An integer ≥ 0 that fits the core's unsigned counts (``TypeError`` for a non-integer
    or a bool, ``ValueError`` below 0, ``MemoryError`` beyond the address space)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected a non-negative integer, got {type(value).__name__}")
    if int(value) < 0:
        raise ValueError(f"{name}: must be >= 0, got {int(value)}")
    check_storable(int(value), name)
    return int(value)


def check_trials(trials: Any) -> int:
    """The number of updates of a run."""
    return as_unsigned(trials, "trials")


def check_count(n: Any) -> int:
    """The horizon N."""
    return as_count(n, "n")


def as_real(value: Any, name: str, minimum: float | None = None, strict: bool = False) -> float:
    """A finite real number, optionally ``>= minimum`` (``> minimum`` when ``strict``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        if isinstance(value, numbers.Complex):
            raise TypeError(f"{name}: complex values are not supported")
        if isinstance(value, np.ndarray) and value.shape == ():
            return as_real(value.item(), name, minimum, strict)
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value}")
    if minimum is not None:
        if strict and not value > minimum:
            raise ValueError(f"{name}: must be > {minimum:g}, got {value:g}")
        if not strict and not value >= minimum:
            raise ValueError(f"{name}: must be >= {minimum:g}, got {value:g}")
    return value


def as_choice(value: Any, name: str, choices: tuple[str, ...]) -> str:
    """One of the strings ``choices``."""
    if not isinstance(value, str) or value not in choices:
        options = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name}: expected one of {options}, got {value!r}")
    return value


__all__ = [
    "FloatArray",
    "as_choice",
    "as_count",
    "as_float",
    "as_float_array",
    "as_optional_float",
    "as_real",
    "as_signal",
    "as_unsigned",
    "as_vector",
    "check_count",
    "check_storable",
    "check_tol",
    "check_trials",
    "ensure_finite_array",
    "signal_out",
]
