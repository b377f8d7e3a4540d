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


@pytest.mark.parametrize("mapped", [True, False])
@pytest.mark.parametrize("byte_order", ["<", ">"])
@pytest.mark.parametrize("before", [None, "fixed", "list"])
def test_binary_ply_is_viewed_by_numpy_and_equals_plyfiles_read(tmp_path, monkeypatch, byte_order, before, mapped):
    from plyfile import PlyData, PlyElement

    import metrology.io.ply as ply

    rng = np.random.default_rng(3)
    v = np.empty(500, dtype=[("x", byte_order + "f8"), ("y", byte_order + "f4"), ("z", byte_order + "f8"),
                             ("intensity", byte_order + "u2")])  # fmt: skip
    v["x"], v["y"], v["z"] = (rng.normal(size=(3, 500)) * 50 + [[0], [0], [450]]).astype(np.float64)
    v["intensity"] = rng.integers(0, 60000, 500)
    elements = [PlyElement.describe(v, "vertex")]
    if before == "fixed":  # an element of fixed-size records ahead of the vertices: its size is skipped
        elements.insert(0, PlyElement.describe(np.zeros(7, dtype=[("a", "i4"), ("b", "f8")]), "camera"))
    elif before == "list":  # variable-size records ahead: the offset is unknown, plyfile reads
        lists = np.empty(3, dtype=[("idx", object)])
        lists["idx"] = [np.arange(k + 1, dtype=np.int32) for k in range(3)]
        elements.insert(0, PlyElement.describe(lists, "group", val_types={"idx": "i4"}))
    faces = np.array([([0, 1, 2],), ([2, 3, 4],)], dtype=[("vertex_indices", "i4", (3,))])
    elements.append(PlyElement.describe(faces, "face"))  # records after the vertices do not matter
    path = tmp_path / "c.ply"
    PlyData(elements, byte_order=byte_order).write(str(path))
    expected = PlyData.read(str(path))["vertex"].data  # plyfile's own reading of the file
    calls = []
    real = ply._read_plyfile
    monkeypatch.setattr(ply, "_read_plyfile", lambda *a, **k: calls.append(1) or real(*a, **k))
    monkeypatch.setattr(registry, "_USE_MMAP", mapped)
    c = read_cloud(path)
    assert len(calls) == (1 if before == "list" else 0)  # plyfile only behind list records
    np.testing.assert_array_equal(c.points_mm, np.column_stack([expected["x"], expected["y"], expected["z"]]))
    np.testing.assert_array_equal(c.intensity, expected["intensity"].astype(np.float64))
