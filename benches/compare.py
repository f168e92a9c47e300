"""Side-by-side timings in one run: poilc_rs, the NumPy reference and SciPy's best pipeline.

    python benches/compare.py [--sizes 1000 5000 20000] [--json out.json] [--repeat 7]
                              [--rows floor operators spectral trials laws300 convergence paper memory]

Every row is the same work done three ways; the table prints medians and the ratios
(reference / poilc_rs, scipy / poilc_rs). These machines are noisy: compare ratios within one
run, not absolute times across runs. Rows that would not fit (dense at large N) are skipped.
The load average is printed before and after the run. A row of trials runs once before it is
timed and must not stop early (it would time other work than it names); rows whose laws may
stop (``laws``) divide by the updates they ran.

Rows:
* ``floor``: the floors of ``benches/floor.rs`` (``cargo bench --bench floor``, run first, in
  this run): the plain dependent state-space recursion (latency floor) and 8 independent chains
  of it (throughput floor, a sample a chain) for n = 2, 4, 8 and MIMO 2×2, and the crate's
  sequential (``stream``) and chunked recursions on the same systems and on the HSSV model, in
  ns a sample. After the table, every row that says how many samples it recurses (``samples``)
  is printed in ns a sample and as a multiple of the n = 2 latency floor at N = 5000 (the HSSV
  model has n = 2).
* ``operators``: G u (recursion) against the dense reference, ``lfilter`` and ``matmul_toeplitz``.
* ``spectral``: the bounds (S², λ_min, λ_max of G + Gᵀ) against dense ``numpy.linalg`` and
  ARPACK ``eigsh`` on ``LinearOperator``s whose products are ``lfilter`` passes.
* ``trials``: 300 trials of the adaptive-weight law (Ψ = ‖E‖²S², eq. 30) against the dense
  reference loop and a Python loop of ``lfilter`` trials; and one trial against the bare G u.
* ``convergence``: the certified bracket of ‖Q (I − L G_p)‖₂ for one perturbed plant
  (``poilc_rs.convergence``) against the dense SVD of the reference (N ≤ 2000).
* ``laws300``: 300 trials of every law (HSSV; norm-optimal ILC, Owens–Feng and gradient POILC
  on the paper-consistent preset, w = 1, the others on the physical one), each checked to run
  all 300 updates before it is timed, with the recursions a trial needs.
* ``paper``: the whole paper case, bounds + 300 trials of the adaptive law, HSSV (both presets).
* ``memory``: peak RSS of 300 trials at the largest N in a fresh process, against its inputs.
* ``sweep`` (not in the default set: about two minutes): README's robustness sweep, as
  ``poilc-rs sweep --count K/2 --no-mu --rtol 1e-3`` runs it — HSSV physical, up to 300 trials,
  the adaptive law and norm-optimal ILC (w = 1), the eq. 66 box (continuous domain), every
  core — for K = 10⁴ and 10⁵ runs at N = 5000, one run each, whatever ``--sizes`` says
  (issue 19: 10⁵ in at most 100 s on two cores).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import poilc_rs
from poilc_rs import reference

try:
    import scipy.linalg
    import scipy.signal
except ImportError:  # pragma: no cover - the bench extra installs SciPy
    scipy = None


def median_time(fn: Callable[[], object], repeat: int, budget: float = 20.0) -> float:
    """Median wall time of ``fn`` over ``repeat`` runs (fewer if one run exceeds the budget)."""
    times: list[float] = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
        if sum(times) > budget:
            break
    return statistics.median(times)


def made_all(name: str, history: poilc_rs.TrialHistory, trials: int) -> poilc_rs.TrialHistory:
    """``history``, checked to have made all ``trials`` updates (a row that stops early would
    time other work than it names)."""
    if history.updates != trials:
        raise RuntimeError(f"{name}: stops after {history.updates} of {trials} updates ({history.stop_reason})")
    return history


def full_run(name: str, run: Callable[[], poilc_rs.TrialHistory], trials: int) -> int:
    """Runs ``run`` once and checks that it made all ``trials`` updates (:func:`made_all`);
    returns the measured trials, ``trials + 1``."""
    made_all(name, run(), trials)
    return trials + 1


def hssv_plant(preset: str = "paper-consistent") -> poilc_rs.StateSpace:
    """The HSSV (α, q) model of the notes (``poilc_rs.hssv``), ZOH at 1 ms."""
    return poilc_rs.hssv.model(preset)


def hssv_case(n: int, preset: str):
    """(plant, reference r, x0) of the paper's Case 1 over N = n samples."""
    plant = hssv_plant(preset)
    times = poilc_rs.hssv.time_grid(n, poilc_rs.hssv.SAMPLING_TIME, int(plant.relative_degree))
    return plant, poilc_rs.hssv.pitch_rate_command(times), np.asarray(poilc_rs.hssv.INITIAL_STATE)


class ScipyLifted:
    """G and Gᵀ as SciPy's best pipeline does them: ``lfilter`` on the transfer function (Gᵀ by
    filtering the reversed signal), O(N) each, and the free response by ``dlsim``."""

    def __init__(self, plant: poilc_rs.StateSpace, n: int):
        self.num, self.den = scipy.signal.ss2tf(plant.A, plant.B, plant.C, plant.D)
        self.l = int(plant.relative_degree)
        self.n = n
        self.plant = plant

    def apply(self, u: np.ndarray) -> np.ndarray:
        l = self.l
        return scipy.signal.lfilter(self.num[0], self.den, np.r_[u, np.zeros(l)])[l:]

    def apply_transpose(self, v: np.ndarray) -> np.ndarray:
        return self.apply(v[::-1])[::-1]

    def free_response(self, x0: np.ndarray) -> np.ndarray:
        sys = (self.plant.A, self.plant.B, self.plant.C, self.plant.D, self.plant.dt or 1.0)
        _, y, _ = scipy.signal.dlsim(sys, np.zeros(self.n + self.l), x0=x0)
        return y[self.l :, 0]


def scipy_bounds(S: ScipyLifted, tol: float = 1e-10) -> tuple[float, float, float]:
    """S², λ_max, λ_min of G + Gᵀ by ARPACK ``eigsh`` (Lanczos with implicit restarts) on
    ``LinearOperator``s; λ_min(G+Gᵀ) may stall in a cluster, which is then part of the time."""
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh

    n = S.n
    sym = LinearOperator((n, n), matvec=lambda x: S.apply(x) + S.apply_transpose(x), dtype=float)
    gram = LinearOperator((n, n), matvec=lambda x: S.apply_transpose(S.apply(x)), dtype=float)
    s2 = float(eigsh(gram, k=1, which="LA", tol=tol, return_eigenvectors=False)[0])
    lmax = float(eigsh(sym, k=1, which="LA", tol=tol, return_eigenvectors=False)[0])
    try:
        lmin = float(eigsh(sym, k=1, which="SA", tol=tol, maxiter=20 * n, return_eigenvectors=False)[0])
    except ArpackNoConvergence as exc:
        lmin = float(exc.eigenvalues[0]) if len(exc.eigenvalues) else float("nan")
    return s2, lmax, lmin


def scipy_adaptive_trials(
    S: ScipyLifted, r: np.ndarray, d: np.ndarray, constants, trials: int, w: float = 1.0
) -> np.ndarray:
    """The adaptive-weight law (eqs. 8, 26–30, Ψ = ‖E‖²S², F_0 = −λ_max, printed sign) as a
    Python loop over ``lfilter`` trials — what a SciPy user would write."""
    s2, lmax, lmin = constants
    u = np.zeros_like(r)
    f = -lmax
    e = r - (S.apply(u) + d)
    for _ in range(trials):
        e2 = float(e @ e)
        phi = e2 * f
        beta = -phi / (2.0 * (w + e2 * s2))
        f = -lmin if -np.sign(phi) > 0 else -lmax
        u = u + beta * e
        e = r - (S.apply(u) + d)
    return e


FLOOR_SAMPLES = 5000  # the N of benches/floor.rs that every system runs at
FLOOR_LANES = 8  # its independent chains (common::floor::LANES)


def rows_floor() -> list[dict[str, object]]:
    """The floor loops of ``benches/floor.rs``, timed by criterion in a subprocess of this run
    (``cargo bench --bench floor``, bencher output: median ns an iteration); a row's time is
    one recursion of N samples (throughput: one chain's share of the 8)."""
    command = ["cargo", "bench", "--bench", "floor", "--", "--output-format", "bencher"]
    command += ["--warm-up-time", "1", "--measurement-time", "3"]
    out = subprocess.run(command, cwd=Path(__file__).resolve().parent.parent, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{out.stderr[-2000:]}")
    rows: list[dict[str, object]] = []
    for line in out.stdout.splitlines():
        match = re.match(
            r"test floor/(latency|throughput|stream|chunked)/(\S+)/(\d+)\s+\.\.\. bench:\s+([\d,.]+) ns/iter", line
        )
        if not match:
            continue
        kind, name, samples = match[1], match[2], int(match[3])
        seconds = float(match[4].replace(",", "")) * 1e-9
        chains = FLOOR_LANES if kind == "throughput" else 1
        rows.append(
            {
                "work": f"floor: {kind} {name}",
                "N": samples,
                "poilc_rs": seconds / chains,
                "samples": samples,
            }
        )
    if not rows:
        raise RuntimeError(f"no floor rows in the output of {' '.join(command)}:\n{out.stdout[-2000:]}")
    return rows


def rows_operators(n: int, repeat: int) -> list[dict[str, object]]:
    plant = hssv_plant()
    g = plant.markov_parameters(n)
    u = np.sin(np.arange(n) * 1e-3)
    G = poilc_rs.LiftedOperator.from_plant(plant, n)
    rows = []
    row: dict[str, object] = {"work": "G u", "N": n, "poilc_rs": median_time(lambda: G @ u, repeat), "samples": n}
    if n <= 5000:
        Gref = reference.LiftedOperator.from_markov(g)
        row["reference"] = median_time(lambda: Gref @ u, repeat)
    if scipy is not None:
        num, den = scipy.signal.ss2tf(plant.A, plant.B, plant.C, plant.D)
        # y(l..) for zero initial state: the filter output shifted by the relative degree
        l = plant.relative_degree
        row["scipy (lfilter)"] = median_time(
            lambda: scipy.signal.lfilter(num[0], den, np.r_[u, np.zeros(l)])[l:], repeat
        )
        row["scipy (matmul_toeplitz)"] = median_time(
            lambda: scipy.linalg.matmul_toeplitz((g, np.r_[g[0], np.zeros(n - 1)]), u), repeat
        )
    rows.append(row)
    rows.append({"work": "Gᵀ v", "N": n, "poilc_rs": median_time(lambda: G.rmatvec(u), repeat), "samples": n})
    return rows


LAW = poilc_rs.AdaptiveWeightPOILC(w=1.0, psi="norm", f0="-lambda_max", f_sign="printed")
TRIALS = 300


def rows_spectral(n: int, repeat: int, preset: str = "physical") -> list[dict[str, object]]:
    plant = hssv_plant(preset)
    G = poilc_rs.LiftedOperator.from_plant(plant, n)
    row: dict[str, object] = {"work": f"spectral bounds ({preset})", "N": n}
    row["poilc_rs"] = median_time(lambda: poilc_rs.spectral_bounds(G, method="matrix-free"), repeat)
    if n <= 5000:
        Gref = reference.LiftedOperator.from_markov(plant.markov_parameters(n))
        row["reference"] = median_time(lambda: reference.spectral_bounds(Gref, method="dense"), 1)
    if scipy is not None and n <= 100_000:
        S = ScipyLifted(plant, n)
        row["scipy (eigsh)"] = median_time(lambda: scipy_bounds(S), 1, budget=120.0)
    return [row]


def rows_trials(n: int, repeat: int, preset: str = "physical") -> list[dict[str, object]]:
    """300 adaptive-law trials with the model's constants given (bounds are the spectral rows)."""
    plant, r, x0 = hssv_case(n, preset)
    G = poilc_rs.LiftedOperator.from_plant(plant, n)
    bounds = poilc_rs.spectral_bounds(G, method="matrix-free")
    constants = (bounds.s2.estimate, bounds.lambda_max.estimate, bounds.lambda_min.estimate)
    run = lambda: poilc_rs.run_trials(G, r, LAW, TRIALS, plant=plant, x0=x0, bounds=constants)  # noqa: E731
    measured = full_run(f"300 trials, adaptive law ({preset}), N = {n}", run, TRIALS)
    row: dict[str, object] = {
        "work": f"300 trials, adaptive law ({preset})",
        "N": n,
        "poilc_rs": median_time(run, repeat),
        "samples": n * measured,
    }
    if n <= 5000:
        model = reference.StateSpace(plant)
        row["reference"] = median_time(lambda: reference.run_trials(model, r, LAW, TRIALS, x0=x0, bounds=constants), 1)
    if scipy is not None:
        S = ScipyLifted(plant, n)
        d = S.free_response(x0)
        row["scipy (lfilter loop)"] = median_time(
            lambda: scipy_adaptive_trials(S, r, d, constants, TRIALS), 1, budget=60.0
        )
    u = np.sin(np.arange(n) * 1e-3)
    bare = median_time(lambda: G @ u, repeat)
    per_trial = row["poilc_rs"] / measured  # type: ignore[operator]
    return [
        row,
        {"work": "one trial / bare G u (ratio)", "N": n, "poilc_rs": per_trial, "bare G u": bare, "samples": n},
    ]


def rows_laws300(n: int, repeat: int) -> list[dict[str, object]]:
    """300 trials of every law on the HSSV, the plant also the model: norm-optimal ILC,
    Owens–Feng and gradient POILC (w = 1) on the paper-consistent preset, the others on the
    physical one (InverseModelILC needs a minimum-phase model; the PD gains, Q and steps are
    those of ``rows_laws``). Each must run all 300 updates (checked before it is timed) and
    says how many recursions of N samples a trial needs (``recursions``: the plant's
    simulation, the model's products, the sweeps, the inverse model, each pass of Q, a
    model-free law's experiments), which :func:`print_per_sample` weighs the floor by (issue 19:
    a trial within recursions × the n = 2 latency floor × 1.3; norm-optimal ILC at N = 5000 in
    at most 15 ms)."""
    cases = {preset: hssv_case(n, preset) for preset in ("paper-consistent", "physical")}
    operators = {preset: poilc_rs.LiftedOperator.from_plant(case[0], n) for preset, case in cases.items()}
    physical = cases["physical"][0]
    bounds = poilc_rs.spectral_bounds(operators["physical"])  # the adaptive law's, given as in ``trials``
    s2 = bounds.s2.upper
    g1 = float(physical.markov_parameters(1)[0])
    low_pass = ([0.05], [1.0, -0.95])
    laws: list[tuple[str, str, object, int]] = [
        ("norm-optimal ILC", "paper-consistent", poilc_rs.NormOptimalILC(w=1.0), 3),
        ("Owens–Feng POILC", "paper-consistent", poilc_rs.OwensFengPOILC(w=1.0), 2),
        ("gradient POILC", "paper-consistent", poilc_rs.GradientPOILC(w=1.0), 3),
        ("adaptive POILC, Ψ of eq. 48", "physical", poilc_rs.AdaptiveWeightPOILC(w=1.0, psi="model"), 2),
        ("GradientILC", "physical", poilc_rs.GradientILC(1.0 / s2), 2),
        ("GradientILC, zero-phase Q", "physical", poilc_rs.GradientILC(1.0 / s2, Q=low_pass), 4),
        (
            "FilteredILC.pd_type, zero-phase Q",
            "physical",
            poilc_rs.FilteredILC.pd_type(0.01 / g1, 0.001 / g1, Q=low_pass),
            3,
        ),
        ("InverseModelILC", "physical", poilc_rs.InverseModelILC(0.5), 2),
        ("InverseModelILC, causal Q", "physical", poilc_rs.InverseModelILC(0.5, Q=low_pass, q_zero_phase=False), 3),
        ("InverseModelILC, zero-phase Q", "physical", poilc_rs.InverseModelILC(0.5, Q=low_pass, q_zero_phase=True), 4),
        ("ModelFreeILC, fixed step", "physical", poilc_rs.ModelFreeILC(1.0 / s2), 2),
        ("ModelFreeILC, optimal step", "physical", poilc_rs.ModelFreeILC(), 3),
    ]
    rows: list[dict[str, object]] = []
    for name, preset, law, recursions in laws:
        plant, r, x0 = cases[preset]
        given = {"bounds": bounds} if isinstance(law, poilc_rs.AdaptiveWeightPOILC) else {}
        run = functools.partial(poilc_rs.run_trials, operators[preset], r, law, TRIALS, plant=plant, x0=x0, **given)
        measured = full_run(f"300 trials, {name} ({preset}), N = {n}", run, TRIALS)
        row = {"work": f"300 trials, {name}", "N": n, "poilc_rs": median_time(run, repeat), "samples": n * measured}
        rows.append(row | {"recursions": recursions})
    return rows


def rows_paper(n: int, repeat: int) -> list[dict[str, object]]:
    """The whole paper case: the model's bounds and 300 trials of the adaptive law (Case 1)."""
    rows = []
    for preset in ("physical", "paper-consistent"):
        plant, r, x0 = hssv_case(n, preset)

        def fast() -> poilc_rs.TrialHistory:
            G = poilc_rs.LiftedOperator.from_plant(plant, n)
            return poilc_rs.run_trials(G, r, LAW, TRIALS, plant=plant, x0=x0, bounds=poilc_rs.spectral_bounds(G))

        full_run(f"paper case ({preset}), N = {n}", fast, TRIALS)

        row: dict[str, object] = {
            "work": f"paper case: bounds + 300 trials ({preset})",
            "N": n,
            "poilc_rs": median_time(fast, repeat),
        }
        if n <= 5000:

            def slow() -> None:
                Gref = reference.LiftedOperator.from_markov(plant.markov_parameters(n))
                b = reference.spectral_bounds(Gref, method="dense")
                reference.run_trials(reference.StateSpace(plant), r, LAW, TRIALS, x0=x0, bounds=b)

            row["reference"] = median_time(slow, 1)
        if scipy is not None and n <= 100_000:

            def pipeline() -> None:
                S = ScipyLifted(plant, n)
                scipy_adaptive_trials(S, r, S.free_response(x0), scipy_bounds(S), TRIALS)

            row["scipy (eigsh + lfilter)"] = median_time(pipeline, 1, budget=120.0)
        rows.append(row)
    return rows


def rows_convergence(n: int, repeat: int, preset: str = "physical") -> list[dict[str, object]]:
    """The convergence bracket of one plant (issue 15: well under 100 ms at N = 5000): P-type with
    a lead of 1 and a causal low-pass Q on the HSSV model, run on the model perturbed by 5 %."""
    model = hssv_plant(preset)
    plant = poilc_rs.perturb_plant(model, 0.0, 0.05, 0.05, domain="discrete")
    law = poilc_rs.FilteredILC.p_type(0.5, lead=1, Q=([0.1], [1.0, -0.9]), q_zero_phase=False)
    row: dict[str, object] = {"work": f"convergence bracket ({preset})", "N": n}
    row["poilc_rs"] = median_time(lambda: poilc_rs.convergence(model, law, plant, n=n, grid=2), repeat)
    if n <= 2000:
        row["reference"] = median_time(lambda: reference.convergence.lifted_norm(model, law, plant, n), 1)
    # Norm-optimal ILC (w = 1) on the same plant: the Ritz value of (C3) and the counts of (C6)–(C7).
    noilc = poilc_rs.NormOptimalILC(w=1.0)
    noilc_row: dict[str, object] = {"work": f"convergence bracket, norm-optimal ILC ({preset})", "N": n}
    noilc_row["poilc_rs"] = median_time(lambda: poilc_rs.convergence(model, noilc, plant, n=n, grid=2), repeat)
    return [row, noilc_row]


def rows_mimo(n: int, repeat: int) -> list[dict[str, object]]:
    """One trial of the gradient law (G Gᵀ E: three recursions a trial) on a SISO plant, a 2×2
    MIMO plant and a 2×2 time-varying plant of the same state order n = 4, per trial."""
    rng = np.random.default_rng(0)
    order = 4
    M = rng.standard_normal((order, order))
    A = 0.9 * M / np.max(np.abs(np.linalg.eigvals(M)))
    B, C = rng.standard_normal((order, 2)), rng.standard_normal((2, order))
    plants = {
        "SISO n4": poilc_rs.StateSpace(A, B[:, :1], C[:1], 0.0),
        "MIMO 2×2 n4": poilc_rs.StateSpace(A, B, C, np.zeros((2, 2))),
        "LTV 2×2 n4": poilc_rs.TimeVaryingStateSpace(
            np.repeat(A[None], n + 1, 0) * (1.0 + 0.05 * np.sin(np.arange(n + 1)))[:, None, None], B, C
        ),
    }
    law = poilc_rs.GradientPOILC(w=1e-3)
    runs: dict[str, Callable[[], object]] = {}
    horizons: dict[str, int] = {}
    for name, plant in plants.items():
        horizon = plant.horizon if isinstance(plant, poilc_rs.TimeVaryingStateSpace) else n
        r = np.sin(np.arange(horizon) * 1e-3)[:, None] * np.ones(plant.outputs)
        reference = r[:, 0] if plant.outputs == 1 else r
        G = poilc_rs.LiftedOperator.from_plant(plant, horizon)
        runs[name] = functools.partial(poilc_rs.run_trials, G, reference, law, TRIALS)
        horizons[name] = horizon
        full_run(f"gradient trials, {name}, N = {horizon}", runs[name], TRIALS)
    # The three plants take turns within each repetition, so that a change of the machine's load
    # during the measurement falls on all of them and the ratios stay meaningful.
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeat):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            times[name].append((time.perf_counter() - start) / (TRIALS + 1))
    trial = {name: statistics.median(t) for name, t in times.items()}
    siso = trial["SISO n4"]
    return [
        {
            "work": f"grad. trial {name} ({trial[name] / siso:.2f}×)",
            "N": horizons[name],
            "poilc_rs": trial[name],
            "samples": horizons[name],
        }
        for name in runs
    ]


def rows_laws(n: int, repeat: int) -> list[dict[str, object]]:
    """One trial of each filter and model-free law on the HSSV (physical preset), against one
    plain simulation of the plant (G u from Python); a model-free trial is divided by the plant
    runs it makes (the trial and its experiments), as issue 15 counts it.

    A plant run is (T(300) − T(0)) over the plant runs of the 300 updates (300, plus a model-free
    law's experiments), T(k) the median time of ``run_trials`` with k updates, so the setup (the
    filters, the law's state, E_0's trial) is not counted; every law is checked
    to make all 300 updates (``made_all``). The PD gains (0.01/g₁, 0.001/g₁) and the zero-phase
    first-order Q (pole 0.95) are chosen so that the law converges on this plant; the larger
    gains 0.5/g₁ diverge after 4 updates, and a row that stops early times its setup instead.
    """
    plant, r, x0 = hssv_case(n, "physical")
    G = poilc_rs.LiftedOperator.from_plant(plant, n)
    u = np.sin(np.arange(n) * 1e-3)
    simulation = median_time(lambda: G @ u, repeat)
    s2 = poilc_rs.spectral_bounds(G).s2.upper
    g1 = float(plant.markov_parameters(1)[0])
    low_pass = ([0.05], [1.0, -0.95])
    laws: dict[str, object] = {
        "FilteredILC.pd_type + zero-phase Q": poilc_rs.FilteredILC.pd_type(0.01 / g1, 0.001 / g1, Q=low_pass),
        "InverseModelILC": poilc_rs.InverseModelILC(0.5),
        "GradientILC": poilc_rs.GradientILC(1.0 / s2),
        "ModelFreeILC (fixed step)": poilc_rs.ModelFreeILC(1.0 / s2),
        "ModelFreeILC (conjugate gradient)": poilc_rs.ModelFreeILC(method="conjugate-gradient"),
    }
    rows: list[dict[str, object]] = [{"work": "plain simulation G u", "N": n, "poilc_rs": simulation, "samples": n}]
    for name, law in laws.items():

        def run(updates: int, law: object = law) -> poilc_rs.TrialHistory:
            return poilc_rs.run_trials(G, r, law, updates, plant=plant, x0=x0)

        try:
            history = made_all(f"{name}, N = {n}", run(TRIALS), TRIALS)
        except ValueError as exc:  # e.g. the inverse of a non-minimum-phase model
            rows.append({"work": f"{name}: refused ({str(exc)[:40]}…)", "N": n})
            continue
        # The plant runs of the 300 updates: one trial each, and the experiments they cost.
        runs = TRIALS + (int(np.sum(history.experiments)) if history.experiments is not None else 0)
        setup = median_time(lambda: run(0), repeat)
        per_run = (median_time(lambda: run(TRIALS), repeat) - setup) / runs
        work = f"{name} ({per_run / simulation:.2f}× a simulation)"
        rows.append({"work": work, "N": n, "poilc_rs": per_run, "samples": n})
    return rows


def rows_constrained(n: int, repeat: int) -> list[dict[str, object]]:
    """One ConstrainedILC trial on the HSSV (paper-consistent preset, the setting of
    benches/constrained.rs): ±0.2 rad/s pitch-rate steps, the input limited to ±0.1, its rate to
    1e−3 a sample and the output to ±0.25, all binding; per trial over 3 trials (the first
    builds the solver's work space), against the dense reference QP (clarabel) at N ≤ 500."""
    plant = hssv_plant("paper-consistent")
    r = np.where((np.arange(n) // 1000) % 2 == 0, 0.2, -0.2)
    law = poilc_rs.ConstrainedILC(1.0, 1e-3, u_min=-0.1, u_max=0.1, du_max=1e-3, y_min=-0.25, y_max=0.25)
    trials = 2
    full_run(f"constrained trials, N = {n}", lambda: poilc_rs.run_trials(plant, r, law, trials), trials)
    row: dict[str, object] = {
        "work": "constrained trial, input + rate + output limits",
        "N": n,
        "poilc_rs": median_time(lambda: poilc_rs.run_trials(plant, r, law, trials), repeat) / (trials + 1),
    }
    if n <= 500:
        model = reference.StateSpace(plant)
        row["reference"] = median_time(lambda: reference.run_trials(model, r, law, trials), 1) / (trials + 1)
    rows = [row]
    if n <= 5_000:
        # A 2-input, 2-output plant (Clarabel on the sparse QP, eq. C3: the structured method is
        # SISO), a matrix Q and per-channel limits; the same ±0.5 steps on both outputs.
        mimo = poilc_rs.StateSpace([[0.8, 0.1], [-0.1, 0.7]], [[1.0, 0.2], [0.0, 1.0]], [[1.0, 0.0], [0.3, 1.0]], 0.0)
        r2 = np.stack([2.5 * r, -2.5 * r], axis=1)
        law2 = poilc_rs.ConstrainedILC(
            Q=np.array([[1.0, 0.2], [0.2, 0.5]]), R=1e-2, u_min=-0.1, u_max=np.array([0.1, 0.15]), du_max=1e-2
        )
        full_run(f"constrained 2×2 trials, N = {n}", lambda: poilc_rs.run_trials(mimo, r2, law2, trials), trials)
        per_trial = median_time(lambda: poilc_rs.run_trials(mimo, r2, law2, trials), repeat) / (trials + 1)
        rows.append(
            {"work": "constrained trial, 2×2 plant (Clarabel), input + rate limits", "N": n, "poilc_rs": per_trial}
        )
    return rows


MEMORY_PROBE = """
import resource, sys, time, numpy as np, poilc_rs
n = int(sys.argv[1])
plant = poilc_rs.hssv.model("physical")
G = poilc_rs.LiftedOperator.from_plant(plant, n)
r = poilc_rs.hssv.pitch_rate_command(poilc_rs.hssv.time_grid(n, 1e-3, 1))
def resident_kib():  # the current resident set (Linux /proc), else the peak so far
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
before = resident_kib()
start = time.perf_counter()
h = poilc_rs.run_trials(G, r, poilc_rs.AdaptiveWeightPOILC(w=1.0), 300, plant=plant, x0=[0.0, 0.1], bounds=(52847.6, 458.8, 0.6036))
elapsed = time.perf_counter() - start
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(before, after, elapsed, h.updates)
"""


SWEEP_RUNS = (10_000, 100_000)
SWEEP_HORIZON = 5000


def rows_sweep(n: int = SWEEP_HORIZON) -> list[dict[str, object]]:
    """The ``sweep`` row: wall time of K-run sweeps (K/2 perturbations × 2 laws), K in
    SWEEP_RUNS, with the work the CLI's ``--rtol 1e-3`` stops at (see the module docstring)."""
    hssv = poilc_rs.hssv
    model, r, x0 = hssv_case(n, "physical")
    e0 = float(np.linalg.norm(r - model.free_response(x0, n)))
    laws = [poilc_rs.AdaptiveWeightPOILC(w=1.0), poilc_rs.NormOptimalILC(w=1.0)]
    rows: list[dict[str, object]] = []
    for runs in SWEEP_RUNS:
        perturbations = poilc_rs.random_box(hssv.UNCERTAINTY_BOUNDS_EQ66, runs // 2, 0, domain="continuous")
        start = time.perf_counter()
        result = poilc_rs.sweep(
            model,
            r,
            laws,
            perturbations,
            TRIALS,
            x0=x0,
            tol=1e-3 * e0,
            mu=False,
            continuous_model=hssv.continuous_matrices(None, "physical"),
            progress=False,
        )
        seconds = time.perf_counter() - start
        assert len(result) == runs, (len(result), runs)
        rows.append({"work": f"sweep, {runs} runs (adaptive + NOILC)", "N": n, "poilc_rs": seconds})
    return rows


def rows_memory(n: int) -> list[dict[str, object]]:
    """Peak RSS of 300 trials at N = n in a fresh process (ru_maxrss after the run) above the
    resident set just before it (inputs built), in units of one N-vector of float64: O(N) means
    a small constant, whatever the number of trials."""
    out = subprocess.run([sys.executable, "-c", MEMORY_PROBE, str(n)], capture_output=True, text=True, check=True)
    before, after, elapsed, updates = out.stdout.split()
    growth = (int(after) - int(before)) * 1024
    vectors = growth / (8 * n)
    print(
        f"memory: 300 trials at N = {n}: {float(elapsed):.2f} s, peak RSS +{growth / 2**20:.1f} MiB "
        f"= {vectors:.1f} N-vectors ({updates} updates)"
    )
    return [
        {"work": "300 trials, peak RSS growth (N-vectors)", "N": n, "poilc_rs": float(elapsed), "n_vectors": vectors}
    ]


def print_table(rows: list[dict[str, object]]) -> None:
    columns = sorted(
        {k for r in rows for k in r} - {"work", "N", "n_vectors", "samples", "recursions"},
        key=lambda c: (c != "poilc_rs", c),
    )
    header = f"{'work':<34}{'N':>9}" + "".join(f"{c:>26}" for c in columns)
    print(header)
    for r in rows:
        base = r.get("poilc_rs")
        cells = []
        for c in columns:
            t = r.get(c)
            if t is None:
                cells.append(f"{'—':>26}")
            elif c == "poilc_rs" or not base:
                cells.append(f"{t * 1e3:>23.3f} ms")
            elif c == "bare G u":  # the ratio asked of a trial: its cost in bare products
                cells.append(f"{t * 1e3:>9.3f} ms (trial {base / t:>4.2f}×)")
            else:
                cells.append(f"{t * 1e3:>14.3f} ms ({t / base:>6.1f}×)")
        print(f"{r['work']:<34}{r['N']:>9}" + "".join(cells))


ROWS = (
    "floor",
    "operators",
    "spectral",
    "trials",
    "laws300",
    "convergence",
    "paper",
    "mimo",
    "laws",
    "constrained",
    "memory",
    "sweep",
)


def print_per_sample(rows: list[dict[str, object]]) -> None:
    """poilc_rs's time of every row that says how many samples it recurses (``samples``: N per
    trial, simulation or product), in ns a sample and as a multiple of the n = 2 latency floor;
    for a row that says how many recursions it needs (``recursions``, the laws' trials), also
    that multiple over the recursions (issue 19's target: at most 1.3)."""
    floor = next((r["poilc_rs"] for r in rows if r["work"] == "floor: latency n2" and r["N"] == FLOOR_SAMPLES), None)
    print(f"\n{'work':<58}{'N':>9}{'ns/sample':>12}{'× floor n2':>12}{'recursions':>12}{'× each':>9}")
    for r in rows:
        if "samples" not in r or r.get("poilc_rs") is None:
            continue
        ns = float(r["poilc_rs"]) / int(r["samples"]) * 1e9  # type: ignore[call-overload]
        multiple = ns / (float(floor) / FLOOR_SAMPLES * 1e9) if floor else None  # type: ignore[arg-type]
        ratio = f"{multiple:>12.2f}" if multiple is not None else f"{'—':>12}"
        recursions = r.get("recursions")
        each = ""
        if isinstance(recursions, int):
            each = f"{recursions:>12}" + (f"{multiple / recursions:>9.2f}" if multiple is not None else f"{'—':>9}")
        print(f"{r['work']:<58}{r['N']:>9}{ns:>12.2f}{ratio}{each}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000, 100_000, 1_000_000])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--json", help="write the rows and the machine to this file")
    parser.add_argument(
        "--rows",
        nargs="+",
        default=[row for row in ROWS if row != "sweep"],
        choices=list(ROWS),
    )
    parser.add_argument("--paper-sizes", type=int, nargs="+", default=[5000, 1_000_000])
    args = parser.parse_args(argv)
    load_before = os.getloadavg()
    rows: list[dict[str, object]] = []
    if "floor" in args.rows:
        rows += rows_floor()
    for n in args.sizes:
        if "operators" in args.rows:
            rows += rows_operators(n, args.repeat)
        if "spectral" in args.rows:
            rows += rows_spectral(n, args.repeat)
        if "trials" in args.rows:
            rows += rows_trials(n, args.repeat)
        if "laws300" in args.rows:
            rows += rows_laws300(n, args.repeat)
        if "convergence" in args.rows and n <= 100_000:
            rows += rows_convergence(n, args.repeat)
        if "mimo" in args.rows and n <= 100_000:
            rows += rows_mimo(n, args.repeat)
        if "laws" in args.rows and n <= 100_000:
            rows += rows_laws(n, args.repeat)
        if "constrained" in args.rows and n <= 100_000:
            rows += rows_constrained(n, args.repeat)
    if "paper" in args.rows:
        for n in args.paper_sizes:
            rows += rows_paper(n, args.repeat)
    if "memory" in args.rows:
        rows += rows_memory(max(args.sizes))
    if "sweep" in args.rows:
        rows += rows_sweep()
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, python {platform.python_version()}, numpy {np.__version__}"
    )
    load_after = os.getloadavg()
    print(f"load average (1, 5, 15 min): before {load_before}, after {load_after}")
    print_table(rows)
    print_per_sample(rows)
    if args.json:
        with open(args.json, "w") as fh:
            record = {"machine": platform.uname()._asdict(), "load": [load_before, load_after], "rows": rows}
            json.dump(record, fh, indent=2)


if __name__ == "__main__":
    main()
