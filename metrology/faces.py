"""Segmentation of a board-frame cloud into the CAD faces of the stepped board.

Two selections:

``"footprint"`` (default, automatic)
    A point belongs to face ``r{row}c{col}`` when its (x, y) lies inside the block's footprint
    shrunk by ``margin_mm`` on every side and its z is within ``height_gate_mm`` of the CAD top
    of that block. Points on the plate top (outside every footprint grown by the margin, inside
    the plate shrunk by the margin, within the gate of the plate top) get the label
    :data:`PLATE`; everything else (walls, gaps, edges, flying pixels, background) is
    :data:`UNASSIGNED` and counted.
``"radius"`` (thesis, seed 001 §3.4, MATLAB ``findNeighborsInRadius``)
    The points within a 3-D distance ``radius_mm`` of each face's CAD centre. The thesis placed
    the centres by hand; here they come from the CAD truth. No height gate, no margin: points of
    walls and neighbours inside the sphere are kept, as in the thesis. A point within the radius
    of two centres goes to the nearer one.

Defaults: ``margin_mm`` = max(0.5 mm, 3 × point spacing), the spacing estimated as
sqrt(occupied area / N) on a 1 mm raster; ``height_gate_mm`` = 3 mm around the CAD top (or around
``gate_centres_mm``). :func:`metrology.pipeline.assess` centres the gate on each face's measured
median and widens it to max(3 mm, 5 robust σ), so neither a camera bias nor the noise is cut
one-sidedly; the footprint margin — not the gate — keeps neighbouring faces and walls out.

Differences from CloudCompare / PolyWorks practice: those tools segment by hand-drawn polylines
or by best-fit-to-CAD "feature" extraction with a user tolerance; here segmentation is purely
geometric against the CAD footprints after registration, so it is reproducible and counts what
it leaves out (``n_unassigned``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .truth import BoardTruth

__all__ = [
    "PLATE",
    "UNASSIGNED",
    "FaceGrid",
    "Segmentation",
    "SegmentationError",
    "face_grid",
    "point_spacing_mm",
    "default_margin_mm",
    "segment_faces",
    "DEFAULT_HEIGHT_GATE_MM",
    "sample_board_surface",
]

PLATE = -2
UNASSIGNED = -1
DEFAULT_HEIGHT_GATE_MM = 3.0


class SegmentationError(ValueError):
    """Invalid segmentation parameters."""


@dataclass(frozen=True)
class FaceGrid:
    """The regular block grid of a board, from its truth (board frame, mm)."""

    x0_mm: float
    y0_mm: float
    pitch_x_mm: float
    pitch_y_mm: float
    block_mm: float
    n_rows: int
    n_cols: int
    face_z_mm: np.ndarray  # (n_rows, n_cols) board-frame z of each top face
    plate_top_z_mm: float
    plate_x_mm: float
    plate_y_mm: float

    @property
    def n_faces(self) -> int:
        return self.n_rows * self.n_cols

    def centres_xy(self) -> np.ndarray:
        """Face centres (F, 2) in face order (row-major)."""
        cols, rows = np.meshgrid(np.arange(self.n_cols), np.arange(self.n_rows))
        cx = self.x0_mm + cols * self.pitch_x_mm + self.block_mm / 2
        cy = self.y0_mm + rows * self.pitch_y_mm + self.block_mm / 2
        return np.column_stack([cx.ravel(), cy.ravel()])

    def height_map(self, xy: np.ndarray, outside_mm: float) -> np.ndarray:
        """Board-frame z of the CAD top surface under each (x, y); ``outside_mm`` off the plate."""
        x, y = xy[:, 0], xy[:, 1]
        col = np.floor((x - self.x0_mm) / self.pitch_x_mm).astype(np.int64)
        row = np.floor((y - self.y0_mm) / self.pitch_y_mm).astype(np.int64)
        lx = x - self.x0_mm - col * self.pitch_x_mm
        ly = y - self.y0_mm - row * self.pitch_y_mm
        inb = (col >= 0) & (col < self.n_cols) & (row >= 0) & (row < self.n_rows)
        inb &= (lx < self.block_mm) & (ly < self.block_mm)
        z = np.full(x.shape, self.plate_top_z_mm)
        z[inb] = self.face_z_mm[row[inb], col[inb]]
        onplate = (x >= 0) & (x <= self.plate_x_mm) & (y >= 0) & (y <= self.plate_y_mm)
        z[~onplate] = outside_mm
        return z


def face_grid(truth: BoardTruth) -> FaceGrid:
    """The block grid of ``truth`` (a :class:`targets.BoardTruth`).

    Parameters
    ----------
    truth : BoardTruth
        The board's CAD truth.
    """
    spec = truth.spec
    b = spec.block_bounds_mm()
    pitch = spec.block_size_mm + spec.gap_mm
    return FaceGrid(
        x0_mm=float(b[0, 0, 0]),
        y0_mm=float(b[0, 0, 2]),
        pitch_x_mm=float(pitch),
        pitch_y_mm=float(pitch),
        block_mm=float(spec.block_size_mm),
        n_rows=int(spec.n_rows),
        n_cols=int(spec.n_cols),
        face_z_mm=truth.plate_top_z_mm + spec.height_matrix_mm(),
        plate_top_z_mm=float(truth.plate_top_z_mm),
        plate_x_mm=float(spec.plate_size_x_mm),
        plate_y_mm=float(spec.plate_size_y_mm),
    )


@dataclass(frozen=True)
class Segmentation:
    """Face labels of a cloud.

    Attributes
    ----------
    labels : ndarray of int32, shape (N,)
        Face index (row-major, the order of ``truth.faces``), :data:`PLATE` or :data:`UNASSIGNED`.
    counts : ndarray of int64, shape (F,)
        Points per face.
    n_plate, n_unassigned : int
    margin_mm, height_gate_mm, radius_mm : float
        Parameters used (NaN when not applicable).
    selection : str
    """

    labels: np.ndarray
    counts: np.ndarray
    n_plate: int
    n_unassigned: int
    margin_mm: float
    height_gate_mm: float
    radius_mm: float
    selection: str


def unique_keys(key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(key, return_inverse=True, return_counts=True)`` for cell keys >= 0 (int64).

    Raster cell keys are dense (a few per point at most): one bincount then gives the sorted
    keys, each point's index among them and the counts, without unique's sort — the same arrays.
    Sparse or negative keys go to np.unique.
    """
    key = np.asarray(key)
    if key.size and key.dtype.kind in "iu" and int(key.min()) >= 0 and int(key.max()) < 4 * key.size + 4096:
        cnt_all = np.bincount(key)
        present = cnt_all > 0
        ukey = np.flatnonzero(present).astype(key.dtype)
        rank = np.cumsum(present) - 1
        return ukey, rank[key], cnt_all[present]
    return np.unique(key, return_inverse=True, return_counts=True)


def point_spacing_mm(xy: np.ndarray, cell_mm: float = 1.0) -> float:
    """Mean point spacing in the (x, y) plane, mm: sqrt(occupied area / N) on a raster."""
    xy = np.asarray(xy, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] < 2 or xy.shape[0] < 2:
        raise SegmentationError(f"xy: expected at least 2 points of shape (N, 2+), got {xy.shape}")
    ij = np.floor((xy[:, :2] - xy[:, :2].min(axis=0)) / cell_mm).astype(np.int64)
    key = ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1]
    occupied = unique_keys(key)[0].size
    return float(np.sqrt(occupied * cell_mm**2 / xy.shape[0]))


def default_margin_mm(spacing_mm: float) -> float:
    """Default edge margin: max(0.5 mm, 3 × point spacing)."""
    return float(max(0.5, 3.0 * spacing_mm))


def _check_param(name: str, value, allow_zero: bool = True) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise SegmentationError(f"{name}: expected a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    return v


def segment_faces(
    points_board,
    truth: BoardTruth,
    *,
    selection: str = "footprint",
    margin_mm: float | None = None,
    height_gate_mm: float | None = None,
    radius_mm: float | None = None,
    grid: FaceGrid | None = None,
    gate_centres_mm: np.ndarray | None = None,
    plate_centre_mm: float | None = None,
) -> Segmentation:
    """Label every point of a board-frame cloud with its CAD face.

    Parameters
    ----------
    points_board : ndarray, shape (N, 3)
        Points in the board frame, mm.
    truth : targets.BoardTruth
    selection : {"footprint", "radius"}
    margin_mm : float, optional
        Footprint shrink (default from the point spacing, see module docstring).
    height_gate_mm : float, optional
        Half-width of the accepted band around each CAD top (default 3 mm).
    radius_mm : float, optional
        ``radius`` selection: sphere radius (default: half the block side minus the margin).
    grid : FaceGrid, optional
        Precomputed :func:`face_grid` of ``truth``.
    gate_centres_mm : ndarray (F,), optional
        Board-frame z the height gate of each face is centred on (default: the CAD tops). The
        pipeline passes the measured per-face medians, so a camera bias of the order of the
        gate does not truncate one side of a face's distribution (which would pull its mean
        towards the CAD value).
    plate_centre_mm : float, optional
        Same for the plate top.

    Returns
    -------
    Segmentation
    """
    if selection not in ("footprint", "radius"):
        raise SegmentationError(f"selection: expected 'footprint' or 'radius', got {selection!r}")
    p = np.asarray(points_board)
    if p.ndim != 2 or p.shape[1] != 3:
        raise SegmentationError(f"points_board: expected shape (N, 3), got {p.shape}")
    g = face_grid(truth) if grid is None else grid
    n = p.shape[0]
    if margin_mm is None:
        margin_mm = default_margin_mm(point_spacing_mm(p[:, :2])) if n >= 2 else 0.5
    margin = _check_param("margin_mm", margin_mm)
    if 2 * margin >= g.block_mm:
        raise SegmentationError(
            f"margin_mm: {margin:g} mm leaves nothing of a {g.block_mm:g} mm block (must be < half of it)"
        )
    gate = _check_param(
        "height_gate_mm", DEFAULT_HEIGHT_GATE_MM if height_gate_mm is None else height_gate_mm, allow_zero=False
    )
    x = p[:, 0].astype(np.float64, copy=False)
    y = p[:, 1].astype(np.float64, copy=False)
    z = p[:, 2].astype(np.float64, copy=False)
    colf = np.floor((x - g.x0_mm) / g.pitch_x_mm)
    rowf = np.floor((y - g.y0_mm) / g.pitch_y_mm)
    col = np.clip(colf, -1, g.n_cols).astype(np.int64)
    row = np.clip(rowf, -1, g.n_rows).astype(np.int64)
    lx = x - g.x0_mm - colf * g.pitch_x_mm
    ly = y - g.y0_mm - rowf * g.pitch_y_mm
    inb = (col >= 0) & (col < g.n_cols) & (row >= 0) & (row < g.n_rows)
    labels = np.full(n, UNASSIGNED, dtype=np.int32)
    if selection == "footprint":
        inside = inb & (lx >= margin) & (lx <= g.block_mm - margin) & (ly >= margin) & (ly <= g.block_mm - margin)
        fid = np.where(inside, row * g.n_cols + col, 0)
        centres = g.face_z_mm.ravel() if gate_centres_mm is None else np.asarray(gate_centres_mm, dtype=np.float64)
        if centres.shape != (g.n_faces,):
            raise SegmentationError(f"gate_centres_mm: expected shape ({g.n_faces},), got {centres.shape}")
        zf = centres[fid]
        ok = inside & (np.abs(z - zf) <= gate)
        labels[ok] = fid[ok].astype(np.int32)
        # plate: farther than the margin (Chebyshev) from the nearest block footprint
        cn = np.clip(np.rint((x - g.x0_mm - g.block_mm / 2) / g.pitch_x_mm), 0, g.n_cols - 1)
        rn = np.clip(np.rint((y - g.y0_mm - g.block_mm / 2) / g.pitch_y_mm), 0, g.n_rows - 1)
        dx = np.abs(x - (g.x0_mm + cn * g.pitch_x_mm + g.block_mm / 2)) - g.block_mm / 2
        dy = np.abs(y - (g.y0_mm + rn * g.pitch_y_mm + g.block_mm / 2)) - g.block_mm / 2
        plate_zone = np.maximum(dx, dy) > margin
        on_plate = (x >= margin) & (x <= g.plate_x_mm - margin) & (y >= margin) & (y <= g.plate_y_mm - margin)
        pz = g.plate_top_z_mm if plate_centre_mm is None else float(plate_centre_mm)
        is_plate = plate_zone & on_plate & (np.abs(z - pz) <= gate) & (labels == UNASSIGNED)
        labels[is_plate] = PLATE
        radius = np.nan
    else:
        radius = _check_param(
            "radius_mm", g.block_mm / 2 - margin if radius_mm is None else radius_mm, allow_zero=False
        )
        # nearest centre in xy (ties impossible to matter), then the 3-D sphere test
        cc = np.clip(np.floor((x - g.x0_mm + (g.pitch_x_mm - g.block_mm) / 2) / g.pitch_x_mm), 0, g.n_cols - 1)
        rr = np.clip(np.floor((y - g.y0_mm + (g.pitch_y_mm - g.block_mm) / 2) / g.pitch_y_mm), 0, g.n_rows - 1)
        cc, rr = cc.astype(np.int64), rr.astype(np.int64)
        cx = g.x0_mm + cc * g.pitch_x_mm + g.block_mm / 2
        cy = g.y0_mm + rr * g.pitch_y_mm + g.block_mm / 2
        cz = g.face_z_mm[rr, cc]
        d2 = (x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2
        ok = d2 <= radius * radius
        labels[ok] = (rr * g.n_cols + cc)[ok].astype(np.int32)
        gate = np.nan
    counts = np.bincount(labels[labels >= 0], minlength=g.n_faces).astype(np.int64)
    return Segmentation(
        labels=labels,
        counts=counts,
        n_plate=int(np.count_nonzero(labels == PLATE)),
        n_unassigned=int(np.count_nonzero(labels == UNASSIGNED)),
        margin_mm=margin,
        height_gate_mm=gate,
        radius_mm=radius,
        selection=selection,
    )


def sample_board_surface(
    truth: BoardTruth, n_points: int, *, rng=0, region=None, grid: FaceGrid | None = None
) -> np.ndarray:
    """Noise-free points on the upward-facing CAD surfaces (block tops and plate top), board frame.

    Points are uniform in (x, y) over the plate (or over ``region`` = (x_min, x_max, y_min,
    y_max), mm) with z the CAD top surface under them — what an ideal camera looking straight
    down sees (walls have zero area from above). Shape (n_points, 3), float64.

    Parameters
    ----------
    truth : BoardTruth
        The board's CAD truth.
    n_points : int
        How many points.
    rng : Generator or int
        Seed or generator.
    region : tuple of 4 float, optional
        (x_min, x_max, y_min, y_max) in mm; default the whole plate.
    grid : FaceGrid, optional
        Precomputed :func:`face_grid` of ``truth``.
    """
    g = face_grid(truth) if grid is None else grid
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    x0, x1, y0, y1 = (0.0, g.plate_x_mm, 0.0, g.plate_y_mm) if region is None else region
    xy = np.column_stack([gen.uniform(x0, x1, int(n_points)), gen.uniform(y0, y1, int(n_points))])
    z = g.height_map(xy, outside_mm=0.0)
    return np.column_stack([xy, z])


_FUSED_KERNEL = []


def fused_footprint_kernel():
    """The numba kernel doing transform + footprint label + board z in one pass, or None.

    ``kernel(points (N,3) f4/f8, board_from_camera (4,4), x0, y0, pitch_x, pitch_y, block,
    n_rows, n_cols, face_z (F,), plate_z, plate_x, plate_y, margin, gate, labels_out (N,) i4,
    z_out (N,) f8, counts (F,) i8, ref (F,3), sd (F,3), sz (F,), s2 (F,6), plate_sz (1,)) -> n_plate``
    — the same rules as :func:`segment_faces` with ``selection="footprint"``; the outputs after
    ``z_out`` (zeroed by the caller) are the first and second moments the face statistics start
    from (:func:`metrology.stats.face_statistics`: counts, the first point of each face, sums of
    offsets from it, of board z, of the offsets' products xx, xy, xz, yy, yz, zz; plate z sum).
    numba is optional: without it the pipeline uses the chunked numpy path (same result).
    """
    if _FUSED_KERNEL:
        return _FUSED_KERNEL[0]
    try:
        from ._face_kernels import label_footprint as kernel
    except ImportError:  # pragma: no cover - numba is optional
        _FUSED_KERNEL.append(None)
        return None

    _FUSED_KERNEL.append(kernel)
    return kernel
