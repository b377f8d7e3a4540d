"""Virtual depth → metric projection model of a focused (Raytrix-type) plenoptic camera.

The model is Heinze et al.'s, as summarised in seed 001 §2.4 (spaces I → IV, eqs. 2.12–2.18).
All lengths are millimetres, angles radians, float64 throughout.

Frames and chain (``to_metric``; ``to_virtual`` is its exact inverse)
--------------------------------------------------------------------
Space I  — sensor: pixel position ``(x_px, y_px)`` and virtual depth ``v`` (dimensionless).

Space II — metric, sensor aligned (seed 001 eq. 2.13)::

    x_II = (x_px - c_x) * pixel_size_mm,   y_II = (y_px - c_y) * pixel_size_mm
    z_II = v * B                           (distance of the virtual image behind the MLA)

  We express space II in a frame ``S`` whose origin lies on the sensor normal through the
  principal point, at the *nominal* main-lens position, a distance ``b_L0 = B_L - 2 B`` in front
  of the MLA (eq. 2.17 rearranged), with ``z`` pointing away from the scene::

    q_S = (x_II, y_II, z_II - 2 B + B_L)       # seed 001 eq. (2.17), the TCP is 2B behind the MLA

Remove tilt and shift (Scheimpflug, seed 001 Fig. 2.4–2.5): the main lens centre sits at
  ``(X_L, Y_L, 0)`` in ``S`` (``shift_x_mm``, ``shift_y_mm``) and its optical axis is rotated by
  ``R = R_x(theta_L) @ R_y(sigma_L)`` (``tilt_theta_rad`` about the sensor x axis, then
  ``tilt_sigma_rad`` about the sensor y axis; two small angles, no singularity at zero tilt)::

    q_L = R.T @ (q_S - (X_L, Y_L, 0))          # image point in the lens frame

Space III — undistorted, relative to the main lens principal plane. ``r`` is the lateral distance
  from the lens axis, which is therefore the distortion centre (eq. 2.14–2.15)::

    x_III = x_L * (1 + k1 r^2 + k2 r^4)        # seed 001 eq. (2.14)
    z_III = z_L + (1 + dd * v) * (d1 r^2 + d2 r^4)   # seed 001 eq. (2.15), z_d = v

  With every term zero ``z_III = b_L = B_L + (v - 2) B``, the image distance of the point.

Space IV — object space, the **camera frame** of DESIGN.md: origin at the main lens centre,
  ``+z`` along the lens axis toward the scene. Thin lens (seed 001 eq. 2.18) and the chief ray
  through the lens centre::

    Z = f_L z_III / (z_III - f_L),   X = x_III Z / z_III,   Y = y_III Z / z_III

  The lateral axes are those of the *upright* image a camera delivers (the physical inversion by
  the lens is undone by the read-out), so ``x_px`` grows with ``X`` and ``y_px`` with ``Y``: the
  camera frame is the usual computer-vision one (x right, y down, z forward).

``B_L`` comes from the focal length and the focus distance (seed 001 eq. 2.16), written in the
cancellation-free form ``B_L = 2 f_L / (1 + sqrt(1 - 4 f_L / T_L))``; ``T_L`` is the total
object-to-image distance of the plane in focus on the total covering plane (v = 2). ``T_L = inf``
(focus at infinity) gives ``B_L = f_L``. ``T_L < 4 f_L`` has no real solution and is refused.

Per-point flags
---------------
``to_metric`` / ``to_virtual`` return NaN rows for flagged points; the ``*_checked`` companions
return the values together with a :class:`PointStatus` code per point (``0`` = valid).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from _plenometry import atomic_write_bytes
from plenoptic.covariance import CovarianceError, ParameterCovariance
from plenoptic.optics import image_distance_from_conjugate_distance_mm

__all__ = [
    "ProjectionError",
    "CameraFileError",
    "PointStatus",
    "ProjectionModel",
    "default_camera",
    "image_distance_from_focus_mm",
    "image_distance_from_total_distance_mm",
    "OPTIONAL_TERMS",
    "read_calibration_covariance",
]

#: Optional model terms and the ProjectionModel fields each one switches on.
OPTIONAL_TERMS: dict[str, tuple[str, ...]] = {
    "tilt": ("tilt_theta_rad", "tilt_sigma_rad"),
    "shift": ("shift_x_mm", "shift_y_mm"),
    "k1": ("k1",),
    "k2": ("k2",),
    "d1": ("d1",),
    "d2": ("d2",),
    "dd": ("dd",),
}

# Allowance in v for the minimum-virtual-depth flag, so that a point computed at exactly
# v = min_virtual_depth survives a round trip (rounding is ~1e-13 in v).
_V_TOL = 1e-9


class ProjectionError(ValueError):
    """Invalid projection-model parameters or inputs."""


class CameraFileError(ProjectionError):
    """A camera TOML file is malformed, has unknown keys or misses required ones."""


class PointStatus(enum.IntEnum):
    """Per-point status returned by the ``*_checked`` methods."""

    OK = 0
    #: an input coordinate is NaN or infinite
    NONFINITE = 1
    #: virtual depth below ``min_virtual_depth`` (not measurable by the camera)
    BELOW_MIN_VIRTUAL_DEPTH = 2
    #: no real object/image: the point is behind the lens, inside the focal length or at infinity
    BEHIND_LENS = 3
    #: the iterative inverse of the lateral distortion did not converge (or left its monotonic range)
    NOT_CONVERGED = 4


def image_distance_from_total_distance_mm(focal_length_mm: float, focus_distance_mm: float) -> float:
    """Image distance ``B_L`` of the main lens focused at total distance ``T_L`` (seed 001 eq. 2.16).

    ``T_L`` is the thesis' focus distance: object to image, through the lens (not from the MLA,
    which is what :func:`plenoptic.refocus.image_distance_from_mla_focus_distance_mm` takes).
    The equation is :func:`plenoptic.optics.image_distance_from_conjugate_distance_mm`; this
    scalar form validates with :class:`ProjectionError` messages. Also importable under its
    earlier name ``image_distance_from_focus_mm``.

    Parameters
    ----------
    focal_length_mm : float
        Main-lens focal length ``f_L`` (mm, > 0).
    focus_distance_mm : float
        Total object-to-image distance ``T_L`` (mm, >= 4 f_L; ``inf`` for focus at infinity).

    Returns
    -------
    float
        ``B_L = T_L/2 (1 - sqrt(1 - 4 f_L/T_L))`` in mm, evaluated as
        ``2 f_L / (1 + sqrt(1 - 4 f_L / T_L))`` (same value, no cancellation).

    Raises
    ------
    ProjectionError
        If ``T_L < 4 f_L`` (no real image distance) or the inputs are not positive.
    """
    f = float(focal_length_mm)
    t = float(focus_distance_mm)
    if not (math.isfinite(f) and f > 0):
        raise ProjectionError(f"focal_length_mm: expected a finite value > 0, got {focal_length_mm!r}")
    if math.isnan(t) or t <= 0:
        raise ProjectionError(f"focus_distance_mm: expected a value > 0 (inf allowed), got {focus_distance_mm!r}")
    if t < 4.0 * f:
        raise ProjectionError(
            f"focus_distance_mm: T_L = {t:g} mm is below 4 f_L = {4 * f:g} mm; eq. (2.16) has no real "
            "image distance (a thin lens cannot focus closer than a total distance of 4 f)"
        )
    return float(image_distance_from_conjugate_distance_mm(f, t))  # seed 001 eq. (2.16)


#: The earlier name of :func:`image_distance_from_total_distance_mm` (kept: same function).
image_distance_from_focus_mm = image_distance_from_total_distance_mm


def _finite(name: str, value: Any, *, positive: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ProjectionError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(x) or (positive and x <= 0):
        raise ProjectionError(f"{name}: expected a finite number{' > 0' if positive else ''}, got {value!r}")
    return x


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ProjectionError(f"{name}: expected a pair (x, y), got {value!r}") from None
    return (_finite(f"{name}[0]", a), _finite(f"{name}[1]", b))


@dataclass(frozen=True)
class ProjectionModel:
    """Plenoptic projection model, sensor (pixels, virtual depth) ↔ camera frame (mm).

    Parameters
    ----------
    focal_length_mm : float
        Main-lens focal length ``f_L`` (mm).
    focus_distance_mm : float
        Focus distance ``T_L``: total object-to-image distance of the plane imaged at ``v = 2``
        (mm, ``>= 4 f_L``, ``inf`` allowed). Sets ``B_L`` (eq. 2.16).
    mla_sensor_distance_mm : float
        Distance ``B`` between micro-lens array and sensor (mm).
    pixel_size_mm : float
        Pixel pitch (mm), square pixels.
    principal_point_px : (float, float)
        Pixel coordinates ``(x, y)`` of the sensor-frame origin (the sensor centre, normally
        ``((W-1)/2, (H-1)/2)`` with pixel centres at integers). Fixed, not calibrated: the lens
        shift plays the role of a principal-point offset.
    sensor_size_px : (int, int)
        Sensor ``(width, height)`` in pixels.
    tilt_theta_rad, tilt_sigma_rad : float, default 0
        Main-lens tilt about the sensor x axis and then the sensor y axis (rad).
    shift_x_mm, shift_y_mm : float, default 0
        Main-lens centre (and distortion centre) relative to the sensor centre (mm).
    k1, k2 : float, default 0
        Lateral radial distortion, mm⁻² and mm⁻⁴ (eq. 2.14).
    d1, d2 : float, default 0
        Radial depth distortion, mm⁻¹ and mm⁻³ (``d1 r^2`` is in mm, eq. 2.15).
    dd : float, default 0
        Linear dependence of the depth distortion on the virtual depth (per unit of v, eq. 2.15).
    min_virtual_depth : float, default 2.0
        Smallest measurable virtual depth (seed 001 §2.2: 2 for a three-focus hexagonal MLA).
    f_number : float, optional
        Main-lens f-number ``F = f_L / D`` (seed 001 eq. 1.1; > 0). Not used by the projection:
        it sets the main lens' depth of field (:mod:`plenoptic.optics`). None: not recorded.

    Notes
    -----
    Every optional term is 0 by default and costs nothing while 0 (its arithmetic is skipped).
    """

    focal_length_mm: float
    focus_distance_mm: float
    mla_sensor_distance_mm: float
    pixel_size_mm: float
    principal_point_px: tuple[float, float]
    sensor_size_px: tuple[int, int]
    tilt_theta_rad: float = 0.0
    tilt_sigma_rad: float = 0.0
    shift_x_mm: float = 0.0
    shift_y_mm: float = 0.0
    k1: float = 0.0
    k2: float = 0.0
    d1: float = 0.0
    d2: float = 0.0
    dd: float = 0.0
    min_virtual_depth: float = 2.0
    f_number: float | None = None

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "focal_length_mm", _finite("focal_length_mm", self.focal_length_mm, positive=True))
        t = self.focus_distance_mm
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise ProjectionError(f"focus_distance_mm: expected a number, got {t!r}") from None
        s(self, "focus_distance_mm", t)
        s(self, "mla_sensor_distance_mm", _finite("mla_sensor_distance_mm", self.mla_sensor_distance_mm, positive=True))
        s(self, "pixel_size_mm", _finite("pixel_size_mm", self.pixel_size_mm, positive=True))
        s(self, "principal_point_px", _pair("principal_point_px", self.principal_point_px))
        try:
            w, h = self.sensor_size_px
            w_i, h_i = int(w), int(h)
        except (TypeError, ValueError):
            raise ProjectionError(
                f"sensor_size_px: expected (width, height) integers, got {self.sensor_size_px!r}"
            ) from None
        if w_i != w or h_i != h or w_i <= 0 or h_i <= 0:
            raise ProjectionError(
                f"sensor_size_px: expected positive integers (width, height), got {self.sensor_size_px!r}"
            )
        s(self, "sensor_size_px", (w_i, h_i))
        for name in ("tilt_theta_rad", "tilt_sigma_rad", "shift_x_mm", "shift_y_mm", "k1", "k2", "d1", "d2", "dd"):
            s(self, name, _finite(name, getattr(self, name)))
        for name in ("tilt_theta_rad", "tilt_sigma_rad"):
            if abs(getattr(self, name)) >= math.pi / 4:
                raise ProjectionError(f"{name}: expected |tilt| < pi/4 rad, got {getattr(self, name)!r}")
        s(self, "min_virtual_depth", _finite("min_virtual_depth", self.min_virtual_depth, positive=True))
        if self.f_number is not None:
            s(self, "f_number", _finite("f_number", self.f_number, positive=True))
        b_l = image_distance_from_total_distance_mm(self.focal_length_mm, self.focus_distance_mm)
        if b_l - 2.0 * self.mla_sensor_distance_mm <= 0:
            raise ProjectionError(
                f"mla_sensor_distance_mm: 2 B = {2 * self.mla_sensor_distance_mm:g} mm must be smaller than the "
                f"image distance B_L = {b_l:g} mm (the MLA would lie behind the main lens)"
            )
        # derived values live outside the dataclass fields (not in fields(), repr, eq or asdict)
        s(self, "_image_distance", b_l)
        s(self, "_rotation", None)

    # ------------------------------------------------------------------ derived quantities
    @property
    def image_distance_mm(self) -> float:
        """``B_L``: main-lens image distance of the total covering plane (v = 2), eq. (2.16), mm."""
        return self._image_distance

    @property
    def aperture_diameter_mm(self) -> float | None:
        """Main-lens aperture ``D = f_L / F`` (seed 001 eq. 1.1), mm; None without an f-number."""
        return None if self.f_number is None else self.focal_length_mm / self.f_number

    @property
    def mla_lens_distance_mm(self) -> float:
        """``b_L0 = B_L - 2 B``: distance from the main lens to the MLA (eq. 2.9 / 2.17), mm."""
        return self._image_distance - 2.0 * self.mla_sensor_distance_mm

    @property
    def focused_object_distance_mm(self) -> float:
        """Object distance imaged at ``v = 2`` on the lens axis, ``T_L - B_L`` (mm; inf at focus inf)."""
        return self.focus_distance_mm - self.image_distance_mm

    @property
    def lens_rotation(self) -> np.ndarray:
        """``R`` (3, 3): lens axes expressed in the sensor frame, ``R_x(theta) @ R_y(sigma)``."""
        if self._rotation is None:
            ct, st = math.cos(self.tilt_theta_rad), math.sin(self.tilt_theta_rad)
            cs, ss = math.cos(self.tilt_sigma_rad), math.sin(self.tilt_sigma_rad)
            rx = np.array([[1.0, 0.0, 0.0], [0.0, ct, -st], [0.0, st, ct]])
            ry = np.array([[cs, 0.0, ss], [0.0, 1.0, 0.0], [-ss, 0.0, cs]])
            object.__setattr__(self, "_rotation", rx @ ry)
        return self._rotation

    @property
    def active_terms(self) -> tuple[str, ...]:
        """Names of the optional terms (keys of :data:`OPTIONAL_TERMS`) with a non-zero value."""
        return tuple(t for t, names in OPTIONAL_TERMS.items() if any(getattr(self, n) != 0.0 for n in names))

    def replace(self, **changes: Any) -> ProjectionModel:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def image_distance_from_virtual_depth_mm(self, v: Any) -> np.ndarray:
        """On-axis image distance ``b_L = B_L + (v - 2) B`` (seed 001 eq. 2.9/2.17), mm."""
        v = np.asarray(v, dtype=np.float64)
        return self.image_distance_mm + (v - 2.0) * self.mla_sensor_distance_mm

    def object_distance_from_virtual_depth_mm(self, v: Any) -> np.ndarray:
        """On-axis object distance for virtual depth ``v`` with every optional term zero, mm.

        Thin lens (eq. 2.18) on ``b_L = B_L + (v - 2) B``; ``inf`` where ``b_L <= f_L``.

        Parameters
        ----------
        v : array_like
            Virtual depth (unitless, >= 2 in the camera's range).
        """
        b = self.image_distance_from_virtual_depth_mm(v)
        f = self.focal_length_mm
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(b > f, f * b / (b - f), np.inf)

    def virtual_depth_from_object_distance(self, distance_mm: Any) -> np.ndarray:
        """Inverse of :meth:`object_distance_from_virtual_depth_mm` (on axis, no optional terms).

        Parameters
        ----------
        distance_mm : array_like
            On-axis object distance from the main lens (mm).
        """
        a = np.asarray(distance_mm, dtype=np.float64)
        f = self.focal_length_mm
        with np.errstate(divide="ignore", invalid="ignore"):
            b = np.where(a > f, f * a / (a - f), np.nan)
        return (b - self.image_distance_mm) / self.mla_sensor_distance_mm + 2.0

    def in_sensor(self, x_px: Any, y_px: Any) -> np.ndarray:
        """Boolean mask: pixel position inside the sensor ``[-0.5, W-0.5] x [-0.5, H-0.5]``."""
        x = np.asarray(x_px, dtype=np.float64)
        y = np.asarray(y_px, dtype=np.float64)
        w, h = self.sensor_size_px
        return (x >= -0.5) & (x <= w - 0.5) & (y >= -0.5) & (y <= h - 0.5)

    # ------------------------------------------------------------------ space I -> IV
    def metric_raw(self, x_px: np.ndarray, y_px: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sensor → camera frame, vectorised, without validation or status flags.

        The arithmetic of :meth:`to_metric` alone, for callers that evaluate the chain many
        times on arrays already checked (the calibration solver's finite differences). Points
        outside the model's domain come out as they fall (inf/NaN or behind the lens); use
        :meth:`to_metric_checked` to have them flagged.

        Parameters
        ----------
        x_px, y_px : ndarray (N,)
            Sensor coordinates, px (float64).
        v : ndarray (N,)
            Virtual depth (dimensionless).

        Returns
        -------
        points_mm : ndarray (N, 3)
            Camera frame, mm.
        z3_mm : ndarray (N,)
            The image-side distance ``z_III`` before the thin lens (mm); a point maps in front
            of the lens only where it exceeds ``focal_length_mm``.
        """
        p = self.pixel_size_mm
        cx, cy = self.principal_point_px
        B = self.mla_sensor_distance_mm
        x = (x_px - cx) * p  # seed 001 eq. (2.13), lateral
        y = (y_px - cy) * p
        z = v * B + self.mla_lens_distance_mm  # eq. (2.13) + (2.17): z_II - 2B + B_L
        if self.shift_x_mm != 0.0 or self.shift_y_mm != 0.0:
            x = x - self.shift_x_mm
            y = y - self.shift_y_mm
        if self.tilt_theta_rad != 0.0 or self.tilt_sigma_rad != 0.0:
            r = self.lens_rotation  # q_L = R^T q_S
            x, y, z = (
                r[0, 0] * x + r[1, 0] * y + r[2, 0] * z,
                r[0, 1] * x + r[1, 1] * y + r[2, 1] * z,
                r[0, 2] * x + r[1, 2] * y + r[2, 2] * z,
            )
        lateral = self.k1 != 0.0 or self.k2 != 0.0
        depth = self.d1 != 0.0 or self.d2 != 0.0
        if lateral or depth:
            r2 = x * x + y * y
            if depth:  # seed 001 eq. (2.15), z_d = v
                z = z + (1.0 + self.dd * v) * (self.d1 + self.d2 * r2) * r2
            if lateral:  # seed 001 eq. (2.14)
                s = 1.0 + (self.k1 + self.k2 * r2) * r2
                x = x * s
                y = y * s
        f = self.focal_length_mm
        with np.errstate(divide="ignore", invalid="ignore"):
            m = f / (z - f)  # thin lens, eq. (2.18): Z = f z/(z - f) = m z; X = x Z/z = m x
        return np.stack([x * m, y * m, z * m], axis=-1), z

    def to_metric_checked(self, x_px: Any, y_px: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
        """Sensor (pixels, virtual depth) → camera frame, with a status code per point.

        Parameters
        ----------
        x_px, y_px, v : array_like, shape (N,)
            Pixel coordinates and virtual depth (broadcast together; scalars allowed).

        Returns
        -------
        points_mm : ndarray, shape (N, 3)
            Camera-frame points (mm); NaN rows where ``status != 0``.
        status : ndarray of uint8, shape (N,)
            :class:`PointStatus` codes: NONFINITE, BELOW_MIN_VIRTUAL_DEPTH (``v < min_virtual_depth``),
            BEHIND_LENS (undistorted image distance ``<= f_L``: object at or beyond infinity).
        """
        x, y, v = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (x_px, y_px, v))
        try:
            x, y, v = np.broadcast_arrays(x, y, v)
        except ValueError:
            raise ProjectionError(
                f"x_px, y_px, v: expected arrays of one length, got shapes {x.shape}, {y.shape}, {v.shape}"
            ) from None
        if x.ndim != 1:
            raise ProjectionError(f"x_px, y_px, v: expected 1-D arrays, got shape {x.shape}")
        status = np.zeros(x.shape, dtype=np.uint8)
        finite = np.isfinite(x) & np.isfinite(y) & np.isfinite(v)
        status[~finite] = PointStatus.NONFINITE
        low = finite & (v < self.min_virtual_depth - _V_TOL)
        status[low] = PointStatus.BELOW_MIN_VIRTUAL_DEPTH
        with np.errstate(invalid="ignore"):
            pts, z3 = self.metric_raw(x, y, v)
            # rows finite column by column: np.isfinite(pts).all(axis=1) costs 10x more (numpy 2.4)
            finite_rows = np.isfinite(pts[:, 0]) & np.isfinite(pts[:, 1]) & np.isfinite(pts[:, 2])
            behind = (status == 0) & ~(z3 > self.focal_length_mm) | ((status == 0) & ~finite_rows)
        status[behind] = PointStatus.BEHIND_LENS
        pts[status != 0] = np.nan
        return pts, status

    def to_metric(self, x_px: Any, y_px: Any, v: Any) -> np.ndarray:
        """Sensor (pixels, virtual depth) → camera frame (mm), shape (N, 3); NaN rows where flagged.

        See :meth:`to_metric_checked` for the flags and the module docstring for the chain.
        """
        return self.to_metric_checked(x_px, y_px, v)[0]

    # ------------------------------------------------------------------ space IV -> I
    def to_virtual_checked(
        self, points_mm: Any, *, tol_mm: float = 1e-14, max_iter: int = 50
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Camera frame (mm) → sensor (pixels, virtual depth), with a status code per point.

        The thin lens, tilt, shift and depth distortion invert in closed form; the lateral
        distortion ``r (1 + k1 r^2 + k2 r^4)`` is inverted by Newton's method on the radius.

        Parameters
        ----------
        points_mm : array_like, shape (N, 3) or (3,)
            Camera-frame points (mm).
        tol_mm : float, default 1e-14
            Newton stops when the radius update is below ``tol_mm * (1 + r)`` (mm on the image side).
        max_iter : int, default 50
            Newton iteration limit; points still moving are flagged NOT_CONVERGED.

        Returns
        -------
        x_px, y_px, v : ndarray, shape (N,)
            NaN where ``status != 0``.
        status : ndarray of uint8, shape (N,)
            :class:`PointStatus` codes: NONFINITE, BEHIND_LENS (``Z <= f_L``: no real image),
            NOT_CONVERGED, BELOW_MIN_VIRTUAL_DEPTH (``v < min_virtual_depth``).
        """
        pts = np.asarray(points_mm, dtype=np.float64)
        if pts.ndim == 1 and pts.shape == (3,):
            pts = pts[None, :]
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ProjectionError(f"points_mm: expected shape (N, 3), got {pts.shape}")
        xp, yp, v, status = self.virtual_raw(pts, tol_mm=tol_mm, max_iter=max_iter)
        with np.errstate(invalid="ignore"):
            low = (status == 0) & ~(v >= self.min_virtual_depth - _V_TOL)
        status[low] = PointStatus.BELOW_MIN_VIRTUAL_DEPTH
        bad = status != 0
        xp[bad] = np.nan
        yp[bad] = np.nan
        v[bad] = np.nan
        return xp, yp, v, status

    def metric_jacobian(self, x_px: np.ndarray, y_px: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``∂P/∂(x_px, y_px, v)`` of :meth:`metric_raw` by central differences, (N, 3, 3).

        Steps: 1e-3 px laterally (the chain is smooth on the pixel scale) and
        ``1e-6 · max(|v|, 1)`` in virtual depth.

        Parameters
        ----------
        x_px, y_px, v : ndarray (N,)
            Sensor coordinates (px) and virtual depth.

        Returns
        -------
        ndarray (N, 3, 3)
            ``J[n, i, k] = ∂P_i / ∂o_k`` with ``o = (x_px, y_px, v)``; mm/px and mm per unit v.
        """
        n = len(v)
        J = np.empty((n, 3, 3))
        hx = 1e-3  # px; the chain is smooth on the pixel scale
        hv = 1e-6 * np.maximum(np.abs(v), 1.0)
        Pp, _ = self.metric_raw(x_px + hx, y_px, v)
        Pm, _ = self.metric_raw(x_px - hx, y_px, v)
        J[:, :, 0] = (Pp - Pm) / (2 * hx)
        Pp, _ = self.metric_raw(x_px, y_px + hx, v)
        Pm, _ = self.metric_raw(x_px, y_px - hx, v)
        J[:, :, 1] = (Pp - Pm) / (2 * hx)
        Pp, _ = self.metric_raw(x_px, y_px, v + hv)
        Pm, _ = self.metric_raw(x_px, y_px, v - hv)
        J[:, :, 2] = (Pp - Pm) / (2 * hv)[:, None]
        return J

    def virtual_raw(
        self, pts: np.ndarray, *, tol_mm: float = 1e-14, max_iter: int = 50
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Camera frame → sensor, vectorised, without the minimum-virtual-depth flag.

        The inverse chain of :meth:`to_virtual_checked` on an (N, 3) float64 array, for callers
        that need finite values below ``min_virtual_depth`` (the calibration solver on predicted
        points). Non-finite points, points behind the lens and a radial-distortion inverse that
        does not converge are flagged in ``status``.

        Parameters
        ----------
        pts : ndarray (N, 3)
            Camera frame, mm.
        tol_mm : float, default 1e-14
            Relative tolerance of the Newton inversion of the lateral distortion (eq. 2.14).
        max_iter : int, default 50
            Its iteration limit.

        Returns
        -------
        x_px, y_px, v : ndarray (N,)
        status : ndarray (N,) of uint8
            :class:`PointStatus` codes (0 = ok; ``BELOW_MIN_VIRTUAL_DEPTH`` is never set here).
        """
        n = pts.shape[0]
        status = np.zeros(n, dtype=np.uint8)
        finite = np.isfinite(pts).all(axis=1)
        status[~finite] = PointStatus.NONFINITE
        f = self.focal_length_mm
        with np.errstate(invalid="ignore"):
            behind = finite & ~(pts[:, 2] > f)
        status[behind] = PointStatus.BEHIND_LENS
        ok = status == 0
        X = np.where(ok, pts[:, 0], 0.0)
        Y = np.where(ok, pts[:, 1], 0.0)
        Z = np.where(ok, pts[:, 2], 2.0 * f)
        m = f / (Z - f)  # thin lens inverse: z_III = f Z/(Z - f) = m Z, x_III = m X
        x, y, z = X * m, Y * m, Z * m
        lateral = self.k1 != 0.0 or self.k2 != 0.0
        depth = self.d1 != 0.0 or self.d2 != 0.0
        if lateral:  # invert eq. (2.14): solve r (1 + k1 r^2 + k2 r^4) = r_u
            ru = np.hypot(x, y)
            r = ru.copy()
            active = ok & (ru > 0)
            conv = ~active
            k1, k2 = self.k1, self.k2
            for _ in range(int(max_iter)):
                idx = np.flatnonzero(~conv)
                if idx.size == 0:
                    break
                ri = r[idx]
                r2 = ri * ri
                g = ri * (1.0 + (k1 + k2 * r2) * r2) - ru[idx]
                dg = 1.0 + (3.0 * k1 + 5.0 * k2 * r2) * r2
                bad = ~(dg > 0)
                step = np.where(bad, 0.0, g / np.where(bad, 1.0, dg))
                r[idx] = ri - step
                done = np.abs(step) <= tol_mm * (1.0 + ri)
                conv[idx[done & ~bad]] = True
                # a non-positive derivative means the polynomial folded: no unique inverse
                status[idx[bad]] = PointStatus.NOT_CONVERGED
                conv[idx[bad]] = True
            r2 = r * r
            dg = 1.0 + (3.0 * k1 + 5.0 * k2 * r2) * r2
            status[ok & ~conv] = PointStatus.NOT_CONVERGED
            status[ok & conv & ~(dg > 0)] = PointStatus.NOT_CONVERGED
            with np.errstate(invalid="ignore", divide="ignore"):
                scale = np.where(ru > 0, r / np.where(ru > 0, ru, 1.0), 1.0)
            x = x * scale
            y = y * scale
        tilted = self.tilt_theta_rad != 0.0 or self.tilt_sigma_rad != 0.0
        R = self.lens_rotation if tilted else np.eye(3)
        B = self.mla_sensor_distance_mm
        bl0 = self.mla_lens_distance_mm
        if depth:
            # invert eq. (2.15): z3 = z + (1 + dd v) D with v linear in z through the rotation
            r2 = x * x + y * y
            D = (self.d1 + self.d2 * r2) * r2
            dd = self.dd
            num = z - D - dd * D * (R[2, 0] * x + R[2, 1] * y - bl0) / B
            z = num / (1.0 + dd * D * R[2, 2] / B)
        if tilted:  # q_S = R q_L
            x, y, z = (
                R[0, 0] * x + R[0, 1] * y + R[0, 2] * z,
                R[1, 0] * x + R[1, 1] * y + R[1, 2] * z,
                R[2, 0] * x + R[2, 1] * y + R[2, 2] * z,
            )
        if self.shift_x_mm != 0.0 or self.shift_y_mm != 0.0:
            x = x + self.shift_x_mm
            y = y + self.shift_y_mm
        p = self.pixel_size_mm
        cx, cy = self.principal_point_px
        xp = x / p + cx
        yp = y / p + cy
        v = (z - bl0) / B
        return xp, yp, v, status

    def to_virtual(self, points_mm: Any, **kwargs: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Camera frame (mm) → ``(x_px, y_px, v)``; NaN where flagged (see :meth:`to_virtual_checked`)."""
        xp, yp, v, _ = self.to_virtual_checked(points_mm, **kwargs)
        return xp, yp, v

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, Any]:
        """The ``[camera]`` table of a camera file: key → value, units in the key names."""
        return {
            "focal_length_mm": self.focal_length_mm,
            "focus_distance_mm": self.focus_distance_mm,
            "mla_sensor_distance_mm": self.mla_sensor_distance_mm,
            "pixel_size_mm": self.pixel_size_mm,
            "principal_point_x_px": self.principal_point_px[0],
            "principal_point_y_px": self.principal_point_px[1],
            "sensor_width_px": self.sensor_size_px[0],
            "sensor_height_px": self.sensor_size_px[1],
            "min_virtual_depth": self.min_virtual_depth,
            "tilt_theta_rad": self.tilt_theta_rad,
            "tilt_sigma_rad": self.tilt_sigma_rad,
            "shift_x_mm": self.shift_x_mm,
            "shift_y_mm": self.shift_y_mm,
            "k1_per_mm2": self.k1,
            "k2_per_mm4": self.k2,
            "d1_per_mm": self.d1,
            "d2_per_mm3": self.d2,
            "dd_per_virtual_depth": self.dd,
            # optional: a camera file without it (older ones) reads back as None
            **({} if self.f_number is None else {"f_number": self.f_number}),
        }

    @classmethod
    def from_dict(cls, table: dict[str, Any], *, source: str = "camera table") -> ProjectionModel:
        """Build from a ``[camera]`` table (see :meth:`to_dict`); unknown keys are refused."""
        if not isinstance(table, dict):
            raise CameraFileError(f"{source}: expected a table [camera], got {type(table).__name__}")
        known = set(_CAMERA_KEYS)
        unknown = sorted(set(table) - known)
        if unknown:
            raise CameraFileError(
                f"{source}: unknown key(s) in [camera]: {', '.join(unknown)}; allowed: {', '.join(_CAMERA_KEYS)}"
            )
        missing = [k for k in _REQUIRED_KEYS if k not in table]
        if missing:
            raise CameraFileError(f"{source}: missing required key(s) in [camera]: {', '.join(missing)}")
        for k, val in table.items():
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                raise CameraFileError(f"{source}: [camera].{k}: expected a number, got {val!r}")
        t = dict(table)
        kwargs = {
            "focal_length_mm": t["focal_length_mm"],
            "focus_distance_mm": t["focus_distance_mm"],
            "mla_sensor_distance_mm": t["mla_sensor_distance_mm"],
            "pixel_size_mm": t["pixel_size_mm"],
            "sensor_size_px": (t["sensor_width_px"], t["sensor_height_px"]),
            "principal_point_px": (
                t.get("principal_point_x_px", (t["sensor_width_px"] - 1) / 2.0),
                t.get("principal_point_y_px", (t["sensor_height_px"] - 1) / 2.0),
            ),
        }
        for key, attr in _OPTIONAL_KEYS.items():
            if key in t:
                kwargs[attr] = t[key]
        try:
            return cls(**kwargs)
        except CameraFileError:
            raise
        except ProjectionError as exc:
            raise CameraFileError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> ProjectionModel:
        """Read a camera file (TOML with a ``[camera]`` table; an optional ``[calibration]`` table
        with the documented informational keys is accepted and ignored).

        Raises
        ------
        CameraFileError
            Malformed TOML, unknown tables/keys, missing keys or invalid values.
        OSError
            The file cannot be read.
        """
        path = Path(path)
        with open(path, "rb") as fh:
            try:
                doc = tomllib.load(fh)
            except tomllib.TOMLDecodeError as exc:
                raise CameraFileError(f"{path}: not valid TOML ({exc})") from None
        unknown = sorted(set(doc) - {"camera", "calibration", "mla"})  # [mla]: plenoptic.raw.camera_file
        if unknown:
            raise CameraFileError(
                f"{path}: unknown table(s)/key(s) {', '.join(unknown)}; expected [camera] and optionally [calibration], [mla]"
            )
        if "camera" not in doc:
            raise CameraFileError(f"{path}: missing the [camera] table")
        if "calibration" in doc:
            cal = doc["calibration"]
            if not isinstance(cal, dict):
                raise CameraFileError(f"{path}: [calibration] must be a table")
            bad = sorted(set(cal) - set(CALIBRATION_INFO_KEYS) - {"covariance"})
            if bad:
                raise CameraFileError(
                    f"{path}: unknown key(s) in [calibration]: {', '.join(bad)}; allowed: {', '.join(CALIBRATION_INFO_KEYS)}"
                    ", covariance"
                )
        return cls.from_dict(doc["camera"], source=str(path))

    def to_toml(
        self,
        path: str | os.PathLike,
        *,
        overwrite: bool = False,
        calibration_info: dict | None = None,
        covariance: ParameterCovariance | None = None,
    ) -> Path:
        """Write the camera file atomically (temp file + ``os.replace``).

        Parameters
        ----------
        path : path-like
            Output file.
        overwrite : bool, default False
            Refuse to replace an existing file unless True.
        calibration_info : dict, optional
            Informational ``[calibration]`` table (keys from ``CALIBRATION_INFO_KEYS``).
        covariance : ParameterCovariance, optional
            The calibrated parameters' covariance, written as ``[calibration.covariance]`` (read
            back with :func:`read_calibration_covariance`).

        Returns
        -------
        pathlib.Path
        """
        import tomli_w

        path = Path(path)
        if path.exists() and not overwrite:
            raise FileExistsError(f"{path}: output exists; pass overwrite=True (CLI: --overwrite) to replace it")
        doc: dict[str, Any] = {"camera": self.to_dict()}
        if calibration_info:
            bad = sorted(set(calibration_info) - set(CALIBRATION_INFO_KEYS))
            if bad:
                raise CameraFileError(
                    f"calibration_info: unknown key(s) {', '.join(bad)}; allowed: {', '.join(CALIBRATION_INFO_KEYS)}"
                )
            doc["calibration"] = dict(calibration_info)
        if covariance is not None:
            doc.setdefault("calibration", {})["covariance"] = covariance.to_table()
        text = _CAMERA_HEADER + tomli_w.dumps(doc)
        atomic_write_bytes(path, text.encode("utf-8"))
        return path


_REQUIRED_KEYS = (
    "focal_length_mm",
    "focus_distance_mm",
    "mla_sensor_distance_mm",
    "pixel_size_mm",
    "sensor_width_px",
    "sensor_height_px",
)
_OPTIONAL_KEYS = {
    "min_virtual_depth": "min_virtual_depth",
    "tilt_theta_rad": "tilt_theta_rad",
    "tilt_sigma_rad": "tilt_sigma_rad",
    "shift_x_mm": "shift_x_mm",
    "shift_y_mm": "shift_y_mm",
    "k1_per_mm2": "k1",
    "k2_per_mm4": "k2",
    "d1_per_mm": "d1",
    "d2_per_mm3": "d2",
    "dd_per_virtual_depth": "dd",
    "f_number": "f_number",
}
_CAMERA_KEYS = _REQUIRED_KEYS + ("principal_point_x_px", "principal_point_y_px") + tuple(_OPTIONAL_KEYS)

#: Keys allowed in the informational ``[calibration]`` table of a camera file.
CALIBRATION_INFO_KEYS = (
    "source",
    "terms",
    "n_poses",
    "n_points",
    "mean_distance_mm",
    "std_distance_mm",
    "max_distance_mm",
    "max_below_10_mean",
    "reduced_chi2",
)

_CAMERA_HEADER = """\
# plenometry camera file (plenoptic projection model, seed 001 section 2.4).
# [camera]: lengths in mm, angles in rad, pixel coordinates with pixel centres at integers.
#   focus_distance_mm = T_L, total object-to-image distance of the plane seen at v = 2 (eq. 2.16)
#   mla_sensor_distance_mm = B; principal point = sensor-frame origin (default: sensor centre)
#   optional terms (0 = off): tilt_theta_rad/tilt_sigma_rad (lens tilt about sensor x then y),
#   shift_x_mm/shift_y_mm (lens and distortion centre), k1_per_mm2/k2_per_mm4 (eq. 2.14),
#   d1_per_mm/d2_per_mm3/dd_per_virtual_depth (eq. 2.15); min_virtual_depth (default 2);
#   f_number (optional): main-lens f-number F = f_L / D (eq. 1.1), for its depth of field.
"""


def default_camera() -> ProjectionModel:
    """The suite's default camera: a Raytrix-like focused plenoptic camera, all terms off.

    Choice and reasoning (all numbers on the lens axis, zero-term model)
    --------------------------------------------------------------------
    - Sensor 1920 × 1200 px (2.3 MP) with 12 µm pixels: 23.04 × 14.40 mm.
    - Main lens ``f_L = 25 mm``. The 210 mm board at 450 mm images to 210·25/425 = 12.35 mm,
      i.e. 1029 of the 1200 rows; at 750 mm to 7.24 mm (603 rows): the board is whole in view
      at both thesis distances, with margin.
    - ``T_L = 1025 mm`` puts ``v = 2`` (the far limit of measurement, seed 001 §2.2) at an object
      distance of 999.4 mm: ``B_L = 25.641 mm`` (eq. 2.16), ``T_L - B_L = 999.36 mm``.
      Objects farther than that have ``v < 2`` and are not measured; the focus distance is
      therefore chosen at the far end of the 400–1000 mm working range.
    - ``B = 0.1 mm``: the image distance grows by 1.03 mm from 1000 mm to 400 mm
      (``f a / (a - f)``), so ``v`` spans 2.0 → 12.3 over 1000 → 400 mm
      (v ≈ 4.2 at 750 mm, 10.3 at 450 mm).

    The virtual-depth range over a fixed distance range scales as ``f_L^2 / B`` and the field of
    view as ``sensor / f_L``; meeting both requirements with a ~2 MP sensor is what forces the
    large 12 µm pixel. ``B`` is smaller than in real Raytrix cameras (≈ 0.3–0.4 mm with longer
    lenses) for the same reason.
    - ``F = 2`` (aperture 12.5 mm): ASSUMED. The thesis (seed 001) names no main-lens f-number
      for its camera (it treats the Raytrix as a black box, chapter 2 intro) and gives only the rule that
      the main lens' f-number should match the micro lenses' (§1.4, eq. 1.1). f/2 is the main
      lens of the suite's raw-image camera (:func:`plenoptic.raw.r12_like_camera`, exit pupil
      ``f_L / 2``); it only sets the main lens' depth of field (the projection does not use it).

    Returns
    -------
    ProjectionModel
    """
    return ProjectionModel(
        focal_length_mm=25.0,
        focus_distance_mm=1025.0,
        mla_sensor_distance_mm=0.1,
        pixel_size_mm=0.012,
        principal_point_px=(959.5, 599.5),
        sensor_size_px=(1920, 1200),
        f_number=2.0,
    )


def read_calibration_covariance(path: str | os.PathLike) -> ParameterCovariance | None:
    """The ``[calibration.covariance]`` table of a camera file, or None when it has none.

    Parameters
    ----------
    path : path-like
        A camera file written by :meth:`ProjectionModel.to_toml` (``plenometry calibrate``).

    Raises
    ------
    CameraFileError
        The file is not a valid camera file, or its covariance table is malformed.
    """
    ProjectionModel.from_toml(path)  # the same checks as for the camera itself
    with open(path, "rb") as fh:
        cal = tomllib.load(fh).get("calibration", {})
    if "covariance" not in cal:
        return None
    try:
        return ParameterCovariance.from_table(cal["covariance"], source=f"{path}: [calibration.covariance]")
    except CovarianceError as exc:
        raise CameraFileError(str(exc)) from None
