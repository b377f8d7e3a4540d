"""Repeated measures (methods on the same acquisitions), Holm via statsmodels, ISO 5725 conditions."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from metrology.compare import compare_runs
from metrology.compare.repeated import (
    mixed_model_table,
    repeated_limits_of_agreement,
    reproducibility_refusal,
    shared_acquisition_groups,
)
from metrology.compare.runs import load_run
from metrology.compare.stat_tests import holm_adjust, paired_tests


@pytest.mark.parametrize("seed", range(20))
def test_holm_equals_statsmodels_multipletests(seed):
    from statsmodels.stats.multitest import multipletests

    g = np.random.default_rng(seed)
    p = g.uniform(0, 1, g.integers(1, 60)) ** g.uniform(1, 6)  # many small p-values, some ties at 1
    p[: g.integers(0, 3)] = p[-1]  # exact ties
    # the same arithmetic (multiply by m - j + 1, running max, clip at 1): equal to rounding
    np.testing.assert_allclose(holm_adjust(p), multipletests(p, method="holm")[1], rtol=0, atol=1e-15)


def test_paired_t_matches_a_hand_computation():
    a = np.array([1.0, 2.0, 3.5, 4.0, 2.5])
    b = np.array([1.5, 2.9, 3.4, 5.1, 3.0])
    d = b - a  # 0.5, 0.9, -0.1, 1.1, 0.5: mean 0.58, sd by hand
    mean = 0.58
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / 4)
    t_hand = mean / (sd / math.sqrt(5))
    row = paired_tests(["f"], {"f": a}, {"f": b}, n_resamples=99, confidence=0.95, rng=np.random.default_rng(0))[0]
    assert row["statistic"] == pytest.approx(t_hand, rel=1e-12)  # closed form
    assert row["df"] == 4 and row["se_mm"] == pytest.approx(sd / math.sqrt(5), rel=1e-12)
    # two-sided p of t = 2.8226 with 4 df (table value ≈ 0.0478)
    assert row["p_value"] == pytest.approx(0.0478, abs=5e-4)


def _table(method, acq_effect, face_effect, noise, shift, acqs, path="shots"):
    rows = []
    for i, ae in enumerate(acq_effect):
        for j, fe in enumerate(face_effect):
            rows.append(
                {
                    "acquisition": acqs[i],
                    "face": f"f{j}",
                    "truth_mm": 3.0 + j,
                    "error_mm": ae + fe + shift + noise[i, j],
                    "status": "ok",
                    "method": method,
                }
            )
    return pd.DataFrame(rows)


def _design(sd_acq=0.4, sd_res=0.1, n_acq=60, n_face=10, shifts=(0.0, 0.25), seed=3):
    g = np.random.default_rng(seed)
    acq = g.normal(0, sd_acq, n_acq)
    face = g.normal(0, 0.3, n_face)
    acqs = [f"a{i}" for i in range(n_acq)]
    return [
        load_run(
            _table(f"m{k}", acq, face, g.normal(0, sd_res, (n_acq, n_face)), s, acqs), f"m{k}", source_name="shots"
        )
        for k, s in enumerate(shifts)
    ]


def test_mixed_model_recovers_known_variance_components_and_method_shift():
    runs = _design()
    groups = shared_acquisition_groups(runs)
    assert len(groups) == 1 and len(groups[0]) == 2
    t = mixed_model_table(groups, "error_mm")
    row = t.iloc[0]
    assert row["term"] == "method[m1] - m0"
    # the shift is estimated from 600 paired differences of residual sd 0.1·√2: se ≈ 0.0058
    assert row["estimate_mm"] == pytest.approx(0.25, abs=0.02)
    assert row["se_mm"] == pytest.approx(0.1 * math.sqrt(2 / 600), rel=0.15)  # REML se vs its closed form
    # acquisition sd 0.4 from 60 draws: ±0.04 at 1σ (sd of an sd ≈ σ/√(2n)), so 3σ
    assert row["acquisition_sd_mm"] == pytest.approx(0.4, abs=0.12)
    assert row["residual_sd_mm"] == pytest.approx(0.1, rel=0.08)  # 1200 residuals: ±2 % at 1σ
    assert row["p_holm"] < 1e-6


def test_compare_runs_switches_to_repeated_measures_and_says_so():
    res = compare_runs(_design(n_acq=12, n_face=4, shifts=(0.0, 0.25, 0.0)), n_resamples=99)
    assert res.design == "repeated_measures"
    assert res.omnibus.empty and len(res.mixed_model) == 2 and len(res.friedman) == 4
    assert any("repeated measures detected" in n for n in res.notes)
    assert res.reproducibility.empty  # two methods: fixed effects, not laboratories
    assert any("methods are fixed effects" in n for n in res.notes)


def test_repeated_limits_of_agreement_use_the_variance_components():
    g = np.random.default_rng(5)
    k, m = 40, 25
    subj = np.repeat(np.arange(k), m)
    d = 0.2 + g.normal(0, 0.5, k)[subj] + g.normal(0, 0.1, k * m)
    r = repeated_limits_of_agreement(d, subj)
    # total sd √(0.5² + 0.1²) = 0.51; between from 40 subjects: ±0.06 at 1σ
    assert r["sd_mm"] == pytest.approx(math.hypot(0.5, 0.1), abs=0.15)
    assert r["sd_within_mm"] == pytest.approx(0.1, rel=0.05)  # 960 df
    # the bias CI comes from 40 subject means, not 1000 points: about 7x wider than the naive one
    naive = 2 * 1.96 * d.std(ddof=1) / math.sqrt(d.size)
    assert (r["bias_ci_high_mm"] - r["bias_ci_low_mm"]) > 3 * naive
    # the hand decomposition, balanced case: s_b² = (MS_b - MS_w) / m
    means = d.reshape(k, m).mean(axis=1)
    ms_b = m * means.var(ddof=1)
    ms_w = ((d.reshape(k, m) - means[:, None]) ** 2).sum() / (k * m - k)
    assert r["sd_mm"] == pytest.approx(math.sqrt((ms_b - ms_w) / m + ms_w), rel=1e-12)


def _cond_run(label, cond, seed):
    g = np.random.default_rng(seed)
    rows = [
        {
            "acquisition": f"{label}{i}",
            "face": "f0",
            "truth_mm": 3.0,
            "error_mm": g.normal(),
            "status": "ok",
            "method": "cad",
            **cond,
        }
        for i in range(5)
    ]
    return load_run(pd.DataFrame(rows), label, source_name=label)


def test_reproducibility_refused_for_same_conditions_and_computed_for_different():
    same = [
        _cond_run("A", {"setup_id": "s1", "calibration_id": "c1"}, 1),
        _cond_run("B", {"setup_id": "s1", "calibration_id": "c1"}, 2),
    ]
    assert "same recorded conditions" in reproducibility_refusal(same)
    assert "record no conditions" in reproducibility_refusal([_cond_run("A", {}, 1), _cond_run("B", {}, 2)])
    diff = [same[0], _cond_run("B", {"setup_id": "s2", "calibration_id": "c2"}, 2)]
    assert reproducibility_refusal(diff) == ""
    res = compare_runs(same, n_resamples=99)
    assert res.reproducibility.empty and any("same recorded conditions" in n for n in res.notes)
    res = compare_runs(diff, n_resamples=99)
    assert len(res.reproducibility) == 1


def test_runs_sharing_all_but_one_acquisition_are_named_not_silently_dropped():
    runs = _design(n_acq=12, n_face=4)
    full = compare_runs(runs, n_resamples=99)
    assert not any("share only" in n for n in full.notes) and len(full.mixed_model)
    # one method refused the last acquisition: no shared set, and a note says why
    b = load_run(runs[1].faces[runs[1].faces["acquisition"] != "a11"].assign(method="m1"), "m1", source_name="shots")
    res = compare_runs([runs[0], b], n_resamples=99)
    assert shared_acquisition_groups([runs[0], b]) == [] and res.mixed_model.empty
    assert any("share only 11 of 12" in n for n in res.notes)
