"""The reproduction's and the sweep's figures are readable (issue 18): no log axis over a narrow
range, no curve hidden under another without a note, no label on other labels, no legend on the
command, dot colours explained."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from poilc_rs import SweepResult
from poilc_rs.cli import main
from poilc_rs.hssv import experiments, robustness
from poilc_rs.hssv.figures import choose_scale, error_axes, load_pyplot, output_axes


@pytest.fixture
def figure():
    pyplot = load_pyplot()
    fig = pyplot.figure()
    yield fig
    pyplot.close(fig)


def _history(values):
    return SimpleNamespace(error_norm=np.asarray(values, dtype=float))


def _boxes_overlap(a, b) -> bool:
    return bool(a.overlaps(b)) and a.width > 0 and b.width > 0


def test_a_narrow_range_gets_a_linear_axis_with_plain_ticks(figure):
    # Fig. 4(a) of the physical preset: ||E_j|| from 17.4 to 16.9, drawn on a log axis as
    # 1.69x10^1 ... 1.74x10^1 before issue 18.
    axes = error_axes(figure, 111, {"adaptive": _history(np.linspace(17.4, 16.9, 301))}, "narrow")
    assert axes.get_yscale() == "linear"
    figure.canvas.draw()
    labels = [t.get_text() for t in axes.get_yticklabels() if t.get_text()]
    assert labels and not any("10^" in t or "times" in t or "e+" in t for t in labels), labels


def test_a_wide_range_stays_logarithmic(figure):
    axes = error_axes(figure, 111, {"noilc": _history(np.geomspace(17.0, 1e-13, 301))}, "wide")
    assert axes.get_yscale() == "log"
    assert choose_scale(figure.add_subplot(212), "x", [0.03, 0.17]) is False  # the trade-off's x


def test_a_curve_lying_under_another_is_named_in_the_legend_and_styled_apart(figure):
    # The extension figure: the limited gradient run equals the unlimited one (the limit never
    # binds); five curves in the legend, four visible before issue 18.
    same = np.geomspace(17.0, 12.0, 301)
    axes = error_axes(
        figure,
        111,
        {"gradient": _history(same), "gradient, limited": _history(same.copy()), "NOILC": _history(same / 10)},
        "overlap",
    )
    lines = axes.get_lines()
    labels = [line.get_label() for line in lines]
    assert labels[1] == "gradient, limited (same as gradient)"
    assert len({(str(line.get_linestyle()), str(line.get_marker())) for line in lines}) == 3


def test_the_legend_of_the_noisy_output_panel_leaves_the_command_free(figure):
    times = np.arange(1, 5001) * 1e-3
    command = 0.2 * (1 + np.sin(2 * np.pi * times / 5 - np.pi / 2))
    noisy = np.random.default_rng(0).normal(0.0, np.sqrt(0.005), times.size)
    axes = output_axes(
        figure, 111, times, command, {"measured": noisy, "noise-free": 0 * times}, "Fig. 8(b)", noisy="measured"
    )
    figure.canvas.draw()
    legend = axes.get_legend().get_window_extent()
    points = axes.transData.transform(np.column_stack([times, command]))
    inside = (points[:, 0] >= legend.x0) & (points[:, 0] <= legend.x1)
    inside &= (points[:, 1] >= legend.y0) & (points[:, 1] <= legend.y1)
    assert not inside.any()
    (reference,) = [line for line in axes.get_lines() if line.get_label().startswith("q_com")]
    (measured,) = [line for line in axes.get_lines() if line.get_label() == "measured"]
    assert reference.get_zorder() > measured.get_zorder()  # the command is drawn over the noise


@pytest.fixture(scope="module")
def small_config(tmp_path_factory):
    return experiments.ReproduceConfig(out=tmp_path_factory.mktemp("figures"), horizon=300, trials=3)


def test_fig5_axis_label_clears_its_tick_labels(small_config):
    outcome = experiments.case1_perfect_model("physical", small_config)
    fig = outcome["figure"]
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        axes3d = fig.axes[2]
        label = axes3d.zaxis.label.get_window_extent(renderer)
        ticks = [t.get_window_extent(renderer) for t in axes3d.zaxis.get_ticklabels() if t.get_text()]
        assert ticks and not any(_boxes_overlap(label, box) for box in ticks)
    finally:
        load_pyplot().close(fig)


def test_model_facts_show_the_impulse_and_the_step_response(small_config):
    fig = experiments.model_facts("physical", small_config)["figure"]
    try:
        titles = [axes.get_title() for axes in fig.axes]
        assert len(titles) == 2 and titles[0].startswith("Impulse") and titles[1].startswith("Step")
        step = fig.axes[1].get_lines()[0].get_ydata()
        impulse = fig.axes[0].get_lines()[0].get_ydata()
        np.testing.assert_allclose(step, np.cumsum(impulse))
    finally:
        load_pyplot().close(fig)
    experiments.clear_caches()


def test_sweep_figure_colour_bar_label_clears_the_next_panel_and_dots_are_explained(tmp_path):
    out = tmp_path / "sweep"
    argv = ["sweep", "--out", str(out), "--horizon", "200", "--trials", "8", "--sample", "grid", "--count", "2"]
    assert main([*argv, "--no-progress", "--format", "npz", "--no-figures"]) == 0
    table = SweepResult.load(out / "sweep.npz")
    fig = robustness.sweep_figure(table, ["adaptive", "noilc"], (0.21, 0.13, 0.11))
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        grid = [axes for axes in fig.axes if axes.get_label() != "<colorbar>"]
        for row in range(2):
            middle, right = grid[3 * row + 1], grid[3 * row + 2]
            colour_bar = middle.collections[0].colorbar.ax
            label = colour_bar.yaxis.label.get_window_extent(renderer)
            assert not _boxes_overlap(label, right.get_tightbbox(renderer))
            legend = [t.get_text() for t in right.get_legend().get_texts()]
            assert any(t.endswith("reach tol") or t == "reached tol" for t in legend), legend
    finally:
        load_pyplot().close(fig)
