"""Repeated measures: methods applied to the same acquisitions, and ISO 5725 conditions.

When several runs are the *same acquisitions* processed by different methods, the methods are
repeated measures on each acquisition, not independent groups. This module

- finds those sets of runs (:func:`shared_acquisition_groups`);
- fits a linear mixed model per set, ``value ~ method + face + (1 | acquisition)``
  (statsmodels ``MixedLM``, REML; the method effect is a fixed effect, the acquisition a random
  intercept, the face a fixed factor) — :func:`mixed_model_table`;
- tests each face with Friedman's test across the methods (Kendall's W as effect size, Holm
  across faces by ``statsmodels.stats.multitest.multipletests``) — :func:`friedman_table`;
- gives Bland–Altman limits of agreement for differences repeated over faces within each
  acquisition with the variance components of Bland & Altman (2007), ``s² = s²_between(acq) +
  s²_within`` — :func:`repeated_limits_of_agreement`;
- decides whether runs are *reproducibility* conditions in the ISO 5725-1 sense (another set-up,
  calibration, day or operator recorded with each run) — :func:`reproducibility_refusal`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats

from .runs import CONDITION_COLUMNS, Run
from .stat_tests import holm_adjust

__all__ = [
    "FRIEDMAN_COLUMNS",
    "MIXED_COLUMNS",
    "friedman_table",
    "mixed_model_table",
    "repeated_limits_of_agreement",
    "reproducibility_refusal",
    "partial_overlap_notes",
    "shared_acquisition_groups",
]

MIXED_COLUMNS = (
    "runs",
    "term",
    "estimate_mm",
    "se_mm",
    "z",
    "p_value",
    "p_holm",
    "ci_low_mm",
    "ci_high_mm",
    "acquisition_sd_mm",
    "residual_sd_mm",
    "n_obs",
    "n_acquisitions",
    "converged",
)


def shared_acquisition_groups(runs: Sequence[Run]) -> list[list[Run]]:
    """Sets of >= 2 runs holding the same acquisitions of one source and distance, by different methods.

    Parameters
    ----------
    runs : sequence of Run
        The runs of a comparison.
    """
    groups: dict[tuple, list[Run]] = {}
    for r in runs:
        if r.source == "<DataFrame>":
            continue  # an in-memory table without identity (load_runs numbers each source it reads)
        key = (r.source, r.distance_mm, frozenset(r.acquisitions))
        groups.setdefault(key, []).append(r)
    return [g for g in groups.values() if len(g) >= 2 and len({r.method for r in g}) == len(g)]


def partial_overlap_notes(runs: Sequence[Run]) -> list[str]:
    """Notes for runs of one source and distance by different methods that share only some acquisitions.

    :func:`shared_acquisition_groups` needs the same acquisitions in every run of a set; runs that
    differ by a few (one method refused an acquisition the other kept) get no repeated-measures
    analysis, and without a note the empty tables would look like a finding.

    Parameters
    ----------
    runs : sequence of Run
    """
    by_setup: dict[tuple, list[Run]] = {}
    for r in runs:
        if r.source != "<DataFrame>":
            by_setup.setdefault((r.source, r.distance_mm), []).append(r)
    notes = []
    for g in by_setup.values():
        if len(g) < 2 or len({r.method for r in g}) != len(g) or len({frozenset(r.acquisitions) for r in g}) == 1:
            continue
        common = set.intersection(*(set(r.acquisitions) for r in g))
        every = set.union(*(set(r.acquisitions) for r in g))
        notes.append(
            f"runs [{' | '.join(r.label for r in g)}] hold the same source's acquisitions by different methods but "
            f"share only {len(common)} of {len(every)}: no repeated-measures analysis (it needs the same "
            "acquisitions in every run); they are compared as independent groups"
        )
    return notes


def _long(group: Sequence[Run], metric: str) -> pd.DataFrame:
    parts = []
    for r in group:
        m = r.matrix(metric).stack().rename("value").reset_index()
        m["method"] = r.method or r.label
        parts.append(m)
    return pd.concat(parts, ignore_index=True)


def mixed_model_table(groups: Sequence[Sequence[Run]], metric: str, confidence: float = 0.95) -> pd.DataFrame:
    """Per set of shared-acquisition runs: the method effects of ``value ~ method + face + (1|acquisition)``.

    Parameters
    ----------
    groups : sequence of sequences of Run
        From :func:`shared_acquisition_groups`; the first run's method is the reference level.
    metric : str
        Per-acquisition, per-face column (mm).
    confidence : float
        Level of the Wald intervals.

    Returns
    -------
    DataFrame
        :data:`MIXED_COLUMNS`; one row per non-reference method (``term = "method[<m>] - <ref>"``),
        with the REML variance components as SDs (mm). Holm across the terms of one set.
    """
    import statsmodels.formula.api as smf

    rows = []
    for g in groups:
        d = _long(g, metric)
        ref = g[0].method or g[0].label
        n_faces = d["face"].nunique()
        formula = f"value ~ C(method, Treatment({ref!r}))" + (" + C(face)" if n_faces > 1 else "")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # ConvergenceWarning is reported in the 'converged' column
            fit = smf.mixedlm(formula, d, groups=d["acquisition"]).fit(reml=True)
        z = stats.norm.ppf(0.5 + confidence / 2.0)
        acq_sd = math.sqrt(max(float(fit.cov_re.iloc[0, 0]), 0.0))
        terms = [t for t in fit.params.index if t.startswith("C(method")]
        p = fit.pvalues[terms].to_numpy(np.float64)
        p_holm = holm_adjust(p)
        for t, ph in zip(terms, p_holm):
            level = t.split("[T.", 1)[1].rstrip("]")
            est, se = float(fit.params[t]), float(fit.bse[t])
            rows.append(
                {
                    "runs": " | ".join(r.label for r in g),
                    "term": f"method[{level}] - {ref}",
                    "estimate_mm": est,
                    "se_mm": se,
                    "z": est / se,
                    "p_value": float(fit.pvalues[t]),
                    "p_holm": float(ph),
                    "ci_low_mm": est - z * se,
                    "ci_high_mm": est + z * se,
                    "acquisition_sd_mm": acq_sd,
                    "residual_sd_mm": math.sqrt(float(fit.scale)),
                    "n_obs": int(len(d)),
                    "n_acquisitions": int(d["acquisition"].nunique()),
                    "converged": bool(fit.converged),
                }
            )
    return pd.DataFrame(rows, columns=list(MIXED_COLUMNS))


FRIEDMAN_COLUMNS = ("runs", "face", "k_methods", "n_acquisitions", "friedman_chi2", "friedman_p", "p_holm", "kendall_w")


def friedman_table(groups: Sequence[Sequence[Run]], metric: str, alpha: float) -> pd.DataFrame:
    """Friedman's test per face across the methods of each shared-acquisition set of >= 3 runs (Holm across faces)."""
    out = []
    for g in groups:
        if len(g) < 3:
            continue  # two methods: the paired Wilcoxon test of ``pairwise`` is the rank test
        mats = [r.matrix(metric) for r in g]
        rows = []
        for f in mats[0].columns:
            cols = [m[f] if f in m.columns else None for m in mats]
            if any(c is None for c in cols):
                continue
            x = pd.concat(cols, axis=1).dropna().to_numpy(np.float64)
            if x.shape[0] < 2 or np.ptp(x) == 0:
                continue
            chi2, p = stats.friedmanchisquare(*x.T)
            k, n = x.shape[1], x.shape[0]
            rows.append(
                {
                    "runs": " | ".join(r.label for r in g),
                    "face": str(f),
                    "k_methods": k,
                    "n_acquisitions": n,
                    "friedman_chi2": float(chi2),
                    "friedman_p": float(p),
                    "kendall_w": float(chi2) / (n * (k - 1)),  # Kendall's W from Friedman's chi²
                }
            )
        if rows:
            ph = holm_adjust([r["friedman_p"] for r in rows])
            for r, v in zip(rows, ph):
                r["p_holm"] = float(v)
            out += rows
    t = pd.DataFrame(out, columns=list(FRIEDMAN_COLUMNS))
    t["significant"] = t["p_holm"] < alpha
    return t


def repeated_limits_of_agreement(
    diff_mm: np.ndarray, subject: np.ndarray, confidence: float = 0.95
) -> dict[str, float]:
    """Bland–Altman bias and 95 % limits for differences repeated within subjects.

    Bland & Altman (2007), "true value varies": the one-way random-effects decomposition of the
    differences by subject (here the acquisition) gives ``s²_w = MS_within`` and
    ``s²_b = (MS_between - MS_within) / m_h`` with ``m_h = (n² - Σ m_i²) / ((k - 1) n)``; the
    limits are ``bias ± 1.96 √(s²_b + s²_w)``. The CI of the bias uses the subject means
    (k - 1 degrees of freedom), not the n pooled differences.

    Parameters
    ----------
    diff_mm : ndarray, shape (n,)
        Differences B - A, mm.
    subject : ndarray, shape (n,)
        Subject id of each difference (>= 2 subjects).
    confidence : float
        Level of the CIs.

    Returns
    -------
    dict
        The :data:`metrology.compare.result.BLAND_ALTMAN_COLUMNS` values (``sd_mm`` is the total
        SD, ``loa_method = "repeated_measures"``) plus ``sd_between_mm`` and ``sd_within_mm``.
    """
    d = np.asarray(diff_mm, dtype=np.float64)
    codes, counts = np.unique(np.asarray(subject), return_inverse=True, return_counts=True)[1:]
    k, n = counts.size, d.size
    if k < 2 or n <= k:
        raise ValueError(f"subject: expected >= 2 subjects and more differences than subjects, got {k} and {n}")
    means = np.bincount(codes, weights=d) / counts
    bias = float(d.mean())
    ms_w = float(((d - means[codes]) ** 2).sum() / (n - k))
    ms_b = float((counts * (means - bias) ** 2).sum() / (k - 1))
    m_h = (n * n - float((counts**2).sum())) / ((k - 1) * n)
    s_b2 = max(0.0, (ms_b - ms_w) / m_h)
    sd = math.sqrt(s_b2 + ms_w)
    t = float(stats.t.ppf(0.5 + confidence / 2.0, k - 1))
    se_bias = float(means.std(ddof=1)) / math.sqrt(k)
    z = float(stats.norm.ppf(0.975))
    lo, hi = bias - z * sd, bias + z * sd
    se_loa = sd * math.sqrt(3.0 / k)  # Bland & Altman 1986 with the number of independent subjects
    return {
        "n": n,
        "bias_mm": bias,
        "sd_mm": sd,
        "bias_ci_low_mm": bias - t * se_bias,
        "bias_ci_high_mm": bias + t * se_bias,
        "loa_low_mm": lo,
        "loa_high_mm": hi,
        "loa_low_ci_low_mm": lo - t * se_loa,
        "loa_low_ci_high_mm": lo + t * se_loa,
        "loa_high_ci_low_mm": hi - t * se_loa,
        "loa_high_ci_high_mm": hi + t * se_loa,
        "loa_method": "repeated_measures",
        "sd_between_mm": math.sqrt(s_b2),
        "sd_within_mm": math.sqrt(ms_w),
    }


def reproducibility_refusal(runs: Sequence[Run]) -> str:
    """Why these runs are not ISO 5725 reproducibility conditions ("" when they are).

    Reproducibility needs runs of one method at one distance whose recorded conditions
    (:data:`metrology.compare.runs.CONDITION_COLUMNS` in :attr:`Run.conditions`) differ pairwise and whose acquisitions are
    distinct captures. Methods and distances are fixed effects, not laboratories.
    """
    methods = {r.method for r in runs}
    if len(methods) > 1:
        return (
            f"the runs differ in method ({sorted(methods)}): methods are fixed effects, not "
            "reproducibility conditions; compare them with the paired tests / mixed model"
        )
    dists = {r.distance_mm for r in runs}
    if len(dists) > 1:
        return (
            f"the runs differ in distance ({sorted(d for d in dists if d is not None)} mm): distances are fixed "
            "effects, not reproducibility conditions"
        )
    missing = [r.label for r in runs if not dict(r.conditions)]
    if missing:
        return (
            f"run(s) {missing} record no conditions ({', '.join(CONDITION_COLUMNS)} in the run manifest or "
            "faces table): reproducibility needs a new set-up, calibration, day or operator per run"
        )
    for i, a in enumerate(runs):
        for b in runs[i + 1 :]:
            if dict(a.conditions) == dict(b.conditions):
                return (
                    f"runs {a.label!r} and {b.label!r} have the same recorded conditions "
                    f"({dict(a.conditions)}): they are repeatability, not reproducibility, conditions"
                )
            if a.source == b.source and set(a.acquisitions) == set(b.acquisitions):
                return f"runs {a.label!r} and {b.label!r} are the same captures processed twice"
    return ""
