"""The start method of the suite's worker processes: a fork server with the suite preloaded.

A spawned worker is a fresh interpreter that imports numpy, scipy, open3d, numba and the suite
before its first task: 3.6 s of CPU each on a 2.0 GHz core, paid again by every pool. A *fork
server* imports them once (:func:`worker_context` names the modules), and every worker is then
forked from it, already imported. The server itself never runs the suite's work — no open3d/TBB
ray cast, no numba OpenMP kernel — so its children start as clean as spawned ones (a fork of
the parent would inherit its running thread pools, which do not survive a fork). Where a
platform has no fork server (Windows), the workers are spawned as before.

The server starts with one thread per native pool (:data:`WORKER_THREADS_ENV`): a pool is sized
to the cores, so each worker is one unit of parallelism, as Dask's nanny sets up its workers.
Left at their defaults, two workers on two cores each woke a second OpenBLAS and OpenMP thread
that spun while the other worker needed the core. On the 2.0 GHz 2-core machine the shared pose
of two concurrent assessments took 0.42–0.45 s, against 0.25–0.36 s with one thread each (0.27 s
alone), and ``assess_files`` on the demo's 60 clouds (five methods, two workers) took 136–137 s of
CPU (perf's task-clock), against 121–132 s. A value the user has set in the environment is kept.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
from collections.abc import Iterator, Mapping, Sequence
from multiprocessing.context import BaseContext

__all__ = ["PRELOAD", "WORKER_THREADS_ENV", "worker_context"]

#: Modules every worker imports (numba with its CPU target set up: :mod:`_plenometry.numba_target`);
#: a caller adds its own packages' modules. Not ``__main__``: the
#: server would run a script that lacks the ``if __name__ == "__main__":`` guard (a spawned or
#: forked worker that imports such a script stops with multiprocessing's bootstrapping error).
PRELOAD: tuple[str, ...] = ("numpy", "scipy.spatial", "open3d", "_plenometry.numba_target")

#: The fork server's (and so every worker's) thread counts of the native pools: OpenBLAS (numpy,
#: scipy), the OpenMP runtime inside open3d (not reachable after start-up: libOpen3D links it
#: statically and exports no omp_set_num_threads), MKL where numpy uses it, and numba's kernels
WORKER_THREADS_ENV: dict[str, str] = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}

_asked: list[str] = []


@contextlib.contextmanager
def _environment(defaults: Mapping[str, str]) -> Iterator[None]:
    """``os.environ`` with ``defaults`` for the variables it lacks, restored afterwards."""
    added = [k for k in defaults if k not in os.environ]
    for k in added:
        os.environ[k] = defaults[k]
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def worker_context(preload: Sequence[str] = ()) -> BaseContext:
    """The multiprocessing context for a pool of the suite's workers.

    Parameters
    ----------
    preload : sequence of str
        Module names the caller's tasks import, added to :data:`PRELOAD`. The fork server starts
        with the first pool of a process and keeps the modules asked for until then; a module
        it did not preload is imported by each worker at its first task, as a spawned one would.

    Returns
    -------
    multiprocessing context
        ``forkserver`` (``spawn`` where the platform has none).
    """
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    for name in (*PRELOAD, *preload):
        if name not in _asked:
            _asked.append(name)
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(list(_asked))  # read when the server starts; a running one keeps its own
    from multiprocessing import forkserver

    # started here, not lazily at the pool's first worker, so that it starts in this environment
    # (the libraries read their thread counts when the server imports them); this process's own
    # libraries were loaded before and keep theirs
    with _environment(WORKER_THREADS_ENV):
        forkserver.ensure_running()
    return ctx
