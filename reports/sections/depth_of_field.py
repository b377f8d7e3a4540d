"""The depth of field of the camera used, at each measured distance (the "optics" slot).

Read from the run's camera record (``manifest.json`` ``parameters.camera.model``: focal length,
f-number, pixel size; ``micro_lens_diameter_px`` beside it), so ``plenometry report`` gives it for
any run whose record holds an f-number, and says so when it does not.

Main lens: thin-lens depth of field focused at each measured distance (seed 003 eq. 1–3, the
hyperfocal distance ``f² / (F c) + f``) through :mod:`plenoptic.optics`, for two circles of
confusion: one pixel (what a conventional camera with this lens and sensor would call sharp) and
one micro-lens diameter (the light field's spatial sample: a blur below it is not resolved by the
micro-lens array). Plenoptic: the camera measures depth where the virtual depth is at least
``min_virtual_depth`` (seed 001 §2.2), i.e. nearer than the object distance imaged at that depth.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from reports.content import ReportContent, ReportTable, RunTables

__all__ = ["dof_table", "plenoptic_range", "depth_of_field_section"]

_LABELS = {
    "distance_mm": "focused at [mm]",
    "coc": "circle of confusion",
    "coc_mm": "c [mm]",
    "near_mm": "near limit [mm]",
    "far_mm": "far limit [mm]",
    "dof_mm": "total DoF [mm]",
    "hyperfocal_mm": "hyperfocal [mm]",
}


def _model(camera: Mapping[str, Any]) -> Mapping[str, Any]:
    return camera.get("model") or {}


def dof_table(camera: Mapping[str, Any], distances_mm: Any) -> pd.DataFrame | None:
    """Main-lens near/far limits, total DoF and hyperfocal distance at each distance, per CoC.

    Parameters
    ----------
    camera : mapping
        The camera record (``SimulatedCamera.to_dict()``): ``model.focal_length_mm``,
        ``model.f_number``, ``model.pixel_size_mm`` and ``micro_lens_diameter_px``.
    distances_mm : array_like
        Focus (object) distances, mm.

    Returns
    -------
    DataFrame or None
        Columns ``coc, coc_mm, distance_mm, near_mm, far_mm, dof_mm, hyperfocal_mm`` (two CoCs ×
        the distances); None when the record has no f-number or focal length.
    """
    from plenoptic import depth_of_field, hyperfocal_distance_mm

    m = _model(camera)
    f, n = m.get("focal_length_mm"), m.get("f_number")
    if f is None or n is None:
        return None
    d = np.atleast_1d(np.asarray(distances_mm, dtype=float))
    cocs = []
    if m.get("pixel_size_mm"):
        cocs.append(("one pixel", float(m["pixel_size_mm"])))
    if m.get("pixel_size_mm") and camera.get("micro_lens_diameter_px"):
        cocs.append(("one micro lens", float(m["pixel_size_mm"]) * float(camera["micro_lens_diameter_px"])))
    rows = []
    for name, c in cocs:
        near, far = depth_of_field(float(f), float(n), c, d)
        hyper = float(hyperfocal_distance_mm(float(f), float(n), c))
        for k in range(len(d)):
            rows.append(
                {
                    "coc": name,
                    "coc_mm": c,
                    "distance_mm": float(d[k]),
                    "near_mm": float(near[k]),
                    "far_mm": float(far[k]),
                    "dof_mm": float(far[k] - near[k]),
                    "hyperfocal_mm": hyper,
                }
            )
    return pd.DataFrame(rows) if rows else None


def plenoptic_range(camera: Mapping[str, Any], distances_mm: Any) -> tuple[float, np.ndarray] | None:
    """The farthest measurable distance (virtual depth = ``min_virtual_depth``) and the virtual depth at each distance.

    Parameters
    ----------
    camera : mapping
        The camera record (``model`` as :func:`plenoptic.model_to_dict` writes it).
    distances_mm : array_like
        Object distances, mm.

    Returns
    -------
    (float, ndarray) or None
        None when the record holds no projection model.
    """
    from plenoptic import ProjectionModel

    m = dict(_model(camera))
    if not m:
        return None
    try:
        model = ProjectionModel(
            **{**m, "principal_point_px": tuple(m["principal_point_px"]), "sensor_size_px": tuple(m["sensor_size_px"])}
        )
    except (TypeError, KeyError, ValueError):  # a record of another kind: no plenoptic range
        return None
    v = model.virtual_depth_from_object_distance(np.asarray(distances_mm, dtype=float))
    return float(model.focused_object_distance_mm), np.atleast_1d(v)


def depth_of_field_section(run: RunTables, distances_mm: list[float]) -> list[ReportContent]:
    """The optics slot's DoF block for the camera used (or a line saying what is missing).

    Parameters
    ----------
    run : RunTables
        Its ``parameters.camera`` record (and ``parameters.f_number_source``, where the f-number came from).
    distances_mm : list of float
        The measured distances (mm).
    """
    camera = run.parameters.get("camera") or {}
    if not camera or not distances_mm:
        return []
    table = dof_table(camera, distances_mm)
    m = _model(camera)
    if table is None:
        return [
            ReportContent(
                slot="optics",
                title="Depth of field of the main lens",
                text="Not computed: the camera record has no main-lens f-number (camera file key f_number).",
                order=5,
            )
        ]
    source = str(run.parameters.get("f_number_source") or "from the camera record")
    f, n = float(m["focal_length_mm"]), float(m["f_number"])
    text = (
        f"Main lens as a thin lens, f = {f:g} mm at F = {n:g} (aperture {f / n:.3g} mm), focused at each measured "
        "distance: near and far limits, total depth of field and hyperfocal distance (seed 003 eq. 1–3, "
        f"plenoptic.optics). The f-number: {source}."
    )
    plen = plenoptic_range(camera, distances_mm)
    if plen is not None:
        far, v = plen
        at = ", ".join(f"v = {x:.2f} at {d:g} mm" for d, x in zip(distances_mm, v))
        text += (
            f"\n\nPlenoptic: the camera measures depth where the virtual depth is at least "
            f"{float(m.get('min_virtual_depth', 2.0)):g} (seed 001 §2.2), i.e. at object distances up to "
            f"{far:.1f} mm for its fixed main-lens focus, without refocusing; {at}. The refocusing/DoF model of "
            "seed 000 describes standard (unfocused) plenoptic cameras and is not applied to this one."
        )
    return [
        ReportContent(
            slot="optics",
            title="Depth of field at the measured distances",
            text=text,
            tables=[
                ReportTable(
                    table,
                    columns=["distance_mm", "coc", "coc_mm", "near_mm", "far_mm", "dof_mm", "hyperfocal_mm"],
                    labels=_LABELS,
                    digits={"distance_mm": 0, "coc_mm": 3, "near_mm": 1, "far_mm": 1, "dof_mm": 1, "hyperfocal_mm": 0},
                    fold=False,
                )
            ],
            order=5,
        )
    ]
