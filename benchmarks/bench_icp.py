"""Speed vs accuracy of the ``cad`` method's ICP iteration limit (``register_to_cad(max_iterations=)``).

A synthetic 1-million-point cloud of the default board at 450 mm (tilted, Gaussian noise
σ = 0.3 mm along every axis, as ``bench_metrology``) with a known pose is registered from the
automatic coarse pose (:func:`metrology.pipeline.initial_pose`) with each iteration limit. The
accuracy is the pose error against the known pose: the largest displacement of the plate's four
top corners and its centre, in mm (what the registration moves every face by). The default is 15
with tolerances of 1e-12, so every registration runs its limit. Times are medians of 3, with
``cloud.sum(axis=0)`` timed between them as the same-run baseline. Writes
``results/icp_tradeoff.csv``.

Usage: ``python benchmarks/bench_icp.py`` (``make bench`` runs it).
"""

from __future__ import annotations

import csv
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from metrology.align import register_to_cad
from metrology.faces import sample_board_surface
from metrology.pipeline import initial_pose
from metrology.transforms import apply_transform, rigid_transform, rot_x, rot_y, rot_z
from targets import board_truth

RESULTS = Path(__file__).resolve().parent / "results"
N_POINTS = 1_000_000
SIGMA_MM = 0.3
LIMITS = (2, 5, 10, 15, 30, 60)


def main() -> int:
    truth = board_truth()
    spec = truth.spec
    rng = np.random.default_rng(0)
    r = rot_x(np.pi + 0.15) @ rot_y(-0.1) @ rot_z(0.3)  # the pose of bench_metrology
    centre = np.array([spec.plate_size_x_mm / 2, spec.plate_size_y_mm / 2, truth.plate_top_z_mm])
    cam_from_board = rigid_transform(r, np.array([0, 0, 450.0]) - r @ centre)
    cloud = apply_transform(cam_from_board, sample_board_surface(truth, N_POINTS, rng=1))
    cloud += rng.normal(0.0, SIGMA_MM, cloud.shape)
    x, y, z = spec.plate_size_x_mm, spec.plate_size_y_mm, truth.plate_top_z_mm
    probes_board = np.array([[0, 0, z], [x, 0, z], [0, y, z], [x, y, z], centre])
    probes_cam = apply_transform(cam_from_board, probes_board)

    init, _ = initial_pose(cloud, truth)
    register_to_cad(cloud, truth, init=init, max_iterations=2)  # warm-up: imports, open3d
    rows = []
    for limit in LIMITS:
        times, sums, reg = [], [], None
        for _ in range(3):
            t0 = time.perf_counter()
            cloud.sum(axis=0)
            sums.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            reg = register_to_cad(cloud, truth, init=init, max_iterations=limit)
            times.append(time.perf_counter() - t0)
        moved = apply_transform(reg.board_from_camera, probes_cam) - probes_board
        t = statistics.median(times)
        rows.append(
            {
                "max_iterations": limit,
                "time_s": round(t, 4),
                "ratio_to_numpy_sum": round(t / statistics.median(sums), 1),
                "pose_error_max_mm": float(np.abs(moved).max()),
                "pose_error_z_max_mm": float(np.abs(moved[:, 2]).max()),
                "icp_rmse_mm": reg.rmse_mm,
                "icp_fitness": reg.fitness,
            }
        )
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = RESULTS / "icp_tradeoff.csv"
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"register_to_cad on {N_POINTS:,} points (noise σ = {SIGMA_MM} mm), from the automatic coarse pose:")
    for row in rows:
        print(
            f"  max_iterations {row['max_iterations']:3d}: {row['time_s']:.3f} s ({row['ratio_to_numpy_sum']:6.1f} × "
            f"numpy pass), pose error {row['pose_error_max_mm']:.4f} mm (z {row['pose_error_z_max_mm']:.4f} mm)"
        )
    print(f"CSV: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
