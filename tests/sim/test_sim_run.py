"""``sctlearn run`` / ``sctlearn record``: library skills in the kitchen, bad input, round trips."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.errors import ArgumentError, WorldError
from sctlearn.sim.runner import run_trials

REPO = Path(__file__).resolve().parents[2]


def _runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 keeps stderr apart already
        return CliRunner()


@pytest.mark.parametrize(
    ("skill", "key", "lo"),
    [
        ("open_drawer", "drawer_opening_m", 0.25),
        ("open_cabinet", "door_angle_deg", 60.0),
        ("pick", "lifted_m", 0.05),
        ("pour", "poured_ml", 135.0),
        ("release", "on_surface", True),
    ],
)
def test_library_skills_succeed_in_the_kitchen(skill, key, lo):
    # the nominal trial: reference user, the world file's start pose, exact perception
    rep = run_trials(skill, "kitchen", "spacemouse", trials=1, seed=0, vary=False)
    t = rep.trials[0]
    assert t.success, t
    assert t.states_visited[-1] == "exit"
    assert t.spill_ml == 0.0
    assert t.safety_stops == 0
    v = t.outcome[key]
    assert v >= lo if not isinstance(lo, bool) else v is lo


def test_identical_seeds_give_identical_results():
    a = run_trials("pour", "kitchen", "emg", trials=2, seed=7, max_time=15.0).to_dict()
    b = run_trials("pour", "kitchen", "emg", trials=2, seed=7, max_time=15.0).to_dict()
    assert a == b
    c = run_trials("pour", "kitchen", "emg", trials=1, seed=8, max_time=15.0).to_dict()
    assert c["trials"][0]["seed"] != a["trials"][0]["seed"]


def test_direct_control_baseline_counts_mode_switches():
    rep = run_trials("pour", "kitchen", "direct", trials=1, seed=0)
    t = rep.trials[0]
    assert rep.control == "direct"
    assert t.mode_switches >= 3
    shared = run_trials("pour", "kitchen", "spacemouse", trials=1, seed=0).trials[0]
    assert shared.time_s < t.time_s


def test_trials_zero_is_an_argument_error():
    with pytest.raises(ArgumentError, match="trials: need at least 1 trial, got 0"):
        run_trials("open_drawer", trials=0)
    res = _runner().invoke(app, ["run", "open_drawer", "--trials", "0"])
    assert res.exit_code == 2
    assert "error: --trials: need at least 1 trial, got 0" in res.stderr


def test_unknown_world_object_binding_names_entity_and_object():
    with pytest.raises(WorldError, match=r"unknown world object 'drawer\$9' for entity 'target'"):
        run_trials("open_drawer", bindings={"target": "drawer$9"})
    res = _runner().invoke(app, ["run", "open_drawer", "--bind", "target=drawer$9"])
    assert res.exit_code == 2
    assert "drawer$9" in res.stderr and "'target'" in res.stderr


def test_unknown_entity_binding_names_entity_and_skill():
    with pytest.raises(WorldError, match=r"skill 'open_drawer' has no entity 'handle'"):
        run_trials("open_drawer", bindings={"handle": "drawer_handle$0"})


def test_binding_an_instance_of_the_wrong_class():
    with pytest.raises(WorldError, match=r"red_mug\$0"):
        run_trials("open_drawer", bindings={"target": "red_mug$0"})


def test_skill_frames_the_world_objects_lack(tmp_path):
    sk = yaml.safe_load((REPO / "library" / "skills" / "pick.yaml").read_text())
    sk["name"] = "pick_lid"
    sk["states"]["approach"]["active_constraints"][0]["reference"] = "target.lid_frame"
    p = tmp_path / "pick_lid.yaml"
    p.write_text(yaml.safe_dump(sk))
    from sctlearn.errors import SctlearnError

    with pytest.raises(SctlearnError, match="lid_frame"):
        run_trials(p, "kitchen", trials=1)
    res = _runner().invoke(app, ["run", str(p)])
    assert res.exit_code == 2
    assert "lid_frame" in res.stderr


def test_unknown_world_file():
    with pytest.raises(WorldError, match="no such world file or library world"):
        run_trials("open_drawer", world="garage")


def test_direct_baseline_only_for_known_tasks():
    with pytest.raises(ArgumentError, match="no direct-control baseline for skill 'release'"):
        run_trials("release", user="direct")


def test_run_json_shape_and_record_round_trip(tmp_path):
    out = tmp_path / "run.mcap"
    res = _runner().invoke(
        app, ["run", "release", "--trials", "2", "--seed", "3", "--record", str(out), "--json"]
    )
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert set(doc) >= {"trials", "success_rate", "median_time_s"}
    t0 = doc["trials"][0]
    for k in (
        "success",
        "time_s",
        "spill_ml",
        "max_force_n",
        "safety_stops",
        "mode_switches",
        "states_visited",
    ):
        assert k in t0
    assert doc["success_rate"] == 1.0
    info = _runner().invoke(app, ["info", str(out), "--json"])
    assert info.exit_code == 0, info.stderr
    rep = json.loads(info.stdout)["files"][0]
    names = {tp["name"] for tp in rep["topics"]}
    assert {"/ee_pose", "/ee_wrench", "/sct/state", "/joint_states", "/tf", "/scene"} <= names
    assert rep["pose_topic"] == "/ee_pose"
    from sctlearn.io.load import load_demonstration

    demo = load_demonstration(out)
    total = sum(t["time_s"] for t in doc["trials"])
    assert demo.duration == pytest.approx(total + 1.0, abs=0.1)  # 1 s gap between trials


def test_record_writes_demos_and_truth(tmp_path):
    from sctlearn.io.load import load_demonstration

    res = _runner().invoke(
        app,
        [
            "record",
            "--task",
            "open_drawer",
            "--demos",
            "2",
            "--seed",
            "4",
            "--out",
            str(tmp_path),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.stderr
    truth = json.loads((tmp_path / "truth.json").read_text())
    assert [d["file"] for d in truth["demos"]] == ["open_drawer_00.mcap", "open_drawer_01.mcap"]
    d0 = truth["demos"][0]
    assert [p["name"] for p in d0["phases"]] == [
        "approach",
        "push_forward",
        "push_down",
        "pull_open",
        "release",
    ]
    demo = load_demonstration(tmp_path / "open_drawer_00.mcap")
    assert demo.n == d0["n"]
    assert "drawer_handle$0" in demo.objects
    # phase boundaries are consistent in time and index
    for p in d0["phases"]:
        assert demo.t[p["i_start"]] == pytest.approx(p["t_start"], abs=0.03)
    # the pull phase moves along the true drawer axis, by the true range
    pull = d0["phases"][3]
    P = demo.positions[pull["i_start"] : pull["i_end"]]
    axis = np.asarray(d0["pull_open"]["axis_world"])
    travel = float((P[-1] - P[0]) @ axis)
    assert travel == pytest.approx(d0["pull_open"]["range"][1], abs=0.02)
    # contact produced real forces during push_down (environment pushes the hand up)
    pd = d0["phases"][2]
    assert demo.wrench[pd["i_start"] : pd["i_end"], 2].max() > 8.0
    assert d0["drawer_opening_m"] >= 0.25


def test_record_bad_task_and_count(tmp_path):
    res = _runner().invoke(app, ["record", "--task", "juggle", "--out", str(tmp_path)])
    assert res.exit_code == 2
    assert "unknown task 'juggle'" in res.stderr
    res = _runner().invoke(
        app, ["record", "--task", "pour", "--demos", "0", "--out", str(tmp_path)]
    )
    assert res.exit_code == 2
    assert "--demos" in res.stderr


@pytest.mark.slow
@pytest.mark.parametrize("skill", ["open_drawer", "pour"])
def test_shared_control_success_sweep(skill):
    # users are not oracles (docs/sim.md): the trained EMG person is about as good as the
    # spacemouse with a skill (within 2 of 10 trials), a novice is not better than trained
    # (§5.1), and every failed trial names its reason
    sm = run_trials(skill, "kitchen", "spacemouse", trials=10, seed=11, max_time=90.0)
    emg = run_trials(skill, "kitchen", "emg", trials=10, seed=11, max_time=90.0)
    novice = run_trials(skill, "kitchen", "emg_novice", trials=10, seed=11, max_time=90.0)
    assert sm.success_rate >= 0.5
    assert emg.success_rate >= sm.success_rate - 0.2
    assert novice.success_rate <= emg.success_rate or skill == "pour"
    for t in sm.trials + emg.trials + novice.trials:
        assert (t.outcome["failure"] is None) == t.success


def test_overlapping_fixed_objects_warn_on_the_cli(tmp_path):
    world = {
        "objects": [
            {"id": "table$0", "class": "table", "xyz": [0.9, 0.4, 0.0]},
            {"id": "table$1", "class": "table", "xyz": [1.0, 0.5, 0.0]},
            {"id": "red_mug$0", "class": "red_mug", "xyz": [0.6, 0.1, 0.75], "yaw": 1.5708},
        ]
    }
    p = tmp_path / "crowded.yaml"
    p.write_text(yaml.safe_dump(world))
    res = _runner().invoke(app, ["run", "release", "--world", str(p), "--json"])
    assert res.exit_code == 0, res.stderr
    assert "warning:" in res.stderr and "overlap" in res.stderr
    assert json.loads(res.stdout)["trials"][0]["success"]


@pytest.mark.parametrize(
    ("task", "phases"),
    [
        ("open_cabinet", ["approach", "grasp", "open", "release"]),
        ("pick_cup", ["approach", "grasp", "lift", "hold"]),
        ("pour", ["approach", "tilt", "pour", "untilt"]),
    ],
)
def test_record_other_tasks_truth(tmp_path, task, phases):
    from sctlearn.sim.demonstrator import record_demonstrations

    doc = record_demonstrations(task, 1, 5, tmp_path)
    d = doc["demos"][0]
    assert [p["name"] for p in d["phases"]] == phases
    assert d["spilled_ml"] == 0.0
    starts = [p["i_start"] for p in d["phases"]]
    assert starts == sorted(starts)
    if task == "open_cabinet":
        assert d["door_angle_rad"] == pytest.approx(d["open"]["angle_range"][1], abs=0.03)
    if task == "pick_cup":
        assert d["lifted_m"] == pytest.approx(d["lift"]["height"], abs=0.01)
    if task == "pour":
        assert d["poured_ml"] >= 0.9 * d["requested_ml"]


def test_controller_rate_does_not_change_the_outcome():
    """The default 30 Hz controller gives the same trial as the 1 kHz one (docs/sim.md)."""
    a = run_trials("release", "kitchen", "spacemouse", 1, seed=2, controller_hz=30.0).trials[0]
    b = run_trials("release", "kitchen", "spacemouse", 1, seed=2, controller_hz=1000.0).trials[0]
    assert a.success and b.success
    assert a.states_visited == b.states_visited
    assert a.time_s == pytest.approx(b.time_s, abs=0.1)
    assert a.max_force_n == pytest.approx(b.max_force_n, abs=1.0)


@pytest.mark.parametrize(
    ("skill", "user"), [("pour", "spacemouse"), ("open_cabinet", "spacemouse")]
)
def test_sct_target_stays_a_rigid_transform_over_a_long_trial(skill, user):
    # the runner no longer re-orthonormalises E_SCT: the runtime must keep it rigid itself
    from sctlearn.sim.engine import EdanSim
    from sctlearn.sim.runner import _prepare
    from sctlearn.sim.tasks import task_for
    from sctlearn.sim.trace import Recorder
    from sctlearn.sim.trials import shared_trial
    from sctlearn.sim.users import make_user

    sk, wm, sw, b, _ = _prepare(skill, "kitchen", None)
    sim = EdanSim(sw, seed=3)
    rec = Recorder()
    res = shared_trial(sk, wm, sim, b, task_for(sk), make_user(user, 3), 3, 60.0, rec)
    H = np.array(rec.sct)
    assert H.shape[0] > 200 and res.success
    R = H[:, :3, :3]
    err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max()
    assert err < 1e-9
    assert np.allclose(np.linalg.det(R), 1.0, atol=1e-9)
    assert np.allclose(H[:, 3], [0, 0, 0, 1])


def test_library_worlds_follow_the_library_dir(tmp_path, monkeypatch):
    from sctlearn.sim.world import library_worlds, resolve_world

    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "tiny.yaml").write_text("objects: []\n")
    monkeypatch.setenv("SCTLEARN_LIBRARY", str(tmp_path))
    assert library_worlds() == tmp_path / "worlds"
    assert resolve_world("tiny") == tmp_path / "worlds" / "tiny.yaml"
    with pytest.raises(WorldError, match=r"nowhere: no such world file.*tiny"):
        resolve_world("nowhere")


# ---------------------------------------------------------------- direct control per docs/sim.md
def _direct_drawer(inner, notice_force=float("inf"), seed=5):
    from sctlearn.sim.engine import EdanSim
    from sctlearn.sim.runner import _prepare
    from sctlearn.sim.tasks import task_for
    from sctlearn.sim.trials import direct_trial
    from sctlearn.sim.users import DirectUser

    sk, _, sw, b, _ = _prepare("open_drawer", "kitchen", None)
    sim = EdanSim(sw, seed=seed)
    if isinstance(inner, _Skewed):
        inner.world = sim.world
    user = DirectUser(seed, inner=inner, notice_force=notice_force)
    return direct_trial(sk, sim, b, task_for(sk), user, seed, 60.0, None)


class _Skewed:
    """An ideal interface that, while the hand holds something, turns every command by a fixed
    angle about the vertical (a steady direction error while pulling)."""

    def __init__(self, deg):
        from sctlearn.sim.users import UserModel

        self.world = None
        self.inner = UserModel(0, noise=0.0, direction_error_deg=0.0)
        a = np.radians(deg)
        self.R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])

    def command(self, intention, trigger):
        u, tr = self.inner.command(intention, trigger)
        if self.world is not None and self.world.attached is not None:
            u = self.R @ u
        return np.clip(u, -1, 1), tr


def test_direct_user_notices_strain_with_hysteresis():
    from sctlearn.sim.users import DirectUser

    u = DirectUser(0, notice_force=20.0)
    assert u.strain_correction(np.array([0.0, 15.0, 0.0])) is None
    d = u.strain_correction(np.array([0.0, 0.0, -25.0]))
    assert np.allclose(d, [0, 0, -1])
    assert np.allclose(u.strain_correction(np.array([12.0, 0.0, 0.0])), [1, 0, 0])  # > 10 N
    assert u.strain_correction(np.array([9.0, 0.0, 0.0])) is None  # below half: relaxed
    assert u.corrections == 1
    never = DirectUser(0, notice_force=float("inf"))
    assert never.strain_correction(np.array([1e4, 0.0, 0.0])) is None


def test_direct_drawer_carries_the_interface_direction_error():
    from sctlearn.sim.users import SpaceMouseUser, UserModel

    ideal = _direct_drawer(UserModel(5, noise=0.0, direction_error_deg=0.0))
    real = _direct_drawer(SpaceMouseUser(5))
    assert ideal.success and real.success
    # an ideal interface pulls along the drawer: only friction and the ±3 N estimate error
    assert ideal.max_force_n < 15.0
    # the ±10° direction error stretches the impedance spring across the drawer's joint
    assert real.max_force_n > ideal.max_force_n + 5.0


def test_direct_drawer_strain_correction_lowers_the_force():
    off = _direct_drawer(_Skewed(12.0))
    on = _direct_drawer(_Skewed(12.0), notice_force=15.0)
    assert on.outcome["strain_corrections"] >= 1 and off.outcome["strain_corrections"] == 0
    assert on.max_force_n < off.max_force_n
    # a steady 12° error stops the arm before the drawer is open unless the user reacts
    assert on.success and not off.success and off.outcome["safety_mode"]


def test_safety_stop_holding_the_handle_fails_the_trial():
    # a steady 30° error builds > 40 N across the drawer within the 0.3 m pull
    res = _direct_drawer(_Skewed(30.0))
    assert res.safety_stops == 1
    assert res.outcome["safety_mode"] is True
    assert not res.success
    assert res.states_visited[-1] == "pull"
    assert res.outcome["drawer_opening_m"] < 0.30
