"""``plenometry simulate`` as a function: settings in, PCD exports and their manifest out.

:func:`simulated_camera` fills the left-open noise settings from :data:`plenoptic.THESIS_SCENE`
and builds the camera with :func:`plenoptic.thesis_camera`; :func:`calibration_mode` resolves
``auto``; :func:`parse_perturbation` reads ``--perturb``; :func:`simulate` runs the whole capture
(seed 001 §3.4: what a camera's software export looks like).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from reports.workflows.run_config import SimulateSettings

__all__ = [
    "FIDELITIES",
    "SimulationOutput",
    "calibration_mode",
    "check_prefix",
    "parse_perturbation",
    "simulate",
    "simulated_camera",
]


@dataclass(frozen=True)
class SimulationOutput:
    """What :func:`simulate` wrote: the number of acquisitions, the manifest and the calibration mode."""

    count: int
    out_dir: Path
    manifest: Path
    calibration_mode: str


def calibration_mode(mode: str, sigma_px: float) -> str:
    """``auto`` is ``true`` for a noise-free camera (``sigma_px == 0``), else ``calibrated``."""
    if mode == "auto":
        return "true" if sigma_px == 0 else "calibrated"
    return mode


def parse_perturbation(text: str) -> dict[str, float]:
    """``"FIELD=REL[,FIELD=REL...]"`` as ``{field: relative change}``; the error names ``--perturb``."""
    pert: dict[str, float] = {}
    for item in (p.strip() for p in text.split(",") if p.strip()):
        name, _, val = item.partition("=")
        try:
            pert[name.strip()] = float(val)
        except ValueError:
            raise ValueError(f"--perturb: expected FIELD=NUMBER, got {item!r}") from None
    return pert


def simulated_camera(settings: SimulateSettings) -> Any:
    """The simulated camera of ``settings``; left-open noise settings take the thesis scene's values.

    The noise floors default to 0 when ``sigma_px`` is 0 (a noise-free camera), lighting flicker
    to 0 when there is no dropout. ``camera`` (a camera TOML) replaces the true optics.
    """
    from plenoptic import THESIS_SCENE, ProjectionModel, thesis_camera

    st = settings
    s_px = THESIS_SCENE["sigma_px"] if st.sigma_px is None else st.sigma_px
    noisy = s_px > 0

    def scene_or(value: float | None, key: str) -> float:
        return (THESIS_SCENE[key] if noisy else 0.0) if value is None else value

    drop = THESIS_SCENE["dropout"] if st.dropout is None else st.dropout
    scene = {
        "micro_lens_diameter_px": st.micro_lens_px,
        "sigma_px": s_px,
        "noise_floor_mm": scene_or(st.noise_floor_mm, "noise_floor_mm"),
        "correlated_noise_mm": scene_or(st.correlated_noise_mm, "correlated_noise_mm"),
        "dropout": drop,
        "lighting_flicker": THESIS_SCENE["lighting_flicker"] if drop > 0 else 0.0,
    }
    model = None if st.camera is None else ProjectionModel.from_toml(Path(st.camera))
    return thesis_camera(
        scene,
        model=model,
        pose_jitter_mm=st.pose_jitter_mm,
        pose_jitter_rad=math.radians(st.pose_jitter_deg),
        pixel_stride=st.pixel_stride,
    )


_PREFIX_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")


def check_prefix(prefix: str) -> str:
    """``--prefix`` is a plain file-name stem: letters, digits, ``_ - .``, not starting with ``.``/``-``.

    Raises
    ------
    ValueError
        Empty, a path (``/``, ``..``), or other characters; the message names ``--prefix``.
    """
    text = str(prefix)
    bad = sorted(set(text) - _PREFIX_CHARS)
    if not text or bad or text[0] in ".-" or len(text) > 100:
        raise ValueError(
            f"--prefix: expected a plain file-name stem (1-100 letters, digits, '_', '-', '.'; not starting with "
            f"'.' or '-'), got {text!r}"
        )
    return text


def _nonempty(acquisitions: Any, settings: SimulateSettings) -> Any:
    """Stop before writing the first acquisition in which the camera saw no point of the board."""
    for i, acq in enumerate(acquisitions):
        if len(acq.points_mm) == 0:
            raise ValueError(
                f"simulate: acquisition {i + 1} holds no point of the board (--distance-mm {settings.distance_mm:g}, "
                f"--pixel-stride {settings.pixel_stride}, --pose-jitter-mm {settings.pose_jitter_mm:g}): the board "
                "is beyond the camera's measuring range or out of view; nothing written for it"
            )
        yield acq


def _check(settings: SimulateSettings) -> float:
    check_prefix(settings.prefix)
    if settings.distance_mm is None:
        raise ValueError("--distance-mm: required (give the flag or set distance_mm in the [simulate] --spec file)")
    if settings.count < 1:
        raise ValueError(f"--count: expected an integer >= 1, got {settings.count}")
    for flag, value, low in (
        ("--tilt-x-deg", settings.tilt_x_deg, None),
        ("--tilt-y-deg", settings.tilt_y_deg, None),
        ("--pose-jitter-mm", settings.pose_jitter_mm, 0.0),
        ("--pose-jitter-deg", settings.pose_jitter_deg, 0.0),
    ):
        if not math.isfinite(value) or (low is not None and value < low):
            want = "a finite number" if low is None else f"a finite number >= {low:g}"
            raise ValueError(f"{flag}: expected {want}, got {value!r}")
    if settings.pixel_stride < 1:
        raise ValueError(f"--pixel-stride: expected an integer >= 1, got {settings.pixel_stride}")
    if settings.fidelity not in FIDELITIES:
        raise ValueError(f"--fidelity: expected one of {', '.join(FIDELITIES)}, got {settings.fidelity!r}")
    if settings.fidelity == "raw":
        _check_raw(settings)
    distance_mm = settings.distance_mm
    if not (math.isfinite(distance_mm) and distance_mm > 0):
        raise ValueError(f"--distance-mm: expected a finite distance > 0 mm, got {distance_mm:g}")
    return distance_mm


#: ``--fidelity``: analytic (exact virtual depth + the theory's noise), raw (rendered micro images)
FIDELITIES = ("analytic", "raw")


def _check_raw(settings: SimulateSettings) -> None:
    """Raw fidelity's noise comes from the images: the analytic noise flags have no meaning there."""
    for flag, value in (
        ("--sigma-px", settings.sigma_px),
        ("--noise-floor-mm", settings.noise_floor_mm),
        ("--correlated-noise-mm", settings.correlated_noise_mm),
        ("--dropout", settings.dropout),
    ):
        if value is not None:
            raise ValueError(f"{flag}: an analytic-fidelity setting; at --fidelity raw the noise comes from the images")
    if settings.pose_jitter_mm or settings.pose_jitter_deg:
        raise ValueError("--pose-jitter-mm/--pose-jitter-deg: not supported at --fidelity raw (one render per pose)")
    if settings.rays_per_pixel < 1:
        raise ValueError(f"--rays-per-pixel: expected an integer >= 1, got {settings.rays_per_pixel}")


def simulate(
    settings: SimulateSettings,
    out: str | Path,
    *,
    overwrite: bool = False,
    progress: Callable[[int, str], None] | None = None,
) -> SimulationOutput:
    """Capture ``settings.count`` acquisitions of the board and write them into ``out``.

    Parameters
    ----------
    settings : SimulateSettings
        The run (``distance_mm`` is required).
    out : path
        Output directory for ``PREFIX_001.pcd, ...`` and ``manifest.json``.
    overwrite : bool, default False
        Replace existing PCD files of the same names.
    progress : callable(done, name), optional
        Called after each written acquisition.

    Returns
    -------
    SimulationOutput
    """
    from reports.workflows.outputs import output_dir

    distance_mm = _check(settings)
    out = Path(out)
    if not overwrite:  # in CLI words, before any work
        clash = sorted(out.glob(f"{settings.prefix}_[0-9][0-9][0-9].pcd")) if out.is_dir() else []
        if clash:
            raise ValueError(f"--out: {str(clash[0])!r} exists; give --overwrite to replace it, or another --prefix")
    with output_dir(out, "simulate", overwrite=overwrite, names=()):
        if settings.fidelity == "raw":
            from reports.workflows.simulate_raw import simulate_raw

            mode = calibration_mode(settings.calibration, 0.0)  # auto -> true at raw fidelity (simulate_raw's notes)
            pert = parse_perturbation(settings.perturb) if mode == "perturbed" else {}
            manifest, mode = simulate_raw(settings, distance_mm, out, overwrite, progress, mode=mode, perturbation=pert)
            return SimulationOutput(count=settings.count, out_dir=out, manifest=manifest, calibration_mode=mode)
        return _simulate(settings, distance_mm, out, overwrite, progress)


def _simulate(
    st: SimulateSettings, distance_mm: float, out: Path, overwrite: bool, progress: Callable[[int, str], None] | None
) -> SimulationOutput:
    import numpy as np

    from plenoptic import THESIS_SCENE, board_pose, camera_calibration, iter_capture, write_acquisitions
    from targets import BoardSpec, board_truth

    spec = BoardSpec.from_toml(Path(st.board)) if st.board is not None else BoardSpec()
    truth = board_truth(spec)
    cam = simulated_camera(st)
    mode = calibration_mode(st.calibration, cam.sigma_px)
    pert = parse_perturbation(st.perturb) if mode == "perturbed" else {}
    gen = np.random.default_rng(st.seed)
    terms = THESIS_SCENE["calibration_terms"] if st.calibration_terms is None else st.calibration_terms
    cal = camera_calibration(
        cam,
        mode=mode,
        distance_mm=distance_mm,
        sigma_px=st.calibration_sigma_px,
        sigma_v=THESIS_SCENE["calibration_sigma_v"],
        perturbation=pert,
        terms=terms,
        rng=gen,
    )
    tilt = (math.radians(st.tilt_x_deg), math.radians(st.tilt_y_deg))
    pose = board_pose(truth, distance_mm, tilt_x_rad=tilt[0], tilt_y_rad=tilt[1])
    acqs = _nonempty(iter_capture(cam, truth, pose, count=st.count, calibration=cal, rng=gen), st)
    manifest = write_acquisitions(
        out,
        acqs,
        camera=cam,
        calibration=cal,
        board_spec=spec,
        distance_mm=distance_mm,
        prefix=st.prefix,
        seeds={"seed": st.seed},
        overwrite=overwrite,
        progress=progress,
        extra={"board_tilt_deg": [st.tilt_x_deg, st.tilt_y_deg]},
    )
    return SimulationOutput(count=st.count, out_dir=Path(out), manifest=manifest, calibration_mode=cal.mode)
