"""The first screen (1280 × 900, no scrolling): what was measured, the verdict, the headline table,
and the board's picture — an R × C heat map of the per-face mean error per distance."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from reports.content import ReportFigure, ReportTable, RunTables

__all__ = [
    "PRIMARY_METHODS",
    "U_FIGURES",
    "primary_method",
    "measured",
    "headline_table",
    "verdict",
    "heatmap",
    "first_screen",
    "u_by_group",
    "acceptance",
]

#: The acceptance figures whose value is a face height error, so the U (k = 2) of a face mean height
#: (tables/uncertainty_summary) is their uncertainty; form figures (a point range) and steps (a
#: difference of two correlated heights) are judged without it, not with a U that is not theirs.
U_FIGURES = ("probing_size",)

#: The method the board picture shows, in order of preference (CAD registration first).
PRIMARY_METHODS = ("cad", "height_lsq", "three_point")
_HEADLINE = {
    "distance_mm": "distance [mm]",
    "method": "method",
    "mean_abs_error_mm": "mean |error| [mm]",
    "std_mm": "within-face std [mm]",
    "range_mm": "range [mm]",
    "U_mm": "U (k=2) [mm]",
}


def primary_method(methods: Any) -> str:
    """The method of the board picture: the first of :data:`PRIMARY_METHODS` present, else the first."""
    present = list(dict.fromkeys(str(m) for m in methods))
    return next((m for m in PRIMARY_METHODS if m in present), present[0] if present else "")


def _ok(faces: pd.DataFrame) -> pd.DataFrame:
    return faces[faces["status"].astype(str) == "ok"] if "status" in faces else faces


def _camera_text(params: Mapping) -> str:
    cam = params.get("camera") or {}
    model = cam.get("model") or {}
    if not model:
        return "from the input files (see Provenance)"
    size = model.get("sensor_size_px") or ["?", "?"]
    stop = f" f/{model['f_number']:g}" if model.get("f_number") else ""
    return (
        f"simulated focused plenoptic camera: f = {model.get('focal_length_mm', float('nan')):g} mm{stop}, "
        f"focused at {model.get('focus_distance_mm', float('nan')):g} mm, {size[0]} × {size[1]} px of "
        f"{1000 * float(model.get('pixel_size_mm', float('nan'))):g} µm"
    )


def _board_text(params: Mapping, faces: pd.DataFrame) -> str:
    from reports.charts import face_row_col

    rc = [face_row_col(f) for f in pd.unique(faces["face"])]
    grid = f"{1 + max(p[0] for p in rc if p)} × {1 + max(p[1] for p in rc if p)} faces" if any(rc) else ""
    b = params.get("board") or {}
    plate = (
        f"{b['plate_size_x_mm']:g} × {b['plate_size_y_mm']:g} mm stepped board"
        if "plate_size_x_mm" in b
        else "stepped board"
    )
    truth = faces["truth_mm"].dropna() if "truth_mm" in faces else pd.Series(dtype=float)
    heights = f", heights {truth.min():g}–{truth.max():g} mm" if len(truth) else ""
    return f"{plate}, {grid}{heights}".replace(", ,", ",")


def measured(run: RunTables) -> list[tuple[str, str]]:
    """(label, text) lines: camera, board, distances, acquisitions, methods."""
    faces = _ok(run.faces)
    dist = sorted(d for d in pd.unique(faces["distance_mm"]) if d == d) if "distance_mm" in faces else []
    per = faces.groupby("distance_mm")["acquisition"].nunique() if dist else pd.Series(dtype=int)
    acq = ", ".join(f"{int(per[d])} at {d:g} mm" for d in dist) or f"{faces['acquisition'].nunique()}"
    methods = list(dict.fromkeys(faces["method"].astype(str)))
    return [
        ("camera", _camera_text(run.parameters)),
        ("board", _board_text(run.parameters, faces)),
        ("distances", ", ".join(f"{d:g} mm" for d in dist) or "not recorded"),
        ("acquisitions", acq),
        ("methods", ", ".join(methods)),
    ]


def headline_table(run: RunTables) -> ReportTable:
    """Per distance × method: mean |error|, within-face std, range — and U when [uncertainty] wrote it."""
    s = run.summary[[c for c in _HEADLINE if c in run.summary.columns]].copy()
    u = run.table("uncertainty_summary")
    if u is not None and {"distance_mm", "method", "U_mm"} <= set(u.columns):
        s = s.merge(u[["distance_mm", "method", "U_mm"]], on=["distance_mm", "method"], how="left")
    cols = [c for c in _HEADLINE if c in s.columns]
    return ReportTable(s, columns=cols, labels=_HEADLINE, digits={"distance_mm": 0}, csv="summary.csv", fold=False)


def _zone(worst: float, mpe: float, u: float) -> str:
    """ISO 14253-1 decision: conformance proven, non-conformance proven, or in the uncertainty zone."""
    if not np.isfinite(u):
        return "pass" if worst <= mpe else "fail"
    if worst + u <= mpe:
        return "pass"
    if worst - u > mpe:
        return "fail"
    return "in the uncertainty zone"


def _group_label(distance_mm: float, method: str) -> str:
    return f"{distance_mm:g} mm · {method}" if distance_mm == distance_mm else str(method)


def acceptance(run: RunTables) -> Any:
    """:func:`metrology.acceptance_figures` per distance × method (groups ``"450 mm · cad"``); None without rows.

    Computed once per run (``run.derived``): the first screen's verdict and the acceptance section
    both read it, and it was 3 s of a full demo's report each time on a 2.0 GHz core.
    """
    if "acceptance" not in run.derived:
        run.derived["acceptance"] = _acceptance(run)
    return run.derived["acceptance"]


def _acceptance(run: RunTables) -> Any:
    from metrology import acceptance_figures

    faces = _ok(run.faces)
    if not len(faces):
        return None
    faces = faces if "distance_mm" in faces else faces.assign(distance_mm=np.nan)
    parts = list(faces.groupby(["distance_mm", "method"], sort=True, dropna=False))
    return acceptance_figures(
        [g for _, g in parts], labels=[_group_label(d, m) for (d, m), _ in parts], mpe_mm=run.mpe_mm
    )


def u_by_group(run: RunTables, groups: list[str]) -> dict[str, float]:
    """The expanded uncertainty U (k = 2) of each acceptance group from ``tables/uncertainty_summary``."""
    u = run.table("uncertainty_summary")
    if u is None or "U_mm" not in u:
        return {}
    by_label = {_group_label(float(d), str(m)): float(x) for d, m, x in zip(u["distance_mm"], u["method"], u["U_mm"])}
    return {g: by_label[g] for g in groups if g in by_label}


def verdict(run: RunTables, acc: Any = None) -> list[dict]:
    """Per acceptance figure with an MPE: the worst group, its value, the MPE, U and the decision."""
    if run.mpe_mm is None:
        return []
    acc = acc if acc is not None else acceptance(run)
    if acc is None:
        return []
    s = acc.summary[acc.summary["verdict"] != "no_mpe"]
    u = u_by_group(run, list(s["group"]))
    rows = []
    for fig, g in s.groupby("figure", sort=False):
        k = int(np.argmax(g["worst_mm"].to_numpy(float)))
        r = g.iloc[k]
        ug = u.get(r["group"], float("nan")) if fig in U_FIGURES else float("nan")
        decision = _zone(float(r["worst_mm"]), float(r["mpe_mm"]), ug)
        rows.append(
            {
                "figure": str(fig).replace("_", " "),
                "worst_mm": float(r["worst_mm"]),
                "where": f"{r['group']}: {r['worst_item']}",
                "mpe_mm": float(r["mpe_mm"]),
                "U_mm": ug,
                "decision": decision,
                "css": {"pass": "pass", "fail": "fail"}.get(decision, "zone"),
            }
        )
    return rows


def _heatmap_panels(run: RunTables) -> tuple[str, list[tuple[str, pd.DataFrame]]]:
    pf = run.table("per_face")
    if pf is None or not len(pf):
        return "", []
    method = primary_method(pf["method"])
    sub = pf[pf["method"] == method]
    panels = [
        (f"{d:g} mm" if d == d else "distance not recorded", g[["face", "error_mm"]])
        for d, g in sub.groupby("distance_mm", sort=True, dropna=False)
    ]
    return method, panels


def heatmap(run: RunTables) -> ReportFigure | None:
    """The board's picture: per-face mean error (mean over acquisitions − CAD), one panel per distance."""
    from reports.charts import board_grid, heatmap_figure

    method, panels = _heatmap_panels(run)
    if not panels:
        return None
    try:
        board_grid(panels[0][1]["face"].tolist(), panels[0][1]["error_mm"].tolist())
    except ValueError:  # faces outside the r<i>c<j> scheme: no board picture
        return None
    width = 3.3 if len(panels) <= 2 else 6.6 / len(panels)
    return ReportFigure(
        lambda: heatmap_figure(panels, panel_width_in=width),
        title=f"Per-face mean error vs CAD, method {method}",
        caption=f"Mean over the acquisitions of each face's height − CAD height ({method}); red: too high, "
        "blue: too low; one colour scale, symmetric about 0.",
        name="board_error_map",
    )


def first_screen(run: RunTables, acc: Any = None) -> dict:
    """The first screen's parts: ``measured, verdict, verdict_has_u, mpe_given, mpe_note, headline, heatmap``."""
    rows = verdict(run, acc)
    return {
        "measured": measured(run),
        "verdict": rows,
        "verdict_has_u": any(np.isfinite(r["U_mm"]) for r in rows),
        "mpe_given": run.mpe_mm is not None,
        "mpe_note": run.mpe_note,
        "headline": headline_table(run),
        "heatmap": heatmap(run),
    }
