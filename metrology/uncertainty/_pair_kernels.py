"""numba kernels of the empirical variogram (private; :func:`.correlation.empirical_variogram` is the public face).

Why by hand: scipy has no batched k-nearest-neighbour query over many small disjoint point sets
(one ``cKDTree`` per face, built and queried from Python, cost 60 % of the variogram), and
``np.digitize`` + three ``np.bincount`` passes over a few hundred thousand pairs cost as much as
making the pairs. The nearest neighbours are those of ``cKDTree.query`` (a test re-derives the
variogram that way). Groups run in parallel (``prange``), each filling its own slice of the
output, and the lag histogram is summed per thread chunk: the pairs do not depend on the number
of threads, the bin sums only up to the summation order.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, nogil=True)
def _grid(xy, a, b, kk):
    """Bucket points ``a:b`` on a grid of about kk/2 points per cell (counting sort).

    Returns (cell of each point (n,), first (cells + 1,), member (n,) global indices by cell,
    nx, ny, smaller cell side).
    """
    n = b - a
    x0, y0 = xy[a, 0], xy[a, 1]
    x1, y1 = x0, y0
    for i in range(a, b):
        x0, x1 = min(x0, xy[i, 0]), max(x1, xy[i, 0])
        y0, y1 = min(y0, xy[i, 1]), max(y1, xy[i, 1])
    h = max(np.sqrt(max((x1 - x0) * (y1 - y0), 1e-300) * 0.5 * kk / n), 1e-12)
    nx = min(int((x1 - x0) / h) + 1, n)
    ny = min(int((y1 - y0) / h) + 1, n)
    hx = max((x1 - x0) / nx, 1e-300)
    hy = max((y1 - y0) / ny, 1e-300)
    cell, first, member = _bucket(xy, a, b, x0, y0, hx, hy, nx, ny)
    return cell, first, member, nx, ny, min(hx, hy)


@njit(cache=True, nogil=True)
def _bucket(xy, a, b, x0, y0, hx, hy, nx, ny):
    """Counting sort of points ``a:b`` into an nx × ny grid of hx × hy cells from (x0, y0).

    Returns (cell of each point (b − a,), first (cells + 1,), member (b − a,) global indices by cell).
    """
    n = b - a
    cell = np.empty(n, dtype=np.int64)
    first = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        cx = min(int((xy[a + i, 0] - x0) / hx), nx - 1)
        cy = min(int((xy[a + i, 1] - y0) / hy), ny - 1)
        cell[i] = cy * nx + cx
        first[cell[i] + 1] += 1
    for c in range(nx * ny):
        first[c + 1] += first[c]
    fill = first[:-1].copy()
    member = np.empty(n, dtype=np.int64)
    for i in range(n):
        member[fill[cell[i]]] = a + i
        fill[cell[i]] += 1
    return cell, first, member


@njit(cache=True, nogil=True, inline="always")
def _insert(best_d, best_j, kk, dd, j):
    """Insert (dd, j) into the kk best (ascending), dropping the worst."""
    q = kk - 1
    while q > 0 and best_d[q - 1] > dd:
        best_d[q] = best_d[q - 1]
        best_j[q] = best_j[q - 1]
        q -= 1
    best_d[q] = dd
    best_j[q] = j


@njit(cache=True, nogil=True)
def _nearest(xy, r, a, b, kk, d, sq, o):
    """Pairs of every point of ``a:b`` with its kk nearest neighbours into ``d, sq`` from row ``o``.

    Rings of grid cells are searched around each point until no unsearched cell (at least
    ring · cell side away) can hold a nearer point than the kk-th best. Rows in point order, each
    point's neighbours by ascending distance (as ``cKDTree.query``).
    """
    cell, first, member, nx, ny, h_min = _grid(xy, a, b, kk)
    best_d = np.empty(kk)
    best_j = np.empty(kk, dtype=np.int64)
    for i in range(a, b):
        best_d[:] = np.inf
        best_j[:] = -1
        xi, yi = xy[i, 0], xy[i, 1]
        cx, cy = cell[i - a] % nx, cell[i - a] // nx
        ring = 0
        while True:
            for gy in range(max(cy - ring, 0), min(cy + ring, ny - 1) + 1):
                # a ring's top and bottom rows whole, its other rows only at their two ends
                step = 1 if (gy == cy - ring or gy == cy + ring) else max(2 * ring, 1)
                for gx in range(cx - ring, cx + ring + 1, step):
                    if gx < 0 or gx >= nx:
                        continue
                    c = gy * nx + gx
                    for t in range(first[c], first[c + 1]):
                        j = member[t]
                        if j != i:
                            dx, dy = xy[j, 0] - xi, xy[j, 1] - yi
                            dd = dx * dx + dy * dy
                            if dd < best_d[kk - 1]:
                                _insert(best_d, best_j, kk, dd, j)
            whole = ring >= cx and ring >= cy and ring >= nx - 1 - cx and ring >= ny - 1 - cy
            if whole or best_d[kk - 1] <= (ring * h_min) ** 2:
                break
            ring += 1
        base = o + (i - a) * kk
        for q in range(kk):
            d[base + q] = np.sqrt(best_d[q])
            sq[base + q] = 0.5 * (r[i] - r[best_j[q]]) ** 2


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_LOW32 = np.uint64(0xFFFFFFFF)


@njit(cache=True, nogil=True, inline="always")
def _splitmix64(x):
    """SplitMix64's output function of the counter ``x`` (uint64)."""
    z = x * _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, nogil=True, parallel=True)
def pair_lags(xy, r, starts, k, n_random, seed):
    """Distances and half squared differences of every group's pairs.

    Parameters
    ----------
    xy : ndarray (m, 2)
        Positions, mm, grouped contiguously: group ``g`` is ``starts[g]:starts[g+1]`` (>= 2 points).
    r : ndarray (m,)
        Residuals.
    starts : ndarray of int64 (G + 1,)
    k : int
        Nearest neighbours per point (>= 1; ``min(k, n_g − 1)`` in a group of n_g).
    n_random : int
        Random pairs per group: two uniform members each, from a counter-based generator (a
        numpy Generator cannot be called inside the parallel loop, and drawing the pairs
        beforehand cost a quarter of the variogram) seeded with ``seed`` (uint64), so the pairs do
        not depend on the thread count. A pair that draws one point twice gets d = 0, which the
        variogram skips (as it skips coincident points).

    Returns
    -------
    (d (P,), sq (P,)) : per group its nearest-neighbour pairs, then its random pairs.
    """
    n_groups = starts.size - 1
    out = np.zeros(n_groups + 1, dtype=np.int64)  # each group's first row: the groups fill disjoint slices
    for g in range(n_groups):
        n = starts[g + 1] - starts[g]
        out[g + 1] = out[g] + n * min(k, n - 1) + n_random
    d = np.empty(out[n_groups])
    sq = np.empty(out[n_groups])
    for g in prange(n_groups):
        a, b = starts[g], starts[g + 1]
        kk = min(k, b - a - 1)
        _nearest(xy, r, a, b, kk, d, sq, out[g])
        o = out[g] + (b - a) * kk
        n = np.uint64(b - a)
        base = np.uint64(seed) + np.uint64(g) * np.uint64(n_random)
        for t in range(n_random):
            h = _splitmix64(base + np.uint64(t))
            # the two 32-bit halves scaled onto range(n) (multiply-shift: bias < n / 2³² )
            i = a + np.int64(((h >> np.uint64(32)) * n) >> np.uint64(32))
            j = a + np.int64(((h & _LOW32) * n) >> np.uint64(32))
            dx, dy = xy[i, 0] - xy[j, 0], xy[i, 1] - xy[j, 1]
            d[o] = np.sqrt(dx * dx + dy * dy)  # not np.hypot: its overflow guard costs 3x, and mm lags cannot overflow
            sq[o] = 0.5 * (r[i] - r[j]) ** 2
            o += 1
    return d, sq


@njit(cache=True, nogil=True, parallel=True)
def lag_bins(d, sq, edges, n_threads=1):
    """``(n, Σ d, Σ sq)`` per lag bin ``edges[b] <= d < edges[b+1]`` (``np.digitize(d, edges) − 1``).

    Parameters
    ----------
    d, sq : ndarray (P,)
        Pair distances (pairs at d = 0 are skipped) and their values.
    edges : ndarray (m + 1,)
        Log-spaced ascending bin edges (``np.geomspace``).
    n_threads : int
        Chunks summed in parallel (``numba.get_num_threads()``; at least 50 000 pairs each).
    """
    m = edges.size - 1
    n_chunks = max(min(n_threads, d.size // 50_000), 1)  # a chunk per thread, each its own histogram
    n = np.zeros((n_chunks, m), dtype=np.int64)
    lag = np.zeros((n_chunks, m))
    gam = np.zeros((n_chunks, m))
    log_lo = np.log(edges[0])
    scale = m / (np.log(edges[m]) - log_lo)
    for c in prange(n_chunks):
        for t in range(c * d.size // n_chunks, (c + 1) * d.size // n_chunks):
            x = d[t]
            if x <= 0.0 or x < edges[0] or x >= edges[m]:
                continue
            # the bin from one log, then nudged so that edges[b] <= x < edges[b + 1] holds exactly
            b = min(max(int((np.log(x) - log_lo) * scale), 0), m - 1)
            while b > 0 and x < edges[b]:
                b -= 1
            while b < m - 1 and x >= edges[b + 1]:
                b += 1
            n[c, b] += 1
            lag[c, b] += x
            gam[c, b] += sq[t]
    return n.sum(axis=0), lag.sum(axis=0), gam.sum(axis=0)


@njit(cache=True, nogil=True)
def anchor_rho_sum(anchors, xy, cutoff, length, exponential):
    """``Σ_a Σ_j ρ(|anchor_a − xy_j|)`` over the pairs with ``0 < d <= cutoff`` (what
    ``cKDTree.sparse_distance_matrix`` + a sum gave, without building the pair list).

    Parameters
    ----------
    anchors : ndarray (m, 2), mm
    xy : ndarray (n, 2), mm
    cutoff, length : float
        Largest pair distance and ρ's length ℓ, mm.
    exponential : bool
        ρ = exp(−d/ℓ) if True, else exp(−d²/2ℓ²).
    """
    n = xy.shape[0]
    x0, y0 = xy[0, 0], xy[0, 1]
    x1, y1 = x0, y0
    for i in range(n):
        x0, x1 = min(x0, xy[i, 0]), max(x1, xy[i, 0])
        y0, y1 = min(y0, xy[i, 1]), max(y1, xy[i, 1])
    # cells at least the cutoff wide (a 3 x 3 block then holds every partner), at most 2048 per axis
    h = max(cutoff, (x1 - x0) / 2048.0, (y1 - y0) / 2048.0, 1e-12)
    nx = int((x1 - x0) / h) + 1
    ny = int((y1 - y0) / h) + 1
    _, first, member = _bucket(xy, 0, n, x0, y0, h, h, nx, ny)
    c2 = cutoff * cutoff
    total = 0.0
    for a in range(anchors.shape[0]):
        ax, ay = anchors[a, 0], anchors[a, 1]
        cx = int(np.floor((ax - x0) / h))
        cy = int(np.floor((ay - y0) / h))
        for gy in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
            for gx in range(max(cx - 1, 0), min(cx + 1, nx - 1) + 1):
                c = gy * nx + gx
                for t in range(first[c], first[c + 1]):
                    j = member[t]
                    dx, dy = xy[j, 0] - ax, xy[j, 1] - ay
                    dd = dx * dx + dy * dy
                    if dd > 0.0 and dd <= c2:
                        total += np.exp(-np.sqrt(dd) / length) if exponential else np.exp(-0.5 * dd / (length * length))
    return total


@njit(cache=True, nogil=True)
def positive_order_statistics(d, k0, k1):
    """The ``k0``-th and ``k1``-th smallest (0-based, ``k0 <= k1``) of the positive values of ``d``.

    Exact, in three passes and a sort of the few values between them: a 65 536-bin histogram
    over [min, max] of the positive values locates the two ranks (``np.partition`` of the whole
    array cost as much as binning every pair).
    """
    lo, hi, n_pos = np.inf, -np.inf, 0
    for x in d:
        if x > 0.0:
            lo, hi, n_pos = min(lo, x), max(hi, x), n_pos + 1
    nb = 65536
    scale = nb / max(hi - lo, 1e-300)
    hist = np.zeros(nb + 1, dtype=np.int64)
    for x in d:
        if x > 0.0:
            hist[min(int((x - lo) * scale), nb)] += 1
    below, b0 = 0, 0
    while below + hist[b0] <= k0:  # b0: the bin holding rank k0; below: positives in earlier bins
        below += hist[b0]
        b0 += 1
    b1, upto = b0, below + hist[b0]
    while upto <= k1:
        b1 += 1
        upto += hist[b1]
    vals = np.empty(upto - below)
    m = 0
    for x in d:
        if x > 0.0:
            b = min(int((x - lo) * scale), nb)
            if b0 <= b <= b1:
                vals[m] = x
                m += 1
    vals.sort()
    return vals[k0 - below], vals[k1 - below]
