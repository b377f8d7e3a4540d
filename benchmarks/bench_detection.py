"""Benchmark: circle-grid detection accuracy vs blur, noise and tilt; speed of detection and of
depth-map projection on 12 MP.

Accuracy: RMS and max distance (px) between detected centres and the exact projections of the
dot centres, on images rendered by ``tests/helpers/render_grid.py`` (homography of the target
plane, edge pixels supersampled 8 x 8, Gaussian blur, Gaussian noise in units of the full
scale, 16-bit quantisation) — one factor varied at a time from a base pose (1280 x 960 px,
6 x 10 grid of 6 mm dots at 330 mm, dots ~ 30 px across, 20 deg tilt, blur 1 px, noise 0.005),
3 seeds/poses per setting. Written to ``benchmarks/results/detection_accuracy.csv`` and
``detection_accuracy.png``.

Speed: detection on a 12 MP (4000 x 3000) 8-bit image, ``cloud_from_depth_map`` of a 12 MP
virtual-depth map, and the whole ``plenometry project`` workflow on it (read the float32 TIFF,
check it, project, write the organised PCD), as seconds (median of 3) and as ratios to baselines
in the same run (one numpy pass over the image: ``img.astype(float32).sum()``; one scipy Gaussian
filter, sigma 1, of the image; one numpy pass of the map's arithmetic ``x * 2 + y * 3 + v``; the
workflow's I/O alone: read the TIFF, write the PCD's bytes raw).
Issue 12 targets: detection <= 0.5 s, projection <= 1 s. Written to
``benchmarks/results/detection_speed.csv``.
"""

from __future__ import annotations

import csv
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from targets import CircleGridSpec  # noqa: E402
from targets.detection import GridDetectionError, detect_circle_grid  # noqa: E402
from tests.helpers.render_grid import pose_homography, render_circle_grid  # noqa: E402

RESULTS = HERE / "results"
SIZE = (1280, 960)
BASE = {"blur": 1.0, "noise": 0.005, "tilt_deg": 20.0}
SWEEPS = {
    "blur": [0.0, 0.5, 1.0, 2.0, 3.0, 4.0],
    "noise": [0.0, 0.005, 0.01, 0.02, 0.05, 0.1],
    "tilt_deg": [0.0, 15.0, 30.0, 40.0, 45.0, 50.0],
}


def timed(fn, repeats=3):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def accuracy_run(spec, blur, noise, tilt_deg, seed):
    rng = np.random.default_rng(seed)
    h = pose_homography(
        SIZE,
        f_px=2400.0,
        distance_mm=330.0 + 40 * np.sin(np.radians(tilt_deg)),
        tilt_rad=np.radians(tilt_deg),
        tilt_axis_rad=float(rng.uniform(0, np.pi)),
        roll_rad=float(rng.uniform(-0.4, 0.4)),
    )
    img, truth = render_circle_grid(spec, h, SIZE, blur_sigma_px=blur, noise_sigma=noise, bits=16, rng=seed)
    t0 = time.perf_counter()
    try:
        det = detect_circle_grid(img, spec)
    except GridDetectionError as exc:
        return {
            "rms_px": np.nan,
            "max_px": np.nan,
            "found": 0,
            "visible": int(truth["visible"].sum()),
            "error": type(exc).__name__,
        }, 0.0
    dt = time.perf_counter() - t0
    m = truth.merge(det.dots, on=["row", "col"], suffixes=("_true", ""))
    err = np.hypot(m["x_px"] - m["x_px_true"], m["y_px"] - m["y_px_true"]).to_numpy()
    wrong = int((err > 1.0).sum())  # a wrong id lands a pitch away
    return {
        "rms_px": float(np.sqrt(np.mean(err[err <= 1.0] ** 2))),
        "max_px": float(err[err <= 1.0].max()),
        "found": len(det.dots),
        "visible": int(truth["visible"].sum()),
        "error": f"{wrong} wrong ids" if wrong else "",
        "dot_px": float(2 * det.dots["radius_px"].median()),
    }, dt


def accuracy(spec):
    rows = []
    for factor, values in SWEEPS.items():
        for value in values:
            setting = dict(BASE, **{factor: value})
            for seed in range(3):
                r, dt = accuracy_run(spec, setting["blur"], setting["noise"], setting["tilt_deg"], seed)
                rows.append({"factor": factor, "value": value, "seed": seed, **setting, **r, "time_s": dt})
            sub = [r for r in rows if r["factor"] == factor and r["value"] == value]
            print(
                f"{factor:>8} = {value:<6g} rms {np.nanmean([r['rms_px'] for r in sub]):.4f} px, "
                f"max {np.nanmax([r['max_px'] for r in sub]):.4f} px, found {sum(r['found'] for r in sub)}/"
                f"{sum(r['visible'] for r in sub)} {' '.join(r['error'] for r in sub if r['error'])}"
            )
    return rows


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    labels = {
        "blur": "Gaussian blur sigma (px)",
        "noise": "noise sigma (fraction of full scale)",
        "tilt_deg": "tilt (deg)",
    }
    for ax, factor in zip(axes, SWEEPS):
        vals = SWEEPS[factor]
        rms = [np.nanmean([r["rms_px"] for r in rows if r["factor"] == factor and r["value"] == v]) for v in vals]
        mx = [np.nanmax([r["max_px"] for r in rows if r["factor"] == factor and r["value"] == v]) for v in vals]
        ax.plot(vals, rms, "o-", label="RMS")
        ax.plot(vals, mx, "s--", label="max")
        ax.axhline(0.05, color="grey", lw=0.8, ls=":", label="0.05 px")
        ax.set_xlabel(labels[factor])
        ax.set_ylabel("centre error (px)")
        ax.set_yscale("log")
        ax.legend(fontsize=8)
    fig.suptitle(f"circle-grid detection, {SIZE[0]}x{SIZE[1]} px, base: blur 1 px, noise 0.005, tilt 20 deg")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def speed(spec):
    from scipy.ndimage import gaussian_filter

    from plenoptic.images import cloud_from_depth_map
    from plenoptic.projection import default_camera

    size = (4000, 3000)
    # the projection first: after the detection's threaded passes its threads measured 1.7x slower
    # here (0.42 s -> 0.72 s) on the shared 2-core machine
    cam = default_camera().replace(sensor_size_px=size, principal_point_px=((size[0] - 1) / 2, (size[1] - 1) / 2))
    yy, xx = np.mgrid[0 : size[1], 0 : size[0]]
    vmap = 4.0 + 3.0 * np.sin(xx / 400.0) * np.cos(yy / 300.0)
    vmap[::7, ::5] = np.nan
    cloud_from_depth_map(cam, vmap[:8, :8])  # compile (or load the cached kernel) outside the timing
    t_proj, cloud = timed(lambda: cloud_from_depth_map(cam, vmap))
    xf, yf = xx.astype(float).ravel(), yy.astype(float).ravel()
    t_arith, _ = timed(lambda: xf * 2 + yf * 3 + vmap.ravel())
    t_flow, t_io = _project_workflow(cam, vmap)
    t_chain, _ = timed(lambda: _numpy_chain(cam, xf, yf, vmap.ravel()), repeats=1)
    h = pose_homography(size, f_px=7000.0, distance_mm=350.0, tilt_rad=0.4, tilt_axis_rad=0.3, roll_rad=0.2)
    img, _ = render_circle_grid(spec, h, size, supersample=2, blur_sigma_px=1.5, noise_sigma=0.01, bits=8)
    t_det, det = timed(lambda: detect_circle_grid(img, spec))
    t_pass, _ = timed(lambda: img.astype(np.float32).sum())
    t_gauss, _ = timed(lambda: gaussian_filter(img, 1.0))
    rows = [
        {
            "what": "detect 12 MP",
            "seconds": t_det,
            "baseline": "numpy pass",
            "baseline_s": t_pass,
            "ratio": t_det / t_pass,
            "target_s": 0.5,
        },
        {
            "what": "detect 12 MP",
            "seconds": t_det,
            "baseline": "gaussian_filter",
            "baseline_s": t_gauss,
            "ratio": t_det / t_gauss,
            "target_s": 0.5,
        },
        {
            "what": "project 12 MP",
            "seconds": t_proj,
            "baseline": "numpy pass",
            "baseline_s": t_arith,
            "ratio": t_proj / t_arith,
            "target_s": 1.0,
        },
        {
            "what": "project 12 MP",
            "seconds": t_proj,
            "baseline": "the same chain in numpy (to_metric_checked, 2^18-point chunks)",
            "baseline_s": t_chain,
            "ratio": t_proj / t_chain,
            "target_s": 1.0,
        },
        {
            "what": "project workflow 12 MP (read TIFF, check, project, write PCD)",
            "seconds": t_flow,
            "baseline": "numpy pass",
            "baseline_s": t_arith,
            "ratio": t_flow / t_arith,
            "target_s": 1.0,
        },
        {
            "what": "project workflow 12 MP (read TIFF, check, project, write PCD)",
            "seconds": t_flow,
            "baseline": "read the TIFF + write the PCD's bytes raw",
            "baseline_s": t_io,
            "ratio": t_flow / t_io,
            "target_s": 1.0,
        },
    ]
    for r in rows:
        print(
            f"{r['what']}: {r['seconds']:.3f} s ({r['ratio']:.1f} x {r['baseline']} {r['baseline_s']:.3f} s); target {r['target_s']} s"
        )
    print(f"  detected {len(det.dots)} dots; cloud counts {cloud.counts}")
    return rows


def _numpy_chain(cam, xf, yf, v):
    """The projection as the suite did it before the fused kernel: to_metric_checked in chunks."""
    step = 1 << 18
    for i in range(0, v.size, step):
        cam.to_metric_checked(xf[i : i + step], yf[i : i + step], v[i : i + step])


def _project_workflow(cam, vmap):
    """``plenometry project`` as a function on a 12 MP float32 TIFF: seconds, and the seconds of
    its I/O alone (read the map, write as many bytes as the PCD holds) as a baseline."""
    import tempfile

    import tifffile

    from plenoptic.images import write_depth_map
    from reports.workflows.project import project_maps

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        m = write_depth_map(tmp / "map.tif", vmap)
        t_flow, _ = timed(lambda: project_maps([m], cam, tmp / "out", overwrite=True))
        payload = np.empty((vmap.size, 3), dtype=np.float32)

        def io_only():
            tifffile.imread(m)
            payload.tofile(tmp / "raw.bin")

        t_io, _ = timed(io_only)
    return t_flow, t_io


def write_csv(rows, path):
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def main() -> int:
    RESULTS.mkdir(exist_ok=True)
    spec = CircleGridSpec()
    sp = speed(spec)
    write_csv(sp, RESULTS / "detection_speed.csv")
    if "--speed-only" in sys.argv:
        return 0
    rows = accuracy(spec)
    write_csv(rows, RESULTS / "detection_accuracy.csv")
    plot(rows, RESULTS / "detection_accuracy.png")
    print(f"wrote {RESULTS / 'detection_accuracy.csv'}, detection_accuracy.png, detection_speed.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
