"""Depth-noise contribution to a face's height: σ from the data (or theory) and an honest n_eff.

Per face, in the board frame: the residuals ``r = z − (a + b x + c y)`` about the face's own
least-squares plane (centred fit) give the per-point σ (``ddof = 3``). Normalised by each face's
σ, the residuals of all faces are pooled into one empirical variogram (pairs within a face only,
:func:`metrology.uncertainty.correlation.empirical_variogram`), fitted once with a correlation
model; every face then gets ``n_eff`` from its own point positions and
``u_noise = σ / √n_eff`` (GUM type A evaluation of a mean of correlated observations).

The positions used for the variogram and for ``n_eff`` are those of the *observations*: with
``camera_centre_board_mm`` given, each point is moved along its viewing ray onto the face's
mean-height plane. A depth error displaces a point along its ray, and so sideways by
``(x − x_c) / (z − z_c) · δz``; on a pixel lattice that couples the pair distances to the
residual differences and biases the binned variogram (in a test chain at 450 mm with 0.5 mm
noise the correlated variance came out 25 % low). On the ray-projected positions it does not.

Two limits of what residuals can tell: a correlated component much longer than a face is partly
absorbed by the face's plane (the fitted σ_c² and ℓ come out low, u_noise is then a lower
bound), and a component common to the whole face (a depth offset from the calibration) is not
noise at all — it is the calibration term of the budget.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from _plenometry import as_generator

from .correlation import CorrelationModel, effective_numbers, empirical_variogram, fit_variogram
from .types import UncertaintyError

__all__ = ["NOISE_COLUMNS", "face_noise", "face_residuals", "observation_xy", "pooled_correlation"]

NOISE_COLUMNS = [
    "face_index",
    "n",
    "sigma_mm",
    "sigma_source",
    "length_mm",
    "correlated_fraction",
    "n_eff",
    "u_noise_mm",
]


def face_residuals(points_board_mm, labels, n_faces: int, *, min_points: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Residuals about each face's plane ``z = a + b x + c y`` and the per-face σ.

    Returns (residuals (N,) — NaN for points on no face or on a face with fewer than
    ``min_points`` points — and sigma_mm (n_faces,), NaN for such faces).

    Parameters
    ----------
    points_board_mm : array_like (N, 3)
        Board-frame points, mm.
    labels : array_like of int (N,)
        Face index per point (negative: on no face).
    n_faces : int
    min_points : int
        Fewest points for a fit (default 4).
    """
    p = np.asarray(points_board_mm, dtype=np.float64)
    lab = np.asarray(labels)
    if p.ndim != 2 or p.shape[1] != 3 or lab.shape != (p.shape[0],):
        raise UncertaintyError(
            f"points_board_mm (N, 3) and labels (N,): expected matching shapes, got {p.shape} and {lab.shape}"
        )
    nf = int(n_faces)
    res = np.full(p.shape[0], np.nan)
    sigma = np.full(nf, np.nan)
    on = np.flatnonzero((lab >= 0) & (lab < nf))
    g = lab[on]
    n = np.bincount(g, minlength=nf).astype(np.float64)
    fit = n >= max(int(min_points), 4)
    if not fit.any():
        return res, sigma
    # every face's plane at once from its centred moments (the normal equations of z = a + b dx + c dy)
    # np.take, not fancy indexing: 4x faster on (N, 3) rows with numpy 2.4
    q = np.take(p, on, axis=0)
    c = np.stack([np.bincount(g, weights=q[:, j], minlength=nf) for j in range(3)], axis=1) / np.maximum(n, 1)[:, None]
    d = q - np.take(c, g, axis=0)
    sxx, sxy, syy, sxz, syz = (
        np.bincount(g, weights=d[:, i] * d[:, j], minlength=nf) for i, j in ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2))
    )
    det = sxx * syy - sxy**2
    # collinear points (det ~ 0 at the scale of the moments) get the minimum-norm slope, as lstsq
    good = det > 1e-12 * np.maximum(sxx * syy, 1e-300)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope_x = np.where(good, (syy * sxz - sxy * syz) / det, 0.0)
        slope_y = np.where(good, (sxx * syz - sxy * sxz) / det, 0.0)
    for f in np.flatnonzero(fit & ~good):
        m = g == f
        coef, *_ = np.linalg.lstsq(d[m][:, :2], d[m][:, 2], rcond=None)
        slope_x[f], slope_y[f] = coef
    r = d[:, 2] - slope_x[g] * d[:, 0] - slope_y[g] * d[:, 1]
    keep = fit[g]
    res[on[keep]] = r[keep]
    ss = np.bincount(g, weights=r * r, minlength=nf)
    sigma[fit] = np.sqrt(ss[fit] / (n[fit] - 3))
    return res, sigma


def face_noise(
    points_board_mm,
    labels,
    n_faces: int,
    *,
    sigma_mm=None,
    model: str = "gaussian",
    correlation: CorrelationModel | None = None,
    max_points_per_face: int = 400,
    n_random_pairs: int = 4000,
    k_neighbours: int = 8,
    max_variogram_faces: int | None = None,
    camera_centre_board_mm=None,
    counts=None,
    rng=0,
) -> tuple[pd.DataFrame, CorrelationModel]:
    """Noise term of every face's mean height.

    Parameters
    ----------
    points_board_mm : array_like (N, 3)
        Board-frame points, mm.
    labels : array_like of int (N,)
        Face index per point (negative: on no face).
    n_faces : int
    sigma_mm : float or array_like (n_faces,), optional
        Per-point σ from theory (e.g. seed 001 eq. 2.8/2.10); default: from the residuals.
    model : str
        Correlation model fitted to the pooled variogram (``"gaussian"`` or ``"exponential"``).
    correlation : CorrelationModel, optional
        A stated correlation (fractions of the variance) instead of fitting one.
    max_points_per_face, n_random_pairs : int
        Variogram subsample per face (defaults 400 points: 8 nearest-neighbour pairs each plus
        4 000 random pairs per face) — about 7 000 pairs per face, pooled over the faces.
    k_neighbours : int
        Nearest-neighbour pairs per point in the variogram (default 8; they resolve the short lags).
    max_variogram_faces : int, optional
        Pool at most this many faces, drawn at random (default: every face). Fewer faces are
        faster but the fit becomes fragile: on the quick demo's 750 mm clouds, 12 faces gave
        a degenerate fit (ℓ at the search's upper bound, n_eff ≈ 1) for 6 of 60 subsample seeds,
        all 49 faces for none.
    camera_centre_board_mm : array_like (3,), optional
        The camera's projection centre in the board frame (``board_from_camera[:3, 3]``):
        positions are then taken on the viewing rays (module docstring). Default: the points'
        own x, y.
    counts : array_like of int (n_faces,), optional
        Points per face of the whole cloud when ``points_board_mm`` is a per-face random
        subsample of it (:func:`metrology.uncertainty.measurand.subsample_by_label`): σ, the
        variogram and ``E[ρ]`` come from the subsample, ``n`` and ``n_eff`` are the whole
        face's. Default: the given points are all.
    rng : Generator or int

    Returns
    -------
    (pandas.DataFrame with :data:`NOISE_COLUMNS`, CorrelationModel of the normalised residuals)
        Faces with fewer than 4 points have NaN and ``sigma_source = "too_few"``. Noise-free data
        (every face exactly planar) gives σ = 0, u = 0 and a correlation model with NaN length.
    """
    gen = as_generator(rng, error=UncertaintyError)
    p = np.asarray(points_board_mm, dtype=np.float64)
    lab = np.asarray(labels)
    res, sigma_data = face_residuals(p, lab, n_faces)
    xy = observation_xy(p, lab, camera_centre_board_mm)
    ok_face = np.isfinite(sigma_data) & (sigma_data > 0)
    if not np.isfinite(sigma_data).any():
        raise UncertaintyError("labels: no face has >= 4 points; no noise can be estimated")
    if correlation is None and not ok_face.any():
        # noise-free data (every face exactly planar): no correlation to fit, the noise term is 0
        correlation = CorrelationModel(model, float("nan"), 0.0, 0.0)
    if correlation is None:
        vg = empirical_variogram(
            *_normalised(xy, res, sigma_data, lab),
            max_points=max_points_per_face,
            n_random_pairs=n_random_pairs,
            k_neighbours=k_neighbours,
            max_groups=max_variogram_faces,
            rng=gen,
        )
        correlation = fit_variogram(vg, model)
    if sigma_mm is None:
        sigma, source = sigma_data, np.where(ok_face, "residuals", "too_few")
    else:
        s = np.broadcast_to(np.asarray(sigma_mm, dtype=np.float64), (int(n_faces),)).copy()
        if not (np.isfinite(s) & (s >= 0)).all():
            raise UncertaintyError(f"sigma_mm: expected finite values >= 0 for {n_faces} faces, got {sigma_mm!r}")
        sigma, source = s, np.where(np.isfinite(sigma_data), "theory", "too_few")
    given = np.bincount(lab[lab >= 0], minlength=int(n_faces))
    counts = given if counts is None else np.asarray(counts, dtype=np.int64).ravel()
    if counts.shape != given.shape or np.any(counts < given):
        raise UncertaintyError(f"counts: expected {n_faces} face counts >= the points given per face, got {counts!r}")
    fitted = np.isfinite(sigma_data)
    n_eff = effective_numbers(
        xy,
        np.where(fitted[np.clip(lab, 0, None)] & (lab >= 0), lab, -1),
        int(n_faces),
        correlation,
        n_totals=counts,
        rng=gen,
    )
    u = np.where(np.isfinite(sigma_data), sigma / np.sqrt(n_eff), np.nan)
    out = pd.DataFrame(
        {
            "face_index": np.arange(int(n_faces)),
            "n": counts,
            "sigma_mm": np.where(np.isfinite(sigma_data), sigma, np.nan),
            "sigma_source": source,
            "length_mm": correlation.length_mm,
            "correlated_fraction": correlation.correlated_fraction,
            "n_eff": n_eff,
            "u_noise_mm": u,
        }
    )
    return out[NOISE_COLUMNS], correlation


def _normalised(xy: np.ndarray, res: np.ndarray, sigma: np.ndarray, lab: np.ndarray):
    """(positions, residuals / their face's σ, face) of the points on faces with σ > 0."""
    ok_face = np.isfinite(sigma) & (sigma > 0)
    sel = (lab >= 0) & np.isfinite(res)
    sel &= ok_face[np.where(lab >= 0, lab, 0)]
    return xy[sel], res[sel] / sigma[lab[sel]], lab[sel]


def pooled_correlation(
    acquisitions,
    n_faces: int,
    *,
    model: str = "gaussian",
    max_points_per_face: int = 400,
    n_random_pairs: int = 4000,
    k_neighbours: int = 8,
    rng=0,
) -> CorrelationModel:
    """One correlation model fitted to the pooled variogram of several acquisitions of one set-up.

    Pairs stay within a face of one acquisition; every face of every acquisition contributes as
    :func:`face_noise` lets one acquisition's faces contribute. One camera at one distance on one
    board is one noise process, and a single acquisition's fit scatters (at 750 mm the fitted
    ℓ of one demo acquisition spans 1.7–8.8 mm over subsample seeds): K acquisitions give K times
    the pairs.

    Parameters
    ----------
    acquisitions : sequence of (points_board_mm (N, 3), labels (N,), camera_centre_board_mm (3,) or None)
        Board-frame points (e.g. the budget's per-face subsample), face labels (negative: none).
    n_faces : int
    model : str
        Correlation model (``"gaussian"`` or ``"exponential"``).
    max_points_per_face, n_random_pairs, k_neighbours : int
        The variogram's pair design per face (:func:`face_noise`).
    rng : Generator or int
    """
    parts = []
    for k, (p, lab, centre) in enumerate(acquisitions):
        p = np.asarray(p, dtype=np.float64)
        lab = np.asarray(lab)
        res, sigma = face_residuals(p, lab, n_faces)
        xy, norm, face = _normalised(observation_xy(p, lab, centre), res, sigma, lab)
        parts.append((xy, norm, face + k * int(n_faces)))
    if not parts or not any(x.shape[0] for x, _, _ in parts):
        raise UncertaintyError("acquisitions: no face with noise in any acquisition; no correlation can be fitted")
    vg = empirical_variogram(
        np.concatenate([x for x, _, _ in parts]),
        np.concatenate([r for _, r, _ in parts]),
        np.concatenate([g for _, _, g in parts]),
        max_points=max_points_per_face,
        n_random_pairs=n_random_pairs,
        k_neighbours=k_neighbours,
        rng=rng,
    )
    return fit_variogram(vg, model)


def observation_xy(points_board_mm, groups, camera_centre_board_mm) -> np.ndarray:
    """x, y (N, 2) of every point moved along its viewing ray onto its group's mean height.

    Parameters
    ----------
    points_board_mm : array_like (N, 3)
    groups : array_like of int (N,)
        Group per point (faces, the plate label, ...); every group gets its own mean plane.
    camera_centre_board_mm : array_like (3,) or None
        Projection centre in the board frame; None returns the points' own x, y.
    """
    p = np.asarray(points_board_mm, dtype=np.float64)
    if camera_centre_board_mm is None:
        return p[:, :2].copy()
    c = np.asarray(camera_centre_board_mm, dtype=np.float64).ravel()
    if c.shape != (3,) or not np.isfinite(c).all():
        raise UncertaintyError(f"camera_centre_board_mm: expected 3 finite coordinates, got {camera_centre_board_mm!r}")
    g = np.asarray(groups).ravel()
    inv = g - g.min(initial=0) if np.issubdtype(g.dtype, np.integer) else np.unique(g, return_inverse=True)[1].ravel()
    zbar = np.bincount(inv, weights=p[:, 2]) / np.maximum(np.bincount(inv), 1)
    dz = p[:, 2] - c[2]
    if np.any(np.abs(dz) < 1e-9):
        raise UncertaintyError(
            "camera_centre_board_mm: a point lies at the camera centre's height; rays cannot be projected"
        )
    scale = (zbar[inv] - c[2]) / dz
    out = np.empty((p.shape[0], 2))
    for j in range(2):  # per column: arithmetic on the (N, 2) strided view cost 6x more
        out[:, j] = c[j] + (p[:, j] - c[j]) * scale
    return out
