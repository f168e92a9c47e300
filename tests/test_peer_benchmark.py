"""The peers' own benchmark (issues 15 and 16): IterativeLearningControl2.jl's double-mass motion
system under PID control, rebuilt in ``tests/helpers/double_mass.py``, with each of its laws run
here and its final error norm compared with what its ``test/runtests.jl`` asserts, within that
suite's own tolerance (``PEER_ASSERTIONS``; ``docs/peer-benchmark.md`` explains the mapping).

Three layers:

1. the NumPy transcription of each peer law on the peer's own time axis reproduces the peer's
   numbers (this pins the rebuilt plant, controller, ZOH, reference and mismatch);
2. on poilc_rs's lifted axis (U = a(0 … N−2), Y = y(1 … N−1)) the same laws give the same
   error norms, which is what a poilc_rs law must match;
3. poilc_rs itself: every law of the suite (``NormOptimalILC``, ``GradientILC``,
   ``ModelFreeILC``, ``FilteredILC``, ``ConstrainedILC``).
"""

from __future__ import annotations

import numpy as np
import poilc_rs
import pytest
from helpers.double_mass import (
    FEEDFORWARD,
    PEER_ASSERTIONS,
    POSITION,
    REFERENCE,
    Benchmark,
    PeerAssertion,
    benchmark,
    funny_sine,
    lifted_gradient,
    lifted_norm_optimal,
    lifted_run,
    lifted_zero_phase_filtered,
    peer_constrained_ilc,
    peer_gradient_ilc,
    peer_heuristic_ilc,
    peer_model_free_ilc,
    peer_optimization_ilc,
    step_reference,
    zero_phase_matrix,
)

# The laws' parameters in runtests.jl (lines 99–109, 129–130, 141–154, 213, 229).
RHO, LAMBDA = 1e-5, 1e-4
GRADIENT_STEP = 500.0
MODEL_FREE_ALPHA, MODEL_FREE_BETA = 1.0, 500.0
CONSTRAINED = dict(error_weight=1000.0, input_weight=0.001, input_limit=25.0, output_limit=1.1)
# Rounding only separates the two time axes (the reduction between them is exact).
AXES_RTOL = 1e-9


@pytest.fixture(scope="module")
def bench() -> Benchmark:
    return benchmark()


@pytest.fixture(scope="module")
def systems(bench: Benchmark) -> tuple[poilc_rs.StateSpace, poilc_rs.StateSpace]:
    """(model, actual) as poilc_rs systems: the a → y channel of each closed loop."""
    return poilc_rs.StateSpace(*bench.model.feedforward_channel()), poilc_rs.StateSpace(
        *bench.actual.feedforward_channel()
    )


def assert_peer(norms: list[float] | np.ndarray, claim: PeerAssertion) -> None:
    """What the peer's suite asserts: ``norm(E[end]) ≈ value atol`` over ``iters`` trials, and
    a strictly decreasing error norm where it asserts ``all(diff(norm.(E)) .< 0)``."""
    norms = np.asarray(norms)
    assert norms.shape == (claim.iters,)
    if claim.monotone:
        assert np.all(np.diff(norms) < 0), norms
    if claim.value is not None and claim.atol is not None:
        assert abs(norms[-1] - claim.value) <= claim.atol, (norms[-1], claim.value)


# --- the case itself --------------------------------------------------------------------------


def test_case_dimensions_and_alignment(bench: Benchmark, systems: tuple[poilc_rs.StateSpace, ...]) -> None:
    """N = 472 samples; both loops have relative degree 1, so the peer's Toeplitz matrix has a
    zero first row and a zero last column and its core is poilc_rs's lifted G (N' = 471)."""
    assert bench.n == 472
    model, actual = systems
    assert model.relative_degree == actual.relative_degree == 1
    for loop, system in ((bench.model, model), (bench.actual, actual)):
        full = loop.toeplitz(FEEDFORWARD, POSITION, bench.n)
        assert not full[0].any() and not full[:, -1].any()
        np.testing.assert_allclose(system.markov_parameters(bench.n - 1), full[1:, 0], rtol=1e-12, atol=0)
    # The mismatch is real: 50 % more load inertia moves the Markov parameters by > 10 %.
    h, hp = model.markov_parameters(bench.n - 1), actual.markov_parameters(bench.n - 1)
    assert np.linalg.norm(h - hp) > 0.1 * np.linalg.norm(h)
    # The reference starts at 0 and the loop from rest with D = 0: e(0) = 0 in every trial.
    r = funny_sine(bench.t)
    assert r[0] == 0.0 and bench.actual.simulate(r, np.ones(bench.n))[POSITION, 0] == 0.0


def test_lifted_reference_is_the_free_trial_error(bench: Benchmark, systems: tuple[poilc_rs.StateSpace, ...]) -> None:
    """E_0 handed to poilc_rs = the peer's e of the trial without feedforward, minus e(0) = 0,
    and poilc_rs's simulation of the a → y channel agrees with the peer-axis loop."""
    r = funny_sine(bench.t)
    _, actual = systems
    a = np.sin(3 * bench.t)
    full = r - bench.actual.simulate(r, a)[POSITION]
    lifted = bench.lifted_reference(r) - actual.simulate(a[:-1])
    np.testing.assert_allclose(lifted, full[1:], rtol=1e-12, atol=1e-12)


# --- 1. the peer's laws on the peer's time axis reproduce its numbers --------------------------


def test_numpy_optimization_ilc_reproduces_peer(bench: Benchmark) -> None:
    claim = PEER_ASSERTIONS["optimization"]
    assert_peer(peer_optimization_ilc(bench, RHO, LAMBDA, claim.iters), claim)


def test_numpy_gradient_ilc_reproduces_peer(bench: Benchmark) -> None:
    claim = PEER_ASSERTIONS["gradient"]
    assert_peer(peer_gradient_ilc(bench, GRADIENT_STEP, claim.iters), claim)


def test_numpy_model_free_ilc_reproduces_peer(bench: Benchmark) -> None:
    """Three plant experiments per trial (the suite's ``length(sol2.Y) == 3length(sol.Y)``)."""
    claim = PEER_ASSERTIONS["model_free"]
    norms, experiments = peer_model_free_ilc(bench, MODEL_FREE_ALPHA, MODEL_FREE_BETA, claim.iters)
    assert experiments == 3 * claim.iters
    assert_peer(norms, claim)


def test_numpy_heuristic_ref_reproduces_peer(bench: Benchmark) -> None:
    claim = PEER_ASSERTIONS["heuristic_ref"]
    assert_peer(peer_heuristic_ilc(bench, 0.05, 0.5, "ref", claim.iters), claim)


def test_numpy_heuristic_input_reproduces_peer(bench: Benchmark) -> None:
    claim = PEER_ASSERTIONS["heuristic_input"]
    assert_peer(peer_heuristic_ilc(bench, 0.1, 0.5, "input", claim.iters), claim)


def test_numpy_heuristic_step_reference_is_monotone(bench: Benchmark) -> None:
    """Lines 129–135, 162: only monotonicity is asserted for this one."""
    claim = PEER_ASSERTIONS["heuristic_step"]
    assert_peer(peer_heuristic_ilc(bench, 0.2, 0.7, "input", claim.iters, reference=step_reference(bench.t)), claim)


def test_numpy_constrained_ilc_reproduces_peer(bench: Benchmark) -> None:
    """ConstrainedILC with α = 1 on the model; the limits hold on the last input (to the
    solver's tolerance)."""
    claim = PEER_ASSERTIONS["constrained"]
    norms, a = peer_constrained_ilc(bench, **CONSTRAINED, alpha=1.0, iters=claim.iters)
    assert_peer(norms, claim)
    y = bench.model.simulate(step_reference(bench.t), a)[POSITION]
    assert np.max(np.abs(a)) <= 25.0 + 1e-6 and np.max(np.abs(y)) <= 1.1 + 1e-6
    # Both limits are active: the case is not the unconstrained law in disguise.
    assert np.max(np.abs(a)) > 25.0 - 1e-3 and np.max(np.abs(y)) > 1.1 - 1e-3


def test_numpy_constrained_two_outputs_reproduces_peer(bench: Benchmark) -> None:
    """Lines 168–204: a second constrained output (the suite's feedback(C, G) r + feedback(C G) a)
    limited to ±1000, checked by simulation as the suite does (±1000.01)."""
    claim = PEER_ASSERTIONS["constrained_two_outputs"]
    norms, a = peer_constrained_ilc(bench, **CONSTRAINED, alpha=1.0, iters=claim.iters, controller_output_limit=1000.0)
    assert_peer(norms, claim)
    r = step_reference(bench.t)
    z2 = bench.model.simulate(r, np.zeros_like(r))[1] - bench.model.simulate(np.zeros_like(r), a)[1]
    assert np.max(np.abs(z2)) <= 1000.01
    assert np.max(np.abs(z2)) > 999.0  # the limit binds


def test_numpy_constrained_full_step_is_within_peer_tolerance(bench: Benchmark) -> None:
    """Issue 16's cost ‖e_{j+1}‖²_Q + q ‖u_{j+1}‖² (R = 0) is the peer's objective at α = 2 (the
    full step). Its final norm is within the suite's tolerance of the α = 1 number too, but it
    reaches its fixed point in one trial, so the suite's *strict* decrease fails at rounding
    level: only the number carries over."""
    claim = PEER_ASSERTIONS["constrained"]
    norms, _ = peer_constrained_ilc(bench, **CONSTRAINED, alpha=2.0, iters=claim.iters)
    assert claim.value is not None and claim.atol is not None
    assert abs(norms[-1] - claim.value) <= claim.atol
    np.testing.assert_allclose(norms[1:], norms[-1], rtol=1e-6)


def test_zero_phase_order_matters_on_this_case(bench: Benchmark) -> None:
    """The peer's zero-phase Q runs backward then forward (T_Q T_Qᵀ). Q = c2d(1/(τ s + 1)) has a
    one-sample delay, so T_Q T_Qᵀ pins a(0) = 0 and T_Qᵀ T_Q (forward then backward) a(N−1) = 0,
    and with this reference's steep start the two orders end far apart: the forward-backward
    order does not reproduce the peer's numbers (a FilteredILC must offer the peer's order)."""
    for key, tau, location in (("heuristic_ref", 0.05, "ref"), ("heuristic_input", 0.1, "input")):
        claim = PEER_ASSERTIONS[key]
        assert claim.value is not None and claim.atol is not None
        other = peer_heuristic_ilc(bench, tau, 0.5, location, claim.iters, order="forward-backward")
        assert abs(other[-1] - claim.value) > 5 * claim.atol
    q = zero_phase_matrix(0.05, 8)
    assert not q[0].any() and q[-1, -1] > 0
    np.testing.assert_allclose(q, q.T)


# --- 2. the same laws on poilc_rs's lifted axis ------------------------------------------------


def test_lifted_axis_gradient_model_free_norm_optimal_equal_peer_axis(bench: Benchmark) -> None:
    """Dropping e(0) and a(N−1) is exact for these laws: the error norms agree to rounding."""
    r = bench.lifted_reference(funny_sine(bench.t))
    g, gp = bench.lifted_matrix(bench.model), bench.lifted_matrix(bench.actual)
    cases = (
        (lifted_gradient(g, GRADIENT_STEP), peer_gradient_ilc(bench, GRADIENT_STEP, 10)),
        (lifted_gradient(gp, MODEL_FREE_BETA), peer_model_free_ilc(bench, MODEL_FREE_ALPHA, MODEL_FREE_BETA, 10)[0]),
        (lifted_norm_optimal(g, LAMBDA, RHO), peer_optimization_ilc(bench, RHO, LAMBDA, 5)),
    )
    for update, peer in cases:
        lifted, _ = lifted_run(update, gp, r, len(peer) - 1)
        np.testing.assert_allclose(lifted, peer, rtol=AXES_RTOL)


def test_lifted_axis_filter_laws_within_peer_tolerance(bench: Benchmark) -> None:
    """The filter laws are not exactly reducible: the zero-phase Q mixes the peer's extra last
    sample a(N−1) back into the window. On the lifted N' samples, with the peer's
    backward-forward order, the final norms still meet the suite's tolerance."""
    r = funny_sine(bench.t)
    lifted_r = bench.lifted_reference(r)
    for key, tau, channel in (("heuristic_ref", 0.05, REFERENCE), ("heuristic_input", 0.1, FEEDFORWARD)):
        claim = PEER_ASSERTIONS[key]
        g = bench.model.toeplitz(channel, POSITION, bench.n)[1:, :-1]
        gp = bench.actual.toeplitz(channel, POSITION, bench.n)[1:, :-1]
        norms, _ = lifted_run(lifted_zero_phase_filtered(g, 0.5, tau), gp, lifted_r, claim.iters - 1)
        assert_peer(norms, claim)


# --- 3. poilc_rs ---------------------------------------------------------------------------------


def test_poilc_rs_norm_optimal_reproduces_peer(bench: Benchmark, systems: tuple[poilc_rs.StateSpace, ...]) -> None:
    """OptimizationILC(ρ, λ) minimises ‖e_{k+1}‖² + λ ‖a_{k+1} − a_k‖² + ρ ‖a_{k+1}‖²: that is
    NormOptimalILC(w = λ, input_weight = ρ). Model J_l = 1, trials on J_l = 1.5."""
    claim = PEER_ASSERTIONS["optimization"]
    model, actual = systems
    r = bench.lifted_reference(funny_sine(bench.t))
    law = poilc_rs.NormOptimalILC(w=LAMBDA, input_weight=RHO)
    history = poilc_rs.run_trials(model, r, law, claim.iters - 1, plant=actual)
    assert history.stop_reason == "trials"
    assert_peer(history.error_norm, claim)
    expected, u = lifted_run(
        lifted_norm_optimal(bench.lifted_matrix(bench.model), LAMBDA, RHO),
        bench.lifted_matrix(bench.actual),
        r,
        claim.iters - 1,
    )
    np.testing.assert_allclose(history.error_norm, expected, rtol=AXES_RTOL)
    np.testing.assert_allclose(history.final_input, u, rtol=1e-8, atol=1e-10 * np.abs(u).max())


def test_poilc_rs_gradient_reproduces_peer(bench: Benchmark, systems: tuple[poilc_rs.StateSpace, ...]) -> None:
    """GradientILC(β = 500): U_{j+1} = U_j + β Gᵀ E_j with the model's G; 10 trials on the actual
    plant; peer: ‖e‖ ≈ 0.8851911872861579 ± 1e-2, strictly decreasing."""
    claim = PEER_ASSERTIONS["gradient"]
    model, actual = systems
    r = bench.lifted_reference(funny_sine(bench.t))
    history = poilc_rs.run_trials(model, r, poilc_rs.GradientILC(step=GRADIENT_STEP), claim.iters - 1, plant=actual)
    assert_peer(history.error_norm, claim)
    expected, _ = lifted_run(
        lifted_gradient(bench.lifted_matrix(bench.model), GRADIENT_STEP),
        bench.lifted_matrix(bench.actual),
        r,
        claim.iters - 1,
    )
    np.testing.assert_allclose(history.error_norm, expected, rtol=AXES_RTOL)


def test_poilc_rs_model_free_reproduces_peer(bench: Benchmark, systems: tuple[poilc_rs.StateSpace, ...]) -> None:
    """ModelFreeILC(step = 500): the gradient law with Gᵀ E measured on the plant (the peer's
    α = 1 is a perturbation scale, irrelevant noise-free); 10 trials; peer: ‖e‖ ≈
    0.9347317369952786 ± 1e-2, strictly decreasing. The experiments run on ``plant``, so the
    iterate is the gradient law's with the *actual* G."""
    claim = PEER_ASSERTIONS["model_free"]
    model, actual = systems
    r = bench.lifted_reference(funny_sine(bench.t))
    law = poilc_rs.ModelFreeILC(step=MODEL_FREE_BETA)
    history = poilc_rs.run_trials(model, r, law, claim.iters - 1, plant=actual)
    assert_peer(history.error_norm, claim)
    gp = bench.lifted_matrix(bench.actual)
    expected, _ = lifted_run(lifted_gradient(gp, MODEL_FREE_BETA), gp, r, claim.iters - 1)
    np.testing.assert_allclose(history.error_norm, expected, rtol=AXES_RTOL)


def _loop_inverse_filter(bench: Benchmark, channel: int, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of γ (z G)⁻¹ for the model's ``channel`` → y loop: biproper, and on
    poilc_rs's lifted E (already y(t+1)) the causal filter whose lifted matrix is γ G⁻¹."""
    import scipy.signal as sig

    num, den = sig.ss2tf(*bench.model.channel(channel))
    num = np.trim_zeros(num[0], "f")  # degree n − 1 (relative degree 1)
    return gain * den, np.concatenate([num, [0.0]])  # γ den / (z num)


@pytest.mark.parametrize(
    ("key", "tau", "channel"), [("heuristic_ref", 0.05, REFERENCE), ("heuristic_input", 0.1, FEEDFORWARD)]
)
def test_poilc_rs_filtered_reproduces_peer(
    bench: Benchmark, systems: tuple[poilc_rs.StateSpace, ...], key: str, tau: float, channel: int
) -> None:
    """HeuristicILC(Q = c2d(1/(τ s + 1)), L = 0.5 G⁻¹, :ref or :input) as FilteredILC: U_{j+1} =
    Q(U_j + L E_j), L = 0.5 (z G)⁻¹ on the lifted E (the peer's one-sample advance of L is the
    lift's relative-degree shift, so lead = 0 here), Q zero-phase in the peer's order
    (backward then forward: T_Q T_Qᵀ; forward-backward misses the peer's numbers by > 5× its
    tolerance, ``test_zero_phase_order_matters_on_this_case``). Peer: 0.6358364794186305 (:ref)
    and 1.416392979780404 (:input) ± 1e-2 after 5 trials, strictly decreasing. For :ref the
    system is the r → y loop G_r (the feedforward is added to the reference)."""
    claim = PEER_ASSERTIONS[key]
    p = np.exp(-0.02 / tau)
    l_num, l_den = _loop_inverse_filter(bench, channel, 0.5)
    law = poilc_rs.FilteredILC(L=(l_num, l_den), Q=([1.0 - p], [1.0, -p]), lead=0, q_zero_phase="backward-forward")
    loop_model, loop_actual = bench.model, bench.actual
    r = funny_sine(bench.t)
    lifted_r = bench.lifted_reference(r)
    if channel == REFERENCE:
        model = poilc_rs.StateSpace(*loop_model.channel(REFERENCE))
        actual = poilc_rs.StateSpace(*loop_actual.channel(REFERENCE))
    else:
        model, actual = systems
    history = poilc_rs.run_trials(model, lifted_r, law, claim.iters - 1, plant=actual)
    assert_peer(history.error_norm, claim)
    g = loop_model.toeplitz(channel, POSITION, bench.n)[1:, :-1]
    gp = loop_actual.toeplitz(channel, POSITION, bench.n)[1:, :-1]
    expected, _ = lifted_run(lifted_zero_phase_filtered(g, 0.5, tau), gp, lifted_r, claim.iters - 1)
    np.testing.assert_allclose(history.error_norm, expected, rtol=1e-8)


def test_poilc_rs_constrained_reproduces_peer(bench: Benchmark, systems: tuple[poilc_rs.StateSpace, ...]) -> None:
    """ConstrainedILC(Q = 1000, R = 0, input_weight = 0.001, |u| ≤ 25, |ŷ| ≤ 1.1) on the model
    (model = plant, as the suite runs it), step reference, 5 trials. The output limit is on the
    loop's position, G_r r + G a: poilc_rs gets the reference r(1 … N−1) and G_r r as the
    repeating ``disturbance``, so its Y_j is that position (with the free-trial error as the
    reference, as the unconstrained cases do, Y_j would be G a alone). Issue 16's cost is the
    peer's at α = 2 (``test_numpy_constrained_full_step_is_within_peer_tolerance``): the
    histories agree to 1e−6 and the final norm is within the suite's ±0.1 of
    4.4544077312015835. The suite's strict decrease is the α = 1 law's: this one reaches its
    fixed point at the first update, after which the norm changes only at rounding level."""
    claim = PEER_ASSERTIONS["constrained"]
    assert claim.value is not None and claim.atol is not None
    model, _ = systems
    r = step_reference(bench.t)
    free = bench.model.simulate(r, np.zeros_like(r))[POSITION]
    law = poilc_rs.ConstrainedILC(
        Q=CONSTRAINED["error_weight"],
        R=0.0,
        input_weight=CONSTRAINED["input_weight"],
        u_min=-CONSTRAINED["input_limit"],
        u_max=CONSTRAINED["input_limit"],
        y_min=-CONSTRAINED["output_limit"],
        y_max=CONSTRAINED["output_limit"],
    )
    history = poilc_rs.run_trials(model, r[1:], law, claim.iters - 1, disturbance=free[1:])
    assert history.stop_reason == "trials"
    full_step, _ = peer_constrained_ilc(bench, **CONSTRAINED, alpha=2.0, iters=claim.iters)
    np.testing.assert_allclose(history.error_norm, full_step, rtol=1e-6)
    assert abs(history.error_norm[-1] - claim.value) <= claim.atol
    np.testing.assert_allclose(history.error_norm[2:], history.error_norm[1], rtol=1e-12)
    # The lifted outputs are y(1 … N−1) (y(0) = 0); both limits hold and bind.
    y = r[1:] - history.final_error
    assert np.max(np.abs(history.final_input)) <= 25.0 + 1e-9 and np.max(np.abs(y)) <= 1.1 + 1e-9
    assert np.max(np.abs(history.final_input)) > 25.0 - 1e-6 and np.max(np.abs(y)) > 1.1 - 1e-6
