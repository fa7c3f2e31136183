"""World physics, engine safety and simulated users."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sctlearn import se3
from sctlearn.errors import WorldError
from sctlearn.sim.engine import SAFETY_LEVELS, EdanSim
from sctlearn.sim.users import DirectUser, EmgUser, SpaceMouseUser
from sctlearn.sim.world import SimWorld, WorldWarning


@pytest.fixture(scope="module")
def odb():
    from sctlearn.sct import ObjectDatabase

    return ObjectDatabase.load()


@pytest.fixture()
def kitchen(odb):
    return SimWorld.from_yaml("kitchen", odb)


def _grasp_pose(o):
    return o.pose() @ o.grasp2obj()


def test_kitchen_has_everything_the_library_needs(kitchen):
    kinds = {o.kind for o in kitchen.objects.values()}
    assert kinds == {"fixed", "prismatic", "revolute", "graspable"}
    assert kitchen.mouth is not None
    assert len(kitchen.boundaries) == 2


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_drawer_never_passes_its_end_stop(seed):
    from sctlearn.sct import ObjectDatabase

    w = SimWorld.from_yaml("kitchen", ObjectDatabase.load())
    o = w.get("drawer_handle$0")
    rng = np.random.default_rng(seed)
    G = _grasp_pose(o)
    assert w.set_fingers(True, G) == o.id
    axis = o.base[:3, 0]
    D = G.copy()
    for _ in range(200):  # random pushes and pulls, far past both ends
        D = D.copy()
        D[:3, 3] += rng.normal(0, 0.02, 3) + rng.uniform(-0.01, 0.03) * axis
        w.constrain(D, 0.01)
        assert -1e-12 <= o.q <= o.params["travel"] + 1e-12


def test_drawer_friction_lags_by_friction_over_stiffness(kitchen):
    o = kitchen.get("drawer_handle$0")
    G = _grasp_pose(o)
    kitchen.set_fingers(True, G)
    axis = o.base[:3, 0]
    D = G.copy()
    D[:3, 3] += 0.1 * axis
    M = kitchen.constrain(D, 0.01)
    lag = float((D[:3, 3] - M[:3, 3]) @ axis)
    assert lag == pytest.approx(o.params["friction"] / kitchen.stiffness[0], abs=1e-9)
    # lateral motion is blocked by the rails: all of it shows as deviation
    D2 = D.copy()
    D2[:3, 3] += 0.01 * np.cross(axis, [0, 0, 1])
    M2 = kitchen.constrain(D2, 0.01)
    np.testing.assert_allclose(M2[:3, 3], M[:3, 3], atol=1e-12)


def test_door_angle_stays_within_its_range(kitchen):
    o = kitchen.get("cabinet_door$0")
    G = _grasp_pose(o)
    assert kitchen.set_fingers(True, G) == o.id
    hinge, sign = o.hinge()
    H = o.base @ hinge
    ee_in_obj = se3.inv(o.base) @ G
    for a in np.linspace(0, 2.5, 60):  # sweep past max_angle
        Rz = se3.make_pose(se3.so3_exp([0, 0, sign * a]))
        D = H @ Rz @ se3.inv(hinge) @ ee_in_obj
        kitchen.constrain(D, 0.01)
        assert 0.0 <= o.q <= o.params["max_angle"] + 1e-12
    assert o.q == pytest.approx(o.params["max_angle"])


def test_grasp_needs_position_and_orientation(kitchen):
    mug = kitchen.get("red_mug$0")
    G = _grasp_pose(mug)
    far = G.copy()
    far[:3, 3] += [0.0, 0.0, 0.08]
    assert kitchen.set_fingers(True, far) is None
    turned = G @ se3.make_pose(se3.so3_exp([0, 0, 1.2]))
    assert kitchen.set_fingers(True, turned) is None
    assert kitchen.set_fingers(True, G) == mug.id
    lifted = G.copy()
    lifted[:3, 3] += [0, 0, 0.1]
    kitchen.constrain(lifted, 0.01)
    assert mug.pose()[2, 3] == pytest.approx(mug.base[2, 3] + 0.1)
    kitchen.set_fingers(False, lifted)  # dropped: lands on the table, upright
    assert kitchen.attached is None
    assert mug.pose()[2, 3] == pytest.approx(mug.base[2, 3])


def test_held_object_cannot_go_through_the_table(kitchen):
    mug = kitchen.get("red_mug$0")
    G = _grasp_pose(mug)
    kitchen.set_fingers(True, G)
    D = G.copy()
    D[:3, 3] += [0, 0, -0.05]
    M = kitchen.constrain(D, 0.01)
    assert M[2, 3] == pytest.approx(G[2, 3])
    assert kitchen.held_weight() == 0.0  # resting on the table


def _tilt_about_spout(w, bottle, angle):
    """Tilt the held bottle by ``angle`` about world x through its spout."""
    spout = bottle.opening2world()
    P = se3.make_pose(np.eye(3), spout)
    return P @ se3.make_pose(se3.so3_exp([-angle, 0, 0])) @ se3.inv(P)


def test_liquid_lands_in_the_opening_below_and_is_conserved(kitchen):
    b = kitchen.get("bottle$0")
    mug = kitchen.get("red_mug$0")
    kitchen.set_fingers(True, _grasp_pose(b))
    # carry the bottle so its spout is 3 cm above the mug's opening, then tilt about the spout
    E = _grasp_pose(b)
    shift = mug.opening2world() + [0, 0, 0.03] - b.opening2world()
    E[:3, 3] += shift
    kitchen.constrain(E, 0.01)
    total0 = b.fill_ml + mug.fill_ml
    for _ in range(40):
        kitchen.constrain(
            _tilt_about_spout(kitchen, b, 1.3 / 40)
            @ kitchen.objects[b.id].pose()
            @ se3.inv(kitchen.obj_in_ee),
            0.01,
        )
        kitchen.flow(0.1)
    assert b.tilt() > 1.0
    assert mug.received_ml > 10.0
    assert kitchen.spilled_ml == 0.0
    assert b.fill_ml + mug.fill_ml + kitchen.spilled_ml == pytest.approx(total0)


def test_liquid_spills_when_not_over_an_opening(kitchen):
    b = kitchen.get("bottle$0")
    kitchen.set_fingers(True, _grasp_pose(b))
    E = _grasp_pose(b)
    E[:3, 3] += [0.0, -0.2, 0.1]  # away from the mug
    kitchen.constrain(E, 0.01)
    R = se3.make_pose(se3.so3_exp([-1.4, 0, 0]))
    kitchen.constrain(E @ R, 0.01)
    before = b.fill_ml
    kitchen.flow(0.5)
    assert kitchen.spilled_ml == pytest.approx(before - b.fill_ml)
    assert kitchen.spilled_ml > 0


def test_no_flow_below_the_threshold(kitchen):
    b = kitchen.get("bottle$0")
    kitchen.set_fingers(True, _grasp_pose(b))
    E = _grasp_pose(b)
    E[:3, 3] += [0.0, -0.2, 0.1]
    kitchen.constrain(E @ se3.make_pose(se3.so3_exp([-0.3, 0, 0])), 0.01)
    assert kitchen.flow(1.0) == 0.0


def _write_world(tmp_path, objects):
    import yaml

    p = tmp_path / "w.yaml"
    p.write_text(yaml.safe_dump({"objects": objects}))
    return p


def test_overlapping_fixed_objects_warn(tmp_path, odb):
    p = _write_world(
        tmp_path,
        [
            {"id": "table$0", "class": "table", "xyz": [1, 0, 0]},
            {"id": "table$1", "class": "table", "xyz": [1.2, 0.1, 0]},
        ],
    )
    with pytest.warns(WorldWarning, match=r"'table\$0' and 'table\$1' overlap"):
        SimWorld.from_yaml(p, odb)
    p2 = _write_world(
        tmp_path,
        [
            {"id": "table$0", "class": "table", "xyz": [1, 0, 0]},
            {"id": "table$1", "class": "table", "xyz": [3, 0, 0]},
        ],
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", WorldWarning)
        SimWorld.from_yaml(p2, odb)


def test_unknown_object_class_names_object_and_class(tmp_path, odb):
    p = _write_world(tmp_path, [{"id": "toaster$0", "class": "toaster", "xyz": [1, 0, 0]}])
    with pytest.raises(WorldError, match=r"objects\[0\].*toaster"):
        SimWorld.from_yaml(p, odb)


def test_unknown_world_object_lookup(kitchen):
    with pytest.raises(WorldError, match=r"unknown world object 'sofa\$0'"):
        kitchen.get("sofa$0")


def test_measured_pose_never_enters_the_boundaries(kitchen):
    sim = EdanSim(kitchen, seed=3)
    b = kitchen.boundaries
    head = b.zones[1].center
    target = se3.make_pose(sim.status.ee_frame[:3, :3], head)  # drive into the head zone
    for _ in range(300):
        st, _, _ = sim.step_shared(target)
        assert float(b.signed_distance(st.ee_measured[:3, 3])) >= -1e-9
    # the user's body too
    target = se3.make_pose(sim.status.ee_frame[:3, :3], [0.0, 0.0, 0.6])
    for _ in range(300):
        st, _, _ = sim.step_shared(target)
        assert float(b.signed_distance(st.ee_measured[:3, 3])) >= -1e-9


def test_direct_control_stops_at_the_boundary(kitchen):
    sim = EdanSim(kitchen, seed=1)
    zone = kitchen.boundaries.zones[0]
    for _ in range(400):
        p = sim.desired[:3, 3]
        v = 0.1 * (np.r_[0.0, 0.0, p[2]] - p) / np.linalg.norm(np.r_[0.0, 0.0, p[2]] - p)
        st = sim.step_direct(v)
        assert float(zone.signed_distance(sim.desired[:3, 3])) >= -1e-9
        assert float(kitchen.boundaries.signed_distance(st.ee_measured[:3, 3])) >= -1e-9


def test_safety_stop_fires_above_the_threshold(kitchen):
    sim = EdanSim(kitchen, seed=0, noise=0.0)
    mug = kitchen.get("red_mug$0")
    G = _grasp_pose(mug)
    sim.place(G)
    sim.set_fingers(True)
    assert kitchen.attached == mug.id
    down = G.copy()
    down[:3, 3] += [0, 0, -0.2]  # push the mug 20 cm into the table
    for _ in range(120):
        st, _, _ = sim.step_shared(down)
        assert np.linalg.norm(st.wrench[:3]) <= SAFETY_LEVELS["default"] + 1e-9
    assert sim.safety_stops >= 1
    assert sim.max_force > SAFETY_LEVELS["default"]
    # pressing gives an upward force from the table on the hand (environment on EE)
    sim2 = EdanSim(kitchen, seed=0, noise=0.0)
    sim2.place(G)
    sim2.set_fingers(True)
    D = G.copy()
    D[:3, 3] += [0, 0, -0.01]
    for _ in range(30):
        st, _, _ = sim2.step_shared(D)
    assert st.wrench[2] == pytest.approx(1000.0 * 0.01, rel=0.05)


def test_users_are_deterministic_and_shaped():
    u = np.array([1.0, 0.0, 0.0])
    a = [SpaceMouseUser(5).command(u, False) for _ in range(3)]
    s1, s2 = SpaceMouseUser(5), SpaceMouseUser(5)
    seq1 = [s1.command(u, k == 20)[0] for k in range(60)]
    seq2 = [s2.command(u, k == 20)[0] for k in range(60)]
    np.testing.assert_array_equal(np.array(seq1), np.array(seq2))
    assert a[0][0].tolist() == [0.0, 0.0, 0.0]  # reaction delay
    # direction error bounded by 10° (plus 3 % noise)
    late = np.array(seq1[10:])
    ang = np.degrees(np.arccos(np.clip(late[:, 0] / np.linalg.norm(late, axis=1), -1, 1)))
    assert ang.max() < 15.0
    # EMG: intentions well below the activity threshold (0.1) read zero
    e = EmgUser(3)
    outs = [e.command(np.array([0.05, 0.0, 0.0]), False)[0] for _ in range(120)]
    assert np.mean([np.any(o) for o in outs]) < 0.1
    # direct: a mode switch costs 1-2 s of no command
    d = DirectUser(2)
    assert not d.select("rotation")
    n = 0
    while not d.select("rotation"):
        assert not np.any(d.command(u, False)[0])
        n += 1
    assert 1.0 <= n / 30.0 <= 2.0 + 1 / 30
    assert d.mode_switches == 1


def test_emg_trigger_latency_and_reliability():
    hits, delays = 0, []
    for seed in range(40):
        e = EmgUser(seed)
        for k in range(90):
            _, trig = e.command(np.zeros(3), k >= 5)
            if trig:
                hits += 1
                delays.append((k - 5) / 30.0)
                break
    assert hits >= 36  # 95 % per attempt, a missed one retried after 1 s
    assert min(delays) >= 0.4 - 1e-9  # the trained user's 0.4 s latency
    assert math.isfinite(max(delays))
