"""The lifted output convention against scipy.signal.dlsim (issue 18): align_measurement turns
dlsim's y(0), y(1), … into Y = y(l) … y(l+N−1), and a Learner warns about an unshifted
measurement where that shows."""

from __future__ import annotations

import warnings

import numpy as np
import poilc_rs
import pytest
from poilc_rs import MisalignedMeasurementWarning, align_measurement
from scipy import signal


def resonant_axis(dt: float, omega: float = 2 * np.pi * 2.0, zeta: float = 0.3) -> poilc_rs.StateSpace:
    tf = signal.TransferFunction([omega**2], [1.0, 2 * zeta * omega, omega**2])
    return poilc_rs.StateSpace.from_continuous(tf.to_ss(), dt=dt)


def dlsim(plant: poilc_rs.StateSpace, u: np.ndarray, extra: int = 0) -> np.ndarray:
    """dlsim's output y(0) … y(len(u) + extra − 1), the input padded with ``extra`` zeros."""
    padded = np.concatenate([u, np.zeros((extra, *u.shape[1:]))])
    _, y, _ = signal.dlsim((plant.A, plant.B, plant.C, plant.D, plant.dt), padded)
    return y


def test_align_measurement_of_the_padded_dlsim_output_is_the_lifted_output():
    plant = resonant_axis(0.01)
    u = np.cos(np.arange(200) * 0.05)
    y = dlsim(plant, u, extra=plant.relative_degree)
    assert y.shape == (201, 1)
    np.testing.assert_allclose(align_measurement(y, plant), plant.simulate(u), rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(align_measurement(y, 1, horizon=150), y[1:151, 0])


def test_align_measurement_keeps_several_outputs_and_a_larger_lag():
    # y(k) = x2(k), x2(k+1) = x1(k), x1(k+1) = u(k): relative degree 2, two outputs (x2, 3 x2).
    plant = poilc_rs.StateSpace([[0.0, 0.0], [1.0, 0.0]], [[1.0], [0.0]], [[0.0, 1.0], [0.0, 3.0]], np.zeros((2, 1)))
    assert plant.relative_degree == 2
    u = np.arange(1.0, 7.0)[:, None]
    _, y, _ = signal.dlsim((plant.A, plant.B, plant.C, plant.D, 1.0), np.vstack([u, np.zeros((2, 1))]))
    aligned = align_measurement(y, plant)
    assert aligned.shape == (6, 2)
    np.testing.assert_allclose(aligned, plant.simulate(u))


def test_align_measurement_refuses_an_unpadded_output_saying_how_to_pad():
    with pytest.raises(ValueError, match=r"^y: has 50 samples.*N \+ l = 51.*simulate 1 more sample"):
        align_measurement(np.zeros(50), resonant_axis(0.01), horizon=50)


def _learn(dt: float, n: int, noise: float, aligned: bool, plant_offset: float = 0.1) -> list:
    """Ten Learner updates on a resonant axis measured by dlsim (the model at 2 Hz, the plant at
    2 + plant_offset Hz), aligned or fed dlsim's unshifted y(0) … y(N−1); the warnings issued."""
    model = resonant_axis(dt)
    plant = resonant_axis(dt, 2 * np.pi * (2.0 + plant_offset), 0.3 - plant_offset * 0.3)
    l = model.relative_degree
    t = (l + np.arange(n)) * dt
    reference = np.where(t < 2.0, np.sin(np.pi * t / 2.0) ** 2, 0.0)
    learner = poilc_rs.Learner(model, reference, poilc_rs.NormOptimalILC(w=0.1))
    rng = np.random.default_rng(1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(10):
            y = dlsim(plant, learner.next_input(), extra=l)
            measured = align_measurement(y, plant) if aligned else y[:n, 0]
            learner.update(measured + (rng.normal(0.0, noise, n) if noise else 0.0))
    return [w for w in caught if issubclass(w.category, MisalignedMeasurementWarning)]


def test_an_unshifted_noise_free_dlsim_measurement_is_warned_about():
    # Before issue 18 this learner converged to the input that makes y(k), not y(k+1), track r,
    # without a word; the first dlsim sample y(0) = C x0 never changes with the input.
    (warning,) = _learn(0.01, 300, 0.0, aligned=False)
    message = str(warning.message)
    assert message.startswith("measured_output: looks shifted by the relative degree l = 1")
    assert "did not change at all" in message and "align_measurement" in message


def test_an_unshifted_noisy_measurement_is_warned_about_where_the_shift_shows():
    (warning,) = _learn(0.05, 60, 2e-3, aligned=False)
    assert "delayed by 1 sample" in str(warning.message)


@pytest.mark.parametrize("dt, n, noise", [(0.01, 300, 0.0), (0.01, 300, 2e-3), (0.05, 60, 2e-3)])
def test_aligned_measurements_raise_no_warning(dt, n, noise):
    assert _learn(dt, n, noise, aligned=True) == []


def test_a_lifted_operator_model_is_not_checked():
    model = poilc_rs.LiftedOperator.from_plant(resonant_axis(0.01), 50)
    learner = poilc_rs.Learner(model, np.ones(50), poilc_rs.OwensFengPOILC(w=1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", MisalignedMeasurementWarning)
        for _ in range(3):
            learner.update(np.zeros(50))  # an output that never changes: no l to judge it by
