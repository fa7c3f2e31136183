"""Shared plumbing of the CLI commands: error handling, warnings, JSON and progress output."""

from __future__ import annotations

import functools
import inspect
import json
import logging
import sys
import time
import typing
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from sctlearn.errors import ArgumentError, SctlearnError
from sctlearn.io.atomic import to_jsonable

F = TypeVar("F", bound=Callable[..., Any])

__all__ = [
    "handle_errors",
    "emit_json",
    "console",
    "err_console",
    "progress",
    "table",
    "fail",
    "Quiet",
    "Verbose",
    "Verbosity",
    "verbosity",
]


def console() -> Console:
    """A rich console on stdout (created per call so test runners capture it)."""
    return Console(file=sys.stdout, soft_wrap=True, width=120)


def err_console() -> Console:
    """A rich console on stderr."""
    return Console(file=sys.stderr, soft_wrap=True, width=120)


def table(columns: dict[str, Any], **kw: Any) -> Table:
    """A rich table without outer edge or edge padding; ``columns`` maps each header to its
    justification ("left", "right", "center"); ``kw`` goes to :class:`rich.table.Table`."""
    t = Table(show_edge=False, pad_edge=False, **kw)
    for name, justify in columns.items():
        t.add_column(name, justify=justify)
    return t


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print ``error: message`` on stderr and return the Exit to raise."""
    print(f"error: {' '.join(message.split())}", file=sys.stderr)
    return typer.Exit(code=code)


def _option_of(func: Callable[..., Any], param: str) -> str | None:
    """The ``--option`` a typer command declares for its parameter ``param``, or None."""
    if param not in inspect.signature(func).parameters:
        return None
    try:
        hint = typing.get_type_hints(func, include_extras=True).get(param)
    except (NameError, TypeError):
        return None
    for meta in getattr(hint, "__metadata__", ()):
        if isinstance(meta, typer.models.OptionInfo):
            decls = [d for d in (meta.param_decls or ()) if d.startswith("--")]
            return decls[0] if decls else "--" + param.replace("_", "-")
    return None


def error_text(exc: SctlearnError, func: Callable[..., Any] | None = None) -> str:
    """The error's line, with the command's option in place of the parameter it names.

    A library error names the Python parameter at fault (``jobs: must be >= 1``); on the
    command line the user gave an option, so that is what the line names (``--jobs: …``).
    """
    param = getattr(exc, "param", None)
    flag = _option_of(func, param) if param and func is not None else None
    return f"{flag}: {exc.detail}" if flag else str(exc)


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
                raise fail(error_text(exc, func), exc.exit_code) from None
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


# ---------------------------------------------------------------------------- --quiet / --verbose
Quiet = Annotated[
    bool,
    typer.Option(
        "--quiet",
        "-q",
        help="Print no progress or status lines on stderr (warnings and errors still show).",
    ),
]
Verbose = Annotated[
    bool,
    typer.Option(
        "--verbose",
        "-v",
        help="Print more progress detail and the library's log (notes made while reading, "
        "fitting, segmenting) on stderr.",
    ),
]


@dataclass
class Verbosity:
    """How much a command prints on stderr besides its result, warnings and errors.

    Make one with :func:`verbosity` from the ``--quiet`` / ``--verbose`` options. ``status``
    lines (e.g. ``fitted segment 3/12 (41 s)``) show at the normal level, also when stderr is
    not a terminal, at most one per ``min_interval`` seconds unless ``force``; ``detail``
    lines only with ``--verbose``; nothing with ``--quiet``.

    Attributes
    ----------
    level : int
        0 quiet, 1 normal, 2 verbose.
    min_interval : float
        Shortest time between two rate-limited status lines, s.
    """

    level: int = 1
    min_interval: float = 2.0
    _start: float = field(default_factory=time.monotonic, repr=False)
    _last: float = field(default=-1e9, repr=False)

    @property
    def quiet(self) -> bool:
        return self.level == 0

    @property
    def verbose(self) -> bool:
        return self.level >= 2

    def elapsed(self) -> float:
        """Seconds since this object was made (the command started)."""
        return time.monotonic() - self._start

    def status(self, text: str, *, force: bool = False) -> bool:
        """Print ``text (N s)`` on stderr unless quiet; rate-limited unless ``force``.

        Returns True when the line was printed.
        """
        if self.quiet:
            return False
        now = time.monotonic()
        if not force and now - self._last < self.min_interval:
            return False
        self._last = now
        print(f"{text} ({self.elapsed():.0f} s)", file=sys.stderr, flush=True)
        return True

    def detail(self, text: str) -> None:
        """Print ``text`` on stderr with ``--verbose`` only."""
        if self.verbose:
            print(text, file=sys.stderr, flush=True)

    def __enter__(self) -> Verbosity:
        if self.verbose:
            logger = logging.getLogger("sctlearn")
            self._saved = (logger.level, _StderrHandler(level=logging.INFO))
            logger.addHandler(self._saved[1])
            logger.setLevel(logging.INFO)
        return self

    def __exit__(self, *exc: object) -> None:
        saved = getattr(self, "_saved", None)
        if saved is not None:
            logger = logging.getLogger("sctlearn")
            logger.removeHandler(saved[1])
            logger.setLevel(saved[0])
            self._saved = None

    def progress_bar(self, json_out: bool = False) -> bool:
        """Whether to draw a rich progress bar: not quiet, not ``--json``, stderr a terminal
        (outside a terminal use :meth:`status` lines instead)."""
        return not self.quiet and not json_out and sys.stderr.isatty()


def verbosity(
    quiet: bool = False, verbose: bool = False, *, min_interval: float = 2.0
) -> Verbosity:
    """A :class:`Verbosity` from the ``--quiet`` / ``--verbose`` flags.

    Use it as a context manager: with ``verbose``, inside the ``with`` block the
    ``sctlearn`` logger's INFO records are printed on stderr as ``info: …`` lines::

        with verbosity(quiet, verbose) as v:
            for k, seg in enumerate(segments):
                v.status(f"fitting segment {k + 1}/{len(segments)}")

    Raises
    ------
    ArgumentError
        Both flags given.
    """
    if quiet and verbose:
        raise ArgumentError("--quiet and --verbose exclude each other; give one")
    return Verbosity(level=0 if quiet else 2 if verbose else 1, min_interval=min_interval)


class _StderrHandler(logging.Handler):
    """``info: message`` lines on the current stderr (looked up per record, so test
    runners that swap ``sys.stderr`` capture them)."""

    def emit(self, record: logging.LogRecord) -> None:
        print(f"{record.levelname.lower()}: {record.getMessage()}", file=sys.stderr)
