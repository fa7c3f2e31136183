"""Typer option and argument factories shared by the command modules.

Each returns a parameter type (``Annotated[type, typer.Option(…)]``) so a command declares an
option in one line and options that several commands have (``--json``, ``--out``, ``--jobs``,
``--seed``, ``--plot``) are spelled the same way everywhere; the default stays in the
command's signature. The input-selection options of commands that read demonstrations are in
:mod:`sctlearn.cli._io_options`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Optional

import typer

__all__ = ["option", "argument", "json", "out", "path", "text", "jobs", "seed", "SegmentsFile"]


def option(tp: Any, *decls: str, help: str, **kw: Any) -> Any:
    """A typer option as one parameter type: ``Annotated[tp, typer.Option(*decls, help=…)]``.

    Commands declare an option in one line with it, the default staying in the signature::

        from sctlearn.cli import _options as opt

        _Top = opt.option(int, "--top", "-k", help="Best states listed per segment.")

        def rank(..., top: _Top = 3, jobs: opt.jobs("Local worker processes.") = 1): ...

    ``kw`` goes to :func:`typer.Option` (``metavar``, ``show_default``, ``rich_help_panel``).
    """
    return Annotated[tp, typer.Option(*decls, help=help, **kw)]


def argument(tp: Any, help: str, **kw: Any) -> Any:
    """A typer argument as one parameter type; its default is not shown in ``--help``."""
    kw.setdefault("show_default", False)
    return Annotated[tp, typer.Argument(help=help, **kw)]


def json(help: str = "Print the result as JSON.") -> Any:
    """``--json``: print the command's result document on stdout (default False)."""
    return option(bool, "--json", help=help)


def out(help: str, *, required: bool = False, **kw: Any) -> Any:
    """``--out`` / ``-o`` PATH: a file or folder the command writes (optional unless
    ``required``; a required one shows no default)."""
    if required:
        kw.setdefault("show_default", False)
    return option(Path if required else Optional[Path], "--out", "-o", help=help, **kw)  # noqa: UP045


def path(name: str, help: str, metavar: str | None = None, **kw: Any) -> Any:
    """An optional PATH option (``--plot PNG``, ``--mesh GLB``, ``--world``; default None)."""
    return option(Optional[Path], name, metavar=metavar, help=help, **kw)  # noqa: UP045


def text(name: str, help: str, metavar: str | None = None, **kw: Any) -> Any:
    """An optional TEXT option (``--select LIST``, ``--task``; default None)."""
    return option(Optional[str], name, metavar=metavar, help=help, **kw)  # noqa: UP045


def jobs(help: str = "Worker processes.", tp: Any = int, **kw: Any) -> Any:
    """``--jobs`` / ``-j`` N: worker processes."""
    return option(tp, "--jobs", "-j", help=help, **kw)


def seed(help: str) -> Any:
    """``--seed`` N: the random seed (results repeat with the same seed)."""
    return option(int, "--seed", help=help)


#: The ``segments.json`` argument of ``build``, ``rank`` and ``kmp fit``.
SegmentsFile = argument(Path, "segments.json from 'sctlearn segment'.")
