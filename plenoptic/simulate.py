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
  ``sigma_px = 0.0175`` px on the default camera, 0.26 mm at 450 mm and 0.35 mm at 750 mm: the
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
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np

__all__ = [
    "SimulationError",
    "SimulatedCamera",
    "CameraCalibration",
    "TrueView",
    "Acquisition",
    "board_pose",
    "camera_calibration",
    "render_truth",
    "acquire",
    "capture",
    "iter_capture",
    "expected_sigma_mm",
    "write_pcd",
    "write_acquisitions",
    "thesis_camera",
    "THESIS_SCENE",
]

CALIBRATION_MODES = ("calibrated", "true", "perturbed")


class SimulationError(ValueError):
    """Invalid simulation parameters; the message names the parameter."""


def _rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        return np.random.default_rng(0)
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise SimulationError(f"rng: expected a numpy Generator or an int seed, got {rng!r}")


def _check_nonneg(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SimulationError(f"{name}: expected a finite number >= 0, got {value!r}") from None
    if not math.isfinite(v) or v < 0:
        raise SimulationError(f"{name}: expected a finite number >= 0, got {value!r}")
    return v


# ---------------------------------------------------------------------------- the camera
@dataclass(frozen=True)
class SimulatedCamera:
    """A virtual plenoptic camera: optics + depth-noise and dropout effects.

    Parameters
    ----------
    model : ProjectionModel
        The *true* optics (sensor size, pixel size, focal length, tilt, distortion ...).
    micro_lens_diameter_px : float
        Micro-lens diameter D in pixels; the triangulation baseline ``d(v)`` steps in multiples
        of it (seed 001 §2.3). Default 23 px (Raytrix-like).
    sigma_px : float
        Standard deviation of the estimated parallax, px (seed 001 eq. 2.8). 0 = noise free.
    noise_floor_mm : float
        Extra Gaussian noise along the viewing ray, mm, independent of distance and of the
        neighbouring points. Default 0.
    correlated_noise_mm : float
        Standard deviation of a spatially correlated depth error along the ray, mm: a smooth
        random field over the sensor, fresh for every acquisition. A plenoptic camera estimates
        depth per micro image, so its errors are correlated over a micro lens's footprint; this
        is what makes the face means scatter between acquisitions (seed 001 §4: a range of
        ≈ 0.5 mm), which independent per-point noise averages away. Default 0.
    correlation_px : float, optional
        Correlation length of that field on the sensor, px; default the micro-lens diameter.
    dropout : float
        Fraction in [0, 1) of the visible surface that finds no depth (low contrast). Default 0.
    dropout_scale_mm : float
        Correlation length of the texture/contrast field on the surface, mm. Default 8.
    lighting_flicker : float
        Per-acquisition change of the contrast field (fraction of its spread). Default 0.
    pose_jitter_mm, pose_jitter_rad : float
        Per-acquisition random translation (mm, per axis) and rotation (rad, per axis) of the
        board between shots. Default 0 (the board stays put, the ray casting is reused).
    pixel_stride : int
        Cast one ray every ``pixel_stride`` pixels along x and y (simulation resolution, a
        speed/accuracy knob). Default 1: every pixel.
    """

    model: Any
    micro_lens_diameter_px: float = 23.0
    sigma_px: float = 0.0
    noise_floor_mm: float = 0.0
    correlated_noise_mm: float = 0.0
    correlation_px: float | None = None
    dropout: float = 0.0
    dropout_scale_mm: float = 8.0
    lighting_flicker: float = 0.0
    pose_jitter_mm: float = 0.0
    pose_jitter_rad: float = 0.0
    pixel_stride: int = 1

    def __post_init__(self) -> None:
        for name in ("sigma_px", "noise_floor_mm", "correlated_noise_mm", "lighting_flicker", "pose_jitter_mm",
                     "pose_jitter_rad"):
            _check_nonneg(name, getattr(self, name))
        d = _check_nonneg("micro_lens_diameter_px", self.micro_lens_diameter_px)
        if d <= 0:
            raise SimulationError(f"micro_lens_diameter_px: expected > 0, got {self.micro_lens_diameter_px!r}")
        p = _check_nonneg("dropout", self.dropout)
        if p >= 1:
            raise SimulationError(f"dropout: expected a fraction in [0, 1), got {self.dropout!r}")
        if _check_nonneg("dropout_scale_mm", self.dropout_scale_mm) <= 0:
            raise SimulationError(f"dropout_scale_mm: expected > 0, got {self.dropout_scale_mm!r}")
        if self.correlation_px is not None and _check_nonneg("correlation_px", self.correlation_px) <= 0:
            raise SimulationError(f"correlation_px: expected > 0 px, got {self.correlation_px!r}")
        if not isinstance(self.pixel_stride, (int, np.integer)) or self.pixel_stride < 1:
            raise SimulationError(f"pixel_stride: expected an integer >= 1, got {self.pixel_stride!r}")
        for attr in ("to_metric", "to_virtual", "sensor_size_px"):
            if not hasattr(self.model, attr):
                raise SimulationError(f"model: expected a ProjectionModel (needs .{attr}), got {type(self.model).__name__}")

    def replace(self, **changes: Any) -> SimulatedCamera:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def sigma_v(self, v: np.ndarray) -> np.ndarray:
        """σ_v(v) of the theory, seed 001 eq. (2.8) with the stepping baseline (§2.3)."""
        from plenoptic.depth import sigma_virtual_depth

        v = np.asarray(v, dtype=np.float64)
        if self.sigma_px == 0:
            return np.zeros_like(v)
        # below="nan": a v too small for any pairable micro images has no depth (dropped later)
        return np.asarray(
            sigma_virtual_depth(v, self.sigma_px, self.micro_lens_diameter_px, below="nan"), dtype=np.float64
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (the model as a plain dict)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "model"}
        out["model"] = model_to_dict(self.model)
        return out


def model_to_dict(model: Any) -> dict[str, Any]:
    """A ProjectionModel as a JSON-friendly dict (tuples become lists)."""
    if dataclasses.is_dataclass(model):
        raw = {f.name: getattr(model, f.name) for f in dataclasses.fields(model)}
    else:  # pragma: no cover - any object with the attributes
        raw = dict(vars(model))
    out: dict[str, Any] = {}
    for k, v in raw.items():
        if isinstance(v, (tuple, list, np.ndarray)):
            v = [float(x) if isinstance(x, (float, np.floating)) else x for x in np.asarray(v).tolist()]
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out


# ---------------------------------------------------------------------------- poses
def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


def board_pose(
    truth: Any,
    distance_mm: float,
    *,
    tilt_x_rad: float = 0.0,
    tilt_y_rad: float = 0.0,
    rotation_z_rad: float = 0.0,
    offset_x_mm: float = 0.0,
    offset_y_mm: float = 0.0,
) -> np.ndarray:
    """``board_from_camera`` for a camera looking straight down at the board.

    The camera's optical axis (+z) points at the centre of the plate top, ``distance_mm`` away
    from the main lens; then the board is tilted about its own centre (x, then y, then z).

    Parameters
    ----------
    truth : BoardTruth
    distance_mm : float
        Main lens to plate-top centre along the optical axis, mm (> 0).
    tilt_x_rad, tilt_y_rad, rotation_z_rad : float
        Board rotations about its centre, rad.
    offset_x_mm, offset_y_mm : float
        Lateral shift of the board centre off the optical axis, mm (camera x/y).

    Returns
    -------
    ndarray, shape (4, 4)
    """
    d = _check_nonneg("distance_mm", distance_mm)
    if d <= 0:
        raise SimulationError(f"distance_mm: expected > 0, got {distance_mm!r}")
    spec = truth.spec
    centre_b = np.array([spec.plate_size_x_mm / 2, spec.plate_size_y_mm / 2, truth.plate_top_z_mm])
    # camera axes in the board frame: x_c = +x_b, y_c = -y_b, z_c = -z_b (looking down at +z_b)
    r_flip = np.diag([1.0, -1.0, -1.0])
    r_tilt = _rot_z(rotation_z_rad) @ _rot_y(tilt_y_rad) @ _rot_x(tilt_x_rad)
    # camera_from_board: p_c = R (p_b - centre_b) + (offset_x, offset_y, d)
    r_cb = r_flip.T @ r_tilt.T
    cam_from_board = np.eye(4)
    cam_from_board[:3, :3] = r_cb
    cam_from_board[:3, 3] = np.array([offset_x_mm, offset_y_mm, d]) - r_cb @ centre_b
    return np.linalg.inv(cam_from_board)


def _jitter_pose(board_from_camera: np.ndarray, cam: SimulatedCamera, rng: np.random.Generator) -> np.ndarray:
    if cam.pose_jitter_mm == 0 and cam.pose_jitter_rad == 0:
        return board_from_camera
    a = rng.normal(0.0, cam.pose_jitter_rad, 3)
    t = rng.normal(0.0, cam.pose_jitter_mm, 3)
    delta = np.eye(4)
    delta[:3, :3] = _rot_z(a[2]) @ _rot_y(a[1]) @ _rot_x(a[0])
    delta[:3, 3] = t
    # jitter the board in the camera frame: camera_from_board' = delta @ camera_from_board
    return np.linalg.inv(delta @ np.linalg.inv(board_from_camera))


# ---------------------------------------------------------------------------- calibration
@dataclass(frozen=True)
class CameraCalibration:
    """The model the camera converts virtual depth with, and how it was obtained.

    Attributes
    ----------
    model : ProjectionModel
        The camera's calibrated (or true, or perturbed) model.
    mode : str
        ``"calibrated"``, ``"true"`` or ``"perturbed"``.
    quality : dict
        Calibration figures (mean/std/max Euclidean distance, mm) when calibrated.
    parameters : dict
        How it was obtained (poses, noise, seed, perturbation).
    """

    model: Any
    mode: str
    quality: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "model": model_to_dict(self.model),
            "quality": _jsonable(self.quality),
            "parameters": _jsonable(self.parameters),
        }


def camera_calibration(
    camera: SimulatedCamera,
    *,
    mode: str = "calibrated",
    distance_mm: float = 600.0,
    n_poses: int = 8,
    sigma_px: float = 0.3,
    sigma_v: float | None = None,
    grid_spec: Any = None,
    perturbation: dict[str, float] | None = None,
    terms: Any = "auto",
    rng: np.random.Generator | int | None = 0,
) -> CameraCalibration:
    """Give the simulated camera its calibration.

    Parameters
    ----------
    camera : SimulatedCamera
    mode : {"calibrated", "true", "perturbed"}
        ``"calibrated"`` (default): simulate circle-grid observations of a
        :func:`targets.circle_grid_truth` target at ``n_poses`` poses around ``distance_mm`` with
        the true model, then :func:`plenoptic.calibration.calibrate` them starting from the true
        model (seed 001 §2.5, §3.3). ``"true"``: use the true model (no calibration error).
        ``"perturbed"``: the true model with ``perturbation`` (``{field: relative change}``,
        e.g. ``{"mla_sensor_distance_mm": 0.01}``) applied.
    distance_mm : float
        Working distance the target poses are centred on, mm.
    n_poses : int
        Number of target poses (>= 3).
    sigma_px : float
        Dot-centre detection noise of the calibration images, px.
    sigma_v : float, optional
        Virtual-depth noise of a dot centre at ``v = 2`` (scaled by ``(v/2)²`` by
        :func:`plenoptic.calibration.simulate_observations`, eq. 2.8). Default:
        ``THESIS_SCENE["calibration_sigma_v"]``.
    grid_spec : CircleGridSpec, optional
        The target; default :class:`targets.CircleGridSpec` defaults.
    perturbation : dict, optional
        Relative changes of model fields for ``mode="perturbed"``.
    terms : passed to :func:`plenoptic.calibration.calibrate`.
    rng : Generator or int

    Returns
    -------
    CameraCalibration
    """
    if mode not in CALIBRATION_MODES:
        raise SimulationError(f"mode: expected one of {CALIBRATION_MODES}, got {mode!r}")
    true_model = camera.model
    if mode == "true":
        return CameraCalibration(model=true_model, mode="true", parameters={})
    if mode == "perturbed":
        pert = dict(perturbation or {})
        changes = {}
        for name, rel in pert.items():
            if not hasattr(true_model, name):
                raise SimulationError(f"perturbation: {name!r} is not a ProjectionModel field")
            value = getattr(true_model, name)
            if not isinstance(value, (int, float)):
                raise SimulationError(f"perturbation: field {name!r} is not a scalar, cannot scale it")
            changes[name] = float(value) * (1.0 + float(rel)) if value != 0 else float(rel)
        model = dataclasses.replace(true_model, **changes)
        return CameraCalibration(model=model, mode="perturbed", parameters={"perturbation": pert})
    # mode == "calibrated"
    from plenoptic.calibration import calibrate, simulate_observations, target_poses
    from targets import CircleGridSpec, circle_grid_truth

    gen = _rng(rng)
    seed = int(gen.integers(0, 2**31 - 1))
    if int(n_poses) < 3:
        raise SimulationError(f"n_poses: expected >= 3 target poses, got {n_poses!r}")
    spec = CircleGridSpec() if grid_spec is None else grid_spec
    grid = circle_grid_truth(spec)
    poses = np.asarray(_call_target_poses(target_poses, true_model, distance_mm, int(n_poses), seed), dtype=np.float64)
    if sigma_v is None:
        sigma_v = float(THESIS_SCENE["calibration_sigma_v"])
    obs = simulate_observations(
        true_model, grid.centres_mm, poses, sigma_px=float(sigma_px), sigma_v=float(sigma_v), rng=seed
    )
    # start from the lens's nominal data, not from the truth: a few per cent off, as a datasheet is
    # and with an ideal lens: every optional term (tilt, shift, distortions) starts at zero
    ideal = {name: 0.0 for name in ("tilt_theta_rad", "tilt_sigma_rad", "shift_x_mm", "shift_y_mm",
                                    "k1", "k2", "d1", "d2", "dd") if hasattr(true_model, name)}
    nominal = dataclasses.replace(
        true_model,
        focal_length_mm=true_model.focal_length_mm * 1.02,
        mla_sensor_distance_mm=true_model.mla_sensor_distance_mm * 1.05,
        focus_distance_mm=true_model.focus_distance_mm * 1.03,
        **ideal,
    )
    # weights need a positive noise level even for a noise-free calibration
    result = calibrate(obs, nominal, terms=terms, sigma_px=max(float(sigma_px), 1e-3), sigma_v=max(float(sigma_v), 1e-5))
    quality = {}
    for key in ("mean_distance_mm", "std_distance_mm", "max_distance_mm"):
        if hasattr(result, key):
            quality[key] = float(getattr(result, key))
    return CameraCalibration(
        model=result.model,
        mode="calibrated",
        quality=quality,
        parameters={
            "distance_mm": float(distance_mm),
            "n_poses": int(n_poses),
            "sigma_px": float(sigma_px),
            "sigma_v": float(sigma_v),
            "seed": seed,
            "n_observations": int(len(obs)),
        },
    )


def _call_target_poses(fn: Any, model: Any, distance_mm: float, n_poses: int, seed: int) -> np.ndarray:
    """Call the calibration's pose helper with the keywords it accepts."""
    import inspect

    params = inspect.signature(fn).parameters
    kwargs: dict[str, Any] = {}
    for name, value in (
        ("model", model),
        ("distance_mm", distance_mm),
        ("n_poses", n_poses),
        ("count", n_poses),
        ("rng", seed),
    ):
        if name in params:
            kwargs[name] = value
    return fn(**kwargs)


# ---------------------------------------------------------------------------- ray casting
@dataclass(frozen=True)
class TrueView:
    """Noise-free ray-cast view of a mesh: what each pixel's ray hits.

    Attributes
    ----------
    board_from_camera : ndarray (4, 4)
    points_mm : ndarray (M, 3)
        Exact hits in the camera frame (float64).
    x_px, y_px, v : ndarray (M,)
        The hits' exact virtual coordinates (``model.to_virtual``).
    surface_xy_mm : ndarray (M, 2)
        Hits in the board frame (x, y): where the contrast field is evaluated.
    ray_dirs : ndarray (M, 3)
        Unit viewing directions (for the metric noise floor).
    n_rays : int
        Rays cast (pixels sampled).
    n_unmappable : int
        Front-facing hits the true model cannot map (flagged by ``to_virtual``: e.g. true
        ``v < min_virtual_depth``, beyond the measurable range); they are not in the arrays.
    """

    board_from_camera: np.ndarray
    points_mm: np.ndarray
    x_px: np.ndarray
    y_px: np.ndarray
    v: np.ndarray
    surface_xy_mm: np.ndarray
    ray_dirs: np.ndarray
    n_rays: int
    n_unmappable: int = 0
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def contrast(self, scale_mm: float, texture_seed: int) -> np.ndarray:
        """The board's contrast field at the hits (cached: the print does not change per shot)."""
        key = ("contrast", float(scale_mm), int(texture_seed))
        if key not in self._cache:
            self._cache[key] = _contrast_field(self.surface_xy_mm, scale_mm, texture_seed)
        return self._cache[key]


def _pixel_grid(model: Any, stride: int) -> tuple[np.ndarray, np.ndarray]:
    w, h = (int(s) for s in model.sensor_size_px)
    xs = np.arange(0, w, stride, dtype=np.float64)
    ys = np.arange(0, h, stride, dtype=np.float64)
    gx, gy = np.meshgrid(xs, ys)
    return gx.ravel(), gy.ravel()


def render_truth(camera: SimulatedCamera, truth: Any, board_from_camera: np.ndarray) -> TrueView:
    """Ray-cast the truth mesh once, noise free (step 1 of the module docstring).

    Parameters
    ----------
    camera : SimulatedCamera
    truth : BoardTruth or any object with ``vertices_mm (V,3)`` and ``triangles (T,3)``
        Mesh in the board frame.
    board_from_camera : ndarray (4, 4)

    Returns
    -------
    TrueView
    """
    import open3d as o3d

    model = camera.model
    bfc = np.asarray(board_from_camera, dtype=np.float64)
    if bfc.shape != (4, 4) or not np.all(np.isfinite(bfc)):
        raise SimulationError(f"board_from_camera: expected a finite 4x4 matrix, got shape {bfc.shape}")
    cfb = np.linalg.inv(bfc)
    verts_b = np.asarray(truth.vertices_mm, dtype=np.float64)
    tris = np.asarray(truth.triangles, dtype=np.int64)
    verts_c = verts_b @ cfb[:3, :3].T + cfb[:3, 3]
    # centre the scene on its centroid so float32 in Embree keeps ~1e-5 mm precision
    centre = verts_c.mean(axis=0)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor((verts_c - centre).astype(np.float32)), o3d.core.Tensor(tris.astype(np.uint32))
    )
    gx, gy = _pixel_grid(model, camera.pixel_stride)
    v_lo = float(getattr(model, "min_virtual_depth", 2.0))
    # a mid-range virtual depth; any v inside the model's valid range gives the ray's direction
    v_mid = np.full(gx.shape, v_lo + 4.0)
    dirs = np.asarray(model.to_metric(gx, gy, v_mid), dtype=np.float64)
    ok = np.all(np.isfinite(dirs), axis=1)
    norms = np.linalg.norm(dirs, axis=1)
    ok &= norms > 0
    dirs = dirs[ok] / norms[ok, None]
    n_rays = int(gx.size)
    rays = np.empty((dirs.shape[0], 6), dtype=np.float32)
    rays[:, :3] = (-centre).astype(np.float32)
    rays[:, 3:] = dirs.astype(np.float32)
    ans = scene.cast_rays(o3d.core.Tensor(rays))
    t_hit = ans["t_hit"].numpy()
    hit = np.isfinite(t_hit)
    prim = ans["primitive_ids"].numpy()[hit].astype(np.int64)
    d = dirs[hit]
    # float64 refinement on the hit triangle's plane: t = n·p0 / n·d (ray origin at the lens)
    v0, v1, v2 = verts_c[tris[:, 0]], verts_c[tris[:, 1]], verts_c[tris[:, 2]]
    tri_n = np.cross(v1 - v0, v2 - v0)  # per triangle (T is small), then gathered per hit
    tri_c = np.einsum("ij,ij->i", tri_n, v0)
    n = tri_n[prim]
    denom = np.einsum("ij,ij->i", n, d)
    good = np.abs(denom) > 1e-12
    t = np.where(good, tri_c[prim] / np.where(good, denom, 1.0), t_hit[hit])
    pts = d * t[:, None]
    # front-facing surfaces only (the camera sees a surface whose normal points back at it)
    front = denom < 0
    pts, d = pts[front], d[front]
    xh, yh, vh = (np.asarray(a, dtype=np.float64).ravel() for a in model.to_virtual(pts))
    finite = np.isfinite(xh) & np.isfinite(yh) & np.isfinite(vh)
    n_unmappable = int(np.count_nonzero(~finite))
    pts, d, xh, yh, vh = pts[finite], d[finite], xh[finite], yh[finite], vh[finite]
    surf = pts @ bfc[:3, :3].T + bfc[:3, 3]
    return TrueView(
        board_from_camera=bfc,
        points_mm=pts,
        x_px=xh,
        y_px=yh,
        v=vh,
        surface_xy_mm=surf[:, :2].copy(),
        ray_dirs=d,
        n_rays=n_rays,
        n_unmappable=n_unmappable,
    )


# ---------------------------------------------------------------------------- acquisition
@dataclass(frozen=True)
class Acquisition:
    """One simulated export.

    Attributes
    ----------
    points_mm : ndarray (N, 3)
        The measured cloud in the camera frame (what the camera software exports).
    board_from_camera : ndarray (4, 4)
        The true pose of this shot.
    seed : int
        Seed of this acquisition's randomness.
    counts : dict
        ``n_rays`` cast, ``n_hits`` (front-facing surface hits), ``n_unmappable`` (true
        virtual depth out of the model's range), ``n_below_min_v`` (noisy ``v`` below the
        minimum), ``n_dropout`` (low contrast), ``n_flagged`` (the calibrated model could not
        convert), ``n_points`` exported.
    """

    points_mm: np.ndarray
    board_from_camera: np.ndarray
    seed: int
    counts: dict


def _contrast_field(xy: np.ndarray, scale_mm: float, seed: int) -> np.ndarray:
    """A smooth random field on the surface (sum of random plane waves), unit variance."""
    g = np.random.default_rng(seed)
    k = 24
    ang = g.uniform(0, 2 * np.pi, k)
    freq = g.uniform(0.5, 1.5, k) * (2 * np.pi / scale_mm)
    phase = g.uniform(0, 2 * np.pi, k)
    arg = xy[:, :1] * (np.cos(ang) * freq)[None, :] + xy[:, 1:2] * (np.sin(ang) * freq)[None, :] + phase
    return np.cos(arg).sum(axis=1) * math.sqrt(2.0 / k)


def _correlated_field(x_px: np.ndarray, y_px: np.ndarray, size_px: tuple[int, int], corr_px: float,
                      g: np.random.Generator) -> np.ndarray:
    """A smooth, zero-mean, unit-variance random field over the sensor sampled at (x, y).

    White noise on a grid of spacing ``corr_px / 4`` is smoothed by a Gaussian of ``corr_px / 2``
    and interpolated bilinearly (O(points), whatever the correlation length). Interpolation
    lowers the variance a little between grid nodes, so the field is scaled by the RMS of the
    field sampled at the grid's cell centres and nodes (the two extremes of that loss).
    """
    from scipy.ndimage import gaussian_filter, map_coordinates

    step = max(float(corr_px) / 4.0, 1e-6)
    w, h = size_px
    grid = g.standard_normal((int(h / step) + 6, int(w / step) + 6))
    grid = gaussian_filter(grid, sigma=2.0, mode="wrap")
    centres = 0.25 * (grid[:-1, :-1] + grid[1:, :-1] + grid[:-1, 1:] + grid[1:, 1:])
    scale = math.sqrt(0.5 * (float(np.mean(grid**2)) + float(np.mean(centres**2))))
    coords = np.vstack([np.asarray(y_px) / step + 2.0, np.asarray(x_px) / step + 2.0])
    return map_coordinates(grid, coords, order=1, mode="nearest") / scale


def acquire(
    camera: SimulatedCamera,
    view: TrueView,
    calibration: CameraCalibration | Any,
    rng: np.random.Generator | int | None = 0,
    *,
    texture_seed: int = 12345,
) -> Acquisition:
    """One acquisition from a cached :class:`TrueView` (steps 2–4 of the module docstring).

    Parameters
    ----------
    camera : SimulatedCamera
    view : TrueView
    calibration : CameraCalibration or ProjectionModel
        The model the camera converts with.
    rng : Generator or int
        This acquisition's noise.
    texture_seed : int
        Seed of the board's contrast field (fixed per scene: the same print, the same light).

    Returns
    -------
    Acquisition
    """
    gen = _rng(rng)
    seed = int(gen.integers(0, 2**31 - 1))
    g = np.random.default_rng(seed)
    conv = calibration.model if isinstance(calibration, CameraCalibration) else calibration
    v = view.v
    n_hits = int(v.size)
    keep = np.ones(n_hits, dtype=bool)
    if camera.sigma_px > 0:
        sv = camera.sigma_v(v)
        keep &= np.isfinite(sv)
        v = v + g.standard_normal(n_hits) * np.nan_to_num(sv)  # seed 001 eq. (2.8)
    v_min = float(getattr(camera.model, "min_virtual_depth", 2.0))
    below = v < v_min
    keep &= ~below
    n_drop = 0
    if camera.dropout > 0 and n_hits:
        c = view.contrast(camera.dropout_scale_mm, texture_seed)
        if camera.lighting_flicker > 0:
            c = c + camera.lighting_flicker * g.standard_normal(n_hits)
        thr = np.quantile(c, camera.dropout)
        low = c < thr
        n_drop = int(np.count_nonzero(low & keep))
        keep &= ~low
    pts = np.asarray(conv.to_metric(view.x_px[keep], view.y_px[keep], v[keep]), dtype=np.float64)
    flagged = ~np.all(np.isfinite(pts), axis=1)
    pts = pts[~flagged]
    if (camera.noise_floor_mm > 0 or camera.correlated_noise_mm > 0) and len(pts):
        dirs = view.ray_dirs[keep][~flagged]
        along = np.zeros(len(pts))
        if camera.noise_floor_mm > 0:
            along += g.standard_normal(len(pts)) * camera.noise_floor_mm
        if camera.correlated_noise_mm > 0:
            corr = camera.correlation_px or camera.micro_lens_diameter_px
            sel = np.flatnonzero(keep)[~flagged]
            along += camera.correlated_noise_mm * _correlated_field(
                view.x_px[sel], view.y_px[sel], tuple(camera.model.sensor_size_px), corr, g)
        pts = pts + dirs * along[:, None]
    counts = {
        "n_rays": view.n_rays,
        "n_hits": n_hits + view.n_unmappable,
        "n_unmappable": view.n_unmappable,
        "n_below_min_v": int(np.count_nonzero(below)),
        "n_dropout": n_drop,
        "n_flagged": int(np.count_nonzero(flagged)),
        "n_points": int(len(pts)),
    }
    return Acquisition(points_mm=pts, board_from_camera=view.board_from_camera.copy(), seed=seed, counts=counts)


def iter_capture(
    camera: SimulatedCamera,
    truth: Any,
    board_from_camera: np.ndarray,
    *,
    count: int = 1,
    calibration: CameraCalibration | Any | None = None,
    rng: np.random.Generator | int | None = 0,
    texture_seed: int = 12345,
) -> Iterator[Acquisition]:
    """Like :func:`capture`, one acquisition at a time (a 2-MP cloud is ~25 MB; 30 add up)."""
    if not isinstance(count, (int, np.integer)) or isinstance(count, bool) or count < 1:
        raise SimulationError(f"count: expected an integer >= 1, got {count!r}")
    gen = _rng(rng)
    bfc = np.asarray(board_from_camera, dtype=np.float64)
    if calibration is None:
        dist = float(np.linalg.norm(np.linalg.inv(bfc)[:3, 3]))
        calibration = camera_calibration(camera, distance_mm=dist, rng=gen)
    jitter = camera.pose_jitter_mm > 0 or camera.pose_jitter_rad > 0
    nominal_view = None if jitter else render_truth(camera, truth, bfc)
    for _ in range(int(count)):
        view = render_truth(camera, truth, _jitter_pose(bfc, camera, gen)) if jitter else nominal_view
        yield acquire(camera, view, calibration, gen, texture_seed=texture_seed)


def capture(
    camera: SimulatedCamera,
    truth: Any,
    board_from_camera: np.ndarray,
    *,
    count: int = 1,
    calibration: CameraCalibration | Any | None = None,
    rng: np.random.Generator | int | None = 0,
    texture_seed: int = 12345,
) -> list[Acquisition]:
    """Capture ``count`` acquisitions of a truth mesh.

    Parameters
    ----------
    camera : SimulatedCamera
    truth : BoardTruth
        Mesh in the board frame (``vertices_mm``, ``triangles``).
    board_from_camera : ndarray (4, 4)
        Nominal pose (:func:`board_pose`); each shot is jittered when the camera asks for it.
    count : int
        Number of acquisitions (>= 1).
    calibration : CameraCalibration or ProjectionModel, optional
        The model the camera converts with. Default: :func:`camera_calibration` with
        ``mode="calibrated"`` at this distance (so calibration error propagates).
    rng : Generator or int
        All randomness (noise, dropouts, jitter, default calibration) derives from it.
    texture_seed : int
        Seed of the board's contrast field.

    Returns
    -------
    list of Acquisition
    """
    return list(
        iter_capture(camera, truth, board_from_camera, count=count, calibration=calibration, rng=rng,
                     texture_seed=texture_seed)
    )


# ---------------------------------------------------------------------------- output
def _atomic_write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=str(path.parent))
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_pcd(path: str | Path, points_mm: np.ndarray, *, overwrite: bool = False) -> str:
    """Write a binary PCD (v0.7, float32 x y z, mm) atomically; returns its SHA-256.

    Raises
    ------
    FileExistsError
        When ``path`` exists and ``overwrite`` is False.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path}: exists; pass overwrite=True to replace it")
    pts = np.ascontiguousarray(np.asarray(points_mm, dtype=np.float32).reshape(-1, 3))
    n = len(pts)
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\n"
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n"
    ).encode("ascii")
    data = header + pts.tobytes()
    _atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _jsonable({f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)})
    return obj


def write_acquisitions(
    out_dir: str | Path,
    acquisitions: Iterable[Acquisition],
    *,
    camera: SimulatedCamera,
    calibration: CameraCalibration | None = None,
    board_spec: Any = None,
    distance_mm: float | None = None,
    prefix: str = "acq",
    seeds: dict | None = None,
    extra: dict | None = None,
    overwrite: bool = False,
    progress: Any = None,
) -> Path:
    """Write one PCD per acquisition (camera frame, mm) plus ``manifest.json``.

    The manifest holds, per file, the true ``board_from_camera`` pose, the seed and the counts;
    and once the camera (true model and effects), its calibration, the board spec and the seeds.
    When a manifest exists already, entries are merged by file name, so several runs (e.g. one
    per distance, each with its own ``prefix``) can share one directory. ``acquisitions`` may be
    a generator (:func:`iter_capture`): each cloud is written as it comes. Files are named
    ``{prefix}_001.pcd, ...``; existing ones are refused unless ``overwrite``.
    ``progress(i, file_name)`` is called after each file.

    Returns
    -------
    Path
        The manifest path.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest_path = out / "manifest.json"
    manifest: dict[str, Any] = {"format": "plenometry-simulation/1", "acquisitions": []}
    if manifest_path.exists():
        try:
            manifest = json.loads(manifest_path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise SimulationError(f"out_dir: existing {manifest_path} is not readable JSON ({exc})") from None
    entries = {e["file"]: e for e in manifest.get("acquisitions", [])}
    if not overwrite:
        clash = sorted(out.glob(f"{prefix}_[0-9][0-9][0-9].pcd"))
        if clash:
            raise FileExistsError(f"{clash[0]}: exists; pass overwrite=True (CLI: --overwrite) to replace it")
    for i, acq in enumerate(acquisitions):
        name = f"{prefix}_{i + 1:03d}.pcd"
        sha = write_pcd(out / name, acq.points_mm, overwrite=overwrite)
        if progress is not None:
            progress(i + 1, name)
        entries[name] = {
            "file": name,
            "sha256": sha,
            "distance_mm": None if distance_mm is None else float(distance_mm),
            "run": prefix,
            "board_from_camera": np.asarray(acq.board_from_camera).tolist(),
            "seed": acq.seed,
            "counts": acq.counts,
        }
    try:
        from importlib.metadata import version

        suite_version = version("plenometry")
    except Exception:  # noqa: BLE001 - metadata missing in a source tree
        suite_version = "unknown"
    runs = manifest.get("runs", {})
    runs[prefix] = _jsonable(
        {
            "distance_mm": distance_mm,
            "camera": camera.to_dict(),
            "calibration": None if calibration is None else calibration.to_dict(),
            "seeds": seeds or {},
            **(extra or {}),
        }
    )
    manifest.update(
        {
            "suite_version": suite_version,
            "units": "mm",
            "frame": "camera (origin main lens, +z to the scene)",
            "board": None if board_spec is None else _jsonable(board_spec.to_dict()),
            "runs": runs,
            "acquisitions": [entries[k] for k in sorted(entries)],
        }
    )
    _atomic_write_bytes(manifest_path, (json.dumps(_jsonable(manifest), indent=2) + "\n").encode())
    return manifest_path


# ---------------------------------------------------------------------------- thesis defaults
#: The default scene of the demo (seed 001 §3–4); see the module docstring for what each
#: parameter produces. ``calibration_sigma_px`` is per distance (the thesis' calibration was
#: worse at 75 cm).
THESIS_SCENE: dict[str, Any] = {
    "distances_mm": (450.0, 750.0),
    "acquisitions": 30,
    "micro_lens_diameter_px": 23.0,
    "sigma_px": 0.0175,
    "noise_floor_mm": 0.79,
    "correlated_noise_mm": 0.33,
    "dropout": 0.1,
    "lighting_flicker": 0.3,
    "tilt_x_rad": math.radians(2.0),
    "tilt_y_rad": math.radians(-1.5),
    "calibration_sigma_px": {450.0: 0.2, 750.0: 0.4},
    "calibration_poses": 8,
    "calibration_sigma_v": 0.0005,
    "calibration_terms": "none",
    "depth_distortion_d1": 2.2e-4,
    "depth_distortion_dd": -0.039,
}


def thesis_camera(model: Any = None, **changes: Any) -> SimulatedCamera:
    """The demo's camera: the default camera with the scene's depth distortion + its noise.

    ``model`` replaces the true optics (default: :func:`plenoptic.projection.default_camera`
    with ``d1``/``dd`` from :data:`THESIS_SCENE`); ``changes`` override SimulatedCamera fields.
    """
    if model is None:
        from plenoptic.projection import default_camera

        # the lens of the thesis scene is not perfect: radial depth distortion (seed 001 eq. 2.15)
        model = default_camera().replace(d1=THESIS_SCENE["depth_distortion_d1"], dd=THESIS_SCENE["depth_distortion_dd"])
    kw = {
        "micro_lens_diameter_px": THESIS_SCENE["micro_lens_diameter_px"],
        "sigma_px": THESIS_SCENE["sigma_px"],
        "noise_floor_mm": THESIS_SCENE["noise_floor_mm"],
        "correlated_noise_mm": THESIS_SCENE["correlated_noise_mm"],
        "dropout": THESIS_SCENE["dropout"],
        "lighting_flicker": THESIS_SCENE["lighting_flicker"],
    }
    kw.update(changes)
    return SimulatedCamera(model=model, **kw)


def expected_sigma_mm(camera: SimulatedCamera, distance_mm: Iterable[float] | float) -> np.ndarray:
    """Theoretical depth std at object distance(s), mm: eq. (2.10) on σ_v(v), plus the floors.

    Uses the true model's thin-lens mapping: ``σ_a = (a − f)² / f² · B · σ_v(v(a))`` combined in
    quadrature with ``noise_floor_mm`` and ``correlated_noise_mm``.
    """
    a = np.atleast_1d(np.asarray(distance_mm, dtype=np.float64))
    m = camera.model
    f = float(m.focal_length_mm)
    b = float(m.mla_sensor_distance_mm)
    pts = np.column_stack([np.zeros_like(a), np.zeros_like(a), a])
    v = np.asarray(m.to_virtual(pts)[2], dtype=np.float64).ravel()
    sig = (a - f) ** 2 / f**2 * b * camera.sigma_v(v)  # seed 001 eq. (2.10)
    return np.sqrt(sig**2 + camera.noise_floor_mm**2 + camera.correlated_noise_mm**2)
