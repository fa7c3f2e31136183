"""The single-pose fast path of the rotation maps, for the inner loops of the SCT runtime and
the simulator.

:mod:`sctlearn.se3` holds the one batched set (``so3_exp``, ``so3_log``, Euler angles, ``inv``)
in plain numpy. A loop that converts one 3×3 matrix at a time still pays numpy's per-call cost
for masks and broadcasting there, so :func:`rot_log1` does the same maths on one matrix with
scalar arithmetic: the same angle formula, the same near-π branch (``cos θ < −0.9``: axis from
the symmetric part) and the same small-angle series. ``tests/test_se3.py`` checks the two
against each other near 0 and near π. ``rot_exp`` and ``rot_log`` are the batched maps of
:mod:`sctlearn.se3` under the names the simulator imports.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sctlearn.se3 import _LOG_SYMMETRIC_BELOW
from sctlearn.se3 import so3_exp as rot_exp
from sctlearn.se3 import so3_log as rot_log

__all__ = ["rot_log1", "rot_log", "rot_exp"]


def rot_log1(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector ``(3,)`` of one rotation matrix ``(3, 3)``; angle in [0, π].

    One-matrix version of :func:`sctlearn.se3.so3_log` (same branches and thresholds).
    """
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s2 = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])  # 2 sin θ
    theta = math.atan2(0.5 * s2, c)
    if c >= _LOG_SYMMETRIC_BELOW:
        if theta < 1e-6:
            return v * (0.5 + theta * theta / 12.0)
        return v * (theta / s2)
    B = 0.5 * (R + R.T) - c * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    axis = B[:, k] / math.sqrt(float(B[:, k] @ B[:, k]))
    if float(axis @ v) < 0.0:
        axis = -axis
    return axis * theta
