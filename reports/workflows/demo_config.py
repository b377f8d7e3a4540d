"""The demo's run configuration: :class:`DemoConfig` and its ``[demo]`` TOML table.

``plenometry demo --write-spec`` writes :func:`demo_config_to_toml_string` (every key commented,
the ``[demo.scene]`` overrides of :data:`plenoptic.THESIS_SCENE` listed); ``--spec`` reads it
back with :func:`demo_config_from_toml`; :func:`effective_demo_config` layers defaults (or
``--quick``) < spec < explicit flags. Keys are checked by name with
:class:`~reports.workflows.run_config.RunConfigError`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from _plenometry import toml_value
from reports.workflows.run_config import (
    RunConfigError,
    as_float,
    as_int,
    as_str,
    check_known,
    read_table,
    table_lines,
    write_text,
)

__all__ = [
    "ACCEPTANCE_FIGURES",
    "DEMO_MPE_MM",
    "DEMO_MPE_NOTE",
    "F_NUMBER_SOURCE",
    "DemoConfig",
    "demo_config_from_toml",
    "demo_config_to_toml",
    "demo_config_to_toml_string",
    "effective_demo_config",
]


#: The demo's maximum permissible errors per acceptance figure (mm): an EXAMPLE tolerance chosen
#: for the demo so its first screen shows a verdict — round numbers of the size a mm-class
#: plenoptic camera at 450–750 mm could be held to, not a specification of any camera (neither the
#: thesis nor a datasheet gives one). Form figures: a face's point range, which the ~0.9 mm depth
#: noise alone makes ~6 mm; size figures: a face height and a step between two faces.
DEMO_MPE_MM: dict[str, float] = {"flatness": 8.0, "probing_form": 8.0, "probing_size": 2.0, "step_height": 3.0}

#: Where the demo camera's main-lens f-number comes from (shown beside its depth of field).
F_NUMBER_SOURCE = (
    "ASSUMED: the thesis (seed 001) names no main-lens f-number for its camera; f/2 as the suite's "
    "raw-image camera (plenoptic.raw.r12_like_camera)"
)

#: The acceptance figures an MPE may name (metrology.compare.FIGURES, which reports may not import
#: by its deep name; tests/reports/test_run_config.py checks that the two agree).
ACCEPTANCE_FIGURES = ("flatness", "flatness_minzone", "probing_form", "probing_size", "step_height")

#: How the report labels the demo's MPE (it is not a claim about the camera).
DEMO_MPE_NOTE = "MPE: an example tolerance chosen for the demo, not a specification"


@dataclass(frozen=True)
class DemoConfig:
    """What the demo simulates and how.

    Parameters
    ----------
    distances_mm : tuple of float
        Working distances (thesis: 450 and 750 mm).
    acquisitions : int
        Acquisitions per distance (thesis: 30).
    methods : tuple of str
        Assessment methods (thesis algorithms 1 and 2, then CAD registration).
    seed : int
        Root seed; every random stream derives from it.
    pixel_stride : int
        Simulation resolution: one ray every ``pixel_stride`` pixels.
    workers : int or None
        Local worker processes of the simulation and of the assessment (default: one per core).
    calibration : {"calibrated", "true", "perturbed"}
        How the camera gets its model (see :func:`plenoptic.camera_calibration`).
    scene : dict
        Overrides of :data:`plenoptic.THESIS_SCENE` (``sigma_px``, ``noise_floor_mm``,
        ``dropout``, ``lighting_flicker``, ``tilt_x_rad``, ``tilt_y_rad``, ...).
    mpe_mm : dict or float or None
        Maximum permissible error per acceptance figure (``flatness, flatness_minzone,
        probing_form, probing_size, step_height``; one number: every figure), mm; the report's
        verdict, labelled as the demo's example (default :data:`DEMO_MPE_MM`). None: no verdict.
    fidelity : {"analytic", "raw"}
        ``raw``: render the raw micro images and estimate virtual depth from them
        (:mod:`reports.workflows.demo_raw`); the scene's noise settings do not apply.
    recalibrated_runs : int
        Extra runs at the first distance, each re-calibrated from new captures with its own
        recorded conditions, for ISO 5725 reproducibility (5 acquisitions each, ``height_lsq``;
        :func:`reports.workflows.validity_runs.recalibrated_runs`); 0 = none (``--quick``), else >= 2.
    """

    distances_mm: tuple[float, ...] = (450.0, 750.0)
    acquisitions: int = 30
    methods: tuple[str, ...] = ("three_point", "three_point_each", "three_face_means", "height_lsq", "cad")
    seed: int = 2021
    pixel_stride: int = 1
    workers: int | None = None
    calibration: str = "calibrated"
    scene: dict = field(default_factory=dict)
    mpe_mm: dict | float | None = field(default_factory=lambda: dict(DEMO_MPE_MM))
    fidelity: str = "analytic"
    recalibrated_runs: int = 3

    @classmethod
    def quick(cls, **changes: Any) -> DemoConfig:
        """The ``--quick`` variant: 3 acquisitions per distance, one ray every 3 pixels (1/9 of the rays)."""
        base = {"acquisitions": 3, "pixel_stride": 3, "recalibrated_runs": 0}
        base.update(changes)
        return cls(**base)

    def to_toml(self, path: str | Path, overwrite: bool = False) -> Path:
        """Write the config as a commented ``[demo]`` TOML table (with ``[demo.scene]``), atomically.

        Refuses to replace an existing file unless ``overwrite``.
        """
        return demo_config_to_toml(self, path, overwrite=overwrite)

    @classmethod
    def from_toml(cls, path: str | Path) -> DemoConfig:
        """Read a config from the ``[demo]`` table of a TOML file (left-out keys: the defaults).

        Raises :class:`~reports.workflows.run_config.RunConfigError` naming an unknown or invalid key.
        """
        return demo_config_from_toml(path)

    def validate(self) -> None:
        """Raise a ValueError naming the first invalid field (before anything is simulated)."""
        if not self.distances_mm:
            raise ValueError("distances_mm: expected at least one distance")
        for d in self.distances_mm:
            if not (isinstance(d, (int, float, np.floating)) and math.isfinite(d) and d > 0):
                raise ValueError(f"distances_mm: expected finite distances > 0 mm, got {self.distances_mm!r}")
        if len(set(float(d) for d in self.distances_mm)) != len(self.distances_mm):
            raise ValueError(f"distances_mm: distances must be distinct, got {self.distances_mm!r}")
        if not isinstance(self.acquisitions, (int, np.integer)) or self.acquisitions < 1:
            raise ValueError(f"acquisitions: expected an integer >= 1, got {self.acquisitions!r}")
        # checked here, before anything is simulated, rather than minutes later where they are used
        if not isinstance(self.pixel_stride, (int, np.integer)) or self.pixel_stride < 1:
            raise ValueError(f"pixel_stride: expected an integer >= 1, got {self.pixel_stride!r}")
        if self.workers is not None and (not isinstance(self.workers, (int, np.integer)) or self.workers < 1):
            raise ValueError(f"workers: expected an integer >= 1 or None, got {self.workers!r}")
        from metrology import resolve_methods
        from plenoptic import CALIBRATION_MODES

        if self.calibration not in CALIBRATION_MODES:
            raise ValueError(f"calibration: expected one of {CALIBRATION_MODES}, got {self.calibration!r}")
        resolve_methods(self.methods)  # raises naming an unknown method
        r = self.recalibrated_runs
        if not isinstance(r, (int, np.integer)) or isinstance(r, bool) or r < 0 or r == 1:
            raise ValueError(f"recalibrated_runs: expected 0 or an integer >= 2, got {r!r}")
        if self.fidelity not in ("analytic", "raw"):
            raise ValueError(f"fidelity: expected analytic or raw, got {self.fidelity!r}")
        _check_mpe(self.mpe_mm)


def _check_mpe(mpe_mm: Any) -> None:
    """A ValueError naming ``mpe_mm`` unless it is None, a number > 0 or ``{figure: number > 0}``."""
    if mpe_mm is None:
        return
    values = mpe_mm.values() if isinstance(mpe_mm, dict) else [mpe_mm]
    if isinstance(mpe_mm, dict) and set(mpe_mm) - set(ACCEPTANCE_FIGURES):
        unknown = sorted(set(mpe_mm) - set(ACCEPTANCE_FIGURES))
        raise ValueError(f"mpe_mm: unknown acceptance figure(s) {unknown}; known: {list(ACCEPTANCE_FIGURES)}")
    for v in values:
        ok = isinstance(v, (int, float, np.floating)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
        if not ok:
            raise ValueError(f"mpe_mm: expected numbers > 0 mm (or a table of them per figure), got {mpe_mm!r}")


_DEMO_HEADER = """\
# plenometry demo run configuration (`plenometry demo --spec FILE`; explicit flags override it).
# The thesis experiment (seed 001 §3-4): acquisitions of the stepped board at each working
# distance, assessed with the thesis' algorithms and CAD registration. Lengths in mm.
# A key left out takes the demo's default."""

_DEMO_DOCS: dict[str, tuple[str, Any]] = {
    "distances_mm": ("working distances, main lens to board, mm (thesis: 450 and 750)", [450.0, 750.0]),
    "acquisitions": ("acquisitions per distance (thesis: 30; --quick: 3)", 30),
    "methods": (
        "assessment methods: three_point, height_lsq (thesis algorithms 1, 2), three_point_each (algorithm 1 "
        "picked anew per acquisition), three_face_means (algorithm 1 through face means), cad (CAD registration)",
        ["three_point", "three_point_each", "three_face_means", "height_lsq", "cad"],
    ),
    "seed": ("root seed; every random stream of the run derives from it", 2021),
    "pixel_stride": ("simulation resolution: one ray every N pixels (1 = every pixel; --quick: 3)", 1),
    "workers": ("local simulation and assessment processes; leave out for one per core", 2),
    "calibration": (
        "how the camera gets its model: calibrated (circle-grid calibration per distance), true or perturbed",
        "calibrated",
    ),
    "mpe_mm": (
        "maximum permissible error per acceptance figure, mm (one number: every figure; {} = no verdict); "
        "the default is an example tolerance chosen for the demo, not a specification",
        DEMO_MPE_MM,
    ),
    "fidelity": (
        "analytic (exact virtual depth + the theory's noise) or raw (rendered micro images; slow)",
        "analytic",
    ),
    "recalibrated_runs": (
        "extra re-calibrated runs at the first distance for ISO 5725 reproducibility (0 = none; --quick: 0)",
        3,
    ),
}

#: The THESIS_SCENE keys a [demo.scene] table may override (distances and counts live in [demo]).
_SCENE_DOCS: dict[str, str] = {
    "micro_lens_diameter_px": "micro-lens diameter D, px (the stepping baseline, seed 001 §2.3)",
    "sigma_px": "parallax noise, px (seed 001 eq. 2.8); 0 = no parallax noise",
    "noise_floor_mm": "independent depth noise per point along the ray, mm",
    "correlated_noise_mm": "depth noise correlated over a micro-lens footprint, mm",
    "dropout": "fraction of the surface with no depth (low contrast), 0..1",
    "lighting_flicker": "per-acquisition change of the contrast field (fraction of its spread)",
    "pose_jitter_mm": "per-acquisition re-positioning of the board, mm per axis (0: the board stays put)",
    "pose_jitter_rad": "per-acquisition re-orientation of the board, rad per axis (0: the board stays put)",
    "tilt_x_rad": "board tilt about its x axis, rad",
    "tilt_y_rad": "board tilt about its y axis, rad",
    "calibration_sigma_px": "calibration dot-centre detection noise, px, per distance in mm (linear in between)",
    "calibration_poses": "circle-grid poses of each calibration",
    "calibration_sigma_v": "virtual-depth noise of the calibration observations",
    "calibration_terms": 'optional model terms the calibration may fit: none, auto, all or a list such as "d1,dd"',
    "depth_distortion_d1": "radial depth distortion of the true lens, 1/mm (seed 001 eq. 2.15)",
    "depth_distortion_dd": "depth dependence of that distortion (seed 001 eq. 2.15)",
}
_SCENE_NOT_OVERRIDABLE = ("distances_mm", "acquisitions")


def _scene_known() -> list[str]:
    from plenoptic import THESIS_SCENE

    return [k for k in THESIS_SCENE if k not in _SCENE_NOT_OVERRIDABLE]


def demo_config_to_toml_string(config: DemoConfig) -> str:
    """``config`` (a :class:`DemoConfig`) as a commented ``[demo]`` TOML table.

    The ``[demo.scene]`` sub-table lists every overridable key of
    :data:`plenoptic.simulate.THESIS_SCENE`: the config's overrides as values, the others
    commented out with their thesis value.
    """
    from plenoptic import THESIS_SCENE

    data = {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(config).items()}
    scene = dict(data.pop("scene") or {})
    if data.get("mpe_mm") is None:  # no verdict: an empty table (a left-out key means the default MPE)
        data["mpe_mm"] = {}
    lines = [_DEMO_HEADER, ""] + table_lines("demo", data, _DEMO_DOCS)
    lines += [
        "",
        "# Overrides of the thesis scene (plenoptic.simulate.THESIS_SCENE); a commented-out key keeps",
        "# the thesis value shown.",
        "[demo.scene]",
    ]
    for key in _scene_known():
        lines.append(f"# {_SCENE_DOCS.get(key, 'see plenoptic.simulate')}")
        if key in scene:
            lines.append(f"{key} = {toml_value(scene.pop(key))}")
        else:
            lines.append(f"# {key} = {toml_value(THESIS_SCENE[key])}")
    for key, value in scene.items():  # never drop data silently (from_toml will name it)
        lines.append(f"{key} = {toml_value(value)}")
    return "\n".join(lines) + "\n"


def demo_config_to_toml(config: DemoConfig, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write :func:`demo_config_to_toml_string` atomically; refuses an existing file unless asked."""
    return write_text(path, demo_config_to_toml_string(config), overwrite)


def _demo_kwargs(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``[demo]`` table of ``path`` as validated DemoConfig keyword arguments."""
    table = read_table(path, "demo")
    known = [*_DEMO_DOCS, "scene"]
    check_known(f"{path}: [demo]", table, known)
    kw: dict[str, Any] = {}
    w = f"{path}: [demo]"
    if "distances_mm" in table:
        d = table["distances_mm"]
        if not isinstance(d, list):
            raise RunConfigError(f"{w} distances_mm: expected a list of numbers, got {d!r}")
        kw["distances_mm"] = tuple(as_float(f"{w} distances_mm", x) for x in d)
    if "acquisitions" in table:
        kw["acquisitions"] = as_int(f"{w} acquisitions", table["acquisitions"], 1)
    if "methods" in table:
        m = table["methods"]
        if not isinstance(m, list) or not m:
            raise RunConfigError(f"{w} methods: expected a non-empty list of names, got {m!r}")
        kw["methods"] = tuple(as_str(f"{w} methods", x) for x in m)
    if "seed" in table:
        kw["seed"] = as_int(f"{w} seed", table["seed"], 0)
    if "pixel_stride" in table:
        kw["pixel_stride"] = as_int(f"{w} pixel_stride", table["pixel_stride"], 1)
    if "recalibrated_runs" in table:
        kw["recalibrated_runs"] = as_int(f"{w} recalibrated_runs", table["recalibrated_runs"], 0)
    if "workers" in table:
        kw["workers"] = as_int(f"{w} workers", table["workers"], 1)
    if "calibration" in table:
        from plenoptic import CALIBRATION_MODES

        kw["calibration"] = as_str(f"{w} calibration", table["calibration"], CALIBRATION_MODES)
    if "mpe_mm" in table:
        mpe = table["mpe_mm"]
        if isinstance(mpe, dict):
            kw["mpe_mm"] = {str(k): as_float(f"{w} mpe_mm.{k}", v) for k, v in mpe.items()} or None
        else:
            kw["mpe_mm"] = as_float(f"{w} mpe_mm", mpe)
        try:
            _check_mpe(kw["mpe_mm"])
        except ValueError as exc:
            raise RunConfigError(f"{w} {exc}") from None
    if "fidelity" in table:
        kw["fidelity"] = as_str(f"{w} fidelity", table["fidelity"], ("analytic", "raw"))
    if "scene" in table:
        scene = table["scene"]
        if not isinstance(scene, dict):
            raise RunConfigError(f"{w} scene: expected a [demo.scene] table, got {scene!r}")
        check_known(f"{path}: [demo.scene]", scene, _scene_known())
        scene = dict(scene)
        if "calibration_sigma_px" in scene:
            tab = scene["calibration_sigma_px"]
            if not isinstance(tab, dict) or not tab:
                raise RunConfigError(
                    f"{path}: [demo.scene] calibration_sigma_px: expected an inline table "
                    f'{{ "450.0" = 0.2, ... }} (distance mm = px), got {tab!r}'
                )
            try:
                scene["calibration_sigma_px"] = {
                    float(k): as_float(f"{path}: [demo.scene] calibration_sigma_px", v) for k, v in tab.items()
                }
            except ValueError as exc:
                if isinstance(exc, RunConfigError):
                    raise
                raise RunConfigError(
                    f"{path}: [demo.scene] calibration_sigma_px: keys must be distances in mm, got {sorted(tab)}"
                ) from None
        kw["scene"] = scene
    return kw


def demo_config_from_toml(path: str | os.PathLike[str]) -> DemoConfig:
    """Read a :class:`DemoConfig` from the ``[demo]`` table of ``path``.

    Keys left out take the DemoConfig defaults. Raises :class:`RunConfigError` naming the key
    (unknown key, wrong type) and :class:`OSError` when the file cannot be read.
    """
    config = DemoConfig(**_demo_kwargs(path))
    config.validate()
    return config


def effective_demo_config(
    spec: str | os.PathLike[str] | None = None, *, quick: bool = False, given: dict[str, Any] | None = None
) -> DemoConfig:
    """The DemoConfig ``plenometry demo`` runs: defaults (or the --quick variant) < spec < flags.

    Parameters
    ----------
    spec : path, optional
        A ``[demo]`` run configuration.
    quick : bool
        The ``--quick`` flag: 3 acquisitions, one ray every 3 pixels and no re-calibrated runs, over the spec's values
        (``--quick`` is an explicit flag; ``--acquisitions`` / ``--pixel-stride`` still win).
    given : dict, optional
        DemoConfig fields set by explicit flags; ``scene`` entries are merged into the spec's scene.
    """
    kw = _demo_kwargs(spec) if spec is not None else {}
    if quick:
        kw.update({"acquisitions": 3, "pixel_stride": 3, "recalibrated_runs": 0})
    given = dict(given or {})
    scene = given.pop("scene", None)
    kw.update(given)
    if scene:
        kw["scene"] = {**kw.get("scene", {}), **scene}
    config = DemoConfig(**kw)
    config.validate()
    return config


def calibration_sigma_px(distance_mm: float, table: dict | None = None) -> float:
    """Dot-detection noise of the calibration at a distance: linear in distance through the
    scene's table (thesis: the calibration was worse at 75 cm than at 45 cm, seed 001 §4.3)."""
    from plenoptic import THESIS_SCENE

    tab = dict(table or THESIS_SCENE["calibration_sigma_px"])
    xs = np.array(sorted(tab), dtype=float)
    ys = np.array([tab[k] for k in sorted(tab)], dtype=float)
    if len(xs) == 1:
        return float(ys[0])
    slope = (ys[-1] - ys[0]) / (xs[-1] - xs[0])
    return float(max(0.02, ys[0] + slope * (float(distance_mm) - xs[0])))
