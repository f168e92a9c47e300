"""The types of the public signatures: what a model, a law, a noise model or spectral bounds may
be, and the stop reasons of a run.

Systems from other libraries are accepted by shape, not by class: anything with ``A``, ``B``,
``C``, ``D`` (and optionally ``dt``) attributes, as ``scipy.signal.StateSpace`` and
``control.StateSpace`` have (:class:`SystemLike`), or a transfer function with ``num`` and ``den``
(:class:`TransferFunctionLike`); :class:`poilc_rs.StateSpace` converts both.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from numpy.typing import ArrayLike

from ._history import StopReason
from .laws import Law
from .lifted import LiftedOperator
from .noise import FixedNoise, GaussianNoise, SinusoidNoise, TrialNoise
from .plant import StateSpace, TimeVaryingStateSpace
from .spectral import SpectralBounds


@runtime_checkable
class SystemLike(Protocol):
    """A discrete state-space system of another library: ``A``, ``B``, ``C``, ``D`` (and ``dt``,
    read when present)."""

    @property
    def A(self) -> Any: ...

    @property
    def B(self) -> Any: ...

    @property
    def C(self) -> Any: ...

    @property
    def D(self) -> Any: ...


@runtime_checkable
class TransferFunctionLike(Protocol):
    """A discrete transfer function of another library (scipy, python-control): ``num``, ``den``."""

    @property
    def num(self) -> Any: ...

    @property
    def den(self) -> Any: ...


#: A plant or model: the library's own, or a state-space system or transfer function of another
#: library (converted on entry).
System = LiftedOperator | StateSpace | TimeVaryingStateSpace | SystemLike | TransferFunctionLike

#: A plant that is simulated (no LiftedOperator: it has no state and no free response).
Plant = StateSpace | TimeVaryingStateSpace | SystemLike | TransferFunctionLike

#: A measurement-noise model (situations 1–3 of Sec. 4.2).
Noise = FixedNoise | TrialNoise | SinusoidNoise | GaussianNoise

#: S², λ_max(G + Gᵀ), λ_min(G + Gᵀ) for the adaptive law: computed bounds or three numbers.
Bounds = SpectralBounds | tuple[float, float, float]

__all__ = [
    "ArrayLike",
    "Bounds",
    "Law",
    "Noise",
    "Plant",
    "StopReason",
    "System",
    "SystemLike",
    "TransferFunctionLike",
]
