"""``plenometry compare``: is the difference between runs real? Tests, acceptance figures, report.

Inputs are the ``faces.csv`` / ``faces.parquet`` tables written by ``plenometry assess`` or
``plenometry demo`` (or their run directories). A table holding several distances or methods is
split into one run per distance × method. Writes ``comparison.html``, ``comparison.csv``,
``acceptance.csv`` and the other tables into ``--out``.
"""

from __future__ import annotations

from pathlib import Path

import typer

from reports.cli.common import parse_float_list


def compare_cmd(
    runs: list[Path] = typer.Argument(
        ..., help="faces.csv / faces.parquet files, or run directories holding one (from assess or demo)."
    ),
    out: Path = typer.Option(..., "--out", help="Output directory: comparison.html, comparison.csv, acceptance.csv."),
    labels: str | None = typer.Option(
        None, "--labels", help="Comma-separated labels, one per input (default: the directory names)."
    ),
    mpe_mm: float | None = typer.Option(
        None, "--mpe-mm", help="Maximum permissible error (mm) for every acceptance figure; omit for no verdict."
    ),
    paired: bool = typer.Option(
        False,
        "--paired",
        help="All runs are the same acquisitions processed differently: paired tests for "
        "every pair (default: paired only where detected).",
    ),
    independent: bool = typer.Option(False, "--independent", help="Never pair runs (independent tests only)."),
    alpha: float = typer.Option(0.05, "--alpha", help="Family-wise significance level of the Holm-corrected flags."),
    holm_family: str = typer.Option(
        "pair",
        "--holm-family",
        help="Holm family: pair (the faces of each pair) or all (every face of every pair).",
    ),
    pairs: str = typer.Option(
        "auto", "--pairs", help="Pairs tested: auto, all, or one_factor (pairs differing in one factor only)."
    ),
    metric: str = typer.Option(
        "error_mm", "--metric", help="Per-face value compared: error_mm, relative_error_mm, std_mm, flatness_mm ..."
    ),
    n_resamples: int = typer.Option(9999, "--n-resamples", help="Bootstrap resamples for the confidence intervals."),
    seed: int = typer.Option(0, "--seed", help="Seed of the bootstrap."),
    split: str = typer.Option(
        "auto",
        "--split",
        help="Split inputs into runs by: auto (run, distance_mm, method where they vary), "
        "none, or a comma-separated list of columns.",
    ),
    sigma_px: float | None = typer.Option(
        None, "--sigma-px", help="Parallax noise (px) for the predicted precision σ(a_L); omit to skip it."
    ),
    camera: Path | None = typer.Option(
        None, "--camera", help="Camera TOML (ProjectionModel) for the prediction; default: the suite's camera."
    ),
    micro_lens_diameter_px: float = typer.Option(
        23.0, "--micro-lens-diameter-px", help="Micro-lens diameter D (px) of the prediction's baseline model."
    ),
    distances: str | None = typer.Option(
        None,
        "--distances-mm",
        help="Camera-to-board distance (mm) per input, comma-separated, for inputs "
        "whose table has no distance_mm column (needed by the prediction).",
    ),
    noise_floor_mm: float = typer.Option(
        0.0, "--noise-floor-mm", help="Distance-free noise (mm) added in quadrature to the prediction."
    ),
    truth: Path | None = typer.Option(
        None,
        "--truth",
        help="Measured truth CSV (face, height_mm, u_mm) used instead of the CAD heights; its "
        "uncertainty enters the acceptance verdicts (ISO 14253-1 zones).",
    ),
    no_charts: bool = typer.Option(False, "--no-charts", help="Tables only in comparison.html (faster)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing outputs in --out."),
) -> None:
    """Compare RUN... face by face: tests with Holm correction, acceptance figures, report."""
    from reports.workflows import compare_to_report

    if paired and independent:
        raise ValueError("--paired and --independent exclude each other; give at most one")
    if not 1 <= n_resamples <= MAX_RESAMPLES:  # the bootstrap holds resamples x faces in memory
        raise ValueError(f"--n-resamples: expected 1..{MAX_RESAMPLES}, got {n_resamples}")
    _check_out_and_numbers(out, runs, micro_lens_diameter_px, mpe_mm)
    label_list = _labels(labels, len(runs))
    split_by: str | list[str] | None
    split_by = "auto" if split == "auto" else (None if split == "none" else [s.strip() for s in split.split(",")])
    dist = _distances(distances, len(runs))
    result, html = compare_to_report(
        [Path(r) for r in runs],
        out,
        labels=label_list,
        split_by=split_by,
        distances_mm=dist,
        metric=metric,
        alpha=alpha,
        paired=True if paired else (False if independent else None),
        n_resamples=n_resamples,
        seed=seed,
        mpe_mm=mpe_mm,
        holm_family=holm_family,
        pairs=pairs,
        truth=truth,
        predictor={
            "camera": camera,
            "sigma_px": sigma_px,
            "micro_lens_diameter_px": micro_lens_diameter_px,
            "noise_floor_mm": noise_floor_mm,
        },
        overwrite=overwrite,
        charts=not no_charts,
    )
    _print_outcome(result, mpe_mm)
    typer.echo(str(html))


def _check_out_and_numbers(out: Path, runs: list[Path], micro_lens_px, mpe_mm) -> None:
    """Before any run is read: --out is no input and can be written; the predictor's numbers are > 0."""
    target = Path(out).resolve()
    for run in runs:
        src = Path(run).resolve()
        # a run's folder may take the comparison beside its tables; a run's file may not be replaced
        if src.is_file() and (target == src or src in target.parents):
            raise ValueError(f"--out: {out} is the input file {run}; choose another --out")
    for q in (target, *target.parents):  # the rest of --out is the workflow's to check
        if q.exists():
            if not q.is_dir():
                raise ValueError(f"--out: {q} is a file, not a folder to write the comparison into")
            break
    if micro_lens_px is not None and not micro_lens_px > 0:
        raise ValueError(f"--micro-lens-diameter-px: expected a number > 0, got {micro_lens_px:g}")
    if mpe_mm is not None and not mpe_mm > 0:
        raise ValueError(f"--mpe-mm: expected a number > 0, got {mpe_mm:g}")


#: Most bootstrap resamples (10^8 needed 70+ GiB of memory; the default is 9999).
MAX_RESAMPLES = 100_000


def _labels(labels: str | None, n_runs: int) -> list[str] | None:
    """``--labels``: comma-separated, non-empty, one per input."""
    if labels is None:
        return None
    label_list = [x.strip() for x in labels.split(",")]
    if any(not x for x in label_list):
        raise ValueError(f"--labels: expected comma-separated non-empty labels, got {labels!r}")
    if len(label_list) != n_runs:
        raise ValueError(f"--labels: expected {n_runs} label(s), one per input, got {len(label_list)}: {labels!r}")
    return label_list


def _distances(distances: str | None, n_runs: int) -> list[float] | None:
    """``--distances-mm``: one distance > 0 mm per input."""
    if distances is None:
        return None
    dist = [float(d) for d in parse_float_list(distances, "--distances-mm")]
    if len(dist) != n_runs:
        raise ValueError(f"--distances-mm: expected {n_runs} value(s), one per input, got {len(dist)}")
    if any(d <= 0 for d in dist):
        raise ValueError(f"--distances-mm: distances must be > 0 mm, got {distances!r}")
    return dist


def _print_outcome(result, mpe_mm: float | None) -> None:
    """The runs, the faces flagged per pair, the acceptance verdicts and the notes, one per line."""
    typer.echo(
        f"compared {len(result.runs)} runs: " + ", ".join(f"{r.label} ({r.n_acquisitions} acq.)" for r in result.runs)
    )
    for a, b in dict.fromkeys(zip(result.pairwise["group_a"], result.pairwise["group_b"])):
        flagged = result.flagged_faces(a, b)
        design = "paired" if (a, b) in result.paired_pairs else "independent"
        typer.echo(
            f"{b} vs {a} ({design}): {len(flagged)} face(s) significant after Holm"
            + (f": {', '.join(flagged)}" if flagged else "")
        )
    summ = result.acceptance.summary
    if mpe_mm is not None and len(summ):
        for g, sub in summ.groupby("group", sort=False):
            verdict = "pass" if (sub["verdict"] == "pass").all() else "FAIL"
            typer.echo(
                f"acceptance {g} at MPE {mpe_mm:g} mm: {verdict}"
                + "".join(f"; {r.figure} worst {r.worst_mm:.3f} mm" for r in sub.itertuples() if r.verdict == "fail")
            )
    for n in result.notes:
        typer.echo(f"note: {n}")


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {
    "compare": compare_cmd,
}
