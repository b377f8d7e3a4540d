"""Cloud readers against Open3D's reader on the same files (issue 16).

A 307 200-point organised frame (640 × 480, x y z float32 + packed rgb, 2 % NaN rows, the size
of a camera export) is written as PCD binary, PCD ascii and binary_compressed (by Open3D, so the
LZF stream is not our own encoder's), PLY binary and ascii (by Open3D) and XYZ text. Each file is read alternately by
``metrology.io.read_cloud`` and ``open3d.io.read_point_cloud`` (7 times each, interleaved, so a
load change on this shared machine hits both); the figure is the median of the per-pair
ratios. Goal (issue 16): ≤ 1.5 × Open3D for every format, PCD ascii (written by Open3D) included;
the writers likewise (``write_cloud`` against ``open3d.io.write_point_cloud`` on the frame's
finite points; text in the shortest decimal that reads back exactly, Open3D's in fixed digits).

Memory map (issue 16): 5-million-point float64 clouds as PCD binary, NPY and PLY binary, read
with the file memory-mapped (the default for these formats) and with its bytes read into
memory first (``registry._USE_MMAP = False``), interleaved; time (median of the per-pair
ratios) and the resident high-water mark above the level before the read (Linux VmHWM reset).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _memory import peak_extra_bytes  # noqa: E402

import metrology.io.registry as registry  # noqa: E402
from metrology.io import read_cloud, write_cloud  # noqa: E402

GOAL = 1.5


def _frame(rng) -> tuple[np.ndarray, np.ndarray]:
    h, w = 480, 640
    v, u = np.mgrid[0:h, 0:w]
    z = 450.0 + 5.0 * np.sin(u / 40.0) + rng.normal(0, 0.3, (h, w))
    pts = np.column_stack([(u.ravel() - w / 2) * z.ravel() / 800.0, (v.ravel() - h / 2) * z.ravel() / 800.0, z.ravel()])
    pts[rng.random(pts.shape[0]) < 0.02] = np.nan
    rgb = rng.random((pts.shape[0], 3))
    return pts, rgb


def _ratio(path: Path, repeat: int = 7) -> tuple[float, float, float]:
    import open3d as o3d

    read_cloud(path)  # warm-up: numba cache, imports, page cache
    o3d.io.read_point_cloud(str(path))
    ours, theirs, ratios = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        read_cloud(path)
        t1 = time.perf_counter()
        o3d.io.read_point_cloud(str(path), remove_nan_points=True)
        t2 = time.perf_counter()
        ours.append(t1 - t0)
        theirs.append(t2 - t1)
        ratios.append((t1 - t0) / (t2 - t1))
    return statistics.median(ours), statistics.median(theirs), statistics.median(ratios)


def _write_ratio(d: Path, pc, pts: np.ndarray, ext: str, ours_kw: dict, theirs_kw: dict, repeat: int = 5):
    """(ours s, open3d s, median ratio) of writing the same points, interleaved."""
    import open3d as o3d

    ours, theirs, ratios = [], [], []
    for k in range(repeat + 1):
        t0 = time.perf_counter()
        write_cloud(d / f"w_ours{ext}", pts, overwrite=True, **ours_kw)
        t1 = time.perf_counter()
        o3d.io.write_point_cloud(str(d / f"w_o3d{ext}"), pc, **theirs_kw)
        t2 = time.perf_counter()
        if k:  # the first round warms imports and the page cache
            ours.append(t1 - t0)
            theirs.append(t2 - t1)
            ratios.append((t1 - t0) / (t2 - t1))
    return statistics.median(ours), statistics.median(theirs), statistics.median(ratios)


def _writer_rows(pts: np.ndarray) -> list:
    import open3d as o3d

    finite = pts[np.isfinite(pts).all(axis=1)]
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(finite))
    cases = [
        ("pcd binary (float64)", ".pcd", {}, {}),
        ("pcd ascii (float64)", ".pcd", {"pcd_data": "ascii"}, {"write_ascii": True}),
        ("ply binary (float64)", ".ply", {}, {}),
        ("xyz text", ".xyz", {}, {}),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        return [(name, *_write_ratio(Path(tmp), pc, finite, ext, kw, okw)) for name, ext, kw, okw in cases]


def _mapped_vs_bytes(path: Path, repeat: int = 5) -> tuple[float, float, float, int | None, int | None]:
    """(mapped s, bytes s, median ratio mapped/bytes, peak extra mapped, peak extra bytes)."""
    ratios, t_map, t_bytes = [], [], []
    read_cloud(path)  # warm-up: page cache, numba
    for _ in range(repeat):
        for use, acc in ((True, t_map), (False, t_bytes)):
            registry._USE_MMAP = use
            t0 = time.perf_counter()
            read_cloud(path)
            acc.append(time.perf_counter() - t0)
        ratios.append(t_map[-1] / t_bytes[-1])
    registry._USE_MMAP = True
    _, peak_map = peak_extra_bytes(lambda: read_cloud(path))
    registry._USE_MMAP = False
    _, peak_bytes = peak_extra_bytes(lambda: read_cloud(path))
    registry._USE_MMAP = True
    return statistics.median(t_map), statistics.median(t_bytes), statistics.median(ratios), peak_map, peak_bytes


def _mb(v) -> str:
    return f"{v / 1e6:.0f}" if v is not None else "n/a"


def _memory_map_rows(rng) -> list:
    import open3d as o3d

    n = 5_000_000
    pts = rng.normal(size=(n, 3)) * 50.0 + [0.0, 0.0, 450.0]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        files = {
            "pcd binary (float64)": write_cloud(d / "big.pcd", pts),
            "npy (float64)": write_cloud(d / "big.npy", pts),
        }
        ply = d / "big.ply"
        o3d.io.write_point_cloud(str(ply), o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts)))
        files["ply binary (open3d, float64)"] = ply
        for name, path in files.items():
            rows.append((name, path.stat().st_size, *_mapped_vs_bytes(path)))
    return rows


def main() -> int:
    import open3d as o3d

    warnings.simplefilter("ignore")
    rng = np.random.default_rng(0)
    pts, rgb = _frame(rng)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        pc.colors = o3d.utility.Vector3dVector(rgb)
        files = {}
        files["pcd binary (float32)"] = d / "b.pcd"
        write_cloud(files["pcd binary (float32)"], pts, dtype="f4")
        files["pcd ascii (open3d)"] = d / "a.pcd"
        o3d.io.write_point_cloud(str(files["pcd ascii (open3d)"]), pc, write_ascii=True)
        files["pcd binary_compressed (open3d)"] = d / "c.pcd"
        o3d.io.write_point_cloud(str(files["pcd binary_compressed (open3d)"]), pc, compressed=True)
        files["pcd binary with rgb (open3d)"] = d / "rgb.pcd"
        o3d.io.write_point_cloud(str(files["pcd binary with rgb (open3d)"]), pc)
        files["ply binary (open3d)"] = d / "b.ply"
        o3d.io.write_point_cloud(str(files["ply binary (open3d)"]), pc)
        files["ply ascii (open3d)"] = d / "a.ply"
        o3d.io.write_point_cloud(str(files["ply ascii (open3d)"]), pc, write_ascii=True)
        files["xyz text"] = d / "t.xyz"
        write_cloud(files["xyz text"], pts[np.isfinite(pts).all(axis=1)])
        for name, path in files.items():
            ours, theirs, q = _ratio(path)
            n = read_cloud(path).points_mm.shape[0]
            rows.append((name, n, ours, theirs, q))
    print(f"{'file (307 200-point frame)':34s} {'points':>8s} {'ours ms':>8s} {'open3d ms':>9s} {'ratio':>6s} goal")
    for name, n, ours, theirs, q in rows:
        goal = f"<= {GOAL} x {'met' if q <= GOAL else 'MISSED'}"
        print(f"{name:34s} {n:8d} {ours * 1e3:8.1f} {theirs * 1e3:9.1f} {q:6.2f} {goal}")
    print()
    print(f"{'writer (the same frame, finite)':34s} {'ours ms':>8s} {'open3d ms':>9s} {'ratio':>6s} goal")
    for name, ours, theirs, q in _writer_rows(pts):
        print(
            f"{name:34s} {ours * 1e3:8.1f} {theirs * 1e3:9.1f} {q:6.2f} <= {GOAL} x {'met' if q <= GOAL else 'MISSED'}"
        )
    print()
    print(
        f"{'memory map (5 M points)':30s} {'file MB':>8s} {'mapped ms':>10s} {'bytes ms':>9s} {'ratio':>6s} "
        f"{'peak MB mapped':>15s} {'peak MB bytes':>14s}"
    )
    for name, size, t_map, t_bytes, q, pk_map, pk_bytes in _memory_map_rows(rng):
        print(
            f"{name:30s} {size / 1e6:8.0f} {t_map * 1e3:10.1f} {t_bytes * 1e3:9.1f} {q:6.2f} "
            f"{_mb(pk_map):>15s} {_mb(pk_bytes):>14s}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
