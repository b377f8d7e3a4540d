"""metrology: how accurate is a 3-D camera's point cloud, measured against a known artefact.

Reads point clouds (:mod:`metrology.io`), fits planes (:mod:`metrology.planes`), registers a
cloud to the stepped board's CAD truth (:mod:`metrology.align`, :mod:`metrology.transforms`),
segments the faces (:mod:`metrology.faces`), computes per-face statistics against the CAD heights
and aggregates them over acquisitions (:mod:`metrology.stats`), runs that chain per cloud
(:mod:`metrology.pipeline`) and over many files (:mod:`metrology.batch`), and compares runs
statistically with acceptance figures (:mod:`metrology.compare`) — seed 001 §3.4 and §4 — and gives
every face height its measurement uncertainty with a budget (:mod:`metrology.uncertainty`: GUM,
GUM Supplement 1, E_n, ISO 14253-1 decisions).

What it may import: numpy, scipy, pandas (open3d and dask inside the functions that need them)
and the private leaf :mod:`_plenometry`; never :mod:`plenoptic`, :mod:`targets` or
:mod:`reports`. The board truth enters as any object meeting :class:`metrology.truth.BoardTruth`
(``targets.BoardTruth`` does), the predicted precision as a
:class:`metrology.compare.SigmaPredictor` (``plenoptic.depth.DepthAccuracy`` does).
"""

from .align import Registration, register_to_cad
from .batch import BatchError, BatchResult, assess_files, expand_inputs, pose_json, resolve_methods
from .compare import (
    AcceptanceError,
    AcceptanceResult,
    BoardMismatchError,
    CompareError,
    ComparisonResult,
    SigmaPredictor,
    TruthFileError,
    acceptance_figures,
    apply_measured_truth,
    compare_runs,
    conformity_zone,
    form_figures,
    load_run,
    load_runs,
    measured_board_truth,
    mixed_model_table,
    read_measured_truth,
    shared_acquisition_groups,
)
from .faces import face_grid, sample_board_surface, segment_faces
from .io import Cloud, CloudReadError, CloudWriteError, UnitsWarning, read_cloud, read_e57_clouds, write_cloud
from .minzone import MinimumZone, MinimumZoneError, minimum_zone
from .pick import PlatePick, pick_plate_points, picks_from_json, picks_to_json
from .pipeline import (
    ASSESS_METHODS,
    Assessment,
    AssessmentError,
    PoseWarning,
    assess,
    initial_pose,
    label_cloud,
    possible_methods,
)
from .planes import Plane, PlaneFitError, fit_plane, flatness
from .plausibility import PlausibilityLimits, plausibility
from .stats import FACE_COLUMNS, aggregate, face_statistics
from .truth import BoardTruth
from .uncertainty import (
    BUDGET_TERMS,
    AcquisitionBudget,
    CalibrationInput,
    UncertaintyError,
    acquisition_budget,
    check_truth_table,
    conformity,
    coverage_check,
    en_number,
    is_difference,
    label_index,
    noise_sample,
    pooled_correlation,
    run_budget,
    subsample_by_label,
)

__all__ = [
    "BUDGET_TERMS",
    "AcquisitionBudget",
    "CalibrationInput",
    "UncertaintyError",
    "acquisition_budget",
    "check_truth_table",
    "conformity",
    "coverage_check",
    "en_number",
    "is_difference",
    "label_index",
    "noise_sample",
    "pooled_correlation",
    "run_budget",
    "subsample_by_label",
    "ASSESS_METHODS",
    "FACE_COLUMNS",
    "AcceptanceError",
    "AcceptanceResult",
    "Assessment",
    "AssessmentError",
    "BatchError",
    "BatchResult",
    "BoardMismatchError",
    "BoardTruth",
    "Cloud",
    "CloudReadError",
    "CloudWriteError",
    "CompareError",
    "ComparisonResult",
    "MinimumZone",
    "MinimumZoneError",
    "Plane",
    "PlaneFitError",
    "PlausibilityLimits",
    "PoseWarning",
    "Registration",
    "SigmaPredictor",
    "TruthFileError",
    "apply_measured_truth",
    "conformity_zone",
    "measured_board_truth",
    "mixed_model_table",
    "pick_plate_points",
    "PlatePick",
    "picks_from_json",
    "picks_to_json",
    "read_measured_truth",
    "shared_acquisition_groups",
    "UnitsWarning",
    "acceptance_figures",
    "aggregate",
    "assess",
    "initial_pose",
    "assess_files",
    "compare_runs",
    "expand_inputs",
    "face_grid",
    "face_statistics",
    "fit_plane",
    "flatness",
    "form_figures",
    "load_run",
    "load_runs",
    "minimum_zone",
    "plausibility",
    "pose_json",
    "possible_methods",
    "label_cloud",
    "read_cloud",
    "read_e57_clouds",
    "register_to_cad",
    "resolve_methods",
    "sample_board_surface",
    "segment_faces",
    "write_cloud",
]
