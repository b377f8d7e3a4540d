"""Issue 17 §3: long inputs run with progress and an estimate, or are refused up front with the limit named."""

from __future__ import annotations

import numpy as np
import pytest

from targets import BoardSpec


def _grid_board(n: int) -> BoardSpec:
    """An n x n board of 2 mm blocks, 1 mm apart, heights 1..5 mm (a stress case, not the thesis board)."""
    return BoardSpec(
        plate_size_x_mm=n * 3.0 + 10.0,
        plate_size_y_mm=n * 3.0 + 10.0,
        plate_thickness_mm=3.0,
        block_size_mm=2.0,
        gap_mm=1.0,
        row_profile_mm=tuple(float(1 + i % 5) for i in range(n)),
        column_profile_mm=tuple(float(i % 3) for i in range(n)),
    )


def _stl_volume_mm3(data: bytes) -> tuple[float, int]:
    """Enclosed volume of a binary STL by the divergence theorem, and its triangle count."""
    n = int(np.frombuffer(data[80:84], "<u4")[0])
    rec = np.frombuffer(data[84:], dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")], count=n)
    v = rec["v"].astype(np.float64)
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0), n


def test_a_large_board_stl_is_written_from_the_exact_mesh_with_progress(tmp_path, run_cli):
    spec = _grid_board(25)  # 625 blocks: above MESH_STL_BLOCKS, seconds to mesh
    spec.to_toml(tmp_path / "big.toml")
    r = run_cli("board", "--spec", tmp_path / "big.toml", "--out", tmp_path / "big.stl")
    assert r.code == 0, r
    assert "board: 625 blocks: computing the exact mesh (estimate" in r.err  # progress, with an estimate
    assert "board: writing" in r.err and "triangles done in" in r.err
    volume, n = _stl_volume_mm3((tmp_path / "big.stl").read_bytes())
    from targets import board_truth

    # float32 vertices of a 85 mm board: 4e-6 mm each; the volume is good to ~1e-5 relative
    assert volume == pytest.approx(board_truth(spec).volume_mm3, rel=1e-5)
    assert n == len(board_truth(spec).triangles)


def test_a_300_by_300_block_solid_is_refused_up_front_with_the_limit(tmp_path, run_cli):
    _grid_board(300).to_toml(tmp_path / "huge.toml")
    r = run_cli("board", "--spec", tmp_path / "huge.toml", "--out", tmp_path / "huge.step")
    assert r.code == 2 and "90000 blocks" in r.err and "limit is 1600 blocks" in r.err, r
    assert "days" in r.err and "Traceback" not in r.err  # the estimate says why
    assert not (tmp_path / "huge.step").exists()


def test_calibrate_refuses_1e5_poses_up_front_with_the_limit(tmp_path, run_cli):
    import pandas as pd

    n = 100_000  # one dot per pose is enough to count them
    pd.DataFrame(
        {"pose": np.arange(n), "point": 0, "x_px": 500.0, "y_px": 400.0, "v": 3.0, "grid_x_mm": 0.0, "grid_y_mm": 0.0}
    ).to_csv(tmp_path / "obs.csv", index=False)
    assert run_cli("camera", "--write-spec", tmp_path / "cam.toml").code == 0
    r = run_cli("calibrate", tmp_path / "obs.csv", "--camera", tmp_path / "cam.toml", "--out", tmp_path / "c.toml")
    assert r.code == 2 and "holds 100000 poses; the limit is 2000" in r.err and "h and" in r.err, r
    assert not (tmp_path / "c.toml").exists()


def test_calibrate_tells_what_it_fits_and_how_long_it_should_take(tmp_path, run_cli, monkeypatch):
    import reports.cli.camera as camera_cli

    monkeypatch.setattr(camera_cli, "PROGRESS_POSES", 3)  # the threshold, lowered so a small fit shows it
    assert run_cli("simulate-observations", tmp_path / "obs.csv", "--poses", "5", "--seed", "2").code == 0
    assert run_cli("camera", "--write-spec", tmp_path / "cam.toml").code == 0
    r = run_cli("calibrate", tmp_path / "obs.csv", "--camera", tmp_path / "cam.toml", "--out", tmp_path / "c.toml")
    assert r.code == 0, r
    assert "calibrate: fitting 5 poses (estimate" in r.err and "calibrated" in r.out
