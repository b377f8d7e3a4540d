"""A task for the worker-process tests: what the worker had imported before it ran, and who forked it."""

from __future__ import annotations

import os
import sys


def probe(names: list[str]) -> dict:
    """``{"loaded": {name: already imported?}, "ppid": parent pid, "pid": pid}``."""
    return {"loaded": {n: n in sys.modules for n in names}, "ppid": os.getppid(), "pid": os.getpid()}
