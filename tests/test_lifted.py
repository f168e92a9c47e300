"""The lifted operator G of eq. 14 in its three forms, against the dense reference."""

from __future__ import annotations

import numpy as np
import poilc_rs
import pytest
from helpers.profiles import examples
from helpers.systems import horizons, relative_error, stable_systems
from helpers.threads import ticks_while_running
from hypothesis import given, settings
from poilc_rs import reference

TOL = 1e-10


@settings(max_examples=examples(250))
@given(system=stable_systems(), n=horizons())
def test_three_forms_agree_with_the_dense_reference(system, n):
    A, B, C, D = system
    plant = poilc_rs.StateSpace(A, B, C, D)
    G_ref = reference.LiftedOperator.from_plant(reference.StateSpace(A, B, C, D), n)
    g = plant.markov_parameters(n)
    forms = [
        poilc_rs.LiftedOperator.from_plant(plant, n),
        poilc_rs.LiftedOperator.from_markov(g, method="fft"),
        poilc_rs.LiftedOperator.from_markov(g, method="dense"),
    ]
    rng = np.random.default_rng(n)
    u, v = rng.standard_normal(n), rng.standard_normal(n)
    Gu, Gtv = G_ref @ u, G_ref.T @ v
    for G in forms:
        assert relative_error(G @ u, Gu) <= TOL, G.method
        assert relative_error(G.T @ v, Gtv) <= TOL, G.method
        # adjoint identity <G u, v> = <u, G^T v> to rounding
        lhs, rhs = np.dot(G @ u, v), np.dot(u, G.T @ v)
        scale = np.linalg.norm(Gu) * np.linalg.norm(v) + np.linalg.norm(u) * np.linalg.norm(Gtv)
        assert abs(lhs - rhs) <= 1e-13 * scale * max(1.0, np.log2(n + 1))


def test_simulate_is_G_times_u_plus_d(rng):
    A = np.array([[0.8, 0.3], [-0.3, 0.8]])
    plant = poilc_rs.StateSpace(A, [1.0, 0.5], [0.2, 1.0], 0.0)
    n = 500
    u, x0 = rng.standard_normal(n), rng.standard_normal(2)
    G = poilc_rs.LiftedOperator.from_plant(plant, n)
    np.testing.assert_allclose(plant.simulate(u, x0), G @ u + plant.free_response(x0, n), rtol=1e-12, atol=1e-13)


def test_dense_form_is_the_toeplitz_matrix_of_eq_14():
    g = np.array([2.0, -1.0, 0.5, 0.25])
    expected = np.array([[2, 0, 0, 0], [-1, 2, 0, 0], [0.5, -1, 2, 0], [0.25, 0.5, -1, 2.0]])
    for method in ("fft", "dense"):
        G = poilc_rs.LiftedOperator.from_markov(g, method=method)
        np.testing.assert_array_equal(G.to_dense(), expected)
        np.testing.assert_allclose(G @ np.eye(4), expected, atol=1e-15)
        np.testing.assert_allclose(G.T @ np.eye(4), expected.T, atol=1e-15)
    np.testing.assert_array_equal(reference.LiftedOperator.from_markov(g).to_dense(), expected)


def test_to_dense_refuses_beyond_the_documented_size():
    G = poilc_rs.LiftedOperator.from_markov(np.ones(poilc_rs.DENSE_MAX_DIM + 1))
    with pytest.raises(MemoryError, match="dense"):
        G.to_dense()
    with pytest.raises(MemoryError):
        poilc_rs.LiftedOperator.from_markov(np.ones(poilc_rs.DENSE_MAX_DIM + 1), method="dense")


def test_scipy_linear_operator_view(rng):
    pytest.importorskip("scipy")
    plant = poilc_rs.StateSpace([[0.5]], [1.0], [1.0], 0.0)
    G = poilc_rs.LiftedOperator.from_plant(plant, 50)
    op = G.as_linear_operator()
    v = rng.standard_normal(50)
    np.testing.assert_allclose(op.matvec(v), G @ v)
    np.testing.assert_allclose(op.rmatvec(v), G.T @ v)


def test_long_products_release_the_gil():
    """While one thread runs a long recursion in Rust, Python code in another keeps running."""
    plant = poilc_rs.StateSpace(np.diag([0.9, 0.5, 0.3, 0.1]) + 0.01, np.ones(4), np.ones(4), 0.0)
    n = 3_000_000
    G = poilc_rs.LiftedOperator.from_plant(plant, n)
    u = np.ones(n)

    def work():
        for _ in range(3):
            G @ u
            G.T @ u

    assert ticks_while_running(work) > 10_000


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_operand_entry_is_named_by_its_index_in_the_operands_shape(bad):
    """The Rust-backed operator leaves the finiteness check of an operand to its core's single
    vectorised pass; the error must still name the entry as the NumPy reference does, in the
    operand's own shape ((row, column) of a signal), for G @ and G.T @."""
    rng = np.random.default_rng(7)
    A, B, C = np.diag([0.5, -0.3, 0.2]), rng.standard_normal((3, 2)), rng.standard_normal((2, 3))
    n = 6
    ops = [
        poilc_rs.LiftedOperator.from_plant(poilc_rs.StateSpace(A, B, C, np.zeros((2, 2))), n),
        reference.LiftedOperator.from_plant(reference.StateSpace(A, B, C, np.zeros((2, 2))), n),
    ]
    signal = rng.standard_normal((n, 2))
    signal[4, 1] = bad
    stacked = signal.ravel()
    for G in ops:
        for product in (lambda x: G @ x, lambda x: G.T @ x):
            with pytest.raises(ValueError, match=rf"^v: entry \(4, 1\) is {bad}; every entry must be finite$"):
                product(signal)
            with pytest.raises(ValueError, match=rf"^v: entry 9 is {bad}; every entry must be finite$"):
                product(stacked)
