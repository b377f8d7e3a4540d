"""Reading through a memory map of the file (PCD, NPY, binary PLY) gives what reading its bytes gives."""

from __future__ import annotations

import mmap

import numpy as np
import pytest

import metrology.io.registry as registry
from metrology.io import CloudReadError, read_cloud, write_cloud
from metrology.io.registry import _file_data


@pytest.fixture
def points():
    p = np.random.default_rng(1).normal(size=(2_000, 3)) * 100 + [0, 0, 450]
    p[::97] = np.nan  # dropped rows are counted the same way on both paths
    return p


def _open3d_file(path, points, binary: bool = True, compressed: bool = False):
    """A file as another tool writes it (Open3D: PLY, LZF-compressed PCD), with colours."""
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[np.isfinite(points).all(axis=1)]))
    pc.colors = o3d.utility.Vector3dVector(np.random.default_rng(2).random((len(pc.points), 3)))
    o3d.io.write_point_cloud(str(path), pc, write_ascii=not binary, compressed=compressed)
    return path


@pytest.mark.parametrize("case", ["pcd binary", "pcd binary_compressed", "pcd ascii", "npy", "ply binary", "ply ascii"])
def test_mapped_read_equals_the_bytes_read(tmp_path, points, monkeypatch, case):
    if case == "pcd binary_compressed":
        path = _open3d_file(tmp_path / "c.pcd", points, compressed=True)
    elif case.startswith("pcd"):
        path = write_cloud(tmp_path / "c.pcd", points, pcd_data=case.split()[1])
    elif case == "npy":
        path = write_cloud(tmp_path / "c.npy", points)
    else:
        path = _open3d_file(tmp_path / "c.ply", points, binary=case == "ply binary")
    assert isinstance(_file_data(path, path.suffix[1:]), mmap.mmap)  # the map is what the reader gets
    mapped = read_cloud(path)
    monkeypatch.setattr(registry, "_USE_MMAP", False)
    plain = read_cloud(path)
    np.testing.assert_array_equal(mapped.points_mm, plain.points_mm)
    assert mapped.sha256 == plain.sha256 and mapped.n_nonfinite_dropped == plain.n_nonfinite_dropped
    if plain.colors is not None:
        np.testing.assert_array_equal(mapped.colors, plain.colors)
    if "ply" not in case and "compressed" not in case:  # our writers keep every finite row bit for bit
        np.testing.assert_array_equal(plain.points_mm, points[np.isfinite(points).all(axis=1)])


def test_mapped_npy_refuses_truncation_and_pickles(tmp_path, points):
    path = write_cloud(tmp_path / "c.npy", points)
    cut = tmp_path / "cut.npy"
    cut.write_bytes(path.read_bytes()[:-8])
    with pytest.raises(CloudReadError, match="NPY data truncated"):
        read_cloud(cut)
    obj = tmp_path / "obj.npy"
    np.save(obj, np.array([{"x": 1}, None], dtype=object), allow_pickle=True)
    with pytest.raises(CloudReadError, match="Python objects"):
        read_cloud(obj)


def test_an_empty_file_is_not_mapped_and_is_refused(tmp_path):
    empty = tmp_path / "e.pcd"
    empty.write_bytes(b"")
    assert _file_data(empty, "pcd") == b""  # mmap cannot map 0 bytes: the plain read
    with pytest.raises(CloudReadError, match="empty"):
        read_cloud(empty)
