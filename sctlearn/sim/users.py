"""Simulated users: a task intention turned into 3-axis commands by an interface model.

The *intention* is an ideal command ``u* ∈ [-1, 1]³`` (and a wish to press the trigger)
computed each SCT cycle by a task policy (:mod:`sctlearn.sim.runner`). The interface model
degrades it the way a real interface does (the reference parameters of docs/sim.md, all seeded):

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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sctlearn._rotations import rot_exp
from sctlearn.errors import ArgumentError

__all__ = [
    "USER_MODELS",
    "UserParams",
    "SpaceMouseParams",
    "EmgParams",
    "DirectParams",
    "UserModel",
    "SpaceMouseUser",
    "EmgUser",
    "DirectUser",
    "make_user",
    "sample_params",
]

USER_MODELS = ("spacemouse", "emg", "direct")


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _person(
    rng: np.random.Generator,
    delay: tuple[float, float],
    noise: tuple[float, float],
    direction_deg: tuple[float, float],
) -> dict[str, float]:
    """The :class:`UserParams` fields every user model draws, in this order: delay, noise and
    direction error from the given ranges, vision σ 2–6 mm, speed 0.6–1, patience 1.5–3.5 s."""
    return {
        "delay_s": _u(rng, *delay),
        "noise": _u(rng, *noise),
        "direction_error_deg": _u(rng, *direction_deg),
        "vision_sigma_m": _u(rng, 0.002, 0.006),
        "speed": _u(rng, 0.6, 1.0),
        "patience_s": _u(rng, 1.5, 3.5),
    }


@dataclass(frozen=True)
class UserParams:
    """What every simulated person has, whatever the interface (one trial's draw).

    Attributes
    ----------
    delay_s : float
        Reaction delay of the interface output, s (reference: ≈ 0.2 s).
    noise : float
        Gaussian σ per axis as a fraction of the command's magnitude (reference: 3 %).
    direction_error_deg : float
        Bound of the slowly varying direction error, degrees (reference: ±10°).
    vision_sigma_m : float
        The person's own error in judging where things are, m (σ, per object, per trial).
    speed : float
        Largest command magnitude the person uses (0–1]: how hard they push the stick.
    patience_s : float
        Time without progress after which the person wiggles the stick to find a way, s.
    uses_correction : bool
        Whether the person enters target pose correction (§4.6) when they see the assistance
        aim beside the real target.
    give_up_s : float
        Time without task progress after which the person stops trying, s (the trial ends
        with failure ``gave_up``; :class:`~sctlearn.sim.shared_user.SharedUser`). Drawn per
        trial from 30–40 s (:func:`~sctlearn.sim.trials.draw_trial`); an assumption — the
        thesis's participants were not timed out, but nobody keeps at a stuck task for the
        two minutes of the trial limit.
    """

    delay_s: float = 0.2
    noise: float = 0.03
    direction_error_deg: float = 10.0
    vision_sigma_m: float = 0.004
    speed: float = 1.0
    patience_s: float = 2.5
    uses_correction: bool = True
    give_up_s: float = 35.0


@dataclass(frozen=True)
class SpaceMouseParams(UserParams):
    """A 3-axis joystick user ("spacemouse" in docs/sim.md); defaults: the reference values."""

    @classmethod
    def sample(cls, rng: np.random.Generator) -> SpaceMouseParams:
        """One trial's person: delay 0.15–0.35 s, noise 2–5 %, direction error 5–12°,
        vision σ 2–6 mm, speed 0.6–1, patience 1.5–3.5 s."""
        return cls(**_person(rng, (0.15, 0.35), (0.02, 0.05), (5.0, 12.0)))


@dataclass(frozen=True)
class EmgParams(UserParams):
    """An EMG decoder user ("EMG" in docs/sim.md, thesis §3.3.1); defaults are the reference values.

    Attributes
    ----------
    lowpass_hz : float
        Bandwidth of the decoded command, Hz (reference 1.5 Hz).
    threshold : float
        Activity threshold; below it an axis reads zero (reference 0.15).
    dropout_rate : float
        Rate at which 0.5 s dropouts start, 1/s (reference 5 %/s).
    dropout_s : float
        Length of a dropout, s.
    trigger_reliability : float
        Probability that a trigger attempt is decoded (reference 95 %).
    trigger_latency_s : float
        Latency of the decoded trigger, s (reference 0.5 s).
    levels : int
        Distinct command magnitudes per axis direction the decoder gives (the output is
        quantised to ``k / levels``): the interface's limited discrete commands. Assumption:
        2 (half and full), as a proportional EMG user tells "a little" from "a lot".
    max_axes : int
        Axes the user can drive at once (assumption: 2 muscle pairs at a time).
    axis_switch_s : float
        Cost of changing which axes are driven, s of no output (a mode switch of the muscles).
    """

    delay_s: float = 0.2
    noise: float = 0.25
    lowpass_hz: float = 1.5
    threshold: float = 0.15
    dropout_rate: float = 0.05
    dropout_s: float = 0.5
    trigger_reliability: float = 0.95
    trigger_latency_s: float = 0.5
    levels: int = 2
    max_axes: int = 2
    axis_switch_s: float = 0.3

    @classmethod
    def sample(cls, rng: np.random.Generator) -> EmgParams:
        """One trial's EMG user: delay 0.2–0.4 s, noise 20–32 %, low-pass 1–2 Hz, threshold
        0.1–0.2, dropouts 3–8 %/s, trigger 85–97 % after 0.4–0.7 s, axis switch 0.2–0.6 s,
        vision σ 2–6 mm, speed 0.6–1, patience 1.5–3.5 s."""
        return cls(
            **_person(rng, (0.2, 0.4), (0.20, 0.32), (6.0, 14.0)),
            lowpass_hz=_u(rng, 1.0, 2.0),
            threshold=_u(rng, 0.10, 0.20),
            dropout_rate=_u(rng, 0.03, 0.08),
            trigger_reliability=_u(rng, 0.85, 0.97),
            trigger_latency_s=_u(rng, 0.4, 0.7),
            axis_switch_s=_u(rng, 0.2, 0.6),
        )


@dataclass(frozen=True)
class DirectParams:
    """Mode switching of the direct-control user ("direct" in docs/sim.md, §3.4.4).

    Attributes
    ----------
    switch_s : tuple of float
        Range of the time one mode switch costs, s (reference 1–2 s).
    notice_force : float
        Lateral force at which the user notices a strain while pulling, N.
    """

    switch_s: tuple[float, float] = (1.0, 2.0)
    notice_force: float = 20.0


def sample_params(name: str, rng: np.random.Generator) -> UserParams:
    """One trial's parameters of user model ``name`` (``spacemouse``, ``emg``; ``direct`` is
    the spacemouse person)."""
    if name in ("spacemouse", "direct"):
        return SpaceMouseParams.sample(rng)
    if name == "emg":
        return EmgParams.sample(rng)
    raise ArgumentError(f"user: unknown user model {name!r} (choose from {', '.join(USER_MODELS)})")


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
    params : UserParams, optional
        One trial's person; when given it sets ``delay``, ``noise`` and the direction error.
    """

    name = "base"

    def __init__(
        self,
        seed: int,
        dt: float = 1.0 / 30.0,
        delay: float = 0.2,
        noise: float = 0.03,
        direction_error_deg: float = 10.0,
        params: UserParams | None = None,
    ) -> None:
        if params is None:
            params = UserParams(delay, noise, direction_error_deg)
        self.params = params
        self.rng = np.random.default_rng(seed)
        self.dt = float(dt)
        self.noise = float(params.noise)
        self.max_err = math.radians(params.direction_error_deg)
        n = max(1, int(round(params.delay_s / dt))) + 1  # the output is n - 1 cycles old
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
    """Precise 3-axis joystick user (reference: 0.2 s delay, 3 % noise, ±10° direction error)."""

    name = "spacemouse"

    def __init__(
        self, seed: int, dt: float = 1.0 / 30.0, params: SpaceMouseParams | None = None
    ) -> None:
        super().__init__(seed, dt, params=params or SpaceMouseParams())


class EmgUser(UserModel):
    """EMG decoder user: low-pass, noisy, thresholded, quantised, at most ``max_axes`` axes at a
    time (changing them costs ``axis_switch_s``), dropouts and a laggy, unreliable trigger."""

    name = "emg"

    def __init__(self, seed: int, dt: float = 1.0 / 30.0, params: EmgParams | None = None) -> None:
        p = params or EmgParams()
        super().__init__(seed, dt, params=p)
        self.p = p
        self._lp = np.zeros(3)
        self._a = 1.0 - math.exp(-2 * math.pi * p.lowpass_hz * dt)
        self._dropout = 0.0
        n = max(1, int(round(p.trigger_latency_s / dt))) + 1
        self._tq = deque([False] * n, maxlen=n)
        self._retry = 0.0
        self._axes: frozenset[int] = frozenset()
        self._switching = 0.0
        self.axis_switches = 0

    def _limit_axes(self, out: NDArray[np.float64]) -> NDArray[np.float64]:
        active = [i for i in np.argsort(-np.abs(out)) if out[i] != 0.0][: self.p.max_axes]
        want = frozenset(int(i) for i in active)
        if want and not want <= self._axes and self._switching <= 0:
            self._switching = self.p.axis_switch_s  # re-focus on other muscles
            self._axes = want
            self.axis_switches += 1
        if self._switching > 0:
            self._switching -= self.dt
            return np.zeros(3)
        keep = np.zeros(3)
        for i in self._axes:
            keep[i] = out[i]
        return keep

    def command(self, intention: NDArray[np.float64], trigger: bool) -> tuple[NDArray, bool]:
        p = self.p
        u, _ = super().command(intention, False)
        self._lp += self._a * (u - self._lp)
        out = np.where(np.abs(self._lp) < p.threshold, 0.0, self._lp)
        out = np.sign(out) * np.ceil(np.abs(out) * p.levels - 1e-9) / p.levels
        out = self._limit_axes(out)
        if self._dropout > 0:
            self._dropout -= self.dt
            out = np.zeros(3)
        elif self.rng.random() < p.dropout_rate * self.dt:
            self._dropout = p.dropout_s
        # trigger: an attempt succeeds with the decoder's reliability; failures retry after 1 s
        fire = False
        if trigger and self._retry <= 0:
            fire = self.rng.random() < p.trigger_reliability
            self._retry = 1.0 if not fire else 0.6
        self._retry -= self.dt
        self._tq.append(fire)
        return np.clip(out, -1, 1), self._tq[0]


class DirectUser:
    """A user in direct control: the interface model without a skill ("direct" in docs/sim.md).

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
        notice_force: float = DirectParams.notice_force,
        params: DirectParams | None = None,
    ) -> None:
        self.params = params or DirectParams(notice_force=notice_force)
        notice_force = self.params.notice_force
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
            self._busy = self.rng.uniform(*self.params.switch_s)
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


def make_user(
    name: str, seed: int, dt: float = 1.0 / 30.0, params: UserParams | None = None
) -> UserModel:
    """Interface model by name (``spacemouse``, ``emg``; ``direct`` gives a spacemouse).

    ``params`` is one trial's person (:func:`sample_params`); default: the reference values.
    """
    if name in ("spacemouse", "direct"):
        return SpaceMouseUser(seed, dt, params)  # type: ignore[arg-type]
    if name == "emg":
        return EmgUser(seed, dt, params)  # type: ignore[arg-type]
    raise ArgumentError(f"user: unknown user model {name!r} (choose from {', '.join(USER_MODELS)})")
