"""The tracer's camera in the camera TOML: ``[mla]`` round trip, old files, errors naming the key."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from plenoptic.projection import ProjectionModel
from plenoptic.raw import (
    RawError,
    board_height_field,
    has_mla_table,
    r12_like_camera,
    raw_camera_from_toml,
    write_raw_camera,
)


def test_round_trip_gives_the_same_camera(tmp_path):
    cam = r12_like_camera(sensor_size_px=(640, 480))
    # a fourth-type-like variation: one type in focus up to infinity (TOML writes inf)
    types = list(cam.mla.lens_types)
    types[2] = dataclasses.replace(types[2], depth_range=(types[2].depth_range[0], math.inf))
    cam = cam.replace(mla=dataclasses.replace(cam.mla, lens_types=tuple(types)), name="probe")
    path = write_raw_camera(tmp_path / "probe.toml", cam)
    back = raw_camera_from_toml(path)
    assert back == cam  # every field, lens types included; lens_to_mla from eq. 2.17 equals the builder's
    assert has_mla_table(path)
    with pytest.raises(FileExistsError):
        write_raw_camera(path, cam)


def test_a_file_with_mla_stays_readable_as_a_projection_model_and_old_files_have_none(tmp_path):
    cam = r12_like_camera(sensor_size_px=(640, 480))
    path = write_raw_camera(tmp_path / "cam.toml", cam)
    assert ProjectionModel.from_toml(path) == cam.projection_model()
    old = cam.projection_model().to_toml(tmp_path / "old.toml")
    assert not has_mla_table(old)
    with pytest.raises(RawError, match=r"no \[mla\] table"):
        raw_camera_from_toml(old)


def _edit(tmp_path, old: str, new: str):
    path = write_raw_camera(tmp_path / "cam.toml", r12_like_camera(sensor_size_px=(640, 480)))
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("k1_per_mm2 = 0.0", "k1_per_mm2 = 1e-5", r"\[camera\] k1: the tracer models ideal thin lenses"),
        ("pitch_px = 23.0", "pitch_px = 23.0\nbogus_mm = 1.0", r"unknown key\(s\) in \[mla\]: bogus_mm"),
        ("pitch_px = 23.0", "pitch_px = -23.0", r"\[mla\] diameter_px: expected a finite number > 0"),
        ("focal_length_mm = 0.4", "focal_mm = 0.4", r"lens_type\]\] #1: unknown key\(s\) \['focal_mm'\]"),
        (
            "exit_pupil_diameter_mm = ",
            "# exit_pupil_diameter_mm = ",
            r"missing key\(s\) in \[mla\]: exit_pupil_diameter_mm",
        ),
    ],
)
def test_malformed_mla_tables_name_the_key(tmp_path, old, new, message):
    path = _edit(tmp_path, old, new)
    with pytest.raises(RawError, match=message) as err:
        raw_camera_from_toml(path)
    assert str(path) in str(err.value)


def test_board_height_field_matches_the_cad_truth():
    from targets import BoardSpec, board_truth

    truth = board_truth(BoardSpec())
    f = truth.faces
    blocks = f[["x_min_mm", "x_max_mm", "y_min_mm", "y_max_mm"]].to_numpy(float)
    h, cell = board_height_field((210.0, 210.0), truth.plate_top_z_mm, blocks, f["z_mm"].to_numpy(float))
    assert cell == (1.0, 1.0) and h.shape == (210, 210)  # 4 + 7·28 + 6·1 + 4 mm
    g = np.random.default_rng(0)
    x, y = g.uniform(0, 210, 5000), g.uniform(0, 210, 5000)
    z, away = truth.top_z_at(x, y)  # the CAD's own lookup, independent of the grid
    assert away.sum() > 3000
    np.testing.assert_array_equal(h[y.astype(int), x.astype(int)][away], z[away])
    with pytest.raises(RawError, match="0.05 mm grid"):
        board_height_field((210.0, 210.0), 3.0, [[4.0, 32.03, 4.0, 32.0]], [10.0])
