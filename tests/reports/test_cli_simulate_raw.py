"""``plenometry simulate --fidelity raw``: the analytic path's files plus raw, XML, vdepth, total focus."""

from __future__ import annotations

import json

import numpy as np
import pytest

from plenoptic import r12_like_camera, write_raw_camera


@pytest.fixture(scope="module")
def small_camera(tmp_path_factory):
    """The R12-like optics on a 480 x 400 px sensor (sees ~75 x 62 mm of the board at 750 mm)."""
    return write_raw_camera(tmp_path_factory.mktemp("cam") / "small.toml", r12_like_camera(sensor_size_px=(480, 400)))


@pytest.fixture(scope="module")
def raw_run(small_camera, tmp_path_factory):
    from reports.cli import main

    out = tmp_path_factory.mktemp("raw") / "exports"
    args = ["simulate", "--fidelity", "raw", "--camera", str(small_camera), "--distance-mm", "750", "--count", "2"]
    assert main([*args, "--pixel-stride", "2", "--rays-per-pixel", "4", "--out", str(out), "--quiet"]) == 0
    return out


def test_raw_fidelity_writes_the_analytic_files_and_what_the_camera_recorded(raw_run):
    names = {p.name for p in raw_run.iterdir()}
    for k in ("001", "002"):
        assert {f"acq_{k}.pcd", f"acq_{k}_raw.png", f"acq_{k}_vdepth.tiff", f"acq_{k}_totalfocus.png"} <= names
    assert {"acq_calib.xml", "acq_camera.toml", "manifest.json"} <= names
    m = json.loads((raw_run / "manifest.json").read_text())
    run = m["runs"]["acq"]
    assert run["fidelity"] == "raw" and run["raw"]["rays_per_pixel"] == 4
    assert run["calibration"]["mode"] == "true"  # auto at raw fidelity: no fitted calibration noise
    seeds = [a["seed"] for a in m["acquisitions"]]
    assert seeds[0] != seeds[1]  # fresh sensor noise per shot


def test_raw_fidelity_files_read_back_and_the_cloud_lies_on_the_board(raw_run):
    import open3d as o3d

    from plenoptic import HoleReason, read_calib_xml, read_depth_map, read_image
    from targets import BoardSpec, board_truth

    raw = read_image(raw_run / "acq_001_raw.png")
    assert raw.shape == (400, 480) and raw.bit_depth == 16 and raw.channels == 1  # the whole sensor, 16-bit mono
    calib = read_calib_xml(raw_run / "acq_calib.xml")
    calib.check_image(raw.shape)  # the XML describes this raw
    vmap = read_depth_map(raw_run / "acq_001_vdepth.tiff").virtual_depth
    assert vmap.shape == (200, 240) and np.isfinite(vmap).mean() > 0.9  # --pixel-stride 2: the map's step
    m = json.loads((raw_run / "manifest.json").read_text())
    e = m["acquisitions"][0]
    assert e["counts"]["n_lenses_ok"] > 0.8 * e["counts"]["n_lenses"]
    assert set(HoleReason.__members__) >= {k.removeprefix("n_lenses_").upper() for k in e["counts"] if "lenses_" in k}
    pts = np.asarray(o3d.io.read_point_cloud(str(raw_run / e["file"])).points)
    bfc = np.array(e["board_from_camera"])
    q = pts @ bfc[:3, :3].T + bfc[:3, 3]
    z, away = board_truth(BoardSpec()).top_z_at(q[:, 0], q[:, 1], wall_margin_mm=3.0)
    err = q[away, 2] - z[away]
    # the estimated surface is the CAD board: median within 1 mm (eq. 2.10 at v ≈ 2.9 and the
    # estimator's σ_v give ~3 mm per point; the median over ~10⁴ points is well inside 1 mm)
    assert away.sum() > 5000 and abs(np.median(err)) < 1.0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--fidelity", "exact"], "--fidelity: expected one of analytic, raw"),
        (["--fidelity", "raw", "--sigma-px", "0.02"], "--sigma-px: an analytic-fidelity setting"),
        (["--fidelity", "raw", "--pose-jitter-mm", "1"], "not supported at --fidelity raw"),
    ],
)
def test_raw_fidelity_user_mistakes_are_one_line_errors(tmp_path, run_cli, extra, message):
    r = run_cli("simulate", "--distance-mm", "750", "--out", tmp_path / "o", "--quiet", *extra)
    assert r.code == 2 and message in r.err and "Traceback" not in r.err
    assert not (tmp_path / "o").exists()  # nothing half-written


def test_raw_fidelity_refuses_a_camera_file_without_mla(tmp_path, run_cli):
    old = r12_like_camera(sensor_size_px=(480, 400)).projection_model().to_toml(tmp_path / "old.toml")
    r = run_cli("simulate", "--fidelity", "raw", "--camera", old, "--distance-mm", "750", "--out", tmp_path / "o")
    assert r.code == 2 and "no [mla] table" in r.err and "Traceback" not in r.err


def test_the_camera_commands_run_on_the_raw_outputs(raw_run, tmp_path, capsys):
    """Issue 12 §4: depth (raw + XML -> virtual depth) and project (map + camera -> cloud) on what
    the raw-fidelity simulator wrote, as on a real camera's files."""
    import open3d as o3d

    from plenoptic import read_depth_map
    from reports.cli import main

    depth_out, clouds = tmp_path / "depth", tmp_path / "clouds"
    raw, xml, cam = raw_run / "acq_001_raw.png", raw_run / "acq_calib.xml", raw_run / "acq_camera.toml"
    assert main(["depth", str(raw), "--calibration", str(xml), "--out", str(depth_out)]) == 0
    # the command's estimate and the simulator's: the same estimator on the same raw
    redone = read_depth_map(next(depth_out.glob("*_vdepth.tif*"))).virtual_depth
    written = read_depth_map(raw_run / "acq_001_vdepth.tiff").virtual_depth
    full = redone if redone.shape == written.shape else redone[::2, ::2]  # the simulator's map at its step
    both = np.isfinite(full) & np.isfinite(written)
    assert both.mean() > 0.8
    # float32 maps; the estimator is deterministic on a given raw
    assert np.nanmax(np.abs(full[both] - written[both])) < 1e-3
    # project the simulator's map through the camera file: a metric cloud on the board
    assert main(["project", str(raw_run / "acq_001_vdepth.tiff"), "--camera", str(cam), "--out", str(clouds)]) == 0
    pcd = next(clouds.glob("*.pcd"))
    pts = np.asarray(o3d.io.read_point_cloud(str(pcd)).points)
    ref = np.asarray(o3d.io.read_point_cloud(str(raw_run / "acq_001.pcd")).points)
    pts = pts[np.isfinite(pts).all(axis=1)]  # project keeps the organised grid (NaN where no depth)
    # the same map through the same model (the camera file is the simulator's true one) in the same
    # pixel order: the simulator's own export, point for point (both float32 PCDs)
    assert pts.shape == ref.shape and np.abs(pts - ref).max() < 1e-4
