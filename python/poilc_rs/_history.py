"""The result of a run of the trial loop, shared by the Rust-backed and reference loops, and the
constants of the loop (read from the core)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from . import _core
from ._validation import FloatArray, as_signal

DIVERGENCE_FACTOR: float = _core.DIVERGENCE_FACTOR
"""A run stops as "diverged" when ‖E_j‖ > DIVERGENCE_FACTOR · ‖E_0‖ (or an output is not finite)."""

CERTIFICATE_RTOL: float = _core.CERTIFICATE_RTOL
"""The Lemma (eq. 31) counts as held when ‖E_{j+1}‖² ≤ ρ²_{j+1} ‖E_j‖² (1 + CERTIFICATE_RTOL)."""

STOP_REASONS: tuple[str, ...] = _core.STOP_REASONS
"""Why a run stopped, as ``TrialHistory.stop_reason`` spells it (the core's names, in the
core's order: the updates ran out, ‖E_j‖ ≤ tol, ‖E_j‖ = 0, F_j = 0, diverged, the constrained
law's limits cannot all be met)."""

STOP_TRIALS, STOP_TOL, STOP_ZERO_ERROR, STOP_F_ZERO, STOP_DIVERGED, STOP_INFEASIBLE = STOP_REASONS

StopReason = Literal["trials", "tol", "zero_error", "f_zero", "diverged", "infeasible"]
"""The type of ``TrialHistory.stop_reason``: one of :data:`STOP_REASONS`."""

if get_args(StopReason) != STOP_REASONS:  # the core names them; the type must follow
    raise ImportError(f"StopReason {get_args(StopReason)} differs from the core's {STOP_REASONS}")

#: The error text when TrialHistory.plot finds no matplotlib.
PLOT_EXTRA_HINT: str = (
    "TrialHistory.plot needs matplotlib: install the plotting extra with `pip install poilc_rs[plot]`"
)


@dataclass(frozen=True, eq=False)
class TrialHistory:
    """What a run of the trial loop recorded.

    ``error_norm[j]`` = ‖E_j‖ for the measured trials j = 0 … K. The per-update arrays have K
    entries, entry j for the update made from trial j (E_j → E_{j+1}): ``beta`` = β_{j+1},
    ``rho_squared`` = ρ²_{j+1} (eq. 27), ``cost`` = J (eq. 26 for the adaptive law, eq. 10 with the
    measured E_{j+1} for Owens–Feng and gradient), ``f`` = F_j (the F in β_{j+1} and ρ_{j+1}),
    ``psi`` = Ψ_j, ``phi`` = Φ_j, ``ratio`` = ‖E_{j+1}‖/‖E_j‖, ``lemma_held`` (eq. 31:
    ‖E_{j+1}‖ ≤ ρ_{j+1}‖E_j‖, laws with ρ only) and ``theorem_held`` (eq. 37: ‖E_{j+1}‖ <
    ‖E_j‖). Arrays a law does not define are ``None``. ``stop_reason`` is one of "trials",
    "tol", "zero_error", "f_zero" (F_j = 0), "diverged" or "infeasible" (the QP of
    :class:`~poilc_rs.ConstrainedILC` has no input meeting every limit; ``message`` names the
    limits involved, and the final input is the last one, which met them). ``final_*`` are the
    signals of the last recorded trial, ``outputs`` (K+1, N) every Y_j when asked. For
    ``ConstrainedILC`` ``cost`` is J of its update (eq. C1) at the new input, from the model's
    prediction. ``experiments`` (model-free
    laws only) counts, per update, the plant experiments it cost besides the trial itself.

    ``run_in`` is s, the run-in samples of a reference made by :func:`poilc_rs.with_run_in`
    (0 without): every error norm here (``error_norm``, ``ratio``, ``theorem_held``) is then
    over the command samples only, ‖E_j‖² = Σ_{t ≥ s} |e_j(t)|² (eq. T1 of ``rust/trials.rs``),
    while the signals (``final_*``, ``outputs``) span the whole horizon of s + N samples.
    """

    error_norm: FloatArray
    beta: FloatArray | None
    rho_squared: FloatArray | None
    cost: FloatArray | None
    f: FloatArray | None
    psi: FloatArray | None
    phi: FloatArray | None
    ratio: FloatArray
    lemma_held: np.ndarray | None
    theorem_held: np.ndarray
    stop_reason: StopReason
    final_input: FloatArray
    final_output: FloatArray
    final_error: FloatArray
    outputs: FloatArray | None = None
    experiments: np.ndarray | None = None
    message: str | None = None
    run_in: int = 0

    @property
    def rho(self) -> FloatArray | None:
        """ρ_{j+1} = √ρ²_{j+1} (0 where eq. 27 gives ρ² < 0, which the Lemma then fails)."""
        return None if self.rho_squared is None else np.sqrt(np.maximum(self.rho_squared, 0.0))

    @property
    def updates(self) -> int:
        """K, the number of updates made."""
        return int(self.ratio.shape[0])

    @property
    def monotone(self) -> bool:
        """True when ‖E_{j+1}‖ < ‖E_j‖ in every update (Theorem 1, eq. 37)."""
        return bool(np.all(self.theorem_held))

    def plot(self, reference: Any = None, axes: Any = None, title: str | None = None) -> Any:
        """Draws the run: ‖E_j‖ per trial (log axis when it spans more than a decade) and, with
        ``reference``, the last trial's output against it (one panel per output channel).

        Parameters
        ----------
        reference : array_like, optional
            r, shape (N,) or (N, p), drawn with the final output Y_K.
        axes : matplotlib Axes or sequence of Axes, optional
            Where to draw (one for the error norm, then one per output channel); a new figure
            when omitted.
        title : str, optional
            The figure's title.

        Returns
        -------
        matplotlib.figure.Figure
            The figure drawn on.

        Raises
        ------
        ImportError
            Without matplotlib, naming the ``plot`` extra.

        Examples
        --------
        >>> import numpy as np, poilc_rs
        >>> plant = poilc_rs.StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]])
        >>> history = poilc_rs.run_trials(plant, np.ones(20), poilc_rs.NormOptimalILC(w=1.0), 5)
        >>> figure = history.plot(np.ones(20))
        >>> len(figure.axes)
        2
        """
        try:
            import matplotlib.pyplot as pyplot
        except ImportError as exc:
            raise ImportError(PLOT_EXTRA_HINT) from exc
        from ._plotting import choose_scale

        channels = 1 if self.final_output.ndim == 1 else int(self.final_output.shape[1])
        samples = int(self.final_output.shape[0])
        r = None if reference is None else as_signal(reference, "reference", channels, samples, what="outputs")
        outputs = 0 if r is None else channels
        if axes is None:
            figure, created = pyplot.subplots(
                1, 1 + outputs, figsize=(5 * (1 + outputs), 3.6), squeeze=False, layout="constrained"
            )
            panels = list(created[0])
        else:
            panels = list(np.atleast_1d(axes).ravel())
            if len(panels) < 1 + outputs:
                raise ValueError(f"axes: {len(panels)} given, {1 + outputs} needed (error norm + one per output)")
            figure = panels[0].figure
        e = np.asarray(self.error_norm, dtype=float)
        if choose_scale(panels[0], "y", e):
            e = np.maximum(e, np.finfo(float).tiny)
        panels[0].plot(np.arange(e.size), e, marker="o" if e.size <= 30 else None)
        panels[0].set(xlabel="trial j", ylabel="‖E_j‖", title=f"error norm (stop: {self.stop_reason})")
        panels[0].grid(True, which="both", alpha=0.3)
        if r is not None:
            y = np.asarray(self.final_output, dtype=float).reshape(r.shape)
            for channel, panel in enumerate(panels[1 : 1 + outputs]):
                panel.plot(r[:, channel], "k--", label="reference r")
                panel.plot(y[:, channel], label=f"Y after {self.updates} updates")
                panel.set(xlabel="lifted sample k", ylabel=f"output {channel}" if outputs > 1 else "output")
                panel.grid(True, alpha=0.3)
                panel.legend(fontsize="small")
        if title is not None:
            figure.suptitle(title)
        return figure

    def __repr__(self) -> str:
        return (
            f"TrialHistory(updates={self.updates}, stop_reason={self.stop_reason!r}, "
            f"error_norm[0]={self.error_norm[0]:.6g}, error_norm[-1]={self.error_norm[-1]:.6g})"
        )


__all__ = [
    "CERTIFICATE_RTOL",
    "DIVERGENCE_FACTOR",
    "PLOT_EXTRA_HINT",
    "STOP_DIVERGED",
    "STOP_F_ZERO",
    "STOP_INFEASIBLE",
    "STOP_REASONS",
    "STOP_TOL",
    "STOP_TRIALS",
    "STOP_ZERO_ERROR",
    "StopReason",
    "TrialHistory",
]
