"""Cost of the uncertainty budget (issue 15) relative to ``metrology.assess`` on one acquisition.

One simulated acquisition of the default board at 450 mm (the demo's camera,
``plenoptic.simulate.thesis_camera``), converted with a model calibrated from simulated
circle-grid observations (``plenoptic.calibration.calibrate``: its parameter covariance is the
calibration input). All in the same run:

- baseline: ``assess(points, truth, method=...)`` with its defaults (it returns the per-point
  face labels, ``Assessment.labels``, so the budget does not segment the cloud again);
- the first-order budget, everything it costs after ``assess``: grouping the labels once
  (``metrology.uncertainty.label_index``), the camera side of the seam (the calibration
  subsample, about 200 points per face and of the plate, mapped back to sensor coordinates) and
  ``acquisition_budget(mode="gum")`` — sensitivity coefficients by central differences through
  the projection model, noise with its variogram and n_eff per face, the datum, the artefact;
- the same in a run (``gum_in_run``): the noise correlation fitted once per run and given
  (``correlation=``), as ``plenometry assess`` does for every acquisition after a run's first;
- the same with ``mode="mc"``: plus 1000 Monte Carlo draws of the calibration parameters
  through the projection model, and the GUM-S1 §8 comparison;
- for the record, what relabelling would cost (``metrology.faces.segment_faces`` on the
  assessed pose, as the budget did before ``Assessment.labels``).

assess and the budget are timed alternately (``REPEAT`` rounds, medians) so a load change on the
shared machine hits both. Goals: first order ≤ 20 % of ``assess``; Monte Carlo with 1000 draws
≤ 5 s per acquisition.

Speed vs accuracy of the noise term's variogram design (points per face, random pairs per face,
nearest neighbours per point) at 450 and 750 mm: the time of ``face_noise`` and the bias and
scatter, over ``KNOB_SEEDS`` subsample seeds, of the median u_noise against a large design
(1 000 points, 20 000 random pairs). The default (400, 4000, 8) is the first row.
The noise term against the truth (``uncertainty_noise_truth.csv``): the true scatter of every
face's mean height over ``TRUTH_SEEDS`` noise seeds of the same view (board frame under the true
pose, so no datum term) against the mean u_noise of the default and the large design. The demo
camera's noise has a component longer than a face, which residuals about a face's plane cannot
see, so u_noise comes out a lower bound there (the ratio says by how much).
Writes ``benchmarks/results/uncertainty.csv``, ``uncertainty_tradeoff.csv`` and
``uncertainty_noise_truth.csv``.
"""

from __future__ import annotations

import csv
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from metrology.align import apply_transform  # noqa: E402
from metrology.faces import segment_faces  # noqa: E402
from metrology.pipeline import assess  # noqa: E402
from metrology.uncertainty import CalibrationInput, acquisition_budget, label_index  # noqa: E402
from plenoptic.calibration import calibrate, planar_grid_mm, simulate_observations, target_poses  # noqa: E402
from plenoptic.simulate import board_pose, capture, thesis_camera  # noqa: E402
from targets import board_truth  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
DISTANCE_MM = 450.0
REPEAT = 7
KNOB_SEEDS = 12
TRUTH_SEEDS = 16
#: variogram designs (points per face, random pairs per face, nearest neighbours); the default first
DESIGNS = ((400, 4000, 8), (300, 3000, 8), (400, 4000, 6), (400, 2000, 8), (200, 2000, 8), (200, 1000, 6))


def _timed(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def calibrated(camera):
    m = camera.model
    poses = target_poses(8, model=m, distance_mm=DISTANCE_MM, rng=1)
    obs = simulate_observations(m, planar_grid_mm(), poses, sigma_px=0.3, sigma_v=0.0005, rng=1)
    nominal = dataclasses.replace(
        m,
        focal_length_mm=m.focal_length_mm * 1.02,
        mla_sensor_distance_mm=m.mla_sensor_distance_mm * 1.05,
        focus_distance_mm=m.focus_distance_mm * 1.03,
        d1=0.0,
        dd=0.0,
    )
    return calibrate(obs, nominal, sigma_px=0.3, sigma_v=0.0005)


def calibration_input(result, points, index, rng=0):
    """The camera side of the seam: θ -> points through the calibrated projection model."""
    names = tuple(result.parameters["parameter"])
    theta = result.parameters["value"].to_numpy(dtype=float)
    sub, lab_sub = index.draw(200, rng=rng, keep=[-2])
    x_px, y_px, v = result.model.to_virtual(points[sub])

    def points_from_parameters(t):
        return result.model.replace(**dict(zip(names, map(float, t)))).to_metric(x_px, y_px, v)

    return CalibrationInput(theta, result.covariance, names, lab_sub, points_from_parameters)


def variogram_tradeoff(camera, truth, result) -> list[dict]:
    """Rows of ``uncertainty_tradeoff.csv`` (module docstring)."""
    from metrology.uncertainty import noise_sample
    from metrology.uncertainty.noise import face_noise

    rows = []
    for dist in (450.0, 750.0):
        acq = capture(camera, truth, board_pose(truth, dist), calibration=result.model, rng=3)[0]
        a = assess(acq.points_mm, truth, method="tls")
        index = label_index(a.labels)
        counts = index.face_counts(len(truth.faces))
        b, lab, centre = noise_sample(acq.points_mm, index, a.board_from_camera, rng=0)
        nf = len(truth.faces)

        def u_of(mp, nr, k, seed):
            t, corr = face_noise(
                b, lab, nf, camera_centre_board_mm=centre, counts=counts, rng=seed,
                max_points_per_face=mp, n_random_pairs=nr, k_neighbours=k,
            )  # fmt: skip
            return float(np.nanmedian(t["u_noise_mm"])), corr.length_mm

        u_of(*DESIGNS[0], 0)  # warm-up (numba kernels compile on first use)
        ref = float(np.mean([u_of(1000, 20_000, 8, 100 + s)[0] for s in range(KNOB_SEEDS)]))
        for mp, nr, k in DESIGNS:
            us, ls, ts = [], [], []
            for seed in range(KNOB_SEEDS):
                t, (u, ell) = _timed(lambda mp=mp, nr=nr, k=k, seed=seed: u_of(mp, nr, k, seed), 1)
                us.append(u), ls.append(ell), ts.append(t)
            us = np.asarray(us)
            rows.append(
                {
                    "distance_mm": dist, "max_points_per_face": mp, "n_random_pairs": nr, "k_neighbours": k,
                    "face_noise_s": statistics.median(ts), "median_u_noise_mm": float(us.mean()),
                    "bias_vs_large_design": float(us.mean() / ref - 1), "sd_over_seeds": float(us.std(ddof=1) / ref),
                    # the bias is a mean over KNOB_SEEDS draws: its own standard error (the large design's not included)
                    "bias_se": float(us.std(ddof=1) / ref / np.sqrt(KNOB_SEEDS)),
                    "length_mm": float(np.mean(ls)), "length_sd_mm": float(np.std(ls, ddof=1)),
                }
            )  # fmt: skip
            r = rows[-1]
            print(
                f"  {dist:.0f} mm design {mp}/{nr}/k{k}: face_noise {1000 * r['face_noise_s']:.0f} ms, u_noise bias "
                f"{r['bias_vs_large_design']:+.1%} ± {r['bias_se']:.1%}, scatter {r['sd_over_seeds']:.1%} over {KNOB_SEEDS} seeds"
            )
    return rows


def noise_against_truth(camera, truth, result) -> list[dict]:
    """Rows of ``uncertainty_noise_truth.csv`` (module docstring)."""
    from metrology.uncertainty import noise_sample
    from metrology.uncertainty.noise import face_noise

    nf = len(truth.faces)
    rows = []
    for dist in (450.0, 750.0):
        means, u_default, u_large = [], [], []
        for seed in range(TRUTH_SEEDS):
            acq = capture(camera, truth, board_pose(truth, dist), calibration=result.model, rng=100 + seed)[0]
            a = assess(acq.points_mm, truth, method="tls")
            on = a.labels >= 0
            z = apply_transform(np.asarray(acq.board_from_camera), acq.points_mm)[on, 2]
            count = np.bincount(a.labels[on], minlength=nf)
            means.append(np.bincount(a.labels[on], weights=z, minlength=nf) / np.maximum(count, 1))
            index = label_index(a.labels)
            b, lab, centre = noise_sample(acq.points_mm, index, a.board_from_camera, rng=seed)
            kw = dict(camera_centre_board_mm=centre, counts=index.face_counts(nf), rng=seed)
            u_default.append(face_noise(b, lab, nf, **kw)[0]["u_noise_mm"].to_numpy())
            u_large.append(
                face_noise(b, lab, nf, max_points_per_face=1000, n_random_pairs=20_000, **kw)[0][
                    "u_noise_mm"
                ].to_numpy()
            )
        sd = np.std(np.asarray(means), axis=0, ddof=1)
        row = {
            "distance_mm": dist, "seeds": TRUTH_SEEDS, "true_sd_face_mean_mm": float(np.median(sd)),
            "u_noise_default_mm": float(np.median(np.mean(u_default, axis=0))),
            "u_noise_large_design_mm": float(np.median(np.mean(u_large, axis=0))),
            "ratio_default_to_true": float(np.median(np.mean(u_default, axis=0) / sd)),
            "ratio_large_to_true": float(np.median(np.mean(u_large, axis=0) / sd)),
        }  # fmt: skip
        rows.append(row)
        print(
            f"  {dist:.0f} mm: true sd of a face mean {row['true_sd_face_mean_mm']:.3f} mm (median over faces, "
            f"{TRUTH_SEEDS} noise seeds); u_noise / true: default {row['ratio_default_to_true']:.2f}, "
            f"1000-point design {row['ratio_large_to_true']:.2f}"
        )
    return rows


def main() -> int:
    camera = thesis_camera()
    truth = board_truth()
    result = calibrated(camera)
    acq = capture(camera, truth, board_pose(truth, DISTANCE_MM), calibration=result.model, rng=3)[0]
    p = acq.points_mm
    rows = []
    faces = truth.faces["face"].astype(str).tolist()
    heights = truth.faces["height_mm"].to_numpy()
    for method in ("tls", "cad"):
        a = assess(p, truth, method=method)  # warm-up (and the labels)
        d = a.diagnostics

        def budget(mode, a=a, n_draws=1000, correlation=None):
            index = label_index(a.labels)
            cal = calibration_input(result, p, index)
            return acquisition_budget(
                p,
                index,
                faces,
                heights,
                a.board_from_camera,
                plate_top_z_mm=float(truth.plate_top_z_mm),
                calibration=cal,
                height_mm=a.faces["mean_mm"].to_numpy(),
                mode=mode,
                n_draws=n_draws,
                correlation=correlation,
            )

        gum = budget("gum")  # warm-up (numba kernels compile on first use)
        t_assess, t_gum, t_run = [], [], []
        for _ in range(REPEAT):
            t_assess.append(_timed(lambda method=method: assess(p, truth, method=method), 1)[0])
            t_gum.append(_timed(lambda: budget("gum"), 1)[0])
            t_run.append(_timed(lambda: budget("gum", correlation=gum.correlation), 1)[0])
        t_assess, t_gum, t_run = (statistics.median(t) for t in (t_assess, t_gum, t_run))
        t_mc, mc = _timed(lambda: budget("mc"), 1)

        def relabel(a=a, d=d):
            b = apply_transform(a.board_from_camera, p)
            return segment_faces(b, truth, margin_mm=d["margin_mm"], height_gate_mm=d["height_gate_mm"]).labels

        t_label, labels = _timed(relabel, 1)
        same = float(np.mean(labels == a.labels))
        ok = gum.faces["status"] == "ok"
        status = mc.validation["status"].value_counts(normalize=True)
        agree = float(status.get("agree", 0.0))
        disagree = float(status.get("disagree", 0.0))
        rows.append(
            {
                "method": method,
                "n_points": p.shape[0],
                "assess_s": t_assess,
                "relabel_s": t_label,
                "gum_s": t_gum,
                "mc_1000_s": t_mc,
                "gum_over_assess": t_gum / t_assess,
                "gum_in_run_s": t_run,
                "gum_in_run_over_assess": t_run / t_assess,
                "relabel_over_assess": t_label / t_assess,
                "relabel_agreement": same,
                "median_u_mm": float(gum.faces.loc[ok, "u_mm"].median()),
                "median_u_calibration_mm": float(gum.faces.loc[ok, "u_calibration_mm"].median()),
                "median_u_noise_mm": float(gum.faces.loc[ok, "u_noise_mm"].median()),
                "length_mm": gum.correlation.length_mm,
                "gum_mc_agree_share": agree,
                "gum_mc_disagree_share": disagree,
            }
        )
        r = rows[-1]
        print(
            f"{method}: {r['n_points']} points; assess {t_assess:.2f} s; budget (gum) {t_gum:.3f} s = "
            f"{r['gum_over_assess']:.1%} of assess (goal <= 20 %; relabelling, no longer needed, would add {r['relabel_over_assess']:.1%}); "
            f"in a run, the correlation fitted once per run: {t_run:.3f} s = {r['gum_in_run_over_assess']:.1%}; "
            f"Monte Carlo 1000 draws {t_mc:.2f} s (goal <= 5 s); GUM-S1 §8: agree {agree:.0%}, disagree {disagree:.0%} of faces (rest inconclusive at 1000 draws); "
            f"median u {r['median_u_mm']:.3f} mm (calibration {r['median_u_calibration_mm']:.3f}, noise "
            f"{r['median_u_noise_mm']:.3f}), correlation length {r['length_mm']:.2f} mm"
        )
    print("variogram design (speed vs accuracy):")
    trade = variogram_tradeoff(camera, truth, result)
    print("noise term against the truth:")
    against = noise_against_truth(camera, truth, result)
    RESULTS.mkdir(parents=True, exist_ok=True)
    tables = (("uncertainty.csv", rows), ("uncertainty_tradeoff.csv", trade), ("uncertainty_noise_truth.csv", against))
    for name, table in tables:
        with (RESULTS / name).open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(table[0]))
            w.writeheader()
            w.writerows(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
