"""The coarse pose of a cloud whose noise is correlated over a few millimetres (issue 11, raw fidelity).

A focused plenoptic camera estimates one virtual depth per micro lens and blends neighbouring
lenses into its per-pixel map: the cloud's noise is a smooth ripple, not independent per point. The
R12-like raw fidelity at 750 mm has σ ≈ 3.1 mm (robust; sd 3.6 mm) per lens at a lens footprint of
≈ 3.7 mm; its planar
cells lean by 25–37° (median) and the planar-cell normal came out 3–7° off, the coarse pose one to
three rows off and ICP stayed there (assess refused the cloud). Here the same structure is built
from the CAD height map: per-lens heights of that σ on a 3.7 mm lattice, blended bilinearly.
"""

from __future__ import annotations

import numpy as np
import pytest

from metrology.align import coarse_pose
from metrology.faces import face_grid
from targets import board_truth

TRUTH = board_truth()


def _rippled_board(seed: int, lens_mm: float = 3.7, sigma_mm: float = 3.5, spacing_mm: float = 1.0):
    from scipy.interpolate import RegularGridInterpolator

    grid = face_grid(TRUTH)
    rng = np.random.default_rng(seed)
    x = np.arange(0.0, grid.plate_x_mm, spacing_mm)
    y = np.arange(0.0, grid.plate_y_mm, spacing_mm)
    xy = np.stack(np.meshgrid(x, y, indexing="ij"), axis=-1).reshape(-1, 2)
    lx = np.arange(-lens_mm, grid.plate_x_mm + 2 * lens_mm, lens_mm)
    ly = np.arange(-lens_mm, grid.plate_y_mm + 2 * lens_mm, lens_mm)
    ripple = RegularGridInterpolator((lx, ly), rng.normal(0.0, sigma_mm, (lx.size, ly.size)))(xy)
    board = np.c_[xy, grid.height_map(xy, outside_mm=0.0) + ripple]
    # the board seen face-on from 750 mm, as the raw fidelity poses it (board_from_camera: x, -y, -z)
    cam_from_board = np.array([[1.0, 0, 0, -105.0], [0, -1.0, 0, 105.0], [0, 0, -1.0, 753.0], [0, 0, 0, 1]])
    return board @ cam_from_board[:3, :3].T + cam_from_board[:3, 3], np.linalg.inv(cam_from_board)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_rippled_cloud_gets_the_board_plane_and_the_right_blocks(seed):
    points, board_from_camera = _rippled_board(seed)
    pose, info = coarse_pose(points, TRUTH, max_points=20_000, rng=seed)
    # the planar-cell normal alone gave 3.6–7.0° and 74–151 mm for these seeds; with the board's own
    # plane as the second candidate 0.2–1.2° and 1–3 mm: 2° and 6 mm (a fifth of a 29 mm block)
    # separate the two with room for the ripple's draw
    turn = np.degrees(np.arccos(np.clip((np.trace(pose[:3, :3] @ board_from_camera[:3, :3].T) - 1) / 2, -1, 1)))
    assert turn < 2.0
    assert np.linalg.norm(pose[:3, 3] - board_from_camera[:3, 3]) < 6.0
