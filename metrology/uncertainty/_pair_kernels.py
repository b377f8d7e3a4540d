"""numba kernels of the empirical variogram (private; :func:`.correlation.empirical_variogram` is the public face).

Why by hand: scipy has no batched k-nearest-neighbour query over many small disjoint point sets
(one ``cKDTree`` per face, built and queried from Python, cost 60 % of the variogram), and
``np.digitize`` + three ``np.bincount`` passes over a few hundred thousand pairs cost as much as
making the pairs. The pairs are those of :func:`.correlation._pairs` (same nearest neighbours,
same random pairs, same order), so both paths give the same variogram.
"""

from __future__ import annotations

import numpy as np
from numba import njit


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
    return cell, first, member, nx, ny, min(hx, hy)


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


@njit(cache=True, nogil=True)
def pair_lags(xy, r, starts, k, ri, rj, rstarts):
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
    ri, rj, rstarts : ndarray of int64
        Random pairs, indices local to their group; group ``g``'s are ``rstarts[g]:rstarts[g+1]``.

    Returns
    -------
    (d (P,), sq (P,)) : per group its nearest-neighbour pairs, then its random pairs.
    """
    n_groups = starts.size - 1
    total = 0
    for g in range(n_groups):
        n = starts[g + 1] - starts[g]
        total += n * min(k, n - 1) + (rstarts[g + 1] - rstarts[g])
    d = np.empty(total)
    sq = np.empty(total)
    o = 0
    for g in range(n_groups):
        a, b = starts[g], starts[g + 1]
        kk = min(k, b - a - 1)
        _nearest(xy, r, a, b, kk, d, sq, o)
        o += (b - a) * kk
        for t in range(rstarts[g], rstarts[g + 1]):
            i, j = a + ri[t], a + rj[t]
            d[o] = np.hypot(xy[i, 0] - xy[j, 0], xy[i, 1] - xy[j, 1])
            sq[o] = 0.5 * (r[i] - r[j]) ** 2
            o += 1
    return d, sq


@njit(cache=True, nogil=True)
def lag_bins(d, sq, edges):
    """``(n, Σ d, Σ sq)`` per lag bin ``edges[b] <= d < edges[b+1]`` (``np.digitize(d, edges) − 1``).

    Parameters
    ----------
    d, sq : ndarray (P,)
        Pair distances (pairs at d = 0 are skipped) and their values.
    edges : ndarray (m + 1,)
        Log-spaced ascending bin edges (``np.geomspace``).
    """
    m = edges.size - 1
    n = np.zeros(m, dtype=np.int64)
    lag = np.zeros(m)
    gam = np.zeros(m)
    log_lo = np.log(edges[0])
    scale = m / (np.log(edges[m]) - log_lo)
    for t in range(d.size):
        x = d[t]
        if x <= 0.0 or x < edges[0] or x >= edges[m]:
            continue
        # the bin from one log, then nudged so that edges[b] <= x < edges[b + 1] holds exactly
        b = min(max(int((np.log(x) - log_lo) * scale), 0), m - 1)
        while b > 0 and x < edges[b]:
            b -= 1
        while b < m - 1 and x >= edges[b + 1]:
            b += 1
        n[b] += 1
        lag[b] += x
        gam[b] += sq[t]
    return n, lag, gam
