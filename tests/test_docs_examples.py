"""The shell examples of the docs run as written.

Every ``$ sctlearn …`` line of a ```console block in ``docs/*.md`` (except ``sim.md``, whose
``run`` / ``record`` examples the simulator's tests cover) is run through typer's CliRunner,
page by page in a fresh directory where ``demos/`` points at the bundled demos (so files the
examples write never land in the repository). Globs are expanded like a shell would.
"""

from __future__ import annotations

import glob
import json
import re
import shlex
from pathlib import Path

import pytest
from typer.testing import CliRunner

from sctlearn.cli import app

REPO = Path(__file__).resolve().parents[1]
SKIP = {"sim.md"}
runner = CliRunner()


def commands(page: Path) -> list[str]:
    blocks = re.findall(r"```console\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)
    return [ln[2:].strip() for b in blocks for ln in b.splitlines() if ln.startswith("$ sctlearn ")]


PAGES = sorted(p for p in (REPO / "docs").glob("*.md") if p.name not in SKIP and commands(p))


def test_docs_area_pages_have_examples():
    names = {p.name for p in PAGES}
    assert {"io.md", "segment.md", "fit.md", "skills.md", "constraints.md"} <= names


def _argv(cmd: str) -> list[str]:
    out = []
    for tok in shlex.split(cmd)[1:]:
        hits = sorted(glob.glob(tok)) if any(c in tok for c in "*?[") else []
        out += hits or [tok]
    return out


#: pages whose examples take long; ``test_pipeline_bundled.py`` runs the same commands in
#: the default suite
SLOW = {"fit.md"}


@pytest.mark.parametrize(
    "page",
    [pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW else p for p in PAGES],
    ids=[p.name for p in PAGES],
)
def test_docs_console_examples_run(page, tmp_path, monkeypatch):
    (tmp_path / "demos").symlink_to(REPO / "demos", target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    for cmd in commands(page):
        res = runner.invoke(app, _argv(cmd))
        assert res.exit_code == 0, f"{page.name}: {cmd}\n{res.stderr}"
        assert "error:" not in res.stderr and "Traceback" not in res.output, cmd
        if "--json" in cmd:
            json.loads(res.stdout)


def test_docs_index_links_every_page():
    index = (REPO / "docs" / "index.md").read_text(encoding="utf-8")
    for page in (REPO / "docs").glob("*.md"):
        if page.name != "index.md":
            assert f"]({page.name})" in index, page.name
