"""plenoptic.refocus: the standard plenoptic camera's refocusing distance and DoF (seed 000)."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from plenoptic.refocus import (
    PRESETS,
    RefocusError,
    StandardPlenopticCamera,
    focus_distance_from_image_distance_mm,
    image_distance_from_focus_mm,
    image_distance_from_mla_focus_distance_mm,
    preset,
    preset_names,
    refocus_distances_mm,
    refocus_many,
)

INF = math.inf

# Seed 000 Table 4 (f193, MLA (II.), M = 13), prediction columns: focus → [(a, d_a−, d_a, d_a+)]
TABLE_4 = {
    "inf": [
        (0, 11081.3954, INF, INF),
        (1, 838.1359, 962.7459, 1110.0123),
        (2, 428.4055, 473.6385, 522.8047),
        (3, 284.4462, 310.6026, 338.2537),
        (4, 210.9976, 229.0847, 247.9415),
    ],
    "3m": [
        (0, 2471.0051, 3000.0038, 3706.5386),
        (1, 792.3090, 876.4830, 968.0428),
        (2, 471.3353, 512.7312, 556.2164),
        (3, 335.2111, 362.1106, 389.9630),
        (4, 259.9543, 279.7459, 300.0776),
    ],
    "1.5m": [
        (-1, 12865.6844, 15787.9956, 19760.8327),
        (0, 1389.6267, 1499.9995, 1613.5806),
        (1, 742.0961, 795.1380, 848.9834),
        (2, 509.7028, 544.4714, 579.5960),
        (3, 390.1328, 415.9684, 442.0038),
    ],
}

# Seed 000 Table 3: the prototype's predictions in cm from the lens' front panel (d_a − 12.7 cm);
# (a) d_f → ∞, M = 9, a = k/9; (b) d_f ≈ 4 m, M = 11, a = k/11; rows k = 0 … 13: (d_a−, d_a, d_a+)
TABLE_3A = [(753, INF, INF), (400, 918, INF), (273, 460, 1130), (207, 308, 529), (167, 232, 346), (141, 186, 257),
            (121, 155, 205), (107, 133, 171), (95, 117, 146), (86, 104, 128), (79, 94, 114), (72, 86, 103),
            (67, 79, 93), (62, 73, 86)]  # fmt: skip
TABLE_3B = [(293, 387, 541), (240, 304, 398), (204, 251, 315), (177, 213, 260), (156, 186, 222), (140, 165, 194),
            (127, 148, 172), (116, 134, 155), (107, 123, 141), (100, 114, 129), (93, 105, 119), (87, 98, 111),
            (82, 92, 104), (78, 87, 97)]  # fmt: skip


def _cells():
    for focus, rows in TABLE_4.items():
        for a, *cells in rows:
            for col, value in zip(("near_mm", "distance_mm", "far_mm"), cells):
                yield focus, a, col, value


@pytest.mark.parametrize(("focus", "a", "col", "paper"), list(_cells()))
def test_table_4_every_prediction_cell(focus, a, col, paper):
    got = float(preset(f"f193-mla2-{focus}").refocus([a])[col].iloc[0])
    if math.isinf(paper):
        assert math.isinf(got) and got > 0
        return
    if focus == "3m" and a != 0:
        # With the exit-pupil distance Table 2 prints for 3 m (125.0523 mm) the model lands 3e-5 …
        # 1.6e-4 below the paper's own 3 m predictions, growing with a, while every other row
        # agrees to the printed decimals: the paper's 3 m predictions evidently used a slightly
        # different d_A' — d_A' = 125.069 mm (instead of 125.0523) reproduces all twelve to 1e-7,
        # see test_table_4_3m_rows_match_a_slightly_different_exit_pupil. Allowed: 2e-4 relative
        # (the stated exception).
        assert got == pytest.approx(paper, rel=2e-4)
        assert got < paper  # and the deviation has the documented sign
        return
    # printed to 4 decimals; the tolerance max(5e-4 mm, 1e-6 relative)
    assert abs(got - paper) <= max(5e-4, 1e-6 * abs(paper))


def test_table_4_max_deviation_summary():
    worst_abs, worst_rel = 0.0, 0.0
    for focus, a, col, paper in _cells():
        if focus == "3m" and a != 0 or math.isinf(paper):
            continue
        got = float(preset(f"f193-mla2-{focus}").refocus([a])[col].iloc[0])
        worst_abs = max(worst_abs, abs(got - paper))
        worst_rel = max(worst_rel, abs(got - paper) / paper)
    assert worst_abs < 1e-4 and worst_rel < 3e-7  # measured: 9.1e-5 mm and 2.4e-7


def test_table_4_3m_rows_match_a_slightly_different_exit_pupil():
    cam = preset("f193-mla2-3m", exit_pupil_distance_mm=125.069)  # fitted; Table 2 prints 125.0523
    got = cam.refocus([1, 2, 3, 4])[["near_mm", "distance_mm", "far_mm"]].to_numpy()
    paper = np.array([row[1:] for row in TABLE_4["3m"][1:]])
    assert np.abs(got / paper - 1).max() < 1e-6  # the general 1e-6 tolerance (vs up to 1.6e-4 with 125.0523)


@pytest.mark.parametrize(
    ("name", "m", "denominator", "table"), [("f197-mla2-inf", 9, 9, TABLE_3A), ("f197-mla2-4m", 11, 11, TABLE_3B)]
)
def test_table_3_prototype_predictions_with_fractional_a(name, m, denominator, table):
    # The seed names the lens (f197, measured) but not the MLA; MLA (II.) reproduces every cell,
    # MLA (I.) misses by metres. Cells are whole cm (the paper both rounds and truncates), so
    # allow 1 cm; measured worst 0.7 cm.
    cam = preset(name, micro_image_px=m)
    df = cam.refocus([Fraction(k, denominator) for k in range(len(table))])
    got = (df[["near_mm", "distance_mm", "far_mm"]].to_numpy() - 127.0) / 10.0
    for k, row in enumerate(table):
        for j, paper in enumerate(row):
            if math.isinf(paper):
                assert math.isinf(got[k, j]), (k, j)
            else:
                assert abs(got[k, j] - paper) < 1.0, (k, j, got[k, j], paper)


def _literal(cam: StandardPlenopticCamera, a: float, e: int, kind: str) -> float:
    """Seed 000 eq. 17–35 traced literally for micro lens e and e − a(M − 1), one ray at a time."""
    du, ds, fs, m = cam.pixel_pitch_mm, cam.lens_pitch_mm, cam.lens_focal_length_mm, cam.micro_image_px
    c = (m - 1) / 2
    da = cam.exit_pupil_distance_mm

    def ray(j: float, i: float, pixel_border: float, lens_edge: float):
        s = j * ds  # eq. 17 (o = 0)
        u_c = (s / da) * fs + s  # eq. 18–19
        u = u_c + i * du + pixel_border * du / 2  # eq. 20 / 28
        slope = (s - u) / fs  # eq. 21 / 29
        return slope, s + lens_edge * ds / 2  # eq. 22 / 30–31

    # inner rays: pixel borders towards the MIC, external micro-lens edges (for a > 0: A is the
    # right lens); outer rays: the opposite borders and edges; central: centres
    sign = {"central": (0, 0), "inner": (+1, +1), "outer": (-1, -1)}[kind]
    m_a, x_a = ray(e, -c, sign[0], sign[1])
    m_b, x_b = ray(e - a * (m - 1), +c, -sign[0], -sign[1])
    z = (x_b - x_a) / (m_a - m_b)  # eq. 23 / 32
    b_new = cam.image_distance_mm - z  # eq. 24 / 33
    a_u = 1 / (1 / cam.main_focal_length_mm - 1 / b_new)  # eq. 25 / 34
    return cam.image_distance_mm + cam.principal_plane_separation_mm + a_u  # eq. 26 / 35


@pytest.mark.parametrize("name", ["f193-mla2-inf", "f193-mla2-3m", "f90-mla1-1.5m", "f197-mla2-4m"])
@pytest.mark.parametrize("a", [0.5, 1.0, 2.0, Fraction(7, 3)])
def test_kernel_matches_the_literal_ray_trace_for_any_micro_lens(name, a):
    cam = preset(name)
    near, dist, far = cam.refocus_arrays(float(a))
    for e in (0, 17, -40):  # the intersection does not depend on the chosen micro lens e
        assert _literal(cam, float(a), e, "central") == pytest.approx(float(dist), rel=1e-9)
        assert _literal(cam, float(a), e, "inner") == pytest.approx(float(near), rel=1e-9)
        outer = _literal(cam, float(a), e, "outer")
        if math.isfinite(far):
            assert outer == pytest.approx(float(far), rel=1e-9)


def test_trap_1_virtual_image_side_intersection_is_finite():
    # f193 at infinity: for a = 3, 4 the image-side rays diverge (b'_U < 0) yet the plane is real
    cam = preset("f193-mla2-inf")
    a_star = cam.pixel_pitch_mm * cam.exit_pupil_distance_mm / (cam.lens_pitch_mm * cam.lens_focal_length_mm)
    assert 2 < a_star < 3  # the image-side rays become parallel between a = 2 and a = 3
    df = cam.refocus([a_star, 3, 4])
    assert np.isfinite(df[["near_mm", "distance_mm", "far_mm"]].to_numpy()).all()
    # exactly at a*: parallel image-side rays, a'_U = f_U
    expected = cam.image_distance_mm + cam.principal_plane_separation_mm + cam.main_focal_length_mm
    assert df.distance_mm.iloc[0] == pytest.approx(expected, rel=1e-12)


def test_trap_2_parallel_rays_and_beyond_infinity_are_plus_infinity():
    cam = preset("f193-mla2-inf")
    df = cam.refocus([-3, -1, -1 / 13, 0])
    assert (df.distance_mm.iloc[:3] == INF).all() and df.distance_mm.iloc[3] == INF  # never negative
    assert (df.far_mm == INF).all() and (df.dof_mm == INF).all()
    assert df.near_mm.iloc[3] == pytest.approx(11081.3954, abs=5e-4)  # the hyperfocal-like near border
    near, dist, far = cam.refocus_arrays(np.linspace(-5, cam.max_refocus_parameter * 0.999, 2001))
    lens_plane = cam.image_distance_mm + cam.principal_plane_separation_mm
    for x in (near, dist, far):
        assert not np.isnan(x).any()
        assert ((x == INF) | (x > lens_plane)).all()  # finite distances lie in front of the lens


def test_refocus_plane_inside_the_lens_raises():
    cam = preset("f193-mla2-inf")
    limit = cam.max_refocus_parameter
    near, _, _ = cam.refocus_arrays(limit * (1 - 1e-9))
    assert float(near) - (cam.image_distance_mm + cam.principal_plane_separation_mm) < 1e-3  # at the lens
    with pytest.raises(RefocusError, match="inside the main lens"):
        cam.refocus([1, limit * (1 + 1e-9)])
    with pytest.raises(RefocusError, match=r"a < 6\.37"):
        cam.refocus(10)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"micro_image_px": 1}, "M < 2"),
        ({"micro_image_px": 12.5}, "micro_image_px"),
        ({"pixel_pitch_mm": 0.0}, "pixel_pitch_mm"),
        ({"lens_pitch_mm": -0.125}, "lens_pitch_mm"),
        ({"lens_focal_length_mm": np.nan}, "lens_focal_length_mm"),
        ({"exit_pupil_distance_mm": 0.0}, "exit_pupil_distance_mm"),
        ({"main_focal_length_mm": -193.0}, "main_focal_length_mm"),
        ({"image_distance_mm": 190.0}, "image_distance_mm"),  # b_U < f_U: focus beyond infinity
        ({"micro_image_px": 15}, "overlap"),  # 15 × 9 µm > the micro-image pitch
        ({"pixel_pitch_mm": 0.2}, "pixel_pitch_mm"),
    ],
)
def test_physically_impossible_cameras_raise(change, match):
    with pytest.raises(RefocusError, match=match):
        preset("f193-mla2-inf", **change)


def test_a_validation():
    cam = preset("f193-mla2-inf")
    with pytest.raises(RefocusError, match="a:"):
        cam.refocus([1, np.nan])
    with pytest.raises(RefocusError, match="a:"):
        cam.refocus(INF)
    assert cam.refocus(Fraction(1, 9)).equals(cam.refocus(1 / 9))
    assert (
        cam.refocus([Fraction(1, 9), Fraction(2, 9)]).distance_mm.tolist()
        == cam.refocus([1 / 9, 2 / 9]).distance_mm.tolist()
    )


def test_eq_37_iteration_matches_closed_form():
    f, h = 193.2935, -65.5563
    d = np.array([800.0, 1500.0, 3000.0, 1e5, INF])
    b = image_distance_from_mla_focus_distance_mm(d, f, h)
    t = d - h
    closed = np.where(np.isinf(t), f, 2 * f / (1 + np.sqrt(1 - 4 * f / t)))
    assert np.allclose(b, closed, rtol=1e-12)
    assert np.allclose(focus_distance_from_image_distance_mm(b, f, h), d, rtol=1e-11)
    # T_L → 4 f_L: the double root (plain iteration would stall); conditioning limits it to ~√eps
    b4 = float(image_distance_from_mla_focus_distance_mm(4 * f + h, f, h))
    assert b4 == pytest.approx(2 * f, rel=1e-6)
    b4p = float(image_distance_from_mla_focus_distance_mm(4 * f * (1 + 1e-8) + h, f, h))
    assert b4p == pytest.approx(2 * f / (1 + math.sqrt(1 - 1 / (1 + 1e-8))), rel=1e-6)
    with pytest.raises(RefocusError, match="no real solution"):
        image_distance_from_mla_focus_distance_mm(4 * f * (1 - 1e-6) + h, f, h)
    with pytest.raises(RefocusError, match="did not converge"):
        image_distance_from_mla_focus_distance_mm(1000.0, f, h, max_iter=1, tol_mm=1e-15)


def test_earlier_name_of_the_eq_37_solver_is_the_same_function():
    # the earlier public name stays importable and is not a second implementation
    assert image_distance_from_focus_mm is image_distance_from_mla_focus_distance_mm


def test_camera_from_focus_distance_and_d0_equals_df():
    base = dict(PRESETS["f193-mla2-inf"])
    base.pop("image_distance_mm")
    for d_f in (900.0, 1500.0, 3000.0, 25000.0):
        cam = StandardPlenopticCamera(**base, focus_distance_mm=d_f)
        assert cam.focus_distance_mm == d_f
        assert float(cam.refocus_arrays(0.0)[1]) == pytest.approx(d_f, rel=1e-9)  # d_a = d_f at a = 0
    cam_inf = StandardPlenopticCamera(**base, focus_distance_mm=INF)
    assert cam_inf.image_distance_mm == base["main_focal_length_mm"]
    # the paper's 1.5 m setting: b_U from Table 2 focuses at 1.5 m (d_0 = 1499.9995 in Table 4)
    assert preset("f193-mla2-1.5m").focus_distance_mm == pytest.approx(1500.0, abs=1e-3)
    with pytest.raises(RefocusError, match="give only one"):
        StandardPlenopticCamera(**base, image_distance_mm=200.0, focus_distance_mm=3000.0)
    with pytest.raises(RefocusError, match="give one"):
        StandardPlenopticCamera(**base)


def test_replace_and_presets():
    cam = preset("f193-mla2-inf")
    moved = cam.replace(focus_distance_mm=3000.0)
    assert moved.image_distance_mm > cam.image_distance_mm
    assert cam.replace(micro_image_px=11).focus_distance_mm == INF
    assert len(preset_names()) == 16 and {"f193-mla2-inf", "f193-mla2-3m", "f193-mla2-1.5m", "f197-mla1-4m"} <= set(
        preset_names()
    )
    assert preset("F193-MLA2-INF").name == "f193-mla2-inf"
    with pytest.raises(RefocusError, match="known presets"):
        preset("f50-mla9-inf")


def test_refocus_many_equals_one_by_one():
    cams = [preset(n) for n in ("f193-mla2-inf", "f90-mla1-3m", "f197-mla2-4m")]
    a = [0, 0.5, 1, 2]
    many = refocus_many(cams, a)
    assert len(many) == 12 and list(many.columns) == [
        "camera",
        "name",
        "a",
        "near_mm",
        "distance_mm",
        "far_mm",
        "dof_mm",
    ]
    for i, cam in enumerate(cams):
        one = cam.refocus(a)
        part = many[many.camera == i].reset_index(drop=True)
        assert np.array_equal(part[["a", "near_mm", "distance_mm", "far_mm", "dof_mm"]].to_numpy(), one.to_numpy())


def test_kernel_broadcasts_over_cameras():
    params = {k: np.full((3, 1), v, dtype=float) for k, v in PRESETS["f193-mla2-inf"].items()}
    params["micro_image_px"] = np.array([[7.0], [9.0], [13.0]])
    near, dist, far = refocus_distances_mm(np.array([[1.0, 2.0]]), **params)
    assert near.shape == (3, 2)
    assert np.all(np.diff(far - near, axis=0) < 0)  # larger M → narrower DoF (seed 000 §3.2, Fig. 9)
    with pytest.raises(RefocusError, match="missing"):
        refocus_distances_mm(1.0, pixel_pitch_mm=0.009)


# ------------------------------------------------------------------------- §4.3 trends
NAMES = st.sampled_from(preset_names())


@settings(max_examples=80, deadline=None)
@given(name=NAMES, u=st.floats(0.0, 0.999), w=st.floats(0.0, 1.0))
def test_order_and_monotone_in_a(name, u, w):
    """d_a− <= d_a <= d_a+, and the refocusing distance and DoF drop as a ascends."""
    cam = preset(name)
    lo = -4.0
    hi = min(cam.max_refocus_parameter, 40.0) * 0.999
    a1 = lo + u * (hi - lo)
    a2 = a1 + w * (hi - a1)
    df = cam.refocus([a1, a2])
    assert (df.near_mm <= df.distance_mm).all() and (df.distance_mm <= df.far_mm).all()
    # monotone up to rounding: with a2 - a1 at the last bit of a1 the two distances may differ by an ulp
    tol = 1 + 1e-12
    assert df.distance_mm.iloc[1] <= df.distance_mm.iloc[0] * tol
    assert df.near_mm.iloc[1] <= df.near_mm.iloc[0] * tol and df.far_mm.iloc[1] <= df.far_mm.iloc[0] * tol
    if a1 >= 0:  # the paper's DoF trend (Fig. 9, Tables 4–6); below a = 0 see the crossover test
        assert df.dof_mm.iloc[1] <= df.dof_mm.iloc[0] * (1 + 1e-12) or math.isinf(df.dof_mm.iloc[0])
    assert (df.dof_mm >= 0).all()


@pytest.mark.parametrize("name", ["f193-mla1-1.5m", "f193-mla2-1.5m", "f90-mla2-3m", "f197-mla1-4m"])
def test_dof_crossover_where_the_paper_border_rays_meet(name):
    """All three ray pairs meet at a_x = −1/(1 − Δs f_s/(Δu d_A')): the model's DoF pinches to 0
    there (an artefact of the fixed border rays, documented), and the borders swap beyond it."""
    cam = preset(name)
    a_x = cam.dof_crossover_parameter
    assert a_x < -1.0  # below Table 4's a = −1 row for every paper preset
    near, dist, far = (float(x) for x in cam.refocus_arrays(a_x))
    if math.isfinite(dist):
        assert near == pytest.approx(dist, rel=1e-9) and far == pytest.approx(dist, rel=1e-9)
    before = cam.refocus([a_x + 0.05, a_x - 0.05])
    assert (before.near_mm <= before.distance_mm).all() and (before.distance_mm <= before.far_mm).all()


@settings(max_examples=60, deadline=None)
@given(name=NAMES, a=st.floats(0.05, 5.0), m=st.sampled_from([3, 5, 7, 9, 11]))
def test_dof_grows_as_m_shrinks(name, a, m):
    big = preset(name, micro_image_px=m + 2)
    small = preset(name, micro_image_px=m)
    assume(a < 0.999 * min(big.max_refocus_parameter, small.max_refocus_parameter))
    d_big = big.refocus(a).dof_mm.iloc[0]
    d_small = small.refocus(a).dof_mm.iloc[0]
    assert d_small >= d_big


@settings(max_examples=60, deadline=None)
@given(name=NAMES, a=st.floats(0.05, 5.0), k=st.floats(1.05, 2.0))
def test_larger_micro_lens_focal_length_refocuses_nearer(name, a, k):
    """Seed 000 §4.3: enlarging f_s lowers d_a (for a > 0; Table 5's 1.5 m reversal is at a < 0)."""
    cam = preset(name)
    longer = cam.replace(lens_focal_length_mm=cam.lens_focal_length_mm * k)
    assume(a < 0.999 * min(cam.max_refocus_parameter, longer.max_refocus_parameter))
    assert longer.refocus(a).distance_mm.iloc[0] <= cam.refocus(a).distance_mm.iloc[0]
    neg = -a
    assert longer.refocus(neg).distance_mm.iloc[0] >= cam.refocus(neg).distance_mm.iloc[0]


@settings(max_examples=60, deadline=None)
@given(
    name=st.sampled_from([n for n in preset_names() if n.endswith("-inf")]),
    frac=st.floats(0.02, 0.98),
    k=st.floats(0.4, 0.95),
)
def test_shorter_main_focal_length_refocuses_nearer(name, frac, k):
    """Seed 000 §4.3 (Table 6 vs Table 4): smaller f_U → lower d_a, at infinity focus, same pupil
    and principal planes, while the image-side rays still converge behind the MLA (0 < a < a*)."""
    cam = preset(name)
    f = cam.main_focal_length_mm
    short = cam.replace(main_focal_length_mm=f * k, image_distance_mm=f * k)
    a_star = cam.pixel_pitch_mm * cam.exit_pupil_distance_mm / (cam.lens_pitch_mm * cam.lens_focal_length_mm)
    a = frac * a_star
    assume(a < 0.999 * min(cam.max_refocus_parameter, short.max_refocus_parameter))
    assert short.refocus(a).distance_mm.iloc[0] < cam.refocus(a).distance_mm.iloc[0]


@settings(max_examples=60, deadline=None)
@given(
    lens=st.sampled_from(["f193", "f90", "f197"]),
    d1=st.floats(1500.0, 50000.0),
    r=st.floats(0.3, 0.99),
    a=st.floats(-1.0, 3.0),
)
def test_nearer_focus_refocuses_nearer(lens, d1, r, a):
    """Seed 000 §4.3: d_a drops with decreasing d_f — where the refocused object is beyond 2 f_U
    (nearer than that the thin lens' conjugate distance grows again and the trend reverses)."""
    base = dict(PRESETS[f"{lens}-mla2-inf"])
    base.pop("image_distance_mm")
    f, h = base["main_focal_length_mm"], base["principal_plane_separation_mm"]
    d2 = r * d1
    assume(d2 - h > 4.5 * f)
    far_cam = StandardPlenopticCamera(**base, focus_distance_mm=d1)
    near_cam = StandardPlenopticCamera(**base, focus_distance_mm=d2)
    assume(a < 0.99 * min(far_cam.max_refocus_parameter, near_cam.max_refocus_parameter))
    x1 = float(far_cam.refocus_arrays(a)[1])
    x2 = float(near_cam.refocus_arrays(a)[1])
    for cam, x in ((far_cam, x1), (near_cam, x2)):
        assume(math.isinf(x) or x - cam.image_distance_mm - h > 2 * f)
    assert x2 <= x1


@settings(max_examples=40, deadline=None)
@given(d_f=st.floats(1000.0, 1e6), lens=st.sampled_from(["f193", "f90", "f197"]), mla=st.sampled_from(["mla1", "mla2"]))
def test_a_zero_refocuses_at_the_focus_distance(d_f, lens, mla):
    base = dict(PRESETS[f"{lens}-{mla}-inf"])
    base.pop("image_distance_mm")
    assume(d_f - base["principal_plane_separation_mm"] > 4.2 * base["main_focal_length_mm"])
    cam = StandardPlenopticCamera(**base, focus_distance_mm=d_f)
    assert float(cam.refocus_arrays(0.0)[1]) == pytest.approx(d_f, rel=1e-9)


@settings(max_examples=80, deadline=None)
@given(name=NAMES, u=st.floats(0.0, 1.0))
def test_scalar_path_equals_array_kernel(name, u):
    cam = preset(name)
    a = -6.0 + u * (min(cam.max_refocus_parameter, 40.0) * 0.999 + 6.0)
    scalar = cam.refocus_arrays(a)
    vector = cam.refocus_arrays(np.array([a]))
    for s_, v_ in zip(scalar, vector):
        assert float(s_) == float(v_[0])  # the same arithmetic, bit for bit
    with pytest.raises(RefocusError, match="inside the main lens"):
        cam.refocus_arrays(cam.max_refocus_parameter * 1.001)


@pytest.mark.parametrize("name", preset_names())
def test_max_refocus_parameter_is_the_exact_validity_limit(name):
    cam = preset(name)
    limit = cam.max_refocus_parameter
    assert np.isfinite(cam.refocus_arrays(np.array([limit * (1 - 1e-9)]))).all()
    with pytest.raises(RefocusError, match="inside the main lens"):
        cam.refocus_arrays(np.array([limit * (1 + 1e-9)]))


def test_exit_pupil_behind_the_lens_never_reaches_it():
    # d_A' > b_U: the exit pupil lies in front of the image-side principal plane; as a → ∞ the
    # plane approaches (but never reaches) the lens, so every a is valid
    cam = preset("f90-mla2-inf", exit_pupil_distance_mm=120.0)
    assert math.isinf(cam.max_refocus_parameter)
    near, dist, far = cam.refocus_arrays(np.array([10.0, 1e3, 1e6]))
    lens = cam.image_distance_mm + cam.principal_plane_separation_mm
    assert (near > lens).all() and np.all(np.diff(dist) < 0) and (dist > lens).all()


def test_smallest_micro_image_m_2():
    m2 = preset("f193-mla2-inf", micro_image_px=2)
    m3 = preset("f193-mla2-inf", micro_image_px=3)
    d2, d3 = m2.refocus([0.5, 1.0]), m3.refocus([0.5, 1.0])
    assert np.isfinite(d2[["near_mm", "distance_mm"]].to_numpy()).all()
    assert np.allclose(d2.distance_mm, d3.distance_mm, rtol=1e-12)  # M does not move d_a (only rounding)
    assert (d2.dof_mm.to_numpy() >= d3.dof_mm.to_numpy()).all()


@settings(max_examples=150, deadline=None)
@given(
    ds=st.floats(0.02, 0.5),
    m=st.integers(2, 30),
    fs=st.floats(0.1, 5.0),
    da=st.floats(5.0, 400.0),
    fill=st.floats(0.05, 1.0),
    fu=st.floats(5.0, 500.0),
    h=st.floats(-200.0, 200.0),
    defocus=st.floats(0.0, 0.5),
    u=st.floats(0.0, 1.0),
)
def test_any_valid_camera_keeps_the_invariants(ds, m, fs, da, fill, fu, h, defocus, u):
    """Random cameras: borders ordered, finite distances in front of the lens, +inf otherwise,
    never NaN, and max_refocus_parameter is exactly where the error starts."""
    du = fill * ds * (1 + fs / da) / m  # micro images fit under their lenses
    assume(m * du / fs > ds / da * 1.001)  # exit pupil wider than a micro lens (else RefocusError)
    assume(du < ds * 0.999)  # several pixels per micro lens (else RefocusError)
    cam = StandardPlenopticCamera(
        pixel_pitch_mm=du, lens_pitch_mm=ds, lens_focal_length_mm=fs, micro_image_px=m, main_focal_length_mm=fu,
        exit_pupil_distance_mm=da, principal_plane_separation_mm=h, image_distance_mm=fu * (1 + defocus),
    )  # fmt: skip
    lim = cam.max_refocus_parameter
    a = -10 + u * (min(lim, 50.0) * 0.999 + 10)
    near, dist, far = (float(x) for x in cam.refocus_arrays(a))
    lens = cam.image_distance_mm + h
    assert near <= dist <= far
    for x in (near, dist, far):
        assert not math.isnan(x) and (x == INF or x > lens)
    if lim < 1e4:  # (near b_U = d_A' the limit runs off to ~1e14, where 1e-9 is below rounding)
        cam.refocus_arrays(lim * (1 - 1e-9))
        with pytest.raises(RefocusError, match="inside the main lens"):
            cam.refocus_arrays(lim * (1 + 1e-9))


def test_exit_pupil_narrower_than_a_micro_lens_is_rejected():
    with pytest.raises(RefocusError, match="exit pupil must look wider"):
        preset("f193-mla2-inf", pixel_pitch_mm=0.00001, micro_image_px=2)


def test_refocus_table_for_reports():
    from plenoptic.refocus import refocus_table

    t = refocus_table()
    assert list(t.columns) == ["preset", "focus_distance_mm", "a", "near_mm", "distance_mm", "far_mm", "dof_mm"]
    assert set(t.preset) == set(preset_names()) and len(t) == 16 * 5
    row = t[(t.preset == "f193-mla2-inf") & (t.a == 1)].iloc[0]
    assert row.distance_mm == pytest.approx(962.7459, abs=5e-4)  # Table 4
    small = refocus_table(["f197-mla2-inf"], a=[0, 4, 5.5])  # 5.5 is beyond this preset's limit (5.007)
    assert small.a.tolist() == [0.0, 4.0]
