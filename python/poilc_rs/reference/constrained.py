"""NumPy reference of constrained ILC: the per-trial QP of issue 16 solved densely.

u_{j+1} = u_j + Δ with Δ the minimiser of (eq. C1 of ``rust/constrained/mod.rs``)

    J(Δ) = ‖e_j − G Δ‖²_Q + ‖Δ‖²_R + q ‖u_j + Δ‖²

subject to u_min ≤ u_j + Δ ≤ u_max, |u_{j+1}(t+1) − u_{j+1}(t)| ≤ du_max (input by input) and
y_min ≤ y_j + G Δ ≤ y_max, entry by entry. With m inputs and p outputs over N samples the
signals are flat and time-major (sample t's channels contiguous) and G is the dense (N·p)×(N·m)
lifted matrix. Q and R are block-diagonal with one p×p (m×m) block per sample, given as a
number (times I), one number per sample (times I), an (N, k) array (a diagonal per sample and
channel), a square (k, k) symmetric positive semidefinite matrix (also when N = k) or (N, k, k)
matrices; q ≥ 0 with every R_t + q I positive definite. Limits are numbers, 1-D arrays (one per
sample for one channel, one per channel for several), (samples, k) arrays, or None; ±inf is no
limit. Here Δ is the only variable: P = Gᵀ Q G + R + q I, c = q u − Gᵀ Q e, and the limit rows
I, −I, the first-difference matrix (per input) and ±G, solved by the ``clarabel`` Python package
(a test extra). The Rust core solves the same QP on the sparse state-space form; this is the
oracle it is checked against, for small N.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray, as_float_array, as_real, as_vector

__all__ = ["constrained_cost", "constrained_update"]


def _per_channel(value: Any, name: str, samples: int, k: int, absent: float) -> FloatArray:
    """A limit as ``samples``·``k`` time-major entries; ``None`` is ``absent`` (±inf) everywhere."""
    if value is None:
        return np.full(samples * k, absent)
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full((samples, k), float(array))
    elif array.ndim == 1 and k > 1:
        if array.shape != (k,):
            raise ValueError(f"{name}: has shape {array.shape}, expected one value per channel ({k},)")
        array = np.tile(array, (samples, 1))
    elif array.ndim == 1:
        array = array[:, None]
    if array.shape != (samples, k):
        raise ValueError(f"{name}: has shape {array.shape}, expected one value or ({samples}, {k})")
    if np.isnan(array).any() or (array == -absent).any():
        raise ValueError(f"{name}: every entry must be a number, or {absent} for no limit")
    return array.ravel()


def _blocks(value: Any, name: str, samples: int, k: int) -> FloatArray:
    """A weight as ``samples`` symmetric k×k blocks, checked (finite, ≥ 0, symmetric, PSD)."""
    w = np.asarray(value, dtype=float)
    if not np.isfinite(w).all():
        raise ValueError(f"{name}: weights must be finite")
    eye = np.eye(k)
    if w.ndim == 0:
        blocks = np.broadcast_to(float(w) * eye, (samples, k, k))
    elif w.ndim == 1:
        if w.shape != (samples,):
            raise ValueError(f"{name}: has shape {w.shape}, expected one value per sample ({samples},)")
        blocks = w[:, None, None] * eye
    elif w.ndim == 2 and w.shape[0] == w.shape[1]:
        if w.shape != (k, k):
            raise ValueError(f"{name}: is {w.shape[0]}×{w.shape[0]}, expected {k}×{k}")
        blocks = np.broadcast_to(w, (samples, k, k))
    elif w.ndim == 2:
        if w.shape != (samples, k):
            raise ValueError(f"{name}: has shape {w.shape}, expected ({samples}, {k})")
        blocks = w[:, :, None] * eye
    elif w.ndim == 3 and w.shape == (samples, k, k):
        blocks = w
    else:
        raise ValueError(
            f"{name}: has shape {w.shape}, expected a number, ({samples},), ({samples}, {k}) or ({k}, {k})"
        )
    if w.ndim <= 1 or (w.ndim == 2 and w.shape[0] != w.shape[1]):
        if (w < 0).any():
            raise ValueError(f"{name}: weights must be ≥ 0")
        return np.array(blocks)
    scale = np.abs(blocks).max(initial=0.0)
    if np.abs(blocks - np.swapaxes(blocks, 1, 2)).max(initial=0.0) > 1e-12 * scale:
        raise ValueError(f"{name}: must be symmetric")
    sym = 0.5 * (blocks + np.swapaxes(blocks, 1, 2))
    if np.linalg.eigvalsh(sym).min() < -1e-12 * scale:
        raise ValueError(f"{name}: must be positive semidefinite")
    return np.array(sym)


def _dimensions(G: FloatArray, horizon: int | None) -> tuple[int, int, int]:
    """(N, m, p) of the (N·p)×(N·m) matrix G; N = its columns when ``horizon`` is None (SISO)."""
    n = G.shape[1] if horizon is None else int(horizon)
    if n <= 0 or G.shape[0] % n or G.shape[1] % n:
        raise ValueError(f"G: has shape {G.shape}, not (N·p, N·m) for N = {n}")
    return n, G.shape[1] // n, G.shape[0] // n


def _block_diagonal(blocks: FloatArray) -> FloatArray:
    samples, k, _ = blocks.shape
    out = np.zeros((samples * k, samples * k))
    for t in range(samples):
        out[t * k : (t + 1) * k, t * k : (t + 1) * k] = blocks[t]
    return out


def constrained_cost(
    G: Any, u: Any, e: Any, delta: Any, Q: Any, R: Any, input_weight: float = 0.0, horizon: int | None = None
) -> float:
    """J(Δ) of (C1): ‖e − G Δ‖²_Q + ‖Δ‖²_R + q ‖u + Δ‖² (Q, R in any form of the module doc;
    ``horizon`` N, default the columns of G: one input and output)."""
    G, u, e, delta = (np.asarray(v, dtype=float) for v in (G, u, e, delta))
    n, m, p = _dimensions(G, horizon)
    error, nxt = e - G @ delta, u + delta
    Qb = _block_diagonal(_blocks(Q, "Q", n, p))
    Rb = _block_diagonal(_blocks(R, "R", n, m))
    return float(error @ Qb @ error + delta @ Rb @ delta + input_weight * float(nxt @ nxt))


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
    horizon: int | None = None,
) -> tuple[str, FloatArray]:
    """One trial of constrained ILC: ``("solved", u_next)`` or ``("infeasible", u)``.

    ``G`` is the (N·p)×(N·m) lifted matrix (``horizon`` N, default its columns: one input and
    output), ``u`` = u_j, ``e`` = e_j and ``y`` = Y_j flat and time-major (the measured output;
    the output limits bound y + G Δ). Raises ``ValueError`` naming the argument for bad weights
    or limits (the same rules as the Rust core) and ``ArithmeticError`` when the solver stops
    without an answer.
    """
    import clarabel
    from scipy import sparse

    G = as_float_array(G, "G", ndim=2)
    n, m, p = _dimensions(G, horizon)
    u = as_vector(u, "u", n * m)
    e = as_vector(e, "e", n * p)
    y = as_vector(y, "y", n * p)
    q = as_real(input_weight, "input_weight", minimum=0.0)
    Qb = _block_diagonal(_blocks(Q, "Q", n, p))
    Rblocks = _blocks(R, "R", n, m)
    if (np.linalg.eigvalsh(Rblocks).min(axis=1) + q <= 0).any():
        raise ValueError("R: R + input_weight·I must be positive definite at every sample (J strictly convex)")
    Rb = _block_diagonal(Rblocks)
    lo_u = _per_channel(u_min, "u_min", n, m, -np.inf)
    hi_u = _per_channel(u_max, "u_max", n, m, np.inf)
    du = _per_channel(du_max, "du_max", n - 1, m, np.inf)
    lo_y = _per_channel(y_min, "y_min", n, p, -np.inf)
    hi_y = _per_channel(y_max, "y_max", n, p, np.inf)
    if (du < 0).any():
        raise ValueError("du_max: a rate limit must be ≥ 0")
    if (lo_u > hi_u).any():
        raise ValueError("u_min: exceeds u_max")
    if (lo_y > hi_y).any():
        raise ValueError("y_min: exceeds y_max")

    size = n * m
    P = G.T @ Qb @ G + Rb + q * np.eye(size)
    c = q * u - G.T @ (Qb @ e)
    # Row (t, i): Δ_{t+1, i} − Δ_{t, i}.
    difference = np.kron(np.eye(n, k=1)[: n - 1] - np.eye(n)[: n - 1], np.eye(m))
    rate = u[m:] - u[:-m]
    blocks = [
        (np.eye(size), hi_u - u),
        (-np.eye(size), u - lo_u),
        (difference, du - rate),
        (-difference, du + rate),
        (G, hi_y - y),
        (-G, y - lo_y),
    ]
    rows = [(mat[np.isfinite(b)], b[np.isfinite(b)]) for mat, b in blocks]
    A = np.vstack([mat for mat, _ in rows] + [np.zeros((0, size))])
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
