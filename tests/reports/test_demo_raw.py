"""``plenometry demo --fidelity raw``: the switch, its configuration and the report's note."""

from __future__ import annotations

import pytest

from reports.workflows import DemoConfig


def test_fidelity_round_trips_through_the_demo_toml_and_bad_values_are_named(tmp_path):
    cfg = DemoConfig.quick(fidelity="raw")
    back = DemoConfig.from_toml(cfg.to_toml(tmp_path / "demo.toml"))
    assert back.fidelity == "raw" and back == cfg
    with pytest.raises(ValueError, match="fidelity: expected analytic or raw"):
        DemoConfig(fidelity="exact").validate()
    (tmp_path / "bad.toml").write_text('[demo]\nfidelity = "exact"\n')
    with pytest.raises(ValueError, match=r"\[demo\] fidelity: expected one of"):
        DemoConfig.from_toml(tmp_path / "bad.toml")


def test_the_raw_note_states_the_chosen_inputs_and_what_is_fitted():
    from reports.workflows.demo_raw import raw_fidelity_note

    note = raw_fidelity_note(3, "calibrated")
    assert "Fidelity: raw" in note and "2.5 mm features" in note and "prediction" in note
    assert "(fitted)" in note  # the calibrated mode brings the thesis scene's fitted calibration noise
    assert "(fitted)" not in raw_fidelity_note(3, "true")


def test_demo_cli_refuses_an_unknown_fidelity_before_any_work(tmp_path, run_cli):
    r = run_cli("demo", "--fidelity", "exact", "--quick", "--out", tmp_path / "o", "--quiet")
    assert r.code == 2 and "fidelity" in r.err and "Traceback" not in r.err
    assert not (tmp_path / "o").exists()
