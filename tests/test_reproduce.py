"""``poilc-rs reproduce``: option checking, a tiny run, and REPORT.md printing results.json."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from helpers.hssv import assert_matches_printed, dense_lifted
from poilc_rs import hssv
from poilc_rs.cli import main
from poilc_rs.hssv import criteria, experiments
from poilc_rs.hssv.report import FIRST_SCREEN_LINES, VERDICTS, short_value
from poilc_rs.laws import NormOptimalILC


def run_cli(capsys, *argv):
    """(exit code, stderr) of ``poilc-rs`` run in-process."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


# --- bad options -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, option, words",
    [
        (["--trials", "0"], "--trials", "positive integer"),
        (["--trials", "-3"], "--trials", "positive integer"),
        (["--trials", "many"], "--trials", "positive integer"),
        (["--horizon", "0"], "--horizon", "positive integer"),
        (["--horizon", "2.5"], "--horizon", "positive integer"),
        (["--preset", "nonphysical"], "--preset", "invalid choice"),
        (["--seed", "-1"], "--seed", "non-negative integer"),
        (["--box-samples", "-1"], "--box-samples", "non-negative integer"),
    ],
)
def test_bad_options_exit_2_naming_the_option(capsys, tmp_path, argv, option, words):
    code, err = run_cli(capsys, "reproduce", "--out", str(tmp_path), *argv)
    assert code == 2
    assert f"argument {option}:" in err and words in err
    assert not (tmp_path / "results.json").exists()


def test_unwritable_out_dir_exits_2_naming_the_option(capsys, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    code, err = run_cli(capsys, "reproduce", "--out", str(blocker / "sub"))
    assert code == 2 and "argument --out:" in err and "cannot write" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write to a read-only directory")
def test_read_only_out_dir_exits_2(capsys, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code, err = run_cli(capsys, "reproduce", "--out", str(locked))
    finally:
        locked.chmod(0o700)
    assert code == 2 and "argument --out:" in err


def test_missing_subcommand_exits_2(capsys):
    code, err = run_cli(capsys)
    assert code == 2 and "COMMAND" in err


def test_python_dash_m_runs_the_same_parser(tmp_path):
    completed = subprocess.run(
        [sys.executable, "-m", "poilc_rs", "reproduce", "--out", str(tmp_path), "--horizon", "-5"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert completed.returncode == 2
    assert "argument --horizon: must be a positive integer, got -5" in completed.stderr


def test_missing_matplotlib_names_the_plot_extra(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # makes `import matplotlib` fail
    code, err = run_cli(capsys, "reproduce", "--out", str(tmp_path), "--horizon", "20", "--trials", "1")
    assert code == 1 and "pip install poilc_rs[plot]" in err
    assert not (tmp_path / "results.json").exists()


# --- a tiny run ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One tiny reproduction shared by the tests that read it (each run costs seconds)."""
    out = tmp_path_factory.mktemp("reproduction")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["reproduce", "--out", str(out), "--horizon", "300", "--trials", "2"])
    assert code == 0, err.getvalue()
    return out, json.loads((out / "results.json").read_text()), (out / "REPORT.md").read_text()


def test_tiny_run_writes_results_report_and_figures(tiny_run):
    out, results, report = tiny_run
    assert results["config"]["horizon"] == 300 and results["config"]["trials"] == 2
    assert results["config"]["presets"] == list(hssv.PRESETS)
    by_key = {(r["name"], r["preset"]) for r in results["experiments"]}
    assert ("fig2_command", None) in by_key
    assert {("model_facts", p) for p in hssv.PRESETS} <= by_key
    for record in results["experiments"]:
        if record["status"] == "done":
            assert record["figure"] and (out / record["figure"]).stat().st_size > 0
            assert f"({record['figure']})" in report
    assert report.startswith("# poilc_rs")


def test_tiny_run_covers_every_experiment_with_numbers_claims_and_figures(tiny_run):
    out, results, _ = tiny_run
    ran = {(r["name"], r["preset"]): r for r in results["experiments"]}
    for experiment in experiments.EXPERIMENTS:
        for preset in hssv.PRESETS if experiment.per_preset else (None,):
            record = ran[(experiment.name, preset)]
            assert record["status"] == "done", (experiment.name, preset, record.get("reason"))
            assert record["numbers"] and record["claims"], experiment.name
            assert (out / record["figure"]).stat().st_size > 0
            for row in record["claims"]:
                assert set(row) == {
                    "claim",
                    "source",
                    "measured",
                    "held",
                    "open_choice",
                    "label",
                    "number",
                    "decided_by",
                }
                assert row["held"] in (True, False, None)


def test_tiny_run_law_numbers_are_consistent(tiny_run):
    _, results, _ = tiny_run
    numbers = {(r["name"], r["preset"]): r["numbers"] for r in results["experiments"]}
    claims = {(r["name"], r["preset"]): r["claims"] for r in results["experiments"]}
    for preset in hssv.PRESETS:
        case1 = numbers[("fig4_fig5_case1", preset)]
        assert case1["updates"] == 2 and case1["theorem_violations"] <= 2 and case1["lemma_violations"] <= 2
        assert case1["final_ratio"] == pytest.approx(case1["final_error_norm"] / case1["initial_error_norm"])
        assert case1["beta_max_abs"] <= case1["beta_cap_lambda_max"] + case1["beta_cap_lambda_min"]
        fig3 = numbers[("fig3_owens_feng_vs_adaptive", preset)]
        assert fig3["adaptive_final_error_norm"] == case1["final_error_norm"]  # the same run
        for eq in ("fig6_case2_eq66", "fig7_fig9_case2_eq67"):
            case2 = numbers[(eq, preset)]
            assert case2["mu_continuous_min"] <= case2["mu_default"] <= case2["mu_continuous_max"]
            assert case2["vertices_final_error_min"] <= case2["final_error_norm"] <= case2["vertices_final_error_max"]
            assert case2["nominal_final_error_norm"] == case1["final_error_norm"]
        ext = numbers[("ext_gradient_noilc_limits", preset)]
        for case in ("case1", "case2_eq66", "case2_eq67", "case3"):
            for law in ("gradient_limited", "noilc_limited"):
                assert ext[f"{case}_{law}_max_abs_input"] <= ext["u_max"] * (1 + 1e-12)
        for case in experiments.EXACT_LIMIT_CASES:
            assert ext[f"{case}_noilc_constrained_stop_reason"] == "trials"
            assert ext[f"{case}_noilc_constrained_max_abs_input"] <= ext["u_max"] + experiments.EXACT_LIMIT_TOLERANCE
        assert ext["exact_limit_trials"] == min(2, experiments.EXACT_LIMIT_TRIALS)
        ext_claims = {c["label"]: c["held"] for c in claims[("ext_gradient_noilc_limits", preset)]}
        assert ext_claims["the exact constrained law respects the deflection limit"] is True
        assert ext_claims["the exact limit beats clipping"] == all(
            ext[f"{case}_noilc_constrained_final_ratio"] < ext[f"{case}_noilc_limited_ratio_at_exact_trials"]
            for case in experiments.EXACT_LIMIT_CASES
        )
        for fraction in experiments.INPUT_LIMIT_FRACTIONS:
            assert ext[f"tradeoff_exact_umax={fraction:g}peak_stop_reason"] == "trials"
            limit = fraction * ext["noilc_peak_abs_input_nominal"]
            assert (
                ext[f"tradeoff_exact_umax={fraction:g}peak_max_abs_input"] <= limit + experiments.EXACT_LIMIT_TOLERANCE
            )
        assert ext["u_max"] == pytest.approx(
            experiments.DEFLECTION_LIMIT_FRACTION * ext["noilc_peak_abs_input_nominal"]
        )
    # The paper-consistent G + G^T is indefinite even at N = 300.
    assert numbers[("fig3_owens_feng_vs_adaptive", "paper-consistent")]["definiteness"] == "indefinite"


def _report_sections(report: str) -> dict[str, str]:
    pieces = re.split(r"<!-- experiment: (\S+) -->\n", report)
    return {pieces[i]: pieces[i + 1] for i in range(1, len(pieces), 2)}


def _table_rows(text: str) -> list[list[str]]:
    """The body rows of the Markdown tables in ``text``, cells unescaped."""
    rows = []
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("|---"):
            cells = re.split(r"(?<!\\)\|", line.strip()[1:-1])
            rows.append([cell.strip().replace("\\|", "|") for cell in cells])
    return rows


def test_report_sections_table_the_chosen_quantities_of_results_json(tiny_run):
    _, results, report = tiny_run
    sections = _report_sections(report)
    names = list(dict.fromkeys(r["name"] for r in results["experiments"]))
    assert list(sections) == names
    for name in names:
        records = [r for r in results["experiments"] if r["name"] == name]
        section = sections[name]
        assert section.startswith(f"## {records[0]['title']}\n\n{records[0]['setup']}\n")
        for record in records:
            assert f"({record['figure']})" in section
        rows = _table_rows(section.split("## Choices the paper leaves open")[0])
        header, body = rows[0], rows[1:]
        assert header == ["quantity"] + [r["preset"] or "value" for r in records]
        assert [row[0] for row in body] == [label for label, _ in records[0]["quantities"]]
        for row, (_, key) in zip(body, records[0]["quantities"], strict=True):
            for cell, record in zip(row[1:], records, strict=True):
                assert key in record["numbers"], (name, key)  # a typo would print n/a silently
                assert cell == short_value(record["numbers"][key]), (name, key)
                if isinstance(record["numbers"][key], float):
                    assert float(cell) == pytest.approx(record["numbers"][key], rel=5e-4), key


def _numbers_in(value) -> list[float]:
    """Every number in a results.json value, also those written inside its strings."""
    if isinstance(value, dict):
        return [x for v in value.values() for x in _numbers_in(v)] + [x for k in value for x in _numbers_in(k)]
    if isinstance(value, list):
        return [x for v in value for x in _numbers_in(v)]
    if isinstance(value, bool) or value is None:
        return []
    if isinstance(value, (int, float)):
        return [float(value)]
    return [float(t) for t in _NUMBER.findall(str(value))]


_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")


def test_every_number_the_report_prints_is_in_results_json(tiny_run):
    _, results, report = tiny_run
    known = np.array(sorted(set(_numbers_in(results))))
    for token in _NUMBER.findall(report.split("## Choices the paper leaves open")[0]):
        value = float(token)
        assert np.any(np.isclose(known, value, rtol=5e-4, atol=0.0)), token


def test_report_first_screen_holds_every_verdict(tiny_run):
    _, results, report = tiny_run
    presets = results["config"]["presets"]
    first_screen = "\n".join(report.splitlines()[:FIRST_SCREEN_LINES])
    assert "<!-- experiment:" not in first_screen.split("| claim of the paper |")[0]
    table = first_screen.split("| claim of the paper |", 1)[1].split("\n\n", 1)
    assert len(table) == 2, "the verdict table must end on the first screen"
    rows = _table_rows("| claim of the paper |" + table[0])
    assert rows[0] == ["claim of the paper", "where", *presets, "decided by"]
    expected = []
    for record in results["experiments"]:
        if record["preset"] in (None, presets[0]):
            for index, row in enumerate(record["claims"]):
                others = (
                    [
                        next(r for r in results["experiments"] if r["name"] == record["name"] and r["preset"] == p)[
                            "claims"
                        ][index]
                        for p in presets
                    ]
                    if record["preset"] is not None
                    else [row] + [None] * (len(presets) - 1)
                )
                cells = [
                    "same" if other is None else f"{VERDICTS[other['held']]}: {other['number']}" for other in others
                ]
                expected.append([row["label"], row["source"], *cells])
    assert [row[:-1] for row in rows[1:]] == expected
    assert all(row[-1] for row in rows[1:])  # every verdict says what decided it


def test_report_is_short_and_plain(tiny_run):
    _, _results, report = tiny_run
    # The report before issue 18 was 75 KB at the paper's settings and dumped every key; the
    # tiny run has the same structure (the numbers only differ in their digits): what it held
    # then is held to a quarter of that. The tracking study's section came later (issue 17, one
    # row a design) and has a budget of its own: 1000 bytes of setup, figures and the design's
    # own rows, and 100 a compared design.
    sections = re.split(r"\n(?=## )", report)
    tracking = [s for s in sections if s.startswith("## Extension: what tracking is achievable")]
    assert len(tracking) == 1
    assert len(tracking[0].encode()) <= 1000 + 100 * len(experiments.TRACKING_LABELS)
    assert len(report.encode()) - len(tracking[0].encode()) <= 75155 // 4
    text = re.sub(r"\]\([^)]*\)|<!--.*?-->", "", report)  # figure paths and section markers hold names
    assert not re.findall(r"\b[a-z0-9]+_[a-z0-9]+_[a-z0-9_]+\b", text), "snake_case keys leak into the report"
    for fragment in ("config.", "index 26", "= horizon", "the notes'", "WEIGHT_SWEEP", "DEFLECTION_LIMIT"):
        assert fragment not in report, fragment
    assert "rounding floor" in report.split("| claim of the paper |")[0]  # "monotone" is defined first


def test_monotone_is_judged_above_the_rounding_floor():
    horizon = 5000
    floor = criteria.rounding_floor([17.0], horizon)
    assert floor == pytest.approx(horizon * np.finfo(float).eps * 17.0)
    # NOILC on the physical preset reaches ||E_j|| ~ 1e-13 and wobbles there (issue 18): no rise.
    wobble = [17.0, 1.0, 1e-3, 1.3e-13, 1.5e-13, 1.1e-13, 1.2e-13]
    assert criteria.rises_above_floor(wobble, horizon) == 0
    assert criteria.rises_above_floor([17.0, 1.0, 1.5, 0.5], horizon) == 1


def test_the_converged_noilc_run_counts_as_monotone(tmp_path):
    """At N = 2000 NOILC on the physical preset converges to the rounding floor within the run and
    its ||E_j|| then wobbles: the TrialHistory is not strictly monotone, the report's verdict is."""
    config = experiments.ReproduceConfig(out=tmp_path, horizon=2000, trials=300, figures=False)
    history = experiments._run("physical", config, NormOptimalILC(w=1.0))
    summary = experiments._summary(history)
    experiments.clear_caches()
    assert summary["final_ratio"] < 1e-12
    assert not summary["strictly_monotone"] and not history.monotone
    assert summary["monotone"] and summary["rises_above_floor"] == 0


def test_tiny_run_model_facts_are_the_model_figures(tiny_run):
    _, results, _ = tiny_run
    facts = {r["preset"]: r["numbers"] for r in results["experiments"] if r["name"] == "model_facts"}
    assert_matches_printed(facts["physical"]["leading_markov_parameter"], "0.603381", "g_1 physical")
    assert_matches_printed(facts["paper-consistent"]["leading_markov_parameter"], "0.603051", "g_1 paper-consistent")
    assert_matches_printed(facts["physical"]["zero_q_over_delta_c"], "-1.3925", "zero physical")
    assert_matches_printed(facts["paper-consistent"]["zero_q_over_delta_c"], "1.3925", "zero paper-consistent")
    for preset in hssv.PRESETS:
        assert facts[preset]["relative_degree"] == 1
        assert facts[preset]["continuous_stable"] and facts[preset]["discrete_spectral_radius"] < 1
    assert facts["physical"]["minimum_phase"] and not facts["paper-consistent"]["minimum_phase"]
    # N = 300 is enough to see the sign of G + G^T (the notes' ranges are for N = 5000).
    assert facts["physical"]["sign_definiteness"] == "positive definite"
    assert facts["paper-consistent"]["sign_definiteness"] == "indefinite"


def test_tiny_run_command_facts(tiny_run):
    _, results, _ = tiny_run
    (record,) = [r for r in results["experiments"] if r["name"] == "fig2_command"]
    numbers = record["numbers"]
    assert numbers["first_time_s"] == pytest.approx(0.001) and numbers["last_time_s"] == pytest.approx(0.3)
    assert numbers["peak_rad_per_s"] == pytest.approx(float(hssv.pitch_rate_command(0.3)))
    # N = 300 covers 0.3 s, not the paper's 5 s: the Fig. 2 claim does not hold on this grid.
    assert record["claims"][0]["held"] is False and record["claims"][1]["held"] is None


def test_single_preset_and_no_figures(capsys, tmp_path):
    code, err = run_cli(
        capsys,
        "reproduce",
        "--out",
        str(tmp_path),
        "--preset",
        "physical",
        "--horizon",
        "50",
        "--trials",
        "1",
        "--no-figures",
    )
    assert code == 0, err
    results = json.loads((tmp_path / "results.json").read_text())
    assert {r["preset"] for r in results["experiments"]} == {None, "physical"}
    assert all(r["figure"] is None for r in results["experiments"])
    assert not (tmp_path / "figures").exists()


def test_full_horizon_command_peaks_at_half_period(tmp_path):
    config = experiments.ReproduceConfig(out=tmp_path, figures=False)
    numbers = experiments.command_figure(None, config)["numbers"]
    assert numbers["peak_time_s"] == pytest.approx(2.5) and numbers["peak_rad_per_s"] == pytest.approx(0.4)
    assert numbers["last_time_s"] == pytest.approx(5.0) and numbers["samples_after_T"] == 0


def test_report_lists_the_open_choices_of_results_json(tiny_run):
    _, results, report = tiny_run
    assert results["open_choices"] == criteria.OPEN_CHOICES
    for text in results["open_choices"]:
        assert f"- {text}" in report
    for name in ("f0", "f_sign", "psi", "which F enters"):
        assert any(name in text for text in results["open_choices"]), name


def test_store_outputs_saves_every_trial_of_case1(capsys, tmp_path):
    code, err = run_cli(
        capsys,
        "reproduce",
        "--out",
        str(tmp_path),
        "--preset",
        "physical",
        "--horizon",
        "40",
        "--trials",
        "3",
        "--no-figures",
        "--store-outputs",
    )
    assert code == 0, err
    with np.load(tmp_path / "outputs" / "case1-physical.npz") as data:
        assert data["outputs"].shape == (4, 40) and data["times"].shape == (40,)
    results = json.loads((tmp_path / "results.json").read_text())
    (case1,) = [r for r in results["experiments"] if r["name"] == "fig4_fig5_case1"]
    assert case1["numbers"]["outputs_file"] == "outputs/case1-physical.npz"


def test_model_facts_use_the_spectral_bounds(tmp_path):
    config = experiments.ReproduceConfig(out=tmp_path, horizon=60, trials=2, figures=False)
    facts = experiments.model_facts("paper-consistent", config)["numbers"]
    assert facts["spectral_method"].startswith("poilc_rs.spectral_bounds")
    G = dense_lifted(hssv.model("paper-consistent").markov_parameters(60))
    eig = np.linalg.eigvalsh(G + G.T)
    assert facts["lambda_min"] == pytest.approx(eig[0], rel=1e-9) and facts["lambda_max"] == pytest.approx(
        eig[-1], rel=1e-9
    )
    assert facts["s2"] == pytest.approx(np.linalg.norm(G, 2) ** 2, rel=1e-9)
    assert facts["lambda_min_lower"] <= facts["lambda_min"] <= facts["lambda_min_upper"]


def test_mu_is_zero_for_the_nominal_plant_and_matches_the_definition(tmp_path):
    config = experiments.ReproduceConfig(out=tmp_path, horizon=80, trials=1, figures=False)
    nominal = hssv.model("physical")
    assert experiments._mu(nominal, nominal, 80) == pytest.approx(0.0, abs=1e-20)
    perturbed = experiments._perturbed_plant("physical", config, (0.21, 0.13, 0.11), "continuous")
    g, g2 = nominal.markov_parameters(80), perturbed.markov_parameters(80)
    G, G2 = dense_lifted(g), dense_lifted(g2)
    P = (G2 - G) @ np.linalg.inv(G)  # eq. 53: Delta G = P G
    assert experiments._mu(nominal, perturbed, 80) == pytest.approx(np.linalg.norm(P, 2) ** 2, rel=1e-6)


def test_console_script_points_at_main():
    from importlib.metadata import entry_points

    (script,) = [e for e in entry_points(group="console_scripts") if e.name == "poilc-rs"]
    assert script.value == "poilc_rs.cli:main"


def _listed_files(err: str) -> set[str]:
    return {line.strip() for line in err.splitlines() if line.startswith("  ")}


def _files_in(directory) -> set[str]:
    return {str(path) for path in directory.rglob("*") if path.is_file()}


def test_reproduce_lists_every_file_it_wrote(capsys, tmp_path):
    # Before issue 18 it named results.json and REPORT.md only, not the figures or outputs.
    argv = ["--preset", "physical", "--horizon", "40", "--trials", "1", "--store-outputs", "--no-progress"]
    code, err = run_cli(capsys, "reproduce", "--out", str(tmp_path), *argv)
    assert code == 0, err
    assert _listed_files(err) == _files_in(tmp_path)
    assert f"wrote {len(_files_in(tmp_path))} files to {tmp_path}:" in err


def test_sweep_lists_every_file_it_wrote(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    argv = ["--horizon", "60", "--trials", "2", "--sample", "vertices", "--no-progress", "--format", "npz"]
    code, err = run_cli(capsys, "sweep", "--out", str(tmp_path), *argv)
    assert code == 0, err
    assert (
        _listed_files(err)
        == _files_in(tmp_path)
        == {str(tmp_path / n) for n in ("sweep.npz", "summary.json", "sweep.png")}
    )


@pytest.mark.parametrize("command", [[], ["reproduce"], ["sweep"]])
def test_help_is_plain_text(capsys, command):
    with pytest.raises(SystemExit):
        main([*command, "--help"])
    text = capsys.readouterr().out
    assert "usage: poilc-rs" in text
    for markup in ("``", ":func:", ":class:", ":mod:", ":data:", ".. "):
        assert markup not in text, markup
