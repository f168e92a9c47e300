"""Measurement noise Q_j added to the output of trial j (eq. 61, paper §4.2).

* Situation 1, the same Q every trial: :class:`FixedNoise` (a vector), or
  :class:`GaussianNoise` with ``same_every_trial=True`` (one seeded draw).
* Situation 2, deterministic and different per trial: :class:`TrialNoise` (a (rows, N) array,
  row j for trial j, rows ≥ trials + 1) or :class:`SinusoidNoise`,
  Q_j(i) = amplitude · sin(2π · frequency · i + phase + j · phase_step), frequency in cycles
  per sample.
* Situation 3, random: :class:`GaussianNoise` (zero mean, given variance), seeded by the ``seed``
  of ``run_trials``. The generator is counter-based, so Rust and the NumPy reference draw the
  same numbers without storing trials × N of them (all arithmetic mod 2⁶⁴)::

      h(x)   = SplitMix64 output for state x
      k_j    = h(h(seed) ^ j)                    (j = 0 when same_every_trial)
      a, b   = h(k_j ^ 2i), h(k_j ^ (2i+1))      (i the sample index)
      u₁     = ((a >> 11) + 1) · 2⁻⁵³,  u₂ = (b >> 11) · 2⁻⁵³
      Q_j(i) = √variance · √(−2 ln u₁) · cos(2π u₂)

  The Rust core evaluates ln and cos with its own branch-free series (``rust/noise.rs``), the
  same bits on every machine and within 2 ulp of NumPy's ``np.log`` and ``np.cos``, which the
  reference uses.

A 1-D array passed as ``noise`` means :class:`FixedNoise`, a 2-D array :class:`TrialNoise`.

Plants with p outputs: the output is stacked time-major (flat entry i = t·p + r for sample t,
channel r) and the noise is indexed by that flat i. :class:`FixedNoise` takes an (N, p) array
(or the flat N·p vector), :class:`TrialNoise` a (rows, N, p) array (or (rows, N·p)), and
:class:`GaussianNoise` a variance per channel (a length-p array): channel r gets
√variance[r] times the same standard draw at flat entry i (one channel: exactly the scalar
draw).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core
from ._validation import FloatArray, as_float, as_float_array, as_vector


@dataclass(frozen=True, eq=False)
class FixedNoise:
    """Situation 1: the same Q added in every trial: a vector (length N, one output) or an
    (N, p) array (p outputs), stored flat, time-major (N·p entries)."""

    values: Any

    def __post_init__(self) -> None:
        if np.ndim(self.values) == 2:
            v = as_float_array(self.values, "noise", ndim=2).ravel()
        else:
            v = as_vector(self.values, "noise")
        v.setflags(write=False)
        object.__setattr__(self, "values", v)


@dataclass(frozen=True, eq=False)
class TrialNoise:
    """Situation 2: row j of a (rows, N) array — or (rows, N, p) for p outputs, stored as
    (rows, N·p), time-major — is added in trial j."""

    values: Any

    def __post_init__(self) -> None:
        if np.ndim(self.values) == 3:
            v = as_float_array(self.values, "noise", ndim=3)
            v = v.reshape(v.shape[0], -1)
        else:
            v = as_float_array(self.values, "noise", ndim=2)
        v.setflags(write=False)
        object.__setattr__(self, "values", v)


@dataclass(frozen=True)
class SinusoidNoise:
    """Situation 2: Q_j(i) = amplitude · sin(2π frequency i + phase + j phase_step)."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    phase_step: float = 0.0

    def __post_init__(self) -> None:
        for name in ("amplitude", "frequency", "phase", "phase_step"):
            object.__setattr__(self, name, as_float(getattr(self, name), f"noise.{name}"))
        core_noise(self, 0)  # the core checks the values


@dataclass(frozen=True, eq=False)
class GaussianNoise:
    """Situation 3 (or 1 with ``same_every_trial``): zero-mean Gaussian of ``variance``, seeded
    by ``run_trials``' ``seed`` with the counter-based generator of this module. ``variance``
    is a number, or a length-p array with one variance per output channel."""

    variance: float | FloatArray
    same_every_trial: bool = False

    def __post_init__(self) -> None:
        if np.ndim(self.variance) == 0:
            object.__setattr__(self, "variance", as_float(self.variance, "noise.variance"))
        else:
            v = as_vector(self.variance, "noise.variance")
            v.setflags(write=False)
            object.__setattr__(self, "variance", v)
        if not isinstance(self.same_every_trial, (bool, np.bool_)):
            raise TypeError("noise.same_every_trial: expected a bool")
        core_noise(self, 0)  # the core checks the variance

    def _key(self) -> tuple[Any, ...]:
        v = self.variance
        return (v.tobytes() if isinstance(v, np.ndarray) else v, bool(self.same_every_trial))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GaussianNoise):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())


Noise = FixedNoise | TrialNoise | SinusoidNoise | GaussianNoise | None


def as_noise(noise: Any) -> Noise:
    """``noise`` as one of the noise classes (arrays: 1-D fixed, 2-D per trial)."""
    if noise is None or isinstance(noise, (FixedNoise, TrialNoise, SinusoidNoise, GaussianNoise)):
        return noise
    array = np.asarray(noise) if not isinstance(noise, (str, bytes)) else None
    if array is not None and array.ndim == 1:
        return FixedNoise(array)
    if array is not None and array.ndim == 2:
        return TrialNoise(array)
    raise TypeError(
        f"noise: expected None, a 1-D or 2-D array, FixedNoise, TrialNoise, SinusoidNoise or "
        f"GaussianNoise, got {type(noise).__name__}"
    )


def check_noise(noise: Noise, n: int, trials: int, channels: int = 1) -> None:
    """The core's checks of the noise against ``n`` = N·p flat output entries (p =
    ``channels``) and ``trials`` updates (lengths, rows, one variance a channel, a sinusoid's
    phase that must not overflow)."""
    core_noise(noise, 0).check(n, trials, channels)


def as_seed(seed: Any) -> int:
    """A seed in [0, 2⁶⁴)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed: expected an integer, got {type(seed).__name__}")
    seed = int(seed)
    if not 0 <= seed < 2**64:
        raise ValueError(f"seed: must be in [0, 2**64), got {seed}")
    return seed


def core_noise(noise: Noise, seed: int) -> _core.Noise:
    """The core's noise (``_core.Noise``), with ``seed`` for :class:`GaussianNoise`."""
    if noise is None:
        return _core.Noise.none()
    if isinstance(noise, FixedNoise):
        return _core.Noise.fixed(noise.values)
    if isinstance(noise, TrialNoise):
        return _core.Noise.per_trial(np.ascontiguousarray(noise.values).ravel(), noise.values.shape[0])
    if isinstance(noise, SinusoidNoise):
        return _core.Noise.sinusoid(noise.amplitude, noise.frequency, noise.phase, noise.phase_step)
    if isinstance(noise.variance, np.ndarray):
        return _core.Noise.gaussian_channels(noise.variance, seed, bool(noise.same_every_trial))
    return _core.Noise.gaussian(noise.variance, seed, bool(noise.same_every_trial))


__all__ = ["FixedNoise", "GaussianNoise", "SinusoidNoise", "TrialNoise"]
