"""Shared plumbing of the CLI commands: error handling, warnings, JSON and progress output."""

from __future__ import annotations

import functools
import json
import sys
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from sctlearn.errors import SctlearnError
from sctlearn.io.atomic import to_jsonable

F = TypeVar("F", bound=Callable[..., Any])

__all__ = ["handle_errors", "emit_json", "console", "err_console", "progress", "fail"]


def console() -> Console:
    """A rich console on stdout (created per call so test runners capture it)."""
    return Console(file=sys.stdout, soft_wrap=True, width=120)


def err_console() -> Console:
    """A rich console on stderr."""
    return Console(file=sys.stderr, soft_wrap=True, width=120)


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print ``error: message`` on stderr and return the Exit to raise."""
    print(f"error: {' '.join(message.split())}", file=sys.stderr)
    return typer.Exit(code=code)


def handle_errors(func: F) -> F:
    """Decorate a command: typed errors become one ``error:`` line and a non-zero exit.

    Warnings raised by the library are printed as ``warning: …`` lines on stderr.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                result = func(*args, **kwargs)
            except SctlearnError as exc:
                _print_warnings(caught)
                raise fail(str(exc), exc.exit_code) from None
            except FileNotFoundError as exc:
                _print_warnings(caught)
                raise fail(f"{exc.filename}: no such file or directory") from None
            except KeyboardInterrupt:
                raise fail("interrupted", 130) from None
        _print_warnings(caught)
        return result

    return wrapper  # type: ignore[return-value]


def _print_warnings(caught: list[warnings.WarningMessage]) -> None:
    seen: set[str] = set()
    for w in caught:
        if issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning)):
            continue
        text = " ".join(str(w.message).split())
        if text not in seen:
            seen.add(text)
            print(f"warning: {text}", file=sys.stderr)


def emit_json(obj: Any) -> None:
    """Print ``obj`` as indented JSON on stdout (NumPy values converted)."""
    sys.stdout.write(json.dumps(to_jsonable(obj), indent=2) + "\n")


@contextmanager
def progress(enabled: bool = True) -> Iterator[Progress]:
    """A rich progress bar on stderr; disabled (silent) for ``--json`` or non-terminals."""
    bar = Progress(
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err_console(),
        disable=not enabled,
        transient=True,
    )
    with bar:
        yield bar
