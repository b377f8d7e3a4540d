"""Virtual depth estimated from rendered raw images against the tracer's truth (issue 11 §5)."""

from __future__ import annotations

import numpy as np
import pytest

from plenoptic.disparity import COSTS, DepthSettings, DisparityError, HoleReason, estimate_virtual_depth, luminance
from plenoptic.mla import CalibXmlError
from plenoptic.raw import facing_camera, r12_like_camera, random_texture, render, stepped_board, textured_plane

CAM = r12_like_camera(sensor_size_px=(480, 400))  # ~390 lenses: a small, fast sensor of the same optics


def _plane(distance_mm, seed=1, **kw):
    # 100 x 80 mm covers the small sensor's view (~45 x 37 mm at 450 mm) at every tested distance
    scene = textured_plane(distance_mm, size_mm=(100, 80), feature_mm=1.0, contrast=0.8, texel_mm=0.05, rng=seed, **kw)
    return render(CAM, scene, rays_per_pixel=8, seed=seed)


@pytest.mark.parametrize("distance_mm", [300.0, 450.0, 600.0, 800.0])
def test_median_virtual_depth_of_planes_within_half_a_percent(distance_mm):
    im = _plane(distance_mm)
    res = estimate_virtual_depth(im.raw, im.calib)
    lens = res.lenses
    ok = lens.reason == HoleReason.OK
    v_true = float(CAM.virtual_depth(distance_mm))
    assert ok.mean() > 0.6  # most lenses measure (near planes lose the most blurred ones)
    assert np.median(lens.virtual_depth[ok]) == pytest.approx(v_true, rel=0.005)  # issue 11 §5
    assert np.all(np.isnan(lens.virtual_depth[~ok]))  # holes carry no made-up value


@pytest.mark.parametrize("distance_mm", [450.0, 600.0, 800.0])
def test_spread_of_v_lies_between_eq_2_8_for_one_pair_and_for_all_pairs(distance_mm):
    im = _plane(distance_mm, seed=2)
    lens = estimate_virtual_depth(im.raw, im.calib).lenses
    ok = lens.reason == HoleReason.OK
    v = lens.virtual_depth[ok]
    spread = 1.4826 * np.median(np.abs(v - np.median(v)))  # robust std over the plane's lenses
    d_px = CAM.micro_image_grid().diameter_px / (1 + CAM.pupil_ratio)
    one_pair = np.median(v**2 * lens.sigma_px[ok] / d_px)  # seed 001 eq. 2.8 with the estimator's σ_px
    all_pairs = np.median(lens.sigma_v[ok])  # the same, over n pairs as if independent
    # pairs share lens i's noise, so the aggregate is worse than the independent-pairs figure and
    # better than one pair; 10 %: the spread's own sampling error over ~380 lenses (~4 %) and MAD
    assert 0.9 * all_pairs <= spread <= 1.1 * one_pair
    assert spread < 0.02 * np.median(v)  # and it is a measurement, not noise


def test_holes_where_the_texture_is_removed():
    tex = random_texture((1600, 2000), 20.0, 0.8, rng=4)
    tex[540:1060, 740:1260] = 0.6  # a uniform 26 x 26 mm square in the middle (texel 0.05 mm)
    im = render(CAM, textured_plane(450.0, size_mm=(100, 80), texture=tex), rays_per_pixel=8, seed=4)
    lens = estimate_virtual_depth(im.raw, im.calib).lenses
    # which lenses see only the uniform square: their micro images' truth points all lie inside it
    pts = im.points_mm
    x0, y0 = im.window_px[:2]
    inside, outside = [], []
    for k, (cx, cy) in enumerate(lens.centres_px):
        r0, c0 = int(round(cy)) - y0, int(round(cx)) - x0
        patch = pts[max(r0 - 9, 0) : r0 + 10, max(c0 - 9, 0) : c0 + 10].reshape(-1, 3)
        patch = patch[np.isfinite(patch[:, 0])]
        if len(patch) == 0:
            continue
        # texture square: surface x and y in [-13, 13] mm (surface y = -camera y)
        sq = (np.abs(patch[:, 0]) < 13) & (np.abs(patch[:, 1]) < 13)
        (inside if sq.all() else outside if not sq.any() else []).append(k)
    inside, outside = np.array(inside), np.array(outside)
    assert len(inside) > 30 and len(outside) > 30
    assert np.mean(lens.reason[inside] != HoleReason.OK) > 0.9  # no texture: holes
    assert np.mean(lens.reason[outside] == HoleReason.OK) > 0.9  # texture: measured
    assert set(np.unique(lens.reason[inside])) <= {
        HoleReason.TEXTURELESS,
        HoleReason.INCONSISTENT,
        HoleReason.OUT_OF_RANGE,
    }


def test_step_edge_smears_or_leaves_holes_and_faces_stay_right():
    # two faces, 30 mm apart in height, the step along the middle of the view
    heights = np.array([[0.0, 30.0]])
    board = facing_camera(480.0) @ np.array([[1, 0, 0, -100.0], [0, 1, 0, -100.0], [0, 0, 1, 0], [0, 0, 0, 1]])
    scene = stepped_board(heights, (100.0, 200.0), board, feature_mm=1.0, texel_mm=0.1, rng=5)
    im = render(CAM, scene, rays_per_pixel=8, seed=5)
    lens = estimate_virtual_depth(im.raw, im.calib).lenses
    v_lo, v_hi = float(CAM.virtual_depth(480.0)), float(CAM.virtual_depth(450.0))
    x0, y0 = im.window_px[:2]
    # the truth each micro image sees: min and max virtual depth over its disc
    vt = im.virtual_depth
    near_edge, pure = [], []
    for k, (cx, cy) in enumerate(lens.centres_px):
        r0, c0 = int(round(cy)) - y0, int(round(cx)) - x0
        p = vt[max(r0 - 10, 0) : r0 + 11, max(c0 - 10, 0) : c0 + 11]
        p = p[np.isfinite(p)]
        if len(p) < 100:
            continue
        (near_edge if p.max() - p.min() > 0.2 else pure).append((k, float(np.median(p))))  # faces differ by 0.43
    assert len(near_edge) > 5 and len(pure) > 100
    pk = np.array([k for k, _ in pure])
    ptrue = np.array([t for _, t in pure])
    okp = lens.reason[pk] == HoleReason.OK
    assert np.median(np.abs(lens.virtual_depth[pk][okp] / ptrue[okp] - 1)) < 0.01  # faces measured right
    ek = np.array([k for k, _ in near_edge])
    ve = lens.virtual_depth[ek]
    # at the edge a real camera smears (values between the faces) or leaves holes, not wild values
    holes_or_between = np.isnan(ve) | ((ve > v_lo * 1.01) & (ve < v_hi * 0.99))
    assert holes_or_between.mean() > 0.3
    # few wild values (a real camera's edges have some outliers too)
    assert np.mean(np.isnan(ve) | ((ve > 0.9 * v_lo) & (ve < 1.1 * v_hi))) > 0.9


def test_total_focus_image_shows_the_texture_where_the_projection_model_puts_it():
    tex = random_texture((1500, 2000), 30.0, 0.9, rng=6)  # 100 x 75 mm at 0.05 mm per texel
    im = render(CAM, textured_plane(450.0, size_mm=(100, 75), texture=tex), rays_per_pixel=8, seed=6)
    res = estimate_virtual_depth(im.raw, im.calib, step_px=2)
    vmap, tf = res.virtual_depth_map, res.total_focus
    assert vmap.dtype == np.float32 and np.isfinite(vmap).mean() > 0.7
    rr, cc = np.nonzero(np.isfinite(vmap))
    xy = np.c_[cc * 2.0, rr * 2.0]
    # the projection model of the same camera takes (x_px, y_px, v) to the camera frame
    pts = CAM.projection_model().to_metric(xy[:, 0], xy[:, 1], vmap[rr, cc].astype(float))
    assert np.median(pts[:, 2]) == pytest.approx(450.0, rel=0.005)  # the plane's distance
    # and the total-focus intensity there is the texture at that object point (surface y = -camera y)
    u = (pts[:, 0] + 50.0) / 0.05
    w = (-pts[:, 1] + 37.5) / 0.05
    inside = (u > 1) & (u < 1998) & (w > 1) & (w < 1498)
    truth = tex[w[inside].astype(int), u[inside].astype(int)]
    corr = np.corrcoef(truth, tf[rr, cc][inside])[0, 1]
    assert corr > 0.7  # 1.5 mm features: resolved; seams and vignetting remain


def test_8_bit_rgb_and_16_bit_mono_raws_give_the_same_depth():
    im = _plane(600.0, seed=3)
    v_true = float(CAM.virtual_depth(600.0))
    mono16 = (im.raw.astype(np.uint32) << 4).astype(np.uint16)  # 12-bit DN in a 16-bit container
    rgb8 = np.repeat((im.raw >> 4).astype(np.uint8)[..., None], 3, axis=2)
    np.testing.assert_allclose(luminance(rgb8)[5, 7], (im.raw[5, 7] >> 4) / 255.0, rtol=1e-12)  # Rec. 709 sums to 1
    for raw in (mono16, rgb8):
        lens = estimate_virtual_depth(raw, im.calib).lenses
        ok = lens.reason == HoleReason.OK
        assert np.median(lens.virtual_depth[ok]) == pytest.approx(v_true, rel=0.005)


def test_raw_that_does_not_match_the_xml_is_refused():
    im = _plane(600.0)
    with pytest.raises(CalibXmlError, match="480 x 400"):
        estimate_virtual_depth(im.raw[:, :400], im.calib)


@pytest.mark.parametrize("cost", sorted(COSTS))
def test_every_cost_measures_the_plane(cost):
    im = _plane(600.0, seed=7)
    lens = estimate_virtual_depth(im.raw, im.calib, settings=DepthSettings(cost=cost)).lenses
    ok = lens.reason == HoleReason.OK
    assert ok.mean() > 0.5
    assert np.median(lens.virtual_depth[ok]) == pytest.approx(
        float(CAM.virtual_depth(600.0)), rel=0.01
    )  # census is coarser


def test_settings_are_validated():
    with pytest.raises(DisparityError, match="cost"):
        DepthSettings(cost="mutual-information")
    with pytest.raises(DisparityError, match="virtual_depth_range"):
        DepthSettings(virtual_depth_range=(0.5, 3))


def test_total_focus_skips_only_what_no_measured_lens_can_reach():
    import dataclasses

    from plenoptic.disparity import total_focus

    # a 24 x 20 mm plane in the middle of the ~45 x 37 mm view: the sensor's rim sees black
    im = render(CAM, textured_plane(450.0, size_mm=(24, 20), feature_mm=2.5, texel_mm=0.05, rng=7), seed=7)
    res = estimate_virtual_depth(im.raw, im.calib)
    lens = res.lenses
    img = luminance(im.raw)
    vmap, tf = total_focus(img, lens, im.calib)
    assert np.isnan(vmap[:, :20]).all() and np.isfinite(vmap).mean() > 0.2  # the dark rim: no depth
    # give the four corner lenses a depth: the whole sensor is then within reach, nothing is skipped
    corners = [int(np.argmin(s * lens.centres_px[:, 0] + t * lens.centres_px[:, 1])) for s in (1, -1) for t in (1, -1)]
    v = lens.virtual_depth.copy()
    v[corners] = 3.0
    full_v, full_tf = total_focus(img, dataclasses.replace(lens, virtual_depth=v), im.calib)
    yy, xx = np.mgrid[: vmap.shape[0], : vmap.shape[1]]
    far = np.ones(vmap.shape, dtype=bool)
    for k in corners:  # away from the corner lenses (3 pitches + their micro image), the maps are equal
        far &= np.hypot(xx - lens.centres_px[k, 0], yy - lens.centres_px[k, 1]) > 4 * CAM.mla.diameter_px
    np.testing.assert_array_equal(vmap[far], full_v[far])  # NaN where neither has a value
    np.testing.assert_array_equal(tf[far], full_tf[far])
