"""Spatial correlation of depth noise: covariance models, empirical variogram, n_eff, test fields.

A face's points do not carry independent noise: a plenoptic camera's depth errors are
correlated over a micro-lens footprint and more. With the covariance ``C(d) = σ_n² [d = 0] +
σ_c² ρ(d / ℓ)`` (a nugget σ_n² of independent noise plus a correlated part), the mean of n
points at positions ``x_i`` has the variance

    Var(mean) = (1 / n²) Σ_ij C(|x_i − x_j|) = σ² / n_eff,   σ² = σ_n² + σ_c²,

so ``n_eff = n σ² / (σ² + (n − 1) σ_c² E_{i≠j}[ρ])`` — n for white noise, 1 for a rigid
offset. Correlation models (``ρ``, dispatched by name):

- ``"gaussian"``: ``exp(−d² / (2 ℓ²))``;
- ``"exponential"``: ``exp(−d / ℓ)``.

The empirical (Matheron) semivariogram ``γ(d) = ½ E[(r_i − r_j)²]`` of residuals is estimated
from pairs of a subsample (``max_points`` per group; every point paired with its ``k_neighbours``
nearest neighbours, which resolve the short lags, plus ``n_random_pairs`` random pairs for the
long ones — pairs chosen by position only, so no lag bin is biased) and fitted by weighted least
squares (weights = √pairs per bin) with ``γ(d) = σ_n² + σ_c² (1 − ρ(d / ℓ))``.

:func:`gaussian_random_field` draws stationary fields with a given covariance on a grid by
circulant embedding (FFT on a grid padded to twice the size), for validation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from _plenometry import as_generator

from .grouping import grouped_subsample, label_index
from .types import UncertaintyError

__all__ = [
    "CORRELATION_MODELS",
    "CorrelationModel",
    "effective_number",
    "effective_numbers",
    "empirical_variogram",
    "fit_variogram",
    "gaussian_random_field",
]


def _rho_gaussian(d: np.ndarray, length: float) -> np.ndarray:
    return np.exp(-0.5 * (d / length) ** 2)


def _rho_exponential(d: np.ndarray, length: float) -> np.ndarray:
    return np.exp(-d / length)


CORRELATION_MODELS = {"gaussian": _rho_gaussian, "exponential": _rho_exponential}
#: Lag beyond which ρ < 3e-4 (exp(-8) / exp(-8.1)), in units of ℓ: pairs further apart are skipped.
_CUTOFF = {"gaussian": 4.0, "exponential": 8.1}


@dataclass(frozen=True)
class CorrelationModel:
    """A fitted (or stated) noise covariance ``σ_n² [d = 0] + σ_c² ρ(d / ℓ)``.

    Attributes
    ----------
    model : str
        Key of :data:`CORRELATION_MODELS`.
    length_mm : float
        Correlation length ℓ, mm.
    nugget_mm2, partial_sill_mm2 : float
        σ_n² and σ_c², mm² (of normalised residuals they are fractions of the variance).
    n_pairs : int
        Pairs behind the fit (0 for a stated model).
    """

    model: str
    length_mm: float
    nugget_mm2: float
    partial_sill_mm2: float
    n_pairs: int = 0

    @property
    def sill_mm2(self) -> float:
        return self.nugget_mm2 + self.partial_sill_mm2

    @property
    def correlated_fraction(self) -> float:
        """σ_c² / σ² (0 for white noise)."""
        return self.partial_sill_mm2 / self.sill_mm2 if self.sill_mm2 > 0 else 0.0

    def correlation(self, d_mm) -> np.ndarray:
        """Correlation of two points ``d_mm`` apart (1 at d = 0)."""
        d = np.asarray(d_mm, dtype=np.float64)
        rho = self.correlated_fraction * CORRELATION_MODELS[self.model](d, self.length_mm)
        return np.where(d == 0, 1.0, rho)


def _check_xy(xy, name: str = "xy") -> np.ndarray:
    a = np.asarray(xy, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2 or not np.isfinite(a).all():
        raise UncertaintyError(f"{name}: expected finite positions of shape (n, 2), mm, got shape {a.shape}")
    return a


def empirical_variogram(
    xy_mm,
    residuals_mm,
    groups=None,
    *,
    max_points: int = 1500,
    k_neighbours: int = 8,
    n_random_pairs: int = 20_000,
    n_bins: int = 24,
    max_groups: int | None = None,
    rng=0,
) -> pd.DataFrame:
    """Empirical semivariogram of residuals, pairs taken within each group only.

    Parameters
    ----------
    xy_mm : array_like (n, 2)
        In-plane positions, mm.
    residuals_mm : array_like (n,)
        Residuals (e.g. about each face's plane), mm.
    groups : array_like of int (n,), optional
        Group (face) per point; pairs never cross groups. Default: one group.
    max_points : int
        Subsample per group (default 1 500).
    k_neighbours, n_random_pairs : int
        Pair design per group (module docstring; defaults 8 and 20 000).
    n_bins : int
        Logarithmic lag bins between the 2nd percentile of the pair distances and half the
        largest group extent.
    max_groups : int, optional
        Use at most this many groups (drawn at random among those with >= 4 points): one
        pooled model needs the pairs of a dozen faces, not of every face of a large board.
    rng : Generator or int

    Returns
    -------
    pandas.DataFrame
        ``lag_mm`` (mean pair distance of the bin), ``gamma_mm2``, ``n_pairs``; bins without
        pairs are dropped.
    """
    xy = _check_xy(xy_mm, "xy_mm")
    r = np.asarray(residuals_mm, dtype=np.float64).ravel()
    if r.shape != (xy.shape[0],) or not np.isfinite(r).all():
        raise UncertaintyError(f"residuals_mm: expected {xy.shape[0]} finite values, got shape {r.shape}")
    g = np.zeros(r.size, dtype=np.int64) if groups is None else np.asarray(groups).ravel()
    if g.shape != r.shape:
        raise UncertaintyError(f"groups: expected shape {r.shape}, got {g.shape}")
    if int(k_neighbours) < 1 or int(n_random_pairs) < 0:
        raise UncertaintyError(
            f"k_neighbours, n_random_pairs: expected >= 1 and >= 0, got {k_neighbours!r}, {n_random_pairs!r}"
        )
    gen = as_generator(rng, error=UncertaintyError)
    if np.issubdtype(g.dtype, np.integer):  # labels: a shift (np.unique hashes, slowly)
        index = label_index(np.ascontiguousarray(g - g.min(initial=0)))
    else:
        index = label_index(np.unique(g, return_inverse=True)[1].ravel())
    sizes = np.diff(index.offsets)
    use = np.flatnonzero(sizes >= 4)
    if max_groups is not None and use.size > int(max_groups):
        use = np.sort(gen.choice(use, size=int(max_groups), replace=False))
    if use.size == 0:
        raise UncertaintyError("xy_mm: no group has >= 4 points; no variogram can be estimated")
    from numba import get_num_threads

    from ._pair_kernels import lag_bins, pair_lags, positive_order_statistics

    idx, g_of = grouped_subsample(index, use, int(max_points), gen)
    starts = np.concatenate([[0], np.cumsum(np.bincount(g_of, minlength=index.offsets.size - 1)[use])])
    q = np.take(xy, idx, axis=0)
    # the largest group extent from one min/max reduction per axis (np.ptp per group cost 5 ms)
    extent = float(np.max(np.maximum.reduceat(q, starts[:-1], axis=0) - np.minimum.reduceat(q, starts[:-1], axis=0)))
    seed = int(gen.integers(0, 2**63))
    d, sq = pair_lags(q, r[idx], starts.astype(np.int64), int(k_neighbours), int(n_random_pairs), seed)
    # the 2nd percentile of the positive distances (np.percentile's linear rule, exact order statistics)
    n_pos = int(np.count_nonzero(d > 0))
    if n_pos == 0:
        raise UncertaintyError("xy_mm: every pair of points coincides; no variogram can be estimated")
    rank = 0.02 * (n_pos - 1)
    k0 = int(np.floor(rank))
    v0, v1 = positive_order_statistics(d, k0, min(k0 + 1, n_pos - 1))
    lo = max(float(v0 + (rank - k0) * (v1 - v0)), 1e-9)
    hi = max(0.5 * extent, 1.01 * lo)
    edges = np.geomspace(lo, hi, int(n_bins) + 1)
    n, lag, gam = lag_bins(d, sq, edges, get_num_threads())
    has = n > 0
    return pd.DataFrame({"lag_mm": lag[has] / n[has], "gamma_mm2": gam[has] / n[has], "n_pairs": n[has]})


def fit_variogram(
    variogram: pd.DataFrame, model: str = "gaussian", *, n_grid: int = 40, xatol: float = 1e-4
) -> CorrelationModel:
    """Weighted least-squares fit of ``γ(d) = σ_n² + σ_c² (1 − ρ(d / ℓ))`` to an empirical variogram.

    Variable projection: for a given ℓ the model is linear in (σ_n², σ_c²), solved by
    non-negative least squares (weights √n_pairs); ℓ is searched on ``n_grid`` log-spaced values
    in [smallest lag / 10, 10 × largest lag] and refined by bounded Brent minimisation around the
    best (tolerance ``xatol`` in log ℓ). A result with ℓ at a bound is still returned (the
    correlated part is then white at the resolved lags, or a trend longer than the faces); the
    caller sees it in ``length_mm``.

    Parameters
    ----------
    variogram : pandas.DataFrame
        ``lag_mm, gamma_mm2, n_pairs`` (:func:`empirical_variogram`).
    model : str
        Key of :data:`CORRELATION_MODELS` (default ``gaussian``).
    n_grid : int
        Log-spaced ℓ values of the first search (default 40).
    xatol : float
        Tolerance of the Brent refinement in log ℓ (default 1e-4).
    """
    from scipy.optimize import minimize_scalar, nnls

    if model not in CORRELATION_MODELS:
        raise UncertaintyError(f"model: expected one of {sorted(CORRELATION_MODELS)}, got {model!r}")
    need = {"lag_mm", "gamma_mm2", "n_pairs"}
    if not need <= set(variogram.columns) or len(variogram) < 3:
        raise UncertaintyError(f"variogram: expected >= 3 rows with columns {sorted(need)}, got {len(variogram)} rows")
    d = variogram["lag_mm"].to_numpy(dtype=np.float64)
    y = variogram["gamma_mm2"].to_numpy(dtype=np.float64)
    w = np.sqrt(variogram["n_pairs"].to_numpy(dtype=np.float64))
    if not np.any(y > 0):
        raise UncertaintyError("variogram: the residuals have zero variance; no correlation can be fitted")
    rho = CORRELATION_MODELS[model]

    def solve(log_l: float) -> tuple[float, np.ndarray]:
        a = np.column_stack([np.ones_like(d), 1.0 - rho(d, np.exp(log_l))]) * w[:, None]
        coef, rnorm = nnls(a, y * w)
        return rnorm**2, coef

    lo, hi = np.log(d.min() / 10), np.log(d.max() * 10)
    grid = np.linspace(lo, hi, int(n_grid))
    costs = np.array([solve(g)[0] for g in grid])
    i = int(np.argmin(costs))
    a_, b_ = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    best = minimize_scalar(lambda q: solve(q)[0], bounds=(a_, b_), method="bounded", options={"xatol": xatol})
    log_l = float(best.x) if best.fun <= costs[i] else float(grid[i])
    _, (nug, ps) = solve(log_l)
    return CorrelationModel(model, float(np.exp(log_l)), float(nug), float(ps), int(variogram["n_pairs"].sum()))


def effective_number(
    xy_mm,
    correlation: CorrelationModel,
    *,
    max_pair_evaluations: int = 100_000,
    max_grid: int = 1024,
    max_cells_per_point: float = 4.0,
    n_anchors: int = 2000,
    n_total: int | None = None,
    rng=0,
) -> float:
    """Effective number of independent points of a set of positions under a correlation model.

    ``n_eff = n / (1 + (n − 1) E_{i≠j}[ρ_ij])`` with ρ the correlation of :class:`CorrelationModel`
    (its nugget included). ``Σ_{i≠j} ρ_ij`` is evaluated

    - exactly over all pairs when ``n² ≤ max_pair_evaluations`` (default 1e5);
    - else on a count grid of cell ``ℓ / 4`` convolved with ρ truncated at its cutoff (two
      banded matrix products for the separable Gaussian on a face-sized grid, FFT otherwise)
      (ρ < 3e-4 beyond 4 ℓ / 8.1 ℓ): points move by at most ``ℓ / 8`` per axis, which changes
      ρ by under 1 %; used while the grid has at most ``max_grid`` cells per axis and at
      most ``max_cells_per_point`` cells per point (default 4: a sparser grid costs more than
      the pairs it sums);
    - else (ℓ small against the extent: a sparse grid) over ``n_anchors`` random anchors (all
      points when there are no more), each with every point within the cutoff.

    With ``n_total`` the positions are a random subsample of ``n_total`` points: ``E[ρ]`` over
    the subsample's pairs estimates it over all pairs (without bias), and ``n_eff`` is that of
    the ``n_total`` points. Returns a float in [1, n] (n = ``n_total`` if given).

    Parameters
    ----------
    xy_mm : array_like (n, 2)
        Point positions, mm.
    correlation : CorrelationModel
    max_pair_evaluations : int
        Exact double sum up to this many pairs (default 1e5).
    max_grid : int
        Largest count grid per axis (default 1024).
    max_cells_per_point : float
        Densest use of the grid path (default 4 cells per point).
    n_anchors : int
        Anchors of the cutoff path (default 2000).
    n_total : int, optional
        Points the positions are a random subsample of.
    rng : Generator or int
    """
    xy = _check_xy(xy_mm, "xy_mm")
    n = xy.shape[0]
    if n == 0:
        raise UncertaintyError("xy_mm: expected at least one point, got none")
    big_n = n if n_total is None else int(n_total)
    if big_n < n:
        raise UncertaintyError(f"n_total: expected at least the {n} positions given, got {n_total!r}")
    frac = correlation.correlated_fraction
    if big_n == 1 or frac == 0.0:
        return float(big_n)
    if n == 1:
        raise UncertaintyError("xy_mm: a subsample needs at least 2 positions to estimate the correlation")
    rho = CORRELATION_MODELS[correlation.model]
    ell = correlation.length_mm
    cutoff = _CUTOFF[correlation.model] * ell
    cell = ell / 4.0
    extent = np.ptp(xy, axis=0)
    if n * n <= int(max_pair_evaluations):
        s = 0.0
        for a in range(0, n, 512):
            d = np.hypot(*(xy[a : a + 512, None, :] - xy[None, :, :]).transpose(2, 0, 1))
            s += float(rho(d, ell).sum())
        off_diagonal = s - n  # ρ(0) = 1 on the diagonal
    elif np.all(extent / cell + 1 <= int(max_grid)) and np.prod(extent / cell + 1) <= max_cells_per_point * n:
        off_diagonal = _grid_pair_sum(xy, rho, ell, cell, cutoff) - n
    else:
        from ._pair_kernels import anchor_rho_sum

        gen = as_generator(rng, error=UncertaintyError)
        m = min(int(n_anchors), n)
        anchors = np.ascontiguousarray(xy[gen.choice(n, size=m, replace=False)])
        pair_sum = anchor_rho_sum(anchors, np.ascontiguousarray(xy), cutoff, ell, correlation.model == "exponential")
        off_diagonal = pair_sum * n / m
    mean_rho = max(off_diagonal, 0.0) / (n * (n - 1))
    n_eff = big_n / (1.0 + (big_n - 1) * frac * mean_rho)
    return float(min(max(n_eff, 1.0), big_n))


def effective_numbers(xy_mm, groups, n_groups: int, correlation: CorrelationModel, *, n_totals, rng=0) -> np.ndarray:
    """:func:`effective_number` of every group 0 … ``n_groups`` − 1 at once (NaN for a group without points).

    Faces of one board share the correlation model and have similar extents, so the Gaussian
    count-grid sums of all groups that take that path are one stacked pair of banded matrix
    products; every other group goes through :func:`effective_number` (same result).

    Parameters
    ----------
    xy_mm : array_like (n, 2)
        Point positions, mm.
    groups : array_like of int (n,)
        Group per point (negative: ignored).
    n_groups : int
    correlation : CorrelationModel
    n_totals : array_like of int (n_groups,)
        Points each group's positions are a random subsample of (:func:`effective_number`'s
        ``n_total``).
    rng : Generator or int
    """
    xy = _check_xy(xy_mm, "xy_mm")
    g = np.asarray(groups).ravel()
    ng = int(n_groups)
    totals = np.asarray(n_totals, dtype=np.int64).ravel()
    if g.shape != (xy.shape[0],) or totals.shape != (ng,):
        raise UncertaintyError(
            f"groups, n_totals: expected shapes ({xy.shape[0]},), ({ng},), got {g.shape}, {totals.shape}"
        )
    gen = as_generator(rng, error=UncertaintyError)
    out = np.full(ng, np.nan)
    sel = (g >= 0) & (g < ng)
    index = label_index(np.where(sel, g, -1).astype(np.int64))  # a counting sort: the groups' members, ascending
    lo_group = 1 if index.low < 0 else 0  # group 0 of the index holds the unselected points, if any
    bounds = index.offsets[lo_group:] - index.offsets[lo_group]
    bounds = np.concatenate([bounds, np.full(ng + 1 - bounds.size, bounds[-1])]) if bounds.size < ng + 1 else bounds
    order = index.order[index.offsets[lo_group] :]
    frac, ell = correlation.correlated_fraction, correlation.length_mm
    batch = []
    if correlation.model == "gaussian" and frac > 0:
        cell = ell / 4.0
        sizes = np.diff(bounds)
        # every group's extent from one min/max reduction (np.ptp per group cost a third of this function)
        q = np.take(xy, order, axis=0)
        nonempty = np.flatnonzero(sizes > 0)
        shape = np.zeros((ng, 2))
        if nonempty.size:
            first = bounds[nonempty]
            shape[nonempty] = np.maximum.reduceat(q, first, axis=0) - np.minimum.reduceat(q, first, axis=0)
        shape = shape / cell + 1
        for f in range(ng):
            n = int(sizes[f])
            if n < 2 or n * n <= 100_000 or totals[f] < n:  # the exact path, or an error: effective_number's
                continue
            if shape[f].max() <= 400 and np.prod(shape[f]) <= 4 * n:
                batch.append(f)
    if batch:
        cell = ell / 4.0
        parts = [order[bounds[f] : bounds[f + 1]] for f in batch]
        which = np.repeat(np.arange(len(batch)), [p.size for p in parts])
        pts = np.take(xy, np.concatenate(parts), axis=0)
        first = np.concatenate([[0], np.cumsum([p.size for p in parts[:-1]], dtype=np.int64)]).astype(np.int64)
        lo = np.minimum.reduceat(pts, first, axis=0)
        ij = np.floor((pts - lo[which]) / cell).astype(np.int64)
        nx, ny = (int(v) for v in ij.max(axis=0) + 1)
        cnt = np.bincount((which * ny + ij[:, 1]) * nx + ij[:, 0], minlength=len(batch) * ny * nx)
        cnt = cnt.reshape(len(batch), ny, nx).astype(np.float64)
        r = int(np.ceil(_CUTOFF["gaussian"] * ell / cell))

        def band(m: int) -> np.ndarray:  # the truncated separable kernel, as in _grid_pair_sum
            lag = np.abs(np.arange(m)[:, None] - np.arange(m)[None, :])
            return np.where(lag <= r, _rho_gaussian(lag * cell, ell), 0.0)

        sums = np.sum(cnt * (band(ny) @ cnt @ band(nx)), axis=(1, 2))
        n = np.array([p.size for p in parts], dtype=np.float64)
        big_n = totals[batch].astype(np.float64)
        mean_rho = np.maximum(sums - n, 0.0) / (n * (n - 1))
        out[batch] = np.clip(big_n / (1.0 + (big_n - 1) * frac * mean_rho), 1.0, big_n)
    for f in range(ng):
        idx = order[bounds[f] : bounds[f + 1]]
        if idx.size and not np.isfinite(out[f]):
            out[f] = effective_number(xy[idx], correlation, n_total=int(totals[f]), rng=gen)
    return out


def _grid_pair_sum(xy: np.ndarray, rho, ell: float, cell: float, cutoff: float) -> float:
    """Σ_ij ρ(d_ij) (diagonal included) from a count grid convolved with ρ (truncated at ``cutoff``)."""
    lo = xy.min(axis=0)
    ij = np.floor((xy - lo) / cell).astype(np.int64)
    nx, ny = (int(v) for v in ij.max(axis=0) + 1)
    counts = np.bincount(ij[:, 1] * nx + ij[:, 0], minlength=nx * ny).reshape(ny, nx).astype(np.float64)
    r = int(np.ceil(cutoff / cell))
    if rho is _rho_gaussian and max(nx, ny) <= 400:  # small grids (a face); FFT wins on large ones
        # exp(-(dx² + dy²) / 2ℓ²) = exp(-dx²/2ℓ²) exp(-dy²/2ℓ²): the 2-D convolution is two 1-D
        # ones, here as banded (Toeplitz) matrices — Σ counts ⊙ (T_y counts T_x)
        def band(n: int) -> np.ndarray:
            lag = np.abs(np.arange(n)[:, None] - np.arange(n)[None, :])
            return np.where(lag <= r, rho(lag * cell, ell), 0.0)

        return float(np.sum(counts * (band(ny) @ counts @ band(nx))))
    from scipy.signal import fftconvolve

    r = min(r, max(nx, ny))
    k = np.arange(-r, r + 1) * cell
    kernel = rho(np.hypot(k[:, None], k[None, :]), ell)
    conv = fftconvolve(counts, kernel, mode="same")
    return float(np.sum(counts * conv))


def gaussian_random_field(shape, spacing_mm: float, correlation: CorrelationModel, *, rng=0) -> np.ndarray:
    """A stationary Gaussian field on a grid with the given covariance (circulant embedding).

    Parameters
    ----------
    shape : (ny, nx)
        Grid size.
    spacing_mm : float
        Grid spacing, mm.
    correlation : CorrelationModel
        Covariance: ``partial_sill_mm2`` with ρ of ``model`` and ``length_mm``, plus white
        noise of variance ``nugget_mm2``.
    rng : Generator or int

    Returns
    -------
    ndarray (ny, nx), mm
    """
    ny, nx = (int(v) for v in shape)
    if ny < 1 or nx < 1 or not spacing_mm > 0:
        raise UncertaintyError(
            f"shape, spacing_mm: expected a positive grid and spacing, got {shape!r}, {spacing_mm!r}"
        )
    gen = as_generator(rng, error=UncertaintyError)
    my, mx = 2 * ny, 2 * nx  # embedding torus: lags up to the grid size are unwrapped
    ky = np.minimum(np.arange(my), my - np.arange(my)) * spacing_mm
    kx = np.minimum(np.arange(mx), mx - np.arange(mx)) * spacing_mm
    d = np.hypot(ky[:, None], kx[None, :])
    c = correlation.partial_sill_mm2 * CORRELATION_MODELS[correlation.model](d, correlation.length_mm)
    lam = np.fft.fft2(c).real
    if lam.min() < -1e-6 * lam.max():
        raise UncertaintyError(
            "correlation: the covariance is not embeddable on this grid (length too long); enlarge the grid"
        )
    lam = np.clip(lam, 0.0, None)
    z = gen.standard_normal((my, mx)) + 1j * gen.standard_normal((my, mx))
    field = np.fft.fft2(np.sqrt(lam / (my * mx)) * z).real[:ny, :nx]
    if correlation.nugget_mm2 > 0:
        field = field + np.sqrt(correlation.nugget_mm2) * gen.standard_normal((ny, nx))
    return field
