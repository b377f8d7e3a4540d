"""Speed and speed-vs-accuracy of the metrology pipeline (issue 5).

On a synthetic 5-million-point cloud of the default board (seen at 450 mm, tilted, Gaussian
noise σ = 0.3 mm along every axis), all in the same run:

- baseline: one ``points.sum(axis=0)`` pass over the (N, 3) float64 array;
- anchor: Open3D ``segment_plane`` with 1000 iterations alone (conversion to an Open3D cloud
  timed separately);
- ``assess(method="tls")`` with its defaults (minimum-zone flatness per face included) and with
  ``minimum_zone=False``.

Where the time goes: the plane, pose and segmentation parameters are fitted on a subsample
(``max_fit_points``, default 40 000; the automatic coarse pose search a stratified ``pose_points``
subsample, default 20 000), then the full cloud is transformed and labelled in one fused pass that
also gathers each face's first and second moments, and the per-face statistics take one more
grouped pass (heights per face, residual range to the face plane, and for the minimum zone the
per-cell extremes and the candidate pools its LP rounds check instead of the cloud). The machine
is shared: the load average is printed with the ratios.

Speed vs accuracy (CSV ``benchmarks/results/metrology_tradeoff.csv``): per-face error against
the CAD truth (the noise averages out, so the error is the shortcut's cost) and time for
``max_fit_points`` (the fitting subsample), ``pose_points`` (the coarse pose search's
stratified subsample; column ``pose_s`` is the pose's share of the time), subsampling the whole cloud, Open3D voxel
down-sampling before the assessment, and the number of RANSAC iterations when the board normal
is taken from Open3D's dominant plane instead of the TLS fit.
"""

from __future__ import annotations

import csv
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _memory import peak_extra_bytes  # noqa: E402

from metrology.align import apply_transform, rigid_transform, rot_x, rot_y, rot_z, rotation_to_z  # noqa: E402
from metrology.faces import sample_board_surface, segment_faces  # noqa: E402
from metrology.pipeline import AssessmentError, assess  # noqa: E402
from metrology.stats import face_statistics  # noqa: E402
from targets import board_truth  # noqa: E402

N_POINTS = 5_000_000
SIGMA_MM = 0.3
RESULTS = ROOT / "benchmarks" / "results"


def _timed(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _errors(faces):
    ok = faces[faces.status == "ok"]
    e = ok.error_mm.to_numpy()
    return float(np.abs(e).max()), float(np.sqrt(np.mean(e * e))), int(len(ok))


def main() -> int:
    import warnings

    from metrology.pipeline import PoseWarning

    warnings.simplefilter("ignore", PoseWarning)  # recorded per row in the CSV instead
    truth = board_truth()
    rng = np.random.default_rng(0)
    r = rot_x(np.pi + 0.15) @ rot_y(-0.1) @ rot_z(0.3)
    cam_from_board = rigid_transform(r, np.array([0, 0, 450.0]) - r @ np.array([105.0, 105.0, 3.0]))
    board = sample_board_surface(truth, N_POINTS, rng=1)
    cloud = apply_transform(cam_from_board, board)
    cloud += rng.normal(0.0, SIGMA_MM, cloud.shape)
    del board
    true_normal_cam = cam_from_board[:3, 2]

    # warm-up: imports, numba compilation / cache load
    assess(cloud[:200_000], truth, "tls")

    # the machine is shared: interleave the baseline with each timed run and use the median of
    # the per-run ratios, so a load change between measurements does not skew the ratio
    def interleaved(fn, repeat):
        ratios, times, sums, out = [], [], [], None
        for _ in range(repeat):
            ts, _ = _timed(lambda: cloud.sum(axis=0), 3)
            t0 = time.perf_counter()
            out = fn()
            t = time.perf_counter() - t0
            ratios.append(t / ts)
            times.append(t)
            sums.append(ts)
        return statistics.median(times), statistics.median(ratios), statistics.median(sums), out

    load_before = os.getloadavg()
    t_full, q_full, s1, a_full = interleaved(lambda: assess(cloud, truth, "tls"), 2)
    t_fast, q_fast, s2, a_fast = interleaved(lambda: assess(cloud, truth, "tls", minimum_zone=False), 5)
    load_after = os.getloadavg()
    t_sum = statistics.median([s1, s2])
    _, peak_mz = peak_extra_bytes(lambda: assess(cloud, truth, "tls"))
    _, peak_fast = peak_extra_bytes(lambda: assess(cloud, truth, "tls", minimum_zone=False))

    import open3d as o3d

    t_conv, pcd = _timed(lambda: o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud)), 1)
    o3d.utility.random.seed(0)
    ts_before, _ = _timed(lambda: cloud.sum(axis=0), 3)
    t_ransac, (model, inl) = _timed(lambda: pcd.segment_plane(3 * SIGMA_MM, 3, 1000), 1)
    ts_after, _ = _timed(lambda: cloud.sum(axis=0), 3)
    q_ransac = t_ransac / statistics.median([ts_before, ts_after])

    rows = []

    def row(knob, value, t, faces=None, n=None, normal_err=None, a=None, failure=""):
        mx, rms, nok = _errors(faces) if faces is not None else (np.nan, np.nan, 0)
        rows.append(
            {
                "knob": knob,
                "value": value,
                "time_s": round(t, 4),
                "ratio_to_numpy_sum": round(t / t_sum, 2),
                "n_points": n,
                "faces_ok": nok,
                "max_abs_error_mm": mx,
                "rms_error_mm": rms,
                "normal_error_urad": normal_err,
                "pose_warning": bool(a is not None and "pose_warning" in a.diagnostics),
                "pose_s": round(a.diagnostics["t_pose_s"], 4) if a is not None else None,
                "failure": failure,
            }
        )

    def knob_row(knob, value, fn, n):
        # a knob value can cost the assessment itself (pose_points=5000: no pose): a row saying so
        t0 = time.perf_counter()
        try:
            a = fn()
        except AssessmentError as exc:
            row(knob, value, time.perf_counter() - t0, None, n, None, None, failure=str(exc))
            return
        row(knob, value, time.perf_counter() - t0, a.faces, n, normal_err(a), a)

    def normal_err(a):
        n_cam = a.board_from_camera[2, :3]
        return float(np.arccos(min(1.0, abs(n_cam @ true_normal_cam))) * 1e6)

    row("baseline", "numpy sum(axis=0)", t_sum, n=N_POINTS)
    row("baseline", "open3d Vector3dVector", t_conv, n=N_POINTS)
    row("baseline", "open3d segment_plane 1000 it", t_ransac, n=N_POINTS)
    rows[-1]["ratio_to_numpy_sum"] = round(q_ransac, 2)
    row("assess_tls", "defaults (minimum zone on)", t_full, a_full.faces, N_POINTS, normal_err(a_full), a_full)
    rows[-1]["ratio_to_numpy_sum"] = round(q_full, 2)
    row("assess_tls", "minimum_zone=False", t_fast, a_fast.faces, N_POINTS, normal_err(a_fast), a_fast)
    rows[-1]["ratio_to_numpy_sum"] = round(q_fast, 2)

    # fitting subsample (the statistics still use every point)
    for m in (5_000, 20_000, 60_000, 200_000):
        knob_row(
            "max_fit_points", m, lambda: assess(cloud, truth, "tls", minimum_zone=False, max_fit_points=m), N_POINTS
        )
    # the coarse pose search's stratified subsample (the refinement keeps max_fit_points)
    for m in (5_000, 10_000, 20_000, 60_000):
        knob_row("pose_points", m, lambda: assess(cloud, truth, "tls", minimum_zone=False, pose_points=m), N_POINTS)

    # subsampling the whole cloud
    for frac in (0.5, 0.2, 0.05, 0.01, 0.002):
        idx = np.sort(rng.choice(N_POINTS, int(frac * N_POINTS), replace=False))
        sub = cloud[idx]
        knob_row("subsample_fraction", frac, lambda: assess(sub, truth, "tls", minimum_zone=False), len(sub))

    # voxel down-sampling (Open3D) before the assessment; time includes the down-sampling
    for voxel in (0.5, 1.0, 2.0, 4.0):

        def run(v=voxel):
            down = np.asarray(pcd.voxel_down_sample(v).points)
            return down, assess(down, truth, "tls", minimum_zone=False)

        t, (down, a) = _timed(run, 1)
        row("voxel_mm", voxel, t, a.faces, len(down), normal_err(a), a)

    # RANSAC iterations: the board normal from Open3D's dominant plane (on a 200k subsample)
    # instead of the TLS fit; x, y, z datum as in the TLS pose. Cost = the tilt it leaves.
    sub = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud[rng.choice(N_POINTS, 200_000, replace=False)]))
    t_ref = a_fast.board_from_camera
    labels_ref = segment_faces(apply_transform(t_ref, cloud), truth).labels
    for it in (10, 100, 1000):
        o3d.utility.random.seed(1)
        t, (mdl, _) = _timed(lambda: sub.segment_plane(3 * SIGMA_MM, 3, it), 1)
        n_r = np.asarray(mdl[:3]) / np.linalg.norm(mdl[:3])
        n_b = t_ref[:3, :3] @ n_r
        n_b = n_b if n_b[2] > 0 else -n_b
        centre = np.array([105.0, 105.0, 3.0])
        fix = rigid_transform(rotation_to_z(n_b), [0, 0, 0])
        tt = rigid_transform(np.eye(3), centre) @ fix @ rigid_transform(np.eye(3), -centre) @ t_ref
        bb = apply_transform(tt, cloud)
        faces = face_statistics(cloud, labels_ref, truth, minimum_zone=False, z_board_mm=bb[:, 2])
        row(
            "ransac_iterations_normal",
            it,
            t,
            faces,
            200_000,
            float(np.arccos(min(1.0, abs(n_r @ true_normal_cam))) * 1e6),
        )

    RESULTS.mkdir(parents=True, exist_ok=True)
    out = RESULTS / "metrology_tradeoff.csv"
    tmp = out.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    tmp.replace(out)

    print(f"cloud: {N_POINTS:,} points, noise σ = {SIGMA_MM} mm; numpy sum pass {t_sum * 1e3:.1f} ms")
    print(
        "load average (1, 5, 15 min) before / after the timed runs: "
        f"{' '.join(f'{x:.2f}' for x in load_before)} / {' '.join(f'{x:.2f}' for x in load_after)} (2 cores)"
    )

    def verdict(q, goal):
        return f"goal <= {goal:g} × : {'met' if q <= goal else 'MISSED'}"

    print(
        f"assess(tls) defaults (certified minimum zone on): {t_full:6.2f} s = {q_full:5.1f} × numpy pass "
        f"(interleaved)  {verdict(q_full, 8)}; {q_full / q_ransac:5.3f} × open3d segment_plane(1000)"
    )
    print(
        f"assess(tls) minimum_zone=False                  : {t_fast:6.2f} s = {q_fast:5.1f} × numpy pass "
        f"(interleaved)  {verdict(q_fast, 5)}; {q_fast / q_ransac:5.3f} × open3d segment_plane(1000)"
    )
    cert = a_full.faces.attrs.get("minimum_zone", {})
    print(
        f"minimum zone: {sum(c['certified'] for c in cert.values())}/{len(cert)} faces certified, "
        f"max rounds {max((c['rounds'] for c in cert.values()), default=0)}, max width - bound "
        f"{max((c['width_mm'] - c['lower_bound_mm'] for c in cert.values()), default=0.0):.2e} mm"
    )
    for label, peak in (("defaults", peak_mz), ("minimum_zone=False", peak_fast)):
        if peak is not None:
            q = (peak + cloud.nbytes) / cloud.nbytes
            print(
                f"peak memory assess {label:18s}: {peak / 1e6:6.0f} MB above the cloud; cloud + that = "
                f"{q:4.2f} × the cloud's float64 size ({cloud.nbytes / 1e6:.0f} MB)  {verdict(q, 3)}"
            )
    print(
        f"open3d segment_plane(1000) alone: {t_ransac:.2f} s = {q_ransac:.1f} × numpy pass "
        f"(+ {t_conv:.2f} s to build the open3d cloud)"
    )
    d = a_fast.diagnostics
    print(
        f"where the time goes (minimum_zone=False, last run): pose {d['t_pose_s']:.3f} s "
        f"({d['t_pose_s'] / d['t_total_s']:.0%}; coarse search {d['t_coarse_s']:.3f} s), labels + statistics "
        f"{d['t_total_s'] - d['t_pose_s']:.3f} s, total {d['t_total_s']:.3f} s"
    )
    mx, rms, _ = _errors(a_full.faces)
    print(
        f"accuracy (defaults): max |face error| {mx * 1e3:.2f} µm, rms {rms * 1e3:.2f} µm, "
        f"normal {normal_err(a_full):.1f} µrad"
    )
    print(f"{'knob':26s} {'value':>28s} {'time s':>8s} {'x sum':>7s} {'max err µm':>11s} {'normal µrad':>12s} flag")
    for r_ in rows:
        print(
            f"{r_['knob']:26s} {str(r_['value']):>28s} {r_['time_s']:8.3f} {r_['ratio_to_numpy_sum']:7.1f} "
            f"{r_['max_abs_error_mm'] * 1e3:11.2f} {r_['normal_error_urad'] if r_['normal_error_urad'] is not None else float('nan'):12.1f}"
            f" {'POSE WARNING' if r_['pose_warning'] else ''}{'FAILED: ' + r_['failure'] if r_['failure'] else ''}"
        )
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
