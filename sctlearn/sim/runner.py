"""Trials of a skill (shared control) or of its task in direct control (``sctlearn run``).

Shared control (thesis Fig. 3.2): each 30 Hz cycle the simulated user turns the task
intention into a command, the SCT runtime (:class:`sctlearn.sct.SkillInstance`) turns it into
``E_SCT``, and :class:`~sctlearn.sim.engine.EdanSim` runs the 1 kHz interpolator, the
whole-body controller and the world.

The simulated user knows the skill's state (the GUI shows it, §3.3.2) and, like a trained
user, how its command axes move the hand: each cycle it probes the active state's pipeline
(map → constrain, §4.5) with the three unit commands and picks the command that best advances
the first forward transition of the state — towards the frame of a distance predicate, into
the contact of a wrench predicate, or along the task intention (pull the drawer, tilt the
bottle, …) before a trigger predicate, pressing the trigger once the intention is met.

Direct control (the baseline, §3.4.4): the same user without a skill, one mode (translation /
rotation / gripper) at a time with a 1–2 s cost per switch, integrating velocity with eq. 3.8.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import ArgumentError, DataError, SctlearnError, WorldError
from sctlearn.sim.engine import EdanSim
from sctlearn.sim.users import USER_MODELS, DirectUser, UserModel, make_user
from sctlearn.sim.world import SimWorld, resolve_world

__all__ = [
    "TrialResult",
    "RunReport",
    "run_trials",
    "TASK_INTENTIONS",
    "DIRECT_TASKS",
    "Recorder",
]

log = logging.getLogger(__name__)

DT = 1.0 / 30.0
#: The simulated user re-plans its command every USER_UPDATE SCT cycles (≈ 10 Hz).
USER_UPDATE = 3
#: Requested volume (ml) of the pour intention.
POUR_ML = 150.0


@dataclass
class TrialResult:
    """Outcome of one trial (the per-trial object of ``sctlearn run --json``)."""

    trial: int
    seed: int
    success: bool
    time_s: float
    spill_ml: float
    max_force_n: float
    safety_stops: int
    mode_switches: int
    states_visited: list[str]
    outcome: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunReport:
    """All trials of one ``sctlearn run``."""

    skill: str
    world: str
    user: str
    control: str
    trials: list[TrialResult]

    @property
    def success_rate(self) -> float:
        return float(np.mean([t.success for t in self.trials])) if self.trials else 0.0

    @property
    def median_time_s(self) -> float | None:
        ok = [t.time_s for t in self.trials if t.success]
        return float(np.median(ok)) if ok else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "skill": self.skill,
            "world": self.world,
            "user": self.user,
            "control": self.control,
            "trials": [asdict(t) for t in self.trials],
            "success_rate": self.success_rate,
            "median_time_s": self.median_time_s,
        }


# ---------------------------------------------------------------------- task intentions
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


def _success(ctx: _Ctx, done: bool) -> tuple[bool, dict[str, Any]]:
    """SPEC "Task success" for the known tasks; reaching ``exit`` otherwise."""
    w = ctx.sim.world
    t = ctx.task
    out: dict[str, Any] = {"reached_exit": bool(done)}
    ok = bool(done)
    if t == "open_drawer" and ctx.target:
        q = w.get(ctx.target).q
        out["drawer_opening_m"] = q
        ok = q >= 0.25
    elif t == "open_cabinet" and ctx.target:
        q = w.get(ctx.target).q
        out["door_angle_deg"] = math.degrees(q)
        ok = q >= math.radians(60)
    elif t == "pour" and ctx.grasped:
        rec = _receiver_of(ctx)
        got = rec.received_ml if rec is not None else 0.0
        tilt = w.get(ctx.grasped).tilt()
        out.update(poured_ml=got, upright=tilt < math.radians(15))
        ok = got >= 0.9 * POUR_ML and w.spilled_ml == 0.0 and tilt < math.radians(15)
    elif t == "pick" and ctx.target:
        o = w.get(ctx.target)
        lifted = float(o.pose()[2, 3] - ctx.start_pose[ctx.target][2, 3])
        out["lifted_m"] = lifted
        ok = lifted >= 0.05 and w.attached == ctx.target
    elif t == "release" and ctx.grasped:
        o = w.get(ctx.grasped)
        bottom = w._lowest_point(o.pose(), o)
        on = w.attached is None and abs(bottom[2] - w.support_height(bottom)) < 0.01
        out.update(upright=o.tilt() < math.radians(10), on_surface=bool(on))
        ok = bool(on and o.tilt() < math.radians(10) and w.support_height(bottom) > 0)
    elif t == "drink" and ctx.grasped and ctx.drink_point is not None:
        out.update(rim_to_mouth_m=ctx.min_rim, max_tilt_deg=math.degrees(ctx.max_tilt))
        ok = bool(done) and ctx.min_rim < 0.03 and ctx.max_tilt < math.radians(20)
    return bool(ok), out


TASK_INTENTIONS = ("open_drawer", "open_cabinet", "pick", "pour", "release", "drink")
DIRECT_TASKS = ("open_drawer", "pour")


# ---------------------------------------------------------------------- shared-control user
def _forward_transition(inst: Any, visited: list[str]) -> Any:
    trs = list(inst.transitions)
    if not trs:
        return None
    for tr in trs:
        if tr.to == "exit" or tr.to not in visited:
            return tr
    return trs[0]


def _closes_fingers(inst: Any, state: str) -> bool:
    """True when entering ``state`` closes the hand (its EE config is not an open one)."""
    if state == "exit":
        return False
    try:
        _, cfg = inst.state_ee_config(state)
    except SctlearnError:  # unknown state: no hint
        return False
    fingers = cfg.get("fingers")
    return fingers is not None and "open" not in str(fingers)


def _probe(inst: Any, fn: Callable[[NDArray], float], excess: float) -> NDArray[np.float64]:
    """Command that decreases ``fn`` fastest through the state's pipeline (central probes)."""
    H0 = inst.ee_target
    grad = np.empty(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1.0
        grad[i] = 0.5 * (fn(inst.preview(e, H0, DT)) - fn(inst.preview(-e, H0, DT)))
    gn = float(np.linalg.norm(grad))
    if gn < 1e-9:
        return np.zeros(3)
    u = -grad / gn * min(1.0, excess / gn)  # slow down near the goal (a precise user)
    return np.clip(u / max(1.0, float(np.abs(u).max())), -1.0, 1.0)


def _shared_intention(inst: Any, ctx: _Ctx, visited: list[str], wrench: NDArray) -> tuple:
    """Ideal command ``u*`` and trigger wish for the active state (probing the pipeline)."""
    tr = _forward_transition(inst, visited)
    H0 = inst.ee_target
    objectives: list[tuple[Callable[[NDArray], float], float]] = []
    want_trigger = False
    task_obj, met = _intention(ctx)
    state = inst.state
    if ctx.task == "pour" and ctx.phase == "go" and "pour" in state and task_obj is not None:
        excess = task_obj(H0)
        if excess > 0.02:  # keep the stream going until the requested volume is in
            objectives.append((task_obj, excess))
        else:
            return np.zeros(3), False
    elif tr is not None:
        for p in tr.predicates:
            if p.kind == "trigger":
                if _closes_fingers(inst, tr.to) and ctx.target and ctx.sim.world.attached is None:
                    # grasp on trigger: first bring the hand to the target's grasp frame
                    g = ctx.sim.world.get(ctx.target)
                    G = g.pose() @ g.grasp2obj()
                    d = float(np.linalg.norm(H0[:3, 3] - G[:3, 3]))
                    want_trigger = d < 0.01
                    if not want_trigger:
                        objectives.append(
                            (lambda H, G=G: float(np.linalg.norm(H[:3, 3] - G[:3, 3])), d - 0.004)
                        )
                    continue
                want_trigger = met
                if not met and task_obj is not None:
                    objectives.append((task_obj, 10.0))
            elif p.kind == "distance":
                lo, hi = p.range

                def f(H: NDArray, p: Any = p) -> float:
                    return inst.predicate_value(p, H, wrench)

                if math.isfinite(lo):
                    excess = f(H0) - 0.4 * lo
                    if excess > 0:
                        objectives.append((f, excess))
                elif math.isfinite(hi):
                    objectives.append((lambda H, f=f: -f(H), 10.0))
            elif p.kind == "wrench":
                lo, hi = p.range
                R = np.eye(3)
                if p.wrench_frame is not None:
                    R = inst.frame_pose(p.wrench_frame, H0)[:3, :3]
                d = R @ np.asarray(p.weights[:3], float)
                sgn = 1.0 if math.isfinite(hi) else -1.0  # env force along +d ⇒ push along −d
                objectives.append(
                    (lambda H, d=d, s=sgn: s * float((H[:3, 3] - H0[:3, 3]) @ d), 10.0)
                )
    elif task_obj is not None and not met:
        objectives.append((task_obj, 10.0))
    if not objectives:
        return np.zeros(3), want_trigger
    u = _probe(inst, *objectives[0])
    if not np.any(u) and objectives[0][1] >= 10.0:
        u = np.array([0.0, 0.0, 1.0])  # no local gradient (e.g. move away): lift the hand
    return u, want_trigger


# ---------------------------------------------------------------------- recording
class Recorder:
    """Collects per-cycle samples of a run and writes them as one ROS 2 MCAP."""

    JOINTS = [f"edan_joint_{i}" for i in range(8)]

    def __init__(self) -> None:
        self.t: list[float] = []
        self.sct: list[NDArray] = []
        self.frame: list[NDArray] = []
        self.measured: list[NDArray] = []
        self.wrench: list[NDArray] = []
        self.q: list[NDArray] = []
        self.chair: list[NDArray] = []
        self.states: list[tuple[float, str]] = []
        self.objects: dict[str, list[NDArray]] = {}
        self.t_offset = 0.0

    def add(self, t: float, sim: EdanSim, ee_sct: NDArray, state: str | None) -> None:
        tt = self.t_offset + t
        st = sim.status
        self.t.append(tt)
        self.sct.append(ee_sct)
        self.frame.append(st.ee_frame)
        self.measured.append(st.ee_measured)
        self.wrench.append(st.wrench)
        self.q.append(st.q)
        self.chair.append(sim.ctrl.chair2world())
        if state is not None and (not self.states or self.states[-1][1] != state):
            self.states.append((tt, state))
        for oid, o in sim.world.objects.items():
            self.objects.setdefault(oid, []).append(o.pose().copy())

    def write(self, path: str | Path, world: SimWorld) -> Path:
        from sctlearn.io.mcap_write import Ros2McapWriter

        t = np.asarray(self.t)
        if t.size == 0:
            raise ArgumentError("--record: nothing to record")
        with Ros2McapWriter(path) as w:
            # the measured pose is the one PoseStamped topic (what `sctlearn info` picks); the
            # desired (E_SCT) and interpolated (E_FRAME) poses go on /tf as frames
            w.write_pose("/ee_pose", t, np.array(self.measured), "world")
            w.write_tf(t, "world", "sct_target", np.array(self.sct))
            w.write_tf(t, "world", "ee_frame", np.array(self.frame))
            w.write_wrench("/ee_wrench", t, np.array(self.wrench), "world")
            w.write_joint_state("/joint_states", t, self.JOINTS, np.array(self.q))
            for ts, s in self.states:
                w.write_string("/sct/state", ts, s)
            w.write_tf(t, "world", "wheelchair", np.array(self.chair))
            for oid, P in self.objects.items():
                w.write_tf(t, "world", oid, np.array(P))
            for k in range(0, t.size, 6):  # 5 Hz scene
                w.write_protobuf(
                    "/scene",
                    float(t[k]),
                    _scene(world, {o: P[k] for o, P in self.objects.items()}, float(t[k])),
                )
        return Path(path)


def _scene(world: SimWorld, poses: dict[str, NDArray], t: float) -> Any:
    from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
    from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    upd = SceneUpdate()
    for oid, H in poses.items():
        o = world.objects[oid]
        ent = SceneEntity()
        ent.frame_id = "world"
        ent.id = oid
        ent.timestamp.FromNanoseconds(int(round(t * 1e9)))
        cube = CubePrimitive()
        if o.kind == "fixed":
            sx, sy, _ = o.params["size"]
            top = float(o.params["top"])
            center = H @ se3.make_pose(np.eye(3), [0, 0, top - 0.015])
            size = (sx, sy, 0.03)
            rgba = (0.6, 0.5, 0.4, 1.0)
        elif o.kind == "graspable":
            h = float(o.params.get("height", 0.1))
            r = float(o.params.get("opening_radius", 0.03)) * 2
            center = H @ se3.make_pose(np.eye(3), [0, 0, h / 2])
            size = (r, r, h)
            rgba = (0.8, 0.1, 0.1, 1.0)
        else:
            lo, hi = (np.asarray(x, float) for x in o.params["footprint"])
            center = H @ se3.make_pose(np.eye(3), 0.5 * (lo + hi))
            size = tuple(hi - lo)
            rgba = (0.3, 0.5, 0.8, 0.8)
        p, q = se3.pq_from_poses(center)
        cube.pose.position.x, cube.pose.position.y, cube.pose.position.z = map(float, p)
        (
            cube.pose.orientation.x,
            cube.pose.orientation.y,
            cube.pose.orientation.z,
            cube.pose.orientation.w,
        ) = map(float, q)
        cube.size.x, cube.size.y, cube.size.z = map(float, size)
        cube.color.r, cube.color.g, cube.color.b, cube.color.a = rgba
        ent.cubes.append(cube)
        upd.entities.append(ent)
    return upd


# ---------------------------------------------------------------------- setup
def _auto_bind(skill: Any, wm: Any, given: dict[str, str]) -> dict[str, str]:
    """Bind unbound entities to world instances of their class.

    Held (``attached``) entities are bound first and prefer classes that list the skill (a
    bottle for ``pour``); the other entities of such a skill prefer classes that do not (the
    mug poured into); entities of skills without held entities prefer classes listing the skill.
    """
    out = dict(given)
    used = set(out.values())
    has_attached = any(es.attached for es in skill.entities.values())
    order = sorted(skill.entities.items(), key=lambda kv: not kv[1].attached)
    for en, es in order:
        if en in out:
            continue
        cands = [i for i in wm.instances.values() if es.cls is None or i.cls.is_a(es.cls)]
        free = [c for c in cands if c.id not in used]
        if not free:
            raise WorldError(
                f"entity {en!r} of skill {skill.name!r} (class {es.cls}): no free instance in "
                f"the world (instances: {', '.join(sorted(wm.instances))})"
            )
        lists = [c for c in free if skill.name in c.cls.skills]
        others = [c for c in free if skill.name not in c.cls.skills]
        prefer = lists if (es.attached or not has_attached) else others
        pick = (prefer or free)[0]
        out[en] = pick.id
        used.add(pick.id)
    return out


def _hold_start(sim: EdanSim, oid: str, lift: float = 0.08) -> NDArray[np.float64]:
    """Put object ``oid`` in the hand, lifted ``lift`` m from its place; returns ``ee2world``."""
    w = sim.world
    o = w.get(oid)
    H = o.pose().copy()
    H[2, 3] += lift
    ee = H @ o.grasp2obj()
    sim.place(ee)
    o.pose_ = H
    sim.fingers_closed = True
    w.set_fingers(True, ee, radius=0.05)
    return ee


def _prepare(skill: str | Path, world: str | Path, bindings: dict[str, str] | None) -> tuple:
    from sctlearn.sct import ObjectDatabase, WorldModel, load_skill

    odb = ObjectDatabase.load()
    wpath = resolve_world(world)
    wm = WorldModel.from_yaml(wpath, odb)
    sk = load_skill(skill, odb)
    for en, iid in (bindings or {}).items():
        if en not in sk.entities:
            raise WorldError(
                f"--bind {en}={iid}: skill {sk.name!r} has no entity {en!r} "
                f"(entities: {', '.join(sk.entities) or 'none'})"
            )
        if iid not in wm.instances:
            raise WorldError(
                f"--bind {en}={iid}: unknown world object {iid!r} for entity {en!r} in {wpath} "
                f"(objects: {', '.join(sorted(wm.instances))})"
            )
    b = _auto_bind(sk, wm, bindings or {})
    sw = SimWorld.from_yaml(wpath, odb)
    return sk, wm, sw, b, wpath


def run_trials(
    skill: str | Path,
    world: str | Path = "kitchen",
    user: str = "spacemouse",
    trials: int = 1,
    seed: int = 0,
    control: str | None = None,
    bindings: dict[str, str] | None = None,
    max_time: float = 120.0,
    record: str | Path | None = None,
    controller_hz: float = 30.0,
    progress: Callable[[int], None] | None = None,
    notice_force: float = 20.0,
) -> RunReport:
    """Run ``trials`` seeded trials of ``skill`` in ``world`` with a simulated user.

    Parameters
    ----------
    skill : str or Path
        Skill file or library skill name.
    world : str or Path
        World file or library world name.
    user : {"spacemouse", "emg", "direct"}
        Interface model; ``direct`` is the spacemouse user in direct control (no skill).
    trials : int
        Number of trials (≥ 1); trial ``k`` uses seed ``[seed, k]``.
    control : {"shared", "direct"}, optional
        Overrides the control scheme (``direct`` with ``user="emg"`` is the EMG baseline).
    bindings : dict, optional
        Entity → world object id; unbound entities are bound to the first free instance of
        their class.
    max_time : float
        Trial time limit, s (a trial that has not finished fails).
    record : path, optional
        Write all trials (back to back) as one ROS 2 MCAP.
    controller_hz : float
        Whole-body controller rate (30 … 1000 Hz).
    notice_force : float
        Direct control: lateral force (N) at which the user notices a sideways strain and
        steers against it (:class:`~sctlearn.sim.users.DirectUser`); ``inf``: never.

    Raises
    ------
    ArgumentError
        ``trials < 1``, unknown user, direct control for a task without a baseline.
    WorldError, SkillError, FrameError
        Unknown objects or entities, frames the bound objects lack (named in the message).
    """
    if trials < 1:
        raise ArgumentError(f"--trials: need at least 1 trial, got {trials}")
    if user not in USER_MODELS:
        raise ArgumentError(
            f"--user: unknown user model {user!r} (choose from {', '.join(USER_MODELS)})"
        )
    control = control or ("direct" if user == "direct" else "shared")
    if control not in ("shared", "direct"):
        raise ArgumentError(f"control must be 'shared' or 'direct', got {control!r}")
    sk, wm, sw, b, wpath = _prepare(skill, world, bindings)
    from sctlearn.sct import SkillInstance

    # validate bindings and frames once, before any trial (raises WorldError naming both)
    SkillInstance(sk, wm, b, np.eye(4))
    task = _task_of(sk.name)
    if control == "direct" and task not in DIRECT_TASKS:
        raise ArgumentError(
            f"--user direct: no direct-control baseline for skill {sk.name!r} "
            f"(available for: {', '.join(DIRECT_TASKS)})"
        )
    sim = EdanSim(sw, seed=seed, controller_hz=controller_hz)
    rec = Recorder() if record is not None else None
    results = []
    for k in range(trials):
        tseed = int(np.random.SeedSequence([seed, k]).generate_state(1)[0])
        iface = make_user("spacemouse" if user == "direct" else user, tseed)
        if control == "direct":
            res = _direct_trial(
                sk,
                sim,
                b,
                task,
                DirectUser(tseed, inner=iface, notice_force=notice_force),
                tseed,
                max_time,
                rec,
            )
        else:
            res = _shared_trial(sk, wm, sim, b, task, iface, tseed, max_time, rec)
        res.trial = k
        results.append(res)
        if rec is not None:
            rec.t_offset = rec.t[-1] + 1.0 if rec.t else 0.0
        if progress is not None:
            progress(k + 1)
    if rec is not None:
        rec.write(record, sw)
    return RunReport(sk.name, str(Path(wpath).name), user, control, results)


def _drink_point(wm: Any, b: dict[str, str], w: SimWorld) -> NDArray[np.float64] | None:
    """Where the mug's rim should go: the mouth instance's ``drink_frame`` (or the mouth)."""
    for iid in b.values():
        inst = wm.instances.get(iid)
        if inst is not None and inst.cls.is_a("mouth"):
            H = inst.obj2world @ inst.cls.frames.get("drink_frame", np.eye(4))
            return H[:3, 3].copy()
    return None if w.mouth is None else w.mouth[:3, 3].copy()


def _track_drink(ctx: _Ctx, state: str) -> None:
    """Record the held object's tilt on the way (not while sipping) and the rim distance."""
    if ctx.grasped is None:
        return
    if "sip" not in state:
        ctx.max_tilt = max(ctx.max_tilt, _held_tilt(ctx))
    if ctx.drink_point is not None:
        rim = ctx.sim.world.get(ctx.grasped).opening2world()
        ctx.min_rim = min(ctx.min_rim, float(np.linalg.norm(rim - ctx.drink_point)))


def _check_target(res: Any) -> None:
    """Raise :class:`~sctlearn.errors.DataError` when the runtime's E_SCT is not finite.

    (The runtime keeps E_SCT a rigid transform itself — ``tests/sim`` checks its rotation stays
    orthonormal over a long trial — so nothing is corrected here.)
    """
    if not np.all(np.isfinite(res.ee_target)):
        raise DataError(f"skill state {res.state!r}: the SCT runtime produced a non-finite E_SCT")


def _grasped_entity(sk: Any, b: dict[str, str]) -> str | None:
    for en, es in sk.entities.items():
        if es.attached and en in b:
            return b[en]
    return None


def _shared_trial(sk, wm, sim, b, task, iface: UserModel, tseed: int, max_time, rec) -> TrialResult:
    from sctlearn.sct import RobotStatus, SkillInstance

    sim.reset(tseed)
    grasped = _grasped_entity(sk, b)
    target = b.get("target")
    start_pose = {oid: o.pose().copy() for oid, o in sim.world.objects.items()}
    for oid, H in start_pose.items():  # perception at the start of the trial
        if oid in wm.instances:
            wm.update_pose(oid, H)
    if grasped is not None:
        _hold_start(sim, grasped)
        wm.update_pose(grasped, sim.world.get(grasped).pose())
    wm.set_user2world(sim.user2world())
    inst = SkillInstance(sk, wm, b, sim.status.ee_frame, t0=0.0)
    ctx = _Ctx(sim, b, task, target if target != grasped else None, grasped, start_pose)
    ctx.drink_point = _drink_point(wm, b, sim.world)
    visited = [inst.state]
    t = 0.0
    done = False
    chair_prev = sim.ctrl.chair.copy()
    tick, last_state = 0, None
    u_star, want = np.zeros(3), False
    safety_mode = False
    while t < max_time:
        st = sim.status
        status = RobotStatus(ee_frame=st.ee_frame, ee_measured=st.ee_measured, wrench=st.wrench)
        if tick % USER_UPDATE == 0 or inst.state != last_state:  # a person updates at ~10 Hz
            u_star, want = _shared_intention(inst, ctx, visited, st.wrench)
            last_state = inst.state
        tick += 1
        u, trig = iface.command(u_star, want)
        res = inst.step(u, trig, status, DT)
        _check_target(res)
        if res.state != visited[-1]:
            visited.append(res.state)
        sim.safety_level = res.torque_safety_level
        v, w = res.velocity_limits
        sim.step_shared(res.ee_target, v_max=v, w_max=w)
        fingers = (res.ee_config_params or {}).get("fingers")
        if fingers is not None:
            sim.set_fingers("open" not in str(fingers))
        _track_drink(ctx, res.state)
        if np.any(np.abs(sim.ctrl.chair - chair_prev) > 1e-4):
            wm.set_user2world(sim.user2world())
            chair_prev = sim.ctrl.chair.copy()
        t = sim.t
        if rec is not None:
            rec.add(t, sim, res.ee_target, res.state)
        if _in_safety_mode(sim):
            safety_mode = True
            break
        if res.done:
            done = True
            break
    ok, outcome = _success(ctx, done)
    ok = ok and not safety_mode
    outcome["safety_mode"] = safety_mode
    return TrialResult(
        trial=0,
        seed=tseed,
        success=ok,
        time_s=round(t, 4),
        spill_ml=float(sim.world.spilled_ml),
        max_force_n=float(sim.max_force),
        safety_stops=int(sim.safety_stops),
        mode_switches=0,
        states_visited=visited,
        outcome=outcome,
    )


# ---------------------------------------------------------------------- direct control
def _in_safety_mode(sim: EdanSim) -> bool:
    """True when a safety stop fired while the hand holds a drawer or door handle.

    The stop puts the arm in its maximally compliant mode (§3.4.3): it cannot exert force, and
    it can only be reconfigured out of contact, so the task is lost (the thesis counts such
    direct-control drawer trials as failed, §5.1.2). Stops out of contact only make the
    desired pose yield (:meth:`~sctlearn.sim.engine.EdanSim._control`).
    """
    if not sim.status.safety_stop or sim.world.attached is None:
        return False
    return sim.world.get(sim.world.attached).kind in ("prismatic", "revolute")


def _direct_trial(sk, sim, b, task, user: DirectUser, tseed: int, max_time, rec) -> TrialResult:
    sim.reset(tseed)
    grasped = _grasped_entity(sk, b)
    target = b.get("target")
    start_pose = {oid: o.pose().copy() for oid, o in sim.world.objects.items()}
    if grasped is not None:
        _hold_start(sim, grasped)
    ctx = _Ctx(sim, b, task, target if target != grasped else None, grasped, start_pose)
    plan = _direct_plan(ctx, user)
    names = [p[0] for p in plan]
    k_trans, k_rot = 0.1, 0.5
    visited: list[str] = []
    t = 0.0
    step_i = 0
    grip_timer = 0.0
    tick, planned = 0, -1
    u_star, finished = np.zeros(3), False
    safety_mode = False
    while t < max_time and step_i < len(plan):
        kind, mode, goal_fn = plan[step_i]
        if not visited or visited[-1] != kind:
            visited.append(kind)
        ready = user.select(mode)
        # like the shared-control user, the person re-plans at ~10 Hz (and on a new sub-goal)
        if tick % USER_UPDATE == 0 or planned != step_i:
            u_star, finished = goal_fn(sim.status.ee_measured, ctx)
            planned = step_i
        tick += 1
        u, _ = user.command(u_star, False)  # through the interface (delay, noise, EMG, ...)
        vel = np.zeros(3)
        ang = np.zeros(3)
        advance = False
        if mode == "gripper":
            # the gripper acts on the interface's output: a deflection held for 0.5 s
            want_close = u_star[0] < 0
            held = ready and (u[0] < -0.5 if want_close else u[0] > 0.5)
            grip_timer = grip_timer + DT if held else 0.0
            if grip_timer >= 0.5:
                sim.set_fingers(want_close)
                grip_timer = 0.0
                advance = True
        else:
            R_user = sim.user2world()[:3, :3]
            if mode == "translation":
                vel = k_trans * (R_user @ u)
            else:
                ang = k_rot * (R_user @ u)
            advance = finished and ready
        sim.step_direct(vel, ang)
        ctx.max_tilt = max(ctx.max_tilt, _held_tilt(ctx))
        t = sim.t
        if rec is not None:
            rec.add(t, sim, sim.desired, kind)
        if _in_safety_mode(sim):
            safety_mode = True
            break
        if advance:
            step_i += 1
            if kind == "stop_flow":
                rec_o = _receiver_of(ctx)
                if rec_o is not None and rec_o.received_ml < 0.97 * POUR_ML:
                    step_i = names.index("correct")  # re-aim, then pour on
            if kind == "close" and sim.world.attached is None:
                sim.set_fingers(False)  # missed the handle: open and try again
                step_i = names.index("to_grasp")
    done = step_i >= len(plan) and not safety_mode
    ok, outcome = _success(ctx, done)
    ok = ok and not safety_mode
    outcome["safety_mode"] = safety_mode
    outcome["strain_corrections"] = user.corrections
    return TrialResult(
        trial=0,
        seed=tseed,
        success=ok,
        time_s=round(t, 4),
        spill_ml=float(sim.world.spilled_ml),
        max_force_n=float(sim.max_force),
        safety_stops=int(sim.safety_stops),
        mode_switches=int(user.mode_switches),
        states_visited=visited,
        outcome=outcome,
    )


def _toward(goal: NDArray, tol: float, slow: float = 0.03) -> Callable:
    def fn(ee: NDArray, ctx: _Ctx) -> tuple[NDArray, bool]:
        d = goal - ee[:3, 3]
        n = float(np.linalg.norm(d))
        R_user = ctx.sim.user2world()[:3, :3]
        u = R_user.T @ d / max(n, slow)
        return u, n < tol

    return fn


def _direct_plan(ctx: _Ctx, user: DirectUser) -> list[tuple[str, str, Callable]]:
    w = ctx.sim.world
    if ctx.task == "open_drawer":
        o = w.get(ctx.target)
        H = o.base
        axis = H[:3, 0]
        g = (H @ o.grasp2obj())[:3, 3]
        pre = g + 0.10 * axis
        grasp = g + np.array([0.0, 0.0, -0.004])

        def pull(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
            # pull along the drawer; the interface's direction error builds a lateral strain
            # that the user only corrects once noticed (DirectUser.strain_correction)
            R_user = c.sim.user2world()[:3, :3]
            f = c.sim.status.wrench[:3]
            fix = user.strain_correction(f - (f @ axis) * axis)
            d = axis if fix is None else (axis + fix) / math.sqrt(2.0)
            return R_user.T @ d, o.q >= 0.30

        return [
            ("to_pre_grasp", "translation", _toward(pre, 0.01)),
            ("to_grasp", "translation", _toward(grasp, 0.006, 0.02)),
            ("close", "gripper", lambda ee, c: (np.array([-1.0, 0, 0]), False)),
            ("pull", "translation", pull),
            ("open", "gripper", lambda ee, c: (np.array([1.0, 0, 0]), False)),
        ]
    # pour: bottle in the hand; spout over the receiver, tilt about the world x axis
    src = w.get(ctx.grasped)
    rec = _receiver_of(ctx)
    hgt = float(src.params.get("height", 0.2))
    theta0 = 1.9 - 1.4 * (src.fill_ml / max(src.capacity_ml, 1.0))
    top = rec.opening2world()

    def spout_after(ee: NDArray, tilt: float) -> NDArray:
        Rx = se3.so3_exp(np.array([-tilt, 0.0, 0.0]))
        obj = ee @ w.obj_in_ee
        rel = obj[:3, 3] + hgt * obj[:3, 2] - ee[:3, 3]
        return ee[:3, 3] + Rx @ rel

    def pre_position(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        # an expert pre-compensates where the spout will be after tilting
        want = top + np.array([0.0, 0.0, 0.03])
        goal = ee[:3, 3] + (want - spout_after(ee, theta0 + 0.25))
        return _toward(goal, 0.01)(ee, c)

    def tilt_to(target: float, tol: float) -> Callable:
        def fn(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
            th = src.tilt()
            R_user = c.sim.user2world()[:3, :3]
            sgn = 1.0 if target > th else -1.0
            mag = min(1.0, abs(target - th) / 0.1)
            return R_user.T @ np.array([-sgn * mag, 0.0, 0.0]), abs(target - th) < tol

        return fn

    def correct(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        obj = ee @ w.obj_in_ee
        spout = obj[:3, 3] + hgt * obj[:3, 2]
        d = top + np.array([0.0, 0.0, 0.04]) - spout  # over the centre, at least 4 cm above
        d[2] = max(d[2], 0.0)
        n = float(np.linalg.norm(d))
        R_user = c.sim.user2world()[:3, :3]
        return R_user.T @ d / max(n, 0.02), n < 0.01

    def pour_hold(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        # watch the stream: tilt further while weak, hold while it flows, ease off on a gush
        q = src.flow_rate
        step = 0.3 if q < 25.0 else (0.0 if q < 70.0 else -0.3)
        R_user = c.sim.user2world()[:3, :3]
        obj = ee @ w.obj_in_ee
        spout = obj[:3, 3] + hgt * obj[:3, 2]
        # the stream moves off the opening, or the spout sinks towards the rim
        drifted = float(np.hypot(*(top[:2] - spout[:2]))) > 0.025 or spout[2] < top[2] + 0.012
        done = rec.received_ml >= 0.97 * POUR_ML
        return R_user.T @ np.array([-step, 0.0, 0.0]), done or drifted

    def upright_axis(ee: NDArray) -> NDArray:
        z = (ee @ w.obj_in_ee)[:3, 2]
        a = np.cross(z, [0.0, 0.0, 1.0])  # rotating about it brings the bottle upright
        n = float(np.linalg.norm(a))
        return a / n if n > 1e-9 else np.zeros(3)

    def stop_flow(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        # tilt back until the stream stops, before switching modes to re-aim
        R_user = c.sim.user2world()[:3, :3]
        return R_user.T @ (0.5 * upright_axis(ee)), src.flow_rate <= 0.0

    def untilt(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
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
