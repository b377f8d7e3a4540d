"""One acquisition's cloud in the board frame with its vertical deviations, for the report's map."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

__all__ = ["deviation_sample", "en_face_render"]


def deviation_sample(acquisitions: Any, truth: Any) -> dict | None:
    """The first acquisition's cloud in the board frame (the ``cad`` pose if assessed) with deviations.

    Parameters
    ----------
    acquisitions : DataFrame or None
        :attr:`metrology.BatchResult.acquisitions`: ``path, acquisition, method,
        board_from_camera`` (the 4x4 pose as JSON text) per acquisition × method.
    truth : BoardTruth
        The board's CAD truth.

    Returns
    -------
    dict or None
        ``{"points_board_mm": (N, 3), "deviation_mm": (N,), "label": str}`` as
        :func:`reports.write_report` takes it; ``None`` when there is no acquisition, its
        cloud cannot be read or its pose decoded (no map rather than no report).
    """
    from metrology import read_cloud
    from reports.render import vertical_deviation_mm

    acq = acquisitions
    if acq is None or not len(acq) or "board_from_camera" not in acq:
        return None
    try:
        pref = acq[acq["method"] == "cad"] if (acq["method"] == "cad").any() else acq
        row = pref.iloc[0]
        try:
            cloud = read_cloud(row["path"])
        except Exception:  # noqa: BLE001 - no map rather than no report
            return None
        board_from_camera = np.asarray(json.loads(row["board_from_camera"]), dtype=float)
        pts = np.asarray(cloud.points_mm, dtype=float) @ board_from_camera[:3, :3].T + board_from_camera[:3, 3]
        points_mm, deviation_mm = vertical_deviation_mm(pts, truth)
    except (OSError, ValueError, KeyError, IndexError):
        return None
    return {
        "points_board_mm": points_mm,
        "deviation_mm": deviation_mm,
        "label": f"{row['acquisition']} ({row['method']})",
    }


def en_face_render(per_face: Any, truth: Any) -> bytes | None:
    """The CAD board with its faces coloured by E_n, one view per distance (PNG), or None.

    Parameters
    ----------
    per_face : DataFrame or None
        ``tables/uncertainty_run``: ``distance_mm, method, face, En`` per face mean.
    truth : BoardTruth
        The board the faces belong to.

    Returns
    -------
    bytes or None
        None without E_n values or when the off-screen render fails (the report keeps its heat map).
    """
    from reports.render import render_face_values
    from reports.sections.uncertainty import en_panels

    if per_face is None or not len(per_face):
        return None
    panels = en_panels(per_face)
    if not panels:
        return None
    png, _ = render_face_values(truth, panels)
    return png
