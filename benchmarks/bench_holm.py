"""Why Holm is the suite's vectorised formula and not ``statsmodels.stats.multitest.multipletests``.

Both give the same adjusted p-values (tests/metrology/test_repeated.py checks it to 1e-15);
statsmodels' ``"holm"`` branch ends with ``gc.collect()``, a full collection of the process heap on
every call, and one comparison corrects one family per pair × design (90 on a demo-sized table).
This times ``metrology.compare_runs`` on a demo-sized faces table (2 distances × 5 methods × 10
acquisitions × 49 faces, synthetic) — or on a demo's ``faces.csv`` given as the argument with each implementation in the same run, and one
``gc.collect()`` alone. Prints the ratio statsmodels / suite; writes ``benchmarks/results/holm.csv``.
"""

from __future__ import annotations

import csv
import gc
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import metrology.compare as compare_pkg  # noqa: E402
import metrology.compare.stat_tests as stat_tests  # noqa: E402
from metrology import compare_runs  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"


def faces_table(rng=0) -> pd.DataFrame:
    gen = np.random.default_rng(rng)
    rows = []
    for d in (450.0, 750.0):
        for k, m in enumerate(("three_point", "three_point_each", "three_face_means", "height_lsq", "cad")):
            for a in range(10):
                for f in range(49):
                    e = 0.001 * d * (f % 7 - 3) / 3 + 0.05 * k + gen.normal(0, 0.2)
                    rows.append(
                        {
                            "acquisition": f"d{d:g}mm_{a + 1:03d}",
                            "method": m,
                            "face": f"r{f // 7}c{f % 7}",
                            "distance_mm": d,
                            "error_mm": e,
                            "relative_error_mm": e,
                            "mean_mm": 3.0 * (f % 4) + e,
                            "truth_mm": 3.0 * (f % 4),
                            "std_mm": 0.9 + gen.normal(0, 0.02),
                            "n": 900,
                            "status": "ok",
                        }
                    )
    return pd.DataFrame(rows)


def _statsmodels_holm(p):
    from statsmodels.stats.multitest import multipletests

    p = np.asarray(p, dtype=np.float64)
    return multipletests(p, method="holm")[1] if p.size else p


def timed_compare(faces: pd.DataFrame, holm) -> tuple[float, int]:
    calls = [0]

    def counted(p):
        calls[0] += 1
        return holm(p)

    saved = stat_tests.holm_adjust
    # every module of metrology.compare that imported the name (the pairwise tests, the repeated
    # designs, the tables across runs)
    mods = [m for name, m in sorted(sys.modules.items()) if name.startswith(compare_pkg.__name__ + ".")]
    mods = [m for m in mods if getattr(m, "holm_adjust", None) is saved]
    for mod in mods:
        mod.holm_adjust = counted
    try:
        t0 = time.perf_counter()
        compare_runs([faces], labels=["demo"], split_by="auto", n_resamples=199)
        return time.perf_counter() - t0, calls[0]
    finally:
        for mod in mods:
            mod.holm_adjust = saved


def main(argv: list[str]) -> int:
    # a demo's faces.csv when given (its real set of pairs and designs), else the synthetic table
    faces = pd.read_csv(argv[0]) if argv else faces_table()
    # alternate the two, best of two each: the first call also pays imports and caches
    sm, suite = [], []
    for _ in range(2):
        sm.append(timed_compare(faces, _statsmodels_holm)[0])
        t, n_calls = timed_compare(faces, stat_tests.holm_adjust)
        suite.append(t)
    suite_s, sm_s = min(suite), min(sm)
    t0 = time.perf_counter()
    gc.collect()
    gc_s = time.perf_counter() - t0
    ratio = sm_s / suite_s
    print(
        f"compare_runs, {n_calls} Holm families: suite {suite_s:.2f} s, statsmodels {sm_s:.2f} s "
        f"(ratio {ratio:.2f}); one gc.collect() {gc_s * 1e3:.0f} ms"
    )
    RESULTS.mkdir(exist_ok=True)
    with open(RESULTS / "holm.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["holm_families", "suite_s", "statsmodels_s", "ratio_statsmodels_to_suite", "gc_collect_s"])
        w.writerow([n_calls, f"{suite_s:.4f}", f"{sm_s:.4f}", f"{ratio:.3f}", f"{gc_s:.4f}"])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
