"""Decisions that take the uncertainty into account.

- :func:`en_number` — ``E_n = error / √(U_meas² + U_ref²)`` (ISO 13528:2015 §9.7):
  ``|E_n| ≤ 1`` is consistent with the reference.
- :func:`is_difference` — "is this difference a difference": two results differ when
  ``|a − b| > k √(u_a² + u_b² − 2 u_ab)`` (for ``compare``: a difference smaller than its
  expanded uncertainty is not called a difference).
- :func:`conformity` — ISO 14253-1:2017 decision rule with guard bands: a deviation conforms
  (``"pass"``) when it lies inside the tolerance zone shrunk by U on each side, does not conform
  (``"fail"``) when it lies outside the zone widened by U, and is ``"undecided"`` in between.
  The suite's one implementation of the rule: the acceptance figures
  (:func:`metrology.compare.acceptance.conformity_zone`, ±MPE) and ``compare``'s uncertainty
  decisions both call it.
- :func:`coverage_check` — the share of results with ``|error| ≤ U`` and whether it is
  compatible with the nominal coverage probability (two-sided binomial test).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .types import UncertaintyError

__all__ = ["CONFORMITY", "conformity", "coverage_check", "en_number", "is_difference"]

CONFORMITY = ("pass", "fail", "undecided")


def _arr(name: str, value, *, nonneg: bool = False) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if nonneg and np.any(a[np.isfinite(a)] < 0):
        raise UncertaintyError(f"{name}: expected values >= 0, got a negative value")
    return a


def en_number(error_mm, U_meas_mm, U_ref_mm=0.0) -> np.ndarray:
    """E_n of ISO 13528 (array broadcast). Zero combined U with a non-zero error gives ±inf.

    Parameters
    ----------
    error_mm : array_like
        Measured minus reference, mm.
    U_meas_mm : array_like
        Expanded uncertainty of the measurement, mm (>= 0).
    U_ref_mm : array_like
        Expanded uncertainty of the reference, mm (>= 0); default 0.
    """
    e = _arr("error_mm", error_mm)
    den = np.hypot(_arr("U_meas_mm", U_meas_mm, nonneg=True), _arr("U_ref_mm", U_ref_mm, nonneg=True))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, e / np.where(den > 0, den, 1.0), np.where(e == 0, 0.0, np.sign(e) * np.inf))


def is_difference(a_mm, b_mm, u_a_mm, u_b_mm, *, k: float = 2.0, u_ab_mm2=0.0) -> pd.DataFrame:
    """Whether ``a − b`` is larger than its expanded uncertainty.

    Parameters
    ----------
    a_mm, b_mm : array_like
        The two results (broadcast).
    u_a_mm, u_b_mm : array_like
        Their standard uncertainties.
    k : float
        Coverage factor (default 2).
    u_ab_mm2 : array_like
        Covariance of a and b (e.g. a shared calibration), mm²; default 0.

    Returns
    -------
    pandas.DataFrame: ``difference_mm, U_difference_mm, ratio`` (|difference| / U) and
    ``significant`` (ratio > 1).
    """
    if not (np.isfinite(k) and k > 0):
        raise UncertaintyError(f"k: expected a coverage factor > 0, got {k!r}")
    d = _arr("a_mm", a_mm) - _arr("b_mm", b_mm)
    var = (
        _arr("u_a_mm", u_a_mm, nonneg=True) ** 2
        + _arr("u_b_mm", u_b_mm, nonneg=True) ** 2
        - 2 * _arr("u_ab_mm2", u_ab_mm2)
    )
    if np.any(var < -1e-12):
        raise UncertaintyError("u_ab_mm2: the covariance makes the variance of the difference negative")
    big_u = k * np.sqrt(np.clip(var, 0.0, None))
    d, big_u = np.broadcast_arrays(d, big_u)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(big_u > 0, np.abs(d) / np.where(big_u > 0, big_u, 1.0), np.where(d == 0, 0.0, np.inf))
    return pd.DataFrame(
        {
            "difference_mm": d.ravel(),
            "U_difference_mm": big_u.ravel(),
            "ratio": ratio.ravel(),
            "significant": (ratio > 1).ravel(),
        }
    )


def conformity(deviation_mm, U_mm, *, upper_mm, lower_mm=None) -> np.ndarray:
    """ISO 14253-1 conformity decision for deviations with expanded uncertainty U.

    Parameters
    ----------
    deviation_mm : array_like
        Measured deviations (e.g. errors of the face heights), mm.
    U_mm : array_like
        Their expanded uncertainties (measurement and reference combined), mm.
    upper_mm : float
        Upper specification limit (e.g. the MPE).
    lower_mm : float, optional
        Lower limit; default ``-upper_mm`` (a symmetric MPE).

    Returns
    -------
    ndarray of str, each ``"pass"``, ``"fail"`` or ``"undecided"``. NaN deviations give
    ``"undecided"``. A U larger than half the zone leaves no conformance zone: nothing can pass.
    """
    hi = float(upper_mm)
    lo = -hi if lower_mm is None else float(lower_mm)
    if not (np.isfinite(hi) and np.isfinite(lo) and lo < hi):
        raise UncertaintyError(f"upper_mm, lower_mm: expected finite limits with lower < upper, got {lo!r}, {hi!r}")
    e = _arr("deviation_mm", deviation_mm)
    big_u = _arr("U_mm", U_mm, nonneg=True)
    e, big_u = np.broadcast_arrays(e, big_u)
    inside = (e >= lo + big_u) & (e <= hi - big_u)
    outside = (e < lo - big_u) | (e > hi + big_u)
    return np.where(inside, "pass", np.where(outside, "fail", "undecided")).astype(object)


def coverage_check(error_mm, U_mm, *, probability: float = 0.9545, alpha: float = 0.01) -> dict:
    """Share of ``|error| ≤ U`` and its binomial compatibility with ``probability``.

    ``probability`` defaults to P(|Z| ≤ 2) = 0.9545 (U with k = 2 and a normal error).
    Returns ``{"n", "covered", "coverage", "low", "high", "p_value", "consistent"}`` where
    ``[low, high]`` is the central (1 − alpha) binomial range of the share under the nominal
    probability and ``p_value`` the exact two-sided binomial test.

    Parameters
    ----------
    error_mm : array_like
        Errors, mm.
    U_mm : array_like
        Expanded uncertainties (broadcast to the errors), mm.
    probability : float
        Nominal coverage probability (default 0.9545).
    alpha : float
        Two-sided level of the binomial range (default 0.01).
    """
    from scipy import stats

    e = _arr("error_mm", error_mm).ravel()
    big_u = np.broadcast_to(_arr("U_mm", U_mm, nonneg=True), e.shape).ravel()
    ok = np.isfinite(e) & np.isfinite(big_u)
    n = int(ok.sum())
    if n < 1:
        raise UncertaintyError("error_mm, U_mm: expected at least one finite pair, got none")
    if not 0 < probability < 1 or not 0 < alpha < 1:
        raise UncertaintyError(f"probability, alpha: expected values in (0, 1), got {probability!r}, {alpha!r}")
    covered = int(np.count_nonzero(np.abs(e[ok]) <= big_u[ok]))
    low = float(stats.binom.ppf(alpha / 2, n, probability)) / n
    high = float(stats.binom.isf(alpha / 2, n, probability)) / n
    p = float(stats.binomtest(covered, n, probability).pvalue)
    share = covered / n
    return {
        "n": n,
        "covered": covered,
        "coverage": share,
        "low": low,
        "high": high,
        "p_value": p,
        "consistent": bool(low <= share <= high),
    }
