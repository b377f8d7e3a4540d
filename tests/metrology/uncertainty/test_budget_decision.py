"""Budget arithmetic, E_n, decisions and the artefact term, against numbers worked by hand."""

import numpy as np
import pandas as pd
import pytest

from metrology.uncertainty import (
    THERMAL_EXPANSION_PER_K,
    UncertaintyError,
    artefact_uncertainty,
    budget_table,
    combine,
    conformity,
    coverage_check,
    en_number,
    is_difference,
    run_budget,
)


def test_en_by_hand():
    # error 1.1 mm, U_meas 0.8, U_ref 0.6 -> sqrt(0.64 + 0.36) = 1.0 -> E_n = 1.1
    assert en_number(1.1, 0.8, 0.6) == pytest.approx(1.1)
    assert en_number(-0.3, 0.3, 0.4) == pytest.approx(-0.6)
    assert en_number(0.0, 0.0, 0.0) == 0.0
    assert en_number(0.1, 0.0, 0.0) == np.inf  # nothing uncertain and an error: flagged, not NaN


def test_combine_by_hand():
    # u_cal 0.3, u_noise = 0.8 / sqrt(16) = 0.2, u_reg 0.1, u_art 0.4 (3-4-5 style numbers)
    terms = {
        "calibration": ([0.3], [1.0]),
        "noise": ([0.8], [0.25]),
        "registration": ([0.1], [-1.0]),
        "artefact": ([0.4], [-1.0]),
    }
    out = combine(["A"], terms, error_mm=[0.5]).iloc[0]
    u = np.sqrt(0.09 + 0.04 + 0.01)
    assert out["u_mm"] == pytest.approx(u)
    assert out["U_mm"] == pytest.approx(2 * u)
    assert out["U_ref_mm"] == pytest.approx(0.8)
    assert out["u_error_mm"] == pytest.approx(np.sqrt(0.30))
    assert out["share_calibration"] == pytest.approx(0.09 / 0.30)
    assert out["share_artefact"] == pytest.approx(0.16 / 0.30)
    assert out["dominant"] == "artefact"
    assert out["En"] == pytest.approx(0.5 / np.sqrt(4 * 0.14 + 0.64))
    long = budget_table(["A"], terms)
    assert long["share"].sum() == pytest.approx(1.0)
    assert long.set_index("term").loc["noise", "sensitivity"] == 0.25


def test_run_budget_averages_random_terms_only():
    rows = []
    for a in range(4):
        t = combine(
            ["A"],
            {
                "calibration": ([0.2], [1]),
                "noise": ([0.4], [1]),
                "registration": ([0.2], [1]),
                "artefact": ([0.1], [1]),
            },
            error_mm=[0.1 * a],
        )
        t["acquisition"] = a
        t["height_mm"] = 10 + 0.1 * a
        rows.append(t)
    run = run_budget(pd.concat(rows), heights_mm="height_mm").iloc[0]
    assert run["u_noise_mm"] == pytest.approx(0.4 / 2)  # sqrt(4 * 0.16) / 4
    assert run["u_calibration_mm"] == pytest.approx(0.2)  # one calibration: does not average down
    assert run["u_artefact_mm"] == pytest.approx(0.1)
    assert run["error_mm"] == pytest.approx(0.15)
    obs = np.std(10 + 0.1 * np.arange(4), ddof=1) / 2
    assert run["random_ratio"] == pytest.approx(obs / np.hypot(0.2, 0.1))
    indep = run_budget(pd.concat(rows), shared_calibration=False).iloc[0]
    assert indep["u_calibration_mm"] == pytest.approx(0.1)
    sample = run_budget(pd.concat(rows), n_acquisitions=16).iloc[0]  # 4 budgeted of a 16-acquisition run
    assert sample["u_noise_mm"] == pytest.approx(0.4 / 4) and sample["n_acquisitions"] == 16


def test_is_difference():
    d = is_difference([1.0, 1.0], [0.5, 0.2], [0.15, 0.15], [0.2, 0.2])
    # U = 2 * 0.25 = 0.5: a difference of 0.5 is not a difference, 0.8 is
    assert d["U_difference_mm"].tolist() == pytest.approx([0.5, 0.5])
    assert d["significant"].tolist() == [False, True]
    shared = is_difference(1.0, 0.7, 0.2, 0.2, u_ab_mm2=0.035)  # var = 0.08 - 0.07 = 0.01 -> U = 0.2
    assert shared["U_difference_mm"].iloc[0] == pytest.approx(0.2)
    assert bool(shared["significant"].iloc[0])


def test_conformity_iso_14253_zones():
    # MPE 1.0 mm, U 0.2: pass inside [-0.8, 0.8], fail outside [-1.2, 1.2], undecided between
    got = conformity([0.0, 0.79, 0.9, 1.19, 1.21, -1.3, np.nan], 0.2, upper_mm=1.0)
    assert got.tolist() == ["pass", "pass", "undecided", "undecided", "fail", "fail", "undecided"]
    assert conformity([0.0], 1.2, upper_mm=1.0).tolist() == ["undecided"]  # no conformance zone left
    assert conformity([0.1], 0.1, upper_mm=0.5, lower_mm=0.1).tolist() == ["undecided"]
    assert conformity([0.3], 0.1, upper_mm=0.5, lower_mm=0.1).tolist() == ["pass"]
    with pytest.raises(UncertaintyError, match="lower_mm"):
        conformity([0.0], 0.1, upper_mm=0.1, lower_mm=0.2)


def test_conformity_band_edges_and_guard_bands():
    # MPE 1.0, U 0.25 (binary fractions: the edges are exact in floating point)
    edges = [0.75, 0.75 + 2**-20, 1.25, 1.25 + 2**-20]  # MPE - U, just past it, MPE + U, just past it
    assert conformity(edges, 0.25, upper_mm=1.0).tolist() == ["pass", "undecided", "undecided", "fail"]
    assert conformity(np.negative(edges), 0.25, upper_mm=1.0).tolist() == ["pass", "undecided", "undecided", "fail"]
    assert conformity([1.0, 1.0 + 2**-20], 0.0, upper_mm=1.0).tolist() == ["pass", "fail"]  # U = 0: plain MPE test
    # U per value (broadcast): the guard band of each value is its own U
    assert conformity([0.5, 0.5], [0.4, 0.6], upper_mm=1.0).tolist() == ["pass", "undecided"]
    # asymmetric limits [0.25, 0.75], U 0.125: the guard bands shrink/widen each limit by U
    e = 2**-20
    got = conformity(
        [0.375, 0.375 - e, 0.625, 0.625 + e, 0.875, 0.875 + e, 0.125 - e, 0.125], 0.125, upper_mm=0.75, lower_mm=0.25
    )
    assert got.tolist() == ["pass", "undecided", "pass", "undecided", "undecided", "fail", "fail", "undecided"]
    with pytest.raises(UncertaintyError, match="U_mm"):
        conformity([0.0], -0.1, upper_mm=1.0)


def test_conformity_decisions_are_wrong_at_most_at_the_one_sided_rate():
    # ISO 14253-1's point: with U = 2u a "pass" (or "fail") is wrong only if the error of the
    # measurement exceeds U in one direction, P(Z > 2) = 2.3 %; simulated with true values spread
    # over the zone and its edges. 200 000 draws: the binomial sd of a 2.3 % share is < 0.1 %.
    rng = np.random.default_rng(7)
    u = 0.05
    true = rng.uniform(-1.4, 1.4, 200_000)
    measured = true + u * rng.standard_normal(true.size)
    d = conformity(measured, 2 * u, upper_mm=1.0)
    conforming = np.abs(true) <= 1.0
    assert (~conforming[d == "pass"]).mean() < 0.023  # a conforming verdict on a non-conforming part
    assert conforming[d == "fail"].mean() < 0.023  # and the reverse
    assert 0.05 < (d == "undecided").mean() < 0.25  # the bands are 4U = 0.2 of the 2.8 wide range: ~ 0.14


def test_acceptance_and_compare_share_the_decision():
    from metrology.compare.acceptance import AcceptanceError, conformity_zone

    rng = np.random.default_rng(3)
    v, big_u = rng.normal(0.0, 1.0, 500), rng.uniform(0.0, 0.5, 500)
    np.testing.assert_array_equal(conformity_zone(v, 1.0, big_u), conformity(v, big_u, upper_mm=1.0))
    with pytest.raises(AcceptanceError, match="u_expanded_mm"):
        conformity_zone([0.1], 1.0, np.nan)  # acceptance figures demand a finite U


def test_coverage_check_binomial():
    e = np.r_[np.zeros(190), np.ones(10)]  # 190 of 200 covered by U = 0.5
    c = coverage_check(e, 0.5, probability=0.95)
    assert c["coverage"] == 0.95 and c["consistent"]
    assert c["p_value"] == pytest.approx(1.0)
    low = coverage_check(np.r_[np.zeros(170), np.ones(30)], 0.5, probability=0.95)
    assert not low["consistent"] and low["p_value"] < 1e-4


def test_artefact_thermal_by_hand():
    alpha, rel = THERMAL_EXPANSION_PER_K["PLA"]
    t = pd.DataFrame({"face": ["B"], "height_mm": [30.02], "u_mm": [0.01]})
    out = artefact_uncertainty(
        ["A", "B"], [10.0, 30.0], t, material="PLA", temperature_offset_K=5.0, u_temperature_K=1.0
    )
    b = out.set_index("face").loc["B"]
    assert b["truth_source"] == "measured"
    assert b["thermal_correction_mm"] == pytest.approx(alpha * 5 * 30.02)
    assert b["truth_mm"] == pytest.approx(30.02 * (1 + 5 * alpha))
    u_th = np.hypot(5 * 30.02 * alpha * rel, alpha * 30.02 * 1.0)
    assert b["u_thermal_mm"] == pytest.approx(u_th)
    assert b["u_artefact_mm"] == pytest.approx(np.hypot(0.01, u_th))
    a = out.set_index("face").loc["A"]
    assert a["truth_source"] == "nominal" and a["u_truth_mm"] == 0.0


@pytest.mark.parametrize(
    ("table", "word"),
    [
        (pd.DataFrame({"face": ["A"], "height_mm": [1.0]}), "u_mm"),
        (pd.DataFrame({"face": ["A", "A"], "height_mm": [1.0, 2.0], "u_mm": [0.1, 0.1]}), "unique"),
        (pd.DataFrame({"face": ["A"], "height_mm": [1.0], "u_mm": [-0.1]}), ">= 0"),
        (pd.DataFrame({"face": ["Z"], "height_mm": [1.0], "u_mm": [0.1]}), "not faces"),
    ],
)
def test_truth_table_refused_with_reason(table, word):
    with pytest.raises(UncertaintyError, match=word):
        artefact_uncertainty(["A"], [1.0], table)


def test_temperature_without_material_refused():
    with pytest.raises(UncertaintyError, match="material"):
        artefact_uncertainty(["A"], [1.0], temperature_offset_K=3.0)
