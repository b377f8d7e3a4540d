"""PCD clouds (the Point Cloud Library's format): ascii, binary and binary_compressed.

Reading parses and checks the header here (Open3D returns an empty cloud on a bad file instead
of raising); ``binary_compressed`` (LZF, column-wise) is decompressed here by a compiled (numba)
decoder that checks every back reference, and ``binary`` data are viewed in place (no copy). Writing goes through the
suite's one PCD encoder, :func:`_plenometry.pcd_bytes`.
"""

from __future__ import annotations

import numpy as np

from _plenometry import pcd_bytes

from .cloud import read_error
from .text import parse_block, parse_rows

__all__ = ["read_pcd", "write_pcd"]

_PCD_TYPES = {
    ("F", 4): "f4",
    ("F", 8): "f8",
    ("I", 1): "i1",
    ("I", 2): "i2",
    ("I", 4): "i4",
    ("I", 8): "i8",
    ("U", 1): "u1",
    ("U", 2): "u2",
    ("U", 4): "u4",
    ("U", 8): "u8",
}


#: PCD header keys and the older names PCL still reads (``COLUMNS`` in files of version .5).
_KEY_ALIASES = {"COLUMNS": "FIELDS"}
#: Most elements of one field (PCL's largest descriptors, e.g. FPFH 33 or SHOT 352, are far below).
_MAX_COUNT = 1 << 16
#: Longest header PCL writes is a few hundred bytes; a file without DATA in 1 MiB is no PCD.
_MAX_HEADER_BYTES = 1 << 20


def _header_lines(data: bytes, path) -> tuple[dict[str, list[str]], int]:
    header: dict[str, list[str]] = {}
    pos = 0
    while True:
        end = data.find(b"\n", pos, pos + _MAX_HEADER_BYTES)
        if end < 0:
            raise read_error(path, "PCD header has no DATA line (truncated or not a PCD file)")
        line = data[pos:end].decode("ascii", errors="replace").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *vals = line.split()
        key = _KEY_ALIASES.get(key.upper(), key.upper())
        header[key] = vals
        if key == "DATA":
            return header, pos


def _ints(header: dict, key: str, path, *, minimum: int) -> list[int]:
    """The integers of header line ``key``; the error names the field."""
    try:
        vals = [int(v) for v in header[key]]
    except ValueError:
        raise read_error(path, f"PCD header {key}: expected integers, got {' '.join(header[key])!r}") from None
    if not vals:
        raise read_error(path, f"PCD header {key}: no value")
    bad = [v for v in vals if v < minimum]
    if bad:
        raise read_error(path, f"PCD header {key}: expected integers >= {minimum}, got {bad[0]}")
    return vals


def _pcd_header(data: bytes, path):
    header, pos = _header_lines(data, path)
    if "FIELDS" not in header:
        raise read_error(path, "PCD header lacks FIELDS")
    fields = header["FIELDS"]
    n_f = len(fields)
    # version .5 files may leave SIZE/TYPE out: PCL then reads 4-byte floats
    header.setdefault("SIZE", ["4"] * n_f)
    header.setdefault("TYPE", ["F"] * n_f)
    header.setdefault("COUNT", ["1"] * n_f)
    if not (len(header["SIZE"]) == len(header["TYPE"]) == len(header["COUNT"]) == n_f):
        raise read_error(
            path,
            f"PCD header: FIELDS/SIZE/TYPE/COUNT lengths disagree ({n_f}, {len(header['SIZE'])}, "
            f"{len(header['TYPE'])}, {len(header['COUNT'])})",
        )
    sizes = _ints(header, "SIZE", path, minimum=1)
    counts = _ints(header, "COUNT", path, minimum=1)
    wh = None
    if "WIDTH" in header and "HEIGHT" in header:
        wh = _ints(header, "WIDTH", path, minimum=0)[0] * _ints(header, "HEIGHT", path, minimum=0)[0]
    if "POINTS" in header:
        n_points = _ints(header, "POINTS", path, minimum=0)[0]
        if wh is not None and wh != n_points:
            raise read_error(path, f"PCD header: WIDTH × HEIGHT = {wh} but POINTS = {n_points}")
    elif wh is not None:  # older files: the size is WIDTH × HEIGHT
        n_points = wh
    else:
        raise read_error(path, "PCD header lacks POINTS (and WIDTH/HEIGHT)")
    for k in ("x", "y", "z"):
        if k not in fields:
            raise read_error(path, f"PCD has no '{k}' field (fields: {fields})")
    dtypes = []
    for f, sz, t, c in zip(fields, sizes, header["TYPE"], counts):
        code = _PCD_TYPES.get((t.upper(), sz))
        if code is None:
            raise read_error(path, f"PCD field {f}: TYPE {t} with SIZE {sz} is no PCD type (F 4/8, I/U 1/2/4/8)")
        if c > _MAX_COUNT:
            raise read_error(path, f"PCD header COUNT: field {f} has {c} elements (at most {_MAX_COUNT})")
        dtypes.append((f if f != "_" else f"_pad{len(dtypes)}", "<" + code, (c,) if c > 1 else ()))
    try:
        dtype = np.dtype(dtypes)
    except (ValueError, TypeError) as exc:
        raise read_error(path, f"PCD header FIELDS/COUNT: no valid record layout ({exc})") from None
    return header, dtype, n_points, header["DATA"][0].lower() if header["DATA"] else "", pos


def viewpoint_origin(header: dict, path) -> np.ndarray | None:
    """The sensor origin ``tx ty tz`` of a PCD ``VIEWPOINT`` line (None without one)."""
    vals = header.get("VIEWPOINT")
    if vals is None:
        return None
    try:
        v = np.array([float(x) for x in vals], dtype=np.float64)
    except ValueError:
        raise read_error(path, f"PCD header VIEWPOINT: expected 7 numbers, got {' '.join(vals)!r}") from None
    if v.shape != (7,) or not np.isfinite(v).all():
        raise read_error(path, f"PCD header VIEWPOINT: expected 7 finite numbers (tx ty tz qw qx qy qz), got {vals}")
    return v[:3]


def _check_compressed_sizes(comp: int, uncomp: int, path) -> None:
    """LZF expands at most ~88 x (a 3-byte back-reference copies 264 bytes): refuse a larger claim
    before the decoder allocates the uncompressed size."""
    if uncomp > 100 * comp + 1024:
        raise read_error(
            path,
            f"PCD binary_compressed: the header claims {uncomp} uncompressed bytes from {comp} compressed "
            "(LZF cannot expand that much; POINTS or the size words lie)",
        )


def read_pcd(path, data: bytes):
    """Columns of a PCD file's bytes, by field name; raises CloudReadError naming ``path``."""
    header, dtype, n_points, kind, pos = _pcd_header(data, path)
    body = memoryview(data)[pos:]
    if kind == "ascii":
        n_cols = sum(int(np.prod(dtype[f].shape)) if dtype[f].shape else 1 for f in dtype.names)
        arr = parse_block(bytes(body), n_cols, n_points)  # None: the exact path names what is wrong
        if arr is None:
            text = bytes(body).decode("ascii", errors="replace")
            lines = [ln for ln in text.splitlines() if ln.strip()]
            if len(lines) != n_points:
                raise read_error(path, f"PCD header says POINTS {n_points} but the ascii data has {len(lines)} rows")
            arr = parse_rows(lines, n_cols, path, first_line=None)
        return _with_viewpoint(_typed_columns(arr, dtype), header, path)
    if kind == "binary":
        need = n_points * dtype.itemsize
        if len(body) < need:
            raise read_error(
                path,
                f"PCD binary data truncated: {len(body)} bytes, header needs {need} "
                f"({n_points} points × {dtype.itemsize} bytes)",
            )
        # bytes after the declared points are ignored, as PCL and Open3D do
        rec = np.frombuffer(body, dtype=dtype, count=n_points)
        return _with_viewpoint({f: rec[f] for f in dtype.names}, header, path)
    if kind == "binary_compressed":
        if len(body) < 8:
            raise read_error(path, "PCD binary_compressed data truncated (no size words)")
        comp, uncomp = np.frombuffer(body[:8], dtype="<u4")
        if uncomp != n_points * dtype.itemsize:
            raise read_error(
                path,
                f"PCD binary_compressed: uncompressed size {int(uncomp)} != POINTS {n_points} × "
                f"{dtype.itemsize} bytes (header/data mismatch)",
            )
        _check_compressed_sizes(int(comp), int(uncomp), path)
        if len(body) - 8 < comp:
            raise read_error(path, f"PCD binary_compressed data truncated: {len(body) - 8} of {int(comp)} bytes")
        raw = _lzf_decompress(body[8 : 8 + int(comp)], int(uncomp), path)
        # binary_compressed stores the fields column-wise (all x, then all y, ...)
        cols, off = {}, 0
        for f in dtype.names:
            sub = dtype[f]
            nbytes = n_points * sub.itemsize
            cols[f] = raw[off : off + nbytes].view(sub.base)
            if sub.shape:
                cols[f] = cols[f].reshape(n_points, -1)
            off += nbytes
        return _with_viewpoint(cols, header, path)
    raise read_error(path, f"PCD DATA kind {kind!r} is not ascii, binary or binary_compressed")


def _typed_columns(arr: np.ndarray, dtype: np.dtype) -> dict:
    """Ascii values (float64) as the header's types (a packed U4 ``rgba`` keeps every bit)."""
    cols, k = {}, 0
    for f in dtype.names:
        w = int(np.prod(dtype[f].shape)) if dtype[f].shape else 1
        col = arr[:, k] if w == 1 else arr[:, k : k + w]
        base = dtype[f].base
        if base.kind in "iu" and np.isfinite(col).all():
            col = col.astype(base.newbyteorder("="))
        elif f in ("rgb", "rgba") and base == np.dtype("<f4"):
            col = col.astype(np.float32)  # the packed bits: the text is the float32 value
        cols[f] = col
        k += w
    return cols


def _with_viewpoint(cols: dict, header: dict, path) -> dict:
    origin = viewpoint_origin(header, path)
    if origin is not None:
        cols["_sensor_origin"] = origin
    return cols


_LZF: list = []


def _lzf_kernel():
    """The compiled LZF decoder: ``kernel(src u1, out u1) -> bytes written, or -1 if corrupt``."""
    if _LZF:
        return _LZF[0]
    import numba

    @numba.njit(cache=True, nogil=True)
    def kernel(src, out):
        i = 0
        o = 0
        n = src.shape[0]
        m = out.shape[0]
        while i < n:
            ctrl = np.int64(src[i])
            i += 1
            if ctrl < 32:  # literal run of ctrl + 1 bytes
                ln = ctrl + 1
                if i + ln > n or o + ln > m:
                    return -1
                out[o : o + ln] = src[i : i + ln]
                i += ln
                o += ln
            else:  # back reference: length (ctrl >> 5) + 2, offset from the low bits
                ln = ctrl >> 5
                ref = o - ((ctrl & 0x1F) << 8) - 1
                if ln == 7:
                    if i >= n:
                        return -1
                    ln += np.int64(src[i])
                    i += 1
                if i >= n:
                    return -1
                ref -= np.int64(src[i])
                i += 1
                ln += 2
                if ref < 0 or o + ln > m:
                    return -1
                for _ in range(ln):  # byte by byte: the reference may overlap the output
                    out[o] = out[ref]
                    o += 1
                    ref += 1
        return o

    _LZF.append(kernel)
    return kernel


def _lzf_decompress(src: bytes, out_len: int, path) -> np.ndarray:
    """LZF decompression (liblzf format, used by PCL's binary_compressed), compiled with numba."""
    out = np.empty(out_len, dtype=np.uint8)
    o = _lzf_kernel()(np.frombuffer(src, dtype=np.uint8), out)
    if o < 0:
        raise read_error(path, "PCD binary_compressed data is corrupt (LZF stream ends early or points before start)")
    if o != out_len:
        raise read_error(path, f"PCD binary_compressed: decompressed {o} bytes, header needs {out_len}")
    return out


def write_pcd(points_mm, rgb, intensity, *, dtype: str, pcd_data: str) -> bytes:
    """PCD v0.7: ``x y z`` as ``dtype``, ``intensity`` float32, ``rgb`` packed 0x00RRGGBB uint32."""
    extra = {}
    if intensity is not None:
        extra["intensity"] = np.asarray(intensity, dtype=np.float64).astype(np.float32)
    if rgb is not None:
        extra["rgb"] = (rgb[:, 0].astype(np.uint32) << 16) | (rgb[:, 1].astype(np.uint32) << 8) | rgb[:, 2]
    return pcd_bytes(points_mm, dtype=dtype, extra=extra, data=pcd_data)
