"""Virtual workspace boundaries around the user (thesis §3.4.2) and eq. 3.8 integration.

A boundary is a restricted zone the end-effector must not enter: a ``sphere`` (the head), a
vertical ``cylinder`` (the body), or a ``plane`` (everything on the negative side of its
normal is restricted). Each zone gives a signed distance (positive outside) and a projection
onto its surface; the measured end-effector is kept outside by the controller's virtual
forces, and direct control stops integrating velocity towards a hit boundary (eq. 3.8).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn.errors import WorldError

__all__ = ["Boundary", "Boundaries", "boundaries_from_yaml"]


@dataclass(frozen=True)
class Boundary:
    """One restricted zone.

    Attributes
    ----------
    kind : str
        ``"sphere"``, ``"cylinder"`` (vertical axis) or ``"plane"``.
    center : (3,) array
        Sphere centre; cylinder axis point ``(x, y, 0)``; a point of the plane (world, m).
    radius : float
        Sphere / cylinder radius, m (unused for planes).
    z : (2,) array
        Cylinder height range, m.
    normal : (3,) array
        Plane normal pointing into the allowed side.
    """

    kind: str
    center: NDArray[np.float64]
    radius: float = 0.0
    z: NDArray[np.float64] = field(default_factory=lambda: np.array([-np.inf, np.inf]))
    normal: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def signed_distance(self, points: npt.ArrayLike) -> NDArray[np.float64]:
        """Signed distance ``(...)`` of points ``(..., 3)`` to the zone (positive outside), m."""
        p = np.asarray(points, dtype=np.float64)
        if self.kind == "sphere":
            return np.linalg.norm(p - self.center, axis=-1) - self.radius
        if self.kind == "plane":
            return (p - self.center) @ self.normal
        # cylinder: distance to a finite solid cylinder (exact outside, max-norm inside)
        radial = np.linalg.norm(p[..., :2] - self.center[:2], axis=-1) - self.radius
        axial = np.maximum(self.z[0] - p[..., 2], p[..., 2] - self.z[1])
        out = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
        inside = np.minimum(np.maximum(radial, axial), 0.0)
        return out + inside

    def gradient(self, points: npt.ArrayLike) -> NDArray[np.float64]:
        """Outward unit normals ``(..., 3)`` of the zone at points ``(..., 3)``."""
        p = np.asarray(points, dtype=np.float64)
        if self.kind == "sphere":
            d = p - self.center
        elif self.kind == "plane":
            d = np.broadcast_to(self.normal, p.shape).copy()
        else:
            radial = np.linalg.norm(p[..., :2] - self.center[:2], axis=-1) - self.radius
            top = p[..., 2] - self.z[1]
            bottom = self.z[0] - p[..., 2]
            d = np.zeros(p.shape)
            d[..., :2] = p[..., :2] - self.center[:2]
            use_top = (top > radial) & (top >= bottom)
            use_bottom = (bottom > radial) & (bottom > top)
            d[use_top] = [0.0, 0.0, 1.0]
            d[use_bottom] = [0.0, 0.0, -1.0]
        n = np.linalg.norm(d, axis=-1, keepdims=True)
        fallback = np.zeros_like(d)
        fallback[..., 0] = 1.0
        return np.where(n > 1e-12, d / np.maximum(n, 1e-12), fallback)

    def project_out(self, points: npt.ArrayLike) -> NDArray[np.float64]:
        """Points ``(..., 3)`` moved onto the zone's surface where they lie inside it."""
        p = np.asarray(points, dtype=np.float64)
        sd = self.signed_distance(p)
        inside = sd < 0
        if not np.any(inside):
            return p.copy()
        return p - np.where(inside, sd, 0.0)[..., None] * self.gradient(p)


class Boundaries:
    """A set of restricted zones (the user's virtual environment, §3.4.2).

    Parameters
    ----------
    zones : list of Boundary
    stiffness : float
        ``K_V`` of the virtual boundary force ``f_V = K_V (x_d,VE − x)``, N/m.
    """

    def __init__(self, zones: list[Boundary] | None = None, stiffness: float = 1000.0) -> None:
        self.zones = list(zones or [])
        self.stiffness = float(stiffness)

    def __len__(self) -> int:
        return len(self.zones)

    def signed_distance(self, points: npt.ArrayLike) -> NDArray[np.float64]:
        """Smallest signed distance over all zones ``(...)`` (``inf`` without zones)."""
        p = np.asarray(points, dtype=np.float64)
        if not self.zones:
            return np.full(p.shape[:-1], np.inf)
        return np.min([z.signed_distance(p) for z in self.zones], axis=0)

    def project_out(self, points: npt.ArrayLike, sweeps: int = 20) -> NDArray[np.float64]:
        """Push points ``(..., 3)`` out of all zones (a few alternating sweeps)."""
        p = np.asarray(points, dtype=np.float64).copy()
        if p.shape == (3,) and self._clear1(p):
            return p  # scalar fast path (the controller's one point per 1 kHz sample)
        if not self.zones or np.all(self.signed_distance(p) >= 0):
            return p  # fast path: nothing inside
        for _ in range(sweeps):
            for z in self.zones:
                p = z.project_out(p)
            if not self.zones or np.all(self.signed_distance(p) >= 0):
                break
            # surface points of one zone may lie inside another: step a little further out
            for z in self.zones:
                sd = z.signed_distance(p)
                p = p + np.where(sd < 0, 1e-3 - sd, 0.0)[..., None] * z.gradient(p)
        return p

    def _clear1(self, p: NDArray[np.float64], eps: float = 1e-9) -> bool:
        """True when the point ``(3,)`` is outside every zone by more than ``eps`` (plain
        float arithmetic; a point within ``eps`` of a surface goes the exact way)."""
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        for zone in self.zones:
            c = zone.center
            if zone.kind == "sphere":
                dx, dy, dz = x - c[0], y - c[1], z - c[2]
                if dx * dx + dy * dy + dz * dz <= (zone.radius + eps) ** 2:
                    return False
            elif zone.kind == "plane":
                n = zone.normal
                if (x - c[0]) * n[0] + (y - c[1]) * n[1] + (z - c[2]) * n[2] <= eps:
                    return False
            else:
                dx, dy = x - c[0], y - c[1]
                radial_out = dx * dx + dy * dy > (zone.radius + eps) ** 2
                axial_out = z < zone.z[0] - eps or z > zone.z[1] + eps
                if not (radial_out or axial_out):
                    return False
        return True

    def force(self, point: npt.ArrayLike, margin: float = 1e-3) -> NDArray[np.float64]:
        """Boundary force ``f_V`` ``(3,)`` at a point touching (within ``margin``) any zone.

        Each touched zone contributes ``K_V·max(margin − sd, 0)`` plus a unit push along its
        outward normal, so a point on the surface still reports the wall direction.
        """
        p = np.asarray(point, dtype=np.float64)
        f = np.zeros(3)
        for z in self.zones:
            sd = float(z.signed_distance(p))
            if sd < margin:
                f += (self.stiffness * max(margin - sd, 0.0) + 1.0) * z.gradient(p)
        return f

    def integrate_velocity(
        self, x: npt.ArrayLike, xdot: npt.ArrayLike, dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One step of eq. 3.8: integrate ``xdot`` but not towards a hit boundary.

        Parameters
        ----------
        x : (3,) array
            Desired position, m.
        xdot : (3,) array
            Decoded translational velocity ``k·u`` (eq. 3.6), m/s.
        dt : float
            Step, s.

        Returns
        -------
        x_new : (3,) array
            Integrated position, never inside a zone.
        xdot_eff : (3,) array
            Velocity actually integrated (``xdot − c(f_V, xdot)``).
        """
        x = np.asarray(x, dtype=np.float64)
        v = np.asarray(xdot, dtype=np.float64).copy()
        if self.zones:
            fV = self.force(x)
            for z in self.zones:  # remove the velocity into each touched wall
                if float(z.signed_distance(x)) < 1e-3:
                    n = z.gradient(x)
                    vn = float(v @ n)
                    if vn < 0:
                        v = v - vn * n
            del fV
        x_new = x + v * dt
        if self.zones and float(self.signed_distance(x_new)) < 0:
            x_new = self.project_out(x_new)
        return x_new, v


def boundaries_from_yaml(entries: Any, where: str = "boundaries") -> Boundaries:
    """Parse a world file's ``boundaries:`` list (see ``docs/sim.md``)."""
    if entries is None:
        return Boundaries()
    if not isinstance(entries, list):
        raise WorldError(f"{where}: expected a list of boundaries")
    zones = []
    for i, e in enumerate(entries):
        w = f"{where}[{i}]"
        if not isinstance(e, dict) or "type" not in e:
            raise WorldError(f"{w}: expected a mapping with 'type'")
        kind = e["type"]
        try:
            if kind == "sphere":
                zones.append(
                    Boundary(
                        "sphere", np.asarray(e["center"], float).reshape(3), float(e["radius"])
                    )
                )
            elif kind == "cylinder":
                c = np.asarray(e["center"], float).reshape(-1)
                center = np.r_[c[:2], 0.0]
                z = np.asarray(e.get("z", [-np.inf, np.inf]), float).reshape(2)
                zones.append(Boundary("cylinder", center, float(e["radius"]), z))
            elif kind == "plane":
                n = np.asarray(e["normal"], float).reshape(3)
                n = n / np.linalg.norm(n)
                zones.append(Boundary("plane", np.asarray(e["point"], float).reshape(3), normal=n))
            else:
                raise WorldError(f"{w}: unknown boundary type {kind!r} (sphere, cylinder, plane)")
        except (KeyError, ValueError, TypeError) as exc:
            raise WorldError(f"{w}: bad {kind} boundary ({exc})") from None
    return Boundaries(zones)
