"""The ``sctlearn`` command line: a thin typer shell over the library.

Each command lives in its own module of this package and registers itself on :data:`app`
through a ``register(app)`` function; the modules are listed in :data:`COMMAND_MODULES`.
"""

from __future__ import annotations

import difflib
import importlib
import re
import sys
from contextlib import nullcontext

import typer

try:  # typer >= 0.22 vendors click; older releases depend on it
    from typer._click import exceptions as click_exceptions
except ImportError:  # pragma: no cover - depends on the installed typer
    from click import exceptions as click_exceptions

from sctlearn import __version__
from sctlearn.io.atomic import output_group

app = typer.Typer(
    name="sctlearn",
    help=(
        "Turn recorded robot demonstrations into Shared Control Template (SCT) skills and run "
        "them on a simulated EDAN assistive arm.\n\n"
        "Every command that produces a result has --json for scripts; errors are one line "
        "on stderr with a non-zero exit code."
    ),
    no_args_is_help=True,
    add_completion=True,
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
    "demo",
    "rank",
    "build",
    "kmp",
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


# ---------------------------------------------------------------------------- help text
def _first_sentence(text: str) -> str:
    """The first sentence of a docstring's first paragraph, on one line."""
    para = " ".join(text.strip().split("\n\n", 1)[0].split())
    for m in re.finditer(r"[.!?](?=\s|$)", para):
        word = para[: m.start()].rsplit(None, 1)[-1].lower() if para[: m.start()].strip() else ""
        if word.lstrip("(") not in _ABBREVIATIONS:
            return para[: m.end()]
    return para


#: Words ending in a full stop that do not end a sentence ("e.g.", "thesis ch. 7", "eq. 6.1").
_ABBREVIATIONS = {"e.g", "i.e", "cf", "vs", "ch", "eq", "eqs", "fig", "figs", "sec", "no", "approx"}


def _short_helps(typer_app: typer.Typer) -> None:
    """Each command's line in ``sctlearn --help``: its first sentence, ending at its end."""
    for info in typer_app.registered_commands:
        if info.short_help is None:
            doc = info.help or (info.callback.__doc__ if info.callback else None) or ""
            if doc.strip():
                info.short_help = _first_sentence(doc)
    for group in typer_app.registered_groups:  # sub-commands of groups (``sctlearn kmp …``)
        if group.typer_instance is not None:
            _short_helps(group.typer_instance)


_short_helps(app)


def json_commands(typer_app: typer.Typer | None = None) -> list[str]:
    """Names of the commands that take ``--json`` (listed in ``sctlearn --help``)."""
    group = typer.main.get_command(typer_app or app)
    return [
        name
        for name, cmd in group.commands.items()  # type: ignore[attr-defined]
        if any("--json" in p.opts for p in cmd.params)
    ]


app.info.help = (
    "Turn recorded robot demonstrations into Shared Control Template (SCT) skills and run "
    "them on a simulated EDAN assistive arm.\n\n"
    f"Commands with --json (for scripts): {', '.join(json_commands())}. Errors are one line "
    "on stderr with a non-zero exit code; --install-completion adds shell completion."
)

_TYPE_WORDS = {"str": "TEXT", "int": "INTEGER", "float": "FLOAT", "path": "PATH", "bool": ""}


def _plain_type(param, ctx) -> str | None:  # noqa: ANN001 - typer's parameter classes
    """Help placeholder in click's style (``PATH``, ``INTEGER``, ``PATH...``), none for flags,
    instead of typer's ``<bool>`` / ``<list[Path]>``."""
    if param.metavar is not None:
        return param.metavar
    if getattr(param, "is_flag", False):
        return None
    label = _TyperParameter.display_type(param, ctx).strip("<>")
    many = param.nargs != 1 or getattr(param, "multiple", False)
    if label.startswith("list[") and label.endswith("]"):
        label, many = label[5:-1], True
    if "|" in label:  # choices
        word = f"[{label}]"
    else:
        word = _TYPE_WORDS.get(label.lower(), label.upper())
    if not word:
        return None
    # an argument's name column already ends in "..." when it takes several values
    return word + ("..." if many and not isinstance(param, TyperArgument) else "")


def _usage_name(self) -> str:  # noqa: ANN001
    """``SOURCE`` / ``[OUT]`` / ``FILES...`` in the usage line (typer writes ``{source}``)."""
    name = (self.metavar or self.name or "").upper()
    name = name if self.required else f"[{name}]"
    return name + ("..." if self.nargs != 1 else "")


try:  # typer's help classes; older releases print click's style already
    from typer.core import TyperArgument, TyperOption, _TyperParameter

    TyperOption.display_type_rich = _plain_type  # type: ignore[method-assign]
    TyperArgument.display_type_rich = _plain_type  # type: ignore[method-assign]
    if hasattr(TyperArgument, "_usage_display_name"):
        TyperArgument._usage_display_name = _usage_name  # type: ignore[method-assign]
except ImportError:  # pragma: no cover - depends on the installed typer
    pass


# ---------------------------------------------------------------------------- usage errors
def _option_names(ctx) -> list[str]:  # noqa: ANN001 - a click context
    return sorted(
        o for p in ctx.command.params for o in (*p.opts, *p.secondary_opts) if o.startswith("--")
    )


def _usage_message(exc: click_exceptions.UsageError) -> str:
    """One line for a usage mistake; an unknown option gets the closest real one."""
    if isinstance(exc, click_exceptions.NoSuchOption) and exc.ctx is not None:
        names = {o.lstrip("-"): o for o in _option_names(exc.ctx)}
        typed = exc.option_name.lstrip("-")
        close = difflib.get_close_matches(typed, list(names), n=1, cutoff=0.6)
        hint = f"; did you mean {names[close[0]]}?" if close else ""
        return f"no such option {exc.option_name}{hint}"
    return " ".join(exc.format_message().split())


#: Commands whose files (``--out``, ``--plot``, ``--record``, meshes) are written as one group.
GROUPED_OUTPUTS = frozenset({"segment", "fit", "run", "record", "rank", "kmp"})


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point.

    Usage mistakes (unknown option, missing argument, bad value) are printed like every other
    error: one ``error: …`` line on stderr naming the command's ``--help``, exit code 2.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        # the output files of a writing command replace the old ones together or not at all
        # (io.atomic.output_group); `demo` swaps a whole report folder in by itself
        group = output_group() if args[:1] and args[0] in GROUPED_OUTPUTS else nullcontext()
        with group as outputs:
            code = app(args=args, prog_name="sctlearn", standalone_mode=False)
            if outputs is not None and code not in (0, None):
                outputs.discard()
    except click_exceptions.NoArgsIsHelpError as exc:
        # `sctlearn` or `sctlearn CMD` alone: show the help, as click would
        print(exc.format_message(), file=sys.stderr)
        sys.exit(exc.exit_code)
    except click_exceptions.UsageError as exc:
        where = exc.ctx.command_path if exc.ctx is not None else "sctlearn"
        print(f"error: {_usage_message(exc)} (see '{where} --help')", file=sys.stderr)
        sys.exit(exc.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        print("error: aborted", file=sys.stderr)
        sys.exit(130)
    except click_exceptions.ClickException as exc:
        print(f"error: {' '.join(exc.format_message().split())}", file=sys.stderr)
        sys.exit(exc.exit_code)
    sys.exit(code if isinstance(code, int) else 0)


__all__ = ["app", "main", "COMMAND_MODULES", "json_commands"]
