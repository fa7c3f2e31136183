"""Simulated users: a task intention turned into 3-axis commands by an interface model.

The *intention* is an ideal command ``u* ∈ [-1, 1]³`` (and a wish to press the trigger)
computed each SCT cycle by a task policy (:mod:`sctlearn.sim.runner`). The interface model
degrades it the way a real interface does (SPEC "Reference parameters", all seeded):

* ``spacemouse`` — precise: ≈ 0.2 s reaction delay, 3 % noise, a slowly varying direction
  error of at most ±10°, reliable trigger after the same delay;
* ``emg`` — the same intention through a 1.5 Hz low-pass, 25 % noise, an activity threshold of
  0.15 (below it: zero), dropouts of 0.5 s starting at 5 %/s, and a trigger decoded with 95 %
  reliability after 0.5 s latency (a missed trigger is retried);
* ``direct`` — the spacemouse user operating the arm without a skill: one of translation /
  rotation / gripper at a time, each mode switch costs 1–2 s of no command
  (:class:`DirectUser`).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

from sctlearn._rotations import rot_exp
from sctlearn.errors import ArgumentError

__all__ = ["USER_MODELS", "UserModel", "SpaceMouseUser", "EmgUser", "DirectUser", "make_user"]

USER_MODELS = ("spacemouse", "emg", "direct")


class UserModel:
    """Base interface model: a delay line and a slowly varying direction error.

    Parameters
    ----------
    seed : int
    dt : float
        SCT cycle, s.
    delay : float
        Reaction delay, s.
    noise : float
        Relative noise: Gaussian σ per axis as a fraction of the command's magnitude.
    direction_error_deg : float
        Bound of the direction error, degrees.
    """

    name = "base"

    def __init__(
        self,
        seed: int,
        dt: float = 1.0 / 30.0,
        delay: float = 0.2,
        noise: float = 0.03,
        direction_error_deg: float = 10.0,
    ) -> None:
        self.rng = np.random.default_rng(seed)
        self.dt = float(dt)
        self.noise = float(noise)
        self.max_err = math.radians(direction_error_deg)
        n = max(1, int(round(delay / dt))) + 1  # the output is n - 1 cycles old
        self._u = deque([np.zeros(3)] * n, maxlen=n)
        self._trig = deque([False] * n, maxlen=n)
        self._err = np.zeros(3)  # rotation vector of the direction error

    def _direction_error(self) -> NDArray[np.float64]:
        # Ornstein-Uhlenbeck (1 s correlation) rotation vector, clipped to the bound
        a = self.dt / 1.0
        self._err += -a * self._err + math.sqrt(2 * a) * 0.5 * self.max_err * self.rng.normal(
            size=3
        )
        n = float(np.linalg.norm(self._err))
        if n > self.max_err:
            self._err *= self.max_err / n
        return rot_exp(self._err)

    def command(self, intention: NDArray[np.float64], trigger: bool) -> tuple[NDArray, bool]:
        """The interface's output ``(u (3,), trigger)`` for this cycle's intention."""
        self._u.append(np.clip(np.asarray(intention, float), -1, 1))
        self._trig.append(bool(trigger))
        u = self._u[0]
        R = self._direction_error()
        u = R @ u + self.noise * float(np.abs(u).max()) * self.rng.normal(size=3)
        return np.clip(u, -1.0, 1.0), self._trig[0]


class SpaceMouseUser(UserModel):
    """Precise 3-axis joystick user (SPEC: 0.2 s delay, 3 % noise, ±10° direction error)."""

    name = "spacemouse"


class EmgUser(UserModel):
    """EMG decoder user: low-pass, noisy, thresholded, with dropouts and a laggy trigger."""

    name = "emg"

    def __init__(self, seed: int, dt: float = 1.0 / 30.0) -> None:
        super().__init__(seed, dt, delay=0.2, noise=0.25, direction_error_deg=10.0)
        self._lp = np.zeros(3)
        self._a = 1.0 - math.exp(-2 * math.pi * 1.5 * dt)
        self._dropout = 0.0
        n = max(1, int(round(0.5 / dt))) + 1
        self._tq = deque([False] * n, maxlen=n)
        self._retry = 0.0
        self._prev_want = False

    def command(self, intention: NDArray[np.float64], trigger: bool) -> tuple[NDArray, bool]:
        u, _ = super().command(intention, False)
        self._lp += self._a * (u - self._lp)
        out = np.where(np.abs(self._lp) < 0.15, 0.0, self._lp)
        if self._dropout > 0:
            self._dropout -= self.dt
            out = np.zeros(3)
        elif self.rng.random() < 0.05 * self.dt:
            self._dropout = 0.5
        # trigger: a press attempt succeeds with 95 %; failures retry after 1 s
        fire = False
        if trigger and self._retry <= 0:
            fire = self.rng.random() < 0.95
            self._retry = 1.0 if not fire else 0.6
        self._retry -= self.dt
        self._tq.append(fire)
        return np.clip(out, -1, 1), self._tq[0]


class DirectUser:
    """A user in direct control: the interface model without a skill (SPEC "direct").

    Wraps an interface model (default: spacemouse), so the direct user carries the same
    imperfections as in shared control (reaction delay, noise, direction error; the EMG
    low-pass, threshold, dropouts), plus mode switching: one of translation / rotation /
    gripper at a time, each switch costing 1–2 s of no command. :meth:`select` requests a mode
    (``"translation"``, ``"rotation"``, ``"gripper"``); while a switch is under way
    :meth:`command` outputs zeros. :attr:`mode_switches` counts switches.

    Nothing in direct control keeps the hand on an articulated object's path (the skill's
    constraint does that in shared control), so a direction error while pulling a drawer
    stretches the impedance spring sideways (§5.1.2). The user cannot see that (the handle
    does not move sideways); they notice the strain only once the lateral force exceeds
    ``notice_force`` (the arm visibly pulls sideways, the drawer binds) and then steer against
    it — through the same interface, so after its reaction delay — until it has fallen below
    half of that (:meth:`strain_correction`).

    Parameters
    ----------
    seed : int
    dt : float
        SCT cycle, s.
    inner : UserModel, optional
        Interface model (default: :class:`SpaceMouseUser` with ``seed``).
    notice_force : float
        Lateral force (N) at which the user notices the strain; ``inf``: never.
    """

    name = "direct"

    def __init__(
        self,
        seed: int,
        dt: float = 1.0 / 30.0,
        inner: UserModel | None = None,
        notice_force: float = 20.0,
    ) -> None:
        self.inner = inner if inner is not None else SpaceMouseUser(seed, dt)
        self.rng = np.random.default_rng([seed, 7])
        self.dt = float(dt)
        self.mode = "translation"
        self.mode_switches = 0
        self.notice_force = float(notice_force)
        self.corrections = 0
        self._busy = 0.0
        self._correcting = False

    def select(self, mode: str) -> bool:
        """Request ``mode``; returns True once it is active (after the switch time)."""
        if mode != self.mode and self._busy <= 0:
            self.mode = mode
            self.mode_switches += 1
            self._busy = self.rng.uniform(1.0, 2.0)
        return self._busy <= 0

    def strain_correction(self, lateral_force: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """Unit direction to steer along against a lateral strain, or None when not noticed.

        Parameters
        ----------
        lateral_force : (3,) array
            Force the environment exerts on the hand across the pulling direction (world, N).
            Moving the hand along it relaxes the spring.
        """
        f = float(np.linalg.norm(lateral_force))
        if not self._correcting and f > self.notice_force:
            self._correcting = True
            self.corrections += 1
        elif self._correcting and f < 0.5 * self.notice_force:
            self._correcting = False
        if not self._correcting or f < 1e-9:
            return None
        return np.asarray(lateral_force, float) / f

    def command(self, intention: NDArray[np.float64], trigger: bool) -> tuple[NDArray, bool]:
        if self._busy > 0:
            self._busy -= self.dt
            self.inner.command(np.zeros(3), False)
            return np.zeros(3), False
        return self.inner.command(intention, trigger)


def make_user(name: str, seed: int, dt: float = 1.0 / 30.0) -> UserModel:
    """Interface model by name (``spacemouse``, ``emg``); ``direct`` gives a spacemouse."""
    if name in ("spacemouse", "direct"):
        return SpaceMouseUser(seed, dt)
    if name == "emg":
        return EmgUser(seed, dt)
    raise ArgumentError(f"user: unknown user model {name!r} (choose from {', '.join(USER_MODELS)})")
