"""The sharpness-curve figure renders PNG and SVG from an experiment's data."""

from __future__ import annotations

import pandas as pd

from reports.lightfield_figures import sharpness_curves_figure


def test_figure_has_png_and_svg_with_every_object():
    curves = pd.DataFrame(
        {"object": ["a"] * 3 + ["b"] * 3, "a": [0, 1 / 9, 2 / 9] * 2, "normalised": [0.5, 1, 0.6, 1, 0.7, 0.2]}
    )
    table = pd.DataFrame({"object": ["a", "b"], "a_placed": [1 / 9, 0.0], "distance_mm": [9180.0, 1e5]})
    fig = sharpness_curves_figure(curves, table, denominator=9)
    assert fig.png.startswith(b"\x89PNG")
    svg = fig.svg.decode()
    assert "2/9" in svg  # ticks labelled k/denominator
    assert "918 cm" in svg  # the placed object's model distance, in cm as the seed's figure
    assert svg.count("<path") > 2


def test_ticks_can_carry_the_predicted_distances():
    curves = pd.DataFrame({"object": ["r"] * 3, "a": [0.0, 1 / 9, 2 / 9], "normalised": [0.4, 1.0, 0.5]})
    fig = sharpness_curves_figure(
        curves, None, denominator=9, distances_mm={0.0: float("inf"), 1 / 9: 9180.0, 2 / 9: 4600.0}
    )
    svg = fig.svg.decode()
    assert "918 cm" in svg and "460 cm" in svg and "∞" in svg


def test_raw_views_figure_shows_the_crop_and_both_maps():
    import numpy as np

    from reports.lightfield_figures import raw_views_figure

    raw = (np.arange(200 * 240, dtype=np.uint16).reshape(200, 240) % 4096).astype(np.uint16)
    vmap = np.full((100, 120), 3.0, dtype=np.float32)
    vmap[:10] = np.nan  # holes are allowed (shown white)
    fig = raw_views_figure(raw, vmap, np.ones((100, 120)), (40, 30, 60, 50), step_px=2)
    assert fig.png.startswith(b"\x89PNG") and b"<svg" in fig.svg
    assert "crop" in fig.caption and fig.name == "raw_views"
