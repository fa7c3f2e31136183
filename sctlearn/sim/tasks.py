"""The task registry: what "doing the task" means, per task (SPEC "Task success", §3.3.2).

One class per task holds the user's intention (a task-level objective minimised over
candidate ``E_SCT`` and whether it is met), the success test of a trial, the direct-control
plan of the baseline (§3.4.4, where there is one) and the thresholds of each as named fields.
:func:`task_for` looks a skill's task up by the skill file's ``task:`` key (learned skills carry
it), falling back to the skill's name; a skill of no known task succeeds by reaching ``exit``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import SkillError
from sctlearn.sim.engine import EdanSim

__all__ = [
    "TASKS",
    "DIRECT_TASKS",
    "Task",
    "OpenDrawer",
    "OpenCabinet",
    "Pick",
    "Pour",
    "Release",
    "Drink",
    "ReachExit",
    "TaskContext",
    "task_for",
    "DT",
    "USER_UPDATE",
]

DT = 1.0 / 30.0
#: The simulated user re-plans its command every USER_UPDATE SCT cycles (≈ 10 Hz).
USER_UPDATE = 3

#: A direct-control sub-goal: ``(name, mode, goal_fn)`` with ``goal_fn(ee, ctx) → (u, done)``.
PlanStep = tuple[str, str, Callable[[NDArray, "TaskContext"], tuple[NDArray, bool]]]


@dataclass
class TaskContext:
    """What an intention or a success test sees during one trial.

    Attributes
    ----------
    sim : EdanSim
    bindings : dict
        Entity → world object id.
    task : Task
    target, grasped : str or None
        Object ids of the target entity and of the held (``attached``) entity.
    start_pose : dict
        ``obj2world`` of every object at the start of the trial.
    max_tilt : float
        Largest tilt of the held object so far, rad.
    phase : str
        Task phase the user is in (``"go"``, ``"back"``).
    drink_point : (3,) array or None
        Where the mug's rim should go (drink).
    min_rim : float
        Closest approach of the rim to the drink point so far, m.
    """

    sim: EdanSim
    bindings: dict[str, str]
    task: Task
    target: str | None
    grasped: str | None
    start_pose: dict[str, NDArray[np.float64]]
    max_tilt: float = 0.0
    phase: str = "go"
    drink_point: NDArray[np.float64] | None = None
    min_rim: float = math.inf

    def held_tilt(self) -> float:
        """Tilt of the held object, rad (0 without one)."""
        if self.grasped is None:
            return 0.0
        return self.sim.world.get(self.grasped).tilt()

    def receiver(self) -> Any:
        """The object poured into: the target, else the first other graspable."""
        w = self.sim.world
        if self.target and self.target != self.grasped:
            return w.get(self.target)
        for o in w.objects.values():
            if o.kind == "graspable" and o.id != self.grasped:
                return o
        return None


Objective = Callable[[NDArray], float]


@dataclass(frozen=True)
class Task:
    """A task of the registry. Subclasses set :attr:`name` and override the methods."""

    name: ClassVar[str] = ""
    #: True when the task has a direct-control baseline (:meth:`direct_plan`).
    direct: ClassVar[bool] = False

    def intention(self, ctx: TaskContext) -> tuple[Objective | None, bool]:
        """Task-level objective (to minimise over candidate ``E_SCT``) and whether it is met."""
        return None, True

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        """Whether the trial succeeded, and the outcome figures (``reached_exit`` and more)."""
        return bool(done), {"reached_exit": bool(done)}

    def direct_plan(self, ctx: TaskContext, user: Any) -> list[PlanStep]:
        """Sub-goals of the direct-control baseline (only when :attr:`direct`)."""
        raise SkillError(f"task {self.name!r}: no direct-control baseline")

    def needs_more(self, ctx: TaskContext) -> bool:
        """Direct control: whether a finished sub-plan must be repeated (default: no)."""
        return False


def _toward(goal: NDArray, tol: float, slow: float = 0.03) -> Callable:
    def fn(ee: NDArray, ctx: TaskContext) -> tuple[NDArray, bool]:
        d = goal - ee[:3, 3]
        n = float(np.linalg.norm(d))
        R_user = ctx.sim.user2world()[:3, :3]
        u = R_user.T @ d / max(n, slow)
        return u, n < tol

    return fn


@dataclass(frozen=True)
class ReachExit(Task):
    """A skill of no known task: it succeeds by reaching ``exit``."""

    name: ClassVar[str] = "reach_exit"


@dataclass(frozen=True)
class OpenDrawer(Task):
    """Open a drawer (SPEC: opened ≥ 0.25 m).

    Attributes
    ----------
    success_opening_m : float
        Opening at which the trial succeeds, m.
    intent_opening_m : float
        Opening the user pulls on to before releasing, m.
    """

    name: ClassVar[str] = "open_drawer"
    direct: ClassVar[bool] = True
    success_opening_m: float = 0.25
    intent_opening_m: float = 0.30

    def intention(self, ctx: TaskContext) -> tuple[Objective | None, bool]:
        if not ctx.target:
            return None, True
        o = ctx.sim.world.get(ctx.target)
        axis = o.base[:3, 0]
        return (lambda H: -float(H[:3, 3] @ axis)), o.q >= self.intent_opening_m

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        ok, out = super().success(ctx, done)
        if ctx.target:
            q = ctx.sim.world.get(ctx.target).q
            out["drawer_opening_m"] = q
            ok = q >= self.success_opening_m
        return ok, out

    def direct_plan(self, ctx: TaskContext, user: Any) -> list[PlanStep]:
        o = ctx.sim.world.get(ctx.target)
        H = o.base
        axis = H[:3, 0]
        g = (H @ o.grasp2obj())[:3, 3]
        pre = g + 0.10 * axis
        grasp = g + np.array([0.0, 0.0, -0.004])

        def pull(ee: NDArray, c: TaskContext) -> tuple[NDArray, bool]:
            # pull along the drawer; the interface's direction error builds a lateral strain
            # that the user only corrects once noticed (DirectUser.strain_correction)
            R_user = c.sim.user2world()[:3, :3]
            f = c.sim.status.wrench[:3]
            fix = user.strain_correction(f - (f @ axis) * axis)
            d = axis if fix is None else (axis + fix) / math.sqrt(2.0)
            return R_user.T @ d, o.q >= self.intent_opening_m

        return [
            ("to_pre_grasp", "translation", _toward(pre, 0.01)),
            ("to_grasp", "translation", _toward(grasp, 0.006, 0.02)),
            ("close", "gripper", lambda ee, c: (np.array([-1.0, 0, 0]), False)),
            ("pull", "translation", pull),
            ("open", "gripper", lambda ee, c: (np.array([1.0, 0, 0]), False)),
        ]


@dataclass(frozen=True)
class OpenCabinet(Task):
    """Open a cabinet door (SPEC: ≥ 60°).

    Attributes
    ----------
    success_angle_deg : float
        Door angle at which the trial succeeds, degrees.
    intent_angle_deg : float
        Door angle the user opens to before releasing, degrees.
    """

    name: ClassVar[str] = "open_cabinet"
    success_angle_deg: float = 60.0
    intent_angle_deg: float = 65.0

    def intention(self, ctx: TaskContext) -> tuple[Objective | None, bool]:
        if not ctx.target:
            return None, True
        o = ctx.sim.world.get(ctx.target)
        hinge_obj, sign = o.hinge()
        inv = se3.inv(o.base @ hinge_obj)
        r0 = -hinge_obj[:3, 3]

        def ang(H: NDArray) -> float:  # minus the door angle the hand position implies
            p = (inv @ np.r_[H[:3, 3], 1.0])[:3]
            a = math.atan2(r0[0] * p[1] - r0[1] * p[0], r0[0] * p[0] + r0[1] * p[1])
            return -sign * a

        return ang, o.q >= math.radians(self.intent_angle_deg)

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        ok, out = super().success(ctx, done)
        if ctx.target:
            q = ctx.sim.world.get(ctx.target).q
            out["door_angle_deg"] = math.degrees(q)
            ok = q >= math.radians(self.success_angle_deg)
        return ok, out


@dataclass(frozen=True)
class Pick(Task):
    """Pick an object up (SPEC: lifted ≥ 5 cm and held).

    Attributes
    ----------
    success_lift_m : float
        Lift at which the trial succeeds, m.
    intent_lift_m : float
        Lift the user aims for, m.
    """

    name: ClassVar[str] = "pick"
    success_lift_m: float = 0.05
    intent_lift_m: float = 0.08

    def _lifted(self, ctx: TaskContext) -> float:
        o = ctx.sim.world.get(ctx.target)
        return float(o.pose()[2, 3] - ctx.start_pose[ctx.target][2, 3])

    def intention(self, ctx: TaskContext) -> tuple[Objective | None, bool]:
        if not ctx.target:
            return None, True
        held = ctx.sim.world.attached == ctx.target
        return (lambda H: -float(H[2, 3])), (self._lifted(ctx) >= self.intent_lift_m and held)

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        ok, out = super().success(ctx, done)
        if ctx.target:
            lifted = self._lifted(ctx)
            out["lifted_m"] = lifted
            ok = lifted >= self.success_lift_m and ctx.sim.world.attached == ctx.target
        return ok, out


@dataclass(frozen=True)
class Pour(Task):
    """Pour from the held container into the target (SPEC: ≥ 90 %, no spill, upright again).

    Attributes
    ----------
    request_ml : float
        Requested volume, ml.
    success_fraction : float
        Fraction of the request that must arrive.
    intent_fraction : float
        Fraction at which the user stops pouring.
    upright_deg : float
        Tilt below which the bottle counts as upright again, degrees.
    intent_upright_deg : float
        Tilt the user brings the bottle back to before finishing, degrees.
    """

    name: ClassVar[str] = "pour"
    direct: ClassVar[bool] = True
    request_ml: float = 150.0
    success_fraction: float = 0.9
    intent_fraction: float = 0.97
    upright_deg: float = 15.0
    intent_upright_deg: float = 8.0

    def intention(self, ctx: TaskContext) -> tuple[Objective | None, bool]:
        if not ctx.grasped:
            return None, True
        w = ctx.sim.world
        src = w.get(ctx.grasped)
        rec = ctx.receiver()
        received = rec.received_ml if rec is not None else 0.0
        if ctx.phase == "go" and received >= self.intent_fraction * self.request_ml:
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

        return tilt, ctx.phase == "back" and th_now < math.radians(self.intent_upright_deg)

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        ok, out = super().success(ctx, done)
        if ctx.grasped:
            w = ctx.sim.world
            rec = ctx.receiver()
            got = rec.received_ml if rec is not None else 0.0
            tilt = w.get(ctx.grasped).tilt()
            upright = tilt < math.radians(self.upright_deg)
            out.update(poured_ml=got, upright=upright)
            ok = got >= self.success_fraction * self.request_ml and w.spilled_ml == 0.0 and upright
        return ok, out

    def direct_plan(self, ctx: TaskContext, user: Any) -> list[PlanStep]:
        w = ctx.sim.world
        # bottle in the hand; spout over the receiver, tilt about the world x axis
        src = w.get(ctx.grasped)
        rec = ctx.receiver()
        hgt = float(src.params["height"])
        theta0 = 1.9 - 1.4 * (src.fill_ml / max(src.capacity_ml, 1.0))
        top = rec.opening2world()
        done_ml = self.intent_fraction * self.request_ml

        def spout_after(ee: NDArray, tilt: float) -> NDArray:
            Rx = se3.so3_exp(np.array([-tilt, 0.0, 0.0]))
            obj = ee @ w.obj_in_ee
            rel = obj[:3, 3] + hgt * obj[:3, 2] - ee[:3, 3]
            return ee[:3, 3] + Rx @ rel

        def pre_position(ee: NDArray, c: TaskContext) -> tuple[NDArray, bool]:
            # an expert pre-compensates where the spout will be after tilting
            want = top + np.array([0.0, 0.0, 0.03])
            goal = ee[:3, 3] + (want - spout_after(ee, theta0 + 0.25))
            return _toward(goal, 0.01)(ee, c)

        def tilt_to(target: float, tol: float) -> Callable:
            def fn(ee: NDArray, c: TaskContext) -> tuple[NDArray, bool]:
                th = src.tilt()
                R_user = c.sim.user2world()[:3, :3]
                sgn = 1.0 if target > th else -1.0
                mag = min(1.0, abs(target - th) / 0.1)
                return R_user.T @ np.array([-sgn * mag, 0.0, 0.0]), abs(target - th) < tol

            return fn

        def correct(ee: NDArray, c: TaskContext) -> tuple[NDArray, bool]:
            obj = ee @ w.obj_in_ee
            spout = obj[:3, 3] + hgt * obj[:3, 2]
            d = top + np.array([0.0, 0.0, 0.04]) - spout  # over the centre, at least 4 cm above
            d[2] = max(d[2], 0.0)
            n = float(np.linalg.norm(d))
            R_user = c.sim.user2world()[:3, :3]
            return R_user.T @ d / max(n, 0.02), n < 0.01

        def pour_hold(ee: NDArray, c: TaskContext) -> tuple[NDArray, bool]:
            # watch the stream: tilt further while weak, hold while it flows, ease off on a gush
            q = src.flow_rate
            step = 0.3 if q < 25.0 else (0.0 if q < 70.0 else -0.3)
            R_user = c.sim.user2world()[:3, :3]
            obj = ee @ w.obj_in_ee
            spout = obj[:3, 3] + hgt * obj[:3, 2]
            # the stream moves off the opening, or the spout sinks towards the rim
            off = float(np.hypot(*(top[:2] - spout[:2]))) > 0.025
            drifted = off or spout[2] < top[2] + 0.012
            return R_user.T @ np.array([-step, 0.0, 0.0]), rec.received_ml >= done_ml or drifted

        def upright_axis(ee: NDArray) -> NDArray:
            z = (ee @ w.obj_in_ee)[:3, 2]
            a = np.cross(z, [0.0, 0.0, 1.0])  # rotating about it brings the bottle upright
            n = float(np.linalg.norm(a))
            return a / n if n > 1e-9 else np.zeros(3)

        def stop_flow(ee: NDArray, c: TaskContext) -> tuple[NDArray, bool]:
            # tilt back until the stream stops, before switching modes to re-aim
            R_user = c.sim.user2world()[:3, :3]
            return R_user.T @ (0.5 * upright_axis(ee)), src.flow_rate <= 0.0

        def untilt(ee: NDArray, c: TaskContext) -> tuple[NDArray, bool]:
            th = src.tilt()
            R_user = c.sim.user2world()[:3, :3]
            return R_user.T @ (min(1.0, th / 0.1) * upright_axis(ee)), th < 0.05

        return [
            ("pre_position", "translation", pre_position),
            ("tilt_near", "rotation", tilt_to(theta0 - 0.05, 0.03)),
            ("correct", "translation", correct),
            ("pour", "rotation", pour_hold),
            ("stop_flow", "rotation", stop_flow),
            ("untilt", "rotation", untilt),
        ]

    def needs_more(self, ctx: TaskContext) -> bool:
        """Direct control: after the stream stopped, is more needed (re-aim and pour on)?"""
        rec = ctx.receiver()
        return rec is not None and rec.received_ml < self.intent_fraction * self.request_ml


@dataclass(frozen=True)
class Release(Task):
    """Put the held object down (SPEC: upright on the surface).

    Attributes
    ----------
    upright_deg : float
        Largest tilt that counts as upright, degrees.
    on_surface_m : float
        Largest gap between the object's bottom and the support, m.
    """

    name: ClassVar[str] = "release"
    upright_deg: float = 10.0
    on_surface_m: float = 0.01

    def intention(self, ctx: TaskContext) -> tuple[Objective | None, bool]:
        if not ctx.grasped:
            return None, True
        return (lambda H: float(H[2, 3])), ctx.sim.world.attached is None

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        ok, out = super().success(ctx, done)
        if ctx.grasped:
            w = ctx.sim.world
            o = w.get(ctx.grasped)
            bottom = w._lowest_point(o.pose(), o)
            h = w.support_height(bottom)
            on = w.attached is None and abs(bottom[2] - h) < self.on_surface_m
            upright = o.tilt() < math.radians(self.upright_deg)
            out.update(upright=upright, on_surface=bool(on))
            ok = bool(on and upright and h > 0)
        return ok, out


@dataclass(frozen=True)
class Drink(Task):
    """Bring the held mug to the mouth (SPEC: rim within 3 cm, never tilted past 20°).

    Attributes
    ----------
    rim_m : float
        Largest rim-to-mouth distance that counts as arrived, m.
    max_tilt_deg : float
        Largest tilt on the way (not while sipping), degrees.
    """

    name: ClassVar[str] = "drink"
    rim_m: float = 0.03
    max_tilt_deg: float = 20.0

    def intention(self, ctx: TaskContext) -> tuple[Objective | None, bool]:
        if ctx.drink_point is None or not ctx.grasped:
            return None, True
        w = ctx.sim.world
        mouth = ctx.drink_point
        o = w.get(ctx.grasped)
        obj_in_ee = w.obj_in_ee if w.obj_in_ee is not None else np.eye(4)
        h = float(o.params["height"])

        def rim(H: NDArray) -> float:
            O = H @ obj_in_ee
            return float(np.linalg.norm(O[:3, 3] + h * O[:3, 2] - mouth))

        return rim, rim(ctx.sim.status.ee_frame) < self.rim_m

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        ok, out = super().success(ctx, done)
        if ctx.grasped and ctx.drink_point is not None:
            out.update(rim_to_mouth_m=ctx.min_rim, max_tilt_deg=math.degrees(ctx.max_tilt))
            ok = (
                bool(done)
                and ctx.min_rim < self.rim_m
                and ctx.max_tilt < math.radians(self.max_tilt_deg)
            )
        return ok, out


#: The task registry: task name → task (with its default thresholds).
TASKS: dict[str, Task] = {
    t.name: t for t in (OpenDrawer(), OpenCabinet(), Pick(), Pour(), Release(), Drink())
}
#: Tasks with a direct-control baseline.
DIRECT_TASKS = tuple(n for n, t in TASKS.items() if t.direct)


def task_for(skill: Any) -> Task:
    """The task of a skill: its file's ``task:`` key, else its name, else :class:`ReachExit`.

    Raises
    ------
    SkillError
        The skill file names a task the registry does not know.
    """
    key = getattr(skill, "task", None)
    if key is not None:
        if key not in TASKS:
            raise SkillError(
                f"skill {skill.name!r}: unknown task {key!r} (known: {', '.join(TASKS)})"
            )
        return TASKS[key]
    return TASKS.get(skill.name, ReachExit())
