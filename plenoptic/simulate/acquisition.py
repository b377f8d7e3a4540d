"""Poses, ray casting and acquisition of the simulated camera (seed 001 §2.3–2.5, §3–4).

Part of :mod:`plenoptic.simulate` (see there for what each step does and what the thesis
defaults produce): :func:`board_pose`, :func:`render_truth` (open3d ray casting, imported inside
it), :func:`acquire`, :func:`iter_capture`, :func:`capture` and the theory's
:func:`expected_sigma_mm` and :func:`sigma_theory`. Imports only :mod:`plenoptic.simulate.camera`, :mod:`plenoptic.depth`,
:mod:`plenoptic.simulate.calibration` and :mod:`_plenometry`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from _plenometry import as_generator, check_number
from plenoptic.simulate.calibration import CameraCalibration, camera_calibration
from plenoptic.simulate.camera import SimulatedCamera, SimulationError

__all__ = [
    "TrueView",
    "Acquisition",
    "board_pose",
    "render_truth",
    "acquire",
    "capture",
    "iter_capture",
    "expected_sigma_mm",
]


def _rng(rng: Any) -> np.random.Generator:
    return as_generator(rng, error=SimulationError)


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
    d = check_number("distance_mm", distance_mm, minimum=0, error=SimulationError)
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
        Unit directions of the pixels' lines of sight (for the metric noise floor).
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

    def preload_contrast(self, scale_mm: float, texture_seed: int, field_values: np.ndarray) -> None:
        """Take a contrast field computed elsewhere (another process's :meth:`contrast` of this view).

        Raises ValueError when ``field_values`` is not one finite value per hit (M,).
        """
        c = np.asarray(field_values, dtype=np.float64)
        if c.shape != self.v.shape or not np.isfinite(c).all():
            raise ValueError(
                f"field_values: expected {self.v.shape[0]} finite values (one per hit), got shape {c.shape}"
            )
        self._cache[("contrast", float(scale_mm), int(texture_seed))] = c


def _pixel_grid(model: Any, stride: int) -> tuple[np.ndarray, np.ndarray]:
    w, h = (int(s) for s in model.sensor_size_px)
    xs = np.arange(0, w, stride, dtype=np.float64)
    ys = np.arange(0, h, stride, dtype=np.float64)
    gx, gy = np.meshgrid(xs, ys)
    return gx.ravel(), gy.ravel()


def render_truth(camera: SimulatedCamera, truth: Any, board_from_camera: np.ndarray) -> TrueView:
    """Ray-cast the truth mesh once, noise free (step 1 in :mod:`plenoptic.simulate`).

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
    scene.add_triangles(o3d.core.Tensor((verts_c - centre).astype(np.float32)), o3d.core.Tensor(tris.astype(np.uint32)))
    gx, gy = _pixel_grid(model, camera.pixel_stride)
    v_lo = float(getattr(model, "min_virtual_depth", 2.0))
    # each pixel's line of sight: the points model.to_metric(x, y, v) for all v. Space III is
    # linear in v and the thin lens maps lines to lines, so it is a straight line (without lens
    # tilt exactly; with tilt and distortion nearly), through the front focal point. Rays start
    # on it near the lens (v_near, a few focal lengths out) and point to a mid-range v, so each
    # hit lies on its pixel: to_virtual gives the pixel back and a depth map holds it exactly.
    v_near = max(float(model.virtual_depth_from_object_distance(4.0 * model.focal_length_mm)), v_lo + 8.0)
    near = np.asarray(model.to_metric(gx, gy, np.full(gx.shape, v_near)), dtype=np.float64)
    far = np.asarray(model.to_metric(gx, gy, np.full(gx.shape, v_lo + 4.0)), dtype=np.float64)
    dirs = far - near
    ok = np.all(np.isfinite(dirs), axis=1) & np.all(np.isfinite(near), axis=1)
    norms = np.linalg.norm(dirs, axis=1)
    ok &= norms > 0
    dirs = dirs[ok] / norms[ok, None]
    origins = near[ok]
    n_rays = int(gx.size)
    rays = np.empty((dirs.shape[0], 6), dtype=np.float32)
    rays[:, :3] = (origins - centre).astype(np.float32)
    rays[:, 3:] = dirs.astype(np.float32)
    ans = scene.cast_rays(o3d.core.Tensor(rays))
    t_hit = ans["t_hit"].numpy()
    hit = np.isfinite(t_hit)
    prim = ans["primitive_ids"].numpy()[hit].astype(np.int64)
    d = dirs[hit]
    o = origins[hit]
    # float64 refinement on the hit triangle's plane: t = (n·p0 - n·o) / n·d
    v0, v1, v2 = verts_c[tris[:, 0]], verts_c[tris[:, 1]], verts_c[tris[:, 2]]
    tri_n = np.cross(v1 - v0, v2 - v0)  # per triangle (T is small), then gathered per hit
    tri_c = np.einsum("ij,ij->i", tri_n, v0)
    n = tri_n[prim]
    denom = np.einsum("ij,ij->i", n, d)
    good = np.abs(denom) > 1e-12
    t = np.where(good, (tri_c[prim] - np.einsum("ij,ij->i", n, o)) / np.where(good, denom, 1.0), t_hit[hit])
    pts = o + d * t[:, None]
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


def _correlated_field(
    x_px: np.ndarray, y_px: np.ndarray, size_px: tuple[int, int], corr_px: float, g: np.random.Generator
) -> np.ndarray:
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
    seed: int | None = None,
) -> Acquisition:
    """One acquisition from a cached :class:`TrueView` (steps 2–4 in :mod:`plenoptic.simulate`).

    Parameters
    ----------
    camera : SimulatedCamera
    view : TrueView
    calibration : CameraCalibration or ProjectionModel
        The model the camera converts with.
    rng : Generator or int
        This acquisition's noise: one integer is drawn from it, the acquisition's own seed.
    texture_seed : int
        Seed of the board's contrast field (fixed per scene: the same print, the same light).
    seed : int, optional
        That seed, drawn beforehand (``int(rng.integers(0, 2**31 - 1))``); ``rng`` is then not
        used. Drawing the seeds of a run first lets its acquisitions be made in any order, or
        in parallel, and equal the sequential ones.

    Returns
    -------
    Acquisition
    """
    if seed is None:
        seed = int(_rng(rng).integers(0, 2**31 - 1))
    g = np.random.default_rng(int(seed))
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
    # the kept hits by index, gathered once per array (a 2-MP view has ~1 M hits; every boolean
    # mask or temporary of that size is a pass over memory, and this ran 0.6 s an acquisition)
    sel = np.flatnonzero(keep)
    pts = np.asarray(conv.to_metric(view.x_px[sel], view.y_px[sel], v[sel]), dtype=np.float64)
    # rows finite column by column (np.isfinite(pts).all(axis=1) is several times slower)
    flagged = ~(np.isfinite(pts[:, 0]) & np.isfinite(pts[:, 1]) & np.isfinite(pts[:, 2]))
    n_flagged = int(np.count_nonzero(flagged))
    if n_flagged:
        pts, sel = pts[~flagged], sel[~flagged]
    if (camera.noise_floor_mm > 0 or camera.correlated_noise_mm > 0) and len(pts):
        along = np.zeros(len(pts))
        if camera.noise_floor_mm > 0:
            along += g.standard_normal(len(pts)) * camera.noise_floor_mm
        if camera.correlated_noise_mm > 0:
            corr = camera.correlation_px or camera.micro_lens_diameter_px
            along += camera.correlated_noise_mm * _correlated_field(
                view.x_px[sel], view.y_px[sel], tuple(camera.model.sensor_size_px), corr, g
            )
        dirs = view.ray_dirs[sel]  # a copy (fancy indexing): scaled in place, then added in place
        dirs *= along[:, None]
        if not pts.flags.writeable:  # to_metric's own new array is; a duck-typed model's may not be
            pts = pts.copy()
        pts += dirs
    counts = {
        "n_rays": view.n_rays,
        "n_hits": n_hits + view.n_unmappable,
        "n_unmappable": view.n_unmappable,
        "n_below_min_v": int(np.count_nonzero(below)),
        "n_dropout": n_drop,
        "n_flagged": n_flagged,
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
    """Like :func:`capture`, one acquisition at a time (a 2-MP cloud is ~25 MB; 30 add up).

    Parameters
    ----------
    camera, truth, board_from_camera, count, calibration, rng, texture_seed
        As for :func:`capture`.
    """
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
        iter_capture(
            camera, truth, board_from_camera, count=count, calibration=calibration, rng=rng, texture_seed=texture_seed
        )
    )


# ---------------------------------------------------------------------------- theory
def expected_sigma_mm(camera: SimulatedCamera, distance_mm: Iterable[float] | float) -> np.ndarray:
    """Theoretical depth std at object distance(s), mm: eq. (2.10) on σ_v(v), plus the floors.

    Uses the true model's virtual depth on the optical axis (``model.to_virtual``):
    ``σ_a = (a − f)² / f² · B · σ_v(v(a))`` combined in quadrature with ``noise_floor_mm`` and
    ``correlated_noise_mm`` (:func:`plenoptic.depth.sigma_with_floors_mm`).

    Parameters
    ----------
    camera : SimulatedCamera
    distance_mm : float or array_like (N,)
        Object distances from the main lens, mm.

    Returns
    -------
    ndarray (N,)
        σ in mm (NaN where no micro images pair, ``v`` too small).

    Raises
    ------
    plenoptic.depth.DepthError
        For a distance not beyond the focal length (no real image).
    """
    from plenoptic.depth import sigma_object_distance_mm, sigma_with_floors_mm

    a = np.atleast_1d(np.asarray(distance_mm, dtype=np.float64))
    m = camera.model
    f = float(m.focal_length_mm)
    b = float(m.mla_sensor_distance_mm)
    pts = np.column_stack([np.zeros_like(a), np.zeros_like(a), a])
    v = np.asarray(m.to_virtual(pts)[2], dtype=np.float64).ravel()
    sig = sigma_object_distance_mm(a, f, b, camera.sigma_v(v))  # seed 001 eq. (2.10)
    return sigma_with_floors_mm(sig, camera.noise_floor_mm, camera.correlated_noise_mm)


def sigma_theory(camera: SimulatedCamera, distances_mm: Any = None) -> dict[str, np.ndarray]:
    """σ(a_L) of the depth-accuracy theory for a simulated camera, with and without its floors.

    The thin-lens :class:`plenoptic.depth.DepthAccuracy` of the camera's true model (seed 001
    eq. 2.8 with the stepping baseline, eq. 2.10), and the same σ with the camera's
    ``noise_floor_mm`` and ``correlated_noise_mm`` in quadrature (what the simulation adds).

    Parameters
    ----------
    camera : SimulatedCamera
    distances_mm : array_like (N,), optional
        Object distances, mm. Default: 121 points from 400 mm to 1000 mm (or to just before the
        farthest measurable distance, when that is nearer).

    Returns
    -------
    dict of ndarray (N,)
        ``distance_mm``, ``virtual_depth``, ``baseline_px``, ``sigma_theory_mm`` (eq. 2.10 on
        σ_v; NaN beyond the measurable range) and ``sigma_mm`` (with the floors).
    """
    from plenoptic.depth import DepthAccuracy, sigma_with_floors_mm

    m = camera.model
    acc = DepthAccuracy(
        focal_length_mm=float(m.focal_length_mm),
        mla_sensor_distance_mm=float(m.mla_sensor_distance_mm),
        b_l0_mm=float(m.mla_lens_distance_mm),
        micro_lens_diameter_px=float(camera.micro_lens_diameter_px),
        sigma_px=float(camera.sigma_px),
        min_virtual_depth=float(m.min_virtual_depth),
    )
    a = (
        np.linspace(400.0, min(1000.0, acc.max_distance_mm - 1e-6), 121)
        if distances_mm is None
        else np.asarray(distances_mm, float)
    )
    sig = acc.sigma_distance_mm(a, out_of_range="nan")
    return {
        "distance_mm": a,
        "virtual_depth": acc.virtual_depth(a),
        "baseline_px": acc.baseline_px(a),
        "sigma_theory_mm": sig,
        "sigma_mm": sigma_with_floors_mm(sig, float(camera.noise_floor_mm), float(camera.correlated_noise_mm)),
    }
