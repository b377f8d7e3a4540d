"""reports.sections.uncertainty and reports.uncertainty_report.uncertainty_summary, on hand-made budgets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reports.content import RunTables
from reports.sections import BUILDERS
from reports.sections.uncertainty import uncertainty
from reports.uncertainty_report import uncertainty_summary

TERMS = ("calibration", "noise", "registration", "artefact")


def _run_budget():
    rows = []
    for d, U in ((450.0, [0.1, 0.2, 0.3]), (750.0, [0.2, 0.4, 0.6])):
        for i, u2 in enumerate(U):
            rec = {
                "distance_mm": d,
                "method": "cad",
                "face": f"r0c{i}",
                "error_mm": 0.05 * i,
                "U_mm": u2,
                "u_mm": u2 / 2,
            }
            rec.update({f"u_{t}_mm": u2 / 4 for t in TERMS} | {f"share_{t}": 0.25 for t in TERMS})
            rec.update(En=0.05 * i / u2, dominant="noise")
            rows.append(rec)
    return pd.DataFrame(rows)


def test_headline_U_is_the_median_over_faces():
    s = uncertainty_summary(_run_budget())
    assert s["U_mm"].tolist() == [0.2, 0.4] and s["n_faces"].tolist() == [3, 3]  # medians of 3 faces each


def test_builder_fills_the_uncertainty_slot_within_the_page():
    run = RunTables(
        root=Path("."), faces=pd.DataFrame(), summary=pd.DataFrame(), tables={"uncertainty_run": _run_budget()}
    )
    content, en = uncertainty(run)  # the budget, then the faces coloured by E_n
    assert en.title == "Faces coloured by E_n" and en.slot == "uncertainty"
    assert uncertainty in BUILDERS and content.slot == "uncertainty"
    assert content.finding == "Dominant term: noise."
    assert all(t.columns is None or len(t.columns) <= 9 for t in content.tables)  # no table wider than the page
    summary = content.tables[0].data
    np.testing.assert_allclose(summary["median_U_mm"], [0.2, 0.4])
    empty = RunTables(root=Path("."), faces=pd.DataFrame(), summary=pd.DataFrame(), tables={})
    assert uncertainty(empty) == []


def test_without_a_figure_file_the_budget_chart_is_drawn_from_the_run_table(tmp_path):
    from reports.drawing import render_figure

    run = RunTables(
        root=tmp_path, faces=pd.DataFrame(), summary=pd.DataFrame(), tables={"uncertainty_run": _run_budget()}
    )
    content, _ = uncertainty(run)
    (fig,) = content.figures
    assert fig.name == "uncertainty_budget" and callable(fig.source)  # drawn with the report's figures
    chart = fig.source()
    # one panel pair per (method, distance) group: the stacked terms, then E_n with one bar per face
    assert len(chart.axes) == 4
    en_bars = [p.get_height() for p in chart.axes[1].patches]
    np.testing.assert_allclose(en_bars, _run_budget().query("distance_mm == 450.0")["En"])
    stacked_top = max(p.get_y() + p.get_height() for p in chart.axes[0].patches)
    # four equal terms of the largest face, stacked (a sum of four doubles: rounding only)
    assert stacked_top == pytest.approx(4 * (0.3 / 4) ** 2, rel=1e-12)
    png, svg = render_figure(fig.source)
    assert png.startswith(b"\x89PNG") and b"<svg" in svg
    # a figure file the workflow wrote is shown as it is, not drawn again
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "uncertainty_budget.png").write_bytes(png)
    content, _ = uncertainty(run)
    assert Path(content.figures[0].source) == tmp_path / "figures" / "uncertainty_budget.png"
