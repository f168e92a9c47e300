"""
Plotting a ``TrialHistory``
===========================

:func:`poilc_rs.run_trials` returns a :class:`poilc_rs.TrialHistory`: the error norm of every
measured trial, the law's per-update quantities (β, ρ², F, Ψ, Φ and the cost J for the
adaptive law), the per-trial certificate (Theorem 1 and the Lemma), the final signals and —
with ``record_outputs=True`` — every output. This example plots them for the paper's
adaptive-weight law on the paper-consistent vehicle model, a run in which the law's own
certificate fails.
"""

import matplotlib.pyplot as plt
import numpy as np
import poilc_rs
from poilc_rs import hssv

N, dt = 2000, hssv.SAMPLING_TIME
plant = hssv.model("paper-consistent", dt)
t = hssv.time_grid(N, dt, plant.relative_degree)
r = hssv.pitch_rate_command(t, T=2.0)
history = poilc_rs.run_trials(
    plant, r, poilc_rs.AdaptiveWeightPOILC(w=1.0), trials=60, x0=hssv.INITIAL_STATE, record_outputs=True
)
print(history)
print("Theorem 1 held in", int(history.theorem_held.sum()), "of", history.updates, "updates")
print("Lemma (eq. 31) held in", int(history.lemma_held.sum()), "of", history.updates, "updates")

# %%
# The quick look
# --------------
# :meth:`poilc_rs.TrialHistory.plot` draws the error norm per trial and, given the reference,
# the last trial's output against it (the ``plot`` extra).

history.plot(r, title="adaptive-weight POILC, paper-consistent model")
plt.show()

# %%
# The error norm, the law's quantities and the certificate
# --------------------------------------------------------
# ``error_norm`` has one entry per measured trial (K + 1), the per-update arrays one per update
# (K), entry j for the update made from trial j. Left: the error and the Lemma's bound
# :math:`\rho_{j+1}\|E_j\|`, with a triangle where the error rose (Theorem 1 failed). Middle: eq. 28
# makes :math:`F_j` alternate between :math:`-\lambda_\max` and :math:`-\lambda_\min` of
# :math:`G + G^T`, and :math:`\beta_{j+1}` alternates with it. Right: the contraction
# :math:`\rho^2_{j+1}` the law computed, against the one measured; every other update, the measured
# one exceeds it — and exceeds 1.

j = np.arange(history.updates)
rose = ~history.theorem_held
fig, (ax0, ax1, ax2) = plt.subplots(1, 3, figsize=(13, 3.8), layout="constrained")
ax0.plot(history.error_norm, "k.-", label=r"$\|E_j\|$")
ax0.plot(j[rose] + 1, history.error_norm[1:][rose], "rv", ms=7, label=r"$\|E_{j+1}\| > \|E_j\|$")
ax0.plot(j + 1, history.rho * history.error_norm[:-1], "--", color="C0", label=r"$\rho_{j+1}\|E_j\|$")
ax0.set(xlabel="trial j", ylabel="rad/s", title="error norm and the Lemma's bound")
ax0.legend(fontsize="small")

first = j < 12
ax1.plot(j[first], history.beta[first], "o-", label=r"$\beta_{j+1}$")
ax1.axhline(0, color="0.7", lw=1)
ax1.set(xlabel="update j", ylabel=r"$\beta_{j+1}$", title="gain β and the F of eq. 28 (first 12)")
twin = ax1.twinx()
twin.plot(j[first], history.f[first], "s:", color="C1", label="$F_j$")
twin.set_ylabel("$F_j$", color="C1")
lines = ax1.get_lines()[:1] + twin.get_lines()
ax1.legend(lines, [line.get_label() for line in lines], loc="center right", fontsize="small")

ax2.plot(j, history.rho_squared, "o", ms=4, label=r"$\rho^2_{j+1}$ (eq. 27)")
ax2.plot(j, history.ratio**2, "x", label=r"measured $\|E_{j+1}\|^2 / \|E_j\|^2$")
ax2.axhline(1, color="0.7", lw=1)
ax2.set(xlabel="update j", title="promised and measured contraction")
ax2.legend(fontsize="small")
plt.show()

# %%
# Every output, trial by trial
# ----------------------------
# ``outputs`` holds :math:`Y_0 \dots Y_K` as rows (only with ``record_outputs=True``: it is
# :math:`(K + 1) \times N` numbers).

errors = history.outputs - r
largest = float(np.abs(errors).max())
fig, ax = plt.subplots(figsize=(8, 3.8), layout="constrained")
image = ax.imshow(
    errors,
    aspect="auto",
    origin="lower",
    extent=(t[0], t[-1], -0.5, history.outputs.shape[0] - 0.5),
    cmap="RdBu_r",
    vmin=-largest,
    vmax=largest,
)
fig.colorbar(image, ax=ax, label="$Y_j - r$ (rad/s)")
ax.set(xlabel="time (s)", ylabel="trial j", title="tracking error of every trial")
plt.show()
