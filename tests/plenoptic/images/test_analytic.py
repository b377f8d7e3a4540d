"""plenoptic.images.analytic: a circle grid seen through a ProjectionModel (pixel -> plane, capture)."""

from __future__ import annotations

import numpy as np
import pytest

from plenoptic import target_poses
from plenoptic.images.analytic import PlanarDotGrid, pixel_points_on_plane, render_dot_grid_capture
from plenoptic.projection import default_camera

GRID = PlanarDotGrid(5, 8, 25.0, 10.0, 0, 1, 15.0, (225.0, 150.0))


def _camera(**terms):
    return default_camera().replace(
        pixel_size_mm=0.048, sensor_size_px=(480, 300), principal_point_px=(239.5, 149.5), **terms
    )


@pytest.mark.parametrize("terms", [{}, {"tilt_theta_rad": 0.01, "k1": 3e-4, "d1": 1e-3, "dd": 0.05}])
def test_pixels_land_on_the_plane_and_project_back(terms):
    cam = _camera(**terms)
    pose = target_poses(1, model=cam, rng=4)[0]
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 479, 500), rng.uniform(0, 299, 500)
    uv, v, ok = pixel_points_on_plane(cam, x, y, pose)
    assert ok.all()
    p = np.column_stack([uv, np.zeros(len(uv))]) @ pose[:3, :3].T + pose[:3, 3]
    keep = v >= cam.min_virtual_depth  # beyond the v = 2 distance to_virtual flags the point
    assert keep.mean() > 0.5
    x, y, v, p = x[keep], y[keep], v[keep], p[keep]
    xb, yb, vb = cam.to_virtual(p)
    # the inverse chain is an independent path (closed form + Newton on the distortion)
    assert np.abs(xb - x).max() < 1e-8 and np.abs(yb - y).max() < 1e-8  # px, secant tolerance 1e-12 in v
    assert np.abs(vb - v).max() < 1e-9


def test_capture_images_the_dots_where_the_model_puts_them():
    cam = _camera()
    pose = target_poses(1, model=cam, rng=2)[0]
    cap = render_dot_grid_capture(cam, GRID, pose)
    assert cap.total_focus.shape == (300, 480) and cap.virtual_depth.shape == (300, 480)
    centres = GRID.centres_mm() @ pose[:3, :3].T + pose[:3, 3]
    xc, yc, vc = cam.to_virtual(centres)
    xi, yi = np.rint(xc).astype(int), np.rint(yc).astype(int)
    assert np.all(cap.total_focus[yi, xi] < 0.2)  # dark dot centres (dot reflectance 0.1)
    np.testing.assert_allclose(cap.virtual_depth[yi, xi], vc, atol=0.05)  # v varies < 0.05 over a pixel here
    assert np.isnan(cap.virtual_depth[cap.total_focus == 0.3]).all()  # off the plate: no depth


def test_missing_mark_and_bad_pose():
    grid = PlanarDotGrid(5, 8, 25.0, 10.0, 0, 1, 0.0, (225.0, 150.0))
    d = grid.signed_distance_mm(np.array([-3 * 25.0 + 0.0, -2.5 * 25.0]), np.array([-2 * 25.0, -2 * 25.0]))
    assert np.isinf(d[0]) or d[0] > 0  # the (0, 1) dot is absent
    with pytest.raises(ValueError, match="camera_from_target"):
        pixel_points_on_plane(_camera(), np.zeros(2), np.zeros(2), np.eye(3))


def test_blur_of_the_plate_window_equals_the_blur_of_the_whole_image():
    """The capture blurs only the plate's window; off it the background is constant, so a blur of
    the whole image (scipy, same sigma and edge mode) must give the same values everywhere."""
    from scipy.ndimage import gaussian_filter

    cam = _camera()
    pose = target_poses(1, model=cam, rng=2)[0]
    sharp = render_dot_grid_capture(cam, GRID, pose).total_focus
    blurred = render_dot_grid_capture(cam, GRID, pose, blur_sigma_px=1.3).total_focus
    np.testing.assert_allclose(blurred, gaussian_filter(sharp, 1.3, mode="nearest"), rtol=0, atol=1e-12)


def test_dot_offsets_move_the_drawn_dots_and_dot_depth_offsets_their_depth():
    cam = _camera()
    pose = target_poses(1, model=cam, rng=2)[0]
    n = GRID.rows * GRID.cols
    off = np.zeros((n, 2))
    off[10] = (2.0, -1.0)  # one dot 2 mm right, 1 mm up on the target
    dv = np.zeros(n)
    dv[10] = 0.05
    moved = PlanarDotGrid(**{**GRID.__dict__, "offsets_mm": off})
    cap = render_dot_grid_capture(cam, moved, pose, dot_depth_offsets=dv)
    ref = render_dot_grid_capture(cam, GRID, pose)
    c = GRID.centres_mm()[10]
    xs, ys, _ = cam.to_virtual((np.array([c + [2.0, -1.0, 0.0], c]) @ pose[:3, :3].T) + pose[:3, 3])
    xi, yi = np.rint(xs).astype(int), np.rint(ys).astype(int)
    assert cap.total_focus[yi[0], xi[0]] < 0.2  # the dot is drawn at its new place
    # a point inside the nominal dot (4.7 mm from its centre, radius 5 mm) lies outside the moved one
    d_old = moved.signed_distance_mm(np.array([c[0] - 4.0]), np.array([c[1] + 2.5]))
    assert d_old[0] > 0
    near = GRID.nearest_dot(*(np.array([[c[0]], [c[1]]])))
    assert near[0] == 10
    ratio = cap.virtual_depth / ref.virtual_depth
    on_dot10 = np.isfinite(ratio) & (np.abs(cap.virtual_depth - ref.virtual_depth) > 0)
    # every changed pixel lies in dot 10's cell and moved by 0.05 (v/2)^2
    np.testing.assert_allclose(
        cap.virtual_depth[on_dot10] - ref.virtual_depth[on_dot10],
        0.05 * (ref.virtual_depth[on_dot10] / 2) ** 2,
        rtol=1e-9,
    )
    assert on_dot10.sum() > 100
    with pytest.raises(ValueError, match="offsets_mm"):
        PlanarDotGrid(**{**GRID.__dict__, "offsets_mm": np.zeros((3, 2))})
    with pytest.raises(ValueError, match="dot_depth_offsets"):
        render_dot_grid_capture(cam, GRID, pose, dot_depth_offsets=np.zeros(3))
