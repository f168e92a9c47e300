"""The trial loop: Rust against the NumPy reference on random systems, and known behaviour."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_stable_system
from hypothesis import given, settings
from hypothesis import strategies as st

import poilc_rs
from poilc_rs import reference
from poilc_rs.laws import dense_constants

RTOL = 1e-9


NOILC = True  # the norm-optimal solver (rust/norm_optimal.rs) is in the core


@st.composite
def laws(draw):
    u_max = draw(st.one_of(st.none(), st.floats(0.05, 5.0)))
    # w = 0 is left out of this trajectory comparison: Owens–Feng's β = EᵀGE/‖GE‖² is then
    # scale-invariant, so once E_j nears rounding level β is set by the direction of rounding
    # noise and two correct implementations part ways (measured: relative ‖E_j‖ differences
    # growing like 1/‖E_j‖, and an exact-zero stop one trial apart). w > 0 keeps β smooth in E.
    w = draw(st.sampled_from([1e-3, 0.1, 1.0, 10.0]))
    kind = draw(st.sampled_from(["ptype", "owens_feng", "adaptive", "gradient"] + (["noilc"] if NOILC else [])))
    if kind == "ptype":
        return poilc_rs.PTypeILC(gain=draw(st.floats(-1.0, 1.0)), u_max=u_max)
    if kind == "owens_feng":
        return poilc_rs.OwensFengPOILC(w=w, u_max=u_max)
    if kind == "gradient":
        return poilc_rs.GradientPOILC(w=w, u_max=u_max)
    if kind == "noilc":
        return poilc_rs.NormOptimalILC(w=max(w, 1e-3), input_weight=draw(st.sampled_from([0.0, 0.01, 1.0])), u_max=u_max)
    return poilc_rs.AdaptiveWeightPOILC(
        w=w,
        psi=draw(st.sampled_from(["norm", "model"])),
        f0=draw(st.sampled_from(["-lambda_max", "-lambda_min", 0.7, -0.3])),
        f_sign=draw(st.sampled_from(["printed", "flipped"])),
        u_max=u_max,
    )


def _noise(kind: str, n: int, trials: int, rng):
    if kind == "none":
        return None
    if kind == "fixed":
        return poilc_rs.FixedNoise(0.01 * rng.standard_normal(n))
    if kind == "per_trial":
        return poilc_rs.TrialNoise(0.01 * rng.standard_normal((trials + 1, n)))
    if kind == "sinusoid":
        return poilc_rs.SinusoidNoise(0.02, 0.013, 0.4, 0.7)
    return poilc_rs.GaussianNoise(0.005, same_every_trial=(kind == "gaussian_fixed"))


FLOOR = 1e-5
"""Error norms below FLOOR·‖E_0‖ are compared absolutely (to RTOL·FLOOR·‖E_0‖ = 1e−14 ‖E_0‖):
a run that converges reaches the rounding floor (‖E_j‖ ≈ 1e−15 ‖E_0‖), where two correct
implementations differ by 100 % relative."""


def assert_histories_agree(a, b, rtol=RTOL):
    """Rust history ``a`` against reference ``b``. Elementwise relative for ‖E_j‖ (above the
    floor), ρ², F, Ψ, Φ and the ratio (where both norms are above the floor); relative to the
    largest value of the run for β and J: Owens–Feng's β = E_jᵀGE_j/(…) → 0 on the limit set
    E_jᵀGE_j = 0 of eq. 25, where it is pure cancellation."""
    assert a.stop_reason == b.stop_reason
    assert a.error_norm.shape == b.error_norm.shape
    scale0 = b.error_norm[0]
    floor = FLOOR * scale0
    err = np.abs(a.error_norm - b.error_norm) / np.maximum(b.error_norm, floor)
    assert np.max(err) <= rtol, ("error_norm", np.max(err))
    above = (b.error_norm[:-1] > floor) & (b.error_norm[1:] > floor)
    for name in ("beta", "rho_squared", "cost", "f", "psi", "phi", "ratio"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is None:
            continue
        assert x.shape == y.shape, name
        if not x.size:
            continue
        if name in ("beta", "cost"):
            err = np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300)
        else:
            keep = above if name == "ratio" else slice(None)
            err = np.max(np.abs(x - y)[keep] / np.maximum(np.abs(y[keep]), 1e-300), initial=0.0)
        assert err <= rtol, (name, err)
    for name in ("final_input", "final_output", "final_error"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.linalg.norm(x - y) <= rtol * max(np.linalg.norm(y), scale0), name
    # the flags agree wherever the compared quantities are not tied to rounding
    margin = (np.abs(b.ratio - 1.0) > 1e-9) & above
    assert np.array_equal(a.theorem_held[margin], b.theorem_held[margin])
    if b.lemma_held is not None:
        e2 = b.error_norm[:-1] ** 2
        gap = (np.abs(b.error_norm[1:] ** 2 - b.rho_squared * e2) > 1e-9 * e2) & above
        assert np.array_equal(a.lemma_held[gap], b.lemma_held[gap])


@settings(max_examples=60)
@given(
    seed=st.integers(0, 2**32 - 1),
    order=st.integers(1, 4),
    radius=st.floats(0.1, 0.95),
    direct=st.booleans(),
    n=st.one_of(st.integers(1, 60), st.integers(61, 400), st.integers(401, 2000)),
    law=laws(),
    mismatch=st.booleans(),
    noise_kind=st.sampled_from(["none", "fixed", "per_trial", "sinusoid", "gaussian", "gaussian_fixed"]),
)
def test_rust_agrees_with_the_reference_over_300_trials(seed, order, radius, direct, n, law, mismatch, noise_kind):
    trials = 300
    A, B, C, D = random_stable_system(seed, order, radius, direct)
    rng = np.random.default_rng(seed)
    model = poilc_rs.StateSpace(A, B, C, D)
    plant = None
    if mismatch:  # eq. 49: A + ΔA, B + ΔB, C + ΔC with relative perturbations
        plant = poilc_rs.StateSpace(A * 1.05, B * 0.9, C * 1.1, D)
    r = np.sin(np.linspace(0.0, 3.0, n)) + 0.1 * rng.standard_normal(n)
    x0 = rng.standard_normal(order)
    G = reference.lower_toeplitz(model.markov_parameters(n))
    bounds = dense_constants(G)
    noise = _noise(noise_kind, n, trials, rng)
    kwargs = dict(x0=x0, noise=noise, seed=seed, bounds=bounds, trials=trials)
    fast = poilc_rs.run_trials(model, r, law, plant=plant, **kwargs)
    slow = reference.run_trials(
        reference.StateSpace(A, B, C, D), r, law,
        plant=None if plant is None else reference.StateSpace(plant), **kwargs,
    )
    assert_histories_agree(fast, slow)
    assert np.all(np.isfinite(fast.error_norm))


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
    plant, (s2, lmax, lmin) = indefinite_model(n)
    assert lmin < 0 < lmax
    t = np.arange(1, n + 1) * 1e-3
    r = 0.2 * (1 + np.sin(2 * np.pi * t / 0.5 - np.pi / 2))
    laws = [poilc_rs.GradientPOILC(w=1.0)] + ([poilc_rs.NormOptimalILC(w=1.0)] if NOILC else [])
    tol = 1e-9 * np.linalg.norm(r)  # below this, rounding makes ‖E_{j+1}‖ vs ‖E_j‖ a coin toss
    for law in laws:
        h = poilc_rs.run_trials(plant, r, law, 300, x0=[0.0, 0.1], tol=tol)
        assert h.monotone, type(law).__name__
    ref = reference.run_trials(reference.StateSpace(plant), r, reference.NormOptimalILC(w=1.0), 300, x0=[0.0, 0.1], tol=tol)
    assert ref.monotone and ref.error_norm[-1] < 1e-3 * ref.error_norm[0]


def test_certificate_flags_a_lemma_violation_on_a_hand_built_case():
    # G = [[1, 0], [−3, 1]]: G + Gᵀ has eigenvalues −1 and 5; E_0 = (1, 1): E_0ᵀ G E_0 = −1.
    # F_0 = −λ_max = −5 gives β_1 > 0, whose valid F would be −λ_min = 1: ρ_1 < 1 but ‖E_1‖ > ‖E_0‖.
    G = poilc_rs.LiftedOperator.from_markov(np.array([1.0, -3.0]), method="dense")
    s2 = (11 + np.sqrt(117)) / 2
    law = poilc_rs.AdaptiveWeightPOILC(w=1.0)
    for module, model in ((poilc_rs, G), (reference, reference.LiftedOperator.from_markov(np.array([1.0, -3.0]), "dense"))):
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
    flipped = poilc_rs.run_trials(plant, r, poilc_rs.AdaptiveWeightPOILC(w=1.0, f_sign="flipped"), 20, bounds=(s2, lmax, lmin))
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
    G = poilc_rs.LiftedOperator.from_markov(np.array([1.0]), method="dense")
    # zero input, zero reference: E_0 = −Q_0
    zero = np.zeros(1)
    for seed in (0, 1, 2**64 - 1):
        h = poilc_rs.run_trials(poilc_rs.LiftedOperator.from_markov(np.r_[1.0, np.zeros(n - 1)], "dense"),
                                np.zeros(n), poilc_rs.PTypeILC(gain=0.0), 0,
                                noise=poilc_rs.GaussianNoise(2.0), seed=seed)
        assert np.allclose(-h.final_error, gaussian_noise(2.0, seed, 0, n), rtol=1e-15, atol=0)
    assert G.dim == zero.size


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
