"""What one SCT step exchanges with the robot (§4.5): :class:`RobotStatus` in,
:class:`StepResult` out, with the typed :class:`Event` family of what happened in the step.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "RobotStatus",
    "StepResult",
    "Event",
    "Enter",
    "EeConfig",
    "TransitionTaken",
    "Blocked",
    "ForceWall",
    "Exit",
    "CorrectionStart",
    "CorrectionEnd",
]


@dataclass(frozen=True, kw_only=True)
class Event:
    """Something that happened in an SCT step, at time ``t`` (s).

    Each kind is a frozen subclass with its own fields and a class-level ``type`` name. Events
    also read like the mappings they replace (``event["type"]``, ``event["to"]``,
    :meth:`to_dict`), so code written against ``{"type": ..., "t": ...}`` dicts keeps working.
    """

    type: ClassVar[str] = "event"
    #: Field name → mapping key where they differ (``from`` is a Python keyword).
    _KEYS: ClassVar[dict[str, str]] = {}
    t: float

    def to_dict(self) -> dict[str, Any]:
        """``{"type": ..., <fields>..., "t": ...}`` (the historical dict form)."""
        d: dict[str, Any] = {"type": self.type}
        for f in fields(self):
            if f.name != "t":
                d[self._KEYS.get(f.name, f.name)] = getattr(self, f.name)
        d["t"] = self.t
        return d

    def __getitem__(self, key: str) -> Any:
        try:
            return self.to_dict()[key]
        except KeyError:
            raise KeyError(f"{type(self).__name__} event has no {key!r}") from None

    def get(self, key: str, default: Any = None) -> Any:
        return self.to_dict().get(key, default)

    def keys(self) -> Iterator[str]:
        return iter(self.to_dict())


@dataclass(frozen=True, kw_only=True)
class Enter(Event):
    """A state was entered (also at the start of the skill)."""

    type: ClassVar[str] = "enter"
    state: str


@dataclass(frozen=True, kw_only=True)
class EeConfig(Event):
    """The entered state sets another finger configuration (``EE_config``)."""

    type: ClassVar[str] = "ee_config"
    config: str
    params: dict[str, Any]


@dataclass(frozen=True, kw_only=True)
class TransitionTaken(Event):
    """Transition number ``transition`` of state ``from_state`` fired (§4.4.4)."""

    type: ClassVar[str] = "transition"
    _KEYS: ClassVar[dict[str, str]] = {"from_state": "from"}
    from_state: str
    to: str
    transition: int | None


@dataclass(frozen=True, kw_only=True)
class Blocked(Event):
    """A transition holds but waits for the interpolator (``gap`` m, §4.4.4.1)."""

    type: ClassVar[str] = "blocked"
    state: str
    to: str
    gap: float


@dataclass(frozen=True, kw_only=True)
class ForceWall(Event):
    """A maximum-force virtual wall stopped motion along world ``axis`` (§4.4.1); ``force`` N."""

    type: ClassVar[str] = "force_wall"
    axis: str
    force: float


@dataclass(frozen=True, kw_only=True)
class Exit(Event):
    """The skill reached ``exit``."""

    type: ClassVar[str] = "exit"


@dataclass(frozen=True, kw_only=True)
class CorrectionStart(Event):
    """Target pose correction began (§4.6) for ``entity`` bound to ``instance``."""

    type: ClassVar[str] = "correction_start"
    entity: str
    instance: str


@dataclass(frozen=True, kw_only=True)
class CorrectionEnd(Event):
    """Target pose correction ended; ``pose`` (4, 4) is the corrected ``obj2world``."""

    type: ClassVar[str] = "correction_end"
    entity: str
    instance: str
    pose: NDArray[np.float64]


@dataclass
class RobotStatus:
    """What the robot reports at one SCT cycle (all optional).

    Attributes
    ----------
    ee_frame : ndarray (4, 4) or None
        E_FRAME, the frame interpolator's output (§3.4.5). When None, E_SCT(t−1) stands in.
    ee_measured : ndarray (4, 4) or None
        E_MEASURED. When None, ``ee_frame`` stands in.
    wrench : ndarray (6,) or None
        ``[fx, fy, fz, tx, ty, tz]`` exerted BY the environment ON the end-effector, world frame
        (N, N·m). When None, zeros.
    fingers : str or None
        Current finger configuration name reported by the hand.
    gripper : float or None
        Gripper opening, for the simulator's own bookkeeping.
    """

    ee_frame: NDArray[np.float64] | None = None
    ee_measured: NDArray[np.float64] | None = None
    wrench: NDArray[np.float64] | None = None
    fingers: str | None = None
    gripper: float | None = None


@dataclass
class StepResult:
    """Output of one :meth:`SkillInstance.step`.

    Attributes
    ----------
    ee_target : ndarray (4, 4)
        E_SCT(t), to send to the frame interpolator.
    state : str
        Active state after the step (``"exit"`` when done).
    events : list of Event
        State changes and other events of this step (:class:`Enter`, :class:`EeConfig`,
        :class:`TransitionTaken`, :class:`Blocked`, :class:`ForceWall`, :class:`Exit`,
        :class:`CorrectionStart`, :class:`CorrectionEnd`), each with ``type`` and ``t``.
    ee_config : str or None
        Finger configuration name of the active state (``EE_config.config_name``).
    ee_config_params : dict
        That configuration's settings from the object database (``{fingers: open}``).
    torque_safety_level : str
        ``low`` | ``default`` | ``high`` (§4.4.1, §3.4.3).
    max_force : dict or None
        Active virtual walls ``{x: (lo, hi), ...}`` in N (force applied to the environment).
    velocity_limits : tuple of float
        ``(k_trans m/s, k_rot rad/s)`` of the active state.
    parameters : dict
        All effective parameters of the active state (stiffness, whole-body mode … pass through).
    done : bool
        True once ``exit`` is reached.
    blocked : bool
        True while a transition waits for the interpolator transition condition.
    correcting : bool
        True in target pose correction mode.
    """

    ee_target: NDArray[np.float64]
    state: str
    events: list[Event]
    ee_config: str | None
    ee_config_params: dict[str, Any]
    torque_safety_level: str
    max_force: dict[str, tuple[float, float]] | None
    velocity_limits: tuple[float, float]
    parameters: dict[str, Any]
    done: bool
    blocked: bool = False
    correcting: bool = False
    t: float = 0.0
