"""``plenometry simulate --fidelity raw``: the board through rendered micro images and estimated depth.

The same files as the analytic path (``PREFIX_001.pcd, ...`` and ``manifest.json``, so ``assess``
and the rest run on them), plus what the camera recorded and estimated, per acquisition:
``PREFIX_001_raw.png`` (16-bit raw of the whole sensor), ``PREFIX_001_vdepth.tiff`` (float32
virtual depth, NaN = none) and ``PREFIX_001_totalfocus.png``; and once per run the
``PREFIX_calib.xml`` (RayCalibData) and ``PREFIX_camera.toml`` (``[camera]`` + ``[mla]``), which
``plenometry depth`` reads back.

The camera is :func:`plenoptic.r12_like_camera` unless ``--camera`` names a camera TOML with an
``[mla]`` table (:func:`plenoptic.write_raw_camera`). ``--calibration auto`` is ``true`` here: the
raw path predicts the image-formation noise from physical inputs, and ``calibrated`` would bring
in the thesis scene's fitted ``calibration_sigma_v``; ask for it explicitly.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from reports.workflows.run_config import SimulateSettings

__all__ = ["raw_camera", "simulate_raw", "board_scene", "with_side_files"]


def raw_camera(settings: SimulateSettings) -> Any:
    """The tracer's camera: ``--camera`` (with an ``[mla]`` table) or the R12-like default."""
    from plenoptic import r12_like_camera, raw_camera_from_toml

    return r12_like_camera() if settings.camera is None else raw_camera_from_toml(settings.camera)


def board_scene(truth: Any, board_from_camera: np.ndarray, fidelity: Any) -> tuple[Any, np.ndarray]:
    """The textured stepped board as a tracer scene, and its bounding corners in the camera frame.

    Parameters
    ----------
    truth : BoardTruth
    board_from_camera : ndarray (4, 4)
    fidelity : RawFidelity
        Texture, light.
    """
    from plenoptic import board_height_field, stepped_board

    spec, faces = truth.spec, truth.faces
    blocks = faces[["x_min_mm", "x_max_mm", "y_min_mm", "y_max_mm"]].to_numpy(dtype=np.float64)
    size = (spec.plate_size_x_mm, spec.plate_size_y_mm)
    heights, cell = board_height_field(size, truth.plate_top_z_mm, blocks, faces["z_mm"].to_numpy(np.float64))
    cfb = np.linalg.inv(np.asarray(board_from_camera, dtype=np.float64))
    scene = stepped_board(
        heights, cell, cfb, texel_mm=fidelity.texel_mm, feature_mm=fidelity.feature_mm,
        contrast=fidelity.contrast, rng=fidelity.texture_seed, illuminance=fidelity.illuminance,
    )  # fmt: skip
    zs = (float(truth.plate_top_z_mm), float(np.max(heights)))
    corners_b = np.array([[x, y, z] for x in (0.0, size[0]) for y in (0.0, size[1]) for z in zs])
    return scene, corners_b @ cfb[:3, :3].T + cfb[:3, 3]


def with_side_files(acqs: Iterator[Any], out: Path, prefix: str, overwrite: bool) -> Iterator[Any]:
    """Write each acquisition's raw, virtual-depth map and total-focus image as it passes.

    Parameters
    ----------
    acqs : iterator of RawAcquisition
    out : Path
        Output directory.
    prefix : str
        File-name stem (``PREFIX_001_raw.png``, ...).
    overwrite : bool
        Replace files of the same names.
    """
    from plenoptic import write_depth_map, write_image

    for i, acq in enumerate(acqs):
        stem = f"{prefix}_{i + 1:03d}"
        write_image(out / f"{stem}_raw.png", acq.raw, bit_depth=16, overwrite=overwrite)
        write_depth_map(out / f"{stem}_vdepth.tiff", acq.virtual_depth_map, overwrite=overwrite)
        tf = np.nan_to_num(acq.total_focus, nan=0.0)
        tf8 = np.clip(np.rint(255.0 * tf / max(float(tf.max()), 1e-12)), 0, 255)
        write_image(out / f"{stem}_totalfocus.png", tf8, bit_depth=8, overwrite=overwrite)
        yield acq


def simulate_raw(
    st: SimulateSettings,
    distance_mm: float,
    out: Path,
    overwrite: bool,
    progress: Callable[[int, str], None] | None,
    *,
    mode: str,
    perturbation: dict[str, float],
) -> tuple[Path, str]:
    """Run the raw-fidelity capture (see the module notes); returns the manifest path and the calibration mode.

    Parameters
    ----------
    st : SimulateSettings
        ``fidelity == "raw"``; checked by :func:`reports.workflows.simulate.simulate`.
    distance_mm : float
        The working distance.
    out : Path
        Output directory.
    overwrite : bool
        Replace files of the same names.
    progress : callable(done, name), optional
        Called after each acquisition.
    mode : str
        The calibration mode, ``auto`` resolved (to ``true`` here, see the module notes).
    perturbation : dict
        ``--perturb`` parsed (for ``mode == "perturbed"``).
    """
    from plenoptic import (
        RawFidelity,
        SimulatedCamera,
        board_pose,
        board_window_px,
        camera_calibration,
        iter_raw_capture,
        mla_table,
        write_acquisitions,
        write_calib_xml,
        write_raw_camera,
    )
    from targets import BoardSpec, board_truth

    spec = BoardSpec.from_toml(Path(st.board)) if st.board is not None else BoardSpec()
    truth = board_truth(spec)
    rc = raw_camera(st)
    fid = RawFidelity(rays_per_pixel=st.rays_per_pixel, step_px=st.pixel_stride)
    cam = SimulatedCamera(model=rc.projection_model(), micro_lens_diameter_px=rc.micro_image_grid().diameter_px)
    gen = np.random.default_rng(st.seed)
    cal = camera_calibration(
        cam, mode=mode, distance_mm=distance_mm, sigma_px=st.calibration_sigma_px, perturbation=perturbation,
        terms="none" if st.calibration_terms is None else st.calibration_terms, rng=gen,
    )  # fmt: skip
    pose = board_pose(
        truth, distance_mm, tilt_x_rad=math.radians(st.tilt_x_deg), tilt_y_rad=math.radians(st.tilt_y_deg)
    )
    scene, corners = board_scene(truth, pose, fid)
    window = board_window_px(rc, corners)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_calib_xml(out / f"{st.prefix}_calib.xml", rc.calib_data(), overwrite=overwrite)
    write_raw_camera(out / f"{st.prefix}_camera.toml", rc, overwrite=overwrite)
    acqs = iter_raw_capture(rc, scene, pose, cal, window_px=window, count=st.count, fidelity=fid, rng=gen)
    manifest = write_acquisitions(
        out, with_side_files(acqs, out, st.prefix, overwrite), camera=cam, calibration=cal, board_spec=spec,
        distance_mm=distance_mm, prefix=st.prefix, seeds={"seed": st.seed}, overwrite=overwrite, progress=progress,
        extra={
            "board_tilt_deg": [st.tilt_x_deg, st.tilt_y_deg], "fidelity": "raw", "raw": fid.to_dict(),
            "raw_camera": mla_table(rc), "window_px": list(window),
        },
    )  # fmt: skip
    return manifest, cal.mode
