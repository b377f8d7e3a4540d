"""The uncertainty budget (issue 15) in the report's "uncertainty" slot, from the run's tables.

Reads ``tables/uncertainty_run`` (per face and group: the per-face mean's u, U, E_n and terms),
``tables/uncertainty_gum_vs_mc`` (GUM-S1 §8 check) and ``figures/uncertainty_budget.png``,
written by the assess and demo workflows; nothing when the run table is absent. Without the
figure file, the budget chart is drawn from the run table (and written under that name).
"""

from __future__ import annotations

from typing import Any

from reports.content import ReportContent, ReportFigure, ReportTable, RunTables

__all__ = ["uncertainty", "en_panels", "en_map"]

_TEXT = (
    "Every face height carries its standard uncertainty u and expanded U (k = 2) from the calibration's "
    "parameter covariance (propagated through the projection model), the depth noise with its spatial "
    "correlation (effective number of points from the fitted variogram), the height datum and the artefact. "
    "E_n = error / sqrt(U² + U_ref²) (ISO 13528): |E_n| <= 1 is consistent with the reference."
)


def uncertainty(run: RunTables) -> list[ReportContent]:
    """The budget summary per distance × method, the budget figure and the per-face table (folded)."""
    from reports.uncertainty_report import TERMS, budget_chart, budget_summary

    per_face = run.table("uncertainty_run")
    if per_face is None or not len(per_face) or "U_mm" not in per_face:
        return []
    summary = budget_summary(per_face)
    keep = [
        c for c in ("distance_mm", "method", "n_faces", "median_U_mm", "dominant", "share_En_above_1") if c in summary
    ]
    shares = [c for c in summary.columns if c.startswith("share_") and c != "share_En_above_1"]
    tables = [
        ReportTable(
            summary,
            title="Budget per distance × method (median over faces)",
            columns=keep + shares[: max(0, 9 - len(keep))],
            labels={"median_U_mm": "median U (k=2) [mm]", "share_En_above_1": "share |E_n| > 1"},
            csv="tables/uncertainty_run.csv",
        ),
        ReportTable(
            per_face,
            title="Per face",
            columns=[
                c
                for c in ("distance_mm", "method", "face", "error_mm", "u_mm", "U_mm", "En", "dominant")
                if c in per_face
            ],
            csv="tables/uncertainty_run.csv",
        ),
    ]
    finding = ""
    dominant = summary["dominant"].mode() if "dominant" in summary else []
    if len(dominant):
        finding = f"Dominant term: {dominant.iloc[0]}."
    check = run.table("uncertainty_gum_vs_mc")
    text = _TEXT
    if check is not None and len(check) and "status" in check:
        counts = check["status"].value_counts()
        text += " GUM first order vs Monte Carlo (GUM-S1 §8): " + ", ".join(f"{k} {v}" for k, v in counts.items()) + "."
    figures = []
    # a budget figure the workflow wrote is shown as it is; else the chart is drawn from the table,
    # with the report's other figures (on its figure workers; the demo drew it beforehand, alone)
    path = run.figure_path("uncertainty_budget")
    drawable = {"En", "face"} | {f"u_{t}_mm" for t in TERMS} <= set(per_face.columns)
    if path is not None or drawable:
        figures.append(
            ReportFigure(
                path if path is not None else (lambda: budget_chart(per_face)),
                title="Uncertainty budget per face",
                caption="Stacked variance per term and E_n per face (|E_n| <= 1 green).",
                name="uncertainty_budget",
            )
        )
    return [
        ReportContent(
            slot="uncertainty",
            title="Measurement uncertainty (GUM)",
            text=text,
            finding=finding,
            tables=tables,
            figures=figures,
        ),
        *en_map(per_face, run),
    ]


def en_panels(per_face: Any) -> list[tuple[str, Any]]:
    """(title, ``face, En`` frame) per distance × method of ``tables/uncertainty_run`` (faces in the r<i>c<j> scheme).

    Parameters
    ----------
    per_face : DataFrame
        ``tables/uncertainty_run`` (``distance_mm, method, face, En``); no panels without ``En``.
    """
    from reports.charts import face_row_col

    if "En" not in per_face or "face" not in per_face or not per_face["face"].map(face_row_col).notna().any():
        return []
    keys = [c for c in ("distance_mm", "method") if c in per_face]
    groups = per_face.groupby(keys, sort=True, dropna=False) if keys else [((), per_face)]
    panels = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        parts = dict(zip(keys, key))
        d = parts.get("distance_mm")
        title = " · ".join(
            ([f"{d:g} mm" if d == d else "distance not recorded"] if "distance_mm" in parts else [])
            + ([str(parts["method"])] if "method" in parts else [])
        )
        panels.append((title, g[["face", "En"]]))
    return panels


def _en_render(run: RunTables | None) -> list[ReportFigure]:
    path = run.figure_path("en_faces_3d") if run is not None else None
    if path is None:
        return []
    return [
        ReportFigure(
            path,
            title="E_n on the board (3-D)",
            caption="The CAD board with each top face coloured by its E_n (same meaning and symmetric scale as "
            "the heat map); faces with |E_n| > 1 outlined in black; grey: walls and plate (pyvista off-screen).",
            name="en_faces_3d",
        )
    ]


def en_map(per_face: Any, run: RunTables | None = None) -> list[ReportContent]:
    """Faces coloured by E_n: one R × C heat map per distance (× method), |E_n| > 1 outlined; with
    ``run``, also its ``figures/en_faces_3d.png`` (the 3-D board, written by the demo).

    Parameters
    ----------
    per_face : DataFrame
        ``tables/uncertainty_run``.
    run : RunTables, optional
        Where to look for the 3-D render.
    """
    from reports.charts import heatmap_figure

    panels = en_panels(per_face)
    if not panels:
        return []
    en = per_face["En"].to_numpy(float)
    flagged = int((abs(en) > 1).sum())
    n = int(len(en) - (en != en).sum())
    width = 3.3 if len(panels) <= 2 else 6.6 / min(len(panels), 3)
    return [
        ReportContent(
            slot="uncertainty",
            title="Faces coloured by E_n",
            finding=f"{flagged} of {n} face means have |E_n| > 1: their error vs the reference is larger than the "
            "expanded uncertainties of measurement and reference together explain.",
            figures=[
                ReportFigure(
                    lambda: heatmap_figure(
                        panels,
                        value="En",
                        label="E_n",
                        fmt="+.1f",
                        panel_width_in=width,
                        ncols=min(len(panels), 3),
                        flag_abs_above=1.0,
                    ),
                    title="E_n per face",
                    caption="E_n = error / sqrt(U² + U_ref²) of each face mean (ISO 13528), one panel per distance, "
                    "on the board's R × C grid; symmetric diverging scale (RdBu, colour-blind safe) about 0. "
                    "|E_n| <= 1: consistent with the reference; framed cells: |E_n| > 1, flagged.",
                    name="en_map",
                ),
                *_en_render(run),
            ],
            order=10,
        )
    ]
