"""One trial in shared control (skill + simulated user) or in direct control (no skill)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import DataError
from sctlearn.sim.engine import EdanSim
from sctlearn.sim.results import TrialResult
from sctlearn.sim.shared_user import _shared_intention
from sctlearn.sim.tasks import DT, USER_UPDATE, TaskContext
from sctlearn.sim.users import DirectUser, UserModel
from sctlearn.sim.world import SimWorld

__all__ = ["shared_trial", "direct_trial"]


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


def shared_trial(sk, wm, sim, b, task, iface: UserModel, tseed: int, max_time, rec) -> TrialResult:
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
    ctx = TaskContext(sim, b, task, target if target != grasped else None, grasped, start_pose)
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
    ok, outcome = ctx.task.success(ctx, done)
    ok = ok and not safety_mode
    outcome["safety_mode"] = safety_mode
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


def direct_trial(sk, sim, b, task, user: DirectUser, tseed: int, max_time, rec) -> TrialResult:
    sim.reset(tseed)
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
    return _trial_result(sim, tseed, ok, t, visited, outcome, user.mode_switches)
