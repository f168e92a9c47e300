"""Type stubs of the compiled core (poilc_rs._core). Use the public API in poilc_rs instead.

Mirrors the pyo3 binding in rust/python/*.rs; ``tests/test_stubs.py`` checks it against the
built module with ``mypy.stubtest``. Array arguments must be float64 NumPy arrays (vectors
contiguous and 1-D, plant matrices 2-D, time-varying plants 3-D) (the binding does not convert lists or other dtypes; non-contiguous arrays raise
TypeError). Core errors map to ValueError (bad argument), MemoryError (too large) and
FloatingPointError (numerical failure).
"""

from typing import Any, Literal, TypeAlias, TypedDict, final

import numpy as np
from numpy.typing import NDArray

_F: TypeAlias = NDArray[np.float64]
# 2-D (matrices) and 3-D (one matrix per sample) float64 arrays.
_M: TypeAlias = NDArray[np.float64]
_T3: TypeAlias = NDArray[np.float64]
# The enums of rust/python/convert.rs, by their names; a name outside these is a ValueError
# naming the argument, a non-string a TypeError.
_Psi: TypeAlias = Literal["norm", "model"]
_FSign: TypeAlias = Literal["printed", "flipped"]
_F0Rule: TypeAlias = Literal["-lambda_max", "-lambda_min"]
_SpectralMethod: TypeAlias = Literal["auto", "dense", "matrix-free"]
_MarkovMethod: TypeAlias = Literal["fft", "dense"]
_OperatorMethod: TypeAlias = Literal["recursion", "fft", "dense"]
_TimeVaryingMethod: TypeAlias = Literal["recursion", "dense"]
_Definiteness: TypeAlias = Literal["positive", "negative", "indefinite", "undetermined"]
_InertiaMethod: TypeAlias = Literal["state-space", "levinson", "none"]
_StopReason: TypeAlias = Literal["trials", "tol", "zero_error", "f_zero", "diverged", "infeasible"]
_Simulation: TypeAlias = Literal["auto", "sequential", "chunked"]
_Domain: TypeAlias = Literal["continuous", "discrete"]
_QMode: TypeAlias = Literal["causal", "forward-backward", "backward-forward"]
_ModelFreeMethod: TypeAlias = Literal["gradient", "conjugate-gradient"]
_Certificate: TypeAlias = Literal["counted", "product", "triangle"]

__all__ = [
    "AUTO_DENSE_MAX_DIM",
    "CERTIFICATES",
    "CERTIFICATE_RTOL",
    "CHUNKED_MIN_SAMPLES",
    "DEFAULT_INERTIA_MAX_DIM",
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_SPECTRAL_TOL",
    "DEFINITENESS_NAMES",
    "DENSE_MAX_DIM",
    "DIVERGENCE_FACTOR",
    "F0_RULES",
    "F_SIGN_NAMES",
    "INERTIA_METHODS",
    "MARKOV_METHODS",
    "MAX_PERTURBATIONS",
    "MODEL_FREE_METHODS",
    "MU_COMPUTED",
    "MU_FAILED",
    "MU_NOT_REQUESTED",
    "MU_STATUS_NAMES",
    "OPERATOR_METHODS",
    "PERTURBATION_DOMAINS",
    "PSI_NAMES",
    "Q_MODES",
    "RELATIVE_DEGREE_RTOL",
    "SIMULATIONS",
    "SPECTRAL_METHODS",
    "STOP_REASONS",
    "SWEEP_BATCH_RUNS",
    "SWEEP_COLUMNS",
    "SWEEP_STOP_NAMES",
    "THEOREM2_MU_BOUND",
    "TIME_VARYING_METHODS",
    "Bracket",
    "Law",
    "Learner",
    "LiftedOperator",
    "Noise",
    "NormBounds",
    "Plant",
    "PlantConstants",
    "SpectralBounds",
    "SpectralOptions",
    "Sweep",
    "TimeVaryingPlant",
    "__version__",
    "adaptive_f_core",
    "box_vertices",
    "constrained_update",
    "grid",
    "lifted_convergence",
    "norm_optimal_update",
    "pd_filter",
    "perturb_matrices",
    "perturb_plant",
    "random_box",
    "run_trials_core",
    "s2_bounds",
    "singular_values_above",
    "spectral_bounds",
    "symmetric_part_inertia",
    "toeplitz_inertia",
    "uncertainty_column_from_markov",
    "uncertainty_column_from_plants",
    "uncertainty_measure",
]

# rust/python/mod.rs
DENSE_MAX_DIM: int
RELATIVE_DEGREE_RTOL: float
__version__: str

# rust/python/convert.rs: the names of each enum, in the core's order
PSI_NAMES: tuple[_Psi, ...]
F_SIGN_NAMES: tuple[_FSign, ...]
F0_RULES: tuple[_F0Rule, ...]
SPECTRAL_METHODS: tuple[_SpectralMethod, ...]
MARKOV_METHODS: tuple[_MarkovMethod, ...]
OPERATOR_METHODS: tuple[_OperatorMethod, ...]
TIME_VARYING_METHODS: tuple[_TimeVaryingMethod, ...]
DEFINITENESS_NAMES: tuple[_Definiteness, ...]
INERTIA_METHODS: tuple[_InertiaMethod, ...]
STOP_REASONS: tuple[_StopReason, ...]
SIMULATIONS: tuple[_Simulation, ...]
CHUNKED_MIN_SAMPLES: int
CERTIFICATES: tuple[_Certificate, ...]
PERTURBATION_DOMAINS: tuple[_Domain, ...]
Q_MODES: tuple[_QMode, ...]
MODEL_FREE_METHODS: tuple[_ModelFreeMethod, ...]

# rust/python/spectral.rs
AUTO_DENSE_MAX_DIM: int
DEFAULT_INERTIA_MAX_DIM: int
DEFAULT_MAX_ITERATIONS: int
DEFAULT_SPECTRAL_TOL: float

# rust/python/laws.rs
DIVERGENCE_FACTOR: float
CERTIFICATE_RTOL: float

# rust/python/plant.rs
@final
class Plant:
    """A discrete plant (eq. 3) with m inputs and p outputs: 2-D A (n×n), B (n×m), C (p×n), D (p×m)."""

    def __new__(cls, a: _M, b: _M, c: _M, d: _M, dt: float | None = None) -> Plant: ...
    @staticmethod
    def from_continuous(a: _M, b: _M, c: _M, d: _M, dt: float) -> Plant: ...
    def matrices(self) -> tuple[_M, _M, _M, _M]: ...
    @property
    def dt(self) -> float | None: ...
    def relative_degree(self) -> int: ...
    def markov_parameters(self, n: int) -> _F: ...
    def free_response(self, x0: _F, n: int) -> _F: ...
    def simulate(self, u: _F, x0: _F) -> _F: ...

@final
class TimeVaryingPlant:
    """A discrete time-varying plant: 3-D A (T, n, n), B (T, n, m), C (T, p, n), D (T, p, m)."""

    def __new__(cls, a: _T3, b: _T3, c: _T3, d: _T3, dt: float | None = None) -> TimeVaryingPlant: ...
    @property
    def dt(self) -> float | None: ...
    def relative_degree(self) -> int: ...
    def horizon(self) -> int: ...
    def free_response(self, x0: _F) -> _F: ...
    def simulate(self, u: _F, x0: _F) -> _F: ...

# rust/python/lifted.rs (no constructor: build with from_plant / from_time_varying / from_markov)
@final
class LiftedOperator:
    @staticmethod
    def from_plant(plant: Plant, n: int) -> LiftedOperator: ...
    @staticmethod
    def from_time_varying(plant: TimeVaryingPlant, method: _TimeVaryingMethod) -> LiftedOperator: ...
    @staticmethod
    def from_markov(g: _F, method: _MarkovMethod, outputs: int = 1, inputs: int = 1) -> LiftedOperator: ...
    @property
    def horizon(self) -> int: ...
    @property
    def inputs(self) -> int: ...
    @property
    def outputs(self) -> int: ...
    @property
    def time_varying(self) -> bool: ...
    @property
    def method(self) -> _OperatorMethod: ...
    def markov_parameters(self) -> _F | None: ...
    def matvec(self, x: _F) -> _F: ...
    def rmatvec(self, x: _F) -> _F: ...
    def to_dense(self) -> NDArray[np.float64]: ...

# rust/python/spectral.rs
@final
class SpectralOptions:
    """Checked when made (tol in (0, 1), max_iterations > 0, an even symbol_grid) and against N
    when used (symbol_grid ≥ N)."""

    def __new__(
        cls,
        method: _SpectralMethod = ...,
        tol: float = ...,
        max_iterations: int = ...,
        inertia_max_dim: int = ...,
        symbol_grid: int | None = None,
    ) -> SpectralOptions: ...
    def check(self, n: int) -> None: ...
    def method_for(self, n: int) -> Literal["dense", "matrix-free"]: ...
    @property
    def method(self) -> _SpectralMethod: ...
    @property
    def tol(self) -> float: ...
    @property
    def max_iterations(self) -> int: ...
    @property
    def inertia_max_dim(self) -> int: ...
    @property
    def symbol_grid(self) -> int | None: ...

@final
class Bracket:
    """An estimate with a bracket ``[lower, upper]`` that contains the exact value."""

    def __new__(cls, estimate: float, lower: float, upper: float) -> Bracket: ...
    @property
    def estimate(self) -> float: ...
    @property
    def lower(self) -> float: ...
    @property
    def upper(self) -> float: ...
    @property
    def width(self) -> float: ...
    def __contains__(self, key: float, /) -> bool: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class SpectralBounds:
    """Spectral bounds of the lifted plant G (eq. 14); see rust/python/spectral.rs."""

    def __new__(
        cls,
        *,
        s2: Bracket,
        lambda_max: Bracket,
        lambda_min: Bracket,
        definiteness: _Definiteness,
        method: _SpectralMethod,
        operator_applications: int,
        inertia_method: _InertiaMethod,
        inertia_counts: int,
        negative_eigenvalues: int | None,
        zero_shift: float = 0.0,
    ) -> SpectralBounds: ...
    @property
    def s2(self) -> Bracket: ...
    @property
    def lambda_max(self) -> Bracket: ...
    @property
    def lambda_min(self) -> Bracket: ...
    @property
    def definiteness(self) -> _Definiteness: ...
    @property
    def method(self) -> _SpectralMethod: ...
    @property
    def operator_applications(self) -> int: ...
    @property
    def inertia_method(self) -> _InertiaMethod: ...
    @property
    def inertia_counts(self) -> int: ...
    @property
    def negative_eigenvalues(self) -> int | None: ...
    @property
    def zero_shift(self) -> float: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class NormBounds:
    """S² of any lifted G with how it was computed; see rust/python/spectral.rs."""

    @property
    def s2(self) -> Bracket: ...
    @property
    def method(self) -> _SpectralMethod: ...
    @property
    def operator_applications(self) -> int: ...
    @property
    def inertia_method(self) -> _InertiaMethod: ...
    @property
    def inertia_counts(self) -> int: ...
    def __eq__(self, value: object, /) -> bool: ...

def spectral_bounds(op: LiftedOperator, options: SpectralOptions) -> SpectralBounds: ...
def s2_bounds(op: LiftedOperator, options: SpectralOptions) -> NormBounds: ...
def toeplitz_inertia(t: _F, sigma: float) -> tuple[int, float]:
    """(number of eigenvalues below the shift, the shift used)."""

def symmetric_part_inertia(op: LiftedOperator, sigma: float) -> tuple[int, float, Literal["state-space", "levinson"]]:
    """(eigenvalues of G + Gᵀ below the shift, the shift used, "state-space" or "levinson")."""

def singular_values_above(op: LiftedOperator, gamma: float) -> tuple[int, float]:
    """(singular values of G above γ, the γ used)."""

def uncertainty_column_from_plants(nominal: Plant, perturbed: Plant, n: int) -> _F: ...
def uncertainty_column_from_markov(g: _F, g_perturbed: _F) -> _F: ...
def uncertainty_measure(p: _F, options: SpectralOptions) -> tuple[Bracket, int, Literal["dense", "matrix-free"]]:
    """(‖P‖² with its bracket, operator applications, the method used)."""

# rust/python/norm_optimal.rs
def norm_optimal_update(
    plant: Plant | Any,  # a Plant or a TimeVaryingPlant
    u: _F,
    e: _F,
    w: float = 1.0,
    input_weight: float = 0.0,
    *,
    Q: float | _F | None = None,
    R: float | _F | None = None,
) -> _F:
    """(GᵀQG + R + ρI) u_next = (GᵀQG + R) u + GᵀQ e (R = w I, Q = I when None); u, e flat,
    time-major; Q, R scalar, (N,), (k, k) or (N, k, k)."""

# rust/python/constrained.rs
def constrained_update(
    plant: Plant,
    u: _F,
    e: _F,
    y: _F,
    Q: float | _F,
    R: float | _F,
    input_weight: float = 0.0,
    u_min: float | _F | None = None,
    u_max: float | _F | None = None,
    du_max: float | _F | None = None,
    y_min: float | _F | None = None,
    y_max: float | _F | None = None,
) -> dict[str, Any]: ...

# rust/python/laws.rs
@final
class PlantConstants:
    """S² > 0, λ_max ≥ λ_min of G + Gᵀ, all finite (checked)."""

    def __new__(cls, s2: float, lambda_max: float, lambda_min: float) -> PlantConstants: ...
    @property
    def s2(self) -> float: ...
    @property
    def lambda_max(self) -> float: ...
    @property
    def lambda_min(self) -> float: ...

@final
class Law:
    """A validated learning law; one constructor a law (rust/python/laws.rs)."""

    @staticmethod
    def ptype(gain: float, u_max: float | None = None) -> Law: ...
    @staticmethod
    def ptype_matrix(gain: _F, u_max: float | None = None) -> Law:
        """P-type with an (m, p) gain matrix Γ."""
    @staticmethod
    def owens_feng(w: float, u_max: float | None = None) -> Law: ...
    @staticmethod
    def gradient(
        w: float,
        u_max: float | None = None,
        error_weight: float | _F | None = None,
        change_weight: float | _F | None = None,
    ) -> Law:
        """β of (W4) with g = G* E_j (rust/filters/weights.rs); no weights: the unweighted law."""
    @staticmethod
    def norm_optimal(w: float, input_weight: float, u_max: float | None = None) -> Law: ...
    @staticmethod
    def norm_optimal_weighted(
        w: float, input_weight: float, q: _F | None = None, r: _F | None = None, u_max: float | None = None
    ) -> Law:
        """Q (error) and R (change) as 0-D, (N,), (k, k) or (N, k, k) arrays; None: Q = I, R = w I."""
    @staticmethod
    def constrained(
        Q: float | _F,
        R: float | _F,
        input_weight: float = 0.0,
        u_min: float | _F | None = None,
        u_max: float | _F | None = None,
        du_max: float | _F | None = None,
        y_min: float | _F | None = None,
        y_max: float | _F | None = None,
    ) -> Law:
        """Constrained ILC (eq. C1): weights as NormOptimalILC takes them or (N, k); limits 1-D or (N, k)."""
    @staticmethod
    def adaptive(
        w: float,
        psi: _Psi,
        f0: _F0Rule | float,
        f_sign: _FSign,
        constants: PlantConstants,
        u_max: float | None = None,
    ) -> Law: ...
    @staticmethod
    def model_free(
        step: float | None,
        method: _ModelFreeMethod,
        u_max: float | None = None,
        error_weight: float | _F | None = None,
        change_weight: float | _F | None = None,
    ) -> Law:
        """G* E_j (and G p) measured on the plant (eqs. M1–M3, W5–W6)."""
    @staticmethod
    def check_adaptive(
        w: float, psi: _Psi, f0: _F0Rule | float, f_sign: _FSign, u_max: float | None = None
    ) -> None: ...
    @staticmethod
    def filtered(
        l: tuple[_F, _F], lead: int, q: tuple[_F, _F] | None, q_mode: _QMode, u_max: float | None = None
    ) -> Law:
        """U_{j+1} = Q (U_j + L E_j), L = num/den advanced by lead (eqs. F1, L1–L4)."""
    @staticmethod
    def inverse_model(gain: float, q: tuple[_F, _F] | None, q_mode: _QMode, u_max: float | None = None) -> Law:
        """U_{j+1} = Q (U_j + γ G⁻¹ E_j) (eq. I1)."""
    @staticmethod
    def gradient_fixed(
        step: float,
        q: tuple[_F, _F] | None,
        q_mode: _QMode,
        u_max: float | None = None,
        error_weight: float | _F | None = None,
        change_weight: float | _F | None = None,
    ) -> Law:
        """U_{j+1} = Q (U_j + β G* E_j) with a fixed β (eqs. G1, W3)."""

@final
class Noise:
    """Measurement noise; values checked when made, shapes when used (rust/python/laws.rs)."""

    @staticmethod
    def none() -> Noise: ...
    @staticmethod
    def fixed(values: _F) -> Noise: ...
    @staticmethod
    def per_trial(values: _F, rows: int) -> Noise: ...
    @staticmethod
    def sinusoid(amplitude: float, frequency: float, phase: float, phase_step: float) -> Noise: ...
    @staticmethod
    def gaussian(variance: float, seed: int, same_every_trial: bool) -> Noise: ...
    @staticmethod
    def gaussian_channels(variances: _F, seed: int, same_every_trial: bool) -> Noise:
        """One variance per output channel (flat entry t·p + r gets variances[r])."""
    def check(self, n: int, trials: int, channels: int = 1) -> None: ...

class _TrialsResult(TypedDict):
    error_norm: _F
    beta: _F | None
    rho_squared: _F | None
    cost: _F | None
    f: _F | None
    psi: _F | None
    phi: _F | None
    ratio: _F
    lemma_held: list[bool] | None
    theorem_held: list[bool]
    stop: _StopReason
    final_input: _F
    final_output: _F
    final_error: _F
    outputs: _F | None
    experiments: list[int] | None
    message: str | None

def run_trials_core(
    model: LiftedOperator,
    plant: LiftedOperator,
    free_response: _F,
    reference: _F,
    law: Law,
    trials: int,
    u0: _F | None = None,
    noise: Noise | None = None,
    tol: float | None = None,
    record_outputs: bool = False,
    run_in: int = 0,
    simulation: _Simulation = ...,
) -> _TrialsResult: ...
def adaptive_f_core(lambda_max: float, lambda_min: float, phi: float) -> float:
    """F_{j+1} of eq. 28."""

def pd_filter(kp: float, kd: float) -> tuple[list[float], list[float]]:
    """(num, den) of the PD-type L(z) = ((k_p + k_d) z − k_d) / z (eq. P1)."""

class _StepRecord(TypedDict):
    error_norm: float
    f_zero: bool
    limits_infeasible: bool
    message: str | None
    beta: float | None
    rho_squared: float | None
    cost: float | None
    f: float | None
    psi: float | None
    phi: float | None
    experiment: Literal["trial", "adjoint", "step"]
    experiments: int | None

class _ModelFreeSnapshot(TypedDict):
    experiment: Literal["trial", "adjoint", "step"]
    trial_output: _F
    gradient: _F
    direction: _F
    previous_g2: float | None
    experiments: int

@final
class Learner:
    def __new__(cls, model: LiftedOperator, reference: _F, law: Law, u0: _F | None = None) -> Learner: ...
    def next_input(self) -> _F: ...
    @property
    def trial(self) -> int: ...
    @property
    def f_current(self) -> float: ...
    def update(self, measured_output: _F) -> _StepRecord: ...
    def restore(self, trial: int, input: _F, f_current: float) -> None: ...
    # "trial", "adjoint" or "step" (rust/trials.rs Experiment::name)
    @property
    def next_experiment(self) -> Literal["trial", "adjoint", "step"]: ...
    @property
    def experiments(self) -> int: ...
    def trial_input(self) -> _F: ...
    def saved_model_free(self) -> _ModelFreeSnapshot | None: ...
    def restore_model_free(
        self,
        experiment: str,
        trial_output: _F,
        gradient: _F,
        direction: _F,
        previous_g2: float | None,
        experiments: int,
    ) -> None: ...

# rust/python/sweep.rs
SWEEP_STOP_NAMES: tuple[str, ...]
# (name, NumPy dtype) of each column of a sweep table, in order
SWEEP_COLUMNS: list[tuple[str, str]]
# rows of one law a batch runs in the SIMD lanes of one core (rust/sweep.rs BATCH_RUNS)
SWEEP_BATCH_RUNS: int
MU_COMPUTED: int
MU_NOT_REQUESTED: int
MU_FAILED: int
MU_STATUS_NAMES: tuple[str, ...]

@final
class Sweep:
    """A validated sweep (rust/sweep.rs); ``deltas`` flat, 3 a perturbation."""

    def __new__(
        cls,
        model: Plant,
        continuous: Plant | None,
        reference: _F,
        x0: _F | None,
        laws: list[Law],
        deltas: _F,
        continuous_domain: NDArray[np.bool_],
        noise: Noise,
        seeds: list[int],
        trials: int,
        tol: float | None = None,
        disturbance: _F | None = None,
        mu: bool = False,
        mu_method: _SpectralMethod = ...,
        mu_tol: float = ...,
        mu_max_iterations: int = ...,
        run_in: int = 0,
    ) -> Sweep: ...
    @property
    def rows(self) -> int: ...
    def run(self, start: int, stop: int, threads: int | None = None) -> dict[str, Any]:
        """Columns of rows start..stop, plus "errors" and "mu_evaluations"."""

# rust/python/uncertainty.rs
MAX_PERTURBATIONS: int
THEOREM2_MU_BOUND: float

def perturb_plant(
    plant: Plant, delta: tuple[float, float, float], domain: _Domain, dt: float | None = None
) -> Plant: ...
def perturb_matrices(plant: Plant, delta: tuple[float, float, float]) -> Plant: ...
def grid(bounds: tuple[float, float, float], points: int) -> _F: ...
def box_vertices(bounds: tuple[float, float, float]) -> _F: ...
def random_box(bounds: tuple[float, float, float], count: int, seed: int) -> _F: ...

# rust/python/convergence.rs: ‖M‖₂ of eq. C1, or of eq. C3 for a norm-optimal law
def lifted_convergence(
    law: Law, model: Plant, plant: Plant, n: int, options: SpectralOptions
) -> tuple[Bracket, _Certificate, int, _InertiaMethod, int, int]: ...
