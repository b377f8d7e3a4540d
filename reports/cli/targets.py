"""``plenometry board`` and ``plenometry target``: CAD artefacts, drawings and their CAD truth.

Thin: parse options, build the spec, call :mod:`targets`, print where files went. CadQuery is
imported (by :mod:`targets.cad`) only when a solid is actually written.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import typer

from reports.cli.common import parse_float_list

_OUT_HELP_BOARD = (
    "Output file, repeatable: .step/.stp (B-rep), .stl/.3mf (mesh) or .svg/.pdf/.dxf (1:1 top view "
    "with face ids and heights, 100 mm check bar). Parent directories are created."
)
_DRAWING_SUFFIXES = (".svg", ".pdf", ".dxf")
# grid fields the proposal chooses (a spec file's values for these are not carried over)
_SIZE_KEYS = ("rows", "cols", "pitch_mm", "dot_diameter_mm", "mark_diameter_mm", "margin_mm")
_OUT_HELP_TARGET = (
    "Output file, repeatable: .step/.stp/.stl/.3mf (solid; a two-material grid's .3mf holds a plate "
    "part and a dots part) or .svg/.pdf/.dxf (1:1 printable drawing with a 100 mm check bar). Parent "
    "directories are created."
)


def _prepare(path: Path, overwrite: bool) -> Path:
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path}: exists; refusing to overwrite it (pass --overwrite)")
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _check_outputs(spec: Path | None, outputs: list[Path]) -> None:
    """Before anything is written: no output is the --spec input, and no two outputs are one file."""
    src = None if spec is None else Path(spec).resolve()
    seen: dict[Path, Path] = {}
    for out in outputs:
        resolved = Path(out).resolve()
        if resolved == src:
            raise ValueError(f"{out}: is the input --spec file; refusing to write over an input")
        if resolved in seen:
            raise ValueError(f"{seen[resolved]} and {out}: the same file given as two outputs; each needs its own file")
        seen[resolved] = Path(out)


#: Smallest ``--tolerance-mm`` (0.1 µm, far below any printer's resolution): finer meshes take
#: hours and end in numeric errors of the mesher (1e-9 mm did).
MIN_TOLERANCE_MM = 1e-4
#: Most dots of one circle grid (each is a CAD solid; 10^10 dots exhausted memory).
MAX_TARGET_DOTS = 20_000
#: Most blocks of a board written as a CAD solid (STEP, 3MF). Its one general fuse grows about as
#: blocks^2.4 (fitted: 8.8 s for 20 x 20, 246 s for 40 x 40 blocks on a loaded 2-core machine), so
#: 300 x 300 would take weeks. Larger boards are written as STL from the exact mesh instead.
MAX_SOLID_BLOCKS = 1_600
#: Above this many blocks a board's STL is written from its exact CAD-truth mesh (every face is
#: planar, so the mesh *is* the surface and needs no tolerance) rather than by CadQuery.
MESH_STL_BLOCKS = 400
#: Seconds per block of the exact mesh, for the estimate (fitted: 2.4 s for 300 x 300 blocks on an
#: idle core; 79 s when the 2 cores were shared by ~8 processes).
_MESH_S_PER_BLOCK = 3e-5
#: Fitted constants of the CAD fuse time t = a (blocks / 400)^b, for the estimate.
_FUSE_S_AT_400, _FUSE_EXPONENT = 8.8, 2.4


def _stage(text: str) -> None:
    """One progress line of a long step on stderr (seen in logs and pipes, unlike a live bar)."""
    typer.echo(f"board: {text}", err=True)


def _duration(seconds: float) -> str:
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.2g} s"


def _check_board_size(board: Any, outputs: list[Path]) -> None:
    """A CAD solid of more than MAX_SOLID_BLOCKS blocks is refused before any work, with the estimate."""
    n = board.n_rows * board.n_cols
    solid = [p for p in outputs if Path(p).suffix.lower() in (".step", ".stp", ".3mf")]
    if solid and n > MAX_SOLID_BLOCKS:
        estimate = _FUSE_S_AT_400 * (n / 400.0) ** _FUSE_EXPONENT
        raise ValueError(
            f"--out: {solid[0]}: a CAD solid of {board.n_rows} x {board.n_cols} = {n} blocks would take about "
            f"{_duration(estimate)} (the fuse grows as blocks^2.4); the limit is {MAX_SOLID_BLOCKS} blocks. "
            "Write .stl (from the exact mesh), .svg/.pdf/.dxf or --truth-csv for a board this large"
        )


def _write_mesh_stl(path: Path, vertices_mm: Any, triangles: Any, overwrite: bool) -> Path:
    """Binary STL of a triangle mesh (little-endian: 80-byte header, count, 50 bytes per triangle)."""
    import numpy as np

    from _plenometry import atomic_write_bytes

    tri = np.asarray(vertices_mm, dtype=np.float64)[np.asarray(triangles)]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    record = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    record["n"], record["v"] = normal, tri
    header = b"plenometry board, exact mesh, mm".ljust(80, b" ")
    data = header + np.uint32(len(tri)).astype("<u4").tobytes() + record.tobytes()
    return atomic_write_bytes(_prepare(path, overwrite), data, overwrite=overwrite, make_parents=False)


def _check_suffixes(outputs: list[Path], tolerance_mm: float) -> None:
    """Reject an unsupported --out suffix or a bad --tolerance-mm before anything is written."""
    from targets import DRAWING_SUFFIXES, SOLID_SUFFIXES, check_mesh_tolerances

    check_mesh_tolerances(tolerance_mm)
    if tolerance_mm < MIN_TOLERANCE_MM:
        raise ValueError(f"--tolerance-mm: expected at least {MIN_TOLERANCE_MM:g} mm, got {tolerance_mm:g}")
    for out in outputs:
        if Path(out).suffix.lower() not in SOLID_SUFFIXES + DRAWING_SUFFIXES:
            raise ValueError(
                f"--out: unsupported suffix of {out}; expected one of {', '.join(SOLID_SUFFIXES + DRAWING_SUFFIXES)}"
            )


def _write_truth_csv(frame, path: Path, overwrite: bool) -> Path:
    from _plenometry import atomic_write_bytes

    data = frame.to_csv(index=False).encode("utf-8")
    return atomic_write_bytes(_prepare(path, overwrite), data, overwrite=overwrite, make_parents=False)


def board_cmd(
    spec: Path | None = typer.Option(
        None, "--spec", help="Board spec TOML with a \\[board] table (default: the thesis board)."
    ),
    write_spec: Path | None = typer.Option(
        None, "--write-spec", help="Write the (default or loaded) spec as a commented TOML file."
    ),
    out: list[Path] = typer.Option([], "--out", "-o", help=_OUT_HELP_BOARD),
    truth_csv: Path | None = typer.Option(
        None, "--truth-csv", help="Write the CAD truth faces table (one row per block top face) as CSV."
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing output files."),
    tolerance_mm: float = typer.Option(
        0.01, "--tolerance-mm", help="STL/3MF: largest distance between the exact surface and its triangles, mm."
    ),
    layer_height_mm: float | None = typer.Option(
        None, "--layer-height-mm", help="Check every height is a multiple of this printer layer height, mm."
    ),
) -> None:
    """Export the stepped test board (seed 001 §3.1): STEP/STL, a 1:1 sheet, its spec and CAD truth."""
    from dataclasses import replace

    from targets import BoardSpec, board_truth, export

    board = BoardSpec.from_toml(spec) if spec is not None else BoardSpec()
    if layer_height_mm is not None:
        board = replace(board, layer_height_mm=layer_height_mm)
    if write_spec is None and not out and truth_csv is None:
        raise ValueError(
            "board: nothing to do; give --out FILE (.step/.stl/.svg/.pdf/.dxf), --write-spec FILE or --truth-csv FILE"
        )
    _check_suffixes(out, tolerance_mm)
    _check_board_size(board, out)
    outputs = [*out, *(p for p in (write_spec, truth_csv) if p is not None)]
    _check_outputs(spec, outputs)
    for target in outputs:
        _prepare(target, overwrite)  # refuse before spending time on the build
    if write_spec is not None:
        path = board.to_toml(_prepare(write_spec, overwrite), overwrite=overwrite)
        typer.echo(f"wrote board spec   {path}")
    n_blocks = board.n_rows * board.n_cols
    if n_blocks > MESH_STL_BLOCKS:
        _stage(f"{n_blocks} blocks: computing the exact mesh (estimate {_duration(_MESH_S_PER_BLOCK * n_blocks)})")
    t0 = time.perf_counter()
    truth = board_truth(board)
    if n_blocks > MESH_STL_BLOCKS:
        _stage(f"mesh of {len(truth.triangles)} triangles done in {_duration(time.perf_counter() - t0)}")
        for target in [p for p in out if Path(p).suffix.lower() == ".stl"]:
            _stage(f"writing {target}")
            path = _write_mesh_stl(target, truth.vertices_mm, truth.triangles, overwrite)
            typer.echo(f"wrote board mesh   {path}  ({len(truth.triangles)} triangles, exact)")
        out = [p for p in out if Path(p).suffix.lower() != ".stl"]
    if truth_csv is not None:
        path = _write_truth_csv(truth.faces, truth_csv, overwrite)
        typer.echo(f"wrote CAD truth    {path}  ({len(truth.faces)} faces)")
    for target in [p for p in out if Path(p).suffix.lower() in _DRAWING_SUFFIXES]:
        path = export(board, _prepare(target, overwrite), overwrite=overwrite)
        typer.echo(f"wrote board sheet  {path}")
    out = [p for p in out if Path(p).suffix.lower() not in _DRAWING_SUFFIXES]
    if out:
        import cadquery  # noqa: F401  (imported here so the build time below is the build's)

        from targets import board_solid

        if n_blocks > MESH_STL_BLOCKS:
            estimate = _FUSE_S_AT_400 * (n_blocks / 400.0) ** _FUSE_EXPONENT
            _stage(f"building the CAD solid of {n_blocks} blocks (estimate {_duration(estimate)})")
        t0 = time.perf_counter()
        solid = board_solid(board)
        bb = solid.BoundingBox()
        typer.echo(
            f"board {board.n_rows} x {board.n_cols} blocks: volume {solid.Volume():.1f} mm^3 "
            f"(closed form {truth.volume_mm3:.1f}), bounding box {bb.xlen:g} x {bb.ylen:g} x "
            f"{bb.zlen:g} mm, heights {truth.faces['height_mm'].min():g}-"
            f"{truth.faces['height_mm'].max():g} mm above the plate top "
            f"(built in {time.perf_counter() - t0:.2f} s)"
        )
        for target in out:
            path = export(solid, _prepare(target, overwrite), overwrite=overwrite, tolerance_mm=tolerance_mm)
            typer.echo(f"wrote board        {path}")


def target_cmd(
    spec: Path | None = typer.Option(
        None,
        "--spec",
        help="Circle-grid spec TOML with a \\[circle_grid] table; grid options given too override it.",
    ),
    rows: int | None = typer.Option(None, "--rows", help="Number of dot rows (along y)."),
    cols: int | None = typer.Option(None, "--cols", help="Number of dot columns (along x)."),
    pitch_mm: float | None = typer.Option(None, "--pitch-mm", help="Dot centre spacing, mm."),
    dot_mm: float | None = typer.Option(None, "--dot-mm", help="Dot diameter, mm."),
    mark: str | None = typer.Option(
        None, "--mark", help="Orientation mark: 'large' (one larger dot) or 'missing' (one dot left out)."
    ),
    dot_style: str | None = typer.Option(
        None,
        "--dot-style",
        help="Solid: 'raised' (one body), 'separate' (dots as own bodies) or 'inlaid' (flush inlay).",
    ),
    write_spec: Path | None = typer.Option(
        None, "--write-spec", help="Write the resulting spec as a commented TOML file."
    ),
    out: list[Path] = typer.Option([], "--out", "-o", help=_OUT_HELP_TARGET),
    truth_csv: Path | None = typer.Option(
        None, "--truth-csv", help="Write the dot centres (target frame) with grid indices as CSV."
    ),
    split_bodies: bool = typer.Option(
        False,
        "--split-bodies",
        help="STEP/STL: write the plate and the dots as two files <stem>_plate / <stem>_dots "
        "(two-material printing; needs --dot-style separate or inlaid).",
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing output files."),
    tolerance_mm: float = typer.Option(
        0.01, "--tolerance-mm", help="STL/3MF: largest distance between the exact surface and its triangles, mm."
    ),
    page: str = typer.Option(
        "auto",
        "--page",
        help="Drawings: 'auto' (smallest A sheet that fits), 'fit', A4, A3, letter, A4-landscape, ...",
    ),
    propose: bool = typer.Option(
        False,
        "--propose",
        help="Propose dot size, pitch and count for --distance-mm and the camera; "
        "with --out, write the proposed target(s).",
    ),
    distance_mm: str = typer.Option(
        "300,600", "--distance-mm", help="--propose: near,far object distance from the main lens, mm."
    ),
    focal_length_mm: float | None = typer.Option(
        None,
        "--focal-length-mm",
        help="--propose: main-lens focal length, mm (default: the suite's default camera).",
    ),
    pixel_size_mm: float | None = typer.Option(
        None, "--pixel-size-mm", help="--propose: sensor pixel pitch, mm (default: the default camera)."
    ),
    sensor_px: str | None = typer.Option(
        None, "--sensor-px", help="--propose: sensor width,height in pixels (default: the default camera)."
    ),
    effective_resolution: float = typer.Option(
        0.5,
        "--effective-resolution",
        help="--propose: resolution of the detection image relative to the sensor per axis "
        "(0.5 Raytrix total focus; 1 conventional camera).",
    ),
    min_dot_px: float = typer.Option(
        10.0, "--min-dot-px", help="--propose: smallest dot diameter in effective pixels at the far distance."
    ),
    fill_fraction: float = typer.Option(
        0.6,
        "--fill-fraction",
        help="--propose: largest image fraction the dot field may span at the near distance.",
    ),
) -> None:
    """Export a circle-grid calibration target (seed 001 §2.5): solid, 1:1 drawing, spec, truth."""
    overrides = {
        k: v
        for k, v in {
            "rows": rows,
            "cols": cols,
            "pitch_mm": pitch_mm,
            "dot_diameter_mm": dot_mm,
            "mark": mark,
            "dot_style": dot_style,
        }.items()
        if v is not None
    }
    sized = [
        flag
        for flag, value in (("--rows", rows), ("--cols", cols), ("--pitch-mm", pitch_mm), ("--dot-mm", dot_mm))
        if value is not None
    ]
    camera = {
        "distance_mm": distance_mm,
        "focal_length_mm": focal_length_mm,
        "pixel_size_mm": pixel_size_mm,
        "sensor_px": sensor_px,
        "effective_resolution": effective_resolution,
        "min_dot_px": min_dot_px,
        "fill_fraction": fill_fraction,
    }
    _check_proposal_numbers(focal_length_mm, pixel_size_mm, effective_resolution, min_dot_px, fill_fraction)
    specs = _target_specs(spec, overrides, camera if propose else None, sized)
    for _tag, grid in specs:
        if grid.rows * grid.cols > MAX_TARGET_DOTS:
            raise ValueError(
                f"--rows x --cols: at most {MAX_TARGET_DOTS} dots per grid, got {grid.rows} x {grid.cols} = "
                f"{grid.rows * grid.cols}"
            )
    if not propose and write_spec is None and not out and truth_csv is None:
        raise ValueError(
            "target: nothing to do; give --out FILE (.step/.stl/.svg/.pdf/.dxf), --write-spec "
            "FILE, --truth-csv FILE or --propose"
        )
    _check_suffixes(out, tolerance_mm)
    outputs = [*out, *(p for p in (write_spec, truth_csv) if p is not None)]
    _check_outputs(spec, outputs)
    drawings = _prepare_target_outputs(specs, out, outputs, split_bodies=split_bodies, page=page, overwrite=overwrite)
    for tag, grid in specs:
        _write_target(
            tag,
            grid,
            drawings,
            out,
            write_spec=write_spec,
            truth_csv=truth_csv,
            split_bodies=split_bodies,
            overwrite=overwrite,
            tolerance_mm=tolerance_mm,
        )


_SOLID_SPLIT_SUFFIXES = (".step", ".stp", ".stl")


def _check_proposal_numbers(focal_length_mm, pixel_size_mm, effective_resolution, min_dot_px, fill_fraction) -> None:
    """The --propose camera numbers, checked whether or not --propose is given (a bad one is a typo either way)."""
    for flag, value in (
        ("--focal-length-mm", focal_length_mm),
        ("--pixel-size-mm", pixel_size_mm),
        ("--effective-resolution", effective_resolution),
        ("--min-dot-px", min_dot_px),
    ):
        if value is not None and not value > 0:
            raise ValueError(f"{flag}: expected a number > 0, got {value:g}")
    if not 0 < fill_fraction <= 1:
        raise ValueError(f"--fill-fraction: expected a fraction in (0, 1], got {fill_fraction:g}")


def _target_specs(spec: Path | None, overrides: dict, propose: dict | None, sized: list[str]) -> list[tuple[str, Any]]:
    """The grids to write, each with its file-name tag: one from spec + options, or the proposed set.

    With ``propose``, the size options given (``sized``, flag names) are refused: it chooses them.
    """
    from targets import CircleGridSpec

    base = CircleGridSpec.from_toml(spec).to_dict() if spec is not None else {}
    if propose is None:
        return [("", CircleGridSpec.from_dict({**base, **overrides}))]
    if sized:
        raise ValueError(
            f"{'/'.join(sized)}: --propose chooses the grid size itself; drop {'/'.join(sized)} or --propose"
        )
    return _propose(
        propose["distance_mm"],
        propose["focal_length_mm"],
        propose["pixel_size_mm"],
        propose["sensor_px"],
        propose["effective_resolution"],
        propose["min_dot_px"],
        propose["fill_fraction"],
        {k: v for k, v in {**base, **overrides}.items() if k not in _SIZE_KEYS},
    )


def _prepare_target_outputs(
    specs: list[tuple[str, Any]],
    out: list[Path],
    outputs: list[Path],
    *,
    split_bodies: bool,
    page: str,
    overwrite: bool,
) -> dict[str, Any]:
    """Refuse bad outputs before any file is written; returns the 1:1 drawing of each grid by tag.

    The drawing is laid out once per grid here, so a bad or too-small ``--page`` is refused up front.
    """
    drawings = {}
    for tag, grid in specs:
        if split_bodies and grid.dot_style == "raised":
            raise ValueError("--split-bodies: raised dots are fused into one body; use --dot-style separate or inlaid")
        if any(Path(p).suffix.lower() in _DRAWING_SUFFIXES for p in out):
            from targets import circle_grid_drawing

            drawings[tag] = circle_grid_drawing(grid, page=page)
        for target in outputs:
            target = _tagged(target, tag)
            if split_bodies and target.suffix.lower() in _SOLID_SPLIT_SUFFIXES:
                _prepare(_tagged(target, "plate"), overwrite)
                _prepare(_tagged(target, "dots"), overwrite)
            else:
                _prepare(target, overwrite)
    return drawings


def _write_target(
    tag: str,
    grid: Any,
    drawings: dict[str, Any],
    out: list[Path],
    *,
    write_spec: Path | None,
    truth_csv: Path | None,
    split_bodies: bool,
    overwrite: bool,
    tolerance_mm: float,
) -> None:
    """One grid's spec, dot centres, solids and drawings, each file name tagged with ``tag``."""
    from targets import circle_grid_truth, export

    truth = circle_grid_truth(grid)
    typer.echo(
        f"circle grid {grid.rows} x {grid.cols}: pitch {grid.pitch_mm:g} mm, dots {grid.dot_diameter_mm:g} mm, "
        f"{truth.dots.shape[0]} dots, mark {grid.mark} at r{grid.mark_row}c{grid.mark_col}, plate "
        f"{grid.plate_size_mm[0]:g} x {grid.plate_size_mm[1]:g} mm" + (f"  [{tag}]" if tag else "")
    )
    if write_spec is not None:
        path = grid.to_toml(_prepare(_tagged(write_spec, tag), overwrite), overwrite=overwrite)
        typer.echo(f"wrote target spec  {path}")
    if truth_csv is not None:
        path = _write_truth_csv(truth.dots, _tagged(truth_csv, tag), overwrite)
        typer.echo(f"wrote dot centres  {path}  ({len(truth.dots)} dots)")
    bodies = None
    for target in out:
        target = _tagged(target, tag)
        if split_bodies and target.suffix.lower() in _SOLID_SPLIT_SUFFIXES:
            from targets import circle_grid_bodies

            bodies = circle_grid_bodies(grid) if bodies is None else bodies
            for name, body in bodies.items():
                path = export(
                    body,
                    _prepare(_tagged(target, name), overwrite),
                    overwrite=overwrite,
                    tolerance_mm=tolerance_mm,
                )
                typer.echo(f"wrote target {name:<5s} {path}")
            continue
        obj = drawings[tag] if target.suffix.lower() in _DRAWING_SUFFIXES else grid
        path = export(obj, _prepare(target, overwrite), overwrite=overwrite, tolerance_mm=tolerance_mm)
        typer.echo(f"wrote target       {path}")


def _tagged(path: Path, tag: str) -> Path:
    path = Path(path)
    return path if not tag else path.with_name(f"{path.stem}_{tag}{path.suffix}")


def _propose(
    distance_mm, focal_length_mm, pixel_size_mm, sensor_px, effective_resolution, min_dot_px, fill_fraction, spec_kwargs
):
    from targets import propose_circle_grid_set

    dist = parse_float_list(distance_mm, "--distance-mm")
    if dist.size != 2:
        raise ValueError(f"--distance-mm: expected near,far (two numbers), got {distance_mm!r}")
    if None in (focal_length_mm, pixel_size_mm, sensor_px):
        try:
            from plenoptic import default_camera
        except ImportError:  # pragma: no cover - plenoptic is part of the distribution
            raise ValueError(
                "--propose: give --focal-length-mm, --pixel-size-mm and --sensor-px (no default camera available)"
            ) from None
        cam = default_camera()
        focal_length_mm = cam.focal_length_mm if focal_length_mm is None else focal_length_mm
        pixel_size_mm = cam.pixel_size_mm if pixel_size_mm is None else pixel_size_mm
        sensor = tuple(float(v) for v in cam.sensor_size_px) if sensor_px is None else None
    if sensor_px is not None:
        parsed = parse_float_list(sensor_px, "--sensor-px")
        if parsed.size != 2:
            raise ValueError(f"--sensor-px: expected width,height, got {sensor_px!r}")
        sensor = (float(parsed[0]), float(parsed[1]))
    proposals = propose_circle_grid_set(
        float(dist[0]),
        float(dist[1]),
        focal_length_mm=float(focal_length_mm),
        pixel_size_mm=float(pixel_size_mm),
        sensor_size_px=sensor,
        effective_resolution=effective_resolution,
        min_dot_px=min_dot_px,
        fill_fraction=fill_fraction,
        **spec_kwargs,
    )
    typer.echo(
        f"camera: f = {focal_length_mm:g} mm, {sensor[0]:g} x {sensor[1]:g} px of {pixel_size_mm * 1000:g} um, "
        f"detection at {effective_resolution:g} x sensor resolution, dots >= {min_dot_px:g} px"
    )
    if len(proposals) > 1:
        typer.echo(f"one target cannot serve {dist[0]:g}-{dist[1]:g} mm: {len(proposals)} targets proposed")
    out = []
    for p in proposals:
        s = p.spec
        typer.echo(
            f"\n{p.near_mm:g}-{p.far_mm:g} mm: {s.rows} x {s.cols} dots of {s.dot_diameter_mm:g} mm, pitch "
            f"{s.pitch_mm:g} mm (plate {s.plate_size_mm[0]:g} x {s.plate_size_mm[1]:g} mm)"
        )
        fmt = {
            "distance_mm": "{:.0f}".format,
            "magnification": "{:.4f}".format,
            "dot_px": "{:.1f}".format,
            "pitch_px": "{:.1f}".format,
            "grid_width_fraction": "{:.2f}".format,
            "grid_height_fraction": "{:.2f}".format,
        }
        typer.echo(p.table.to_string(index=False, formatters=fmt))
        for note in p.notes:
            typer.echo(f"note: {note}")
        tag = "" if len(proposals) == 1 else f"{p.near_mm:.0f}-{p.far_mm:.0f}mm"
        out.append((tag, s))
    typer.echo("")
    return out


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {
    "board": board_cmd,
    "target": target_cmd,
}
