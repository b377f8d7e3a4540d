"""Raw fidelity: the board captured through rendered micro images and estimated virtual depth (issue 11 §4).

Where the analytic path (:mod:`plenoptic.simulate.acquisition`) takes each pixel's exact virtual
depth and adds noise of a tuned size, this path does what a focused plenoptic camera does:

1. **Render** (:func:`plenoptic.raw.render_irradiance`, the one tracer) the noise-free irradiance
   of the textured stepped board, once per pose, on the window of the sensor whose micro images
   can see the board (its corners' virtual images, widened by ``(v_max + 2)`` lens pitches: a
   point at virtual depth ``v`` appears in micro images about ``v/2`` pitches around its virtual
   image). Outside the window the sensor is dark (the board lies on a black background).
2. **Expose** each acquisition with fresh sensor noise (:func:`plenoptic.raw.expose`: shot noise,
   read noise, ADC) — so the noise of the depth comes from the images, not from a σ.
3. **Estimate** the virtual depth from the micro images (:func:`plenoptic.disparity.estimate_virtual_depth`,
   seed 001 §2.2), holes with their reasons; map pixels whose total-focus intensity is black
   (below the estimator's ``min_level``) get none.
4. **Convert** the per-pixel virtual-depth map with the camera's own calibration
   (``calibration.to_metric``; seed 001 §2.4), as the analytic path does.

The inputs are physical values stated in :class:`RawFidelity` (texture of a printed random
pattern, illuminance, the sensor of :class:`plenoptic.raw.SensorNoise`), none fitted to the
thesis' errors: whatever the per-face std comes out as is the prediction.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from plenoptic.disparity import DepthSettings, LensDepth, estimate_virtual_depth
from plenoptic.raw import RawCamera, Scene, SensorNoise, expose, render_irradiance
from plenoptic.simulate.acquisition import Acquisition
from plenoptic.simulate.camera import SimulationError

__all__ = ["RawFidelity", "RawAcquisition", "board_window_px", "iter_raw_capture"]


@dataclass(frozen=True)
class RawFidelity:
    """The physical inputs of a raw-fidelity capture (stated, not fitted).

    Parameters
    ----------
    rays_per_pixel : int, default 8
        Rays per pixel and sampled lens (issue 11 §6's figure).
    feature_mm : float, default 2.5
        Feature size of the board's printed random texture (mm). A micro image of the R12-like
        camera sees ≈ 10–11 mm of the board at 450–750 mm (23 px × v of virtual image), so 2.5 mm
        features are 5–6 px in the micro images, above the 3 px blur limit of the lens types and
        larger than the 4 px matching window's half-width (1 mm features, 2.3 px, are smeared by
        the out-of-focus types: σ_px doubles). A sampling argument, not a fit to the thesis' errors.
    contrast : float, default 0.8
        Texture contrast (reflectance spread about its mean; a matt print on white).
    texel_mm : float, default 0.1
        Texture sampling (mm), about one pixel's footprint at 450 mm.
    illuminance : float, default 1.0
        1 exposes a white on-axis pixel at 60 % of full well (:class:`plenoptic.raw.SensorNoise`).
    noise : SensorNoise
        The sensor (CMV12000 class: 13 e⁻ read noise, 12 bits).
    depth : DepthSettings
        The estimator's settings (its defaults: NCC, 4 px window).
    step_px : int, default 1
        Grid step of the virtual-depth map and so of the exported cloud (px).
    texture_seed : int, default 12345
        Seed of the printed pattern (one board, one print).
    """

    rays_per_pixel: int = 8
    feature_mm: float = 2.5
    contrast: float = 0.8
    texel_mm: float = 0.1
    illuminance: float = 1.0
    noise: SensorNoise = field(default_factory=SensorNoise)
    depth: DepthSettings = field(default_factory=DepthSettings)
    step_px: int = 1
    texture_seed: int = 12345

    def __post_init__(self) -> None:
        if int(self.rays_per_pixel) != self.rays_per_pixel or self.rays_per_pixel < 1:
            raise SimulationError(f"rays_per_pixel: expected an integer >= 1, got {self.rays_per_pixel!r}")
        if int(self.step_px) != self.step_px or self.step_px < 1:
            raise SimulationError(f"step_px: expected an integer >= 1, got {self.step_px!r}")
        for name in ("feature_mm", "texel_mm", "illuminance"):
            if not float(getattr(self, name)) > 0:
                raise SimulationError(f"{name}: expected a number > 0, got {getattr(self, name)!r}")
        if not 0 < self.contrast <= 1:
            raise SimulationError(f"contrast: expected a number in (0, 1], got {self.contrast!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (recorded in the manifest)."""
        import dataclasses

        return {
            f.name: (
                dataclasses.asdict(getattr(self, f.name)) if f.name in ("noise", "depth") else getattr(self, f.name)
            )
            for f in dataclasses.fields(self)
        }


@dataclass(frozen=True)
class RawAcquisition(Acquisition):
    """An :class:`Acquisition` plus what the camera recorded and estimated.

    Attributes
    ----------
    raw : ndarray (H, W) uint16
        The whole sensor's raw image (dark outside the rendered window).
    virtual_depth_map : ndarray float32
        Per-pixel virtual depth on the sensor grid at ``step_px`` (NaN where none).
    total_focus : ndarray float64
        The total-focus image on the same grid.
    lenses : LensDepth
        The per-lens estimate (depth, confidence, σ_px, holes with reasons).
    """

    raw: np.ndarray
    virtual_depth_map: np.ndarray
    total_focus: np.ndarray
    lenses: LensDepth


def board_window_px(camera: RawCamera, corners_mm: np.ndarray, *, margin_lenses: float = 2.0) -> tuple:
    """The sensor window ``(x0, y0, w, h)`` whose micro images can see the points ``corners_mm`` (N, 3).

    Parameters
    ----------
    camera : RawCamera
    corners_mm : ndarray (N, 3)
        Camera-frame points bounding the scene (e.g. the board's corners at every height).
    margin_lenses : float, default 2
        Extra margin in lens pitches beyond ``v_max`` pitches (see the module notes).
    """
    model = camera.projection_model()
    x, y, v = (np.asarray(a, dtype=np.float64).ravel() for a in model.to_virtual(np.asarray(corners_mm, float)))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(v)
    if not ok.any():
        raise SimulationError("board: no corner of the board maps onto the sensor (out of the camera's range)")
    pad = camera.mla.diameter_px * (float(np.nanmax(v[ok])) + margin_lenses)
    w, h = camera.sensor_size_px
    x0, x1 = max(int(np.floor(x[ok].min() - pad)), 0), min(int(np.ceil(x[ok].max() + pad)) + 1, w)
    y0, y1 = max(int(np.floor(y[ok].min() - pad)), 0), min(int(np.ceil(y[ok].max() + pad)) + 1, h)
    if x1 <= x0 or y1 <= y0:
        raise SimulationError("board: out of the camera's view")
    return (x0, y0, x1 - x0, y1 - y0)


def _points(model: Any, vmap: np.ndarray, step: int) -> tuple[np.ndarray, int]:
    rr, cc = np.nonzero(np.isfinite(vmap))
    pts = np.asarray(model.to_metric(cc * float(step), rr * float(step), vmap[rr, cc].astype(np.float64)), float)
    good = np.all(np.isfinite(pts), axis=1)
    return pts[good], int(np.count_nonzero(~good))


def iter_raw_capture(
    camera: RawCamera,
    scene: Scene,
    board_from_camera: np.ndarray,
    calibration: Any,
    *,
    window_px: tuple[int, int, int, int],
    count: int = 1,
    fidelity: RawFidelity = RawFidelity(),
    rng: np.random.Generator | int | None = 0,
) -> Iterator[RawAcquisition]:
    """Capture ``count`` raw-fidelity acquisitions of one pose (see the module notes).

    Parameters
    ----------
    camera : RawCamera
        The tracer's camera (true optics).
    scene : Scene
        The textured board in the camera frame (:func:`plenoptic.raw.stepped_board`).
    board_from_camera : ndarray (4, 4)
        The true pose, recorded with each acquisition.
    calibration : CameraCalibration or ProjectionModel
        The model the camera converts with (its ``model`` when a CameraCalibration).
    window_px : (x0, y0, w, h)
        The rendered window (:func:`board_window_px`).
    count : int, default 1
        Acquisitions (one render, fresh sensor noise each).
    fidelity : RawFidelity
        Rays, sensor, estimator, map step.
    rng : Generator or int
        Seeds of the sensor noise per acquisition (the ray jitter is seeded from it once).
    """
    if int(count) != count or count < 1:
        raise SimulationError(f"count: expected an integer >= 1, got {count!r}")
    gen = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    conv = getattr(calibration, "model", calibration)
    ray_seed = int(gen.integers(0, 2**31 - 1))
    e, _, _ = render_irradiance(
        camera, scene, rays_per_pixel=fidelity.rays_per_pixel, window_px=window_px, truth=False, seed=ray_seed
    )
    x0, y0, ww, hh = window_px
    w, h = camera.sensor_size_px
    calib = camera.calib_data()
    for _ in range(int(count)):
        seed = int(gen.integers(0, 2**31 - 1))
        win_raw, _ = expose(e, fidelity.noise, np.random.default_rng(seed), origin_px=(x0, y0))
        raw = np.zeros((h, w), dtype=np.uint16)
        raw[y0 : y0 + hh, x0 : x0 + ww] = win_raw
        # the camera knows its ADC: digital numbers as a fraction of full scale (a 12-bit raw in a
        # 16-bit container would otherwise sit at 1/16 of the estimator's levels)
        full_scale = float(2 ** int(fidelity.noise.adc_bits) - 1)
        res = estimate_virtual_depth(raw / full_scale, calib, settings=fidelity.depth, step_px=fidelity.step_px)
        # black pixels (nothing to see: the background beside the board) get no depth, as the micro
        # lenses that saw the board's edge would otherwise lend them its depth (a halo ~ a micro
        # image's footprint wide)
        vmap = np.where(np.nan_to_num(res.total_focus) >= fidelity.depth.min_level, res.virtual_depth_map, np.nan)
        vmap = vmap.astype(np.float32)
        pts, n_flagged = _points(conv, vmap, fidelity.step_px)
        lc = res.lenses.counts()
        counts = {
            "n_rendered_px": int(ww * hh),
            "n_lenses": int(len(res.lenses.ij)),
            **{f"n_lenses_{k}": v for k, v in lc.items()},
            "n_flagged": n_flagged,
            "n_points": int(len(pts)),
        }
        yield RawAcquisition(
            points_mm=pts,
            board_from_camera=np.asarray(board_from_camera, dtype=np.float64).copy(),
            seed=seed,
            counts=counts,
            raw=raw,
            virtual_depth_map=vmap,
            total_focus=res.total_focus,
            lenses=res.lenses,
        )
