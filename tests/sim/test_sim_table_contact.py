"""The free hand against a table's top slab (kinematic world): palm and fingers, entry face."""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.sct import ObjectDatabase, WorldModel
from sctlearn.sim.world import HAND_POINTS, TABLE_SLAB_M, SimWorld

#: Side grasp orientation of the mug (approach along world +x, hand y down, fingers sideways).
R_SIDE = se3.matrices_from_euler_xyz([-np.pi / 2, 0.0, -np.pi / 2])
TOP = 0.75
EDGE_X = 0.5  # near edge of the table: base x 0.9, top 0.8 m deep


@pytest.fixture()
def world():
    wm = WorldModel.from_dict(
        {"objects": [{"id": "table$0", "class": "table", "xyz": [0.9, 0.4, 0.0]}]},
        ObjectDatabase.load(),
    )
    return SimWorld.from_world_model(wm)


def _drive(w, path):
    """Constrain the hand along ``path`` (K, 3) positions; returns the feasible poses."""
    out = []
    for p in path:
        out.append(w.constrain(se3.make_pose(R_SIDE, p), 0.01))
    return np.array(out)


def _points(M):
    return HAND_POINTS @ M[:3, :3].T + M[:3, 3]


def test_hand_geometry_matches_the_side_grasp():
    # the palm's lower face is 2 cm below the EE point with the side-grasp orientation
    pts = HAND_POINTS @ R_SIDE.T
    assert pts[:, 2].min() == pytest.approx(-0.02, abs=1e-9)
    assert pts[:, 0].min() == pytest.approx(-0.085, abs=1e-9)  # palm behind the EE point


def test_hand_above_and_beside_the_table_is_free(world):
    path = np.linspace([0.2, 0.2, TOP + 0.03], [0.45, 0.2, TOP - 0.01], 40)
    M = _drive(world, path)
    np.testing.assert_allclose(M[:, :3, 3], path, atol=1e-12)
    assert world.hand_contacts == {}


def test_hand_lowered_onto_the_top_rests_on_it(world):
    path = np.linspace([0.8, 0.2, TOP + 0.05], [0.8, 0.2, TOP + 0.005], 30)
    M = _drive(world, path)[-1]
    assert _points(M)[:, 2].min() == pytest.approx(TOP, abs=1e-9)  # the palm on the top
    assert M[2, 3] == pytest.approx(TOP + 0.02, abs=1e-9)
    # the EE point 1.5 cm below where the palm rests: K x 1.5 cm
    assert world.hand_contacts["table$0"] == pytest.approx(1000.0 * 0.015, rel=1e-6)


def test_fingers_driven_into_the_edge_from_the_side_stay_beside_it(world):
    # low approach, the fingers at slab height: the hand is stopped at the edge, not lifted
    z = TOP - TABLE_SLAB_M / 2
    path = np.linspace([0.3, 0.2, z], [0.53, 0.2, z], 60)
    M = _drive(world, path)[-1]
    assert _points(M)[:, 0].max() == pytest.approx(EDGE_X, abs=1e-9)
    assert M[2, 3] == pytest.approx(z, abs=1e-12)
    # fingertips reach 8 mm beyond the EE point along the approach: 3.8 cm pushed back
    assert world.hand_contacts["table$0"] == pytest.approx(1000.0 * 0.038, rel=1e-6)


def test_hand_rising_under_the_table_is_held_below_the_slab(world):
    path = np.linspace([0.8, 0.2, TOP - 0.2], [0.8, 0.2, TOP - 0.01], 60)
    M = _drive(world, path)[-1]
    assert _points(M)[:, 2].max() == pytest.approx(TOP - TABLE_SLAB_M, abs=1e-9)
    assert world.hand_contacts["table$0"] > 15.0


def test_reset_forgets_the_contacts_and_the_entry_face(world):
    _drive(world, np.linspace([0.8, 0.2, TOP - 0.2], [0.8, 0.2, TOP - 0.01], 30))
    world.reset()
    assert world.hand_contacts == {}
    # no history: a hand placed inside the slab leaves it through the top
    M = world.constrain(se3.make_pose(R_SIDE, [0.8, 0.2, TOP - 0.01]), 0.01)
    assert _points(M)[:, 2].min() == pytest.approx(TOP, abs=1e-9)
