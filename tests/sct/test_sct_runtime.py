"""SkillInstance.step (thesis §4.5) and the FSM rules of §4.4.4, with hypothesis properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sctlearn import se3
from sctlearn.errors import DataError, WorldError
from sctlearn.sct import ObjectDatabase, RobotStatus, SkillInstance, WorldModel, load_skill
from tests.sct.conftest import KITCHEN, LIBRARY_BINDINGS, pose

DT = 1 / 30
TOL = 1e-9  # exact maths up to floating-point round-off

unit = st.floats(-1.0, 1.0, allow_nan=False)
command = st.tuples(unit, unit, unit).map(np.array)
commands = st.lists(command, min_size=1, max_size=25)


def one_state(mappings, constraints, params=None, entities=None) -> dict:
    return {
        "schema_version": 1,
        "name": "probe",
        "entities": entities or {"target": {"class": "_drawer_handle"}},
        "parameters": params or {"k_trans": 0.1, "k_rot": 0.5},
        "states": {
            "s": {
                "input_mapping": mappings,
                "active_constraints": constraints,
                "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
            }
        },
    }


def approach_like() -> dict:
    """The approach state of open_drawer without its transition: a DoF fix and a cone."""
    sk = load_skill("open_drawer")
    st_ = sk.states["approach"]
    d = one_state(
        [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}], [c.raw for c in st_.active_constraints]
    )
    return d


def start_pose(rng_seed: int) -> np.ndarray:
    r = np.random.default_rng(rng_seed)
    return pose(
        [0.3 + 0.2 * r.random(), -0.5 + 0.4 * r.random(), 0.5 + 0.3 * r.random()],
        r.uniform(-3, 3, 3),
    )


def make(world, d, H0, bindings=None):
    return SkillInstance(
        load_skill(d, world.odb), world, bindings or {"target": "drawer_handle$0"}, H0
    )


@pytest.fixture(scope="module")
def mworld() -> WorldModel:
    return WorldModel.from_dict(KITCHEN, ObjectDatabase.load())


# ------------------------------------------------------------------ properties


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(commands, st.integers(0, 10_000))
def test_every_step_respects_velocity_limits(mworld, us, seed) -> None:
    d = one_state(
        [{"mapping": ["tx", "ty", "tz", ".5tx", "ty", "-tz"]}],
        approach_like()["states"]["s"]["active_constraints"],
    )
    inst = make(mworld, d, start_pose(seed))
    for u in us:
        H_prev = inst.H.copy()
        H = inst.step(u, dt=DT).ee_target
        assert np.linalg.norm(H[:3, 3] - H_prev[:3, 3]) <= 0.1 * DT + TOL
        assert se3.rotation_angle(H[:3, :3] @ H_prev[:3, :3].T) <= 0.5 * DT + 1e-7


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(commands, st.integers(0, 10_000))
def test_constraints_hold_or_distance_never_grows(mworld, us, seed) -> None:
    inst = make(mworld, approach_like(), start_pose(seed))
    prev = inst.constraint_distances()
    for u in us:
        inst.step(u, dt=DT)
        cur = inst.constraint_distances()
        for a, b in zip(prev, cur, strict=True):
            if a < 1e-9:
                assert b < 1e-9, (prev, cur)
            else:
                assert b <= a + 1e-9, (prev, cur)
        prev = cur


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(commands, st.integers(0, 10_000))
def test_zero_command_means_no_motion(mworld, us, seed) -> None:
    inst = make(mworld, approach_like(), start_pose(seed))
    for _ in range(200):  # let the constraints pull the target in
        inst.step(np.zeros(3), dt=DT)
    for u in us:
        inst.step(u, dt=DT)
    assert max(inst.constraint_distances()) < 1e-9
    H = inst.H.copy()
    for _ in range(5):
        np.testing.assert_allclose(inst.step(np.zeros(3), dt=DT).ee_target, H, atol=1e-12)


def test_zero_command_without_constraints_is_exactly_still(mworld) -> None:
    inst = make(mworld, one_state([{"mapping": ["tx", "ty", "tz", "tx", 0, 0]}], []), start_pose(1))
    H = inst.H.copy()
    for _ in range(10):
        assert np.array_equal(inst.step([0.0, 0.0, 0.0]).ee_target, H)


def test_pulled_in_monotonically_under_zero_command(mworld) -> None:
    inst = make(mworld, approach_like(), pose([0.2, -0.6, 0.9], [0.5, 0.5, 0.5]))
    d = inst.constraint_distances()
    assert min(d) > 0.01
    seen = [sum(d)]
    for _ in range(300):
        inst.step(np.zeros(3))
        seen.append(sum(inst.constraint_distances()))
    assert all(b <= a + 1e-12 for a, b in zip(seen, seen[1:], strict=False))
    assert seen[-1] < 1e-9


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    commands,
    st.lists(
        st.tuples(unit, unit, unit).map(lambda f: np.r_[np.array(f) * 60, 0, 0, 0]),
        min_size=25,
        max_size=25,
    ),
    st.integers(0, 10_000),
)
def test_velocity_limits_hold_with_force_walls(mworld, us, wrenches, seed) -> None:
    walls = {
        "max_force": {"x": [-20, 20], "y": [-20, 20], "z": [-20, 20]},
        "k_trans": 0.1,
        "k_rot": 0.5,
    }
    d = one_state([{"mapping": ["tx", "ty", "tz", 0, 0, 0]}], [], walls)
    inst = make(mworld, d, start_pose(seed))
    for u, w in zip(us, wrenches, strict=False):
        H_prev = inst.H.copy()
        H = inst.step(u, status=RobotStatus(wrench=w), dt=DT).ee_target
        assert np.linalg.norm(H[:3, 3] - H_prev[:3, 3]) <= 0.1 * DT + TOL


# ------------------------------------------------------------------ input mappings


def test_translational_mapping_matches_eq_4_2(mworld) -> None:
    inst = make(
        mworld,
        one_state([{"mapping": ["tx", ".5ty", "-tz", 0, 0, 0]}], [], {"k_trans": 0.09}),
        pose([0.3, 0, 0.6]),
    )
    H = inst.step([1.0, 1.0, 1.0], dt=0.1).ee_target
    # velocity limit 0.09 m/s: the displacement (0.009, 0.0045, -0.009) is pulled back to 0.009 m
    d = np.array([0.009, 0.0045, -0.009])
    np.testing.assert_allclose(H[:3, 3] - [0.3, 0, 0.6], d / np.linalg.norm(d) * 0.009, atol=1e-12)
    inst2 = make(
        mworld,
        one_state([{"mapping": [".5tx", 0, 0, 0, 0, 0]}], [], {"k_trans": 0.1}),
        pose([0.3, 0, 0.6]),
    )
    np.testing.assert_allclose(
        inst2.step([0.4, 1, 1], dt=0.1).ee_target[:3, 3], [0.3 + 0.002, 0, 0.6], atol=1e-12
    )


def test_user_vs_local_reference(odb) -> None:
    data = dict(KITCHEN, wheelchair={"pose": {"xyz": [0, 0, 0], "yaw": math.pi / 2}})
    w = WorldModel.from_dict(data, odb)
    H0 = pose([0.3, 0, 0.6], [0, math.pi / 2, 0])  # EE x axis = world -z
    user = make(w, one_state([{"mapping": ["tx", 0, 0, 0, 0, 0]}], []), H0)
    np.testing.assert_allclose(
        user.step([1, 0, 0], dt=0.1).ee_target[:3, 3], [0.3, 0.01, 0.6], atol=1e-12
    )
    local = make(w, one_state([{"mapping": ["tx", 0, 0, 0, 0, 0], "reference": "local"}], []), H0)
    np.testing.assert_allclose(
        local.step([1, 0, 0], dt=0.1).ee_target[:3, 3], [0.3, 0, 0.59], atol=1e-12
    )


def test_deadzone_and_distance_scaling(mworld) -> None:
    d = one_state([{"mapping": ["tx", 0, 0, 0, 0, 0], "deadzone": 0.2}], [])
    inst = make(mworld, d, pose([0.3, 0, 0.6]))
    assert np.array_equal(inst.step([0.15, 0, 0]).ee_target, pose([0.3, 0, 0.6]))
    np.testing.assert_allclose(
        inst.step([0.6, 0, 0], dt=0.1).ee_target[0, 3], 0.3 + 0.5 * 0.01, atol=1e-12
    )
    pre = (
        mworld.pose("drawer_handle$0") @ mworld.odb.get("kitchen_drawer").frames["pre_grasp_frame"]
    )
    ds = {"reference": "target.pre_grasp_frame", "distance": [0.05, 0.25], "scale": [0.2, 1.0]}
    near = make(
        mworld,
        one_state([{"mapping": ["tx", 0, 0, 0, 0, 0], "distance_scaling": ds}], []),
        pose(pre[:3, 3] + [0.0, 0.0, 0.05]),
    )
    step = near.step([1, 0, 0], dt=0.1).ee_target[0, 3] - pre[0, 3]
    assert step == pytest.approx(0.2 * 0.01, abs=1e-12)


def test_feature_frame_rotation_about_grasped_tip(mworld) -> None:
    """Algorithm 1: a rotation applied on grasped.tip_frame keeps the tip where it is."""
    th = mworld.pose("thermos$0")
    ee = th @ mworld.odb.get("thermos").frames["grasp_frame"]
    d = one_state(
        [{"mapping": [0, 0, 0, "tx", 0, 0], "frame": "grasped.tip_frame"}],
        [],
        entities={"grasped": {"class": "_container"}},
    )
    inst = SkillInstance(load_skill(d), mworld, {"grasped": "thermos$0"}, ee)
    tip0 = inst.frame_pose("grasped.tip_frame")[:3, 3].copy()
    for _ in range(10):
        inst.step([1, 0, 0])
    np.testing.assert_allclose(inst.frame_pose("grasped.tip_frame")[:3, 3], tip0, atol=1e-12)
    assert se3.rotation_angle(inst.H[:3, :3] @ ee[:3, :3].T) == pytest.approx(
        10 * 0.5 * DT, rel=1e-9
    )


def test_pour_mapping_tilts_towards_target_about_the_tip(mworld) -> None:
    sk = load_skill("pour")
    mug = mworld.pose("red_mug$0")
    th_frames = mworld.odb.get("thermos").frames
    # thermos tilted 0.4 rad towards the mug (−y), its tip 0.1 m above the mug's opening
    R = se3.matrices_from_euler_xyz([0.4, 0.0, 0.0])
    mug_tip = (mug @ mworld.odb.get("red_mug").frames["tip_frame"])[:3, 3]
    th = se3.make_pose(R, mug_tip + [0.0, 0.0, 0.1] - R @ th_frames["tip_frame"][:3, 3])
    mworld.update_pose("thermos$0", th)
    ee = th @ th_frames["grasp_frame"]
    inst = SkillInstance(sk, mworld, {"grasped": "thermos$0", "target": "red_mug$0"}, ee)
    inst.state = "pour"
    inst._cs = inst._compile("pour")

    def tip():
        return inst.H @ inst.ctx.attached["grasped"] @ th_frames["tip_frame"]

    def tilt():
        return math.acos(min(1.0, tip()[2, 2]))

    a0 = tilt()
    inst.step([0.0, -1.0, 0.0])  # towards the mug (−y): tilt further towards it
    assert inst.state == "pour"
    assert tilt() == pytest.approx(a0 + 0.4 * DT, abs=1e-9)
    assert tip()[1, 2] < 0  # the opening leans towards the mug
    inst.step([0.0, 1.0, 0.0])  # away from the mug: tilt back
    assert tilt() == pytest.approx(a0, abs=1e-9)
    # the tip stayed on the vertical line above the mug throughout
    np.testing.assert_allclose(tip()[:2, 3], mug_tip[:2], atol=1e-6)


# ------------------------------------------------------------------ transitions


def _at(world, frame):
    return world.pose("drawer_handle$0") @ world.odb.get("kitchen_drawer").frames[frame]


def test_interpolator_transition_condition_blocks_until_frame_catches_up(world) -> None:
    sk = load_skill("open_drawer")
    pre = _at(world, "pre_grasp_frame")
    H0 = pre.copy()
    H0[:3, 3] += pre[:3, :3] @ [0, 0, -0.02]  # 2 cm out along the cone axis, on the constraint
    inst = SkillInstance(sk, world, {"target": "drawer_handle$0"}, H0)
    lagging = pose(H0[:3, 3] + [0.0, 0.0, 0.05])  # the interpolator is 5 cm away
    # drive E_SCT to the apex; the transition predicate becomes true, but E_FRAME lags
    blocked = False
    for _ in range(40):
        r = inst.step([1.0, 0, 0], status=RobotStatus(ee_frame=lagging))
        blocked |= any(e["type"] == "blocked" for e in r.events)
        assert r.state == "approach"
    assert blocked and r.blocked
    # candidate-command rule: while blocked, commands further into the predicate are discarded
    H_b = inst.H.copy()
    r = inst.step([1.0, 0, 0], status=RobotStatus(ee_frame=lagging))
    np.testing.assert_allclose(r.ee_target, H_b, atol=1e-12)
    # ...and a command leading back out of it is applied
    r = inst.step([-1.0, 0, 0], status=RobotStatus(ee_frame=lagging))
    assert np.linalg.norm(r.ee_target[:3, 3] - H_b[:3, 3]) > 1e-4
    # once E_FRAME has caught up, the transition happens
    for _ in range(10):
        r = inst.step([1.0, 0, 0], status=RobotStatus(ee_frame=inst.H))
        if r.state != "approach":
            break
    assert r.state == "push_forward"
    assert [e["type"] for e in r.events][:2] == ["transition", "enter"]


def test_trigger_fires_on_rising_edge_and_timeout(world) -> None:
    mug_ee = world.pose("red_mug$0") @ world.odb.get("red_mug").frames["grasp_frame"]
    inst = SkillInstance(load_skill("pick"), world, {"target": "red_mug$0"}, mug_ee)
    r = inst.step([0, 0, 0], trigger=True)
    assert (
        r.state == "close_gripper"
        and r.ee_config == "grasp"
        and r.ee_config_params["fingers"] == "power"
    )
    states = [inst.step([0, 0, 0], trigger=True).state for _ in range(20)]  # trigger held
    k = states.index("grasp_tried")
    assert (k + 1) * DT == pytest.approx(0.5, abs=DT)  # timeout 0.5 s
    assert "reposition" not in states  # the held trigger does not fire again
    inst.step([0, 0, 0], trigger=False)
    assert inst.step([0, 0, 0], trigger=True).state == "reposition"


def test_lift_predicate_uses_start_of_state(world) -> None:
    mug_ee = world.pose("red_mug$0") @ world.odb.get("red_mug").frames["grasp_frame"]
    inst = SkillInstance(load_skill("pick"), world, {"target": "red_mug$0"}, mug_ee)
    inst.step([0, 0, 0], trigger=True)
    for _ in range(16):
        inst.step([0, 0, 0])
    assert inst.state == "grasp_tried"
    z0 = inst.H[2, 3]
    for _ in range(60):
        r = inst.step([0, 0, 1])
        if r.done:
            break
    assert (
        r.done
        and r.state == "exit"
        and inst.H[2, 3] - z0 == pytest.approx(0.1, abs=0.1 * DT + 1e-9)
    )


def test_wrench_predicates_release(world) -> None:
    mug_ee = world.pose("red_mug$0") @ world.odb.get("red_mug").frames["grasp_frame"]
    inst = SkillInstance(load_skill("release"), world, {"grasped": "red_mug$0"}, mug_ee)
    assert (
        inst.step([0, 0, -1], status=RobotStatus(wrench=np.array([0, 0, 7.9, 0, 0, 0]))).state
        == "lower"
    )
    r = inst.step([0, 0, -1], status=RobotStatus(wrench=np.array([0, 0, 8.1, 0, 0, 0])))
    assert r.state == "released_object" and r.ee_config == "pre_grasp"


def test_relative_wrench_in_frame(world) -> None:
    sk = load_skill("open_drawer")
    inst = SkillInstance(sk, world, {"target": "drawer_handle$0"}, _at(world, "pre_grasp_frame"))
    base = np.array([0.0, 0.0, 2.0, 0, 0, 0])
    r = inst.step([0, 0, 0], status=RobotStatus(wrench=base))
    assert r.state == "push_forward"
    g = _at(world, "grasp_frame")[:3, :3]
    # 6 N pushing back along −Z of the grasp frame, on top of the 2 N offset at entry
    w = base.copy()
    w[:3] += g @ [0, 0, -6.0]
    assert (
        inst.step([0, 0, 0], status=RobotStatus(wrench=base + [0, 0, 0, 0, 0, 0])).state
        == "push_forward"
    )
    assert inst.step([0, 0, 0], status=RobotStatus(wrench=w)).state == "push_down"


def test_force_walls_stop_motion_in_the_limited_direction(world) -> None:
    sk = load_skill("open_drawer")
    inst = SkillInstance(sk, world, {"target": "drawer_handle$0"}, _at(world, "grasp_frame"))
    inst.state = "pull_open"
    inst._cs = inst._compile("pull_open")
    inst.ctx.ee_start_of_state = inst.H.copy()
    inst._entry += 1
    x0 = inst.H[0, 3]
    inst.step([-1, 0, 0])  # pull towards the user (world −x)
    x1 = inst.H[0, 3]
    assert x1 < x0
    # the drawer is at its end stop: the robot applies −45 N along x, beyond the −40 N wall
    r = inst.step([-1, 0, 0], status=RobotStatus(wrench=np.array([45.0, 0, 0, 0, 0, 0])))
    assert any(e["type"] == "force_wall" for e in r.events)
    assert inst.H[0, 3] >= x1 - 1e-12
    r = inst.step([1, 0, 0], status=RobotStatus(wrench=np.array([45.0, 0, 0, 0, 0, 0])))
    assert inst.H[0, 3] > x1  # moving away from the wall is allowed
    assert r.torque_safety_level == "high" and r.max_force["x"] == (-40.0, 40.0)


def test_open_drawer_end_to_end(world) -> None:
    sk = load_skill("open_drawer")
    pre, grasp = _at(world, "pre_grasp_frame"), _at(world, "grasp_frame")
    inst = SkillInstance(
        sk,
        world,
        {"target": "drawer_handle$0"},
        pose(pre[:3, 3] + [-0.15, 0.05, 0.1], [0.3, 1.0, 0.2]),
    )
    seen = [inst.state]
    wrench = np.zeros(6)
    for _ in range(2000):
        if inst.state == "approach":
            d = pre[:3, 3] - inst.H[:3, 3]
        elif inst.state == "push_forward":
            d = grasp[:3, 3] - inst.H[:3, 3]
            if np.linalg.norm(d) < 0.002:  # contact: the handle pushes back
                wrench = np.r_[grasp[:3, :3] @ [0, 0, -6.0], 0, 0, 0]
        elif inst.state == "push_down":
            d = np.array([0, 0, -1.0])
            wrench = (
                np.array([0, 0, 9.0, 0, 0, 0]) if inst.H[2, 3] < grasp[2, 3] - 0.01 else np.zeros(6)
            )
        else:
            d = np.array([-1.0, 0, 0])
            wrench = np.zeros(6)
        u = d / max(np.linalg.norm(d), 0.02)
        r = inst.step(
            np.clip(u, -1, 1),
            trigger=inst.state == "pull_open" and inst.H[0, 3] < grasp[0, 3] - 0.3,
            status=RobotStatus(wrench=wrench),
        )
        if r.state != seen[-1]:
            seen.append(r.state)
        if r.done:
            break
    assert seen == ["approach", "push_forward", "push_down", "pull_open", "exit"]
    # pulled out along the drawer axis (world −x for this drawer), within the prismatic range
    assert grasp[0, 3] - inst.H[0, 3] == pytest.approx(0.3, abs=0.02)


def test_cabinet_door_follows_the_hinge_circle(world) -> None:
    sk = load_skill("open_cabinet")
    frames = world.odb.get("cabinet_door").frames
    g = world.pose("cabinet$0") @ frames["grasp_frame"]
    hinge = (world.pose("cabinet$0") @ frames["hinge_frame"])[:3, 3]
    pre = world.pose("cabinet$0") @ frames["pre_grasp_frame"]
    inst = SkillInstance(sk, world, {"target": "cabinet$0"}, pre)
    for _ in range(120):
        goal = g if inst.state == "reach.go_closer" else pre
        d = goal[:3, 3] - inst.H[:3, 3]
        inst.step(d / max(np.linalg.norm(d), 0.01))
        if inst.state == "pull_open":
            break
    assert inst.state == "pull_open"
    for _ in range(60):
        inst.step([-1.0, 0.3, 0])
    r = inst.H[:3, 3] - hinge
    assert np.hypot(r[0], r[1]) == pytest.approx(0.35, abs=1e-9)
    assert abs(r[2]) < 1e-9
    ang = math.atan2(r[1], r[0]) - math.atan2(g[1, 3] - hinge[1], g[0, 3] - hinge[0])
    assert abs(ang) > 0.3  # the door swung open


def test_target_pose_correction_moves_the_target(world) -> None:
    sk = load_skill("pour")
    th = world.pose("thermos$0")
    ee = th @ world.odb.get("thermos").frames["grasp_frame"]
    inst = SkillInstance(sk, world, {"grasped": "thermos$0", "target": "red_mug$0"}, ee)
    mug0 = world.pose("red_mug$0").copy()
    inst.start_correction()
    r = None
    for _ in range(10):
        r = inst.step([0, 1, 0])
    assert r.correcting and r.state == "translational"
    moved = world.pose("red_mug$0")[:3, 3] - mug0[:3, 3]
    np.testing.assert_allclose(moved, [0, 10 * 0.08 * DT, 0], atol=1e-12)
    np.testing.assert_allclose(inst.H[:3, 3] - ee[:3, 3], moved, atol=1e-12)
    inst.stop_correction()
    ev = inst.step([0, 0, 0]).events
    assert [e["type"] for e in ev][0] == "correction_end"


# ------------------------------------------------------------------ bad input


def test_non_finite_command(mworld) -> None:
    inst = make(mworld, approach_like(), start_pose(0))
    with pytest.raises(DataError, match=r"step: command u must be finite, got \[nan, 0.0, 0.0\]"):
        inst.step([math.nan, 0, 0])
    with pytest.raises(DataError, match=r"shape \(3,\)"):
        inst.step([0, 0])
    with pytest.raises(DataError, match="dt must be"):
        inst.step([0, 0, 0], dt=0.0)


def test_binding_to_class_lacking_a_frame(mworld) -> None:
    d = one_state(
        [{"mapping": ["tx", 0, 0, 0, 0, 0]}],
        [{"mapping": ["x", "x", "x", 0, 0, 0], "reference": "target.grasp_frame"}],
        entities={"target": {}},
    )
    with pytest.raises(
        WorldError,
        match=r"entity 'target' bound to 'table\$0' \(class table\) lacks frame 'grasp_frame'",
    ):
        SkillInstance(load_skill(d), mworld, {"target": "table$0"}, np.eye(4))


def test_binding_errors(mworld) -> None:
    sk = load_skill("open_drawer")
    with pytest.raises(WorldError, match="entity 'target' of skill 'open_drawer' is not bound"):
        SkillInstance(sk, mworld, {}, np.eye(4))
    with pytest.raises(
        WorldError, match=r"needs class _drawer_handle, but 'red_mug\$0' is a red_mug"
    ):
        SkillInstance(sk, mworld, {"target": "red_mug$0"}, np.eye(4))
    with pytest.raises(WorldError, match="unknown object instance 'nope'"):
        SkillInstance(sk, mworld, {"target": "nope"}, np.eye(4))
    with pytest.raises(WorldError, match="has no entity 'grasped'"):
        SkillInstance(sk, mworld, {"target": "drawer_handle$0", "grasped": "red_mug$0"}, np.eye(4))
    with pytest.raises(DataError, match="ee_start"):
        SkillInstance(sk, mworld, {"target": "drawer_handle$0"}, np.full((4, 4), np.nan))


def test_pour_end_to_end(world) -> None:
    """Translational → tilt (< 0.3 m) → pour (tilt > 0.45 rad) → upright → exit, with the tip held
    above the mug while pouring and E_SCT a rigid transform throughout (no numeric drift)."""
    f = world.odb.get("thermos").frames
    th = world.pose("thermos$0").copy()
    th[:3, 3] += [-0.1, 0.1, 0.1]
    world.update_pose("thermos$0", th)
    inst = SkillInstance(
        load_skill("pour"),
        world,
        {"grasped": "thermos$0", "target": "red_mug$0"},
        th @ f["grasp_frame"],
    )
    mug_tip = (world.pose("red_mug$0") @ world.odb.get("red_mug").frames["tip_frame"])[:3, 3]

    def tip():
        return inst.H @ inst.ctx.attached["grasped"] @ f["tip_frame"]

    seen, max_tilt = [inst.state], 0.0
    seen_pour_d = np.inf
    for i in range(1500):
        T = tip()
        d = (mug_tip - T[:3, 3])[:2]
        if inst.state == "pour":
            lean = T[:2, 2] / max(np.linalg.norm(T[:2, 2]), 1e-9)
            u = np.r_[lean, 0.0] if i < 400 else np.r_[-lean, 0.0]
            assert np.linalg.norm(d) <= seen_pour_d + 1e-9  # pulled in, never away
            seen_pour_d = np.linalg.norm(d)
            max_tilt = max(max_tilt, math.acos(min(1.0, T[2, 2])))
        else:
            u = (
                np.r_[d / max(np.linalg.norm(d), 0.05), 0.0]
                if inst.state != "upright"
                else np.zeros(3)
            )
            seen_pour_d = np.inf
        r = inst.step(np.clip(u, -1, 1), trigger=inst.state == "upright" and i % 2 == 0)
        R = r.ee_target[:3, :3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        if r.state != seen[-1]:
            seen.append(r.state)
        if r.done:
            break
    assert seen == ["translational", "tilt_towards_target", "pour", "upright", "exit"]
    assert max_tilt > 1.0
    assert np.linalg.norm((mug_tip - tip()[:3, 3])[:2]) < 0.01


#: The library world's cabinet door instance is ``cabinet_door$0``.
BINDINGS = {**LIBRARY_BINDINGS, "open_cabinet": {"target": "cabinet_door$0"}}


@pytest.mark.parametrize("name", sorted(BINDINGS))
def test_library_skills_bind_and_step_in_the_bundled_kitchen(name: str) -> None:
    from sctlearn.sct import library_dir

    path = library_dir() / "worlds" / "kitchen.yaml"
    if not path.is_file():
        pytest.skip("library/worlds/kitchen.yaml is not present")
    w = WorldModel.from_yaml(path)
    b = BINDINGS[name]
    if any(i not in w for i in b.values()):
        pytest.skip(f"kitchen world lacks {sorted(b.values())}")
    ent = next(iter(b.values()))
    ee = w.pose(ent) @ w.get(ent).cls.frames["pre_grasp_frame"]
    inst = SkillInstance(load_skill(name), w, b, ee)
    r = inst.step([0.2, -0.1, 0.3])
    assert r.ee_target.shape == (4, 4) and np.all(np.isfinite(r.ee_target))


LIBRARY_STATES = [
    ("open_drawer", "approach", {"target": "drawer_handle$0"}, 1e-9),
    ("open_drawer", "push_forward", {"target": "drawer_handle$0"}, 1e-9),
    ("open_drawer", "pull_open", {"target": "drawer_handle$0"}, 1e-9),
    ("open_cabinet", "reach.go_closer", {"target": "cabinet$0"}, 1e-9),
    # the velocity limit after the door's projection shortens a step along its chord, which
    # leaves the arc by up to step²/8R (micrometres; 9.9e-9 m found by hypothesis)
    ("open_cabinet", "pull_open", {"target": "cabinet$0"}, 1e-5),
    ("pour", "translational", {"grasped": "thermos$0", "target": "red_mug$0"}, 1e-9),
    ("pour", "pour", {"grasped": "thermos$0", "target": "red_mug$0"}, 1e-9),
    # the tilt depends on the position, so its target moves: only approximately monotone
    ("pour", "tilt_towards_target", {"grasped": "thermos$0", "target": "red_mug$0"}, 1e-5),
    ("drink", "bring", {"grasped": "red_mug$0", "mouth": "mouth$0"}, 1e-9),
    ("drink", "sip", {"grasped": "red_mug$0", "mouth": "mouth$0"}, 1e-9),
]


def _single_state(skill_name: str, state: str):
    d = load_skill(skill_name).to_dict()
    sd = d["states"][state]
    sd["transitions"] = [{"to": "exit", "predicates": [{"trigger": True}]}]
    d["states"], d["start"] = {state: sd}, state
    return load_skill(d)


@pytest.mark.parametrize(("skill_name", "state", "bindings", "tol"), LIBRARY_STATES)
@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(us=st.lists(command, min_size=30, max_size=30), offset=st.tuples(unit, unit, unit))
def test_library_states_keep_their_constraints(
    odb, skill_name, state, bindings, tol, us, offset
) -> None:
    """In every library state, E_SCT satisfies the active constraints after each step, or its
    distance to them does not grow while it is pulled in."""
    w = WorldModel.from_dict(KITCHEN, odb)
    ent = bindings.get("target", bindings.get("grasped"))
    H0 = (w.pose(ent) @ w.get(ent).cls.frames["pre_grasp_frame"]).copy()
    H0[:3, 3] += 0.1 * np.asarray(offset)
    inst = SkillInstance(_single_state(skill_name, state), w, bindings, H0)
    prev = inst.constraint_distances()
    for u in us:
        inst.step(u)
        cur = inst.constraint_distances()
        for a, b in zip(prev, cur, strict=True):
            assert b <= max(a, 1e-9) + tol, (prev, cur)
        prev = cur
    # zero command: once pulled in, nothing moves
    for _ in range(300):
        inst.step(np.zeros(3))
    H = inst.H.copy()
    for _ in range(3):
        np.testing.assert_allclose(inst.step(np.zeros(3)).ee_target, H, atol=1e-12)


def test_trigger_is_latched_while_the_transition_is_blocked(world) -> None:
    mug_ee = world.pose("red_mug$0") @ world.odb.get("red_mug").frames["grasp_frame"]
    inst = SkillInstance(load_skill("pick"), world, {"target": "red_mug$0"}, mug_ee)
    far = pose(mug_ee[:3, 3] + [0.0, 0.0, 0.1])  # the interpolator lags 10 cm behind
    r = inst.step([0, 0, 0], trigger=True, status=RobotStatus(ee_frame=far))
    assert r.state == "approach" and r.blocked
    for _ in range(3):  # trigger released, still blocked
        r = inst.step([0, 0, 0], trigger=False, status=RobotStatus(ee_frame=far))
        assert r.state == "approach"
    r = inst.step([0, 0, 0], trigger=False, status=RobotStatus(ee_frame=inst.H))
    assert r.state == "close_gripper"


def test_look_ahead_api_has_no_side_effects(world) -> None:
    sk = load_skill("open_drawer")
    inst = SkillInstance(sk, world, {"target": "drawer_handle$0"}, start_pose(3))
    H, state, t = inst.H.copy(), inst.state, inst.t
    Hp = inst.preview([1, 0, 0])
    assert np.array_equal(inst.H, H) and inst.state == state and inst.t == t
    np.testing.assert_allclose(inst.step([1, 0, 0]).ee_target, Hp, atol=1e-15)
    tr = inst.transitions[0]
    assert tr.to == "push_forward"
    pre = _at(world, "pre_grasp_frame")
    v = inst.predicate_value(tr.predicates[0])
    assert v == pytest.approx(np.linalg.norm(inst.H[:3, 3] - pre[:3, 3]), abs=1e-12)
    np.testing.assert_allclose(inst.frame_pose("target.pre_grasp_frame"), pre)
    assert inst.state_ee_config("push_down") == ("grasp", {"fingers": "hook", "force": 15})
