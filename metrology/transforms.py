"""Rigid-body tools of the board alignment: Rot(x/y/z) (seed 001 eq. 3.12), 4 × 4 transforms,
the rotation taking a normal to +z (direct and the thesis' elementary sequence, eq. 3.10–3.12)
and reproducible subsampling. :mod:`metrology.align` re-exports every name.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "AlignmentError",
    "rot_x",
    "rot_y",
    "rot_z",
    "rigid_transform",
    "apply_transform",
    "invert_transform",
    "rotation_to_z",
    "elementary_rotation",
    "subsample",
]


class AlignmentError(ValueError):
    """The cloud cannot be aligned to the board (too few points, no structure)."""


def rot_x(alpha_rad: float) -> np.ndarray:
    """Rot(x, α), seed 001 eq. (3.12)."""
    c, s = np.cos(alpha_rad), np.sin(alpha_rad)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(beta_rad: float) -> np.ndarray:
    """Rot(y, β), seed 001 eq. (3.12)."""
    c, s = np.cos(beta_rad), np.sin(beta_rad)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(gamma_rad: float) -> np.ndarray:
    """Rot(z, γ), seed 001 eq. (3.12)."""
    c, s = np.cos(gamma_rad), np.sin(gamma_rad)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rigid_transform(rotation: np.ndarray, translation) -> np.ndarray:
    """4 × 4 homogeneous transform from a 3 × 3 rotation and a translation (mm)."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = np.asarray(translation, dtype=np.float64).reshape(3)
    return t


def invert_transform(transform: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4 × 4 transform."""
    r, t = transform[:3, :3], transform[:3, 3]
    return rigid_transform(r.T, -r.T @ t)


def apply_transform(transform: np.ndarray, points) -> np.ndarray:
    """``R p + t`` for points (N, 3); float64 output, computed column by column (fast, exact)."""
    p = np.asarray(points)
    r, t = transform[:3, :3], transform[:3, 3]
    out = np.empty((p.shape[0], 3), dtype=np.float64)
    if p.ndim == 2 and p.shape[1] == 3 and p.dtype in (np.float32, np.float64) and p.flags.c_contiguous:
        try:
            from ._face_kernels import transform_rows
        except ImportError:  # pragma: no cover - numba is optional
            pass
        else:  # one pass over the rows, the same operations in the same order: the same bits
            transform_rows(np.ascontiguousarray(transform, dtype=np.float64), p, out)
            return out
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    for i in range(3):
        np.multiply(x, r[i, 0], out=out[:, i], casting="unsafe")
        out[:, i] += r[i, 1] * y
        out[:, i] += r[i, 2] * z
        out[:, i] += t[i]
    return out


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise AlignmentError(f"normal: expected a finite 3-vector, got {v!r}")
    n = float(np.linalg.norm(v))
    if n == 0.0:
        raise AlignmentError("normal: the zero vector has no direction")
    return v / n


def rotation_to_z(normal) -> np.ndarray:
    """Proper rotation (3, 3) with ``R @ normal = +z`` (det = +1, no reflection).

    For a normal in the upper hemisphere (n_z >= 0) it is the minimal rotation; for the lower
    hemisphere a half turn about x comes first (the minimal rotation of a nearly antiparallel
    vector has an ill-defined axis), then the minimal rotation of the result.
    """
    n = _unit(normal)
    pre = np.eye(3)
    if n[2] < 0:
        pre = rot_x(np.pi)
        pre[np.abs(pre) < 1e-12] = 0.0  # exact half turn: diag(1, -1, -1)
        n = pre @ n
    axis = np.cross(n, [0.0, 0.0, 1.0])
    s = float(np.linalg.norm(axis))
    if s < 1e-300:
        return pre
    angle = float(np.arctan2(s, n[2]))
    r = Rotation.from_rotvec(axis / s * angle).as_matrix()
    return r @ pre


def elementary_rotation(normal, gamma_rad: float = 0.0) -> tuple[np.ndarray, float, float]:
    """Thesis rotation sequence, seed 001 eq. (3.10)–(3.12).

    α zeroes the normal's y component (slope in the yz plane), β then zeroes its x component
    (slope in the xz plane), γ is the in-plane angle.

    Returns
    -------
    (R, alpha_rad, beta_rad) with ``R = Rot(z, γ) Rot(y, β) Rot(x, α)`` and ``R @ normal = +z``.
    """
    n = _unit(normal)
    alpha = float(np.arctan2(n[1], n[2]))  # Rot(x, α): y' = cos α n_y - sin α n_z = 0
    n1 = rot_x(alpha) @ n
    beta = float(-np.arctan2(n1[0], n1[2]))  # Rot(y, β): x'' = cos β n_x + sin β n_z = 0
    r = rot_z(gamma_rad) @ rot_y(beta) @ rot_x(alpha)
    return r, alpha, beta


def subsample(n: int, max_points: int, rng=0) -> np.ndarray:
    """Indices of at most ``max_points`` of ``n`` rows (random, sorted, reproducible)."""
    if n <= max_points:
        return np.arange(n)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    return np.sort(gen.choice(n, size=max_points, replace=False))
