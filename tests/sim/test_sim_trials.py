"""Trials are samples, users are not oracles, the simulator can fail a skill."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from sctlearn.sct import resolve_skill_path
from sctlearn.sim import run_trials
from sctlearn.sim.perception import PerceptionError
from sctlearn.sim.trials import GIVE_UP_RANGE_S, HAND_CONTACT_FAIL_N, draw_trial
from sctlearn.sim.users import EmgParams, SpaceMouseParams, sample_params


def test_each_seed_draws_its_own_person_start_and_perception():
    ids = ["drawer_handle$0", "red_mug$0"]
    a, b = draw_trial(1, "spacemouse", ids), draw_trial(2, "spacemouse", ids)
    again = draw_trial(1, "spacemouse", ids)
    assert a.user == again.user and np.allclose(a.chair_offset, again.chair_offset)
    assert a.user != b.user
    assert not np.allclose(a.chair_offset, b.chair_offset)
    assert not np.allclose(a.perception["red_mug$0"], b.perception["red_mug$0"])
    assert isinstance(a.user, SpaceMouseParams)
    assert isinstance(draw_trial(1, "emg", ids).user, EmgParams)
    # sampled parameters stay within their documented ranges
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = sample_params("emg", rng)
        assert 0.2 <= p.delay_s <= 0.35 and 0.92 <= p.trigger_reliability <= 0.98
        assert 2.0 <= p.lowpass_hz <= 3.0


def test_perception_error_statistics_match_the_documented_sigma():
    err = PerceptionError(sigma_xy=0.02, sigma_z=0.005, sigma_yaw_deg=2.0)
    ids = [f"o{i}" for i in range(400)]
    offs = draw_trial(5, "spacemouse", ids, err).perception
    d = np.array([o[:3, 3] for o in offs.values()])
    assert np.std(d[:, 0]) == pytest.approx(0.02, rel=0.15)  # 400 draws: ±15 %
    assert np.std(d[:, 2]) == pytest.approx(0.005, rel=0.15)


def test_seeds_give_a_spread_of_times():
    rep = run_trials("open_drawer", "kitchen", "spacemouse", trials=5, seed=3, max_time=35.0)
    times = np.array([t.time_s for t in rep.trials if t.success])
    assert times.size >= 3
    q1, q3 = np.percentile(times, [25, 75])
    assert q3 - q1 > 0.3  # s: the trials differ (they were within 0.1 s of each other)


def test_the_person_never_reads_the_skill(monkeypatch):
    from sctlearn.sct import SkillInstance

    def forbidden(*a, **k):
        raise AssertionError("the simulated user looked into the skill")

    monkeypatch.setattr(SkillInstance, "preview", forbidden)
    monkeypatch.setattr(SkillInstance, "predicate_value", forbidden)
    t = run_trials("open_drawer", "kitchen", "spacemouse", 1, seed=0, vary=False).trials[0]
    assert t.success and t.outcome["drawer_opening_m"] >= 0.25


def test_skill_frames_use_the_perceived_pose_physics_the_true_one():
    from sctlearn.sim.engine import EdanSim
    from sctlearn.sim.runner import _prepare
    from sctlearn.sim.tasks import task_for
    from sctlearn.sim.trials import shared_trial
    from sctlearn.sim.users import make_user

    sk, wm, sw, b, _ = _prepare("pour", "kitchen", None)
    sim = EdanSim(sw, seed=1)
    ids = [o for o in sw.objects if o in wm.instances]
    setup = draw_trial(1, "spacemouse", ids, PerceptionError(0, 0, 0), {"red_mug$0": [0.05, 0, 0]})
    shared_trial(sk, wm, sim, b, task_for(sk), make_user("spacemouse", 1), 1, 0.5, None, setup)
    true = sim.world.get("red_mug$0").pose()
    assert np.allclose(wm.pose("red_mug$0")[:3, 3] - true[:3, 3], [0.05, 0, 0], atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("physics", ["kinematic", "mujoco"])
def test_five_cm_pour_target_error_spills_without_correction_and_not_with_it(physics):
    bias = {"red_mug$0": [0.05, 0.0, 0.0]}
    exact = PerceptionError(0.0, 0.0, 0.0)
    kw = {
        "seed": 1,
        "perception": exact,
        "perception_bias": bias,
        "max_time": 90.0,
        "physics": physics,
    }
    off = run_trials(
        "pour", "kitchen", "spacemouse", 2, user_overrides={"uses_correction": False}, **kw
    )
    on = run_trials("pour", "kitchen", "spacemouse", 2, **kw)
    assert all(not t.success and t.spill_ml > 0 for t in off.trials)
    assert all(t.outcome["failure"] == "spilled" for t in off.trials)
    assert any(t.success and t.outcome["target_corrections"] >= 1 for t in on.trials)
    assert np.mean([t.spill_ml for t in on.trials]) < np.mean([t.spill_ml for t in off.trials])


def _rotated_drawer(tmp_path: Path, deg: float) -> Path:
    d = yaml.safe_load(resolve_skill_path("open_drawer").read_text())
    ac = d["states"]["pull_open"]["active_constraints"][0]["explicit_model"]["kwargs"]
    ac["origin"]["rpy"] = [0.0, float(np.radians(deg)), 0.0]  # EE y is vertical at the handle
    d["name"] = f"open_drawer_rot{deg:g}"
    d["task"] = "open_drawer"
    p = tmp_path / "rot.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def test_drawer_axis_rotated_20_degrees_fails_or_stops(tmp_path):
    p = _rotated_drawer(tmp_path, 20.0)
    rep = run_trials(p, "kitchen", "spacemouse", 2, seed=0, vary=False, max_time=60.0)
    for t in rep.trials:
        assert (not t.success) or t.safety_stops > 0, t
        # the constraint drags the hand across the drawer's joint: the handle binds
        assert t.outcome["drawer_opening_m"] < 0.25 or t.safety_stops > 0
        assert t.max_force_n > 15.0


def test_hand_pressed_into_the_table_is_a_recorded_failure(tmp_path):
    # a skill of no known task whose only state lets the hand go down; the user aims at the
    # table's origin (its grasp frame defaults to it), i.e. presses the hand into the top
    doc = {
        "schema_version": 1,
        "name": "press_table",
        "entities": {"target": {"class": "table"}},
        "parameters": {"k_trans": 0.08, "k_rot": 0.4},
        "states": {
            "down": {
                "input_mapping": [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}],
                "transitions": [{"to": "exit", "predicates": [{"timeout": 30.0}]}],
            }
        },
    }
    p = tmp_path / "press_table.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    world = {  # a table right under the hand's start (the hand is at x 0.75, y -0.35, z 0.8)
        "wheelchair": {"pose": {"xyz": [0, 0, 0], "yaw": 0}},
        "objects": [{"id": "table$0", "class": "table", "xyz": [0.85, -0.35, 0.0], "yaw": 0}],
    }
    w = tmp_path / "desk.yaml"
    w.write_text(yaml.safe_dump(world, sort_keys=False))
    t = run_trials(p, w, "spacemouse", 1, seed=0, vary=False, max_time=40.0).trials[0]
    assert t.outcome["hand_contacts"]["table$0"] > HAND_CONTACT_FAIL_N
    assert not t.success
    assert t.outcome["failure"] == "hand_contact:table$0"


def test_give_up_time_is_drawn_per_person_within_its_range():
    ids = ["drawer_handle$0"]
    g = np.array(
        [draw_trial(s, u, ids).user.give_up_s for s in range(40) for u in ("spacemouse", "emg")]
    )
    lo, hi = GIVE_UP_RANGE_S
    assert np.all((g >= lo) & (g <= hi)) and np.ptp(g) > 0.5 * (hi - lo)
    # its own stream: every other draw of the seed is what it was without it
    a = draw_trial(7, "spacemouse", ids)
    rng = np.random.default_rng([7, 3])
    assert a.user.delay_s == sample_params("spacemouse", rng).delay_s
    assert draw_trial(7, "spacemouse", ids, user_overrides={"give_up_s": 1.0}).user.give_up_s == 1.0


def test_a_stuck_person_gives_up_before_the_time_limit(tmp_path):
    # the 20°-rotated drawer axis binds the handle: no progress, the person stops
    p = _rotated_drawer(tmp_path, 20.0)
    over = {"give_up_s": 5.0}
    t = run_trials(
        p, "kitchen", "spacemouse", 1, seed=0, max_time=60.0, user_overrides=over
    ).trials[0]
    assert not t.success and t.outcome["gave_up"] and t.outcome["failure"] == "gave_up"
    assert t.time_s < 40.0
    assert t.outcome["longest_stall_s"] == pytest.approx(5.0, abs=0.15)
    # the reference person (give-up 35 s) on the library skill: no progress stall that long
    ok = run_trials("open_drawer", "kitchen", "spacemouse", 1, seed=0, vary=False).trials[0]
    assert ok.success and not ok.outcome["gave_up"] and ok.outcome["longest_stall_s"] < 20.0


def test_pour_succeeds_only_when_the_person_finishes():
    from sctlearn.sim import SimWorld
    from sctlearn.sim.engine import EdanSim
    from sctlearn.sim.tasks import Pour, TaskContext

    sim = EdanSim(SimWorld.from_yaml("kitchen"))
    w = sim.world
    ctx = TaskContext(sim, {}, Pour(), "red_mug$0", "bottle$0", {})
    w.get("red_mug$0").received_ml = 150.0  # everything poured, nothing spilled, upright
    assert Pour().success(ctx, done=True)[0]
    ok, out = Pour().success(ctx, done=False)  # the time ran out before the person finished
    assert not ok and out["poured_ml"] == 150.0 and out["upright"]
