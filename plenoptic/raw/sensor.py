"""Sensor model: photo-electrons, shot noise, read noise, gain, ADC quantisation, optional Bayer mosaic.

The tracer hands over the relative irradiance ``E`` of each pixel (1 = a pixel that sees the whole
exit pupil through its micro lens on the axis, a white Lambertian surface under illuminance 1). The
sensor turns it into a digital number::

    mean electrons   μ = E · white_level_e · channel_response[colour]
    electrons        n = Poisson(μ) + Normal(0, read_noise_e)      (clipped to [0, full_well_e])
    digital number   DN = round(n / gain_e_per_dn) + black_level_dn (clipped to [0, 2^adc_bits − 1])

Defaults are physical values of a 5.5 µm global-shutter CMOS sensor of the kind an R12 carries
(CMOSIS CMV12000 data-sheet class: full well 13.5 ke⁻, read noise 13 e⁻, 12-bit ADC); the white
level (60 % of full well) is an exposure choice, not a fit. Photo-response non-uniformity and dark
current are neglected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from _plenometry import as_generator
from plenoptic.raw.camera import RawError

__all__ = ["SensorNoise", "expose", "bayer_colours", "BAYER_PATTERNS"]

#: colour index (0 R, 1 G, 2 B) of the 2×2 cell, row-major, for each pattern
BAYER_PATTERNS = {"RGGB": (0, 1, 1, 2), "BGGR": (2, 1, 1, 0), "GRBG": (1, 0, 2, 1), "GBRG": (1, 2, 0, 1)}


@dataclass(frozen=True)
class SensorNoise:
    """Sensor parameters (see the module notes).

    Parameters
    ----------
    white_level_e : float, default 8100
        Mean electrons of a fully lit on-axis pixel under a white surface at illuminance 1.
    full_well_e : float, default 13500
    read_noise_e : float, default 13
        Read noise σ in electrons.
    gain_e_per_dn : float, default 13500 / 4095
    adc_bits : int, default 12
    black_level_dn : float, default 0
    bayer : str or None, default None
        ``"RGGB"``, ``"BGGR"``, ``"GRBG"``, ``"GBRG"`` (pattern at absolute pixel (0, 0)) or None (mono).
    channel_response : (float, float, float), default (0.55, 1.0, 0.7)
        Relative response of R, G, B pixels to the (grey) scene.
    shot_noise : bool, default True
    """

    white_level_e: float = 8100.0
    full_well_e: float = 13500.0
    read_noise_e: float = 13.0
    gain_e_per_dn: float = 13500.0 / 4095.0
    adc_bits: int = 12
    black_level_dn: float = 0.0
    bayer: str | None = None
    channel_response: tuple[float, float, float] = (0.55, 1.0, 0.7)
    shot_noise: bool = True

    def __post_init__(self) -> None:
        for n in ("white_level_e", "full_well_e", "gain_e_per_dn"):
            v = getattr(self, n)
            if not (math.isfinite(v) and v > 0):
                raise RawError(f"{n}: expected a finite number > 0, got {v!r}")
        if not (math.isfinite(self.read_noise_e) and self.read_noise_e >= 0):
            raise RawError(f"read_noise_e: expected a finite number >= 0, got {self.read_noise_e!r}")
        if int(self.adc_bits) != self.adc_bits or not 1 <= self.adc_bits <= 16:
            raise RawError(f"adc_bits: expected an integer in 1..16, got {self.adc_bits!r}")
        if self.bayer is not None and self.bayer not in BAYER_PATTERNS:
            raise RawError(f"bayer: expected one of {sorted(BAYER_PATTERNS)} or None, got {self.bayer!r}")


def bayer_colours(shape, pattern: str, origin_px=(0, 0)) -> np.ndarray:
    """Colour index (0 R, 1 G, 2 B) of each pixel of a window at ``origin_px`` (x, y) of the sensor."""
    cell = np.asarray(BAYER_PATTERNS[pattern]).reshape(2, 2)
    h, w = shape
    yy = (np.arange(h) + int(origin_px[1])) % 2
    xx = (np.arange(w) + int(origin_px[0])) % 2
    return cell[yy[:, None], xx[None, :]]


def expose(irradiance, noise: SensorNoise, rng=0, *, origin_px=(0, 0)) -> tuple[np.ndarray, np.ndarray]:
    """Digitise a relative-irradiance image.

    Parameters
    ----------
    irradiance : ndarray (H, W)
        Relative irradiance ``E`` (float64, >= 0).
    noise : SensorNoise
    rng : Generator or int
    origin_px : (int, int)
        Sensor position (x, y) of the window's first pixel (fixes the Bayer phase).

    Returns
    -------
    raw : ndarray (H, W) uint16
        Digital numbers.
    mean_e : ndarray (H, W) float64
        Expected electrons before noise (for tests and SNR figures).
    """
    e = np.asarray(irradiance, dtype=np.float64)
    g = as_generator(rng, error=RawError)
    mean = e * noise.white_level_e
    if noise.bayer is not None:
        mean = mean * np.asarray(noise.channel_response)[bayer_colours(e.shape, noise.bayer, origin_px)]
    n = g.poisson(np.clip(mean, 0, None)).astype(np.float64) if noise.shot_noise else mean.copy()
    if noise.read_noise_e > 0:
        n += g.normal(0.0, noise.read_noise_e, n.shape)
    # in place: a 12.5 MP frame is 100 MB per temporary (same values as the out-of-place chain)
    np.clip(n, 0.0, noise.full_well_e, out=n)
    np.divide(n, noise.gain_e_per_dn, out=n)
    np.rint(n, out=n)
    n += noise.black_level_dn
    np.clip(n, 0, 2 ** int(noise.adc_bits) - 1, out=n)
    return n.astype(np.uint16), mean
