"""Library errors name Python parameters; the CLI shows the option in their place."""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.errors import ArgumentError, SegmentationError
from sctlearn.fit.pipeline import check_backend

REPO = Path(__file__).resolve().parents[1]


def test_param_leads_the_message_and_survives_pickling():
    exc = ArgumentError("must be >= 1, got 0", param="jobs")
    assert str(exc) == "jobs: must be >= 1, got 0"
    assert (exc.param, exc.detail) == ("jobs", "must be >= 1, got 0")
    back = pickle.loads(pickle.dumps(SegmentationError("x needs y", param="method")))
    assert (
        type(back) is SegmentationError
        and back.param == "method"
        and str(back) == "method: x needs y"
    )
    assert pickle.loads(pickle.dumps(ArgumentError("plain"))).param is None


def test_library_says_the_parameter_and_the_cli_says_the_option(tmp_path):
    with pytest.raises(ArgumentError, match=r"^jobs: must be >= 1, got 0$"):
        check_backend("loky", 0, None)
    res = CliRunner().invoke(app, ["demo", "open-drawer", "--jobs", "0", "--out", str(tmp_path)])
    assert res.exit_code != 0
    assert "error: --jobs: must be >= 1, got 0" in res.stderr


def test_no_library_error_message_starts_with_a_flag():
    pattern = re.compile(r"""Error\(\s*f?["']--[a-z]""")
    offenders = [
        f"{p.relative_to(REPO)}:{i}"
        for p in (REPO / "sctlearn").rglob("*.py")
        if "cli" not in p.relative_to(REPO / "sctlearn").parts
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert offenders == []
