"""Raw micro-image light fields rendered by ray tracing (focused multi-focus and standard plenoptic cameras).

The ONE tracer of the suite (issues 11 and 13): :class:`RawCamera` (built by
:func:`r12_like_camera` or from a seed-000 camera by :func:`spc_camera`), analytic scenes
(:func:`textured_plane`, :func:`stepped_board`, :func:`circle_grid`, :func:`uniform_scene`), the
sensor model (:class:`SensorNoise`) and :func:`render`.

May import numpy, scipy, numba, ``_plenometry``, :mod:`plenoptic.mla`, :mod:`plenoptic.projection`
and :mod:`plenoptic.optics`; nothing outside ``plenoptic``.
"""

from plenoptic.raw.camera import (
    RawCamera,
    RawError,
    in_focus_virtual_depth,
    micro_blur_diameter_px,
    micro_lens_focal_length_mm,
    r12_like_camera,
    spc_camera,
)
from plenoptic.raw.camera_file import (
    has_mla_table,
    mla_table,
    raw_camera_from_tables,
    raw_camera_from_toml,
    write_raw_camera,
)
from plenoptic.raw.scenes import (
    Scene,
    board_height_field,
    circle_grid,
    facing_camera,
    random_texture,
    stepped_board,
    textured_plane,
    uniform_scene,
)
from plenoptic.raw.sensor import BAYER_PATTERNS, SensorNoise, bayer_colours, expose
from plenoptic.raw.tracer import RawImage, render, render_irradiance

__all__ = [
    "BAYER_PATTERNS",
    "RawCamera",
    "RawError",
    "RawImage",
    "Scene",
    "SensorNoise",
    "bayer_colours",
    "board_height_field",
    "has_mla_table",
    "mla_table",
    "raw_camera_from_tables",
    "raw_camera_from_toml",
    "write_raw_camera",
    "circle_grid",
    "expose",
    "facing_camera",
    "in_focus_virtual_depth",
    "micro_blur_diameter_px",
    "micro_lens_focal_length_mm",
    "r12_like_camera",
    "random_texture",
    "render",
    "render_irradiance",
    "spc_camera",
    "stepped_board",
    "textured_plane",
    "uniform_scene",
]
