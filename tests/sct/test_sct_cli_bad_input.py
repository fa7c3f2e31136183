"""Every malformed-skill class through the CLI.

``sctlearn validate FILE --json`` reports each error with its path (exit 1), and commands
that load the skill (``show``) print exactly one ``error:`` line on stderr (exit 2, no
traceback). The library-level tests of the same inputs are in ``test_sct_skill_errors.py``
and ``test_sct_flatten.py``; the runtime-only inputs (binding to a class that lacks a frame,
a non-finite command to ``step``) have no CLI of their own besides ``sctlearn run`` and are
tested in ``test_sct_runtime.py``.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
import yaml
from cli_checks import one_error
from test_sct_skill_errors import BASE
from typer.testing import CliRunner

from sctlearn.cli import app
from tests.sct.conftest import distance_transition

runner = CliRunner()
AC = ("states", "approach", "active_constraints")
PRED = ("states", "approach", "transitions", 0, "predicates", 0, "aux_fct")


def _set(d: dict, keys: tuple, value) -> None:
    for k in keys[:-1]:
        d = d[k]
    d[keys[-1]] = value


def _orphan(d):
    d["states"]["orphan"] = {"transitions": [{"to": "exit", "predicates": [{"trigger": True}]}]}


def _no_exit(d):
    d["states"]["pull"]["transitions"] = [{"to": "approach", "predicates": [{"trigger": True}]}]


#: (id, mutation, error path, message start)
CASES = [
    (
        "unknown_state",
        lambda d: _set(d, ("states", "approach", "transitions", 0, "to"), "pul"),
        "states.approach.transitions[0].to",
        "unknown state 'pul'",
    ),
    ("unreachable", _orphan, "states.orphan", "state 'orphan' is unreachable"),
    ("no_exit", _no_exit, "start", "no path from start 'approach' to 'exit'"),
    (
        "unknown_frame",
        lambda d: _set(d, (*AC, 0, "reference"), "target.handle_frame"),
        "states.approach.active_constraints[0].reference",
        "unknown frame 'handle_frame'",
    ),
    (
        "unknown_entity",
        lambda d: _set(d, (*AC, 0, "reference"), "bottle.grasp_frame"),
        "states.approach.active_constraints[0].reference",
        "unknown entity 'bottle'",
    ),
    (
        "unknown_model",
        lambda d: _set(d, (*AC, 1, "explicit_model", "name"), "Pyramid"),
        "states.approach.active_constraints[1].explicit_model.name",
        "unknown constraint model 'Pyramid'",
    ),
    (
        "unknown_kwarg",
        lambda d: _set(d, (*AC, 1, "explicit_model", "kwargs", "radius"), 0.1),
        "states.approach.active_constraints[1].explicit_model.kwargs.radius",
        "Cone has no parameter 'radius'",
    ),
    (
        "mapping_entries",
        lambda d: _set(d, ("states", "pull", "input_mapping", 0, "mapping"), ["tx", 0, 0]),
        "states.pull.input_mapping[0].mapping",
        "expected 6 entries [x, y, z, rx, ry, rz], got 3",
    ),
    (
        "mapping_symbol",
        lambda d: _set(d, ("states", "pull", "input_mapping", 0, "mapping"), ["tw", 0, 0, 0, 0, 0]),
        "states.pull.input_mapping[0].mapping",
        "entry 0: unknown symbol 'tw'",
    ),
    (
        "range_lo_hi",
        lambda d: _set(d, (*PRED, "range"), [0.5, 0.1]),
        "states.approach.transitions[0].predicates[0].aux_fct.range",
        "lo > hi in range [0.5, 0.1]",
    ),
    (
        "unknown_class",
        lambda d: _set(d, ("entities", "target", "class"), "_spaceship"),
        "entities.target.class",
        "unknown object class '_spaceship'",
    ),
]


@pytest.mark.parametrize(
    ("mutate", "path", "message"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_sct_cli_malformed_skill(tmp_path: Path, mutate, path, message) -> None:
    d = copy.deepcopy(BASE)
    mutate(d)
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    res = runner.invoke(app, ["validate", str(f), "--json"])
    assert res.exit_code == 1, res.output
    rep = json.loads(res.stdout)
    assert rep["valid"] is False
    assert any(e["path"] == path and e["message"].startswith(message) for e in rep["errors"]), rep
    one_error(runner.invoke(app, ["show", str(f)]), f"bad.yaml: {path}: {message}")


def _write(d: Path, name: str, data: dict) -> Path:
    p = d / f"{name}.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _leaf(name: str, imported: str) -> dict:
    return {
        "name": name,
        "states": {
            "s": {
                "import_skill": imported,
                "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
            }
        },
    }


def test_sct_cli_import_cycle(tmp_path: Path) -> None:
    a = _write(tmp_path, "a", _leaf("a", "b"))
    _write(tmp_path, "b", _leaf("b", "a"))
    res = runner.invoke(app, ["validate", str(a), "--json"])
    assert res.exit_code == 1
    assert any(
        "import cycle: a -> b -> a" in e["message"] for e in json.loads(res.stdout)["errors"]
    )
    one_error(runner.invoke(app, ["show", str(a)]), "import cycle: a -> b -> a")


def test_sct_cli_name_clash_after_flattening(tmp_path: Path) -> None:
    _write(
        tmp_path,
        "sub",
        {
            "name": "sub",
            "states": {
                "orient": {"transitions": [{"to": "exit", "predicates": [{"trigger": True}]}]}
            },
        },
    )
    m = _write(
        tmp_path,
        "m",
        {
            "name": "m",
            "states": {
                "A": {
                    "import_skill": "sub",
                    "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
                },
                "A.orient": {"transitions": [{"to": "exit", "predicates": [{"trigger": True}]}]},
            },
        },
    )
    res = runner.invoke(app, ["validate", str(m), "--json"])
    assert res.exit_code == 1
    msgs = [e["message"] for e in json.loads(res.stdout)["errors"]]
    assert any("clashes" in x and "A.orient" in x for x in msgs), msgs
    one_error(runner.invoke(app, ["show", str(m)]), "clashes with an existing state")


def test_sct_cli_yaml_syntax_error_line_and_column(tmp_path: Path) -> None:
    f = tmp_path / "broken.yaml"
    f.write_text("states:\n  a:\n    transitions: [{to: exit\n  b: 1\n")
    res = runner.invoke(app, ["validate", str(f)])  # a validation report: exit 1, stdout
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert "broken.yaml: error: YAML syntax error at line 4, column 4" in res.stdout
    rep = json.loads(runner.invoke(app, ["validate", str(f), "--json"]).stdout)
    assert rep["valid"] is False and "line 4, column 4" in rep["errors"][0]["message"]
    one_error(runner.invoke(app, ["show", str(f)]), "broken.yaml: YAML syntax error at line 4")


def test_sct_cli_oscillating_pair_is_a_warning(tmp_path: Path) -> None:
    d = copy.deepcopy(BASE)
    d["states"]["pull"]["transitions"].append(distance_transition("approach", [0.005, "inf"]))
    f = _write(tmp_path, "osc", d)
    res = runner.invoke(app, ["validate", str(f), "--json"])
    assert res.exit_code == 0, res.output
    rep = json.loads(res.stdout)
    assert rep["valid"] is True and rep["errors"] == []
    assert any("approach" in json.dumps(w) and "pull" in json.dumps(w) for w in rep["warnings"])


def test_sct_cli_binding_lacks_frame(tmp_path: Path) -> None:
    (tmp_path / "o.yaml").write_text("_drawer_handle: {frames: {}}\n")
    res = runner.invoke(app, ["validate", "open_drawer", "--objects", str(tmp_path), "--json"])
    assert res.exit_code == 1
    msgs = [e["message"] for e in json.loads(res.stdout)["errors"]]
    assert any("unknown frame 'pre_grasp_frame'" in m for m in msgs), msgs
