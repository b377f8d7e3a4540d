"""Analytic captures of a planar circle-grid target through a ``ProjectionModel``.

What a focused plenoptic camera hands over for a calibration shot — a total-focus image and a
virtual-depth map on the sensor's pixel grid — computed from the projection model itself,
without tracing rays through micro lenses (the ray tracer of ``plenoptic.raw`` does that):

- pixel ``(x, y)`` sees the plane where ``model.to_metric(x, y, v)`` lies on it; ``v`` is found by
  the secant method (exact after one step when no optional term bends the pixel's line of
  sight; tolerance 1e-12 in v, at most 30 iterations, non-converged pixels get no depth);
- the total-focus image is the target's reflectance there (dots dark on a light plate, a
  background value off the plate), the pixels that straddle a dot edge supersampled
  ``supersample``² times; optional Gaussian blur and noise;
- the virtual-depth map is that ``v`` on the plate (NaN off it and below ``min_virtual_depth``),
  with optional noise ``sigma_v (v / 2)^2`` (the ``sigma_v ∝ v^2`` law of seed 001 eq. 2.8).

The grid is given as plain numbers (:class:`PlanarDotGrid`), in the target frame of
``targets.circle_grid`` (origin at the grid centre, x along columns, y along rows, z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from _plenometry import as_generator
from plenoptic.projection import ProjectionModel

__all__ = ["PlanarDotGrid", "AnalyticCapture", "pixel_points_on_plane", "render_dot_grid_capture"]

_TOL_V = 1e-12
_MAX_ITER = 30


@dataclass(frozen=True)
class PlanarDotGrid:
    """A circle-grid target as plain numbers (lengths in mm).

    ``mark_diameter_mm = 0`` means the mark is a missing dot. ``plate_size_mm`` is the plate's
    (width, height), centred on the grid. ``offsets_mm`` (optional, ``(rows·cols, 2)``, row-major)
    moves each drawn dot off its lattice position in the target plane: what a detector then
    finds differs from the nominal grid by it (the demo uses it for the total-focus image's
    per-dot displacement, see :func:`render_dot_grid_capture`).
    """

    rows: int
    cols: int
    pitch_mm: float
    dot_diameter_mm: float
    mark_row: int
    mark_col: int
    mark_diameter_mm: float
    plate_size_mm: tuple[float, float]
    offsets_mm: Any = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.offsets_mm is not None:
            off = np.asarray(self.offsets_mm, dtype=np.float64)
            if off.shape != (self.rows * self.cols, 2) or not np.isfinite(off).all():
                raise ValueError(
                    f"offsets_mm: expected finite ({self.rows * self.cols}, 2) offsets (one per dot), got shape {off.shape}"
                )
            object.__setattr__(self, "offsets_mm", off)

    def nearest_dot(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Row-major index ``row * cols + col`` of the lattice cell nearest target point ``(u, v)``."""
        p = self.pitch_mm
        col = np.clip(np.rint(np.asarray(u) / p + (self.cols - 1) / 2), 0, self.cols - 1).astype(np.int64)
        row = np.clip(np.rint(np.asarray(v) / p + (self.rows - 1) / 2), 0, self.rows - 1).astype(np.int64)
        return row * self.cols + col

    def centres_mm(self) -> np.ndarray:
        """Dot centres (rows·cols, 3), row-major, z = 0 (the missing mark included)."""
        r, c = np.meshgrid(np.arange(self.rows), np.arange(self.cols), indexing="ij")
        x = (c.ravel() - (self.cols - 1) / 2) * self.pitch_mm
        y = (r.ravel() - (self.rows - 1) / 2) * self.pitch_mm
        return np.column_stack([x, y, np.zeros(x.size)])

    def signed_distance_mm(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Distance from target point ``(u, v)`` to the nearest dot edge (negative inside a dot)."""
        p = self.pitch_mm
        col = np.clip(np.rint(u / p + (self.cols - 1) / 2), 0, self.cols - 1)
        row = np.clip(np.rint(v / p + (self.rows - 1) / 2), 0, self.rows - 1)
        du = u - (col - (self.cols - 1) / 2) * p
        dv = v - (row - (self.rows - 1) / 2) * p
        off = self.offsets_mm
        if off is not None:
            k = (row * self.cols + col).astype(np.int64)
            du, dv = du - off[k, 0], dv - off[k, 1]
        is_mark = (row == self.mark_row) & (col == self.mark_col)
        radius = np.where(is_mark, self.mark_diameter_mm / 2, self.dot_diameter_mm / 2)
        dist = np.where(is_mark & (self.mark_diameter_mm <= 0), np.inf, np.hypot(du, dv) - radius)
        if self.mark_diameter_mm > 0:  # a large mark reaches beyond its own lattice cell
            mu = u - (self.mark_col - (self.cols - 1) / 2) * p
            mv = v - (self.mark_row - (self.rows - 1) / 2) * p
            if off is not None:
                mu, mv = (
                    mu - off[self.mark_row * self.cols + self.mark_col, 0],
                    mv - off[self.mark_row * self.cols + self.mark_col, 1],
                )
            dist = np.minimum(dist, np.hypot(mu, mv) - self.mark_diameter_mm / 2)
        return dist


@dataclass(frozen=True)
class AnalyticCapture:
    """Total-focus image and virtual-depth map of one pose (both (H, W), ``[y, x]``)."""

    total_focus: np.ndarray
    virtual_depth: np.ndarray
    n_not_converged: int


def _check_pose(camera_from_target: Any) -> np.ndarray:
    t = np.asarray(camera_from_target, dtype=np.float64)
    if t.shape != (4, 4) or not np.isfinite(t).all():
        raise ValueError(f"camera_from_target: expected a finite 4x4 transform, got shape {t.shape}")
    if not np.allclose(t[:3, :3].T @ t[:3, :3], np.eye(3), atol=1e-9):
        raise ValueError("camera_from_target: the rotation part is not orthonormal")
    return t


def pixel_points_on_plane(
    model: ProjectionModel, x_px: np.ndarray, y_px: np.ndarray, camera_from_target: Any, *, v0: float = 6.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where pixels see the target plane ``z_target = 0``.

    Parameters
    ----------
    model : ProjectionModel
    x_px, y_px : ndarray (N,)
    camera_from_target : array_like (4, 4)
    v0 : float, default 6
        Starting virtual depth of the secant iteration.

    Returns
    -------
    target_uv_mm : ndarray (N, 2)
        Target-frame point seen (mm).
    v : ndarray (N,)
        Its virtual depth (may lie below ``min_virtual_depth``).
    converged : ndarray of bool (N,)
    """
    from plenoptic.images._kernels import model_params, plane_hits  # numba: compiled when first used

    t = np.ascontiguousarray(_check_pose(camera_from_target))
    x = np.ascontiguousarray(x_px, dtype=np.float64).ravel()
    y = np.ascontiguousarray(y_px, dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x_px, y_px: expected arrays of one length, got {x.size} and {y.size}")
    prm, rot = model_params(model, 0.0)
    uv = np.empty((x.size, 2))
    vb = np.empty(x.size)
    ok = np.empty(x.size, dtype=np.bool_)
    # per pixel the secant of the docstring, in one compiled pass (numpy's version spent 1.5 s of a
    # 4.5 s capture re-indexing the pixels still iterating)
    plane_hits(x, y, prm, rot, t, float(model.min_virtual_depth), float(v0), _TOL_V, _MAX_ITER, uv, vb, ok)
    return uv, vb, ok


def render_dot_grid_capture(
    model: ProjectionModel,
    grid: PlanarDotGrid,
    camera_from_target: Any,
    *,
    supersample: int = 4,
    plate: float = 0.9,
    dot: float = 0.1,
    background: float = 0.3,
    blur_sigma_px: float = 0.0,
    noise_sigma: float = 0.0,
    sigma_v: float = 0.0,
    dot_depth_offsets: Any = None,
    rng: np.random.Generator | int | None = None,
) -> AnalyticCapture:
    """Total-focus image and virtual-depth map of a circle grid seen by ``model``.

    Parameters
    ----------
    model : ProjectionModel
        The camera (its ``sensor_size_px`` is the image size).
    grid : PlanarDotGrid
    camera_from_target : array_like (4, 4)
    supersample : int, default 4
        Samples per axis in pixels that straddle a dot edge.
    plate, dot, background : float
        Reflectance of the plate, the dots, and what lies off the plate (image units, 0..1).
    blur_sigma_px, noise_sigma : float, default 0
        Gaussian blur and additive Gaussian noise of the total-focus image.
    sigma_v : float, default 0
        Virtual-depth noise at v = 2, scaled by ``(v/2)^2`` (seed 001 eq. 2.8).
    dot_depth_offsets : array_like (rows·cols,), optional
        A virtual-depth error shared by all pixels nearest each dot (at v = 2, scaled by
        ``(v/2)^2``): the depth a camera estimates for one feature errs as a whole.
    rng : Generator or int, optional

    Returns
    -------
    AnalyticCapture
    """
    gen = as_generator(rng)
    w, h = model.sensor_size_px
    x0, x1, y0, y1 = _plate_window(model, grid, camera_from_target)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    xf, yf = xx.ravel().astype(np.float64), yy.ravel().astype(np.float64)
    uv, v, ok = pixel_points_on_plane(model, xf, yf, camera_from_target)
    ww, hh = x1 - x0, y1 - y0
    dist = grid.signed_distance_mm(uv[:, 0], uv[:, 1])
    # plate mm per pixel near each pixel, from the neighbour in x (the finer axis is enough here)
    step = np.hypot(*(np.diff(uv.reshape(hh, ww, 2), axis=1, append=np.nan).reshape(-1, 2)).T)
    step = np.where(np.isfinite(step), step, np.nanmedian(step))
    cover = (dist <= 0).astype(np.float64)
    edge = np.flatnonzero(ok & (np.abs(dist) < 1.5 * step))
    if edge.size:
        s = int(supersample)
        off = (np.arange(s) + 0.5) / s - 0.5
        ox, oy = (a.ravel() for a in np.meshgrid(off, off))
        sx = (xf[edge, None] + ox[None, :]).ravel()
        sy = (yf[edge, None] + oy[None, :]).ravel()
        suv, _, _ = pixel_points_on_plane(model, sx, sy, camera_from_target)
        cover[edge] = (grid.signed_distance_mm(suv[:, 0], suv[:, 1]) <= 0).reshape(edge.size, -1).mean(axis=1)
    pw, ph = grid.plate_size_mm
    on_plate = ok & (np.abs(uv[:, 0]) <= pw / 2) & (np.abs(uv[:, 1]) <= ph / 2)
    img = np.full((h, w), float(background))
    img[y0:y1, x0:x1] = np.where(on_plate, plate + (dot - plate) * cover, background).reshape(hh, ww)
    if blur_sigma_px > 0:
        from scipy.ndimage import gaussian_filter

        # off the window the image is the constant background, which the blur leaves as it is: blur
        # the window grown by the kernel's reach (scipy truncates at 4 sigma) - the same values
        r = int(np.ceil(4.0 * blur_sigma_px)) + 1
        a0, a1, b0, b1 = max(0, y0 - 2 * r), min(h, y1 + 2 * r), max(0, x0 - 2 * r), min(w, x1 + 2 * r)
        img[a0:a1, b0:b1] = gaussian_filter(img[a0:a1, b0:b1], blur_sigma_px, mode="nearest")
    if noise_sigma > 0:
        img = img + gen.normal(0.0, noise_sigma, img.shape)
    depth = np.full((h, w), np.nan)
    depth[y0:y1, x0:x1] = np.where(on_plate & (v >= model.min_virtual_depth), v, np.nan).reshape(hh, ww)
    if dot_depth_offsets is not None:
        off = np.asarray(dot_depth_offsets, dtype=np.float64)
        if off.shape != (grid.rows * grid.cols,) or not np.isfinite(off).all():
            raise ValueError(
                f"dot_depth_offsets: expected {grid.rows * grid.cols} finite values, got shape {off.shape}"
            )
        win = depth[y0:y1, x0:x1]
        win += (off[grid.nearest_dot(uv[:, 0], uv[:, 1])].reshape(hh, ww)) * (win / 2.0) ** 2
    if sigma_v > 0:
        depth = depth + gen.normal(0.0, 1.0, depth.shape) * sigma_v * (depth / 2.0) ** 2
    return AnalyticCapture(total_focus=np.clip(img, 0.0, 1.0), virtual_depth=depth, n_not_converged=int((~ok).sum()))


def _plate_window(model: ProjectionModel, grid: PlanarDotGrid, camera_from_target: Any) -> tuple[int, int, int, int]:
    """Pixel window ``(x0, x1, y0, y1)`` holding the plate: a pass on every 8th pixel, grown by
    16 px (only these pixels are solved; the rest see the background)."""
    w, h = model.sensor_size_px
    gy, gx = np.mgrid[0:h:8, 0:w:8]
    uv, _, ok = pixel_points_on_plane(model, gx.ravel().astype(float), gy.ravel().astype(float), camera_from_target)
    pw, ph = grid.plate_size_mm
    hit = ok & (np.abs(uv[:, 0]) <= pw / 2) & (np.abs(uv[:, 1]) <= ph / 2)
    if not hit.any():
        return 0, w, 0, h
    xs, ys = gx.ravel()[hit], gy.ravel()[hit]
    return max(0, xs.min() - 16), min(w, xs.max() + 17), max(0, ys.min() - 16), min(h, ys.max() + 17)
