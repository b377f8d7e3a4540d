"""Models of plenoptic (light-field) cameras: what they measure, how well, and a simulated one.

``plenoptic`` holds the camera side of plenometry, written from the seed literature:

- :mod:`plenoptic.projection` — the focused plenoptic camera's projection model (Raytrix-like,
  seed 001 §2.4): sensor pixels and virtual depth to metric camera coordinates and back, with
  lens tilt, shift and lateral/depth distortion; camera files (TOML).
- :mod:`plenoptic.depth` — virtual depth and the depth-accuracy theory σ(a_L) (seed 001
  §2.2–2.3, eq. 2.8–2.11), with the simulated camera's noise floors in quadrature.
- :mod:`plenoptic.optics` — thin-lens optics: depth of field, circle of confusion, hyperfocal
  distance (seeds 002–004).
- :mod:`plenoptic.refocus` — the standard plenoptic camera's refocusing distance and depth of
  field (seed 000) and the paper's presets.
- :mod:`plenoptic.calibration` — metric calibration of the projection model from circle-grid
  targets (seed 001 §2.5), with term selection.
- :mod:`plenoptic.images` — the image I/O layer: total-focus/raw images and virtual-depth maps
  in and out (tifffile/Pillow), depth map → organised metric cloud, depth at detected dots,
  analytic circle-grid captures.
- :mod:`plenoptic.simulate` — a simulated camera that captures a CAD truth mesh, with the
  thesis' scene as defaults, and its export (PCD + manifest).
- :mod:`plenoptic.mla` — multi-focus micro-lens arrays and Raytrix ``RayCalibData`` XML.
- :mod:`plenoptic.raw` — the ray tracer of raw micro-image light fields (focused multi-focus and
  standard plenoptic cameras), analytic scenes and the sensor model.
- :mod:`plenoptic.disparity` — virtual depth from micro images (seed 001 §2.2), per-pixel
  virtual-depth map and total-focus image.
- :mod:`plenoptic.lightfield` — standard-plenoptic light fields (seed 000 §2, §4.2): decoding
  raw images (micro-image centres from a white image), exact synthetic and ray-traced light
  fields, refocus synthesis (eq. 14–15), the blur metric (eq. 38–41) and the focus experiment.
- :mod:`plenoptic.defocus` — seed 003 on light fields: depth from defocus with two apertures,
  multiple/precise depth-of-field rendering, vignetting.

Dependency rule: this package imports only the standard library, numpy/pandas (scipy and
open3d inside the functions that need them, so ``import plenoptic`` stays cheap) and the
private leaf ``_plenometry``; never ``targets``, ``metrology`` or ``reports``. Its modules
import each other's leaf modules, never this ``__init__``.
"""

from plenoptic.calibration import (
    CalibrationError,
    CalibrationResult,
    DegenerateCalibrationError,
    ObservationError,
    calibrate,
    evaluate_observations,
    planar_grid_mm,
    read_observations,
    simulate_observations,
    target_poses,
    write_observations,
)
from plenoptic.covariance import CovarianceError, ParameterCovariance
from plenoptic.defocus import (
    DefocusError,
    DepthFromDefocus,
    calibrate_k,
    depth_from_defocus,
    dfd_error_table,
    dof_rendering_comparison,
    multiple_rendering,
    precise_rendering,
    vignetting_comparison,
)
from plenoptic.depth import (
    DepthAccuracy,
    DepthError,
    baseline_px,
    image_distance_from_virtual_depth_mm,
    object_distance_from_virtual_depth_mm,
    sigma_object_distance_mm,
    sigma_virtual_depth,
    sigma_with_floors_mm,
    virtual_depth_from_object_distance,
    virtual_depth_from_parallax,
)
from plenoptic.images import (
    DEPTH_MAP_SUFFIXES,
    IMAGE_SUFFIXES,
    DepthCloud,
    DepthMap,
    DepthMapError,
    ImageReadError,
    ImageWriteError,
    PlanarDotGrid,
    RasterImage,
    check_depth_map,
    cloud_from_depth_map,
    depth_map_from_points,
    read_depth_map,
    read_image,
    render_dot_grid_capture,
    sample_depth_at_dots,
    write_depth_map,
    write_image,
)
from plenoptic.lightfield import CentreGrid, LightFieldError, detect_centres, plane_light_field, sharpness
from plenoptic.lightfield import decode as decode_light_field
from plenoptic.lightfield import refocus as refocus_light_field
from plenoptic.lightfield.experiment import SEED_SETTINGS as FOCUS_SETTINGS
from plenoptic.lightfield.experiment import FocusExperiment, FocusObject, focus_experiment
from plenoptic.lightfield.experiment import seed_setting as focus_setting
from plenoptic.lightfield.stack import RefocusStack, light_field_from_raw, parse_roi, refocus_stack
from plenoptic.lightfield.stack import camera_from_spec as spc_camera_from_spec
from plenoptic.optics import (
    OpticsError,
    circle_of_confusion_mm,
    depth_of_field,
    depth_of_field_table,
    hyperfocal_distance_mm,
)
from plenoptic.projection import (
    CameraFileError,
    PointStatus,
    ProjectionError,
    ProjectionModel,
    default_camera,
    read_calibration_covariance,
)
from plenoptic.refocus import (
    CAMERA_PARAMETERS,
    RefocusError,
    StandardPlenopticCamera,
    refocus_table,
)
from plenoptic.refocus import PRESETS as REFOCUS_PRESETS
from plenoptic.refocus import preset as refocus_preset
from plenoptic.refocus import preset_names as refocus_preset_names
from plenoptic.simulate import (
    CALIBRATION_MODES,
    SCENE_PROVENANCE,
    THESIS_SCENE,
    THESIS_STD_MM,
    Acquisition,
    CameraCalibration,
    SimulatedCamera,
    SimulationError,
    TrueView,
    acquire,
    board_pose,
    camera_calibration,
    capture,
    cross_distance_fit,
    expected_sigma_mm,
    iter_capture,
    provenance_table,
    render_truth,
    sensitivity_table,
    sigma_theory,
    thesis_camera,
    write_acquisitions,
)

__all__ = [
    # images and depth maps (plenoptic.images)
    "DEPTH_MAP_SUFFIXES",
    "IMAGE_SUFFIXES",
    "DepthCloud",
    "DepthMap",
    "DepthMapError",
    "ImageReadError",
    "ImageWriteError",
    "PlanarDotGrid",
    "RasterImage",
    "check_depth_map",
    "cloud_from_depth_map",
    "depth_map_from_points",
    "read_depth_map",
    "read_image",
    "render_dot_grid_capture",
    "render_truth",
    "sample_depth_at_dots",
    "write_depth_map",
    "write_image",
    # projection model
    "CameraFileError",
    "PointStatus",
    "ProjectionError",
    "ProjectionModel",
    "default_camera",
    "read_calibration_covariance",
    "ParameterCovariance",
    "CovarianceError",
    # depth accuracy
    "DepthAccuracy",
    "DepthError",
    "baseline_px",
    "image_distance_from_virtual_depth_mm",
    "object_distance_from_virtual_depth_mm",
    "sigma_object_distance_mm",
    "sigma_virtual_depth",
    "sigma_with_floors_mm",
    "virtual_depth_from_object_distance",
    "virtual_depth_from_parallax",
    # thin-lens optics
    "OpticsError",
    "circle_of_confusion_mm",
    "depth_of_field",
    "depth_of_field_table",
    "hyperfocal_distance_mm",
    # standard plenoptic camera (refocusing)
    "CAMERA_PARAMETERS",
    "REFOCUS_PRESETS",
    "RefocusError",
    "StandardPlenopticCamera",
    "refocus_preset",
    "refocus_preset_names",
    "refocus_table",
    # standard-plenoptic light fields (plenoptic.lightfield)
    "CentreGrid",
    "FOCUS_SETTINGS",
    "FocusExperiment",
    "FocusObject",
    "LightFieldError",
    "RefocusStack",
    "decode_light_field",
    "detect_centres",
    "focus_experiment",
    "focus_setting",
    "light_field_from_raw",
    "parse_roi",
    "plane_light_field",
    "refocus_light_field",
    "refocus_stack",
    "sharpness",
    "spc_camera_from_spec",
    # seed 003 on light fields (plenoptic.defocus)
    "DefocusError",
    "DepthFromDefocus",
    "calibrate_k",
    "depth_from_defocus",
    "dfd_error_table",
    "dof_rendering_comparison",
    "multiple_rendering",
    "precise_rendering",
    "vignetting_comparison",
    # calibration
    "CalibrationError",
    "CalibrationResult",
    "DegenerateCalibrationError",
    "ObservationError",
    "calibrate",
    "evaluate_observations",
    "planar_grid_mm",
    "read_observations",
    "simulate_observations",
    "target_poses",
    "write_observations",
    # simulated camera
    "Acquisition",
    "CALIBRATION_MODES",
    "CameraCalibration",
    "acquire",
    "SimulatedCamera",
    "SimulationError",
    "TrueView",
    "THESIS_SCENE",
    "SCENE_PROVENANCE",
    "THESIS_STD_MM",
    "cross_distance_fit",
    "provenance_table",
    "sensitivity_table",
    "board_pose",
    "camera_calibration",
    "capture",
    "expected_sigma_mm",
    "iter_capture",
    "sigma_theory",
    "thesis_camera",
    "write_acquisitions",
]

# micro-lens arrays, raw rendering and virtual depth from micro images (raw engineer, issue 11)
from plenoptic.disparity import (  # noqa: E402
    COSTS as DISPARITY_COSTS,
)
from plenoptic.disparity import (  # noqa: E402
    DepthResult,
    DepthSettings,
    DisparityError,
    HoleReason,
    LensDepth,
    estimate_virtual_depth,
)
from plenoptic.mla import CalibData, CalibXmlError, MicroLensArray, read_calib_xml, write_calib_xml  # noqa: E402
from plenoptic.raw import (  # noqa: E402
    RawCamera,
    RawError,
    RawImage,
    SensorNoise,
    board_height_field,
    circle_grid,
    has_mla_table,
    mla_table,
    r12_like_camera,
    raw_camera_from_toml,
    render,
    spc_camera,
    stepped_board,
    textured_plane,
    uniform_scene,
    write_raw_camera,
)

__all__ += [
    "DISPARITY_COSTS",
    "CalibData",
    "CalibXmlError",
    "DepthResult",
    "DepthSettings",
    "DisparityError",
    "HoleReason",
    "LensDepth",
    "MicroLensArray",
    "RawCamera",
    "RawError",
    "RawImage",
    "SensorNoise",
    "circle_grid",
    "estimate_virtual_depth",
    "r12_like_camera",
    "read_calib_xml",
    "render",
    "spc_camera",
    "stepped_board",
    "textured_plane",
    "uniform_scene",
    "write_calib_xml",
    "board_height_field",
    "has_mla_table",
    "mla_table",
    "raw_camera_from_toml",
    "write_raw_camera",
    "RawAcquisition",
    "RawFidelity",
    "board_window_px",
    "iter_raw_capture",
]
from plenoptic.simulate import RawAcquisition, RawFidelity, board_window_px, iter_raw_capture  # noqa: E402
