"""The pose from subsamples (coarse search on a stratified subsample, refinement on the fit
subsample) against the pose from every point: same pose and same per-face results within the
statistical spread of the subsample."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from metrology.align import AlignmentError, apply_transform, rigid_transform, rot_x, rot_y, rot_z, stratified_subsample
from metrology.faces import sample_board_surface
from metrology.pipeline import assess
from targets import board_truth

TRUTH = board_truth()
SIGMA_MM = 0.3
N = 300_000


@pytest.fixture(scope="module")
def cloud():
    r = rot_x(np.pi + 0.15) @ rot_y(-0.1) @ rot_z(0.3)
    cam = rigid_transform(r, np.array([0, 0, 450.0]) - r @ np.array([105.0, 105.0, 3.0]))
    pts = apply_transform(cam, sample_board_surface(TRUTH, N, rng=3))
    return pts + np.random.default_rng(4).normal(0.0, SIGMA_MM, pts.shape)


@pytest.mark.parametrize("method", ["tls", "cad"])
def test_subsampled_pose_equals_the_full_cloud_pose(cloud, method):
    sub = assess(cloud, TRUTH, method, minimum_zone=False)  # defaults: 20 000 / 40 000 points
    # the same segmentation parameters (they are estimated from the fit subsample too): only
    # the pose differs
    seg = {"margin_mm": sub.diagnostics["margin_mm"], "height_gate_mm": sub.diagnostics["height_gate_mm"]}
    full = assess(cloud, TRUTH, method, minimum_zone=False, max_fit_points=N, pose_points=N, **seg)
    rv = Rotation.from_matrix(sub.board_from_camera[:3, :3] @ full.board_from_camera[:3, :3].T).as_rotvec() * 1e6
    # tilt (about the board's x and y): measured over 5 seeds on this cloud, the tilt of one run
    # scatters by σ ≤ 37 µrad (tls, 40 000 points) and ≤ 60 µrad (cad, whose ICP takes a
    # 20 000-point subsample in both runs, so their difference has σ ≈ 85 µrad); 250 µrad is
    # ≥ 3 σ of the difference, while a wrong basin would be ≥ 10⁴ µrad
    assert np.abs(rv[:2]).max() < 250.0
    # in-plane angle (about the board's z): from the mid-ranges of ~800 noisy points per face,
    # whose extremes carry ~0.4 σ of noise, i.e. ~0.1 mm per centre / (85 mm · √49 faces)
    # ≈ 170 µrad at 40 000 points (the full cloud trims 0.1 % and is ~10 × better); 1 mrad ≈ 5 σ
    assert abs(rv[2]) < 1000.0
    corners = np.array([[0, 0, 3, 1], [210, 0, 3, 1], [0, 210, 3, 1], [210, 210, 3, 1.0]])
    moved = (sub.board_from_camera @ np.linalg.inv(full.board_from_camera) @ corners.T).T[:, :3] - corners[:, :3]
    # the plate corners move by those angles over ≤ 150 mm from where the poses agree
    assert np.abs(moved[:, 2]).max() < 0.06  # height: √2 · 250 µrad · 150 mm = 53 µm
    assert np.abs(moved[:, :2]).max() < 0.15  # in the plane: 1 mrad · 150 mm
    a, b = sub.faces, full.faces
    assert (a["status"] == b["status"]).all()
    ok = a["status"] == "ok"
    # a face mean moves with the tilt over its distance from the datum (≤ 150 mm): ≤ 53 µm
    assert np.abs(a.loc[ok, "mean_mm"] - b.loc[ok, "mean_mm"]).max() < 0.06
    # a tilt of ≤ 350 µrad over a 28 mm face spreads its heights by ≤ 10 µm, which changes a
    # σ of 300 µm by ≤ 10² / (2 · 300) ≈ 0.2 µm: 1 µm
    assert np.abs(a.loc[ok, "std_mm"] - b.loc[ok, "std_mm"]).max() < 0.001
    # the labels differ only where an edge moves: δ ≤ 0.15 mm along a 4 × 28 mm perimeter of a
    # 28 × 28 mm face changes ≤ δ · 112 / 784 ≈ 2 % of its points
    assert (np.abs(a.loc[ok, "n"] - b.loc[ok, "n"]) <= 0.02 * b.loc[ok, "n"]).all()


def test_stratified_subsample_evens_out_density_and_keeps_the_size():
    gen = np.random.default_rng(5)
    left = np.column_stack([gen.uniform(-100, 0, 75_000), gen.uniform(-50, 50, 75_000), np.zeros(75_000)])
    right = np.column_stack([gen.uniform(0, 100, 25_000), gen.uniform(-50, 50, 25_000), np.zeros(25_000)])
    pts = np.vstack([left, right])  # the left half 3 × as dense
    idx = stratified_subsample(pts, 8_000, rng=0)
    assert np.all(np.diff(idx) > 0)  # sorted, no repeats
    # water-filling gives every cell the same quota: its size is the target up to the random
    # keep of each point (binomial, ~√8000 ≈ 90) and cells smaller than the quota
    assert 7_500 <= idx.size <= 8_300
    share = float(np.mean(pts[idx, 0] < 0))
    # equal areas, equal quotas: half of the pick on each side (a random pick would give 75 %)
    assert 0.45 < share < 0.55
    assert np.array_equal(stratified_subsample(pts, 8_000, rng=0), idx)  # reproducible from the seed
    assert np.array_equal(stratified_subsample(pts[:100], 8_000), np.arange(100))  # small cloud: all rows
    with pytest.raises(AlignmentError, match="max_points"):
        stratified_subsample(pts, 0)
