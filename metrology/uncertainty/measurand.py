"""The measurand: every face's height as a function of the measured points.

A face's height is what :func:`metrology.stats.face_statistics` reports as ``mean_mm``: the
mean board-frame z of its points above the plate top (seed 001 eq. (3.13)); the relative height
is that minus the reference face's (seed 001 §4). When the calibration parameters move the
points, the pipeline's datum moves with them — the plate top is re-found from the plate points —
so the measurand here keeps the pose of the assessment (``board_from_camera``, fixed) and
re-fits the datum plane ``z = a + b x + c y`` to the plate points for every evaluation
(``datum="plate_plane"``; a common depth offset and a small tilt of the cloud then cancel as in
the pipeline). ``datum="plate_mean"`` re-fits only the offset (the pipeline's pure z shift),
``datum="faces_offset"`` removes the mean offset of the faces from their nominal heights (the
pipeline's datum when no plate is in view, ``"faces_best_fit"``) and ``datum="fixed"`` keeps
the board frame as given.

The labels stay those of the assessment: a parameter change of a standard uncertainty moves the
points by far less than the segmentation margins.
"""

from __future__ import annotations

import numpy as np

from ..transforms import apply_transform
from .grouping import label_index
from .types import UncertaintyError

__all__ = ["DATUMS", "PlateDatumHeights", "relative_matrix", "subsample_by_label"]

DATUMS = ("plate_plane", "plate_mean", "faces_offset", "fixed")


def subsample_by_label(labels, max_per_label: int, *, rng=0, keep=None) -> np.ndarray:
    """Indices of a random subsample of ``min(n_g, max_per_label)`` points of every label.

    Drawn without replacement within each label from the points grouped once by
    :func:`metrology.uncertainty.grouping.label_index` (pass that index instead of the labels
    to reuse it across several subsamples of one cloud).

    Parameters
    ----------
    labels : array_like of int (N,) or LabelIndex
        Face index per point; negative labels other than those in ``keep`` are dropped.
    max_per_label : int
        Points kept per label (>= 3). A face mean's *sensitivity* to the calibration varies
        smoothly over a face, so a few hundred points estimate it well.
    rng : Generator or int
    keep : sequence of int, optional
        Negative labels to keep as groups (e.g. the plate label -2).

    Returns
    -------
    ndarray of int, sorted
    """
    return label_index(labels).subsample(max_per_label, rng=rng, keep=keep)


class PlateDatumHeights:
    """Face heights above the plate datum, as a :class:`~metrology.uncertainty.types.Measurand`.

    Parameters
    ----------
    labels : array_like of int (N,)
        Face index per point (``0 .. n_faces - 1``), ``plate_label`` for plate points, other
        negative values for points on neither.
    n_faces : int
        Number of faces (the output length).
    board_from_camera : ndarray (4, 4)
        Pose of the assessment, held fixed.
    plate_top_z_mm : float
        Board-frame z of the plate top (used by ``datum="fixed"``).
    datum : {"plate_plane", "plate_mean", "fixed"}
        How the height datum follows the points (module docstring).
    plate_label : int, default -2
        Label of the plate points (``metrology.faces.PLATE``).
    nominal_mm : array_like (n_faces,), optional
        Nominal heights, needed by ``datum="faces_offset"``.

    Calling it with points (N, 3), camera frame, mm, returns heights (n_faces,), mm; faces
    without points get NaN (and are listed in :attr:`empty_faces`).
    """

    def __init__(
        self,
        labels,
        n_faces: int,
        board_from_camera,
        plate_top_z_mm: float = 0.0,
        *,
        datum="plate_plane",
        plate_label: int = -2,
        nominal_mm=None,
    ):
        lab = np.asarray(labels)
        if lab.ndim != 1 or not np.issubdtype(lab.dtype, np.integer):
            raise UncertaintyError(f"labels: expected a 1-D integer array, got {lab.dtype} of shape {lab.shape}")
        t = np.asarray(board_from_camera, dtype=np.float64)
        if t.shape != (4, 4) or not np.isfinite(t).all():
            raise UncertaintyError(f"board_from_camera: expected a finite 4 x 4 transform, got shape {t.shape}")
        if datum not in _DATUM_FITS:
            raise UncertaintyError(f"datum: expected one of {DATUMS}, got {datum!r}")
        self.n_faces = int(n_faces)
        if self.n_faces < 1 or (lab.size and lab.max() >= self.n_faces):
            raise UncertaintyError(f"n_faces: expected >= 1 and > every label, got {n_faces!r}")
        self.labels = lab
        self.transform = t
        self.plate_top_z_mm = float(plate_top_z_mm)
        self.datum = datum
        self._face = lab >= 0
        self._face_lab = lab[self._face]
        self.counts = np.bincount(self._face_lab, minlength=self.n_faces)
        self.empty_faces = np.flatnonzero(self.counts == 0)
        self._plate = lab == int(plate_label)
        self.nominal = None if nominal_mm is None else np.asarray(nominal_mm, dtype=np.float64).ravel()
        if datum == "faces_offset" and (self.nominal is None or self.nominal.shape != (self.n_faces,)):
            raise UncertaintyError(f"nominal_mm: datum 'faces_offset' needs {self.n_faces} nominal heights")
        need = {"plate_plane": 3, "plate_mean": 1, "faces_offset": 0, "fixed": 0}[datum]
        if np.count_nonzero(self._plate) < need:
            raise UncertaintyError(
                f"labels: datum {datum!r} needs >= {need} plate points, got {np.count_nonzero(self._plate)}"
            )

    def board_points(self, points_mm) -> np.ndarray:
        """Board-frame points (N, 3) of a camera-frame cloud under the fixed pose."""
        p = np.asarray(points_mm, dtype=np.float64)
        if p.shape != (self.labels.size, 3):
            raise UncertaintyError(f"points_mm: expected shape ({self.labels.size}, 3), got {p.shape}")
        return apply_transform(self.transform, p)

    def __call__(self, points_mm) -> np.ndarray:
        b = self.board_points(points_mm)
        resid = _DATUM_FITS[self.datum](b, self._plate, self.plate_top_z_mm)
        sums = np.bincount(self._face_lab, weights=resid[self._face], minlength=self.n_faces)
        with np.errstate(invalid="ignore", divide="ignore"):
            h = np.where(self.counts > 0, sums / np.maximum(self.counts, 1), np.nan)
        if self.datum == "faces_offset":
            ok = self.counts > 0
            h = h - float(np.mean(h[ok] - self.nominal[ok]))
        return h


def _datum_plane(b: np.ndarray, plate: np.ndarray, _plate_top: float) -> np.ndarray:
    q = b[plate]
    c = q.mean(axis=0)  # centre before the fit
    a = np.column_stack([np.ones(q.shape[0]), q[:, 0] - c[0], q[:, 1] - c[1]])
    coef, *_ = np.linalg.lstsq(a, q[:, 2], rcond=None)
    return b[:, 2] - (coef[0] + coef[1] * (b[:, 0] - c[0]) + coef[2] * (b[:, 1] - c[1]))


def _datum_mean(b: np.ndarray, plate: np.ndarray, _plate_top: float) -> np.ndarray:
    return b[:, 2] - b[plate, 2].mean()


def _datum_fixed(b: np.ndarray, _plate: np.ndarray, plate_top: float) -> np.ndarray:
    return b[:, 2] - plate_top


_DATUM_FITS = {
    "plate_plane": _datum_plane,
    "plate_mean": _datum_mean,
    "faces_offset": _datum_fixed,
    "fixed": _datum_fixed,
}


def relative_matrix(n_faces: int, reference: int) -> np.ndarray:
    """Linear map (F, F) from heights to heights relative to face ``reference`` (its row is 0).

    Parameters
    ----------
    n_faces : int
    reference : int
        Index of the reference face.
    """
    f = int(n_faces)
    r = int(reference)
    if not 0 <= r < f:
        raise UncertaintyError(f"reference: expected a face index in [0, {f}), got {reference!r}")
    m = np.eye(f)
    m[:, r] -= 1.0
    return m
