"""Threads: eight different computations running at once in Python threads (the core releases
the GIL) give bit-for-bit the results of running them one by one, and the GIL really is
released while the core works. No timings are asserted."""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import poilc_rs
from poilc_rs import hssv

N = 2000
TRIALS = 150


def _indefinite() -> poilc_rs.StateSpace:
    return hssv.model("paper-consistent", dt=1e-3)


def _positive() -> poilc_rs.StateSpace:
    return hssv.model("physical", dt=1e-3)


def _reference(n: int = N) -> np.ndarray:
    t = np.arange(1, n + 1) * 1e-3
    return 0.2 * (1 + np.sin(2 * np.pi * t / 0.5 - np.pi / 2))


def _history(h: poilc_rs.TrialHistory) -> dict[str, Any]:
    names = (
        "error_norm",
        "beta",
        "rho_squared",
        "cost",
        "f",
        "psi",
        "phi",
        "ratio",
        "lemma_held",
        "theorem_held",
        "final_input",
        "final_output",
        "final_error",
        "outputs",
    )
    out: dict[str, Any] = {k: getattr(h, k) for k in names}
    out["stop_reason"] = h.stop_reason
    return out


def model_free_gaussian() -> dict[str, Any]:
    """Each experiment of a model-free update has its own draw (eq. N1): still bit for bit."""
    law = poilc_rs.ModelFreeILC(method="conjugate-gradient")
    history = poilc_rs.run_trials(
        _positive(), _reference(), law, TRIALS, x0=[0.0, 0.1], noise=poilc_rs.GaussianNoise(1e-4), seed=11
    )
    return {**_history(history), "experiments": history.experiments}


def owens_feng_gaussian() -> dict[str, Any]:
    law = poilc_rs.OwensFengPOILC(w=0.5)
    return _history(
        poilc_rs.run_trials(
            _positive(), _reference(), law, TRIALS, x0=[0.0, 0.1], noise=poilc_rs.GaussianNoise(1e-4), seed=11
        )
    )


def adaptive_mismatch() -> dict[str, Any]:
    model = _indefinite()
    plant = poilc_rs.perturb_plant(model, 0.05, -0.05, 0.02, domain="discrete")
    law = poilc_rs.AdaptiveWeightPOILC(w=1.0, psi="model")
    return _history(poilc_rs.run_trials(model, _reference(), law, TRIALS, plant=plant, bounds=(4.0e4, 805.0, -9.0)))


def gradient_sinusoid() -> dict[str, Any]:
    law = poilc_rs.GradientPOILC(w=1.0, u_max=0.5)
    noise = poilc_rs.SinusoidNoise(0.01, 0.013, 0.4, 0.7)
    return _history(poilc_rs.run_trials(_indefinite(), _reference(), law, TRIALS, noise=noise, record_outputs=True))


def norm_optimal_effort() -> dict[str, Any]:
    law = poilc_rs.NormOptimalILC(w=1.0, input_weight=1e-3, u_max=0.1)
    return _history(poilc_rs.run_trials(_indefinite(), _reference(), law, TRIALS, x0=[0.0, 0.1]))


def ptype_per_trial_noise() -> dict[str, Any]:
    rng = np.random.default_rng(3)
    noise = 1e-3 * rng.standard_normal((TRIALS + 1, N))
    G = poilc_rs.LiftedOperator.from_markov(_positive().markov_parameters(N), method="fft")
    return _history(poilc_rs.run_trials(G, _reference(), poilc_rs.PTypeILC(gain=0.01), TRIALS, noise=noise))


def _triple(b: poilc_rs.Bracket) -> tuple:
    return (b.estimate, b.lower, b.upper)


def bounds_matrix_free() -> dict[str, Any]:
    G = poilc_rs.LiftedOperator.from_plant(_indefinite(), 1500)
    b = poilc_rs.spectral_bounds(G, method="matrix-free")
    return {
        "s2": _triple(b.s2),
        "lambda_max": _triple(b.lambda_max),
        "lambda_min": _triple(b.lambda_min),
        "definiteness": b.definiteness,
        "applications": b.operator_applications,
    }


def operator_products() -> dict[str, Any]:
    n = 200_000
    rng = np.random.default_rng(5)
    v = rng.standard_normal(n)
    G = poilc_rs.LiftedOperator.from_plant(_positive(), n)
    F = poilc_rs.LiftedOperator.from_markov(_positive().markov_parameters(4096), method="fft")
    w = v[:4096]
    return {"Gv": G @ v, "GTv": G.T @ v, "Fv": F @ w, "FTv": F.T @ w}


def uncertainty() -> dict[str, Any]:
    model = _positive()
    perturbed = poilc_rs.perturb_plant(model, 0.1, -0.1, 0.05, domain="discrete")
    mu = poilc_rs.uncertainty_measure(model, perturbed, 1000, method="matrix-free")
    return {"mu": _triple(mu.mu), "p": mu.p}


CASES: list[Callable[[], dict[str, Any]]] = [
    owens_feng_gaussian,
    model_free_gaussian,
    adaptive_mismatch,
    gradient_sinusoid,
    norm_optimal_effort,
    ptype_per_trial_noise,
    bounds_matrix_free,
    operator_products,
    uncertainty,
]


def _assert_identical(a: dict[str, Any], b: dict[str, Any], name: str) -> None:
    assert a.keys() == b.keys(), name
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            # bit-for-bit: same shape, same bits (NaN-free by construction)
            assert np.asarray(x).tobytes() == np.asarray(y).tobytes(), (name, key)
            assert np.asarray(x).shape == np.asarray(y).shape, (name, key)
        else:
            assert x == y, (name, key)


def test_eight_threads_give_the_serial_results_bit_for_bit():
    serial = [case() for case in CASES]
    for order in (list(range(len(CASES))), [7, 3, 8, 5, 1, 6, 0, 4, 2]):
        with ThreadPoolExecutor(max_workers=8) as pool:
            futures = {i: pool.submit(CASES[i]) for i in order}
            threaded = {i: f.result() for i, f in futures.items()}
        for i, case in enumerate(CASES):
            _assert_identical(threaded[i], serial[i], case.__name__)


def test_the_same_objects_shared_by_threads_give_identical_results():
    """One StateSpace, one LiftedOperator and one law object used by all threads at once:
    nothing in them is mutated by a run."""
    plant = _indefinite()
    G = poilc_rs.LiftedOperator.from_plant(plant, N)
    law = poilc_rs.GradientPOILC(w=0.3)
    r = _reference()

    def work(seed: int) -> dict[str, Any]:
        h = poilc_rs.run_trials(
            G,
            r,
            law,
            60,
            plant=plant,
            x0=None if seed % 2 else [0.0, 0.1],
            noise=poilc_rs.GaussianNoise(1e-5),
            seed=seed,
        )
        return _history(h)

    serial = [work(s) for s in range(8)]
    with ThreadPoolExecutor(max_workers=8) as pool:
        threaded = list(pool.map(work, range(8)))
    for s in range(8):
        _assert_identical(threaded[s], serial[s], f"seed {s}")


def test_the_gil_is_released_while_the_core_runs():
    """Deterministic in the failure case. The switch interval is set far longer than the work,
    so the interpreter never forces a thread to give up the GIL: a worker that kept the GIL
    inside the core would run from ``entered`` to ``left`` without the main thread executing a
    single bytecode, and the main thread would find ``left`` already set. With the GIL released
    inside the core, the main thread runs while the worker is still in its first call (which
    takes far longer than a thread wake-up), and then blocks in ``join`` (releasing the GIL)."""
    plant = _positive()
    n = 3_000_000
    core = poilc_rs.LiftedOperator.from_plant(plant, n)._core  # no NumPy call (which may drop the GIL) in between
    u = np.ones(n)
    entered, left = threading.Event(), threading.Event()

    def work() -> None:
        entered.set()
        for _ in range(30):  # ~0.3 s in the core: ample time for the main thread to wake
            core.matvec(u)
        left.set()

    old = sys.getswitchinterval()
    sys.setswitchinterval(30.0)
    try:
        thread = threading.Thread(target=work)
        thread.start()
        entered.wait()
        ran_while_the_core_worked = not left.is_set()
        thread.join()
    finally:
        sys.setswitchinterval(old)
    assert ran_while_the_core_worked
