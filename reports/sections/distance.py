"""Dependence on distance (error and spread against σ(a_L)), optics of the camera used, calibration."""

from __future__ import annotations

import numpy as np
import pandas as pd

from reports.content import ReportContent, ReportFigure, ReportTable, RunTables
from reports.sections.depth_of_field import depth_of_field_section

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
    out += depth_of_field_section(run, [float(d) for d in dists])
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
        ),
        *calibration_residuals(run),
        *_camera_files(run),
    ]


_RESIDUAL_COLUMNS = {"distance_mm", "pose", "x_px", "y_px", "dx_mm", "dy_mm", "dz_mm", "residual_mm"}


def residual_summary(res: pd.DataFrame) -> pd.DataFrame:
    """Per working distance: dots, poses, RMS of dx, dy, dz and of the 3-D residual, worst pose's RMS (mm).

    Parameters
    ----------
    res : DataFrame
        ``tables/calibration_residuals``: ``distance_mm, pose, dx_mm, dy_mm, dz_mm, residual_mm`` per dot.
    """

    def rms(x: pd.Series) -> float:
        return float(np.sqrt(np.mean(np.square(x.to_numpy(float)))))

    rows = []
    for d, g in res.groupby("distance_mm", sort=True):
        per_pose = g.groupby("pose")["residual_mm"].apply(rms)
        rows.append(
            {
                "distance_mm": float(d),
                "n_dots": len(g),
                "n_poses": int(g["pose"].nunique()),
                "rms_dx_mm": rms(g["dx_mm"]),
                "rms_dy_mm": rms(g["dy_mm"]),
                "rms_dz_mm": rms(g["dz_mm"]),
                "rms_residual_mm": rms(g["residual_mm"]),
                "worst_pose_rms_mm": float(per_pose.max()),
            }
        )
    return pd.DataFrame(rows)


def calibration_residuals(run: RunTables) -> list[ReportContent]:
    """The residual plot of the calibrations (``tables/calibration_residuals``): vectors over the sensor, RMS per pose.

    Parameters
    ----------
    run : RunTables
        Nothing is returned when the run has no such table (e.g. a camera given, not calibrated).
    """
    from reports.charts import calibration_residual_figure

    res = run.table("calibration_residuals")
    if res is None or not len(res) or not _RESIDUAL_COLUMNS <= set(res.columns):
        return []
    summ = residual_summary(res)
    per_distance = ", ".join(f"{r.rms_residual_mm:.3f} mm at {r.distance_mm:g} mm" for r in summ.itertuples())
    share_z = float(np.mean(summ["rms_dz_mm"] ** 2 / summ["rms_residual_mm"] ** 2))
    return [
        ReportContent(
            slot="calibration",
            title="Calibration residuals",
            text="Each calibration dot's residual: the model's point minus the fitted target pose's dot, in the "
            "camera frame (mm; z along the optical axis). Arrows: the lateral part (dx, dy) at the pixel where "
            "the dot was seen, one scale for every panel; colour: dz. A pattern over the sensor (rather than "
            "random arrows) is a lens effect the calibration's model does not contain.",
            finding=f"RMS 3-D residual of the calibration dots: {per_distance}; the depth component dz carries "
            f"{share_z:.0%} of the squared residual.",
            figures=[
                ReportFigure(
                    lambda: calibration_residual_figure(res),
                    title="Calibration residuals over the sensor and per pose",
                    caption="Left: lateral residual vectors (reference arrow in mm) coloured by dz [mm] on a "
                    "symmetric scale; right: RMS of the 3-D residual per target pose [mm].",
                    name="calibration_residuals",
                )
            ],
            tables=[
                ReportTable(
                    summ,
                    title="Residuals per distance",
                    digits={"distance_mm": 0, "n_dots": 0, "n_poses": 0},
                    labels={
                        "rms_dx_mm": "RMS dx [mm]",
                        "rms_dy_mm": "RMS dy [mm]",
                        "rms_dz_mm": "RMS dz [mm]",
                        "rms_residual_mm": "RMS 3-D [mm]",
                        "worst_pose_rms_mm": "worst pose RMS [mm]",
                    },
                    csv="tables/calibration_residuals.csv",
                )
            ],
            order=10,
        )
    ]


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
