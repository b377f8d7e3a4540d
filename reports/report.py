"""The accuracy report: summary tables, per-face tables, charts, render, optics, provenance.

:func:`summarize` and :func:`per_face_table` turn a faces table (one row per acquisition × face
× method, as :func:`metrology.batch.assess_files` returns it) into the numbers the thesis
reports (seed 001 §4): mean |height error| vs CAD, within-face standard deviation and the
repeatability between acquisitions, per distance × method. :func:`write_report` writes one
self-contained ``report.html`` (figures embedded as base64 PNG, no network access) and, beside
it, every table as CSV and Parquet and every figure as PNG and SVG, plus ``manifest.json``
(provenance: suite version, parameters, seeds, inputs with SHA-256, outputs with SHA-256).

All files are written atomically (temporary file in the same directory, then ``os.replace``);
an output path that is one of the inputs is refused.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from _plenometry import atomic_write_bytes, jsonable, sha256_file
from reports.content import Builder, ReportContent, RunTables
from reports.layout import draw_figures, figure_view, slot_views, table_view

__all__ = [
    "ReportError",
    "THESIS_RESULTS",
    "thesis_table",
    "summarize",
    "per_face_table",
    "ReportSection",
    "build_content",
    "render_report",
    "write_report",
    "write_output",
    "write_table",
]

#: The thesis' numbers (seed 001 §4.1, §4.2, §4.3): algorithm 1 = three points, algorithm 2 =
#: least-squares plane through four face means. ``std_mm`` is the mid of the reported range.
THESIS_RESULTS: tuple[dict, ...] = (
    {
        "distance_mm": 750.0,
        "method": "three_point",
        "mean_abs_error_mm": 1.7,
        "std_min_mm": 0.87,
        "std_max_mm": 0.95,
        "range_mm": 0.5,
        "source": "§4.1, Fig. 4.3–4.4",
    },
    {
        "distance_mm": 750.0,
        "method": "height_lsq",
        "mean_abs_error_mm": 1.3,
        "std_min_mm": 0.87,
        "std_max_mm": 0.95,
        "range_mm": 0.5,
        "source": "§4.1, Fig. 4.6–4.7",
    },
    {
        "distance_mm": 450.0,
        "method": "three_point",
        "mean_abs_error_mm": 1.2,
        "std_min_mm": 0.865,
        "std_max_mm": 0.9,
        "range_mm": 0.5,
        "source": "§4.2, Fig. 4.10–4.11",
    },
    {
        "distance_mm": 450.0,
        "method": "height_lsq",
        "mean_abs_error_mm": 0.9,
        "std_min_mm": 0.865,
        "std_max_mm": 0.9,
        "range_mm": 0.5,
        "source": "§4.2, Fig. 4.13–4.14",
    },
)


class ReportError(ValueError):
    """Invalid report input; the message names the parameter."""


def thesis_table() -> pd.DataFrame:
    """The thesis' results as a table (``std_mm`` = middle of the reported std range)."""
    df = pd.DataFrame(list(THESIS_RESULTS))
    df["std_mm"] = 0.5 * (df["std_min_mm"] + df["std_max_mm"])
    return df


# ---------------------------------------------------------------------------- aggregation
_GROUP = ["distance_mm", "method"]


def _ok_rows(faces: pd.DataFrame) -> pd.DataFrame:
    need = {"acquisition", "method", "face", "mean_mm", "std_mm", "truth_mm", "error_mm"}
    missing = sorted(need - set(faces.columns))
    if missing:
        raise ReportError(f"faces: missing column(s) {missing}; got {list(faces.columns)}")
    df = faces.copy()
    if "distance_mm" not in df:
        df["distance_mm"] = np.nan
    if "status" in df:
        df = df[df["status"].astype(str) == "ok"]
    return df


def per_face_table(faces: pd.DataFrame) -> pd.DataFrame:
    """Per distance × method × face over the acquisitions (the thesis' tables of §4).

    The report's view of :func:`metrology.aggregate` (one definition of the per-face figures):
    the faces table is checked for the columns the report needs, and a missing ``distance_mm``
    becomes NaN so the grouping is the same with and without distances.

    Parameters
    ----------
    faces : pandas.DataFrame
        One row per acquisition × method × face (``assess`` output).

    Returns
    -------
    pandas.DataFrame
        Columns ``distance_mm, method, face, alias, n_acquisitions, truth_mm, mean_mm, error_mm,
        relative_truth_mm, relative_mm, relative_error_mm, repeatability_mm, range_mm, std_mm,
        std_min_mm, std_max_mm, n_points`` (see :func:`metrology.aggregate`).
    """
    from metrology import aggregate

    _ok_rows(faces)  # the report's own message for missing columns
    df = faces if "distance_mm" in faces else faces.assign(distance_mm=np.nan)
    return aggregate(df)


def summarize(faces: pd.DataFrame, *, with_thesis: bool = True) -> pd.DataFrame:
    """Per distance × method: the accuracy figures the thesis reports.

    Columns: ``distance_mm, method, n_acquisitions, n_faces, mean_abs_error_mm`` (mean over
    faces of |mean over acquisitions − CAD|), ``max_abs_error_mm, mean_abs_relative_error_mm,
    std_mm`` (mean within-face std), ``std_min_mm, std_max_mm, repeatability_mm`` (mean over
    faces of the std of the per-acquisition means), ``range_mm`` (mean over faces of the range
    of the means) and, with ``with_thesis``, ``thesis_error_mm, thesis_std_mm`` where the thesis
    reports the same distance and method.

    Parameters
    ----------
    faces : DataFrame
        One row per acquisition × method × face (``assess`` output).
    with_thesis : bool, default True
        Add the thesis' numbers (seed 001 §4) where it reports the same distance and method.

    Returns
    -------
    DataFrame
        One row per distance × method, the columns above.
    """
    pf = per_face_table(faces)
    rows = []
    for key, g in pf.groupby(_GROUP, sort=True, dropna=False):
        err = g["error_mm"].abs()
        rows.append(
            {
                "distance_mm": key[0],
                "method": key[1],
                "n_acquisitions": int(g["n_acquisitions"].max()),
                "n_faces": int(len(g)),
                "mean_abs_error_mm": float(err.mean()),
                "max_abs_error_mm": float(err.max()),
                "mean_abs_relative_error_mm": float(g["relative_error_mm"].abs().mean()),
                "std_mm": float(g["std_mm"].mean()),
                "std_min_mm": float(g["std_min_mm"].min()),
                "std_max_mm": float(g["std_max_mm"].max()),
                "repeatability_mm": float(g["repeatability_mm"].mean()),
                "range_mm": float(g["range_mm"].mean()),
            }
        )
    out = pd.DataFrame(rows)
    if with_thesis and len(out):
        th = thesis_table()
        err, std = [], []
        for r in out.itertuples(index=False):
            m = th[
                (th["method"] == r.method)
                & np.isclose(th["distance_mm"], r.distance_mm if r.distance_mm == r.distance_mm else -1)
            ]
            err.append(float(m["mean_abs_error_mm"].iloc[0]) if len(m) else np.nan)
            std.append(float(m["std_mm"].iloc[0]) if len(m) else np.nan)
        out["thesis_error_mm"] = err
        out["thesis_std_mm"] = std
    return out


# ---------------------------------------------------------------------------- writing
def write_output(path: str | os.PathLike, data: bytes, *, protected: Iterable[Path] = ()) -> Path:
    """Write ``data`` to ``path`` atomically (replacing it, creating its directory).

    Raises :class:`ReportError` when ``path`` is one of ``protected`` (the report's inputs).
    """
    protected = list(protected)
    try:
        return atomic_write_bytes(path, data, overwrite=True, protected=protected)
    except PermissionError as exc:
        target = Path(path).resolve()
        if any(target == Path(q).resolve() for q in protected):
            raise ReportError(str(exc)) from None
        raise


def write_table(df: pd.DataFrame, stem: str | os.PathLike, *, protected: Iterable[Path] = ()) -> list[Path]:
    """Write ``df`` as ``stem.csv`` and ``stem.parquet`` (atomically); returns both paths.

    Parameters
    ----------
    df : DataFrame
    stem : path
        Path without suffix; its directory is created.
    protected : iterable of paths
        Inputs that must not be overwritten (:class:`ReportError`).
    """
    import io

    stem = Path(stem)
    protected = list(protected)
    from .csvsafe import csv_bytes  # a label such as "=HYPERLINK(...)" must not run in a spreadsheet

    csv = write_output(stem.with_suffix(".csv"), csv_bytes(df), protected=protected)
    pbuf = io.BytesIO()
    df.to_parquet(pbuf, index=False)
    pq = write_output(stem.with_suffix(".parquet"), pbuf.getvalue(), protected=protected)
    return [csv, pq]


@dataclass
class ReportSection:
    """Ready HTML for a slot (e.g. :func:`reports.comparison.comparison_fragment`).

    ``html`` is inserted as is (it must come from the suite's own renderers, which escape
    user text); ``title`` is escaped. Prefer tables + a builder (:mod:`reports.sections`):
    a section is not kept for ``plenometry report`` to rebuild.
    """

    title: str
    html: str
    slot: str = "comparisons"


def _suite_version() -> str:
    try:
        from importlib.metadata import version

        return version("plenometry")
    except Exception:  # noqa: BLE001
        return "unknown"


def _deviation_figure(deviation: dict, truth: Any, rendered: tuple[bytes | None, str] | None = None) -> tuple[Any, str]:
    """The deviation map (pyvista render, else a 2-D matplotlib map) and how it was made.

    ``rendered``: :func:`reports.render.render_deviation_map`'s result, when the caller has it."""
    from . import figures as F
    from .render import render_deviation_map

    label = str(deviation.get("label", ""))
    if rendered is None:
        rendered = render_deviation_map(deviation["points_board_mm"], deviation["deviation_mm"], truth)
    png, how = rendered
    if png is None:
        fig = F.deviation_map_figure(
            deviation["points_board_mm"],
            deviation["deviation_mm"],
            name="deviation_map",
            title=f"Deviation map — {label}",
        )
        return fig, how
    import matplotlib

    matplotlib.use("Agg", force=True)
    import io

    import matplotlib.image as mpimg

    h, w = mpimg.imread(io.BytesIO(png)).shape[:2]
    fig = F.Figure(
        name="deviation_map",
        title=f"Deviation map — {label}",
        caption="Cloud in the board frame coloured by signed vertical deviation from the "
        "CAD top surfaces, over the CAD board (pyvista off-screen render).",
        png=png,
        svg=F.svg_wrapping_png(png, w, h),
    )
    return fig, how


def _input_rows(protected: list[Path], known: Mapping[str, str] | None = None) -> list[dict]:
    """Each input file with its SHA-256 and size (an unreadable one with its error); ``known``: the
    hashes the assessment took of the bytes it read (path -> hex), not read a second time."""
    rows = []
    for p in protected:
        try:
            size = p.stat().st_size
            rows.append({"path": str(p), "sha256": (known or {}).get(str(p)) or sha256_file(p), "bytes": size})
        except OSError as exc:
            rows.append({"path": str(p), "sha256": "", "bytes": None, "error": str(exc)})
    return rows


def _provenance(parameters: dict | None, seeds: dict | None, renderer: str) -> dict:
    return {
        "suite_version": _suite_version(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pandas": pd.__version__,
        "generated_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "parameters": jsonable(parameters or {}),
        "seeds": jsonable(seeds or {}),
        "renderer": renderer,
    }


def _render_html(context: dict[str, Any]) -> str:
    """``templates/report.html`` rendered with ``context`` (autoescaped)."""
    from jinja2 import Environment, FileSystemLoader, select_autoescape

    env = Environment(
        loader=FileSystemLoader(str(Path(__file__).resolve().parent / "templates")),
        autoescape=select_autoescape(["html", "xml"], default=True),
        trim_blocks=True,
        lstrip_blocks=True,
    )
    return env.get_template("report.html").render(**context)


def build_content(run: RunTables, builders: Sequence[Builder] | None = None) -> list[ReportContent]:
    """Every builder's content for ``run`` (default: :data:`reports.sections.BUILDERS`)."""
    from reports.sections import BUILDERS

    content: list[ReportContent] = []
    for build in BUILDERS if builders is None else builders:
        content += list(build(run))
    return content


def render_report(
    run: RunTables,
    *,
    pdf: bool = False,
    sections: Sequence[ReportSection] = (),
    builders: Sequence[Builder] | None = None,
) -> Path:
    """Write ``report.html`` (and ``report.pdf``) of a run from its tables; returns the HTML path.

    Parameters
    ----------
    run : RunTables
        The run (:func:`reports.content.load_run` reads one from disk). Title and notes come from
        ``run.manifest["report"]``.
    pdf : bool
        Also print ``report.pdf`` with headless Chromium (:func:`reports.pdf.print_pdf`).
    sections : sequence of ReportSection
        Ready HTML sections, placed at the end of their slot.
    builders : sequence of callables, optional
        Default :data:`reports.sections.BUILDERS`.

    The manifest's entries for the written files are updated (a rebuild keeps it truthful).
    """
    from markupsafe import Markup

    from reports.pdf import PdfError, print_pdf
    from reports.sections import first_screen

    out = Path(run.root)
    written: list[Path] = []

    def write(path: Path, data: bytes) -> None:
        written.append(write_output(path, data))

    meta = dict(run.manifest.get("report") or {})
    first = first_screen(run)
    content = build_content(run, builders)
    # the first screen's board picture is drawn with the sections' figures, on the same workers
    heat = [first["heatmap"]] if first["heatmap"] is not None else []
    drawn = draw_figures(heat + [f for c in content for f in c.figures])
    views = slot_views(content, out, write, drawn)
    if first["heatmap"] is not None:
        first["heatmap"] = figure_view(first["heatmap"], out, write, drawn.get(id(first["heatmap"])))
    first["headline"] = table_view(first["headline"])
    html = _render_html(
        {
            "title": meta.get("title", "plenometry accuracy report"),
            "provenance": run.manifest,
            "notes": list(meta.get("notes", [])),
            "first": first,
            "slots": views,
            "raw_sections": [{"slot": s.slot, "title": s.title, "html": Markup(s.html)} for s in sections],
        }
    )
    report = write_output(out / "report.html", html.encode("utf-8"))
    written.append(report)
    if pdf:
        try:
            written.append(print_pdf(report, out / "report.pdf"))
        except PdfError as exc:
            raise ReportError(str(exc)) from None
    _update_manifest(out, written)
    return report


def _update_manifest(out: Path, written: Sequence[Path]) -> None:
    """Replace the manifest's ``outputs`` entries of ``written`` by their current SHA-256."""
    path = out / "manifest.json"
    if not path.is_file():
        return
    manifest = json.loads(path.read_text())
    outputs = {o["path"]: o["sha256"] for o in manifest.get("outputs", [])}
    for p in written:
        outputs[str(Path(p).resolve().relative_to(out.resolve()))] = sha256_file(p)
    manifest["outputs"] = [{"path": k, "sha256": v} for k, v in sorted(outputs.items())]
    write_output(path, (json.dumps(jsonable(manifest), indent=2) + "\n").encode())


def write_report(
    out_dir: str | os.PathLike,
    faces: pd.DataFrame,
    *,
    title: str = "plenometry accuracy report",
    failures: pd.DataFrame | None = None,
    acquisitions: pd.DataFrame | None = None,
    sigma_curve: pd.DataFrame | None = None,
    optics_tables: dict[str, pd.DataFrame] | None = None,
    tables: Mapping[str, pd.DataFrame] | None = None,
    images: Mapping[str, bytes | str | os.PathLike] | None = None,
    deviation: dict | None = None,
    truth: Any = None,
    parameters: dict | None = None,
    seeds: dict | None = None,
    inputs: Sequence[str | os.PathLike] = (),
    sections: Sequence[ReportSection] = (),
    benchmark_dir: str | os.PathLike | None = None,
    notes: Sequence[str] = (),
    mpe_mm: float | Mapping[str, float] | None = None,
    mpe_note: str = "",
    pdf: bool = False,
) -> Path:
    """Write a run's tables and figures into ``out_dir``, then its report; returns ``report.html``.

    Parameters
    ----------
    out_dir : path
        Created when missing. Top level: ``report.html`` (``report.pdf`` with ``pdf``),
        ``faces.csv/.parquet, summary.csv/.parquet, manifest.json``; ``tables/`` and ``figures/``.
    faces : DataFrame
        One row per acquisition × face × method (``acquisition, method, face, n, mean_mm,
        std_mm, truth_mm, error_mm`` at least; ``distance_mm`` where known).
    failures, acquisitions : DataFrame, optional
        From :class:`metrology.BatchResult`.
    sigma_curve : DataFrame, optional
        ``distance_mm, sigma_mm``: the depth-accuracy theory (seed 001 eq. 2.10).
    optics_tables, tables : dict of str to DataFrame, optional
        Extra tables, written as ``tables/<name>.csv/.parquet`` for the builders
        (:data:`reports.sections.BUILDERS`) to read.
    images : dict of str to PNG bytes or path, optional
        Written as ``figures/<name>.png`` for the builders.
    deviation : dict, optional
        ``{"points_board_mm": (N,3), "deviation_mm": (N,), "label": str}`` of one acquisition;
        rendered with pyvista off-screen (fallback: a 2-D matplotlib map). Needs ``truth``.
    truth : BoardTruth, optional
    parameters, seeds : dict, optional
        Provenance (JSON-serialisable).
    inputs : sequence of paths
        Input files: listed with SHA-256 (an assessed cloud's from ``acquisitions["sha256"]``,
        the hash of the bytes its assessment read) and never overwritten.
    title : str
        The page title.
    sections : sequence of ReportSection
        Ready HTML, at the end of its slot (not kept for a rebuild: prefer tables + a builder).
    benchmark_dir : path, optional
        ``benchmarks/results``; trade-off charts are written as ``figures/bench_*`` and shown.
    notes : sequence of str
        Short remarks under the first screen (escaped).
    mpe_mm : float or mapping, optional
        Maximum permissible error(s): the first screen's verdict (none without). Kept in the
        manifest, so ``plenometry report`` rebuilds the same verdict.
    mpe_note : str
        The MPE's label beside the verdict (e.g. "an example tolerance chosen for the demo").
    pdf : bool
        Also print ``report.pdf`` through headless Chromium.
    """
    from . import figures as F

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    protected = [Path(p) for p in inputs]
    with_deviation = deviation is not None and truth is not None and len(deviation.get("deviation_mm", [])) > 0
    # the deviation map's off-screen render is a child process (4 s on a 2.0 GHz core): a thread
    # waits for it while this one writes the tables (one after the other, the second core idled)
    with ThreadPoolExecutor(1) as thread:
        render = None
        if with_deviation:
            from .render import render_deviation_map

            render = thread.submit(render_deviation_map, deviation["points_board_mm"], deviation["deviation_mm"], truth)
        faces = faces.reset_index(drop=True)
        summary = summarize(faces)
        fail_df = failures if failures is not None else pd.DataFrame(columns=["input", "stage", "error"])
        named = {
            "per_face": per_face_table(faces),
            "thesis_results": thesis_table(),
            "failures": fail_df,
            "acquisitions": acquisitions if acquisitions is not None and len(acquisitions) else None,
            "sigma_theory": sigma_curve,
            **(optics_tables or {}),
            **(tables or {}),
        }
        known = None  # the acquisitions table holds each cloud's hash, taken as it was read and assessed
        if acquisitions is not None and {"path", "sha256"} <= set(acquisitions.columns):
            known = dict(zip(acquisitions["path"].astype(str), acquisitions["sha256"].astype(str)))
        input_rows = _input_rows(protected, known)
        named["inputs"] = pd.DataFrame(input_rows, columns=["path", "sha256", "bytes"])
        written = write_table(faces, out / "faces", protected=protected) + write_table(
            summary, out / "summary", protected=protected
        )
        for name, df in named.items():
            if df is not None:
                written += write_table(df, out / "tables" / name, protected=protected)

        figs: list[Any] = []
        render_note, label = "", ""
        if render is not None:
            dev_fig, render_note = _deviation_figure(deviation, truth, render.result())
            label = str(deviation.get("label", ""))
            figs.append(dev_fig)
        figs += F.benchmark_figures(benchmark_dir) if benchmark_dir is not None else []
        for fig in figs:
            written.append(write_output(out / "figures" / f"{fig.name}.png", fig.png, protected=protected))
            written.append(write_output(out / "figures" / f"{fig.name}.svg", fig.svg, protected=protected))
        for name, img in (images or {}).items():
            data = img if isinstance(img, bytes) else Path(img).read_bytes()
            written.append(write_output(out / "figures" / f"{name}.png", data, protected=protected))

        manifest = _provenance(parameters, seeds, render_note)
        manifest["report"] = {
            "title": title,
            "notes": list(notes),
            "deviation_title": f"Deviation map — {label}" if label else "Deviation map",
            "mpe_mm": jsonable(dict(mpe_mm) if isinstance(mpe_mm, Mapping) else mpe_mm),
            "mpe_note": str(mpe_note) if mpe_mm is not None else "",
        }
        manifest["inputs"] = input_rows
        manifest["outputs"] = [
            {"path": str(p.relative_to(out)), "sha256": sha256_file(p)} for p in sorted(set(written))
        ]
        write_output(
            out / "manifest.json", (json.dumps(jsonable(manifest), indent=2) + "\n").encode(), protected=protected
        )
        run = RunTables(
            root=out,
            faces=faces,
            summary=summary,
            tables={k: v for k, v in named.items() if v is not None},
            manifest=manifest,
            mpe_mm=mpe_mm,
            mpe_note=manifest["report"]["mpe_note"],
        )
    # the render's thread has ended: the figure workers are forked from a process without it
    return render_report(run, pdf=pdf, sections=sections)
