"""Overlay images: the detected circle-grid dots and their ids drawn over the input image.

So a person can check a detection at a glance: each dot's centre (cross), its equivalent
circle, its ``row,col`` id, the orientation mark in another colour, a one-line caption.
Drawn with Pillow (imported inside the function); written atomically as PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["detection_overlay"]


#: Palette of the overlay: grey levels 0..253 (black to white), then the two marking colours. A
#: palette image is a byte per pixel: its PNG encodes in a quarter of the time of the RGB one
#: (0.06 s against 0.25 s for 1920 x 1200, compress level 1) and is half the size; the print's
#: grey keeps 254 of its 256 levels.
_GREY_LEVELS = 254
_DOT, _MARK = 254, 255
_BLACK, _WHITE = 0, _GREY_LEVELS - 1
_PALETTE = [round(i * 255 / (_GREY_LEVELS - 1)) for i in range(_GREY_LEVELS) for _ in range(3)] + [
    0, 200, 255,  # dots
    255, 64, 0,  # the orientation mark
]  # fmt: skip


def _to_grey_index(luminance: np.ndarray) -> np.ndarray:
    """(H, W) uint8 palette indices: the luminance stretched between its 0.5 and 99.5 percentiles."""
    a = np.asarray(luminance, dtype=np.float64)
    lo, hi = np.percentile(a[:: max(1, a.shape[0] // 500), :: max(1, a.shape[1] // 500)], [0.5, 99.5])
    g = np.clip((a - lo) / max(hi - lo, 1e-12), 0.0, 1.0)
    return np.rint(g * (_GREY_LEVELS - 1)).astype(np.uint8)


def detection_overlay(
    path: str | Path,
    luminance: np.ndarray,
    dots,
    *,
    caption: str = "",
    protected=(),
    overwrite: bool = False,
) -> Path:
    """Write ``path`` (PNG): the image with the detected dots and ids.

    Parameters
    ----------
    path : path
    luminance : ndarray (H, W)
    dots : pandas.DataFrame
        Columns ``x_px, y_px, radius_px, row, col, is_mark`` (``targets.detection`` output).
    caption : str
    protected : iterable of path
        Inputs that must not be overwritten.
    overwrite : bool, default False
    """
    import io

    from PIL import Image, ImageDraw

    from _plenometry import atomic_write_bytes

    grey = _to_grey_index(luminance)
    im = Image.frombytes("P", (grey.shape[1], grey.shape[0]), grey.tobytes())
    im.putpalette(_PALETTE)
    draw = ImageDraw.Draw(im)  # colours are palette indices
    h, w = luminance.shape
    scale = max(1.0, min(h, w) / 600.0)
    for d in dots.itertuples(index=False):
        colour = _MARK if d.is_mark else _DOT
        r = float(d.radius_px)
        draw.ellipse([d.x_px - r, d.y_px - r, d.x_px + r, d.y_px + r], outline=colour, width=max(1, int(scale)))
        c = 3 * scale
        draw.line([d.x_px - c, d.y_px, d.x_px + c, d.y_px], fill=colour, width=1)
        draw.line([d.x_px, d.y_px - c, d.x_px, d.y_px + c], fill=colour, width=1)
        draw.text((d.x_px + 0.75 * r, d.y_px + 0.75 * r), f"{d.row},{d.col}", fill=colour)
    if caption:
        draw.rectangle([0, 0, w, 14 * scale], fill=_BLACK)
        draw.text((4, 2), caption, fill=_WHITE)
    buf = io.BytesIO()
    im.save(buf, format="PNG", compress_level=1)  # lossless; the default level took twice as long
    return atomic_write_bytes(path, buf.getvalue(), overwrite=overwrite, protected=protected)
