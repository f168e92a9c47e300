"""The trial loop and the hardware learner, backed by the Rust core (paper eqs. 12, 19, 21, 31,
37, 61).

Trial j applies U_j to the *plant*, measures Y_j = G_plant U_j + d + Q_j (d the free response
from ``x0``, Q_j the measurement noise), forms E_j = r − Y_j, and the law — which knows only the
*model* G (and its constants S², λ_max, λ_min) — makes U_{j+1}. ``plant`` defaults to the model;
they differ in the paper's uncertainty cases (eqs. 49–52).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._history import CERTIFICATE_RTOL, DIVERGENCE_FACTOR, TrialHistory
from ._learner_file import LearnerFile, model_fingerprint
from ._trial_signals import TrialShape, flat_signal, trial_shape
from ._validation import FloatArray, as_signal, check_tol, check_trials
from .laws import AdaptiveWeightPOILC, Constants, as_constants, check_law
from .lifted import LiftedOperator
from .noise import as_noise, as_seed, core_noise
from .plant import Plant, TimeVaryingStateSpace, as_plant
from .spectral import spectral_bounds

System = LiftedOperator | Plant


def _system(system: Any, name: str) -> System:
    """A model or plant as a LiftedOperator, a StateSpace or a TimeVaryingStateSpace (duck-typed
    systems and transfer functions converted)."""
    return system if isinstance(system, LiftedOperator) else as_plant(system, name)


def _operator(system: System, n: int) -> LiftedOperator:
    if isinstance(system, LiftedOperator):
        return system
    return LiftedOperator.from_plant(system, None if isinstance(system, TimeVaryingStateSpace) else n)


def _free_response(plant: System, x0: Any, shape: TrialShape) -> FloatArray:
    """d of eq. 12, flat (N·p entries)."""
    if isinstance(plant, LiftedOperator):
        if x0 is not None:
            raise ValueError("x0: needs a state-space plant (a LiftedOperator has no initial state)")
        return np.zeros(shape.horizon * shape.outputs)
    if isinstance(plant, TimeVaryingStateSpace):
        return np.ravel(plant.free_response(x0))
    return np.ravel(plant.free_response(x0, shape.horizon))


def _measured_offset(plant: System, x0: Any, disturbance: Any, shape: TrialShape) -> FloatArray:
    """What the plant adds to G U every trial: the free response d and the repeating
    disturbance (an (N, p) output signal)."""
    d = _free_response(plant, x0, shape)
    extra = flat_signal(disturbance, "disturbance", shape, output=True)
    return d if extra is None else d + extra


def plant_constants(model: LiftedOperator, bounds: Any) -> Constants:
    """(S², λ_max(G+Gᵀ), λ_min(G+Gᵀ)) of the model: from ``bounds`` when given (a
    :class:`SpectralBounds` or a triple), else from :func:`poilc_rs.spectral_bounds`."""
    if bounds is not None:
        return as_constants(bounds)
    return as_constants(spectral_bounds(model))


def _core_law(law: Any, model: LiftedOperator, bounds: Any) -> tuple[_core.Law, Constants | None]:
    law = check_law(law)
    constants = plant_constants(model, bounds) if isinstance(law, AdaptiveWeightPOILC) else None
    return law._core_law(constants), constants


def _array(value: Any) -> FloatArray | None:
    return None if value is None else np.asarray(value)


def run_trials(
    model: Any,
    reference: Any,
    law: Any,
    trials: int,
    x0: Any = None,
    plant: Any = None,
    noise: Any = None,
    tol: float | None = None,
    seed: int = 0,
    bounds: Any = None,
    u0: Any = None,
    record_outputs: bool = False,
    disturbance: Any = None,
) -> TrialHistory:
    """Runs up to ``trials`` learning updates (trials + 1 measured trials) in Rust with the GIL
    released, and returns a :class:`TrialHistory`.

    * ``model``: what the law knows — a :class:`StateSpace` (G over N = len(reference) samples),
      a :class:`TimeVaryingStateSpace` (its own horizon) or a :class:`LiftedOperator`;
      ``plant``: what produces the output (default the model), with the same inputs and outputs.
    * ``reference``: the (N, p) output signal to track (1-D for one output).
    * ``x0``: the plant's initial state (default zero; d = free response, eq. 12).
    * ``disturbance``: a repeating (N, p) output disturbance added to the plant's output every
      trial (what ILC removes in practice); default none.
    * ``noise``: None, a :mod:`poilc_rs.noise` object (situations 1–3 of §4.2), or an array (1-D:
      the same every trial, 2-D: row j in trial j). ``seed`` seeds :class:`GaussianNoise`.
    * ``tol``: stop when ‖E_j‖ ≤ tol. The run also stops at ‖E_j‖ = 0, when the adaptive law's
      F_j = 0, as "infeasible" when :class:`~poilc_rs.ConstrainedILC`'s limits cannot all be met
      (``TrialHistory.message`` says which; the last input, which met them, is kept), or as
      "diverged" when ‖E_j‖ > ``DIVERGENCE_FACTOR`` (1e6) · ‖E_0‖ or an output is not finite;
      the history never holds NaN or inf.
    * ``bounds``: the model's (S², λ_max, λ_min) for the adaptive law (see :mod:`poilc_rs.laws`).
    * ``u0``: U_0, an (N, m) input signal (default zero); ``record_outputs``: keep every Y_j.

    The final signals come back in the reference's shapes: inputs (N, m), outputs and errors
    (N, p), 1-D for one channel; ``outputs`` is (K+1, N) or (K+1, N, p).
    """
    law = check_law(law)
    trials = check_trials(trials)
    tol = check_tol(tol)
    seed = as_seed(seed)
    model = _system(model, "model")
    plant = model if plant is None else _system(plant, "plant")
    shape, r = trial_shape(model, plant, reference)
    G, Gp = _operator(model, shape.horizon), _operator(plant, shape.horizon)
    d = _measured_offset(plant, x0, disturbance, shape)
    noise = core_noise(as_noise(noise), seed)  # its shapes are checked by the core's run
    u0 = flat_signal(u0, "u0", shape, output=False)
    core_law, _ = _core_law(law, G, bounds)
    out = _core.run_trials_core(G._core, Gp._core, d, r.ravel(), core_law, trials, u0, noise, tol, bool(record_outputs))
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
        final_input=shape.input_signal(out["final_input"]),
        final_output=shape.output_signal(out["final_output"]),
        final_error=shape.output_signal(out["final_error"]),
        outputs=None if outputs is None else shape.output_signals(outputs),
        message=out["message"],
    )


class Learner(LearnerFile):
    """Trial-by-trial learning for hardware: apply :meth:`next_input` (U_j) to the real system,
    hand the measured Y_j to :meth:`update`, repeat. The state (trial index, U_j, F_j) can be
    saved with :meth:`save` and restored with :meth:`load` (:mod:`poilc_rs._learner_file`).

    ``Learner(model, reference, law, bounds=None, u0=None)``; ``model`` a StateSpace or a
    LiftedOperator, as in :func:`run_trials`. Its twin is :class:`poilc_rs.reference.Learner`.
    """

    def __init__(self, model: Any, reference: Any, law: Any, bounds: Any = None, u0: Any = None):
        self._law = check_law(law)
        model = _system(model, "model")
        self._shape, self._reference = trial_shape(model, model, reference)
        self._reference = self._shape.output_signal(self._reference.ravel())
        self._reference.setflags(write=False)
        self._model = _operator(model, self._shape.horizon)
        core_law, self._constants = _core_law(self._law, self._model, bounds)
        u0 = flat_signal(u0, "u0", self._shape, output=False)
        self._core = _core.Learner(self._model._core, self._reference.ravel(), core_law, u0)

    @property
    def trial(self) -> int:
        """j, the index of the coming trial."""
        return int(self._core.trial)

    def next_input(self) -> FloatArray:
        """U_j, the input to apply in the coming trial: (N,) or (N, m)."""
        return self._shape.input_signal(self._core.next_input())

    def update(self, measured_output: Any) -> dict[str, Any]:
        """Takes the measured Y_j ((N,) or (N, p)), forms E_j = r − Y_j and moves to U_{j+1}.
        Returns ‖E_j‖ and the law's β_{j+1}, ρ²_{j+1}, J (eq. 26, adaptive law only), F_j, Ψ_j,
        Φ_j (None where undefined), ``f_zero`` (True when F_j = 0 stopped the adaptive law: the
        input did not change) and ``limits_infeasible`` with ``message`` (True when the limits of
        :class:`~poilc_rs.ConstrainedILC` cannot all be met from this output: the input and the
        trial index stay, nothing is clipped, and ``message`` names the limits involved). At
        E_j = 0 the input and the trial index stay."""
        y = as_signal(measured_output, "measured_output", self._shape.outputs, self._shape.horizon, what="outputs")
        return dict(self._core.update(y.ravel()))

    def _model_markov(self) -> FloatArray:
        return model_fingerprint(self._model)

    def _f_current(self) -> float:
        return float(self._core.f_current)

    def _restore(self, trial: int, u: FloatArray, f_current: float) -> None:
        self._core.restore(trial, np.ravel(u), f_current)


__all__ = ["CERTIFICATE_RTOL", "DIVERGENCE_FACTOR", "Learner", "TrialHistory", "run_trials"]
