"""``plenometry assess``: assess many point-cloud exports against the board's CAD truth.

Files and globs in (``exports/*.pcd``), a progress bar while they run, then ``faces.csv`` /
``faces.parquet`` (one row per acquisition × face × method), ``summary.csv`` and the report in
``--out``. Unreadable files are reported and skipped.
"""

from __future__ import annotations

from pathlib import Path

import typer

from reports.cli.common import refuse_flag_values


def assess_cmd(
    clouds: list[str] = typer.Argument(
        ..., help="Point-cloud files, directories or glob patterns (quote globs); virtual-depth maps with --camera."
    ),
    out: Path = typer.Option(..., "--out", help="Output directory: faces.csv/.parquet, summary.csv, report.html."),
    board: Path | None = typer.Option(
        None, "--board", help="Board spec TOML (\\[board] table); default: the thesis board."
    ),
    method: str = typer.Option(
        "cad",
        "--method",
        help="cad | tls | three_point | height_lsq | three_face_means | all (or a comma-separated list).",
    ),
    reference_face: str | None = typer.Option(
        None, "--reference-face", help="Face id (e.g. r0c0) the relative heights are taken from."
    ),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="Dask distributed scheduler address (tcp://host:8786) to run the batch on."
    ),
    workers: int | None = typer.Option(
        None, "--workers", help="Local worker processes (default: one per core; 1 = in this process)."
    ),
    minimum_zone: bool = typer.Option(
        True,
        "--minimum-zone/--no-minimum-zone",
        help="Also compute the minimum-zone flatness per face (a linear program; the slowest statistic).",
    ),
    uncertainty: str = typer.Option(
        "gum",
        "--uncertainty",
        help="Measurement uncertainty per face: gum (first order, default: ~20 % extra time), mc (plus 1000 "
        "Monte Carlo draws, ~3 s per acquisition, and the GUM-S1 check), none. Adds u_mm, U_mm, En to faces.csv.",
    ),
    camera: Path | None = typer.Option(
        None,
        "--camera",
        help="Calibrated camera TOML: virtual-depth maps among the inputs (TIFF/PNG/PFM/NPY) are projected first "
        "(to <out>/clouds/*.pcd); its [calibration.covariance] gives the uncertainty budget's calibration term.",
    ),
    pixel_stride: int = typer.Option(1, "--pixel-stride", help="With --camera: use every K-th map pixel."),
    truth: Path | None = typer.Option(
        None,
        "--truth",
        help="Measured truth CSV (columns face, height_mm, u_mm; e.g. from a CMM) used instead of the CAD heights.",
    ),
    no_report: bool = typer.Option(False, "--no-report", help="Write the tables only, no report.html."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
    overwrite: bool = typer.Option(
        False, "--overwrite", help="Replace the tables and report of an earlier assess in --out."
    ),
    resume: bool = typer.Option(
        False,
        "--resume",
        help="Continue an assess into --out that was interrupted (Ctrl-C, kill): the acquisitions it finished "
        "are kept, the rest assessed; the tables equal an uninterrupted run's.",
    ),
    units: str | None = typer.Option(
        None,
        "--units",
        help="Unit of the coordinates in the files: mm, m, cm, um, in, ft or us_ft (default: the format's own "
        "where it states one — E57, LAS/LAZ: m — else mm).",
    ),
    gate: bool = typer.Option(
        True,
        "--plausibility-gate/--no-plausibility-gate",
        help="Skip acquisitions that do not look like the board (faces found vs expected, share of points on "
        "the board, height residuals), with the reason.",
    ),
) -> None:
    """Assess CLOUD... against CAD truth; writes tables and the accuracy report."""
    refuse_flag_values(clouds, ("--minimum-zone", "--plausibility-gate"))
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from reports.workflows import assess_batch

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        disable=quiet,
        transient=True,
    ) as bar:
        task = bar.add_task("assessing", total=None)

        def _progress(done: int, total: int, path: str, ok: bool) -> None:
            bar.update(task, total=total, completed=done, description=f"assessing {Path(path).name}")

        def _skipped(source: str, stage: str, error: str) -> None:
            typer.echo(f"skipped {source}: {stage}: {error}", err=True)

        result = assess_batch(
            clouds,
            out,
            board=board,
            method=method,
            reference_face=reference_face,
            scheduler=scheduler,
            workers=workers,
            minimum_zone=minimum_zone,
            report=not no_report,
            progress=_progress,
            on_skipped=_skipped,
            overwrite=overwrite,
            units=units,
            gate=gate,
            camera=camera,
            pixel_stride=pixel_stride,
            truth_file=truth,
            uncertainty=uncertainty,
            resume=resume,
        )
    if result.n_resumed:
        typer.echo(f"resumed {result.n_resumed} acquisition(s) finished by the interrupted run")
    if no_report:
        typer.echo(f"assessed {result.n_ok} acquisition(s), {result.n_skipped} skipped")
    else:
        typer.echo(
            f"assessed {result.n_ok} acquisition(s) x {len(result.methods)} method(s), {result.n_skipped} skipped"
        )
    typer.echo(str(result.path))


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {
    "assess": assess_cmd,
}
