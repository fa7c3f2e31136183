"""Synthetic segments with known truth for the transfer metrics (thesis §6.3.5)."""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.sct import load_skill
from sctlearn.transfer import SegmentFrame, bind_skill

#: the bundled kitchen's drawer handle: demos recorded with --object drawer_handle$0
OBJECT = "drawer_handle$0"
#: EE orientation along the line (the handle's grasp_frame orientation, object frame)
R_GRASP = se3.matrices_from_euler_xyz([-1.5708, 0.0, 1.5708])
POINT = np.array([0.13, 0.0, 0.02])
DIRECTION = np.array([-1.0, 0.0, 0.0])


def line_skill_dict(mapping=("tx", "ty", "tz", 0, 0, 0)) -> dict:
    """A two-state skill: ``slide`` (Line along -x of the handle, orientation fixed to the
    grasp frame) and ``free`` (no active constraints)."""
    return {
        "schema_version": 1,
        "name": "synthetic",
        "entities": {"target": {"class": "_drawer_handle"}},
        "parameters": {"k_trans": 0.1, "k_rot": 0.5},
        "start": "slide",
        "states": {
            "slide": {
                "input_mapping": [{"mapping": list(mapping)}],
                "active_constraints": [
                    {"mapping": ["x", "x", "x", 0, 0, 0], "reference": "target.grasp_frame"},
                    {
                        "explicit_model": {
                            "name": "Line",
                            "frame": "EE",
                            "reference": "target",
                            "kwargs": {"point": POINT.tolist(), "direction": DIRECTION.tolist()},
                        }
                    },
                ],
                "transitions": [{"to": "free", "predicates": [{"trigger": True}]}],
            },
            "free": {
                "input_mapping": [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}],
                "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
            },
        },
    }


def line_segment(rng, n=120, noise=0.001, offset=(0.0, 0.0, 0.0), speed=0.06, rate=50.0):
    """Poses moving along the Line at ``speed`` m/s with Gaussian ``noise`` (m) on the
    position, plus a constant ``offset`` (m), grasp-frame orientation (object frame)."""
    s = np.arange(n) * speed / rate
    p = POINT + s[:, None] * DIRECTION + np.asarray(offset) + noise * rng.standard_normal((n, 3))
    H = np.tile(np.eye(4), (n, 1, 1))
    H[:, :3, :3] = R_GRASP
    H[:, :3, 3] = p
    return H, np.arange(n) / rate


@pytest.fixture(scope="module")
def line_skill():
    return load_skill(line_skill_dict())


@pytest.fixture(scope="module")
def line_binding(line_skill):
    return bind_skill(line_skill, SegmentFrame(OBJECT))
