"""The reader/writer registry and the public entry points :func:`read_cloud`, :func:`write_cloud`.

:data:`CLOUD_FORMATS` maps a file suffix to a format kind and :data:`FORMATS` maps a kind to its
:class:`CloudFormat` (reader and writer). A reader takes ``(path, data)`` — the file's bytes, or for
:data:`MAPPED_FORMATS` a read-only :class:`mmap.mmap` of it (sliceable, ``find``, buffer) — and returns a dict
of columns (``x, y, z`` and optionally ``red, green, blue`` / ``rgb`` / ``intensity``); a writer
takes ``(points_mm (N, 3) float64, rgb (N, 3) uint8 or None, intensity (N,) or None, *, dtype,
pcd_data)`` and returns the file's bytes, which :func:`_plenometry.atomic_write_bytes` writes.
"""

from __future__ import annotations

import hashlib
import mmap
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from _plenometry import atomic_write_bytes

from .cloud import Cloud, CloudReadError, CloudWriteError, UnitsWarning, read_error
from .e57 import read_e57, read_e57_scans, write_e57
from .las import read_las, write_las
from .npy import read_npy, write_npy
from .pcd import read_pcd, write_pcd
from .ply import read_ply, write_ply
from .text import read_pts, read_xyz, write_pts, write_xyz

__all__ = ["CLOUD_FORMATS", "FORMATS", "MAPPED_FORMATS", "CloudFormat", "read_cloud", "read_e57_clouds", "write_cloud"]


@dataclass(frozen=True)
class CloudFormat:
    """How one format kind is read and written (see the module docstring for the signatures)."""

    reader: Callable[[Path, bytes], dict]
    writer: Callable[..., bytes]


#: File suffix (lower case) -> format kind.
CLOUD_FORMATS = {
    ".pcd": "pcd",
    ".ply": "ply",
    ".xyz": "xyz",
    ".pts": "pts",
    ".txt": "xyz",
    ".npy": "npy",
    ".las": "las",
    ".laz": "las",
    ".e57": "e57",
}
#: Format kind -> its reader and writer.
FORMATS = {
    "pcd": CloudFormat(read_pcd, write_pcd),
    "ply": CloudFormat(read_ply, write_ply),
    "xyz": CloudFormat(read_xyz, write_xyz),
    "pts": CloudFormat(read_pts, write_pts),
    "npy": CloudFormat(read_npy, write_npy),
    "las": CloudFormat(read_las, write_las),
    "e57": CloudFormat(read_e57, write_e57),
}
#: Length units a file may be in -> mm per unit (``us_ft``: the US survey foot, 1200/3937 m).
_UNIT_TO_MM = {"mm": 1.0, "m": 1000.0, "cm": 10.0, "um": 1e-3, "in": 25.4, "ft": 304.8, "us_ft": 1.2e6 / 3937.0}


def _colors_from(cols: dict, n: int):
    for names in (("red", "green", "blue"), ("r", "g", "b")):
        if all(k in cols for k in names):
            c = np.column_stack([np.asarray(cols[k], dtype=np.float64) for k in names])
            if c.size and c.max() > 1.0:
                c = c / 255.0
            return c
    packed = "rgb" if "rgb" in cols else ("rgba" if "rgba" in cols else None)
    if packed is not None:  # PCL packs rgb(a) as the 32 bits 0xAARRGGBB of a float or uint
        v = np.asarray(cols[packed])
        u = v.view(np.uint32) if v.dtype.itemsize == 4 else v.astype(np.float32).view(np.uint32)
        return np.column_stack([(u >> 16) & 255, (u >> 8) & 255, u & 255]).astype(np.float64) / 255.0
    return None


_GATHER: list = []


def _gather_kernel():
    """numba: x, y, z columns (any dtype) -> finite rows as float64 (M, 3), row mask, span."""
    if _GATHER:
        return _GATHER[0]
    import numba

    @numba.njit(cache=True, nogil=True)
    def kernel(x, y, z, out, mask, lo, hi):
        m = 0
        for i in range(x.shape[0]):
            a = np.float64(x[i])
            b = np.float64(y[i])
            c = np.float64(z[i])
            ok = np.isfinite(a) and np.isfinite(b) and np.isfinite(c)
            mask[i] = ok
            if ok:
                out[m, 0] = a
                out[m, 1] = b
                out[m, 2] = c
                lo[0] = min(lo[0], a)
                lo[1] = min(lo[1], b)
                lo[2] = min(lo[2], c)
                hi[0] = max(hi[0], a)
                hi[1] = max(hi[1], b)
                hi[2] = max(hi[2], c)
                m += 1
        return m

    _GATHER.append(kernel)
    return kernel


def _native(values: np.ndarray) -> np.ndarray:
    return values if values.dtype.isnative else values.astype(values.dtype.newbyteorder("="))


def _finite_points(cols: dict) -> tuple[np.ndarray, np.ndarray, float]:
    """One pass over the x, y, z columns: finite rows (float64, C order), their mask, the span."""
    # numba reads raw memory: big-endian columns (PLY, PCD from other machines) become native first
    x, y, z = (_native(np.asarray(cols[k]).reshape(-1)) for k in ("x", "y", "z"))
    n = x.shape[0]
    out = np.empty((n, 3))
    mask = np.empty(n, dtype=np.bool_)
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    m = _gather_kernel()(x, y, z, out, mask, lo, hi)
    span = float((hi - lo).max()) if m else 0.0
    return out[:m], mask, span


#: Formats whose readers take a memory map of the file: they parse the header from it and view
#: the binary data in place (PCD binary, NPY, binary PLY; plyfile maps a PLY whose vertices
#: follow list records), so the file is not copied into a bytes object first. The others read
#: the bytes.
MAPPED_FORMATS = frozenset({"pcd", "npy", "ply"})
#: Switch for the benchmark (bench_io measures reading with and without the map).
_USE_MMAP = True


def _file_data(p: Path, kind: str):
    """The file's contents: a read-only memory map for :data:`MAPPED_FORMATS`, else its bytes.

    Pages are read from the page cache as the reader touches them and no copy of the file is
    made; an empty file (which cannot be mapped) or a file system without mmap falls back to a
    plain read.
    """
    if _USE_MMAP and kind in MAPPED_FORMATS:
        with p.open("rb") as fh:
            try:
                return mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
            except (ValueError, OSError):
                pass
    return p.read_bytes()


def _check_file(path, units: str | None) -> tuple[Path, str, bytes]:
    if units is not None and units not in _UNIT_TO_MM:
        raise CloudReadError(f"units: expected one of {sorted(_UNIT_TO_MM)}, got {units!r}")
    p = Path(path)
    kind = CLOUD_FORMATS.get(p.suffix.lower())
    if kind is None:
        raise read_error(p, f"unknown cloud format {p.suffix!r} (known: {sorted(CLOUD_FORMATS)})")
    if not p.exists():
        raise read_error(p, "file not found")
    if not p.is_file():
        raise read_error(p, "not a regular file")
    data = _file_data(p, kind)
    if len(data) == 0:
        raise read_error(p, "file is empty")
    return p, kind, data


def read_cloud(path, units: str | None = None, *, warn_units: bool = True, scan: int | None = None) -> Cloud:
    """Read a point cloud file; points in mm.

    Parameters
    ----------
    path : str or Path
        ``.pcd``, ``.ply``, ``.xyz``/``.txt``, ``.pts``, ``.npy``, ``.las``/``.laz`` or ``.e57``.
    units : {"mm", "m", "cm", "um", "in", "ft", "us_ft"}, optional
        Unit of the coordinates in the file. Default: the format's own where it states one
        (E57: metres by the standard; LAS/LAZ: metres by convention), else mm.
    warn_units : bool
        Emit :class:`UnitsWarning` when mm applies and the data look like metres.
    scan : int, optional
        E57 only: the scan (0-based) of a file holding several (:func:`read_e57_clouds` reads all).

    Returns
    -------
    Cloud

    Raises
    ------
    CloudReadError
        Missing, empty, truncated, non-numeric or inconsistent file (message names the file).
    """
    p, kind, data = _check_file(path, units)
    if kind == "e57":
        cols = read_e57(p, data, scan=scan)
    elif scan is not None:
        raise CloudReadError(f"scan: only E57 files hold several scans, not {p.suffix!r}")
    else:
        cols = FORMATS[kind].reader(p, data)
    return _to_cloud(p, kind, data, cols, units, warn_units)


def read_e57_clouds(path, units: str | None = None) -> list[Cloud]:
    """Every scan of an E57 file as its own :class:`Cloud` (one acquisition each), in mm.

    Parameters
    ----------
    path : path-like
        The E57 file.
    units : str, optional
        Override of the file's own unit (E57 stores metres).
    """
    p, kind, data = _check_file(path, units)
    if kind != "e57":
        raise read_error(p, "read_e57_clouds: not an .e57 file")
    return [_to_cloud(p, kind, data, cols, units, False) for cols in read_e57_scans(p, data)]


def _to_cloud(p: Path, kind: str, data: bytes, cols: dict, units: str | None, warn_units: bool) -> Cloud:
    """Columns (with the readers' ``_units``, ``_valid``, ``_sensor_origin`` notes) -> Cloud."""
    cols = dict(cols)
    file_units = cols.pop("_units", None)
    valid = cols.pop("_valid", None)
    origin = cols.pop("_sensor_origin", None)
    units = units or file_units or "mm"
    for k in ("x", "y", "z"):
        if k not in cols:
            raise read_error(p, f"the file has no '{k}' coordinate (has {sorted(cols)})")
    pts, finite, span = _finite_points(cols)
    n0 = finite.shape[0]
    if n0 == 0:
        raise read_error(p, "the file holds 0 points")
    colors = _colors_from(cols, n0)
    intensity = None
    for k in ("intensity", "scalar_intensity", "i"):
        if k in cols:
            # a copy: a float64 column may be a view of the file's memory map
            intensity = np.array(cols[k], dtype=np.float64).reshape(-1)
            break
    n_bad = int(n0 - pts.shape[0])
    keep = finite
    n_invalid = 0
    if valid is not None:
        valid = np.asarray(valid, dtype=bool).reshape(-1)
        n_invalid = int(np.count_nonzero(~valid & finite))
        if n_invalid:
            keep = finite & valid
            pts = pts[valid[finite]]
            span = float(np.ptp(pts, axis=0).max()) if len(pts) else 0.0
    if n_bad or n_invalid:
        colors = None if colors is None else colors[keep]
        intensity = None if intensity is None else intensity[keep]
    if pts.shape[0] == 0:
        raise read_error(p, f"all {n0} points are NaN/inf or flagged invalid")
    scale = _UNIT_TO_MM[units]
    if scale != 1.0:
        pts = pts * scale
    if warn_units and units == "mm":
        span *= scale
        # the median distance only when the span already looks like metres (it costs a sort)
        reach = float(np.median(np.linalg.norm(pts, axis=1))) if span < 5.0 else np.inf
        if span < 5.0 and reach < 10.0 and pts.shape[0] >= 3:
            warnings.warn(
                f"{p}: units='mm' declared but the cloud spans only {span:.4g} units and lies a median "
                f"{reach:.4g} units from the origin; a board of ~200 mm seen at ~0.5 m in metres looks like "
                "this — pass units='m' (CLI: --units m) if the file is in metres",
                UnitsWarning,
                stacklevel=3,
            )
    return Cloud(
        points_mm=np.ascontiguousarray(pts),
        colors=colors,
        intensity=intensity,
        path=str(p),
        sha256=hashlib.sha256(data).hexdigest(),
        n_nonfinite_dropped=n_bad,
        format=kind,
        units=units,
        sensor_origin_mm=None if origin is None else np.asarray(origin, dtype=np.float64).reshape(3) * scale,
        n_invalid_dropped=n_invalid,
    )


def write_cloud(path, cloud_or_points, overwrite: bool = False, *, pcd_data: str = "binary", dtype: str = "f8") -> Path:
    """Write a cloud atomically.

    Parameters
    ----------
    path : str or Path
        Extension picks the format (``.pcd``, ``.ply``, ``.xyz``/``.txt``, ``.pts``, ``.npy``).
    cloud_or_points : Cloud or ndarray (N, 3)
        Points in mm (colours/intensity written where the format allows).
    overwrite : bool
        Replace an existing file (default: refuse).
    pcd_data : {"binary", "ascii"}
    dtype : {"f8", "f4"}
        Binary coordinate type for PCD/PLY (f8 keeps round trips exact).

    Returns
    -------
    Path
    """
    p = Path(path)
    kind = CLOUD_FORMATS.get(p.suffix.lower())
    if kind is None:
        raise CloudWriteError(f"path: unknown cloud format {p.suffix!r} (known: {sorted(CLOUD_FORMATS)})")
    if p.exists() and not overwrite:
        raise CloudWriteError(f"{p}: exists; pass overwrite=True to replace it")
    if not p.parent.is_dir():
        raise CloudWriteError(f"{p}: directory {p.parent} does not exist")
    if dtype not in ("f8", "f4"):
        raise CloudWriteError(f"dtype: expected 'f8' or 'f4', got {dtype!r}")
    if pcd_data not in ("binary", "ascii"):
        raise CloudWriteError(f"pcd_data: expected 'binary' or 'ascii', got {pcd_data!r}")
    if isinstance(cloud_or_points, Cloud):
        pts, colors, inten = cloud_or_points.points_mm, cloud_or_points.colors, cloud_or_points.intensity
    else:
        pts, colors, inten = np.asarray(cloud_or_points), None, None
    if pts.ndim != 2 or pts.shape[1] != 3 or not np.issubdtype(pts.dtype, np.number):
        raise CloudWriteError(f"cloud_or_points: expected numeric points of shape (N, 3), got {pts.shape}")
    pts = np.asarray(pts, dtype=np.float64)
    rgb = None
    if colors is not None:
        rgb = np.clip(np.rint(np.asarray(colors, dtype=np.float64) * 255.0), 0, 255).astype(np.uint8)
    payload = FORMATS[kind].writer(pts, rgb, inten, dtype=dtype, pcd_data=pcd_data)
    atomic_write_bytes(p, payload, overwrite=True, make_parents=False)
    return p
