"""Batched look-ahead: ``preview_batch`` and ``project_batch`` equal their
one-pose versions, for every state of every library skill, and change nothing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sctlearn import se3
from sctlearn.errors import DataError, SkillError
from sctlearn.sct import SkillInstance, WorldModel, library_dir, load_skill
from tests.sct.test_sct_runtime import BINDINGS

TOL = 1e-12  # the same maths in another order: floating-point round-off only

LIBRARY_STATES = [(name, state) for name in sorted(BINDINGS) for state in load_skill(name).states]


@pytest.fixture(scope="module")
def kitchen() -> WorldModel:
    path = library_dir() / "worlds" / "kitchen.yaml"
    if not path.is_file():
        pytest.skip("library/worlds/kitchen.yaml is not present")
    return WorldModel.from_yaml(path)


def _instance(world: WorldModel, name: str) -> SkillInstance:
    b = BINDINGS[name]
    ent = next(iter(b.values()))
    ee = world.pose(ent) @ world.get(ent).cls.frames["pre_grasp_frame"]
    return SkillInstance(load_skill(name), world, b, ee)


def _poses(seed: int, H0: np.ndarray, K: int, spread: float) -> np.ndarray:
    r = np.random.default_rng(seed)
    D = se3.make_pose(se3.so3_exp(r.normal(0, 0.4, (K, 3))), r.normal(0, spread, (K, 3)))
    return H0 @ D


unit = st.floats(-1.0, 1.0, allow_nan=False)
commands = st.lists(st.tuples(unit, unit, unit), min_size=1, max_size=12).map(np.array)


@pytest.mark.parametrize(("name", "state"), LIBRARY_STATES)
@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(u=commands, seed=st.integers(0, 2**31 - 1), one_start=st.booleans())
def test_preview_batch_equals_looped_preview(kitchen, name, state, u, seed, one_start) -> None:
    inst = _instance(kitchen, name)
    K = len(u)
    H = _poses(seed, inst.H, 1 if one_start else K, 0.08)
    H_arg = H[0] if one_start else H
    before = (inst.H.copy(), inst.state, inst.t)
    got = inst.preview_batch(u, H_arg, state=state)
    assert got.shape == (K, 4, 4)
    for k in range(K):
        want = inst.preview(u[k], H[0] if one_start else H[k], state=state)
        np.testing.assert_allclose(got[k], want, atol=TOL, rtol=0)
    assert np.array_equal(inst.H, before[0]) and (inst.state, inst.t) == before[1:]


@pytest.mark.parametrize(("name", "state"), LIBRARY_STATES)
@settings(
    max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 10))
def test_project_batch_equals_looped_project(kitchen, name, state, seed, n) -> None:
    inst = _instance(kitchen, name)
    H = _poses(seed, inst.H, n, 0.15)
    got = inst.project_batch(H, state=state)
    for k in range(n):
        np.testing.assert_allclose(got[k], inst.project(H[k], state=state), atol=TOL, rtol=0)
    assert inst.state == load_skill(name).start


def test_batch_covers_deadzone_scaling_and_dof_ranges(kitchen) -> None:
    """Input mapping options (rotations in user axes, deadzone, distance scaling, local frame,
    feature frames) and DoF ranges, batched against looped, including zero commands."""
    d = {
        "schema_version": 1,
        "name": "probe",
        "entities": {"target": {"class": "_drawer_handle"}},
        "parameters": {"k_trans": 0.1, "k_rot": 0.5, "velocity_limit_mode": "synchronized"},
        "states": {
            "s": {
                "input_mapping": [
                    {
                        "mapping": ["tx", "ty", 0, 0, 0, "tz"],
                        "deadzone": 0.3,
                        "distance_scaling": {
                            "reference": "target.pre_grasp_frame",
                            "distance": [0.02, 0.2],
                            "scale": [0.2, 1.0],
                        },
                    },
                    {"mapping": [0, 0, "tz", "tx", 0, 0], "reference": "local"},
                    {
                        "mapping": [0, 0, 0, 0, "ty", 0],
                        "frame": {"origin_frame": "EE", "xyz": [0, 0, 0.1]},
                    },
                ],
                "active_constraints": [
                    {"mapping": [[0.2, 0.6], "x", [0.5, 0.9], "x", [-0.3, 0.3], "x"]}
                ],
                "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
            }
        },
    }
    ent = "drawer_handle$0"
    H0 = kitchen.pose(ent) @ kitchen.get(ent).cls.frames["pre_grasp_frame"]
    inst = SkillInstance(load_skill(d, kitchen.odb), kitchen, {"target": ent}, H0)
    r = np.random.default_rng(7)
    u = r.uniform(-1, 1, (64, 3))
    u[:8] = 0.0  # no displacement
    u[8:16] *= 0.25  # inside the first mapping's deadzone
    H = _poses(3, H0, 64, 0.1)
    got = inst.preview_batch(u, H)
    want = np.stack([inst.preview(u[k], H[k]) for k in range(64)])
    np.testing.assert_allclose(got, want, atol=TOL, rtol=0)
    # a zero command moves nothing but the pull-in of the constraint (the same as no mapping)
    np.testing.assert_allclose(
        got[:8], np.stack([inst.preview(np.zeros(3), H[k]) for k in range(8)]), atol=TOL
    )


def one_error(fn, cls, fragment: str) -> None:
    """``fn()`` raises ``cls`` with a one-line message containing ``fragment``."""
    with pytest.raises(cls) as exc:
        fn()
    msg = str(exc.value)
    assert "\n" not in msg and fragment in msg, msg


def test_bad_input_is_one_typed_error(kitchen) -> None:
    inst = _instance(kitchen, "open_drawer")
    one_error(lambda: inst.preview_batch([1.0, 0.0, 0.0]), DataError, "shape (K, 3)")
    one_error(lambda: inst.preview_batch([[np.nan, 0.0, 0.0]]), DataError, "finite")
    one_error(
        lambda: inst.preview_batch(np.zeros((3, 3)), np.stack([np.eye(4)] * 2)),
        DataError,
        "(3, 4, 4)",
    )
    one_error(lambda: inst.preview_batch(np.zeros((2, 3)), dt=0.0), DataError, "dt")
    one_error(lambda: inst.project_batch(np.eye(4)), DataError, "(N, 4, 4)")
    one_error(lambda: inst.project_batch(np.eye(4)[None], state="nope"), SkillError, "nope")
    assert inst.preview_batch(np.zeros((0, 3))).shape == (0, 4, 4)
