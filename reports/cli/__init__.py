"""The ``plenometry`` command line: parse, call one workflow or library function, print.

One module per command group: :mod:`~reports.cli.targets` (``board``, ``target``),
:mod:`~reports.cli.optics` (``dof``, ``refocus``), :mod:`~reports.cli.lightfield`
(``refocus-stack``, ``focus-experiment``), :mod:`~reports.cli.camera` (``camera``,
``simulate-observations``, ``calibrate``), :mod:`~reports.cli.images` (``detect``, ``project``,
``demo-files``), :mod:`~reports.cli.simulation` (``simulate``), :mod:`~reports.cli.depth` (``depth``),
:mod:`~reports.cli.assessment` (``assess``), :mod:`~reports.cli.demo` (``demo``),
:mod:`~reports.cli.compare` (``compare``) and :mod:`~reports.cli.report` (``report``). Each command is a module-level function listed in its
module's ``COMMANDS`` table, importable and callable on its own; this module builds the typer
app from those tables and runs it in :func:`main`. Heavy libraries (open3d, CadQuery, pyvista)
are imported inside the command bodies, so ``plenometry --help`` stays fast.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import typer

from reports.cli import (
    assessment,
    camera,
    compare,
    demo,
    depth,
    images,
    lightfield,
    optics,
    report,
    simulation,
    targets,
)

__all__ = ["COMMAND_MODULES", "app", "build_app", "main", "user_message"]

#: The command groups in the order ``plenometry --help`` lists their commands.
COMMAND_MODULES = (targets, optics, lightfield, camera, images, simulation, depth, assessment, demo, compare, report)

_HELP = (
    "How accurate is this 3-D camera? CAD test artefacts, plenoptic projection model and "
    "calibration, point-cloud metrology against CAD truth, optics predictions and reports."
)


def _root(
    ctx: typer.Context,
    version: bool = typer.Option(False, "--version", help="Print the suite version and exit."),
) -> None:
    """Root options."""
    if version:
        from importlib.metadata import version as _v

        typer.echo(_v("plenometry"))
        raise typer.Exit()
    if ctx.invoked_subcommand is None:
        typer.echo(ctx.get_help())
        raise typer.Exit()


def _no_bool_metavar(command: object) -> None:
    """Boolean flags take no value: show none in ``--help`` (typer would print ``<bool>``)."""
    import inspect

    for param in inspect.signature(command).parameters.values():
        info = param.default
        if isinstance(info, typer.models.OptionInfo) and param.annotation in (bool, "bool") and info.metavar is None:
            info.metavar = ""


def _plain_help(option: object) -> object:
    if option is not None and getattr(option, "metavar", "") is None:
        option.metavar = ""
    return option


class _Command(typer.core.TyperCommand):
    """A command whose ``--help`` flag shows no ``<bool>`` value either."""

    def get_help_option(self, ctx):  # noqa: ANN001, ANN201 - click's signature
        return _plain_help(super().get_help_option(ctx))


class _Group(typer.core.TyperGroup):
    """The root group, ``--help`` shown without a value."""

    def get_help_option(self, ctx):  # noqa: ANN001, ANN201 - click's signature
        return _plain_help(super().get_help_option(ctx))


def build_app() -> typer.Typer:
    """A new typer app with every command of :data:`COMMAND_MODULES` registered."""
    new = typer.Typer(
        name="plenometry",
        help=_HELP,
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        cls=_Group,
    )
    _no_bool_metavar(_root)
    new.callback(invoke_without_command=True)(_root)
    for module in COMMAND_MODULES:
        for name, command in module.COMMANDS.items():
            _no_bool_metavar(command)
            new.command(name, cls=_Command)(command)
    return new


app = build_app()


def user_message(exc: BaseException) -> str:
    """The one-line message of a user mistake in CLI words (an OSError names its file, not its errno)."""
    if isinstance(exc, FileExistsError) and exc.filename:
        return f"{exc.filename}: exists; give --overwrite to replace it, or choose another output"
    if isinstance(exc, OSError) and exc.strerror and exc.filename:
        return f"{exc.filename}: {exc.strerror.lower()}"
    text = str(exc)
    # library words -> CLI words
    for lib, cli in (
        ("pass overwrite=True (CLI: --overwrite)", "give --overwrite"),
        ("pass overwrite=True", "give --overwrite"),
    ):
        text = text.replace(lib, cli)
    return text


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; user mistakes end with a one-line message and exit code 2, no traceback.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` when omitted.

    Returns
    -------
    int
        The process exit code.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    previous = _sigterm_as_interrupt()
    try:
        _refuse_empty_and_nan(args)
        code = _group().main(args=args, prog_name="plenometry", standalone_mode=False)
        if code == _INTERRUPTED:  # typer turns a KeyboardInterrupt into this return value
            typer.echo("interrupted", err=True)
            return _INTERRUPTED
    except SystemExit as exc:  # raised by typer.Exit / --help
        return int(exc.code or 0)
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        typer.echo("aborted", err=True)
        return 1
    except Exception as exc:  # noqa: BLE001 - classify below, re-raise programming errors
        # typer >= 0.29 vendors click; its usage errors share typer.TyperException and show()
        if isinstance(exc, typer.TyperException) and hasattr(exc, "show"):
            exc.show()
            return int(getattr(exc, "exit_code", 2))
        if isinstance(exc, (ValueError, OSError)):
            # a KeyError/IndexError/TypeError is a programming error: its traceback is shown
            typer.echo(f"error: {_in_cli_words(user_message(exc), args)}", err=True)
            return 2
        raise
    finally:
        _restore_sigterm(previous)
    return 0


_GROUPS: dict[int, tuple[typer.Typer, object]] = {}


def _group() -> object:
    """The click group of the current :data:`app`, built once (building it costs ~40 ms a call)."""
    current = app
    cached = _GROUPS.get(id(current))
    if cached is None or cached[0] is not current:
        cached = _GROUPS[id(current)] = (current, typer.main.get_command(current))
    return cached[1]


def _options(args: list[str]) -> tuple[object | None, dict[str, object]]:
    """The invoked command and its option strings -> parameters (None, {} for no known command)."""
    if not args or args[0].startswith("-"):
        return None, {}
    commands = getattr(_group(), "commands", {})
    command = commands.get(args[0])
    if command is None:
        return None, {}
    table = {}
    for p in command.params:
        if p.param_type_name == "option":
            table.update({o: p for o in [*p.opts, *p.secondary_opts]})
    return command, table


def _given(args: list[str]) -> list[tuple[str, object | None, str]]:
    """(option string or argument name, parameter, value) of each value on the command line."""
    command, table = _options(args)
    if command is None:
        return []
    positional = [p for p in command.params if p.param_type_name == "argument"]
    out, i = [], 1
    while i < len(args):
        a = args[i]
        if a == "--":
            out += [(positional[0].name.upper() if positional else "ARG", None, v) for v in args[i + 1 :]]
            break
        name, eq, inline = a.partition("=")
        if a.startswith("--") and eq and name in table:
            out.append((name, table[name], inline))
        elif a in table:
            p = table[a]
            if not (getattr(p, "is_flag", False) or getattr(p, "count", False)) and i + 1 < len(args):
                out.append((a, p, args[i + 1]))
                i += 1
        elif not a.startswith("-") or a == "":
            arg = positional[0] if positional else None
            out.append((arg.name.upper() if arg is not None else "ARG", arg, a))
        i += 1
    return out


#: Largest magnitude of a number option: 1e12 mm is a million km, 1e12 px or degrees no less
#: absurd; beyond it a value is a typo (1e308 overflowed fits and meshes into tracebacks or hangs).
MAX_NUMBER = 1e12


def _refuse_empty_and_nan(args: list[str]) -> None:
    """What no command takes: an empty value, NaN, ±inf (unless the option says so), |x| > 1e12, a negative seed.

    An empty string for a path is the working folder (so ``--out ""`` wrote into it) and for a
    name an empty name; NaN compares false with every limit a command checks; an infinite or
    astronomically large number is no length, angle or count. All are always a mistake, so they
    are refused here, for every command, before it starts, naming the option.
    """
    for name, p, value in _given(args):
        if not value.strip():
            raise ValueError(f"{name}: expected a value, got an empty string")
        kind = str(p.bare_type()) if p is not None else ""
        if "float" not in kind and "int" not in kind:
            continue
        try:
            number = float(value)
        except ValueError:
            continue  # the parser's own message follows
        if math.isnan(number):
            raise ValueError(f"{name}: expected a number, got {value!r}")
        if math.isinf(number) and "'inf' allowed" not in (p.help or ""):
            raise ValueError(f"{name}: expected a finite number, got {value!r}")
        if math.isfinite(number) and abs(number) > MAX_NUMBER:
            raise ValueError(f"{name}: {value} is beyond any meaningful value (|x| <= {MAX_NUMBER:g})")
        if p.name == "seed" and number < 0:
            raise ValueError(f"{name}: expected an integer >= 0, got {value}")


#: Library parameter names that differ from the CLI option carrying them.
_LIBRARY_NAMES = {
    "methods": "--method",
    "split_by": "--split",
    "n_poses": "--calibration-poses",
    "window_radius_px": "--window-px",
    "virtual_depth_range": "--v-min/--v-max",
    "focal_length_mm": "--focal-mm",
    "micro_lens_diameter_px": "--micro-lens-px",
    "rows/cols/pitch_mm": "--rows/--cols/--pitch-mm",
    "max_tilt_rad": "--max-tilt-deg",
    "dot_diameter_mm": "--dot-mm",
    "out_dir": "--out",
}


def _in_cli_words(message: str, args: list[str]) -> str:
    """A message that starts with a library parameter or a file given to an option names that option."""
    given = _given(args)
    _, table = _options(args)
    names = {p.name: p.opts[0] for p in table.values()}
    head, sep, rest = message.partition(": ")
    if not sep or head.startswith("-"):
        return message
    if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_/]*", head):
        alias = _LIBRARY_NAMES.get(head, "")
        known = alias and all(part in table for part in alias.split("/"))
        flag = names.get(head) or (alias if known else None)
        if flag is not None:
            return f"{flag}: {rest}"
    for name, _p, value in given:
        if not value or len(value) < 2:
            continue
        # the file itself, a folder above it, or a file named after it (<out>_overlays)
        if (
            head == value
            or Path(head) == Path(value)
            or value.startswith(head.rstrip("/") + "/")
            or head.startswith(value)
        ):
            return f"{name}: {message}"
    return message


#: Exit code of a run ended by Ctrl-C or SIGTERM (128 + SIGINT, the shell's convention).
_INTERRUPTED = 130


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _sigterm_as_interrupt() -> object:
    """SIGTERM ends a run like Ctrl-C: temp files are removed and a batch's journal kept for --resume."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _interrupt)


def _restore_sigterm(previous: object) -> None:
    import signal

    if previous is not None:
        signal.signal(signal.SIGTERM, previous)
