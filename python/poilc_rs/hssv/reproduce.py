"""The runner of ``poilc-rs reproduce``: runs the experiments of
:mod:`poilc_rs.hssv.experiments` for each preset and writes

* ``results.json``: the configuration and, per experiment and preset, the numbers and claims;
* ``REPORT.md``: the same numbers, rendered from ``results.json`` by
  :func:`poilc_rs.hssv.report.render_report` (one claims table per experiment in the form
  *claim | measured | held? | open choice that decided it*);
* ``figures/*.png``: one figure per experiment and preset (needs ``poilc_rs[plot]``).

The command line is :mod:`poilc_rs.cli`.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .criteria import OPEN_CHOICES
from .experiments import EXPERIMENTS, Experiment, ReproduceConfig, clear_caches
from .figures import load_pyplot
from .report import json_ready, render_report


def _jobs(experiments: Sequence[Experiment], config: ReproduceConfig) -> list[tuple[Experiment, str | None]]:
    jobs: list[tuple[Experiment, str | None]] = []
    for experiment in experiments:
        for preset in config.presets if experiment.per_preset else (None,):
            jobs.append((experiment, preset))
    return jobs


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
        load_pyplot()  # fail before computing anything when matplotlib is missing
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
            "setup": experiment.setup.format(
                trials=config.trials,
                horizon=config.horizon,
                dt_ms=f"{1e3 * config.dt:g}",
                duration_s=f"{config.horizon * config.dt:g}",
                box_samples=config.box_samples,
            ),
            "quantities": [list(q) for q in experiment.quantities],
        }
        outcome = experiment.function(preset, config)
        record.update(status="done", numbers=outcome.get("numbers", {}), claims=outcome.get("claims", []))
        record["figure"] = _save_figure(outcome.get("figure"), experiment, preset, config)
        record["series"] = outcome.get("series", {})
        records.append(json_ready(record))
    clear_caches()
    results = {
        "schema": 2,
        "paper": "Yahyazadeh & Ranjbar Noei, Robotica 2014, section 5",
        "config": config.to_json(),
        "software": _software(),
        "open_choices": list(OPEN_CHOICES),
        "experiments": records,
    }
    (config.out / "results.json").write_text(json.dumps(results, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    (config.out / "REPORT.md").write_text(render_report(results), encoding="utf-8")
    return results


def files_written(results: dict[str, Any]) -> list[str]:
    """Every file a run wrote, relative to its output directory: results.json, REPORT.md, the
    figures and the ``--store-outputs`` archives, in that order."""
    files = ["results.json", "REPORT.md"]
    for record in results["experiments"]:
        if record.get("figure"):
            files.append(record["figure"])
    for record in results["experiments"]:
        if record["numbers"].get("outputs_file"):
            files.append(record["numbers"]["outputs_file"])
    return files


def _save_figure(figure: Any, experiment: Experiment, preset: str | None, config: ReproduceConfig) -> str | None:
    if figure is None:
        return None
    relative = Path("figures") / (experiment.name + (f"-{preset}" if preset else "") + ".png")
    figure.savefig(config.out / relative, dpi=120)
    load_pyplot().close(figure)
    return relative.as_posix()


__all__ = ["files_written", "run"]
