"""``plenometry dof`` and ``plenometry refocus`` in every output format, LIST parsing, errors."""

from __future__ import annotations

import csv
import io
import json
import math

import pytest

from reports.cli.optics import ListSyntaxError, parse_list

DOF_COLS = ["focal_mm", "f_number", "distance_mm", "near_mm", "far_mm", "depth_mm"]
REFOCUS_COLS = ["a", "near_mm", "distance_mm", "far_mm", "dof_mm"]


def _strict_json(text: str):
    """json.loads that refuses the non-RFC-8259 tokens Infinity / NaN."""

    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def _num(x):
    return math.inf if x == "inf" else float(x)


# ----------------------------------------------------------------------------- LIST parsing
def test_parse_list_numbers_fractions_ranges():
    assert parse_list("0,1/9,2/9", "--a") == [0.0, 1 / 9, 2 / 9]
    assert parse_list("-1:4:1", "--a") == [-1.0, 0.0, 1.0, 2.0, 3.0, 4.0]  # STOP included
    assert parse_list("0:1:1/9", "--a") == [k / 9 for k in range(10)]  # exact: ten items, no drift
    assert len(parse_list("0:1:0.1", "--a")) == 11  # decimal steps are exact rationals too
    assert parse_list("4:0:-2", "--a") == [4.0, 2.0, 0.0]
    assert parse_list("0:1:0.3", "--a") == pytest.approx([0.0, 0.3, 0.6, 0.9])  # STOP off the grid
    assert parse_list("0, 0.5:1:0.5 ,2", "--a") == [0.0, 0.5, 1.0, 2.0]
    assert parse_list("1000,inf", "--distance-mm", allow_inf=True) == [1000.0, math.inf]


@pytest.mark.parametrize(
    ("text", "match"),
    [("", "expected"), ("1,,2", "empty item"), ("a", "fraction"), ("1/0", "fraction"), ("0:1:0", "zero"),
     ("0:1", "START:STOP:STEP"), ("1:0:1", "empty"), ("inf", "infinity"), ("0:1e9:1", "limit")],
)  # fmt: skip
def test_parse_list_errors(text, match):
    with pytest.raises(ListSyntaxError, match=match):
        parse_list(text, "--a")


# ----------------------------------------------------------------------------- dof
def test_dof_text_reproduces_figure_2_4_row(run_cli):
    r = run_cli("dof", "--focal-mm", "50", "--f-number", "2,4,8,16", "--coc-mm", "0.05", "--distance-mm", "4000")
    assert r.code == 0, r
    lines = r.out.strip().splitlines()
    assert lines[0].split() == DOF_COLS
    rows = [ln.split() for ln in lines[1:]]
    assert len(rows) == 4
    # seed 003 Figure 2.4, u = 4 m: near 3.454 3.040 2.451 1.767, far 4.751 5.848 10.870 (blank)
    assert [round(float(x[3]) / 1000, 3) for x in rows] == [3.454, 3.040, 2.451, 1.767]
    assert [x[4] for x in rows][3] == "inf" and round(float(rows[2][4]) / 1000, 3) == 10.870


def test_dof_csv_and_json_agree(run_cli):
    args = ("dof", "--focal-mm", "50", "--f-number", "2,16", "--coc-mm", "0.05", "--distance-mm", "1000,8000,inf")
    rc = run_cli(*args, "--format", "csv")
    rj = run_cli(*args, "--format", "json")
    assert rc.code == 0 and rj.code == 0, (rc, rj)
    table = list(csv.DictReader(io.StringIO(rc.out)))
    data = _strict_json(rj.out)
    assert list(table[0]) == DOF_COLS and list(data[0]) == DOF_COLS  # same names in both
    assert len(table) == len(data) == 6  # one row per (f-number, distance)
    for row_c, row_j in zip(table, data):
        for col in DOF_COLS:
            assert (
                _num(row_c[col]) == _num(row_j[col]) if isinstance(row_j[col], str) else float(row_c[col]) == row_j[col]
            )
    assert data[5]["far_mm"] == "inf" and data[5]["distance_mm"] == "inf" and data[5]["depth_mm"] == "inf"
    assert float(data[0]["near_mm"]) == pytest.approx(963.3911368, rel=1e-9)


def test_dof_errors(run_cli):
    r = run_cli("dof", "--focal-mm", "50", "--f-number", "2", "--coc-mm", "0.05", "--distance-mm", "40")
    assert r.code == 2 and "error: --distance-mm" in r.err and "Traceback" not in r.err
    r = run_cli("dof", "--focal-mm", "50", "--f-number", "x", "--coc-mm", "0.05", "--distance-mm", "400")
    assert r.code == 2 and "--f-number" in r.err
    r = run_cli(
        "dof", "--focal-mm", "50", "--f-number", "2", "--coc-mm", "0.05", "--distance-mm", "400", "--format", "xml"
    )
    assert r.code == 2 and "--format" in r.err


# ----------------------------------------------------------------------------- refocus
def test_refocus_preset_text(run_cli):
    r = run_cli("refocus", "--preset", "f193-mla2-inf", "--a", "0:4:1")
    assert r.code == 0, r
    lines = [ln for ln in r.out.splitlines() if ln.strip()]
    assert lines[0].startswith("# f193-mla2-inf") and "d_f = inf" in lines[0]
    assert lines[1].split() == REFOCUS_COLS
    rows = [ln.split() for ln in lines[2:]]
    assert len(rows) == 5
    assert rows[0][1:] == ["11081.3953", "inf", "inf", "inf"]  # Table 4: 11 081.3954 ∞ ∞
    assert rows[1][1:4] == ["838.1359", "962.7459", "1110.0123"]
    assert rows[4][2] == "229.0847"  # a = 4: finite although the image-side rays diverge


def test_refocus_csv_json_with_fractions_and_negative_a(run_cli):
    base = ("refocus", "--preset", "f193-mla2-1.5m", "--a=-1,0,1/9,2/9")
    rc = run_cli(*base, "--format", "csv")
    rj = run_cli(*base, "--format", "json")
    assert rc.code == 0 and rj.code == 0, (rc, rj)
    table = list(csv.DictReader(io.StringIO(rc.out)))
    data = _strict_json(rj.out)
    assert list(table[0]) == REFOCUS_COLS and list(data[0]) == REFOCUS_COLS
    assert [float(r["a"]) for r in table] == [-1.0, 0.0, 1 / 9, 2 / 9]
    assert float(table[0]["distance_mm"]) == pytest.approx(15787.9956, abs=5e-4)  # Table 4, 1.5 m, a = −1
    assert [float(r["distance_mm"]) for r in table] == [r["distance_mm"] for r in data]
    assert all(isinstance(r["far_mm"], float) for r in data)


def test_refocus_json_infinity_is_a_string(run_cli):
    r = run_cli("refocus", "--preset", "f90-mla2-inf", "--a", "-1,0", "--format", "json")
    assert r.code == 0, r
    data = _strict_json(r.out)
    assert data[0]["distance_mm"] == "inf" and data[1]["far_mm"] == "inf" and data[1]["dof_mm"] == "inf"
    assert isinstance(data[1]["near_mm"], float)


def test_refocus_explicit_parameters_and_focus_distance(run_cli):
    cam = [
        "--pixel-pitch-mm", "0.009", "--lens-pitch-mm", "0.125", "--lens-focal-length-mm", "2.75",
        "--micro-image-px", "13", "--main-focal-length-mm", "193.2935", "--exit-pupil-distance-mm", "111.0324",
        "--principal-plane-separation-mm", "-65.5563",
    ]  # fmt: skip
    r_img = run_cli("refocus", *cam, "--image-distance-mm", "193.2935", "--a", "1", "--format", "csv")
    r_pre = run_cli("refocus", "--preset", "f193-mla2-inf", "--a", "1", "--format", "csv")
    assert r_img.code == 0 and r_img.out == r_pre.out  # the preset is exactly these numbers
    r_foc = run_cli("refocus", *cam, "--focus-distance-mm", "2500", "--a", "0", "--format", "json")
    assert r_foc.code == 0, r_foc
    assert _strict_json(r_foc.out)[0]["distance_mm"] == pytest.approx(2500.0, rel=1e-9)  # d_0 = d_f
    r_inf = run_cli("refocus", *cam, "--focus-distance-mm", "inf", "--a", "1", "--format", "csv")
    assert r_inf.code == 0 and r_inf.out == r_pre.out


def test_refocus_preset_override_and_list(run_cli):
    r = run_cli("refocus", "--preset", "f193-mla2-inf", "--micro-image-px", "7", "--a", "1", "--format", "json")
    r13 = run_cli("refocus", "--preset", "f193-mla2-inf", "--a", "1", "--format", "json")
    assert r.code == 0 and r13.code == 0
    assert _strict_json(r.out)[0]["dof_mm"] > _strict_json(r13.out)[0]["dof_mm"]  # smaller M, wider DoF
    lst = run_cli("refocus", "--list-presets", "--a", "0", "--format", "csv")
    assert lst.code == 0
    names = [row["name"] for row in csv.DictReader(io.StringIO(lst.out))]
    assert "f193-mla2-inf" in names and "f193-mla2-3m" in names and len(names) == 16


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("--preset", "f193-mla2-inf", "--a", "7"), "inside the main lens"),
        (("--preset", "f193-mla2-inf", "--micro-image-px", "1", "--a", "1"), "M < 2"),
        (("--preset", "nope", "--a", "1"), "known presets"),
        (("--pixel-pitch-mm", "0.009", "--a", "1"), "missing --lens-pitch-mm"),
        (
            ("--preset", "f193-mla2-inf", "--image-distance-mm", "200", "--focus-distance-mm", "3000", "--a", "1"),
            "only one",
        ),
        (("--preset", "f193-mla2-inf", "--focus-distance-mm", "500", "--a", "1"), "no real solution"),
        (("--preset", "f193-mla2-inf", "--a", "0:1:0"), "zero"),
    ],
)
def test_refocus_errors_exit_2_with_a_message(run_cli, args, match):
    r = run_cli("refocus", *args)
    assert r.code == 2, r
    assert match in r.err and "Traceback" not in r.err


def test_help_texts(run_cli):
    for cmd in ("dof", "refocus"):
        r = run_cli(cmd, "--help")
        assert r.code == 0 and "--format" in r.out
