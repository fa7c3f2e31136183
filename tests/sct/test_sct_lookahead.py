"""Look-ahead questions are pure: the answer depends only on the arguments.

Regression test: frames used to be resolved through a mutable
``FrameContext.ee`` that ``project``, ``frame_pose`` and the predicates overwrote, so a
``preview`` gave a different E_SCT after an unrelated ``frame_pose`` call.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sctlearn import se3
from sctlearn.sct import ObjectDatabase, SkillInstance, WorldModel, load_skill
from tests.sct.conftest import KITCHEN

DT = 1 / 30
TOL = 1e-12  # the same floating-point operations in the same order, up to round-off


@pytest.fixture(scope="module")
def kworld() -> WorldModel:
    return WorldModel.from_dict(KITCHEN, ObjectDatabase.load())


def _grasped_skill() -> dict:
    """A one-state skill: translation input, DoF fix in the grasped object's frame."""
    return {
        "schema_version": 1,
        "name": "probe",
        "entities": {"grasped": {"class": "_container"}},
        "parameters": {"k_trans": 0.1, "k_rot": 0.5},
        "states": {
            "s": {
                "input_mapping": [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}],
                "active_constraints": [{"mapping": ["x", "x", 0, 0, 0, 0], "reference": "grasped"}],
                "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
            }
        },
    }


def _grasped_instance(world: WorldModel) -> tuple[SkillInstance, np.ndarray]:
    ee = world.pose("thermos$0") @ world.get("thermos$0").cls.frames["grasp_frame"]
    inst = SkillInstance(
        load_skill(_grasped_skill(), world.odb), world, {"grasped": "thermos$0"}, ee
    )
    return inst, ee


def _expected_preview(
    u: np.ndarray, H: np.ndarray, obj2ee: np.ndarray, k_t: float = 0.1, k_r: float = 0.5
) -> np.ndarray:
    """E_SCT by construction (§4.5), with the batched reference functions of ``se3``.

    map: E + k_t·dt·u in world axes; limit; the DoF fix resolves ``grasped`` with EE = the pose
    it projects (grasped moves with the hand), fixes z and the three angles of E in that frame
    to 0 (``x`` is a free DoF); limit again.
    """
    Hm = H.copy()
    Hm[:3, 3] += k_t * DT * u
    Hm = se3.limit_velocity(Hm, H, k_t, k_r, DT)
    ref = Hm @ obj2ee
    E_ref = se3.inv(ref) @ Hm
    E_ref[2, 3] = 0.0
    E_ref[:3, :3] = np.eye(3)
    return se3.limit_velocity(ref @ E_ref, H, k_t, k_r, DT)


def test_preview_does_not_depend_on_an_earlier_frame_pose(kworld) -> None:
    """The scenario: preview, frame_pose at another pose, preview again."""
    inst, ee = _grasped_instance(kworld)
    H = ee.copy()
    H[:3, 3] += [0.06, 0.0, 0.0]  # 6 cm from the start
    H2 = ee.copy()
    H2[:3, 3] += [-0.1, 0.2, 0.05]
    u = np.array([0.7, -0.3, 0.5])
    expected = _expected_preview(u, H, se3.inv(ee) @ kworld.pose("thermos$0"))
    first = inst.preview(u, H)
    np.testing.assert_allclose(first, expected, atol=TOL)
    inst.frame_pose("EE", H2)
    np.testing.assert_allclose(inst.preview(u, H), first, atol=TOL)
    inst.frame_pose("EE", H)
    np.testing.assert_allclose(inst.preview(u, H), first, atol=TOL)


def _pose(vals: tuple[float, ...]) -> np.ndarray:
    return se3.make_pose(se3.so3_exp(np.asarray(vals[3:])), np.asarray(vals[:3]))


small = st.floats(-0.15, 0.15, allow_nan=False)
angle = st.floats(-0.6, 0.6, allow_nan=False)
offset = st.tuples(small, small, small, angle, angle, angle)
unit = st.floats(-1.0, 1.0, allow_nan=False)
command = st.tuples(unit, unit, unit).map(np.array)
#: A look-ahead call made before the question; its answer is discarded.
calls = st.lists(st.tuples(st.sampled_from(range(7)), offset, command), max_size=4)


def _ask(inst: SkillInstance, which: int, H: np.ndarray, u: np.ndarray):
    """Every look-ahead method of SkillInstance, by index."""
    if which == 0:
        return inst.preview(u, H)
    if which == 1:
        return inst.project(H)
    if which == 2:
        return inst.frame_pose("grasped.tip_frame", H)
    if which == 3:
        return np.array(inst.constraint_distances(H))
    if which == 5:
        return inst.preview_batch(np.stack([u, -u, 0.5 * u]), H)
    if which == 6:
        return inst.project_batch(np.stack([H, inst.H]))
    valued = [p for t in inst.transitions for p in t.predicates if p.kind in ("distance", "wrench")]
    if not valued:  # a state with trigger transitions only: the grasped object's origin
        return inst.frame_pose("grasped", H)
    return np.array([inst.predicate_value(p, H) for p in valued])


def _pour_instance(world: WorldModel, state: str) -> SkillInstance:
    """The pour skill put in one of its states (a grasped entity, tip feature frames, the pour
    mapping, tilt_towards, an explicit model and distance predicates on the grasped tip)."""
    th = world.pose("thermos$0") @ world.get("thermos$0").cls.frames["grasp_frame"]
    inst = SkillInstance(
        load_skill("pour"), world, {"grasped": "thermos$0", "target": "red_mug$0"}, th
    )
    inst.state = state
    inst._cs = inst._compile(state)
    return inst


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    before=calls,
    which=st.sampled_from(range(7)),
    at=offset,
    u=command,
    skill=st.sampled_from(["grasped", "translational", "tilt_towards_target", "pour", "upright"]),
)
def test_every_look_ahead_answer_is_independent_of_earlier_questions(
    kworld, before, which, at, u, skill
) -> None:
    def fresh() -> SkillInstance:
        if skill == "grasped":
            return _grasped_instance(kworld)[0]
        return _pour_instance(kworld, skill)

    probe = fresh()
    H = probe.H @ _pose(at)
    reference = _ask(probe, which, H, u)
    inst = fresh()
    for w, off, v in before:
        _ask(inst, w, inst.H @ _pose(off), v)
    np.testing.assert_allclose(_ask(inst, which, H, u), reference, atol=TOL)
    assert np.array_equal(inst.H, probe.H) and inst.state == probe.state
