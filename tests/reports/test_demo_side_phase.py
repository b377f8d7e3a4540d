"""The demo's side phase (budget, comparison, re-calibrated runs side by side) gives what the serial order gives."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from reports.workflows import demo as demo_mod


class _Captured(Exception):
    """Raised once the side phase's inputs are captured: the rest of the demo is not needed."""


@pytest.mark.slow
def test_side_phase_on_workers_equals_the_serial_one(tmp_path, monkeypatch):
    captured = {}
    real = demo_mod._side_phase

    def capture(*args):
        captured["args"] = args
        raise _Captured

    monkeypatch.setattr(demo_mod, "_side_phase", capture)
    with pytest.raises(_Captured):
        demo_mod.run_demo(tmp_path / "out", demo_mod.DemoConfig.quick(workers=1), via="direct")
    batch, sim, camera, truth, sc, config, _ = captured["args"]
    stages = []
    sides = {}
    for workers in (1, 2):
        # two re-calibrated runs (none in --quick), so that part is computed in a worker too
        cfg = dataclasses.replace(config, workers=workers, recalibrated_runs=2)
        sides[workers] = real(
            batch, sim, camera, truth, sc, cfg, lambda s, d, n, w=workers: stages.append((w, s, d, n))
        )
    serial, side = sides[1], sides[2]
    assert set(serial.comparison_tables) == set(side.comparison_tables) == {
        "comparison_pairwise", "comparison_prediction", "validity_mixed_model", "validity_friedman",
    }  # fmt: skip
    for name, table in serial.comparison_tables.items():
        pd.testing.assert_frame_equal(side.comparison_tables[name], table, check_exact=True)
    assert side.comparison_notes == serial.comparison_notes and serial.comparison_notes
    for name, table in serial.recal["tables"].items():
        pd.testing.assert_frame_equal(side.recal["tables"][name], table, check_exact=True)
    assert side.recal["notes"] == serial.recal["notes"]
    pd.testing.assert_frame_equal(side.unc.run, serial.unc.run, check_exact=True)
    assert (side.en_png is None) == (serial.en_png is None)  # the E_n render ran in both (or GL is missing in both)
    np.testing.assert_array_equal(side.deviation["deviation_mm"], serial.deviation["deviation_mm"])
    # both report the re-calibrated runs' start and end, in that order
    for workers in (1, 2):
        recal = [(d, n) for w, s, d, n in stages if w == workers and s == "recalibrated runs"]
        assert recal == [(0, 1), (1, 1)]


def test_the_depth_map_drawn_in_the_background_is_joined_before_anything_forks(tmp_path):
    import io
    import threading

    from PIL import Image

    from plenoptic import write_depth_map

    v = np.full((60, 90), np.nan)
    v[10:50, 20:80] = np.linspace(2.0, 4.0, 60)  # depth on part of the map
    path = write_depth_map(tmp_path / "d450mm_001.tif", v)
    sim = demo_mod._Simulated(files=[], calibrations={}, seeds={})
    gate = threading.Event()
    sim.draw_in_background("depth_map", lambda: (gate.wait(10), demo_mod._depth_map_png(path))[1])
    assert "depth_map" not in sim.images and [t for t in threading.enumerate() if t.name.startswith("plenometry-")]
    gate.set()
    sim.finish_images()
    assert not sim.pending and sim.background is None
    assert not [t for t in threading.enumerate() if t.name.startswith("plenometry-figure")]  # joined
    im = Image.open(io.BytesIO(sim.images["depth_map"]))
    assert im.format == "PNG" and im.width > im.height  # the 90 x 60 map, landscape


def test_a_failed_background_figure_still_ends_its_thread():
    import threading

    sim = demo_mod._Simulated(files=[], calibrations={}, seeds={})
    sim.draw_in_background("depth_map", lambda: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        sim.finish_images()
    assert sim.background is None
    assert not [t for t in threading.enumerate() if t.name.startswith("plenometry-figure")]
