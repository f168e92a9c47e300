"""The vehicle's tracking design (``poilc_rs.hssv.design``, issue 17) on the uncertainty box of eq. 66."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from poilc_rs import ModelFreeILC, NormOptimalILC, StateSpace, hssv, run_trials

#: The reduced horizon and updates of the quick tier (1 s of the command of eq. 63, 100 updates;
#: the reproduction's study runs N = 5000, K = 300, where the design reaches 3.8e-4).
HORIZON = 1000
TRIALS = 100


def _vertex_plant(preset: str, deltas) -> StateSpace:
    a, b, c, d = hssv.perturbed_matrices(deltas, domain="continuous", preset=preset)
    return StateSpace.from_continuous(a, b, c, d, dt=hssv.SAMPLING_TIME)


@pytest.mark.parametrize("preset", hssv.PRESETS)
def test_design_converges_monotonically_on_every_vertex_of_the_eq66_box(preset):
    design = hssv.design(preset, horizon=HORIZON)
    ratios = []
    for deltas in hssv.sign_vertices(hssv.UNCERTAINTY_BOUNDS_EQ66):
        history = design.run(_vertex_plant(preset, deltas), trials=TRIALS)
        e = np.asarray(history.error_norm)
        assert history.updates == TRIALS and history.stop_reason == "trials"
        assert np.all(np.diff(e) <= 0.0), (deltas, "the error rose")
        assert np.max(np.abs(history.final_input)) <= hssv.DEFLECTION_LIMIT
        ratios.append(e[-1] / e[0])
    assert max(ratios) <= hssv.TARGET_RATIO, ratios


def test_the_nominal_model_law_fails_on_the_box_where_the_design_holds():
    # The contrast the design exists for: NOILC (w = 1) with the same nominal model diverges on
    # a vertex of the eq. 66 box of the paper-consistent preset.
    preset = "paper-consistent"
    design = hssv.design(preset, horizon=HORIZON)
    plant = _vertex_plant(preset, (-0.21, 0.13, 0.11))
    noilc = run_trials(design.model(), design.reference(), NormOptimalILC(w=1.0), TRIALS, hssv.INITIAL_STATE, plant)
    assert noilc.error_norm[-1] > noilc.error_norm[0]


def test_design_runs_the_run_in_and_counts_the_experiments():
    design = hssv.design("physical", horizon=HORIZON)
    assert isinstance(design.law, ModelFreeILC) and design.law.method == "conjugate-gradient"
    assert design.run_in == hssv.DESIGN_RUN_IN["physical"] and design.u_max == hssv.DEFLECTION_LIMIT
    history = design.run(trials=4)
    assert history.run_in == design.run_in
    assert np.asarray(history.final_input).shape == (HORIZON + design.run_in,)
    assert list(history.experiments) == [2, 2, 2, 2]
    assert np.asarray(history.final_output).shape[0] == HORIZON + design.run_in
    text = design.describe()
    assert "conjugate-gradient" in text and str(design.run_in) in text and design.rule in text


def test_design_refuses_an_unknown_preset_naming_it():
    with pytest.raises(ValueError, match="preset"):
        hssv.design("nonphysical")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="horizon"):
        hssv.design("physical", horizon=0)


@pytest.mark.slow
@pytest.mark.parametrize("preset", hssv.PRESETS)
def test_the_run_in_rule_gives_the_shipped_run_in(preset):
    chosen, ratios = hssv.choose_run_in(preset)
    assert chosen == hssv.DESIGN_RUN_IN[preset]
    assert set(ratios) == set(hssv.RUN_IN_GRID)
    assert ratios[chosen] <= hssv.RUN_IN_SATURATION * min(ratios.values())


def test_low_pass_is_the_first_order_butterworth_at_its_cut_off():
    # (LP1): unit gain at DC, |Q| = 1/sqrt(2) at the cut-off (the pre-warped bilinear transform
    # keeps the analogue prototype's half-power point), a zero at z = -1.
    cutoff, dt = 0.5, hssv.SAMPLING_TIME
    num, den = hssv.low_pass(cutoff, dt)
    z = np.exp(1j * 2 * np.pi * cutoff * dt)
    assert np.polyval(num, 1.0) / np.polyval(den, 1.0) == pytest.approx(1.0, rel=1e-15)
    assert abs(np.polyval(num, z) / np.polyval(den, z)) == pytest.approx(1 / np.sqrt(2), rel=1e-12)
    assert np.polyval(num, -1.0) == pytest.approx(0.0, abs=1e-18)


@pytest.mark.parametrize("preset", hssv.PRESETS)
def test_the_shipped_filter_is_certified_on_every_vertex_of_the_eq66_box(preset):
    # The check FILTER_RULE relies on: the lifted bound of the chosen (k, f_c) is certified below 1
    # on the 8 vertex plants (eq. 65 on the continuous matrices: stable plants, the ones the
    # reproduction runs). The map over N samples is a compression of the one over the rule's
    # N + s (the products are causal and Q's factors are compressions), so the reduced horizon is
    # certified too.
    from poilc_rs import box_vertices, convergence

    model = hssv.model(preset)
    vertices = box_vertices(hssv.UNCERTAINTY_BOUNDS_EQ66, domain="continuous")
    law = hssv.filtered_law(preset, *hssv.FILTER_CHOICE[preset])
    continuous = hssv.continuous_matrices(None, preset)
    result = convergence(model, law, vertices, n=HORIZON + hssv.DESIGN_RUN_IN[preset], continuous_model=continuous)
    for plant, deltas in zip(result.plants, hssv.sign_vertices(hssv.UNCERTAINTY_BOUNDS_EQ66), strict=True):
        np.testing.assert_allclose(plant.A, _vertex_plant(preset, deltas).A, rtol=0, atol=1e-14)
        assert np.max(np.abs(np.linalg.eigvals(plant.A))) < 1.0
    bound = result.lifted_bound
    assert result.monotone and bound.certificate in ("counted", "product")
    # What it certifies, on the worst vertex: U_{j+1} - U_j = M (U_j - U_{j-1}), so successive
    # input changes shrink by at least the upper side (the error itself need not fall).
    reference = hssv.design(preset, horizon=HORIZON).reference()
    plant = result.plants[result.worst_lifted]
    inputs = [
        np.asarray(run_trials(model, reference, law, j, hssv.INITIAL_STATE, plant).final_input) for j in range(1, 7)
    ]
    steps = [float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(inputs)]
    assert steps[0] > 0.0
    for before, after in itertools.pairwise(steps):
        assert after <= bound.upper * before * (1 + 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("preset", hssv.PRESETS)
def test_the_filter_rule_gives_the_shipped_filter(preset):
    chosen, compared = hssv.choose_filter(preset)
    assert chosen == hssv.FILTER_CHOICE[preset]
    assert set(compared) == {(k, f) for k in hssv.FILTER_GAINS for f in hssv.FILTER_CUTOFFS}
    certified = {key: ratio for key, (upper, ratio) in compared.items() if upper < 1.0}
    assert all(np.isnan(ratio) for key, (upper, ratio) in compared.items() if key not in certified)
    assert compared[chosen][1] == min(certified.values())
