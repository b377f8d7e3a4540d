"""The demo at raw fidelity (``plenometry demo --fidelity raw``): its simulation stage and its report view.

The demo's flow is unchanged but for the capture: at each distance the R12-like camera
(:func:`plenoptic.r12_like_camera`) renders the textured board once (only the sensor window that
sees it), exposes each acquisition with fresh sensor noise and estimates the virtual depth from
the micro images (:func:`plenoptic.iter_raw_capture`); the PCD exports and their manifest are the
analytic path's, beside each raw, virtual-depth map and total-focus image. The camera's own
calibration follows ``config.calibration`` as in the analytic demo (``calibrated`` brings the
thesis scene's fitted ``calibration_sigma_v`` and dot noise with it: the report says so). The
report gains a section with a raw crop, the virtual-depth map and the total-focus image
(:func:`reports.lightfield_figures.raw_views_figure`).
"""

from __future__ import annotations

import base64
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["simulate_raw_demo", "raw_fidelity_note"]


def raw_fidelity_note(pixel_stride: int, calibration: str) -> str:
    """The report's note on what produced a raw-fidelity demo and which inputs were chosen.

    Parameters
    ----------
    pixel_stride : int
        The demo's ``pixel_stride`` (the virtual-depth map's step).
    calibration : str
        The demo's calibration mode.
    """
    from plenoptic import RawFidelity

    f = RawFidelity(step_px=int(pixel_stride))
    cal = "the thesis scene's calibration noise (fitted)" if calibration == "calibrated" else f"the {calibration} model"
    return (
        "Fidelity: raw. Each cloud comes from rendered raw micro images (R12-like camera: 4080 x 3068 px of "
        "5.5 um, 23 px three-type hexagonal MLA, f = 25 mm, B = 0.25 mm) and virtual depth estimated from them "
        f"(seed 001 §2.2), not from the theory's noise. Inputs are physical, none fitted to the thesis' errors: "
        f"a printed random texture of {f.feature_mm:g} mm features at contrast {f.contrast:g}, illuminance "
        f"{f.illuminance:g} (a white pixel at 60 % of full well), a CMV12000-class sensor (13 e- read noise, "
        f"12 bits), {f.rays_per_pixel} rays per pixel, the estimator's defaults; the metric conversion uses {cal}. "
        "The per-face std is therefore a prediction."
    )


def _keep_first(acqs: Iterator[Any], keep: list) -> Iterator[Any]:
    for i, acq in enumerate(acqs):
        if i == 0 and not keep:
            keep.append(acq)
        yield acq


def simulate_raw_demo(
    truth: Any,
    spec: Any,
    sc: dict,
    config: Any,
    acq_dir: Path,
    prog: Callable[[str, int, int], None],
    calibration_sigma_px: Callable[[float, Any], float],
) -> tuple[list[Path], dict[float, Any], dict[str, Any], Any, list]:
    """Calibrate and capture at every distance at raw fidelity (the demo's simulation stage).

    Parameters
    ----------
    truth : BoardTruth
    spec : BoardSpec
    sc : dict
        The effective thesis scene (tilts, calibration settings).
    config : DemoConfig
        ``fidelity == "raw"``; ``pixel_stride`` is the virtual-depth map's step.
    acq_dir : Path
        Where the exports go.
    prog : callable(stage, done, total)
    calibration_sigma_px : callable(distance_mm, table) -> float
        The demo's dot-noise rule (``reports.workflows.demo.calibration_sigma_px``).

    Returns
    -------
    files, calibrations, seeds, camera, sections
        The PCD paths, the calibration per distance, the seeds, the :class:`plenoptic.SimulatedCamera`
        the clouds were converted with (its ``sigma_px``: the estimator's own median parallax noise
        of the first acquisition, measured, so the report's σ curve is eq. 2.8/2.10 with it), and the
        report sections (the raw views).
    """
    from plenoptic import (
        RawFidelity,
        SimulatedCamera,
        board_pose,
        board_window_px,
        camera_calibration,
        iter_raw_capture,
        r12_like_camera,
        write_acquisitions,
    )
    from reports.workflows.simulate_raw import board_scene, with_side_files

    rc = r12_like_camera()
    fid = RawFidelity(step_px=int(config.pixel_stride))
    cam = SimulatedCamera(model=rc.projection_model(), micro_lens_diameter_px=rc.micro_image_grid().diameter_px)
    n_dist = len(config.distances_mm)
    streams = np.random.SeedSequence(int(config.seed)).spawn(2 * n_dist)
    files: list[Path] = []
    cals: dict[float, Any] = {}
    seeds: dict[str, Any] = {"root": int(config.seed), "texture_seed": fid.texture_seed}
    tilt = (float(sc["tilt_x_rad"]), float(sc["tilt_y_rad"]))
    first: list = []
    for k, dist in enumerate(float(d) for d in config.distances_mm):
        prog("calibrate", k, n_dist)
        cal = camera_calibration(
            cam, mode=config.calibration, distance_mm=dist, n_poses=int(sc["calibration_poses"]),
            sigma_px=calibration_sigma_px(dist, sc["calibration_sigma_px"]), sigma_v=float(sc["calibration_sigma_v"]),
            terms=sc["calibration_terms"], rng=np.random.default_rng(streams[2 * k]),
        )  # fmt: skip
        cals[dist] = cal
        pose = board_pose(truth, dist, tilt_x_rad=tilt[0], tilt_y_rad=tilt[1])
        scene, corners = board_scene(truth, pose, fid)
        window = board_window_px(rc, corners)
        prefix = f"d{dist:g}mm"
        seeds[prefix] = {"calibration": cal.parameters.get("seed"), "capture_entropy": str(streams[2 * k + 1].entropy)}
        stage = f"simulate {dist:g} mm (raw)"
        prog(stage, 0, config.acquisitions)
        acqs = iter_raw_capture(
            rc, scene, pose, cal, window_px=window, count=config.acquisitions, fidelity=fid,
            rng=np.random.default_rng(streams[2 * k + 1]),
        )  # fmt: skip
        write_acquisitions(
            acq_dir, _keep_first(with_side_files(acqs, acq_dir, prefix, True), first), camera=cam, calibration=cal,
            board_spec=spec, distance_mm=dist, prefix=prefix, seeds=seeds[prefix], overwrite=True,
            progress=lambda i, name, s=stage: prog(s, i, config.acquisitions),
            extra={"board_tilt_rad": list(tilt), "fidelity": "raw", "raw": fid.to_dict(), "window_px": list(window)},
        )  # fmt: skip
        files += [acq_dir / f"{prefix}_{i + 1:03d}.pcd" for i in range(config.acquisitions)]
    prog("calibrate", n_dist, n_dist)
    lens = first[0].lenses
    cam = cam.replace(sigma_px=float(np.median(lens.sigma_px[lens.reason == 0])))
    return files, cals, seeds, cam, _sections(first[0], rc, fid)


def _sections(acq: Any, camera: Any, fid: Any) -> list:
    from reports.lightfield_figures import raw_views_figure
    from reports.report import ReportSection

    w, h = camera.sensor_size_px
    size = 6 * int(round(camera.mla.diameter_px))  # six micro images across
    crop = ((w - size) // 2, (h - size) // 2, size, size)
    fig = raw_views_figure(acq.raw, acq.virtual_depth_map, acq.total_focus, crop, step_px=fid.step_px)
    counts = acq.counts
    png = base64.b64encode(fig.png).decode("ascii")
    html = (
        f'<figure><img alt="raw crop, virtual-depth map, total-focus image" src="data:image/png;base64,{png}">'
        f"<figcaption>{fig.caption} First acquisition of the first distance: {counts['n_lenses_ok']} of "
        f"{counts['n_lenses']} micro lenses measured (the rest: outside the board, or holes with a reason).</figcaption>"
        "</figure>"
    )
    return [ReportSection(title=fig.title, html=html, slot="optics")]
