"""``plenometry demo --quick`` end to end: simulate, assess, report, open it in a browser."""

from __future__ import annotations

import json

import pandas as pd
import pytest


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    """One real ``plenometry demo --quick --quiet`` run through the entry point."""
    import contextlib
    import io

    from reports.cli import main

    out = tmp_path_factory.mktemp("demo") / "out"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["demo", "--quick", "--quiet", "--out", str(out)])
    return code, buf.getvalue(), out


@pytest.mark.slow
def test_demo_quick_writes_the_report_and_prints_its_path_last(demo_run):
    code, stdout, out = demo_run
    assert code == 0
    assert stdout.strip().splitlines()[-1] == str(out / "report.html")
    for name in ("report.html", "faces.csv", "faces.parquet", "summary.csv", "summary.parquet", "manifest.json"):
        assert (out / name).is_file(), name
    # 3 acquisitions x 2 distances, exported like a camera's software does
    pcds = sorted((out / "acquisitions").glob("*.pcd"))
    assert [p.name for p in pcds] == [f"d{d}mm_{i:03d}.pcd" for d in (450, 750) for i in (1, 2, 3)]
    sim = json.loads((out / "acquisitions" / "manifest.json").read_text())
    assert {r["calibration"]["mode"] for r in sim["runs"].values()} == {"calibrated"}
    # the report's provenance lists every export with its hash
    prov = json.loads((out / "manifest.json").read_text())
    assert len(prov["inputs"]) == 6 and all(len(i["sha256"]) == 64 for i in prov["inputs"])
    # ... and the exports came from the camera's files, through detect -> calibrate -> project
    for d in (450, 750):
        cal = out / "calibration" / f"d{d}mm"
        assert len(list(cal.glob("shot_*_depth.tif"))) == 8 and (cal / "camera.toml").is_file()
        assert len(list((cal / "observations_overlays").glob("*_overlay.png"))) == 8
        assert sorted(p.name for p in (out / "maps").glob(f"d{d}mm_*.tif")) == [
            f"d{d}mm_{i:03d}.tif" for i in (1, 2, 3)
        ]
    assert all(e["depth_map"].endswith(".tif") for e in sim["acquisitions"])
    for name in ("calibration_detection", "depth_map"):
        assert (out / "figures" / f"{name}.png").is_file(), name
    assert "From the camera" in (out / "report.html").read_text()


@pytest.mark.slow
def test_demo_summary_covers_distances_and_methods(demo_run):
    _, _, out = demo_run
    s = pd.read_csv(out / "summary.csv")
    assert set(zip(s["distance_mm"], s["method"])) <= {
        (d, m)
        for d in (450.0, 750.0)
        for m in ("three_point", "three_point_each", "three_face_means", "height_lsq", "cad")
    }
    assert set(s["distance_mm"]) == {450.0, 750.0} and "cad" in set(s["method"])
    # algorithm 1 at both distances even at the quick demo's coarse spacing (the pick falls back to the
    # 0.5 mm margin where the segmentation's 3-spacing margin covers the plate's narrow gaps)
    assert {(450.0, "three_point"), (750.0, "three_point")} <= set(zip(s["distance_mm"], s["method"]))
    faces = pd.read_csv(out / "faces.csv", keep_default_na=False, na_values=[""])
    # every row is one acquisition x face x method with the distance from the export manifest
    assert faces.groupby(["acquisition", "method"]).size().eq(49).all()
    assert set(faces["distance_mm"]) == {450.0, 750.0}
    sigma = pd.read_csv(out / "tables" / "sigma_theory.csv")
    assert sigma["sigma_mm"].between(0.5, 2.0).all()  # the scene's theory: ~0.9 mm over 400-1000 mm


@pytest.mark.slow
@pytest.mark.browser
def test_demo_report_reads_at_1280_by_900_and_its_pdf_holds_the_headline(demo_run):
    import subprocess

    from tests.helpers.browser import assert_reader_layout, measure_report

    _, _, out = demo_run
    m = measure_report(out / "report.html", width=1280, height=900)
    assert_reader_layout(m, height=900)
    # the demo passes its example MPE: a verdict per acceptance figure, inside the first viewport
    from reports.workflows.demo_config import DEMO_MPE_MM, DEMO_MPE_NOTE

    assert m["verdict"] is not None and 0 <= m["verdict"]["top"] and m["verdict"]["bottom"] <= 900, m["verdict"]
    rows = [r for r in m["verdict_text"].splitlines()[1:] if r.strip()]
    assert len(rows) == len(DEMO_MPE_MM)
    assert all(r.rstrip().endswith(("PASS", "FAIL", "IN THE UNCERTAINTY ZONE")) for r in rows), rows
    html = (out / "report.html").read_text()
    assert DEMO_MPE_NOTE in html  # labelled as the demo's example, not as a specification
    s = pd.read_csv(out / "summary.csv")
    text = subprocess.run(["pdftotext", str(out / "report.pdf"), "-"], capture_output=True, text=True).stdout
    for r in s.itertuples():
        assert f"{r.mean_abs_error_mm:.3f}" in m["headline_text"] and f"{r.mean_abs_error_mm:.3f}" in text
    # the refocus table of the 16 paper presets is not shown for a camera that is none of them
    assert not any(t["rows"] >= 80 and not t["folded"] for t in m["tables"])


@pytest.mark.parametrize(
    "change, name",
    [
        ({"calibration": "foo"}, "calibration"),
        ({"workers": 0}, "workers"),
        ({"pixel_stride": 0}, "pixel_stride"),
        ({"methods": ("cad", "bogus")}, "methods"),
        ({"recalibrated_runs": 1}, "recalibrated_runs"),
    ],
)
def test_demo_bad_config_is_refused_before_anything_is_written(tmp_path, change, name):
    from reports import DemoConfig, run_demo

    with pytest.raises(ValueError, match=name):
        DemoConfig(**change).validate()
    with pytest.raises(ValueError, match=name):
        run_demo(tmp_path / "out", DemoConfig.quick(**change))
    assert not (tmp_path / "out").exists()


def test_demo_unknown_path_is_refused(tmp_path):
    from reports import DemoConfig, run_demo

    with pytest.raises(ValueError, match="via: expected one of"):
        run_demo(tmp_path / "out", DemoConfig.quick(), via="shortcut")
    assert not (tmp_path / "out").exists()


def test_demo_out_that_is_a_file_is_a_one_line_error(run_cli, tmp_path):
    target = tmp_path / "afile"
    target.write_text("keep me")
    r = run_cli("demo", "--quick", "--quiet", "--out", target)
    assert r.code == 2 and r.err.startswith("error: --out:") and "not a directory" in r.err  # CLI words
    assert target.read_text() == "keep me"
