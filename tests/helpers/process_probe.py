"""A task for the worker-process tests: what the worker had imported before it ran, and who forked it."""

from __future__ import annotations

import os
import sys
import tempfile

from _plenometry.processes import WORKER_THREADS_ENV


def probe(names: list[str]) -> dict:
    """``{"loaded": {name: already imported?}, "ppid": parent pid, "pid": pid, "env": thread variables,
    "threads_before"/"threads_after": this process's threads around a BLAS product, "numba_threads",
    "kernel_rows": the rows a compiled reader kernel kept}``."""
    loaded = {n: n in sys.modules for n in names}
    import numba
    import numpy as np

    from metrology.io import write_cloud
    from metrology.io.registry import read_cloud

    # a cached compiled kernel (the reader's gather) runs in the fork: the finite rows, in order
    pts = np.arange(12, dtype=np.float64).reshape(4, 3)
    pts[1, 2] = np.nan
    with tempfile.TemporaryDirectory() as tmp:
        read = read_cloud(write_cloud(os.path.join(tmp, "p.pcd"), pts)).points_mm.tolist()

    a = np.random.default_rng(0).random((400, 400))
    before = len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task") else -1
    for _ in range(3):
        a = a @ a / 400.0  # large enough for OpenBLAS to hand it to its threads, if it has any
    after = len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task") else -1
    return {
        "loaded": loaded,
        "ppid": os.getppid(),
        "pid": os.getpid(),
        "env": {k: os.environ.get(k) for k in WORKER_THREADS_ENV},
        "threads_before": before,
        "threads_after": after,
        "numba_threads": int(numba.config.NUMBA_NUM_THREADS),
        "kernel_rows": read,
    }
