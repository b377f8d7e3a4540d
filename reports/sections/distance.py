"""Dependence on distance (error and spread against σ(a_L)), optics of the camera used, calibration."""

from __future__ import annotations

import numpy as np
import pandas as pd

from reports.content import ReportContent, ReportFigure, ReportTable, RunTables

__all__ = ["distance", "optics", "calibration"]


def distance(run: RunTables) -> list[ReportContent]:
    """Measured error / std against distance with the theory's σ(a_L); the σ table folded."""
    from reports.figures import error_vs_distance_figure

    s = run.summary
    if not len(s) or s["distance_mm"].nunique() < 1 or s["distance_mm"].isna().all():
        return []
    sigma = run.table("sigma_theory")
    fig = error_vs_distance_figure(s, sigma, thesis=run.table("thesis_results"))
    tables = []
    if sigma is not None:
        cols = [c for c in ("distance_mm", "virtual_depth", "baseline_px", "sigma_theory_mm", "sigma_mm") if c in sigma]
        tables.append(
            ReportTable(
                sigma,
                columns=cols,
                labels={"sigma_theory_mm": "σ theory, eq. 2.10 [mm]", "sigma_mm": "σ with floors [mm]"},
                title="Theoretical σ(a_L)",
                csv="tables/sigma_theory.csv",
            )
        )
    return [
        ReportContent(
            slot="distance",
            text="The depth-accuracy theory σ(a_L) (seed 001 eq. 2.8, 2.10) is shown alone and with the "
            "camera's noise floors in quadrature; the floors are the simulation's, not the theory's.",
            figures=[ReportFigure(fig, title=fig.title, caption=fig.caption, name=fig.name)],
            tables=tables,
            order=0,
        )
    ]


def optics(run: RunTables) -> list[ReportContent]:
    """σ(a_L) at the run's distances; the refocus presets only when the camera used is one of them."""
    sigma = run.table("sigma_theory")
    out = []
    dists = sorted(d for d in pd.unique(run.faces.get("distance_mm", pd.Series(dtype=float))) if d == d)
    if sigma is not None and len(sigma) and dists:
        rows = []
        for d in dists:
            k = int(np.argmin(np.abs(sigma["distance_mm"].to_numpy(float) - d)))
            rows.append(sigma.iloc[k])
        at = pd.DataFrame(rows).reset_index(drop=True)
        cols = [c for c in ("distance_mm", "virtual_depth", "baseline_px", "sigma_theory_mm", "sigma_mm") if c in at]
        out.append(
            ReportContent(
                slot="optics",
                title="Depth accuracy at the measured distances",
                text="The nearest point of the σ(a_L) curve to each measured distance.",
                tables=[
                    ReportTable(
                        at,
                        columns=cols,
                        labels={"sigma_theory_mm": "σ theory, eq. 2.10 [mm]", "sigma_mm": "σ with floors [mm]"},
                        csv="tables/sigma_theory.csv",
                    )
                ],
                order=0,
            )
        )
    ref = run.table("refocus")
    if ref is not None and len(ref):
        preset = str((run.parameters.get("camera") or {}).get("preset", ""))
        mine = ref[ref["preset"].astype(str) == preset] if preset and "preset" in ref else ref.iloc[0:0]
        if len(mine):
            out.append(
                ReportContent(
                    slot="optics",
                    title=f"Refocusing distance and depth of field: {preset}",
                    tables=[ReportTable(mine, csv="tables/refocus.csv")],
                    order=10,
                )
            )
        else:
            out.append(
                ReportContent(
                    slot="optics",
                    title="Refocusing distance and depth of field",
                    text=f"The refocus model (seed 000) covers standard plenoptic cameras; the camera used here is "
                    f"not one of its {ref['preset'].nunique() if 'preset' in ref else len(ref)} presets, so the "
                    "table is not shown. The presets' table is in tables/refocus.csv.",
                    order=10,
                )
            )
    return out


_CAL_COLUMNS = [
    "distance_mm",
    "mode",
    "n_poses",
    "n_observations",
    "sigma_px",
    "mean_distance_mm",
    "std_distance_mm",
    "max_distance_mm",
    "focal_length_mm_true",
    "focal_length_mm_calibrated",
    "focus_distance_mm_true",
    "focus_distance_mm_calibrated",
    "mla_sensor_distance_mm_true",
    "mla_sensor_distance_mm_calibrated",
]


def calibration(run: RunTables) -> list[ReportContent]:
    """The calibration per distance, one column per distance (transposed)."""
    cal = run.table("calibration")
    if cal is None or not len(cal):
        return []
    cols = [c for c in _CAL_COLUMNS if c in cal.columns]
    labels = {
        c: c.replace("_mm_true", " true [mm]").replace("_mm_calibrated", " calibrated [mm]").replace("_", " ")
        for c in cols
        if c.endswith(("_true", "_calibrated"))
    }
    t = cal[cols].rename(columns=labels)
    digits = {c: (0 if c == "distance_mm" else 4) for c in t.columns}
    return [
        ReportContent(
            slot="calibration",
            text="Circle-grid calibration at each distance: the residual distances of the dot targets and the "
            "calibrated optics against the simulated camera's true values.",
            tables=[ReportTable(t, transpose=True, digits=digits, fold=False, csv="tables/calibration.csv")],
            order=0,
        )
    ] + _camera_files(run)


def _camera_files(run: RunTables) -> list[ReportContent]:
    """The files the calibration and the clouds came from: one detection overlay, one depth map."""
    figures = [
        ReportFigure(p, title=title, caption=caption, name=name, width="half")
        for name, title, caption in (
            ("calibration_detection", "Detected dots of a calibration image",
             "plenometry detect: each dot's centre, circle and row,col id; the orientation mark in orange."),
            ("depth_map", "Virtual-depth map of an acquisition",
             "What plenometry project turned into the first assessed cloud (grey: no depth)."),
        )
        if (p := run.figure_path(name)) is not None
    ]  # fmt: skip
    det = run.table("calibration_detection")
    if not figures and det is None:
        return []
    tables = []
    if det is not None and len(det):
        cols = [c for c in ("distance_mm", "pose", "status", "dots", "with_depth", "centre_rms_px",
                                  "centre_vs_grid_rms_px")
                if c in det.columns]  # fmt: skip
        tables.append(ReportTable(det, columns=cols, csv="tables/calibration_detection.csv"))
    return [
        ReportContent(
            slot="calibration",
            title="From the camera's files",
            text="The calibration images were detected (plenometry detect) and calibrated (plenometry calibrate); "
            "each acquisition's virtual-depth map was projected (plenometry project) with its distance's "
            "calibration. centre rms: detected dot centres against the exact projections of the drawn dots (what "
            "detection adds) and of the nominal grid (what the calibration sees: detection plus the scene's per-dot "
            "displacement of the total-focus image).",
            tables=tables,
            figures=figures,
            order=10,
        )
    ]
