"""Rotation of a camera-frame cloud into the board frame of the CAD truth (seed 001 §3.4).

Rotations
---------
``"elementary"``
    The thesis' sequence, eq. (3.10)–(3.12): the slope of the plane in yz gives Rot(x, α), the
    slope in xz of the rotated normal gives Rot(y, β), the in-plane angle gives Rot(z, γ);
    ``R = Rot(z, γ) · Rot(y, β) · Rot(x, α)`` acting on column vectors (the thesis writes the
    row-vector form v' = v · R, eq. (3.10), i.e. the transpose). Kept for comparability.
``"direct"``
    The minimal proper rotation taking the fitted normal to +z
    (``scipy.spatial.transform.Rotation.align_vectors``), then Rot(z, γ). Both give the same
    final pose once γ is fitted; they differ in the intermediate frame only.

Pose pipeline (no hand-picked points)
-------------------------------------
1. :func:`estimate_board_normal` — local planes on a raster of cells; non-planar cells (edges,
   walls) rejected; common normal of the planar cells by parallel-plane TLS, oriented towards
   the camera (origin).
2. :func:`coarse_pose` — the edge direction modulo 90° from the gradient orientation of the
   rasterised height map (4θ average); then the 4 quarter turns × 2 normal signs (a board seen
   rotated by 90°/180° or "upside down") and the translation are chosen by matching the
   measured height map to the CAD height map (least squares with a free height offset, all
   shifts at once by FFT correlation).
3. :func:`refine_in_plane` — in-plane angle and translation from the centres of the faces that
   are fully in view (mid-range of the height-gated points of each face) by 2-D Procrustes.
4. :func:`register_to_cad` — Open3D point-to-plane ICP against a sampling of the CAD mesh with
   exact face normals, started from that pose, then a point-to-plane polish against the face
   planes with fixed correspondences (Gauss–Newton, float64).

Differences from CloudCompare / PolyWorks practice: those tools start a best fit from manually
picked point pairs ("N-point pairing") and report RMS over all matched points; here the initial
guess is automatic and exhaustive over the board's symmetries, and ``fitness``/``rmse_mm`` are
Open3D's own figures (fraction of source points with a correspondence within the final
threshold, RMS of those correspondences) — not a deviation statistic of the faces.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .faces import FaceGrid, face_grid, unique_keys
from .planes import PlaneFitError, check_points, local_frame
from .transforms import (  # noqa: F401 - re-exported
    AlignmentError,
    apply_transform,
    elementary_rotation,
    invert_transform,
    rigid_transform,
    rot_x,
    rot_y,
    rot_z,
    rotation_to_z,
    subsample,
)
from .truth import BoardTruth

__all__ = [
    "AlignmentError",
    "Registration",
    "rot_x",
    "rot_y",
    "rot_z",
    "rigid_transform",
    "apply_transform",
    "invert_transform",
    "rotation_to_z",
    "elementary_rotation",
    "estimate_board_normal",
    "coarse_pose",
    "refine_in_plane",
    "register_to_cad",
    "subsample",
    "stratified_subsample",
]


def _check_points(points, name: str, min_points: int) -> np.ndarray:
    """:func:`metrology.planes.check_points` (float64 (N, 3), finite) raising :class:`AlignmentError`."""
    try:
        return check_points(points, name, min_points)
    except PlaneFitError as exc:
        raise AlignmentError(str(exc)) from None


def stratified_subsample(points, max_points: int, rng=0, *, cell_mm: float | None = None) -> np.ndarray:
    """Indices (sorted) of about ``max_points`` rows spread evenly over the cloud's footprint.

    The footprint (the two largest principal axes) is cut into about ``max_points / 8`` square
    cells and each cell keeps at most its share of the points at random, so a part of the board
    seen densely (near the camera, a partial second scan) does not outvote the rest in the pose
    search, and every part of the board is represented. ``len`` is ``max_points`` or a little
    less (cells with fewer points than their share keep all of them); every row when the cloud
    has at most ``max_points``.

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        The cloud (any frame), mm.
    max_points : int
        Target number of rows.
    rng : numpy.random.Generator or int
        Seed of the random pick inside each cell.
    cell_mm : float, optional
        Cell side (default: from the footprint's area and the number of cells).
    """
    p = np.asarray(points)
    n = p.shape[0]
    if int(max_points) < 1:
        raise AlignmentError(f"max_points: expected an integer >= 1, got {max_points!r}")
    if n <= max_points:
        return np.arange(n)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    # a random pre-selection bounds the cost on huge clouds (4 × the target is plenty per cell)
    pre = subsample(n, 4 * int(max_points), gen)
    q = np.asarray(p[pre], dtype=np.float64)
    q = q - q.mean(axis=0)
    _, _, vt = np.linalg.svd(q[:: max(1, q.shape[0] // 20000)], full_matrices=False)
    uv = q @ vt[:2].T
    lo = uv.min(axis=0)
    if cell_mm is None:
        area = max(float(np.ptp(uv[:, 0]) * np.ptp(uv[:, 1])), 1e-12)
        cell_mm = float(np.sqrt(area / max(1.0, max_points / 8.0)))
    ij = np.floor((uv - lo) / cell_mm).astype(np.int64)
    key = ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1]
    _, inv, cnt = unique_keys(key)
    # the per-cell quota that fills max_points: water-filling over the sorted cell counts
    c = np.sort(cnt)
    before = np.concatenate([[0], np.cumsum(c)[:-1]])
    fill = before + c * (c.size - np.arange(c.size))
    k = int(np.searchsorted(fill, max_points, side="left"))
    quota = c[-1] if k >= c.size else (max_points - before[k]) / (c.size - k)
    keep = gen.random(pre.size) < np.minimum(1.0, quota / cnt[inv])
    return pre[keep]


# ---------------------------------------------------------------------------- normal estimate
def _cell_moments(q: np.ndarray, cell_mm: float):
    ij = np.floor((q[:, :2] - q[:, :2].min(axis=0)) / cell_mm).astype(np.int64)
    key = ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1]
    _, inv, cnt = unique_keys(key)
    k = cnt.size
    s = np.stack([np.bincount(inv, weights=q[:, j], minlength=k) for j in range(3)], axis=1)
    mean = s / cnt[:, None]
    d = q - mean[inv]
    cov = np.empty((k, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            cov[:, a, b] = cov[:, b, a] = np.bincount(inv, weights=d[:, a] * d[:, b], minlength=k)
    return inv, cnt, mean, cov


def estimate_board_normal(points, *, max_points: int = 60_000, rng=0) -> np.ndarray:
    """Board normal (3,) from the planar cells of the cloud, pointing towards the origin.

    Works for any tilt and with clutter in view (a hand, a clamp): a first PCA frame puts the
    board roughly in xy; cells (6 point spacings, then 8 and 12 mm) get their own scatter matrix;
    a cell counts as planar when its smallest eigenvalue is small against its middle one (a
    column through clutter or across a step is not) and against the lower quartile of all cells;
    the first normal is the consensus of the planar cells' normals (the one most cells agree
    with within 15°, weighted by counts), later rounds keep only cells within 30° of it; the
    smallest eigenvector of the summed scatter of the kept cells is the common normal
    (parallel-plane TLS). A coarse estimate (mrad under camera noise); the assessment methods
    refine it.

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        Camera-frame cloud, mm.
    max_points : int, default 60 000
        Random subsample used.
    rng : numpy.random.Generator or int
        Subsampling seed.
    """
    p = _check_points(points, "points", 10)
    idx = subsample(p.shape[0], max_points, rng)
    s = p[idx]
    c = s.mean(axis=0)
    q0 = s - c
    _, sv, vt = np.linalg.svd(q0[:: max(1, q0.shape[0] // 20000)], full_matrices=False)
    if sv[1] <= 1e-9 * sv[0]:
        raise AlignmentError("points: the cloud is (nearly) collinear; no board plane")
    normal = vt[2]
    # growing cells: small ones find the planar patches of a stepped board, larger ones cut the
    # bias that noise along the viewing rays gives a TLS normal (≈ σ² sin(ray, normal) / L²·12)
    for k in range(3):
        frame = local_frame(normal)
        q = apply_transform(rigid_transform(frame, [0, 0, 0]), q0)
        area = np.ptp(q[:, 0]) * np.ptp(q[:, 1])
        spacing = np.sqrt(max(area, 1e-12) / q.shape[0])
        cell = max(6.0 * spacing, 1e-3 * np.sqrt(max(area, 1e-12)), (0.0, 8.0, 12.0)[k])
        inv, cnt, _, cov = _cell_moments(q, cell)
        good = np.flatnonzero(cnt >= 8)
        if good.size < 3:
            break
        lam, vec = np.linalg.eigh(cov[good] / cnt[good][:, None, None])
        n_cells = vec[:, :, 0]  # local frame
        flat = (lam[:, 0] <= 0.5 * lam[:, 1]) & (
            lam[:, 0] <= 3.0 * np.quantile(lam[:, 0], 0.25) + 1e-24 * float(np.max(lam[:, 0]))
        )
        if np.count_nonzero(flat) < 3:
            break
        ref = _consensus_direction(n_cells[flat], cnt[good][flat]) if k == 0 else np.array([0.0, 0.0, 1.0])
        keep = flat & (np.abs(n_cells @ ref) >= np.cos(np.deg2rad(30.0)))
        scatter = cov[good[keep]].sum(axis=0)
        w, v = np.linalg.eigh(scatter)
        normal = frame.T @ v[:, 0]
        normal /= np.linalg.norm(normal)
    normal = _level_normal(q0, normal, rng)
    if normal @ c > 0:
        normal = -normal
    return normal


def _consensus_direction(normals: np.ndarray, weights: np.ndarray, max_candidates: int = 400) -> np.ndarray:
    """The unit direction (sign-free) that the most weight of ``normals`` (K, 3) agrees with within 15°.

    Candidates are the normals themselves (an evenly spaced selection of at most
    ``max_candidates``); clutter cells point anywhere, the board's cells agree, so the consensus
    is the board's normal even where clutter would pull a least-squares average off.
    """
    # the current frame's normal (+z, the PCA plane's) is a candidate too: where the cells are
    # few and noisy (a sparse cloud) it wins unless the cells clearly agree on another
    cand = np.vstack([[0.0, 0.0, 1.0], normals[:: max(1, normals.shape[0] // max_candidates)]])
    agree = np.abs(cand @ normals.T) >= np.cos(np.deg2rad(15.0))
    return cand[int(np.argmax(agree.astype(np.float64) @ weights.astype(np.float64)))]


def _level_normal(q0: np.ndarray, normal: np.ndarray, rng, cell_mm: float = 6.0) -> np.ndarray:
    """Refine a normal from the centroids of planar cells grouped into flat regions.

    A TLS normal of noisy points is biased when the noise runs along the viewing rays rather
    than isotropically (≈ σ² sin(ray, normal) / in-plane variance): small cells suffer most.
    Cell *centroids* carry σ²/n instead of σ², and grouping neighbouring planar cells at the same
    height into regions (a face, the plate border ring) gives long lever arms; the common normal
    of the regions (parallel-plane TLS on the centroids, weighted by counts) is nearly unbiased.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    for _ in range(3):
        frame = local_frame(normal)
        q = apply_transform(rigid_transform(frame, [0, 0, 0]), q0)
        area = np.ptp(q[:, 0]) * np.ptp(q[:, 1])
        spacing = np.sqrt(max(area, 1e-12) / q.shape[0])
        cell = max(cell_mm, 6.0 * spacing)
        lo = q[:, :2].min(axis=0)
        ij = np.floor((q[:, :2] - lo) / cell).astype(np.int64)
        ny = int(ij[:, 1].max()) + 1
        key = ij[:, 0] * ny + ij[:, 1]
        ukey, inv, cnt = unique_keys(key)
        k = cnt.size
        mean = np.stack([np.bincount(inv, weights=q[:, j], minlength=k) for j in range(3)], axis=1) / cnt[:, None]
        d = q - mean[inv]
        cov = np.empty((k, 3, 3))
        for a_ in range(3):
            for b_ in range(a_, 3):
                cov[:, a_, b_] = cov[:, b_, a_] = np.bincount(inv, weights=d[:, a_] * d[:, b_], minlength=k)
        good = cnt >= 8
        if good.sum() < 6:
            return normal
        lam = np.full(k, np.inf)
        ev_cell, vec_cell = np.linalg.eigh(cov[good] / cnt[good][:, None, None])
        lam[good] = ev_cell[:, 0]
        planar = good & (lam <= 3.0 * np.quantile(lam[good], 0.25) + 1e-24 * float(np.max(lam[good])))
        planar[good] &= _untilted_cells(vec_cell[:, :, 0], ev_cell, cnt[good], planar[good])
        noise = np.sqrt(np.maximum(lam[planar], 0.0) / cnt[planar])
        thr = max(0.6, 4.0 * float(np.median(noise)))
        # adjacency of planar cells (right and up neighbours) at the same height
        idx_pl = np.flatnonzero(planar)
        rows, cols = [], []
        for step in (ny, 1):
            nb = ukey[idx_pl] + step
            j = np.minimum(np.searchsorted(ukey, nb), k - 1)
            hit = (ukey[j] == nb) & planar[j]
            hit[hit] &= np.abs(mean[idx_pl[hit], 2] - mean[j[hit], 2]) <= thr
            rows.append(idx_pl[hit])
            cols.append(j[hit])
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        if rows.size == 0:
            return normal
        graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(k, k))
        _, comp = connected_components(graph, directed=False)
        # count-weighted scatter of the cell centroids about their region's centroid, regions of
        # >= 3 planar cells, all regions at once
        cp = comp[idx_pl]
        n_cells = np.bincount(cp)
        sel = idx_pl[(n_cells[cp] >= 3) & _flat_regions(comp, idx_pl, mean, cnt, lam)[cp]]
        if sel.size == 0:
            return normal
        cs = comp[sel]
        wk = cnt[sel].astype(np.float64)
        wsum = np.bincount(cs, weights=wk)
        mu = np.stack([np.bincount(cs, weights=wk * mean[sel, j]) for j in range(3)], axis=1)
        mu = mu / np.maximum(wsum, 1e-300)[:, None]
        dd = (mean[sel] - mu[cs]) * np.sqrt(wk)[:, None]
        scatter = dd.T @ dd
        ev, vv = np.linalg.eigh(scatter)
        if ev[1] <= 1e-20 * max(ev[2], 1e-300):
            return normal
        nl = vv[:, 0] if vv[2, 0] > 0 else -vv[:, 0]
        new = frame.T @ nl
        new /= np.linalg.norm(new)
        turn = np.arccos(min(1.0, abs(float(new @ normal))))
        if turn > np.deg2rad(5.0):
            # the bias this removes is ~σ² / L² (mrad); a turn of degrees means the regions are
            # too few or too thin to fix a plane (a sparse cloud: regions of a few cells in a row)
            return normal
        done = turn < 1e-7
        normal = new
        if done:
            break
    return normal


def _untilted_cells(normals: np.ndarray, eigenvalues: np.ndarray, counts: np.ndarray, planar: np.ndarray) -> np.ndarray:
    """Which cells' own normals agree with the planar cells' common direction, to their noise.

    A cell straddling a step smaller than about twice the noise passes the eigenvalue test, and its
    centroid sits between the two levels: it links neighbouring faces of a staircase into one region,
    and in a frame tilted towards the staircase the steps look smaller still, so the next round links
    more (seen: 4° off on a 20 000-point subsample of the thesis board, a one-block-shifted pose
    after). Its own plane, though, leans towards the step (about 6 f (1 - f) h / L rad for a share f
    of the cell at height h over a cell of L): kept are cells within 3 standard deviations of their
    normal's noise (σ_tilt² ≈ 2 λ₀ / ((n - 3) λ₁), a least-squares slope on n points) plus 1.5°,
    of the count-weighted mean normal of the planar cells (the frame's own error drops out).

    Parameters
    ----------
    normals : ndarray (K, 3)
        Each cell's smallest eigenvector, in the current frame.
    eigenvalues : ndarray (K, 3)
        Ascending eigenvalues of each cell's covariance, mm².
    counts : ndarray (K,)
    planar : ndarray of bool (K,)
        The cells that passed the eigenvalue test.
    """
    n = normals * np.where(normals[:, 2:3] < 0, -1.0, 1.0)
    if np.count_nonzero(planar) < 3:
        return planar
    ref = (n[planar] * counts[planar, None]).sum(axis=0)
    ref /= np.linalg.norm(ref)
    tilt = np.arccos(np.clip(np.abs(n @ ref), 0.0, 1.0))
    sigma = np.sqrt(
        2.0 * np.maximum(eigenvalues[:, 0], 0.0) / (np.maximum(counts - 3, 1) * np.maximum(eigenvalues[:, 1], 1e-300))
    )
    return planar & (tilt <= 3.0 * sigma + np.deg2rad(1.5))


def _flat_regions(comp: np.ndarray, idx_pl: np.ndarray, mean: np.ndarray, cnt: np.ndarray, lam: np.ndarray):
    """Per region (component id): do its planar cells' centroids lie on one plane, to their noise?

    A cell straddling a step smaller than about twice the noise passes the planarity test, and its
    centroid sits between the two levels, so it chains neighbouring faces of a staircase into one
    "region" whose plane is the staircase's slope (2 mm per 29 mm row of the thesis board: 4°,
    seen on a 20 000-point subsample). Each region's own best plane through its centroids must fit
    them within 3 times their expected scatter (sum of the cells' smallest eigenvalue / count,
    the count-weighted centroid variance) or 0.25 mm, whichever is larger (the lens's residual
    bow over the plate's border ring stays well inside; a 2 mm staircase leaves ~0.7 mm).
    Regions of fewer than 4 cells cannot be tested and are kept.

    Returns
    -------
    ndarray of bool, shape (n_components,)
    """
    cp = comp[idx_pl]
    ok = np.ones(int(comp.max()) + 1, dtype=bool)
    order = np.argsort(cp, kind="stable")
    bounds = np.flatnonzero(np.diff(cp[order])) + 1
    for members in np.split(idx_pl[order], bounds):
        if members.size < 4:
            continue
        w = cnt[members].astype(np.float64)
        x = mean[members]
        mu = (x * w[:, None]).sum(axis=0) / w.sum()
        d = (x - mu) * np.sqrt(w)[:, None]
        resid_var = float(np.linalg.eigvalsh(d.T @ d)[0]) / w.sum()
        expected_var = float(np.sum(np.maximum(lam[members], 0.0))) / w.sum()
        ok[comp[members[0]]] = resid_var <= max(9.0 * expected_var, 0.25**2)
    return ok


# ---------------------------------------------------------------------------- coarse pose
def _raster(xy: np.ndarray, z: np.ndarray, origin: np.ndarray, cell: float, shape: tuple[int, int]):
    ij = np.floor((xy - origin) / cell).astype(np.int64)
    ok = (ij[:, 0] >= 0) & (ij[:, 0] < shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < shape[1])
    key = ij[ok, 0] * shape[1] + ij[ok, 1]
    cnt = np.bincount(key, minlength=shape[0] * shape[1])
    sz = np.bincount(key, weights=z[ok], minlength=shape[0] * shape[1])
    w = (cnt > 0).astype(np.float64)
    m = np.where(cnt > 0, sz / np.maximum(cnt, 1), 0.0)
    return m.reshape(shape), w.reshape(shape)


def _profile_sharpness(xy: np.ndarray, z: np.ndarray, theta: float, bin_mm: float) -> float:
    """Variance of the binned mean-height profiles along the two directions θ and θ + 90°.

    Aligned with the block grid the profiles are sharp step functions (with dips at the gaps);
    misaligned they blur, which lowers their variance.
    """
    c, s = np.cos(theta), np.sin(theta)
    total = 0.0
    for u in (c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]):
        k = np.floor((u - u.min()) / bin_mm).astype(np.int64)
        cnt = np.bincount(k)
        sz = np.bincount(k, weights=z)
        ok = cnt > 0
        m = sz[ok] / cnt[ok]
        w = cnt[ok]
        mu = float((m * w).sum() / w.sum())
        total += float((w * (m - mu) ** 2).sum() / w.sum())
    return total


def _edge_cells(xy: np.ndarray, z: np.ndarray, cell: float, step_mm: float, adaptive: bool = False) -> np.ndarray:
    """Centres (K, 2) of raster cells where the mean height jumps by more than ``step_mm``."""
    lo = xy.min(axis=0)
    ij = np.floor((xy - lo) / cell).astype(np.int64)
    shape = (int(ij[:, 0].max()) + 1, int(ij[:, 1].max()) + 1)
    key = ij[:, 0] * shape[1] + ij[:, 1]
    cnt = np.bincount(key, minlength=shape[0] * shape[1]).reshape(shape)
    sz = np.bincount(key, weights=z, minlength=shape[0] * shape[1]).reshape(shape)
    valid = cnt > 0
    m = np.where(valid, sz / np.maximum(cnt, 1), 0.0)
    edge = np.zeros(shape, dtype=bool)
    ax = np.abs(m[1:, :] - m[:-1, :])
    ay = np.abs(m[:, 1:] - m[:, :-1])
    vx = valid[1:, :] & valid[:-1, :]
    vy = valid[:, 1:] & valid[:, :-1]
    if adaptive:
        d = np.concatenate([ax[vx], ay[vy]])
        if d.size:
            step_mm = max(step_mm, 4.0 * 1.4826 * float(np.median(d)))
    jx = vx & (ax > step_mm)
    jy = vy & (ay > step_mm)
    edge[1:, :] |= jx
    edge[:-1, :] |= jx
    edge[:, 1:] |= jy
    edge[:, :-1] |= jy
    ii, jj = np.nonzero(edge)
    return lo + (np.column_stack([ii, jj]) + 0.5) * cell


def _peakiness(e: np.ndarray, theta: float, bin_mm: float) -> float:
    """Σ counts² of the projections of the edge cells on θ and θ + 90° (Hough-like)."""
    c, s = np.cos(theta), np.sin(theta)
    total = 0.0
    for u in (c * e[:, 0] + s * e[:, 1], -s * e[:, 0] + c * e[:, 1]):
        k = np.floor((u - u.min()) / bin_mm).astype(np.int64)
        cnt = np.bincount(k).astype(np.float64)
        total += float(cnt @ cnt)
    return total


def _edge_angle_mod90(xy: np.ndarray, z: np.ndarray, cell: float, step_mm: float = 0.8) -> float:
    """Edge direction modulo 90° (rad, in [-π/4, π/4)).

    The block edges are found as height jumps on a raster; the angle is the one at which their
    projections on two perpendicular axes pile up most (a two-direction Hough transform). Works
    for a partial view with a few blocks. Falls back to the profile-sharpness criterion when
    there are too few edge cells.
    """
    # noise-adaptive jump threshold: 4 robust σ of the neighbour differences (most are on flat
    # patches), at least ``step_mm``
    e = _edge_cells(xy, z, cell, step_mm, adaptive=True)
    if e.shape[0] >= 20:
        score = lambda t: _peakiness(e, t, cell)  # noqa: E731
    else:
        zc = z - np.median(z)
        score = lambda t: _profile_sharpness(xy, zc, t, 0.5)  # noqa: E731
    coarse = np.arange(-np.pi / 4, np.pi / 4, np.deg2rad(0.5))
    f = np.array([score(t) for t in coarse])
    k = int(np.argmax(f))
    fine = coarse[k] + np.deg2rad(np.linspace(-0.5, 0.5, 21))
    f2 = np.array([score(t) for t in fine])
    t = float(fine[int(np.argmax(f2))])
    return float((t + np.pi / 4) % (np.pi / 2) - np.pi / 4)


def _next_fast(n: int) -> int:
    from scipy.fft import next_fast_len

    return int(next_fast_len(n, real=True))


@dataclass(frozen=True)
class _CadMap:
    grid: FaceGrid
    cell: float
    origin: np.ndarray
    shape: tuple[int, int]
    f_g: np.ndarray
    f_g2: np.ndarray
    fft_shape: tuple[int, int]


def _cad_map(grid: FaceGrid, cell: float, pad_mm: float, nm: int) -> _CadMap:
    from scipy.fft import rfft2

    origin = np.array([-pad_mm, -pad_mm])
    shape = (int(np.ceil((grid.plate_x_mm + 2 * pad_mm) / cell)), int(np.ceil((grid.plate_y_mm + 2 * pad_mm) / cell)))
    ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    xy = np.column_stack([(origin[0] + (ii.ravel() + 0.5) * cell), (origin[1] + (jj.ravel() + 0.5) * cell)])
    # off the plate: the table the board stands on, z = 0 (plate bottom) in the board frame
    g = grid.height_map(xy, outside_mm=0.0).reshape(shape)
    fs = (_next_fast(shape[0] + nm - 1), _next_fast(shape[1] + nm - 1))
    return _CadMap(grid, cell, origin, shape, rfft2(g, fs), rfft2(g * g, fs), fs)


def _match(cm: _CadMap, m: np.ndarray, w: np.ndarray) -> tuple[float, tuple[int, int], float]:
    """Best integer shift of the measured map (m, w) onto the CAD map, with a free offset."""
    from scipy.fft import irfft2, rfft2

    nm0, nm1 = m.shape
    fw = rfft2(w[::-1, ::-1], cm.fft_shape)
    fwm = rfft2((w * m)[::-1, ::-1], cm.fft_shape)
    sl = (slice(nm0 - 1, cm.shape[0]), slice(nm1 - 1, cm.shape[1]))
    c_wg = irfft2(cm.f_g * fw, cm.fft_shape)[sl]
    c_wg2 = irfft2(cm.f_g2 * fw, cm.fft_shape)[sl]
    c_wmg = irfft2(cm.f_g * fwm, cm.fft_shape)[sl]
    n_w = float(w.sum())
    a = float((w * m * m).sum())
    b = float((w * m).sum())
    off = (b - c_wg) / n_w  # optimal offset: measured - cad
    ssd = a - 2 * c_wmg + c_wg2 - n_w * off * off
    k = int(np.argmin(ssd))
    t = np.unravel_index(k, ssd.shape)
    return float(ssd.flat[k] / n_w), (int(t[0]), int(t[1])), float(off.flat[k])


def _board_slab(z: np.ndarray, thickness_mm: float, margin_mm: float = 3.0) -> np.ndarray:
    """Mask of the points in the slab ``thickness_mm + 2 margin_mm`` thick holding the most points.

    The board, the table it stands on and the noise around them fit in it; a hand 70 mm in
    front of a corner or a wall behind does not. The margin (3 mm ≈ 3 σ of a plenoptic camera's
    noise at 450 mm) is a stated choice, not fitted.
    """
    zs = np.sort(z)
    width = thickness_mm + 2.0 * margin_mm
    inside = np.searchsorted(zs, zs + width, side="right") - np.arange(zs.size)
    lo = zs[int(np.argmax(inside))]
    return (z >= lo) & (z <= lo + width)


def coarse_pose(points, truth: BoardTruth, *, max_points: int = 60_000, cell_mm: float | None = None, rng=0):
    """Automatic initial ``board_from_camera`` (4 × 4) and a diagnostics dict.

    Robust to any in-plane rotation (including 90° and 180°, "upside down") and to the sign of
    the normal; the cloud may cover only part of the board (the part must have height structure
    — a flat patch of one face matches anywhere).

    Two normals may be tried: :func:`estimate_board_normal` (planar cells; robust to clutter) and,
    when it differs from it by more than 1°, the whole subsample's plane (PCA). A cloud whose noise
    is correlated over a cell (a focused plenoptic camera's per-pixel depth blended from per-lens
    estimates: at 750 mm the R12-like raw fidelity's cells lean by 25–37° median) makes the
    planar-cell consensus arbitrary (3–12° off) while the board's own plane is still right to
    0.4°; the CAD match then decides, by the verified residual of each normal's best hypothesis.
    """
    p = _check_points(points, "points", 10)
    grid = face_grid(truth)
    normal = estimate_board_normal(p, max_points=max_points, rng=rng)
    idx = subsample(p.shape[0], max_points, rng)
    s = p[idx]
    c = s.mean(axis=0)
    best = _pose_for_normal(s, c, normal, grid, truth, cell_mm, rng, None)
    _, _, vt = np.linalg.svd((s - c)[:: max(1, s.shape[0] // 20000)], full_matrices=False)
    plane = vt[2] if vt[2] @ c <= 0 else -vt[2]
    if np.arccos(min(1.0, abs(float(plane @ normal)))) > np.deg2rad(1.0):
        sv = best[3]  # both normals verified on the same points (no further draw from rng)
        if best[0] is None:  # a single raster hypothesis was not verified: verify it now to compare
            best = _pose_for_normal(s, c, normal, grid, truth, cell_mm, rng, sv)
        other = _pose_for_normal(s, c, plane, grid, truth, cell_mm, rng, sv)
        if other[0] < best[0]:
            best = other
    return best[1], best[2]


def _pose_for_normal(s, c, normal, grid: FaceGrid, truth: BoardTruth, cell_mm, rng, sv):
    """:func:`coarse_pose` for one normal: (verified residual or None, pose, diagnostics, verification points).

    ``sv`` None: the verification points are drawn from ``rng`` (after the slab cut, as before) and
    a single raster hypothesis is not verified; given: they are these, and every hypothesis is.
    """
    r0 = rotation_to_z(normal)
    q = apply_transform(rigid_transform(r0, -r0 @ c), s)
    # clutter in front of the board (a hand, a clamp) or behind it: keep the slab as thick as
    # the board (table to highest face) that holds the most points — when it holds most of the
    # cloud; a cloud mostly off any such slab is not a board seen with clutter and is left whole
    # (it then fails or is flagged downstream as before)
    in_slab = _board_slab(q[:, 2], float(np.max(grid.face_z_mm)))
    n_slab = int(np.count_nonzero(in_slab))
    if n_slab >= max(10, q.shape[0] // 2):
        q, s = q[in_slab], s[in_slab]
    area = np.ptp(q[:, 0]) * np.ptp(q[:, 1])
    spacing = float(np.sqrt(max(area, 1e-12) / q.shape[0]))
    theta = _edge_angle_mod90(q[:, :2], q[:, 2], max(1.0, 2.0 * spacing))
    q = apply_transform(rigid_transform(rot_z(-theta), [0, 0, 0]), q)
    cell = float(cell_mm) if cell_mm is not None else max(3.0, 2.0 * spacing)
    extent = float(np.sqrt(np.ptp(q[:, 0]) ** 2 + np.ptp(q[:, 1]) ** 2))
    nm = int(np.ceil(extent / cell)) + 2
    # placements whose patch overlaps the plate by at least ~40 % of the patch size
    cm = _cad_map(grid, cell, pad_mm=0.6 * extent + 10.0, nm=nm)
    hyps = []
    for flip in (1, -1):
        hf = np.eye(3) if flip == 1 else rot_x(np.pi)
        for k in range(4):
            h = rot_z(k * np.pi / 2) @ hf
            qk = apply_transform(rigid_transform(h, [0, 0, 0]), q)
            lo = qk[:, :2].min(axis=0)
            m, w = _raster(qk[:, :2], qk[:, 2], lo, cell, (nm, nm))
            score, t, off = _match(cm, m, w)
            hyps.append((score, h, lo, t, off, flip, k))
    best_score = min(hh[0] for hh in hyps)
    cands = sorted((hh for hh in hyps if hh[0] <= 1.5 * best_score + 1e-6), key=lambda hh: hh[0])[:4]
    # verify the candidates on the points: refine each in the plane, then score the residual to
    # the CAD height map (median offset, truncated quadratic) — decisive where the raster is not
    verify = len(cands) > 1 or sv is not None
    if sv is None:
        sv = s[subsample(s.shape[0], 10_000, rng)]
    scored = []
    for score, h, lo, t, off, flip, k in cands:
        shift_xy = cm.origin + np.array(t) * cell - lo
        rot = h @ rot_z(-theta) @ r0
        trans = np.array([shift_xy[0], shift_xy[1], -off]) - rot @ c
        tk = rigid_transform(rot, trans)
        if verify:
            tk, _ = refine_in_plane(sv, truth, tk, iterations=3)
            b = apply_transform(tk, sv)
            r = b[:, 2] - grid.height_map(b[:, :2], outside_mm=0.0)
            r = np.minimum(np.abs(r - np.median(r)), 5.0)
            fine = float(np.mean(r * r))
        else:
            fine = 0.0
        scored.append((fine, tk, score, flip, k))
    best_fine = min(x[0] for x in scored)
    # a symmetric board (the thesis board is symmetric under a half turn) or a symmetric partial
    # view matches several hypotheses equally well; among those, prefer the one whose board x
    # axis is closest to the camera x axis (deterministic; documented)
    tied = [x for x in scored if x[0] <= 1.05 * best_fine + 1e-9]
    # ... and the board's own symmetry makes a twin of each tied pose exactly as good, whether or
    # not the raster search scored it: without the twins, noise and lens distortion put the twin
    # > 5 % behind now and then (1 of 30 acquisitions of the demo at 450 mm) and the convention
    # gave way to a half-turned labelling (r0c0 read as r6c6)
    tied += [(x[0], sym @ x[1], x[2], x[3], (x[4] + dk) % 4) for x in tied for sym, dk in board_symmetries(grid)]
    fine, pose, score, flip, k = max(tied, key=lambda x: float(x[1][0, 0]))
    info = {
        "normal_camera": (normal if flip == 1 else -normal),
        "edge_angle_rad": theta,
        "quarter_turns": k,
        "flipped": flip == -1,
        "match_rms_mm": float(np.sqrt(max(score, 0.0))),
        "n_equivalent_hypotheses": len(tied),
        "n_verified_hypotheses": len(cands),
        "verify_rms_mm": float(np.sqrt(fine)),
        "hypothesis_rms_mm": sorted(float(np.sqrt(max(hh[0], 0.0))) for hh in hyps),
        "raster_cell_mm": cell,
        "spacing_mm": spacing,
    }
    return (best_fine if verify else None), pose, info, sv


def board_symmetries(grid: FaceGrid, tol_mm: float = 1e-6) -> list[tuple[np.ndarray, int]]:
    """The in-plane turns that map the board onto itself: ``(S, quarter_turns)`` pairs.

    ``S`` (4 × 4) acts on board-frame points; a turn counts when the plate, the block layout and
    every face height map onto themselves within ``tol_mm`` (the thesis board: the half turn).
    The identity is not listed. A cloud of such a board cannot tell a pose from ``S @ pose``.
    """
    cx, cy = grid.plate_x_mm / 2.0, grid.plate_y_mm / 2.0
    span_x = (grid.n_cols - 1) * grid.pitch_x_mm + grid.block_mm
    span_y = (grid.n_rows - 1) * grid.pitch_y_mm + grid.block_mm
    centred = abs(grid.x0_mm + span_x / 2.0 - cx) <= tol_mm and abs(grid.y0_mm + span_y / 2.0 - cy) <= tol_mm
    if not centred:
        return []
    z = grid.face_z_mm
    out = []
    for dk in (1, 2, 3):
        if dk % 2 == 1:
            square = grid.n_rows == grid.n_cols and abs(grid.pitch_x_mm - grid.pitch_y_mm) <= tol_mm
            if not (square and abs(grid.plate_x_mm - grid.plate_y_mm) <= tol_mm):
                continue
        if np.allclose(np.rot90(z, dk), z, atol=tol_mm, rtol=0.0):
            r = rot_z(dk * np.pi / 2)
            out.append((rigid_transform(r, np.array([cx, cy, 0.0]) - r @ np.array([cx, cy, 0.0])), dk))
    return out


# ---------------------------------------------------------------------------- in-plane refine
def _neighbour_min_step(grid: FaceGrid) -> np.ndarray:
    z = grid.face_z_mm
    pad = np.pad(z, 1, constant_values=grid.plate_top_z_mm)
    steps = np.full(z.shape, np.inf)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == dj == 0:
                continue
            nb = pad[1 + di : 1 + di + z.shape[0], 1 + dj : 1 + dj + z.shape[1]]
            steps = np.minimum(steps, np.abs(z - nb))
    return np.minimum(steps, np.abs(z - grid.plate_top_z_mm))


def face_centres_measured(points_board: np.ndarray, grid: FaceGrid, *, grow_mm: float, spacing_mm: float):
    """Measured (x, y) centres of the faces fully in view (mid-range of height-gated points).

    Returns (face_index (K,), centres (K, 2)).
    """
    b = np.asarray(points_board)
    if b.dtype == np.float64 and b.flags.c_contiguous:
        try:
            from ._face_kernels import face_centres_kernel
        except ImportError:  # pragma: no cover - numba is optional
            pass
        else:  # the same rules compiled (called ~25 times per assessment on the fit subsample)
            half = max(grid.pitch_x_mm, grid.pitch_y_mm) / 2 + grow_mm
            need = grid.block_mm - 1.0 - 4.0 * spacing_mm
            return face_centres_kernel(
                b, grid.x0_mm, grid.y0_mm, grid.pitch_x_mm, grid.pitch_y_mm, grid.block_mm, grid.n_rows,
                grid.n_cols, _neighbour_min_step(grid).ravel(), grid.face_z_mm.ravel(), half, need,
            )  # fmt: skip
    return _face_centres_numpy(b, grid, grow_mm=grow_mm, spacing_mm=spacing_mm)


def _face_centres_numpy(points_board: np.ndarray, grid: FaceGrid, *, grow_mm: float, spacing_mm: float):
    """:func:`face_centres_measured` in numpy (without numba)."""
    x, y, z = points_board[:, 0], points_board[:, 1], points_board[:, 2]
    # nearest block of the grid (its Voronoi cell reaches half a gap beyond the footprint)
    col = np.rint((x - grid.x0_mm - grid.block_mm / 2) / grid.pitch_x_mm).astype(np.int64)
    row = np.rint((y - grid.y0_mm - grid.block_mm / 2) / grid.pitch_y_mm).astype(np.int64)
    lx = x - grid.x0_mm - col * grid.pitch_x_mm
    ly = y - grid.y0_mm - row * grid.pitch_y_mm
    ok = (col >= 0) & (col < grid.n_cols) & (row >= 0) & (row < grid.n_rows)
    half = max(grid.pitch_x_mm, grid.pitch_y_mm) / 2 + grow_mm
    ok &= (np.abs(lx - grid.block_mm / 2) <= half) & (np.abs(ly - grid.block_mm / 2) <= half)
    steps = _neighbour_min_step(grid)
    fid = np.where(ok, row * grid.n_cols + col, 0)
    gate = 0.45 * steps.ravel()[fid]
    ok &= np.abs(z - grid.face_z_mm.ravel()[fid]) <= gate
    fid = fid[ok]
    xs, ys = x[ok], y[ok]
    # a stable sort of small integers: numpy radix-sorts 16-bit keys (O(N))
    key = fid.astype(np.int16) if grid.n_faces < 2**15 else fid
    order = np.argsort(key, kind="stable")
    fid, xs, ys = fid[order], xs[order], ys[order]
    bounds = np.flatnonzero(np.diff(fid)) + 1
    starts = np.concatenate([[0], bounds]).astype(np.int64)
    ends = np.concatenate([bounds, [fid.size]]).astype(np.int64)
    if fid.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
    size = ends - starts
    kk = (0.001 * size).astype(np.int64)  # trim 0.1 % at each end (order statistics, no interpolation)
    # kk = 0 (faces under 1000 points): the extremes, all faces at once
    lo = np.column_stack([np.minimum.reduceat(xs, starts), np.minimum.reduceat(ys, starts)])
    hi = np.column_stack([np.maximum.reduceat(xs, starts), np.maximum.reduceat(ys, starts)])
    for i in np.flatnonzero((kk > 0) & (size >= 20)):
        a, b, k = starts[i], ends[i], kk[i]
        qx = np.partition(xs[a:b], [k, b - a - 1 - k])[[k, b - a - 1 - k]]
        qy = np.partition(ys[a:b], [k, b - a - 1 - k])[[k, b - a - 1 - k]]
        lo[i], hi[i] = (qx[0], qy[0]), (qx[1], qy[1])
    need = grid.block_mm - 1.0 - 4.0 * spacing_mm
    ext = hi - lo
    # fewer than 20 points, or clipped by the view (or a hole): its mid-range is biased
    use = (size >= 20) & (ext[:, 0] >= need) & (ext[:, 1] >= need)
    faces = fid[starts[use]]
    centres = 0.5 * (lo[use] + hi[use])
    return np.asarray(faces, dtype=np.int64), np.asarray(centres, dtype=np.float64).reshape(-1, 2)


def refine_in_plane(
    points, truth: BoardTruth, board_from_camera: np.ndarray, *, iterations: int = 6, spacing_mm: float | None = None
) -> tuple[np.ndarray, dict]:
    """Correct the in-plane angle and translation of a pose from the face centres in view.

    Only the rotation about the board z axis and the (x, y) translation change. Needs ≥ 2 faces
    fully in view for the angle (1 face: translation only; 0: pose unchanged, flagged).
    """
    grid = face_grid(truth)
    t = board_from_camera.copy()
    p = _check_points(points, "points", 1)
    info = {"n_faces_for_inplane": 0}
    if spacing_mm is None:
        b = apply_transform(t, p)
        area = np.ptp(b[:, 0]) * np.ptp(b[:, 1])
        spacing_mm = float(np.sqrt(max(area, 1e-12) / max(p.shape[0], 1)))
    cad_c = grid.centres_xy()
    grow = 0.0
    for _ in range(iterations):
        b = apply_transform(t, p)
        fids, meas = face_centres_measured(b, grid, grow_mm=grow, spacing_mm=spacing_mm)
        info["n_faces_for_inplane"] = int(fids.size)
        if fids.size == 0:
            break
        ref = cad_c[fids]
        if fids.size == 1:
            r2 = np.eye(2)
            d = ref[0] - meas[0]
        else:
            mu_m, mu_r = meas.mean(axis=0), ref.mean(axis=0)
            hmat = (meas - mu_m).T @ (ref - mu_r)
            u, _, vt = np.linalg.svd(hmat)
            dd = np.sign(np.linalg.det(vt.T @ u.T))
            r2 = vt.T @ np.diag([1.0, dd]) @ u.T
            d = mu_r - r2 @ mu_m
        corr = np.eye(4)
        corr[:2, :2] = r2
        corr[:2, 3] = d
        t = corr @ t
        info["inplane_step_mm"] = float(np.abs(d).max())
        # converged: a step of 1e-6 mm / 1e-9 rad is far below the face centres' own noise (µm)
        if np.abs(d).max() < 1e-6 and abs(r2[1, 0]) < 1e-9:
            break
    return t, info


# ---------------------------------------------------------------------------- ICP
@dataclass(frozen=True)
class Registration:
    """Result of :func:`register_to_cad`.

    Attributes
    ----------
    board_from_camera : ndarray (4, 4)
    fitness : float
        Open3D ICP fitness: fraction of the source points with a CAD correspondence within
        ``max_correspondence_mm`` at the end of ICP.
    rmse_mm : float
        Open3D ICP ``inlier_rmse``: RMS point-to-CAD distance of those correspondences, mm.
    polish_rms_mm : float
        RMS point-to-plane residual of the final face polish (face and plate points), mm.
    n_source : int
        Points used (after subsampling).
    max_correspondence_mm : float
    initial : ndarray (4, 4)
        The automatic initial guess ICP started from.
    diagnostics : dict
    """

    board_from_camera: np.ndarray
    fitness: float
    rmse_mm: float
    polish_rms_mm: float
    n_source: int
    max_correspondence_mm: float
    initial: np.ndarray
    diagnostics: dict = field(default_factory=dict)


def _cad_samples(truth: BoardTruth, spacing_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Points on the truth mesh triangles (≈ ``spacing_mm`` apart) with their exact normals.

    Triangle k with m_k = ⌈√(2·area_k) / spacing⌉ gets the (m_k+1)(m_k+2)/2 barycentric lattice
    points a + (i/m)(b − a) + (j/m)(c − a), i + j ≤ m (i major), in triangle order: (P, 3) points
    and (P, 3) unit normals. The triangles are batched by m (a few distinct values), not looped.
    """
    v = np.asarray(truth.vertices_mm, dtype=np.float64)
    tri = np.asarray(truth.triangles, dtype=np.int64)
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    nrm = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(nrm, axis=1)
    nrm = nrm / np.maximum(2 * area, 1e-300)[:, None]
    keep = nrm[:, 2] > -0.5  # nothing on the plate bottom faces a camera above the board
    a, b, c, nrm, area = a[keep], b[keep], c[keep], nrm[keep], area[keep]
    m = np.maximum(1, np.ceil(np.sqrt(2 * area) / spacing_mm)).astype(np.int64)
    counts = (m + 1) * (m + 2) // 2
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pts = np.empty((int(counts.sum()), 3))
    nrms = np.empty_like(pts)
    for mk in np.unique(m):
        ks = np.flatnonzero(m == mk)
        i, j = np.meshgrid(np.arange(mk + 1), np.arange(mk + 1), indexing="ij")
        sel = (i + j) <= mk
        u, w = i[sel] / mk, j[sel] / mk  # (n_k,) lattice of this m, in the order of one triangle
        block = a[ks, None, :] + u[None, :, None] * (b - a)[ks, None, :] + w[None, :, None] * (c - a)[ks, None, :]
        rows = (start[ks, None] + np.arange(u.size)[None, :]).ravel()
        pts[rows] = block.reshape(-1, 3)
        nrms[rows] = np.repeat(nrm[ks], u.size, axis=0)
    return pts, nrms


def polish_to_faces(
    points_board: np.ndarray, labels: np.ndarray, grid: FaceGrid, iterations: int = 3
) -> tuple[np.ndarray, float]:
    """Small-angle point-to-plane Gauss–Newton against the face (and plate) planes z = z_f.

    Solves for rotations about x and y and the z translation only (the top planes do not
    constrain x, y or the rotation about z). Returns (4 × 4 correction, rms_mm).
    """
    from .faces import PLATE

    sel = labels >= 0
    sel_p = labels == PLATE
    b = points_board[sel | sel_p]
    zt = np.where(
        labels[sel | sel_p] == PLATE, grid.plate_top_z_mm, grid.face_z_mm.ravel()[np.maximum(labels[sel | sel_p], 0)]
    )
    if b.shape[0] < 3:
        return np.eye(4), float("nan")
    corr = np.eye(4)
    centre = b.mean(axis=0)
    for _ in range(iterations):
        q = apply_transform(corr, b) - centre
        r = q[:, 2] + centre[2] - zt
        # z' = z + a*y - b*x + tz  (rotation ωx = a about x: z += y a; ωy = b about y: z -= x b)
        jac = np.column_stack([q[:, 1], -q[:, 0], np.ones(q.shape[0])])
        sol, *_ = np.linalg.lstsq(jac, -r, rcond=None)
        rot = Rotation.from_rotvec([sol[0], sol[1], 0.0]).as_matrix()
        step = rigid_transform(rot, [0, 0, 0])
        step = rigid_transform(np.eye(3), centre) @ step @ rigid_transform(np.eye(3), -centre)
        step[2, 3] += sol[2]
        corr = step @ corr
    q = apply_transform(corr, b)
    rms = float(np.sqrt(np.mean((q[:, 2] - zt) ** 2)))
    return corr, rms


def register_to_cad(
    points_mm,
    truth: BoardTruth,
    *,
    init: np.ndarray | None = None,
    max_points: int = 20_000,
    max_correspondence_mm: float | None = None,
    cad_spacing_mm: float = 2.0,
    max_iterations: int = 15,
    polish: bool = True,
    margin_mm: float | None = None,
    rng=0,
) -> Registration:
    """Register a camera-frame cloud to the CAD truth mesh.

    Parameters
    ----------
    points_mm : ndarray (N, 3)
        Camera-frame points, mm.
    truth : targets.BoardTruth
    init : ndarray (4, 4), optional
        Initial ``board_from_camera``; default :func:`coarse_pose` + :func:`refine_in_plane`.
    max_points : int
        Source subsample for ICP (default 20 000).
    max_correspondence_mm : float, optional
        ICP correspondence threshold (default: 3 × the point spacing, at least 1 mm).
    cad_spacing_mm : float
        Sampling of the CAD mesh (default 2 mm; exact normals from the triangles, so the
        point-to-plane residual on a face does not depend on this spacing).
    polish : bool
        Finish with :func:`polish_to_faces` (tilt and z from the face planes with fixed
        correspondences) — removes the small bias that nearest-neighbour correspondences at the
        block edges leave in ICP.
    max_iterations : int
        ICP iteration limit (default 15).
    margin_mm : float, optional
        Face-segmentation margin of the polish step, passed to :func:`metrology.faces.segment_faces`
        (default: its own).
    rng : Generator or int
        Seed of the subsamples and of the coarse pose search.

    Returns
    -------
    Registration
    """
    import open3d as o3d

    from .faces import segment_faces

    p = _check_points(points_mm, "points_mm", 10)
    idx = subsample(p.shape[0], max_points, rng)
    s = p[idx]
    diag: dict = {}
    if init is None:
        init, info = coarse_pose(s, truth, rng=rng)
        init, info2 = refine_in_plane(s, truth, init)
        diag.update(info)
        diag.update(info2)
    init = np.asarray(init, dtype=np.float64)
    b = apply_transform(init, s)
    area = np.ptp(b[:, 0]) * np.ptp(b[:, 1])
    spacing = float(np.sqrt(max(area, 1e-12) / s.shape[0]))
    if max_correspondence_mm is None:
        max_correspondence_mm = max(1.0, 3.0 * spacing)
    tgt_p, tgt_n = _cad_samples(truth, cad_spacing_mm)
    # work in a frame centred on the board so coordinates are small
    centre = np.array([truth.spec.plate_size_x_mm / 2, truth.spec.plate_size_y_mm / 2, truth.plate_top_z_mm])
    tgt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(tgt_p - centre))
    tgt.normals = o3d.utility.Vector3dVector(tgt_n)
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(b - centre))
    est = o3d.pipelines.registration.TransformationEstimationPointToPlane()
    crit = o3d.pipelines.registration.ICPConvergenceCriteria(1e-12, 1e-12, int(max_iterations))
    cur = np.eye(4)
    res = None
    res = o3d.pipelines.registration.registration_icp(src, tgt, float(max_correspondence_mm), cur, est, crit)
    cur = np.asarray(res.transformation)
    # board_from_camera = C · cur · C⁻¹ · init
    cmat = rigid_transform(np.eye(3), centre)
    t = cmat @ cur @ invert_transform(cmat) @ init
    polish_rms = float("nan")
    if polish:
        grid = face_grid(truth)
        for k in range(2):
            bb = apply_transform(t, s)
            seg = segment_faces(bb, truth, margin_mm=margin_mm, grid=grid)
            corr, polish_rms = polish_to_faces(bb, seg.labels, grid)
            t = corr @ t
            if k == 0:
                # the top planes do not constrain x, y or the angle about z; nearest-neighbour
                # correspondences at block edges bias them slightly: re-take them from the faces
                s_big = p[subsample(p.shape[0], max(max_points, 200_000), rng)]
                t, info3 = refine_in_plane(s_big, truth, t)
                diag["n_faces_for_inplane"] = info3["n_faces_for_inplane"]
    diag["icp_correspondences"] = int(np.asarray(res.correspondence_set).shape[0])
    return Registration(
        board_from_camera=t,
        fitness=float(res.fitness),
        rmse_mm=float(res.inlier_rmse),
        polish_rms_mm=polish_rms,
        n_source=int(s.shape[0]),
        max_correspondence_mm=float(max_correspondence_mm),
        initial=init,
        diagnostics=diag,
    )
