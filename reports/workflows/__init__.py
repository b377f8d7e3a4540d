"""The suite's workflows: what a ``plenometry`` command does, as functions with no printing.

:mod:`~reports.workflows.demo` (:func:`run_demo`: the thesis experiment end to end),
:mod:`~reports.workflows.simulate` (``plenometry simulate``), :mod:`~reports.workflows.assess`
(``plenometry assess``), :mod:`~reports.workflows.compare` (``plenometry compare``),
:mod:`~reports.workflows.report` (``plenometry report``: the report rebuilt from a run's tables),
:mod:`~reports.workflows.run_config` and
:mod:`~reports.workflows.demo_config` (run configurations as commented TOML) and
:mod:`~reports.workflows.deviation` (the deviation-map sample of a batch),
:mod:`~reports.workflows.detect` (``plenometry detect``: circle-grid images → observations),
:mod:`~reports.workflows.project` (``plenometry project``: depth maps → PCDs),
:mod:`~reports.workflows.file_demo` (``plenometry demo-files``: the demo on a camera's files),
:mod:`~reports.workflows.depth` (``plenometry depth``), :mod:`~reports.workflows.refocus_stack`
(``plenometry refocus-stack``) and :mod:`~reports.workflows.focus_experiment`
(``plenometry focus-experiment``). They combine
``plenoptic``, ``metrology`` and ``targets`` (imported through their top-level names) with the
presentation modules of :mod:`reports`; the command line (:mod:`reports.cli`) calls them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from _plenometry.lazy import lazy_names

# imported now (a light module): the function shares its module's name, and a lazy name would lose
# to the submodule once anything imported ``reports.workflows.simulate`` (that sets the attribute)
from reports.workflows.simulate import simulate

#: Where each public name lives, loaded on first use (PEP 562): a command that needs one workflow
#: (``plenometry demo`` starting its workers' fork server before the heavy imports, see
#: :func:`reports.workflows.pool.start_worker_server`) does not import all of them.
_LAZY = {
    "AssessmentOutput": "reports.workflows.assess",
    "assess_batch": "reports.workflows.assess",
    "compare_to_report": "reports.workflows.compare",
    "sigma_predictor": "reports.workflows.compare",
    "DemoResult": "reports.workflows.demo",
    "calibration_sigma_px": "reports.workflows.demo",
    "refocus_table": "reports.workflows.demo",
    "run_demo": "reports.workflows.demo",
    "sigma_theory_table": "reports.workflows.demo",
    "DemoConfig": "reports.workflows.demo_config",
    "demo_config_from_toml": "reports.workflows.demo_config",
    "demo_config_to_toml": "reports.workflows.demo_config",
    "demo_config_to_toml_string": "reports.workflows.demo_config",
    "effective_demo_config": "reports.workflows.demo_config",
    "DepthOutput": "reports.workflows.depth",
    "depth_from_raw": "reports.workflows.depth",
    "DetectionOutput": "reports.workflows.detect",
    "detect_images": "reports.workflows.detect",
    "find_calibration_images": "reports.workflows.detect",
    "deviation_sample": "reports.workflows.deviation",
    "FileDemoResult": "reports.workflows.file_demo",
    "run_file_demo": "reports.workflows.file_demo",
    "FocusExperimentError": "reports.workflows.focus_experiment",
    "run_focus_experiment": "reports.workflows.focus_experiment",
    "ProjectionOutput": "reports.workflows.project",
    "expand_map_inputs": "reports.workflows.project",
    "project_maps": "reports.workflows.project",
    "RefocusStackError": "reports.workflows.refocus_stack",
    "run_refocus_stack": "reports.workflows.refocus_stack",
    "ReportOutput": "reports.workflows.report",
    "rebuild_report": "reports.workflows.report",
    "RunConfigError": "reports.workflows.run_config",
    "SimulateSettings": "reports.workflows.run_config",
    "SimulationOutput": "reports.workflows.simulate",
    "calibration_mode": "reports.workflows.simulate",
    "parse_perturbation": "reports.workflows.simulate",
    "simulated_camera": "reports.workflows.simulate",
}

if TYPE_CHECKING:  # the names as the type checker and the import linter see them
    from reports.workflows.assess import AssessmentOutput, assess_batch
    from reports.workflows.compare import compare_to_report, sigma_predictor
    from reports.workflows.demo import DemoResult, calibration_sigma_px, refocus_table, run_demo, sigma_theory_table
    from reports.workflows.demo_config import (
        DemoConfig,
        demo_config_from_toml,
        demo_config_to_toml,
        demo_config_to_toml_string,
        effective_demo_config,
    )
    from reports.workflows.depth import DepthOutput, depth_from_raw
    from reports.workflows.detect import DetectionOutput, detect_images, find_calibration_images
    from reports.workflows.deviation import deviation_sample
    from reports.workflows.file_demo import FileDemoResult, run_file_demo
    from reports.workflows.focus_experiment import FocusExperimentError, run_focus_experiment
    from reports.workflows.project import ProjectionOutput, expand_map_inputs, project_maps
    from reports.workflows.refocus_stack import RefocusStackError, run_refocus_stack
    from reports.workflows.report import ReportOutput, rebuild_report
    from reports.workflows.run_config import RunConfigError, SimulateSettings
    from reports.workflows.simulate import SimulationOutput, calibration_mode, parse_perturbation, simulated_camera

__getattr__, __dir__ = lazy_names(__name__, _LAZY)

__all__ = [
    "DetectionOutput",
    "FileDemoResult",
    "ProjectionOutput",
    "detect_images",
    "expand_map_inputs",
    "find_calibration_images",
    "project_maps",
    "run_file_demo",
    "AssessmentOutput",
    "DemoConfig",
    "DemoResult",
    "ReportOutput",
    "DepthOutput",
    "FocusExperimentError",
    "RefocusStackError",
    "RunConfigError",
    "SimulateSettings",
    "SimulationOutput",
    "assess_batch",
    "run_focus_experiment",
    "run_refocus_stack",
    "calibration_mode",
    "calibration_sigma_px",
    "compare_to_report",
    "demo_config_from_toml",
    "demo_config_to_toml",
    "demo_config_to_toml_string",
    "depth_from_raw",
    "deviation_sample",
    "effective_demo_config",
    "parse_perturbation",
    "rebuild_report",
    "refocus_table",
    "run_demo",
    "sigma_predictor",
    "sigma_theory_table",
    "simulate",
    "simulated_camera",
]
