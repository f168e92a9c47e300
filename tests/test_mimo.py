"""MIMO and time-varying plants (issue 14): the Rust plants and lifted operators against the dense
NumPy reference on random systems — Markov parameters, free responses, simulations, G @ U and
G.T @ E to 1e−10 relative — the block structure of G, the conversions from scipy and
python-control systems and transfer functions, and the gradient law's run on MIMO and LTV plants
against the reference loop."""

from __future__ import annotations

import control
import numpy as np
import poilc_rs
import pytest
import scipy.signal as signal
from helpers.histories import (
    assert_agrees_within_conditioning,
    assert_histories_agree,
    laws,
)
from helpers.profiles import examples
from helpers.systems import mimo_systems, random_stable_mimo, relative_error, time_varying_systems
from hypothesis import example, given, settings
from hypothesis import strategies as st
from poilc_rs import reference

TIGHT = 1e-10
EXAMPLES = examples(200)


def close(actual: np.ndarray, expected: np.ndarray) -> bool:
    return np.shape(actual) == np.shape(expected) and relative_error(actual, expected) <= TIGHT


@settings(max_examples=EXAMPLES)
@given(system=mimo_systems(), n=st.integers(1, 40), seed=st.integers(0, 2**32 - 1))
def test_mimo_plant_equals_the_reference(system, n, seed):
    A, B, C, D = system
    fast, slow = poilc_rs.StateSpace(A, B, C, D), reference.StateSpace(A, B, C, D)
    rng = np.random.default_rng(seed)
    m, p = B.shape[1], C.shape[0]
    x0, u, e = rng.standard_normal(A.shape[0]), rng.standard_normal((n, m)), rng.standard_normal((n, p))
    assert fast.relative_degree == slow.relative_degree
    assert close(fast.markov_parameters(n), slow.markov_parameters(n))
    assert close(fast.free_response(x0, n), slow.free_response(x0, n))
    assert close(fast.simulate(u if m > 1 else u[:, 0], x0), slow.simulate(u if m > 1 else u[:, 0], x0))
    G = poilc_rs.LiftedOperator.from_plant(fast, n)
    dense = slow.lifted_matrix(n)
    assert G.shape == dense.shape == (n * p, n * m)
    assert close(G @ u, (dense @ u.ravel()).reshape(n, p))
    assert close(G.T @ e, (dense.T @ e.ravel()).reshape(n, m))
    assert close(G.to_dense(), dense)
    for method in ("fft", "dense"):
        H = poilc_rs.LiftedOperator.from_markov(fast.markov_parameters(n), method=method)
        assert (H.inputs, H.outputs) == (m, p)
        assert close(H @ u, (dense @ u.ravel()).reshape(n, p))
        assert close(H.T @ e, (dense.T @ e.ravel()).reshape(n, m))


@settings(max_examples=EXAMPLES)
@given(system=time_varying_systems(), seed=st.integers(0, 2**32 - 1))
def test_time_varying_plant_equals_the_reference(system, seed):
    A, B, C, D = system
    try:
        slow = reference.TimeVaryingStateSpace(A, B, C, D)
        N = slow.horizon
    except ValueError:  # no response within n lags, or no sample left: refused by both
        with pytest.raises(ValueError):
            _ = poilc_rs.TimeVaryingStateSpace(A, B, C, D).horizon
        return
    fast = poilc_rs.TimeVaryingStateSpace(A, B, C, D)
    assert (fast.relative_degree, fast.horizon) == (slow.relative_degree, N)
    rng = np.random.default_rng(seed)
    m, p = B.shape[2], C.shape[1]
    x0, u, e = rng.standard_normal(A.shape[1]), rng.standard_normal((N, m)), rng.standard_normal((N, p))
    assert close(fast.free_response(x0), slow.free_response(x0))
    signal_u = u if m > 1 else u[:, 0]
    assert close(fast.simulate(signal_u, x0), slow.simulate(signal_u, x0))
    G = poilc_rs.LiftedOperator.from_plant(fast)
    assert G.is_time_varying and G.horizon == N
    dense = slow.lifted_matrix()
    assert close(G @ u, (dense @ u.ravel()).reshape(N, p))
    assert close(G.T @ e, (dense.T @ e.ravel()).reshape(N, m))
    assert close(G.to_dense(), dense)
    assert close(poilc_rs.LiftedOperator.from_plant(fast, method="dense").to_dense(), dense)


def test_block_layout_is_time_major():
    """Entry (i·p + r, k·m + c) of G is output r at sample i for input c at sample k."""
    A, B, C, D = random_stable_mimo(3, 3, 2, 3, 0.8, False)
    plant = poilc_rs.StateSpace(A, B, C, D)
    n = 6
    G = poilc_rs.LiftedOperator.from_plant(plant, n).to_dense()
    g = plant.markov_parameters(n)  # (n, p, m): g_1 = C B, g_2 = C A B, …
    assert np.allclose(g[1], C @ A @ B, rtol=1e-14, atol=1e-14)
    for i, k, r, c in [(0, 0, 2, 1), (4, 1, 0, 0), (5, 5, 1, 1), (3, 4, 0, 1)]:
        expected = g[i - k, r, c] if i >= k else 0.0
        assert G[i * 3 + r, k * 2 + c] == expected


def test_constant_time_varying_plant_is_the_invariant_one():
    A, B, C, D = random_stable_mimo(5, 3, 2, 2, 0.9, False)
    T = 30
    ltv = poilc_rs.TimeVaryingStateSpace(np.repeat(A[None], T, 0), B, C, D)
    assert ltv.horizon == T - 1  # relative degree 1
    lti = poilc_rs.LiftedOperator.from_plant(poilc_rs.StateSpace(A, B, C, D), T - 1)
    assert close(poilc_rs.LiftedOperator.from_plant(ltv).to_dense(), lti.to_dense())


def test_a_python_control_mimo_system_goes_in_unchanged():
    A, B, C, D = random_stable_mimo(7, 3, 2, 2, 0.8, True)
    sys = control.ss(A, B, C, D, 0.01)
    plant = poilc_rs.StateSpace(sys)
    assert (plant.inputs, plant.outputs, plant.dt) == (2, 2, 0.01)
    u = np.random.default_rng(0).standard_normal((50, 2))
    # python-control's forced response returns y(0) … y(N−1); with D ≠ 0 (l = 0) that is Y.
    response = control.forced_response(sys, T=np.arange(50) * 0.01, U=u.T)
    assert close(plant.simulate(u), response.outputs.T)


def test_transfer_functions_are_converted():
    tf = signal.TransferFunction([1.0, 0.5], [1.0, -0.9, 0.2], dt=0.1)
    plant = poilc_rs.StateSpace(tf)
    u = np.random.default_rng(1).standard_normal(40)
    _, y = signal.dlsim(tf, u)
    # dlsim returns y(0) … y(N−1); the lifted output starts at the relative degree l = 1.
    assert plant.relative_degree == 1
    assert close(plant.simulate(u)[:-1], y[1:, 0])
    ctf = control.tf(
        [[[1.0], [2.0]], [[1.0, 1.0], [3.0]]], [[[1.0, 0.5], [1.0, 0.2]], [[1.0, -0.3, 0.1], [1.0, 0.4]]], 0.1
    )
    mimo = poilc_rs.StateSpace(ctf)  # a 2×2 transfer matrix, realised entry by entry
    assert (mimo.inputs, mimo.outputs, mimo.dt) == (2, 2, 0.1)
    ud = np.random.default_rng(2).standard_normal((30, 2))
    # Each output is the sum of its row's entries driven by their inputs (scipy, entry by entry).
    expected = np.zeros((30, 2))
    for i in range(2):
        for j in range(2):
            entry = signal.dlti(ctf.num[i][j], ctf.den[i][j], dt=0.1)
            expected[:, i] += signal.dlsim(entry, ud[:, j])[1][:, 0]
    assert mimo.relative_degree == 1
    assert close(mimo.simulate(ud)[:-1], expected[1:])


@pytest.mark.parametrize("kind", ["mimo", "ltv"])
def test_gradient_law_runs_on_mimo_and_ltv_plants_like_the_reference(kind):
    rng = np.random.default_rng(3)
    if kind == "mimo":
        A, B, C, D = random_stable_mimo(11, 4, 2, 3, 0.9, False)
        model, slow_model, N = poilc_rs.StateSpace(A, B, C, D), reference.StateSpace(A, B, C, D), 40
        x0 = rng.standard_normal(4)
    else:
        from helpers.systems import random_stable_time_varying

        A, B, C, D = random_stable_time_varying(12, 41, 3, 2, 2, False)
        model, slow_model = poilc_rs.TimeVaryingStateSpace(A, B, C, D), reference.TimeVaryingStateSpace(A, B, C, D)
        N, x0 = model.horizon, rng.standard_normal(3)
    r = rng.standard_normal((N, model.outputs))
    disturbance = 0.1 * rng.standard_normal((N, model.outputs))
    law = poilc_rs.GradientPOILC(w=1e-3)
    kwargs = dict(x0=x0, trials=50, disturbance=disturbance)
    fast = poilc_rs.run_trials(model, r, law, **kwargs)
    slow = reference.run_trials(slow_model, r, law, **kwargs)
    assert fast.final_input.shape == (N, model.inputs) and fast.final_error.shape == (N, model.outputs)
    assert_histories_agree(fast, slow)
    assert fast.monotone


def test_disturbance_is_part_of_the_measured_output():
    """A disturbance D is what the plant adds each trial: Y_0 = G U_0 + d + D."""
    A, B, C, D = random_stable_mimo(13, 2, 2, 2, 0.7, False)
    plant = poilc_rs.StateSpace(A, B, C, D)
    N = 20
    dist = np.outer(np.arange(N), [1.0, -2.0])
    h = poilc_rs.run_trials(plant, np.zeros((N, 2)), poilc_rs.GradientPOILC(w=1.0), 0, disturbance=dist)
    assert np.array_equal(h.final_output, dist)


def test_learner_takes_mimo_measurements():
    A, B, C, D = random_stable_mimo(14, 3, 2, 2, 0.8, False)
    plant = poilc_rs.StateSpace(A, B, C, D)
    N = 25
    r = np.random.default_rng(4).standard_normal((N, 2))
    learner = poilc_rs.Learner(plant, r, poilc_rs.GradientPOILC(w=1e-2))
    history = poilc_rs.run_trials(plant, r, poilc_rs.GradientPOILC(w=1e-2), 5)
    for _ in range(5):
        u = learner.next_input()
        assert u.shape == (N, 2)
        learner.update(plant.simulate(u))
    assert np.array_equal(learner.next_input(), history.final_input)
    with pytest.raises(ValueError, match="measured_output"):
        learner.update(np.ones(N))


def test_an_unstable_plant_is_named_with_its_growth():
    plant = poilc_rs.StateSpace([[1.05]], [[1.0]], [[1.0]], 0.0)
    with pytest.warns(poilc_rs.UnstablePlantWarning, match=r"spectral radius of A = 1.05 > 1.*1e21"):
        poilc_rs.LiftedOperator.from_plant(plant, 1000)
    with pytest.warns(poilc_rs.UnstablePlantWarning):
        poilc_rs.run_trials(plant, np.ones(50), poilc_rs.GradientPOILC(w=1.0), 2)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        poilc_rs.LiftedOperator.from_plant(poilc_rs.StateSpace([[0.95]], [[1.0]], [[1.0]], 0.0), 1000)
        poilc_rs.LiftedOperator.from_plant(poilc_rs.StateSpace([[1.0]], [[1.0]], [[1.0]], 0.0), 1000)  # marginal


def test_cli_version():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "poilc_rs", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"poilc-rs {poilc_rs.__version__}"


@settings(max_examples=examples(60))
@example(law=poilc_rs.NormOptimalILC(w=1e-3), kind="ltv", channels=2, order=1, seed=0)  # ill-conditioned
@given(
    law=laws(),
    kind=st.sampled_from(["mimo", "ltv"]),
    channels=st.integers(1, 3),
    order=st.integers(1, 5),
    seed=st.integers(0, 2**32 - 1),
)
def test_every_law_on_square_mimo_and_ltv_plants_equals_the_reference(law, kind, channels, order, seed):
    """Every law, 50 trials, on m = p plants (the laws that add E_j to U_j need m = p), with
    noise per output entry and a disturbance: the histories agree as the SISO tests require —
    to RTOL, or in the trials where the reference itself is ill-conditioned to
    CONDITIONING_FACTOR × its rounding sensitivity (test_trials.py's rule)."""
    from helpers.systems import random_stable_time_varying
    from poilc_rs.laws import dense_constants

    rng = np.random.default_rng(seed)
    if kind == "mimo":
        A, B, C, D = random_stable_mimo(seed, order, channels, channels, 0.8, bool(seed % 2))
        fast, slow, N = poilc_rs.StateSpace(A, B, C, D), reference.StateSpace(A, B, C, D), 30
        dense = slow.lifted_matrix(N)
    else:
        A, B, C, D = random_stable_time_varying(seed, 31, order, channels, channels, bool(seed % 2))
        slow = reference.TimeVaryingStateSpace(A, B, C, D)
        try:
            N = slow.horizon
        except ValueError:
            return  # no response within n lags: refused (tested above)
        fast, dense = poilc_rs.TimeVaryingStateSpace(A, B, C, D), slow.lifted_matrix()
    r = rng.standard_normal((N, channels))
    x0 = rng.standard_normal(order)
    e0 = r.ravel() - np.ravel(slow.free_response(x0) if kind == "ltv" else slow.free_response(x0, N))
    kwargs = dict(
        x0=x0,
        trials=50,
        tol=1e-6 * float(np.linalg.norm(e0)),
        noise=poilc_rs.GaussianNoise(1e-4),
        seed=seed,
        disturbance=0.01 * rng.standard_normal((N, channels)),
        bounds=dense_constants(dense),
    )
    try:
        ours = poilc_rs.run_trials(fast, r if channels > 1 else r[:, 0], law, **kwargs)
    except (ValueError, FloatingPointError) as exc:  # e.g. a singular leading block: refused alike
        with pytest.raises(type(exc)):
            reference.run_trials(slow, r if channels > 1 else r[:, 0], law, **kwargs)
        return
    signal_r = r if channels > 1 else r[:, 0]

    def run_reference(data):
        matrices = data["plant"]
        plant = reference.StateSpace(*matrices) if kind == "mimo" else reference.TimeVaryingStateSpace(*matrices)
        return reference.run_trials(plant, data["r"], law, **{**kwargs, "x0": data["x0"]})

    problem = {"r": signal_r, "x0": x0, "plant": (A, B, C, D)}
    assert_agrees_within_conditioning(ours, run_reference, problem, seed)


@pytest.mark.parametrize(
    "law",
    [poilc_rs.PTypeILC(0.3 * np.eye(2)), poilc_rs.NormOptimalILC(Q=np.diag([1.0, 2.0]), R=0.5 * np.eye(2))],
    ids=["gain-matrix", "weight-matrices"],
)
def test_a_mimo_learner_with_array_fields_is_saved_and_restored(tmp_path, law):
    A, B, C, D = random_stable_mimo(15, 3, 2, 2, 0.8, False)
    plant = poilc_rs.StateSpace(A, B, C, D)
    r = np.random.default_rng(5).standard_normal((20, 2))
    learner = poilc_rs.Learner(plant, r, law)
    learner.update(plant.simulate(learner.next_input()))
    learner.save(tmp_path / "state.npz")
    restored = poilc_rs.Learner.load(tmp_path / "state.npz", plant)
    assert restored.trial == 1 and np.array_equal(restored.next_input(), learner.next_input())
    y = plant.simulate(learner.next_input())
    assert restored.update(y)["error_norm"] == learner.update(y)["error_norm"]
    assert np.array_equal(restored.next_input(), learner.next_input())  # the same law, restored
