"""Per-model search spaces for CMA-ES: closed-form / random-minimal-set starts, decoding of a
population into kernel parameters, and the fitted model's constructor arguments.

Coordinates are normalised by the data: positions as ``(x − c₀)/s`` with ``c₀`` the centroid
and ``s`` the RMS spread of the segment's positions, lengths and radii in units of ``s``,
directions as free 3-vectors (normalised when decoded), orientations as rotation vectors
relative to a data-derived reference. Restart 0 starts from the closed-form estimate
(SVD plane/line, algebraic circle fit, screw axis from orientations; §6.3.3 / [SZG18]);
restarts k > 0 start from random minimal point sets (three points for a plane or a cone).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.constraints import _kernels as K
from sctlearn.errors import DataError, FitError

Array = NDArray[np.float64]

__all__ = ["FitData", "SPECS", "get_spec", "ModelSpec"]


@dataclass(frozen=True)
class FitData:
    """The poses of one segment prepared for fitting.

    Attributes
    ----------
    p : (N, 3)
        Positions, metres.
    R : (N, 3, 3)
        Rotations (identity placeholders when ``has_orientation`` is False).
    has_orientation : bool
    c0 : (3,)
        Centroid of the positions.
    s : float
        RMS distance of the positions from ``c0`` (≥ 1 mm), the unit of the search space.
    sv : (3,)
        Singular values of the centred positions / sqrt(N) (spread along principal axes).
    axes : (3, 3)
        Principal axes (rows), by decreasing spread.
    idx : (M,)
        Indices of the poses the optimiser evaluates (all, or an even subsample).
    noise_pos : float
        Position noise estimate, metres per axis (:func:`noise_estimate`).
    noise_rot : float
        Orientation noise estimate, rad per axis (0 without orientation).
    """

    p: Array
    R: Array
    has_orientation: bool
    c0: Array
    s: float
    sv: Array
    axes: Array
    idx: NDArray[np.intp] = field(repr=False)
    noise_pos: float = 0.0
    noise_rot: float = 0.0

    @classmethod
    def from_poses(
        cls, poses: npt.ArrayLike, has_orientation: bool = True, max_poses: int | None = None
    ) -> FitData:
        H = np.asarray(poses, dtype=np.float64)
        if H.ndim != 3 or H.shape[1:] != (4, 4):
            raise DataError(f"poses: expected shape (N, 4, 4), got {H.shape}")
        if not np.all(np.isfinite(H)):
            bad = int(np.sum(~np.all(np.isfinite(H.reshape(len(H), -1)), axis=1)))
            raise DataError(f"poses: {bad} of {len(H)} poses contain NaN or inf")
        p = H[:, :3, 3].copy()
        R = H[:, :3, :3].copy()
        c0 = p.mean(axis=0) if len(p) else np.zeros(3)
        centred = p - c0
        if len(p) >= 2:
            _, sv, axes = np.linalg.svd(centred, full_matrices=False)
            sv = np.pad(sv, (0, 3 - len(sv))) / np.sqrt(len(p))
            if axes.shape[0] < 3:
                axes = np.vstack([axes, np.eye(3)])[:3]
        else:
            sv, axes = np.zeros(3), np.eye(3)
        s = float(max(np.sqrt(np.mean(np.sum(centred**2, axis=1))), 1e-3)) if len(p) else 1e-3
        n = len(p)
        idx = (
            np.arange(n)
            if max_poses is None or n <= max_poses
            else np.unique(np.linspace(0, n - 1, max_poses).round().astype(np.intp))
        )
        sp, sr = noise_estimate(p, R if has_orientation else None)
        return cls(p, R, bool(has_orientation), c0, s, sv, axes, idx, sp, sr)

    def subset(self, n_max: int | None) -> FitData:
        """The same segment with the optimiser's poses an even subsample of at most ``n_max``
        (all poses if None)."""
        n = self.n
        if n_max is None or n <= n_max:
            idx = np.arange(n)
        else:
            idx = np.unique(np.linspace(0, n - 1, int(n_max)).round().astype(np.intp))
        return replace(self, idx=idx)

    @property
    def n(self) -> int:
        return len(self.p)

    @property
    def p_fit(self) -> Array:
        return self.p[self.idx]

    @property
    def R_fit(self) -> Array:
        return self.R[self.idx]

    def travel(self) -> Array:
        """Sum of consecutive position steps (the direction the segment is travelled)."""
        return np.sum(np.diff(self.p, axis=0), axis=0) if self.n > 1 else np.zeros(3)

    def mean_rotation(self) -> Array:
        """Chordal mean of the rotations (SVD projection of their sum)."""
        return se3.orthonormalize(self.R.sum(axis=0))


#: Floors of the noise estimates (0.1 mm, 0.05°): noise-free data is not infinitely certain.
NOISE_FLOOR = (1e-4, np.deg2rad(0.05))


def noise_estimate(p: Array, R: Array | None = None) -> tuple[float, float]:
    """Per-axis noise of positions (m) and orientations (rad) from second differences.

    For a smooth motion sampled densely plus white noise of σ per axis, the second difference
    ``x[i+1] − 2x[i] + x[i−1]`` is dominated by the noise and has standard deviation ``√6 σ``;
    σ is estimated robustly as ``1.4826·median|Δ²x| / √6`` over all axes (the jumps where
    demonstrations are concatenated are outliers the median ignores). Orientations use the
    rotation vectors of consecutive relative rotations the same way. Floors:
    :data:`NOISE_FLOOR`.

    Parameters
    ----------
    p : (N, 3)
    R : (N, 3, 3), optional

    Returns
    -------
    sigma_pos, sigma_rot : float
        ``sigma_rot`` is 0 when ``R`` is None.
    """
    k = 1.4826 / np.sqrt(6.0)
    sp = k * float(np.median(np.abs(p[2:] - 2 * p[1:-1] + p[:-2]))) if len(p) >= 3 else 0.0
    sr = 0.0
    if R is not None and len(R) >= 3:
        w = se3.so3_log(np.swapaxes(R[:-1], -1, -2) @ R[1:])  # body-frame steps
        sr = k * float(np.median(np.abs(np.diff(w, axis=0))))
        sr = max(sr, NOISE_FLOOR[1])
    return max(sp, NOISE_FLOOR[0]), sr


# ------------------------------------------------------------------------- helpers
def _pos_enc(x: Array, d: FitData) -> Array:
    return (np.asarray(x) - d.c0) / d.s


def _pos_dec(X: Array, d: FitData) -> Array:
    return d.c0 + d.s * X


def _dir(X: Array) -> Array:
    return K.normalize(X)


def _sample(d: FitData, rng: np.random.Generator, k: int) -> Array:
    return d.p[rng.choice(d.n, size=k, replace=d.n < k)]


def plane_from_points(P: Array) -> tuple[Array, Array]:
    """Least-squares plane (centroid, unit normal) of points ``(N, 3)`` via SVD."""
    c = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - c, full_matrices=False)
    n = vt[-1] if vt.shape[0] == 3 else np.cross(vt[0], K.perp_basis(vt[0])[0])
    return c, n / np.linalg.norm(n)


def circle_in_plane(P: Array, c: Array, n: Array) -> tuple[Array, float]:
    """Algebraic (Kåsa) circle fit of points projected on the plane (c, n): centre, radius."""
    e1, e2 = K.perp_basis(n)
    v = P - c
    x, y = v @ e1, v @ e2
    A = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    b = x * x + y * y
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    a0, b0, c_ = sol
    r2 = c_ + a0 * a0 + b0 * b0
    r = float(np.sqrt(max(r2, 0.0)))
    return c + a0 * e1 + b0 * e2, r


def screw_axis(R: Array) -> tuple[Array, float] | None:
    """Common rotation axis of a set of rotations (principal direction of their rotation
    vectors relative to the mean) and the spread of angle along it (rad); None if no spread."""
    Rm = se3.orthonormalize(R.sum(axis=0))
    w = se3.so3_log(R @ Rm.T)
    if w.shape[0] < 2:
        return None
    _, sv, vt = np.linalg.svd(w - w.mean(axis=0), full_matrices=False)
    if sv[0] / np.sqrt(len(w)) < np.deg2rad(3.0):
        return None
    return vt[0], float(sv[0] / np.sqrt(len(w)))


def check_spread(d: FitData, model: str, planar: bool) -> None:
    """Raise :class:`FitError` for data a model cannot be fitted to."""
    if d.sv[0] < 1e-9:
        raise FitError(
            f"{model}: all {d.n} poses are at the same position; nothing to fit a model to"
        )
    if planar and d.sv[1] < 1e-9 * max(1.0, d.sv[0]):
        article = "an" if model[:1] in "AEIOU" else "a"
        raise FitError(
            f"{model}: the {d.n} positions are collinear; {article} {model} through them is "
            "not unique"
        )


# --------------------------------------------------------------------------- charts
def _chart(A: Array, n0: Array) -> Array:
    """Unit directions ``normalize(n0 + a·e1 + b·e2)`` (gnomonic chart of the hemisphere
    around the anchor ``n0``; ``e1, e2`` of :func:`perp_basis`), ``A`` ``(..., 2)``."""
    e1, e2 = K.perp_basis(n0)
    return K.normalize(n0 + A[..., :1] * e1 + A[..., 1:2] * e2)


def _fixed(n: int) -> Array:
    """Steps of ``n`` anchor coordinates (0: CMA-ES never moves them)."""
    return np.zeros(n)


# --------------------------------------------------------------------------- specs
class ModelSpec:
    """Search space of one model class (see module docstring).

    A candidate ``x`` is ``dim`` numbers: ``free`` optimised coordinates followed by anchor
    coordinates whose step is 0 (the start's direction or reference rotation, around which
    the free ones chart the model). The charts are minimal (no direction scale, no point
    sliding along a line or within a plane), so CMA-ES has no flat directions to wander in.
    """

    name: ClassVar[str]
    dim: ClassVar[int]
    free: ClassVar[int]
    planar: ClassVar[bool] = True  # needs non-collinear positions

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        """Start point ``x0`` ``(D,)`` and per-coordinate step ``stds`` of restart ``k``."""
        raise NotImplementedError

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        """Kernel arrays for a population ``X`` ``(P, D)`` (leading dims ``(P, 1)``)."""
        raise NotImplementedError

    def kwargs(self, x: Array, d: FitData) -> dict[str, Any]:
        """Constructor keyword arguments of the model at ``x`` ``(D,)``."""
        a = self.decode(x[None], d)
        return {k: (None if v is None else np.asarray(v)[0, 0]) for k, v in a.items()}

    def finalize(self, kw: dict[str, Any], d: FitData) -> dict[str, Any]:
        """Turn kernel arrays into public constructor arguments (override to rename)."""
        return kw

    def distances(self, arrays: dict[str, Any], p: Array, R: Array, alpha: float) -> Array | None:
        """Pose distances ``(P, N)`` (eq. 6.1) of poses ``p`` ``(N, 3)``, ``R`` ``(N, 3, 3)``
        to the decoded population ``arrays`` from matrix products, without forming the
        projections (every model but AxialRotation); None: use the model's kernel."""
        return None


def _axial_coordinates(p: Array, origin: Array, u: Array) -> tuple[Array, Array]:
    """Heights ``h`` and radii ``r`` ``(P, N)`` of points ``p`` ``(N, 3)`` about the axes
    ``origin + t·u`` (``(P, 3)`` each), from ``(P, 3) @ (3, N)`` products on positions
    centred first so nothing cancels (as :func:`sctlearn.constraints._kernels.axial_decompose`
    without the radial directions)."""
    c0 = p.mean(axis=0)
    q, a = p - c0, origin - c0
    h = u @ q.T - np.sum(a * u, axis=1)[:, None]
    vv = np.sum(q * q, axis=1)[None, :] - 2.0 * (a @ q.T) + np.sum(a * a, axis=1)[:, None]
    return h, np.sqrt(np.maximum(vv - h * h, 0.0))


def _rot_dec(W: Array, R0: Array) -> Array:
    return (se3.so3_exp(W) @ R0)[:, None]


def _point_vector_start(
    d: FitData,
    rng: np.random.Generator,
    k: int,
    axis: int,
    n_points: int,
    vector: Callable[[Array], Array],
) -> tuple[Array, Array]:
    """A point and unit vector ``(3,), (3,)`` starting a plane or a line.

    Restart 0: the centroid and principal axis ``axis`` of the data. Restart k > 0: the mean
    of ``n_points`` random positions ``P`` and ``vector(P)`` normalised; a degenerate
    (near-zero) vector is replaced by the principal axis plus noise.
    """
    if k == 0:
        c, v = d.c0, d.axes[axis]
    else:
        P = _sample(d, rng, n_points)
        v = vector(P)
        c = P.mean(axis=0)
        if np.linalg.norm(v) < 1e-9:
            v = d.axes[axis] + 0.3 * rng.standard_normal(3)
        v = v / np.linalg.norm(v)
    return c, v


class _ReferenceOrientation(ModelSpec):
    """Mixin of the position models with a fixed reference orientation (Planar, Prismatic).

    The base model's free coordinates are followed by ``n_rot`` rotation coordinates and,
    after the base model's anchors, the anchor rotation vector ``r0``: ``R_ref = exp(w)·
    exp(r0)``. Prismatic charts all three rotations (``w`` free); Planar only the two swings
    ``w ⟂ n0`` (a twist of ``R_ref`` about the normal gives the same model).
    ``finalize`` turns ``R_ref`` into the ``orientation`` quaternion.
    """

    n_rot: ClassVar[int] = 3

    def distances(self, arrays: dict[str, Any], p: Array, R: Array, alpha: float) -> Array | None:
        """Position part from the base model, plus ``α·angle`` to the closest allowed
        orientation: for Prismatic ``R_ref`` itself, ``cos(θ/2)² = (1 + t)/4``; for Planar
        the closest twist of ``R_ref`` about the normal, ``cos(θ/2)² = w² + (v·n)² =
        ((1 + t)² + b²) / (4(1 + t))`` — with ``t = tr(R R_refᵀ)`` and ``b = vee(M − Mᵀ)·n``
        of ``M = R R_refᵀ`` both sums of ``R`` against ``(P, 9)`` matrices, so ``(N, 9) @ (9,
        P)`` products (the geodesic angle of :func:`sctlearn.se3.relative_angle`)."""
        base = super().distances(arrays, p, R, alpha)  # type: ignore[safe-super]
        if base is None or not alpha:
            return base
        R0 = arrays["R_ref"][:, 0]
        Rf = R.reshape(len(R), 9)
        t = (Rf @ R0.reshape(-1, 9).T).T
        if "normal" in arrays:  # Planar: twist about the normal allowed
            n = arrays["normal"][:, 0]
            b = (Rf @ (se3.skew(n) @ R0).reshape(-1, 9).T).T
            w2 = np.maximum(1.0 + t, 1e-300)
            c2 = (w2 * w2 + b * b) / (4.0 * w2)
        else:  # Prismatic: fixed orientation
            c2 = (1.0 + t) / 4.0
        angle = 2.0 * np.arccos(np.sqrt(np.clip(c2, 0.0, 1.0)))
        return base + alpha * angle

    base_free: ClassVar[int]
    base_dim: ClassVar[int]

    def _orientation_start(
        self, x: Array, st: Array, d: FitData, rng: np.random.Generator, k: int
    ) -> tuple[Array, Array]:
        Rm = d.mean_rotation()
        R0 = Rm if k == 0 else se3.so3_exp(0.2 * rng.standard_normal(3)) @ Rm
        f, a = self.base_free, x[self.base_free :]
        x2 = np.concatenate([x[:f], np.zeros(self.n_rot), a, se3.so3_log(R0)])
        st2 = np.concatenate([st[:f], [0.05] * self.n_rot, st[f:], _fixed(3)])
        return x2, st2

    def _base(self, X: Array) -> Array:
        f, r = self.base_free, self.n_rot
        return np.concatenate([X[:, :f], X[:, f + r : f + r + self.base_dim - f]], axis=1)

    def _w(self, X: Array) -> Array:
        f, r = self.base_free, self.n_rot
        w = X[:, f : f + r]
        if r == 3:
            return w
        n0 = X[:, f + r : f + r + 3]  # the plane's normal anchor comes first
        e1, e2 = K.perp_basis(n0)
        return w[:, :1] * e1 + w[:, 1:2] * e2

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        out = super().decode(self._base(X), d)
        R0 = se3.so3_exp(X[:, -3:])
        out["R_ref"] = (se3.so3_exp(self._w(X)) @ R0)[:, None]
        return out

    def finalize(self, kw: dict[str, Any], d: FitData) -> dict[str, Any]:
        R = kw.pop("R_ref")
        kw = super().finalize(kw, d)
        kw["orientation"] = se3.quaternions_from_matrices(R)
        return kw


class PlaneSpec(ModelSpec):
    """``[a, b, offset | n0]``: normal ``chart(a, b; n0)``, point ``c₀ + s·offset·n``."""

    name = "Plane"
    dim = 6
    free = 3

    def _plane_start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        c, v = _point_vector_start(d, rng, k, 2, 3, lambda P: np.cross(P[1] - P[0], P[2] - P[0]))
        x = np.concatenate([[0.0, 0.0, float((c - d.c0) @ v) / d.s], v])
        return x, np.concatenate([[0.1, 0.1, 0.1], _fixed(3)])

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        return self._plane_start(d, rng, k)

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        n = _chart(X[:, None, 0:2], X[:, None, 3:6])
        return {"point": d.c0 + d.s * X[:, None, 2:3] * n, "normal": n}

    def distances(self, arrays: dict[str, Any], p: Array, R: Array, alpha: float) -> Array | None:
        """``|n·(p − point)|`` as one ``(P, 3) @ (3, N)`` product."""
        n, c = arrays["normal"][:, 0], arrays["point"][:, 0]
        return np.abs(n @ p.T - np.sum(n * c, axis=1)[:, None])


class PlanarSpec(_ReferenceOrientation, PlaneSpec):
    """``[a, b, offset, w1, w2 | n0, r0]``."""

    name = "Planar"
    dim = 11
    free = 5
    n_rot = 2
    base_free = 3
    base_dim = 6

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        x, st = self._plane_start(d, rng, k)
        if k == 0 and (ax := screw_axis(d.R)) is not None:
            x[3:6] = ax[0]
            x[2] = 0.0
        return self._orientation_start(x, st, d, rng, k)


class LineSpec(ModelSpec):
    """``[a, b, u, v | d0]``: direction ``chart(a, b; d0)``, point ``c₀ + s(u·f1 + v·f2)``
    with ``f1, f2 ⟂ d0`` (where the line crosses the plane through ``c₀`` normal to ``d0``)."""

    name = "Line"
    dim = 7
    free = 4
    planar = False

    def _line_start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        c, v = _point_vector_start(d, rng, k, 0, 2, lambda P: P[1] - P[0])
        q = c + float((d.c0 - c) @ v) * v - d.c0
        f1, f2 = K.perp_basis(v)
        x = np.concatenate([[0.0, 0.0, float(q @ f1) / d.s, float(q @ f2) / d.s], v])
        return x, np.concatenate([[0.1] * 4, _fixed(3)])

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        return self._line_start(d, rng, k)

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        d0 = X[:, None, 4:7]
        f1, f2 = K.perp_basis(d0)
        return {
            "point": d.c0 + d.s * (X[:, None, 2:3] * f1 + X[:, None, 3:4] * f2),
            "direction": _chart(X[:, None, 0:2], d0),
            "lo": -np.inf,
            "hi": np.inf,
        }

    def distances(self, arrays: dict[str, Any], p: Array, R: Array, alpha: float) -> Array | None:
        """``‖v − (v·u)u‖`` with ``v = p − point`` from ``(P, 3) @ (3, N)`` products (the
        fitting line is unbounded); positions centred first so nothing cancels."""
        u, c = arrays["direction"][:, 0], arrays["point"][:, 0]
        c0 = p.mean(axis=0)
        q, a = p - c0, c - c0
        vv = np.sum(q * q, axis=1)[None, :] - 2.0 * (a @ q.T) + np.sum(a * a, axis=1)[:, None]
        vu = u @ q.T - np.sum(a * u, axis=1)[:, None]
        return np.sqrt(np.maximum(vv - vu * vu, 0.0))

    def kwargs(self, x: Array, d: FitData) -> dict[str, Any]:
        a = self.decode(x[None], d)
        return {k: (v if np.ndim(v) == 0 else np.asarray(v)[0, 0]) for k, v in a.items()}

    def finalize(self, kw: dict[str, Any], d: FitData) -> dict[str, Any]:
        # travel direction, origin at the start of the demonstrated range
        u = kw["direction"]
        if float(u @ d.travel()) < 0:
            u = -u
        t = (d.p - kw["point"]) @ u
        kw["point"] = kw["point"] + t.min() * u
        kw["direction"] = u
        kw["range"] = [0.0, float(t.max() - t.min())]
        kw.pop("lo")
        kw.pop("hi")
        return kw


class PrismaticSpec(_ReferenceOrientation, LineSpec):
    """``[a, b, u, v, w (3) | d0, r0]``."""

    name = "Prismatic"
    dim = 13
    free = 7
    base_free = 4
    base_dim = 7

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        x, st = self._line_start(d, rng, k)
        return self._orientation_start(x, st, d, rng, k)


class ArcCircleSpec(ModelSpec):
    """``[centre (3), a, b, radius | n0]``."""

    name = "ArcCircle"
    dim = 9
    free = 6

    def _circle_start(
        self, d: FitData, rng: np.random.Generator, k: int, normal: Array | None = None
    ) -> tuple[Array, Array, float]:
        if k == 0:
            n = d.axes[2] if normal is None else normal
            c, r = circle_in_plane(d.p, d.c0, n)
        else:
            P = _sample(d, rng, 3)
            n = np.cross(P[1] - P[0], P[2] - P[0])
            if np.linalg.norm(n) < 1e-12:
                n = d.axes[2]
            n = n / np.linalg.norm(n)
            c, r = circle_in_plane(P, P.mean(axis=0), n)
        r = min(max(r, 1e-3), 100 * d.s)
        if not np.all(np.isfinite(c)) or np.linalg.norm(c - d.c0) > 100 * d.s:
            c, r = d.c0, d.s
        return c, n, r

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        c, n, r = self._circle_start(d, rng, k)
        x = np.concatenate([_pos_enc(c, d), [0.0, 0.0, r / d.s], n])
        return x, np.concatenate([[0.1] * 5, [0.1 * max(1.0, r / d.s)], _fixed(3)])

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        return {
            "center": _pos_dec(X[:, None, 0:3], d),
            "normal": _chart(X[:, None, 3:5], X[:, None, 6:9]),
            "radius": d.s * np.maximum(np.abs(X[:, None, 5]), 1e-6),
        }

    def finalize(self, kw: dict[str, Any], d: FitData) -> dict[str, Any]:
        kw["radius"] = float(kw["radius"])
        return kw

    def distances(self, arrays: dict[str, Any], p: Array, R: Array, alpha: float) -> Array | None:
        """``√(h² + (r − radius)²)``: the closest circle point lies in the point's axial
        half-plane (orientation is free: no α term)."""
        h, r = _axial_coordinates(p, arrays["center"][:, 0], arrays["normal"][:, 0])
        return np.sqrt(h * h + (r - arrays["radius"][:, 0][:, None]) ** 2)


class AxialRotationSpec(ArcCircleSpec):
    """``[centre (3), a, b, radius, w (3) | n0]``; the orientation in the radial frame is the
    rotation vector ``w`` (absolute, so decoding needs no state from the start)."""

    name = "AxialRotation"
    dim = 12
    free = 9

    def distances(self, arrays: dict[str, Any], p: Array, R: Array, alpha: float) -> Array | None:
        return None  # the orientation is tied to the angle: the model's kernel

    def _local(self, d: FitData, c: Array, a: Array) -> Array:
        _, _, u = K.axial_decompose(d.p, c, a)
        F = K.radial_frame(u, a)
        return se3.orthonormalize(np.sum(np.swapaxes(F, -1, -2) @ d.R, axis=0))

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        normal = None
        if k == 0 and (ax := screw_axis(d.R)) is not None:
            normal = ax[0]
        c, a, r = self._circle_start(d, rng, k, normal)
        w0 = se3.so3_log(self._local(d, c, a))
        x = np.concatenate([_pos_enc(c, d), [0.0, 0.0, r / d.s], w0, a])
        stds = np.concatenate([[0.1] * 5, [0.1 * max(1.0, r / d.s)], [0.05] * 3, _fixed(3)])
        return x, stds

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        return {
            "axis_point": _pos_dec(X[:, None, 0:3], d),
            "axis_direction": _chart(X[:, None, 3:5], X[:, None, 9:12]),
            "radius": d.s * np.abs(X[:, None, 5]),
            "R_local": se3.so3_exp(X[:, 6:9])[:, None],
        }

    def finalize(self, kw: dict[str, Any], d: FitData) -> dict[str, Any]:
        kw["radius"] = float(kw["radius"])
        kw["orientation"] = se3.quaternions_from_matrices(kw.pop("R_local"))
        return kw


class _RevolutionSpec(ModelSpec):
    """Shared starts of the solids of revolution: ``[origin (3), a, b, …scalars | d0]``
    (axis ``chart(a, b; d0)``)."""

    planar = False
    #: Scalar parameters of the solid, as named by its model's ``_volume``; ``volume`` passes
    #: them to it and ``finalize`` makes them plain floats.
    scalars: ClassVar[tuple[str, ...]] = ()

    def volume(self, a: dict[str, Any]) -> Array:
        """Model volume ``(P,)`` of a decoded population ``a`` (the β term of eq. 6.3)."""
        from sctlearn.constraints import get_model_class

        cls = get_model_class(self.name)
        return cls._volume(**{k: a[k] for k in self.scalars})[:, 0]  # type: ignore[attr-defined]

    def finalize(self, kw: dict[str, Any], d: FitData) -> dict[str, Any]:
        for key in self.scalars:
            kw[key] = float(kw[key])
        return kw

    def distances(
        self, arrays: dict[str, Any], p: Array, R: Array, alpha: float, mode: str = "inside"
    ) -> Array | None:
        """Radial-projection distances ``(P, N)`` in the ``(h, r)`` half-plane.

        The projection moves a point within its axial half-plane (§4.3.2), so its distance is
        ``√((h − h')² + (r − r')²)`` with ``(h', r')`` from
        :func:`sctlearn.constraints._kernels.project_revolution`; the heights ``h = u·(p − o)``
        and ``|p − o|²`` (hence ``r``) come from ``(P, 3) @ (3, N)`` products on centred
        positions, so no ``(P, N, 3)`` array is formed. Orientation is free in a volume (no
        α term)."""
        from sctlearn.constraints import get_model_class

        cls = get_model_class(self.name)
        origin = cls.origin  # type: ignore[attr-defined]
        shape = {k: v for k, v in arrays.items() if k not in ("direction", origin)}
        h, r = _axial_coordinates(p, arrays[origin][:, 0], arrays["direction"][:, 0])
        length = shape.pop("length")
        prof = cls._profile(h, length, **shape)  # type: ignore[attr-defined]
        h2, r2 = K.project_revolution(h, r, length, prof, mode)
        return np.sqrt((h - h2) ** 2 + (r - r2) ** 2)

    def _axis_start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        if k == 0:
            u = d.axes[0]
            t = (d.p - d.c0) @ u
            lo, hi = np.quantile(t, [0.2, 0.8])
            _, r, _ = K.axial_decompose(d.p, d.c0, u)
            r_lo = np.mean(r[t <= lo]) if np.any(t <= lo) else 0.0
            r_hi = np.mean(r[t >= hi]) if np.any(t >= hi) else 0.0
            if r_hi < r_lo:  # the narrow end is at high t: point the axis the other way
                u = -u
            t = (d.p - d.c0) @ u
            origin = d.c0 + t.min() * u
            return origin, u
        P = _sample(d, rng, 3)
        u = 0.5 * (P[1] + P[2]) - P[0]
        if np.linalg.norm(u) < 1e-9:
            u = d.axes[0]
        return P[0], u / np.linalg.norm(u)

    @staticmethod
    def _extent(d: FitData, origin: Array, u: Array) -> tuple[Array, Array]:
        h, r, _ = K.axial_decompose(d.p, origin, u)
        return h, r

    def _pack(self, origin: Array, u: Array, scalars: Array, steps: Array, d: FitData):
        x = np.concatenate([_pos_enc(origin, d), [0.0, 0.0], scalars, u])
        st = np.concatenate([[0.1] * 5, steps, _fixed(3)])
        return x, st

    def _axis(self, X: Array, d: FitData) -> tuple[Array, Array]:
        return _pos_dec(X[:, None, 0:3], d), _chart(X[:, None, 3:5], X[:, None, -3:])


class ConeSpec(_RevolutionSpec):
    """``[apex (3), a, b, aperture, length | d0]``."""

    name = "Cone"
    dim = 10
    free = 7
    scalars = ("aperture_angle", "length")

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        apex, u = self._axis_start(d, rng, k)
        h, r = self._extent(d, apex, u)
        ok = h > 1e-6
        theta = float(np.quantile(np.arctan2(r[ok], h[ok]), 0.9)) if np.any(ok) else 0.3
        theta = float(np.clip(theta, 0.02, 1.4))
        L = max(float(h.max()), 1e-3)
        return self._pack(apex, u, np.array([theta, L / d.s]), np.array([0.05, 0.1 * L / d.s]), d)

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        apex, u = self._axis(X, d)
        return {
            "apex": apex,
            "direction": u,
            "aperture_angle": np.clip(np.abs(X[:, None, 5]), 1e-3, 1.5),
            "length": d.s * np.maximum(np.abs(X[:, None, 6]), 1e-3),
        }


class CylinderSpec(_RevolutionSpec):
    """``[base centre (3), a, b, radius, length | d0]``."""

    name = "Cylinder"
    dim = 10
    free = 7
    scalars = ("radius", "length")

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        if k == 0:
            origin, u = d.c0, d.axes[0]
        else:
            P = _sample(d, rng, 3)
            u = P[1] - P[0]
            u = d.axes[0] if np.linalg.norm(u) < 1e-9 else u / np.linalg.norm(u)
            origin = P[0]
        h, r = self._extent(d, origin, u)
        origin = origin + h.min() * u
        L = max(float(h.max() - h.min()), 1e-3)
        rad = max(float(np.quantile(r, 0.9)), 1e-3)
        return self._pack(
            origin, u, np.array([rad / d.s, L / d.s]), np.array([0.1 * rad / d.s, 0.1 * L / d.s]), d
        )

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        point, u = self._axis(X, d)
        return {
            "point": point,
            "direction": u,
            "radius": d.s * np.maximum(np.abs(X[:, None, 5]), 1e-4),
            "length": d.s * np.maximum(np.abs(X[:, None, 6]), 1e-3),
        }


class CurvedFunnelSpec(ConeSpec):
    """``[apex (3), a, b, length, mouth, neck logit, log exponent | d0]``."""

    name = "CurvedFunnel"
    dim = 12
    free = 9
    scalars = ("length", "mouth_radius", "neck_radius", "exponent")

    def start(self, d: FitData, rng: np.random.Generator, k: int) -> tuple[Array, Array]:
        x, s = super().start(d, rng, k)
        theta, L = x[5], x[6]
        mouth = L * np.tan(theta)
        expo = 0.0 if k == 0 else float(rng.uniform(-0.7, 0.7))
        x = np.concatenate([x[:5], [L, mouth, -4.0, expo], x[-3:]])
        st = np.concatenate([s[:5], [s[6], 0.1 * max(mouth, 1e-3), 1.0, 0.2], _fixed(3)])
        return x, st

    def decode(self, X: Array, d: FitData) -> dict[str, Any]:
        apex, u = self._axis(X, d)
        mouth = d.s * np.maximum(np.abs(X[:, None, 6]), 1e-4)
        return {
            "apex": apex,
            "direction": u,
            "length": d.s * np.maximum(np.abs(X[:, None, 5]), 1e-3),
            "mouth_radius": mouth,
            "neck_radius": mouth / (1.0 + np.exp(-np.clip(X[:, None, 7], -30, 30))),
            "exponent": np.exp(np.clip(X[:, None, 8], -2.0, 2.0)),
        }

    def finalize(self, kw: dict[str, Any], d: FitData) -> dict[str, Any]:
        kw = super().finalize(kw, d)
        kw["neck_radius"] = min(kw["neck_radius"], kw["mouth_radius"])
        return kw


SPECS: dict[str, type[ModelSpec]] = {
    s.name: s
    for s in (
        PlaneSpec,
        PlanarSpec,
        LineSpec,
        PrismaticSpec,
        ArcCircleSpec,
        AxialRotationSpec,
        ConeSpec,
        CurvedFunnelSpec,
        CylinderSpec,
    )
}


def get_spec(name: str) -> ModelSpec:
    """A fresh search-space object for model ``name`` (a fittable model)."""
    from sctlearn.constraints import get_model_class

    cls = get_model_class(name)
    if cls.name not in SPECS:
        raise FitError(f"{cls.name} cannot be fitted (fittable: {', '.join(SPECS)})")
    return SPECS[cls.name]()
