"""`plenometry board` / `plenometry target` end to end in a temp dir."""

from __future__ import annotations

import pandas as pd
import pytest

from targets import BoardSpec, CircleGridSpec

cq = pytest.importorskip("cadquery")


def test_board_end_to_end(run_cli, tmp_path):
    out = tmp_path / "out"
    r = run_cli(
        "board",
        "--out",
        out / "board.step",
        "--out",
        out / "board.stl",
        "--write-spec",
        out / "board.toml",
        "--truth-csv",
        out / "faces.csv",
    )
    assert r.code == 0, r
    for name in ("board.step", "board.stl", "board.toml", "faces.csv"):
        assert str(out / name) in r.out
    assert "494508.0 mm^3" in r.out
    # STEP keeps the planar B-rep exactly; the volume is exact up to float64 sums over faces
    assert cq.importers.importStep(str(out / "board.step")).val().Volume() == pytest.approx(494508.0, rel=1e-9)
    faces = pd.read_csv(out / "faces.csv")
    assert len(faces) == 49 and faces["height_mm"].sum() == 462.0
    assert BoardSpec.from_toml(out / "board.toml") == BoardSpec()
    # the written spec, edited, drives the next run
    text = (out / "board.toml").read_text().replace("gap_mm = 1.0", "gap_mm = 1.0\nlayer_height_mm = 1.0")
    (tmp_path / "edited.toml").write_text(text)
    r = run_cli("board", "--spec", tmp_path / "edited.toml", "--truth-csv", tmp_path / "f2.csv")
    assert r.code == 0, r


def test_board_refuses_overwrite_then_overwrites(run_cli, tmp_path):
    dest = tmp_path / "b.stl"
    dest.write_text("keep")
    r = run_cli("board", "--out", dest)
    assert r.code == 2 and "refusing to overwrite" in r.err and "Traceback" not in r.err
    assert dest.read_text() == "keep"
    r = run_cli("board", "--out", dest, "--overwrite", "--tolerance-mm", "0.05")
    assert r.code == 0, r
    data = dest.read_bytes()
    n_triangles = int.from_bytes(data[80:84], "little")
    assert n_triangles > 49 * 10 and len(data) == 84 + 50 * n_triangles  # a complete binary STL


def test_never_writes_over_the_input_spec(run_cli, tmp_path):
    spec = tmp_path / "board.toml"
    BoardSpec().to_toml(spec)
    before = spec.read_text()
    r = run_cli("board", "--spec", spec, "--write-spec", spec, "--overwrite")
    assert r.code == 2 and "input" in r.err and spec.read_text() == before
    grid = CircleGridSpec().to_toml(tmp_path / "grid.toml")
    r = run_cli("target", "--spec", grid, "--rows", "5", "--write-spec", grid, "--overwrite")
    assert r.code == 2 and "input" in r.err


def test_mistakes_in_outputs_are_refused_before_anything_is_written(run_cli, tmp_path):
    r = run_cli("board", "--out", tmp_path / "b.svg", "--truth-csv", tmp_path / "b.svg")
    assert r.code == 2 and "same file" in r.err and not list(tmp_path.iterdir())
    r = run_cli("target", "--write-spec", tmp_path / "t.svg", "--out", tmp_path / "t.svg")
    assert r.code == 2 and "same file" in r.err and not list(tmp_path.iterdir())
    # the drawing's page is checked before the (earlier listed) solid is written
    r = run_cli("target", "--out", tmp_path / "t.step", "--out", tmp_path / "t.svg", "--page", "B5")
    assert r.code == 2 and r.err.startswith("error: --page") and not list(tmp_path.iterdir())
    r = run_cli("board", "--out", tmp_path / "b.svg", "--out", tmp_path / "b.stl", "--tolerance-mm", "0")
    assert r.code == 2 and r.err.startswith("error: --tolerance-mm") and not list(tmp_path.iterdir())
    # --propose chooses the size: a size flag given with it would be silently dropped
    r = run_cli("target", "--propose", "--rows", "5", "--dot-mm", "3", "--out", tmp_path / "t.svg")
    assert r.code == 2 and r.err.startswith("error: --rows/--dot-mm") and not list(tmp_path.iterdir())
    r = run_cli(
        "target",
        "--out",
        tmp_path / "t.step",
        "--out",
        tmp_path / "t.svg",
        "--page",
        "A4",
        "--rows",
        "15",
        "--cols",
        "20",
    )
    assert r.code == 2 and "does not fit" in r.err and not list(tmp_path.iterdir())


def test_board_errors_are_one_line(run_cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[board]\ngap_mm = -1\n")
    r = run_cli("board", "--spec", bad, "--out", tmp_path / "b.step")
    assert r.code == 2 and r.err.startswith("error: gap_mm") and not (tmp_path / "b.step").exists()
    r = run_cli("board")
    assert r.code == 2 and "nothing to do" in r.err
    r = run_cli("board", "--out", tmp_path / "b.step", "--out", tmp_path / "b.obj")
    assert r.code == 2 and "unsupported suffix" in r.err and not list(tmp_path.glob("b.*"))
    r = run_cli("board", "--layer-height-mm", "2", "--out", tmp_path / "b.step")
    assert r.code == 2 and "--layer-height-mm" in r.err


def test_target_end_to_end(run_cli, tmp_path):
    r = run_cli(
        "target",
        "--rows",
        "4",
        "--cols",
        "6",
        "--pitch-mm",
        "10",
        "--dot-mm",
        "4",
        "--out",
        tmp_path / "g.svg",
        "--out",
        tmp_path / "g.pdf",
        "--out",
        tmp_path / "g.dxf",
        "--out",
        tmp_path / "g.step",
        "--out",
        tmp_path / "g.stl",
        "--write-spec",
        tmp_path / "g.toml",
        "--truth-csv",
        tmp_path / "dots.csv",
    )
    assert r.code == 0, r
    for name in ("g.svg", "g.pdf", "g.dxf", "g.step", "g.stl", "g.toml", "dots.csv"):
        assert (tmp_path / name).stat().st_size > 0 and str(tmp_path / name) in r.out
    spec = CircleGridSpec.from_toml(tmp_path / "g.toml")
    assert (spec.rows, spec.cols, spec.pitch_mm, spec.dot_diameter_mm) == (4, 6, 10.0, 4.0)
    dots = pd.read_csv(tmp_path / "dots.csv")
    assert len(dots) == 24 and dots["is_mark"].sum() == 1
    # --spec plus an override
    r = run_cli("target", "--spec", tmp_path / "g.toml", "--dot-mm", "3", "--out", tmp_path / "h.svg")
    assert r.code == 0 and "dots 3 mm" in r.out
    r = run_cli("target", "--spec", tmp_path / "g.toml", "--dot-mm", "12", "--out", tmp_path / "x.svg")
    assert r.code == 2 and "--dot-mm" in r.err and not (tmp_path / "x.svg").exists()


def test_target_propose(run_cli, tmp_path):
    from plenoptic.projection import default_camera
    from targets import propose_circle_grid

    cam = default_camera()
    r = run_cli("target", "--propose", "--distance-mm", "300,600")
    assert r.code == 0, r
    s = propose_circle_grid(
        300.0,
        600.0,
        focal_length_mm=cam.focal_length_mm,
        pixel_size_mm=cam.pixel_size_mm,
        sensor_size_px=cam.sensor_size_px,
    ).spec
    # the CLI falls back to the suite's default camera when no camera flags are given
    assert f"{s.rows} x {s.cols} dots of {s.dot_diameter_mm:g} mm, pitch {s.pitch_mm:g} mm" in r.out
    r = run_cli("target", "--propose", "--distance-mm", "250,2000", "--out", tmp_path / "g.svg")
    assert r.code == 0, r
    written = sorted(p.name for p in tmp_path.iterdir())
    assert len(written) >= 2 and all(n.startswith("g_") and n.endswith("mm.svg") for n in written)
    r = run_cli("target", "--propose", "--distance-mm", "300", "--focal-length-mm", "25")
    assert r.code == 2 and "--distance-mm" in r.err
    r = run_cli(
        "target",
        "--propose",
        "--distance-mm",
        "500,800",
        "--focal-length-mm",
        "50",
        "--pixel-size-mm",
        "0.0055",
        "--sensor-px",
        "4096,3000",
        "--effective-resolution",
        "1",
    )
    assert r.code == 0 and "f = 50 mm" in r.out


def test_help_on_every_option(run_cli):
    for cmd in ("board", "target"):
        r = run_cli(cmd, "--help")
        assert r.code == 0 and "--out" in r.out and "--write-spec" in r.out


def test_target_split_bodies_and_board_sheet(run_cli, tmp_path):
    r = run_cli("target", "--dot-style", "separate", "--split-bodies", "--out", tmp_path / "g.step")
    assert r.code == 0, r
    plate = cq.importers.importStep(str(tmp_path / "g_plate.step")).val()
    dots = cq.importers.importStep(str(tmp_path / "g_dots.step")).val()
    spec = CircleGridSpec()
    # a plain box read back from STEP: exact up to float64 sums over faces
    assert plate.Volume() == pytest.approx(spec.plate_size_mm[0] * spec.plate_size_mm[1] * 3.0, rel=1e-9)
    assert len(dots.Solids()) == 60
    r = run_cli("target", "--split-bodies", "--out", tmp_path / "h.step")
    assert r.code == 2 and "--split-bodies" in r.err and not list(tmp_path.glob("h*"))
    r = run_cli("board", "--out", tmp_path / "board.pdf")
    assert r.code == 0 and (tmp_path / "board.pdf").read_bytes().startswith(b"%PDF")
