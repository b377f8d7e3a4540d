"""What a report is made of: slots in reading order, and the typed content that goes into them.

A report is rebuilt from a run's files: a *builder* (``Callable[[RunTables], list[ReportContent]]``,
registered in :data:`reports.sections.BUILDERS`) reads the run's tables and returns content for
named slots; the report lays the content out (folds long tables, limits their width, puts units
in the headers) and leaves out a slot nothing was given for. Nobody but the templates writes HTML.

Leaf module: imports no other module of ``reports``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

__all__ = [
    "SLOTS",
    "SLOT_TITLES",
    "ContentError",
    "ReportTable",
    "ReportFigure",
    "ReportContent",
    "RunTables",
    "Builder",
    "load_run",
]

#: The report's sections in the order a reader asks for them.
SLOTS: tuple[str, ...] = (
    "first_screen",
    "accuracy",
    "repeatability",
    "distance",
    "uncertainty",
    "comparisons",
    "acceptance",
    "calibration",
    "optics",
    "deviation",
    "provenance",
)

#: The heading of each slot on the page (the first screen has none).
SLOT_TITLES: dict[str, str] = {
    "first_screen": "",
    "accuracy": "Accuracy per face",
    "repeatability": "Repeatability",
    "distance": "Dependence on distance",
    "uncertainty": "Uncertainty budget",
    "comparisons": "Comparisons",
    "acceptance": "Acceptance figures",
    "calibration": "Calibration quality",
    "optics": "Optics predictions for the camera used",
    "deviation": "Deviation map",
    "provenance": "Provenance",
}

_WIDTHS = ("full", "half")


class ContentError(ValueError):
    """Invalid report content; the message names the field."""


@dataclass(frozen=True)
class ReportTable:
    """A table handed to the report (it formats, folds and links it).

    Parameters
    ----------
    data : DataFrame
        Unit-suffixed columns (``*_mm``, ``*_px``, ``*_rad``, ``*_deg``, ``*_s``).
    title, caption : str
        Plain text (escaped).
    columns : sequence of str, optional
        Columns shown, in order (default: all; keep it to about nine at 1280 px).
    labels : mapping, optional
        Header text per column (default: from the name, ``mean_abs_error_mm`` -> ``mean abs
        error [mm]``).
    digits : int or mapping, optional
        Decimals (default: 3; p-values get 2 significant digits).
    transpose : bool
        Show one row per column (for a few wide rows).
    csv : str
        The full data beside the report (e.g. ``"tables/per_face.csv"``), linked under the table.
    fold : bool, optional
        Fold in ``<details>``; default: when longer than 15 rows.
    """

    data: pd.DataFrame
    title: str = ""
    caption: str = ""
    columns: Sequence[str] | None = None
    labels: Mapping[str, str] = field(default_factory=dict)
    digits: int | Mapping[str, int] | None = None
    transpose: bool = False
    csv: str = ""
    fold: bool | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.data, pd.DataFrame):
            raise ContentError(f"ReportTable.data: expected a pandas DataFrame, got {type(self.data).__name__}")
        missing = [c for c in (self.columns or ()) if c not in self.data.columns]
        if missing:
            raise ContentError(f"ReportTable.columns: {missing} not in the data's columns {list(self.data.columns)}")


@dataclass(frozen=True)
class ReportFigure:
    """A figure handed to the report.

    Parameters
    ----------
    source : path, bytes, callable or rendered figure
        A PNG/SVG file (relative paths are relative to the run directory), PNG bytes, a
        function returning a matplotlib ``Figure`` (drawn at build time, saved as
        ``figures/<name>.png`` and ``.svg``, then closed), or a rendered figure with ``png`` and
        ``svg`` bytes (:class:`reports.figures.Figure`; saved under ``name`` too).
    title, caption : str
        Plain text (escaped).
    name : str
        File stem under ``figures/``; required for a callable.
    width : {"full", "half"}
        Two consecutive half-width figures sit side by side.
    """

    source: str | os.PathLike | bytes | Callable[[], Any] | Any
    title: str
    caption: str = ""
    name: str = ""
    width: str = "full"

    def __post_init__(self) -> None:
        if self.width not in _WIDTHS:
            raise ContentError(f"ReportFigure.width: expected one of {_WIDTHS}, got {self.width!r}")
        if callable(self.source) and not self.name:
            raise ContentError("ReportFigure.name: a drawing function needs a file name, got ''")
        rendered = hasattr(self.source, "png") and hasattr(self.source, "svg")
        if rendered and not self.name:
            raise ContentError("ReportFigure.name: a rendered figure needs a file name, got ''")
        if not (rendered or callable(self.source) or isinstance(self.source, (str, os.PathLike, bytes))):
            raise ContentError(
                f"ReportFigure.source: expected a path, PNG bytes or a function, got {type(self.source).__name__}"
            )


@dataclass(frozen=True)
class ReportContent:
    """One block of content for a slot: a sub-heading, text, a one-sentence finding, tables, figures.

    ``text`` is plain text (a blank line starts a paragraph), ``finding`` one highlighted sentence,
    ``details`` plain text shown preformatted and folded (e.g. JSON); all escaped.

    ``order`` sorts blocks within a slot (ascending; the suite's own blocks use 0–50).
    """

    slot: str
    title: str = ""
    text: str = ""
    finding: str = ""
    details: str = ""
    tables: Sequence[ReportTable] = ()
    figures: Sequence[ReportFigure] = ()
    order: int = 100

    def __post_init__(self) -> None:
        if self.slot not in SLOTS:
            raise ContentError(f"ReportContent.slot: expected one of {SLOTS}, got {self.slot!r}")


@dataclass(frozen=True)
class RunTables:
    """A run as written on disk: what every builder reads.

    Attributes
    ----------
    root : Path
        The run directory (``report.html`` goes here).
    faces, summary : DataFrame
        ``faces`` and ``summary`` tables.
    tables : mapping of str to DataFrame
        ``tables/<name>`` by name.
    manifest : mapping
        ``manifest.json`` (``parameters``, ``seeds``, ``inputs``, versions).
    mpe_mm : float or mapping, optional
        Maximum permissible error(s) for the verdict (None: no verdict).
    mpe_note : str
        How the MPE is labelled beside the verdict (e.g. the demo's "an example tolerance").
    derived : dict
        Results computed from the tables that several builders use, by name, computed once
        (e.g. the acceptance figures: the first screen's verdict and the acceptance section).
    """

    root: Path
    faces: pd.DataFrame
    summary: pd.DataFrame
    tables: Mapping[str, pd.DataFrame] = field(default_factory=dict)
    manifest: Mapping[str, Any] = field(default_factory=dict)
    mpe_mm: float | Mapping[str, float] | None = None
    mpe_note: str = ""
    derived: dict = field(default_factory=dict, compare=False, repr=False)

    def table(self, name: str) -> pd.DataFrame | None:
        """``tables/<name>`` or None when the run has no such table."""
        return self.tables.get(name)

    def figure_path(self, name: str) -> Path | None:
        """``figures/<name>.png`` when it exists."""
        p = Path(self.root) / "figures" / f"{name}.png"
        return p if p.is_file() else None

    @property
    def parameters(self) -> dict:
        return dict(self.manifest.get("parameters") or {})


Builder = Callable[[RunTables], Sequence[ReportContent]]


def _read_frame(stem: Path) -> pd.DataFrame | None:
    pq, csv = stem.with_suffix(".parquet"), stem.with_suffix(".csv")
    if pq.is_file():
        return pd.read_parquet(pq)
    if csv.is_file():
        return pd.read_csv(csv, float_precision="round_trip")
    return None


def load_run(run_dir: str | os.PathLike, *, mpe_mm: float | Mapping[str, float] | None = None) -> RunTables:
    """Read a run directory (``faces``, ``summary``, ``tables/*``, ``manifest.json``).

    Parameters
    ----------
    run_dir : path
        Written by ``plenometry demo`` / ``assess`` (Parquet is read where present: exact floats).
    mpe_mm : float or mapping, optional
        Maximum permissible error(s) for the verdict; default: the one the run was reported with
        (``manifest.json`` ``report.mpe_mm``, with its label ``report.mpe_note``).

    Returns
    -------
    RunTables

    Raises
    ------
    ContentError
        ``run_dir`` is not a directory or holds no faces table.
    """
    root = Path(run_dir)
    if not root.is_dir():
        raise ContentError(f"run_dir: expected a run directory, got {str(root)!r} (not a directory)")
    faces = _read_frame(root / "faces")
    if faces is None:
        raise ContentError(f"run_dir: {str(root)!r} holds no faces.parquet or faces.csv (not a plenometry run)")
    if "alias" in faces:
        faces["alias"] = faces["alias"].fillna("").astype(str)
    summary = _read_frame(root / "summary")
    tables: dict[str, pd.DataFrame] = {}
    tdir = root / "tables"
    if tdir.is_dir():
        for stem in sorted({p.with_suffix("") for p in tdir.iterdir() if p.suffix in (".csv", ".parquet")}):
            df = _read_frame(stem)
            if df is not None:
                tables[stem.name] = df
    manifest: dict = {}
    if (root / "manifest.json").is_file():
        manifest = json.loads((root / "manifest.json").read_text())
    note = ""
    if mpe_mm is None:  # the run's own MPE (and its label); one given here replaces both
        report = manifest.get("report") or {}
        mpe_mm, note = report.get("mpe_mm"), str(report.get("mpe_note") or "")
    return RunTables(
        root=root,
        faces=faces,
        summary=summary if summary is not None else pd.DataFrame(),
        tables=tables,
        manifest=manifest,
        mpe_mm=mpe_mm,
        mpe_note=note,
    )
