"""Run configurations as TOML: ``[demo]`` (DemoConfig) and ``[simulate]`` (SimulateSettings)."""

from __future__ import annotations

import json
import re
import tomllib

import pytest

from reports.workflows import DemoConfig, RunConfigError, SimulateSettings, effective_demo_config


def _documented_keys(text: str) -> dict[str, bool]:
    """key -> whether the line right above its (possibly commented-out) assignment is a comment."""
    lines = text.splitlines()
    out = {}
    for i, line in enumerate(lines):
        m = re.match(r"^#? ?([a-z_0-9]+) = ", line)
        if m:
            out[m.group(1)] = (
                i > 0 and lines[i - 1].startswith("# ") and not re.match(r"^# [a-z_0-9]+ = ", lines[i - 1])
            )
    return out


# ----------------------------------------------------------------------------- DemoConfig
def test_demo_config_round_trip_default_and_changed(tmp_path):
    for k, config in enumerate(
        [
            DemoConfig(),
            DemoConfig.quick(),
            DemoConfig(
                distances_mm=(400.0, 600.0, 800.0),
                acquisitions=7,
                methods=("cad",),
                seed=5,
                pixel_stride=2,
                workers=3,
                calibration="true",
                scene={
                    "sigma_px": 0.03,
                    "calibration_terms": "auto",
                    "calibration_sigma_px": {450.0: 0.1, 900.0: 0.5},
                    "calibration_poses": 4,
                },
            ),
        ]
    ):
        path = config.to_toml(tmp_path / f"demo{k}.toml")
        assert DemoConfig.from_toml(path) == config


def test_demo_config_file_documents_every_key(tmp_path):
    from plenoptic.simulate import THESIS_SCENE

    text = DemoConfig(scene={"dropout": 0.2}).to_toml(tmp_path / "d.toml").read_text()
    keys = _documented_keys(text)
    fields = set(DemoConfig.__dataclass_fields__) - {"scene"}
    scene_keys = set(THESIS_SCENE) - {"distances_mm", "acquisitions"}
    assert fields | scene_keys <= set(keys)
    assert all(keys[k] for k in fields | scene_keys), {k for k in fields | scene_keys if not keys[k]}
    data = tomllib.loads(text)
    assert data["demo"]["scene"] == {"dropout": 0.2}  # only the overrides are live values
    assert "workers" not in data["demo"]  # None (one per core) is a commented-out example


@pytest.mark.parametrize(
    "snippet, key", [("bogus_key = 1\n", "bogus_key"), ("\n[demo.scene]\nsigma_pix = 0.1\n", "sigma_pix")]
)
def test_demo_config_unknown_key_is_named(tmp_path, snippet, key):
    path = tmp_path / "d.toml"
    path.write_text("[demo]\nacquisitions = 2\n" + snippet)
    with pytest.raises(RunConfigError, match=key) as exc:
        DemoConfig.from_toml(path)
    assert "known keys" in str(exc.value) and ("acquisitions" in str(exc.value) or "sigma_px" in str(exc.value))


def test_demo_config_bad_value_is_named(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text("[demo]\nacquisitions = 0\n")
    with pytest.raises(ValueError, match="acquisitions"):
        DemoConfig.from_toml(path)
    path.write_text('[demo]\ncalibration = "maybe"\n')
    with pytest.raises(ValueError, match="calibration"):
        DemoConfig.from_toml(path)


def test_demo_config_refuses_to_overwrite(tmp_path):
    path = DemoConfig().to_toml(tmp_path / "d.toml")
    with pytest.raises(FileExistsError):
        DemoConfig(acquisitions=2).to_toml(path)
    assert DemoConfig.from_toml(path).acquisitions == 30  # untouched
    DemoConfig(acquisitions=2).to_toml(path, overwrite=True)
    assert DemoConfig.from_toml(path).acquisitions == 2


def test_effective_demo_config_layers(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text("[demo]\nacquisitions = 2\nseed = 9\n[demo.scene]\nsigma_px = 0.05\n")
    assert effective_demo_config() == DemoConfig()
    assert effective_demo_config(quick=True) == DemoConfig.quick()
    c = effective_demo_config(path)
    assert (c.acquisitions, c.seed, c.pixel_stride, c.scene) == (2, 9, 1, {"sigma_px": 0.05})
    c = effective_demo_config(path, given={"seed": 3, "scene": {"calibration_terms": "auto"}})
    assert (c.acquisitions, c.seed, c.scene) == (2, 3, {"sigma_px": 0.05, "calibration_terms": "auto"})
    # --quick is an explicit flag: over the spec; --acquisitions over --quick
    assert effective_demo_config(path, quick=True).acquisitions == 3
    assert effective_demo_config(path, quick=True, given={"acquisitions": 5}).acquisitions == 5


def test_demo_cli_write_spec_then_spec_is_honoured(tmp_path, run_cli):
    a = tmp_path / "a.toml"
    r = run_cli("demo", "--quick", "--seed", "11", "--write-spec", str(a))
    assert r.code == 0, r
    assert DemoConfig.from_toml(a) == DemoConfig.quick(seed=11)
    text = a.read_text().replace("acquisitions = 3", "acquisitions = 2")
    assert text != a.read_text()
    a.write_text(text)
    # --write-spec after --spec shows what the CLI would run: the file's acquisitions and seed,
    # the explicit flag's calibration terms, the defaults the file does not override
    b = tmp_path / "b.toml"
    r = run_cli("demo", "--spec", str(a), "--calibration-terms", "auto", "--write-spec", str(b))
    assert r.code == 0, r
    got = DemoConfig.from_toml(b)
    assert got == DemoConfig(acquisitions=2, pixel_stride=3, seed=11, scene={"calibration_terms": "auto"})
    # an explicit flag wins over the file, a default-valued flag does not
    r = run_cli("demo", "--spec", str(a), "--seed", "2021", "--write-spec", str(b), "--overwrite")
    assert r.code == 0, r
    assert DemoConfig.from_toml(b).seed == 2021 and DemoConfig.from_toml(b).acquisitions == 2
    r = run_cli("demo", "--spec", str(a), "--write-spec", str(b))
    assert r.code == 2 and "exists" in r.err
    r = run_cli("demo", "--spec", str(a), "--write-spec", str(a), "--overwrite")
    assert r.code == 2 and "input" in r.err


def test_demo_cli_spec_unknown_key_is_a_clean_error(tmp_path, run_cli):
    a = tmp_path / "a.toml"
    a.write_text("[demo]\nacquisition = 2\n")
    r = run_cli("demo", "--spec", str(a), "--write-spec", str(tmp_path / "b.toml"))
    assert r.code == 2 and "acquisition" in r.err and "Traceback" not in r.err


# ----------------------------------------------------------------------------- simulate
def test_simulate_settings_round_trip_and_docs(tmp_path):
    s = SimulateSettings(
        distance_mm=600.0,
        count=4,
        sigma_px=0.0,
        dropout=0.0,
        calibration="perturbed",
        calibration_terms="d1,dd",
        perturb="focal_length_mm=0.02",
        tilt_x_deg=1.5,
        pixel_stride=4,
        prefix="x",
        seed=3,
        board=str(tmp_path / "board.toml"),
    )
    path = s.to_toml(tmp_path / "s.toml")
    assert SimulateSettings.from_toml(path) == s
    assert SimulateSettings.from_toml(SimulateSettings().to_toml(tmp_path / "d.toml")) == SimulateSettings()
    keys = _documented_keys(path.read_text())
    assert set(keys) == set(SimulateSettings.__dataclass_fields__) and all(keys.values())
    with pytest.raises(FileExistsError):
        s.to_toml(path)


def test_simulate_settings_unknown_key_and_relative_paths(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[simulate]\ndistance_mm = 450\nboard = "b.toml"\n')
    s = SimulateSettings.from_toml(path)
    assert s.distance_mm == 450.0 and s.board == str(tmp_path / "b.toml")
    path.write_text("[simulate]\ndistance = 450\n")
    with pytest.raises(RunConfigError, match=r"'distance'.*known keys.*distance_mm"):
        SimulateSettings.from_toml(path)


def test_simulate_cli_spec_is_honoured(tmp_path, run_cli):
    spec = tmp_path / "s.toml"
    r = run_cli("simulate", "--distance-mm", "450", "--sigma-px", "0", "--dropout", "0", "--write-spec", str(spec))
    assert r.code == 0, r
    assert SimulateSettings.from_toml(spec) == SimulateSettings(distance_mm=450.0, sigma_px=0.0, dropout=0.0)
    text = spec.read_text().replace("pixel_stride = 1", "pixel_stride = 8").replace('prefix = "acq"', 'prefix = "spec"')
    spec.write_text(text)
    out = tmp_path / "out"
    # the file's pixel stride and prefix; the explicit --seed over the file's
    r = run_cli("simulate", "--spec", str(spec), "--out", str(out), "--seed", "4", "--quiet")
    assert r.code == 0, r
    assert sorted(p.name for p in out.glob("*.pcd")) == ["spec_001.pcd"]
    manifest = json.loads((out / "manifest.json").read_text())
    blob = json.dumps(manifest)
    assert '"pixel_stride": 8' in blob and '"seed": 4' in blob
    r = run_cli("simulate", "--out", str(out))
    assert r.code == 2 and "--distance-mm" in r.err


# ----------------------------------------------------------------------------- the demo's MPE
def test_demo_mpe_names_only_the_acceptance_figures_metrology_knows():
    from metrology.compare import FIGURES
    from reports.workflows.demo_config import ACCEPTANCE_FIGURES, DEMO_MPE_MM

    assert ACCEPTANCE_FIGURES == FIGURES
    assert set(DEMO_MPE_MM) <= set(FIGURES) and DemoConfig().mpe_mm == DEMO_MPE_MM


@pytest.mark.parametrize("mpe", [None, 1.5, {"probing_size": 0.5, "step_height": 1.0}])
def test_demo_mpe_round_trips_through_the_toml_file(tmp_path, mpe):
    config = DemoConfig(mpe_mm=mpe)
    path = config.to_toml(tmp_path / "d.toml")
    assert DemoConfig.from_toml(path).mpe_mm == mpe


@pytest.mark.parametrize(
    "line, key",
    [
        ("mpe_mm = -1.0", "mpe_mm"),
        ("mpe_mm = { flatnes = 2.0 }", "flatnes"),
        ('mpe_mm = { probing_size = "2" }', "probing_size"),
    ],
)
def test_demo_mpe_bad_value_is_named(tmp_path, line, key):
    path = tmp_path / "d.toml"
    path.write_text(f"[demo]\n{line}\n")
    with pytest.raises(RunConfigError, match=key):
        DemoConfig.from_toml(path)
    with pytest.raises(ValueError, match="mpe_mm"):
        DemoConfig(mpe_mm={"probing_size": 0.0}).validate()
