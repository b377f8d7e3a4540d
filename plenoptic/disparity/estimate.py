"""Virtual depth from the micro images of a focused plenoptic camera (seed 001 §2.2, eq. 2.3–2.8).

For every micro lens ``i`` the estimator compares its micro image with those of its neighbours
``j`` along the hexagonal baseline directions, at the baselines the grid allows (nearest neighbours
at one pitch — lenses of the two other types in a three-type array — and, for nearer objects whose
parallax fits, the same-type lenses at √3 and the lenses at 2 pitches). A coarse search over the
whole range uses the nearest neighbours (their patches fit at every v >= 2); a fine search around
its minimum uses every pair whose patches fit there. A point seen by lens ``i``
at ``m_i + δ`` is seen by lens ``j`` at ``m_j + δ − p ê`` (``ê`` the unit vector i → j) with the
parallax (eq. 2.3–2.6, extended by the micro-image offset of seed 000 eq. 19)::

    p = d (1/v + B/D),       d = |c_j − c_i| (lens-centre distance, px),   B/D = pupil_ratio

so ``v = d / p`` (eq. 2.7) when ``B/D = 0``. All pairs are searched on one grid of inverse virtual
depth ``z = 1/v`` (multi-baseline matching): for each candidate ``z`` each pair's cost between a
patch at ``m_i + p/2 ê`` and one at ``m_j − p/2 ê`` (both stay inside their micro images) is
computed with the chosen cost (:data:`COSTS`), the pairs' costs are averaged, and the minimum is
refined by a parabola. A second pass re-weights the pairs by whether their lens types are in focus
at the first estimate (``depth_range`` of each type, ``focus_weight`` for the others) — the
lens-type selection. The consistency between pairs gives the estimator's own parallax-noise figure
(``sigma_px``: robust spread of each pair's own minimum about the aggregate, px) and, through
eq. 2.8, ``sigma_v = v² σ_px / (d √n)``.

Lenses without an estimate are holes with a reason (:class:`HoleReason`), never a made-up value.
The per-pixel virtual-depth map and the total-focus image are on the sensor grid of the projection
model (the virtual image's lateral position, :func:`total_focus`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from plenoptic.disparity import codes
from plenoptic.mla import CalibData

__all__ = [
    "DisparityError",
    "HoleReason",
    "COSTS",
    "DepthSettings",
    "LensDepth",
    "DepthResult",
    "FLAT_FIELDS",
    "luminance",
    "estimate_lens_depth",
    "total_focus",
    "estimate_virtual_depth",
]


class DisparityError(ValueError):
    """Invalid input to the virtual-depth estimator."""


class HoleReason(enum.IntEnum):
    """Why a lens has no virtual depth."""

    OK = 0
    #: micro image too dark or of too little contrast to match
    TEXTURELESS = 1
    #: the pairs disagree, or the best match is poor
    INCONSISTENT = 2
    #: the best match lies at the end of the searched virtual-depth range
    OUT_OF_RANGE = 3
    #: too few neighbours with overlapping micro images (sensor border)
    TOO_FEW_NEIGHBOURS = 4


#: matching costs: name -> (kernel code, description)
COSTS: dict[str, tuple[int, str]] = {
    "ncc": (codes.NCC, "1 − normalised cross-correlation (robust to vignetting and gain)"),
    "sad": (codes.SAD, "mean absolute difference of mean-normalised patches"),
    "ssd": (codes.SSD, "mean squared difference of mean-normalised patches"),
    "census": (codes.CENSUS, "fraction of samples on different sides of their patch mean"),
}

#: Rec. 709 luminance weights for RGB raws
_LUMA = np.array([0.2126, 0.7152, 0.0722])


@dataclass(frozen=True)
class DepthSettings:
    """Estimator settings.

    Parameters
    ----------
    cost : str, default "ncc"
        A key of :data:`COSTS`.
    window_radius_px : float, default 4
        Radius of the matching patch (px).
    virtual_depth_range : (float, float), default (2, 20)
        Searched range of ``v`` (``v_min = 2`` for a three-type hexagonal array, seed 001 §2.2).
    n_candidates : int, default 24
        Samples of ``z = 1/v`` over the range in the coarse search (nearest neighbours).
    n_fine : int, default 7
        Samples of the fine search over ±1.5 coarse steps (every pair that fits).
    max_baseline : float, default 2
        Largest baseline, in lens pitches (1, √3 and 2 in a hexagonal array).
    border_px : float or None
        Unused rim of each micro image; None: the XML's ``lens_border`` or 1.5 px if that is 0.
    min_contrast : float, default 0.02
        Smallest patch std / mean to attempt a match (TEXTURELESS below).
    min_level : float, default 0.01
        Smallest patch mean (fraction of full scale).
    max_cost : float, default 0.5
        Largest acceptable aggregated cost (INCONSISTENT above).
    consistency_px : float, default 0.5
        A pair agrees with the aggregate when its own minimum is within this parallax (px).
    min_consistent : float, default 0.5
        Fraction of agreeing pairs required (INCONSISTENT below).
    focus_weight : float, default 0.25
        Weight factor of a lens whose type is out of focus at the first estimate.
    min_pairs : int, default 3
    """

    cost: str = "ncc"
    window_radius_px: float = 4.0
    virtual_depth_range: tuple[float, float] = (2.0, 20.0)
    n_candidates: int = 24
    n_fine: int = 7
    max_baseline: float = 2.0
    border_px: float | None = None
    min_contrast: float = 0.02
    min_level: float = 0.01
    max_cost: float = 0.5
    consistency_px: float = 0.5
    min_consistent: float = 0.5
    focus_weight: float = 0.25
    min_pairs: int = 3

    def __post_init__(self) -> None:
        if self.cost not in COSTS:
            raise DisparityError(f"cost: expected one of {sorted(COSTS)}, got {self.cost!r}")
        lo, hi = self.virtual_depth_range
        if not (1.0 < lo < hi):
            raise DisparityError(f"virtual_depth_range: expected 1 < min < max, got {self.virtual_depth_range!r}")
        if not self.window_radius_px >= 1:
            raise DisparityError(f"window_radius_px: expected >= 1, got {self.window_radius_px!r}")
        if int(self.n_candidates) != self.n_candidates or self.n_candidates < 8:
            raise DisparityError(f"n_candidates: expected an integer >= 8, got {self.n_candidates!r}")
        if int(self.n_fine) != self.n_fine or self.n_fine < 5:
            raise DisparityError(f"n_fine: expected an integer >= 5, got {self.n_fine!r}")
        if int(self.min_pairs) != self.min_pairs or self.min_pairs < 1:
            raise DisparityError(f"min_pairs: expected an integer >= 1, got {self.min_pairs!r}")


@dataclass(frozen=True)
class LensDepth:
    """Per-lens result (N lenses whose micro-image centre lies on the image).

    Attributes
    ----------
    ij : (N, 2) int64           lattice indices
    centres_px : (N, 2)         micro-image centres (x, y)
    lens_centres_px : (N, 2)    lens centres (micro-image centres scaled back by 1 + B/D)
    type_index : (N,) int64
    virtual_depth : (N,)        v, NaN for holes
    confidence : (N,)           0..1 (consistent fraction × match quality)
    sigma_px : (N,)             the estimator's parallax-noise figure (px, per pair)
    sigma_v : (N,)              eq. 2.8 for the aggregated estimate
    n_pairs : (N,) int64
    reason : (N,) uint8         :class:`HoleReason`
    cost : (N,)                 aggregated cost at the minimum
    """

    ij: np.ndarray
    centres_px: np.ndarray
    lens_centres_px: np.ndarray
    type_index: np.ndarray
    virtual_depth: np.ndarray
    confidence: np.ndarray
    sigma_px: np.ndarray
    sigma_v: np.ndarray
    n_pairs: np.ndarray
    reason: np.ndarray
    cost: np.ndarray

    def counts(self) -> dict[str, int]:
        """Number of lenses per :class:`HoleReason` name."""
        return {r.name.lower(): int(np.sum(self.reason == r)) for r in HoleReason}


@dataclass(frozen=True)
class DepthResult:
    """Per-lens depth, the per-pixel virtual-depth map (float32, NaN = none) and the total-focus image."""

    lenses: LensDepth
    virtual_depth_map: np.ndarray
    total_focus: np.ndarray
    step_px: int
    settings: DepthSettings = field(default_factory=DepthSettings)


def luminance(raw, *, bayer: bool = False) -> np.ndarray:
    """A raw image as float64 luminance in [0, 1].

    Parameters
    ----------
    raw : ndarray (H, W) or (H, W, 3|4)
        uint8 / uint16 (scaled by the dtype's maximum), or float (taken as is). RGB(A) is converted
        with Rec. 709 weights (alpha dropped).
    bayer : bool, default False
        The mono image is a Bayer mosaic: a 3 × 3 binomial filter turns it into 0.25 R + 0.5 G + 0.25 B
        at every pixel, whatever the pattern.
    """
    a = np.asarray(raw)
    if a.ndim == 3 and a.shape[2] in (3, 4):
        rgb = a[..., :3]
        scale = float(np.iinfo(a.dtype).max) if np.issubdtype(a.dtype, np.integer) else 1.0
        out = (rgb.astype(np.float64) / scale) @ _LUMA
    elif a.ndim == 2:
        scale = float(np.iinfo(a.dtype).max) if np.issubdtype(a.dtype, np.integer) else 1.0
        out = a.astype(np.float64) / scale
    else:
        raise DisparityError(f"raw: expected an (H, W) or (H, W, 3) image, got shape {a.shape}")
    if not np.isfinite(out).all():
        raise DisparityError("raw: expected finite pixel values")
    if bayer:
        from scipy.ndimage import convolve

        k = np.outer([1, 2, 1], [1, 2, 1]) / 16.0
        out = convolve(out, k, mode="nearest")
    return out


def _pairs(grid, max_baseline: float):
    offs = grid.neighbour_offsets(max_baseline)
    vec = grid.centre_px(offs) - grid.centre_px([[0, 0]])
    length = np.linalg.norm(vec, axis=1)
    return offs, vec / length[:, None], length


def _patch(radius: float) -> np.ndarray:
    r = int(math.ceil(radius))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    m = xx**2 + yy**2 <= radius**2
    return np.ascontiguousarray(np.c_[xx[m], yy[m]].astype(np.float64))


def _lookup(ij: np.ndarray):
    lo = ij.min(axis=0)
    table = np.full(tuple(ij.max(axis=0) - lo + 1), -1, dtype=np.int64)
    table[ij[:, 0] - lo[0], ij[:, 1] - lo[1]] = np.arange(len(ij))
    return table, lo


def _run_estimate(
    K, img, centres, types, nbr, bdir, blen_px, n_near, zgrid, settings, kappa, usable, ranges, out, npairs, reason
):
    """One call of the lens kernel (its long argument list in one place)."""
    K.estimate_kernel(
        img, np.ascontiguousarray(centres), types.astype(np.int64), nbr, np.ascontiguousarray(bdir),
        blen_px, n_near, zgrid, int(settings.n_fine), _patch(settings.window_radius_px), COSTS[settings.cost][0],
        float(settings.window_radius_px), float(usable), kappa, ranges, float(settings.focus_weight),
        float(settings.min_contrast), float(settings.min_level), float(settings.max_cost),
        float(settings.consistency_px), float(settings.min_consistent), int(settings.min_pairs),
        out["z"], out["conf"], out["sigma"], npairs, reason, out["cost"],
    )  # fmt: skip


def estimate_lens_depth(image: np.ndarray, calib: CalibData, settings: DepthSettings = DepthSettings()) -> LensDepth:
    """Virtual depth per micro lens from a luminance image (see the module notes).

    Parameters
    ----------
    image : ndarray (H, W) float64
        Luminance (:func:`luminance`).
    calib : CalibData
        The micro-image grid (``RayCalibData``); ``pupil_ratio`` enters the parallax relation.
    settings : DepthSettings
    """
    from plenoptic.disparity import _kernels as K  # numba: imported when first used

    img = np.ascontiguousarray(image, dtype=np.float64)
    if img.ndim != 2:
        raise DisparityError(f"image: expected a 2-D luminance image, got shape {img.shape}")
    calib.check_image(img.shape)
    h, w = img.shape
    grid = calib.grid
    kappa = float(calib.pupil_ratio)
    ij, centres, types = grid.lenses((w, h))
    if len(ij) < 2:
        raise DisparityError("calib: fewer than two micro images on the image")
    if np.any(types < 0):
        raise DisparityError("calib: some lenses match no lens_type (check sub_grid_base and the type offsets)")
    pp = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    lens_centres = pp + (centres - pp) / (1.0 + kappa)
    offs, bdir, blen_mi = _pairs(grid, settings.max_baseline)
    table, lo = _lookup(ij)
    nbr = np.full((len(ij), len(offs)), -1, dtype=np.int64)
    for p, o in enumerate(offs):
        q = ij + o - lo
        ok = np.all(q >= 0, axis=1) & (q[:, 0] < table.shape[0]) & (q[:, 1] < table.shape[1])
        nbr[ok, p] = table[q[ok, 0], q[ok, 1]]
    border = settings.border_px if settings.border_px is not None else (grid.lens_border_px or 1.5)
    usable = grid.diameter_px / 2.0 - float(border)
    if usable <= settings.window_radius_px:
        raise DisparityError(
            f"window_radius_px: expected less than the usable micro-image radius {usable:g} px, got {settings.window_radius_px:g}"
        )
    vlo, vhi = settings.virtual_depth_range
    zgrid = np.linspace(1.0 / vhi, 1.0 / vlo, int(settings.n_candidates))
    n_near = int(np.sum(blen_mi <= blen_mi.min() * (1 + 1e-6)))
    ranges = np.array([t.depth_range for t in grid.lens_types], dtype=np.float64)
    n = len(ij)
    out = {k: np.empty(n) for k in ("z", "conf", "sigma", "cost")}
    npairs = np.zeros(n, dtype=np.int64)
    reason = np.zeros(n, dtype=np.uint8)
    import numba

    # lenses in chunks of 64 handed out as threads free up: textureless lenses return at once, so a
    # static halving of the lens list leaves one core idle when the scene covers part of the sensor
    with numba.parallel_chunksize(64):
        _run_estimate(K, img, centres, types, nbr, bdir, blen_mi / (1.0 + kappa), n_near, zgrid, settings, kappa,
                      usable, ranges, out, npairs, reason)  # fmt: skip
    v = 1.0 / out["z"]
    d_nn = float(blen_mi.min() / (1.0 + kappa))
    with np.errstate(invalid="ignore", divide="ignore"):
        sigma_v = v**2 * out["sigma"] / (d_nn * np.sqrt(np.maximum(npairs, 1)))  # seed 001 eq. (2.8)
    sigma_v[~np.isfinite(v)] = np.nan
    return LensDepth(
        ij, centres, lens_centres, types, v, out["conf"], out["sigma"], sigma_v, npairs, reason, out["cost"]
    )


def total_focus(image: np.ndarray, lenses: LensDepth, calib: CalibData, *, step_px: int = 1, border_px: float = 1.5):
    """Per-pixel virtual-depth map (float32, NaN = none) and total-focus image on the sensor grid.

    Output pixel ``(r, c)`` is sensor position ``(c·step, r·step)``, the lateral position of the
    virtual image as the projection model reads it (``x_px``); see the kernel's notes.
    """
    from plenoptic.disparity import _kernels as K  # numba: imported when first used

    img = np.ascontiguousarray(image, dtype=np.float64)
    h, w = img.shape
    step = int(step_px)
    if step < 1:
        raise DisparityError(f"step_px: expected an integer >= 1, got {step_px!r}")
    grid = calib.grid
    kappa = float(calib.pupil_ratio)
    pp = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    lens_grid = grid.scaled_about(pp, 1.0 / (1.0 + kappa))
    table, lo = _lookup(lenses.ij)
    nbr = grid.neighbour_offsets(2.0)
    nbr = np.ascontiguousarray(np.vstack([[0, 0], nbr]), dtype=np.int64)
    ho, wo = (h + step - 1) // step, (w + step - 1) // step
    out_v = np.full((ho, wo), np.nan)
    out_i = np.full((ho, wo), np.nan)
    (r0, r1), (c0, c1) = _reach(lenses, lens_grid.diameter_px, step, (ho, wo))
    if r1 > r0 and c1 > c0:
        bv, bi = np.empty((r1 - r0, c1 - c0)), np.empty((r1 - r0, c1 - c0))
        K.total_focus_kernel(
            img, np.ascontiguousarray(lenses.lens_centres_px), np.ascontiguousarray(lenses.centres_px),
            lenses.virtual_depth, lenses.confidence, table, lo.astype(np.int64), np.linalg.inv(lens_grid.basis_px()),
            np.asarray(lens_grid.offset_px, dtype=np.float64), nbr, grid.diameter_px / 2.0 - border_px, step,
            r0, c0, bv, bi,
        )  # fmt: skip
        out_v[r0:r1, c0:c1], out_i[r0:r1, c0:c1] = bv, bi
    return out_v.astype(np.float32), out_i


def _reach(lenses: LensDepth, lens_pitch_px: float, step: int, shape) -> tuple[tuple[int, int], tuple[int, int]]:
    """Output rows and columns a lens with a depth can contribute to (the rest stays NaN).

    A map pixel takes the lenses within 2 pitches of its nearest lens (the kernel's ``nbr``), so
    nothing beyond 3 pitches (+ 1 px) of a lens centre with a finite depth receives a value: on a
    raw that shows the scene in part of the sensor (raw fidelity), the dark rest is skipped.
    """
    fin = np.isfinite(lenses.virtual_depth)
    if not fin.any():
        return (0, 0), (0, 0)
    c = lenses.lens_centres_px[fin]
    reach = 3.0 * lens_pitch_px + 1.0
    (x0, y0), (x1, y1) = c.min(axis=0) - reach, c.max(axis=0) + reach
    ho, wo = shape
    rows = (max(int(np.floor(y0 / step)), 0), min(int(np.ceil(y1 / step)) + 1, ho))
    cols = (max(int(np.floor(x0 / step)), 0), min(int(np.ceil(x1 / step)) + 1, wo))
    return rows, cols


#: radius bins of the last micro-image grid and image size (see :func:`_flat_radial`)
_BINS: dict = {}


def _flat_radial(img: np.ndarray, calib: CalibData) -> np.ndarray:
    """Divide by the mean micro-image profile against radius (0.25 px bins), learnt from the image itself.

    Texture averages out over the many micro images; what remains is the vignetting inside a micro
    image (its blurred rim), which would otherwise pull the matches towards the micro-image centres.
    """
    from plenoptic.disparity import _kernels as K  # numba: imported when first used

    g = calib.grid
    h, w = img.shape
    basis = g.basis_px()
    key = (h, w, basis.tobytes(), tuple(g.offset_px))
    bins = _BINS.get(key)
    if bins is None:  # the same camera, image after image (raw fidelity, a batch of raws): compute once
        bins = np.empty((h, w), dtype=np.int64)
        K.radial_bins(h, w, basis, np.linalg.inv(basis), np.asarray(g.offset_px, dtype=np.float64), 0.25, bins)
        bins.setflags(write=False)
        _BINS.clear()  # one entry: a 12.5 MP sensor's bins are 100 MB
        _BINS[key] = bins
    flat = bins.ravel()
    n = int(flat.max()) + 1
    profile = np.bincount(flat, img.ravel(), n) / np.maximum(np.bincount(flat, minlength=n), 1)
    floor = 0.05 * profile.max()
    gain = np.where(profile > floor, 1.0 / np.where(profile > floor, profile, 1.0), 0.0)
    return img * gain[bins]


def _flat_none(img: np.ndarray, calib: CalibData) -> np.ndarray:
    return img


#: flat-field corrections before matching: name -> function(image, calib)
FLAT_FIELDS = {"radial": _flat_radial, "none": _flat_none}


def estimate_virtual_depth(
    raw,
    calib: CalibData,
    *,
    settings: DepthSettings = DepthSettings(),
    step_px: int = 1,
    bayer: bool = False,
    flat_field: str = "radial",
    white=None,
) -> DepthResult:
    """Raw image → per-lens virtual depth, per-pixel virtual-depth map and total-focus image.

    Parameters
    ----------
    raw : ndarray (H, W) or (H, W, 3)
        8/16-bit or float raw image, mono or RGB (converted to luminance), or a Bayer mosaic with ``bayer``.
    calib : CalibData
        Its ``RayCalibData``; a raw whose size does not fit raises :class:`plenoptic.mla.CalibXmlError`.
    settings : DepthSettings
    step_px : int, default 1
        Output grid step of the map and the total-focus image (px).
    bayer : bool, default False
        See :func:`luminance`.
    flat_field : {"radial", "none"}, default "radial"
        Flat-field correction learnt from the image (:data:`FLAT_FIELDS`); ignored when ``white`` is given.
    white : ndarray, optional
        A white image of the same camera (vendor's or rendered with a uniform scene): the raw is
        divided by it before matching.

    The total-focus image is built from the uncorrected luminance.
    """
    img = luminance(raw, bayer=bayer)
    if white is not None:
        wimg = luminance(white, bayer=bayer)
        if wimg.shape != img.shape:
            raise DisparityError(f"white: expected the raw's shape {img.shape}, got {wimg.shape}")
        peak = float(wimg.max())
        work = np.where(wimg > 0.05 * peak, img / np.where(wimg > 0.05 * peak, wimg, 1.0), 0.0)
    else:
        if flat_field not in FLAT_FIELDS:
            raise DisparityError(f"flat_field: expected one of {sorted(FLAT_FIELDS)}, got {flat_field!r}")
        calib.check_image(img.shape)
        work = FLAT_FIELDS[flat_field](img, calib)
    lenses = estimate_lens_depth(work, calib, settings)
    border = settings.border_px if settings.border_px is not None else (calib.grid.lens_border_px or 1.5)
    vmap, tf = total_focus(img, lenses, calib, step_px=step_px, border_px=border)
    return DepthResult(lenses, vmap, tf, int(step_px), settings)
