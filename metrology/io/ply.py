"""PLY clouds: the vertex element of ascii, binary little- and big-endian files.

The header is parsed here first (magic, format, elements, property types, ``x y z`` present)
and the element counts are checked against the data size, so no reader allocates by a lying
count. Binary vertices behind fixed-size records are viewed in place with numpy, ascii ones
parsed by pandas' C parser; any other layout is read by plyfile (faces and other elements may
follow the vertices).

Written binary little-endian: ``x y z`` as double (or float), ``intensity`` float, colours as
uchar ``red green blue``.
"""

from __future__ import annotations

import numpy as np

from .cloud import read_error
from .text import parse_block

__all__ = ["read_ply", "write_ply"]

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


def read_ply(path, data: bytes):
    """Columns of a PLY file's vertex element, by property name; raises CloudReadError naming ``path``."""
    if data[:3] != b"ply":
        raise read_error(path, "not a PLY file (no 'ply' magic)")
    end = data.find(b"end_header")
    if end < 0:
        raise read_error(path, "PLY header has no end_header (truncated)")
    nl = data.find(b"\n", end)
    if nl < 0:
        raise read_error(path, "PLY header not terminated by a newline")
    lines = data[:end].decode("ascii", errors="replace").splitlines()
    fmt = None
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    for ln in lines[1:]:
        tok = ln.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            fmt = tok[1]
        elif tok[0] == "element":
            try:
                elements.append((tok[1], int(tok[2]), []))
            except (IndexError, ValueError):
                raise read_error(path, f"PLY header: bad element line {ln!r}") from None
        elif tok[0] == "property":
            if not elements:
                raise read_error(path, "PLY header: property before any element")
            if tok[1] == "list":
                elements[-1][2].append((tok[-1], "list"))
            else:
                if tok[1] not in _PLY_TYPES:
                    raise read_error(path, f"PLY header: unknown property type {tok[1]!r}")
                elements[-1][2].append((tok[2], _PLY_TYPES[tok[1]]))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise read_error(path, f"PLY format {fmt!r} not supported")
    vertex = [e for e in elements if e[0] == "vertex"]
    if not vertex:
        raise read_error(path, f"PLY has no vertex element (has {[e[0] for e in elements]})")
    names = [p for p, t in vertex[0][2] if t != "list"]
    for k in ("x", "y", "z"):
        if k not in names:
            raise read_error(path, f"PLY vertex element has no '{k}' property (has {names})")
    if fmt == "ascii":
        fast = _ascii_vertices(bytes(data[nl + 1 :]), elements, names)
        if fast is not None:
            return fast
        n_rows = sum(1 for ln in data[nl + 1 :].splitlines() if ln.strip())
        n_want = sum(e[1] for e in elements)
        if n_rows < n_want:
            raise read_error(
                path,
                f"PLY header says {vertex[0][1]} vertices but the ascii data has {n_rows} rows "
                f"({n_want} rows needed for all elements)",
            )
    _check_sizes(path, fmt, elements, len(data) - nl - 1)
    if fmt != "ascii":  # viewed in place, from the file's memory map or its bytes
        fast = _binary_vertices(memoryview(data)[nl + 1 :], elements, names, "<" if "little" in fmt else ">")
        if fast is not None:
            return fast
    return _read_plyfile(path, data, names, fmt)


def _binary_vertices(body, elements: list, names: list[str], byte_order: str) -> dict | None:
    """The vertex columns of a binary body, viewed with one structured dtype (no copy).

    Written here because plyfile reads a binary element from a buffer record by record in Python
    (a 5 M-vertex file took minutes; it maps only a file it opens itself, again), as the PCD reader
    views its binary data. The records up to the vertices must have a fixed size (no list property)
    for their offset to be known; otherwise None, and plyfile reads the file (and names what is
    wrong with it).
    """
    offset = 0
    for name, count, props in elements:
        if any(t == "list" for _, t in props):
            return None
        try:
            dtype = np.dtype([(p, byte_order + t) for p, t in props])
        except (TypeError, ValueError):  # e.g. a property name given twice
            return None
        if name == "vertex":
            if offset + count * dtype.itemsize > len(body):
                return None
            rec = np.frombuffer(body, dtype=dtype, count=count, offset=offset)
            return {n: rec[n] for n in names}
        offset += count * dtype.itemsize
    return None


def _ascii_vertices(body: bytes, elements: list, names: list[str]) -> dict | None:
    """The vertex columns of an ascii body whose first element is the vertices, without lists.

    pandas' C parser on the vertex rows (:func:`.text.parse_block`), each column cast to its
    declared type as plyfile does; None (plyfile then reads the file and names what is wrong)
    for any other layout, a short or long row, a blank line among the vertices or a bad token.
    """
    name, count, props = elements[0]
    if name != "vertex" or count < 1 or any(t == "list" for _, t in props):
        return None
    block = body
    if len(elements) > 1:  # other elements' rows follow: cut after the count-th line
        newlines = np.flatnonzero(np.frombuffer(body, dtype=np.uint8) == 10)
        if newlines.size < count:
            return None
        block = body[: newlines[count - 1] + 1]
    arr = parse_block(block, len(props), count)
    if arr is None:
        return None
    cols = {p: arr[:, k] for k, (p, _) in enumerate(props)}
    out = {}
    for p, t in props:
        if p in names:
            col = cols[p].astype(t)
            if np.dtype(t).kind in "iu" and not np.array_equal(col, cols[p]):
                return None  # a fractional or out-of-range integer: plyfile's verdict
            out[p] = col
    return out


def _check_sizes(path, fmt: str, elements: list, n_body: int) -> None:
    """Refuse element counts the data cannot hold before any reader allocates by them."""
    least = 0
    for name, count, props in elements:
        if count < 0:
            raise read_error(path, f"PLY header: element {name!r} has a negative count {count}")
        if fmt == "ascii":
            per_row = 2 * len(props)  # a one-character value and a separator each
        else:
            per_row = sum(1 if t == "list" else np.dtype(t).itemsize for _, t in props)
        least += count * per_row
    if least > n_body:
        raise read_error(
            path,
            f"PLY header: its element counts need at least {least} bytes of data, the file has {n_body} "
            "(header/data mismatch or truncated)",
        )


def _read_plyfile(path, data, names: list[str], fmt: str | None = None) -> dict:
    """The vertex columns through plyfile (ascii, binary little and big endian, any property type).

    Binary files are memory-mapped by plyfile from the file itself (the vertex element is viewed
    in place, not copied) when ``data`` is a memory map of ``path``; ascii files and bytes are
    parsed from a buffer.
    """
    import io
    import mmap

    from plyfile import PlyData

    try:
        if isinstance(data, mmap.mmap) and fmt in ("binary_little_endian", "binary_big_endian"):
            ply = PlyData.read(str(path), mmap="r")
        else:
            ply = PlyData.read(io.BytesIO(data))
        vert = ply["vertex"].data
        return {n: np.asarray(vert[n]) for n in names}
    except Exception as exc:  # noqa: BLE001 - plyfile raises PlyParseError, ValueError, struct errors ...
        raise read_error(path, f"PLY data not readable ({type(exc).__name__}: {exc})") from None


def write_ply(points_mm, rgb, intensity, *, dtype: str, pcd_data: str) -> bytes:
    """Binary little-endian PLY of the vertices (``pcd_data`` is ignored)."""
    ply_t = {"f8": "double", "f4": "float"}
    fields = [("x", dtype), ("y", dtype), ("z", dtype)]
    cols = [points_mm[:, 0], points_mm[:, 1], points_mm[:, 2]]
    if intensity is not None:
        fields.append(("intensity", "f4"))
        cols.append(np.asarray(intensity, dtype=np.float64))
    props = [f"property {ply_t[t]} {f}" for f, t in fields]
    rec_fields = [(f, "<" + t) for f, t in fields]
    if rgb is not None:
        props += ["property uchar red", "property uchar green", "property uchar blue"]
        rec_fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    rec = np.empty(points_mm.shape[0], dtype=np.dtype(rec_fields))
    for (f, _), c in zip(fields, cols):
        rec[f] = c
    if rgb is not None:
        rec["red"], rec["green"], rec["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    head = (
        "ply\nformat binary_little_endian 1.0\ncomment written by plenometry\n"
        f"element vertex {points_mm.shape[0]}\n" + "\n".join(props) + "\nend_header\n"
    ).encode("ascii")
    return head + rec.tobytes()
