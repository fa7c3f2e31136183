"""Simulated users: a task intention turned into 3-axis commands by an interface model.

The *intention* is an ideal command ``u* ∈ [-1, 1]³`` (and a wish to press the trigger)
computed each SCT cycle by a task policy (:mod:`sctlearn.sim.runner`). The interface model
degrades it the way a real interface does (the reference parameters of docs/sim.md, all seeded):

* ``spacemouse`` — precise: ≈ 0.2 s reaction delay, 3 % noise, a slowly varying direction
  error of at most ±10°, reliable trigger after the same delay;
* ``emg`` — a trained user of the EMG interface (§3.3.1): a continuous, proportional command
  (12 % noise, 2.5 Hz bandwidth, 0.25 s delay, an activity threshold of 0.1 on its norm,
  efforts beyond the GP's training range decoding as null, rare dropouts) and an LDA trigger
  decoded with 95 % reliability after 0.4 s; ``emg_novice`` — the same decoder driven by a
  person without practice (§5.1 P-C: noisier, more cross-talk, slower, an unreliable trigger
  with false positives, pushing harder than the decoder's range when the robot does not move,
  §5.4). Every figure is an assumption with its reasoning in docs/sim.md;
* ``direct`` — the spacemouse user operating the arm without a skill: one of translation /
  rotation / gripper at a time, each mode switch costs 1–2 s of no command
  (:class:`DirectUser`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn._rotations import rot_exp
from sctlearn.errors import ArgumentError

__all__ = [
    "USER_MODELS",
    "UserParams",
    "SpaceMouseParams",
    "EmgParams",
    "EMG_PROFILES",
    "EMG_RANGES",
    "NOVICE",
    "DirectParams",
    "UserModel",
    "SpaceMouseUser",
    "EmgUser",
    "DirectUser",
    "make_user",
    "sample_params",
]

#: User model names: ``emg`` is the trained EMG user, ``emg_novice`` one without practice
#: (:data:`EMG_PROFILES`).
USER_MODELS = ("spacemouse", "emg", "emg_novice", "direct")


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
    min_command : float
        Smallest command (Euclidean norm) the person gives when they want the hand to move:
        a person who knows the interface's activity threshold stays above it (0: none).
    """

    delay_s: float = 0.2
    noise: float = 0.03
    direction_error_deg: float = 10.0
    vision_sigma_m: float = 0.004
    speed: float = 1.0
    patience_s: float = 2.5
    uses_correction: bool = True
    give_up_s: float = 35.0
    min_command: float = 0.0


@dataclass(frozen=True)
class SpaceMouseParams(UserParams):
    """A 3-axis joystick user ("spacemouse" in docs/sim.md); defaults: the reference values."""

    @classmethod
    def sample(cls, rng: np.random.Generator) -> SpaceMouseParams:
        """One trial's person: delay 0.15–0.35 s, noise 2–5 %, direction error 5–12°,
        vision σ 2–6 mm, speed 0.6–1, patience 1.5–3.5 s."""
        return cls(**_person(rng, (0.15, 0.35), (0.02, 0.05), (5.0, 12.0)))


#: The experience profiles of the EMG person (:attr:`EmgParams.experience`, thesis §5.1, §5.4).
EMG_PROFILES = ("trained", "novice")


@dataclass(frozen=True)
class EmgParams(UserParams):
    """An EMG-interface user ("EMG" in docs/sim.md, thesis §3.3.1); defaults: a trained user.

    The interface (§3.3.1) decodes surface-EMG activity into a *continuous* (proportional) 3D
    command by Gaussian-process regression and a binary trigger by an LDA classifier. The
    thesis gives no figures for its noise, bandwidth or delay, so every number below is an
    assumption (docs/sim.md "The EMG person" gives the reasoning); what the thesis does say is
    modelled: an activity threshold gating the command (Fig. 3.4 C), noisy commands (§4.2.2,
    §5.1.3), signals stronger than the GP's training range decoding as null (§5.4), and
    experience deciding success (§5.1: P-A, an expert, completed every shared-control task
    with EMG, P-C, without experience, none; §5.4: meaningful evaluation needs users familiar
    with the interface). :attr:`experience` names the profile the ranges were drawn from.

    Attributes
    ----------
    experience : {"trained", "novice"}
        Profile (:data:`EMG_PROFILES`): ``trained`` — hours of practice with the interface
        (P-A; the user the issues' EMG goals describe); ``novice`` — no practice (P-C).
    rest_noise : float
        σ per axis of the decoded command with the muscles at rest (baseline activity),
        in command units.
    lowpass_hz : float
        Bandwidth of the decoded command (first-order low-pass), Hz.
    threshold : float
        Activity threshold: a decoded command whose norm is below it reads zero (the GUI's
        "activity threshold exceeded" circle, Fig. 3.4 C).
    gp_range : float
        Largest effort (max-norm of the intended command) inside the GP's training
        distribution; stronger signals decode as null (§5.4).
    overdrive : float
        Effort (max-norm) the person gives when the robot does not move as they wish, as a
        multiple of the full command; ``1`` — they know stronger signals decode as null
        (trained); above ``gp_range`` it nulls the command (novice, §5.4).
    dropout_rate : float
        Rate at which dropouts (the decoder loses the muscle pattern) start, 1/s.
    dropout_s : float
        Length of a dropout, s.
    trigger_reliability : float
        Probability that a trigger attempt is decoded.
    trigger_latency_s : float
        Latency of the decoded trigger, s.
    false_trigger_rate : float
        Rate of spurious triggers while the person drives a command (the LDA confusing a
        movement pattern with the trigger class), 1/s.
    """

    # the person driving the decoder
    delay_s: float = 0.25
    noise: float = 0.12
    direction_error_deg: float = 10.0
    min_command: float = 0.13
    overdrive: float = 1.0
    # the decoder: rest noise, bandwidth, activity threshold, training range
    rest_noise: float = 0.03
    lowpass_hz: float = 2.5
    threshold: float = 0.10
    gp_range: float = 1.0
    # losing the pattern
    dropout_rate: float = 0.01
    dropout_s: float = 0.3
    # the LDA trigger
    trigger_reliability: float = 0.95
    trigger_latency_s: float = 0.4
    false_trigger_rate: float = 0.0
    # the profile the ranges were drawn from
    experience: str = "trained"

    @classmethod
    def sample(cls, rng: np.random.Generator, experience: str = "trained") -> EmgParams:
        """One trial's EMG user of profile ``experience``: the ranges of :data:`EMG_RANGES`.

        Both profiles also draw vision σ 2–6 mm, speed 0.6–1, patience 1.5–3.5 s; a trained
        person gives at least 1.3× the activity threshold they know (``min_command``), a
        novice does not know it.
        """
        r = _profile(experience)
        person = _person(rng, r.pop("delay_s"), r.pop("noise"), r.pop("direction_error_deg"))
        drawn = {n: v if isinstance(v, float) else _u(rng, *v) for n, v in r.items()}
        return cls._of_profile(experience, {**person, **drawn})

    @classmethod
    def _of_profile(cls, experience: str, values: dict[str, Any]) -> EmgParams:
        """The person of profile ``experience`` with the field ``values`` (and
        ``threshold_margin``: ``min_command = margin · threshold``)."""
        margin = values.pop("threshold_margin")
        return cls(**values, experience=experience, min_command=margin * values["threshold"])


#: What each EMG profile draws per trial, ``field: (trained, novice)``, each a ``(lo, hi)``
#: range or a fixed value (docs/sim.md "The EMG person" gives each one's source; all are
#: assumptions except where a thesis section is named there). ``threshold_margin`` sets
#: ``min_command = margin · threshold``.
EMG_RANGES: dict[str, tuple[Any, Any]] = {
    "delay_s": ((0.2, 0.35), (0.3, 0.5)),
    "noise": ((0.08, 0.15), (0.25, 0.40)),
    "direction_error_deg": ((6.0, 12.0), (15.0, 30.0)),
    "rest_noise": ((0.02, 0.04), (0.04, 0.08)),
    "lowpass_hz": ((2.0, 3.0), (2.0, 3.0)),
    "threshold": ((0.08, 0.12), (0.08, 0.12)),
    "threshold_margin": (1.3, 0.0),
    "overdrive": (1.0, (1.3, 1.8)),
    "dropout_rate": ((0.005, 0.02), (0.03, 0.08)),
    "dropout_s": (0.3, 0.5),
    "trigger_reliability": ((0.92, 0.98), (0.65, 0.85)),
    "trigger_latency_s": ((0.3, 0.5), (0.5, 0.8)),
    "false_trigger_rate": (0.0, (0.01, 0.03)),
}


def _profile(experience: str) -> dict[str, Any]:
    """The entries of :data:`EMG_RANGES` for profile ``experience`` (:data:`EMG_PROFILES`)."""
    if experience not in EMG_PROFILES:
        names = ", ".join(EMG_PROFILES)
        raise ArgumentError(f"experience: unknown EMG profile {experience!r} (choose from {names})")
    k = EMG_PROFILES.index(experience)
    return {name: ranges[k] for name, ranges in EMG_RANGES.items()}


def _nominal(experience: str) -> EmgParams:
    """The middle of a profile's ranges (its reference person)."""
    mid = {n: v if isinstance(v, float) else 0.5 * sum(v) for n, v in _profile(experience).items()}
    return EmgParams._of_profile(experience, mid)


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
    """One trial's parameters of user model ``name`` (``spacemouse``, ``emg`` — trained,
    ``emg_novice``; ``direct`` is the spacemouse person)."""
    if name in ("spacemouse", "direct"):
        return SpaceMouseParams.sample(rng)
    if name == "emg":
        return EmgParams.sample(rng, "trained")
    if name == "emg_novice":
        return EmgParams.sample(rng, "novice")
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


#: The nominal novice EMG user (the middle of the ``novice`` ranges of :data:`EMG_RANGES`).
NOVICE = _nominal("novice")


class EmgUser(UserModel):
    """EMG interface user (§3.3.1): a continuous, proportional 3D command decoded from muscle
    activity, and an LDA-decoded trigger.

    Per SCT cycle the person's effort (the intention, after the reaction delay) goes through
    the decoder: an effort beyond ``gp_range`` (max-norm) lies outside the GP's training
    distribution and decodes as null (§5.4); otherwise the decoded command is the effort with
    cross-talk (the slowly varying direction error), noise proportional to it plus the rest
    noise, low-passed at ``lowpass_hz``; a command whose norm is below the activity threshold
    reads zero (Fig. 3.4 C); during a dropout the output is zero. The trigger: an attempt is
    decoded with ``trigger_reliability`` after ``trigger_latency_s`` (a missed attempt is
    retried after 1 s), and while the person drives a command, spurious triggers occur at
    ``false_trigger_rate``.
    """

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
        #: Cycles whose effort was outside the GP's training range (decoded as null).
        self.saturated = 0
        #: Spurious triggers decoded so far.
        self.false_triggers = 0

    def command(self, intention: NDArray[np.float64], trigger: bool) -> tuple[NDArray, bool]:
        p = self.p
        self._u.append(np.asarray(intention, float).copy())  # effort: not clipped
        effort = self._u[0]
        mag = float(np.abs(effort).max())
        R = self._direction_error()
        if mag > p.gp_range + 1e-9:
            decoded = np.zeros(3)  # outside the training distribution: null (§5.4)
            self.saturated += 1
        else:
            decoded = R @ effort + self.noise * mag * self.rng.normal(size=3)
        decoded = decoded + p.rest_noise * self.rng.normal(size=3)
        self._lp += self._a * (decoded - self._lp)
        out = self._lp.copy() if float(np.linalg.norm(self._lp)) >= p.threshold else np.zeros(3)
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
        elif (
            not trigger
            and p.false_trigger_rate > 0
            and float(np.linalg.norm(out)) > 0
            and self.rng.random() < p.false_trigger_rate * self.dt
        ):
            fire = True
            self.false_triggers += 1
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
    """Interface model by name (``spacemouse``, ``emg``, ``emg_novice``; ``direct`` gives a
    spacemouse).

    ``params`` is one trial's person (:func:`sample_params`); default: the reference values
    (for ``emg_novice`` the middle of the novice ranges).
    """
    if name in ("spacemouse", "direct"):
        return SpaceMouseUser(seed, dt, params)  # type: ignore[arg-type]
    if name == "emg":
        return EmgUser(seed, dt, params)  # type: ignore[arg-type]
    if name == "emg_novice":
        return EmgUser(seed, dt, params or NOVICE)  # type: ignore[arg-type]
    raise ArgumentError(f"user: unknown user model {name!r} (choose from {', '.join(USER_MODELS)})")
