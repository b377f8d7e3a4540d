"""The ``plenometry`` command line: parse, call the library, print. Nothing else lives here.

Each command group sits in its own module under :mod:`reports.commands` and registers itself
with :func:`register` so that the packages' owners never edit one shared file. Heavy libraries
(open3d, CadQuery, pyvista) are imported inside the command bodies, so ``plenometry --help``
stays fast.
"""

from __future__ import annotations

import importlib
import sys

import typer

app = typer.Typer(
    name="plenometry",
    help="How accurate is this 3-D camera? CAD test artefacts, plenoptic projection model and "
    "calibration, point-cloud metrology against CAD truth, optics predictions and reports.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Modules under reports.commands, each exposing ``register(app)``. Missing ones are skipped so a
# partially installed tree still starts; an import error inside one is a bug and is raised.
COMMAND_MODULES = ("targets", "optics", "calibration", "simulation", "assessment", "demo", "compare")


def _register_all() -> None:
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"reports.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"reports.commands.{name}":
                continue
            raise
        module.register(app)


@app.callback(invoke_without_command=True)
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


_register_all()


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
    try:
        app(args=args, prog_name="plenometry", standalone_mode=False)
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
        if isinstance(exc, (ValueError, OSError, KeyError)):
            # str(KeyError("x")) is "'x'" (the repr); show the message itself
            message = exc.args[0] if isinstance(exc, KeyError) and len(exc.args) == 1 else exc
            typer.echo(f"error: {message}", err=True)
            return 2
        raise
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
