"""Running an instantiated skill: the SCT step of thesis §4.5 and the FSM rules of §4.4.

:class:`SkillInstance` binds a flattened :class:`~sctlearn.sct.skill.Skill` to world-model
instances and turns user commands ``u (3,)`` into SCT targets E_SCT, one call to
:meth:`SkillInstance.step` per SCT cycle (30 Hz):

1. δH = map(u) for every input mapping of the active state, applied in order on its feature
   frame (Algorithm 1, eq. 4.1–4.3);
2. velocity limits against E_SCT(t−1) (eq. 3.7, §4.2.3);
3. every active constraint projects its feature frame (Algorithm 2, eq. 4.4);
4. velocity limits again (§4.3.2); then the maximum-force virtual walls (§4.4.1);
5. transitions, first whose predicates all hold fires, gated by the interpolator transition
   condition (§4.4.4.1: the state changes only once ``Dist(E_SCT_no_velocity_limits, E_FRAME)`` is
   below ``interpolator_transition_threshold``) and the candidate-command rule (§4.4.4.2: while
   blocked, a command that keeps the predicate true is discarded; one leading back is applied).

A zero command produces no displacement; only an E_SCT outside a constraint is pulled back in,
under the velocity limits. Target pose correction (§4.6) moves the bound target instance with
the end-effector while :attr:`SkillInstance.correcting`. In adaptation mode (§7.3.2,
:mod:`sctlearn.sct.adaptation`) the commands reshape the active state's ``kmp`` constraint
instead (:attr:`SkillInstance.adapting`).
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import DataError, DataWarning, SkillError, WorldError
from sctlearn.sct import status as ev
from sctlearn.sct._fast import (
    euler_to_matrix,
    inv1,
    limit_velocity1,
    limit_velocity_sync1,
    renormalize1,
    rot_log,
)
from sctlearn.sct.active_constraint import (
    _Constraint,
    _DofFix,
    _KMPCylinder,
    _Model,
    _TiltTowards,
)
from sctlearn.sct.adaptation import (
    AdaptationEnd,
    AdaptationSpec,
    AdaptationStart,
    write_new_model,
)
from sctlearn.sct.expr import parse_mapping_row
from sctlearn.sct.feature import _reattach
from sctlearn.sct.frames import FrameContext, FrameSpec
from sctlearn.sct.input_mapping import _Mapping
from sctlearn.sct.model import Predicate, Skill, Transition
from sctlearn.sct.odb import WorldModel
from sctlearn.sct.status import Event, RobotStatus, StepResult
from sctlearn.sct.validate import load_skill

__all__ = ["RobotStatus", "StepResult", "SkillInstance"]

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------- compiled parts


@dataclass
class _CompiledState:
    name: str
    params: dict[str, Any]
    mappings: list[_Mapping]
    constraints: list[_Constraint]
    transitions: tuple[Transition, ...]
    k_trans: float
    k_rot: float
    itc: float
    ee_config: str | None
    ee_config_params: dict[str, Any]
    max_force: dict[str, tuple[float, float]] | None
    limiter: Any = limit_velocity1
    synchronized: bool = False
    adaptation: AdaptationSpec | None = None


@dataclass
class _AdaptSession:
    """A running adaptation (§7.3.2): the constraint it reshapes and the KMP session."""

    constraint: _KMPCylinder
    session: Any  # sctlearn.kmp.nullspace.Adaptation
    spec: AdaptationSpec


#: Longest cycle time a step may integrate, s: beyond it a velocity limit no longer bounds
#: the motion of one step in any useful way (the SCT loop runs at 30 Hz, dt ≈ 0.033 s).
MAX_DT = 1.0


def _check_dt(dt: Any, who: str) -> None:
    ok = isinstance(dt, (int, float)) and not isinstance(dt, bool) and math.isfinite(dt)
    if not (ok and 0 < dt <= MAX_DT):
        raise DataError(f"{who}: dt must be a number of seconds in (0, {MAX_DT}], got {dt!r}")


def _as_commands(u: Any, who: str) -> NDArray[np.float64]:
    """Commands as float64, refusing strings, complex numbers and other non-real values
    with a :class:`DataError` (not NumPy's ``ValueError`` / ``TypeError``)."""
    try:
        arr = np.asarray(u)
        if arr.dtype.kind not in "biuf":
            raise TypeError(arr.dtype)
        return arr.astype(np.float64)
    except (TypeError, ValueError):
        raise DataError(f"{who}: command u must be real numbers, got {u!r}"[:200]) from None


# --------------------------------------------------------------------------- the instance


class SkillInstance:
    """A skill bound to world instances and running (thesis §4.5).

    Parameters
    ----------
    skill : Skill or str or Path
        A loaded skill, or a path / bundled name passed to :func:`load_skill`.
    world : WorldModel
        The world model; bound instances are read from it on every step (poses may change).
    bindings : dict
        Entity name → instance id, e.g. ``{"target": "drawer_handle$0"}``.
    ee_start : array_like (4, 4)
        E_SCT when the skill starts (usually the current E_FRAME). Attached entities
        (``grasped``) keep their pose relative to it.
    t0 : float
        Time of the start, s.

    Raises
    ------
    WorldError
        When a binding is missing, names an unknown instance, an instance of the wrong class, or
        one whose class lacks a frame, configuration or attribute that the skill uses.
    """

    def __init__(
        self,
        skill: Skill | str,
        world: WorldModel,
        bindings: dict[str, str],
        ee_start: npt.ArrayLike,
        t0: float = 0.0,
    ) -> None:
        self.skill = skill if isinstance(skill, Skill) else load_skill(skill, world.odb)
        self.world = world
        self.bindings = dict(bindings)
        H0 = se3.check_poses(ee_start, "ee_start")
        if H0.shape != (4, 4):
            raise DataError(f"ee_start: expected shape (4, 4), got {H0.shape}")
        self._check_bindings()
        attached = {}
        frames = {}
        attrs: dict[str, dict[str, Any]] = {}
        for en, iid in self.bindings.items():
            inst = world.get(iid)
            frames[en] = inst.cls.frames
            attrs[en] = inst.cls.attributes
            es = self.skill.entities.get(en)
            if es is not None and es.attached:
                attached[en] = inv1(H0) @ inst.obj2world
        self._attrs = attrs
        self.ctx = FrameContext(world, self.bindings, attached, frames)
        self.H = np.array(H0)
        self.t = float(t0)
        self.t_state = 0.0
        self.state = self.skill.start
        self.done = False
        self.correcting = False
        self._entry = 0
        self._prev_trigger = False
        self._latched = False
        self._blocked = False
        self._wrench_start = np.zeros(6)
        self._compiled: dict[str, _CompiledState] = {}
        corr = self.skill.correction or {}
        #: (6, 3) mapping of commands in correction mode (§4.6), parsed once
        self._correction_matrix = parse_mapping_row(
            corr.get("mapping", ["tx", "ty", "tz", 0, 0, 0])
        )
        self._events: list[Event] = []
        self._adapt: _AdaptSession | None = None
        self._press_t = 0.0
        self._press_long = False
        #: model file (resolved) → the adapted file the skill now uses instead (§7.3.2)
        self.adapted_models: dict[str, str] = {}
        self.ctx.ee_start_of_state = self.H.copy()
        self.ctx.ee_frame = self.H
        self.ctx.ee_measured = self.H
        self._cs = self._compile(self.state)
        self._events.append(ev.Enter(state=self.state, t=self.t))
        if self._cs.ee_config is not None:
            self._events.append(
                ev.EeConfig(config=self._cs.ee_config, params=self._cs.ee_config_params, t=self.t)
            )

    @property
    def ee_target(self) -> NDArray[np.float64]:
        """E_SCT (4, 4), the current SCT target (a copy)."""
        return self.H.copy()

    # ------------------------------------------------------------------ setup
    def _check_bindings(self) -> None:
        sk = self.skill
        for en in self.bindings:
            if en not in sk.entities:
                raise WorldError(
                    f"skill {sk.name!r} has no entity {en!r} (entities: "
                    f"{', '.join(sk.entities) or 'none'})"
                )
        used = sk.frames_used()
        for en, es in sk.entities.items():
            if en not in self.bindings:
                raise WorldError(
                    f"entity {en!r} of skill {sk.name!r} is not bound (give "
                    f"bindings={{{en!r}: 'instance$0'}})"
                )
            inst = self.world.get(self.bindings[en])
            if es.cls is not None and not inst.cls.is_a(es.cls):
                raise WorldError(
                    f"entity {en!r} of skill {sk.name!r} needs class {es.cls}, but {inst.id!r} is "
                    f"a {inst.cls.name} ({' <- '.join(inst.cls.ancestors)})"
                )
            missing = sorted(used.get(en, set()) - set(inst.cls.frames))
            if missing:
                raise WorldError(
                    f"entity {en!r} bound to {inst.id!r} (class {inst.cls.name}) lacks frame "
                    f"{missing[0]!r} used by skill {sk.name!r}"
                )
        for sn, st in sk.states.items():
            cfg = st.parameters.get("EE_config")
            if isinstance(cfg, dict) and cfg.get("entity") in self.bindings:
                inst = self.world.get(self.bindings[cfg["entity"]])
                if cfg.get("config_name") not in inst.cls.configs:
                    raise WorldError(
                        f"states.{sn}.parameters.EE_config: {inst.id!r} (class {inst.cls.name}) "
                        f"has no config {cfg.get('config_name')!r}"
                    )

    def _version(self) -> tuple[int, int]:
        return (self.world.version, self._entry)

    def _compile(self, name: str) -> _CompiledState:
        if name in self._compiled:
            return self._compiled[name]
        if name == "exit":
            prev = self._cs
            cs = _CompiledState(
                "exit",
                prev.params,
                [],
                [],
                (),
                prev.k_trans,
                prev.k_rot,
                prev.itc,
                prev.ee_config,
                prev.ee_config_params,
                None,
            )
            return cs
        st = self.skill.state(name)
        params = self.skill.parameters_of(name)
        maps = [_Mapping(self._swapped_mapping(m), self.ctx) for m in st.mappings]
        cons: list[_Constraint] = []
        for c in map(self._swapped_constraint, st.active_constraints):
            if c.kind == "dof":
                cons.append(_DofFix(c, self.ctx))
            elif c.kind == "model":
                cons.append(_Model(c, self.ctx, self.skill, self._attrs, self._version))
            elif c.kind == "kmp":
                cons.append(_KMPCylinder(c, self.ctx))
            else:
                cons.append(_TiltTowards(c, self.ctx))
        cfg = params.get("EE_config")
        cfg_name, cfg_params = None, {}
        if isinstance(cfg, dict) and cfg.get("entity") in self.bindings:
            cfg_name = cfg.get("config_name")
            inst = self.world.get(self.bindings[cfg["entity"]])
            cfg_params = dict(inst.cls.configs.get(cfg_name, {}))
        itc = params.get("interpolator_transition_threshold")
        itc = math.inf if itc is None else float(itc)
        mf = params.get("max_force")
        cs = _CompiledState(
            name,
            params,
            maps,
            cons,
            st.transitions,
            float(params["k_trans"]),
            float(params["k_rot"]),
            itc,
            cfg_name,
            cfg_params,
            dict(mf) if mf else None,
            adaptation=st.adaptation,
        )
        if params.get("velocity_limit_mode", "independent") == "synchronized":
            cs.limiter = limit_velocity_sync1
            cs.synchronized = True
        self._compiled[name] = cs
        return cs

    # ------------------------------------------------------------------ pipeline
    def _pipeline(
        self,
        H_prev: NDArray[np.float64],
        u: NDArray[np.float64] | None,
        dt: float,
        limits: bool = True,
        cs: _CompiledState | None = None,
    ) -> NDArray[np.float64]:
        cs = self._cs if cs is None else cs
        H = H_prev
        if u is not None and cs.mappings:
            for m in cs.mappings:
                H = m.apply(H, u, cs.k_trans, cs.k_rot, dt)
            if limits and H is not H_prev:
                H = cs.limiter(H, H_prev, cs.k_trans, cs.k_rot, dt)
        if cs.constraints:
            for c in cs.constraints:
                H = c.apply(H)
            if limits and H is not H_prev:
                H = cs.limiter(H, H_prev, cs.k_trans, cs.k_rot, dt)
        return H if H is H_prev else renormalize1(H)

    def _pipeline_batch(
        self,
        cs: _CompiledState,
        H_prev: NDArray[np.float64],
        u: NDArray[np.float64] | None,
        dt: float,
        limits: bool = True,
    ) -> NDArray[np.float64]:
        """:meth:`_pipeline` for K poses (K, 4, 4) and commands (K, 3), vectorised over K."""
        H = H_prev
        moved = np.zeros(len(H_prev), dtype=bool)

        def limit(H_new: NDArray[np.float64]) -> NDArray[np.float64]:
            return se3.limit_velocity(
                H_new, H_prev, cs.k_trans, cs.k_rot, dt, synchronized=cs.synchronized
            )

        if u is not None and cs.mappings:
            for m in cs.mappings:
                H, mv = m.apply_batch(H, u, cs.k_trans, cs.k_rot, dt)
                moved |= mv
            if limits and moved.any():
                H = np.where(moved[:, None, None], limit(H), H)
        if cs.constraints:
            for c in cs.constraints:
                H = c.apply_batch(H)
            moved[:] = True
            if limits:
                H = limit(H)
        if not moved.any():
            return np.array(H_prev)
        return np.where(moved[:, None, None], se3.renormalize(H), H_prev)

    def _state_of(self, state: str | None) -> _CompiledState:
        """The compiled running state, or the named one (compiled on demand, not entered)."""
        if state is None or state == self.state:
            return self._cs
        if not isinstance(state, str) or state not in self.skill.states:
            raise SkillError(
                f"skill {self.skill.name!r} has no state {state!r} (states: "
                f"{', '.join(self.skill.states)})"
            )
        return self._compile(state)

    def preview_batch(
        self,
        u: npt.ArrayLike,
        H: npt.ArrayLike | None = None,
        dt: float = 1.0 / 30.0,
        state: str | None = None,
    ) -> NDArray[np.float64]:
        """E_SCT of K candidate commands in one vectorised call (§4.5, no state change).

        The batched form of :meth:`preview`: map → limit → project → limit for every command,
        without walls, transitions or any change of the instance; ``preview_batch(u, H)[k]``
        equals ``preview(u[k], H)`` (or ``preview(u[k], H[k])``) up to floating-point
        round-off. This is the look-ahead the command search of Algorithm 3 scores a whole
        generation of candidates with.

        Parameters
        ----------
        u : array_like (K, 3)
            Candidate commands in [-1, 1] (clipped), unit-less (eq. 3.6).
        H : array_like (4, 4) or (K, 4, 4), optional
            One pose all commands start from, or one per command; default E_SCT.
        dt : float
            Cycle time, s.
        state : str, optional
            Use this state's input mappings and constraints instead of the running state's
            (the instance stays in its state; ``EE.START_OF_STATE``, ``EE.FRAME`` and
            ``EE.MEASURED`` keep their current values).

        Returns
        -------
        ndarray (K, 4, 4)
            E_SCT for each command, ``ee2world``.

        Raises
        ------
        DataError
            On commands that are not (K, 3) finite numbers, poses of the wrong shape or count,
            or a bad ``dt``.
        SkillError
            When ``state`` names no state of the skill.
        """
        u_arr = _as_commands(u, "preview_batch")
        if u_arr.ndim != 2 or u_arr.shape[1] != 3 or not np.all(np.isfinite(u_arr)):
            raise DataError(
                f"preview_batch: commands u must be finite numbers of shape (K, 3), got shape "
                f"{u_arr.shape}"
            )
        _check_dt(dt, "preview_batch")
        cs = self._state_of(state)
        if len(u_arr) == 0:
            return np.zeros((0, 4, 4))
        H_arr = self._poses_for(H, len(u_arr), "preview_batch")
        return self._pipeline_batch(cs, H_arr, np.clip(u_arr, -1.0, 1.0), dt)

    def project_batch(self, H: npt.ArrayLike, state: str | None = None) -> NDArray[np.float64]:
        """Apply a state's active constraints to N poses at once, without velocity limits.

        The batched form of :meth:`project`: ``project_batch(H)[n]`` equals ``project(H[n])``
        up to round-off. Used to measure how far demonstrated poses are from a state's
        constraints (L_AC, eq. 6.4).

        Parameters
        ----------
        H : array_like (N, 4, 4)
            Poses ``ee2world``; the end-effector pose ``EE`` of each projection.
        state : str, optional
            The state whose constraints apply (default the running state); the instance stays
            in its state (see :meth:`preview_batch` for the EE frame variants).

        Returns
        -------
        ndarray (N, 4, 4)
            The projected poses; a state without active constraints returns ``H`` unchanged.
        """
        H_arr = se3.check_poses(H, "H", batch=True)
        cs = self._state_of(state)
        if len(H_arr) == 0:
            return H_arr.copy()
        return self._pipeline_batch(cs, H_arr, None, 1.0, limits=False)

    def _poses_for(self, H: npt.ArrayLike | None, K: int, who: str) -> NDArray[np.float64]:
        if H is None:
            return np.broadcast_to(self.H, (K, 4, 4)).copy()
        H_arr = se3.check_poses(H, "H")
        if H_arr.shape == (4, 4):
            return np.broadcast_to(H_arr, (K, 4, 4)).copy()
        if H_arr.shape != (K, 4, 4):
            raise DataError(f"{who}: H must be (4, 4) or ({K}, 4, 4), got {H_arr.shape}")
        return H_arr

    def project(
        self, H: npt.ArrayLike | None = None, state: str | None = None
    ) -> NDArray[np.float64]:
        """Apply the active state's (or ``state``'s) constraints to ``H`` (default E_SCT)
        without velocity limits; the instance stays in its state."""
        H_arr = self.H if H is None else se3.check_poses(H, "H")
        if H_arr.shape != (4, 4):
            raise DataError(f"project: H must be one pose (4, 4), got {H_arr.shape}")
        return self._pipeline(H_arr, None, 1.0, limits=False, cs=self._state_of(state))

    # ------------------------------------------------------------------ look-ahead
    @property
    def transitions(self) -> tuple[Transition, ...]:
        """Transitions of the active state, in evaluation order (targets flattened)."""
        return self._cs.transitions

    def preview(
        self,
        u: npt.ArrayLike,
        H: npt.ArrayLike | None = None,
        dt: float = 1.0 / 30.0,
        state: str | None = None,
    ) -> NDArray[np.float64]:
        """E_SCT that command ``u`` would give from ``H`` (default E_SCT) in the active state
        (or ``state``): map → limit → project → limit (§4.5), without walls, transitions or
        any state change. :meth:`preview_batch` asks this for K commands at once."""
        u_arr = _as_commands(u, "preview")
        if u_arr.shape != (3,) or not np.all(np.isfinite(u_arr)):
            raise DataError(f"preview: command u must be 3 finite numbers, got {u_arr.tolist()}")
        u_arr = np.clip(u_arr, -1.0, 1.0)
        _check_dt(dt, "preview")
        H_arr = self.H if H is None else se3.check_poses(H, "H")
        if H_arr.shape != (4, 4):
            raise DataError(f"preview: H must be one pose (4, 4), got {H_arr.shape}")
        return self._pipeline(H_arr, u_arr, dt, cs=self._state_of(state))

    def predicate_value(
        self,
        predicate: Predicate,
        H: npt.ArrayLike | None = None,
        wrench: npt.ArrayLike | None = None,
    ) -> float:
        """Value of a distance or wrench predicate at ``H`` (default E_SCT) — the number that is
        compared with its ``range`` (the predicate holds outside it)."""
        if predicate.kind not in ("distance", "wrench"):
            raise SkillError(f"predicate_value: {predicate.kind} predicates have no value")
        H_arr = self.H if H is None else se3.check_poses(H, "H")
        w = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=np.float64)
        return self._value(predicate, H_arr, w)

    def frame_pose(
        self, frame: str | FrameSpec, H: npt.ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """Pose (4, 4) of a frame name or reference (``"grasped.tip_frame"``) with EE = ``H``."""
        spec = frame if isinstance(frame, FrameSpec) else FrameSpec(frame)
        ee = self.H if H is None else se3.check_poses(H, "H")
        return self.ctx.pose(spec, ee).copy()

    def state_ee_config(self, state: str) -> tuple[str | None, dict[str, Any]]:
        """``(config_name, config settings)`` that ``state`` sets (``(None, {})`` if none)."""
        cs = self._compile(state)
        return cs.ee_config, dict(cs.ee_config_params)

    def constraint_distances(self, H: npt.ArrayLike | None = None) -> list[float]:
        """Distance of ``H`` (default E_SCT) to each active constraint of the active state."""
        H_arr = self.H if H is None else se3.check_poses(H, "H")
        return [c.distance(H_arr) for c in self._cs.constraints]

    # ------------------------------------------------------------------ predicates
    def _value(self, p: Predicate, H: NDArray[np.float64], wrench: NDArray[np.float64]) -> float:
        if p.kind == "wrench":
            w = wrench - self._wrench_start if p.relative else wrench
            if p.wrench_frame is not None:
                R = self.ctx.pose(p.wrench_frame, H)[:3, :3]
                w = np.concatenate([R.T @ w[:3], R.T @ w[3:]])
            return float(np.dot(p.weights, w))
        F = self.ctx.pose(p.frame, H)
        Ref = self.ctx.pose(p.reference, H)
        if p.function == "TiltAngle":
            c = float(F[:3, 2] @ Ref[:3, 2])
            return math.acos(min(1.0, max(-1.0, c)))
        rel = inv1(Ref) @ F
        d = np.concatenate([rel[:3, 3], rot_log(rel[:3, :3])])
        wts = np.asarray(p.weights)
        if p.function == "Displacement":
            return float(wts @ d)
        return math.sqrt(float(wts @ (d * d)))

    def _holds(
        self, t: Transition, H: NDArray[np.float64], edge: bool, wrench: NDArray[np.float64]
    ) -> bool:
        for p in t.predicates:
            if p.kind == "trigger":
                ok = edge if p.trigger else not edge
            elif p.kind == "timeout":
                ok = self.t_state >= p.timeout - 1e-12
            else:
                v = self._value(p, H, wrench)
                lo, hi = p.range
                ok = v < lo or v > hi
            if not ok:
                return False
        return True

    def _first(self, H: NDArray[np.float64], edge: bool, wrench: NDArray[np.float64]) -> int | None:
        for i, t in enumerate(self._cs.transitions):
            if self._holds(t, H, edge, wrench):
                return i
        return None

    # ------------------------------------------------------------------ step
    def step(
        self,
        u: npt.ArrayLike,
        trigger: bool = False,
        status: RobotStatus | None = None,
        dt: float = 1.0 / 30.0,
    ) -> StepResult:
        """One SCT cycle (§4.5): command → E_SCT(t), then transitions (§4.4.4).

        Parameters
        ----------
        u : array_like (3,)
            User command ``[u1, u2, u3]`` in [-1, 1] (values are clipped), unit-less (eq. 3.6).
        trigger : bool
            The user trigger's level; ``trigger: true`` predicates fire on its rising edge.
        status : RobotStatus, optional
            E_FRAME, E_MEASURED, wrench, fingers.
        dt : float
            Cycle time, s.

        Raises
        ------
        DataError
            On a non-finite or wrongly shaped command, a bad ``dt`` or a bad status pose.
        """
        u_arr = _as_commands(u, "step")
        if u_arr.shape != (3,):
            raise DataError(f"step: command u must have shape (3,), got {u_arr.shape}")
        finite = bool(np.all(np.isfinite(u_arr)))
        if not finite and self._adapt is None:
            raise DataError(f"step: command u must be finite, got {u_arr.tolist()}")
        _check_dt(dt, "step")
        u_arr = np.clip(u_arr, -1.0, 1.0) if finite else np.full(3, np.nan)
        status = status or RobotStatus()
        wrench = (
            np.zeros(6) if status.wrench is None else np.asarray(status.wrench, dtype=np.float64)
        )
        if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
            raise DataError(f"step: status.wrench must be 6 finite numbers, got {wrench.tolist()}")
        ee_frame = (
            self.H
            if status.ee_frame is None
            else se3.check_poses(status.ee_frame, "status.ee_frame")
        )
        self.ctx.ee_frame = ee_frame
        self.ctx.ee_measured = (
            ee_frame
            if status.ee_measured is None
            else se3.check_poses(status.ee_measured, "status.ee_measured")
        )
        edge = self._trigger_edge(bool(trigger), dt)
        events = self._events
        self._events = []
        self.t += dt
        if self.done:
            return self._result(events)
        self.t_state += dt
        if self.correcting:
            self._correct(u_arr, dt)
            return self._result(events)
        if self._adapt is not None:
            self._adapt_step(u_arr, dt)
            return self._result(events)
        if not np.all(np.isfinite(u_arr)):  # adaptation mode was left in this very step
            u_arr = np.zeros(3)

        H_prev = self.H
        H_cand = self._pipeline(H_prev, u_arr, dt)
        walled = self._walls(H_cand, H_prev, wrench, events)
        if walled is not H_cand:
            H_cand = self._cs.limiter(walled, H_prev, self._cs.k_trans, self._cs.k_rot, dt)
        idx = self._first(H_cand, edge or self._latched, wrench)
        if idx is None:
            self.H = H_cand
            self._latched = False
            self._blocked = False
        else:
            tr = self._cs.transitions[idx]
            H_free = self._pipeline(H_prev, None, dt, limits=False)
            gap = float(se3.dist(H_free, ee_frame)) if math.isfinite(self._cs.itc) else 0.0
            if gap <= self._cs.itc:
                self.H = H_cand
                self._latched = False
                self._blocked = False
                self._enter(tr.to, idx, wrench, events)
            else:
                # §4.4.4.2: the candidate keeps the predicate true → discard the command
                self.H = self._pipeline(H_prev, None, dt)
                if any(p.kind == "trigger" for p in tr.predicates):
                    self._latched = True
                if not self._blocked:
                    events.append(ev.Blocked(state=self.state, to=tr.to, gap=gap, t=self.t))
                self._blocked = True
        return self._result(events)

    def _trigger_edge(self, trigger: bool, dt: float) -> bool:
        """The trigger event of this step for the transitions (§4.4.4).

        Normally the rising edge. In a state whose ``adaptation`` trigger is ``long_press``,
        a press held for ``hold`` s toggles adaptation mode instead, and a shorter press fires
        on its release.
        """
        rising = trigger and not self._prev_trigger
        falling = self._prev_trigger and not trigger
        self._prev_trigger = trigger
        spec = self._cs.adaptation if self._adapt is None else self._adapt.spec
        if self.done or spec is None or spec.trigger != "long_press":
            return rising and self._adapt is None
        if rising:
            self._press_t, self._press_long = 0.0, False
        if trigger:
            self._press_t += dt
            if self._press_t >= spec.hold - 1e-9 and not self._press_long and not self.correcting:
                self._press_long = True
                if self._adapt is None:
                    self.start_adaptation()
                else:
                    self.stop_adaptation()
        return falling and not self._press_long and self._adapt is None

    def _walls(
        self,
        H: NDArray[np.float64],
        H_prev: NDArray[np.float64],
        wrench: NDArray[np.float64],
        events: list[Event],
    ) -> NDArray[np.float64]:
        """Maximum-force virtual walls (§4.4.1) in world x, y, z; force applied = −wrench.

        A wall blocks motion further in the direction of a force beyond its limit: the axis
        keeps its previous value. Walls never move the hand themselves — with no command
        nothing moves (§4.5), and moving away from the wall stays free.
        """
        mf = self._cs.max_force
        if not mf:
            return H
        out = H
        for i, ax in enumerate("xyz"):
            if ax not in mf:
                continue
            lo, hi = mf[ax]
            f = -wrench[i]
            if (f > hi and H[i, 3] > H_prev[i, 3]) or (f < lo and H[i, 3] < H_prev[i, 3]):
                out = out.copy() if out is H else out
                out[i, 3] = H_prev[i, 3]
                events.append(ev.ForceWall(axis=ax, force=f, t=self.t))
        return out

    def _enter(
        self, name: str, idx: int | None, wrench: NDArray[np.float64], events: list[Event]
    ) -> None:
        old = self.state
        old_cfg = self._cs.ee_config
        events.append(ev.TransitionTaken(from_state=old, to=name, transition=idx, t=self.t))
        self.state = name
        self.t_state = 0.0
        self._entry += 1
        self._wrench_start = np.array(wrench)
        self.ctx.ee_start_of_state = self.H.copy()
        self._cs = self._compile(name)
        if name == "exit":
            self.done = True
            events.append(ev.Exit(t=self.t))
            return
        events.append(ev.Enter(state=name, t=self.t))
        if self._cs.ee_config != old_cfg and self._cs.ee_config is not None:
            events.append(
                ev.EeConfig(config=self._cs.ee_config, params=self._cs.ee_config_params, t=self.t)
            )
        log.debug("skill %s: %s -> %s at t=%.3f", self.skill.name, old, name, self.t)

    def _result(self, events: list[Event]) -> StepResult:
        cs = self._cs
        return StepResult(
            ee_target=self.H.copy(),
            state=self.state,
            events=events,
            ee_config=cs.ee_config,
            ee_config_params=cs.ee_config_params,
            torque_safety_level=str(cs.params.get("torque_safety_level", "default")),
            max_force=cs.max_force,
            velocity_limits=(cs.k_trans, cs.k_rot),
            parameters=dict(cs.params),
            done=self.done,
            blocked=self._blocked,
            correcting=self.correcting,
            t=self.t,
        )

    # ------------------------------------------------------------------ §4.6
    def _correction_entity(self) -> str:
        corr = self.skill.correction or {}
        return str(corr.get("entity", "target"))

    def start_correction(self) -> None:
        """Enter target pose correction mode (§4.6): commands move E_SCT and the target instance."""
        en = self._correction_entity()
        if en not in self.bindings:
            raise SkillError(f"skill {self.skill.name!r}: no entity {en!r} to correct")
        if not self.correcting:
            self.correcting = True
            self._events.append(ev.CorrectionStart(entity=en, instance=self.bindings[en], t=self.t))

    def stop_correction(self) -> None:
        """Leave correction mode; assistance resumes with the corrected target pose."""
        if self.correcting:
            self.correcting = False
            en = self._correction_entity()
            self._events.append(
                ev.CorrectionEnd(
                    entity=en,
                    instance=self.bindings[en],
                    pose=self.world.pose(self.bindings[en]).copy(),
                    t=self.t,
                )
            )

    def _correct(self, u: NDArray[np.float64], dt: float) -> None:
        M = self._correction_matrix
        R_u = self.world.user2world[:3, :3]
        v = M @ u
        H_prev = self.H
        H = H_prev.copy()
        H[:3, 3] = H_prev[:3, 3] + R_u @ (v[:3] * self._cs.k_trans * dt)
        if v[3:].any():
            H[:3, :3] = (R_u @ euler_to_matrix(v[3:] * self._cs.k_rot * dt) @ R_u.T) @ H_prev[
                :3, :3
            ]
        H = limit_velocity1(H, H_prev, self._cs.k_trans, self._cs.k_rot, dt)
        if H is H_prev or np.array_equal(H, H_prev):
            return
        D = H @ inv1(H_prev)
        iid = self.bindings[self._correction_entity()]
        # move the target rigidly with the end-effector (rotation about the EE position)
        self.world.update_pose(iid, D @ self.world.pose(iid))
        self.H = H

    # ------------------------------------------------------------------ §7.3.2
    @property
    def adapting(self) -> bool:
        """True in adaptation mode (the commands reshape the state's ``kmp`` constraint)."""
        return self._adapt is not None

    @property
    def adaptation(self) -> Any:
        """The running :class:`~sctlearn.kmp.nullspace.Adaptation` session (its ``model`` is
        the KMP as adapted so far, ``s_hat`` the selection), or None."""
        return None if self._adapt is None else self._adapt.session

    def _swapped_constraint(self, c: Any) -> Any:
        new = self.adapted_models.get(_resolved(c.model_file)) if c.kind == "kmp" else None
        return c if new is None else replace(c, model_file=new)

    def _swapped_mapping(self, m: Any) -> Any:
        new = self.adapted_models.get(_resolved(m.kmp.model_file)) if m.kmp else None
        return m if new is None else replace(m, kmp=replace(m.kmp, model_file=new))

    def start_adaptation(self, constraint: int | None = None, s_hat: float | None = None) -> None:
        """Enter adaptation mode on a ``kmp`` constraint of the active state (§7.3.2, Fig. 7.4).

        Until :meth:`stop_adaptation`, :meth:`step` does not assist, move along the skill or
        fire transitions: a command ``u`` (user frame, unit-less) is taken as a velocity
        ``k_trans·u`` of the directrix (m/s), expressed in the model's frame and applied by
        :class:`~sctlearn.kmp.nullspace.Adaptation` (``units="displacement"``): its part
        along the original directrix moves the selection ŝ, its part across it (nullified
        when smaller, §7.4.2) displaces the mean at ŝ through null-space actions (eq. 7.4,
        7.6/7.8) under the state's ``adaptation.pattern``. E_SCT follows the adapted
        directrix point at ŝ under the velocity limits, orientation kept. A command with NaN
        or inf is ignored with a :class:`~sctlearn.errors.DataWarning`, the model unchanged.

        Parameters
        ----------
        constraint : int, optional
            Index in the state's ``active_constraints`` (default: its first ``kmp`` one).
        s_hat : float, optional
            Initial selection in [0, 1] (default: the phase of the directrix sample closest to
            the feature frame).

        Raises
        ------
        SkillError
            No ``kmp`` constraint there, the skill has ended, or target correction is on.
        """
        from sctlearn.kmp.nullspace import Adaptation

        if self.done or self.correcting:
            why = "has ended" if self.done else "is in target correction mode"
            raise SkillError(f"skill {self.skill.name!r} {why}: cannot enter adaptation mode")
        if self._adapt is not None:
            return
        cons = self._cs.constraints
        if constraint is None:
            kmp = [c for c in cons if isinstance(c, _KMPCylinder)]
        else:
            ok = isinstance(constraint, int) and 0 <= constraint < len(cons)
            kmp = [cons[constraint]] if ok and isinstance(cons[constraint], _KMPCylinder) else []
        if not kmp:
            which = "" if constraint is None else f" at index {constraint!r}"
            raise SkillError(
                f"state {self.state!r} of skill {self.skill.name!r} has no kmp active "
                f"constraint{which} to adapt"
            )
        con = kmp[0]
        spec = self._cs.adaptation or AdaptationSpec()
        if s_hat is None:
            F = con.feature.of(self.H)
            _, F_loc = con._local(F, self.H)
            s_hat = float(con.cylinder.phase_of(F_loc[:3, 3][None])[0])
        session = Adaptation(
            con.model.kmp,
            s_hat=s_hat,
            pattern=spec.pattern,
            decorrelate=spec.decorrelate,
            units="displacement",
        )
        self._adapt = _AdaptSession(con, session, spec)
        self._events.append(
            AdaptationStart(
                state=self.state, model=con.ac.model_file, s_hat=session.s_hat, t=self.t
            )
        )

    def stop_adaptation(self, out: str | Path | None = None) -> str:
        """Leave adaptation mode; write the adapted model as a new file and go on with it.

        The file is ``out`` or, by default, ``<stem>.adapted-<n>.kmp.npz`` beside the
        original (smallest free ``n``; :func:`~sctlearn.sct.adaptation.write_new_model`:
        atomic, never overwriting). Every ``kmp`` constraint and KMP input mapping of the skill
        that used the original file uses the new one from now on (the active state's at once,
        other states when entered). Nothing is written when no command changed the model.

        Returns
        -------
        str
            The model file the skill now uses (the original when nothing changed).

        Raises
        ------
        InputFileError
            ``out`` exists, or the folder cannot be written (adaptation mode is left, the
            skill keeps the original model).
        """
        a = self._adapt
        if a is None:
            return ""
        self._adapt = None
        con = a.constraint
        original = con.ac.model_file
        written = a.session.n_steps > 0
        path = original
        if written:
            meta = dict(con.model.meta)
            meta["adapted_from"] = Path(original).name
            meta["adaptation"] = {
                "skill": self.skill.name,
                "state": self.state,
                "updates": a.session.n_steps,
                "pattern": a.spec.pattern,
                "decorrelate": a.spec.decorrelate,
            }
            adapted = replace(con.model, kmp=a.session.model, meta=meta)
            path = str(write_new_model(adapted, original, out))
            for k, v in list(self.adapted_models.items()):
                if v == original:
                    self.adapted_models[k] = path
            self.adapted_models[_resolved(original)] = path
            self._compiled = {}
            self._cs = self._compile(self.state)
        self._events.append(
            AdaptationEnd(
                state=self.state,
                original=original,
                model=path,
                written=written,
                n_updates=a.session.n_steps,
                t=self.t,
            )
        )
        return path

    def _adapt_step(self, u: NDArray[np.float64], dt: float) -> None:
        a = self._adapt
        assert a is not None
        cs = self._cs
        con = a.constraint
        if not np.all(np.isfinite(u)):
            warnings.warn(
                "adaptation: a user command with NaN or inf was ignored (model unchanged)",
                DataWarning,
                stacklevel=3,
            )
        else:
            v = self.world.user2world[:3, :3] @ (u * cs.k_trans)  # m/s, world
            Ref = None if con.ac.reference is None else self.ctx.pose(con.ac.reference, self.H)
            v_loc = v if Ref is None else Ref[:3, :3].T @ v
            a.session.step(v_loc, dt)
        # E_SCT follows the adapted directrix point at ŝ (feature frame moved, orientation kept)
        p = a.session.model.predict_mean([a.session.s_hat])[0]
        F = con.feature.of(self.H)
        F_new = F.copy()
        R, _ = con._local(F, self.H)
        F_new[:3, 3] = p if R is None else R[:3, :3] @ p + R[:3, 3]
        H_new = _reattach(self.H, F, F_new)
        self.H = renormalize1(cs.limiter(H_new, self.H, cs.k_trans, cs.k_rot, dt))


def _resolved(path: str) -> str:
    return str(Path(path).resolve())
