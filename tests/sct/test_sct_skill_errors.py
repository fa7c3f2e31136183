"""Every malformed-skill class gives a path-qualified one-line error (bad input)."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from sctlearn.errors import SkillError
from sctlearn.sct import ObjectDatabase, check_skill, load_skill
from tests.sct.conftest import LIBRARY_SKILLS, distance_transition

BASE = {
    "schema_version": 1,
    "name": "t",
    "entities": {"target": {"class": "_drawer_handle"}},
    "states": {
        "approach": {
            "parameters": {"EE_config": {"entity": "target", "config_name": "pre_grasp"}},
            "input_mapping": [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}],
            "active_constraints": [
                {"mapping": ["x", "x", "x", 0, 0, 0], "reference": "target.grasp_frame"},
                {
                    "explicit_model": {
                        "name": "Cone",
                        "frame": "EE",
                        "kwargs": {
                            "apex": {"origin_frame": "target.pre_grasp_frame", "axis": "position"},
                            "direction": {"origin_frame": "target.pre_grasp_frame", "axis": "-Z"},
                            "aperture_angle": 0.4,
                            "length": 0.4,
                        },
                    }
                },
            ],
            "transitions": [distance_transition("pull", [0.005, "inf"])],
        },
        "pull": {
            "input_mapping": [{"mapping": ["tx", 0, 0, 0, 0, 0]}],
            "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
        },
    },
}


def errors_of(d: dict) -> list[str]:
    _, issues = check_skill(d)
    return [str(e) for e in issues.errors]


def mutated(fn) -> dict:
    d = copy.deepcopy(BASE)
    fn(d)
    return d


def test_base_is_valid() -> None:
    assert errors_of(BASE) == []


@pytest.mark.parametrize("name", LIBRARY_SKILLS)
def test_library_skills_validate_without_warnings(name: str) -> None:
    sk, issues = check_skill(name)
    assert issues.errors == [] and issues.warnings == [], (issues.errors, issues.warnings)
    assert sk is not None and sk.states


def test_unknown_transition_target() -> None:
    d = mutated(lambda d: d["states"]["approach"]["transitions"][0].update(to="pul"))
    assert "states.approach.transitions[0].to: unknown state 'pul'" in errors_of(d)
    with pytest.raises(
        SkillError, match=r"^states.approach.transitions\[0\].to: unknown state 'pul'"
    ):
        load_skill(d)


def test_unreachable_state() -> None:
    def f(d):
        d["states"]["orphan"] = {"transitions": [{"to": "exit", "predicates": [{"trigger": True}]}]}

    assert "states.orphan: state 'orphan' is unreachable from start 'approach'" in errors_of(
        mutated(f)
    )


def test_no_path_to_exit() -> None:
    def f(d):
        d["states"]["pull"]["transitions"] = [{"to": "approach", "predicates": [{"trigger": True}]}]

    errs = errors_of(mutated(f))
    assert "start: no path from start 'approach' to 'exit'" in errs


def test_dead_end_state() -> None:
    def f(d):
        d["states"]["approach"]["transitions"].append(
            {"to": "stuck", "predicates": [{"trigger": True}]}
        )
        d["states"]["stuck"] = {}

    assert "states.stuck: no path from state 'stuck' to 'exit'" in errors_of(mutated(f))


def test_unknown_frame_of_entity() -> None:
    def f(d):
        d["states"]["approach"]["active_constraints"][0]["reference"] = "target.handle_frame"

    errs = errors_of(mutated(f))
    assert any(
        e.startswith(
            "states.approach.active_constraints[0].reference: unknown frame 'handle_frame'"
        )
        for e in errs
    ), errs


def test_unknown_entity() -> None:
    def f(d):
        d["states"]["approach"]["active_constraints"][0]["reference"] = "bottle.grasp_frame"

    errs = errors_of(mutated(f))
    assert any("unknown entity 'bottle'" in e for e in errs), errs


def test_unknown_ee_variant() -> None:
    def f(d):
        d["states"]["approach"]["transitions"][0]["predicates"][0]["aux_fct"]["frame"] = (
            "EE.DESIRED"
        )

    assert any("unknown end-effector frame 'EE.DESIRED'" in e for e in errors_of(mutated(f)))


def test_unknown_object_class() -> None:
    d = mutated(lambda d: d["entities"]["target"].update({"class": "_spaceship"}))
    assert "entities.target.class: unknown object class '_spaceship'" in errors_of(d)


def test_unknown_model() -> None:
    def f(d):
        d["states"]["approach"]["active_constraints"][1]["explicit_model"]["name"] = "Pyramid"

    errs = errors_of(mutated(f))
    assert any(
        e.startswith(
            "states.approach.active_constraints[1].explicit_model.name: "
            "unknown constraint model 'Pyramid'"
        )
        for e in errs
    ), errs


def test_unknown_model_kwarg() -> None:
    def f(d):
        d["states"]["approach"]["active_constraints"][1]["explicit_model"]["kwargs"]["radius"] = 0.1

    errs = errors_of(mutated(f))
    assert any(
        e.startswith(
            "states.approach.active_constraints[1].explicit_model.kwargs.radius: "
            "Cone has no parameter 'radius'"
        )
        for e in errs
    ), errs


def test_bad_projection() -> None:
    def f(d):
        d["states"]["approach"]["active_constraints"][1]["explicit_model"]["projection"] = "near"

    assert any(
        "projection: expected one of surface, inside, outside" in e for e in errors_of(mutated(f))
    )


def test_mapping_wrong_number_of_entries() -> None:
    d = mutated(lambda d: d["states"]["pull"]["input_mapping"][0].update(mapping=["tx", 0, 0]))
    assert (
        "states.pull.input_mapping[0].mapping: expected 6 entries [x, y, z, rx, ry, rz], got 3"
        in errors_of(d)
    )


def test_mapping_unknown_symbol() -> None:
    d = mutated(
        lambda d: d["states"]["pull"]["input_mapping"][0].update(mapping=["tw", 0, 0, 0, 0, 0])
    )
    errs = errors_of(d)
    assert any(
        e.startswith("states.pull.input_mapping[0].mapping: entry 0: unknown symbol 'tw'")
        for e in errs
    ), errs


def test_mapping_constant_term() -> None:
    d = mutated(
        lambda d: d["states"]["pull"]["input_mapping"][0].update(mapping=["tx + 1", 0, 0, 0, 0, 0])
    )
    assert any("constant term" in e for e in errors_of(d))


def test_dof_mapping_wrong_length() -> None:
    d = mutated(lambda d: d["states"]["approach"]["active_constraints"][0].update(mapping=["x", 0]))
    assert any(
        e.startswith("states.approach.active_constraints[0].mapping: expected 6 entries")
        for e in errors_of(d)
    )


def test_range_lo_greater_than_hi() -> None:
    def f(d):
        d["states"]["approach"]["transitions"][0]["predicates"][0]["aux_fct"]["range"] = [0.5, 0.1]

    assert (
        "states.approach.transitions[0].predicates[0].aux_fct.range: lo > hi in range [0.5, 0.1]"
        in errors_of(mutated(f))
    )


def test_aux_fct_weights_wrong_length() -> None:
    def f(d):
        d["states"]["approach"]["transitions"][0]["predicates"][0]["aux_fct"]["mapping"] = [1, 1, 1]

    assert any("aux_fct.mapping: expected 6 numeric weights" in e for e in errors_of(mutated(f)))


def test_unknown_keys_and_predicates() -> None:
    def f(d):
        d["states"]["pull"]["transitoins"] = []
        d["states"]["pull"]["transitions"][0]["predicates"].append({"sometimes": True})

    errs = errors_of(mutated(f))
    assert any(e.startswith("states.pull.transitoins: unknown state key") for e in errs), errs
    assert any(
        e.startswith("states.pull.transitions[0].predicates[1].sometimes: unknown predicate")
        for e in errs
    ), errs


def test_unknown_start_and_schema_version() -> None:
    d = mutated(lambda d: d.update(start="nowhere", schema_version=7))
    errs = errors_of(d)
    assert any(e.startswith("start: unknown start state 'nowhere'") for e in errs)
    assert any(e.startswith("schema_version: unsupported schema_version 7") for e in errs)


def test_exit_must_not_be_defined() -> None:
    d = mutated(lambda d: d["states"].update(exit={}))
    assert any(
        e.startswith("states.exit: 'exit' is the implicit final state") for e in errors_of(d)
    )


def test_static_feature_frame_rejected() -> None:
    def f(d):
        d["states"]["approach"]["active_constraints"][1]["explicit_model"]["frame"] = (
            "target.grasp_frame"
        )

    assert any("does not move with the end-effector" in e for e in errors_of(mutated(f)))


def test_unknown_config() -> None:
    def f(d):
        d["states"]["approach"]["parameters"]["EE_config"]["config_name"] = "pinch"

    assert any(
        "EE_config.config_name: class _drawer_handle has no config 'pinch'" in e
        for e in errors_of(mutated(f))
    )


def test_oscillating_pair_warns() -> None:
    def f(d):
        d["states"]["pull"]["transitions"].insert(0, distance_transition("approach", [0.01, "inf"]))

    _, issues = check_skill(mutated(f))
    assert issues.errors == []
    assert any("can hold at once" in w.message for w in issues.warnings)


def test_hysteresis_pair_does_not_warn() -> None:
    def f(d):
        d["states"]["pull"]["transitions"].insert(
            0,
            distance_transition("approach", ["-inf", 0.03]),
        )

    _, issues = check_skill(mutated(f))
    assert issues.warnings == []


def test_yaml_syntax_error_has_line_and_column(tmp_path: Path) -> None:
    p = tmp_path / "broken.yaml"
    p.write_text("states:\n  a:\n    transitions: [{to: exit\n  b: 1\n")
    with pytest.raises(SkillError) as exc:
        load_skill(p, ObjectDatabase.from_dict({}))
    msg = str(exc.value)
    assert "broken.yaml: YAML syntax error at line 4, column" in msg and "\n" not in msg


def test_error_message_is_one_line_with_file(tmp_path: Path) -> None:
    import yaml

    p = tmp_path / "bad.yaml"
    p.write_text(
        yaml.safe_dump(
            mutated(lambda d: d["states"]["approach"]["transitions"][0].update(to="pul"))
        )
    )
    with pytest.raises(SkillError) as exc:
        load_skill(p)
    assert str(exc.value) == "bad.yaml: states.approach.transitions[0].to: unknown state 'pul'"


def test_missing_file_is_input_error(tmp_path: Path) -> None:
    from sctlearn.errors import InputFileError

    with pytest.raises(InputFileError, match="not found"):
        load_skill("no_such_skill_anywhere")


def test_parameter_typo_warns() -> None:
    d = mutated(lambda d: d["states"]["pull"].update(parameters={"k_tans": 0.05, "stiffness": 500}))
    _, issues = check_skill(d)
    assert issues.errors == []
    assert [str(w) for w in issues.warnings] == [
        "states.pull.parameters.k_tans: unknown parameter (did you mean 'k_trans'?)"
    ]
