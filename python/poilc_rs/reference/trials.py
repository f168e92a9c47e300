"""NumPy reference of the trial loop (eqs. 12, 19, 21, 31, 37, 61) — dense and plain.

Same signature and semantics as :func:`poilc_rs.run_trials`; see there and
:class:`poilc_rs.TrialHistory`.
"""

from __future__ import annotations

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


def gaussian_noise(variance: float | FloatArray, seed: int, trial: int, n: int) -> FloatArray:
    """The counter-based Gaussian draw of :mod:`poilc_rs.noise`, vectorised, over n flat output
    entries; a variance per channel (length p) scales entry i by √variance[i mod p]."""
    key = splitmix64(splitmix64(np.uint64(seed)) ^ np.uint64(trial))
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
    if isinstance(law, ModelFreeILC) and not (noise is None or isinstance(noise, FixedNoise)):
        raise ValueError("noise: ModelFreeILC takes no noise or a FixedNoise (which cancels in each experiment)")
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
        if isinstance(self._law, ModelFreeILC):
            raise ValueError(
                "law: ModelFreeILC needs plant experiments between trials, which the Learner does not ask for"
            )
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

    @property
    def trial(self) -> int:
        return self._trial

    def next_input(self) -> FloatArray:
        return self._shape.input_signal(self._u.copy())

    def update(self, measured_output: Any) -> dict[str, Any]:
        y = flat_signal(measured_output, "measured_output", self._shape, output=True)
        assert y is not None
        e = self._reference.ravel() - y
        e2 = float(e @ e)
        record: dict[str, Any] = dict.fromkeys(RECORD_KEYS)
        record.update(error_norm=np.sqrt(e2), f_zero=False, limits_infeasible=False)
        if e2 == 0.0:
            return record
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

    def _model_markov(self) -> FloatArray:
        return np.ascontiguousarray(self._G[:, : self._shape.inputs]).ravel()

    def _f_current(self) -> float:
        return float(self._state.f)

    def _restore(self, trial: int, u: FloatArray, f_current: float) -> None:
        self._trial, self._u = trial, np.ravel(u).copy()
        self._state.f = f_current
