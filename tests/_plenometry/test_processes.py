"""The suite's worker processes come from a fork server with the suite preloaded."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import subprocess
import sys
from pathlib import Path

import pytest

from _plenometry import processes

ROOT = Path(__file__).resolve().parents[2]

# run in a fresh interpreter: the fork server is one per process, and this test process may have
# started it already with another test's modules
_SCRIPT = """
import json, os
from concurrent.futures import ProcessPoolExecutor
from _plenometry.processes import worker_context
from tests.helpers.process_probe import probe

if __name__ == "__main__":
    ctx = worker_context(("email.mime.text",))
    names = ["email.mime.text", "numpy", "open3d", "numba", "xml.dom.minidom"]
    with ProcessPoolExecutor(2, mp_context=ctx) as pool:
        out = [pool.submit(probe, names).result() for _ in range(3)]
    env_after = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    print(json.dumps({"method": ctx.get_start_method(), "me": os.getpid(), "out": out, "env_after": env_after}))
"""


def _run_probe(tmp_path, **env_vars):
    script = tmp_path / "probe_pool.py"
    script.write_text(_SCRIPT)
    env = {k: v for k, v in os.environ.items() if k not in processes.WORKER_THREADS_ENV}
    env.update(PYTHONPATH=str(ROOT), **env_vars)
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.skipif("forkserver" not in mp.get_all_start_methods(), reason="the platform has no fork server")
def test_workers_are_forked_from_a_server_that_has_imported_the_asked_modules(tmp_path):
    got = _run_probe(tmp_path)
    assert got["method"] == "forkserver"
    for r in got["out"]:
        # the caller's module and the suite's defaults were imported before the task ran; a module
        # nobody asked for was not (so the flags are not always true)
        assert r["loaded"] == {
            "email.mime.text": True, "numpy": True, "open3d": True, "numba": True, "xml.dom.minidom": False
        }  # fmt: skip
        # numba's CPU target was set up in the server; a compiled kernel still runs right in the fork
        assert r["kernel_rows"] == [[0.0, 1.0, 2.0], [6.0, 7.0, 8.0], [9.0, 10.0, 11.0]]
        assert r["ppid"] != got["me"]  # forked by the server, not by the caller
    assert len({r["ppid"] for r in got["out"]}) == 1  # one server for the pool
    for r in got["out"]:  # one thread per native pool in each worker ...
        assert r["env"] == processes.WORKER_THREADS_ENV
        assert r["numba_threads"] == 1
        if r["threads_before"] > 0:  # ... so a large BLAS product starts no helper thread
            assert r["threads_after"] == r["threads_before"]
    assert got["env_after"] == {"OMP_NUM_THREADS": None, "OPENBLAS_NUM_THREADS": None}  # the caller's is untouched


@pytest.mark.skipif("forkserver" not in mp.get_all_start_methods(), reason="the platform has no fork server")
@pytest.mark.skipif(not os.path.isdir("/proc/self/task") or (os.cpu_count() or 1) < 2, reason="counts threads in /proc")
def test_a_thread_count_the_user_set_is_kept_for_the_workers(tmp_path):
    got = _run_probe(tmp_path, OPENBLAS_NUM_THREADS="2")
    for r in got["out"]:
        assert r["env"]["OPENBLAS_NUM_THREADS"] == "2"
        assert r["env"]["OMP_NUM_THREADS"] == "1"  # the ones the user left unset still get one thread
        # two OpenBLAS threads: the product has a helper thread (so the check above is not vacuous)
        assert r["threads_after"] >= 2
    assert got["env_after"]["OPENBLAS_NUM_THREADS"] == "2"


def test_without_a_fork_server_the_workers_are_spawned(monkeypatch):
    monkeypatch.setattr(processes.mp, "get_all_start_methods", lambda: ["spawn"])
    assert processes.worker_context(("json",)).get_start_method() == "spawn"
