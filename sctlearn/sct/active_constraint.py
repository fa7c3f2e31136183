"""Compiled active constraints (thesis §4.3, Algorithm 2, eq. 4.4): DOF fixes, explicit
constraint models bound to world frames, and the functional ``tilt_towards`` constraint.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import ModelError
from sctlearn.sct._fast import euler_to_matrix, inv1, matrix_to_euler, rot_exp, rot_log
from sctlearn.sct.feature import _Feature, _interp, _interp_batch, _reattach, _reattach_batch
from sctlearn.sct.frames import EE_VARIANTS, FrameContext, split_name
from sctlearn.sct.model import ActiveConstraint, Skill
from sctlearn.sct.refs import FrameValue, KwargRef
from sctlearn.sct.validate import model_kwargs_names


def _kwarg_dynamic(v: KwargRef, skill: Skill) -> bool:
    """True when a keyword changes from one cycle to the next within a state (it reads EE, an
    end-effector variant or an attached entity), so the model is rebuilt on every use."""
    for spec in v.frames():
        for n in spec.names():
            ent, _ = split_name(n)
            if n == "EE.START_OF_STATE":
                continue  # constant within a state; the cache key includes the state entry
            if (
                n in EE_VARIANTS
                or ent == "EE"
                or (ent in skill.entities and skill.entities[ent].attached)
            ):
                return True
    return False


class _Constraint:
    """Common interface: ``apply(H) -> H`` and ``distance(H) -> float``."""

    def __init__(self, ac: ActiveConstraint, ctx: FrameContext) -> None:
        self.ac = ac
        self.ctx = ctx
        self.feature = _Feature(ac.frame, ctx)

    def apply(self, H: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    def distance(self, H: NDArray[np.float64]) -> float:  # pragma: no cover
        raise NotImplementedError

    def apply_batch(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`apply` for K poses (K, 4, 4); the one-pose path K times unless overridden."""
        return np.stack([self.apply(h) for h in H])


class _DofFix(_Constraint):
    """DoF fixing in a reference frame (§4.3.2): fixed values or [lo, hi] ranges per DoF."""

    def __init__(self, ac: ActiveConstraint, ctx: FrameContext) -> None:
        super().__init__(ac, ctx)
        self.pos = [(i, v) for i, v in enumerate(ac.fixed[:3]) if v is not None]
        self.rot = [(i, v) for i, v in enumerate(ac.fixed[3:]) if v is not None]
        self.R_fixed = None
        if len(self.rot) == 3 and all(not isinstance(v, tuple) for _, v in self.rot):
            self.R_fixed = euler_to_matrix(np.array([v for _, v in self.rot], dtype=np.float64))

    def _target(self, F_ref: NDArray[np.float64]) -> NDArray[np.float64]:
        out = F_ref.copy()
        for i, v in self.pos:
            if isinstance(v, tuple):
                out[i, 3] = min(max(out[i, 3], v[0]), v[1])
            else:
                out[i, 3] = v
        if self.R_fixed is not None:
            out[:3, :3] = self.R_fixed
        elif self.rot:
            rpy = matrix_to_euler(F_ref[:3, :3])
            for i, v in self.rot:
                if isinstance(v, tuple):
                    rpy[i] = min(max(rpy[i], v[0]), v[1])
                else:
                    rpy[i] = v
            out[:3, :3] = euler_to_matrix(rpy)
        return out

    def _ref(self, H: NDArray[np.float64]) -> NDArray[np.float64] | None:
        return None if self.ac.reference is None else self.ctx.pose(self.ac.reference, H)

    def _target_batch(self, F_ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`_target` for poses (K, 4, 4)."""
        out = np.array(F_ref)
        for i, v in self.pos:
            if isinstance(v, tuple):
                out[:, i, 3] = np.clip(out[:, i, 3], v[0], v[1])
            else:
                out[:, i, 3] = v
        if self.R_fixed is not None:
            out[:, :3, :3] = self.R_fixed
        elif self.rot:
            rpy = se3.euler_xyz_from_matrices(F_ref[:, :3, :3])
            for i, v in self.rot:
                if isinstance(v, tuple):
                    rpy[:, i] = np.clip(rpy[:, i], v[0], v[1])
                else:
                    rpy[:, i] = v
            out[:, :3, :3] = se3.matrices_from_euler_xyz(rpy)
        return out

    def apply_batch(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        F = self.feature.of_batch(H)
        if self.ac.reference is None:
            return _reattach_batch(H, F, self._target_batch(F))
        ref = self.ctx.pose_batch(self.ac.reference, H)
        F_new = ref @ self._target_batch(se3.inv(ref) @ F)
        return _reattach_batch(H, F, F_new)

    def apply(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        F = self.feature.of(H)
        ref = self._ref(H)
        if ref is None:
            F_new = self._target(F)
        else:
            F_new = ref @ self._target(inv1(ref) @ F)
        return _reattach(H, F, F_new)

    def distance(self, H: NDArray[np.float64]) -> float:
        F = self.feature.of(H)
        ref = self._ref(H)
        F_ref = F if ref is None else inv1(ref) @ F
        T = self._target(F_ref)
        return float(
            np.linalg.norm(T[:3, 3] - F_ref[:3, 3])
            + se3.ALPHA * np.linalg.norm(rot_log(T[:3, :3] @ F_ref[:3, :3].T))
        )


class _Model(_Constraint):
    """An explicit model of :mod:`sctlearn.constraints` applied to a feature frame (Algorithm 2)."""

    def __init__(
        self,
        ac: ActiveConstraint,
        ctx: FrameContext,
        skill: Skill,
        attrs: dict[str, dict[str, Any]],
        version_of,
    ) -> None:
        super().__init__(ac, ctx)
        from sctlearn.constraints import get_model_class

        self.cls = get_model_class(ac.model)
        self.kwargs = model_kwargs_names(self.cls.name, ac.kwargs)
        self.dynamic = any(_kwarg_dynamic(v, skill) for v in self.kwargs.values()) or (
            ac.reference is not None and _kwarg_dynamic(FrameValue(ac.reference), skill)
        )
        # one model for every pose of a batch unless a keyword or the reference follows EE
        self.per_pose = any(v.moves_with_ee(ctx.attached) for v in self.kwargs.values()) or (
            ac.reference is not None and ctx.moves_with_ee(ac.reference)
        )
        self.attrs = attrs
        self.version_of = version_of
        self._key: Any = None
        self._model: Any = None

    def _ref(
        self, H: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """(ref2world, world2ref) of the model's reference frame with EE = ``H``, or None."""
        if self.ac.reference is None:
            return None
        R = self.ctx.pose(self.ac.reference, H)
        return R, inv1(R)

    def model(self, H: NDArray[np.float64]) -> Any:
        """The model with its frame keywords resolved with EE = ``H`` (cached unless dynamic)."""
        key = self.version_of()
        if self._model is None or self.dynamic or key != self._key:
            kw = {k: v.resolve(self.ctx, H, self.attrs) for k, v in self.kwargs.items()}
            ref = self._ref(H)
            if ref is not None:
                kw = {k: self.kwargs[k].to_local(kw[k], ref[1], self.ctx, H) for k in self.kwargs}
            if self.ac.projection is not None:
                kw["projection"] = self.ac.projection
            ori = kw.get("orientation")
            if isinstance(ori, np.ndarray) and ori.shape == (4, 4):
                if hasattr(self.cls, "orientation_from_pose"):
                    kw["orientation"] = None
                    kw["orientation"] = self.cls(**kw).orientation_from_pose(ori)
                else:
                    kw["orientation"] = se3.quaternions_from_matrices(ori[:3, :3])
            try:
                self._model = self.cls(**kw)
            except ModelError:
                raise
            except (TypeError, ValueError) as exc:
                raise ModelError(f"{self.cls.name}: bad parameters ({exc})") from None
            self._key = key
        return self._model

    def apply(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        F = self.feature.of(H)
        m = self.model(H)
        ref = self._ref(H)
        if ref is None:
            F_new = np.asarray(m.project(F[None]))[0]
        else:
            F_new = ref[0] @ np.asarray(m.project((ref[1] @ F)[None]))[0]
        return _reattach(H, F, F_new)

    def apply_batch(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.per_pose:
            return super().apply_batch(H)
        F = self.feature.of_batch(H)
        m = self.model(H[0])  # keywords and reference do not depend on EE
        ref = self._ref(H[0])
        if ref is None:
            F_new = np.asarray(m.project(F))
        else:
            F_new = ref[0] @ np.asarray(m.project(ref[1] @ F))
        return _reattach_batch(H, F, F_new)

    def distance(self, H: NDArray[np.float64]) -> float:
        F = self.feature.of(H)
        ref = self._ref(H)
        F_loc = F if ref is None else ref[1] @ F
        return float(np.asarray(self.model(H).distance(F_loc[None]))[0])


class _TiltTowards(_Constraint):
    """Orientation of the feature frame tilted towards a target by an angle that is a function of
    the horizontal distance (pour skill, Fig. 4.1 'Tilt towards target')."""

    def _target(self, F: NDArray[np.float64], H: NDArray[np.float64]) -> NDArray[np.float64]:
        T = self.ctx.pose(self.ac.target, H)
        d = T[:3, 3] - F[:3, 3]
        d[2] = 0.0
        dist = float(np.linalg.norm(d))
        up = np.array([0.0, 0.0, 1.0])
        z = F[:3, 2]
        w = np.cross(z, up)
        sn = float(np.linalg.norm(w))
        cz = float(z @ up)
        if sn > 1e-12:
            R_up = rot_exp(w * (math.atan2(sn, cz) / sn)) @ F[:3, :3]
        elif cz > 0:
            R_up = F[:3, :3]
        else:
            R_up = rot_exp(np.array([math.pi, 0.0, 0.0])) @ F[:3, :3]
        out = F.copy()
        if dist < 1e-9:
            out[:3, :3] = R_up
            return out
        alpha = _interp(dist, self.ac.distance, self.ac.angle)
        h = np.cross(up, d / dist)
        out[:3, :3] = rot_exp(h * alpha) @ R_up
        return out

    def _target_batch(self, F: NDArray[np.float64], H: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`_target` for K feature frames (K, 4, 4), branches as masks."""
        T = self.ctx.pose_batch(self.ac.target, H)
        d = T[..., :3, 3] - F[:, :3, 3]
        d[:, 2] = 0.0
        dist = np.linalg.norm(d, axis=-1)
        up = np.array([0.0, 0.0, 1.0])
        z = F[:, :3, 2]
        w = np.cross(z, up)
        sn = np.linalg.norm(w, axis=-1)
        cz = z @ up
        tilted = sn > 1e-12
        rv = np.where(
            tilted[:, None],
            w * (np.arctan2(sn, cz) / np.where(tilted, sn, 1.0))[:, None],
            np.where((cz > 0)[:, None], 0.0, np.array([math.pi, 0.0, 0.0])),
        )
        R_up = np.where(
            (tilted | (cz <= 0))[:, None, None], se3.so3_exp(rv) @ F[:, :3, :3], F[:, :3, :3]
        )
        far = dist >= 1e-9
        alpha = _interp_batch(dist, self.ac.distance, self.ac.angle)
        h = np.cross(up, d / np.where(far, dist, 1.0)[:, None])
        R = se3.so3_exp(h * alpha[:, None]) @ R_up
        out = np.array(F)
        out[:, :3, :3] = np.where(far[:, None, None], R, R_up)
        return out

    def apply(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        F = self.feature.of(H)
        return _reattach(H, F, self._target(F, H))

    def apply_batch(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        F = self.feature.of_batch(H)
        return _reattach_batch(H, F, self._target_batch(F, H))

    def distance(self, H: NDArray[np.float64]) -> float:
        F = self.feature.of(H)
        T = self._target(F, H)
        return float(se3.ALPHA * np.linalg.norm(rot_log(T[:3, :3] @ F[:3, :3].T)))


class _KMPCylinder(_Constraint):
    """Generalized cylinder of a KMP model file (§7.3.1, Algorithm 4): the feature frame's
    position, expressed in ``reference`` (the frame the model was fitted in, usually an entity's
    object frame), is projected into the elliptic tube around the KMP mean; its orientation and
    its motion along the directrix are free."""

    def __init__(self, ac: ActiveConstraint, ctx: FrameContext) -> None:
        super().__init__(ac, ctx)
        from sctlearn.kmp.skill import load_cylinder

        self.model, self.cylinder = load_cylinder(ac.model_file, ac.std_threshold)

    def _local(self, F: NDArray[np.float64], H: NDArray[np.float64]):
        """(ref2world, feature frames in the reference frame) for one (4, 4) or K poses."""
        if self.ac.reference is None:
            return None, F
        if F.ndim == 3:
            R = self.ctx.pose_batch(self.ac.reference, H)
            return R, se3.inv(R) @ F
        R = self.ctx.pose(self.ac.reference, H)
        return R, inv1(R) @ F

    def apply(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        F = self.feature.of(H)
        R, F_loc = self._local(F, H)
        F_new = self.cylinder.project(F_loc[None])[0]
        if R is not None:
            F_new = R @ F_new
        return _reattach(H, F, F_new)

    def apply_batch(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        F = self.feature.of_batch(H)
        R, F_loc = self._local(F, H)
        F_new = self.cylinder.project(F_loc)
        if R is not None:
            F_new = R @ F_new
        return _reattach_batch(H, F, F_new)

    def distance(self, H: NDArray[np.float64]) -> float:
        F = self.feature.of(H)
        _, F_loc = self._local(F, H)
        return float(self.cylinder.distance(F_loc[None])[0])
