"""The full ``plenometry demo`` as a new user runs it: wall time per stage, beside a reference workload.

The demo (60 acquisitions, five methods, the side phase, the report and its PDF) is run once through the installed command
line, in a fresh process, into a temporary folder. Its wall time is an absolute figure on a
shared machine, so the same run also times a fixed reference workload (a float64 sort of
2 000 000 values, 20 times, before and after the demo): the demo's time in units of it is what
compares across machines and runs. Writes ``results/demo_timings.csv``.

Usage: ``python benchmarks/bench_demo.py`` (``make bench`` runs it).
"""

from __future__ import annotations

import csv
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
GOAL_S = 45.0  # the [speed] issue's goal for the full demo
#: the demo's closing line: "simulate 45.5 s, assess 52.4 s, ... 27.6 s, report 44.7 s, total 170.3 s; ..."
_LINE = re.compile(
    r"simulate (?P<simulate>[\d.]+) s, assess (?P<assess>[\d.]+) s, .*? (?P<side>[\d.]+) s, "
    r"report (?P<report>[\d.]+) s, total (?P<total>[\d.]+) s"
)


def reference_s() -> float:
    """Seconds of the reference workload: 20 float64 sorts of 2 000 000 values (one core)."""
    a = np.random.default_rng(0).random(2_000_000)
    t0 = time.perf_counter()
    for _ in range(20):
        np.sort(a)
    return time.perf_counter() - t0


def main() -> int:
    exe = Path(sys.executable).with_name("plenometry")
    if not exe.is_file():
        print(f"bench_demo: no {exe} (run `make install` first)", file=sys.stderr)
        return 1
    ref_before = reference_s()
    with tempfile.TemporaryDirectory(prefix="plenometry-bench-demo-") as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run([str(exe), "demo", "--out", str(Path(tmp) / "demo")], capture_output=True, text=True)
        wall = time.perf_counter() - t0
    ref_after = reference_s()
    if proc.returncode != 0:
        print(proc.stderr[-3000:], file=sys.stderr)
        return 1
    m = _LINE.search(proc.stdout)
    if m is None:
        print(f"bench_demo: the demo's timing line is missing from its output:\n{proc.stdout[-2000:]}", file=sys.stderr)
        return 1
    stages = {k: float(v) for k, v in m.groupdict().items()}
    ref = 0.5 * (ref_before + ref_after)
    rows = [{"stage": k, "seconds": v, "in_reference_units": v / ref} for k, v in stages.items()]
    rows.append({"stage": "command (wall, incl. start-up)", "seconds": wall, "in_reference_units": wall / ref})
    rows.append({"stage": "reference workload", "seconds": ref, "in_reference_units": 1.0})
    out = HERE / "results" / "demo_timings.csv"
    out.parent.mkdir(exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    verdict = "meets" if wall <= GOAL_S else "misses"
    print(
        f"full demo: {wall:.1f} s wall ({verdict} the goal of {GOAL_S:g} s) = {wall / ref:.0f} x the reference "
        f"workload ({ref:.2f} s here; {ref_before:.2f} s before, {ref_after:.2f} s after)"
    )
    print("  " + ", ".join(f"{k} {v:.1f} s" for k, v in stages.items() if k != "total"))
    print(f"CSV: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
