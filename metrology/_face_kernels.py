"""Compiled (numba) kernels of the per-face statistics (:func:`metrology.stats.face_statistics`).

Imported only when the statistics run, so that ``import metrology`` does not pay for numba; the
numpy path in :mod:`metrology.stats` gives the same numbers without them.
"""

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")


@_inline
def add_moments(f, d0, d1, d2, z, sd, sz, s2):
    """Add one point's offsets (d0, d1, d2) from its face's reference and its board z to face f's sums."""
    sd[f, 0] += d0
    sd[f, 1] += d1
    sd[f, 2] += d2
    sz[f] += z
    s2[f, 0] += d0 * d0
    s2[f, 1] += d0 * d1
    s2[f, 2] += d0 * d2
    s2[f, 3] += d1 * d1
    s2[f, 4] += d1 * d2
    s2[f, 5] += d2 * d2


@_inline
def track_zone_point(g, i, z, lo, hi, tolv, zmin, zmax, imin, imax, viol, nviol, up_i, up_z, lo_i, lo_z):
    """Point i at height z along group g's zone normal, into the minimum zone's certificate: the
    extremes (first of equals), the violations of [lo − tolv, hi + tolv] (the first ``viol.shape[1]``
    kept, all counted) and the ``up_i.shape[1]`` highest and lowest points (equals in point order)."""
    kn = up_i.shape[1]
    if z < zmin[g]:
        zmin[g] = z
        imin[g] = i
    if z > zmax[g]:
        zmax[g] = z
        imax[g] = i
    if z > hi[g] + tolv[g] or z < lo[g] - tolv[g]:
        if nviol[g] < viol.shape[1]:
            viol[g, nviol[g]] = i
        nviol[g] += 1
    if z > up_z[g, kn - 1]:  # keep the kn highest, sorted descending
        k = kn - 1
        while k > 0 and up_z[g, k - 1] < z:
            up_z[g, k] = up_z[g, k - 1]
            up_i[g, k] = up_i[g, k - 1]
            k -= 1
        up_z[g, k] = z
        up_i[g, k] = i
    if z < lo_z[g, kn - 1]:  # and the kn lowest, sorted ascending
        k = kn - 1
        while k > 0 and lo_z[g, k - 1] > z:
            lo_z[g, k] = lo_z[g, k - 1]
            lo_i[g, k] = lo_i[g, k - 1]
            k -= 1
        lo_z[g, k] = z
        lo_i[g, k] = i


@_jit
def moments_pass(p, zb, lab, counts, ref, sd, sz, s2):
    """Pass 1: counts, first point of each face (reference), sums of offsets from it, of their
    products (xx, xy, xz, yy, yz, zz) and of the board z. Offsets from a point of the face keep
    the one-pass second moments accurate (coordinates sit ~450 mm from the origin)."""
    for i in range(lab.shape[0]):
        f = lab[i]
        if f < 0:
            continue
        if counts[f] == 0:
            ref[f, 0] = p[i, 0]
            ref[f, 1] = p[i, 1]
            ref[f, 2] = p[i, 2]
        counts[f] += 1
        d0 = np.float64(p[i, 0]) - ref[f, 0]
        d1 = np.float64(p[i, 1]) - ref[f, 1]
        d2 = np.float64(p[i, 2]) - ref[f, 2]
        add_moments(f, d0, d1, d2, zb[i], sd, sz, s2)


@_jit
def planes_from_moments(counts, ref, sd, s2, min_points):
    """Per-face centroid offset, TLS normal, centre, in-plane axes, half extents and rms residual
    from the moments.

    The scatter about the centroid is ``s2 - sd sd^T / m`` (offsets from the face's reference
    point); a face is collinear when s2/s1 <= 1e-10 of its scatter, as :mod:`metrology.planes`.
    """
    nf = counts.shape[0]
    nan = np.nan
    c = np.zeros((nf, 3))
    normal = np.full((nf, 3), nan)
    centre = np.full((nf, 3), nan)
    collinear = np.zeros(nf, dtype=np.bool_)
    axes = np.zeros((nf, 3, 3))
    half = np.ones((nf, 2))
    sigma = np.zeros(nf)
    sm = np.empty((3, 3))
    for f in range(nf):
        m = counts[f]
        if m == 0:
            continue
        for k in range(3):
            c[f, k] = sd[f, k] / m
        if m < min_points:
            continue
        sm[0, 0] = s2[f, 0] - sd[f, 0] * c[f, 0]
        sm[0, 1] = sm[1, 0] = s2[f, 1] - sd[f, 0] * c[f, 1]
        sm[0, 2] = sm[2, 0] = s2[f, 2] - sd[f, 0] * c[f, 2]
        sm[1, 1] = s2[f, 3] - sd[f, 1] * c[f, 1]
        sm[1, 2] = sm[2, 1] = s2[f, 4] - sd[f, 1] * c[f, 2]
        sm[2, 2] = s2[f, 5] - sd[f, 2] * c[f, 2]
        w, v = np.linalg.eigh(sm)
        if w[2] <= 0.0 or w[1] <= 1e-20 * w[2]:  # s2/s1 <= 1e-10: collinear, as planes.py
            collinear[f] = True
            continue
        for k in range(3):  # rows of axes: major and minor in-plane axes, the normal
            normal[f, k] = v[k, 0]
            centre[f, k] = ref[f, k] + c[f, k]
            axes[f, 0, k] = v[k, 2]
            axes[f, 1, k] = v[k, 1]
            axes[f, 2, k] = v[k, 0]
        half[f, 0] = np.sqrt(3.0 * w[2] / m)  # half side of a uniformly covered square
        half[f, 1] = np.sqrt(3.0 * w[1] / m)
        sigma[f] = np.sqrt(max(w[0], 0.0) / m)  # rms residual to the plane
    return c, normal, centre, collinear, axes, half, sigma


@_jit
def grouped_pass(p, zb, tz, lab, plate, counts, ref, c, sz, normal, axes, half, want_cells, band, pool_cap):
    """The one pass after the moments (long because it is one loop on purpose: a second pass over
    5 M points costs more than the lines).

    Per face: heights grouped (counting sort), the second pass of the mean, the range of signed
    distances to its TLS plane. With ``want_cells`` also the minimum zone's inputs: per cell of an
    8 x 8 grid over the face's principal axes the highest and lowest residual (point and value;
    the face's two extremes in the last two columns), the extent of the in-plane coordinates and
    per cell the *pools*: the points within ``band`` of the cell's running highest (lowest)
    residual, so within ``band`` of its final one. Every other point of the cell lies ``band``
    below (above) the cell's extreme, so a zone tilted by less than about band / cell size cannot
    reach it (:func:`metrology.minzone.minimum_zone_labelled` proves that for the zone it finds).
    A pool that outgrows ``pool_cap`` drops its face's pools (``overflow``: full passes instead).
    The board z is ``zb[i]``, or when ``zb`` is empty ``tz[0] x + tz[1] y + tz[2] z + tz[3]`` then
    ``+ tz[4]`` — the labelling pass's own expression and the datum shift, so the same bits without
    storing a full-size array.
    """
    recompute = zb.shape[0] == 0
    nf = counts.shape[0]
    starts = np.zeros(nf + 1, dtype=np.int64)
    zmean = np.zeros(nf)
    for f in range(nf):
        starts[f + 1] = starts[f] + counts[f]
        if counts[f] > 0:
            zmean[f] = sz[f] / counts[f]
    cursor = starts[:-1].copy()
    zg = np.empty(starts[nf])
    dz = np.zeros(nf)
    lo = np.full(nf, np.inf)
    hi = np.full(nf, -np.inf)
    ncell = 8
    top = 2 * ncell * ncell
    shape = (nf, top + 2) if want_cells else (0, 0)
    cells = np.full(shape, -1, dtype=np.int64)
    cz = np.zeros(shape)
    uv = np.empty((nf, 4))  # min u, max u, min v, max v
    uv[:, 0::2] = np.inf
    uv[:, 1::2] = -np.inf
    cap = pool_cap if want_cells else 0
    pools_i = np.empty((nf, top, cap), dtype=np.int64)  # per cell: its top pool, then its bottom pool
    pools_r = np.empty((nf, top, cap))
    npool = np.zeros((nf, top), dtype=np.int64)
    overflow = np.zeros(nf, dtype=np.bool_)
    inv_half = 1.0 / half
    for i in range(lab.shape[0]):
        f = lab[i]
        if f < 0:
            continue
        if recompute:
            zi = tz[0] * np.float64(p[i, 0]) + tz[1] * np.float64(p[i, 1]) + tz[2] * np.float64(p[i, 2]) + tz[3]
            zi = zi + tz[4]
        else:
            zi = zb[i]
        zg[cursor[f]] = zi - plate
        cursor[f] += 1
        dz[f] += zi - zmean[f]
        if np.isnan(normal[f, 0]):
            continue
        d0 = np.float64(p[i, 0]) - ref[f, 0] - c[f, 0]
        d1 = np.float64(p[i, 1]) - ref[f, 1] - c[f, 1]
        d2 = np.float64(p[i, 2]) - ref[f, 2] - c[f, 2]
        r = d0 * normal[f, 0] + d1 * normal[f, 1] + d2 * normal[f, 2]
        if r < lo[f]:
            lo[f] = r
            if want_cells:
                cells[f, top + 1] = i
        if r > hi[f]:
            hi[f] = r
            if want_cells:
                cells[f, top] = i
        if not want_cells:
            continue
        u = axes[f, 0, 0] * d0 + axes[f, 0, 1] * d1 + axes[f, 0, 2] * d2
        v = axes[f, 1, 0] * d0 + axes[f, 1, 1] * d1 + axes[f, 1, 2] * d2
        uv[f, 0] = min(uv[f, 0], u)
        uv[f, 1] = max(uv[f, 1], u)
        uv[f, 2] = min(uv[f, 2], v)
        uv[f, 3] = max(uv[f, 3], v)
        cu = min(max(int((u * inv_half[f, 0] + 1.0) * 0.5 * ncell), 0), ncell - 1)
        cv = min(max(int((v * inv_half[f, 1] + 1.0) * 0.5 * ncell), 0), ncell - 1)
        k = 2 * (cu * ncell + cv)
        if cells[f, k] < 0 or r > cz[f, k]:
            cells[f, k] = i
            cz[f, k] = r
        if cells[f, k + 1] < 0 or r < cz[f, k + 1]:
            cells[f, k + 1] = i
            cz[f, k + 1] = r
        if overflow[f]:
            continue
        for s in range(k, k + 2):  # the cell's top pool (s = k), then its bottom pool
            thr = cz[f, s] - band[f] if s == k else cz[f, s] + band[f]
            if (r < thr) if s == k else (r > thr):
                continue
            if npool[f, s] == cap:  # drop what fell out of the band since; too many left: give up
                kept = 0
                for j in range(cap):
                    rj = pools_r[f, s, j]
                    if (rj >= thr) if s == k else (rj <= thr):
                        pools_i[f, s, kept] = pools_i[f, s, j]
                        pools_r[f, s, kept] = rj
                        kept += 1
                npool[f, s] = kept
                if kept >= cap - max(1, cap // 4):  # always leaves room for this point
                    overflow[f] = True
                    break
            pools_i[f, s, npool[f, s]] = i
            pools_r[f, s, npool[f, s]] = r
            npool[f, s] += 1
    return starts, zg, zmean, dz, lo, hi, cells, cz, uv, pools_i, pools_r, npool, overflow


@_jit
def select_pair(z, k, lo, hi, centre, absolute, hist, work):
    """The order statistics of ranks k and k + 1 (0-based, the second clipped to n - 1) of
    ``z`` (``absolute`` False) or of ``|z - centre|`` (True), whose values lie in [lo, hi].

    Exact, without sorting everything: a histogram over [lo, hi] finds the bins holding the two
    ranks, and only the values in those bins are sorted. The bin index is monotone in the value,
    so the ranks inside the bins are the global ranks. Same values as ``np.median``'s selection.
    """
    n = z.shape[0]
    nb = hist.shape[0]
    span = hi - lo
    scale = nb / span if span > 0.0 else 0.0
    if not np.isfinite(scale):  # a span near the smallest float: one bin, plain sort
        scale = 0.0
    hist[:] = 0
    for j in range(n):
        v = abs(z[j] - centre) if absolute else z[j]
        hist[min(int((v - lo) * scale), nb - 1)] += 1
    cum = 0
    b = 0
    while cum + hist[b] <= k:
        cum += hist[b]
        b += 1
    k2 = min(k + 1, n - 1)
    b2 = b
    if k2 - cum >= hist[b]:  # rank k + 1 opens the next non-empty bin
        b2 = b + 1
        while hist[b2] == 0:
            b2 += 1
    g = 0
    for j in range(n):
        v = abs(z[j] - centre) if absolute else z[j]
        bb = min(int((v - lo) * scale), nb - 1)
        if bb == b or bb == b2:
            work[g] = v
            g += 1
    w = np.sort(work[:g])
    return w[k - cum], w[k2 - cum]


@_jit
def median_of(z, lo, hi, centre, absolute, hist, work):
    """Median of z (or |z - centre|) with numpy's convention: the mean of the two middle values."""
    n = z.shape[0]
    half = n >> 1
    if n & 1:
        a, _ = select_pair(z, half, lo, hi, centre, absolute, hist, work)
        return a
    a, b = select_pair(z, half - 1, lo, hi, centre, absolute, hist, work)
    return (a + b) / 2


@_jit
def order_stats(zg, starts, zmean, dz, plate):
    """Per-face mean (two-pass), std (N - 1), median, raw MAD, min and max of the grouped heights."""
    nf = starts.shape[0] - 1
    nan = np.nan
    mean = np.full(nf, nan)
    std = np.full(nf, nan)
    med = np.full(nf, nan)
    mad = np.full(nf, nan)
    mn = np.full(nf, nan)
    mx = np.full(nf, nan)
    hist = np.zeros(4096, dtype=np.int64)
    big = 0
    for f in range(nf):
        big = max(big, starts[f + 1] - starts[f])
    work = np.empty(big)
    for f in range(nf):
        m = starts[f + 1] - starts[f]
        if m == 0:
            continue
        z = zg[starts[f] : starts[f + 1]]
        mu = zmean[f] + dz[f] / m - plate  # two-pass mean
        mean[f] = mu
        lo = np.inf
        hi = -np.inf
        ss = 0.0
        for k in range(m):  # one pass: range and the sum of squares about the mean
            lo = min(lo, z[k])
            hi = max(hi, z[k])
            ss += (z[k] - mu) ** 2
        mn[f] = lo
        mx[f] = hi
        md = median_of(z, lo, hi, 0.0, False, hist, work)
        med[f] = md
        if m >= 2:
            std[f] = np.sqrt(ss / (m - 1))  # seed 001 eq. (3.14), N - 1
            mad[f] = median_of(z, 0.0, max(hi - md, md - lo), md, True, hist, work)
    return mean, std, med, mad, mn, mx


@_jit
def min_width_enumerated(points):
    """:func:`metrology.minzone.exact_minimum_width` compiled: the smallest width of a small set
    over every normal orthogonal to two of its difference vectors (a normal is dropped as soon as
    its width reaches the best so far, which cannot change the minimum)."""
    m = points.shape[0]
    if m < 4:
        return 0.0
    q = points - points.sum(axis=0) / m
    nd = m * (m - 1) // 2
    d = np.empty((nd, 3))
    k = 0
    scale = 0.0
    for i in range(m):
        for j in range(i + 1, m):
            for c in range(3):
                d[k, c] = q[j, c] - q[i, c]
            scale = max(scale, np.sqrt(d[k, 0] ** 2 + d[k, 1] ** 2 + d[k, 2] ** 2))
            k += 1
    best = np.inf
    for a in range(nd):
        for b in range(a + 1, nd):
            n0 = d[a, 1] * d[b, 2] - d[a, 2] * d[b, 1]
            n1 = d[a, 2] * d[b, 0] - d[a, 0] * d[b, 2]
            n2 = d[a, 0] * d[b, 1] - d[a, 1] * d[b, 0]
            nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if not nn > 1e-12 * scale * scale:
                continue
            n0 /= nn
            n1 /= nn
            n2 /= nn
            zmin = np.inf
            zmax = -np.inf
            for i in range(m):
                z = q[i, 0] * n0 + q[i, 1] * n1 + q[i, 2] * n2
                zmin = min(zmin, z)
                zmax = max(zmax, z)
                if zmax - zmin >= best:
                    break
            best = min(best, zmax - zmin)
    return max(0.0, best) if np.isfinite(best) else 0.0


@_jit
def pool_zone_pass(p, idx, starts, centres, normals, lo, hi, tolv, k_viol, k_near):
    """The minimum zone's check of the pooled points of several faces (face g's points are
    ``idx[starts[g]:starts[g + 1]]``, in point order): along each face's zone normal the extremes
    (first of equals), the first ``k_viol`` points outside [lo - tolv, hi + tolv] and their
    number, and the ``k_near`` highest and lowest points (equals in point order)."""
    ng = starts.shape[0] - 1
    zmin = np.full(ng, np.inf)
    zmax = np.full(ng, -np.inf)
    imin = np.full(ng, -1, dtype=np.int64)
    imax = np.full(ng, -1, dtype=np.int64)
    viol = np.full((ng, k_viol), -1, dtype=np.int64)
    nviol = np.zeros(ng, dtype=np.int64)
    up_i = np.full((ng, k_near), -1, dtype=np.int64)
    up_z = np.full((ng, k_near), -np.inf)
    lo_i = np.full((ng, k_near), -1, dtype=np.int64)
    lo_z = np.full((ng, k_near), np.inf)
    for g in range(ng):
        for t in range(starts[g], starts[g + 1]):
            i = idx[t]
            d0 = np.float64(p[i, 0]) - centres[g, 0]
            d1 = np.float64(p[i, 1]) - centres[g, 1]
            d2 = np.float64(p[i, 2]) - centres[g, 2]
            z = normals[g, 0] * d0 + normals[g, 1] * d1 + normals[g, 2] * d2
            track_zone_point(g, i, z, lo, hi, tolv, zmin, zmax, imin, imax, viol, nviol, up_i, up_z, lo_i, lo_z)
    return zmin, zmax, imin, imax, viol, nviol, up_i, up_z, lo_i, lo_z


@_jit
def count_nonfinite_rows(p):
    """Rows of p (N, 3) holding a NaN or an infinity (one pass, no temporaries)."""
    bad = 0
    for i in range(p.shape[0]):
        if not (np.isfinite(p[i, 0]) and np.isfinite(p[i, 1]) and np.isfinite(p[i, 2])):
            bad += 1
    return bad


@_jit
def face_centres_kernel(b, x0, y0, px, py, block, nr, nc, steps, face_z, half, need):
    """:func:`metrology.align.face_centres_measured` compiled (same rules, same order statistics):
    returns (face index (K,), centre (K, 2)) of the faces fully in view."""
    n = b.shape[0]
    nf = nr * nc
    fid = np.full(n, -1, dtype=np.int64)
    size = np.zeros(nf, dtype=np.int64)
    for i in range(n):
        x = b[i, 0]
        y = b[i, 1]
        col = np.rint((x - x0 - block / 2) / px)
        row = np.rint((y - y0 - block / 2) / py)
        if not (col >= 0 and col < nc and row >= 0 and row < nr):
            continue
        lx = x - x0 - col * px
        ly = y - y0 - row * py
        if not (np.abs(lx - block / 2) <= half and np.abs(ly - block / 2) <= half):
            continue
        f = int(row) * nc + int(col)
        if np.abs(b[i, 2] - face_z[f]) <= 0.45 * steps[f]:
            fid[i] = f
            size[f] += 1
    starts = np.zeros(nf + 1, dtype=np.int64)
    for f in range(nf):
        starts[f + 1] = starts[f] + size[f]
    cursor = starts[:-1].copy()
    xs = np.empty(starts[nf])
    ys = np.empty(starts[nf])
    for i in range(n):
        f = fid[i]
        if f >= 0:
            xs[cursor[f]] = b[i, 0]
            ys[cursor[f]] = b[i, 1]
            cursor[f] += 1
    faces = np.empty(nf, dtype=np.int64)
    centres = np.empty((nf, 2))
    k_out = 0
    for f in range(nf):
        m = size[f]
        if m < 20:  # fewer than 20 points: its mid-range is biased
            continue
        kk = int(0.001 * m)  # trim 0.1 % at each end (order statistics, no interpolation)
        gx = xs[starts[f] : starts[f + 1]]
        gy = ys[starts[f] : starts[f + 1]]
        if kk == 0:  # under 1000 points: the extremes
            lo_x, hi_x, lo_y, hi_y = gx.min(), gx.max(), gy.min(), gy.max()
        else:
            lo_x, hi_x = np.partition(gx, kk)[kk], np.partition(gx, m - 1 - kk)[m - 1 - kk]
            lo_y, hi_y = np.partition(gy, kk)[kk], np.partition(gy, m - 1 - kk)[m - 1 - kk]
        if hi_x - lo_x >= need and hi_y - lo_y >= need:  # not clipped by the view (or a hole)
            faces[k_out] = f
            centres[k_out, 0] = 0.5 * (lo_x + hi_x)
            centres[k_out, 1] = 0.5 * (lo_y + hi_y)
            k_out += 1
    return faces[:k_out], centres[:k_out]


@_jit
def transform_rows(t, p, out):
    """``out = R p + t`` row by row, in the operation order of :func:`metrology.apply_transform`'s
    numpy path (x r0 + r1 y + r2 z + t, rounded after each step), so both give the same bits."""
    for i in range(p.shape[0]):
        x = np.float64(p[i, 0])
        y = np.float64(p[i, 1])
        z = np.float64(p[i, 2])
        for k in range(3):
            v = x * t[k, 0]
            v += t[k, 1] * y
            v += t[k, 2] * z
            out[i, k] = v + t[k, 3]


@_jit
def label_range(
    p, t, x0, y0, px, py, block, nr, nc, face_z, plate_z, plate_x, plate_y, margin, gate,
    labels, zout, counts, ref, sd, sz, s2, plate_sz, lo, hi,
):  # fmt: skip
    """Rows lo..hi of the labelling pass: transform, footprint label and board z per point (z
    stored when ``zout`` has a row per point; the face statistics can recompute it instead),
    and the face statistics' first and second moments about each face's first point in the rows
    (counts, ref, sd, sz, s2; plate count returned, plate z summed into plate_sz[0])."""
    n_plate = 0
    store_z = zout.shape[0] == p.shape[0]
    for i in range(lo, hi):
        a = np.float64(p[i, 0])
        b = np.float64(p[i, 1])
        c = np.float64(p[i, 2])
        x = t[0, 0] * a + t[0, 1] * b + t[0, 2] * c + t[0, 3]
        y = t[1, 0] * a + t[1, 1] * b + t[1, 2] * c + t[1, 3]
        z = t[2, 0] * a + t[2, 1] * b + t[2, 2] * c + t[2, 3]
        if store_z:
            zout[i] = z
        lab = -1
        colf = np.floor((x - x0) / px)
        rowf = np.floor((y - y0) / py)
        lx = x - x0 - colf * px
        ly = y - y0 - rowf * py
        if colf >= 0 and colf < nc and rowf >= 0 and rowf < nr:
            if lx >= margin and lx <= block - margin and ly >= margin and ly <= block - margin:
                f = int(rowf) * nc + int(colf)
                if abs(z - face_z[f]) <= gate:
                    lab = f
        if lab == -1:
            cn = min(max(np.rint((x - x0 - block / 2) / px), 0.0), nc - 1.0)
            rn = min(max(np.rint((y - y0 - block / 2) / py), 0.0), nr - 1.0)
            dx = abs(x - (x0 + cn * px + block / 2)) - block / 2
            dy = abs(y - (y0 + rn * py + block / 2)) - block / 2
            if (
                max(dx, dy) > margin
                and x >= margin
                and x <= plate_x - margin
                and y >= margin
                and y <= plate_y - margin
                and abs(z - plate_z) <= gate
            ):
                lab = -2
        labels[i] = lab
        if lab >= 0:
            if counts[lab] == 0:
                ref[lab, 0] = a
                ref[lab, 1] = b
                ref[lab, 2] = c
            counts[lab] += 1
            d0 = a - ref[lab, 0]
            d1 = b - ref[lab, 1]
            d2 = c - ref[lab, 2]
            add_moments(lab, d0, d1, d2, z, sd, sz, s2)
        elif lab == -2:
            n_plate += 1
            plate_sz[0] += z
    return n_plate


def label_footprint(
    p, t, x0, y0, px, py, block, nr, nc, face_z, plate_z, plate_x, plate_y, margin, gate,
    labels, zout, counts, ref, sd, sz, s2, plate_sz,
):  # fmt: skip
    """Transform + footprint label + board z of every point and the face statistics' moments
    (:func:`metrology.faces.fused_footprint_kernel` documents the arguments). One thread: row
    blocks on both cores of this shared machine measured slower than one (1.4x under load)."""
    return label_range(
        p, t, x0, y0, px, py, block, nr, nc, face_z, plate_z, plate_x, plate_y, margin, gate, labels, zout,
        counts, ref, sd, sz, s2, plate_sz, 0, p.shape[0],
    )  # fmt: skip
