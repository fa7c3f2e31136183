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
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sctlearn.errors import ArgumentError, WorldError
from sctlearn.sim.engine import EdanSim
from sctlearn.sim.perception import PERCEPTION, PerceptionError
from sctlearn.sim.results import RunReport, TrialResult
from sctlearn.sim.tasks import DIRECT_TASKS, TASKS, task_for
from sctlearn.sim.trace import Recorder
from sctlearn.sim.trials import (
    ScriptedAdaptation,
    direct_trial,
    draw_trial,
    shared_trial,
    with_adapted_models,
)
from sctlearn.sim.users import USER_MODELS, DirectUser, make_user
from sctlearn.sim.world import SimWorld, resolve_world

__all__ = ["TrialResult", "RunReport", "run_trials", "TASKS", "DIRECT_TASKS", "Recorder"]

log = logging.getLogger(__name__)

#: Physics backends of ``run_trials(physics=...)`` / ``sctlearn run --physics``.
PHYSICS = ("kinematic", "mujoco")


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


def _prepare(skill: str | Path, world: str | Path, bindings: dict[str, str] | None) -> tuple:
    from sctlearn.sct import ObjectDatabase, WorldModel, load_skill

    odb = ObjectDatabase.load()
    wpath = resolve_world(world)
    wm = WorldModel.from_yaml(wpath, odb)
    sk = load_skill(skill, odb)
    for en, iid in (bindings or {}).items():
        if en not in sk.entities:
            raise WorldError(
                f"bindings: {en}={iid}: skill {sk.name!r} has no entity {en!r} "
                f"(entities: {', '.join(sk.entities) or 'none'})"
            )
        if iid not in wm.instances:
            raise WorldError(
                f"bindings: {en}={iid}: unknown world object {iid!r} for entity {en!r} in {wpath} "
                f"(objects: {', '.join(sorted(wm.instances))})"
            )
    b = _auto_bind(sk, wm, bindings or {})
    sw = SimWorld.from_world_model(wm, str(wpath))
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
    perception: PerceptionError = PERCEPTION,
    perception_bias: dict[str, Any] | None = None,
    user_overrides: dict[str, Any] | None = None,
    vary: bool = True,
    physics: str = "kinematic",
    adaptation: ScriptedAdaptation | None = None,
    first: int = 0,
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
    perception : PerceptionError
        σ of the robot's object-pose error drawn per trial (:mod:`sctlearn.sim.perception`).
    perception_bias : dict, optional
        Object id → a fixed extra position error (3,), m, on top of the drawn one.
    user_overrides : dict, optional
        Fields of each trial's sampled user parameters to replace, e.g.
        ``{"uses_correction": False}``.
    vary : bool
        Draw the person, start pose and perception error from each trial's seed (default);
        ``False`` gives the nominal trial (reference user, file start pose, exact perception).
    physics : {"kinematic", "mujoco"}
        Backend: the quasi-static kinematic simulator (:class:`~sctlearn.sim.engine.EdanSim`,
        fast) or MuJoCo rigid-body dynamics under the 1 kHz impedance controller
        (:class:`~sctlearn.sim.mujoco_backend.MujocoSim`); see docs/sim.md.
    adaptation : ScriptedAdaptation, optional
        The simulated person first adapts the start state's ``kmp`` constraint inside the
        trial (:func:`~sctlearn.sim.trials.adaptation_phase`, §7.3.2): in the first trial only
        — later trials run with the model file it wrote — or in every trial
        (``every_trial``). Shared control only.
    first : int
        Index of the first trial: the run is trials ``first … first + trials − 1`` of a
        longer series (trial ``k`` is seeded ``[seed, k]``), so a series run in parts gives
        the same trials as one run (not with a first-trial-only ``adaptation``).

    Raises
    ------
    ArgumentError
        ``trials < 1``, unknown user, direct control for a task without a baseline.
    WorldError, SkillError, FrameError
        Unknown objects or entities, frames the bound objects lack (named in the message).
    """
    if trials < 1:
        raise ArgumentError(f"trials: need at least 1 trial, got {trials}")
    if first < 0 or (first and adaptation is not None and not adaptation.every_trial):
        raise ArgumentError(
            f"first: must be ≥ 0, and 0 with a first-trial-only adaptation, got {first}"
        )
    if user not in USER_MODELS:
        raise ArgumentError(
            f"user: unknown user model {user!r} (choose from {', '.join(USER_MODELS)})"
        )
    control = control or ("direct" if user == "direct" else "shared")
    if control not in ("shared", "direct"):
        raise ArgumentError(f"control: must be 'shared' or 'direct', got {control!r}")
    sk, wm, sw, b, wpath = _prepare(skill, world, bindings)
    from sctlearn.sct import SkillInstance

    # validate bindings and frames once, before any trial (raises WorldError naming both)
    SkillInstance(sk, wm, b, np.eye(4))
    task = task_for(sk)
    if adaptation is not None:
        if control != "shared":
            raise ArgumentError("adaptation: needs shared control (a skill with a kmp constraint)")
        if not any(c.kind == "kmp" for c in sk.states[sk.start].active_constraints):
            raise ArgumentError(
                f"adaptation: start state {sk.start!r} of skill {sk.name!r} has no kmp "
                "active constraint to adapt"
            )
        if not adaptation.moves:
            raise ArgumentError("adaptation: no moves given")
    if control == "direct" and not task.direct:
        raise ArgumentError(
            f"control: no direct-control baseline for skill {sk.name!r} "
            f"(available for: {', '.join(DIRECT_TASKS)})"
        )
    if physics not in PHYSICS:
        raise ArgumentError(
            f"physics: unknown backend {physics!r} (choose from {', '.join(PHYSICS)})"
        )
    if physics == "mujoco":
        from sctlearn.sim.mujoco_backend import MujocoSim

        sim: EdanSim = MujocoSim(sw, seed=seed)
    else:
        sim = EdanSim(sw, seed=seed, controller_hz=controller_hz)
    rec = Recorder() if record is not None else None
    results = []
    ids = [oid for oid in sw.objects if oid in wm.instances]
    for k in range(first, first + trials):
        tseed = int(np.random.SeedSequence([seed, k]).generate_state(1)[0])
        setup = None
        if vary:
            setup = draw_trial(tseed, user, ids, perception, perception_bias, user_overrides)
        iface = make_user(
            "spacemouse" if user == "direct" else user,
            tseed,
            params=None if setup is None else setup.user,
        )
        if control == "direct":
            person = DirectUser(tseed, inner=iface, notice_force=notice_force)
            res = direct_trial(sk, sim, b, task, person, tseed, max_time, rec, setup)
        else:
            adapt = adaptation if adaptation and (k == 0 or adaptation.every_trial) else None
            res = shared_trial(sk, wm, sim, b, task, iface, tseed, max_time, rec, setup, adapt)
            info = res.outcome.get("adaptation")
            if adapt is not None and not adapt.every_trial and info and info["written"]:
                sk = with_adapted_models(sk, {str(Path(info["original"]).resolve()): info["model"]})
        res.trial = k
        results.append(res)
        if rec is not None:
            rec.t_offset = rec.t[-1] + 1.0 if rec.t else 0.0
        if progress is not None:
            progress(k + 1 - first)
    if rec is not None:
        rec.write(record, sw)
    return RunReport(sk.name, str(Path(wpath).name), user, control, results)
