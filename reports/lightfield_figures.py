"""Figures of the standard-plenoptic experiment (seed 000 Fig. 7(r)/8(r)): sharpness against the refocusing slice.

Plotting only; the data come from :func:`plenoptic.lightfield.experiment.focus_experiment` (or the
``refocus-stack`` sharpness table). matplotlib is imported inside the functions (Agg backend).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

__all__ = ["FigureBytes", "sharpness_curves_figure", "raw_views_figure"]


@dataclass(frozen=True)
class FigureBytes:
    """A rendered chart: file stem, title, caption, PNG and SVG bytes."""

    name: str
    title: str
    caption: str
    png: bytes
    svg: bytes


def _label(a: float, denominator: int) -> str:
    f = Fraction(a).limit_denominator(1000)
    if denominator > 1 and (f * denominator).denominator == 1:
        return f"{int(f * denominator)}/{denominator}"
    return str(f)


def sharpness_curves_figure(
    curves: Any,
    table: Any | None = None,
    *,
    denominator: int = 1,
    distances_mm: dict[float, float] | None = None,
    title: str = "Sharpness against refocusing slice",
    name: str = "sharpness_vs_a",
) -> FigureBytes:
    """Normalised sharpness S(a) per object, with each object's placed slice as a vertical bar.

    Parameters
    ----------
    curves : pandas.DataFrame
        Columns ``object, a, normalised`` (and ``distance_mm``), as ``FocusExperiment.curves``.
    table : pandas.DataFrame, optional
        Columns ``object, a_placed, distance_mm``: a dashed line of the object's colour at the slice it
        was placed for, labelled with the model distance (seed 000 Fig. 7(r)/8(r)'s bars).
    denominator : int, default 1
        Tick labels as ``k/denominator`` (the micro-image upsampling factor).
    distances_mm : dict, optional
        ``a → d_a`` (mm, ``inf`` allowed): each tick also shows the slice's predicted distance.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 4.2))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    objects = list(dict.fromkeys(curves["object"]))
    for k, ob in enumerate(objects):
        sub = curves[curves["object"] == ob]
        col = colours[k % len(colours)]
        ax.plot(sub["a"], sub["normalised"], "-o", ms=3, color=col, label=ob)
        if table is not None:
            row = table[table["object"] == ob]
            if len(row):
                a0, d0 = float(row["a_placed"].iloc[0]), float(row["distance_mm"].iloc[0])
                ax.axvline(a0, color=col, ls="--", lw=1)
                ax.text(a0, 0.02, f" {d0 / 10:.0f} cm", color=col, rotation=90, ha="right", va="bottom", fontsize=7)
    a_vals = np.unique(curves["a"].to_numpy())
    step = max(1, len(a_vals) // 9)
    ax.set_xticks(a_vals[::step])
    labels = [_label(v, denominator) for v in a_vals[::step]]
    if distances_mm:

        def cm(v: float) -> str:
            d = distances_mm.get(v, float("nan"))
            return "∞" if np.isinf(d) else ("" if np.isnan(d) else f"{d / 10:.0f} cm")

        labels = [f"{lab}\n{cm(v)}" for lab, v in zip(labels, a_vals[::step])]
    ax.set_xticklabels(labels)
    ax.set_xlabel("refocusing slice a")
    ax.set_ylabel("normalised sharpness S")
    ax.set_ylim(0, 1.15)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="lower right", ncol=2)
    png, svg = io.BytesIO(), io.BytesIO()
    fig.savefig(png, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    with plt.rc_context({"svg.fonttype": "none", "svg.hashsalt": "plenometry"}):  # text stays text; ids fixed
        fig.savefig(svg, format="svg", bbox_inches="tight", metadata={"Date": None})
    plt.close(fig)
    caption = "Each curve peaks where its object is sharpest; dashed bars mark the slice each object was placed for."
    return FigureBytes(name, title, caption, png.getvalue(), svg.getvalue())


def write_focus_experiment(result: Any, out_dir: Any, *, denominator: int = 1, stem: str = "focus") -> list[Any]:
    """Write a :class:`~plenoptic.lightfield.experiment.FocusExperiment`: table and curves as CSV, the figure as PNG and SVG.

    Files ``<stem>_table.csv``, ``<stem>_curves.csv``, ``<stem>_sharpness.png`` / ``.svg`` in
    ``out_dir`` (created), written atomically. Returns their paths.
    """
    from pathlib import Path

    from _plenometry import atomic_write_bytes

    out = Path(out_dir)
    fig = sharpness_curves_figure(
        result.curves,
        result.table,
        denominator=denominator,
        title=f"{result.camera_name}: sharpness against refocusing slice (upsampling {result.upsample})",
        name=f"{stem}_sharpness",
    )
    files = {
        out / f"{stem}_table.csv": result.table.to_csv(index=False).encode(),
        out / f"{stem}_curves.csv": result.curves.to_csv(index=False).encode(),
        out / f"{stem}_sharpness.png": fig.png,
        out / f"{stem}_sharpness.svg": fig.svg,
    }
    for path, data in files.items():
        atomic_write_bytes(path, data)
    return list(files)


def refocused_image_png(image: Any, roi_boxes: Any = (), *, scale: int = 1, title: str = "") -> bytes:
    """A refocused photograph as a grey PNG with the RoIs outlined (micro-lens units × ``scale``)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    img = np.asarray(image, dtype=np.float64)
    h, w = img.shape
    fig, ax = plt.subplots(figsize=(min(10.0, 2.0 + 8.0 * w / max(w, h)), min(6.0, 1.0 + 5.0 * h / max(w, h))))
    ax.imshow(img, cmap="gray", interpolation="nearest")
    for k, (x0, y0, x1, y1) in enumerate(roi_boxes):
        ax.add_patch(
            Rectangle(
                (x0 * scale - 0.5, y0 * scale - 0.5), (x1 - x0) * scale, (y1 - y0) * scale, fill=False, ec=f"C{k % 10}"
            )
        )
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def raw_views_figure(
    raw: Any, virtual_depth: Any, total_focus: Any, crop_px: Any, *, step_px: int = 1, name: str = "raw_views"
) -> FigureBytes:
    """A focused plenoptic camera's three views: a raw crop (its micro images), the virtual-depth map, total focus.

    Parameters
    ----------
    raw : ndarray (H, W)
        The raw image (any dtype; shown normalised).
    virtual_depth : ndarray (h, w)
        The per-pixel virtual-depth map on the sensor grid at ``step_px`` (NaN = none, shown white).
    total_focus : ndarray (h, w)
        The total-focus image on the same grid.
    crop_px : (x0, y0, width, height)
        The raw crop shown (sensor pixels), outlined on the two maps.
    step_px : int, default 1
        Grid step of the maps (px).
    name : str, default "raw_views"
        File stem of the figure.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    x0, y0, cw, ch = (int(v) for v in crop_px)
    crop = np.asarray(raw, dtype=np.float64)[y0 : y0 + ch, x0 : x0 + cw]
    vmap = np.asarray(virtual_depth, dtype=np.float64)
    tf = np.asarray(total_focus, dtype=np.float64)
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 4.2))
    axes[0].imshow(crop, cmap="gray", interpolation="nearest")
    axes[0].set_title(f"raw crop {cw} x {ch} px at ({x0}, {y0})", fontsize=9)
    fin = vmap[np.isfinite(vmap)]
    lo, hi = np.percentile(fin, [1, 99]) if fin.size else (2.0, 3.0)
    im = axes[1].imshow(np.ma.masked_invalid(vmap), cmap="viridis", vmin=lo, vmax=hi, interpolation="nearest")
    fig.colorbar(im, ax=axes[1], fraction=0.046, label="virtual depth v")
    axes[1].set_title("virtual-depth map (white: no depth)", fontsize=9)
    axes[2].imshow(np.nan_to_num(tf, nan=0.0), cmap="gray", interpolation="nearest")
    axes[2].set_title("total-focus image", fontsize=9)
    for ax in axes[1:]:
        ax.add_patch(
            Rectangle((x0 / step_px - 0.5, y0 / step_px - 0.5), cw / step_px, ch / step_px, fill=False, ec="r")
        )
    for ax in axes:
        ax.set_axis_off()
    fig.tight_layout()
    out = {}
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=90, metadata={"Software": None} if ext == "png" else {"Date": None})
        out[ext] = buf.getvalue()
    plt.close(fig)
    caption = (
        "What the camera recorded and estimated (raw fidelity): the micro images of a raw crop, the virtual "
        "depth estimated from them (seed 001 §2.2) and the total-focus image; the red box is the crop."
    )
    return FigureBytes(name, "Raw micro images, virtual depth, total focus", caption, out["png"], out["svg"])


def focus_experiment_html(sections: Any) -> str:
    """A self-contained HTML page: per setting, the S(a) figure, a refocused photograph and the table.

    ``sections``: sequence of dicts with ``title``, ``figure_png``, ``image_png`` (bytes or None),
    ``table`` (DataFrame) and ``notes`` (str).
    """
    import base64
    import html

    def img(data: bytes | None, alt: str) -> str:
        if not data:
            return ""
        return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{base64.b64encode(data).decode("ascii")}">'

    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>Refocusing distance, checked on images</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;font-size:12px}"
        "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}img{max-width:100%}</style></head><body>",
        "<h1>Seed 000 §4.2 in software: objects at the predicted d<sub>a</sub> are sharpest at slice a</h1>",
        "<p>Textured planes placed at the ray model's refocusing distances (and between two slices) are imaged by a "
        "standard plenoptic camera, refocused with eq. 14–15 and scored with eq. 38–41 in a region of interest. "
        "<code>a_error</code> is the slice of maximum sharpness minus the slice an object was placed for; "
        "<code>a_half_lo … a_half_hi</code> is the half-maximum width of its sharpness peak and "
        "<code>a_dof_lo … a_dof_hi</code> the range of slices whose predicted DoF holds its distance.</p>",
    ]
    for sec in sections:
        table = sec["table"].drop(columns=[c for c in ("a_placed",) if c in sec["table"].columns])
        parts += [
            f"<h2>{html.escape(sec['title'])}</h2>",
            f"<p>{html.escape(sec.get('notes', ''))}</p>",
            img(sec["figure_png"], "sharpness against a"),
            img(sec.get("image_png"), "refocused photograph"),
            table.to_html(index=False, float_format=lambda v: f"{v:.4g}", border=0),
        ]
    parts.append("</body></html>")
    return "\n".join(parts)
