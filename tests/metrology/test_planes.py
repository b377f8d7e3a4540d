"""Plane fits and flatness: NIST L2 reference pairs, invariances, degenerate inputs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from metrology.planes import (
    CollinearPointsError,
    PlaneFitError,
    TooFewPointsError,
    fit_plane,
    flatness,
)
from tests.conftest import REFERENCE_DIR

NIST = REFERENCE_DIR / "nist-l2-planes"
SETS = ["pla7", "pla26", "pla22", "pla8"]


def _load(name):
    tok = (NIST / f"{name}.ds").read_text().split()
    n = int(tok[0])
    pts = np.array(tok[1:], dtype=np.float64).reshape(n, 3)
    fit = np.array((NIST / f"{name}.fit").read_text().split(), dtype=np.float64)
    return pts, fit[:3], fit[3:] / np.linalg.norm(fit[3:])


def _deviation(plane, c_ref, n_ref):
    n = plane.normal * np.sign(plane.normal @ n_ref)
    angle = 2 * np.arcsin(np.linalg.norm(n - n_ref) / 2)
    pos = abs((plane.centroid - c_ref) @ n_ref)
    return angle, pos


@pytest.mark.parametrize("name", SETS)
def test_tls_matches_nist(name):
    pts, c_ref, n_ref = _load(name)
    angle, pos = _deviation(fit_plane(pts, "tls"), c_ref, n_ref)
    assert angle <= 0.01e-6  # issue 5: <= 0.01 µrad in normal
    assert pos <= 1e-9  # issue 5: <= 1e-9 mm in position


@pytest.mark.parametrize("name", SETS)
def test_tls_nist_after_rigid_motion_far_from_origin(name):
    pts, c_ref, n_ref = _load(name)
    rot = Rotation.from_rotvec([0.3, -1.1, 0.7]).as_matrix()
    shift = np.array([1e6, -1e6, 1e6])
    moved = pts @ rot.T + shift
    angle, pos = _deviation(fit_plane(moved, "tls"), rot @ c_ref + shift, rot @ n_ref)
    assert angle <= 0.05e-6  # issue 5: <= 0.05 µrad after a 1e6 mm translation
    assert pos <= 1e-6  # issue 5: <= 1e-6 mm


@pytest.mark.parametrize("name", SETS)
def test_tls_nist_float32_input(name):
    pts, c_ref, n_ref = _load(name)
    p32 = pts.astype(np.float32)
    angle, pos = _deviation(fit_plane(p32, "tls"), c_ref, n_ref)
    assert angle <= 0.1e-6  # issue 5: <= 0.1 µrad with float32 data
    # position within the float32 rounding of the input (half an ulp at the data's magnitude)
    assert pos <= np.spacing(np.float32(np.abs(pts).max())) * 1.0


def test_height_lsq_fails_on_near_vertical_nist_plane_where_tls_does_not():
    pts, c_ref, n_ref = _load("pla8")
    tls = fit_plane(pts, "tls")
    hl = fit_plane(pts, "height_lsq")
    a_tls, _ = _deviation(tls, c_ref, n_ref)
    a_hl, _ = _deviation(hl, c_ref, n_ref)
    # issue 5 bar for the NIST sets: <= 0.01 µrad in normal
    assert a_tls < 1e-8
    assert a_hl > 0.1  # the vertical-residual regression is ill-posed for a plane with normal ≈ +y
    assert hl.condition_number > 10 * tls.condition_number  # and its conditioning figure flags it (647 vs 35)


@pytest.mark.parametrize("method", ["tls", "height_lsq", "three_point", "ransac", "robust"])
def test_every_method_exact_on_noise_free_tilted_plane(method):
    rng = np.random.default_rng(3)
    n_true = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    uv = rng.uniform(-100, 100, size=(500, 2))
    e1 = np.cross(n_true, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n_true, e1)
    pts = np.array([5.0, -3.0, 450.0]) + uv[:, :1] * e1 + uv[:, 1:] * e2
    pl = fit_plane(pts, method)
    # normal points towards the origin (the camera): the stated orientation rule
    assert pl.normal @ pl.centroid < 0
    assert abs(abs(pl.normal @ n_true) - 1) < 1e-12  # exact data: agreement to rounding
    # exact data at 450 mm: the centroid lies on the plane to float64 rounding (~1e-13 mm)
    assert abs((pl.centroid - pts[0]) @ n_true) < 1e-9


def test_robust_and_ransac_ignore_gross_outliers_but_tls_does_not():
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-50, 50, (2000, 2)), rng.normal(0, 0.01, 2000)])
    pts[:200, 2] += rng.uniform(5, 20, 200)  # 10 % outliers on one side
    tilt = {m: np.arccos(abs(fit_plane(pts, m).normal[2])) for m in ("tls", "robust", "ransac")}
    assert tilt["robust"] < 1e-3 and tilt["ransac"] < 1e-3  # 0.01 mm noise over 100 mm: mrad at most
    assert tilt["tls"] > 3 * max(tilt["robust"], tilt["ransac"])


def test_orientation_rules():
    pts = np.array([[0, 0, 10.0], [1, 0, 10], [0, 1, 10], [1, 1, 10]])
    assert fit_plane(pts).normal[2] == pytest.approx(-1.0)  # towards the origin
    assert fit_plane(pts, orient="+z").normal[2] == pytest.approx(1.0)
    assert fit_plane(pts, orient=[0, 0, -5]).normal[2] == pytest.approx(-1.0)
    through_origin = pts - [0, 0, 10]
    assert fit_plane(through_origin).normal[2] == pytest.approx(1.0)  # tie-break: largest component > 0
    with pytest.raises(PlaneFitError, match="orient"):
        fit_plane(pts, orient="sideways")


@pytest.mark.parametrize("method", ["tls", "height_lsq", "three_point", "ransac", "robust"])
def test_collinear_and_too_few_points_raise(method):
    line = np.column_stack([np.arange(10.0), 2 * np.arange(10.0), np.zeros(10)])
    with pytest.raises(CollinearPointsError):
        fit_plane(line, method)
    with pytest.raises(TooFewPointsError, match="at least 3"):
        fit_plane(line[:2], method)
    with pytest.raises(CollinearPointsError):
        fit_plane(np.ones((5, 3)), method)


def test_bad_inputs_raise_value_errors_naming_the_parameter():
    with pytest.raises(PlaneFitError, match=r"shape \(N, 3\)"):
        fit_plane(np.zeros((4, 2)))
    with pytest.raises(PlaneFitError, match="NaN"):
        fit_plane(np.array([[0, 0, 0], [1, 0, 0], [0, 1, np.nan], [1, 1, 0.0]]))
    with pytest.raises(PlaneFitError, match="method"):
        fit_plane(np.eye(3), "lsq")
    assert issubclass(PlaneFitError, ValueError)


def test_three_points_exact_plane_eq_3_2():
    a, b, c = np.array([1.0, 2, 3]), np.array([4.0, 0, 3]), np.array([0.0, 5, 4])
    pl = fit_plane(np.stack([a, b, c]), "three_point")
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    # three exact points: the normal is one normalised cross product, a few ulps at most
    assert abs(abs(pl.normal @ n) - 1) < 1e-15
    assert pl.rms_mm < 1e-14


def test_parallel_planes_share_one_normal():
    rng = np.random.default_rng(2)
    n = np.array([0.0, 0.05, 1.0]) / np.linalg.norm([0.0, 0.05, 1.0])
    pts, groups = [], []
    for g, off in enumerate([0.0, 3.0, 7.5]):
        xy = rng.uniform(-20, 20, (100, 2)) + [40 * g, 0]
        z = (off - n[0] * xy[:, 0] - n[1] * xy[:, 1]) / n[2]
        pts.append(np.column_stack([xy, z]))
        groups.append(np.full(100, g))
    pts, groups = np.vstack(pts), np.concatenate(groups)
    pl = fit_plane(pts, "tls", groups=groups, orient="+z")
    # exact parallel planes: one shared normal to rounding
    assert np.linalg.norm(pl.normal - n) < 1e-12
    assert np.linalg.norm(fit_plane(pts, "tls", orient="+z").normal - n) > 1e-3  # one plane is wrong here


def test_flatness_two_parallel_planes_closed_form():
    rng = np.random.default_rng(5)
    xy = rng.uniform(-10, 10, (400, 2))
    z = np.where(np.arange(400) % 2 == 0, 0.0, 0.25)
    z[::7] = rng.uniform(0, 0.25, z[::7].size)  # interior points do not change the zone
    pts = np.column_stack([xy, z])
    mz = flatness(pts, "minimum_zone")
    assert mz == pytest.approx(0.25, abs=1e-9)  # LP optimum is the slab width
    assert flatness(pts, "lsq") >= mz - 1e-12


def test_minimum_zone_not_above_lsq_and_rotation_invariant():
    rng = np.random.default_rng(7)
    xy = rng.uniform(-14, 14, (3000, 2))
    z = 0.02 * rng.standard_normal(3000) + 0.001 * xy[:, 0] ** 2  # curved face: LSQ range > zone
    pts = np.column_stack([xy, z])
    mz, lsq = flatness(pts, "minimum_zone"), flatness(pts, "lsq")
    assert mz < lsq
    rot = Rotation.from_rotvec([0.4, 0.2, 1.0]).as_matrix()
    moved = pts @ rot.T + [1e3, -2e3, 450.0]
    assert flatness(moved, "minimum_zone") == pytest.approx(mz, rel=1e-7)  # LP tolerance ~1e-9 relative
    # a rigid motion to 2e3 mm changes the LSQ range by ~5e-14 relative (rounding); 1e-9 is a wide margin
    assert flatness(moved, "lsq") == pytest.approx(lsq, rel=1e-9)
