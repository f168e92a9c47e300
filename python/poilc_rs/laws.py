"""Learning laws: how U_{j+1} is made from U_j and E_j = r − Y_j (paper §2.3–3).

Each law is a small frozen dataclass holding only its parameters; :func:`poilc_rs.run_trials`
(Rust) and :func:`poilc_rs.reference.run_trials` (NumPy) run the same objects. Every law but
:class:`ConstrainedILC` takes an optional input box ``u_max``: after each update
``u ← clip(u, −u_max, u_max)`` (projection of the unconstrained update, which is not the
constrained optimum and can stall). :class:`ConstrainedILC` instead solves its update as a
quadratic program with the limits as constraints (its ``u_min``/``u_max`` are constraints of the
QP, not a clip): the input meets them because it is optimal among the inputs that do, and when no
input meets them the run stops as "infeasible".

The adaptive law needs the plant constants S² = λ_max(GᵀG) and λ_max, λ_min of G + Gᵀ. They are
passed to ``run_trials``/``Learner`` as ``bounds=`` — a tuple ``(s2, lambda_max, lambda_min)`` or an
object with ``.s2``, ``.lambda_max``, ``.lambda_min`` (numbers or objects with ``.estimate``) — or
computed from the model when omitted.

Notes on the adaptive law as printed (eqs. 26–30, see also ``rust/laws.rs``). By Weyl's
inequality ρ² of eq. 27 bounds ‖I − βG‖² (eq. 35) for β > 0 when F ≥ −λ_min(G+Gᵀ) and for β < 0
when F ≤ −λ_max(G+Gᵀ). Eq. 28 gives F_{j+1} = −λ_min when Φ_j < 0 and −λ_max when Φ_j > 0, i.e.
the F that suits the sign of β_{j+1} = −Φ_j/(2(w+Ψ_j)) — but it is used one trial later. For a
sign-definite G + Gᵀ the sign of β never changes and the bound is valid from trial 1; for an
indefinite one no sign-consistent F exists (the valid F for β > 0 is positive and makes eq. 29
choose β < 0, and vice versa), and with the printed sign F and β alternate. The law is run as
printed; the certificate of the trial loop says in which trials the Lemma held.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np

from . import _core
from ._filters import FilterLike, as_filter
from ._validation import FloatArray, as_float, as_float_array, as_optional_float, as_unsigned

PSI_CHOICES: tuple[str, ...] = _core.PSI_NAMES
F0_RULES: tuple[str, ...] = _core.F0_RULES
F_SIGN_CHOICES: tuple[str, ...] = _core.F_SIGN_NAMES

Constants = tuple[float, float, float]
"""(S², λ_max(G+Gᵀ), λ_min(G+Gᵀ)) of a model."""


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _convert(law: Any, *names: str) -> None:
    """Converts the named number fields and ``u_max`` to floats (``TypeError`` naming the
    field); their values are checked by the core when the law is built."""
    for name in names:
        _set(law, name, as_float(getattr(law, name), name))
    _set(law, "u_max", as_optional_float(law.u_max, "u_max"))


def _frozen_array(value: Any, name: str, ndim: int | None = None) -> FloatArray:
    """``value`` as a read-only finite float64 array (``ndim`` dimensions when given)."""
    array = as_float_array(value, name, ndim=ndim)
    array.setflags(write=False)
    return array


def _weight(value: Any, name: str) -> float | FloatArray | None:
    """A weight of :class:`NormOptimalILC`: None, a number, or a read-only array of 1 (per
    sample), 2 ((k, k)) or 3 ((N, k, k)) dimensions (``ValueError`` naming ``name`` and the
    shape otherwise; the values are checked by the core)."""
    if value is None:
        return None
    if np.ndim(value) == 0:
        return as_float(value, name)
    array = _frozen_array(value, name)
    if array.ndim > 3 or (array.ndim >= 2 and array.shape[-1] != array.shape[-2]):
        raise ValueError(
            f"{name}: expected a scalar, an (N,) array, a square (k, k) matrix or (N, k, k) matrices, "
            f"got shape {array.shape}"
        )
    return array


def _key(value: Any) -> Any:
    """A hashable, comparable stand-in for a number or an array field."""
    if isinstance(value, np.ndarray):
        return (value.shape, value.tobytes())
    if isinstance(value, tuple):
        return tuple(map(_key, value))
    return value


class _ArrayFields:
    """Equality and hashing by value for the laws whose fields may be arrays."""

    def _fields(self) -> tuple[Any, ...]:  # pragma: no cover - overridden
        raise NotImplementedError

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return tuple(map(_key, self._fields())) == tuple(map(_key, other._fields()))

    def __hash__(self) -> int:
        return hash((type(self).__name__, *map(_key, self._fields())))


def _sample_weight(value: Any, name: str) -> float | FloatArray | None:
    """An ``error_weight`` or ``change_weight``: None, a number, or a read-only finite (N,) array
    (``TypeError``/``ValueError`` naming ``name``; the signs and the length are the core's to
    check)."""
    if value is None:
        return None
    if np.ndim(value) == 0:
        return as_float(value, name)
    return _frozen_array(value, name, ndim=1)


class _SampleWeights(_ArrayFields):
    """The error and change weights of the gradient-type laws (eqs. W1–W6 of
    ``rust/filters/weights.rs``): ``error_weight`` Q_t ≥ 0 and ``change_weight`` R_t > 0, each
    None (the identity), a number (every sample) or an (N,) array (one value per sample, the same
    on every channel of a sample). Zeros in Q_t mark samples whose error does not count. They
    turn Gᵀ into the weighted adjoint

    G* = R⁻¹ Gᵀ Q   (eq. W2),

    the steepest-descent direction of ‖E‖²_Q = Σ_t Q_t |e(t)|² in ‖Δ‖²_R = Σ_t R_t |δ(t)|²
    (eq. W1; Owens, "Iterative Learning Control", Springer 2016, ch. 7). Without them the law
    is the unweighted one, bit for bit."""

    error_weight: float | FloatArray | None
    change_weight: float | FloatArray | None

    def _check_weights(self) -> None:
        for name in ("error_weight", "change_weight"):
            _set(self, name, _sample_weight(getattr(self, name), name))

    def _weight_fields(self) -> tuple[Any, ...]:
        return (self.error_weight, self.change_weight)


@dataclass(frozen=True, eq=False)
class PTypeILC(_ArrayFields):
    """Arimoto P-type ILC: U_{j+1} = U_j + γ E_j with a fixed gain γ = ``gain`` (eq. 8 with a
    constant β; needs as many inputs as outputs). Monotone in the 2-norm iff ‖I − γG‖ < 1.

    ``gain`` may also be an (m, p) matrix Γ: u_{j+1}(t) = u_j(t) + Γ e_j(t) at every sample t, for
    a plant with m inputs and p outputs (no β is recorded then)."""

    gain: float | FloatArray
    u_max: float | None = None

    def __post_init__(self) -> None:
        if np.ndim(self.gain) == 0:
            _set(self, "gain", as_float(self.gain, "gain"))
        else:
            _set(self, "gain", _frozen_array(self.gain, "gain", ndim=2))
        _set(self, "u_max", as_optional_float(self.u_max, "u_max"))
        self._core_law(None)

    def _fields(self) -> tuple[Any, ...]:
        return (self.gain, self.u_max)

    def _core_law(self, constants: Constants | None) -> _core.Law:
        if isinstance(self.gain, np.ndarray):
            return _core.Law.ptype_matrix(self.gain, self.u_max)
        return _core.Law.ptype(self.gain, self.u_max)


@dataclass(frozen=True)
class _StepLaw:
    """The fields shared by the step-size laws (Owens–Feng, gradient): the weight w ≥ 0 of β²
    in their cost and the optional input limit."""

    w: float = 1.0
    u_max: float | None = None

    def __post_init__(self) -> None:
        _convert(self, "w")
        self._core_law(None)

    def _core_law(self, constants: Constants | None) -> _core.Law:  # pragma: no cover - overridden
        raise NotImplementedError


@dataclass(frozen=True)
class OwensFengPOILC(_StepLaw):
    """Owens–Feng parameter-optimal ILC: U_{j+1} = U_j + β_{j+1} E_j (eq. 8) with

    β_{j+1} = E_jᵀ G E_j / (w + E_jᵀ GᵀG E_j)  (eq. 23),

    the minimiser of J = ‖E_{j+1}‖² + w β²_{j+1} (eq. 10). Monotone for any G; converges to zero
    error when G + Gᵀ is sign-definite (eq. 25). The reported J is eq. 10 evaluated with the
    *measured* next error."""

    def _core_law(self, constants: Constants | None) -> _core.Law:
        return _core.Law.owens_feng(self.w, self.u_max)


@dataclass(frozen=True)
class AdaptiveWeightPOILC:
    """The paper's adaptive-weight POILC (eqs. 26–30, 48), as printed. After trial j:

    * Φ_j = ‖E_j‖² F_j (eq. 30);
    * Ψ_j = ‖E_j‖² S² for ``psi="norm"`` (eq. 30) or E_jᵀ GᵀG E_j for ``psi="model"`` (eq. 48);
    * β_{j+1} = −Φ_j / (2 (w + Ψ_j)) (eq. 29) and ρ²_{j+1} = 1 + S² β²_{j+1} + F_j β_{j+1}
      (eq. 27) — both use **F_j**;
    * J = ρ²_{j+1} ‖E_j‖² + w β²_{j+1} (eq. 26 at β_{j+1}; equal to eq. 43 for ``psi="norm"``);
    * F_{j+1} = s λ_max{−(G+Gᵀ) s}, s = sign(−Φ_j) for ``f_sign="printed"`` (eq. 28) or
      sign(+Φ_j) for ``"flipped"``: −λ_min(G+Gᵀ) when s = +1, −λ_max(G+Gᵀ) when s = −1;
    * U_{j+1} = U_j + β_{j+1} E_j (eq. 8).

    ``f0`` is F_0, which the paper leaves open: ``"-lambda_max"`` (default; β_1 > 0 like
    Owens–Feng's when E_0ᵀ G E_0 > 0), ``"-lambda_min"``, or a non-zero float. When F_j = 0 (the
    paper's F_j ≠ 0 condition fails) the run stops with reason ``"f_zero"``.
    """

    w: float = 1.0
    psi: str = "norm"
    f0: str | float = "-lambda_max"
    f_sign: str = "printed"
    u_max: float | None = None

    def __post_init__(self) -> None:
        _convert(self, "w")
        if not isinstance(self.f0, str):
            _set(self, "f0", as_float(self.f0, "f0"))
        _core.Law.check_adaptive(self.w, self.psi, self.f0, self.f_sign, self.u_max)  # type: ignore[arg-type]

    def initial_f(self, constants: Constants) -> float:
        """F_0 for the given (S², λ_max, λ_min)."""
        if self.f0 == "-lambda_max":
            return -constants[1]
        if self.f0 == "-lambda_min":
            return -constants[2]
        return float(self.f0)

    def _core_law(self, constants: Constants | None) -> _core.Law:
        assert constants is not None
        bounds = _core.PlantConstants(*constants)
        return _core.Law.adaptive(self.w, self.psi, self.f0, self.f_sign, bounds, self.u_max)  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class GradientPOILC(_SampleWeights, _StepLaw):
    """Gradient parameter-optimal ILC: U_{j+1} = U_j + β Gᵀ E_j with

    β = ‖GᵀE_j‖² / (w + ‖G GᵀE_j‖²),

    the minimiser of ‖E_{j+1}‖² + w β² (reported as J, from the measured next error). Monotone
    for any nonsingular G (GᵀE_j ≠ 0 whenever E_j ≠ 0).

    With ``error_weight`` Q and ``change_weight`` R (see :class:`GradientILC`): g = G* E_j =
    R⁻¹ Gᵀ Q E_j and

    β = ‖g‖²_R / (w + ‖G g‖²_Q)   (eq. W4 of ``rust/filters/weights.rs``),

    the minimiser of ‖E_{j+1}‖²_Q + w β² (J reported with ‖E_{j+1}‖²_Q): monotone in the
    Q-norm. The penalty stays w β² (not w ‖β g‖²_R), so that Q = R = I is the law above."""

    error_weight: float | FloatArray | None = field(default=None, kw_only=True)
    change_weight: float | FloatArray | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        self._check_weights()
        super().__post_init__()

    def _fields(self) -> tuple[Any, ...]:
        return (self.w, self.u_max, *self._weight_fields())

    def _core_law(self, constants: Constants | None) -> _core.Law:
        return _core.Law.gradient(self.w, self.u_max, self.error_weight, self.change_weight)


@dataclass(frozen=True, eq=False)
class NormOptimalILC(_ArrayFields):
    """Norm-optimal ILC: U_{j+1} minimises

    ‖E_{j+1}‖²_Q + ‖U_{j+1} − U_j‖²_R + q ‖U_{j+1}‖²   (eq. N1 of ``rust/norm_optimal.rs``),

    q = ``input_weight``, i.e. (GᵀQG + R + qI) U_{j+1} = (GᵀQG + R) U_j + GᵀQ E_j (eq. N2); by
    default Q = I and R = w I: ((w + q) I + GᵀG) U_{j+1} = (w I + GᵀG) U_j + Gᵀ E_j. Solved
    exactly, matrix-free, by the Rust core's Riccati sweeps on the model's realisation (a
    StateSpace, a TimeVaryingStateSpace or ``LiftedOperator.from_plant``), for any numbers of
    inputs m and outputs p. Monotone for q = 0.

    ``Q`` (error weight, p×p blocks) and ``R`` (change weight, m×m blocks, replacing w I): a
    number (times I), an (N,) array (one number per sample), a (k, k) symmetric matrix, or
    (N, k, k) matrices (one per sample). Q must be positive semidefinite, R positive
    semidefinite with R + qI positive definite at every sample (w = q = 0 is the inverse-model
    update, refused). Give the change weight either as ``w`` or as ``R``."""

    w: float = 1.0
    input_weight: float = 0.0
    u_max: float | None = None
    Q: float | FloatArray | None = field(default=None, kw_only=True)
    R: float | FloatArray | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        _convert(self, "w", "input_weight")
        _set(self, "Q", _weight(self.Q, "Q"))
        _set(self, "R", _weight(self.R, "R"))
        if self.R is not None and self.w != 1.0:
            raise ValueError(f"R: give the change weight either as w or as R, not both (w = {self.w})")
        if isinstance(self.R, float):  # R = r I is the scalar law's w
            _set(self, "w", self.R)
            _set(self, "R", None)
        self._core_law(None)

    def _fields(self) -> tuple[Any, ...]:
        return (self.w, self.input_weight, self.u_max, self.Q, self.R)

    def _core_law(self, constants: Constants | None) -> _core.Law:
        if self.Q is None and self.R is None:
            return _core.Law.norm_optimal(self.w, self.input_weight, self.u_max)
        q = None if self.Q is None else np.asarray(self.Q, dtype=np.float64)
        r = None if self.R is None else np.asarray(self.R, dtype=np.float64)
        return _core.Law.norm_optimal_weighted(self.w, self.input_weight, q, r, self.u_max)


QMode = Literal["causal", "forward-backward", "backward-forward"]
"""How the core applies a Q filter (``_core.Q_MODES``)."""

ZeroPhaseOrder = Literal["forward-backward", "backward-forward"]
"""The two orders of a zero-phase Q: forward then backward (the lifted Fᵀ F, eq. L3, what
``True`` means) or backward then forward (F Fᵀ, eq. L3′, IterativeLearningControl2.jl's)."""


class _QFiltered(_ArrayFields):
    """The Q filter shared by the filter laws (eq. F1): ``Q`` as :func:`poilc_rs._filters.as_filter`
    takes it, applied after the learning step causally (``q_zero_phase=False``, eq. L1) or
    zero-phase from zero states: ``True`` or ``"forward-backward"`` (Fᵀ F, eq. L3), or
    ``"backward-forward"`` (F Fᵀ, eq. L3′). Both zero-phase orders are symmetric positive
    semi-definite with the response |Q(e^{iω})|² away from the ends; they differ at the ends."""

    Q: FilterLike | None
    q_zero_phase: bool | ZeroPhaseOrder

    def _check_q(self) -> None:
        _set(self, "Q", as_filter(self.Q, "Q"))
        value = self.q_zero_phase
        if isinstance(value, (bool, np.bool_)):
            _set(self, "q_zero_phase", bool(value))
        elif value not in _core.Q_MODES[1:]:
            raise ValueError(
                f"q_zero_phase: expected True, False, 'forward-backward' or 'backward-forward', got {value!r}"
            )

    def _q_mode(self) -> QMode:
        """The core's name of the Q mode (``_core.Q_MODES``)."""
        if self.q_zero_phase is True:
            return "forward-backward"
        return "causal" if self.q_zero_phase is False else cast(QMode, self.q_zero_phase)


@dataclass(frozen=True, eq=False)
class FilteredILC(_QFiltered):
    """The filter law of industrial ILC (Bristow, Tharayil & Alleyne, IEEE Control Systems
    Magazine 26(3), 2006, eq. 5 in lifted form; eq. F1 of ``rust/filters``):

    U_{j+1} = Q (U_j + L E_j),

    with L a discrete LTI filter advanced by ``lead`` samples, u_{j+1}(t) = u_j(t) + (L e_j)(t +
    lead) (eq. L2; the last ``lead`` samples of L E_j, which would need errors beyond the horizon,
    are zero), and Q none, causal (``q_zero_phase=False``, eq. L1) or zero-phase (default, eq. L3).
    E_j(t) is already the error at y(t + l) (l the relative degree), so the classic one-step lead
    of Arimoto's law is in G: ``lead=0`` is the usual choice.

    ``L`` and ``Q``: a number (a static gain), a pair ``(num, den)`` of coefficients in descending
    powers of z (``scipy.signal.dlti``'s convention), or a discrete single-input single-output
    system (:class:`StateSpace`, scipy.signal, python-control), stored as (num, den). A filter law
    needs a single-input single-output model. With Q = I the error obeys E_{j+1} = (I − G L) E_j;
    :func:`FilteredILC.p_type` and :func:`FilteredILC.pd_type` are the P- and PD-type shorthands.
    """

    L: FilterLike
    Q: FilterLike | None = None
    lead: int = field(default=0, kw_only=True)
    q_zero_phase: bool | ZeroPhaseOrder = field(default=True, kw_only=True)
    u_max: float | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        l_filter = as_filter(self.L, "L")
        if l_filter is None:
            raise TypeError("L: the learning filter is required (a number, (num, den) or a system)")
        _set(self, "L", l_filter)
        _set(self, "lead", as_unsigned(self.lead, "lead"))
        self._check_q()
        _set(self, "u_max", as_optional_float(self.u_max, "u_max"))
        self._core_law(None)

    @classmethod
    def p_type(
        cls,
        kp: float,
        *,
        lead: int = 0,
        Q: Any = None,
        q_zero_phase: bool | ZeroPhaseOrder = True,
        u_max: float | None = None,
    ) -> FilteredILC:
        """P-type ILC (Arimoto, Kawamura & Miyazaki, J. Robotic Systems 1(2), 1984): L(z) = k_p,
        u_{j+1}(t) = u_j(t) + k_p e_j(t + lead), then Q."""
        return cls(as_float(kp, "kp"), Q, lead=lead, q_zero_phase=q_zero_phase, u_max=u_max)

    @classmethod
    def pd_type(
        cls,
        kp: float,
        kd: float,
        *,
        lead: int = 0,
        Q: Any = None,
        q_zero_phase: bool | ZeroPhaseOrder = True,
        u_max: float | None = None,
    ) -> FilteredILC:
        """PD-type ILC, the law of the MathWorks Simulink "Iterative Learning Control" block
        (model-free configuration): L(z) = k_p + k_d (1 − z⁻¹) = ((k_p + k_d) z − k_d) / z
        (eq. P1 of ``rust/filters/update.rs``, whose coefficients this uses), i.e.
        u_{j+1}(t) = u_j(t) + k_p E_j(t + lead) + k_d (E_j(t + lead) − E_j(t + lead − 1)), then Q.
        The block's γ_p, γ_d are k_p, k_d; its e_k(t + 1) is E_j(t) here (``lead=0``)."""
        num, den = _core.pd_filter(as_float(kp, "kp"), as_float(kd, "kd"))
        return cls((num, den), Q, lead=lead, q_zero_phase=q_zero_phase, u_max=u_max)

    def _fields(self) -> tuple[Any, ...]:
        return (self.L, self.Q, self.lead, self.q_zero_phase, self.u_max)

    def _core_law(self, constants: Constants | None) -> _core.Law:
        return _core.Law.filtered(self.L, self.lead, self.Q, self._q_mode(), self.u_max)


@dataclass(frozen=True, eq=False)
class InverseModelILC(_QFiltered):
    """Inverse-model ILC (Harte, Hätönen & Owens, Int. J. Control 78(8), 2005; eq. I1 of
    ``rust/filters/inverse.rs``):

    U_{j+1} = Q (U_j + γ G⁻¹ E_j),   γ = ``gain`` > 0,

    with the model's lifted inverse applied by recursion in O(N n²) (no dense solve). With the
    exact model and no Q, E_{j+1} = (1 − γ) E_j: monotone for 0 < γ < 2. A non-minimum-phase
    model (a zero of z^l G(z) on or outside the unit circle) is refused with an error naming
    ``model``: its exact inverse grows exponentially along the horizon; use
    :class:`GradientILC`, :class:`NormOptimalILC` or a run-in. Needs a single-input
    single-output state-space model; ``Q`` as in :class:`FilteredILC`."""

    gain: float = 1.0
    Q: FilterLike | None = None
    q_zero_phase: bool | ZeroPhaseOrder = field(default=True, kw_only=True)
    u_max: float | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        _set(self, "gain", as_float(self.gain, "gain"))
        self._check_q()
        _set(self, "u_max", as_optional_float(self.u_max, "u_max"))
        self._core_law(None)

    def _fields(self) -> tuple[Any, ...]:
        return (self.gain, self.Q, self.q_zero_phase, self.u_max)

    def _core_law(self, constants: Constants | None) -> _core.Law:
        return _core.Law.inverse_model(self.gain, self.Q, self._q_mode(), self.u_max)


@dataclass(frozen=True, eq=False)
class GradientILC(_SampleWeights, _QFiltered):
    """Fixed-step gradient ILC (Owens, "Iterative Learning Control", Springer 2016, ch. 7; the
    gradient law of IterativeLearningControl2.jl and of the MathWorks block's model-based mode;
    eq. G1 of ``rust/filters/gradient.rs``):

    U_{j+1} = Q (U_j + β Gᵀ E_j),   β = ``step`` > 0,

    beside :class:`GradientPOILC`, which chooses β each trial. Without Q, E_{j+1} = (I − β GGᵀ)
    E_j: monotone in the 2-norm for 0 < β < 2 / ‖G‖² (S² of :func:`poilc_rs.spectral_bounds`),
    for any numbers of inputs and outputs; a ``Q`` (as in :class:`FilteredILC`) needs a
    single-input single-output model. The step is recorded as β.

    ``error_weight`` Q_t ≥ 0 and ``change_weight`` R_t > 0 (keywords; each None, a number or an
    (N,) array, one value per sample and the same on every channel; note that ``Q`` here is the Q
    *filter*) replace Gᵀ by the weighted adjoint G* = R⁻¹ Gᵀ Q (eq. W2):

    U_{j+1} = Q (U_j + β R⁻¹ Gᵀ Q_e E_j)   (eq. W3 of ``rust/filters/weights.rs``),

    Q_e the diagonal error weight: samples with Q_t = 0 (a run-in window, see
    :func:`poilc_rs.with_run_in`) do not count, R_t scales the step per sample. Without Q filter
    the update is monotone in ‖·‖_Q for 0 < β < 2 / ‖G‖²_{R→Q}."""

    step: float
    Q: FilterLike | None = None
    q_zero_phase: bool | ZeroPhaseOrder = field(default=True, kw_only=True)
    u_max: float | None = field(default=None, kw_only=True)
    error_weight: float | FloatArray | None = field(default=None, kw_only=True)
    change_weight: float | FloatArray | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        _set(self, "step", as_float(self.step, "step"))
        self._check_q()
        _set(self, "u_max", as_optional_float(self.u_max, "u_max"))
        self._check_weights()
        self._core_law(None)

    def _fields(self) -> tuple[Any, ...]:
        return (self.step, self.Q, self.q_zero_phase, self.u_max, *self._weight_fields())

    def _core_law(self, constants: Constants | None) -> _core.Law:
        return _core.Law.gradient_fixed(
            self.step, self.Q, self._q_mode(), self.u_max, self.error_weight, self.change_weight
        )


ModelFreeMethodName = Literal["gradient", "conjugate-gradient"]
"""The search of :class:`ModelFreeILC` (``_core.MODEL_FREE_METHODS``)."""


@dataclass(frozen=True, eq=False)
class ModelFreeILC(_SampleWeights):
    """Model-free (experiment-based) ILC (eqs. M1–M3 of ``rust/filters/model_free.rs``): the
    gradient g_j = Gᵀ E_j is *measured*, as the time reversal of the plant's response to the
    time-reversed error (Gᵀ = R G R for a time-invariant plant, eq. G2), by an extra experiment:

    * ``method="gradient"``, ``step=β``: U_{j+1} = U_j + β g_j (1 experiment; with the plant as
      model, :class:`GradientILC` (β));
    * ``method="gradient"``, ``step=None``: the optimal step α = ‖g_j‖² / ‖G g_j‖², G g_j measured
      by a second experiment (with the plant as model, :class:`GradientPOILC` (w = 0));
    * ``method="conjugate-gradient"`` (``step=None``): Owens' conjugate-gradient ILC,
      p_j = g_j + (‖g_j‖²/‖g_{j−1}‖²) p_{j−1}, α = ⟨g_j, p_j⟩ / ‖G p_j‖² (2 experiments).

    In :func:`poilc_rs.run_trials` the experiments run on ``plant`` (the true system), never on
    the model, and ``history.experiments`` counts them per update. Each experiment starts from the
    trials' initial state and has its free response removed (y(u_j + δ) − y(u_j) = G δ for a
    linear plant). Needs a time-invariant single-input single-output plant. A noise that
    repeats every run (:class:`FixedNoise`, ``GaussianNoise(same_every_trial=True)``, a
    :class:`SinusoidNoise` with ``phase_step=0``) cancels in the differences; a
    :class:`GaussianNoise` that changes between runs gets a draw of its own for every experiment
    (eq. N1 of ``rust/noise.rs``), enters the measured gradient reversed and unfiltered and
    biases the optimal step's denominator ‖G p‖² upward by 2σ²N (eq. M5); a :class:`TrialNoise`
    or a moving sinusoid is refused. The :class:`Learner` asks for the experiments one at a time
    (``Learner.next_experiment``: ``"trial"``, ``"adjoint"``, ``"step"``) and removes the free
    response by subtracting the trial's output.

    ``error_weight`` Q_t ≥ 0 and ``change_weight`` R_t > 0 (keywords, as in
    :class:`GradientILC`): the measured direction becomes g_j = R⁻¹ · rev(G · rev(Q E_j))
    (eq. W5 of ``rust/filters/weights.rs``: the experiment's input is the reversed *weighted*
    error), and the optimal and conjugate-gradient steps use ‖g‖²_R, ‖G p‖²_Q and ⟨g, p⟩_R
    (eq. W6); with the plant as model, :class:`GradientILC` and :class:`GradientPOILC` (w = 0)
    with the same weights."""

    step: float | None = None
    method: ModelFreeMethodName = "gradient"
    u_max: float | None = None
    error_weight: float | FloatArray | None = field(default=None, kw_only=True)
    change_weight: float | FloatArray | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        _set(self, "step", as_optional_float(self.step, "step"))
        _set(self, "u_max", as_optional_float(self.u_max, "u_max"))
        self._check_weights()
        self._core_law(None)

    def _fields(self) -> tuple[Any, ...]:
        return (self.step, self.method, self.u_max, *self._weight_fields())

    def _core_law(self, constants: Constants | None) -> _core.Law:
        return _core.Law.model_free(self.step, self.method, self.u_max, self.error_weight, self.change_weight)


def _limit(value: Any, name: str, weight: bool = False) -> float | FloatArray | None:
    """A weight or limit of :class:`ConstrainedILC`: None, a number, or a read-only non-empty
    float64 array of 1 or 2 dimensions (a weight also (N, k, k); ±inf allowed for "no limit
    here"). ``TypeError`` naming ``name`` for non-real data, ``ValueError`` for another shape;
    the values and their lengths are the core's to check."""
    if value is None:
        return None
    if np.ndim(value) == 0:
        return as_float(value, name)
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name}: expected a number or an array of real numbers, got a string")
    array = np.asarray(value)
    if array.dtype.kind not in "fiu":
        raise TypeError(f"{name}: expected real numbers, got dtype {array.dtype}")
    three = weight and array.ndim == 3 and array.shape[1] == array.shape[2]
    if not (array.ndim in (1, 2) or three) or array.size == 0:
        forms = ", a (k, k) matrix or (N, k, k) matrices" if weight else ""
        raise ValueError(
            f"{name}: expected a number, a non-empty 1-D array (one value per sample, or per channel), "
            f"a 2-D (N, k) array (one per sample and channel){forms}, got shape {array.shape}"
        )
    array = np.array(array, dtype=np.float64)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class ConstrainedILC(_ArrayFields):
    """Constrained ILC: U_{j+1} = U_j + Δ with Δ the minimiser of

    J(Δ) = ‖E_j − G Δ‖²_Q + ‖Δ‖²_R + q ‖U_j + Δ‖²   (eq. C1 of ``rust/constrained/mod.rs``)

    subject to ``u_min`` ≤ U_{j+1} ≤ ``u_max``, |U_{j+1}(t+1) − U_{j+1}(t)| ≤ ``du_max`` and
    ``y_min`` ≤ Y_j + G Δ ≤ ``y_max`` (the model's prediction of the next output from the
    measured Y_j), q = ``input_weight``. Solved exactly each trial by the Rust core's
    structured interior-point method on the state-space form of the model (each Newton step a
    Riccati recursion, O(N n³) a trial, eqs. R1–R7 of ``rust/constrained/riccati.rs``), its
    answer polished on the active set (eq. R8); Clarabel on the sparse KKT system answers when
    that method gives up, and certifies infeasible limits. For a model with several inputs or
    outputs every trial is solved by Clarabel on the sparse KKT system of the state-space QP
    (eq. C3; the structured method is single-input single-output). With every limit inactive it
    is :class:`NormOptimalILC`'s update with the same Q, R and ``input_weight``.

    Signals of a model with m inputs and p outputs are (N, m) and (N, p) arrays (the library's
    time-major convention); the norms are ‖E‖²_Q = Σ_t E(t)ᵀ Q_t E(t) and ‖Δ‖²_R likewise.

    Parameters
    ----------
    Q : float, (N,), (N, p), (p, p) or (N, p, p) array, default 1.0
        Error weight Q_t ⪰ 0: a number (times I), one number per sample (times I; a run-in window
        may be 0), one entry per sample and output (a diagonal Q_t), a constant symmetric positive
        semidefinite p×p matrix, or one per sample (the forms of :class:`NormOptimalILC`). A
        square (p, p) array is the matrix, also when N = p.
    R : float, (N,), (N, m), (m, m) or (N, m, m) array, default 1.0
        Change weight R_t ⪰ 0 in the same forms, with R_t + ``input_weight`` I positive definite
        at every sample.
    input_weight : float, default 0.0
        q ≥ 0, the weight of ‖U_{j+1}‖².
    u_min, u_max : float, (m,), (N,) or (N, m) array or None, default None
        Input limits (None, or ∓inf entries, for none); u_min ≤ u_max entry by entry. A 1-D array
        is one value per input (m > 1) or per sample (m = 1).
    du_max : float, (m,), (N − 1,) or (N − 1, m) array or None, default None
        Rate limit ≥ 0 on |U_{j+1}(t+1) − U_{j+1}(t)|, input by input.
    y_min, y_max : float, (p,), (N,) or (N, p) array or None, default None
        Limits of the predicted output Y_j + G Δ, output by output.

    Notes
    -----
    Unlike the ``u_max`` of the other laws, which clips the unconstrained update, nothing is
    clipped here: the limits are constraints of the QP. When they cannot all be met (output
    limits the input limits cannot reach, say) the run stops with reason ``"infeasible"``,
    ``TrialHistory.message`` names the limits involved (with their input or output channel when
    there are several) and the samples, and the last input, which met them, is kept; the
    :class:`~poilc_rs.Learner` leaves its input unchanged and says so in its record. The output
    limits hold for the model's prediction; with plant mismatch or noise the measured output may
    still cross them. Time-invariant state-space models only (a StateSpace or
    ``LiftedOperator.from_plant``); lengths and channel counts are checked against the model when
    the law runs. ``history.cost`` is J of (C1) at each new input.
    """

    Q: float | FloatArray = 1.0
    R: float | FloatArray = 1.0
    input_weight: float = field(default=0.0, kw_only=True)
    u_min: float | FloatArray | None = field(default=None, kw_only=True)
    u_max: float | FloatArray | None = field(default=None, kw_only=True)
    du_max: float | FloatArray | None = field(default=None, kw_only=True)
    y_min: float | FloatArray | None = field(default=None, kw_only=True)
    y_max: float | FloatArray | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        for name in ("Q", "R"):
            if getattr(self, name) is None:
                raise TypeError(f"{name}: expected a number or an (N,) array, got None")
        _set(self, "input_weight", as_float(self.input_weight, "input_weight"))
        for name in ("Q", "R", "u_min", "u_max", "du_max", "y_min", "y_max"):
            _set(self, name, _limit(getattr(self, name), name, weight=name in ("Q", "R")))
        self._core_law(None)

    def _fields(self) -> tuple[Any, ...]:
        return (self.Q, self.R, self.input_weight, self.u_min, self.u_max, self.du_max, self.y_min, self.y_max)

    def _core_law(self, constants: Constants | None) -> _core.Law:
        return _core.Law.constrained(
            self.Q,
            self.R,
            self.input_weight,
            self.u_min,
            self.u_max,
            self.du_max,
            self.y_min,
            self.y_max,
        )


Law = (
    PTypeILC
    | OwensFengPOILC
    | AdaptiveWeightPOILC
    | GradientPOILC
    | NormOptimalILC
    | FilteredILC
    | InverseModelILC
    | GradientILC
    | ModelFreeILC
    | ConstrainedILC
)
LAW_TYPES = (
    PTypeILC,
    OwensFengPOILC,
    AdaptiveWeightPOILC,
    GradientPOILC,
    NormOptimalILC,
    FilteredILC,
    InverseModelILC,
    GradientILC,
    ModelFreeILC,
    ConstrainedILC,
)
FILTER_LAW_TYPES = (FilteredILC, InverseModelILC, GradientILC)
"""The laws of the form U_{j+1} = Q (U_j + L E_j) (eq. F1)."""


def check_law(law: Any) -> Law:
    """``law`` if it is one of the law classes, else ``TypeError``."""
    if not isinstance(law, LAW_TYPES):
        names = ", ".join(t.__name__ for t in LAW_TYPES)
        raise TypeError(f"law: expected one of {names}, got {type(law).__name__}")
    return law


def _number(value: Any, name: str) -> float:
    return as_float(getattr(value, "estimate", value), name)


def as_constants(bounds: Any) -> Constants:
    """(S², λ_max(G+Gᵀ), λ_min(G+Gᵀ)) from a tuple or an object with ``.s2``, ``.lambda_max``,
    ``.lambda_min`` (each a number or an object with ``.estimate``), checked by the core (all
    finite, S² > 0, λ_min ≤ λ_max)."""
    if isinstance(bounds, (tuple, list)):
        if len(bounds) != 3:
            raise ValueError(f"bounds: expected (s2, lambda_max, lambda_min), got {len(bounds)} values")
        s2, lmax, lmin = (_number(v, "bounds") for v in bounds)
    elif all(hasattr(bounds, k) for k in ("s2", "lambda_max", "lambda_min")):
        s2 = _number(bounds.s2, "bounds.s2")
        lmax = _number(bounds.lambda_max, "bounds.lambda_max")
        lmin = _number(bounds.lambda_min, "bounds.lambda_min")
    else:
        raise TypeError(
            f"bounds: expected (s2, lambda_max, lambda_min) or an object with s2, lambda_max, "
            f"lambda_min, got {type(bounds).__name__}"
        )
    checked = _core.PlantConstants(s2, lmax, lmin)
    return checked.s2, checked.lambda_max, checked.lambda_min


def dense_constants(G: np.ndarray) -> tuple[float, float, float]:
    """(S², λ_max, λ_min) of a dense G by ``numpy.linalg`` (small N only)."""
    s2 = float(np.linalg.svd(G, compute_uv=False)[0] ** 2)
    eig = np.linalg.eigvalsh(G + G.T)
    return s2, float(eig[-1]), float(eig[0])


def adaptive_f(bounds: Any, phi_sign: Any) -> float:
    """F_{j+1} of eq. 28: sign(−Φ_j) λ_max{−(G+Gᵀ) sign(−Φ_j)}, i.e. −λ_min(G+Gᵀ) for Φ_j < 0
    and −λ_max(G+Gᵀ) for Φ_j > 0. ``phi_sign`` is Φ_j (or just its sign). Raises ``ValueError``
    naming ``phi`` for Φ_j = 0 or not finite, and ``FloatingPointError`` when the result is 0
    (the paper's F_j ≠ 0)."""
    _, lmax, lmin = as_constants(bounds)
    return float(_core.adaptive_f_core(lmax, lmin, as_float(phi_sign, "phi_sign")))


__all__ = [
    "FILTER_LAW_TYPES",
    "AdaptiveWeightPOILC",
    "ConstrainedILC",
    "FilteredILC",
    "GradientILC",
    "GradientPOILC",
    "InverseModelILC",
    "ModelFreeILC",
    "NormOptimalILC",
    "OwensFengPOILC",
    "PTypeILC",
    "ZeroPhaseOrder",
    "adaptive_f",
    "as_constants",
    "check_law",
    "dense_constants",
]
