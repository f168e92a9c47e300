"""Model-free ILC (issue 15, eqs. M1–M3 of rust/filters/model_free.rs): Rust against the dense
reference with the experiments on a perturbed plant, the model-based twins when the experiments
run on the model's own plant, the conjugate-gradient law's finite termination, and the
experiment counts."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
import pytest
from helpers.histories import assert_agrees_within_conditioning
from helpers.systems import random_stable_system, stable_systems
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from poilc_rs import reference

TRIALS = 30


def _laws(s2: float) -> list[poilc_rs.ModelFreeILC]:
    return [
        poilc_rs.ModelFreeILC(1.0 / s2),
        poilc_rs.ModelFreeILC(),
        poilc_rs.ModelFreeILC(method="conjugate-gradient"),
    ]


@settings(max_examples=40, deadline=None)
@given(system=stable_systems(max_order=4), n=st.integers(2, 60), scale=st.floats(0.7, 1.3), which=st.integers(0, 2))
def test_model_free_laws_match_the_dense_reference_on_a_perturbed_plant(
    system: Any, n: int, scale: float, which: int
) -> None:
    A, B, C, D = system
    model = poilc_rs.StateSpace(A, B, C, D)
    plant = poilc_rs.StateSpace(A, scale * B, C, D)  # the experiments see this one
    singular = np.linalg.svd(poilc_rs.LiftedOperator.from_plant(plant, n).to_dense(), compute_uv=False)
    s2 = float(singular[0] ** 2)
    if s2 < 1e-8:
        return
    trials = TRIALS
    if which == 2:
        # The conjugate-gradient iterates are reproducible only while conjugacy holds: on a
        # moderately conditioned G and before the error nears the rounding floor, where its
        # γ and α divide rounding by rounding (3 updates on N ≥ 8 samples stay far above it).
        assume(n >= 8 and singular[0] <= 1e3 * singular[-1])
        trials = 3
    law = _laws(s2)[which]
    r = np.cos(np.arange(n) * 0.4) + 0.2
    history = poilc_rs.run_trials(model, r, law, trials, plant=plant)

    def run_reference(data: dict[str, Any]) -> Any:
        model_data, plant_data = (reference.StateSpace(*data[k]) for k in ("model", "plant"))
        return reference.run_trials(model_data, data["r"], law, trials, plant=plant_data)

    problem = {"r": r, "model": (A, B, C, D), "plant": (A, scale * B, C, D)}
    assert_agrees_within_conditioning(history, run_reference, problem)
    expected = run_reference(problem)
    for h in (history, expected):
        assert h.experiments is not None and len(h.experiments) == len(h.error_norm) - 1
        assert set(h.experiments) <= ({1} if law.step is not None else {2})


def test_the_experiments_run_on_the_plant_and_equal_the_model_based_twins() -> None:
    """With a wrong model, ModelFreeILC(β) follows GradientILC(β) *on the plant* and the
    optimal-step law follows GradientPOILC(w = 0) on the plant: the model is never used."""
    A, B, C, D = random_stable_system(4, 3, 0.85, False)
    model = poilc_rs.StateSpace(A, B, C, D)
    plant = poilc_rs.StateSpace(0.9 * A, 1.4 * B, C, D)
    r = np.sin(np.arange(200) * 0.05)
    s2 = poilc_rs.spectral_bounds(poilc_rs.LiftedOperator.from_plant(plant, 200)).s2.upper
    pairs = [
        (poilc_rs.ModelFreeILC(1.2 / s2), poilc_rs.GradientILC(1.2 / s2)),
        (poilc_rs.ModelFreeILC(), poilc_rs.GradientPOILC(w=0.0)),
    ]
    for free, twin in pairs:
        measured = poilc_rs.run_trials(model, r, free, TRIALS, plant=plant)
        computed = poilc_rs.run_trials(plant, r, twin, TRIALS)
        np.testing.assert_allclose(measured.error_norm, computed.error_norm, rtol=1e-10)
        np.testing.assert_allclose(measured.final_input, computed.final_input, rtol=1e-9, atol=1e-12)
        assert measured.beta is not None and computed.beta is not None
        np.testing.assert_allclose(measured.beta, computed.beta, rtol=1e-9)


def test_conjugate_gradient_reaches_the_least_squares_input_in_n_updates() -> None:
    """CG-ILC is CG on GᵀG U = Gᵀ r: in exact arithmetic it ends at the least-squares error within
    N updates (here G is invertible, so at zero error), far sooner than the gradient law."""
    A, B, C, D = random_stable_system(11, 2, 0.6, True)  # cond(G) ≈ 2 at N = 12
    plant = poilc_rs.StateSpace(A, B, C, D)
    n = 12
    r = np.linspace(0.0, 1.0, n) ** 2
    cg = poilc_rs.run_trials(plant, r, poilc_rs.ModelFreeILC(method="conjugate-gradient"), n)
    gradient = poilc_rs.run_trials(plant, r, poilc_rs.ModelFreeILC(), n)
    assert cg.error_norm[-1] <= 1e-12 * cg.error_norm[0]
    assert gradient.error_norm[-1] > 1e3 * cg.error_norm[-1]


def test_a_repeating_noise_cancels_in_the_experiments() -> None:
    """A FixedNoise repeats in every run, so the experiments' differences y(u_j + δ) − y(u_j) do not
    see it and the run is the noise-free one for the reference r − noise."""
    plant = poilc_rs.StateSpace(*random_stable_system(9, 2, 0.7, False))
    r = np.sin(np.arange(80) * 0.1)
    noise = 0.01 * np.cos(np.arange(80) * 1.3)
    noisy = poilc_rs.run_trials(plant, r, poilc_rs.ModelFreeILC(), 5, noise=poilc_rs.FixedNoise(noise))
    clean = poilc_rs.run_trials(plant, r - noise, poilc_rs.ModelFreeILC(), 5)
    np.testing.assert_allclose(noisy.final_input, clean.final_input, rtol=1e-10, atol=1e-14)


# --- the hardware Learner (eq. M4) and per-experiment noise (eqs. M5, N1) -----------------------

LEARNER_LAWS = [
    ("fixed", lambda s2: poilc_rs.ModelFreeILC(1.0 / s2)),
    ("optimal", lambda s2: poilc_rs.ModelFreeILC()),
    ("conjugate-gradient", lambda s2: poilc_rs.ModelFreeILC(method="conjugate-gradient")),
]


def _learner_problem() -> tuple[Any, Any, Any, Any, float]:
    A, B, C, D = random_stable_system(5, 3, 0.8, False)
    model = poilc_rs.StateSpace(A, B, C, D)
    plant = poilc_rs.StateSpace(0.95 * A, 1.3 * B, C, D)  # the experiments must see this one
    x0 = np.linspace(0.5, -0.2, A.shape[0])
    n = 60
    r = np.sin(np.arange(n) * 0.1) + 0.3
    s2 = poilc_rs.spectral_bounds(poilc_rs.LiftedOperator.from_plant(plant, n)).s2.upper
    return model, plant, x0, r, s2


def _measure(plant: Any, x0: Any, learner: Any) -> Any:
    return plant.simulate(learner.next_input(), x0)  # every run from the same initial state


@pytest.mark.parametrize("name,make", LEARNER_LAWS)
def test_a_learner_on_a_simulated_plant_reaches_run_trials_iterates(name: str, make: Any) -> None:
    """The Learner asks for trial, adjoint (and step) in turn; fed the plant's simulated outputs
    (free response included: the learner subtracts Y_j) it reaches run_trials' iterates with
    the experiments on that plant, to rounding, and counts the experiments."""
    model, plant, x0, r, s2 = _learner_problem()
    law = make(s2)
    trials = 8
    history = poilc_rs.run_trials(model, r, law, trials, plant=plant, x0=x0)
    learner = poilc_rs.Learner(model, r, law)
    twin = reference.Learner(reference.StateSpace(*model_matrices(model)), r, law)
    per_update = 1 if law.step is not None else 2
    kinds = ["trial", "adjoint"] + (["step"] if per_update == 2 else [])
    for j in range(trials):
        for k, kind in enumerate(kinds):
            assert learner.next_experiment == kind and twin.next_experiment == kind
            assert learner.trial == j
            y = _measure(plant, x0, learner)
            np.testing.assert_allclose(twin.next_input(), learner.next_input(), rtol=1e-9, atol=1e-12)
            record = learner.update(y)
            twin_record = twin.update(y)
            assert record.keys() == twin_record.keys()
            assert record["experiment"] == kind == twin_record["experiment"]
            np.testing.assert_allclose(record["error_norm"], history.error_norm[j], rtol=1e-10)
            if k == len(kinds) - 1:
                assert record["experiments"] == per_update == twin_record["experiments"]
                assert history.beta is not None
                np.testing.assert_allclose(record["beta"], history.beta[j], rtol=1e-8)
                np.testing.assert_allclose(twin_record["beta"], history.beta[j], rtol=1e-8)
            else:
                assert record["experiments"] is None and record["beta"] is None
    assert learner.trial == trials and learner.next_experiment == "trial"
    assert learner.experiments == trials * per_update == twin.experiments
    assert history.experiments is not None and int(np.sum(history.experiments)) == learner.experiments
    scale = float(np.max(np.abs(history.final_input)))
    np.testing.assert_allclose(learner.next_input(), history.final_input, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(twin.next_input(), history.final_input, rtol=0, atol=1e-9 * scale)


def model_matrices(model: Any) -> tuple[Any, Any, Any, Any]:
    return model.A, model.B, model.C, model.D


@pytest.mark.parametrize("name,make", LEARNER_LAWS)
def test_save_and_load_between_experiments_continue_the_same_way(name: str, make: Any, tmp_path: Any) -> None:
    """Saved before any measurement of an update (trial, adjoint, step), loaded and continued with
    the same measurements, a learner gives bit for bit the inputs the unsaved one gives; the
    reference twin, saved and loaded the same way, continues with them to rounding."""
    model, plant, x0, r, s2 = _learner_problem()
    law = make(s2)
    learner = poilc_rs.Learner(model, r, law)
    ref_model = reference.StateSpace(*model_matrices(model))
    twin = reference.Learner(ref_model, r, law)
    for _ in range(5):  # into the run, so that the conjugate direction carries history
        y = _measure(plant, x0, learner)
        learner.update(y)
        twin.update(y)
    for step in range(6):
        learner.save(tmp_path / f"state{step}.npz")
        twin.save(tmp_path / f"twin{step}.npz")
        restored = poilc_rs.Learner.load(tmp_path / f"state{step}.npz", model)
        twin_restored = reference.Learner.load(tmp_path / f"twin{step}.npz", ref_model)
        assert restored.next_experiment == learner.next_experiment == twin_restored.next_experiment
        assert restored.trial == learner.trial == twin_restored.trial
        assert restored.experiments == learner.experiments == twin_restored.experiments
        for _ in range(4):
            y = _measure(plant, x0, learner)
            np.testing.assert_array_equal(restored.next_input(), learner.next_input())
            np.testing.assert_allclose(twin_restored.next_input(), learner.next_input(), rtol=1e-9, atol=1e-12)
            a, b, c = learner.update(y), restored.update(y), twin_restored.update(y)
            assert a == b
            assert a["experiment"] == c["experiment"] and a["experiments"] == c["experiments"]
        np.testing.assert_array_equal(restored.next_input(), learner.next_input())
        y = _measure(plant, x0, learner)  # the next save is one measurement later
        learner.update(y)
        twin = twin_restored
        twin.update(y)


def test_bad_experiment_measurements_are_named_and_leave_the_learner_waiting() -> None:
    model, plant, x0, r, _ = _learner_problem()
    learner = poilc_rs.Learner(model, r, poilc_rs.ModelFreeILC())
    learner.update(_measure(plant, x0, learner))
    assert learner.next_experiment == "adjoint"
    expected = learner.next_input()
    with pytest.raises(ValueError, match=r"^measured_output"):
        learner.update(np.ones(len(r) - 1))
    bad = _measure(plant, x0, learner)
    bad[7] = np.nan
    with pytest.raises(ValueError, match=r"^measured_output"):
        learner.update(bad)
    assert learner.next_experiment == "adjoint" and learner.experiments == 0
    np.testing.assert_array_equal(learner.next_input(), expected)
    learner.update(_measure(plant, x0, learner))
    assert learner.next_experiment == "step" and learner.experiments == 1
    with pytest.raises(ValueError, match=r"^measured_output"):
        learner.update(np.full(len(r), np.inf))
    assert learner.next_experiment == "step"


@pytest.mark.parametrize(
    "law", [poilc_rs.ModelFreeILC(0.2), poilc_rs.ModelFreeILC(), poilc_rs.ModelFreeILC(method="conjugate-gradient")]
)
def test_gaussian_noise_gets_a_draw_per_experiment_like_the_reference(law: Any) -> None:
    """Eq. N1: each experiment has its own seeded draw; the reference reproduces the generator, so
    Rust and NumPy follow the same noisy iterates to rounding; seeds behave as elsewhere (the same
    seed the same run, another seed another run), and the trials' own draws are those of any
    other law (the first trial's error is that of a P-type run with the same seed)."""
    A, B, C, D = random_stable_system(7, 2, 0.7, False)
    plant = poilc_rs.StateSpace(A, B, C, D)
    n = 40
    r = np.cos(np.arange(n) * 0.15)
    noise = poilc_rs.GaussianNoise(1e-4)
    a = poilc_rs.run_trials(plant, r, law, 6, noise=noise, seed=11)
    b = poilc_rs.run_trials(plant, r, law, 6, noise=noise, seed=11)
    c = poilc_rs.run_trials(plant, r, law, 6, noise=noise, seed=12)
    assert np.array_equal(a.final_input, b.final_input)
    assert not np.array_equal(a.final_input, c.final_input)
    expected = reference.run_trials(reference.StateSpace(A, B, C, D), r, law, 6, noise=noise, seed=11)
    np.testing.assert_allclose(a.error_norm, expected.error_norm, rtol=1e-9)
    np.testing.assert_allclose(a.final_input, expected.final_input, rtol=1e-8, atol=1e-12)
    assert a.beta is not None and expected.beta is not None
    np.testing.assert_allclose(a.beta, expected.beta, rtol=1e-8)
    p_type = poilc_rs.run_trials(plant, r, poilc_rs.PTypeILC(gain=0.1), 1, noise=noise, seed=11)
    assert a.error_norm[0] == p_type.error_norm[0]
    # The draws matter: the same run without noise differs.
    clean = poilc_rs.run_trials(plant, r, law, 6)
    assert not np.allclose(a.final_input, clean.final_input, rtol=1e-6)


def test_noise_repeating_every_run_is_the_noise_free_run_bit_for_bit() -> None:
    """A noise that repeats in every run (FixedNoise, GaussianNoise(same_every_trial=True), a
    sinusoid with phase_step = 0) adds nothing to the experiments' differences: with the
    reference shifted by that noise the run is the noise-free one, to rounding; a TrialNoise or
    a moving sinusoid is refused, naming noise."""
    A, B, C, D = random_stable_system(9, 2, 0.7, False)
    plant = poilc_rs.StateSpace(A, B, C, D)
    n = 50
    r = np.sin(np.arange(n) * 0.1)
    law = poilc_rs.ModelFreeILC()
    sinusoid = poilc_rs.SinusoidNoise(0.01, 0.05)
    noisy = poilc_rs.run_trials(plant, r, law, 5, noise=sinusoid)
    clean = poilc_rs.run_trials(plant, r - 0.01 * np.sin(2 * np.pi * 0.05 * np.arange(n)), law, 5)
    np.testing.assert_allclose(noisy.final_input, clean.final_input, rtol=1e-10, atol=1e-14)
    same = poilc_rs.GaussianNoise(1e-3, same_every_trial=True)
    from poilc_rs.reference.trials import gaussian_noise

    once = gaussian_noise(1e-3, 4, 0, n)
    noisy = poilc_rs.run_trials(plant, r, law, 5, noise=same, seed=4)
    clean = poilc_rs.run_trials(plant, r - once, law, 5)
    np.testing.assert_allclose(noisy.final_input, clean.final_input, rtol=1e-10, atol=1e-14)
    for refused in (poilc_rs.TrialNoise(np.zeros((6, n))), poilc_rs.SinusoidNoise(0.01, 0.05, phase_step=0.1)):
        with pytest.raises(ValueError, match=r"^noise"):
            poilc_rs.run_trials(plant, r, law, 5, noise=refused)


def test_noise_biases_the_optimal_steps_denominator_by_twice_the_variance_times_n() -> None:
    """Eq. M5: the measured q = G p + Q_{j,s} − Q_j has E‖q‖² = ‖G p‖² + 2σ²N plus the cross term
    −2⟨G p, Q_j⟩ of the trial noise the direction carries through E_j. With G = g I, r = 0 and
    U_0 = 0 the first direction is noise only, p = −g Q_0 + rev(Q_{0,a} − Q_0), and the cross
    term is 2g²σ²N: E‖q‖² − ‖G p‖² = 2σ²N (1 + g²). α = ‖p‖²/‖q‖² and U_1 = α p give ‖q‖²."""
    n, sigma2, gain = 200, 1e-2, 0.1
    plant = poilc_rs.LiftedOperator.from_markov(np.r_[gain, np.zeros(n - 1)], "dense")
    law = poilc_rs.ModelFreeILC()
    excess = []
    for seed in range(40):
        h = poilc_rs.run_trials(plant, np.zeros(n), law, 1, noise=poilc_rs.GaussianNoise(sigma2), seed=seed)
        assert h.beta is not None
        p = h.final_input / h.beta[0]  # U_1 = α p
        q2 = float(p @ p) / h.beta[0]  # α = ‖p‖² / ‖q‖²
        excess.append((q2 - gain**2 * float(p @ p)) / (2 * sigma2 * n))
    # 1 + g² = 1.01; one draw of the noise alone would give 0.5 + g²/2
    assert abs(np.mean(excess) - (1 + gain**2)) < 0.05, np.mean(excess)
