"""Assertions shared by the CLI bad-input tests (importable because ``tests/`` holds the
root ``conftest.py`` and is therefore on ``sys.path``)."""

from __future__ import annotations

from typing import Any


def one_error(res: Any, fragment: str) -> str:
    """Assert a failed command printed exactly one ``error:`` line containing ``fragment``.

    Also: exit code 2, no traceback anywhere, no exception other than ``SystemExit``.
    Returns the error line.
    """
    assert res.exit_code == 2, (res.exit_code, res.stdout, res.stderr)
    assert "Traceback" not in res.output and "Traceback" not in res.stderr
    assert res.exception is None or isinstance(res.exception, SystemExit)
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, res.stderr
    assert fragment in lines[0], lines[0]
    return lines[0]
