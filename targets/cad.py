"""CadQuery solids of the test artefacts, built from the same specs as their numpy truth.

This is the only module of the suite that imports CadQuery (inside the functions, so importing
:mod:`targets` stays light). Solids are built with *one* multi-argument boolean (OCCT's general
fuse / cut takes all tools at once), not with one union per block: the 7 × 7 board builds in
well under a second.

Frames
------
- :func:`board_solid` is in the board frame of :mod:`targets.board` (origin at a plate corner,
  z = 0 at the plate bottom, +z up), so its faces coincide with :func:`targets.board_truth`.
- :func:`circle_grid_solid` is in the target frame of :mod:`targets.circle_grid` (origin at the
  grid centre, z = 0 on the dot faces), so its dot centres coincide with
  :func:`targets.circle_grid_truth`.
"""

from __future__ import annotations

from typing import Any

from .board import BoardSpec
from .circle_grid import CircleGridSpec, circle_grid_truth

__all__ = ["board_solid", "circle_grid_solid", "circle_grid_bodies"]


def board_solid(spec: BoardSpec | None = None) -> Any:
    """The stepped board as one CadQuery solid.

    Parameters
    ----------
    spec : BoardSpec, optional
        Defaults to the thesis board (seed 001 §3.1).

    Returns
    -------
    cadquery.Solid
        Plate and blocks fused into one closed solid in the board frame; volume
        ``plate_x · plate_y · thickness + block² · Σ heights`` (494 508 mm³ for the default).
    """
    import cadquery as cq

    spec = BoardSpec() if spec is None else spec
    heights = spec.height_matrix_mm()
    bounds = spec.block_bounds_mm()
    top = spec.plate_thickness_mm
    plate = cq.Solid.makeBox(spec.plate_size_x_mm, spec.plate_size_y_mm, top)
    blocks = [
        cq.Solid.makeBox(
            spec.block_size_mm,
            spec.block_size_mm,
            float(heights[r, c]),
            pnt=cq.Vector(float(bounds[r, c, 0]), float(bounds[r, c, 2]), top),
        )
        for r in range(spec.n_rows)
        for c in range(spec.n_cols)
    ]
    fused = plate.fuse(*blocks)  # one general-fuse call with all 49 tools
    return _single_solid(fused, "board")


def circle_grid_solid(spec: CircleGridSpec | None = None) -> Any:
    """The circle-grid target as one CadQuery compound in the target frame.

    Parameters
    ----------
    spec : CircleGridSpec, optional
        Defaults to ``CircleGridSpec()``.

    Returns
    -------
    cadquery.Compound
        Always a compound (one return type for every ``dot_style``):
        ``"raised"``: one solid, the plate with the dots fused on (dot faces at z = 0);
        ``"separate"``: the plate solid and one solid per dot (same shape, separate bodies for
        two-material printing); ``"inlaid"``: the plate with pockets (top face at z = 0) and
        the dot solids filling them flush. :func:`circle_grid_bodies` gives the bodies apart.
    """
    import cadquery as cq

    spec = CircleGridSpec() if spec is None else spec
    bodies = circle_grid_bodies(spec)
    if spec.dot_style == "raised":
        return cq.Compound.makeCompound([bodies["plate"]])
    return cq.Compound.makeCompound([bodies["plate"], *bodies["dots"].Solids()])


def circle_grid_bodies(spec: CircleGridSpec | None = None) -> dict[str, Any]:
    """The bodies of a circle-grid target, for one file per material.

    Parameters
    ----------
    spec : CircleGridSpec, optional

    Returns
    -------
    dict
        ``{"plate": cadquery.Solid, "dots": cadquery.Compound}``. For ``dot_style="raised"``
        the plate already carries the dots and ``"dots"`` is an empty compound; for
        ``"separate"`` the plate is a plain slab under the dots; for ``"inlaid"`` it has the
        pockets the dots fill.
    """
    import cadquery as cq

    spec = CircleGridSpec() if spec is None else spec
    truth = circle_grid_truth(spec)
    x0, x1, y0, y1 = truth.plate_bounds_mm
    h = spec.dot_height_mm
    plate_top = spec.plate_top_z_mm
    plate = cq.Solid.makeBox(
        x1 - x0, y1 - y0, spec.plate_thickness_mm, pnt=cq.Vector(x0, y0, plate_top - spec.plate_thickness_mm)
    )
    dots = [
        cq.Solid.makeCylinder(0.5 * d, h, pnt=cq.Vector(x, y, -h), dir=cq.Vector(0, 0, 1))
        for x, y, d in truth.dots[["x_mm", "y_mm", "diameter_mm"]].itertuples(index=False)
    ]
    if spec.dot_style == "raised":
        return {"plate": _single_solid(plate.fuse(*dots), "circle grid"), "dots": cq.Compound.makeCompound([])}
    if spec.dot_style == "inlaid":
        plate = _single_solid(plate.cut(*dots), "circle grid plate")
    return {"plate": plate, "dots": cq.Compound.makeCompound(dots)}


def _single_solid(shape: Any, what: str) -> Any:
    solids = shape.Solids()
    if len(solids) != 1:  # cannot happen for valid specs (everything stands on the plate)
        raise ValueError(f"{what}: the boolean produced {len(solids)} solids, expected 1")
    return solids[0]
