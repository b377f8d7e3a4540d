"""The report's calibration residuals, the depth of field of the camera used, E_n per face and the kept MPE."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from reports.content import RunTables, load_run
from reports.sections.depth_of_field import depth_of_field_section, dof_table, plenoptic_range
from reports.sections.distance import calibration_residuals, residual_summary
from reports.sections.uncertainty import en_map, en_panels


# ----------------------------------------------------------------------------- calibration residuals
@pytest.fixture(scope="module")
def residuals():
    from plenoptic import THESIS_SCENE, camera_calibration, thesis_camera
    from reports.workflows.demo import calibration_residuals_table

    cam = thesis_camera(THESIS_SCENE)
    cals = {
        d: camera_calibration(cam, distance_mm=d, n_poses=4, sigma_px=0.3, terms="none", rng=k)
        for k, d in enumerate((450.0, 750.0))
    }
    return cam, cals, calibration_residuals_table(cals)


def test_residual_table_is_the_calibrations_own_per_dot_residuals(residuals):
    cam, cals, res = residuals
    assert list(res.columns[:5]) == ["distance_mm", "pose", "point", "x_px", "y_px"]
    for d, cal in cals.items():
        g = res[res["distance_mm"] == d]
        # the Raytrix figure the calibration reports is the mean of these residuals (seed 001 §3.3)
        assert g["residual_mm"].mean() == pytest.approx(cal.quality["mean_distance_mm"], rel=1e-12)
        assert len(g) == cal.parameters["n_observations"]
    norm = np.sqrt(res["dx_mm"] ** 2 + res["dy_mm"] ** 2 + res["dz_mm"] ** 2)
    np.testing.assert_allclose(res["residual_mm"], norm, rtol=1e-12)  # the Euclidean norm of the vector
    w, h = cam.model.sensor_size_px
    assert res["x_px"].between(-0.5, w - 0.5).all() and res["y_px"].between(-0.5, h - 0.5).all()  # seen on the sensor


def test_residual_summary_rms_by_first_principles():
    res = pd.DataFrame(
        {
            "distance_mm": [450.0] * 4,
            "pose": [0, 0, 1, 1],
            "x_px": [0.0, 1.0, 0.0, 1.0],
            "y_px": [0.0, 0.0, 1.0, 1.0],
            "dx_mm": [0.0, 0.0, 0.0, 0.0],
            "dy_mm": [0.0, 0.0, 0.0, 0.0],
            "dz_mm": [3.0, -3.0, 1.0, 1.0],
            "residual_mm": [3.0, 3.0, 1.0, 1.0],
        }
    )
    s = residual_summary(res).iloc[0]
    assert (s.n_dots, s.n_poses) == (4, 2)
    assert s.rms_residual_mm == pytest.approx(np.sqrt(5.0)) and s.rms_dx_mm == 0.0  # sqrt((9+9+1+1)/4)
    assert s.worst_pose_rms_mm == pytest.approx(3.0)


def test_calibration_slot_shows_the_residual_plot_from_the_table_alone(residuals, tmp_path):
    _, _, res = residuals
    run = RunTables(root=tmp_path, faces=pd.DataFrame(), summary=pd.DataFrame(), tables={"calibration_residuals": res})
    (block,) = calibration_residuals(run)
    assert block.slot == "calibration" and block.figures[0].name == "calibration_residuals"
    assert "450 mm" in block.finding and "750 mm" in block.finding
    fig = block.figures[0].source()
    assert len(fig.axes) == 4  # two quiver panels, the per-pose bars, the dz colour bar
    assert calibration_residuals(RunTables(root=tmp_path, faces=pd.DataFrame(), summary=pd.DataFrame())) == []


# ----------------------------------------------------------------------------- depth of field
def _camera(f_number=2.0):
    from plenoptic import THESIS_SCENE, thesis_camera

    cam = thesis_camera(THESIS_SCENE)
    return json.loads(json.dumps(cam.replace(model=cam.model.replace(f_number=f_number)).to_dict()))


def test_dof_limits_are_where_the_blur_equals_the_circle_of_confusion():
    from plenoptic import circle_of_confusion_mm

    cam = _camera()
    t = dof_table(cam, [450.0, 750.0])
    assert set(t["coc"]) == {"one pixel", "one micro lens"}
    assert t.loc[t["coc"] == "one micro lens", "coc_mm"].iloc[0] == pytest.approx(23 * 0.012)
    for r in t.itertuples():
        # an independent route: the blur of an object at a limit, the lens focused at the distance (eq. 1 of 002)
        for limit in (r.near_mm, r.far_mm):
            assert circle_of_confusion_mm(25.0, 2.0, r.distance_mm, limit) == pytest.approx(r.coc_mm, rel=1e-9)
        assert r.near_mm < r.distance_mm < r.far_mm and r.dof_mm == pytest.approx(r.far_mm - r.near_mm)
        assert r.hyperfocal_mm == pytest.approx(25.0**2 / (2.0 * r.coc_mm) + 25.0)
    # a wider aperture gives a shallower depth of field
    assert (dof_table(_camera(1.4), [450.0])["dof_mm"].to_numpy() < t[t.distance_mm == 450]["dof_mm"].to_numpy()).all()


def test_plenoptic_range_ends_where_the_virtual_depth_reaches_its_minimum():
    far, v = plenoptic_range(_camera(), [450.0, 750.0])
    _, v_far = plenoptic_range(_camera(), [far])
    assert v_far[0] == pytest.approx(2.0, abs=1e-9) and far == pytest.approx(999.36, abs=0.01)
    assert v[0] > v[1] > 2.0  # nearer: larger virtual depth


def test_no_f_number_is_said_not_hidden(tmp_path):
    cam = _camera()
    del cam["model"]["f_number"]  # an older run's camera record
    assert dof_table(cam, [450.0]) is None
    run = RunTables(
        root=tmp_path, faces=pd.DataFrame(), summary=pd.DataFrame(), manifest={"parameters": {"camera": cam}}
    )
    (block,) = depth_of_field_section(run, [450.0])
    assert "no main-lens f-number" in block.text and not block.tables
    assert depth_of_field_section(RunTables(root=tmp_path, faces=pd.DataFrame(), summary=pd.DataFrame()), [450.0]) == []


def test_dof_block_names_where_the_f_number_comes_from(tmp_path):
    params = {"camera": _camera(), "f_number_source": "ASSUMED: for the test"}
    run = RunTables(root=tmp_path, faces=pd.DataFrame(), summary=pd.DataFrame(), manifest={"parameters": params})
    (block,) = depth_of_field_section(run, [450.0, 750.0])
    assert "ASSUMED: for the test" in block.text and "999.4 mm" in block.text
    assert len(block.tables[0].data) == 4  # two circles of confusion × two distances


# ----------------------------------------------------------------------------- E_n per face
def _unc(values):
    faces = [f"r{i}c{j}" for i in range(2) for j in range(2)]
    return pd.DataFrame(
        {
            "distance_mm": [450.0] * 4 + [750.0] * 4,
            "method": "cad",
            "face": faces * 2,
            "En": values,
        }
    )


def test_en_panels_one_per_distance_on_the_board_grid():
    from reports.charts import board_grid

    panels = en_panels(_unc([0.5, -2.0, 1.0, 3.0, 0.0, 0.1, -0.2, 0.3]))
    assert [t for t, _ in panels] == ["450 mm · cad", "750 mm · cad"]
    g = board_grid(panels[0][1]["face"].tolist(), panels[0][1]["En"].tolist())
    assert g[0, 1] == -2.0 and g[1, 1] == 3.0


def test_en_map_flags_exactly_the_faces_beyond_one():
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    (block,) = en_map(_unc([0.5, -2.0, 1.0, 3.0, 0.0, 0.1, -0.2, 1.5]))
    assert block.finding.startswith("3 of 8 face means have |E_n| > 1")  # |E_n| = 1 is consistent
    fig = block.figures[0].source()
    frames = [sum(isinstance(p, Rectangle) for p in ax.patches) for ax in fig.axes[:2]]
    assert frames == [2, 1]
    im = fig.axes[0].images[0]
    lo, hi = im.norm.vmin, im.norm.vmax
    assert lo == -hi == -3.0  # symmetric about 0, one scale for every panel
    plt.close(fig)
    assert en_map(_unc([0.0] * 8).drop(columns="En")) == []


# ----------------------------------------------------------------------------- the MPE a run was reported with
def test_the_mpe_and_its_label_are_kept_for_the_rebuild(tmp_path):
    from reports.report import write_report
    from targets import board_truth
    from tests.reports.test_report import synthetic_faces

    mpe = {"probing_size": 2.0, "step_height": 3.0}
    faces = synthetic_faces(board_truth())
    write_report(tmp_path, faces, mpe_mm=mpe, mpe_note="MPE: an example for the test")
    report = json.loads((tmp_path / "manifest.json").read_text())["report"]
    assert report["mpe_mm"] == mpe and report["mpe_note"] == "MPE: an example for the test"
    run = load_run(tmp_path)
    assert run.mpe_mm == mpe and run.mpe_note == "MPE: an example for the test"
    html = (tmp_path / "report.html").read_text()
    assert 'id="verdict"' in html and "MPE: an example for the test" in html and "No verdict" not in html
    given = load_run(tmp_path, mpe_mm=1.0)  # an MPE given at rebuild replaces the run's, and its label
    assert given.mpe_mm == 1.0 and given.mpe_note == ""


def test_u_of_a_face_height_judges_only_the_height_figure(tmp_path):
    from reports.sections.first_screen import first_screen

    rows = [
        {
            "acquisition": f"a{k}",
            "method": "cad",
            "face": f"r0c{j}",
            "n": 100,
            "mean_mm": 3.0 + 0.9 * j,
            "std_mm": 0.1,
            "truth_mm": 3.0,
            "error_mm": 0.9 * j,
            "flatness_mm": 0.9,
            "distance_mm": 450.0,
            "status": "ok",
        }
        for k in range(2)
        for j in range(2)
    ]
    u = pd.DataFrame({"distance_mm": [450.0], "method": ["cad"], "U_mm": [0.2]})
    run = RunTables(
        root=tmp_path,
        faces=pd.DataFrame(rows),
        summary=pd.DataFrame({"distance_mm": [450.0], "method": ["cad"], "mean_abs_error_mm": [0.45]}),
        tables={"uncertainty_summary": u},
        mpe_mm=1.0,
    )
    first = first_screen(run)
    v = {r["figure"]: r for r in first["verdict"]}
    assert v["probing size"]["U_mm"] == 0.2 and v["probing size"]["decision"] == "in the uncertainty zone"
    assert np.isnan(v["flatness"]["U_mm"]) and v["flatness"]["decision"] == "pass"  # 0.9 <= 1, no U of its own
    assert first["verdict_has_u"]


# ----------------------------------------------------------------------------- E_n on the 3-D board
def test_each_top_face_is_found_on_the_cad_mesh_with_its_own_area():
    from reports.render import top_face_of_triangle
    from targets import board_truth

    truth = board_truth()
    tri_face = top_face_of_triangle(truth)
    p = truth.vertices_mm[truth.triangles]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    per_face = np.bincount(tri_face[tri_face >= 0], weights=area[tri_face >= 0], minlength=len(truth.faces))
    np.testing.assert_allclose(per_face, truth.faces["area_mm2"], rtol=1e-12)  # every top, nothing else
    assert np.allclose(p[tri_face >= 0][:, :, 2].mean(axis=1), truth.faces["z_mm"].to_numpy()[tri_face[tri_face >= 0]])


@pytest.mark.slow
def test_faces_coloured_by_en_in_3d_render_or_fall_back(tmp_path):
    from reports.render import render_face_values
    from targets import board_truth

    truth = board_truth()
    panels = en_panels(_unc([0.5, -2.0, 1.0, 3.0, 0.0, 0.1, -0.2, 1.5]))
    png, how = render_face_values(truth, panels)
    if png is None:  # no off-screen GL here: a reason, and the heat map stays the report's E_n figure
        assert how.startswith("pyvista")
        return
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and how.startswith("pyvista")
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "en_faces_3d.png").write_bytes(png)
    run = RunTables(root=tmp_path, faces=pd.DataFrame(), summary=pd.DataFrame())
    (block,) = en_map(_unc([0.5, -2.0, 1.0, 3.0, 0.0, 0.1, -0.2, 1.5]), run)
    assert [f.name for f in block.figures] == ["en_map", "en_faces_3d"]


@pytest.mark.parametrize("x, step", [(0.27, 0.2), (0.5, 0.5), (1.0, 1.0), (9.99, 5.0), (0.0012, 0.001), (0.0, 1.0)])
def test_scale_bar_length_is_a_round_number_not_above_the_value(x, step):
    from reports.charts import nice_step

    assert nice_step(x) == pytest.approx(step, rel=1e-12)
