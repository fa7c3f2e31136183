"""Runtime commands under fuzzing: odd commands, wrenches and dt give a typed error or a
finite, velocity-limited motion; a zero command never moves the hand."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from mutate import REPO, cases

from sctlearn import se3
from sctlearn.errors import DataError, SctlearnError
from sctlearn.sct import ObjectDatabase, SkillInstance, WorldModel, load_skill
from sctlearn.sct.status import RobotStatus

BINDINGS = {
    "open_drawer": {"target": "drawer_handle$0"},
    "pour": {"grasped": "thermos$0", "target": "red_mug$0"},
    "pick": {"target": "red_mug$0"},
    "open_cabinet": {"target": "cabinet_door$0"},
}
ODD = [np.nan, np.inf, -np.inf, 1e308, -1e308, 1e30, "x", 1j, None, [1, 2]]


@pytest.fixture(scope="module")
def world() -> WorldModel:
    return WorldModel.from_yaml(REPO / "library" / "worlds" / "kitchen.yaml", ObjectDatabase.load())


def _start(world: WorldModel, name: str) -> SkillInstance:
    H0 = se3.make_pose(
        se3.matrices_from_euler_xyz(np.array([np.pi, 0, np.pi / 2])), np.array([0.5, -0.2, 0.8])
    )
    inst = SkillInstance(load_skill(name, world.odb), world, BINDINGS[name], H0)
    inst.H = inst.project()  # start on the constraints, as the simulator does
    return inst


@pytest.mark.parametrize("name", sorted(BINDINGS))
def test_fuzz_runtime_commands(world, name):
    rng = np.random.default_rng([21, len(name)])
    escaped: list[str] = []
    n = max(2, cases(60) // 10)
    for _ in range(n):
        inst = _start(world, name)
        for _ in range(20):
            u = list(rng.uniform(-1, 1, 3))
            dt, w = 1 / 30, None
            r = rng.random()
            if r < 0.2:
                u[int(rng.integers(3))] = ODD[int(rng.integers(len(ODD)))]
            elif r < 0.3:
                dt = [0, -1, 1e30, 1e-30, np.nan, np.inf, 10.0, "0.1", True][int(rng.integers(9))]
            elif r < 0.4:
                w = rng.normal(0, 30, 6)
                w[int(rng.integers(6))] = [np.nan, np.inf, 1e308][int(rng.integers(3))]
            H_before = inst.H.copy()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    res = inst.step(u, status=RobotStatus(wrench=w), dt=dt)
            except SctlearnError:
                continue
            except Exception as exc:  # noqa: BLE001 - what escapes is the finding
                escaped.append(f"{type(exc).__name__}: {exc}"[:200])
                continue
            assert np.all(np.isfinite(inst.H)), "non-finite E_SCT"
            assert res.state in inst.skill.states or res.state == "exit"
            k_trans = inst._cs.k_trans if not inst.done else None
            step = np.linalg.norm(inst.H[:3, 3] - H_before[:3, 3])
            # translational velocity limit (eq. 3.7) with slack for a transition's first step
            limit = (k_trans or 0.2) * float(dt) * 1.5 + 1e-9
            assert step <= max(limit, 0.2 * float(dt) * 1.5), (name, step, dt)
    assert not escaped, escaped[:5]


@pytest.mark.parametrize("bad", [np.nan, np.inf, "x", 1j, None])
def test_fuzz_regression_odd_command_is_a_data_error(world, bad):
    inst = _start(world, "open_drawer")
    with pytest.raises(DataError, match="command u"):
        inst.step([0.1, bad, 0.0])
    with pytest.raises(DataError, match="command u"):
        inst.preview([0.1, bad, 0.0])


@pytest.mark.parametrize("dt", [0, -0.1, 1e30, float("nan"), 1.5, "0.1", True])
def test_fuzz_regression_bad_dt_is_a_data_error(world, dt):
    inst = _start(world, "open_drawer")
    with pytest.raises(DataError, match="dt must be"):
        inst.step([0.1, 0.0, 0.0], dt=dt)


def test_force_walls_never_move_the_hand_without_a_command(world):
    """pull_open has max_force walls: a wrench beyond them with a zero command moves nothing;
    a command into the wall is blocked; a command away from it moves."""
    sk = load_skill("open_drawer")
    grasp = world.pose("drawer_handle$0") @ world.odb.get("kitchen_drawer").frames["grasp_frame"]
    inst = SkillInstance(sk, world, BINDINGS["open_drawer"], grasp)
    inst.state = "pull_open"
    inst._cs = inst._compile("pull_open")
    inst.ctx.ee_start_of_state = inst.H.copy()
    assert sk.states["pull_open"].parameters  # the walls are there
    inst.step([-1, 0, 0])  # pull a little
    beyond = RobotStatus(wrench=np.array([45.0, 0, 0, 0, 0, 0]))  # −45 N applied along x
    for _ in range(5):
        H = inst.H.copy()
        inst.step([0, 0, 0], status=beyond)
        np.testing.assert_allclose(inst.H, H, atol=1e-12)
    H = inst.H.copy()
    inst.step([-1, 0, 0], status=beyond)
    assert inst.H[0, 3] >= H[0, 3] - 1e-12  # into the wall: blocked
    inst.step([1, 0, 0], status=beyond)
    assert inst.H[0, 3] > H[0, 3]  # away from it: free
