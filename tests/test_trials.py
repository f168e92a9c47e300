"""The trial loop: Rust against the NumPy reference on random systems, and known behaviour."""

from __future__ import annotations

import warnings

import numpy as np
import poilc_rs
import pytest
from helpers.histories import (
    DIRECTION_FLOOR,
    FLOOR,
    RTOL,
    assert_agrees_within_conditioning,
    assert_histories_agree,
    laws,
    trial_noise,
)
from helpers.profiles import examples
from helpers.systems import random_stable_system
from hypothesis import event, example, given, settings
from hypothesis import strategies as st
from poilc_rs import reference
from poilc_rs.laws import dense_constants


@settings(max_examples=examples(60))
@given(
    seed=st.integers(0, 2**32 - 1),
    order=st.integers(1, 4),
    radius=st.floats(0.1, 0.95),
    direct=st.booleans(),
    n=st.one_of(st.integers(1, 60), st.integers(61, 400), st.integers(401, 2000)),
    law=laws(),
    mismatch=st.booleans(),
    noise_kind=st.sampled_from(["none", "fixed", "per_trial", "sinusoid", "gaussian", "gaussian_fixed"]),
    simulation=st.sampled_from(["auto", "sequential", "chunked"]),
)
# A saturated Owens–Feng run on a mismatched plant that wanders chaotically: the two histories
# part by 2.8e−6 in ‖E_j‖, within what one ε of its data moves the reference (1e−5), but above
# 100 × the change from perturbing r alone, which is what this test once allowed.
@example(
    seed=29,
    order=2,
    radius=0.94921875,
    direct=True,
    n=250,
    law=poilc_rs.OwensFengPOILC(w=0.0, u_max=0.94921875),
    mismatch=True,
    noise_kind="gaussian",
    simulation="auto",
)
def test_rust_agrees_with_the_reference_over_300_trials(
    seed, order, radius, direct, n, law, mismatch, noise_kind, simulation
):
    """Trial by trial to RTOL, or — in the trials where the reference itself is ill-conditioned
    (rounding_sensitivity above RTOL/CONDITIONING_FACTOR) — to CONDITIONING_FACTOR × that
    sensitivity; with the plant simulated by either recursion (``"chunked"`` forced at short
    horizons too, down to chunks of one sample)."""
    trials = 300
    A, B, C, D = random_stable_system(seed, order, radius, direct)
    rng = np.random.default_rng(seed)
    # eq. 49: A + ΔA, B + ΔB, C + ΔC with relative perturbations
    plant_matrices = (A * 1.05, B * 0.9, C * 1.1, D) if mismatch else (A, B, C, D)
    r = np.sin(np.linspace(0.0, 3.0, n)) + 0.1 * rng.standard_normal(n)
    x0 = rng.standard_normal(order)
    model = poilc_rs.StateSpace(A, B, C, D)
    G = reference.lower_toeplitz(model.markov_parameters(n))
    bounds = dense_constants(G)
    noise = trial_noise(noise_kind, n, trials, rng)
    kwargs = dict(noise=noise, seed=seed, bounds=bounds, trials=trials)
    plant = poilc_rs.StateSpace(*plant_matrices) if mismatch else None
    fast = poilc_rs.run_trials(model, r, law, plant=plant, x0=x0, simulation=simulation, **kwargs)

    def run_reference(data):
        return reference.run_trials(
            reference.StateSpace(*data["model"]),
            data["r"],
            law,
            plant=reference.StateSpace(*data["plant"]),
            x0=data["x0"],
            **kwargs,
        )

    problem = {"r": r, "x0": x0, "model": (A, B, C, D), "plant": plant_matrices}
    assert np.all(np.isfinite(fast.error_norm))
    if not assert_agrees_within_conditioning(fast, run_reference, problem, seed):
        event("ill-conditioned case")


def test_the_history_comparison_can_fail():
    """assert_histories_agree rejects a 1e−8 change above the floor, a different stop before the
    floor, and a run that stopped early away from the floor."""
    from dataclasses import replace

    plant = first_order(direct=0.0, pole=0.9)
    r = np.sin(np.linspace(0, 4, 120))
    h = poilc_rs.run_trials(plant, r, poilc_rs.OwensFengPOILC(w=1.0), 40)
    assert_histories_agree(h, h)
    bumped = h.error_norm.copy()
    bumped[5] *= 1 + 1e-8
    with pytest.raises(AssertionError):
        assert_histories_agree(replace(h, error_norm=bumped), h)
    beta = h.beta.copy()
    beta[3] *= 1 + 1e-8
    with pytest.raises(AssertionError):
        assert_histories_agree(replace(h, beta=beta), h)
    with pytest.raises(AssertionError):
        assert_histories_agree(replace(h, stop_reason="tol"), h)
    with pytest.raises(AssertionError):
        assert_histories_agree(replace(h, error_norm=h.error_norm[:20], stop_reason="zero_error"), h)


@pytest.mark.parametrize("w", [0.0, 1e-3])
def test_owens_feng_at_the_rounding_floor_compares_up_to_the_floor(w):
    """A run that converges to rounding level: the two implementations may stop differently
    there ("zero_error" against "trials"), and the comparison covers the trials above it."""
    plant = first_order()
    r = np.sin(np.linspace(0, 6, 200))
    fast = poilc_rs.run_trials(plant, r, poilc_rs.OwensFengPOILC(w=w), 300)
    slow = reference.run_trials(reference.StateSpace(plant), r, reference.OwensFengPOILC(w=w), 300)
    assert min(fast.error_norm[-1], slow.error_norm[-1]) <= FLOOR * slow.error_norm[0]
    assert_histories_agree(fast, slow)


def test_closed_loop_scalar_plant():
    # G = g I with g = 0.8: Owens–Feng E_{j+1} = (1 − βg) E_j, β = g‖E‖²/(w + g²‖E‖²).
    g, w = 0.8, 0.3
    G = poilc_rs.LiftedOperator.from_markov(np.array([g, 0.0, 0.0, 0.0]), method="dense")
    r = np.array([1.0, 2.0, -1.0, 0.5])
    h = poilc_rs.run_trials(G, r, poilc_rs.OwensFengPOILC(w=w), 5)
    e2 = r @ r
    for j in range(5):
        beta = g * e2 / (w + g * g * e2)
        assert h.beta[j] == pytest.approx(beta, rel=1e-14)
        assert h.cost[j] == pytest.approx(e2 * (1 - beta * g) ** 2 + w * beta**2, rel=1e-13)  # eq. 10
        e2 *= (1 - beta * g) ** 2
        assert h.error_norm[j + 1] == pytest.approx(np.sqrt(e2), rel=1e-13)


def first_order(direct: float = 1.0, pole: float = 0.5):
    return poilc_rs.StateSpace([[pole]], [[1.0]], [[1.0]], [[direct]])


@pytest.mark.parametrize("module", [poilc_rs, reference])
def test_owens_feng_is_monotone_and_reaches_zero_when_G_plus_GT_is_positive(module):
    n = 200
    plant = first_order()  # g = 1, 0.5, 0.25, …: symbol 2 Re 1/(1 − 0.5 e^{-iω}) ≥ 4/3 > 0
    model = plant if module is poilc_rs else reference.StateSpace(plant)
    r = np.sin(np.linspace(0, 6, n))
    tol = 1e-10 * np.linalg.norm(r)
    h = module.run_trials(model, r, module.OwensFengPOILC(w=0.0), 1000, tol=tol)
    assert h.stop_reason == "tol"
    assert h.monotone
    h = module.run_trials(model, r, module.OwensFengPOILC(w=1.0), 300)
    assert h.monotone and h.error_norm[-1] < 0.05 * h.error_norm[0]


def indefinite_model(n: int = 300):
    """The paper-consistent HSSV variant of the notes (G + Gᵀ indefinite), ZOH at 1 ms."""
    A = [[0.84546, 1.00776], [-195.340, -1.79393]]
    B = [[1.69092], [603.777]]
    plant = poilc_rs.StateSpace.from_continuous(A, B, [[0.0, 1.0]], [[0.0]], dt=1e-3)
    G = reference.lower_toeplitz(plant.markov_parameters(n))
    return plant, dense_constants(G)


def test_gradient_and_norm_optimal_are_monotone_on_an_indefinite_plant():
    n = 500
    plant, (_s2, lmax, lmin) = indefinite_model(n)
    assert lmin < 0 < lmax
    t = np.arange(1, n + 1) * 1e-3
    r = 0.2 * (1 + np.sin(2 * np.pi * t / 0.5 - np.pi / 2))
    laws = [poilc_rs.GradientPOILC(w=1.0), poilc_rs.NormOptimalILC(w=1.0)]
    tol = 1e-9 * np.linalg.norm(r)  # below this, rounding makes ‖E_{j+1}‖ vs ‖E_j‖ a coin toss
    for law in laws:
        h = poilc_rs.run_trials(plant, r, law, 300, x0=[0.0, 0.1], tol=tol)
        assert h.monotone, type(law).__name__
    ref = reference.run_trials(
        reference.StateSpace(plant), r, reference.NormOptimalILC(w=1.0), 300, x0=[0.0, 0.1], tol=tol
    )
    assert ref.monotone and ref.error_norm[-1] < 1e-3 * ref.error_norm[0]


def test_certificate_flags_a_lemma_violation_on_a_hand_built_case():
    # G = [[1, 0], [−3, 1]]: G + Gᵀ has eigenvalues −1 and 5; E_0 = (1, 1): E_0ᵀ G E_0 = −1.
    # F_0 = −λ_max = −5 gives β_1 > 0, whose valid F would be −λ_min = 1: ρ_1 < 1 but ‖E_1‖ > ‖E_0‖.
    G = poilc_rs.LiftedOperator.from_markov(np.array([1.0, -3.0]), method="dense")
    s2 = (11 + np.sqrt(117)) / 2
    law = poilc_rs.AdaptiveWeightPOILC(w=1.0)
    for module, model in (
        (poilc_rs, G),
        (reference, reference.LiftedOperator.from_markov(np.array([1.0, -3.0]), "dense")),
    ):
        h = module.run_trials(model, np.ones(2), law, 1, bounds=(s2, 5.0, -1.0))
        beta = 10.0 / (2 * (1 + 2 * s2))
        assert h.beta[0] == pytest.approx(beta, rel=1e-14)
        assert h.error_norm[1] == pytest.approx(np.hypot(1 - beta, 1 + 2 * beta), rel=1e-14)
        assert h.rho_squared[0] < 1.0
        assert list(h.lemma_held) == [False] and list(h.theorem_held) == [False]


def test_adaptive_law_alternates_F_on_an_indefinite_plant():
    # With the printed sign, F_{j+1} = −λ_min when Φ_j < 0 and −λ_max when Φ_j > 0: on an
    # indefinite G + Gᵀ, F and β alternate in sign every trial (rust/laws.rs module docs).
    plant, (s2, lmax, lmin) = indefinite_model(300)
    r = np.ones(300)
    h = poilc_rs.run_trials(plant, r, poilc_rs.AdaptiveWeightPOILC(w=1.0), 20, bounds=(s2, lmax, lmin))
    assert h.f[0] == -lmax
    assert np.array_equal(h.f[1:], np.where(np.arange(1, h.updates) % 2 == 1, -lmin, -lmax))
    assert np.all(np.sign(h.beta) == -np.sign(h.f))
    flipped = poilc_rs.run_trials(
        plant, r, poilc_rs.AdaptiveWeightPOILC(w=1.0, f_sign="flipped"), 20, bounds=(s2, lmax, lmin)
    )
    assert np.all(flipped.f == -lmax)


def test_divergence_ends_with_its_reason():
    G = poilc_rs.LiftedOperator.from_markov(np.array([1.0, 0.5]), method="dense")
    for module in (poilc_rs, reference):
        model = G if module is poilc_rs else reference.LiftedOperator.from_markov(np.array([1.0, 0.5]), "dense")
        h = module.run_trials(model, np.ones(2), module.PTypeILC(gain=5.0), 100_000)
        assert h.stop_reason == "diverged"
        assert np.all(np.isfinite(h.error_norm)) and np.all(np.isfinite(h.final_input))
        assert h.error_norm[-1] > poilc_rs.trials.DIVERGENCE_FACTOR * h.error_norm[0]


def test_fixed_noise_does_not_stop_convergence_and_gaussian_noise_is_seeded():
    n = 100
    plant = first_order()
    r = np.cos(np.linspace(0, 3, n))
    q = 0.05 * np.sin(np.arange(n))
    law = poilc_rs.OwensFengPOILC(w=0.0)
    h = poilc_rs.run_trials(plant, r, law, 500, noise=q, tol=1e-9)  # situation 1: D_j = 0
    assert h.stop_reason == "tol" and h.monotone
    noisy = poilc_rs.GaussianNoise(0.005)
    a = poilc_rs.run_trials(plant, r, law, 50, noise=noisy, seed=3)
    b = poilc_rs.run_trials(plant, r, law, 50, noise=noisy, seed=3)
    c = poilc_rs.run_trials(plant, r, law, 50, noise=noisy, seed=4)
    assert np.array_equal(a.error_norm, b.error_norm)
    assert not np.array_equal(a.error_norm, c.error_norm)
    # situation 3: the error stays bounded away from zero at about the noise level
    assert a.error_norm[-1] > 0.5 * np.sqrt(0.005 * n)


def test_noise_generator_matches_the_reference():
    from poilc_rs.reference.trials import gaussian_noise

    n = 1000
    # zero input, zero reference: E_0 = −Q_0
    for seed in (0, 1, 2**64 - 1):
        h = poilc_rs.run_trials(
            poilc_rs.LiftedOperator.from_markov(np.r_[1.0, np.zeros(n - 1)], "dense"),
            np.zeros(n),
            poilc_rs.PTypeILC(gain=0.0),
            0,
            noise=poilc_rs.GaussianNoise(2.0),
            seed=seed,
        )
        assert np.allclose(-h.final_error, gaussian_noise(2.0, seed, 0, n), rtol=1e-15, atol=0)


def test_input_limits_are_applied_and_outputs_recorded():
    n = 50
    plant = first_order()
    r = 3.0 * np.ones(n)
    h = poilc_rs.run_trials(plant, r, poilc_rs.OwensFengPOILC(w=0.1, u_max=0.5), 30, record_outputs=True)
    assert np.max(np.abs(h.final_input)) <= 0.5
    assert h.outputs.shape == (h.updates + 1, n)
    assert np.array_equal(h.outputs[-1], h.final_output)


def test_bad_input_gives_clear_errors(tmp_path):
    plant = first_order()
    G = poilc_rs.LiftedOperator.from_plant(plant, 10)
    law = poilc_rs.OwensFengPOILC(w=1.0)
    with pytest.raises(ValueError, match="reference"):
        poilc_rs.run_trials(G, np.ones(9), law, 5)
    with pytest.raises(ValueError, match="trials"):
        poilc_rs.run_trials(plant, np.ones(10), law, -1)
    with pytest.raises(ValueError, match="x0"):
        poilc_rs.run_trials(plant, np.ones(10), law, 5, x0=[1.0, 2.0])
    with pytest.raises(ValueError, match="x0"):
        poilc_rs.run_trials(G, np.ones(10), law, 5, x0=[1.0])
    with pytest.raises(ValueError, match="tol"):
        poilc_rs.run_trials(plant, np.ones(10), law, 5, tol=-1.0)
    with pytest.raises(ValueError, match="noise"):
        poilc_rs.run_trials(plant, np.ones(10), law, 5, noise=np.ones((3, 10)))
    with pytest.raises(TypeError, match="law"):
        poilc_rs.run_trials(plant, np.ones(10), "owens-feng", 5)
    with pytest.raises(ValueError, match="w"):
        poilc_rs.OwensFengPOILC(w=-0.5)
    with pytest.raises(ValueError, match="reference"):
        poilc_rs.run_trials(plant, np.array([1.0, np.nan]), law, 5)
    with pytest.raises(ValueError, match="state-space"):
        poilc_rs.run_trials(poilc_rs.LiftedOperator.from_markov(np.ones(3)), np.ones(3), poilc_rs.NormOptimalILC(), 2)
    with pytest.raises(ValueError, match="w"):
        poilc_rs.NormOptimalILC(w=0.0, input_weight=0.0)
    # a corrupt saved learner state
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="state"):
        poilc_rs.Learner.load(bad, plant)
    learner = poilc_rs.Learner(plant, np.ones(10), law)
    path = tmp_path / "ok.npz"
    learner.save(path)
    with pytest.raises(ValueError, match="different model"):
        poilc_rs.Learner.load(path, first_order(pole=0.4))
    data = dict(np.load(path))
    data["version"] = np.array(99)
    np.savez(tmp_path / "v99.npz", **data)
    with pytest.raises(ValueError, match="version"):
        poilc_rs.Learner.load(tmp_path / "v99.npz", plant)
    data = dict(np.load(path))
    del data["input"]
    np.savez(tmp_path / "missing.npz", **data)
    with pytest.raises(ValueError, match="missing"):
        poilc_rs.Learner.load(tmp_path / "missing.npz", plant)


@pytest.mark.parametrize("law", [poilc_rs.OwensFengPOILC(w=0.5), poilc_rs.AdaptiveWeightPOILC(w=0.5, psi="model")])
def test_learner_reproduces_run_trials_across_save_and_load(law, tmp_path):
    n = 80
    plant, bounds = indefinite_model(n)
    r = np.linspace(0, 1, n)
    x0 = [0.0, 0.1]
    h = poilc_rs.run_trials(plant, r, law, 10, x0=x0, bounds=bounds)
    learner = poilc_rs.Learner(plant, r, law, bounds=bounds)
    norms = []
    for j in range(10):
        if j == 4:
            learner.save(tmp_path / "state.npz")
            learner = poilc_rs.Learner.load(tmp_path / "state.npz", plant)
            assert learner.trial == 4
        rec = learner.update(plant.simulate(learner.next_input(), x0))
        norms.append(rec["error_norm"])
    np.testing.assert_allclose(norms, h.error_norm[:10], rtol=1e-14)
    np.testing.assert_allclose(learner.next_input(), h.final_input, rtol=1e-13, atol=1e-15)


@settings(max_examples=examples(40), deadline=None)
@given(seed=st.integers(0, 2**32 - 1), order=st.integers(1, 4), n=st.integers(1, 300), law=laws())
def test_learner_agrees_with_the_reference_learner(seed, order, n, law, tmp_path_factory):
    """The hardware learner against its reference twin, each fed its own plant's output, over
    30 updates with a save/load half-way; records compared as in assert_histories_agree."""
    A, B, C, D = random_stable_system(seed, order, 0.8, True)
    rng = np.random.default_rng(seed)
    plant = poilc_rs.StateSpace(A, B, C, D)
    G = reference.lower_toeplitz(plant.markov_parameters(n))
    bounds = dense_constants(G)
    r = rng.standard_normal(n)
    x0 = rng.standard_normal(order)
    d = reference.StateSpace(A, B, C, D).free_response(x0, n)
    fast = poilc_rs.Learner(plant, r, law, bounds=bounds)
    slow = reference.Learner(reference.StateSpace(A, B, C, D), r, law, bounds=bounds)
    path = tmp_path_factory.mktemp("learner") / "state.npz"
    floor, beta_scale = None, 0.0
    # The gradient law's β at w = 0 is set by rounding once GᵀE_j is (see DIRECTION_FLOOR).
    stalls = isinstance(law, poilc_rs.GradientPOILC) and law.w == 0.0
    norm_g = np.linalg.norm(G, 2)
    for j in range(30):
        if j == 15:
            slow.save(path)
            slow = reference.Learner.load(path, reference.StateSpace(A, B, C, D))
        y = G @ slow.next_input() + d
        if stalls:
            e = r - y
            if np.linalg.norm(G.T @ e) < DIRECTION_FLOOR * norm_g * np.linalg.norm(e):
                break
        a = fast.update(plant.simulate(fast.next_input(), x0))
        b = slow.update(y)
        assert a.keys() == b.keys()
        floor = FLOOR * b["error_norm"] if floor is None else floor
        if min(a["error_norm"], b["error_norm"]) <= floor:
            break
        assert a["f_zero"] == b["f_zero"] and fast.trial == slow.trial
        beta_scale = max(beta_scale, abs(b["beta"] or 0.0))  # β relative to its largest value, as above
        for key, value in b.items():
            if key == "f_zero" or value is None or isinstance(value, str):
                assert a[key] == value, key
            else:
                atol = RTOL * beta_scale if key == "beta" else 0.0
                assert a[key] == pytest.approx(value, rel=RTOL, abs=atol), key


def test_an_unstable_plant_is_warned_about_once_per_run():
    # The model doubles as the plant: its lifted operator is built (and judged) once.
    plant = poilc_rs.StateSpace([[1.05]], [[1.0]], [[1.0]], [[0.0]])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        poilc_rs.run_trials(plant, np.ones(50), poilc_rs.OwensFengPOILC(w=1.0), 2)
    assert [w.category for w in caught] == [poilc_rs.UnstablePlantWarning]
