"""The ``sctlearn`` command line: a thin typer shell over the library.

Each command lives in its own module of this package and registers itself on :data:`app`
through a ``register(app)`` function; the modules are listed in :data:`COMMAND_MODULES`.
"""

from __future__ import annotations

import importlib
import sys

import typer

try:  # typer >= 0.22 vendors click; older releases depend on it
    from typer._click import exceptions as click_exceptions
except ImportError:  # pragma: no cover - depends on the installed typer
    from click import exceptions as click_exceptions

from sctlearn import __version__

app = typer.Typer(
    name="sctlearn",
    help=(
        "Turn recorded robot demonstrations into Shared Control Template (SCT) skills and run "
        "them on a simulated EDAN assistive arm.\n\n"
        "Every command that produces a result has --json for scripts; errors are one line "
        "on stderr with a non-zero exit code."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

#: Command modules of this package, each exposing ``register(app)``. Add yours here.
COMMAND_MODULES: tuple[str, ...] = (
    # one line per command module, e.g. "info",
    "info",
    "skill",
    "segment",
    "fit",
    "sim",
)


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"sctlearn {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False,
        "--version",
        help="Print the version and exit.",
        callback=_version_callback,
        is_eager=True,
    ),
) -> None:
    """Shared Control Template skills from demonstrations."""


for _name in COMMAND_MODULES:
    importlib.import_module(f"sctlearn.cli.{_name}").register(app)


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point.

    Usage mistakes (unknown option, missing argument, bad value) are printed like every other
    error: one ``error: …`` line on stderr naming the command's ``--help``, exit code 2.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        code = app(args=args, prog_name="sctlearn", standalone_mode=False)
    except click_exceptions.NoArgsIsHelpError as exc:
        # `sctlearn` or `sctlearn CMD` alone: show the help, as click would
        print(exc.format_message(), file=sys.stderr)
        sys.exit(exc.exit_code)
    except click_exceptions.UsageError as exc:
        where = exc.ctx.command_path if exc.ctx is not None else "sctlearn"
        message = " ".join(exc.format_message().split())
        print(f"error: {message} (see '{where} --help')", file=sys.stderr)
        sys.exit(exc.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        print("error: aborted", file=sys.stderr)
        sys.exit(130)
    except click_exceptions.ClickException as exc:
        print(f"error: {' '.join(exc.format_message().split())}", file=sys.stderr)
        sys.exit(exc.exit_code)
    sys.exit(code if isinstance(code, int) else 0)


__all__ = ["app", "main", "COMMAND_MODULES"]
