"""The main job: the thesis experiment (seed 001 §3–4), simulated, assessed and reported.

:func:`run_demo` builds the default board and the simulated camera (:func:`plenoptic.thesis_camera`)
and, at each distance, writes what the camera hands over and runs on it what a user runs on a
real camera's files (:func:`reports.workflows.file_demo.demo_files`): circle-grid images and
their virtual-depth maps → ``detect`` → ``calibrate`` (so calibration error propagates), the
board's virtual-depth maps → ``project`` with that calibration → PCDs. It assesses every cloud
with the thesis' two algorithms (``three_point``, ``height_lsq``) and the CAD-registration method
(``cad``) through :func:`metrology.assess_files`, aggregates, computes the optics predictions
(σ(a_L) of the depth-accuracy theory, the refocusing-distance table of the paper presets) and
writes the report. ``via="direct"`` keeps the simulator's shortcut (calibration from exact dot
observations plus noise, clouds written straight) for tests.

Output layout (``out_dir``)::

    report.html  faces.csv/.parquet  summary.csv/.parquet  manifest.json
    tables/  figures/  acquisitions/ (the PCDs + their manifest.json)
    calibration/dDmm/ (shots, depth maps, observations.csv + overlays, camera.toml)
    maps/ (per acquisition: dDmm_NNN.tif virtual depth, dDmm_NNN_total_focus.png)
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from reports.workflows.demo_config import F_NUMBER_SOURCE, DemoConfig, calibration_sigma_px

__all__ = [
    "DemoConfig",
    "DemoResult",
    "run_demo",
    "sigma_theory_table",
    "refocus_table",
    "calibration_sigma_px",
    "calibration_residuals_table",
    "validity_tables",
]

ProgressFn = Callable[[str, int, int], None]


@dataclass
class DemoResult:
    """What the demo produced: the report path, its tables and the timings (s)."""

    report_path: Path
    summary: pd.DataFrame
    faces: pd.DataFrame
    failures: pd.DataFrame
    timings_s: dict
    out_dir: Path


@dataclass
class _Simulated:
    """The simulation stage's output: exports, their calibrations and the seeds used; the file
    path adds report figures (name -> PNG path or bytes) and tables."""

    files: list[Path]
    calibrations: dict[float, Any]
    seeds: dict[str, Any]
    images: dict[str, Any] = field(default_factory=dict)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    #: figures still being drawn on a thread of this process (name -> future of PNG bytes)
    pending: dict[str, Any] = field(default_factory=dict)
    #: the thread pool drawing them (None: nothing in the background)
    background: Any = None

    def draw_in_background(self, name: str, fn: Callable[..., bytes], *args: Any) -> None:
        """Draw ``fn(*args)`` (PNG bytes) as image ``name`` on a thread; :meth:`finish_images` collects it."""
        from concurrent.futures import ThreadPoolExecutor

        if self.background is None:
            self.background = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plenometry-figure")
        self.pending[name] = self.background.submit(fn, *args)

    def finish_images(self) -> None:
        """Wait for the figures drawn in the background, add them to ``images`` and end their thread
        (call it before anything forks this process)."""
        try:
            for name, fut in list(self.pending.items()):
                self.images[name] = fut.result()
                del self.pending[name]
        finally:
            if self.background is not None:
                self.background.shutdown(wait=True)
                self.background = None


def sigma_theory_table(camera: Any, distances_mm: np.ndarray | None = None) -> pd.DataFrame:
    """σ(a_L) of the depth-accuracy theory for a simulated camera (seed 001 eq. 2.8, 2.10), as a table.

    The report's view of :func:`plenoptic.sigma_theory`: columns ``distance_mm, virtual_depth,
    baseline_px, sigma_theory_mm`` (eq. 2.10 on σ_v) and ``sigma_mm`` (with the camera's noise
    floors in quadrature: what the simulation adds).

    Parameters
    ----------
    camera : SimulatedCamera
        The simulated camera (its model, micro-lens diameter, σ_px and floors).
    distances_mm : ndarray, optional
        Object distances (mm); default 121 points over 400–1000 mm.
    """
    from plenoptic import sigma_theory

    return pd.DataFrame(sigma_theory(camera, distances_mm))


def refocus_table() -> pd.DataFrame:
    """Refocusing distance and depth of field of the paper presets (seed 000 Tables 1–2).

    See :func:`plenoptic.refocus_table`.
    """
    from plenoptic import refocus_table as _refocus_table

    return _refocus_table()


def _scene(config: DemoConfig) -> dict:
    from plenoptic import THESIS_SCENE

    sc = dict(THESIS_SCENE)
    unknown = sorted(set(config.scene) - set(sc))
    if unknown:
        raise ValueError(f"scene: unknown key(s) {unknown}; known: {sorted(sc)}")
    sc.update(config.scene)
    return sc


def _prepare_out_dir(out_dir: str | Path) -> tuple[Path, Path]:
    """Create ``out_dir``; remove stale exports of an earlier run (they must not be assessed)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir: {str(out)!r} exists and is not a directory")
    acq_dir = out / "acquisitions"
    out.mkdir(parents=True, exist_ok=True)
    if acq_dir.is_dir():
        for old in acq_dir.glob("d*mm_[0-9][0-9][0-9].pcd"):
            old.unlink()
        stale = acq_dir / "manifest.json"
        if stale.exists():
            stale.unlink()
    if (out / "maps").is_dir():  # the file path's depth maps and total-focus images
        for old in (out / "maps").glob("d*mm_[0-9][0-9][0-9]*"):
            old.unlink()
    return out, acq_dir


def _run_conditions(config: DemoConfig, distance_mm: float) -> dict[str, str]:
    """The recorded conditions of one simulated run (ISO 5725-1): set-up, calibration, date.

    Each distance is its own set-up and its own calibration (new calibration captures from its
    own seed stream); the date is the day the demo ran.
    """
    import datetime

    return {
        "setup_id": f"demo-{distance_mm:g}mm",
        "calibration_id": f"{config.calibration}-{distance_mm:g}mm-seed{int(config.seed)}",
        "date": datetime.datetime.now(datetime.UTC).date().isoformat(),
        "operator": "simulation",
    }


def _simulate(
    camera: Any, truth: Any, spec: Any, sc: dict, config: DemoConfig, acq_dir: Path, prog: ProgressFn, pool: Any = None
) -> _Simulated:
    """Calibrate and capture at every distance; two seed streams per distance (calibration, capture).

    In this process (``pool`` is not used: the shortcut is for tests)."""
    from plenoptic import board_pose, camera_calibration, iter_capture, write_acquisitions

    n_dist = len(config.distances_mm)
    streams = np.random.SeedSequence(int(config.seed)).spawn(2 * n_dist)
    sim = _Simulated(files=[], calibrations={}, seeds={"root": int(config.seed), "texture_seed": 12345})
    tilt = (float(sc["tilt_x_rad"]), float(sc["tilt_y_rad"]))
    for k, dist in enumerate(config.distances_mm):
        dist = float(dist)
        prog("calibrate", k, n_dist)
        cal = camera_calibration(
            camera,
            mode=config.calibration,
            distance_mm=dist,
            n_poses=int(sc["calibration_poses"]),
            sigma_px=calibration_sigma_px(dist, sc["calibration_sigma_px"]),
            sigma_v=float(sc["calibration_sigma_v"]),
            terms=sc["calibration_terms"],
            rng=np.random.default_rng(streams[2 * k]),
        )
        sim.calibrations[dist] = cal
        pose = board_pose(truth, dist, tilt_x_rad=tilt[0], tilt_y_rad=tilt[1])
        prefix = f"d{dist:g}mm"
        capture_stream = streams[2 * k + 1]
        sim.seeds[prefix] = {
            "calibration": cal.parameters.get("seed"),
            "capture_entropy": str(capture_stream.entropy),
            "capture_spawn_key": list(capture_stream.spawn_key),
        }
        stage = f"simulate {dist:g} mm"
        prog(stage, 0, config.acquisitions)
        acqs = iter_capture(
            camera, truth, pose, count=config.acquisitions, calibration=cal, rng=np.random.default_rng(capture_stream)
        )
        write_acquisitions(
            acq_dir,
            acqs,
            camera=camera,
            calibration=cal,
            board_spec=spec,
            distance_mm=dist,
            prefix=prefix,
            seeds=sim.seeds[prefix],
            conditions=_run_conditions(config, dist),
            overwrite=True,
            progress=lambda i, name, s=stage: prog(s, i, config.acquisitions),
            extra={"board_tilt_rad": list(tilt)},
        )
        sim.files += [acq_dir / f"{prefix}_{i + 1:03d}.pcd" for i in range(config.acquisitions)]
    prog("calibrate", n_dist, n_dist)
    return sim


def _simulate_files(
    camera: Any, truth: Any, spec: Any, sc: dict, config: DemoConfig, acq_dir: Path, prog: ProgressFn, pool: Any = None
) -> _Simulated:
    """The camera's files and the user's commands on them (:func:`reports.workflows.file_demo.demo_files`):
    circle-grid shots → ``detect`` → ``calibrate``; virtual-depth maps → ``project`` → the PCDs assessed."""
    from reports.workflows.file_demo import demo_files

    res = demo_files(
        camera, truth, spec, sc, acq_dir.parent, distances_mm=config.distances_mm, acquisitions=config.acquisitions,
        seed=int(config.seed), calibration_sigma_px=lambda d: calibration_sigma_px(d, sc["calibration_sigma_px"]),
        conditions=lambda d: _run_conditions(config, d), progress=prog, calibration_mode=config.calibration,
        workers=config.workers, pool=pool,
    )  # fmt: skip
    sim = _Simulated(files=res.files, calibrations=res.calibrations, seeds=res.seeds)
    if len(res.detection):
        sim.tables["calibration_detection"] = res.detection
    first = next((paths[0] for paths in res.overlays.values() if paths), None)
    if first is not None:
        sim.images["calibration_detection"] = first
    if res.depth_maps:
        # drawn on a thread while the clouds are assessed (this process only waits then): drawn here,
        # it ran alone between the stages, 1.2-2.4 s with both cores idle; run_demo joins it after
        # the assessment, before the side phase and the report's forked figure workers
        sim.draw_in_background("depth_map", _depth_map_png, res.depth_maps[0])
    return sim


def _depth_map_png(path: Path) -> bytes:
    """The report's picture of one virtual-depth map (PNG bytes)."""
    from plenoptic import read_depth_map
    from reports.figures import depth_map_figure

    dm = read_depth_map(path)
    return depth_map_figure(dm.virtual_depth, title=f"{dm.path.name}: virtual depth v").png


#: How the demo's camera gets to the clouds it assesses: ``files`` (the default, what a user does
#: with a camera's files) or ``direct`` (the simulator's shortcut: calibration from exact dot
#: observations plus noise, clouds written straight; kept for tests)
_SIMULATORS = {"files": _simulate_files, "direct": _simulate}


def _assess(files: list[Path], truth: Any, config: DemoConfig, prog: ProgressFn) -> Any:
    """Every export with the config's methods (minimum-zone flatness, an LP per face, is off)."""
    from metrology import assess_files

    prog("assess", 0, len(files))
    return assess_files(
        files,
        truth,
        methods=config.methods,
        workers=config.workers,
        assess_options={"minimum_zone": False},
        progress=lambda done, n, path, ok: prog("assess", done, n),
    )


def _calibration_table(calibrations: dict[float, Any], camera: Any) -> pd.DataFrame:
    """One row per distance: the calibration's mode, quality, parameters and true vs calibrated optics."""
    rows = []
    for dist, cal in calibrations.items():
        row = {
            "distance_mm": dist,
            "mode": cal.mode,
            **cal.quality,
            **{k: v for k, v in cal.parameters.items() if k != "perturbation"},
        }
        for name in ("focal_length_mm", "focus_distance_mm", "mla_sensor_distance_mm"):
            row[f"{name}_true"] = float(getattr(camera.model, name))
            row[f"{name}_calibrated"] = float(getattr(cal.model, name))
        rows.append(row)
    return pd.DataFrame(rows)


def calibration_residuals_table(calibrations: dict[float, Any]) -> pd.DataFrame | None:
    """Per calibration dot and distance: where it was seen and its residual (mm, camera frame).

    Columns ``distance_mm`` (the working distance), ``pose, point, x_px, y_px, dx_mm, dy_mm,
    dz_mm, residual_mm`` (the Euclidean residual) and ``normalized``; None when no calibration
    kept its residuals (``true`` / ``perturbed`` modes).

    Parameters
    ----------
    calibrations : dict of float to CameraCalibration
        The demo's calibration per working distance (mm).
    """
    parts = [
        cal.residuals.rename(columns={"distance_mm": "residual_mm"}).assign(distance_mm=float(d))
        for d, cal in calibrations.items()
        if getattr(cal, "residuals", None) is not None
    ]
    if not parts:
        return None
    out = pd.concat(parts, ignore_index=True)
    return out[["distance_mm"] + [c for c in out.columns if c != "distance_mm"]]


def _camera_note(camera: Any) -> str:
    model = camera.model
    return (
        "Simulated camera: the suite's default camera; per-face std comes from the parallax noise "
        f"sigma_px = {camera.sigma_px:g} px (seed 001 eq. 2.8, D = {camera.micro_lens_diameter_px:g} px) "
        f"plus a {camera.noise_floor_mm:g} mm independent and a {camera.correlated_noise_mm:g} mm micro-lens-correlated "
        "noise floor; the systematic height errors from the lens's radial depth distortion "
        f"(d1 = {model.d1:g} /mm, dd = {model.dd:g}) that the core-only circle-grid calibration at each distance "
        "leaves in place (see plenoptic.simulate for which parameter produces which part)."
    )


def _default_benchmark_dir() -> Path | None:
    cand = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
    return cand if cand.is_dir() else None


def validity_tables(scene: dict | None = None) -> dict[str, pd.DataFrame]:
    """The [validity] tables of a run: constants' provenance, cross-distance fit, sensitivity.

    Names ``validity_*`` (for the report builders of REPORT_API); analytic, milliseconds.
    """
    from plenoptic import cross_distance_fit, provenance_table, sensitivity_table

    return {
        "validity_scene_provenance": provenance_table(scene),
        "validity_cross_distance_fit": cross_distance_fit(scene),
        "validity_sensitivity": sensitivity_table(scene),
    }


def _write_demo_report(
    out: Path,
    batch: Any,
    sim: _Simulated,
    camera: Any,
    truth: Any,
    parameters: dict,
    benchmark_dir: Any,
    side: _Side,
    raw_sections: Any = (),
) -> Path:
    """The report of the run (HTML and PDF): σ curve, refocus and calibration tables, deviation map,
    the comparison's tables and the side phase's budget (:func:`_side_phase`)."""
    from reports.report import write_report

    optics = {
        "refocus": refocus_table(),
        "calibration": _calibration_table(sim.calibrations, camera),
        "calibration_residuals": calibration_residuals_table(sim.calibrations),
        **validity_tables(parameters.get("scene")),
        **sim.tables,
    }
    notes = [_camera_note(camera)]
    fidelity = parameters.get("config", {}).get("fidelity", "analytic")
    if fidelity == "raw":
        from reports.workflows.demo_raw import raw_fidelity_note

        cfg = parameters["config"]
        notes.insert(0, raw_fidelity_note(cfg["pixel_stride"], cfg["calibration"]))
    tables = dict(side.comparison_tables)
    notes.extend(side.comparison_notes)
    tables.update(side.recal.get("tables", {}))
    notes.extend(side.recal.get("notes", []))
    faces = batch.faces
    sections = list(raw_sections)
    unc = side.unc
    if unc is not None and len(unc.run):
        from reports.report import write_output
        from reports.uncertainty_report import uncertainty_summary
        from reports.workflows.uncertainty import add_to_faces

        faces = add_to_faces(batch.faces, unc)
        unc_notes = list(unc.notes) + [_why_75_worse(unc)]
        notes.extend(unc_notes[:-1])
        tables.update(
            uncertainty_budget=unc.table,
            uncertainty_run=unc.run,
            uncertainty_relative=unc.relative,
            uncertainty_summary=uncertainty_summary(unc.run),
        )
        if len(unc.validation):
            tables["uncertainty_gum_vs_mc"] = unc.validation
        if side.en_png is not None:  # faces coloured by E_n in 3-D (None: no GL, the heat map stays)
            write_output(out / "figures" / "en_faces_3d.png", side.en_png)
        notes.append(unc_notes[-1])
    return write_report(
        out,
        faces,
        title="plenometry demo — the thesis experiment, simulated" + (" at raw fidelity" if fidelity == "raw" else ""),
        failures=batch.failures,
        acquisitions=batch.acquisitions,
        sigma_curve=sigma_theory_table(camera),
        optics_tables=optics,
        tables=tables,
        deviation=side.deviation,
        truth=truth,
        parameters=parameters,
        seeds=sim.seeds,
        inputs=sim.files,
        benchmark_dir=benchmark_dir,
        sections=sections,
        images=sim.images,
        notes=notes,
        pdf=True,
        **_demo_mpe(parameters["config"].get("mpe_mm")),
    )


def _demo_mpe(mpe_mm: Any) -> dict:
    """The verdict's MPE and its label: the demo's example tolerance, or the run configuration's own."""
    from reports.workflows.demo_config import DEMO_MPE_MM, DEMO_MPE_NOTE

    note = DEMO_MPE_NOTE if mpe_mm == DEMO_MPE_MM else "MPE: from the demo's run configuration (--spec)"
    return {"mpe_mm": mpe_mm, "mpe_note": note if mpe_mm is not None else ""}


def run_demo(
    out_dir: str | Path,
    config: DemoConfig | None = None,
    *,
    progress: ProgressFn | None = None,
    benchmark_dir: str | Path | None = None,
    overwrite: bool = False,
    via: str = "files",
) -> DemoResult:
    """Run the thesis experiment end to end and write the report into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Output directory (created). A folder holding another command's outputs is refused; an
        earlier demo's outputs only with ``overwrite`` (see :mod:`reports.workflows.outputs`).
    config : DemoConfig, optional
        Default: ``DemoConfig()`` (the thesis experiment).
    progress : callable(stage, done, total), optional
        Stages: ``"calibrate"``, ``"detect"``, ``"simulate <D> mm"``, ``"project"``, ``"assess"``,
        ``"uncertainty"``, ``"report"``.
    benchmark_dir : path, optional
        Benchmark CSVs to chart (default: ``benchmarks/results`` of the source tree if present).
    overwrite : bool, default False
        Replace an earlier demo's outputs in ``out_dir`` (its stale figures are removed).
    via : {"files", "direct"}, default "files"
        ``files``: the camera's files (circle-grid images, virtual-depth maps) walk detect →
        calibrate → project → assess, as a user's do; ``direct``: the simulator's shortcut (exact
        dot observations plus noise, clouds written straight), for tests.

    Returns
    -------
    DemoResult
    """
    from reports.workflows.outputs import output_dir

    if via not in _SIMULATORS:
        raise ValueError(f"via: expected one of {sorted(_SIMULATORS)}, got {via!r}")

    config = config or DemoConfig()
    config.validate()
    with output_dir(out_dir, "demo", overwrite=overwrite):
        return _run_demo(out_dir, config, progress, benchmark_dir, via)


def _run_demo(
    out_dir: str | Path,
    config: DemoConfig,
    progress: ProgressFn | None,
    benchmark_dir: str | Path | None,
    via: str = "files",
) -> DemoResult:
    from plenoptic import thesis_camera
    from reports.report import summarize
    from reports.workflows.pool import worker_pool
    from targets import BoardSpec, board_truth

    sc = _scene(config)
    prog = progress or (lambda stage, done, total: None)
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    out, acq_dir = _prepare_out_dir(out_dir)
    spec = BoardSpec()
    truth = board_truth(spec)
    camera = thesis_camera(sc, pixel_stride=int(config.pixel_stride))

    t0 = time.perf_counter()
    raw_sections: list = []
    if config.fidelity == "raw":  # rendered micro images, estimated depth (reports.workflows.demo_raw)
        from reports.workflows.demo_raw import simulate_raw_demo

        files, cals, seeds, camera, raw_sections = simulate_raw_demo(
            truth, spec, sc, config, acq_dir, prog, calibration_sigma_px
        )
        sim = _Simulated(files, cals, seeds)
    else:  # analytic: the camera's files (default) or the simulator's shortcut, on worker processes
        with worker_pool(config.workers) as pool:
            sim = _SIMULATORS[via](camera, truth, spec, sc, config, acq_dir, prog, pool)
    timings["simulate_s"] = time.perf_counter() - t0

    # the assessment's workers are its own, fresh ones (metrology.assess_files), as before: a worker
    # that ran numba's parallel kernels first registers with Open3D's threaded ICP 1e-7 mm apart
    t0 = time.perf_counter()
    batch = _assess(sim.files, truth, config, prog)
    sim.finish_images()
    timings["assess_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    side = _side_phase(batch, sim, camera, truth, sc, config, prog)
    timings["side_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    prog("report", 0, 1)
    parameters = {
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()},
        "scene": sc,
        "camera": camera.to_dict(),
        "f_number_source": F_NUMBER_SOURCE,
        "board": spec.to_dict(),
    }
    if benchmark_dir is None:
        benchmark_dir = _default_benchmark_dir()
    report = _write_demo_report(out, batch, sim, camera, truth, parameters, benchmark_dir, side, raw_sections)
    timings["report_s"] = time.perf_counter() - t0
    timings["total_s"] = time.perf_counter() - t_start
    prog("report", 1, 1)
    return DemoResult(
        report_path=report,
        summary=summarize(batch.faces),
        faces=batch.faces,
        failures=batch.failures,
        timings_s=timings,
        out_dir=out,
    )


@dataclass
class _Side:
    """What the side phase made for the report (:func:`_side_phase`)."""

    unc: Any = None
    en_png: bytes | None = None
    deviation: dict | None = None
    recal: dict = field(default_factory=dict)
    comparison_tables: dict = field(default_factory=dict)
    comparison_notes: list = field(default_factory=list)


def _side_phase(
    batch: Any, sim: _Simulated, camera: Any, truth: Any, sc: dict, config: DemoConfig, prog: ProgressFn
) -> _Side:
    """The work between the assessment and the report, side by side.

    Two fresh workers take the statistical comparison of the runs, the re-calibrated runs and
    the deviation map's sample; this process computes the uncertainty budget, then waits for the
    E_n render (a child process); the budget's chart is drawn later, with the report's figures. Each part depends on the
    assessment alone, not on another part, so the report is the one the serial order gave. They
    ran one after the other before (32 s of 198 s on a 2.0 GHz 2-core machine), the second core
    waiting.
    """
    from reports.workflows.deviation import deviation_sample
    from reports.workflows.pool import worker_pool

    side = _Side()
    compared = batch.faces
    if (
        config.fidelity == "raw"
    ):  # raw clouds leave faces empty (holes, refused registrations): compare the measured ones
        compared = compared[np.isfinite(compared["error_mm"])]
    with worker_pool(config.workers) as pool:
        if config.recalibrated_runs:  # [validity] ISO 5725 runs; none in --quick
            prog("recalibrated runs", 0, 1)
        recal = pool.submit(_recalibrated_tables, config, sc)
        comparison = pool.submit(_comparison_tables, compared, camera)
        deviation = pool.submit(deviation_sample, batch.acquisitions, truth)
        side.unc = _demo_uncertainty(batch, sim, camera, truth, sc, config, prog)
        if side.unc is not None and len(side.unc.run):
            from reports.workflows.deviation import en_face_render

            # the E_n render is a child process (pyvista off screen); the budget chart is drawn by
            # the report with its other figures (here it ran alone, 4.5-10 s, after the workers were done)
            side.en_png = en_face_render(side.unc.run, truth)
        side.deviation = deviation.result()
        side.recal = recal.result()
        if config.recalibrated_runs:
            prog("recalibrated runs", 1, 1)
        side.comparison_tables, side.comparison_notes = comparison.result()
    return side


#: Acquisitions per distance the demo's uncertainty budget is computed on (the terms of one set-up
#: differ little between acquisitions; the run budget still averages over all of them). Ten since
#: the budget stopped re-segmenting with segment_faces: they cost less than five did.
_BUDGET_ACQUISITIONS = 10


def _demo_uncertainty(batch: Any, sim: _Simulated, camera: Any, truth: Any, sc: dict, config: Any, prog: Any) -> Any:
    """The budget of one method (``cad`` when run) at every distance, or None when it cannot be made."""
    from reports.workflows.uncertainty import demo_calibration_covariance, run_uncertainty

    if not len(batch.acquisitions):
        return None
    methods = list(dict.fromkeys(batch.acquisitions["method"]))
    method = "cad" if "cad" in methods else methods[0]
    prog("uncertainty", 0, 1)
    cov = {}
    for d, cal in sim.calibrations.items():
        pc = getattr(cal, "covariance", None)  # kept by the calibration; without it, refitted
        if pc is not None:
            cov[d] = (tuple(pc.names), np.asarray(pc.values), np.asarray(pc.covariance))
        else:
            cov[d] = demo_calibration_covariance(camera, cal, terms=sc["calibration_terms"])
    acq = batch.acquisitions[batch.acquisitions["method"] == method]
    view = type(batch)(
        faces=batch.faces[batch.faces["method"] == method],
        acquisitions=acq,
        failures=batch.failures,
        poses=batch.poses,
    )

    def calibration_for(row: Any) -> tuple | None:
        d = float(row.distance_mm)
        return (sim.calibrations[d].model, cov.get(d)) if d in sim.calibrations else None

    unc = run_uncertainty(
        view,
        truth,
        mode="gum",
        calibration_for=calibration_for,
        max_acquisitions=_BUDGET_ACQUISITIONS,
        rng=int(config.seed),
    )
    prog("uncertainty", 1, 1)
    return unc


def _why_75_worse(unc: Any) -> str:
    """The budget's answer to "why is 75 cm worse": U and its shares against the error, per distance."""
    from metrology import coverage_check
    from reports.uncertainty_report import budget_summary

    summ = budget_summary(unc.run)
    parts, ratio = [], {}
    for r in summ.itertuples(index=False):
        g = unc.run[unc.run["distance_mm"] == r.distance_mm] if "distance_mm" in unc.run else unc.run
        cov = coverage_check(g["error_mm"], (g["U_mm"] ** 2 + g["U_ref_mm"] ** 2) ** 0.5)
        mean_abs = float(g["error_mm"].abs().mean())
        ratio[float(r.distance_mm)] = mean_abs / r.median_U_mm if r.median_U_mm > 0 else float("nan")
        parts.append(
            f"{r.distance_mm:g} mm: median U of a face mean {r.median_U_mm:.3f} mm (calibration "
            f"{r.share_calibration:.0%}, noise {r.share_noise:.0%}, registration {r.share_registration:.0%} of the "
            f"variance), mean |error| {mean_abs:.3f} mm = {ratio[float(r.distance_mm)]:.1f} U, |error| <= U on "
            f"{cov['coverage']:.0%} of {cov['n']} faces"
        )
    text = "Uncertainty budget (GUM, per-face mean over the run): " + "; ".join(parts) + "."
    worst = max(ratio, key=lambda d: ratio[d]) if ratio else None
    if len(ratio) >= 2 and ratio[worst] > 2:  # errors beyond 2 U: not explained by the budget's terms
        text += (
            f" The errors exceed what the budget explains most at {worst:g} mm: the difference between the "
            "distances lies in a systematic error the budget does not contain (the depth distortion the core-only "
            "calibration leaves uncorrected), not in calibration covariance, noise or correlation."
        )
    return text


class _Predictor:
    """σ(a_L) of the simulated camera: eq. (2.8)+(2.10) with its noise floor in quadrature.

    The simulator draws its noise from this same model, so the comparison's predicted-vs-measured
    table is a self-check of the simulator (ratios ≈ 1 by construction), not a test of the theory.
    """

    def __init__(self, camera: Any) -> None:
        self.camera = camera

    def sigma_distance_mm(self, distance_mm: Any) -> np.ndarray:
        from plenoptic import expected_sigma_mm

        return expected_sigma_mm(self.camera, distance_mm)


def _comparison_tables(faces: pd.DataFrame, camera: Any) -> tuple[dict[str, pd.DataFrame], list[str]]:
    """The runs (distance × method) compared statistically (metrology.compare_runs), as the report's
    ``comparison_pairwise`` and ``comparison_prediction`` tables, and the report's notes on them."""
    from metrology import compare_runs

    notes: list[str] = []
    if faces["acquisition"].nunique() < 4:  # >= 2 acquisitions per run are needed
        return {}, notes
    try:
        result = compare_runs([faces], labels=["demo"], split_by="auto", n_resamples=999, predictor=_Predictor(camera))
    except ValueError as exc:  # a comparison the data cannot support is noted, not fatal
        notes.append(f"Statistical comparison of the runs skipped: {exc}")
        return {}, notes
    notes.append(
        "The comparison's predicted-vs-measured precision divides the simulator's std by the noise model "
        "that generated it: a self-check of the simulator (ratios ≈ 1 by construction), not a test of "
        "the theory; see the cross-distance fit (tables/validity_cross_distance_fit.csv) for a held-out test."
    )
    tables = {
        "comparison_pairwise": result.pairwise,
        "comparison_prediction": result.prediction,
        "validity_mixed_model": result.mixed_model,
        "validity_friedman": result.friedman,
    }
    return tables, notes


def _recalibrated_tables(config: DemoConfig, sc: dict) -> dict:
    """ISO 5725 across re-calibrated runs at the first distance (``config.recalibrated_runs``; {} for none)."""
    from reports.workflows.validity_runs import recalibrated_table

    if not config.recalibrated_runs:
        return {}
    return recalibrated_table(sc, float(config.distances_mm[0]), int(config.recalibrated_runs), seed=int(config.seed))
