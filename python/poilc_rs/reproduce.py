"""``poilc-rs reproduce``: rerun the paper's section 5 and say which claims hold.

The reproduction is a list of :class:`Experiment` (:data:`EXPERIMENTS`). Each is a function
``(preset, config) -> dict`` returning the measured numbers, the paper's claims it tests (quoted
with their equation / figure number, the measured value, whether the claim held, and the open
choice that decided it) and optionally a matplotlib figure. The runner writes

* ``results.json``: the configuration and, per experiment and preset, the numbers and claims;
* ``REPORT.md``: the same numbers, rendered from ``results.json`` (one claims table per
  experiment in the form *claim | measured | held? | open choice that decided it*);
* ``figures/*.png``: one figure per experiment and preset (needs ``poilc_rs[plot]``).

Experiments needing the learning laws (Fig. 3–10 and the extensions) are stubs for now: each
raises :class:`NotImplementedError` and is reported as *not implemented*, with the docstring
saying exactly what it will run and measure. No number is ever filled in by hand.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from poilc_rs import hssv

__all__ = [
    "ReproduceConfig",
    "Experiment",
    "EXPERIMENTS",
    "DENSE_EIGEN_MAX_HORIZON",
    "PLOT_EXTRA_HINT",
    "claim",
    "format_value",
    "run",
    "render_report",
    "add_arguments",
    "command",
]

#: The dense eigen-decomposition of G + Gᵀ is only done up to this N (it allocates N² floats;
#: 5000 takes about 20 s and 200 MB). Beyond it the model facts leave λ(G + Gᵀ) out.
DENSE_EIGEN_MAX_HORIZON: int = 10_000

#: The error text when matplotlib is missing.
PLOT_EXTRA_HINT: str = (
    "the figures need matplotlib: install the plotting extra with `pip install poilc_rs[plot]` "
    "(or pass --no-figures)"
)

ALL_PRESETS = "all"


@dataclass(frozen=True)
class ReproduceConfig:
    """Settings shared by all experiments.

    Attributes:
        out: output directory (``results.json``, ``REPORT.md``, ``figures/``).
        presets: HSSV model presets to run (see :data:`poilc_rs.hssv.PRESETS`).
        trials: ILC trials (iterations j) per run; the paper shows 300.
        horizon: lifted dimension N (samples per trial); 5000 = the paper's 5 s at 1 ms.
        dt: sampling time, s (the paper's 0.001).
        seed: seed of the measurement-noise generator (Case 3).
        figures: whether to draw PNG figures.
    """

    out: Path
    presets: tuple[str, ...] = hssv.PRESETS
    trials: int = 300
    horizon: int = 5000
    dt: float = hssv.SAMPLING_TIME
    seed: int = 0
    figures: bool = True

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["out"] = str(self.out)
        data["presets"] = list(self.presets)
        return data


ExperimentFunction = Callable[[Optional[str], ReproduceConfig], dict]


@dataclass(frozen=True)
class Experiment:
    """One experiment: ``function(preset, config)`` -> ``{"numbers", "claims", "figure"}``.

    ``per_preset=False`` experiments do not depend on the model and run once with preset None.
    """

    name: str
    title: str
    function: ExperimentFunction
    per_preset: bool = True

    @property
    def description(self) -> str:
        return " ".join((self.function.__doc__ or "").split())


def claim(text: str, source: str, measured: str, held: bool | None, open_choice: str) -> dict[str, Any]:
    """A row of the report: the paper's words (quoted), where they are, and what was measured."""
    return {"claim": text, "source": source, "measured": measured, "held": held, "open_choice": open_choice}


def format_value(value: Any) -> str:
    """The one formatting of numbers shared by REPORT.md and the tests (6 significant digits)."""
    if value is None:
        return "not computed"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    return str(value)


def _new_figure(config: ReproduceConfig, *args: Any, **kwargs: Any):
    """A matplotlib figure, or None when figures are off. Raises ImportError naming the extra."""
    if not config.figures:
        return None
    pyplot = _pyplot()
    return pyplot.figure(*args, **kwargs)


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as pyplot
    except ImportError as exc:
        raise ImportError(PLOT_EXTRA_HINT) from exc
    return pyplot


def _preset_choice(preset: str) -> str:
    if preset == "physical":
        return (
            "preset `physical`: body-z forces taken z-down in eq. 1 as the moments are "
            "(the notes' derivation from the Dzielski-Kurdila constants)"
        )
    return (
        "preset `paper-consistent`: sign of every force term of the alpha-dot row flipped "
        "(a hypothesis about the paper's unpublished model, not physics)"
    )


# --- experiments that need no learning law ---------------------------------------------------


def command_figure(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Fig. 2: the desired pitch rate of eq. 63 (T = 5 s, amplitude 0.2 rad/s) on the lifted
    output grid t = dt ... N dt, its peak and its value after T."""
    times = hssv.time_grid(config.horizon, config.dt, 1)
    command = hssv.pitch_rate_command(times)
    peak_index = int(np.argmax(command))
    after = command[times > hssv.COMMAND_PERIOD]
    numbers = {
        "first_time_s": float(times[0]),
        "last_time_s": float(times[-1]),
        "peak_rad_per_s": float(command[peak_index]),
        "peak_time_s": float(times[peak_index]),
        "max_abs_after_T_rad_per_s": float(np.max(np.abs(after))) if after.size else None,
        "samples_after_T": int(after.size),
    }
    covers = bool(times[-1] >= hssv.COMMAND_PERIOD - 0.5 * config.dt)
    claims = [
        claim(
            "Figure 2 shows the desired output of the system in 5 sec (T = 5).",
            "Fig. 2, eq. 63",
            f"grid {format_value(numbers['first_time_s'])} ... {format_value(numbers['last_time_s'])} s, "
            f"peak {format_value(numbers['peak_rad_per_s'])} rad/s at {format_value(numbers['peak_time_s'])} s",
            covers,
            f"horizon N = {config.horizon} at dt = {config.dt} s; output grid starts at l dt with l = 1",
        ),
        claim(
            "For longer times, according to Eq. (63), desired output is kept constant at zero.",
            "Sec. 5, eq. 63",
            "no sample after T on this grid"
            if numbers["max_abs_after_T_rad_per_s"] is None
            else f"max |q_com| after T = {format_value(numbers['max_abs_after_T_rad_per_s'])}",
            None if numbers["max_abs_after_T_rad_per_s"] is None else numbers["max_abs_after_T_rad_per_s"] == 0.0,
            "q_com = 0 for t > T as printed in eq. 63",
        ),
    ]
    figure = _new_figure(config, figsize=(6, 3.5))
    if figure is not None:
        axes = figure.add_subplot()
        fine = np.linspace(0.0, max(times[-1], hssv.COMMAND_PERIOD), 2001)
        axes.plot(fine, hssv.pitch_rate_command(fine), label="q_com, eq. 63")
        axes.set_xlabel("t (s)")
        axes.set_ylabel("pitch rate (rad/s)")
        axes.set_title("Fig. 2: desired pitch rate command")
        axes.grid(True, alpha=0.3)
        axes.legend()
        figure.tight_layout()
    return {"numbers": numbers, "claims": claims, "figure": figure}


def model_facts(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Model facts of section 5 for one preset: continuous poles and the zero of q/δ_c (minimum
    or non-minimum phase), stability, the relative degree l (eq. 6) and g_l after ZOH at dt,
    and the extreme eigenvalues of G + Gᵀ at N = horizon (dense, eq. 13-14) with the resulting
    definiteness."""
    assert preset is not None
    poles = hssv.poles(preset)
    zeros = hssv.pitch_rate_zeros(preset)
    plant = hssv.model(preset, config.dt)
    a_d = np.asarray(plant.A, dtype=float)
    relative_degree = int(plant.relative_degree)
    markov = np.asarray(plant.markov_parameters(config.horizon), dtype=float)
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
        "eig_sym_min": None,
        "eig_sym_max": None,
        "sign_definiteness": None,
    }
    if config.horizon <= DENSE_EIGEN_MAX_HORIZON:
        lifted = _lower_toeplitz(markov)
        eigenvalues = np.linalg.eigvalsh(lifted + lifted.T)
        del lifted
        low, high = float(eigenvalues[0]), float(eigenvalues[-1])
        numbers["eig_sym_min"], numbers["eig_sym_max"] = low, high
        numbers["sign_definiteness"] = (
            "positive definite" if low > 0 else "negative definite" if high < 0 else "indefinite"
        )
    choice = _preset_choice(preset)
    sym_measured = (
        f"lambda(G + G^T) in [{format_value(numbers['eig_sym_min'])}, {format_value(numbers['eig_sym_max'])}] "
        f"at N = {config.horizon}: {numbers['sign_definiteness']}"
        if numbers["eig_sym_min"] is not None
        else f"not computed (N = {config.horizon} > {DENSE_EIGEN_MAX_HORIZON}, dense only)"
    )
    claims = [
        claim(
            "The relative degree of the system is 1 (l = 1).",
            "Sec. 5, eq. 6",
            f"l = {relative_degree}, g_l = {format_value(numbers['leading_markov_parameter'])}",
            relative_degree == 1,
            f"{choice}; ZOH at dt = {config.dt} s, D = 0",
        ),
        claim(
            "The pitch rate of a supercavitating vehicle has non-minimum phase behavior.",
            "Summary, Sec. 1",
            f"zero of q/delta_c at s = {format_value(numbers['zero_q_over_delta_c'])}",
            not numbers["minimum_phase"],
            choice,
        ),
        claim(
            "Eigenvalue of G + G^T consists of both positive and negative ones. This declares that "
            "G + G^T is sign-indefinite",
            "Sec. 5, eq. 14",
            sym_measured,
            None if numbers["sign_definiteness"] is None else numbers["sign_definiteness"] == "indefinite",
            f"{choice}; N = {config.horizon}, dt = {config.dt} s",
        ),
        claim(
            "Term F_j != 0 denotes that the maximum Eigenvalue of G + G^T is nonzero.",
            "Sec. 5, Case 1",
            f"max lambda(G + G^T) = {format_value(numbers['eig_sym_max'])}",
            None if numbers["eig_sym_max"] is None else numbers["eig_sym_max"] != 0.0,
            f"{choice}; N = {config.horizon}",
        ),
    ]
    figure = _new_figure(config, figsize=(6, 3.5))
    if figure is not None:
        axes = figure.add_subplot()
        times = hssv.time_grid(config.horizon, config.dt, relative_degree)
        axes.plot(times, markov)
        axes.set_xlabel("t (s)")
        axes.set_ylabel("Markov parameter g(t)")
        axes.set_title(f"Impulse response (first column of G), preset {preset}")
        axes.grid(True, alpha=0.3)
        figure.tight_layout()
    return {"numbers": numbers, "claims": claims, "figure": figure}


def _lower_toeplitz(first_column: np.ndarray) -> np.ndarray:
    """Dense lower-triangular Toeplitz G of eq. 13 (N² floats; only for the dense model facts)."""
    n = first_column.size
    padded = np.concatenate([np.zeros(n - 1), first_column])
    # Row i of G is g_i, g_(i-1), ..., g_0, 0, ..., 0: the window padded[i : i+n] reversed.
    return np.lib.stride_tricks.sliding_window_view(padded, n)[:, ::-1].copy()


# --- experiments that need the learning laws (stubs) -----------------------------------------


def _not_implemented(function: Callable) -> None:
    raise NotImplementedError(f"{function.__name__}: needs the learning laws (not yet wired)")


def owens_feng_vs_adaptive_weight(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Fig. 3: run the conventional Owens-Feng POILC (J_old, ref. 13) and the adaptive-weight
    POILC (index 26 with w = 1, eq. 64) on the nominal plant from x0 = [0, 0.1], u_0 = 0, for
    config.trials trials at N = horizon. Measures ||e_j|| per trial for both laws, the final
    ratios ||e_J||/||e_0||, whether Owens-Feng stalls (sign-indefinite G + G^T) while the adaptive
    weight keeps decreasing, and plots y_J(t) of both against q_com."""
    _not_implemented(owens_feng_vs_adaptive_weight)
    return {}


def case1_perfect_model(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Fig. 4-5, Case 1: adaptive-weight POILC with w = 1 (eq. 64) on the perfect model,
    x0 = [0, 0.1], config.trials trials. Measures ||e_j|| per trial, whether it is monotone
    (Theorem of eq. 47), F_j != 0 at every trial, the final ||e_J||/||e_0||, and the initial-time
    error C x0 that no input can remove (eq. 68); Fig. 4(a) error norm, 4(b) y_J vs q_com,
    Fig. 5 the surface y_j(t) over trials."""
    _not_implemented(case1_perfect_model)
    return {}


def case2_uncertainty_eq66(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Fig. 6, Case 2: uncertainty bounds (0.21, 0.13, 0.11) of eqs. 65-66. Computes
    mu = ||P||^2 with P = Delta G G^-1 (eqs. 51-55) by its definition for every sign vertex and
    both perturbation domains (continuous / discrete matrices), compares with the paper's
    mu = 0.2397 <= 0.25, then runs the adaptive-weight law designed on the nominal model on the
    worst-vertex perturbed plant for config.trials trials. Measures mu per choice, monotonicity
    and the final ||e_J||/||e_0||; Fig. 6(a) error norm, 6(b) y_J vs q_com."""
    _not_implemented(case2_uncertainty_eq66)
    return {}


def case2_uncertainty_eq67(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Fig. 7 and Fig. 9, Case 2: as case2_uncertainty_eq66 with the bounds (0.21, 0.23, 0.2) of
    eq. 67 and the paper's mu = 1.0274. Measures mu per sign vertex and domain, whether the error
    norm still decreases, the trial at which y reaches y_d at t = 5 s (the paper: j = 350), and
    plots Fig. 7(a) error norm, 7(b) and Fig. 9 y_J vs q_com."""
    _not_implemented(case2_uncertainty_eq67)
    return {}


def case3_measurement_noise(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Fig. 8, Case 3: adaptive-weight POILC (w = 1) with zero-mean Gaussian output noise of
    variance 0.005 added at every trial (seed config.seed, fresh noise per trial), x0 = [0, 0.1],
    config.trials trials. Measures the noise-free and measured ||e_j|| per trial, the bounded
    final level against sqrt(N 0.005), and plots Fig. 8(a) error norm, 8(b) y_J vs q_com."""
    _not_implemented(case3_measurement_noise)
    return {}


def weight_effect(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Fig. 10: the adaptive-weight POILC for several weights w (0, 0.01, 0.1, 1, 10) on the
    nominal plant, config.trials trials each. Measures ||e_j|| per trial per w and the trials to
    reach 1 % of ||e_0||, testing the claim that reducing w increases the convergence rate."""
    _not_implemented(weight_effect)
    return {}


def gradient_and_noilc_with_limits(preset: Optional[str], config: ReproduceConfig) -> dict:
    """Extension (not in the paper): gradient POILC and norm-optimal ILC (NOILC), each with and
    without a cavitator deflection limit (input saturation) and an input-effort penalty, on the
    nominal plant for config.trials trials. Measures the final ||e_J||, ||u_J|| and max |u_J|
    per law and setting, and draws the trade-off curve of final error against effort over the
    penalty weight."""
    _not_implemented(gradient_and_noilc_with_limits)
    return {}


#: The experiments of ``poilc-rs reproduce``, in report order.
EXPERIMENTS: list[Experiment] = [
    Experiment("fig2_command", "Fig. 2: pitch-rate command (eq. 63)", command_figure, per_preset=False),
    Experiment("model_facts", "Model facts (Sec. 5)", model_facts),
    Experiment("fig3_owens_feng_vs_adaptive", "Fig. 3: Owens-Feng vs adaptive-weight POILC", owens_feng_vs_adaptive_weight),
    Experiment("fig4_fig5_case1", "Fig. 4-5: Case 1, perfect model", case1_perfect_model),
    Experiment("fig6_case2_eq66", "Fig. 6: Case 2, uncertainty of eq. 66", case2_uncertainty_eq66),
    Experiment("fig7_fig9_case2_eq67", "Fig. 7 and 9: Case 2, uncertainty of eq. 67", case2_uncertainty_eq67),
    Experiment("fig8_case3_noise", "Fig. 8: Case 3, measurement noise", case3_measurement_noise),
    Experiment("fig10_weight", "Fig. 10: effect of the weight w", weight_effect),
    Experiment("ext_gradient_noilc_limits", "Extension: gradient POILC and NOILC with limits", gradient_and_noilc_with_limits),
]


# --- runner ----------------------------------------------------------------------------------


def _jobs(experiments: Sequence[Experiment], config: ReproduceConfig) -> list[tuple[Experiment, Optional[str]]]:
    jobs: list[tuple[Experiment, Optional[str]]] = []
    for experiment in experiments:
        for preset in (config.presets if experiment.per_preset else (None,)):
            jobs.append((experiment, preset))
    return jobs


def _json_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _software() -> dict[str, str]:
    versions = {"python": platform.python_version(), "numpy": np.__version__}
    try:
        from importlib.metadata import version

        versions["poilc_rs"] = version("poilc_rs")
    except Exception:  # not installed as a distribution (source tree)
        versions["poilc_rs"] = "source tree"
    return versions


def run(
    config: ReproduceConfig, experiments: Sequence[Experiment] | None = None, progress: bool | None = None
) -> dict[str, Any]:
    """Run the experiments, write results.json, REPORT.md and figures, return the results.

    ``progress=None`` shows the tqdm bar only on a terminal.
    """
    from tqdm import tqdm

    chosen = EXPERIMENTS if experiments is None else list(experiments)
    config.out.mkdir(parents=True, exist_ok=True)
    if config.figures:
        _pyplot()  # fail before computing anything when matplotlib is missing
        (config.out / "figures").mkdir(exist_ok=True)
    records = []
    jobs = _jobs(chosen, config)
    bar = tqdm(jobs, desc="reproduce", unit="experiment", disable=(None if progress is None else not progress))
    for experiment, preset in bar:
        bar.set_postfix_str(f"{experiment.name}" + (f" [{preset}]" if preset else ""))
        record: dict[str, Any] = {
            "name": experiment.name,
            "title": experiment.title,
            "preset": preset,
            "description": experiment.description,
        }
        try:
            outcome = experiment.function(preset, config)
        except NotImplementedError as exc:
            record.update(status="not implemented", reason=str(exc), numbers={}, claims=[], figure=None)
        else:
            record.update(status="done", numbers=outcome.get("numbers", {}), claims=outcome.get("claims", []))
            record["figure"] = _save_figure(outcome.get("figure"), experiment, preset, config)
        records.append(_json_ready(record))
    results = {
        "schema": 1,
        "paper": "Yahyazadeh & Ranjbar Noei, Robotica 2014, section 5",
        "config": config.to_json(),
        "software": _software(),
        "experiments": records,
    }
    (config.out / "results.json").write_text(json.dumps(results, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    (config.out / "REPORT.md").write_text(render_report(results), encoding="utf-8")
    return results


def _save_figure(figure: Any, experiment: Experiment, preset: Optional[str], config: ReproduceConfig) -> Optional[str]:
    if figure is None:
        return None
    relative = Path("figures") / (experiment.name + (f"-{preset}" if preset else "") + ".png")
    figure.savefig(config.out / relative, dpi=120)
    _pyplot().close(figure)
    return relative.as_posix()


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _held(value: Any) -> str:
    return "n/a" if value is None else ("yes" if value else "**no**")


def render_report(results: dict[str, Any]) -> str:
    """REPORT.md from a results.json dict (every number printed comes from it)."""
    config = results["config"]
    lines = [
        "# poilc_rs: reproduction of the paper's section 5",
        "",
        f"Paper: {results['paper']}. Settings: presets {', '.join(config['presets'])}; "
        f"trials {config['trials']}; horizon N = {config['horizon']}; dt = {config['dt']} s; "
        f"seed {config['seed']}.",
        "Software: " + ", ".join(f"{k} {v}" for k, v in results["software"].items()) + ".",
        "",
        "The vehicle model is rebuilt from the physics (the paper does not print it); see "
        "`poilc_rs.hssv`. Preset `physical` is the notes' derivation, preset `paper-consistent` "
        "flips the alpha-dot force signs (a hypothesis, not physics).",
        "",
    ]
    done = [r for r in results["experiments"] if r["status"] == "done"]
    pending = [r for r in results["experiments"] if r["status"] != "done"]
    for record in done:
        heading = record["title"] + (f" -- preset `{record['preset']}`" if record["preset"] else "")
        lines += [
            f"<!-- experiment: {record['name']} preset: {record['preset']} -->",
            f"## {heading}",
            "",
            record["description"],
            "",
        ]
        if record["claims"]:
            lines += ["| claim | measured | held? | open choice that decided it |", "|---|---|---|---|"]
            for row in record["claims"]:
                lines.append(
                    f"| \"{_cell(row['claim'])}\" ({_cell(row['source'])}) | {_cell(row['measured'])} | "
                    f"{_held(row['held'])} | {_cell(row['open_choice'])} |"
                )
            lines.append("")
        if record["numbers"]:
            lines += ["| quantity | value |", "|---|---|"]
            for key, value in record["numbers"].items():
                lines.append(f"| `{key}` | {_cell(format_value(value))} |")
            lines.append("")
        if record["figure"]:
            lines += [f"![{record['name']}]({record['figure']})", ""]
    if pending:
        lines += ["## Not implemented yet", "", "No numbers are reported for these; each will run:", ""]
        presets_of: dict[str, list[str]] = {}
        for record in pending:
            presets_of.setdefault(record["name"], []).append(record["preset"])
        for name, presets in presets_of.items():
            record = next(r for r in pending if r["name"] == name)
            named = [f"`{p}`" for p in presets if p]
            scope = f" (presets {', '.join(named)})" if named else ""
            lines.append(f"- **{record['title']}**{scope}: {record['description']}")
        lines.append("")
    return "\n".join(lines)


# --- command line ----------------------------------------------------------------------------


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {value}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``poilc-rs reproduce``."""
    parser.add_argument("--out", type=Path, default=Path("reproduction"), metavar="DIR",
                        help="output directory for results.json, REPORT.md and figures/ (default: %(default)s)")
    parser.add_argument("--preset", choices=(*hssv.PRESETS, ALL_PRESETS), default=ALL_PRESETS,
                        help="vehicle model preset (default: %(default)s)")
    parser.add_argument("--trials", type=_positive_int, default=300, metavar="J",
                        help="ILC trials per run (default: %(default)s, as in the paper)")
    parser.add_argument("--horizon", type=_positive_int, default=5000, metavar="N",
                        help="samples per trial, the lifted dimension (default: %(default)s = 5 s at 1 ms)")
    parser.add_argument("--seed", type=_non_negative_int, default=0, help="noise seed (default: %(default)s)")
    parser.add_argument("--no-figures", action="store_true", help="do not draw PNG figures (no matplotlib needed)")


def _check_writable(directory: Path) -> Optional[str]:
    """None if ``directory`` can be created and written to, else the reason."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=directory, prefix=".poilc-rs-probe-"):
            pass
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run ``poilc-rs reproduce`` for parsed ``args``; bad options end via ``parser.error`` (2)."""
    reason = _check_writable(args.out)
    if reason is not None:
        parser.error(f"argument --out: cannot write to {str(args.out)!r}: {reason}")
    presets = hssv.PRESETS if args.preset == ALL_PRESETS else (args.preset,)
    config = ReproduceConfig(out=args.out, presets=presets, trials=args.trials, horizon=args.horizon,
                             seed=args.seed, figures=not args.no_figures)
    try:
        run(config)
    except ImportError as exc:
        print(f"poilc-rs reproduce: error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {config.out / 'results.json'} and {config.out / 'REPORT.md'}", file=sys.stderr)
    return 0

