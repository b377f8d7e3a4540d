"""CLI: camera files, simulated circle-grid observations and metric calibration (seed 001 §2.5, §3.3)."""

from __future__ import annotations

import math
from pathlib import Path

import typer


def _camera(path: Path | None):
    from plenoptic import ProjectionModel, default_camera

    return default_camera() if path is None else ProjectionModel.from_toml(path)


def _refuse_inputs_as_outputs(inputs: dict[str, Path | None], outputs: dict[str, Path | None]) -> None:
    """Never write over an input file, nor write two outputs to one file (even with --overwrite)."""
    seen = {Path(p).resolve(): f"{name} input" for name, p in inputs.items() if p is not None}
    for name, p in outputs.items():
        if p is None:
            continue
        key = Path(p).resolve()
        if key in seen:
            raise ValueError(f"{name}: {p} is also the {seen[key]}; refusing to write over it")
        seen[key] = f"{name} output"


def _format_table(df, float_format: str = "{:.6g}") -> str:
    return df.to_string(index=False, float_format=lambda x: float_format.format(x))


def camera_cmd(
    camera: Path | None = typer.Option(
        None, "--camera", help="Camera TOML to describe (default: the suite's default camera)."
    ),
    write_spec: Path | None = typer.Option(
        None, "--write-spec", help="Write the camera (default camera unless --camera) as a TOML file to start from."
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing --write-spec file."),
) -> None:
    """Describe a plenoptic camera model (or write a camera file to start from)."""
    _refuse_inputs_as_outputs({"--camera": camera}, {"--write-spec": write_spec})
    model = _camera(camera)
    if write_spec is not None:
        model.to_toml(write_spec, overwrite=overwrite)
        typer.echo(f"wrote {write_spec}")
        return
    typer.echo(f"focal length f_L            {model.focal_length_mm:.6g} mm")
    typer.echo(f"focus distance T_L          {model.focus_distance_mm:.6g} mm")
    typer.echo(f"image distance B_L (2.16)   {model.image_distance_mm:.6g} mm")
    typer.echo(f"MLA-sensor distance B       {model.mla_sensor_distance_mm:.6g} mm")
    w, h = model.sensor_size_px
    typer.echo(f"sensor                      {w} x {h} px of {model.pixel_size_mm * 1000:.4g} um")
    typer.echo(
        f"v = {model.min_virtual_depth:g} (far limit) at    {float(model.object_distance_from_virtual_depth_mm(model.min_virtual_depth)):.6g} mm"
    )
    typer.echo(f"optional terms              {', '.join(model.active_terms) or 'none'}")
    for d in (400.0, 450.0, 750.0, 1000.0):
        v = float(model.virtual_depth_from_object_distance(d))
        typer.echo(
            f"  v at {d:6.0f} mm           {v:.4g}" + ("" if v >= model.min_virtual_depth else "  (not measurable)")
        )


#: Limits of ``simulate-observations`` (a larger run takes hours in ``calibrate``).
MAX_OBSERVATION_POSES = 1000
MAX_GRID_DOTS = 10_000
#: Most poses ``calibrate`` takes: its time and memory grow linearly with them (fitted here: about
#: 0.13 s and 1 MB per pose of 77 dots on a loaded 2-core machine), so 10^5 poses would take
#: hours and gigabytes. Two thousand poses are ~4 min; far more than a calibration needs.
MAX_CALIBRATION_POSES = 2000
#: Above this many poses ``calibrate`` prints what it fits and an estimate of the time.
PROGRESS_POSES = 100
_S_PER_POSE = 0.13


def _count_poses(observations: Path) -> int | None:
    """Poses in an observation CSV (its ``pose`` column), or None when that cannot be told cheaply."""
    import pandas as pd

    try:
        return int(pd.read_csv(observations, usecols=["pose"])["pose"].nunique())
    except (ValueError, OSError, UnicodeDecodeError):
        return None  # the calibration's own reader says what is wrong with the file


def _check_pose_count(observations: Path) -> int | None:
    n = _count_poses(observations)
    if n is not None and n > MAX_CALIBRATION_POSES:
        raise ValueError(
            f"OBSERVATIONS: {observations} holds {n} poses; the limit is {MAX_CALIBRATION_POSES} "
            f"(about {_S_PER_POSE * n / 3600:.2g} h and {n / 1000:.3g} GB for this file); "
            "calibrate from a subset of the poses"
        )
    return n


def simulate_cmd(
    out: Path = typer.Argument(
        ..., help="Observation CSV to write (pose,point,x_px,y_px,v,grid_x_mm,grid_y_mm + true values)."
    ),
    camera: Path | None = typer.Option(
        None, "--camera", help="True camera TOML (default: the suite's default camera)."
    ),
    poses: int = typer.Option(12, "--poses", help="Number of target images (poses)."),
    rows: int = typer.Option(7, "--rows", help="Dot rows of the circle grid."),
    cols: int = typer.Option(11, "--cols", help="Dot columns of the circle grid."),
    pitch_mm: float = typer.Option(15.0, "--pitch-mm", help="Dot pitch of the grid (mm)."),
    distance_range: str | None = typer.Option(
        None, "--distance-range", help="near,far target distances in mm (default: 0.4-0.95 x the v = 2 distance)."
    ),
    max_tilt_deg: float = typer.Option(25.0, "--max-tilt-deg", help="Largest target tilt (degrees)."),
    sigma_px: float = typer.Option(0.1, "--sigma-px", help="Dot-centre noise (px)."),
    sigma_v: float = typer.Option(0.01, "--sigma-v", help="Virtual-depth noise at v = 2, scaled by (v/2)^2."),
    seed: int = typer.Option(0, "--seed", help="Random seed (poses and noise)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing OUT file."),
) -> None:
    """Simulate circle-grid observations through a camera, for trying `plenometry calibrate`."""
    from plenoptic import (
        CalibrationError,
        planar_grid_mm,
        simulate_observations,
        target_poses,
        write_observations,
    )
    from reports.cli.common import parse_float_list

    _refuse_inputs_as_outputs({"--camera": camera}, {"OUT": out})
    if Path(out).suffix.lower() != ".csv":
        raise CalibrationError(f"OUT: expected a .csv file name for the observation table, got {str(out)!r}")
    if poses < 1 or poses > MAX_OBSERVATION_POSES:
        raise CalibrationError(f"--poses: expected 1..{MAX_OBSERVATION_POSES} target images, got {poses}")
    if rows * cols > MAX_GRID_DOTS:
        raise CalibrationError(
            f"--rows x --cols: at most {MAX_GRID_DOTS} dots per target image, got {rows} x {cols} = {rows * cols}"
        )
    model = _camera(camera)
    rng = None if distance_range is None else tuple(parse_float_list(distance_range, "--distance-range"))
    if rng is not None and len(rng) != 2:
        raise CalibrationError(f"--distance-range: expected near,far, got {distance_range!r}")
    grid = planar_grid_mm(rows, cols, pitch_mm)
    T = target_poses(poses, model=model, distance_range_mm=rng, max_tilt_rad=math.radians(max_tilt_deg), rng=seed)
    obs = simulate_observations(model, grid, T, sigma_px=sigma_px, sigma_v=sigma_v, rng=seed + 1)
    if len(obs) == 0:
        raise CalibrationError(
            f"--distance-range: no dot of any pose is measurable (given {distance_range}); the far limit of the "
            f"measuring range (v = {model.min_virtual_depth:g}) is at "
            f"{float(model.object_distance_from_virtual_depth_mm(model.min_virtual_depth)):.0f} mm; omit "
            "--distance-range for the default"
        )
    write_observations(obs, out, overwrite=overwrite)
    typer.echo(f"wrote {out}: {len(obs)} dots in {obs['pose'].nunique()} poses")


def calibrate_cmd(
    observations: Path | None = typer.Argument(
        None,
        help="Observation CSV: pose,point,x_px,y_px,v,grid_x_mm,grid_y_mm (extra columns ignored); or use --images.",
    ),
    images: Path | None = typer.Option(
        None,
        "--images",
        help="Directory of circle-grid images <name>.png/.tif with depth maps <name>_depth.tif/.png/.npy/.pfm: "
        "detect first (writes <out stem>_observations.csv and overlays beside --out).",
    ),
    grid: Path | None = typer.Option(None, "--grid", help="Circle-grid spec TOML, with --images."),
    polarity: str = typer.Option("dark", "--polarity", help="With --images: dark or light dots."),
    camera: Path = typer.Option(
        ...,
        "--camera",
        help="Nominal camera TOML: initial values and sensor data (`plenometry camera --write-spec` makes one).",
    ),
    out: Path = typer.Option(..., "--out", help="Calibrated camera TOML to write."),
    terms: str = typer.Option(
        "auto", "--terms", help="Optional terms: auto | all | none | comma list of tilt,shift,k1,k2,d1,d2,dd."
    ),
    loss: str = typer.Option("linear", "--loss", help="least-squares loss: linear, soft_l1, huber, cauchy, arctan."),
    f_scale: float = typer.Option(3.0, "--f-scale", help="Robust-loss scale in noise standard deviations."),
    sigma_px: float = typer.Option(0.1, "--sigma-px", help="Assumed dot-centre noise (px) for the weighting."),
    sigma_v: float = typer.Option(0.01, "--sigma-v", help="Assumed virtual-depth noise at v = 2 (scaled by (v/2)^2)."),
    weights: str = typer.Option(
        "propagated", "--weights", help="propagated (noise-weighted, ML) or none (plain Euclidean mm)."
    ),
    residuals: Path | None = typer.Option(None, "--residuals", help="Also write the per-dot residuals as CSV."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing output files."),
) -> None:
    """Calibrate the projection model from circle-grid observations; print the Raytrix figures."""
    from plenoptic import ProjectionModel, calibrate, write_observations

    if (observations is None) == (images is None):
        raise ValueError("calibrate: give either an OBSERVATIONS file or --images DIR (with --grid)")
    if images is not None and grid is None:
        raise ValueError("--grid: required with --images (the circle-grid spec TOML)")
    if grid is not None and images is None:
        raise ValueError("--grid: only with --images (an observation file carries the grid coordinates)")
    from reports.cli.common import check_output_path

    check_output_path(out, "--out")
    check_output_path(residuals, "--residuals")
    _refuse_inputs_as_outputs(
        {"OBSERVATIONS": observations, "--camera": camera, "--grid": grid}, {"--out": out, "--residuals": residuals}
    )
    nominal = ProjectionModel.from_toml(camera)
    for p in (out, residuals):
        if p is not None and p.exists() and not overwrite:
            raise FileExistsError(f"{p}: output exists; pass --overwrite to replace it")
    if images is not None:
        observations = _detect_for_calibration(images, grid, out, nominal, polarity, overwrite)
    n_poses = _check_pose_count(observations)
    if n_poses is not None and n_poses > PROGRESS_POSES:
        typer.echo(f"calibrate: fitting {n_poses} poses (estimate {_S_PER_POSE * n_poses:.0f} s) ...", err=True)
    result = calibrate(
        observations,
        nominal,
        terms=terms,
        loss=loss,
        f_scale=f_scale,
        weights=weights,
        sigma_px=sigma_px,
        sigma_v=sigma_v,
    )
    result.model.to_toml(
        out,
        overwrite=overwrite,
        calibration_info=result.calibration_info(str(observations)),
        covariance=result.parameter_covariance(),
    )
    if residuals is not None:
        write_observations(result.residuals, residuals, overwrite=overwrite)
    typer.echo(
        f"calibrated {result.n_points} dots in {result.n_poses} poses ({result.n_dropped} dropped); terms: {', '.join(result.terms) or 'none'}"
    )
    typer.echo("")
    typer.echo("quality (Raytrix figures, Euclidean distance model point - grid point)")
    typer.echo(f"  mean distance       {result.mean_distance_mm:.4g} mm")
    typer.echo(f"  std deviation       {result.std_distance_mm:.4g} mm")
    typer.echo(f"  max distance        {result.max_distance_mm:.4g} mm")
    verdict = "good (max < 10 x mean)" if result.max_below_10_mean else "BAD: max >= 10 x mean (outliers?)"
    typer.echo(f"  verdict             {verdict}")
    typer.echo(f"  reduced chi^2       {result.reduced_chi2:.4g}  (1 = noise as assumed by --sigma-px/--sigma-v)")
    typer.echo("")
    typer.echo("parameters")
    typer.echo(_format_table(result.parameters))
    corr = result.correlation
    names = list(corr.columns)
    strong = [
        (names[i], names[j], corr.iat[i, j])
        for i in range(len(names))
        for j in range(i + 1, len(names))
        if abs(corr.iat[i, j]) > 0.99
    ]
    if strong:
        typer.echo("strongly correlated (|r| > 0.99): " + "; ".join(f"{a}/{b} {r:+.4f}" for a, b, r in strong))
    typer.echo("")
    typer.echo("term decisions")
    cols = ["term", "kept", "delta_rss", "delta_bic", "wald_p", "reason"]
    typer.echo(_format_table(result.decision[cols], "{:.4g}"))
    typer.echo("")
    typer.echo(f"wrote {out}")


def _detect_for_calibration(images: Path, grid: Path, out: Path, nominal, polarity: str, overwrite: bool) -> Path:
    """Run ``plenometry detect`` on a directory of images; returns the observation CSV written."""
    from reports.workflows import detect_images, find_calibration_images
    from targets import CircleGridSpec

    paths, maps = find_calibration_images(images)
    missing = [p.name for p, m in zip(paths, maps) if m is None]
    if missing:
        raise ValueError(
            f"--images: no depth map for {', '.join(missing[:5])}; calibration needs <name>_depth.<tif|png|npy|pfm> "
            "beside each image"
        )
    obs_path = out.with_name(out.stem + "_observations.csv")

    def _skipped(source: str, stage: str, error: str) -> None:
        typer.echo(f"skipped {source}: {stage}: {error}", err=True)

    result = detect_images(
        paths,
        CircleGridSpec.from_toml(grid),
        depth_maps=maps,
        out=obs_path,
        polarity=polarity,
        camera=nominal,
        overwrite=overwrite,
        on_skipped=_skipped,
    )
    typer.echo(
        f"detected {len(result.observations)} dots with depth in {result.n_ok} image(s) ({result.n_skipped} skipped); "
        f"wrote {obs_path}"
    )
    return obs_path


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {
    "camera": camera_cmd,
    "simulate-observations": simulate_cmd,
    "calibrate": calibrate_cmd,
}
