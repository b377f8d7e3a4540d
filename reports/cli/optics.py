"""``plenometry dof`` and ``plenometry refocus``: lens-calculator tables from :mod:`plenoptic.optics`
and :mod:`plenoptic.refocus`.

Both print one row per combination as ``text`` (aligned columns), ``csv`` or ``json`` (an RFC 8259
array of objects; infinite distances are the string ``"inf"``). The column names are the same in
every format.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import typer

FORMATS = ("text", "csv", "json")
MAX_LIST_ITEMS = 1_000_000  # a LIST that expands further is a typo, not a table


class ListSyntaxError(ValueError):
    """A LIST option could not be parsed (the message names the option)."""


# ----------------------------------------------------------------------------- parsing
def _number(token: str, option: str, *, allow_inf: bool) -> Fraction | float:
    t = token.strip()
    low = t.lower()
    if low in ("inf", "+inf", "infinity", "+infinity"):
        if not allow_inf:
            raise ListSyntaxError(f"{option}: infinity is not allowed here, got {token!r}")
        return math.inf
    try:
        return Fraction(t)  # exact for "1/9", "0.1", "-2", "1e-3"
    except (ValueError, ZeroDivisionError):
        raise ListSyntaxError(f"{option}: expected a number or a fraction like 1/9, got {token!r}") from None


def parse_list(text: str, option: str, *, allow_inf: bool = False) -> list[float]:
    """Parse a LIST: comma-separated numbers or fractions, and/or ``START:STOP:STEP`` ranges.

    Ranges include ``STOP`` when it falls on the grid (``0:1:1/4`` → 0, 1/4, 1/2, 3/4, 1); they are
    expanded in exact rational arithmetic, so ``0:1:1/9`` has exactly ten items.

    Parameters
    ----------
    text : str
        The option's value, e.g. ``"0,1/9,2/9"``, ``"-1:4:1"`` or ``"0,0.5:2:0.5"``.
    option : str
        The option's name, for error messages.
    allow_inf : bool
        Accept ``inf`` as a (single) item.

    Returns
    -------
    list of float
    """
    items = [t.strip() for t in str(text).split(",")]
    if not any(items):
        raise ListSyntaxError(f"{option}: expected comma-separated numbers, fractions or START:STOP:STEP, got {text!r}")
    out: list[float] = []
    for item in items:
        if not item:
            raise ListSyntaxError(f"{option}: empty item in {text!r}")
        if ":" in item:
            parts = item.split(":")
            if len(parts) != 3:
                raise ListSyntaxError(f"{option}: a range is START:STOP:STEP, got {item!r}")
            start, stop, step = (_number(p, option, allow_inf=False) for p in parts)
            if step == 0:
                raise ListSyntaxError(f"{option}: the range step must not be zero, got {item!r}")
            if (stop - start) * step < 0:
                raise ListSyntaxError(f"{option}: the range {item!r} is empty (the step points away from STOP)")
            n = int((stop - start) / step) + 1  # floor of an exact non-negative rational
            if len(out) + n > MAX_LIST_ITEMS:
                raise ListSyntaxError(f"{option}: {item!r} expands to {n} items (limit {MAX_LIST_ITEMS})")
            out.extend(float(start + k * step) for k in range(n))
        else:
            out.append(float(_number(item, option, allow_inf=allow_inf)))
        if len(out) > MAX_LIST_ITEMS:
            raise ListSyntaxError(f"{option}: more than {MAX_LIST_ITEMS} items")
    return out


# ----------------------------------------------------------------------------- printing
def _json_value(x: Any) -> Any:
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, int)) and not isinstance(x, float):
        return x
    v = float(x)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if math.isnan(v):
        return None
    return v


def _csv_value(x: Any) -> str:
    if isinstance(x, str):
        return x
    v = float(x)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


def _text_value(x: Any, decimals: int) -> str:
    if isinstance(x, str):
        return x
    v = float(x)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v == int(v) and abs(v) < 1e15 and decimals == 0:
        return str(int(v))
    return f"{v:.{decimals}f}"


def render(rows: Sequence[dict[str, Any]], columns: Sequence[str], fmt: str, decimals: dict[str, int]) -> str:
    """Rows as text / csv / json (see the module docstring). ``decimals`` applies to text only."""
    if fmt == "json":
        return json.dumps([{c: _json_value(r[c]) for c in columns} for r in rows], indent=2, allow_nan=False) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(columns)
        for r in rows:
            w.writerow([_csv_value(r[c]) for c in columns])
        return buf.getvalue()
    cells = [[_text_value(r[c], decimals.get(c, 4)) for c in columns] for r in rows]
    widths = [max([len(c)] + [len(row[i]) for row in cells]) for i, c in enumerate(columns)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(columns, widths))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths)) for row in cells]
    return "\n".join(lines) + "\n"


def _check_format(fmt: str) -> str:
    f = str(fmt).strip().lower()
    if f not in FORMATS:
        raise typer.BadParameter(f"expected one of {', '.join(FORMATS)}, got {fmt!r}", param_hint="--format")
    return f


def _frame_rows(df) -> list[dict[str, Any]]:
    return [dict(zip(df.columns, vals)) for vals in df.itertuples(index=False, name=None)]


# ----------------------------------------------------------------------------- commands
DOF_COLUMNS = ("focal_mm", "f_number", "distance_mm", "near_mm", "far_mm", "depth_mm")
REFOCUS_COLUMNS = ("a", "near_mm", "distance_mm", "far_mm", "dof_mm")


def dof(
    focal_mm: float = typer.Option(..., "--focal-mm", help="Lens focal length f, mm."),
    f_number: str = typer.Option(
        ..., "--f-number", help="f-number(s) N: comma-separated LIST (numbers, fractions, START:STOP:STEP)."
    ),
    coc_mm: float = typer.Option(..., "--coc-mm", help="Acceptable circle-of-confusion diameter c, mm."),
    distance_mm: str = typer.Option(
        ..., "--distance-mm", help="Focus distance(s) u from the lens, mm: LIST as for --f-number; 'inf' allowed."
    ),
    fmt: str = typer.Option("text", "--format", help='Output format: text, csv or json (RFC 8259, inf as "inf").'),
) -> None:
    """Depth of field of a thin lens for every (f-number, distance) pair.

    Seed 003 eq. 1-2: u_near = f²u / (f² + (u - f)Fc) and
    u_far = f²u / (f² - (u - f)Fc); far = inf at and beyond the
    hyperfocal distance. One row per combination (f-number outer loop).
    """
    from plenoptic import depth_of_field_table

    out_fmt = _check_format(fmt)
    fns = parse_list(f_number, "--f-number")
    us = parse_list(distance_mm, "--distance-mm", allow_inf=True)
    if not 0.0 < coc_mm < math.inf:
        raise ValueError(f"--coc-mm: expected a finite diameter > 0, got {coc_mm:g}")
    table = depth_of_field_table(focal_mm, fns, coc_mm, us)
    decimals = {"focal_mm": 4, "f_number": 4, "distance_mm": 4, "near_mm": 4, "far_mm": 4, "depth_mm": 4}
    typer.echo(render(_frame_rows(table), DOF_COLUMNS, out_fmt, decimals), nl=False)


def refocus(
    a: str | None = typer.Option(
        None,
        "--a",
        help="Refocusing parameter(s) a (required unless --list-presets): comma-separated numbers or "
        "fractions (0,1/9,2/9) or START:STOP:STEP (STOP included), e.g. --a=-1:4:1.",
    ),
    preset: str = typer.Option(
        None,
        "--preset",
        help="A seed-000 camera, e.g. f193-mla2-inf, f193-mla2-3m, f90-mla1-1.5m (see --list-presets).",
    ),
    pixel_pitch_mm: float = typer.Option(None, "--pixel-pitch-mm", help="Sensor pixel pitch Δu, mm."),
    lens_pitch_mm: float = typer.Option(None, "--lens-pitch-mm", help="Micro-lens pitch Δs, mm."),
    lens_focal_length_mm: float = typer.Option(
        None, "--lens-focal-length-mm", help="Micro-lens focal length f_s (= MLA–sensor distance), mm."
    ),
    micro_image_px: int = typer.Option(None, "--micro-image-px", help="Pixels across a micro image, M (>= 2)."),
    main_focal_length_mm: float = typer.Option(None, "--main-focal-length-mm", help="Main-lens focal length f_U, mm."),
    exit_pupil_distance_mm: float = typer.Option(
        None, "--exit-pupil-distance-mm", help="Exit pupil to MLA distance d_A', mm."
    ),
    principal_plane_separation_mm: float = typer.Option(
        None, "--principal-plane-separation-mm", help="Main-lens principal-plane separation H1H2, mm (signed)."
    ),
    image_distance_mm: float = typer.Option(
        None, "--image-distance-mm", help="Main-lens image distance b_U (principal plane to MLA), mm."
    ),
    focus_distance_mm: float = typer.Option(
        None,
        "--focus-distance-mm",
        help="Focus distance d_f from the MLA, mm ('inf' allowed); solves eq. 37 for b_U.",
    ),
    fmt: str = typer.Option("text", "--format", help='Output format: text, csv or json (RFC 8259, inf as "inf").'),
    list_presets: bool = typer.Option(
        False, "--list-presets", help="Print the preset names with their parameters and exit (--a is then ignored)."
    ),
) -> None:
    """Refocusing distance and DoF of a standard plenoptic camera (seed 000).

    Give --preset NAME, or every camera parameter and one of
    --image-distance-mm / --focus-distance-mm; parameters given with a
    preset override it. Near border, refocused plane and far border are
    measured from the MLA in mm; beyond infinity they are inf.
    """
    from plenoptic import CAMERA_PARAMETERS, RefocusError, StandardPlenopticCamera
    from plenoptic import REFOCUS_PRESETS as PRESETS
    from plenoptic import refocus_preset as make_preset
    from plenoptic import refocus_preset_names as preset_names

    out_fmt = _check_format(fmt)
    if list_presets:
        rows = [{"name": n, **{k: PRESETS[n][k] for k in CAMERA_PARAMETERS}} for n in preset_names()]
        cols = ("name",) + CAMERA_PARAMETERS
        typer.echo(render(rows, cols, out_fmt, {"micro_image_px": 0}), nl=False)
        return
    given = {
        "pixel_pitch_mm": pixel_pitch_mm,
        "lens_pitch_mm": lens_pitch_mm,
        "lens_focal_length_mm": lens_focal_length_mm,
        "micro_image_px": micro_image_px,
        "main_focal_length_mm": main_focal_length_mm,
        "exit_pupil_distance_mm": exit_pupil_distance_mm,
        "principal_plane_separation_mm": principal_plane_separation_mm,
        "image_distance_mm": image_distance_mm,
        "focus_distance_mm": focus_distance_mm,
    }
    given = {k: v for k, v in given.items() if v is not None}
    if "image_distance_mm" in given and "focus_distance_mm" in given:
        raise RefocusError("--image-distance-mm / --focus-distance-mm: give only one of them")
    if preset is not None:
        camera = make_preset(preset, **given)
    else:
        need = [n for n in CAMERA_PARAMETERS[:-1] if n not in given]
        if "image_distance_mm" not in given and "focus_distance_mm" not in given:
            need.append("image_distance_mm|focus_distance_mm")
        if need:
            flags = ", ".join("--" + n.replace("_", "-").replace("|", " or --") for n in need)
            raise RefocusError(f"refocus: give --preset NAME or the camera parameters; missing {flags}")
        camera = StandardPlenopticCamera(**given)
    if a is None:
        raise RefocusError("--a: required (the refocusing parameter(s), e.g. --a 0,1,2), unless --list-presets")
    values = parse_list(a, "--a")
    table = camera.refocus(values)
    if out_fmt == "text":
        label = camera.name or "camera"
        fd = camera.focus_distance_mm
        typer.echo(
            f"# {label}: b_U = {camera.image_distance_mm:.4f} mm, d_f = "
            f"{'inf' if math.isinf(fd) else f'{fd:.4f} mm'} (from the MLA), M = {camera.micro_image_px}, "
            f"valid for a < {camera.max_refocus_parameter:.4f}"
        )
    decimals = {"a": 6, "near_mm": 4, "distance_mm": 4, "far_mm": 4, "dof_mm": 4}
    typer.echo(render(_frame_rows(table), REFOCUS_COLUMNS, out_fmt, decimals), nl=False)


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {
    "dof": dof,
    "refocus": refocus,
}
