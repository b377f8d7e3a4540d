"""Issue 17 §2: a hand, a clamp or a cable in view; the board pipeline measures the faces it can see."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from metrology import assess, plausibility, read_cloud
from targets import BoardSpec, board_truth


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    """One noisy export at 450 mm (the thesis scene's noise), one ray every 3 px."""
    from reports.workflows import SimulateSettings, simulate

    out = tmp_path_factory.mktemp("clutter")
    simulate(SimulateSettings(distance_mm=450.0, pixel_stride=3, seed=1), out)
    return read_cloud(out / "acq_001.pcd").points_mm


def _hand(points: np.ndarray, centre_xy, radius_mm: float, gen) -> np.ndarray:
    """Replace the board under a disc by a hand 70 mm in front of it (camera frame)."""
    under = np.linalg.norm(points[:, :2] - np.asarray(centre_xy), axis=1) < radius_mm
    m = int(under.sum())
    ang, rad = gen.uniform(0, 2 * np.pi, m), radius_mm * np.sqrt(gen.uniform(0, 1, m))
    hand = np.column_stack(
        [centre_xy[0] + rad * np.cos(ang), centre_xy[1] + rad * np.sin(ang), 380.0 + 5.0 * gen.normal(size=m)]
    )
    return np.vstack([points[~under], hand])


def _faces_in_camera(a, truth) -> np.ndarray:
    """Face centres (K, 2) in the camera frame, through the estimated pose."""
    f = truth.faces
    centres = np.column_stack([f["centroid_x_mm"], f["centroid_y_mm"], f["centroid_z_mm"], np.ones(len(f))])
    return (np.linalg.inv(a.board_from_camera) @ centres.T).T[:, :2]


@pytest.mark.parametrize("method", ["cad", "tls"])
def test_a_hand_over_a_corner_hides_its_faces_and_spares_the_others(capture, method):
    truth = board_truth(BoardSpec())
    gen = np.random.default_rng(2)
    centre, radius = (-60.0, -60.0), 35.0
    pts = _hand(capture, centre, radius, gen)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = assess(pts, truth, method=method, minimum_zone=False)
    f = a.faces.reset_index(drop=True)
    ok = f["status"] == "ok"
    # the faces it can see: the thesis scene's 0.9 mm noise and lens distortion give up to
    # ~1.5 mm per face at 450 mm without a hand (measured); 2.5 mm would be a wrong pose
    assert ok.sum() >= 40 and f.loc[ok, "error_mm"].abs().max() < 2.5
    # ... and says which it cannot: every face not ok lies under the hand (a face is 28 mm wide)
    dist = np.linalg.norm(_faces_in_camera(a, truth) - np.asarray(centre), axis=1)
    assert (~ok).sum() >= 1 and (dist[~ok] < radius + 20.0).all()
    acq = {"acquisition": ["a"], "method": [method], "n_points": [a.n_points], "n_unassigned": [a.n_unassigned]}
    import pandas as pd

    faces = f.assign(acquisition="a", method=method)
    assert bool(plausibility(faces, pd.DataFrame(acq), len(truth.faces))["plausible"].iloc[0])


def test_a_cable_across_the_board_keeps_every_face(capture):
    truth = board_truth(BoardSpec())
    pts = capture.copy()
    cable = np.abs(pts[:, 1] - 0.3 * pts[:, 0] - 20.0) < 1.5  # a 3 mm strip, 8 mm in front
    pts[cable, 2] -= 8.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = assess(pts, truth, method="cad", minimum_zone=False)
    ok = a.faces["status"] == "ok"
    assert ok.all() and a.faces.loc[ok, "error_mm"].abs().max() < 2.5  # as above


def test_a_clamp_on_an_edge_hides_the_face_it_grips_and_spares_the_others(capture):
    """A C-clamp at the middle of one edge: its jaw 20 mm in front of the board, its body beyond the edge."""
    truth = board_truth(BoardSpec())
    gen = np.random.default_rng(3)
    x_mm, y_mm = capture[:, 0], capture[:, 1]
    jaw = (x_mm > 70.0) & (np.abs(y_mm) < 20.0)  # wider than the edge face it grips
    board_z_mm = float(np.median(capture[jaw, 2]))
    m = 2 * int(jaw.sum())  # twice the jaw's board area (the body goes beyond the edge), the same density
    clamp = np.column_stack(
        [gen.uniform(70.0, 140.0, m), gen.uniform(-20.0, 20.0, m), board_z_mm - 20.0 + 0.5 * gen.normal(size=m)]
    )
    pts = np.vstack([capture[~jaw], clamp])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = assess(pts, truth, method="cad", minimum_zone=False)
    f = a.faces.reset_index(drop=True)
    ok = f["status"] == "ok"
    assert ok.sum() >= 44 and f.loc[ok, "error_mm"].abs().max() < 2.5  # as for the hand
    # a face the jaw covers is not reported ok, and only faces near the jaw are lost (a face is 28 mm wide)
    centres = _faces_in_camera(a, truth)
    near = (centres[:, 0] > 70.0 - 20.0) & (np.abs(centres[:, 1]) < 20.0 + 20.0)
    assert (~ok).sum() >= 1 and near[~ok].all()
