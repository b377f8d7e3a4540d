"""The demo's file path (reports.workflows.file_demo.demo_files): the camera's files, then the
commands a user runs on them, checked file by file against what the simulator knows."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # one demo distance end to end (~20 s; longer on a loaded machine)

SIGMA_PX = 0.3  # the per-dot displacement put into the calibration shots (px)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from plenoptic import THESIS_SCENE, thesis_camera
    from reports.workflows.file_demo import demo_files
    from targets import BoardSpec, board_truth

    out = tmp_path_factory.mktemp("files")
    camera = thesis_camera(pixel_stride=4)
    spec = BoardSpec()
    scene = {**THESIS_SCENE, "calibration_poses": 5}
    res = demo_files(
        camera, board_truth(spec), spec, scene, out, **_RUN, workers=2,
    )  # fmt: skip
    return out, res, camera


#: the module's run: one distance, two acquisitions (split over two worker processes)
_RUN = dict(
    distances_mm=(450.0,), acquisitions=2, seed=7, calibration_sigma_px=lambda d: SIGMA_PX,
    conditions=lambda d: {"setup_id": f"s{d:g}"},
)  # fmt: skip


def test_every_file_a_user_would_have_is_written(run):
    out, res, _ = run
    cal = out / "calibration" / "d450mm"
    assert sorted(p.name for p in cal.glob("shot_*.tif")) == sorted(
        [f"shot_{k:02d}.tif" for k in range(5)] + [f"shot_{k:02d}_depth.tif" for k in range(5)]
    )
    for name in ("observations.csv", "camera.toml", "camera_nominal.toml"):
        assert (cal / name).is_file(), name
    assert [p.name for p in res.files] == ["d450mm_001.pcd", "d450mm_002.pcd"]
    assert [p.name for p in res.depth_maps] == ["d450mm_001.tif", "d450mm_002.tif"]
    assert (out / "maps" / "d450mm_001_total_focus.png").is_file()
    man = json.loads((out / "acquisitions" / "manifest.json").read_text())
    e = {a["file"]: a for a in man["acquisitions"]}["d450mm_001.pcd"]
    # what assess reads per file: distance, run and the recorded conditions
    assert e["distance_mm"] == 450.0 and e["run"] == "d450mm" and e["conditions"] == {"setup_id": "s450"}
    assert e["counts"]["projection"]["ok"] > 10_000 and len(e["sha256"]) == 64


def test_detection_finds_the_drawn_dots_and_the_calibration_sees_the_displacement(run):
    _, res, _ = run
    det = res.detection
    assert (det["status"] == "ok").all() and (det["dots"] == 60).all()
    # detection alone: well under the 0.05 px of issue 12 at this contrast
    assert det["centre_rms_px"].max() < 0.05
    # against the nominal grid: the drawn per-dot displacement, N(0, sigma) per axis -> rms sigma*sqrt(2);
    # 60 dots per shot give the rms to ~10 %, the local-scale conversion (tilt ignored) adds a few %
    ratio = det["centre_vs_grid_rms_px"] / (SIGMA_PX * np.sqrt(2))
    assert ratio.between(0.75, 1.25).all(), ratio.tolist()


def test_the_calibration_from_files_recovers_the_camera(run):
    _, res, camera = run
    cal = res.calibrations[450.0]
    assert cal.mode == "calibrated" and cal.parameters["source"] == "files"
    true = camera.model
    # core-only calibration of a lens with depth distortion: the core parameters absorb some of it,
    # so they land near, not on, the truth (the nominal start was 2-5 % off)
    for name, rel in (("focal_length_mm", 0.01), ("mla_sensor_distance_mm", 0.05), ("focus_distance_mm", 0.02)):
        assert abs(getattr(cal.model, name) / getattr(true, name) - 1) < rel, name
    assert 0 < cal.quality["mean_distance_mm"] < 1.0


def test_the_clouds_are_the_maps_projected_with_the_calibration(run):
    from metrology.io import read_cloud
    from plenoptic import ProjectionModel, cloud_from_depth_map, read_depth_map

    out, res, camera = run
    model = ProjectionModel.from_toml(out / "calibration" / "d450mm" / "camera.toml")
    vmap = read_depth_map(res.depth_maps[0]).virtual_depth
    ref = cloud_from_depth_map(model, vmap, pixel_stride=camera.pixel_stride).valid_points()[0]
    pts = read_cloud(res.files[0]).points_mm
    assert pts.shape == ref.shape
    np.testing.assert_allclose(pts, ref, rtol=2e-7, atol=0)  # float32 PCD storage
    # the map holds the board through the TRUE optics: with the true model the points lie on the board
    true_pts = cloud_from_depth_map(camera.model, vmap, pixel_stride=camera.pixel_stride).valid_points()[0]
    z = true_pts[:, 2]
    assert 400 < np.median(z) < 460  # plate top at 450 mm, steps up to ~40 mm closer


def test_a_true_calibration_skips_the_shots_and_projects_with_the_true_model(tmp_path):
    from plenoptic import THESIS_SCENE, ProjectionModel, thesis_camera
    from reports.workflows.file_demo import demo_files
    from targets import BoardSpec, board_truth

    camera = thesis_camera(pixel_stride=8)
    spec = BoardSpec()
    res = demo_files(
        camera, board_truth(spec), spec, dict(THESIS_SCENE), tmp_path, distances_mm=(600.0,), acquisitions=1,
        seed=1, calibration_sigma_px=lambda d: 0.2, conditions=lambda d: {}, calibration_mode="true",
    )  # fmt: skip
    assert not list((tmp_path / "calibration" / "d600mm").glob("shot_*")) and res.detection.empty
    assert ProjectionModel.from_toml(tmp_path / "calibration" / "d600mm" / "camera.toml") == camera.model
    assert res.calibrations[600.0].mode == "true" and len(res.files) == 1


def test_the_files_are_those_of_the_run_in_one_process(run, tmp_path):
    from plenoptic import THESIS_SCENE
    from reports.workflows.file_demo import demo_files
    from targets import BoardSpec, board_truth

    out, res, camera = run
    spec = BoardSpec()
    scene = {**THESIS_SCENE, "calibration_poses": 5}
    alone = demo_files(camera, board_truth(spec), spec, scene, tmp_path, **_RUN, workers=1)
    assert [p.name for p in alone.files] == [p.name for p in res.files]
    written = sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file())
    assert written == sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    # every file byte for byte; the two that name their folder, once that path is replaced
    for rel in written:
        a, b = (out / rel).read_bytes(), (tmp_path / rel).read_bytes()
        if rel.name in ("manifest.json", "camera.toml"):
            a, b = a.replace(str(out).encode(), b"OUT"), b.replace(str(tmp_path).encode(), b"OUT")
        assert a == b, rel


def test_a_saved_view_carries_the_contrast_field_the_workers_would_compute(tmp_path):
    from plenoptic import board_pose, render_truth, thesis_camera
    from reports.workflows.file_demo import _load_view, _save_view
    from targets import board_truth

    camera = thesis_camera(pixel_stride=16)
    truth = board_truth()
    view = render_truth(camera, truth, board_pose(truth, 450.0))
    texture = (camera.dropout_scale_mm, 12345)
    folder = _save_view(view, tmp_path / "view", texture)
    loaded = _load_view(folder)
    fresh = render_truth(camera, truth, board_pose(truth, 450.0))  # its own cache: computed anew
    np.testing.assert_array_equal(loaded.contrast(*texture), fresh.contrast(*texture))
    np.testing.assert_array_equal(loaded.v, view.v)
    with pytest.raises(ValueError, match="field_values"):
        fresh.preload_contrast(*texture, np.zeros(3))


def test_distances_are_taken_as_their_calibrations_finish():
    import threading
    from concurrent.futures import ThreadPoolExecutor

    from reports.workflows.file_demo import _in_completion_order

    gates = {k: threading.Event() for k in range(3)}
    with ThreadPoolExecutor(max_workers=3) as ex:
        futs = {k: ex.submit(gates[k].wait, 10) for k in range(3)}
        order = _in_completion_order(futs)
        gates[2].set()
        assert next(order) == 2  # the last distance calibrated first is not kept waiting
        gates[0].set()
        assert next(order) == 0
        gates[1].set()
        assert list(order) == [1]
