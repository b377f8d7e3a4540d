"""Simulated validity runs: re-calibrated runs carry differing conditions; sensitivity by common seeds."""

from __future__ import annotations

import numpy as np
import pytest

from metrology import compare_runs
from reports.workflows.validity_runs import recalibrated_runs, simulated_sensitivity

FAST = {"acquisitions": 2, "pixel_stride": 8}  # the coarsest resolution the board's faces still resolve


@pytest.fixture(scope="module")
def runs():
    return recalibrated_runs(n_runs=2, **FAST)


def test_recalibrated_runs_are_reproducibility_conditions(runs):
    cond = [tuple(f[k].iloc[0] for k in ("setup_id", "calibration_id", "date")) for f in runs]
    assert len(set(cond)) == 2 and all(len({c[i] for c in cond}) == 2 for i in range(3))  # each differs
    assert set(runs[0]["acquisition"]).isdisjoint(runs[1]["acquisition"])  # fresh captures
    res = compare_runs(runs, labels=["a", "b"], n_resamples=99)
    rep = res.reproducibility
    assert len(rep) > 40  # computed, not refused (most of the 49 faces)
    # ISO 5725-2: s_R^2 = s_r^2 + s_L^2, face by face
    np.testing.assert_allclose(
        rep["reproducibility_sd_mm"] ** 2,
        rep["repeatability_sd_mm"] ** 2 + rep["between_run_sd_mm"] ** 2,
        rtol=1e-9,  # the table's own arithmetic; rounding only
    )
    # the same captures with one set of conditions are refused (repeatability, not reproducibility)
    same = [f.assign(setup_id="s", calibration_id="c", date="d") for f in runs]
    refused = compare_runs(same, labels=["a", "b"], n_resamples=99)
    assert not len(refused.reproducibility)
    assert any("same recorded conditions" in n for n in refused.notes)


def test_recalibrated_runs_refuse_a_single_run():
    with pytest.raises(ValueError, match="n_runs"):
        recalibrated_runs(n_runs=1)


def test_the_distortion_drives_the_mean_error_and_the_floor_does_not():
    # stride 6 rather than FAST's 8: at stride 8 a +20 % floor moved the pose's subsample enough to
    # lose a face (a discrete event, flagged non-smooth), which is not the slope this test is about
    t = simulated_sensitivity(
        constants=("depth_distortion_d1", "noise_floor_mm"),
        distances_mm=(450.0,),
        methods=("height_lsq",),
        acquisitions=3,
        pixel_stride=6,
    )
    mean_rows = t[t["figure"] == "mean_abs_relative_error_mm"].set_index("constant")
    assert mean_rows["smooth"].all()  # slopes, not discrete events of the assessment
    e = mean_rows["elasticity"]
    # the systematic height error comes from the depth distortion the calibration leaves (d1): its
    # elasticity is of order one; the per-point floor averages out of a face mean (~1000 points)
    assert e["depth_distortion_d1"] > 0.3
    assert abs(e["noise_floor_mm"]) < 0.5 * e["depth_distortion_d1"]
    assert t["base"].nunique() == 2  # one base run (common seeds) for both constants, two figures
    with pytest.raises(ValueError, match="rel_step"):
        simulated_sensitivity(rel_step=1.5)
    with pytest.raises(ValueError, match="unknown scene key"):
        simulated_sensitivity(constants=("no_such_constant",))


def test_one_pick_per_run_narrows_the_range_a_pick_per_acquisition_widens():
    from reports.workflows.validity_runs import pick_spread

    # stride 5: at 8 the coarse segmentation loses faces now and then, which moves every method's range
    t = pick_spread(pick_seeds=(0, 1), distances_mm=(450.0,), acquisitions=2, pixel_stride=5)
    assert (t["method"] == "height_lsq").sum() == 1 and (t["method"] == "three_point").sum() == 2
    r = t.groupby("method")["range_mm"].mean()
    # a pick per acquisition: three single points with ~1 mm noise ~150 mm apart tilt each acquisition by
    # its own ~1e-2 rad, i.e. ~1 mm over the board; one pick per run makes that tilt common to the run
    assert r["three_point"] < 0.5 * r["three_point_each"]
    # ... so what is left is the face means' own scatter, the range algorithm 2 has (its plane through
    # face means barely moves): equal within 30 %
    assert abs(r["three_point"] - r["height_lsq"]) < 0.3 * r["height_lsq"]
