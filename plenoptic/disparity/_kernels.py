"""numba kernels of the virtual-depth estimator (private; see :mod:`plenoptic.disparity.estimate`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from plenoptic.disparity.codes import CENSUS, NCC, SAD  # the public dispatch table maps names to these


@njit(cache=True, inline="always")
def _bilinear(img, x, y):
    h, w = img.shape
    ix = int(math.floor(x))
    iy = int(math.floor(y))
    if ix < 0 or iy < 0 or ix + 1 >= w or iy + 1 >= h:
        return np.nan
    ax = x - ix
    ay = y - iy
    return (1 - ay) * ((1 - ax) * img[iy, ix] + ax * img[iy, ix + 1]) + ay * (
        (1 - ax) * img[iy + 1, ix] + ax * img[iy + 1, ix + 1]
    )


@njit(cache=True)
def _cost(code, a, b, n):
    """Cost of two patches a, b (length n): 0 = identical. SAD/SSD on mean-normalised patches."""
    ma = 0.0
    mb = 0.0
    for k in range(n):
        ma += a[k]
        mb += b[k]
    ma /= n
    mb /= n
    if code == NCC:
        sab = 0.0
        saa = 0.0
        sbb = 0.0
        for k in range(n):
            da = a[k] - ma
            db = b[k] - mb
            sab += da * db
            saa += da * da
            sbb += db * db
        if saa <= 0 or sbb <= 0:
            return np.nan
        return 1.0 - sab / math.sqrt(saa * sbb)
    if code == CENSUS:
        # census against the patch mean: fraction of samples on different sides
        diff = 0
        for k in range(n):
            if (a[k] > ma) != (b[k] > mb):
                diff += 1
        return diff / n
    if ma <= 0 or mb <= 0:
        return np.nan
    s = 0.0
    for k in range(n):
        d = a[k] / ma - b[k] / mb
        s += abs(d) if code == SAD else d * d
    return s / n


@njit(cache=True)
def _parabola_min(curve, k):
    """Sub-sample offset (in samples) of the minimum at index k; 0 at the ends or with NaN neighbours."""
    if k <= 0 or k >= curve.shape[0] - 1:
        return 0.0
    a, b, c = curve[k - 1], curve[k], curve[k + 1]
    if not (np.isfinite(a) and np.isfinite(c)):
        return 0.0
    den = a - 2 * b + c
    if den <= 0:
        return 0.0
    return min(max(0.5 * (a - c) / den, -0.5), 0.5)


@njit(cache=True)
def _pair_curve(img, cx, cy, jx, jy, ex, ey, blen, zs, offs, code, radius_px, usable_px, kappa, a, b, out):
    """Cost of one pair at each z in zs (NaN where the shifted patches leave the micro images)."""
    ns = offs.shape[0]
    used = False
    for q in range(zs.shape[0]):
        out[q] = np.nan
        par = blen * (zs[q] + kappa)  # seed 001 eq. 2.7 with the pupil offset: p = d (1/v + B/D)
        if par < 0 or 0.5 * par + radius_px > usable_px:
            continue  # the shifted patches would leave their micro images
        good = True
        for k in range(ns):
            va = _bilinear(img, cx + 0.5 * par * ex + offs[k, 0], cy + 0.5 * par * ey + offs[k, 1])
            vb = _bilinear(img, jx - 0.5 * par * ex + offs[k, 0], jy - 0.5 * par * ey + offs[k, 1])
            if not (np.isfinite(va) and np.isfinite(vb)):
                good = False
                break
            a[k] = va
            b[k] = vb
        if good:
            out[q] = _cost(code, a, b, ns)
            used = True
    return used


@njit(cache=True)
def _aggregate(curves, wts, rows, n_rows, need_all, min_pairs, agg):
    """Weighted mean over the given pair rows at each z; the index of the minimum (-1 if none)."""
    kbest = -1
    for q in range(agg.shape[0]):
        sw = 0.0
        sc = 0.0
        cnt = 0
        for r in range(n_rows):
            c = curves[rows[r], q]
            if np.isfinite(c):
                sw += wts[rows[r]]
                sc += wts[rows[r]] * c
                cnt += 1
        agg[q] = np.nan
        if cnt >= min_pairs and sw > 0 and (not need_all or cnt == n_rows):
            agg[q] = sc / sw
            if kbest < 0 or agg[q] < agg[kbest]:
                kbest = q
    return kbest


@njit(parallel=True, cache=True)
def estimate_kernel(
    img, centres, types, nbr, base_dir, base_len, n_near, zc, n_fine, offs, code, radius_px, usable_px, kappa,
    ranges, focus_weight, min_contrast, min_level, max_cost, consistency_px, min_consistent, min_pairs,
    out_z, out_conf, out_sigma_px, out_npairs, out_reason, out_cost,
):  # fmt: skip
    """Per lens: coarse search with the nearest neighbours, fine search with every pair that fits.

    nbr (N, P): neighbour lens index per pair (-1 none), pairs sorted by baseline, the first n_near
    the nearest; base_dir (P, 2) unit vectors i -> j; base_len (P,) lens-centre distances (px);
    zc: coarse grid of z = 1/v; offs (S, 2) patch offsets; ranges (T, 2) depth range per type.
    Reasons: 0 ok, 1 textureless, 2 inconsistent, 3 out of range, 4 too few neighbours.
    """
    n_lens = centres.shape[0]
    n_pair = nbr.shape[1]
    nz = zc.shape[0]
    ns = offs.shape[0]
    dzc = zc[1] - zc[0]
    for i in prange(n_lens):
        out_z[i] = np.nan
        out_conf[i] = 0.0
        out_sigma_px[i] = np.nan
        out_npairs[i] = 0
        out_cost[i] = np.nan
        cx, cy = centres[i, 0], centres[i, 1]
        a = np.empty(ns)
        b = np.empty(ns)
        s1 = 0.0
        s2 = 0.0
        ok = True
        for k in range(ns):
            v = _bilinear(img, cx + offs[k, 0], cy + offs[k, 1])
            if not np.isfinite(v):
                ok = False
                break
            s1 += v
            s2 += v * v
        if not ok:
            out_reason[i] = 4
            continue
        mean = s1 / ns
        std = math.sqrt(max(s2 / ns - mean * mean, 0.0))
        if mean <= min_level or std < min_contrast * mean:
            out_reason[i] = 1
            continue
        # stage 1: nearest neighbours over the whole range (coarse grid)
        curves = np.full((n_pair, nz), np.nan)
        wts = np.ones(n_pair)
        rows = np.empty(n_pair, dtype=np.int64)
        nr = 0
        for p in range(n_near):
            j = nbr[i, p]
            if j >= 0 and _pair_curve(img, cx, cy, centres[j, 0], centres[j, 1], base_dir[p, 0], base_dir[p, 1],
                                      base_len[p], zc, offs, code, radius_px, usable_px, kappa, a, b, curves[p]):  # fmt: skip
                rows[nr] = p
                nr += 1
        if nr < min_pairs:
            out_reason[i] = 4
            continue
        agg = np.empty(nz)
        kc = _aggregate(curves, wts, rows, nr, False, min_pairs, agg)
        if kc < 0:
            out_reason[i] = 4
            continue
        if kc == 0 or kc == nz - 1:
            out_reason[i] = 3
            out_cost[i] = agg[kc]
            continue
        z0 = zc[kc] + _parabola_min(agg, kc) * dzc
        # stage 2: fine grid around z0 with every pair whose patches fit there; lens types in focus at
        # v0 weigh 1, the others focus_weight (the lens-type selection)
        zf = np.empty(n_fine)
        for q in range(n_fine):
            zf[q] = z0 - 1.5 * dzc + 3.0 * dzc * q / (n_fine - 1)
        fine = np.full((n_pair, n_fine), np.nan)
        v0 = 1.0 / z0
        ti = types[i]
        fi = ranges[ti, 0] <= v0 <= ranges[ti, 1]
        nr = 0
        for p in range(n_pair):
            j = nbr[i, p]
            if j < 0 or 0.5 * base_len[p] * (zf[n_fine - 1] + kappa) + radius_px > usable_px:
                continue
            if _pair_curve(img, cx, cy, centres[j, 0], centres[j, 1], base_dir[p, 0], base_dir[p, 1],
                           base_len[p], zf, offs, code, radius_px, usable_px, kappa, a, b, fine[p]):  # fmt: skip
                tj = types[j]
                fj = ranges[tj, 0] <= v0 <= ranges[tj, 1]
                wts[p] = (1.0 if fi else focus_weight) * (1.0 if fj else focus_weight)
                rows[nr] = p
                nr += 1
        aggf = np.empty(n_fine)
        kf = _aggregate(fine, wts, rows, nr, True, min_pairs, aggf)
        if kf < 0:
            out_reason[i] = 4
            continue
        dzf = zf[1] - zf[0]
        zbest = zf[kf] + _parabola_min(aggf, kf) * dzf
        out_cost[i] = aggf[kf]
        out_npairs[i] = nr
        # consistency: each pair's own minimum against the aggregate, as parallax residuals (px)
        res = np.empty(nr)
        for r in range(nr):
            p = rows[r]
            kb = 0
            for q in range(n_fine):
                if fine[p, q] < fine[p, kb]:
                    kb = q
            res[r] = base_len[p] * (zf[kb] + _parabola_min(fine[p], kb) * dzf - zbest)
        inside = 0
        for r in range(nr):
            if abs(res[r]) <= consistency_px:
                inside += 1
        frac = inside / nr
        r2 = np.sort(np.abs(res))
        med = r2[nr // 2] if nr % 2 == 1 else 0.5 * (r2[nr // 2 - 1] + r2[nr // 2])
        out_sigma_px[i] = 1.4826 * med  # robust spread: the estimator's own parallax-noise figure
        out_conf[i] = frac * max(0.0, 1.0 - out_cost[i] / max_cost)
        if frac < min_consistent or out_cost[i] > max_cost:
            out_reason[i] = 2
            continue
        out_z[i] = zbest
        out_reason[i] = 0


@njit(parallel=True, cache=True)
def total_focus_kernel(
    img, lens_xy, mi_xy, v, conf, lookup, lk_off, basis_inv, off, nbr, radius, step, r0, c0, out_v, out_i
):
    """Virtual-depth map and total-focus image on the sensor grid (every ``step`` px).

    ``out_v[r, c]`` is output grid pixel ``(r0 + r, c0 + c)``: the caller passes only the block that
    lenses with a depth can reach.

    Output pixel X (px) is the virtual image's lateral position; lens j with virtual depth v_j shows it
    at u = c_j + (X − c_j) / v_j (pinhole through the lens centre c_j); lenses whose micro image
    (radius ``radius`` about its centre m_j) contains u contribute, weighted by confidence and by
    (1 − (r/radius)²) so seams between micro images fade.
    """
    ho, wo = out_v.shape
    nl0, nl1 = lookup.shape
    for r in prange(ho):
        for c in range(wo):
            x = (c0 + c) * step
            y = (r0 + r) * step
            qx = basis_inv[0, 0] * (x - off[0]) + basis_inv[0, 1] * (y - off[1])
            qy = basis_inv[1, 0] * (x - off[0]) + basis_inv[1, 1] * (y - off[1])
            i0 = int(math.floor(qx + 0.5))
            j0 = int(math.floor(qy + 0.5))
            sw = 0.0
            sv = 0.0
            si = 0.0
            for m in range(nbr.shape[0]):
                li = i0 + nbr[m, 0] - lk_off[0]
                lj = j0 + nbr[m, 1] - lk_off[1]
                if li < 0 or lj < 0 or li >= nl0 or lj >= nl1:
                    continue
                k = lookup[li, lj]
                if k < 0 or not np.isfinite(v[k]):
                    continue
                ux = lens_xy[k, 0] + (x - lens_xy[k, 0]) / v[k]
                uy = lens_xy[k, 1] + (y - lens_xy[k, 1]) / v[k]
                rr = ((ux - mi_xy[k, 0]) ** 2 + (uy - mi_xy[k, 1]) ** 2) / (radius * radius)
                if rr >= 1.0:
                    continue
                val = _bilinear(img, ux, uy)
                if not np.isfinite(val):
                    continue
                w = (1.0 - rr) * max(conf[k], 1e-3)
                sw += w
                sv += w * v[k]
                si += w * val
            if sw > 0:
                out_v[r, c] = sv / sw
                out_i[r, c] = si / sw
            else:
                out_v[r, c] = np.nan
                out_i[r, c] = np.nan


@njit(parallel=True, cache=True)
def radial_bins(h, w, basis, basis_inv, off, bin_px, out):
    """Index of the radius bin (distance to the nearest micro-image centre / bin_px) of every pixel."""
    for r in prange(h):
        for c in range(w):
            qx = basis_inv[0, 0] * (c - off[0]) + basis_inv[0, 1] * (r - off[1])
            qy = basis_inv[1, 0] * (c - off[0]) + basis_inv[1, 1] * (r - off[1])
            fi = math.floor(qx)
            fj = math.floor(qy)
            best = 1e300
            for di in range(2):
                for dj in range(2):
                    ex = off[0] + basis[0, 0] * (fi + di) + basis[0, 1] * (fj + dj) - c
                    ey = off[1] + basis[1, 0] * (fi + di) + basis[1, 1] * (fj + dj) - r
                    best = min(best, ex * ex + ey * ey)
            out[r, c] = int(math.sqrt(best) / bin_px)
