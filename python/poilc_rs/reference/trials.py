"""NumPy reference of the trial loop (eqs. 12, 19, 21, 31, 37, 61) — dense and plain.

Same signature and semantics as :func:`poilc_rs.run_trials`; see there and
:class:`poilc_rs.TrialHistory`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .._history import (
    CERTIFICATE_RTOL,
    DIVERGENCE_FACTOR,
    STOP_DIVERGED,
    STOP_F_ZERO,
    STOP_INFEASIBLE,
    STOP_TOL,
    STOP_TRIALS,
    STOP_ZERO_ERROR,
    TrialHistory,
)
from .._learner_file import RECORD_KEYS, LearnerFile
from .._operator_base import LiftedOperatorBase
from .._plant_base import TimeVaryingStateSpaceBase
from .._run_in import refuse_run_in, split_run_in
from .._trial_signals import TrialShape, flat_signal, trial_shape
from .._validation import FloatArray, check_tol, check_trials
from ..laws import (
    AdaptiveWeightPOILC,
    ConstrainedILC,
    FilteredILC,
    GradientPOILC,
    ModelFreeILC,
    NormOptimalILC,
    OwensFengPOILC,
    PTypeILC,
    as_constants,
    check_law,
    dense_constants,
)
from ..noise import FixedNoise, GaussianNoise, SinusoidNoise, TrialNoise, as_noise, as_seed, check_noise
from .laws import LawState
from .plant import StateSpace, TimeVaryingStateSpace

if TYPE_CHECKING:
    from .._history import StopReason

_M64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def splitmix64(x: Any) -> np.ndarray:
    """SplitMix64 output for state(s) ``x`` (uint64, wrapping)."""
    x = np.asarray(x, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = x + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def gaussian_noise(variance: float | FloatArray, seed: int, trial: int, n: int, experiment: int = 0) -> FloatArray:
    """The counter-based Gaussian draw of :mod:`poilc_rs.noise`, vectorised, over n flat output
    entries; a variance per channel (length p) scales entry i by √variance[i mod p]. With
    ``experiment`` e = 1 (adjoint) or 2 (step), the draw of that experiment of a model-free
    update after trial ``trial``: key k_{j,e} = h(k_j ^ e) (eq. N1 of rust/noise.rs)."""
    key = splitmix64(splitmix64(np.uint64(seed)) ^ np.uint64(trial))
    if experiment:
        key = splitmix64(key ^ np.uint64(experiment))
    i = np.arange(n, dtype=np.uint64)
    with np.errstate(over="ignore"):
        a = splitmix64(key ^ (i * np.uint64(2)))
        b = splitmix64(key ^ (i * np.uint64(2) + np.uint64(1)))
    scale = 1.0 / float(1 << 53)
    u1 = ((a >> np.uint64(11)) + np.uint64(1)).astype(np.float64) * scale
    u2 = (b >> np.uint64(11)).astype(np.float64) * scale
    scale_ = np.sqrt(variance) if np.ndim(variance) == 0 else np.tile(np.sqrt(variance), n // np.size(variance))
    return scale_ * (np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2))


def noise_values(noise: Any, trial: int, n: int, seed: int) -> FloatArray:
    """Q_trial (zeros without noise)."""
    if noise is None:
        return np.zeros(n)
    if isinstance(noise, FixedNoise):
        return noise.values
    if isinstance(noise, TrialNoise):
        return noise.values[trial]
    if isinstance(noise, SinusoidNoise):
        i = np.arange(n, dtype=np.float64)
        return noise.amplitude * np.sin(2.0 * np.pi * noise.frequency * i + (noise.phase + trial * noise.phase_step))
    assert isinstance(noise, GaussianNoise)
    return gaussian_noise(noise.variance, seed, 0 if noise.same_every_trial else trial, n)


def experiment_noise(
    noise: Any, trial: int, n: int, seed: int
) -> Callable[[int], tuple[FloatArray, FloatArray] | None]:
    """(Q_{j,k}, Q_j) for experiment k (1 adjoint, 2 step) of the model-free update after trial j
    (eq. M5 of rust/filters/model_free.rs; the response is (G δ + Q_{j,k}) − Q_j), or None for a
    noise that repeats every run and cancels."""

    def draw(k: int) -> tuple[FloatArray, FloatArray] | None:
        if not isinstance(noise, GaussianNoise) or noise.same_every_trial:
            return None
        return gaussian_noise(noise.variance, seed, trial, n, experiment=k), noise_values(noise, trial, n, seed)

    return draw


def _reference_system(system: Any, name: str) -> Any:
    """A model or plant as a lifted operator (either kind) or a reference plant."""
    if isinstance(system, (LiftedOperatorBase, StateSpace, TimeVaryingStateSpace)):
        return system
    if isinstance(system, TimeVaryingStateSpaceBase):
        return TimeVaryingStateSpace(system.A, system.B, system.C, system.D, system.dt)
    try:
        return StateSpace(system)
    except TypeError:
        raise TypeError(
            f"{name}: expected a StateSpace, a TimeVaryingStateSpace or a LiftedOperator, got {type(system).__name__}"
        ) from None


def _dense(system: Any, n: int) -> FloatArray:
    """The dense (N·p)×(N·m) G of a model or plant."""
    if isinstance(system, LiftedOperatorBase):
        return np.asarray(system.to_dense(), dtype=np.float64)
    if isinstance(system, TimeVaryingStateSpace):
        return system.lifted_matrix()
    return np.asarray(system.lifted_matrix(n), dtype=np.float64)


def _offset(plant: Any, x0: Any, disturbance: Any, shape: TrialShape) -> FloatArray:
    """d (eq. 12) plus the repeating disturbance, flat."""
    if isinstance(plant, LiftedOperatorBase):
        if x0 is not None:
            raise ValueError("x0: needs a state-space plant (a LiftedOperator has no initial state)")
        d = np.zeros(shape.horizon * shape.outputs)
    elif isinstance(plant, TimeVaryingStateSpace):
        d = np.ravel(plant.free_response(x0))
    else:
        d = np.ravel(plant.free_response(x0, shape.horizon))
    extra = flat_signal(disturbance, "disturbance", shape, output=True)
    return d if extra is None else d + extra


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
    """Reference twin of :func:`poilc_rs.run_trials` (a :func:`poilc_rs.with_run_in` reference
    too: the reported norms are over the command samples, eq. T1)."""
    reference, law, run_in = split_run_in(reference, check_law(law))
    trials = check_trials(trials)
    tol = check_tol(tol)
    seed = as_seed(seed)
    model = _reference_system(model, "model")
    plant = model if plant is None else _reference_system(plant, "plant")
    shape, r_signal = trial_shape(model, plant, reference)
    r = r_signal.ravel()
    n = r.shape[0]  # N·p: the noise and the error are flat
    G = _dense(model, shape.horizon)
    Gp = _dense(plant, shape.horizon)
    d = _offset(plant, x0, disturbance, shape)
    noise = as_noise(noise)
    check_noise(noise, n, trials, shape.outputs)
    if isinstance(law, ModelFreeILC) and (
        isinstance(noise, TrialNoise) or (isinstance(noise, SinusoidNoise) and noise.phase_step != 0.0)
    ):
        raise ValueError(
            "noise: ModelFreeILC needs a noise value for each experiment; a TrialNoise or a moving SinusoidNoise has none"
        )
    u0_flat = flat_signal(u0, "u0", shape, output=False)
    u = np.zeros(shape.horizon * shape.inputs) if u0_flat is None else u0_flat
    constants = None
    if isinstance(law, AdaptiveWeightPOILC):
        constants = dense_constants(G) if bounds is None else as_constants(bounds)
    state = LawState(law, G, constants, plant=Gp, horizon=shape.horizon)
    skip = run_in * shape.outputs  # the run-in's entries, left out of the reported norm (T1)

    def measure(j: int, u: FloatArray):
        with np.errstate(over="ignore", invalid="ignore"):
            y = Gp @ u + d + noise_values(noise, j, n, seed)
            e = r - y
            return y, e, float(e @ e), float(e[skip:] @ e[skip:])

    y, e, e2_law, e2 = measure(0, u)
    if not np.isfinite(e2_law):
        raise FloatingPointError("the first trial's output is not finite")
    norms = [np.sqrt(e2)]
    outputs = [y] if record_outputs else None
    limit = DIVERGENCE_FACTOR * np.sqrt(e2)
    recs: dict = {k: [] for k in ("beta", "rho_squared", "cost", "f", "psi", "phi", "experiments")}
    ratio, lemma, theorem = [], [], []
    cost_after = isinstance(law, (OwensFengPOILC, GradientPOILC))
    message = None
    j = 0
    while True:
        norm = np.sqrt(e2)
        if norm == 0.0:
            stop = STOP_ZERO_ERROR
            break
        if tol is not None and norm <= tol:
            stop = STOP_TOL
            break
        if j > 0 and norm > limit:
            stop = STOP_DIVERGED
            break
        if j == trials:
            stop = STOP_TRIALS
            break
        state.experiment_noise = experiment_noise(noise, j, n, seed)
        out = state.step(u, e, y)
        if out is None:
            stop = STOP_F_ZERO
            break
        u_next, rec = out
        if rec.get("infeasible"):
            stop = STOP_INFEASIBLE
            message = "the limits cannot all be met (the dense reference QP is primal infeasible)"
            break
        y_n, e_n, e2_law_n, e2_n = measure(j + 1, u_next)
        if not np.isfinite(e2_law_n):
            stop = STOP_DIVERGED
            break
        norms.append(np.sqrt(e2_n))
        if outputs is not None:
            outputs.append(y_n)
        for k, v in rec.items():
            recs[k].append(v)
        if "rho_squared" in rec:
            lemma.append(e2_law_n <= rec["rho_squared"] * e2_law * (1.0 + CERTIFICATE_RTOL))  # eq. 31
        if cost_after:
            recs["cost"].append(state.error_norm2(e_n) + law.w * rec["beta"] ** 2)  # eq. 10, (W4)
        ratio.append(np.sqrt(e2_n) / norm)
        theorem.append(np.sqrt(e2_n) < norm)  # eq. 37
        u, y, e, e2, e2_law = u_next, y_n, e_n, e2_n, e2_law_n
        j += 1

    adaptive = isinstance(law, AdaptiveWeightPOILC)
    constrained = isinstance(law, ConstrainedILC)
    has_beta = not (
        isinstance(law, (NormOptimalILC, FilteredILC, ConstrainedILC))
        or (isinstance(law, PTypeILC) and np.ndim(law.gain) > 0)
    )

    def arr(key: str, defined: bool):
        return np.asarray(recs[key], dtype=np.float64) if defined else None

    return TrialHistory(
        error_norm=np.asarray(norms),
        beta=arr("beta", has_beta),
        rho_squared=arr("rho_squared", adaptive),
        cost=arr("cost", adaptive or cost_after or constrained),
        f=arr("f", adaptive),
        psi=arr("psi", adaptive),
        phi=arr("phi", adaptive),
        ratio=np.asarray(ratio, dtype=np.float64),
        lemma_held=np.asarray(lemma, dtype=bool) if adaptive else None,
        theorem_held=np.asarray(theorem, dtype=bool),
        stop_reason=cast("StopReason", stop),
        final_input=shape.input_signal(u),
        final_output=shape.output_signal(y),
        final_error=shape.output_signal(e),
        outputs=shape.output_signals(np.vstack(outputs)) if outputs is not None else None,
        experiments=np.asarray(recs["experiments"], dtype=np.int64) if isinstance(law, ModelFreeILC) else None,
        message=message,
        run_in=run_in,
    )


class Learner(LearnerFile):
    """Reference twin of :class:`poilc_rs.Learner` (dense G, the :class:`LawState` update of
    :func:`run_trials`); same constructor, records and save/load format."""

    def __init__(self, model: Any, reference: Any, law: Any, bounds: Any = None, u0: Any = None):
        self._law = check_law(law)
        refuse_run_in(reference)
        model = _reference_system(model, "model")
        self._shape, reference = trial_shape(model, model, reference)
        self._reference = self._shape.output_signal(reference.ravel())
        self._G = _dense(model, self._shape.horizon)
        self._constants = None
        if isinstance(self._law, AdaptiveWeightPOILC):
            self._constants = dense_constants(self._G) if bounds is None else as_constants(bounds)
        self._state = LawState(self._law, self._G, self._constants, horizon=self._shape.horizon)
        u0_flat = flat_signal(u0, "u0", self._shape, output=False)
        self._u = np.zeros(self._G.shape[1]) if u0_flat is None else u0_flat
        self._trial = 0
        # The model-free update in progress (eq. M4): the coming kind, Y_j, E_j, the experiment's
        # input, g_j, p_j and ‖g_{j−1}‖² (conjugate gradient), and the experiment count.
        self._kind = "trial"
        self._y_trial = np.zeros(self._G.shape[0])
        self._x = np.zeros(self._G.shape[1])
        self._g = np.zeros(self._G.shape[1]) if isinstance(self._law, ModelFreeILC) else None
        self._experiments = 0

    @property
    def trial(self) -> int:
        return self._trial

    @property
    def next_experiment(self) -> str:
        return self._kind

    @property
    def experiments(self) -> int:
        return self._experiments

    def next_input(self) -> FloatArray:
        return self._shape.input_signal((self._u if self._kind == "trial" else self._x).copy())

    def trial_input(self) -> FloatArray:
        return self._shape.input_signal(self._u.copy())

    def update(self, measured_output: Any) -> dict[str, Any]:
        y = flat_signal(measured_output, "measured_output", self._shape, output=True)
        assert y is not None
        if not np.all(np.isfinite(y)):
            raise ValueError("measured_output: holds a non-finite value")
        kind = self._kind
        e = self._reference.ravel() - (y if kind == "trial" else self._y_trial)
        e2 = float(e @ e)
        record: dict[str, Any] = dict.fromkeys(RECORD_KEYS)
        record.update(error_norm=np.sqrt(e2), f_zero=False, limits_infeasible=False, experiment=kind)
        if kind == "trial" and e2 == 0.0:
            return record
        if isinstance(self._law, ModelFreeILC):
            return self._update_model_free(y, e, record)
        out = self._state.step(self._u, e, y)
        if out is None:
            record["f_zero"] = True
            return record
        if out[1].get("infeasible"):
            record.update(limits_infeasible=True, message="the limits cannot all be met (dense reference QP)")
            return record
        self._u, rec = out
        record.update(rec)
        self._trial += 1
        return record

    def _update_model_free(self, y: FloatArray, e: FloatArray, record: dict[str, Any]) -> dict[str, Any]:
        """One measurement of a model-free update (eqs. M1–M4), dense."""
        law, q, r = self._law, self._state.q, self._state.r
        cg = law.method == "conjugate-gradient"
        if self._kind == "trial":
            self._y_trial = y.copy()
            self._x = self._u + (q * e)[::-1]  # the adjoint experiment's input U_j + R Q E_j
            self._kind = "adjoint"
            return record
        response = y - self._y_trial  # the zero-state response G δ (M4)
        if self._kind == "adjoint":
            g = response[::-1] / r
            self._g = g
            g2 = float(g @ (r * g))
            if law.step is not None:
                step, direction = law.step, g  # (M1)
            else:
                if cg:  # (M3)
                    previous = self._state._previous_g2
                    gamma = g2 / previous if self._state._direction is not None and previous > 0 else 0.0
                    direction = g if self._state._direction is None else g + gamma * self._state._direction
                    self._state._direction, self._state._previous_g2 = direction, g2
                self._x = self._u + (direction if cg else g)
                self._experiments += 1
                self._kind = "step"
                return record
        else:
            assert self._g is not None
            chosen = self._state._direction if cg else self._g
            assert chosen is not None
            direction = chosen
            q2 = float(response @ (q * response))
            step = float(self._g @ (r * direction)) / q2 if q2 > 0 else 0.0  # (M2), (M3)
        u_next = self._u + step * direction
        if law.u_max is not None:
            u_next = np.clip(u_next, -law.u_max, law.u_max)
        self._u = u_next
        self._experiments += 1
        self._trial += 1
        self._kind = "trial"
        record.update(beta=step, experiments=1 if law.step is not None else 2)
        return record

    def _trial_input(self) -> FloatArray:
        return self.trial_input()

    def _saved_model_free(self) -> dict[str, Any] | None:
        if not isinstance(self._law, ModelFreeILC):
            return None
        cg = self._law.method == "conjugate-gradient"
        n = self._G.shape[1]
        direction = self._state._direction
        return {
            "experiment": self._kind,
            "trial_output": np.zeros(0) if self._kind == "trial" else self._y_trial.copy(),
            "gradient": self._g,
            "direction": (np.zeros(n) if direction is None else direction) if cg else np.zeros(0),
            "previous_g2": None if not cg or direction is None else float(self._state._previous_g2),
            "experiments": self._experiments,
        }

    def _restore_model_free(self, saved: dict[str, Any]) -> None:
        law = self._law
        if not isinstance(law, ModelFreeILC):
            raise ValueError("state: holds a model-free update, but the law is not ModelFreeILC")
        n = self._G.shape[1]
        cg = law.method == "conjugate-gradient"
        if saved["gradient"].shape != (n,) or saved["direction"].shape != ((n,) if cg else (0,)):
            raise ValueError("state.mf_gradient: does not fit this law and horizon")
        self._g = saved["gradient"].copy()
        if cg:
            none = saved["previous_g2"] is None
            self._state._direction = None if none else saved["direction"].copy()
            self._state._previous_g2 = 0.0 if none else saved["previous_g2"]
        self._experiments = int(saved["experiments"])
        self._kind = "trial"
        if saved["experiment"] == "trial":
            return
        if saved["experiment"] == "step" and law.step is not None:
            raise ValueError('state.mf_experiment: is "step", but the law has a fixed step')
        self._y_trial = saved["trial_output"].copy()
        e = self._reference.ravel() - self._y_trial
        if saved["experiment"] == "adjoint":
            self._x = self._u + (self._state.q * e)[::-1]
        else:
            chosen = self._state._direction if cg else self._g
            assert chosen is not None
            self._x = self._u + chosen
        self._kind = saved["experiment"]

    def _model_markov(self) -> FloatArray:
        return np.ascontiguousarray(self._G[:, : self._shape.inputs]).ravel()

    def _f_current(self) -> float:
        return float(self._state.f)

    def _restore(self, trial: int, u: FloatArray, f_current: float) -> None:
        self._trial, self._u = trial, np.ravel(u).copy()
        self._state.f = f_current
        self._kind = "trial"
