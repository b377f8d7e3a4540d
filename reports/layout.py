"""Content -> template views: formatted, width-limited, folded tables; embedded figures; slots in order.

:func:`table_view` turns a :class:`~reports.content.ReportTable` into header labels with units
and rounded cells; :func:`figure_view` resolves a :class:`~reports.content.ReportFigure` (file,
bytes or drawing function) into an embeddable image, writing drawn figures as PNG + SVG;
:func:`slot_views` groups content by slot in :data:`~reports.content.SLOTS` order, leaving empty
slots out.
"""

from __future__ import annotations

import base64
import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from reports.content import SLOT_TITLES, SLOTS, ContentError, ReportContent, ReportFigure, ReportTable

__all__ = ["FOLD_ROWS", "header_label", "format_cell", "table_view", "figure_view", "slot_views"]

#: Tables longer than this are folded in ``<details>``.
FOLD_ROWS = 15

_UNITS = {
    "_mm": "mm",
    "_px": "px",
    "_rad": "rad",
    "_deg": "°",
    "_s": "s",
    "_um": "µm",
    "_pct": "%",
}
_P_VALUE = re.compile(r"(^p$|_p$|^p_|_p_|_holm$|p_value)")


def header_label(column: str) -> str:
    """``mean_abs_error_mm`` -> ``mean abs error [mm]`` (unit from the suffix, underscores to spaces)."""
    for suffix, unit in _UNITS.items():
        if column.endswith(suffix) and len(column) > len(suffix):
            return f"{column[: -len(suffix)].replace('_', ' ')} [{unit}]"
    return column.replace("_", " ")


def format_cell(column: str, value: Any, digits: int | None = None) -> str:
    """A cell as text: ints as ints, p-values to 2 significant digits, floats to ``digits`` decimals."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if math.isnan(x):
            return "–"
        if _P_VALUE.search(column):
            return f"{x:.2g}"
        if (
            digits is None
            and x.is_integer()
            and abs(x) < 1e6
            and (column == "distance_mm" or not column.endswith(tuple(_UNITS)))
        ):
            return str(int(x))
        d = 3 if digits is None else int(digits)
        if abs(x) >= 1e5:
            return f"{x:.4g}"
        return f"{x:.{d}f}"
    return str(value)


def _digits(table: ReportTable, column: str) -> int | None:
    if isinstance(table.digits, int):
        return table.digits
    if table.digits:
        return table.digits.get(column)
    return None


def table_view(table: ReportTable) -> dict:
    """The template's view of a table: ``title, caption, columns, rows, csv, fold, n_rows``."""
    df = table.data
    cols = list(table.columns) if table.columns else [str(c) for c in df.columns]
    labels = [table.labels.get(c, header_label(c)) for c in cols]
    rows = [
        [format_cell(c, v, _digits(table, c)) for c, v in zip(cols, rec)]
        for rec in df[cols].itertuples(index=False, name=None)
    ]
    if table.transpose:
        first = [header_label(cols[0])] if cols else []
        labels, rows = (
            [labels[0], *[r[0] for r in rows]] if rows else first,
            [[lab, *[r[i] for r in rows]] for i, lab in enumerate(labels) if i > 0],
        )
    numeric = [pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c]) for c in cols]
    if table.transpose:
        numeric = [False] + [all(numeric[1:])] * (len(labels) - 1) if labels else []
    fold = table.fold if table.fold is not None else len(rows) > FOLD_ROWS
    return {
        "title": table.title,
        "caption": table.caption,
        "columns": labels,
        "rows": rows,
        "csv": table.csv,
        "fold": bool(fold),
        "text_columns": [i for i, n in enumerate(numeric) if not n],
        "n_rows": len(rows),
    }


def _png_size(png: bytes) -> tuple[int, int]:
    if png[:8] == b"\x89PNG\r\n\x1a\n":
        return int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    return 0, 0


def _draw(
    fig_fn: Callable[[], Any], name: str, out_dir: Path | None, write: Callable | None, drawn: tuple | None = None
) -> bytes:
    """Draw a figure (or take its ``drawn`` (PNG, SVG) bytes); save it as PNG (+ SVG under ``figures/``)."""
    from reports.drawing import render_figure

    png, svg = drawn if drawn is not None else render_figure(fig_fn)
    if out_dir is not None and write is not None:
        write(out_dir / "figures" / f"{name}.png", png)
        write(out_dir / "figures" / f"{name}.svg", svg)
    return png


def figure_view(figure: ReportFigure, root: Path, write: Callable | None = None, drawn: tuple | None = None) -> dict:
    """``{title, caption, src, width, file}``: the image as a data URI (drawn when a callable,
    unless ``drawn`` holds its (PNG, SVG) bytes already)."""
    src = figure.source
    mime, data, file = "image/png", b"", ""
    if hasattr(src, "png") and hasattr(src, "svg"):
        data = src.png
        if write is not None:
            write(root / "figures" / f"{figure.name}.png", src.png)
            write(root / "figures" / f"{figure.name}.svg", src.svg)
        file = f"figures/{figure.name}.png"
    elif callable(src):
        data = _draw(src, figure.name, root, write, drawn)
        file = f"figures/{figure.name}.png"
    elif isinstance(src, bytes):
        data = src
    else:
        p = Path(src)
        p = p if p.is_absolute() else Path(root) / p
        if not p.is_file():
            raise ContentError(f"ReportFigure.source: {str(p)!r} does not exist")
        data = p.read_bytes()
        mime = "image/svg+xml" if p.suffix.lower() == ".svg" else "image/png"
        file = str(p.relative_to(root)) if p.is_relative_to(root) else p.name
    return {
        "title": figure.title,
        "caption": figure.caption,
        "src": f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}",
        "width": figure.width,
        "file": file,
        "pixels": _png_size(data),
    }


def draw_figures(figures: Sequence[ReportFigure]) -> dict[int, tuple[bytes, bytes]]:
    """Every figure given as a drawing function, drawn at once (in parallel: :func:`reports.drawing.draw_all`).

    Returns (PNG, SVG) bytes by ``id`` of the figure, for :func:`figure_view` and :func:`slot_views`.
    """
    from reports.drawing import draw_all

    pending = [f for f in figures if callable(f.source) and not hasattr(f.source, "png")]
    return dict(zip(map(id, pending), draw_all([f.source for f in pending])))


def slot_views(
    content: Sequence[ReportContent],
    root: Path,
    write: Callable | None = None,
    drawn: dict[int, tuple[bytes, bytes]] | None = None,
) -> list[dict]:
    """Non-empty slots in page order: ``{slot, title, blocks}``; each block with its views.

    ``drawn``: the figures drawn already (:func:`draw_figures`); the others are drawn here, at once.
    """
    by_slot: dict[str, list[ReportContent]] = {s: [] for s in SLOTS}
    for c in content:
        by_slot[c.slot].append(c)
    drawn = dict(drawn or {})
    drawn.update(draw_figures([f for c in content for f in c.figures if id(f) not in drawn]))
    out = []
    for slot in SLOTS:
        blocks = sorted(by_slot[slot], key=lambda c: c.order)
        if not blocks:
            continue
        out.append(
            {
                "slot": slot,
                "title": SLOT_TITLES[slot],
                "blocks": [
                    {
                        "title": b.title,
                        "paragraphs": [p.strip() for p in b.text.split("\n\n") if p.strip()],
                        "finding": b.finding,
                        "details": b.details,
                        "tables": [table_view(t) for t in b.tables],
                        "figures": [figure_view(f, root, write, drawn.get(id(f))) for f in b.figures],
                    }
                    for b in blocks
                ],
            }
        )
    return out


def frame_or_none(df: pd.DataFrame | None) -> pd.DataFrame | None:
    """``df`` when it has rows, else None (a builder's guard)."""
    return df if df is not None and len(df) else None
