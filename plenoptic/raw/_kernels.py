"""numba kernels of the ray tracer (private; :mod:`plenoptic.raw.tracer` is the public face).

float64 throughout. Random numbers come from a counter-based hash (splitmix64 of seed, pixel and
ray index), so an image is the same for the same seed whatever the thread scheduling.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

_GOLDEN = 0.6180339887498949
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_K = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True, inline="always")
def _mix(z):
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def _u01(seed, a, b):
    z = _mix(seed ^ _mix(np.uint64(a) * _K + np.uint64(b)))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def lens_type(i, j, lat, cell, toffs):
    """Type index of lattice lens (i, j); -1 if none (see plenoptic.mla.geometry)."""
    px = i * lat[0, 0] + j * lat[0, 1]
    py = i * lat[1, 0] + j * lat[1, 1]
    for k in range(toffs.shape[0]):
        rx = (px - toffs[k, 0]) % cell[0]
        ry = (py - toffs[k, 1]) % cell[1]
        corner = min(rx, cell[0] - rx) < 1e-6 and min(ry, cell[1] - ry) < 1e-6
        centre = abs(rx - 0.5 * cell[0]) < 1e-6 and abs(ry - 0.5 * cell[1]) < 1e-6
        if corner or centre:
            return k
    return -1


@njit(cache=True, inline="always")
def _texture(tex, u, v, u0, v0, texel):
    h, w = tex.shape
    fx = (u - u0) / texel - 0.5
    fy = (v - v0) / texel - 0.5
    ix = int(math.floor(fx))
    iy = int(math.floor(fy))
    ax = fx - ix
    ay = fy - iy
    x0 = min(max(ix, 0), w - 1)
    x1 = min(max(ix + 1, 0), w - 1)
    y0 = min(max(iy, 0), h - 1)
    y1 = min(max(iy + 1, 0), h - 1)
    return (1 - ay) * ((1 - ax) * tex[y0, x0] + ax * tex[y0, x1]) + ay * ((1 - ax) * tex[y1, x0] + ax * tex[y1, x1])


@njit(cache=True, inline="always")
def hit_heightfield(ox, oy, oz, dx, dy, dz, heights, gx0, gy0, gsx, gsy, hmax, floor):
    """First hit of a ray with the height field: (t, kind) — kind 0 top, 1 x-wall, 2 y-wall, -1 miss.

    The columns stand on ``z = floor``: a ray that reaches the field's footprint only below it passes
    under the object (without a floor the outer walls went down for ever, and a ray passing beside a
    small plate hit its wall several mm deep, where the wall texture ``(x + z, y)`` shows the top's
    texture from the middle of the plate: a circle-grid dot on the axis lit the rim of the on-axis
    micro image).
    """
    ny, nx = heights.shape
    tmin, tmax = 0.0, 1e300
    kind = 0
    lo = (gx0, gy0)
    hi = (gx0 + nx * gsx, gy0 + ny * gsy)
    o = (ox, oy)
    d = (dx, dy)
    for a in range(2):
        if abs(d[a]) < 1e-300:
            if o[a] < lo[a] or o[a] > hi[a]:
                return -1.0, -1
        else:
            ta = (lo[a] - o[a]) / d[a]
            tb = (hi[a] - o[a]) / d[a]
            if ta > tb:
                ta, tb = tb, ta
            if ta > tmin:
                tmin = ta
                kind = a + 1
            tmax = min(tmax, tb)
    if tmin > tmax:
        return -1.0, -1
    if oz > hmax:
        if dz >= 0:
            return -1.0, -1
        ttop = (hmax - oz) / dz
        if ttop > tmin:
            tmin = ttop
            kind = 0
        if tmin > tmax:
            return -1.0, -1
    if oz + tmin * dz < floor:
        return -1.0, -1
    t = tmin
    px = ox + t * dx
    py = oy + t * dy
    ix = min(max(int(math.floor((px - gx0) / gsx)), 0), nx - 1)
    iy = min(max(int(math.floor((py - gy0) / gsy)), 0), ny - 1)
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    tnx = (gx0 + (ix + (1 if sx > 0 else 0)) * gsx - ox) / dx if dx != 0 else 1e300
    tny = (gy0 + (iy + (1 if sy > 0 else 0)) * gsy - oy) / dy if dy != 0 else 1e300
    tdx = gsx / abs(dx) if dx != 0 else 1e300
    tdy = gsy / abs(dy) if dy != 0 else 1e300
    for _ in range(nx + ny + 2):
        h = heights[iy, ix]
        if oz + t * dz <= h + 1e-12:
            return t, kind
        texit = min(tnx, tny, tmax)
        if dz < 0:
            th = (h - oz) / dz
            if th <= texit:
                return th, 0
        if texit >= tmax:
            return -1.0, -1
        if tnx < tny:
            ix += sx
            t = tnx
            tnx += tdx
            kind = 1
        else:
            iy += sy
            t = tny
            tny += tdy
            kind = 2
        if ix < 0 or ix >= nx or iy < 0 or iy >= ny:
            return -1.0, -1
    return -1.0, -1


@njit(cache=True, inline="always")  # a call with 13 arguments per ray cost ~9 %
def _scene(ox, oy, oz, dx, dy, dz, rot, trans, heights, grid, hmax, tex, texgeo):
    """Camera-frame ray -> (t, reflectance) at its first hit of the textured height field; t < 0: miss."""
    so_x = rot[0, 0] * (ox - trans[0]) + rot[1, 0] * (oy - trans[1]) + rot[2, 0] * (oz - trans[2])
    so_y = rot[0, 1] * (ox - trans[0]) + rot[1, 1] * (oy - trans[1]) + rot[2, 1] * (oz - trans[2])
    so_z = rot[0, 2] * (ox - trans[0]) + rot[1, 2] * (oy - trans[1]) + rot[2, 2] * (oz - trans[2])
    sd_x = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
    sd_y = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
    sd_z = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
    t, kind = hit_heightfield(
        so_x, so_y, so_z, sd_x, sd_y, sd_z, heights, grid[0], grid[1], grid[2], grid[3], hmax, grid[4]
    )
    if kind < 0:
        return -1.0, 0.0
    hx = so_x + t * sd_x
    hy = so_y + t * sd_y
    hz = so_z + t * sd_z
    if kind == 0:
        return t, _texture(tex, hx, hy, texgeo[0], texgeo[1], texgeo[2])
    if kind == 1:
        return t, _texture(tex, hx + hz, hy, texgeo[0], texgeo[1], texgeo[2])
    return t, _texture(tex, hx, hy + hz, texgeo[0], texgeo[1], texgeo[2])


@njit(cache=True)
def type_table(i0, j0, lat, cell, toffs, out):
    """``out[a, b]`` = :func:`lens_type` of lattice lens ``(i0 + a, j0 + b)``: one evaluation per lens
    instead of one per pixel and sampled lens (its six float modulos were 40 % of the render time)."""
    for a in range(out.shape[0]):
        for b in range(out.shape[1]):
            out[a, b] = lens_type(float(i0 + a), float(j0 + b), lat, cell, toffs)


@njit(cache=True, inline="always")
def _type_of(li, lj, ttab, t0, lat, cell, toffs):
    a = int(li) - t0[0]
    b = int(lj) - t0[1]
    if 0 <= a < ttab.shape[0] and 0 <= b < ttab.shape[1]:
        return ttab[a, b]
    return lens_type(li, lj, lat, cell, toffs)  # outside the table (never for the tracer's own window)


@njit(cache=True)
def _own_lens(xs, ys, ppx, ppy, kappa, basis, basis_inv, mla_off):
    """Lattice indices (float) of the lens whose micro image (centre scaled by 1 + B/D, eq. 19) is nearest."""
    xl = ppx + (xs - ppx) / kappa
    yl = ppy + (ys - ppy) / kappa
    qx = basis_inv[0, 0] * (xl - mla_off[0]) + basis_inv[0, 1] * (yl - mla_off[1])
    qy = basis_inv[1, 0] * (xl - mla_off[0]) + basis_inv[1, 1] * (yl - mla_off[1])
    fi, fj = math.floor(qx), math.floor(qy)
    bi, bj, bd = 0.0, 0.0, 1e300
    for di in range(2):
        for dj in range(2):
            ci = fi + di
            cj = fj + dj
            ex = mla_off[0] + basis[0, 0] * ci + basis[0, 1] * cj - xl
            ey = mla_off[1] + basis[1, 0] * ci + basis[1, 1] * cj - yl
            if ex * ex + ey * ey < bd:
                bd = ex * ex + ey * ey
                bi, bj = ci, cj
    return bi, bj


# arcp: divisions by the loop's constants (B, f, F, strata counts) become multiplications by their
# reciprocals; contract: fused multiply-adds. Together ~15 % faster; irradiance changes by < 1e-12
# relative except where a ray grazes a stop or a cell edge (measured in benchmarks/bench_raw.py)
@njit(parallel=True, cache=True, fastmath={"arcp", "contract"})
def render_kernel(
    win, nrays, seed, cam, basis, basis_inv, mla_off, lat, cell, toffs, ttab, t0, tfocal, nbr,
    rot, trans, heights, grid, hmax, tex, texgeo, background, illum,
    out_e, out_v, out_p, want_truth,
):  # fmt: skip
    """Relative irradiance (and truth) of every pixel of the window ``win = (x0, y0, w, h)``.

    ``cam = (pix, ppx, ppy, B, D, Rp2, rim_w, rim_R2, b0, F, h12, R_lens)`` (rim_w < 0: no rim);
    ``grid = (gx0, gy0, gsx, gsy, floor)``; ``texgeo = (u0, v0, texel)``. ``nbr`` (M, 2) are the lattice
    offsets of the lenses whose apertures are sampled besides the pixel's own (crosstalk);
    ``ttab[a, b]`` is the type of lens ``t0 + (a, b)`` (:func:`type_table`, covering the window).
    Rows are independent (each pixel's rays come from the hash of seed, pixel and ray), so any
    scheduling of the rows over threads gives the same image.
    """
    x0, y0, w, h = win[0], win[1], win[2], win[3]
    pix, ppx, ppy, bb, dd, rp2, rim_w, rim_r2, b0, ff, _h12, rl = (  # H1H2 only moves the origin
        cam[0], cam[1], cam[2], cam[3], cam[4], cam[5], cam[6], cam[7], cam[8], cam[9], cam[10], cam[11]
    )  # fmt: skip
    rp = math.sqrt(rp2)
    nside = max(int(math.sqrt(nrays)), 1)
    nrow = (nrays + nside - 1) // nside
    useed = np.uint64(seed)
    mult = 5
    while math.gcd(mult, nrays) != 1:
        mult += 2
    gold = np.empty(nrays)  # the Vogel spiral's angles of the aperture strata, once (a float modulo each)
    for a in range(nrays):
        gold[a] = (a * _GOLDEN) % 1.0
    for r in prange(h):
        for c in range(w):
            xs = float(x0 + c)
            ys = float(y0 + r)
            pidx = (y0 + r) * 1000003 + (x0 + c)
            bi, bj = _own_lens(xs, ys, ppx, ppy, 1.0 + bb / dd, basis, basis_inv, mla_off)
            acc = 0.0
            wsum = 0.0
            vsum = 0.0
            p0 = 0.0
            p1 = 0.0
            p2 = 0.0
            poff = int(_u01(useed, pidx, 1 << 40) * nrays)
            smx = (xs - ppx) * pix
            smy = (ys - ppy) * pix
            for m in range(nbr.shape[0] + 1):
                li = bi + (0.0 if m == 0 else float(nbr[m - 1, 0]))
                lj = bj + (0.0 if m == 0 else float(nbr[m - 1, 1]))
                k = _type_of(li, lj, ttab, t0, lat, cell, toffs)
                if k < 0:
                    continue
                f = tfocal[k]
                cx = (mla_off[0] + basis[0, 0] * li + basis[0, 1] * lj - ppx) * pix
                cy = (mla_off[1] + basis[1, 0] * li + basis[1, 1] * lj - ppy) * pix
                # bundle of this pixel through this lens at the pupil: centre and radius (quick reject)
                bx = cx + dd * (cx - smx) / bb
                by = cy + dd * (cy - smy) / bb
                brad = rl * abs(1.0 + dd / bb - dd / f) + 0.75 * pix * dd / bb
                if math.sqrt(bx * bx + by * by) > rp + brad:
                    continue
                for n in range(nrays):
                    ray = m * nrays + n
                    u1 = _u01(useed, pidx, 4 * ray)
                    u2 = _u01(useed, pidx, 4 * ray + 1)
                    u3 = _u01(useed, pidx, 4 * ray + 2)
                    u4 = _u01(useed, pidx, 4 * ray + 3)
                    sxp = smx + ((n % nside + u1) / nside - 0.5) * pix
                    syp = smy + (((n // nside) % nrow + u2) / nrow - 0.5) * pix
                    a_idx = (n * mult + poff + m) % nrays  # aperture strata permuted against pixel strata
                    rad = rl * math.sqrt((a_idx + u3) / nrays)
                    ang = 2.0 * math.pi * (gold[a_idx] + u4 / nrays)
                    px_ = cx + rad * math.cos(ang)
                    py_ = cy + rad * math.sin(ang)
                    tx = (px_ - sxp) / bb - (px_ - cx) / f  # micro lens: tangent form of the thin lens
                    ty = (py_ - syp) / bb - (py_ - cy) / f
                    qx_ = px_ + dd * tx
                    qy_ = py_ + dd * ty
                    if qx_ * qx_ + qy_ * qy_ > rp2:
                        continue  # exit pupil
                    if rim_w >= 0:
                        rx = px_ + rim_w * tx
                        ry = py_ + rim_w * ty
                        if rx * rx + ry * ry > rim_r2:
                            continue  # rim stop
                    hx = px_ + b0 * tx
                    hy = py_ + b0 * ty
                    tox = tx - hx / ff  # main lens at H2 -> H1 (unit magnification between them)
                    toy = ty - hy / ff
                    wgt = 1.0 / (1.0 + tox * tox + toy * toy) ** 2  # cos^4 of the object-side angle
                    # camera frame: origin H1, the read-out's inversion undone
                    ox, oy, oz = -hx, -hy, 0.0
                    dx, dy, dz = -tox, -toy, 1.0
                    t, val = _scene(ox, oy, oz, dx, dy, dz, rot, trans, heights, grid, hmax, tex, texgeo)
                    if t < 0:
                        acc += wgt * background
                        continue
                    acc += wgt * val
                    if want_truth:
                        zc = oz + t * dz
                        wsum += wgt
                        b_img = ff * zc / (zc - ff)
                        vsum += wgt * (b_img - b0) / bb
                        p0 += wgt * (ox + t * dx)
                        p1 += wgt * (oy + t * dy)
                        p2 += wgt * zc
            out_e[r, c] = illum * acc / nrays
            if want_truth:
                if wsum > 0:
                    out_v[r, c] = vsum / wsum
                    out_p[r, c, 0] = p0 / wsum
                    out_p[r, c, 1] = p1 / wsum
                    out_p[r, c, 2] = p2 / wsum
                else:
                    out_v[r, c] = np.nan
                    out_p[r, c, 0] = np.nan
                    out_p[r, c, 1] = np.nan
                    out_p[r, c, 2] = np.nan
