"""``sctlearn demo`` on the command line: the summary table, ``--json``, stage lines on stderr,
and the ``--json`` shape documented in ``docs/cli.md``."""

from __future__ import annotations

import json
import re
from pathlib import Path

from typer.testing import CliRunner

import sctlearn.demo
from sctlearn.cli import app
from sctlearn.demo import StageEvent

REPO = Path(__file__).resolve().parents[2]
runner = CliRunner()


def _fake_run(summary):
    def run_demo(tasks, out, trials, jobs, seed, progress):
        assert tasks == ["open-drawer"] and trials == 3 and jobs == 1 and seed == 5
        progress(StageEvent("open-drawer", "fit"))
        progress(StageEvent("open-drawer", "fit", 12.34, "suggested Cone/Cylinder"))
        return summary

    return run_demo


def test_cli_prints_the_summary_table(small_report, monkeypatch):
    monkeypatch.setattr(sctlearn.demo, "run_demo", _fake_run(small_report["summary"]))
    res = runner.invoke(app, ["demo", "open-drawer", "--trials", "3", "--jobs", "1", "--seed", "5"])
    assert res.exit_code == 0, res.stderr
    assert re.search(r"open-drawer\s+fit\s+12\.3 s\s+suggested Cone/Cylinder", res.stderr)
    assert "open-drawer" in res.stdout and "index.html" in res.stdout
    for col in ("segments", "models", "transferred", "learned", "library", "shared/direct"):
        assert col in res.stdout


def test_cli_json_is_summary_json(small_report, monkeypatch):
    monkeypatch.setattr(sctlearn.demo, "run_demo", _fake_run(small_report["summary"]))
    res = runner.invoke(
        app, ["demo", "open-drawer", "--trials", "3", "--jobs", "1", "--seed", "5", "--json"]
    )
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc == json.loads((small_report["out"] / "summary.json").read_text())


def _keys(obj):
    """Every key at every level, except the ``role/user`` keys of ``trials``."""
    out = set()
    if isinstance(obj, dict):
        for k, v in obj.items():
            if "/" not in k:
                out.add(k)
            out |= _keys(v)
    elif isinstance(obj, list):
        for v in obj:
            out |= _keys(v)
    return out


def test_docs_cli_documents_the_json_shape(small_report):
    text = (REPO / "docs" / "cli.md").read_text(encoding="utf-8")
    m = re.search(r"^## sctlearn demo\n(.*?)(?=^## |\Z)", text, flags=re.S | re.M)
    assert m, "docs/cli.md has no '## sctlearn demo' section"
    doc = json.loads((small_report["out"] / "summary.json").read_text())
    missing = sorted(k for k in _keys(doc) if f'"{k}"' not in m.group(1))
    assert missing == []


def test_help_names_the_report():
    res = runner.invoke(app, ["demo", "--help"])
    assert res.exit_code == 0
    assert "index.html" in res.stdout and "--trials" in res.stdout


def test_summary_table_is_not_cut_when_piped(small_report, monkeypatch):
    """Not a terminal (a pipe, a file): the table is as wide as it needs, every cell whole."""
    import copy

    summary = copy.deepcopy(small_report["summary"])
    t = summary.tasks[0]
    t.models = [
        {"segment": k, "surface": "AxialRotation", "volume": "CurvedFunnel"} for k in range(5)
    ]
    t.top_transferred = [{"segment": k + 1, "state": "open_drawer.push_forward"} for k in range(5)]
    monkeypatch.setattr(sctlearn.demo, "run_demo", _fake_run(summary))
    res = runner.invoke(app, ["demo", "open-drawer", "--trials", "3", "--jobs", "1", "--seed", "5"])
    assert res.exit_code == 0, res.stderr
    models = ", ".join(["AxialRotation/CurvedFunnel"] * 5)
    states = ", ".join(["open_drawer.push_forward"] * 5)
    rows = [ln for ln in res.stdout.splitlines() if ln.startswith("open-drawer")]
    assert len(rows) == 1 and models in rows[0] and states in rows[0]
    assert "…" not in res.stdout
    assert len(rows[0]) > 120  # wider than the 120 columns of a terminal-less console
