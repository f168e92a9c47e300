"""A robustness sweep on this machine: :func:`sweep`, on all cores (rayon), or on a Dask cluster.

:func:`sweep` runs every (law, perturbed plant, noise seed) combination: the law knows the
nominal model (its constants computed once), the perturbed plant of eq. 65 (see
:mod:`poilc_rs.uncertainty`) produces the output, and each run is exactly
:func:`poilc_rs.run_trials` with ``model`` the nominal and ``plant`` the perturbed plant. The
batch runs in Rust (``rust/sweep.rs``) with the GIL released; rows come back as a columnar
:class:`~poilc_rs.sweeps.table.SweepResult` (row order: :mod:`poilc_rs.sweeps.spec`).
"""

from __future__ import annotations

from typing import Any

from .._validation import as_count
from ..spectral import DEFAULT_MAX_ITERATIONS, DEFAULT_TOL
from .dask import dask_sweep
from .progress import progress_bar
from .spec import SweepSpec, make_spec, table
from .table import SweepResult


def sweep(
    model: Any,
    reference: Any,
    laws: Any,
    perturbations: Any,
    trials: int,
    *,
    x0: Any = None,
    noise: Any = None,
    seeds: Any = (0,),
    tol: float | None = None,
    mu: bool = True,
    continuous_model: Any = None,
    bounds: Any = None,
    mu_method: str = "auto",
    mu_tol: float = DEFAULT_TOL,
    mu_max_iterations: int = DEFAULT_MAX_ITERATIONS,
    disturbance: Any = None,
    threads: int | None = None,
    chunk_size: int | None = None,
    rows: tuple[int, int] | None = None,
    progress: Any = False,
    client: Any = None,
) -> SweepResult:
    """Runs every (law, perturbation, seed) combination and returns a :class:`SweepResult`.

    * ``model``: the nominal discrete :class:`StateSpace` (what every law knows; its horizon
      N = len(reference)). ``reference``: r, or a command with a run-in from
      :func:`poilc_rs.with_run_in` (every run over s + N samples, the laws' error weights 0 over
      the run-in, the table's error norms over the command). ``laws``: one law or a sequence
      (``poilc_rs.laws``).
    * ``perturbations``: :class:`~poilc_rs.uncertainty.Perturbations` (from
      :func:`~poilc_rs.grid`, :func:`~poilc_rs.box_vertices`, :func:`~poilc_rs.random_box`) or a (P, 3) array of (δ_a, δ_b, δ_c) in the discrete domain.
      Continuous-domain perturbations need ``continuous_model``: the continuous-time (A, B, C, D)
      (a tuple or an object with those attributes) whose ZOH at ``model.dt`` is ``model``
      (checked to 1e-10).
    * ``x0``, ``noise``, ``tol``, ``disturbance`` (a repeating output disturbance of length N,
      added to every perturbed plant's output): as in :func:`poilc_rs.run_trials` (``tol`` absolute: a run
      stops at ‖E_j‖ ≤ tol; ``trials_to_tol`` is the first such j). ``seeds``: the noise seeds
      (more than one needs :class:`GaussianNoise`).
    * ``mu``: compute μ = ‖ΔG G⁻¹‖² (eq. 55) once per perturbation (``mu_method``, ``mu_tol``,
      ``mu_max_iterations`` as in :func:`poilc_rs.uncertainty_measure`). It costs a few runs
      at long horizons (23–36 ms at N = 5000 for the HSSV box); ``mu=False`` skips it.
    * ``bounds``: the nominal (S², λ_max, λ_min) for adaptive laws (computed once when omitted).
    * ``threads``: worker threads (None: rayon's default, ``RAYON_NUM_THREADS`` or all cores).
      ``chunk_size``: rows per Rust call (see :meth:`~poilc_rs.sweeps.SweepSpec.chunks`); ``rows``: run only
      the row range (start, stop). ``progress``: True (or a dict of tqdm options) for a tqdm bar
      per chunk. ``client``: a ``dask.distributed.Client`` to run the chunks on its workers (see
      :func:`poilc_rs.sweeps.dask.dask_sweep`; needs the ``dask`` extra).

    Everything is validated — every perturbed plant is built and must keep the nominal order and
    relative degree — before any run; bad input raises ``TypeError``/``ValueError`` naming the
    argument.
    """
    spec = make_spec(
        model,
        reference,
        laws,
        perturbations,
        trials,
        x0=x0,
        noise=noise,
        seeds=seeds,
        tol=tol,
        mu=mu,
        continuous_model=continuous_model,
        bounds=bounds,
        mu_method=mu_method,
        mu_tol=mu_tol,
        mu_max_iterations=mu_max_iterations,
        disturbance=disturbance,
    )
    if threads is not None:
        threads = as_count(threads, "threads")
    core = spec.core()  # validates every perturbation before any run
    ranges = spec.ranges(chunk_size, rows)
    if client is not None:
        return dask_sweep(client, spec, ranges=ranges, threads=threads if threads is not None else 1, progress=progress)
    return run_locally(spec, ranges, threads, progress, core)


def run_locally(
    spec: SweepSpec,
    ranges: list[tuple[int, int]],
    threads: int | None = None,
    progress: Any = False,
    core: Any = None,
) -> SweepResult:
    """The rows of ``ranges`` (in order) on this machine's cores: one Rust call a range, the
    GIL released; ``core`` is ``spec.core()`` when already built."""
    core = spec.core() if core is None else core
    bar = progress_bar(progress, len(ranges), "sweep")
    parts = []
    try:
        for a, b in ranges:
            parts.append(table(spec, core.run(a, b, threads)))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return SweepResult.concatenate(parts) if parts else table(spec, core.run(0, 0, threads))


__all__ = ["run_locally", "sweep"]
