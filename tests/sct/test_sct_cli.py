"""``sctlearn validate``, ``show`` and ``schema`` through typer's CliRunner."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from sctlearn.cli import app
from tests.sct.conftest import LIBRARY_SKILLS

LIBRARY = LIBRARY_SKILLS


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def test_validate_all_library_skills(runner: CliRunner) -> None:
    res = runner.invoke(app, ["validate", *LIBRARY, "--json"])
    assert res.exit_code == 0, res.output
    reports = json.loads(res.stdout)
    assert [r["valid"] for r in reports] == [True] * len(LIBRARY)
    assert all(r["errors"] == [] and r["warnings"] == [] for r in reports)


def test_validate_reports_path_qualified_errors(runner: CliRunner, tmp_path: Path) -> None:
    d = yaml.safe_load((Path(__file__).parents[2] / "library/skills/open_drawer.yaml").read_text())
    d["states"]["approach"]["transitions"][0]["to"] = "pul"
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    res = runner.invoke(app, ["validate", str(p), "--json"])
    assert res.exit_code == 1
    rep = json.loads(res.stdout)
    assert rep["valid"] is False
    assert {"path": "states.approach.transitions[0].to", "message": "unknown state 'pul'"} in rep[
        "errors"
    ]
    res = runner.invoke(app, ["validate", str(p)])
    assert res.exit_code == 1
    assert "error: states.approach.transitions[0].to: unknown state 'pul'" in res.stdout


def test_validate_with_objects_dir(runner: CliRunner, tmp_path: Path) -> None:
    (tmp_path / "o.yaml").write_text("_drawer_handle: {frames: {}}\n")
    res = runner.invoke(app, ["validate", "open_drawer", "--objects", str(tmp_path), "--json"])
    assert res.exit_code == 1
    msgs = [e["message"] for e in json.loads(res.stdout)["errors"]]
    assert any("unknown frame 'pre_grasp_frame'" in m for m in msgs), msgs


def test_validate_missing_file(runner: CliRunner) -> None:
    res = runner.invoke(app, ["validate", "does_not_exist.yaml"])
    assert res.exit_code == 2
    assert res.stderr.startswith("error: ") and "Traceback" not in res.stderr


def test_show_formats(runner: CliRunner) -> None:
    res = runner.invoke(app, ["show", "open_cabinet"])
    assert res.exit_code == 0
    assert (
        "state reach.orient [start]" in res.stdout
        and "constraint  Cone(apex=target.pre_grasp_frame(axis=position)" in res.stdout
    )
    assert "-> hook" in res.stdout
    res = runner.invoke(app, ["show", "pour", "--format", "mermaid"])
    assert res.exit_code == 0 and res.stdout.startswith("stateDiagram-v2")
    assert "s_pour --> s_upright" in res.stdout
    res = runner.invoke(app, ["show", "pick", "-f", "dot"])
    assert (
        res.exit_code == 0
        and res.stdout.startswith('digraph "pick"')
        and res.stdout.rstrip().endswith("}")
    )
    res = runner.invoke(app, ["show", "pick", "--json"])
    doc = json.loads(res.stdout)
    assert (
        doc["start"] == "approach" and doc["format"] == "text" and "state approach" in doc["text"]
    )


def test_show_bad_format_and_bad_skill(runner: CliRunner, tmp_path: Path) -> None:
    res = runner.invoke(app, ["show", "pick", "--format", "png"])
    assert res.exit_code == 2 and "error: --format must be one of text, mermaid, dot" in res.stderr
    p = tmp_path / "broken.yaml"
    p.write_text("states: [\n")
    res = runner.invoke(app, ["show", str(p)])
    assert res.exit_code == 2
    assert res.stderr.strip().startswith("error: broken.yaml: YAML syntax error at line")
    assert len(res.stderr.strip().splitlines()) == 1


def test_schema(runner: CliRunner, tmp_path: Path) -> None:
    res = runner.invoke(app, ["schema"])
    assert res.exit_code == 0
    sch = json.loads(res.stdout)
    assert sch["$schema"].endswith("2020-12/schema") and "states" in sch["properties"]
    out = tmp_path / "skill.schema.json"
    res = runner.invoke(app, ["schema", "-o", str(out)])
    assert res.exit_code == 0 and json.loads(out.read_text()) == sch


def test_schema_accepts_library_skills_and_rejects_typos() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from sctlearn.sct import skill_schema

    sch = skill_schema()
    for name in LIBRARY:
        d = yaml.safe_load((Path(__file__).parents[2] / f"library/skills/{name}.yaml").read_text())
        jsonschema.validate(d, sch)
    d["states"]["sip"]["transitoins"] = []
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(d, sch)


def test_docs_example_runs() -> None:
    """The Python example of docs/skills.md is executed as written."""
    import re

    from sctlearn.sct import library_dir

    if not (library_dir() / "worlds" / "kitchen.yaml").is_file():
        pytest.skip("library/worlds/kitchen.yaml is not present")
    text = (Path(__file__).parents[2] / "docs" / "skills.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "docs/skills.md", "exec"), {})
