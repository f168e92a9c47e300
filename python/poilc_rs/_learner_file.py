"""The saved-state file of a hardware learner, shared by :class:`poilc_rs.Learner` and its
reference twin :class:`poilc_rs.reference.Learner` (format version 1, an ``.npz`` without
pickles): the law, the model's constants, the reference, the model's Markov parameters (to
refuse a different model on load), the trial index j, U_j and F_j. A model-free learner adds its
mid-update state (:data:`MODEL_FREE_KEYS`): the kind of the coming measurement, the trial's Y_j
(between experiments), the last measured gradient g_j, the conjugate direction p_j and
‖g_{j−1}‖² (conjugate gradient) and the experiment count, so that a learner saved between two
experiments continues exactly where it stopped. Files without them (older, or another law)
load as before."""

from __future__ import annotations

import json
import os
from typing import Any, Literal

import numpy as np
from typing_extensions import Self

from ._types import System
from ._validation import FloatArray
from .laws import LAW_TYPES, AdaptiveWeightPOILC

LEARNER_FORMAT = "poilc_rs.Learner"
LEARNER_VERSION = 1

RECORD_KEYS = (
    "error_norm",
    "f_zero",
    "limits_infeasible",
    "message",
    "beta",
    "rho_squared",
    "cost",
    "f",
    "psi",
    "phi",
    "experiment",
    "experiments",
)
"""The keys of the record :meth:`update` returns."""

ExperimentKind = Literal["trial", "adjoint", "step"]
"""What a learner's :meth:`next_input` is for (``Learner.next_experiment``): the trial proper, or
the adjoint or step experiment of a model-free update (eq. M4 of ``rust/filters/model_free.rs``)."""

EXPERIMENT_KINDS: tuple[str, ...] = ("trial", "adjoint", "step")
"""The values of :data:`ExperimentKind`, in order."""

MODEL_FREE_KEYS = (
    "mf_experiment",
    "mf_trial_output",
    "mf_gradient",
    "mf_direction",
    "mf_previous_g2",
    "mf_experiments",
)
"""The fields a saved model-free learner adds (``mf_previous_g2`` empty before the first
conjugate-gradient update)."""


class LearnerFile:
    """Save/load for a learner. Subclasses provide ``__init__(model, reference, law, bounds=,
    u0=)``, ``law``, ``trial``, ``next_input()`` and the three hooks below."""

    _law: Any
    _reference: FloatArray
    _constants: tuple[float, float, float] | None

    @property
    def law(self) -> Any:
        return self._law

    @property
    def trial(self) -> int:  # pragma: no cover - overridden
        raise NotImplementedError

    def next_input(self) -> FloatArray:  # pragma: no cover - overridden
        raise NotImplementedError

    def _model_markov(self) -> FloatArray:  # pragma: no cover - overridden
        """The model's fingerprint, :func:`model_fingerprint`."""
        raise NotImplementedError

    def _f_current(self) -> float:  # pragma: no cover - overridden
        """F_j for the coming update (adaptive law; 0 otherwise)."""
        raise NotImplementedError

    def _restore(self, trial: int, u: FloatArray, f_current: float) -> None:  # pragma: no cover
        raise NotImplementedError

    def _trial_input(self) -> FloatArray:
        """U_j (what ``next_input`` gives except during a model-free update's experiments)."""
        return self.next_input()

    def _saved_model_free(self) -> dict[str, Any] | None:
        """The mid-update state of a model-free learner (keys as :data:`MODEL_FREE_KEYS` without
        ``mf_``), or None."""
        return None

    def _restore_model_free(self, saved: dict[str, Any]) -> None:  # pragma: no cover
        raise NotImplementedError

    def save(self, path: str | os.PathLike) -> None:
        """Writes the state to an ``.npz`` file (format version 1), also between the experiments
        of a model-free update."""
        law = {
            "class": type(self._law).__name__,
            # array-valued fields (a gain matrix, weight matrices) as nested lists
            "fields": {k: _jsonable(getattr(self._law, k)) for k in self._law.__dataclass_fields__},
        }
        extra: dict[str, np.ndarray] = {}
        mf = self._saved_model_free()
        if mf is not None:
            g2 = mf["previous_g2"]
            extra = {
                "mf_experiment": np.array(str(mf["experiment"])),
                "mf_trial_output": np.asarray(mf["trial_output"], dtype=np.float64),
                "mf_gradient": np.asarray(mf["gradient"], dtype=np.float64),
                "mf_direction": np.asarray(mf["direction"], dtype=np.float64),
                "mf_previous_g2": np.array([] if g2 is None else [float(g2)], dtype=np.float64),
                "mf_experiments": np.array(int(mf["experiments"])),
            }
        np.savez(
            path,
            format=np.array(LEARNER_FORMAT),
            version=np.array(LEARNER_VERSION),
            law=np.array(json.dumps(law)),
            constants=np.array(self._constants if self._constants is not None else [], dtype=np.float64),
            reference=self._reference,
            markov=self._model_markov(),
            trial=np.array(self.trial),
            input=self._trial_input(),
            f_current=np.array(float(self._f_current())),
            **extra,  # type: ignore[arg-type]  # numpy's stub types **kwds as allow_pickle's bool
        )

    @classmethod
    def load(cls, path: str | os.PathLike, model: System | None = None) -> Self:
        """Restores a learner saved by :meth:`save` for the same ``model`` (checked by
        :func:`model_fingerprint`: its Markov parameters, or a time-varying G's first block
        column). Raises ``TypeError`` naming ``model`` when none is given, ``ValueError`` naming
        ``state`` (and the field) for a corrupt, truncated, foreign or wrong-version file, and
        ``OSError`` (``FileNotFoundError``, …) when the file cannot be opened at all."""
        if model is None:
            raise TypeError(
                f"model: {cls.__name__}.load needs the model the learner was saved for (a StateSpace, "
                "TimeVaryingStateSpace or LiftedOperator); a saved state holds its fingerprint, not the model"
            )
        try:
            with np.load(path, allow_pickle=False) as data:
                fields: dict[str, Any] = {k: data[k] for k in data.files}
        except (FileNotFoundError, IsADirectoryError, PermissionError):
            raise
        except Exception as exc:
            raise ValueError(f"state: could not read {os.fspath(path)!r} as a saved Learner ({exc})") from None
        if not isinstance(fields, dict) or not fields:
            raise ValueError(f"state: {os.fspath(path)!r} is not a saved Learner (no fields)")
        required = ("format", "version", "law", "constants", "reference", "markov", "trial", "input", "f_current")
        missing = [k for k in required if k not in fields]
        if missing:
            raise ValueError(f"state: not a saved Learner (missing {', '.join(missing)})")
        if _saved_text(fields, "format") != LEARNER_FORMAT:
            raise ValueError(f"state: not a saved Learner (format {_saved_text(fields, 'format')!r})")
        version = _saved_int(fields, "version")
        if version != LEARNER_VERSION:
            raise ValueError(f"state: format version {version} is not supported (expected {LEARNER_VERSION})")
        try:
            spec = json.loads(_saved_text(fields, "law"))
            law_type = {t.__name__: t for t in LAW_TYPES}[spec["class"]]
            law = law_type(**spec["fields"])
        except Exception as exc:
            raise ValueError(f"state: the saved law is corrupt ({exc})") from None
        constants = _saved_floats(fields, "constants", ndim=1)
        if constants.size not in (0, 3):
            raise ValueError(f"state.constants: expected 0 or 3 values, got {constants.size}")
        bounds = tuple(float(c) for c in constants) if constants.size == 3 else None
        if isinstance(law, AdaptiveWeightPOILC) and bounds is None:
            raise ValueError("state.constants: the saved adaptive law has no plant constants")
        reference = _saved_floats(fields, "reference", ndim=(1, 2))
        markov = _saved_floats(fields, "markov", ndim=1)
        trial = _saved_int(fields, "trial")
        if trial < 0:
            raise ValueError(f"state.trial: trial index {trial} is negative")
        u = _saved_floats(fields, "input", ndim=(1, 2))
        if u.shape[0] != reference.shape[0]:
            raise ValueError(f"state.input: has {u.shape[0]} samples, expected {reference.shape[0]} (the reference's)")
        f_current = float(_saved_floats(fields, "f_current", ndim=0))
        try:
            learner = cls(model, reference, law, bounds=bounds if isinstance(law, AdaptiveWeightPOILC) else None)  # type: ignore[call-arg]
        except ValueError as exc:
            raise ValueError(f"state: does not fit this model ({exc})") from None
        own = learner._model_markov()
        if markov.shape != own.shape or not np.array_equal(markov, own):
            raise ValueError("state: was saved for a different model (Markov parameters differ)")
        learner._restore(trial, u, f_current)
        if "mf_experiment" in fields:
            learner._restore_model_free(_saved_model_free(fields))
        return learner


def _saved_model_free(fields: dict[str, Any]) -> dict[str, Any]:
    """The model-free fields of a saved learner, checked (``ValueError`` naming ``state.…``)."""
    missing = [k for k in MODEL_FREE_KEYS if k not in fields]
    if missing:
        raise ValueError(f"state: a model-free learner's state is incomplete (missing {', '.join(missing)})")
    kind = _saved_text(fields, "mf_experiment")
    if kind not in EXPERIMENT_KINDS:
        raise ValueError(f"state.mf_experiment: is {kind!r}, expected one of {', '.join(EXPERIMENT_KINDS)}")
    previous = _saved_floats(fields, "mf_previous_g2", ndim=1)
    if previous.size > 1:
        raise ValueError(f"state.mf_previous_g2: expected 0 or 1 values, got {previous.size}")
    experiments = _saved_int(fields, "mf_experiments")
    if experiments < 0:
        raise ValueError(f"state.mf_experiments: experiment count {experiments} is negative")
    return {
        "experiment": kind,
        "trial_output": _saved_floats(fields, "mf_trial_output", ndim=1),
        "gradient": _saved_floats(fields, "mf_gradient", ndim=1),
        "direction": _saved_floats(fields, "mf_direction", ndim=1),
        "previous_g2": float(previous[0]) if previous.size else None,
        "experiments": experiments,
    }


def _jsonable(value: Any) -> Any:
    """A law field as JSON holds it: arrays as nested lists, a filter's (num, den) pair as a list
    of two lists (the law converts them back)."""
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value.tolist() if isinstance(value, np.ndarray) else value


def _saved_field(fields: dict[str, Any], key: str, kinds: str, what: str) -> np.ndarray:
    value = fields[key]
    if not isinstance(value, np.ndarray) or value.dtype.kind not in kinds:
        raise ValueError(f"state.{key}: expected {what}, got dtype {getattr(value, 'dtype', type(value).__name__)}")
    return value


def _saved_text(fields: dict[str, Any], key: str) -> str:
    value = _saved_field(fields, key, "U", "a string")
    if value.shape != ():
        raise ValueError(f"state.{key}: expected one string, got shape {value.shape}")
    return str(value)


def _saved_int(fields: dict[str, Any], key: str) -> int:
    value = _saved_field(fields, key, "iu", "an integer")
    if value.shape != ():
        raise ValueError(f"state.{key}: expected one integer, got shape {value.shape}")
    return int(value)


def _saved_floats(fields: dict[str, Any], key: str, ndim: int | tuple[int, ...]) -> FloatArray:
    value = _saved_field(fields, key, "fiu", "real numbers")
    allowed = (ndim,) if isinstance(ndim, int) else ndim
    if value.ndim not in allowed:
        what = " or ".join(f"{d}-D" for d in allowed)
        raise ValueError(f"state.{key}: expected a {what} array, got shape {value.shape}")
    value = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(value)):
        raise ValueError(f"state.{key}: holds a non-finite value")
    if key in ("reference", "input", "markov") and value.size == 0:
        raise ValueError(f"state.{key}: is empty")
    return value


def model_fingerprint(G: Any) -> FloatArray:
    """What a saved learner checks its model by: the Markov parameters g_l … g_(l+N−1) of a
    time-invariant G, flat; for a time-varying G its first block column (the responses to the m
    inputs of sample 0), flat and row-major."""
    if not G.is_time_varying:
        return np.ravel(G.markov_parameters)
    m = int(G.inputs)
    unit = np.zeros((int(G.shape[1]), m))
    unit[:m, :m] = np.eye(m)
    return np.ascontiguousarray(G @ unit).ravel() if m > 1 else np.ravel(G @ unit[:, 0])


__all__ = [
    "EXPERIMENT_KINDS",
    "LEARNER_FORMAT",
    "LEARNER_VERSION",
    "MODEL_FREE_KEYS",
    "RECORD_KEYS",
    "ExperimentKind",
    "LearnerFile",
    "model_fingerprint",
]
