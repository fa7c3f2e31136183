"""The demonstrator's start poses and pick_cup's low approach (``sctlearn.sim.demonstrator``).

* drawer / cabinet starts are the hand poses of joint configurations near home (reachable by
  construction),
  seeded, off the pre-grasp → home line by the documented angles, and six consecutive drawer
  seeds start in the six sectors around it (so the approaches fill a cone);
* pick_cup comes in below the table top outside the edge and is above it over the table
  (thesis §7.4.2): nothing touches the table while recording, and the same approach moved
  with the cup 15 cm towards the table centre runs into the table.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.errors import WorldError
from sctlearn.sim import demonstrator as dm
from sctlearn.sim.robot import HOME_Q, chair_pose, forward_kinematics
from sctlearn.sim.world import HAND_POINTS, SimWorld

DEMOS = Path(__file__).resolve().parents[2] / "demos"


@pytest.fixture(scope="module")
def world() -> SimWorld:
    return SimWorld.from_yaml("kitchen")


def _frame(task: str, world: SimWorld):
    """Pre-grasp position and the start axis with its polar basis (as in ``start_pose``)."""
    spread = dm.START_SPREAD[task]
    pre = dm._pre_grasp(world, dm.TASK_TARGET[task])[:3, 3]
    d = (chair_pose(*world.chair_start) @ forward_kinematics(HOME_Q))[:3, 3] - pre
    az = math.atan2(d[1], d[0]) + math.radians(spread["axis"][0])
    el = math.asin(d[2] / np.linalg.norm(d)) + math.radians(spread["axis"][1])
    axis = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    e1 = np.cross(axis, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    return pre, axis, e1, np.cross(axis, e1)


@pytest.mark.parametrize("task", ["open_drawer", "open_cabinet"])
def test_start_poses_are_seeded_reachable_and_spread(world, task):
    spread = dm.START_SPREAD[task]
    pre, axis, e1, e2 = _frame(task, world)
    target = dm._pre_grasp(world, dm.TASK_TARGET[task])
    home = chair_pose(*world.chair_start) @ forward_kinematics(HOME_Q)
    sectors = set()
    for seed in range(6):
        H = dm.start_pose(task, world, seed, target)
        np.testing.assert_array_equal(H, dm.start_pose(task, world, seed, target))
        r = H[:3, 3] - pre
        alpha = math.degrees(math.atan2(math.hypot(r @ e1, r @ e2), r @ axis))
        assert spread["half_angle"][0] <= alpha <= spread["half_angle"][1]
        assert spread["distance"][0] <= r @ axis <= spread["distance"][1]
        assert math.degrees(float(se3.rotation_angle(H[:3, :3].T @ home[:3, :3]))) <= 30.0
        phi = math.atan2(r @ e2, r @ e1) % (2 * math.pi)
        sectors.add(int(phi / (2 * math.pi) * spread["sectors"]))
        # the other demonstrations' starts are different poses
        assert not np.allclose(H, dm.start_pose(task, world, seed + 1, target))
    assert sectors == set(range(spread["sectors"]))


def test_no_start_pose_is_one_typed_error(world, monkeypatch):
    spread = dict(dm.START_SPREAD["open_drawer"], half_angle=(89.0, 90.0))
    monkeypatch.setitem(dm.START_SPREAD, "open_drawer", spread)
    target = dm._pre_grasp(world, dm.TASK_TARGET["open_drawer"])
    with pytest.raises(WorldError, match="no start pose in sector 0"):
        dm.start_pose("open_drawer", world, 0, target, tries=50)


def test_pick_recording_touches_nothing_and_records_its_incline(world):
    res = dm.demonstrate("pick_cup", world, 3)
    assert world.hand_contacts == {}  # nothing touched while recording
    app = res.truth["approach"]
    assert 0.03 <= app["height_at_edge_m"] <= 0.04  # the hand point at the edge
    assert dm.PICK_INCLINE[0] <= app["incline"] <= dm.PICK_INCLINE[1]
    assert app["table_edge_m"] == pytest.approx(0.25, abs=0.01)  # grasp 25 cm in (kitchen)


def _hand_points(poses: np.ndarray) -> np.ndarray:
    """The free hand's corner points (world), ``(N, 25, 3)`` (``world.HAND_POINTS``)."""
    return np.einsum("nij,kj->nki", poses[:, :3, :3], HAND_POINTS) + poses[:, None, :3, 3]


def _replay_contacts(world: SimWorld, poses_obj: np.ndarray, shift: np.ndarray) -> dict:
    """Hand contacts of the approach (cup frame) replayed with the cup moved by ``shift``."""
    world.reset()
    mug = world.get("red_mug$0").base.copy()
    mug[:3, 3] += shift
    for H in mug @ poses_obj:
        world.constrain(H, 0.02)
    return dict(world.hand_contacts)


def test_bundled_pick_approach_hits_the_table_when_the_cup_moves_in(world):
    """Each bundled approach, object-centric, with the cup where it was: no table contact;
    with the cup 15 cm towards the table centre (as in §7.4.2): the hand runs into the table."""
    from sctlearn.io import load_demonstration

    truth = json.loads((DEMOS / "pick_cup" / "truth.json").read_text())
    table = world.get("table$0").base[:2, 3]
    mug = world.get("red_mug$0").base[:2, 3]
    towards = (table - mug) / np.linalg.norm(table - mug)
    shift = np.r_[0.15 * towards, 0.0]
    top = world.support_height(world.get("red_mug$0").base[:3, 3] + [0, 0, 0.01])
    half = np.asarray(world.get("table$0").params["size"][:2]) / 2
    for d in truth["demos"]:
        demo = load_demonstration(DEMOS / "pick_cup" / d["file"]).to_object_frame("red_mug$0")
        grasp = next(p for p in d["phases"] if p["name"] == "grasp")
        poses = demo.poses[d["phases"][0]["i_start"] : grasp["i_end"]]
        pts = _hand_points(world.get("red_mug$0").base @ poses)
        over = np.all(np.abs(pts[..., :2] - table) < half, axis=-1)
        assert pts[..., 2][over].min() > top + 0.015, d["file"]  # clear over the table
        assert pts[..., 2][~over].min() < top - 0.01, d["file"]  # below its top outside
        assert _replay_contacts(world, poses, np.zeros(3)) == {}, d["file"]
        hit = _replay_contacts(world, poses, shift)
        # the contact force is K times the push out of the slab: more than 5 mm
        assert hit.get("table$0", 0.0) > 0.005 * world.stiffness[0], (d["file"], hit)


def test_bundled_drawer_starts_surround_the_approach_line(world):
    """The bundled drawer demos (seeds 0-5) start in all six sectors around the line."""
    truth = json.loads((DEMOS / "open_drawer" / "truth.json").read_text())
    pre, axis, e1, e2 = _frame("open_drawer", world)
    phis = []
    for d in truth["demos"]:
        r = np.asarray(d["start_world"]) - pre
        phis.append(math.atan2(r @ e2, r @ e1) % (2 * math.pi))
    assert sorted(int(p / (math.pi / 3)) for p in phis) == list(range(6))
