"""Reference parameters of the simulated EDAN in one place (documented in docs/sim.md).

Frozen dataclasses with documented defaults: the impedance (eq. 3.1–3.5), the wrench
estimate's noise, the safety stop levels (§3.4.3), and :func:`impedance_wrench`, the one
wrench estimate the demonstrator and the engine share. Success thresholds live with their task
(:mod:`sctlearn.sim.tasks`), user parameters with their user model (:mod:`sctlearn.sim.users`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sctlearn._rotations import rot_log1

__all__ = [
    "Impedance",
    "WrenchNoise",
    "SafetyLevels",
    "IMPEDANCE",
    "WRENCH_NOISE",
    "SAFETY",
    "WRENCH_SIGN",
    "impedance_wrench",
]

#: The reported wrench is ``WRENCH_SIGN · (K·(x_desired − x_measured) + carried weight)``.
#: With −1 it is the wrench the environment exerts ON the end-effector (docs/conventions.md,
#: ``sctlearn.sct.RobotStatus.wrench``): pressing down on a table gives ``fz > 0``, holding a
#: 0.5 kg bottle in free air gives ``fz ≈ −4.9 N``.
WRENCH_SIGN = -1.0


@dataclass(frozen=True)
class Impedance:
    """Cartesian impedance of the arm (eq. 3.1–3.5; reference: 1000 N/m, 100 N·m/rad, critical).

    Attributes
    ----------
    k_trans : float
        Translational stiffness, N/m.
    k_rot : float
        Rotational stiffness, N·m/rad.
    damping_ratio : float
        Damping ratio ζ of ``D = 2ζ·sqrt(K·Λ)`` (1 = critically damped).
    k_null : float
        Stiffness of the elbow null-space task, N·m/rad per joint (MuJoCo backend).
    """

    k_trans: float = 1000.0
    k_rot: float = 100.0
    damping_ratio: float = 1.0
    k_null: float = 10.0

    @property
    def stiffness(self) -> NDArray[np.float64]:
        """``(6,)`` diagonal stiffness ``[k_trans]*3 + [k_rot]*3``."""
        return np.array([self.k_trans] * 3 + [self.k_rot] * 3)


@dataclass(frozen=True)
class WrenchNoise:
    """Estimation error of the wrench (thesis §4.4.2: "fluctuating within [-3, 3] N").

    Attributes
    ----------
    force : float
        Half-width of the uniform force error, N.
    torque : float
        Half-width of the uniform torque error, N·m.
    tau : float
        Correlation time of the slowly drifting error, s.
    """

    force: float = 3.0
    torque: float = 0.3
    tau: float = 5.0


@dataclass(frozen=True)
class SafetyLevels:
    """Force thresholds (N) of the safety stop (§3.4.3) per ``torque_safety_level``.

    Attributes
    ----------
    default, normal, low, high : float
        Threshold of each level, N (reference: 40 N, 60 N with ``high``).
    recovery_s : float
        Time the arm stays maximally compliant after a stop before it tracks again, s
        (counted in the trial's time).
    """

    default: float = 40.0
    normal: float = 40.0
    low: float = 25.0
    high: float = 60.0
    recovery_s: float = 1.0

    def threshold(self, level: str | None) -> float:
        """Force threshold of ``level`` (unknown or None: the default), N."""
        if level in ("default", "normal", "low", "high"):
            return float(getattr(self, str(level)))
        return self.default


IMPEDANCE = Impedance()
WRENCH_NOISE = WrenchNoise()
SAFETY = SafetyLevels()


def impedance_wrench(
    desired: NDArray[np.float64],
    measured: NDArray[np.float64],
    stiffness: NDArray[np.float64],
    carried_weight: float = 0.0,
) -> NDArray[np.float64]:
    """Wrench the environment exerts on the end-effector, from the impedance spring.

    ``WRENCH_SIGN · (K·[p_D − p_M, log(R_D R_Mᵀ)] + [0, 0, m·g, 0, 0, 0])`` — the static
    part of eq. 3.1 (the spring of the Cartesian impedance, stretched by the contact).

    Parameters
    ----------
    desired, measured : (4, 4) arrays
        ``ee2world`` the controller aims at and where the hand is, m.
    stiffness : (6,) array
        Diagonal stiffness, N/m and N·m/rad.
    carried_weight : float
        Weight of a held object off its support, N (acts along −z on the hand).

    Returns
    -------
    (6,) array
        World frame, N and N·m.
    """
    dev = np.empty(6)
    dev[:3] = desired[:3, 3] - measured[:3, 3]
    dev[3:] = rot_log1(desired[:3, :3] @ measured[:3, :3].T)
    w = stiffness * dev
    w[2] += carried_weight
    return WRENCH_SIGN * w
