"""Compiled input mappings (thesis §4.2, Algorithm 1, eq. 4.1–4.3): user command u (3,) →
displacement of the feature frame, including the functional ``pour`` mapping and the KMP
input scaling λ_IM of eq. 7.9 (§7.3.6).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.sct._fast import euler_to_matrix, rot_exp
from sctlearn.sct.feature import _Feature, _interp, _interp_batch, _reattach, _reattach_batch
from sctlearn.sct.frames import FrameContext, FrameSpec
from sctlearn.sct.model import InputMapping


def _deadzone(u: NDArray[np.float64], dz: float) -> NDArray[np.float64]:
    if dz <= 0:
        return u
    a = np.maximum(np.abs(u) - dz, 0.0) / (1.0 - dz)
    return np.sign(u) * a


class _Mapping:
    """One compiled input mapping (Algorithm 1): feature frame, displacement, re-attachment."""

    def __init__(self, im: InputMapping, ctx: FrameContext) -> None:
        self.im = im
        self.ctx = ctx
        self.feature = _Feature(im.frame, ctx)
        self.M = np.asarray(im.matrix, dtype=np.float64)
        self.cylinder = None
        if im.kmp is not None:
            from sctlearn.kmp.skill import load_cylinder

            _, gc = load_cylinder(im.kmp.model_file, im.kmp.std_threshold)
            self.cylinder = gc.with_lambda_min(im.kmp.lambda_min)

    def _kmp_scale(
        self, H: NDArray[np.float64], F: NDArray[np.float64], F_new: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The translation ``F → F_new`` scaled across the directrix by λ_IM (eq. 7.9), in the
        model's frame; one (4, 4) or K (K, 4, 4) feature frames."""
        ks = self.im.kmp
        batch = F.ndim == 3
        Fb, Nb = (F, F_new) if batch else (F[None], F_new[None])
        if ks.reference is None:
            R = np.broadcast_to(np.eye(4), Fb.shape)
        elif batch:
            R = np.broadcast_to(self.ctx.pose_batch(ks.reference, H), Fb.shape)
        else:
            R = self.ctx.pose(ks.reference, H)[None]
        Rr = R[:, :3, :3]
        p_loc = np.einsum("kji,kj->ki", Rr, Fb[:, :3, 3] - R[:, :3, 3])
        d_loc = np.einsum("kji,kj->ki", Rr, Nb[:, :3, 3] - Fb[:, :3, 3])
        d_new = self.cylinder.scale_commands(p_loc, d_loc)
        out = np.array(Nb)
        out[:, :3, 3] = Fb[:, :3, 3] + np.einsum("kij,kj->ki", Rr, d_new)
        return out if batch else out[0]

    def apply(
        self, H: NDArray[np.float64], u: NDArray[np.float64], k_t: float, k_r: float, dt: float
    ) -> NDArray[np.float64]:
        im = self.im
        u = _deadzone(u, im.deadzone)
        if not u.any():
            return H
        F = self.feature.of(H)
        scale = im.scale
        if im.distance_scaling is not None:
            ds = im.distance_scaling
            ref = self.ctx.pose(ds.reference, H)
            d = float(np.linalg.norm(F[:3, 3] - ref[:3, 3]))
            scale *= _interp(d, ds.distance, ds.scale)
        if scale == 0.0:
            return H
        if im.kind == "pour":
            return self._pour(H, F, u, scale * im.gain * k_r * dt)
        v = (self.M @ u) * scale
        t = v[:3] * (k_t * dt)
        r = v[3:] * (k_r * dt)
        dR = euler_to_matrix(r) if r.any() else None
        F_new = F.copy()
        if im.reference == "local":
            if dR is not None:
                F_new[:3, :3] = F[:3, :3] @ dR
            F_new[:3, 3] = F[:3, 3] + F[:3, :3] @ t
        else:
            R_u = self.ctx.world.user2world[:3, :3] if im.reference == "user" else np.eye(3)
            if dR is not None:
                F_new[:3, :3] = (R_u @ dR @ R_u.T) @ F[:3, :3]
            F_new[:3, 3] = F[:3, 3] + R_u @ t
        if self.cylinder is not None:
            F_new = self._kmp_scale(H, F, F_new)
        return _reattach(H, F, F_new)

    def apply_batch(
        self, H: NDArray[np.float64], u: NDArray[np.float64], k_t: float, k_r: float, dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """:meth:`apply` for K poses ``H`` (K, 4, 4) and commands ``u`` (K, 3) in one call.

        Returns the poses (K, 4, 4) and which of them the mapping moved (K,) (the others are
        ``H`` unchanged, as :meth:`apply` returns its input).
        """
        im = self.im
        u = _deadzone(u, im.deadzone)
        moved = u.any(axis=1)
        if not moved.any():
            return H, moved
        F = self.feature.of_batch(H)
        scale = np.full(len(H), float(im.scale))
        if im.distance_scaling is not None:
            ds = im.distance_scaling
            ref = self.ctx.pose_batch(ds.reference, H)
            d = np.linalg.norm(F[:, :3, 3] - ref[..., :3, 3], axis=-1)
            scale = scale * _interp_batch(d, ds.distance, ds.scale)
        moved &= scale != 0.0
        if im.kind == "pour":
            return self._pour_batch(H, F, u, scale * (im.gain * k_r * dt), moved)
        v = (u @ self.M.T) * scale[:, None]
        t = v[:, :3] * (k_t * dt)
        r = v[:, 3:] * (k_r * dt)
        turn = r.any(axis=1)
        F_new = F.copy()
        R_F = F[:, :3, :3]
        if im.reference == "local":
            if turn.any():
                F_new[turn, :3, :3] = R_F[turn] @ se3.matrices_from_euler_xyz(r[turn])
            F_new[:, :3, 3] = F[:, :3, 3] + np.einsum("kij,kj->ki", R_F, t)
        else:
            R_u = self.ctx.world.user2world[:3, :3] if im.reference == "user" else np.eye(3)
            if turn.any():
                dR = R_u @ se3.matrices_from_euler_xyz(r[turn]) @ R_u.T
                F_new[turn, :3, :3] = dR @ R_F[turn]
            F_new[:, :3, 3] = F[:, :3, 3] + t @ R_u.T
        if self.cylinder is not None:
            F_new = self._kmp_scale(H, F, F_new)
        out = _reattach_batch(H, F, F_new)
        return np.where(moved[:, None, None], out, H), moved

    def _pour_batch(
        self,
        H: NDArray[np.float64],
        F: NDArray[np.float64],
        u: NDArray[np.float64],
        k: NDArray[np.float64],
        moved: NDArray[np.bool_],
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """:meth:`_pour` for K poses and commands (gains ``k`` (K,))."""
        x, found = _pour_axis_batch(self.ctx, F, self.im.target, H)
        R_u = self.ctx.world.user2world[:3, :3]
        s = np.einsum("ki,ki->k", u[:, :2] @ R_u[:, :2].T, x)
        moved = moved & found & (s != 0.0)
        axis = np.stack([-x[:, 1], x[:, 0], np.zeros(len(x))], axis=-1)  # up × x
        F_new = F.copy()
        F_new[:, :3, :3] = se3.so3_exp(axis * (k * s)[:, None]) @ F[:, :3, :3]
        out = _reattach_batch(H, F, F_new)
        return np.where(moved[:, None, None], out, H), moved

    def _pour(
        self, H: NDArray[np.float64], F: NDArray[np.float64], u: NDArray[np.float64], k: float
    ) -> NDArray[np.float64]:
        """Pour mapping (§4.2.2): rotate about the feature frame's origin, about the horizontal
        axis ``up × x`` where x points at the target, by ``k · ([u1, u2, 0] · x)`` (user frame)."""
        x = _pour_axis(self.ctx, F, self.im.target, H)
        if x is None:
            return H
        R_u = self.ctx.world.user2world[:3, :3]
        s = float((R_u[:, :2] @ u[:2]) @ x)
        if s == 0.0:
            return H
        axis = np.array([-x[1], x[0], 0.0])  # up × x
        dR = rot_exp(axis * (k * s))
        F_new = F.copy()
        F_new[:3, :3] = dR @ F[:3, :3]
        return _reattach(H, F, F_new)


def _pour_axis(
    ctx: FrameContext, F: NDArray[np.float64], target: FrameSpec | None, ee: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """Horizontal unit axis pointing at the target (§4.2.2), or the container's tilt direction."""
    cands = []
    if target is not None:
        d = ctx.pose(target, ee)[:3, 3] - F[:3, 3]
        cands.append((d, 0.01))
    cands.append((F[:3, 2], 1e-3))
    cands.append((F[:3, 0], 1e-6))
    for d, tol in cands:
        h = np.array([d[0], d[1], 0.0])
        n = float(np.linalg.norm(h))
        if n > tol:
            return h / n
    return None


def _pour_axis_batch(
    ctx: FrameContext, F: NDArray[np.float64], target: FrameSpec | None, ee: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """:func:`_pour_axis` for K feature frames: unit axes (K, 3) and which were found (K,)."""
    cands = []
    if target is not None:
        cands.append((ctx.pose_batch(target, ee)[..., :3, 3] - F[:, :3, 3], 0.01))
    cands.append((F[:, :3, 2], 1e-3))
    cands.append((F[:, :3, 0], 1e-6))
    x = np.zeros((len(F), 3))
    found = np.zeros(len(F), dtype=bool)
    for d, tol in cands:
        h = np.array(d)
        h[:, 2] = 0.0
        n = np.linalg.norm(h, axis=-1)
        take = ~found & (n > tol)
        x[take] = h[take] / n[take, None]
        found |= take
    return x, found
