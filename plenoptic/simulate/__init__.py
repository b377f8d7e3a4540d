"""A simulated plenoptic camera that captures a CAD truth mesh (seed 001 §2.3–2.5, §3–4).

What a capture does, per acquisition:

1. **Ray casting** (open3d ``RaycastingScene``, the only open3d use in :mod:`plenoptic`): one ray
   per pixel (every ``pixel_stride``-th pixel) from the main-lens centre along the direction of
   ``model.to_metric(x, y, v_mid)``. Each hit is refined in float64 on its triangle's plane and
   then projected back with ``model.to_virtual(hit)``: with distortion a pixel's locus is not a
   straight line, so the hit's *exact* virtual coordinates ``(x_px, y_px, v)`` are used, never
   the pixel's nominal ones. This step is noise free and is cached between acquisitions that
   share a pose.
2. **Depth noise** in virtual-depth units, as the depth-accuracy theory says:
   ``σ_v = v² / d(v) · σ_px`` with the baseline ``d`` stepping with ``v`` (seed 001 eq. 2.8 and
   §2.3, :func:`plenoptic.depth.sigma_virtual_depth`). An optional metric ``noise_floor_mm``
   (Gaussian, along the viewing ray) models what the theory leaves out.
3. **Missing depth**: points with a noisy ``v`` below ``model.min_virtual_depth`` are dropped
   (a Raytrix camera needs a point in ≥ 2 micro images, seed 001 §2.2), and so are points of
   low local contrast: a smooth random *texture/contrast field* is laid on the board surface and
   its lowest ``dropout`` fraction finds no depth (the thesis stresses lighting, §3.2); an
   optional per-acquisition ``lighting_flicker`` changes which points that is between shots.
4. **Metric conversion with the camera's own calibration**: ``calibration.model.to_metric``.
   By default that model comes from calibrating (:func:`plenoptic.calibration.calibrate`) on
   simulated circle-grid observations at several poses near the working distance, so calibration
   error propagates into the measurement as in a real camera (seed 001 §2.5, §3.3, §4); the true
   model or a deliberately perturbed one are the other options (:func:`camera_calibration`).

Effects (distortion/tilt live in the :class:`~plenoptic.projection.ProjectionModel`; noise floor,
dropouts, pose jitter, calibration error here) are off unless asked for.

Defaults and what they produce (the thesis experiment, seed 001 §4): :data:`THESIS_SCENE`
-------------------------------------------------------------------------------------------
- **Per-face standard deviation** (thesis: 0.865–0.9 mm at 45 cm, 0.87–0.95 mm at 75 cm).
  Eq. (2.8) with the stepping baseline (micro-lens diameter 23 px) and eq. (2.10) give, for
  ``sigma_px = 0.0175`` px on the default camera, 0.24 mm at 450 mm and 0.33 mm at 750 mm: the
  theory grows with distance much faster than the thesis' numbers do. The rest is what the
  theory leaves out (texture, micro-image matching, lighting), in quadrature:
  ``noise_floor_mm = 0.79`` independent per point and ``correlated_noise_mm = 0.33``
  correlated over a micro-lens footprint (23 px). Measured by the default demo (30 shots):
  0.88 mm at 450 mm and 0.93 mm at 750 mm, every method.
- **Mean height errors** (thesis: 0.9 / 1.2 mm at 45 cm, 1.3 / 1.7 mm at 75 cm for its two
  algorithms; 1 and 1.8 mm in its conclusions) come from the lens: the true camera has a radial
  *depth* distortion (seed 001 eq. 2.15; ``depth_distortion_d1 = 2.2e-4`` mm⁻¹,
  ``depth_distortion_dd = -0.039``), a bowl of about a millimetre over the board, deeper at
  75 cm because ``(1 + dd v)`` is 0.60 at v ≈ 10.3 (450 mm) and 0.84 at v ≈ 4.2 (750 mm). The
  camera's own calibration (circle-grid observations at 8 poses around the working distance,
  ``calibration_terms = "none"``: the thin-lens core ``f_L, T_L, B`` only) cannot remove it, so
  it propagates. Measured by the default demo, heights relative to the reference face (the
  thesis' tables) are off by 1.11–1.13 mm at 450 mm and 1.59–1.60 mm at 750 mm (mean over
  faces), whichever method; heights above the plate top by 1.02 / 1.45 mm with the thesis'
  plane algorithms and 0.46 / 0.66 mm with the CAD best fit (``method="cad"``, which spreads the
  bowl over the board). The dot-detection noise of the calibration (``calibration_sigma_px``
  0.2 px at 450 mm, 0.4 px at 750 mm — "worse calibration at 75 cm", §4.3) moves mostly the
  absolute distance (1.6 mm / 8 mm error in ``T_L``), which heights above the plate do not
  see; its Raytrix-style figures (mean / std / max Euclidean distance 0.40 / 0.29 / 1.4 mm at
  450 mm) resemble the thesis' (0.26 / 0.35 / 2.0 mm, §3.3). With
  ``calibration_terms = "auto"`` the calibration detects ``d1`` (and mostly ``dd``) and the
  height errors drop to 0.1–0.2 mm: the case for a richer calibration model.
- **Repeatability between acquisitions** (thesis: range of the face means ≤ 0.5 mm over 30
  shots) comes from the correlated part of the noise (independent per-point noise averages
  away over ~10⁴ points per face): the demo's mean range is 0.36–0.46 mm at 450 mm and
  0.59–0.73 mm at 750 mm (a micro lens covers more of a face there). ``lighting_flicker``
  (with ``dropout = 0.1``) and, when asked, ``pose_jitter_mm`` / ``pose_jitter_rad`` add to it.

Layout (a module per concept; the shared data types live in the leaf :mod:`.camera`, so no
module here imports this package's ``__init__``):

- :mod:`plenoptic.simulate.camera` — :class:`SimulatedCamera`, :class:`SimulationError`,
  :data:`THESIS_SCENE` and the one thesis-camera builder :func:`thesis_camera`;
- :mod:`plenoptic.simulate.acquisition` — poses, ray casting, acquisition, the σ theory;
- :mod:`plenoptic.simulate.calibration` — the simulated camera's own calibration;
- :mod:`plenoptic.simulate.export` — PCD files and ``manifest.json``;
- :mod:`plenoptic.simulate.raw_capture` — raw fidelity: rendered micro images, estimated virtual
  depth (the path a real camera takes, issue 11 §4).

Every public name is re-exported here.
"""

from plenoptic.simulate.acquisition import (
    Acquisition,
    TrueView,
    acquire,
    board_pose,
    capture,
    expected_sigma_mm,
    iter_capture,
    render_truth,
    sigma_theory,
)
from plenoptic.simulate.calibration import CALIBRATION_MODES, CameraCalibration, camera_calibration
from plenoptic.simulate.camera import THESIS_SCENE, SimulatedCamera, SimulationError, model_to_dict, thesis_camera
from plenoptic.simulate.export import write_acquisitions, write_pcd
from plenoptic.simulate.fit import (
    SCENE_PROVENANCE,
    THESIS_STD_MM,
    cross_distance_fit,
    provenance_table,
    sensitivity_table,
)
from plenoptic.simulate.raw_capture import RawAcquisition, RawFidelity, board_window_px, iter_raw_capture

__all__ = [
    "SimulationError",
    "SimulatedCamera",
    "CameraCalibration",
    "CALIBRATION_MODES",
    "TrueView",
    "Acquisition",
    "board_pose",
    "camera_calibration",
    "render_truth",
    "acquire",
    "capture",
    "iter_capture",
    "expected_sigma_mm",
    "sigma_theory",
    "model_to_dict",
    "write_pcd",
    "write_acquisitions",
    "thesis_camera",
    "THESIS_SCENE",
    "SCENE_PROVENANCE",
    "THESIS_STD_MM",
    "cross_distance_fit",
    "provenance_table",
    "sensitivity_table",
    "RawAcquisition",
    "RawFidelity",
    "board_window_px",
    "iter_raw_capture",
]
