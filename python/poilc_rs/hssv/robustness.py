"""The robustness sweep of the vehicle (``poilc-rs sweep``): its summary and its figure.

Success of a run: ‖E_j‖ ≤ rtol · ‖E_0‖ of the nominal plant for some j (``trials_to_tol`` ≥ 0).
The figure shows the success rate and the final error over the (δ_a, δ_b) plane of the box of
eq. 65, and μ against Theorem 2's ¼ line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..sweeps.table import MU_COMPUTED, MU_FAILED, STOP_NAMES, SweepResult
from ..uncertainty import THEOREM2_MU_BOUND
from .figures import choose_scale, load_pyplot


def summarise(result: SweepResult, law_names: Sequence[str], elapsed: float) -> dict[str, Any]:
    """Per-law success rates, error quantiles and μ statistics."""
    out: dict[str, Any] = {
        "rows": len(result),
        "seconds": elapsed,
        "seconds_per_run": elapsed / max(len(result), 1),
        "laws": {},
    }
    for index, name in enumerate(law_names):
        mask = result.law == index
        rel = result.final_relative_error[mask]
        finite = rel[np.isfinite(rel)]
        stops = np.bincount(result.stop[mask], minlength=len(STOP_NAMES))
        out["laws"][name] = {
            "runs": int(mask.sum()),
            "success_rate": float(np.mean(result.trials_to_tol[mask] >= 0)),
            "monotone_rate": float(np.mean(result.monotone[mask])),
            "final_relative_error_quantiles": {
                q: float(np.quantile(finite, v)) for q, v in (("min", 0), ("median", 0.5), ("max", 1))
            }
            if finite.size
            else None,
            "max_abs_input_max": float(np.nanmax(result.max_abs_input[mask])) if mask.any() else None,
            "stop_reasons": {n: int(k) for n, k in zip(STOP_NAMES, stops, strict=False) if k},
        }
    mu = result.mu[result.mu_status == MU_COMPUTED]
    out["mu"] = (
        None
        if mu.size == 0
        else {
            "min": float(mu.min()),
            "median": float(np.median(mu)),
            "max": float(mu.max()),
            "fraction_at_most_quarter": float(np.mean(mu <= THEOREM2_MU_BOUND)),
            "failed": int(np.count_nonzero(result.mu_status == MU_FAILED)),
        }
    )
    out["errors"] = [{"row": r, "message": m} for r, m in result.errors[:20]]
    return out


def draw(result: SweepResult, law_names: Sequence[str], bounds: Sequence[float], path: Path) -> None:
    """:func:`sweep_figure` saved to ``path`` (PNG)."""
    figure = sweep_figure(result, law_names, bounds)
    figure.savefig(path, dpi=110)
    load_pyplot().close(figure)


def sweep_figure(result: SweepResult, law_names: Sequence[str], bounds: Sequence[float]) -> Any:
    """Success rate and log10 final relative error over the (δ_a, δ_b) plane, and μ against the
    ¼ line of Theorem 2 (green dots reached tol, red ones did not), one row per law."""
    plt = load_pyplot()
    rows = len(law_names)
    figure, axes = plt.subplots(rows, 3, figsize=(14, 3.8 * rows), squeeze=False, layout="constrained")
    bins = 8
    edges_a = np.linspace(-bounds[0], bounds[0], bins + 1) if bounds[0] > 0 else np.array([-1e-9, 1e-9])
    edges_b = np.linspace(-bounds[1], bounds[1], bins + 1) if bounds[1] > 0 else np.array([-1e-9, 1e-9])
    for index, name in enumerate(law_names):
        mask = result.law == index
        da, db = result.delta_a[mask], result.delta_b[mask]
        success = (result.trials_to_tol[mask] >= 0).astype(float)
        total, _, _ = np.histogram2d(da, db, bins=(edges_a, edges_b))
        hits, _, _ = np.histogram2d(da, db, bins=(edges_a, edges_b), weights=success)
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = np.where(total > 0, hits / total, np.nan)
        ax = axes[index][0]
        image = ax.pcolormesh(edges_a, edges_b, rate.T, vmin=0, vmax=1, cmap="RdYlGn")
        figure.colorbar(image, ax=ax, label="success rate")
        ax.set(xlabel="δ_a", ylabel="δ_b", title=f"{name}: success over δ_c, seeds (white: no run)")
        ax = axes[index][1]
        rel = result.final_relative_error[mask]
        with np.errstate(divide="ignore", invalid="ignore"):
            level = np.log10(np.maximum(rel, 1e-16))
        points = ax.scatter(da, db, c=level, s=12, cmap="viridis")
        figure.colorbar(points, ax=ax, label="log10 final/initial error")
        ax.set(xlabel="δ_a", ylabel="δ_b", title=f"{name}: final error")
        ax = axes[index][2]
        ok = mask & (result.mu_status == MU_COMPUTED)
        if ok.any():
            reached = result.trials_to_tol[ok] >= 0
            errors = np.maximum(result.final_relative_error[ok], 1e-16)
            for hit, colour, label in ((True, "tab:green", "reached tol"), (False, "tab:red", "did not reach tol")):
                if np.any(reached == hit):
                    ax.scatter(result.mu[ok][reached == hit], errors[reached == hit], s=12, c=colour, label=label)
            choose_scale(ax, "x", result.mu[ok])
            choose_scale(ax, "y", errors)
        else:
            ax.text(0.5, 0.5, "μ not computed", transform=ax.transAxes, ha="center")
        ax.axvline(THEOREM2_MU_BOUND, color="k", linestyle="--", label="μ = ¼ (Theorem 2)")
        ax.set(xlabel="μ = ‖ΔG G⁻¹‖² (eq. 55)", ylabel="final/initial error", title=f"{name}: μ vs final error")
        ax.legend(loc="best", fontsize="small")
    return figure


__all__ = ["draw", "summarise", "sweep_figure"]
