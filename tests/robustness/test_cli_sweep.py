"""Issue 17 §3: every command and every option of the real CLI against hostile values.

The commands and their options are read from the typer app itself (``typer.main.get_command``),
so a new option is swept the day it is added. Each option gets the hostile values of its type —
numbers: nan, ±inf, negative, zero, huge; text: empty; input paths: empty, missing, a directory
for a file (a file for a directory); output paths: empty, under a regular file, a directory for a
file (a file for a directory), the command's own input — put into a command line that is
otherwise valid. Each must end in exit code 2 with a one-line message naming the option, no
traceback, nothing written and the inputs untouched. Values that are meaningful for an option
(a negative tilt, seed 0, focus at infinity) are listed in :data:`MEANINGFUL` with the reason and
not run; every (option, value) pair the sweep would not refuse otherwise must be listed there,
so the list cannot hide a new option. In-process (``reports.cli.main``), with a per-case alarm
so a case that starts real work instead of refusing fails instead of hanging.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest
import typer

from reports.cli import app, main

#: Seconds one case may take: a refusal is immediate, more means the command started working.
CASE_ALARM_S = 4

_NUM = ("nan", "inf", "-inf", "-1", "0", "1e308")
_INT = ("nan", "-1", "0", "1000000000000")

_SEED = {"0": "a seed", "1000000000000": "a seed"}
_NONE = {"0": "none of it: a noise-free or ideal case"}
_SIGNED = {"-1": "either direction", "0": "none"}
#: (command, option) -> {value: why it is meaningful there}. Never run by the sweep.
MEANINGFUL: dict[tuple[str, str], dict[str, str]] = {
    **{(c, "--seed"): _SEED for c in ("simulate", "simulate-observations", "demo", "demo-files", "compare")},
    **{("simulate", o): _NONE for o in ("--sigma-px", "--noise-floor-mm", "--correlated-noise-mm", "--dropout")},
    **{("simulate", o): _NONE for o in ("--calibration-sigma-px", "--pose-jitter-mm", "--pose-jitter-deg")},
    ("simulate", "--tilt-x-deg"): _SIGNED,
    ("simulate", "--tilt-y-deg"): _SIGNED,
    ("simulate-observations", "--sigma-px"): _NONE,
    ("simulate-observations", "--sigma-v"): _NONE,
    ("simulate-observations", "--max-tilt-deg"): {"0": "fronto-parallel poses only"},
    ("compare", "--noise-floor-mm"): _NONE,
    ("compare", "--sigma-px"): _NONE,
    ("detect", "--depth-offset"): {"-1": "an offset", "0": "no offset"},
    ("project", "--depth-offset"): {"-1": "an offset", "0": "no offset"},
    ("refocus", "--principal-plane-separation-mm"): {"-1": "planes in either order", "0": "a thin lens"},
    ("refocus", "--focus-distance-mm"): {"inf": "focus at infinity (the help says 'inf' allowed)"},
    ("assess", "--workers"): {"1000000000000": "clamped to the number of inputs"},
}


#: Commands whose --out may be an input *folder*: they write beside its tables and never replace
#: them (tests/reports/test_cli_compare.py checks the run's faces.csv is untouched).
BESIDE_INPUT_FOLDERS = {"compare"}


def _commands() -> dict:
    return typer.main.get_command(app).commands


def _name(p) -> str:
    return p.opts[0] if p.opts and p.param_type_name == "option" else p.name


def _kind(command: str, p) -> str:
    """number | int | text | flag | in_file | in_dir | out_file | out_dir (from the option itself)."""
    t = str(p.bare_type())
    if getattr(p, "is_flag", False):
        return "flag"
    if "Path" in t:
        text = (p.help or "").lower()
        name = p.name
        output = name in ("out", "write_spec", "residuals", "overlays") or (
            name == "truth_csv" and command in ("board", "target")
        )
        if output:
            return "out_dir" if "director" in text else "out_file"
        directory = text.startswith("directory") or "run directory" in text or "run directories" in text
        return "in_dir" if directory else "in_file"
    if "float" in t:
        return "number"
    if "int" in t:
        return "int"
    return "text"


def _values(kind: str, files: Path, first_input: Path | None) -> tuple[str, ...]:
    under_file = str(files / "plain.txt" / "x")
    common = {
        "number": _NUM,
        "int": _INT,
        "text": ("",),
        "in_file": ("", str(files / "missing.file"), str(files / "adir")),
        "in_dir": ("", str(files / "missing_dir"), str(files / "plain.txt")),
        "out_file": ("", under_file, str(files / "adir")),
        "out_dir": ("", under_file, str(files / "plain.txt")),
        "flag": (),
    }[kind]
    if kind in ("out_file", "out_dir") and first_input is not None:
        common = (*common, str(first_input))
    return common


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Small valid inputs of every command (made once for the module)."""
    from plenoptic import default_camera, r12_like_camera, target_poses, write_calib_xml, write_image
    from plenoptic.images import PlanarDotGrid, render_dot_grid_capture, write_depth_map
    from targets import CircleGridSpec

    d = tmp_path_factory.mktemp("sweep_inputs")
    (d / "adir").mkdir()
    (d / "plain.txt").write_text("a regular file\n")
    quiet = ["--quiet"]
    sim = ["simulate", "--out", str(d / "sim"), "--distance-mm", "450", "--pixel-stride", "16", "--count", "2"]
    assert main([*sim, *quiet]) == 0
    shutil.copy(d / "sim" / "acq_001.pcd", d / "cloud.pcd")
    run = ["assess", str(d / "sim"), "--workers", "1", "--no-minimum-zone", "--uncertainty", "none", *quiet]
    assert main([*run, "--out", str(d / "run1")]) == 0
    shutil.copytree(d / "run1", d / "run2")
    grid = CircleGridSpec(rows=5, cols=8, pitch_mm=25.0, dot_diameter_mm=10.0)
    grid.to_toml(d / "grid.toml")
    cam = default_camera().replace(pixel_size_mm=0.024, sensor_size_px=(960, 600), principal_point_px=(479.5, 299.5))
    cam.to_toml(d / "camera.toml")
    g = grid
    dots = PlanarDotGrid(
        g.rows, g.cols, g.pitch_mm, g.dot_diameter_mm, g.mark_row, g.mark_col, g.resolved_mark_diameter_mm,
        g.plate_size_mm,
    )  # fmt: skip
    cap = render_dot_grid_capture(cam, dots, target_poses(1, model=cam, rng=2)[0], blur_sigma_px=0.8, rng=1)
    write_image(d / "shot.png", cap.total_focus * 65535, bit_depth=16)
    write_depth_map(d / "depth.tif", cap.virtual_depth)
    assert main(["simulate-observations", str(d / "obs.csv"), "--camera", str(d / "camera.toml"), "--poses", "4"]) == 0
    raw_cam = r12_like_camera(sensor_size_px=(120, 100))
    write_calib_xml(d / "raw.xml", raw_cam.calib_data())
    write_image(d / "raw.png", np.full((100, 120), 900, np.uint16), bit_depth=16)
    np.save(d / "lf.npy", np.zeros((4, 4, 9, 9)))
    return d


def _base(command: str, f: Path, o: Path) -> list[str]:
    """A valid command line of ``command`` reading ``f`` and writing under ``o``."""
    s = str
    return {
        "board": ["--truth-csv", s(o / "t.csv")],
        "target": ["--truth-csv", s(o / "t.csv")],
        "dof": ["--focal-mm", "50", "--f-number", "2.8", "--coc-mm", "0.03", "--distance-mm", "1000"],
        "refocus": ["--preset", "f193-mla2-inf", "--a", "1"],
        "refocus-stack": [s(f / "lf.npy"), "--camera", "f197-mla2-inf", "--a", "4/9", "--out", s(o)],
        "focus-experiment": ["--setting", "table3a", "--out", s(o)],
        "camera": ["--write-spec", s(o / "cam.toml")],
        "simulate-observations": [s(o / "obs.csv"), "--poses", "3"],
        "calibrate": [s(f / "obs.csv"), "--camera", s(f / "camera.toml"), "--out", s(o / "cal.toml")],
        "detect": [s(f / "shot.png"), "--grid", s(f / "grid.toml"), "--out", s(o / "obs.csv")],
        "project": [s(f / "depth.tif"), "--camera", s(f / "camera.toml"), "--out", s(o)],
        "demo-files": ["--out", s(o), "--pixel-stride", "16"],
        "simulate": ["--out", s(o), "--distance-mm", "450", "--pixel-stride", "16", "--quiet"],
        "depth": [s(f / "raw.png"), "--calibration", s(f / "raw.xml"), "--out", s(o)],
        "assess": [s(f / "cloud.pcd"), "--out", s(o), "--workers", "1", "--quiet", "--no-report"],
        "demo": ["--out", s(o), "--quick", "--quiet"],
        "compare": [s(f / "run1"), s(f / "run2"), "--out", s(o)],
        "report": [s(f / "run1")],
    }[command]


def _with(base: list[str], p, value: str) -> list[str]:
    """``base`` with parameter ``p`` set to ``value`` (replacing it when the base sets it)."""
    args = list(base)
    if p.param_type_name == "argument":
        positional = [
            i for i, a in enumerate(args) if not a.startswith("--") and (i == 0 or not args[i - 1].startswith("--"))
        ]
        if positional:
            args[positional[0]] = value
            return args
        return [value, *args]
    for opt in p.opts:
        if opt in args:
            i = args.index(opt)
            args[i + 1] = value
            return args
    return [*args, p.opts[0], value]


def _digest(folder: Path) -> dict[str, str]:
    return {
        str(q.relative_to(folder)): hashlib.sha256(q.read_bytes()).hexdigest()
        for q in sorted(folder.rglob("*"))
        if q.is_file()
    }


class _Alarm(Exception):
    pass


def _on_alarm(signum, frame):
    raise _Alarm


def _run(argv: list[str]) -> tuple[int | str, str]:
    err, out = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    signal.alarm(CASE_ALARM_S)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code: int | str = main(argv)
            except _Alarm:
                code = "alarm"
            except BaseException as exc:  # noqa: BLE001 - a traceback is what the sweep looks for
                code = f"raised {type(exc).__name__}: {exc}"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    return code, err.getvalue()


def _names_the_option(p, message: str, value: str, inputs: tuple[str, ...]) -> bool:
    names = [*p.opts, *getattr(p, "secondary_opts", [])] if p.param_type_name == "option" else [p.name]
    if value in inputs:  # an output given as an input's path: naming either side of the clash will do
        names.append(value)
    if p.param_type_name == "argument":
        names += [p.name.upper(), p.name.replace("_", "-").upper()]
        if value:
            names.append(value)
    return any(n in message for n in names)


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(_commands()))
def test_every_option_refuses_hostile_values(command, files, tmp_path, monkeypatch):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    before = _digest(files)
    cmd = _commands()[command]
    failures = []
    n = 0
    for p in cmd.params:
        kind = _kind(command, p)
        o = tmp_path / f"o_{p.name}"
        base = _base(command, files, o)
        first_input = next((Path(a) for a in base if Path(a).exists() and Path(a).is_relative_to(files)), None)
        if command in BESIDE_INPUT_FOLDERS and first_input is not None and first_input.is_dir():
            first_input = None
        for value in _values(kind, files, first_input):
            if value in MEANINGFUL.get((command, _name(p)), {}):
                continue
            n += 1
            argv = [command, *_with(base, p, value)]
            code, err = _run(argv)
            problems = []
            if code != 2:
                problems.append(f"exit {code}")
            if "Traceback" in err:
                problems.append("traceback")
            if code == 2 and not _names_the_option(p, err, value, tuple(str(a) for a in base)):
                problems.append(f"message does not name {_name(p)}: {err.strip()[:160]!r}")
            if o.exists():
                problems.append("output left behind")
                shutil.rmtree(o, ignore_errors=True)
            if any(cwd.iterdir()):
                problems.append(f"wrote into the working folder: {sorted(q.name for q in cwd.iterdir())}")
                for q in cwd.iterdir():
                    shutil.rmtree(q) if q.is_dir() else q.unlink()
            if problems:
                failures.append(f"{_name(p)}={value!r}: {'; '.join(problems)}")
    assert _digest(files) == before, "an input was changed"
    assert not failures, f"{len(failures)} of {n} cases of {command!r}:\n" + "\n".join(failures)
