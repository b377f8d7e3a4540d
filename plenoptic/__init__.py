"""plenoptic package."""

from plenoptic.projection import (  # noqa: E402  (projection engineer)
    CameraFileError,
    PointStatus,
    ProjectionError,
    ProjectionModel,
    default_camera,
)

__all__ = list(globals().get("__all__", [])) + [
    "CameraFileError",
    "PointStatus",
    "ProjectionError",
    "ProjectionModel",
    "default_camera",
]
