"""Small-array rotation maps for the inner loops of the SCT runtime and the simulator.

``sctlearn.se3`` goes through scipy, whose per-call overhead (~0.1 ms) dominates when a loop
converts one 3×3 matrix at a time. These are the same maps written with plain numpy for one
rotation (``rot_log1``) or a batch (``rot_exp``, ``rot_log``); ``tests/sim`` and
``tests/sct`` check them against ``se3.so3_log`` / ``se3.so3_exp`` (including angles near 0
and π).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["rot_log1", "rot_log", "rot_exp"]


def rot_log1(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector ``(3,)`` of one rotation matrix ``(3, 3)``; angle in [0, π]."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    theta = math.acos(c)
    if theta < 1e-6:
        return 0.5 * v
    if theta < math.pi - 1e-3:
        return v * (theta / (2.0 * math.sin(theta)))
    # near π: axis from the symmetric part (largest diagonal), sign from the skew part
    B = 0.5 * (R + R.T) - c * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    axis = B[k] / math.sqrt(max(B[k, k], 1e-300))
    axis /= np.linalg.norm(axis)
    if float(axis @ v) < 0:
        axis = -axis
    # refine the angle with the skew part for accuracy away from exactly π
    s = 0.5 * float(np.linalg.norm(v))
    theta = math.atan2(s, c)
    return axis * theta


def rot_exp(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 3, 3)`` from rotation vectors ``(..., 3)`` (Rodrigues)."""
    w = np.asarray(w, dtype=np.float64)
    th = np.linalg.norm(w, axis=-1)
    small = th < 1e-8
    t = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th * th / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - th * th / 24.0, (1.0 - np.cos(t)) / (t * t))
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    R = np.empty((*w.shape[:-1], 3, 3))
    R[..., 0, 0] = 1.0 - b * (y * y + z * z)
    R[..., 0, 1] = -a * z + b * x * y
    R[..., 0, 2] = a * y + b * x * z
    R[..., 1, 0] = a * z + b * x * y
    R[..., 1, 1] = 1.0 - b * (x * x + z * z)
    R[..., 1, 2] = -a * x + b * y * z
    R[..., 2, 0] = -a * y + b * x * z
    R[..., 2, 1] = a * x + b * y * z
    R[..., 2, 2] = 1.0 - b * (x * x + y * y)
    return R


def rot_log(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vectors ``(..., 3)`` of rotations ``(..., 3, 3)`` (batched :func:`rot_log1`)."""
    R = np.asarray(R, dtype=np.float64)
    c = np.clip(0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0), -1.0, 1.0)
    v = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    theta = np.arccos(c)
    near_pi = theta >= math.pi - 1e-3
    if np.any(near_pi):
        from sctlearn import se3

        return se3.so3_log(R)
    small = theta < 1e-6
    s = np.where(small, 1.0, np.sin(theta))
    f = np.where(small, 0.5, theta / (2.0 * s))
    return v * f[..., None]
