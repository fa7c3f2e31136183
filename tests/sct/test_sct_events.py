"""Typed runtime events: one frozen class per kind, readable as the dicts
they replace; correction mode parses its mapping once."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sctlearn.sct import SkillInstance, load_skill
from sctlearn.sct import runtime as runtime_module
from sctlearn.sct import status as ev
from tests.sct.test_sct_runtime import one_state


def _at(world, frame):
    return world.pose("drawer_handle$0") @ world.odb.get("kitchen_drawer").frames[frame]


def test_events_are_typed_and_read_like_dicts(world) -> None:
    d = one_state([{"mapping": ["tx", "ty", "tz", 0, 0, 0]}], [])
    d["states"]["s"]["parameters"] = {"EE_config": {"entity": "target", "config_name": "grasp"}}
    inst = SkillInstance(
        load_skill(d, world.odb),
        world,
        {"target": "drawer_handle$0"},
        _at(world, "pre_grasp_frame"),
    )
    first = inst.step([0, 0, 0]).events
    assert isinstance(first[0], ev.Enter) and first[0].state == "s"
    cfg = next(e for e in first if isinstance(e, ev.EeConfig))
    assert (
        cfg["config"] == "grasp" and cfg.params == world.get("drawer_handle$0").cls.configs["grasp"]
    )
    r = inst.step([0, 0, 0], trigger=True)
    tr, ex = r.events
    assert isinstance(tr, ev.TransitionTaken) and isinstance(ex, ev.Exit)
    assert (tr.from_state, tr.to, tr.transition) == ("s", "exit", 0)
    d = tr.to_dict()
    assert d == {"type": "transition", "from": "s", "to": "exit", "transition": 0, "t": tr.t}
    assert tr["type"] == "transition" and tr["from"] == "s" and tr.get("nope") is None
    assert list(tr.keys()) == list(d)
    assert ex.to_dict() == {"type": "exit", "t": r.t}
    with pytest.raises(KeyError, match="no 'nope'"):
        tr["nope"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        tr.to = "x"  # type: ignore[misc]
    assert all(isinstance(e, ev.Event) for e in first + r.events)


def test_exit_and_correction_events(world, monkeypatch) -> None:
    sk = load_skill("pour")
    ee = world.pose("thermos$0") @ world.odb.get("thermos").frames["grasp_frame"]
    inst = SkillInstance(sk, world, {"grasped": "thermos$0", "target": "red_mug$0"}, ee)
    calls = []
    real = runtime_module.parse_mapping_row
    monkeypatch.setattr(
        runtime_module, "parse_mapping_row", lambda row: calls.append(row) or real(row)
    )
    inst.start_correction()
    seen = []
    for _ in range(5):
        seen += inst.step([0, 1, 0]).events
    assert calls == []  # parsed once, at construction
    inst.stop_correction()
    seen += inst.step([0, 0, 0]).events
    start = next(e for e in seen if isinstance(e, ev.CorrectionStart))
    end = next(e for e in seen if isinstance(e, ev.CorrectionEnd))
    assert (start.entity, start.instance) == ("target", "red_mug$0")
    np.testing.assert_allclose(end["pose"], world.pose("red_mug$0"))
