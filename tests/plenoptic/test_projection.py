"""Tests of plenoptic.projection: the virtual depth -> metric model (seed 001 §2.4)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from plenoptic.projection import (
    CameraFileError,
    PointStatus,
    ProjectionError,
    ProjectionModel,
    default_camera,
    image_distance_from_focus_mm,
    image_distance_from_total_distance_mm,
)

ALL_TERMS = dict(
    tilt_theta_rad=0.012,
    tilt_sigma_rad=-0.015,
    shift_x_mm=0.2,
    shift_y_mm=-0.1,
    k1=2e-4,
    k2=-3e-7,
    d1=2e-4,
    d2=-1e-7,
    dd=0.05,
)


@pytest.fixture
def cam() -> ProjectionModel:
    return default_camera()


@pytest.fixture
def full(cam) -> ProjectionModel:
    return cam.replace(**ALL_TERMS)


def _sensor_samples(model: ProjectionModel, n: int, rng: int = 0):
    """Random pixels over the whole sensor (edges and corners included) and v in [2, 100]."""
    gen = np.random.default_rng(rng)
    w, h = model.sensor_size_px
    x = gen.uniform(-0.5, w - 0.5, n)
    y = gen.uniform(-0.5, h - 0.5, n)
    v = gen.uniform(2.0, 100.0, n)
    cx = np.array([-0.5, w - 0.5, -0.5, w - 0.5])
    cy = np.array([-0.5, -0.5, h - 0.5, h - 0.5])
    x = np.r_[x, cx, cx]
    y = np.r_[y, cy, cy]
    v = np.r_[v, np.full(4, 2.0), np.full(4, 100.0)]
    return x, y, v


# ------------------------------------------------------------------ zero-term chain
def test_zero_term_chain_matches_hand_computation(cam):
    f, T, B, p = 25.0, 1025.0, 0.1, 0.012
    B_L = T / 2 * (1 - math.sqrt(1 - 4 * f / T))  # eq. (2.16) as printed
    x_px, y_px, v = 1500.0, 100.0, 5.0
    b_L = B_L + (v - 2) * B  # eq. (2.17): z_III = (vB - 2B) + B_L
    a = 1 / (1 / f - 1 / b_L)  # eq. (2.18)
    x3 = (x_px - 959.5) * p
    y3 = (y_px - 599.5) * p
    expect = np.array([x3 * a / b_L, y3 * a / b_L, a])  # chief ray through the lens centre
    got = cam.to_metric([x_px], [y_px], [v])[0]
    # printed eq. (2.16) loses ~1e-13 relative to cancellation; the model uses the stable form
    np.testing.assert_allclose(got, expect, rtol=1e-11)
    assert cam.image_distance_mm == pytest.approx(B_L, rel=1e-12)
    assert cam.mla_lens_distance_mm == pytest.approx(B_L - 2 * B, rel=1e-12)


def test_on_axis_z_is_thin_lens_object_distance(cam):
    v = np.linspace(2, 50, 97)
    cx, cy = cam.principal_point_px
    pts = cam.to_metric(np.full_like(v, cx), np.full_like(v, cy), v)
    b = cam.image_distance_mm + (v - 2) * cam.mla_sensor_distance_mm
    np.testing.assert_allclose(pts[:, 2], 25.0 * b / (b - 25.0), rtol=1e-13)  # float64 rounding only
    np.testing.assert_array_equal(pts[:, :2], 0.0)
    np.testing.assert_allclose(cam.object_distance_from_virtual_depth_mm(v), pts[:, 2], rtol=1e-13)
    np.testing.assert_allclose(cam.virtual_depth_from_object_distance(pts[:, 2]), v, rtol=1e-12)


def test_image_distance_extremes():
    # T_L = 4 f: the double root b = 2 f (symmetric 2f-2f imaging)
    assert image_distance_from_total_distance_mm(25.0, 100.0) == pytest.approx(50.0, rel=1e-15)
    # focus at infinity: B_L = f
    assert image_distance_from_total_distance_mm(25.0, math.inf) == 25.0
    # far focus: stable form agrees with the series f + f^2/T + 2 f^3/T^2
    T = 1e9
    assert image_distance_from_total_distance_mm(25.0, T) == pytest.approx(
        25.0 + 625.0 / T + 2 * 25.0**3 / T**2, rel=1e-15
    )
    with pytest.raises(ProjectionError, match="4 f_L"):
        image_distance_from_total_distance_mm(25.0, 99.999)
    with pytest.raises(ProjectionError, match="focus_distance_mm"):
        ProjectionModel(25.0, 90.0, 0.1, 0.012, (959.5, 599.5), (1920, 1200))


def test_eq_2_16_is_written_once():
    from plenoptic.optics import image_distance_from_conjugate_distance_mm

    # the earlier name is the same function, and its value is optics' closed form bit for bit
    assert image_distance_from_focus_mm is image_distance_from_total_distance_mm
    for f, t in [(25.0, 100.0), (35.0, 451.0), (100.0, 1e7), (25.0, math.inf)]:
        assert image_distance_from_total_distance_mm(f, t) == float(image_distance_from_conjugate_distance_mm(f, t))


def test_raw_evaluation_round_trips_and_keeps_values_below_the_minimum_virtual_depth(full):
    o = _sensor_samples(full, 500, rng=3)
    x, y, v = (np.asarray(c, dtype=np.float64) for c in o)
    pts, z3 = full.metric_raw(x, y, v)
    assert pts.shape == (len(v), 3) and z3.shape == (len(v),)
    assert np.all(z3 > full.focal_length_mm)  # every sample maps in front of the lens
    xb, yb, vb, status = full.virtual_raw(pts)
    assert np.all(status == 0)
    # Newton inversion of eq. 2.14 to 1e-14 relative; pixels ~1e3, so 1e-8 px is rounding headroom
    np.testing.assert_allclose(xb, x, atol=1e-8)
    np.testing.assert_allclose(yb, y, atol=1e-8)
    np.testing.assert_allclose(vb, v, rtol=1e-10)
    # below min_virtual_depth: to_virtual flags NaN, virtual_raw keeps the finite value
    cx, cy = full.principal_point_px
    low, _ = full.metric_raw(np.array([cx + 40.0]), np.array([cy - 30.0]), np.array([1.5]))
    assert np.isnan(full.to_virtual(low)[2]).all()
    _, _, v_low, st_low = full.virtual_raw(low)
    assert st_low[0] == 0
    assert v_low[0] == pytest.approx(1.5, rel=1e-10)  # the same round trip as above


def test_metric_jacobian_matches_the_thin_lens_closed_form(cam):
    # no distortion: X = m (x_px - cx) p, Z = m z with z = v B + b_L0 and m = f / (z - f)
    x = np.array([100.0, 959.5, 1800.0])
    y = np.array([50.0, 599.5, 1100.0])
    v = np.array([2.5, 6.0, 40.0])
    J = cam.metric_jacobian(x, y, v)
    f, p, b = cam.focal_length_mm, cam.pixel_size_mm, cam.mla_sensor_distance_mm
    z = v * b + cam.mla_lens_distance_mm
    m = f / (z - f)
    dm_dz = -f / (z - f) ** 2
    cx, cy = cam.principal_point_px
    expected = np.zeros((3, 3, 3))
    expected[:, 0, 0] = m * p
    expected[:, 1, 1] = m * p
    expected[:, 0, 2] = (x - cx) * p * dm_dz * b
    expected[:, 1, 2] = (y - cy) * p * dm_dz * b
    expected[:, 2, 2] = (m + z * dm_dz) * b
    # central differences: truncation ~h^2 times the third derivative, far below 1e-7 relative
    np.testing.assert_allclose(J, expected, rtol=1e-7, atol=1e-12)


def test_metric_jacobian_inverts_the_derivative_of_the_inverse_chain(full):
    o = _sensor_samples(full, 50, rng=5)
    x, y, v = (np.asarray(c, dtype=np.float64) for c in o)
    J = full.metric_jacobian(x, y, v)
    P, _ = full.metric_raw(x, y, v)
    h = 1e-4  # mm: the inverse chain is smooth on that scale
    K = np.empty_like(J)
    for k in range(3):
        d = np.zeros(3)
        d[k] = h
        plus = np.column_stack(full.virtual_raw(P + d)[:3])
        minus = np.column_stack(full.virtual_raw(P - d)[:3])
        K[:, :, k] = (plus - minus) / (2 * h)
    # two independent finite-difference Jacobians of mutually inverse maps: their product is I
    np.testing.assert_allclose(np.einsum("nij,njk->nik", J, K), np.broadcast_to(np.eye(3), J.shape), atol=1e-5)


def test_focus_at_infinity_flags_v2_and_maps_larger_v(cam):
    m = cam.replace(focus_distance_mm=math.inf)
    pts, st = m.to_metric_checked([959.5, 959.5], [599.5, 599.5], [2.0, 3.0])
    assert st[0] == PointStatus.BEHIND_LENS  # image at the focal plane: object at infinity
    assert st[1] == PointStatus.OK
    assert pts[1, 2] == pytest.approx(25.0 * 25.1 / 0.1, rel=1e-12)  # b = f + B


# ------------------------------------------------------------------ round trips
def test_round_trip_virtual_metric_virtual_all_terms(full):
    x, y, v = _sensor_samples(full, 50_000)
    pts, st = full.to_metric_checked(x, y, v)
    assert np.all(st == PointStatus.OK)
    xb, yb, vb, st2 = full.to_virtual_checked(pts)
    assert np.all(st2 == PointStatus.OK)
    # the bar: 1e-6 px and 1e-6 in v over v in [2, 100] and the whole sensor
    assert np.max(np.abs(xb - x)) <= 1e-6
    assert np.max(np.abs(yb - y)) <= 1e-6
    assert np.max(np.abs(vb - v)) <= 1e-6


def test_round_trip_metric_virtual_metric_all_terms(full):
    x, y, v = _sensor_samples(full, 50_000, rng=1)
    pts = full.to_metric(x, y, v)
    back = full.to_metric(*full.to_virtual(pts))
    err = np.linalg.norm(back - pts, axis=1)
    assert np.max(err) <= 1e-6  # the bar: 1e-6 mm
    # in fact ~1e-12 relative: the inverse iterates to machine precision
    assert np.max(err / np.linalg.norm(pts, axis=1)) < 1e-12


@pytest.mark.parametrize("term", sorted(ALL_TERMS))
def test_round_trip_each_term_alone(cam, term):
    m = cam.replace(**{term: ALL_TERMS[term]})
    x, y, v = _sensor_samples(m, 2000, rng=2)
    xb, yb, vb = m.to_virtual(m.to_metric(x, y, v))
    assert np.max(np.abs(np.c_[xb - x, yb - y, vb - v])) <= 1e-6  # same bar as the full model


def test_each_term_changes_the_mapping(cam):
    x, y, v = _sensor_samples(cam, 200, rng=3)
    base = cam.to_metric(x, y, v)
    for term, value in ALL_TERMS.items():
        if term == "dd":
            continue  # dd scales d1/d2, tested together below
        moved = cam.replace(**{term: value}).to_metric(x, y, v)
        assert np.max(np.abs(moved - base)) > 1e-3, term  # every term visibly acts (> 1 µm)
    with_d = cam.replace(d1=2e-4)
    assert np.max(np.abs(with_d.replace(dd=0.05).to_metric(x, y, v) - with_d.to_metric(x, y, v))) > 1e-3
    # dd alone (d1 = d2 = 0) does nothing by construction of eq. (2.15)
    np.testing.assert_array_equal(cam.replace(dd=0.05).to_metric(x, y, v), base)


def test_zero_terms_cost_nothing(cam, monkeypatch):
    """With every optional term 0 the tilt rotation is never built (no work for off terms)."""

    def boom(self):
        raise AssertionError("lens_rotation used with zero tilt")

    monkeypatch.setattr(ProjectionModel, "lens_rotation", property(boom))
    x, y, v = _sensor_samples(cam, 100)
    cam.to_virtual(cam.to_metric(x, y, v))


# ------------------------------------------------------------------ Scheimpflug
@pytest.mark.parametrize("theta", [0.01, -0.03])
def test_tilt_alone_gives_scheimpflug_plane(cam, theta):
    """A sensor-parallel image plane (constant v) maps to the object plane the Scheimpflug rule
    predicts: the image plane, the lens plane and the object plane share one line (seen reflected
    through the axis in the upright camera frame), and tan(psi) = f sin(theta) / (c - f cos(theta))."""
    m = cam.replace(tilt_theta_rad=theta)
    v = 4.0
    gx, gy = np.meshgrid(np.linspace(0, 1919, 25), np.linspace(0, 1199, 17))
    pts = m.to_metric(gx.ravel(), gy.ravel(), np.full(gx.size, v))
    centre = pts.mean(axis=0)
    _, s, vt = np.linalg.svd(pts - centre)
    normal = vt[2] * np.sign(vt[2, 2])
    assert s[2] / s[0] < 1e-12  # coplanar to rounding: the thin lens maps planes to planes
    # image plane in the lens frame: n . q = c with n = R[2, :] (sensor normal), c = b_L0 + vB
    c = m.mla_lens_distance_mm + v * m.mla_sensor_distance_mm
    f = m.focal_length_mm
    psi_expected = math.atan2(f * abs(math.sin(theta)), c - f * math.cos(theta))
    psi = math.acos(abs(normal[2]))
    assert psi == pytest.approx(psi_expected, rel=1e-9)  # exact rule, rounding only
    # the textbook small-angle form tan(psi) = (a/b) tan(theta), a/b = f/(c - f); 5%: O(theta^2 a/b)
    assert math.tan(psi) == pytest.approx(f / (c - f) * math.tan(abs(theta)), rel=0.05)
    # hinge line: object plane meets Z = 0 at Y = -c / sin(theta) (image hinge +c / sin(theta))
    d = normal @ centre
    y_hinge = d / normal[1]  # plane normal has no x component for a tilt about x
    assert abs(normal[0]) < 1e-12
    assert y_hinge == pytest.approx(-c / math.sin(theta), rel=1e-9)


def test_untilted_constant_v_is_fronto_parallel(cam):
    gx, gy = np.meshgrid(np.linspace(0, 1919, 9), np.linspace(0, 1199, 7))
    pts = cam.to_metric(gx.ravel(), gy.ravel(), np.full(gx.size, 6.0))
    assert np.ptp(pts[:, 2]) == 0.0  # no tilt, no depth distortion: one Z exactly


# ------------------------------------------------------------------ continuity / monotonicity
def test_z_continuous_and_monotonic_in_v(full):
    v = np.linspace(2.0, 100.0, 98_001)  # step 1e-3
    for x, y in ((959.5, 599.5), (0.0, 0.0), (1919.0, 1199.0), (1919.0, 0.0)):
        z = full.to_metric(np.full_like(v, x), np.full_like(v, y), v)[:, 2]
        dz = np.diff(z)
        assert np.all(dz < 0), (x, y)  # larger virtual depth = nearer object, strictly
        # continuity: no jump larger than the local slope predicts (dz/dv ~ -(a/f)^2 B)
        slope = (z / 25.0) ** 2 * 0.1 * 1e-3
        assert np.all(np.abs(dz) <= 1.1 * slope[:-1]), (x, y)


# ------------------------------------------------------------------ flags
def test_flags_per_point_not_crash(full):
    x = np.array([959.5, np.nan, 959.5, 959.5, 100.0])
    y = np.array([599.5, 599.5, 599.5, np.inf, 100.0])
    v = np.array([3.0, 3.0, 1.5, 3.0, 2.0])
    pts, st = full.to_metric_checked(x, y, v)
    assert list(st[:4]) == [
        PointStatus.OK,
        PointStatus.NONFINITE,
        PointStatus.BELOW_MIN_VIRTUAL_DEPTH,
        PointStatus.NONFINITE,
    ]
    assert np.isnan(pts[1:4]).all() and np.isfinite(pts[0]).all()
    assert np.isnan(full.to_metric(x, y, v)[2]).all()


def test_to_virtual_flags(cam):
    pts = np.array(
        [
            [0.0, 0.0, 600.0],  # fine
            [0.0, 0.0, -600.0],  # behind the lens
            [0.0, 0.0, 10.0],  # inside the focal length: no real image
            [0.0, 0.0, 5000.0],  # farther than the v = 2 plane: v < 2
            [np.nan, 0.0, 600.0],
            [0.0, 0.0, 1e6],  # 1e6 mm away: v < 2, not a crash
        ]
    )
    x, y, v, st = cam.to_virtual_checked(pts)
    assert list(st) == [
        0,
        PointStatus.BEHIND_LENS,
        PointStatus.BEHIND_LENS,
        PointStatus.BELOW_MIN_VIRTUAL_DEPTH,
        PointStatus.NONFINITE,
        PointStatus.BELOW_MIN_VIRTUAL_DEPTH,
    ]
    assert np.isfinite(v[0]) and np.isnan(v[1:]).all()


def test_folded_distortion_is_flagged_not_converged(cam):
    m = cam.replace(k1=-3e-3)  # r (1 + k1 r^2) peaks at r = 10.54 mm with value 7.03 mm
    # undistorted image radius x3 = X f / (Z - f) = 8 mm > 7.03 mm: no sensor point maps there
    x, y, v, st = m.to_virtual_checked(np.array([[8.0 * 575.0 / 25.0, 0.0, 600.0], [5.0, 0.0, 600.0]]))
    assert st[0] == PointStatus.NOT_CONVERGED
    assert st[1] == PointStatus.OK and np.isnan(x[0])


def test_v_exactly_minimum_survives_round_trip(cam):
    pts = cam.to_metric([100.0, 1800.0], [100.0, 1100.0], [2.0, 2.0])
    x, y, v, st = cam.to_virtual_checked(pts)
    assert np.all(st == 0)
    np.testing.assert_allclose(v, 2.0, atol=1e-12)  # rounding allowance is 1e-9


def test_float32_input_is_computed_in_float64(full):
    x, y, v = (a.astype(np.float32) for a in _sensor_samples(full, 100))
    pts = full.to_metric(x, y, v)
    assert pts.dtype == np.float64
    np.testing.assert_allclose(
        pts, full.to_metric(x.astype(np.float64), y.astype(np.float64), v.astype(np.float64)), rtol=0
    )


def test_invalid_parameters_named(cam):
    with pytest.raises(ProjectionError, match="pixel_size_mm"):
        cam.replace(pixel_size_mm=-1.0)
    with pytest.raises(ProjectionError, match="sensor_size_px"):
        cam.replace(sensor_size_px=(1920.5, 1200))
    with pytest.raises(ProjectionError, match="tilt_theta_rad"):
        cam.replace(tilt_theta_rad=1.0)
    with pytest.raises(ProjectionError, match="mla_sensor_distance_mm"):
        cam.replace(mla_sensor_distance_mm=13.0)  # 2B > B_L: MLA behind the lens
    with pytest.raises(ProjectionError, match="x_px, y_px, v"):
        cam.to_metric([1.0, 2.0], [1.0, 2.0, 3.0], [2.0, 2.0])
    with pytest.raises(ProjectionError, match="points_mm"):
        cam.to_virtual(np.zeros((4, 2)))


# ------------------------------------------------------------------ default camera
def test_default_camera_meets_its_documented_design(cam):
    # v = 2 at ~1000 mm, ~12 at 400 mm (the brief: v spans about [2, 12] over 400-1000 mm)
    v = cam.virtual_depth_from_object_distance([400.0, 450.0, 750.0, 1000.0])
    assert 11.5 < v[0] < 13.0
    assert 2.0 > v[3] > 1.95 and cam.focused_object_distance_mm == pytest.approx(999.36, abs=0.01)
    assert np.all(np.diff(v) < 0)
    # the 210 mm board is whole in view at 450 and 750 mm (corners inside the sensor)
    for z in (450.0, 750.0):
        corners = np.array([[sx * 105.0, sy * 105.0, z] for sx in (-1, 1) for sy in (-1, 1)])
        x, y, vv, st = cam.to_virtual_checked(corners)
        assert np.all(st == 0) and np.all(cam.in_sensor(x, y)), z
    assert cam.active_terms == ()


def test_shipped_default_camera_file_matches(cam):
    path = Path(__file__).resolve().parents[2] / "plenoptic" / "data" / "default_camera.toml"
    assert ProjectionModel.from_toml(path) == cam


# ------------------------------------------------------------------ TOML
def test_toml_round_trip(full, tmp_path):
    path = full.to_toml(tmp_path / "cam.toml")
    back = ProjectionModel.from_toml(path)
    assert back == full
    with pytest.raises(FileExistsError):
        full.to_toml(path)
    full.replace(k1=0.0).to_toml(path, overwrite=True)
    assert ProjectionModel.from_toml(path).k1 == 0.0


def test_toml_focus_at_infinity(cam, tmp_path):
    m = cam.replace(focus_distance_mm=math.inf)
    assert ProjectionModel.from_toml(m.to_toml(tmp_path / "c.toml")).focus_distance_mm == math.inf


def test_toml_rejects_unknown_and_missing_keys(cam, tmp_path):
    text = (cam.to_toml(tmp_path / "c.toml")).read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("k1_per_mm2 = 0.0", "k1_per_mm2 = 0.0\nk3_per_mm6 = 1.0"))
    with pytest.raises(CameraFileError, match="k3_per_mm6"):
        ProjectionModel.from_toml(bad)
    bad.write_text(text.replace("focal_length_mm = 25.0\n", ""))
    with pytest.raises(CameraFileError, match="focal_length_mm"):
        ProjectionModel.from_toml(bad)
    bad.write_text(text + "\n[lens]\nx = 1\n")
    with pytest.raises(CameraFileError, match="lens"):
        ProjectionModel.from_toml(bad)
    bad.write_text(text.replace("pixel_size_mm = 0.012", 'pixel_size_mm = "0.012"'))
    with pytest.raises(CameraFileError, match="pixel_size_mm"):
        ProjectionModel.from_toml(bad)
    bad.write_text(text.replace("focus_distance_mm = 1025.0", "focus_distance_mm = 50.0"))
    with pytest.raises(CameraFileError, match="4 f_L"):
        ProjectionModel.from_toml(bad)
    bad.write_text("[camera\n")
    with pytest.raises(CameraFileError, match="TOML"):
        ProjectionModel.from_toml(bad)


def test_toml_calibration_table(cam, tmp_path):
    p = cam.to_toml(tmp_path / "c.toml", calibration_info={"mean_distance_mm": 0.26, "terms": ["k1"]})
    assert ProjectionModel.from_toml(p) == cam
    with pytest.raises(CameraFileError, match="bogus"):
        cam.to_toml(tmp_path / "d.toml", calibration_info={"bogus": 1})


# ------------------------------------------------------------------ main-lens f-number
def test_f_number_is_optional_and_an_old_camera_file_still_reads(cam, tmp_path):
    text = cam.to_toml(tmp_path / "c.toml").read_text()
    assert "f_number = 2.0" in text
    old = tmp_path / "old.toml"  # a camera file written before the key existed
    old.write_text(text.replace("f_number = 2.0\n", ""))
    back = ProjectionModel.from_toml(old)
    assert back.f_number is None and back.aperture_diameter_mm is None
    assert back == cam.replace(f_number=None)
    assert "f_number" not in back.to_dict()  # TOML has no null: the key is left out, not written empty
    # the projection does not depend on the f-number
    x, y, v = _sensor_samples(cam, 50)
    np.testing.assert_array_equal(back.to_metric(x, y, v), cam.to_metric(x, y, v))


def test_f_number_round_trips_gives_the_aperture_and_is_checked(cam, tmp_path):
    m = cam.replace(f_number=2.8)
    assert ProjectionModel.from_toml(m.to_toml(tmp_path / "c.toml")).f_number == 2.8
    assert m.aperture_diameter_mm == pytest.approx(25.0 / 2.8, rel=1e-15)  # eq. 1.1: D = f / F
    for bad in (0.0, -2.0, math.nan, math.inf):
        with pytest.raises(ProjectionError, match="f_number"):
            cam.replace(f_number=bad)
