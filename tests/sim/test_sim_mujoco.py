"""The MuJoCo backend: model built from the DH table and the object database, control, grasp."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

import mujoco  # noqa: E402

from sctlearn.sim import SimWorld, run_trials  # noqa: E402
from sctlearn.sim import mujoco_backend as mb  # noqa: E402
from sctlearn.sim.robot import chair_pose, forward_kinematics  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    return mb.MujocoSim(SimWorld.from_yaml("kitchen"), seed=0)


def test_mjcf_arm_matches_the_dh_kinematics(sim, rng):
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, 8)
        chair = rng.uniform(-0.5, 0.5, 3)
        sim.data.qpos[sim._arm_q] = q
        sim.data.qpos[sim._chair_q] = chair
        mujoco.mj_forward(sim.model, sim.data)
        want = chair_pose(*chair) @ forward_kinematics(q)
        assert np.allclose(sim._ee(), want, atol=1e-9)  # same chain, exact maths
    sim.reset(0)


def test_model_takes_joints_and_masses_from_the_object_database(sim):
    m = sim.model
    j = m.joint("drawer_handle$0/joint")
    assert j.type[0] == mujoco.mjtJoint.mjJNT_SLIDE
    assert np.allclose(j.range, [0.0, 0.35]) and j.frictionloss[0] == pytest.approx(8.0)
    assert j.damping[0] == pytest.approx(20.0)
    assert m.joint("cabinet_door$0/joint").type[0] == mujoco.mjtJoint.mjJNT_HINGE
    assert m.body("bottle$0").mass[0] == pytest.approx(0.1)  # library/objects/containers.yaml
    assert m.body("thermos$0").mass[0] == pytest.approx(0.45)
    lim = np.degrees(m.jnt_range[[m.joint(f"q{k}").id for k in range(8)]][:, 1])
    assert np.allclose(lim, [90, 170, 120, 170, 120, 170, 120, 170], atol=1e-3)


def test_gravity_compensated_impedance_holds_and_tracks(sim):
    sim.reset(0)
    ee0 = sim._ee().copy()
    for _ in range(15):  # 0.5 s holding the start pose
        sim.step_shared(ee0)
    assert np.linalg.norm(sim._ee()[:3, 3] - ee0[:3, 3]) < 2e-3
    tgt = ee0.copy()
    tgt[:3, 3] += [0.0, 0.03, 0.0]
    for _ in range(60):  # 2 s: the interpolator and the impedance reach it
        sim.step_shared(tgt)
    assert np.linalg.norm(sim._ee()[:3, 3] - tgt[:3, 3]) < 2e-3
    assert np.linalg.norm(sim.status.wrench[:3]) < 7.0  # free space: only the ±3 N noise


def _sim_with_a_table(xyz: list[float]) -> mb.MujocoSim:
    """A MuJoCo sim whose world is one table with its base at ``xyz``."""
    from sctlearn.sct import ObjectDatabase, WorldModel

    wm = WorldModel.from_dict(
        {"objects": [{"id": "table$0", "class": "table", "xyz": xyz}]}, ObjectDatabase.load()
    )
    return mb.MujocoSim(SimWorld.from_world_model(wm), seed=0)


def test_hand_pressed_on_the_table_is_a_contact_with_its_force():
    s = _sim_with_a_table([0.85, -0.35, 0.0])  # a table right under the hand's start
    ee = s._ee().copy()
    tgt = ee.copy()
    tgt[2, 3] = 0.75  # the fingertips (1.9 cm below the EE point) 2 cm into the top
    for _ in range(90):
        s.step_shared(tgt)
    f = s.world.hand_contacts.get("table$0", 0.0)
    assert f > 10.0
    assert s.status.wrench[2] > 10.0  # the table pushes the hand up (≈ K · 2 cm)
    assert s.safety_stops == 0
    # the contact sensor's net wrench equals the sum over the hand's contacts
    m, d = s.model, s.data
    mujoco.mj_forward(m, d)
    p0 = d.site_xpos[s._site]
    want = np.zeros(6)
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        if c.geom1 in s._hand_geoms or c.geom2 in s._hand_geoms:
            mujoco.mj_contactForce(m, d, i, f6)
            fw = c.frame.reshape(3, 3).T @ f6[:3] * (-1.0 if c.geom1 in s._hand_geoms else 1.0)
            want += np.r_[fw, np.cross(c.pos - p0, fw)]
    sens = s._sens
    got_f = -sens[1:4]
    got_t = -sens[4:7] + np.cross(sens[7:10] - p0, got_f)
    assert want[2] > 10.0
    assert np.allclose(got_f, want[:3], atol=1e-6) and np.allclose(got_t, want[3:], atol=1e-6)


def test_the_forearm_on_a_table_is_an_arm_contact():
    # a table top (1.0 m) through the middle of the descending forearm (elbow at 1.18 m, wrist
    # joint at 0.80 m); its edge (x 0.5 m) stops short of the palm (from x 0.67 m)
    s = _sim_with_a_table([0.1, -0.35, 0.25])
    ee = s._ee().copy()
    for _ in range(30):
        s.step_shared(ee)
    assert s.world.arm_contacts.get("table$0", 0.0) > 1.0
    assert s.world.hand_contacts == {}
    # the link's contact is not the hand's: no contact wrench on the hand
    assert s._sens[0] == 0


def test_grasp_weld_breaks_above_its_force(monkeypatch):
    s = mb.MujocoSim(SimWorld.from_yaml("kitchen"), seed=0)
    o = s.world.get("thermos$0")
    H = o.pose().copy()
    H[2, 3] += 0.08
    ee = H @ o.grasp2obj()
    s.place(ee)
    o.pose_ = H
    assert s.hold(ee) == "thermos$0"
    for _ in range(15):
        s.step_shared(s._ee())
    assert s.slips == 0 and s.world.attached == "thermos$0"  # 0.45 kg: held
    # the grasp constraint's force is the object's weight on the hand (noise-free estimate)
    assert s._ext[2] == pytest.approx(-0.45 * 9.81, abs=0.3)
    assert np.linalg.norm(s._ext[:2]) < 0.3
    monkeypatch.setattr(mb, "WELD_BREAK_N", 3.0)  # weaker than its 4.4 N weight
    for _ in range(15):
        s.step_shared(s._ee())
    assert s.slips == 1 and s.world.attached is None
    assert s.world.get("thermos$0").pose()[2, 3] < H[2, 3] - 0.05  # it fell onto the table


def _nominal_on_mujoco(skill="open_drawer", **kw):
    """The nominal trial (seed 0, reference person) of ``skill`` on the MuJoCo backend."""
    return run_trials(skill, "kitchen", "spacemouse", 1, seed=0, vary=False, physics="mujoco", **kw)


def test_open_drawer_on_mujoco():
    t = _nominal_on_mujoco(max_time=40.0).trials[0]
    assert t.success, t
    assert t.states_visited == ["approach", "push_forward", "push_down", "pull_open", "exit"]
    assert 0.25 <= t.outcome["drawer_opening_m"] <= 0.35  # the slide joint's end stop
    assert t.safety_stops == 0
    # regression against the all-Python 1 kHz law with a spring grasp (before the contact
    # sensor and the grasp constraint): 15.0 s, peak 15.0 N on the same nominal trial
    assert 12.0 <= t.time_s <= 18.0
    assert 8.0 <= t.max_force_n <= 25.0


def test_unknown_physics_backend():
    from sctlearn.errors import ArgumentError

    with pytest.raises(ArgumentError, match="physics: unknown backend 'bullet'"):
        run_trials("open_drawer", physics="bullet")


def test_record_on_mujoco_writes_the_same_topics_plus_contacts(tmp_path):
    from mcap.reader import make_reader

    out = tmp_path / "run.mcap"
    _nominal_on_mujoco(max_time=2.0, record=out)
    with open(out, "rb") as fh:
        summary = make_reader(fh).get_summary()
    topics = {c.topic for c in summary.channels.values()}
    assert {"/ee_pose", "/ee_wrench", "/joint_states", "/tf", "/scene", "/contacts"} <= topics


@pytest.mark.slow
def test_pour_and_a_rotated_drawer_axis_on_mujoco(tmp_path):
    pour = _nominal_on_mujoco("pour", max_time=40.0).trials[0]
    assert pour.success and pour.spill_ml == 0.0
    import yaml

    from sctlearn.sct import resolve_skill_path

    d = yaml.safe_load(resolve_skill_path("open_drawer").read_text())
    kw = d["states"]["pull_open"]["active_constraints"][0]["explicit_model"]["kwargs"]
    kw["origin"]["rpy"] = [0.0, float(np.radians(20.0)), 0.0]  # about the vertical EE y
    d["name"], d["task"] = "open_drawer_rot20", "open_drawer"
    skill = tmp_path / "rot.yaml"
    skill.write_text(yaml.safe_dump(d, sort_keys=False))
    rot = _nominal_on_mujoco(skill, max_time=60.0).trials[0]
    assert not rot.success or rot.safety_stops > 0
    assert rot.outcome["drawer_opening_m"] < 0.25 or rot.safety_stops > 0
