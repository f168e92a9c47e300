"""The drawing helpers of the reproduction's figures (matplotlib, the ``plot`` extra)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._plotting import LOG_SPAN_MIN, choose_scale

#: The error text when matplotlib is missing.
PLOT_EXTRA_HINT: str = (
    "the figures need matplotlib: install the plotting extra with `pip install poilc_rs[plot]` (or pass --no-figures)"
)


def new_figure(enabled: bool, *args: Any, **kwargs: Any) -> Any:
    """A matplotlib figure, or None when figures are off. Raises ImportError naming the extra."""
    if not enabled:
        return None
    pyplot = load_pyplot()
    return pyplot.figure(*args, **kwargs)


#: The resolution of the reproduction's PNG figures, dots per inch.
FIGURE_DPI: int = 120


def render_figure(payload: bytes, path: str) -> None:
    """Draws a pickled figure to ``path`` at :data:`FIGURE_DPI` (the reproduction's drawing
    process runs this)."""
    import pickle

    load_pyplot()
    figure = pickle.loads(payload)
    figure.savefig(path, dpi=FIGURE_DPI)


def load_pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend; ImportError naming the plot extra without it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as pyplot
    except ImportError as exc:
        raise ImportError(PLOT_EXTRA_HINT) from exc
    return pyplot


#: Curves closer than this (relative) are said to lie on each other in the legend.
SAME_CURVE_RTOL: float = 1e-3

#: Line styles and markers cycled over the curves of one panel, so that curves lying on top of
#: each other stay distinguishable.
STYLES: tuple[tuple[Any, str | None], ...] = (
    ("-", None),
    ("--", "o"),
    ("-.", "s"),
    (":", "^"),
    ((0, (5, 1, 1, 1)), "v"),
    ((0, (1, 1)), "D"),
)


def styled_curves(axes: Any, curves: dict[str, Any], x: Any = None, **kwargs: Any) -> None:
    """Plot ``curves`` (label -> y) with distinct styles; a curve that lies on an earlier one
    (equal, or within :data:`SAME_CURVE_RTOL`) says so in its label."""
    seen: dict[str, np.ndarray] = {}
    for index, (label, y) in enumerate(curves.items()):
        y = np.asarray(y, dtype=float)
        note = ""
        for name, other in seen.items():
            if other.shape == y.shape and np.array_equal(other, y):
                note = f" (same as {name})"
                break
            if other.shape == y.shape and np.allclose(other, y, rtol=SAME_CURVE_RTOL, atol=0.0):
                note = f" (within {100 * SAME_CURVE_RTOL:g} % of {name})"
                break
        seen[label] = y
        linestyle, marker = STYLES[index % len(STYLES)]
        xs = np.arange(y.size) if x is None else x
        axes.plot(
            xs,
            y,
            linestyle=linestyle,
            marker=marker,
            markevery=max(1, y.size // 8) if marker else None,
            markersize=4,
            label=label + note,
            **kwargs,
        )


def error_axes(figure: Any, position: Any, curves: dict[str, Any], title: str) -> Any:
    """||E_j|| per trial of each run in ``curves`` (label -> TrialHistory)."""
    axes = figure.add_subplot(position)
    norms = {label: np.asarray(history.error_norm, dtype=float) for label, history in curves.items()}
    values = np.concatenate(list(norms.values()))
    if choose_scale(axes, "y", values):
        norms = {label: np.maximum(e, 1e-300) for label, e in norms.items()}
    styled_curves(axes, norms)
    axes.set_xlabel("trial j")
    axes.set_ylabel("error norm ||E_j|| (rad/s)")
    axes.set_title(title)
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=7)
    return axes


def output_axes(
    figure: Any,
    position: Any,
    times: np.ndarray,
    reference_signal: np.ndarray,
    outputs: dict[str, np.ndarray],
    title: str,
    noisy: str | None = None,
) -> Any:
    """The pitch rate of the ``outputs`` against q_com; the ``noisy`` one is drawn faint and
    below the others, the legend above the curves."""
    axes = figure.add_subplot(position)
    if noisy is not None:
        axes.plot(times, outputs[noisy], color="0.6", lw=0.4, alpha=0.6, label=noisy, zorder=1)
    styled_curves(axes, {k: v for k, v in outputs.items() if k != noisy}, times, lw=1, zorder=2)
    axes.plot(times, reference_signal, "k--", lw=1.5, label="q_com (eq. 63)", zorder=3)
    low, high = axes.get_ylim()
    axes.set_ylim(low, high + 0.35 * (high - low))  # room for the legend above the curves
    axes.set_xlabel("t (s)")
    axes.set_ylabel("pitch rate (rad/s)")
    axes.set_title(title)
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=7, loc="upper center", ncol=2, framealpha=0.9)
    return axes


__all__ = [
    "FIGURE_DPI",
    "LOG_SPAN_MIN",
    "PLOT_EXTRA_HINT",
    "SAME_CURVE_RTOL",
    "STYLES",
    "choose_scale",
    "error_axes",
    "load_pyplot",
    "new_figure",
    "output_axes",
    "render_figure",
    "styled_curves",
]
