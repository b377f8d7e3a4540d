"""NPY clouds: a numeric (N, >= 3) array (``x y z [intensity] | [r g b]``) or a structured array.

Written as float64 (N, 3) (colours and intensity are not stored).
"""

from __future__ import annotations

import io

import numpy as np

from .cloud import read_error

__all__ = ["read_npy", "write_npy"]


def _npy_array(path, data) -> np.ndarray:
    """The array of an NPY file viewed in place in ``data`` (bytes or a memory map): no copy.

    The header is parsed by numpy's own format module; object arrays (pickles) are refused
    before anything is unpickled, and a data section shorter than the header's shape is an error.
    """
    from numpy.lib import format as npformat

    try:
        head = io.BytesIO(bytes(data[: min(len(data), 1 << 16)]))  # headers are far below 64 KiB
        version = npformat.read_magic(head)
        read = npformat.read_array_header_1_0 if version == (1, 0) else npformat.read_array_header_2_0
        shape, fortran, dtype = read(head)
    except Exception as exc:  # numpy raises ValueError/OSError/EOFError variously
        raise read_error(path, f"not a readable NPY file ({type(exc).__name__}: {exc})") from None
    if dtype.hasobject:  # numpy would unpickle it, i.e. run the file's code: never
        raise read_error(path, "the NPY file holds Python objects, not a numeric (N, 3) array")
    count = int(np.prod(shape, dtype=np.int64))
    offset = head.tell()
    if offset + count * dtype.itemsize > len(data):
        raise read_error(
            path,
            f"NPY data truncated: the header's shape {shape} needs {count * dtype.itemsize} bytes, "
            f"the file has {len(data) - offset}",
        )
    arr = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    return arr.reshape(shape, order="F" if fortran else "C")


def read_npy(path, data: bytes):
    """Columns (``x, y, z`` [+ colour or intensity]) of an NPY file's bytes; raises CloudReadError.

    The array is viewed in place in ``data`` (a memory map of the file when the registry maps it).
    """
    arr = _npy_array(path, data)
    if arr.dtype.names:
        for k in ("x", "y", "z"):
            if k not in arr.dtype.names:
                raise read_error(path, f"structured NPY has no '{k}' field")
        return {k: arr[k] for k in arr.dtype.names}
    if arr.ndim != 2 or arr.shape[1] < 3 or not np.issubdtype(arr.dtype, np.number):
        raise read_error(path, f"NPY must hold a numeric (N, >=3) array, got shape {arr.shape} dtype {arr.dtype}")
    cols = {"x": arr[:, 0], "y": arr[:, 1], "z": arr[:, 2]}
    if arr.shape[1] == 6:
        cols["red"], cols["green"], cols["blue"] = arr[:, 3], arr[:, 4], arr[:, 5]
    elif arr.shape[1] == 4:
        cols["intensity"] = arr[:, 3]
    return cols


def write_npy(points_mm, rgb, intensity, *, dtype: str, pcd_data: str) -> bytes:
    """``numpy.save`` of the float64 (N, 3) points."""
    buf = io.BytesIO()
    np.save(buf, np.asarray(points_mm, dtype=np.float64))
    return buf.getvalue()
