"""The ``sctlearn`` command line: a thin typer shell over the library.

Each command lives in its own module of this package and registers itself on :data:`app`
through a ``register(app)`` function; the modules are listed in :data:`COMMAND_MODULES`.
"""

from __future__ import annotations

import importlib

import typer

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


def main() -> None:
    """Console-script entry point."""
    app()


__all__ = ["app", "main", "COMMAND_MODULES"]
