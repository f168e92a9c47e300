"""Every row of docs/bad-input.md, as one parametrised test.

Each case is (id, call, expected): the call is made on the public API with one bad input, and
the expected outcome is either an exception type plus a pattern that the message must match
(the argument it names, normally as the leading ``name:``), or — for inputs that are legal but
degenerate — a check of the result (a documented stop reason, no NaN). The last test checks
that the table in the docs lists exactly these ids with the same outcome type, so the two
cannot drift apart.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import poilc_rs
import pytest
from poilc_rs import hssv

DOC = Path(__file__).resolve().parent.parent / "docs" / "bad-input.md"

A = np.array([[0.9, 0.1], [-0.2, 0.8]])
B = np.array([[0.0], [1.0]])
C = np.array([[1.0, 0.5]])
N = 10


def plant() -> poilc_rs.StateSpace:
    return poilc_rs.StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]])


def unstable(pole: float = 1.5) -> poilc_rs.StateSpace:
    return poilc_rs.StateSpace([[pole]], [[1.0]], [[1.0]], [[0.0]])


def mimo() -> poilc_rs.StateSpace:
    return poilc_rs.StateSpace(0.5 * np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))


def time_varying() -> poilc_rs.TimeVaryingStateSpace:
    """A first-order plant whose pole moves over N + 1 samples (lifted horizon N)."""
    return poilc_rs.TimeVaryingStateSpace(
        np.linspace(0.3, 0.6, N + 1)[:, None, None], np.ones((N + 1, 1, 1)), np.ones((N + 1, 1, 1))
    )


def scipy_tf(num: Any, den: Any, dt: float | None = None) -> Any:
    import scipy.signal

    return scipy.signal.TransferFunction(num, den) if dt is None else scipy.signal.TransferFunction(num, den, dt=dt)


def op(n: int = N) -> poilc_rs.LiftedOperator:
    return poilc_rs.LiftedOperator.from_plant(plant(), n)


def ss(**kw: Any) -> poilc_rs.StateSpace:
    args = dict(A=A, B=B, C=C, D=0.0, dt=None)
    args.update(kw)
    return poilc_rs.StateSpace(**args)


def run(**kw: Any) -> poilc_rs.TrialHistory:
    args: dict = dict(model=plant(), reference=np.ones(N), law=poilc_rs.OwensFengPOILC(w=1.0), trials=5)
    args.update(kw)
    return poilc_rs.run_trials(**args)


def bounds_run(bounds: Any) -> poilc_rs.TrialHistory:
    return run(law=poilc_rs.AdaptiveWeightPOILC(w=1.0), bounds=bounds)


def plot_axes() -> Any:
    """One matplotlib Axes on a new figure (the plot extra; the refused call draws nothing on it)."""
    pyplot = pytest.importorskip("matplotlib.pyplot")
    return pyplot.figure().add_subplot()


class Duck:
    """A duck-typed system (scipy/python-control style)."""

    def __init__(self, dt: Any):
        self.A, self.B, self.C, self.D, self.dt = A, B, C, np.zeros((1, 1)), dt


# ---------------------------------------------------------------- saved learner files


def saved(tmp: Path, edit: Callable[[dict], None] | None = None, name: str = "state.npz") -> Path:
    """A learner saved after 2 updates, then edited field by field."""
    learner = poilc_rs.Learner(plant(), np.ones(N), poilc_rs.OwensFengPOILC(w=1.0))
    for _ in range(2):
        learner.update(plant().simulate(learner.next_input()))
    path = tmp / "ok.npz"
    learner.save(path)
    if edit is None:
        return path
    with np.load(path) as data:
        fields = {k: data[k] for k in data.files}
    edit(fields)
    out = tmp / name
    np.savez(out, **fields)
    return out


def model_free_learner() -> Any:
    """A model-free learner waiting for its adjoint experiment."""
    learner = poilc_rs.Learner(plant(), np.ones(N), poilc_rs.ModelFreeILC())
    learner.update(plant().simulate(learner.next_input()))
    return learner


def load_model_free(tmp: Path, edit: Callable[[dict], None]) -> Any:
    """A model-free learner saved between its experiments, edited, loaded."""
    path = tmp / "mf.npz"
    model_free_learner().save(path)
    with np.load(path) as data:
        fields = {k: data[k] for k in data.files}
    edit(fields)
    np.savez(tmp / "mf-edited.npz", **fields)
    return poilc_rs.Learner.load(tmp / "mf-edited.npz", plant())


def load(tmp: Path, edit: Callable[[dict], None] | None = None, model: Any = None) -> Any:
    return poilc_rs.Learner.load(saved(tmp, edit), plant() if model is None else model)


def truncated(tmp: Path) -> Path:
    path = saved(tmp)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def set_field(key: str, value: Any) -> Callable[[dict], None]:
    def edit(fields: dict) -> None:
        fields[key] = value

    return edit


def drop_field(key: str) -> Callable[[dict], None]:
    return lambda fields: fields.pop(key)


def corrupt_law(fields: dict) -> None:
    fields["law"] = np.array(json.dumps({"class": "OwensFengPOILC", "fields": {"w": -1.0}}))


def pickled(tmp: Path) -> Path:
    path = tmp / "pickled.npz"
    np.savez(path, format=np.array([object()], dtype=object))
    return path


# ---------------------------------------------------------------- result checks (legal inputs)


def zero_error_at_once(h: poilc_rs.TrialHistory) -> None:
    assert h.stop_reason == "zero_error" and h.updates == 0 and h.error_norm.tolist() == [0.0]


def ends_diverged_and_finite(h: poilc_rs.TrialHistory) -> None:
    assert h.stop_reason == "diverged"
    assert all(np.all(np.isfinite(x)) for x in (h.error_norm, h.beta, h.ratio, h.final_input, h.final_error))


def stops_on_f_zero(h: poilc_rs.TrialHistory) -> None:
    # F_0 = −λ_max = −1, then eq. 28 gives F_1 = −λ_min = 0: the run stops before using it
    assert h.stop_reason == "f_zero" and h.updates == 1 and np.all(h.f != 0.0)
    assert np.all(np.isfinite(h.error_norm)) and np.all(np.isfinite(h.final_input))


def stops_infeasible_with_u0(h: poilc_rs.TrialHistory) -> None:
    assert h.stop_reason == "infeasible" and h.updates == 0
    assert h.message is not None and "y_min" in h.message
    assert np.array_equal(h.final_input, np.zeros(N))


def finite_beta_without_progress(h: poilc_rs.TrialHistory) -> None:
    assert h.stop_reason == "trials" and np.all(h.beta == 0.0) and np.all(np.isfinite(h.error_norm))


def long_relative_degree(g: np.ndarray) -> None:
    # l = 8 ≥ N = 3: G's diagonal is g_l = 1 ≠ 0 (the lifting shifts the output by l)
    assert g.tolist() == [1.0, 0.0, 0.0]


def same_as_contiguous(pair: tuple) -> None:
    np.testing.assert_array_equal(pair[0], pair[1])


def delay_chain(order: int = 8) -> poilc_rs.StateSpace:
    a = np.diag(np.ones(order - 1), -1)
    return poilc_rs.StateSpace(a, np.eye(order)[:, :1], np.eye(order)[-1:], 0.0)


def two_input() -> poilc_rs.StateSpace:
    """A 2-input, 2-output plant."""
    return poilc_rs.StateSpace(np.diag([0.5, 0.8]), np.eye(2), np.array([[1.0, 0.0], [1.0, 1.0]]), 0.0)


def wide() -> poilc_rs.StateSpace:
    """A 2-input, 1-output plant (not square)."""
    return poilc_rs.StateSpace(np.diag([0.5, 0.8]), np.eye(2), np.array([[1.0, 1.0]]), 0.0)


def gradient() -> poilc_rs.GradientPOILC:
    return poilc_rs.GradientPOILC(w=1.0)


def noncontiguous() -> tuple:
    v = np.arange(2.0 * N)[::2]
    return op() @ v, op() @ np.ascontiguousarray(v)


# ---------------------------------------------------------------- the cases


@dataclass(frozen=True)
class Case:
    id: str
    call: Callable[[Path], Any]
    error: type | None  # None: the call returns and ``check`` judges the result
    argument: str = ""  # what the message names (the table's "naming" column)
    names: str = ""  # regex the message must match; default "^<argument>:"
    check: Callable[[Any], None] | None = None


def E(id: str, error: type, argument: str, call: Callable[[Path], Any], names: str | None = None) -> Case:
    return Case(id, call, error, argument, names if names is not None else "^" + re.escape(argument) + ":")


def R(id: str, call: Callable[[Path], Any], check: Callable[[Any], None]) -> Case:
    return Case(id, call, None, check=check)


PS = poilc_rs.StateSpace
LO = poilc_rs.LiftedOperator
huge = 10**12  # a count whose O(N) vectors (8 TB) cannot be allocated

CASES = [
    # StateSpace
    E("ss-complex", TypeError, "A", lambda t: ss(A=A + 0j)),
    E("ss-strings", TypeError, "A", lambda t: ss(A=np.array([["a", "b"], ["c", "d"]]))),
    E("ss-object-dtype", TypeError, "A", lambda t: ss(A=np.array([[None, 1], [2, 3]], dtype=object))),
    E("ss-bool-dtype", TypeError, "A", lambda t: ss(A=np.eye(2, dtype=bool))),
    E("ss-ragged", ValueError, "A", lambda t: ss(A=[[1.0, 2.0], [3.0]])),
    E("ss-3d", ValueError, "A", lambda t: ss(A=np.ones((2, 2, 2)))),
    E("ss-not-square", ValueError, "A", lambda t: ss(A=np.ones((2, 3)))),
    E("ss-empty", ValueError, "A", lambda t: ss(A=np.empty((0, 0)))),
    E("ss-B-shape", ValueError, "B", lambda t: ss(B=np.ones((3, 1)))),
    E("ss-C-shape", ValueError, "C", lambda t: ss(C=np.ones((1, 3)))),
    E("ss-D-shape", ValueError, "D", lambda t: ss(D=np.ones((1, 2)))),
    E("ss-nan", ValueError, "A", lambda t: ss(A=np.array([[np.nan, 0], [0, 0]]))),
    E("ss-inf", ValueError, "B", lambda t: ss(B=np.array([[np.inf], [0]]))),
    E("ss-D-nan", ValueError, "D", lambda t: ss(D=np.nan)),
    E("ss-mimo-D-scalar", ValueError, "D", lambda t: ss(B=np.ones((2, 2)), D=1.5)),
    E("ss-mimo-D-shape", ValueError, "D", lambda t: ss(B=np.ones((2, 2)), D=np.zeros((1, 3)))),
    E("ss-mimo-1d-input", ValueError, "u", lambda t: two_input().simulate(np.ones(5))),
    E("ss-mimo-input-channels", ValueError, "u", lambda t: two_input().simulate(np.ones((5, 3)))),
    E("op-mimo-signal-shape", ValueError, "v", lambda t: LO.from_plant(two_input(), 5) @ np.ones((5, 3))),
    E(
        "run-mimo-reference",
        ValueError,
        "reference",
        lambda t: poilc_rs.run_trials(two_input(), np.ones(5), gradient(), 1),
    ),
    E(
        "run-mimo-u0",
        ValueError,
        "u0",
        lambda t: poilc_rs.run_trials(two_input(), np.ones((5, 2)), gradient(), 1, u0=np.ones(5)),
    ),
    E(
        "law-nonsquare",
        ValueError,
        "model",
        lambda t: poilc_rs.run_trials(wide(), np.ones(5), poilc_rs.OwensFengPOILC(w=1.0), 1),
    ),
    E(
        "ltv-A-2d",
        ValueError,
        "A",
        lambda t: poilc_rs.TimeVaryingStateSpace(np.eye(2), np.ones((2, 1)), np.ones((1, 2))),
    ),
    E(
        "ltv-B-length",
        ValueError,
        "B",
        lambda t: poilc_rs.TimeVaryingStateSpace(np.ones((6, 1, 1)) * 0.5, np.ones((5, 1, 1)), np.ones((1, 1))),
    ),
    E(
        "ltv-horizon",
        ValueError,
        "n",
        lambda t: LO.from_plant(
            poilc_rs.TimeVaryingStateSpace(np.ones((6, 1, 1)) * 0.5, np.ones((1, 1)), np.ones((1, 1))), 6
        ),
    ),
    E(
        "ltv-reference-length",
        ValueError,
        "reference",
        lambda t: poilc_rs.run_trials(
            poilc_rs.TimeVaryingStateSpace(np.ones((6, 1, 1)) * 0.5, np.ones((1, 1)), np.ones((1, 1))),
            np.ones(6),
            gradient(),
            1,
        ),
    ),
    E(
        "tf-improper",
        ValueError,
        "system",
        lambda t: PS(__import__("scipy.signal").signal.TransferFunction([1.0, 2.0, 3.0], [1.0, 0.5], dt=0.1)),
    ),
    E("ss-dt-zero", ValueError, "dt", lambda t: ss(dt=0.0)),
    E("ss-dt-negative", ValueError, "dt", lambda t: ss(dt=-1e-3)),
    E("ss-dt-nan", ValueError, "dt", lambda t: ss(dt=np.nan)),
    E("ss-dt-string", TypeError, "dt", lambda t: ss(dt="fast")),
    E("ss-missing-matrices", TypeError, "A, B, C", lambda t: PS(A)),
    E("ss-continuous-object", ValueError, "system", lambda t: PS(Duck(dt=None))),
    E("ss-unspecified-dt", ValueError, "dt", lambda t: PS(Duck(dt=True))),
    E("zoh-missing-dt", TypeError, "dt", lambda t: PS.from_continuous(A, B, C, 0.0)),
    E("zoh-huge-Adt", ValueError, "dt", lambda t: PS.from_continuous([[1e300]], [1.0], [1.0], 0.0, dt=1.0)),
    E(
        "zoh-overflow",
        FloatingPointError,
        "A·dt",
        lambda t: PS.from_continuous([[800.0]], [1.0], [1.0], 0.0, dt=1.0),
        names="A·dt",
    ),
    E("ss-zero-transfer-function", ValueError, "plant", lambda t: PS([[0.5]], [0.0], [1.0], 0.0).relative_degree),
    R(
        "ss-relative-degree-beyond-horizon",
        lambda t: LO.from_plant(delay_chain(8), 3).markov_parameters,
        long_relative_degree,
    ),
    E("n-zero", ValueError, "n", lambda t: plant().markov_parameters(0)),
    E("n-negative", ValueError, "n", lambda t: LO.from_plant(plant(), -3)),
    E("n-float", TypeError, "n", lambda t: plant().free_response(None, 2.5)),
    E("n-bool", TypeError, "n", lambda t: plant().markov_parameters(True)),
    E("n-unallocatable", MemoryError, "n", lambda t: LO.from_plant(plant(), huge)),
    E("n-beyond-int64", MemoryError, "n", lambda t: plant().markov_parameters(2**70)),
    E(
        "unstable-markov-overflow",
        FloatingPointError,
        "plant",
        lambda t: unstable(2.0).markov_parameters(2000),
        names="unstable",
    ),
    E("x0-wrong-size", ValueError, "x0", lambda t: plant().free_response([1.0, 2.0], 5)),
    E("x0-nan", ValueError, "x0", lambda t: plant().simulate(np.ones(5), x0=[np.nan])),
    E("u-empty", ValueError, "u", lambda t: plant().simulate(np.array([]))),
    E("u-2d", ValueError, "u", lambda t: plant().simulate(np.ones((2, 2)))),
    E("u-complex", TypeError, "u", lambda t: plant().simulate(np.ones(4) * 1j)),
    E("u-inf", ValueError, "u", lambda t: plant().simulate([1.0, np.inf])),
    E(
        "simulate-overflow",
        FloatingPointError,
        "plant",
        lambda t: unstable(1.9).simulate(np.ones(2000)),
        names="unstable",
    ),
    # LiftedOperator
    E("G-not-a-plant", TypeError, "plant", lambda t: LO.from_plant("not a plant", 4)),
    E("G-direct-construction", TypeError, "LiftedOperator", lambda t: LO(None)),
    E("g-empty", ValueError, "g", lambda t: LO.from_markov(np.array([]))),
    E("g-nan", ValueError, "g", lambda t: LO.from_markov([1.0, np.nan])),
    E("g-unknown-method", ValueError, "method", lambda t: LO.from_markov(np.ones(4), method="magic")),
    E(
        "g-dense-too-large",
        MemoryError,
        "dense",
        lambda t: LO.from_markov(np.ones(poilc_rs.DENSE_MAX_DIM + 1), "dense"),
        names="dense",
    ),
    E("to-dense-too-large", MemoryError, "dense", lambda t: op(poilc_rs.DENSE_MAX_DIM + 1).to_dense(), names="dense"),
    E("v-wrong-length", ValueError, "v", lambda t: op() @ np.ones(N - 1)),
    E("v-wrong-shape", ValueError, "v", lambda t: op().T @ np.ones((N - 1, 2))),
    E("v-nan", ValueError, "v", lambda t: op() @ np.full(N, np.nan)),
    E("v-complex", TypeError, "v", lambda t: op() @ (np.ones(N) + 1j)),
    E("v-product-overflow", FloatingPointError, "v", lambda t: LO.from_markov(np.full(4, 1e308)) @ np.ones(4)),
    R("v-non-contiguous", lambda t: noncontiguous(), same_as_contiguous),
    # spectral bounds and the uncertainty measure
    E("bounds-zero-operator", ValueError, "G", lambda t: poilc_rs.spectral_bounds(np.zeros(N))),
    E("bounds-empty", ValueError, "G", lambda t: poilc_rs.spectral_bounds(np.zeros(0))),
    E("bounds-nan", ValueError, "G", lambda t: poilc_rs.spectral_bounds(np.array([1.0, np.nan]))),
    E("bounds-not-an-operator", TypeError, "G", lambda t: poilc_rs.spectral_bounds("G")),
    E("bounds-unknown-method", ValueError, "method", lambda t: poilc_rs.spectral_bounds(op(), method="arpack")),
    E("bounds-tol-zero", ValueError, "tol", lambda t: poilc_rs.spectral_bounds(op(), tol=0.0)),
    E("bounds-tol-one", ValueError, "tol", lambda t: poilc_rs.spectral_bounds(op(), tol=1.5)),
    E(
        "bounds-max-iterations-zero",
        ValueError,
        "max_iterations",
        lambda t: poilc_rs.spectral_bounds(op(), max_iterations=0),
    ),
    E("bounds-symbol-grid-odd", ValueError, "symbol_grid", lambda t: poilc_rs.spectral_bounds(op(), symbol_grid=21)),
    E(
        "bounds-symbol-grid-unallocatable",
        MemoryError,
        "symbol_grid",
        lambda t: poilc_rs.spectral_bounds(op(300), method="matrix-free", symbol_grid=huge),
    ),
    E(
        "bounds-dense-too-large",
        MemoryError,
        "dense",
        lambda t: poilc_rs.spectral_bounds(np.ones(poilc_rs.DENSE_MAX_DIM + 1), method="dense"),
        names="dense",
    ),
    E("bounds-overflow", FloatingPointError, "G", lambda t: poilc_rs.spectral_bounds(np.array([1e308, 1e308]))),
    E("bounds-s2-overflow", FloatingPointError, "G", lambda t: poilc_rs.spectral_bounds(np.array([-1.2e190]))),
    E(
        "bounds-underflow",
        ValueError,
        "G",
        lambda t: poilc_rs.spectral_bounds(np.array([1e-311]), method="matrix-free"),
    ),
    E(
        "mu-singular-nominal",
        ValueError,
        "g",
        lambda t: poilc_rs.uncertainty.uncertainty_column_from_markov([0.0, 1.0], [1.0, 1.0]),
        names="singular",
    ),
    E(
        "mu-relative-degree-differs",
        ValueError,
        "perturbed",
        lambda t: poilc_rs.uncertainty_column(
            plant(), poilc_rs.perturb_plant(plant(), 0.0, 0.0, -1.0, domain="discrete"), 5
        ),
        names="relative degree",
    ),
    E(
        "mu-inverse-overflow",
        FloatingPointError,
        "G⁻¹",
        lambda t: poilc_rs.uncertainty_measure(
            PS([[0.5]], [[1.0]], [[-2.0]], [[1.0]]), PS([[0.5]], [[1.1]], [[-2.0]], [[1.0]]), 2000
        ),
        names="G⁻¹",
    ),
    E("mu-n-zero", ValueError, "n", lambda t: poilc_rs.uncertainty_measure(plant(), plant(), 0)),
    E(
        "perturb-no-domain",
        TypeError,
        "domain",
        lambda t: poilc_rs.perturb_plant(plant(), 0.1, 0.1, 0.1),
        names="'domain'",
    ),
    E(
        "perturb-unknown-domain",
        ValueError,
        "domain",
        lambda t: poilc_rs.perturb_plant(plant(), 0.1, 0.1, 0.1, domain="both"),
    ),
    E(
        "perturb-continuous-no-dt",
        TypeError,
        "dt",
        lambda t: poilc_rs.perturb_plant(plant(), 0.1, 0.1, 0.1, domain="continuous"),
    ),
    E(
        "perturb-delta-inf",
        ValueError,
        "delta_a",
        lambda t: poilc_rs.perturb_plant(plant(), np.inf, 0.1, 0.1, domain="discrete"),
    ),
    E("inertia-sigma-nan", ValueError, "sigma", lambda t: poilc_rs.toeplitz_inertia([1.0, 0.5], np.nan)),
    E("inertia-empty", ValueError, "t", lambda t: poilc_rs.toeplitz_inertia([], 0.0)),
    E(
        "symmetric-inertia-sigma-inf",
        ValueError,
        "sigma",
        lambda t: poilc_rs.symmetric_part_inertia(poilc_rs.LiftedOperator.from_plant(plant(), 10), np.inf),
    ),
    E("symmetric-inertia-not-operator", TypeError, "G", lambda t: poilc_rs.symmetric_part_inertia({"g": 1}, 0.0)),
    E(
        "singular-count-gamma-negative",
        ValueError,
        "gamma",
        lambda t: poilc_rs.singular_values_above(poilc_rs.LiftedOperator.from_plant(plant(), 10), -1.0),
    ),
    E(
        "singular-count-gamma-nan",
        ValueError,
        "gamma",
        lambda t: poilc_rs.singular_values_above(poilc_rs.LiftedOperator.from_plant(plant(), 10), np.nan),
    ),
    E(
        "singular-count-gamma-overflow",
        ValueError,
        "gamma",
        lambda t: poilc_rs.singular_values_above(poilc_rs.LiftedOperator.from_plant(plant(), 10), 1e200),
    ),
    E(
        "spectral-bounds-nonsquare",
        ValueError,
        "G",
        lambda t: poilc_rs.spectral_bounds(poilc_rs.LiftedOperator.from_plant(wide(), 5)),
    ),
    # laws
    E("w-negative", ValueError, "w", lambda t: poilc_rs.OwensFengPOILC(w=-1.0)),
    E("w-nan", ValueError, "w", lambda t: poilc_rs.GradientPOILC(w=np.nan)),
    E("w-inf", ValueError, "w", lambda t: poilc_rs.AdaptiveWeightPOILC(w=np.inf)),
    E("w-string", TypeError, "w", lambda t: poilc_rs.OwensFengPOILC(w="1")),
    E("w-complex", TypeError, "w", lambda t: poilc_rs.NormOptimalILC(w=1j)),
    E("w-array", TypeError, "w", lambda t: poilc_rs.OwensFengPOILC(w=np.array([1.0]))),
    E("gain-string", TypeError, "gain", lambda t: poilc_rs.PTypeILC(gain="0.3")),
    E("u-max-zero", ValueError, "u_max", lambda t: poilc_rs.PTypeILC(gain=0.3, u_max=0.0)),
    E("u-max-inf", ValueError, "u_max", lambda t: poilc_rs.OwensFengPOILC(u_max=np.inf)),
    E("psi-unknown", ValueError, "psi", lambda t: poilc_rs.AdaptiveWeightPOILC(psi="nrom")),
    E("f-sign-unknown", ValueError, "f_sign", lambda t: poilc_rs.AdaptiveWeightPOILC(f_sign="upside-down")),
    E("f0-unknown-rule", ValueError, "f0", lambda t: poilc_rs.AdaptiveWeightPOILC(f0="-lambda_mid")),
    E("f0-zero", ValueError, "f0", lambda t: poilc_rs.AdaptiveWeightPOILC(f0=0.0)),
    E("input-weight-negative", ValueError, "input_weight", lambda t: poilc_rs.NormOptimalILC(input_weight=-0.1)),
    E("noilc-both-weights-zero", ValueError, "w", lambda t: poilc_rs.NormOptimalILC(w=0.0, input_weight=0.0)),
    E("constrained-u-min-above-u-max", ValueError, "u_min", lambda t: poilc_rs.ConstrainedILC(u_min=1.0, u_max=0.5)),
    E(
        "constrained-y-min-above-y-max",
        ValueError,
        "y_min",
        lambda t: poilc_rs.ConstrainedILC(y_min=np.array([0.0, 2.0]), y_max=np.ones(2)),
    ),
    E("constrained-du-max-negative", ValueError, "du_max", lambda t: poilc_rs.ConstrainedILC(du_max=-0.1)),
    E("constrained-q-negative", ValueError, "Q", lambda t: poilc_rs.ConstrainedILC(Q=-1.0)),
    E("constrained-r-negative", ValueError, "R", lambda t: poilc_rs.ConstrainedILC(R=-0.5)),
    E("constrained-r-zero-no-input-weight", ValueError, "R", lambda t: poilc_rs.ConstrainedILC(R=0.0)),
    E(
        "constrained-input-weight-negative",
        ValueError,
        "input_weight",
        lambda t: poilc_rs.ConstrainedILC(input_weight=-1.0),
    ),
    E("constrained-limit-nan", ValueError, "u_max", lambda t: poilc_rs.ConstrainedILC(u_max=np.array([1.0, np.nan]))),
    E("constrained-limit-string", TypeError, "u_max", lambda t: poilc_rs.ConstrainedILC(u_max="big")),
    E("constrained-limit-3d", ValueError, "y_max", lambda t: poilc_rs.ConstrainedILC(y_max=np.ones((2, 2, 2)))),
    E(
        "constrained-weight-not-symmetric",
        ValueError,
        "R",
        lambda t: poilc_rs.ConstrainedILC(R=np.array([[1.0, 0.5], [0.0, 1.0]])),
    ),
    E(
        "constrained-weight-not-psd",
        ValueError,
        "Q",
        lambda t: poilc_rs.ConstrainedILC(Q=np.array([[1.0, 0.0], [0.0, -1.0]])),
    ),
    E("constrained-r-matrix-singular", ValueError, "R", lambda t: poilc_rs.ConstrainedILC(R=np.ones((2, 2)))),
    E(
        "constrained-weight-per-channel-negative",
        ValueError,
        "Q",
        lambda t: poilc_rs.ConstrainedILC(Q=np.full((5, 2), -1.0)),
    ),
    E("constrained-weight-3d-not-square", ValueError, "Q", lambda t: poilc_rs.ConstrainedILC(Q=np.ones((2, 2, 3)))),
    E("law-unknown-option", TypeError, "foo", lambda t: poilc_rs.OwensFengPOILC(w=1.0, foo=2), names="'foo'"),
    # model-free laws (issue 15)
    E("model-free-step-zero", ValueError, "step", lambda t: poilc_rs.ModelFreeILC(0.0)),
    E("model-free-cg-with-step", ValueError, "step", lambda t: poilc_rs.ModelFreeILC(0.1, method="conjugate-gradient")),
    E("model-free-method-unknown", ValueError, "method", lambda t: poilc_rs.ModelFreeILC(method="newton")),
    E(
        "model-free-trial-noise",
        ValueError,
        "noise",
        lambda t: run(law=poilc_rs.ModelFreeILC(), noise=poilc_rs.TrialNoise(np.zeros((4, N)))),
    ),
    E(
        "model-free-moving-sinusoid-noise",
        ValueError,
        "noise",
        lambda t: run(law=poilc_rs.ModelFreeILC(), noise=poilc_rs.SinusoidNoise(0.1, 0.05, phase_step=0.3)),
    ),
    E(
        "model-free-mimo-plant",
        ValueError,
        "plant",
        lambda t: run(model=mimo(), reference=np.ones((N, 2)), law=poilc_rs.ModelFreeILC()),
    ),
    E(
        "model-free-time-varying-plant",
        ValueError,
        "plant",
        lambda t: run(model=time_varying(), reference=np.ones(N), law=poilc_rs.ModelFreeILC()),
    ),
    E(
        "model-free-learner-experiment-wrong-length",
        ValueError,
        "measured_output",
        lambda t: model_free_learner().update(np.ones(3)),
    ),
    E(
        "model-free-learner-experiment-nan",
        ValueError,
        "measured_output",
        lambda t: model_free_learner().update(np.full(N, np.nan)),
    ),
    E(
        "state-model-free-kind-unknown",
        ValueError,
        "state.mf_experiment",
        lambda t: load_model_free(t, set_field("mf_experiment", np.array("ramp"))),
    ),
    E(
        "state-model-free-incomplete",
        ValueError,
        "state",
        lambda t: load_model_free(t, drop_field("mf_gradient")),
        names="missing mf_gradient",
    ),
    E(
        "state-model-free-gradient-wrong-length",
        ValueError,
        "state.mf_gradient",
        lambda t: load_model_free(t, set_field("mf_gradient", np.ones(3))),
    ),
    # filter laws (issue 15)
    E("filter-l-improper", ValueError, "L", lambda t: poilc_rs.FilteredILC(([1.0, 0.0, 0.0], [1.0, 0.5]))),
    E("filter-q-improper", ValueError, "Q", lambda t: poilc_rs.FilteredILC(1.0, ([1.0, 2.0], [1.0]))),
    E("filter-lead-negative", ValueError, "lead", lambda t: poilc_rs.FilteredILC(1.0, lead=-1)),
    E("filter-lead-beyond-horizon", ValueError, "lead", lambda t: run(law=poilc_rs.FilteredILC(1.0, lead=N))),
    E("filter-l-string", TypeError, "L", lambda t: poilc_rs.FilteredILC("fast")),
    E("filter-l-nan", ValueError, "L", lambda t: poilc_rs.FilteredILC(([np.nan], [1.0]))),
    E("filter-l-leading-zero-denominator", ValueError, "L", lambda t: poilc_rs.FilteredILC(([1.0], [0.0, 1.0]))),
    E("filter-l-continuous", ValueError, "L", lambda t: poilc_rs.FilteredILC(scipy_tf([1.0], [1.0, 1.0]))),
    E("filter-l-three-items", ValueError, "L", lambda t: poilc_rs.FilteredILC((1.0, 2.0, 3.0))),
    E(
        "filter-q-order-unknown",
        ValueError,
        "q_zero_phase",
        lambda t: poilc_rs.FilteredILC(1.0, q_zero_phase="sideways"),
    ),
    E(
        "filter-mimo-model",
        ValueError,
        "model",
        lambda t: run(model=mimo(), reference=np.ones((N, 2)), law=poilc_rs.FilteredILC(0.5)),
    ),
    E("gradient-step-zero", ValueError, "step", lambda t: poilc_rs.GradientILC(0.0)),
    E("gradient-step-negative", ValueError, "step", lambda t: poilc_rs.GradientILC(-1.0)),
    E(
        "gradient-q-mimo-model",
        ValueError,
        "Q",
        lambda t: run(model=mimo(), reference=np.ones((N, 2)), law=poilc_rs.GradientILC(0.1, ([0.5], [1.0, -0.5]))),
    ),
    # error and change weights of the gradient-type laws, run-in windows (issue 15 item 5)
    E("weight-error-negative", ValueError, "error_weight", lambda t: poilc_rs.GradientILC(0.1, error_weight=-1.0)),
    E(
        "weight-error-nan",
        ValueError,
        "error_weight",
        lambda t: poilc_rs.GradientPOILC(error_weight=np.r_[np.ones(N - 1), np.nan]),
    ),
    E("weight-error-complex", TypeError, "error_weight", lambda t: poilc_rs.ModelFreeILC(error_weight=1j)),
    E("weight-error-2d", ValueError, "error_weight", lambda t: poilc_rs.GradientPOILC(error_weight=np.ones((N, 1)))),
    E(
        "weight-error-wrong-length",
        ValueError,
        "error_weight",
        lambda t: run(law=poilc_rs.GradientPOILC(error_weight=np.ones(N - 1))),
    ),
    E("weight-change-zero", ValueError, "change_weight", lambda t: poilc_rs.GradientILC(0.1, change_weight=0.0)),
    E(
        "weight-change-negative-entry",
        ValueError,
        "change_weight",
        lambda t: poilc_rs.ModelFreeILC(change_weight=np.r_[np.ones(N - 1), -1.0]),
    ),
    E(
        "weight-change-wrong-length",
        ValueError,
        "change_weight",
        lambda t: run(law=poilc_rs.GradientILC(0.1, change_weight=np.ones(N + 1))),
    ),
    E("run-in-zero", ValueError, "samples", lambda t: poilc_rs.with_run_in(np.ones(N), 0)),
    E("run-in-float", TypeError, "samples", lambda t: poilc_rs.with_run_in(np.ones(N), 2.5)),
    E("run-in-reference-nan", ValueError, "reference", lambda t: poilc_rs.with_run_in(np.r_[1.0, np.nan], 3)),
    E(
        "run-in-weight-nonzero",
        ValueError,
        "error_weight",
        lambda t: run(
            reference=poilc_rs.with_run_in(np.ones(N - 2), 2), law=poilc_rs.GradientPOILC(error_weight=np.ones(N))
        ),
    ),
    E(
        "run-in-weight-wrong-length",
        ValueError,
        "Q",
        lambda t: run(reference=poilc_rs.with_run_in(np.ones(N - 2), 2), law=poilc_rs.NormOptimalILC(Q=np.ones(3))),
    ),
    E(
        "run-in-learner",
        TypeError,
        "reference",
        lambda t: poilc_rs.Learner(plant(), poilc_rs.with_run_in(np.ones(N - 2), 2), poilc_rs.GradientPOILC()),
    ),
    E("inverse-gain-nan", ValueError, "gain", lambda t: poilc_rs.InverseModelILC(np.nan)),
    E(
        "inverse-non-minimum-phase",
        ValueError,
        "model",
        lambda t: run(
            model=poilc_rs.StateSpace(scipy_tf([1.0, -2.0], [1.0, -0.5, 0.06], dt=1.0)),
            law=poilc_rs.InverseModelILC(0.5),
        ),
    ),
    E(
        "inverse-markov-model",
        ValueError,
        "model",
        lambda t: run(
            model=poilc_rs.LiftedOperator.from_markov(plant().markov_parameters(N)), law=poilc_rs.InverseModelILC(0.5)
        ),
    ),
    E("pd-kd-inf", ValueError, "kd", lambda t: poilc_rs.FilteredILC.pd_type(1.0, np.inf)),
    # convergence
    E(
        "convergence-law-unsupported",
        TypeError,
        "law",
        lambda t: poilc_rs.convergence(plant(), poilc_rs.GradientPOILC(w=1.0), n=N),
    ),
    E(
        "convergence-norm-optimal-array-weights",
        ValueError,
        "law",
        lambda t: poilc_rs.convergence(plant(), poilc_rs.NormOptimalILC(R=np.full(N, 0.5)), n=N),
    ),
    E(
        "convergence-p-type-matrix",
        ValueError,
        "law",
        lambda t: poilc_rs.convergence(plant(), poilc_rs.PTypeILC(np.eye(1)), n=N),
    ),
    E("convergence-n-zero", ValueError, "n", lambda t: poilc_rs.convergence(plant(), poilc_rs.FilteredILC(1.0), n=0)),
    E("convergence-n-float", TypeError, "n", lambda t: poilc_rs.convergence(plant(), poilc_rs.FilteredILC(1.0), n=2.5)),
    E(
        "convergence-lead-beyond-horizon",
        ValueError,
        "lead",
        lambda t: poilc_rs.convergence(plant(), poilc_rs.FilteredILC(1.0, lead=N), n=N),
    ),
    E(
        "convergence-mimo-model",
        ValueError,
        "model",
        lambda t: poilc_rs.convergence(mimo(), poilc_rs.FilteredILC(1.0), n=N),
    ),
    E(
        "convergence-mimo-plant",
        ValueError,
        "plants[1]",
        lambda t: poilc_rs.convergence(plant(), poilc_rs.FilteredILC(1.0), [plant(), mimo()], n=N),
    ),
    E(
        "convergence-plants-empty",
        ValueError,
        "plants",
        lambda t: poilc_rs.convergence(plant(), poilc_rs.FilteredILC(1.0), [], n=N),
    ),
    E(
        "convergence-grid-one",
        ValueError,
        "grid",
        lambda t: poilc_rs.convergence(plant(), poilc_rs.FilteredILC(1.0), n=N, grid=1),
    ),
    E(
        "convergence-inverse-non-minimum-phase",
        ValueError,
        "model",
        lambda t: poilc_rs.convergence(PS([[0.5]], [[1.0]], [[-1.5]], [[1.0]]), poilc_rs.InverseModelILC(0.5), n=N),
    ),
    E(
        "convergence-continuous-no-model",
        ValueError,
        "continuous_model",
        lambda t: poilc_rs.convergence(
            PS([[0.5]], [[1.0]], [[1.0]], [[0.0]], dt=0.1),
            poilc_rs.FilteredILC(1.0),
            poilc_rs.box_vertices((0.1, 0.1, 0.1), domain="continuous"),
            n=N,
        ),
    ),
    E(
        "convergence-continuous-model-mismatch",
        ValueError,
        "continuous_model",
        lambda t: poilc_rs.convergence(
            PS([[0.5]], [[1.0]], [[1.0]], [[0.0]], dt=0.1),
            poilc_rs.FilteredILC(1.0),
            poilc_rs.box_vertices((0.1, 0.1, 0.1), domain="continuous"),
            n=N,
            continuous_model=([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
        ),
    ),
    E("adaptive-f-phi-zero", ValueError, "phi", lambda t: poilc_rs.adaptive_f((1.0, 3.0, -2.0), 0.0)),
    E("adaptive-f-phi-nan", ValueError, "phi", lambda t: poilc_rs.adaptive_f((1.0, 3.0, -2.0), np.nan)),
    E(
        "adaptive-f-zero",
        FloatingPointError,
        "F_j",
        lambda t: poilc_rs.adaptive_f((1.0, 3.0, 0.0), -1.0),
        names="F_j ≠ 0",
    ),
    E("bounds-arg-wrong-length", ValueError, "bounds", lambda t: bounds_run((1.0, 2.0))),
    E("bounds-arg-min-above-max", ValueError, "bounds", lambda t: bounds_run((1.0, -1.0, 2.0))),
    E("bounds-arg-s2-not-positive", ValueError, "bounds", lambda t: bounds_run((0.0, 1.0, 0.5))),
    E("bounds-arg-nan", ValueError, "bounds", lambda t: bounds_run((np.nan, 1.0, 0.5))),
    E("bounds-arg-wrong-type", TypeError, "bounds", lambda t: bounds_run("bounds")),
    # run_trials
    E("law-not-a-law", TypeError, "law", lambda t: run(law="owens-feng")),
    E("reference-wrong-length", ValueError, "reference", lambda t: run(model=op(), reference=np.ones(N - 1))),
    E("reference-nan", ValueError, "reference", lambda t: run(reference=np.r_[np.nan, np.ones(N - 1)])),
    E("reference-inf", ValueError, "reference", lambda t: run(reference=np.r_[np.inf, np.ones(N - 1)])),
    E("reference-2d", ValueError, "reference", lambda t: run(reference=np.ones((2, N)))),
    E("reference-empty", ValueError, "reference", lambda t: run(reference=np.ones(0))),
    E("reference-complex", TypeError, "reference", lambda t: run(reference=np.ones(N) + 0j)),
    E("reference-none", TypeError, "reference", lambda t: run(reference=None)),
    E(
        "reference-overflows-norm",
        FloatingPointError,
        "reference",
        lambda t: run(reference=np.full(N, 1e200)),
        names="reference",
    ),
    E(
        "reference-overflows-update",
        FloatingPointError,
        "reference",
        lambda t: run(model=PS([[0.5]], [[1e10]], [[1.0]], 0.0), reference=np.full(N, 1e150)),
        names="reference",
    ),
    E(
        "reference-overflows-cost",
        FloatingPointError,
        "reference",
        lambda t: run(model=LO.from_markov([1e-200]), reference=[1e100], law=poilc_rs.OwensFengPOILC(w=1e-300)),
        names="reference",
    ),
    E(
        "unstable-plant-overflows-update",
        FloatingPointError,
        "plant",
        lambda t: run(model=unstable(1.5), reference=np.ones(1000)),
        names="plant's gain",
    ),
    E("model-wrong-type", TypeError, "model", lambda t: run(model=None)),
    E("plant-wrong-type", TypeError, "plant", lambda t: run(plant="x")),
    E("plant-other-horizon", ValueError, "reference", lambda t: run(model=op(), plant=op(N + 1))),
    E("model-zero", ValueError, "model", lambda t: run(model=LO.from_markov(np.zeros(N)))),
    E(
        "noilc-needs-state-space",
        ValueError,
        "model",
        lambda t: run(model=LO.from_markov(np.ones(N)), law=poilc_rs.NormOptimalILC()),
    ),
    E(
        "constrained-needs-state-space",
        ValueError,
        "model",
        lambda t: run(model=LO.from_markov(np.ones(N)), law=poilc_rs.ConstrainedILC()),
    ),
    E(
        "constrained-time-varying-model",
        ValueError,
        "model",
        lambda t: run(model=time_varying(), law=poilc_rs.ConstrainedILC()),
    ),
    E(
        "constrained-weight-wrong-size",
        ValueError,
        "Q",
        lambda t: run(model=two_input(), reference=np.ones((N, 2)), law=poilc_rs.ConstrainedILC(Q=np.eye(3))),
    ),
    E(
        "constrained-limit-wrong-channels",
        ValueError,
        "u_max",
        lambda t: run(model=two_input(), reference=np.ones((N, 2)), law=poilc_rs.ConstrainedILC(u_max=np.ones(3))),
    ),
    E(
        "constrained-limit-table-wrong-columns",
        ValueError,
        "y_min",
        lambda t: run(
            model=two_input(), reference=np.ones((N, 2)), law=poilc_rs.ConstrainedILC(y_min=np.zeros((N, 3)))
        ),
    ),
    E(
        "constrained-rate-table-wrong-rows",
        ValueError,
        "du_max",
        lambda t: run(
            model=two_input(), reference=np.ones((N, 2)), law=poilc_rs.ConstrainedILC(du_max=np.ones((N, 2)))
        ),
    ),
    E(
        "constrained-limit-wrong-length",
        ValueError,
        "u_max",
        lambda t: run(law=poilc_rs.ConstrainedILC(u_max=np.ones(3))),
    ),
    E(
        "constrained-rate-wrong-length",
        ValueError,
        "du_max",
        lambda t: run(law=poilc_rs.ConstrainedILC(du_max=np.ones(N))),
    ),
    E("run-x0-wrong-size", ValueError, "x0", lambda t: run(x0=[1.0, 2.0])),
    E("run-x0-nan", ValueError, "x0", lambda t: run(x0=[np.nan])),
    E("run-x0-without-state", ValueError, "x0", lambda t: run(model=op(), x0=[1.0])),
    E("u0-wrong-size", ValueError, "u0", lambda t: run(u0=np.ones(3))),
    E("u0-nan", ValueError, "u0", lambda t: run(u0=np.r_[np.nan, np.ones(N - 1)])),
    E("trials-negative", ValueError, "trials", lambda t: run(trials=-1)),
    E("trials-float", TypeError, "trials", lambda t: run(trials=1.5)),
    E("trials-bool", TypeError, "trials", lambda t: run(trials=True)),
    E("trials-unallocatable", MemoryError, "trials", lambda t: run(trials=huge, tol=1e300)),
    E("trials-beyond-int64", MemoryError, "trials", lambda t: run(trials=2**64)),
    E("tol-negative", ValueError, "tol", lambda t: run(tol=-1.0)),
    E("tol-nan", ValueError, "tol", lambda t: run(tol=np.nan)),
    E("simulation-unknown", ValueError, "simulation", lambda t: run(simulation="fast")),
    E("simulation-not-a-string", TypeError, "simulation", lambda t: run(simulation=1)),
    E("seed-negative", ValueError, "seed", lambda t: run(seed=-1)),
    E("seed-too-large", ValueError, "seed", lambda t: run(seed=2**64)),
    E("seed-float", TypeError, "seed", lambda t: run(seed=1.5)),
    E("seed-string", TypeError, "seed", lambda t: run(seed="0")),
    E("noise-wrong-length", ValueError, "noise", lambda t: run(noise=np.ones(N - 1))),
    E("noise-too-few-rows", ValueError, "noise", lambda t: run(noise=np.ones((3, N)))),
    E("noise-wrong-columns", ValueError, "noise", lambda t: run(noise=np.ones((6, N - 1)))),
    E("noise-nan", ValueError, "noise", lambda t: run(noise=np.r_[np.nan, np.ones(N - 1)])),
    E("noise-3d", TypeError, "noise", lambda t: run(noise=np.ones((2, 2, 2)))),
    E("noise-string", TypeError, "noise", lambda t: run(noise="white")),
    E("noise-variance-negative", ValueError, "noise.variance", lambda t: poilc_rs.GaussianNoise(-1.0)),
    E("noise-variance-nan", ValueError, "noise.variance", lambda t: poilc_rs.GaussianNoise(np.nan)),
    E("noise-flag-not-bool", TypeError, "noise.same_every_trial", lambda t: poilc_rs.GaussianNoise(1.0, "yes")),
    E("noise-amplitude-nan", ValueError, "noise.amplitude", lambda t: poilc_rs.SinusoidNoise(np.nan, 0.1)),
    E("noise-phase-overflow", ValueError, "noise", lambda t: run(noise=poilc_rs.SinusoidNoise(1.0, 1e308))),
    E(
        "noise-variance-overflows-norm",
        FloatingPointError,
        "noise",
        lambda t: run(noise=poilc_rs.GaussianNoise(1e308)),
        names="noise",
    ),
    E("record-outputs-too-large", MemoryError, "record_outputs", lambda t: run(trials=10**9, record_outputs=True)),
    R(
        "w-zero-error-zero",
        lambda t: run(reference=np.zeros(N), law=poilc_rs.OwensFengPOILC(w=0.0)),
        zero_error_at_once,
    ),
    R(
        "g-l-zero-w-zero",
        lambda t: run(
            model=LO.from_markov([0.0, 1.0, 0.0]),
            reference=np.array([0.0, 0.0, 1.0]),
            law=poilc_rs.OwensFengPOILC(w=0.0),
        ),
        finite_beta_without_progress,
    ),
    R(
        "diverging-run",
        lambda t: run(
            model=LO.from_markov([1.0, 0.5]), reference=np.ones(2), law=poilc_rs.PTypeILC(gain=5.0), trials=100_000
        ),
        ends_diverged_and_finite,
    ),
    R("f-zero", lambda t: bounds_run((1.0, 1.0, 0.0)), stops_on_f_zero),
    R(
        "constrained-infeasible",
        lambda t: run(law=poilc_rs.ConstrainedILC(u_min=-0.1, u_max=0.1, y_min=5.0)),
        stops_infeasible_with_u0,
    ),
    # Learner
    E("learner-law-not-a-law", TypeError, "law", lambda t: poilc_rs.Learner(plant(), np.ones(N), "law")),
    E(
        "learner-output-wrong-length",
        ValueError,
        "measured_output",
        lambda t: poilc_rs.Learner(plant(), np.ones(N), poilc_rs.OwensFengPOILC()).update(np.ones(3)),
    ),
    E(
        "learner-output-nan",
        ValueError,
        "measured_output",
        lambda t: poilc_rs.Learner(plant(), np.ones(N), poilc_rs.OwensFengPOILC()).update(np.full(N, np.nan)),
    ),
    E(
        "learner-output-overflows",
        FloatingPointError,
        "measured_output",
        lambda t: poilc_rs.Learner(plant(), np.ones(N), poilc_rs.OwensFengPOILC()).update(np.full(N, 1e200)),
    ),
    E(
        "learner-gain-overflows-input",
        FloatingPointError,
        "measured_output",
        lambda t: poilc_rs.Learner(plant(), np.ones(N), poilc_rs.PTypeILC(gain=1e308)).update(np.full(N, -10.0)),
    ),
    E("align-unpadded", ValueError, "y", lambda t: poilc_rs.align_measurement(np.ones(N), plant(), horizon=N)),
    E("align-not-a-plant", TypeError, "model", lambda t: poilc_rs.align_measurement(np.ones(N), "plant")),
    E("align-horizon-zero", ValueError, "horizon", lambda t: poilc_rs.align_measurement(np.ones(N), 1, horizon=0)),
    E("align-3d", ValueError, "y", lambda t: poilc_rs.align_measurement(np.ones((N, 2, 2)), 1)),
    E("align-nan", ValueError, "y", lambda t: poilc_rs.align_measurement(np.full(N, np.nan), 1)),
    E("history-plot-reference-wrong-length", ValueError, "reference", lambda t: run().plot(np.ones(3))),
    E("history-plot-too-few-axes", ValueError, "axes", lambda t: run().plot(np.ones(N), axes=[plot_axes()])),
    E(
        "state-missing-file",
        FileNotFoundError,
        "state",
        lambda t: poilc_rs.Learner.load(t / "none.npz", plant()),
        names="none.npz",
    ),
    E(
        "state-not-a-zip",
        ValueError,
        "state",
        lambda t: (t / "bad.npz").write_bytes(b"not a zip") and poilc_rs.Learner.load(t / "bad.npz", plant()),
    ),
    E("state-truncated", ValueError, "state", lambda t: poilc_rs.Learner.load(truncated(t), plant())),
    E("state-no-model", TypeError, "model", lambda t: poilc_rs.Learner.load(saved(t))),
    E("state-pickled-object", ValueError, "state", lambda t: poilc_rs.Learner.load(pickled(t), plant())),
    E("state-foreign-format", ValueError, "state", lambda t: load(t, set_field("format", np.array("other")))),
    E(
        "state-wrong-version",
        ValueError,
        "state",
        lambda t: load(t, set_field("version", np.array(99))),
        names="version",
    ),
    E("state-version-not-int", ValueError, "state.version", lambda t: load(t, set_field("version", np.array("one")))),
    E("state-missing-field", ValueError, "state", lambda t: load(t, drop_field("input")), names="missing input"),
    E("state-corrupt-law", ValueError, "state", lambda t: load(t, corrupt_law), names="law is corrupt"),
    E("state-trial-not-scalar", ValueError, "state.trial", lambda t: load(t, set_field("trial", np.arange(3)))),
    E("state-trial-negative", ValueError, "state.trial", lambda t: load(t, set_field("trial", np.array(-1)))),
    E("state-input-wrong-length", ValueError, "state.input", lambda t: load(t, set_field("input", np.ones(3)))),
    E("state-f-nan", ValueError, "state.f_current", lambda t: load(t, set_field("f_current", np.array(np.nan)))),
    E(
        "state-other-model",
        ValueError,
        "state",
        lambda t: load(t, model=PS([[0.4]], [[1.0]], [[1.0]], 0.0)),
        names="different model",
    ),
    # hssv
    E("hssv-unknown-preset", ValueError, "preset", lambda t: hssv.model("nope"), names="preset"),
    E("hssv-design-unknown-preset", ValueError, "preset", lambda t: hssv.design("nope")),  # type: ignore[arg-type]
    E("hssv-design-horizon-zero", ValueError, "horizon", lambda t: hssv.design("physical", horizon=0)),
]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, tmp_path: Path) -> None:
    if case.error is None:
        case.check(case.call(tmp_path))
        return
    with pytest.raises(case.error) as info:
        case.call(tmp_path)
    assert type(info.value) is case.error, type(info.value)
    assert re.search(case.names, str(info.value)), f"{case.id}: {info.value!s} does not match {case.names!r}"


def _doc_rows() -> dict:
    rows = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^\| `([A-Za-z0-9-]+)` \|.*\| ([^|]+) \|\s*$", line)
        if m:
            assert m.group(1) not in rows, f"duplicate row {m.group(1)}"
            rows[m.group(1)] = m.group(2).strip()
    return rows


def test_the_table_lists_exactly_these_cases() -> None:
    rows = _doc_rows()
    ids = [c.id for c in CASES]
    assert len(set(ids)) == len(ids), "duplicate case ids"
    assert set(rows) == set(ids), (sorted(set(ids) - set(rows)), sorted(set(rows) - set(ids)))
    for case in CASES:
        outcome = rows[case.id]
        if case.error is None:
            assert outcome.startswith("returns"), (case.id, outcome)
        else:
            assert outcome.startswith(f"`{case.error.__name__}`"), (case.id, outcome)
    assert len(ids) >= 40
