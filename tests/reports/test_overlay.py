"""reports.overlay: the detected dots drawn over the image, in a palette PNG that keeps the image's grey."""

from __future__ import annotations

import numpy as np
import pandas as pd
from PIL import Image

from reports.overlay import detection_overlay


def test_the_overlay_keeps_the_stretched_grey_and_marks_dots_and_the_orientation_mark(tmp_path):
    rng = np.random.default_rng(4)
    lum = np.clip(rng.normal(0.5, 0.15, (240, 320)), 0, 1)  # a noisy print, no flat stretch
    dots = pd.DataFrame(
        {"x_px": [60.0, 200.0], "y_px": [120.0, 60.0], "radius_px": [9.0, 12.0], "row": [0, 1], "col": [0, 2],
         "is_mark": [False, True]}
    )  # fmt: skip
    path = detection_overlay(tmp_path / "o.png", lum, dots, caption="two dots")
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    assert rgb.shape == (240, 320, 3)
    # each dot's centre cross in its colour: dots cyan, the orientation mark orange
    assert tuple(rgb[120, 60]) == (0, 200, 255) and tuple(rgb[60, 200]) == (255, 64, 0)
    # away from the drawing the pixels are the luminance stretched between its 0.5 and 99.5
    # percentiles, grey: within one 8-bit level (254 grey levels instead of 256)
    lo, hi = np.percentile(lum, [0.5, 99.5])
    want = np.rint(np.clip((lum - lo) / (hi - lo), 0, 1) * 255)
    clear = np.ones(lum.shape, dtype=bool)
    clear[:20] = False  # the caption bar
    for x, y in ((60, 120), (200, 60)):
        clear[max(0, y - 40) : y + 40, max(0, x - 40) : x + 60] = False  # circle, cross and id label
    px = rgb[clear]
    assert (px[:, 0] == px[:, 1]).all() and (px[:, 1] == px[:, 2]).all()  # grey
    grey = px[:, 0]
    assert np.abs(grey - want[clear]).max() <= 1
    assert grey.min() == 0 and grey.max() == 255  # black and white are kept
    # the caption: white text on a black bar
    bar = rgb[:10].reshape(-1, 3)
    assert {(0, 0, 0), (255, 255, 255)} <= set(map(tuple, bar))
