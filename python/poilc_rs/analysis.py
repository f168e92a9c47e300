"""Convergence analysis of the filter laws and norm-optimal ILC (issue 15, item 6): :func:`convergence`.

For a law U_{j+1} = Q (U_j + L E_j) designed on ``model`` and run on a true ``plant`` G_p, the
inputs obey U_{j+1} − U_∞ = M (U_j − U_∞) with

    M = Q (I − L G_p)                                                              (eq. C1)

(``rust/convergence``; with Q = I and no lead ‖M‖₂ is also the norm of the error map
I − G_p L). For :class:`~poilc_rs.NormOptimalILC` (weights Q = q I, R = w I, ρ =
``input_weight``) the input map is instead

    M = I − H⁻¹ (ρ I + G_mᵀ Q G_p),   H = G_mᵀ Q G_m + R + ρ I                        (eq. C3)

(for ρ = 0, M = I − L G_p with L = (G_mᵀ Q G_m + R)⁻¹ G_mᵀ Q; ``rust/convergence/noilc.rs``),
the map of the inputs, not of the errors (E_{j+1} = (I − G_p L) E_j, the classical criterion,
has the same non-zero eigenvalues but in general another norm). Two checks, per plant:

* **lifted**: ‖M‖₂ over the horizon N as a bracket ``[lower, upper]`` (:class:`LiftedBound`).
  ``upper < 1`` *certifies* monotone convergence of the inputs in the 2-norm. ``certificate``
  says which sides are certified: ``"counted"`` — both, by exact inertia counts on a state-space
  realisation of M (a causal L: filters with any lead, P-type, inverse model; Q none or causal;
  at most 8 states in all); ``"product"`` — the upper side, as ‖T_F‖ ‖T_F (I − L G_p)‖ for a
  zero-phase Q = Fᵀ F (‖T_F‖² ‖I − L G_p‖ for F Fᵀ), each factor counted, the lower side a
  Lanczos Ritz value; ``"triangle"`` — the upper side by the triangle inequality (the gradient
  law; too many states), never below 1; for norm-optimal ILC the bound (eq. C6)
  ‖M‖₂ ≤ max r_i / (c₋ + q₋ σ̲²) + φ √q₊ ‖G_p − G_m‖₂ with c₋ = min r_i + ρ, σ̲ a counted
  lower bound of σ_min(G_m) (0 for a non-minimum-phase model) and φ ≤ 1/(2√c₋): below 1 for
  the model itself when σ̲ > 0, and for a plant close enough to it.
* **frequency**: the classical sufficient condition sup_ω |Q(e^{iω}) (1 − L(e^{iω}) Ĝ_p(e^{iω}))|
  < 1 on a grid of [0, π] (:class:`FrequencyCheck`), with Ĝ(z) = z^l G(z) (the lifted
  convention: row i of G is y(l + i)), the lead as e^{iωk}, a zero-phase Q as |Q|², the inverse
  model as γ/Ĝ_m, the gradient as β conj(Ĝ_m) and norm-optimal ILC as
  |1 − (ρ + q conj(Ĝ_m) Ĝ_p) / (q |Ĝ_m|² + w + ρ)| (the infinite-horizon limit of eq. C3). It is a grid evaluation, not a certificate
  between the grid points, and it ignores the end effects of a finite horizon.

For a set of plants (a list, or :class:`~poilc_rs.Perturbations` of the model such as
:func:`~poilc_rs.box_vertices` and :func:`~poilc_rs.random_box`) the plants run on threads (the
Rust bracket releases the GIL) or, given a ``dask.distributed`` client, as Dask tasks; the
result names the worst plant of each check.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Literal, cast

import numpy as np

from . import _core
from ._history import PLOT_EXTRA_HINT
from ._validation import FloatArray, as_count
from .laws import FilteredILC, GradientILC, InverseModelILC, NormOptimalILC, PTypeILC, check_law
from .plant import StateSpace, as_state_space
from .spectral import DEFAULT_INERTIA_MAX_DIM, DEFAULT_MAX_ITERATIONS, DEFAULT_TOL, spectral_options
from .uncertainty import Perturbations, perturb_plant

Certificate = Literal["counted", "product", "triangle"]

DEFAULT_GRID = 2048
"""Frequencies of the frequency check on [0, π]."""

CONVERGENCE_LAWS = (PTypeILC, FilteredILC, InverseModelILC, GradientILC, NormOptimalILC)
"""The laws :func:`convergence` analyses."""


@dataclass(frozen=True)
class LiftedBound:
    """‖Q (I − L G_p)‖₂ over the horizon (eq. C1; eq. C3 for norm-optimal ILC): ``estimate``
    within ``[lower, upper]``.

    ``certificate`` (module docstring) says which sides are certified; ``monotone`` is True when
    ``upper < 1``, a certificate of monotone convergence of the inputs in the 2-norm."""

    estimate: float
    lower: float
    upper: float
    certificate: Certificate
    order: int
    inertia_method: str
    inertia_counts: int
    operator_applications: int

    @property
    def monotone(self) -> bool:
        """Whether ``upper < 1``."""
        return self.upper < 1.0


@dataclass(frozen=True)
class FrequencyCheck:
    """|Q (1 − L Ĝ_p)| on ``omega`` (rad/sample, [0, π]): ``sup`` its maximum, at ``omega_sup``;
    ``satisfied`` when ``sup < 1`` (a grid evaluation, module docstring)."""

    omega: FloatArray
    magnitude: FloatArray
    sup: float
    omega_sup: float

    @property
    def satisfied(self) -> bool:
        """Whether ``sup < 1`` on the grid."""
        return self.sup < 1.0


@dataclass(frozen=True)
class Convergence:
    """What :func:`convergence` returns: one :class:`LiftedBound` and one :class:`FrequencyCheck`
    per plant (``lifted[i]``, ``frequency[i]`` for ``plants[i]``), and the worst of each:
    ``worst_lifted`` is the index of the largest upper side (the certified worst case; its bound
    is :attr:`lifted_bound`), ``worst_frequency`` the index of the largest sup."""

    plants: tuple[StateSpace, ...]
    lifted: tuple[LiftedBound, ...]
    frequency: tuple[FrequencyCheck, ...]
    worst_lifted: int
    worst_frequency: int

    @property
    def lifted_bound(self) -> LiftedBound:
        """The bound of the worst plant (largest ``upper``)."""
        return self.lifted[self.worst_lifted]

    @property
    def frequency_sup(self) -> float:
        """The largest sup over the plants."""
        return self.frequency[self.worst_frequency].sup

    @property
    def monotone(self) -> bool:
        """Whether monotone convergence in the 2-norm is certified for every plant."""
        return all(b.monotone for b in self.lifted)

    def plot(self, ax: Any = None, title: str | None = None) -> Any:
        """|Q (1 − L Ĝ_p)| against ω for every plant, the worst one emphasised, and the line 1.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).
        title : str, optional
            The axes title.

        Returns
        -------
        matplotlib.figure.Figure

        Raises
        ------
        ImportError
            Without matplotlib, naming the ``plot`` extra.
        """
        try:
            import matplotlib.pyplot as pyplot
        except ImportError as exc:
            raise ImportError(PLOT_EXTRA_HINT.replace("TrialHistory.plot", "Convergence.plot")) from exc
        if ax is None:
            figure, ax = pyplot.subplots(layout="constrained")
        else:
            figure = ax.figure
        for i, check in enumerate(self.frequency):
            if i != self.worst_frequency:
                ax.plot(check.omega, check.magnitude, color="0.7", lw=0.8)
        worst = self.frequency[self.worst_frequency]
        label = "worst plant" if len(self.frequency) > 1 else "|Q (1 − L G)|"
        ax.plot(worst.omega, worst.magnitude, color="C0", lw=1.5, label=label)
        ax.axhline(1.0, color="C3", ls="--", lw=1.0, label="1")
        ax.set_xlim(0.0, np.pi)
        ax.set_xlabel("ω (rad/sample)")
        ax.set_ylabel("|Q(e^{iω}) (1 − L(e^{iω}) G(e^{iω}))|")
        ax.set_title(title or f"frequency check: sup = {worst.sup:.4g}")
        ax.legend()
        return figure


def _frequency_response(plant: StateSpace, z: np.ndarray) -> np.ndarray:
    """Ĝ(z) = z^l (C (zI − A)⁻¹ B + D) on the points ``z`` (single input, single output)."""
    A, B, C, D = plant.A, plant.B, plant.C, plant.D
    n = A.shape[0]
    if n:
        shifted = z[:, None, None] * np.eye(n) - A[None]
        resolvent = np.linalg.solve(shifted, np.broadcast_to(B, (len(z), n, 1)))
        g = (C[None] @ resolvent)[:, 0, 0] + D[0, 0]
    else:
        g = np.full(len(z), D[0, 0], dtype=complex)
    return np.asarray(g * z**plant.relative_degree)


def _polynomial_ratio(filter_: tuple[FloatArray, FloatArray], z: np.ndarray) -> np.ndarray:
    num, den = filter_
    return np.asarray(np.polyval(num, z) / np.polyval(den, z))


def frequency_magnitude(model: StateSpace, law: Any, plant: StateSpace, omega: FloatArray) -> FloatArray:
    """|Q(e^{iω}) (1 − L(e^{iω}) Ĝ_p(e^{iω}))| on ``omega`` (the conventions of the module
    docstring)."""
    z = np.exp(1j * np.asarray(omega, dtype=np.float64))
    gp = _frequency_response(plant, z)
    if isinstance(law, NormOptimalILC):
        gm = _frequency_response(model, z)
        q_weight, rho = _noilc_scalars(law)
        ratio = (rho + q_weight * np.conj(gm) * gp) / (q_weight * np.abs(gm) ** 2 + law.w + rho)
        return np.asarray(np.abs(1.0 - ratio), dtype=np.float64)
    if isinstance(law, PTypeILC):
        learning: Any = float(np.asarray(law.gain))
    elif isinstance(law, FilteredILC):
        learning = _polynomial_ratio(law.L, z) * z**law.lead
    elif isinstance(law, InverseModelILC):
        learning = law.gain / _frequency_response(model, z)
    else:
        learning = law.step * np.conj(_frequency_response(model, z))
    q: Any = 1.0
    if not isinstance(law, PTypeILC) and law.Q is not None:
        qz = _polynomial_ratio(law.Q, z)
        q = qz if law.q_zero_phase is False else np.abs(qz) ** 2
    return np.asarray(np.abs(q * (1.0 - learning * gp)), dtype=np.float64)


def _noilc_scalars(law: NormOptimalILC) -> tuple[float, float]:
    """(q, ρ) of a norm-optimal law with Q = q I and R = w I; ``ValueError`` naming ``law`` for
    per-sample or matrix weights, which :func:`convergence` does not analyse."""
    for name in ("Q", "R"):
        if isinstance(getattr(law, name), np.ndarray):
            raise ValueError(
                f"law: NormOptimalILC with an array {name} (per-sample or matrix weights) is not analysed by "
                "convergence(), whose frequency check needs constant weights; give Q and R as numbers (or w)"
            )
    return (1.0 if law.Q is None else float(cast(float, law.Q))), float(law.input_weight)


#: How closely the zero-order hold of ``continuous_model`` must reproduce ``model`` (max abs).
CONTINUOUS_MATCH_TOLERANCE: float = 1e-10


def _continuous_source(model: StateSpace, continuous_model: Any) -> Any:
    """``continuous_model`` checked: its zero-order hold at ``model.dt`` is ``model``."""
    if model.dt is None:
        raise ValueError("model: continuous-domain perturbations need a discrete model (dt)")
    if isinstance(continuous_model, (tuple, list)) and len(continuous_model) == 4:
        continuous_model = SimpleNamespace(**dict(zip("ABCD", continuous_model, strict=True)))
    try:
        held = perturb_plant(continuous_model, 0.0, 0.0, 0.0, domain="continuous", dt=model.dt)
    except (AttributeError, TypeError) as exc:
        raise TypeError(
            f"continuous_model: expected (A, B, C, D) as a system with those attributes, got "
            f"{type(continuous_model).__name__}"
        ) from exc
    for name in "ABCD":
        a, b = np.asarray(getattr(held, name)), np.asarray(getattr(model, name))
        if a.shape != b.shape or not np.allclose(a, b, rtol=0.0, atol=CONTINUOUS_MATCH_TOLERANCE):
            raise ValueError(
                f"continuous_model: its zero-order hold at dt = {model.dt:g} is not the model ({name} differs by "
                f"more than {CONTINUOUS_MATCH_TOLERANCE:g}); give the continuous system the model was made from"
            )
    return continuous_model


def _plant_set(model: StateSpace, plants: Any, continuous_model: Any = None) -> tuple[StateSpace, ...]:
    if plants is None:
        return (model,)
    if isinstance(plants, Perturbations):
        # Eq. 65 in the continuous domain scales the continuous-time matrices, then discretises:
        # it needs those matrices, which the discrete model does not carry.
        source = None
        if any(plants.continuous):
            if continuous_model is None:
                raise ValueError(
                    "continuous_model: plants holds continuous-domain perturbations (eq. 65 on the "
                    "continuous-time matrices); pass continuous_model=, the continuous (A, B, C, D) whose "
                    "zero-order hold is the model, as for poilc_rs.sweep"
                )
            source = _continuous_source(model, continuous_model)
        return tuple(
            perturb_plant(source, *map(float, d), domain="continuous", dt=model.dt)
            if c
            else perturb_plant(model, *map(float, d), domain="discrete")
            for d, c in zip(plants.deltas, plants.continuous, strict=True)
        )
    if isinstance(plants, (list, tuple)):
        if not plants:
            raise ValueError("plants: is empty; give at least one plant, or None for the model itself")
        return tuple(as_state_space(p, f"plants[{i}]") for i, p in enumerate(plants))
    return (as_state_space(plants, "plants"),)


def _check_siso(plant: StateSpace, name: str) -> None:
    if (plant.inputs, plant.outputs) != (1, 1):
        raise ValueError(
            f"{name}: has {plant.inputs} inputs and {plant.outputs} outputs; convergence() analyses "
            "single-input single-output plants"
        )


def _one(
    model: StateSpace, law: Any, plant: StateSpace, n: int, options: _core.SpectralOptions, omega: FloatArray
) -> tuple[LiftedBound, FrequencyCheck]:
    """Both checks for one plant (a Dask task runs this too)."""
    bracket, certificate, order, inertia, counts, applications = _core.lifted_convergence(
        law._core_law(None), model._core, plant._core, n, options
    )
    lifted = LiftedBound(
        float(bracket.estimate),
        float(bracket.lower),
        float(bracket.upper),
        certificate,
        int(order),
        str(inertia),
        int(counts),
        int(applications),
    )
    magnitude = frequency_magnitude(model, law, plant, omega)
    k = int(np.argmax(magnitude))
    return lifted, FrequencyCheck(omega, magnitude, float(magnitude[k]), float(omega[k]))


_Matrices = tuple[FloatArray, FloatArray, FloatArray, FloatArray, "float | None"]
"""(A, B, C, D, dt): how a plant travels to a Dask worker (the compiled plant does not pickle)."""


def _matrices(plant: StateSpace) -> _Matrices:
    return (plant.A, plant.B, plant.C, plant.D, plant.dt)


def _chunk(
    model: _Matrices, law: Any, plants: Sequence[_Matrices], n: int, options: Any, omega: FloatArray
) -> list[tuple[LiftedBound, FrequencyCheck]]:
    """One Dask task: both checks for each plant of the chunk."""
    core_options = spectral_options(**options)
    built = StateSpace(*model)
    return [_one(built, law, StateSpace(*p), n, core_options, omega) for p in plants]


def convergence(
    model: Any,
    law: Any,
    plants: Any = None,
    *,
    n: int,
    grid: int = DEFAULT_GRID,
    method: Literal["auto", "dense", "matrix-free"] = "auto",
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    inertia_max_dim: int = DEFAULT_INERTIA_MAX_DIM,
    workers: int | None = None,
    client: Any = None,
    chunk_size: int = 16,
    continuous_model: Any = None,
) -> Convergence:
    """Convergence analysis of a filter law or norm-optimal ILC designed on ``model`` and run on
    ``plants``.

    Parameters
    ----------
    model : StateSpace or system-like
        What the law knows (its L for the inverse-model and gradient laws); single input and
        output.
    law : PTypeILC, FilteredILC, InverseModelILC, GradientILC or NormOptimalILC
        The law (a P-type gain must be a number; norm-optimal weights Q, R numbers, the map is
        eq. C3 and its upper side eq. C6, certificate ``"triangle"``).
    plants : plant, list of plants, Perturbations, optional
        The true systems G_p in M = Q (I − L G_p) (eq. C1; eq. C3 for norm-optimal ILC).
        Default: the model itself.
        :class:`~poilc_rs.Perturbations` (e.g. ``box_vertices(bounds)``, ``random_box(bounds,
        k)``) perturb the model by eq. 65; continuous-domain entries scale the matrices of
        ``continuous_model`` and discretise them by zero-order hold at ``model.dt``.
    n : int
        The horizon N of the lifted check.
    grid : int, optional
        Frequencies of the frequency check on [0, π] (default 2048).
    method, tol, max_iterations, inertia_max_dim
        The options of :func:`poilc_rs.s2_bounds`, used for every counted norm.
    workers : int, optional
        Threads for a set of plants (default: Python's choice).
    client : dask.distributed.Client, optional
        Run the plants as Dask tasks of ``chunk_size`` plants each on this client.
    continuous_model : (A, B, C, D) or system-like, optional
        The continuous-time system whose zero-order hold at ``model.dt`` is ``model`` (checked
        to :data:`CONTINUOUS_MATCH_TOLERANCE`); required by continuous-domain perturbations, as
        in :func:`poilc_rs.sweep`.

    Returns
    -------
    Convergence
        Per plant a :class:`LiftedBound` and a :class:`FrequencyCheck`, and the worst plant of
        each.

    Raises
    ------
    TypeError
        ``law`` not one of the laws above (naming ``law``).
    ValueError
        A bad ``n``, ``grid``, ``lead`` ≥ N, a multi-channel ``model`` or plant, a matrix P-type
        gain, a non-minimum-phase model of the inverse law, array weights of norm-optimal ILC,
        continuous-domain perturbations without ``continuous_model`` or with one whose hold is
        not ``model`` (each named).

    Examples
    --------
    >>> import poilc_rs
    >>> plant = poilc_rs.StateSpace([[0.8]], [[1.0]], [[0.5]], [[0.0]])
    >>> result = poilc_rs.convergence(plant, poilc_rs.FilteredILC(0.5, q_zero_phase=False), n=200)
    >>> bound = result.lifted_bound
    >>> bound.certificate, bound.monotone
    ('counted', True)
    >>> noilc = poilc_rs.convergence(plant, poilc_rs.NormOptimalILC(w=0.1), n=200).lifted_bound
    >>> noilc.certificate, noilc.monotone
    ('triangle', True)
    """
    model = as_state_space(model, "model")
    _check_siso(model, "model")
    law = check_law(law)
    if not isinstance(law, CONVERGENCE_LAWS):
        raise TypeError(
            f"law: {type(law).__name__} has no fixed learning operator; convergence() analyses PTypeILC, "
            "FilteredILC, InverseModelILC, GradientILC and NormOptimalILC"
        )
    if isinstance(law, NormOptimalILC):
        _noilc_scalars(law)
    n = as_count(n, "n")
    grid = as_count(grid, "grid")
    if grid < 2:
        raise ValueError(f"grid: needs at least 2 frequencies, got {grid}")
    chunk_size = as_count(chunk_size, "chunk_size")
    plant_set = _plant_set(model, plants, continuous_model)
    for i, p in enumerate(plant_set):
        _check_siso(p, "model" if plants is None else f"plants[{i}]")
    options = {
        "method": method,
        "tol": tol,
        "max_iterations": max_iterations,
        "inertia_max_dim": inertia_max_dim,
    }
    core_options = spectral_options(**options)
    omega = np.linspace(0.0, np.pi, grid)
    if client is not None:
        sent = [_matrices(p) for p in plant_set]
        chunks = [sent[i : i + chunk_size] for i in range(0, len(sent), chunk_size)]
        k = len(chunks)
        futures = client.map(
            _chunk, [_matrices(model)] * k, [law] * k, chunks, [n] * k, [options] * k, [omega] * k, pure=False
        )
        results = [r for chunk in client.gather(futures) for r in chunk]
    elif len(plant_set) == 1:
        results = [_one(model, law, plant_set[0], n, core_options, omega)]
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(lambda p: _one(model, law, p, n, core_options, omega), plant_set))
    lifted = tuple(r[0] for r in results)
    frequency = tuple(r[1] for r in results)
    return Convergence(
        plant_set,
        lifted,
        frequency,
        int(np.argmax([b.upper for b in lifted])),
        int(np.argmax([f.sup for f in frequency])),
    )


__all__ = [
    "CONTINUOUS_MATCH_TOLERANCE",
    "CONVERGENCE_LAWS",
    "DEFAULT_GRID",
    "Certificate",
    "Convergence",
    "FrequencyCheck",
    "LiftedBound",
    "convergence",
    "frequency_magnitude",
]
