"""``plenometry demo``: the thesis experiment simulated end to end; prints the report path last."""

from __future__ import annotations

from pathlib import Path

import typer

from reports.cli.common import given_on_command_line, parse_float_list, refuse_write_spec_over_spec


def demo_cmd(
    ctx: typer.Context,
    out: Path = typer.Option(
        Path("demo-output"), "--out", help="Output directory (an earlier demo's outputs only with --overwrite)."
    ),
    acquisitions: int | None = typer.Option(
        None, "--acquisitions", help="Acquisitions per distance (default 30; 3 with --quick)."
    ),
    distances: str = typer.Option("450,750", "--distances", help="Comma-separated working distances, mm."),
    quick: bool = typer.Option(
        False, "--quick", help="A fast run: 3 acquisitions per distance, one ray every 3 pixels."
    ),
    seed: int = typer.Option(2021, "--seed", help="Root seed of the whole simulation."),
    fidelity: str = typer.Option(
        "analytic",
        "--fidelity",
        help="analytic (exact virtual depth + the theory's noise) or raw (rendered raw micro images, virtual depth "
        "estimated from them; slow: use with --quick). The report says which, and at raw shows the raw views.",
    ),
    workers: int | None = typer.Option(
        None, "--workers", help="Simulation and assessment worker processes (default: one per core)."
    ),
    calibration: str = typer.Option(
        "calibrated", "--calibration", help="calibrated (circle-grid calibration per distance) | true | perturbed."
    ),
    calibration_terms: str | None = typer.Option(
        None,
        "--calibration-terms",
        help="Model terms the camera's calibration may fit: none (the thesis scene: the lens's depth distortion "
        "stays), auto (selected from the data), all, or a list such as d1,dd.",
    ),
    pixel_stride: int | None = typer.Option(
        None, "--pixel-stride", help="Simulation resolution: one ray every N pixels (default 1; 3 with --quick)."
    ),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bars; print only the report path."),
    spec: Path | None = typer.Option(
        None,
        "--spec",
        help="Run configuration TOML (\\[demo] table, see --write-spec); flags given explicitly "
        "override it (--quick overrides its acquisitions and pixel_stride).",
    ),
    write_spec: Path | None = typer.Option(
        None,
        "--write-spec",
        help="Write the effective run configuration (defaults or --quick, --spec, flags) as a "
        "commented TOML file and exit.",
    ),
    overwrite: bool = typer.Option(
        False, "--overwrite", help="Replace an earlier demo's outputs in --out (or an existing --write-spec file)."
    ),
) -> None:
    """Simulate the thesis experiment (30 shots at 450 and 750 mm), assess it and write the report."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from reports.workflows.pool import start_worker_server

    if write_spec is None and workers != 1:
        # the workers' fork server imports the suite (4.5-7 s of one core) while this process
        # imports what checks the configuration and runs the demo (4-5 s), instead of after it;
        # a --spec that asks for one worker leaves the server unused, an idle process
        start_worker_server(workers)
    from reports.workflows.demo_config import effective_demo_config

    kw: dict = {}
    if spec is None or given_on_command_line(ctx, "distances"):
        kw["distances_mm"] = tuple(float(d) for d in parse_float_list(distances, "--distances"))
    for name, value in (("seed", seed), ("workers", workers), ("calibration", calibration), ("fidelity", fidelity)):
        if spec is None or given_on_command_line(ctx, name):
            kw[name] = value
    if acquisitions is not None:
        kw["acquisitions"] = acquisitions
    if pixel_stride is not None:
        kw["pixel_stride"] = pixel_stride
    if calibration_terms is not None:
        kw["scene"] = {"calibration_terms": calibration_terms}
    config = effective_demo_config(spec, quick=quick, given=kw)
    from reports.cli.common import check_int_range

    check_int_range(config.acquisitions, "--acquisitions", 1, 1000)  # each a full simulated cloud
    check_int_range(config.pixel_stride, "--pixel-stride", 1, 100_000)
    check_int_range(config.workers, "--workers", 1, 1024)
    if write_spec is not None:
        refuse_write_spec_over_spec(write_spec, spec)
        typer.echo(f"wrote {config.to_toml(write_spec, overwrite=overwrite)}")
        return
    from reports.workflows import run_demo

    console = Console(stderr=True)
    with Progress(
        TextColumn("{task.description:<18}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        disable=quiet,
        transient=False,
    ) as bar:
        tasks: dict[str, int] = {}

        def _progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total)
            bar.update(tasks[stage], completed=done, total=total)

        result = run_demo(out, config, progress=_progress, overwrite=overwrite)
    if not quiet:
        s = result.summary
        for r in s.itertuples(index=False):
            thesis = (
                ""
                if r.thesis_error_mm != r.thesis_error_mm
                else f"  (thesis {r.thesis_error_mm:.1f} / std {r.thesis_std_mm:.2f})"
            )
            typer.echo(
                f"{r.distance_mm:6g} mm  {r.method:<12} mean |rel. error| {r.mean_abs_relative_error_mm:6.3f} mm "
                f"(abs {r.mean_abs_error_mm:5.3f})  std {r.std_mm:5.3f} mm  range {r.range_mm:5.3f} mm{thesis}"
            )
        t = result.timings_s
        typer.echo(
            f"simulate {t['simulate_s']:.1f} s, assess {t['assess_s']:.1f} s, "
            f"uncertainty, comparison and re-calibrated runs {t['side_s']:.1f} s, "
            f"report {t['report_s']:.1f} s, total {t['total_s']:.1f} s; {len(result.failures)} input(s) skipped"
        )
    typer.echo(str(result.report_path))


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {
    "demo": demo_cmd,
}
