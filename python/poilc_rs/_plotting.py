"""Plotting helpers shared by :meth:`TrialHistory.plot` and the figures of :mod:`poilc_rs.hssv`
(matplotlib is imported only when they are called)."""

from __future__ import annotations

from typing import Any

import numpy as np

#: A logarithmic axis only when the data span more than this factor; over a narrower range a
#: log axis labels its ticks 1.69×10¹, 1.70×10¹, … and hides the change, so the axis is linear.
LOG_SPAN_MIN: float = 10.0


def choose_scale(axes: Any, axis: str, values: Any) -> bool:
    """A log ``axis`` ("x" or "y") when the positive finite ``values`` span more than
    :data:`LOG_SPAN_MIN`, else a linear one with plain tick labels; returns whether it is log."""
    from matplotlib.ticker import ScalarFormatter

    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v) & (v > 0)]
    log = bool(v.size) and float(v.max()) > LOG_SPAN_MIN * float(v.min())
    (axes.set_yscale if axis == "y" else axes.set_xscale)("log" if log else "linear")
    if not log:
        formatter = ScalarFormatter(useOffset=False)
        formatter.set_scientific(False)
        (axes.yaxis if axis == "y" else axes.xaxis).set_major_formatter(formatter)
    return log


__all__ = ["LOG_SPAN_MIN", "choose_scale"]
