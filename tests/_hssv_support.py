"""Test support for the HSSV model: an independent ZOH, printed-figure comparison, dense G.

The ZOH here (scipy's expm of the augmented matrix) is an oracle for tests only; the library's
one ZOH is ``poilc_rs.StateSpace.from_continuous``.
"""

from __future__ import annotations

from decimal import Decimal

import numpy as np
import scipy.linalg


def oracle_zero_order_hold(a, b, c, d, dt):
    """(A_d, B_d, C, D) from exp([[A, B], [0, 0]] dt)."""
    a = np.asarray(a, dtype=float)
    n = a.shape[0]
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n] = a * dt
    augmented[:n, n] = np.asarray(b, dtype=float) * dt
    phi = scipy.linalg.expm(augmented)
    return phi[:n, :n], phi[:n, n].copy(), np.asarray(c, dtype=float).copy(), float(d)


def printed_tolerance(printed: str) -> float:
    """Half a unit in the last printed digit: '0.603381' -> 5e-7, '45169' -> 0.5, '6.43e-5' -> 5e-8."""
    exponent = Decimal(printed).as_tuple().exponent
    return 0.5 * 10.0 ** int(exponent)


def assert_matches_printed(value: float, printed: str, what: str) -> None:
    """``value`` rounds to the figure printed in the notes (to the digits printed)."""
    tolerance = printed_tolerance(printed)
    expected = float(printed)
    assert abs(value - expected) <= tolerance, (
        f"{what}: computed {value!r}, notes print {printed} (tolerance ±{tolerance:g})"
    )


def markov_parameters(a_d, b_d, c, count):
    """g_1 … g_count = C A^(k-1) B for a relative-degree-1 plant (D = 0)."""
    g = np.empty(count)
    x = np.asarray(b_d, dtype=float).copy()
    for k in range(count):
        g[k] = c @ x
        x = a_d @ x
    return g


def dense_lifted(g):
    """The N×N lower-triangular Toeplitz G of eq. 13 from its first column."""
    return scipy.linalg.toeplitz(g, np.zeros_like(g))
