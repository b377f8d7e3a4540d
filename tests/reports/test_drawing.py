"""reports.drawing: the report's figures drawn in forked workers give the serial bytes, and a worker
that fails or hangs loses no figure."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from reports.drawing import draw_all, render_figure


def _line(k: int):
    def draw():
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(2, 1.5))
        ax.plot(np.arange(10), np.arange(10) ** (1 + 0.1 * k))
        return fig

    return draw


def test_parallel_png_bytes_equal_the_serial_ones():
    fns = [_line(k) for k in range(5)]
    serial = [render_figure(f) for f in fns]
    parallel = draw_all(fns, workers=2)
    # metadata and the SVG hash salt are pinned: the same bytes from a worker as from here
    assert parallel == serial


def test_a_failing_drawing_raises_its_own_error():
    def broken():
        raise ValueError("face_maps: no faces")

    with pytest.raises(ValueError, match="face_maps: no faces"):
        draw_all([_line(0), broken, _line(1)], workers=2)


def test_a_worker_that_hangs_is_replaced_by_drawing_here():
    parent = os.getpid()
    slow = _line(3)

    def hangs_in_a_worker():
        if os.getpid() != parent:  # a deadlocked child (fork after threads), not a slow figure
            time.sleep(3600)
        return slow()

    t0 = time.perf_counter()
    out = draw_all([_line(0), hangs_in_a_worker], workers=2, timeout_s=3.0)
    assert out[1][0] == render_figure(slow)[0]
    # the wait is bounded by timeout_s (3 s) plus drawing; an hour would mean the hang was waited out
    assert time.perf_counter() - t0 < 60.0
