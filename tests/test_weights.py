"""Error and change weights of the gradient-type laws and run-in windows (issue 15, item 5;
eqs. W1–W6 of rust/filters/weights.rs, T1 of rust/trials.rs): Rust against the dense reference
on random systems, the closed forms (a zero error weight hides its samples' error from the
update; weights of one are the unweighted law bit for bit), the model-free laws against their
model-based twins with the same weights, run-in windows in run_trials and the sweep, and the
Learner's saved state."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import poilc_rs
import pytest
from helpers.histories import assert_agrees_within_conditioning, in_weighted_norm
from helpers.systems import random_stable_system, stable_systems
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from poilc_rs import reference

TRIALS = 20


def _weights(n: int) -> Any:
    """(error_weight, change_weight): each None, a number or an (N,) array; error weights
    with zero windows, change weights > 0."""
    error = st.one_of(
        st.none(),
        st.floats(0.1, 5.0),
        arrays(np.float64, n, elements=st.sampled_from([0.0, 0.3, 1.0, 2.5])),
    )
    change = st.one_of(st.none(), st.floats(0.2, 5.0), arrays(np.float64, n, elements=st.floats(0.2, 5.0)))
    return st.tuples(error, change)


def _s2(plant: poilc_rs.StateSpace, n: int, error: Any, change: Any) -> float:
    """‖G‖² from (inputs, R) to (outputs, Q): ‖Q^½ G R^−½‖₂², the step bound of (W3)."""
    G = poilc_rs.LiftedOperator.from_plant(plant, n).to_dense()
    q = np.broadcast_to(1.0 if error is None else error, (n,))
    r = np.broadcast_to(1.0 if change is None else change, (n,))
    return float(np.linalg.norm(np.sqrt(q)[:, None] * G / np.sqrt(r)[None, :], 2) ** 2)


@settings(max_examples=60, deadline=None)
@given(system=stable_systems(max_order=4), n=st.integers(2, 50), data=st.data())
def test_weighted_gradient_laws_match_the_dense_reference(system: Any, n: int, data: Any) -> None:
    error, change = data.draw(_weights(n))
    which = data.draw(st.sampled_from(["fixed", "poilc", "free-fixed", "free-optimal"]))
    w = data.draw(st.sampled_from([0.0, 0.1, 2.0])) if which == "poilc" else None
    assume(_s2(poilc_rs.StateSpace(*system), n, error, change) > 1e-8)
    _check_weighted_gradient_law(system, n, error, change, which, w)


def test_an_optimal_step_at_the_weighted_rounding_floor_is_not_compared() -> None:
    """The case Hypothesis found: one error weight (2.5 at sample 14), whose error the first
    optimal step (M2) removes — e(14) = 0 exactly in Rust, −5.6e−17 in the reference, which then
    steps once more with the scale-invariant β = 19.47 — while the unweighted ‖E_j‖ stays at 5.56.
    Compared in the weighted norm the law minimises, the runs agree up to its floor."""
    system = tuple(np.array([[v]]) for v in (0.5, -0.13210486, 0.64042265, 0.10490012))
    n = 37
    error = np.zeros(n)
    error[14] = 2.5
    _check_weighted_gradient_law(system, n, error, None, "free-optimal", None)


def _check_weighted_gradient_law(system: Any, n: int, error: Any, change: Any, which: str, w: float | None) -> None:
    """Rust against the reference for one weighted gradient-type law, compared in the law's own
    weighted error norm (:func:`~helpers.histories.in_weighted_norm`)."""
    plant = poilc_rs.StateSpace(*system)
    s2 = _s2(plant, n, error, change)
    weights = {"error_weight": error, "change_weight": change}
    law: Any = {
        "fixed": lambda: poilc_rs.GradientILC(1.0 / s2, **weights),
        "poilc": lambda: poilc_rs.GradientPOILC(w=w, **weights),
        "free-fixed": lambda: poilc_rs.ModelFreeILC(1.0 / s2, **weights),
        "free-optimal": lambda: poilc_rs.ModelFreeILC(**weights),
    }[which]()
    r = np.sin(np.arange(n) * 0.3) + 0.5
    history = in_weighted_norm(poilc_rs.run_trials(plant, r, law, TRIALS, record_outputs=True), r, error)

    def run_reference(data: dict[str, Any]) -> Any:
        model = reference.StateSpace(*data["plant"])
        run = reference.run_trials(model, data["r"], law, TRIALS, record_outputs=True)
        return in_weighted_norm(run, data["r"], error)

    assert_agrees_within_conditioning(history, run_reference, {"r": r, "plant": system})


def test_weighted_conjugate_gradient_matches_the_reference() -> None:
    """(W6) over a few updates on a moderately conditioned plant (the CG iterates are
    reproducible only while conjugacy holds, see test_model_free)."""
    A, B, C, D = random_stable_system(3, 4, 0.8, False)
    plant = poilc_rs.StateSpace(A, B, C, D)
    n = 40
    rng = np.random.default_rng(1)
    error = np.where(np.arange(n) < 10, 0.0, rng.uniform(0.5, 2.0, n))
    change = rng.uniform(0.5, 2.0, n)
    law = poilc_rs.ModelFreeILC(method="conjugate-gradient", error_weight=error, change_weight=change)
    r = np.cos(np.arange(n) * 0.2)
    got = poilc_rs.run_trials(plant, r, law, 4)
    want = reference.run_trials(reference.StateSpace(A, B, C, D), r, law, 4)
    np.testing.assert_allclose(got.error_norm, want.error_norm, rtol=1e-9)
    np.testing.assert_allclose(got.beta, want.beta, rtol=1e-8)
    np.testing.assert_allclose(got.final_input, want.final_input, rtol=1e-8, atol=1e-12)


def _plant() -> poilc_rs.StateSpace:
    A, B, C, D = random_stable_system(4, 3, 0.85, False)
    return poilc_rs.StateSpace(A, B, C, D)


@pytest.mark.parametrize(
    "make",
    [
        lambda **w: poilc_rs.GradientILC(0.05, **w),
        lambda **w: poilc_rs.GradientILC(0.05, ([0.3], [1.0, -0.7]), **w),
        lambda **w: poilc_rs.GradientPOILC(w=0.3, **w),
        lambda **w: poilc_rs.ModelFreeILC(0.05, **w),
        lambda **w: poilc_rs.ModelFreeILC(**w),
        lambda **w: poilc_rs.ModelFreeILC(method="conjugate-gradient", **w),
    ],
)
def test_weights_of_one_are_the_unweighted_law_bit_for_bit(make: Any) -> None:
    """Q = R = 1 takes the weighted code path (Q E, R⁻¹, the weighted dot products), whose
    products and sums by 1 are exact: the history equals the unweighted law's bit for bit —
    and the default (None) is that law."""
    plant, n = _plant(), 120
    r = np.sin(np.arange(n) * 0.05)
    plain = poilc_rs.run_trials(plant, r, make(), 15)
    ones = poilc_rs.run_trials(plant, r, make(error_weight=np.ones(n), change_weight=1.0), 15)
    np.testing.assert_array_equal(plain.error_norm, ones.error_norm)
    np.testing.assert_array_equal(plain.final_input, ones.final_input)
    if plain.cost is not None:
        np.testing.assert_array_equal(plain.cost, ones.cost)
    assert make() == make(error_weight=None, change_weight=None)
    assert make(error_weight=np.ones(n)) != make()


@pytest.mark.parametrize("law", ["fixed", "poilc"])
def test_a_zero_error_weight_hides_that_windows_error_from_the_update(law: str) -> None:
    """The closed form of (W2): with Q_t = 0 on a window, G* E does not depend on E there, so
    two measurements that differ only inside the window give the same next input — and with
    Q = 1 outside, the fixed-step update is the unweighted one's for the error zeroed there."""
    plant, n = _plant(), 60
    window = slice(10, 30)
    q = np.ones(n)
    q[window] = 0.0
    make = {
        "fixed": lambda **w: poilc_rs.GradientILC(0.1, **w),
        "poilc": lambda **w: poilc_rs.GradientPOILC(w=0.2, **w),
    }[law]
    r = np.cos(np.arange(n) * 0.1)
    y = np.sin(np.arange(n) * 0.07)
    bumped = y.copy()
    bumped[window] += 3.0
    inputs = []
    for measured in (y, bumped):
        learner = poilc_rs.Learner(plant, r, make(error_weight=q))
        learner.update(measured)
        inputs.append(learner.next_input())
    np.testing.assert_array_equal(inputs[0], inputs[1])
    if law == "poilc":
        return  # its β weighs ‖G g‖²_Q too, which the unweighted law takes over every sample
    # The fixed step with Q = 1 outside the window is the unweighted update of the error
    # zeroed on the window by hand (the measurement set to r there).
    masked = y.copy()
    masked[window] = r[window]
    learner = poilc_rs.Learner(plant, r, make())
    learner.update(masked)
    np.testing.assert_allclose(inputs[0], learner.next_input(), rtol=1e-13, atol=1e-15)


def test_model_free_laws_with_weights_equal_their_model_based_twins() -> None:
    """(W5)–(W6) measured on the plant follow (W3), (W4) computed with the plant as model."""
    plant, n = _plant(), 150
    model = poilc_rs.StateSpace(0.9 * plant.A, plant.B, plant.C, plant.D)
    rng = np.random.default_rng(3)
    weights = {"error_weight": np.where(np.arange(n) < 20, 0.0, 1.5), "change_weight": rng.uniform(0.5, 2.0, n)}
    s2 = _s2(plant, n, weights["error_weight"], weights["change_weight"])
    r = np.sin(np.arange(n) * 0.05)
    pairs = [
        (poilc_rs.ModelFreeILC(1.2 / s2, **weights), poilc_rs.GradientILC(1.2 / s2, **weights)),
        (poilc_rs.ModelFreeILC(**weights), poilc_rs.GradientPOILC(w=0.0, **weights)),
    ]
    for free, twin in pairs:
        measured = poilc_rs.run_trials(model, r, free, TRIALS, plant=plant)
        computed = poilc_rs.run_trials(plant, r, twin, TRIALS)
        np.testing.assert_allclose(measured.error_norm, computed.error_norm, rtol=1e-10)
        np.testing.assert_allclose(measured.final_input, computed.final_input, rtol=1e-9, atol=1e-12)


def test_weighted_gradient_poilc_is_monotone_in_the_weighted_norm_and_reports_its_cost() -> None:
    """β of (W4) minimises ‖E_{j+1}‖²_Q + w β² for the exact model: ‖E‖_Q never grows, and the
    reported J is ‖E_{j+1}‖²_Q + w β² of the measured next error."""
    plant, n = _plant(), 80
    q = np.where(np.arange(n) < 15, 0.0, 2.0)
    law = poilc_rs.GradientPOILC(w=0.5, error_weight=q, change_weight=0.7)
    r = np.sin(np.arange(n) * 0.09)
    h = poilc_rs.run_trials(plant, r, law, 10, record_outputs=True)
    assert h.outputs is not None and h.cost is not None and h.beta is not None
    weighted = np.array([float((r - y) @ (q * (r - y))) for y in h.outputs])
    assert np.all(np.diff(weighted) <= 1e-12 * weighted[0])
    np.testing.assert_allclose(h.cost, weighted[1:] + 0.5 * h.beta**2, rtol=1e-12)


def test_weights_apply_to_every_channel_of_a_sample() -> None:
    """MIMO: an (N,) weight is the same number on every channel of its sample (Rust against
    the reference with a two-input, two-output plant)."""
    rng = np.random.default_rng(5)
    A = np.diag([0.5, 0.7, -0.3])
    B, C, D = rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), np.zeros((2, 2))
    plant = poilc_rs.StateSpace(A, B, C, D)
    n = 20
    r = np.stack([np.sin(np.arange(n) * 0.3), np.cos(np.arange(n) * 0.2)], axis=1)
    law = poilc_rs.GradientPOILC(w=0.1, error_weight=np.where(np.arange(n) < 5, 0.0, 1.0), change_weight=2.0)
    got = poilc_rs.run_trials(plant, r, law, 10)
    want = reference.run_trials(reference.StateSpace(A, B, C, D), r, law, 10)
    np.testing.assert_allclose(got.error_norm, want.error_norm, rtol=1e-10)
    np.testing.assert_allclose(got.final_input, want.final_input, rtol=1e-9, atol=1e-13)


def test_other_laws_take_no_gradient_weights() -> None:
    with pytest.raises(TypeError, match="error_weight"):
        poilc_rs.OwensFengPOILC(error_weight=1.0)  # type: ignore[call-arg]


def test_the_learner_saves_and_restores_the_weights(tmp_path: Path) -> None:
    plant, n = _plant(), 30
    law = poilc_rs.GradientPOILC(w=0.2, error_weight=np.linspace(0.0, 1.0, n), change_weight=0.5)
    r = np.sin(np.arange(n) * 0.2)
    learner = poilc_rs.Learner(plant, r, law)
    learner.update(plant.simulate(learner.next_input()))
    learner.save(tmp_path / "state.npz")
    restored = poilc_rs.Learner.load(tmp_path / "state.npz", plant)
    assert restored.law == law
    for other in (learner, restored):
        other.update(plant.simulate(other.next_input()))
    np.testing.assert_array_equal(learner.next_input(), restored.next_input())


# ---- run-in windows -----------------------------------------------------------------------


def _non_minimum_phase() -> poilc_rs.StateSpace:
    """A stable plant with a zero at z = 1.5: G(z) = (z − 1.5) / ((z − 0.5)(z − 0.3))."""
    import scipy.signal as sig

    return poilc_rs.StateSpace(sig.dlti([1.0, -1.5], [1.0, -0.8, 0.15], dt=1.0))


def test_with_run_in_builds_the_held_reference() -> None:
    command = np.r_[2.0, np.linspace(2.0, 3.0, 9)]
    run_in = poilc_rs.with_run_in(command, 4)
    assert run_in.horizon == 14 and run_in.samples == 4
    np.testing.assert_array_equal(run_in.signal, np.r_[np.full(4, 2.0), command])
    np.testing.assert_array_equal(run_in.command_part(run_in.signal), command)
    two = poilc_rs.with_run_in(np.stack([command, -command], axis=1), 2)
    assert two.signal.shape == (12, 2)
    np.testing.assert_array_equal(two.signal[:2], [[2.0, -2.0], [2.0, -2.0]])
    # The laws with an error weight get 0 over the run-in; the others are unchanged.
    law = run_in.law(poilc_rs.GradientPOILC())
    np.testing.assert_array_equal(law.error_weight, np.r_[np.zeros(4), np.ones(10)])
    law = run_in.law(poilc_rs.NormOptimalILC(Q=np.eye(1) * 2.0))
    assert law.Q.shape == (14, 1, 1) and np.all(law.Q[:4] == 0) and np.all(law.Q[4:] == 2.0)
    law = run_in.law(poilc_rs.ConstrainedILC(Q=np.arange(1.0, 11.0)))
    np.testing.assert_array_equal(law.Q, np.r_[np.zeros(4), np.arange(1.0, 11.0)])
    assert run_in.law(poilc_rs.OwensFengPOILC()) == poilc_rs.OwensFengPOILC()


@pytest.mark.parametrize(
    "law",
    [
        poilc_rs.GradientPOILC(w=0.0),
        poilc_rs.GradientILC(0.2),
        poilc_rs.NormOptimalILC(w=0.1),
        poilc_rs.ModelFreeILC(),
        poilc_rs.OwensFengPOILC(w=0.5),
        poilc_rs.ConstrainedILC(R=0.1, u_max=5.0),
    ],
    ids=lambda law: type(law).__name__,
)
def test_run_in_matches_the_reference_and_reports_the_command_norm(law: Any) -> None:
    plant = _non_minimum_phase()
    n, s = 40, 12
    command = np.sin(np.arange(n) * 0.15)
    run_in = poilc_rs.with_run_in(command, s)
    # Five updates for the constrained law: at a command error near 1e-9 (update 6) Clarabel
    # stops with a spurious "DualInfeasible" on this problem.
    trials = 5 if isinstance(law, poilc_rs.ConstrainedILC) else 8
    if isinstance(law, poilc_rs.ConstrainedILC):
        pytest.importorskip("clarabel")  # the reference solves its QP with the test extra
    got = poilc_rs.run_trials(plant, run_in, law, trials)
    want = reference.run_trials(reference.StateSpace(plant.A, plant.B, plant.C, plant.D), run_in, law, trials)
    assert got.run_in == want.run_in == s
    assert got.final_input.shape == (n + s,)
    np.testing.assert_allclose(got.error_norm, want.error_norm, rtol=1e-8, atol=1e-12 * want.error_norm[0])
    np.testing.assert_allclose(got.final_input, want.final_input, rtol=1e-7, atol=1e-10)
    # (T1): the reported norm is over the command samples of the final error.
    assert got.error_norm[-1] == pytest.approx(np.linalg.norm(got.final_error[s:]), rel=1e-12)
    assert got.error_norm[0] == pytest.approx(np.linalg.norm(command - plant.simulate(np.zeros(n + s))[s:]))


def test_a_run_in_lifts_the_plateau_of_a_non_minimum_phase_plant() -> None:
    """Without a run-in the norm-optimal error on a non-minimum-phase plant stalls on a
    plateau; with one the input starts before the command and the command's error falls far
    below it (the effect the run-in exists for)."""
    plant = _non_minimum_phase()
    n, s = 150, 40
    t = np.arange(n)
    command = np.where(t < 20, 0.0, 1.0) * np.sin(np.clip(t - 20, 0, None) * 0.05) ** 2
    law = poilc_rs.NormOptimalILC(w=1e-3)
    plain = poilc_rs.run_trials(plant, command, law, 200)
    with_run_in = poilc_rs.run_trials(plant, poilc_rs.with_run_in(command, s), law, 200)
    plain_ratio = plain.error_norm[-1] / plain.error_norm[0]
    run_in_ratio = with_run_in.error_norm[-1] / with_run_in.error_norm[0]
    assert run_in_ratio < 0.1 * plain_ratio, (plain_ratio, run_in_ratio)


def test_a_run_in_of_a_whole_horizon_weight_is_checked_and_kept() -> None:
    plant = _plant()
    run_in = poilc_rs.with_run_in(np.ones(10), 3)
    q = np.r_[np.zeros(3), np.linspace(1.0, 2.0, 10)]
    a = poilc_rs.run_trials(plant, run_in, poilc_rs.GradientPOILC(error_weight=q), 5)
    b = poilc_rs.run_trials(plant, run_in, poilc_rs.GradientPOILC(error_weight=q[3:]), 5)
    np.testing.assert_array_equal(a.error_norm, b.error_norm)


def test_the_sweep_takes_a_run_in() -> None:
    """Each sweep row is run_trials with the same run-in: its norms over the command."""
    plant = _non_minimum_phase()
    run_in = poilc_rs.with_run_in(np.sin(np.arange(30) * 0.2), 10)
    laws = [poilc_rs.GradientPOILC(w=0.0), poilc_rs.NormOptimalILC(w=0.1)]
    perturbations = np.array([[0.0, 0.0, 0.0], [0.05, -0.05, 0.0]])
    result = poilc_rs.sweep(plant, run_in, laws, perturbations, 6, mu=False, threads=1)
    twin = reference.sweep(
        reference.StateSpace(plant.A, plant.B, plant.C, plant.D), run_in, laws, perturbations, 6, mu=False
    )
    table = result.columns
    np.testing.assert_allclose(table["final_error"], twin.columns["final_error"], rtol=1e-8, atol=1e-12)
    for row in range(len(table["row"])):
        p, law = int(table["perturbation"][row]), laws[int(table["law"][row])]
        perturbed = poilc_rs.perturb_plant(plant, *perturbations[p], domain="discrete")
        h = poilc_rs.run_trials(plant, run_in, law, 6, plant=perturbed)
        assert table["initial_error"][row] == pytest.approx(h.error_norm[0], rel=1e-12)
        assert table["final_error"][row] == pytest.approx(h.error_norm[-1], rel=1e-12)
