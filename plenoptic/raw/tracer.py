"""Rendering a raw plenoptic image: the public face of the numba ray tracer.

What is modelled (issue 11 §2)
------------------------------
Each pixel is sampled by ``rays_per_pixel`` rays, stratified over the pixel area (a jittered
grid) and over the micro-lens aperture (a jittered Vogel spiral, strata permuted against the pixel
strata); random jitter from a counter-based hash of (seed, pixel, ray), so the same seed gives the
same image. Each ray is traced backwards: sensor → its micro lens (ideal thin lens of the lens
type's focal length, circular aperture of one pitch) → exit pupil (a disc at ``D``; rays outside
are lost) → optional rim stop (mechanical vignetting) → main lens (ideal thin lens, principal
planes H2/H1, unit magnification between them) → the scene (a textured height field, hit
analytically cell by cell). With ``crosstalk=True`` the apertures of the neighbouring lenses are
sampled as well (a lens is skipped when its bundle cannot reach the pupil), so light from a
neighbour's micro image lands where the geometry puts it. Defocus per lens type, micro-image
borders and their overlap, the micro-image centre offsets (seed 000 eq. 18–19) and vignetting
(pupil and rim clipping, and the natural cos⁴ of the object-side ray angle, seed 004 eq. 2.98) all
follow from the geometry. Each ray carries ``cos⁴θ × L``; the relative irradiance of a pixel is
the sum over the sampled lenses of the mean over their rays, so 1 is a pixel that sees the whole
pupil through its own lens on the axis, under a white surface at illuminance 1. The ideal thin
lenses in tangent form conserve the paraxial étendue, so a white scene's energy is conserved.

What is neglected, and why
--------------------------
- Aberrations of main and micro lenses (ideal thin lenses), chromatic effects, distortion.
- Diffraction: the micro lenses work at ``N = B / pitch`` (≈ 2 for the R12-like camera), Airy
  radius ``1.22 λ N`` ≈ 1.3 µm = 0.24 px at 550 nm beside 5.5 µm pixels
  (:meth:`RawCamera.airy_radius_px`); for the standard plenoptic presets (N ≈ 22 with f_s =
  2.75 mm) it is ≈ 15 µm, 1.6 px of 9 µm — stated, not modelled.
- Inter-reflections, shadows, non-Lambertian reflectance, polarisation; the micro-lens array's
  substrate and gaps (no light passes between the circular apertures).
- Sensor: photo-response non-uniformity, dark current, pixel crosstalk (see :mod:`plenoptic.raw.sensor`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plenoptic.mla import CalibData
from plenoptic.raw.camera import RawCamera, RawError
from plenoptic.raw.scenes import Scene
from plenoptic.raw.sensor import SensorNoise, expose

__all__ = ["RawImage", "render", "render_irradiance"]


@dataclass(frozen=True)
class RawImage:
    """A rendered raw image and its truth.

    Attributes
    ----------
    raw : ndarray (H, W) uint16 or None
        Digital numbers (None when rendered without a sensor model).
    irradiance : ndarray (H, W) float64
        Relative irradiance (see the module notes), noise-free.
    virtual_depth : ndarray (H, W) float64 or None
        True virtual depth of what each pixel sees (weighted mean over its rays; NaN: no surface).
    points_mm : ndarray (H, W, 3) float64 or None
        True camera-frame object point per pixel (weighted mean over its rays; NaN: no surface).
    window_px : (int, int, int, int)
        ``(x0, y0, width, height)`` of the rendered window on the sensor.
    calib : CalibData
        The camera's ``RayCalibData`` (micro-image grid of the whole sensor).
    """

    raw: np.ndarray | None
    irradiance: np.ndarray
    virtual_depth: np.ndarray | None
    points_mm: np.ndarray | None
    window_px: tuple[int, int, int, int]
    calib: CalibData


def _window(camera: RawCamera, window_px) -> tuple[int, int, int, int]:
    w, h = camera.sensor_size_px
    if window_px is None:
        return (0, 0, w, h)
    try:
        x0, y0, ww, hh = (int(v) for v in window_px)
    except (TypeError, ValueError):
        raise RawError(f"window_px: expected (x0, y0, width, height), got {window_px!r}") from None
    if ww < 1 or hh < 1 or x0 < 0 or y0 < 0 or x0 + ww > w or y0 + hh > h:
        raise RawError(f"window_px: expected a window inside the {w} x {h} sensor, got {window_px!r}")
    return (x0, y0, ww, hh)


def _type_table(camera: RawCamera, win, lat, toffs, nbr, basis) -> tuple[np.ndarray, np.ndarray]:
    """Lens types of every lens a pixel of ``win`` samples, as a table and its first lattice index."""
    from plenoptic.raw._kernels import type_table  # numba: imported when first used

    x0, y0, w, h = win
    pp = np.asarray(camera.principal_point_px, dtype=np.float64)
    corners = np.array([[x0, y0], [x0 + w - 1, y0], [x0, y0 + h - 1], [x0 + w - 1, y0 + h - 1]], dtype=np.float64)
    lens_xy = pp + (corners - pp) / (1.0 + camera.mla_sensor_distance_mm / camera.exit_pupil_distance_mm)
    q = (lens_xy - np.asarray(camera.mla.offset_px, dtype=np.float64)) @ np.linalg.inv(basis).T
    reach = int(np.abs(nbr).max()) if len(nbr) else 0  # the own lens is floor(q) or floor(q) + 1
    lo = np.floor(q.min(axis=0)).astype(np.int64) - 1 - reach
    hi = np.floor(q.max(axis=0)).astype(np.int64) + 2 + reach
    table = np.empty((int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1), dtype=np.int64)
    type_table(int(lo[0]), int(lo[1]), lat, np.asarray(camera.mla.sub_grid_base, dtype=np.float64), toffs, table)
    return table, lo


def _kernel_args(camera: RawCamera, scene: Scene, crosstalk: bool, win):
    g = camera.mla
    basis = g.basis_px()
    lat = np.array([g.lens_base_x, g.lens_base_y], dtype=np.float64).T
    toffs = np.array([t.offset for t in g.lens_types], dtype=np.float64)
    tfocal = np.array([t.focal_length_mm for t in g.lens_types], dtype=np.float64)
    nbr = g.neighbour_offsets(1.5 if g.is_hexagonal else 1.5) if crosstalk else np.zeros((0, 2), np.int64)
    rim_w = -1.0 if camera.rim_distance_mm is None else camera.rim_distance_mm
    rim_r2 = 0.0 if camera.rim_diameter_mm is None else (camera.rim_diameter_mm / 2.0) ** 2
    cam = np.array(
        [
            camera.pixel_size_mm, camera.principal_point_px[0], camera.principal_point_px[1],
            camera.mla_sensor_distance_mm, camera.exit_pupil_distance_mm, (camera.exit_pupil_diameter_mm / 2.0) ** 2,
            rim_w, rim_r2, camera.lens_to_mla_mm, camera.main_focal_length_mm,
            camera.principal_plane_separation_mm, camera.lens_pitch_mm / 2.0,
        ],
        dtype=np.float64,
    )  # fmt: skip
    ttab, t0 = _type_table(camera, win, lat, toffs, nbr, basis)
    m = scene.camera_from_surface
    fin = scene.heights_mm[np.isfinite(scene.heights_mm)]
    hmax = float(fin.max()) if fin.size else -1e300
    # the field stands on its frame's z = 0 (the board's plate bottom, a sheet's plane), or lower
    floor = min(0.0, float(fin.min())) if fin.size else 0.0
    grid = np.array([*scene.grid_origin_mm, *scene.cell_size_mm, floor], dtype=np.float64)
    texgeo = np.array([*scene.texture_origin_mm, scene.texel_mm], dtype=np.float64)
    return (
        cam, basis, np.linalg.inv(basis), np.asarray(g.offset_px, dtype=np.float64), lat,
        np.asarray(g.sub_grid_base, dtype=np.float64), toffs, ttab, t0, tfocal, np.ascontiguousarray(nbr, dtype=np.int64),
        np.ascontiguousarray(m[:3, :3]), np.ascontiguousarray(m[:3, 3]), scene.heights_mm, grid, hmax,
        scene.texture, texgeo, float(scene.background), float(scene.illuminance),
    )  # fmt: skip


def render_irradiance(
    camera: RawCamera,
    scene: Scene,
    *,
    rays_per_pixel: int = 8,
    window_px=None,
    crosstalk: bool = True,
    truth: bool = True,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Noise-free relative irradiance (H, W) and, with ``truth``, virtual depth (H, W) and points (H, W, 3).

    See :func:`render` for the parameters.
    """
    n = int(rays_per_pixel)
    if n != rays_per_pixel or n < 1:
        raise RawError(f"rays_per_pixel: expected an integer >= 1, got {rays_per_pixel!r}")
    if int(seed) != seed or seed < 0:
        raise RawError(f"seed: expected an integer >= 0, got {seed!r}")
    win = _window(camera, window_px)
    x0, y0, w, h = win
    out_e = np.zeros((h, w), dtype=np.float64)
    out_v = np.empty((h, w) if truth else (1, 1), dtype=np.float64)
    out_p = np.empty((h, w, 3) if truth else (1, 1, 3), dtype=np.float64)
    import numba

    from plenoptic.raw._kernels import render_kernel  # numba: imported when first used

    args = _kernel_args(camera, scene, crosstalk, win)
    # rows in chunks of 4 handed out as threads free up: the cost per row varies (vignetting, the
    # object's extent) and the 2 cores are shared, so a static split leaves one thread idle
    with numba.parallel_chunksize(4):
        render_kernel(np.array(win, dtype=np.int64), n, int(seed), *args, out_e, out_v, out_p, bool(truth))
    return out_e, (out_v if truth else None), (out_p if truth else None)


def render(
    camera: RawCamera,
    scene: Scene,
    *,
    rays_per_pixel: int = 8,
    noise: SensorNoise | None = SensorNoise(),
    window_px=None,
    crosstalk: bool = True,
    truth: bool = True,
    seed: int = 0,
) -> RawImage:
    """Render the raw image of ``scene`` seen by ``camera``.

    Parameters
    ----------
    camera : RawCamera
        :func:`plenoptic.raw.r12_like_camera` or :func:`plenoptic.raw.spc_camera`.
    scene : Scene
        :func:`plenoptic.raw.textured_plane`, :func:`~plenoptic.raw.stepped_board`,
        :func:`~plenoptic.raw.circle_grid`, :func:`~plenoptic.raw.uniform_scene`.
    rays_per_pixel : int, default 8
        Rays per pixel and sampled lens.
    noise : SensorNoise or None
        Sensor model; None returns no digital image (``raw`` is None).
    window_px : (x0, y0, width, height), optional
        Render only this window of the sensor (tests, crops, the pixels that see the objects).
    crosstalk : bool, default True
        Also sample the neighbouring lenses' apertures (see the module notes).
    truth : bool, default True
        Also return the true virtual depth and object point per pixel.
    seed : int, default 0
        Seed of the ray jitter and of the sensor noise.

    Returns
    -------
    RawImage
    """
    e, v, p = render_irradiance(
        camera, scene, rays_per_pixel=rays_per_pixel, window_px=window_px, crosstalk=crosstalk, truth=truth, seed=seed
    )
    win = _window(camera, window_px)
    raw = None
    if noise is not None:
        raw, _ = expose(e, noise, np.random.default_rng([int(seed), 0x5EED]), origin_px=win[:2])
    return RawImage(raw, e, v, p, win, camera.calib_data())
