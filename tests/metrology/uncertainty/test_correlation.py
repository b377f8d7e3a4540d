"""Spatial correlation: n_eff against closed forms, fields with a known covariance, the fit."""

import numpy as np
import pytest
from scipy import special, stats

from metrology.uncertainty import (
    CorrelationModel,
    UncertaintyError,
    effective_number,
    empirical_variogram,
    face_noise,
    fit_variogram,
    gaussian_random_field,
)


def grid_xy(n, spacing):
    g = np.arange(n) * spacing
    x, y = np.meshgrid(g, g)
    return np.column_stack([x.ravel(), y.ravel()])


def lattice_n_eff(n, spacing, ell, fraction=1.0):
    """Exact n_eff of an n x n lattice under a Gaussian correlation: Σ_ij ρ is separable."""
    a = np.arange(n) * spacing
    s1 = np.exp(-0.5 * ((a[:, None] - a[None, :]) / ell) ** 2).sum()
    total = n * n
    off = s1**2 - total  # Σ_{i≠j} ρ of the correlated part
    return total / (1 + fraction * off / total)


def square_n_eff(side, ell, n):
    """Continuous closed form: uniform points on a side x side square, Gaussian ρ.

    E[ρ] = E1², E1 = (2 / L²) [L ℓ √(π/2) erf(L / (√2 ℓ)) − ℓ² (1 − exp(−L² / (2 ℓ²)))].
    """
    L = side
    e1 = (
        2
        / L**2
        * (
            L * ell * np.sqrt(np.pi / 2) * special.erf(L / (np.sqrt(2) * ell))
            - ell**2 * (1 - np.exp(-(L**2) / (2 * ell**2)))
        )
    )
    return n / (1 + (n - 1) * e1**2)


@pytest.mark.parametrize("ell", [0.3, 1.5, 5.0])
def test_n_eff_matches_lattice_closed_form(ell):
    xy = grid_xy(60, 0.25)
    # grid path (n = 3600): points binned to cells of l/4 -> rho off by < 1 %
    assert effective_number(xy, CorrelationModel("gaussian", ell, 0.0, 1.0)) == pytest.approx(
        lattice_n_eff(60, 0.25, ell), rel=0.01
    )


def test_n_eff_exact_path_and_nugget():
    xy = grid_xy(15, 0.5)  # 225 points: exact double sum
    model = CorrelationModel("gaussian", 1.0, 0.4, 0.6)
    assert effective_number(xy, model) == pytest.approx(
        lattice_n_eff(15, 0.5, 1.0, fraction=0.6), rel=1e-10
    )  # same sum, summation order


def test_n_eff_uniform_square_continuous_limit():
    rng = np.random.default_rng(2)
    xy = rng.uniform(0, 20, (20_000, 2))
    got = effective_number(xy, CorrelationModel("gaussian", 1.0, 0.0, 1.0))
    # random positions vs the continuum: the pair sum fluctuates by ~1 %; binning adds < 1 %
    assert got == pytest.approx(square_n_eff(20.0, 1.0, 20_000), rel=0.03)


def test_n_eff_three_paths_agree():
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 28, (1500, 2))
    m = CorrelationModel("exponential", 0.8, 0.2, 0.8)
    grid = effective_number(xy, m, max_cells_per_point=16)  # 140² cells for 1 500 points: forced onto the grid
    exact = effective_number(xy, m, max_pair_evaluations=10**8)
    anchors = effective_number(xy, m, max_grid=2, n_anchors=1500)
    assert grid == pytest.approx(exact, rel=0.01)  # binning to l/4 cells
    assert anchors == pytest.approx(exact, rel=0.01)  # cutoff drops rho < 3e-4


def test_white_noise_and_rigid_limits():
    xy = grid_xy(20, 1.0)
    assert effective_number(xy, CorrelationModel("gaussian", 1.0, 1.0, 0.0)) == 400.0
    assert effective_number(xy, CorrelationModel("gaussian", 1e4, 0.0, 1.0)) == pytest.approx(1.0, rel=1e-6)


def test_field_means_scatter_as_n_eff_says():
    # 400 fields on a 40 x 40 lattice: the variance of their means is σ² / n_eff (closed form)
    model = CorrelationModel("gaussian", 1.2, 0.25, 0.75)
    means = np.array([gaussian_random_field((40, 40), 0.3, model, rng=s).mean() for s in range(400)])
    expected = 1.0 / lattice_n_eff(40, 0.3, 1.2, fraction=0.75)
    ratio = means.var(ddof=1) / expected
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], 399) / 399  # the sample variance's 99.9 % range
    assert lo <= ratio <= hi


def test_variogram_fit_recovers_the_covariance():
    model = CorrelationModel("gaussian", 1.5, 0.3, 0.7)
    fields = [gaussian_random_field((80, 80), 0.25, model, rng=s) for s in range(6)]
    xy = np.tile(grid_xy(80, 0.25), (6, 1))
    r = np.concatenate([f.ravel() for f in fields])
    groups = np.repeat(np.arange(6), 6400)
    vg = empirical_variogram(xy, r, groups, max_points=1500, rng=0)
    fit = fit_variogram(vg, "gaussian")
    # six 20 mm fields of l = 1.5 mm: the estimates scatter by a few percent
    assert fit.length_mm == pytest.approx(1.5, rel=0.15)
    assert fit.correlated_fraction == pytest.approx(0.7, abs=0.1)


def test_face_noise_is_honest_where_sigma_over_sqrt_n_is_not():
    model = CorrelationModel("gaussian", 1.0, 0.5, 0.5)
    xy = grid_xy(50, 0.4)
    u, naive, means = [], [], []
    for s in range(80):
        z = 10.0 + gaussian_random_field((50, 50), 0.4, model, rng=s).ravel()
        pts = np.column_stack([xy, z])
        table, _ = face_noise(pts, np.zeros(2500, dtype=int), 1, rng=s)
        u.append(table["u_noise_mm"].iloc[0])
        naive.append(table["sigma_mm"].iloc[0] / 50.0)
        means.append(z.mean())
    sd = np.std(means, ddof=1)
    # the honest u is the observed scatter of the mean (±20 %: 80 samples give ±8 % on the sd, the fitted l a few % more);
    # σ/√n under-states it by ~4x
    assert np.mean(u) == pytest.approx(sd, rel=0.2)
    assert np.mean(naive) < 0.4 * sd


def test_errors_name_the_parameter():
    with pytest.raises(UncertaintyError, match="xy_mm"):
        effective_number(np.zeros((3, 3)), CorrelationModel("gaussian", 1.0, 0.0, 1.0))
    with pytest.raises(UncertaintyError, match="model"):
        fit_variogram(empirical_variogram(grid_xy(10, 1.0), np.random.default_rng(0).normal(size=100)), "spherical")


def test_n_eff_of_all_faces_at_once_equals_face_by_face():
    from metrology.uncertainty.correlation import effective_numbers

    rng = np.random.default_rng(4)
    corr = CorrelationModel("gaussian", 1.2, 0.3, 0.7)
    # three faces of different sizes and places, one too small for the grid, one empty group
    xy = np.concatenate([rng.uniform(0, 20, (1500, 2)), rng.uniform(40, 52, (900, 2)), rng.uniform(0, 3, (50, 2))])
    groups = np.repeat([0, 2, 3], [1500, 900, 50])
    totals = np.array([6000, 0, 2000, 50])
    got = effective_numbers(xy, groups, 4, corr, n_totals=totals)
    assert np.isnan(got[1])
    for f in (0, 2, 3):
        one = effective_number(xy[groups == f], corr, n_total=int(totals[f]))
        exact = effective_number(xy[groups == f], corr, n_total=int(totals[f]), max_pair_evaluations=10**8)
        assert got[f] == pytest.approx(one, rel=1e-9)  # the stacked grid is the per-face grid
        assert got[f] == pytest.approx(exact, rel=0.01)  # and within the grid's 1 % of the exact double sum


def _variogram_by_kd_tree(xy, r, groups, k, n_bins=24):
    """The nearest-neighbour variogram re-derived with scipy's k-d tree and np.digitize (no random pairs)."""
    from scipy.spatial import cKDTree

    d_all, sq_all, extent = [], [], 0.0
    for g in np.unique(groups):
        p, v = xy[groups == g], r[groups == g]
        kk = min(k, len(p) - 1)
        _, nb = cKDTree(p).query(p, k=kk + 1)
        i, j = np.repeat(np.arange(len(p)), kk), nb[:, 1:].ravel()
        d_all.append(np.hypot(*(p[i] - p[j]).T))
        sq_all.append(0.5 * (v[i] - v[j]) ** 2)
        extent = max(extent, float(np.ptp(p, axis=0).max()))
    d, sq = np.concatenate(d_all), np.concatenate(sq_all)
    d, sq = d[d > 0], sq[d > 0]
    edges = np.geomspace(max(np.percentile(d, 2), 1e-9), 0.5 * extent, n_bins + 1)
    b = np.digitize(d, edges) - 1
    ok = (b >= 0) & (b < n_bins)
    n = np.bincount(b[ok], minlength=n_bins)
    lag = np.bincount(b[ok], weights=d[ok], minlength=n_bins)
    gam = np.bincount(b[ok], weights=sq[ok], minlength=n_bins)
    has = n > 0
    return n[has], lag[has] / n[has], gam[has] / n[has]


def test_variogram_pairs_are_the_k_nearest_neighbours_of_a_k_d_tree():
    gen = np.random.default_rng(5)
    # groups that stress the grid search: uniform, clustered with an empty middle, a thin strip,
    # a tiny group (k > n - 1) and one far from the origin
    blobs = np.concatenate([gen.normal(0, 0.3, (150, 2)), gen.normal(12, 0.3, (150, 2))])
    strip = np.column_stack([gen.uniform(0, 40, 200), gen.uniform(0, 0.01, 200)])
    parts = [gen.uniform(0, 25, (400, 2)), blobs, strip, gen.uniform(0, 1, (5, 2)), 1e4 + gen.uniform(0, 3, (60, 2))]
    xy = np.concatenate(parts)
    groups = np.repeat(np.arange(len(parts)), [len(p) for p in parts])
    r = gen.normal(size=len(xy))
    for k in (1, 3, 8):
        vg = empirical_variogram(xy, r, groups, max_points=10_000, k_neighbours=k, n_random_pairs=0, rng=0)
        n, lag, gam = _variogram_by_kd_tree(xy, r, groups, k)
        # same pairs, same bins: equal up to the summation order
        np.testing.assert_array_equal(vg["n_pairs"].to_numpy(), n)
        np.testing.assert_allclose(vg["lag_mm"].to_numpy(), lag, rtol=1e-12)
        np.testing.assert_allclose(vg["gamma_mm2"].to_numpy(), gam, rtol=1e-12)


def test_variogram_refuses_no_neighbours():
    with pytest.raises(UncertaintyError, match="k_neighbours"):
        empirical_variogram(grid_xy(10, 1.0), np.zeros(100), k_neighbours=0)


def test_pooled_correlation_over_acquisitions_recovers_the_covariance_and_scatters_less():
    from metrology.uncertainty import pooled_correlation

    model = CorrelationModel("gaussian", 1.5, 0.3, 0.7)
    xy = grid_xy(60, 0.25)  # a 15 mm face

    def acquisition(seed):  # two faces side by side, board frame, no camera centre (positions as given)
        z = [5.0 + gaussian_random_field((60, 60), 0.25, model, rng=seed * 2 + f).ravel() for f in range(2)]
        pts = np.concatenate([np.column_stack([xy + [20.0 * f, 0.0], z[f]]) for f in range(2)])
        return pts, np.repeat([0, 1], 3600), None

    single, pooled = [], []
    for s in range(8):
        acqs = [acquisition(3 * s + k) for k in range(3)]
        single.append(pooled_correlation(acqs[:1], 2, rng=s))
        pooled.append(pooled_correlation(acqs, 2, rng=s))
    lengths = np.array([c.length_mm for c in pooled])
    # three acquisitions of two 15 mm faces: the pooled length scatters by ~8 % (sd over seeds), so
    # within 20 %; the share within 0.1
    assert np.all(np.abs(lengths / 1.5 - 1) < 0.2)
    assert np.all([abs(c.correlated_fraction - 0.7) < 0.1 for c in pooled])
    assert np.std(lengths) < np.std([c.length_mm for c in single])  # three times the pairs scatter less
    assert all(p.n_pairs > 2.5 * s.n_pairs for p, s in zip(pooled, single))
    with pytest.raises(UncertaintyError, match="acquisitions"):
        pooled_correlation([], 2)


@pytest.mark.parametrize("exponential", [False, True])
def test_anchor_pair_sum_is_the_k_d_tree_sum_within_the_cutoff(exponential):
    from scipy.spatial import cKDTree

    from metrology.uncertainty._pair_kernels import anchor_rho_sum

    gen = np.random.default_rng(8)
    # a wide sparse plate with a hole and a duplicated point (d = 0 pairs are not counted)
    xy = gen.uniform(0, 200, (6000, 2))
    xy = np.concatenate([xy[np.hypot(*(xy - 100).T) > 40], xy[:1]])
    anchors = xy[gen.choice(len(xy), 400, replace=False)]
    cutoff, ell = 9.0, 2.5
    d = cKDTree(anchors).sparse_distance_matrix(cKDTree(xy), cutoff, output_type="ndarray")["v"]
    d = d[d > 0]
    expected = np.exp(-d / ell).sum() if exponential else np.exp(-0.5 * (d / ell) ** 2).sum()
    got = anchor_rho_sum(np.ascontiguousarray(anchors), np.ascontiguousarray(xy), cutoff, ell, exponential)
    assert got == pytest.approx(expected, rel=1e-12)  # the same pairs, summed in another order


def test_order_statistics_of_the_positive_values_are_numpy_s():
    from metrology.uncertainty._pair_kernels import positive_order_statistics

    gen = np.random.default_rng(9)
    # skewed, with zeros, ties and a far outlier (the histogram's bins are then very coarse)
    d = np.concatenate([gen.lognormal(0, 1, 50_000), np.zeros(700), np.full(300, 1.5), [1e7]])
    gen.shuffle(d)
    pos = np.sort(d[d > 0])
    for k0, k1 in ((0, 1), (999, 1000), (1234, 1234), (pos.size - 2, pos.size - 1)):
        assert positive_order_statistics(d, k0, k1) == (pos[k0], pos[k1])


def test_random_pairs_of_the_kernel_are_uniform_and_independent_of_the_seed_s_size():
    from scipy import stats

    from metrology.uncertainty._pair_kernels import pair_lags

    # points on a line at x = index: a random pair's lag is |i - j|, whose law for independent
    # uniform i, j is P(0) = 1/n, P(k) = 2 (n - k) / n² — a chi-square test of the counter-based draws
    n, n_random = 200, 200_000
    xy = np.column_stack([np.arange(n, dtype=float), np.zeros(n)])
    starts = np.array([0, n], dtype=np.int64)
    k = np.arange(n)
    expected = np.where(k == 0, 1 / n, 2 * (n - k) / n**2) * n_random
    for seed in (1, 2**62 + 7):
        d, _ = pair_lags(xy, np.zeros(n), starts, 1, n_random, seed)
        counts = np.bincount(np.rint(d[n:]).astype(int), minlength=n)  # after the n nearest-neighbour pairs
        p = stats.chisquare(counts, expected).pvalue
        assert p > 1e-4, p  # a uniform generator fails this once in 10 000
