"""The task registry: what "doing the task" means, per task ("Task success" in docs/sim.md, §3.3.2).

One class per task holds the person's intent (:meth:`Task.goal`: from what they see —
:class:`~sctlearn.sim.perception.Observation` — the hand motion, trigger or target pose
correction they want; never the skill's internals), the success test of a trial, the direct-control
plan of the baseline (§3.4.4, where there is one) and the thresholds of each as named fields.
:func:`task_for` looks a skill's task up by the skill file's ``task:`` key (learned skills carry
it), falling back to the skill's name; a skill of no known task succeeds by reaching ``exit``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import SkillError
from sctlearn.sim.engine import EdanSim
from sctlearn.sim.perception import Observation
from sctlearn.sim.shared_user import Goal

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
    memory : dict
        The simulated person's own notes (their phase of the task, what they saw last).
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
    memory: dict[str, Any] = field(default_factory=dict)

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


@dataclass(frozen=True)
class Task:
    """A task of the registry. Subclasses set :attr:`name` and override the methods."""

    name: ClassVar[str] = ""
    #: True when the task has a direct-control baseline (:meth:`direct_plan`).
    direct: ClassVar[bool] = False

    def goal(self, obs: Observation, ctx: TaskContext, p: Any) -> Goal:
        """What the person wants now, from what they see and their intent (never the skill)."""
        return Goal(trigger=True)

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        """Whether the trial succeeded, and the outcome figures (``reached_exit`` and more)."""
        return bool(done), {"reached_exit": bool(done)}

    def direct_plan(self, ctx: TaskContext, user: Any) -> list[PlanStep]:
        """Sub-goals of the direct-control baseline (only when :attr:`direct`)."""
        raise SkillError(f"task {self.name!r}: no direct-control baseline")

    def needs_more(self, ctx: TaskContext) -> bool:
        """Direct control: whether a finished sub-plan must be repeated (default: no)."""
        return False


def _twist(v: NDArray, w: NDArray | None = None) -> NDArray[np.float64]:
    return np.r_[np.asarray(v, float), np.zeros(3) if w is None else np.asarray(w, float)]


def _toward(
    obs: Observation,
    goal: NDArray,
    gain: float = 1.5,
    vmax: float = 0.1,
    point: NDArray | None = None,
) -> NDArray:
    """Twist that moves ``point`` (default: the hand) towards ``goal`` (world, m), slowing
    down near it."""
    here = obs.hand[:3, 3] if point is None else np.asarray(point, float)
    d = np.asarray(goal, float) - here
    n = float(np.linalg.norm(d))
    speed = min(vmax, gain * n)
    return _twist(d / n * speed if n > 1e-9 else np.zeros(3))


def _hand_speed(obs: Observation, mem: dict) -> float:
    """Speed (m/s) of the hand since the person's previous look."""
    prev = mem.get("_hand")
    mem["_hand"] = (obs.t, obs.hand[:3, 3].copy())
    if prev is None or obs.t <= prev[0]:
        return np.inf
    return float(np.linalg.norm(obs.hand[:3, 3] - prev[1])) / (obs.t - prev[0])


def _settled(mem: dict, d: float, t: float, near: float, settle_s: float) -> bool:
    """Whether the hand has been within ``near`` (m) of the person's sub-goal and come no
    closer (by 2 mm) for ``settle_s`` (s): where a person stops fine-positioning because the
    assistance (or their own unsteady command) keeps the hand there. ``mem["near_best"]``
    holds the best distance of the current sub-goal (pop it when the sub-goal changes)."""
    if d < mem.get("near_best", np.inf) - 0.002:
        mem["near_best"], mem["t_near"] = d, t
    return d < near and t - mem.get("t_near", t) > settle_s


def _via_pre_grasp(
    m: dict,
    obs: Observation,
    pre: NDArray,
    G: NDArray,
    reach_m: float,
    near_m: float,
    settle_s: float,
) -> tuple[str, NDArray]:
    """The person's approach in two steps: to the pre-grasp ``pre``, then on to the grasp
    frame ``G`` (world, m) once the hand is within ``reach_m`` of ``pre``, or within
    ``near_m`` of it and no closer for ``settle_s`` (:func:`_settled`; m, s). Returns the
    phase (``"reach"`` or ``"closer"``, kept in ``m["phase"]``) and the current sub-goal."""
    phase = m.setdefault("phase", "reach")
    d_pre = float(np.linalg.norm(obs.hand[:3, 3] - pre))
    if phase == "reach" and (d_pre < reach_m or _settled(m, d_pre, obs.t, near_m, settle_s)):
        m["phase"] = phase = "closer"
        m.pop("near_best", None)
    return phase, (pre if phase == "reach" else G)


def _toward_plan(goal: NDArray, tol: float, slow: float = 0.03) -> Callable:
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

    def goal(self, obs: Observation, ctx: TaskContext, p: Any) -> Goal:
        # no known intent: bring the hand to the target's grasp frame, then press the trigger
        if not ctx.target or ctx.target not in obs.objects:
            return Goal(trigger=True)
        G = obs.frame(ctx.target, "grasp_frame")[:3, 3]
        d = float(np.linalg.norm(G - obs.hand[:3, 3]))
        return Goal(_toward(obs, G), trigger=d < 0.01, err=d)


@dataclass(frozen=True)
class OpenDrawer(Task):
    """Open a drawer (reference: opened ≥ 0.25 m).

    Attributes
    ----------
    success_opening_m : float
        Opening at which the trial succeeds, m.
    intent_opening_m : float
        Opening the user pulls on to before releasing, m.
    front_tol_m : float
        How far in front of the grasp frame (along the drawer axis, as the person sees it)
        the person still judges the palm to touch the drawer front, m (the front stops the
        palm 1 cm behind the grasp frame; 2 cm allow for the person's vision error). They
        press down only once the hand rests there.
    press_s : float
        Time the person presses down without the fingers closing on the handle before pushing
        onto it again, and pulls without the drawer opening before pressing again, s.
    near_m, settle_s : float
        The person pushes onto the handle once the hand is in front of it (1.5 cm from their
        pre-grasp, or 1.2 cm off its axis) — or within ``near_m`` of the pre-grasp and no
        closer for ``settle_s``: the assistance holds the hand on its own line, which the
        robot's perception error puts beside the one the person sees (m, s).
    """

    name: ClassVar[str] = "open_drawer"
    direct: ClassVar[bool] = True
    success_opening_m: float = 0.25
    intent_opening_m: float = 0.30
    front_tol_m: float = 0.01
    press_s: float = 3.0
    near_m: float = 0.03
    settle_s: float = 1.5

    def goal(self, obs: Observation, ctx: TaskContext, p: Any) -> Goal:
        oid = ctx.target
        if not oid:
            return Goal(trigger=True)
        m = ctx.memory
        H = obs.objects[oid]
        axis = H[:3, 0]  # out of the drawer front, towards the person
        G = obs.frame(oid, "grasp_frame")[:3, 3]
        hand = obs.hand[:3, 3]
        press = Goal(_twist(-0.04 * np.array([0.0, 0.0, 1.0]) - 0.01 * axis), contact=True)
        if obs.held == oid:  # the fingers hold the handle: press it down, then pull it open
            opening = obs.opening[oid]
            speed = _hand_speed(obs, m)
            if opening >= self.intent_opening_m:
                return Goal(trigger=True)
            if m.get("phase") != "pull":  # press until the hand stops going down (hooked)
                if m.get("phase") != "press":
                    m["phase"], m["t_press"], m["still"] = "press", obs.t, 0.0
                m["still"] = m["still"] + 0.1 if speed < 0.004 else 0.0
                if m["still"] < 0.6 or obs.t - m["t_press"] < 0.6:
                    return press
                m["phase"], m["t_open"], m["best_open"] = "pull", obs.t, opening
            if opening > m["best_open"] + 0.005:
                m["best_open"], m["t_open"] = opening, obs.t
            elif opening < 0.02 and obs.t - m["t_open"] > self.press_s:
                # pulling does not open it: the hook did not sit, press again
                m["phase"], m["t_press"], m["still"] = "press", obs.t, 0.0
                return press
            return Goal(0.08 * axis, err=-opening)
        if obs.fingers_closed:  # closed on nothing: the grasp missed, give up
            m["missed"] = True
            return Goal(trigger=True)
        rel = hand - G
        along = float(rel @ axis)
        lateral = rel - along * axis
        phase = m.setdefault("phase", "reach")
        if phase == "reach":
            pre = G + 0.10 * axis
            d = float(np.linalg.norm(hand - pre))
            if (
                d < 0.015
                or (0.0 < along < 0.12 and float(np.linalg.norm(lateral)) < 0.012)
                or _settled(m, d, obs.t, self.near_m, self.settle_s)
            ):
                m["phase"], m["still"] = "push", 0.0
            else:
                return Goal(_toward(obs, pre), err=d)
        speed = _hand_speed(obs, m)
        # the palm at the drawer front as the person sees it (the front stops the palm 1 cm
        # behind the grasp frame; ``front_tol_m`` covers their own vision error)
        touching = along < self.front_tol_m
        if m["phase"] == "press" and (
            not touching or obs.t - m["t_press"] > self.press_s
        ):  # pushed away from the front, or pressing does not hook the hand: push on
            m["phase"], m["still"] = "push", 0.0
            m["t_push"] = obs.t
        if m["phase"] == "push":  # onto the handle, centred on it, until the hand stops there
            still = speed < 0.004 and touching and obs.t - m.get("t_push", -np.inf) > 1.0
            m["still"] = m["still"] + 0.1 if still else 0.0
            if m["still"] >= 0.6:
                m["phase"], m["t_press"] = "press", obs.t
            else:
                v = -0.05 * axis - 1.5 * lateral
                err = max(along, 0.0) + float(np.linalg.norm(lateral))
                return Goal(_twist(v), contact=touching, err=err)
        return press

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
            ("to_pre_grasp", "translation", _toward_plan(pre, 0.01)),
            ("to_grasp", "translation", _toward_plan(grasp, 0.006, 0.02)),
            ("close", "gripper", lambda ee, c: (np.array([-1.0, 0, 0]), False)),
            ("pull", "translation", pull),
            ("open", "gripper", lambda ee, c: (np.array([1.0, 0, 0]), False)),
        ]


@dataclass(frozen=True)
class OpenCabinet(Task):
    """Open a cabinet door (reference: ≥ 60°).

    Attributes
    ----------
    success_angle_deg : float
        Door angle at which the trial succeeds, degrees.
    intent_angle_deg : float
        Door angle the user opens to before releasing, degrees.
    near_m, settle_s : float
        The person goes on from the pre-grasp to the handle once within 1.2 cm of it, or
        within ``near_m`` and no closer for ``settle_s`` (the assistance's cone and line hold
        the hand where the robot perceives the handle; m, s).
    """

    name: ClassVar[str] = "open_cabinet"
    success_angle_deg: float = 60.0
    intent_angle_deg: float = 65.0
    near_m: float = 0.03
    settle_s: float = 1.5

    def goal(self, obs: Observation, ctx: TaskContext, p: Any) -> Goal:
        oid = ctx.target
        if not oid:
            return Goal(trigger=True)
        m = ctx.memory
        hand = obs.hand[:3, 3]
        hinge = obs.frame(oid, "hinge_frame")[:3, 3]
        if obs.held == oid:  # swing the door open about its hinge
            if obs.opening[oid] >= math.radians(self.intent_angle_deg):
                return Goal(trigger=True)
            r = hand - hinge
            r[2] = 0.0
            t = np.cross([0.0, 0.0, 1.0], r)
            t *= m.setdefault("sign", 1.0) / max(float(np.linalg.norm(t)), 1e-9)
            radial = float(np.linalg.norm(r)) - m.setdefault("radius", float(np.linalg.norm(r)))
            v = 0.07 * t - 1.0 * radial * r / max(float(np.linalg.norm(r)), 1e-9)
            return Goal(_twist(v), err=-obs.opening[oid])
        if obs.fingers_closed:
            m["missed"] = True
            return Goal(trigger=True)
        Gf = obs.frame(oid, "grasp_frame")
        G = Gf[:3, 3]
        x_obj = obs.objects[oid][:3, 0]
        r0 = G - hinge
        m["sign"] = 1.0 if float(np.cross([0.0, 0.0, 1.0], r0) @ x_obj) > 0 else -1.0
        pre = G + 0.10 * x_obj
        _, goal = _via_pre_grasp(m, obs, pre, G, 0.012, self.near_m, self.settle_s)
        return Goal(_toward(obs, goal), err=float(np.linalg.norm(hand - goal)))

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        ok, out = super().success(ctx, done)
        if ctx.target:
            q = ctx.sim.world.get(ctx.target).q
            out["door_angle_deg"] = math.degrees(q)
            ok = q >= math.radians(self.success_angle_deg)
        return ok, out


@dataclass(frozen=True)
class Pick(Task):
    """Pick an object up (reference: lifted ≥ 5 cm and held).

    Attributes
    ----------
    success_lift_m : float
        Lift at which the trial succeeds, m.
    intent_lift_m : float
        Lift the user aims for, m.
    grasp_m : float
        Distance to the grasp frame (as the person sees it) at which they close the hand, m.
    near_m, settle_s : float
        Or: the hand within ``near_m`` and no closer for ``settle_s`` — the assistance (or
        their own unsteady command) keeps it there, and it is around the object (m, s). The
        person goes on from the pre-grasp (10 cm before the grasp frame) to the object once
        within 1.5 cm of it, or within ``2 · near_m`` and no closer for ``settle_s``.
    """

    name: ClassVar[str] = "pick"
    success_lift_m: float = 0.05
    intent_lift_m: float = 0.08
    grasp_m: float = 0.008
    near_m: float = 0.015
    settle_s: float = 1.5

    def _lifted(self, ctx: TaskContext) -> float:
        o = ctx.sim.world.get(ctx.target)
        return float(o.pose()[2, 3] - ctx.start_pose[ctx.target][2, 3])

    def goal(self, obs: Observation, ctx: TaskContext, p: Any) -> Goal:
        oid = ctx.target
        if not oid:
            return Goal(trigger=True)
        m = ctx.memory
        hand = obs.hand[:3, 3]
        if obs.held == oid:  # lift until done (the skill ends), at most 20 cm
            z0 = float(ctx.start_pose[oid][2, 3])
            lifted = float(obs.objects[oid][2, 3]) - z0
            up = 0.0 if lifted > 0.20 else 0.05
            return Goal(_twist(np.array([0.0, 0.0, up])), err=-lifted)
        if obs.fingers_closed:  # closed beside it: press the trigger to reopen, approach again
            m["phase"] = "reach"
            m.pop("near_best", None)
            return Goal(trigger=True)
        Gf = obs.frame(oid, "grasp_frame")
        G, approach = Gf[:3, 3], Gf[:3, 2]
        pre = G - 0.10 * approach
        phase, goal = _via_pre_grasp(m, obs, pre, G, 0.015, 2 * self.near_m, self.settle_s)
        d = float(np.linalg.norm(hand - goal))
        grasp = phase == "closer" and (
            d < self.grasp_m or _settled(m, d, obs.t, self.near_m, self.settle_s)
        )
        return Goal(_toward(obs, goal), trigger=grasp, err=d)

    def success(self, ctx: TaskContext, done: bool) -> tuple[bool, dict[str, Any]]:
        ok, out = super().success(ctx, done)
        if ctx.target:
            lifted = self._lifted(ctx)
            out["lifted_m"] = lifted
            ok = lifted >= self.success_lift_m and ctx.sim.world.attached == ctx.target
        return ok, out


@dataclass(frozen=True)
class Pour(Task):
    """Pour from the held container into the target (reference: ≥ 90 %, no spill, upright
    again, and the person finished: the skill reached its exit).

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

    def goal(self, obs: Observation, ctx: TaskContext, p: Any) -> Goal:
        src = ctx.grasped
        rec = ctx.receiver()
        if not src or rec is None:
            return Goal(trigger=True)
        m = ctx.memory
        up = np.array([0.0, 0.0, 1.0])
        B = obs.objects[src]
        z = B[:3, 2]
        tilt = math.acos(min(1.0, max(-1.0, float(z[2]))))
        tip = obs.frame(src, "tip_frame")[:3, 3]
        top = obs.frame(rec.id, "tip_frame")[:3, 3]
        r_open = float(obs.params[rec.id]["opening_radius"])
        m.setdefault("fill0", obs.fill_ml[rec.id])
        got = obs.fill_ml[rec.id] - m["fill0"]
        off = top[:2] - tip[:2]
        off_n = float(np.linalg.norm(off))
        phase = m.setdefault("phase", "go")
        spilling = obs.spilled_ml > m.get("spilled", 0.0) + 0.5
        m["spilled"] = obs.spilled_ml
        if phase in ("go", "pour") and got >= self.intent_fraction * self.request_ml:
            m["phase"] = phase = "back"
        if phase == "go":
            if tilt > 0.4:  # the assistance tilts the bottle as it nears the mug
                m["phase"] = phase = "pour"
            else:
                # over the mug, never lower than now: the bottle's foot must clear the table
                goal = np.r_[top[:2], max(float(top[2]) + 0.06, float(tip[2]))]
                v = _toward(obs, goal, vmax=0.08, point=tip)
                return Goal(v, err=float(np.linalg.norm(tip - goal)))
        if phase == "pour":
            if off_n > 0.6 * r_open and not spilling:
                # the spout is beside the mug: steer it over; if the assistance keeps it
                # there (no progress for 1 s), it aims beside the real mug
                if off_n < m.get("best_off", np.inf) - 0.002:
                    m["best_off"], m["t_off"] = off_n, obs.t
                if obs.t - m.get("t_off", obs.t) < 1.0:
                    goal = np.r_[top[:2], max(float(top[2]) + 0.04, float(tip[2]))]
                    return Goal(_toward(obs, goal, vmax=0.06, point=tip), err=off_n)
            if p.uses_correction and (off_n > 0.6 * r_open or spilling):
                m["phase"] = "correct"  # the assistance aims beside the real mug (§4.6)
                m.pop("best_off", None)
                return Goal(correction="start")
            if spilling:
                m["phase"] = phase = "back"
            else:
                d = top - B[:3, 3]
                d[2] = 0.0
                a = np.cross(up, d / max(float(np.linalg.norm(d)), 1e-9))  # tips z towards d
                q = obs.flow_ml_s[src]
                rate = 0.25 if q < 25.0 else (0.0 if q < 70.0 else -0.15)
                return Goal(_twist(np.zeros(3), rate * a), err=-got)
        if phase == "correct":
            if off_n < 0.25 * r_open:
                m["phase"] = "pour"
                return Goal(correction="stop")
            v = np.r_[1.5 * off, 0.0]
            return Goal(_twist(v), err=off_n)
        # back upright, then done
        a = np.cross(z, up)
        n = float(np.linalg.norm(a))
        if tilt < math.radians(self.intent_upright_deg) or n < 1e-9:
            return Goal(trigger=True)
        return Goal(_twist(np.zeros(3), 0.35 * a / n), err=tilt)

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
            # the person must finish (the skill's exit): a bottle that holds enough when the
            # time runs out was not a finished pour (docs/sim.md "Task success")
            ok = ok and bool(done)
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
            return _toward_plan(goal, 0.01)(ee, c)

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
    """Put the held object down (reference: upright on the surface).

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

    def goal(self, obs: Observation, ctx: TaskContext, p: Any) -> Goal:
        oid = ctx.grasped
        if not oid:
            return Goal(trigger=True)
        m = ctx.memory
        if obs.held == oid:  # lower it onto the table, press until the hand lets go
            speed = _hand_speed(obs, m)
            m["still"] = m.get("still", 0.0) + 0.1 if speed < 0.004 else 0.0
            return Goal(
                _twist(np.array([0.0, 0.0, -0.04])),
                trigger=m["still"] > 2.5,
                contact=m["still"] > 0.3,
            )
        # let go: back off along the palm
        m.setdefault("back", -obs.hand[:3, 2].copy())
        return Goal(_twist(0.06 * m["back"]), err=-obs.t)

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
    """Bring the held mug to the mouth (reference: rim within 3 cm, never tilted past 20°).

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

    def goal(self, obs: Observation, ctx: TaskContext, p: Any) -> Goal:
        oid = ctx.grasped
        if not oid or ctx.drink_point is None:
            return Goal(trigger=True)
        m = ctx.memory
        tip = obs.frame(oid, "tip_frame")[:3, 3]
        d = float(np.linalg.norm(tip - ctx.drink_point))  # the person knows their own mouth
        phase = m.setdefault("phase", "bring")
        if phase == "bring":
            if d < m.get("best", np.inf) - 0.002:
                m["best"], m["t_best"] = d, obs.t
            # at the lips, or close and the mug comes no closer: sip
            if d < 0.02 or (d < 0.05 and obs.t - m["t_best"] > 1.0):
                m["phase"], m["t_sip"] = "sip", obs.t
            else:
                return Goal(_toward(obs, ctx.drink_point, gain=1.2, point=tip), err=d)
        if m["phase"] == "sip":
            if obs.t - m["t_sip"] > 1.0:
                m["phase"] = "away"
                return Goal(trigger=True)
            return Goal()
        away = ctx.drink_point + 0.25 * obs.user2world[:3, 0]
        return Goal(_toward(obs, away, point=tip), err=float(np.linalg.norm(tip - away)))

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
