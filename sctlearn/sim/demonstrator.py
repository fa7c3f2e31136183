"""Scripted kinesthetic demonstrations with ground truth (``sctlearn record``).

A human-like demonstrator guides the hand through jittered via-points with minimum-jerk
segments (per-demo speed factor within ±30 %, random pauses), through the same quasi-static
contact physics the simulator uses, so contacts produce the impedance wrench estimate
(the wrench the environment exerts on the hand, ``K·(x_measured − x_desired)`` minus the
carried weight, :data:`~sctlearn.sim.engine.WRENCH_SIGN`) plus uniform ±3 N noise.
Recorded poses carry 1 mm / 0.5° Gaussian sensor noise. Each demonstration is written as a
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
from sctlearn.errors import ArgumentError
from sctlearn.io.atomic import write_json
from sctlearn.io.demonstration import Demonstration, Provenance
from sctlearn.sim.config import impedance_wrench
from sctlearn.sim.robot import HOME_Q, chair_pose, forward_kinematics
from sctlearn.sim.world import SimWorld

__all__ = ["TASKS", "record_demonstrations", "demonstrate", "DemoResult", "min_jerk"]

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
    pre_obj = g_obj + np.array([0.10, 0, 0]) + _jitter(rng, 0.008)
    pre = _at(H, pre_obj, R)
    mid = se3.interpolate(sc.current, pre, 0.5)
    mid[:3, 3] += _jitter(rng, 0.03)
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


def _grasp_rotation(o: Any) -> NDArray[np.float64]:
    """Hand orientation (object frame) of the object's grasp frame (object database)."""
    if "grasp_frame" in o.frames and not np.allclose(o.frames["grasp_frame"][:3, :3], np.eye(3)):
        return o.frames["grasp_frame"][:3, :3]
    if o.kind == "graspable":  # side grasp from the user, z = approach along +X
        return _rot(np.array([1.0, 0, 0]), np.array([0, 0, 1.0]))
    return _rot(np.array([-1.0, 0, 0]), np.array([0, 0, 1.0]))


def _task_pick_cup(sc: _Script, obj_id: str) -> dict[str, Any]:
    o = sc.world.get(obj_id)
    H = o.base
    rng = sc.rng
    R = H[:3, :3] @ _grasp_rotation(o)
    g = (H @ o.grasp2obj())[:3, 3]
    sc.phase("approach")
    pre = se3.make_pose(R, g - 0.12 * R[:, 2] + _jitter(rng, 0.008))
    sc.move(pre)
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
    return {
        "object": obj_id,
        "obj2world": H,
        "approach": {"pre_grasp_world": pre[:3, 3], "grasp_world": g},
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
