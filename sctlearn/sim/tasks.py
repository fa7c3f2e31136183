"""Task intentions of the simulated user: what "doing the task" means per task.

:class:`_Ctx` is what an intention or a success test sees; :func:`_intention` gives the
task-level objective (minimised over candidate ``E_SCT``) and whether it is met (§3.3.2).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.sim.engine import EdanSim

DT = 1.0 / 30.0
#: The simulated user re-plans its command every USER_UPDATE SCT cycles (≈ 10 Hz).
USER_UPDATE = 3
#: Requested volume (ml) of the pour intention.
POUR_ML = 150.0


def _task_of(skill_name: str) -> str:
    for key in ("open_drawer", "open_cabinet", "pour", "pick", "release", "drink"):
        if key in skill_name:
            return key
    return skill_name


@dataclass
class _Ctx:
    """What a task intention / success test sees."""

    sim: EdanSim
    bindings: dict[str, str]
    task: str
    target: str | None
    grasped: str | None
    start_pose: dict[str, NDArray[np.float64]]
    max_tilt: float = 0.0
    phase: str = "go"
    drink_point: NDArray[np.float64] | None = None
    min_rim: float = math.inf


def _held_tilt(ctx: _Ctx) -> float:
    if ctx.grasped is None:
        return 0.0
    return ctx.sim.world.get(ctx.grasped).tilt()


def _intention(ctx: _Ctx) -> tuple[Callable[[NDArray], float] | None, bool]:
    """Task-level objective (to minimise over candidate ``E_SCT``) and whether it is met."""
    w = ctx.sim.world
    t = ctx.task
    if t == "open_drawer" and ctx.target:
        o = w.get(ctx.target)
        axis = o.base[:3, 0]
        met = o.q >= 0.30
        return (lambda H: -float(H[:3, 3] @ axis)), met
    if t == "open_cabinet" and ctx.target:
        o = w.get(ctx.target)
        hinge_obj, sign = o.hinge()
        inv = se3.inv(o.base @ hinge_obj)
        r0 = -hinge_obj[:3, 3]

        def ang(H: NDArray) -> float:  # minus the door angle the hand position implies
            p = (inv @ np.r_[H[:3, 3], 1.0])[:3]
            a = math.atan2(r0[0] * p[1] - r0[1] * p[0], r0[0] * p[0] + r0[1] * p[1])
            return -sign * a

        return ang, o.q >= math.radians(65)
    if t == "pick" and ctx.target:
        o = w.get(ctx.target)
        lifted = float(o.pose()[2, 3] - ctx.start_pose[ctx.target][2, 3])
        return (lambda H: -float(H[2, 3])), (lifted >= 0.08 and w.attached == ctx.target)
    if t == "pour" and ctx.grasped:
        src = w.get(ctx.grasped)
        rec = _receiver_of(ctx)
        received = rec.received_ml if rec is not None else 0.0
        if ctx.phase == "go" and received >= 0.97 * POUR_ML:
            ctx.phase = "back"
        obj_in_ee = w.obj_in_ee if w.obj_in_ee is not None else np.eye(4)
        th_now = src.tilt()
        # the user watches the stream: tilt further while it is weak, hold it while it flows
        # well, ease off when it gushes; after the requested volume, tilt back upright
        if ctx.phase == "go":
            q = src.flow_rate
            goal = th_now + (0.15 if q < 25.0 else (0.0 if q < 70.0 else -0.1))
        else:
            goal = 0.0

        def tilt(H: NDArray) -> float:
            z = (H @ obj_in_ee)[:3, 2]
            th = math.acos(min(1.0, max(-1.0, float(z[2]))))
            return abs(th - goal)

        return tilt, ctx.phase == "back" and th_now < math.radians(8)
    if t == "drink" and ctx.drink_point is not None and ctx.grasped:
        mouth = ctx.drink_point
        o = w.get(ctx.grasped)
        obj_in_ee = w.obj_in_ee if w.obj_in_ee is not None else np.eye(4)
        h = float(o.params.get("height", 0.1))

        def rim(H: NDArray) -> float:
            O = H @ obj_in_ee
            return float(np.linalg.norm(O[:3, 3] + h * O[:3, 2] - mouth))

        return rim, rim(ctx.sim.status.ee_frame) < 0.03
    if t == "release" and ctx.grasped:
        return (lambda H: float(H[2, 3])), w.attached is None
    return None, True


def _receiver_of(ctx: _Ctx) -> Any:
    w = ctx.sim.world
    if ctx.target and ctx.target != ctx.grasped:
        return w.get(ctx.target)
    for o in w.objects.values():
        if o.kind == "graspable" and o.id != ctx.grasped:
            return o
    return None


TASK_INTENTIONS = ("open_drawer", "open_cabinet", "pick", "pour", "release", "drink")
DIRECT_TASKS = ("open_drawer", "pour")
