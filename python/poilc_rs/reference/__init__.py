"""``poilc_rs.reference``: a plain NumPy transcription of every algorithm of the library.

Dense matrices, written for clarity, not speed; the same names and signatures as the public
API. It is the oracle the tests compare the Rust core against, and it needs nothing from the
compiled extension.
"""

from . import convergence
from .constrained import constrained_update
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
from .lifted import LiftedOperator
from .norm_optimal import norm_optimal_update
from .plant import StateSpace, TimeVaryingStateSpace, block_lower_toeplitz, expm, lower_toeplitz
from .spectral import singular_values_above, spectral_bounds, symbol_bounds, symmetric_part_inertia, toeplitz_inertia
from .sweeps import box_vertices, grid, random_box, sweep
from .trials import Learner, run_trials
from .uncertainty import perturb_plant, uncertainty_column, uncertainty_measure

__all__ = [
    "AdaptiveWeightPOILC",
    "ConstrainedILC",
    "FilteredILC",
    "GradientILC",
    "GradientPOILC",
    "InverseModelILC",
    "Learner",
    "LiftedOperator",
    "ModelFreeILC",
    "NormOptimalILC",
    "OwensFengPOILC",
    "PTypeILC",
    "StateSpace",
    "TimeVaryingStateSpace",
    "adaptive_f",
    "block_lower_toeplitz",
    "box_vertices",
    "constrained_update",
    "convergence",
    "expm",
    "grid",
    "lower_toeplitz",
    "norm_optimal_update",
    "perturb_plant",
    "random_box",
    "run_trials",
    "singular_values_above",
    "spectral_bounds",
    "sweep",
    "symbol_bounds",
    "symmetric_part_inertia",
    "toeplitz_inertia",
    "uncertainty_column",
    "uncertainty_measure",
]
