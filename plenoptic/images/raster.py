"""Total-focus and raw images: read as float64 luminance (keeping the bit depth), write 8/16-bit.

Formats and libraries
---------------------
PNG (Pillow), TIFF (tifffile), and any other format Pillow opens (JPEG, BMP, PPM/PGM) for
reading. Writing: 8-bit mono/RGB PNG or TIFF, 16-bit mono PNG, 16-bit mono/RGB TIFF. Pillow
neither writes nor faithfully reads 16-bit RGB PNG (it keeps the high byte), so such a file is
refused with a message rather than read at 8 bits. Files are written atomically
(:func:`_plenometry.atomic_output`).

Luminance
---------
RGB(A) images are reduced to luminance with the ITU-R BT.709 weights
``Y = 0.2126 R + 0.7152 G + 0.0722 B`` (:data:`LUMINANCE_WEIGHTS`) applied to the stored values
(no gamma decoding: a raw sensor image is linear, and a detector only needs a monotonic grey);
alpha is dropped. Values stay in the file's digital numbers (0..255 or 0..65535) as float64;
:attr:`RasterImage.bit_depth` keeps the depth so ``normalised`` maps them to [0, 1].
Pixel ``(x, y)`` is ``luminance[y, x]``; pixel centres at integer coordinates.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from _plenometry import atomic_output

from .errors import ImageReadError, ImageWriteError

__all__ = ["LUMINANCE_WEIGHTS", "RasterImage", "read_image", "luminance", "write_image", "IMAGE_SUFFIXES"]

#: ITU-R BT.709 luma weights for (R, G, B).
LUMINANCE_WEIGHTS = (0.2126, 0.7152, 0.0722)
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm")
_BIT_DEPTHS = {np.dtype(np.uint8): 8, np.dtype(np.uint16): 16}


@dataclass(frozen=True)
class RasterImage:
    """An image read from a file.

    Attributes
    ----------
    luminance : ndarray, shape (H, W), float64
        Luminance in the file's digital numbers (0 .. 2**bit_depth - 1); float images as stored.
    bit_depth : int
        8 or 16 for integer files, 32 or 64 for float TIFFs.
    channels : int
        Channels in the file (1 mono, 3 RGB, 4 RGBA; 2 grey + alpha).
    path : Path or None
        The file read.
    """

    luminance: np.ndarray
    bit_depth: int
    channels: int
    path: Path | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return self.luminance.shape

    @property
    def normalised(self) -> np.ndarray:
        """Luminance divided by the full-scale value ``2**bit_depth - 1`` (float files: as stored)."""
        if self.bit_depth in (8, 16):
            return self.luminance / float(2**self.bit_depth - 1)
        return self.luminance


def luminance(array: np.ndarray, *, name: str = "image") -> np.ndarray:
    """Mono float64 luminance of an ``(H, W)``, ``(H, W, 1|2|3|4)`` array (BT.709 weights).

    Parameters
    ----------
    array : ndarray
        Mono ``(H, W)``; grey + alpha ``(H, W, 2)``; RGB ``(H, W, 3)``; RGBA ``(H, W, 4)``.
    name : str
        Used in the error message.

    Returns
    -------
    ndarray, shape (H, W), float64
    """
    a = np.asarray(array)
    if a.ndim == 2:
        return a.astype(np.float64)
    if a.ndim == 3 and a.shape[2] in (1, 2):
        return a[..., 0].astype(np.float64)
    if a.ndim == 3 and a.shape[2] in (3, 4):
        w = np.asarray(LUMINANCE_WEIGHTS)
        return a[..., :3].astype(np.float64) @ w
    raise ImageReadError(f"{name}: expected a mono (H, W) or RGB(A) (H, W, 3|4) image, got shape {a.shape}")


def _read_tiff(path: Path) -> np.ndarray:
    import tifffile

    with tifffile.TiffFile(path) as tf:
        return tf.asarray()


def _read_pillow(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        if im.format == "PNG" and _png_is_16bit_colour(path):
            # Pillow silently keeps only the high byte of 16-bit RGB(A) PNGs
            raise ImageReadError(
                f"{path}: a 16-bit RGB PNG cannot be read without losing precision; save it as a 16-bit TIFF "
                "(or as 16-bit mono PNG)",
                path,
            )
        im.load()
        return np.asarray(im)


def _png_is_16bit_colour(path: Path) -> bool:
    # the PNG signature (8 bytes) is followed by the IHDR chunk: length, type, width, height,
    # then bit depth (byte 24) and colour type (byte 25; 2 = RGB, 6 = RGBA)
    with open(path, "rb") as fh:
        head = fh.read(26)
    return len(head) == 26 and head[12:16] == b"IHDR" and head[24] == 16 and head[25] in (2, 6)


_READERS = {".tif": _read_tiff, ".tiff": _read_tiff}


def read_array(path: str | os.PathLike, *, what: str = "image") -> np.ndarray:
    """The pixel array of an image file, as stored (uint8/uint16/float), errors as ImageReadError."""
    p = Path(path)
    if not p.exists():
        raise ImageReadError(f"{p}: no such file", p)
    if p.is_dir():
        raise ImageReadError(f"{p}: is a directory, expected an {what} file", p)
    reader = _READERS.get(p.suffix.lower(), _read_pillow)
    try:
        return reader(p)
    except ImageReadError:
        raise
    except (OSError, ValueError, SyntaxError, IndexError, KeyError, EOFError) as exc:
        # Pillow: UnidentifiedImageError(OSError), "truncated" OSError; tifffile: TiffFileError(ValueError)
        raise ImageReadError(f"{p}: cannot read it as an {what} ({type(exc).__name__}: {exc})", p) from None


def read_image(path: str | os.PathLike) -> RasterImage:
    """Read a total-focus or raw image (8/16-bit mono/RGB PNG or TIFF, or float TIFF).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    RasterImage
        Luminance as float64 (BT.709 for RGB), bit depth and channel count.

    Raises
    ------
    ImageReadError
        Missing, unreadable, truncated file; an unsupported pixel type or shape.
    """
    p = Path(path)
    a = read_array(p, what="image")
    if a.dtype == np.bool_:
        a = a.astype(np.uint8) * 255
        bits = 8
    elif a.dtype in _BIT_DEPTHS:
        bits = _BIT_DEPTHS[a.dtype]
    elif a.dtype.kind == "f":
        bits = 8 * a.dtype.itemsize
    else:
        raise ImageReadError(f"{p}: unsupported pixel type {a.dtype}; expected 8/16-bit integers or float", p)
    if a.ndim == 3 and a.shape[0] in (3, 4) and a.shape[2] not in (1, 2, 3, 4):
        a = np.moveaxis(a, 0, -1)  # planar TIFF (C, H, W)
    try:
        lum = luminance(a, name=str(p))
    except ImageReadError as exc:
        raise ImageReadError(str(exc), p) from None
    if lum.size == 0:
        raise ImageReadError(f"{p}: the image is empty (shape {a.shape})", p)
    channels = 1 if a.ndim == 2 else a.shape[2]
    return RasterImage(luminance=lum, bit_depth=bits, channels=channels, path=p)


def _as_integer_image(array: np.ndarray, bit_depth: int) -> np.ndarray:
    a = np.asarray(array)
    dtype = {8: np.uint8, 16: np.uint16}.get(bit_depth)
    if dtype is None:
        raise ImageWriteError(f"bit_depth: expected 8 or 16, got {bit_depth!r}")
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (3, 4)):
        raise ImageWriteError(f"array: expected (H, W) or (H, W, 3|4), got shape {a.shape}")
    if a.dtype.kind == "f":
        if not np.isfinite(a).all():
            raise ImageWriteError("array: NaN or infinite values cannot be written to an integer image")
        top = 2**bit_depth - 1
        if a.min() < 0 or a.max() > top:
            raise ImageWriteError(
                f"array: float values must lie in [0, {top}] for {bit_depth}-bit, got [{a.min():g}, {a.max():g}]"
            )
        return np.rint(a).astype(dtype)
    if a.dtype.kind in "ui":
        top = 2**bit_depth - 1
        if a.size and (a.min() < 0 or a.max() > top):
            raise ImageWriteError(
                f"array: values must lie in [0, {top}] for {bit_depth}-bit, got [{a.min()}, {a.max()}]"
            )
        return a.astype(dtype)
    raise ImageWriteError(f"array: unsupported dtype {a.dtype}")


def write_image(path: str | os.PathLike, array: np.ndarray, *, bit_depth: int = 8, overwrite: bool = False) -> Path:
    """Write an 8/16-bit mono or RGB image atomically, as PNG or TIFF (by the suffix).

    Parameters
    ----------
    path : path-like
        ``.png``, ``.tif`` or ``.tiff``.
    array : ndarray, shape (H, W) or (H, W, 3|4)
        Integer values, or floats already in digital numbers ``[0, 2**bit_depth - 1]`` (rounded).
    bit_depth : {8, 16}
    overwrite : bool, default False

    Returns
    -------
    Path

    Raises
    ------
    ImageWriteError
        Unsupported suffix/shape/dtype, values out of range, 16-bit RGB PNG (use TIFF).
    """
    p = Path(path)
    a = _as_integer_image(array, bit_depth)
    suffix = p.suffix.lower()
    if suffix in (".tif", ".tiff"):
        import tifffile

        with atomic_output(p, overwrite=overwrite) as tmp:
            tifffile.imwrite(tmp, a, photometric="rgb" if a.ndim == 3 else "minisblack")
        return p
    if suffix == ".png":
        if bit_depth == 16 and a.ndim == 3:
            raise ImageWriteError(f"{p}: 16-bit RGB cannot be written as PNG here; use a .tif path")
        from PIL import Image

        with atomic_output(p, overwrite=overwrite) as tmp:
            # zlib level 1: lossless all the same; Pillow's default (6) took twice as long on the
            # demo's 2.3 MP images for files 2-20 % smaller
            Image.fromarray(a).save(tmp, format="PNG", compress_level=1)
        return p
    raise ImageWriteError(f"{p}: unsupported suffix {p.suffix!r}; expected .png, .tif or .tiff")
