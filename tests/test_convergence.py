"""poilc_rs.convergence (issue 15, item 6): the certified bracket of ‖Q (I − L G_p)‖₂ contains
the dense SVD norm on random systems and laws; the frequency check agrees with the dense
evaluation from the impulse responses; a set of plants gives the max over single calls, and
names the plant that attains it; bad input is named."""

from __future__ import annotations

from typing import Any

import numpy as np
import poilc_rs
import pytest
from helpers.filter_laws import filter_laws, inverse_radius
from helpers.systems import random_stable_system, stable_systems
from hypothesis import given, settings
from hypothesis import strategies as st
from poilc_rs import reference
from poilc_rs.analysis import frequency_magnitude


def _fits(law: Any, model: poilc_rs.StateSpace) -> bool:
    return not (isinstance(law, poilc_rs.InverseModelILC) and inverse_radius(model) > 1 - 1e-3)


@settings(max_examples=60, deadline=None)
@given(stable_systems(max_order=3), stable_systems(max_order=3), st.integers(2, 30), st.data())
def test_bracket_contains_the_dense_norm(model_m: Any, plant_m: Any, n: int, data: Any) -> None:
    model, plant = poilc_rs.StateSpace(*model_m), poilc_rs.StateSpace(*plant_m)
    s2 = float(np.linalg.norm(reference.lower_toeplitz(reference.convergence.markov(model, n)), 2) ** 2)
    law = data.draw(filter_laws(n, max(s2, 1e-6)))
    if not _fits(law, model):
        return
    method = data.draw(st.sampled_from(["matrix-free", "dense"]))
    bound = poilc_rs.convergence(model, law, plant, n=n, method=method).lifted_bound
    want = reference.convergence.lifted_norm(model, law, plant, n)
    slack = 1e-8 * (1.0 + want)
    assert bound.lower - slack <= want <= bound.upper + slack, (bound, want)
    assert bound.lower <= bound.estimate <= bound.upper
    if bound.certificate == "counted":
        assert bound.upper - bound.lower <= 1e-6 * (1.0 + want), bound


@settings(max_examples=40, deadline=None)
@given(stable_systems(max_order=3), st.floats(-1.0, 1.0), st.integers(5, 40))
def test_p_type_bracket_is_the_dense_norm(plant_m: Any, gain: float, n: int) -> None:
    plant = poilc_rs.StateSpace(*plant_m)
    bound = poilc_rs.convergence(plant, poilc_rs.PTypeILC(gain), n=n, method="matrix-free").lifted_bound
    want = reference.convergence.lifted_norm(plant, poilc_rs.PTypeILC(gain), plant, n)
    assert bound.certificate == "counted"
    assert bound.lower - 1e-8 * (1 + want) <= want <= bound.upper + 1e-8 * (1 + want)


@settings(max_examples=40, deadline=None)
@given(stable_systems(max_order=3), stable_systems(max_order=3), st.data())
def test_frequency_check_agrees_with_the_dense_evaluation(model_m: Any, plant_m: Any, data: Any) -> None:
    model, plant = poilc_rs.StateSpace(*model_m), poilc_rs.StateSpace(*plant_m)
    # The impulse responses must have decayed within the reference's terms.
    if max(np.max(np.abs(np.linalg.eigvals(m[0]))) for m in (model_m, plant_m)) > 0.99:
        return
    law = data.draw(filter_laws(20, 1.0))
    if not _fits(law, model):
        return
    omega = np.linspace(0.0, np.pi, 64)
    got = frequency_magnitude(model, law, plant, omega)
    want = reference.convergence.frequency_magnitude(model, law, plant, omega, terms=8192)
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9 * (1 + np.max(want)))
    result = poilc_rs.convergence(model, law, plant, n=20, grid=64)
    check = result.frequency[0]
    np.testing.assert_array_equal(check.magnitude, got)
    assert check.sup == np.max(got) and check.satisfied == (check.sup < 1)


def _double_mass_like(seed: int) -> poilc_rs.StateSpace:
    return poilc_rs.StateSpace(*random_stable_system(seed, 2, 0.9, False))


def test_a_set_of_plants_is_the_max_over_single_calls() -> None:
    model = _double_mass_like(3)
    law = poilc_rs.FilteredILC(0.8, ([0.3], [1.0, -0.7]), lead=1, q_zero_phase=False)
    plants = [_double_mass_like(s) for s in range(4, 10)]
    together = poilc_rs.convergence(model, law, plants, n=300, workers=3)
    single = [poilc_rs.convergence(model, law, p, n=300) for p in plants]
    uppers = [s.lifted_bound.upper for s in single]
    sups = [s.frequency_sup for s in single]
    assert [b.upper for b in together.lifted] == uppers
    assert together.worst_lifted == int(np.argmax(uppers))
    assert together.lifted_bound.upper == max(uppers)
    assert together.worst_frequency == int(np.argmax(sups)) and together.frequency_sup == max(sups)
    assert together.monotone == all(s.lifted_bound.monotone for s in single)


def test_perturbations_of_the_model_are_its_perturbed_plants() -> None:
    model = _double_mass_like(11)
    law = poilc_rs.FilteredILC.pd_type(0.5, 0.1, Q=([0.4], [1.0, -0.6]), q_zero_phase=False)
    box = poilc_rs.box_vertices((0.05, 0.05, 0.05))
    result = poilc_rs.convergence(model, law, box, n=200)
    assert len(result.lifted) == len(box)
    for (da, db, dc), bound in zip(box.deltas, result.lifted, strict=True):
        plant = poilc_rs.perturb_plant(model, da, db, dc, domain="discrete")
        assert bound == poilc_rs.convergence(model, law, plant, n=200).lifted_bound


def test_continuous_perturbations_scale_the_continuous_matrices() -> None:
    # Eq. 65 in the continuous domain scales the continuous-time A, B, C, then holds them: the
    # plants are those of perturb_plant on the continuous system, not on the discrete model
    # (whose matrices are not continuous-time ones; scaling those gave unstable plants here).
    a = np.array([[0.0, 1.0], [-4.0, -0.4]])
    b, c, dt = np.array([0.0, 1.0]), np.array([1.0, 0.0]), 0.01
    continuous = (a, b, c, 0.0)
    model = poilc_rs.perturb_plant(poilc_rs.StateSpace(a, b, c, 0.0), 0.0, 0.0, 0.0, domain="continuous", dt=dt)
    law = poilc_rs.FilteredILC(0.5, q_zero_phase=False)
    box = poilc_rs.box_vertices((0.2, 0.1, 0.1), domain="continuous")
    result = poilc_rs.convergence(model, law, box, n=150, continuous_model=continuous)
    for (da, db, dc), plant, bound in zip(box.deltas, result.plants, result.lifted, strict=True):
        want = poilc_rs.perturb_plant(poilc_rs.StateSpace(a, b, c, 0.0), da, db, dc, domain="continuous", dt=dt)
        np.testing.assert_array_equal(plant.A, want.A)
        np.testing.assert_array_equal(plant.B, want.B)
        assert np.max(np.abs(np.linalg.eigvals(plant.A))) < 1.0
        assert bound == poilc_rs.convergence(model, law, want, n=150).lifted_bound
    with pytest.raises(ValueError, match="continuous_model"):
        poilc_rs.convergence(model, law, box, n=150)
    with pytest.raises(ValueError, match="continuous_model"):
        poilc_rs.convergence(model, law, box, n=150, continuous_model=(1.1 * a, b, c, 0.0))


def test_exact_inverse_contracts_by_one_minus_gain() -> None:
    model = _double_mass_like(21)
    if inverse_radius(model) > 0.99:
        pytest.skip("non-minimum-phase draw")
    bound = poilc_rs.convergence(model, poilc_rs.InverseModelILC(0.3), n=500, method="matrix-free").lifted_bound
    assert bound.certificate == "counted"  # no Q (its zero-phase default mode is then moot)
    assert bound.lower <= 0.7 + 1e-9 and 0.7 - 1e-9 <= bound.upper


def test_plot_draws_the_magnitude_against_one() -> None:
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    model = _double_mass_like(3)
    result = poilc_rs.convergence(model, poilc_rs.FilteredILC(0.5), [model, _double_mass_like(4)], n=50, grid=128)
    figure = result.plot()
    lines = figure.axes[0].get_lines()
    assert len(lines) == 3
    assert np.array_equal(lines[-1].get_ydata(), [1.0, 1.0])


@pytest.mark.parametrize(
    ("call", "error", "name"),
    [
        (lambda m: poilc_rs.convergence(m, poilc_rs.GradientPOILC(w=1.0), n=10), TypeError, "law"),
        (lambda m: poilc_rs.convergence(m, poilc_rs.FilteredILC(1.0, lead=10), n=10), ValueError, "lead"),
        (lambda m: poilc_rs.convergence(m, poilc_rs.FilteredILC(1.0), n=0), ValueError, "n"),
        (lambda m: poilc_rs.convergence(m, poilc_rs.FilteredILC(1.0), n=10, grid=1), ValueError, "grid"),
        (lambda m: poilc_rs.convergence(m, poilc_rs.FilteredILC(1.0), [], n=10), ValueError, "plants"),
    ],
)
def test_bad_input_is_named(call: Any, error: type, name: str) -> None:
    with pytest.raises(error, match=rf"^{name}:"):
        call(_double_mass_like(3))


def test_dask_client_gives_the_threaded_result() -> None:
    distributed = pytest.importorskip("distributed")
    import logging

    model = _double_mass_like(3)
    law = poilc_rs.FilteredILC(0.8, ([0.3], [1.0, -0.7]), q_zero_phase=False)
    box = poilc_rs.random_box((0.1, 0.1, 0.1), 7, seed=2)
    local = poilc_rs.convergence(model, law, box, n=100)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None, silence_logs=logging.CRITICAL
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = poilc_rs.convergence(model, law, box, n=100, client=client, chunk_size=3)
    assert remote.lifted == local.lifted
    assert (remote.worst_lifted, remote.worst_frequency) == (local.worst_lifted, local.worst_frequency)
    for a, b in zip(remote.frequency, local.frequency, strict=True):
        np.testing.assert_array_equal(a.magnitude, b.magnitude)
