"""The uncertainty budget of the face heights: contributions, shares, U, E_n.

Every contribution ``i`` enters as an input standard uncertainty ``u(x_i)`` and a sensitivity
coefficient ``c_i``; its part of the height's uncertainty is ``u_i = |c_i| u(x_i)`` and the
contributions are taken as uncorrelated with each other (the calibration, the noise of the
points, the datum's noise and the artefact come from different sources), so (GUM eq. (10))

    u_mm² = u_calibration² + u_noise² + u_registration²      (the measurement)
    u_error² = u_mm² + u_artefact²                          (measured − reference)

``U_mm = k u_mm`` (k = 2), ``U_ref_mm = k u_artefact``, ``E_n = error / √(U_mm² + U_ref²)``
(ISO 13528) and ``share_<term> = u_<term>² / u_error²``; ``dominant`` names the largest.

:func:`combine` builds the per-face table from the terms, :func:`budget_table` the long table
(one row per face and term, with the sensitivity and the input uncertainty), and
:func:`run_budget` the budget of the per-face mean over the acquisitions of a run.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .decision import en_number
from .types import UncertaintyError

__all__ = ["BUDGET_TERMS", "budget_table", "combine", "combine_columns", "run_budget"]

#: The budget's terms, in report order; the last is the reference's (artefact's).
BUDGET_TERMS = ("calibration", "noise", "registration", "artefact")
_MEASUREMENT = BUDGET_TERMS[:3]


def combine(faces, terms: dict, *, error_mm=None, k: float = 2.0) -> pd.DataFrame:
    """Per-face budget from the terms (:func:`combine_columns` as a frame).

    Parameters
    ----------
    faces, terms, error_mm, k : see :func:`combine_columns`.
    """
    return pd.DataFrame(combine_columns(faces, terms, error_mm=error_mm, k=k))


def combine_columns(faces, terms: dict, *, error_mm=None, k: float = 2.0) -> dict:
    """Per-face budget from the terms, as ``{column: array (F,)}`` (a frame costs more than the maths).

    Parameters
    ----------
    faces : sequence (F,)
        Face ids.
    terms : dict
        ``{term: (u_input (F,), sensitivity (F,))}`` for terms of :data:`BUDGET_TERMS`
        (missing terms count as zero); ``u_input`` in the input's unit, the product in mm.
    error_mm : array_like (F,), optional
        Measured minus reference; gives the ``En`` column (NaN without it).
    k : float
        Coverage factor (default 2).

    Returns
    -------
    dict of the columns ``face, u_calibration_mm, u_noise_mm, u_registration_mm, u_artefact_mm,
    u_mm, U_mm, U_ref_mm, u_error_mm, share_calibration, share_noise, share_registration,
    share_artefact, dominant, error_mm, En``.
    """
    ids = list(faces)
    f = len(ids)
    unknown = sorted(set(terms) - set(BUDGET_TERMS))
    if unknown:
        raise UncertaintyError(f"terms: expected keys among {BUDGET_TERMS}, got {unknown}")
    if not (np.isfinite(k) and k > 0):
        raise UncertaintyError(f"k: expected a coverage factor > 0, got {k!r}")
    cols: dict = {"face": ids}
    for name in BUDGET_TERMS:
        u_in, c = terms.get(name, (np.zeros(f), np.ones(f)))
        u_in = np.broadcast_to(np.asarray(u_in, dtype=np.float64), (f,))
        c = np.broadcast_to(np.asarray(c, dtype=np.float64), (f,))
        if np.any(u_in[np.isfinite(u_in)] < 0):
            raise UncertaintyError(f"terms[{name!r}]: expected input uncertainties >= 0")
        cols[f"u_{name}_mm"] = np.abs(c) * u_in
    meas = np.sqrt(sum(cols[f"u_{t}_mm"] ** 2 for t in _MEASUREMENT))
    cols.update(u_mm=meas, U_mm=k * meas, U_ref_mm=k * cols["u_artefact_mm"])
    var = sum(cols[f"u_{t}_mm"] ** 2 for t in BUDGET_TERMS)
    cols["u_error_mm"] = np.sqrt(var)
    safe = np.where(var > 0, var, 1.0)
    shares = np.column_stack([np.where(var > 0, cols[f"u_{t}_mm"] ** 2 / safe, np.nan) for t in BUDGET_TERMS])
    for j, t in enumerate(BUDGET_TERMS):
        cols[f"share_{t}"] = shares[:, j]
    has = np.isfinite(shares).any(axis=1)
    best = np.argmax(np.where(np.isfinite(shares), shares, -1.0), axis=1)
    cols["dominant"] = np.where(has, np.asarray(BUDGET_TERMS, dtype=object)[best], "none")
    e = np.full(f, np.nan) if error_mm is None else np.broadcast_to(np.asarray(error_mm, dtype=np.float64), (f,))
    cols["error_mm"] = e
    cols["En"] = en_number(e, k * meas, cols["U_ref_mm"])
    return cols


def budget_table(faces, terms: dict, inputs: dict | None = None) -> pd.DataFrame:
    """Long budget table: one row per face and term.

    Columns ``face, term, input, u_input, sensitivity, u_mm, share`` (share of ``u_error²``).
    ``inputs`` names the input quantity of each term (defaults below).

    Parameters
    ----------
    faces : sequence (F,)
        Face ids.
    terms : dict
        ``{term: (u_input (F,), sensitivity (F,))}`` as for :func:`combine`.
    inputs : dict, optional
        ``{term: description}`` replacing the default input names.
    """
    names = {
        "calibration": "calibration parameters (combined, correlations included)",
        "noise": "per-point depth noise sigma_mm (sensitivity 1/sqrt(n_eff))",
        "registration": "height datum at the face (plate fit)",
        "artefact": "reference height of the face",
    }
    names.update(inputs or {})
    present = [t for t in BUDGET_TERMS if t in terms]
    if not present:
        raise UncertaintyError("terms: expected at least one term, got none")
    wide = combine_columns(faces, terms)
    f = len(wide["face"])
    u_in, c = (
        np.concatenate([np.broadcast_to(np.asarray(terms[t][j], dtype=np.float64), (f,)) for t in present])
        for j in (0, 1)
    )
    # one frame, term-major (all faces of the first term, then the next), not one per term
    return pd.DataFrame(
        {
            "face": np.tile(np.asarray(wide["face"], dtype=object), len(present)),
            "term": np.repeat(present, f),
            "input": np.repeat([names[t] for t in present], f),
            "u_input": u_in,
            "sensitivity": c,
            "u_mm": np.concatenate([wide[f"u_{t}_mm"] for t in present]),
            "share": np.concatenate([wide[f"share_{t}"] for t in present]),
        }
    )


def run_budget(
    per_acquisition: pd.DataFrame,
    *,
    shared_calibration: bool = True,
    k: float = 2.0,
    heights_mm=None,
    n_acquisitions: int | None = None,
) -> pd.DataFrame:
    """Budget of the per-face mean over the acquisitions of a run.

    Parameters
    ----------
    per_acquisition : pandas.DataFrame
        Stacked :func:`combine` tables with an ``acquisition`` column.
    shared_calibration : bool
        All acquisitions used one calibration (default): its term does not average down
        (fully correlated; the mean's term is the mean of the terms). With a new calibration
        per acquisition it averages like the noise.
    k : float
        Coverage factor.
    heights_mm : str, optional
        Column of the measured heights; when given, ``observed_sd_of_mean_mm`` (their std /
        √M) and ``random_ratio`` (observed / predicted random part of the mean's uncertainty)
        show whether the random terms explain the repeatability.
    n_acquisitions : int, optional
        The run's number of acquisitions when the rows are a sample of them: the random terms
        are then ``√(mean u²) / √n_acquisitions`` (the sample's mean variance, the run's count).

    Returns
    -------
    pandas.DataFrame, one row per face, columns of :func:`combine` plus ``n_acquisitions``.
    Noise and registration average as independent (``√Σu² / M``); the artefact does not
    average (one artefact).
    """
    need = {"face", "acquisition"} | {f"u_{t}_mm" for t in BUDGET_TERMS}
    missing = sorted(need - set(per_acquisition.columns))
    if missing:
        raise UncertaintyError(f"per_acquisition: missing columns {missing}")
    terms_all, faces, errors, extra = {t: ([], []) for t in BUDGET_TERMS}, [], [], []
    for face, g in per_acquisition.groupby("face", sort=False):
        m = len(g)
        faces.append(face)
        m_run = m if n_acquisitions is None else max(int(n_acquisitions), m)

        def indep(col: str, g=g, m_run=m_run) -> float:
            return float(np.sqrt(np.mean(g[col].to_numpy() ** 2) / m_run))

        cal = float(g["u_calibration_mm"].mean()) if shared_calibration else indep("u_calibration_mm")
        vals = {
            "calibration": cal,
            "noise": indep("u_noise_mm"),
            "registration": indep("u_registration_mm"),
            "artefact": float(g["u_artefact_mm"].mean()),
        }
        for t in BUDGET_TERMS:
            terms_all[t][0].append(vals[t])
            terms_all[t][1].append(1.0)
        errors.append(float(g["error_mm"].mean()) if "error_mm" in g else np.nan)
        rec = {"n_acquisitions": m_run}
        if heights_mm is not None:
            obs = float(g[heights_mm].std(ddof=1) / np.sqrt(m)) if m >= 2 else np.nan
            pred = (
                np.hypot(vals["noise"], vals["registration"])
                if shared_calibration
                else np.hypot(np.hypot(vals["noise"], vals["registration"]), cal)
            )
            rec.update(observed_sd_of_mean_mm=obs, random_ratio=obs / pred if pred > 0 else np.nan)
        extra.append(rec)
    out = combine(
        faces, {t: (np.asarray(a), np.asarray(b)) for t, (a, b) in terms_all.items()}, error_mm=np.asarray(errors), k=k
    )
    return pd.concat([out, pd.DataFrame(extra)], axis=1)
