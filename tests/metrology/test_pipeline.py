"""End-to-end assess(): synthetic board clouds seen by a known camera pose."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from metrology.align import apply_transform, rigid_transform, rot_x, rot_y, rot_z
from metrology.faces import sample_board_surface
from metrology.pipeline import ASSESS_METHODS, AssessmentError, assess
from metrology.stats import FACE_COLUMNS, aggregate
from targets import BoardSpec, board_truth

TRUTH = board_truth()
_H = np.random.default_rng(11).integers(3, 21, size=(7, 7)).astype(float)
ASYM = board_truth(BoardSpec(heights_mm=tuple(map(tuple, _H))))


def camera_from_board(in_plane_rad=0.3, tilt=(0.15, -0.1), distance_mm=450.0):
    r = rot_x(np.pi + tilt[0]) @ rot_y(tilt[1]) @ rot_z(in_plane_rad)
    return rigid_transform(r, np.array([0, 0, distance_mm]) - r @ np.array([105.0, 105.0, 3.0]))


def capture(truth, n=150_000, rng=0, region=None, **pose):
    cfb = camera_from_board(**pose)
    return apply_transform(cfb, sample_board_surface(truth, n, rng=rng, region=region)), cfb


@pytest.fixture(scope="module")
def default_capture():
    return capture(TRUTH, rng=1)


@pytest.mark.parametrize("method", ASSESS_METHODS)
def test_noise_free_board_every_method_within_a_micrometre(default_capture, method):
    cloud, _ = default_capture
    a = assess(cloud, TRUTH, method)
    f = a.faces
    assert list(f.columns) == FACE_COLUMNS and len(f) == 49
    assert (f.status == "ok").all()
    assert np.abs(f.error_mm).max() <= 1e-3  # issue 5: noise-free synthetic cloud, ≤ 1e-3 mm per face
    assert np.abs(f.relative_error_mm).max() <= 1e-3
    assert f.flatness_mm.max() <= 1e-6  # exact planes: flatness at rounding level
    assert a.n_points == len(cloud) and a.n_unassigned > 0  # the edge bands are counted
    assert a.n_unassigned + a.n_plate + f.n.sum() == len(cloud)
    assert all(v == "" for v in a.possible_methods.values())


def test_cad_method_recovers_the_known_pose_of_an_asymmetric_board():
    cloud, cfb = capture(ASYM, rng=2, in_plane_rad=1.2)
    a = assess(cloud, ASYM, "cad")
    err = a.board_from_camera @ cfb
    assert np.hypot(err[0, 2], err[1, 2]) < 1e-9 and abs(err[2, 3]) < 1e-9  # tilt and height exact
    assert np.abs(err[:2, 3]).max() < 0.02  # x, y from the face edges: ~10 µm with 3000 pts/face
    assert np.abs(a.faces.error_mm).max() <= 1e-3
    assert a.registration is not None and 0 < a.registration.fitness <= 1


@pytest.mark.parametrize("quarter", [1, 2])
def test_board_rotated_by_90_or_upside_down(quarter):
    # 90°: a different view of the asymmetric board; 180°: the board seen upside down
    cloud, cfb = capture(ASYM, n=80_000, rng=3, in_plane_rad=quarter * np.pi / 2 + 0.05)
    a = assess(cloud, ASYM, "tls")
    err = a.board_from_camera @ cfb
    assert np.abs(err[:3, :3] - np.eye(3)).max() < 1e-3  # the right one of the 4 × 2 hypotheses
    assert np.abs(a.faces.error_mm).max() <= 1e-3


def test_elementary_and_direct_rotations_give_the_same_pose(default_capture):
    cloud, _ = default_capture
    a = assess(cloud, TRUTH, "tls")
    b = assess(cloud, TRUTH, "tls", rotation="elementary")
    # two rotation constructions of the same normal, then the same fits: agreement to rounding
    assert np.abs(a.board_from_camera - b.board_from_camera).max() < 1e-9
    assert b.diagnostics["rotation"] == "elementary" and np.isfinite(b.diagnostics["alpha_rad"])


def test_partial_view_reports_possible_methods():
    # left part of the board: columns 0-3 fully in view
    cloud, _ = capture(TRUTH, n=80_000, rng=4, region=(0.0, 120.0, 0.0, 210.0))
    a = assess(cloud, TRUTH, "height_lsq")
    f = a.faces
    in_view = f.face.str.match(r"r\dc[0-3]$")
    assert (f.status[in_view] == "ok").all() and (f.status[~in_view] == "empty").all()
    assert np.abs(f.error_mm[in_view]).max() <= 1e-3
    assert f.loc[~in_view, "mean_mm"].isna().all()  # NaN only where status says empty
    assert all(v == "" for v in a.possible_methods.values())


def test_small_view_without_equal_height_faces_refuses_the_thesis_methods():
    # 2 × 2 faces r0c0, r0c1, r1c0, r1c1: heights 3, 5, 6, 8 — no two alike
    cloud, _ = capture(TRUTH, n=20_000, rng=5, region=(0.0, 62.0, 0.0, 62.0))
    a = assess(cloud, TRUTH, "cad")
    assert a.possible_methods["cad"] == "" and a.possible_methods["tls"] == ""
    assert "equal height" in a.possible_methods["height_lsq"]
    assert "equal height" in a.possible_methods["three_face_means"]
    assert np.abs(a.faces.error_mm[a.faces.status == "ok"]).max() <= 1e-3
    with pytest.raises(AssessmentError, match="possible methods: .*cad"):
        assess(cloud, TRUTH, "height_lsq")


def test_empty_and_one_point_faces_are_flagged(default_capture):
    cloud, cfb = default_capture
    board = apply_transform(np.linalg.inv(cfb), cloud)
    f = TRUTH.faces.set_index("face")

    def inside(face):
        r = f.loc[face]
        return (
            (board[:, 0] > r.x_min_mm)
            & (board[:, 0] < r.x_max_mm)
            & (board[:, 1] > r.y_min_mm)
            & (board[:, 1] < r.y_max_mm)
        )

    keep = ~inside("r2c2")
    one = np.flatnonzero(
        inside("r4c5")
        & (np.abs(board[:, 0] - f.loc["r4c5"].centroid_x_mm) < 5)
        & (np.abs(board[:, 1] - f.loc["r4c5"].centroid_y_mm) < 5)
    )
    keep &= ~inside("r4c5")
    keep[one[0]] = True
    a = assess(cloud[keep], TRUTH, "tls")
    out = a.faces.set_index("face")
    assert out.loc["r2c2", "status"] == "empty" and out.loc["r2c2", "n"] == 0
    assert out.loc["r4c5", "status"] == "too_few" and out.loc["r4c5", "n"] == 1
    assert abs(out.loc["r4c5", "error_mm"]) <= 1e-3 and np.isnan(out.loc["r4c5", "std_mm"])
    assert (out.drop(["r2c2", "r4c5"]).status == "ok").all()


def test_float32_input_and_nan_rows(default_capture):
    cloud, _ = default_capture
    c32 = cloud.astype(np.float32)
    c32[::1000] = np.nan
    a = assess(c32, TRUTH, "tls")
    assert a.diagnostics["n_nonfinite_dropped"] == len(cloud[::1000])
    # float32 rounding at ~500 mm is 3e-5 mm per coordinate; face means average it down
    assert np.abs(a.faces.error_mm).max() <= 1e-4


def test_noisy_capture_statistics_are_consistent():
    cloud, _ = capture(TRUTH, n=150_000, rng=6)
    rng = np.random.default_rng(7)
    sigma = 0.3
    noisy = cloud + rng.normal(0, sigma, cloud.shape)
    a = assess(noisy, TRUTH, "tls")
    f = a.faces
    n = f.n.to_numpy()
    # the mean of n points has σ/√n; 5 σ keeps the test honest without flakiness
    assert (np.abs(f.error_mm) <= 5 * sigma / np.sqrt(n) + 0.02).all()
    assert np.allclose(f.std_mm, sigma, rtol=0.15)  # the std estimates the noise (gate at 10 σ)
    assert (f.flatness_minzone_mm <= f.flatness_mm + 1e-12).all()


def test_single_acquisition_and_aggregate(default_capture):
    cloud, _ = default_capture
    rows = [
        assess(cloud + [0, 0, dz], TRUTH, "tls").faces.assign(acquisition=k, method="tls") for k, dz in enumerate([0.0])
    ]
    agg = aggregate(pd.concat(rows))
    assert (agg.n_acquisitions == 1).all() and agg.repeatability_mm.isna().all()
    assert np.abs(agg.error_mm).max() <= 1e-3


def test_other_board_spec():
    spec = BoardSpec(
        plate_size_x_mm=150,
        plate_size_y_mm=120,
        block_size_mm=20,
        gap_mm=2,
        row_profile_mm=(2, 4, 6, 8, 10, 4),
        column_profile_mm=(0, 1, 3, 1),
    )
    truth = board_truth(spec)
    cloud, _ = capture(truth, n=60_000, rng=8, in_plane_rad=0.8)
    a = assess(cloud, truth, "tls")
    assert len(a.faces) == 24 and np.abs(a.faces.error_mm).max() <= 1e-3


def test_bad_inputs():
    with pytest.raises(AssessmentError, match="method"):
        assess(np.zeros((20, 3)), TRUTH, "magic")
    with pytest.raises(AssessmentError, match=r"shape \(N, 3\)"):
        assess(np.zeros((20, 2)), TRUTH)
    with pytest.raises(AssessmentError, match="at least 10 finite"):
        assess(np.full((20, 3), np.nan), TRUTH)


@pytest.mark.slow
def test_ten_million_points_memory_light():
    # built in float32 chunks (120 MB); the pipeline never makes a full float64 copy of it
    n = 10_000_000
    cfb = camera_from_board()
    cloud = np.empty((n, 3), dtype=np.float32)
    for a in range(0, n, 2_000_000):
        cloud[a : a + 2_000_000] = apply_transform(cfb, sample_board_surface(TRUTH, 2_000_000, rng=a))
    res = assess(cloud, TRUTH, "tls", minimum_zone=False)
    assert res.n_points == n and (res.faces.status == "ok").all()
    assert res.faces.n.sum() > 0.6 * n
    assert np.abs(res.faces.error_mm).max() <= 1e-4  # float32 input rounding, averaged


def _ray_noise(cloud, sigma, rng):
    """Noise along the viewing rays (what a depth camera has), not isotropic."""
    d = cloud / np.linalg.norm(cloud, axis=1)[:, None]
    return cloud + d * np.random.default_rng(rng).normal(0.0, sigma, (len(cloud), 1))


def test_along_ray_noise_tls_normal_and_heights_unbiased():
    cloud, cfb = capture(TRUTH, n=200_000, rng=12, tilt=(0.25, -0.2))
    noisy = _ray_noise(cloud, 1.0, 13)
    a = assess(noisy, TRUTH, "tls")
    err = a.board_from_camera @ cfb
    tilt = float(np.hypot(err[0, 2], err[1, 2]))
    # one plane per height level: lever arm ~ the board, bias ≈ σ² sinθ / var ~ 1e-4 rad;
    # face-by-face centring would give ~1e-3 rad here
    assert tilt < 3e-4
    f = a.faces
    assert (np.abs(f.error_mm) <= 5 * 1.0 / np.sqrt(f.n) + 0.03).all()  # 5σ of the mean + tilt × lever


def test_tls_beats_the_thesis_three_point_method_under_noise():
    cloud, cfb = capture(TRUTH, n=150_000, rng=14)
    noisy = _ray_noise(cloud, 1.0, 15)
    tilt = {}
    for m in ("tls", "three_face_means", "three_point"):
        err = assess(noisy, TRUTH, m, minimum_zone=False).board_from_camera @ cfb
        tilt[m] = float(np.hypot(err[0, 2], err[1, 2]))
    assert tilt["tls"] < tilt["three_face_means"]  # all points vs three face means
    # three single points with 1 mm noise ~140 mm apart: tilt ~ sqrt(2) σ / 140 ≈ 1e-2 rad, far
    # above the face-mean variant (σ / sqrt(n_face) / lever ≈ 1e-4 rad)
    assert tilt["three_point"] > 3 * tilt["three_face_means"]


def test_three_point_tilt_scatter_matches_three_single_noisy_points():
    # independent re-derivation: for three points with vertical noise σ at the corners of a
    # right triangle of legs L, the plane slope has std σ·sqrt(2)/L per axis → tilt magnitude
    # mean ≈ σ·sqrt(2)/L·sqrt(π/2) (Rayleigh). Measured across seeds of the noise.
    cloud, cfb = capture(TRUTH, n=150_000, rng=20, tilt=(0.0, 0.0), in_plane_rad=0.0)
    tilts, legs = [], []
    for k in range(12):
        noisy = _ray_noise(cloud, 1.0, 100 + k)
        a = assess(noisy, TRUTH, "three_point", minimum_zone=False)
        err = a.board_from_camera @ cfb
        tilts.append(float(np.hypot(err[0, 2], err[1, 2])))
        pts = np.asarray(a.diagnostics["plane_points_board_mm"])
        legs.append(np.sort(np.linalg.norm(pts[:, None, :2] - pts[None, :, :2], axis=2).ravel())[-4])
    expect = 1.0 * np.sqrt(2) / float(np.mean(legs)) * np.sqrt(np.pi / 2)
    assert 0.5 * expect < np.mean(tilts) < 1.6 * expect  # 12 samples of a Rayleigh: ±40 % at ~2σ


def test_gate_follows_a_biased_face_instead_of_truncating_it():
    cloud, cfb = capture(TRUTH, n=150_000, rng=16)
    board = apply_transform(np.linalg.inv(cfb), cloud)
    r = TRUTH.faces.set_index("face").loc["r3c3"]
    on = (
        (board[:, 0] > r.x_min_mm)
        & (board[:, 0] < r.x_max_mm)
        & (board[:, 1] > r.y_min_mm)
        & (board[:, 1] < r.y_max_mm)
    )
    board[on, 2] += 2.5  # a camera bias on one face, close to the 3 mm default gate
    board[:, 2] += np.random.default_rng(17).normal(0, 0.9, len(board))
    a = assess(apply_transform(cfb, board), TRUTH, "cad", minimum_zone=False)
    out = a.faces.set_index("face")
    # a gate centred on the CAD top would cut the upper tail and pull the mean towards 0
    assert out.loc["r3c3", "error_mm"] == pytest.approx(2.5, abs=0.1)
    # std of ~2200 N(0, 0.9) heights: relative SE ~1.5 %, so 5 % is ~3 SE
    assert out.loc["r3c3", "std_mm"] == pytest.approx(0.9, rel=0.05)


def test_a_cloud_that_is_not_the_board_is_flagged_not_silently_measured():
    from metrology.pipeline import PoseWarning

    blob = np.random.default_rng(18).uniform(-100, 100, (30_000, 3)) + [0, 0, 450]
    # a cube of random points has no board pose: either no face can set the datum (refused) or a
    # few stray faces catch points (measured, but flagged) — never measured silently
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            a = assess(blob, TRUTH, "tls", minimum_zone=False)
    except AssessmentError as exc:
        assert "no face has enough points" in str(exc)
    else:
        assert "pose_warning" in a.diagnostics and any(issubclass(w.category, PoseWarning) for w in caught)
    # a board capture drowned in background: measured, but flagged
    cloud, _ = capture(TRUTH, n=20_000, rng=19)
    bg = np.random.default_rng(20).uniform(-400, 400, (200_000, 3)) + [0, 0, 900]
    with pytest.warns(PoseWarning, match="fall on a CAD face"):
        a = assess(np.vstack([cloud, bg]), TRUTH, "cad", minimum_zone=False)
    assert "pose_warning" in a.diagnostics


def test_thesis_radius_selection_through_assess(default_capture):
    cloud, _ = default_capture
    a = assess(cloud, TRUTH, "height_lsq", selection="radius", radius_mm=12.0, minimum_zone=False)
    assert a.diagnostics["selection"] == "radius" and (a.faces.status == "ok").all()
    assert np.abs(a.faces.error_mm).max() <= 1e-3  # a 12 mm sphere stays on the 28 mm face: exact


def test_the_largest_face_triangle_is_the_one_a_search_of_every_triple_finds():
    import itertools

    from metrology.pipeline import _best_triangle

    def every_triple(xy, faces):  # the search written out: each triangle's area by its cross product
        if faces.size > 14:
            d = np.linalg.norm(xy[faces] - xy[faces].mean(axis=0), axis=1)
            faces = faces[np.argsort(-d)[:14]]
        best, area = None, 0.0
        for tri in itertools.combinations(faces.tolist(), 3):
            a, b, c = (np.append(xy[t], 0.0) for t in tri)
            s = 0.5 * float(np.linalg.norm(np.cross(b - a, c - a)))
            if s > area:
                best, area = tri, s
        return best, area

    rng = np.random.default_rng(7)
    grid = np.stack(np.meshgrid(np.arange(7) * 40.0, np.arange(7) * 40.0), axis=-1).reshape(-1, 2)
    cases = [(grid, rng.choice(49, size=k, replace=False)) for k in (3, 4, 7, 14, 15, 30) for _ in range(5)]
    # collinear on a row, on a diagonal, too few
    cases += [(grid, np.array([0, 1, 2, 3])), (grid, np.array([0, 8, 16])), (grid, np.array([5, 9]))]
    cases += [(rng.normal(size=(40, 2)) * 100, np.arange(40))]
    for xy, faces in cases:
        assert _best_triangle(xy, faces) == every_triple(xy, faces)  # same faces, same area to the bit
