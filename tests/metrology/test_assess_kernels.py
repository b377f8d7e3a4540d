"""The compiled passes of the assessment give what their plain numpy counterparts give.

Each compiled shortcut of ``assess`` (metrology/_face_kernels.py) is checked against the code it
replaces or against numpy itself, on inputs chosen to break it: ties, constant heights, even and
odd counts, far outliers, float32, NaN rows, pools too small to hold their points.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from metrology import minzone, stats
from metrology.align import _face_centres_numpy, face_centres_measured, rigid_transform, rot_x
from metrology.faces import face_grid, sample_board_surface, segment_faces
from metrology.minzone import exact_minimum_width, local_frame
from metrology.pipeline import assess, check_cloud, label_cloud
from metrology.transforms import apply_transform
from targets import board_truth

TRUTH = board_truth()
GRID = face_grid(TRUTH)


def _board_points(n: int, sigma_mm: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pts = sample_board_surface(TRUTH, n, rng=seed)
    pts[:, 2] += rng.normal(0.0, sigma_mm, n)
    return pts


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_order_statistics_equal_numpy_on_ties_constants_and_outliers(monkeypatch, seed):
    rng = np.random.default_rng(seed)
    pts = _board_points(20_000, 0.2, seed)
    lab = segment_faces(pts, TRUTH).labels
    # heights rounded to 0.1 mm: many exact ties around the median and the MAD
    pts[:, 2] = np.round(pts[:, 2], 1)
    # face 0 constant in z (a tilted-free plane at one height: every residual ties)
    on0 = np.flatnonzero(lab == 0)
    pts[on0, 2] = 5.0
    # face 1: one far outlier stretches the histogram's range by 1e6
    on1 = np.flatnonzero(lab == 1)
    pts[on1[0], 2] += 1e6
    # face 2: an even count; face 3: an odd count (drop one point or not)
    for f, parity in ((2, 0), (3, 1)):
        on = np.flatnonzero(lab == f)
        if on.size % 2 != parity:
            lab[on[0]] = -1
    lab[rng.choice(lab.size, 50, replace=False)] = -1
    fast = stats.face_statistics(pts, lab, TRUTH, minimum_zone=False)
    monkeypatch.setattr(stats, "_USE_NUMBA", False)
    slow = stats.face_statistics(pts, lab, TRUTH, minimum_zone=False)
    # order statistics are exact: the same values, whatever the path
    for col in ("median_mm", "mad_mm", "min_mm", "max_mm", "n"):
        np.testing.assert_array_equal(fast[col].to_numpy(), slow[col].to_numpy(), err_msg=col)
    # sums: the summation order differs. The outlier's face is looser: its plane comes from
    # one-pass moments about a face point, which lose ~eps (1e6 mm / face size)^2 against the
    # numpy path's two passes (5e-7 mm of a 27 mm range here; assess's height gate keeps such a
    # point off every face)
    rest = fast.index != 1
    pd.testing.assert_frame_equal(fast[rest], slow[rest], rtol=1e-9, atol=1e-9)
    pd.testing.assert_frame_equal(fast[~rest], slow[~rest], rtol=1e-7, atol=1e-9)


def test_pooled_minimum_zone_equals_full_passes_and_falls_back_when_a_pool_overflows(monkeypatch):
    pts = _board_points(200_000, 0.25, 5)
    lab = segment_faces(pts, TRUTH).labels
    calls = []
    full_pass = minzone._pass

    def counted(*args, **kwargs):
        calls.append(len(args[2]))
        return full_pass(*args, **kwargs)

    monkeypatch.setattr(minzone, "_pass", counted)
    pooled = stats.face_statistics(pts, lab, TRUTH)
    assert calls == []  # every zone proved from the pools: no pass over the cloud
    # pools of 2 points per cell overflow at once: every face takes full passes, same zones
    monkeypatch.setattr(stats, "_POOL_CAP", 2)
    full = stats.face_statistics(pts, lab, TRUTH)
    assert calls and sum(calls) >= int((full.status == "ok").sum())
    ok = pooled.status == "ok"
    np.testing.assert_allclose(
        pooled.flatness_minzone_mm[ok], full.flatness_minzone_mm[ok], rtol=1e-12, atol=0
    )  # the same LP optimum; rounding only
    for face, cert in pooled.attrs["minimum_zone"].items():
        assert cert["certified"] == full.attrs["minimum_zone"][face]["certified"]


def test_pools_do_not_cover_a_zone_tilted_beyond_their_band(monkeypatch):
    pts = _board_points(60_000, 0.25, 6)
    lab = segment_faces(pts, TRUTH).labels
    captured = {}
    real = minzone.minimum_zone_labelled

    def capture(*args, **kwargs):
        captured["pools"] = kwargs["pools"]
        return real(*args, **kwargs)

    monkeypatch.setattr(stats, "minimum_zone_labelled", capture)
    stats.face_statistics(pts, lab, TRUTH)
    pools = captured["pools"]
    f = next(iter(pools.indices))
    normal = pools.axes[f][2]
    on = np.flatnonzero(lab == f)
    z = (pts[on] - pools.origin[f]) @ normal
    st = minzone._Face(pools.origin[f].copy(), local_frame(normal), pools.indices[f], 1e-9, float(np.ptp(z)))
    st.checked = (normal, float(z.min()), float(z.max()))
    assert minzone._pools_cover(pools, f, st)  # the least-squares zone itself: covered
    tilted = local_frame(normal)[2] + 0.2 * local_frame(normal)[0]  # 0.2 rad: far beyond band / cell
    tilted /= np.linalg.norm(tilted)
    zt = (pts[on] - pools.origin[f]) @ tilted
    st.checked = (tilted, float(zt.min()), float(zt.max()))
    assert not minzone._pools_cover(pools, f, st)


def test_compiled_width_enumeration_equals_numpy():
    rng = np.random.default_rng(3)
    for _ in range(200):
        m = int(rng.integers(4, 17))
        q = rng.normal(size=(m, 3)) * [10.0, 10.0, 0.3] + [100.0, -50.0, 450.0]
        assert minzone._min_width(q) == pytest.approx(exact_minimum_width(q), rel=1e-12, abs=1e-15)
    flat = np.column_stack([rng.normal(size=(8, 2)), np.zeros(8)])
    assert minzone._min_width(flat) == exact_minimum_width(flat) == 0.0
    assert minzone._min_width(np.zeros((6, 3))) == 0.0  # coincident points: no normal at all


def test_compiled_face_centres_are_bitwise_numpy_s():
    rng = np.random.default_rng(4)
    for k in range(8):
        lo = rng.uniform(-20.0, 90.0, 2)
        region = (lo[0], lo[0] + rng.uniform(40, 200), lo[1], lo[1] + rng.uniform(40, 200))
        b = sample_board_surface(TRUTH, int(rng.integers(50, 200_000)), rng=k, region=region)
        b += rng.normal(0.0, 0.3, b.shape)
        for grow in (0.0, 1.5):
            f1, c1 = face_centres_measured(b, GRID, grow_mm=grow, spacing_mm=0.3)
            f2, c2 = _face_centres_numpy(b, GRID, grow_mm=grow, spacing_mm=0.3)
            np.testing.assert_array_equal(f1, f2)
            np.testing.assert_array_equal(c1, c2)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_compiled_transform_is_bitwise_the_column_path(dtype):
    rng = np.random.default_rng(5)
    p = (rng.normal(size=(10_000, 3)) * 100.0 + [0.0, 0.0, 450.0]).astype(dtype)
    t = rigid_transform(rot_x(0.3) @ local_frame(np.array([0.1, 0.2, 1.0])), [10.0, -20.0, 5e5])
    fast = apply_transform(t, p)  # C-contiguous: compiled
    fortran = np.asfortranarray(p)
    assert not fortran.flags.c_contiguous
    slow = apply_transform(t, fortran)  # not C-contiguous: numpy, column by column
    cols = np.empty_like(fast)
    for i in range(3):
        np.multiply(p[:, 0], t[i, 0], out=cols[:, i], casting="unsafe")
        cols[:, i] += t[i, 1] * p[:, 1]
        cols[:, i] += t[i, 2] * p[:, 2]
        cols[:, i] += t[i, 3]
    np.testing.assert_array_equal(fast, cols)
    np.testing.assert_array_equal(slow, cols)


def test_statistics_without_a_stored_board_z_equal_those_with_it():
    rng = np.random.default_rng(7)
    pts = _board_points(50_000, 0.2, 7)
    cam_from_board = rigid_transform(rot_x(np.pi + 0.1), [-100.0, 100.0, 450.0])
    cam = apply_transform(cam_from_board, pts)
    t = np.linalg.inv(cam_from_board)
    la, za, info_a = label_cloud(cam, t, TRUTH, GRID, "footprint", 0.7, None, None)
    lb, zb, info_b = label_cloud(cam, t, TRUTH, GRID, "footprint", 0.7, None, None, _board_z=False)
    assert zb.shape == (0,) and za.shape == (cam.shape[0],)
    np.testing.assert_array_equal(la, lb)
    dz = float(rng.normal(0.0, 0.01))
    stored = stats.face_statistics(cam, la, TRUTH, z_board_mm=za + dz, _pass1=info_a["pass1"])
    recomputed = stats.face_statistics(cam, lb, TRUTH, _pass1=info_b["pass1"], _board_z_from=np.append(t[2, :4], dz))
    pd.testing.assert_frame_equal(stored, recomputed, rtol=0, atol=0)  # the same bits


def test_nonfinite_rows_are_counted_by_the_compiled_screen():
    p = _board_points(1_000, 0.1, 8).astype(np.float32)
    p[3, 0] = np.nan
    p[7, 2] = np.inf
    p[7, 1] = -np.inf  # two bad entries in one row count once
    p[500, 1] = np.float32(np.inf)  # as a float32 overflow leaves it
    kept, dropped = check_cloud(p)
    assert dropped == 3 and kept.shape == (997, 3) and kept.dtype == np.float32
    # a non-contiguous view takes the numpy screen and finds the same rows
    wide = np.zeros((1_000, 6), dtype=np.float32)
    wide[:, ::2] = p
    assert check_cloud(wide[:, ::2])[1] == 3


def test_assess_is_unchanged_by_the_compiled_shortcuts_on_a_tilted_cloud():
    pts = _board_points(300_000, 0.3, 9)
    cam = apply_transform(rigid_transform(rot_x(np.pi + 0.12), [-105.0, 105.0, 450.0]), pts)
    a = assess(cam, TRUTH, "tls")
    # the board z the statistics recompute is the one a stored array would hold: the mean height
    # of every face from the labels and the final pose, in numpy
    b = apply_transform(a.board_from_camera, cam)
    ok = a.faces.status == "ok"
    for f in np.flatnonzero(ok.to_numpy())[:5]:
        z = b[a.labels == f, 2] - TRUTH.plate_top_z_mm
        assert a.faces.mean_mm.iloc[f] == pytest.approx(z.mean(), abs=1e-9)  # rounding of 1e5 sums
        assert a.faces.median_mm.iloc[f] == pytest.approx(np.median(z), abs=1e-9)
