"""The uncertainty budget of an assessment run: the camera and metrology sides of the seam.

:func:`metrology.uncertainty.acquisition_budget` needs, per acquisition, the cloud, the per-point
face labels, the assessed pose and — for the calibration term — the calibration's parameter
estimate, its covariance and a callback θ -> points. Only ``reports`` may import both
``plenoptic`` and ``metrology``, so the callback is built here
(:func:`calibration_input`): the points of a per-face subsample are mapped back to sensor
coordinates with the calibrated :class:`plenoptic.ProjectionModel` once, and every θ maps them
forward again (seed 001 §2.4, eqs. 2.13–2.18).

Where the covariance comes from: the ``CalibrationResult`` of :func:`plenoptic.calibrate`
(``parameters``, ``covariance``). A camera file does not store it yet
(/tmp/arch/REQUESTS.md); :func:`write_covariance` / :func:`read_covariance` keep it in a sidecar
``<camera>.covariance.csv`` beside the camera TOML, written by ``plenometry calibrate``.

``--uncertainty`` modes: ``gum`` (default: first order costs 7–28 % of ``assess`` per
acquisition in ``benchmarks/bench_uncertainty.py``, and answers "± what?" for every face), ``mc``
(adds 1000 Monte Carlo draws through the projection model, 3–7 s per acquisition on the shared
2-core machine, and the GUM-S1 §8 check that first order is good enough), ``none``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "FACE_UNCERTAINTY_COLUMNS",
    "UNCERTAINTY_MODES",
    "RunUncertainty",
    "add_to_faces",
    "calibration_input",
    "covariance_path",
    "demo_calibration_covariance",
    "face_labels",
    "read_covariance",
    "run_uncertainty",
    "uncertainty_decisions",
    "write_covariance",
]

UNCERTAINTY_MODES = ("none", "gum", "mc")
#: Columns the budget adds to ``faces.csv``.
FACE_UNCERTAINTY_COLUMNS = [
    "u_calibration_mm",
    "u_noise_mm",
    "u_registration_mm",
    "u_artefact_mm",
    "u_mm",
    "U_mm",
    "U_ref_mm",
    "En",
    "n_eff",
    "dominant",
]


def covariance_path(camera_toml: str | Path) -> Path:
    """The sidecar of a camera file: ``camera.toml`` -> ``camera.covariance.csv``.

    Parameters
    ----------
    camera_toml : path
        The camera file.
    """
    p = Path(camera_toml)
    return p.with_name(p.stem + ".covariance.csv")


def write_covariance(
    path: str | Path, parameters: pd.DataFrame, covariance: np.ndarray, *, overwrite: bool = False
) -> Path:
    """Write ``parameter, value, std_error, unit`` and the covariance matrix columns (one per parameter).

    Parameters
    ----------
    path : path
        Output CSV.
    parameters : pandas.DataFrame
        ``parameter, value[, unit]`` (``CalibrationResult.parameters``).
    covariance : ndarray (P, P)
    overwrite : bool
        Replace an existing file (default False).
    """
    from _plenometry import atomic_write_bytes

    names = [str(n) for n in parameters["parameter"]]
    cov = np.asarray(covariance, dtype=np.float64)
    if cov.shape != (len(names), len(names)):
        raise ValueError(f"covariance: expected shape ({len(names)}, {len(names)}), got {cov.shape}")
    table = pd.DataFrame(
        {"parameter": names, "value": parameters["value"].to_numpy(float), "unit": parameters.get("unit", "")}
    )
    for j, n in enumerate(names):
        table[f"cov_{n}"] = cov[:, j]
    atomic_write_bytes(Path(path), table.to_csv(index=False, float_format="%.17g").encode(), overwrite=overwrite)
    return Path(path)


def read_covariance(path: str | Path) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Read a covariance sidecar: (names, values (P,), covariance (P, P)).

    Parameters
    ----------
    path : path
        A sidecar written by :func:`write_covariance`.
    """
    table = pd.read_csv(path)
    need = {"parameter", "value"}
    if not need <= set(table.columns):
        raise ValueError(f"{path}: expected columns parameter, value, cov_<name>...; got {list(table.columns)}")
    names = tuple(str(n) for n in table["parameter"])
    missing = [f"cov_{n}" for n in names if f"cov_{n}" not in table.columns]
    if missing:
        raise ValueError(f"{path}: missing covariance column(s) {missing}")
    cov = table[[f"cov_{n}" for n in names]].to_numpy(dtype=np.float64)
    return names, table["value"].to_numpy(dtype=np.float64), cov


def calibration_input(
    model: Any, names, values, covariance, points_mm, labels, *, max_points_per_face: int = 200, rng=0
):
    """The camera side of the seam: a :class:`metrology.uncertainty.CalibrationInput`.

    Parameters
    ----------
    model : plenoptic.ProjectionModel
        The calibrated model the cloud was converted with.
    names, values, covariance
        Calibrated parameters (``ProjectionModel`` field names), their values and covariance.
    points_mm : ndarray (N, 3)
        Camera-frame cloud.
    labels : ndarray (N,) or metrology.uncertainty.LabelIndex
        Per-point face labels (plate -2), or their :func:`metrology.label_index` (built once
        per acquisition and shared with :func:`metrology.acquisition_budget`).
    max_points_per_face : int
        Subsample per face and of the plate (default 200, :meth:`metrology.uncertainty.LabelIndex.draw`).
    rng : int or numpy.random.Generator
        Subsample seed.
    """
    from metrology import CalibrationInput, label_index

    names = tuple(str(n) for n in names)
    bad = [n for n in names if not hasattr(model, n)]
    if bad:
        raise ValueError(f"covariance: parameter(s) {bad} are not fields of the camera model")
    sub, lab_sub = label_index(labels).draw(max_points_per_face, rng=rng, keep=[-2])
    x_px, y_px, v = model.to_virtual(np.asarray(points_mm)[sub].astype(np.float64))
    ok = np.isfinite(x_px) & np.isfinite(y_px) & np.isfinite(v)
    lab_sub, x_px, y_px, v = lab_sub[ok], x_px[ok], y_px[ok], v[ok]

    def points_from_parameters(theta: np.ndarray) -> np.ndarray:
        return model.replace(**dict(zip(names, map(float, theta)))).to_metric(x_px, y_px, v)

    return CalibrationInput(
        np.asarray(values, dtype=np.float64),
        np.asarray(covariance, dtype=np.float64),
        names,
        lab_sub,
        points_from_parameters,
    )


def face_labels(points_mm: np.ndarray, truth: Any, board_from_camera: np.ndarray, diagnostics: dict) -> np.ndarray:
    """Per-point labels under the assessed pose, with the assessment's margin and gate.

    For a batch, whose results keep no per-point labels (``Assessment.labels`` would hold a
    cloud's worth of memory per acquisition × method): the pipeline's own one-pass labelling
    (:func:`metrology.label_cloud`) with the gate centred on the CAD heights (the assessment
    centred it on measured medians; the labels agree to about one point in a million).

    Parameters
    ----------
    points_mm : ndarray (N, 3)
        Camera-frame cloud, mm.
    truth : targets.BoardTruth
    board_from_camera : ndarray (4, 4)
        Assessed pose.
    diagnostics : dict
        The assessment's diagnostics (``margin_mm``, ``height_gate_mm``).
    """
    from metrology import face_grid, label_cloud, segment_faces

    def given(key):
        v = diagnostics.get(key)
        return None if v is None or not np.isfinite(v) else float(v)

    margin, gate = given("margin_mm"), given("height_gate_mm")
    t = np.asarray(board_from_camera, dtype=np.float64)
    if margin is None:  # no recorded margin: the segmentation's own default
        b = np.asarray(points_mm, dtype=np.float64) @ t[:3, :3].T + t[:3, 3]
        return segment_faces(b, truth, height_gate_mm=gate).labels
    labels, _, _ = label_cloud(np.asarray(points_mm), t, truth, face_grid(truth), "footprint", margin, gate, None)
    return labels


#: Acquisitions of a run whose residuals are pooled into its one noise-correlation fit.
POOLED_ACQUISITIONS = 3


#: Files whose finite points the budget keeps (the rows come acquisition by acquisition, each
#: with every method, and a run's first POOLED_ACQUISITIONS are read ahead for its correlation)
_CLOUDS_KEPT = POOLED_ACQUISITIONS + 1


class CloudChangedError(ValueError):
    """A cloud's file no longer has the SHA-256 it was assessed with."""


def _finite_points(path: str, scan: Any, sha256: Any, clouds: dict) -> np.ndarray:
    """The finite points of one assessed file, read once for all the rows that share it.

    Each acquisition has a row per assessed method, and each read parses and hashes the whole file
    again (27.6 MB a demo PCD: 0.15-0.25 s); ``clouds`` keeps the last
    :data:`_CLOUDS_KEPT` files' points (dict order is the least recently used first). The hash is
    checked against the one the assessment recorded: a file rewritten since would be budgeted
    with points the faces' statistics did not come from.
    """
    from metrology import read_cloud

    # the batch's ``scan`` column (a multi-scan E57 file: one acquisition per scan), NaN elsewhere
    scan = int(scan) if scan is not None and np.isfinite(float(scan)) else None
    key = (str(path), scan)
    if key in clouds:
        clouds[key] = clouds.pop(key)
        return clouds[key]
    cloud = read_cloud(path, scan=scan)
    if isinstance(sha256, str) and sha256 and cloud.sha256 != sha256:
        raise CloudChangedError(
            f"{path}: changed since it was assessed (SHA-256 {cloud.sha256[:12]}..., assessed "
            f"{sha256[:12]}...); its budget is not computed (assess it again)"
        )
    pts = cloud.points_mm
    pts = pts[np.isfinite(pts).all(axis=1)]
    pts.flags.writeable = False  # shared by the rows: nothing downstream may change it in place
    clouds[key] = pts
    while len(clouds) > _CLOUDS_KEPT:
        clouds.pop(next(iter(clouds)))
    return pts


def _prepared(batch: Any, acq: pd.DataFrame, r: Any, truth: Any, clouds: dict) -> tuple | CloudChangedError:
    """(finite points (N, 3), pose, LabelIndex) of one budgeted acquisition row, or the error that
    its cloud changed since its assessment (kept for the row's own turn, which notes it)."""
    from metrology import label_index

    try:
        pts = _finite_points(r.path, getattr(r, "scan", None), getattr(r, "sha256", None), clouds)
    except CloudChangedError as exc:
        return exc
    pose = batch.board_from_camera(r.acquisition, r.method)
    diag = {k[5:]: getattr(r, k) for k in acq.columns if k.startswith("diag_")}
    return pts, pose, label_index(face_labels(pts, truth, pose, diag))  # grouped once for every subsample


def _of_row(df: pd.DataFrame, r: Any, **first: Any) -> pd.DataFrame:
    """A copy of ``df`` led by the row's ``acquisition`` and ``method`` (then ``first``'s columns)."""
    out = df.copy()
    for k, (name, value) in enumerate({"acquisition": r.acquisition, "method": r.method, **first}.items()):
        out.insert(k, name, value)
    return out


def _pooled_correlation(first: list[int], prepared: dict, prepare: Callable, n_faces: int, rng: int) -> Any:
    """The run's noise correlation from its first acquisitions' budget subsamples, or None (each then fits its own).

    The rows ``first`` are prepared now (``prepare(row)``) and kept in ``prepared`` for their own
    turn; a row whose cloud changed since its assessment is left out. Each subsample is the one
    the acquisition's own budget draws (same seed ``rng + i``).
    """
    from metrology import UncertaintyError, noise_sample, pooled_correlation

    for j in first:
        prepared.setdefault(j, prepare(j))
    pooled = [(j, prepared[j]) for j in first if isinstance(prepared[j], tuple)]
    if not pooled:
        return None
    try:
        c = pooled_correlation(
            [noise_sample(pts, labels, pose, rng=rng + j) for j, (pts, pose, labels) in pooled], n_faces, rng=rng
        )
    except UncertaintyError:
        return None
    return c if np.isfinite(c.length_mm) and c.sill_mm2 > 0 else None


@dataclass(frozen=True)
class RunUncertainty:
    """The budget of a run: per acquisition × method × face, per face over the run, long table."""

    faces: pd.DataFrame
    relative: pd.DataFrame
    run: pd.DataFrame
    table: pd.DataFrame
    validation: pd.DataFrame
    notes: list


def run_uncertainty(
    batch: Any,
    truth: Any,
    *,
    mode: str = "gum",
    camera: Any = None,
    covariance: tuple | None = None,
    truth_table: pd.DataFrame | None = None,
    n_draws: int = 1000,
    progress: Callable[[int, int], None] | None = None,
    max_acquisitions: int | None = None,
    calibration_for: Callable[[Any], tuple | None] | None = None,
    rng: int = 0,
) -> RunUncertainty:
    """Budget of every acquisition × method of a :class:`metrology.BatchResult`.

    The clouds are read again from ``batch.acquisitions["path"]`` (``read_cloud``); the pose is
    the assessed one. Without ``camera`` and ``covariance`` the calibration term is 0 and a note
    says so (``mode`` is then effectively ``"none"`` for that term). ``max_acquisitions``
    budgets only the first that many acquisitions of every method (and distance): the per-run
    budget then still averages their terms as if they were the run's (a note says so) — the
    terms of one set-up differ little between acquisitions. ``calibration_for(row)`` (a row of
    ``batch.acquisitions``) may return ``(model, (names, values, covariance))`` per acquisition —
    the demo's calibrations differ per distance; it overrides ``camera``/``covariance``. The
    noise correlation (the variogram fit) of each run (method × distance × run) is fitted once, on
    the residuals of its first :data:`POOLED_ACQUISITIONS` budgeted acquisitions pooled, and used
    for all of them: one camera, distance and board make one noise process, one acquisition's
    fit scatters, and the fit is the largest part of a budget's cost.

    Parameters
    ----------
    batch : metrology.BatchResult
    truth : targets.BoardTruth
    mode : {gum, mc, none}
    camera : plenoptic.ProjectionModel, optional
        The calibrated model the clouds were converted with.
    covariance : (names, values, covariance), optional
    truth_table : pandas.DataFrame, optional
        Measured truth (``face, height_mm, u_mm``).
    n_draws : int
        Monte Carlo draws for ``mode=mc``.
    progress : callable(done, total), optional
    max_acquisitions : int, optional
    calibration_for : callable(row) -> (model, covariance) or None, optional
    rng : int
    """
    from metrology import acquisition_budget, en_number, run_budget

    if mode not in UNCERTAINTY_MODES:
        raise ValueError(f"--uncertainty: expected one of {UNCERTAINTY_MODES}, got {mode!r}")
    notes = []
    cal_mode = mode
    if mode != "none" and calibration_for is None and (camera is None or covariance is None):
        cal_mode = "none"
        notes.append(
            "calibration term not included: no calibration covariance was given (camera file without its .covariance.csv sidecar)"
        )
    faces_ids = truth.faces["face"].astype(str).tolist()
    nominal = truth.faces["height_mm"].to_numpy(dtype=np.float64)
    rows, rel_rows, tables, vals = [], [], [], []
    acq = batch.acquisitions
    run_keys = ["method"] + [c for c in ("distance_mm", "run") if c in acq.columns]
    if max_acquisitions is not None:
        acq = acq.groupby(run_keys, sort=False, dropna=False).head(int(max_acquisitions))
        notes.append(
            f"uncertainty budget computed on {len(acq)} of {len(batch.acquisitions)} acquisition x method rows "
            f"(the first {int(max_acquisitions)} of each method and distance); faces.csv has u/U/En only for those"
        )
    order = list(acq.itertuples(index=False))
    key_of = [tuple(getattr(r, c) for c in run_keys) for r in order]
    # per run: the noise correlation pooled over its first budgeted acquisitions, those rows prepared
    # ahead; finite points per file, shared by its rows (_finite_points)
    run_correlation, prepared, clouds = {}, {}, {}
    for i, r in enumerate(order):
        run_key = key_of[i]
        if run_key not in run_correlation:
            first = [j for j, k in enumerate(key_of) if k == run_key][:POOLED_ACQUISITIONS]
            prepare = lambda j: _prepared(batch, acq, order[j], truth, clouds)  # noqa: E731
            run_correlation[run_key] = _pooled_correlation(first, prepared, prepare, len(faces_ids), rng)
        inputs = prepared.pop(i) if i in prepared else _prepared(batch, acq, r, truth, clouds)
        if isinstance(inputs, CloudChangedError):
            notes.append(f"{r.acquisition} ({r.method}): {inputs}")
            continue
        pts, pose, labels = inputs
        sel = (batch.faces["acquisition"] == r.acquisition) & (batch.faces["method"] == r.method)
        f = batch.faces[sel].set_index("face").reindex(faces_ids)
        cal, this_mode = None, cal_mode
        pair = calibration_for(r) if calibration_for is not None else (camera, covariance)
        if this_mode != "none" and (pair is None or pair[1] is None):
            this_mode = "none"
            notes.append(f"{r.acquisition} ({r.method}): calibration term not included (no covariance)")
        elif this_mode != "none":
            names, values, cov = pair[1]
            cal = calibration_input(pair[0], names, values, cov, pts, labels, rng=rng + i)
        try:
            b = acquisition_budget(
                pts,
                labels,
                faces_ids,
                nominal,
                pose,
                plate_top_z_mm=float(truth.plate_top_z_mm),
                calibration=cal,
                mode=this_mode,
                height_mm=f["mean_mm"].to_numpy(dtype=np.float64),
                truth_table=truth_table,
                n_draws=n_draws,
                correlation=run_correlation[run_key],
                rng=rng + i,
            )
        except ValueError as exc:  # a budget the data cannot support is noted, not fatal
            notes.append(f"{r.acquisition} ({r.method}): uncertainty budget not computed: {exc}")
            continue
        for df, out in ((b.faces, rows), (b.relative, rel_rows), (b.table, tables)):
            out.append(_of_row(df, r))
        if b.validation is not None:
            vals.append(_of_row(b.validation, r, face=faces_ids))
        if progress is not None:
            progress(i + 1, len(acq))
    for key, c in run_correlation.items():
        if c is not None:
            n = min(key_of.count(key), POOLED_ACQUISITIONS)
            notes.append(
                f"noise correlation of run {' · '.join(map(str, key))} fitted once, pooled over its first {n} budgeted "
                f"acquisition(s): {c.model}, length {c.length_mm:.2f} mm, correlated share {c.correlated_fraction:.2f}"
            )
    if not rows:
        empty = pd.DataFrame(columns=["acquisition", "method", "face", *FACE_UNCERTAINTY_COLUMNS, "status"])
        return RunUncertainty(empty, empty.copy(), pd.DataFrame(), pd.DataFrame(), pd.DataFrame(), notes)
    faces = pd.concat(rows, ignore_index=True)
    keys = ["method"] + [c for c in ("distance_mm", "run") if c in acq.columns]
    if len(keys) > 1:
        faces = faces.merge(
            acq[["acquisition", "method"] + keys[1:]].drop_duplicates(), on=["acquisition", "method"], how="left"
        )
    runs = []
    full = batch.faces[batch.faces["status"] == "ok"]
    for key, g in faces[faces["status"] == "ok"].groupby(keys, sort=False, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        sel = np.ones(len(full), dtype=bool)
        for name, value in zip(keys, key):
            if name in full.columns:
                sel &= (full[name] == value).to_numpy() | (pd.isna(value) & full[name].isna()).to_numpy()
        n_run = int(full.loc[sel, "acquisition"].nunique()) or None
        rb = run_budget(g, heights_mm="height_mm", n_acquisitions=n_run)
        # the run mean's error over every acquisition of the run, not only the budgeted ones
        err = full[sel].groupby("face")["error_mm"].mean()
        rb["error_mm"] = rb["face"].map(err).to_numpy(dtype=np.float64)
        rb["En"] = en_number(rb["error_mm"].to_numpy(), rb["U_mm"].to_numpy(), rb["U_ref_mm"].to_numpy())
        for j, name in enumerate(keys):
            rb.insert(j, name, key[j])
        runs.append(rb)
    return RunUncertainty(
        faces=faces,
        relative=pd.concat(rel_rows, ignore_index=True),
        run=pd.concat(runs, ignore_index=True) if runs else pd.DataFrame(),
        table=pd.concat(tables, ignore_index=True),
        validation=pd.concat(vals, ignore_index=True) if vals else pd.DataFrame(),
        notes=notes,
    )


def add_to_faces(faces: pd.DataFrame, unc: RunUncertainty) -> pd.DataFrame:
    """``faces`` (the batch table) with the budget's columns merged on acquisition, method, face.

    Parameters
    ----------
    faces : pandas.DataFrame
        The batch's faces table (``acquisition, method, face`` ...).
    unc : RunUncertainty
    """
    cols = ["acquisition", "method", "face"] + FACE_UNCERTAINTY_COLUMNS
    return faces.merge(unc.faces.reindex(columns=cols), on=["acquisition", "method", "face"], how="left")


#: The optional model terms a circle-grid calibration starts at zero (mirrors
#: ``plenoptic.camera_calibration``; checked by :func:`demo_calibration_covariance`).
_IDEAL_TERMS = ("tilt_theta_rad", "tilt_sigma_rad", "shift_x_mm", "shift_y_mm", "k1", "k2", "d1", "d2", "dd")


def demo_calibration_covariance(camera: Any, calibration: Any, terms: Any = "auto") -> tuple | None:
    """Recover the covariance of a simulated calibration (``plenoptic.CameraCalibration``).

    ``CameraCalibration`` keeps the model, not the fit's covariance (requested in
    /tmp/arch/REQUESTS.md), so the same observations are simulated again from the recorded seed
    and fitted again. Returns ``(names, values, covariance)``, or None when the calibration was
    not a circle-grid fit or the refit does not reproduce the recorded model (then the caller
    leaves the calibration term out and says so).

    Parameters
    ----------
    camera : plenoptic.SimulatedCamera
        The simulated camera (its ``model`` is the true lens).
    calibration : plenoptic.CameraCalibration
        The calibration to reproduce (``parameters`` holds seed, poses, noise).
    terms : str or sequence
        The calibration's ``terms`` argument.
    """
    import dataclasses

    from plenoptic import calibrate, planar_grid_mm, simulate_observations, target_poses

    par = getattr(calibration, "parameters", {}) or {}
    if getattr(calibration, "mode", None) != "calibrated" or "seed" not in par:
        return None
    m = camera.model
    seed = int(par["seed"])
    poses = target_poses(int(par["n_poses"]), model=m, distance_mm=float(par["distance_mm"]), rng=seed)
    obs = simulate_observations(
        m, planar_grid_mm(), poses, sigma_px=float(par["sigma_px"]), sigma_v=float(par["sigma_v"]), rng=seed
    )
    ideal = {n: 0.0 for n in _IDEAL_TERMS if hasattr(m, n)}
    nominal = dataclasses.replace(
        m,
        focal_length_mm=m.focal_length_mm * 1.02,
        mla_sensor_distance_mm=m.mla_sensor_distance_mm * 1.05,
        focus_distance_mm=m.focus_distance_mm * 1.03,
        **ideal,
    )
    res = calibrate(
        obs, nominal, terms=terms, sigma_px=max(float(par["sigma_px"]), 1e-3), sigma_v=max(float(par["sigma_v"]), 1e-5)
    )
    names = tuple(str(n) for n in res.parameters["parameter"])
    values = res.parameters["value"].to_numpy(dtype=np.float64)
    recorded = np.array([float(getattr(calibration.model, n)) for n in names])
    if not np.allclose(values, recorded, rtol=1e-9, atol=0.0):
        return None
    return names, values, np.asarray(res.covariance, dtype=np.float64)


def _source_rows(run: Any) -> pd.DataFrame | None:
    """The rows of a compared run's source table that carry the budget's terms (None without them)."""
    src = Path(str(run.source))
    if src.is_dir():
        src = next((src / n for n in ("faces.parquet", "faces.csv") if (src / n).is_file()), src)
    if not src.is_file():
        return None
    table = pd.read_parquet(src) if src.suffix == ".parquet" else pd.read_csv(src)
    need = {"acquisition", "face", "status", "mean_mm"} | {
        f"u_{t}_mm" for t in ("calibration", "noise", "registration", "artefact")
    }
    if not need <= set(table.columns):
        return None
    table = table[table["acquisition"].astype(str).isin(run.acquisitions) & (table["status"] == "ok")]
    if run.method not in ("", "mixed") and "method" in table.columns:
        table = table[table["method"] == run.method]
    if run.distance_mm is not None and "distance_mm" in table.columns:
        table = table[np.isclose(table["distance_mm"].astype(float), float(run.distance_mm))]
    table = table.dropna(subset=["u_noise_mm"])
    return table if len(table) else None


def uncertainty_decisions(loaded: Any, result: Any, *, mpe_mm: float | None = None, k: float = 2.0) -> dict:
    """Decisions of a comparison that use the expanded uncertainty (issue 15 §2).

    Returns ``{"run_budget": ..., "differences": ..., "conformity": ...}`` (empty DataFrames for
    runs whose tables carry no budget): the per-face budget of every run's mean
    (:func:`metrology.run_budget`); for every compared pair and face the difference of the run
    means against ``U`` of the difference (:func:`metrology.is_difference`: a difference smaller
    than its expanded uncertainty is not called one), beside the statistical test's verdict; and
    with ``mpe_mm`` the ISO 14253-1 zone of each run mean's error (``pass`` / ``fail`` /
    ``undecided``, :func:`metrology.conformity`, U of the error including the reference's).

    Parameters
    ----------
    loaded : sequence of metrology Run
        The runs compared (:func:`metrology.load_runs`).
    result : metrology.ComparisonResult
    mpe_mm : float, optional
        Maximum permissible error for the conformity zones.
    k : float
        Coverage factor (default 2).
    """
    from metrology import conformity, is_difference, run_budget

    budgets = {}
    for r in loaded:
        rows = _source_rows(r)
        if rows is not None:
            rb = run_budget(rows, heights_mm="mean_mm", k=k)
            rb.insert(0, "group", r.label)
            budgets[r.label] = rb
    run_df = pd.concat(budgets.values(), ignore_index=True) if budgets else pd.DataFrame()
    diffs = []
    pw = result.pairwise
    if len(run_df) and len(pw):
        u = run_df.set_index(["group", "face"])["u_mm"]
        for row in pw.itertuples(index=False):
            ka, kb = (row.group_a, row.item), (row.group_b, row.item)
            if ka not in u.index or kb not in u.index:
                continue
            d = is_difference(row.mean_b_mm, row.mean_a_mm, u[kb], u[ka], k=k).iloc[0]
            diffs.append(
                {
                    "group_a": row.group_a,
                    "group_b": row.group_b,
                    "design": row.design,
                    "face": row.item,
                    "diff_mm": d["difference_mm"],
                    "U_diff_mm": d["U_difference_mm"],
                    "beyond_U": bool(d["significant"]),
                    "significant_test": bool(row.significant),
                    "called_a_difference": bool(d["significant"] and row.significant),
                }
            )
    conf = pd.DataFrame()
    if mpe_mm is not None and len(run_df):
        conf = run_df[["group", "face", "error_mm", "u_error_mm"]].copy()
        conf["U_error_mm"] = k * conf["u_error_mm"]
        conf["mpe_mm"] = float(mpe_mm)
        conf["decision"] = conformity(conf["error_mm"], conf["U_error_mm"], upper_mm=float(mpe_mm))
    return {"run_budget": run_df, "differences": pd.DataFrame(diffs), "conformity": conf}
