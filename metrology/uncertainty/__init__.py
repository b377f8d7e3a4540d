"""Measurement uncertainty of the face heights (GUM, GUM Supplement 1, ISO 13528, ISO 14253-1).

What it is for: every measured face height gets its standard and expanded uncertainty, with a
budget that says where it comes from — the calibration's parameter covariance propagated to
the height (first order, :mod:`.gum`, and Monte Carlo, :mod:`.montecarlo`, with the GUM-S1 §8
check that they agree), the depth noise with its spatial correlation (:mod:`.correlation`,
:mod:`.noise`: an honest effective number of points), the height datum (:mod:`.registration`)
and the artefact (:mod:`.artefact`); :mod:`.budget` combines them, :mod:`.decision` decides
with them (E_n, "is this a difference", ISO 14253-1 conformity, coverage), and
:mod:`.acquisition` runs one acquisition's budget from arrays.

What it may import: numpy, scipy, pandas and ``_plenometry`` only — no sibling package. What it
needs of the camera comes in as arrays or a callback typed by :class:`PointsFromParameters`.
"""

from .acquisition import CALIBRATION_MODES, AcquisitionBudget, CalibrationInput, acquisition_budget, noise_sample
from .artefact import THERMAL_EXPANSION_PER_K, artefact_uncertainty, check_truth_table
from .budget import BUDGET_TERMS, budget_table, combine, run_budget
from .correlation import (
    CORRELATION_MODELS,
    CorrelationModel,
    effective_number,
    empirical_variogram,
    fit_variogram,
    gaussian_random_field,
)
from .decision import conformity, coverage_check, en_number, is_difference
from .grouping import LabelIndex, label_index
from .gum import GumResult, gum_propagate, linear_map, parameter_table, sensitivity_coefficients
from .measurand import PlateDatumHeights, relative_matrix, subsample_by_label
from .montecarlo import (
    MonteCarloResult,
    adaptive_monte_carlo,
    draw_parameters,
    monte_carlo,
    numerical_tolerance,
    validate_gum,
)
from .noise import face_noise, face_residuals, observation_xy, pooled_correlation
from .registration import REGISTRATION_METHODS, datum_covariance
from .types import Measurand, PointsFromParameters, UncertaintyError

__all__ = [
    "BUDGET_TERMS",
    "CALIBRATION_MODES",
    "CORRELATION_MODELS",
    "REGISTRATION_METHODS",
    "THERMAL_EXPANSION_PER_K",
    "AcquisitionBudget",
    "CalibrationInput",
    "CorrelationModel",
    "GumResult",
    "LabelIndex",
    "Measurand",
    "MonteCarloResult",
    "PlateDatumHeights",
    "PointsFromParameters",
    "UncertaintyError",
    "acquisition_budget",
    "noise_sample",
    "adaptive_monte_carlo",
    "artefact_uncertainty",
    "budget_table",
    "check_truth_table",
    "combine",
    "conformity",
    "coverage_check",
    "datum_covariance",
    "draw_parameters",
    "effective_number",
    "empirical_variogram",
    "en_number",
    "face_noise",
    "face_residuals",
    "fit_variogram",
    "gaussian_random_field",
    "gum_propagate",
    "is_difference",
    "label_index",
    "linear_map",
    "monte_carlo",
    "numerical_tolerance",
    "observation_xy",
    "pooled_correlation",
    "parameter_table",
    "relative_matrix",
    "run_budget",
    "sensitivity_coefficients",
    "subsample_by_label",
    "validate_gum",
]
