"""Single-pose fast paths of the runtime hot loop, with :mod:`sctlearn.se3` as the reference.

The SCT step (§4.5) handles one pose at 30 Hz; the batched functions of :mod:`sctlearn.se3`
pay numpy's per-call cost of masks and broadcasting on ``(1, 4, 4)`` arrays. These helpers do
the same maths on one ``(4, 4)`` pose with scalar arithmetic (the SO(3) logarithm is
:func:`sctlearn._rotations.rot_log1`); ``tests/sct/test_sct_fast.py`` checks them against the
batched reference functions (a parity test compares them).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sctlearn._rotations import rot_exp  # re-exported: the one batched set lives in se3
from sctlearn._rotations import rot_log1 as rot_log  # the single-pose SO(3) logarithm

__all__ = [
    "renormalize1",
    "inv1",
    "rot_log",
    "rot_exp",
    "limit_velocity1",
    "euler_to_matrix",
    "matrix_to_euler",
]


def renormalize1(H: NDArray[np.float64], tol: float = 1e-13) -> NDArray[np.float64]:
    """Remove floating-point drift from the rotation of one pose (in place when needed).

    Chained rigid products (F_new · F⁻¹ · E, Algorithms 1 and 2, with F⁻¹ = Fᵀ) amplify a
    rotation's deviation from SO(3) step after step; when ``‖RRᵀ − I‖_max > tol`` two
    Newton–Schulz iterations ``R ← R (3I − RᵀR) / 2`` pull it back onto SO(3) (the same result
    as :func:`sctlearn.se3.orthonormalize` for small drift).
    """
    R = H[:3, :3]
    E = R @ R.T
    E[0, 0] -= 1.0
    E[1, 1] -= 1.0
    E[2, 2] -= 1.0
    if abs(E).max() <= tol:
        return H
    for _ in range(2):
        R = R @ (3.0 * np.eye(3) - R.T @ R) * 0.5
    out = H.copy()
    out[:3, :3] = R
    return out


def inv1(H: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of one rigid transform ``(4, 4)`` (as :func:`sctlearn.se3.inv`)."""
    out = np.empty((4, 4))
    Rt = H[:3, :3].T
    out[:3, :3] = Rt
    out[:3, 3] = -(Rt @ H[:3, 3])
    out[3] = (0.0, 0.0, 0.0, 1.0)
    return out


def limit_velocity1(
    H_new: NDArray[np.float64], H_prev: NDArray[np.float64], v_max: float, w_max: float, dt: float
) -> NDArray[np.float64]:
    """One-pose version of :func:`sctlearn.se3.limit_velocity` (eq. 3.7); same semantics."""
    out = H_new.copy()
    d = H_new[:3, 3] - H_prev[:3, 3]
    n = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    max_t = v_max * dt
    if n > max_t:
        out[:3, 3] = H_prev[:3, 3] + d * (max_t / n)
    R_rel = H_new[:3, :3] @ H_prev[:3, :3].T
    w = rot_log(R_rel)
    wn = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    max_r = w_max * dt
    if wn > max_r:
        out[:3, :3] = rot_exp(w * (max_r / wn)) @ H_prev[:3, :3]
    return out


def limit_velocity_sync1(
    H_new: NDArray[np.float64], H_prev: NDArray[np.float64], v_max: float, w_max: float, dt: float
) -> NDArray[np.float64]:
    """Velocity limit that scales translation and rotation by one common fraction.

    ``s = min(1, v_max·dt/‖Δp‖, w_max·dt/‖Δθ‖)`` and the result is
    ``se3.interpolate(H_prev, H_new, s)``: E_SCT stops at the same fraction of its way along both
    components, so a rotation about a feature frame (a tip held above a glass) keeps the feature
    frame on its path instead of letting the translation lag behind the rotation.
    """
    d = H_new[:3, 3] - H_prev[:3, 3]
    n = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    w = rot_log(H_new[:3, :3] @ H_prev[:3, :3].T)
    wn = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    s = 1.0
    if n > v_max * dt:
        s = v_max * dt / n
    if wn > w_max * dt:
        s = min(s, w_max * dt / wn)
    if s >= 1.0:
        return H_new.copy()
    out = np.eye(4)
    out[:3, 3] = H_prev[:3, 3] + s * d
    out[:3, :3] = rot_exp(w * s) @ H_prev[:3, :3]
    return out


def euler_to_matrix(rpy: NDArray[np.float64]) -> NDArray[np.float64]:
    """One extrinsic-XYZ rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` (as ``se3``'s batched one)."""
    cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_euler(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Extrinsic XYZ angles ``(3,)`` of one rotation, as ``se3.euler_xyz_from_matrices``."""
    sp = min(1.0, max(-1.0, -R[2, 0]))
    cp = math.sqrt(R[2, 1] ** 2 + R[2, 2] ** 2)
    if cp < 1e-9:
        return np.array([0.0, math.atan2(sp, cp), math.atan2(-R[0, 1], R[1, 1])])
    return np.array([math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0])])
