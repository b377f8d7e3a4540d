"""XYZ / PTS text clouds (one point per line, optional colour or intensity columns).

``.xyz``/``.txt``: ``x y z [r g b | intensity]``; ``.pts``: a point-count line first, then
``x y z [intensity] [r g b]``. Separators may be spaces, commas or semicolons; ``#`` and ``//``
lines are comments. Written in the shortest decimal that reads back to the same double, so a round
trip is exact.
"""

from __future__ import annotations

import re

import numpy as np

from .cloud import read_error

__all__ = ["parse_block", "parse_rows", "read_pts", "read_xyz", "write_pts", "write_xyz"]

_SPLIT = re.compile(r"[,\s;]+")


_NAN_TOKENS = ["nan", "NaN", "NAN", "-nan", "-NaN", "+nan"]


def parse_block(data: bytes, n_cols: int, n_rows: int | None = None) -> np.ndarray | None:
    """The rows of a text block (no comments, no count line) by pandas' C parser, straight from bytes.

    Returns None whenever the result might differ from :func:`parse_rows` (which then parses it
    and names what is wrong): a row of another width, a token that is not a number, a row count
    other than ``n_rows``. Only the file's own ``nan`` tokens become NaN (organised clouds carry
    them for pixels without depth): without pandas' default NA strings, the missing fields of a
    short row are empty strings, which fail the float conversion instead of passing as NaN.

    Parameters
    ----------
    data : bytes
        The data rows, separated by newlines; values by spaces, tabs, commas or semicolons.
    n_cols : int
        Values per row.
    n_rows : int, optional
        Rows expected (blank lines do not count).
    """
    import io

    import pandas as pd

    if not data.strip():
        return None
    if b"," in data or b";" in data:
        data = data.translate(bytes.maketrans(b",;", b"  "))
    try:
        arr = pd.read_csv(
            io.BytesIO(data),
            sep=r"\s+",
            header=None,
            dtype=np.float64,
            engine="c",
            na_values=_NAN_TOKENS,
            keep_default_na=False,
        ).to_numpy()
    except (ValueError, pd.errors.ParserError):
        return None
    if arr.shape[1] != n_cols or (n_rows is not None and arr.shape[0] != n_rows):
        return None
    return np.ascontiguousarray(arr)


def _parse_fast(lines: list[str], n_cols: int | None):
    """:func:`parse_block` of rows already split into lines (None where it declines)."""
    if n_cols is None or not lines:
        return None
    return parse_block("\n".join(lines).encode("utf-8", errors="replace"), n_cols, len(lines))


def parse_rows(lines: list[str], n_cols: int | None, path, first_line: int | None):
    """Parse text rows of numbers (separated by spaces, commas or semicolons) into floats.

    Parameters
    ----------
    lines : list of str
        The data rows.
    n_cols : int or None
        Values expected per row (None: any, but the same in every row).
    path : path-like
        Named in the error message.
    first_line : int or None
        File line number of ``lines[0]`` (messages say "line k"), or None ("data row k").

    Returns
    -------
    ndarray, shape (len(lines), n_cols), float64

    Raises
    ------
    CloudReadError
        A non-numeric value or a row of the wrong width (the message names the row).
    """
    fast = _parse_fast(lines, n_cols)
    if fast is not None:
        return fast
    try:
        arr = np.array([_SPLIT.split(ln.strip()) for ln in lines], dtype=np.float64)
    except ValueError:
        for k, ln in enumerate(lines):
            tok = _SPLIT.split(ln.strip())
            try:
                [float(t) for t in tok]
            except ValueError:
                where = f"line {first_line + k}" if first_line is not None else f"data row {k + 1}"
                raise read_error(path, f"non-numeric value at {where}: {ln.strip()[:80]!r}") from None
            if n_cols is not None and len(tok) != n_cols:
                where = f"line {first_line + k}" if first_line is not None else f"data row {k + 1}"
                raise read_error(path, f"{where} has {len(tok)} values, expected {n_cols}") from None
        widths = sorted({len(_SPLIT.split(ln.strip())) for ln in lines})
        raise read_error(path, f"rows have differing numbers of values {widths}") from None
    if arr.ndim != 2 or (n_cols is not None and arr.shape[1] != n_cols):
        raise read_error(path, f"rows have {arr.shape[-1] if arr.ndim == 2 else '?'} values, expected {n_cols}")
    return arr


def _read_text_fast(data: bytes) -> np.ndarray | None:
    """The rows of a text cloud without comments straight from its bytes (None: take the exact path)."""
    if b"#" in data or b"//" in data or data.startswith(b"\xef\xbb\xbf"):
        return None
    start = len(data) - len(data.lstrip())
    end = data.find(b"\n", start)
    end = len(data) if end < 0 else end
    first = _SPLIT.split(data[start:end].decode("utf-8", errors="replace").strip())
    if len(first) == 1:  # a count line
        try:
            count = int(first[0])
        except ValueError:
            return None
        if count <= 0:
            return None
        nxt = data[end + 1 :]
        s2 = len(nxt) - len(nxt.lstrip())
        e2 = nxt.find(b"\n", s2)
        width = len(_SPLIT.split(nxt[s2 : len(nxt) if e2 < 0 else e2].decode("utf-8", errors="replace").strip()))
        return parse_block(nxt, width, count) if width >= 3 else None
    return parse_block(data, len(first)) if len(first) >= 3 else None


def _read_text(path, data: bytes, kind: str):
    arr = _read_text_fast(data)
    if arr is None:
        arr = _read_text_exact(path, data)
    return _text_columns(arr, kind)


def _read_text_exact(path, data: bytes) -> np.ndarray:
    text = data.decode("utf-8", errors="replace").splitlines()
    numbered = [(k + 1, ln) for k, ln in enumerate(text) if ln.strip() and not ln.lstrip().startswith(("#", "//"))]
    if not numbered:
        raise read_error(path, "no data rows")
    expected = None
    first_tok = _SPLIT.split(numbered[0][1].strip())
    if len(first_tok) == 1:
        try:
            expected = int(first_tok[0])
        except ValueError:
            raise read_error(
                path, f"line {numbered[0][0]}: expected a point count or x y z, got {numbered[0][1]!r}"
            ) from None
        numbered = numbered[1:]
        if len(numbered) != expected:
            raise read_error(
                path,
                f"the count line says {expected} points but {len(numbered)} data rows follow "
                "(truncated or header/data mismatch)",
            )
        if expected == 0:
            raise read_error(path, "the file declares 0 points")
    width = len(_SPLIT.split(numbered[0][1].strip()))
    if width < 3:
        raise read_error(path, f"line {numbered[0][0]}: expected at least 3 values (x y z), got {width}")
    lines = [ln for _, ln in numbered]
    return parse_rows(lines, width, path, first_line=numbered[0][0])


def _text_columns(arr: np.ndarray, kind: str) -> dict:
    cols = {"x": arr[:, 0], "y": arr[:, 1], "z": arr[:, 2]}
    rest = arr[:, 3:]
    if kind == "pts" and rest.shape[1] in (1, 4):
        cols["intensity"] = rest[:, 0]
        rest = rest[:, 1:]
    if rest.shape[1] == 3:
        cols["red"], cols["green"], cols["blue"] = rest[:, 0], rest[:, 1], rest[:, 2]
    elif rest.shape[1] == 1:
        cols["intensity"] = rest[:, 0]
    return cols


def read_xyz(path, data: bytes) -> dict:
    """Columns of an XYZ text file (``x, y, z`` and optional ``red, green, blue`` / ``intensity``)."""
    return _read_text(path, data, "xyz")


def read_pts(path, data: bytes) -> dict:
    """Columns of a PTS text file (count line, ``x y z [intensity] [r g b]``)."""
    return _read_text(path, data, "pts")


def _text_bytes(points_mm, rgb, intensity, *, count_line: bool) -> bytes:
    """Rows ``x y z [intensity] [r g b]`` in the shortest decimal that reads back to the same double.

    Written by pyarrow's CSV writer (C++, double-conversion's shortest round trip): Python's
    ``repr`` per value cost 4 x Open3D's writer on a camera frame.
    """
    import io

    import pyarrow as pa
    import pyarrow.csv as pa_csv

    cols = [points_mm[:, 0], points_mm[:, 1], points_mm[:, 2]]
    if intensity is not None:
        cols.append(np.asarray(intensity, dtype=np.float64))
    if rgb is not None:
        cols.extend(np.asarray(rgb, dtype=np.float64).T)
    table = pa.table({f"c{k}": np.ascontiguousarray(c, dtype=np.float64) for k, c in enumerate(cols)})
    buf = io.BytesIO()
    if count_line:
        buf.write(f"{points_mm.shape[0]}\n".encode("ascii"))
    options = pa_csv.WriteOptions(include_header=False, delimiter=" ", quoting_style="none")
    pa_csv.write_csv(table, buf, write_options=options)
    return buf.getvalue()


def write_xyz(points_mm, rgb, intensity, *, dtype: str, pcd_data: str) -> bytes:
    """XYZ text: ``x y z [intensity] [r g b]`` per line, each value its shortest exact decimal."""
    return _text_bytes(points_mm, rgb, intensity, count_line=False)


def write_pts(points_mm, rgb, intensity, *, dtype: str, pcd_data: str) -> bytes:
    """PTS text: the point count, then ``x y z [intensity] [r g b]`` per line."""
    return _text_bytes(points_mm, rgb, intensity, count_line=True)
