"""``plenometry simulate``: capture the CAD board with the simulated plenoptic camera.

Writes one PCD per acquisition (camera frame, mm) and ``manifest.json`` (true poses, camera,
calibration, seeds) — what a camera's software export looks like (seed 001 §3.4).
"""

from __future__ import annotations

from pathlib import Path

import typer

from reports.cli.common import given_on_command_line, refuse_write_spec_over_spec


def simulate_cmd(
    ctx: typer.Context,
    out: Path | None = typer.Option(
        None, "--out", help="Output directory for the PCD files and manifest.json (required unless --write-spec)."
    ),
    distance_mm: float | None = typer.Option(
        None,
        "--distance-mm",
        help="Main lens to board (plate-top centre) distance, mm (required, here or in --spec).",
    ),
    count: int = typer.Option(1, "--count", help="Number of acquisitions."),
    board: Path | None = typer.Option(
        None, "--board", help="Board spec TOML (\\[board] table); default: the thesis board."
    ),
    camera: Path | None = typer.Option(
        None,
        "--camera",
        help="Camera TOML (\\[camera] table) of the true optics; default: the thesis scene's camera (the default "
        "camera with its lens depth distortion).",
    ),
    sigma_px: float | None = typer.Option(
        None,
        "--sigma-px",
        help="Parallax noise, px (seed 001 eq. 2.8); default: the thesis scene's. 0 = no depth noise.",
    ),
    noise_floor_mm: float | None = typer.Option(
        None,
        "--noise-floor-mm",
        help="Extra noise along the ray, mm; default: the thesis scene's (0 when --sigma-px 0).",
    ),
    correlated_noise_mm: float | None = typer.Option(
        None,
        "--correlated-noise-mm",
        help="Depth noise correlated over a micro-lens footprint, mm; default: the thesis scene's (0 when --sigma-px 0).",
    ),
    dropout: float | None = typer.Option(
        None,
        "--dropout",
        help="Fraction of the surface with no depth (low contrast), 0..1; default: the thesis scene's.",
    ),
    micro_lens_px: float = typer.Option(
        23.0, "--micro-lens-px", help="Micro-lens diameter D, px (baseline steps, seed 001 §2.3)."
    ),
    calibration: str = typer.Option(
        "auto",
        "--calibration",
        help="Model the camera converts with: calibrated (circle-grid calibration, error propagates), true, "
        "perturbed, or auto (= true when --sigma-px 0, else calibrated).",
    ),
    calibration_sigma_px: float = typer.Option(
        0.3, "--calibration-sigma-px", help="Dot-centre detection noise of the calibration images, px."
    ),
    calibration_terms: str | None = typer.Option(
        None,
        "--calibration-terms",
        help="Optional model terms the calibration may fit: none, auto, all or a list (tilt,shift,k1,k2,d1,d2,dd); "
        "default: the thesis scene's (none).",
    ),
    perturb: str = typer.Option(
        "mla_sensor_distance_mm=0.01",
        "--perturb",
        help="With --calibration perturbed: FIELD=RELATIVE_CHANGE[,FIELD=...] of the camera model.",
    ),
    tilt_x_deg: float = typer.Option(0.0, "--tilt-x-deg", help="Board tilt about its x axis, degrees."),
    tilt_y_deg: float = typer.Option(0.0, "--tilt-y-deg", help="Board tilt about its y axis, degrees."),
    pose_jitter_mm: float = typer.Option(
        0.0, "--pose-jitter-mm", help="Per-shot random board translation, mm per axis."
    ),
    pose_jitter_deg: float = typer.Option(
        0.0, "--pose-jitter-deg", help="Per-shot random board rotation, degrees per axis."
    ),
    pixel_stride: int = typer.Option(1, "--pixel-stride", help="Cast one ray every N pixels (faster, fewer points)."),
    prefix: str = typer.Option("acq", "--prefix", help="File name prefix: PREFIX_001.pcd, ..."),
    seed: int = typer.Option(0, "--seed", help="Seed of all the simulation's randomness."),
    fidelity: str = typer.Option(
        "analytic",
        "--fidelity",
        help="analytic: exact virtual depth plus the theory's noise (fast); raw: render the raw micro images with "
        "the ray tracer and estimate virtual depth from them (slow; also writes the raw, the XML, the vdepth map "
        "and the total-focus image; --camera must then carry an [mla] table; --pixel-stride is the virtual-depth "
        "map's step).",
    ),
    rays_per_pixel: int = typer.Option(8, "--rays-per-pixel", help="--fidelity raw: rays per pixel of the tracer."),
    overwrite: bool = typer.Option(
        False,
        "--overwrite",
        help="Replace existing PCD files of the same names (and an existing --write-spec file).",
    ),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
    spec: Path | None = typer.Option(
        None,
        "--spec",
        help="Settings TOML (\\[simulate] table, see --write-spec); flags given explicitly override it.",
    ),
    write_spec: Path | None = typer.Option(
        None,
        "--write-spec",
        help="Write the effective settings (defaults, --spec, flags) as a commented TOML file "
        "and exit (--overwrite replaces an existing one).",
    ),
) -> None:
    """Simulate N acquisitions of the board at one distance; --sigma-px 0 --dropout 0 is noise free."""
    from rich.progress import Progress

    from reports.workflows import SimulateSettings, simulate

    given = {k: v for k, v in ctx.params.items() if k in SimulateSettings.__dataclass_fields__}
    if spec is not None:  # the file fills what the command line left at its default
        loaded = vars(SimulateSettings.from_toml(spec))
        given = {k: (v if given_on_command_line(ctx, k) else loaded[k]) for k, v in given.items()}
    settings = SimulateSettings(
        **{k: (str(Path(v).resolve()) if k in ("board", "camera") and v is not None else v) for k, v in given.items()}
    )
    if write_spec is not None:
        refuse_write_spec_over_spec(write_spec, spec)
        typer.echo(f"wrote {settings.to_toml(write_spec, overwrite=overwrite)}")
        return
    if out is None:
        raise ValueError("--out: expected an output directory (required unless --write-spec)")
    from reports.cli.common import check_int_range

    check_int_range(settings.count, "--count", 1, 10_000)  # each is a full cloud on disk
    cal_sigma = settings.calibration_sigma_px
    if cal_sigma is not None and not cal_sigma >= 0:  # the library names it sigma_px, which is another option
        raise ValueError(f"--calibration-sigma-px: expected a number >= 0, got {cal_sigma:g}")
    count = settings.count
    with Progress(disable=quiet, transient=True) as bar:
        label = "?" if settings.distance_mm is None else f"{settings.distance_mm:g}"
        task = bar.add_task(f"capturing {count} x at {label} mm", total=count)
        result = simulate(settings, out, overwrite=overwrite, progress=lambda i, name: bar.update(task, completed=i))
    typer.echo(f"wrote {result.count} acquisition(s) to {Path(out)} (calibration: {result.calibration_mode})")
    typer.echo(str(result.manifest))


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {
    "simulate": simulate_cmd,
}
