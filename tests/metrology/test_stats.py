"""metrology.stats.aggregate: hand-computed per-face figures, and the report's per-face table."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from metrology.stats import AGGREGATE_COLUMNS, StatsError, aggregate

REPORT_COLUMNS = [
    "distance_mm",
    "method",
    "face",
    "alias",
    "n_acquisitions",
    "truth_mm",
    "mean_mm",
    "error_mm",
    "relative_truth_mm",
    "relative_mm",
    "relative_error_mm",
    "repeatability_mm",
    "range_mm",
    "std_mm",
    "std_min_mm",
    "std_max_mm",
    "n_points",
]


def _hand_frame() -> pd.DataFrame:
    """Two acquisitions of faces A and B (one method, one distance) plus a failed row of A."""
    rows = [
        # acquisition, face, mean_mm, std_mm, n, relative_mm, status
        (0, "A", 10.0, 0.5, 100, 5.0, "ok"),
        (1, "A", 10.3, 0.7, 300, 5.1, "ok"),
        (2, "A", 99.0, 9.0, 1, 99.0, "too_few_points"),
        (0, "B", 4.0, 0.2, 50, 0.0, "ok"),
        (1, "B", 4.5, 0.4, 70, 0.0, "ok"),
    ]
    df = pd.DataFrame(rows, columns=["acquisition", "face", "mean_mm", "std_mm", "n", "relative_mm", "status"])
    df["alias"] = df["face"].str.lower()
    df["truth_mm"] = df["face"].map({"A": 10.0, "B": 5.0})
    df["relative_truth_mm"] = df["face"].map({"A": 5.0, "B": 0.0})
    df["error_mm"] = df["mean_mm"] - df["truth_mm"]
    df["method"] = "cad"
    df["distance_mm"] = 450.0
    return df


def test_aggregate_on_a_hand_made_frame():
    agg = aggregate(_hand_frame())
    assert list(agg.columns) == REPORT_COLUMNS
    a, b = agg.set_index("face").loc["A"], agg.set_index("face").loc["B"]
    # face A: means 10.0 and 10.3 (the failed acquisition is left out)
    assert a["n_acquisitions"] == 2 and a["alias"] == "a"
    assert a["mean_mm"] == pytest.approx(10.15, abs=1e-12)
    assert a["error_mm"] == pytest.approx(0.15, abs=1e-12)
    assert a["repeatability_mm"] == pytest.approx(0.3 / math.sqrt(2), abs=1e-12)  # |x1 - x0| / sqrt 2
    assert a["range_mm"] == pytest.approx(0.3, abs=1e-12)
    assert (a["std_mm"], a["std_min_mm"], a["std_max_mm"]) == pytest.approx((0.6, 0.5, 0.7), abs=1e-12)
    assert a["n_points"] == 200.0  # the mean n over acquisitions, not the total
    assert a["relative_mm"] == pytest.approx(5.05, abs=1e-12) and a["relative_error_mm"] == pytest.approx(
        0.05, abs=1e-12
    )
    # face B: means 4.0 and 4.5 against a CAD height of 5
    assert b["error_mm"] == pytest.approx(-0.75, abs=1e-12) and b["n_points"] == 60.0
    assert b["relative_error_mm"] == 0.0


def test_single_acquisition_flags_repeatability_as_undefined():
    agg = aggregate(_hand_frame().query("acquisition == 0"))
    assert (agg["n_acquisitions"] == 1).all() and agg["repeatability_mm"].isna().all()
    assert (agg["range_mm"] == 0.0).all()


def test_groups_split_by_distance_and_method_and_are_sorted():
    df = _hand_frame()
    other = df.assign(method="tls", mean_mm=df["mean_mm"] + 1.0)
    far = df.assign(distance_mm=750.0)
    agg = aggregate(pd.concat([far, other, df], ignore_index=True))
    keys = list(zip(agg["distance_mm"], agg["method"], agg["face"]))
    assert keys == sorted(keys) and len(keys) == 6
    shifted = agg[(agg["method"] == "tls") & (agg["face"] == "A")]["mean_mm"].item()
    assert shifted == pytest.approx(11.15, abs=1e-12)


def test_without_grouping_or_relative_columns():
    df = _hand_frame().drop(columns=["method", "distance_mm", "relative_mm", "relative_truth_mm", "n"])
    agg = aggregate(df)
    assert list(agg.columns) == ["face"] + AGGREGATE_COLUMNS
    assert agg["relative_mm"].isna().all() and agg["n_points"].isna().all()
    assert aggregate(df, by=["alias"])["alias"].tolist() == ["a", "b"]


def test_no_usable_row_gives_an_empty_table_with_the_columns():
    out = aggregate(_hand_frame().assign(status="failed"))
    assert out.empty and list(out.columns) == REPORT_COLUMNS


def test_missing_columns_raise_naming_them():
    with pytest.raises(StatsError, match="acquisition"):
        aggregate(_hand_frame().drop(columns="acquisition"))
    with pytest.raises(StatsError, match=r"\['std_mm'\]"):
        aggregate(_hand_frame().drop(columns="std_mm"))


def test_a_missing_distance_is_its_own_group_and_a_missing_label_no_acquisition():
    df = _hand_frame()
    unknown = df.assign(distance_mm=np.nan, mean_mm=df["mean_mm"] + 2.0)
    unknown.loc[unknown.index[0], "acquisition"] = None  # an unlabelled row still counts in the means
    # the two runs interleaved row by row: a group's rows are found wherever they are in the table
    mixed = pd.concat([df, unknown]).sort_index(kind="stable").reset_index(drop=True)
    agg = aggregate(mixed)
    assert len(agg) == 4 and agg["distance_mm"].isna().sum() == 2  # NaN keys kept, sorted last
    assert agg["distance_mm"].iloc[:2].tolist() == [450.0, 450.0]
    far_a = agg[agg["distance_mm"].isna() & (agg["face"] == "A")].iloc[0]
    near_a = agg[(agg["distance_mm"] == 450.0) & (agg["face"] == "A")].iloc[0]
    assert far_a["mean_mm"] == pytest.approx(near_a["mean_mm"] + 2.0, abs=1e-12)
    assert near_a["n_acquisitions"] == 2
    first_face = unknown["face"].iloc[0]
    row = agg[agg["distance_mm"].isna() & (agg["face"] == first_face)].iloc[0]
    ok = unknown[(unknown["face"] == first_face) & (unknown["status"] == "ok")]
    assert row["n_acquisitions"] == ok["acquisition"].nunique()  # the unlabelled row is no acquisition
    assert row["mean_mm"] == pytest.approx(ok["mean_mm"].mean(), abs=1e-12)
