"""Registration contribution: the uncertainty of the height datum at every face.

The heights are measured from a datum found in the data — the plate top, as a plane
``z = a + b (x − x̄) + c (y − ȳ)`` through the plate points (``datum="plate_plane"``), or as
their mean (``"plate_mean"``, the pipeline's z shift). Noise on the plate points moves the
datum; at a face centred at ``(x_f, y_f)`` it moves the height by ``g_f · δβ`` with
``g_f = (1, x_f − x̄, y_f − ȳ)``. Two evaluations (dispatched by name):

``"jacobian"``
    The least-squares covariance of the datum's coefficients, ``σ² (AᵀA)⁻¹``, inflated by
    ``n / n_eff`` of the plate points under the noise's correlation model (exact for the
    offset; for the slopes it treats the correlation as uniform over the plate, a
    first-order statement).
``"bootstrap"``
    A spatial block bootstrap: the plate is cut into square blocks of side ``block_mm``
    (default 3 ℓ, at least 3 point spacings), blocks are resampled with replacement
    ``n_boot`` times (default 200) and the datum is refitted; the covariance of the datum at
    the faces is that of the replicates. Blocks keep the correlated noise together, which an
    ordinary bootstrap over points would break (and so under-state the spread).

The result is the covariance (F, F) of the datum at the faces, so heights relative to a
reference face get ``(g_f − g_ref) Cov (g_f − g_ref)ᵀ`` by a linear map.
"""

from __future__ import annotations

import numpy as np

from _plenometry import as_generator

from .correlation import CorrelationModel, effective_number
from .types import UncertaintyError

__all__ = ["REGISTRATION_METHODS", "datum_covariance"]


def _design(xy: np.ndarray, centre: np.ndarray, datum: str) -> np.ndarray:
    if datum == "plate_mean":
        return np.ones((xy.shape[0], 1))
    return np.column_stack([np.ones(xy.shape[0]), xy[:, 0] - centre[0], xy[:, 1] - centre[1]])


def _jacobian(q, face_xy, correlation, datum, *, rng, n_total=None, **_) -> np.ndarray:
    centre = q[:, :2].mean(axis=0)
    a = _design(q[:, :2], centre, datum)
    coef, *_ = np.linalg.lstsq(a, q[:, 2], rcond=None)
    r = q[:, 2] - a @ coef
    n, k = a.shape
    sigma2 = float(r @ r) / (n - k)
    big_n = n if n_total is None else int(n_total)
    # (AᵀA)⁻¹ of all points ≈ that of the subsample × n / N; the correlation inflates by N / n_eff
    # 500 anchors: a plate point's neighbour sum varies little, so E[ρ] is to ~1 % from them
    n_eff = (
        big_n if correlation is None else effective_number(q[:, :2], correlation, n_total=big_n, n_anchors=500, rng=rng)
    )
    cov = sigma2 * (n / n_eff) * np.linalg.inv(a.T @ a)
    g = _design(face_xy, centre, datum)
    return g @ cov @ g.T


def _bootstrap(q, face_xy, correlation, datum, *, rng, n_boot=200, block_mm=None, n_total=None) -> np.ndarray:
    centre = q[:, :2].mean(axis=0)
    if block_mm is None:
        spacing = float(np.sqrt(np.prod(np.ptp(q[:, :2], axis=0)) / q.shape[0]))
        ell = 0.0 if correlation is None else correlation.length_mm
        block_mm = max(3.0 * ell, 3.0 * spacing)
    b = np.floor((q[:, :2] - q[:, :2].min(axis=0)) / float(block_mm)).astype(np.int64)
    _, block = np.unique(b, axis=0, return_inverse=True)
    block = block.ravel()
    n_blocks = int(block.max()) + 1
    if n_blocks < 10:
        raise UncertaintyError(
            f"block_mm: the plate gives only {n_blocks} blocks of {block_mm:.3g} mm; need >= 10 for a bootstrap"
        )
    members = np.split(np.argsort(block, kind="stable"), np.cumsum(np.bincount(block))[:-1])
    g = _design(face_xy, centre, datum)
    reps = np.empty((int(n_boot), face_xy.shape[0]))
    for r in range(int(n_boot)):
        pick = rng.integers(0, n_blocks, size=n_blocks)
        idx = np.concatenate([members[i] for i in pick])
        a = _design(q[idx, :2], centre, datum)
        coef, *_ = np.linalg.lstsq(a, q[idx, 2], rcond=None)
        reps[r] = g @ coef
    return np.atleast_2d(np.cov(reps, rowvar=False))


REGISTRATION_METHODS = {"jacobian": _jacobian, "bootstrap": _bootstrap}


def datum_covariance(
    plate_points_board_mm,
    face_xy_mm,
    *,
    correlation: CorrelationModel | None = None,
    method: str = "jacobian",
    datum: str = "plate_plane",
    n_boot: int = 200,
    block_mm: float | None = None,
    n_total: int | None = None,
    rng=0,
) -> np.ndarray:
    """Covariance (F, F), mm², of the height datum at the faces' centres.

    Parameters
    ----------
    plate_points_board_mm : array_like (M, 3)
        Board-frame plate points, mm (M ≥ 10).
    face_xy_mm : array_like (F, 2)
        Face centres in the board frame, mm.
    correlation : CorrelationModel, optional
        Noise correlation (from :func:`metrology.uncertainty.noise.face_noise`); None = white.
    method : {"jacobian", "bootstrap"}
    datum : {"plate_plane", "plate_mean"}
    n_boot, block_mm : int, float
        Bootstrap replicates and block side (module docstring).
    n_total : int, optional
        Plate points of the whole cloud when ``plate_points_board_mm`` is a random subsample
        (``"jacobian"`` only; the bootstrap resamples what it is given, so give it all).
    rng : Generator or int
    """
    q = np.asarray(plate_points_board_mm, dtype=np.float64)
    xy = np.asarray(face_xy_mm, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 3 or q.shape[0] < 10 or not np.isfinite(q).all():
        raise UncertaintyError(
            f"plate_points_board_mm: expected >= 10 finite points of shape (M, 3), got shape {q.shape}"
        )
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise UncertaintyError(f"face_xy_mm: expected shape (F, 2), got {xy.shape}")
    if method not in REGISTRATION_METHODS:
        raise UncertaintyError(f"method: expected one of {sorted(REGISTRATION_METHODS)}, got {method!r}")
    if datum not in ("plate_plane", "plate_mean"):
        raise UncertaintyError(f"datum: expected 'plate_plane' or 'plate_mean', got {datum!r}")
    gen = as_generator(rng, error=UncertaintyError)
    if n_total is not None and method != "jacobian":
        raise UncertaintyError(f"n_total: only the 'jacobian' method works on a subsample, got method {method!r}")
    return REGISTRATION_METHODS[method](
        q, xy, correlation, datum, rng=gen, n_boot=n_boot, block_mm=block_mm, n_total=n_total
    )
