"""Small helpers shared by CLI command modules (parsing lists, printing tables)."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np


def parse_float_list(text: str, name: str) -> np.ndarray:
    """Parse ``"1,2.5,3"`` into a float64 array; the error names the option ``name``."""
    items = [t.strip() for t in str(text).split(",") if t.strip()]
    if not items:
        raise ValueError(f"{name}: expected a comma-separated list of numbers, got {text!r}")
    try:
        return np.array([float(Fraction(t)) if "/" in t else float(t) for t in items], dtype=np.float64)
    except (ValueError, ZeroDivisionError) as exc:
        raise ValueError(f"{name}: expected numbers, got {text!r} ({exc})") from None


def given_on_command_line(ctx: Any, name: str) -> bool:
    """True when option ``name`` was set on the command line (not left at its default)."""
    return ctx.get_parameter_source(name).name not in ("DEFAULT", "DEFAULT_MAP")


def refuse_write_spec_over_spec(write_spec: Path, spec: Path | None) -> None:
    """``--write-spec`` must not name the ``--spec`` input."""
    if spec is not None and Path(write_spec).resolve() == Path(spec).resolve():
        raise ValueError(f"--write-spec: {write_spec} is the --spec input; refusing to overwrite an input")


_FLAG_WORDS = frozenset({"true", "false", "yes", "no", "on", "off", "0", "1"})


def refuse_flag_values(arguments: list[str], flags: tuple[str, ...]) -> None:
    """A positional ``false``/``true``/... that is no file was meant as a flag's value: say so.

    Boolean options are flags (``--minimum-zone`` / ``--no-minimum-zone``) and take no value, so
    ``--minimum-zone false`` leaves ``false`` among the inputs.
    """
    for arg in arguments:
        if arg.lower() in _FLAG_WORDS and not Path(arg).exists():
            pairs = ", ".join(f"{f} / --no-{f[2:]}" for f in flags)
            raise ValueError(f"{arg!r} is not an input file; on/off options are flags without a value ({pairs})")


def check_int_range(value: int | None, name: str, low: int, high: int) -> None:
    """An integer option within ``low..high`` (None: not given), else a ValueError naming ``name``.

    The upper limits keep a typo (``--count 1000000000000``) from starting hours of work or a
    memory error; each command states its own.
    """
    if value is not None and not low <= int(value) <= high:
        raise ValueError(f"{name}: expected an integer {low}..{high}, got {value}")


def check_output_path(path: Path | None, name: str) -> None:
    """An output file ``path`` whose nearest existing ancestor is a directory, and that is no directory itself.

    Checked before any work, so a run that could not write its result does not start.
    """
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{name}: {p} is a directory; expected a file name")
    for q in p.parents:
        if q.exists():
            if not q.is_dir():
                raise ValueError(f"{name}: {q} is a file, so {p} cannot be written under it")
            return
