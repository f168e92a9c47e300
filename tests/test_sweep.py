"""poilc_rs.sweep: rows equal run_trials one by one and the NumPy reference; the table does not
depend on threads or chunking; the generators are reproducible; bad input fails before work."""

from __future__ import annotations

import numpy as np
import poilc_rs
import pytest
from helpers.threads import ticks_while_running
from poilc_rs import _core, hssv, reference
from poilc_rs.sweeps import COLUMNS, STOP_NAMES

DT = 0.01
CONTINUOUS = (np.array([[-1.0, 1.0], [-10.0, -2.0]]), np.array([0.5, 5.0]), np.array([0.0, 1.0]), 0.0)


def nominal():
    return poilc_rs.StateSpace.from_continuous(*CONTINUOUS, dt=DT)


def reference_signal(n):
    return np.sin(0.05 * np.arange(n)) + 0.3


LAWS = (
    poilc_rs.OwensFengPOILC(w=0.1),
    poilc_rs.AdaptiveWeightPOILC(w=1.0),
    poilc_rs.NormOptimalILC(w=1.0, u_max=5.0),
    poilc_rs.GradientPOILC(w=0.5),
)


def perturbations():
    bounds = (0.2, 0.1, 0.1)
    return poilc_rs.box_vertices(bounds, domain="continuous") + poilc_rs.random_box(bounds, 3, seed=5)


def run_sweep(n=100, **kwargs):
    options = dict(
        x0=[0.0, 0.1], noise=poilc_rs.GaussianNoise(1e-4), seeds=(3, 11), tol=0.4, continuous_model=CONTINUOUS
    )
    options.update(kwargs)
    return poilc_rs.sweep(nominal(), reference_signal(n), LAWS, perturbations(), 20, **options)


def perturbed_plant(p):
    deltas = perturbations().deltas[p]
    if perturbations().continuous[p]:
        return poilc_rs.perturb_plant(poilc_rs.StateSpace(*CONTINUOUS), *deltas, domain="continuous", dt=DT)
    return poilc_rs.perturb_plant(nominal(), *deltas, domain="discrete")


def test_rows_equal_run_trials_one_by_one():
    n = 100
    result = run_sweep(n, threads=2)
    assert len(result) == 11 * len(LAWS) * 2
    assert result.errors == ()
    assert list(result.row) == list(range(len(result)))
    r = reference_signal(n)
    for k in range(len(result)):
        p, l = int(result.perturbation[k]), int(result.law[k])
        assert k == (p * len(LAWS) + l) * 2 + [3, 11].index(int(result.seed[k]))
        plant = perturbed_plant(p)
        h = poilc_rs.run_trials(
            nominal(),
            r,
            LAWS[l],
            20,
            x0=[0.0, 0.1],
            plant=plant,
            noise=poilc_rs.GaussianNoise(1e-4),
            seed=int(result.seed[k]),
            tol=0.4,
        )
        assert result.initial_error[k] == h.error_norm[0]
        assert result.final_error[k] == h.error_norm[-1]
        assert result.final_relative_error[k] == h.error_norm[-1] / h.error_norm[0]
        assert result.updates[k] == h.updates
        assert result.stop_reason[k] == h.stop_reason
        assert result.monotone[k] == h.monotone
        assert result.theorem_violations[k] == np.count_nonzero(~h.theorem_held)
        assert result.max_abs_input[k] == np.max(np.abs(h.final_input))
        hit = np.flatnonzero(h.error_norm <= 0.4)
        assert result.trials_to_tol[k] == (hit[0] if hit.size else -1)
        expected_lemma = -1 if h.lemma_held is None else np.count_nonzero(~h.lemma_held)
        assert result.lemma_violations[k] == expected_lemma
        mu = poilc_rs.uncertainty_measure(nominal(), plant, n).mu.estimate
        assert result.mu[k] == mu and result.mu_status[k] == 0
    # Something happened worth checking: several stop reasons and both monotone outcomes.
    assert len(set(result.stop_reason)) >= 2
    assert result.monotone.any() and not result.monotone.all()


def test_rows_equal_sequential_runs_at_long_horizons():
    """From CHUNKED_MIN_SAMPLES samples on, ``run_trials`` simulates the plant by the chunked
    recursion by default, while the sweep's batched lanes run the sequential one: a row is its
    run with ``simulation="sequential"`` bit for bit, and the default run within rounding."""
    n = poilc_rs.trials.CHUNKED_MIN_SAMPLES + 200
    result = run_sweep(n)
    assert result.errors == ()
    r = reference_signal(n)
    differs = 0
    for k in range(0, len(result), 5):
        p, l = int(result.perturbation[k]), int(result.law[k])
        options = dict(x0=[0.0, 0.1], plant=perturbed_plant(p), noise=poilc_rs.GaussianNoise(1e-4), tol=0.4)
        options["seed"] = int(result.seed[k])
        h = poilc_rs.run_trials(nominal(), r, LAWS[l], 20, simulation="sequential", **options)
        assert (result.initial_error[k], result.final_error[k]) == (h.error_norm[0], h.error_norm[-1])
        assert (result.updates[k], result.stop_reason[k]) == (h.updates, h.stop_reason)
        default = poilc_rs.run_trials(nominal(), r, LAWS[l], 20, **options)
        assert default.error_norm[0] == pytest.approx(h.error_norm[0], rel=1e-12)
        differs += not np.array_equal(default.final_output, h.final_output)
    assert differs > 0  # the default did run the chunked recursion


def test_a_repeating_disturbance_reaches_every_row():
    """``disturbance`` is added to every perturbed plant's output, as in run_trials; the rows
    differ from the undisturbed sweep's and equal the reference's."""
    n = 50
    dist = 0.05 * np.cos(0.2 * np.arange(n))
    result = run_sweep(n, disturbance=dist, mu=False)
    plain = run_sweep(n, mu=False)
    assert not np.array_equal(result.initial_error, plain.initial_error)
    for k in (0, 7, len(result) - 1):
        p, l = int(result.perturbation[k]), int(result.law[k])
        h = poilc_rs.run_trials(
            nominal(),
            reference_signal(n),
            LAWS[l],
            20,
            x0=[0.0, 0.1],
            plant=perturbed_plant(p),
            noise=poilc_rs.GaussianNoise(1e-4),
            seed=int(result.seed[k]),
            tol=0.4,
            disturbance=dist,
        )
        assert result.final_error[k] == h.error_norm[-1] and result.updates[k] == h.updates
    with pytest.raises(ValueError, match="disturbance"):
        run_sweep(n, disturbance=dist[:-1])


def test_rows_equal_the_numpy_reference():
    n = 60
    kwargs = dict(
        x0=[0.0, 0.1],
        noise=poilc_rs.GaussianNoise(1e-4),
        seeds=(3, 11),
        tol=0.4,
        continuous_model=CONTINUOUS,
        disturbance=0.02 * np.sin(0.3 * np.arange(n)),
    )
    laws = LAWS
    ours = poilc_rs.sweep(nominal(), reference_signal(n), laws, perturbations(), 12, **kwargs)
    theirs = reference.sweep(
        reference.StateSpace.from_continuous(*CONTINUOUS, dt=DT),
        reference_signal(n),
        laws,
        reference.box_vertices((0.2, 0.1, 0.1), domain="continuous") + reference.random_box((0.2, 0.1, 0.1), 3, seed=5),
        12,
        **kwargs,
    )
    assert len(ours) == len(theirs)
    for c in (
        "row",
        "perturbation",
        "law",
        "seed",
        "continuous",
        "updates",
        "stop",
        "mu_status",
        "trials_to_tol",
        "monotone",
        "theorem_violations",
        "lemma_violations",
    ):
        np.testing.assert_array_equal(ours[c], theirs[c], err_msg=c)
    for c in ("delta_a", "delta_b", "delta_c"):
        np.testing.assert_array_equal(ours[c], theirs[c], err_msg=c)
    for c in ("mu", "initial_error", "final_error", "final_relative_error", "max_abs_input"):
        np.testing.assert_allclose(ours[c], theirs[c], rtol=1e-9, atol=0, err_msg=c)


def test_same_table_for_any_threads_chunks_and_row_ranges():
    full = run_sweep(60, threads=1)
    assert run_sweep(60, threads=2).equals(full)
    assert run_sweep(60, threads=3, chunk_size=5).equals(full)
    assert run_sweep(60, chunk_size=1).equals(full)
    parts = [run_sweep(60, rows=r) for r in [(0, 7), (7, 8), (8, 50), (50, len(full))]]
    assert poilc_rs.SweepResult.concatenate(parts).equals(full)
    spec = poilc_rs.sweeps.make_spec(
        nominal(),
        reference_signal(60),
        LAWS,
        perturbations(),
        20,
        x0=[0.0, 0.1],
        noise=poilc_rs.GaussianNoise(1e-4),
        seeds=(3, 11),
        tol=0.4,
        continuous_model=CONTINUOUS,
    )
    chunks = spec.chunks(13)
    assert chunks[0] == (0, 16) and chunks[-1][1] == spec.rows  # rounded up to whole perturbations (8 rows)
    glued = poilc_rs.SweepResult.concatenate([poilc_rs.sweeps.run_chunk(spec, a, b) for a, b in chunks])
    assert glued.equals(full)


def test_mu_once_per_perturbation_and_optional():
    result = run_sweep(60, chunk_size=8 * 3)  # 3 whole perturbations a chunk
    assert result.mu_evaluations == 11
    skipped = run_sweep(60, mu=False)
    assert skipped.mu_evaluations == 0
    assert np.all(np.isnan(skipped.mu)) and np.all(skipped.mu_status == poilc_rs.sweeps.MU_NOT_REQUESTED)
    np.testing.assert_array_equal(skipped.final_error, result.final_error)


def test_generators_match_the_reference_and_the_documented_formula():
    bounds = hssv.UNCERTAINTY_BOUNDS_EQ66
    for ours, theirs in [
        (poilc_rs.grid(bounds, 4), reference.grid(bounds, 4)),
        (
            poilc_rs.grid((0.2, 0.0, 0.1), 3, domain="continuous"),
            reference.grid((0.2, 0.0, 0.1), 3, domain="continuous"),
        ),
        (poilc_rs.box_vertices(bounds), reference.box_vertices(bounds)),
        (poilc_rs.random_box(bounds, 500, seed=2**63 + 5), reference.random_box(bounds, 500, seed=2**63 + 5)),
    ]:
        np.testing.assert_array_equal(ours.deltas, theirs.deltas)
        np.testing.assert_array_equal(ours.continuous, theirs.continuous)
    assert len(poilc_rs.grid(bounds, 4)) == 64 and len(poilc_rs.grid((0.2, 0.0, 0.1), 3)) == 9
    vertices = poilc_rs.box_vertices(bounds).deltas
    np.testing.assert_array_equal(vertices, np.array(hssv.sign_vertices(bounds)))
    sample = poilc_rs.random_box(bounds, 1000, seed=9).deltas
    assert np.all(np.abs(sample) <= np.array(bounds))
    np.testing.assert_array_equal(poilc_rs.random_box(bounds, 10, seed=9).deltas, sample[:10])
    assert not np.array_equal(poilc_rs.random_box(bounds, 10, seed=10).deltas, sample[:10])
    # Uniform: the mean of each axis is near 0 and the variance near δ̄²/3.
    assert np.all(np.abs(sample.mean(axis=0)) <= 4 * np.array(bounds) / np.sqrt(3 * 1000))
    np.testing.assert_allclose(sample.var(axis=0), np.array(bounds) ** 2 / 3, rtol=0.15)


@pytest.mark.parametrize(
    "change, exception, name",
    [
        (dict(perturbations=np.zeros((0, 3))), ValueError, "perturbations"),
        (dict(laws=[]), ValueError, "laws"),
        (dict(laws=["adaptive"]), TypeError, "laws"),
        (dict(laws=[poilc_rs.OwensFengPOILC(), object()]), TypeError, "laws"),
        (dict(seeds=[]), ValueError, "seeds"),
        (dict(seeds=[1, 2], noise=None), ValueError, "seeds"),
        (dict(seeds=[-1]), ValueError, "seed"),
        (dict(reference=np.zeros(0)), ValueError, "reference"),
        (dict(x0=[0.0, 0.0, 0.0]), ValueError, "x0"),
        (dict(trials=-1), ValueError, "trials"),
        (dict(tol=-1.0), ValueError, "tol"),
        (dict(continuous_model=None), ValueError, "continuous_model"),
        (dict(continuous_model=(np.array([[-2.0, 1.0], [-10.0, -2.0]]), *CONTINUOUS[1:])), ValueError, "continuous"),
        (dict(perturbations=np.zeros((3, 2))), ValueError, "perturbations"),
        (dict(perturbations=np.array([[0.1, 0.0, 0.0], [0.0, -1.0, 0.0]])), ValueError, "perturbations"),
        (dict(perturbations=np.array([[0.1, 0.0, np.nan]])), ValueError, "perturbations"),
        (dict(mu_method="fast"), ValueError, "method"),
        (dict(threads=0), ValueError, "threads"),
        (dict(rows=(5, 10**6)), ValueError, "rows"),
    ],
)
def test_bad_input_is_refused_before_any_run(change, exception, name):
    args = dict(
        model=nominal(),
        reference=reference_signal(50),
        laws=LAWS,
        perturbations=perturbations(),
        trials=5,
        x0=[0.0, 0.1],
        noise=poilc_rs.GaussianNoise(1e-4),
        seeds=(1,),
        continuous_model=CONTINUOUS,
    )
    args.update(change)
    with pytest.raises(exception, match=name):
        poilc_rs.sweep(**args)


def test_generators_refuse_bad_bounds_and_counts():
    cases = [
        ((-0.1, 0.1, 0.1), ValueError, "must be >= 0"),
        ((np.nan, 0.1, 0.1), ValueError, "must be finite"),
        ((0.1, 0.1), ValueError, "three numbers"),
        ("abc", TypeError, "three numbers"),
    ]
    for bad, error, words in cases:
        for make in (lambda b: poilc_rs.grid(b, 3), poilc_rs.box_vertices, lambda b: poilc_rs.random_box(b, 3)):
            with pytest.raises(error, match=f"bounds: .*{words}"):
                make(bad)
    with pytest.raises(ValueError, match="points"):
        poilc_rs.grid((0.1, 0.1, 0.1), 0)
    with pytest.raises(ValueError, match="count"):
        poilc_rs.random_box((0.1, 0.1, 0.1), 0)
    with pytest.raises(ValueError, match="domain"):
        poilc_rs.box_vertices((0.1, 0.1, 0.1), domain="both")
    with pytest.raises(ValueError, match="perturbations"):
        poilc_rs.Perturbations(np.zeros((2, 3)), np.zeros(3, dtype=bool))


def test_core_validates_every_perturbation_before_running():
    # The bad plant is the last of many: the constructor refuses it; nothing has been run.
    model = nominal()
    deltas = np.vstack([np.zeros((999, 3)), [[0.0, 0.0, -1.0]]])
    law = _core.Law.owens_feng(1.0)
    with pytest.raises(ValueError, match="perturbations: entry 999"):
        _core.Sweep(
            model._core,
            None,
            reference_signal(50),
            None,
            [law],
            deltas.ravel(),
            np.zeros(1000, dtype=bool),
            _core.Noise.none(),
            [0],
            5,
        )


def test_a_failed_run_is_a_row_with_its_reason():
    plant = poilc_rs.StateSpace([[0.9]], [[1.0]], [[1.0]], 0.0, dt=DT)
    result = poilc_rs.sweep(
        plant, np.zeros(4000), poilc_rs.OwensFengPOILC(), np.array([[0.0, 0, 0], [1.5, 0, 0]]), 5, x0=[1.0]
    )
    assert list(result.stop_reason) == ["trials", "error"]
    assert np.isnan(result.final_error[1]) and result.errors[0][0] == 1
    assert list(result.mu_status) == [0, 2] and np.isnan(result.mu[1])


@pytest.mark.parametrize("fmt", ["npz", "parquet"])
def test_failed_rows_keep_their_messages_through_the_saved_table(tmp_path, fmt):
    """The errors of failed runs are part of the table: saved and loaded in both formats."""
    if fmt == "parquet":
        pytest.importorskip("pyarrow")
    plant = poilc_rs.StateSpace([[0.9]], [[1.0]], [[1.0]], 0.0, dt=DT)
    deltas = np.array([[0.0, 0, 0], [1.5, 0, 0], [0.0, 0, 0], [1.5, 0, 0]])
    result = poilc_rs.sweep(plant, np.zeros(4000), poilc_rs.OwensFengPOILC(), deltas, 5, x0=[1.0])
    assert [row for row, _ in result.errors] == [1, 3] and all(message for _, message in result.errors)
    loaded = poilc_rs.SweepResult.load(result.save(tmp_path / "failed", format=fmt))
    assert loaded.errors == result.errors
    assert loaded.equals(result)
    assert list(loaded.stop_reason) == ["trials", "error", "trials", "error"]


def test_table_io_and_pandas(tmp_path):
    result = run_sweep(40, seeds=(0,), noise=None)
    npz = result.save(tmp_path / "table", format="npz")
    assert npz.endswith(".npz") and poilc_rs.SweepResult.load(npz).equals(result)
    pytest.importorskip("pyarrow")
    parquet = result.save(tmp_path / "table")
    assert parquet.endswith(".parquet") and poilc_rs.SweepResult.load(parquet).equals(result)
    pd = pytest.importorskip("pandas")
    frame = result.to_pandas()
    assert isinstance(frame, pd.DataFrame) and len(frame) == len(result)
    assert list(frame.columns[: len(COLUMNS)]) == list(COLUMNS)
    assert set(frame["stop_reason"].astype(str)) <= set(STOP_NAMES)
    assert set(frame["law_name"].astype(str)) == {type(l).__name__ for l in LAWS}


def test_hssv_sweep_runs_on_both_domains():
    n = 300
    plant = hssv.model("paper-consistent")
    r = hssv.pitch_rate_command(hssv.time_grid(n))
    bounds = hssv.UNCERTAINTY_BOUNDS_EQ66
    sets = poilc_rs.box_vertices(bounds, domain="continuous") + poilc_rs.box_vertices(bounds)
    result = poilc_rs.sweep(
        plant,
        r,
        [poilc_rs.AdaptiveWeightPOILC(), poilc_rs.NormOptimalILC()],
        sets,
        10,
        x0=hssv.INITIAL_STATE,
        continuous_model=hssv.continuous_matrices(None, "paper-consistent"),
    )
    assert len(result) == 32 and result.errors == ()
    assert np.all(result.mu_status == 0) and np.all(result.mu > 0)
    assert list(result.continuous[:16]) == [True] * 16 and not result.continuous[16:].any()


def test_rayon_num_threads_does_not_change_the_table(tmp_path):
    import os
    import subprocess
    import sys

    script = (
        "import numpy as np, poilc_rs\n"
        "m = poilc_rs.StateSpace([[0.9, 0.1], [-0.2, 0.7]], [[0.5], [1.0]], [[1.0, 0.3]], 0.0, dt=0.01)\n"
        "box = poilc_rs.random_box((0.2, 0.1, 0.1), 12, seed=4)\n"
        "t = poilc_rs.sweep(m, np.sin(0.1 * np.arange(80)), [poilc_rs.OwensFengPOILC(), poilc_rs.NormOptimalILC()],\n"
        "                   box, 15, noise=poilc_rs.GaussianNoise(1e-3), seeds=(0, 1), chunk_size=7)\n"
        "t.save(__import__('sys').argv[1], format='npz')\n"
    )
    tables = []
    for threads in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        subprocess.run([sys.executable, "-c", script, str(tmp_path / threads)], check=True, env=env, timeout=120)
        tables.append(poilc_rs.SweepResult.load(tmp_path / f"{threads}.npz"))
    assert len(tables[0]) == 48 and tables[0].equals(tables[1])


def test_a_sweep_releases_the_gil():
    n = 2000

    def work():
        poilc_rs.sweep(
            nominal(), reference_signal(n), LAWS[2], poilc_rs.random_box((0.1, 0.1, 0.1), 8), 100, mu=False, threads=1
        )

    assert ticks_while_running(work) > 10_000
