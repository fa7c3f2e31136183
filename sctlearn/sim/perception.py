"""Perception error of the robot's world model, and what the simulated person sees.

Each trial draws, per object, an error of the pose the robot's perception reports (thesis
§3.2.2: YOLOv7 regions, 6D pose estimation, refinement; §3.2.3 anchoring). The skill's frames
(the SCT runtime's :class:`~sctlearn.sct.WorldModel`) use the perceived pose; the physics uses
the true one. The thesis gives no accuracy figure for the pose estimate; it states that the
anchoring merges detections closer than 5 cm and that a 5 cm error defeats the pour skill
(§4.6), and reports that "in practice, the perception is usually correct" (§5.1.3). The
default σ (:class:`PerceptionError`) is therefore an **assumption**: 1 cm per axis in the
horizontal plane, 0.5 cm vertically (objects stand on a plane found by RANSAC, §3.2.2), 2° of
yaw.

The person sees the real scene with their own small error
(:attr:`~sctlearn.sim.users.UserParams.vision_sigma_m`): :class:`Observation` is what a user
model may read — object poses as the person sees them, the hand, the fingers, what is held,
the drawer opening / door angle, the liquid — never the skill's state, predicates or
look-ahead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3

__all__ = [
    "PerceptionError",
    "PERCEPTION",
    "EXACT",
    "perception_offsets",
    "apply_offset",
    "Observation",
    "observe",
]


@dataclass(frozen=True)
class PerceptionError:
    """σ of the robot's object-pose error, drawn per object and trial (an assumption, see
    the module docstring).

    Attributes
    ----------
    sigma_xy : float
        Horizontal position σ per axis, m.
    sigma_z : float
        Vertical position σ, m.
    sigma_yaw_deg : float
        Yaw σ, degrees.
    """

    sigma_xy: float = 0.01
    sigma_z: float = 0.005
    sigma_yaw_deg: float = 2.0


PERCEPTION = PerceptionError()
#: No perception error (the robot knows the true poses).
EXACT = PerceptionError(0.0, 0.0, 0.0)


def perception_offsets(
    ids: list[str], rng: np.random.Generator, err: PerceptionError = PERCEPTION
) -> dict[str, NDArray[np.float64]]:
    """One trial's perception error per object, drawn from ``err``.

    Returns, per id, a ``(4, 4)`` offset whose translation (world frame, m) and yaw (about
    the vertical through the object's origin) :func:`apply_offset` applies to the true pose.
    """
    out = {}
    for oid in ids:
        d = rng.normal(size=4) * [err.sigma_xy, err.sigma_xy, err.sigma_z, 1.0]
        yaw = math.radians(err.sigma_yaw_deg) * d[3]
        out[oid] = se3.make_pose(se3.so3_exp(np.array([0.0, 0.0, yaw])), d[:3])
    return out


def apply_offset(
    true2world: NDArray[np.float64], offset: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Perceived pose: ``true2world`` rotated by the offset's yaw about its own origin and
    shifted by the offset's translation (world frame)."""
    H = true2world.copy()
    H[:3, :3] = offset[:3, :3] @ true2world[:3, :3]
    H[:3, 3] = true2world[:3, 3] + offset[:3, 3]
    return H


@dataclass
class Observation:
    """What the simulated person perceives at one instant (never the skill's internals).

    Attributes
    ----------
    t : float
        Time, s.
    hand : (4, 4) array
        The real hand (``E_MEASURED``), as the person sees it.
    fingers_closed : bool
    held : str or None
        Id of the object that moves with the hand.
    objects : dict of str → (4, 4)
        Object poses as the person sees them (true pose plus the person's fixed error).
    frames : dict of str → dict of str → (4, 4)
        Named object frames (object frame), from the object database: where a person knows to
        grab a handle or a bottle.
    opening : dict of str → float
        Drawer opening (m) / door angle (rad), visible.
    fill_ml, flow_ml_s : dict of str → float
        Liquid in each container and the stream out of it.
    spilled_ml : float
    user2world : (4, 4) array
        The wheelchair (the person's own frame).
    """

    t: float
    hand: NDArray[np.float64]
    fingers_closed: bool
    held: str | None
    objects: dict[str, NDArray[np.float64]]
    frames: dict[str, dict[str, NDArray[np.float64]]]
    opening: dict[str, float]
    fill_ml: dict[str, float]
    flow_ml_s: dict[str, float]
    spilled_ml: float
    user2world: NDArray[np.float64]
    params: dict[str, dict[str, Any]] = field(default_factory=dict)

    def frame(self, oid: str, name: str) -> NDArray[np.float64]:
        """``frame2world`` of an object's named frame as the person sees it."""
        return self.objects[oid] @ self.frames[oid].get(name, np.eye(4))


def observe(sim: Any, vision: dict[str, NDArray[np.float64]]) -> Observation:
    """The person's view of ``sim`` (an :class:`~sctlearn.sim.engine.EdanSim`).

    ``vision`` holds the person's fixed position error per object (3,), m.
    """
    w = sim.world
    objs, frames, opening, fill, flow, params = {}, {}, {}, {}, {}, {}
    for oid, o in w.objects.items():
        H = o.pose().copy()
        if oid in vision and oid != w.attached:
            H[:3, 3] += vision[oid]
        objs[oid] = H
        frames[oid] = o.frames
        params[oid] = o.params
        if o.kind in ("prismatic", "revolute"):
            opening[oid] = float(o.q)
        if o.kind == "graspable":
            fill[oid] = float(o.fill_ml)
            flow[oid] = float(o.flow_rate)
    st = sim.status
    return Observation(
        t=float(sim.t),
        hand=st.ee_measured.copy(),
        fingers_closed=bool(sim.fingers_closed),
        held=w.attached,
        objects=objs,
        frames=frames,
        opening=opening,
        fill_ml=fill,
        flow_ml_s=flow,
        spilled_ml=float(w.spilled_ml),
        user2world=sim.user2world(),
        params=params,
    )
