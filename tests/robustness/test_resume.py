"""Issue 17 §3: a batch that is killed resumes without loss; §1: a multi-scan E57 is one acquisition per scan."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reports.cli import main
from reports.workflows.assess import JOURNAL_DIR

REPO = Path(__file__).resolve().parents[2]
# tls: a deterministic method (cad's threaded ICP differs run to run in the 14th digit)
_FAST = ("--workers", "1", "--method", "tls", "--no-minimum-zone", "--uncertainty", "none", "--quiet", "--no-report")


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """Four small noisy exports at 450 mm (one ray every 8 px)."""
    d = tmp_path_factory.mktemp("resume") / "exports"
    args = ["simulate", "--out", str(d), "--distance-mm", "450", "--count", "4", "--pixel-stride", "8"]
    assert main([*args, "--seed", "11", "--quiet"]) == 0
    return d


@pytest.fixture(scope="module")
def uninterrupted(exports, tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "a"
    assert main(["assess", str(exports), "--out", str(out), *_FAST]) == 0
    return out


def _journal_entries(out: Path) -> list[Path]:
    return sorted((out / JOURNAL_DIR).glob("*.pkl")) if (out / JOURNAL_DIR).is_dir() else []


def _killed_run(exports: Path, out: Path, sig: int) -> subprocess.CompletedProcess:
    """``plenometry assess`` in its own process, sent ``sig`` once it has finished one acquisition."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-m", "reports.cli", "assess", str(exports), "--out", str(out), *_FAST]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120.0  # a loaded 2-core machine: one acquisition takes seconds
    while not _journal_entries(out) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_killed_assess_resumes_to_the_tables_of_an_uninterrupted_run(exports, uninterrupted, tmp_path, run_cli, sig):
    out = tmp_path / "a"
    killed = _killed_run(exports, out, sig)
    assert killed.returncode != 0 and "Traceback" not in killed.stderr, killed.stderr
    done = _journal_entries(out)
    assert 1 <= len(done) < 4  # interrupted mid-run, with finished acquisitions on disk
    left = sorted(p.name for p in out.rglob("*") if p.is_file() and p.parent == out)
    assert left == [] and not list(out.rglob("*.tmp"))  # no half-written table, no temp file

    r = run_cli("assess", exports, "--out", out, *_FAST)  # neither --resume nor --overwrite
    assert r.code == 2 and "--resume" in r.err and f"{len(done)} acquisition(s) done" in r.err

    stamps = {p: p.stat().st_mtime_ns for p in done}
    r = run_cli("assess", exports, "--out", out, *_FAST, "--resume")
    assert r.code == 0, r
    assert f"resumed {len(done)} acquisition(s)" in r.out and "assessed 4 acquisition(s)" in r.out
    assert all(p.stat().st_mtime_ns == s for p, s in stamps.items() if p.exists())  # read, not redone
    assert not (out / JOURNAL_DIR).exists()  # gone once the outputs are written
    for name in ("faces.csv", "summary.csv", "failures.csv"):
        assert (out / name).read_bytes() == (uninterrupted / name).read_bytes(), name
    faces = pd.read_csv(out / "faces.csv")
    assert sorted(faces["acquisition"].unique()) == ["acq_001", "acq_002", "acq_003", "acq_004"]
    assert not faces.duplicated(["acquisition", "method", "face"]).any()  # none counted twice


def test_a_journal_entry_of_a_changed_file_is_assessed_again(exports, tmp_path):
    from metrology import assess_files
    from targets import BoardSpec, board_truth

    src = tmp_path / "one.pcd"
    src.write_bytes((exports / "acq_001.pcd").read_bytes())
    journal = tmp_path / "journal"
    truth = board_truth(BoardSpec())
    opts = {"minimum_zone": False}
    first = assess_files([src], truth, methods="tls", workers=1, assess_options=opts, journal=journal)
    assert first.n_resumed == 0 and len(list(journal.glob("*.pkl"))) == 1
    again = assess_files([src], truth, methods="tls", workers=1, assess_options=opts, journal=journal)
    assert again.n_resumed == 1
    pd.testing.assert_frame_equal(again.faces, first.faces)
    src.write_bytes((exports / "acq_002.pcd").read_bytes())  # another cloud under the same name
    changed = assess_files([src], truth, methods="tls", workers=1, assess_options=opts, journal=journal)
    assert changed.n_resumed == 0
    assert not np.allclose(changed.faces["mean_mm"], first.faces["mean_mm"], equal_nan=True)
    other = assess_files([src], truth, methods="height_lsq", workers=1, assess_options=opts, journal=journal)
    assert other.n_resumed == 0 and set(other.faces["method"]) == {"height_lsq"}  # other options: afresh


def test_a_damaged_journal_entry_is_recomputed_not_fatal(exports, tmp_path):
    from metrology import assess_files
    from targets import BoardSpec, board_truth

    journal = tmp_path / "journal"
    truth = board_truth(BoardSpec())
    files = [exports / "acq_001.pcd"]
    first = assess_files(
        files, truth, methods="tls", workers=1, assess_options={"minimum_zone": False}, journal=journal
    )
    (entry,) = sorted(journal.glob("*.pkl"))
    entry.write_bytes(entry.read_bytes()[:100])  # truncated
    again = assess_files(
        files, truth, methods="tls", workers=1, assess_options={"minimum_zone": False}, journal=journal
    )
    assert again.n_resumed == 0
    pd.testing.assert_frame_equal(again.faces, first.faces)


# ------------------------------------------------------------------ multi-scan E57 -> one acquisition per scan
def test_each_scan_of_an_e57_file_is_its_own_acquisition(exports, tmp_path, run_cli):
    pye57 = pytest.importorskip("pye57")
    from metrology import read_cloud

    clouds = [read_cloud(exports / f"acq_00{i}.pcd").points_mm for i in (1, 2)]
    path = tmp_path / "site.e57"
    e = pye57.E57(str(path), mode="w")
    for pts in clouds:  # two scans of one name: the index keeps them apart
        m = pts / 1000.0
        e.write_scan_raw({"cartesianX": m[:, 0], "cartesianY": m[:, 1], "cartesianZ": m[:, 2]}, name="north")
    e.close()
    out = tmp_path / "a"
    r = run_cli("assess", path, exports / "acq_001.pcd", exports / "acq_002.pcd", "--out", out, *_FAST)
    assert r.code == 0 and "assessed 4 acquisition(s)" in r.out, r
    faces = pd.read_csv(out / "faces.csv").set_index(["acquisition", "face"])
    assert sorted(faces.index.get_level_values(0).unique()) == ["acq_001", "acq_002", "site#0:north", "site#1:north"]
    for i, name in ((0, "acq_001"), (1, "acq_002")):
        scan, pcd = faces.loc[f"site#{i}:north"], faces.loc[name]
        assert (scan["path"] == str(path)).all()  # traceable to the file
        # E57 stores the scans in single precision: 0.5 m in float32 is good to 3e-8 m = 3e-5 mm
        np.testing.assert_allclose(scan["mean_mm"], pcd["mean_mm"], atol=1e-4)


def test_the_uncertainty_budget_reads_each_scan_of_an_e57_file(exports, tmp_path, monkeypatch):
    pye57 = pytest.importorskip("pye57")
    import metrology
    from metrology import assess_files, read_cloud
    from reports.workflows.uncertainty import run_uncertainty
    from targets import board_truth

    path = tmp_path / "site.e57"
    e = pye57.E57(str(path), mode="w")
    for i in (1, 2):
        m = read_cloud(exports / f"acq_00{i}.pcd").points_mm / 1000.0
        e.write_scan_raw({"cartesianX": m[:, 0], "cartesianY": m[:, 1], "cartesianZ": m[:, 2]}, name="north")
    e.close()
    truth = board_truth()
    batch = assess_files([path], truth, methods="tls", workers=1, assess_options={"minimum_zone": False})
    assert batch.acquisitions["scan"].tolist() == [0, 1]
    reads = []
    monkeypatch.setattr(metrology, "read_cloud", lambda p, **kw: reads.append(kw.get("scan")) or read_cloud(p, **kw))
    # without the scan the re-read refused the file ("holds 2 scans") and the budget failed
    unc = run_uncertainty(batch, truth, mode="none", rng=0)
    assert sorted(reads) == [0, 1]
    ok = unc.faces[unc.faces["status"] == "ok"]
    assert set(ok["acquisition"]) == {"site#0:north", "site#1:north"}
