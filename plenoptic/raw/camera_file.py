"""The tracer's camera in the camera TOML: the ``[camera]`` table plus an optional ``[mla]`` table.

A camera file written by ``plenometry calibrate`` holds the projection model (``[camera]``); a
file for raw fidelity adds what the tracer needs beyond it (issue 11 §1): the micro-lens grid
(pitch, offset, rotation, bases, lens types with their focal lengths and depth ranges) and the
main lens' stops. The ``[camera]`` keys give the thin-lens core (``f_L``, ``T_L``, ``B``, pixel
size, principal point, sensor size); the MLA sits ``b_L0 = B_L − 2B`` behind the main lens
(seed 001 eq. 2.17), exactly as :meth:`plenoptic.projection.ProjectionModel.mla_lens_distance_mm`.
The tracer's lenses are ideal, so a ``[camera]`` table with distortion or tilt terms is refused
for raw fidelity (the message names the term). Files without ``[mla]`` stay readable by
:meth:`ProjectionModel.from_toml`, which ignores the table.

Layout of the table (lengths in mm, grid in pixels of the *lens* centres, lens-type offsets in
lens units, ``depth_max = inf`` allowed)::

    [mla]
    pitch_px, offset_x_px, offset_y_px, rotation_rad, lens_border_px
    lens_base_x, lens_base_y, sub_grid_base            # 2-element arrays, lens units
    exit_pupil_distance_mm, exit_pupil_diameter_mm
    rim_distance_mm, rim_diameter_mm                   # optional (both or neither)
    principal_plane_separation_mm                      # optional, default 0
    [[mla.lens_type]]
    id, offset, depth_min, depth_max, focal_length_mm
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import Any

from plenoptic.mla import LensType, MicroLensArray, MlaError
from plenoptic.projection import ProjectionModel
from plenoptic.raw.camera import RawCamera, RawError

__all__ = ["mla_table", "raw_camera_from_toml", "raw_camera_from_tables", "write_raw_camera", "has_mla_table"]

_MLA_KEYS = (
    "pitch_px", "offset_x_px", "offset_y_px", "rotation_rad", "lens_border_px", "lens_base_x", "lens_base_y",
    "sub_grid_base", "exit_pupil_distance_mm", "exit_pupil_diameter_mm", "rim_distance_mm", "rim_diameter_mm",
    "principal_plane_separation_mm", "lens_type",
)  # fmt: skip
_REQUIRED = ("pitch_px", "offset_x_px", "offset_y_px", "exit_pupil_distance_mm", "exit_pupil_diameter_mm", "lens_type")
_TYPE_KEYS = ("id", "offset", "depth_min", "depth_max", "focal_length_mm")
#: [camera] terms the tracer does not model (ideal thin lenses)
_IDEAL = ("tilt_theta_rad", "tilt_sigma_rad", "shift_x_mm", "shift_y_mm", "k1", "k2", "d1", "d2", "dd")


def mla_table(camera: RawCamera) -> dict[str, Any]:
    """The ``[mla]`` table of ``camera`` (see the module notes).

    Parameters
    ----------
    camera : RawCamera
        A camera with ``focus_distance_mm`` (a focused plenoptic camera).
    """
    g = camera.mla
    t: dict[str, Any] = {
        "pitch_px": g.diameter_px,
        "offset_x_px": g.offset_px[0],
        "offset_y_px": g.offset_px[1],
        "rotation_rad": g.rotation_rad,
        "lens_border_px": g.lens_border_px,
        "lens_base_x": list(g.lens_base_x),
        "lens_base_y": list(g.lens_base_y),
        "sub_grid_base": list(g.sub_grid_base),
        "exit_pupil_distance_mm": camera.exit_pupil_distance_mm,
        "exit_pupil_diameter_mm": camera.exit_pupil_diameter_mm,
        "principal_plane_separation_mm": camera.principal_plane_separation_mm,
    }
    if camera.rim_distance_mm is not None:
        t["rim_distance_mm"] = camera.rim_distance_mm
        t["rim_diameter_mm"] = camera.rim_diameter_mm
    t["lens_type"] = [
        {
            "id": lt.type_id,
            "offset": list(lt.offset),
            "depth_min": lt.depth_range[0],
            "depth_max": lt.depth_range[1],
            "focal_length_mm": lt.focal_length_mm,
        }
        for lt in g.lens_types
    ]
    return t


def _lens_types(rows: Any, source: str) -> tuple[LensType, ...]:
    if not isinstance(rows, list) or not rows:
        raise RawError(f"{source}: [[mla.lens_type]]: expected at least one lens-type table")
    out = []
    for k, row in enumerate(rows):
        where = f"{source}: [[mla.lens_type]] #{k + 1}"
        if not isinstance(row, dict):
            raise RawError(f"{where}: expected a table")
        bad = sorted(set(row) - set(_TYPE_KEYS))
        missing = [n for n in _TYPE_KEYS if n not in row]
        if bad or missing:
            raise RawError(f"{where}: unknown key(s) {bad} / missing key(s) {missing}; expected {list(_TYPE_KEYS)}")
        try:
            out.append(LensType(row["id"], row["offset"], (row["depth_min"], row["depth_max"]), row["focal_length_mm"]))
        except (MlaError, TypeError, ValueError) as exc:
            raise RawError(f"{where}: {exc}") from None
    return tuple(out)


def raw_camera_from_tables(model: ProjectionModel, table: dict[str, Any], *, source: str = "camera file") -> RawCamera:
    """The :class:`RawCamera` of a projection model (``[camera]``) and an ``[mla]`` table.

    Parameters
    ----------
    model : ProjectionModel
        The ``[camera]`` table as a model; its distortion and tilt terms must be zero.
    table : dict
        The ``[mla]`` table.
    source : str
        Named in error messages (the file).

    Raises
    ------
    RawError
        Unknown or missing keys, invalid values, or a nonzero term the tracer does not model.
    """
    if not isinstance(table, dict):
        raise RawError(f"{source}: [mla]: expected a table, got {type(table).__name__}")
    bad = sorted(set(table) - set(_MLA_KEYS))
    if bad:
        raise RawError(f"{source}: unknown key(s) in [mla]: {', '.join(bad)}; allowed: {', '.join(_MLA_KEYS)}")
    missing = [k for k in _REQUIRED if k not in table]
    if missing:
        raise RawError(f"{source}: missing key(s) in [mla]: {', '.join(missing)}")
    for name in _IDEAL:
        if float(getattr(model, name)) != 0.0:
            raise RawError(
                f"{source}: [camera] {name}: the tracer models ideal thin lenses; expected 0 for raw fidelity"
            )
    t = table
    types = _lens_types(t["lens_type"], source)
    try:
        grid = MicroLensArray(
            t["pitch_px"],
            (t["offset_x_px"], t["offset_y_px"]),
            t.get("rotation_rad", 0.0),
            **{k: t[k] for k in ("lens_base_x", "lens_base_y", "sub_grid_base") if k in t},
            lens_types=types,
            lens_border_px=t.get("lens_border_px", 0.0),
        )
        return RawCamera(
            sensor_size_px=tuple(model.sensor_size_px),
            pixel_size_mm=model.pixel_size_mm,
            principal_point_px=tuple(model.principal_point_px),
            mla=grid,
            mla_sensor_distance_mm=model.mla_sensor_distance_mm,
            main_focal_length_mm=model.focal_length_mm,
            lens_to_mla_mm=model.mla_lens_distance_mm,  # seed 001 eq. (2.17)
            exit_pupil_distance_mm=t["exit_pupil_distance_mm"],
            exit_pupil_diameter_mm=t["exit_pupil_diameter_mm"],
            principal_plane_separation_mm=t.get("principal_plane_separation_mm", 0.0),
            rim_distance_mm=t.get("rim_distance_mm"),
            rim_diameter_mm=t.get("rim_diameter_mm"),
            focus_distance_mm=model.focus_distance_mm,
            name=Path(source).stem,
        )
    except RawError as exc:
        raise RawError(f"{source}: [mla] {exc}") from None
    except (MlaError, TypeError) as exc:
        raise RawError(f"{source}: [mla] {exc}") from None


def has_mla_table(path: str | os.PathLike[str]) -> bool:
    """Whether the camera TOML at ``path`` carries an ``[mla]`` table.

    Parameters
    ----------
    path : path-like
        A camera TOML.
    """
    with open(path, "rb") as fh:
        try:
            return "mla" in tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise RawError(f"{path}: not valid TOML ({exc})") from None


def raw_camera_from_toml(path: str | os.PathLike[str]) -> RawCamera:
    """Read a camera TOML with ``[camera]`` and ``[mla]`` as a :class:`RawCamera`.

    Parameters
    ----------
    path : path-like
        The camera file.

    Raises
    ------
    RawError
        No ``[mla]`` table, or one that is malformed (the message names the file and the key).
    plenoptic.projection.CameraFileError
        A malformed ``[camera]`` table.
    """
    model = ProjectionModel.from_toml(path)
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    if "mla" not in doc:
        raise RawError(f"{path}: no [mla] table; raw fidelity needs the micro-lens array (see write_raw_camera)")
    return raw_camera_from_tables(model, doc["mla"], source=str(path))


def write_raw_camera(path: str | os.PathLike[str], camera: RawCamera, *, overwrite: bool = False) -> Path:
    """Write ``camera`` as a camera TOML: its projection model's ``[camera]`` and the ``[mla]`` table.

    Parameters
    ----------
    path : path-like
        Output file.
    camera : RawCamera
        A focused plenoptic camera (with ``focus_distance_mm``).
    overwrite : bool, default False
        Replace an existing file.
    """
    import tomli_w

    from _plenometry import atomic_write_bytes

    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path}: output exists; pass overwrite=True (CLI: --overwrite) to replace it")
    table = mla_table(camera)
    for lt in table["lens_type"]:  # TOML has inf, tomli_w writes it
        lt["depth_max"] = float(lt["depth_max"]) if math.isfinite(lt["depth_max"]) else math.inf
    doc = {"camera": camera.projection_model().to_dict(), "mla": table}
    header = f"# plenometry camera file with a micro-lens array (raw fidelity): {camera.name or 'camera'}\n"
    atomic_write_bytes(path, (header + tomli_w.dumps(doc)).encode("utf-8"))
    return path
