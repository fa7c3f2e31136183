"""Parameterised volume models of thesis §6.2.2 (cone, curved funnel, cylinder) plus the
run-time workspace volumes sphere and box.

Volumes constrain position only; orientation is always left free (DoFs (3, 3) inside).
``projection`` chooses the set: ``surface`` (the lateral surface), ``inside`` (the solid;
poses inside are unchanged) or ``outside`` (its complement; poses outside are unchanged).

The solids of revolution (cone, funnel, cylinder) use the *radial* projection of §4.3.2: a
pose is moved at constant height along the axis (height clipped to the solid's extent),
towards or away from the axis. On a cone this is the thesis' "sliding" projection: pushing
along the axis while on the wall slides the end-effector towards the tip.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn.constraints import _kernels as K
from sctlearn.constraints._model import (
    VolumeModel,
    quat_list,
    quat_matrix,
    scalar,
    unit3,
    vec3,
)
from sctlearn.constraints.base import register
from sctlearn.errors import ModelError

Array = NDArray[np.float64]

__all__ = ["Cone", "Cylinder", "CurvedFunnel", "Sphere", "Box"]


class _RevolutionVolume(VolumeModel):
    """A solid of revolution: an axis from the ``origin`` parameter along ``direction`` over
    ``[0, length]`` with the radius profile :meth:`_profile`, projected radially (§4.3.2)."""

    #: Name of the parameter the axis starts at (``apex`` or ``point``).
    origin: ClassVar[str]

    def _set_axis(self, origin: npt.ArrayLike, direction: npt.ArrayLike) -> None:
        setattr(self, self.origin, vec3(origin, self.origin, self.name))
        self.direction = unit3(direction, "direction", self.name)

    @staticmethod
    def _profile(h: Array, length: Any, **shape: Any) -> Array:
        """Radius ``(…)`` at heights ``h`` along the axis (metres)."""
        raise NotImplementedError

    @classmethod
    def _kernel(  # type: ignore[override]
        cls, p: Array, R: Array, *, direction: Array, length: Any, mode: str, **shape: Any
    ) -> tuple[Array, None]:
        origin = shape.pop(cls.origin)

        def profile(h: Array) -> Array:
            return cls._profile(h, length, **shape)

        return K.project_revolution_points(p, origin, direction, length, profile, mode), None


@register
class Cone(_RevolutionVolume):
    """A solid cone with its tip at ``apex`` opening along ``direction``.

    Parameters
    ----------
    apex : (3,)
        Tip, metres.
    direction : (3,)
        Axis from the apex into the cone (normalised).
    aperture_angle : float
        Half-angle, rad, in (0, π/2).
    length : float
        Height of the cone along the axis, metres (> 0).
    projection : {"surface", "inside", "outside"}
        Default ``inside``.
    """

    name = "Cone"
    min_points = 3
    n_params = 7
    param_names = ("apex", "direction", "aperture_angle", "length")
    origin = "apex"

    def __init__(
        self,
        apex: npt.ArrayLike = (0, 0, 0),
        direction: npt.ArrayLike = (1, 0, 0),
        aperture_angle: float = 0.4,
        length: float = 0.4,
        projection: str = "inside",
    ):
        self._set_axis(apex, direction)
        self.aperture_angle = scalar(aperture_angle, "aperture_angle", self.name)
        if self.aperture_angle >= np.pi / 2:
            raise ModelError(
                f"{self.name}: aperture_angle must be < pi/2 rad, got {aperture_angle!r}"
            )
        self.length = scalar(length, "length", self.name)
        self._set_projection(projection)

    def volume(self) -> float:
        """``π L³ tan²θ / 3``, m³."""
        return float(self._volume(self.aperture_angle, self.length))

    @staticmethod
    def _volume(aperture_angle: Array, length: Array) -> Array:
        return np.pi * length**3 * np.tan(aperture_angle) ** 2 / 3.0

    @staticmethod
    def _profile(h: Array, length: Any, *, aperture_angle: Any) -> Array:  # type: ignore[override]
        return np.clip(h, 0.0, length) * np.tan(aperture_angle)


@register
class Cylinder(_RevolutionVolume):
    """A solid circular cylinder from ``point`` along ``direction``.

    Parameters
    ----------
    point : (3,)
        Centre of the base disc, metres.
    direction : (3,)
        Axis (normalised); the cylinder spans ``[0, length]`` along it.
    radius : float
        Metres (> 0).
    length : float
        Metres (> 0).
    projection : {"surface", "inside", "outside"}
        Default ``inside``.
    """

    name = "Cylinder"
    min_points = 3
    n_params = 7
    param_names = ("point", "direction", "radius", "length")
    origin = "point"

    def __init__(
        self,
        point: npt.ArrayLike = (0, 0, 0),
        direction: npt.ArrayLike = (0, 0, 1),
        radius: float = 0.1,
        length: float = 0.4,
        projection: str = "inside",
    ):
        self._set_axis(point, direction)
        self.radius = scalar(radius, "radius", self.name)
        self.length = scalar(length, "length", self.name)
        self._set_projection(projection)

    def volume(self) -> float:
        """``π r² L``, m³."""
        return float(self._volume(self.radius, self.length))

    @staticmethod
    def _volume(radius: Array, length: Array) -> Array:
        return np.pi * radius**2 * length

    @staticmethod
    def _profile(h: Array, length: Any, *, radius: Any) -> Array:  # type: ignore[override]
        return np.broadcast_to(np.asarray(radius, dtype=np.float64), np.shape(h))


@register
class CurvedFunnel(_RevolutionVolume):
    """A funnel of revolution whose radius grows along the axis as a power law.

    Radius at height ``h`` ∈ [0, length]: ``neck_radius + (mouth_radius − neck_radius)·
    (h / length)^exponent``. ``exponent = 1`` with ``neck_radius = 0`` is a cone; ``exponent
    > 1`` gives a trumpet that stays narrow near the neck and flares at the mouth (guidance that
    tightens late); ``exponent < 1`` a bowl that tightens early.

    Parameters
    ----------
    apex : (3,)
        Centre of the neck (the narrow end), metres.
    direction : (3,)
        Axis from the neck towards the mouth (normalised).
    length : float
        Metres (> 0).
    mouth_radius : float
        Radius at ``h = length``, metres (> 0).
    neck_radius : float
        Radius at ``h = 0``, metres (≥ 0, ≤ mouth_radius). Default 0.
    exponent : float
        Profile exponent (> 0). Default 2.
    projection : {"surface", "inside", "outside"}
        Default ``inside``.
    """

    name = "CurvedFunnel"
    min_points = 3
    n_params = 8
    param_names = ("apex", "direction", "length", "mouth_radius", "neck_radius", "exponent")
    origin = "apex"

    def __init__(
        self,
        apex: npt.ArrayLike = (0, 0, 0),
        direction: npt.ArrayLike = (1, 0, 0),
        length: float = 0.4,
        mouth_radius: float = 0.15,
        neck_radius: float = 0.0,
        exponent: float = 2.0,
        projection: str = "inside",
    ):
        self._set_axis(apex, direction)
        self.length = scalar(length, "length", self.name)
        self.mouth_radius = scalar(mouth_radius, "mouth_radius", self.name)
        self.neck_radius = scalar(neck_radius, "neck_radius", self.name, strict=False)
        if self.neck_radius > self.mouth_radius:
            raise ModelError(f"{self.name}: neck_radius must be <= mouth_radius")
        self.exponent = scalar(exponent, "exponent", self.name)
        self._set_projection(projection)

    def volume(self) -> float:
        """``π L (a² + 2ab/(k+1) + b²/(2k+1))`` with a = neck, b = mouth − neck, k = exponent."""
        return float(self._volume(self.length, self.mouth_radius, self.neck_radius, self.exponent))

    @staticmethod
    def _volume(length: Array, mouth_radius: Array, neck_radius: Array, exponent: Array) -> Array:
        a = neck_radius
        b = mouth_radius - neck_radius
        k = exponent
        return np.pi * length * (a * a + 2 * a * b / (k + 1) + b * b / (2 * k + 1))

    @staticmethod
    def _profile(  # type: ignore[override]
        h: Array, length: Any, *, mouth_radius: Any, neck_radius: Any, exponent: Any
    ) -> Array:
        s = np.clip(h / length, 0.0, 1.0)
        return neck_radius + (mouth_radius - neck_radius) * s**exponent


@register
class Sphere(VolumeModel):
    """A ball (run-time workspace volume; not fitted by default).

    Parameters
    ----------
    center : (3,)
        Metres.
    radius : float
        Metres (> 0).
    projection : {"surface", "inside", "outside"}
        Default ``inside``. Radial projection; the centre itself maps along ``+x`` for
        ``surface`` / ``outside``.
    """

    name = "Sphere"
    min_points = 2
    n_params = 4
    param_names = ("center", "radius")

    def __init__(
        self, center: npt.ArrayLike = (0, 0, 0), radius: float = 0.1, projection: str = "inside"
    ):
        self.center = vec3(center, "center", self.name)
        self.radius = scalar(radius, "radius", self.name)
        self._set_projection(projection)

    def volume(self) -> float:
        return float(self._volume(self.radius))

    @staticmethod
    def _volume(radius: Array) -> Array:
        return 4.0 / 3.0 * np.pi * radius**3

    @staticmethod
    def _kernel(p: Array, R: Array, *, center: Array, radius: Any, mode: str) -> tuple[Array, None]:
        v = p - center
        r = np.linalg.norm(v, axis=-1)
        u = K.normalize(v)
        radius = np.asarray(radius, dtype=np.float64)
        if mode == "surface":
            r2 = np.broadcast_to(radius, r.shape)
        elif mode == "inside":
            r2 = np.minimum(r, radius)
        else:
            r2 = np.maximum(r, radius)
        return center + r2[..., None] * u, None


@register
class Box(VolumeModel):
    """An oriented box (run-time workspace volume; not fitted by default).

    Parameters
    ----------
    center : (3,)
        Metres.
    size : (3,)
        Full edge lengths along the box axes, metres (> 0).
    orientation : (4,)
        Box axes as a quaternion (x, y, z, w); default identity.
    projection : {"surface", "inside", "outside"}
        Default ``inside``. ``inside`` clamps to the box; ``surface`` / ``outside`` move a
        point inside to the nearest face (ties: the lowest axis index).
    """

    name = "Box"
    min_points = 2
    n_params = 9
    param_names = ("center", "size", "orientation")

    def __init__(
        self,
        center: npt.ArrayLike = (0, 0, 0),
        size: npt.ArrayLike = (0.1, 0.1, 0.1),
        orientation: npt.ArrayLike = (0, 0, 0, 1),
        projection: str = "inside",
    ):
        self.center = vec3(center, "center", self.name)
        self.size = vec3(size, "size", self.name)
        if np.any(self.size <= 0):
            raise ModelError(f"{self.name}: size must be positive, got {size!r}")
        self.R_box = quat_matrix(orientation, "orientation", self.name)
        self._set_projection(projection)

    def _param_value(self, key: str) -> Any:
        if key == "orientation":
            return quat_list(self.R_box)
        return [float(x) for x in getattr(self, key)]

    def _arrays(self) -> dict[str, Any]:
        return {"center": self.center, "half": self.size / 2.0, "R_box": self.R_box}

    def volume(self) -> float:
        return float(np.prod(self.size))

    @staticmethod
    def _kernel(
        p: Array, R: Array, *, center: Array, half: Array, R_box: Array, mode: str
    ) -> tuple[Array, None]:
        local = np.einsum("...ji,...j->...i", R_box, p - center)  # R_boxᵀ (p − c)
        clamped = np.clip(local, -half, half)
        inside = np.all(np.abs(local) < half, axis=-1)
        # nearest face for points strictly inside
        gap = half - np.abs(local)
        axis = np.argmin(gap, axis=-1)
        onehot = np.arange(3) == axis[..., None]
        sign = np.where(local >= 0, 1.0, -1.0)
        to_face = np.where(onehot, sign * half, local)
        if mode == "inside":
            out = clamped
        elif mode == "surface":
            out = np.where(inside[..., None], to_face, clamped)
        else:
            out = np.where(inside[..., None], to_face, local)
        return center + np.einsum("...ij,...j->...i", R_box, out), None
