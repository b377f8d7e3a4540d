"""Certified minimum-zone (ISO 1101 / Chebyshev) flatness at the cost of a few passes.

The minimum zone of a point set is the thinnest slab between two parallel planes that holds
every point. Its width is attained with four *support points* on the slab's faces (three on one
face and one on the other, or two and two), so only extreme points matter. The solver here:

1. takes a few candidates per face: the highest and lowest residual in each cell of an 8 × 8
   grid over the face in the frame of a prior (least-squares) plane;
2. solves the linear program ``min t  s.t.  c <= z_i - a x_i - b y_i <= c + t`` on the
   candidates only (scipy HiGHS; every face of a board in **one** block-diagonal LP call);
3. checks the points in the direction of that zone — one pass over **all** points (numba), or,
   given the statistics' :class:`CandidatePools`, only the points the pools hold, with a proof
   afterwards that every other point stays inside the final zone (else the face takes full
   passes): the true width in that direction (so the returned zone holds every point), the
   points that violate the candidates' zone, and the 8 highest and 8 lowest points;
4. adds the violators (and rotates the frame to the zone's normal) and repeats until no point
   violates — then the LP over the candidates, whose every added constraint is satisfied, is
   optimal for the full set: a relaxation (fewer constraints) has an optimum ≤ the full
   problem's, and a solution feasible for the full problem makes them equal;
5. certifies the result over all points (below).

Certificate (a lower bound on the true minimum width, from all points)
----------------------------------------------------------------------
Two bounds, the larger is reported; each holds for every zone, whatever the LP did.

*Subset bound.* Removing points can only make a zone thinner, so the minimum width of ANY
subset is a lower bound for the whole set. The subset is the 8 highest and 8 lowest points of
the last full pass along the zone's normal; its minimum width is found exactly by trying every
normal orthogonal to two of its difference vectors (a finite set's minimum width is attained at
an antipodal facet-vertex or edge-edge pair of its hull, i.e. along such a normal).

*Slope bound.* Write any normal as ``(-s, 1) / sqrt(1 + r^2)``, ``r = |s|``, in the zone's frame,
so the width along it is ``w(s) = t(s) / sqrt(1 + r^2)`` with ``t(s) = max_i (z_i - s·x_i) -
min_j (z_j - s·x_j)``. With t0 the width found, U / L the points within ε of the top / bottom
face, ``κ = min_{|d|=1} max_{i in U, j in L} d·(x_j - x_i)`` (the distance from the origin to the
boundary of the hull of the differences ``x_j - x_i``; positive when the 3 + 1 point lies in the
triangle or the 2 + 2 segments cross) and W the smallest in-plane width of any points of the
set: ``t(s) >= t0 - 2ε + r κ`` and ``t(s) >= r W - t0`` for every s. Hence for every ρ > 0 every
zone is at least ``min(t0 - 2ε, (t0 - 2ε + ρκ) / sqrt(1 + ρ²), (ρW - t0) / sqrt(1 + ρ²))`` wide
(the first expression is unimodal in r, the second increasing), and the best ρ and ε of a grid
are taken. Normals parallel to the plane are the limit r → ∞.

The result is ``certified`` when the width found minus the bound is within the tolerance;
``lower_bound_mm`` is reported either way. The width returned is always that of a zone holding
every point (measured over all of them), so it is never below the true minimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "CandidatePools",
    "MinimumZone",
    "MinimumZoneError",
    "exact_minimum_width",
    "local_frame",
    "minimum_zone",
    "minimum_zone_labelled",
]

_CELLS = 8  # the 8 x 8 grid of initial candidates
_K_VIOL = 64  # violators kept per face and round (the worst two always among them)
_K_NEAR = 8  # highest and lowest points kept per face and pass (the certificate's subset)


class MinimumZoneError(ValueError):
    """The minimum-zone problem cannot be solved as asked (bad input or a failed LP)."""


@dataclass(frozen=True)
class MinimumZone:
    """A minimum-zone flatness result with its certificate.

    Attributes
    ----------
    width_mm : float
        Width of a zone (two parallel planes) holding every point, mm; never below the true
        minimum.
    lower_bound_mm : float
        Certified lower bound on the true minimum width (module docstring), mm.
    certified : bool
        ``width_mm - lower_bound_mm <= tolerance_mm``.
    tolerance_mm : float
        The tolerance the certificate was asked to reach, mm.
    normal : ndarray, shape (3,)
        Unit normal of the zone, in the coordinates of the input.
    rounds : int
        LP rounds, each followed by a check of the points (a pass over all of them, or over the
        candidate pools of :func:`minimum_zone_labelled`).
    n_candidates : int
        Points the last LP was solved on.
    """

    width_mm: float
    lower_bound_mm: float
    certified: bool
    tolerance_mm: float
    normal: np.ndarray
    rounds: int
    n_candidates: int


@dataclass(frozen=True)
class CandidatePools:
    """What the statistics' one grouped pass keeps for the minimum zones (:mod:`metrology.stats`).

    In the frame of each face's least-squares plane (``origin``, rows of ``axes``: u, v, normal),
    the points are binned in cells of the in-plane coordinates; every cell keeps its highest and
    lowest residual and the points within ``band_mm`` of them. A point left out of its cell's
    pools lies more than ``band_mm`` inside the cell's extremes, which bounds how high (low) it
    can reach along any other normal: :func:`minimum_zone_labelled` checks the zone it finds
    against these bounds and takes full passes for a face whose zone they do not clear.

    Attributes
    ----------
    indices : dict of int to ndarray of int64
        Per face, the sorted point indices of its pools and cell extremes.
    origin : ndarray, shape (F, 3)
        Point the residuals were measured from, per face (camera frame, mm).
    axes : ndarray, shape (F, 3, 3)
        Rows u, v, normal of each face's least-squares frame.
    cell_hi_mm, cell_lo_mm : ndarray, shape (F, C)
        Highest and lowest residual per cell (NaN for an empty cell).
    cell_u_mm, cell_v_mm : ndarray, shape (F, C, 2)
        In-plane box (low, high) of the points of every cell, mm.
    band_mm : ndarray, shape (F,)
        Depth of the pools below (above) each cell's extreme, mm.
    usable : ndarray of bool, shape (F,)
        False where a face's pools outgrew their capacity (that face takes full passes).
    """

    indices: dict
    origin: np.ndarray
    axes: np.ndarray
    cell_hi_mm: np.ndarray
    cell_lo_mm: np.ndarray
    cell_u_mm: np.ndarray
    cell_v_mm: np.ndarray
    band_mm: np.ndarray
    usable: np.ndarray


def local_frame(normal: np.ndarray) -> np.ndarray:
    """A right-handed orthonormal frame whose third axis is ``normal``.

    Parameters
    ----------
    normal : ndarray, shape (3,)
        Any non-zero vector (normalised here).

    Returns
    -------
    ndarray, shape (3, 3)
        Rows u, v, n with ``u × v = n``; ``frame @ p`` gives p's coordinates in that frame.
    """
    n = normal / np.linalg.norm(normal)
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(a, n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return np.stack([u, v, n])


def _hull2d(pts: np.ndarray) -> np.ndarray:
    """Vertices (k, 2) of the 2-D convex hull, counter-clockwise (monotone chain)."""
    pts = np.unique(np.asarray(pts, dtype=np.float64), axis=0)
    if pts.shape[0] <= 2:
        return pts

    def half(seq):
        out: list = []
        for q in seq:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (q[1] - ay) - (by - ay) * (q[0] - ax) > 0:
                    break
                out.pop()
            out.append((q[0], q[1]))
        return out

    seq = pts[np.lexsort((pts[:, 1], pts[:, 0]))].tolist()
    lower, upper = half(seq), half(seq[::-1])
    return np.asarray(lower[:-1] + upper[:-1])


def _edges(hull: np.ndarray):
    a, b = hull, np.roll(hull, -1, axis=0)
    e = b - a
    return a, e / np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-300)[:, None]


def _kappa(xy_upper: np.ndarray, xy_lower: np.ndarray) -> float:
    """Distance from the origin to the boundary of conv{x_j - x_i} (i upper, j lower); 0 if outside."""
    hu, hl = _hull2d(xy_upper), _hull2d(xy_lower)
    k = _hull2d((hl[:, None, :] - hu[None, :, :]).reshape(-1, 2))
    if k.shape[0] < 3:
        return 0.0
    a, e = _edges(k)
    dist = e[:, 0] * (-a[:, 1]) - e[:, 1] * (-a[:, 0])  # > 0: origin left of the ccw edge
    return float(max(0.0, dist.min()))


def _min_width_2d(xy: np.ndarray) -> float:
    """Exact smallest width of a 2-D point set (attained normal to an edge of its hull)."""
    h = _hull2d(xy)
    if h.shape[0] < 3:
        return 0.0
    a, e = _edges(h)
    d = np.abs(e[:, None, 0] * (h[None, :, 1] - a[:, None, 1]) - e[:, None, 1] * (h[None, :, 0] - a[:, None, 0]))
    return float(d.max(axis=1).min())


def _slope_bound(up: np.ndarray, lw: np.ndarray, spread_w: float, zmax: float, zmin: float, tol: float) -> float:
    """The slope bound of the module docstring, best over a grid of ε and ρ."""
    t0 = zmax - zmin
    rho = np.logspace(-6, 4, 241)
    root = np.sqrt(1.0 + rho * rho)
    f2 = (rho * spread_w - t0) / root
    best = 0.0
    eps = max(1e-13 * max(float(np.abs(up[:, :2]).max()), 1.0), 1e-4 * tol)
    while eps <= 0.5 * tol * (1 + 1e-12):
        su, sl = up[up[:, 2] >= zmax - eps], lw[lw[:, 2] <= zmin + eps]
        if su.shape[0] and sl.shape[0]:
            kappa, a = _kappa(su[:, :2], sl[:, :2]), t0 - 2.0 * eps
            if kappa >= a:
                lb = a  # (a + κ r) / sqrt(1 + r²) >= min(a, κ) = a for every r
            else:
                lb = float(np.max(np.minimum(np.minimum(a, (a + kappa * rho) / root), f2)))
            best = max(best, lb)
        eps *= 4.0
    return best


def exact_minimum_width(points) -> float:
    """Exact minimum width (mm) of a small point set by enumeration (for up to ~20 points).

    The minimum width of a finite set is attained along a normal orthogonal to two of its
    difference vectors; every such normal is tried. Used for the certificate and in tests.

    Parameters
    ----------
    points : array_like, shape (m, 3)

    Returns
    -------
    float
        0 for fewer than 4 points or coplanar ones.
    """
    q = np.asarray(points, dtype=np.float64)
    q = q - q.mean(axis=0)
    m = q.shape[0]
    if m < 4:
        return 0.0
    i, j = np.triu_indices(m, 1)
    d = q[j] - q[i]
    a, b = np.triu_indices(d.shape[0], 1)
    n = np.cross(d[a], d[b])
    nn = np.linalg.norm(n, axis=1)
    scale = np.linalg.norm(d, axis=1).max()
    keep = nn > 1e-12 * scale * scale
    if not keep.any():
        return 0.0
    n = n[keep] / nn[keep, None]
    z = q @ n.T
    return float(max(0.0, (z.max(axis=0) - z.min(axis=0)).min()))


def _min_width(points: np.ndarray) -> float:
    """:func:`exact_minimum_width`, compiled when numba is there (the certificate's hot spot)."""
    try:
        from ._face_kernels import min_width_enumerated
    except ImportError:  # pragma: no cover - numba is optional
        return exact_minimum_width(points)
    return float(min_width_enumerated(np.ascontiguousarray(points, dtype=np.float64)))


def _lp_batch(blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> np.ndarray:
    """Solve the vertical minimum-width LP of every block in one HiGHS call; (B, 4) a, b, c, t.

    Block k holds scaled in-plane coordinates x, y and heights z (all O(1)); its variables are
    (a_k, b_k, c_k, t_k) and its constraints ``a x + b y + c <= z <= a x + b y + c + t``.
    The objective is the sum of the t_k, so each block reaches its own optimum.
    """
    from scipy.optimize import linprog
    from scipy.sparse import csr_matrix

    rows, cols, vals, rhs = [], [], [], []
    r0 = 0
    for k, (x, y, z) in enumerate(blocks):
        m = x.size
        v0 = 4 * k
        ridx = np.arange(r0, r0 + m)
        # a x + b y + c - 0 t <= z
        rows += [ridx, ridx, ridx]
        cols += [np.full(m, v0), np.full(m, v0 + 1), np.full(m, v0 + 2)]
        vals += [x, y, np.ones(m)]
        rhs.append(z)
        ridx = ridx + m
        # -a x - b y - c - t <= -z
        rows += [ridx] * 4
        cols += [np.full(m, v0), np.full(m, v0 + 1), np.full(m, v0 + 2), np.full(m, v0 + 3)]
        vals += [-x, -y, -np.ones(m), -np.ones(m)]
        rhs.append(-z)
        r0 += 2 * m
    nb = len(blocks)
    a_ub = csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r0, 4 * nb))
    cost = np.tile([0.0, 0.0, 0.0, 1.0], nb)
    bounds = [(None, None), (None, None), (None, None), (0, None)] * nb
    res = linprog(
        cost,
        A_ub=a_ub,
        b_ub=np.concatenate(rhs),
        bounds=bounds,
        method="highs",
        options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    )
    if res.status != 0:
        raise MinimumZoneError(f"minimum zone: the linear program failed ({res.message})")
    return res.x.reshape(nb, 4)


_KERNEL: list = []


def _zone_kernel():
    """numba kernel: one pass over the cloud for every active face (see :func:`_pass`)."""
    if _KERNEL:
        return _KERNEL[0]
    import numba

    from ._face_kernels import track_zone_point  # the certificate's per-point step, shared with pool_zone_pass

    @numba.njit(cache=True, nogil=True)
    def kernel(
        p, lab, active, centres, frames, lo, hi, tolv, inv_half, want_cells, zmin, zmax, imin, imax,
        viol, nviol, up_i, up_z, lo_i, lo_z, cell_i, cell_z,
    ):  # fmt: skip
        nc = cell_z.shape[1] // 2
        ncell = int(np.sqrt(nc))
        for i in range(p.shape[0]):
            f = lab[i]
            if f < 0 or not active[f]:
                continue
            d0 = np.float64(p[i, 0]) - centres[f, 0]
            d1 = np.float64(p[i, 1]) - centres[f, 1]
            d2 = np.float64(p[i, 2]) - centres[f, 2]
            z = frames[f, 2, 0] * d0 + frames[f, 2, 1] * d1 + frames[f, 2, 2] * d2
            track_zone_point(f, i, z, lo, hi, tolv, zmin, zmax, imin, imax, viol, nviol, up_i, up_z, lo_i, lo_z)
            if want_cells:
                u = frames[f, 0, 0] * d0 + frames[f, 0, 1] * d1 + frames[f, 0, 2] * d2
                v = frames[f, 1, 0] * d0 + frames[f, 1, 1] * d1 + frames[f, 1, 2] * d2
                cu = min(max(int((u * inv_half[f, 0] + 1.0) * 0.5 * ncell), 0), ncell - 1)
                cv = min(max(int((v * inv_half[f, 1] + 1.0) * 0.5 * ncell), 0), ncell - 1)
                c = cu * ncell + cv
                if cell_i[f, 2 * c] < 0 or z > cell_z[f, 2 * c]:
                    cell_i[f, 2 * c] = i
                    cell_z[f, 2 * c] = z
                if cell_i[f, 2 * c + 1] < 0 or z < cell_z[f, 2 * c + 1]:
                    cell_i[f, 2 * c + 1] = i
                    cell_z[f, 2 * c + 1] = z

    _KERNEL.append(kernel)
    return kernel


@dataclass
class _Face:
    """Mutable per-face state of the rounds."""

    centre: np.ndarray
    frame: np.ndarray
    cand: np.ndarray  # candidate indices into the cloud
    tol: float
    lsq_mm: float
    lsq_normal: np.ndarray | None = None
    rounds: int = 0
    stuck: int = 0
    result: MinimumZone | None = None
    zone: tuple = (np.inf, -np.inf)  # (lo, hi) of the candidates in the frame's normal
    checked: tuple = ()  # (normal, zmin, zmax) of the last check of the points


def _pass(p, lab, faces: dict[int, _Face], nf: int, *, cells: bool, inv_half=None):
    """One pass over the cloud for the faces in ``faces``; returns the kernel's outputs."""
    act = np.zeros(nf, dtype=np.bool_)
    centres = np.zeros((nf, 3))
    frames = np.tile(np.eye(3), (nf, 1, 1))
    lo = np.full(nf, np.inf)
    hi = np.full(nf, -np.inf)
    tolv = np.zeros(nf)
    for f, st in faces.items():
        act[f] = True
        centres[f], frames[f] = st.centre, st.frame
        lo[f], hi[f] = st.zone
        tolv[f] = 0.25 * st.tol
    out = dict(
        zmin=np.full(nf, np.inf),
        zmax=np.full(nf, -np.inf),
        imin=np.full(nf, -1, dtype=np.int64),
        imax=np.full(nf, -1, dtype=np.int64),
        viol=np.full((nf, _K_VIOL), -1, dtype=np.int64),
        nviol=np.zeros(nf, dtype=np.int64),
        up_i=np.full((nf, _K_NEAR), -1, dtype=np.int64),
        up_z=np.full((nf, _K_NEAR), -np.inf),
        lo_i=np.full((nf, _K_NEAR), -1, dtype=np.int64),
        lo_z=np.full((nf, _K_NEAR), np.inf),
        cell_i=np.full((nf, 2 * _CELLS * _CELLS), -1, dtype=np.int64),
        cell_z=np.zeros((nf, 2 * _CELLS * _CELLS)),
    )
    ih = np.ones((nf, 2)) if inv_half is None else inv_half
    _zone_kernel()(p, lab, act, centres, frames, lo, hi, tolv, ih, cells, *out.values())
    return out


def _pool_pass(p, pools: CandidatePools, faces: dict[int, _Face], nf: int) -> dict:
    """:func:`_pass` over each face's pooled points only (same outputs, same point order)."""
    from ._face_kernels import pool_zone_pass

    keys = list(faces)
    sts = [faces[f] for f in keys]
    idx = [pools.indices[f] for f in keys]
    starts = np.concatenate([[0], np.cumsum([a.size for a in idx])]).astype(np.int64)
    res = pool_zone_pass(
        p,
        np.concatenate(idx).astype(np.int64),
        starts,
        np.array([st.centre for st in sts]),
        np.array([st.frame[2] for st in sts]),
        np.array([st.zone[0] for st in sts]),
        np.array([st.zone[1] for st in sts]),
        np.array([0.25 * st.tol for st in sts]),
        _K_VIOL,
        _K_NEAR,
    )
    names = ("zmin", "zmax", "imin", "imax", "viol", "nviol", "up_i", "up_z", "lo_i", "lo_z")
    out = {}
    for name, arr in zip(names, res):
        full = np.full((nf, *arr.shape[1:]), -1 if arr.dtype.kind == "i" else np.nan, dtype=arr.dtype)
        full[keys] = arr
        out[name] = full
    return out


def _pools_cover(pools: CandidatePools, f: int, st: _Face) -> bool:
    """Do the bounds of the points left out of face f's pools clear the zone last checked?

    A left-out point of cell k has residual r < hi_k - band (> lo_k + band) and in-plane
    coordinates in the cell's box, so along the zone normal n it is at most
    ``n·(origin - centre) + max_box(n_u u + n_v v) + n_n (hi_k - band)`` (n_n > 0) — that must be
    below the zone's top, and the like above its bottom, by far more than the rounding.
    """
    if not st.checked or not pools.usable[f]:
        return False
    n, zmin, zmax = st.checked
    au, av, g = pools.axes[f] @ n
    if not g > 0.0:
        return False
    off = float(n @ (pools.origin[f] - st.centre))
    u, v = pools.cell_u_mm[f], pools.cell_v_mm[f]
    hi, lo, band = pools.cell_hi_mm[f], pools.cell_lo_mm[f], pools.band_mm[f]
    full = ~np.isnan(hi)
    top = off + np.maximum(au * u[:, 0], au * u[:, 1]) + np.maximum(av * v[:, 0], av * v[:, 1]) + g * (hi - band)
    bot = off + np.minimum(au * u[:, 0], au * u[:, 1]) + np.minimum(av * v[:, 0], av * v[:, 1]) + g * (lo + band)
    # rounding of coordinates ~500 mm from the origin is ~1e-13 mm; the margin is far above it
    margin = 1e-11 + 1e-12 * (abs(zmax) + abs(zmin))
    return bool(np.all(top[full] <= zmax - margin) and np.all(bot[full] >= zmin + margin))


def _local(p, idx: np.ndarray, st: _Face) -> np.ndarray:
    """Candidates' coordinates (m, 3) in the face's frame, float64, centred."""
    q = np.asarray(p[idx], dtype=np.float64) - st.centre
    return q @ st.frame.T


def _solve_lps(p, faces: dict[int, _Face]) -> None:
    """One batched LP over every face's candidates; updates each face's frame and zone."""
    keys = list(faces)
    blocks, scales = [], []
    for f in keys:
        loc = _local(p, faces[f].cand, faces[f])
        sx = max(float(np.abs(loc[:, :2]).max()), 1e-300)
        sz = max(float(np.abs(loc[:, 2]).max()), 1e-300)
        # HiGHS' feasibility tolerances are absolute: every block is scaled to O(1)
        blocks.append((loc[:, 0] / sx, loc[:, 1] / sx, loc[:, 2] / sz))
        scales.append((sx, sz, loc))
    sol = _lp_batch(blocks)
    for f, (a, b, _c, _t), (sx, sz, loc) in zip(keys, sol, scales):
        st = faces[f]
        g = np.array([-a * sz / sx, -b * sz / sx, 1.0])
        n_world = st.frame.T @ (g / np.linalg.norm(g))
        st.frame = local_frame(n_world)
        z = loc @ (g / np.linalg.norm(g))  # the candidates along the new normal
        st.zone = (float(z.min()), float(z.max()))


def _certify(p, st: _Face, out: dict, f: int, width: float) -> tuple[float, bool]:
    """Lower bound (the exact minimum width of the near-face points) and the certified flag."""
    if width <= st.tol:
        return 0.0, True  # a zone thinner than the tolerance is within it of any lower bound
    up, lw = out["up_i"][f], out["lo_i"][f]
    up, lw = up[up >= 0], lw[lw >= 0]
    if up.size == 0 or lw.size == 0:
        return 0.0, False
    lu, ll = _local(p, up, st), _local(p, lw, st)
    sub = np.vstack([lu, ll])
    r = float(np.abs(sub).max())
    # the enumeration rounds at ~1e-16 of the coordinates: a margin far above that
    lb = max(0.0, _min_width(sub) - 1e-13 * max(r, 1.0))
    if width - lb > st.tol:
        spread = _local(p, st.cand, st)
        zmin, zmax = float(out["zmin"][f]), float(out["zmax"][f])
        lb = max(lb, _slope_bound(lu, ll, _min_width_2d(spread[:, :2]), zmax, zmin, st.tol) - 1e-13 * max(r, 1.0))
    return lb, width - lb <= st.tol


def _rounds(
    p, lab, faces: dict[int, _Face], nf: int, inv_half, max_rounds: int, cell_pass: bool = True, pools=None
) -> None:
    """Run candidate LPs and checks of the points (full passes, or the pools' points when
    ``pools`` is given) until every face is certified or out of rounds."""
    if cell_pass:
        out = _pass(p, lab, faces, nf, cells=True, inv_half=inv_half)
        for f, st in faces.items():
            c = out["cell_i"][f]
            st.cand = np.unique(np.concatenate([st.cand, c[c >= 0], [out["imin"][f], out["imax"][f]]]))
    pending = dict(faces)
    while pending:
        _solve_lps(p, pending)
        out = _pass(p, lab, pending, nf, cells=False) if pools is None else _pool_pass(p, pools, pending, nf)
        for f in list(pending):
            st = pending[f]
            st.rounds += 1
            st.checked = (st.frame[2].copy(), float(out["zmin"][f]), float(out["zmax"][f]))
            width = float(out["zmax"][f] - out["zmin"][f])
            nv = int(out["nviol"][f])
            lb, ok = _certify(p, st, out, f, width) if nv == 0 else (0.0, False)
            if width > st.lsq_mm:  # the least-squares zone is thinner: report it (still a valid zone)
                width_rep, normal = st.lsq_mm, st.lsq_normal
            else:
                width_rep, normal = width, st.frame[2].copy()
            ok = ok or (width_rep - lb <= st.tol)
            add = [out["viol"][f, : min(nv, _K_VIOL)], [out["imin"][f], out["imax"][f]]]
            if nv == 0:
                add += [out["up_i"][f], out["lo_i"][f]]
            grown = np.unique(np.concatenate([st.cand, *[np.asarray(a, dtype=np.int64) for a in add]]))
            grown = grown[grown >= 0]
            # no new candidate: the next LP only re-rotates the frame; allow that twice
            st.stuck = st.stuck + 1 if (grown.size == st.cand.size and nv == 0) else 0
            st.result = MinimumZone(
                width_mm=float(width_rep),
                lower_bound_mm=float(min(lb, width_rep)),
                certified=bool(ok),
                tolerance_mm=float(st.tol),
                normal=normal,
                rounds=st.rounds,
                n_candidates=int(st.cand.size),
            )
            st.cand = grown
            if ok or st.stuck > 2 or st.rounds >= max_rounds:
                del pending[f]


def _tolerance(tolerance_mm, lsq_mm: float, extent_mm: float) -> float:
    if tolerance_mm is None:
        # relative to the zone, floored far above float64 rounding of centred coordinates
        return max(1e-6 * lsq_mm, 1e-12 * max(extent_mm, 1.0))
    t = float(tolerance_mm)
    if not np.isfinite(t) or t <= 0:
        raise MinimumZoneError(f"tolerance_mm: expected a finite number > 0, got {tolerance_mm!r}")
    return t


def minimum_zone(
    points, normal=None, *, tolerance_mm: float | None = None, max_rounds: int = 50, initial: str = "cells"
) -> MinimumZone:
    """Certified minimum-zone flatness of a point set.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        At least 3 points, mm (float32 or float64; computed in float64 after centring).
    normal : array_like, shape (3,), optional
        Prior plane normal (default: the TLS normal of the points).
    tolerance_mm : float, optional
        Gap between the width and its certified lower bound accepted as ``certified``
        (default 1e-6 of the least-squares range, at least 1e-12 of the extent).
    max_rounds : int
        Limit on the passes over all points (default 50).
    initial : {"cells", "extremes"}
        Initial candidates: the highest and lowest point of each cell of an 8 × 8 grid
        (default), or only the two extreme residuals (many rounds; for tests and the curious).

    Returns
    -------
    MinimumZone
    """
    if initial not in ("cells", "extremes"):
        raise MinimumZoneError(f"initial: expected 'cells' or 'extremes', got {initial!r}")
    if int(max_rounds) < 1:
        raise MinimumZoneError(f"max_rounds: expected an integer >= 1, got {max_rounds!r}")
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 3:
        raise MinimumZoneError(f"points: expected an array of shape (N >= 3, 3), got shape {p.shape}")
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(np.float64)
    p = np.ascontiguousarray(p)
    if not np.all(np.isfinite(p)):
        raise MinimumZoneError("points: contain NaN or inf; drop those rows first")
    c = p.mean(axis=0, dtype=np.float64)
    c = c + (p - c).mean(axis=0)
    q = p - c
    if normal is None:
        _, s, vt = np.linalg.svd(q, full_matrices=False)
        if s[1] <= 1e-10 * max(s[0], 1e-300):
            raise MinimumZoneError("points: collinear or coincident; no plane is defined")
        normal = vt[2]
    n = np.asarray(normal, dtype=np.float64).reshape(3)
    frame = local_frame(n)
    loc = q @ frame.T
    lsq = float(np.ptp(loc[:, 2]))
    extent = float(np.ptp(loc[:, :2], axis=0).max())
    st = _Face(c, frame, np.zeros(0, dtype=np.int64), _tolerance(tolerance_mm, lsq, extent), lsq)
    st.lsq_normal = frame[2].copy()
    inv_half = 2.0 / np.maximum(np.ptp(loc[:, :2], axis=0), 1e-300)
    inv_half = inv_half[None, :]
    if initial == "extremes":
        inv_half = np.zeros((1, 2))  # every point in one cell: only the two extremes
    lab = np.zeros(p.shape[0], dtype=np.int32)
    _rounds(p, lab, {0: st}, 1, inv_half, int(max_rounds))
    return st.result


def minimum_zone_labelled(
    points,
    labels,
    faces,
    normals,
    centres,
    lsq_mm,
    half_extent_mm,
    frames=None,
    *,
    initial=None,
    pools: CandidatePools | None = None,
    max_rounds: int = 50,
) -> dict[int, MinimumZone]:
    """Certified minimum zones of several labelled faces of one cloud, all passes shared.

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        float32 or float64, mm.
    labels : ndarray of int32, shape (N,)
        Face index per point, negative for none.
    faces : sequence of int
        The faces to solve.
    normals, centres : ndarray, shape (F, 3)
        Prior (least-squares) normal and centroid per face.
    lsq_mm : ndarray, shape (F,)
        Least-squares range per face (the zone reported if the LP cannot do better).
    half_extent_mm : ndarray, shape (F, 2)
        In-plane half extents along the frame's first two axes (for the candidate grid).
    frames : ndarray, shape (F, 3, 3), optional
        In-plane axes (rows u, v, n); default :func:`local_frame` of each normal.
    initial : ndarray of int, shape (F, K), optional
        First candidates per face (point indices, -1 = none), e.g. the cell extremes that
        :func:`metrology.stats.face_statistics` gathers in its last pass; then the pass that
        would gather them here is skipped.
    pools : CandidatePools, optional
        The points each face's zone can touch (from the same pass as ``initial``): the rounds
        check those instead of passing over the cloud, and a face whose final zone the pools'
        bounds do not prove to hold every point is redone with full passes. Same result.
    max_rounds : int, default 50
        Limit on the LP rounds per face (each followed by a check of the points).

    Returns
    -------
    dict face -> MinimumZone
    """
    p = np.ascontiguousarray(points)
    lab = np.ascontiguousarray(labels, dtype=np.int32)
    nf = int(np.asarray(normals).shape[0])
    states = {}
    inv_half = np.ones((nf, 2))
    for f in faces:
        f = int(f)
        fr = local_frame(normals[f]) if frames is None else np.asarray(frames[f], dtype=np.float64)
        st = _Face(np.asarray(centres[f], dtype=np.float64), fr, np.zeros(0, dtype=np.int64), 0.0, float(lsq_mm[f]))
        st.tol = _tolerance(None, st.lsq_mm, 2.0 * float(np.max(half_extent_mm[f])))
        st.lsq_normal = fr[2].copy()
        inv_half[f] = 1.0 / np.maximum(np.asarray(half_extent_mm[f], dtype=np.float64), 1e-300)
        states[f] = st
    if initial is not None:
        init = np.asarray(initial, dtype=np.int64)
        for f, st in states.items():
            st.cand = np.unique(init[f][init[f] >= 0])
    if states and pools is not None:
        _rounds(p, lab, states, nf, inv_half, int(max_rounds), cell_pass=False, pools=pools)
        # a zone measured on the pools is every point's only where the bounds prove it (else
        # redo the face with full passes, from its candidates so far); the least-squares zone
        # reported instead of a wider one is measured over every point already
        redo = {f: st for f, st in states.items() if st.result.width_mm <= st.lsq_mm and not _pools_cover(pools, f, st)}
        for st in redo.values():
            st.stuck = 0
        if redo:
            _rounds(
                p, lab, redo, nf, inv_half, int(max_rounds) + max(st.rounds for st in redo.values()), cell_pass=False
            )
    elif states:
        _rounds(p, lab, states, nf, inv_half, int(max_rounds), cell_pass=initial is None)
    return {f: st.result for f, st in states.items()}
