"""The demo on files: a camera's native outputs walk detect → calibrate → project → assess.

:func:`run_file_demo` writes what a focused plenoptic camera hands over — per calibration shot a
total-focus image and a virtual-depth map of the circle grid (analytic captures through the
true projection model, :func:`plenoptic.images.render_dot_grid_capture`), per acquisition a
virtual-depth map of the stepped board (the simulator's exact ray-cast hits put on their pixels,
plus the camera's virtual-depth noise σ_v(v), seed 001 eq. 2.8) — and then runs on those files
exactly what a user runs on a real camera's files:

1. :func:`reports.workflows.detect.detect_images` (``plenometry detect``) → ``calib/observations.csv``
   and overlays;
2. :func:`plenoptic.calibrate` (``plenometry calibrate``) from the nominal camera → ``calib/camera.toml``;
3. :func:`reports.workflows.project.project_maps` (``plenometry project``) → ``clouds/*.pcd``;
4. :func:`reports.workflows.assess.assess_batch` (``plenometry assess``) → ``run/`` with the report.

Layout (``out_dir``)::

    grid.toml  camera_nominal.toml  truth.json
    calib/  shot_NN.png  shot_NN_depth.tif  observations.csv  observations_overlays/  camera.toml
    maps/   acq_DDD_NN_depth.tif
    clouds/ acq_DDD_NN_depth.pcd  manifest.json (nominal distance per cloud, for the report)
    run/    faces.csv  summary.csv  report.html
"""

from __future__ import annotations

import contextlib
import json
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["FileDemoResult", "run_file_demo"]


@dataclass(frozen=True)
class FileDemoResult:
    """Paths and figures of a file demo run."""

    out_dir: Path
    report_path: Path
    calibrations: dict[float, Path]
    n_calibration_images: int
    n_acquisitions: int
    calibration_mean_distance_mm: dict[float, float]


def _grid_numbers(spec: Any):
    from plenoptic import PlanarDotGrid

    mark_d = spec.resolved_mark_diameter_mm if spec.mark == "large" else 0.0
    return PlanarDotGrid(
        spec.rows, spec.cols, spec.pitch_mm, spec.dot_diameter_mm, spec.mark_row, spec.mark_col, mark_d,
        spec.plate_size_mm,
    )  # fmt: skip


def _board_depth_map(camera: Any, truth: Any, pose: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    from plenoptic import render_truth

    view = render_truth(camera, truth, pose)
    w, h = camera.model.sensor_size_px
    v = view.v + rng.normal(0.0, 1.0, view.v.shape) * np.nan_to_num(camera.sigma_v(view.v), nan=0.0)
    vmap = np.full((h, w), np.nan)
    xi, yi = np.rint(view.x_px).astype(int), np.rint(view.y_px).astype(int)
    inside = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
    vmap[yi[inside], xi[inside]] = v[inside]
    return vmap


def run_file_demo(
    out_dir: str | Path,
    *,
    distances_mm: Sequence[float] = (450.0, 750.0),
    acquisitions: int = 3,
    calibration_poses: int = 8,
    terms: str = "none",
    seed: int = 2021,
    pixel_stride: int = 1,
    progress: Callable[[str, int, int], None] | None = None,
    on_skipped: Callable[[str, str, str], None] | None = None,
) -> FileDemoResult:
    """Simulate a camera's files and run detect → calibrate → project → assess on them.

    Parameters
    ----------
    out_dir : path
        A new or empty directory.
    distances_mm : sequence of float, default (450, 750)
        Working distances; one calibration (``calibration_poses`` grid shots at 0.75–1.25 × the
        distance) and ``acquisitions`` board maps each.
    acquisitions : int, default 3
    calibration_poses : int, default 8
    terms : str, default "none"
        Calibration terms (``plenometry calibrate --terms``).
    seed : int, default 2021
    pixel_stride : int, default 1
        Of the board's ray casting and of the projection.
    progress : callable(stage, done, total), optional
    on_skipped : callable(input, stage, message), optional

    Returns
    -------
    FileDemoResult
    """
    from plenoptic import (
        board_pose,
        calibrate,
        default_camera,
        render_dot_grid_capture,
        target_poses,
        thesis_camera,
        write_depth_map,
        write_image,
    )
    from reports.workflows.assess import assess_batch
    from reports.workflows.detect import detect_images
    from reports.workflows.project import project_maps
    from targets import BoardSpec, CircleGridSpec, board_truth

    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ValueError(f"--out: {out} exists and is not an empty directory")
    prog = progress or (lambda *_: None)
    rng = np.random.default_rng(seed)
    camera = thesis_camera(pixel_stride=pixel_stride)
    nominal = default_camera()
    spec = CircleGridSpec()
    truth = board_truth(BoardSpec())
    (out / "calib").mkdir(parents=True)
    (out / "maps").mkdir()
    spec.to_toml(out / "grid.toml")
    nominal.to_toml(out / "camera_nominal.toml")
    calibrations: dict[float, Path] = {}
    quality: dict[float, float] = {}
    n_images = 0
    maps: list[Path] = []
    for i, dist in enumerate(distances_mm):
        cdir = out / "calib" / f"d{int(round(dist))}"
        cdir.mkdir()
        poses = target_poses(
            calibration_poses, model=camera.model, distance_mm=float(dist), rng=int(rng.integers(2**31))
        )
        images, depths = [], []
        for k, pose in enumerate(poses):
            prog("calibration shots", i * len(poses) + k, len(distances_mm) * len(poses))
            cap = render_dot_grid_capture(
                camera.model, _grid_numbers(spec), pose, blur_sigma_px=0.8, noise_sigma=0.005, sigma_v=0.002,
                rng=int(rng.integers(2**31)),
            )  # fmt: skip
            images.append(write_image(cdir / f"shot_{k:02d}.png", cap.total_focus * 65535, bit_depth=16))
            depths.append(write_depth_map(cdir / f"shot_{k:02d}_depth.tif", cap.virtual_depth))
        n_images += len(images)
        prog("detect", i, len(distances_mm))
        det = detect_images(images, spec, depth_maps=depths, out=cdir / "observations.csv", on_skipped=on_skipped)
        prog("calibrate", i, len(distances_mm))
        cal = calibrate(det.observations, nominal, terms=terms)
        calibrations[float(dist)] = cal.model.to_toml(
            cdir / "camera.toml", calibration_info=cal.calibration_info(str(det.path))
        )
        quality[float(dist)] = float(cal.mean_distance_mm)
        for a in range(int(acquisitions)):
            prog("board maps", i * acquisitions + a, len(distances_mm) * acquisitions)
            vmap = _board_depth_map(camera, truth, board_pose(truth, float(dist)), rng)
            maps.append(write_depth_map(out / "maps" / f"acq_{int(round(dist)):03d}_{a:02d}_depth.tif", vmap))
    clouds: list[str] = []
    for dist in distances_mm:
        from plenoptic import ProjectionModel

        mine = [m for m in maps if m.name.startswith(f"acq_{int(round(dist)):03d}_")]
        prog("project", len(clouds), len(maps))
        res = project_maps(mine, ProjectionModel.from_toml(calibrations[float(dist)]), out / "clouds",
                           pixel_stride=pixel_stride, on_skipped=on_skipped)  # fmt: skip
        clouds += [p for p in res.table["pcd"] if p]
    # the nominal distance of each acquisition, for the report's grouping (as the simulator's manifest)
    entries = [
        {
            "file": Path(c).name,
            "distance_mm": float(Path(c).name.split("_")[1]),
            "run": f"{Path(c).name.split('_')[1]} mm",
        }
        for c in clouds
    ]
    (out / "clouds" / "manifest.json").write_text(json.dumps({"acquisitions": entries}, indent=2))
    prog("assess", 0, 1)
    assessed = assess_batch(clouds, out / "run", method="all", on_skipped=on_skipped)
    (out / "truth.json").write_text(
        json.dumps(
            {"true_camera": camera.to_dict(), "distances_mm": list(map(float, distances_mm))}, indent=2, default=str
        )
    )
    return FileDemoResult(
        out_dir=out,
        report_path=assessed.path,
        calibrations=calibrations,
        n_calibration_images=n_images,
        n_acquisitions=len(maps),
        calibration_mean_distance_mm=quality,
    )


# ---------------------------------------------------------------------------- the main demo's files
@dataclass
class DemoFiles:
    """What :func:`demo_files` wrote and ran, per distance.

    Attributes
    ----------
    files : list of Path
        The projected clouds (``acquisitions/dDmm_NNN.pcd``), in order, with their manifest.
    calibrations : dict of float to plenoptic.CameraCalibration
        The calibration made from each distance's detected images (``mode = "calibrated"``).
    seeds : dict
        Root seed and, per distance, the calibration and capture streams.
    overlays : dict of float to list of Path
        The detection overlays of each distance's calibration images.
    depth_maps : list of Path
        The acquisitions' virtual-depth maps (``maps/dDmm_NNN.tif``), aligned with ``files``.
    detection : pandas.DataFrame
        Per calibration image: ``distance_mm`` plus the columns of ``DetectionOutput.images``
        and ``centre_rms_px`` (detected vs exact projected centres: what detection added).
    """

    files: list[Path]
    calibrations: dict
    seeds: dict
    overlays: dict
    depth_maps: list[Path]
    detection: Any


def _dot_errors(camera: Any, spec: Any, pose: np.ndarray, sigma_px: float, sigma_v: float, gen: np.random.Generator):
    """Per-dot errors of one calibration shot: a lateral displacement (``sigma_px`` in the image,
    turned into target mm by the local scale ``pixel_size (Z - f) / f`` of the zero-term chain)
    and a virtual-depth error (``sigma_v`` at v = 2)."""
    from plenoptic import PlanarDotGrid

    grid = _grid_numbers(spec)
    m = camera.model
    z = (grid.centres_mm() @ pose[:3, :3].T + pose[:3, 3])[:, 2]
    mm_per_px = m.pixel_size_mm * (z - m.focal_length_mm) / m.focal_length_mm
    offsets = gen.normal(0.0, float(sigma_px), (z.size, 2)) * mm_per_px[:, None]
    dv = gen.normal(0.0, float(sigma_v), z.size)
    return PlanarDotGrid(**{**grid.__dict__, "offsets_mm": offsets}), dv


def _calibration_shots(camera, spec, dist, poses, sigma_px, sigma_v, cdir, gen):
    """Render, write and return (images, depth maps, exact projected centres) of one distance."""
    from plenoptic import render_dot_grid_capture, write_depth_map, write_image

    images, depths, exact = [], [], []
    grid0 = _grid_numbers(spec)
    for k, pose in enumerate(poses):
        grid, dv = _dot_errors(camera, spec, pose, sigma_px, sigma_v, gen)
        cap = render_dot_grid_capture(
            camera.model, grid, pose, blur_sigma_px=_SHOT_BLUR_PX, noise_sigma=_SHOT_NOISE,
            sigma_v=float(np.nan_to_num(camera.sigma_v(np.array([2.0]))[0])), dot_depth_offsets=dv,
            rng=int(gen.integers(2**31)),
        )  # fmt: skip
        # 16-bit TIFF: uncompressed, written in a tenth of the time of a PNG
        images.append(write_image(cdir / f"shot_{k:02d}.tif", cap.total_focus * 65535, bit_depth=16, overwrite=True))
        depths.append(write_depth_map(cdir / f"shot_{k:02d}_depth.tif", cap.virtual_depth, overwrite=True))
        drawn = grid0.centres_mm() + np.column_stack([grid.offsets_mm, np.zeros(len(grid.offsets_mm))])
        both = []
        for c in (drawn, grid0.centres_mm()):  # the drawn dots, the nominal grid
            xp, yp, _ = camera.model.to_virtual(c @ pose[:3, :3].T + pose[:3, 3])
            both.append(np.column_stack([xp, yp]))
        exact.append(both)
    return images, depths, exact


#: Blur (px) and noise (of full scale) of the rendered calibration shots: a sharp total-focus image
#: of good contrast; the per-dot displacement carries the scene's calibration noise
_SHOT_BLUR_PX = 0.8
_SHOT_NOISE = 0.005


def _nominal(model: Any) -> Any:
    """The calibration's start: the lens's datasheet values a few per cent off and an ideal lens
    (every optional term zero), as :func:`plenoptic.camera_calibration` starts."""
    from plenoptic import ProjectionModel

    return ProjectionModel(  # the optional terms keep their default: zero
        focal_length_mm=model.focal_length_mm * 1.02,
        focus_distance_mm=model.focus_distance_mm * 1.03,
        mla_sensor_distance_mm=model.mla_sensor_distance_mm * 1.05,
        pixel_size_mm=model.pixel_size_mm,
        principal_point_px=model.principal_point_px,
        sensor_size_px=model.sensor_size_px,
        min_virtual_depth=model.min_virtual_depth,
    )


def _calibrate_from_images(camera, spec, scene, dist, sigma_px, cdir, gen, progress):
    """``plenometry detect`` then ``plenometry calibrate`` on one distance's rendered shots."""
    import pandas as pd

    from plenoptic import CameraCalibration, ProjectionModel, calibrate, target_poses
    from reports.workflows.detect import detect_images

    n_poses = int(scene["calibration_poses"])
    sigma_v = float(scene["calibration_sigma_v"])
    poses = target_poses(n_poses, model=camera.model, distance_mm=float(dist), rng=int(gen.integers(2**31)))
    images, depths, exact = _calibration_shots(camera, spec, dist, poses, sigma_px, sigma_v, cdir, gen)
    nominal = _nominal(camera.model)
    nominal_path = nominal.to_toml(cdir / "camera_nominal.toml", overwrite=True)
    progress("detect", 0, len(images))
    det = detect_images(
        images, spec, depth_maps=depths, out=cdir / "observations.csv", camera=ProjectionModel.from_toml(nominal_path),
        overwrite=True, progress=lambda done, n, name: progress("detect", done, n),
    )  # fmt: skip
    table = det.images.copy()
    obs = det.observations
    rms = {"centre_rms_px": [], "centre_vs_grid_rms_px": []}
    for k, pair in enumerate(exact):
        o = obs[obs["pose"] == k]
        idx = (o["row"] * spec.cols + o["col"]).to_numpy()
        for key, ex in zip(rms, pair):
            err = np.hypot(o["x_px"].to_numpy() - ex[idx, 0], o["y_px"].to_numpy() - ex[idx, 1])
            rms[key].append(float(np.sqrt(np.mean(err**2))) if err.size else float("nan"))
    for key, values in rms.items():
        table[key] = values
    table.insert(0, "distance_mm", float(dist))
    res = calibrate(det.path, nominal, terms=scene["calibration_terms"], sigma_px=max(sigma_px, 1e-3),
                    sigma_v=max(sigma_v, 1e-5))  # fmt: skip
    cov = res.parameter_covariance()
    res.model.to_toml(
        cdir / "camera.toml", overwrite=True, calibration_info=res.calibration_info(str(det.path)), covariance=cov
    )
    quality = {key: float(getattr(res, key)) for key in ("mean_distance_mm", "std_distance_mm", "max_distance_mm")}
    # per dot where it was seen and its residual, as plenoptic.camera_calibration keeps them
    seen = obs[["pose", "point", "x_px", "y_px"]].drop_duplicates(["pose", "point"])
    resid = res.residuals.merge(seen, on=["pose", "point"], how="left", validate="one_to_one")
    front = ["pose", "point", "x_px", "y_px"]
    cal = CameraCalibration(
        model=res.model, mode="calibrated", quality=quality, covariance=cov,
        residuals=resid[front + [c for c in resid.columns if c not in front]],
        parameters={
            "distance_mm": float(dist), "n_poses": n_poses, "sigma_px": float(sigma_px), "sigma_v": sigma_v,
            "source": "files", "n_observations": int(len(obs)), "camera_file": str(cdir / "camera.toml"),
        },
    )  # fmt: skip
    overlays = [Path(p) for p in table.get("overlay", pd.Series(dtype=str)).dropna()]
    return cal, overlays, table


def _total_focus(camera: Any, view: Any, texture_seed: int) -> np.ndarray:
    """The total-focus image (8-bit) of a board view: the print's contrast field at each ray's hit,
    one sample per ``pixel_stride``² block (repeated to the sensor size), background elsewhere."""
    k = int(camera.pixel_stride)
    w, h = camera.model.sensor_size_px
    small = np.full(((h + k - 1) // k, (w + k - 1) // k), 0.15)
    c = view.contrast(camera.dropout_scale_mm, texture_seed)
    small[np.rint(view.y_px / k).astype(int), np.rint(view.x_px / k).astype(int)] = np.clip(0.55 + 0.15 * c, 0, 1)
    return np.rint(np.repeat(np.repeat(small, k, axis=0), k, axis=1)[:h, :w] * 255)


def _draw_seeds(gen: np.random.Generator, count: int) -> list[int]:
    """The seeds :func:`plenoptic.acquire` draws from ``gen``, one per acquisition, in order: drawn
    first, the acquisitions can be made in any order (in parallel) and equal the sequential ones."""
    return [int(gen.integers(0, 2**31 - 1)) for _ in range(int(count))]


#: The array fields of a :class:`plenoptic.TrueView`, as saved for the worker processes
_VIEW_ARRAYS = ("board_from_camera", "points_mm", "x_px", "y_px", "v", "surface_xy_mm", "ray_dirs")
#: The view loaded by this (worker) process, by folder: read once per distance, not once per task
_VIEWS: dict[str, Any] = {}


def _save_view(view: Any, folder: Path, texture: tuple[float, int] | None = None) -> Path:
    """A ray-cast view as ``.npy`` files (exact float64): rendered once, read by every worker.

    ``texture`` ``(scale_mm, seed)``: the print's contrast field at the hits is saved too (the
    parent computed it for the total-focus image; each worker computed it again, 1.3 s a time).
    """
    folder.mkdir(parents=True, exist_ok=True)
    for name in _VIEW_ARRAYS:
        np.save(folder / f"{name}.npy", np.asarray(getattr(view, name)))
    meta = {"n_rays": int(view.n_rays), "n_unmappable": int(view.n_unmappable)}
    if texture is not None:
        np.save(folder / "contrast.npy", view.contrast(*texture))
        meta["texture"] = [float(texture[0]), int(texture[1])]
    (folder / "counts.json").write_text(json.dumps(meta))
    return folder


def _load_view(folder: Path) -> Any:
    from plenoptic import TrueView

    key = str(folder)
    if key not in _VIEWS:
        _VIEWS.clear()  # one view at a time: the chunks come a distance after the other
        arrays = {name: np.load(folder / f"{name}.npy") for name in _VIEW_ARRAYS}
        meta = json.loads((folder / "counts.json").read_text())
        texture = meta.pop("texture", None)
        view = TrueView(**arrays, **meta)
        if texture is not None:
            view.preload_contrast(float(texture[0]), int(texture[1]), np.load(folder / "contrast.npy"))
        _VIEWS[key] = view
    return _VIEWS[key]


def _write_total_focus(camera: Any, view: Any, texture_seed: int, names: Sequence[Path]) -> None:
    """The total-focus image of each acquisition: the board does not move and the print does not
    change, so it is one image; encoded once, its bytes written to every name."""
    from _plenometry import atomic_write_bytes
    from plenoptic import write_image

    if not names:
        return
    first = write_image(names[0], _total_focus(camera, view, texture_seed), bit_depth=8, overwrite=True)
    data = first.read_bytes()
    for name in names[1:]:
        atomic_write_bytes(name, data, overwrite=True)


def _acquisition_chunk(
    camera: Any, view_dir: Path, prefix: str, items: Sequence[tuple[int, int]], texture_seed: int,
    maps_dir: Path, acq_dir: Path, camera_toml: Path,
) -> tuple[list[Path], list[dict], list[dict]]:  # fmt: skip
    """Acquisitions ``(index, seed)`` of one distance through the TRUE optics: each one's
    virtual-depth map (``dDmm_NNN.tif``), then ``plenometry project`` of those maps with the
    distance's calibration (``camera.toml``); runs in a worker process.

    Returns (maps, manifest entries, projection rows with the PCD's ``sha256``).
    """
    from _plenometry import sha256_file
    from plenoptic import ProjectionModel, acquire, depth_map_from_points, write_depth_map
    from reports.workflows.project import project_maps

    view = _load_view(view_dir)
    maps, entries = [], []
    for i, seed in items:
        acq = acquire(camera, view, camera.model, seed=seed, texture_seed=texture_seed)
        vmap, n_dropped = depth_map_from_points(camera.model, acq.points_mm)
        maps.append(write_depth_map(maps_dir / f"{prefix}_{i + 1:03d}.tif", vmap, overwrite=True))
        entries.append(
            {"board_from_camera": np.asarray(acq.board_from_camera).tolist(), "seed": acq.seed,
             "counts": {**acq.counts, "n_not_on_map": n_dropped}}
        )  # fmt: skip
    proj = project_maps(maps, ProjectionModel.from_toml(camera_toml), acq_dir,
                        pixel_stride=int(camera.pixel_stride), overwrite=True)  # fmt: skip
    rows = proj.table.to_dict("records")
    for row in rows:  # hashed here, in the worker, while the file is in the page cache
        row["sha256"] = sha256_file(row["pcd"]) if row["status"] == "ok" else ""
    return maps, entries, rows


def _write_manifest(acq_dir: Path, entries: list[dict], runs: dict, board_spec: Any) -> Path:
    """``acquisitions/manifest.json`` in the simulator's format (what ``assess`` reads per file)."""
    import hashlib

    from _plenometry import atomic_write_bytes, jsonable

    for e in entries:  # a hash the writer took of the written file stands
        if not e.get("sha256"):
            e["sha256"] = hashlib.sha256((acq_dir / e["file"]).read_bytes()).hexdigest()
    manifest = {
        "format": "plenometry-simulation/1",
        "units": "mm",
        "frame": "camera (origin main lens, +z to the scene)",
        "board": jsonable(board_spec.to_dict()),
        "runs": jsonable(runs),
        "acquisitions": sorted(entries, key=lambda e: e["file"]),
    }
    path = acq_dir / "manifest.json"
    atomic_write_bytes(path, (json.dumps(jsonable(manifest), indent=2) + "\n").encode(), overwrite=True)
    return path


def demo_files(
    camera: Any,
    truth: Any,
    board_spec: Any,
    scene: dict,
    out_dir: str | Path,
    *,
    distances_mm: Sequence[float],
    acquisitions: int,
    seed: int,
    calibration_sigma_px: Callable[[float], float],
    conditions: Callable[[float], dict],
    progress: Callable[[str, int, int], None] | None = None,
    texture_seed: int = 12345,
    calibration_mode: str = "calibrated",
    workers: int | None = None,
    pool: Any = None,
) -> DemoFiles:
    """The demo's camera files and the commands a user runs on them, per distance.

    1. ``calibration/dDmm/shot_NN.png`` + ``shot_NN_depth.tif``: circle-grid captures at
       ``scene["calibration_poses"]`` poses through the true optics
       (:func:`plenoptic.render_dot_grid_capture`); each dot is displaced by
       ``calibration_sigma_px(D)`` px and its depth errs by ``calibration_sigma_v`` (the scene's
       fitted calibration noise, as the direct path draws it, here put into the files);
    2. ``plenometry detect`` (:func:`reports.workflows.detect.detect_images`) →
       ``observations.csv`` + overlays; ``plenometry calibrate`` (:func:`plenoptic.calibrate`) from
       ``camera_nominal.toml`` → ``camera.toml``;
    3. ``maps/dDmm_NNN.tif`` (+ ``_total_focus.png``): the board's virtual-depth maps through the
       true optics with the camera's noise (:func:`plenoptic.acquire`, then
       :func:`plenoptic.depth_map_from_points`);
    4. ``plenometry project`` (:func:`reports.workflows.project.project_maps`) with that
       distance's ``camera.toml`` → ``acquisitions/dDmm_NNN.pcd``, and their manifest.

    Parameters
    ----------
    camera : SimulatedCamera
        The true camera (optics and noise).
    truth : BoardTruth
    board_spec : BoardSpec
    scene : dict
        The effective scene (:data:`plenoptic.THESIS_SCENE` keys).
    out_dir : path
        The demo's output directory (``calibration/``, ``maps/``, ``acquisitions/`` go in it).
    distances_mm : sequence of float
    acquisitions : int
        Per distance.
    seed : int
        Root seed: two streams per distance (calibration, capture), as the direct path.
    calibration_sigma_px : callable(distance_mm) -> float
        The calibration's dot-detection noise at a distance (px).
    conditions : callable(distance_mm) -> dict
        The run's recorded conditions (ISO 5725).
    progress : callable(stage, done, total), optional
    texture_seed : int, default 12345
    calibration_mode : {"calibrated", "true", "perturbed"}, default "calibrated"
        ``calibrated``: steps 1–2. Otherwise no shots: ``camera.toml`` holds the true (or
        perturbed, :func:`plenoptic.camera_calibration`) model, and step 4 projects with it.
    workers : int, optional
        Processes the work is spread over (default one per core; 1: all in this process): the
        distances' calibrations side by side (while this process ray-casts the board), then the
        acquisitions in chunks. Each acquisition's seed is drawn first, in order, so the files
        are those of the sequential run whatever the number of workers.
    pool : executor, optional
        A running pool (:func:`reports.workflows.pool.worker_pool`) to use instead of starting
        ``workers`` processes.

    Returns
    -------
    DemoFiles
    """
    import pandas as pd

    from plenoptic import board_pose
    from reports.workflows.pool import done_future, worker_pool
    from targets import CircleGridSpec

    grid = CircleGridSpec()
    out = Path(out_dir)
    prog = progress or (lambda *_: None)
    acq_dir, maps_dir = out / "acquisitions", out / "maps"
    maps_dir.mkdir(parents=True, exist_ok=True)
    streams = np.random.SeedSequence(int(seed)).spawn(2 * len(distances_mm))
    result = DemoFiles(files=[], calibrations={}, seeds={"root": int(seed), "texture_seed": texture_seed},
                       overlays={}, depth_maps=[], detection=None)  # fmt: skip
    tilt = (float(scene["tilt_x_rad"]), float(scene["tilt_y_rad"]))
    dists = [float(d) for d in distances_mm]
    n_acq = int(acquisitions)
    entries, runs, tables = [], {}, []
    own = contextlib.nullcontext(pool) if pool is not None else worker_pool(workers)
    with own as pool, tempfile.TemporaryDirectory(prefix="plenometry-views-") as tmp:
        # 1. each distance's calibration, in the workers; meanwhile this process ray-casts the board
        cals = {}
        for k, dist in enumerate(dists):
            cdir = out / "calibration" / f"d{dist:g}mm"
            cdir.mkdir(parents=True, exist_ok=True)
            if calibration_mode == "calibrated":
                gen = np.random.default_rng(streams[2 * k])
                cals[k] = pool.submit(_calibrate_from_images, camera, grid, scene, dist, calibration_sigma_px(dist),
                                      cdir, gen, _no_progress)  # fmt: skip
            else:  # the camera file a user would be handed: the true (or a perturbed) model
                from plenoptic import camera_calibration

                cal = camera_calibration(camera, mode=calibration_mode)
                cal.model.to_toml(cdir / "camera.toml", overwrite=True)
                cals[k] = done_future((cal, [], None))
        views, seeds = {}, {}
        for k, dist in enumerate(dists):
            from plenoptic import render_truth

            cap = streams[2 * k + 1]
            result.seeds[f"d{dist:g}mm"] = {
                "capture_entropy": str(cap.entropy),
                "capture_spawn_key": list(cap.spawn_key),
            }
            view = render_truth(camera, truth, board_pose(truth, dist, tilt_x_rad=tilt[0], tilt_y_rad=tilt[1]))
            names = [maps_dir / f"d{dist:g}mm_{i + 1:03d}_total_focus.png" for i in range(n_acq)]
            _write_total_focus(camera, view, texture_seed, names)
            texture = (camera.dropout_scale_mm, texture_seed) if camera.dropout > 0 else None
            views[k] = _save_view(view, Path(tmp) / f"view{k}", texture)
            seeds[k] = _draw_seeds(np.random.default_rng(cap), n_acq)  # as acquire draws them, in order
            del view
        # 2. per distance, once calibrated: acquisitions -> depth maps -> project, in chunks over the workers;
        # a distance's chunks go out as soon as its calibration is done (the other one may take
        # longer: waited for in distance order, a worker that had finished sat idle)
        chunks, detection = {}, {}
        for n_done, k in enumerate(_in_completion_order(cals)):
            dist = dists[k]
            prog("calibrate", n_done, len(dists))
            cal, overlays, table = cals[k].result()
            detection[k] = table
            result.calibrations[dist], result.overlays[dist] = cal, overlays
            items = list(enumerate(seeds[k]))
            step = max(1, -(-n_acq // (4 * max(1, pool.n_workers))))  # ~4 chunks per worker and distance
            chunks[k] = [
                pool.submit(_acquisition_chunk, camera, views[k], f"d{dist:g}mm", items[a : a + step], texture_seed,
                            maps_dir, acq_dir, out / "calibration" / f"d{dist:g}mm" / "camera.toml")
                for a in range(0, n_acq, step)
            ]  # fmt: skip
        prog("calibrate", len(dists), len(dists))
        tables = [detection[k] for k in range(len(dists)) if detection[k] is not None]  # in distance order
        result.calibrations = {d: result.calibrations[d] for d in dists}
        result.overlays = {d: result.overlays[d] for d in dists}
        done = 0
        for k, dist in enumerate(dists):
            prefix, stage = f"d{dist:g}mm", f"simulate {dist:g} mm"
            prog(stage, 0, n_acq)
            for fut in chunks[k]:  # in order, so the files' order is the sequential one
                maps, acq_entries, rows = fut.result()
                entries += _ok_entries(maps, acq_entries, rows, dist, prefix, conditions(dist), acq_dir, result)
                result.depth_maps += maps
                done += len(maps)
                prog(stage, int(maps[-1].stem.rsplit("_", 1)[1]), n_acq)
                prog("project", done, len(dists) * n_acq)
            cal = result.calibrations[dist]
            runs[prefix] = {"distance_mm": dist, "camera": camera.to_dict(), "calibration": cal.to_dict(),
                            "seeds": result.seeds[prefix], "conditions": conditions(dist), "board_tilt_rad": list(tilt),
                            "path": "files: detect -> calibrate -> project"}  # fmt: skip
    _write_manifest(acq_dir, entries, runs, board_spec)
    result.detection = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    return result


def _in_completion_order(futures: dict[int, Any]) -> Iterator[int]:
    """The keys of ``futures``, each as soon as its future has finished (ties in key order)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    pending = dict(futures)
    while pending:
        done, _ = wait(list(pending.values()), return_when=FIRST_COMPLETED)
        for k in [k for k, f in pending.items() if f in done]:
            del pending[k]
            yield k


def _ok_entries(maps, acq_entries, rows, dist, prefix, conditions, acq_dir, result) -> list[dict]:
    """The manifest entries of one chunk's projected clouds (a map ``project`` skipped is left out:
    it is reported in the projection table and its cloud is not assessed)."""
    out = []
    for m, e, row in zip(maps, acq_entries, rows):
        if row["status"] != "ok":
            continue
        name = Path(row["pcd"]).name
        counts = {c: int(row[c]) for c in ("ok", "no_depth", "below_v_min", "behind_lens", "outside_sensor")}
        e.update(file=name, distance_mm=dist, run=prefix, depth_map=str(m), conditions=conditions,
                 sha256=row["sha256"])  # fmt: skip
        e["counts"] = {**e["counts"], "projection": counts}
        out.append(e)
        result.files.append(acq_dir / name)
    return out


def _no_progress(*_: Any) -> None:
    """The progress of work done in a worker process (reported by the caller when it returns)."""
