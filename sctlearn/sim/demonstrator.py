"""Scripted kinesthetic demonstrations with ground truth (``sctlearn record``).

A human-like demonstrator guides the hand through jittered via-points with minimum-jerk
segments (per-demo speed factor within ±30 %, random pauses), through the same quasi-static
contact physics the simulator uses, so contacts produce the impedance wrench estimate
(the wrench the environment exerts on the hand, ``K·(x_measured − x_desired)`` minus the
carried weight, :data:`~sctlearn.sim.engine.WRENCH_SIGN`) plus uniform ±3 N noise.
Recorded poses carry 1 mm / 0.5° Gaussian sensor noise.

Start poses: a real demonstrator starts from wherever the arm is, so ``open_drawer``,
``open_cabinet`` and ``pick_cup`` start from a seeded random pose around the home pose
(:data:`START_SPREAD`, orientation tilted up to :data:`START_TILT_DEG`), rejection-sampled
until it is reachable by the arm without moving the wheelchair and the straight path to the
first target keeps clear of the user's boundaries, the objects' obstacle boxes and table tops
(:func:`start_pose`). The spread has its own random stream, so the rest of a demonstration's
randomness is what it was with the fixed home start. ``pour`` starts with the bottle in the
hand, lifted off its place.

``pick_cup`` reproduces the low approach of thesis §7.4.1–7.4.2 (Fig. 7.8, 7.9): the hand
comes in below the table-top level outside the table edge the approach crosses and climbs a
straight incline (slope :data:`PICK_INCLINE`) that reaches the grasp height just inside the
edge, so the same approach moved with the cup towards the table centre runs into the table.

Each demonstration is written as a
ROS 2 MCAP (``/ee_pose``, ``/ee_wrench``, ``/gripper/joint_states``, ``/trigger``, and the
target object's static pose on ``/tf``); ``truth.json`` holds the true phase boundaries and
constraint parameters.

Tasks: ``open_drawer``, ``open_cabinet``, ``pick_cup``, ``pour``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import ArgumentError, WorldError
from sctlearn.io.atomic import write_json
from sctlearn.io.demonstration import Demonstration, Provenance
from sctlearn.sim.config import impedance_wrench
from sctlearn.sim.robot import (
    HOME_Q,
    JOINT_LIMITS,
    WholeBodyController,
    chair_pose,
    forward_kinematics,
)
from sctlearn.sim.world import SimWorld

__all__ = [
    "TASKS",
    "START_SPREAD",
    "START_TILT_DEG",
    "PICK_INCLINE",
    "record_demonstrations",
    "demonstrate",
    "start_pose",
    "DemoResult",
    "min_jerk",
]

log = logging.getLogger(__name__)

TASKS = ("open_drawer", "open_cabinet", "pick_cup", "pour")
TASK_TARGET = {
    "open_drawer": "drawer_handle$0",
    "open_cabinet": "cabinet_door$0",
    "pick_cup": "red_mug$0",
    "pour": "bottle$0",
}
GRIPPER_OPEN = 0.08  # m
PHYSICS_HZ = 100.0

#: Start-pose spread of ``open_drawer`` / ``open_cabinet``: the arm's joints at
#: :data:`~sctlearn.sim.robot.HOME_Q` plus ``joints`` (degrees, uniform per joint, clipped to
#: the limits), so every start is reachable; drawn until the hand lies ``half_angle``
#: (degrees) off the start axis — the direction from the pre-grasp to the home end-effector
#: position turned by ``axis`` (degrees of azimuth, elevation: towards the middle of the
#: directions a clear straight path can come from) — at ``distance`` (m) along it, in the
#: polar sector ``seed mod sectors`` about it (so any ``sectors`` consecutive seeds start
#: all around it, as a designer varies the start on purpose), tilted at most ``tilt``
#: (degrees) from the home orientation. ``pick_cup``
#: draws its start on the incline instead (:func:`_pick_plan`): 28-40 cm from the
#: pre-grasp, at a bearing 32-45° from the approach axis towards the home side, 1.5 cm
#: height jitter, the home orientation tilted by up to :data:`START_TILT_DEG`.
START_SPREAD: dict[str, dict[str, Any]] = {
    "open_drawer": {
        "joints": 20.0,
        "axis": (-10.0, 7.0),
        "half_angle": (10.0, 22.0),
        "distance": (0.32, 0.38),
        "sectors": 6,
        "tilt": 30.0,
    },
    "open_cabinet": {  # clear paths come from a narrow band of azimuths: no sectors
        "joints": 20.0,
        "axis": (0.0, 0.0),
        "half_angle": (0.0, 20.0),
        "distance": (0.35, 0.70),
        "sectors": 1,
        "tilt": 30.0,
    },
}
#: Largest tilt (degrees) of pick_cup's start orientation from the home orientation, about
#: a uniformly random axis.
START_TILT_DEG = 20.0
#: pick_cup incline (rise per metre along the approach axis) and the height of the hand at
#: the table edge above the table top (m): below the top further out (thesis §7.4.2).
PICK_INCLINE = (0.36, 0.44)
#: Stream key of the start-pose generator (``default_rng([seed, START_STREAM, task index])``).
START_STREAM = 0x57A27


def min_jerk(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Minimum-jerk time scaling ``10s³ − 15s⁴ + 6s⁵`` of fractions ``s ∈ [0, 1]``."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def _rot(z_axis: NDArray, x_hint: NDArray) -> NDArray[np.float64]:
    z = z_axis / np.linalg.norm(z_axis)
    x = x_hint - (x_hint @ z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


@dataclass
class _Script:
    """A demonstration being generated: desired poses, gripper, phase marks."""

    world: SimWorld
    rng: np.random.Generator
    speed: float
    desired: list[NDArray[np.float64]] = field(default_factory=list)
    measured: list[NDArray[np.float64]] = field(default_factory=list)
    wrench: list[NDArray[np.float64]] = field(default_factory=list)
    gripper: list[float] = field(default_factory=list)
    phases: list[tuple[str, int]] = field(default_factory=list)
    grip: float = GRIPPER_OPEN
    closed: bool = False
    plan: Any = None  # task-specific plan drawn with the start pose (pick_cup: _PickPlan)

    @property
    def current(self) -> NDArray[np.float64]:
        return self.desired[-1]

    def phase(self, name: str) -> None:
        self.phases.append((name, len(self.desired)))

    def _step(self, D: NDArray[np.float64]) -> None:
        dt = 1.0 / PHYSICS_HZ
        M = self.world.constrain(D, dt)
        w = impedance_wrench(D, M, self.world.stiffness, self.world.held_weight())
        self.world.flow(dt)
        self.desired.append(D)
        self.measured.append(M)
        self.wrench.append(w)
        self.gripper.append(self.grip)

    def hold(self, seconds: float) -> None:
        for _ in range(max(1, int(round(seconds * PHYSICS_HZ)))):
            self._step(self.current)

    def maybe_pause(self, p: float = 0.5) -> None:
        if self.rng.random() < p:
            self.hold(self.rng.uniform(0.2, 0.8))

    def move(self, target: NDArray[np.float64], v: float = 0.08, w: float = 0.45) -> None:
        """Minimum-jerk segment to ``target`` (peak speed ≈ 1.875·mean)."""
        start = self.current
        d = float(np.linalg.norm(target[:3, 3] - start[:3, 3]))
        th = float(se3.rotation_angle(target[:3, :3] @ start[:3, :3].T))
        factor = self.speed * self.rng.uniform(0.9, 1.1)
        T = max(d / v, th / w, 0.3) / factor
        n = max(2, int(round(T * PHYSICS_HZ)))
        s = min_jerk(np.arange(1, n + 1) / n)
        for H in se3.interpolate(start, target, s):
            self._step(H)

    def path(self, poses: Callable[[NDArray], NDArray], T: float) -> None:
        """Follow ``poses(s)`` (s ∈ [0,1], min-jerk timed) for ``T / speed`` seconds."""
        n = max(2, int(round(T / self.speed * PHYSICS_HZ)))
        s = min_jerk(np.arange(1, n + 1) / n)
        for H in poses(s):
            self._step(H)

    def fingers(self, closed: bool) -> None:
        """Close / open the fingers over 0.5 s; (de)attach at the end."""
        target = 0.0 if closed else GRIPPER_OPEN
        n = int(0.5 * PHYSICS_HZ)
        g0 = self.grip
        for k in range(1, n + 1):
            self.grip = g0 + (target - g0) * k / n
            self._step(self.current)
        self.closed = closed
        self.world.set_fingers(closed, self.measured[-1])


def _reachable(ee2world: NDArray[np.float64], chair: NDArray[np.float64]) -> bool:
    """Whether the arm reaches ``ee2world`` from home with the wheelchair at ``chair``.

    Damped least squares from :data:`HOME_Q` (joint limits enforced) until within 1 mm and
    0.01 rad; the wheelchair may not move (the reach band is opened).
    """
    ctrl = WholeBodyController(chair=chair, reach_min=0.0, reach_max=np.inf)
    for _ in range(60):
        M = ctrl.track(ee2world, 0.01)
        dp = float(np.linalg.norm(M[:3, 3] - ee2world[:3, 3]))
        dr = float(se3.rotation_angle(M[:3, :3].T @ ee2world[:3, :3]))
        if dp < 1e-3 and dr < 0.01:
            return True
    return False


def _clear(world: SimWorld, points: NDArray[np.float64], margin: float = 0.03) -> bool:
    """Whether hand points ``(N, 3)`` keep ``margin`` (m) from the user's boundaries and from
    every table (taken as a solid block from the floor to its top), and stay out of every
    object's obstacle boxes."""
    if len(world.boundaries) and float(np.min(world.boundaries.signed_distance(points))) < margin:
        return False
    for _oid, H, half, top in world._supports():
        local = (points - H[:3, 3]) @ H[:3, :3]
        near = np.all(np.abs(local[:, :2]) < half + margin, axis=1)
        if np.any(near & (points[:, 2] < H[2, 3] + top + margin)):
            return False
    return all(np.allclose(world._push_out_obstacles(p), p) for p in points)


def _tilted(rng: np.random.Generator, R: NDArray[np.float64]) -> NDArray[np.float64]:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = math.radians(START_TILT_DEG) * rng.uniform(0.0, 1.0)
    return se3.so3_exp(axis * angle) @ R


def start_pose(
    task: str,
    world: SimWorld,
    seed: int,
    first_target: NDArray[np.float64],
    tries: int = 2000,
) -> NDArray[np.float64]:
    """Seeded start pose of a demonstration of ``task`` (``open_drawer`` / ``open_cabinet``).

    Parameters
    ----------
    task : str
        A key of :data:`START_SPREAD`.
    world : SimWorld
    seed : int
        The demonstration's seed; the draws use their own stream
        ``default_rng([seed, START_STREAM, TASKS.index(task)])``.
    first_target : (4, 4) array
        The first pose the demonstrator heads for (the pre-grasp): the straight path to it
        must be clear (:func:`_clear`).
    tries : int
        Rejection-sampling attempts.

    Returns
    -------
    (4, 4) array
        ``ee2world`` of a joint configuration near home (:data:`START_SPREAD`), with the
        wheelchair at its start.

    Raises
    ------
    WorldError
        No attempt met the spread's conditions.
    """
    rng = np.random.default_rng([int(seed), START_STREAM, TASKS.index(task)])
    spread = START_SPREAD[task]
    chair = chair_pose(*world.chair_start)
    home = chair @ forward_kinematics(HOME_Q)
    pre = first_target[:3, 3]
    d = home[:3, 3] - pre
    az = math.atan2(d[1], d[0]) + math.radians(spread["axis"][0])
    el = math.asin(d[2] / np.linalg.norm(d)) + math.radians(spread["axis"][1])
    axis = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    e1 = np.cross(axis, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    n_sec = int(spread["sectors"])
    sector = int(seed) % n_sec
    amp = math.radians(spread["joints"])
    lo_a, hi_a = (math.radians(x) for x in spread["half_angle"])
    path = np.linspace(0.0, 1.0, 31)[:, None]
    for _ in range(tries):
        q = np.clip(HOME_Q + rng.uniform(-amp, amp, HOME_Q.size), -JOINT_LIMITS, JOINT_LIMITS)
        H = chair @ forward_kinematics(q)
        r = H[:3, 3] - pre
        along = float(r @ axis)
        alpha = math.atan2(math.hypot(r @ e1, r @ e2), along)
        phi = math.atan2(r @ e2, r @ e1) % (2.0 * math.pi)
        tilt = float(se3.rotation_angle(H[:3, :3].T @ home[:3, :3]))
        if (
            int(phi / (2.0 * math.pi) * n_sec) == sector
            and lo_a <= alpha <= hi_a
            and spread["distance"][0] <= along <= spread["distance"][1]
            and tilt <= math.radians(spread["tilt"])
            and _clear(world, H[:3, 3] + path * (pre - H[:3, 3]))
        ):
            return H
    raise WorldError(f"{task}: no start pose in sector {sector} in {tries} tries")


@dataclass
class DemoResult:
    """One generated demonstration and its ground truth."""

    demo: Demonstration
    truth: dict[str, Any]


def _jitter(rng: np.random.Generator, scale: float = 0.01) -> NDArray[np.float64]:
    return rng.uniform(-scale, scale, 3)


def _at(H_obj: NDArray, p_obj: NDArray, R_obj: NDArray) -> NDArray[np.float64]:
    return H_obj @ se3.make_pose(R_obj, p_obj)


def _task_open_drawer(sc: _Script, obj_id: str) -> dict[str, Any]:
    o = sc.world.get(obj_id)
    H = o.base
    R = _grasp_rotation(o)  # hand z into the drawer front
    g_obj = o.grasp2obj()[:3, 3]
    rng = sc.rng
    sc.phase("approach")
    pre_obj = g_obj + np.array([0.10, 0, 0]) + _jitter(rng, 0.008) / 2.0  # the cone apex
    pre = _at(H, pre_obj, R)
    mid = se3.interpolate(sc.current, pre, 0.5)
    mid[:3, 3] += _jitter(rng, 0.03) / 3.0  # a gentle bow: the approaches stay straight rays
    sc.move(mid)
    sc.maybe_pause()
    sc.move(pre)
    sc.maybe_pause()
    sc.phase("push_forward")
    # palm onto the handle (drawer front at x = 0.02): 1.2 cm past it is about 12 N
    sc.move(_at(H, g_obj + np.array([-0.022, 0, 0.0]), R), v=0.05)
    sc.hold(rng.uniform(0.2, 0.5))
    sc.phase("push_down")
    sc.move(_at(H, g_obj + np.array([-0.02, 0, -0.02]), R), v=0.03)
    sc.fingers(True)
    sc.phase("pull_open")
    opening = rng.uniform(0.26, 0.32)
    start = sc.current
    lateral = _jitter(rng, 0.003)

    def pull(s: NDArray) -> NDArray:
        out = np.repeat(start[None], s.shape[0], axis=0)
        out[:, :3, 3] += (s[:, None] * opening) * H[:3, 0] + np.sin(np.pi * s)[:, None] * lateral
        return out

    sc.path(pull, opening / 0.07)
    sc.hold(rng.uniform(0.2, 0.6))
    sc.phase("release")
    sc.fingers(False)
    back = sc.current.copy()
    back[:3, 3] += 0.08 * H[:3, 0] + np.array([0, 0, 0.05])
    sc.move(back)
    sc.phase("end")
    return {
        "object": obj_id,
        "obj2world": H,
        "approach": {
            "model": "Cone",
            "orientation_rpy_world": se3.euler_xyz_from_matrices(H[:3, :3] @ R),
            "orientation_rpy_obj": se3.euler_xyz_from_matrices(R),
            "pre_grasp_obj": pre_obj,
        },
        "push_forward": {"contact_force_axis_obj": [-1, 0, 0]},
        "push_down": {"contact_force_axis_obj": [0, 0, -1]},
        "pull_open": {
            "model": "Prismatic",
            "axis_world": H[:3, 0],
            "axis_obj": [1, 0, 0],
            "origin_world": start[:3, 3],
            "range": [0.0, opening],
        },
        "drawer_opening_m": o.q,
    }


def _task_open_cabinet(sc: _Script, obj_id: str) -> dict[str, Any]:
    o = sc.world.get(obj_id)
    H = o.base
    rng = sc.rng
    R = _grasp_rotation(o)
    g_obj = o.grasp2obj()[:3, 3]
    hinge_obj, sign = o.hinge()
    w = float(np.hypot(*(g_obj - hinge_obj[:3, 3])[:2]))
    sc.phase("approach")
    pre = _at(H, g_obj + np.array([0.10, 0, 0.0]) + _jitter(rng, 0.008), R)
    sc.move(pre)
    sc.maybe_pause()
    sc.phase("grasp")
    sc.move(_at(H, g_obj, R), v=0.04)
    sc.fingers(True)
    sc.phase("open")
    angle = rng.uniform(math.radians(70), math.radians(85))
    ee_in_obj = se3.inv(H) @ sc.current
    hinge = H @ hinge_obj

    def arc(s: NDArray) -> NDArray:
        c, si = np.cos(sign * s * angle), np.sin(sign * s * angle)
        Rz = np.zeros((s.shape[0], 4, 4))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -si, si, c
        Rz[:, 2, 2] = Rz[:, 3, 3] = 1.0
        out = hinge @ Rz @ se3.inv(hinge) @ H @ ee_in_obj
        out[:, :3, 3] += (np.sin(np.pi * s) * 0.004)[:, None] * H[:3, 0]
        return out

    sc.path(arc, angle * w / 0.06)
    sc.hold(rng.uniform(0.2, 0.6))
    sc.phase("release")
    sc.fingers(False)
    back = sc.current @ se3.make_pose(np.eye(3), [0.0, 0.0, -0.08])  # out along the palm
    sc.move(back)
    sc.phase("end")
    return {
        "object": obj_id,
        "obj2world": H,
        "open": {
            "model": "ArcCircle",
            "hinge_point_world": hinge[:3, 3],
            "axis_world": [0, 0, 1],
            "radius": w,
            "angle_range": [0.0, angle],
        },
        "door_angle_rad": o.q,
    }


def _pre_grasp(world: SimWorld, obj_id: str) -> NDArray[np.float64]:
    """Nominal pre-grasp of a handle: 10 cm in front of its grasp frame (object +x)."""
    o = world.get(obj_id)
    return _at(o.base, o.grasp2obj()[:3, 3] + np.array([0.10, 0, 0]), _grasp_rotation(o))


def _grasp_rotation(o: Any) -> NDArray[np.float64]:
    """Hand orientation (object frame) of the object's grasp frame (object database)."""
    if "grasp_frame" in o.frames and not np.allclose(o.frames["grasp_frame"][:3, :3], np.eye(3)):
        return o.frames["grasp_frame"][:3, :3]
    if o.kind == "graspable":  # side grasp from the user, z = approach along +X
        return _rot(np.array([1.0, 0, 0]), np.array([0, 0, 1.0]))
    return _rot(np.array([-1.0, 0, 0]), np.array([0, 0, 1.0]))


@dataclass(frozen=True)
class _PickPlan:
    """The low approach of one pick_cup demonstration (thesis §7.4.2), world frame.

    ``u`` is the coordinate along the horizontal approach axis ``a`` from the grasp point
    (negative behind it); the hand height is ``z(u) = g_z − k·w·(sp((u_B − u)/w) −
    sp((u_B − u_pre)/w))`` with ``sp`` the softplus: an incline of slope ``k`` that bends
    smoothly (over ``w`` = 2 cm) into the grasp height at ``u_B``, 3 cm inside the table edge.
    """

    start: NDArray[np.float64]  # (4, 4) ee2world
    grasp: NDArray[np.float64]  # (3,) grasp point
    axis: NDArray[np.float64]  # (3,) horizontal approach axis a
    edge: float  # distance (m) from the grasp point back to the table edge along a
    top: float  # table-top height, m
    incline: float  # k
    bend: float = 0.02  # w, m
    u_pre: float = -0.12

    @property
    def u_bend(self) -> float:
        return -self.edge + 0.03

    def height(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Hand height (m) of the incline at approach coordinates ``u`` (m)."""
        w = self.bend
        sp = np.logaddexp(0.0, (self.u_bend - np.asarray(u, float)) / w)
        sp_pre = np.logaddexp(0.0, (self.u_bend - self.u_pre) / w)
        return self.grasp[2] - self.incline * w * (sp - sp_pre)


def _table_edge(world: SimWorld, g: NDArray[np.float64], a: NDArray[np.float64]) -> float | None:
    """Distance (m) from ``g`` back along ``−a`` to the edge of the support under ``g``."""
    h0, sid = world.support_below(g)
    if sid is None:
        return None
    for d in np.arange(0.005, 0.6, 0.005):
        if world.support_below(g - d * a)[1] != sid:
            return float(d)
    return None


def _pick_plan(world: SimWorld, seed: int, tries: int = 200) -> _PickPlan | None:
    """Seeded start pose and incline of a pick_cup demonstration (None: no table edge).

    The start lies 28-40 cm (horizontally) from the nominal pre-grasp at a bearing of
    32-45° from ``−a`` towards the home side, on the incline (±1.5 cm), with the home
    orientation tilted by up to :data:`START_TILT_DEG`; it and the path to the pre-grasp
    must be reachable and clear (as in :func:`start_pose`).
    """
    o = world.get(TASK_TARGET["pick_cup"])
    R = o.base[:3, :3] @ _grasp_rotation(o)
    g = (o.base @ o.grasp2obj())[:3, 3]
    a = np.array([R[0, 2], R[1, 2], 0.0])
    a /= np.linalg.norm(a)
    edge = _table_edge(world, g, a)
    if edge is None:
        return None
    top = world.support_height(g)
    chair = np.asarray(world.chair_start, float)
    home = chair_pose(*chair) @ forward_kinematics(HOME_Q)
    lat = np.cross([0.0, 0.0, 1.0], a)
    if (home[:3, 3] - g) @ lat < 0:
        lat = -lat
    rng = np.random.default_rng([int(seed), START_STREAM, TASKS.index("pick_cup")])
    pre = se3.make_pose(R, g - 0.12 * R[:, 2])
    sigma = np.linspace(0.0, 1.0, 21)
    for _ in range(tries):
        plan = _PickPlan(home, g, a, edge, top, rng.uniform(*PICK_INCLINE))
        rho = rng.uniform(0.28, 0.40)
        beta = math.radians(rng.uniform(32.0, 45.0))
        xy = pre[:3, 3] + rho * (-math.cos(beta) * a + math.sin(beta) * lat)
        xy[2] = float(plan.height(np.array([(xy - g) @ a]))[0]) + rng.uniform(-0.015, 0.015)
        start = se3.make_pose(_tilted(rng, home[:3, :3]), xy)
        plan = _PickPlan(start, g, a, edge, top, plan.incline)
        pts = _pick_path(plan, pre, sigma)
        if _clear(world, pts[:, :3, 3]) and all(_reachable(H, chair) for H in pts[::4]):
            return plan
    raise WorldError(f"pick_cup: no reachable, clear start pose on the incline in {tries} tries")


def _pick_path(
    plan: _PickPlan, pre: NDArray[np.float64], sigma: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Poses ``(len(sigma), 4, 4)`` of the low approach from the start to the pose ``pre`` at
    path fractions ``sigma``: straight in plan view, the incline's height (the start's height
    offset fading out over the first half), the orientation turning from the start's to the
    grasp's over the first 70 %."""
    S = plan.start
    p_pre, R_pre = pre[:3, 3], pre[:3, :3]
    xy = S[:3, 3] + sigma[:, None] * (p_pre - S[:3, 3])
    u = (xy - plan.grasp) @ plan.axis
    z0 = float(plan.height(np.array([(S[:3, 3] - plan.grasp) @ plan.axis]))[0])
    fade = np.clip(1.0 - sigma / 0.5, 0.0, 1.0) ** 2
    z = plan.height(u) + (S[2, 3] - z0) * fade + (p_pre[2] - plan.grasp[2]) * sigma
    P = xy.copy()
    P[:, 2] = z
    R = se3.slerp(S[:3, :3], R_pre, min_jerk(np.clip(sigma / 0.7, 0.0, 1.0)))
    return se3.make_pose(R, P)


def _task_pick_cup(sc: _Script, obj_id: str) -> dict[str, Any]:
    o = sc.world.get(obj_id)
    H = o.base
    rng = sc.rng
    R = H[:3, :3] @ _grasp_rotation(o)
    g = (H @ o.grasp2obj())[:3, 3]
    sc.phase("approach")
    pre = se3.make_pose(R, g - 0.12 * R[:, 2] + _jitter(rng, 0.008))
    plan: _PickPlan | None = sc.plan
    if plan is None:
        sc.move(pre)
    else:  # the low approach of §7.4.2 along the incline
        length = float(np.linalg.norm(pre[:3, 3] - sc.current[:3, 3]))
        factor = rng.uniform(0.9, 1.1)  # per segment, as in _Script.move
        sc.path(lambda s: _pick_path(plan, pre, s), length / (0.08 * factor))
    sc.maybe_pause()
    sc.phase("grasp")
    sc.move(se3.make_pose(R, g), v=0.04)
    sc.fingers(True)
    sc.phase("lift")
    height = rng.uniform(0.08, 0.12)
    up = sc.current.copy()
    up[:3, 3] += [0, 0, height]
    sc.move(up, v=0.05)
    sc.phase("hold")
    sc.hold(rng.uniform(0.8, 1.5))
    sc.phase("end")
    approach: dict[str, Any] = {"pre_grasp_world": pre[:3, 3], "grasp_world": g}
    if plan is not None:
        at_edge = float(plan.height(np.array([-plan.edge]))[0])
        approach.update(
            {
                "incline": plan.incline,
                "table_edge_m": plan.edge,
                "height_at_edge_m": at_edge - plan.top,
                "lowest_below_top_m": plan.top - float(np.min(np.array(sc.desired)[:, 2, 3])),
            }
        )
    return {
        "object": obj_id,
        "obj2world": H,
        "approach": approach,
        "lift": {"model": "Line", "direction_world": [0, 0, 1], "point_world": g, "height": height},
        "lifted_m": float(o.pose()[2, 3] - H[2, 3]),
    }


def _pour_start(world: SimWorld, obj_id: str) -> NDArray[np.float64]:
    """Put the bottle in the hand, lifted 6 cm above its place; returns ``ee2world``."""
    o = world.get(obj_id)
    R = o.base[:3, :3] @ _grasp_rotation(o)
    g = (o.base @ o.grasp2obj())[:3, 3] + [0, 0, 0.06]
    start = se3.make_pose(R, g)
    o.pose_ = o.base.copy()
    o.pose_[2, 3] += 0.06
    world.set_fingers(True, start)
    return start


def _task_pour(sc: _Script, obj_id: str) -> dict[str, Any]:
    o = sc.world.get(obj_id)
    rng = sc.rng
    target = sc.world.get("red_mug$0")
    hgt = float(o.params["height"])
    mug_top = target.opening2world()
    sc.phase("approach")
    # upright bottle beside the mug (−y side), spout 3 cm above the rim
    spout_start = mug_top + np.array([0.0, -0.10, 0.19]) + _jitter(rng, 0.005) * [1, 0.3, 0.5]
    ee_in_obj = o.grasp2obj()
    obj_at = se3.make_pose(o.base[:3, :3], spout_start - [0, 0, hgt])  # upright, as placed
    approach = obj_at @ ee_in_obj
    sc.move(approach)
    sc.maybe_pause()
    sc.phase("tilt")
    # rotation about a world-x axis through a pivot that carries the spout over the mug
    phi = math.radians(rng.uniform(80.0, 90.0))  # enough to pour 160 ml from 400 ml
    s_yz = spout_start[1:]
    e_yz = (mug_top + [0, 0, 0.02])[1:]
    chord = e_yz - s_yz
    c = float(np.linalg.norm(chord))
    r = c / (2 * math.sin(phi / 2))
    mid = 0.5 * (s_yz + e_yz)
    perp = np.array([-chord[1], chord[0]]) / c
    h = math.sqrt(max(r * r - c * c / 4, 0.0))
    cands = [mid + h * perp, mid - h * perp]

    def rot_x(a: NDArray | float) -> NDArray:
        a = np.atleast_1d(a)
        out = np.zeros((a.shape[0], 4, 4))
        out[:, 0, 0] = out[:, 3, 3] = 1.0
        out[:, 1, 1], out[:, 1, 2], out[:, 2, 1], out[:, 2, 2] = (
            np.cos(a),
            -np.sin(a),
            np.sin(a),
            np.cos(a),
        )
        return out

    def about(pivot: NDArray, a: NDArray | float) -> NDArray:
        P = se3.make_pose(np.eye(3), pivot)
        return P @ rot_x(a) @ se3.inv(P)

    # pick the pivot for which rotating by -phi (top towards +y) maps start to end
    pivot = None
    for cand in cands:
        pv = np.r_[spout_start[0], cand]
        end = (about(pv, -phi)[0] @ np.r_[spout_start, 1.0])[:3]
        if np.linalg.norm(end[1:] - e_yz) < 1e-6:
            pivot = pv
    assert pivot is not None
    base_pose = sc.current

    def tilt(s: NDArray) -> NDArray:
        return about(pivot, -phi * s) @ base_pose

    sc.path(tilt, phi / 0.35)
    sc.phase("pour")
    want = rng.uniform(140.0, 160.0)
    t_max = 15.0
    n = 0
    while target.received_ml < want and n < t_max * PHYSICS_HZ:
        sc._step(sc.current)
        n += 1
    sc.phase("untilt")
    tilted = sc.current

    def untilt(s: NDArray) -> NDArray:
        return about(pivot, phi * s) @ tilted

    sc.path(untilt, phi / 0.45)
    sc.maybe_pause()
    sc.phase("end")
    return {
        "object": obj_id,
        "receiver": target.id,
        "obj2world": o.base,
        "tilt": {
            "model": "AxialRotation",
            "axis_world": [1, 0, 0],
            "pivot_world": pivot,
            "angle": phi,
        },
        "requested_ml": want,
        "poured_ml": target.received_ml,
        "spilled_ml": sc.world.spilled_ml,
    }


_TASK_FUNCS = {
    "open_drawer": _task_open_drawer,
    "open_cabinet": _task_open_cabinet,
    "pick_cup": _task_pick_cup,
    "pour": _task_pour,
}


def demonstrate(task: str, world: SimWorld, seed: int, rate: float = 50.0) -> DemoResult:
    """Generate one demonstration of ``task`` in ``world`` (reset first).

    Parameters
    ----------
    task : str
        One of :data:`TASKS`.
    world : SimWorld
    seed : int
        Seed of this demonstration (jitter, speed, pauses, noise).
    rate : float
        Recording rate, Hz (the physics runs at 100 Hz and is decimated).

    Returns
    -------
    DemoResult
        The :class:`~sctlearn.io.demonstration.Demonstration` (world frame, wrench, gripper,
        target object's static pose) and its truth (phases with times and sample indices,
        constraint parameters).
    """
    if task not in _TASK_FUNCS:
        raise ArgumentError(f"task: unknown task {task!r} (choose from {', '.join(TASKS)})")
    if rate <= 0 or rate > PHYSICS_HZ:
        raise ArgumentError(f"rate: must be in (0, {PHYSICS_HZ:g}] Hz, got {rate}")
    world.reset()
    rng = np.random.default_rng(seed)
    speed = rng.uniform(0.7, 1.3)
    home = chair_pose(*world.chair_start) @ forward_kinematics(HOME_Q)
    sc = _Script(world, rng, speed)
    grip = GRIPPER_OPEN
    if task == "pour":  # the pour demonstration starts with the bottle in the hand
        home = _pour_start(world, TASK_TARGET[task])
        sc.grip, sc.closed, grip = 0.0, True, 0.0
    elif task == "pick_cup":
        sc.plan = _pick_plan(world, seed)
        if sc.plan is not None:
            home = sc.plan.start
    if task in START_SPREAD:
        home = start_pose(task, world, seed, _pre_grasp(world, TASK_TARGET[task]))
    sc.desired.append(home)
    sc.measured.append(home)
    sc.wrench.append(np.zeros(6))
    sc.gripper.append(grip)
    sc.hold(rng.uniform(0.3, 0.8))
    obj_id = TASK_TARGET[task]
    truth = _TASK_FUNCS[task](sc, obj_id)
    n_phys = len(sc.measured)
    step = max(1, int(round(PHYSICS_HZ / rate)))
    idx = np.arange(0, n_phys, step)
    t = idx / PHYSICS_HZ
    M = np.array(sc.measured)[idx]
    # sensor noise: 1 mm, 0.5° (std)
    M = M.copy()
    M[:, :3, 3] += rng.normal(0.0, 0.001, (idx.size, 3))
    M[:, :3, :3] = (
        se3.so3_exp(rng.normal(0.0, math.radians(0.5) / math.sqrt(3), (idx.size, 3))) @ M[:, :3, :3]
    )
    W = np.array(sc.wrench)[idx] + rng.uniform(-1, 1, (idx.size, 6)) * np.r_[[3.0] * 3, [0.3] * 3]
    G = np.array(sc.gripper)[idx]
    obj2world = np.asarray(truth["obj2world"])
    demo = Demonstration(
        t=t,
        poses=M,
        wrench=W,
        gripper=G,
        objects={obj_id: obj2world},
        frame="world",
        source=Provenance(
            path="",
            topics={},
            time_base="header",
            notes=(f"sctlearn record --task {task} (seed {seed})",),
        ),
    )
    phases = []
    marks = sc.phases
    for k, (name, i0) in enumerate(marks):
        if name == "end":
            break
        i1 = marks[k + 1][1] if k + 1 < len(marks) else n_phys
        j0 = int(np.searchsorted(idx, i0))
        j1 = int(min(np.searchsorted(idx, i1), idx.size - 1))
        phases.append(
            {
                "name": name,
                "t_start": i0 / PHYSICS_HZ,
                "t_end": i1 / PHYSICS_HZ,
                "i_start": j0,
                "i_end": j1,
            }
        )
    truth = {k: v for k, v in truth.items() if k != "obj2world"}
    truth.update(
        {
            "start_world": home[:3, 3],
            "start_rpy_world": se3.euler_xyz_from_matrices(home[:3, :3]),
            "seed": int(seed),
            "speed_factor": float(speed),
            "rate_hz": float(PHYSICS_HZ / step),
            "n": int(idx.size),
            "duration_s": float(t[-1]),
            "phases": phases,
            "obj2world": obj2world,
            "spilled_ml": float(world.spilled_ml),
        }
    )
    return DemoResult(demo, truth)


def record_demonstrations(
    task: str,
    n_demos: int,
    seed: int,
    out_dir: str | Path,
    world: str | Path = "kitchen",
    rate: float = 50.0,
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Generate ``n_demos`` demonstrations and write ``DIR/<task>_NN.mcap`` + ``DIR/truth.json``.

    Demonstration ``k`` uses seed ``seed + k``. Returns the truth document.
    """
    from sctlearn.io.mcap_write import write_demonstration

    if n_demos < 1:
        raise ArgumentError(f"n_demos: need at least 1 demonstration, got {n_demos}")
    if task not in _TASK_FUNCS:
        raise ArgumentError(f"task: unknown task {task!r} (choose from {', '.join(TASKS)})")
    w = SimWorld.from_yaml(world)  # the bundled object database; load errors propagate
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc: dict[str, Any] = {
        "task": task,
        "world": Path(w.path).name,
        "seed": int(seed),
        "rate_hz": float(rate),
        "wrench_convention": "exerted by the environment on the end-effector, world frame: "
        "K*(x_measured - x_desired) - carried weight, plus uniform +-3 N noise",
        "topics": {
            "pose": "/ee_pose",
            "wrench": "/ee_wrench",
            "gripper": "/gripper/joint_states",
            "object": "/tf",
        },
        "demos": [],
    }
    for k in range(n_demos):
        res = demonstrate(task, w, seed + k, rate)
        name = f"{task}_{k:02d}.mcap"
        write_demonstration(res.demo, out / name)
        entry = {"file": name, **res.truth}
        doc["demos"].append(entry)
        if progress is not None:
            progress(k + 1)
    write_json(out / "truth.json", doc)
    return doc
