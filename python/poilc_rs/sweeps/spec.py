"""The description of a sweep and its split into chunks.

:class:`SweepSpec` is the validated, picklable description of a sweep (built by
:func:`make_spec` from the arguments of :func:`poilc_rs.sweep`); ``spec.chunks(chunk_size)``
gives row ranges (aligned to whole perturbations when possible, so μ is computed once per
perturbation), ``run_chunk(spec, start, stop)`` runs one range anywhere (it ships only the
perturbations it needs): what both the local path (:mod:`poilc_rs.sweeps.local`) and the Dask
path (:mod:`poilc_rs.sweeps.dask`) run.

Row order: row i = (p·L + l)·S + s for perturbation p, law l, seed s (L laws, S seeds). Every
row depends only on its own (p, l, s), so the table is the same for any thread count, any
``chunk_size`` and on Dask. The noise of a row is ``noise`` with seed ``seeds[s]`` (common random
numbers: the same realisation for every perturbation and law).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import _core
from .._plant_base import normalize_matrices
from .._run_in import RunIn
from .._validation import FloatArray, as_count, as_real, as_vector, check_tol, check_trials
from ..laws import AdaptiveWeightPOILC, check_law
from ..lifted import LiftedOperator
from ..noise import GaussianNoise, as_noise, as_seed, check_noise, core_noise
from ..plant import as_state_space
from ..spectral import DEFAULT_MAX_ITERATIONS, DEFAULT_TOL, SpectralMethodName, check_method
from ..uncertainty import Perturbations, as_perturbations
from .table import COLUMNS, SweepResult


def _continuous_matrices(value: Any) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    if isinstance(value, (tuple, list)) and len(value) == 4:
        A, B, C, D = value
    elif all(hasattr(value, k) for k in "ABCD"):
        A, B, C, D = value.A, value.B, value.C, value.D
    else:
        raise TypeError(
            f"continuous_model: expected (A, B, C, D) or an object with A, B, C, D, got {type(value).__name__}"
        )
    A, B, C, D = normalize_matrices(A, B, C, D)
    return A, B.ravel(), C.ravel(), float(D[0, 0])


def _as_laws(laws: Any) -> tuple[Any, ...]:
    if not isinstance(laws, (list, tuple)):
        laws = (laws,)
    if len(laws) == 0:
        raise ValueError("laws: is empty; give at least one law")
    out = []
    for i, law in enumerate(laws):
        try:
            out.append(check_law(law))
        except TypeError as exc:
            raise TypeError(f"laws: entry {i}: {exc}") from None
    return tuple(out)


def _as_seeds(seeds: Any) -> tuple[int, ...]:
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        seeds = (seeds,)
    try:
        values = tuple(seeds)
    except TypeError:
        raise TypeError(f"seeds: expected a sequence of integers, got {type(seeds).__name__}") from None
    if not values:
        raise ValueError("seeds: is empty; give at least one seed")
    return tuple(as_seed(s) for s in values)


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A validated, picklable sweep (see :func:`sweep`). ``rows`` = P·L·S."""

    model: tuple[Any, Any, Any, float, float | None]
    continuous_model: tuple[Any, Any, Any, float] | None
    reference: FloatArray
    x0: FloatArray | None
    disturbance: FloatArray | None
    laws: tuple[Any, ...]
    constants: tuple[tuple[float, float, float] | None, ...]
    perturbations: Perturbations
    noise: Any
    seeds: tuple[int, ...]
    trials: int
    tol: float | None
    mu: bool
    mu_method: SpectralMethodName
    mu_tol: float
    mu_max_iterations: int
    run_in: int = 0

    @property
    def rows_per_perturbation(self) -> int:
        return len(self.laws) * len(self.seeds)

    @property
    def rows(self) -> int:
        return len(self.perturbations) * self.rows_per_perturbation

    def core(self) -> Any:
        """The validated Rust sweep (``_core.Sweep``); raises before any run on bad input."""
        A, B, C, D, dt = self.model
        model = _core.Plant(_matrix(A), _matrix(B, 1), _matrix(C), _matrix(D), dt)
        continuous = None
        if self.continuous_model is not None:
            cA, cB, cC, cD = self.continuous_model
            continuous = _core.Plant(_matrix(cA), _matrix(cB, 1), _matrix(cC), _matrix(cD), None)
        laws = []
        for law, constants in zip(self.laws, self.constants, strict=False):
            laws.append(law._core_law(constants))
        return _core.Sweep(
            model,
            continuous,
            _fresh(self.reference),
            None if self.x0 is None else _fresh(self.x0),
            laws,
            _fresh(self.perturbations.deltas),
            np.array(self.perturbations.continuous, dtype=np.bool_),
            core_noise(self.noise, 0),
            list(self.seeds),
            self.trials,
            self.tol,
            None if self.disturbance is None else _fresh(self.disturbance),
            self.mu,
            self.mu_method,
            self.mu_tol,
            self.mu_max_iterations,
            self.run_in,
        )

    def chunks(self, chunk_size: int | None = None) -> list[tuple[int, int]]:
        """Row ranges covering 0 … rows−1 in order. ``chunk_size`` rows each (default:
        :func:`default_chunk_size`); rounded up to whole perturbations when it
        is at least one perturbation's rows, so that μ is computed once per perturbation."""
        per = self.rows_per_perturbation
        size = default_chunk_size(self.rows, per) if chunk_size is None else as_count(chunk_size, "chunk_size")
        if size >= per:
            size = -(-size // per) * per
        return [(a, min(a + size, self.rows)) for a in range(0, self.rows, size)]

    def ranges(self, chunk_size: int | None = None, rows: tuple[int, int] | None = None) -> list[tuple[int, int]]:
        """:meth:`chunks`, restricted to the row range ``rows`` = (start, stop) when given."""
        ranges = self.chunks(chunk_size)
        if rows is None:
            return ranges
        start, stop = _row_range(rows, self.rows)
        return [(max(a, start), min(b, stop)) for a, b in ranges if b > start and a < stop] or [(start, stop)]

    def slice_for(self, start: int, stop: int) -> tuple[SweepSpec, int, int, int]:
        """(the spec restricted to the perturbations that rows start…stop−1 touch, local start,
        local stop, index of its first perturbation)."""
        per = self.rows_per_perturbation
        p0, p1 = start // per, -(-stop // per)
        sub = replace(self, perturbations=self.perturbations[p0:p1])
        return sub, start - p0 * per, stop - p0 * per, p0


def _fresh(array: Any) -> FloatArray:
    """A C-ordered, aligned float64 copy, flattened (arrays unpickled on a Dask worker may be
    read-only views of a message buffer)."""
    return np.array(array, dtype=np.float64, order="C").ravel()


def _matrix(array: Any, columns: int | None = None) -> FloatArray:
    """A C-ordered, aligned 2-D float64 copy (a 1-D array is a row, or with ``columns`` = 1 a
    column), for the core's single-input single-output plant."""
    copy = np.array(array, dtype=np.float64, order="C", ndmin=2)
    return np.ascontiguousarray(copy.reshape(-1, 1)) if columns == 1 else copy


def default_chunk_size(rows: int, rows_per_perturbation: int) -> int:
    """About rows/100 (a progress bar of about 100 steps) but at least
    ``4 · cores · SWEEP_BATCH_RUNS`` rows, rounded up to a multiple of (cores × one
    perturbation's rows) and at least twice that, so that each chunk keeps every core busy (μ
    is parallel over perturbations, the runs over rows).

    The lower limit is for the batched laws (``rust/batch``): their runs advance in batches of
    ``SWEEP_BATCH_RUNS`` rows of one law, and a chunk that holds fewer cuts its batches short
    (a batch lasts as long as its slowest lane). A 10⁴-run HSSV sweep (adaptive law and
    norm-optimal ILC, ``--rtol 1e-3``, two cores) took 15.0 s in chunks of 100 rows (rows/100)
    and 9.8 s in chunks of 512 or 1000 rows."""
    cores = os.cpu_count() or 1
    unit = rows_per_perturbation * cores  # whole perturbations, a multiple of the cores
    rows_per_step = max(-(-rows // 100), 4 * cores * _core.SWEEP_BATCH_RUNS)  # ceil(rows / 100), or more
    units = -(-rows_per_step // unit)  # ceil(rows_per_step / unit)
    return max(2 * unit, units * unit)


def table(spec: SweepSpec, out: dict[str, Any]) -> SweepResult:
    """The :class:`SweepResult` of one ``_core.Sweep.run`` of ``spec``."""
    columns = {c: out[c] for c in COLUMNS}
    errors = tuple((int(r), m) for r, m in out["errors"])
    return SweepResult(columns, spec.laws, spec.seeds, errors, int(out["mu_evaluations"]))


def run_chunk(spec: SweepSpec, start: int, stop: int, threads: int | None = None) -> SweepResult:
    """Rows start … stop−1 of ``spec`` (validated again, on its own perturbations only), numbered
    as in the whole sweep; the function a Dask worker runs. ``threads`` as in
    :func:`poilc_rs.sweep`."""
    sub, local_start, local_stop, p0 = spec.slice_for(start, stop)
    return table(sub, sub.core().run(local_start, local_stop, threads)).shifted(start - local_start, p0)


def _row_range(rows: Any, total: int) -> tuple[int, int]:
    try:
        start, stop = (int(v) for v in rows)
    except (TypeError, ValueError):
        raise TypeError(f"rows: expected (start, stop), got {rows!r}") from None
    if not 0 <= start <= stop <= total:
        raise ValueError(f"rows: ({start}, {stop}) is not a range within (0, {total})")
    return start, stop


def make_spec(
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
) -> SweepSpec:
    """The validated :class:`SweepSpec` of :func:`sweep`'s arguments (nothing is run; the
    nominal constants of adaptive laws are computed here, once)."""
    from ..trials import plant_constants

    laws = _as_laws(laws)
    run_in = 0
    if isinstance(reference, RunIn):  # the whole horizon, the laws' error weights 0 over the run-in
        laws = tuple(reference.law(law) for law in laws)
        reference, run_in = reference.signal, reference.samples
    perturbations = as_perturbations(perturbations)
    trials = check_trials(trials)
    tol = check_tol(tol)
    seeds = _as_seeds(seeds)
    if not isinstance(mu, (bool, np.bool_)):
        raise TypeError(f"mu: expected a bool, got {type(mu).__name__}")
    mu_method = check_method(mu_method)
    mu_tol = as_real(mu_tol, "mu_tol", 0.0, strict=True)
    mu_max_iterations = as_count(mu_max_iterations, "mu_max_iterations")
    plant = as_state_space(model, "model")
    if (plant.inputs, plant.outputs) != (1, 1):
        raise ValueError(
            f"model: sweeps run single-input single-output plants so far; got {plant.inputs} inputs and "
            f"{plant.outputs} outputs (use run_trials for each case)"
        )
    r = as_vector(reference, "reference")
    n = r.shape[0]
    noise = as_noise(noise)
    check_noise(noise, n, trials)
    if len(seeds) > 1 and not isinstance(noise, GaussianNoise):
        raise ValueError(f"seeds: {len(seeds)} seeds given, but only GaussianNoise uses a seed (the runs would repeat)")
    x0v = None if x0 is None else as_vector(x0, "x0", plant.A.shape[0])
    dist = None if disturbance is None else as_vector(disturbance, "disturbance", n)
    continuous = None if continuous_model is None else _continuous_matrices(continuous_model)
    if continuous is None and bool(np.any(perturbations.continuous)):
        raise ValueError("continuous_model: continuous-domain perturbations need the continuous-time (A, B, C, D)")
    constants: list[tuple[float, float, float] | None] = []
    nominal_constants = None
    for law in laws:
        if isinstance(law, AdaptiveWeightPOILC):
            if nominal_constants is None:
                nominal_constants = plant_constants(LiftedOperator.from_plant(plant, n), bounds)
            constants.append(nominal_constants)
        else:
            constants.append(None)
    return SweepSpec(
        model=(plant.A, plant.B, plant.C, float(plant.D[0, 0]), plant.dt),
        continuous_model=continuous,
        reference=r,
        x0=x0v,
        disturbance=dist,
        laws=laws,
        constants=tuple(constants),
        perturbations=perturbations,
        noise=noise,
        seeds=seeds,
        trials=trials,
        tol=tol,
        mu=bool(mu),
        mu_method=mu_method,
        mu_tol=mu_tol,
        mu_max_iterations=mu_max_iterations,
        run_in=run_in,
    )


__all__ = ["SweepSpec", "default_chunk_size", "make_spec", "run_chunk", "table"]
