"""Virtual-depth map → metric point cloud through a ``ProjectionModel`` (seed 001 §2.4).

Pure functions on arrays: the map, a pixel stride and the camera model in, the organised cloud
and per-point status counts out. Every point goes through the chain of
``ProjectionModel.to_metric_checked`` (seed 001 eqs. 2.13-2.18 and its flags), fused into one numba
pass over the grid (:mod:`plenoptic.images._kernels`): 12 MP in numpy took 2.1 s on the 2-core
build machine, most of it in twenty full-size temporaries.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from plenoptic.projection import PointStatus, ProjectionModel

__all__ = ["CloudStatus", "DepthCloud", "cloud_from_depth_map", "depth_map_from_points", "STATUS_NAMES"]

# the allowance in v of ProjectionModel.to_metric_checked's minimum-virtual-depth flag (a point at
# exactly v_min survives a round trip); test_cloud checks the two flag the same points
_V_TOL = 1e-9


class CloudStatus:
    """Per-point status codes of :func:`cloud_from_depth_map` (uint8).

    The :class:`plenoptic.projection.PointStatus` codes, plus ``OUTSIDE_SENSOR``.
    """

    OK = int(PointStatus.OK)
    NO_DEPTH = int(PointStatus.NONFINITE)
    BELOW_MIN_VIRTUAL_DEPTH = int(PointStatus.BELOW_MIN_VIRTUAL_DEPTH)
    BEHIND_LENS = int(PointStatus.BEHIND_LENS)
    NOT_CONVERGED = int(PointStatus.NOT_CONVERGED)
    OUTSIDE_SENSOR = 10


#: status code -> name used in the counts
STATUS_NAMES = {
    CloudStatus.OK: "ok",
    CloudStatus.NO_DEPTH: "no_depth",
    CloudStatus.BELOW_MIN_VIRTUAL_DEPTH: "below_v_min",
    CloudStatus.BEHIND_LENS: "behind_lens",
    CloudStatus.NOT_CONVERGED: "not_converged",
    CloudStatus.OUTSIDE_SENSOR: "outside_sensor",
}


@dataclass(frozen=True)
class DepthCloud:
    """The metric cloud of a virtual-depth map, in the map's (strided) pixel order.

    Attributes
    ----------
    points_mm : ndarray, shape (h, w, 3), float64
        Camera-frame points (mm), NaN where ``status != 0``; ``h, w`` the strided map size.
    x_px, y_px : ndarray, shape (w,) and (h,)
        Pixel columns and rows sampled (``arange(0, W, stride)``).
    status : ndarray, shape (h, w), uint8
        :class:`CloudStatus` codes.
    counts : dict of str -> int
        Points per status name (:data:`STATUS_NAMES`; every name present, zeros included).
    pixel_stride : int
    map_shape : (int, int)
        ``(H, W)`` of the full map.
    """

    points_mm: np.ndarray
    x_px: np.ndarray
    y_px: np.ndarray
    status: np.ndarray
    counts: dict[str, int]
    pixel_stride: int
    map_shape: tuple[int, int]

    @property
    def valid(self) -> np.ndarray:
        """``(h, w)`` bool: points with status OK."""
        return self.status == CloudStatus.OK

    def valid_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Valid points ``(N, 3)`` and their flat pixel index ``y_px * W + x_px`` in the full map ``(N,)``."""
        ok = self.valid
        yy, xx = np.nonzero(ok)
        return self.points_mm[ok], self.y_px[yy] * self.map_shape[1] + self.x_px[xx]


def _project_grid(
    model: ProjectionModel, xs: np.ndarray, ys: np.ndarray, v: np.ndarray, pts: np.ndarray, status: np.ndarray, n: int
) -> None:
    """The fused kernel on the model's numbers (``metric_raw`` + the flags of ``to_metric_checked``)."""
    import numba

    from plenoptic.images._kernels import grid_metric, model_params  # numba: compiled (and cached) when first used

    prm, rot = model_params(model, _V_TOL)
    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(n, numba.config.NUMBA_NUM_THREADS)))
    try:
        grid_metric(xs, ys, v, prm, rot, pts, status)
    finally:
        numba.set_num_threads(before)


def _workers(workers: int | None, n_chunks: int) -> int:
    if workers is None:
        workers = min(4, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers: expected an integer >= 1 or None, got {workers!r}")
    return max(1, min(int(workers), n_chunks))


def cloud_from_depth_map(
    model: ProjectionModel, virtual_depth: Any, *, pixel_stride: int = 1, workers: int | None = None
) -> DepthCloud:
    """Project a virtual-depth map to the camera frame.

    Pixel ``(x, y)`` of the map (``virtual_depth[y, x]``, pixel centres at integers, the
    convention of ``ProjectionModel``) becomes ``model.to_metric(x, y, v)``.

    Parameters
    ----------
    model : ProjectionModel
    virtual_depth : array_like, shape (H, W)
        Virtual depth, NaN = no depth. Normally ``(W, H) == model.sensor_size_px``; pixels beyond
        the sensor get ``OUTSIDE_SENSOR``.
    pixel_stride : int, default 1
        Use every ``pixel_stride``-th row and column (from 0).
    workers : int, optional
        Threads projecting rows in parallel (default: the CPU count, at most 4; 1 = serial). The
        result does not depend on it.

    Returns
    -------
    DepthCloud
    """
    v = np.asarray(virtual_depth, dtype=np.float64)
    if v.ndim != 2:
        raise ValueError(f"virtual_depth: expected an (H, W) map, got shape {v.shape}")
    if isinstance(pixel_stride, bool) or not isinstance(pixel_stride, (int, np.integer)) or pixel_stride < 1:
        raise ValueError(f"pixel_stride: expected an integer >= 1, got {pixel_stride!r}")
    k = int(pixel_stride)
    xs = np.arange(0, v.shape[1], k, dtype=np.int64)
    ys = np.arange(0, v.shape[0], k, dtype=np.int64)
    vs = np.ascontiguousarray(v[::k, ::k])
    h, w = ys.size, xs.size
    pts = np.empty((h, w, 3), dtype=np.float64)
    status = np.empty((h, w), dtype=np.uint8)
    xrow = xs.astype(np.float64)
    _project_grid(model, xrow, ys.astype(np.float64), vs, pts, status, _workers(workers, h))
    sw, sh = model.sensor_size_px
    if (xs.size and xs[-1] > sw - 1) or (ys.size and ys[-1] > sh - 1):  # map larger than the sensor
        outside = ~model.in_sensor(xrow[None, :], ys.astype(np.float64)[:, None])
        status[outside] = CloudStatus.OUTSIDE_SENSOR
        pts[outside] = np.nan
    # one comparison per code: np.bincount casts the uint8 codes to int64 first (0.67 s of 12 MP)
    counts = {name: int(np.count_nonzero(status == code)) for code, name in STATUS_NAMES.items()}
    return DepthCloud(
        points_mm=pts,
        x_px=xs,
        y_px=ys,
        status=status,
        counts=counts,
        pixel_stride=k,
        map_shape=(int(v.shape[0]), int(v.shape[1])),
    )


def depth_map_from_points(
    model: ProjectionModel, points_mm: Any, *, max_offset_px: float = 0.01
) -> tuple[np.ndarray, int]:
    """The virtual-depth map a camera with ``model`` records of points lying on its pixels' lines of sight.

    The inverse of :func:`cloud_from_depth_map`: each point goes through ``model.to_virtual`` and
    its ``v`` is written at its pixel (``map[y, x]``); pixels without a point are NaN.

    Parameters
    ----------
    model : ProjectionModel
    points_mm : array_like (N, 3)
        Camera-frame points (mm), each on the line of sight of a pixel centre (a simulator's hits).
    max_offset_px : float, default 0.01
        A valid point farther than this from its pixel centre is an error: the map could only hold
        it by moving it.

    Returns
    -------
    virtual_depth : ndarray (H, W) float64
        ``(W, H) = model.sensor_size_px``.
    n_dropped : int
        Points ``to_virtual`` flags (e.g. ``v < min_virtual_depth``) or outside the sensor.
    """
    pts = np.asarray(points_mm, dtype=np.float64).reshape(-1, 3)
    xp, yp, v, status = model.to_virtual_checked(pts)
    ok = status == 0
    xi, yi = np.rint(xp[ok]).astype(np.int64), np.rint(yp[ok]).astype(np.int64)
    off = np.hypot(xp[ok] - xi, yp[ok] - yi)
    if off.size and float(off.max()) > max_offset_px:
        raise ValueError(
            f"points_mm: a point lies {float(off.max()):.3g} px from its pixel centre (max_offset_px = "
            f"{max_offset_px:g}); a depth map holds points on pixel lines of sight only"
        )
    w, h = model.sensor_size_px
    inside = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
    vmap = np.full((h, w), np.nan)
    vmap[yi[inside], xi[inside]] = v[ok][inside]
    return vmap, int(pts.shape[0] - int(inside.sum()))
