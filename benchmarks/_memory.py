"""Peak resident memory of one call, for the benchmarks (Linux)."""

from __future__ import annotations

import re
from pathlib import Path


def peak_extra_bytes(fn):
    """(result, peak resident memory above the level before ``fn``, bytes) — Linux VmHWM reset.

    numba's allocations are invisible to tracemalloc, so the kernel's resident high-water mark
    is used (``/proc/self/clear_refs`` 5 resets it); None where /proc is not available.
    """

    def status(key):
        return int(re.search(rf"{key}:\s+(\d+) kB", Path("/proc/self/status").read_text()).group(1)) * 1024

    try:
        Path("/proc/self/clear_refs").write_text("5")
        base = status("VmRSS")
    except OSError:
        return fn(), None
    out = fn()
    return out, status("VmHWM") - base
