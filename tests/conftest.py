"""Shared test helpers."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# Headless rendering everywhere (pyvista/VTK, matplotlib) — CI has no screen.
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DIR = REPO_ROOT.parent / "shared"
SEEDS_DIR = SHARED_DIR / "seeds"
# Outside reference data (NIST plane pairs). A verbatim copy ships in tests/data/reference so the
# suite runs from any clone; tests/test_reference_copy.py checks it against ../shared when present.
VENDORED_REFERENCE_DIR = REPO_ROOT / "tests" / "data" / "reference"
SHARED_REFERENCE_DIR = SHARED_DIR / "reference"
REFERENCE_DIR = VENDORED_REFERENCE_DIR


class CliResult:
    def __init__(self, code: int, out: str, err: str) -> None:
        self.code, self.out, self.err = code, out, err

    def __repr__(self) -> str:
        return f"CliResult(code={self.code}, out={self.out[-2000:]!r}, err={self.err[-2000:]!r})"


@pytest.fixture
def run_cli(capsys):
    """Run ``plenometry ARGS...`` in-process through the real entry point; returns CliResult."""
    from reports.cli import main

    def _run(*args: str) -> CliResult:
        capsys.readouterr()
        code = main([str(a) for a in args])
        captured = capsys.readouterr()
        return CliResult(code, captured.out, captured.err)

    return _run


def pytest_terminal_summary(terminalreporter):
    """Show the figures tests record with ``record_property("figure: <name>", value)`` (e.g. the
    uncertainty coverage of issue 15) at the end of the run, also under xdist (printing is captured)."""
    lines = [
        f"  {name[len('figure: ') :]}: {value}"
        for rep in terminalreporter.stats.get("passed", [])
        for name, value in getattr(rep, "user_properties", ())
        if str(name).startswith("figure: ")
    ]
    if lines:
        terminalreporter.write_sep("-", "recorded figures")
        for line in lines:
            terminalreporter.write_line(line)
