"""Raw fidelity end to end: per-face std of the exported cloud against eq. 2.8/2.10 (issue 11 §5)."""

from __future__ import annotations

import numpy as np
import pytest

from plenoptic import RawFidelity, SimulationError, board_window_px, iter_raw_capture, stepped_board
from plenoptic.depth import sigma_object_distance_mm
from plenoptic.disparity import HoleReason
from plenoptic.raw import facing_camera, r12_like_camera

CAM = r12_like_camera(sensor_size_px=(480, 400))  # the R12-like optics on a small, fast sensor
MODEL = CAM.projection_model()
STEP_MM = 20.0  # the near face's height above the far one


def _two_faces(distance_mm: float):
    """Two fronto-parallel faces, the step along the view's vertical centre line; one acquisition."""
    board = facing_camera(distance_mm) @ np.array([[1, 0, 0, -100.0], [0, 1, 0, -100.0], [0, 0, 1, 0], [0, 0, 0, 1]])
    scene = stepped_board(np.array([[0.0, STEP_MM]]), (100.0, 200.0), board, feature_mm=2.5, texel_mm=0.1, rng=5)
    acq = next(iter_raw_capture(CAM, scene, board, MODEL, window_px=(0, 0, 480, 400), rng=1))
    return acq


def _face(acq, distance_mm: float, near: bool):
    """Measured within-face std (mm, plane-fit residual) and the eq. 2.10 prediction for one face."""
    p = acq.points_mm
    q = p[p[:, 0] > 3.0] if near else p[p[:, 0] < -3.0]  # 3 mm off the step: the edge's smear is not noise
    c = q - q.mean(axis=0)  # centre before fitting
    a = np.c_[c[:, 0], c[:, 1], np.ones(len(c))]
    coef, *_ = np.linalg.lstsq(a, c[:, 2], rcond=None)
    measured = float(np.std(c[:, 2] - a @ coef))
    lens = acq.lenses
    lx = lens.lens_centres_px[:, 0] - CAM.principal_point_px[0]
    sel = (lens.reason == HoleReason.OK) & ((lx > 30) if near else (lx < -30))
    # eq. 2.8 with the estimator's own σ_px over its n pairs (LensDepth.sigma_v), then eq. 2.10
    sigma_v = float(np.median(lens.sigma_v[sel]))
    a_mm = distance_mm - (STEP_MM if near else 0.0)
    predicted = float(sigma_object_distance_mm(a_mm, CAM.main_focal_length_mm, CAM.mla_sensor_distance_mm, sigma_v))
    return measured, predicted, float(np.median(lens.virtual_depth[sel]))


@pytest.fixture(scope="module")
def faces():
    out = {}
    for d in (450.0, 600.0, 800.0):
        acq = _two_faces(d)
        out[d] = [_face(acq, d, near) for near in (False, True)]
    return out


def test_per_face_std_follows_eq_2_10_with_the_estimators_own_noise(faces):
    for d, rows in faces.items():
        for measured, predicted, _ in rows:
            # predicted, not fitted. Below 1: the per-pixel map averages the several lenses that see a
            # point (their errors correlate through shared pairs, so not by √n); above 1.2 would be
            # noise the estimator does not report. The band's floor is v² lenses per point at v ≈ 5.
            assert 0.35 < measured / predicted < 1.2, (d, measured, predicted)


def test_per_face_std_grows_with_distance_and_the_ratio_with_fewer_lenses_per_point(faces):
    std = {d: np.mean([m for m, _, _ in rows]) for d, rows in faces.items()}
    assert std[450.0] < std[600.0] < std[800.0]  # issue 11 §5: grows with distance
    ratio = {d: np.mean([m / p for m, p, _ in rows]) for d, rows in faces.items()}
    # a point at v ≈ 2.7 (800 mm) is seen by ~4x fewer micro images than at v ≈ 5.3 (450 mm):
    # less averaging in the map, so the measured std comes closer to the per-lens prediction
    assert ratio[800.0] > ratio[450.0]


def test_faces_are_measured_at_their_true_virtual_depth(faces):
    for d, rows in faces.items():
        for (_, _, v), near in zip(rows, (False, True)):
            v_true = float(CAM.virtual_depth(d - (STEP_MM if near else 0.0)))
            assert v == pytest.approx(v_true, rel=0.005)  # the estimator's 0.5 % (issue 11 §5)


def test_board_window_holds_the_corners_and_refuses_a_board_out_of_range():
    full = r12_like_camera()  # the whole R12-sized sensor: the window is not clipped by its border
    corners = np.array([[-60.0, -50.0, 750.0], [60.0, 50.0, 730.0]])
    x0, y0, w, h = board_window_px(full, corners)
    x, y, v = full.projection_model().to_virtual(corners)
    pad = full.mla.diameter_px * (np.max(v) + 2.0)  # (v_max + 2) pitches (module notes)
    assert x0 == pytest.approx(np.min(x) - pad, abs=1) and x0 + w == pytest.approx(np.max(x) + pad + 1, abs=1)
    assert y0 == pytest.approx(np.min(y) - pad, abs=1) and y0 + h == pytest.approx(np.max(y) + pad + 1, abs=1)
    assert w * h < 0.25 * 4080 * 3068  # only the board's part of the sensor is rendered
    with pytest.raises(SimulationError, match="range"):
        board_window_px(CAM, np.array([[0.0, 0.0, 5000.0]]))  # beyond v = 2: no micro-image pairs


@pytest.mark.parametrize(
    ("kw", "name"),
    [({"rays_per_pixel": 0}, "rays_per_pixel"), ({"contrast": 1.5}, "contrast"), ({"feature_mm": 0}, "feature_mm")],
)
def test_raw_fidelity_names_a_bad_setting(kw, name):
    with pytest.raises(SimulationError, match=name):
        RawFidelity(**kw)
