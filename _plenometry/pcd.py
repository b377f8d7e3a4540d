"""Encoding of point clouds as PCD v0.7 (the Point Cloud Library's format), written once.

Reading lives in :mod:`metrology.io`; both the simulator (:mod:`plenoptic`) and metrology write
through :func:`pcd_bytes`, so a file written by one is the file the other writes.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["pcd_bytes", "pcd_header"]

_PCD_TYPE = {"f": "F", "u": "U", "i": "I"}


def pcd_bytes(
    points_mm: np.ndarray,
    *,
    dtype: str = "f4",
    extra: Mapping[str, np.ndarray] | None = None,
    data: str = "binary",
    width: int | None = None,
    height: int = 1,
) -> bytes:
    """Return a PCD v0.7 file holding ``points_mm`` and optional per-point fields.

    Parameters
    ----------
    points_mm : ndarray, shape (N, 3)
        x y z in mm.
    dtype : {"f4", "f8"}
        Coordinate type (``f8`` keeps round trips exact).
    extra : mapping of name -> ndarray (N,), optional
        More fields in order (``intensity`` float32, packed ``rgb`` uint32, ...); each array's
        dtype is written as is.
    data : {"binary", "ascii"}
        The DATA section's encoding.
    width, height : int
        Organised clouds: ``width * height == N`` (default: unorganised, ``width = N``).
    """
    pts = np.asarray(points_mm)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points_mm: expected shape (N, 3), got {pts.shape}")
    if dtype not in ("f4", "f8"):
        raise ValueError(f"dtype: expected 'f4' or 'f8', got {dtype!r}")
    if data not in ("binary", "ascii"):
        raise ValueError(f"data: expected 'binary' or 'ascii', got {data!r}")
    n = pts.shape[0]
    width = n if width is None else int(width)
    if width * int(height) != n:
        raise ValueError(f"width, height: expected width * height == {n} points, got {width} * {height}")
    if not extra and data == "binary":  # x y z alone: the (N, 3) array's bytes are the records (4x faster)
        head = _header(n, width, int(height), [(c, np.dtype("<" + dtype)) for c in "xyz"], data)
        return b"".join([head, np.ascontiguousarray(pts, dtype="<" + dtype).reshape(-1).view(np.uint8).data])
    columns: list[tuple[str, np.ndarray]] = [
        ("x", pts[:, 0].astype("<" + dtype)),
        ("y", pts[:, 1].astype("<" + dtype)),
        ("z", pts[:, 2].astype("<" + dtype)),
    ]
    for name, values in (extra or {}).items():
        values = np.asarray(values)
        if values.shape != (n,):
            raise ValueError(f"extra[{name!r}]: expected shape ({n},), got {values.shape}")
        columns.append((name, values.astype(values.dtype.newbyteorder("<"))))
    rec = np.empty(n, dtype=np.dtype([(name, col.dtype) for name, col in columns]))
    for name, col in columns:
        rec[name] = col
    head = _header(n, width, int(height), [(name, col.dtype) for name, col in columns], data)
    if data == "binary":
        return head + rec.tobytes()
    return head + _ascii_rows(rec)


def _ascii_rows(rec: np.ndarray) -> bytes:
    """The records as text rows, each value the shortest decimal that reads back to the same double.

    pyarrow's CSV writer (C++, double-conversion's shortest round trip): Python's ``repr`` per
    value cost 4.5 x Open3D's ascii PCD writer.
    """
    import io

    import pyarrow as pa
    import pyarrow.csv as pa_csv

    # float32 fields as the doubles they are, so the text reads back to the same value in float64
    # too (a reader need not know to round to float32; the old repr-of-item rows did the same)
    table = pa.table(
        {
            name: np.ascontiguousarray(rec[name], dtype=np.float64 if rec.dtype[name].kind == "f" else None)
            for name in rec.dtype.names
        }
    )
    buf = io.BytesIO()
    options = pa_csv.WriteOptions(include_header=False, delimiter=" ", quoting_style="none")
    pa_csv.write_csv(table, buf, write_options=options)
    return buf.getvalue()


def pcd_header(n_points: int, *, dtype: str = "f4", width: int | None = None, height: int = 1) -> bytes:
    """The header of a binary x y z PCD of ``n_points`` (what :func:`pcd_bytes` puts first), for
    writers that stream the points after it in chunks.

    Parameters
    ----------
    n_points : int
    dtype : {"f4", "f8"}
    width, height : int
        As for :func:`pcd_bytes`.
    """
    if dtype not in ("f4", "f8"):
        raise ValueError(f"dtype: expected 'f4' or 'f8', got {dtype!r}")
    n = int(n_points)
    width = n if width is None else int(width)
    if width * int(height) != n:
        raise ValueError(f"width, height: expected width * height == {n} points, got {width} * {height}")
    return _header(n, width, int(height), [(c, np.dtype("<" + dtype)) for c in "xyz"], "binary")


def _header(n: int, width: int, height: int, fields: list[tuple[str, np.dtype]], data: str) -> bytes:
    return (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {' '.join(name for name, _ in fields)}\n"
        f"SIZE {' '.join(str(dt.itemsize) for _, dt in fields)}\n"
        f"TYPE {' '.join(_PCD_TYPE[dt.kind] for _, dt in fields)}\n"
        f"COUNT {' '.join('1' for _ in fields)}\nWIDTH {width}\nHEIGHT {height}\n"
        f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    ).encode("ascii")
