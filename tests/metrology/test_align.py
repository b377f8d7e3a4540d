"""Rotations into the board frame and automatic registration to the CAD truth."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from metrology.align import (
    AlignmentError,
    apply_transform,
    coarse_pose,
    elementary_rotation,
    invert_transform,
    refine_in_plane,
    register_to_cad,
    rigid_transform,
    rot_x,
    rot_y,
    rot_z,
    rotation_to_z,
)
from metrology.faces import sample_board_surface
from targets import BoardSpec, board_truth

# an asymmetric board: no rotation or mirror maps its height map onto itself, so the pose is unique
_H = np.random.default_rng(11).integers(3, 21, size=(7, 7)).astype(float)
ASYM = board_truth(BoardSpec(heights_mm=tuple(map(tuple, _H))))
DEFAULT = board_truth()


def camera_from_board(in_plane_rad=0.3, tilt=(0.15, -0.1), distance_mm=450.0):
    """A camera above the board looking down at it (board normal towards the camera)."""
    r = rot_x(np.pi + tilt[0]) @ rot_y(tilt[1]) @ rot_z(in_plane_rad)
    centre = np.array([105.0, 105.0, 3.0])
    return rigid_transform(r, np.array([0, 0, distance_mm]) - r @ centre)


def _angle(r):
    return float(np.linalg.norm(Rotation.from_matrix(r).as_rotvec()))


@pytest.mark.parametrize("normal", [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0.3, -0.2, 0.9], [1e-9, 0, -1]])
def test_rotation_to_z_is_proper_and_maps_normal(normal):
    r = rotation_to_z(normal)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    # a rotation built from the normal: exact up to float64 rounding
    assert np.allclose(r @ n, [0, 0, 1], atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)  # proper rotation, no reflection
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)


def test_elementary_sequence_eq_3_12():
    n = np.array([0.2, -0.35, 0.9])
    n /= np.linalg.norm(n)
    r, alpha, beta = elementary_rotation(n, gamma_rad=0.4)
    assert abs((rot_x(alpha) @ n)[1]) < 1e-15  # Rot(x, α) levels the slope in yz
    assert abs((rot_y(beta) @ rot_x(alpha) @ n)[0]) < 1e-15  # Rot(y, β) levels the slope in xz
    # three elementary rotations of a unit vector: a few ulps
    assert np.allclose(r @ n, [0, 0, 1], atol=1e-15)
    assert np.allclose(r, rot_z(0.4) @ rot_y(beta) @ rot_x(alpha))
    # elementary and direct differ only by a rotation about z
    d = r @ rotation_to_z(n).T
    assert np.allclose(d[2], [0, 0, 1], atol=1e-12) and np.allclose(d[:, 2], [0, 0, 1], atol=1e-12)


def test_transform_helpers_round_trip():
    t = camera_from_board()
    p = np.random.default_rng(0).normal(size=(50, 3))
    # forward and inverse rigid transform of unit-scale points: rounding only
    assert np.allclose(apply_transform(invert_transform(t), apply_transform(t, p)), p, atol=1e-12)


@pytest.mark.parametrize("quarter", [0, 1, 2, 3])
@pytest.mark.parametrize("extra_deg", [0.0, 17.0])
def test_coarse_and_refine_recover_pose_of_asymmetric_board(quarter, extra_deg):
    # 90° steps = the board seen rotated by 90°, 180° ("upside down"), 270°
    cfb = camera_from_board(in_plane_rad=quarter * np.pi / 2 + np.deg2rad(extra_deg))
    cloud = apply_transform(cfb, sample_board_surface(ASYM, 60_000, rng=quarter))
    t0, info = coarse_pose(cloud, ASYM)
    err0 = t0 @ cfb
    assert _angle(err0[:3, :3]) < np.deg2rad(1.0)  # coarse: raster-level pose
    assert np.abs(err0[:3, 3]).max() < 3.0  # within about a raster cell (2 mm)
    t1, _ = refine_in_plane(cloud, ASYM, t0)
    err1 = t1 @ cfb
    assert np.abs(err1[:2, 3]).max() < 0.05  # face mid-ranges of 1200 points/face: tens of µm
    # face centres good to < 0.05 mm (above) over a ~180 mm baseline: <= ~3e-4 rad
    assert abs(np.arctan2(err1[1, 0], err1[0, 0])) < 3e-4


def test_board_seen_with_normal_away_from_camera_is_flipped_back():
    # the origin on the far side of the board: the "towards the camera" guess is wrong; the
    # height-map match over both normal signs still finds the pose
    cfb = rigid_transform(rot_z(0.4) @ rot_x(0.1), [-50, 30, 400])  # board normal points away from 0
    cloud = apply_transform(cfb, sample_board_surface(ASYM, 60_000, rng=5))
    t0, info = coarse_pose(cloud, ASYM)
    assert info["flipped"]
    assert _angle((t0 @ cfb)[:3, :3]) < np.deg2rad(1.0)


def test_symmetric_default_board_is_recovered_up_to_its_half_turn():
    cfb = camera_from_board(in_plane_rad=2.0)
    cloud = apply_transform(cfb, sample_board_surface(DEFAULT, 60_000, rng=2))
    t, _ = refine_in_plane(cloud, DEFAULT, coarse_pose(cloud, DEFAULT)[0])
    err = t @ cfb
    half_turn = rigid_transform(rot_z(np.pi), [210.0, 210.0, 0.0])  # thesis board: 180° symmetric
    # x, y and the rotation are refined from the face centres; z only comes from the coarse raster
    close = min(np.abs(err - np.eye(4))[:2].max(), np.abs(err - half_turn)[:2].max())
    assert close < 0.05
    assert abs(err[2, 3]) < 0.5 and np.arccos(min(err[2, 2], 1.0)) < 1e-3


def test_register_to_cad_recovers_known_pose():
    cfb = camera_from_board(in_plane_rad=0.9, tilt=(0.2, 0.12))
    cloud = apply_transform(cfb, sample_board_surface(ASYM, 200_000, rng=4))
    reg = register_to_cad(cloud, ASYM)
    err = reg.board_from_camera @ cfb
    tilt = float(np.hypot(err[0, 2], err[1, 2]))  # sine of the tilt (arccos loses digits near 0)
    assert tilt < 1e-9  # face-plane polish on exact data: rounding level
    assert abs(err[2, 3]) < 1e-9
    assert np.abs(err[:2, 3]).max() < 0.02 and _angle(err[:3, :3]) < 2e-4  # in-plane from face edges
    assert 0.9 <= reg.fitness <= 1.0 and reg.rmse_mm < 1.0  # ICP's own figures (NN distance to samples)
    assert reg.polish_rms_mm < 1e-9


def test_alignment_errors():
    with pytest.raises(AlignmentError, match="at least 10"):
        register_to_cad(np.zeros((3, 3)), DEFAULT)
    with pytest.raises(AlignmentError, match="zero vector"):
        rotation_to_z([0, 0, 0])
    line = np.column_stack([np.arange(100.0), np.zeros(100), np.zeros(100)])
    with pytest.raises(AlignmentError, match="collinear"):
        coarse_pose(line, DEFAULT)


@pytest.mark.parametrize("call", ["estimate_board_normal", "coarse_pose", "refine_in_plane", "register_to_cad"])
@pytest.mark.parametrize(
    ("points", "match"), [(np.ones((100, 2)), r"shape \(N, 3\)"), (np.full((100, 3), np.nan), "NaN or inf")]
)
def test_bad_point_arrays_are_alignment_errors_naming_the_problem(call, points, match):
    import metrology.align as align

    args = {
        "estimate_board_normal": (points,),
        "coarse_pose": (points, DEFAULT),
        "refine_in_plane": (points, DEFAULT, np.eye(4)),
        "register_to_cad": (points, DEFAULT),
    }[call]
    with pytest.raises(AlignmentError, match=match):
        getattr(align, call)(*args)


def test_board_symmetries_are_the_turns_that_map_the_heights_onto_themselves():
    from metrology.align import board_symmetries
    from metrology.faces import face_grid

    sym = board_symmetries(face_grid(DEFAULT))
    assert [dk for _, dk in sym] == [2]  # the thesis board: rows and columns differ, so only the half turn
    s = sym[0][0]
    g = face_grid(DEFAULT)
    c = np.column_stack([g.centres_xy(), np.zeros(g.n_faces), np.ones(g.n_faces)])
    moved = (s @ c.T).T[:, :2]
    # every face centre lands on a face centre of the same height (the twin labelling)
    d = np.linalg.norm(moved[:, None, :] - g.centres_xy()[None, :, :], axis=2)
    j = d.argmin(axis=1)
    assert d.min(axis=1).max() < 1e-9 and np.allclose(g.face_z_mm.ravel()[j], g.face_z_mm.ravel())
    assert board_symmetries(face_grid(ASYM)) == []
    four = board_truth(
        BoardSpec(heights_mm=tuple(tuple(float(min(i, 6 - i, j, 6 - j)) + 3 for j in range(7)) for i in range(7)))
    )
    assert sorted(dk for _, dk in board_symmetries(face_grid(four))) == [1, 2, 3]


@pytest.mark.parametrize("in_plane_deg", [-8.0, 8.0, 172.0, 188.0])
def test_a_symmetric_board_gets_the_labelling_whose_x_axis_is_the_cameras(in_plane_deg):
    # the documented convention for the half-turn-symmetric board, whichever of the two twins the
    # raster search scores better: the chosen pose's board x axis points along the camera's x
    cfb = camera_from_board(in_plane_rad=np.deg2rad(in_plane_deg), tilt=(0.03, -0.02))
    gen = np.random.default_rng(int(in_plane_deg) % 97)
    cloud = apply_transform(cfb, sample_board_surface(DEFAULT, 60_000, rng=gen))
    cloud = cloud + gen.normal(0.0, 0.9, cloud.shape) * np.array([0.1, 0.1, 1.0])  # noise mostly along the rays
    t, info = coarse_pose(cloud, DEFAULT)
    assert t[0, 0] > 0.9  # cos(8°) = 0.99; the twin would give -0.99
    assert info["n_equivalent_hypotheses"] >= 2  # the twin is always among the equivalent ones


def test_the_twin_of_a_demo_acquisition_that_was_read_half_turned_is_back_to_the_convention():
    """Regression: acquisition 15 of 30 at 450 mm of the full demo (camera files path), as the
    pose saw it (its 20 000-point stratified subsample and the generator's state at that point):
    the half-turned twin was the only hypothesis within 5 % and won, so every face was read as
    its opposite (r0c0 as r6c6; algorithm 1's range over the run 2.0 mm instead of 0.4)."""
    import json
    from pathlib import Path

    data = np.load(Path(__file__).parent / "data" / "coarse_pose_half_turn.npz")
    gen = np.random.default_rng()
    gen.bit_generator.state = json.loads(str(data["rng_state"]))
    t, info = coarse_pose(data["points_camera_mm"], DEFAULT, rng=gen)
    assert t[0, 0] > 0.99 and info["quarter_turns"] == 0  # the camera looks along the board's x (±2°)


@pytest.mark.parametrize("spacing_mm", [2.0, 0.7])
def test_cad_samples_lie_on_their_triangles_at_the_asked_spacing(spacing_mm):
    # an independent check of the batched lattice: every sample is a convex combination of one
    # kept triangle's corners (barycentric solve), carries that triangle's unit normal, and each
    # triangle gets exactly the (m+1)(m+2)/2 points of its m = ceil(sqrt(2 area) / spacing)
    from metrology.align import _cad_samples

    truth = board_truth(BoardSpec())
    pts, nrms = _cad_samples(truth, spacing_mm)
    v, tri = np.asarray(truth.vertices_mm, float), np.asarray(truth.triangles)
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    cross = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    keep = cross[:, 2] / (2 * area) > -0.5
    m = np.maximum(1, np.ceil(np.sqrt(2 * area[keep]) / spacing_mm)).astype(int)
    assert pts.shape == nrms.shape == (int(((m + 1) * (m + 2) // 2).sum()), 3)
    np.testing.assert_allclose(np.linalg.norm(nrms, axis=1), 1.0, atol=1e-12)  # float64 normalisation
    start = 0
    for k, mk in zip(np.flatnonzero(keep), m):
        n_k = (mk + 1) * (mk + 2) // 2
        p = pts[start : start + n_k]
        basis = np.column_stack([b[k] - a[k], c[k] - a[k]])
        uw, *_ = np.linalg.lstsq(basis, (p - a[k]).T, rcond=None)
        # on the triangle's plane and inside it; 1e-9 mm: float64 round-off on ~300 mm coordinates
        np.testing.assert_allclose(basis @ uw, (p - a[k]).T, atol=1e-9)
        assert uw.min() > -1e-9 and uw.sum(axis=0).max() < 1 + 1e-9
        np.testing.assert_allclose(nrms[start : start + n_k], np.broadcast_to(cross[k] / (2 * area[k]), p.shape))
        start += n_k
