"""The trial loop and the hardware learner, backed by the Rust core (paper eqs. 12, 19, 21, 31,
37, 61).

Trial j applies U_j to the *plant*, measures Y_j = G_plant U_j + d + Q_j (d the free response
from ``x0``, Q_j the measurement noise), forms E_j = r − Y_j, and the law — which knows only the
*model* G (and its constants S², λ_max, λ_min) — makes U_{j+1}. ``plant`` defaults to the model;
they differ in the paper's uncertainty cases (eqs. 49–52).
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any, Literal, cast, get_args

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from ._history import CERTIFICATE_RTOL, DIVERGENCE_FACTOR, TrialHistory
from ._learner_file import ExperimentKind, LearnerFile, model_fingerprint
from ._run_in import RunIn, refuse_run_in, split_run_in
from ._trial_signals import TrialShape, flat_signal, trial_shape
from ._types import Bounds, Law, Noise
from ._types import System as SystemInput
from ._validation import FloatArray, as_count, as_float_array, as_signal, check_tol, check_trials
from .laws import AdaptiveWeightPOILC, Constants, as_constants, check_law
from .lifted import LiftedOperator
from .noise import as_noise, as_seed, core_noise
from .plant import Plant, TimeVaryingStateSpace, as_plant
from .spectral import spectral_bounds

if TYPE_CHECKING:
    from ._history import StopReason

System = LiftedOperator | Plant

Simulation = Literal["auto", "sequential", "chunked"]
"""How :func:`run_trials` simulates the plant's G U each trial (``simulation``)."""

#: The horizon from which ``simulation="auto"`` runs the chunked recursion.
CHUNKED_MIN_SAMPLES: int = _core.CHUNKED_MIN_SAMPLES

if get_args(Simulation) != _core.SIMULATIONS:  # the core names them; the type must follow
    raise ImportError(f"Simulation {get_args(Simulation)} differs from the core's {_core.SIMULATIONS}")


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
    model: SystemInput,
    reference: ArrayLike | RunIn,
    law: Law,
    trials: int,
    x0: ArrayLike | None = None,
    plant: SystemInput | None = None,
    noise: Noise | None = None,
    tol: float | None = None,
    seed: int = 0,
    bounds: Bounds | None = None,
    u0: ArrayLike | None = None,
    record_outputs: bool = False,
    disturbance: ArrayLike | None = None,
    simulation: Simulation = "auto",
) -> TrialHistory:
    """Runs up to ``trials`` learning updates (trials + 1 measured trials) in Rust with the GIL
    released, and returns a :class:`TrialHistory`.

    * ``model``: what the law knows — a :class:`StateSpace` (G over N = len(reference) samples),
      a :class:`TimeVaryingStateSpace` (its own horizon) or a :class:`LiftedOperator`;
      ``plant``: what produces the output (default the model), with the same inputs and outputs.
    * ``reference``: the (N, p) output signal to track (1-D for one output), or a command with a
      run-in window from :func:`poilc_rs.with_run_in` (the horizon is then s + N samples, the
      law's error weight 0 over the run-in, and the history's error norms over the command).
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
    * ``simulation``: how the plant's G U is computed each trial. ``"sequential"`` runs the
      state-space recursion sample after sample; ``"chunked"`` cuts the horizon into 16 chunks
      run side by side in SIMD lanes and joined by their boundary states (eqs. C1–C3 of the
      crate's ``plant::chunked``; the adaptive law's trials 2.2× faster at N = 5000), which
      agrees with the sequential recursion within rounding (a few hundred ulps of
      Σ_k |g_(i−k)| |u_k| at most). ``"auto"`` (the default) is chunked from
      :data:`CHUNKED_MIN_SAMPLES` (1000) samples on. Where the plant runs chunked, so do
      the laws' own recursions of the model's order, within rounding too:
      :class:`~poilc_rs.NormOptimalILC`'s two sweeps (the crate's ``norm_optimal::chunked``,
      for a time-invariant model with a constant Q D; 1.6× faster at N = 5000) and
      :class:`~poilc_rs.InverseModelILC`'s G⁻¹ E_j (its Q filter, if any, in a pass after it;
      1.6× faster without Q), the Q filter's passes of the inverse law and of
      :class:`~poilc_rs.GradientILC` (1.2–1.5× faster with a first-order Q), and the laws'
      products with the model (G E_j, Gᵀ E_j) and :class:`~poilc_rs.ModelFreeILC`'s experiments
      on the plant (Owens–Feng, the gradient laws, the adaptive law with ``psi="model"`` and
      model-free ILC 1.3–1.45× faster at N = 5000). A plant that is time-varying, has more
      than 4 states or more than 2 inputs or outputs runs sequentially whatever is chosen. A
      row of :func:`poilc_rs.sweep` is its run with ``simulation="sequential"`` bit for bit
      (the batched lanes run that recursion).

    The final signals come back in the reference's shapes: inputs (N, m), outputs and errors
    (N, p), 1-D for one channel; ``outputs`` is (K+1, N) or (K+1, N, p).
    """
    reference, law, run_in = split_run_in(reference, check_law(law))
    trials = check_trials(trials)
    tol = check_tol(tol)
    seed = as_seed(seed)
    model = _system(model, "model")
    plant = model if plant is None else _system(plant, "plant")
    shape, r = trial_shape(model, plant, reference)
    G = _operator(model, shape.horizon)
    Gp = G if plant is model else _operator(plant, shape.horizon)  # one realisation, one warning
    d = _measured_offset(plant, x0, disturbance, shape)
    noise_core = core_noise(as_noise(noise), seed)  # its shapes are checked by the core's run
    u0 = flat_signal(u0, "u0", shape, output=False)
    core_law, _ = _core_law(law, G, bounds)
    out = _core.run_trials_core(
        G._core,
        Gp._core,
        d,
        r.ravel(),
        core_law,
        trials,
        u0,
        noise_core,
        tol,
        bool(record_outputs),
        run_in,
        simulation,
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
        stop_reason=cast("StopReason", str(out["stop"])),
        final_input=shape.input_signal(out["final_input"]),
        final_output=shape.output_signal(out["final_output"]),
        final_error=shape.output_signal(out["final_error"]),
        outputs=None if outputs is None else shape.output_signals(outputs),
        experiments=None if out["experiments"] is None else np.asarray(out["experiments"], dtype=np.int64),
        message=out["message"],
        run_in=run_in,
    )


class MisalignedMeasurementWarning(UserWarning):
    """A :class:`Learner` measurement that looks shifted by the relative degree l, as
    ``scipy.signal.dlsim``'s unshifted y(0) … y(N−1) is: its first l samples did not move
    although the input's change moves them, or its change between two trials matches the model's
    prediction delayed by l samples much better than the prediction itself (see
    :meth:`Learner.update`). Align it with :func:`align_measurement`."""


#: :class:`Learner` warns (:class:`MisalignedMeasurementWarning`) when the change of the measured
#: output from one trial to the next is predicted by the model delayed by l samples at least this
#: much better (ratio of the residual norms) than by the model itself.
MISALIGNMENT_RATIO: float = 0.5

#: ... and when the first l measured samples did not change at all between two trials although
#: the model predicts a change larger than this (relative to their size): dlsim's y(0) … y(l−1)
#: do not depend on the input, so a noise-free unshifted measurement shows it exactly.
FIRST_SAMPLES_RTOL: float = 1e-9


def align_measurement(y: ArrayLike, model: SystemInput | int, horizon: int | None = None) -> FloatArray:
    """The lifted output Y = y(l) … y(l+N−1) from a simulated or logged y(0), y(1), …

    ``scipy.signal.dlsim`` and python-control's ``forced_response`` return y(0) … y(T−1) for the
    inputs u(0) … u(T−1); the lifted convention (eq. 12) starts ``l`` samples later, at y(l),
    because u(0) first reaches the output there. Simulate the N inputs padded with ``l`` zeros
    (the padding cannot reach y(l+N−1)) and pass the T = N + l outputs here.

    Parameters
    ----------
    y : array_like, shape (T,), (T, 1) or (T, p)
        Outputs y(0) … y(T−1), one row per sample (dlsim's ``(T, p)`` array as it comes).
    model : StateSpace, TimeVaryingStateSpace or int
        The plant (its ``relative_degree`` l is used) or l itself (0 for a plant with a direct
        feedthrough D != 0: then Y is dlsim's output as it comes).
    horizon : int, optional
        N, the samples to keep; default T − l.

    Returns
    -------
    numpy.ndarray, shape (N,) or (N, p)
        y(l) … y(l+N−1): what :meth:`Learner.update` and the lifted operator expect (1-D for
        one output).

    Raises
    ------
    ValueError
        When ``y`` has fewer than N + l samples (the input was not padded), l is negative or N
        not a positive integer.

    Examples
    --------
    >>> import numpy as np, poilc_rs
    >>> from scipy import signal
    >>> plant = poilc_rs.StateSpace([[0.9]], [[1.0]], [[1.0]], [[0.0]], dt=0.1)
    >>> u = np.ones(5)
    >>> _, y, _ = signal.dlsim((plant.A, plant.B, plant.C, plant.D, 0.1), np.concatenate([u, [0.0]]))
    >>> bool(np.allclose(poilc_rs.align_measurement(y, plant), plant.simulate(u)))
    True
    """
    if not isinstance(model, (int, np.integer)) and not hasattr(model, "relative_degree"):
        raise TypeError(
            f"model: expected a StateSpace, a TimeVaryingStateSpace or the relative degree l, got {type(model).__name__}"
        )
    lag = model if isinstance(model, (int, np.integer)) else model.relative_degree
    if isinstance(lag, bool) or int(lag) < 0:
        raise ValueError(f"model: the relative degree must be an integer >= 0, got {lag!r}")
    lag = int(lag)
    array = as_float_array(y, "y")
    if array.ndim == 2 and array.shape[1] == 1:
        array = array[:, 0]
    if array.ndim not in (1, 2):
        raise ValueError(f"y: has shape {array.shape}, expected (T,) or (T, p), one row per sample")
    n = array.shape[0] - lag if horizon is None else as_count(horizon, "horizon")
    if n < 1 or array.shape[0] < n + lag:
        raise ValueError(
            f"y: has {array.shape[0]} samples, but the lifted output of N = {max(n, 1)} samples needs "
            f"N + l = {max(n, 1) + lag} (l = {lag}): simulate {lag} more sample(s), padding the input with zeros"
        )
    return array[lag : lag + n].copy()


class Learner(LearnerFile):
    """Trial-by-trial learning for hardware: apply :meth:`next_input` (U_j) to the real system,
    hand the measured Y_j to :meth:`update`, repeat. The state (trial index, U_j, F_j) can be
    saved with :meth:`save` and restored with :meth:`load` (:mod:`poilc_rs._learner_file`).

    With a :class:`~poilc_rs.ModelFreeILC` law the learner also asks for the plant experiments
    of each update, one measurement at a time (eq. M4 of ``rust/filters/model_free.rs``);
    :attr:`next_experiment` says which kind :meth:`next_input` is:

    * ``"trial"``: U_j, the trial proper; its error E_j = r − Y_j is the one that counts;
    * ``"adjoint"``: U_j + R Q E_j, the trial's input plus the time-reversed (weighted) error:
      the adjoint experiment, whose output minus Y_j, reversed, is the gradient Gᵀ Q E_j (eq.
      G2);
    * ``"step"`` (optimal step only): U_j + p_j, the trial's input plus the search direction: the
      step experiment, whose output minus Y_j is G p_j, the denominator of the step α.

    A fixed step (M1) costs one experiment per update, the optimal and conjugate-gradient steps
    (M2, M3) two; after the last one the input moves to U_{j+1} and :attr:`trial` advances. The
    learner removes the free response itself: it subtracts the trial's Y_j from each
    experiment's output (y(u_j + δ) − y(u_j) = G δ for a linear plant), so every run — trial or
    experiment — must start from the same initial state (repeatable initial state, as the
    trials already need), include the same repeating disturbance, and the plant must be linear
    and time-invariant over the horizon with one input and one output (Gᵀ = R G R). The
    experiment inputs are not clipped to ``u_max``. Measurement noise enters both differences
    (eq. M5): the gradient carries the reversed noise difference, and ‖G p‖² is biased upward by
    2σ²N for independent noise of variance σ², which shortens the optimal step.

    ``Learner(model, reference, law, bounds=None, u0=None)``; ``model`` a StateSpace or a
    LiftedOperator, as in :func:`run_trials`. Its twin is :class:`poilc_rs.reference.Learner`.

    The measurements must follow the lifted convention, Y_j = y(l) … y(l+N−1) (see
    :meth:`update` and :func:`align_measurement`).
    """

    def __init__(
        self,
        model: SystemInput,
        reference: ArrayLike,
        law: Law,
        bounds: Bounds | None = None,
        u0: ArrayLike | None = None,
    ):
        self._law = check_law(law)
        refuse_run_in(reference)
        model = _system(model, "model")
        self._shape, self._reference = trial_shape(model, model, reference)
        self._reference = self._shape.output_signal(self._reference.ravel())
        self._reference.setflags(write=False)
        self._model = _operator(model, self._shape.horizon)
        core_law, self._constants = _core_law(self._law, self._model, bounds)
        u0 = flat_signal(u0, "u0", self._shape, output=False)
        self._core = _core.Learner(self._model._core, self._reference.ravel(), core_law, u0)
        # The alignment check (update): l of a state-space model, the previous (U, Y).
        self._lag = None if isinstance(model, LiftedOperator) else int(model.relative_degree)
        self._previous: tuple[FloatArray, FloatArray] | None = None
        self._misalignment_warned = False

    @property
    def trial(self) -> int:
        """j, the index of the coming (or current) trial."""
        return int(self._core.trial)

    @property
    def next_experiment(self) -> ExperimentKind:
        """The kind of the coming measurement, ``"trial"``, ``"adjoint"`` or ``"step"`` (see the
        class documentation); always ``"trial"`` for a law that is not model-free."""
        return self._core.next_experiment

    @property
    def experiments(self) -> int:
        """The plant experiments (besides the trials) measured so far: 1 or 2 per update of a
        model-free law, 0 for the others."""
        return int(self._core.experiments)

    def next_input(self) -> FloatArray:
        """The input to apply in the coming measurement, (N,) or (N, m): U_j for a trial, U_j +
        δ for an experiment of a model-free law (:attr:`next_experiment`)."""
        return self._shape.input_signal(self._core.next_input())

    def trial_input(self) -> FloatArray:
        """U_j, the input of the coming (or current) trial: :meth:`next_input` except during a
        model-free update's experiments."""
        return self._shape.input_signal(self._core.trial_input())

    def update(self, measured_output: ArrayLike) -> dict[str, Any]:
        """Takes the measured Y_j ((N,) or (N, p)), forms E_j = r − Y_j and moves to U_{j+1}.
        Returns ‖E_j‖ and the law's β_{j+1}, ρ²_{j+1}, J (eq. 26, adaptive law only), F_j, Ψ_j,
        Φ_j (None where undefined), ``f_zero`` (True when F_j = 0 stopped the adaptive law: the
        input did not change) and ``limits_infeasible`` with ``message`` (True when the limits of
        :class:`~poilc_rs.ConstrainedILC` cannot all be met from this output: the input and the
        trial index stay, nothing is clipped, and ``message`` names the limits involved). At
        E_j = 0 the input and the trial index stay. ``experiment`` names the kind of the
        measurement taken (:attr:`next_experiment` before the call) and ``experiments`` is the
        number of plant experiments the update cost when this measurement completed a model-free
        update (None otherwise).

        Model-free law: the measured output of a trial starts the update (the record has
        ‖E_j‖, β None) and the learner asks for the adjoint experiment; the output of the last
        experiment completes it (the record has the trial's ‖E_j‖ and the step taken as
        ``beta``). Each measurement is the plant's whole lifted output for the input
        :meth:`next_input` gave, from the trials' initial state. An error (wrong length,
        non-finite values, an overflowing step) leaves the learner waiting for the same
        measurement.

        The measurement is the lifted output Y_j = y(l) … y(l+N−1) of the input U_j = u(0) …
        u(N−1), l the relative degree: ``scipy.signal.dlsim`` and ``control.forced_response``
        return y(0) … y(N−1), l samples early, and a learner fed that converges to the wrong
        input without an error. Simulate l more samples and use :func:`align_measurement`.

        From the second update on, a state-space model checks the alignment and issues a
        :class:`MisalignedMeasurementWarning` (once per learner) when the first l samples of Y
        did not change at all although the model predicts that U_j − U_(j−1) changes them (a
        noise-free unshifted measurement, whatever the model error), or when Y_j − Y_(j−1)
        matches the model's G (U_j − U_(j−1)) delayed by l samples at least
        1/:data:`MISALIGNMENT_RATIO` times better than undelayed. It costs one product with G per
        update. It cannot see everything: with measurement noise, a shift that changes the output
        less than the noise or the model error does (smooth signals sampled finely, where the
        shift also matters little) goes unnoticed, and a quantised sensor whose first sample
        stays within one step can raise it falsely; a LiftedOperator model (whose l is unknown)
        is not checked.
        """
        y = as_signal(measured_output, "measured_output", self._shape.outputs, self._shape.horizon, what="outputs")
        if self.next_experiment == "trial":
            self._check_alignment(self.next_input(), y)
        return dict(self._core.update(y.ravel()))

    def _check_alignment(self, u: FloatArray, y: FloatArray) -> None:
        """Warns when Y_j − Y_(j−1) looks like G (U_j − U_(j−1)) delayed by l samples."""
        previous, self._previous = self._previous, (u, y)
        lag = self._lag
        # l = 0 (D != 0): the lifted output is dlsim's own, nothing can be shifted.
        if previous is None or not lag or self._misalignment_warned or lag >= self._shape.horizon:
            return
        du = np.reshape(u - previous[0], (self._shape.horizon, -1))
        if not np.any(du):
            return
        with np.errstate(all="ignore"):  # a non-finite measurement is the core's to refuse
            dy = y - previous[1]
            predicted = np.reshape(self._model @ du, dy.shape)
            delayed = np.zeros_like(predicted)
            delayed[lag:] = predicted[:-lag]
            aligned_fit, delayed_fit = float(np.linalg.norm(dy - predicted)), float(np.linalg.norm(dy - delayed))
            head, head_change = y[:lag], predicted[:lag]
            scale = float(np.max(np.abs(head))) + float(np.max(np.abs(head_change)))
        if np.array_equal(head, previous[1][:lag]) and float(np.max(np.abs(head_change))) > FIRST_SAMPLES_RTOL * scale:
            evidence = (
                f"its first {lag} sample(s) did not change at all since the last trial, although the input's did "
                f"and the model predicts a change of up to {float(np.max(np.abs(head_change))):.3g} there"
            )
        elif delayed_fit < MISALIGNMENT_RATIO * aligned_fit:
            evidence = (
                f"its change since the last trial matches the model's prediction delayed by {lag} sample(s) "
                f"(residual {delayed_fit:.3g}) better than undelayed ({aligned_fit:.3g})"
            )
        else:
            return
        self._misalignment_warned = True
        warnings.warn(
            f"measured_output: looks shifted by the relative degree l = {lag}: {evidence}. The lifted output "
            "is y(l) … y(l+N−1); scipy.signal.dlsim returns y(0) … y(N−1): simulate l more samples and pass "
            "the result through poilc_rs.align_measurement",
            MisalignedMeasurementWarning,
            stacklevel=3,
        )

    def _model_markov(self) -> FloatArray:
        return model_fingerprint(self._model)

    def _f_current(self) -> float:
        return float(self._core.f_current)

    def _restore(self, trial: int, u: FloatArray, f_current: float) -> None:
        self._core.restore(trial, np.ravel(u), f_current)

    def _saved_model_free(self) -> dict[str, Any] | None:
        saved = self._core.saved_model_free()
        return None if saved is None else dict(saved)

    def _trial_input(self) -> FloatArray:
        return self.trial_input()

    def _restore_model_free(self, saved: dict[str, Any]) -> None:
        self._core.restore_model_free(
            saved["experiment"],
            np.ascontiguousarray(saved["trial_output"], dtype=np.float64),
            np.ascontiguousarray(saved["gradient"], dtype=np.float64),
            np.ascontiguousarray(saved["direction"], dtype=np.float64),
            saved["previous_g2"],
            int(saved["experiments"]),
        )


__all__ = [
    "CERTIFICATE_RTOL",
    "CHUNKED_MIN_SAMPLES",
    "DIVERGENCE_FACTOR",
    "FIRST_SAMPLES_RTOL",
    "MISALIGNMENT_RATIO",
    "ExperimentKind",
    "Learner",
    "MisalignedMeasurementWarning",
    "Simulation",
    "TrialHistory",
    "align_measurement",
    "run_trials",
]
