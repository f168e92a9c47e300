"""``ConstrainedILC`` on multi-input multi-output plants (issue 16): the Rust QP (Clarabel on the
sparse state-space form, eq. C3 of ``rust/constrained/mod.rs``) against the dense NumPy QP of
``reference.constrained`` on random stable systems, matrix and per-channel weights, per-channel
limits, the norm-optimal limit case (``NormOptimalILC`` with the same Q, R), the learner, the
"infeasible" stop naming channel and sample, and bad input."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
import pytest
from helpers.constrained import reference_system, run_beside_the_dense_qp
from helpers.profiles import examples
from helpers.systems import random_stable_mimo
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from poilc_rs import reference

pytest.importorskip("clarabel")

LIMIT_ATOL = 1e-9


def _spd(rng: np.random.Generator, k: int, floor: float) -> np.ndarray:
    """A random symmetric positive definite k×k matrix, L Lᵀ + floor I."""
    L = rng.uniform(-1, 1, (k, k))
    return L @ L.T + floor * np.eye(k)


def _normalised(seed: int, order: int, m: int, p: int, direct: bool, n: int) -> poilc_rs.StateSpace:
    """A random stable m-input p-output plant scaled to Σ_k max|G_k| = 1 (data of order 1, as the
    SISO test normalises)."""
    A, B, C, D = random_stable_mimo(seed, order, m, p, 0.8, direct)
    gain = np.abs(D).max()
    power = np.eye(order)
    for _ in range(n):
        gain += np.abs(C @ power @ B).max()
        power = power @ A
    assume(gain > 1e-8)
    return poilc_rs.StateSpace(A, B, C / gain, D / gain)


def _signal(x: np.ndarray) -> np.ndarray:
    """(N, k) as the API takes it: (N,) for one channel."""
    return x[:, 0] if x.shape[1] == 1 else x


def _weights(kind: str, rng: np.random.Generator, n: int, k: int, base: float, run_in: bool) -> Any:
    if kind == "scalar":
        return base
    if kind == "per_channel":  # (N, k); N ≥ 3 > k, so never read as a matrix
        w = base * rng.uniform(0.5, 1.5, (n, k))
        if run_in:
            w[: n // 5] = 0.0  # a run-in window whose error is not weighed
        return w
    return base * _spd(rng, k, 0.3)


def _assert_limits(spec: dict[str, Any], u: np.ndarray, y: np.ndarray | None = None) -> None:
    assert np.all(u <= spec.get("u_max", np.inf) + LIMIT_ATOL)
    assert np.all(u >= spec.get("u_min", -np.inf) - LIMIT_ATOL)
    assert np.all(np.abs(np.diff(u, axis=0)) <= spec.get("du_max", np.inf) + LIMIT_ATOL)
    if y is not None:
        assert np.all(y <= spec.get("y_max", np.inf) + LIMIT_ATOL)
        assert np.all(y >= spec.get("y_min", -np.inf) - LIMIT_ATOL)


@settings(max_examples=examples(60), deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    order=st.integers(1, 3),
    m=st.sampled_from([1, 2]),
    p=st.sampled_from([1, 2]),
    direct=st.booleans(),
    n=st.integers(3, 60),
    q_kind=st.sampled_from(["scalar", "per_channel", "matrix"]),
    r_kind=st.sampled_from(["scalar", "per_channel", "matrix"]),
    input_weight=st.sampled_from([0.0, 0.05]),
    kinds=st.sets(st.sampled_from(["u", "du", "y"]), min_size=1),
)
def test_mimo_history_matches_the_dense_reference_and_respects_every_limit(
    seed, order, m, p, direct, n, q_kind, r_kind, input_weight, kinds
):
    plant = _normalised(seed, order, m, p, direct, n)
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None]
    r = 0.5 * np.sin(2 * np.pi * t / max(n, 8) + np.arange(p)[None, :])
    Q = _weights(q_kind, rng, n, p, 1.0, run_in=True)
    R = _weights(r_kind, rng, n, m, 0.1, run_in=False)
    spec: dict[str, Any] = {}
    if "u" in kinds:  # per channel for several inputs (m,), per sample for one (N,)
        spec.update(u_min=-0.5, u_max=0.4 + 0.2 * rng.random(m if m > 1 else n))
    if "du" in kinds:
        spec["du_max"] = _signal(np.full((n - 1, m), 0.2))
    if "y" in kinds:
        spec.update(y_min=np.full((n, p), -0.4) if p > 1 else -0.4, y_max=0.3)  # r reaches ±0.5
    law = poilc_rs.ConstrainedILC(Q=Q, R=R, input_weight=input_weight, **spec)
    trials = 3
    fast = run_beside_the_dense_qp(plant, _signal(r), law, trials)
    if fast is None:
        return
    u = fast.final_input.reshape(n, m)
    _assert_limits({k: np.reshape(v, (-1, m)) if np.ndim(v) else v for k, v in spec.items() if k[0] != "y"}, u)
    assert fast.outputs is not None
    y_spec = {k: v for k, v in spec.items() if k[0] == "y"}
    for y in fast.outputs[1:]:  # model = plant, no noise: the measured output is the prediction
        _assert_limits(y_spec, np.zeros(1), y)


@pytest.mark.parametrize(("m", "p", "form"), [(1, 2, "matrix"), (2, 1, "matrix"), (2, 2, "matrix"), (2, 2, "diag")])
def test_mimo_inactive_limits_give_the_weighted_norm_optimal_history(m, p, form):
    """Limits far outside the run's signals: NormOptimalILC's history with the same Q, R."""
    rng = np.random.default_rng(10 * m + p)
    A, B, C, D = random_stable_mimo(40 + m + p, 3, m, p, 0.8, False)
    plant = poilc_rs.StateSpace(A, B, C, D)
    n = 60
    r = np.cos(np.linspace(0, 3 * np.pi, n)[:, None] + np.arange(p)[None, :])
    if form == "matrix":
        Q, R = _spd(rng, p, 0.3), 0.2 * _spd(rng, m, 0.3)
        Q_no, R_no = Q, R
    else:  # (N, k) per sample and channel, the same as (N, k, k) diagonal matrices
        Q, R = rng.uniform(0.5, 1.5, (n, p)), rng.uniform(0.05, 0.5, (n, m))
        Q_no = np.einsum("tk,kl->tkl", Q, np.eye(p))
        R_no = np.einsum("tk,kl->tkl", R, np.eye(m))
    limits = dict(u_min=-1e3, u_max=1e3, du_max=1e3, y_min=-1e3, y_max=1e3)
    constrained = poilc_rs.ConstrainedILC(Q=Q, R=R, input_weight=0.01, **limits)
    norm_optimal = poilc_rs.NormOptimalILC(Q=Q_no, R=R_no, input_weight=0.01)
    a = poilc_rs.run_trials(plant, _signal(r), constrained, 8)
    b = poilc_rs.run_trials(plant, _signal(r), norm_optimal, 8)
    assert a.stop_reason == b.stop_reason == "trials"
    np.testing.assert_allclose(a.error_norm, b.error_norm, rtol=1e-7, atol=0)
    np.testing.assert_allclose(a.final_input, b.final_input, rtol=0, atol=1e-7 * np.max(np.abs(b.final_input)))


def _two_by_two() -> poilc_rs.StateSpace:
    A = np.array([[0.8, 0.1], [-0.1, 0.7]])
    return poilc_rs.StateSpace(A, np.array([[1.0, 0.2], [0.0, 1.0]]), np.array([[1.0, 0.0], [0.3, 1.0]]), 0.0)


def test_mimo_learner_runs_the_law_of_the_loop_and_meets_the_limits(tmp_path):
    plant = _two_by_two()
    n = 50
    r = np.stack([np.sin(np.linspace(0, 2 * np.pi, n)), 0.5 * np.cos(np.linspace(0, 2 * np.pi, n))], axis=1)
    spec = dict(u_min=np.array([-0.6, -0.3]), u_max=np.array([0.6, 0.3]), du_max=0.08, y_max=np.array([0.8, 0.4]))
    law = poilc_rs.ConstrainedILC(Q=np.array([[1.0, 0.2], [0.2, 0.5]]), R=np.full((n, 2), 0.1), **spec)
    history = poilc_rs.run_trials(plant, r, law, 5)
    assert history.stop_reason == "trials" and history.final_input.shape == (n, 2)
    learner = poilc_rs.Learner(plant, r, law)
    for j in range(5):
        u = learner.next_input()
        assert u.shape == (n, 2)
        _assert_limits(spec, u)
        record = learner.update(plant.simulate(u))
        assert record["error_norm"] == pytest.approx(history.error_norm[j], rel=1e-12)
        assert not record["limits_infeasible"] and record["message"] is None
        if j == 2:  # a saved learner goes on with the same law (its 2-D arrays) and input
            learner.save(tmp_path / "learner.npz")
            learner = poilc_rs.Learner.load(tmp_path / "learner.npz", plant)
            assert learner.law == law
    np.testing.assert_allclose(learner.next_input(), history.final_input, rtol=0, atol=1e-12)
    # A binding law: the limits changed the answer (the unconstrained update leaves them).
    free = poilc_rs.run_trials(plant, r, poilc_rs.ConstrainedILC(Q=law.Q, R=0.1), 5)
    assert np.abs(free.final_input).max(axis=0)[1] > 0.3 + 1e-3


def test_mimo_unreachable_output_limit_names_channel_and_sample():
    plant = _two_by_two()
    n = 20
    y_min = np.full((n, 2), -np.inf)
    y_min[7, 1] = 50.0  # far beyond what |u| ≤ 0.1 reaches
    law = poilc_rs.ConstrainedILC(R=0.1, u_min=-0.1, u_max=0.1, y_min=y_min)
    u0 = np.full((n, 2), 0.05)
    r = np.ones((n, 2))
    fast = poilc_rs.run_trials(plant, r, law, 5, u0=u0)
    dense = reference.run_trials(reference_system(plant), r, law, 5, u0=u0)
    assert fast.stop_reason == dense.stop_reason == "infeasible"
    assert fast.updates == 0
    np.testing.assert_array_equal(fast.final_input, u0)
    assert fast.message is not None and "y_min of output 1 at sample 7" in fast.message


@pytest.mark.parametrize(
    ("kwargs", "name", "error"),
    [
        (dict(Q=np.ones((2, 2, 3))), "Q", ValueError),
        (dict(R=np.array([[1.0, 0.5], [0.0, 1.0]])), "R", ValueError),
        (dict(Q=np.array([[1.0, 0.0], [0.0, -1.0]])), "Q", ValueError),
        (dict(R=np.ones((2, 2))), "R", ValueError),
        (dict(Q=np.full((5, 2), -1.0)), "Q", ValueError),
        (dict(R=np.array([[1.0, np.nan], [np.nan, 1.0]])), "R", ValueError),
        (dict(u_max=np.ones((2, 2, 2))), "u_max", ValueError),
        (dict(du_max=np.array([0.1, -0.1])), "du_max", ValueError),
        (dict(u_min=np.array([[0.0, 1.0]]), u_max=np.array([[0.5, 0.5]])), "u_min", ValueError),
    ],
)
def test_bad_mimo_law_is_named_when_made(kwargs, name, error):
    with pytest.raises(error, match=f"^{name}"):
        poilc_rs.ConstrainedILC(**kwargs)


def test_per_channel_limits_of_a_mimo_law_are_accepted_when_made():
    """1-D limits of m entries are per channel: no single-channel reading is forced on them."""
    law = poilc_rs.ConstrainedILC(R=0.1, u_max=[1.0, 2.0], du_max=[0.5, 0.5], y_max=[1.0, 2.0])
    assert law.u_max is not None and law.u_max.shape == (2,)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(Q=np.eye(3)), r"^Q: is a 3×3 matrix, expected 2×2"),
        (dict(R=np.ones((10, 3))), r"^R: has 3 columns"),
        (dict(u_max=np.ones(3)), r"^u_max: has 3 entries, expected one per channel"),
        (dict(du_max=np.ones((10, 2))), r"^du_max: has 10 rows, expected one per sample \(9\)"),
        (dict(y_min=np.zeros((10, 3))), r"^y_min: has 3 columns"),
    ],
)
def test_mimo_shapes_are_checked_against_the_model_when_run(kwargs, message):
    with pytest.raises(ValueError, match=message):
        poilc_rs.run_trials(_two_by_two(), np.ones((10, 2)), poilc_rs.ConstrainedILC(**kwargs), 2)
