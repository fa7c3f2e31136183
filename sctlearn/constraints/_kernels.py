"""Pure, broadcasting geometric kernels shared by the constraint models and the fitter.

Every kernel takes positions ``p`` of shape ``(..., 3)`` (and rotations ``R`` ``(..., 3, 3)``
where orientation matters) and model parameters whose leading dimensions broadcast against
them. The models call them with one parameter set (``(3,)`` vectors); the fitter calls them
with a whole CMA-ES population (``(P, 1, 3)`` parameters against ``(N, 3)`` positions), so a
cost of eq. 6.2 / 6.3 for ``P`` candidates is one call. No kernel loops over poses in Python;
degenerate inputs (a point on an axis, at an apex) take a deterministic fallback branch chosen
by mutually exclusive masks and never produce NaN.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3

Array = NDArray[np.float64]

#: Radii / norms below this (metres or unit-free) are treated as zero.
EPS = 1e-9


def dot(a: Array, b: Array) -> Array:
    """Row-wise dot product over the last axis (broadcast)."""
    return np.sum(a * b, axis=-1)


def cross(a: Array, b: Array) -> Array:
    """Cross product over the last axis (broadcast), component by component: the same
    products and differences as :func:`numpy.cross` without its axis shuffling, which
    dominates for the small ``(P, 1, 3)`` arrays of a CMA-ES population."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def normalize(v: Array) -> Array:
    """Unit vectors along ``v`` ``(..., 3)``; zero vectors map to ``(1, 0, 0)`` (no NaN)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = n > EPS
    return np.where(ok, v / np.where(ok, n, 1.0), np.array([1.0, 0.0, 0.0]))


def perp_basis(d: Array) -> tuple[Array, Array]:
    """Two unit vectors ``e1, e2`` with ``(e1, e2, d)`` right-handed orthonormal.

    Deterministic: ``e1`` is ``d × x̂`` normalised unless ``d`` is within ~25° of ``x̂``, in which
    case ``d × ŷ`` is used (the two masks are mutually exclusive).
    """
    d = np.asarray(d, dtype=np.float64)
    use_y = np.abs(d[..., :1]) > 0.9
    helper = np.where(use_y, np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    e1 = normalize(cross(d, helper))
    e2 = cross(d, e1)
    return e1, e2


def axial_decompose(p: Array, origin: Array, d: Array) -> tuple[Array, Array, Array]:
    """Cylindrical coordinates of points about an axis.

    Returns
    -------
    h : (...,)
        Signed coordinate along the unit axis ``d`` from ``origin``.
    r : (...,)
        Distance from the axis (≥ 0).
    u : (..., 3)
        Unit radial direction; for points on the axis (``r`` < EPS) the axis' ``e1`` of
        :func:`perp_basis`.
    """
    v = p - origin
    h = dot(v, d)
    rho = v - h[..., None] * d
    r = np.linalg.norm(rho, axis=-1)
    on_axis = r <= EPS
    u = rho / np.where(on_axis, 1.0, r)[..., None]
    if np.any(on_axis):
        e1, _ = perp_basis(np.broadcast_to(d, rho.shape))
        u = np.where(on_axis[..., None], e1, u)
    return h, r, u


# ----------------------------------------------------------------------------- positions
def project_line(p: Array, point: Array, d: Array, lo: Array, hi: Array) -> Array:
    """Closest points on the line ``point + t·d`` with ``t`` clipped to ``[lo, hi]``."""
    t = np.clip(dot(p - point, d), lo, hi)
    return point + t[..., None] * d


def project_plane(p: Array, point: Array, n: Array) -> Array:
    """Orthogonal projection onto the plane through ``point`` with unit normal ``n``."""
    return p - dot(p - point, n)[..., None] * n


def project_circle(p: Array, center: Array, n: Array, radius: Array) -> tuple[Array, Array]:
    """Closest points on the circle (``center``, unit ``normal``, ``radius``) and their radial
    unit vectors ``u`` (fallback ``e1`` for points on the axis)."""
    _, _, u = axial_decompose(p, center, n)
    return center + np.asarray(radius)[..., None] * u, u


def radial_frame(u: Array, n: Array) -> Array:
    """Rotation ``(..., 3, 3)`` with columns (radial ``u``, tangential ``n × u``, axis ``n``)."""
    n_b = np.broadcast_to(n, u.shape)
    return np.stack([u, cross(n_b, u), n_b], axis=-1)


# --------------------------------------------------------------------------- rotations
def project_twist(R: Array, R0: Array, n: Array) -> Array:
    """Closest rotation to ``R`` of the form ``Rot(n, ψ) · R0`` (swing–twist split).

    With ``R_rel = R R0ᵀ``, ``tan(ψ/2) = vee(R_rel − R_relᵀ)·n / (1 + tr R_rel)``, which
    maximises the quaternion inner product, i.e. minimises the geodesic angle. At a relative
    rotation of exactly π about an axis ⟂ n both terms vanish and ψ = 0 (no NaN).
    """
    R_rel = R @ np.swapaxes(R0, -1, -2)
    vee = np.stack(
        [
            R_rel[..., 2, 1] - R_rel[..., 1, 2],
            R_rel[..., 0, 2] - R_rel[..., 2, 0],
            R_rel[..., 1, 0] - R_rel[..., 0, 1],
        ],
        axis=-1,
    )
    s = dot(vee, n)
    c = 1.0 + np.trace(R_rel, axis1=-2, axis2=-1)
    psi = 2.0 * np.arctan2(s, c)
    axis = np.broadcast_to(n, psi.shape + (3,))
    return rodrigues(axis, psi) @ R0


def rodrigues(axis: Array, angle: Array) -> Array:
    """Rotations ``(..., 3, 3)`` about unit ``axis`` ``(..., 3)`` by ``angle`` ``(...)`` rad."""
    K = se3.skew(axis)
    s = np.sin(angle)[..., None, None]
    c = np.cos(angle)[..., None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def rotation_distance(R_a: Array, R_b: Array) -> Array:
    """Geodesic angle (rad, in [0, π]) between rotations, broadcast."""
    return se3.rotation_angle(R_a @ np.swapaxes(R_b, -1, -2))


# ---------------------------------------------------------------- solids of revolution
def project_revolution(
    h: Array,
    r: Array,
    length: Array,
    profile_h: Array,
    mode: str,
) -> tuple[Array, Array]:
    """Radial ("sliding", §4.3.2) projection in the ``(h, r)`` half-plane of a solid of revolution.

    The solid is ``0 ≤ h ≤ length, r ≤ profile(h)``. A point is moved at constant height
    (after clipping ``h`` to ``[0, length]``) towards or away from the axis, so a command along
    the axis slides along a cone towards its tip instead of sticking to the surface.

    Parameters
    ----------
    h, r : (...,)
        Cylindrical coordinates of the points.
    length : (...,)
        Axial extent of the solid.
    profile_h : (...,)
        ``profile(clip(h, 0, length))`` precomputed by the caller.
    mode : {"surface", "inside", "outside"}
        ``surface``: onto the lateral surface; ``inside``: points outside are pulled in;
        ``outside``: points inside are pushed out through the nearest of the lateral surface
        and the two end caps.

    Returns
    -------
    h', r' : (...,)
    """
    hc = np.clip(h, 0.0, length)
    if mode == "surface":
        return hc, np.broadcast_to(profile_h, np.broadcast_shapes(np.shape(hc), np.shape(r)))
    if mode == "inside":
        return hc, np.minimum(r, profile_h)
    # outside
    h_b, r_b = np.broadcast_arrays(h, r)
    inside = (h_b >= 0.0) & (h_b <= length) & (r_b < profile_h)
    d_lat = profile_h - r_b
    d_lo = h_b
    d_hi = length - h_b
    lat = inside & (d_lat <= d_lo) & (d_lat <= d_hi)
    lo = inside & ~lat & (d_lo <= d_hi)
    hi = inside & ~lat & ~lo
    h_out = np.where(lo, 0.0, np.where(hi, length, h_b))
    r_out = np.where(lat, profile_h, r_b)
    return h_out, r_out


def project_revolution_points(
    p: Array,
    origin: Array,
    d: Array,
    length: Array,
    profile: Callable[[Array], Array],
    mode: str,
) -> Array:
    """:func:`project_revolution` applied to points ``p`` ``(..., 3)``; returns ``(..., 3)``.

    The solid's axis starts at ``origin`` along unit ``d``; ``profile(h)`` gives its radius at
    the (unclipped) axial coordinates ``h`` of the points, i.e. ``profile(clip(h, 0, length))``.
    Points on the axis move along the :func:`axial_decompose` fallback direction.
    """
    h, r, u = axial_decompose(p, origin, d)
    h2, r2 = project_revolution(h, r, length, profile(h), mode)
    return origin + h2[..., None] * d + r2[..., None] * u
