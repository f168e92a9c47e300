"""poilc_rs: parameter-optimal iterative learning control on lifted linear systems.

A Rust core (``poilc_rs._core``) behind a small typed NumPy API, implementing Yahyazadeh &
Ranjbar Noei, "High-performance tracking of high-speed supercavitating vehicles with uncertain
parameters using novel parameter-optimal iterative learning control", Robotica (2014).
``poilc_rs.reference`` holds a plain NumPy transcription of every algorithm for cross-checks.
"""

from . import reference
from ._core import __version__
from .laws import AdaptiveWeightPOILC, GradientPOILC, NormOptimalILC, OwensFengPOILC, PTypeILC, adaptive_f
from .lifted import DENSE_MAX_DIM, LiftedOperator
from .noise import FixedNoise, GaussianNoise, SinusoidNoise, TrialNoise
from .plant import StateSpace
from .spectral import (
    Bracket,
    SpectralBounds,
    UncertaintyMeasure,
    perturb_plant,
    singular_values_above,
    spectral_bounds,
    symmetric_part_inertia,
    toeplitz_inertia,
    uncertainty_column,
    uncertainty_measure,
)
from .trials import Learner, TrialHistory, run_trials
from .sweeps import Perturbations, SweepResult, box_vertices, grid, random_box, sweep

from . import hssv  # noqa: E402  (the section-5 vehicle model; needs StateSpace)

__all__ = [
    "DENSE_MAX_DIM",
    "AdaptiveWeightPOILC",
    "Bracket",
    "FixedNoise",
    "GaussianNoise",
    "GradientPOILC",
    "Learner",
    "Perturbations",
    "SweepResult",
    "LiftedOperator",
    "NormOptimalILC",
    "OwensFengPOILC",
    "PTypeILC",
    "SinusoidNoise",
    "SpectralBounds",
    "StateSpace",
    "TrialHistory",
    "TrialNoise",
    "UncertaintyMeasure",
    "__version__",
    "adaptive_f",
    "box_vertices",
    "grid",
    "hssv",
    "perturb_plant",
    "random_box",
    "reference",
    "run_trials",
    "spectral_bounds",
    "sweep",
    "toeplitz_inertia",
    "symmetric_part_inertia",
    "singular_values_above",
    "uncertainty_column",
    "uncertainty_measure",
]
