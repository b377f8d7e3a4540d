"""Drawing the report's matplotlib figures: one figure to PNG + SVG bytes, or many in parallel.

The report's figures are independent drawing functions, and drawing them (matplotlib's Agg and
SVG renderers, single-threaded) was most of the report stage (17 s of the quick demo's 30 s
report, 7 s of it one forest plot of 45 panels). :func:`draw_all` draws them in forked worker
processes — fork, because the drawing functions are closures over the run's tables, which
cannot be pickled — and falls back to drawing in this process whatever a worker did not
return (an error, a broken pool, a hang past ``timeout_s``), so a figure is never lost. The
bytes are those the serial path gives (pinned metadata and SVG hash salt, the same rc settings).
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["render_figure", "draw_all", "default_workers"]

#: the drawing functions of the current :func:`draw_all` call, read by the forked workers
_JOBS: list[Callable[[], Any]] = []


def render_figure(fig_fn: Callable[[], Any]) -> tuple[bytes, bytes]:
    """Call a drawing function and return its figure as (PNG at 110 dpi, SVG) bytes; the figure is closed."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    # SVG text as text (small and fast); a fixed hash salt makes the SVG's ids, and so its bytes,
    # the same in every process and run (matplotlib salts them with a fresh uuid otherwise)
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "plenometry"}):
        fig = fig_fn()
        png, svg = io.BytesIO(), io.BytesIO()
        try:
            # savefig draws the whole figure once more, discarded, before its real draw whenever the
            # figure has a layout engine (for constrained layout to settle); the placeholder that
            # fig.tight_layout() leaves does nothing, so that draw was waste: dropped, the positions stay
            if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
                _drop_layout_engine(fig)
            # the charts use constrained layout, so no tight-bbox pass; metadata pinned for identical files
            fig.savefig(png, format="png", dpi=110, metadata={"Software": None})
            # the SVG keeps the layout the PNG's draw computed: solving it again (at the SVG's 72 dpi,
            # the same positions but for pixel rounding) was up to a third of a many-panel figure's time.
            # No engine at all, not set_layout_engine("none"): that leaves a placeholder, and with it
            # the discarded draw (4 draws per figure in all, now 3, or 2 after tight_layout)
            _drop_layout_engine(fig)
            fig.savefig(svg, format="svg", metadata={"Date": None})
        finally:
            plt.close(fig)
    return png.getvalue(), svg.getvalue()


def _drop_layout_engine(fig: Any) -> None:
    """No layout engine on ``fig``; its axes keep the positions the last layout gave them."""
    import matplotlib

    # set_layout_engine(None) takes the rc's engine when one is configured: none here
    with matplotlib.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)


def _render_job(index: int) -> tuple[bytes, bytes]:
    return render_figure(_JOBS[index])


def default_workers() -> int:
    """Worker processes for :func:`draw_all`: the cores this process may use, at most 4."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(4, n))


def draw_all(
    fig_fns: Sequence[Callable[[], Any]], *, workers: int | None = None, timeout_s: float = 600.0
) -> list[tuple[bytes, bytes]]:
    """Draw every function's figure; (PNG, SVG) bytes in the order given.

    Parameters
    ----------
    fig_fns : sequence of callables returning a matplotlib Figure
    workers : int, optional
        Processes; default :func:`default_workers`. 1, a single figure, or a platform without
        ``fork`` draws in this process.
    timeout_s : float, default 600
        The longest wait for the workers as a whole; what they have not returned by then is
        drawn here.
    """
    import multiprocessing as mp

    fns = list(fig_fns)
    n_workers = default_workers() if workers is None else max(1, int(workers))
    out: list[tuple[bytes, bytes] | None] = [None] * len(fns)
    if n_workers > 1 and len(fns) > 1 and "fork" in mp.get_all_start_methods():
        from concurrent.futures import ProcessPoolExecutor, wait

        global _JOBS
        _JOBS = fns  # set before the pool forks: the workers inherit it
        pool = ProcessPoolExecutor(max_workers=min(n_workers, len(fns)), mp_context=mp.get_context("fork"))
        try:
            futures = {pool.submit(_render_job, i): i for i in range(len(fns))}
            done, _ = wait(futures, timeout=timeout_s)
            for f in done:
                if f.exception() is None:
                    out[futures[f]] = f.result()
        except Exception:  # noqa: BLE001 - a broken pool loses nothing: the rest is drawn below
            pass
        finally:
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:  # a hung worker must not outlive the report
                if proc.is_alive():
                    proc.kill()
            _JOBS = []
    # serially: everything when not parallel, and what the workers did not return (the error of a
    # failing drawing function is then raised here, as in the serial report)
    return [r if r is not None else render_figure(fns[i]) for i, r in enumerate(out)]
