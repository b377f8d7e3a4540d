"""reports.sections.validity: the [validity] content built from a run's tables (REPORT_API seam)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from plenoptic import cross_distance_fit, provenance_table, sensitivity_table
from reports.content import RunTables
from reports.sections import BUILDERS
from reports.sections.validity import build


def _run(**tables):
    summary = pd.DataFrame(
        {
            "distance_mm": [450.0, 450.0, 750.0, 750.0],
            "method": ["three_point", "height_lsq", "three_point", "height_lsq"],
            "mean_abs_relative_error_mm": [1.2, 1.0, 1.9, 1.6],
            "std_mm": [0.88, 0.88, 0.93, 0.93],
            "range_mm": [2.5, 0.4, 2.6, 0.7],
            "thesis_error_mm": [1.2, 0.9, 1.7, 1.3],
        }
    )
    return RunTables(root=Path("."), faces=pd.DataFrame(), summary=summary, tables=tables)


def test_registered_and_empty_without_its_tables():
    assert build in BUILDERS
    bare = RunTables(root=Path("."), faces=pd.DataFrame(), summary=pd.DataFrame(), tables={})
    assert build(bare) == []  # an old or quick run: the slot is left out


def test_fitted_vs_predicted_and_the_algorithm_gap_from_real_tables():
    cross = cross_distance_fit()
    run = _run(
        validity_scene_provenance=provenance_table(),
        validity_cross_distance_fit=cross,
        validity_sensitivity=sensitivity_table(),
    )
    content = {c.title: c for c in build(run)}
    fitted = content["Fitted versus predicted"]
    n_fitted = int((provenance_table()["kind"] == "fitted").sum())
    assert fitted.slot == "distance" and f"{n_fitted} constants" in fitted.text
    worst = cross.loc[cross["error_mm"].abs().idxmax()]
    assert f"{worst['error_mm']:+.2f} mm" in fitted.finding  # the largest held-out miss, named
    gap = content["The thesis' algorithm 1: three single points vs face means"].finding
    # from the summary above: 1.2 - 1.0 at 450 mm, 1.9 - 1.6 at 750 mm
    assert "+0.20 mm at 450 mm" in gap and "+0.30 mm at 750 mm" in gap


def test_range_per_run_vs_per_acquisition_and_the_recalibrated_runs():
    summary = pd.DataFrame(
        {
            "distance_mm": [450.0, 450.0, 450.0],
            "method": ["three_point", "three_point_each", "height_lsq"],
            "mean_abs_relative_error_mm": [1.3, 1.2, 1.0],
            "std_mm": [0.88, 0.88, 0.88],
            "range_mm": [0.45, 2.55, 0.4],
        }
    )
    runs = pd.DataFrame({"run": ["recal1", "recal2"], "setup_id": ["s1", "s2"], "calibration_id": ["c1", "c2"]})
    rep = pd.DataFrame(
        {
            "face": ["r0c0", "r0c1", "r0c2"],
            "repeatability_sd_mm": [0.10, 0.20, 0.30],
            "between_run_sd_mm": [0.0, 0.05, 0.5],
            "reproducibility_sd_mm": [0.10, 0.21, 0.58],
        }
    )
    run = RunTables(
        root=Path("."),
        faces=pd.DataFrame(),
        summary=summary,
        tables={"validity_recalibrated_runs": runs, "validity_reproducibility": rep},
    )
    content = {c.title: c for c in build(run)}
    gap = content["The thesis' algorithm 1: three single points vs face means"].finding
    assert "0.45 vs 2.55 mm at 450 mm" in gap  # per run vs per acquisition, from the summary above
    iso = content["Reproducibility across re-calibrated runs (ISO 5725)"]
    assert iso.slot == "comparisons" and "2 runs" in iso.text
    # medians of the columns above: 0.20, 0.05, 0.21
    assert "s_r 0.200 mm" in iso.finding and "s_L 0.050 mm" in iso.finding and "s_R 0.210 mm" in iso.finding
