"""The vehicle's tracking design (``poilc_rs.hssv.design``, issue 17) on the uncertainty box of eq. 66."""

from __future__ import annotations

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
