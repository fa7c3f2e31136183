"""Docs vs. reality: ``--json`` output of every command on the bundled demos and library skills.

For each command the output must (a) hold every key its command requires and (b) use only keys
that its section of ``docs/cli.md`` documents (every key of the real output, at every nesting
level, appears quoted in that section). ``run`` / ``record`` are covered by the simulator's
own tests.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from sctlearn.cli import app

REPO = Path(__file__).resolve().parents[1]
DRAWER = sorted(str(p) for p in (REPO / "demos" / "open_drawer").glob("*.mcap"))
OBJECT = "drawer_handle$0"

runner = CliRunner()


def section(cmd: str) -> str:
    text = (REPO / "docs" / "cli.md").read_text(encoding="utf-8")
    m = re.search(rf"^## sctlearn {cmd}\n(.*?)(?=^## |\Z)", text, flags=re.S | re.M)
    assert m, f"docs/cli.md has no '## sctlearn {cmd}' section"
    return m.group(1)


def keys(obj, skip: frozenset[str] = frozenset()) -> set[str]:
    """Every dict key at every nesting level (not descending into keys listed in ``skip``)."""
    out: set[str] = set()
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.add(k)
            if k not in skip:
                out |= keys(v, skip)
    elif isinstance(obj, list):
        for v in obj:
            out |= keys(v, skip)
    return out


def undocumented(doc: dict, cmd: str, skip: frozenset[str] = frozenset()) -> list[str]:
    sec = section(cmd)
    return sorted(k for k in keys(doc, skip) if f'"{k}"' not in sec and f"`{k}`" not in sec)


def run_json(*args: str):
    res = runner.invoke(app, [*args, "--json"])
    assert res.exit_code == 0, res.stderr
    return json.loads(res.stdout)


def test_docs_info_json_shape():
    doc = run_json("info", *DRAWER[:2])
    f = doc["files"][0]
    required = {"path", "duration_s", "topics", "pose_topic", "wrench_topic", "trigger_topic"}
    assert required | {"n_poses"} <= set(f)
    assert set(f["topics"][0]) >= {"name", "schema", "encoding", "count"}
    assert f["pose_topic"] == "/ee_pose" and f["n_poses"] == 745
    assert undocumented(doc, "info") == []


@pytest.fixture(scope="module")
def segments(tmp_path_factory):
    out = tmp_path_factory.mktemp("docs_cli") / "segments.json"
    doc = run_json("segment", *DRAWER, "--object", OBJECT, "--out", str(out))
    assert json.loads(out.read_text()) == doc
    return out, doc


def test_docs_segment_json_shape(segments):
    _, doc = segments
    assert {"demos", "segments"} <= set(doc)
    assert set(doc["demos"][0]) >= {"path", "n_poses"}
    assert set(doc["segments"][0]) >= {"index", "event", "ranges", "times"}
    assert undocumented(doc, "segment", frozenset({"params"})) == []
    # the params block is documented with the segments.json format in segment.md
    fmt = (REPO / "docs" / "segment.md").read_text(encoding="utf-8")
    assert sorted(k for k in doc["params"] if f"`{k}`" not in fmt and f'"{k}"' not in fmt) == []


def test_docs_fit_json_shape(segments, tmp_path):
    path, _ = segments
    doc = run_json(
        "fit",
        str(path),
        "--models",
        "Line,Prismatic,Cone",
        "--restarts",
        "1",
        "--out",
        str(tmp_path / "fits.json"),
    )
    seg = doc["segments"][3]
    assert {"index", "n_poses", "surfaces", "volumes", "suggested"} <= set(seg)
    assert set(seg["surfaces"][0]) >= {"model", "cost", "params"}
    assert set(seg["suggested"]) == {"surface", "volume"}
    # model parameters are documented per model in constraints.md, not in cli.md
    assert undocumented(doc, "fit", frozenset({"params"})) == []


def test_docs_validate_json_shape():
    one = run_json("validate", "open_drawer")
    assert set(one) >= {"valid", "errors", "warnings"} and one["valid"] is True
    many = run_json("validate", "open_drawer", "pick")
    assert isinstance(many, list) and [r["skill"] for r in many] == ["open_drawer", "pick"]
    assert undocumented(one, "validate") == []


def test_docs_show_json_shape():
    doc = run_json("show", "open_drawer")
    assert set(doc) == {"skill", "start", "states", "format", "text"}
    assert doc["format"] == "text" and doc["start"] in doc["states"]


def test_docs_schema_is_json():
    res = runner.invoke(app, ["schema"])
    assert res.exit_code == 0
    sch = json.loads(res.stdout)
    assert "states" in sch["properties"]
    assert "2020-12" in section("schema")
