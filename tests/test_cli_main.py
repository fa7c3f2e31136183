"""The console entry point: usage mistakes are one `error:` line, like every other error."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sctlearn import __version__
from sctlearn.cli import main
from sctlearn.cli._common import Quiet, Verbose, handle_errors, verbosity


def run_main(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("fit",), "error: Missing argument 'source'. (see 'sctlearn fit --help')"),
        (("info", "--bogus"), "error: no such option --bogus (see 'sctlearn info --help')"),
        (("nosuch",), "error: No such command 'nosuch'. (see 'sctlearn --help')"),
        (("run", "open_drawer", "--trials", "x"), "error: Invalid value for '--trials'"),
    ],
)
def test_usage_errors_are_one_line(capsys, args, message):
    code, out, err = run_main(capsys, *args)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(message)


def test_library_errors_keep_their_line(capsys, tmp_path):
    code, _, err = run_main(capsys, "info", str(tmp_path / "missing.mcap"))
    assert code == 2
    assert err.strip() == f"error: {tmp_path / 'missing.mcap'}: no such file or directory"


def test_version_and_success_exit_zero(capsys):
    code, out, _ = run_main(capsys, "--version")
    assert code == 0
    assert out.strip() == f"sctlearn {__version__}"


def test_python_dash_m(repo_dir):
    proc = subprocess.run(
        [sys.executable, "-m", "sctlearn", "info", "--bogus"],
        capture_output=True,
        text=True,
        cwd=repo_dir,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: no such option")
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    ("args", "suggestion"),
    [
        (("fit", "--ouut", "x"), "did you mean --out?"),
        (("fit", "--jbs", "2", "x"), "did you mean --jobs?"),
        (("info", "--pose-tpic", "/p", "x"), "did you mean --pose-topic?"),
        (("segment", "--objetc", "a", "x"), "did you mean --object?"),
    ],
)
def test_typo_option_suggests_the_closest(capsys, args, suggestion):
    code, out, err = run_main(capsys, *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1
    assert err.startswith(f"error: no such option {args[1]}; {suggestion} (see 'sctlearn")


def test_unrelated_option_gets_no_wild_guess(capsys):
    code, _, err = run_main(capsys, "fit", "--bogus")
    assert code == 2 and "did you mean" not in err and "Possible options" not in err
    assert err.strip() == "error: no such option --bogus (see 'sctlearn fit --help')"


def _help(*args: str) -> str:
    from typer.testing import CliRunner

    from sctlearn.cli import app

    res = CliRunner().invoke(app, [*args, "--help"], env={"COLUMNS": "200", "NO_COLOR": "1"})
    assert res.exit_code == 0, res.output
    return res.output


def _command_names() -> list[str]:
    import typer

    from sctlearn.cli import app

    return list(typer.main.get_command(app).commands)


def test_help_has_no_type_placeholders():
    """typer writes ``<bool>`` for flags and ``<list[Path]>`` for arguments; we print click's
    plain style (nothing for a flag, ``PATH``, ``INTEGER``) and ``SOURCE`` in the usage."""
    import re

    for cmd in ["", *_command_names()]:
        text = _help(*([cmd] if cmd else []))
        bad = re.findall(r"<(?:bool|int|float|str|path|list\[[^\]]*\])>|\{[a-z_]+\}", text)
        assert not bad, (cmd, bad)
    assert "Usage: sctlearn fit [OPTIONS] SOURCE" in _help("fit")


def test_top_level_descriptions_end_at_a_sentence_end():
    import typer

    from sctlearn.cli import _first_sentence, app

    for name, cmd in typer.main.get_command(app).commands.items():
        # what the command list shows: short_help, else the help's first paragraph
        short = cmd.short_help or " ".join((cmd.help or "").split("\n\n")[0].split())
        assert short and short.endswith((".", ")", "?", "!")) and "\n" not in short, (name, short)
        assert _first_sentence(short) == short, (name, short)  # one sentence


def test_first_sentence_skips_abbreviations():
    from sctlearn.cli import _first_sentence

    text = "Fit KMPs (thesis ch. 7, eq. 7.1), e.g. on a pour. Then more.\n\nOther paragraph."
    assert _first_sentence(text) == "Fit KMPs (thesis ch. 7, eq. 7.1), e.g. on a pour."
    assert _first_sentence("No full stop here") == "No full stop here"


def test_every_command_help_has_an_example():
    import typer

    from sctlearn.cli import app

    for name, cmd in typer.main.get_command(app).commands.items():
        if getattr(cmd, "commands", None):  # a group (kmp): its own page lists its commands
            continue
        assert "Example" in _help(name), name


def test_json_commands_are_listed_in_the_top_level_help():
    from sctlearn.cli import json_commands

    names = json_commands()
    assert {"info", "validate", "show", "segment", "fit"} <= set(names)
    assert "schema" not in names  # prints JSON always; it has no --json switch
    top = " ".join(_help().split())
    assert f"Commands with --json (for scripts): {', '.join(names)}." in top


def test_shell_completion_script_and_completions(repo_dir):
    import os

    # The script as `--show-completion` prints it, asked for by name: `--show-completion`
    # itself detects the shell from the parent process, which fails under `sh` (CI jobs).
    proc = subprocess.run(
        [sys.executable, "-c", "from sctlearn.cli import main; main()"],
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, "_SCTLEARN_COMPLETE": "source_bash"},
    )
    assert proc.returncode == 0 and "complete -o default -F" in proc.stdout
    env = {**os.environ, "_SCTLEARN_COMPLETE": "complete_bash", "COMP_CWORD": "1"}
    done = subprocess.run(
        [sys.executable, "-c", "from sctlearn.cli import main; main()"],
        capture_output=True,
        text=True,
        check=False,
        env={**env, "COMP_WORDS": "sctlearn se"},
    )
    assert done.stdout.split() == ["segment"], done.stderr
    done = subprocess.run(
        [sys.executable, "-c", "from sctlearn.cli import main; main()"],
        capture_output=True,
        text=True,
        check=False,
        env={**env, "COMP_WORDS": "sctlearn fit --ou", "COMP_CWORD": "2"},
    )
    assert "--out" in done.stdout.split()


def _verbosity_app():
    import logging

    import typer

    app = typer.Typer()

    @app.command()
    @handle_errors
    def work(quiet: Quiet = False, verbose: Verbose = False) -> None:
        with verbosity(quiet, verbose, min_interval=3600.0) as v:
            for k in range(3):
                v.status(f"step {k + 1}/3")  # rate-limited: only the first shows
                v.detail(f"detail {k + 1}")
                logging.getLogger("sctlearn.fit").info("note %d", k + 1)
            v.status("done", force=True)
        typer.echo("result")

    @app.command()
    def other() -> None:
        pass

    return app


@pytest.mark.parametrize(
    ("flags", "stderr_lines"),
    [
        ((), ["step 1/3 (0 s)", "done (0 s)"]),
        (("--quiet",), []),
        (
            ("--verbose",),
            [
                "step 1/3 (0 s)",
                "detail 1",
                "info: note 1",
                "detail 2",
                "info: note 2",
                "detail 3",
                "info: note 3",
                "done (0 s)",
            ],
        ),
    ],
)
def test_quiet_verbose_helper(flags, stderr_lines):
    """The shared --quiet/--verbose options: status lines (also outside a terminal,
    rate-limited), detail and log lines with --verbose, nothing with --quiet."""
    import logging

    from typer.testing import CliRunner

    res = CliRunner().invoke(_verbosity_app(), ["work", *flags])
    assert res.exit_code == 0, res.output
    assert res.stdout == "result\n"
    assert res.stderr.splitlines() == stderr_lines
    logger = logging.getLogger("sctlearn")
    assert logger.level == logging.NOTSET and not logger.handlers  # restored after the command


def test_quiet_and_verbose_together_is_one_error():
    from cli_checks import one_error
    from typer.testing import CliRunner

    res = CliRunner().invoke(_verbosity_app(), ["work", "-q", "-v"])
    one_error(res, "--quiet and --verbose exclude each other")
