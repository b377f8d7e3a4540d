"""``plenometry assess`` as a function: point-cloud exports in, tables and the report out.

:func:`assess_batch` runs :func:`metrology.assess_files` over the inputs against the board's
CAD truth and writes ``faces``/``summary`` tables (and ``failures`` with ``report=False``) or the
accuracy report with :func:`reports.write_report`. Unreadable inputs are handed to
``on_skipped`` and skipped; when none could be assessed it raises.

While it runs, each finished acquisition is recorded in ``<out>/.assess-journal/``
(:func:`metrology.assess_files`, ``journal=``). A run that is killed leaves that journal (and no
table); ``resume=True`` assesses only what it lacks, and a run without ``resume`` or
``overwrite`` refuses the folder, saying how many acquisitions are waiting there. The journal is
removed when the outputs are written.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["JOURNAL_DIR", "AssessmentOutput", "assess_batch"]

#: The folder in ``out`` holding the finished acquisitions of a run not yet written out.
JOURNAL_DIR = ".assess-journal"


@dataclass(frozen=True)
class AssessmentOutput:
    """What :func:`assess_batch` did: counts, the methods run and the main output file."""

    n_ok: int
    n_skipped: int
    methods: tuple[str, ...]
    path: Path
    n_resumed: int = 0


def _inputs(result: Any) -> list[str]:
    """The input files of the batch (read or not): listed in the report and never overwritten."""
    return sorted(
        {str(p) for p in result.acquisitions.get("path", [])}
        | {str(p) for p in result.failures["input"] if Path(str(p)).is_file()}
    )


def _write_tables(out: Path, result: Any, inputs: list[str]) -> Path:
    from reports.report import summarize, write_table

    out.mkdir(parents=True, exist_ok=True)
    protected = [Path(p) for p in inputs]
    write_table(result.faces, out / "faces", protected=protected)
    write_table(summarize(result.faces), out / "summary", protected=protected)
    write_table(result.failures, out / "failures", protected=protected)
    return out / "faces.csv"


_MAP_SUFFIXES = (".tif", ".tiff", ".png", ".pfm")


def _expand(items: Sequence[str]) -> list[Path]:
    import glob

    out: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            out += sorted(q for q in p.iterdir() if q.is_file())
        elif any(ch in str(item) for ch in "*?["):
            out += [Path(q) for q in sorted(glob.glob(str(item)))]
        else:
            out.append(p)
    return out


def _is_depth_map(path: Path, model: Any) -> bool:
    import numpy as np

    if path.suffix.lower() in _MAP_SUFFIXES:
        return True
    if path.suffix.lower() == ".npy" and model is not None and path.is_file():
        try:
            shape = np.load(path, mmap_mode="r", allow_pickle=False).shape
        except (OSError, ValueError):
            return False
        w, h = model.sensor_size_px
        return shape == (h, w)
    return False


def _project_depth_maps(clouds, out: Path, camera, pixel_stride: int, on_skipped) -> list[str]:
    """Inputs with virtual-depth maps replaced by their projected PCDs (``out/clouds``)."""
    from plenoptic import ProjectionModel
    from reports.workflows.project import project_maps

    model = None if camera is None else ProjectionModel.from_toml(camera)
    files = _expand(clouds)
    maps = [p for p in files if _is_depth_map(p, model)]
    if not maps:
        return list(clouds)
    if model is None:
        raise ValueError(
            f"--camera: {maps[0]} looks like a virtual-depth map; give the calibrated camera TOML to project it first"
        )
    result = project_maps(maps, model, out / "clouds", pixel_stride=pixel_stride, overwrite=True, on_skipped=on_skipped)
    rest = [str(p) for p in files if p not in maps]
    return rest + [p for p in result.table["pcd"] if p]


def assess_batch(
    clouds: Sequence[str],
    out: str | Path,
    *,
    board: str | Path | None = None,
    method: str = "cad",
    reference_face: str | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    minimum_zone: bool = True,
    report: bool = True,
    progress: Callable[[int, int, str, bool], None] | None = None,
    on_skipped: Callable[[str, str, str], None] | None = None,
    overwrite: bool = False,
    units: str | None = None,
    gate: bool = True,
    camera: str | Path | None = None,
    pixel_stride: int = 1,
    truth_file: str | Path | None = None,
    uncertainty: str = "gum",
    resume: bool = False,
    plate_pick: str | Path | None = None,
) -> AssessmentOutput:
    """Assess ``clouds`` against the board's CAD truth and write the results into ``out``.

    Parameters
    ----------
    clouds : sequence of str
        Point-cloud files, directories or glob patterns.
    out : path
        Output directory; must not be an existing file (checked before any work).
    board : path, optional
        Board spec TOML (``[board]`` table); default: the thesis board.
    method : str, default "cad"
        A method name, ``all`` or a comma-separated list (see :func:`metrology.resolve_methods`).
    reference_face, scheduler, workers, minimum_zone
        Passed to :func:`metrology.assess_files`.
    report : bool, default True
        Write ``report.html`` (with a deviation map of the first acquisition); False: the
        ``faces``, ``summary`` and ``failures`` tables only.
    progress : callable(done, total, path, ok), optional
    on_skipped : callable(input, stage, error), optional
        Called for each input that could not be assessed, before anything is written.
    overwrite : bool, default False
        Replace the tables/report of an earlier ``assess`` in ``out``; without it an existing
        ``faces.csv``, ``summary.csv``, ``manifest.json`` ... is refused before any work. A
        folder holding another command's outputs (a simulation's exports) is always refused.
    units : {"mm", "m", "cm", "um", "in", "ft", "us_ft"}, optional
        Unit of the coordinates in the files; default: the format's own where it states one
        (E57, LAS/LAZ: metres), else mm.
    gate : bool, default True
        Skip acquisitions that do not look like the board (:func:`metrology.plausibility`:
        faces found against faces expected, share of points on the board, residuals), with the
        reason, stage ``plausibility``.
    camera : path, optional
        Camera TOML: virtual-depth maps among the inputs (``.tif .tiff .png .pfm``, and ``.npy``
        arrays of the sensor's shape) are projected first (:func:`reports.workflows.project_maps`)
        to ``out/clouds/<stem>.pcd`` and those clouds assessed. Its ``[calibration.covariance]``
        (written by ``plenometry calibrate``) gives the uncertainty budget's calibration term.
    pixel_stride : int, default 1
        Pixel stride of that projection.
    truth_file : path, optional
        Measured truth ``face, height_mm, u_mm`` (CSV, e.g. from a CMM): the errors are taken
        against these heights instead of the CAD ones, and ``truth_u_mm`` is added to the faces
        table (``compare`` and the acceptance figures carry it into their verdicts).
    uncertainty : {"gum", "mc", "none"}, default "gum"
        Measurement-uncertainty budget (:mod:`reports.workflows.uncertainty`): adds ``u_mm``,
        ``U_mm``, ``En`` (and the terms) to ``faces``, ``tables/uncertainty_*`` and a figure.
        ``gum`` is the default: first order costs about a fifth of ``assess`` and answers
        "± what?" for every face; ``mc`` adds 1000 Monte Carlo draws (≈ 3 s per acquisition)
        and the GUM-S1 check that first order suffices. The truth file's ``u_mm`` is U_ref of E_n.
    resume : bool, default False
        Continue a run into the same ``out`` that was interrupted (module docstring): the
        acquisitions its journal holds are read back, the rest assessed, the tables and report
        written as by an uninterrupted run. Without a journal in ``out`` it is a plain run.
    plate_pick : path, optional
        A stored three-point pick (the ``plate_picks.json`` of an earlier ``assess``, one run):
        method ``three_point`` reuses it for every acquisition instead of picking on each run's
        first acquisition. The picks used are written to ``out/plate_picks.json``.

    Returns
    -------
    AssessmentOutput
        ``path`` is ``out/faces.csv`` without a report, else the report.

    Raises
    ------
    ValueError
        ``out`` is a file or must not be written into, ``units`` is unknown, or no input could be
        assessed.
    """
    from reports.workflows.outputs import output_dir

    if units is not None and units not in _UNITS:
        raise ValueError(f"--units: expected one of {', '.join(_UNITS)}, got {units!r}")
    if isinstance(pixel_stride, bool) or not isinstance(pixel_stride, int) or not 1 <= pixel_stride <= 100_000:
        # checked even without --camera: a stride of 0 is a mistake whether or not maps come
        raise ValueError(f"--pixel-stride: expected an integer 1..100000, got {pixel_stride!r}")
    journal = _journal(Path(out), resume=resume, overwrite=overwrite)
    # an interrupted run may have died while writing its tables: resuming it replaces them
    with output_dir(out, "assess", overwrite=overwrite or (resume and journal.is_dir())):
        return _assess_batch(
            clouds,
            Path(out),
            board=board,
            method=method,
            reference_face=reference_face,
            scheduler=scheduler,
            workers=workers,
            minimum_zone=minimum_zone,
            report=report,
            progress=progress,
            on_skipped=on_skipped,
            units=units,
            gate=gate,
            camera=camera,
            pixel_stride=pixel_stride,
            truth_file=truth_file,
            uncertainty=uncertainty,
            journal=journal,
            plate_pick=plate_pick,
        )


def _journal(out: Path, *, resume: bool, overwrite: bool) -> Path:
    """The journal folder of ``out``; an interrupted run's journal needs ``resume`` or ``overwrite``."""
    import shutil

    journal = out / JOURNAL_DIR
    if not journal.is_dir():
        return journal
    if resume:
        return journal
    n = sum(1 for _ in journal.glob("*.pkl"))
    if not overwrite:
        raise ValueError(
            f"--out: {str(out)!r} holds an interrupted assess ({n} acquisition(s) done); give --resume to "
            "continue it, or --overwrite to start again"
        )
    shutil.rmtree(journal)
    return journal


def _drop_journal(journal: Path) -> None:
    import shutil

    if journal.is_dir():
        shutil.rmtree(journal)


_UNITS = ("mm", "m", "cm", "um", "in", "ft", "us_ft")


def _gate(result: Any, truth: Any) -> Any:
    """Move acquisition × method results that do not look like the board into the failures."""
    import pandas as pd

    from metrology import plausibility

    if not len(result.faces):
        return result
    verdict = plausibility(result.faces, result.acquisitions, len(truth.faces))
    bad = verdict[~verdict["plausible"]]
    if not len(bad):
        return result
    keys = set(zip(bad["acquisition"], bad["method"]))
    paths = dict(zip(result.faces["acquisition"], result.faces["path"]))
    rows = [
        {
            "input": paths.get(b.acquisition, b.acquisition),
            "acquisition": b.acquisition,
            "stage": f"plausibility:{b.method}",
            "error_type": "Implausible",
            "error": f"this does not look like the board: {b.reason}",
        }
        for b in bad.itertuples(index=False)
    ]

    def _drop(df: Any) -> Any:
        if not len(df):
            return df
        mask = [(a, m) not in keys for a, m in zip(df["acquisition"], df["method"])]
        return df[mask].reset_index(drop=True)

    result.faces = _drop(result.faces)
    result.acquisitions = _drop(result.acquisitions)
    result.failures = pd.concat([result.failures, pd.DataFrame(rows)], ignore_index=True)
    return result


def _assess_batch(
    clouds: Sequence[str],
    out: Path,
    *,
    board: str | Path | None,
    method: str,
    reference_face: str | None,
    scheduler: str | None,
    workers: int | None,
    minimum_zone: bool,
    report: bool,
    progress: Callable[[int, int, str, bool], None] | None,
    on_skipped: Callable[[str, str, str], None] | None,
    units: str | None,
    gate: bool,
    camera: str | Path | None,
    pixel_stride: int,
    truth_file: str | Path | None,
    uncertainty: str,
    journal: Path,
    plate_pick: str | Path | None = None,
) -> AssessmentOutput:
    from metrology import assess_files, measured_board_truth, resolve_methods
    from reports.report import write_report
    from reports.workflows.deviation import deviation_sample
    from targets import BoardSpec, board_truth

    methods = resolve_methods(method)
    unc_inputs = _uncertainty_inputs(uncertainty, camera, truth_file)  # checked before any work
    options: dict = {"minimum_zone": minimum_zone, "units": units}
    if plate_pick is not None:
        options["plate_pick"] = _read_plate_pick(plate_pick)
    clouds = _project_depth_maps(clouds, out, camera, pixel_stride, on_skipped)
    spec = BoardSpec.from_toml(board) if board is not None else BoardSpec()
    truth = board_truth(spec)
    if truth_file is not None:
        truth = measured_board_truth(truth, Path(truth_file))
    result = assess_files(
        clouds,
        truth,
        methods=methods,
        reference_face=reference_face,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        assess_options=options,
        journal=journal,
    )
    if result.plate_picks:  # the pick(s) three_point used: stored, to be reused with --plate-pick
        from _plenometry import atomic_write_bytes
        from metrology import picks_to_json

        atomic_write_bytes(out / "plate_picks.json", picks_to_json(result.plate_picks).encode())
    if truth_file is not None and len(result.faces):
        u = dict(zip(truth.faces["face"].astype(str), truth.faces["u_mm"]))
        result.faces["truth_u_mm"] = result.faces["face"].astype(str).map(u).astype(float)
    if gate:
        result = _gate(result, truth)
    inputs = _inputs(result)
    for f in result.failures.itertuples(index=False):
        if on_skipped is not None:
            on_skipped(f.input, f.stage, f.error)
    if not len(result.faces):
        _drop_journal(journal)  # nothing to resume: every input failed for a reason given above
        raise ValueError("assess: no input could be assessed (see the messages above)")
    n_skipped = len(result.failures)
    unc = None
    if uncertainty != "none":
        from reports.workflows.uncertainty import add_to_faces, run_uncertainty

        unc = run_uncertainty(result, truth, mode=uncertainty, **unc_inputs)
        result.faces = add_to_faces(result.faces, unc)
    if not report:
        path = _write_tables(out, result, inputs)
        if unc is not None:
            _write_uncertainty_tables(out, unc, inputs)
        _drop_journal(journal)
        return AssessmentOutput(result.n_ok, n_skipped, methods, path, result.n_resumed)
    sections, extra_tables, notes = _uncertainty_report_parts(unc)
    path = write_report(
        out,
        result.faces,
        title="plenometry accuracy report",
        failures=result.failures,
        acquisitions=result.acquisitions,
        truth=truth,
        deviation=deviation_sample(result.acquisitions, truth),
        inputs=inputs,
        tables=extra_tables,
        sections=sections,
        notes=notes,
        parameters={
            "methods": list(methods),
            "reference_face": reference_face,
            "board": spec.to_dict(),
            "scheduler": scheduler,
            "workers": workers,
            "minimum_zone": minimum_zone,
            "units": units,
            "plausibility_gate": gate,
            "uncertainty": uncertainty,
            "camera": None if camera is None else {"file": str(camera)},  # a mapping, as the demo's
            "truth_csv": None if truth_file is None else str(truth_file),
        },
    )
    _drop_journal(journal)
    return AssessmentOutput(result.n_ok, n_skipped, methods, path, result.n_resumed)


def _uncertainty_inputs(mode: str, camera: str | Path | None, truth_csv: str | Path | None) -> dict:
    """Validate ``--uncertainty``/``--camera``/``--truth`` and load what they name (before any work)."""
    import numpy as np
    import pandas as pd

    from metrology import check_truth_table
    from plenoptic import ProjectionModel, read_calibration_covariance
    from reports.workflows.uncertainty import UNCERTAINTY_MODES, covariance_path, read_covariance

    if mode not in UNCERTAINTY_MODES:
        raise ValueError(f"--uncertainty: expected one of {', '.join(UNCERTAINTY_MODES)}, got {mode!r}")
    out: dict = {}
    if truth_csv is not None:
        if not Path(truth_csv).is_file():
            raise ValueError(f"--truth: {str(truth_csv)!r} is not a file")
        out["truth_table"] = check_truth_table(pd.read_csv(truth_csv))
    if camera is not None:
        if not Path(camera).is_file():
            raise ValueError(f"--camera: {str(camera)!r} is not a file")
        out["camera"] = ProjectionModel.from_toml(camera)
        pc = read_calibration_covariance(camera)
        side = covariance_path(camera)
        if pc is not None:
            out["covariance"] = (tuple(pc.names), np.asarray(pc.values), np.asarray(pc.covariance))
        else:
            out["covariance"] = read_covariance(side) if side.is_file() else None
    return out


def _write_uncertainty_tables(out: Path, unc: Any, inputs: list[str]) -> None:
    from reports.report import write_table

    protected = [Path(p) for p in inputs]
    for name, df in (
        ("budget", unc.table),
        ("run", unc.run),
        ("relative", unc.relative),
        ("gum_vs_mc", unc.validation),
    ):
        if df is not None and len(df):
            write_table(df, out / "tables" / f"uncertainty_{name}", protected=protected)


def _uncertainty_report_parts(unc: Any) -> tuple[list, dict, list]:
    """(sections, extra tables, notes) of the report for a budget (empty without one).

    The report's uncertainty slot is built from these tables (:mod:`reports.sections.uncertainty`,
    which draws the budget chart with the report's other figures), so a rebuild shows the same; no
    HTML section is handed over.
    """
    if unc is None or not len(unc.run):
        return [], {}, []
    from reports.uncertainty_report import uncertainty_summary

    tables = {
        "uncertainty_budget": unc.table,
        "uncertainty_run": unc.run,
        "uncertainty_relative": unc.relative,
        "uncertainty_summary": uncertainty_summary(unc.run),
    }
    if len(unc.validation):
        tables["uncertainty_gum_vs_mc"] = unc.validation
    return [], tables, list(unc.notes)


def _read_plate_pick(path: str | Path) -> Any:
    """The one pick of a ``plate_picks.json`` (ValueError naming ``--plate-pick``)."""
    from metrology import picks_from_json

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--plate-pick: no such file {str(p)!r}")
    return picks_from_json(p.read_text(), where=f"--plate-pick {p}")
