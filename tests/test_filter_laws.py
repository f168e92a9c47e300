"""The filter laws of issue 15 (FilteredILC with its P- and PD-type shorthands, InverseModelILC,
GradientILC): Rust against the dense NumPy reference on random systems, the closed forms each
law promises, the conventions (lead, Q order, the MathWorks PD formula), save/load, the sweep,
and bad input named by argument."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
import pytest
import scipy.signal as sig
from helpers.filter_laws import filter_laws, inverse_radius
from helpers.histories import assert_agrees_within_conditioning
from helpers.systems import random_stable_system, stable_systems
from hypothesis import given, settings
from hypothesis import strategies as st
from poilc_rs import reference

TRIALS = 50


@settings(max_examples=60, deadline=None)
@given(system=stable_systems(max_order=4), n=st.integers(2, 60), data=st.data())
def test_filter_laws_match_the_dense_reference(system: Any, n: int, data: Any) -> None:
    plant = poilc_rs.StateSpace(*system)
    G = poilc_rs.LiftedOperator.from_plant(plant, n)
    s2 = float(np.linalg.norm(G.to_dense(), 2) ** 2)
    if s2 < 1e-8:
        return  # a (numerically) zero G: nothing to learn through
    law = data.draw(filter_laws(n, s2))
    r = np.sin(np.arange(n) * 0.3) + 0.5
    if isinstance(law, poilc_rs.InverseModelILC) and inverse_radius(plant) > 1 - 1e-3:
        # the core refuses a (nearly) non-minimum-phase model, naming it; the margin around
        # the unit circle keeps the test away from the boundary where the two eigen-solvers
        # may round to opposite sides
        if inverse_radius(plant) > 1 + 1e-3:
            with pytest.raises(ValueError, match=r"^model: "):
                poilc_rs.run_trials(plant, r, law, TRIALS)
        return
    history = poilc_rs.run_trials(plant, r, law, TRIALS)

    def run_reference(data: dict[str, Any]) -> Any:
        return reference.run_trials(reference.StateSpace(*data["plant"]), data["r"], law, TRIALS)

    assert_agrees_within_conditioning(history, run_reference, {"r": r, "plant": system})


def _plant() -> poilc_rs.StateSpace:
    return poilc_rs.StateSpace(*random_stable_system(3, 3, 0.8, False))


def test_inverse_model_with_the_exact_model_scales_the_error_by_one_minus_gain() -> None:
    plant = poilc_rs.StateSpace([[0.5, 0.1], [0.0, 0.3]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0)
    r = np.sin(np.arange(300) * 0.05)
    gain = 0.6
    history = poilc_rs.run_trials(plant, r, poilc_rs.InverseModelILC(gain), 8)
    np.testing.assert_allclose(history.ratio, 1.0 - gain, rtol=1e-9)  # E_{j+1} = (1 − γ) E_j
    np.testing.assert_array_equal(history.beta, gain)


def test_gradient_step_below_two_over_s2_is_monotone_and_records_the_step() -> None:
    plant = _plant()
    n = 400
    s2 = poilc_rs.spectral_bounds(poilc_rs.LiftedOperator.from_plant(plant, n)).s2.upper
    step = 1.5 / s2
    history = poilc_rs.run_trials(plant, np.ones(n), poilc_rs.GradientILC(step), 40)
    assert history.theorem_held.all()  # ‖I − β GGᵀ‖ < 1 for 0 < β < 2/‖G‖²
    np.testing.assert_array_equal(history.beta, step)
    diverging = poilc_rs.run_trials(plant, np.ones(n), poilc_rs.GradientILC(2.5 / s2), 40)
    assert not diverging.theorem_held.all()


def test_p_type_shorthand_is_the_ptype_law() -> None:
    plant = _plant()
    r = np.cos(np.arange(120) * 0.1)
    gain = 0.3 / float(plant.markov_parameters(1)[0])
    filtered = poilc_rs.run_trials(plant, r, poilc_rs.FilteredILC.p_type(gain), 30)
    ptype = poilc_rs.run_trials(plant, r, poilc_rs.PTypeILC(gain), 30)
    np.testing.assert_allclose(filtered.error_norm, ptype.error_norm, rtol=1e-12)
    np.testing.assert_allclose(filtered.final_input, ptype.final_input, rtol=1e-12, atol=1e-14)


def _one_update(law: Any, plant: poilc_rs.StateSpace, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E_0, U_1) of one update from U_0 = 0."""
    history = poilc_rs.run_trials(plant, r, law, 1, record_outputs=True)
    assert history.outputs is not None
    return r - history.outputs[0], history.final_input


def test_pd_type_is_the_mathworks_formula_with_lead() -> None:
    """u_1(t) = k_p E(t + lead) + k_d (E(t + lead) − E(t + lead − 1)), E(−1) = 0, and the last
    `lead` samples zero (eq. P1), written out by hand."""
    plant = _plant()
    r = np.sin(np.arange(50) * 0.2) + 0.1
    kp, kd = 0.4, 0.25
    for lead in (0, 1, 3):
        e, u1 = _one_update(poilc_rs.FilteredILC.pd_type(kp, kd, lead=lead), plant, r)
        padded = np.r_[0.0, e, np.zeros(lead)]  # padded[k + 1] = E(k), E(−1) = 0
        t = np.arange(len(e))
        shifted, previous = padded[t + lead + 1], padded[t + lead]
        expected = kp * shifted + kd * (shifted - previous)
        expected[len(e) - lead :] = 0.0
        np.testing.assert_allclose(u1, expected, rtol=1e-12, atol=1e-14)


def test_zero_phase_q_is_forward_backward_filtering_from_zero_states() -> None:
    """Q applied by scipy.signal.lfilter forward and backward (zero initial states), in both
    orders, gives the core's update; the two orders differ at the ends."""
    plant = _plant()
    r = np.sin(np.arange(80) * 0.15)
    b, a = [0.3], [1.0, -0.7]  # Q(z) = 0.3 / (z − 0.7): descending powers of z, one-sample delay
    bz = [0.0, 0.3]  # the same Q as lfilter's polynomials in z⁻¹
    gain = 0.2 / float(plant.markov_parameters(1)[0])
    updates = {}
    for order in ("forward-backward", "backward-forward"):
        e, u1 = _one_update(poilc_rs.FilteredILC.p_type(gain, Q=(b, a), q_zero_phase=order), plant, r)
        x = gain * e
        if order == "forward-backward":
            expected = sig.lfilter(bz, a, sig.lfilter(bz, a, x)[::-1])[::-1]
        else:
            expected = sig.lfilter(bz, a, sig.lfilter(bz, a, x[::-1])[::-1])
        np.testing.assert_allclose(u1, expected, rtol=1e-12, atol=1e-15)
        updates[order] = u1
    assert not np.allclose(updates["forward-backward"], updates["backward-forward"])
    e, u1 = _one_update(poilc_rs.FilteredILC.p_type(gain, Q=(b, a), q_zero_phase=False), plant, r)
    np.testing.assert_allclose(u1, sig.lfilter(bz, a, gain * e), rtol=1e-12, atol=1e-15)


def test_filters_are_taken_from_numbers_pairs_and_systems() -> None:
    num, den = [0.5, 0.1], [1.0, -0.4]
    expected = poilc_rs.FilteredILC((num, den))
    control = pytest.importorskip("control")
    for given_filter in (
        sig.TransferFunction(num, den, dt=0.01),
        sig.dlti(num, den, dt=0.01).to_ss(),
        poilc_rs.StateSpace(sig.TransferFunction(num, den, dt=0.01)),
        control.tf(num, den, 0.01),
    ):
        law = poilc_rs.FilteredILC(given_filter)
        np.testing.assert_allclose(np.trim_zeros(law.L[0], "f"), num, rtol=1e-12)
        np.testing.assert_allclose(law.L[1], den, rtol=1e-12)
    plant, r = _plant(), np.ones(40)
    a = poilc_rs.run_trials(plant, r, expected, 5)
    b = poilc_rs.run_trials(plant, r, poilc_rs.FilteredILC(sig.TransferFunction(num, den, dt=0.01)), 5)
    np.testing.assert_allclose(a.error_norm, b.error_norm, rtol=1e-12)
    assert poilc_rs.FilteredILC(2.0).L[0].tolist() == [2.0]


@pytest.mark.parametrize(
    "law",
    [
        poilc_rs.FilteredILC(([0.5], [1.0, -0.3]), ([0.2], [1.0, -0.8]), lead=1, q_zero_phase="backward-forward"),
        poilc_rs.GradientILC(0.05, ([0.2], [1.0, -0.8]), q_zero_phase=False),
        poilc_rs.InverseModelILC(0.5),
    ],
)
def test_a_learner_with_a_filter_law_is_saved_and_restored(tmp_path: Any, law: Any) -> None:
    plant = poilc_rs.StateSpace([[0.5, 0.1], [0.0, 0.3]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0)
    r = np.sin(np.arange(60) * 0.1)
    learner = poilc_rs.Learner(plant, r, law)
    for _ in range(3):
        learner.update(_measure(plant, learner))
    learner.save(tmp_path / "state.npz")
    restored = poilc_rs.Learner.load(tmp_path / "state.npz", model=plant)
    assert restored.law == law
    np.testing.assert_array_equal(restored.next_input(), learner.next_input())
    y = _measure(plant, learner)
    restored.update(y)
    learner.update(y)
    np.testing.assert_array_equal(restored.next_input(), learner.next_input())


def _measure(plant: poilc_rs.StateSpace, learner: Any) -> np.ndarray:
    return poilc_rs.LiftedOperator.from_plant(plant, learner.next_input().shape[0]) @ learner.next_input()


def test_the_sweep_runs_filter_laws_as_run_trials_does() -> None:
    plant = _plant()
    r = np.sin(np.arange(100) * 0.1)
    laws = [poilc_rs.GradientILC(0.05), poilc_rs.FilteredILC.p_type(0.1, Q=([0.3], [1.0, -0.7]))]
    result = poilc_rs.sweep(plant, r, laws, np.zeros((1, 3)), 20, mu=False)  # the nominal plant
    for i, law in enumerate(laws):
        history = poilc_rs.run_trials(plant, r, law, 20)
        assert result.columns["law"][i] == i
        np.testing.assert_allclose(result.columns["final_error"][i], history.error_norm[-1], rtol=1e-12)


def test_plants_a_filter_law_cannot_use_are_named() -> None:
    n = 30
    r = np.ones(n)
    with pytest.raises(ValueError, match=r"^lead: "):
        poilc_rs.run_trials(_plant(), r, poilc_rs.FilteredILC(1.0, lead=n), 3)
    # non-minimum phase: a zero at z = 2
    nmp = poilc_rs.StateSpace(sig.TransferFunction([1.0, -2.0], [1.0, -0.5, 0.06], dt=1.0))
    with pytest.raises(ValueError, match=r"^model: .*non-minimum"):
        poilc_rs.run_trials(nmp, r, poilc_rs.InverseModelILC(0.5), 3)
    mimo = poilc_rs.StateSpace(0.5 * np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))
    r2 = np.ones((n, 2))
    with pytest.raises(ValueError, match=r"^model: has 2 inputs"):
        poilc_rs.run_trials(mimo, r2, poilc_rs.FilteredILC(0.5), 3)
    with pytest.raises(ValueError, match=r"^Q: "):
        poilc_rs.run_trials(mimo, r2, poilc_rs.GradientILC(0.1, ([0.5], [1.0, -0.5])), 3)
    # the fixed-step gradient law itself takes any plant
    history = poilc_rs.run_trials(mimo, r2, poilc_rs.GradientILC(0.5), 10)
    assert history.theorem_held.all()
    markov = poilc_rs.LiftedOperator.from_markov(_plant().markov_parameters(n))
    with pytest.raises(ValueError, match=r"^model: InverseModelILC needs a state-space model"):
        poilc_rs.run_trials(markov, r, poilc_rs.InverseModelILC(0.5), 3)
