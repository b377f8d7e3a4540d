"""Run configurations as commented TOML: the shared readers/writers and ``[simulate]``.

DESIGN: every command can write its defaults (``--write-spec``) so a user starts from a file.
This module holds :class:`RunConfigError`, the key checks and table writer every run
configuration uses, and :class:`SimulateSettings` (the options of ``plenometry simulate``);
the ``[demo]`` table lives with :class:`~reports.workflows.demo_config.DemoConfig`. Every written key carries a comment; keys whose value is "not set"
(``None``: the command's own default) are written commented out with an example. Reading rejects
unknown keys by name and lists the known ones. Writes are atomic and refuse to overwrite an
existing file unless ``overwrite=True``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from _plenometry import atomic_write_bytes, read_toml_table, toml_value

__all__ = [
    "RunConfigError",
    "SimulateSettings",
    "as_float",
    "as_int",
    "as_str",
    "check_known",
    "read_table",
    "table_lines",
    "write_text",
]


class RunConfigError(ValueError):
    """A run configuration file (or value) is invalid; the message names the key."""


# ----------------------------------------------------------------------------- helpers
def table_lines(table: str, data: dict[str, Any], docs: dict[str, tuple[str, Any]]) -> list[str]:
    """``[table]`` with one ``# comment`` per key; a ``None`` value is written commented out."""
    lines = [f"[{table}]"]
    for key, (comment, example) in docs.items():
        lines.append(f"# {comment}")
        value = data.get(key)
        if value is None:
            lines.append(f"# {key} = {toml_value(example)}")
        else:
            lines.append(f"{key} = {toml_value(value)}")
    return lines


def read_table(path: str | os.PathLike[str], table: str) -> dict[str, Any]:
    """The ``[table]`` of the TOML file ``path``; a missing file or table is a :class:`RunConfigError`."""
    return read_toml_table(path, table, RunConfigError)


def check_known(where: str, data: dict[str, Any], known: list[str]) -> None:
    """Refuse keys of ``data`` not in ``known``, naming them and the known ones."""
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise RunConfigError(f"{where}: unknown key(s) {unknown}; known keys: {sorted(known)}")


def write_text(path: str | os.PathLike[str], text: str, overwrite: bool) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; an existing file only with ``overwrite``.

    The directory of ``path`` must exist (:class:`FileNotFoundError` otherwise).
    """
    return atomic_write_bytes(path, text.encode("utf-8"), overwrite=overwrite, make_parents=False)


def as_int(where: str, value: Any, minimum: int | None = None) -> int:
    """``value`` as an int (not a bool) >= ``minimum``; the error names ``where``."""
    if isinstance(value, bool) or not isinstance(value, int) or (minimum is not None and value < minimum):
        need = "an integer" + (f" >= {minimum}" if minimum is not None else "")
        raise RunConfigError(f"{where}: expected {need}, got {value!r}")
    return int(value)


def as_float(where: str, value: Any) -> float:
    """``value`` as a finite float (not a bool); the error names ``where``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RunConfigError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def as_str(where: str, value: Any, choices: tuple[str, ...] | None = None) -> str:
    """``value`` as a string (one of ``choices`` when given); the error names ``where``."""
    if not isinstance(value, str) or (choices is not None and value not in choices):
        need = f"one of {list(choices)}" if choices else "a string"
        raise RunConfigError(f"{where}: expected {need}, got {value!r}")
    return value


# ----------------------------------------------------------------------------- [simulate]
_SIM_HEADER = """\
# plenometry simulate run configuration (`plenometry simulate --spec FILE --out DIR`; explicit flags
# override it). One working distance, N acquisitions of the board. Lengths in mm, angles in degrees.
# A commented-out key takes the command's default (mostly: the thesis scene's value).
# Relative board/camera paths are relative to this file."""


@dataclass(frozen=True)
class SimulateSettings:
    """The options of ``plenometry simulate`` (all but ``--out``, ``--overwrite``, ``--quiet``).

    ``None`` means "the command's default" (the thesis scene's value, or: required for
    ``distance_mm``). Field names are the option names with ``_`` for ``-``.
    """

    distance_mm: float | None = None
    count: int = 1
    board: str | None = None
    camera: str | None = None
    sigma_px: float | None = None
    noise_floor_mm: float | None = None
    correlated_noise_mm: float | None = None
    dropout: float | None = None
    micro_lens_px: float = 23.0
    calibration: str = "auto"
    calibration_sigma_px: float = 0.3
    calibration_terms: str | None = None
    perturb: str = "mla_sensor_distance_mm=0.01"
    tilt_x_deg: float = 0.0
    tilt_y_deg: float = 0.0
    pose_jitter_mm: float = 0.0
    pose_jitter_deg: float = 0.0
    pixel_stride: int = 1
    prefix: str = "acq"
    seed: int = 0
    fidelity: str = "analytic"
    rays_per_pixel: int = 8

    def to_toml_string(self) -> str:
        """The settings as a commented ``[simulate]`` TOML table (every key documented)."""
        data = dataclasses.asdict(self)
        return "\n".join([_SIM_HEADER, "", *table_lines("simulate", data, _SIM_DOCS)]) + "\n"

    def to_toml(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write :meth:`to_toml_string` atomically; refuses an existing file unless asked."""
        return write_text(path, self.to_toml_string(), overwrite)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> SimulateSettings:
        """Read the ``[simulate]`` table of ``path``; unknown keys are rejected by name.

        Relative ``board`` / ``camera`` paths are resolved against the file's directory.
        """
        table = read_table(path, "simulate")
        check_known(f"{path}: [simulate]", table, list(_SIM_DOCS))
        kw: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name not in table:
                continue
            v, w = table[f.name], f"{path}: [simulate] {f.name}"
            kind = _SIM_KINDS[f.name]
            if kind is int:
                kw[f.name] = as_int(w, v, 0 if f.name == "seed" else 1)
            elif kind is float:
                kw[f.name] = as_float(w, v)
            elif kind == "path":
                p = Path(as_str(w, v))
                kw[f.name] = str(p if p.is_absolute() else Path(path).parent / p)
            else:
                kw[f.name] = as_str(w, v)
        return cls(**kw)


_SIM_KINDS: dict[str, Any] = {
    "distance_mm": float,
    "count": int,
    "board": "path",
    "camera": "path",
    "sigma_px": float,
    "noise_floor_mm": float,
    "correlated_noise_mm": float,
    "dropout": float,
    "micro_lens_px": float,
    "calibration": str,
    "calibration_sigma_px": float,
    "calibration_terms": str,
    "perturb": str,
    "tilt_x_deg": float,
    "tilt_y_deg": float,
    "pose_jitter_mm": float,
    "pose_jitter_deg": float,
    "pixel_stride": int,
    "prefix": str,
    "seed": int,
    "fidelity": str,
    "rays_per_pixel": int,
}

_SIM_DOCS: dict[str, tuple[str, Any]] = {
    "distance_mm": ("main lens to board (plate-top centre) distance, mm (required)", 450.0),
    "count": ("number of acquisitions", 1),
    "board": (
        "board spec TOML ([board] table, `plenometry board --write-spec`); leave out for the thesis board",
        "board.toml",
    ),
    "camera": (
        "camera TOML ([camera] table) of the true optics; leave out for the thesis scene's camera",
        "camera.toml",
    ),
    "sigma_px": ("parallax noise, px (seed 001 eq. 2.8); leave out for the thesis scene's; 0 = no depth noise", 0.0175),
    "noise_floor_mm": ("extra noise along the ray, mm; leave out for the thesis scene's (0 when sigma_px = 0)", 0.79),
    "correlated_noise_mm": (
        "depth noise correlated over a micro-lens footprint, mm; leave out for the thesis "
        "scene's (0 when sigma_px = 0)",
        0.33,
    ),
    "dropout": ("fraction of the surface with no depth (low contrast), 0..1; leave out for the thesis scene's", 0.1),
    "micro_lens_px": ("micro-lens diameter D, px (baseline steps, seed 001 §2.3)", 23.0),
    "calibration": (
        "model the camera converts with: calibrated, true, perturbed, or auto (= true when "
        "sigma_px = 0, else calibrated)",
        "auto",
    ),
    "calibration_sigma_px": ("dot-centre detection noise of the calibration images, px", 0.3),
    "calibration_terms": (
        "optional model terms the calibration may fit: none, auto, all or a list "
        "(tilt,shift,k1,k2,d1,d2,dd); leave out for the thesis scene's (none)",
        "none",
    ),
    "perturb": (
        "with calibration = perturbed: FIELD=RELATIVE_CHANGE[,FIELD=...] of the camera model",
        "mla_sensor_distance_mm=0.01",
    ),
    "tilt_x_deg": ("board tilt about its x axis, degrees", 0.0),
    "tilt_y_deg": ("board tilt about its y axis, degrees", 0.0),
    "pose_jitter_mm": ("per-shot random board translation, mm per axis", 0.0),
    "pose_jitter_deg": ("per-shot random board rotation, degrees per axis", 0.0),
    "pixel_stride": ("cast one ray every N pixels (faster, fewer points)", 1),
    "prefix": ("file name prefix: PREFIX_001.pcd, ...", "acq"),
    "seed": ("seed of all the simulation's randomness", 0),
    "fidelity": (
        "analytic (exact virtual depth + the theory's noise) or raw (rendered micro images, estimated virtual "
        "depth; slow)",
        "analytic",
    ),
    "rays_per_pixel": ("raw fidelity: rays per pixel of the tracer", 8),
}
