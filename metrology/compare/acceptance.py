"""Acceptance-test figures in the spirit of VDI/VDE 2634 Part 2, adapted to the stepped board.

VDI/VDE 2634-2 accepts an area-scanning optical 3-D system with three figures measured on
calibrated artefacts: the *probing error* (form P_F: range of the residuals of a sphere's points
about its best-fit sphere; size P_S: measured minus calibrated diameter), the *sphere-spacing
error* SD (measured minus calibrated distance of two sphere centres, the length figure) and the
*flatness measurement error* F (range of the signed distances of a plane's points to their
best-fit plane). Every single measurement must lie within the maximum permissible error (MPE).

The board offers planes and heights instead of spheres and lengths, so the figures become, per
run (group), per acquisition and per face:

``flatness``
    Range of the signed distances of a face's points to their least-squares plane (the
    ``flatness_mm`` column of :func:`metrology.pipeline.assess`).
``flatness_minzone``
    Width of the minimum zone (ISO 1101) of the face's points (``flatness_minzone_mm``); it is
    never larger than ``flatness``.
``probing_form``
    The P_F analogue: range of the residuals within a face after removing its plane, with the
    0.3 % outlier allowance of VDI/VDE 2634-2 (the most extreme 0.3 % of residuals removed) when
    the points are given (:func:`form_figures`). From a faces table alone no trimming is
    possible; the untrimmed LS range is used and ``source`` says so.
``probing_size``
    The P_S analogue: signed error of a face's measured height (``error_mm``: face mean minus CAD
    height above the plate top).
``step_height``
    The length figure, the board's analogue of the sphere-spacing error: for every face pair
    (i, j) the measured height difference minus the CAD one,
    ``(mean_i - mean_j) - (truth_i - truth_j)``, per acquisition.

Each item is judged by its worst acquisition (``max_abs_mm``), as VDI/VDE 2634-2 requires every
measurement to lie within the MPE. The permitted exclusion of outlying points is
:data:`VDI_TRIM_FRACTION` = 0.3 % of a face's points (the ``trim_fraction`` parameter), applied to
the probing-form figure; the fits are the ones the standard names (least-squares plane for form
and flatness, minimum zone beside it). With a measured truth of the board
(:mod:`.measured_truth`: ``face, height_mm, u_mm``, e.g. from a CMM), the height figures are
judged against the calibrated heights and the verdict follows ISO 14253-1
(:func:`conformity_zone`: pass only when ``worst + U <= MPE``, fail only when ``worst - U > MPE``,
else ``"undecided"``; U = 2 u for a face height, 2 √(u_i² + u_j²) for a step).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from ..planes import check_points, fit_plane, flatness, signed_distances
from ..uncertainty.decision import conformity
from .measured_truth import apply_measured_truth
from .runs import Run, load_runs

__all__ = [
    "ACCEPTANCE_COLUMNS",
    "AcceptanceError",
    "AcceptanceResult",
    "FIGURES",
    "SUMMARY_COLUMNS",
    "COVERAGE_K",
    "ZONE_VERDICTS",
    "acceptance_figures",
    "conformity_zone",
    "form_figures",
    "form_table",
]

#: Figures and the faces-table column each is read from.
FIGURES = ("flatness", "flatness_minzone", "probing_form", "probing_size", "step_height")
ACCEPTANCE_COLUMNS = (
    "group",
    "figure",
    "item",
    "face_a",
    "face_b",
    "nominal_mm",
    "n_acquisitions",
    "mean_mm",
    "max_abs_mm",
    "mpe_mm",
    "u_truth_mm",
    "verdict",
    "source",
)
SUMMARY_COLUMNS = (
    "group",
    "figure",
    "n_items",
    "n_acquisitions",
    "mean_abs_mm",
    "worst_mm",
    "worst_item",
    "mpe_mm",
    "n_fail",
    "n_undecided",
    "verdict",
)
#: VDI/VDE 2634-2 lets 0.3 % of the points of a probing measurement be discarded as outliers.
VDI_TRIM_FRACTION = 0.003
#: Coverage factor of the expanded uncertainty of the artefact's calibration (ISO 14253-1 zones).
COVERAGE_K = 2.0
#: Verdicts of :func:`conformity_zone`.
ZONE_VERDICTS = ("pass", "undecided", "fail")


def conformity_zone(value_mm, mpe_mm: float, u_expanded_mm) -> np.ndarray:
    """ISO 14253-1 decision for ``|value| <= MPE`` given the expanded uncertainty U of the value.

    Conformity is proven (``"pass"``) when ``|value| <= MPE - U``, non-conformity (``"fail"``)
    when ``|value| > MPE + U``; in between the uncertainty zone (``"undecided"``). With U = 0
    it is the plain comparison with the MPE. The decision is the suite's one ISO 14253-1 rule,
    :func:`metrology.uncertainty.conformity` (symmetric limits ±MPE), which ``compare`` uses too;
    this wrapper adds the acceptance figures' input checks.

    Parameters
    ----------
    value_mm : array_like (N,)
        Measured figures, mm (their magnitude is judged).
    mpe_mm : float
        Maximum permissible error, > 0 mm.
    u_expanded_mm : float or array_like (N,)
        Expanded uncertainty U (k = :data:`COVERAGE_K`), >= 0 mm.

    Returns
    -------
    ndarray (N,) of str
    """
    v = np.abs(np.asarray(value_mm, dtype=np.float64))
    u = np.broadcast_to(np.asarray(u_expanded_mm, dtype=np.float64), v.shape)
    if not (np.isfinite(mpe_mm) and mpe_mm > 0):
        raise AcceptanceError(f"mpe_mm: expected a finite value > 0 mm, got {mpe_mm!r}")
    if (~np.isfinite(u) | (u < 0)).any():
        raise AcceptanceError(f"u_expanded_mm: expected finite values >= 0 mm, got {u[~(u >= 0)][:3].tolist()}")
    return conformity(v, u, upper_mm=float(mpe_mm))


class AcceptanceError(ValueError):
    """Invalid acceptance input; the message names the parameter."""


@dataclass
class AcceptanceResult:
    """Acceptance figures of one or more runs.

    Attributes
    ----------
    figures : DataFrame
        :data:`ACCEPTANCE_COLUMNS`, one row per group × figure × item (a face, or a face pair
        ``"r0c0-r0c1"`` for ``step_height``). ``nominal_mm``: CAD height (face figures) or CAD
        height difference (steps); ``mean_mm``: mean of the signed figure over acquisitions;
        ``max_abs_mm``: its largest magnitude; ``verdict``: ``"pass"``/``"fail"`` against
        ``mpe_mm``, ``"no_mpe"`` when no MPE was given for the figure (``mpe_mm`` is then NaN).
    summary : DataFrame
        :data:`SUMMARY_COLUMNS`, one row per group × figure: worst item, failures, verdict.
    mpe_mm : dict of str to float
        The MPE used per figure.
    notes : list of str
        Figures that could not be computed, and why.
    """

    figures: pd.DataFrame
    summary: pd.DataFrame
    mpe_mm: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def passed(self, group: str | None = None) -> bool:
        """True when every figure with an MPE passes (for one group, or all).

        Raises :class:`AcceptanceError` when no MPE was given (there is nothing to pass).
        """
        s = self.summary if group is None else self.summary[self.summary["group"] == group]
        judged = s[s["verdict"] != "no_mpe"]
        if judged.empty:
            raise AcceptanceError("mpe_mm: no maximum permissible error was given, so nothing can pass or fail")
        return bool((judged["verdict"] == "pass").all())


def _mpe_dict(mpe_mm: float | Mapping[str, float] | None) -> dict[str, float]:
    if mpe_mm is None:
        return {}
    if isinstance(mpe_mm, Mapping):
        unknown = sorted(set(mpe_mm) - set(FIGURES))
        if unknown:
            raise AcceptanceError(f"mpe_mm: unknown figure(s) {unknown}; expected keys among {FIGURES}")
        out = {k: float(v) for k, v in mpe_mm.items()}
        if "flatness" in out and "flatness_minzone" not in out:
            out["flatness_minzone"] = out["flatness"]  # one flatness MPE covers both evaluations
    else:
        out = {k: float(mpe_mm) for k in FIGURES}
    bad = {k: v for k, v in out.items() if not (np.isfinite(v) and v > 0)}
    if bad:
        raise AcceptanceError(f"mpe_mm: expected finite values > 0 mm, got {bad}")
    return out


# ----------------------------------------------------------------------------- from points
def form_figures(points_mm: Any, *, trim_fraction: float = VDI_TRIM_FRACTION) -> dict[str, float]:
    """Flatness and probing-form figures of one face's points.

    Parameters
    ----------
    points_mm : array_like, shape (N, 3)
        Points of one face, mm, N >= 3 and not collinear.
    trim_fraction : float
        Fraction of the most extreme residuals discarded for ``probing_form_mm``
        (VDI/VDE 2634-2: 0.3 %); 0 keeps all.

    Returns
    -------
    dict
        ``n_points``, ``flatness_mm`` (LS range, :func:`metrology.planes.flatness` "lsq"),
        ``flatness_minzone_mm`` ("minimum_zone") and ``probing_form_mm`` (range of the TLS-plane
        residuals after trimming).
    """
    if not (0.0 <= trim_fraction < 0.5):
        raise AcceptanceError(f"trim_fraction: expected a fraction in [0, 0.5), got {trim_fraction!r}")
    p = check_points(points_mm, name="points_mm", min_points=3)
    plane = fit_plane(p, "tls", orient=None)
    r = np.sort(signed_distances(p, plane))
    k = int(np.floor(trim_fraction * r.size))  # VDI: drop at most 0.3 % of the points
    lo_drop, hi_drop = k // 2, k - k // 2
    kept = r[lo_drop : r.size - hi_drop]
    return {
        "n_points": int(p.shape[0]),
        "flatness_mm": float(flatness(p, "lsq", plane=plane)),
        "flatness_minzone_mm": float(flatness(p, "minimum_zone")),
        "probing_form_mm": float(kept[-1] - kept[0]),
    }


def form_table(points_by_face: Mapping[str, Any], *, trim_fraction: float = VDI_TRIM_FRACTION) -> pd.DataFrame:
    """:func:`form_figures` for every face: DataFrame ``face, n_points, flatness_mm,
    flatness_minzone_mm, probing_form_mm`` (faces with fewer than 3 points are left out)."""
    rows = []
    for face, pts in points_by_face.items():
        pts = np.asarray(pts, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[0] < 3:
            continue
        rows.append({"face": str(face), **form_figures(pts, trim_fraction=trim_fraction)})
    return pd.DataFrame(rows, columns=["face", "n_points", "flatness_mm", "flatness_minzone_mm", "probing_form_mm"])


# ------------------------------------------------------------------------------- from runs
def _frame(
    group: str,
    figure: str,
    x: np.ndarray,
    face_a: list[str],
    face_b: list[str],
    nominal: np.ndarray,
    mpe: float | None,
    source: str,
    u_item: np.ndarray | None = None,
) -> pd.DataFrame:
    """Rows of one figure from signed values ``x`` (acquisitions, items); NaN = not measured.

    ``u_item``: expanded uncertainty of each item's reference value (the artefact's calibration),
    carried into the verdict by :func:`conformity_zone`.
    """
    n = np.isfinite(x).sum(axis=0)
    keep = n > 0  # an item never measured has no figure (the comparison lists missing faces)
    x, n = x[:, keep], n[keep]
    fa, fb = [f for f, k in zip(face_a, keep) if k], [f for f, k in zip(face_b, keep) if k]
    filled = np.where(np.isfinite(x), x, 0.0)
    worst = np.abs(filled).max(axis=0) if x.size else np.zeros(0)
    u = np.zeros(n.size) if u_item is None else np.asarray(u_item, dtype=np.float64)[keep]
    verdict = np.full(n.size, "no_mpe", dtype=object) if mpe is None else conformity_zone(worst, mpe, u)
    return pd.DataFrame(
        {
            "group": group,
            "figure": figure,
            "item": [f"{p}-{q}" if q else p for p, q in zip(fa, fb)],
            "face_a": fa,
            "face_b": fb,
            "nominal_mm": nominal[keep],
            "n_acquisitions": n.astype(np.int64),
            "mean_mm": filled.sum(axis=0) / np.maximum(n, 1),
            "max_abs_mm": worst,
            "mpe_mm": np.nan if mpe is None else float(mpe),
            "u_truth_mm": u,
            "verdict": verdict.astype(str),
            "source": source,
        },
        columns=list(ACCEPTANCE_COLUMNS),
    )


def _face_figure(run, figure: str, column: str, source: str, mpe: float | None) -> pd.DataFrame:
    m = run.matrix(column).reindex(columns=list(run.board_faces))
    faces = list(run.board_faces)
    u = COVERAGE_K * np.array([run.truth_u_mm.get(f, 0.0) for f in faces]) if figure == "probing_size" else None
    return _frame(
        run.label,
        figure,
        m.to_numpy(np.float64),
        faces,
        [""] * len(faces),
        np.array([run.truth_mm[f] for f in faces]),
        mpe,
        source,
        u,
    )


def _step_figure(run, mpe: float | None) -> pd.DataFrame:
    """Step-height error of every face pair per acquisition: measured minus CAD height difference."""
    col = "mean_mm" if "mean_mm" in run.faces.columns else "error_mm"
    faces = list(run.board_faces)
    truth = np.array([run.truth_mm[f] for f in faces])
    h = run.matrix(col).reindex(columns=faces).to_numpy(np.float64)
    if col == "error_mm":
        h = h + truth  # measured height = CAD height + error
    i, j = np.triu_indices(len(faces), k=1)
    se = (h[:, i] - h[:, j]) - (truth[i] - truth[j])  # (acquisitions, pairs); NaN where a face is missing
    u = np.array([run.truth_u_mm.get(f, 0.0) for f in faces])
    u_pair = COVERAGE_K * np.hypot(u[i], u[j])  # independent calibrations of the two faces
    return _frame(
        run.label,
        "step_height",
        se,
        [faces[k] for k in i],
        [faces[k] for k in j],
        truth[i] - truth[j],
        mpe,
        f"faces table ({col})",
        u_pair,
    )


def acceptance_figures(
    runs: Sequence[Any],
    *,
    labels: Sequence[str] | None = None,
    mpe_mm: float | Mapping[str, float] | None = None,
    points: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None,
    trim_fraction: float = VDI_TRIM_FRACTION,
    truth: Any = None,
) -> AcceptanceResult:
    """VDI/VDE 2634-2-style figures per run, with pass/fail against the MPE.

    Parameters
    ----------
    runs : sequence
        :class:`metrology.compare.Run` objects or sources for :func:`metrology.compare.load_runs`.
    labels : sequence of str, optional
        Labels for the sources.
    mpe_mm : float or mapping, optional
        One MPE (mm) for every figure, or a mapping ``{figure: mpe}`` over :data:`FIGURES`
        (``"flatness"`` also covers ``"flatness_minzone"`` unless that is given). Figures without
        an MPE get verdict ``"no_mpe"``.
    points : mapping, optional
        ``{run label: {acquisition: {face: points (N, 3) in the board frame}}}``. Faces given
        here get their flatness, minimum-zone and (trimmed) probing-form figures from the points
        (:func:`form_figures`) instead of the table.
    trim_fraction : float
        Outlier allowance of the probing-form figure (VDI/VDE 2634-2: 0.003).
    truth : path or DataFrame, optional
        Measured truth ``face, height_mm, u_mm`` (:mod:`.measured_truth`): the height figures
        use it instead of the CAD heights and its uncertainty enters the ISO 14253-1 zones.

    Returns
    -------
    AcceptanceResult
    """
    runs = list(runs) if all(isinstance(r, Run) for r in runs) else load_runs(runs, labels)
    if truth is not None:
        runs = [apply_measured_truth(r, truth) for r in runs]
    mpe = _mpe_dict(mpe_mm)
    notes: list[str] = []
    parts: list[pd.DataFrame] = []
    for run in runs:
        faces = run.faces
        form_src = {
            "flatness": "faces table",
            "flatness_minzone": "faces table",
            "probing_form": "faces table (untrimmed LS range; no points given)",
        }
        if points and run.label in points:
            faces = _merge_points(run, points[run.label], trim_fraction)
            run = dataclasses.replace(run, faces=faces)
            form_src = {k: "points (metrology.planes) where given, else faces table" for k in form_src}
            form_src["probing_form"] = (
                f"points (trimmed {trim_fraction:.1%}) where given, else faces table (untrimmed LS range)"
            )
        spec = [
            ("flatness", "flatness_mm"),
            ("flatness_minzone", "flatness_minzone_mm"),
            ("probing_form", "probing_form_mm" if "probing_form_mm" in faces.columns else "flatness_mm"),
            ("probing_size", "error_mm"),
        ]
        for figure, column in spec:
            if column not in faces.columns or not faces[column].notna().any():
                notes.append(f"run {run.label!r}: {figure} not computed (no {column} values)")
                continue
            src = form_src.get(figure, "faces table (error_mm)")
            if figure == "probing_form" and column == "probing_form_mm" and "trimmed" not in src:
                src = "faces table (probing_form_mm)"
            parts.append(_face_figure(run, figure, column, src, mpe.get(figure)))
        if "mean_mm" in faces.columns or "error_mm" in faces.columns:
            parts.append(_step_figure(run, mpe.get("step_height")))
        else:
            notes.append(f"run {run.label!r}: step_height not computed (no mean_mm or error_mm)")
    parts = [p for p in parts if len(p)]
    figures = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=list(ACCEPTANCE_COLUMNS))
    return AcceptanceResult(figures=figures, summary=_summary(figures), mpe_mm=mpe, notes=notes)


def _merge_points(run, per_acq: Mapping[str, Mapping[str, Any]], trim_fraction: float) -> pd.DataFrame:
    parts = []
    for acq, by_face in per_acq.items():
        t = form_table(by_face, trim_fraction=trim_fraction)
        t["acquisition"] = str(acq)
        parts.append(t)
    if not parts:
        return run.faces
    form = pd.concat(parts, ignore_index=True).drop(columns="n_points")
    base = run.faces.drop(
        columns=[c for c in ("flatness_mm", "flatness_minzone_mm", "probing_form_mm") if c in run.faces.columns]
    )
    merged = base.merge(form, on=["acquisition", "face"], how="left")
    for c in ("flatness_mm", "flatness_minzone_mm"):  # keep the table's value where no points came
        if c in run.faces.columns:
            merged[c] = merged[c].fillna(run.faces[c])
    if "flatness_mm" in merged.columns:  # no points: the untrimmed LS range stands in for the form
        merged["probing_form_mm"] = merged["probing_form_mm"].fillna(merged["flatness_mm"])
    return merged


def _summary(figures: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (group, figure), g in figures.groupby(["group", "figure"], sort=False):
        k = int(np.argmax(g["max_abs_mm"].to_numpy()))
        mpe = g["mpe_mm"].iloc[0]
        n_fail = int((g["verdict"] == "fail").sum())
        n_und = int((g["verdict"] == "undecided").sum())
        rows.append(
            {
                "group": group,
                "figure": figure,
                "n_items": len(g),
                "n_acquisitions": int(g["n_acquisitions"].max()),
                "mean_abs_mm": float(g["mean_mm"].abs().mean()),
                "worst_mm": float(g["max_abs_mm"].iloc[k]),
                "worst_item": str(g["item"].iloc[k]),
                "mpe_mm": mpe,
                "n_fail": n_fail,
                "n_undecided": n_und,
                "verdict": "no_mpe"
                if not np.isfinite(mpe)
                else ("fail" if n_fail else ("undecided" if n_und else "pass")),
            }
        )
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
