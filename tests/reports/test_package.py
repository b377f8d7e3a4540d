"""The ``reports`` package loads its public names on first use (PEP 562)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import reports


def test_every_public_name_resolves_to_the_object_of_its_module():
    for name in reports.__all__:
        module = importlib.import_module(reports._LAZY[name])
        assert getattr(reports, name) is getattr(module, name), name
    assert set(reports.__all__) <= set(dir(reports))


def test_an_unknown_name_is_an_attribute_error_naming_it():
    with pytest.raises(AttributeError, match="no_such_report_name"):
        _ = reports.no_such_report_name


def test_the_render_child_does_not_load_the_report_or_pandas():
    # what `python -m reports.render` imports before its own code runs: the package and the module
    code = (
        "import sys, reports.render; "
        "print(sorted(m for m in ('pandas', 'matplotlib', 'reports.report', 'reports.workflows', 'metrology') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
