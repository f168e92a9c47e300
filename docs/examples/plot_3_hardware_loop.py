"""
The hardware loop with ``Learner``, against simulated hardware
==============================================================

On a real machine the trials are not simulated by the library: you apply the input, record the
output and hand it back. :class:`poilc_rs.Learner` does one learning update at a time:

1. ``u = learner.next_input()`` — the input :math:`U_j` for the coming trial;
2. run the trial, measure :math:`Y_j`, **aligned as the lifted output** :math:`y(l) \\dots
   y(l+N-1)` (see the guide's conventions);
3. ``learner.update(y)`` — forms :math:`E_j = r - Y_j` and moves to :math:`U_{j+1}`.

Here the "hardware" is ``scipy.signal.dlsim`` of a plant that differs from the learner's model
(a 5 % stiffer resonance, 10 % less damping), plus Gaussian measurement noise. Halfway, the
learner is saved to a file and restored, as between two working days.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import poilc_rs
from scipy import signal

dt, N = 0.01, 300


def resonant_axis(omega, zeta):
    tf = signal.TransferFunction([omega**2], [1.0, 2 * zeta * omega, omega**2])
    return poilc_rs.StateSpace.from_continuous(tf.to_ss(), dt=dt)


model = resonant_axis(2 * np.pi * 2.0, 0.3)  # what the learner knows
true = resonant_axis(2 * np.pi * 2.1, 0.27)  # what the "hardware" is
l = model.relative_degree
rng = np.random.default_rng(1)


def run_hardware_trial(u, aligned=True):
    """One trial on the hardware: dlsim of the true plant plus noise of standard deviation 2e-3.

    dlsim returns y(0) … y(len(u)−1). The lifted output is y(l) … y(l+N−1): simulate l more
    samples (with zero input, which cannot reach those outputs) and drop the first l.
    """
    padded = np.concatenate([u, np.zeros(l)])
    _, y, _ = signal.dlsim((true.A, true.B, true.C, true.D, dt), padded)
    y = poilc_rs.align_measurement(y, true) if aligned else y[:N, 0]
    return y + rng.normal(0.0, 2e-3, N)


t = (l + np.arange(N)) * dt
r = np.where(t < 2.0, np.sin(np.pi * t / 2.0) ** 2, 0.0)
law = poilc_rs.NormOptimalILC(w=0.1)

# %%
# Ten trials, saved and restored after the fifth
# ----------------------------------------------

learner = poilc_rs.Learner(model, r, law)
records = []
with tempfile.TemporaryDirectory() as folder:
    state = Path(folder) / "axis-learner.npz"
    for trial in range(10):
        if trial == 5:
            learner.save(state)
            saved_input = learner.next_input()
            del learner
            learner = poilc_rs.Learner.load(state, model)  # refuses a different model
            assert learner.trial == 5 and np.array_equal(learner.next_input(), saved_input)
        y = run_hardware_trial(learner.next_input())
        records.append(learner.update(y))

error_norm = [rec["error_norm"] for rec in records]
print("‖E_j‖ per trial:", np.round(error_norm, 4))
print("noise floor 2e-3·√N =", round(2e-3 * np.sqrt(N), 4))

# %%
# The error falls to the noise floor, :math:`2\cdot 10^{-3}\sqrt{N} \approx 0.035`, within three
# trials, despite the model error; the saved and restored learner carries on exactly where it
# stopped (same trial index, same input).

# %%
# The same loop fed dlsim's unshifted output
# ------------------------------------------
# Nothing fails, but the learner now compares :math:`r(k)` with :math:`y(k)` instead of
# :math:`y(k+l)`: it learns an input whose *true* output is one sample late. The error it
# reports becomes small; the error that matters does not. The learner checks its measurements
# for this shift (:meth:`poilc_rs.Learner.update`), but here the noise and the model error hide
# it: a shift by one sample of 10 ms changes these smooth signals less than they do. Without
# the noise it would warn (``MisalignedMeasurementWarning``).

misaligned = poilc_rs.Learner(model, r, law)
reported, actual = [], []
for _ in range(10):
    u = misaligned.next_input()
    actual.append(np.linalg.norm(r - run_hardware_trial(u, aligned=True)))
    reported.append(misaligned.update(run_hardware_trial(u, aligned=False))["error_norm"])

fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
ax0.semilogy(error_norm, marker="o", label="aligned output (correct)")
ax0.semilogy(reported, "--", marker="x", label="unshifted dlsim output: error the learner sees")
ax0.semilogy(actual, ":", marker="s", label="unshifted dlsim output: true error")
ax0.axvline(5, color="0.7", lw=1)
ax0.text(5.1, ax0.get_ylim()[1] * 0.5, "saved / restored", color="0.4", va="top")
ax0.set(xlabel="trial j", ylabel="‖E_j‖", title="error norm per trial")
ax0.legend(fontsize="small")
ax1.plot(t, r, "k", lw=3, alpha=0.3, label="reference r")
ax1.plot(t, run_hardware_trial(learner.next_input()), label="hardware, trial 10")
ax1.set(xlabel="time (s)", ylabel="output", title="measured output after learning")
ax1.legend()
plt.show()
