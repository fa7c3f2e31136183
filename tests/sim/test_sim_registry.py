"""The simulator: one world model, a task registry, configuration."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn import se3
from sctlearn.cli import app
from sctlearn.errors import ObjectDatabaseError, SkillError, WorldError
from sctlearn.sct import ObjectDatabase, WorldModel, load_skill, resolve_skill_path
from sctlearn.sim import (
    SAFETY,
    TASKS,
    SimWorld,
    impedance_wrench,
    task_for,
)
from sctlearn.sim.tasks import OpenDrawer, Pour, ReachExit

REPO = Path(__file__).resolve().parents[2]


def _runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:
        return CliRunner()


def _skill_copy(tmp_path: Path, base: str, **top) -> Path:
    d = yaml.safe_load(resolve_skill_path(base).read_text())
    d.update(top)
    p = tmp_path / f"{top.get('name', base)}.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


# ---------------------------------------------------------------- task registry (item 6)
def test_task_key_selects_the_task_whatever_the_name(tmp_path):
    odb = ObjectDatabase.load()
    sk = load_skill(_skill_copy(tmp_path, "open_drawer", name="learned_1", task="open_drawer"), odb)
    assert sk.task == "open_drawer"
    assert isinstance(task_for(sk), OpenDrawer)
    # without the key the name decides; an unknown name only has to reach exit
    assert isinstance(task_for(load_skill("pour", odb)), Pour)
    plain = load_skill(_skill_copy(tmp_path, "open_drawer", name="my_drawer_thing"), odb)
    assert isinstance(task_for(plain), ReachExit)


def test_unknown_task_key_is_a_skill_error(tmp_path):
    odb = ObjectDatabase.load()
    sk = load_skill(_skill_copy(tmp_path, "open_drawer", name="x", task="juggle"), odb)
    with pytest.raises(SkillError, match=r"skill 'x': unknown task 'juggle' \(known: open_drawer"):
        task_for(sk)
    with pytest.raises(SkillError, match="task: expected a task name"):
        load_skill(_skill_copy(tmp_path, "open_drawer", name="y", task=3), odb)


def test_learned_skill_with_task_key_runs_as_that_task(tmp_path):
    from sctlearn.sim import run_trials

    p = _skill_copy(tmp_path, "open_drawer", name="learned_drawer", task="open_drawer")
    t = run_trials(p, "kitchen", "spacemouse", trials=1, seed=0).trials[0]
    assert "drawer_opening_m" in t.outcome  # judged by the drawer's success test


def test_registry_thresholds_are_named_fields():
    assert TASKS["open_drawer"].success_opening_m == 0.25
    assert TASKS["pour"].request_ml == 150.0 and TASKS["pour"].success_fraction == 0.9
    assert TASKS["open_cabinet"].success_angle_deg == 60.0
    with pytest.raises(AttributeError):  # frozen
        TASKS["pick"].success_lift_m = 0.0  # type: ignore[misc]


def test_runner_has_no_private_reexports():
    import sctlearn.sim.runner as runner

    private = [n for n in vars(runner) if n.startswith("_") and not n.startswith("__")]
    assert set(private) <= {"_auto_bind", "_prepare"}, private


# ---------------------------------------------------------------- one world model (item 5)
def test_simulated_world_takes_object_attributes_from_the_database():
    odb = ObjectDatabase.load()
    w = SimWorld.from_yaml("kitchen", odb)
    for oid in ("bottle$0", "thermos$0", "red_mug$0"):
        o = w.get(oid)
        attrs = odb.get(o.cls).attributes
        for key in ("mass", "height", "capacity_ml", "opening_radius"):
            assert o.params[key] == attrs[key], (oid, key)
    assert w.get("bottle$0").params["mass"] == pytest.approx(0.1)
    d = w.get("drawer_handle$0")
    assert d.kind == "prismatic" and d.params["friction"] == 8.0 and d.params["travel"] == 0.35
    # the simulator's poses are the world model's
    wm = WorldModel.from_yaml(REPO / "library" / "worlds" / "kitchen.yaml", odb)
    for oid, o in w.objects.items():
        assert np.allclose(o.base, wm.pose(oid), atol=1e-12)
    assert "mouth$0" not in w.objects  # a frame of the user, not a body


def test_class_without_physics_fails_loudly(tmp_path):
    lib = tmp_path / "library"
    shutil.copytree(REPO / "library" / "objects", lib / "objects")
    f = lib / "objects" / "furniture.yaml"
    data = yaml.safe_load(f.read_text())
    del data["table"]["attributes"]["physics"]
    f.write_text(yaml.safe_dump(data))
    odb = ObjectDatabase.load(lib / "objects")
    with pytest.raises(WorldError, match=r"table\$0 \(class table\): .*no simulator physics"):
        SimWorld.from_yaml("kitchen", odb)


def test_demonstrator_has_no_silent_fallback(tmp_path, monkeypatch):
    from sctlearn.sim import record_demonstrations

    lib = tmp_path / "library"
    shutil.copytree(REPO / "library" / "worlds", lib / "worlds")
    (lib / "objects").mkdir()
    (lib / "objects" / "bad.yaml").write_text("table: {inherits: nowhere}\n")
    monkeypatch.setenv("SCTLEARN_LIBRARY", str(lib))
    with pytest.raises(ObjectDatabaseError, match="unknown class 'nowhere'"):
        record_demonstrations("open_drawer", 1, 0, tmp_path / "out")


# ---------------------------------------------------------------- configuration (item 7)
def test_impedance_wrench_is_the_spring_of_eq_3_1():
    K = np.array([1000.0] * 3 + [100.0] * 3)
    M = se3.make_pose(np.eye(3), [0.5, 0.0, 0.8])
    D = M.copy()
    D[2, 3] -= 0.01  # desired 1 cm below: pressing down on a table
    w = impedance_wrench(D, M, K)
    assert np.allclose(w, [0, 0, 10.0, 0, 0, 0])  # the table pushes up with 10 N
    assert np.allclose(impedance_wrench(M, M, K, carried_weight=4.9), [0, 0, -4.9, 0, 0, 0])
    assert SAFETY.threshold("high") == 60.0 and SAFETY.threshold(None) == 40.0


def test_cli_names_its_options_the_library_names_parameters():
    from sctlearn.errors import ArgumentError
    from sctlearn.sim import run_trials

    with pytest.raises(ArgumentError, match=r"^user: unknown user model 'joystick'"):
        run_trials("open_drawer", user="joystick")
    one_error(
        _runner().invoke(app, ["run", "open_drawer", "--user", "joystick"]),
        "--user: unknown user model 'joystick'",
    )
    one_error(
        _runner().invoke(app, ["run", "open_drawer", "--bind", "handle=drawer_handle$0"]),
        "--bind handle=drawer_handle$0: skill 'open_drawer' has no entity 'handle'",
    )


def test_state_stiffness_parameter_sets_the_impedance():
    from sctlearn.sim import EdanSim

    sim = EdanSim(SimWorld.from_yaml("kitchen"))
    sim.set_impedance({"stiffness": [500.0, 50.0]})
    assert np.allclose(sim.world.stiffness, [500.0] * 3 + [50.0] * 3)
    sim.set_impedance({"stiffness": 2000})
    assert np.allclose(sim.stiffness, [2000.0] * 3 + [200.0] * 3)
    sim.reset(0)  # back to the reference (config.IMPEDANCE)
    assert np.allclose(sim.stiffness, [1000.0] * 3 + [100.0] * 3)
