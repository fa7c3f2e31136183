"""The console entry point: usage mistakes are one `error:` line, like every other error."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sctlearn import __version__
from sctlearn.cli import main


def run_main(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("fit",), "error: Missing argument 'source'. (see 'sctlearn fit --help')"),
        (("info", "--bogus"), "error: No such option: --bogus"),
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
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: No such option")
    assert "Traceback" not in proc.stderr
