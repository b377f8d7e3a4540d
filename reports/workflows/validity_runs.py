"""Simulated runs for the [validity] questions the analytic tables cannot answer.

Two uses, both wiring the simulator (:mod:`plenoptic.simulate`) to the assessment
(:func:`metrology.assess`) in memory — no files:

- :func:`simulated_sensitivity`: how the two simulation-only headline figures — the mean |error|
  of the relative heights and the range of the face means (``reports.summarize``) — move with
  each fitted scene constant (seed 001 §4 figures; the analytic std sensitivity is
  :func:`plenoptic.sensitivity_table`). Every perturbed run re-uses the base run's seeds (common
  random numbers), so a difference between runs is the constant's effect, not new noise; the
  elasticity is a central difference, ``(f(c(1+h)) - f(c(1-h))) / (2 h f(c))``.
- :func:`recalibrated_runs`: several runs at one distance, each with its own calibration captures
  (a new calibration), its own set-up id and day, and fresh captures — ISO 5725-1 reproducibility
  conditions recorded on every row (``setup_id, calibration_id, date, operator``), so
  :func:`metrology.compare_runs` computes reproducibility across them instead of refusing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "SENSITIVITY_CONSTANTS",
    "pick_spread",
    "recalibrated_runs",
    "recalibrated_table",
    "simulate_run",
    "simulated_sensitivity",
]

#: The fitted scene constants whose effect on the simulation-only figures is measured.
SENSITIVITY_CONSTANTS = (
    "sigma_px",
    "noise_floor_mm",
    "correlated_noise_mm",
    "depth_distortion_d1",
    "depth_distortion_dd",
    "calibration_sigma_px",
    "calibration_sigma_v",
)


def _scaled(sc: dict, constant: str, factor: float) -> dict:
    out = dict(sc)
    v = sc[constant]
    out[constant] = {k: float(x) * factor for k, x in v.items()} if isinstance(v, Mapping) else float(v) * factor
    return out


def simulate_run(
    scene: Mapping[str, Any],
    distance_mm: float,
    *,
    acquisitions: int = 3,
    pixel_stride: int = 4,
    methods: Sequence[str] = ("height_lsq",),
    seed: int = 0,
    truth: Any = None,
    run: str = "",
    conditions: Mapping[str, str] | None = None,
) -> pd.DataFrame:
    """Calibrate, capture and assess one simulated run at one distance; its faces table.

    Parameters
    ----------
    scene : mapping
        The full scene (:data:`plenoptic.THESIS_SCENE` with overrides).
    distance_mm : float
        Working distance, mm.
    acquisitions : int, default 3
        Captures of the run.
    pixel_stride : int, default 4
        Simulation resolution (one ray every N pixels).
    methods : sequence of str, default ("height_lsq",)
        Assessment methods (``three_point`` uses one pick per run, on the first acquisition).
    seed : int, default 0
        Root seed: one stream for the calibration captures, one for the board captures.
    truth : targets.BoardTruth, optional
        Default: the default board.
    run : str, optional
        The run's name, in column ``run``.
    conditions : mapping, optional
        Recorded conditions added as columns (``setup_id, calibration_id, date, operator``).

    Returns
    -------
    DataFrame
        One row per acquisition × method × face (``assess`` columns + ``acquisition, method,
        distance_mm, run`` and the conditions).
    """
    truth, acqs = _capture(scene, distance_mm, acquisitions, pixel_stride, seed, truth)
    return _assess_run(acqs, truth, methods, float(distance_mm), run, conditions)


def _capture(scene: Mapping[str, Any], distance_mm: float, acquisitions: int, pixel_stride: int, seed: int, truth: Any):
    """The run's calibration (its own captures) and board captures, from two streams of ``seed``."""
    from plenoptic import board_pose, camera_calibration, capture, thesis_camera
    from reports.workflows.demo_config import calibration_sigma_px
    from targets import board_truth

    truth = board_truth() if truth is None else truth
    sc = dict(scene)
    d = float(distance_mm)
    cal_stream, cap_stream = np.random.SeedSequence(int(seed)).spawn(2)
    camera = thesis_camera(sc, pixel_stride=int(pixel_stride))
    cal = camera_calibration(
        camera,
        mode="calibrated",
        distance_mm=d,
        n_poses=int(sc["calibration_poses"]),
        sigma_px=calibration_sigma_px(d, sc["calibration_sigma_px"]),
        sigma_v=float(sc["calibration_sigma_v"]),
        terms=sc["calibration_terms"],
        rng=np.random.default_rng(cal_stream),
    )
    pose = board_pose(truth, d, tilt_x_rad=float(sc["tilt_x_rad"]), tilt_y_rad=float(sc["tilt_y_rad"]))
    acqs = capture(camera, truth, pose, count=int(acquisitions), calibration=cal, rng=np.random.default_rng(cap_stream))
    return truth, acqs


def _assess_run(
    acqs,
    truth: Any,
    methods: Sequence[str],
    d: float,
    run: str,
    conditions: Mapping[str, str] | None,
    pick_seed: int = 0,
) -> pd.DataFrame:
    """Every acquisition with every method; ``three_point`` with one pick, on the first acquisition."""
    from metrology import PlatePick, assess

    frames, pick = [], None
    for i, acq in enumerate(acqs):
        for m in methods:
            a = assess(
                acq.points_mm,
                truth,
                m,
                minimum_zone=False,
                pick_seed=int(pick_seed),
                plate_pick=pick if m == "three_point" else None,
            )
            if m == "three_point" and pick is None:  # the run's one pick, on its first acquisition
                pick = PlatePick(
                    np.asarray(a.diagnostics["plane_points_camera_mm"]), int(pick_seed), f"{run}{i + 1:03d}"
                )
            f = a.faces.copy()
            f.insert(0, "acquisition", f"{run or 'run'}_{d:g}mm_{i + 1:03d}")
            f.insert(1, "method", m)
            f["distance_mm"] = d
            f["run"] = run
            for k, v in (conditions or {}).items():
                f[k] = str(v)
            frames.append(f)
    return pd.concat(frames, ignore_index=True)


def _figures(faces: pd.DataFrame) -> dict[tuple[float, str], tuple[float, float]]:
    from reports.report import summarize

    s = summarize(faces, with_thesis=False)
    return {
        (float(r.distance_mm), str(r.method)): (float(r.mean_abs_relative_error_mm), float(r.range_mm))
        for r in s.itertuples(index=False)
    }


def _smooth(down: float, base: float, up: float) -> bool:
    """Whether the figure responds smoothly: its curvature over the step is small next to its slope.

    A discrete event of the assessment (a face lost by the segmentation at a coarse spacing, which
    changes the face group of the plane; another reference face; a pick snapping to another point)
    shows as a base value far off the line through ``down`` and ``up``; the central difference is
    then not a derivative.
    """
    curvature = abs(up - 2.0 * base + down)
    return bool(curvature <= max(0.5 * abs(up - down), 0.02 * abs(base)))


def simulated_sensitivity(
    scene: Mapping[str, Any] | None = None,
    *,
    constants: Sequence[str] = SENSITIVITY_CONSTANTS,
    distances_mm: Sequence[float] = (450.0, 750.0),
    rel_step: float = 0.2,
    acquisitions: int = 3,
    pixel_stride: int = 4,
    methods: Sequence[str] = ("height_lsq",),
    seed: int = 2021,
) -> pd.DataFrame:
    """Elasticity of the mean |relative error| and the range of face means to each scene constant.

    Parameters
    ----------
    scene : mapping, optional
        Overrides of :data:`plenoptic.THESIS_SCENE`.
    constants : sequence of str, default :data:`SENSITIVITY_CONSTANTS`
        Scene keys to perturb (a table-valued key, ``calibration_sigma_px``, is scaled as a whole).
    distances_mm : sequence of float, default (450, 750)
        Working distances, mm.
    rel_step : float, default 0.2
        Relative step ``h`` of the central difference, in (0, 1). Large on purpose: the figures
        come from finite simulated runs, and a small step would be lost in their discreteness.
    acquisitions, pixel_stride, methods, seed
        Of every run (:func:`simulate_run`); every run uses the same ``seed``.

    Returns
    -------
    DataFrame
        ``constant, distance_mm, method, figure`` (``mean_abs_relative_error_mm`` or
        ``range_mm``), ``base, down, up`` (the figure at c, c(1-h), c(1+h)), ``elasticity``,
        ``smooth`` (False where a discrete event of the assessment, not the constant's slope, moves
        the figure: the curvature over the step exceeds half the change across it; read only the
        smooth rows as sensitivities).
    """
    from plenoptic import THESIS_SCENE

    if not (0.0 < float(rel_step) < 1.0):
        raise ValueError(f"rel_step: expected a relative step in (0, 1), got {rel_step!r}")
    sc = dict(THESIS_SCENE)
    sc.update(scene or {})
    unknown = [c for c in constants if c not in sc]
    if unknown:
        raise ValueError(f"constants: unknown scene key(s) {unknown}; known: {sorted(sc)}")
    kw = dict(acquisitions=acquisitions, pixel_stride=pixel_stride, methods=tuple(methods), seed=seed)

    def figures(s: dict) -> dict:
        return _figures(pd.concat([simulate_run(s, d, **kw) for d in distances_mm], ignore_index=True))

    base = figures(sc)
    rows = []
    h = float(rel_step)
    for c in constants:
        up, dn = figures(_scaled(sc, c, 1 + h)), figures(_scaled(sc, c, 1 - h))
        for key, (b_err, b_rng) in base.items():
            for j, (name, b) in enumerate((("mean_abs_relative_error_mm", b_err), ("range_mm", b_rng))):
                u, v = up[key][j], dn[key][j]
                rows.append(
                    {
                        "constant": c,
                        "distance_mm": key[0],
                        "method": key[1],
                        "figure": name,
                        "base": b,
                        "down": v,
                        "up": u,
                        "elasticity": (u - v) / (2 * h * b) if b > 0 else float("nan"),
                        "smooth": _smooth(v, b, u),
                    }
                )
    return pd.DataFrame(rows)


def recalibrated_runs(
    scene: Mapping[str, Any] | None = None,
    *,
    distance_mm: float = 450.0,
    n_runs: int = 3,
    acquisitions: int = 5,
    pixel_stride: int = 3,
    method: str = "height_lsq",
    seed: int = 2021,
    date: str = "2026-12-16",
) -> list[pd.DataFrame]:
    """``n_runs`` runs at one distance, each re-calibrated from new captures, with their conditions.

    Run ``k`` has ``setup_id = "recal-<D>mm-<k>"`` (the board set up again), ``calibration_id``
    naming its own calibration seed, ``date`` the given day plus ``k`` days, and ``operator``
    ``"simulation"``; its calibration captures and board captures come from its own seed stream.

    Parameters
    ----------
    scene : mapping, optional
        Overrides of :data:`plenoptic.THESIS_SCENE`.
    distance_mm : float, default 450
        The one working distance, mm.
    n_runs : int, default 3
        Runs (>= 2: reproducibility needs at least two).
    acquisitions : int, default 5
        Captures per run (>= 2: repeatability within a run needs two).
    pixel_stride : int, default 3
        Simulation resolution.
    method : str, default "height_lsq"
        The one assessment method (methods are fixed effects, not laboratories).
    seed : int, default 2021
        Root seed; run ``k`` uses the ``k``-th spawned stream.
    date : str, default "2026-12-16"
        ISO date of the first run.

    Returns
    -------
    list of DataFrame
        One faces table per run (for :func:`metrology.compare_runs`).
    """
    import datetime

    from plenoptic import THESIS_SCENE

    if int(n_runs) < 2:
        raise ValueError(f"n_runs: expected >= 2 runs (reproducibility compares runs), got {n_runs!r}")
    if int(acquisitions) < 2:
        raise ValueError(f"acquisitions: expected >= 2 per run (repeatability needs two), got {acquisitions!r}")
    sc = dict(THESIS_SCENE)
    sc.update(scene or {})
    day0 = datetime.date.fromisoformat(date)
    seeds = np.random.SeedSequence(int(seed)).generate_state(int(n_runs))
    out = []
    for k in range(int(n_runs)):
        cond = {
            "setup_id": f"recal-{float(distance_mm):g}mm-{k + 1}",
            "calibration_id": f"calibrated-{float(distance_mm):g}mm-seed{int(seeds[k])}",
            "date": (day0 + datetime.timedelta(days=k)).isoformat(),
            "operator": "simulation",
        }
        out.append(
            simulate_run(
                sc,
                distance_mm,
                acquisitions=acquisitions,
                pixel_stride=pixel_stride,
                methods=(method,),
                seed=int(seeds[k]),
                run=f"recal{k + 1}",
                conditions=cond,
            )
        )
    return out


def recalibrated_table(
    scene: Mapping[str, Any], distance_mm: float, n_runs: int, *, acquisitions: int = 5, seed: int = 2021
) -> dict:
    """The demo's re-calibrated runs and their ISO 5725-2 figures, as report tables and notes.

    Parameters
    ----------
    scene : mapping
        The demo's scene.
    distance_mm : float
        The one distance of the runs, mm.
    n_runs : int
        Runs (>= 2).
    acquisitions : int, default 5
        Captures per run.
    seed : int, default 2021
        Root seed.

    Returns
    -------
    dict
        ``{"tables": {"validity_recalibrated_runs", "validity_reproducibility"}, "notes": [...]}``;
        the first table is one row per run (its conditions, mean |error|, range), the second
        :attr:`metrology.ComparisonResult.reproducibility`.
    """
    from metrology import compare_runs
    from reports.report import summarize

    runs = recalibrated_runs(scene, distance_mm=distance_mm, n_runs=n_runs, acquisitions=acquisitions, seed=seed)
    rows = []
    for f in runs:
        s = summarize(f, with_thesis=False).iloc[0]
        rows.append(
            {
                "run": f["run"].iloc[0],
                **{k: f[k].iloc[0] for k in ("setup_id", "calibration_id", "date", "operator")},
                "acquisitions": int(f["acquisition"].nunique()),
                "mean_abs_relative_error_mm": float(s["mean_abs_relative_error_mm"]),
                "range_mm": float(s["range_mm"]),
            }
        )
    res = compare_runs(runs, labels=[f["run"].iloc[0] for f in runs], n_resamples=199)
    rep = res.reproducibility
    notes = [n for n in res.notes if "5725" in n]
    if len(rep):
        notes.append(
            f"ISO 5725-2 across {len(runs)} re-calibrated runs at {float(distance_mm):g} mm (each a new set-up, a new "
            f"calibration from new captures and another day; {acquisitions} acquisitions, height_lsq): median over faces "
            f"repeatability s_r = {rep['repeatability_sd_mm'].median():.3f} mm, between-run s_L = "
            f"{rep['between_run_sd_mm'].median():.3f} mm, reproducibility s_R = {rep['reproducibility_sd_mm'].median():.3f} mm."
        )
    return {
        "tables": {"validity_recalibrated_runs": pd.DataFrame(rows), "validity_reproducibility": rep},
        "notes": notes,
    }


def pick_spread(
    scene: Mapping[str, Any] | None = None,
    *,
    pick_seeds: Sequence[int] = tuple(range(10)),
    distances_mm: Sequence[float] = (450.0, 750.0),
    acquisitions: int = 4,
    pixel_stride: int = 3,
    seed: int = 2021,
) -> pd.DataFrame:
    """Algorithm 1's headline figures over the operator's free choice: which three points are picked.

    One run per distance (the same captures for every pick); for each pick seed the run's one pick is
    made on its first acquisition and used for all (``three_point``), and the run is also assessed
    with a pick per acquisition (``three_point_each``) and with algorithm 2 (``height_lsq``, which has
    no pick: one row).

    Parameters
    ----------
    scene : mapping, optional
        Overrides of :data:`plenoptic.THESIS_SCENE`.
    pick_seeds : sequence of int, default 0..9
        Seeds of :func:`metrology.pick_plate_points` (another person, another click).
    distances_mm : sequence of float, default (450, 750)
        Working distances, mm.
    acquisitions, pixel_stride, seed
        Of the run at each distance (:func:`simulate_run`).

    Returns
    -------
    DataFrame
        ``distance_mm, method, pick_seed`` (-1 for ``height_lsq``), ``mean_abs_relative_error_mm,
        range_mm``.
    """
    from plenoptic import THESIS_SCENE
    from reports.report import summarize

    sc = dict(THESIS_SCENE)
    sc.update(scene or {})
    rows = []
    for d in distances_mm:
        truth, acqs = _capture(sc, d, acquisitions, pixel_stride, seed, None)
        plans = [("height_lsq", -1)] + [(m, int(k)) for k in pick_seeds for m in ("three_point", "three_point_each")]
        for m, k in plans:
            s = summarize(_assess_run(acqs, truth, (m,), float(d), "", None, pick_seed=max(k, 0)), with_thesis=False)
            rows.append(
                {
                    "distance_mm": float(d),
                    "method": m,
                    "pick_seed": k,
                    "mean_abs_relative_error_mm": float(s["mean_abs_relative_error_mm"].iloc[0]),
                    "range_mm": float(s["range_mm"].iloc[0]),
                }
            )
    return pd.DataFrame(rows)
