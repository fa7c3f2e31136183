"""The 1 kHz frame interpolator between the 30 Hz SCT and the controller (thesis §3.4.5).

Each SCT period the interpolator receives a new target ``E_SCT`` and produces the 1 kHz
samples of ``E_FRAME`` up to the next target, in closed form and as one vectorised batch:

1. piece-wise linear interpolation (linear in position, slerp in rotation) from the current
   interpolated pose towards the target over ``T_q = max(T_m, T_s)``, where ``T_m`` is the
   shortest time that respects the translation / rotation velocity limits and ``T_s`` the SCT
   sample time;
2. a critically damped second-order filter (two identical first-order stages, both with a
   non-negative impulse response, so the filtered velocity never exceeds the limits of its
   input) smooths the velocity discontinuities. Rotations are filtered in the tangent space of
   the filter's rotation at the start of the period.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.signal import lfilter

from sctlearn import se3
from sctlearn._rotations import rot_exp, rot_log, rot_log1
from sctlearn.errors import ArgumentError

try:  # the C routine lfilter calls for a first-order filter with initial conditions
    from scipy.signal._sigtools import _linear_filter
except ImportError:  # pragma: no cover - another SciPy layout: the public function
    _linear_filter = None

__all__ = ["FrameInterpolator"]


def _first_order(
    b: NDArray[np.float64], a: NDArray[np.float64], x: NDArray[np.float64], zi: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``lfilter(b, a, x, axis=0, zi=zi)[0]`` for float64 ``b`` (1,), ``a`` (2,), ``x`` (n, 6)
    and ``zi`` (1, 6): the same C routine, without the wrapper's per-call argument checks
    (a third of a period's time)."""
    if _linear_filter is None:
        return lfilter(b, a, x, axis=0, zi=zi)[0]
    return _linear_filter(b, a, x, 0, zi)[0]


def _poses(R: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Poses ``(n, 4, 4)`` from rotations ``(n, 3, 3)`` and positions ``(n, 3)`` (as
    :func:`sctlearn.se3.make_pose`)."""
    H = np.zeros((R.shape[0], 4, 4))
    H[:, :3, :3] = R
    H[:, :3, 3] = p
    H[:, 3, 3] = 1.0
    return H


class FrameInterpolator:
    """Velocity-limited frame interpolator with a second-order output filter (§3.4.5).

    Parameters
    ----------
    start : array_like, shape (4, 4)
        Initial pose (all internal states start here).
    v_max : float
        Translational velocity limit, m/s.
    w_max : float
        Rotational velocity limit, rad/s.
    rate : float
        Output rate, Hz (1000).
    sct_rate : float
        Rate at which targets arrive, Hz (30); ``T_s = 1 / sct_rate``.
    tau : float
        Time constant (s) of each of the two first-order filter stages.
    """

    def __init__(
        self,
        start: npt.ArrayLike,
        v_max: float = 0.1,
        w_max: float = 0.5,
        rate: float = 1000.0,
        sct_rate: float = 30.0,
        tau: float = 0.01,
    ) -> None:
        if v_max <= 0 or w_max <= 0:
            raise ArgumentError(
                f"interpolator: velocity limits must be positive ({v_max}, {w_max})"
            )
        if rate <= 0 or sct_rate <= 0 or rate < sct_rate:
            raise ArgumentError(f"interpolator: bad rates {rate} Hz / {sct_rate} Hz")
        H = se3.check_poses(start, "interpolator start")
        self.v_max = float(v_max)
        self.w_max = float(w_max)
        self.rate = float(rate)
        self.sct_rate = float(sct_rate)
        self.dt = 1.0 / self.rate
        self.tau = float(tau)
        self._a = 1.0 - np.exp(-self.dt / self.tau) if tau > 0 else 1.0
        self._b_f = np.atleast_1d(np.asarray([self._a], dtype=np.float64))
        self._a_f = np.atleast_1d(np.asarray([1.0, -(1.0 - self._a)], dtype=np.float64))
        self.linear = H.copy()  # piece-wise linear (unfiltered) pose
        self.stage1 = H.copy()  # first filter stage
        self.output = H.copy()  # E_FRAME (second stage)
        self._frac = 0.0  # fractional sample carry so the mean period is exact

    def reset(self, pose: npt.ArrayLike) -> None:
        """Jump all states to ``pose`` (used after a safety stop / reconfiguration)."""
        H = se3.check_poses(pose, "interpolator pose")
        self.linear = H.copy()
        self.stage1 = H.copy()
        self.output = H.copy()

    def samples_per_period(self) -> int:
        """Number of 1 kHz samples in the next SCT period (33 or 34 at 30 Hz)."""
        exact = self.rate / self.sct_rate + self._frac
        n = int(np.floor(exact + 1e-9))
        self._frac = exact - n
        return max(n, 1)

    def period(
        self,
        target: npt.ArrayLike,
        n: int | None = None,
        v_max: float | None = None,
        w_max: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Advance one SCT period towards ``target``.

        Parameters
        ----------
        target : array_like, shape (4, 4)
            ``E_SCT`` of this period.
        n : int, optional
            Number of output samples (default: :meth:`samples_per_period`).
        v_max, w_max : float, optional
            Limits for this period (a state's ``k_trans`` / ``k_rot``); defaults to the
            interpolator's.

        Returns
        -------
        linear : ndarray, shape (n, 4, 4)
            Piece-wise linear samples (before the filter).
        frame : ndarray, shape (n, 4, 4)
            Filtered samples ``E_FRAME`` at ``dt`` spacing; ``frame[-1]`` is the new output.
        """
        T = np.asarray(target, dtype=np.float64)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            se3.check_poses(T, "interpolator target")  # raises the typed error
        if n is None:
            n = self.samples_per_period()
        v = self.v_max if v_max is None else min(float(v_max), self.v_max)
        w = self.w_max if w_max is None else min(float(w_max), self.w_max)
        P = self.linear
        dp = T[:3, 3] - P[:3, 3]
        d = math.sqrt(float(dp @ dp))  # = np.linalg.norm (sqrt of the dot product)
        r_rel = rot_log1(T[:3, :3] @ P[:3, :3].T)
        theta = math.sqrt(float(r_rel @ r_rel))
        T_m = max(d / v, theta / w)
        T_q = max(T_m, 1.0 / self.sct_rate)
        s = np.minimum(1.0, np.arange(1, n + 1) * self.dt / T_q)
        lin_p = P[:3, 3] + s[:, None] * dp
        lin_R = rot_exp(s[:, None] * r_rel) @ P[:3, :3]
        linear = _poses(lin_R, lin_p)
        self.linear = linear[-1].copy()

        # second-order filter (two first-order stages), positions and tangent rotations
        a = self._a
        R_ref = self.output[:3, :3]
        x = np.empty((n, 6))
        x[:, :3] = lin_p
        x[:, 3:] = rot_log(lin_R @ R_ref.T)
        zi = np.zeros((1, 6))
        zi[0, :3] = self.stage1[:3, 3]
        zi[0, 3:] = rot_log1(self.stage1[:3, :3] @ R_ref.T)
        y1 = _first_order(self._b_f, self._a_f, x, (1.0 - a) * zi)
        zi[0, :3] = self.output[:3, 3]
        zi[0, 3:] = 0.0
        y2 = _first_order(self._b_f, self._a_f, y1, (1.0 - a) * zi)
        frame = _poses(rot_exp(y2[:, 3:]) @ R_ref, y2[:, :3])
        stage1 = np.eye(4)
        stage1[:3, :3] = rot_exp(y1[-1, 3:]) @ R_ref  # one vector: the scalar path
        stage1[:3, 3] = y1[-1, :3]
        self.stage1 = stage1
        self.output = frame[-1].copy()
        return linear, frame

    def distance_to(self, target: npt.ArrayLike) -> float:
        """``Dist`` (eq. 6.1) between ``target`` and the current ``E_FRAME``."""
        return float(se3.dist(np.asarray(target, dtype=np.float64), self.output))
