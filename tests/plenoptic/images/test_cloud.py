"""Depth map -> metric cloud (plenoptic.images.cloud) and depth sampling at dots."""

from __future__ import annotations

import numpy as np
import pytest

from plenoptic.images import CloudStatus, cloud_from_depth_map, sample_depth_at_dots
from plenoptic.projection import default_camera


def _camera(w=40, h=30):
    # every optional term on, so the test exercises the whole chain (seed 001 eqs. 2.13-2.18)
    return default_camera().replace(
        sensor_size_px=(w, h),
        principal_point_px=((w - 1) / 2, (h - 1) / 2),
        tilt_theta_rad=0.01,
        tilt_sigma_rad=-0.008,
        shift_x_mm=0.05,
        shift_y_mm=-0.03,
        k1=2e-4,
        d1=1e-3,
        dd=0.02,
    )


def _plane_map(cam, normal, d_mm):
    """Virtual depth per pixel of the plane n . P = d, by Newton on v (independent of the code under test)."""
    w, h = cam.sensor_size_px
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    x, y = xx.ravel(), yy.ravel()
    v = np.full(x.size, 5.0)
    n = np.asarray(normal, float)
    for _ in range(60):
        f0 = cam.to_metric(x, y, v) @ n - d_mm
        f1 = cam.to_metric(x, y, v + 1e-4) @ n - d_mm
        step = f0 * 1e-4 / (f1 - f0)
        v = v - step
        if np.abs(step).max() < 1e-13:
            break
    return v.reshape(h, w)


def test_plane_map_projects_onto_the_plane_and_back_to_its_pixels():
    cam = _camera()
    n = np.array([0.05, -0.03, 1.0]) / np.linalg.norm([0.05, -0.03, 1.0])
    vmap = _plane_map(cam, n, 600.0)
    cloud = cloud_from_depth_map(cam, vmap)
    pts = cloud.points_mm.reshape(-1, 3)
    assert cloud.counts["ok"] == vmap.size
    assert np.abs(pts @ n - 600.0).max() <= 1e-9  # on the known surface (Newton converged to 1e-13 in v)
    # the cloud is organised: point [i, j] is pixel (x=j, y=i) - to_virtual brings it back
    xp, yp, v = cam.to_virtual(pts)
    w, h = cam.sensor_size_px
    yy, xx = np.mgrid[0:h, 0:w]
    assert np.abs(xp - xx.ravel()).max() < 1e-9 and np.abs(yp - yy.ravel()).max() < 1e-9  # round trip, float64
    np.testing.assert_allclose(v, vmap.ravel(), rtol=0, atol=1e-9)


def test_to_virtual_of_a_surface_reproduces_to_metric():
    """A map written from to_virtual of known points gives those points back (<= 1e-9 mm)."""
    cam = _camera()
    # a sphere cap seen by the camera; its points are chosen on the rays of integer pixels
    w, h = cam.sensor_size_px
    vmap = _plane_map(cam, [0, 0, 1], 500.0) + 0.3 * np.sin(np.arange(w) / 5.0)[None, :]
    truth = np.stack(
        [cam.to_metric(np.full(h, float(x)), np.arange(h, dtype=float), vmap[:, x]) for x in range(w)], axis=1
    )  # column by column, no chunking: a different path through the model
    _, _, v_back = cam.to_virtual(truth.reshape(-1, 3))
    cloud = cloud_from_depth_map(cam, v_back.reshape(h, w))
    assert np.nanmax(np.abs(cloud.points_mm - truth)) <= 1e-9


def test_nan_holes_stride_and_status_counts():
    cam = _camera()
    vmap = _plane_map(cam, [0, 0, 1], 700.0)
    vmap[5:9, 10:20] = np.nan  # a hole
    vmap[0, :] = 1.5  # below v_min = 2
    cloud = cloud_from_depth_map(cam, vmap, pixel_stride=3)
    ys, xs = np.arange(0, 30, 3), np.arange(0, 40, 3)
    assert cloud.points_mm.shape == (ys.size, xs.size, 3)
    sub = vmap[::3, ::3]
    n_hole = int(np.isnan(sub).sum())
    assert cloud.counts["no_depth"] == n_hole > 0
    assert cloud.counts["below_v_min"] == xs.size
    assert cloud.counts["ok"] == sub.size - n_hole - xs.size
    assert np.isnan(cloud.points_mm[~cloud.valid]).all() and np.isfinite(cloud.points_mm[cloud.valid]).all()
    # the point at strided index [2, 4] is pixel (x=12, y=6)
    np.testing.assert_allclose(cloud.points_mm[2, 4], cam.to_metric(12.0, 6.0, vmap[6, 12])[0], rtol=0, atol=1e-12)
    pts, idx = cloud.valid_points()
    assert pts.shape[0] == cloud.counts["ok"]
    np.testing.assert_array_equal(np.isnan(vmap.ravel()[idx]), False)  # flat indices point at real depths


def test_flat_pixel_index_of_a_strided_map_whose_width_is_not_a_multiple():
    cam = _camera(41, 30)
    vmap = np.arange(30 * 41, dtype=float).reshape(30, 41) / 100.0 + 3.0  # v encodes the flat index
    cloud = cloud_from_depth_map(cam, vmap, pixel_stride=3)
    pts, idx = cloud.valid_points()
    np.testing.assert_array_equal(idx, np.rint((vmap[::3, ::3].ravel() - 3.0) * 100).astype(int))  # y * 41 + x


def test_map_larger_than_sensor_reports_outside():
    cam = _camera(40, 30)
    vmap = np.full((32, 40), 6.0)  # two rows more than the sensor
    cloud = cloud_from_depth_map(cam, vmap)
    assert cloud.counts["outside_sensor"] == 2 * 40
    assert (cloud.status[30:] == CloudStatus.OUTSIDE_SENSOR).all()


@pytest.mark.parametrize("stride", [0, 1.5, True])
def test_bad_stride(stride):
    with pytest.raises(ValueError, match="pixel_stride"):
        cloud_from_depth_map(_camera(), np.full((30, 40), 5.0), pixel_stride=stride)


def test_sample_depth_at_dots_median_and_missing():
    v = np.full((50, 60), 4.0)
    v[20:30, 20:30] = 7.0
    v[24, 24] = 100.0  # one outlier inside the dot: the median ignores it
    v[40:50, 0:10] = np.nan  # a dot entirely without depth
    v[10, 50] = np.nan
    d = sample_depth_at_dots(v, [25.0, 5.0, 50.0], [25.0, 45.0, 10.0], [6.0, 4.0, 3.0])
    assert d.v[0] == 7.0 and d.has_depth[0]
    # interior disc of radius 0.7 * 6 = 4.2 px around (25, 25): 57 pixel centres (counted by hand: sum over rows)
    assert d.n_interior[0] == sum(2 * int(np.floor(np.sqrt(4.2**2 - k * k))) + 1 for k in range(-4, 5))
    assert not d.has_depth[1] and d.n_pixels[1] == 0 and d.n_without_depth == 1
    assert d.v[2] == 4.0 and d.n_pixels[2] == d.n_interior[2] - 1  # the NaN pixel is left out


@pytest.mark.parametrize("terms", ["all", "none"])
def test_fused_kernel_matches_to_metric_checked_point_by_point(terms):
    """The numba pass gives the points and flags of the numpy chain (to_metric_checked) on every
    pixel, including the flag boundaries: v just inside/outside v_min's allowance, NaN, inf, and
    image distances at or inside the focal length (behind the lens)."""
    cam = _camera(64, 48)
    if terms == "none":  # B large enough that z_III = f_L at a positive v: the behind-lens flag is reachable
        cam = default_camera().replace(sensor_size_px=(64, 48), mla_sensor_distance_mm=0.5, min_virtual_depth=0.1)
    rng = np.random.default_rng(3)
    vmap = rng.uniform(2.0, 14.0, (48, 64))
    vmin = cam.min_virtual_depth
    vmap[0, :8] = [vmin, vmin - 5e-10, vmin - 2e-9, np.nan, np.inf, -np.inf, 0.5 * vmin, vmin + 1e-12]
    if terms == "none":  # without terms z_III = v B + b_L0 = f_L here: no real object there or below
        v_at_f = (cam.focal_length_mm - cam.mla_lens_distance_mm) / cam.mla_sensor_distance_mm
        vmap[24, 30:33] = [v_at_f, 0.5 * (v_at_f + vmin), v_at_f + 1e-3]
    cloud = cloud_from_depth_map(cam, vmap, workers=2)
    h, w = vmap.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    ref, st = cam.to_metric_checked(xx.ravel(), yy.ravel(), vmap.ravel())
    np.testing.assert_array_equal(cloud.status.ravel(), st)
    assert set(st.tolist()) >= ({0, 1, 2, 3} if terms == "none" else {0, 1, 2})  # the boundaries are hit
    np.testing.assert_array_equal(np.isnan(cloud.points_mm.reshape(-1, 3)), np.isnan(ref))
    # same operations in the same order: equal to rounding (1e-12 mm on ~1e3 mm coordinates)
    assert np.nanmax(np.abs(cloud.points_mm.reshape(-1, 3) - ref)) <= 1e-12


def test_result_does_not_depend_on_the_number_of_threads():
    cam = _camera()
    vmap = _plane_map(cam, [0.1, 0, 1], 650.0)
    one = cloud_from_depth_map(cam, vmap, workers=1)
    two = cloud_from_depth_map(cam, vmap, workers=2)
    np.testing.assert_array_equal(one.points_mm, two.points_mm)  # each pixel is computed alone
    np.testing.assert_array_equal(one.status, two.status)


def test_depth_map_from_points_inverts_cloud_from_depth_map():
    from plenoptic.images import depth_map_from_points

    cam = _camera()
    vmap = _plane_map(cam, [0.1, -0.05, 1.0], 640.0)
    vmap[3:7, 5:9] = np.nan
    pts, _ = cloud_from_depth_map(cam, vmap).valid_points()
    back, n_dropped = depth_map_from_points(cam, pts)
    assert n_dropped == 0
    np.testing.assert_array_equal(np.isnan(back), np.isnan(vmap))
    np.testing.assert_allclose(back, vmap, rtol=0, atol=1e-9)  # to_virtual's exact inverse, float64
    off = cam.to_metric(10.3, 12.0, 5.0)  # a point 0.3 px off its pixel centre
    with pytest.raises(ValueError, match="from its pixel centre"):
        depth_map_from_points(cam, off)
    far = cam.to_metric(10.0, 12.0, 5.0) * 10.0  # beyond v = 2 along the ray: flagged, counted
    assert depth_map_from_points(cam, np.vstack([pts, far]))[1] == 1
