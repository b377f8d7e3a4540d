"""The coarse board normal on sparse subsamples of a plenoptic cloud (noise along the rays, steps
of 2 and 3 mm under a noise of ~0.9 mm): it must not lean towards the staircase.

Regression: on 20 000-point stratified subsamples (the pose's default) of a thesis-scene capture at
450 mm, cells straddling a step chained a row of faces into one tilted region; one seed in twelve
gave a normal 3.9° off and, after it, a pose shifted by one block (every method then measured the
wrong faces)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from metrology.align import estimate_board_normal, stratified_subsample
from metrology.pipeline import assess


@pytest.fixture(scope="module")
def scene():
    from plenoptic import THESIS_SCENE
    from reports.workflows.validity_runs import _capture

    truth, acqs = _capture(dict(THESIS_SCENE), 450.0, 1, 5, 2021, None)
    pose = np.asarray(acqs[0].board_from_camera, dtype=np.float64)
    normal = np.linalg.inv(pose)[:3, 2]  # the board's z axis in the camera frame
    return truth, acqs[0].points_mm, normal / np.linalg.norm(normal)


def _angle_deg(a, b) -> float:
    return float(np.degrees(np.arccos(min(1.0, abs(float(a @ b))))))


def test_the_normal_of_sparse_subsamples_stays_within_a_degree(scene):
    _, p, true = scene
    errs = []
    for seed in range(12):
        gen = np.random.default_rng(seed)
        errs.append(_angle_deg(estimate_board_normal(p[stratified_subsample(p, 20_000, gen)], rng=gen), true))
    # measured 0.12-0.60° after the fix (the calibrated model's residual distortion included), 0.33-3.88°
    # before (1.27 and 1.70 on two more seeds); 1° keeps the coarse raster match (3 mm cells over a 210 mm board) in its basin
    assert max(errs) < 1.0, np.round(errs, 2)


def test_the_pose_on_that_subsample_lands_on_the_right_blocks(scene):
    truth, p, true = scene
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = assess(p, truth, method="height_lsq", minimum_zone=False, rng=0)  # the seed that failed
    f = a.faces
    assert (f["status"] == "ok").all()
    # a one-block shift tilts the fit by ~4° and puts 1.5 mm on the mean error; ~0.45 mm is this
    # scene's lens distortion (measured at 20 000 and at 40 000 pose points)
    assert float(f["error_mm"].abs().mean()) < 0.8
    assert _angle_deg(np.linalg.inv(a.board_from_camera)[:3, 2], true) < 0.5
