"""numba kernels of :mod:`plenoptic.images` (private; ``cloud`` and ``analytic`` are the public face).

The forward chain of :meth:`plenoptic.projection.ProjectionModel.metric_raw` and the flags of
``to_metric_checked``, one pixel at a time: a 12 MP map in numpy makes about twenty 96 MB
temporaries, here every pixel is read once and written once. The operations and their order are
those of ``metric_raw`` (no fast-math), so the points agree with ``to_metric`` to rounding;
``tests/plenoptic/images/test_cloud.py`` checks it with every optional term on.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["model_params", "grid_metric", "plane_hits"]

# PointStatus codes (plenoptic.projection.PointStatus), as plain ints for numba
_OK, _NONFINITE, _BELOW, _BEHIND = 0, 1, 2, 3


def model_params(model, v_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """``(prm, rot)``: a ProjectionModel's numbers in the kernels' order (see :func:`grid_metric`).

    Parameters
    ----------
    model : ProjectionModel
    v_tol : float
        Allowance of the minimum-virtual-depth flag.
    """
    m = model
    tilted = m.tilt_theta_rad != 0.0 or m.tilt_sigma_rad != 0.0
    prm = np.array(
        [
            m.pixel_size_mm, *m.principal_point_px, m.mla_sensor_distance_mm, m.mla_lens_distance_mm,
            m.shift_x_mm, m.shift_y_mm, m.k1, m.k2, m.d1, m.d2, m.dd, m.focal_length_mm,
            m.min_virtual_depth - v_tol, tilted, m.k1 != 0.0 or m.k2 != 0.0, m.d1 != 0.0 or m.d2 != 0.0,
            m.shift_x_mm != 0.0 or m.shift_y_mm != 0.0,
        ],
        dtype=np.float64,
    )  # fmt: skip
    return prm, np.ascontiguousarray(m.lens_rotation if tilted else np.eye(3))


@njit(cache=True, inline="always", error_model="numpy")
def _point(xp, yp, vv, prm, rot):  # pragma: no cover - compiled
    """metric_raw of one point: (X, Y, Z, ok) with ok = in front of the lens and finite.

    ``z_III`` is not returned; :func:`_on_plane` recomputes it from ``Z`` (``z_III = f Z / (Z - f)``).
    """
    p, cx, cy, bb, bl0 = prm[0], prm[1], prm[2], prm[3], prm[4]
    x = (xp - cx) * p  # seed 001 eq. (2.13)
    y = (yp - cy) * p
    z = vv * bb + bl0  # eq. (2.13) + (2.17)
    if prm[17] != 0.0:
        x = x - prm[5]
        y = y - prm[6]
    if prm[14] != 0.0:  # q_L = R^T q_S
        x, y, z = (
            rot[0, 0] * x + rot[1, 0] * y + rot[2, 0] * z,
            rot[0, 1] * x + rot[1, 1] * y + rot[2, 1] * z,
            rot[0, 2] * x + rot[1, 2] * y + rot[2, 2] * z,
        )
    lateral, depth = prm[15] != 0.0, prm[16] != 0.0
    if lateral or depth:
        r2 = x * x + y * y
        if depth:  # eq. (2.15)
            z = z + (1.0 + prm[11] * vv) * (prm[9] + prm[10] * r2) * r2
        if lateral:  # eq. (2.14)
            s = 1.0 + (prm[7] + prm[8] * r2) * r2
            x = x * s
            y = y * s
    f = prm[12]
    m = f / (z - f)  # thin lens, eq. (2.18)
    px, py, pz = x * m, y * m, z * m
    ok = z > f and math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)
    return px, py, pz, ok


@njit(parallel=True, cache=True, error_model="numpy")
def grid_metric(xs, ys, v, prm, rot, pts, status):  # pragma: no cover - compiled
    """Project ``v[i, j]`` at pixel ``(xs[j], ys[i])``; fills ``pts (h, w, 3)`` and ``status (h, w)``.

    ``prm`` = (pixel_size, cx, cy, B, b_L0, shift_x, shift_y, k1, k2, d1, d2, dd, f_L,
    v_min - tol, tilted, lateral, depth, shifted) (:func:`model_params`); ``rot`` the lens rotation.
    """
    h, w = v.shape
    for i in prange(h):
        yp = ys[i]
        for j in range(w):
            xp = xs[j]
            vv = v[i, j]
            st = _OK
            if not (math.isfinite(xp) and math.isfinite(yp) and math.isfinite(vv)):
                st = _NONFINITE
            elif vv < prm[13]:
                st = _BELOW
            else:
                px, py, pz, ok = _point(xp, yp, vv, prm, rot)
                if ok:
                    pts[i, j, 0] = px
                    pts[i, j, 1] = py
                    pts[i, j, 2] = pz
                else:
                    st = _BEHIND
            status[i, j] = st
            if st != _OK:
                pts[i, j, 0] = np.nan
                pts[i, j, 1] = np.nan
                pts[i, j, 2] = np.nan


@njit(cache=True, inline="always", error_model="numpy")
def _on_plane(xp, yp, vv, prm, rot, n, d, vmin):  # pragma: no cover - compiled
    """(n . P(v) - d) (z_III - f) / f and P(v).

    The factor is positive in front of the lens, so the root is the same; it makes the function
    ``n . (x_III, y_III, z_III) - d (z_III - f) / f``, linear in v whenever x_III, y_III do not
    depend on v (no lens tilt): the secant then lands on the root in one step. Below v_min the
    pixel's line of sight is extended linearly (so the secant can cross it; such a point is
    flagged by the caller); NaN where P is flagged.
    """
    px, py, pz, ok = _point(xp, yp, max(vv, vmin), prm, rot)
    if vv < vmin:
        qx, qy, qz, ok2 = _point(xp, yp, vmin + 1.0, prm, rot)
        ok = ok and ok2
        px, py, pz = px + (vv - vmin) * (qx - px), py + (vv - vmin) * (qy - py), pz + (vv - vmin) * (qz - pz)
    if not ok or pz <= prm[12]:
        return np.nan, np.nan, np.nan, np.nan
    f = prm[12]
    weight = f / (pz - f)  # = (z_III - f) / f, from Z = f z_III / (z_III - f)
    return (px * n[0] + py * n[1] + pz * n[2] - d) * weight, px, py, pz


@njit(parallel=True, cache=True, error_model="numpy")
def plane_hits(x, y, prm, rot, pose, vmin, v0, tol, max_iter, uv, v_out, conv):  # pragma: no cover - compiled
    """Secant on ``n . P(x, y, v) = d`` per pixel from ``v0, v0 + 1`` (see ``pixel_points_on_plane``);
    ``pose`` is camera_from_target (the plane is its z = 0), ``uv`` the point in the target frame."""
    n = np.ascontiguousarray(pose[:3, 2])
    d = n[0] * pose[0, 3] + n[1] * pose[1, 3] + n[2] * pose[2, 3]
    for k in prange(x.size):
        va, vb = v0, v0 + 1.0
        fa, _, _, _ = _on_plane(x[k], y[k], va, prm, rot, n, d, vmin)
        fb, bx, by, bz = _on_plane(x[k], y[k], vb, prm, rot, n, d, vmin)
        vo, ox, oy, oz, done = vb, bx, by, bz, False
        for _ in range(max_iter):
            vc = vb - fb * (vb - va) / (fb - fa)
            if not math.isfinite(vc):
                vc = vb
            fc, cx, cy, cz = _on_plane(x[k], y[k], vc, prm, rot, n, d, vmin)
            vo, ox, oy, oz = vc, cx, cy, cz
            if abs(vc - vb) <= tol * (1.0 + abs(vc)):
                done = True
                break
            va, fa, vb, fb = vb, fb, vc, fc
        v_out[k] = vo
        ox, oy, oz = ox - pose[0, 3], oy - pose[1, 3], oz - pose[2, 3]  # target_from_camera: R^T (p - t)
        uv[k, 0] = pose[0, 0] * ox + pose[1, 0] * oy + pose[2, 0] * oz
        uv[k, 1] = pose[0, 1] * ox + pose[1, 1] * oy + pose[2, 1] * oz
        conv[k] = done and math.isfinite(uv[k, 0]) and math.isfinite(uv[k, 1])
