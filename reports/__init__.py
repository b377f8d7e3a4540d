"""Reports: how the suite presents its results, and the workflows and command line that produce them.

Presentation: :mod:`reports.report` (summary and per-face tables, ``report.html`` / ``.pdf`` with
its tables, figures and provenance manifest), :mod:`reports.content` (the report's slots and the
typed content a builder hands over), :mod:`reports.layout`, :mod:`reports.sections` (the
builders), :mod:`reports.charts` and :mod:`reports.figures` (matplotlib charts), :mod:`reports.pdf`,
:mod:`reports.render` (3-D deviation renders), :mod:`reports.comparison` (the statistical
comparison section and page) and ``templates/``. :mod:`reports.workflows` runs the demo, the
simulation, the batch assessment and the run configurations; :mod:`reports.cli` is the
``plenometry`` command line on top of them.

``reports`` is the top layer: it may import ``plenoptic``, ``metrology`` and ``targets`` (only
through their top-level names) and the private leaf ``_plenometry``; none of them imports it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from _plenometry.lazy import lazy_names

#: Where each public name lives. Loaded on first use (PEP 562): ``python -m reports.render``, the
#: off-screen render's child process, imports this package first, and importing the report and
#: the workflows eagerly cost it about 1 s alone and 2-3.6 s under the demo's load (py-spy, twice
#: per demo) for modules it never uses.
_LAZY = {
    "SLOTS": "reports.content",
    "ReportContent": "reports.content",
    "ReportFigure": "reports.content",
    "ReportTable": "reports.content",
    "RunTables": "reports.content",
    "load_run": "reports.content",
    "ReportError": "reports.report",
    "ReportSection": "reports.report",
    "per_face_table": "reports.report",
    "render_report": "reports.report",
    "summarize": "reports.report",
    "write_report": "reports.report",
    "write_table": "reports.report",
    "DemoConfig": "reports.workflows.demo",
    "DemoResult": "reports.workflows.demo",
    "run_demo": "reports.workflows.demo",
    "rebuild_report": "reports.workflows.report",
}

if TYPE_CHECKING:  # the names as the type checker and the import linter see them
    from reports.content import SLOTS, ReportContent, ReportFigure, ReportTable, RunTables, load_run
    from reports.report import (
        ReportError,
        ReportSection,
        per_face_table,
        render_report,
        summarize,
        write_report,
        write_table,
    )
    from reports.workflows.demo import DemoConfig, DemoResult, run_demo
    from reports.workflows.report import rebuild_report


__getattr__, __dir__ = lazy_names(__name__, _LAZY)

__all__ = [
    "SLOTS",
    "DemoConfig",
    "DemoResult",
    "ReportContent",
    "ReportError",
    "ReportFigure",
    "ReportSection",
    "ReportTable",
    "RunTables",
    "load_run",
    "per_face_table",
    "rebuild_report",
    "render_report",
    "run_demo",
    "summarize",
    "write_report",
    "write_table",
]
