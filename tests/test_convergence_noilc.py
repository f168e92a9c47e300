"""poilc_rs.convergence for NormOptimalILC (eqs. C3–C6 of rust/convergence/noilc.rs): the bracket
contains the dense SVD norm of M = I − H⁻¹ (ρ I + G_mᵀ Q G_p) on random systems with model ≠
plant; for the model itself the bound is below 1 at the closed form r/(σ_min² q + r); the
frequency check agrees with the reference; array weights are refused naming ``law``."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
import pytest
from helpers.filter_laws import inverse_radius
from helpers.systems import random_stable_system, stable_systems
from hypothesis import given, settings
from hypothesis import strategies as st
from poilc_rs import reference
from poilc_rs.analysis import frequency_magnitude


@st.composite
def noilc_laws(draw: Any) -> poilc_rs.NormOptimalILC:
    """w log-uniform on [1e-3, 10], ρ = 0 or positive, Q = I or a number."""
    w = 10.0 ** draw(st.floats(-3.0, 1.0))
    rho = draw(st.sampled_from([0.0, 0.0, 0.05, 1.0]))
    q = draw(st.sampled_from([None, 0.5, 3.0]))
    return poilc_rs.NormOptimalILC(w=w, input_weight=rho, Q=q)


def _near(model_m: Any, scale: float, seed: int) -> poilc_rs.StateSpace:
    """The model with every matrix entry perturbed by a relative ``scale`` (a plant near it)."""
    rng = np.random.default_rng(seed)
    A, B, C, D = (np.asarray(m, dtype=np.float64) for m in model_m)
    A = A * (1.0 + scale * rng.uniform(-1.0, 1.0, A.shape))
    radius = float(np.max(np.abs(np.linalg.eigvals(A))))
    if radius >= 0.999:
        A = A * 0.99 / radius
    return poilc_rs.StateSpace(A, B * (1.0 + scale * rng.uniform(-1.0, 1.0, B.shape)), C, D)


@settings(max_examples=60, deadline=None)
@given(stable_systems(max_order=3), stable_systems(max_order=3), st.integers(2, 30), noilc_laws(), st.data())
def test_bracket_contains_the_dense_norm(model_m: Any, other_m: Any, n: int, law: Any, data: Any) -> None:
    model = poilc_rs.StateSpace(*model_m)
    # An unrelated plant, or one near the model (where the upper side can fall below 1).
    near = data.draw(st.sampled_from([None, 0.01, 0.1]))
    plant = poilc_rs.StateSpace(*other_m) if near is None else _near(model_m, near, data.draw(st.integers(0, 99)))
    method = data.draw(st.sampled_from(["matrix-free", "dense"]))
    bound = poilc_rs.convergence(model, law, plant, n=n, method=method).lifted_bound
    want = reference.convergence.lifted_norm(model, law, plant, n)
    slack = 1e-8 * (1.0 + want)
    assert bound.certificate == "triangle"
    assert bound.lower - slack <= want <= bound.upper + slack, (bound, want)
    assert bound.lower <= bound.estimate <= bound.upper


@settings(max_examples=40, deadline=None)
@given(stable_systems(max_order=3), st.integers(5, 60), st.floats(-2.0, 1.0), st.sampled_from([None, 0.5, 2.0]))
def test_the_model_itself_is_certified_at_the_closed_form(model_m: Any, n: int, log_w: float, q: Any) -> None:
    # For the model itself M = r (q GᵀG + r)⁻¹: ‖M‖₂ = r/(σ_min² q + r) < 1 (eq. C6 with ΔG = 0).
    model = poilc_rs.StateSpace(*model_m)
    if inverse_radius(model) > 0.95:  # σ̲ is counted on the inverse system: minimum phase only
        return
    w, q_weight = 10.0**log_w, 1.0 if q is None else q
    G = reference.lower_toeplitz(reference.convergence.markov(model, n))
    s_min = float(np.linalg.svd(G, compute_uv=False)[-1])
    if q_weight * s_min**2 < 1e-6 * w:  # the closed form is 1 to within the counts' rounding
        return
    closed = w / (s_min**2 * q_weight + w)
    bound = poilc_rs.convergence(model, poilc_rs.NormOptimalILC(w=w, Q=q), n=n).lifted_bound
    assert bound.lower - 1e-9 <= closed <= bound.upper + 1e-12, (bound, closed)
    assert bound.monotone, bound
    assert bound.upper - closed <= 1e-5 * closed, (bound, closed)


def test_a_plant_near_the_model_is_certified_monotone() -> None:
    model = poilc_rs.StateSpace([[0.8]], [[1.0]], [[0.5]], [[0.0]])
    plant = poilc_rs.StateSpace([[0.8]], [[1.01]], [[0.5]], [[0.0]])  # 1 % gain error
    law = poilc_rs.NormOptimalILC(w=0.1)
    bound = poilc_rs.convergence(model, law, plant, n=300).lifted_bound
    want = reference.convergence.lifted_norm(model, law, plant, 300)
    assert bound.lower - 1e-9 <= want <= bound.upper
    assert bound.monotone, bound


def test_a_non_minimum_phase_model_is_not_certified_below_one() -> None:
    # σ_min(G_m) decays exponentially in N: ‖M‖₂ → 1, and no σ̲ > 0 is counted.
    model = poilc_rs.StateSpace([[0.5]], [[1.0]], [[-1.5]], [[1.0]])
    bound = poilc_rs.convergence(model, poilc_rs.NormOptimalILC(w=1.0), n=100).lifted_bound
    want = reference.convergence.lifted_norm(model, poilc_rs.NormOptimalILC(w=1.0), model, 100)
    assert bound.lower - 1e-9 <= want <= bound.upper + 1e-12  # the dense SVD rounds 1 up
    assert not bound.monotone and bound.upper >= 1.0


@settings(max_examples=30, deadline=None)
@given(stable_systems(max_order=3), stable_systems(max_order=3), noilc_laws())
def test_frequency_check_agrees_with_the_reference(model_m: Any, plant_m: Any, law: Any) -> None:
    if max(np.max(np.abs(np.linalg.eigvals(m[0]))) for m in (model_m, plant_m)) > 0.99:
        return
    model, plant = poilc_rs.StateSpace(*model_m), poilc_rs.StateSpace(*plant_m)
    omega = np.linspace(0.0, np.pi, 64)
    got = frequency_magnitude(model, law, plant, omega)
    want = reference.convergence.frequency_magnitude(model, law, plant, omega, terms=8192)
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9 * (1 + np.max(want)))
    check = poilc_rs.convergence(model, law, plant, n=20, grid=64).frequency[0]
    np.testing.assert_array_equal(check.magnitude, got)


def test_a_set_of_plants_names_the_worst() -> None:
    model = poilc_rs.StateSpace(*random_stable_system(3, 2, 0.9, False))
    plants = [poilc_rs.StateSpace(*random_stable_system(s, 2, 0.9, False)) for s in range(4, 8)]
    law = poilc_rs.NormOptimalILC(w=0.5)
    result = poilc_rs.convergence(model, law, plants, n=40)
    uppers = [poilc_rs.convergence(model, law, p, n=40).lifted_bound.upper for p in plants]
    assert [b.upper for b in result.lifted] == uppers
    assert result.worst_lifted == int(np.argmax(uppers))


@pytest.mark.parametrize(
    "law",
    [poilc_rs.NormOptimalILC(R=np.full(10, 0.5)), poilc_rs.NormOptimalILC(Q=np.ones(10))],
)
def test_array_weights_are_refused_naming_law(law: Any) -> None:
    model = poilc_rs.StateSpace([[0.8]], [[1.0]], [[0.5]], [[0.0]])
    with pytest.raises(ValueError, match=r"^law: NormOptimalILC with an array"):
        poilc_rs.convergence(model, law, n=10)
