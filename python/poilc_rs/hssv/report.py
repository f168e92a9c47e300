"""results.json and REPORT.md: the records of the experiments as JSON, and the Markdown report
rendered from them (every number REPORT.md prints comes from results.json).

REPORT.md is for a control engineer's five minutes: its first screen is one table, each claim of
the paper against each preset (held or not, the number that decided it, the choice or criterion
that decided it); then one short section per experiment with its figures and the few quantities
that matter. Everything else (every number of every run, the quoted claims with the full
measurement, the experiments' descriptions, the series) stays in results.json.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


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


def json_ready(value: Any) -> Any:
    """``value`` with NumPy scalars as Python ones and non-finite floats as None (JSON null)."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def short_value(value: Any) -> str:
    """A number as REPORT.md prints it (4 significant digits; results.json keeps every digit)."""
    if value is None:
        return "n/a"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.4g}"
    return format_value(value)


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


#: The verdict words of REPORT.md, by a claim's ``held``.
VERDICTS: dict[bool | None, str] = {True: "held", False: "**did not hold**", None: "not testable"}

#: How many lines REPORT.md's first screen (title, settings, the verdict table) may take.
FIRST_SCREEN_LINES: int = 45


def _verdict_rows(results: dict[str, Any]) -> list[tuple[str, dict[str | None, dict[str, Any]]]]:
    """One row per claim of the paper: (experiment name, {preset: the claim's record})."""
    rows: dict[tuple[str, int], dict[str | None, dict[str, Any]]] = {}
    for record in results["experiments"]:
        for index, row in enumerate(record["claims"]):
            rows.setdefault((record["name"], index), {})[record["preset"]] = row
    return [(name, by_preset) for (name, _), by_preset in rows.items()]


def _verdict_cell(row: dict[str, Any] | None) -> str:
    if row is None:
        return ""
    return f"{VERDICTS[row['held']]}: {_cell(row['number'])}"


def _decided_by(by_preset: dict[str | None, dict[str, Any]]) -> str:
    texts = list(dict.fromkeys(row["decided_by"] for row in by_preset.values()))
    if len(texts) == 1:
        return _cell(texts[0])
    return "; ".join(f"{preset}: {_cell(row['decided_by'])}" for preset, row in by_preset.items())


def render_report(results: dict[str, Any]) -> str:
    """REPORT.md from a results.json dict: a first screen with every verdict, then one short
    section per experiment (figures and the quantities that matter); every number printed comes
    from results.json, which also holds everything the report leaves out."""
    config = results["config"]
    presets = list(config["presets"])
    software = ", ".join(f"{k} {v}" for k, v in results["software"].items())
    duration = config["horizon"] * config["dt"]
    lines = [
        "# poilc_rs: reproduction of the paper's section 5",
        "",
        f"{results['paper']}: the pitch-rate tracking of a supercavitating vehicle. "
        f"{config['trials']} trials of N = {config['horizon']} samples at dt = {short_value(1e3 * config['dt'])} ms "
        f"({short_value(duration)} s), noise seed {config['seed']}; {software}.",
        "The paper prints no vehicle model; two are used. *physical* is derived from the Dzielski-Kurdila "
        "constants (docs/vehicle-model.md); *paper-consistent* flips the sign of the angle-of-attack-rate "
        "forces, a hypothesis that gives the paper's non-minimum-phase zero, not physics.",
        'Errors are Euclidean norms of the pitch-rate error over the trial (rad/s); "error ratio" is the '
        "last trial's over the first's. \"Monotone\" ignores rises of the error below the rounding floor "
        "N eps ||E_0|| (eps the double-precision epsilon), where a run that has converged to zero wobbles.",
        "Every number with all its digits, the quoted claims and the open choices are in results.json.",
        "",
        "| claim of the paper | where | " + " | ".join(presets) + " | decided by |",
        "|---|---|" + "---|" * len(presets) + "---|",
    ]
    for _, by_preset in _verdict_rows(results):
        first = next(iter(by_preset.values()))
        if None in by_preset:  # model-independent: one verdict for every preset
            cells = [_verdict_cell(by_preset[None])] + ["same"] * (len(presets) - 1)
        else:
            cells = [_verdict_cell(by_preset.get(preset)) for preset in presets]
        lines.append(
            f"| {_cell(first['label'])} | {_cell(first['source'])} | "
            + " | ".join(cells)
            + f" | {_decided_by(by_preset)} |"
        )
    lines.append("")
    by_name: dict[str, list[dict[str, Any]]] = {}
    for record in results["experiments"]:
        by_name.setdefault(record["name"], []).append(record)
    for name, records in by_name.items():
        first = records[0]
        columns = [str(r["preset"]) if r["preset"] else "value" for r in records]
        lines += [f"<!-- experiment: {name} -->", f"## {first['title']}", "", first["setup"], ""]
        figures = [f"![{r['preset'] or 'figure'}]({r['figure']})" for r in records if r["figure"]]
        if figures:
            lines += [" ".join(figures), ""]
        if first["quantities"]:
            lines += ["| quantity | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
            for label, key in first["quantities"]:
                values = " | ".join(_cell(short_value(r["numbers"].get(key))) for r in records)
                lines.append(f"| {_cell(label)} | {values} |")
            lines.append("")
    lines += ["## Choices the paper leaves open", ""]
    lines += [f"- {text}" for text in results.get("open_choices", [])]
    lines.append("")
    return "\n".join(lines)


__all__ = ["FIRST_SCREEN_LINES", "VERDICTS", "format_value", "json_ready", "render_report", "short_value"]
