"""Parameterised surface models of thesis §6.2.1 (plane, planar, line, prismatic, arc circle,
axial rotation).

``dofs`` is (translational, rotational) freedom left to the end-effector; the exact semantics
of each model's projection (position *and* orientation) are tabulated in
``docs/constraints.md``. A model whose ``orientation`` is ``None`` leaves orientation free
(it then behaves like its position-only counterpart).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.constraints import _kernels as K
from sctlearn.constraints._model import (
    GeometricModel,
    interval,
    jsonable_interval,
    quat_list,
    quat_matrix,
    scalar,
    unit3,
    vec3,
)
from sctlearn.constraints.base import register

Array = NDArray[np.float64]

__all__ = ["Plane", "Planar", "Line", "Prismatic", "ArcCircle", "AxialRotation"]


def _opt_quat(value: Any, name: str, model: str) -> Array | None:
    return None if value is None else quat_matrix(value, name, model)


def _opt_quat_out(R: Array | None) -> list[float] | None:
    return None if R is None else quat_list(R)


@register
class Plane(GeometricModel):
    """Position on a plane, orientation free: DoFs (2, 3).

    Parameters
    ----------
    point : (3,)
        A point on the plane, metres.
    normal : (3,)
        Plane normal (normalised on construction).
    """

    name = "Plane"
    dofs = (2, 3)
    min_points = 3
    n_params = 3
    param_names = ("point", "normal")

    def __init__(self, point: npt.ArrayLike = (0, 0, 0), normal: npt.ArrayLike = (0, 0, 1)):
        self.point = vec3(point, "point", self.name)
        self.normal = unit3(normal, "normal", self.name)

    @staticmethod
    def _kernel(p: Array, R: Array, *, point: Array, normal: Array) -> tuple[Array, None]:
        return K.project_plane(p, point, normal), None


@register
class Planar(GeometricModel):
    """Position on a plane, orientation rotating only about the normal: DoFs (2, 1).

    Parameters
    ----------
    point, normal : (3,)
        The plane, as :class:`Plane`.
    orientation : (4,) or None
        Reference orientation (quaternion x, y, z, w, in the model frame). Projected
        orientations are ``Rot(normal, ψ)·R_ref`` with ψ the twist of the pose's rotation
        relative to ``R_ref`` about the normal. ``None`` leaves orientation free.
    """

    name = "Planar"
    dofs = (2, 1)
    min_points = 3
    n_params = 6
    uses_orientation = True
    param_names = ("point", "normal", "orientation")

    def __init__(
        self,
        point: npt.ArrayLike = (0, 0, 0),
        normal: npt.ArrayLike = (0, 0, 1),
        orientation: npt.ArrayLike | None = (0, 0, 0, 1),
    ):
        self.point = vec3(point, "point", self.name)
        self.normal = unit3(normal, "normal", self.name)
        self.R_ref = _opt_quat(orientation, "orientation", self.name)

    def _param_value(self, key: str) -> Any:
        if key == "orientation":
            return _opt_quat_out(self.R_ref)
        return super()._param_value(key)

    def _arrays(self) -> dict[str, Any]:
        return {"point": self.point, "normal": self.normal, "R_ref": self.R_ref}

    @staticmethod
    def _kernel(
        p: Array, R: Array, *, point: Array, normal: Array, R_ref: Array | None
    ) -> tuple[Array, Array | None]:
        p2 = K.project_plane(p, point, normal)
        if R_ref is None:
            return p2, None
        return p2, K.project_twist(R, R_ref, normal)


@register
class Line(GeometricModel):
    """Position on a line (optionally a segment of it), orientation free: DoFs (1, 3).

    Parameters
    ----------
    point : (3,)
        Origin of the line coordinate, metres.
    direction : (3,)
        Line direction (normalised).
    range : [lo, hi] or None
        Allowed interval of the coordinate ``(p − point)·direction``, metres; ``None`` is the
        infinite line.
    """

    name = "Line"
    dofs = (1, 3)
    min_points = 2
    n_params = 4
    param_names = ("point", "direction", "range")

    def __init__(
        self,
        point: npt.ArrayLike = (0, 0, 0),
        direction: npt.ArrayLike = (1, 0, 0),
        range: npt.ArrayLike | None = None,  # noqa: A002 - the documented JSON key
    ):
        self.point = vec3(point, "point", self.name)
        self.direction = unit3(direction, "direction", self.name)
        self.lo, self.hi = interval(range, "range", self.name)

    def _param_value(self, key: str) -> Any:
        if key == "range":
            return jsonable_interval(self.lo, self.hi)
        return super()._param_value(key)

    def _arrays(self) -> dict[str, Any]:
        return {"point": self.point, "direction": self.direction, "lo": self.lo, "hi": self.hi}

    @staticmethod
    def _kernel(
        p: Array, R: Array, *, point: Array, direction: Array, lo: Any, hi: Any
    ) -> tuple[Array, None]:
        return K.project_line(p, point, direction, lo, hi), None


@register
class Prismatic(GeometricModel):
    """Position on a line, orientation fixed: DoFs (1, 0) (drawer pull, thesis Fig. 6.2 A).

    Parameters
    ----------
    point, direction, range
        The line, as :class:`Line`.
    orientation : (4,) or None
        The fixed end-effector orientation (quaternion x, y, z, w). ``None`` leaves
        orientation free (the model then behaves as :class:`Line`).
    """

    name = "Prismatic"
    dofs = (1, 0)
    min_points = 2
    n_params = 7
    uses_orientation = True
    param_names = ("point", "direction", "orientation", "range")

    def __init__(
        self,
        point: npt.ArrayLike = (0, 0, 0),
        direction: npt.ArrayLike = (1, 0, 0),
        orientation: npt.ArrayLike | None = (0, 0, 0, 1),
        range: npt.ArrayLike | None = None,  # noqa: A002
    ):
        self.point = vec3(point, "point", self.name)
        self.direction = unit3(direction, "direction", self.name)
        self.R_ref = _opt_quat(orientation, "orientation", self.name)
        self.lo, self.hi = interval(range, "range", self.name)

    def _param_value(self, key: str) -> Any:
        if key == "range":
            return jsonable_interval(self.lo, self.hi)
        if key == "orientation":
            return _opt_quat_out(self.R_ref)
        return super()._param_value(key)

    def _arrays(self) -> dict[str, Any]:
        return {
            "point": self.point,
            "direction": self.direction,
            "R_ref": self.R_ref,
            "lo": self.lo,
            "hi": self.hi,
        }

    @staticmethod
    def _kernel(
        p: Array,
        R: Array,
        *,
        point: Array,
        direction: Array,
        R_ref: Array | None,
        lo: Any,
        hi: Any,
    ) -> tuple[Array, Array | None]:
        p2 = K.project_line(p, point, direction, lo, hi)
        if R_ref is None:
            return p2, None
        shape = np.broadcast_shapes(R.shape, np.shape(R_ref))
        return p2, np.broadcast_to(R_ref, shape)


@register
class ArcCircle(GeometricModel):
    """Position on a circle, orientation free: DoFs (1, 3).

    (The thesis lists "(3, 0)" for the arc circle in §6.2.1; a position on a circle has one
    translational DoF, and this model leaves orientation free — the orientation-coupled
    variant is :class:`AxialRotation`. See ``docs/constraints.md``.)

    Parameters
    ----------
    center : (3,)
        Circle centre, metres.
    normal : (3,)
        Normal of the circle's plane (normalised).
    radius : float
        Radius, metres (> 0).
    """

    name = "ArcCircle"
    dofs = (1, 3)
    min_points = 3
    n_params = 6
    param_names = ("center", "normal", "radius")

    def __init__(
        self,
        center: npt.ArrayLike = (0, 0, 0),
        normal: npt.ArrayLike = (0, 0, 1),
        radius: float = 1.0,
    ):
        self.center = vec3(center, "center", self.name)
        self.normal = unit3(normal, "normal", self.name)
        self.radius = scalar(radius, "radius", self.name)

    @staticmethod
    def _kernel(
        p: Array, R: Array, *, center: Array, normal: Array, radius: Any
    ) -> tuple[Array, None]:
        p2, _ = K.project_circle(p, center, normal, radius)
        return p2, None


@register
class AxialRotation(GeometricModel):
    """Rotation about a fixed axis (door, cabinet): position on a circle about the axis and
    orientation turning with it — one DoF, the angle; reported as DoFs (0, 1).

    The pose at angle φ is ``p = axis_point + radius·u(φ)``, ``R = F(φ)·R_local`` with
    ``F = [u, axis × u, axis]`` the radial frame. The projection takes φ from the position
    (for a position on the axis, from the orientation's radial axis ``R·R_localᵀ·x̂``; if that
    is parallel to the axis too, from the fixed basis vector ``e1``).

    Parameters
    ----------
    axis_point : (3,)
        Centre of the circle (the point of the axis in the plane of the motion), metres.
    axis_direction : (3,)
        Rotation axis (normalised).
    radius : float
        Distance of the end-effector from the axis, metres (≥ 0; 0 is a pure rotation).
    orientation : (4,) or None
        End-effector orientation *in the radial frame* ``F`` (quaternion x, y, z, w); use
        :meth:`orientation_from_pose` to get it from a reference pose. ``None`` leaves
        orientation free (position-only axial rotation).
    """

    name = "AxialRotation"
    dofs = (0, 1)
    min_points = 3
    n_params = 9
    uses_orientation = True
    param_names = ("axis_point", "axis_direction", "radius", "orientation")

    def __init__(
        self,
        axis_point: npt.ArrayLike = (0, 0, 0),
        axis_direction: npt.ArrayLike = (0, 0, 1),
        radius: float = 1.0,
        orientation: npt.ArrayLike | None = None,
    ):
        self.axis_point = vec3(axis_point, "axis_point", self.name)
        self.axis_direction = unit3(axis_direction, "axis_direction", self.name)
        self.radius = scalar(radius, "radius", self.name, strict=False)
        self.R_local = _opt_quat(orientation, "orientation", self.name)

    def _param_value(self, key: str) -> Any:
        if key == "orientation":
            return _opt_quat_out(self.R_local)
        return super()._param_value(key)

    def _arrays(self) -> dict[str, Any]:
        return {
            "axis_point": self.axis_point,
            "axis_direction": self.axis_direction,
            "radius": self.radius,
            "R_local": self.R_local,
        }

    def orientation_from_pose(self, H_ref: npt.ArrayLike) -> list[float]:
        """The ``orientation`` (x, y, z, w) that puts the pose ``H_ref`` (4, 4) on the model."""
        H = se3.check_poses(H_ref, "H_ref")
        _, _, u = K.axial_decompose(H[:3, 3], self.axis_point, self.axis_direction)
        F = K.radial_frame(u, self.axis_direction)
        return quat_list(F.T @ H[:3, :3])

    @staticmethod
    def _kernel(
        p: Array,
        R: Array,
        *,
        axis_point: Array,
        axis_direction: Array,
        radius: Any,
        R_local: Array | None,
    ) -> tuple[Array, Array | None]:
        a = axis_direction
        _, r, u = K.axial_decompose(p, axis_point, a)
        if R_local is not None and np.any(r <= K.EPS):
            # a position on the axis has no angle: take it from the orientation instead
            guess = (R @ np.swapaxes(R_local, -1, -2))[..., :, 0]
            guess = guess - K.dot(guess, a)[..., None] * a
            gn = np.linalg.norm(guess, axis=-1)
            use = (r <= K.EPS) & (gn > K.EPS)
            u = np.where(use[..., None], guess / np.where(gn > K.EPS, gn, 1.0)[..., None], u)
        p2 = axis_point + np.asarray(radius)[..., None] * u
        if R_local is None:
            return p2, None
        return p2, K.radial_frame(u, a) @ R_local
