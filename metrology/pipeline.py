"""End-to-end assessment of one acquisition: fit → align → segment → statistics (seed 001 §3.4).

Methods of :func:`assess` (how the board plane — and so the rotation — is found):

``"cad"``
    Full registration to the CAD truth (:func:`metrology.align.register_to_cad`): Open3D
    point-to-plane ICP from the automatic initial pose, then a point-to-plane polish against
    the face planes. The z datum is the best fit of the whole board (not the plate alone).
``"tls"``
    One common normal for all faces and the plate top by parallel-plane orthogonal least
    squares over every segmented point, one plane per CAD height level (the faces of equal
    height share a plane, the plate top is one). Centring face by face instead would shorten
    the lever arm to one face and let along-ray camera noise bias the normal
    (≈ σ² sin(ray, normal) / in-plane variance, ~1 mrad for σ = 1 mm on a 28 mm face).
``"three_point"``
    The thesis' algorithm 1 as the thesis did it: the plane through three *single* measured points
    of the base plate (seed 001 eq. (3.2)), picked by the reproducible rule of
    :func:`metrology.pick.pick_plate_points` (three inset corners of the visible plate, seeded
    click jitter, ``pick_seed``). Each picked point carries its full measurement noise, which is
    what makes algorithm 1 worse than algorithm 2 in the thesis.
    Over a run the thesis picked once, on the first acquisition, and applied that plane to every
    acquisition: given ``plate_pick`` (a stored :class:`metrology.pick.PlatePick`), the tilt comes
    from the stored points' plane and nothing is picked; :func:`metrology.assess_files` does that
    per run.
``"three_point_each"``
    The per-acquisition variant of ``three_point``: three points picked anew in every acquisition
    (same seeded aim points). Its tilt error changes from shot to shot, which widens the range of
    the face means across a run; on a single acquisition it equals ``three_point``.
``"three_face_means"``
    Algorithm 1 with face means instead of single points: the plane through the means of the three
    faces of equal CAD height that span the largest triangle (eq. (3.2)). Not the thesis' method:
    averaging removes most of the point noise from the plane.
``"height_lsq"``
    The thesis' algorithm 2: ``z = a0 + a1 x + a2 y`` over the means of the faces of one CAD
    height (the group with the most faces in view; ≥ 4 as in the thesis, or 3 non-collinear),
    eq. (3.3)–(3.5). The regression runs in the coarse board frame, where the plane is near
    horizontal (in the camera frame it is equivalent when the board faces the camera).

For the non-``cad`` methods the in-plane angle and the translation come from the face centres
(:func:`metrology.align.refine_in_plane`) and the z datum from the plate top when at least
``max(30, 0.2 %)`` plate points are in view (``diagnostics["z_datum"] = "plate"``), else from
the mean offset of the faces to their CAD heights (``"faces_best_fit"``, which by construction
hides a common height bias).

Speed: the plane, the pose and the segmentation parameters are found on a subsample of
``max_fit_points`` points (the coarse pose search on a stratified ``pose_points`` subsample, 20 000); the full cloud is then transformed
and labelled once (numba, one fused pass) and the
statistics are computed per face from one stable counting sort.

Differences from CloudCompare/PolyWorks practice: a CloudCompare user would best-fit the cloud
to the CAD (our ``"cad"``), then segment faces by hand and read "mean distance / std" per face
from the cloud-to-mesh distance; here the faces are segmented automatically, heights are
reported above the plate top (a datum, as a CMM report would), the thesis' two algorithms are
kept as methods, and every face reports how many points it used and a status.
"""

from __future__ import annotations

import functools
import itertools
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .align import (
    AlignmentError,
    Registration,
    apply_transform,
    coarse_pose,
    elementary_rotation,
    refine_in_plane,
    register_to_cad,
    rigid_transform,
    rotation_to_z,
    stratified_subsample,
    subsample,
)
from .faces import (
    DEFAULT_HEIGHT_GATE_MM,
    PLATE,
    FaceGrid,
    default_margin_mm,
    face_grid,
    fused_footprint_kernel,
    point_spacing_mm,
    segment_faces,
)
from .pick import PlatePick, PlatePickError, pick_plate_points
from .planes import PlaneFitError, fit_plane
from .stats import face_statistics
from .truth import BoardTruth

__all__ = [
    "ASSESS_METHODS",
    "Assessment",
    "AssessmentError",
    "PoseWarning",
    "assess",
    "initial_pose",
    "possible_methods",
    "check_cloud",
    "label_cloud",
]

ASSESS_METHODS = ("cad", "tls", "three_point", "height_lsq", "three_face_means", "three_point_each")


class AssessmentError(ValueError):
    """The assessment cannot be done as asked (method impossible for the view, bad input)."""


class PoseWarning(UserWarning):
    """The found pose puts few points on the board: the result is probably wrong."""


@dataclass(frozen=True)
class Assessment:
    """Result of :func:`assess`.

    Attributes
    ----------
    faces : pandas.DataFrame
        One row per CAD face, columns :data:`metrology.stats.FACE_COLUMNS` (heights above the
        plate top in the board frame, mm).
    board_from_camera : ndarray (4, 4)
    method : str
    n_points : int
        Finite input points used.
    n_unassigned : int
        Points on no face and not on the plate (walls, gaps, edges, outliers, background).
    n_plate : int
        Points on the plate top.
    diagnostics : dict
        Parameters used and intermediate figures (spacing, margin, gate, z datum, normal,
        elementary angles, ICP fitness/RMSE for ``cad``, timings, dropped non-finite rows, ...).
    possible_methods : dict
        ``{method: reason}`` with an empty reason when the method is possible for this view.
    registration : Registration or None
        For ``cad``.
    labels : ndarray (n_points,) int32 or None
        Face index of every finite input point in input order (NaN/inf rows dropped), the
        plate ``-2`` and ``-1`` for neither: the segmentation the statistics were computed
        from, kept for the uncertainty budget (:func:`metrology.acquisition_budget`) so it does
        not segment the cloud again.
    """

    faces: pd.DataFrame
    board_from_camera: np.ndarray
    method: str
    n_points: int
    n_unassigned: int
    n_plate: int
    diagnostics: dict = field(default_factory=dict)
    possible_methods: dict = field(default_factory=dict)
    registration: Registration | None = None
    labels: np.ndarray | None = field(default=None, repr=False)


def check_cloud(points_mm) -> tuple[np.ndarray, int]:
    """Validate a cloud (N, 3); drop rows with NaN/inf. Returns (points, n_dropped).

    float32 and float64 input are kept as they are (no full-size float64 copy: every
    computation casts to float64 per chunk); other numeric types become float64.
    """
    p = np.asarray(points_mm)
    if p.ndim != 2 or p.shape[1] != 3:
        raise AssessmentError(f"points_mm: expected an array of shape (N, 3), got shape {p.shape}")
    if not np.issubdtype(p.dtype, np.number) or np.iscomplexobj(p):
        raise AssessmentError(f"points_mm: expected real numbers, got dtype {p.dtype}")
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(np.float64)
    n_bad = _count_nonfinite_rows(p)
    if n_bad:
        finite = np.isfinite(p).all(axis=1)
        n_bad = int(p.shape[0] - np.count_nonzero(finite))
        if n_bad:
            p = p[finite]
    if p.shape[0] < 10:
        raise AssessmentError(f"points_mm: need at least 10 finite points, got {p.shape[0]}")
    return p, n_bad


_CHUNK = 1 << 20


def _count_nonfinite_rows(p: np.ndarray) -> int:
    """Rows with a NaN or inf: one compiled pass when numba is there, else a numpy screen."""
    if p.flags.c_contiguous:
        try:
            from ._face_kernels import count_nonfinite_rows
        except ImportError:  # pragma: no cover - numba is optional
            pass
        else:
            return int(count_nonfinite_rows(p))
    # a row sum is finite iff every entry is (barring overflow, which only over-counts: the
    # caller re-checks exactly)
    with np.errstate(over="ignore", invalid="ignore"):
        return int(p.shape[0] - np.count_nonzero(np.isfinite(p[:, 0] + p[:, 1] + p[:, 2])))


def _gate_centres(s: np.ndarray, t: np.ndarray, truth: BoardTruth, grid, margin: float, gate):
    """Per-face gate centres (measured medians on the fit subsample) and a gate width.

    Returns (centres (F,), plate_centre, gate_mm, robust_sigma_mm).
    """
    b = apply_transform(t, s)
    wide = max(DEFAULT_HEIGHT_GATE_MM, 2.0 * float(gate)) if gate is not None else 2.0 * DEFAULT_HEIGHT_GATE_MM
    lab = _footprint_labels(b, truth, grid, margin, wide)
    centres = grid.face_z_mm.ravel().copy()
    dev = []
    order = np.argsort(lab, kind="stable")
    bounds = np.searchsorted(lab[order], np.arange(-2, grid.n_faces + 1))
    plate_centre = grid.plate_top_z_mm
    for f in range(-2, grid.n_faces):
        if f == -1:
            continue
        idx = order[bounds[f + 2] : bounds[f + 3]]
        if idx.size < 10:
            continue
        z = b[idx, 2]
        med = float(np.median(z))
        dev.append(np.abs(z - med))
        if f == PLATE:
            plate_centre = med
        else:
            centres[f] = med
    sigma = 1.4826 * float(np.median(np.concatenate(dev))) if dev else 0.0
    gate_mm = float(gate) if gate is not None else max(DEFAULT_HEIGHT_GATE_MM, 5.0 * sigma)
    return centres, plate_centre, gate_mm, sigma


def label_cloud(
    p,
    t,
    truth: BoardTruth,
    grid,
    selection,
    margin,
    gate,
    radius,
    use_numba=True,
    centres=None,
    plate_centre=None,
    *,
    _board_z: bool = True,
):
    """Transform the full cloud into the board frame and label its points by face.

    One fused numba pass, or numpy chunk by chunk (``use_numba=False``); both give the same labels.

    Parameters
    ----------
    p : ndarray, shape (N, 3)
        Camera-frame points, mm.
    t : ndarray, shape (4, 4)
        ``board_from_camera``.
    truth : BoardTruth
    grid : FaceGrid
        :func:`metrology.faces.face_grid` of ``truth``.
    selection : {"footprint", "radius"}
        Face membership by block footprint (with ``margin`` mm and height ``gate`` mm) or by a
        disc of ``radius`` mm around each face centre.
    margin, gate, radius : float or None
        As the ``margin_mm``, ``height_gate_mm`` and ``radius_mm`` of :func:`assess`.
    use_numba : bool, default True
        Use the compiled kernel when numba is available.
    centres, plate_centre : ndarray, optional
        Height-gate centres per face and for the plate (default: the CAD heights).

    Returns
    -------
    labels : ndarray, shape (N,), int32
        Face index per point (order of ``truth.faces``), negative for none.
    z_board : ndarray, shape (N,), float64
        Board-frame z of every point, mm (shape (0,) when the compiled pass ran with
        ``_board_z=False``: :func:`assess` lets the statistics recompute it, same bits).
    info : dict
        Segmentation diagnostics.
    """
    _fused = fused_footprint_kernel() if use_numba else None
    n = p.shape[0]
    labels = np.empty(n, dtype=np.int32)
    fused = selection == "footprint" and _fused is not None
    z = np.empty(n if (_board_z or not fused) else 0, dtype=np.float64)
    if fused:
        g = DEFAULT_HEIGHT_GATE_MM if gate is None else float(gate)
        if not np.isfinite(g) or g <= 0:
            raise AssessmentError(f"height_gate_mm: expected a finite number > 0, got {gate!r}")
        segment_faces(p[:2].astype(np.float64), truth, margin_mm=margin, height_gate_mm=g, grid=grid)  # validates
        nf = grid.n_faces
        # counts, reference point, first moments, board-z sum, second moments (faces.py)
        pass1 = (np.zeros(nf, dtype=np.int64), np.zeros((nf, 3)), np.zeros((nf, 3)), np.zeros(nf), np.zeros((nf, 6)))
        plate_sz = np.zeros(1)
        n_plate = _fused(
            np.ascontiguousarray(p),
            np.ascontiguousarray(t, dtype=np.float64),
            grid.x0_mm,
            grid.y0_mm,
            grid.pitch_x_mm,
            grid.pitch_y_mm,
            grid.block_mm,
            grid.n_rows,
            grid.n_cols,
            np.ascontiguousarray(grid.face_z_mm.ravel() if centres is None else centres, dtype=np.float64),
            grid.plate_top_z_mm if plate_centre is None else float(plate_centre),
            grid.plate_x_mm,
            grid.plate_y_mm,
            float(margin),
            g,
            labels,
            z,
            *pass1,
            plate_sz,
        )
        return (
            labels,
            z,
            {
                "height_gate_mm": g,
                "radius_mm": float("nan"),
                "n_plate": int(n_plate),
                "pass1": pass1,
                "plate_sum_z": float(plate_sz[0]),
            },
        )
    info = {}
    for a in range(0, n, _CHUNK):
        bf = apply_transform(t, p[a : a + _CHUNK])
        seg = segment_faces(
            bf,
            truth,
            selection=selection,
            margin_mm=margin,
            height_gate_mm=gate,
            radius_mm=radius,
            grid=grid,
            gate_centres_mm=centres,
            plate_centre_mm=plate_centre,
        )
        labels[a : a + _CHUNK] = seg.labels
        z[a : a + _CHUNK] = bf[:, 2]
        info = {"height_gate_mm": seg.height_gate_mm, "radius_mm": seg.radius_mm}
    return labels, z, info


def _footprint_labels(b: np.ndarray, truth: BoardTruth, grid: FaceGrid, margin_mm: float, gate_mm) -> np.ndarray:
    """:func:`metrology.faces.segment_faces` labels (footprint, CAD gate centres) of board-frame
    points: the compiled labelling pass with the identity transform (1·x + 0·y + 0·z + 0 is x
    exactly), which gives segment_faces' labels; numpy's segment_faces without numba."""
    if fused_footprint_kernel() is None:  # pragma: no cover - numba is optional
        return segment_faces(b, truth, margin_mm=margin_mm, height_gate_mm=gate_mm, grid=grid).labels
    labels, _, _ = label_cloud(b, np.eye(4), truth, grid, "footprint", margin_mm, gate_mm, None)
    return labels


def _face_means(b: np.ndarray, labels: np.ndarray, nf: int, min_points: int = 3):
    sel = labels >= 0
    lab = labels[sel]
    cnt = np.bincount(lab, minlength=nf)
    sums = np.stack([np.bincount(lab, weights=b[sel, j], minlength=nf) for j in range(3)], axis=1)
    ok = cnt >= min_points
    means = np.full((nf, 3), np.nan)
    means[ok] = sums[ok] / cnt[ok, None]
    return means, cnt, ok


def _height_groups(truth: BoardTruth, ok: np.ndarray) -> dict[float, np.ndarray]:
    h = truth.faces["height_mm"].to_numpy(dtype=np.float64)
    groups: dict[float, list[int]] = {}
    for f in np.flatnonzero(ok):
        groups.setdefault(round(float(h[f]), 9), []).append(int(f))
    return {k: np.asarray(v) for k, v in groups.items()}


@functools.lru_cache(maxsize=16)
def _triples(k: int) -> np.ndarray:
    """Every 3-subset of range(k), (C(k, 3), 3), in itertools.combinations order (read-only: cached)."""
    out = np.array(list(itertools.combinations(range(k), 3)), dtype=np.int64).reshape(-1, 3)
    out.flags.writeable = False
    return out


def _best_triangle(xy: np.ndarray, faces: np.ndarray) -> tuple[tuple[int, int, int] | None, float]:
    """The three faces of ``faces`` whose centres span the largest triangle, and its area (mm²).

    All triangles at once: the area is half the z of (b - a) x (c - a), which is what the norm
    of numpy's cross product of the two in-plane vectors gives (sqrt of a square is exact); the
    first of equal areas wins, as a loop keeping only larger ones would. None, 0 when no triangle
    has a positive area.
    """
    if faces.size > 14:  # keep the search small: hull-extreme candidates only
        c = xy[faces].mean(axis=0)
        d = np.linalg.norm(xy[faces] - c, axis=1)
        faces = faces[np.argsort(-d)[:14]]
    tri = faces[_triples(faces.size)]
    if not tri.shape[0]:
        return None, 0.0
    a, b, c = xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]]
    u, v = b - a, c - a
    area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    k = int(np.argmax(area))
    if not area[k] > 0.0:
        return None, 0.0
    return (int(tri[k, 0]), int(tri[k, 1]), int(tri[k, 2])), float(area[k])


def possible_methods(counts: np.ndarray, truth: BoardTruth, *, min_points: int = 3) -> dict[str, str]:
    """Which assessment methods the view allows: ``{method: ""}`` if possible, else the reason.

    ``height_lsq`` needs ≥ 4 faces of one CAD height in view (the thesis' requirement) or 3
    whose centres are not collinear; ``three_point`` 3 non-collinear equal-height faces; ``tls``
    one face; ``cad`` 3 faces with at least 2 distinct heights (otherwise the height map has no
    structure to register on).

    Parameters
    ----------
    counts : ndarray of int, shape (F,)
        Points per face, in the order of ``truth.faces``.
    truth : BoardTruth
        The board's CAD truth.
    min_points : int, default 3
        Points a face needs to count as in view.
    """
    ok = np.asarray(counts) >= min_points
    xy = np.column_stack([truth.faces["centroid_x_mm"], truth.faces["centroid_y_mm"]])
    groups = _height_groups(truth, ok)
    out: dict[str, str] = {}
    n_ok = int(ok.sum())
    heights = {k for k in groups}
    out["cad"] = (
        ""
        if n_ok >= 3 and len(heights) >= 2
        else (f"needs >= 3 faces in view with >= 2 distinct heights (has {n_ok} faces, {len(heights)} heights)")
    )
    out["tls"] = "" if n_ok >= 1 else "needs at least one face in view"
    tri_area = max((_best_triangle(xy, g)[1] for g in groups.values() if g.size >= 3), default=0.0)
    block = float(truth.spec.block_size_mm)
    noncollinear = tri_area > 0.05 * block * block
    out["three_face_means"] = "" if noncollinear else "needs 3 faces of equal height whose centres are not collinear"
    out["three_point"] = "" if n_ok >= 1 else "needs the plate and at least one face in view"
    out["three_point_each"] = out["three_point"]
    big = max((g.size for g in groups.values()), default=0)
    out["height_lsq"] = (
        ""
        if (big >= 4 or noncollinear)
        else (f"needs >= 4 faces of equal height in view (or 3 non-collinear); the largest group has {big}")
    )
    return out


def _method_normal(
    method: str, b: np.ndarray, labels: np.ndarray, truth: BoardTruth, diag: dict, board_from_camera: np.ndarray
) -> np.ndarray:
    nf = len(truth.faces)
    if method == "tls":
        sel = (labels >= 0) | (labels == PLATE)
        if np.count_nonzero(sel) < 3:
            raise AssessmentError("method 'tls': fewer than 3 points on faces or plate")
        # one plane per CAD height level (faces of equal height share it; the plate is one):
        # levels spread over the board give a long lever arm, which keeps the TLS normal free of
        # the bias that along-ray camera noise gives a fit centred face by face
        h = truth.faces["height_mm"].to_numpy(dtype=np.float64)
        _, level_of_face = np.unique(np.round(h, 9), return_inverse=True)
        lab = labels[sel]
        groups = np.where(lab >= 0, level_of_face[np.maximum(lab, 0)], -1)
        pl = fit_plane(b[sel], "tls", orient="+z", groups=groups)
        diag["plane_rms_mm"] = pl.rms_mm
        diag["plane_condition_number"] = pl.condition_number
        return pl.normal
    if method in ("three_point", "three_point_each"):
        return _three_plate_points_normal(b, labels, truth, diag, board_from_camera)
    means, cnt, ok = _face_means(b, labels, nf)
    groups = _height_groups(truth, ok)
    xy = np.column_stack([truth.faces["centroid_x_mm"], truth.faces["centroid_y_mm"]])
    if method == "three_face_means":
        best = (None, 0.0, None)
        for h, g in groups.items():
            if g.size < 3:
                continue
            tri, area = _best_triangle(xy, g)
            if area > best[1]:
                best = (tri, area, h)
        tri, area, h = best
        if tri is None or area <= 0.05 * float(truth.spec.block_size_mm) ** 2:
            raise AssessmentError(
                "method 'three_face_means': needs 3 faces of equal CAD height in view whose centres are not "
                f"collinear; possible methods: {_possible_list(cnt, truth)}"
            )
        pl = fit_plane(means[list(tri)], "three_point", orient="+z")
        diag["plane_faces"] = [str(truth.faces["face"].iloc[t]) for t in tri]
        diag["plane_height_mm"] = h
        diag["plane_condition_number"] = pl.condition_number
        return pl.normal
    # height_lsq
    cands = [(g.size, _best_triangle(xy, g)[1], h, g) for h, g in groups.items() if g.size >= 3]
    cands = [c for c in cands if c[0] >= 4 or c[1] > 0.05 * float(truth.spec.block_size_mm) ** 2]
    if not cands:
        raise AssessmentError(
            "method 'height_lsq': needs >= 4 faces of equal CAD height in view (or 3 non-collinear); "
            f"possible methods: {_possible_list(cnt, truth)}"
        )
    size, area, h, g = max(cands, key=lambda c: (c[0], c[1]))
    try:
        pl = fit_plane(means[g], "height_lsq", orient="+z")
    except PlaneFitError as exc:
        raise AssessmentError(f"method 'height_lsq': {exc}") from None
    diag["plane_faces"] = [str(truth.faces["face"].iloc[t]) for t in g]
    diag["plane_height_mm"] = h
    diag["plane_condition_number"] = pl.condition_number
    return pl.normal


#: Edge margin of the plate points the three-point pick chooses from when the segmentation's own
#: margin leaves fewer than three (the floor of :func:`metrology.faces.default_margin_mm`), mm.
PICK_MARGIN_MM = 0.5


def _three_plate_points_normal(
    b: np.ndarray, labels: np.ndarray, truth: BoardTruth, diag: dict, board_from_camera: np.ndarray
) -> np.ndarray:
    """Algorithm 1 (seed 001 eq. 3.2): the plane through three single plate points picked by rule,
    or through the run's stored pick (``diag["_plate_pick"]``, a :class:`PlatePick`) when given."""
    r = board_from_camera[:3, :3]
    stored = diag.get("_plate_pick")
    if stored is not None:
        n_board = r @ stored.normal_camera
        diag["plane_pick"] = f"run (from {stored.source or 'a stored pick'})"
        diag["plane_points_camera_mm"] = stored.points_camera_mm.tolist()
        return -n_board if n_board[2] < 0 else n_board
    plate = np.flatnonzero(labels == PLATE)
    if plate.size < 3:
        # at a coarse point spacing the edge margin (3 spacings) can cover the plate's narrow border and
        # gaps entirely; a person still sees the plate there and clicks on it: retry at the margin floor
        labels = segment_faces(b, truth, margin_mm=PICK_MARGIN_MM).labels
        plate = np.flatnonzero(labels == PLATE)
        diag["plane_pick_margin_mm"] = PICK_MARGIN_MM
    if plate.size < 3:
        raise AssessmentError(
            f"method 'three_point': needs >= 3 points on the base plate in view, got {plate.size} (at a coarse "
            "point spacing the segmentation margin can cover the plate's border and gaps); use three_face_means "
            "or height_lsq"
        )
    try:
        idx = plate[pick_plate_points(b[plate, :2], seed=int(diag.get("pick_seed", 0)))]
        pl = fit_plane(b[idx], "three_point", orient="+z")
    except (PlatePickError, PlaneFitError) as exc:
        raise AssessmentError(f"method 'three_point': {exc}") from None
    diag["plane_points_board_mm"] = b[idx].tolist()
    # camera frame = the inverse rigid motion of the board frame the points were picked in
    diag["plane_points_camera_mm"] = ((b[idx] - board_from_camera[:3, 3]) @ r).tolist()
    diag["plane_pick"] = "acquisition"
    diag["plane_condition_number"] = pl.condition_number
    return pl.normal


def _possible_list(cnt, truth: BoardTruth) -> list[str]:
    return [m for m, why in possible_methods(cnt, truth).items() if not why]


def _plane_method_pose(
    method: str,
    t: np.ndarray,
    s: np.ndarray,
    truth: BoardTruth,
    grid: FaceGrid,
    margin_mm: float,
    height_gate_mm: float | None,
    spacing_mm: float,
    diag: dict,
) -> np.ndarray:
    """The thesis' algorithms (and ``tls``): tilt from the method's board normal, in-plane pose,
    height datum from the plate (or the faces); two rounds, as the segmentation improves with the pose.

    ``t`` is the initial ``board_from_camera``, ``s`` the fit subsample (camera frame); ``diag`` is
    updated with the datum used and the final normal.
    """
    centre = np.array([grid.plate_x_mm / 2, grid.plate_y_mm / 2, grid.plate_top_z_mm])
    to_c, from_c = rigid_transform(np.eye(3), -centre), rigid_transform(np.eye(3), centre)
    for _ in range(2):
        b = apply_transform(t, s)
        n_board = _method_normal(
            method, b, _footprint_labels(b, truth, grid, margin_mm, height_gate_mm), truth, diag, t
        )
        r_fix = rotation_to_z(n_board)
        t = from_c @ rigid_transform(r_fix, [0, 0, 0]) @ to_c @ t
        t, info = refine_in_plane(s, truth, t, spacing_mm=spacing_mm)
        diag["n_faces_for_inplane"] = info["n_faces_for_inplane"]
        b = apply_transform(t, s)
        labels = _footprint_labels(b, truth, grid, margin_mm, height_gate_mm)
        plate_pts = labels == PLATE
        if np.count_nonzero(plate_pts) >= max(30, int(0.002 * s.shape[0])):
            dz = grid.plate_top_z_mm - float(b[plate_pts, 2].mean())
            diag["z_datum"] = "plate"
        else:
            means, _, ok = _face_means(b, labels, grid.n_faces)
            if not ok.any():
                raise AssessmentError("no face has enough points to set the height datum")
            dz = -float(np.mean(means[ok, 2] - grid.face_z_mm.ravel()[ok]))
            diag["z_datum"] = "faces_best_fit"
        t = rigid_transform(np.eye(3), [0, 0, dz]) @ t
    diag["normal_camera"] = t[2, :3].copy()
    return t


def _pose(p: np.ndarray, s: np.ndarray, truth: BoardTruth, pose_points: int, seed: int) -> tuple[np.ndarray, dict]:
    """Coarse pose on a stratified subsample, refined in the plane on the fit subsample ``s``."""
    gen = np.random.default_rng(seed)
    try:
        # the coarse search only has to land in the refinement's basin: a stratified subsample
        # of pose_points (from the fit subsample when it is larger, else from the cloud)
        src = s if s.shape[0] >= pose_points else p
        s_coarse = src[stratified_subsample(src, pose_points, gen)].astype(np.float64)
        t, info = coarse_pose(s_coarse, truth, rng=gen)
        t, _ = refine_in_plane(s if s.shape[0] >= s_coarse.shape[0] else s_coarse, truth, t)
    except AlignmentError as exc:
        raise AssessmentError(str(exc)) from None
    return t, info


def _label_and_measure(
    p, s, t, truth, grid, selection, margin, height_gate_mm, radius_mm, reference_face, minimum_zone, diag
):
    """Label the whole cloud at the final pose, set the datum from every plate point, and compute
    the per-face statistics; returns (board_from_camera, labels, counts, n_plate, faces)."""
    n = p.shape[0]
    centres, plate_centre, gate_mm, sigma = _gate_centres(s, t, truth, grid, margin, height_gate_mm)
    diag.update(robust_sigma_mm=sigma, gate_centre="measured_median")
    t_label = t
    labels, z_board, seg_info = label_cloud(
        p,
        t,
        truth,
        grid,
        selection,
        margin,
        gate_mm,
        radius_mm,
        centres=centres,
        plate_centre=plate_centre,
        _board_z=False,
    )
    diag.update(seg_info, selection=selection)
    pass1 = seg_info.pop("pass1", None)
    plate_sum = seg_info.pop("plate_sum_z", None)
    if pass1 is not None:
        counts, n_plate = pass1[0], seg_info.pop("n_plate")
    else:
        counts = np.bincount(labels[labels >= 0], minlength=grid.n_faces)
        n_plate = int(np.count_nonzero(labels == PLATE))
        plate_sum = float(z_board[labels == PLATE].sum())
    dz = 0.0
    if diag.get("z_datum") == "plate" and n_plate > 0:
        # the datum from every plate point (the fit subsample only estimated it): a pure z shift
        dz = grid.plate_top_z_mm - plate_sum / n_plate
        t = rigid_transform(np.eye(3), [0, 0, dz]) @ t
        z_board += dz
        if pass1 is not None:
            pass1[3][:] += counts * dz
        diag["datum_correction_mm"] = dz
    # flatness is invariant under the rigid motion: it is computed from the input points per face
    # without a stored board z (compiled pass) the statistics recompute it as the labelling did
    z_from = None if z_board.shape[0] == n else np.append(t_label[2, :4], dz)
    faces = face_statistics(
        p,
        labels,
        truth,
        reference_face=reference_face,
        minimum_zone=minimum_zone,
        _pass1=pass1,
        z_board_mm=z_board if z_from is None else None,
        _board_z_from=z_from,
    )
    return t, labels, counts, n_plate, faces


def initial_pose(
    points_mm, truth: BoardTruth, *, max_fit_points: int = 40_000, pose_points: int = 20_000, rng=0
) -> tuple[np.ndarray, dict]:
    """The automatic initial ``board_from_camera`` that :func:`assess` computes, and its diagnostics.

    ``assess(points, truth, method, init=initial_pose(points, truth, rng=r)[0], rng=r)`` gives what
    ``assess(points, truth, method, rng=r)`` gives, for every method (same subsamples, same
    streams): a caller assessing one cloud with several methods poses it once.

    Parameters
    ----------
    points_mm : array_like (N, 3)
        Camera-frame cloud, mm.
    truth : BoardTruth
    max_fit_points, pose_points, rng
        As for :func:`assess` (an int seed; a Generator is advanced as assess would advance it).

    Returns
    -------
    (ndarray (4, 4), dict)
        The pose and the coarse search's diagnostics (:func:`metrology.align.coarse_pose`).
    """
    p, _ = check_cloud(points_mm)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    s = p[subsample(p.shape[0], int(max_fit_points), gen)].astype(np.float64)
    return _pose(p, s, truth, int(pose_points), int(gen.integers(2**63)))


def assess(
    points_mm,
    truth: BoardTruth,
    method: str = "cad",
    reference_face: str | None = None,
    *,
    rotation: str = "direct",
    selection: str = "footprint",
    margin_mm: float | None = None,
    height_gate_mm: float | None = None,
    radius_mm: float | None = None,
    minimum_zone: bool = True,
    max_fit_points: int = 40_000,
    pose_points: int = 20_000,
    init: np.ndarray | None = None,
    rng=0,
    pick_seed: int = 0,
    plate_pick: PlatePick | None = None,
) -> Assessment:
    """Assess one acquisition of the board against its CAD truth.

    Parameters
    ----------
    points_mm : array_like (N, 3)
        Camera-frame cloud, mm (any float dtype; NaN/inf rows are dropped and counted).
    truth : targets.BoardTruth
        CAD truth of the board (any :class:`targets.BoardSpec`).
    method : {"cad", "tls", "three_point", "height_lsq", "three_face_means"}
        How the board plane / pose is found (module docstring).
    reference_face : str, optional
        Face id or alias for the relative heights (default: lowest face in view).
    rotation : {"direct", "elementary"}
        Rotation construction (:mod:`metrology.align`); both give the same final pose, the
        elementary angles α, β, γ are reported in ``diagnostics``.
    selection : {"footprint", "radius"}
        Face selection (:mod:`metrology.faces`).
    margin_mm, height_gate_mm, radius_mm : float, optional
        Segmentation parameters (defaults in :mod:`metrology.faces`).
    minimum_zone : bool
        Compute the minimum-zone flatness per face (linear programming; the slowest statistic).
    max_fit_points : int
        Subsample used for the pose (the statistics always use every point).
    pose_points : int, default 20 000
        Stratified subsample of the automatic coarse pose search
        (:func:`metrology.align.stratified_subsample`); the refinement uses ``max_fit_points``.
    init : ndarray (4, 4), optional
        Initial ``board_from_camera``; skips the automatic coarse pose.
    rng : numpy.random.Generator or int
        Subsampling seed.
    pick_seed : int, default 0
        Seed of the three-point pick of ``"three_point"`` (:func:`metrology.pick.pick_plate_points`).
    plate_pick : PlatePick, optional
        The run's stored pick (:class:`metrology.pick.PlatePick`): ``"three_point"`` takes its tilt
        from the plane through these three points instead of picking on this acquisition (the
        thesis' one pick per run, seed 001 §3.4); :func:`metrology.assess_files` passes it. Ignored
        by the other methods (``"three_point_each"`` always picks anew).

    Returns
    -------
    Assessment
    """
    if method not in ASSESS_METHODS:
        raise AssessmentError(f"method: expected one of {ASSESS_METHODS}, got {method!r}")
    if rotation not in ("direct", "elementary"):
        raise AssessmentError(f"rotation: expected 'direct' or 'elementary', got {rotation!r}")
    t_start = time.perf_counter()
    p, n_bad = check_cloud(points_mm)
    n = p.shape[0]
    grid = face_grid(truth)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    s = p[subsample(n, int(max_fit_points), gen)].astype(np.float64)
    # the pose's randomness has a stream of its own, drawn whether or not init is given, so that
    # assess(init=initial_pose(...)) is assess() exactly (the batch poses a cloud once for all methods)
    pose_seed = int(gen.integers(2**63))
    diag: dict = {"n_nonfinite_dropped": n_bad, "n_fit_points": int(s.shape[0]), "pick_seed": int(pick_seed)}
    if plate_pick is not None and method == "three_point":
        if not isinstance(plate_pick, PlatePick):
            raise AssessmentError(f"plate_pick: expected a metrology.PlatePick, got {type(plate_pick).__name__}")
        diag["_plate_pick"] = plate_pick
    if init is None:
        t, info = _pose(p, s, truth, int(pose_points), pose_seed)
        diag.update({f"coarse_{k}": v for k, v in info.items()})
    else:
        t = np.asarray(init, dtype=np.float64)
        if t.shape != (4, 4) or not np.isfinite(t).all():
            raise AssessmentError(f"init: expected a finite 4 x 4 transform, got shape {t.shape}")
    diag["t_coarse_s"] = time.perf_counter() - t_start
    b = apply_transform(t, s)
    spacing_s = point_spacing_mm(b[:, :2])
    spacing = spacing_s * float(np.sqrt(s.shape[0] / n))
    margin = default_margin_mm(spacing) if margin_mm is None else float(margin_mm)
    margin_fit = margin
    diag.update(spacing_mm=spacing, margin_mm=margin)
    registration = None
    if method == "cad":
        registration = register_to_cad(p, truth, init=t, margin_mm=margin_fit, rng=gen)
        t = registration.board_from_camera
        diag.update(
            icp_fitness=registration.fitness,
            icp_rmse_mm=registration.rmse_mm,
            polish_rms_mm=registration.polish_rms_mm,
            z_datum="cad_best_fit",
        )
    else:
        t = _plane_method_pose(method, t, s, truth, grid, margin_fit, height_gate_mm, spacing_s, diag)
    # elementary angles of the final rotation (seed 001 eq. (3.10)-(3.12))
    r_el, alpha, beta = elementary_rotation(t[2, :3])
    r_rest = t[:3, :3] @ r_el.T
    gamma = float(np.arctan2(r_rest[1, 0], r_rest[0, 0]))
    diag.update(alpha_rad=alpha, beta_rad=beta, gamma_rad=gamma, rotation=rotation)
    if rotation == "elementary":
        from .align import rot_z

        t = t.copy()
        t[:3, :3] = rot_z(gamma) @ r_el
    diag["t_pose_s"] = time.perf_counter() - t_start
    t, labels, counts, n_plate, faces = _label_and_measure(
        p, s, t, truth, grid, selection, margin, height_gate_mm, radius_mm, reference_face, minimum_zone, diag
    )
    n_unassigned = int(n - n_plate - counts.sum())
    diag["reference_face"] = faces.attrs.get("reference_face")
    n_in_view = int(np.count_nonzero(counts >= 3))
    frac = float(counts.sum() + n_plate) / max(n, 1)
    if n_in_view == 0 or frac < 0.2:
        msg = (
            f"only {frac:.0%} of the points fall on a CAD face or the plate ({n_in_view} faces with >= 3 "
            "points): the pose is probably wrong (or the cloud is mostly background); check "
            "diagnostics and consider init= or a larger max_fit_points"
        )
        diag["pose_warning"] = msg
        warnings.warn(msg, PoseWarning, stacklevel=2)
    diag.pop("_plate_pick", None)  # the object itself stays with the caller; its points are in plane_points_camera_mm
    diag["t_total_s"] = time.perf_counter() - t_start
    return Assessment(
        faces=faces,
        board_from_camera=t,
        method=method,
        n_points=int(n),
        n_unassigned=n_unassigned,
        n_plate=n_plate,
        diagnostics=diag,
        possible_methods=possible_methods(counts, truth),
        registration=registration,
        labels=labels,
    )
