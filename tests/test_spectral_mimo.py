"""Certified spectral bounds of MIMO and time-varying lifted operators (issue 14, item 3):
the brackets of ``poilc_rs.spectral`` contain the dense values of the NumPy reference
(``numpy.linalg.svd``/``eigvalsh`` of the dense G) and the estimates match them to 1e−10
relative; the exact counts agree with the dense spectra; a non-square G is refused by name."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from poilc_rs import _core
from poilc_rs import spectral as sp
from poilc_rs.reference import spectral as ref

RTOL = 1e-10


class _Op:
    """The smallest wrapper the spectral functions accept: the core's operator as ``_core``."""

    def __init__(self, core: _core.LiftedOperator) -> None:
        self._core = core


def _stable(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.uniform(-1, 1, (n, n))
    return a * rng.uniform(0.5, 0.95) / np.abs(a).sum(axis=1).max()


def _mimo(seed: int, n: int, m: int, p: int, feedthrough: bool) -> _core.Plant:
    rng = np.random.default_rng(seed)
    d = rng.uniform(-1, 1, (p, m)) if feedthrough else np.zeros((p, m))
    return _core.Plant(_stable(rng, n), rng.uniform(-1, 1, (n, m)), rng.uniform(-1, 1, (p, n)), d, None)


def _ltv(seed: int, n: int, m: int, p: int, samples: int) -> _core.TimeVaryingPlant:
    rng = np.random.default_rng(seed)
    a = np.stack([_stable(rng, n) for _ in range(samples)])
    b = rng.uniform(-1, 1, (samples, n, m))
    c = rng.uniform(-1, 1, (samples, p, n))
    return _core.TimeVaryingPlant(a, b, c, np.zeros((samples, p, m)), None)


def _close(estimate: float, exact: float, scale: float) -> bool:
    return abs(estimate - exact) <= RTOL * max(abs(exact), 1e-6 * scale)


def _check(G: _Op) -> None:
    dense = np.asarray(G._core.to_dense())
    exact_s2 = ref.s2_bounds(G).estimate
    assert exact_s2 == pytest.approx(np.linalg.svd(dense, compute_uv=False)[0] ** 2, rel=1e-14)
    got = sp.s2_bounds(G, method="matrix-free")
    assert exact_s2 in got.s2, (got, exact_s2)
    assert _close(got.s2.estimate, exact_s2, exact_s2), (got, exact_s2)
    assert got.s2.width <= 1.01e-10 * got.s2.estimate + 1e-13 * got.s2.estimate
    assert got.inertia_method in ("state-space", "levinson")
    m, p = G._core.inputs, G._core.outputs
    if m != p:
        with pytest.raises(ValueError, match=f"m = {m}.*p = {p}"):
            sp.spectral_bounds(G, method="matrix-free")
        with pytest.raises(ValueError, match=f"m = {m}"):
            ref.spectral_bounds(G)
        return
    exact = ref.spectral_bounds(G)
    bounds = sp.spectral_bounds(G, method="matrix-free")
    radius = max(abs(exact.lambda_min.estimate), abs(exact.lambda_max.estimate))
    dim = G._core.horizon * p
    for name in ("lambda_min", "lambda_max", "s2"):
        value = getattr(exact, name).estimate
        bracket = getattr(bounds, name)
        # the dense values by LAPACK carry their own rounding: ~dim ε of the spectral radius (as
        # in test_properties.py's SISO check)
        allowance = 8 * dim * np.finfo(float).eps * (radius if name != "s2" else value)
        assert bracket.lower - allowance <= value <= bracket.upper + allowance, (name, bracket, value)
        assert _close(bracket.estimate, value, radius if name != "s2" else value), (name, bracket, value)
    assert bounds.definiteness == exact.definiteness
    negative, shift, _ = sp.symmetric_part_inertia(G, 0.0)
    eig = np.linalg.eigvalsh(dense + dense.T)
    # A count decides the sign of M − σI up to rounding (rust/spectral/inertia): an eigenvalue
    # within rounding of the shift may fall either way. So may LAPACK's: a plant with n = 1 and
    # D = 0 gives G + Gᵀ a null space of dimension up to N(p − 1) (seed 2, m = p = 3, N = 20:
    # 20 eigenvalues of size 1e−16, and the dense count at 0 is 30 where 20 are below −1e−13).
    # Away from the shift the count is exact.
    rounding = 8 * dim * np.finfo(float).eps * max(radius, float(np.abs(eig).max()))
    assert int(np.sum(eig < shift - rounding)) <= negative <= int(np.sum(eig < shift + rounding)), (negative, eig)


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 6),
    m=st.integers(1, 3),
    p=st.integers(1, 3),
    samples=st.integers(20, 120),
    feedthrough=st.booleans(),
)
def test_mimo_plants_are_certified(seed: int, n: int, m: int, p: int, samples: int, feedthrough: bool) -> None:
    plant = _mimo(seed, n, m, p, feedthrough)
    G = _Op(_core.LiftedOperator.from_plant(plant, samples))
    _check(G)
    g = G._core.markov_parameters()
    assert g is not None
    _check(_Op(_core.LiftedOperator.from_markov(g, "fft", p, m)))


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 4),
    m=st.integers(1, 3),
    p=st.integers(1, 3),
    samples=st.integers(10, 90),
)
def test_time_varying_plants_are_certified(seed: int, n: int, m: int, p: int, samples: int) -> None:
    G = _Op(_core.LiftedOperator.from_time_varying(_ltv(seed, n, m, p, samples), "recursion"))
    assert G._core.markov_parameters() is None
    _check(G)


def test_singular_values_are_counted_for_block_operators() -> None:
    plant = _mimo(5, 3, 2, 3, True)
    G = _Op(_core.LiftedOperator.from_plant(plant, 30))
    sv = np.linalg.svd(np.asarray(G._core.to_dense()), compute_uv=False)
    g = G._core.markov_parameters()
    assert g is not None
    by_markov = _Op(_core.LiftedOperator.from_markov(g, "fft", 3, 2))
    for gamma in (0.5 * (sv[1] + sv[2]), 1.01 * sv[0], 0.3 * sv[0]):
        expected = int(np.sum(sv > gamma))
        assert sp.singular_values_above(G, gamma)[0] == expected
        assert sp.singular_values_above(by_markov, gamma)[0] == expected


def test_siso_s2_bounds_is_the_spectral_bounds_s2() -> None:
    plant = _core.Plant(np.array([[0.9, 0.1], [-0.2, 0.8]]), np.array([[0.0], [1.0]]), np.eye(1, 2), np.zeros((1, 1)))
    G = _Op(_core.LiftedOperator.from_plant(plant, 400))
    assert sp.s2_bounds(G, method="matrix-free").s2 == sp.spectral_bounds(G, method="matrix-free").s2
