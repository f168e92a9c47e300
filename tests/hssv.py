"""The two HSSV models of shared/notes/supercavitating-model.md, rebuilt from the physics there
(Dzielski–Kurdila lineage constants, the paper's m and I_yy), continuous (α, q), input δ_c,
output q. ``paper_consistent`` flips the sign of every force term in the α̇ row."""

from __future__ import annotations

import numpy as np


def hssv_continuous(paper_consistent: bool):
    rho, u, rn, cx0, sigma = 998.2, 77.0, 0.0191, 0.82, 0.03
    m, iyy, length = 22.0, 5.1847, 1.8
    xc, xf = 17 / 28 * length, 11 / 28 * length
    kc = 0.5 * rho * u**2 * np.pi * rn**2 * cx0 * (1 + sigma)
    kf = 0.5 * kc
    s = -1.0 if paper_consistent else 1.0
    A = np.array([[-s * kf / (m * u), 1 - s * kf * xf / (m * u**2)], [-xf * kf / iyy, -(xf**2) * kf / (iyy * u)]])
    B = np.array([[-s * kc / (m * u)], [xc * kc / iyy]])
    C = np.array([[0.0, 1.0]])
    D = np.array([[0.0]])
    return A, B, C, D
