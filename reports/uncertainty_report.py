"""The uncertainty budget in the report: its chart and its summary tables (presentation only).

:func:`budget_chart` draws, per face, each term's part of the variance of the per-face mean
over the run (calibration, noise, registration, artefact; issue 15 §1) above the faces' E_n
(|E_n| ≤ 1 green, else red). :func:`budget_summary` and :func:`uncertainty_summary` condense a
run budget per method and distance; :mod:`reports.sections.uncertainty` lays them out, and has
the chart drawn with the report's other figures.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

__all__ = ["budget_chart", "budget_summary", "uncertainty_summary"]

TERMS = ("calibration", "noise", "registration", "artefact")


def budget_chart(run: pd.DataFrame, *, title: str = "Uncertainty budget per face") -> Any:
    """Stacked variance per term and E_n per face, one panel pair per (method, distance) group (at most 4).

    Parameters
    ----------
    run : pandas.DataFrame
        Run budget (``run_budget`` rows with ``method``/``distance_mm``, ``u_<term>_mm``, ``En``, ``face``).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        Laid out, not saved (:func:`reports.drawing.render_figure` saves and closes it).
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    keys = [c for c in ("method", "distance_mm") if c in run.columns]
    groups = list(run.groupby(keys, sort=False)) if keys else [("all", run)]
    groups = groups[:4]
    fig, axes = plt.subplots(2 * len(groups), 1, figsize=(11, 3.2 * 2 * len(groups)), squeeze=False)
    colours = {"calibration": "tab:blue", "noise": "tab:orange", "registration": "tab:green", "artefact": "tab:purple"}
    for k, (key, g) in enumerate(groups):
        ax, ax2 = axes[2 * k, 0], axes[2 * k + 1, 0]
        x = np.arange(len(g))
        bottom = np.zeros(len(g))
        for t in TERMS:
            v = np.nan_to_num(g[f"u_{t}_mm"].to_numpy(dtype=float) ** 2)
            ax.bar(x, v, bottom=bottom, color=colours[t], label=t)
            bottom += v
        label = " · ".join(str(v) for v in (key if isinstance(key, tuple) else (key,)))
        ax.set_ylabel("u² of the run mean, mm²")
        ax.set_title(f"{title} — {label}")
        ax.legend(ncol=4, fontsize=8)
        ax.set_xticks(x, [""] * len(g))
        en = g["En"].to_numpy(dtype=float)
        ax2.bar(x, en, color=np.where(np.abs(en) <= 1, "tab:green", "tab:red"))
        for y in (-1, 1):
            ax2.axhline(y, color="k", lw=0.8, ls="--")
        ax2.set_ylabel("E_n")
        ax2.set_xticks(x, g["face"].astype(str), rotation=90, fontsize=6)
    fig.tight_layout()
    return fig


def uncertainty_summary(run: pd.DataFrame) -> pd.DataFrame:
    """The report's headline U: per distance × method the median over faces of the per-face mean's U.

    Parameters
    ----------
    run : pandas.DataFrame
        Run budget (one row per face and group, with ``distance_mm``, ``method``, ``U_mm``).

    Returns
    -------
    pandas.DataFrame
        ``distance_mm, method, U_mm, n_faces`` (the ``tables/uncertainty_summary`` of the report API).
    """
    need = {"distance_mm", "method", "U_mm"}
    missing = sorted(need - set(run.columns))
    if missing:
        raise ValueError(f"run: missing column(s) {missing}")
    g = run.dropna(subset=["U_mm"]).groupby(["distance_mm", "method"], sort=True)
    return g["U_mm"].agg(U_mm="median", n_faces="size").reset_index()


def budget_summary(run: pd.DataFrame) -> pd.DataFrame:
    """One row per (method, distance) group: median u/U, median share per term, dominant term, |E_n| > 1 share.

    Parameters
    ----------
    run : pandas.DataFrame
        Run budget.
    """
    keys = [c for c in ("method", "distance_mm", "run") if c in run.columns and run[c].notna().any()]
    rows = []
    for key, g in run.groupby(keys, sort=False, dropna=False) if keys else [((), run)]:
        rec = dict(zip(keys, key if isinstance(key, tuple) else (key,)))
        rec.update(n_faces=int(len(g)), median_u_mm=float(g["u_mm"].median()), median_U_mm=float(g["U_mm"].median()))
        for t in TERMS:
            rec[f"median_u_{t}_mm"] = float(g[f"u_{t}_mm"].median())
            rec[f"share_{t}"] = float(g[f"share_{t}"].median())
        rec["dominant"] = str(g["dominant"].value_counts().idxmax())
        rec["share_En_above_1"] = float((g["En"].abs() > 1).mean())
        rows.append(rec)
    return pd.DataFrame(rows)
