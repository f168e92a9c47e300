"""Shared strategies: random stable SISO systems for the property tests."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

settings.register_profile(
    "default",
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile("default")


def random_stable_system(seed: int, order: int, radius: float, direct: bool):
    """A random discrete SISO system of the given order whose spectral radius is ``radius``
    (< 1): A = radius · M / ρ(M) for a Gaussian M; B, C Gaussian; D = 0 or Gaussian."""
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((order, order))
    A = radius * M / max(np.max(np.abs(np.linalg.eigvals(M))), 1e-12)
    B = rng.standard_normal((order, 1))
    C = rng.standard_normal((1, order))
    D = np.array([[rng.standard_normal() if direct else 0.0]])
    return A, B, C, D


@st.composite
def stable_systems(draw, max_order: int = 6):
    """(A, B, C, D) of a random stable system of order 1 … ``max_order``."""
    seed = draw(st.integers(0, 2**32 - 1))
    order = draw(st.integers(1, max_order))
    radius = draw(st.floats(0.05, 0.995))
    direct = draw(st.booleans())
    return random_stable_system(seed, order, radius, direct)


@st.composite
def horizons(draw, maximum: int = 3000):
    """N from 1 to ``maximum``, with short and long horizons both well represented."""
    return draw(st.one_of(st.integers(1, 40), st.integers(41, maximum)))


def relative_error(actual: np.ndarray, expected: np.ndarray) -> float:
    scale = np.linalg.norm(expected)
    diff = np.linalg.norm(np.asarray(actual) - np.asarray(expected))
    return float(diff / scale) if scale > 0 else float(diff)


@pytest.fixture
def rng():
    return np.random.default_rng(20140428)


def ticks_while_running(work) -> int:
    """Runs ``work`` in a thread and counts how often this thread's loop advances meanwhile.
    With the GIL held by ``work`` for its whole computation, the loop could advance only at
    the interpreter's switch interval (5 ms); released, it spins freely (millions of ticks)."""
    import threading

    done = threading.Event()

    def run():
        try:
            work()
        finally:
            done.set()

    thread = threading.Thread(target=run)
    ticks = 0
    thread.start()
    while not done.is_set():
        ticks += 1
    thread.join()
    return ticks
