"""Model-free ILC (issue 15, eqs. M1–M3 of rust/filters/model_free.rs): Rust against the dense
reference with the experiments on a perturbed plant, the model-based twins when the experiments
run on the model's own plant, the conjugate-gradient law's finite termination, and the
experiment counts."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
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
