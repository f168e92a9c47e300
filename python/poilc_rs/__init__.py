"""poilc_rs: parameter-optimal iterative learning control on lifted linear systems.

A Rust core (``poilc_rs._core``) behind a small typed NumPy API, implementing Yahyazadeh &
Ranjbar Noei, "High-performance tracking of high-speed supercavitating vehicles with uncertain
parameters using novel parameter-optimal iterative learning control", Robotica (2014).
``poilc_rs.reference`` holds a plain NumPy transcription of every algorithm for cross-checks.
"""

from . import hssv, reference, sweeps, uncertainty
from ._core import __version__
from ._history import StopReason
from ._run_in import RunIn, with_run_in
from ._types import SystemLike, TransferFunctionLike
from .analysis import Convergence, FrequencyCheck, LiftedBound, convergence
from .laws import (
    AdaptiveWeightPOILC,
    ConstrainedILC,
    FilteredILC,
    GradientILC,
    GradientPOILC,
    InverseModelILC,
    ModelFreeILC,
    NormOptimalILC,
    OwensFengPOILC,
    PTypeILC,
    adaptive_f,
)
from .lifted import DENSE_MAX_DIM, LiftedOperator, UnstablePlantWarning
from .noise import FixedNoise, GaussianNoise, SinusoidNoise, TrialNoise
from .plant import StateSpace, TimeVaryingStateSpace
from .spectral import (
    Bracket,
    NormBounds,
    SpectralBounds,
    s2_bounds,
    singular_values_above,
    spectral_bounds,
    symmetric_part_inertia,
    toeplitz_inertia,
)
from .sweeps import SweepResult, sweep
from .trials import ExperimentKind, Learner, MisalignedMeasurementWarning, TrialHistory, align_measurement, run_trials
from .uncertainty import (
    Perturbations,
    UncertaintyMeasure,
    box_vertices,
    grid,
    perturb_plant,
    random_box,
    uncertainty_column,
    uncertainty_measure,
)

__all__ = [
    "DENSE_MAX_DIM",
    "AdaptiveWeightPOILC",
    "Bracket",
    "ConstrainedILC",
    "Convergence",
    "ExperimentKind",
    "FilteredILC",
    "FixedNoise",
    "FrequencyCheck",
    "GaussianNoise",
    "GradientILC",
    "GradientPOILC",
    "InverseModelILC",
    "Learner",
    "LiftedBound",
    "LiftedOperator",
    "MisalignedMeasurementWarning",
    "ModelFreeILC",
    "NormBounds",
    "NormOptimalILC",
    "OwensFengPOILC",
    "PTypeILC",
    "Perturbations",
    "RunIn",
    "SinusoidNoise",
    "SpectralBounds",
    "StateSpace",
    "StopReason",
    "SweepResult",
    "SystemLike",
    "TimeVaryingStateSpace",
    "TransferFunctionLike",
    "TrialHistory",
    "TrialNoise",
    "UncertaintyMeasure",
    "UnstablePlantWarning",
    "__version__",
    "adaptive_f",
    "align_measurement",
    "box_vertices",
    "convergence",
    "grid",
    "hssv",
    "perturb_plant",
    "random_box",
    "reference",
    "run_trials",
    "s2_bounds",
    "singular_values_above",
    "spectral_bounds",
    "sweep",
    "sweeps",
    "symmetric_part_inertia",
    "toeplitz_inertia",
    "uncertainty",
    "uncertainty_column",
    "uncertainty_measure",
    "with_run_in",
]
