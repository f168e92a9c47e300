"""The trial loop and the hardware learner, backed by the Rust core (paper eqs. 12, 19, 21, 31,
37, 61).

Trial j applies U_j to the *plant*, measures Y_j = G_plant U_j + d + Q_j (d the free response
from ``x0``, Q_j the measurement noise), forms E_j = r − Y_j, and the law — which knows only the
*model* G (and its constants S², λ_max, λ_min) — makes U_{j+1}. ``plant`` defaults to the model;
they differ in the paper's uncertainty cases (eqs. 49–52).
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np

from . import _core
from ._history import CERTIFICATE_RTOL, DIVERGENCE_FACTOR, TrialHistory, check_tol, check_trials
from ._validation import FloatArray, as_vector
from .laws import LAW_TYPES, AdaptiveWeightPOILC, as_constants, check_law, dense_constants
from .lifted import LiftedOperator
from .noise import as_noise, as_seed, check_noise, core_noise
from .plant import StateSpace, as_state_space


def _operator(system: Any, n: int, name: str) -> LiftedOperator:
    if isinstance(system, LiftedOperator):
        if system.dim != n:
            raise ValueError(f"reference: has length {n}, but the {name} has N = {system.dim}")
        return system
    if isinstance(system, StateSpace) or all(hasattr(system, k) for k in "ABCD"):
        return LiftedOperator.from_plant(as_state_space(system, name), n)
    raise TypeError(f"{name}: expected a StateSpace or a LiftedOperator, got {type(system).__name__}")


def _free_response(plant: Any, x0: Any, n: int) -> FloatArray:
    if isinstance(plant, LiftedOperator):
        if x0 is not None:
            raise ValueError("x0: needs a state-space plant (a LiftedOperator has no initial state)")
        return np.zeros(n)
    return as_state_space(plant, "plant").free_response(x0, n)


def plant_constants(model: LiftedOperator, bounds: Any) -> Tuple[float, float, float]:
    """(S², λ_max(G+Gᵀ), λ_min(G+Gᵀ)) of the model: from ``bounds`` when given, else from
    ``poilc_rs.spectral_bounds`` when available, else by dense ``numpy.linalg`` (small N)."""
    if bounds is not None:
        return as_constants(bounds)
    import poilc_rs

    spectral = getattr(poilc_rs, "spectral_bounds", None)
    if spectral is not None:  # the spectral helper's module, once merged
        return as_constants(spectral(model))
    from .reference.plant import lower_toeplitz

    return dense_constants(lower_toeplitz(model.markov_parameters))


def _core_law(law: Any, model: LiftedOperator, bounds: Any) -> Tuple[Any, Optional[Tuple[float, float, float]]]:
    law = check_law(law)
    constants = plant_constants(model, bounds) if isinstance(law, AdaptiveWeightPOILC) else None
    kind, params = law._spec(constants)
    return _core.Law(kind, params, law.u_max), constants


def _array(value: Any) -> Optional[FloatArray]:
    return None if value is None else np.asarray(value)


def run_trials(
    model: Any,
    reference: Any,
    law: Any,
    trials: int,
    x0: Any = None,
    plant: Any = None,
    noise: Any = None,
    tol: Optional[float] = None,
    seed: int = 0,
    bounds: Any = None,
    u0: Any = None,
    record_outputs: bool = False,
) -> TrialHistory:
    """Runs up to ``trials`` learning updates (trials + 1 measured trials) in Rust with the GIL
    released, and returns a :class:`TrialHistory`.

    * ``model``: what the law knows, a :class:`StateSpace` (G over N = len(reference) samples)
      or a :class:`LiftedOperator`; ``plant``: what produces the output (default the model).
    * ``x0``: the plant's initial state (default zero; d = free response, eq. 12).
    * ``noise``: None, a :mod:`poilc_rs.noise` object (situations 1–3 of §4.2), or an array (1-D:
      the same every trial, 2-D: row j in trial j). ``seed`` seeds :class:`GaussianNoise`.
    * ``tol``: stop when ‖E_j‖ ≤ tol. The run also stops at ‖E_j‖ = 0, when the adaptive law's
      F_j = 0, or as "diverged" when ‖E_j‖ > ``DIVERGENCE_FACTOR`` (1e6) · ‖E_0‖ or an output is
      not finite; the history never holds NaN or inf.
    * ``bounds``: the model's (S², λ_max, λ_min) for the adaptive law (see :mod:`poilc_rs.laws`).
    * ``u0``: U_0 (default zero); ``record_outputs``: keep every Y_j.
    """
    law = check_law(law)
    trials = check_trials(trials)
    tol = check_tol(tol)
    seed = as_seed(seed)
    r = as_vector(reference, "reference")
    n = r.shape[0]
    G = _operator(model, n, "model")
    plant = model if plant is None else plant
    Gp = _operator(plant, n, "plant")
    d = _free_response(plant, x0, n)
    noise = as_noise(noise)
    check_noise(noise, n, trials)
    u0 = None if u0 is None else as_vector(u0, "u0", n)
    core_law, _ = _core_law(law, G, bounds)
    kind, params = core_noise(noise, seed)
    out = _core.run_trials_core(
        G._core, Gp._core, d, r, core_law, trials, u0, kind, params, tol, bool(record_outputs)
    )
    outputs = out["outputs"]
    return TrialHistory(
        error_norm=out["error_norm"],
        beta=_array(out["beta"]),
        rho_squared=_array(out["rho_squared"]),
        cost=_array(out["cost"]),
        f=_array(out["f"]),
        psi=_array(out["psi"]),
        phi=_array(out["phi"]),
        ratio=out["ratio"],
        lemma_held=None if out["lemma_held"] is None else np.asarray(out["lemma_held"], dtype=bool),
        theorem_held=np.asarray(out["theorem_held"], dtype=bool),
        stop_reason=str(out["stop"]),
        final_input=out["final_input"],
        final_output=out["final_output"],
        final_error=out["final_error"],
        outputs=None if outputs is None else outputs.reshape(-1, n),
    )


LEARNER_FORMAT = "poilc_rs.Learner"
LEARNER_VERSION = 1


class Learner:
    """Trial-by-trial learning for hardware: apply :meth:`next_input` (U_j) to the real system,
    hand the measured Y_j to :meth:`update`, repeat. The state (trial index, U_j, F_j) can be
    saved with :meth:`save` and restored with :meth:`load`.

    ``Learner(model, reference, law, bounds=None, u0=None)``; ``model`` a StateSpace or a
    LiftedOperator, as in :func:`run_trials`.
    """

    def __init__(self, model: Any, reference: Any, law: Any, bounds: Any = None, u0: Any = None):
        self._law = check_law(law)
        self._reference = as_vector(reference, "reference")
        self._reference.setflags(write=False)
        n = self._reference.shape[0]
        self._model = _operator(model, n, "model")
        core_law, self._constants = _core_law(self._law, self._model, bounds)
        self._core = _core.Learner(self._model._core, self._reference, core_law,
                                   None if u0 is None else as_vector(u0, "u0", n))

    @property
    def law(self) -> Any:
        return self._law

    @property
    def trial(self) -> int:
        """j, the index of the coming trial."""
        return int(self._core.trial)

    def next_input(self) -> FloatArray:
        """U_j, the input to apply in the coming trial."""
        return self._core.next_input()

    def update(self, measured_output: Any) -> Dict[str, Any]:
        """Takes the measured Y_j, forms E_j = r − Y_j and moves to U_{j+1}. Returns ‖E_j‖ and
        the law's β_{j+1}, ρ²_{j+1}, J, F_j, Ψ_j, Φ_j (None where undefined) and ``f_zero``
        (True when F_j = 0 stopped the adaptive law: the input did not change)."""
        y = as_vector(measured_output, "measured_output", self._reference.shape[0])
        return dict(self._core.update(y))

    def save(self, path: Union[str, os.PathLike]) -> None:
        """Writes the state to an ``.npz`` file (format version 1)."""
        law = {"class": type(self._law).__name__, "fields": {k: getattr(self._law, k) for k in self._law.__dataclass_fields__}}
        np.savez(
            path,
            format=np.array(LEARNER_FORMAT),
            version=np.array(LEARNER_VERSION),
            law=np.array(json.dumps(law)),
            constants=np.array(self._constants if self._constants is not None else [], dtype=np.float64),
            reference=self._reference,
            markov=self._model.markov_parameters,
            trial=np.array(self.trial),
            input=self.next_input(),
            f_current=np.array(float(self._core.f_current)),
        )

    @classmethod
    def load(cls, path: Union[str, os.PathLike], model: Any) -> "Learner":
        """Restores a learner saved by :meth:`save` for the same ``model`` (checked by its
        Markov parameters). Raises ``ValueError`` naming ``state`` (and the field) for a corrupt,
        truncated, foreign or wrong-version file, and ``OSError`` (``FileNotFoundError``, …)
        when the file cannot be opened at all."""
        try:
            with np.load(path, allow_pickle=False) as data:
                fields = {k: data[k] for k in data.files}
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
        reference = _saved_floats(fields, "reference", ndim=1)
        markov = _saved_floats(fields, "markov", ndim=1)
        trial = _saved_int(fields, "trial")
        if trial < 0:
            raise ValueError(f"state.trial: trial index {trial} is negative")
        u = _saved_floats(fields, "input", ndim=1)
        if u.shape != reference.shape:
            raise ValueError(f"state.input: has length {u.shape[0]}, expected {reference.shape[0]}")
        f_current = _saved_floats(fields, "f_current", ndim=0)
        try:
            op = _operator(model, reference.shape[0], "model")
        except ValueError as exc:
            raise ValueError(f"state: was saved for a different model ({exc})") from None
        if markov.shape != op.markov_parameters.shape or not np.array_equal(markov, op.markov_parameters):
            raise ValueError("state: was saved for a different model (Markov parameters differ)")
        try:
            learner = cls(op, reference, law, bounds=bounds if isinstance(law, AdaptiveWeightPOILC) else None)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"state: the saved values are inconsistent ({exc})") from None
        learner._core.restore(trial, u, float(f_current))
        return learner


def _saved_field(fields: Dict[str, np.ndarray], key: str, kinds: str, what: str) -> np.ndarray:
    value = fields[key]
    if not isinstance(value, np.ndarray) or value.dtype.kind not in kinds:
        raise ValueError(f"state.{key}: expected {what}, got dtype {getattr(value, 'dtype', type(value).__name__)}")
    return value


def _saved_text(fields: Dict[str, np.ndarray], key: str) -> str:
    value = _saved_field(fields, key, "U", "a string")
    if value.shape != ():
        raise ValueError(f"state.{key}: expected one string, got shape {value.shape}")
    return str(value)


def _saved_int(fields: Dict[str, np.ndarray], key: str) -> int:
    value = _saved_field(fields, key, "iu", "an integer")
    if value.shape != ():
        raise ValueError(f"state.{key}: expected one integer, got shape {value.shape}")
    return int(value)


def _saved_floats(fields: Dict[str, np.ndarray], key: str, ndim: int) -> FloatArray:
    value = _saved_field(fields, key, "fiu", "real numbers")
    if value.ndim != ndim:
        raise ValueError(f"state.{key}: expected a {ndim}-D array, got shape {value.shape}")
    value = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(value)):
        raise ValueError(f"state.{key}: holds a non-finite value")
    if ndim == 1 and key in ("reference", "input", "markov") and value.size == 0:
        raise ValueError(f"state.{key}: is empty")
    return value


__all__ = ["CERTIFICATE_RTOL", "DIVERGENCE_FACTOR", "Learner", "TrialHistory", "run_trials"]
