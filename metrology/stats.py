"""Per-face statistics against the CAD truth and their aggregation over acquisitions.

Per acquisition (:func:`face_statistics`), for every CAD face, heights above the plate top in
the board frame:

- ``n``; ``mean_mm`` (seed 001 eq. (3.13)); ``std_mm`` with N − 1 (eq. (3.14));
  ``median_mm``; ``mad_mm`` — the *raw* median absolute deviation from the median (multiply by
  1.4826 for a normal-consistent σ; CloudCompare and PolyWorks print σ, not the MAD);
  ``min_mm``/``max_mm``;
- ``flatness_mm`` — range of signed distances to the face's own TLS plane (as CloudCompare
  prints it), ``flatness_minzone_mm`` — ISO 1101 minimum zone (linear programming);
- ``truth_mm`` (CAD height), ``error_mm = mean − truth``;
- ``relative_mm``/``relative_truth_mm``/``relative_error_mm`` — heights relative to a reference
  face, as in the thesis' tables (seed 001 §4, "relative height").

``status``: ``"ok"`` (n ≥ 3 and a plane could be fitted), ``"too_few"`` (1 or 2 points — mean,
median, min and max are given, spread statistics and flatness are NaN), ``"empty"`` (no point:
every statistic NaN). NaN appears *only* together with such a status.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .minzone import CandidatePools, minimum_zone_labelled
from .minzone import minimum_zone as certified_minimum_zone
from .planes import PlaneFitError, flatness
from .truth import BoardTruth

# numba (optional) runs the per-face statistics in one O(N) counting sort + per-face passes;
# without it the numpy path below gives the same numbers.
_USE_NUMBA = True
_KERNEL: list = []

__all__ = [
    "AGGREGATE_COLUMNS",
    "AGGREGATE_GROUPS",
    "FACE_COLUMNS",
    "StatsError",
    "aggregate",
    "face_statistics",
    "sorted_groups",
]

FACE_COLUMNS = [
    "face",
    "alias",
    "n",
    "mean_mm",
    "std_mm",
    "median_mm",
    "mad_mm",
    "min_mm",
    "max_mm",
    "flatness_mm",
    "flatness_minzone_mm",
    "truth_mm",
    "error_mm",
    "relative_mm",
    "relative_truth_mm",
    "relative_error_mm",
    "status",
]


class StatsError(ValueError):
    """Invalid input to the statistics."""


def sorted_groups(labels: np.ndarray, n_groups: int) -> tuple[np.ndarray, np.ndarray]:
    """Order of the points grouped by label (labels < 0 dropped) and the group start offsets.

    Returns (order (M,), starts (n_groups + 1,)) so that group g is ``order[starts[g]:starts[g+1]]``.
    One stable counting sort (radix for small integer labels).
    """
    lab = np.asarray(labels)
    sel = np.flatnonzero(lab >= 0)
    order = sel[np.argsort(lab[sel], kind="stable")]
    counts = np.bincount(lab[sel], minlength=n_groups)
    starts = np.concatenate([[0], np.cumsum(counts)])
    return order, starts


def face_statistics(
    points_board: np.ndarray,
    labels: np.ndarray,
    truth: BoardTruth,
    *,
    reference_face: str | None = None,
    minimum_zone: bool = True,
    min_points: int = 3,
    z_board_mm: np.ndarray | None = None,
    _pass1: tuple | None = None,
    _board_z_from: np.ndarray | None = None,
) -> pd.DataFrame:
    """Statistics of every CAD face for one acquisition.

    Parameters
    ----------
    points_board : ndarray (N, 3)
        Board-frame points, mm.
    labels : ndarray of int (N,)
        Face index per point (order of ``truth.faces``), negative = not on a face.
    truth : targets.BoardTruth
    reference_face : str, optional
        Face id (or alias) for relative heights; default: the lowest CAD face with status ok
        (first in face order among equals) — the thesis' convention (reference at 0 mm).
    minimum_zone : bool
        Compute ``flatness_minzone_mm`` (linear programming per face; NaN and noted when off).
    min_points : int
        Minimum points for status ``ok`` (≥ 3).
    z_board_mm : ndarray (N,), optional
        Board-frame z of the points. When given, ``points_board`` may be in any frame related
        to the board frame by a rigid motion (it is only used for the flatness, which is
        invariant) — the pipeline passes the camera-frame cloud to avoid a full-size copy.

    Returns
    -------
    pandas.DataFrame with :data:`FACE_COLUMNS`, one row per CAD face in truth order.
    """
    p = np.asarray(points_board)
    lab = np.asarray(labels)
    if p.ndim != 2 or p.shape[1] != 3 or lab.shape != (p.shape[0],):
        raise StatsError(f"points_board (N, 3) and labels (N,) expected, got {p.shape} and {lab.shape}")
    if _board_z_from is not None:
        # the pipeline's hand-over: board z = tz[:3] . p + tz[3], then + tz[4] (its labelling pass's
        # expression and datum shift), recomputed in the grouped pass instead of stored
        zb = np.zeros(0)
    else:
        zb = p[:, 2] if z_board_mm is None else np.asarray(z_board_mm)
    if _board_z_from is None and zb.shape != (p.shape[0],):
        raise StatsError(f"z_board_mm: expected shape ({p.shape[0]},), got {zb.shape}")
    if int(min_points) < 3:
        raise StatsError(f"min_points: must be >= 3 (a plane needs 3 points), got {min_points!r}")
    faces = truth.faces
    nf = len(faces)
    if lab.size and lab.max() >= nf:
        raise StatsError(f"labels: face index {int(lab.max())} out of range for {nf} faces")
    plate = float(truth.plate_top_z_mm)
    cols = {k: np.full(nf, np.nan) for k in FACE_COLUMNS if k.endswith("_mm")}
    kernel = _face_kernel() if _USE_NUMBA else None
    certificates: dict[int, dict] = {}
    if _board_z_from is not None and (kernel is None or _pass1 is None or p.dtype not in (np.float32, np.float64)):
        tz = np.asarray(_board_z_from, dtype=np.float64)  # the same expression in numpy: the same bits
        x, y, z = (p[:, k].astype(np.float64) for k in range(3))
        zb = (tz[0] * x + tz[1] * y + tz[2] * z + tz[3]) + tz[4]
        _board_z_from = None
    if kernel is not None and p.dtype in (np.float32, np.float64) and zb.dtype == np.float64:
        moments, planes, grouped, order_stats = kernel
        pc = np.ascontiguousarray(p)
        zc = np.ascontiguousarray(zb, dtype=np.float64)
        tz = np.zeros(5) if _board_z_from is None else np.asarray(_board_z_from, dtype=np.float64)
        lab32 = np.ascontiguousarray(lab, dtype=np.int32)
        if _pass1 is None:  # the moments not supplied by the labelling pass: compute them
            _pass1 = (
                np.zeros(nf, dtype=np.int64),
                np.zeros((nf, 3)),
                np.zeros((nf, 3)),
                np.zeros(nf),
                np.zeros((nf, 6)),
            )
            moments(pc, zc, lab32, *_pass1)
        counts, ref, sd, sz, s2 = _pass1
        c, normal, centre, collinear, axes, half, sigma = planes(counts, ref, sd, s2, int(min_points))
        # pool depth: one rms residual (a zone tilted by the cells' noise stays within it, see
        # minzone.CandidatePools), floored far above rounding for a noise-free face
        band = sigma + 1e-9 * half.max(axis=1)
        starts, zg, zmean, dz, lo, hi, cells, cz, uv, pools_i, pools_r, npool, overflow = grouped(
            pc, zc, tz, lab32, plate, counts, ref, c, sz, normal, axes, half, bool(minimum_zone), band, _POOL_CAP
        )
        flat = np.where(np.isnan(normal[:, 0]), np.nan, hi - lo)
        mean, std, med, mad, mn, mx = order_stats(zg, starts, zmean, dz, plate)
        del zg
        n = counts
        cols.update(mean_mm=mean, std_mm=std, median_mm=med, mad_mm=mad, min_mm=mn, max_mm=mx, flatness_mm=flat)
        status = np.where(n == 0, "empty", np.where((n < int(min_points)) | collinear, "too_few", "ok")).astype(object)
        if minimum_zone:
            todo = [f for f in np.flatnonzero(status == "ok") if not _flat_to_precision(flat[f], half[f], centre[f])]
            for f in np.flatnonzero(status == "ok"):
                cols["flatness_minzone_mm"][f] = flat[f]
                certificates[int(f)] = _certificate(None, flat[f])
            pools = _candidate_pools(todo, ref + c, axes, half, cells, cz, uv, pools_i, pools_r, npool, overflow, band)
            zones = minimum_zone_labelled(pc, lab32, todo, normal, centre, flat, half, axes, initial=cells, pools=pools)
            for f, z in zones.items():
                cols["flatness_minzone_mm"][f] = z.width_mm
                certificates[f] = _certificate(z, flat[f])
    else:
        order, starts = sorted_groups(lab, nf)
        n = np.diff(starts).astype(np.int64)
        status = np.where(n == 0, "empty", np.where(n < int(min_points), "too_few", "ok")).astype(object)
        for f in range(nf):
            if n[f] == 0:
                continue
            idx = order[starts[f] : starts[f + 1]]
            z = zb[idx].astype(np.float64) - plate
            mu = z.mean()
            mu = mu + (z - mu).mean()  # two-pass mean
            cols["mean_mm"][f] = mu
            med = float(np.median(z))
            cols["median_mm"][f] = med
            cols["min_mm"][f] = float(z.min())
            cols["max_mm"][f] = float(z.max())
            if n[f] >= 2:
                cols["std_mm"][f] = float(np.sqrt(np.sum((z - mu) ** 2) / (n[f] - 1)))  # seed 001 eq. (3.14)
                cols["mad_mm"][f] = float(np.median(np.abs(z - med)))
            if n[f] >= int(min_points):
                pts = p[idx].astype(np.float64)
                try:
                    cols["flatness_mm"][f] = flatness(pts, "lsq")
                    if minimum_zone:
                        z = certified_minimum_zone(pts)
                        cols["flatness_minzone_mm"][f] = min(z.width_mm, cols["flatness_mm"][f])
                        certificates[f] = _certificate(z, cols["flatness_mm"][f])
                except PlaneFitError:
                    status[f] = "too_few"  # collinear points: no plane, flagged like too few
    truth_mm = faces["height_mm"].to_numpy(dtype=np.float64)
    cols["truth_mm"] = truth_mm
    cols["error_mm"] = cols["mean_mm"] - truth_mm
    ref = _reference_index(faces, status, reference_face)
    if ref is not None:
        cols["relative_mm"] = cols["mean_mm"] - cols["mean_mm"][ref]
        cols["relative_truth_mm"] = truth_mm - truth_mm[ref]
        cols["relative_error_mm"] = cols["relative_mm"] - cols["relative_truth_mm"]
    out = pd.DataFrame({"face": faces["face"].to_numpy(), "alias": faces["alias"].to_numpy(), "n": n})
    for k in FACE_COLUMNS[3:-1]:
        out[k] = cols[k]
    out["status"] = [str(v) for v in status]
    out.attrs["reference_face"] = None if ref is None else str(faces["face"].iloc[ref])
    # the minimum-zone certificate per face id (metrology.minzone): certified, bound, rounds
    out.attrs["minimum_zone"] = {str(faces["face"].iloc[f]): c for f, c in sorted(certificates.items())}
    return out[FACE_COLUMNS]


#: Points kept per cell and side of the minimum zone's pools (minzone.CandidatePools); a cell
#: whose pool outgrows it sends its face to full passes (~50 enter a cell of ~1300 points at σ,
#: ~20 stay).
_POOL_CAP = 128


def _candidate_pools(todo, origin, axes, half, cells, cz, uv, pools_i, pools_r, npool, overflow, band):
    """The grouped pass's pools as :class:`metrology.minzone.CandidatePools` (faces ``todo``)."""
    nf, ncol = cells.shape
    ncell = int(round(np.sqrt((ncol - 2) // 2)))
    top, bot = cz[:, 0 : 2 * ncell * ncell : 2], cz[:, 1 : 2 * ncell * ncell : 2]
    empty = cells[:, 0 : 2 * ncell * ncell : 2] < 0
    cell_hi, cell_lo = np.where(empty, np.nan, top), np.where(empty, np.nan, bot)
    # cell boxes: the grid lines u = half (2 j / ncell - 1), widened far above the rounding of the
    # cell index; the outer cells reach the face's extreme coordinates
    j = np.arange(ncell)
    box_u = np.empty((nf, ncell, 2))
    box_v = np.empty((nf, ncell, 2))
    for box, h, ext in ((box_u, half[:, 0], uv[:, 0:2]), (box_v, half[:, 1], uv[:, 2:4])):
        box[:, :, 0] = h[:, None] * (2.0 * j / ncell - 1.0) - 1e-9 * h[:, None]
        box[:, :, 1] = h[:, None] * (2.0 * (j + 1) / ncell - 1.0) + 1e-9 * h[:, None]
        box[:, 0, 0] = np.minimum(box[:, 0, 0], ext[:, 0])
        box[:, -1, 1] = np.maximum(box[:, -1, 1], ext[:, 1])
    # cell k = cu * ncell + cv
    cell_u = np.repeat(box_u, ncell, axis=1)
    cell_v = np.tile(box_v, (1, ncell, 1))
    indices = {}
    keep = np.arange(pools_i.shape[2])[None, :] < npool[:, :, None]  # (nf, sides, cap)
    for f in todo:
        kf = keep[f]
        thr = np.where(np.arange(kf.shape[0]) % 2 == 0, cz[f, : kf.shape[0]] - band[f], cz[f, : kf.shape[0]] + band[f])
        r = pools_r[f]
        side_top = (np.arange(kf.shape[0]) % 2 == 0)[:, None]
        near = kf & np.where(side_top, r >= thr[:, None], r <= thr[:, None])
        ext = cells[f][cells[f] >= 0]
        indices[int(f)] = np.unique(np.concatenate([pools_i[f][near], ext]))
    return CandidatePools(
        indices=indices,
        origin=origin,
        axes=axes,
        cell_hi_mm=cell_hi,
        cell_lo_mm=cell_lo,
        cell_u_mm=cell_u,
        cell_v_mm=cell_v,
        band_mm=band,
        usable=~overflow,
    )


def _flat_to_precision(lsq_mm: float, half_mm: np.ndarray, centre: np.ndarray) -> bool:
    """A face flat to working precision: the LP would only chase rounding noise."""
    return bool(lsq_mm <= 1e-12 * max(2.0 * float(np.max(half_mm)), float(np.abs(centre).max())))


def _certificate(zone, lsq_mm: float) -> dict:
    """The certificate of one face's minimum zone as plain data (``zone`` None: flat to precision)."""
    if zone is None:
        return {"certified": True, "lower_bound_mm": 0.0, "width_mm": float(lsq_mm), "rounds": 0}
    return {
        "certified": bool(zone.certified),
        "lower_bound_mm": float(zone.lower_bound_mm),
        "width_mm": float(min(zone.width_mm, lsq_mm)),
        "rounds": int(zone.rounds),
    }


def _face_kernel():
    """Lazily compiled numba kernels of the per-face statistics (None without numba).

    Returns ``(moments, planes, grouped, order_stats)``: pass 1 (counts, a reference point per
    face, first and second moments about it; the labelling pass usually supplies them), the
    per-face TLS planes from those moments, one grouped pass (heights scattered per face, the
    second pass of the mean, residual range to the plane, the minimum zone's first candidates)
    and the per-face order statistics on the grouped heights.
    """
    if _KERNEL:
        return _KERNEL[0]
    try:
        from . import _face_kernels as k
    except ImportError:  # pragma: no cover - numba is optional
        _KERNEL.append(None)
        return None
    _KERNEL.append((k.moments_pass, k.planes_from_moments, k.grouped_pass, k.order_stats))
    return _KERNEL[0]


def _reference_index(faces: pd.DataFrame, status: np.ndarray, reference_face: str | None) -> int | None:
    ids = faces["face"].astype(str).tolist()
    aliases = faces["alias"].astype(str).tolist()
    if reference_face is not None:
        key = str(reference_face)
        if key in ids:
            k = ids.index(key)
        elif key and key in aliases:
            k = aliases.index(key)
        else:
            raise StatsError(f"reference_face: {reference_face!r} is neither a face id nor an alias of this board")
        if status[k] != "ok":
            raise StatsError(f"reference_face: face {ids[k]} has status {status[k]!r}; choose a face in view")
        return k
    ok = np.flatnonzero(status == "ok")
    if ok.size == 0:
        return None
    h = faces["height_mm"].to_numpy(dtype=np.float64)[ok]
    return int(ok[int(np.argmin(h))])


#: Columns of :func:`aggregate` (after the grouping columns), the per-face tables of seed 001 §4.
AGGREGATE_COLUMNS = [
    "alias",
    "n_acquisitions",
    "truth_mm",
    "mean_mm",
    "error_mm",
    "relative_truth_mm",
    "relative_mm",
    "relative_error_mm",
    "repeatability_mm",
    "range_mm",
    "std_mm",
    "std_min_mm",
    "std_max_mm",
    "n_points",
]
#: Grouping columns used by :func:`aggregate` when present (then ``face``).
AGGREGATE_GROUPS = ("distance_mm", "method")


def aggregate(faces_df: pd.DataFrame, by: tuple[str, ...] | list[str] | None = None) -> pd.DataFrame:
    """Aggregate per-face statistics over acquisitions (the thesis' per-face tables, seed 001 §4).

    Parameters
    ----------
    faces_df : pandas.DataFrame
        Rows of :func:`face_statistics` stacked with an ``acquisition`` column (and optionally
        ``distance_mm``, ``method`` or other grouping columns). Rows whose ``status`` is not
        ``"ok"`` are left out (a group with no such row has no output row).
    by : sequence of str, optional
        Grouping columns; default those of ``distance_mm, method`` present, plus ``face``.

    Returns
    -------
    pandas.DataFrame
        One row per group, sorted by the grouping columns (NaN keys kept), with the grouping
        columns and :data:`AGGREGATE_COLUMNS`: ``alias``; ``n_acquisitions`` (distinct
        acquisitions); ``truth_mm`` (CAD height); ``mean_mm`` (mean of the per-acquisition
        means); ``error_mm = mean_mm - truth_mm``; ``relative_truth_mm, relative_mm,
        relative_error_mm`` (the same for heights relative to the reference face; NaN when the
        table has no relative columns); ``repeatability_mm`` (std, ddof = 1, of the means; NaN
        for a single acquisition, flagged by ``n_acquisitions`` = 1); ``range_mm`` (max - min of
        the means); ``std_mm`` (mean within-face std) with ``std_min_mm, std_max_mm``;
        ``n_points`` (mean points per acquisition; NaN without an ``n`` column). These are the
        columns and values of the report's per-face table.

    Raises
    ------
    StatsError
        No ``acquisition`` column, or one of ``face, mean_mm, std_mm, truth_mm`` missing.
    """
    if "acquisition" not in faces_df.columns:
        raise StatsError("faces_df: needs an 'acquisition' column (one value per acquisition)")
    missing = sorted({"face", "mean_mm", "std_mm", "truth_mm"} - set(faces_df.columns))
    if missing:
        raise StatsError(f"faces_df: missing column(s) {missing}")
    keys = [c for c in AGGREGATE_GROUPS if c in faces_df.columns] + ["face"] if by is None else list(by)
    df = faces_df
    if "status" in df:
        df = df[df["status"].astype(str) == "ok"]
    has_rel = {"relative_mm", "relative_truth_mm"} <= set(df.columns)
    if not len(df):
        return pd.DataFrame(columns=keys + AGGREGATE_COLUMNS)
    # each group's rows by position, in the table's order (what iterating the groupby gives),
    # with the columns converted once: the per-group DataFrame and Series of that iteration cost
    # 2.4 ms a group (1.2 s for the demo's 490), the same numpy reductions on slices far less
    codes = df.groupby(keys, sort=True, dropna=False).ngroup().to_numpy()
    order = np.argsort(codes, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(codes[order]) != 0])
    groups = np.split(order, starts[1:])
    key_rows = df[keys].iloc[order[starts]].itertuples(index=False, name=None)
    cols = {
        "mean": df["mean_mm"].to_numpy(dtype=float),
        "truth": df["truth_mm"].astype(float).to_numpy(),
        "std": df["std_mm"].to_numpy(dtype=float),
        "acq": pd.factorize(df["acquisition"])[0],  # -1 for a missing label (nunique skips it)
        "alias": df["alias"].to_numpy() if "alias" in df else None,
        "n": df["n"].to_numpy(dtype=float) if "n" in df else None,
    }
    if has_rel:
        cols["rel_truth"] = df["relative_truth_mm"].astype(float).to_numpy()
        cols["rel"] = df["relative_mm"].to_numpy(dtype=float)
    rows = [_aggregate_group(dict(zip(keys, key)), cols, idx, has_rel) for key, idx in zip(key_rows, groups)]
    return pd.DataFrame(rows)


def _aggregate_group(row: dict, cols: dict, idx: np.ndarray, has_rel: bool) -> dict:
    """One row of :func:`aggregate` from the rows ``idx`` (positions, table order) of one group."""
    means = cols["mean"][idx]
    truth = float(cols["truth"][idx[0]])
    row["alias"] = str(cols["alias"][idx[0]]) if cols["alias"] is not None else ""
    acq = cols["acq"][idx]
    row["n_acquisitions"] = int(np.unique(acq[acq >= 0]).size)
    row["truth_mm"] = truth
    row["mean_mm"] = float(np.mean(means))
    row["error_mm"] = row["mean_mm"] - truth
    if has_rel:
        rt = float(cols["rel_truth"][idx[0]])
        rm = float(np.mean(cols["rel"][idx]))
        row.update(relative_truth_mm=rt, relative_mm=rm, relative_error_mm=rm - rt)
    else:
        row.update(relative_truth_mm=np.nan, relative_mm=np.nan, relative_error_mm=np.nan)
    row["repeatability_mm"] = float(np.std(means, ddof=1)) if len(means) > 1 else np.nan
    row["range_mm"] = float(np.ptp(means))
    stds = cols["std"][idx]
    row["std_mm"] = float(np.mean(stds))
    row["std_min_mm"] = float(np.min(stds))
    row["std_max_mm"] = float(np.max(stds))
    row["n_points"] = float(np.mean(cols["n"][idx])) if cols["n"] is not None else np.nan
    return row
