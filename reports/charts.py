"""The report's board charts: R × C heat maps, box plots by board row, forest plots, acceptance bars.

Each function draws one matplotlib figure and returns it (the report saves it as PNG + SVG and
closes it: see :class:`reports.content.ReportFigure`). matplotlib is imported inside. Palettes are
colour-blind safe: ``RdBu_r`` (ColorBrewer diverging) for signed errors on a symmetric range,
``viridis`` for magnitudes, blue/orange (Okabe–Ito) for two classes.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "BLUE",
    "ORANGE",
    "face_row_col",
    "board_grid",
    "heatmap_figure",
    "row_boxplot_figure",
    "forest_figure",
    "acceptance_figure",
    "calibration_residual_figure",
    "nice_step",
]

#: Okabe–Ito blue and vermillion/orange (distinguishable with every common colour-vision deficiency).
BLUE = "#0072B2"
ORANGE = "#D55E00"
_FACE = re.compile(r"^r(\d+)c(\d+)$")


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def face_row_col(face: str) -> tuple[int, int] | None:
    """``"r2c5"`` -> ``(2, 5)``; None for a face name outside the grid scheme."""
    m = _FACE.match(str(face))
    return (int(m.group(1)), int(m.group(2))) if m else None


def board_grid(faces: Sequence[str], values: Sequence[float]) -> np.ndarray:
    """Values of ``r<i>c<j>`` faces as an R × C array (NaN where a face is missing).

    Raises ValueError naming ``faces`` when no face follows the ``r<i>c<j>`` scheme.
    """
    rc = [face_row_col(f) for f in faces]
    if not any(rc):
        raise ValueError(f"faces: expected names like 'r0c0', got {list(faces)[:3]}")
    n_r = 1 + max(p[0] for p in rc if p)
    n_c = 1 + max(p[1] for p in rc if p)
    grid = np.full((n_r, n_c), np.nan)
    for p, v in zip(rc, values):
        if p:
            grid[p] = float(v)
    return grid


def _cell_text(ax: Any, grid: np.ndarray, norm: Any, cmap: Any, fmt: str, fontsize: float) -> None:
    for (i, j), v in np.ndenumerate(grid):
        if np.isfinite(v):
            r, g, b, _ = cmap(norm(v))
            light = 0.299 * r + 0.587 * g + 0.114 * b > 0.55  # luminance: dark text on light cells
            ax.text(
                j, i, format(v, fmt), ha="center", va="center", fontsize=fontsize, color="#111" if light else "#fff"
            )


def _outline(ax: Any, grid: np.ndarray, limit: float) -> None:
    from matplotlib.patches import Rectangle

    for (i, j), v in np.ndenumerate(grid):
        if np.isfinite(v) and abs(v) > limit:
            ax.add_patch(Rectangle((j - 0.45, i - 0.45), 0.9, 0.9, fill=False, edgecolor="#000", lw=1.1))


def _fixed_layout(
    fig: Any, nrows: int, ncols: int, margins_in: tuple[float, float, float, float], gaps_in: tuple[float, float]
) -> None:
    """Place an ``nrows`` × ``ncols`` subplot grid with margins and gaps in inches.

    ``margins_in`` = (left, right, top, bottom), ``gaps_in`` = (between columns, between rows).
    The charts know their font sizes, so their margins are fixed; constrained layout measured
    every tick label and cell value of every panel to find the same ones (half of a 45-panel
    figure's drawing time).
    """
    width_in, height_in = fig.get_size_inches()
    left, right, top, bottom = margins_in
    gap_x, gap_y = gaps_in
    slot_w = (width_in - left - right - gap_x * (ncols - 1)) / ncols
    slot_h = (height_in - top - bottom - gap_y * (nrows - 1)) / nrows
    fig.subplots_adjust(
        left=left / width_in,
        right=1 - right / width_in,
        bottom=bottom / height_in,
        top=1 - top / height_in,
        wspace=gap_x / slot_w,
        hspace=gap_y / slot_h,
    )


def heatmap_figure(
    panels: Sequence[tuple[str, pd.DataFrame]],
    *,
    value: str = "error_mm",
    label: str = "mean error [mm]",
    diverging: bool = True,
    fmt: str = "+.2f",
    panel_width_in: float = 3.0,
    ncols: int | None = None,
    flag_abs_above: float | None = None,
) -> Any:
    """One R × C heat map per panel, values written in the cells, one shared colour scale.

    Parameters
    ----------
    panels : sequence of (title, DataFrame)
        Each frame has ``face`` and ``value`` columns (one row per face).
    diverging : bool
        Signed values on ``RdBu_r`` with a symmetric range ±max|value| (default); else
        ``viridis`` from 0.
    flag_abs_above : float, optional
        Outline (black frame, bold value) every cell with ``|value| >`` this, e.g. 1 for E_n.
    """
    plt = _plt()
    from matplotlib.colors import Normalize

    grids = [board_grid(df["face"].tolist(), df[value].to_numpy(float)) for _, df in panels]
    finite = np.concatenate([g[np.isfinite(g)] for g in grids]) if grids else np.zeros(1)
    top = float(np.max(np.abs(finite))) if finite.size else 1.0
    top = top if top > 0 else 1.0
    norm = Normalize(-top, top) if diverging else Normalize(0.0, top)
    cmap = plt.get_cmap("RdBu_r" if diverging else "viridis")
    ncols = ncols or len(panels)
    nrows = int(np.ceil(len(panels) / ncols))
    n_r, n_c = grids[0].shape
    width_in, height_in = panel_width_in * ncols + 0.6, panel_width_in * n_r / n_c * nrows + 0.5
    fig, axes = plt.subplots(nrows, ncols, figsize=(width_in, height_in), squeeze=False)
    # tick labels 6 pt, titles 9 pt; the colour bar (7-8 pt) gets the right-hand 0.75 in
    right_in, top_in, bottom_in = 0.75, 0.26, 0.22
    _fixed_layout(fig, nrows, ncols, (0.3, right_in, top_in, bottom_in), (0.3, 0.42))
    for k, ax in enumerate(axes.flat):
        if k >= len(panels):
            ax.axis("off")
            continue
        im = ax.imshow(grids[k], cmap=cmap, norm=norm)
        _cell_text(
            ax, grids[k], norm, cmap, fmt, fontsize=float(np.clip(2.3 * panel_width_in * 7 / max(n_c, 1), 4.0, 8.0))
        )
        if flag_abs_above is not None:
            _outline(ax, grids[k], float(flag_abs_above))
        ax.set_title(panels[k][0], fontsize=9)
        ax.set_xticks(range(n_c), [f"c{j}" for j in range(n_c)], fontsize=6)
        ax.set_yticks(range(n_r), [f"r{i}" for i in range(n_r)], fontsize=6)
        ax.tick_params(length=0)
    bar_h = 0.85 * (height_in - top_in - bottom_in)
    cax = fig.add_axes(
        (
            (width_in - right_in + 0.1) / width_in,
            (height_in - bar_h) / 2 / height_in,
            0.12 / width_in,
            bar_h / height_in,
        )
    )
    cb = fig.colorbar(im, cax=cax)
    cb.set_label(label, fontsize=8)
    cb.ax.tick_params(labelsize=7)
    return fig


def row_boxplot_figure(
    panels: Sequence[tuple[str, pd.DataFrame]], *, value: str, ylabel: str, panel_width_in: float = 3.4
) -> Any:
    """Small multiples: per panel, one box per board row over every face × acquisition of that row."""
    plt = _plt()
    fig, axes = plt.subplots(
        1, len(panels), figsize=(panel_width_in * len(panels), 2.6), sharey=True, squeeze=False, constrained_layout=True
    )
    for ax, (title, df) in zip(axes.flat, panels):
        rows = df["face"].map(lambda f: (face_row_col(f) or (-1, -1))[0])
        order = sorted(set(rows) - {-1})
        data = [df.loc[rows == r, value].dropna().to_numpy(float) for r in order]
        ax.boxplot(data, widths=0.6, medianprops={"color": ORANGE}, flierprops={"markersize": 2})
        ax.set_xticks(range(1, len(order) + 1), [f"r{r}" for r in order], fontsize=7)
        ax.set_title(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        ax.tick_params(labelsize=7)
    axes.flat[0].set_ylabel(ylabel, fontsize=8)
    return fig


def _forest_panel(ax: Any, t: pd.DataFrame, title: str, alpha: float, labels: bool) -> None:
    t = t.reset_index(drop=True)
    y = np.arange(len(t))[::-1]
    sig = t["significant"].astype(bool).to_numpy()
    d = t["diff_mm"].to_numpy(float)
    lo, hi = t["ci_low_mm"].to_numpy(float), t["ci_high_mm"].to_numpy(float)
    for mask, colour, lab in ((~sig, BLUE, "not significant"), (sig, ORANGE, f"Holm p < {alpha:g}")):
        if mask.any():
            ax.hlines(y[mask], lo[mask], hi[mask], color=colour, lw=1)
            ax.plot(d[mask], y[mask], "o", ms=2.0, color=colour, label=lab)
    ax.axvline(0.0, color="#555", lw=0.7)
    # the face names on the first panel of a row only; the others get no y ticks at all (their
    # ticks have no length and no label, and 45 empty ticks a panel were half the figure's time)
    ax.set_yticks(y, t["item"].astype(str).tolist(), fontsize=4.5) if labels else ax.set_yticks([])
    ax.set_ylim(-1, len(t))
    ax.tick_params(axis="x", labelsize=6)
    ax.tick_params(axis="y", length=0)
    ax.set_title(title, fontsize=6.5)
    ax.grid(axis="x", alpha=0.3)


def forest_figure(pairs: Sequence[tuple[str, pd.DataFrame]], *, alpha: float = 0.05, ncols: int = 5) -> Any:
    """Forest plots as small multiples: per pair, one line per face (same order in every panel),
    the difference with its CI; Holm-significant in orange, the others in blue.

    ``pairs``: (title, table) with ``item, diff_mm, ci_low_mm, ci_high_mm, significant`` rows.
    """
    plt = _plt()
    ncols = max(1, min(ncols, len(pairs)))
    nrows = int(np.ceil(len(pairs) / ncols))
    n_items = max(len(t) for _, t in pairs)
    width_in, height_in = 2.2 * ncols, (0.5 + 0.065 * n_items) * nrows + 0.3
    fig, axes = plt.subplots(nrows, ncols, figsize=(width_in, height_in), squeeze=False)
    # left: the longest face name at 4.5 pt (a glyph is at most ~0.65 em wide); between rows: the
    # x tick labels (6 pt) and the next title (6.5 pt), each with its pad
    longest = max((len(str(x)) for _, t in pairs for x in t["item"]), default=1)
    _fixed_layout(fig, nrows, ncols, (0.12 + 0.65 * longest * 4.5 / 72, 0.08, 0.22, 0.5), (0.18, 0.42))
    for k, ax in enumerate(axes.flat):
        if k >= len(pairs):
            ax.axis("off")
            continue
        _forest_panel(ax, pairs[k][1], pairs[k][0], alpha, labels=k % ncols == 0)
    handles = {h.get_label(): h for ax in axes.flat for h in ax.get_lines() if not h.get_label().startswith("_")}
    fig.legend(list(handles.values()), list(handles), loc="lower right", fontsize=6, frameon=False)
    fig.supxlabel("difference B − A [mm]", fontsize=7, y=0.12 / height_in, va="bottom")
    return fig


def acceptance_figure(
    summary: pd.DataFrame, *, uncertainty_mm: pd.Series | None = None, uncertainty_figures: Sequence[str] = ()
) -> Any:
    """Worst value per acceptance figure and group as bars, the MPE as a line per figure.

    ``summary``: ``group, figure, worst_mm, mpe_mm`` rows (:attr:`metrology.AcceptanceResult.summary`).
    ``uncertainty_mm``: optional U per group, drawn as error bars on the figures named in
    ``uncertainty_figures`` (those it is the uncertainty of; every figure when empty).
    """
    plt = _plt()
    figs = list(dict.fromkeys(summary["figure"]))
    groups = list(dict.fromkeys(summary["group"]))
    fig, ax = plt.subplots(figsize=(7.5, 3.0), constrained_layout=True)
    w = 0.8 / max(len(groups), 1)
    x = np.arange(len(figs))
    colours = plt.get_cmap("cividis")(np.linspace(0.1, 0.9, max(len(groups), 1)))
    for k, g in enumerate(groups):
        sub = summary[summary["group"] == g].set_index("figure").reindex(figs)
        err = None
        if uncertainty_mm is not None and g in uncertainty_mm.index:
            on = np.array([not uncertainty_figures or f in uncertainty_figures for f in figs])
            err = np.where(on, float(uncertainty_mm[g]), 0.0)
        ax.bar(x + k * w - 0.4 + w / 2, sub["worst_mm"].fillna(0.0), w, yerr=err, color=colours[k], label=g)
    mpe = summary.groupby("figure", sort=False)["mpe_mm"].first().reindex(figs).to_numpy(float)
    for xi, m in zip(x, mpe):
        if np.isfinite(m):
            ax.hlines(
                m, xi - 0.45, xi + 0.45, color=ORANGE, lw=2, label="MPE" if xi == x[np.isfinite(mpe)][0] else None
            )
    ax.set_xticks(x, [f.replace("_", " ") for f in figs], fontsize=7)
    ax.set_ylabel("worst |value| [mm]", fontsize=8)
    ax.tick_params(axis="y", labelsize=7)
    ax.legend(fontsize=5.5, ncol=2, loc="upper left")
    ax.grid(axis="y", alpha=0.3)
    return fig


def nice_step(x: float) -> float:
    """The largest 1, 2 or 5 × 10^k not above ``x`` (a round reference length for a scale bar); 1 for x <= 0.

    Parameters
    ----------
    x : float
        The length to round down.
    """
    if not (np.isfinite(x) and x > 0):
        return 1.0
    k = np.floor(np.log10(x))
    return float(max(m for m in (1.0, 2.0, 5.0) if m * 10**k <= x * (1 + 1e-12)) * 10**k)


def calibration_residual_figure(residuals: pd.DataFrame) -> Any:
    """Calibration residuals per working distance: the vectors over the sensor, and the RMS per pose.

    ``residuals``: one row per dot with ``distance_mm, pose, x_px, y_px, dx_mm, dy_mm, dz_mm,
    residual_mm`` (:func:`reports.workflows.demo.calibration_residuals_table`). Per distance, one
    panel draws each dot's lateral residual (dx, dy) as an arrow at the pixel where the dot was
    seen (one scale for all panels, the reference arrow labelled in mm), coloured by dz on a
    symmetric diverging scale; the last panel gives the 3-D RMS residual of each pose (mm).

    Parameters
    ----------
    residuals : DataFrame
        The columns above.
    """
    plt = _plt()
    from matplotlib.colors import Normalize

    groups = [(float(d), g) for d, g in residuals.groupby("distance_mm", sort=True)]
    lateral = np.hypot(residuals["dx_mm"].to_numpy(float), residuals["dy_mm"].to_numpy(float))
    ref_mm = nice_step(float(np.nanpercentile(lateral, 90))) if len(lateral) else 1.0
    x_all, y_all = residuals["x_px"].to_numpy(float), residuals["y_px"].to_numpy(float)
    span_px = float(np.ptp(x_all)) or 1.0
    pad = 0.04 * max(span_px, float(np.ptp(y_all)))
    xlim, ylim = (x_all.min() - pad, x_all.max() + pad), (y_all.max() + pad, y_all.min() - pad)
    scale = ref_mm / (0.06 * span_px)  # the reference residual is drawn 6 % of the field wide
    top = float(np.nanmax(np.abs(residuals["dz_mm"].to_numpy(float)))) or 1.0
    norm, cmap = Normalize(-top, top), plt.get_cmap("RdBu_r")
    fig, axes = plt.subplots(
        1, len(groups) + 1, figsize=(3.3 * len(groups) + 2.8, 2.9), squeeze=False, constrained_layout=True
    )
    for ax, (d, g) in zip(axes.flat, groups):
        q = ax.quiver(
            g["x_px"], g["y_px"], g["dx_mm"], -g["dy_mm"], g["dz_mm"],  # -dy: image rows grow downwards
            cmap=cmap, norm=norm, angles="xy", scale_units="xy", scale=scale, width=0.006,
        )  # fmt: skip
        ax.quiverkey(q, 0.80, 1.05, ref_mm, f"{ref_mm:g} mm", labelpos="E", fontproperties={"size": 7})
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)  # the same window in every panel: one arrow scale means the same everywhere
        ax.set_aspect("equal")
        ax.set_title(f"{d:g} mm ({len(g)} dots)", fontsize=8, loc="left")
        ax.set_xlabel("x [px]", fontsize=7)
        ax.set_ylabel("y [px]", fontsize=7)
        ax.tick_params(labelsize=6)
    cb = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes.flat[: len(groups)], shrink=0.8, pad=0.01)
    cb.set_label("dz [mm]", fontsize=7)
    cb.ax.tick_params(labelsize=6)
    ax = axes.flat[-1]
    width = 0.8 / max(len(groups), 1)
    colours = plt.get_cmap("cividis")(np.linspace(0.15, 0.85, max(len(groups), 1)))
    for k, (d, g) in enumerate(groups):
        rms = g.groupby("pose", sort=True)["residual_mm"].apply(lambda r: float(np.sqrt(np.mean(np.square(r)))))
        x = np.arange(len(rms))
        ax.bar(x + (k - (len(groups) - 1) / 2) * width, rms.to_numpy(float), width, color=colours[k], label=f"{d:g} mm")
    ax.set_xlabel("pose", fontsize=7)
    ax.set_ylabel("RMS 3-D residual [mm]", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.legend(fontsize=6, frameon=False)
    ax.grid(axis="y", alpha=0.3)
    ax.set_title("per pose", fontsize=8, loc="left")
    return fig
