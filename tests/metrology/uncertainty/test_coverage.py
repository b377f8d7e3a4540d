"""Coverage proof (issue 15 §3) on the small simulated chain of ``chain.py`` (stated as such).

Correctly specified: the calibration fits the terms the simulated camera has; over 200
independent seeds (re-calibrated, re-positioned; one face counted per seed, so the counted
measurements are independent) the share with |error| ≤ U (measurement and reference combined,
i.e. |E_n| ≤ 1) is 95.45 % within its binomial range. Mis-specified: the calibration leaves out
the radial depth distortion; coverage collapses and E_n flags the faces the distortion moves.
"""

import numpy as np
import pandas as pd

from metrology.uncertainty import acquisition_budget, coverage_check

from .chain import simulate

FACES = np.array(["F0", "F1", "F2"])


def run(n_seeds, *, misspecified):
    rows = []
    for seed in range(n_seeds):
        s = simulate(seed, misspecified=misspecified)
        b = acquisition_budget(
            s["points"], s["labels"], s["faces"], s["nominal"], s["pose"],
            plate_top_z_mm=0.0, calibration=s["calibration"], truth_table=s["truth_table"], rng=seed,
        )  # fmt: skip
        f = b.faces.copy()
        f["seed"] = seed
        rows.append(f)
    return pd.concat(rows, ignore_index=True)


def test_correctly_specified_model_covers_and_needs_every_term(record_property):
    # one 200-seed simulation for the three checks below (one test, so xdist runs it once)
    specified = run(200, misspecified=False)
    _coverage_is_nominal(specified, record_property)
    _every_term_is_present(specified)
    _sigma_over_sqrt_n_under_covers(specified, record_property)


def _coverage_is_nominal(specified, record_property):
    one = specified[specified["face"] == FACES[specified["seed"] % 3]]  # one face per seed: independent
    assert len(one) == 200
    c = coverage_check(one["error_mm"], np.hypot(one["U_mm"], one["U_ref_mm"]), alpha=0.01)
    text = f"{c['coverage']:.3f}, binomial 99 % range [{c['low']:.3f}, {c['high']:.3f}]"
    print(f"coverage (specified, 200 independent faces): {text}")
    record_property("figure: uncertainty coverage, correctly specified model (200 independent faces)", text)
    # 99 % two-sided binomial range around P(|Z| <= 2): a correct budget fails this 1 % of the time
    assert c["consistent"], c
    assert np.array_equal(one["En"].abs() <= 1, one["error_mm"].abs() <= np.hypot(one["U_mm"], one["U_ref_mm"]))


def _every_term_is_present(specified):
    mean = specified[["u_calibration_mm", "u_noise_mm", "u_registration_mm", "u_artefact_mm"]].mean()
    assert (mean > 0.01).all(), mean  # the chain is built so that no term is negligible
    # the correlation matters: n_eff is far below n (625 points per face, l = 1.5 mm)
    ratio = specified["n_eff"] / specified["n"]
    assert ratio.median() < 0.15 and ratio.max() < 0.3, ratio.describe()  # true ratio 56 / 576 = 0.10


def _sigma_over_sqrt_n_under_covers(specified, record_property):
    one = specified[specified["face"] == FACES[specified["seed"] % 3]]
    naive_noise = one["sigma_mm"] / np.sqrt(one["n"])
    u_naive = np.sqrt(
        one["u_calibration_mm"] ** 2 + naive_noise**2 + one["u_registration_mm"] ** 2 + one["u_artefact_mm"] ** 2
    )
    c = coverage_check(one["error_mm"], 2 * u_naive, alpha=0.01)
    record_property("figure: uncertainty coverage with sigma/sqrt(n) instead of n_eff", f"{c['coverage']:.3f}")
    assert c["coverage"] < c["low"], c  # ignoring the correlation under-states U


def test_misspecified_model_drops_coverage_and_en_flags(record_property):
    df = run(40, misspecified=True)
    one = df[df["face"] == FACES[df["seed"] % 3]]
    c = coverage_check(one["error_mm"], np.hypot(one["U_mm"], one["U_ref_mm"]), alpha=0.01)
    print(f"coverage (mis-specified, 40 faces): {c['coverage']:.3f}")
    assert c["coverage"] < c["low"]
    flagged = (df["En"].abs() > 1).groupby(df["face"]).mean()
    bias = df.groupby("face")["error_mm"].mean().abs()
    # the face the unmodelled distortion moves most is flagged nearly always, the least moved rarely
    record_property(
        "figure: uncertainty coverage, mis-specified model (40 faces)",
        f"{c['coverage']:.3f}; |E_n| > 1 on {flagged[bias.idxmax()]:.0%} of seeds at the most-shifted face, "
        f"{flagged[bias.idxmin()]:.0%} at the least",
    )
    assert flagged[bias.idxmax()] > 0.9
    assert flagged[bias.idxmin()] < 0.2
