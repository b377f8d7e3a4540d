"""The thesis' algorithm 1 pick: three single plate points, reproducible and well separated."""

from __future__ import annotations

import numpy as np
import pytest

from metrology.pick import PICK_INSET, PlatePickError, pick_plate_points


def _frame_plate(n=20_000, rng=0):
    # a 210 mm plate seen as its 14 mm border only (the blocks cover the middle)
    xy = np.random.default_rng(rng).uniform(0.0, 210.0, (n, 2))
    border = (xy.min(axis=1) < 14.0) | (xy.max(axis=1) > 196.0)
    return xy[border]


def test_same_seed_same_points_other_seed_other_points():
    xy = _frame_plate()
    a, b = pick_plate_points(xy, seed=3), pick_plate_points(xy, seed=3)
    assert np.array_equal(a, b)
    others = {tuple(pick_plate_points(xy, seed=s)) for s in range(8)}
    assert len(others) > 1  # the seed changes the corners chosen and the click jitter


@pytest.mark.parametrize("seed", range(10))
def test_points_are_distinct_and_well_separated(seed):
    xy = _frame_plate()
    idx = pick_plate_points(xy, seed=seed)
    assert len(set(idx.tolist())) == 3
    p = xy[idx]
    d = np.linalg.norm(p[:, None] - p[None], axis=2)[np.triu_indices(3, 1)]
    # aims at corners inset 10 % of 210 mm: legs 168 mm; jitter 4 % (8.4 mm) and snapping to the
    # 14 mm border move each point by < ~40 mm at 4σ, so every side stays above 100 mm
    assert d.min() > 100.0
    u, v = p[1] - p[0], p[2] - p[0]
    area = 0.5 * abs(u[0] * v[1] - u[1] * v[0])
    assert area > 0.25 * (0.8 * 210.0) ** 2  # well above collinear: half the right triangle of the aims


def test_no_jitter_picks_the_points_nearest_the_inset_corners():
    xy = _frame_plate(rng=1)
    idx = pick_plate_points(xy, seed=0, jitter=0.0)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    corners = lo + np.array(
        [[PICK_INSET, PICK_INSET], [1 - PICK_INSET, PICK_INSET], [1 - PICK_INSET] * 2, [PICK_INSET, 1 - PICK_INSET]]
    ) * (hi - lo)
    for i in idx:
        # an independent brute force: the picked point is the nearest to one of the four aims
        nearest_aim = corners[np.argmin(np.linalg.norm(corners - xy[i], axis=1))]
        assert np.linalg.norm(xy[i] - nearest_aim) <= np.linalg.norm(xy - nearest_aim, axis=1).min() + 1e-12


@pytest.mark.parametrize(
    "xy, match",
    [(np.zeros((2, 2)), "at least 3"), (np.zeros((5, 3)), "shape"), (np.c_[np.arange(5.0), np.zeros(5)], "narrower")],
)
def test_degenerate_plates_are_refused(xy, match):
    with pytest.raises(PlatePickError, match=match):
        pick_plate_points(xy)


# --- once per run (the thesis' pick on the first acquisition, seed 001 §3.4) -----------------------


def _pick_truth_and_clouds(n_acq=4, sigma=1.0):
    from tests.metrology.test_pipeline import TRUTH, _ray_noise, capture

    cloud, cfb = capture(TRUTH, n=120_000, rng=20)
    return TRUTH, cfb, [_ray_noise(cloud, sigma, 300 + k) for k in range(n_acq)]


def _tilt_rad(a, cfb):
    err = a.board_from_camera @ cfb
    return float(np.hypot(err[0, 2], err[1, 2]))


def test_a_stored_pick_fixes_the_tilt_of_every_acquisition_whatever_its_noise():
    from metrology import PlatePick, assess

    truth, cfb, clouds = _pick_truth_and_clouds()
    first = assess(clouds[0], truth, "three_point", minimum_zone=False)
    assert first.diagnostics["plane_pick"] == "acquisition"
    pick = PlatePick(np.asarray(first.diagnostics["plane_points_camera_mm"]), 0, "first")
    # independent re-derivation of the stored plane: the normal of the three camera-frame points
    p = pick.points_camera_mm
    n = np.cross(p[1] - p[0], p[2] - p[0])
    n /= np.linalg.norm(n)
    run = [assess(c, truth, "three_point", minimum_zone=False, plate_pick=pick) for c in clouds[1:]]
    each = [assess(c, truth, "three_point_each", minimum_zone=False) for c in clouds[1:]]
    for a in run:
        # the board's z axis in the camera frame is the stored plane's normal (up to sign), to rounding
        assert abs(abs(float(a.board_from_camera[2, :3] @ n)) - 1.0) < 1e-12
        assert a.diagnostics["plane_pick"] == "run (from first)"
    t_run = [_tilt_rad(a, cfb) for a in run]
    t_each = [_tilt_rad(a, cfb) for a in each]
    assert np.ptp(t_run) < 1e-9  # one tilt per run: the new acquisitions' noise does not enter it
    # picking anew: three single points with 1 mm noise ~140 mm apart move the tilt by ~1e-2 rad
    assert np.ptp(t_each) > 1e-3


def test_plate_pick_round_trip_and_refusals():
    from metrology import PlatePick
    from metrology.pick import PlatePickError

    pts = np.array([[0.0, 0.0, 450.0], [150.0, 0.0, 452.0], [0.0, 150.0, 449.0]])
    pick = PlatePick(pts, seed=7, source="d450mm_001")
    back = PlatePick.from_dict(pick.to_dict())
    assert np.array_equal(back.points_camera_mm, pts) and (back.seed, back.source) == (7, "d450mm_001")
    assert float(pick.normal_camera @ pts.mean(axis=0)) < 0  # points towards the camera at the origin
    with pytest.raises(PlatePickError, match="collinear"):
        PlatePick(np.array([[0.0, 0, 450], [1.0, 0, 450], [2.0, 0, 450]]))
    with pytest.raises(PlatePickError, match=r"shape \(3, 3\)"):
        PlatePick(np.zeros((2, 3)))
    with pytest.raises(PlatePickError, match="points_camera_mm"):
        PlatePick.from_dict({"seed": 1})


def test_assess_refuses_a_plate_pick_that_is_not_one():
    from metrology import assess
    from metrology.pipeline import AssessmentError

    truth, _, clouds = _pick_truth_and_clouds(n_acq=1)
    with pytest.raises(AssessmentError, match="plate_pick"):
        assess(clouds[0], truth, "three_point", plate_pick=[[0, 0, 0]] * 3)


def test_the_pick_file_round_trips_and_refuses_ambiguity():
    import json

    from metrology import PlatePick
    from metrology.pick import PlatePickError, picks_from_json, picks_to_json

    a = PlatePick(np.array([[0.0, 0, 450], [150.0, 0, 452], [0.0, 150, 449]]), 3, "d450mm_001")
    b = PlatePick(a.points_camera_mm + 1.0, 3, "d750mm_001")
    back = picks_from_json(picks_to_json({"acq|": a}))
    assert np.array_equal(back.points_camera_mm, a.points_camera_mm) and back.source == "d450mm_001"
    assert picks_from_json(json.dumps(a.to_dict())).seed == 3  # a bare pick object is accepted too
    with pytest.raises(PlatePickError, match="exactly one pick, got 2"):
        picks_from_json(picks_to_json({"r1": a, "r2": b}), where="p.json")
    with pytest.raises(PlatePickError, match="p.json: not JSON"):
        picks_from_json("{", where="p.json")
