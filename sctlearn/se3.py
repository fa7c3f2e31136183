"""Vectorised pose maths on batches of homogeneous transforms.

Conventions (see ``docs/conventions.md``):

* A pose is a ``(4, 4)`` float64 homogeneous matrix; batches are ``(..., 4, 4)``. A pose
  ``A2B`` maps coordinates in frame A to frame B, so ``compose(A2B, B2C) == A2C``
  (``B2C @ A2B``). In this package most poses are ``ee2world`` or ``ee2obj``.
* Quaternions appear only at I/O boundaries, in ROS / scipy order ``(x, y, z, w)``.
* Twists and SE(3) logarithms are ``(..., 6)`` vectors ``[v, w]`` (translation first).
* Euler angles are extrinsic XYZ (roll about world X, then pitch about world Y, then yaw about
  world Z), i.e. ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.

All functions accept leading batch dimensions and broadcast where stated; none loops over
poses in Python.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sctlearn.errors import DataError, DataWarning

__all__ = [
    "ALPHA",
    "check_poses",
    "identity",
    "make_pose",
    "poses_from_pq",
    "pq_from_poses",
    "matrices_from_quaternions",
    "quaternions_from_matrices",
    "inv",
    "compose",
    "transform_points",
    "skew",
    "so3_exp",
    "so3_log",
    "se3_exp",
    "se3_log",
    "rotation_angle",
    "relative_angle",
    "dist",
    "interpolate",
    "slerp",
    "matrices_from_euler_xyz",
    "euler_xyz_from_matrices",
    "limit_velocity",
    "translation_distance",
    "orthonormalize",
    "renormalize",
]

#: Weight of the rotation angle in :func:`dist` (thesis eq. 6.1), metres per radian.
ALPHA = 0.2

_EPS = 1e-12


def check_poses(
    H: npt.ArrayLike,
    name: str = "poses",
    batch: bool = False,
    rigid: bool = False,
    tol: float = 1e-6,
    on_error: str = "raise",
) -> NDArray[np.float64]:
    """Validate and return homogeneous transforms as float64.

    Parameters
    ----------
    H : array_like, shape (..., 4, 4)
        Homogeneous transforms.
    name
        Argument name used in the error message.
    batch
        If True, require exactly ``(N, 4, 4)``.
    rigid
        Also check that every transform is rigid: ``max |RᵀR − I| ≤ tol``, ``det R > 0`` and a
        bottom row ``[0, 0, 0, 1]`` within ``tol``.
    tol
        Tolerance of the rigidity check (default 1e-6: measured poses stored as float32 or
        rounded quaternions stay well inside; a scaled or sheared matrix does not).
    on_error : {"raise", "warn"}
        What a failed rigidity check does: raise :class:`DataError`, or warn with
        :class:`~sctlearn.errors.DataWarning` and return the poses unchanged (measured,
        noisy data). Shape and finiteness problems always raise.

    Raises
    ------
    DataError
        On a wrong shape, non-finite entries, or (``rigid``, ``on_error="raise"``) a transform
        that is not rigid; the message names the argument and the first bad index.
    """
    arr = np.asarray(H, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-2:] != (4, 4):
        raise DataError(f"{name}: expected shape (..., 4, 4), got {arr.shape}")
    if batch and arr.ndim != 3:
        raise DataError(f"{name}: expected shape (N, 4, 4), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise DataError(f"{name}: contains NaN or inf")
    if rigid:
        if on_error not in ("raise", "warn"):
            raise DataError(f"check_poses: on_error must be 'raise' or 'warn', got {on_error!r}")
        R = arr[..., :3, :3]
        ortho = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1))
        row = np.abs(arr[..., 3, :] - [0.0, 0.0, 0.0, 1.0]).max(axis=-1)
        det = np.linalg.det(R)
        bad = (ortho > tol) | (row > tol) | (det <= 0.0)
        if np.any(bad):
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            where = f" at index {idx[0] if len(idx) == 1 else idx}" if idx else ""
            msg = (
                f"{name}: not a rigid transform{where}: max |RᵀR − I| = {ortho[idx]:.2g}, "
                f"det R = {det[idx]:.3g}, bottom row off by {row[idx]:.2g} (tolerance {tol:g}; "
                f"{int(bad.sum())} of {bad.size} bad)"
            )
            if on_error == "raise":
                raise DataError(msg)
            warnings.warn(msg, DataWarning, stacklevel=2)
    return arr


def identity(n: int | None = None) -> NDArray[np.float64]:
    """Identity pose ``(4, 4)``, or a batch ``(n, 4, 4)`` of them."""
    if n is None:
        return np.eye(4)
    return np.broadcast_to(np.eye(4), (n, 4, 4)).copy()


def make_pose(
    R: npt.ArrayLike | None = None, p: npt.ArrayLike | None = None
) -> NDArray[np.float64]:
    """Build poses from rotations ``(..., 3, 3)`` and positions ``(..., 3)`` (broadcast)."""
    R_arr = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
    p_arr = np.zeros(3) if p is None else np.asarray(p, dtype=np.float64)
    lead = np.broadcast_shapes(R_arr.shape[:-2], p_arr.shape[:-1])
    H = np.zeros((*lead, 4, 4))
    H[..., :3, :3] = R_arr
    H[..., :3, 3] = p_arr
    H[..., 3, 3] = 1.0
    return H


def matrices_from_quaternions(q: npt.ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 3, 3)`` from quaternions ``(..., 4)`` in (x, y, z, w) order.

    Quaternions are normalised; zero quaternions raise :class:`DataError`.
    """
    q_arr = np.asarray(q, dtype=np.float64)
    if q_arr.shape[-1:] != (4,):
        raise DataError(f"quaternions: expected shape (..., 4), got {q_arr.shape}")
    norm = np.linalg.norm(q_arr, axis=-1)
    if np.any(norm < 1e-9):
        raise DataError("quaternions: zero-norm quaternion")
    lead = q_arr.shape[:-1]
    R = Rotation.from_quat(q_arr.reshape(-1, 4)).as_matrix()
    return R.reshape(*lead, 3, 3)


def quaternions_from_matrices(R: npt.ArrayLike) -> NDArray[np.float64]:
    """Quaternions ``(..., 4)`` (x, y, z, w), with w >= 0, from rotations ``(..., 3, 3)``."""
    R_arr = np.asarray(R, dtype=np.float64)
    lead = R_arr.shape[:-2]
    q = Rotation.from_matrix(R_arr.reshape(-1, 3, 3)).as_quat()
    q = np.where(q[:, 3:4] < 0, -q, q)
    return q.reshape(*lead, 4)


def poses_from_pq(p: npt.ArrayLike, q: npt.ArrayLike) -> NDArray[np.float64]:
    """Poses ``(..., 4, 4)`` from positions ``(..., 3)`` and quaternions ``(..., 4)`` (x,y,z,w)."""
    return make_pose(matrices_from_quaternions(q), p)


def pq_from_poses(H: npt.ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Split poses ``(..., 4, 4)`` into positions ``(..., 3)`` and quaternions ``(..., 4)``."""
    H_arr = np.asarray(H, dtype=np.float64)
    return H_arr[..., :3, 3].copy(), quaternions_from_matrices(H_arr[..., :3, :3])


def inv(H: npt.ArrayLike) -> NDArray[np.float64]:
    """Inverse of rigid transforms ``(..., 4, 4)`` (uses Rᵀ, no general matrix inverse)."""
    H_arr = np.asarray(H, dtype=np.float64)
    Rt = np.swapaxes(H_arr[..., :3, :3], -1, -2)
    out = np.zeros_like(H_arr)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, H_arr[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def compose(*transforms: npt.ArrayLike) -> NDArray[np.float64]:
    """Chain transforms in reading order: ``compose(A2B, B2C, C2D) == A2D``.

    Batch dimensions broadcast, so a single ``(4, 4)`` can be chained with ``(N, 4, 4)``.
    """
    if not transforms:
        return np.eye(4)
    out = np.asarray(transforms[0], dtype=np.float64)
    for T in transforms[1:]:
        out = np.matmul(np.asarray(T, dtype=np.float64), out)
    return out


def transform_points(A2B: npt.ArrayLike, points_A: npt.ArrayLike) -> NDArray[np.float64]:
    """Map points ``(..., 3)`` from frame A to frame B with ``A2B`` ``(..., 4, 4)`` (broadcast)."""
    T = np.asarray(A2B, dtype=np.float64)
    P = np.asarray(points_A, dtype=np.float64)
    return np.einsum("...ij,...j->...i", T[..., :3, :3], P) + T[..., :3, 3]


def skew(w: npt.ArrayLike) -> NDArray[np.float64]:
    """Skew-symmetric matrices ``(..., 3, 3)`` with ``skew(w) @ v == cross(w, v)``."""
    w_arr = np.asarray(w, dtype=np.float64)
    S = np.zeros((*w_arr.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2] = -w_arr[..., 2], w_arr[..., 1]
    S[..., 1, 0], S[..., 1, 2] = w_arr[..., 2], -w_arr[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -w_arr[..., 1], w_arr[..., 0]
    return S


def so3_exp(w: npt.ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 3, 3)`` from rotation vectors ``(..., 3)`` (axis·angle, rad).

    Rodrigues' formula ``I + a·[w]× + b·[w]×²`` with ``a = sin θ/θ``, ``b = (1 − cos θ)/θ²``
    (Taylor series below θ = 1e-8), in plain numpy: no per-call overhead for small batches.
    One vector ``(3,)`` takes a scalar path with the same operations in the same order (the
    same numbers to the last bit).
    """
    w_arr = np.asarray(w, dtype=np.float64)
    th = np.sqrt(np.einsum("...i,...i->...", w_arr, w_arr))
    if w_arr.shape == (3,):
        return _so3_exp1(w_arr, float(th))
    small = th < 1e-8
    if small.any():
        t = np.where(small, 1.0, th)
        a = np.where(small, 1.0 - th * th / 6.0, np.sin(t) / t)
        b = np.where(small, 0.5 - th * th / 24.0, (1.0 - np.cos(t)) / (t * t))
    else:  # np.where with no small angle: the same numbers
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / (th * th)
    x, y, z = w_arr[..., 0], w_arr[..., 1], w_arr[..., 2]
    R = np.empty((*w_arr.shape[:-1], 3, 3))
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


def _so3_exp1(w: NDArray[np.float64], th: float) -> NDArray[np.float64]:
    """:func:`so3_exp` of one rotation vector ``(3,)`` with angle ``th`` in scalar arithmetic
    (each element computed as the batched formula computes it)."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    if th < 1e-8:
        a, b = 1.0 - th * th / 6.0, 0.5 - th * th / 24.0
    else:
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / (th * th)
    return np.array(
        [
            [1.0 - b * (y * y + z * z), -a * z + b * x * y, a * y + b * x * z],
            [a * z + b * x * y, 1.0 - b * (x * x + z * z), -a * x + b * y * z],
            [-a * y + b * x * z, a * x + b * y * z, 1.0 - b * (x * x + y * y)],
        ]
    )


#: Below this cosine of the angle (θ ≳ 2.69 rad) :func:`so3_log` reads the axis from the
#: symmetric part of R, where the skew part ``2 sin θ · axis`` has lost its digits.
_LOG_SYMMETRIC_BELOW = -0.9


def so3_log(R: npt.ArrayLike) -> NDArray[np.float64]:
    """Rotation vectors ``(..., 3)`` of rotations ``(..., 3, 3)``; angle in [0, π].

    The angle is ``atan2(‖v‖/2, (tr R − 1)/2)`` with ``v`` the axial vector of ``R − Rᵀ``
    (accurate near 0 and π). The axis is ``v/‖v‖`` except near π (cos θ < −0.9), where it is
    the dominant column of the symmetric part ``(R + Rᵀ)/2 − cos θ·I = (1 − cos θ)·a aᵀ``,
    signed by ``v``. The branches are mutually exclusive masks. At exactly π the
    sign of the axis is arbitrary (both vectors are logarithms). :func:`_so3_log1` is the
    scalar version for one matrix.
    """
    R_arr = np.asarray(R, dtype=np.float64)
    c = 0.5 * (R_arr[..., 0, 0] + R_arr[..., 1, 1] + R_arr[..., 2, 2] - 1.0)
    v = np.empty((*R_arr.shape[:-2], 3))
    np.subtract(R_arr[..., 2, 1], R_arr[..., 1, 2], out=v[..., 0])
    np.subtract(R_arr[..., 0, 2], R_arr[..., 2, 0], out=v[..., 1])
    np.subtract(R_arr[..., 1, 0], R_arr[..., 0, 1], out=v[..., 2])
    s2 = np.sqrt(np.einsum("...i,...i->...", v, v))  # 2 sin θ
    theta = np.arctan2(0.5 * s2, c)
    small = theta < 1e-6
    if small.any():
        # θ / (2 sin θ), series 1/2 + θ²/12 near 0
        f = np.where(small, 0.5 + theta * theta / 12.0, theta / np.where(small, 1.0, s2))
    else:  # np.where with no small angle: the same numbers
        f = theta / s2
    w = v * f[..., None]
    near_pi = c < _LOG_SYMMETRIC_BELOW
    if near_pi.any():
        Rp, cp, vp, tp = R_arr[near_pi], c[near_pi], v[near_pi], theta[near_pi]
        B = 0.5 * (Rp + np.swapaxes(Rp, -1, -2)) - cp[:, None, None] * np.eye(3)
        k = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        col = B[np.arange(len(k)), :, k]
        axis = col / np.linalg.norm(col, axis=-1, keepdims=True)
        sign = np.where(np.einsum("ni,ni->n", axis, vp) < 0.0, -1.0, 1.0)
        w[near_pi] = axis * (sign * tp)[:, None]
    return w


def _so3_log1(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`so3_log` of one rotation matrix ``(3, 3)`` in scalar arithmetic.

    The same angle formula, the same near-π branch (``cos θ < −0.9``: axis from the
    symmetric part) and the same small-angle series; ``tests/test_se3.py`` checks the two
    paths against each other near 0 and near π.
    """
    r = R.tolist()
    c = 0.5 * (r[0][0] + r[1][1] + r[2][2] - 1.0)
    vx, vy, vz = r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]
    s2 = math.sqrt(vx * vx + vy * vy + vz * vz)  # 2 sin θ
    theta = math.atan2(0.5 * s2, c)
    if c >= _LOG_SYMMETRIC_BELOW:
        f = 0.5 + theta * theta / 12.0 if theta < 1e-6 else theta / s2
        return np.array([vx * f, vy * f, vz * f])
    B = 0.5 * (R + R.T) - c * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    axis = B[:, k] / math.sqrt(float(B[:, k] @ B[:, k]))
    if float(axis @ np.array([vx, vy, vz])) < 0.0:
        axis = -axis
    return axis * theta


def _so3_left_jacobian_coeffs(theta: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Coefficients a = (1-cosθ)/θ², b = (θ-sinθ)/θ³ with series near 0."""
    small = theta < 1e-4
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    a = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(t)) / (t * t))
    b = np.where(small, 1.0 / 6.0 - t2 / 120.0, (t - np.sin(t)) / (t * t * t))
    return a, b


def se3_exp(xi: npt.ArrayLike) -> NDArray[np.float64]:
    """Poses ``(..., 4, 4)`` from twists ``(..., 6)`` = ``[v, w]`` (exponential map of SE(3))."""
    xi_arr = np.asarray(xi, dtype=np.float64)
    v, w = xi_arr[..., :3], xi_arr[..., 3:]
    theta = np.linalg.norm(w, axis=-1)
    a, b = _so3_left_jacobian_coeffs(theta)
    W = skew(w)
    WW = W @ W
    V = np.eye(3) + a[..., None, None] * W + b[..., None, None] * WW
    return make_pose(so3_exp(w), np.einsum("...ij,...j->...i", V, v))


def se3_log(H: npt.ArrayLike) -> NDArray[np.float64]:
    """Twists ``(..., 6)`` = ``[v, w]`` with ``se3_exp(se3_log(H)) == H``."""
    H_arr = np.asarray(H, dtype=np.float64)
    w = so3_log(H_arr[..., :3, :3])
    theta = np.linalg.norm(w, axis=-1)
    W = skew(w)
    WW = W @ W
    # V^-1 = I - W/2 + c W², c = (1 - θ sinθ / (2(1-cosθ))) / θ²
    small = theta < 1e-4
    t = np.where(small, 1.0, theta)
    c = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        (1.0 - t * np.sin(t) / (2.0 * (1.0 - np.cos(t)))) / (t * t),
    )
    Vinv = np.eye(3) - 0.5 * W + c[..., None, None] * WW
    v = np.einsum("...ij,...j->...i", Vinv, H_arr[..., :3, 3])
    return np.concatenate([v, w], axis=-1)


def rotation_angle(R: npt.ArrayLike) -> NDArray[np.float64]:
    """Rotation angle in [0, π] of rotations ``(..., 3, 3)`` (or of poses' rotation parts).

    ``atan2(‖axial(R − Rᵀ)‖/2, (tr R − 1)/2)``: accurate near 0 and near π, where
    ``arccos`` of the trace alone loses half the digits.
    """
    R_arr = np.asarray(R, dtype=np.float64)
    if R_arr.shape[-2:] == (4, 4):
        R_arr = R_arr[..., :3, :3]
    cos = (np.trace(R_arr, axis1=-2, axis2=-1) - 1.0) / 2.0
    x = R_arr[..., 2, 1] - R_arr[..., 1, 2]
    y = R_arr[..., 0, 2] - R_arr[..., 2, 0]
    z = R_arr[..., 1, 0] - R_arr[..., 0, 1]
    return np.arctan2(np.sqrt(x * x + y * y + z * z) / 2.0, cos)


def relative_angle(RA: npt.ArrayLike, RB: npt.ArrayLike) -> NDArray[np.float64]:
    """Angle ``θ(R_A R_Bᵀ)`` in [0, π] of rotations (or poses) ``(..., 3, 3)``, broadcast.

    Computed without forming the product: ``tr(R_A R_Bᵀ)`` is the Frobenius inner product and
    the axial vector of ``R_A R_Bᵀ − (R_A R_Bᵀ)ᵀ`` is a sum of row dot products.
    """
    A = np.asarray(RA, dtype=np.float64)
    B = np.asarray(RB, dtype=np.float64)
    if A.shape[-2:] == (4, 4):
        A = A[..., :3, :3]
    if B.shape[-2:] == (4, 4):
        B = B[..., :3, :3]
    cos = (np.einsum("...ij,...ij->...", A, B) - 1.0) / 2.0
    a0, a1, a2 = A[..., 0, :], A[..., 1, :], A[..., 2, :]
    b0, b1, b2 = B[..., 0, :], B[..., 1, :], B[..., 2, :]

    def dot(u: NDArray, v: NDArray) -> NDArray:
        return np.einsum("...j,...j->...", u, v)

    x = dot(a2, b1) - dot(a1, b2)
    y = dot(a0, b2) - dot(a2, b0)
    z = dot(a1, b0) - dot(a0, b1)
    return np.arctan2(np.sqrt(x * x + y * y + z * z) / 2.0, cos)


def translation_distance(HA: npt.ArrayLike, HB: npt.ArrayLike) -> NDArray[np.float64]:
    """Euclidean distance ``‖p_A − p_B‖`` between the positions of poses (broadcast)."""
    A = np.asarray(HA, dtype=np.float64)
    B = np.asarray(HB, dtype=np.float64)
    return np.linalg.norm(A[..., :3, 3] - B[..., :3, 3], axis=-1)


def dist(HA: npt.ArrayLike, HB: npt.ArrayLike, alpha: float = ALPHA) -> NDArray[np.float64]:
    """Pose distance of thesis eq. 6.1: ``‖p_A − p_B‖ + α·|θ(R_A R_Bᵀ)|``.

    Parameters
    ----------
    HA, HB : array_like, shape (..., 4, 4)
        Poses in the same frame; batch dimensions broadcast.
    alpha : float
        Metres per radian of rotation (0.2 in the thesis).

    Returns
    -------
    ndarray, shape (...)
        Distance, metres.
    """
    A = np.asarray(HA, dtype=np.float64)
    B = np.asarray(HB, dtype=np.float64)
    return translation_distance(A, B) + alpha * relative_angle(A, B)


def slerp(RA: npt.ArrayLike, RB: npt.ArrayLike, s: npt.ArrayLike) -> NDArray[np.float64]:
    """Spherical linear interpolation of rotations ``(..., 3, 3)`` at fractions ``s`` (broadcast).

    ``s = 0`` gives ``RA``, ``s = 1`` gives ``RB``; the shorter arc is taken.
    """
    RA_arr = np.asarray(RA, dtype=np.float64)
    RB_arr = np.asarray(RB, dtype=np.float64)
    s_arr = np.asarray(s, dtype=np.float64)
    R_rel = RB_arr @ np.swapaxes(RA_arr, -1, -2)
    w = so3_log(R_rel)
    return so3_exp(w * s_arr[..., None]) @ RA_arr


def interpolate(HA: npt.ArrayLike, HB: npt.ArrayLike, s: npt.ArrayLike) -> NDArray[np.float64]:
    """Interpolate poses: linear in position, slerp in rotation (thesis §3.4, frame interpolator).

    Parameters
    ----------
    HA, HB : array_like, shape (..., 4, 4)
    s : array_like, shape (...)
        Fractions; 0 gives ``HA``, 1 gives ``HB``. Batch dimensions broadcast.
    """
    A = np.asarray(HA, dtype=np.float64)
    B = np.asarray(HB, dtype=np.float64)
    s_arr = np.asarray(s, dtype=np.float64)
    p = A[..., :3, 3] + s_arr[..., None] * (B[..., :3, 3] - A[..., :3, 3])
    return make_pose(slerp(A[..., :3, :3], B[..., :3, :3], s_arr), p)


def matrices_from_euler_xyz(rpy: npt.ArrayLike) -> NDArray[np.float64]:
    """Rotations ``(..., 3, 3)`` from extrinsic XYZ angles ``(..., 3)`` (roll, pitch, yaw), rad.

    ``R = Rz(yaw) Ry(pitch) Rx(roll)`` written out element by element.
    """
    a = np.asarray(rpy, dtype=np.float64)
    cr, sr = np.cos(a[..., 0]), np.sin(a[..., 0])
    cp, sp = np.cos(a[..., 1]), np.sin(a[..., 1])
    cy, sy = np.cos(a[..., 2]), np.sin(a[..., 2])
    R = np.empty((*a.shape[:-1], 3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def euler_xyz_from_matrices(R: npt.ArrayLike) -> NDArray[np.float64]:
    """Extrinsic XYZ angles ``(..., 3)`` (roll, pitch, yaw) of rotations ``(..., 3, 3)``.

    Pitch lies in [-π/2, π/2]; at gimbal lock (|pitch| = π/2) roll is set to 0.
    """
    R_arr = np.asarray(R, dtype=np.float64)
    lead = R_arr.shape[:-2]
    R2 = R_arr.reshape(-1, 3, 3)
    sp = np.clip(-R2[:, 2, 0], -1.0, 1.0)
    pitch = np.arcsin(sp)
    cp = np.sqrt(R2[:, 2, 1] ** 2 + R2[:, 2, 2] ** 2)
    lock = cp < 1e-9
    roll = np.where(lock, 0.0, np.arctan2(R2[:, 2, 1], R2[:, 2, 2]))
    # with roll = 0, R = Rz(yaw) Ry(±π/2): yaw is read from the second column
    yaw = np.where(
        lock, np.arctan2(-R2[:, 0, 1], R2[:, 1, 1]), np.arctan2(R2[:, 1, 0], R2[:, 0, 0])
    )
    pitch = np.where(lock, np.arctan2(sp, cp), pitch)
    return np.stack([roll, pitch, yaw], axis=-1).reshape(*lead, 3)


def limit_velocity(
    H_new: npt.ArrayLike,
    H_prev: npt.ArrayLike,
    v_max: float,
    w_max: float,
    dt: float,
    synchronized: bool = False,
) -> NDArray[np.float64]:
    """Pull ``H_new`` towards ``H_prev`` so one step respects the velocity limits (eq. 3.7).

    Translation and rotation are limited independently: the position moves along the straight
    line from ``p_prev`` by at most ``v_max·dt``; the rotation moves along the geodesic from
    ``R_prev`` by at most ``w_max·dt``. Poses already within both limits are returned unchanged.
    With ``synchronized=True`` both are scaled by one common fraction
    ``s = min(1, v_max·dt/‖Δp‖, w_max·dt/‖Δθ‖)`` (``interpolate(H_prev, H_new, s)``), so a
    rotation about a feature frame keeps that frame on its path (skill parameter
    ``velocity_limit_mode: synchronized``).

    Parameters
    ----------
    H_new, H_prev : array_like, shape (..., 4, 4)
        Proposed and previous poses (broadcast).
    v_max : float
        Translational limit, m/s.
    w_max : float
        Rotational limit, rad/s.
    dt : float
        Time step, s.

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    if v_max < 0 or w_max < 0 or dt < 0:
        raise DataError("limit_velocity: v_max, w_max and dt must be non-negative")
    N = np.asarray(H_new, dtype=np.float64)
    P = np.asarray(H_prev, dtype=np.float64)
    if N.shape != P.shape:
        N, P = np.broadcast_arrays(N, P)
    NR, PR = N[..., :3, :3], P[..., :3, :3]
    d = N[..., :3, 3] - P[..., :3, 3]
    dn = np.sqrt(np.einsum("...i,...i->...", d, d))
    max_t, max_r = v_max * dt, w_max * dt
    w = so3_log(NR @ np.swapaxes(PR, -1, -2))
    wn = np.sqrt(np.einsum("...i,...i->...", w, w))
    out = np.array(N)
    out[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    over_t = dn > max_t
    over_r = wn > max_r
    if synchronized:
        s = np.where(over_t, max_t / np.maximum(dn, _EPS), 1.0)
        s = np.minimum(s, np.where(over_r, max_r / np.maximum(wn, _EPS), 1.0))
        lim = s < 1.0
        if not lim.any():
            return out
        R_lim = so3_exp(w * s[..., None]) @ PR
        p_lim = P[..., :3, 3] + s[..., None] * d
        out[..., :3, :3] = np.where(lim[..., None, None], R_lim, NR)
        out[..., :3, 3] = np.where(lim[..., None], p_lim, N[..., :3, 3])
        return out
    if over_t.any():
        scale_t = np.where(over_t, max_t / np.maximum(dn, _EPS), 1.0)
        out[..., :3, 3] = P[..., :3, 3] + scale_t[..., None] * d
    if over_r.any():
        scale_r = np.where(over_r, max_r / np.maximum(wn, _EPS), 1.0)
        R_lim = so3_exp(w * scale_r[..., None]) @ PR
        out[..., :3, :3] = np.where(over_r[..., None, None], R_lim, NR)
    return out


def orthonormalize(R: npt.ArrayLike) -> NDArray[np.float64]:
    """Closest rotation matrices ``(..., 3, 3)`` (SVD projection onto SO(3))."""
    R_arr = np.asarray(R, dtype=np.float64)
    U, _, Vt = np.linalg.svd(R_arr)
    det = np.linalg.det(U @ Vt)
    D = np.ones((*R_arr.shape[:-2], 3))
    D[..., 2] = np.sign(det)
    return (U * D[..., None, :]) @ Vt


def renormalize(H: npt.ArrayLike, tol: float = 1e-13) -> NDArray[np.float64]:
    """Remove floating-point drift from the rotations of poses ``(..., 4, 4)``.

    Chained rigid products amplify a rotation's deviation from SO(3); where
    ``‖RRᵀ − I‖_max > tol`` two Newton–Schulz iterations ``R ← R (3I − RᵀR) / 2`` pull it back
    (the same result as :func:`orthonormalize` for small drift, much cheaper); poses within
    ``tol`` are returned unchanged.
    """
    H_arr = np.asarray(H, dtype=np.float64)
    R = H_arr[..., :3, :3]
    E = R @ np.swapaxes(R, -1, -2) - np.eye(3)
    bad = np.abs(E).max(axis=(-2, -1)) > tol
    if not np.any(bad):
        return H_arr
    for _ in range(2):
        R = R @ (3.0 * np.eye(3) - np.swapaxes(R, -1, -2) @ R) * 0.5
    out = H_arr.copy()
    out[..., :3, :3] = np.where(bad[..., None, None], R, H_arr[..., :3, :3])
    return out
