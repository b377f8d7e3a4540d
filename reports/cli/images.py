"""CLI: a camera's native files in — ``detect`` (circle-grid images → observations) and
``project`` (virtual-depth maps → metric clouds)."""

from __future__ import annotations

from pathlib import Path

import typer

from reports.cli.common import check_int_range


def _grid(path: Path):
    from targets import CircleGridSpec

    return CircleGridSpec.from_toml(path)


def _skipped(source: str, stage: str, error: str) -> None:
    typer.echo(f"skipped {source}: {stage}: {error}", err=True)


def _check_depth_scale(depth_scale: float | None) -> None:
    """--depth-scale of integer depth maps (v = offset + scale * raw) must be > 0; checked before any work.

    Any finite --depth-offset is meaningful (NaN and inf are refused for every option).
    """
    if depth_scale is not None and not depth_scale > 0:
        raise ValueError(f"--depth-scale: expected a number > 0, got {depth_scale:g}")


def detect_cmd(
    images: list[Path] = typer.Argument(..., help="Circle-grid images (total-focus or ordinary; PNG/TIFF, 8/16-bit)."),
    grid: Path = typer.Option(
        ..., "--grid", help="Circle-grid spec TOML ([circle_grid]; `plenometry target --write-spec`)."
    ),
    out: Path = typer.Option(..., "--out", help="Observation CSV to write (the input of `plenometry calibrate`)."),
    depth: list[Path] | None = typer.Option(
        None, "--depth", help="Virtual-depth map per image, same order (repeat the option); gives each dot its v."
    ),
    overlays: Path | None = typer.Option(
        None, "--overlays", help="Directory for the overlay PNGs (default: <out stem>_overlays/ beside --out)."
    ),
    polarity: str = typer.Option("dark", "--polarity", help="dark (dots darker than the plate) or light."),
    camera: Path | None = typer.Option(None, "--camera", help="Camera TOML: check each depth map's size and v range."),
    depth_scale: float | None = typer.Option(
        None, "--depth-scale", help="Integer depth maps: v = raw * scale + offset."
    ),
    depth_offset: float | None = typer.Option(None, "--depth-offset", help="Integer depth maps: the offset."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing outputs."),
) -> None:
    """Find the circle grid's dots and ids in IMAGE...; write the observation table and overlays."""
    from plenoptic import ProjectionModel
    from reports.workflows import detect_images

    _check_depth_scale(depth_scale)
    for d in depth or []:
        if not Path(d).is_file():
            raise ValueError(f"--depth: {d} is not a file")
    spec = _grid(grid)
    if grid.resolve() == out.resolve():
        raise ValueError(f"--out: {out} is the --grid input; refusing to write over an input")
    model = None if camera is None else ProjectionModel.from_toml(camera)
    result = detect_images(
        images,
        spec,
        depth_maps=depth or None,
        out=out,
        overlay_dir=overlays,
        polarity=polarity,
        depth_scale=depth_scale,
        depth_offset=depth_offset,
        camera=model,
        overwrite=overwrite,
        on_skipped=_skipped,
    )
    for r in result.images.itertuples(index=False):
        if r.status != "ok":
            continue
        extra = f", {r.with_depth} with depth, {r.without_depth} without (left out)" if depth else ""
        typer.echo(
            f"{Path(r.image).name}: {r.dots} dots{extra}; seen from the {r.seen_from}; rms {r.rms_residual_px:.3f} px"
        )
    if not depth:
        typer.echo("note: no --depth maps: the v column is empty; `plenometry calibrate` needs a depth per dot")
    typer.echo(f"{result.n_ok} image(s) detected, {result.n_skipped} skipped")
    typer.echo(f"wrote {result.path}")


def project_cmd(
    maps: list[str] = typer.Argument(..., help="Virtual-depth maps (TIFF/PNG/NPY/PFM), directories or quoted globs."),
    camera: Path = typer.Option(..., "--camera", help="Calibrated camera TOML (`plenometry calibrate --out`)."),
    out: Path = typer.Option(..., "--out", help="Output directory: one organised PCD per map (<stem>.pcd)."),
    pixel_stride: int = typer.Option(1, "--pixel-stride", help="Use every K-th pixel row and column."),
    depth_scale: float | None = typer.Option(
        None, "--depth-scale", help="Integer depth maps: v = raw * scale + offset."
    ),
    depth_offset: float | None = typer.Option(None, "--depth-offset", help="Integer depth maps: the offset."),
    float64: bool = typer.Option(
        False, "--float64", help="Store the points as float64 (exact round trips) instead of float32 (half the size)."
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing PCDs."),
) -> None:
    """Turn virtual-depth maps into metric point clouds through the calibrated projection model."""
    from plenoptic import ProjectionModel
    from reports.workflows import project_maps

    _check_depth_scale(depth_scale)
    check_int_range(pixel_stride, "--pixel-stride", 1, 100_000)
    if any(Path(m).resolve() == camera.resolve() for m in maps):
        raise ValueError(f"MAP: {camera} is the --camera file")
    model = ProjectionModel.from_toml(camera)
    result = project_maps(
        maps,
        model,
        out,
        pixel_stride=pixel_stride,
        depth_scale=depth_scale,
        depth_offset=depth_offset,
        pcd_dtype="f8" if float64 else "f4",
        overwrite=overwrite,
        on_skipped=_skipped,
    )
    for r in result.table.itertuples(index=False):
        if r.status != "ok":
            continue
        typer.echo(
            f"{Path(r.map).name} -> {Path(r.pcd).name} ({r.width} x {r.height}): {r.ok} points; no depth {r.no_depth}, "
            f"below v_min {r.below_v_min}, outside the sensor {r.outside_sensor}, behind the lens {r.behind_lens}"
        )
    typer.echo(f"{result.n_ok} map(s) projected, {result.n_skipped} skipped")
    typer.echo(str(out))


def demo_files_cmd(
    out: Path = typer.Option(Path("demo-files-output"), "--out", help="Output directory (new or empty)."),
    distances: str = typer.Option("450,750", "--distances", help="Comma-separated working distances, mm."),
    acquisitions: int = typer.Option(3, "--acquisitions", help="Board depth maps per distance."),
    calibration_poses: int = typer.Option(8, "--calibration-poses", help="Circle-grid shots per distance."),
    terms: str = typer.Option("none", "--terms", help="Calibration terms: none | auto | all | list."),
    seed: int = typer.Option(2021, "--seed", help="Root seed."),
    pixel_stride: int = typer.Option(1, "--pixel-stride", help="Board ray casting and projection stride."),
    quiet: bool = typer.Option(False, "--quiet", help="Print only the report path."),
) -> None:
    """The demo on a camera's files: simulated images and depth maps -> detect -> calibrate -> project -> assess."""
    from reports.cli.camera import MAX_OBSERVATION_POSES
    from reports.cli.common import parse_float_list
    from reports.workflows import run_file_demo

    check_int_range(acquisitions, "--acquisitions", 1, 1000)
    check_int_range(calibration_poses, "--calibration-poses", 1, MAX_OBSERVATION_POSES)
    check_int_range(pixel_stride, "--pixel-stride", 1, 100_000)

    def _progress(stage: str, done: int, total: int) -> None:
        if not quiet:
            typer.echo(f"{stage}: {done + 1}/{total}", err=True)

    result = run_file_demo(
        out,
        distances_mm=tuple(float(d) for d in parse_float_list(distances, "--distances")),
        acquisitions=acquisitions,
        calibration_poses=calibration_poses,
        terms=terms,
        seed=seed,
        pixel_stride=pixel_stride,
        progress=_progress,
        on_skipped=_skipped,
    )
    if not quiet:
        for dist, q in result.calibration_mean_distance_mm.items():
            typer.echo(
                f"{dist:g} mm: calibration from {result.calibrations[dist].parent.name} images, mean distance {q:.4g} mm"
            )
        typer.echo(f"{result.n_calibration_images} circle-grid images, {result.n_acquisitions} board depth maps")
    typer.echo(str(result.report_path))


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {
    "detect": detect_cmd,
    "project": project_cmd,
    "demo-files": demo_files_cmd,
}
