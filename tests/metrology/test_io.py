"""Cloud I/O: round trips for every format, every bad-file case raises CloudReadError."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from metrology.io import Cloud, CloudReadError, CloudWriteError, UnitsWarning, read_cloud, write_cloud

FORMATS = [".pcd", ".ply", ".xyz", ".pts", ".npy"]


@pytest.fixture
def points():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(500, 3)) * 100 + [0, 0, 450]
    return p


@pytest.mark.parametrize("ext", FORMATS)
def test_round_trip_is_exact(tmp_path, points, ext):
    path = write_cloud(tmp_path / f"c{ext}", points)
    cloud = read_cloud(path)
    assert isinstance(cloud, Cloud) and cloud.points_mm.dtype == np.float64
    np.testing.assert_array_equal(cloud.points_mm, points)  # f8 binary / 17-digit text: bit exact
    assert len(cloud.sha256) == 64 and cloud.n_nonfinite_dropped == 0


def test_pcd_ascii_and_float32_round_trips(tmp_path, points):
    c = read_cloud(write_cloud(tmp_path / "a.pcd", points, pcd_data="ascii"))
    np.testing.assert_array_equal(c.points_mm, points)
    c32 = read_cloud(write_cloud(tmp_path / "b.pcd", points, dtype="f4"))
    np.testing.assert_array_equal(c32.points_mm, points.astype(np.float32).astype(np.float64))


def test_pcd_bytes_are_the_hand_computed_encoding(tmp_path):
    # the PCD v0.7 header and packed records written by hand, as write_cloud wrote them before it
    # went through _plenometry.pcd_bytes: x y z float64, intensity float32, rgb uint32 0x00RRGGBB
    pts = np.array([[1.5, -2.0, 450.25], [0.1, 0.2, 0.3], [-7.0, 8.0, 1e6]])
    colors = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0], [0.2, 0.4, 0.6]])
    inten = np.array([0.25, 1.0, 0.1])
    rgb = np.clip(np.rint(colors * 255.0), 0, 255).astype(np.uint32)
    head = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity rgb\n"
        "SIZE 8 8 8 4 4\nTYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
        "POINTS 3\nDATA binary\n"
    ).encode("ascii")
    rec = np.empty(3, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("intensity", "<f4"), ("rgb", "<u4")])
    rec["x"], rec["y"], rec["z"] = pts.T
    rec["intensity"] = inten
    rec["rgb"] = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
    path = write_cloud(tmp_path / "k.pcd", Cloud(pts, colors=colors, intensity=inten))
    assert path.read_bytes() == head + rec.tobytes()
    # float32 ascii without extras: the header's SIZE/TYPE follow; each row holds the f4 values as
    # the doubles they are, in decimals no longer than repr's (the shortest that read back exactly)
    path = write_cloud(tmp_path / "a.pcd", pts, dtype="f4", pcd_data="ascii")
    head = (
        head.replace(b"x y z intensity rgb", b"x y z").replace(b"8 8 8 4 4", b"4 4 4").replace(b"F F F F U", b"F F F")
    )
    head = head.replace(b"1 1 1 1 1", b"1 1 1").replace(b"DATA binary", b"DATA ascii")
    data = path.read_bytes()
    assert data.startswith(head) and data.endswith(b"\n")
    rows = [ln.split(b" ") for ln in data[len(head) :].splitlines()]
    for toks, r in zip(rows, pts.astype("<f4"), strict=True):
        values = [v.item() for v in r]
        assert [float(t) for t in toks] == values
        assert all(len(t) <= len(repr(v)) for t, v in zip(toks, values))


def test_colours_and_intensity_survive(tmp_path, points):
    rng = np.random.default_rng(1)
    colors = rng.integers(0, 256, (500, 3)) / 255.0
    inten = rng.uniform(0, 1, 500).astype(np.float32).astype(np.float64)
    src = Cloud(points, colors=colors, intensity=inten)
    for ext in (".pcd", ".ply", ".pts"):
        c = read_cloud(write_cloud(tmp_path / f"k{ext}", src))
        np.testing.assert_allclose(c.colors, colors, atol=1e-12)  # 8-bit colours are exact
        np.testing.assert_allclose(c.intensity, inten, rtol=1e-7)  # intensity stored as float32


def test_open3d_written_files_read_back(tmp_path, points):
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    # open3d writes float32 for PCD (1e-4 mm at 500 mm), ~6 digits for ascii PLY, float64 binary PLY
    for name, kw, atol in [
        ("comp.pcd", {"compressed": True}, 1e-4),
        ("asc.ply", {"write_ascii": True}, 1e-3),
        ("bin.ply", {}, 1e-9),
    ]:
        o3d.io.write_point_cloud(str(tmp_path / name), pc, **kw)
        c = read_cloud(tmp_path / name)
        np.testing.assert_allclose(c.points_mm, points, atol=atol)


def test_nan_rows_dropped_and_counted(tmp_path, points):
    p = points.copy()
    p[[3, 7], 1] = np.nan
    p[11, 2] = np.inf
    for ext in FORMATS:
        c = read_cloud(write_cloud(tmp_path / f"n{ext}", p))
        assert c.n_nonfinite_dropped == 3 and len(c) == 497


def test_metres_warning_with_evidence_and_units_conversion(tmp_path, points):
    path = write_cloud(tmp_path / "m.npy", points / 1000.0)
    with pytest.warns(UnitsWarning, match="spans only"):
        read_cloud(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = read_cloud(path, units="m")
    # m -> mm is one multiplication by 1000: at most one rounding
    np.testing.assert_allclose(c.points_mm, points, rtol=1e-15)


def _bad(tmp_path, name, payload: bytes):
    p = tmp_path / name
    p.write_bytes(payload)
    return p


def _pcd_header(n, data="ascii", fields="x y z"):
    k = len(fields.split())
    return (
        f"VERSION 0.7\nFIELDS {fields}\nSIZE {' '.join(['4'] * k)}\nTYPE {' '.join(['F'] * k)}\n"
        f"COUNT {' '.join(['1'] * k)}\nWIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA {data}\n"
    ).encode()


@pytest.mark.parametrize(
    "name,payload,reason",
    [
        ("e.pcd", b"", "empty"),
        ("e.ply", b"", "empty"),
        ("e.xyz", b"", "empty"),
        ("h.pcd", b"VERSION 0.7\nFIELDS x y z\n", "no DATA"),
        ("a.pcd", _pcd_header(3) + b"1 2 3\n4 5 6\n", "POINTS 3 but the ascii data has 2"),
        ("t.pcd", _pcd_header(3, "binary") + np.zeros(8, "<f4").tobytes(), "truncated"),
        ("x.pcd", _pcd_header(3, "binary") + np.zeros(7, "<f4").tobytes(), "truncated"),
        ("c.pcd", _pcd_header(2, "binary_compressed") + b"\x05\x00", "truncated"),
        ("w.pcd", _pcd_header(2, "ascii", "x y") + b"1 2\n3 4\n", "no 'z' field"),
        ("s.pcd", _pcd_header(1) + b"1 2 abc\n", "non-numeric"),
        (
            "p.ply",
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n1 2 3\n",
            "3 vertices but the ascii data has 1",
        ),
        (
            "q.ply",
            b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n" + np.zeros(6, "<f4").tobytes(),
            "truncated",
        ),
        ("r.ply", b"not a ply", "magic"),
        ("n.xyz", b"1 2 3\n4 five 6\n", "non-numeric value at line 2"),
        ("k.xyz", b"1 2 3\n4 5\n", "line 2 has 2 values"),
        ("m.pts", b"3\n1 2 3\n4 5 6\n", "count line says 3 points but 2"),
        # a short row among nan rows: pandas' NaN fill must not pass for the file's own nan
        ("j.xyz", b"nan nan nan\n1 2 3\n4 5\n6 7 8\n", "line 3 has 2 values"),
        ("l.xyz", b"1 2 3\n4 5 6 7\n", "line 2 has 4 values"),
        ("i.pcd", _pcd_header(3) + b"nan nan nan\n1 2\n3 4 5\n", "data row 2 has 2 values"),
        ("o.xyz", b"1 2 3\n4 NA 6\n", "non-numeric value at line 2"),
        ("z.npy", b"\x93NUMPY garbage", "not a readable NPY"),
        ("u.npy", None, "NPY must hold"),
    ],
)
def test_bad_files_raise_cloud_read_error_naming_file_and_reason(tmp_path, name, payload, reason):
    if payload is None:
        path = tmp_path / name
        np.save(path, np.zeros((4, 2)))
    else:
        path = _bad(tmp_path, name, payload)
    with pytest.raises(CloudReadError, match=reason) as exc:
        read_cloud(path)
    assert str(path) in str(exc.value)


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(CloudReadError, match="file not found"):
        read_cloud(tmp_path / "nope.pcd")
    with pytest.raises(CloudReadError, match="unknown cloud format"):
        read_cloud(_bad(tmp_path, "x.stl", b"solid"))
    assert issubclass(CloudReadError, ValueError)


def test_write_refuses_overwrite_and_is_atomic(tmp_path, points):
    path = write_cloud(tmp_path / "o.pcd", points)
    before = path.read_bytes()
    with pytest.raises(CloudWriteError, match="exists"):
        write_cloud(path, points[:10])
    assert path.read_bytes() == before
    write_cloud(path, points[:10], overwrite=True)
    assert len(read_cloud(path)) == 10
    assert [p.name for p in tmp_path.iterdir()] == ["o.pcd"]  # no temp files left behind
    with pytest.raises(CloudWriteError, match=r"shape \(N, 3\)"):
        write_cloud(tmp_path / "bad.npy", np.zeros((3, 2)))


def _lzf_pcd(n: int, stream: bytes) -> bytes:
    size = np.array([len(stream), n * 12], dtype="<u4").tobytes()
    return _pcd_header(n, "binary_compressed") + size + stream


@pytest.mark.parametrize(
    ("stream", "reason"),
    [
        (b"\x20\x05", "corrupt"),  # a back reference before the first byte
        (b"\x1f\x00\x00", "corrupt"),  # a literal run of 32 bytes with 2 present
        (b"\x0b" + bytes(12), "decompressed 12 bytes, header needs 24"),  # stream ends early
    ],
)
def test_corrupt_lzf_streams_are_typed_errors_naming_the_file(tmp_path, stream, reason):
    path = tmp_path / "bad.pcd"
    path.write_bytes(_lzf_pcd(2, stream))
    with pytest.raises(CloudReadError, match=reason) as info:
        read_cloud(path)
    assert "bad.pcd" in str(info.value)


def test_large_open3d_compressed_pcd_equals_the_points(tmp_path):
    import open3d as o3d

    rng = np.random.default_rng(4)
    pts = rng.normal(0.0, 100.0, (200_000, 3))  # > 1 MB compressed: once read by Open3D, now by the decoder
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    o3d.io.write_point_cloud(str(tmp_path / "big.pcd"), pc, compressed=True)
    got = read_cloud(tmp_path / "big.pcd").points_mm
    # Open3D writes float32 coordinates: equal to the float32-rounded input
    np.testing.assert_array_equal(got, pts.astype(np.float32).astype(np.float64))


def test_text_readers_parse_every_layout_the_exact_way(tmp_path):
    """Separators, blank lines, leading spaces, count lines, comments and nan cells: the byte-level
    fast path and the line-by-line parser give the same points."""
    rng = np.random.default_rng(3)
    p = rng.normal(size=(40, 3)) * 100
    p[5] = np.nan
    rows = [" ".join(repr(float(v)) for v in r) for r in p]
    expected = p[np.isfinite(p).all(axis=1)]
    layouts = {
        "plain.xyz": "\n".join(rows) + "\n",
        "commas.xyz": "\n".join(r.replace(" ", ",") for r in rows),
        "semis.txt": "\n".join(r.replace(" ", "; ") for r in rows),
        "blank.xyz": "\n\n".join("   " + r.replace(" ", "\t") for r in rows) + "\n\n",
        "comment.xyz": "# scanner export\n" + "\n".join(rows),  # the exact path
        "count.pts": f"{len(rows)}\n" + "\n".join(rows),
    }
    for name, text in layouts.items():
        path = tmp_path / name
        path.write_text(text)
        np.testing.assert_array_equal(read_cloud(path).points_mm, expected, err_msg=name)


def test_organised_ascii_pcd_with_nan_pixels_reads_as_the_binary_one(tmp_path, points):
    p = points.copy()
    p[::7] = np.nan  # pixels without depth, as an organised camera frame has them
    a = read_cloud(write_cloud(tmp_path / "a.pcd", p, pcd_data="ascii"))
    b = read_cloud(write_cloud(tmp_path / "b.pcd", p))
    np.testing.assert_array_equal(a.points_mm, b.points_mm)
    assert a.n_nonfinite_dropped == b.n_nonfinite_dropped == len(p[::7])


def test_ascii_ply_vertices_equal_plyfiles_reading(tmp_path):
    import io

    from plyfile import PlyData

    rng = np.random.default_rng(4)
    xyz = (rng.normal(size=(300, 3)) * 100).astype(np.float32)
    rgb = rng.integers(0, 256, size=(300, 3))
    header = (
        "ply\nformat ascii 1.0\nelement vertex 300\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 2\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    rows = "".join(f"{a!r} {b!r} {c!r} {r} {g} {bl}\n" for (a, b, c), (r, g, bl) in zip(xyz.tolist(), rgb.tolist()))
    data = (header + rows + "3 0 1 2\n3 2 3 4\n").encode()
    path = tmp_path / "v.ply"
    path.write_bytes(data)
    cloud = read_cloud(path)
    ref = PlyData.read(io.BytesIO(data))["vertex"].data
    np.testing.assert_array_equal(cloud.points_mm, np.column_stack([ref["x"], ref["y"], ref["z"]]).astype(np.float64))
    np.testing.assert_allclose(
        cloud.colors, np.column_stack([ref["red"], ref["green"], ref["blue"]]) / 255.0, rtol=1e-12
    )
    short = data.replace(rows.splitlines()[7].encode() + b"\n", b"1 2 3\n")
    bad = tmp_path / "s.ply"
    bad.write_bytes(short)
    with pytest.raises(CloudReadError, match=str(bad)):
        read_cloud(bad)
