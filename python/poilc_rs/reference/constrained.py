"""NumPy reference of constrained ILC: the per-trial QP of issue 16 solved densely.

u_{j+1} = u_j + Δ with Δ the minimiser of (eq. C1 of ``rust/constrained/mod.rs``)

    J(Δ) = ‖e_j − G Δ‖²_Q + ‖Δ‖²_R + q ‖u_j + Δ‖²

subject to u_min ≤ u_j + Δ ≤ u_max, |u_{j+1}(t+1) − u_{j+1}(t)| ≤ du_max and
y_min ≤ y_j + G Δ ≤ y_max, with per-sample weights Q ≥ 0, R ≥ 0, q ≥ 0 (R + q > 0) and limits
(floats or per-sample arrays; ±inf or None for none). Here Δ is the only variable and G the
dense N×N lifted matrix: P = Gᵀ Q G + R + q I, c = q u − Gᵀ Q e, and the limit rows I, −I, the
first-difference matrix and ±G, solved by the ``clarabel`` Python package (a test extra). The
Rust core solves the same QP on the sparse state-space form in O(N) per iteration; this is the
O(N³) oracle it is checked against, for small N.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray, as_float_array, as_real, as_vector

__all__ = ["constrained_cost", "constrained_update"]


def _per_sample(value: Any, name: str, length: int, absent: float) -> FloatArray:
    """A weight or limit as ``length`` entries; ``None`` is ``absent`` (±inf) everywhere."""
    if value is None:
        return np.full(length, absent)
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full(length, float(array))
    if array.shape != (length,):
        raise ValueError(f"{name}: has shape {array.shape}, expected one value or {length} per sample")
    if np.isnan(array).any() or (array == -absent).any():
        raise ValueError(f"{name}: every entry must be a number, or {absent} for no limit")
    return array


def constrained_cost(G: Any, u: Any, e: Any, delta: Any, Q: Any, R: Any, input_weight: float = 0.0) -> float:
    """J(Δ) of (C1): ‖e − G Δ‖²_Q + ‖Δ‖²_R + q ‖u + Δ‖² (Q, R numbers or per-sample arrays)."""
    G, u, e, delta = (np.asarray(v, dtype=float) for v in (G, u, e, delta))
    error, nxt = e - G @ delta, u + delta
    Qw, Rw = np.asarray(Q, dtype=float), np.asarray(R, dtype=float)
    return float(np.sum(Qw * error**2) + np.sum(Rw * delta**2) + input_weight * float(nxt @ nxt))


def constrained_update(
    G: Any,
    u: Any,
    e: Any,
    y: Any,
    Q: Any,
    R: Any,
    input_weight: float = 0.0,
    u_min: Any = None,
    u_max: Any = None,
    du_max: Any = None,
    y_min: Any = None,
    y_max: Any = None,
) -> tuple[str, FloatArray]:
    """One trial of constrained ILC: ``("solved", u_next)`` or ``("infeasible", u)``.

    ``G`` is the N×N lifted matrix, ``u`` = u_j, ``e`` = e_j and ``y`` = Y_j (the measured
    output; the output limits bound y + G Δ). Raises ``ValueError`` naming the argument for bad
    weights or limits (the same rules as the Rust core) and ``ArithmeticError`` when the solver
    stops without an answer.
    """
    import clarabel
    from scipy import sparse

    G = as_float_array(G, "G", ndim=2)
    if G.shape[0] != G.shape[1]:
        raise ValueError(f"G: must be square, got shape {G.shape}")
    n = G.shape[0]
    u = as_vector(u, "u", n)
    e = as_vector(e, "e", n)
    y = as_vector(y, "y", n)
    q = as_real(input_weight, "input_weight", minimum=0.0)
    Qw = as_vector(np.broadcast_to(np.asarray(Q, dtype=float), (n,)), "Q", n)
    Rw = as_vector(np.broadcast_to(np.asarray(R, dtype=float), (n,)), "R", n)
    if (Qw < 0).any():
        raise ValueError("Q: weights must be ≥ 0")
    if (Rw < 0).any():
        raise ValueError("R: weights must be ≥ 0")
    if (Rw + q <= 0).any():
        raise ValueError("R: R + input_weight must be > 0 at every sample (J strictly convex)")
    lo_u = _per_sample(u_min, "u_min", n, -np.inf)
    hi_u = _per_sample(u_max, "u_max", n, np.inf)
    du = _per_sample(du_max, "du_max", n - 1, np.inf)
    lo_y = _per_sample(y_min, "y_min", n, -np.inf)
    hi_y = _per_sample(y_max, "y_max", n, np.inf)
    if (du < 0).any():
        raise ValueError("du_max: a rate limit must be ≥ 0")
    if (lo_u > hi_u).any():
        raise ValueError("u_min: exceeds u_max")
    if (lo_y > hi_y).any():
        raise ValueError("y_min: exceeds y_max")

    P = G.T @ (Qw[:, None] * G) + np.diag(Rw + q)
    c = q * u - G.T @ (Qw * e)
    difference = np.eye(n, k=1)[: n - 1] - np.eye(n)[: n - 1]  # row t: Δ_{t+1} − Δ_t
    rate = np.diff(u)
    blocks = [
        (np.eye(n), hi_u - u),
        (-np.eye(n), u - lo_u),
        (difference, du - rate),
        (-difference, du + rate),
        (G, hi_y - y),
        (-G, y - lo_y),
    ]
    rows = [(m[np.isfinite(b)], b[np.isfinite(b)]) for m, b in blocks]
    A = np.vstack([m for m, _ in rows] + [np.zeros((0, n))])
    b = np.concatenate([r for _, r in rows] + [np.zeros(0)])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    # The gap bounds the excess cost J(Δ) − J(Δ*); along a direction of curvature c it leaves
    # √(gap / c) in Δ: at 1e-12 that was 1.5e-6 (c ≈ 0.1, found by the law's hypothesis test,
    # tests/test_constrained_law.py), at 1e-15 about 5e-8.
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-15
    settings.tol_feas = 1e-12
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(np.triu(P)),
        c,
        sparse.csc_matrix(A),
        b,
        [clarabel.NonnegativeConeT(len(b))],
        settings,
    )
    solution = solver.solve()
    status = str(solution.status)
    if status.endswith("PrimalInfeasible"):
        return "infeasible", u.copy()
    if not status.endswith("Solved"):
        raise ArithmeticError(f"the dense constrained-ILC QP stopped with status {status}")
    return "solved", u + np.asarray(solution.x)
