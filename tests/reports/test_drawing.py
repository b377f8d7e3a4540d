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


def _panels(layout: str):
    def draw():
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 2, figsize=(4, 3), layout="constrained" if layout == "constrained" else None)
        for k, ax in enumerate(axes.flat):
            ax.bar(np.arange(7), np.arange(7) ** (1 + 0.2 * k), label="bars")
            ax.set_title(f"panel {k}")
            ax.set_xticks(np.arange(7), [f"r{k}c{j}" for j in range(7)], rotation=90)
            ax.legend(loc="best")
        if layout == "tight":
            fig.tight_layout()
        return fig

    return draw


@pytest.mark.parametrize("layout", ["constrained", "tight"])
def test_a_figure_is_drawn_once_per_file_plus_the_layout_pass_and_keeps_its_bytes(layout, monkeypatch):
    import io

    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    # the bytes of the plain sequence: savefig PNG, the layout frozen, savefig SVG (each savefig
    # of a figure with a layout engine, even a placeholder, draws it once more before its real draw)
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "plenometry"}):
        fig = _panels(layout)()
        png, svg = io.BytesIO(), io.BytesIO()
        fig.savefig(png, format="png", dpi=110, metadata={"Software": None})
        fig.set_layout_engine("none")
        fig.savefig(svg, format="svg", metadata={"Date": None})
        plt.close(fig)
    draws = []
    real = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, renderer: draws.append(1) or real(self, renderer))
    got = render_figure(_panels(layout))
    assert got == (png.getvalue(), svg.getvalue())
    # constrained layout needs its settling draw before the PNG; tight_layout's placeholder needs none
    assert len(draws) == (3 if layout == "constrained" else 2)
