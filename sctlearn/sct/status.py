"""What one SCT step exchanges with the robot (§4.5): :class:`RobotStatus` in,
:class:`StepResult` out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["RobotStatus", "StepResult"]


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
    events : list of dict
        State changes and other events of this step, each with ``type`` (``enter``,
        ``transition``, ``blocked``, ``force_wall``, ``exit``, ``correction_start``,
        ``correction_end``) and ``t``.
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
    events: list[dict[str, Any]]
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
