"""NumPy reference of the norm-optimal ILC update: the normal equation solved densely.

u_{j+1} minimises ‖e_{j+1}‖² + w ‖u_{j+1} − u_j‖² + ρ ‖u_{j+1}‖² with e_{j+1} = e_j − G (u_{j+1} − u_j)
(ρ = ``input_weight``); setting the gradient to zero gives

    ((w + ρ) I + GᵀG) u_{j+1} = (w I + GᵀG) u_j + Gᵀ e_j.

The Rust core (``rust/norm_optimal.rs``) solves the same equation exactly in O(N n²) by Riccati
sweeps on the plant's realisation; this is the plain O(N³) oracle it is checked against.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray, as_float_array, as_real, as_vector


def norm_optimal_update(G: Any, u: Any, e: Any, w: float, input_weight: float = 0.0) -> FloatArray:
    """u_{j+1} from u_j = ``u`` and e_j = ``e`` for the lifted matrix ``G`` (N×N), by
    ``numpy.linalg.solve``. ``w`` and ``input_weight`` must be ≥ 0 with w + input_weight > 0
    (the same rule as the Rust core, which refuses the inverse-model case w = ρ = 0)."""
    G = as_float_array(G, "G", ndim=2)
    if G.shape[0] != G.shape[1]:
        raise ValueError(f"G: must be square, got shape {G.shape}")
    n = G.shape[0]
    u = as_vector(u, "u", n)
    e = as_vector(e, "e", n)
    w = as_real(w, "w", minimum=0.0)
    rho = as_real(input_weight, "input_weight", minimum=0.0)
    if w + rho <= 0.0:
        raise ValueError("w: w = input_weight = 0 (the inverse-model update) is refused; use w > 0")
    GtG = G.T @ G
    lhs = (w + rho) * np.eye(n) + GtG
    rhs = w * u + GtG @ u + G.T @ e
    return np.linalg.solve(lhs, rhs)
