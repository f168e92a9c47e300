"""Rust against the NumPy reference: random laws and noise for the comparisons, and the
comparison of two histories up to the rounding floor and the problem's own conditioning."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import poilc_rs
from hypothesis import strategies as st

__all__ = [
    "CONDITIONING_FACTOR",
    "DIRECTION_FLOOR",
    "FLOOR",
    "PERTURBATIONS",
    "RTOL",
    "assert_agrees_within_conditioning",
    "assert_histories_agree",
    "compared_prefix",
    "discrepancy_profile",
    "history_discrepancy",
    "in_weighted_norm",
    "laws",
    "perturbed",
    "rounding_sensitivity",
    "trial_noise",
]

RTOL = 1e-9


@st.composite
def laws(draw: Any) -> Any:
    """Any law of the library, with or without input limits, over the parameters it takes."""
    u_max = draw(st.one_of(st.none(), st.floats(0.05, 5.0)))
    # w = 0 included: Owens–Feng's β = EᵀGE/‖GE‖² is then scale-invariant and follows rounding
    # noise once E_j nears the rounding floor, which the comparison stops at (FLOOR).
    w = draw(st.sampled_from([0.0, 1e-3, 0.1, 1.0, 10.0]))
    kind = draw(st.sampled_from(["ptype", "owens_feng", "adaptive", "gradient", "noilc"]))
    if kind == "ptype":
        return poilc_rs.PTypeILC(gain=draw(st.floats(-1.0, 1.0)), u_max=u_max)
    if kind == "owens_feng":
        return poilc_rs.OwensFengPOILC(w=w, u_max=u_max)
    if kind == "gradient":
        return poilc_rs.GradientPOILC(w=w, u_max=u_max)
    if kind == "noilc":
        return poilc_rs.NormOptimalILC(
            w=max(w, 1e-3), input_weight=draw(st.sampled_from([0.0, 0.01, 1.0])), u_max=u_max
        )
    return poilc_rs.AdaptiveWeightPOILC(
        w=w,
        psi=draw(st.sampled_from(["norm", "model"])),
        f0=draw(st.sampled_from(["-lambda_max", "-lambda_min", 0.7, -0.3])),
        f_sign=draw(st.sampled_from(["printed", "flipped"])),
        u_max=u_max,
    )


def trial_noise(kind: str, n: int, trials: int, rng: np.random.Generator) -> Any:
    """The measurement noise named ``kind`` for a run of ``trials`` trials of ``n`` samples
    (``None`` for "none"); fixed and per-trial signals are drawn from ``rng``."""
    if kind == "none":
        return None
    if kind == "fixed":
        return poilc_rs.FixedNoise(0.01 * rng.standard_normal(n))
    if kind == "per_trial":
        return poilc_rs.TrialNoise(0.01 * rng.standard_normal((trials + 1, n)))
    if kind == "sinusoid":
        return poilc_rs.SinusoidNoise(0.02, 0.013, 0.4, 0.7)
    return poilc_rs.GaussianNoise(0.005, same_every_trial=(kind == "gaussian_fixed"))


FLOOR = 1e-3
"""Where the comparison stops being relative, as a fraction of ‖E_0‖. Each trial's products
round at about ε‖U_j‖‖G‖ ≈ ε‖E_0‖ whatever ‖E_j‖ is, so after K trials two correct
implementations differ by up to about K·c·ε·‖E_0‖ (c ≈ 10 for the laws' few products; measured:
1.3e−14 ‖E_0‖ after 39 trials). A relative tolerance RTOL = 1e−9 is therefore sound only where
‖E_j‖ ≥ 300·10·2.2e−16/1e−9 ≈ 7e−4 ‖E_0‖. Below FLOOR·‖E_0‖ a converged run sits on the
rounding floor, where its stop (an exact zero in one run, 1e−17 in the other) and the laws'
scale-invariant quantities (Owens–Feng's β at w = 0) are set by rounding, not by the algorithm."""


DIRECTION_FLOOR = 100 * np.finfo(float).eps / RTOL
"""Where the gradient law's β at w = 0, ‖GᵀE_j‖² / ‖GGᵀE_j‖² (scale-invariant), stops being
determined to RTOL: as a fraction of ‖G‖₂‖E_j‖, the size of ‖GᵀE_j‖. GᵀE_j rounds at about
ε‖G‖‖E_j‖, so on an ill-conditioned G (cond 4.5e6) whose error stalls in the directions of its
small singular values, two correct implementations' β differ by about 3ε‖G‖‖E_j‖/‖GᵀE_j‖
relative (measured: 2e−12 at a ratio of 1e−4, 1.2e−9 at 3e−7, while ‖E_j‖ stays at 0.2‖E_0‖,
far above FLOOR). Comparisons stop once ‖GᵀE_j‖ < DIRECTION_FLOOR·‖G‖‖E_j‖ (2.2e−5)."""


def in_weighted_norm(history: Any, r: np.ndarray, error_weight: Any) -> Any:
    """``history`` with ``error_norm[j]`` = ‖E_j‖_Q = (Σ_t Q_t e_j(t)²)^½, the norm a law with
    the error weight Q minimises (eq. W1 of rust/filters/weights.rs), from its recorded outputs
    (run with ``record_outputs=True``); unchanged without a weight.

    The comparison's floor (FLOOR) belongs to that norm: once ‖E_j‖_Q is at the rounding floor,
    the weighted laws' scale-invariant steps (the optimal step ‖g‖²/‖Gg‖² of (M2), g = GᵀQE_j) are
    ratios of rounding errors — measured: a single weight 2.5 at one sample, whose error the first
    optimal step removes, leaves e(14) = 0 exactly in Rust and −5.6e−17 in the reference, which
    then steps once more with β = 19.47 — while the unweighted ‖E_j‖ stays far above the floor."""
    if error_weight is None:
        return history
    q = np.broadcast_to(np.asarray(error_weight, dtype=float), r.shape)
    errors = r[None, :] - history.outputs
    return dataclasses.replace(history, error_norm=np.sqrt(np.sum(q * errors**2, axis=1)))


def compared_prefix(a: Any, b: Any, floor: float) -> tuple[int, bool]:
    """The trials both runs measured up to and including the first one at or below the floor
    in either run (the whole history when neither reaches it)."""
    k = min(a.error_norm.size, b.error_norm.size)
    low = np.flatnonzero((a.error_norm[:k] <= floor) | (b.error_norm[:k] <= floor))
    return (int(low[0]) + 1, True) if low.size else (k, False)


def discrepancy_profile(a: Any, b: Any) -> tuple[np.ndarray, list[str]]:
    """Per trial j of the compared prefix, the largest relative difference between histories
    ``a`` and ``b`` (reference) among the quantities of trial j — ‖E_j‖ and the update made
    from E_j, the final signals in the last trial — and its name; asserts that the histories
    have the same structure.

    ‖E_j‖ elementwise relative above the floor (see FLOOR) and absolute (FLOOR·‖E_0‖) at it;
    the per-update quantities of updates made from E_j above the floor — ρ² relative to the
    size of the terms of eq. 27 (it is 0 by cancellation when β = −F/(2S²) hits the optimum),
    F, Ψ, Φ elementwise relative, the ratio where E_{j+1} is above the floor too, β relative to
    its largest value (Owens–Feng's β = E_jᵀGE_j/(…) → 0 on the limit set E_jᵀGE_j = 0 of
    eq. 25, where it is pure cancellation), J relative to max(largest J, floor²) (eq. 10's J of
    the update that reaches the floor is ‖E_{j+1}‖², rounding). Runs that never reach the floor
    must stop alike, and their final signals count; runs that do must both be at the floor
    where the comparison ends."""
    scale0 = b.error_norm[0]
    floor = FLOOR * scale0
    k, floored = compared_prefix(a, b, floor)
    if not floored:
        assert a.stop_reason == b.stop_reason
        assert a.error_norm.shape == b.error_norm.shape
    x, y = a.error_norm[:k], b.error_norm[:k]
    profile = np.abs(x - y) / np.maximum(y, floor)
    names = ["error_norm"] * k

    def record(name: str, values: np.ndarray) -> None:
        """Trial j's entry becomes values[j] where that is the larger."""
        larger = np.flatnonzero(values > profile[: values.size])
        profile[larger] = values[larger]
        for j in larger:
            names[j] = name

    if floored:
        assert max(x[-1], y[-1]) <= floor * (1.0 + 1e-6)
    updates = k - 1  # updates j = 0 … k−2 start from E_j above the floor
    above = y[1:] > floor
    for name in ("beta", "rho_squared", "cost", "f", "psi", "phi", "ratio"):
        xs, ys = getattr(a, name), getattr(b, name)
        assert (xs is None) == (ys is None), name
        if xs is None:
            continue
        if not floored:
            assert xs.shape == ys.shape, name
        xs, ys = xs[:updates], ys[:updates]
        if not ys.size:
            continue
        if name == "beta":
            record(name, np.abs(xs - ys) / max(np.max(np.abs(ys)), 1e-300))
        elif name == "cost":
            record(name, np.abs(xs - ys) / max(np.max(np.abs(ys)), floor**2))
        elif name == "rho_squared":  # eq. 27 is a sum 1 + S²β² + Fβ: relative to its terms
            fb = np.abs(b.f[:updates] * b.beta[:updates])
            terms = 1.0 + np.abs(ys - 1.0 - b.f[:updates] * b.beta[:updates]) + fb
            record(name, np.abs(xs - ys) / terms)
        else:
            relative = np.abs(xs - ys) / np.maximum(np.abs(ys), 1e-300)
            record(name, np.where(above, relative, 0.0) if name == "ratio" else relative)
    if not floored:
        for name in ("final_input", "final_output", "final_error"):
            xs, ys = getattr(a, name), getattr(b, name)
            last = np.zeros(k)
            last[-1] = np.linalg.norm(xs - ys) / max(np.linalg.norm(ys), scale0)
            record(name, last)
    return profile, names


def history_discrepancy(a: Any, b: Any) -> tuple[float, str]:
    """The largest relative difference between histories ``a`` and ``b`` (reference) up to the
    rounding floor, and the quantity where it is (:func:`discrepancy_profile`)."""
    profile, names = discrepancy_profile(a, b)
    j = int(np.argmax(profile))
    return float(profile[j]), names[j]


def assert_histories_agree(a: Any, b: Any, rtol: float = RTOL) -> None:
    """``a`` agrees with ``b`` to ``rtol`` (:func:`history_discrepancy`), and so do the
    certificate flags wherever the compared quantities are more than 10·rtol from a tie."""
    worst, name = history_discrepancy(a, b)
    assert worst <= rtol, (name, worst)
    k, _ = compared_prefix(a, b, FLOOR * b.error_norm[0])
    updates, y = k - 1, b.error_norm[:k]
    above = y[1:] > FLOOR * b.error_norm[0]
    margin = (np.abs(b.ratio[:updates] - 1.0) > 10 * rtol) & above
    assert np.array_equal(a.theorem_held[:updates][margin], b.theorem_held[:updates][margin])
    if b.lemma_held is not None:
        e2 = y[:-1] ** 2
        gap = (np.abs(y[1:] ** 2 - b.rho_squared[:updates] * e2) > 10 * rtol * e2) & above
        assert np.array_equal(a.lemma_held[:updates][gap], b.lemma_held[:updates][gap])


CONDITIONING_FACTOR = 100.0
"""An ill-conditioned trial is compared to CONDITIONING_FACTOR × the reference's own change in
that trial under a rounding-level perturbation of its data (one ε-sized relative change of each
datum, against the rounding of every product of every trial in both implementations)."""

PERTURBATIONS = 3
"""How many independent perturbations :func:`rounding_sensitivity` takes the largest change of:
a single random direction can nearly miss the one that a chaotic run amplifies (measured for the
seed-29 example of test_trials: a tenfold spread over five perturbations of r alone)."""


Problem = dict[str, Any]
"""The data of a run: ``r``, ``x0`` and the model's and the plant's (A, B, C, D)."""


def perturbed(problem: Problem, rng: np.random.Generator) -> Problem:
    """Every array of ``problem`` with each entry multiplied by (1 + ε ξ), ξ standard normal."""
    eps = np.finfo(float).eps

    def one(value: Any) -> Any:
        if isinstance(value, tuple):
            return tuple(one(v) for v in value)
        value = np.asarray(value, dtype=float)
        return value * (1 + eps * rng.standard_normal(value.shape))

    return {key: one(value) for key, value in problem.items()}


def rounding_sensitivity(
    run_reference: Callable[[Problem], Any], problem: Problem, seed: int, trials: int
) -> np.ndarray:
    """Per trial j < ``trials``: how much the reference history moves when its data move by
    one rounding error — the largest :func:`discrepancy_profile` of a run on
    :func:`perturbed` data against the run on ``problem``, over PERTURBATIONS seeded
    perturbations — carried forward as a running maximum (trial j's state holds the rounding
    of every trial before it).

    This is the backward-error view of rounding: a backward-stable implementation computes the
    exact history of data perturbed at rounding level, in every product of every trial, so two
    correct implementations can differ by no more than a small multiple of this change. Some
    cases are very ill-conditioned — Owens–Feng with input limits on a mismatched plant, whose
    saturated error wanders chaotically (seed 29 of test_trials: ‖E_j‖ moves by 1e−5 when the
    data move by ε) — and no two implementations agree there better than the problem allows.
    ``inf`` in every trial when a perturbed run's structure differs (another stop)."""
    unperturbed = run_reference(problem)
    envelope = np.zeros(trials)
    for i in range(PERTURBATIONS):
        other = run_reference(perturbed(problem, np.random.default_rng([seed, i])))
        try:
            profile, _ = discrepancy_profile(other, unperturbed)
        except AssertionError:
            return np.full(trials, np.inf)
        profile = profile[:trials]
        padded = np.full(trials, profile[-1] if profile.size else 0.0)
        padded[: profile.size] = profile
        envelope = np.maximum(envelope, padded)
    return np.maximum.accumulate(envelope)


def assert_agrees_within_conditioning(
    history: Any, run_reference: Callable[[Problem], Any], problem: Problem, seed: int = 0
) -> bool:
    """``history`` agrees with ``run_reference(problem)`` to RTOL trial by trial, or — in the trials
    where the reference itself is ill-conditioned — to CONDITIONING_FACTOR × its
    :func:`rounding_sensitivity`. True when the plain RTOL comparison sufficed."""
    expected = run_reference(problem)
    profile, names = discrepancy_profile(history, expected)
    if profile.max() <= RTOL:
        assert_histories_agree(history, expected)
        return True
    sensitivity = rounding_sensitivity(run_reference, problem, seed, profile.size)
    allowed = np.maximum(RTOL, CONDITIONING_FACTOR * sensitivity)
    bad = np.flatnonzero(profile > allowed)
    assert not bad.size, ("trial", bad[0], names[bad[0]], profile[bad[0]], "allowed", allowed[bad[0]])
    return False
