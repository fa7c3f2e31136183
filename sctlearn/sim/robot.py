"""Kinematics and whole-body control of the simulated EDAN (thesis §3.1, §3.4.1, §3.5.2).

The arm is an LWR-III-like 7-DoF chain (standard DH, ``a = 0``) with an extra revolute joint
at the mount that tilts the arm's base about the wheelchair's y axis (§3.1). Joint vector
``q`` has 8 entries: ``q[0]`` is the tilt joint, ``q[1:]`` the seven LWR joints. The arm is
mounted on a differential-drive wheelchair whose planar pose is ``(x, y, yaw)`` in the world.

Frames: ``world`` → ``chair`` (wheelchair centre, x forward, y left, z up) → ``mount`` (arm
base, fixed in the chair) → DH chain → ``flange`` → ``ee`` (hand offset along the flange z).

All kinematic functions are vectorised over leading batch dimensions of ``q``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn._rotations import rot_log1

__all__ = [
    "DH_D",
    "DH_ALPHA",
    "JOINT_LIMITS",
    "MOUNT_XYZ",
    "HAND_OFFSET",
    "N_JOINTS",
    "ELBOW_INDEX",
    "chain_transforms",
    "chain_transforms1",
    "jacobian1",
    "jacobians1",
    "forward_kinematics",
    "jacobian",
    "chair_pose",
    "WholeBodyController",
]

#: DH link offsets d (m) of the seven LWR joints (the reference parameters of docs/sim.md).
DH_D = np.array([0.31, 0.0, 0.40, 0.0, 0.39, 0.0, 0.078])
#: DH twists α (rad) of the seven LWR joints.
DH_ALPHA = np.array([np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, 0.0])
#: Joint limits (rad): tilt joint ±90°, then ±170°, ±120°, ±170°, ±120°, ±170°, ±120°, ±170°.
JOINT_LIMITS = np.deg2rad(np.array([90.0, 170, 120, 170, 120, 170, 120, 170]))
#: Arm mount (base of the tilt joint) in the wheelchair frame, m.
MOUNT_XYZ = np.array([0.25, -0.35, 0.65])
#: Hand/flange offset along the flange z axis, m.
HAND_OFFSET = 0.15
N_JOINTS = 8
#: Elbow null-space goal relative to the mount (chair frame), m.
ELBOW_GOAL = np.array([0.2, -0.25, 0.5])
#: Index into :func:`chain_transforms` output of the elbow frame (after LWR joint 4).
ELBOW_INDEX = 4


def _rot_y(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros((*angle.shape, 4, 4))
    R[..., 0, 0] = c
    R[..., 0, 2] = s
    R[..., 1, 1] = 1.0
    R[..., 2, 0] = -s
    R[..., 2, 2] = c
    R[..., 3, 3] = 1.0
    return R


def _dh(theta: NDArray[np.float64], d: float, alpha: float) -> NDArray[np.float64]:
    """Standard DH transform ``Rz(θ) Tz(d) Rx(α)`` (a = 0), batched over ``theta``."""
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros((*theta.shape, 4, 4))
    T[..., 0, 0] = c
    T[..., 0, 1] = -s * ca
    T[..., 0, 2] = s * sa
    T[..., 1, 0] = s
    T[..., 1, 1] = c * ca
    T[..., 1, 2] = -c * sa
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


def chain_transforms(q: npt.ArrayLike) -> NDArray[np.float64]:
    """Poses of all joint frames in the chair frame.

    Parameters
    ----------
    q : array_like, shape (..., 8)
        Joint angles, rad (tilt joint first).

    Returns
    -------
    ndarray, shape (..., 10, 4, 4)
        ``[0]`` the mount frame after the tilt joint (axis of LWR joint 1 = its z),
        ``[k]`` (k = 1..7) the frame after LWR joint k, ``[8]`` the flange (= ``[7]``),
        ``[9]`` the end-effector (hand offset applied).
    """
    q_arr = np.asarray(q, dtype=np.float64)
    lead = q_arr.shape[:-1]
    out = np.zeros((*lead, 10, 4, 4))
    base = np.eye(4)
    base[:3, 3] = MOUNT_XYZ
    T = base @ _rot_y(q_arr[..., 0])
    out[..., 0, :, :] = T
    for k in range(7):
        T = T @ _dh(q_arr[..., k + 1], DH_D[k], DH_ALPHA[k])
        out[..., k + 1, :, :] = T
    out[..., 8, :, :] = T
    hand = np.eye(4)
    hand[2, 3] = HAND_OFFSET
    out[..., 9, :, :] = T @ hand
    return out


_MOUNT = np.eye(4)
_MOUNT[:3, 3] = MOUNT_XYZ
_CA = np.cos(DH_ALPHA)
_SA = np.sin(DH_ALPHA)


def chain_transforms1(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Fast single-configuration :func:`chain_transforms` (``q`` shape (8,)); same output.

    The controller calls this a few times per control step; building the seven DH matrices
    from scalars avoids the per-call overhead of the batched version (a parity test keeps
    both equal).
    """
    out = np.empty((10, 4, 4))
    c, s = math.cos(q[0]), math.sin(q[0])
    T = np.array(
        [
            [c, 0.0, s, MOUNT_XYZ[0]],
            [0.0, 1.0, 0.0, MOUNT_XYZ[1]],
            [-s, 0.0, c, MOUNT_XYZ[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    out[0] = T
    A = np.zeros((4, 4))
    A[3, 3] = 1.0
    for k in range(7):
        c, s = math.cos(q[k + 1]), math.sin(q[k + 1])
        ca, sa = _CA[k], _SA[k]
        A[0, 0], A[0, 1], A[0, 2] = c, -s * ca, s * sa
        A[1, 0], A[1, 1], A[1, 2] = s, c * ca, -c * sa
        A[2, 1], A[2, 2], A[2, 3] = sa, ca, DH_D[k]
        T = T @ A
        out[k + 1] = T
    out[8] = T
    E = T.copy()
    E[:3, 3] += HAND_OFFSET * T[:3, 2]
    out[9] = E
    return out


def _joint_axes(
    frames: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint axes and origins ``(8, 3)`` (world) from :func:`chain_transforms1` output."""
    axes = np.empty((8, 3))
    origins = np.empty((8, 3))
    axes[0] = frames[0, :3, 1]
    origins[0] = frames[0, :3, 3]
    axes[1:] = frames[0:7, :3, 2]
    origins[1:] = frames[0:7, :3, 3]
    return axes, origins


def _position_rows(
    axes: NDArray[np.float64],
    origins: NDArray[np.float64],
    p: NDArray[np.float64],
    n: int,
    out: NDArray[np.float64],
) -> None:
    """Write ``axis × (p − origin)`` of the first ``n`` joints into ``out[:3, :n]``."""
    a = axes[:n]
    d = p - origins[:n]
    out[0, :n] = a[:, 1] * d[:, 2] - a[:, 2] * d[:, 1]
    out[1, :n] = a[:, 2] * d[:, 0] - a[:, 0] * d[:, 2]
    out[2, :n] = a[:, 0] * d[:, 1] - a[:, 1] * d[:, 0]


def jacobian1(frames: NDArray[np.float64], point_index: int = 9) -> NDArray[np.float64]:
    """Fast single-configuration :func:`jacobian` from :func:`chain_transforms1` output."""
    axes, origins = _joint_axes(frames)
    n_active = 8 if point_index >= 7 else point_index + 1
    J = np.zeros((6, 8))
    _position_rows(axes, origins, frames[point_index, :3, 3], n_active, J)
    J[3:, :n_active] = axes[:n_active].T
    return J


def jacobians1(frames: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """End-effector Jacobian ``(6, 8)`` and elbow position Jacobian ``(3, 8)`` in one pass.

    Equal to ``jacobian1(frames)`` and ``jacobian1(frames, ELBOW_INDEX)[:3]`` (the joint axes
    and origins are shared; the controller needs both every iteration).
    """
    axes, origins = _joint_axes(frames)
    J = np.empty((6, 8))
    _position_rows(axes, origins, frames[9, :3, 3], 8, J)
    J[3:] = axes.T
    Je = np.zeros((3, 8))
    _position_rows(axes, origins, frames[ELBOW_INDEX, :3, 3], ELBOW_INDEX + 1, Je)
    return J, Je


def forward_kinematics(q: npt.ArrayLike) -> NDArray[np.float64]:
    """End-effector poses ``ee2chair`` ``(..., 4, 4)`` of joint vectors ``(..., 8)``."""
    return chain_transforms(q)[..., 9, :, :]


def jacobian(
    q: npt.ArrayLike, frames: NDArray[np.float64] | None = None, point_index: int = 9
) -> NDArray[np.float64]:
    """Geometric Jacobian ``(..., 6, 8)`` (rows ``[v; w]``) in the chair frame.

    Parameters
    ----------
    q : array_like, shape (..., 8)
    frames : ndarray, shape (..., 10, 4, 4), optional
        Output of :func:`chain_transforms` for ``q`` (recomputed when omitted).
    point_index : int
        Frame whose origin is the reference point (9: end-effector, :data:`ELBOW_INDEX`:
        elbow). Joints after that frame contribute zero columns.
    """
    if frames is None:
        frames = chain_transforms(q)
    lead = frames.shape[:-3]
    # joint axes: tilt joint = mount y axis; LWR joint k (1..7) = z axis of frame k-1
    axes = np.empty((*lead, 8, 3))
    origins = np.empty((*lead, 8, 3))
    axes[..., 0, :] = frames[..., 0, :3, 1]
    origins[..., 0, :] = frames[..., 0, :3, 3]
    axes[..., 1:, :] = frames[..., 0:7, :3, 2]
    origins[..., 1:, :] = frames[..., 0:7, :3, 3]
    p = frames[..., point_index, :3, 3]
    Jv = np.cross(axes, p[..., None, :] - origins)
    J = np.concatenate([Jv, axes], axis=-1)  # (..., 8, 6)
    n_active = 8 if point_index >= 7 else point_index + 1
    J[..., n_active:, :] = 0.0
    return np.swapaxes(J, -1, -2)


def chair_pose(x: float, y: float, yaw: float) -> NDArray[np.float64]:
    """``chair2world`` pose of a wheelchair at planar pose ``(x, y, yaw)``."""
    c, s = np.cos(yaw), np.sin(yaw)
    H = np.eye(4)
    H[:2, :2] = [[c, -s], [s, c]]
    H[0, 3], H[1, 3] = x, y
    return H


@dataclass
class WholeBodyController:
    """Tracks a desired end-effector pose with the arm and the wheelchair (§3.4.1, §3.5.2).

    The arm follows by damped least squares over the 8 joints with an elbow null-space task
    (the elbow is pulled towards a point above and outside the mount, eq. 3.5 as a velocity
    task); the wheelchair (differential drive) moves when the end-effector leaves the reach
    band ``[reach_min, reach_max]`` measured from the arm base.

    Parameters
    ----------
    chair : (3,) array
        Wheelchair planar pose ``(x, y, yaw)`` in the world (m, m, rad).
    q : (8,) array
        Joint angles, rad.
    damping : float
        DLS damping λ (m).
    iterations, max_iterations : int
        DLS iterations per control step: at least ``iterations``, more (up to
        ``max_iterations``) while the error exceeds 1 mm / 0.01 rad.
    reach_min, reach_max : float
        Reach band (m) from the arm base outside which the wheelchair moves.
    v_chair, w_chair : float
        Wheelchair velocity limits (m/s, rad/s).
    """

    chair: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    q: NDArray[np.float64] = field(default_factory=lambda: HOME_Q.copy())
    damping: float = 0.02
    iterations: int = 1
    max_iterations: int = 6
    reach_min: float = 0.35
    reach_max: float = 0.85
    v_chair: float = 0.3
    w_chair: float = 0.5
    elbow_gain: float = 0.3
    posture_gain: float = 0.05
    margin: float = 0.05

    def __post_init__(self) -> None:
        self.chair = np.asarray(self.chair, dtype=np.float64).copy()
        self.q = np.asarray(self.q, dtype=np.float64).copy()
        self.chair_velocity = np.zeros(2)
        self._driving = False
        # caches (exact: recomputed whenever the joints / the wheelchair pose change)
        self._fk_q: NDArray[np.float64] | None = None
        self._fk: NDArray[np.float64] | None = None
        self._chair_key: tuple[float, float, float] | None = None
        self._chair_H = np.eye(4)
        self._chair_inv = np.eye(4)
        self._base_p = np.zeros(3)

    def _frames(self) -> NDArray[np.float64]:
        """:func:`chain_transforms1` of the current joints (cached while they are unchanged).

        The returned array is shared with the cache: read it, don't modify it.
        """
        if self._fk_q is None or not (self._fk_q == self.q).all():
            self._fk = chain_transforms1(self.q)
            self._fk_q = self.q.copy()
        return self._fk  # type: ignore[return-value]

    def _chair(self) -> None:
        key = (float(self.chair[0]), float(self.chair[1]), float(self.chair[2]))
        if key != self._chair_key:
            self._chair_H = chair_pose(*key)
            self._chair_inv = se3.inv(self._chair_H)
            mount = np.eye(4)
            mount[:3, 3] = MOUNT_XYZ
            self._base_p = (self._chair_H @ mount)[:3, 3].copy()
            self._chair_key = key

    def chair2world(self) -> NDArray[np.float64]:
        """Current wheelchair pose in the world ``(4, 4)``."""
        self._chair()
        return self._chair_H.copy()

    def ee2world(self) -> NDArray[np.float64]:
        """End-effector pose from the current joints and wheelchair ``(4, 4)``."""
        return self.chair2world() @ forward_kinematics(self.q)

    def base2world(self) -> NDArray[np.float64]:
        """Arm base (mount) pose in the world."""
        mount = np.eye(4)
        mount[:3, 3] = MOUNT_XYZ
        return self.chair2world() @ mount

    def reach(self, ee2world: NDArray[np.float64]) -> float:
        """Distance (m) from the arm base to the end-effector position."""
        return float(np.linalg.norm(ee2world[:3, 3] - self.base2world()[:3, 3]))

    def move_chair(self, ee_target2world: NDArray[np.float64], dt: float) -> None:
        """Drive the wheelchair so the target stays inside the reach band (§3.5.2)."""
        self._chair()
        base = self._base_p
        d = ee_target2world[:3, 3] - base
        dh = d[:2]
        r = math.sqrt(float(d @ d))  # = np.linalg.norm (sqrt of the dot product)
        rh = math.sqrt(float(dh @ dh))
        # hysteresis: start driving when leaving the band, stop once `margin` inside it
        if r > self.reach_max or r < self.reach_min:
            self._driving = True
        lo, hi = self.reach_min + self.margin, self.reach_max - self.margin
        excess = r - hi if r > hi else (r - lo if r < lo else 0.0)
        if not self._driving or excess == 0.0 or rh < 1e-6:
            self._driving = False
            self.chair_velocity[:] = 0.0
            return
        v_des = 2.0 * excess * dh / rh  # planar velocity of the base (m/s), P-gain 2/s
        yaw = self.chair[2]
        fwd = np.array([np.cos(yaw), np.sin(yaw)])
        v = min(max(float(fwd @ v_des), -self.v_chair), self.v_chair)
        lateral = float(fwd[0] * v_des[1] - fwd[1] * v_des[0])
        w = min(max(2.0 * lateral, -self.w_chair), self.w_chair)
        self.chair[0] += v * np.cos(yaw) * dt
        self.chair[1] += v * np.sin(yaw) * dt
        self.chair[2] += w * dt
        self.chair_velocity[:] = (v, w)

    def track(self, ee_target2world: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """One control step towards ``ee_target2world``; returns the reached ``ee2world``.

        Damped least squares ``dq = Jᵀ(JJᵀ + λ²I)⁻¹ e`` plus the elbow task projected into the
        null space ``N = I − J⁺J``; joints are clipped to :data:`JOINT_LIMITS`.
        """
        self.move_chair(ee_target2world, dt)
        self._chair()
        target = self._chair_inv @ ee_target2world
        lam2 = self.damping**2
        eye6 = _EYE6
        frames = self._frames()
        for it in range(self.max_iterations):
            ee = frames[9]
            e = np.empty(6)
            e[:3] = target[:3, 3] - ee[:3, 3]
            e[3:] = rot_log1(target[:3, :3] @ ee[:3, :3].T)
            if (
                it >= self.iterations
                and float(e[:3] @ e[:3]) < 1e-6
                and float(e[3:] @ e[3:]) < 1e-4
            ):
                break  # converged (1 mm, 0.01 rad) after the minimum number of iterations
            J, Je = jacobians1(frames)
            JJt = J @ J.T + lam2 * eye6
            J_pinv = J.T @ np.linalg.solve(JJt, eye6)
            dq = J_pinv @ e
            # elbow null-space task: elbow towards a point above/outside the shoulder
            elbow = frames[ELBOW_INDEX, :3, 3]
            elbow_goal = MOUNT_XYZ + ELBOW_GOAL
            dq_null = self.elbow_gain * Je.T @ (elbow_goal - elbow)
            dq_null += self.posture_gain * (HOME_Q - self.q)
            dq += (_EYE8 - J_pinv @ J) @ dq_null
            self.q = np.minimum(np.maximum(self.q + dq, -JOINT_LIMITS), JOINT_LIMITS)
            frames = self._frames()
        return self._chair_H @ frames[9]


_EYE6 = np.eye(6)
_EYE8 = np.eye(8)


#: Home configuration (rad): arm folded in front of the mount, hand pointing forward.
HOME_Q = np.array([-0.3014, 0.1704, -1.2391, -0.1554, 2.0944, 0.0696, 1.4429, -1.4035])
