"""Typed keyword values of explicit models: one frozen class per kind, the
model-specific forms registered per model, errors naming the model being built."""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.sct import check_skill, load_skill
from sctlearn.sct.frames import FrameContext, FrameSpec
from sctlearn.sct.refs import (
    SKILL_FORMS,
    Attribute,
    Constant,
    FrameValue,
    OriginAxis,
    OriginPosition,
    OriginQuaternion,
    model_kwargs,
)
from tests.sct.conftest import pose


def _ctx(world):
    frames = {"target": world.get("red_mug$0").cls.frames, "held": {}}
    return FrameContext(world, {"target": "red_mug$0"}, {"held": pose([0, 0, 0.1])}, frames)


def test_each_reference_resolves_to_its_placeholder_shape_and_to_local(world) -> None:
    ctx = _ctx(world)
    ee = pose([0.3, 0.1, 0.8], [0.1, 0.2, 0.3])
    grasp = FrameSpec("target.grasp_frame")
    G = world.pose("red_mug$0") @ world.odb.get("red_mug").frames["grasp_frame"]
    world2ref = se3.inv(pose([0.5, 0.0, 0.7], [0.0, 0.0, 0.4]))
    cases = [
        (OriginPosition(grasp), G[:3, 3], world2ref[:3, :3] @ G[:3, 3] + world2ref[:3, 3]),
        (OriginAxis(grasp, "-Y"), -G[:3, 1], world2ref[:3, :3] @ -G[:3, 1]),
        (
            OriginQuaternion(grasp),
            se3.quaternions_from_matrices(G[:3, :3]),
            se3.quaternions_from_matrices(world2ref[:3, :3] @ G[:3, :3]),
        ),
        (FrameValue(grasp), G, world2ref @ G),
        (Constant((1.0, 2.0)), np.array([1.0, 2.0]), np.array([1.0, 2.0])),
    ]
    for ref, world_value, local in cases:
        v = ref.resolve(ctx, ee, {})
        np.testing.assert_allclose(v, world_value, atol=1e-12)
        assert np.shape(ref.placeholder()) == np.shape(v)
        np.testing.assert_allclose(ref.to_local(v, world2ref, ctx, ee), local, atol=1e-12)
        assert not ref.moves_with_ee(ctx.attached)
    assert Attribute.parse("target.radius").resolve(ctx, ee, {"target": {"radius": 0.04}}) == 0.04
    assert FrameValue(FrameSpec("EE")).moves_with_ee(ctx.attached)
    assert OriginPosition(FrameSpec("held")).moves_with_ee(ctx.attached)
    assert not OriginPosition(FrameSpec("EE.START_OF_STATE")).moves_with_ee(ctx.attached)


def test_model_forms_are_registered_per_model() -> None:
    origin = FrameSpec("EE.START_OF_STATE")
    kw = model_kwargs("Prismatic", {"origin": origin, "axis": "-z", "range": (0.0, 0.3)})
    assert kw["point"] == OriginPosition(origin)
    assert kw["direction"] == OriginAxis(origin, "-Z")
    assert kw["orientation"] == OriginQuaternion(origin)
    assert kw["range"] == Constant((0.0, 0.3))
    assert set(model_kwargs("Cone", {"point": origin})) == {"apex"}
    # other models keep their keywords as written
    assert set(model_kwargs("Line", {"point": origin, "origin": origin})) == {"point", "origin"}
    assert set(SKILL_FORMS) == {"Cone", "Prismatic"}


def _prismatic_skill(axis: str) -> dict:
    d = load_skill("open_drawer").to_dict()
    ac = d["states"]["pull_open"]["active_constraints"][0]["explicit_model"]
    ac["kwargs"]["axis"] = axis
    return d


def test_bad_prismatic_axis_is_one_issue_naming_the_model() -> None:
    skill, issues = check_skill(_prismatic_skill("W"))
    msgs = [str(i) for i in issues.errors]
    assert len(msgs) == 1, msgs
    assert "Prismatic: unknown axis 'W' (valid: X, Y, Z, -X, -Y, -Z)" in msgs[0]
    assert msgs[0].startswith("states.pull_open.active_constraints[0].explicit_model.kwargs:")


@pytest.mark.parametrize("name", ["open_drawer", "open_cabinet", "open_door", "pour", "drink"])
def test_library_models_build_with_typed_keywords(name: str) -> None:
    skill, issues = check_skill(name)
    assert skill is not None and not issues.errors, [str(i) for i in issues.errors]
