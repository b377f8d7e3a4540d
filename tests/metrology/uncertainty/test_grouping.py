"""LabelIndex (one grouping of a cloud's labels for every budget term) and Assessment.labels."""

import numpy as np
import pytest

from metrology.align import apply_transform, rigid_transform, rot_x, rot_z
from metrology.faces import sample_board_surface
from metrology.pipeline import assess
from metrology.uncertainty import UncertaintyError, acquisition_budget, label_index
from metrology.uncertainty.grouping import _distinct
from targets import board_truth

RNG = np.random.default_rng(5)
LAB = RNG.integers(-3, 7, size=20_000).astype(np.int32)


def test_index_groups_every_point_once_in_ascending_order():
    idx = label_index(LAB)
    for g in range(-3, 7):
        np.testing.assert_array_equal(idx.members(g), np.flatnonzero(LAB == g))  # independent: a scan per label
        assert idx.count(g) == np.count_nonzero(LAB == g)
    assert idx.count(99) == 0 and idx.members(-9).size == 0
    np.testing.assert_array_equal(idx.labels(), LAB)  # round trip
    np.testing.assert_array_equal(idx.face_counts(9)[:7], np.bincount(LAB[LAB >= 0], minlength=7))
    assert label_index(idx) is idx


def test_numpy_fallback_gives_the_same_grouping(monkeypatch):
    import metrology.uncertainty.grouping as grouping

    fast = label_index(LAB)
    monkeypatch.setattr(grouping, "_KERNEL", [None])
    slow = label_index(LAB)
    np.testing.assert_array_equal(fast.order, slow.order)
    np.testing.assert_array_equal(fast.offsets, slow.offsets)


def test_draw_takes_min_n_m_distinct_points_per_kept_label():
    idx = label_index(LAB)
    sub, lab = idx.draw(500, rng=1, keep=[-2])
    assert np.all(np.diff(sub) > 0)  # sorted, no point twice
    np.testing.assert_array_equal(lab, LAB[sub])  # the labels returned are the points' labels
    got = {g: int(np.count_nonzero(lab == g)) for g in range(-3, 7)}
    assert got[-3] == got[-1] == 0  # negative labels not kept are dropped
    assert all(got[g] == min(500, np.count_nonzero(LAB == g)) for g in [-2, *range(7)])
    small = np.array([0, 0, 1, 1, 1, 1, 1, -2], dtype=np.int32)
    assert label_index(small).subsample(3, rng=0).size == 2 + 3  # a face below the cap keeps all
    with pytest.raises(UncertaintyError, match="max_per_label"):
        idx.draw(2)
    with pytest.raises(UncertaintyError, match="no point"):
        label_index(np.full(5, -1)).draw(10)
    with pytest.raises(UncertaintyError, match="1-D integer"):
        label_index(np.zeros(4))


def test_distinct_draw_is_a_uniform_subset():
    gen = np.random.default_rng(2)
    hits = np.zeros(4000)
    for _ in range(2000):
        s = _distinct(gen, 4000, 500)
        assert np.unique(s).size == 500
        hits[s] += 1
    share = hits / 2000
    # every element has inclusion probability 1/8; binomial sd sqrt(p(1-p)/2000) = 0.0074, 5 sd
    assert np.abs(share - 0.125).max() < 5 * 0.0074
    assert abs(np.corrcoef(share[:-1], share[1:])[0, 1]) < 0.1  # neighbours not favoured together


@pytest.fixture(scope="module")
def assessed():
    truth = board_truth()
    r = rot_x(np.pi + 0.12) @ rot_z(0.3)
    cfb = rigid_transform(r, np.array([0, 0, 450.0]) - r @ np.array([105.0, 105.0, 3.0]))
    rng = np.random.default_rng(3)
    board = sample_board_surface(truth, 120_000, rng=rng)
    board[:, 2] += 0.05 * rng.standard_normal(board.shape[0])  # depth noise, for a noise term
    cloud = apply_transform(cfb, board)
    cloud[::997] = np.nan  # dropped rows: labels are those of the finite points
    return truth, cloud, assess(cloud, truth, "tls")


def test_assessment_returns_the_labels_its_statistics_used(assessed):
    truth, cloud, a = assessed
    finite = np.isfinite(cloud).all(axis=1)
    assert a.labels.dtype == np.int32 and a.labels.shape == (int(finite.sum()),) == (a.n_points,)
    np.testing.assert_array_equal(np.bincount(a.labels[a.labels >= 0], minlength=49), a.faces["n"].to_numpy())
    assert np.count_nonzero(a.labels == -2) == a.n_plate
    # the face means re-derived from the labels and the pose are the assessment's heights
    b = apply_transform(a.board_from_camera, cloud[finite])
    on = a.labels >= 0
    means = np.bincount(a.labels[on], weights=b[on, 2], minlength=49) / a.faces["n"].to_numpy()
    np.testing.assert_allclose(means - truth.plate_top_z_mm, a.faces["mean_mm"], atol=1e-9)


def test_budget_from_the_index_equals_the_budget_from_the_labels(assessed):
    truth, cloud, a = assessed
    p = cloud[np.isfinite(cloud).all(axis=1)]
    kw = dict(plate_top_z_mm=float(truth.plate_top_z_mm), mode="none", height_mm=a.faces["mean_mm"], rng=4)
    ids, nominal = truth.faces["face"].tolist(), truth.faces["height_mm"].to_numpy()
    one = acquisition_budget(p, a.labels, ids, nominal, a.board_from_camera, **kw)
    two = acquisition_budget(p, label_index(a.labels), ids, nominal, a.board_from_camera, **kw)
    np.testing.assert_array_equal(one.faces["u_mm"].to_numpy(), two.faces["u_mm"].to_numpy())
    assert (one.faces["status"] == "ok").all() and (one.faces["u_noise_mm"] > 0).all()
    with pytest.raises(UncertaintyError, match="matching shapes"):
        acquisition_budget(p[:-1], a.labels, ids, nominal, a.board_from_camera, **kw)


def test_compiled_draw_is_a_uniform_subset_and_matches_the_numpy_path_in_law(monkeypatch):
    import metrology.uncertainty.grouping as grouping

    lab = np.repeat(np.array([0, 1, 2, -2], dtype=np.int32), [4000, 300, 900, 2000])
    idx = label_index(lab)
    hits = np.zeros(lab.size)
    for s in range(1000):
        sub, got = idx.draw(500, rng=s, keep=[-2])
        hits[sub] += 1
    np.testing.assert_array_equal(got, lab[sub])
    share = hits / 1000
    # inclusion probability 500/4000 on face 0, 1 on face 1 (300 <= 500), 500/900 and 500/2000 on the others;
    # binomial sd sqrt(p(1-p)/1000), 5 sd
    for g, p in ((0, 0.125), (1, 1.0), (2, 500 / 900), (-2, 0.25)):
        sd = np.sqrt(p * (1 - p) / 1000)
        assert np.abs(share[lab == g] - p).max() <= 5 * sd + 1e-12
    face0 = share[lab == 0]
    assert abs(np.corrcoef(face0[:-1], face0[1:])[0, 1]) < 0.1  # Floyd favours no neighbours
    monkeypatch.setattr(grouping, "_DRAW_KERNEL", [None])  # the numpy path: same sizes, same labels
    sub2, got2 = idx.draw(500, rng=0, keep=[-2])
    assert np.all(np.diff(sub2) > 0)
    np.testing.assert_array_equal(np.bincount(got2 + 2), np.bincount(got + 2))
