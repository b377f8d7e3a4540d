"""The simulated camera's own calibration (seed 001 §2.5, §3.3, §4).

Part of :mod:`plenoptic.simulate` (which re-exports :class:`CameraCalibration` and
:func:`camera_calibration`): the camera converts virtual depth to metric with a calibrated, the
true or a deliberately perturbed model, so calibration error propagates into the measurement.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from _plenometry import as_generator, jsonable
from plenoptic.covariance import ParameterCovariance
from plenoptic.projection import OPTIONAL_TERMS
from plenoptic.simulate.camera import THESIS_SCENE, SimulatedCamera, SimulationError, model_to_dict

__all__ = [
    "CALIBRATION_MODES",
    "CameraCalibration",
    "camera_calibration",
]

#: How a simulated camera gets the model it converts virtual depth with (:func:`camera_calibration`).
CALIBRATION_MODES = ("calibrated", "true", "perturbed")


@dataclass(frozen=True)
class CameraCalibration:
    """The model the camera converts virtual depth with, and how it was obtained.

    Attributes
    ----------
    model : ProjectionModel
        The camera's calibrated (or true, or perturbed) model.
    mode : str
        ``"calibrated"``, ``"true"`` or ``"perturbed"``.
    quality : dict
        Calibration figures (mean/std/max Euclidean distance, mm) when calibrated.
    parameters : dict
        How it was obtained (poses, noise, seed, perturbation).
    covariance : ParameterCovariance or None
        The calibrated parameters' covariance (``"calibrated"`` mode; None otherwise), for the
        calibration term of an uncertainty budget.
    residuals : pandas.DataFrame or None
        Per calibration dot (``"calibrated"`` mode): ``pose, point, x_px, y_px`` (where the dot
        was seen on the sensor), ``dx_mm, dy_mm, dz_mm`` (model point minus posed grid point,
        camera frame), ``distance_mm`` (their Euclidean norm) and ``normalized`` (see
        :attr:`plenoptic.calibration.CalibrationResult.residuals`). Not part of :meth:`to_dict`.
    """

    model: Any
    mode: str
    quality: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    covariance: ParameterCovariance | None = None
    residuals: Any = field(default=None, compare=False, repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "model": model_to_dict(self.model),
            "quality": jsonable(self.quality),
            "parameters": jsonable(self.parameters),
            "covariance": None if self.covariance is None else jsonable(self.covariance.to_table()),
        }


def camera_calibration(
    camera: SimulatedCamera,
    *,
    mode: str = "calibrated",
    distance_mm: float = 600.0,
    n_poses: int = 8,
    sigma_px: float = 0.3,
    sigma_v: float | None = None,
    grid_points_mm: Any = None,
    perturbation: dict[str, float] | None = None,
    terms: Any = "auto",
    rng: np.random.Generator | int | None = 0,
) -> CameraCalibration:
    """Give the simulated camera its calibration.

    Parameters
    ----------
    camera : SimulatedCamera
    mode : {"calibrated", "true", "perturbed"}
        ``"calibrated"`` (default): simulate circle-grid observations of a planar target at
        ``n_poses`` poses around ``distance_mm`` with the true model, then
        :func:`plenoptic.calibration.calibrate` them starting from a nominal model a few per cent
        off the truth with every optional term at zero (seed 001 §2.5, §3.3). ``"true"``: use the true model (no calibration error).
        ``"perturbed"``: the true model with ``perturbation`` (``{field: relative change}``,
        e.g. ``{"mla_sensor_distance_mm": 0.01}``) applied.
    distance_mm : float
        Working distance the target poses are centred on, mm.
    n_poses : int
        Number of target poses (>= 3).
    sigma_px : float
        Dot-centre detection noise of the calibration images, px.
    sigma_v : float, optional
        Virtual-depth noise of a dot centre at ``v = 2`` (scaled by ``(v/2)²`` by
        :func:`plenoptic.calibration.simulate_observations`, eq. 2.8). Default:
        ``THESIS_SCENE["calibration_sigma_v"]``.
    grid_points_mm : array_like (N, 3), optional
        Dot centres of the target in its own frame, mm (e.g. ``targets.circle_grid_truth(spec)
        .centres_mm``). Default: :func:`plenoptic.calibration.planar_grid_mm` (6 × 10 dots on a
        15 mm pitch, the ``targets.CircleGridSpec()`` layout).
    perturbation : dict, optional
        Relative changes of model fields for ``mode="perturbed"``.
    terms : passed to :func:`plenoptic.calibration.calibrate`.
    rng : Generator or int

    Returns
    -------
    CameraCalibration
    """
    if mode not in CALIBRATION_MODES:
        raise SimulationError(f"mode: expected one of {CALIBRATION_MODES}, got {mode!r}")
    true_model = camera.model
    if mode == "true":
        return CameraCalibration(model=true_model, mode="true", parameters={})
    if mode == "perturbed":
        pert = dict(perturbation or {})
        changes = {}
        for name, rel in pert.items():
            if not hasattr(true_model, name):
                raise SimulationError(f"perturbation: {name!r} is not a ProjectionModel field")
            value = getattr(true_model, name)
            if not isinstance(value, (int, float)):
                raise SimulationError(f"perturbation: field {name!r} is not a scalar, cannot scale it")
            changes[name] = float(value) * (1.0 + float(rel)) if value != 0 else float(rel)
        model = dataclasses.replace(true_model, **changes)
        return CameraCalibration(model=model, mode="perturbed", parameters={"perturbation": pert})
    # mode == "calibrated"
    from plenoptic.calibration.data import planar_grid_mm, simulate_observations, target_poses
    from plenoptic.calibration.fit import calibrate

    gen = as_generator(rng, error=SimulationError)
    seed = int(gen.integers(0, 2**31 - 1))
    if int(n_poses) < 3:
        raise SimulationError(f"n_poses: expected >= 3 target poses, got {n_poses!r}")
    grid = planar_grid_mm() if grid_points_mm is None else grid_points_mm
    poses = target_poses(int(n_poses), model=true_model, distance_mm=distance_mm, rng=seed)
    if sigma_v is None:
        sigma_v = float(THESIS_SCENE["calibration_sigma_v"])
    obs = simulate_observations(true_model, grid, poses, sigma_px=float(sigma_px), sigma_v=float(sigma_v), rng=seed)
    # start from the lens's nominal data, not from the truth: a few per cent off, as a datasheet is
    # and with an ideal lens: every optional term (tilt, shift, distortions) starts at zero
    ideal = {name: 0.0 for names in OPTIONAL_TERMS.values() for name in names}
    nominal = dataclasses.replace(
        true_model,
        focal_length_mm=true_model.focal_length_mm * 1.02,
        mla_sensor_distance_mm=true_model.mla_sensor_distance_mm * 1.05,
        focus_distance_mm=true_model.focus_distance_mm * 1.03,
        **ideal,
    )
    # weights need a positive noise level even for a noise-free calibration
    result = calibrate(
        obs, nominal, terms=terms, sigma_px=max(float(sigma_px), 1e-3), sigma_v=max(float(sigma_v), 1e-5)
    )
    quality = {key: float(getattr(result, key)) for key in ("mean_distance_mm", "std_distance_mm", "max_distance_mm")}
    seen = obs[["pose", "point", "x_px", "y_px"]].drop_duplicates(["pose", "point"])
    residuals = result.residuals.merge(seen, on=["pose", "point"], how="left", validate="one_to_one")
    front = ["pose", "point", "x_px", "y_px"]
    return CameraCalibration(
        model=result.model,
        mode="calibrated",
        quality=quality,
        covariance=result.parameter_covariance(),
        residuals=residuals[front + [c for c in residuals.columns if c not in front]],
        parameters={
            "distance_mm": float(distance_mm),
            "n_poses": int(n_poses),
            "sigma_px": float(sigma_px),
            "sigma_v": float(sigma_v),
            "seed": seed,
            "n_observations": int(len(obs)),
        },
    )
