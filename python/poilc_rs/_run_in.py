"""Run-in windows: the input starts before the command (eq. T1 of ``rust/trials.rs``).

A non-minimum-phase plant cannot follow a command from its first sample without an input that
starts earlier (its stable inverse is anti-causal); within a horizon that starts with the
command, the laws that minimise the error stall on a plateau. The standard remedy is a run-in:
the horizon is extended by s samples before the command, the error there does not count, and
the input is free to move ahead of the command.

:func:`with_run_in` makes such a reference; its notes say what each function and law does
with it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_count, as_float_array

#: The laws whose error weight field a run-in zeroes, and the field's name.
_ERROR_WEIGHT_FIELDS: dict[str, str] = {
    "GradientILC": "error_weight",
    "GradientPOILC": "error_weight",
    "ModelFreeILC": "error_weight",
    "NormOptimalILC": "Q",
    "ConstrainedILC": "Q",
}


@dataclass(frozen=True, eq=False)
class RunIn:
    """A command with a run-in window of ``samples`` samples before it (see :func:`with_run_in`).

    Attributes
    ----------
    command : numpy.ndarray, shape (N,) or (N, p)
        The command r over the N samples whose error counts (read-only).
    samples : int
        s ≥ 1, the run-in samples before the command.
    """

    command: FloatArray
    samples: int

    @property
    def horizon(self) -> int:
        """s + N, the samples of a trial."""
        return self.samples + int(self.command.shape[0])

    @property
    def signal(self) -> FloatArray:
        """The reference over the whole horizon, (s + N,) or (s + N, p): r(0) over the run-in,
        then the command (a new array)."""
        head = np.repeat(self.command[:1], self.samples, axis=0)
        return np.concatenate([head, self.command])

    def command_part(self, signal: ArrayLike) -> FloatArray:
        """The command samples of a signal over the whole horizon (rows s … s + N − 1)."""
        return np.asarray(signal)[self.samples :]

    def law(self, law: Any) -> Any:
        """``law`` with its error weight 0 over the run-in (the laws of the module notes; any
        other law is returned as it is). The weight given to the law may span the command (N
        samples: the run-in's zeros are prepended), the whole horizon (s + N: it must be 0 over
        the run-in) or be a number, None (1) or, for :class:`~poilc_rs.NormOptimalILC`, a (k, k)
        matrix (repeated per sample)."""
        name = _ERROR_WEIGHT_FIELDS.get(type(law).__name__)
        if name is None:
            return law
        weight = _zero_run_in(getattr(law, name), name, self.samples, int(self.command.shape[0]))
        return dataclasses.replace(law, **{name: weight})


def _zero_run_in(value: Any, name: str, samples: int, command: int) -> FloatArray:
    """A per-sample error weight over s + N samples, 0 over the first s (see :meth:`RunIn.law`)."""
    array = np.asarray(1.0 if value is None else value, dtype=np.float64)
    if array.ndim in (0, 2):  # one number or one (k, k) matrix for every command sample
        block = np.broadcast_to(array, (command, *array.shape))
    elif array.shape[0] == command:
        block = array
    elif array.shape[0] == samples + command:
        if np.any(array[:samples] != 0.0):
            raise ValueError(
                f"{name}: spans the whole horizon ({samples + command} samples) but is not 0 over the "
                f"run-in's first {samples} samples; give it over the command's {command} samples instead"
            )
        return np.array(array)
    else:
        raise ValueError(
            f"{name}: has {array.shape[0]} samples; with a run-in of {samples} samples give one value per "
            f"command sample ({command}), per sample of the whole horizon ({samples + command}) or a number"
        )
    return np.concatenate([np.zeros((samples, *block.shape[1:])), block])


def with_run_in(reference: ArrayLike, samples: int) -> RunIn:
    """The command ``reference`` with a run-in of ``samples`` samples before it.

    Pass the result as the ``reference`` of :func:`poilc_rs.run_trials` (or its reference twin,
    or :func:`poilc_rs.sweep`): the trial horizon becomes s + N samples, the reference is held at
    the command's first value r(0) over the run-in, the error weight of the laws that take one is
    0 there, and the history's error norms are over the N command samples (eq. T1 of
    ``rust/trials.rs``; the notes say what each law does with it).

    Parameters
    ----------
    reference : array_like, shape (N,) or (N, p)
        The command (one row per sample; 1-D for one output).
    samples : int
        s ≥ 1, the run-in samples before the command.

    Returns
    -------
    RunIn
        The command and s; ``RunIn.signal`` is the reference over the whole horizon.

    Raises
    ------
    TypeError, ValueError
        Naming ``reference`` (not real, not finite, empty, more than 2-D) or ``samples`` (not a
        positive integer).

    Notes
    -----
    The functions that take a reference (:func:`poilc_rs.run_trials`, its reference twin,
    :func:`poilc_rs.sweep`) recognise a :class:`RunIn` and

    * run the extended horizon of s + N samples, the reference held at the command's first value
      r(0) over the run-in (every other signal — ``u0``, ``disturbance``, the noise, the weights —
      spans the whole horizon, and the returned input and output signals do too);
    * give the laws with an error weight (``error_weight`` of :class:`~poilc_rs.GradientILC`,
      :class:`~poilc_rs.GradientPOILC`, :class:`~poilc_rs.ModelFreeILC`; ``Q`` of
      :class:`~poilc_rs.NormOptimalILC` and :class:`~poilc_rs.ConstrainedILC`) a weight of 0 over
      the run-in (:meth:`RunIn.law`);
    * report every error norm of the :class:`~poilc_rs.TrialHistory` over the command samples
      only (``TrialHistory.run_in`` = s): ``error_norm``, ``ratio``, ``theorem_held``, ``tol`` and
      the divergence test. The law's own quantities that use the whole error (Φ_j, Ψ_j, the
      Lemma of eq. 31) stay whole-horizon.

    The laws without an error weight (P-type, Owens–Feng, adaptive-weight, filter and
    inverse-model ILC) run unchanged: the run-in's error — the output against the held value
    r(0) — then counts in their update, which pulls the run-in's output to r(0) instead of
    leaving the input free there. The :class:`~poilc_rs.Learner` refuses a run-in (give it
    ``RunIn.signal`` and ``RunIn.law(law)``; its records are whole-horizon).

    Over the run-in the input is free (it is what the law learns there) and the model, the
    plant, ``x0``, ``u0``, ``disturbance`` and the noise are over the whole horizon: a
    :class:`~poilc_rs.StateSpace` model gets it from the reference's length, a
    :class:`~poilc_rs.LiftedOperator` must have s + N samples. A run-in helps where the law can use
    it: a non-minimum-phase plant whose tracking otherwise stalls (``benches/run_in_hssv.py``
    measures it on the HSSV presets); for a minimum-phase plant it changes little.

    Examples
    --------
    >>> import numpy as np, poilc_rs
    >>> plant = poilc_rs.StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]])
    >>> r = poilc_rs.with_run_in(np.ones(20), 5)
    >>> r.horizon, r.signal.shape
    (25, (25,))
    >>> h = poilc_rs.run_trials(plant, r, poilc_rs.GradientPOILC(w=0.0), 3)
    >>> h.run_in, h.final_input.shape
    (5, (25,))
    """
    command = as_float_array(reference, "reference")
    if command.ndim not in (1, 2):
        raise ValueError(f"reference: expected (N,) or (N, p), got shape {command.shape}")
    count = as_count(samples, "samples")
    command = command.copy()
    command.setflags(write=False)
    return RunIn(command, count)


def split_run_in(reference: Any, law: Any) -> tuple[Any, Any, int]:
    """(reference over the whole horizon, law with the run-in's zero weight, s) for a
    :class:`RunIn`; (reference, law, 0) for anything else."""
    if isinstance(reference, RunIn):
        return reference.signal, reference.law(law), reference.samples
    return reference, law, 0


def refuse_run_in(reference: Any) -> None:
    """``TypeError`` naming ``reference`` for a :class:`RunIn`, which a Learner does not take."""
    if isinstance(reference, RunIn):
        raise TypeError(
            "reference: a Learner takes a plain reference, not a run-in from with_run_in (its records "
            "report whole-horizon norms); give it run_in.signal and the law run_in.law(law) instead"
        )


__all__ = ["RunIn", "refuse_run_in", "split_run_in", "with_run_in"]
