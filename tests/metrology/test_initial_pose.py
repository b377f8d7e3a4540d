"""initial_pose: the pose assess computes, so a batch poses each cloud once for all its methods."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from metrology import ASSESS_METHODS, assess, assess_files, initial_pose
from targets import board_truth

TRUTH = board_truth()


@pytest.fixture(scope="module")
def cloud():
    from plenoptic import THESIS_SCENE
    from reports.workflows.validity_runs import _capture

    _, acqs = _capture(dict(THESIS_SCENE), 450.0, 1, 4, 2021, None)
    return acqs[0].points_mm


@pytest.mark.parametrize("method", ASSESS_METHODS)
def test_assess_from_initial_pose_is_assess(cloud, method):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t, info = initial_pose(cloud, TRUTH, rng=5)
        own = assess(cloud, TRUTH, method, minimum_zone=False, rng=5)
        given = assess(cloud, TRUTH, method, minimum_zone=False, rng=5, init=t)
    # the same subsamples and streams: equal to the last bit — but for cad, whose ICP (Open3D,
    # multithreaded sums) differs by ~1e-14 between two identical calls; 1e-9 mm is far below that
    # of any other cause and far above the threads' rounding
    if method == "cad":
        assert np.abs(own.board_from_camera - given.board_from_camera).max() < 1e-9
        pd.testing.assert_frame_equal(own.faces, given.faces, check_exact=False, atol=1e-9, rtol=0)
    else:
        assert np.array_equal(own.board_from_camera, given.board_from_camera)
        pd.testing.assert_frame_equal(own.faces, given.faces, check_exact=True)
    assert info["quarter_turns"] == own.diagnostics["coarse_quarter_turns"]


def test_a_batch_poses_each_cloud_once_and_gets_the_per_method_results(cloud, tmp_path, monkeypatch):
    import metrology.pipeline as pipeline
    from _plenometry.pcd import pcd_bytes

    path = tmp_path / "a.pcd"
    path.write_bytes(pcd_bytes(cloud, dtype="f8"))  # float64: the file's points are the array's
    calls = []
    real = pipeline._pose
    monkeypatch.setattr(pipeline, "_pose", lambda *a, **k: calls.append(1) or real(*a, **k))
    methods = ("tls", "height_lsq", "cad")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        batch = assess_files([path], TRUTH, methods=methods, workers=1, assess_options={"minimum_zone": False})
    assert len(calls) == 1  # one pose for the three methods
    faces = batch.faces
    for m in methods:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            alone = assess(cloud, TRUTH, m, minimum_zone=False)
        got = faces[faces["method"] == m].set_index("face")["error_mm"]
        ref = alone.faces.set_index("face").loc[got.index, "error_mm"].to_numpy()
        assert np.allclose(got.to_numpy(), ref, atol=1e-9, rtol=0, equal_nan=True)  # cad's threads, as above
