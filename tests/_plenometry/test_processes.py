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
    names = ["email.mime.text", "numpy", "open3d", "xml.dom.minidom"]
    with ProcessPoolExecutor(2, mp_context=ctx) as pool:
        out = [pool.submit(probe, names).result() for _ in range(3)]
    print(json.dumps({"method": ctx.get_start_method(), "me": os.getpid(), "out": out}))
"""


@pytest.mark.skipif("forkserver" not in mp.get_all_start_methods(), reason="the platform has no fork server")
def test_workers_are_forked_from_a_server_that_has_imported_the_asked_modules(tmp_path):
    script = tmp_path / "probe_pool.py"
    script.write_text(_SCRIPT)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["method"] == "forkserver"
    for r in got["out"]:
        # the caller's module and the suite's defaults were imported before the task ran; a module
        # nobody asked for was not (so the flags are not always true)
        assert r["loaded"] == {"email.mime.text": True, "numpy": True, "open3d": True, "xml.dom.minidom": False}
        assert r["ppid"] != got["me"]  # forked by the server, not by the caller
    assert len({r["ppid"] for r in got["out"]}) == 1  # one server for the pool


def test_without_a_fork_server_the_workers_are_spawned(monkeypatch):
    monkeypatch.setattr(processes.mp, "get_all_start_methods", lambda: ["spawn"])
    assert processes.worker_context(("json",)).get_start_method() == "spawn"
