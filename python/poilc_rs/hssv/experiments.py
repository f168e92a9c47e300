"""The experiments of ``poilc-rs reproduce``: the paper's section 5, one function a figure.

Each :class:`Experiment` (:data:`EXPERIMENTS`) is a function ``(preset, config) -> dict``
returning the measured numbers, the paper's claims it tests (quoted with their equation /
figure number, the measured value, whether the claim held, and the open choice that decided
it; the thresholds are in :mod:`poilc_rs.hssv.criteria`) and optionally a matplotlib figure.

Every law experiment runs the library's laws exactly as implemented, with their documented
defaults. S², λ(G + Gᵀ) come from :func:`poilc_rs.spectral_bounds` and μ from
:func:`poilc_rs.uncertainty_measure` (both matrix-free). No number is ever filled in by hand or
fitted to the paper's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from functools import cache
from pathlib import Path
from typing import Any, Literal, cast

import numpy as np

from .._history import STOP_DIVERGED, STOP_F_ZERO
from .._run_in import with_run_in
from ..analysis import convergence
from ..laws import (
    F0_RULES,
    F_SIGN_CHOICES,
    PSI_CHOICES,
    AdaptiveWeightPOILC,
    ConstrainedILC,
    GradientPOILC,
    ModelFreeILC,
    NormOptimalILC,
    OwensFengPOILC,
)
from ..lifted import LiftedOperator
from ..noise import GaussianNoise
from ..plant import StateSpace
from ..spectral import spectral_bounds
from ..sweeps import sweep
from ..trials import run_trials
from ..uncertainty import (
    PERTURBATION_DOMAINS,
    THEOREM2_MU_BOUND,
    Perturbations,
    box_vertices,
    random_box,
    uncertainty_measure,
)
from . import tracking, vehicle
from .criteria import (
    BETA_VANISHED_RATIO,
    BOUNDED_FACTOR,
    CASE2_DEFAULT_DOMAIN,
    CASE2_DEFAULT_SIGNS,
    CONVERGED_RATIO,
    END_POINT_TOLERANCE,
    PAPER_MU_EQ66,
    PAPER_MU_EQ67,
    claim,
    preset_choice,
    rises_above_floor,
)
from .figures import choose_scale, error_axes, new_figure, output_axes
from .report import format_value, short_value


@dataclass(frozen=True)
class ReproduceConfig:
    """Settings shared by all experiments.

    Attributes:
        out: output directory (``results.json``, ``REPORT.md``, ``figures/``).
        presets: HSSV model presets to run (see :data:`poilc_rs.vehicle.PRESETS`).
        trials: ILC trials (iterations j) per run; the paper shows 300.
        horizon: lifted dimension N (samples per trial); 5000 = the paper's 5 s at 1 ms.
        dt: sampling time, s (the paper's 0.001).
        seed: seed of the measurement-noise generator (Case 3).
        figures: whether to draw PNG figures.
        store_outputs: save every trial's output of Case 1 to ``outputs/case1-<preset>.npz``.
        box_samples: random samples of the uncertainty box (``random_box``, seed 0) the tracking
            study runs its design on besides the 8 vertices (default 0 keeps the reproduction
            short; the full study is 1000, ``--box-samples 1000``).
    """

    out: Path
    presets: tuple[str, ...] = vehicle.PRESETS
    trials: int = 300
    horizon: int = 5000
    dt: float = vehicle.SAMPLING_TIME
    seed: int = 0
    figures: bool = True
    store_outputs: bool = False
    box_samples: int = 0

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["out"] = str(self.out)
        data["presets"] = list(self.presets)
        return data


ExperimentFunction = Callable[[str | None, ReproduceConfig], dict]


@dataclass(frozen=True)
class Experiment:
    """One experiment: ``function(preset, config)`` -> ``{"numbers", "claims", "figure"}``.

    ``per_preset=False`` experiments do not depend on the model and run once with preset None.
    """

    name: str
    title: str
    function: ExperimentFunction
    per_preset: bool = True
    #: What was run, in plain words for REPORT.md (``{trials}``, ``{horizon}``, ``{dt_ms}``,
    #: ``{duration_s}`` and ``{box_samples}`` are filled in from the configuration).
    setup: str = ""
    #: The quantities REPORT.md tables for this experiment: (name in words with unit, key of
    #: the numbers); every other number is in results.json only.
    quantities: tuple[tuple[str, str], ...] = ()

    @property
    def description(self) -> str:
        return " ".join((self.function.__doc__ or "").split())


#: Fig. 10: the weights w swept, and the relative change of the final error that counts as an
#: effect of w at all.
WEIGHT_SWEEP: tuple[float, ...] = (0.01, 0.1, 1.0, 10.0, 100.0)
WEIGHT_EFFECT_MIN: float = 1e-3

#: Extension: NOILC effort penalties q (input_weight) and input boxes (fractions of the peak
#: |δ_c| of the unconstrained NOILC on the nominal plant) for the trade-off curve.
INPUT_WEIGHT_SWEEP: tuple[float, ...] = (0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)
INPUT_LIMIT_FRACTIONS: tuple[float, ...] = (1.0, 0.8, 0.6, 0.4, 0.2)
#: The deflection limit of the limited runs, as a fraction of that peak; and the penalty used.
DEFLECTION_LIMIT_FRACTION: float = 0.5
EFFORT_PENALTY: float = 1e-2
#: How far past u_max the exact constrained law's max |δ_c| may be and still respect the limit.
EXACT_LIMIT_TOLERANCE: float = 1e-9
#: The exact constrained law (a QP a trial, ~0.05–0.15 s at N = 5000 on a loaded 2-core machine)
#: runs on these cases only and for at most this many trials; it is compared with the clipped
#: law's error at the same trial.
EXACT_LIMIT_CASES: tuple[str, ...] = ("case1", "case2_eq66")
EXACT_LIMIT_TRIALS: int = 30

#: The extension's laws in words (figure legends).
LAW_LABELS: dict[str, str] = {
    "gradient": "gradient",
    "gradient_limited": "gradient, |δ_c| limited",
    "noilc": "NOILC",
    "noilc_limited": "NOILC, |δ_c| limited",
    "noilc_constrained": "NOILC, |δ_c| limited exactly (QP)",
    "noilc_penalty": f"NOILC, effort penalty {EFFORT_PENALTY:g}",
}

#: Trials thinned to for the 3-D view of Fig. 5.
SURFACE_TRIALS: int = 31


def clear_caches() -> None:
    """Forgets the cached setups and runs (the runner calls it after the last experiment)."""
    _run.cache_clear()
    _setup.cache_clear()


@cache
def _setup(preset: str, horizon: int, dt: float) -> dict[str, Any]:
    """Nominal model, command, and (S², λ_max, λ_min) of G + Gᵀ for one preset (cached)."""
    plant = vehicle.model(cast(vehicle.Preset, preset), dt)
    times = vehicle.time_grid(horizon, dt, int(plant.relative_degree))
    reference_signal = vehicle.pitch_rate_command(times)
    operator = LiftedOperator.from_plant(plant, horizon)
    b = spectral_bounds(operator)
    how = b.method if b.inertia_method == "none" else f"{b.method}, certified by {b.inertia_method} inertia counts"
    facts = {
        "s2": b.s2.estimate,
        "s2_lower": b.s2.lower,
        "s2_upper": b.s2.upper,
        "lambda_max": b.lambda_max.estimate,
        "lambda_max_lower": b.lambda_max.lower,
        "lambda_max_upper": b.lambda_max.upper,
        "lambda_min": b.lambda_min.estimate,
        "lambda_min_lower": b.lambda_min.lower,
        "lambda_min_upper": b.lambda_min.upper,
        "definiteness": str(b.definiteness),
        "spectral_method": f"poilc_rs.spectral_bounds ({how})",
    }
    return {"plant": plant, "operator": operator, "times": times, "reference": reference_signal, "spectra": facts}


def _spectra(preset: str, config: ReproduceConfig) -> dict[str, Any]:
    return _setup(preset, config.horizon, config.dt)["spectra"]


def _bounds(preset: str, config: ReproduceConfig) -> tuple[float, float, float]:
    facts = _spectra(preset, config)
    return facts["s2"], facts["lambda_max"], facts["lambda_min"]


def _perturbed_plant(preset: str, config: ReproduceConfig, deltas: Sequence[float], domain: str) -> StateSpace:
    """Eq. 65 on the chosen matrices (see :func:`poilc_rs.hssv.perturbed_matrices`), as a
    discrete plant."""
    a, b, c, d = vehicle.perturbed_matrices(
        deltas,
        domain=cast(Literal["continuous", "discrete"], domain),
        preset=cast(vehicle.Preset, preset),
        dt=config.dt,
    )
    if domain == "continuous":
        return StateSpace.from_continuous(a, b, c, d, dt=config.dt)
    return StateSpace(a, b, c, d, dt=config.dt)


def _mu(nominal: StateSpace, perturbed: StateSpace, horizon: int) -> float | None:
    """μ = ‖P‖², P = ΔG G⁻¹ (eqs. 53–55), or None when it is not finite (G⁻¹ or ΔG overflow)."""
    try:
        value = float(uncertainty_measure(nominal, perturbed, horizon).mu.estimate)
    except (ValueError, FloatingPointError, OverflowError):
        return None
    return value if math.isfinite(value) else None


def _parallel_map(function: Callable, items: Sequence) -> list:
    """``[function(x) for x in items]`` on two threads (the Rust core releases the GIL)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(function, items))


def _rises(history: Any) -> int:
    """Trials that raised ‖E_j‖ above the rounding floor (:func:`criteria.rises_above_floor`)."""
    return rises_above_floor(history.error_norm, int(np.asarray(history.final_output).size))


def _monotone(history: Any) -> bool:
    """Monotone above the rounding floor (a wobble of ‖E_j‖ at 1e−13 is not a rise)."""
    return _rises(history) == 0


def _rises_text(count: int) -> str:
    return "no rise" if count == 0 else f"{count} rise" + ("" if count == 1 else "s")


def _summary(history: Any) -> dict[str, Any]:
    """The numbers every run reports (``monotone`` above the rounding floor,
    ``strictly_monotone`` as :attr:`TrialHistory.monotone` judges it)."""
    e = np.asarray(history.error_norm)
    out = {
        "initial_error_norm": float(e[0]),
        "final_error_norm": float(e[-1]),
        "final_ratio": float(e[-1] / e[0]) if e[0] > 0 else 0.0,
        "monotone": _monotone(history),
        "strictly_monotone": bool(history.monotone),
        "rises_above_floor": _rises(history),
        "theorem_violations": int(np.count_nonzero(~np.asarray(history.theorem_held))),
        "updates": int(history.updates),
        "stop_reason": history.stop_reason,
        "max_abs_input": float(np.max(np.abs(history.final_input))),
    }
    if history.lemma_held is not None:
        out["lemma_violations"] = int(np.count_nonzero(~np.asarray(history.lemma_held)))
    return out


def _trials_to(history: Any, fraction: float) -> int | None:
    """First trial j with ‖E_j‖ ≤ fraction · ‖E_0‖, or None."""
    e = np.asarray(history.error_norm)
    hit = np.flatnonzero(e <= fraction * e[0])
    return int(hit[0]) if hit.size else None


@cache
def _run(
    preset: str,
    config: ReproduceConfig,
    law: Any,
    perturbation: tuple | None = None,
    noise: Any = None,
    record_outputs: bool = False,
    trials: int | None = None,
) -> Any:
    """One cached run of the trial loop on a preset: model = nominal; plant = nominal or the
    eq. 65 perturbation ``(deltas, domain)``; x0 of Case 1; noise seeded with config.seed."""
    setup = _setup(preset, config.horizon, config.dt)
    bounds = _bounds(preset, config) if isinstance(law, AdaptiveWeightPOILC) else None
    plant = None if perturbation is None else _perturbed_plant(preset, config, perturbation[0], perturbation[1])
    return run_trials(
        setup["plant"],
        setup["reference"],
        law,
        config.trials if trials is None else trials,
        x0=vehicle.INITIAL_STATE,
        plant=plant,
        noise=noise,
        seed=config.seed,
        bounds=bounds,
        record_outputs=record_outputs,
    )


def _true_error(preset: str, config: ReproduceConfig, u: np.ndarray, perturbation: tuple | None = None) -> np.ndarray:
    """r − (G_plant u + d): the noise-free error of the input u."""
    setup = _setup(preset, config.horizon, config.dt)
    plant = setup["plant"] if perturbation is None else _perturbed_plant(preset, config, *perturbation)
    return setup["reference"] - plant.simulate(u, vehicle.INITIAL_STATE)


def _constrained_noilc(u_max: float) -> ConstrainedILC:
    """The box |u| <= u_max as a constraint of NOILC's (w = 1) QP: ConstrainedILC with
    Q = R = 1, NormOptimalILC(w=1)'s update when the box is inactive."""
    return ConstrainedILC(Q=1.0, R=1.0, u_min=-u_max, u_max=u_max)


def _series(history: Any) -> list[float]:
    return [float(v) for v in history.error_norm]


# --- experiments that need no learning law ---------------------------------------------------


def command_figure(preset: str | None, config: ReproduceConfig) -> dict:
    """Fig. 2: the desired pitch rate of eq. 63 (T = 5 s, amplitude 0.2 rad/s) on the lifted
    output grid t = dt ... N dt, its peak and its value after T."""
    times = vehicle.time_grid(config.horizon, config.dt, 1)
    command = vehicle.pitch_rate_command(times)
    peak_index = int(np.argmax(command))
    after = command[times > vehicle.COMMAND_PERIOD]
    numbers = {
        "first_time_s": float(times[0]),
        "last_time_s": float(times[-1]),
        "peak_rad_per_s": float(command[peak_index]),
        "peak_time_s": float(times[peak_index]),
        "max_abs_after_T_rad_per_s": float(np.max(np.abs(after))) if after.size else None,
        "samples_after_T": int(after.size),
    }
    covers = bool(times[-1] >= vehicle.COMMAND_PERIOD - 0.5 * config.dt)
    claims = [
        claim(
            "Figure 2 shows the desired output of the system in 5 sec (T = 5).",
            "Fig. 2, eq. 63",
            f"grid {format_value(numbers['first_time_s'])} ... {format_value(numbers['last_time_s'])} s, "
            f"peak {format_value(numbers['peak_rad_per_s'])} rad/s at {format_value(numbers['peak_time_s'])} s",
            covers,
            f"horizon N = {config.horizon} at dt = {config.dt} s; output grid starts at l dt with l = 1",
            label="the command lasts T = 5 s",
            number=f"output grid ends at {short_value(numbers['last_time_s'])} s",
            decided_by="horizon N dt (the grid starts at dt: l = 1)",
        ),
        claim(
            "For longer times, according to Eq. (63), desired output is kept constant at zero.",
            "Sec. 5, eq. 63",
            "no sample after T on this grid"
            if numbers["max_abs_after_T_rad_per_s"] is None
            else f"max |q_com| after T = {format_value(numbers['max_abs_after_T_rad_per_s'])}",
            None if numbers["max_abs_after_T_rad_per_s"] is None else numbers["max_abs_after_T_rad_per_s"] == 0.0,
            "q_com = 0 for t > T as printed in eq. 63",
            label="the command is 0 after T",
            number="no sample after T"
            if numbers["max_abs_after_T_rad_per_s"] is None
            else f"max {short_value(numbers['max_abs_after_T_rad_per_s'])} rad/s",
            decided_by="testable only when N dt > T",
        ),
    ]
    figure = new_figure(config.figures, figsize=(6, 3.5))
    if figure is not None:
        axes = figure.add_subplot()
        fine = np.linspace(0.0, max(times[-1], vehicle.COMMAND_PERIOD), 2001)
        axes.plot(fine, vehicle.pitch_rate_command(fine), label="q_com, eq. 63")
        axes.set_xlabel("t (s)")
        axes.set_ylabel("pitch rate (rad/s)")
        axes.set_title("Fig. 2: desired pitch rate command")
        axes.grid(True, alpha=0.3)
        axes.legend()
        figure.tight_layout()
    return {"numbers": numbers, "claims": claims, "figure": figure}


def _spectra_text(facts: dict[str, Any]) -> str:
    return (
        f"S^2 = {format_value(facts['s2'])}, lambda(G+G^T) in [{format_value(facts['lambda_min'])}, "
        f"{format_value(facts['lambda_max'])}] ({facts['spectral_method']})"
    )


def model_facts(preset: str | None, config: ReproduceConfig) -> dict:
    """Model facts of section 5 for one preset: continuous poles and the zero of q/δ_c (minimum
    or non-minimum phase), stability, the relative degree l (eq. 6) and g_l after ZOH at dt,
    and S² = λ_max(GᵀG) and the extreme eigenvalues of G + Gᵀ at N = horizon (eqs. 13-14, 28)
    with brackets and the resulting definiteness (poilc_rs.spectral_bounds, matrix-free beyond
    N = 256)."""
    assert preset is not None
    poles = vehicle.poles(cast(vehicle.Preset, preset))
    zeros = vehicle.pitch_rate_zeros(cast(vehicle.Preset, preset))
    setup = _setup(preset, config.horizon, config.dt)
    plant = setup["plant"]
    a_d = np.asarray(plant.A, dtype=float)
    relative_degree = int(plant.relative_degree)
    markov = np.asarray(setup["operator"].markov_parameters, dtype=float)
    numbers: dict[str, Any] = {
        "pole_real": float(poles[-1].real),
        "pole_imag_abs": float(abs(poles[-1].imag)),
        "zero_q_over_delta_c": float(zeros[0].real),
        "minimum_phase": bool(np.all(zeros.real < 0)),
        "continuous_stable": bool(np.all(poles.real < 0)),
        "discrete_spectral_radius": float(np.max(np.abs(np.linalg.eigvals(a_d)))),
        "relative_degree": relative_degree,
        "leading_markov_parameter": float(markov[0]),
        "horizon": config.horizon,
    }
    facts = setup["spectra"]
    for key in (
        "s2",
        "s2_lower",
        "s2_upper",
        "lambda_max",
        "lambda_max_lower",
        "lambda_max_upper",
        "lambda_min",
        "lambda_min_lower",
        "lambda_min_upper",
    ):
        numbers[key] = float(facts[key])
    definiteness = {"positive": "positive definite", "negative": "negative definite"}.get(
        facts["definiteness"], facts["definiteness"]
    )
    numbers["spectral_method"] = facts["spectral_method"]
    numbers["sign_definiteness"] = definiteness
    choice = preset_choice(preset)
    sym_measured = (
        f"lambda(G + G^T) in [{format_value(numbers['lambda_min'])}, {format_value(numbers['lambda_max'])}] "
        f"at N = {config.horizon}: {definiteness}"
    )
    claims = [
        claim(
            "The relative degree of the system is 1 (l = 1).",
            "Sec. 5, eq. 6",
            f"l = {relative_degree}, g_l = {format_value(numbers['leading_markov_parameter'])}",
            relative_degree == 1,
            f"{choice}; ZOH at dt = {config.dt} s, D = 0",
            label="relative degree l = 1",
            number=f"l = {relative_degree}",
            decided_by="zero-order hold, D = 0",
        ),
        claim(
            "The pitch rate of a supercavitating vehicle has non-minimum phase behavior.",
            "Summary, Sec. 1",
            f"zero of q/delta_c at s = {format_value(numbers['zero_q_over_delta_c'])}",
            not numbers["minimum_phase"],
            choice,
            label="pitch rate is non-minimum phase",
            number=f"zero at s = {short_value(numbers['zero_q_over_delta_c'])} 1/s",
            decided_by="the preset (sign of the angle-of-attack-rate forces)",
        ),
        claim(
            "Eigenvalue of G + G^T consists of both positive and negative ones. This declares that "
            "G + G^T is sign-indefinite",
            "Sec. 5, eq. 14",
            sym_measured,
            None if definiteness == "undetermined" else definiteness == "indefinite",
            f"{choice}; N = {config.horizon}, dt = {config.dt} s",
            label="G + G^T is sign-indefinite",
            number=f"min eigenvalue {short_value(numbers['lambda_min'])}",
            decided_by="the preset; certified bracket at the full horizon",
        ),
        claim(
            "Term F_j != 0 denotes that the maximum Eigenvalue of G + G^T is nonzero.",
            "Sec. 5, Case 1",
            f"max lambda(G + G^T) = {format_value(numbers.get('lambda_max'))}",
            numbers["lambda_max"] != 0.0,
            f"{choice}; N = {config.horizon}",
            label="max eigenvalue of G + G^T is nonzero",
            number=f"max eigenvalue {short_value(numbers['lambda_max'])}",
            decided_by="none: it is at least the diagonal 2 g_1"
            + (" > 0" if numbers["leading_markov_parameter"] > 0 else ""),
        ),
    ]
    figure = new_figure(config.figures, figsize=(10, 3.5))
    if figure is not None:
        axes = figure.add_subplot(121)
        axes.plot(setup["times"], markov)
        axes.set_xlabel("t (s)")
        axes.set_ylabel("Markov parameter g (rad/s per rad)")
        axes.set_title(f"Impulse response (G's first column), {preset}")
        axes.grid(True, alpha=0.3)
        axes = figure.add_subplot(122)
        # The response to a unit step of δ_c from x0 = 0: the running sum of the Markov parameters.
        axes.plot(setup["times"], np.cumsum(markov))
        axes.set_xlabel("t (s)")
        axes.set_ylabel("pitch rate (rad/s per rad)")
        axes.set_title(f"Step response, {preset}: zero at s = {numbers['zero_q_over_delta_c']:.3g}")
        axes.grid(True, alpha=0.3)
        figure.tight_layout()
    return {"numbers": numbers, "claims": claims, "figure": figure}


# --- experiments with the learning laws ------------------------------------------------------


def owens_feng_vs_adaptive_weight(preset: str | None, config: ReproduceConfig) -> dict:
    """Fig. 3: the conventional Owens-Feng POILC (eq. 23, w = 1) against the adaptive-weight
    POILC (eqs. 26-30, w = 1, library defaults) on the nominal plant from x0 = [0, 0.1],
    u_0 = 0, for config.trials trials at N = horizon. Measures ||E_j|| per trial for both laws,
    the final ratios ||E_J||/||E_0||, monotonicity, and plots y_J(t) of both against q_com."""
    assert preset is not None
    facts = _spectra(preset, config)
    setup = _setup(preset, config.horizon, config.dt)
    conventional = _run(preset, config, OwensFengPOILC(w=1.0))
    adaptive = _run(preset, config, AdaptiveWeightPOILC(w=1.0))
    c, a = _summary(conventional), _summary(adaptive)
    numbers = {f"owens_feng_{k}": v for k, v in c.items()}
    numbers.update({f"adaptive_{k}": v for k, v in a.items()})
    numbers["definiteness"] = facts["definiteness"]
    choice = f"{preset_choice(preset)}; w = 1 for both; adaptive: f0, f_sign, psi at library defaults"
    claims = [
        claim(
            "G + G^T is sign-indefinite ... Thus, the closed-loop error fails to converge as seen in Fig. 3 "
            "if the conventional POILC is used.",
            "Sec. 5, Fig. 3",
            f"Owens-Feng ||E_J||/||E_0|| = {format_value(c['final_ratio'])} after {c['updates']} trials "
            f"(G + G^T {facts['definiteness']})",
            None if facts["definiteness"] != "indefinite" else c["final_ratio"] > CONVERGED_RATIO,
            choice
            + f"; 'fails to converge' = ratio > {CONVERGED_RATIO:g}; n/a when G + G^T is not indefinite (premise)",
            label="conventional POILC fails to converge",
            number=f"error ratio {short_value(c['final_ratio'])}",
            decided_by=f"premise: G + G^T indefinite; fails = ratio > {CONVERGED_RATIO:g}",
        ),
        claim(
            "In contrast, the proposed ILC technique offers a perfect tracking.",
            "Sec. 5, Fig. 3",
            f"adaptive ||E_J||/||E_0|| = {format_value(a['final_ratio'])}, monotone: {format_value(a['monotone'])}",
            a["final_ratio"] <= CONVERGED_RATIO,
            choice + f"; 'perfect tracking' = ratio <= {CONVERGED_RATIO:g}",
            label="adaptive-weight POILC tracks perfectly",
            number=f"error ratio {short_value(a['final_ratio'])}",
            decided_by=f"perfect = ratio <= {CONVERGED_RATIO:g}; law defaults for F_0, sign rule, Psi",
        ),
        claim(
            "The adaptive-weight POILC tracks better than the conventional one (Fig. 3).",
            "Sec. 5, Fig. 3",
            f"final ||E_J||: adaptive {format_value(a['final_error_norm'])} vs Owens-Feng {format_value(c['final_error_norm'])}",
            a["final_error_norm"] < c["final_error_norm"],
            choice,
            label="adaptive tracks better than conventional",
            number=f"final error {short_value(a['final_error_norm'])} vs {short_value(c['final_error_norm'])} rad/s",
            decided_by="law defaults for F_0, sign rule, Psi",
        ),
    ]
    figure = new_figure(config.figures, figsize=(10, 4))
    if figure is not None:
        error_axes(
            figure,
            121,
            {"Owens-Feng (eq. 23)": conventional, "adaptive weight (eqs. 26-30)": adaptive},
            f"Fig. 3: error norm, preset {preset}",
        )
        output_axes(
            figure,
            122,
            setup["times"],
            setup["reference"],
            {"Owens-Feng y_J": conventional.final_output, "adaptive y_J": adaptive.final_output},
            f"Fig. 3: pitch rate after {c['updates']} trials",
        )
        figure.tight_layout()
    series = {"owens_feng_error_norm": _series(conventional), "adaptive_error_norm": _series(adaptive)}
    return {"numbers": numbers, "claims": claims, "figure": figure, "series": series}


def _lemma_theorem_claims(s: dict[str, Any], history: Any, choice: str, where: str) -> list[dict]:
    beta = np.abs(np.asarray(history.beta)) if history.beta is not None else np.array([0.0])
    beta_final, beta_max = float(beta[-1]) if beta.size else 0.0, float(np.max(beta)) if beta.size else 0.0
    f = np.asarray(history.f) if history.f is not None else np.array([])
    f_nonzero = bool(np.all(f != 0.0)) and history.stop_reason != STOP_F_ZERO
    return [
        claim(
            "the error norm converges monotonically to zero",
            f"Theorem 1, eqs. 37-38 ({where})",
            f"||E_J||/||E_0|| = {format_value(s['final_ratio'])}; monotone: {format_value(s['monotone'])} "
            f"({s['rises_above_floor']} of {s['updates']} trials raise ||E_j|| above the rounding floor, "
            f"{s['theorem_violations']} with ||E_(j+1)|| >= ||E_j||)",
            bool(s["monotone"] and s["final_ratio"] <= CONVERGED_RATIO),
            choice,
            label="error converges monotonically to zero",
            number=f"error ratio {short_value(s['final_ratio'])}, {_rises_text(s['rises_above_floor'])}",
            decided_by=f"converged = ratio <= {CONVERGED_RATIO:g}; rises above the rounding floor",
        ),
        claim(
            "||E_(j+1)|| <= rho_(j+1) ||E_j|| (the Lemma)",
            f"Lemma, eq. 31 ({where})",
            f"{s.get('lemma_violations', 'n/a')} of {s['updates']} trials violate it",
            None if "lemma_violations" not in s else s["lemma_violations"] == 0,
            choice + "; rho of eq. 27 with F_j",
            label="the Lemma's bound holds every trial",
            number=f"{s.get('lemma_violations', 'n/a')} of {s['updates']} trials violate it",
            decided_by="rho of eq. 27 with F_j",
        ),
        claim(
            "beta_j -> 0",
            f"Result 1, eq. 46 ({where})",
            f"|beta_J| = {format_value(beta_final)}, max |beta_j| = {format_value(beta_max)}",
            bool(beta_final <= BETA_VANISHED_RATIO * beta_max),
            choice + f"; '-> 0' = |beta_J| <= {BETA_VANISHED_RATIO:g} max|beta|",
            label="beta_j tends to 0",
            number=f"last/largest |beta| {short_value(beta_final / beta_max if beta_max > 0 else 0.0)}",
            decided_by=f"tends to 0 = last/largest <= {BETA_VANISHED_RATIO:g}",
        ),
        claim(
            "F_j != 0",
            f"Sec. 5, Case 1; condition of Theorem 1 ({where})",
            f"F_j != 0 in all {f.size} updates: {format_value(f_nonzero)}; stop: {history.stop_reason}",
            f_nonzero,
            choice,
            label="F_j is never 0",
            number=f"{int(np.count_nonzero(f != 0.0))} of {f.size} updates nonzero",
            decided_by="none",
        ),
    ]


def _adaptive_numbers(history: Any, prefix: str = "") -> dict[str, Any]:
    s = _summary(history)
    beta = np.asarray(history.beta) if history.beta is not None else np.array([])
    f = np.asarray(history.f) if history.f is not None else np.array([])
    s["beta_first"] = float(beta[0]) if beta.size else None
    s["beta_final_abs"] = float(abs(beta[-1])) if beta.size else None
    s["beta_max_abs"] = float(np.max(np.abs(beta))) if beta.size else None
    s["beta_sign_changes"] = int(np.count_nonzero(np.diff(np.sign(beta)) != 0)) if beta.size > 1 else 0
    s["f_nonzero_all"] = bool(np.all(f != 0.0)) and history.stop_reason != STOP_F_ZERO
    s["trials_to_converged"] = _trials_to(history, CONVERGED_RATIO)
    return {prefix + k: v for k, v in s.items()}


def case1_perfect_model(preset: str | None, config: ReproduceConfig) -> dict:
    """Fig. 4-5, Case 1: adaptive-weight POILC with w = 1 (index 26 / eq. 64) on the perfect
    model, x0 = [0, 0.1], config.trials trials. Measures ||E_j|| per trial, the final ||E_J||,
    whether ||E_j|| was monotone (Theorem 1), the Lemma-31 and Theorem-1 violations of the
    trial loop's certificate, beta_j -> 0 (Result 1), F_j != 0, the error at the first sample
    (eq. 68), and draws Fig. 4 (error norm, y_J vs q_com) and Fig. 5 (y_j(t) over a thinned set
    of trials; every trial's output is saved only with --store-outputs)."""
    assert preset is not None
    facts = _spectra(preset, config)
    setup = _setup(preset, config.horizon, config.dt)
    want_outputs = config.figures or config.store_outputs
    history = _run(preset, config, AdaptiveWeightPOILC(w=1.0), record_outputs=want_outputs)
    numbers = _adaptive_numbers(history)
    numbers["first_sample_error_final"] = float(history.final_error[0])
    numbers["s2"], numbers["lambda_max"], numbers["lambda_min"] = facts["s2"], facts["lambda_max"], facts["lambda_min"]
    # |β_(j+1)| = |F_j| ‖E_j‖² / (2 (w + ‖E_j‖² S²)) < |F_j| / (2 S²) (eqs. 29-30): the step
    # the printed law can take at most, for F = −λ_max and F = −λ_min.
    numbers["beta_cap_lambda_max"] = abs(facts["lambda_max"]) / (2.0 * facts["s2"])
    numbers["beta_cap_lambda_min"] = abs(facts["lambda_min"]) / (2.0 * facts["s2"])
    choice = f"{preset_choice(preset)}; w = 1; f0, f_sign, psi library defaults; {_spectra_text(facts)}"
    claims = _lemma_theorem_claims(numbers, history, choice, "Case 1, Fig. 4")
    claims.append(
        claim(
            "Parameter beta_(j+1) = -Phi_j / (2 (w + Psi_j)) with F_(j+1) from eq. 28 drives the error to zero",
            "eqs. 28-30 (as printed)",
            f"|beta_(j+1)| < |F_j|/(2 S^2) = {format_value(numbers['beta_cap_lambda_max'])} (F = -lambda_max) or "
            f"{format_value(numbers['beta_cap_lambda_min'])} (F = -lambda_min); measured beta_1 = {format_value(numbers['beta_first'])}, "
            f"|beta_J| = {format_value(numbers['beta_final_abs'])}, {numbers['beta_sign_changes']} sign changes; "
            f"||E_J||/||E_0|| = {format_value(numbers['final_ratio'])}",
            numbers["final_ratio"] <= CONVERGED_RATIO,
            choice,
            label="the printed beta law drives the error to zero",
            number=f"error ratio {short_value(numbers['final_ratio'])}, |beta| <= {short_value(numbers['beta_cap_lambda_max'])}",
            decided_by="F_0, sign rule, Psi at the law defaults (as printed)",
        )
    )
    claims.append(
        claim(
            "It is seen that command tracking was satisfactory and a perfect tracking is achieved.",
            "Sec. 5, Case 1, Fig. 4",
            f"||E_J|| = {format_value(numbers['final_error_norm'])} (||E_0|| = {format_value(numbers['initial_error_norm'])})",
            numbers["final_ratio"] <= CONVERGED_RATIO,
            choice + f"; 'perfect' = ratio <= {CONVERGED_RATIO:g}",
            label="tracking is perfect",
            number=f"final error {short_value(numbers['final_error_norm'])} rad/s",
            decided_by=f"perfect = ratio <= {CONVERGED_RATIO:g}",
        )
    )
    # How much the paper's open choices matter: every (f0, f_sign, psi) of the library.
    readings = [(f0, f_sign, psi) for f0 in F0_RULES for f_sign in F_SIGN_CHOICES for psi in PSI_CHOICES]
    reading_runs = _parallel_map(
        lambda v: _run(preset, config, AdaptiveWeightPOILC(w=1.0, f0=v[0], f_sign=v[1], psi=v[2])), readings
    )
    ratios = []
    for (f0, f_sign, psi), h in zip(readings, reading_runs, strict=False):
        ratio = float(h.error_norm[-1] / h.error_norm[0]) if h.error_norm[0] > 0 else 0.0
        ratios.append(ratio)
        numbers[f"choice_f0={f0}_f_sign={f_sign}_psi={psi}_final_ratio"] = ratio
        numbers[f"choice_f0={f0}_f_sign={f_sign}_psi={psi}_monotone"] = _monotone(h)
    best = int(np.argmin(ratios))
    numbers["choices_best_final_ratio"] = ratios[best]
    numbers["choices_best"] = "f0={}, f_sign={}, psi={}".format(*readings[best])
    claims.append(
        claim(
            "F_j and S^2 ... are treated as design parameters (even the same for Phi_j and Psi_j) by which the "
            "error norm converges to zero",
            "Note after eq. 47, eq. 48",
            f"over the {len(readings)} readings (f0, f_sign, psi): ||E_J||/||E_0|| in [{format_value(min(ratios))}, "
            f"{format_value(max(ratios))}], best {numbers['choices_best']}; "
            f"{sum(int(_monotone(h)) for h in reading_runs)} of {len(readings)} monotone",
            min(ratios) <= CONVERGED_RATIO,
            f"{preset_choice(preset)}; w = 1; held = some reading converges (ratio <= {CONVERGED_RATIO:g})",
            label="some choice of F_0, sign rule, Psi converges",
            number=f"best error ratio {short_value(min(ratios))}",
            decided_by=f"all {len(readings)} readings tried; converged = ratio <= {CONVERGED_RATIO:g}",
        )
    )
    if config.store_outputs and history.outputs is not None:
        (config.out / "outputs").mkdir(exist_ok=True)
        np.savez_compressed(
            config.out / "outputs" / f"case1-{preset}.npz",
            outputs=history.outputs,
            times=setup["times"],
            reference=setup["reference"],
        )
        numbers["outputs_file"] = f"outputs/case1-{preset}.npz"
    figure = new_figure(config.figures, figsize=(14, 4))
    if figure is not None:
        error_axes(figure, 131, {"adaptive weight, w = 1": history}, f"Fig. 4(a): error norm, preset {preset}")
        output_axes(
            figure,
            132,
            setup["times"],
            setup["reference"],
            {"y_J": history.final_output},
            f"Fig. 4(b): pitch rate after {history.updates} trials",
        )
        axes = figure.add_subplot(133, projection="3d")
        outputs = history.outputs
        rows = np.unique(np.linspace(0, outputs.shape[0] - 1, min(SURFACE_TRIALS, outputs.shape[0])).astype(int))
        step = max(1, outputs.shape[1] // 250)
        t = setup["times"][::step]
        for j in rows:
            axes.plot(t, np.full(t.shape, j), outputs[j, ::step], lw=0.7)
        axes.locator_params(axis="z", nbins=4)
        axes.locator_params(axis="y", nbins=4)
        axes.set_xlabel("t (s)")
        axes.set_ylabel("trial j")
        axes.set_zlabel("q (rad/s)", labelpad=14)  # clear of the z tick labels
        axes.tick_params(axis="z", pad=6)
        axes.set_title("Fig. 5: pitch rate over trials (thinned)")
        figure.tight_layout()
    return {"numbers": numbers, "claims": claims, "figure": figure, "series": {"error_norm": _series(history)}}


def _case2(
    preset: str,
    config: ReproduceConfig,
    bounds: tuple[float, float, float],
    paper_mu: tuple[float, float],
    eq: str,
    figure_name: str,
) -> dict:
    _spectra(preset, config)
    setup = _setup(preset, config.horizon, config.dt)
    nominal = setup["plant"]
    law = AdaptiveWeightPOILC(w=1.0)
    default_deltas = tuple(sign * b for sign, b in zip(CASE2_DEFAULT_SIGNS, bounds, strict=False))

    def mu_of(choice_: tuple[str, tuple[float, float, float]]) -> float | None:
        domain, deltas = choice_
        with np.errstate(all="ignore"):
            try:
                perturbed = _perturbed_plant(preset, config, deltas, domain)
            except (ValueError, FloatingPointError):
                return None
        return _mu(nominal, perturbed, config.horizon)

    choices = [(domain, deltas) for domain in PERTURBATION_DOMAINS for deltas in vehicle.sign_vertices(bounds)]
    mu_by = {
        f"{domain}{deltas}": value
        for (domain, deltas), value in zip(choices, _parallel_map(mu_of, choices), strict=False)
    }
    mu_default = mu_by[f"{CASE2_DEFAULT_DOMAIN}{default_deltas}"]
    numbers: dict[str, Any] = {"mu_default": mu_default, "mu_paper": paper_mu[0]}
    for domain in PERTURBATION_DOMAINS:
        values = [v for k, v in mu_by.items() if k.startswith(domain)]
        finite = [v for v in values if v is not None]
        numbers[f"mu_{domain}_min"] = min(finite) if finite else None
        numbers[f"mu_{domain}_max"] = max(finite) if finite else None
        numbers[f"mu_{domain}_not_finite"] = len(values) - len(finite)
    matches = [k for k, v in mu_by.items() if v is not None and abs(v - paper_mu[0]) <= paper_mu[1]]
    numbers["mu_choices_matching_paper"] = len(matches)
    # The default run and the 8 sign vertices (continuous domain).
    perturbation = (default_deltas, CASE2_DEFAULT_DOMAIN)
    record = eq == "67"
    trials = max(config.trials, 350) if (record and config.trials >= 300) else config.trials
    history = _run(preset, config, law, perturbation=perturbation, record_outputs=record, trials=trials)
    numbers.update(_adaptive_numbers(history))
    nominal_history = _run(preset, config, law)
    numbers["nominal_final_error_norm"] = float(nominal_history.error_norm[-1])
    if history.updates >= config.trials:
        numbers["final_error_norm_at_config_trials"] = float(history.error_norm[config.trials])
    else:
        numbers["final_error_norm_at_config_trials"] = float(history.error_norm[-1])
    vertex_runs = _parallel_map(
        lambda deltas: _run(preset, config, law, perturbation=(deltas, CASE2_DEFAULT_DOMAIN)),
        vehicle.sign_vertices(bounds),
    )
    vertex_finals = [float(h.error_norm[-1]) for h in vertex_runs]
    vertex_monotone = sum(int(_monotone(h)) for h in vertex_runs)
    numbers["vertices_final_error_min"] = min(vertex_finals)
    numbers["vertices_final_error_max"] = max(vertex_finals)
    numbers["vertices_monotone"] = vertex_monotone
    choice = (
        f"{preset_choice(preset)}; delta = {default_deltas} on the {CASE2_DEFAULT_DOMAIN} A, B, C; "
        f"model = nominal, plant = perturbed; w = 1, law defaults"
    )
    mu_text = "not finite" if mu_default is None else format_value(mu_default)
    mu_range = (
        f"continuous vertices [{format_value(numbers['mu_continuous_min'])}, {format_value(numbers['mu_continuous_max'])}], "
        f"discrete vertices [{format_value(numbers['mu_discrete_min'])}, {format_value(numbers['mu_discrete_max'])}] "
        f"({numbers['mu_discrete_not_finite']} not finite); {len(matches)} of {len(choices)} choices match"
    )
    claims = [
        claim(
            f"mu = {paper_mu[0]}" + (f" <= {THEOREM2_MU_BOUND:g}" if eq == "66" else ""),
            f"eq. {eq}, eqs. 53-55",
            f"mu = {mu_text} (default choice); {mu_range}",
            None if mu_default is None else abs(mu_default - paper_mu[0]) <= paper_mu[1],
            choice + "; mu = ||Delta G G^-1||^2 by its definition, never fitted",
            label=f"mu = {paper_mu[0]}" + (" <= 1/4" if eq == "66" else ""),
            number="mu not finite" if mu_default is None else f"mu = {short_value(mu_default)}",
            decided_by=f"delta = +bounds on the continuous A, B, C ({len(matches)} of {len(choices)} readings match)",
        ),
        claim(
            "System (50) is monotonically convergent to zero if mu <= 1/4",
            "Theorem 2, eq. 56",
            f"mu = {mu_text} {'<=' if mu_default is not None and mu_default <= THEOREM2_MU_BOUND else '>'} 1/4; "
            f"run: monotone {format_value(numbers['monotone'])}, ||E_J||/||E_0|| = {format_value(numbers['final_ratio'])}",
            None
            if (mu_default is None or mu_default > THEOREM2_MU_BOUND)
            else bool(numbers["monotone"] and numbers["final_ratio"] <= CONVERGED_RATIO),
            choice + "; n/a when mu > 1/4 (the theorem then says nothing)",
            label="Theorem 2: monotone to zero if mu <= 1/4",
            number="mu not finite" if mu_default is None else f"mu = {short_value(mu_default)}",
            decided_by="premise mu <= 1/4",
        ),
        claim(
            "the system converges more slowly in the presence of uncertainty",
            f"Sec. 5, Figs. 6 and 7 (eq. {eq})",
            f"||E_J||: perturbed {format_value(numbers['final_error_norm_at_config_trials'])} vs perfect model "
            f"{format_value(numbers['nominal_final_error_norm'])} after {config.trials} trials; sign vertices "
            f"[{format_value(numbers['vertices_final_error_min'])}, {format_value(numbers['vertices_final_error_max'])}]",
            numbers["final_error_norm_at_config_trials"] > numbers["nominal_final_error_norm"],
            choice,
            label="uncertainty slows convergence",
            number=f"final error {short_value(numbers['final_error_norm_at_config_trials'])} vs "
            f"{short_value(numbers['nominal_final_error_norm'])} rad/s",
            decided_by=f"final error after {config.trials} trials, perturbed vs perfect model",
        ),
    ]
    if eq == "66":
        claims.insert(
            2,
            claim(
                "necessary condition to achieve monotonic convergence to a zero tracking error is met. "
                "Relevant simulation result in Fig. 6 confirms the findings.",
                "Sec. 5, Case 2, Fig. 6",
                f"monotone {format_value(numbers['monotone'])} ({numbers['theorem_violations']} violations), "
                f"||E_J||/||E_0|| = {format_value(numbers['final_ratio'])}; {vertex_monotone} of {len(vertex_runs)} vertices monotone",
                bool(numbers["monotone"] and numbers["final_ratio"] <= CONVERGED_RATIO),
                choice,
                label="Fig. 6 converges monotonically to zero",
                number=f"error ratio {short_value(numbers['final_ratio'])}, {_rises_text(numbers['rises_above_floor'])}",
                decided_by=f"converged = ratio <= {CONVERGED_RATIO:g}; rises above the rounding floor",
            ),
        )
    else:
        e66 = _run(
            preset,
            config,
            law,
            perturbation=(
                tuple(s * b for s, b in zip(CASE2_DEFAULT_SIGNS, vehicle.UNCERTAINTY_BOUNDS_EQ66, strict=False)),
                CASE2_DEFAULT_DOMAIN,
            ),
        )
        numbers["eq66_final_error_norm"] = float(e66.error_norm[-1])
        claims.append(
            claim(
                "It is seen that convergence rate is yet lower than the previous case.",
                "Sec. 5, Fig. 7 vs Fig. 6",
                f"||E_J|| after {config.trials} trials: eq. 67 {format_value(numbers['final_error_norm_at_config_trials'])} "
                f"vs eq. 66 {format_value(numbers['eq66_final_error_norm'])}",
                numbers["final_error_norm_at_config_trials"] > numbers["eq66_final_error_norm"],
                choice,
                label="eq. 67 converges slower than eq. 66",
                number=f"final error {short_value(numbers['final_error_norm_at_config_trials'])} vs "
                f"{short_value(numbers['eq66_final_error_norm'])} rad/s",
                decided_by=f"final error after {config.trials} trials",
            )
        )
        end_errors = np.abs(np.asarray(setup["reference"])[-1] - history.outputs[:, -1])
        tolerance = END_POINT_TOLERANCE * float(np.max(np.abs(setup["reference"])))
        outside = np.flatnonzero(end_errors > tolerance)
        stays_from = 0 if outside.size == 0 else (int(outside[-1]) + 1 if outside[-1] + 1 < end_errors.size else None)
        numbers["end_time_s"] = float(setup["times"][-1])
        numbers["end_point_error_initial"] = float(end_errors[0])
        numbers["end_point_error_final"] = float(end_errors[-1])
        numbers["end_point_within_tolerance_from_trial"] = stays_from
        numbers["end_point_trials_run"] = int(history.updates)
        covers = setup["times"][-1] >= vehicle.COMMAND_PERIOD - 0.5 * config.dt
        testable = covers and history.updates >= 350
        numbers["end_point_error_j350"] = float(end_errors[350]) if testable else None
        claims.append(
            claim(
                "in Fig. 7 for j = 350, the system reaches the desired output at t = 5.",
                "Sec. 5, remark 2, Figs. 7 and 9",
                f"|e_j(t = {format_value(numbers['end_time_s'])} s)|: j = 0 {format_value(numbers['end_point_error_initial'])}, "
                f"j = 350 {format_value(numbers['end_point_error_j350'])}; "
                + (
                    f"within {format_value(tolerance)} from trial {stays_from} on"
                    if stays_from is not None
                    else f"not within {format_value(tolerance)} at the last trial"
                )
                + f" (of {history.updates} run)",
                None if not testable else bool(end_errors[350] <= tolerance),
                choice + f"; 'reaches' = |e(5 s)| <= {END_POINT_TOLERANCE:g} peak|q_com| at j = 350",
                label="q reaches q_com at t = 5 s by trial 350",
                number="fewer than 350 trials or N dt < 5 s"
                if numbers["end_point_error_j350"] is None
                else f"|e(5 s)| = {short_value(numbers['end_point_error_j350'])} rad/s",
                decided_by=f"reaches = within {END_POINT_TOLERANCE:g} x peak q_com = {format_value(tolerance)} rad/s",
            )
        )
    figure = new_figure(config.figures, figsize=(10, 4))
    if figure is not None:
        error_axes(
            figure,
            121,
            {f"perturbed (eq. {eq}, default)": history, "perfect model": nominal_history},
            f"{figure_name}(a): error norm, preset {preset}",
        )
        output_axes(
            figure,
            122,
            setup["times"],
            setup["reference"],
            {f"y_J, J = {history.updates}": history.final_output},
            f"{figure_name}(b): pitch rate, mu = {mu_text}",
        )
        figure.tight_layout()
    return {
        "numbers": numbers,
        "claims": claims,
        "figure": figure,
        "series": {"error_norm": _series(history), "mu_by_choice": mu_by},
    }


def case2_uncertainty_eq66(preset: str | None, config: ReproduceConfig) -> dict:
    """Fig. 6, Case 2: uncertainty bounds (0.21, 0.13, 0.11) of eqs. 65-66. Computes
    mu = ||P||^2 with P = Delta G G^-1 (eqs. 53-55) by its definition for the default choice
    (delta = +bounds, continuous matrices) and over the 8 sign vertices in both domains,
    compares with the paper's 0.2397 and Theorem 2's 1/4, runs the adaptive-weight law (model =
    nominal, plant = perturbed) and reports monotonicity, the certificate, the final error and
    its range over the sign vertices; Fig. 6(a) error norm, 6(b) y_J vs q_com."""
    assert preset is not None
    return _case2(preset, config, vehicle.UNCERTAINTY_BOUNDS_EQ66, PAPER_MU_EQ66, "66", "Fig. 6")


def case2_uncertainty_eq67(preset: str | None, config: ReproduceConfig) -> dict:
    """Fig. 7 and Fig. 9, Case 2: as for eq. 66 with the bounds (0.21, 0.23, 0.2) of eq. 67 and
    the paper's mu = 1.0274. Also compares the convergence with the eq. 66 case and finds the
    first trial at which y reaches y_d at t = 5 s (the paper: j = 350; the default run is
    extended to 350 trials when config.trials >= 300)."""
    assert preset is not None
    return _case2(preset, config, vehicle.UNCERTAINTY_BOUNDS_EQ67, PAPER_MU_EQ67, "67", "Fig. 7/9")


def case3_measurement_noise(preset: str | None, config: ReproduceConfig) -> dict:
    """Fig. 8, Case 3: adaptive-weight POILC (w = 1) with zero-mean Gaussian output noise of
    variance 0.005, fresh every trial (situation 3, seed config.seed), x0 = [0, 0.1],
    config.trials trials; and, as a contrast, the same realisation in every trial (situation 1).
    Measures the measured and the noise-free final ||E_J|| against sqrt(N 0.005), boundedness
    and monotonicity; Fig. 8(a) error norm, 8(b) y_J vs q_com."""
    assert preset is not None
    setup = _setup(preset, config.horizon, config.dt)
    law = AdaptiveWeightPOILC(w=1.0)
    variance = vehicle.MEASUREMENT_NOISE_VARIANCE
    fresh = _run(preset, config, law, noise=GaussianNoise(variance))
    same = _run(preset, config, law, noise=GaussianNoise(variance, same_every_trial=True))
    nominal = _run(preset, config, law)
    numbers: dict[str, Any] = {"noise_variance": variance, "noise_norm_expected": math.sqrt(config.horizon * variance)}
    numbers.update(_adaptive_numbers(fresh, "situation3_"))
    numbers["situation3_true_final_error_norm"] = float(np.linalg.norm(_true_error(preset, config, fresh.final_input)))
    numbers["situation3_max_error_norm"] = float(np.max(fresh.error_norm))
    numbers.update(_adaptive_numbers(same, "situation1_"))
    numbers["situation1_true_final_error_norm"] = float(np.linalg.norm(_true_error(preset, config, same.final_input)))
    numbers["nominal_final_error_norm"] = float(nominal.error_norm[-1])
    bounded = (
        fresh.stop_reason != STOP_DIVERGED
        and numbers["situation3_max_error_norm"] <= BOUNDED_FACTOR * fresh.error_norm[0]
    )
    choice = f"{preset_choice(preset)}; w = 1, law defaults; Gaussian noise var {variance}, seed {config.seed}"
    claims = [
        claim(
            "According to the closed-loop error equation for a bounded random noise, the convergence to zero "
            "has failed. However, the output error is kept bounded",
            "Sec. 5, Case 3, Fig. 8, eq. 62",
            f"measured ||E_J|| = {format_value(numbers['situation3_final_error_norm'])} (sqrt(N var) = "
            f"{format_value(numbers['noise_norm_expected'])}), noise-free {format_value(numbers['situation3_true_final_error_norm'])}; "
            f"max ||E_j|| = {format_value(numbers['situation3_max_error_norm'])}, stop: {fresh.stop_reason}",
            bool(bounded and numbers["situation3_final_ratio"] > CONVERGED_RATIO),
            choice + "; situation 3 (fresh noise every trial)",
            label="fresh noise: error stays bounded, no convergence",
            number=f"largest error {short_value(numbers['situation3_max_error_norm'])} rad/s",
            decided_by=f"bounded = largest <= {BOUNDED_FACTOR:g} x initial error; noise drawn fresh each trial",
        ),
        claim(
            "In case Q_j is the same at any iteration, D_j = 0 and a monotonic convergence to a zero tracking "
            "error is achieved.",
            "Sec. 4.2, situation 1; Sec. 5, Case 3",
            f"measured ||E_J||/||E_0|| = {format_value(numbers['situation1_final_ratio'])}, monotone "
            f"{format_value(numbers['situation1_monotone'])}; noise-free ||r - y_J|| = "
            f"{format_value(numbers['situation1_true_final_error_norm'])} (the output learns r - Q)",
            bool(numbers["situation1_monotone"] and numbers["situation1_final_ratio"] <= CONVERGED_RATIO),
            choice + "; situation 1 (one realisation every trial); 'zero' = measured error",
            label="same noise every trial: monotone to zero",
            number=f"error ratio {short_value(numbers['situation1_final_ratio'])}",
            decided_by="judged on the measured error; one noise draw for all trials",
        ),
    ]
    figure = new_figure(config.figures, figsize=(10, 4))
    if figure is not None:
        error_axes(
            figure,
            121,
            {"situation 3 (fresh noise)": fresh, "situation 1 (same noise)": same, "noise-free": nominal},
            f"Fig. 8(a): error norm, preset {preset}",
        )
        output_axes(
            figure,
            122,
            setup["times"],
            setup["reference"],
            {
                "measured y_J (situation 3)": fresh.final_output,
                "noise-free y_J (situation 3)": setup["reference"] - _true_error(preset, config, fresh.final_input),
            },
            "Fig. 8(b): pitch rate with measurement noise",
            noisy="measured y_J (situation 3)",
        )
        figure.tight_layout()
    return {
        "numbers": numbers,
        "claims": claims,
        "figure": figure,
        "series": {"situation3_error_norm": _series(fresh), "situation1_error_norm": _series(same)},
    }


def _w_key(w: float) -> str:
    return f"{w:g}"


def weight_effect(preset: str | None, config: ReproduceConfig) -> dict:
    """Fig. 10: the adaptive-weight POILC for the weights w of WEIGHT_SWEEP on the nominal
    plant, config.trials trials each. Measures the final ||E_J|| and the trials to reach
    1 % of ||E_0|| per w, testing the claim that reducing w increases the convergence rate."""
    assert preset is not None
    _spectra(preset, config)
    runs = {w: _run(preset, config, AdaptiveWeightPOILC(w=w)) for w in WEIGHT_SWEEP}
    numbers: dict[str, Any] = {}
    for w, h in runs.items():
        numbers[f"final_error_norm_w={_w_key(w)}"] = float(h.error_norm[-1])
        numbers[f"trials_to_converged_w={_w_key(w)}"] = _trials_to(h, CONVERGED_RATIO)
        numbers[f"monotone_w={_w_key(w)}"] = _monotone(h)
    finals = [float(runs[w].error_norm[-1]) for w in WEIGHT_SWEEP]
    ordered = bool(np.all(np.diff(finals) >= 0) and finals[-1] > finals[0] * (1.0 + WEIGHT_EFFECT_MIN))
    spread = max(finals) / min(finals) if min(finals) > 0 else None
    numbers["final_error_spread_ratio"] = spread
    claims = [
        claim(
            "reduction in w increases the rate of convergence",
            "Sec. 5, Fig. 10",
            "final ||E_J|| for w = "
            + ", ".join(f"{_w_key(w)}: {format_value(v)}" for w, v in zip(WEIGHT_SWEEP, finals, strict=False))
            + f" (max/min {format_value(spread)})",
            ordered,
            f"{preset_choice(preset)}; law defaults; held = final ||E_J|| non-decreasing in w and "
            f"{format_value(1 + WEIGHT_EFFECT_MIN)}x larger at the largest w than at the smallest",
            label="a smaller w converges faster",
            number="n/a"
            if spread is None
            else f"final errors within {short_value(100 * (spread - 1))} % of each other",
            decided_by=f"needs final error rising with w, by > {100 * WEIGHT_EFFECT_MIN:g} %",
        )
    ]
    figure = new_figure(config.figures, figsize=(6, 4))
    if figure is not None:
        error_axes(
            figure, 111, {f"w = {_w_key(w)}": h for w, h in runs.items()}, f"Fig. 10: effect of w, preset {preset}"
        )
        figure.tight_layout()
    return {
        "numbers": numbers,
        "claims": claims,
        "figure": figure,
        "series": {f"error_norm_w={_w_key(w)}": _series(h) for w, h in runs.items()},
    }


def gradient_and_noilc_with_limits(preset: str | None, config: ReproduceConfig) -> dict:
    """Extension (not in the paper): gradient POILC and norm-optimal ILC (NOILC) on Case 1
    (nominal), Case 2 (eqs. 66 and 67, default choice) and Case 3 (situation 3), each without
    and with a cavitator deflection limit |u| <= u_max (DEFLECTION_LIMIT_FRACTION of the peak
    |delta_c| of the unconstrained NOILC on the nominal plant) applied by clipping, for NOILC
    also applied exactly (ConstrainedILC with NOILC's weights Q = R = 1: the box is a
    constraint of each trial's QP) and with an effort penalty (input_weight). Measures final
    ||E_J||, monotonicity, max |delta_c| and the stop reason per law and setting, and the
    trade-off of final error against max |delta_c| over sweeps of input_weight and of u_max
    (clipped and exact)."""
    assert preset is not None
    cases: dict[str, dict[str, Any]] = {
        "case1": {},
        "case2_eq66": {
            "perturbation": (
                tuple(s * b for s, b in zip(CASE2_DEFAULT_SIGNS, vehicle.UNCERTAINTY_BOUNDS_EQ66, strict=False)),
                CASE2_DEFAULT_DOMAIN,
            )
        },
        "case2_eq67": {
            "perturbation": (
                tuple(s * b for s, b in zip(CASE2_DEFAULT_SIGNS, vehicle.UNCERTAINTY_BOUNDS_EQ67, strict=False)),
                CASE2_DEFAULT_DOMAIN,
            )
        },
        "case3": {"noise": GaussianNoise(vehicle.MEASUREMENT_NOISE_VARIANCE)},
    }
    unconstrained = _run(preset, config, NormOptimalILC(w=1.0))
    peak = float(np.max(np.abs(unconstrained.final_input)))
    u_max = DEFLECTION_LIMIT_FRACTION * peak if peak > 0 else 1.0
    numbers: dict[str, Any] = {"noilc_peak_abs_input_nominal": peak, "u_max": u_max}
    laws = {
        "gradient": GradientPOILC(w=1.0),
        "gradient_limited": GradientPOILC(w=1.0, u_max=u_max),
        "noilc": NormOptimalILC(w=1.0),
        "noilc_limited": NormOptimalILC(w=1.0, u_max=u_max),
        "noilc_constrained": _constrained_noilc(u_max),
        "noilc_penalty": NormOptimalILC(w=1.0, input_weight=EFFORT_PENALTY),
    }
    monotone_gradient = True
    box_respected = True
    exact_respected = True
    exact_stops: dict[str, str] = {}
    exact_lower: dict[str, bool] = {}
    histories = {}
    exact_trials = min(config.trials, EXACT_LIMIT_TRIALS)
    numbers["exact_limit_trials"] = exact_trials
    runs = [(case, name) for case in cases for name in laws if name != "noilc_constrained" or case in EXACT_LIMIT_CASES]
    # The runs are independent: two at a time (the QPs of the exact law dominate the section).
    limit_fractions = [fraction * peak if peak > 0 else 1.0 for fraction in INPUT_LIMIT_FRACTIONS]
    jobs: list[tuple[Any, int | None, dict[str, Any]]] = [
        (laws[name], exact_trials if name == "noilc_constrained" else None, cases[case]) for case, name in runs
    ]
    jobs += [(NormOptimalILC(w=1.0, input_weight=q), None, {}) for q in INPUT_WEIGHT_SWEEP]
    jobs += [(NormOptimalILC(w=1.0, u_max=limit), None, {}) for limit in limit_fractions]
    jobs += [(NormOptimalILC(w=1.0, u_max=limit), exact_trials, {}) for limit in limit_fractions]
    jobs += [(_constrained_noilc(limit), exact_trials, {}) for limit in limit_fractions]
    done = iter(_parallel_map(lambda job: _run(preset, config, job[0], trials=job[1], **job[2]), jobs))
    for case, name in runs:
        h = next(done)
        histories[(case, name)] = h
        s = _summary(h)
        numbers[f"{case}_{name}_final_ratio"] = s["final_ratio"]
        numbers[f"{case}_{name}_monotone"] = s["monotone"]
        numbers[f"{case}_{name}_strictly_monotone"] = s["strictly_monotone"]
        numbers[f"{case}_{name}_max_abs_input"] = s["max_abs_input"]
        numbers[f"{case}_{name}_stop_reason"] = s["stop_reason"]
        if name == "gradient" and case == "case1":
            monotone_gradient &= s["monotone"]
        if name.endswith("_limited"):
            box_respected &= s["max_abs_input"] <= u_max * (1 + 1e-12)
        if name == "noilc_constrained":
            exact_respected &= s["max_abs_input"] <= u_max + EXACT_LIMIT_TOLERANCE
            exact_stops[case] = s["stop_reason"]
            clipped = np.asarray(histories[(case, "noilc_limited")].error_norm)
            clipped_ratio = float(clipped[exact_trials] / clipped[0]) if clipped[0] > 0 else 0.0
            numbers[f"{case}_noilc_limited_ratio_at_exact_trials"] = clipped_ratio
            exact_lower[case] = s["final_ratio"] < clipped_ratio
    trade_q = []
    for q in INPUT_WEIGHT_SWEEP:
        h = next(done)
        trade_q.append((q, float(np.max(np.abs(h.final_input))), float(h.error_norm[-1])))
        numbers[f"tradeoff_q={q:g}_max_abs_input"] = trade_q[-1][1]
        numbers[f"tradeoff_q={q:g}_final_error_norm"] = trade_q[-1][2]
    trade_box = []
    trade_box_short = []  # the clipped sweep at the exact law's trial count, to compare like with like
    for fraction in INPUT_LIMIT_FRACTIONS:
        h = next(done)
        trade_box.append((fraction, float(np.max(np.abs(h.final_input))), float(h.error_norm[-1])))
        numbers[f"tradeoff_umax={fraction:g}peak_max_abs_input"] = trade_box[-1][1]
        numbers[f"tradeoff_umax={fraction:g}peak_final_error_norm"] = trade_box[-1][2]
    for fraction in INPUT_LIMIT_FRACTIONS:
        h = next(done)
        trade_box_short.append((fraction, float(np.max(np.abs(h.final_input))), float(h.error_norm[-1])))
        numbers[f"tradeoff_umax={fraction:g}peak_max_abs_input_at_exact_trials"] = trade_box_short[-1][1]
        numbers[f"tradeoff_umax={fraction:g}peak_error_norm_at_exact_trials"] = trade_box_short[-1][2]
    trade_exact = []
    for fraction in INPUT_LIMIT_FRACTIONS:
        h = next(done)
        trade_exact.append((fraction, float(np.max(np.abs(h.final_input))), float(h.error_norm[-1])))
        numbers[f"tradeoff_exact_umax={fraction:g}peak_max_abs_input"] = trade_exact[-1][1]
        numbers[f"tradeoff_exact_umax={fraction:g}peak_final_error_norm"] = trade_exact[-1][2]
        numbers[f"tradeoff_exact_umax={fraction:g}peak_stop_reason"] = h.stop_reason
    choice = (
        f"{preset_choice(preset)}; w = 1; u_max = {DEFLECTION_LIMIT_FRACTION:g} x peak |delta_c| of the "
        f"unconstrained nominal NOILC = {format_value(u_max)} rad; input_weight {EFFORT_PENALTY:g}"
    )
    noilc_ratio = numbers["case1_noilc_final_ratio"]
    claims = [
        claim(
            "Gradient POILC is monotone for any nonsingular G (plant = model), also on a sign-indefinite G + G^T",
            "poilc_rs.GradientPOILC docs (not the paper)",
            f"case 1: monotone {format_value(monotone_gradient)}, ||E_J||/||E_0|| = "
            f"{format_value(numbers['case1_gradient_final_ratio'])}; on the perturbed eq. 66 / 67 plants (no guarantee): "
            f"{format_value(numbers['case2_eq66_gradient_final_ratio'])} / {format_value(numbers['case2_eq67_gradient_final_ratio'])} "
            f"(stop: {histories[('case2_eq66', 'gradient')].stop_reason} / {histories[('case2_eq67', 'gradient')].stop_reason})",
            monotone_gradient,
            choice,
            label="gradient POILC is monotone on the perfect model",
            number=f"error ratio {short_value(numbers['case1_gradient_final_ratio'])}",
            decided_by="library documentation, not the paper",
        ),
        claim(
            "NOILC (input_weight = 0) converges to zero error on the perfect model",
            "poilc_rs.NormOptimalILC docs (not the paper)",
            f"case 1 ||E_J||/||E_0|| = {format_value(noilc_ratio)}; on the perturbed eq. 66 / 67 plants (no guarantee) "
            f"{format_value(numbers['case2_eq66_noilc_final_ratio'])} / {format_value(numbers['case2_eq67_noilc_final_ratio'])}",
            noilc_ratio <= CONVERGED_RATIO,
            choice,
            label="NOILC converges to zero on the perfect model",
            number=f"error ratio {short_value(noilc_ratio)}",
            decided_by=f"library documentation; converged = ratio <= {CONVERGED_RATIO:g}",
        ),
        claim(
            "the input box |delta_c| <= u_max is respected by the limited laws",
            "poilc_rs laws, u_max (projection)",
            f"max |delta_c| of the limited runs <= {format_value(u_max)}: {format_value(box_respected)}",
            box_respected,
            choice,
            label="the limited laws respect the deflection limit",
            number=f"limit {short_value(u_max)} rad",
            decided_by=f"limit = {DEFLECTION_LIMIT_FRACTION:g} x the unconstrained NOILC's peak deflection",
        ),
        claim(
            "the exact constrained NOILC (ConstrainedILC, the box as a QP constraint) respects |delta_c| <= u_max",
            "poilc_rs.ConstrainedILC docs (not the paper)",
            "max |delta_c| - u_max per case: "
            + ", ".join(
                f"{case} {format_value(numbers[f'{case}_noilc_constrained_max_abs_input'] - u_max)} "
                f"(stop: {exact_stops[case]})"
                for case in EXACT_LIMIT_CASES
            ),
            exact_respected,
            choice,
            label="the exact constrained law respects the deflection limit",
            number=f"limit {short_value(u_max)} rad, tolerance {EXACT_LIMIT_TOLERANCE:g}",
            decided_by=f"held = max |delta_c| <= u_max + {EXACT_LIMIT_TOLERANCE:g} rad in every case",
        ),
        claim(
            "at the same deflection limit the exact constrained NOILC reaches a lower final error than clipped NOILC",
            "poilc_rs.ConstrainedILC docs (not the paper)",
            f"||E_j||/||E_0|| at trial {exact_trials}, clipped vs exact: "
            + ", ".join(
                f"{case} {format_value(numbers[f'{case}_noilc_limited_ratio_at_exact_trials'])} vs "
                f"{format_value(numbers[f'{case}_noilc_constrained_final_ratio'])}"
                for case in EXACT_LIMIT_CASES
            ),
            all(exact_lower.values()),
            choice,
            label="the exact limit beats clipping",
            number=f"lower in {sum(exact_lower.values())} of {len(exact_lower)} cases",
            decided_by=f"held = the exact law's ratio strictly below the clipped law's at trial {exact_trials} in every case",
        ),
    ]
    figure = new_figure(config.figures, figsize=(10, 4))
    if figure is not None:
        error_axes(
            figure,
            121,
            {LAW_LABELS[name]: histories[("case1", name)] for name in laws},
            f"Extension, case 1: error norm, preset {preset}",
        )
        axes = figure.add_subplot(122)
        points = [(p[1], max(p[2], 1e-300)) for p in trade_q + trade_box + trade_box_short + trade_exact]
        choose_scale(axes, "x", [p[0] for p in points])
        choose_scale(axes, "y", [p[1] for p in points])
        axes.plot([p[1] for p in trade_q], [max(p[2], 1e-300) for p in trade_q], "o-", label="effort penalty swept")
        axes.plot(
            [p[1] for p in trade_box],
            [max(p[2], 1e-300) for p in trade_box],
            "s--",
            label="deflection limit swept, clipping",
        )
        axes.plot(
            [p[1] for p in trade_box_short],
            [max(p[2], 1e-300) for p in trade_box_short],
            "x-.",
            alpha=0.7,
            label=f"deflection limit swept, clipping ({exact_trials} trials)",
        )
        axes.plot(
            [p[1] for p in trade_exact],
            [max(p[2], 1e-300) for p in trade_exact],
            "^:",
            markerfacecolor="none",
            markersize=8,
            label=f"deflection limit swept, exact QP ({exact_trials} trials)",
        )
        axes.set_xlabel("largest cavitator deflection |δ_c| (rad)")
        axes.set_ylabel("final error ||E_J|| (rad/s)")
        axes.set_title("NOILC trade-off: error vs deflection")
        axes.grid(True, which="both", alpha=0.3)
        axes.legend(fontsize=7)
        figure.tight_layout()
    return {
        "numbers": numbers,
        "claims": claims,
        "figure": figure,
        "series": {
            "tradeoff_input_weight": trade_q,
            "tradeoff_u_max_fraction": trade_box,
            "tradeoff_u_max_fraction_at_exact_trials": trade_box_short,
            "tradeoff_u_max_fraction_exact": trade_exact,
        },
    }


#: The tracking study: the tighter deflection limit of its clipped variant of the design, rad.
TRACKING_TIGHT_LIMIT: float = 0.1

#: The tracking study's designs whose runs are shorter than config.trials: the constrained QP
#: (one QP a trial, ~0.05-0.1 s at N = 5200) and, beside it for a like-with-like comparison,
#: the clipped NOILC at the same trial count.
TRACKING_SHORT_TRIALS: int = 10
TRACKING_SHORT: tuple[str, ...] = ("noilc_clipped_run_in", "constrained_run_in")

#: The tracking study's designs in words (REPORT.md and figure legends); ``design`` is
#: :func:`poilc_rs.hssv.design`.
TRACKING_LABELS: dict[str, str] = {
    "paper": "paper's law (adaptive-weight POILC, w = 1)",
    "paper_run_in": "paper's law, run-in",
    "noilc": "NOILC (w = 1)",
    "noilc_run_in": "NOILC, run-in",
    "gradient": "gradient POILC (w = 1)",
    "gradient_run_in": "gradient POILC, run-in",
    "mf_gradient": "model-free gradient",
    "mf_gradient_run_in": "model-free gradient, run-in",
    "mf_cg": "model-free CG",
    "design": f"the design: model-free CG, run-in, clip {tracking.DEFLECTION_LIMIT:g} rad",
    "design_tight": f"model-free CG, run-in, clip {TRACKING_TIGHT_LIMIT:g} rad",
    "filtered": "P-type, Q by the convergence check",
    "filtered_run_in": "P-type, Q by the convergence check, run-in",
    "noilc_clipped_run_in": f"NOILC, run-in, clip {tracking.DEFLECTION_LIMIT:g} rad",
    "constrained_run_in": f"NOILC, run-in, |δ_c| <= {tracking.DEFLECTION_LIMIT:g} rad in its QP",
}


#: The tracking study's designs also run under the fresh measurement noise of Case 3 (the
#: model-free laws get a draw of their own for each plant experiment, eq. N1 of rust/noise.rs).
TRACKING_NOISE_DESIGNS: tuple[str, ...] = (
    "paper",
    "paper_run_in",
    "noilc",
    "noilc_run_in",
    "gradient",
    "gradient_run_in",
    "filtered_run_in",
    "design",
)


#: The designs rerun on their worst point of the box (the figure, the deflection rate and the
#: plant runs).
TRACKING_RERUN: tuple[str, ...] = ("paper", "noilc_run_in", "filtered", "mf_cg", "design")


def _tracking_laws(preset: str) -> dict[str, tuple[Any, int]]:
    """name -> (law, run-in samples) of every design of the tracking study (one setting each;
    every run-in is the shipped design's)."""
    chosen = tracking.design(cast(vehicle.Preset, preset))
    s = chosen.run_in
    filtered = tracking.filtered_law(cast(vehicle.Preset, preset), *tracking.FILTER_CHOICE[preset])
    return {
        "paper": (AdaptiveWeightPOILC(w=1.0), 0),
        "paper_run_in": (AdaptiveWeightPOILC(w=1.0), s),
        "noilc": (NormOptimalILC(w=1.0), 0),
        "noilc_run_in": (NormOptimalILC(w=1.0), s),
        "gradient": (GradientPOILC(w=1.0), 0),
        "gradient_run_in": (GradientPOILC(w=1.0), s),
        "mf_gradient": (ModelFreeILC(), 0),
        "mf_gradient_run_in": (ModelFreeILC(), s),
        "mf_cg": (ModelFreeILC(method="conjugate-gradient"), 0),
        "design": (chosen.law, s),
        "design_tight": (ModelFreeILC(method="conjugate-gradient", u_max=TRACKING_TIGHT_LIMIT), s),
        "filtered": (filtered, 0),
        "filtered_run_in": (filtered, s),
        "noilc_clipped_run_in": (NormOptimalILC(w=1.0, u_max=chosen.u_max), s),
        "constrained_run_in": (_constrained_noilc(chosen.u_max), s),
    }


def _box(bounds: Sequence[float], samples: int) -> Perturbations:
    """The 8 vertices of the box and ``samples`` random points of it (seed 0), continuous domain."""
    points = box_vertices(bounds, domain="continuous")
    return points + random_box(bounds, samples, 0, domain="continuous") if samples > 0 else points


def _reference(preset: str, config: ReproduceConfig, run_in: int) -> Any:
    command = _setup(preset, config.horizon, config.dt)["reference"]
    return command if run_in == 0 else with_run_in(command, run_in)


def _box_sweep(
    preset: str,
    config: ReproduceConfig,
    laws: Sequence[Any],
    run_in: int,
    box: Perturbations,
    trials: int | None = None,
) -> Any:
    """The (perturbation x law) runs of one run-in on the box, in Rust on all cores, for
    ``trials`` updates (default config.trials)."""
    setup = _setup(preset, config.horizon, config.dt)
    adaptive = any(isinstance(law, AdaptiveWeightPOILC) for law in laws)
    return sweep(
        setup["plant"],
        _reference(preset, config, run_in),
        list(laws),
        box,
        config.trials if trials is None else trials,
        x0=vehicle.INITIAL_STATE,
        mu=False,
        continuous_model=vehicle.continuous_matrices(None, cast(vehicle.Preset, preset)),
        bounds=_bounds(preset, config) if adaptive and run_in == 0 else None,
    )


def _box_numbers(result: Any, index: int) -> dict[str, Any]:
    """Share monotone / at the target, worst and median ratio, max |δ_c| of one law's rows."""
    mask = result.law == index
    ratio = np.where(np.isfinite(result.final_relative_error[mask]), result.final_relative_error[mask], np.inf)
    monotone = np.asarray(result.monotone[mask], dtype=bool)
    worst = int(np.flatnonzero(mask)[int(np.argmax(ratio))])
    return {
        "runs": int(mask.sum()),
        "monotone_share": float(np.mean(monotone)),
        "target_share": float(np.mean(ratio <= tracking.TARGET_RATIO)),
        "worst_ratio": float(np.max(ratio)),
        "median_ratio": float(np.median(ratio)),
        "max_abs_input": float(np.nanmax(result.max_abs_input[mask])),
        "diverged": int(np.count_nonzero(result.stop_reason[mask] == STOP_DIVERGED)),
        "worst_deltas": [float(result.delta_a[worst]), float(result.delta_b[worst]), float(result.delta_c[worst])],
    }


def _summary_text(stats: dict[str, Any]) -> str:
    """The share monotone / the share at the target ratio / the worst ratio, for REPORT.md (the
    section's setup names the three)."""
    return f"{100 * stats['monotone_share']:.4g} % / {100 * stats['target_share']:.4g} % / {stats['worst_ratio']:.4g}"


def _plant_runs(history: Any) -> int:
    """Plant runs of a history: its trials plus the model-free law's extra experiments."""
    extra = 0 if history.experiments is None else int(np.sum(history.experiments))
    return int(history.updates) + 1 + extra


def _max_rate(history: Any, dt: float) -> float:
    """max |δ_c(t+1) − δ_c(t)| / dt of the final input, rad/s."""
    u = np.asarray(history.final_input, dtype=float).reshape(-1)
    return float(np.max(np.abs(np.diff(u))) / dt) if u.size > 1 else 0.0


def _box_run(preset: str, config: ReproduceConfig, law: Any, run_in: int, deltas: Sequence[float]) -> Any:
    """One run of a tracking design on the eq. 65 plant of ``deltas`` (continuous domain)."""
    setup = _setup(preset, config.horizon, config.dt)
    return run_trials(
        setup["plant"],
        _reference(preset, config, run_in),
        law,
        config.trials,
        x0=vehicle.INITIAL_STATE,
        plant=_perturbed_plant(preset, config, tuple(deltas), "continuous"),
        bounds=_bounds(preset, config) if isinstance(law, AdaptiveWeightPOILC) and run_in == 0 else None,
    )


def _noise_numbers(preset: str, config: ReproduceConfig, law: Any, run_in: int) -> tuple[float, float]:
    """(measured, noise-free) final ||E_K|| (rad/s, command samples) on the nominal plant under
    the fresh Gaussian noise of Case 3."""
    setup = _setup(preset, config.horizon, config.dt)
    reference = _reference(preset, config, run_in)
    history = run_trials(
        setup["plant"],
        reference,
        law,
        config.trials,
        x0=vehicle.INITIAL_STATE,
        noise=GaussianNoise(vehicle.MEASUREMENT_NOISE_VARIANCE),
        seed=config.seed,
        bounds=_bounds(preset, config) if isinstance(law, AdaptiveWeightPOILC) and run_in == 0 else None,
    )
    output = setup["plant"].simulate(history.final_input, vehicle.INITIAL_STATE)
    true_error = setup["reference"] - np.asarray(output)[run_in:]
    return float(history.error_norm[-1]), float(np.linalg.norm(true_error))


def tracking_study(preset: str | None, config: ReproduceConfig) -> dict:
    """Extension (issue 17): what tracking is achievable on the uncertainty box of eq. 66 with
    the nominal model. Each design (the paper's law, NOILC, gradient POILC, model-free gradient
    and conjugate-gradient ILC, each without and with the design's run-in, and the design
    clipped at two deflection limits) runs config.trials updates on the 8 vertices of the box
    (continuous domain, one Rust sweep per run-in), from x0 = [0, 0.1]; the shipped design
    (poilc_rs.hssv.design) also on config.box_samples random samples of it (1000 for the full
    study). Reports per design the share of the points converging monotonically and to
    ||E_K||/||E_0|| <= 1e-3, the worst and median ratio, max |delta_c|, and, on its worst point
    (designs of TRACKING_RERUN), the deflection rate and the plant runs; the design also on the
    eq. 67 box; the model-based designs and the design under the noise of Case 3 (nominal plant;
    each plant experiment of the model-free design gets a draw of its own). Figure: error over trials at each
    rerun design's worst point, and the deflection the design needs there."""
    assert preset is not None
    setup = _setup(preset, config.horizon, config.dt)
    laws = _tracking_laws(preset)
    chosen = tracking.design(cast(vehicle.Preset, preset))
    box = _box(vehicle.UNCERTAINTY_BOUNDS_EQ66, config.box_samples)
    numbers: dict[str, Any] = {
        "run_in": chosen.run_in,
        "u_max": chosen.u_max,
        "target_ratio": tracking.TARGET_RATIO,
        "box_points": len(box.deltas),
        "box_samples": config.box_samples,
    }
    vertices = _box(vehicle.UNCERTAINTY_BOUNDS_EQ66, 0)
    short = min(config.trials, TRACKING_SHORT_TRIALS)
    numbers["short_trials"] = short
    rest = [n for n in laws if n not in TRACKING_SHORT]
    groups: list[tuple[int, list[str], Perturbations, int]] = [
        (0, [n for n in rest if laws[n][1] == 0], vertices, config.trials),
        (chosen.run_in, [n for n in rest if laws[n][1] > 0 and n != "design"], vertices, config.trials),
        (chosen.run_in, ["design"], box, config.trials),
        (chosen.run_in, list(TRACKING_SHORT), vertices, short),
    ]
    worst_points: dict[str, tuple[int, tuple[float, ...]]] = {}
    for run_in, names, points, trials in groups:
        result = _box_sweep(preset, config, [laws[n][0] for n in names], run_in, points, trials)
        for index, name in enumerate(names):
            stats = _box_numbers(result, index)
            numbers.update({f"{name}_{key}": value for key, value in stats.items()})
            numbers[f"{name}_summary"] = _summary_text(stats)
            if name in TRACKING_RERUN:
                worst_points[name] = (run_in, tuple(stats["worst_deltas"]))
    numbers["filtered_certified_upper"] = convergence(
        setup["plant"],
        laws["filtered"][0],
        vertices,
        n=config.horizon + chosen.run_in,
        continuous_model=vehicle.continuous_matrices(None, cast(vehicle.Preset, preset)),
    ).lifted_bound.upper
    reruns = _parallel_map(
        lambda name: _box_run(preset, config, laws[name][0], *worst_points[name]), list(TRACKING_RERUN)
    )
    histories = dict(zip(TRACKING_RERUN, reruns, strict=True))
    for name, h in histories.items():
        numbers[f"{name}_worst_max_rate"] = _max_rate(h, config.dt)
        numbers[f"{name}_plant_runs"] = _plant_runs(h)
    box67 = _box(vehicle.UNCERTAINTY_BOUNDS_EQ67, config.box_samples)
    e67 = _box_numbers(_box_sweep(preset, config, [chosen.law], chosen.run_in, box67), 0)
    numbers.update({f"eq67_design_{key}": value for key, value in e67.items()})
    numbers["eq67_design_summary"] = _summary_text(e67) + f", max |δ_c| {e67['max_abs_input']:.4g} rad"
    noisy = _parallel_map(lambda name: _noise_numbers(preset, config, *laws[name]), list(TRACKING_NOISE_DESIGNS))
    for name, (measured, true) in zip(TRACKING_NOISE_DESIGNS, noisy, strict=True):
        numbers[f"noise_{name}_measured_final_error_norm"] = measured
        numbers[f"noise_{name}_true_final_error_norm"] = true
    numbers["noise_noilc_run_in_summary"] = (
        f"{numbers['noise_noilc_run_in_measured_final_error_norm']:.4g} / "
        f"{numbers['noise_noilc_run_in_true_final_error_norm']:.4g}"
    )
    numbers["noise_design_summary"] = (
        f"{numbers['noise_design_measured_final_error_norm']:.4g} / {numbers['noise_design_true_final_error_norm']:.4g}"
    )
    held = bool(
        numbers["design_monotone_share"] == 1.0
        and numbers["design_worst_ratio"] <= tracking.TARGET_RATIO
        and numbers["design_max_abs_input"] <= chosen.u_max
    )
    choice = (
        f"{preset_choice(preset)}; model = nominal, plant = perturbed (continuous A, B, C of eq. 65); "
        f"{numbers['box_points']} points of the eq. 66 box (8 vertices + {config.box_samples} random, seed 0); "
        f"{chosen.describe()}"
    )
    claims = [
        claim(
            "High-performance tracking of high-speed supercavitating vehicles with uncertain parameters",
            "title; Sec. 5, Case 2 (eq. 66)",
            f"the design (model-free CG, run-in {chosen.run_in}, clip {chosen.u_max:g} rad): monotone on "
            f"{format_value(100 * numbers['design_monotone_share'])} % of {numbers['box_points']} box points, worst "
            f"||E_K||/||E_0|| = {format_value(numbers['design_worst_ratio'])}, max |delta_c| = "
            f"{format_value(numbers['design_max_abs_input'])} rad; the paper's law: worst "
            f"{format_value(numbers['paper_worst_ratio'])}",
            held,
            choice,
            label="a design tracks on the whole eq. 66 box (not the paper's law)",
            number=f"worst error ratio {short_value(numbers['design_worst_ratio'])}, "
            f"{short_value(100 * numbers['design_monotone_share'])} % monotone",
            decided_by=f"held = monotone everywhere, worst ratio <= {tracking.TARGET_RATIO:g}, max |delta_c| <= "
            f"{chosen.u_max:g} rad on the vertices + {config.box_samples} samples",
        )
    ]
    figure = new_figure(config.figures, figsize=(10, 4))
    if figure is not None:
        error_axes(
            figure,
            121,
            {TRACKING_LABELS[name]: h for name, h in histories.items()},
            f"error at each design's worst point ({preset})",
        )
        axes = figure.add_subplot(122)
        design_history = histories["design"]
        u = np.asarray(design_history.final_input, dtype=float).reshape(-1)
        times = (np.arange(u.size) - chosen.run_in + int(setup["plant"].relative_degree)) * config.dt
        axes.plot(times, u, label="δ_c of the design, last trial")
        axes.axhline(chosen.u_max, color="k", linestyle="--", linewidth=0.8, label=f"limit {chosen.u_max:g} rad")
        axes.axhline(-chosen.u_max, color="k", linestyle="--", linewidth=0.8)
        axes.axvline(0.0, color="grey", linestyle=":", linewidth=0.8, label="command starts")
        axes.set_xlabel("t (s)")
        axes.set_ylabel("cavitator deflection δ_c (rad)")
        axes.set_title("the deflection the design needs (worst point)")
        axes.grid(True, alpha=0.3)
        axes.legend(fontsize=7)
        figure.tight_layout()
    return {
        "numbers": numbers,
        "claims": claims,
        "figure": figure,
        "series": {f"{name}_error_norm": _series(h) for name, h in histories.items()},
    }


_ERROR = "(rad/s)"
_RATIO = "final / initial error"

#: The quantities of the two Case 2 experiments (eq. 67 adds its own).
_CASE2_QUANTITIES: tuple[tuple[str, str], ...] = (
    ("mu of the default reading", "mu_default"),
    ("mu printed in the paper", "mu_paper"),
    ("mu over the 8 continuous sign vertices, smallest", "mu_continuous_min"),
    ("mu over the 8 continuous sign vertices, largest", "mu_continuous_max"),
    (f"final error after the configured trials, perturbed plant {_ERROR}", "final_error_norm_at_config_trials"),
    (f"final error, perfect model {_ERROR}", "nominal_final_error_norm"),
    (f"final error over the sign vertices, smallest {_ERROR}", "vertices_final_error_min"),
    (f"final error over the sign vertices, largest {_ERROR}", "vertices_final_error_max"),
    ("sign vertices converging monotonically (of 8)", "vertices_monotone"),
)

#: The experiments of ``poilc-rs reproduce``, in report order.
EXPERIMENTS: list[Experiment] = [
    Experiment(
        "fig2_command",
        "Fig. 2: pitch-rate command (eq. 63)",
        command_figure,
        per_preset=False,
        setup="The command of eq. 63, q_com(t) = 0.2 (1 + sin(2 pi t / T - pi/2)) rad/s for 0 <= t <= T = 5 s: "
        "a 0.2 rad/s amplitude about a 0.2 rad/s offset, so it peaks at 0.4 rad/s at T/2. It is sampled on "
        "the lifted output grid t = dt ... N dt ({horizon} samples of {dt_ms} ms).",
        quantities=(
            ("first output sample (s)", "first_time_s"),
            ("last output sample (s)", "last_time_s"),
            ("peak command (rad/s)", "peak_rad_per_s"),
            ("time of the peak (s)", "peak_time_s"),
            ("samples after T", "samples_after_T"),
        ),
    ),
    Experiment(
        "model_facts",
        "Model facts (Sec. 5)",
        model_facts,
        setup="The pitch-rate model of each preset: its poles and zero, and, after a zero-order hold at "
        "{dt_ms} ms, the lifted matrix G of its first {horizon} Markov parameters. The eigenvalues of "
        "G + G^T and S^2 (the largest eigenvalue of G^T G) are certified brackets; the adaptive law uses them. "
        "The figure shows the impulse response (G's first column) and the step response.",
        quantities=(
            ("poles, real part (1/s)", "pole_real"),
            ("poles, imaginary part (+/- rad/s)", "pole_imag_abs"),
            ("zero of pitch rate / cavitator deflection (1/s)", "zero_q_over_delta_c"),
            ("spectral radius after the hold", "discrete_spectral_radius"),
            ("first Markov parameter g_1 (rad/s per rad)", "leading_markov_parameter"),
            ("S^2", "s2"),
            ("smallest eigenvalue of G + G^T", "lambda_min"),
            ("largest eigenvalue of G + G^T", "lambda_max"),
            ("G + G^T is", "sign_definiteness"),
        ),
    ),
    Experiment(
        "fig3_owens_feng_vs_adaptive",
        "Fig. 3: Owens-Feng vs adaptive-weight POILC",
        owens_feng_vs_adaptive_weight,
        setup="The conventional Owens-Feng POILC (eq. 23) and the adaptive-weight POILC (eqs. 26-30), both "
        "with w = 1, on the nominal model for {trials} trials from x0 = [0, 0.1] and u_0 = 0.",
        quantities=(
            (f"initial error {_ERROR}", "owens_feng_initial_error_norm"),
            (f"conventional: {_RATIO}", "owens_feng_final_ratio"),
            ("conventional: largest deflection (rad)", "owens_feng_max_abs_input"),
            (f"adaptive: {_RATIO}", "adaptive_final_ratio"),
            ("adaptive: trials that raised the error", "adaptive_rises_above_floor"),
            ("adaptive: largest deflection (rad)", "adaptive_max_abs_input"),
        ),
    ),
    Experiment(
        "fig4_fig5_case1",
        "Fig. 4-5: Case 1, perfect model",
        case1_perfect_model,
        setup="The adaptive-weight POILC with w = 1 (eq. 64) on the perfect model for {trials} trials; then "
        "all 8 readings of the paper's open choices (F_0, the sign rule of eq. 28, Psi of eq. 30 or 48). "
        "Fig. 5 shows the pitch rate over a thinned set of trials.",
        quantities=(
            (f"initial error {_ERROR}", "initial_error_norm"),
            (f"final error {_ERROR}", "final_error_norm"),
            ("trials that raised the error", "rises_above_floor"),
            ("trials violating the Lemma (eq. 31)", "lemma_violations"),
            ("first beta", "beta_first"),
            ("last beta, magnitude", "beta_final_abs"),
            ("sign changes of beta", "beta_sign_changes"),
            ("error at the first sample, last trial (rad/s)", "first_sample_error_final"),
            (f"best {_RATIO} over the 8 readings", "choices_best_final_ratio"),
        ),
    ),
    Experiment(
        "fig6_case2_eq66",
        "Fig. 6: Case 2, uncertainty of eq. 66",
        case2_uncertainty_eq66,
        setup="The plant's continuous A, B, C perturbed by the bounds (0.21, 0.13, 0.11) of eq. 66, the law "
        "designed on the nominal model, {trials} trials. mu = ||Delta G G^-1||^2 (eqs. 53-55) is computed by "
        "its definition for 16 readings (8 sign vertices, continuous or discrete matrices), never fitted.",
        quantities=_CASE2_QUANTITIES,
    ),
    Experiment(
        "fig7_fig9_case2_eq67",
        "Fig. 7 and 9: Case 2, uncertainty of eq. 67",
        case2_uncertainty_eq67,
        setup="As Fig. 6 with the bounds (0.21, 0.23, 0.2) of eq. 67, run to 350 trials (the paper's Fig. 9) "
        "when 300 or more are configured.",
        quantities=(
            *_CASE2_QUANTITIES,
            (f"final error after the last trial {_ERROR}", "final_error_norm"),
            ("error at t = 5 s, trial 0 (rad/s)", "end_point_error_initial"),
            ("error at t = 5 s, trial 350 (rad/s)", "end_point_error_j350"),
        ),
    ),
    Experiment(
        "fig8_case3_noise",
        "Fig. 8: Case 3, measurement noise",
        case3_measurement_noise,
        setup="The adaptive-weight POILC (w = 1) measuring the pitch rate with zero-mean Gaussian noise of "
        "variance 0.005 (rad/s)^2, for {trials} trials: fresh noise every trial (the paper's situation 3) "
        "and, as a contrast, one draw repeated every trial (situation 1). The noise-free error is the plant's "
        "true error for the same input.",
        quantities=(
            ("expected noise norm sqrt(N variance) (rad/s)", "noise_norm_expected"),
            (f"fresh noise: final measured error {_ERROR}", "situation3_final_error_norm"),
            (f"fresh noise: final noise-free error {_ERROR}", "situation3_true_final_error_norm"),
            (f"fresh noise: largest measured error {_ERROR}", "situation3_max_error_norm"),
            (f"same noise: final measured error {_ERROR}", "situation1_final_error_norm"),
            (f"same noise: final noise-free error {_ERROR}", "situation1_true_final_error_norm"),
            (f"no noise: final error {_ERROR}", "nominal_final_error_norm"),
        ),
    ),
    Experiment(
        "fig10_weight",
        "Fig. 10: effect of the weight w",
        weight_effect,
        setup="The adaptive-weight POILC on the nominal model for w = "
        + ", ".join(_w_key(w) for w in WEIGHT_SWEEP)
        + ", {trials} trials each.",
        quantities=(
            *tuple((f"final error, w = {_w_key(w)} {_ERROR}", f"final_error_norm_w={_w_key(w)}") for w in WEIGHT_SWEEP),
            ("largest / smallest final error", "final_error_spread_ratio"),
        ),
    ),
    Experiment(
        "ext_gradient_noilc_limits",
        "Extension: gradient POILC and NOILC with limits",
        gradient_and_noilc_with_limits,
        setup="Not in the paper: gradient POILC and norm-optimal ILC (NOILC), w = 1, {trials} trials, on the "
        "perfect model, the eq. 66 and 67 plants and with fresh noise; each also with the cavitator "
        f"deflection limited to {DEFLECTION_LIMIT_FRACTION:g} x the unconstrained NOILC's peak by clipping, NOILC "
        "also with that limit as an exact constraint of each trial's QP (ConstrainedILC, Q = R = 1; perfect model "
        f"and eq. 66 plant only, {EXACT_LIMIT_TRIALS} trials, to keep the run short), and NOILC "
        f"with an effort penalty {EFFORT_PENALTY:g}. The right panel trades the final error against the largest "
        f"deflection, the limit swept with clipping ({{trials}} and {EXACT_LIMIT_TRIALS} trials) and exactly "
        f"({EXACT_LIMIT_TRIALS} trials).",
        quantities=(
            ("deflection limit (rad)", "u_max"),
            (f"gradient, perfect model: {_RATIO}", "case1_gradient_final_ratio"),
            (f"NOILC, perfect model: {_RATIO}", "case1_noilc_final_ratio"),
            (f"NOILC with the limit, perfect model: {_RATIO}", "case1_noilc_limited_final_ratio"),
            (
                f"NOILC with the limit, perfect model, at trial {EXACT_LIMIT_TRIALS}: {_RATIO}",
                "case1_noilc_limited_ratio_at_exact_trials",
            ),
            (
                f"NOILC with the exact limit (QP), perfect model, {EXACT_LIMIT_TRIALS} trials: {_RATIO}",
                "case1_noilc_constrained_final_ratio",
            ),
            (
                "NOILC with the exact limit, perfect model: largest deflection (rad)",
                "case1_noilc_constrained_max_abs_input",
            ),
            (f"NOILC with the penalty, perfect model: {_RATIO}", "case1_noilc_penalty_final_ratio"),
            (f"gradient, eq. 66 plant: {_RATIO}", "case2_eq66_gradient_final_ratio"),
            (f"gradient with the limit, eq. 66 plant: {_RATIO}", "case2_eq66_gradient_limited_final_ratio"),
            (f"NOILC, eq. 66 plant: {_RATIO}", "case2_eq66_noilc_final_ratio"),
            (f"NOILC with the limit, eq. 66 plant: {_RATIO}", "case2_eq66_noilc_limited_final_ratio"),
            (
                f"NOILC with the limit, eq. 66 plant, at trial {EXACT_LIMIT_TRIALS}: {_RATIO}",
                "case2_eq66_noilc_limited_ratio_at_exact_trials",
            ),
            (
                f"NOILC with the exact limit (QP), eq. 66 plant, {EXACT_LIMIT_TRIALS} trials: {_RATIO}",
                "case2_eq66_noilc_constrained_final_ratio",
            ),
            (f"NOILC, fresh noise: {_RATIO}", "case3_noilc_final_ratio"),
        ),
    ),
    Experiment(
        "ext_tracking",
        "Extension: what tracking is achievable",
        tracking_study,
        setup="Every design: the nominal model, one setting, {trials} updates on the 8 vertices of the eq. 66 box "
        "(continuous A, B, C; NOILC clipped and in the QP: at most "
        f"{TRACKING_SHORT_TRIALS}, a QP a trial); the design also on {{box_samples}} random "
        "samples (full study: --box-samples 1000). Filtered (k, f_c): poilc_rs.hssv.choose_filter. Rows: "
        "share monotone / share at error ratio 1e-3 / worst ratio. Noise: Case 3, a draw per experiment; "
        "noise-free: the learned input, noise-free plant.",
        quantities=(
            ("design: box points (vertices + samples)", "box_points"),
            ("run-in (samples)", "run_in"),
            *tuple((label, f"{name}_summary") for name, label in TRACKING_LABELS.items()),
            ("filtered: certified ||Q (I - L G_p)|| <=", "filtered_certified_upper"),
            ("design: median error ratio", "design_median_ratio"),
            ("design: largest deflection (rad)", "design_max_abs_input"),
            ("design: largest deflection rate, worst point (rad/s)", "design_worst_max_rate"),
            ("design: plant runs", "design_plant_runs"),
            ("design, eq. 67 box", "eq67_design_summary"),
            (f"NOILC, run-in, noise: measured / noise-free error {_ERROR}", "noise_noilc_run_in_summary"),
            (f"design, noise: measured / noise-free error {_ERROR}", "noise_design_summary"),
        ),
    ),
]


__all__ = [
    "DEFLECTION_LIMIT_FRACTION",
    "EFFORT_PENALTY",
    "EXACT_LIMIT_CASES",
    "EXACT_LIMIT_TOLERANCE",
    "EXACT_LIMIT_TRIALS",
    "EXPERIMENTS",
    "INPUT_LIMIT_FRACTIONS",
    "INPUT_WEIGHT_SWEEP",
    "LAW_LABELS",
    "SURFACE_TRIALS",
    "TRACKING_LABELS",
    "TRACKING_NOISE_DESIGNS",
    "TRACKING_RERUN",
    "TRACKING_SHORT",
    "TRACKING_SHORT_TRIALS",
    "TRACKING_TIGHT_LIMIT",
    "WEIGHT_EFFECT_MIN",
    "WEIGHT_SWEEP",
    "Experiment",
    "ReproduceConfig",
    "case1_perfect_model",
    "case2_uncertainty_eq66",
    "case2_uncertainty_eq67",
    "case3_measurement_noise",
    "clear_caches",
    "command_figure",
    "gradient_and_noilc_with_limits",
    "model_facts",
    "owens_feng_vs_adaptive_weight",
    "tracking_study",
    "weight_effect",
]
