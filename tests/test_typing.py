"""The public signatures are typed (issue 18): user code that passes a string for a law, a
wrong noise or a non-system, or compares ``stop_reason`` with a misspelt reason, fails mypy;
correct code (arrays as lists, duck-typed systems, spectral bounds as a triple) passes."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import get_args

import numpy as np
import poilc_rs
import pytest
from poilc_rs._history import STOP_REASONS

ROOT = Path(__file__).resolve().parent.parent

GOOD = """
    import numpy as np
    import poilc_rs

    class Duck:  # a scipy/python-control style system
        A = np.array([[0.5]])
        B = np.array([[1.0]])
        C = np.array([[1.0]])
        D = np.array([[0.0]])
        dt = 1.0

    plant = poilc_rs.StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]])
    law = poilc_rs.NormOptimalILC(w=1.0)
    history = poilc_rs.run_trials(
        plant, [1.0] * 10, law, 3, x0=[0.0], plant=Duck(), noise=poilc_rs.GaussianNoise(1e-4),
        bounds=(1.0, 2.0, 0.5), u0=np.zeros(10), record_outputs=True,
    )
    reason: poilc_rs.StopReason = history.stop_reason
    if history.stop_reason == "diverged":
        pass
    learner = poilc_rs.Learner(Duck(), np.ones(10), poilc_rs.OwensFengPOILC(w=1.0), bounds=None, u0=[0.0] * 10)
    learner.update([0.0] * 10)
    y = poilc_rs.align_measurement(np.zeros((11, 1)), plant)
    poilc_rs.Learner.load("state.npz", plant)
"""

BAD = {
    "law": 'poilc_rs.run_trials(plant, [1.0] * 10, "noilc", 3)',
    "noise": 'poilc_rs.run_trials(plant, [1.0] * 10, law, 3, noise="gaussian")',
    "model": "poilc_rs.run_trials(42, [1.0] * 10, law, 3)",
    "stop": 'poilc_rs.run_trials(plant, [1.0] * 10, law, 3).stop_reason == "diverge"',
    "learner": 'poilc_rs.Learner(plant, [1.0] * 10, "noilc")',
}


def _mypy(tmp_path: Path, source: str) -> tuple[int, str]:
    path = tmp_path / "user_code.py"
    path.write_text(textwrap.dedent(source))
    env = dict(os.environ, MYPYPATH=str(ROOT / "python"))  # this tree, not an installed copy
    command = [sys.executable, "-m", "mypy", "--strict-equality", "--no-incremental", "--ignore-missing-imports"]
    command += ["--cache-dir", str(tmp_path / "cache"), str(path)]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
    return done.returncode, done.stdout + done.stderr


def test_user_code_is_type_checked_against_the_public_signatures(tmp_path):
    pytest.importorskip("mypy")
    code, report = _mypy(tmp_path, GOOD)
    assert code == 0, report
    header = "import numpy as np\nimport poilc_rs\nplant = poilc_rs.StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]])\n"
    header += "law = poilc_rs.NormOptimalILC(w=1.0)\n"
    code, report = _mypy(tmp_path, header + "\n".join(BAD.values()) + "\n")
    assert code == 1, report
    first = header.count("\n") + 1
    lines = {int(n) for n in re.findall(r"user_code\.py:(\d+): error", report)}
    assert lines == set(range(first, first + len(BAD))), report  # each bad call, and only those
    assert 'Argument 3 to "run_trials" has incompatible type "str"' in report
    assert "Non-overlapping equality check" in report


def test_stop_reason_literal_is_the_cores_list():
    assert get_args(poilc_rs.StopReason) == STOP_REASONS


def test_duck_typed_systems_satisfy_the_protocols():
    from scipy import signal

    assert isinstance(signal.dlti([1.0], [1.0, -0.5], dt=1.0).to_ss(), poilc_rs.SystemLike)
    assert isinstance(signal.TransferFunction([1.0], [1.0, -0.5], dt=1.0), poilc_rs.TransferFunctionLike)
    assert not isinstance(np.eye(2), poilc_rs.SystemLike)


def test_trial_history_plot_draws_the_error_and_the_output():
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    plant = poilc_rs.StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]])
    history = poilc_rs.run_trials(plant, np.ones(20), poilc_rs.NormOptimalILC(w=1.0), 8)
    figure = history.plot(np.ones(20), title="NOILC")
    try:
        error_axes, output_axes = figure.axes
        assert error_axes.get_yscale() == "log"  # ‖E_j‖ falls by decades
        np.testing.assert_array_equal(error_axes.get_lines()[0].get_ydata(), history.error_norm)
        np.testing.assert_array_equal(output_axes.get_lines()[1].get_ydata(), history.final_output)
        assert figure.get_suptitle() == "NOILC"
    finally:
        plt.close(figure)


def test_trial_history_plot_without_matplotlib_names_the_extra(monkeypatch):
    plant = poilc_rs.StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]])
    history = poilc_rs.run_trials(plant, np.ones(5), poilc_rs.NormOptimalILC(w=1.0), 1)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(ImportError, match=r"pip install poilc_rs\[plot\]"):
        history.plot()
