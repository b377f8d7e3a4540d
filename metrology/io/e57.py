"""E57 clouds (ASTM E2807, the interchange format of laser scanners and CloudCompare), via pye57.

An E57 file holds one or more scans, each with its pose in the file's frame; coordinates are in
metres by the standard. :func:`read_e57_scans` gives one column dict per scan with the pose
applied (the file's common frame), ``intensity``, colour (to [0, 1]), validity
(``cartesianInvalidState`` = 0 is valid) and the sensor origin (the scan pose's translation,
``_sensor_origin``). :func:`read_e57` is the registry reader: a file of one scan, or the scan
``scan`` of a file of several. :func:`e57_scan_names` lists the scans (from the headers only, no
points read), so a batch can make one acquisition of each.
"""

from __future__ import annotations

import numpy as np

from .cloud import CloudWriteError, read_error

__all__ = ["E57_UNITS", "e57_scan_names", "read_e57", "read_e57_scans", "write_e57"]

#: The unit of E57 coordinates (the standard's).
E57_UNITS = "m"
_MAGIC = b"ASTM-E57"


def _pye57(path):
    try:
        import pye57
    except ImportError:
        raise read_error(path, "reading E57 needs the pye57 package (pip install pye57)") from None
    return pye57


def _scan_columns(e57, index: int) -> dict:
    raw = e57.read_scan_raw(index)
    header = e57.get_header(index)
    if not all(k in raw for k in ("cartesianX", "cartesianY", "cartesianZ")):
        raise ValueError(f"scan {index} has no cartesianX/Y/Z (spherical-only scans are not supported)")
    xyz = np.column_stack([np.asarray(raw[k], dtype=np.float64) for k in ("cartesianX", "cartesianY", "cartesianZ")])
    rot = np.asarray(header.rotation_matrix, dtype=np.float64)
    origin = np.asarray(header.translation, dtype=np.float64)
    xyz = xyz @ rot.T + origin  # the scan's pose: file frame from scan frame
    cols = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "_units": E57_UNITS, "_sensor_origin": origin}
    if "intensity" in raw:
        cols["intensity"] = np.asarray(raw["intensity"], dtype=np.float64)
    if all(k in raw for k in ("colorRed", "colorGreen", "colorBlue")):
        rgb = np.column_stack([np.asarray(raw[k], dtype=np.float64) for k in ("colorRed", "colorGreen", "colorBlue")])
        full = 65535.0 if rgb.size and rgb.max() > 255 else 255.0
        cols.update({k: rgb[:, i] / full for i, k in enumerate(("red", "green", "blue"))})
    if "cartesianInvalidState" in raw:
        cols["_valid"] = np.asarray(raw["cartesianInvalidState"]) == 0
    return cols


def read_e57_scans(path, data: bytes | None = None) -> list[dict]:
    """One column dict per scan of an E57 file (module docstring); raises CloudReadError naming ``path``."""
    head = data[:8] if data is not None else open(path, "rb").read(8)  # noqa: SIM115 - 8 bytes
    if head != _MAGIC:
        raise read_error(path, "not an E57 file (no 'ASTM-E57' signature)")
    pye57 = _pye57(path)
    try:
        e57 = pye57.E57(str(path))
        try:
            return [_scan_columns(e57, i) for i in range(e57.scan_count)]
        finally:
            e57.close()
    except Exception as exc:  # noqa: BLE001 - libE57Format raises its own exception types
        raise read_error(path, f"not a readable E57 file ({type(exc).__name__}: {exc})") from None


def e57_scan_names(path) -> list[str]:
    """The name of each scan of an E57 file, in file order, read from the headers alone.

    Parameters
    ----------
    path : path-like
        The E57 file.

    Returns
    -------
    list of str
        One name per scan (``""`` where a scan has none); its length is the scan count.

    Raises
    ------
    CloudReadError
        Not an E57 file, or libE57Format cannot open it (the message names ``path``).
    """
    with open(path, "rb") as fh:
        if fh.read(8) != _MAGIC:
            raise read_error(path, "not an E57 file (no 'ASTM-E57' signature)")
    pye57 = _pye57(path)
    try:
        e57 = pye57.E57(str(path))
        try:
            names = []
            for i in range(e57.scan_count):
                node = e57.data3d[i]
                names.append(str(node["name"].value()) if node.isDefined("name") else "")
            return names
        finally:
            e57.close()
    except Exception as exc:  # noqa: BLE001 - libE57Format raises its own exception types
        raise read_error(path, f"not a readable E57 file ({type(exc).__name__}: {exc})") from None


def read_e57(path, data: bytes, scan: int | None = None) -> dict:
    """The registry reader: the only scan, or scan ``scan`` (0-based) of a file of several."""
    scans = read_e57_scans(path, data)
    if not scans:
        raise read_error(path, "the E57 file holds no scan")
    if scan is None:
        if len(scans) > 1:
            raise read_error(
                path,
                f"the E57 file holds {len(scans)} scans; read one with scan=0..{len(scans) - 1} "
                "or all with metrology.read_e57_clouds",
            )
        scan = 0
    if not 0 <= int(scan) < len(scans):
        raise read_error(path, f"scan: expected 0..{len(scans) - 1}, got {scan}")
    return scans[int(scan)]


def write_e57(points_mm, rgb, intensity, *, dtype: str, pcd_data: str) -> bytes:
    """Not written: plenometry reads E57 exports, it does not write them."""
    raise CloudWriteError("path: writing E57 is not supported; write .pcd, .ply, .xyz, .pts or .npy")
