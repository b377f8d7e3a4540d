"""The user's path through the CLI: simulate exports, assess them (one corrupt), read the tables."""

from __future__ import annotations

import json

import pandas as pd
import pytest


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """``plenometry simulate`` noise free, 2 exports at 450 mm, plus a corrupt PCD."""
    from reports.cli import main

    d = tmp_path_factory.mktemp("cli") / "exports"
    code = main(
        [
            "simulate",
            "--out",
            str(d),
            "--distance-mm",
            "450",
            "--count",
            "2",
            "--sigma-px",
            "0",
            "--dropout",
            "0",
            "--pixel-stride",
            "8",
            "--tilt-x-deg",
            "1.5",
            "--seed",
            "3",
            "--quiet",
        ]
    )
    assert code == 0
    (d / "broken.pcd").write_bytes(b"VERSION 0.7\nFIELDS x\nPOINTS 12\nDATA ascii\n1 2\n")
    return d


def test_simulate_writes_exports_and_a_manifest(exports):
    files = sorted(p.name for p in exports.glob("*.pcd"))
    assert files == ["acq_001.pcd", "acq_002.pcd", "broken.pcd"]
    m = json.loads((exports / "manifest.json").read_text())
    assert m["runs"]["acq"]["calibration"]["mode"] == "true"  # auto: noise free -> true model
    assert m["runs"]["acq"]["camera"]["sigma_px"] == 0.0
    assert len(m["acquisitions"][0]["board_from_camera"]) == 4


def test_simulate_refuses_to_overwrite(exports, run_cli):
    r = run_cli("simulate", "--out", exports, "--distance-mm", "450", "--count", "1", "--quiet", "--pixel-stride", "8")
    assert r.code == 2 and "exists" in r.err and "Traceback" not in r.err


def test_assess_noise_free_exports_with_a_corrupt_one(exports, tmp_path, run_cli):
    out = tmp_path / "assessed"
    r = run_cli(
        "assess",
        str(exports / "*.pcd"),
        "--method",
        "cad",
        "--workers",
        "1",
        "--no-minimum-zone",
        "--quiet",
        "--out",
        out,
    )
    assert r.code == 0, r
    assert r.out.strip().splitlines()[-1] == str(out / "report.html")
    assert "broken.pcd" in r.err  # reported ...
    faces = pd.read_csv(out / "faces.csv", keep_default_na=False, na_values=[""])
    assert sorted(faces["acquisition"].unique()) == ["acq_001", "acq_002"]  # ... and skipped
    assert faces["error_mm"].abs().max() <= 0.01  # noise-free capture, cad: <= 10 um on every face
    pq = pd.read_parquet(out / "faces.parquet")
    # rtol=1e-12: the CSV side went through float text; Parquet is exact
    pd.testing.assert_series_equal(pq["error_mm"], faces["error_mm"], check_exact=False, rtol=1e-12)
    fails = pd.read_csv(out / "tables" / "failures.csv")
    assert fails["input"].str.endswith("broken.pcd").any()
    assert (out / "summary.csv").is_file() and (out / "figures" / "deviation_map.png").is_file()
    # the inputs are untouched
    assert (exports / "acq_001.pcd").read_bytes()[:5] == b"# .PC"


def test_assess_user_mistakes_are_one_line_errors(tmp_path, run_cli):
    r = run_cli("assess", str(tmp_path / "nothing_*.pcd"), "--out", tmp_path / "o", "--quiet")
    assert r.code == 2 and r.err.startswith("error:") and "Traceback" not in r.err
    r = run_cli("assess", str(tmp_path), "--method", "best", "--out", tmp_path / "o", "--quiet")
    assert r.code == 2 and "method" in r.err


def test_assess_refuses_an_out_that_is_a_file_before_assessing(exports, tmp_path, run_cli):
    out = tmp_path / "faces.csv"
    out.write_text("keep me")
    r = run_cli("assess", str(exports / "acq_*.pcd"), "--workers", "1", "--quiet", "--out", out)
    assert r.code == 2 and "--out" in r.err and "not a directory" in r.err and "Traceback" not in r.err
    assert out.read_text() == "keep me"  # nothing written over it


@pytest.mark.parametrize("distance", ["-5", "0", "nan"])
def test_simulate_refuses_a_distance_that_is_not_positive(tmp_path, run_cli, distance):
    r = run_cli("simulate", "--out", tmp_path / "o", "--distance-mm", distance, "--quiet")
    assert r.code == 2 and r.err.startswith("error: --distance-mm") and "Traceback" not in r.err
    assert not (tmp_path / "o").exists()


def test_assess_writes_the_run_pick_and_reuses_a_stored_one(exports, tmp_path, run_cli):
    from metrology.pick import picks_from_json

    first = tmp_path / "first"
    args = ["--method", "three_point", "--workers", "1", "--no-minimum-zone", "--no-report", "--quiet"]
    r = run_cli("assess", str(exports / "acq_*.pcd"), *args, "--uncertainty", "none", "--out", first)
    assert r.code == 0, r.err
    stored = first / "plate_picks.json"
    pick = picks_from_json(stored.read_text())  # one folder, one run: one pick, from its first acquisition
    assert pick.source == "acq_001"
    again = tmp_path / "again"
    r = run_cli(
        "assess", str(exports / "acq_*.pcd"), *args, "--uncertainty", "none", "--plate-pick", stored, "--out", again
    )
    assert r.code == 0, r.err
    assert picks_from_json((again / "plate_picks.json").read_text()).source == "acq_001"  # reused as stored
    stored.write_text("{not json")
    r = run_cli("assess", str(exports / "acq_*.pcd"), *args, "--plate-pick", stored, "--out", tmp_path / "bad")
    assert r.code == 2 and "--plate-pick" in r.err and "not JSON" in r.err and "Traceback" not in r.err
