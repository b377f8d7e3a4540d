"""plenometry demo starts its workers' fork server before its own heavy imports."""

from __future__ import annotations

import subprocess
import sys

import pytest

_PROBE = """
import sys
from multiprocessing import forkserver
from reports.workflows.pool import start_worker_server
started = start_worker_server({workers})
pid = forkserver._forkserver._forkserver_pid
heavy = sorted(m for m in ("pandas", "metrology", "plenoptic", "open3d") if m in sys.modules)
print(started, pid is not None, heavy)
"""


@pytest.mark.parametrize(("workers", "expected"), [(2, "True True []"), (None, None), (1, "False False []")])
def test_the_server_starts_for_a_pool_and_the_caller_stays_light(workers, expected):
    if sys.platform.startswith("win"):
        pytest.skip("no fork server on Windows")
    out = subprocess.run(
        [sys.executable, "-c", _PROBE.format(workers=workers)], capture_output=True, text=True, check=True, timeout=120
    )
    if expected is None:  # one per core: a server unless this machine has a single core
        import os

        expected = "True True []" if (os.cpu_count() or 1) > 1 else "False False []"
    assert out.stdout.strip() == expected, out.stderr[-2000:]


def test_the_workflow_names_load_on_first_use_and_simulate_is_the_function():
    code = (
        "import sys, reports.workflows as w; light = 'pandas' not in sys.modules; "
        "import reports.workflows.simulate; from reports.workflows import simulate; "
        "print(light, callable(simulate) and not hasattr(simulate, '__path__') and simulate.__module__, "
        "all(getattr(w, n) is not None for n in w.__all__))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    assert out.stdout.strip() == "True reports.workflows.simulate True", out.stderr[-2000:]
