"""Fixtures of the SCT engine tests: the bundled object database and a kitchen world."""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn.sct import ObjectDatabase, WorldModel

KITCHEN = {
    "wheelchair": {"pose": {"xyz": [0, 0, 0], "yaw": 0}},
    "user": {"mouth": {"xyz": [0.05, 0.0, 1.15]}},
    "objects": [
        {"id": "table$0", "class": "table", "xyz": [0.75, 0.1, 0.0], "yaw": 0},
        {
            "id": "drawer_handle$0",
            "class": "kitchen_drawer",
            "xyz": [0.7, -0.3, 0.55],
            "yaw": 3.14159265,
        },
        {"id": "cabinet$0", "class": "cabinet_door", "xyz": [0.7, 0.3, 0.9], "yaw": 3.14159265},
        {"id": "room_door$0", "class": "room_door", "xyz": [1.5, -0.5, 1.0], "yaw": 3.14159265},
        {"id": "red_mug$0", "class": "red_mug", "xyz": [0.65, 0.15, 0.75]},
        {"id": "thermos$0", "class": "thermos", "xyz": [0.7, 0.35, 0.75], "fill_ml": 400},
    ],
}


@pytest.fixture(scope="session")
def odb() -> ObjectDatabase:
    return ObjectDatabase.load()


@pytest.fixture
def world(odb: ObjectDatabase) -> WorldModel:
    return WorldModel.from_dict(KITCHEN, odb)


def pose(p, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    from sctlearn import se3

    return se3.make_pose(se3.matrices_from_euler_xyz(np.asarray(rpy, float)), np.asarray(p, float))


#: The bundled library skills bound to instances of :data:`KITCHEN`.
LIBRARY_BINDINGS = {
    "approach": {"target": "red_mug$0"},
    "pick": {"target": "red_mug$0"},
    "release": {"grasped": "red_mug$0"},
    "open_drawer": {"target": "drawer_handle$0"},
    "open_cabinet": {"target": "cabinet$0"},
    "open_door": {"target": "room_door$0"},
    "pour": {"grasped": "thermos$0", "target": "red_mug$0"},
    "drink": {"grasped": "red_mug$0", "mouth": "mouth$0"},
}
LIBRARY_SKILLS = list(LIBRARY_BINDINGS)


def distance_transition(to: str, range_: list) -> dict:
    """A transition on the distance of EE to ``target.pre_grasp_frame`` outside ``range_``."""
    aux = {
        "frame": "EE",
        "reference": "target.pre_grasp_frame",
        "function": "EuclideanDistance",
        "mapping": [1, 1, 1, 0, 0, 0],
        "range": range_,
    }
    return {"to": to, "predicates": [{"aux_fct": aux}]}


def on_trigger(to: str, **state: object) -> dict:
    """A skill-file state (``state`` keys) whose one transition goes to ``to`` on the trigger."""
    return {**state, "transitions": [{"to": to, "predicates": [{"trigger": True}]}]}
