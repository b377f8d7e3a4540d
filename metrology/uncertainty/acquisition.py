"""One acquisition's budget, from arrays: calibration (GUM or Monte Carlo), noise, datum, artefact.

:func:`acquisition_budget` is the one call a workflow makes per acquisition. What it needs of
the camera comes as a :class:`CalibrationInput`: the parameter estimate, its covariance and
either a callback θ -> points (of a per-face subsample, :func:`measurand.subsample_by_label`)
or the points with their Jacobian. Everything else is the assessment's output: the cloud, the
labels, the pose, the CAD heights.

Calibration modes (dispatched by name): ``"gum"`` first order (:mod:`.gum`); ``"mc"`` Monte
Carlo (:mod:`.montecarlo`, its standard deviation is the calibration term) together with the
GUM figures and the GUM-S1 §8 comparison of the two; ``"none"`` leaves the calibration out
(its term is 0 and the table says so).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from _plenometry import as_generator

from ..transforms import apply_transform
from .artefact import artefact_uncertainty
from .budget import budget_table, combine_columns
from .correlation import CorrelationModel
from .grouping import LabelIndex, label_index
from .gum import gum_propagate, linear_map, parameter_table, sensitivity_coefficients
from .measurand import PlateDatumHeights, relative_matrix
from .montecarlo import monte_carlo, validate_gum
from .noise import face_noise, observation_xy
from .registration import datum_covariance
from .types import UncertaintyError

__all__ = ["CALIBRATION_MODES", "AcquisitionBudget", "CalibrationInput", "acquisition_budget", "noise_sample"]


@dataclass(frozen=True)
class CalibrationInput:
    """What the budget needs of the calibration (plain arrays and a callback).

    Attributes
    ----------
    theta : ndarray (P,)
        Fitted parameters.
    covariance : ndarray (P, P)
        Their covariance.
    names : tuple of str (P,)
    labels : ndarray of int (M,)
        Labels of the points the callback returns (faces, plate label, other negatives).
    points_from_parameters : callable, optional
        θ -> camera-frame points (M, 3), mm.
    points_mm, jacobian : ndarray (M, 3), (M, 3, P), optional
        Alternatively the points at θ̂ and ∂p/∂θ.
    """

    theta: np.ndarray
    covariance: np.ndarray
    names: tuple
    labels: np.ndarray
    points_from_parameters: object = None
    points_mm: np.ndarray | None = None
    jacobian: np.ndarray | None = None


@dataclass(frozen=True)
class AcquisitionBudget:
    """Result of :func:`acquisition_budget`.

    Attributes
    ----------
    faces : pandas.DataFrame
        Per-face budget of the height above the plate (:func:`budget.combine` columns plus
        ``height_mm``, ``truth_mm``, ``n``, ``n_eff``, ``sigma_mm``).
    relative : pandas.DataFrame
        The same for the height relative to the reference face (its own row is all zero).
    table : pandas.DataFrame
        Long budget table of the absolute heights (:func:`budget.budget_table`).
    parameters : pandas.DataFrame
        Calibration budget per face and parameter (:func:`gum.parameter_table`; empty with
        ``calibration="none"``).
    correlation : CorrelationModel
    validation : pandas.DataFrame or None
        GUM vs Monte Carlo per face (``"mc"`` only).
    diagnostics : dict
    """

    faces: pd.DataFrame
    relative: pd.DataFrame
    table: pd.DataFrame
    parameters: pd.DataFrame
    correlation: CorrelationModel
    validation: pd.DataFrame | None
    diagnostics: dict = field(default_factory=dict)


def _calibration_gum(cal, measure, n_faces, **_):
    kw = (
        {"points_from_parameters": cal.points_from_parameters}
        if cal.points_from_parameters is not None
        else {"points_mm": cal.points_mm, "jacobian": cal.jacobian}
    )
    value, sens, steps = sensitivity_coefficients(measure, cal.theta, cal.covariance, **kw)
    return gum_propagate(value, sens, cal.covariance, steps=steps), None, None


def _calibration_mc(cal, measure, n_faces, *, n_draws, rng, **_):
    res, _, _ = _calibration_gum(cal, measure, n_faces)
    if cal.points_from_parameters is not None:
        fn = lambda t: measure(cal.points_from_parameters(t))  # noqa: E731
    else:
        p, j, th = np.asarray(cal.points_mm, float), np.asarray(cal.jacobian, float), np.asarray(cal.theta, float)
        fn = lambda t: measure(p + j @ (t - th))  # noqa: E731  (first-order cloud: MC checks the measurand's nonlinearity)
    mc = monte_carlo(fn, cal.theta, cal.covariance, n_draws=n_draws, rng=rng)
    return res, mc, validate_gum(res.value, res.u, mc)


def _calibration_none(cal, measure, n_faces, **_):
    return None, None, None


CALIBRATION_MODES = {"gum": _calibration_gum, "mc": _calibration_mc, "none": _calibration_none}


def _calibration_part(calibration, measure, mode, ids, rel, *, n_draws, rng):
    """(u (F,), u of the relative heights (F,), parameter table, GUM-vs-MC table, GumResult)."""
    nf = len(ids)
    if mode == "none":
        empty = pd.DataFrame(columns=["output", "parameter", "u_parameter", "sensitivity", "contribution_mm", "share"])
        return np.zeros(nf), np.zeros(nf), empty, None, None
    gres, mc, validation = CALIBRATION_MODES[mode](calibration, measure, nf, n_draws=n_draws, rng=rng)
    if mc is None:
        u_cal, u_rel = gres.u, linear_map(gres, rel).u
    else:
        u_cal, u_rel = mc.u, (mc.draws @ rel.T).std(axis=0, ddof=1)
    return u_cal, u_rel, parameter_table(gres, calibration.names, ids), validation, gres


def _datum_part(b, lab_sub, b_plate, n_plate, nf, centre, corr, datum, registration, rng) -> np.ndarray:
    """Covariance (F, F) of the datum at the face centres (zero for a fixed datum)."""
    if datum == "fixed":
        return np.zeros((nf, nf))
    if n_plate < 10:
        raise UncertaintyError(f"labels: datum {datum!r} needs >= 10 plate points, got {n_plate}")
    sel = lab_sub >= 0
    sub_counts = np.bincount(lab_sub[sel], minlength=nf)
    face_xy = np.stack([np.bincount(lab_sub[sel], weights=b[sel, j], minlength=nf) for j in range(2)], axis=1)
    face_xy = np.where(sub_counts[:, None] > 0, face_xy / np.maximum(sub_counts, 1)[:, None], 0.0)
    q = b_plate.copy()
    q[:, :2] = observation_xy(q, np.zeros(q.shape[0], dtype=int), centre)
    n_total = n_plate if registration == "jacobian" else None
    return datum_covariance(q, face_xy, correlation=corr, method=registration, datum=datum, n_total=n_total, rng=rng)


def _independent_relative(u: np.ndarray, reference: int) -> np.ndarray:
    """u of ``h_f − h_ref`` for a term independent between faces (0 for the reference itself)."""
    out = np.sqrt(u**2 + u[reference] ** 2)
    out[reference] = 0.0
    return out


def _budget_frames(ids, rel, h, truth, counts, noise, k, cal, reg, art, u_noise_rel):
    """The per-face and relative budget frames from the terms' standard uncertainties.

    ``cal``, ``reg``, ``art`` are (absolute, relative) pairs of per-face standard uncertainties (mm);
    faces with fewer than 4 points get NaN figures and status ``too_few``. Returns
    (per-face frame, relative frame, the absolute terms for :func:`budget_table`).
    """
    nf = len(ids)
    (u_cal, u_cal_rel), (u_reg, u_reg_rel), (u_art, u_art_rel) = cal, reg, art
    sens_noise = 1.0 / np.sqrt(noise["n_eff"].to_numpy())
    terms = {
        "calibration": (u_cal, np.ones(nf)),
        "noise": (noise["sigma_mm"].to_numpy(), sens_noise),
        "registration": (u_reg, -np.ones(nf)),
        "artefact": (u_art, -np.ones(nf)),
    }
    error = h - truth
    empty = counts < 4
    noise_cols = {c: noise[c].to_numpy() for c in ("n_eff", "sigma_mm")}
    wide = combine_columns(ids, terms, error_mm=error, k=k)
    out = {"face": wide.pop("face"), "height_mm": h, "truth_mm": truth, "n": counts, **wide, **noise_cols}
    rel_terms = {
        "calibration": (u_cal_rel, np.ones(nf)),
        "noise": (u_noise_rel, np.ones(nf)),
        "registration": (u_reg_rel, -np.ones(nf)),
        "artefact": (u_art_rel, -np.ones(nf)),
    }
    wide = combine_columns(ids, rel_terms, error_mm=rel @ error, k=k)
    relative = {"face": wide.pop("face"), "relative_mm": rel @ h, "relative_truth_mm": rel @ truth, **wide}
    frames = []
    for cols in (out, relative):  # masked as arrays, then one frame each (pandas' .loc costs more than the maths)
        if empty.any():
            for c, v in list(cols.items()):
                if c not in ("face", "n", "dominant"):
                    cols[c] = np.where(empty, np.nan, np.asarray(v, dtype=np.float64))
            cols["dominant"] = np.where(empty, "none", np.asarray(cols["dominant"], dtype=object))
        cols["status"] = np.where(empty, "too_few", "ok")
        frames.append(pd.DataFrame(cols))
    out, relative = frames
    return out, relative, terms


def _to_board(points_mm, rows: np.ndarray, board_from_camera: np.ndarray) -> np.ndarray:
    """Board-frame float64 copies of ``points_mm[rows]`` (M, 3) (``np.take``: fancy row indexing
    took 4x as long on the budget's 50 000-point subsamples)."""
    return apply_transform(
        np.asarray(board_from_camera, dtype=np.float64), np.take(np.asarray(points_mm), rows, axis=0)
    )


def noise_sample(points_mm, labels, board_from_camera, *, max_points_per_face: int = 1000, rng=0) -> tuple:
    """The budget's noise subsample of one acquisition, in the board frame.

    ``(points_board_mm (M, 3), labels (M,), camera_centre_board_mm (3,))``: at most
    ``max_points_per_face`` random points of every label ≥ 0, what :func:`acquisition_budget`
    estimates the noise from and :func:`.noise.pooled_correlation` pools.

    Parameters
    ----------
    points_mm : array_like (N, 3)
        Camera-frame cloud, mm.
    labels : array_like of int (N,) or LabelIndex
    board_from_camera : ndarray (4, 4)
    max_points_per_face : int
    rng : Generator or int
    """
    index = label_index(labels)
    sub, lab_sub = index.draw(max_points_per_face, rng=rng)
    t = np.asarray(board_from_camera, dtype=np.float64)
    return _to_board(points_mm, sub, t), lab_sub, t[:3, 3].copy()


def acquisition_budget(
    points_mm,
    labels,
    faces,
    nominal_height_mm,
    board_from_camera,
    *,
    plate_top_z_mm: float,
    calibration: CalibrationInput | None = None,
    mode: str = "gum",
    height_mm=None,
    reference: int | None = None,
    plate_label: int = -2,
    datum: str = "plate_plane",
    sigma_mm=None,
    correlation_model: str = "gaussian",
    correlation: CorrelationModel | None = None,
    registration: str = "jacobian",
    truth_table: pd.DataFrame | None = None,
    material: str | None = None,
    temperature_offset_K: float = 0.0,
    u_temperature_K: float = 0.0,
    n_draws: int = 1000,
    max_points_per_face: int = 1000,
    max_plate_points: int = 5000,
    k: float = 2.0,
    rng=0,
) -> AcquisitionBudget:
    """Uncertainty budget of every face of one acquisition.

    Parameters
    ----------
    points_mm : array_like (N, 3)
        Camera-frame cloud (all points), mm.
    labels : array_like of int (N,) or LabelIndex
        Face index per point, ``plate_label`` for the plate, other negatives for neither (the
        assessment's ``Assessment.labels``); or their :func:`label_index`, built once and shared
        with the calibration's subsample.
    plate_label : int, default -2
        The label of plate points in ``labels``.
    faces : sequence of str (F,)
    nominal_height_mm : array_like (F,)
        CAD heights above the plate top, mm.
    board_from_camera : ndarray (4, 4)
        The assessment's pose.
    plate_top_z_mm : float
        Board-frame z of the plate top.
    calibration : CalibrationInput, optional
        Required unless ``mode="none"``.
    mode : {"gum", "mc", "none"}
        Calibration propagation (module docstring).
    height_mm : array_like (F,), optional
        Measured heights (the assessment's ``mean_mm``); default: from the points and pose.
    reference : int, optional
        Reference face index for the relative heights; default the lowest nominal face with points.
    datum : {"plate_plane", "plate_mean", "faces_offset", "fixed"}
        How the datum follows the points (:mod:`.measurand`); the registration term is 0 for
        "fixed". With fewer than 10 plate points a plate datum becomes "faces_offset" (as the
        pipeline's ``faces_best_fit``; ``diagnostics["datum"]`` says so), whose term is the
        variance of the faces' mean offset, ``Σ u_noise² / F²``, common to every face.
    sigma_mm, correlation_model : see :func:`noise.face_noise`.
    correlation : CorrelationModel, optional
        The noise correlation fitted before (e.g. on another acquisition of the same run: the
        same camera, distance and board give the same noise process), instead of fitting this
        acquisition's variogram — the largest part of the budget's cost.
    registration : {"jacobian", "bootstrap"}
        Datum evaluation (:mod:`.registration`).
    truth_table, material, temperature_offset_K, u_temperature_K : see :func:`artefact.artefact_uncertainty`.
    n_draws : int
        Monte Carlo draws (``mode="mc"``).
    max_points_per_face, max_plate_points : int
        The noise and datum terms work on a random subsample of this many points per face
        (default 1 000) and of the plate (5 000); n and n_eff stay those of all points
        (:func:`noise.face_noise` ``counts``). With correlated noise a face holds a few dozen
        independent points, so σ and ``E[ρ]`` from 1 000 of them are as precise as from all. Only the subsample is transformed. The
        ``"bootstrap"`` registration resamples the plate subsample, which over-states the datum
        term when the plate has more points (the ``"jacobian"`` one scales to all of them).
    k : float
        Coverage factor.
    rng : Generator or int
    """
    if mode not in CALIBRATION_MODES:
        raise UncertaintyError(f"mode: expected one of {sorted(CALIBRATION_MODES)}, got {mode!r}")
    if mode != "none" and calibration is None:
        raise UncertaintyError(
            f"calibration: mode {mode!r} needs the calibration's parameters and covariance, got None"
        )
    gen = as_generator(rng, error=UncertaintyError)
    ids = [str(f) for f in faces]
    nf = len(ids)
    index = label_index(labels)
    p_all = np.asarray(points_mm)
    if p_all.ndim != 2 or p_all.shape[1] != 3 or index.n_points != p_all.shape[0]:
        raise UncertaintyError(
            f"points_mm (N, 3) and labels (N,): expected matching shapes, got {p_all.shape} and ({index.n_points},)"
        )
    n_plate = index.count(plate_label)
    datum_note = datum
    if datum in ("plate_plane", "plate_mean") and n_plate < 10:
        datum, datum_note = "faces_offset", f"faces_offset (only {n_plate} plate points in view)"
    nominal = np.asarray(nominal_height_mm, dtype=np.float64)
    if height_mm is None:
        lab_all = index.labels() if isinstance(labels, LabelIndex) else np.asarray(labels)
        h = PlateDatumHeights(
            lab_all, nf, board_from_camera, plate_top_z_mm, datum=datum, plate_label=plate_label, nominal_mm=nominal
        )(p_all)
    else:
        h = np.asarray(height_mm, dtype=np.float64).ravel()
        if h.shape != (nf,):
            raise UncertaintyError(f"height_mm: expected {nf} heights, got shape {h.shape}")
    if index.offsets.size - 1 + index.low > nf:
        raise UncertaintyError(f"labels: expected face labels < {nf}, got {index.offsets.size - 2 + index.low}")
    counts = index.face_counts(nf)
    b, lab_sub, _ = noise_sample(p_all, index, board_from_camera, max_points_per_face=max_points_per_face, rng=gen)
    t = np.asarray(board_from_camera, dtype=np.float64)
    b_plate = np.empty((0, 3))
    if n_plate >= 10:
        plate = index.members(plate_label)
        if plate.size > max_plate_points:
            plate = np.sort(plate[gen.choice(plate.size, size=int(max_plate_points), replace=False)])
        b_plate = _to_board(p_all, plate, t)
    art = artefact_uncertainty(
        ids,
        nominal_height_mm,
        truth_table,
        material=material,
        temperature_offset_K=temperature_offset_K,
        u_temperature_K=u_temperature_K,
    )
    truth = art["truth_mm"].to_numpy()
    if reference is None:
        cand = np.flatnonzero(counts >= 4)
        if cand.size == 0:
            raise UncertaintyError("labels: no face has >= 4 points")
        reference = int(cand[np.argmin(np.asarray(nominal_height_mm, float)[cand])])
    rel = relative_matrix(nf, reference)
    diag: dict = {"mode": mode, "datum": datum_note, "registration": registration, "reference": ids[reference]}
    measure_cal = None
    if mode != "none":
        measure_cal = PlateDatumHeights(
            np.asarray(calibration.labels),
            nf,
            board_from_camera,
            plate_top_z_mm,
            datum=datum,
            plate_label=plate_label,
            nominal_mm=nominal,
        )
        diag["n_calibration_points"] = int(np.asarray(calibration.labels).size)
    u_cal, u_cal_rel, params, validation, gres = _calibration_part(
        calibration, measure_cal, mode, ids, rel, n_draws=n_draws, rng=gen
    )
    centre = t[:3, 3]  # the camera centre in the board frame
    noise, corr = face_noise(
        b,
        lab_sub,
        nf,
        sigma_mm=sigma_mm,
        model=correlation_model,
        correlation=correlation,
        camera_centre_board_mm=centre,
        counts=counts,
        rng=gen,
    )
    u_noise = noise["u_noise_mm"].to_numpy()
    u_noise_rel = _independent_relative(u_noise, reference)
    # registration (datum)
    if datum == "faces_offset":  # the mean offset of the faces: common to all, from their noise
        ok = np.isfinite(u_noise)
        cov_reg = np.full((nf, nf), float(np.sum(u_noise[ok] ** 2)) / max(int(ok.sum()), 1) ** 2)
    else:
        cov_reg = _datum_part(b, lab_sub, b_plate, n_plate, nf, centre, corr, datum, registration, gen)
    u_reg = np.sqrt(np.clip(np.diag(cov_reg), 0, None))
    u_reg_rel = np.sqrt(np.clip(np.diag(rel @ cov_reg @ rel.T), 0, None))
    # artefact
    u_art = art["u_artefact_mm"].to_numpy()
    u_art_rel = _independent_relative(u_art, reference)
    out, relative, terms = _budget_frames(
        ids, rel, h, truth, counts, noise, k, (u_cal, u_cal_rel), (u_reg, u_reg_rel), (u_art, u_art_rel), u_noise_rel
    )
    table = budget_table(ids, terms)
    diag.update(
        length_mm=corr.length_mm, correlated_fraction=corr.correlated_fraction, n_faces_empty=int((counts < 4).sum())
    )
    if gres is not None:
        diag["gum_u_calibration_mm"] = gres.u
    return AcquisitionBudget(out, relative, table, params, corr, validation, diag)
