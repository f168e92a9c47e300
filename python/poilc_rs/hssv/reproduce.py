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
import multiprocessing
import pickle
import platform
from collections.abc import Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np

from .criteria import OPEN_CHOICES
from .experiments import EXPERIMENTS, Experiment, ReproduceConfig, clear_caches
from .figures import load_pyplot, render_figure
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
    # The figures are drawn (rasterised, ~1 s of CPU each) by a process of their own while the
    # next experiments compute: matplotlib is not thread-safe, a pickled figure is ~0.04 s.
    painter = (
        ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"), initializer=load_pyplot)
        if config.figures
        else nullcontext(None)
    )
    with painter as pool:
        pending: list[Future[None]] = []
        for experiment, preset in bar:
            bar.set_postfix_str(f"{experiment.name}" + (f" [{preset}]" if preset else ""))
            records.append(_run_job(experiment, preset, config, pool, pending))
        for drawn in pending:
            drawn.result()  # a failed drawing raises here, before results.json is written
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


def _run_job(
    experiment: Experiment, preset: str | None, config: ReproduceConfig, pool: Any, pending: list[Future[None]]
) -> dict[str, Any]:
    """One experiment on one preset: its JSON-ready record; its figure is sent to ``pool``."""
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
    record["figure"] = _save_figure(outcome.get("figure"), experiment, preset, config, pool, pending)
    record["series"] = outcome.get("series", {})
    return json_ready(record)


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


def _save_figure(
    figure: Any,
    experiment: Experiment,
    preset: str | None,
    config: ReproduceConfig,
    pool: Any,
    pending: list[Future[None]],
) -> str | None:
    """Sends ``figure`` to the drawing process (closed here); returns its path in the output."""
    if figure is None:
        return None
    relative = Path("figures") / (experiment.name + (f"-{preset}" if preset else "") + ".png")
    payload = pickle.dumps(figure)
    load_pyplot().close(figure)
    pending.append(pool.submit(render_figure, payload, str(config.out / relative)))
    return relative.as_posix()


__all__ = ["files_written", "run"]
