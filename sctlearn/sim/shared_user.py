"""The simulated user in shared control: probing the active state's pipeline.

Each update the user probes the state's pipeline (map → constrain, §4.5) with the three unit
commands and picks the command that best advances the state's first forward transition.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import SctlearnError
from sctlearn.sim.tasks import DT, TaskContext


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


def _shared_intention(inst: Any, ctx: TaskContext, visited: list[str], wrench: NDArray) -> tuple:
    """Ideal command ``u*`` and trigger wish for the active state (probing the pipeline)."""
    tr = _forward_transition(inst, visited)
    H0 = inst.ee_target
    objectives: list[tuple[Callable[[NDArray], float], float]] = []
    want_trigger = False
    task_obj, met = ctx.task.intention(ctx)
    state = inst.state
    if ctx.task.name == "pour" and ctx.phase == "go" and "pour" in state and task_obj is not None:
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
