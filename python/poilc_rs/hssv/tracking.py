"""A tracking design for the vehicle that holds on the whole uncertainty box of eq. 66.

The paper's law (eqs. 26–30 with w = 1, eq. 64) does not deliver the "high-performance
tracking ... with uncertain parameters" of its title on this model: the reproduction measures it
stalling or diverging, and the model-based laws (gradient POILC, NOILC) diverge on perturbed
plants of the box of eqs. 65–66. :func:`design` returns a design that does hold, for both
presets, with the nominal model and one setting for the whole box:

* **law**: model-free conjugate-gradient ILC (:class:`~poilc_rs.ModelFreeILC`,
  ``method="conjugate-gradient"``; eqs. M1–M3 of ``rust/filters/model_free.rs``). Its gradient
  Gᵀ E_j and its step are *measured* by two extra experiments on the true plant each update,
  never taken from the model, so a model error of eq. 65 cannot make it diverge: each update
  minimises ‖E‖ of the true plant along a conjugate direction (monotone by construction). It
  costs 3 plant runs an update (the trial and 2 experiments);
* **run-in**: the input starts ``run_in`` samples before the command of eq. 63
  (:func:`poilc_rs.with_run_in`; the error there does not count). The paper-consistent preset
  is non-minimum phase (zero at +1.39 rad/s): without a run-in its tracking stalls at
  ‖E‖/‖E_0‖ ≈ 0.19; on both presets the run-in also gives the input room to cancel the free
  response of x0 = [0, 0.1] before the command starts;
* **limit**: the cavitator deflection is clipped at :data:`DEFLECTION_LIMIT` (0.15 rad), the
  limit the design is held to; on the box the design stays below it, so the clip never acts.

The run-in is chosen by a stated rule on the nominal model only (:data:`RUN_IN_RULE`,
:func:`choose_run_in`), never per perturbed plant; :data:`DESIGN_RUN_IN` holds its result at the
paper's horizon and trial count (a test checks the rule still gives it). The reproduction's
"What tracking is achievable" experiment measures the design on the box.

The module also holds the study's filtered comparison design, the filter law an engineer would
try first: P-type learning with a zero-phase low-pass Q (:func:`filtered_law`), its gain and
cut-off chosen by the robust convergence check (:func:`poilc_rs.convergence` on the vertices of
the box, :data:`FILTER_RULE`, :func:`choose_filter`, :data:`FILTER_CHOICE`). It is certified to
converge on the whole box, and it tracks far worse than the design: the bandwidth the box leaves
a fixed filter is small.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from .._history import TrialHistory
from .._run_in import RunIn, with_run_in
from .._validation import as_count
from ..analysis import convergence
from ..laws import FilteredILC, ModelFreeILC
from ..plant import StateSpace
from ..trials import run_trials
from ..uncertainty import box_vertices
from . import vehicle

__all__ = [
    "DEFLECTION_LIMIT",
    "DESIGN_HORIZON",
    "DESIGN_RUN_IN",
    "DESIGN_TRIALS",
    "FILTER_CHOICE",
    "FILTER_CUTOFFS",
    "FILTER_GAINS",
    "FILTER_RULE",
    "RUN_IN_GRID",
    "RUN_IN_RULE",
    "RUN_IN_SATURATION",
    "TARGET_RATIO",
    "Design",
    "choose_filter",
    "choose_run_in",
    "design",
    "filtered_law",
    "low_pass",
]

#: The cavitator deflection limit the design is held to and clips at, rad (≈ 8.6°).
DEFLECTION_LIMIT: float = 0.15

#: The error ratio ‖E_K‖/‖E_0‖ the design must reach after :data:`DESIGN_TRIALS` updates on the
#: whole box of eq. 66.
TARGET_RATIO: float = 1e-3

#: Updates K of a run (the paper's 300) and the horizon N of the command (5 s at 1 ms).
DESIGN_TRIALS: int = 300
DESIGN_HORIZON: int = 5000

#: The run-ins (samples) :func:`choose_run_in` chooses from.
RUN_IN_GRID: tuple[int, ...] = (0, 100, 200, 300, 500, 1000)

#: A run-in has saturated when its nominal error ratio is within this factor of the grid's best.
RUN_IN_SATURATION: float = 1.1

#: The rule that chose the run-in, in words.
RUN_IN_RULE: str = (
    f"the smallest run-in of {RUN_IN_GRID} samples whose error ratio ||E_K||/||E_0|| after "
    f"K = {DESIGN_TRIALS} updates on the nominal plant (model = plant) is within "
    f"{RUN_IN_SATURATION:g} x the best of the grid (the run-in's benefit has saturated)"
)

#: The result of :data:`RUN_IN_RULE` per preset at N = :data:`DESIGN_HORIZON`,
#: K = :data:`DESIGN_TRIALS` (``tests/test_hssv_design.py`` re-derives it).
DESIGN_RUN_IN: dict[str, int] = {"physical": 200, "paper-consistent": 200}


#: The filtered comparison design of the reproduction's tracking study: P-type learning L = k /
#: G_m(1), k a fraction of the inverse DC gain of the nominal model (the learning acts in Q's
#: pass band, far below the 2.2 Hz resonance, where G ≈ G(1); the sign follows the DC gain, which
#: is negative on the paper-consistent preset), and Q the first-order low-pass of cut-off f_c
#: (:func:`low_pass`) applied zero-phase (forward-backward, eq. L3). The fractions k and the
#: cut-offs f_c (Hz; None: no Q) :func:`choose_filter` chooses from:
FILTER_GAINS: tuple[float, ...] = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
FILTER_CUTOFFS: tuple[float | None, ...] = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, None)

#: The rule that chose (k, f_c), in words.
FILTER_RULE: str = (
    f"of the grid k in {FILTER_GAINS} x 1/G_m(1), f_c in {FILTER_CUTOFFS} Hz (None: no Q), the pairs whose certified "
    "upper side of ||Q (I - L G_p)|| (eq. C1 of rust/convergence, poilc_rs.convergence) is below 1 on all 8 "
    "vertices of the eq. 66 box over the run-in horizon (N + s samples; it bounds the N-sample map too); of "
    f"those, the one with the least error ratio ||E_K||/||E_0|| after K = {DESIGN_TRIALS} updates on the "
    "nominal plant with the run-in"
)

#: The result of :data:`FILTER_RULE` per preset, (k, f_c), at N = :data:`DESIGN_HORIZON`, K =
#: :data:`DESIGN_TRIALS` (``tests/test_hssv_design.py`` re-derives it).
FILTER_CHOICE: dict[str, tuple[float, float | None]] = {"physical": (0.01, None), "paper-consistent": (0.005, 1.0)}


def low_pass(cutoff: float, dt: float) -> tuple[list[float], list[float]]:
    """The first-order Butterworth low-pass of cut-off ``cutoff`` Hz at sampling time ``dt`` s, by
    the bilinear transform with the cut-off pre-warped, K = tan(π f_c dt):

    Q(z) = K (z + 1) / ((1 + K) z + K − 1),                                             (LP1)

    as (num, den) in descending powers of z, normalised so that den[0] = 1 (Q(1) = 1)."""
    k = float(np.tan(np.pi * cutoff * dt))
    return [k / (1.0 + k), k / (1.0 + k)], [1.0, (k - 1.0) / (k + 1.0)]


def filtered_law(preset: vehicle.Preset, gain: float, cutoff: float | None) -> FilteredILC:
    """The filtered comparison law for ``preset``: L = ``gain`` / G_m(1), Q = :func:`low_pass`
    (``cutoff`` Hz) applied zero-phase, or no Q for ``cutoff=None`` (see :data:`FILTER_GAINS`)."""
    plant = vehicle.model(preset)
    a, b, c, d = (np.asarray(x, dtype=float) for x in (plant.A, plant.B, plant.C, plant.D))
    dc_gain = float((c @ np.linalg.solve(np.eye(a.shape[0]) - a, b) + d).item())
    q = None if cutoff is None else low_pass(cutoff, plant.dt or vehicle.SAMPLING_TIME)
    return FilteredILC.p_type(gain / dc_gain, Q=q, q_zero_phase=True)


def choose_filter(
    preset: vehicle.Preset, horizon: int = DESIGN_HORIZON, trials: int = DESIGN_TRIALS
) -> tuple[tuple[float, float | None] | None, dict[tuple[float, float | None], tuple[float, float]]]:
    """The (k, f_c) of :data:`FILTER_RULE` for ``preset``, and what it compared.

    Parameters
    ----------
    preset : {"physical", "paper-consistent"}
        The model preset.
    horizon : int
        N, the command samples (the design's run-in, :data:`DESIGN_RUN_IN`, comes on top).
    trials : int
        K, the updates of each nominal run.

    Returns
    -------
    tuple of (tuple or None, dict)
        The chosen (k, f_c), None when no pair of the grid is certified, and
        ``{(k, f_c): (certified upper side on the worst vertex, nominal ratio or nan)}``; the
        nominal ratio is run only for the certified pairs.
    """
    vehicle._check_preset(preset)
    horizon = as_count(horizon, "horizon")
    trials = as_count(trials, "trials")
    plant = vehicle.model(preset)
    run_in = DESIGN_RUN_IN[preset]
    reference = with_run_in(_command(plant, horizon), run_in)
    vertices = box_vertices(vehicle.UNCERTAINTY_BOUNDS_EQ66, domain="continuous")
    continuous = vehicle.continuous_matrices(None, preset)
    compared: dict[tuple[float, float | None], tuple[float, float]] = {}
    for gain in FILTER_GAINS:
        for cutoff in FILTER_CUTOFFS:
            law = filtered_law(preset, gain, cutoff)
            upper = convergence(
                plant, law, vertices, n=horizon + run_in, continuous_model=continuous
            ).lifted_bound.upper
            ratio = float("nan")
            if upper < 1.0:
                e = np.asarray(run_trials(plant, reference, law, trials, x0=vehicle.INITIAL_STATE).error_norm)
                ratio = float(e[-1] / e[0])
            compared[(gain, cutoff)] = (upper, ratio)
    certified = [key for key, (upper, _) in compared.items() if upper < 1.0]
    chosen = min(certified, key=lambda key: compared[key][1]) if certified else None
    return chosen, compared


def _law() -> ModelFreeILC:
    return ModelFreeILC(method="conjugate-gradient", u_max=DEFLECTION_LIMIT)


def _command(plant: StateSpace, horizon: int) -> np.ndarray:
    times = vehicle.time_grid(horizon, plant.dt or vehicle.SAMPLING_TIME, int(plant.relative_degree))
    return vehicle.pitch_rate_command(times)


def choose_run_in(
    preset: vehicle.Preset, horizon: int = DESIGN_HORIZON, trials: int = DESIGN_TRIALS
) -> tuple[int, dict[int, float]]:
    """The run-in of :data:`RUN_IN_RULE` for ``preset`` and the nominal ratios it compared.

    Runs the design's law on the nominal plant of :func:`~poilc_rs.hssv.model` (model = plant,
    x0 of Case 1, the command of eq. 63 over ``horizon`` samples) once per run-in of
    :data:`RUN_IN_GRID`.

    Parameters
    ----------
    preset : {"physical", "paper-consistent"}
        The model preset.
    horizon : int
        N, the command samples (the run-in comes on top).
    trials : int
        K, the updates of each run.

    Returns
    -------
    tuple of (int, dict)
        The chosen run-in s and ``{s: ||E_K||/||E_0||}`` over the grid.
    """
    vehicle._check_preset(preset)
    horizon = as_count(horizon, "horizon")
    trials = as_count(trials, "trials")
    plant = vehicle.model(preset)
    command = _command(plant, horizon)
    ratios: dict[int, float] = {}
    for samples in RUN_IN_GRID:
        reference: Any = command if samples == 0 else with_run_in(command, samples)
        history = run_trials(plant, reference, _law(), trials, x0=vehicle.INITIAL_STATE)
        e = np.asarray(history.error_norm)
        ratios[samples] = float(e[-1] / e[0]) if e[0] > 0 else 0.0
    best = min(ratios.values())
    chosen = next(s for s in RUN_IN_GRID if ratios[s] <= RUN_IN_SATURATION * best)
    return chosen, ratios


@dataclass(frozen=True, eq=False)
class Design:
    """A tracking design for one preset (see the module docstring): what :func:`design` returns.

    Attributes
    ----------
    preset : str
        The model preset it was chosen for (its nominal model is the design's model).
    law : ModelFreeILC
        The learning law (conjugate-gradient, clipped at ``u_max``).
    run_in : int
        s, the samples the input starts before the command (0: no run-in).
    u_max : float
        The cavitator deflection limit, rad (the law clips at it).
    horizon : int
        N, the samples of the command of eq. 63.
    rule : str
        The rule that chose the settings.
    """

    preset: str
    law: ModelFreeILC
    run_in: int
    u_max: float
    horizon: int
    rule: str

    def model(self) -> StateSpace:
        """The nominal model of the preset (:func:`~poilc_rs.hssv.model`), what the design knows."""
        return vehicle.model(cast(vehicle.Preset, self.preset))

    def reference(self) -> np.ndarray | RunIn:
        """The command of eq. 63 over ``horizon`` samples, with the run-in when ``run_in`` > 0."""
        command = _command(self.model(), self.horizon)
        return command if self.run_in == 0 else with_run_in(command, self.run_in)

    def run(self, plant: Any = None, trials: int = DESIGN_TRIALS, noise: Any = None, seed: int = 0) -> TrialHistory:
        """Runs the design with the nominal model on ``plant`` (default: the nominal plant).

        Parameters
        ----------
        plant : StateSpace, optional
            The true, possibly perturbed plant (e.g. eq. 65 on the continuous matrices,
            :func:`~poilc_rs.hssv.perturbed_matrices`), discrete at the model's dt; the law's
            experiments run on it.
        trials : int
            K, the updates.
        noise : FixedNoise or GaussianNoise, optional
            Measurement noise, as in :func:`poilc_rs.run_trials`: a noise that repeats every run
            cancels in the law's experiments, and a :class:`~poilc_rs.GaussianNoise` gives each
            plant experiment a draw of its own (eq. N1 of ``rust/noise.rs``); a ``TrialNoise`` or
            a moving ``SinusoidNoise`` is refused (``ValueError``).
        seed : int
            The noise seed.

        Returns
        -------
        TrialHistory
            Error norms over the command samples (the run-in excluded, eq. T1), the input over
            the whole horizon (s + N samples), ``experiments`` per update.
        """
        return run_trials(
            self.model(),
            self.reference(),
            self.law,
            trials,
            x0=vehicle.INITIAL_STATE,
            plant=plant,
            noise=noise,
            seed=seed,
        )

    def describe(self) -> str:
        """The design in words: law, run-in, limit, model and the rule."""
        dt = vehicle.SAMPLING_TIME
        return (
            f"HSSV tracking design, preset {self.preset!r}: model-free conjugate-gradient ILC "
            f"(ModelFreeILC(method='conjugate-gradient'), eqs. M1-M3; gradient and step measured on the "
            f"plant, 2 experiments an update) with the nominal model; run-in {self.run_in} samples "
            f"({self.run_in * dt:g} s) before the command of eq. 63 over {self.horizon} samples; cavitator "
            f"deflection clipped at {self.u_max:g} rad; x0 = {list(vehicle.INITIAL_STATE)}. "
            f"Run-in chosen as {self.rule}."
        )


def design(preset: vehicle.Preset, horizon: int = DESIGN_HORIZON) -> Design:
    """The tracking design of this module for ``preset``.

    Parameters
    ----------
    preset : {"physical", "paper-consistent"}
        The model preset (:data:`~poilc_rs.hssv.PRESETS`).
    horizon : int
        N, the samples of the command of eq. 63 (default 5000, the paper's 5 s at 1 ms). The
        run-in is the one chosen at the default horizon (:data:`DESIGN_RUN_IN`).

    Returns
    -------
    Design
        Law, run-in, limit and rule; ``Design.run(plant)`` runs it.

    Examples
    --------
    >>> from poilc_rs import hssv
    >>> d = hssv.design("paper-consistent")
    >>> d.run_in, d.u_max
    (200, 0.15)
    >>> h = d.run(trials=3)
    >>> bool(h.error_norm[-1] < h.error_norm[0]), h.run_in
    (True, 200)
    """
    vehicle._check_preset(preset)
    horizon = as_count(horizon, "horizon")
    return Design(
        preset=preset,
        law=_law(),
        run_in=DESIGN_RUN_IN[preset],
        u_max=DEFLECTION_LIMIT,
        horizon=horizon,
        rule=RUN_IN_RULE,
    )
