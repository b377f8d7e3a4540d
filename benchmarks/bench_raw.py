"""Raw rendering and virtual-depth estimation at R12 size, and the rays / window trade curve.

1. Render a full R12-sized raw (4080 × 3068 px, 12.5 MP, ~27,000 micro lenses) of a textured
   plane at 450 mm with 8 rays per pixel (goal ≤ 30 s on this 2-core machine); estimate its
   virtual depth (goal ≤ 10 s). Baseline measured in the same run: one numpy pass over the image
   (``np.sqrt(img * 1.0001)``), so the figures survive a noisy, shared machine.
2. Trade curve on a 960 × 800 px crop at 450 and 750 mm: rays per pixel {1, 2, 4, 8, 16} ×
   matching window radius {2.5, 3, 4, 5} px against the median relative error and the robust spread
   of v, and the render / estimate time.

3. End to end at raw fidelity (``e2e``): two fronto-parallel faces 20 mm apart on a 480 × 400 px
   sensor of the same optics at 400–900 mm; the per-face within-face std of the exported cloud
   (plane-fit residual) against seed 001 eq. 2.10 on eq. 2.8 with the estimator's own σ_px over
   its pairs (``LensDepth.sigma_v``) — predicted, not fitted — and their ratio.
4. ``--thesis``: the thesis experiment at raw fidelity, ``plenometry simulate --fidelity raw`` on
   the full R12-like sensor at 450 and 750 mm (one acquisition each), per-face std against the
   true pose beside the thesis' 0.865–0.9 / 0.87–0.95 mm, and what ``assess`` makes of the cloud
   without the truth (automatic pose, per-face error and std, the plausibility gate's ratio; it
   refuses above 0.5) (heavy: minutes).

5. ``fidelity``: one raw-fidelity acquisition of the thesis board at 450 and 750 mm on the full
   sensor, rendering only the pixels that see the scene's objects (the board's window,
   :func:`plenoptic.board_window_px`; issue 11 §6 allows it): render, then the estimate twice (the
   second reuses the flat-field's radius bins, as every acquisition after the first does), as
   ratios to the baseline.

Every row records the 1-minute load average (``os.getloadavg``) and the process CPU time beside the
wall time: the 2 cores are shared, and the CPU time is the figure that does not depend on whether
another job held a core.

Writes ``benchmarks/results/bench_raw.csv``, ``bench_raw_trade.csv``, ``bench_raw_trade.png``,
``bench_raw_e2e.csv``, ``bench_raw_fidelity.csv`` (and ``bench_raw_thesis.csv``). ``--quick`` runs a quarter-size sensor and a
smaller grid; ``--e2e`` runs only parts 3 and 5 (and 4 with ``--thesis``); ``--fidelity`` only part 5.
"""

from __future__ import annotations

import csv
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from plenoptic.disparity import DepthSettings, HoleReason, estimate_virtual_depth  # noqa: E402
from plenoptic.raw import r12_like_camera, render, textured_plane  # noqa: E402


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def timed_cpu(fn):
    """(result, wall s, process CPU s over all threads)."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def load_1min() -> float:
    return round(os.getloadavg()[0], 2)


def scene(distance_mm: float, size_mm=(420.0, 320.0)):
    return textured_plane(distance_mm, size_mm=size_mm, feature_mm=1.0, contrast=0.8, texel_mm=0.1, rng=1)


def full_size(rows: list[dict], quick: bool) -> None:
    size = (1020, 767) if quick else (4080, 3068)
    cam = r12_like_camera(sensor_size_px=size)
    sc = scene(450.0)
    # warm-up: compile (or load) the numba kernels on a tiny window
    render(cam, sc, window_px=(0, 0, 64, 64), truth=False)
    load = load_1min()
    im, t_render, c_render = timed_cpu(lambda: render(cam, sc, rays_per_pixel=8, truth=False))
    small = r12_like_camera(sensor_size_px=(240, 200))
    estimate_virtual_depth(render(small, sc, window_px=None, truth=False).raw, small.calib_data())  # warm-up
    res, t_est, c_est = timed_cpu(lambda: estimate_virtual_depth(im.raw, im.calib, step_px=2))
    img = im.raw.astype(np.float64)
    _, t_base = timed(lambda: np.sqrt(img * 1.0001))
    lens = res.lenses
    ok = lens.reason == HoleReason.OK
    v_true = float(cam.virtual_depth(450.0))
    rows.append(
        {
            "case": "full", "pixels": "full frame", "width_px": size[0], "height_px": size[1], "lenses": len(lens.ij),
            "rays_per_pixel": 8, "load_1min": load, "render_s": round(t_render, 3), "render_cpu_s": round(c_render, 2),
            "estimate_s": round(t_est, 3), "estimate_cpu_s": round(c_est, 2), "baseline_s": round(t_base, 4),
            "render_over_baseline": round(t_render / t_base, 1), "estimate_over_baseline": round(t_est / t_base, 1),
            "median_rel_error": float(np.median(lens.virtual_depth[ok]) / v_true - 1), "measured_fraction": float(ok.mean()),
        }
    )  # fmt: skip


def trade(rows: list[dict], quick: bool) -> None:
    cam = r12_like_camera(sensor_size_px=(480, 400) if quick else (960, 800))
    rays = (1, 4, 8) if quick else (1, 2, 4, 8, 16)
    windows = (3.0, 4.0) if quick else (2.5, 3.0, 4.0, 5.0)
    for distance in (450.0, 750.0):
        sc = scene(distance, size_mm=(140.0, 110.0))
        v_true = float(cam.virtual_depth(distance))
        for n in rays:
            im, t_r = timed(lambda: render(cam, sc, rays_per_pixel=n, truth=False, seed=n))
            for wr in windows:
                res, t_e = timed(
                    lambda: estimate_virtual_depth(im.raw, im.calib, settings=DepthSettings(window_radius_px=wr))
                )
                lens = res.lenses
                ok = lens.reason == HoleReason.OK
                v = lens.virtual_depth[ok]
                rows.append(
                    {
                        "case": "trade", "distance_mm": distance, "rays_per_pixel": n, "window_radius_px": wr,
                        "lenses": len(lens.ij), "render_s": round(t_r, 3), "estimate_s": round(t_e, 3),
                        "median_rel_error": float(np.median(v) / v_true - 1) if len(v) else float("nan"),
                        "spread_rel": float(1.4826 * np.median(np.abs(v - np.median(v))) / v_true) if len(v) else float("nan"),
                        "measured_fraction": float(ok.mean()),
                    }
                )  # fmt: skip


def _face_std(points_mm: np.ndarray) -> float:
    c = points_mm - points_mm.mean(axis=0)  # centre before fitting
    a = np.c_[c[:, 0], c[:, 1], np.ones(len(c))]
    coef, *_ = np.linalg.lstsq(a, c[:, 2], rcond=None)
    return float(np.std(c[:, 2] - a @ coef))


def e2e(rows: list[dict], quick: bool) -> None:
    from plenoptic import iter_raw_capture, stepped_board
    from plenoptic.depth import sigma_object_distance_mm
    from plenoptic.raw import facing_camera

    cam = r12_like_camera(sensor_size_px=(480, 400))
    model = cam.projection_model()
    for distance in (450.0, 750.0) if quick else (400.0, 450.0, 525.0, 600.0, 675.0, 750.0, 900.0):
        shift = np.array([[1, 0, 0, -100.0], [0, 1, 0, -100.0], [0, 0, 1, 0], [0, 0, 0, 1]])
        board = facing_camera(distance) @ shift
        sc = stepped_board(np.array([[0.0, 20.0]]), (100.0, 200.0), board, feature_mm=2.5, texel_mm=0.1, rng=5)
        acq = next(iter_raw_capture(cam, sc, board, model, window_px=(0, 0, 480, 400), rng=1))
        lens = acq.lenses
        lx = lens.lens_centres_px[:, 0] - cam.principal_point_px[0]
        for near in (False, True):
            p = acq.points_mm
            q = p[p[:, 0] > 3.0] if near else p[p[:, 0] < -3.0]
            sel = (lens.reason == HoleReason.OK) & ((lx > 30) if near else (lx < -30))
            a_mm = distance - (20.0 if near else 0.0)
            sv = float(np.median(lens.sigma_v[sel]))
            pred = float(sigma_object_distance_mm(a_mm, 25.0, cam.mla_sensor_distance_mm, sv))
            meas = _face_std(q)
            rows.append(
                {
                    "case": "e2e", "distance_mm": a_mm, "virtual_depth": float(np.median(lens.virtual_depth[sel])),
                    "sigma_px": float(np.median(lens.sigma_px[sel])), "n_pairs": float(np.median(lens.n_pairs[sel])),
                    "sigma_v_eq_2_8": sv, "std_mm": meas, "predicted_eq_2_10_mm": pred, "ratio": meas / pred,
                }
            )  # fmt: skip


def fidelity(rows: list[dict]) -> None:
    from plenoptic import RawFidelity, board_pose, board_window_px
    from plenoptic.raw import expose, render_irradiance
    from reports.workflows.simulate_raw import board_scene
    from targets import BoardSpec, board_truth

    truth, cam, fid = board_truth(BoardSpec()), r12_like_camera(), RawFidelity()
    for distance in (450.0, 750.0):
        sc, corners = board_scene(truth, board_pose(truth, distance), fid)
        win = board_window_px(cam, corners)
        render_irradiance(cam, sc, rays_per_pixel=1, window_px=(2000, 1500, 16, 16), truth=False)  # warm-up
        load = load_1min()
        (e, _, _), t_render, c_render = timed_cpu(
            lambda: render_irradiance(cam, sc, rays_per_pixel=8, window_px=win, truth=False)
        )
        raw = np.zeros(cam.sensor_size_px[::-1], dtype=np.uint16)
        raw[win[1] : win[1] + win[3], win[0] : win[0] + win[2]] = expose(e, fid.noise, 1, origin_px=win[:2])[0]
        _, t_first = timed(lambda: estimate_virtual_depth(raw, cam.calib_data()))
        _, t_again, c_again = timed_cpu(lambda: estimate_virtual_depth(raw, cam.calib_data()))
        img = raw.astype(np.float64)
        _, t_base = timed(lambda: np.sqrt(img * 1.0001))
        rows.append(
            {
                "case": "fidelity", "pixels": "only those that see the board (its window)", "distance_mm": distance,
                "window_mp": round(win[2] * win[3] / 1e6, 2), "load_1min": load, "render_s": round(t_render, 2),
                "render_cpu_s": round(c_render, 2), "estimate_first_s": round(t_first, 2),
                "estimate_again_s": round(t_again, 2), "estimate_again_cpu_s": round(c_again, 2),
                "baseline_s": round(t_base, 4), "render_over_baseline": round(t_render / t_base, 1),
                "estimate_over_baseline": round(t_again / t_base, 1),
            }
        )  # fmt: skip


def thesis(rows: list[dict]) -> None:
    import tempfile

    import open3d as o3d

    from metrology import assess
    from reports.workflows import SimulateSettings, simulate
    from targets import BoardSpec, board_truth

    truth = board_truth(BoardSpec())
    for distance in (450.0, 750.0):
        with tempfile.TemporaryDirectory() as tmp:
            st = SimulateSettings(distance_mm=distance, count=1, fidelity="raw", tilt_x_deg=2.0, tilt_y_deg=-1.5)
            res, t_run = timed(lambda: simulate(st, tmp))
            entry = __import__("json").loads(res.manifest.read_text())["acquisitions"][0]
            bfc = np.array(entry["board_from_camera"])
            p = np.asarray(o3d.io.read_point_cloud(str(Path(tmp) / entry["file"])).points)
        q = p @ bfc[:3, :3].T + bfc[:3, 3]
        # what assess makes of it: the automatic pose (no truth) and the plausibility gate's figure
        faces = assess(p, truth, "cad", minimum_zone=False, rng=0).faces
        ok = faces[faces["status"] == "ok"]
        err = ok["error_mm"].to_numpy()
        spread = 1.4826 * float(np.median(np.abs(err - np.median(err))))
        stds = []
        for _, f in truth.faces.iterrows():  # 1 mm inside each face: walls are not the face
            sel = (q[:, 0] > f.x_min_mm + 1) & (q[:, 0] < f.x_max_mm - 1) & (q[:, 1] > f.y_min_mm + 1)
            sel &= q[:, 1] < f.y_max_mm - 1
            e = q[sel, 2] - f.z_mm
            e = e[np.abs(e - np.median(e)) < 15.0]  # gross outliers (edge smear) out, as a plane fit's gate
            stds.append(float(np.std(e)))
        rows.append(
            {
                "case": "thesis", "distance_mm": distance, "run_s": round(t_run, 1), "n_points": len(p),
                "face_std_median_mm": float(np.median(stds)), "face_std_min_mm": float(np.min(stds)),
                "face_std_max_mm": float(np.max(stds)), "thesis_std_mm": "0.865-0.9" if distance == 450 else "0.87-0.95",
                "assess_faces_ok": len(ok), "assess_error_abs_median_mm": float(np.median(np.abs(err))),
                "assess_std_median_mm": float(ok["std_mm"].median()),
                "gate_ratio": spread / float(np.std(ok["truth_mm"])),  # assess refuses above 0.5
            }
        )  # fmt: skip


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for distance, marker in ((450.0, "o"), (750.0, "s")):
        sub = [r for r in rows if r.get("case") == "trade" and r["distance_mm"] == distance]
        for wr in sorted({r["window_radius_px"] for r in sub}):
            s = [r for r in sub if r["window_radius_px"] == wr]
            axes[0].plot([r["rays_per_pixel"] for r in s], [100 * r["spread_rel"] for r in s], marker=marker,
                         label=f"{distance:.0f} mm, window {wr:g} px")  # fmt: skip
            axes[1].plot([r["render_s"] + r["estimate_s"] for r in s], [100 * abs(r["median_rel_error"]) for r in s],
                         marker=marker, label=f"{distance:.0f} mm, window {wr:g} px")  # fmt: skip
    axes[0].set(xscale="log", xlabel="rays per pixel", ylabel="spread of v (% of v, robust)")
    axes[1].set(xlabel="render + estimate time (s)", ylabel="|median error of v| (%)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> int:
    quick = "--quick" in sys.argv
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    rows: list[dict] = []
    only_fidelity = "--fidelity" in sys.argv
    if "--e2e" not in sys.argv and not only_fidelity:
        full_size(rows, quick)
        print(rows[-1])
        trade(rows, quick)
    if not only_fidelity:
        e2e(rows, quick)
    fidelity(rows)
    if "--thesis" in sys.argv:
        thesis(rows)
    names = (("bench_raw.csv", "full"), ("bench_raw_trade.csv", "trade"), ("bench_raw_e2e.csv", "e2e"))
    for name, sel in (*names, ("bench_raw_fidelity.csv", "fidelity"), ("bench_raw_thesis.csv", "thesis")):
        sub = [r for r in rows if r["case"] == sel]
        if not sub:
            continue
        with open(out / name, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(sub[0]))
            w.writeheader()
            w.writerows(sub)
    if any(r["case"] == "trade" for r in rows):
        plot(rows, out / "bench_raw_trade.png")
    for r in rows[1:]:
        print(r)
    for r in rows:
        if r["case"] in ("full", "fidelity"):
            what = "full frame" if r["case"] == "full" else f"only the board's pixels at {r['distance_mm']:.0f} mm"
            est = r.get("estimate_s", r.get("estimate_again_s"))
            print(
                f"{what}: render {r['render_s']} s (CPU {r['render_cpu_s']} s), estimate {est} s, load {r['load_1min']}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
