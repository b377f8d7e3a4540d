"""Analytic scenes for the tracer: one textured height field of planar faces, in front of a background.

Every scene is a height field ``z = heights_mm[iy, ix]`` over a regular grid of rectangular cells in
its own *surface frame* (x, y along the grid, +z towards the camera), placed in the camera frame by
``camera_from_surface`` (4×4). A plane is one cell; the stepped board is its 7 × 7 (or any) cells of
face heights, walls included (rays are marched cell by cell, issue 11 §2: no mesh); a cell of
``-inf`` is a hole. The field stands on its frame's ``z = 0`` (the board's plate bottom, a sheet's
plane) or on its lowest face if that is lower: a ray that passes beside it sees the background. The surface carries a reflectance texture (a 2-D array in [0, 1], sampled
bilinearly, clamped at its border) on the surface's x/y; walls facing ±x use ``(x + z, y)``, walls
facing ±y use ``(x, y + z)``. Lighting is a uniform illuminance scale on a Lambertian surface
(no shading by orientation, no shadows). Rays that miss the surface see ``background``.

The targets package is not imported: the board's face heights and footprint and a circle grid's dot
centres and diameter arrive as plain numbers (reports/workflows hands them over).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from _plenometry import as_generator
from plenoptic.raw.camera import RawError

__all__ = [
    "Scene",
    "facing_camera",
    "random_texture",
    "textured_plane",
    "stepped_board",
    "circle_grid",
    "uniform_scene",
    "board_height_field",
]


def facing_camera(distance_mm: float, centre_xy_mm=(0.0, 0.0)) -> np.ndarray:
    """``camera_from_surface`` of a surface facing the camera at depth ``distance_mm``.

    The surface frame's x is the camera's x, its y the camera's −y, its +z points at the camera;
    the surface origin lands at camera ``(cx, cy, distance_mm)``.
    """
    m = np.diag([1.0, -1.0, -1.0, 1.0])
    m[:3, 3] = (float(centre_xy_mm[0]), float(centre_xy_mm[1]), float(distance_mm))
    return m


@dataclass(frozen=True)
class Scene:
    """A textured height field (see the module notes).

    Parameters
    ----------
    camera_from_surface : ndarray (4, 4)
        Rigid transform surface → camera frame (mm).
    heights_mm : ndarray (ny, nx)
        Face height of each cell (mm, surface frame; ``-inf`` = no surface).
    grid_origin_mm : (float, float)
        Surface-frame corner ``(x, y)`` of cell ``[0, 0]``.
    cell_size_mm : (float, float)
        Cell size ``(sx, sy)``.
    texture : ndarray (H, W)
        Reflectance in [0, 1]; row index along surface y, column along x.
    texture_origin_mm : (float, float)
        Surface-frame position of the texture's corner (texel (0, 0)'s outer corner).
    texel_mm : float
        Texel size.
    background : float, default 0
        Radiance seen by rays that miss the surface (as a reflectance under the same light).
    illuminance : float, default 1
        Illuminance scale: 1 gives the sensor's ``white_level_e`` for a white surface.
    """

    camera_from_surface: np.ndarray
    heights_mm: np.ndarray
    grid_origin_mm: tuple[float, float]
    cell_size_mm: tuple[float, float]
    texture: np.ndarray
    texture_origin_mm: tuple[float, float]
    texel_mm: float
    background: float = 0.0
    illuminance: float = 1.0
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        s = object.__setattr__
        m = np.asarray(self.camera_from_surface, dtype=np.float64)
        if m.shape != (4, 4) or not np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-9):
            raise RawError("camera_from_surface: expected a 4x4 rigid transform")
        s(self, "camera_from_surface", m)
        h = np.asarray(self.heights_mm, dtype=np.float64)
        if h.ndim != 2 or h.size == 0 or np.isnan(h).any() or np.isposinf(h).any():
            raise RawError("heights_mm: expected a non-empty 2-D array of finite heights (-inf for holes)")
        s(self, "heights_mm", np.ascontiguousarray(h))
        t = np.asarray(self.texture, dtype=np.float64)
        if t.ndim != 2 or t.size == 0 or not np.isfinite(t).all():
            raise RawError(f"texture: expected a finite 2-D reflectance array, got shape {t.shape}")
        s(self, "texture", np.ascontiguousarray(t))
        if min(self.cell_size_mm) <= 0 or self.texel_mm <= 0:
            raise RawError("cell_size_mm, texel_mm: expected positive sizes")
        if not (math.isfinite(self.illuminance) and self.illuminance >= 0):
            raise RawError(f"illuminance: expected a finite number >= 0, got {self.illuminance!r}")

    def height_at(self, xy_surface_mm) -> np.ndarray:
        """Face height (mm) under surface-frame points ``(N, 2)`` (NaN outside the grid or in holes)."""
        xy = np.asarray(xy_surface_mm, dtype=np.float64).reshape(-1, 2)
        ny, nx = self.heights_mm.shape
        ix = np.floor((xy[:, 0] - self.grid_origin_mm[0]) / self.cell_size_mm[0]).astype(int)
        iy = np.floor((xy[:, 1] - self.grid_origin_mm[1]) / self.cell_size_mm[1]).astype(int)
        ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        out = np.full(len(xy), np.nan)
        out[ok] = self.heights_mm[iy[ok], ix[ok]]
        out[np.isneginf(out)] = np.nan
        return out


def random_texture(shape, feature_px: float, contrast: float = 0.8, rng=0) -> np.ndarray:
    """A random reflectance pattern: smoothed white noise with a stated feature size and contrast.

    Parameters
    ----------
    shape : (int, int)
        Texture ``(rows, cols)``.
    feature_px : float
        Feature size in texels (the Gaussian smoothing has σ = feature_px / 4, so blobs are
        about ``feature_px`` across).
    contrast : float, default 0.8
        Michelson contrast ``(max − min)/(max + min)`` of the ±2σ range about a mean of 0.5.
    rng : Generator or int
        Seed.
    """
    from scipy.ndimage import gaussian_filter

    if not 0 <= contrast <= 1:
        raise RawError(f"contrast: expected a value in [0, 1], got {contrast!r}")
    g = as_generator(rng, error=RawError)
    n = gaussian_filter(g.standard_normal(tuple(int(x) for x in shape)), float(feature_px) / 4.0, mode="wrap")
    n = n / (2.0 * n.std())
    return 0.5 * (1.0 + contrast * np.clip(n, -1.0, 1.0))


def _surface(camera_from_surface, heights, origin, cell, texture, tex_origin, texel, background, illuminance, info):
    return Scene(
        np.asarray(camera_from_surface, dtype=np.float64), np.asarray(heights, dtype=np.float64),
        tuple(origin), tuple(cell), texture, tuple(tex_origin), float(texel),
        float(background), float(illuminance), info,
    )  # fmt: skip


def textured_plane(
    distance_mm: float,
    *,
    size_mm=(400.0, 300.0),
    texture: np.ndarray | None = None,
    texel_mm: float = 0.1,
    feature_mm: float = 1.0,
    contrast: float = 0.8,
    rng=0,
    camera_from_surface: np.ndarray | None = None,
    background: float = 0.0,
    illuminance: float = 1.0,
) -> Scene:
    """A flat textured rectangle centred on the axis (fronto-parallel unless ``camera_from_surface``).

    ``texture`` (a user image, reflectance in [0, 1]) is stretched over the rectangle; otherwise a
    :func:`random_texture` with ``feature_mm`` and ``contrast`` at ``texel_mm`` per texel.

    Parameters
    ----------
    distance_mm : float
        Distance of the plane from the main lens along the axis (mm).
    size_mm : (float, float)
        Width and height of the rectangle (mm).
    texture : ndarray, optional
        A user image (reflectance in [0, 1]).
    texel_mm : float
        Texture resolution (mm per texel).
    feature_mm : float
        Feature size of the random texture (mm).
    contrast : float
        Contrast of the random texture in [0, 1].
    rng : Generator or int
        Seed of the random texture.
    camera_from_surface : ndarray, shape (4, 4), optional
        Pose of the surface (default fronto-parallel at ``distance_mm``).
    background : float
        Radiance where a ray misses the rectangle.
    illuminance : float
        Lighting scale.
    """
    sx, sy = (float(x) for x in size_mm)
    if texture is None:
        shape = (int(math.ceil(sy / texel_mm)), int(math.ceil(sx / texel_mm)))
        texture = random_texture(shape, feature_mm / texel_mm, contrast, rng)
    else:
        texture = np.asarray(texture, dtype=np.float64)
        texel_mm = sx / texture.shape[1]
    m = facing_camera(distance_mm) if camera_from_surface is None else camera_from_surface
    info = {"kind": "plane", "distance_mm": float(distance_mm)}
    return _surface(
        m, [[0.0]], (-sx / 2, -sy / 2), (sx, sy), texture, (-sx / 2, -sy / 2), texel_mm, background, illuminance, info
    )


def stepped_board(
    heights_mm,
    cell_size_mm,
    camera_from_board,
    *,
    grid_origin_mm=(0.0, 0.0),
    texture: np.ndarray | None = None,
    texel_mm: float = 0.1,
    feature_mm: float = 1.0,
    contrast: float = 0.8,
    rng=0,
    background: float = 0.0,
    illuminance: float = 1.0,
) -> Scene:
    """The stepped board: a grid of planar faces of given heights (board frame, +z up towards the camera).

    Parameters
    ----------
    heights_mm : array_like (ny, nx)
        Top height of each face above the board frame's z = 0 (mm).
    cell_size_mm : (float, float)
        Face footprint ``(sx, sy)`` (mm).
    camera_from_board : ndarray (4, 4)
        Board pose (e.g. :func:`facing_camera` composed with a tilt).
    grid_origin_mm : (float, float), default (0, 0)
        Board-frame corner of face ``[0, 0]``.
    texture, texel_mm, feature_mm, contrast, rng
        As :func:`textured_plane`; the texture covers the footprint.
    background, illuminance : float
        As :func:`textured_plane`.
    """
    h = np.asarray(heights_mm, dtype=np.float64)
    cell = tuple(float(x) for x in cell_size_mm)
    ext = (h.shape[1] * cell[0], h.shape[0] * cell[1])
    if texture is None:
        pad = 2.0 * float(np.nanmax(h[np.isfinite(h)]) if np.isfinite(h).any() else 0.0)  # walls reach x + z
        shape = (int(math.ceil((ext[1] + pad) / texel_mm)), int(math.ceil((ext[0] + pad) / texel_mm)))
        texture = random_texture(shape, feature_mm / texel_mm, contrast, rng)
    info = {"kind": "board", "heights_mm": h.tolist(), "cell_size_mm": cell}
    return _surface(
        camera_from_board, h, grid_origin_mm, cell, texture, grid_origin_mm, texel_mm, background, illuminance, info
    )


def circle_grid(
    centres_mm,
    diameter_mm: float,
    plate_size_mm,
    camera_from_target,
    *,
    plate_origin_mm=(0.0, 0.0),
    dot_reflectance: float = 0.05,
    plate_reflectance: float = 0.9,
    texel_mm: float = 0.05,
    background: float = 0.0,
    illuminance: float = 1.0,
) -> Scene:
    """A flat circle-grid target: dots of ``diameter_mm`` at ``centres_mm`` (N, 2) on a plate.

    The dots are rasterised with 4 × 4 supersampling per texel (edge texels hold their covered
    fraction), so the texture's dot area matches ``π d²/4`` to a fraction of a texel.

    Parameters
    ----------
    centres_mm : array_like, shape (N, 2)
        Dot centres in the target frame (mm).
    diameter_mm : float
        Dot diameter (mm).
    plate_size_mm : (float, float)
        Plate width and height (mm).
    camera_from_target : ndarray, shape (4, 4)
        Pose of the target in the camera frame.
    plate_origin_mm : (float, float)
        Target-frame position of the plate's corner (mm).
    dot_reflectance, plate_reflectance : float
        Reflectance in [0, 1] of the dots and of the plate.
    texel_mm : float
        Texture resolution (mm per texel).
    background : float
        Radiance where a ray misses the plate.
    illuminance : float
        Lighting scale (multiplies the reflectance).
    """
    c = np.asarray(centres_mm, dtype=np.float64).reshape(-1, 2)
    px, py = (float(x) for x in plate_size_mm)
    ox, oy = (float(x) for x in plate_origin_mm)
    nx, ny = int(math.ceil(px / texel_mm)), int(math.ceil(py / texel_mm))
    cover = np.zeros((ny, nx))
    r = float(diameter_mm) / 2.0
    sub = (np.arange(4) + 0.5) / 4.0
    for cx, cy in c:
        i0, i1 = max(int((cx - r - ox) / texel_mm) - 1, 0), min(int((cx + r - ox) / texel_mm) + 2, nx)
        j0, j1 = max(int((cy - r - oy) / texel_mm) - 1, 0), min(int((cy + r - oy) / texel_mm) + 2, ny)
        if i0 >= i1 or j0 >= j1:
            continue
        xs = ox + (np.arange(i0, i1)[:, None] + sub[None, :]).ravel() * texel_mm
        ys = oy + (np.arange(j0, j1)[:, None] + sub[None, :]).ravel() * texel_mm
        inside = ((ys[:, None] - cy) ** 2 + (xs[None, :] - cx) ** 2) <= r * r
        frac = inside.reshape(j1 - j0, 4, i1 - i0, 4).mean(axis=(1, 3))
        cover[j0:j1, i0:i1] = np.maximum(cover[j0:j1, i0:i1], frac)
    tex = plate_reflectance + (dot_reflectance - plate_reflectance) * cover
    info = {"kind": "circle_grid", "centres_mm": c.tolist(), "diameter_mm": float(diameter_mm)}
    return _surface(
        camera_from_target, [[0.0]], (ox, oy), (px, py), tex, (ox, oy), texel_mm, background, illuminance, info
    )


def uniform_scene(distance_mm: float = 1000.0, reflectance: float = 1.0, *, illuminance: float = 1.0) -> Scene:
    """A white (uniform) plane filling the view: for energy, vignetting and micro-image geometry.

    Parameters
    ----------
    distance_mm : float
        Distance of the plane (mm).
    reflectance : float
        Its reflectance in [0, 1].
    illuminance : float
        Lighting scale.
    """
    s = 1e5
    return _surface(
        facing_camera(distance_mm), [[0.0]], (-s, -s), (2 * s, 2 * s), np.full((1, 1), float(reflectance)),
        (-s, -s), 2 * s, 0.0, illuminance, {"kind": "uniform", "distance_mm": float(distance_mm)},
    )  # fmt: skip


def board_height_field(plate_size_mm, plate_top_mm: float, blocks_mm, block_tops_mm) -> tuple[np.ndarray, tuple]:
    """A board's height field on a regular grid: plate top everywhere, each block's top over its footprint.

    The tracer's height field has one cell size, so the cell is the largest of 1, 0.5, 0.25, 0.1
    and 0.05 mm that divides every block edge and the plate size (the thesis board's 28 mm blocks,
    1 mm gaps and 4 mm margins give 1 mm cells, 210 × 210 of them). The targets package stays
    unimported: the footprints arrive as numbers.

    Parameters
    ----------
    plate_size_mm : (float, float)
        Plate size ``(x, y)`` (mm, board frame, corner at the origin).
    plate_top_mm : float
        Board-frame z of the plate top.
    blocks_mm : array_like (N, 4)
        Block footprints ``(x_min, x_max, y_min, y_max)`` (mm).
    block_tops_mm : array_like (N,)
        Board-frame z of each block's top.

    Returns
    -------
    heights_mm : ndarray (ny, nx)
        For :func:`stepped_board` (``grid_origin_mm = (0, 0)``).
    cell_size_mm : (float, float)
    """
    sx, sy = (float(v) for v in plate_size_mm)
    b = np.asarray(blocks_mm, dtype=np.float64).reshape(-1, 4)
    tops = np.asarray(block_tops_mm, dtype=np.float64).ravel()
    if len(tops) != len(b):
        raise RawError(f"block_tops_mm: expected one per block ({len(b)}), got {len(tops)}")
    edges = np.concatenate([b.ravel(), [sx, sy]])
    for cell in (1.0, 0.5, 0.25, 0.1, 0.05):
        q = edges / cell
        if np.all(np.abs(q - np.rint(q)) < 1e-6):
            break
    else:
        raise RawError("blocks_mm: block edges are not on a 0.05 mm grid; the height field needs one cell size")
    nx, ny = int(round(sx / cell)), int(round(sy / cell))
    h = np.full((ny, nx), float(plate_top_mm))
    for (x0, x1, y0, y1), top in zip(np.rint(b / cell).astype(int), tops):
        h[max(y0, 0) : y1, max(x0, 0) : x1] = top
    return h, (cell, cell)
