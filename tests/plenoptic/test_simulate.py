"""The simulated plenoptic camera: exact geometry, noise as the theory says, dropouts, output."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plenoptic.projection import default_camera
from plenoptic.simulate import (
    SimulatedCamera,
    SimulationError,
    board_pose,
    camera_calibration,
    capture,
    expected_sigma_mm,
    render_truth,
)
from targets import board_truth

STRIDE = 4  # 480 x 300 rays: fast, still > 1000 points per face at 450 mm


@pytest.fixture(scope="module")
def truth():
    return board_truth()


def _to_board(points, bfc):
    return points @ bfc[:3, :3].T + bfc[:3, 3]


def _face_points(pb, truth, margin=1.0):
    """Board-frame points on each top face, away from its edges (walls)."""
    out = {}
    for f in truth.faces.itertuples(index=False):
        m = (
            (pb[:, 0] > f.x_min_mm + margin)
            & (pb[:, 0] < f.x_max_mm - margin)
            & (pb[:, 1] > f.y_min_mm + margin)
            & (pb[:, 1] < f.y_max_mm - margin)
        )
        out[f.face] = (pb[m], f.z_mm)
    return out


def test_board_pose_puts_the_plate_centre_on_the_axis(truth):
    bfc = board_pose(truth, 600.0)
    centre = np.array([105.0, 105.0, truth.plate_top_z_mm, 1.0])
    # the plate-top centre sits on the optical axis at the distance asked
    np.testing.assert_allclose(np.linalg.inv(bfc) @ centre, [0, 0, 600.0, 1], atol=1e-9)
    # the board's +z (up) points back at the camera: camera -z
    np.testing.assert_allclose(np.linalg.inv(bfc)[:3, :3] @ [0, 0, 1.0], [0, 0, -1.0], atol=1e-12)


@pytest.mark.parametrize("distance_mm", [450.0, 750.0])
def test_noise_free_capture_lies_on_the_cad_surface(truth, distance_mm):
    cam = SimulatedCamera(default_camera(), pixel_stride=STRIDE)
    bfc = board_pose(truth, distance_mm, tilt_x_rad=0.03, tilt_y_rad=-0.02)
    (acq,) = capture(cam, truth, bfc, calibration=cam.model, rng=1)
    pb = _to_board(acq.points_mm, bfc)
    faces = _face_points(pb, truth)
    assert all(len(p) > 200 for p, _ in faces.values())
    worst = max(float(np.max(np.abs(p[:, 2] - z))) for p, z in faces.values())
    # float64 hit refinement + exact model inverse: far below a micrometre
    assert worst < 1e-6
    assert acq.counts["n_points"] == len(acq.points_mm)
    assert acq.counts["n_below_min_v"] == 0 and acq.counts["n_dropout"] == 0


def test_distortion_uses_each_hits_exact_virtual_coordinates(truth):
    # with k1 the pixel's locus is curved; converting back with the true model must still be exact
    model = default_camera().replace(k1=2e-4, d1=1e-3)
    cam = SimulatedCamera(model, pixel_stride=STRIDE)
    bfc = board_pose(truth, 450.0)
    view = render_truth(cam, truth, bfc)
    back = model.to_metric(view.x_px, view.y_px, view.v)
    # to_metric(to_virtual(p)) round trip of the projection model: ~1e-9 mm
    np.testing.assert_allclose(back, view.points_mm, atol=1e-7)
    (acq,) = capture(cam, truth, bfc, calibration=model, rng=0)
    pb = _to_board(acq.points_mm, bfc)
    worst = max(float(np.max(np.abs(p[:, 2] - z))) for p, z in _face_points(pb, truth).values())
    assert worst < 1e-6  # same bound as without distortion


@pytest.mark.parametrize("distance_mm, floor_mm", [(450.0, 0.0), (750.0, 0.0), (450.0, 0.5)])
def test_noisy_capture_per_face_std_matches_theory(truth, distance_mm, floor_mm):
    from plenoptic.depth import DepthAccuracy

    model = default_camera()
    cam = SimulatedCamera(model, sigma_px=0.05, noise_floor_mm=floor_mm, pixel_stride=STRIDE)
    bfc = board_pose(truth, distance_mm)
    (acq,) = capture(cam, truth, bfc, calibration=model, rng=7)
    pb = _to_board(acq.points_mm, bfc)
    acc = DepthAccuracy(
        model.focal_length_mm,
        model.mla_sensor_distance_mm,
        model.mla_lens_distance_mm,
        cam.micro_lens_diameter_px,
        cam.sigma_px,
    )
    cfb = np.linalg.inv(bfc)
    ratios = []
    for _face, (p, z) in _face_points(pb, truth).items():
        a = float((cfb @ [p[:, 0].mean(), p[:, 1].mean(), z, 1.0])[2])  # face distance from the lens
        theory = math.hypot(float(acc.sigma_distance_mm(a)), floor_mm)  # seed 001 eq. (2.8) + (2.10)
        ratios.append(np.std(p[:, 2], ddof=1) / theory)
        # the module's own helper agrees with the optics engineer's model
        assert expected_sigma_mm(cam, a)[0] == pytest.approx(theory, rel=1e-9)
    ratios = np.array(ratios)
    # the brief's bar: within 20 % of the configured theory, on every face
    assert np.all(np.abs(ratios - 1.0) < 0.2), ratios
    # and unbiased on average (1000+ points per face: the sample std is within ~3 %)
    assert abs(ratios.mean() - 1.0) < 0.05


def test_dropout_removes_the_asked_fraction_and_is_spatially_coherent(truth):
    cam = SimulatedCamera(default_camera(), dropout=0.3, pixel_stride=STRIDE)
    bfc = board_pose(truth, 450.0)
    (acq,) = capture(cam, truth, bfc, calibration=cam.model, rng=0)
    frac = acq.counts["n_dropout"] / acq.counts["n_hits"]
    assert frac == pytest.approx(0.3, abs=0.01)  # quantile threshold: the fraction is exact up to ties
    assert acq.counts["n_points"] == acq.counts["n_hits"] - acq.counts["n_dropout"]
    # clustered like badly lit patches, not salt and pepper: on a 1 mm grid of the board, the
    # dropped cells' neighbours are mostly dropped too (independent dropout would give 30 %)
    view = render_truth(cam, truth, bfc)
    kept = {tuple(c) for c in np.floor(_to_board(acq.points_mm, bfc)[:, :2]).astype(int)}
    cells = np.floor(view.surface_xy_mm).astype(int)
    dropped = {tuple(c) for c in cells} - kept
    neighbours_dropped = np.mean(
        [((x + 1, y) in dropped) for x, y in dropped if (x + 1, y) in dropped or (x + 1, y) in kept]
    )
    assert neighbours_dropped > 0.7


def test_beyond_the_measurable_range_nothing_is_reported(truth):
    model = default_camera()
    cam = SimulatedCamera(model, sigma_px=0.01, pixel_stride=8)
    far = float(model.focused_object_distance_mm) + 150.0  # v < 2 there
    (acq,) = capture(cam, truth, board_pose(truth, far), calibration=model, rng=0)
    assert acq.counts["n_hits"] > 1000  # the board is in view ...
    assert acq.counts["n_points"] == 0  # ... but the camera cannot triangulate it
    assert acq.counts["n_unmappable"] == acq.counts["n_hits"]


def test_seeds_reproduce_and_pose_jitter_moves_the_board(truth):
    cam = SimulatedCamera(default_camera(), sigma_px=0.05, pixel_stride=8)
    bfc = board_pose(truth, 600.0)
    a = capture(cam, truth, bfc, count=2, calibration=cam.model, rng=3)
    b = capture(cam, truth, bfc, count=2, calibration=cam.model, rng=3)
    np.testing.assert_array_equal(a[1].points_mm, b[1].points_mm)
    assert not np.array_equal(a[0].points_mm, a[1].points_mm)  # fresh noise per shot
    jit = cam.replace(pose_jitter_mm=1.0, pose_jitter_rad=0.005)
    j = capture(jit, truth, bfc, count=2, calibration=cam.model, rng=3)
    assert not np.allclose(j[0].board_from_camera, j[1].board_from_camera)
    assert not np.allclose(j[0].board_from_camera, bfc)


def test_calibration_modes(truth):
    cam = SimulatedCamera(default_camera())
    assert camera_calibration(cam, mode="true").model == cam.model
    pert = camera_calibration(cam, mode="perturbed", perturbation={"mla_sensor_distance_mm": 0.01})
    assert pert.model.mla_sensor_distance_mm == pytest.approx(0.101, rel=1e-12)
    # noise-free circle-grid observations calibrate back to the true camera
    cal = camera_calibration(cam, mode="calibrated", distance_mm=450.0, sigma_px=0.0, sigma_v=0.0, n_poses=6, rng=0)
    assert cal.model.focal_length_mm == pytest.approx(25.0, rel=1e-6)
    assert cal.model.mla_sensor_distance_mm == pytest.approx(0.1, rel=1e-6)
    assert cal.quality["mean_distance_mm"] < 1e-6
    with pytest.raises(SimulationError, match="mode"):
        camera_calibration(cam, mode="guess")
    with pytest.raises(SimulationError, match="perturbation"):
        camera_calibration(cam, mode="perturbed", perturbation={"nonsense": 0.1})


def test_invalid_parameters_name_themselves():
    m = default_camera()
    with pytest.raises(SimulationError, match="dropout"):
        SimulatedCamera(m, dropout=1.0)
    with pytest.raises(SimulationError, match="sigma_px"):
        SimulatedCamera(m, sigma_px=-0.1)
    with pytest.raises(SimulationError, match="pixel_stride"):
        SimulatedCamera(m, pixel_stride=0)
    with pytest.raises(SimulationError, match="model"):
        SimulatedCamera(object())


def test_correlated_noise_moves_face_means_between_shots(truth):
    model = default_camera()
    bfc = board_pose(truth, 450.0)

    def face_means(cam, seed):
        (acq,) = capture(cam, truth, bfc, calibration=model, rng=seed)
        pb = _to_board(acq.points_mm, bfc)
        faces = _face_points(pb, truth)
        dev = np.concatenate([p[:, 2] - z for p, z in faces.values()])
        return np.array([p[:, 2].mean() - z for p, z in faces.values()]), dev

    corr = SimulatedCamera(model, correlated_noise_mm=0.5, pixel_stride=2)
    iid = SimulatedCamera(model, noise_floor_mm=0.5, pixel_stride=2)
    m_corr = np.array([face_means(corr, s)[0] for s in range(3)])
    m_iid = np.array([face_means(iid, s)[0] for s in range(3)])
    _, dev = face_means(corr, 9)
    # the field has the configured spread over the board (smoothing and sampling: ~10 %)
    assert np.std(dev) == pytest.approx(0.5, rel=0.12)
    # ... and, unlike independent noise, it does not average away over a face
    assert m_corr.std(axis=0, ddof=1).mean() > 5 * m_iid.std(axis=0, ddof=1).mean()
    with pytest.raises(SimulationError, match="correlation_px"):
        SimulatedCamera(model, correlated_noise_mm=0.5, correlation_px=0.0)


# ---------------------------------------------------------------------------- the thesis camera
def _demo_camera(scene, pixel_stride):
    """The camera exactly as reports/demo.py's run_demo built it before the one builder existed."""
    from plenoptic.simulate import THESIS_SCENE

    sc = dict(THESIS_SCENE)
    sc.update(scene)
    model = default_camera()
    if sc["depth_distortion_d1"] or sc["depth_distortion_dd"]:
        model = model.replace(d1=float(sc["depth_distortion_d1"]), dd=float(sc["depth_distortion_dd"]))
    return SimulatedCamera(
        model=model,
        micro_lens_diameter_px=float(sc["micro_lens_diameter_px"]),
        sigma_px=float(sc["sigma_px"]),
        noise_floor_mm=float(sc["noise_floor_mm"]),
        correlated_noise_mm=float(sc["correlated_noise_mm"]),
        dropout=float(sc["dropout"]),
        lighting_flicker=float(sc["lighting_flicker"]),
        pixel_stride=int(pixel_stride),
    )


@pytest.mark.parametrize(
    "scene, stride",
    [
        ({}, 1),
        ({}, 4),
        ({"sigma_px": 0.03, "noise_floor_mm": 1, "dropout": 0, "micro_lens_diameter_px": 19}, 2),
        ({"depth_distortion_d1": 0.0, "depth_distortion_dd": 0.0}, 3),  # no distortion: the plain default camera
        ({"depth_distortion_d1": 0.0, "depth_distortion_dd": -0.05}, 1),  # one nonzero is enough
    ],
)
def test_thesis_camera_is_the_camera_the_demo_builds(scene, stride):
    from dataclasses import fields

    from plenoptic.simulate import thesis_camera

    got = thesis_camera(scene, pixel_stride=stride)
    want = _demo_camera(scene, stride)
    for f in fields(SimulatedCamera):
        a, b = getattr(got, f.name), getattr(want, f.name)
        assert a == b and type(a) is type(b), f.name  # field by field, types too (floats, not ints)
    assert got == want


def test_thesis_camera_model_and_changes():
    from plenoptic.simulate import THESIS_SCENE, thesis_camera

    cam = thesis_camera()
    assert cam.model.d1 == THESIS_SCENE["depth_distortion_d1"] and cam.model.dd == THESIS_SCENE["depth_distortion_dd"]
    assert cam.model == default_camera().replace(d1=2.2e-4, dd=-0.039)  # the thesis scene's lens (seed 001 eq. 2.15)
    own = default_camera().replace(k1=1e-4)
    # an explicit model is used as given: the scene's depth distortion does not touch it
    assert thesis_camera(model=own).model is own
    jit = thesis_camera({"sigma_px": 0.02}, pose_jitter_mm=0.5, sigma_px=0.01)
    assert jit.pose_jitter_mm == 0.5 and jit.sigma_px == 0.01  # changes win over the scene
    with pytest.raises(TypeError):
        thesis_camera({}, no_such_field=1)


# ---------------------------------------------------------------------------- sigma(a_L) with floors
def test_sigma_with_floors_is_a_quadrature_sum():
    from plenoptic.depth import DepthError, sigma_with_floors_mm

    np.testing.assert_array_equal(sigma_with_floors_mm([3.0, 0.0], 4.0), [5.0, 4.0])  # 3-4-5, exact in float64
    assert float(sigma_with_floors_mm(12.0, 4.0, 3.0)) == 13.0  # 12² + 4² + 3² = 13²
    np.testing.assert_array_equal(sigma_with_floors_mm([-2.0]), [2.0])  # no floors: |σ|
    assert np.isnan(sigma_with_floors_mm(np.nan, 1.0))  # an unmeasurable distance stays flagged
    for bad in (-0.1, math.inf, math.nan, "1"):
        with pytest.raises(DepthError, match="noise_floor_mm"):
            sigma_with_floors_mm(1.0, bad)
    with pytest.raises(DepthError, match="correlated_noise_mm"):
        sigma_with_floors_mm(1.0, 0.0, -1.0)


def test_sigma_theory_of_the_thesis_camera():
    from plenoptic.depth import DepthAccuracy
    from plenoptic.simulate import sigma_theory, thesis_camera

    cam = thesis_camera()
    t = sigma_theory(cam, [450.0, 750.0])
    # the values the simulate docstring quotes for sigma_px = 0.0175 px: 0.24 mm and 0.33 mm
    np.testing.assert_allclose(t["sigma_theory_mm"], [0.24, 0.33], atol=0.005)  # quoted to 2 decimals
    # re-derived: thin lens z = f a / (a - f), v = (z - b_L0) / B (eq. 2.13, 2.17), sigma_v = v^2 / d(v)
    # sigma_px (eq. 2.8), sigma_a = (a - f)^2 / f^2 B sigma_v (eq. 2.10)
    from plenoptic.depth import baseline_px

    a = np.array([450.0, 750.0])
    f, b = cam.model.focal_length_mm, cam.model.mla_sensor_distance_mm
    v = (f * a / (a - f) - cam.model.mla_lens_distance_mm) / b
    sig_a = (a - f) ** 2 / f**2 * b * v**2 / baseline_px(v, 23.0) * 0.0175
    np.testing.assert_allclose(t["sigma_theory_mm"], sig_a, rtol=1e-12)  # same formulas, rounding only
    floors2 = cam.noise_floor_mm**2 + cam.correlated_noise_mm**2
    # the floors add in quadrature: the difference of squares is the same at every distance
    np.testing.assert_allclose(t["sigma_mm"] ** 2 - t["sigma_theory_mm"] ** 2, floors2, rtol=1e-12)
    m = cam.model
    acc = DepthAccuracy(m.focal_length_mm, m.mla_sensor_distance_mm, m.mla_lens_distance_mm, 23.0, 0.0175)
    np.testing.assert_allclose(t["virtual_depth"], acc.virtual_depth([450.0, 750.0]), rtol=1e-14)
    np.testing.assert_array_equal(t["baseline_px"], acc.baseline_px([450.0, 750.0]))
    default = sigma_theory(cam)
    assert len(default["distance_mm"]) == 121 and default["distance_mm"][0] == 400.0
    # the on-axis theory of the true model (expected_sigma_mm) agrees where depth distortion vanishes
    plain = thesis_camera({"depth_distortion_d1": 0.0, "depth_distortion_dd": 0.0})
    np.testing.assert_allclose(
        expected_sigma_mm(plain, [450.0, 750.0]), sigma_theory(plain, [450.0, 750.0])["sigma_mm"], rtol=1e-9
    )  # two routes to v(a): the model's inverse chain vs DepthAccuracy's closed form


def test_expected_sigma_refuses_a_distance_inside_the_focal_length():
    from plenoptic.depth import DepthError
    from plenoptic.simulate import thesis_camera

    # 20 mm < f_L = 25 mm: no real image, a clear error instead of a NaN
    with pytest.raises(DepthError, match="object_distance_mm"):
        expected_sigma_mm(thesis_camera(), [20.0, 450.0])


def test_an_acquisition_from_its_drawn_seed_is_the_one_its_generator_gives(truth):
    from plenoptic import thesis_camera
    from plenoptic.simulate import acquire

    # the demo draws every acquisition's seed first and makes them in worker processes
    cam = thesis_camera(pixel_stride=8)
    view = render_truth(cam, truth, board_pose(truth, 600.0))
    gen, twin = np.random.default_rng(5), np.random.default_rng(5)
    for _ in range(2):  # the second acquisition too: the generator advanced by exactly one draw
        from_gen = acquire(cam, view, cam.model, gen)
        from_seed = acquire(cam, view, cam.model, rng=None, seed=int(twin.integers(0, 2**31 - 1)))
        assert from_seed.seed == from_gen.seed
        np.testing.assert_array_equal(from_seed.points_mm, from_gen.points_mm)  # bit for bit
        assert from_seed.counts == from_gen.counts
    # and a different seed is a different acquisition (the noise is drawn from it)
    other = acquire(cam, view, cam.model, seed=from_gen.seed + 1)
    assert not np.array_equal(other.points_mm, from_gen.points_mm)


class _FlagEveryFifth:
    """A duck-typed model: the camera's conversion with every fifth kept hit flagged (NaN) and a
    read-only result, as a user's model may hand back."""

    def __init__(self, model):
        self.model = model

    def to_metric(self, x_px, y_px, v):
        pts = np.array(self.model.to_metric(x_px, y_px, v))
        pts[::5] = np.nan
        pts.flags.writeable = False
        return pts


def test_range_noise_moves_each_kept_point_along_its_own_ray_when_hits_are_flagged(truth):
    from plenoptic import thesis_camera
    from plenoptic.simulate import acquire

    # range noise only (no virtual-depth noise, no dropout): a point moves along its own ray, so a
    # noise or ray direction given to the wrong hit after the flagged rows left shows as a point off it
    cam = thesis_camera(pixel_stride=8).replace(sigma_px=0.0, dropout=0.0, noise_floor_mm=0.5, correlated_noise_mm=0.3)
    view = render_truth(cam, truth, board_pose(truth, 600.0))
    model = _FlagEveryFifth(cam.model)
    acq = acquire(cam, view, model, seed=7)
    kept = np.ones(view.v.size, dtype=bool)
    kept[::5] = False
    assert acq.counts["n_flagged"] == view.v.size - kept.sum()
    assert acq.points_mm.shape == (kept.sum(), 3)
    exact = np.asarray(cam.model.to_metric(view.x_px, view.y_px, view.v))[kept]
    dirs = view.ray_dirs[kept]
    moved = acq.points_mm - exact
    along = np.einsum("ij,ij->i", moved, dirs)
    across = np.linalg.norm(moved - along[:, None] * dirs, axis=1)
    assert np.std(along) > 0.3  # the noise is there (0.5 mm floor + 0.3 mm correlated field)
    assert np.max(across) < 1e-9 * (1 + np.max(np.abs(exact)))  # and only along each point's ray: rounding
