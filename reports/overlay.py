"""Overlay images: the detected circle-grid dots and their ids drawn over the input image.

So a person can check a detection at a glance: each dot's centre (cross), its equivalent
circle, its ``row,col`` id, the orientation mark in another colour, a one-line caption.
Drawn with Pillow (imported inside the function); written atomically as PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["detection_overlay"]


def _to_rgb8(luminance: np.ndarray) -> np.ndarray:
    a = np.asarray(luminance, dtype=np.float64)
    lo, hi = np.percentile(a[:: max(1, a.shape[0] // 500), :: max(1, a.shape[1] // 500)], [0.5, 99.5])
    g = np.clip((a - lo) / max(hi - lo, 1e-12), 0.0, 1.0)
    g8 = np.rint(g * 255).astype(np.uint8)
    return np.repeat(g8[..., None], 3, axis=2)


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

    im = Image.fromarray(_to_rgb8(luminance))
    draw = ImageDraw.Draw(im)
    h, w = luminance.shape
    scale = max(1.0, min(h, w) / 600.0)
    for d in dots.itertuples(index=False):
        colour = (255, 64, 0) if d.is_mark else (0, 200, 255)
        r = float(d.radius_px)
        draw.ellipse([d.x_px - r, d.y_px - r, d.x_px + r, d.y_px + r], outline=colour, width=max(1, int(scale)))
        c = 3 * scale
        draw.line([d.x_px - c, d.y_px, d.x_px + c, d.y_px], fill=colour, width=1)
        draw.line([d.x_px, d.y_px - c, d.x_px, d.y_px + c], fill=colour, width=1)
        draw.text((d.x_px + 0.75 * r, d.y_px + 0.75 * r), f"{d.row},{d.col}", fill=colour)
    if caption:
        draw.rectangle([0, 0, w, 14 * scale], fill=(0, 0, 0))
        draw.text((4, 2), caption, fill=(255, 255, 255))
    buf = io.BytesIO()
    im.save(buf, format="PNG", compress_level=1)  # lossless; the default level took twice as long
    return atomic_write_bytes(path, buf.getvalue(), overwrite=overwrite, protected=protected)
