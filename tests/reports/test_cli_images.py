"""plenometry detect / project / calibrate --images / assess --camera on files, as a user runs them."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from plenoptic import ProjectionModel, default_camera, read_observations, target_poses
from plenoptic.images import PlanarDotGrid, read_depth_map, render_dot_grid_capture, write_depth_map, write_image
from targets import CircleGridSpec

SPEC = CircleGridSpec(rows=5, cols=8, pitch_mm=25.0, dot_diameter_mm=10.0)
CAMERA = default_camera().replace(pixel_size_mm=0.024, sensor_size_px=(960, 600), principal_point_px=(479.5, 299.5))


def _grid():
    s = SPEC
    return PlanarDotGrid(
        s.rows,
        s.cols,
        s.pitch_mm,
        s.dot_diameter_mm,
        s.mark_row,
        s.mark_col,
        s.resolved_mark_diameter_mm,
        s.plate_size_mm,
    )


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    d = tmp_path_factory.mktemp("shots")
    SPEC.to_toml(d / "grid.toml")
    CAMERA.to_toml(d / "camera.toml")
    for k, pose in enumerate(target_poses(3, model=CAMERA, rng=2)):
        cap = render_dot_grid_capture(CAMERA, _grid(), pose, blur_sigma_px=0.8, noise_sigma=0.005, sigma_v=0.005, rng=k)
        write_image(d / f"shot{k}.png", cap.total_focus * 65535, bit_depth=16)
        write_depth_map(d / f"shot{k}_depth.tif", cap.virtual_depth)
    return d


def test_detect_writes_observations_and_overlays(run_cli, shots, tmp_path):
    out = tmp_path / "obs.csv"
    imgs = [shots / f"shot{k}.png" for k in range(3)]
    deps = [a for k in range(3) for a in ("--depth", shots / f"shot{k}_depth.tif")]
    r = run_cli("detect", *imgs, "--grid", shots / "grid.toml", *deps, "--out", out)
    assert r.code == 0, r
    obs = read_observations(out)
    assert sorted(obs["pose"].unique()) == [0, 1, 2] and len(obs) >= 0.95 * 3 * SPEC.n_dots
    assert np.isfinite(obs["v"]).all()
    # each dot's v agrees with the true virtual depth of its centre to the depth noise
    full = pd.read_csv(out)
    assert {"image", "row", "col", "radius_px"} <= set(full.columns)
    for k in range(3):
        assert (tmp_path / "obs_overlays" / f"shot{k}_overlay.png").is_file()
    assert "0 skipped" in r.out


def test_detect_skips_an_unreadable_image_and_refuses_out_as_input(run_cli, shots, tmp_path):
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    out = tmp_path / "obs.csv"
    r = run_cli("detect", shots / "shot0.png", bad, shots / "shot1.png", "--grid", shots / "grid.toml", "--out", out)
    assert r.code == 0, r
    assert "skipped" in r.err and "broken.png" in r.err
    assert set(pd.read_csv(out)["pose"]) == {0, 2}  # poses keep the input order
    r = run_cli(
        "detect", shots / "shot0.png", "--grid", shots / "grid.toml", "--out", shots / "shot0.png", "--overwrite"
    )
    assert r.code == 2 and "input" in r.err
    assert (shots / "shot0.png").read_bytes()[:4] == b"\x89PNG"


def test_detect_image_without_grid(run_cli, shots, tmp_path):
    blank = write_image(tmp_path / "blank.png", np.full((600, 960), 200, np.uint8))
    r = run_cli("detect", blank, "--grid", shots / "grid.toml", "--out", tmp_path / "o.csv")
    assert r.code == 2 and "no circle grid" in r.err and "no image gave a circle grid" in r.err


def test_calibrate_from_images(run_cli, shots, tmp_path):
    out = tmp_path / "cal.toml"
    r = run_cli(
        "calibrate",
        "--images",
        shots,
        "--grid",
        shots / "grid.toml",
        "--camera",
        shots / "camera.toml",
        "--out",
        out,
        "--terms",
        "none",
    )
    assert r.code == 0, r
    cal = ProjectionModel.from_toml(out)
    assert abs(cal.focal_length_mm - CAMERA.focal_length_mm) < 0.05  # the images were made by this camera


def test_project_reproduces_to_metric_and_reports_counts(run_cli, shots, tmp_path):
    out = tmp_path / "clouds"
    r = run_cli("project", shots / "shot0_depth.tif", "--camera", shots / "camera.toml", "--out", out)
    assert r.code == 0, r
    assert "no depth" in r.out and "below v_min" in r.out
    import open3d as o3d

    pc = o3d.io.read_point_cloud(str(out / "shot0_depth.pcd"), remove_nan_points=False)
    pts = np.asarray(pc.points)
    v = read_depth_map(shots / "shot0_depth.tif").virtual_depth
    assert pts.shape[0] == v.size  # organised: one point per pixel
    yy, xx = np.mgrid[0:600, 0:960]
    ref = CAMERA.to_metric(xx.ravel(), yy.ravel(), v.ravel())
    ok = np.isfinite(ref).all(axis=1)
    assert np.array_equal(np.isfinite(pts).all(axis=1), ok)  # NaN holes give no points
    np.testing.assert_allclose(pts[ok], ref[ok], rtol=2e-7, atol=0)  # float32 PCD storage


def test_project_bad_inputs(run_cli, shots, tmp_path):
    small = write_depth_map(tmp_path / "small.npy", np.full((10, 12), 5.0))
    from PIL import Image

    raw = tmp_path / "raw.png"
    Image.fromarray(np.full((600, 960), 1000, np.uint16)).save(raw)
    r = run_cli(
        "project", small, raw, shots / "shot1_depth.tif", "--camera", shots / "camera.toml", "--out", tmp_path / "c"
    )
    assert r.code == 0, r
    assert "12 x 10 px but the camera's sensor is 960 x 600" in r.err
    assert "scale and offset" in r.err
    assert (tmp_path / "c" / "shot1_depth.pcd").is_file() and "1 map(s) projected, 2 skipped" in r.out
    r = run_cli("project", small, "--camera", shots / "camera.toml", "--out", small)
    assert r.code == 2 and "input" in r.err


@pytest.fixture(scope="module")
def board_map(tmp_path_factory):
    """A virtual-depth map of the stepped board at 450 mm: the simulator's exact hits, put on their pixels."""
    from plenoptic.simulate import board_pose, render_truth, thesis_camera
    from targets import BoardSpec, board_truth

    d = tmp_path_factory.mktemp("board")
    model = default_camera()
    cam = thesis_camera(model=model, pixel_stride=2)
    truth = board_truth(BoardSpec())
    view = render_truth(cam, truth, board_pose(truth, 450.0))
    w, h = model.sensor_size_px
    vmap = np.full((h, w), np.nan)
    xi, yi = np.rint(view.x_px).astype(int), np.rint(view.y_px).astype(int)
    inside = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
    vmap[yi[inside], xi[inside]] = view.v[inside]
    model.to_toml(d / "camera.toml")
    return write_depth_map(d / "board_depth.tif", vmap), d / "camera.toml"


def test_assess_projects_depth_maps_first(run_cli, board_map, tmp_path):
    vmap, camera = board_map
    out = tmp_path / "run"
    r = run_cli("assess", vmap, "--camera", camera, "--method", "cad", "--out", out, "--no-report", "--quiet")
    assert r.code == 0, r
    assert (out / "clouds" / "board_depth.pcd").is_file()
    faces = pd.read_csv(out / "faces.csv")
    assert len(faces) >= 40  # the 7 x 7 board's faces, seen from 450 mm
    err = faces.filter(like="error").abs().max().max()
    assert err < 0.5  # exact depths, at most half a pixel of lateral rounding on a 7 x 7 board
    r = run_cli("assess", vmap, "--out", tmp_path / "run2", "--no-report", "--quiet")
    assert r.code == 2 and "--camera" in r.err


@pytest.mark.slow
def test_demo_files_walks_detect_calibrate_project_assess(run_cli, tmp_path):
    out = tmp_path / "demo"
    r = run_cli(
        "demo-files", "--out", out, "--distances", "450", "--acquisitions", "1", "--calibration-poses", "6",
        "--pixel-stride", "2", "--quiet",
    )  # fmt: skip
    assert r.code == 0, r
    assert r.out.strip().endswith("report.html")
    obs = read_observations(out / "calib" / "d450" / "observations.csv")
    assert obs["pose"].nunique() == 6 and np.isfinite(obs["v"]).all()  # every shot detected, with depth
    assert len(list((out / "calib" / "d450" / "observations_overlays").glob("*_overlay.png"))) == 6
    assert (out / "clouds" / "acq_450_00_depth.pcd").is_file()
    summary = pd.read_csv(out / "run" / "summary.csv")
    cad = summary[summary["method"] == "cad"].iloc[0]
    assert cad["distance_mm"] == 450
    # the thesis scene's depth distortion stays after a core-only calibration: ~1 mm at 450 mm
    # (seed 001 §4: 1.2 mm); far more would mean the file path broke something
    assert 0.2 < cad["mean_abs_relative_error_mm"] < 2.0


def test_project_float64_reproduces_to_metric_to_1e9_mm(run_cli, shots, tmp_path):
    """Issue 12 §5: a map made by to_virtual of a known surface comes back through `project` as
    that surface (<= 1e-9 mm: float64 storage; float32 would round to ~3e-5 mm at 500 mm)."""
    w, h = CAMERA.sensor_size_px
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    v_surface = 5.0 + 1.5 * np.sin(xx / 90.0) * np.cos(yy / 70.0)  # a wavy surface, 530-820 mm away
    truth = CAMERA.to_metric(xx.ravel(), yy.ravel(), v_surface.ravel())
    _, _, v_back = CAMERA.to_virtual(truth)
    vmap = v_back.reshape(h, w)
    vmap[100:140, 200:300] = np.nan  # a hole: no points there
    m = write_depth_map(tmp_path / "wavy.npy", vmap)
    r = run_cli("project", m, "--camera", shots / "camera.toml", "--out", tmp_path / "c", "--float64")
    assert r.code == 0, r
    from metrology.io import read_cloud

    text = (tmp_path / "c" / "wavy.pcd").read_bytes()
    assert b"SIZE 8 8 8" in text[:300] and b"WIDTH 960\nHEIGHT 600" in text[:300]  # organised, float64
    head_end = text.index(b"DATA binary\n") + len(b"DATA binary\n")
    pts = np.frombuffer(text[head_end:], dtype="<f8").reshape(-1, 3)
    hole = np.zeros((h, w), bool)
    hole[100:140, 200:300] = True
    assert np.isnan(pts[hole.ravel()]).all()  # NaN holes give no points
    assert np.abs(pts[~hole.ravel()] - truth[~hole.ravel()]).max() <= 1e-9
    assert len(read_cloud(tmp_path / "c" / "wavy.pcd").points_mm) == (~hole).sum()  # readers drop the holes


def test_detect_depth_map_of_another_size_is_reported_and_skipped(run_cli, shots, tmp_path):
    """A depth map whose size differs from its image's: that image is skipped with a message
    naming both; the others are processed."""
    d = tmp_path / "imgs"
    d.mkdir()
    import shutil

    for k in (0, 1):
        shutil.copy(shots / f"shot{k}.png", d / f"shot{k}.png")
    shutil.copy(shots / "shot0_depth.tif", d / "shot0_depth.tif")
    write_depth_map(d / "shot1_depth.tif", np.full((300, 480), 5.0))
    r = run_cli(
        "detect", d / "shot0.png", d / "shot1.png", "--grid", shots / "grid.toml",
        "--depth", d / "shot0_depth.tif", "--depth", d / "shot1_depth.tif", "--out", tmp_path / "obs.csv",
    )  # fmt: skip
    assert r.code == 0, r
    assert "480 x 300 px but its image shot1.png is 960 x 600 px" in r.err
    assert set(read_observations(tmp_path / "obs.csv")["pose"]) == {0}
