"""Hierarchical FSM flattening (thesis §4.4.3): state import precedence and skill import."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from sctlearn.errors import SkillError
from sctlearn.sct import ObjectDatabase, check_skill, load_skill
from tests.sct.conftest import LIBRARY_BINDINGS, on_trigger

EMPTY_ODB = ObjectDatabase.from_dict({})

SUB = {
    "schema_version": 1,
    "name": "sub",
    "entities": {"target": {}},
    "states": {
        "orient": {
            "parameters": {
                "k_trans": 0.05,
                "EE_config": {"entity": "target", "config_name": "pre"},
            },
            "input_mapping": [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}],
            "active_constraints": [{"mapping": ["x", "x", "x", 0, 0, 0]}],
            "transitions": [{"to": "approach", "predicates": [{"timeout": 1.0}]}],
        },
        "approach": {
            "input_mapping": [{"mapping": [".5tx", 0, 0, 0, 0, 0]}],
            "transitions": [{"to": "proceed", "predicates": [{"timeout": 2.0}]}],
        },
        "proceed": {"transitions": [{"to": "exit", "predicates": [{"trigger": True}]}]},
    },
}


def _beyond(to: str, dist: float) -> dict:
    """A transition to ``to`` once EE is more than ``dist`` m from the world origin."""
    aux = {"frame": "EE", "reference": "world", "mapping": [1, 1, 1, 0, 0, 0]}
    return {"to": to, "predicates": [{"aux_fct": {**aux, "range": [dist, "inf"]}}]}


def _skill(name: str, states: dict, *entities: str) -> dict:
    """Skill file ``name`` with ``states`` and the class-less ``entities``."""
    return {"name": name, "entities": {e: {} for e in entities}, "states": states}


def _write(d: Path, name: str, data: dict) -> Path:
    p = d / f"{name}.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def _importer(to: str = "exit", entities: bool = True, **states: dict) -> dict:
    """Skill 'm' whose state A imports skill 'sub' and goes on to ``to`` on a trigger."""
    d: dict = {"name": "m", "states": {"A": on_trigger(to, import_skill="sub"), **states}}
    if entities:
        d["entities"] = {"target": {}}
    return d


def test_skill_import_reproduces_section_4_4_3_example(tmp_path: Path) -> None:
    """A imports sub: A.orient, A.approach, A.proceed replace A; A's transitions to B are copied
    onto each new state (after the sub-skill's own), transitions to A go to A.orient."""
    _write(tmp_path, "sub", SUB)
    main = {
        "schema_version": 1,
        "name": "main",
        "entities": {"target": {}},
        "start": "A",
        "states": {
            "A": {
                "import_skill": "sub",
                "parameters": {"k_rot": 0.2},
                "active_constraints": [{"mapping": ["x", "x", 0.5, "x", "x", "x"]}],
                "transitions": [
                    {"to": "B", "predicates": [{"trigger": True}]},
                    {"to": "orient", "from": "proceed", "predicates": [{"timeout": 9.0}]},
                ],
            },
            "B": {
                "transitions": [
                    {"to": "A", "predicates": [{"timeout": 3.0}]},
                    {"to": "exit", "predicates": [{"timeout": 4.0}]},
                ]
            },
        },
    }
    p = _write(tmp_path, "main", main)
    sk = load_skill(p, EMPTY_ODB)
    assert list(sk.states) == ["A.orient", "A.approach", "A.proceed", "A.exit", "B"]
    assert sk.start == "A.orient"
    # own transitions first (renamed), then A's
    assert [t.to for t in sk.states["A.orient"].transitions] == ["A.approach", "B"]
    assert [t.to for t in sk.states["A.approach"].transitions] == ["A.proceed", "B"]
    assert [t.to for t in sk.states["A.proceed"].transitions] == ["A.exit", "B", "A.orient"]
    assert [t.to for t in sk.states["A.exit"].transitions] == ["B"]
    assert [t.to for t in sk.states["B"].transitions] == ["A.orient", "exit"]
    # state-import precedence: A's parameters override, its constraints are layered after
    o = sk.states["A.orient"]
    assert o.parameters["k_trans"] == 0.05 and o.parameters["k_rot"] == 0.2
    kinds = [c.fixed for c in o.active_constraints]
    assert kinds[0][3:] == (0.0, 0.0, 0.0) and kinds[1][2] == 0.5
    # A gives no input mapping: the sub-state's mapping is kept
    np.testing.assert_array_equal(sk.states["A.approach"].mappings[0].matrix[0], [0.5, 0, 0])


def test_state_import_precedence(tmp_path: Path) -> None:
    """§4.4.3.1: parameters override key by key, an input mapping replaces, constraints layer."""
    _write(tmp_path, "sub", SUB)
    b = on_trigger(
        "c",
        import_state={"skill": "sub", "state": "orient"},
        parameters={"k_trans": 0.02},
        input_mapping=[{"mapping": [0, 0, "tz", 0, 0, 0]}],
        active_constraints=[{"mapping": [0.1, "x", "x", "x", "x", "x"]}],
    )
    main = _skill("m", {"b": b, "c": on_trigger("exit", import_state="b")}, "target")
    sk = load_skill(_write(tmp_path, "m", main), EMPTY_ODB)
    b = sk.states["b"]
    assert b.parameters["k_trans"] == 0.02
    assert b.parameters["EE_config"] == {"entity": "target", "config_name": "pre"}
    assert len(b.mappings) == 1
    np.testing.assert_array_equal(b.mappings[0].matrix[2], [0, 0, 1])
    assert [c.fixed[0] for c in b.active_constraints] == [None, 0.1]
    # transitions are not imported; c adopts b (same skill) with its own transitions
    assert [t.to for t in b.transitions] == ["c"]
    c = sk.states["c"]
    assert [t.to for t in c.transitions] == ["exit"]
    assert len(c.active_constraints) == 2


def test_import_cycle_is_reported(tmp_path: Path) -> None:
    _write(tmp_path, "a", {"name": "a", "states": {"s": on_trigger("exit", import_skill="b")}})
    _write(tmp_path, "b", {"name": "b", "states": {"t": on_trigger("exit", import_skill="a")}})
    _, issues = check_skill(tmp_path / "a.yaml", EMPTY_ODB)
    assert any("import cycle: a -> b -> a" in e.message for e in issues.errors), issues.errors
    with pytest.raises(SkillError, match="import cycle"):
        load_skill(tmp_path / "a.yaml", EMPTY_ODB)


def test_state_import_cycle_within_a_skill(tmp_path: Path) -> None:
    d = {
        "name": "c",
        "states": {
            "a": on_trigger("exit", import_state="b"),
            "b": on_trigger("a", import_state="a"),
        },
    }
    _, issues = check_skill(_write(tmp_path, "c", d), EMPTY_ODB)
    assert any("import cycle" in e.message for e in issues.errors)


def test_name_clash_after_flattening(tmp_path: Path) -> None:
    _write(tmp_path, "sub", SUB)
    d = _importer(**{"A.orient": on_trigger("exit")})
    _, issues = check_skill(_write(tmp_path, "m", d), EMPTY_ODB)
    msgs = [str(e) for e in issues.errors]
    assert any("clashes" in m and "A.orient" in m for m in msgs), msgs


def test_import_with_entity_renaming(tmp_path: Path) -> None:
    fix = {"mapping": ["x", "x", "x", 0, 0, 0], "reference": "target.grasp_frame"}
    sub = _skill("s", {"x": on_trigger("exit", active_constraints=[fix])}, "target")
    _write(tmp_path, "s", sub)
    d = {
        "name": "m",
        "entities": {"handle": {}},
        "states": {
            "A": {
                "import_skill": {"skill": "s", "entities": {"target": "handle"}},
                "transitions": [{"to": "exit", "from": "exit", "predicates": [{"timeout": 0}]}],
            }
        },
    }
    sk = load_skill(_write(tmp_path, "m", d), EMPTY_ODB)
    assert sk.states["A.x"].active_constraints[0].reference.origin == "handle.grasp_frame"
    assert "target" not in sk.frames_used()


def test_unknown_transition_target_inside_import_parent(tmp_path: Path) -> None:
    _write(tmp_path, "sub", SUB)
    d = _importer("nowhere")
    _, issues = check_skill(_write(tmp_path, "m", d), EMPTY_ODB)
    assert "states.A.transitions[0].to: unknown state 'nowhere'" in [str(e) for e in issues.errors]


def test_library_skills_flatten_with_approach() -> None:
    sk = load_skill("open_cabinet")
    assert sk.start == "reach.orient"
    assert list(sk.states)[:3] == ["reach.orient", "reach.go_closer", "reach.exit"]
    # the importing skill's skill-wide velocity limits win over the sub-skill's
    assert sk.parameters_of("reach.orient")["k_trans"] == 0.08
    assert [t.to for t in sk.states["reach.exit"].transitions] == ["hook"]
    assert [t.to for t in sk.states["reach.orient"].transitions] == ["reach.go_closer"]


def test_errors_inside_an_imported_skill_are_prefixed(tmp_path: Path) -> None:
    bad = {
        "name": "sub",
        "states": {"x": {"transitions": [{"to": "y", "predicates": [{"trigger": True}]}]}},
    }
    _write(tmp_path, "sub", bad)
    d = _importer(entities=False)
    _, issues = check_skill(_write(tmp_path, "m", d), EMPTY_ODB)
    assert "states.A.import_skill(sub): states.x.transitions[0].to: unknown state 'y'" in [
        str(e) for e in issues.errors
    ]


def test_warnings_are_emitted_on_load(tmp_path: Path) -> None:
    from sctlearn.errors import SkillWarning

    d = {
        "name": "osc",
        "states": {
            "a": {"transitions": [_beyond("b", 0.5)]},
            "b": {"transitions": [_beyond("a", 1.0), on_trigger("exit")["transitions"][0]]},
        },
    }
    with pytest.warns(SkillWarning, match="transitions a -> b and b -> a can hold at once"):
        load_skill(d, EMPTY_ODB)


ROUND_TRIP = LIBRARY_BINDINGS


@pytest.mark.parametrize("name", sorted(ROUND_TRIP))
def test_flattened_yaml_round_trip_behaves_identically(name: str, odb, rng) -> None:
    """to_dict → YAML → load gives the same states and the same E_SCT trajectory."""
    from sctlearn.sct import SkillInstance, WorldModel
    from sctlearn.sct.render import render_yaml
    from tests.sct.conftest import KITCHEN

    sk = load_skill(name, odb)
    again = load_skill(yaml.safe_load(render_yaml(sk)), odb)
    assert list(again.states) == list(sk.states) and again.start == sk.start
    b = ROUND_TRIP[name]
    runs = []
    us = rng.uniform(-1, 1, (120, 3))
    trig = rng.random(120) < 0.1
    for s in (sk, again):
        w = WorldModel.from_dict(KITCHEN, odb)
        ent = next(iter(b.values()))
        ee = w.pose(ent) @ w.get(ent).cls.frames["pre_grasp_frame"]
        inst = SkillInstance(s, w, b, ee)
        runs.append(
            [
                (inst.step(u, trigger=bool(t)).ee_target, inst.state)
                for u, t in zip(us, trig, strict=True)
            ]
        )
    for (H1, s1), (H2, s2) in zip(*runs, strict=True):
        assert s1 == s2
        np.testing.assert_array_equal(H1, H2)
