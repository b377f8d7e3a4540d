"""The uncertainty wiring: covariance sidecar, the camera callback, assess with a budget."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from plenoptic import default_camera
from reports.workflows import SimulateSettings, assess_batch, simulate
from reports.workflows.uncertainty import (
    calibration_input,
    covariance_path,
    read_covariance,
    write_covariance,
)


def test_covariance_sidecar_round_trip(tmp_path):
    params = pd.DataFrame({"parameter": ["focal_length_mm", "d1"], "value": [25.03, 1.4e-4], "unit": ["mm", "1/mm"]})
    cov = np.array([[1.6e-3, -2.0e-9], [-2.0e-9, 8.1e-11]])
    path = write_covariance(covariance_path(tmp_path / "camera.toml"), params, cov)
    assert path.name == "camera.covariance.csv"
    names, values, back = read_covariance(path)
    assert names == ("focal_length_mm", "d1")
    np.testing.assert_array_equal(values, params["value"].to_numpy())  # written with 17 digits
    np.testing.assert_array_equal(back, cov)
    with pytest.raises(FileExistsError):
        write_covariance(path, params, cov)


def test_calibration_callback_reproduces_the_cloud_at_the_estimate():
    model = default_camera()
    rng = np.random.default_rng(0)
    x_px = rng.uniform(200, 1800, 3000)
    y_px = rng.uniform(200, 1800, 3000)
    v = rng.uniform(2.5, 4.0, 3000)
    pts = model.to_metric(x_px, y_px, v)
    labels = np.where(np.arange(3000) % 3 == 0, -2, np.arange(3000) % 4)
    names = ("focal_length_mm", "mla_sensor_distance_mm")
    theta = np.array([model.focal_length_mm, model.mla_sensor_distance_mm])
    cal = calibration_input(model, names, theta, np.diag([1e-3, 1e-8]), pts, labels, max_points_per_face=100)
    back = cal.points_from_parameters(theta)
    keep = np.isin(np.arange(3000), np.flatnonzero(np.isin(labels, np.unique(cal.labels))))
    assert back.shape == (cal.labels.size, 3) and keep.any()
    # the subsample's points at θ̂ are the cloud's own (sensor round trip to < 1 nm)
    d = np.linalg.norm(back[:, None, :] - pts[None, :, :], axis=2).min(axis=1)
    assert d.max() < 1e-6
    moved = cal.points_from_parameters(theta * [1.001, 1.0])  # a longer focal length moves the points
    assert np.abs(moved - back).max() > 1e-3


def test_calibration_callback_refuses_unknown_parameters():
    with pytest.raises(ValueError, match="not fields"):
        calibration_input(default_camera(), ("no_such_mm",), [1.0], [[1.0]], np.zeros((10, 3)), np.zeros(10, dtype=int))


@pytest.fixture(scope="module")
def noisy_export(tmp_path_factory):
    out = tmp_path_factory.mktemp("unc") / "exports"
    simulate(SimulateSettings(distance_mm=450.0, pixel_stride=8, seed=5, count=2), out)
    return out


def test_assess_with_budget_adds_the_columns(noisy_export, tmp_path):
    res = assess_batch(
        [str(noisy_export / "*.pcd")], tmp_path / "a", method="tls", workers=1, minimum_zone=False, report=False
    )
    faces = pd.read_csv(res.path)
    ok = faces[faces["status"] == "ok"]
    for col in ("u_mm", "U_mm", "En", "u_noise_mm", "u_registration_mm", "n_eff"):
        assert ok[col].notna().all(), col
    np.testing.assert_allclose(ok["U_mm"], 2 * ok["u_mm"])
    assert (ok["u_calibration_mm"] == 0).all()  # no camera covariance given: the term is left out
    assert (ok["n_eff"] < ok["n"]).all()  # the simulated noise is correlated over a micro lens
    run = pd.read_csv(tmp_path / "a" / "tables" / "uncertainty_run.csv")
    assert set(run["face"]) == set(ok["face"]) and (run["n_acquisitions"] == 2).all()


def test_a_run_fits_its_noise_correlation_once_pooled_over_its_acquisitions(noisy_export):
    from metrology import acquisition_budget, assess_files, read_cloud
    from metrology.uncertainty import label_index, noise_sample, pooled_correlation
    from reports.workflows.uncertainty import face_labels, run_uncertainty
    from targets import board_truth

    truth = board_truth()
    batch = assess_files([str(noisy_export / "*.pcd")], truth, methods="tls", workers=1)
    unc = run_uncertainty(batch, truth, mode="none", rng=0)
    assert any("pooled over its first 2 budgeted acquisition(s)" in n for n in unc.notes)
    faces_ids = truth.faces["face"].astype(str).tolist()

    def inputs(i):  # acquisition i as run_uncertainty reads it
        r = batch.acquisitions.iloc[i]
        pts = read_cloud(r.path).points_mm
        pts = pts[np.isfinite(pts).all(axis=1)]
        pose = batch.board_from_camera(r.acquisition, r.method)
        diag = {k[5:]: r[k] for k in batch.acquisitions.columns if k.startswith("diag_")}
        return r.acquisition, pts, pose, label_index(face_labels(pts, truth, pose, diag))

    acqs = [inputs(i) for i in range(2)]
    pooled = pooled_correlation([noise_sample(p, lab, pose, rng=i) for i, (_, p, pose, lab) in enumerate(acqs)], 49)
    own = []
    for i, (name, pts, pose, labels) in enumerate(acqs):
        f = batch.faces[batch.faces["acquisition"] == name].set_index("face").reindex(faces_ids)

        def budget(correlation, pts=pts, pose=pose, labels=labels, f=f, i=i):  # rng + i, as the run
            return acquisition_budget(
                pts,
                labels,
                faces_ids,
                truth.faces["height_mm"],
                pose,
                plate_top_z_mm=float(truth.plate_top_z_mm),
                mode="none",
                height_mm=f["mean_mm"].to_numpy(),
                correlation=correlation,
                rng=i,
            )

        run = unc.faces[unc.faces["acquisition"] == name].set_index("face").reindex(faces_ids)
        ok = (run["status"] == "ok").to_numpy()
        # every acquisition of the run is budgeted with the one pooled model, not its own variogram
        np.testing.assert_allclose(run["u_noise_mm"][ok], budget(pooled).faces["u_noise_mm"][ok], rtol=1e-12)
        alone = budget(None)
        assert np.abs(alone.faces["u_noise_mm"][ok].to_numpy() - run["u_noise_mm"][ok].to_numpy()).max() > 1e-9
        own.append(alone.correlation)
    # the pooled fit has the pairs of both acquisitions
    assert pooled.n_pairs > max(c.n_pairs for c in own)


def test_assess_refuses_an_unknown_uncertainty_mode_before_work(noisy_export, tmp_path):
    with pytest.raises(ValueError, match="--uncertainty"):
        assess_batch([str(noisy_export / "*.pcd")], tmp_path / "b", uncertainty="exact", workers=1)
    assert not (tmp_path / "b").exists()


@pytest.fixture(scope="module")
def camera_with_covariance(tmp_path_factory):
    """The simulated export's camera as a camera file with a stated (not fitted) covariance."""
    from plenoptic import ParameterCovariance
    from reports.workflows.simulate import simulated_camera

    model = simulated_camera(SimulateSettings(distance_mm=450.0, pixel_stride=8, seed=5, count=2)).model
    names = ("focal_length_mm", "mla_sensor_distance_mm")
    values = np.array([model.focal_length_mm, model.mla_sensor_distance_mm])
    # u(f) = 0.02 mm, u(B) = 0.2 µm, correlation 0.5: of the order circle-grid calibrations give
    cov = np.array([[4e-4, 0.5 * 0.02 * 2e-4], [0.5 * 0.02 * 2e-4, 4e-8]])
    path = tmp_path_factory.mktemp("cam") / "camera.toml"
    model.to_toml(path, covariance=ParameterCovariance(names, values, cov, ("mm", "mm")))
    return path


@pytest.mark.parametrize("mode", ["gum", "mc", "none"])
def test_cli_assess_uncertainty_modes_write_columns_table_and_figure(
    mode, noisy_export, camera_with_covariance, tmp_path, run_cli
):
    out = tmp_path / mode
    r = run_cli(
        "assess", str(noisy_export / "acq_001.pcd"), "--out", str(out), "--method", "tls",
        "--uncertainty", mode, "--camera", str(camera_with_covariance), "--workers", "1", "--no-minimum-zone",
    )  # fmt: skip
    assert r.code == 0, r
    faces = pd.read_csv(next(out.glob("**/faces.csv")))
    ok = faces[faces["status"] == "ok"]
    budget = out / "tables" / "uncertainty_budget.csv"
    if mode == "none":
        assert "u_mm" not in faces.columns and not budget.exists()
        return
    for col in ("u_mm", "U_mm", "En", "u_calibration_mm", "u_noise_mm"):
        assert ok[col].notna().all(), col
    assert (ok["u_calibration_mm"] > 0).all()  # the camera file's covariance enters the budget
    np.testing.assert_allclose(ok["En"], ok["error_mm"] / np.hypot(ok["U_mm"], ok["U_ref_mm"]), rtol=1e-9)
    table = pd.read_csv(budget)
    assert set(table["term"]) == {"calibration", "noise", "registration", "artefact"}
    shares = table.groupby("face")["share"].sum()
    np.testing.assert_allclose(shares[shares.notna()], 1.0, atol=1e-9)  # the shares of u_error² add up
    assert list(out.glob("figures/*uncertainty*.png")) or list(out.glob("figures/*budget*.png"))
    gum_vs_mc = out / "tables" / "uncertainty_gum_vs_mc.csv"
    assert gum_vs_mc.exists() == (mode == "mc")  # the GUM-S1 §8 check only where Monte Carlo ran


def test_the_budget_reads_each_cloud_once_for_all_its_methods(noisy_export, monkeypatch):
    import metrology
    from metrology import assess_files
    from reports.workflows.uncertainty import run_uncertainty
    from targets import board_truth

    truth = board_truth()
    batch = assess_files([str(noisy_export / "*.pcd")], truth, methods=("tls", "height_lsq"), workers=1)
    assert len(batch.acquisitions) == 4  # 2 files x 2 methods
    reads = []
    real = metrology.read_cloud
    monkeypatch.setattr(metrology, "read_cloud", lambda path, **kw: reads.append(str(path)) or real(path, **kw))
    unc = run_uncertainty(batch, truth, mode="none", rng=0)
    # one read per file (it was one per acquisition x method row: twice each here, five times in the demo)
    assert sorted(reads) == sorted(set(batch.acquisitions["path"].astype(str)))
    assert set(zip(unc.faces["acquisition"], unc.faces["method"])) == set(
        zip(batch.acquisitions["acquisition"], batch.acquisitions["method"])
    )


def test_a_cloud_rewritten_since_its_assessment_is_not_budgeted(noisy_export, tmp_path):
    import shutil

    from metrology import assess_files
    from reports.workflows.uncertainty import run_uncertainty
    from targets import board_truth

    files = sorted(noisy_export.glob("*.pcd"))
    for f in files:
        shutil.copy(f, tmp_path / f.name)
    truth = board_truth()
    batch = assess_files(sorted(tmp_path.glob("*.pcd")), truth, methods="tls", workers=1)
    changed = tmp_path / files[1].name
    shutil.copy(files[0], changed)  # still a readable cloud, but not the one assessed
    unc = run_uncertainty(batch, truth, mode="none", rng=0)
    budgeted = set(unc.faces["acquisition"])
    first, second = batch.acquisitions["acquisition"].tolist()
    assert first in budgeted and second not in budgeted
    assert any(str(changed) in n and "changed since it was assessed" in n for n in unc.notes)
