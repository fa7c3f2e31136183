"""One trial in shared control (skill + simulated user) or in direct control (no skill)."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import ArgumentError, DataError
from sctlearn.sim.engine import EdanSim
from sctlearn.sim.perception import (
    PERCEPTION,
    PerceptionError,
    apply_offset,
    observe,
    perception_offsets,
)
from sctlearn.sim.results import TrialResult
from sctlearn.sim.shared_user import SharedUser
from sctlearn.sim.tasks import DT, USER_UPDATE, Task, TaskContext
from sctlearn.sim.users import DirectUser, UserModel, UserParams, sample_params
from sctlearn.sim.world import SimWorld

__all__ = [
    "shared_trial",
    "direct_trial",
    "draw_trial",
    "TrialSetup",
    "failure_reason",
    "AdaptMove",
    "ScriptedAdaptation",
    "adaptation_phase",
    "with_adapted_models",
]


def _hold_start(sim: EdanSim, oid: str, lift: float = 0.08) -> NDArray[np.float64]:
    """Put object ``oid`` in the hand, lifted ``lift`` m from its place; returns ``ee2world``."""
    w = sim.world
    o = w.get(oid)
    H = o.pose().copy()
    H[2, 3] += lift
    ee = H @ o.grasp2obj()
    sim.place(ee)
    o.pose_ = H
    sim.hold(ee)
    return ee


def _drink_point(wm: Any, b: dict[str, str], w: SimWorld) -> NDArray[np.float64] | None:
    """Where the mug's rim should go: the mouth instance's ``drink_frame`` (or the mouth)."""
    for iid in b.values():
        inst = wm.instances.get(iid)
        if inst is not None and inst.cls.is_a("mouth"):
            H = inst.obj2world @ inst.cls.frames.get("drink_frame", np.eye(4))
            return H[:3, 3].copy()
    return None if w.mouth is None else w.mouth[:3, 3].copy()


def _track_drink(ctx: TaskContext, state: str) -> None:
    """Record the held object's tilt on the way (not while sipping) and the rim distance."""
    if ctx.grasped is None:
        return
    if "sip" not in state:
        ctx.max_tilt = max(ctx.max_tilt, ctx.held_tilt())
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


def _contacts(sim: EdanSim) -> dict[str, dict[str, float]]:
    """The trial's ``hand_contacts`` and ``arm_contacts``: object id → largest force, N (2 dp)."""
    w = sim.world
    return {
        "hand_contacts": {k: round(f, 2) for k, f in w.hand_contacts.items()},
        "arm_contacts": {k: round(f, 2) for k, f in w.arm_contacts.items()},
    }


def _trial_result(
    sim: EdanSim,
    tseed: int,
    ok: bool,
    t: float,
    visited: list[str],
    outcome: dict[str, Any],
    mode_switches: int = 0,
) -> TrialResult:
    """The :class:`TrialResult` of a finished trial (``trial`` is set by the caller).

    Time is rounded to 0.1 ms; spill, peak force and safety stops are read off ``sim``.
    """
    return TrialResult(
        trial=0,
        seed=tseed,
        success=ok,
        time_s=round(t, 4),
        spill_ml=float(sim.world.spilled_ml),
        max_force_n=float(sim.max_force),
        safety_stops=int(sim.safety_stops),
        mode_switches=int(mode_switches),
        states_visited=visited,
        outcome=outcome,
    )


@dataclass(frozen=True)
class TrialSetup:
    """What one trial's seed draws: the person, the start pose, the perception error.

    Attributes
    ----------
    user : UserParams
        The person (sampled per user model, :func:`~sctlearn.sim.users.sample_params`).
    chair_offset : (3,) array
        Wheelchair start relative to the world file, ``(dx, dy, dyaw)``: ±5 cm, ±5 cm, ±3°.
    q_offset : (8,) array
        Arm start relative to the home configuration, rad (σ 0.03 per joint).
    perception : dict of str → (4, 4)
        The robot's pose error per object (:func:`~sctlearn.sim.perception.perception_offsets`).
    vision : dict of str → (3,)
        The person's own position error per object, m (σ = ``user.vision_sigma_m``).
    """

    user: UserParams
    chair_offset: NDArray[np.float64]
    q_offset: NDArray[np.float64]
    perception: dict[str, NDArray[np.float64]]
    vision: dict[str, NDArray[np.float64]]


def draw_trial(
    tseed: int,
    user: str,
    object_ids: list[str],
    perception: PerceptionError = PERCEPTION,
    bias: dict[str, NDArray[np.float64]] | None = None,
    user_overrides: dict[str, Any] | None = None,
    vary_start: bool = True,
) -> TrialSetup:
    """The :class:`TrialSetup` of seed ``tseed``.

    Parameters
    ----------
    tseed : int
    user : str
        User model name (``spacemouse``, ``emg``, ``direct``).
    object_ids : list of str
        Objects that get a perception error.
    perception : PerceptionError
        σ of the robot's pose error.
    bias : dict of str → (3,), optional
        A fixed extra position error per object (m, world), e.g. 5 cm on the pour target.
    user_overrides : dict, optional
        Fields of the sampled user parameters to replace (``{"uses_correction": False}``).
    vary_start : bool
        Draw the chair / arm start offsets (else zero).
    """
    rng = np.random.default_rng([tseed, 3])
    params = sample_params(user, rng)
    # the give-up time has its own stream, so it leaves every other draw of the seed as it was
    give_up = np.random.default_rng([tseed, 5]).uniform(*GIVE_UP_RANGE_S)
    params = replace(params, give_up_s=float(give_up))
    if user_overrides:
        params = replace(params, **user_overrides)
    chair = np.r_[rng.uniform(-0.05, 0.05, 2), math.radians(3.0) * rng.uniform(-1, 1)]
    q = rng.normal(0.0, 0.03, 8)
    if not vary_start:
        chair, q = np.zeros(3), np.zeros(8)
    offs = perception_offsets(object_ids, rng, perception)
    for oid, d in (bias or {}).items():
        if oid in offs:
            offs[oid][:3, 3] += np.asarray(d, float)
    vision = {oid: rng.normal(0.0, params.vision_sigma_m, 3) for oid in object_ids}
    return TrialSetup(params, chair, q, offs, vision)


#: Range (s) of a person's give-up time, drawn per trial (``UserParams.give_up_s``): above the
#: longest time without visible progress of the successful trials of the library skills
#: (≈ 20 s, drawer with the spacemouse), so the rule ends stuck trials without failing
#: slow ones.
GIVE_UP_RANGE_S = (30.0, 40.0)

#: A hand pressed onto a support (table) harder than this fails the trial, N.
HAND_CONTACT_FAIL_N = 15.0


@dataclass(frozen=True)
class AdaptMove:
    """One deformation of a scripted adaptation: move the directrix at phase ``at`` by ``delta``.

    Attributes
    ----------
    at : float
        Phase ŝ ∈ [0, 1] to select (with commands along the directrix, u∥).
    delta : (3,) tuple of float
        Wanted displacement of the directrix point at ``at``, m. Only its part across the
        original directrix can be pushed (the part along it would move ŝ, §7.4.2) — the
        person pushes that part until the point is within ``tolerance`` of it.
    frame : {"world", "model"}
        Frame of ``delta``: the world, or the frame the model is expressed in (the kmp
        constraint's ``reference``, e.g. the target object).
    """

    at: float
    delta: tuple[float, float, float]
    frame: str = "world"

    def __post_init__(self) -> None:
        d = np.asarray(self.delta, dtype=float)
        if not (isinstance(self.at, (int, float)) and 0.0 <= self.at <= 1.0):
            raise ArgumentError(f"adaptation: phase 'at' must be in [0, 1], got {self.at!r}")
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise ArgumentError(f"adaptation: delta must be 3 finite numbers, got {self.delta!r}")
        if self.frame not in ("world", "model"):
            raise ArgumentError(f"adaptation: frame must be world or model, got {self.frame!r}")


@dataclass(frozen=True)
class ScriptedAdaptation:
    """A simulated person's adaptation of a ``kmp`` constraint inside a trial (§7.3.2, §7.4.2).

    At the start of the trial (before any task motion) the person enters adaptation mode with
    the trigger (a long press, in a state whose ``adaptation`` key says
    ``trigger: long_press``; otherwise through
    :meth:`~sctlearn.sct.SkillInstance.start_adaptation`), selects ŝ and pushes the directrix
    for each :class:`AdaptMove` (commands through the person's interface, so its delay and
    noise apply; the person watches the cylinder — the session's adapted mean — as in the
    thesis' RViz view), leaves the mode the same way (the adapted model is written as a new
    file) and goes on with the task with the adapted model.

    Attributes
    ----------
    moves : tuple of AdaptMove
        Applied in order to the first ``kmp`` constraint of the skill's start state.
    every_trial : bool
        False (default, the thesis protocol): only the first trial adapts, and every later trial
        runs the skill with the model file it wrote. True: each trial adapts the original
        model afresh (each writes its own ``.adapted-<n>`` file).
    tolerance : float
        How close (m) the pushed point must come to the wanted displacement.
    max_time : float
        Time limit of the adaptation phase, s (it then ends where it is).
    """

    moves: tuple[AdaptMove, ...]
    every_trial: bool = False
    tolerance: float = 0.005
    max_time: float = 60.0


def _kmp_reference(sk: Any, state: str) -> tuple[str | None, str]:
    """``reference`` (None: world) and model file of the first ``kmp`` constraint of ``state``."""
    for c in sk.states[state].active_constraints:
        if c.kind == "kmp":
            return c.reference, c.model_file
    raise DataError(f"adaptation: state {state!r} of skill {sk.name!r} has no kmp constraint")


def adaptation_phase(
    inst: Any,
    sim: EdanSim,
    iface: UserModel,
    script: ScriptedAdaptation,
    rec: Any = None,
) -> dict[str, Any]:
    """Run a :class:`ScriptedAdaptation` on a running ``inst`` (its trial's first steps).

    The person, at ~10 Hz: holds the trigger until the mode is on (a long press), then per
    move commands along the original directrix towards ``at`` (u∥ only: the model is not
    changed) and across it towards the wanted point (u⊥, slowing down over the last
    ``k_trans · 0.5 s``), then holds the trigger until the mode is off. Each 30 Hz cycle the
    interface's output goes to ``inst.step`` and the hand follows the E_SCT the runtime gives
    (the adapted directrix point at ŝ).

    Returns
    -------
    dict
        ``{"model": file the skill now uses, "written": bool, "updates": int,
        "original": the model file adapted, "state": str, "time_s": float,
        "entered_by": "trigger"|"api"|None, "moves": [{"at", "s_hat", "error_mm", "along_mm"},
        ...], "hand_contacts": {...}}`` — ``entered_by`` is None when the person never got
        into the mode within ``max_time`` (an interface whose trigger cannot be held for a
        long press: the EMG decoder gives pulses); ``hand_contacts`` are the contacts of the
        phase itself (they do not fail the trial, see :func:`shared_trial`).
    """
    from sctlearn.sct import RobotStatus
    from sctlearn.sct.adaptation import AdaptationEnd

    state = inst.state
    ref, original = _kmp_reference(inst.skill, state)
    spec = inst.skill.states[state].adaptation
    by_trigger = spec is not None and spec.trigger == "long_press"
    t0, tick = sim.t, 0
    u_star, want = np.zeros(3), False
    stage, k = "enter", 0
    moves: list[dict[str, Any]] = []
    goal: NDArray[np.float64] | None = None
    end = {"model": original, "written": False, "updates": 0}
    contacts_before = dict(sim.world.hand_contacts)
    k_trans = float(inst.skill.parameters.get("k_trans", 0.08))
    entered = False
    if not by_trigger:
        inst.start_adaptation()
        stage, entered = "select", True
    while sim.t - t0 < script.max_time and stage != "done":
        if tick % USER_UPDATE == 0:
            a = inst.adaptation
            R_u = sim.user2world()[:3, :3]
            Ref = None if ref is None else inst.ctx.pose(ref, inst.H)
            to_world = np.eye(3) if Ref is None else Ref[:3, :3]
            u_star, want = np.zeros(3), False
            if stage == "enter":
                want = not inst.adapting
                if inst.adapting:
                    stage, entered = "release", True
            elif stage == "release":
                if not want:
                    stage = "select"
            if stage == "select" and a is not None:
                mv = script.moves[k]
                t_loc = a.tangent(a.s_hat)
                speed = float(np.linalg.norm(t_loc))
                ds = mv.at - a.s_hat
                if abs(ds) < 0.005 or speed == 0:
                    p0 = a.model.predict_mean([a.s_hat])[0]
                    d = np.asarray(mv.delta, float)
                    d_loc = d if mv.frame == "model" else to_world.T @ d
                    goal = p0 + d_loc
                    stage = "push"
                else:
                    gain = min(1.0, abs(ds) * speed / max(k_trans * 0.5, 1e-9))
                    u_star = R_u.T @ (to_world @ (np.sign(ds) * t_loc / speed)) * gain
            if stage == "push" and a is not None and goal is not None:
                t_loc = a.tangent(a.s_hat)
                t_hat = t_loc / max(float(np.linalg.norm(t_loc)), 1e-12)
                rem = goal - a.model.predict_mean([a.s_hat])[0]
                across = rem - (rem @ t_hat) * t_hat
                n = float(np.linalg.norm(across))
                if n < script.tolerance:
                    moves.append(
                        {
                            "at": script.moves[k].at,
                            "s_hat": round(a.s_hat, 4),
                            "error_mm": round(1000.0 * n, 1),
                            "along_mm": round(1000.0 * float(rem @ t_hat), 1),
                        }
                    )
                    k += 1
                    goal = None
                    stage = "select" if k < len(script.moves) else "leave"
                else:
                    gain = min(1.0, n / max(k_trans * 0.5, 1e-9))
                    u_star = R_u.T @ (to_world @ (across / n)) * gain
            if stage == "leave":
                if by_trigger:
                    want = inst.adapting
                    if not inst.adapting:
                        stage = "done"
                else:
                    stage = "done"
        tick += 1
        if stage == "done":
            break
        u, trig = iface.command(u_star, want)
        st = sim.status
        status = RobotStatus(ee_frame=st.ee_frame, ee_measured=st.ee_measured, wrench=st.wrench)
        res = inst.step(u, trig, status, DT)
        for e in res.events:
            if isinstance(e, AdaptationEnd):
                end = {"model": e.model, "written": e.written, "updates": e.n_updates}
        v, w = res.velocity_limits
        k_trans = float(v)
        sim.step_shared(res.ee_target, v_max=v, w_max=w)
        if rec is not None:
            rec.add(sim.t, sim, res.ee_target, res.state)
    if inst.adapting:  # the time limit, or the mode entered through the API: leave it
        a = inst.adaptation
        n_up = a.n_steps
        path = inst.stop_adaptation()
        end = {"model": path, "written": n_up > 0, "updates": n_up}
    phase_contacts = {
        oid: round(f, 2)
        for oid, f in sim.world.hand_contacts.items()
        if f > contacts_before.get(oid, 0.0)
    }
    return {
        **end,
        "original": original,
        "state": state,
        "time_s": round(sim.t - t0, 3),
        "entered_by": ("trigger" if by_trigger else "api") if entered else None,
        "moves": moves,
        "hand_contacts": phase_contacts,
    }


def with_adapted_models(sk: Any, models: dict[str, str]) -> Any:
    """A copy of skill ``sk`` whose ``kmp`` constraints and KMP input mappings name the adapted
    files of ``models`` (resolved original path → new file,
    :attr:`~sctlearn.sct.SkillInstance.adapted_models`) instead of the originals."""
    if not models:
        return sk

    def new(path: str) -> str:
        return models.get(str(Path(path).resolve()), path)

    states = {}
    for name, st in sk.states.items():
        cons = tuple(
            replace(c, model_file=new(c.model_file)) if c.kind == "kmp" else c
            for c in st.active_constraints
        )
        maps = st.input_mapping
        if maps is not None:
            maps = tuple(
                replace(m, kmp=replace(m.kmp, model_file=new(m.kmp.model_file))) if m.kmp else m
                for m in maps
            )
        states[name] = replace(st, active_constraints=cons, input_mapping=maps)
    out = copy.copy(sk)
    out.states = states
    return out


def failure_reason(
    ok: bool, outcome: dict[str, Any], sim: EdanSim, done: bool, memory: dict[str, Any]
) -> str | None:
    """Why a trial failed (None when it succeeded): the first of ``safety_stop``,
    ``hand_contact:<id>``, ``spilled``, ``missed_grasp``, ``gave_up``, ``timeout``,
    ``task_not_achieved``."""
    if ok:
        return None
    if outcome.get("safety_mode"):
        return "safety_stop"
    hard = [k for k, f in sim.world.hand_contacts.items() if f > HAND_CONTACT_FAIL_N]
    if hard:
        return f"hand_contact:{sorted(hard)[0]}"
    if sim.world.spilled_ml > 0:
        return "spilled"
    if memory.get("missed"):
        return "missed_grasp"
    if outcome.get("gave_up"):
        return "gave_up"
    if not done:
        return "timeout"
    return "task_not_achieved"


def shared_trial(
    sk: Any,
    wm: Any,
    sim: EdanSim,
    b: dict[str, str],
    task: Task,
    iface: UserModel,
    tseed: int,
    max_time: float,
    rec: Any = None,
    setup: TrialSetup | None = None,
    adapt: ScriptedAdaptation | None = None,
) -> TrialResult:
    """One trial of skill ``sk`` in shared control with a simulated person.

    The world model ``wm`` (what the skill sees) gets the perceived object poses of
    ``setup`` (true pose with the perception error); the physics keeps the true ones. The
    person (:class:`~sctlearn.sim.shared_user.SharedUser`) sees the hand and the real scene
    with their own error, never the skill's internals. Without ``setup`` the trial is the
    nominal one (reference user, no start offsets, no perception error).

    With ``adapt`` the trial begins with that adaptation phase (:func:`adaptation_phase`) and
    goes on with the task with the adapted model; ``outcome["adaptation"]`` reports the phase
    (file written, updates, time, per-move error, its own hand contacts). Contacts during the
    phase are reported there and do not fail the trial: the task is judged from the end of the
    phase on (in the thesis the adapted skill was reloaded and then executed, §7.4.2).
    """
    from sctlearn.sct import RobotStatus, SkillInstance

    ids = [oid for oid in sim.world.objects if oid in wm.instances]
    if setup is None:
        setup = TrialSetup(iface.params, np.zeros(3), np.zeros(8), {}, {})
    sim.reset(tseed, setup.chair_offset, setup.q_offset)
    grasped = _grasped_entity(sk, b)
    target = b.get("target")
    start_pose = {oid: o.pose().copy() for oid, o in sim.world.objects.items()}
    for oid in ids:  # the robot's perception at the start of the trial
        off = setup.perception.get(oid)
        H = start_pose[oid] if off is None else apply_offset(start_pose[oid], off)
        wm.update_pose(oid, H)
    if grasped is not None:
        _hold_start(sim, grasped)
        wm.update_pose(grasped, sim.world.get(grasped).pose())  # held: known from the hand
    wm.set_user2world(sim.user2world())
    inst = SkillInstance(sk, wm, b, sim.status.ee_frame, t0=0.0)
    ctx = TaskContext(sim, b, task, target if target != grasped else None, grasped, start_pose)
    ctx.drink_point = _drink_point(wm, b, sim.world)
    k_trans = float(sk.parameters.get("k_trans", 0.08))
    person = SharedUser(task, ctx, setup.user, tseed, k_trans=k_trans, dt=USER_UPDATE * DT)
    visited = [inst.state]
    adapt_info: dict[str, Any] | None = None
    if adapt is not None:
        adapt_info = adaptation_phase(inst, sim, iface, adapt, rec)
        sim.world.hand_contacts = {}
    t = sim.t
    done = False
    chair_prev = sim.ctrl.chair.copy()
    tick = 0
    u_star, want = np.zeros(3), False
    safety_mode = False
    corrections = 0
    while t < max_time:
        st = sim.status
        status = RobotStatus(ee_frame=st.ee_frame, ee_measured=st.ee_measured, wrench=st.wrench)
        if tick % USER_UPDATE == 0:  # a person updates at ~10 Hz
            u_star, want, corr = person.update(observe(sim, setup.vision))
            if corr == "start" and inst.skill.correction is not None:
                inst.start_correction()
                corrections += 1
            elif corr == "stop":
                inst.stop_correction()
        tick += 1
        u, trig = iface.command(u_star, want)
        res = inst.step(u, trig, status, DT)
        _check_target(res)
        if res.state != visited[-1]:
            visited.append(res.state)
        sim.safety_level = res.torque_safety_level
        sim.set_impedance(res.parameters)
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
        if person.gave_up:
            break
    ok, outcome = ctx.task.success(ctx, done)
    outcome["safety_mode"] = safety_mode
    outcome["gave_up"] = bool(person.gave_up and not done)
    outcome["longest_stall_s"] = round(person.longest_stall_s, 2)
    hard = any(f > HAND_CONTACT_FAIL_N for f in sim.world.hand_contacts.values())
    ok = ok and not safety_mode and not hard
    outcome.update(_contacts(sim))
    outcome["target_corrections"] = corrections
    outcome["explorations"] = person.explorations
    if adapt_info is not None:
        outcome["adaptation"] = adapt_info
    outcome["failure"] = failure_reason(ok, outcome, sim, done, ctx.memory)
    return _trial_result(sim, tseed, ok, t, visited, outcome)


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


def direct_trial(
    sk: Any,
    sim: EdanSim,
    b: dict[str, str],
    task: Task,
    user: DirectUser,
    tseed: int,
    max_time: float,
    rec: Any = None,
    setup: TrialSetup | None = None,
) -> TrialResult:
    """One trial of the skill's task in direct control (no skill; the baseline, §3.4.4).

    The person sees the real scene; ``setup`` varies the start pose (the perception error
    does not matter: nothing uses the world model).
    """
    if setup is None:
        sim.reset(tseed)
    else:
        sim.reset(tseed, setup.chair_offset, setup.q_offset)
    grasped = _grasped_entity(sk, b)
    target = b.get("target")
    start_pose = {oid: o.pose().copy() for oid, o in sim.world.objects.items()}
    if grasped is not None:
        _hold_start(sim, grasped)
    ctx = TaskContext(sim, b, task, target if target != grasped else None, grasped, start_pose)
    plan = task.direct_plan(ctx, user)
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
        ctx.max_tilt = max(ctx.max_tilt, ctx.held_tilt())
        t = sim.t
        if rec is not None:
            rec.add(t, sim, sim.desired, kind)
        if _in_safety_mode(sim):
            safety_mode = True
            break
        if advance:
            step_i += 1
            if kind == "stop_flow" and task.needs_more(ctx):
                step_i = names.index("correct")  # re-aim, then pour on
            if kind == "close" and sim.world.attached is None:
                sim.set_fingers(False)  # missed the handle: open and try again
                step_i = names.index("to_grasp")
    done = step_i >= len(plan) and not safety_mode
    ok, outcome = ctx.task.success(ctx, done)
    ok = ok and not safety_mode
    outcome["safety_mode"] = safety_mode
    outcome["strain_corrections"] = user.corrections
    outcome.update(_contacts(sim))
    outcome["failure"] = failure_reason(ok, outcome, sim, done, ctx.memory)
    return _trial_result(sim, tseed, ok, t, visited, outcome, user.mode_switches)
