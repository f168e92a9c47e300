"""NumPy reference of the robustness sweep: a plain loop over the reference ``run_trials``.

Same names and semantics as :func:`poilc_rs.sweep` and :mod:`poilc_rs.uncertainty` (row order (p·L + l)·S + s, the columns of
:class:`poilc_rs.SweepResult`, the generators with the same counter-based formula).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._run_in import RunIn
from .._validation import as_choice, as_count, as_vector
from ..laws import check_law
from ..noise import GaussianNoise, as_noise, as_seed
from ..sweeps.table import COLUMNS, STOP_NAMES, SweepResult, empty_columns
from ..uncertainty import PERTURBATION_DOMAINS, Perturbations, as_perturbations, check_bounds
from .plant import StateSpace
from .trials import run_trials, splitmix64
from .uncertainty import perturb_plant, uncertainty_measure


def _set(deltas: np.ndarray, domain: str) -> Perturbations:
    as_choice(domain, "domain", PERTURBATION_DOMAINS)
    deltas = np.asarray(deltas, dtype=np.float64).reshape(-1, 3)
    return Perturbations(deltas, np.full(deltas.shape[0], domain == "continuous"))


def _axis(bound: float, points: int) -> np.ndarray:
    if bound == 0.0 or points == 1:
        return np.zeros(1)
    m = float(points - 1)
    return np.array([bound * (2.0 * i - m) / m for i in range(points)])


def _product(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return np.array([(x, y, z) for x in a for y in b for z in c], dtype=np.float64)


def grid(bounds: Any, points: int, *, domain: str = "discrete") -> Perturbations:
    """Twin of :func:`poilc_rs.grid`."""
    b = check_bounds(bounds)
    points = as_count(points, "points")
    return _set(_product(*(_axis(v, points) for v in b)), domain)


def box_vertices(bounds: Any, *, domain: str = "discrete") -> Perturbations:
    """Twin of :func:`poilc_rs.box_vertices`."""
    b = check_bounds(bounds)
    return _set(_product(*(np.array([v, -v]) if v != 0 else np.zeros(1) for v in b)), domain)


def random_box(bounds: Any, count: int, seed: int = 0, *, domain: str = "discrete") -> Perturbations:
    """Twin of :func:`poilc_rs.random_box`: key = h(seed), u_{i,k} = (h(key ^ (3i+k)) >> 11)·2⁻⁵³,
    δ_{i,k} = δ̄_k (2u − 1)."""
    b = np.asarray(check_bounds(bounds))
    count = as_count(count, "count")
    key = splitmix64(np.uint64(as_seed(seed)))
    with np.errstate(over="ignore"):
        counter = np.arange(count, dtype=np.uint64)[:, None] * np.uint64(3) + np.arange(3, dtype=np.uint64)[None, :]
        u = (splitmix64(key ^ counter) >> np.uint64(11)).astype(np.float64) * (1.0 / float(1 << 53))
    return _set(b[None, :] * (2.0 * u - 1.0), domain)


def _plant(system: Any) -> StateSpace:
    return (
        system if isinstance(system, StateSpace) else StateSpace(system.A, system.B, system.C, system.D, dt=system.dt)
    )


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
    disturbance: Any = None,
    **_ignored: Any,
) -> SweepResult:
    """Twin of :func:`poilc_rs.sweep`: for p, then law l, then seed s, one reference
    ``run_trials(nominal, r, law, trials, x0, plant=perturbed, noise, tol, seed)``; μ by the
    dense SVD (:func:`poilc_rs.reference.uncertainty_measure`), once per perturbation."""
    laws = tuple(check_law(law) for law in (laws if isinstance(laws, (list, tuple)) else (laws,)))
    if not laws:
        raise ValueError("laws: is empty; give at least one law")
    perturbations = as_perturbations(perturbations)
    seeds = (seeds,) if isinstance(seeds, (int, np.integer)) else tuple(seeds)
    if not seeds:
        raise ValueError("seeds: is empty; give at least one seed")
    seeds = tuple(as_seed(s) for s in seeds)
    noise = as_noise(noise)
    if len(seeds) > 1 and not isinstance(noise, GaussianNoise):
        raise ValueError("seeds: only GaussianNoise uses a seed")
    nominal = _plant(model)
    # A run-in (poilc_rs.with_run_in) goes to run_trials as it is; μ is over its whole horizon.
    r: Any = reference if isinstance(reference, RunIn) else as_vector(reference, "reference")
    n = r.horizon if isinstance(r, RunIn) else r.shape[0]
    columns = empty_columns()
    errors = []
    row = 0
    for p, (deltas, continuous) in enumerate(zip(perturbations.deltas, perturbations.continuous, strict=False)):
        if continuous:
            if continuous_model is None:
                raise ValueError("continuous_model: continuous-domain perturbations need it")
            A, B, C, D = (
                continuous_model
                if isinstance(continuous_model, (tuple, list))
                else (continuous_model.A, continuous_model.B, continuous_model.C, continuous_model.D)
            )
            base = StateSpace(
                np.asarray(A, float), np.asarray(B, float).reshape(-1, 1), np.asarray(C, float).reshape(1, -1), D
            )
            perturbed = perturb_plant(base, *deltas, domain="continuous", dt=nominal.dt)
        else:
            perturbed = perturb_plant(nominal, *deltas, domain="discrete")
        mu_value, mu_status = float("nan"), 1
        if mu:
            try:
                mu_value, mu_status = float(uncertainty_measure(nominal, perturbed, n).mu.estimate), 0
            except (ValueError, FloatingPointError, np.linalg.LinAlgError):
                mu_value, mu_status = float("nan"), 2
        for law_index, law in enumerate(laws):
            for seed in seeds:
                summary = _run(nominal, perturbed, r, law, trials, x0, noise, tol, seed, bounds, disturbance)
                if "error" in summary:
                    errors.append((row, summary.pop("error")))
                values = dict(
                    row=row,
                    perturbation=p,
                    law=law_index,
                    seed=seed,
                    delta_a=deltas[0],
                    delta_b=deltas[1],
                    delta_c=deltas[2],
                    continuous=bool(continuous),
                    mu=mu_value,
                    mu_status=mu_status,
                    **summary,
                )
                for c in COLUMNS:
                    columns[c].append(values[c])
                row += 1
    return SweepResult({c: np.asarray(v, dtype=COLUMNS[c]) for c, v in columns.items()}, laws, seeds, tuple(errors), 0)


def _run(
    nominal: Any,
    perturbed: Any,
    r: Any,
    law: Any,
    trials: int,
    x0: Any,
    noise: Any,
    tol: float | None,
    seed: int,
    bounds: Any,
    disturbance: Any,
) -> dict:
    try:
        h = run_trials(
            nominal,
            r,
            law,
            trials,
            x0=x0,
            plant=perturbed,
            noise=noise,
            tol=tol,
            seed=seed,
            bounds=bounds,
            disturbance=disturbance,
        )
    except FloatingPointError as exc:
        nan = float("nan")
        return dict(
            initial_error=nan,
            final_error=nan,
            final_relative_error=nan,
            updates=0,
            trials_to_tol=-1,
            max_abs_input=nan,
            monotone=False,
            theorem_violations=0,
            lemma_violations=-1,
            stop=STOP_NAMES.index("error"),
            error=str(exc),
        )
    e = np.asarray(h.error_norm)
    hit = np.flatnonzero(e <= tol) if tol is not None else np.zeros(0, dtype=int)
    violations = int(np.count_nonzero(~h.theorem_held))
    return dict(
        initial_error=float(e[0]),
        final_error=float(e[-1]),
        final_relative_error=float(e[-1] / e[0]) if e[0] > 0 else 0.0,
        updates=h.updates,
        trials_to_tol=int(hit[0]) if hit.size else -1,
        max_abs_input=float(np.max(np.abs(h.final_input))),
        monotone=violations == 0,
        theorem_violations=violations,
        lemma_violations=-1 if h.lemma_held is None else int(np.count_nonzero(~h.lemma_held)),
        stop=STOP_NAMES.index(h.stop_reason),
    )


__all__ = ["box_vertices", "grid", "random_box", "sweep"]
