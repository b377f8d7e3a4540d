"""The ray tracer against the geometry and radiometry it should reproduce (issue 11 §5)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from plenoptic.raw import (
    RawError,
    SensorNoise,
    circle_grid,
    facing_camera,
    micro_blur_diameter_px,
    r12_like_camera,
    render,
    render_irradiance,
    spc_camera,
    textured_plane,
    uniform_scene,
)

CAM = r12_like_camera()
# the same camera with micro lenses focused near the pupil (f = 1.01 B): sharp micro-image rims
SHARP = CAM.replace(
    mla=dataclasses.replace(
        CAM.mla,
        lens_types=tuple(
            dataclasses.replace(t, focal_length_mm=1.01 * CAM.mla_sensor_distance_mm) for t in CAM.mla.lens_types
        ),
    )
)


def _cells(cam, win, e):
    """Per micro image: centre (predicted), energy and centroid over its Voronoi cell of the window."""
    x0, y0, w, h = win
    grid = cam.micro_image_grid()
    yy, xx = np.mgrid[y0 : y0 + h, x0 : x0 + w]
    xy = np.c_[xx.ravel(), yy.ravel()].astype(float)
    lab = grid.nearest_lens(xy)
    keys, inv = np.unique(lab, axis=0, return_inverse=True)
    inv = inv.ravel()
    centres = grid.centre_px(keys)
    r = grid.diameter_px / 2
    inside = (
        (centres[:, 0] - r > x0 + 1)
        & (centres[:, 0] + r < x0 + w - 2)
        & (centres[:, 1] - r > y0 + 1)
        & (centres[:, 1] + r < y0 + h - 2)
    )
    ev = e.ravel()
    energy = np.bincount(inv, ev, len(keys))
    with np.errstate(invalid="ignore"):  # cells without light (outside the pupil) are not 'inside' anyway
        cx = np.bincount(inv, ev * xy[:, 0], len(keys)) / energy
        cy = np.bincount(inv, ev * xy[:, 1], len(keys)) / energy
    return keys[inside], centres[inside], energy[inside], np.c_[cx, cy][inside], lab, inv, inside


def _chief_cos4(cam, centres):
    c_mm = (centres - cam.principal_point_px) * cam.pixel_size_mm / (1 + cam.pupil_ratio)
    t2 = np.sum(c_mm**2, axis=1) / cam.exit_pupil_distance_mm**2
    return 1.0 / (1.0 + t2) ** 2


def test_white_scene_conserves_energy_per_micro_image():
    win = (1990, 1480, 110, 100)
    e, _, _ = render_irradiance(CAM, uniform_scene(), rays_per_pixel=16, window_px=win, truth=False)
    keys, centres, energy, _, _, _, _ = _cells(CAM, win, e)
    types = CAM.micro_image_grid().lens_type_index(keys)
    assert len(energy) >= 9 and set(types) == {0, 1, 2}
    # paraxial étendue: a lens passes A_lens A_pupil / D^2, i.e. the pinhole micro-image area (px^2)
    expected = math.pi / 4 * CAM.micro_image_diameter_px**2 * _chief_cos4(CAM, centres)
    ratio = energy / expected
    # a blurred type spills more into its neighbours' cells than it receives: per type the cell energy
    # differs (crosstalk), but what one type gives another receives, so the mean over types is conserved
    per_type = [ratio[types == t].mean() for t in range(3)]
    assert np.mean(per_type) == pytest.approx(1.0, abs=0.005)  # 16 rays x ~400 px: MC noise ~0.2 %
    assert max(per_type) - min(per_type) > 0.02  # and the crosstalk is really there


def test_micro_image_centres_and_diameter_follow_the_pupil_geometry():
    # micro lenses focused near the pupil (f = 1.01 B: the pupil edge blurs by 0.2 px), no rim (its
    # clipping would move the centroids): the micro images are sharp discs, so a cell's centroid is
    # its centre; with the default types the blurred rims (2-4 px) spill past the hexagonal cells,
    # and the cut tails move the centroids by up to 0.2 px
    cam = SHARP.replace(rim_distance_mm=None, rim_diameter_mm=None)
    win = (3600, 2600, 150, 120)  # ~2000 px off axis: centres shifted ~16 px from the lens axes
    e, _, _ = render_irradiance(cam, uniform_scene(), rays_per_pixel=16, window_px=win, truth=False)
    keys, centres, energy, centroid, lab, inv, inside = _cells(cam, win, e)
    lens_centres = cam.mla.centre_px(keys)
    shift = np.linalg.norm(centres - lens_centres, axis=1)
    assert shift.min() > 14  # the test is meaningful: chief rays from the pupil centre land far from the axes
    np.testing.assert_allclose(centroid, centres, atol=0.1)  # eq. 19 centres; MC noise and the cos^4 gradient < 0.05 px
    # diameter: pixels above half the plateau cover the pinhole micro image (blur is symmetric about its edge)
    ev = e.ravel()
    for k in np.flatnonzero(inside)[:4]:
        plateau = np.median(ev[(inv == k)][ev[inv == k] > 0.8 * ev[inv == k].max()])
        area = np.sum(ev[inv == k] > 0.5 * plateau)
        d = math.sqrt(4 * area / math.pi)
        assert d == pytest.approx(cam.micro_image_diameter_px, abs=0.5)  # area count: ±0.5 px of the rim


def test_white_scene_shows_vignetting_as_pupil_and_rim_predict():
    centre_win, corner_win = (1990, 1480, 100, 90), (3900, 2900, 150, 150)
    res = {}
    # sharp micro images: blurred rims of different types would trade light between cells (crosstalk)
    for name, win in (("centre", centre_win), ("corner", corner_win)):
        e, _, _ = render_irradiance(SHARP, uniform_scene(), rays_per_pixel=16, window_px=win, truth=False)
        _, centres, energy, _, _, _, _ = _cells(SHARP, win, e)
        res[name] = (centres, energy)
    c0 = np.median(res["centre"][1] / _chief_cos4(CAM, res["centre"][0]))
    centres, energy = res["corner"]
    measured = energy / c0
    # independent prediction: cos^4 of the chief ray times the part of the cone (pupil -> lens centre)
    # that passes the rim stop, by Monte Carlo over the pupil disc
    rng = np.random.default_rng(5)
    rp, d, wr, rr = (
        CAM.exit_pupil_diameter_mm / 2,
        CAM.exit_pupil_distance_mm,
        CAM.rim_distance_mm,
        CAM.rim_diameter_mm / 2,
    )
    u = rng.uniform(-1, 1, (200000, 2))
    u = rp * u[np.sum(u**2, axis=1) <= 1]
    c_mm = (centres - CAM.principal_point_px) * CAM.pixel_size_mm / (1 + CAM.pupil_ratio)
    frac = np.array([np.mean(np.sum((c + (u - c) * wr / d) ** 2, axis=1) <= rr**2) for c in c_mm])
    predicted = frac * _chief_cos4(CAM, centres)
    assert predicted.max() < 0.9  # the corner is really vignetted
    np.testing.assert_allclose(measured, predicted, rtol=0.02)  # lens aperture spreads the cone by ~1 %


def _ncc_shift(e, a, b, direction, shifts, radius=5.0):
    """Shift s (px): what micro image a shows at a + δ, micro image b shows at b + δ − s·direction.

    The patches sit symmetrically (δ = s/2 · direction), so both stay inside their micro images.
    """
    yy, xx = np.mgrid[-6:7, -6:7]
    m = xx**2 + yy**2 <= radius**2
    best = []
    for s in shifts:
        qa = a + 0.5 * s * direction
        qb = b - 0.5 * s * direction
        pa = map_coordinates(e, [qa[1] + yy[m], qa[0] + xx[m]], order=3)
        pb = map_coordinates(e, [qb[1] + yy[m], qb[0] + xx[m]], order=3)
        best.append(np.mean((pa - pa.mean()) * (pb - pb.mean())) / (pa.std() * pb.std()))
    best = np.asarray(best)
    k = int(np.argmax(best))
    if 0 < k < len(best) - 1:  # parabola through the peak
        den = best[k - 1] - 2 * best[k] + best[k + 1]
        return shifts[k] + 0.5 * (best[k - 1] - best[k + 1]) / den * (shifts[1] - shifts[0])
    return shifts[k]


@pytest.mark.parametrize("distance_mm", [450.0, 750.0])
def test_textured_plane_repeats_across_neighbours_by_its_virtual_depth(distance_mm):
    win = (1960, 1460, 170, 150)
    scene = textured_plane(distance_mm, size_mm=(60, 50), feature_mm=0.8, contrast=0.9, texel_mm=0.05, rng=3)
    e, v, _ = render_irradiance(CAM, scene, rays_per_pixel=16, window_px=win)
    v_true = float(CAM.virtual_depth(distance_mm))
    assert np.nanmedian(v) == pytest.approx(v_true, rel=1e-9)  # truth map is the thin-lens v
    grid = CAM.micro_image_grid()
    ij, centres, _ = grid.lenses((4080, 3068))
    x0, y0, w, h = win
    sel = (
        (centres[:, 0] > x0 + 40)
        & (centres[:, 0] < x0 + w - 40)
        & (centres[:, 1] > y0 + 40)
        & (centres[:, 1] < y0 + h - 40)
    )
    local = lambda p: p - (x0, y0)  # noqa: E731
    # a feature seen by lens i appears in neighbour j shifted back by |c_j - c_i| (1/v + B/D)
    expected = CAM.mla.diameter_px * (1 / v_true + CAM.pupil_ratio)
    shifts = np.arange(expected - 3, expected + 3, 0.1)
    est = []
    for k in np.flatnonzero(sel):
        for off in ([1, 0], [0, 1]):
            j = grid.centre_px([ij[k] + off])[0]
            direction = (j - centres[k]) / np.linalg.norm(j - centres[k])
            est.append(_ncc_shift(e, local(centres[k]), local(j), direction, shifts))
    assert len(est) >= 10
    assert np.median(est) == pytest.approx(expected, rel=0.01)  # seed 001 eq. 2.3-2.7; 1 %: interpolation bias


def test_defocus_blur_per_lens_type_follows_the_thin_lens():
    distance, dot_mm = 450.0, 2.0  # a 4 px dot image: its discrete second moment is insensitive to the pixel phase
    # one bright dot on the axis on a black plate (the circle-grid builder with a single dot)
    scene = circle_grid([[0.0, 0.0]], dot_mm, (10.0, 10.0), facing_camera(distance), plate_origin_mm=(-5, -5),
                        dot_reflectance=1.0, plate_reflectance=0.0, texel_mm=0.02)  # fmt: skip
    v = float(CAM.virtual_depth(distance))
    # its virtual image (a disc of dot · b/Z) appears in each micro image scaled by 1/v (pinhole at the lens centre)
    r_dot_px = 0.5 * dot_mm * float(CAM.image_distance_mm(distance)) / distance / v / CAM.pixel_size_mm
    grid = CAM.micro_image_grid()
    ij, centres, types = grid.lenses((4080, 3068))
    # the lens on the axis and those 15-42 px off it (the spot stays inside each cell). The on-axis
    # lens showed a 3-10 % larger second moment (seed-dependent) until the height field got a floor:
    # its micro image sees ±5.6 mm of the 10 mm plate, and rays passing beside the plate hit its
    # bottomless side wall 4-6 mm deep, where the wall texture (x + z, y) is the dot's: one ray in
    # 256 on a few rim pixels, 9-10 px out, weighted by r² (test below)
    r_off = np.linalg.norm(centres - CAM.principal_point_px, axis=1)
    near = r_off < 42
    win = (1985, 1480, 110, 110)
    # own lenses only: a neighbour's spot near the shared border spills into the cell (crosstalk) and
    # would dominate the second moment
    e, _, _ = render_irradiance(CAM, scene, rays_per_pixel=256, window_px=win, truth=False, crosstalk=False)
    yy, xx = np.mgrid[win[1] : win[1] + win[3], win[0] : win[0] + win[2]]
    lab = grid.nearest_lens(np.c_[xx.ravel(), yy.ravel()]).reshape(*e.shape, 2)
    seen = set()
    for k in np.flatnonzero(near):
        wgt = e * np.all(lab == ij[k], axis=2)
        if wgt.sum() <= 0:
            continue
        mx, my = (wgt * xx).sum() / wgt.sum(), (wgt * yy).sum() / wgt.sum()
        var = 0.5 * ((wgt * ((xx - mx) ** 2 + (yy - my) ** 2)).sum() / wgt.sum())
        f = CAM.mla.lens_types[types[k]].focal_length_mm
        r_pred = micro_blur_diameter_px(v, f, CAM.mla_sensor_distance_mm, CAM.mla.diameter_px) / 2
        # uniform discs of radius r have variance r^2/4 per axis; blur, dot image and pixel (1/12) add
        expected_var = r_pred**2 / 4 + r_dot_px**2 / 4 + 1 / 12
        # 6 %: 256 rays over the dot, and the pixel sampling of the disc edges
        assert var == pytest.approx(expected_var, rel=0.06)
        seen.add(int(types[k]))
    assert seen == {0, 1, 2}
    assert r_off[near].min() < 1.0  # the on-axis lens was among them


def test_rays_passing_beside_a_plate_see_the_background_not_its_wall():
    # the circle-grid plate of the defocus test, seen by the on-axis micro lens: its micro image
    # reaches beyond the plate's edge, so some rays pass beside it
    distance = 450.0
    scene = circle_grid([[0.0, 0.0]], 2.0, (10.0, 10.0), facing_camera(distance), plate_origin_mm=(-5, -5),
                        dot_reflectance=1.0, plate_reflectance=0.0, texel_mm=0.02)  # fmt: skip
    centre = CAM.micro_image_grid().centre_px(CAM.micro_image_grid().nearest_lens([CAM.principal_point_px]))[0]
    win = (int(centre[0]) - 13, int(centre[1]) - 13, 27, 27)
    _, _, p = render_irradiance(CAM, scene, rays_per_pixel=64, window_px=win, crosstalk=False)
    hit = np.isfinite(p[..., 2])
    assert hit.any() and (~hit).any()  # some pixels see the plate, some only beside it
    # a sheet has no walls: every hit lies in its plane (before the floor, rays passing beside it hit
    # its bottomless side wall anywhere below: rim pixels' mean depth up to 3.4 m behind the plate)
    assert np.abs(p[hit, 2] - distance).max() < 1e-6
    # and within its footprint
    assert np.abs(p[hit, :2]).max() <= 5.0 + 1e-6


def test_same_seed_same_image_other_seed_other_noise():
    scene = textured_plane(600.0, size_mm=(60, 50))
    win = (2000, 1500, 40, 30)
    a = render(CAM, scene, window_px=win, seed=7)
    b = render(CAM, scene, window_px=win, seed=7)
    c = render(CAM, scene, window_px=win, seed=8)
    np.testing.assert_array_equal(a.raw, b.raw)
    np.testing.assert_array_equal(a.irradiance, b.irradiance)
    assert np.mean(a.raw != c.raw) > 0.5  # shot + read noise change most pixels


def test_sensor_noise_statistics_and_bayer_phase():
    from plenoptic.raw import bayer_colours, expose

    e = np.full((200, 200), 0.5)
    noise = SensorNoise(read_noise_e=5.0)
    raw, mean = expose(e, noise, 3)
    dn = raw.astype(float) * noise.gain_e_per_dn
    assert dn.mean() == pytest.approx(0.5 * noise.white_level_e, rel=0.003)  # 40k px: mean to 0.05 %
    # Poisson + read noise + quantisation (gain^2/12) in electrons
    assert dn.var() == pytest.approx(0.5 * noise.white_level_e + 25 + noise.gain_e_per_dn**2 / 12, rel=0.03)
    col = bayer_colours((4, 4), "RGGB", origin_px=(1, 0))
    assert col[0].tolist() == [1, 0, 1, 0]  # window starting at an odd column begins with G
    with pytest.raises(RawError, match="bayer"):
        SensorNoise(bayer="XYZW")


def test_standard_plenoptic_camera_micro_images_match_seed_000():
    from plenoptic.refocus import preset

    spc = preset("f193-mla2-inf")
    cam = spc_camera(spc, (14 * 30, 14 * 24))
    assert cam.mla_sensor_distance_mm == spc.lens_focal_length_mm
    win = (150, 120, 90, 80)
    e, _, _ = render_irradiance(cam, uniform_scene(5000.0), rays_per_pixel=16, window_px=win, truth=False)
    _, centres, energy, centroid, _, _, _ = _cells(cam, win, e)
    # micro-image pitch of seed 000 eq. 19, from the refocus model's own property
    assert cam.micro_image_grid().diameter_px * cam.pixel_size_mm == pytest.approx(spc.micro_image_pitch_mm, rel=1e-12)
    np.testing.assert_allclose(centroid, centres, atol=0.1)
    # matched exit pupil: M pixels across each micro image, so a lens passes pi/4 M^2 px of light
    np.testing.assert_allclose(energy, math.pi / 4 * spc.micro_image_px**2 * _chief_cos4(cam, centres), rtol=0.01)


def test_bad_arguments_name_the_parameter():
    with pytest.raises(RawError, match="window_px"):
        render(CAM, uniform_scene(), window_px=(4000, 0, 200, 10))
    with pytest.raises(RawError, match="rays_per_pixel"):
        render(CAM, uniform_scene(), rays_per_pixel=0, window_px=(0, 0, 4, 4))
