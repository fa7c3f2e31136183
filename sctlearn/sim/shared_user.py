"""The simulated person in shared control: intent + what they see → a 3-axis command.

The person never reads the skill (its state, predicates, look-ahead). Each update (≈ 10 Hz)
they look at the scene (:class:`~sctlearn.sim.perception.Observation`), their task's intent
(:meth:`sctlearn.sim.tasks.Task.goal`) says how they want the hand to move (a world twist),
and they pick the command they believe produces it. That belief is learnt the way a person
learns an interface: by watching how the hand responds. :class:`SharedUser` keeps a linear
model ``twist ≈ B·u`` (6×3), starts from "the stick moves the hand in my (wheelchair) frame"
and refines it by recursive least squares with forgetting from the hand motion it sees after
each command (so a state whose input mapping differs — the pour mapping tilts the bottle — is
learnt within about a second). While pushing into a contact (the hand does not move, by
intent) the belief is not updated. When nothing they try makes progress for their patience,
or the belief says the wanted motion is out of reach, they wiggle the stick. When nothing
they see has brought the task closer for their give-up time (``UserParams.give_up_s``), they
stop (:attr:`SharedUser.gave_up`); see :meth:`SharedUser._task_progress`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sctlearn._rotations import rot_log1
from sctlearn.sim.perception import Observation
from sctlearn.sim.users import UserParams

__all__ = ["Goal", "SharedUser"]

#: Weight of rotation (m per rad) when the person trades position against orientation.
ROT_WEIGHT = 0.3
#: Improvement of the sub-goal error (its own unit: m, rad, ml or m of opening) that counts
#: as task progress for the give-up rule.
PROGRESS_TOL = 0.005


@dataclass
class Goal:
    """What the person wants this instant.

    Attributes
    ----------
    twist : (6,) array
        Wanted hand velocity in the world, m/s and rad/s (zeros: hold still).
    trigger : bool
        Press the trigger.
    contact : bool
        Pushing into something on purpose: no motion is expected (the belief is not updated).
    correction : {None, "start", "stop"}
        Enter / leave target pose correction (§4.6).
    err : float
        How far the person judges they are from the current sub-goal (progress measure).
    """

    twist: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    trigger: bool = False
    contact: bool = False
    correction: str | None = None
    err: float = 0.0

    def __post_init__(self) -> None:
        tw = np.asarray(self.twist, float).reshape(-1)
        self.twist = np.r_[tw, np.zeros(6 - tw.size)] if tw.size < 6 else tw


class SharedUser:
    """A person steering a skill (see the module docstring).

    Parameters
    ----------
    task : sctlearn.sim.tasks.Task
    ctx : sctlearn.sim.tasks.TaskContext
        The trial (object ids of the entities; the person's memory lives in ``ctx.memory``).
    params : UserParams
        One trial's person.
    seed : int
    k_trans : float
        The hand speed (m/s) the person first expects from a full deflection.
    dt : float
        Time between updates, s.
    """

    def __init__(
        self,
        task,
        ctx,
        params: UserParams,
        seed: int,
        k_trans: float = 0.08,
        dt: float = 0.1,
    ) -> None:
        self.task = task
        self.ctx = ctx
        self.p = params
        self.rng = np.random.default_rng([seed, 11])
        self.dt = float(dt)
        R = ctx.sim.user2world()[:3, :3]
        self.B = np.zeros((6, 3))
        self.B[:3] = k_trans * R
        self.P = np.eye(3) * 4.0
        self.forget = 0.85
        lag = max(1, int(round(params.delay_s / dt)))
        self._past = deque([np.zeros(3)] * (lag + 1), maxlen=lag + 1)
        self._prev: NDArray[np.float64] | None = None
        self._explore = 0.0
        self._explore_u = np.zeros(3)
        self._harder = 0.0
        self._try_harder = True
        self._best = np.inf
        self._since = 0.0
        self.explorations = 0
        self._held = 0
        self._step: tuple | None = None
        self._step_best = np.inf
        self._stalled = 0.0
        #: True once the person has stopped trying (no task progress for ``give_up_s``).
        self.gave_up = False
        #: Longest time without task progress so far, s.
        self.longest_stall_s = 0.0

    def _task_progress(self, obs: Observation, goal: Goal) -> None:
        """The give-up rule: count the time without task progress the person can see.

        Progress is a new step of the task — what the hand holds, the fingers, the person's
        phase of the task change — or the current step's error (:attr:`Goal.err`) falling
        :data:`PROGRESS_TOL` below its best so far. Waiting for the assistance, pushing
        without effect and wiggling are not progress; after ``give_up_s`` of none the person
        gives up.
        """
        mem = self.ctx.memory
        step = (obs.held, obs.fingers_closed, mem.get("phase"), self.ctx.phase)
        if step != self._step:
            self._step, self._step_best, self._stalled = step, goal.err, 0.0
        elif goal.err < self._step_best - PROGRESS_TOL:
            self._step_best, self._stalled = goal.err, 0.0
        else:
            self._stalled += self.dt
        self.longest_stall_s = max(self.longest_stall_s, self._stalled)
        self.gave_up = self._stalled > self.p.give_up_s

    def _learn(self, obs: Observation, contact: bool) -> None:
        if self._prev is not None and not contact:
            y = np.empty(6)
            y[:3] = (obs.hand[:3, 3] - self._prev[:3, 3]) / self.dt
            y[3:] = rot_log1(obs.hand[:3, :3] @ self._prev[:3, :3].T) / self.dt
            u = self._past[0]
            if float(np.abs(u).max()) > 0.15:
                Pu = self.P @ u
                k = Pu / (self.forget + float(u @ Pu))
                self.B += np.outer(y - self.B @ u, k)
                self.P = (self.P - np.outer(k, Pu)) / self.forget
                tr = float(np.trace(self.P))
                if tr > 30.0:
                    self.P *= 30.0 / tr
        self._prev = obs.hand.copy()

    def _solve(self, v: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
        W = np.r_[np.ones(3), np.full(3, ROT_WEIGHT)]
        A = W[:, None] * self.B
        b = W * v
        u = np.linalg.solve(A.T @ A + 1e-4 * np.eye(3), A.T @ b)
        reach = float(np.linalg.norm(A @ u)) / max(float(np.linalg.norm(b)), 1e-9)
        m = float(np.abs(u).max())
        if m > self.p.speed:
            u *= self.p.speed / m
        return u, reach

    def update(self, obs: Observation) -> tuple[NDArray[np.float64], bool, str | None]:
        """This update's ideal command ``u*`` (3,), trigger wish and correction request.

        ``u*`` is the person's effort: its max-norm may exceed 1 while a person without
        practice pushes harder than the EMG decoder's range (``EmgParams.overdrive``); the
        interface model clips or nulls it.
        """
        goal = self.task.goal(obs, self.ctx, self.p)
        self._task_progress(obs, goal)
        self._learn(obs, goal.contact)
        wants_motion = bool(np.any(goal.twist))
        # progress: the sub-goal's error shrinking
        if goal.err < self._best - 0.003 or not wants_motion or goal.contact:
            self._best = min(goal.err, self._best) if wants_motion else np.inf
            self._since = 0.0
        else:
            self._since += self.dt
        u = np.zeros(3)
        overdrive = float(getattr(self.p, "overdrive", 1.0))
        if wants_motion:
            u, reach = self._solve(goal.twist)
            n = float(np.linalg.norm(u))
            if 0.0 < n < self.p.min_command:  # stay above the activity threshold they know
                u *= self.p.min_command / n
            stuck = self._since > self.p.patience_s
            if stuck and overdrive > 1.0 and self._harder <= 0 and self._explore <= 0:
                if self._try_harder:
                    # the robot does not move as wished: a person without practice gives a
                    # stronger signal (which the EMG decoder reads as null, §5.4) ...
                    self._harder = self.p.patience_s
                    self._since = 0.0
                    stuck = False
                self._try_harder = not self._try_harder  # ... and next time wiggles
            if self._harder > 0:
                self._harder -= self.dt
                m = float(np.abs(u).max())
                if m > 1e-9:
                    u *= overdrive / m
            if self._explore <= 0 and not goal.contact and (stuck or reach < 0.3):
                # a person wiggles: small moves near the goal, bolder ones far from it
                self._explore = 0.4
                d = self.rng.normal(size=3)
                amp = 0.3 if goal.err < 0.02 else 0.7
                self._explore_u = amp * d / np.linalg.norm(d)
                self.explorations += 1
                self._since = 0.0
                self._best = np.inf
            if self._explore > 0:
                self._explore -= self.dt
                u = self._explore_u
        self._past.append(u.copy())
        # a button is pressed and released: a wish that lasts becomes a press every 0.3 s
        self._held = self._held + 1 if goal.trigger else 0
        press = goal.trigger and (self._held - 1) % 3 == 0
        return np.clip(u, -max(1.0, overdrive), max(1.0, overdrive)), press, goal.correction
