"""Two-group tests on per-acquisition values: Holm, bootstrap CIs, Welch/Mann–Whitney, paired t/Wilcoxon.

The unit of replication is the acquisition (see :mod:`metrology.compare`). :data:`DESIGNS` maps a
design name to the function that tests a batch of faces under it; :func:`bland_altman` gives the
agreement figures of paired differences; :func:`run_samples` and :func:`sample_reason` turn a run
into per-face samples and say why a sample cannot be tested.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
from scipy import stats

from .runs import Run

__all__ = [
    "DESIGNS",
    "bland_altman",
    "bootstrap_ci",
    "holm_adjust",
    "independent_tests",
    "paired_tests",
    "run_samples",
    "sample_reason",
]


def holm_adjust(p_values: Sequence[float] | np.ndarray) -> np.ndarray:
    """Holm–Bonferroni step-down adjusted p-values (controls the family-wise error rate).

    The values of ``statsmodels.stats.multitest.multipletests(p, method="holm")[1]`` (Holm 1979;
    tests/metrology/test_repeated.py checks the equality on random p-values), computed here with
    the same arithmetic, ``p_adj(i) = max_{j <= i} min(1, (m - j + 1) p_(j))`` over ascending
    p-values, because statsmodels' Holm branch (0.15) ends every call with ``gc.collect()``, a full
    collection of the process heap. Measured (``benchmarks/bench_holm.py`` on the full demo's faces
    table, 30 acquisitions × 5 methods × 2 distances: 186 Holm families in one ``compare_runs``):
    6.2 s with this formula, 44.3 s with ``multipletests`` (× 7.1), one collection 0.17 s on this
    shared machine — the comparison would spend six sevenths of its time collecting garbage.

    Parameters
    ----------
    p_values : array_like, shape (m,)
        p-values in [0, 1].

    Returns
    -------
    ndarray, shape (m,)
        Adjusted p-values in input order.
    """
    p = np.asarray(p_values, dtype=np.float64).ravel()
    bad = ~np.isfinite(p) | (p < 0) | (p > 1)
    if bad.any():
        raise ValueError(f"p_values: expected finite values in [0, 1], got {p[bad][:3].tolist()}")
    m = p.size
    order = np.argsort(p, kind="stable")
    out = np.empty(m)
    out[order] = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    return out


def bootstrap_ci(
    data: tuple[np.ndarray, ...], statistic, *, n_resamples: int, confidence: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, str]:
    """Batched bootstrap CI along the last axis: BCa, percentile where BCa is undefined."""
    kw = dict(n_resamples=n_resamples, vectorized=True, axis=-1, confidence_level=confidence, rng=rng)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # DegenerateDataWarning: handled by the fallback below
        ci = stats.bootstrap(data, statistic, method="BCa", **kw).confidence_interval
        lo, hi = np.atleast_1d(ci.low).astype(float), np.atleast_1d(ci.high).astype(float)
        bad = ~(np.isfinite(lo) & np.isfinite(hi))
        if not bad.any():
            return lo, hi, "BCa"
        ci = stats.bootstrap(data, statistic, method="percentile", **kw).confidence_interval
        return (np.where(bad, np.atleast_1d(ci.low), lo), np.where(bad, np.atleast_1d(ci.high), hi), "BCa/percentile")


def _diff_of_means(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(b, axis=axis) - np.mean(a, axis=axis)


def _mean(d: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(d, axis=axis)


def _batches(items: list[str], a: dict[str, np.ndarray], b: dict[str, np.ndarray]):
    """Group items by (n_a, n_b) so that scipy tests many faces in one vectorised call."""
    by_n: dict[tuple[int, int], list[str]] = {}
    for k in items:
        by_n.setdefault((a[k].size, b[k].size), []).append(k)
    for ks in by_n.values():
        yield ks, np.stack([a[k] for k in ks]), np.stack([b[k] for k in ks])


def independent_tests(items, a, b, *, n_resamples, confidence, rng) -> list[dict]:
    """Welch t, Mann–Whitney U, bootstrap CI of mean(B) - mean(A), Cohen's d, Hedges' g, r_rb."""
    rows = []
    for ks, A, B in _batches(items, a, b):
        na, nb = A.shape[1], B.shape[1]
        welch = stats.ttest_ind(B, A, axis=1, equal_var=False)
        tci = welch.confidence_interval(confidence)
        mwu = stats.mannwhitneyu(B, A, axis=1, alternative="two-sided")
        lo, hi, how = bootstrap_ci((A, B), _diff_of_means, n_resamples=n_resamples, confidence=confidence, rng=rng)
        va, vb = A.var(axis=1, ddof=1), B.var(axis=1, ddof=1)
        diff = B.mean(axis=1) - A.mean(axis=1)
        d = diff / np.sqrt(((na - 1) * va + (nb - 1) * vb) / (na + nb - 2))  # Cohen's d, pooled SD
        j = 1.0 - 3.0 / (4.0 * (na + nb) - 9.0)  # Hedges' small-sample correction
        for i, k in enumerate(ks):
            rows.append(
                {
                    "item": k,
                    "design": "independent",
                    "n_a": na,
                    "n_b": nb,
                    "mean_a_mm": A[i].mean(),
                    "mean_b_mm": B[i].mean(),
                    "sd_a_mm": math.sqrt(va[i]),
                    "sd_b_mm": math.sqrt(vb[i]),
                    "diff_mm": diff[i],
                    "ci_low_mm": lo[i],
                    "ci_high_mm": hi[i],
                    "se_mm": math.sqrt(va[i] / na + vb[i] / nb),
                    "t_ci_low_mm": tci.low[i],
                    "t_ci_high_mm": tci.high[i],
                    "ci_method": how,
                    "test": "welch_t",
                    "statistic": welch.statistic[i],
                    "df": welch.df[i],
                    "p_value": welch.pvalue[i],
                    "rank_test": "mann_whitney_u",
                    "rank_statistic": mwu.statistic[i],
                    "rank_p_value": mwu.pvalue[i],
                    "cohen_d": d[i],
                    "hedges_g": d[i] * j,
                    "rank_biserial": 2.0 * mwu.statistic[i] / (na * nb) - 1.0,  # > 0 when B tends larger
                }
            )
    return rows


def paired_tests(items, a, b, *, n_resamples, confidence, rng) -> list[dict]:
    """Paired t, Wilcoxon signed-rank, bootstrap CI of mean(B - A), d_z, g_z, matched r_rb."""
    rows = []
    for ks, A, B in _batches(items, a, b):
        n = A.shape[1]
        D = B - A
        tt = stats.ttest_rel(B, A, axis=1)
        tci = tt.confidence_interval(confidence)
        wx = stats.wilcoxon(D, axis=1, zero_method="wilcox")
        lo, hi, how = bootstrap_ci((D,), _mean, n_resamples=n_resamples, confidence=confidence, rng=rng)
        dz = D.mean(axis=1) / D.std(axis=1, ddof=1)
        j = 1.0 - 3.0 / (4.0 * (n - 1) - 1.0)  # Hedges' correction with n - 1 degrees of freedom
        for i, k in enumerate(ks):
            di = D[i][D[i] != 0]
            r = stats.rankdata(np.abs(di))
            t_plus, t_minus = r[di > 0].sum(), r[di < 0].sum()
            rows.append(
                {
                    "item": k,
                    "design": "paired",
                    "n_a": n,
                    "n_b": n,
                    "mean_a_mm": A[i].mean(),
                    "mean_b_mm": B[i].mean(),
                    "sd_a_mm": A[i].std(ddof=1),
                    "sd_b_mm": B[i].std(ddof=1),
                    "diff_mm": D[i].mean(),
                    "ci_low_mm": lo[i],
                    "ci_high_mm": hi[i],
                    "ci_method": how,
                    "se_mm": D[i].std(ddof=1) / math.sqrt(n),
                    "t_ci_low_mm": tci.low[i],
                    "t_ci_high_mm": tci.high[i],
                    "test": "paired_t",
                    "statistic": tt.statistic[i],
                    "df": float(n - 1),
                    "p_value": tt.pvalue[i],
                    "rank_test": "wilcoxon",
                    "rank_statistic": wx.statistic[i],
                    "rank_p_value": wx.pvalue[i],
                    "cohen_d": dz[i],
                    "hedges_g": dz[i] * j,
                    "rank_biserial": (t_plus - t_minus) / (t_plus + t_minus),  # matched-pairs (King & Minium)
                }
            )
    return rows


def bland_altman(d: np.ndarray, confidence: float) -> dict[str, float]:
    """Bias, SD and 95 % limits of agreement with CIs (Bland & Altman 1986; SE(LoA) ≈ s·√(3/n))."""
    n = d.size
    bias, sd = float(d.mean()), float(d.std(ddof=1))
    t = float(stats.t.ppf(0.5 + confidence / 2.0, n - 1))
    z = float(stats.norm.ppf(0.975))  # the limits cover 95 % of individual differences
    lo, hi, se = bias - z * sd, bias + z * sd, sd * math.sqrt(3.0 / n)
    return {
        "n": n,
        "bias_mm": bias,
        "sd_mm": sd,
        "bias_ci_low_mm": bias - t * sd / math.sqrt(n),
        "bias_ci_high_mm": bias + t * sd / math.sqrt(n),
        "loa_low_mm": lo,
        "loa_high_mm": hi,
        "loa_low_ci_low_mm": lo - t * se,
        "loa_low_ci_high_mm": lo + t * se,
        "loa_high_ci_low_mm": hi - t * se,
        "loa_high_ci_high_mm": hi + t * se,
        "loa_method": "independent",
    }


def run_samples(run: Run, column: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per face: (acquisition ids, finite values) of ``column``, as numpy arrays."""
    m = run.matrix(column)
    arr, acq = m.to_numpy(np.float64), m.index.to_numpy().astype(str)
    out = {}
    for j, f in enumerate(m.columns):
        ok = np.isfinite(arr[:, j])
        if ok.any():
            out[str(f)] = (acq[ok], arr[ok, j])
    return out


def sample_reason(samples: Sequence[tuple[str, np.ndarray | None]], min_n: int = 2) -> str:
    """Why these per-run samples cannot be tested ("" if they can)."""
    for label, v in samples:
        if v is None or v.size == 0:
            return f"no usable data in run {label!r}"
        if v.size < min_n:
            return f"only {v.size} acquisition in run {label!r}: no spread to test against"
    if all(np.ptp(v) == 0 for _, v in samples):
        return "values are constant within every run (zero variance): the tests are undefined"
    return ""


#: Design name -> the tests run under it (one dict of :data:`TEST_COLUMNS` values per face).
DESIGNS = {"independent": independent_tests, "paired": paired_tests}
