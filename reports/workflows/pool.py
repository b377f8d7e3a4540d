"""One pool of worker processes for a whole workflow run (the demo: simulate, assess, side tables).

Starting a worker costs its imports, so the demo starts its workers once and hands the same pool
to every stage. The workers are not forks of this process: the parent ray-casts with open3d (TBB
threads) and numba runs its kernels on OpenMP threads, and neither survives a fork in the child.
They are forked from a server that has imported the suite and run nothing
(:func:`_plenometry.processes.worker_context`), or spawned where a platform has no fork server.
With one worker the "pool" runs each task at once in this process, so a run with ``workers=1``
uses no process at all.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from typing import Any

__all__ = ["InlinePool", "WORKER_MODULES", "done_future", "start_worker_server", "worker_pool"]

#: What the workflows' tasks import (the simulator, the camera commands, and the assessment,
#: whose pool comes later and shares the fork server: _plenometry.processes)
WORKER_MODULES = (
    "reports.cli",  # what the ``plenometry`` program imports, which each worker imports as its main
    "plenoptic",
    "reports.workflows.file_demo",
    "reports.workflows.project",
    "metrology.batch",
    "metrology.pipeline",
    "metrology.io",
)


def done_future(value: Any) -> Future:
    """A future that holds ``value`` already (for work done in this process)."""
    fut: Future = Future()
    fut.set_result(value)
    return fut


class InlinePool:
    """The pool's interface for one worker: each task runs at once, in this process."""

    n_workers = 1
    is_process_pool = False

    def submit(self, fn: Callable, *args: Any, **kwargs: Any) -> Future:
        return done_future(fn(*args, **kwargs))


def _n_workers(workers: int | None) -> int:
    return int(workers) if workers is not None else max(1, os.cpu_count() or 1)


def start_worker_server(workers: int | None) -> bool:
    """Start the workers' fork server now, before this process's own heavy imports; True if started.

    The server imports :data:`WORKER_MODULES` (numpy, scipy, open3d and the suite: 4.5-7 s on
    the 2.0 GHz 2-core machine) before it forks a worker, and the first ``submit`` of a pool waits
    for that. Started at the top of a command, its imports run beside the command's own, which
    otherwise ran first, one core idle. Nothing is started for one worker (no process is used).
    """
    if _n_workers(workers) <= 1:
        return False
    from _plenometry.processes import worker_context

    worker_context(WORKER_MODULES)
    return True


@contextlib.contextmanager
def worker_pool(workers: int | None) -> Iterator[Any]:
    """Spawned worker processes (default: one per core), or an :class:`InlinePool` when the run has
    one worker (``workers=1``, or a single core).

    Yields an executor with ``submit`` and two attributes: ``n_workers`` and
    ``is_process_pool`` (False for the inline pool). Processes start at the first ``submit``.
    """
    from concurrent.futures import ProcessPoolExecutor

    from _plenometry.processes import worker_context

    n = _n_workers(workers)
    if n <= 1:
        yield InlinePool()
        return
    with ProcessPoolExecutor(max_workers=n, mp_context=worker_context(WORKER_MODULES)) as pool:
        pool.n_workers = n  # type: ignore[attr-defined]
        pool.is_process_pool = True  # type: ignore[attr-defined]
        yield pool
