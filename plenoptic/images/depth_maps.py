"""Virtual-depth maps: read (float TIFF, 16-bit PNG + scale, NPY, PFM), check against a camera, write.

A virtual-depth map holds, per sensor pixel ``(x, y)`` (``map[y, x]``, pixel centres at integers),
the virtual depth ``v`` of seed 001 §2.2 (dimensionless, in units of the MLA–sensor distance B).

No depth
--------
NaN (and ±inf) in float files, and the stored value 0 in every format, mean "no depth": vendor
exports use 0 for it, and a real virtual depth is at least ``min_virtual_depth`` > 0. Both become
NaN in :attr:`DepthMap.virtual_depth` and are counted (``n_nan``, ``n_zero``), never kept silently.

16-bit (and 8-bit) integer maps
-------------------------------
``v = raw * scale + offset``; ``raw == invalid_value`` (default 0) is "no depth". The scale and
offset come from the caller or from a JSON sidecar next to the map, ``<stem>.json`` (``depth.png``
→ ``depth.json``)::

    {"quantity": "virtual_depth", "scale": 0.0002, "offset": 2.0, "invalid_value": 0}

``quantity`` must be ``"virtual_depth"`` (a metric depth map is a different thing); ``scale`` > 0
and ``offset`` are required, ``invalid_value`` is optional; other keys are refused. Values given
by the caller take precedence over the sidecar. An integer map with neither is an error.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from _plenometry import atomic_output, atomic_write_bytes

from .errors import DepthMapError, ImageReadError, ImageWriteError
from .raster import read_array

__all__ = [
    "DepthEncoding",
    "DepthMap",
    "DepthMapCheck",
    "DEPTH_MAP_SUFFIXES",
    "sidecar_path",
    "read_depth_sidecar",
    "read_depth_map",
    "depth_map_from_array",
    "camera_virtual_depth_range",
    "check_depth_map",
    "write_depth_map",
]

DEPTH_MAP_SUFFIXES = (".tif", ".tiff", ".png", ".npy", ".pfm")
_SIDECAR_KEYS = ("quantity", "scale", "offset", "invalid_value")


@dataclass(frozen=True)
class DepthEncoding:
    """Integer → virtual depth: ``v = raw * scale + offset``; ``raw == invalid_value`` is no depth."""

    scale: float
    offset: float
    invalid_value: int = 0

    def __post_init__(self) -> None:
        for name in ("scale", "offset"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ImageReadError(f"{name}: expected a finite number, got {value!r}")
        if self.scale <= 0:
            raise ImageReadError(f"scale: expected a number > 0, got {self.scale!r}")
        if isinstance(self.invalid_value, bool) or not isinstance(self.invalid_value, int):
            raise ImageReadError(f"invalid_value: expected an integer, got {self.invalid_value!r}")

    def to_json(self) -> str:
        """The sidecar text."""
        d = {"quantity": "virtual_depth", "scale": self.scale, "offset": self.offset}
        d["invalid_value"] = self.invalid_value
        return json.dumps(d, indent=2) + "\n"


@dataclass(frozen=True)
class DepthMap:
    """A virtual-depth map as read.

    Attributes
    ----------
    virtual_depth : ndarray, shape (H, W), float64
        ``v`` per pixel, NaN where there is no depth.
    path : Path or None
    format : str
        ``"tiff"``, ``"png"``, ``"npy"``, ``"pfm"`` or ``"array"``.
    n_nan : int
        Pixels stored as NaN/inf (float files).
    n_zero : int
        Pixels stored as 0 (or the encoding's ``invalid_value``).
    encoding : DepthEncoding or None
        The integer decoding used (integer files only).
    """

    virtual_depth: np.ndarray
    path: Path | None
    format: str
    n_nan: int
    n_zero: int
    encoding: DepthEncoding | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return self.virtual_depth.shape

    @property
    def n_valid(self) -> int:
        """Pixels with a depth."""
        return int(self.virtual_depth.size - self.n_nan - self.n_zero)

    @property
    def name(self) -> str:
        """The file name, or ``"array"``."""
        return str(self.path) if self.path is not None else "array"


@dataclass(frozen=True)
class DepthMapCheck:
    """How a depth map fits a camera (:func:`check_depth_map`). Counts are pixels."""

    n_pixels: int
    n_valid: int
    n_no_depth: int
    n_below_min: int
    n_above_max: int
    v_min: float
    v_max: float
    camera_v_range: tuple[float, float]
    step_px: int = 1  # the map holds sensor pixel (c·step, r·step) at (r, c)


def sidecar_path(path: str | os.PathLike) -> Path:
    """The JSON sidecar of a depth map: ``<dir>/<stem>.json``.

    Parameters
    ----------
    path : path-like
        The depth map (``depth.png``).

    Returns
    -------
    Path
        ``depth.json`` beside it.
    """
    p = Path(path)
    return p.with_suffix(".json")


def read_depth_sidecar(path: str | os.PathLike) -> DepthEncoding:
    """Read a depth-map sidecar JSON (format in the module docstring).

    Parameters
    ----------
    path : path-like
        The sidecar file.

    Returns
    -------
    DepthEncoding

    Raises
    ------
    ImageReadError
        Unreadable, not JSON, unknown keys, wrong ``quantity``, missing or invalid scale/offset.
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ImageReadError(f"{p}: cannot read the depth-map sidecar ({exc})", p) from None
    except json.JSONDecodeError as exc:
        raise ImageReadError(f"{p}: the depth-map sidecar is not valid JSON ({exc})", p) from None
    if not isinstance(doc, dict):
        raise ImageReadError(f"{p}: expected a JSON object with scale and offset, got {type(doc).__name__}", p)
    unknown = sorted(set(doc) - set(_SIDECAR_KEYS))
    if unknown:
        raise ImageReadError(f"{p}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(_SIDECAR_KEYS)}", p)
    if doc.get("quantity") != "virtual_depth":
        raise ImageReadError(
            f'{p}: quantity: expected "virtual_depth", got {doc.get("quantity")!r} (only virtual-depth maps are read)',
            p,
        )
    missing = [k for k in ("scale", "offset") if k not in doc]
    if missing:
        raise ImageReadError(f"{p}: missing key(s) {', '.join(missing)}", p)
    try:
        return DepthEncoding(doc["scale"], doc["offset"], doc.get("invalid_value", 0))
    except ImageReadError as exc:
        raise ImageReadError(f"{p}: {exc}", p) from None


def _read_npy(path: Path) -> np.ndarray:
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise ImageReadError(
            f"{path}: cannot read it as a .npy depth map ({type(exc).__name__}: {exc})", path
        ) from None


def _read_image_array(path: Path) -> np.ndarray:
    return read_array(path, what="depth map")


_DEPTH_READERS = {".npy": _read_npy}


def depth_map_from_array(
    array: np.ndarray,
    *,
    encoding: DepthEncoding | None = None,
    path: Path | None = None,
    format: str = "array",
) -> DepthMap:
    """Decode a stored array into a :class:`DepthMap` (no-depth values counted and set to NaN).

    Parameters
    ----------
    array : ndarray, shape (H, W)
        Float virtual depth, or integers decoded with ``encoding`` (required for integers).
    encoding : DepthEncoding, optional
    path : Path, optional
        For messages.
    format : str
        Recorded in the result.
    """
    name = str(path) if path is not None else "depth map"
    a = np.asarray(array)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.ndim != 2 or a.size == 0:
        raise ImageReadError(f"{name}: expected a single-channel (H, W) depth map, got shape {a.shape}", path)
    if a.dtype.kind == "f":
        v = a.astype(np.float64)
        nonfinite = ~np.isfinite(v)
        zero = v == 0.0
        v[nonfinite | zero] = np.nan
        return DepthMap(v, path, format, int(nonfinite.sum()), int(zero.sum()), None)
    if a.dtype.kind in "ui" and a.dtype != np.bool_:
        if encoding is None:
            raise ImageReadError(
                f"{name}: an integer ({a.dtype}) depth map needs its scale and offset (v = raw * scale + offset): "
                f"give them (CLI: --depth-scale/--depth-offset) or write a sidecar {sidecar_path(name).name} with "
                '{"quantity": "virtual_depth", "scale": ..., "offset": ...}',
                path,
            )
        invalid = a == encoding.invalid_value
        v = a.astype(np.float64) * encoding.scale + encoding.offset
        v[invalid] = np.nan
        return DepthMap(v, path, format, 0, int(invalid.sum()), encoding)
    raise ImageReadError(f"{name}: unsupported pixel type {a.dtype} for a depth map", path)


def read_depth_map(
    path: str | os.PathLike,
    *,
    scale: float | None = None,
    offset: float | None = None,
    invalid_value: int | None = None,
) -> DepthMap:
    """Read a virtual-depth map.

    Parameters
    ----------
    path : path-like
        ``.tif``/``.tiff`` (float32/64, or 8/16-bit integers), ``.png`` (8/16-bit mono),
        ``.npy`` (float or integer 2-D array), ``.pfm`` (float).
    scale, offset : float, optional
        Integer decoding ``v = raw * scale + offset``; overrides the sidecar. Both or neither.
    invalid_value : int, optional
        Raw "no depth" code of an integer map (default: the sidecar's, else 0).

    Returns
    -------
    DepthMap

    Raises
    ------
    ImageReadError
        Missing/unreadable/truncated file, an unsupported suffix or pixel type, RGB data, an
        integer map without scale and offset.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in DEPTH_MAP_SUFFIXES:
        raise ImageReadError(
            f"{p}: unsupported depth-map suffix {p.suffix!r}; expected one of {', '.join(DEPTH_MAP_SUFFIXES)}", p
        )
    if not p.is_file():
        raise ImageReadError(f"{p}: no such file" if not p.exists() else f"{p}: not a regular file", p)
    if (scale is None) != (offset is None):
        raise ImageReadError(f"{p}: scale and offset: give both or neither, got scale={scale!r}, offset={offset!r}", p)
    a = _DEPTH_READERS.get(suffix, _read_image_array)(p)
    encoding = None
    if a.dtype.kind in "ui":
        if scale is not None:
            try:
                encoding = DepthEncoding(
                    float(scale), float(offset), 0 if invalid_value is None else int(invalid_value)
                )
            except ImageReadError as exc:
                raise ImageReadError(f"{p}: {exc}", p) from None
        elif sidecar_path(p).is_file():
            encoding = read_depth_sidecar(sidecar_path(p))
            if invalid_value is not None:
                encoding = DepthEncoding(encoding.scale, encoding.offset, int(invalid_value))
    fmt = {".tif": "tiff", ".tiff": "tiff"}.get(suffix, suffix[1:])
    return depth_map_from_array(a, encoding=encoding, path=p, format=fmt)


def camera_virtual_depth_range(camera: Any) -> tuple[float, float]:
    """``(v_min, v_max)`` a camera can measure.

    ``min_virtual_depth`` up to the virtual depth of an on-axis object at twice the focal length
    (unit magnification — closer than any focused plenoptic camera works; a plausibility bound
    that catches maps in other units).

    Parameters
    ----------
    camera : ProjectionModel

    Returns
    -------
    (float, float)
    """
    v_min = float(camera.min_virtual_depth)
    v_max = float(camera.virtual_depth_from_object_distance(2.0 * camera.focal_length_mm))
    return v_min, v_max


def check_depth_map(
    depth_map: DepthMap,
    camera: Any,
    *,
    max_outside_fraction: float = 0.5,
    v_range: tuple[float, float] | None = None,
) -> DepthMapCheck:
    """Check a depth map against a camera (a ``plenoptic.projection.ProjectionModel``).

    Parameters
    ----------
    depth_map : DepthMap
    camera : ProjectionModel
        Its ``sensor_size_px`` must equal the map's ``(W, H)``, or the map holds every
        ``step``-th sensor pixel (``⌈W/step⌉ × ⌈H/step⌉``, map pixel ``(r, c)`` at sensor pixel
        ``(c·step, r·step)``), as the ``depth`` command and ``simulate --fidelity raw`` write
        with ``--pixel-stride``; ``step_px`` in the result says which. A map *averaged* down by
        ``step`` is not such a map (its samples sit half a block off) and gets that offset.
    max_outside_fraction : float, default 0.5
        Largest fraction of the valid pixels allowed outside the camera's virtual-depth range
        before the map is refused (a larger share means wrong units or a wrong scale/offset);
        fewer are counted and later flagged point by point by the projection.
    v_range : (float, float), optional
        Override of :func:`camera_virtual_depth_range`.

    Returns
    -------
    DepthMapCheck

    Raises
    ------
    DepthMapError
        Size mismatch, no valid depth at all, or too many values outside the range; the message
        names the file.
    """
    name = depth_map.name
    h, w = depth_map.shape
    cw, ch = camera.sensor_size_px
    steps = _map_steps(int(w), int(h), int(cw), int(ch))
    if len(steps) > 1:
        raise DepthMapError(
            f"{name}: a {w} x {h} px map of a {cw} x {ch} px sensor could hold every k-th pixel for k in "
            f"{steps}; write it at full size (NaN where no depth) or at a step the size tells apart",
            depth_map.path,
        )
    step = steps[0] if steps else None
    if step is None:
        raise DepthMapError(
            f"{name}: the depth map is {w} x {h} px but the camera's sensor is {cw} x {ch} px "
            "(sensor_width_px x sensor_height_px); a virtual-depth map must have one value per sensor pixel "
            "(or one every k-th pixel, ceil(W/k) x ceil(H/k))",
            depth_map.path,
        )
    v = depth_map.virtual_depth
    # no temporaries the size of the map beyond one mask: NaN compares false and fmin/fmax skip it
    n_valid = int(np.count_nonzero(np.isfinite(v)))
    if n_valid == 0:
        raise DepthMapError(
            f"{name}: no pixel has a depth ({depth_map.n_nan} NaN, {depth_map.n_zero} zero of {v.size})",
            depth_map.path,
        )
    lo, hi = camera_virtual_depth_range(camera) if v_range is None else (float(v_range[0]), float(v_range[1]))
    below = int(np.count_nonzero(v < lo - 1e-9))
    above = int(np.count_nonzero(v > hi))
    vmin, vmax = float(np.fmin.reduce(v, axis=None)), float(np.fmax.reduce(v, axis=None))
    if below + above > max_outside_fraction * n_valid:
        raise DepthMapError(
            f"{name}: {below + above} of {n_valid} valid values ({(below + above) / n_valid:.0%}) lie outside the "
            f"camera's virtual-depth range [{lo:g}, {hi:g}] (map range [{vmin:g}, {vmax:g}]); is it a virtual-depth "
            "map, with the right scale and offset?",
            depth_map.path,
        )
    return DepthMapCheck(
        n_pixels=int(v.size),
        n_valid=n_valid,
        n_no_depth=int(v.size - n_valid),
        n_below_min=below,
        n_above_max=above,
        v_min=vmin,
        v_max=vmax,
        camera_v_range=(lo, hi),
        step_px=step,
    )


def _map_steps(w: int, h: int, sensor_w: int, sensor_h: int) -> list[int]:
    """Every k with ``(w, h) == (⌈W/k⌉, ⌈H/k⌉)`` ([1] for a full-size map; several when the shape
    cannot tell them apart, as for steps beyond about √W)."""
    if (w, h) == (sensor_w, sensor_h):
        return [1]
    if w < 1 or h < 1 or w >= sensor_w or h >= sensor_h:
        return []
    # ⌈W/k⌉ = w  <=>  W/w <= k < W/(w - 1)
    lo = -(-sensor_w // w)
    hi = (sensor_w - 1) // (w - 1) if w > 1 else sensor_w
    return [k for k in range(max(lo, 2), hi + 1) if -(-sensor_w // k) == w and -(-sensor_h // k) == h]
    k = -(-sensor_w // w)  # the smallest k with ⌈W/k⌉ <= w; ⌈W/k⌉ is non-increasing in k
    for cand in range(max(k - 1, 2), k + 2):
        if -(-sensor_w // cand) == w and -(-sensor_h // cand) == h:
            return cand
    return None


def _write_tiff(p: Path, v: np.ndarray, overwrite: bool) -> None:
    import tifffile

    with atomic_output(p, overwrite=overwrite) as tmp:
        tifffile.imwrite(tmp, v.astype(np.float32), photometric="minisblack")


def _write_npy(p: Path, v: np.ndarray, overwrite: bool) -> None:
    import io

    buf = io.BytesIO()
    np.save(buf, v.astype(np.float64), allow_pickle=False)
    atomic_write_bytes(p, buf.getvalue(), overwrite=overwrite, make_parents=False)


def _write_pfm(p: Path, v: np.ndarray, overwrite: bool) -> None:
    from PIL import Image

    with atomic_output(p, overwrite=overwrite) as tmp:
        Image.fromarray(v.astype(np.float32), mode="F").save(tmp, format="PPM")


_DEPTH_WRITERS = {".tif": _write_tiff, ".tiff": _write_tiff, ".npy": _write_npy, ".pfm": _write_pfm}


def _png_encoding(v: np.ndarray, scale: float | None, offset: float | None) -> DepthEncoding:
    finite = v[np.isfinite(v)]
    if scale is not None and offset is not None:
        return DepthEncoding(float(scale), float(offset), 0)
    if finite.size == 0:
        return DepthEncoding(1.0, 0.0, 0)
    lo, hi = float(finite.min()), float(finite.max())
    step = max((hi - lo) / 65534.0, 1e-12 * max(1.0, abs(lo)))
    return DepthEncoding(step, lo - step, 0)  # raw 1 .. 65535 carries data, 0 is no depth


def write_depth_map(
    path: str | os.PathLike,
    virtual_depth: np.ndarray,
    *,
    scale: float | None = None,
    offset: float | None = None,
    overwrite: bool = False,
) -> Path:
    """Write a virtual-depth map atomically; the suffix chooses the format.

    ``.tif``/``.tiff``: float32 with NaN; ``.pfm``: float32; ``.npy``: float64 (exact);
    ``.png``: 16-bit with a sidecar ``<stem>.json`` (``raw = round((v - offset) / scale)``, 0 for
    no depth; by default ``scale``/``offset`` span the finite range with raw values 1..65535, a
    quantisation of ``range / 65534``).

    Parameters
    ----------
    path : path-like
    virtual_depth : ndarray, shape (H, W)
        NaN = no depth.
    scale, offset : float, optional
        PNG only.
    overwrite : bool, default False

    Returns
    -------
    Path
    """
    p = Path(path)
    v = np.asarray(virtual_depth, dtype=np.float64)
    if v.ndim != 2 or v.size == 0:
        raise ImageWriteError(f"virtual_depth: expected a non-empty (H, W) array, got shape {v.shape}")
    suffix = p.suffix.lower()
    if suffix == ".png":
        enc = _png_encoding(v, scale, offset)
        finite = np.isfinite(v)
        raw = np.zeros(v.shape, dtype=np.float64)
        raw[finite] = np.rint((v[finite] - enc.offset) / enc.scale)
        if finite.any() and (raw[finite].min() < 1 or raw[finite].max() > 65535):
            raise ImageWriteError(
                f"{p}: scale={enc.scale:g}, offset={enc.offset:g} map the depths to raw values outside 1..65535"
            )
        from PIL import Image

        with atomic_output(p, overwrite=overwrite) as tmp:
            Image.fromarray(raw.astype(np.uint16)).save(tmp, format="PNG")
        atomic_write_bytes(sidecar_path(p), enc.to_json().encode("utf-8"), overwrite=True, make_parents=False)
        return p
    writer = _DEPTH_WRITERS.get(suffix)
    if writer is None:
        raise ImageWriteError(f"{p}: unsupported suffix {p.suffix!r}; expected one of {', '.join(DEPTH_MAP_SUFFIXES)}")
    writer(p, v, overwrite)
    return p
