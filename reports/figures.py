"""The report's charts (matplotlib, Agg; imported inside the functions).

Every function returns a :class:`Figure` record holding the PNG and SVG bytes, so the report
can embed the PNG and write both beside it. The charts automate the thesis' own (seed 001 §4):
per-face mean vs acquisition with truth lines (Fig. 4.2, 4.5, 4.9, 4.12), per-face std vs
acquisition (Fig. 4.4, 4.7, 4.11, 4.14), plus error and spread vs distance against the
theoretical σ(a_L) (eq. 2.10).
"""

from __future__ import annotations

import base64
import io
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "Figure",
    "select_faces",
    "face_means_figure",
    "face_std_figure",
    "error_vs_distance_figure",
    "deviation_map_figure",
    "depth_map_figure",
    "benchmark_figures",
    "svg_wrapping_png",
]


@dataclass(frozen=True)
class Figure:
    """A rendered chart: ``name`` (file stem), ``title``, ``caption`` and its bytes."""

    name: str
    title: str
    caption: str
    png: bytes
    svg: bytes

    @property
    def png_base64(self) -> str:
        return base64.b64encode(self.png).decode("ascii")


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _int_locator():
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(integer=True)


def _finish(fig: Any, name: str, title: str, caption: str) -> Figure:
    plt = _plt()
    png, svg = io.BytesIO(), io.BytesIO()
    # metadata pinned so identical data gives identical files
    fig.savefig(png, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    with plt.rc_context({"svg.hashsalt": "plenometry"}):  # fixed SVG ids: identical data, identical file
        fig.savefig(svg, format="svg", bbox_inches="tight", metadata={"Date": None})
    plt.close(fig)
    return Figure(name=name, title=title, caption=caption, png=png.getvalue(), svg=svg.getvalue())


def svg_wrapping_png(png: bytes, width: int, height: int) -> bytes:
    """An SVG document that embeds a raster PNG (for renders that have no vector form)."""
    b64 = base64.b64encode(png).decode("ascii")
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
        f'width="{width}" height="{height}" viewBox="0 0 {width} {height}">'
        f'<image width="{width}" height="{height}" xlink:href="data:image/png;base64,{b64}"/></svg>'
    ).encode("ascii")


def select_faces(faces: pd.DataFrame, max_faces: int = 8) -> list[str]:
    """Up to ``max_faces`` faces spread over the distinct truth heights (like the thesis' 8)."""
    if "face" not in faces or not len(faces):
        return []
    truth_col = "truth_mm" if "truth_mm" in faces else None
    per = (
        faces.groupby("face", sort=True)[truth_col].first()
        if truth_col
        else pd.Series(0.0, index=sorted(set(faces["face"])))
    )
    per = per.sort_values(kind="stable")
    # one face per distinct height first, then fill up
    chosen: list[str] = []
    for _, grp in per.groupby(per.round(6), sort=True):
        chosen.append(str(grp.index[0]))
    if len(chosen) > max_faces:
        idx = np.unique(np.round(np.linspace(0, len(chosen) - 1, max_faces)).astype(int))
        chosen = [chosen[i] for i in idx]
    for f in per.index:
        if len(chosen) >= max_faces:
            break
        if f not in chosen:
            chosen.append(str(f))
    return chosen


def _acq_order(df: pd.DataFrame) -> dict[str, int]:
    return {a: i + 1 for i, a in enumerate(pd.unique(df["acquisition"]))}


def _per_acquisition_axes(ax: Any, ylabel: str, title: str) -> None:
    """Labels, integer acquisition ticks, grid and legend of the per-face-vs-acquisition charts."""
    ax.set_xlabel("acquisition")
    ax.xaxis.set_major_locator(_int_locator())
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="best")


def face_means_figure(
    faces: pd.DataFrame,
    *,
    name: str,
    title: str,
    face_ids: Sequence[str] | None = None,
    relative: bool = False,
) -> Figure:
    """Per-face mean height vs acquisition, with the CAD truth as dashed lines.

    Parameters
    ----------
    faces : DataFrame
        Rows of one distance × method (``acquisition, face, mean_mm, truth_mm`` and, when
        ``relative``, ``relative_mm, relative_truth_mm``).
    face_ids : sequence of str, optional
        Faces to draw; default :func:`select_faces`.
    relative : bool
        Plot heights relative to the reference face (the thesis' "relative height").
    """
    plt = _plt()
    face_ids = list(face_ids) if face_ids is not None else select_faces(faces)
    col, tcol = ("relative_mm", "relative_truth_mm") if relative else ("mean_mm", "truth_mm")
    order = _acq_order(faces)
    fig, ax = plt.subplots(figsize=(8.0, 4.6))
    cmap = plt.get_cmap("tab10")
    for k, fid in enumerate(face_ids):
        sub = faces[faces["face"] == fid]
        if not len(sub):
            continue
        x = sub["acquisition"].map(order).to_numpy()
        color = cmap(k % 10)
        label = fid
        if "alias" in sub and str(sub["alias"].iloc[0]):
            label = f"{sub['alias'].iloc[0]} ({fid})"
        ax.plot(x, sub[col].to_numpy(dtype=float), "o-", ms=3, lw=1, color=color, label=label)
        t = sub[tcol].to_numpy(dtype=float)
        if np.isfinite(t).any():
            ax.axhline(float(np.nanmean(t)), color=color, ls="--", lw=0.8)
    _per_acquisition_axes(ax, ("relative height" if relative else "height above plate") + " [mm]", title)
    cap = "Per-face mean per acquisition (markers) and the CAD truth (dashed lines, same colour)."
    return _finish(fig, name, title, cap)


def face_std_figure(faces: pd.DataFrame, *, name: str, title: str, face_ids: Sequence[str] | None = None) -> Figure:
    """Per-face within-face standard deviation vs acquisition."""
    plt = _plt()
    face_ids = list(face_ids) if face_ids is not None else select_faces(faces)
    order = _acq_order(faces)
    fig, ax = plt.subplots(figsize=(8.0, 4.0))
    cmap = plt.get_cmap("tab10")
    for k, fid in enumerate(face_ids):
        sub = faces[faces["face"] == fid]
        if not len(sub):
            continue
        ax.plot(
            sub["acquisition"].map(order).to_numpy(),
            sub["std_mm"].to_numpy(dtype=float),
            "o-",
            ms=3,
            lw=1,
            color=cmap(k % 10),
            label=fid,
        )
    _per_acquisition_axes(ax, "std within face [mm]", title)
    return _finish(fig, name, title, "Standard deviation of the points of each face, per acquisition.")


def error_vs_distance_figure(
    summary: pd.DataFrame,
    sigma_curve: pd.DataFrame | None,
    *,
    name: str = "error_vs_distance",
    thesis: pd.DataFrame | None = None,
) -> Figure:
    """Measured mean |error| and within-face std vs distance, with the theoretical σ(a_L).

    Parameters
    ----------
    summary : DataFrame
        ``distance_mm, method, mean_abs_error_mm, std_mm`` rows.
    sigma_curve : DataFrame, optional
        ``distance_mm, sigma_mm`` of the depth-accuracy theory (seed 001 eq. 2.10).
    thesis : DataFrame, optional
        The thesis' numbers (``distance_mm, method, mean_abs_error_mm, std_mm``).
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.4))
    if sigma_curve is not None and len(sigma_curve):
        if "sigma_theory_mm" in sigma_curve:  # eq. 2.8/2.10 alone is the theory; the floors are fitted
            ax.plot(sigma_curve["distance_mm"], sigma_curve["sigma_theory_mm"], "k-", lw=1.5, label="theory σ(a_L)")
            ax.plot(
                sigma_curve["distance_mm"], sigma_curve["sigma_mm"], "k--", lw=1.0, label="theory + empirical floor"
            )
        else:
            ax.plot(sigma_curve["distance_mm"], sigma_curve["sigma_mm"], "k-", lw=1.5, label="σ(a_L)")
    markers = "osD^v<>"
    col = "mean_abs_relative_error_mm" if "mean_abs_relative_error_mm" in summary else "mean_abs_error_mm"
    for k, (method, sub) in enumerate(summary.groupby("method", sort=False)):
        sub = sub.sort_values("distance_mm")
        m = markers[k % len(markers)]
        ax.plot(sub["distance_mm"], sub[col], m + "-", label=f"mean |rel. error| {method}")
        ax.plot(sub["distance_mm"], sub["std_mm"], m + ":", mfc="none", label=f"std {method}")
    if thesis is not None and len(thesis):
        ax.plot(thesis["distance_mm"], thesis["mean_abs_error_mm"], "*", ms=11, color="crimson", label="thesis error")
        ax.plot(thesis["distance_mm"], thesis["std_mm"], "x", ms=9, color="crimson", label="thesis std")
    ax.set_xlabel("distance a_L [mm]")
    ax.set_ylabel("mm")
    ax.set_title("Error and spread vs distance")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return _finish(
        fig,
        name,
        "Error and spread vs distance",
        "Measured mean |error| of the heights relative to the reference face (solid; the "
        "thesis' tables are relative heights) and mean within-face std (dotted) per method, the "
        "depth-accuracy theory σ(a_L) of seed 001 eq. 2.8/2.10 alone (black), the same with the "
        "simulation's empirical noise floors in quadrature (dashed; the floors were fitted to the "
        "thesis' std, not predicted) and the thesis' numbers (red).",
    )


def deviation_map_figure(
    points_board_mm: np.ndarray, deviation_mm: np.ndarray, *, name: str, title: str, max_points: int = 60000
) -> Figure:
    """2-D fallback of the deviation map: board-frame x/y coloured by signed deviation."""
    plt = _plt()
    p = np.asarray(points_board_mm, dtype=np.float64)
    d = np.asarray(deviation_mm, dtype=np.float64)
    if len(p) > max_points:
        idx = np.random.default_rng(0).choice(len(p), max_points, replace=False)
        p, d = p[idx], d[idx]
    lim = float(np.nanpercentile(np.abs(d), 99)) if len(d) else 1.0
    fig, ax = plt.subplots(figsize=(6.0, 5.2))
    sc = ax.scatter(p[:, 0], p[:, 1], c=d, s=0.5, cmap="RdBu_r", vmin=-lim, vmax=lim)
    fig.colorbar(sc, ax=ax, label="signed deviation from CAD [mm]")
    ax.set_aspect("equal")
    ax.set_xlabel("x board [mm]")
    ax.set_ylabel("y board [mm]")
    ax.set_title(title)
    return _finish(fig, name, title, "Signed deviation of each point from the CAD surface, board frame.")


def benchmark_figures(results_dir: Any) -> list[Figure]:
    """Speed/accuracy trade-off charts from ``benchmarks/results/*.csv`` when present.

    A CSV is charted when it has a time column (``seconds``/``time_s``/``*_s``) and an error
    column (``*error*``): error vs time, one line per value of a ``method``/``knob`` column.
    """
    from pathlib import Path

    out: list[Figure] = []
    d = Path(results_dir)
    if not d.is_dir():
        return out
    plt = _plt()
    for csv in sorted(d.glob("*.csv")):
        try:
            df = pd.read_csv(csv)
        except Exception:  # noqa: BLE001 - a malformed benchmark CSV is skipped
            continue
        tcols = [c for c in df.columns if c in ("seconds", "time_s") or str(c).endswith("_s")]
        ecols = [c for c in df.columns if "error" in str(c) and pd.api.types.is_numeric_dtype(df[c])]
        tcols = [c for c in tcols if pd.api.types.is_numeric_dtype(df[c])]
        if not tcols or not ecols:
            continue
        tc, ec = tcols[0], ecols[0]
        group = next((c for c in ("method", "knob", "variant", "setting") if c in df.columns), None)
        fig, ax = plt.subplots(figsize=(6.5, 4.0))
        if group:
            for g, sub in df.groupby(group, sort=False):
                sub = sub.sort_values(tc)
                ax.plot(sub[tc], sub[ec], "o-", label=str(g))
            ax.legend(fontsize=7)
        else:
            sub = df.sort_values(tc)
            ax.plot(sub[tc], sub[ec], "o-")
        ax.set_xlabel(str(tc))
        ax.set_ylabel(str(ec))
        ax.set_xscale("log")
        ax.grid(alpha=0.3)
        ax.set_title(csv.stem)
        out.append(
            _finish(fig, f"bench_{csv.stem}", f"Speed vs accuracy: {csv.stem}", f"From {csv.name}: {ec} against {tc}.")
        )
    return out


def depth_map_figure(virtual_depth: np.ndarray, *, name: str = "depth_map", title: str = "virtual depth") -> Figure:
    """A virtual-depth map as an image (viridis; no depth in light grey).

    Parameters
    ----------
    virtual_depth : ndarray (H, W)
        NaN where the map has no depth.
    name, title : str
        File stem and title.
    """
    import matplotlib

    plt = _plt()
    v = np.asarray(virtual_depth, dtype=np.float64)
    step = max(1, int(np.ceil(max(v.shape) / 800)))  # a screen's worth of pixels is enough to look at
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    im = ax.imshow(np.ma.masked_invalid(v[::step, ::step]), cmap=cmap, extent=(0, v.shape[1], v.shape[0], 0))
    fig.colorbar(im, ax=ax, label="virtual depth v")
    ax.set_xlabel("x [px]")
    ax.set_ylabel("y [px]")
    share = float(np.isfinite(v).mean()) if v.size else 0.0
    ax.set_title(title)
    return _finish(fig, name, title, f"Virtual depth per pixel; {share:.0%} of the pixels have depth (grey: none).")
