"""The start method of the suite's worker processes: a fork server with the suite preloaded.

A spawned worker is a fresh interpreter that imports numpy, scipy, open3d, numba and the suite
before its first task: 3.6 s of CPU each on a 2.0 GHz core, paid again by every pool. A *fork
server* imports them once (:func:`worker_context` names the modules), and every worker is then
forked from it, already imported. The server itself never runs the suite's work — no open3d/TBB
ray cast, no numba OpenMP kernel — so its children start as clean as spawned ones (a fork of
the parent would inherit its running thread pools, which do not survive a fork). Where a
platform has no fork server (Windows), the workers are spawned as before.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Sequence
from multiprocessing.context import BaseContext

__all__ = ["PRELOAD", "worker_context"]

#: Modules every worker imports; a caller adds its own packages' modules. Not ``__main__``: the
#: server would run a script that lacks the ``if __name__ == "__main__":`` guard (a spawned or
#: forked worker that imports such a script stops with multiprocessing's bootstrapping error).
PRELOAD: tuple[str, ...] = ("numpy", "scipy.spatial", "open3d")

_asked: list[str] = []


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
    return ctx
