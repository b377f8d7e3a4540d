"""Fitted versus predicted: which scene constants were tuned to the thesis, and a held-out test.

:data:`SCENE_PROVENANCE` labels every constant of :data:`plenoptic.simulate.THESIS_SCENE` as
``fitted`` (and to which of the thesis' figures, seed 001 §4) or ``physical``. Agreement with a
figure a constant was fitted to is a restatement, not a prediction.

:func:`cross_distance_fit` turns the within-face std into a test of the model: fit at one
distance only, predict the other (both ways), with the analytic σ of the scene (seed 001 eq.
2.8/2.10 through :func:`plenoptic.simulate.expected_sigma_mm`, the floors in quadrature) — no
simulation, so it costs milliseconds. :func:`sensitivity_table` gives the elasticity of each
analytic figure to each constant (% change of the figure per % change of the constant): a
constant that moves both distances' std alike cannot be separated from another that does the
same by these figures. The mean errors and the range of face means come only from a simulation
(the depth distortion left by the calibration, the correlated field); their sensitivities need
simulated runs and the assessment, so they are measured where both meet:
``reports.workflows.validity_runs.simulated_sensitivity``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from plenoptic.simulate.acquisition import expected_sigma_mm
from plenoptic.simulate.camera import THESIS_SCENE, thesis_camera

__all__ = ["SCENE_PROVENANCE", "THESIS_STD_MM", "cross_distance_fit", "provenance_table", "sensitivity_table"]

#: Within-face std of the thesis (seed 001 §4.1–4.2), mid of the reported range, mm.
THESIS_STD_MM: dict[float, float] = {450.0: 0.5 * (0.865 + 0.90), 750.0: 0.5 * (0.87 + 0.95)}

#: THESIS_SCENE key -> (kind, what it was fitted to or why it is physical).
SCENE_PROVENANCE: dict[str, tuple[str, str]] = {
    "sigma_px": ("fitted", "within-face std at 450 and 750 mm (§4: 0.865–0.90, 0.87–0.95 mm), jointly with the floors"),
    "noise_floor_mm": ("fitted", "within-face std level at both distances (§4), jointly with sigma_px"),
    "correlated_noise_mm": ("fitted", "range of the face means between acquisitions (§4: ≈ 0.5 mm)"),
    "depth_distortion_d1": ("fitted", "mean |error| at 450 and 750 mm (§4: 1.2/0.9 and 1.7/1.3 mm)"),
    "depth_distortion_dd": ("fitted", "mean |error| at 450 and 750 mm, jointly with d1"),
    "calibration_sigma_px": (
        "fitted",
        "the growth of the error from 450 to 750 mm (§4 blames the 75 cm calibration); same order as the "
        "thesis' reported calibration residual (mean 0.264, sd 0.349, §3.3) but the per-distance split is tuned",
    ),
    "calibration_sigma_v": ("fitted", "mean |error| level after calibration (§4)"),
    "micro_lens_diameter_px": ("physical", "Raytrix-like micro-lens diameter (seed 001 §2.3)"),
    "distances_mm": ("physical", "the thesis' working distances (§3–4)"),
    "acquisitions": ("physical", "the thesis' 30 acquisitions per distance (§4)"),
    "tilt_x_rad": ("physical", "a stated board pose, not tuned to a figure"),
    "tilt_y_rad": ("physical", "a stated board pose, not tuned to a figure"),
    "dropout": ("physical", "share of the surface without depth; chosen for realism, not tuned to a figure"),
    "lighting_flicker": ("physical", "per-acquisition contrast change; chosen for realism, not tuned to a figure"),
    "calibration_poses": ("physical", "number of calibration captures"),
    "calibration_terms": ("physical", "the model terms the calibration fits (core only)"),
    "pose_jitter_mm": ("physical", "per-acquisition re-positioning of the board, set by the user (default 0)"),
    "pose_jitter_rad": ("physical", "per-acquisition re-orientation of the board, set by the user (default 0)"),
}


def provenance_table(scene: Mapping[str, Any] | None = None) -> pd.DataFrame:
    """``constant, value, kind, fitted_to_or_reason`` for every scene constant.

    Parameters
    ----------
    scene : mapping, optional
        Overrides of :data:`THESIS_SCENE` (default: the scene itself).
    """
    sc = dict(THESIS_SCENE)
    sc.update(scene or {})
    return pd.DataFrame(
        [
            {"constant": k, "value": str(sc.get(k)), "kind": kind, "fitted_to_or_reason": why}
            for k, (kind, why) in SCENE_PROVENANCE.items()
        ]
    )


def _std(camera, d: float) -> float:
    return float(expected_sigma_mm(camera, d)[0])


def _solve_sigma_px(camera, d: float, target: float, floors: float) -> float:
    """σ_px with sqrt(σ_2.10(d; σ_px)² + floors²) = target (σ_2.10 is linear in σ_px)."""
    unit = _std(camera.replace(sigma_px=1.0, noise_floor_mm=0.0, correlated_noise_mm=0.0), d)
    need = target * target - floors * floors
    if need <= 0 or not math.isfinite(unit) or unit <= 0:
        return float("nan")
    return math.sqrt(need) / unit


#: Fit variant -> (the constant fitted at one distance, what is held at its scene value).
FIT_VARIANTS = {
    "noise_floor_mm (sigma_px, correlated held)": "noise_floor_mm",
    "sigma_px (floors held)": "sigma_px",
    "sigma_px alone (theory, no floors)": "sigma_px_no_floor",
}


def cross_distance_fit(
    scene: Mapping[str, Any] | None = None, thesis_std_mm: Mapping[float, float] | None = None
) -> pd.DataFrame:
    """Fit one constant to the thesis' std at one distance, predict the other distance (both ways).

    Parameters
    ----------
    scene : mapping, optional
        Overrides of :data:`THESIS_SCENE`.
    thesis_std_mm : mapping of distance (mm) to std (mm), optional
        The two figures (default :data:`THESIS_STD_MM`).

    Returns
    -------
    DataFrame
        ``variant, fit_distance_mm, fitted_constant, fitted_value, predict_distance_mm,
        predicted_std_mm, thesis_std_mm, error_mm``; ``fitted_value`` NaN (with a NaN prediction)
        when no value of the constant reproduces the fitted figure (the held floors already
        exceed it).
    """
    th = dict(THESIS_STD_MM if thesis_std_mm is None else thesis_std_mm)
    if len(th) != 2:
        raise ValueError(f"thesis_std_mm: expected figures at exactly two distances, got {sorted(th)}")
    cam = thesis_camera(scene)
    rows = []
    (d1, s1), (d2, s2) = sorted(th.items())
    for fit_d, fit_s, pred_d, pred_s in ((d1, s1, d2, s2), (d2, s2, d1, s1)):
        theory = _std(cam.replace(noise_floor_mm=0.0, correlated_noise_mm=0.0), fit_d)
        for variant, what in FIT_VARIANTS.items():
            if what == "noise_floor_mm":
                need = fit_s**2 - theory**2 - cam.correlated_noise_mm**2
                value = math.sqrt(need) if need > 0 else float("nan")
                fitted = cam.replace(noise_floor_mm=value if value == value else 0.0)
                name = "noise_floor_mm"
            elif what == "sigma_px":
                floors = math.hypot(cam.noise_floor_mm, cam.correlated_noise_mm)
                value = _solve_sigma_px(cam, fit_d, fit_s, floors)
                fitted = cam.replace(sigma_px=value if value == value else 0.0)
                name = "sigma_px"
            else:
                value = _solve_sigma_px(cam, fit_d, fit_s, 0.0)
                fitted = cam.replace(sigma_px=value, noise_floor_mm=0.0, correlated_noise_mm=0.0)
                name = "sigma_px"
            pred = _std(fitted, pred_d) if value == value else float("nan")
            rows.append(
                {
                    "variant": variant,
                    "fit_distance_mm": fit_d,
                    "fitted_constant": name,
                    "fitted_value": value,
                    "predict_distance_mm": pred_d,
                    "predicted_std_mm": pred,
                    "thesis_std_mm": pred_s,
                    "error_mm": pred - pred_s,
                }
            )
    return pd.DataFrame(rows)


def sensitivity_table(
    scene: Mapping[str, Any] | None = None, distances_mm=(450.0, 750.0), rel_step: float = 0.01
) -> pd.DataFrame:
    """Elasticity of the analytic within-face std to each noise constant, per distance.

    ``elasticity = (Δstd / std) / (Δc / c)`` by a central difference of ``rel_step``. Two
    constants with the same elasticity at both distances cannot be told apart by the two std
    figures; the elasticity of the mean error and the range (simulation-only figures) is not
    computed here.

    Parameters
    ----------
    scene : mapping, optional
        Overrides of :data:`THESIS_SCENE`.
    distances_mm : sequence of float
        Working distances (mm).
    rel_step : float
        Relative step of the central difference.

    Returns
    -------
    DataFrame
        ``constant, value, distance_mm, std_mm, elasticity``.
    """
    cam = thesis_camera(scene)
    rows = []
    for c in ("sigma_px", "noise_floor_mm", "correlated_noise_mm"):
        v = float(getattr(cam, c))
        for d in distances_mm:
            base = _std(cam, d)
            up = _std(cam.replace(**{c: v * (1 + rel_step)}), d)
            dn = _std(cam.replace(**{c: v * (1 - rel_step)}), d)
            rows.append(
                {
                    "constant": c,
                    "value": v,
                    "distance_mm": float(d),
                    "std_mm": base,
                    "elasticity": float((up - dn) / base / (2 * rel_step)) if v else 0.0,
                }
            )
    return pd.DataFrame(rows).astype({"elasticity": np.float64})
