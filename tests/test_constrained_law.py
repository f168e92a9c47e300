"""``ConstrainedILC`` as a law (issue 16): the Rust trial loop, learner and sweep against the
NumPy reference loop, whose update is the same QP (eq. C1) solved densely by the ``clarabel``
Python package (``reference.constrained``); limits, the norm-optimal limit case, the
"infeasible" stop and bad input."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
import pytest
from helpers.constrained import HISTORY_RTOL, reference_system, run_beside_the_dense_qp
from helpers.profiles import examples
from helpers.systems import stable_systems
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from poilc_rs import reference

pytest.importorskip("clarabel")

LIMIT_ATOL = 1e-9


def _first_order(a: float) -> tuple[np.ndarray, ...]:
    """The first-order plant x⁺ = a x − 0.13210486 u, y = 0.64042265 x of the examples below."""
    return (np.array([[a]]), np.array([[-0.13210486]]), np.array([[0.64042265]]), np.array([[0.0]]))


def _limits(kinds: set[str], n: int, rng: np.random.Generator, scale: float) -> dict[str, Any]:
    """Input, rate and output limits that bind on a typical run (per-sample for some)."""
    spec: dict[str, Any] = {}
    if "u" in kinds:
        spec.update(u_min=-0.5 * scale, u_max=scale * (0.4 + 0.2 * rng.random(n)))
    if "du" in kinds:
        spec["du_max"] = 0.2 * scale
    if "y" in kinds:
        spec.update(y_min=-0.4, y_max=0.3)  # r reaches ±0.5: both bind
    return spec


def _assert_limits(spec: dict[str, Any], u: np.ndarray, y: np.ndarray | None = None) -> None:
    assert np.all(u <= spec.get("u_max", np.inf) + LIMIT_ATOL)
    assert np.all(u >= spec.get("u_min", -np.inf) - LIMIT_ATOL)
    assert np.all(np.abs(np.diff(u)) <= spec.get("du_max", np.inf) + LIMIT_ATOL)
    if y is not None:
        assert np.all(y <= spec.get("y_max", np.inf) + LIMIT_ATOL)
        assert np.all(y >= spec.get("y_min", -np.inf) - LIMIT_ATOL)


@settings(max_examples=examples(150), deadline=None)
@given(
    system=stable_systems(max_order=4),
    n=st.one_of(st.integers(2, 40), st.integers(41, 300)),
    seed=st.integers(0, 2**32 - 1),
    R=st.sampled_from([0.1, 1.0]),
    input_weight=st.sampled_from([0.0, 0.05]),
    kinds=st.sets(st.sampled_from(["u", "du", "y"]), min_size=1),
)
# Found by this test: the interior-point answer alone was 2e-6 from the QP's minimiser, and the
# polish's first guess of the active set was wrong (rust/constrained/riccati.rs, eq. R8).
@example(system=_first_order(0.25), n=5, seed=0, R=0.1, input_weight=0.0, kinds={"u", "du", "y"})
@example(system=_first_order(0.125), n=10, seed=0, R=0.1, input_weight=0.0, kinds={"u", "du", "y"})
@example(system=_first_order(0.125), n=41, seed=0, R=0.1, input_weight=0.0, kinds={"u", "du", "y"})
def test_history_matches_the_dense_reference_and_respects_every_limit(system, n, seed, R, input_weight, kinds):
    # Normalised to Σ|g_k| = 1 (so |y| ≤ max|u|): both solvers then see data of order 1 (the
    # dense oracle at its 1e-12 tolerances stalls on inputs of 1e3 against a gain of 1e-3).
    A, B, C, D = system
    gain = np.abs(poilc_rs.StateSpace(A, B, C, D).markov_parameters(n)).sum()
    assume(gain > 1e-8)
    plant = poilc_rs.StateSpace(A, B, C / gain, D / gain)
    rng = np.random.default_rng(seed)
    r = np.sin(2 * np.pi * np.arange(n) / max(n, 8)) * 0.5
    Q = np.where(np.arange(n) < n // 5, 0.0, 1.0)  # a run-in window whose error is not weighed
    spec = _limits(kinds, n, rng, scale=1.0)
    law = poilc_rs.ConstrainedILC(Q=Q, R=R, input_weight=input_weight, **spec)
    trials = 3
    fast = run_beside_the_dense_qp(plant, r, law, trials)
    if fast is None:
        return
    # Model = plant, no noise: the measured Y_{j+1} is the prediction the limits bound.
    assert fast.outputs is not None
    _assert_limits(spec, fast.final_input)
    for y in fast.outputs[1:]:
        _assert_limits({k: v for k, v in spec.items() if k.startswith("y")}, np.zeros(1), y)


def test_learner_runs_the_law_of_the_loop_and_every_input_meets_the_limits(tmp_path):
    plant = poilc_rs.StateSpace(np.array([[0.9, 0.2], [-0.1, 0.7]]), [0.0, 1.0], [1.0, 0.5], 0.0)
    n = 80
    r = np.sin(np.linspace(0, 2 * np.pi, n))
    spec = dict(u_min=-0.6, u_max=0.6, du_max=0.08, y_max=0.8)
    law = poilc_rs.ConstrainedILC(R=0.1, **spec)
    history = poilc_rs.run_trials(plant, r, law, 5)
    learner = poilc_rs.Learner(plant, r, law)
    for j in range(5):
        u = learner.next_input()
        _assert_limits(spec, u)
        record = learner.update(plant.simulate(u))
        assert record["error_norm"] == pytest.approx(history.error_norm[j], rel=1e-12)
        assert record["cost"] == pytest.approx(history.cost[j], rel=1e-12)
        assert not record["limits_infeasible"] and record["message"] is None
        if j == 2:  # a saved learner goes on with the same law and input
            learner.save(tmp_path / "learner.npz")
            learner = poilc_rs.Learner.load(tmp_path / "learner.npz", plant)
            assert learner.law == law
    np.testing.assert_allclose(learner.next_input(), history.final_input, rtol=0, atol=1e-12)
    # The reference learner: the same records to the QP's accuracy.
    twin = reference.Learner(reference_system(plant), r, law)
    for j in range(5):
        record = twin.update(plant.simulate(twin.next_input()))
        assert record["error_norm"] == pytest.approx(history.error_norm[j], rel=HISTORY_RTOL)


@pytest.mark.parametrize(("R", "input_weight"), [(0.3, 0.0), (0.05, 0.01)])
def test_inactive_limits_give_norm_optimal_history(R, input_weight):
    """Limits far outside the run's signals (and a per-sample Q, R): NormOptimalILC's history."""
    plant = poilc_rs.StateSpace(np.array([[0.8, 0.3], [-0.2, 0.6]]), [0.0, 1.0], [1.0, 0.4], 0.0)
    n = 150
    r = np.cos(np.linspace(0, 3 * np.pi, n))
    Q = np.linspace(0.5, 1.5, n)
    limits = dict(u_min=-1e3, u_max=1e3, du_max=1e3, y_min=-1e3, y_max=1e3)
    constrained = poilc_rs.ConstrainedILC(Q=Q, R=R, input_weight=input_weight, **limits)
    norm_optimal = poilc_rs.NormOptimalILC(Q=Q, R=np.full(n, R), input_weight=input_weight)
    a = poilc_rs.run_trials(plant, r, constrained, 8)
    b = poilc_rs.run_trials(plant, r, norm_optimal, 8)
    assert a.stop_reason == b.stop_reason == "trials"
    np.testing.assert_allclose(a.error_norm, b.error_norm, rtol=HISTORY_RTOL, atol=0)
    np.testing.assert_allclose(a.final_input, b.final_input, rtol=0, atol=HISTORY_RTOL * np.max(np.abs(b.final_input)))


@settings(max_examples=examples(50), deadline=None)
@given(system=stable_systems(max_order=3), n=st.integers(5, 120), margin=st.floats(0.1, 2.0))
def test_unreachable_output_limits_stop_as_infeasible(system, n, margin):
    """y_min above what any |u| ≤ u_max reaches at one sample: both loops stop at once, with
    U_0 kept and the limits named; nothing is clipped."""
    plant = poilc_rs.StateSpace(*system)
    markov = plant.markov_parameters(n)
    reach = 0.5 * np.abs(markov).sum()  # max |y(t)| over |u| ≤ 0.5 (x0 = 0)
    y_min = np.full(n, -np.inf)
    y_min[n // 2] = reach + margin
    law = poilc_rs.ConstrainedILC(R=0.1, u_min=-0.5, u_max=0.5, y_min=y_min)
    r = np.ones(n)
    u0 = np.full(n, 0.1)
    fast = poilc_rs.run_trials(plant, r, law, 5, u0=u0)
    dense = reference.run_trials(reference_system(plant), r, law, 5, u0=u0)
    assert fast.stop_reason == dense.stop_reason == "infeasible"
    assert fast.updates == 0
    np.testing.assert_array_equal(fast.final_input, u0)
    assert fast.message is not None and "y_min" in fast.message
    learner = poilc_rs.Learner(plant, r, law, u0=u0)
    record = learner.update(plant.simulate(u0))
    assert record["limits_infeasible"] and "y_min" in record["message"]
    assert learner.trial == 0
    np.testing.assert_array_equal(learner.next_input(), u0)


def test_sweep_runs_the_law_and_codes_infeasible():
    plant = poilc_rs.StateSpace(np.array([[0.7]]), [1.0], [1.0], 0.0)
    n = 30
    r = np.sin(np.linspace(0, np.pi, n))
    feasible = poilc_rs.ConstrainedILC(R=0.1, u_min=-0.2, u_max=0.2)
    infeasible = poilc_rs.ConstrainedILC(R=0.1, u_min=-0.2, u_max=0.2, y_min=10.0)
    perturbations = np.array([[0.0, 0.0, 0.0], [0.1, -0.1, 0.05]])
    result = poilc_rs.sweep(plant, r, [feasible, infeasible], perturbations, 4, mu=False)
    assert list(result.stop_reason) == ["trials", "infeasible", "trials", "infeasible"]
    alone = poilc_rs.run_trials(plant, r, feasible, 4)
    assert result.columns["final_error"][0] == pytest.approx(alone.error_norm[-1], rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "name", "error"),
    [
        (dict(u_min=1.0, u_max=0.0), "u_min", ValueError),
        (dict(y_min=np.array([0.0, 2.0]), y_max=np.array([1.0, 1.0])), "y_min", ValueError),
        (dict(du_max=-0.1), "du_max", ValueError),
        (dict(Q=-1.0), "Q", ValueError),
        (dict(R=-0.5), "R", ValueError),
        (dict(R=0.0), "R", ValueError),
        (dict(input_weight=-1.0), "input_weight", ValueError),
        (dict(u_max="big"), "u_max", TypeError),
        (dict(y_max=np.ones((2, 2, 2))), "y_max", ValueError),
        (dict(u_max=np.array([1.0, np.nan])), "u_max", ValueError),
        (dict(Q=None), "Q", TypeError),
    ],
)
def test_bad_law_is_named_when_made(kwargs, name, error):
    with pytest.raises(error, match=f"^{name}"):
        poilc_rs.ConstrainedILC(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [(dict(u_max=np.ones(5)), "u_max"), (dict(du_max=np.ones(10)), "du_max"), (dict(Q=np.ones(3)), "Q")],
)
def test_limits_of_the_wrong_length_are_named_when_run(kwargs, name):
    plant = poilc_rs.StateSpace(np.array([[0.5]]), [1.0], [1.0], 0.0)
    with pytest.raises(ValueError, match=f"^{name}: has"):
        poilc_rs.run_trials(plant, np.ones(10), poilc_rs.ConstrainedILC(**kwargs), 2)


def test_a_markov_model_is_named():
    # (A MIMO model is solved since the MIMO QP: tests/test_constrained_mimo.py.)
    markov = poilc_rs.LiftedOperator.from_markov(0.5 ** np.arange(10))
    with pytest.raises(ValueError, match=r"^model: ConstrainedILC needs a state-space model"):
        poilc_rs.run_trials(markov, np.ones(10), poilc_rs.ConstrainedILC(), 2)
