"""Feature frames (thesis §4.1.3), DoF fixing and model keyword checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.sct import SkillInstance, check_skill, load_skill
from sctlearn.sct._issues import Issues
from sctlearn.sct.frames import FrameContext, FrameSpec, parse_frame
from tests.sct.conftest import on_trigger, pose


class _At:
    """A frame context queried at one end-effector pose."""

    def __init__(self, ctx: FrameContext, ee) -> None:
        self.ctx, self.ee = ctx, ee

    def value(self, spec):
        return self.ctx.value(spec, self.ee)


def ctx_for(world, ee):
    frames = {"target": world.get("red_mug$0").cls.frames}
    return _At(FrameContext(world, {"target": "red_mug$0"}, {}, frames), ee)


def parse(v):
    iss = Issues()
    spec = parse_frame(v, "f", iss)
    assert not iss.errors, iss.errors
    return spec


def test_names_and_axes(world) -> None:
    ee = pose([0.1, 0.2, 0.3], [0.2, 0.1, 0.4])
    c = ctx_for(world, ee)
    mug = world.pose("red_mug$0")
    grasp = mug @ world.odb.get("red_mug").frames["grasp_frame"]
    np.testing.assert_allclose(c.value(parse("target.grasp_frame")), grasp)
    np.testing.assert_allclose(c.value(parse("target")), mug)
    np.testing.assert_allclose(c.value(parse("EE")), ee)
    np.testing.assert_allclose(
        c.value(parse({"origin_frame": "target.grasp_frame", "axis": "position"})), grasp[:3, 3]
    )
    np.testing.assert_allclose(
        c.value(parse({"origin_frame": "target.grasp_frame", "axis": "-Z"})), -grasp[:3, 2]
    )
    np.testing.assert_allclose(c.value(parse("world")), np.eye(4))


def test_orientation_to_frame_points_x_at_the_other_frame(world) -> None:
    c = ctx_for(world, pose([0.2, 0.1, 1.0], [0.5, -0.3, 2.0]))
    H = c.value(parse({"origin_frame": "EE", "orientation_to_frame": "target"}))
    d = world.pose("red_mug$0")[:3, 3] - H[:3, 3]
    np.testing.assert_allclose(H[:3, 0], d / np.linalg.norm(d), atol=1e-12)
    assert H[2, 1] == pytest.approx(0.0, abs=1e-12)  # y horizontal: z as close to up as possible
    Hh = c.value(
        parse({"origin_frame": "EE", "orientation_to_frame": "target", "horizontal": True})
    )
    assert Hh[2, 0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(Hh[:3, 2], [0, 0, 1], atol=1e-12)


def test_copy_align_world_orientation_and_offset(world) -> None:
    ee = pose([0.2, 0.1, 1.0], [0.5, -0.3, 2.0])
    c = ctx_for(world, ee)
    mug = world.pose("red_mug$0")
    H = c.value(parse({"origin_frame": "EE", "copy_orientation": "target"}))
    np.testing.assert_allclose(H[:3, :3], mug[:3, :3])
    np.testing.assert_allclose(H[:3, 3], ee[:3, 3])
    H = c.value(parse({"origin_frame": "EE", "orientation": "world"}))
    np.testing.assert_allclose(H[:3, :3], np.eye(3))
    H = c.value(
        parse(
            {"origin_frame": "EE", "align_axis": {"axis": "Z", "to_frame": "world", "to_axis": "Z"}}
        )
    )
    np.testing.assert_allclose(H[:3, 2], [0, 0, 1], atol=1e-12)
    # the smallest rotation: the angle equals the angle between the two axes
    ang = se3.rotation_angle(H[:3, :3] @ ee[:3, :3].T)
    assert ang == pytest.approx(math.acos(ee[2, 2]), abs=1e-9)
    H = c.value(parse({"origin_frame": "EE", "xyz": [0, 0, 0.1], "rpy": [0, 0, 0.3]}))
    np.testing.assert_allclose(H[:3, 3], ee[:3, 3] + 0.1 * ee[:3, 2], atol=1e-12)


def test_bad_frame_specs() -> None:
    iss = Issues()
    parse_frame({"origin_frame": "EE", "axis": "W", "xyz": [1, 2]}, "p", iss)
    msgs = [str(e) for e in iss.errors]
    assert "p.axis: unknown axis 'W' (valid: position, X, Y, Z, -X, -Y, -Z)" in msgs
    assert "p.xyz: expected a list of 3 numbers, got [1, 2]" in msgs
    iss = Issues()
    parse_frame({"axis": "X"}, "q", iss)
    assert [str(e) for e in iss.errors] == ["q: frame mapping needs 'origin_frame'"]
    iss = Issues()
    parse_frame({"origin_frame": "EE", "colour": 1}, "r", iss)
    assert str(iss.errors[0]).startswith("r.colour: unknown frame option")
    assert FrameSpec("EE").is_simple_ee() and not FrameSpec("EE", axis="X").is_simple_ee()


def _one_state_skill(constraint: dict, name: str = "d") -> dict:
    """Skill ``name``: one state with a translational input mapping and ``constraint`` (entity
    'target' of class red_mug), leaving on the trigger."""
    im = [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}]
    state = on_trigger("exit", input_mapping=im, active_constraints=[constraint])
    return {"name": name, "entities": {"target": {"class": "red_mug"}}, "states": {"s": state}}


def _dof_skill(mapping, reference=None):
    c = {"mapping": mapping}
    if reference:
        c["reference"] = reference
    return _one_state_skill(c)


def test_dof_fix_values_and_ranges_in_reference(world) -> None:
    inst = SkillInstance(
        load_skill(_dof_skill([0.1, "x", [-0.05, 0.05], "x", "x", 0.3], "target")),
        world,
        {"target": "red_mug$0"},
        pose([0.5, 0.3, 1.0], [0.4, 0.2, 1.0]),
    )
    H = inst.project()
    rel = se3.inv(world.pose("red_mug$0")) @ H
    assert rel[0, 3] == pytest.approx(0.1) and rel[2, 3] == pytest.approx(0.05)
    assert se3.euler_xyz_from_matrices(rel[:3, :3])[2] == pytest.approx(0.3)
    assert inst.constraint_distances(H)[0] < 1e-12
    np.testing.assert_allclose(inst.project(H), H, atol=1e-12)  # idempotent


def test_model_kwargs_checked_statically() -> None:
    d = load_skill("open_drawer")
    raw = d.states["approach"].active_constraints[1].raw
    bad = {
        "name": "x",
        "entities": {"target": {"class": "_drawer_handle"}},
        "states": {
            "s": {
                "active_constraints": [
                    {
                        "explicit_model": dict(
                            raw["explicit_model"],
                            kwargs=dict(raw["explicit_model"]["kwargs"], aperture_angle=2.0),
                        )
                    }
                ],
                "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
            }
        },
    }
    _, issues = check_skill(bad)
    assert any("aperture_angle must be < pi/2" in str(e) for e in issues.errors), issues.errors
    kw = dict(raw["explicit_model"]["kwargs"])
    kw.pop("apex")
    bad["states"]["s"]["active_constraints"][0]["explicit_model"]["kwargs"] = kw
    _, issues = check_skill(bad)
    assert "states.s.active_constraints[0].explicit_model.kwargs: Cone needs parameter 'apex'" in [
        str(e) for e in issues.errors
    ]


def test_prismatic_range_stops_the_pull(world) -> None:
    sk = load_skill("open_drawer")
    g = world.pose("drawer_handle$0") @ world.odb.get("kitchen_drawer").frames["grasp_frame"]
    inst = SkillInstance(sk, world, {"target": "drawer_handle$0"}, g)
    inst.state = "pull_open"
    inst._cs = inst._compile("pull_open")
    for _ in range(200):
        inst.step([-1, 0.5, 0.5])
    out = inst.H[:3, 3] - g[:3, 3]
    np.testing.assert_allclose(
        out, 0.35 * -g[:3, 2], atol=1e-9
    )  # along −Z of the grasp frame, at the end of the range
    np.testing.assert_allclose(inst.H[:3, :3], g[:3, :3], atol=1e-9)


def test_model_in_an_object_frame_follows_the_object(world) -> None:
    """explicit_model.reference: parameters in the target's frame (learned, object-centric
    models); the constraint moves with the object and matches the world-frame equivalent."""

    def skill(model):
        return _one_state_skill({"explicit_model": model}, "p")

    local = skill(
        {
            "name": "Plane",
            "reference": "target",
            "kwargs": {"point": [0, 0, 0.2], "normal": [0, 1, 0]},
        }
    )
    mug = world.pose("red_mug$0")
    world_eq = skill(
        {
            "name": "Plane",
            "kwargs": {
                "point": {"origin_frame": "target", "xyz": [0, 0, 0.2], "axis": "position"},
                "normal": {"origin_frame": "target", "axis": "Y"},
            },
        }
    )
    H0 = pose(mug[:3, 3] + [0.05, 0.1, 0.3], [0.3, 0.2, 0.1])
    a = SkillInstance(load_skill(local), world, {"target": "red_mug$0"}, H0)
    b = SkillInstance(load_skill(world_eq), world, {"target": "red_mug$0"}, H0)
    np.testing.assert_allclose(a.project(), b.project(), atol=1e-12)
    rel = se3.inv(mug) @ a.project()
    assert rel[1, 3] == pytest.approx(0.0, abs=1e-12)
    moved = mug.copy()
    moved[:3, :3] = se3.matrices_from_euler_xyz([0, 0, 1.0])
    moved[1, 3] += 0.2
    world.update_pose("red_mug$0", moved)
    rel = se3.inv(moved) @ a.project()
    assert rel[1, 3] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(a.project(), b.project(), atol=1e-12)
    assert (
        "Plane(point=[0, 0, 0.2], normal=[0, 1, 0]) in target"
        in a.skill.states["s"].active_constraints[0].label()
    )
