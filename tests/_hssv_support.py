"""Test support for the HSSV model: import path, an independent ZOH, printed-figure comparison.

The ZOH here (scipy's expm of the augmented matrix) is an oracle for tests only; the library's
one ZOH is ``poilc_rs.StateSpace.from_continuous``. Until the compiled extension exposes it,
:func:`use_library_zoh_or_oracle` patches the oracle in so the model figures can be checked.
"""

from __future__ import annotations

import sys
from decimal import Decimal
from pathlib import Path

import numpy as np
import scipy.linalg

try:
    import poilc_rs.hssv  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
    import poilc_rs.hssv  # noqa: F401


def oracle_zero_order_hold(a, b, c, d, dt):
    """(A_d, B_d, C, D) from exp([[A, B], [0, 0]] dt)."""
    a = np.asarray(a, dtype=float)
    n = a.shape[0]
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n] = a * dt
    augmented[:n, n] = np.asarray(b, dtype=float) * dt
    phi = scipy.linalg.expm(augmented)
    return phi[:n, :n], phi[:n, n].copy(), np.asarray(c, dtype=float).copy(), float(d)


class OracleStateSpace:
    """Stand-in for ``poilc_rs.StateSpace`` (SISO, D = 0 or not) built on the oracle ZOH."""

    def __init__(self, a, b, c, d, dt):
        self.a, self.b, self.c, self.d, self.dt = a, b, c, float(d), dt

    @classmethod
    def from_continuous(cls, a, b, c, d, dt):
        return cls(*oracle_zero_order_hold(a, b, c, d, dt), dt)

    def matrices(self):
        return self.a, self.b, self.c, self.d

    def relative_degree(self):
        if self.d != 0.0:
            return 0
        x = self.b.copy()
        for s in range(1, len(self.b) + 1):
            if abs(self.c @ x) > 1e-12 * np.linalg.norm(self.c) * np.linalg.norm(x):
                return s
            x = self.a @ x
        raise ValueError("zero transfer function")

    def markov_parameters(self, count):
        l = self.relative_degree()
        if l == 0:
            return np.concatenate([[self.d], markov_parameters(self.a, self.b, self.c, count - 1)])
        x = np.linalg.matrix_power(self.a, l - 1) @ self.b
        return markov_parameters(self.a, x, self.c, count)


def library_has_zoh() -> bool:
    try:
        from poilc_rs import StateSpace
    except ImportError:
        return False
    return hasattr(StateSpace, "from_continuous")


def use_library_zoh_or_oracle(monkeypatch) -> None:
    """Leave the library StateSpace in place when the extension has it, else patch in the oracle."""
    if not library_has_zoh():
        from poilc_rs import hssv

        monkeypatch.setattr(hssv, "_state_space_class", lambda: OracleStateSpace)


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
