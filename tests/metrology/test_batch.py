"""Batch assessment: files and globs in, faces table out; bad files reported, schedulers agree."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from metrology.batch import BatchError, assess_files, expand_inputs, resolve_methods
from plenoptic.projection import default_camera
from plenoptic.simulate import SimulatedCamera, board_pose, capture, write_acquisitions
from targets import board_truth

N_GOOD = 3
FAST = {"minimum_zone": False}
CONDITIONS = {
    "setup_id": "bench-1",
    "calibration_id": "cal-7",
    "date": "2026-12-16",
}  # the LP flatness is the slowest statistic and not under test here


@pytest.fixture(scope="module")
def truth():
    return board_truth()


@pytest.fixture(scope="module")
def exports(truth, tmp_path_factory):
    """Three noise-free simulated exports at 450 mm plus one corrupt PCD among them."""
    d = tmp_path_factory.mktemp("exports")
    cam = SimulatedCamera(default_camera(), pixel_stride=8)
    bfc = board_pose(truth, 450.0, tilt_x_rad=0.02, tilt_y_rad=-0.015)
    acqs = capture(cam, truth, bfc, count=N_GOOD, calibration=cam.model, rng=0)
    write_acquisitions(
        d, acqs, camera=cam, board_spec=truth.spec, distance_mm=450.0, prefix="d450mm", conditions=CONDITIONS
    )
    (d / "d450mm_002b.pcd").write_bytes(b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nthis is not a point cloud\n\x00\xff")
    return d


@pytest.fixture(scope="module")
def serial(exports, truth):
    """One serial batch over the folder, a glob that matches nothing, and a progress log."""
    seen = []
    res = assess_files(
        [exports, str(exports / "missing_*.pcd")],
        truth,
        methods="cad",
        workers=1,
        assess_options=FAST,
        progress=lambda done, total, path, ok: seen.append((done, total, ok)),
    )
    return res, seen


def test_noise_free_exports_are_measured_to_ten_micrometres(serial, truth):
    res, _ = serial
    assert sorted(res.faces["acquisition"].unique()) == ["d450mm_001", "d450mm_002", "d450mm_003"]
    assert len(res.faces) == N_GOOD * len(truth.faces)
    assert (res.faces["status"] == "ok").all()
    # the bar: the suite is far more accurate than what it measures
    assert res.faces["error_mm"].abs().max() <= 0.01
    # the manifest next to the files supplies the distance and the run's recorded conditions
    assert (res.faces["distance_mm"] == 450.0).all()
    for key, value in CONDITIONS.items():
        assert (res.faces[key] == value).all()
    from metrology.compare import load_run

    assert dict(load_run(res.faces, "r").conditions) == CONDITIONS  # what ISO 5725 compares
    assert set(res.faces.columns) >= {"acquisition", "method", "face", "n", "mean_mm", "std_mm", "truth_mm", "error_mm"}
    assert len(res.acquisitions) == N_GOOD and (res.acquisitions["sha256"].str.len() == 64).all()


def test_poses_are_arrays_and_the_written_text_decodes_to_them(serial, truth):
    import json

    from metrology.batch import pose_json

    res, _ = serial
    assert set(res.poses) == {(a, "cad") for a in res.acquisitions["acquisition"]}
    for _, row in res.acquisitions.iterrows():
        t = res.board_from_camera(row["acquisition"], "cad")
        assert t.shape == (4, 4) and t.dtype == np.float64 and np.array_equal(t[3], [0, 0, 0, 1])
        assert row["board_from_camera"] == pose_json(t)  # the text written is the array's JSON
        assert np.array_equal(np.asarray(json.loads(row["board_from_camera"])), t)  # exact round trip
    with pytest.raises(KeyError, match="no pose for"):
        res.board_from_camera("nope", "cad")


def test_a_corrupt_file_is_reported_and_skipped(serial):
    res, seen = serial
    assert res.n_ok == N_GOOD
    fail = res.failures.set_index("stage")
    assert fail.loc["read", "input"].endswith("d450mm_002b.pcd")
    assert "missing_" in fail.loc["input", "input"]
    # one progress call per file, in order, the bad one flagged
    assert [s[0] for s in seen] == [1, 2, 3, 4] and all(s[1] == 4 for s in seen)
    assert sum(not s[2] for s in seen) == 1


def test_local_processes_and_dask_give_the_serial_answer(exports, truth):
    from distributed import LocalCluster

    files = sorted(exports.glob("d450mm_00?.pcd"))[:2]
    kw = {"methods": "height_lsq", "assess_options": FAST}
    serial = assess_files(files, truth, workers=1, **kw).faces
    procs = assess_files(files, truth, workers=2, **kw).faces
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        dask = assess_files(files, truth, scheduler=cluster.scheduler_address, **kw).faces
    key = ["acquisition", "method", "face"]
    a = serial.sort_values(key).reset_index(drop=True)
    for other in (procs, dask):
        b = other.sort_values(key).reset_index(drop=True)
        pd.testing.assert_frame_equal(a, b)  # same inputs, same seeds: identical results


def test_methods_and_inputs_are_validated(exports, truth, tmp_path):
    assert resolve_methods("all") == ("cad", "tls", "three_point", "height_lsq", "three_face_means", "three_point_each")
    assert resolve_methods("height_lsq, cad") == ("height_lsq", "cad")
    with pytest.raises(BatchError, match="methods"):
        resolve_methods("magic")
    with pytest.raises(BatchError, match="inputs"):
        assess_files([str(tmp_path / "*.pcd")], truth)
    with pytest.raises(BatchError, match="reference_face"):
        assess_files([exports], truth, reference_face="r9c9")
    with pytest.raises(BatchError, match="workers"):
        assess_files([exports], truth, workers=0)
    files, missing = expand_inputs([exports, exports / "d450mm_001.pcd", str(exports / "*.pcd")])
    assert len(files) == N_GOOD + 1 and not missing  # duplicates collapse, the corrupt file is an input


def test_noisy_export_std_matches_the_configured_theory_through_the_pipeline(truth, tmp_path):
    """Through read_cloud + assess: within-face std within 20 % of eq. (2.8)+(2.10) (+ floor)."""
    from plenoptic.simulate import expected_sigma_mm

    cam = SimulatedCamera(default_camera(), sigma_px=0.05, noise_floor_mm=0.3, pixel_stride=6)
    bfc = board_pose(truth, 600.0)
    acqs = capture(cam, truth, bfc, count=1, calibration=cam.model, rng=4)
    write_acquisitions(tmp_path, acqs, camera=cam, prefix="noisy")
    res = assess_files([tmp_path], truth, methods="cad", workers=1, assess_options=FAST)
    faces = res.faces.set_index("face")
    cfb = np.linalg.inv(bfc)
    ratios = []
    for f in truth.faces.itertuples(index=False):
        a = float((cfb @ [f.centroid_x_mm, f.centroid_y_mm, f.z_mm, 1.0])[2])  # face distance from the lens
        ratios.append(faces.loc[f.face, "std_mm"] / expected_sigma_mm(cam, a)[0])
    ratios = np.array(ratios)
    assert np.all(np.abs(ratios - 1.0) < 0.2), ratios  # the brief's bar, every face
    assert abs(np.median(ratios) - 1.0) < 0.08  # and centred (a few hundred points per face)


def test_three_point_picks_once_per_run_and_reuses_the_pick(exports, truth):
    from metrology import PlatePick

    res = assess_files([exports], truth, methods="three_point,three_point_each", workers=1, assess_options=FAST)
    assert len(res.plate_picks) == 1  # one folder, one manifest run: one pick
    (pick,) = res.plate_picks.values()
    assert pick.source == "d450mm_001"  # the run's first acquisition, as the thesis did
    acq = res.acquisitions.set_index(["acquisition", "method"])
    for label in ("d450mm_001", "d450mm_002", "d450mm_003"):
        assert acq.loc[(label, "three_point"), "diag_plane_pick"] == "run (from d450mm_001)"
        assert acq.loc[(label, "three_point_each"), "diag_plane_pick"] == "acquisition"
    # a stored pick is reused as given (here a deliberately different plane: the tilt follows it)
    p = pick.points_camera_mm.copy()
    p[0, 2] += 5.0  # a 5 mm error on one picked point tilts the plane by ~ 5 / 150 rad
    stored = PlatePick(p, 0, "stored")
    res2 = assess_files(
        [exports], truth, methods="three_point", workers=1, assess_options={**FAST, "plate_pick": stored}
    )
    assert set(res2.acquisitions["diag_plane_pick"]) == {"run (from stored)"}
    z_axis = res2.board_from_camera("d450mm_002", "three_point")[2, :3]
    assert abs(abs(float(z_axis @ stored.normal_camera)) - 1.0) < 1e-12
    with pytest.raises(BatchError, match="plate_pick"):
        assess_files([exports], truth, methods="three_point", workers=1, assess_options={"plate_pick": "pick.json"})


def test_the_runs_picks_on_workers_equal_the_serial_ones_and_fall_back_past_a_refusing_file(exports, truth, tmp_path):
    # two runs (two folders); run "a" begins with a corrupt file, so its pick must come from its
    # second file, exactly as the serial picks do, while run "b" picks its first
    from concurrent.futures import ProcessPoolExecutor

    from _plenometry.processes import worker_context
    from metrology.batch import _run_picks

    files, labels = [], []
    for run, names in (("a", ["d450mm_002b", "d450mm_002", "d450mm_003"]), ("b", ["d450mm_003", "d450mm_001"])):
        (tmp_path / run).mkdir()
        for name in names:
            dst = tmp_path / run / f"{name}.pcd"
            dst.write_bytes((exports / f"{name}.pcd").read_bytes())
            files.append(dst)
            labels.append(f"{run}/{name}")
    serial = _run_picks(files, labels, {}, truth, FAST)
    with ProcessPoolExecutor(2, mp_context=worker_context()) as pool:
        pooled = _run_picks(files, labels, {}, truth, FAST, pool.submit)
    assert serial[1] == pooled[1] == {}  # every run got a pick
    assert {k: p.source for k, p in serial[0].items()} == {k: p.source for k, p in pooled[0].items()}
    assert sorted(p.source for p in pooled[0].values()) == ["a/d450mm_002", "b/d450mm_003"]
    for key, pick in serial[0].items():
        np.testing.assert_array_equal(pooled[0][key].points_camera_mm, pick.points_camera_mm)
