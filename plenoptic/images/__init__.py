"""plenoptic.images — the suite's one image I/O layer, and depth maps to metric clouds.

Reads total-focus and raw images (8/16-bit mono/RGB PNG or TIFF → float64 luminance, bit depth
kept) and virtual-depth maps (float32 TIFF with NaN, 8/16-bit PNG with a scale/offset or a JSON
sidecar, NPY, PFM); checks a map against a camera; writes images and maps atomically; projects a
map to an organised metric cloud through :class:`plenoptic.projection.ProjectionModel` and
samples a map at detected dots; renders analytic captures (total-focus image + virtual-depth
map) of a circle grid through the projection model. Libraries: tifffile, Pillow (imported inside the functions).

May import: numpy, ``_plenometry`` and ``plenoptic.projection`` (public names only).
"""

from plenoptic.images.analytic import AnalyticCapture, PlanarDotGrid, pixel_points_on_plane, render_dot_grid_capture
from plenoptic.images.cloud import STATUS_NAMES, CloudStatus, DepthCloud, cloud_from_depth_map, depth_map_from_points
from plenoptic.images.depth_maps import (
    DEPTH_MAP_SUFFIXES,
    DepthEncoding,
    DepthMap,
    DepthMapCheck,
    camera_virtual_depth_range,
    check_depth_map,
    depth_map_from_array,
    read_depth_map,
    read_depth_sidecar,
    sidecar_path,
    write_depth_map,
)
from plenoptic.images.errors import DepthMapError, ImageReadError, ImageWriteError
from plenoptic.images.raster import IMAGE_SUFFIXES, LUMINANCE_WEIGHTS, RasterImage, luminance, read_image, write_image
from plenoptic.images.sampling import DotDepths, sample_depth_at_dots

__all__ = [
    "AnalyticCapture",
    "PlanarDotGrid",
    "pixel_points_on_plane",
    "render_dot_grid_capture",
    "CloudStatus",
    "DEPTH_MAP_SUFFIXES",
    "DepthCloud",
    "DepthEncoding",
    "DepthMap",
    "DepthMapCheck",
    "DepthMapError",
    "DotDepths",
    "IMAGE_SUFFIXES",
    "ImageReadError",
    "ImageWriteError",
    "LUMINANCE_WEIGHTS",
    "RasterImage",
    "STATUS_NAMES",
    "camera_virtual_depth_range",
    "check_depth_map",
    "cloud_from_depth_map",
    "depth_map_from_array",
    "depth_map_from_points",
    "luminance",
    "read_depth_map",
    "read_depth_sidecar",
    "read_image",
    "sample_depth_at_dots",
    "sidecar_path",
    "write_depth_map",
    "write_image",
]
