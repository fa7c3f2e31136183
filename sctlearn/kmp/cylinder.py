"""Generalized cylinder active constraint and KMP input mapping (thesis §7.3.1, §7.3.6).

The KMP mean sampled at ``G`` phases is the directrix Γ. At each sample ``i`` the directrix
direction is ``t_i ∝ μ(s_i + 5 %) − μ(s_i)`` (Algorithm 4; backwards at the end), and the
covariance ellipsoid ``{x : xᵀ Σ_i⁻¹ x ≤ c²}`` at the std threshold ``c`` (a skill parameter)
cut by the plane through ``μ_i`` normal to ``t_i`` gives the ellipse ρ_i: with ``B_i`` an
orthonormal basis of that plane (3 × 2), ``ρ_i = {μ_i + B_i y : yᵀ (B_iᵀ Σ_i⁻¹ B_i) y ≤ c²}``.

Projection (active constraint): the directrix sample ``μ_i`` closest to the end-effector is
found (k-d tree), the position is split into an axial part along ``t_i`` (kept: motion along Γ
is free) and an in-plane part ``y``, which is projected onto the closest point of the ellipse
when outside it (elliptic cylinder). At the first and last samples, a position beyond the end
is also kept inside a sphere around ``μ_i`` whose radius is the largest semi-axis (caps).

Input mapping (eq. 7.9): a command component ``u⊥`` that moves away from ``μ_i`` is scaled by
``λ_IM = (1 − λ_min) D(E, E_ρ) / D(μ_i, E_ρ) + λ_min`` where ``E_ρ`` is the point of ρ_i on the
ray from ``μ_i`` through the end-effector; ``D(E, E_ρ)/D(μ_i, E_ρ) = 1 − m`` with ``m`` the
normalised elliptic radius, and ``λ_IM = λ_min`` on and beyond the surface.

Everything is vectorised over batches of positions ``(B, 3)`` or poses ``(B, 4, 4)``.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from sctlearn.errors import DataError, ModelError

if TYPE_CHECKING:
    import trimesh

    from sctlearn.kmp.kmp import KMP

__all__ = [
    "GeneralizedCylinder",
    "DEFAULT_STD_THRESHOLD",
    "DEFAULT_LAMBDA_MIN",
    "closest_point_on_ellipse",
    "gmr_equivalent_threshold",
]

#: Default std threshold c of the ellipses, in standard deviations of the KMP covariance
#: (eq. 7.2). At the thesis settings (N = 100, λ2 = 0.25, α = 0.75) eq. 7.2 is about 0.2 times
#: the GMR std, so the thesis value 5 holds only 16–81 % of the samples of the worst real
#: demonstration; 25 is the smallest multiple of 5 above 95 % on every set, and matches 5 stds
#: of the GMR covariances (:func:`gmr_equivalent_threshold`, docs/kmp.md).
DEFAULT_STD_THRESHOLD = 25.0


def gmr_equivalent_threshold(kmp: KMP, c_gmr: float) -> float:
    """The std threshold on the KMP covariance (eq. 7.2) whose ellipses match ``c_gmr``
    standard deviations of the GMR reference covariances Σ_n the KMP was fitted on.

    ``c_gmr / ρ`` with ρ the median over the N reference inputs of the ratio of the largest
    semi-axes, ``sqrt(λ_max(Cov[ξ(s_n)])) / sqrt(λ_max(Σ_n))``. The thesis' c = 5 (§7.4.1)
    matches 20–27 (our default: 25) if its ellipsoids were those of Σ_n: ρ is 0.19–0.26 at the
    thesis settings (N = 100, λ2 = 0.25, α = 0.75) on the bundled and real data sets
    (docs/kmp.md).
    """
    cov = kmp.predict_cov(kmp.s_)
    rho = np.sqrt(np.linalg.eigvalsh(cov)[:, -1] / np.linalg.eigvalsh(kmp.sigma_)[:, -1])
    return float(c_gmr) / float(np.median(rho))


#: Default minimum input scaling λ_min of eq. 7.9.
DEFAULT_LAMBDA_MIN = 0.2
_NEWTON_STEPS = 24
#: Extra projection passes for points whose closest directrix sample changed.
_REPROJECT = 8


def closest_point_on_ellipse(y: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Closest point of the axis-aligned ellipse ``Σ (x_k / a_k)² = 1`` to outside points.

    Parameters
    ----------
    y : ndarray, shape (B, 2)
        Points in the ellipse's principal axes (outside or on the ellipse).
    a : ndarray, shape (B, 2)
        Semi-axes (> 0).

    Returns
    -------
    ndarray, shape (B, 2)
        ``x_k = a_k² y_k / (τ + a_k²)`` with τ ≥ 0 the root of
        ``Σ (a_k y_k / (τ + a_k²))² = 1`` (Newton from a lower bound: monotone, no overshoot).
    """
    a2 = a * a
    ay = np.abs(a * y)
    tau = np.maximum(0.0, (ay - a2).max(axis=-1))
    for _ in range(_NEWTON_STEPS):
        den = tau[:, None] + a2
        r = ay / den
        f = (r * r).sum(-1) - 1.0
        df = -2.0 * (r * r / den).sum(-1)
        step = np.where(df < 0, f / np.where(df < 0, df, -1.0), 0.0)
        tau = np.maximum(tau - step, tau)  # iterates only increase (convex, from the left)
    return a2 * y / (tau[:, None] + a2)


def _as_positions(x: npt.ArrayLike, name: str) -> tuple[NDArray[np.float64], bool]:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape[-2:] == (4, 4):
        return arr.reshape(-1, 4, 4)[:, :3, 3], True
    if arr.shape[-1:] != (3,):
        raise DataError(f"{name}: expected positions (B, 3) or poses (B, 4, 4), got {arr.shape}")
    p = arr.reshape(-1, 3)
    if not np.all(np.isfinite(p)):
        raise DataError(f"{name}: NaN or inf in the positions")
    return p, False


class GeneralizedCylinder:
    """A generalized cylinder grown from a 3-D KMP (§7.3.1, Algorithm 4).

    Parameters
    ----------
    kmp : KMP
        Fitted on 3-D positions (metres).
    std_threshold : float
        ``c``: the ellipses are the covariance ellipsoids at ``c`` standard deviations.
    n_samples : int
        Directrix samples G (default 201).
    direction_step : float
        Phase step to the second point of the directrix direction (default 0.05).
    caps : bool
        Spherical caps at both ends (default True).
    lambda_min : float
        λ_min of eq. 7.9.

    Attributes
    ----------
    s : ndarray, shape (G,)
    centers : ndarray, shape (G, 3)
        Directrix samples μ_i.
    tangents : ndarray, shape (G, 3)
        Unit directions t_i.
    axes : ndarray, shape (G, 2, 3)
        Unit principal directions of the ellipses (in the normal planes).
    semi_axes : ndarray, shape (G, 2)
        Semi-axes of the ellipses (metres).
    """

    def __init__(
        self,
        kmp: KMP,
        *,
        std_threshold: float = DEFAULT_STD_THRESHOLD,
        n_samples: int = 201,
        direction_step: float = 0.05,
        caps: bool = True,
        lambda_min: float = DEFAULT_LAMBDA_MIN,
    ) -> None:
        if getattr(kmp, "n_dims_", None) != 3:
            raise ModelError("a generalized cylinder needs a KMP fitted on 3-D positions")
        if not (np.isfinite(std_threshold) and std_threshold > 0):
            raise ModelError(f"std_threshold must be positive, got {std_threshold!r}")
        if not 0.0 <= lambda_min <= 1.0:
            raise ModelError(f"lambda_min must be in [0, 1], got {lambda_min!r}")
        if n_samples < 2:
            raise ModelError(f"n_samples must be at least 2, got {n_samples}")
        self.std_threshold = float(std_threshold)
        self.direction_step = float(direction_step)
        self.caps = bool(caps)
        self.lambda_min = float(lambda_min)
        self.s = np.linspace(0.0, 1.0, int(n_samples))
        self._cov = kmp.predict_cov(self.s)  # null-space actions leave it unchanged
        self.update(kmp)

    def with_lambda_min(self, lambda_min: float) -> GeneralizedCylinder:
        """A copy with another λ_min of eq. 7.9 (geometry and k-d tree shared, not recomputed)."""
        if not 0.0 <= lambda_min <= 1.0:
            raise ModelError(f"lambda_min must be in [0, 1], got {lambda_min!r}")
        out = copy.copy(self)
        out.lambda_min = float(lambda_min)
        return out

    def update(self, kmp: KMP) -> GeneralizedCylinder:
        """Recompute the directrix and ellipses from (an adapted copy of) the same KMP.

        The covariance is reused: null-space actions change only the mean (§7.2.3).
        """
        s, step = self.s, self.direction_step
        q = np.concatenate([s, np.minimum(s + step, 1.0), np.maximum(s - step, 0.0)])
        if getattr(self, "_k_ref_for", None) is not kmp.s_:  # cache k(grid, s_n)
            self._k_ref = kmp._k(q, kmp.s_)
            self._k_ref_for = kmp.s_
        k_act = kmp._k(q, kmp.action_s_) if kmp.action_s_.size else None
        mu, fwd, bwd = np.split(kmp.mean_from_kernels(self._k_ref, k_act), 3)
        t = np.where((s + step <= 1.0)[:, None], fwd - mu, mu - bwd)
        norm = np.linalg.norm(t, axis=1)
        if np.any(norm <= 1e-12):
            fallback = np.gradient(mu, s, axis=0)
            t = np.where((norm <= 1e-12)[:, None], fallback, t)
            norm = np.linalg.norm(t, axis=1)
        if np.any(norm <= 1e-12):
            raise ModelError("the KMP mean does not move: no directrix direction")
        t = t / norm[:, None]
        basis = _plane_basis(t)  # (G, 2, 3), rows orthonormal, normal to t
        q = self._plane_forms(basis)
        w, v = np.linalg.eigh(q)  # q = V diag(w) Vᵀ
        self.centers = mu
        self.tangents = t
        self.axes = np.einsum("gkj,gkd->gjd", v, basis)  # principal directions in 3-D
        self.semi_axes = self.std_threshold / np.sqrt(np.maximum(w, 1e-300))
        self._tree = cKDTree(mu)
        return self

    def _plane_forms(self, basis: NDArray[np.float64]) -> NDArray[np.float64]:
        """``Q_i = B_iᵀ Σ_i⁻¹ B_i`` (G, 2, 2) through a solve (Σ_i small and SPD)."""
        sinv_b = np.linalg.solve(self._cov, np.swapaxes(basis, 1, 2))  # (G, 3, 2)
        q = basis @ sinv_b
        return 0.5 * (q + np.swapaxes(q, 1, 2))

    # ------------------------------------------------------------------ geometry
    def _local(self, p: NDArray[np.float64]) -> tuple[NDArray[np.intp], ...]:
        _, idx = self._tree.query(p)
        idx = np.asarray(idx, dtype=np.intp).reshape(-1)
        d = p - self.centers[idx]
        axial = np.einsum("bd,bd->b", d, self.tangents[idx])
        y = np.einsum("bkd,bd->bk", self.axes[idx], d)
        return idx, axial, y

    def normalized_radius(self, positions: npt.ArrayLike) -> NDArray[np.float64]:
        """Elliptic radius ``m = sqrt(Σ (y_k / a_k)²)`` of each position (1 on the surface)."""
        p, _ = _as_positions(positions, "positions")
        idx, _, y = self._local(p)
        return np.sqrt(((y / self.semi_axes[idx]) ** 2).sum(-1))

    def contains(self, positions: npt.ArrayLike, tol: float = 1e-9) -> NDArray[np.bool_]:
        """Whether each position (B, 3) or pose (B, 4, 4) lies inside the cylinder."""
        p, _ = _as_positions(positions, "positions")
        return np.linalg.norm(self.project_positions(p) - p, axis=1) <= tol

    def project_positions(self, positions: npt.ArrayLike) -> NDArray[np.float64]:
        """Project positions (B, 3) into the cylinder volume (with the end caps).

        A projected point can have another closest directrix sample than the original one;
        points that moved are projected again (at most :data:`_REPROJECT` passes) so that the
        result lies inside the ellipse of its own closest sample (idempotent projection).
        """
        p, _ = _as_positions(positions, "positions")
        q = self._project_once(p)
        moved = np.flatnonzero(np.any(q != p, axis=1))
        for _ in range(_REPROJECT):
            if moved.size == 0:
                break
            again = self._project_once(q[moved])
            changed = np.any(np.abs(again - q[moved]) > 1e-15, axis=1)
            q[moved] = again
            moved = moved[changed]
        return q

    def _project_once(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        idx, axial, y = self._local(p)
        a = self.semi_axes[idx]
        m2 = ((y / a) ** 2).sum(-1)
        out = m2 > 1.0
        yp = y.copy()
        if np.any(out):
            yp[out] = closest_point_on_ellipse(y[out], a[out])
        c = self.centers[idx]
        q = c + axial[:, None] * self.tangents[idx] + np.einsum("bk,bkd->bd", yp, self.axes[idx])
        if self.caps:
            g = self.s.shape[0]
            beyond = ((idx == 0) & (axial < 0)) | ((idx == g - 1) & (axial > 0))
            if np.any(beyond):
                r = a[beyond].max(axis=1)
                off = q[beyond] - c[beyond]
                n = np.linalg.norm(off, axis=1)
                scale = np.where(n > r, r / np.maximum(n, 1e-300), 1.0)
                q[beyond] = c[beyond] + off * scale[:, None]
        return q

    def project(self, poses: npt.ArrayLike) -> NDArray[np.float64]:
        """Project poses (B, 4, 4) (or positions (B, 3)): only the position is constrained."""
        arr = np.asarray(poses, dtype=np.float64)
        p, is_pose = _as_positions(arr, "poses")
        q = self.project_positions(p)
        if not is_pose:
            return q.reshape(arr.shape)
        out = arr.reshape(-1, 4, 4).copy()
        out[:, :3, 3] = q
        return out.reshape(arr.shape)

    def phase_of(self, positions: npt.ArrayLike) -> NDArray[np.float64]:
        """Phase ``s_i`` of the closest directrix sample of each position, shape (B,)."""
        p, _ = _as_positions(positions, "positions")
        return self.s[self._local(p)[0]]

    def input_scaling(
        self, positions: npt.ArrayLike, commands: npt.ArrayLike
    ) -> NDArray[np.float64]:
        """λ_IM of eq. 7.9 per position/command pair, shape (B,).

        1 when the perpendicular command does not move away from μ_i; otherwise
        ``(1 − λ_min)(1 − m) + λ_min`` inside and ``λ_min`` on or beyond the surface.
        """
        p, _ = _as_positions(positions, "positions")
        u = np.asarray(commands, dtype=np.float64).reshape(-1, 3)
        if u.shape[0] != p.shape[0]:
            raise DataError(f"{u.shape[0]} commands for {p.shape[0]} positions")
        if not np.all(np.isfinite(u)):
            raise DataError("commands: NaN or inf")
        idx, _, y = self._local(p)
        m = np.sqrt(((y / self.semi_axes[idx]) ** 2).sum(-1))
        uy = np.einsum("bkd,bd->bk", self.axes[idx], u)  # in-plane command components
        away = (uy * y).sum(-1) > 0
        lam = (1.0 - self.lambda_min) * np.clip(1.0 - m, 0.0, 1.0) + self.lambda_min
        return np.where(away, lam, 1.0)

    def scale_commands(
        self, positions: npt.ArrayLike, commands: npt.ArrayLike
    ) -> NDArray[np.float64]:
        """Commands (B, 3) with their part across the directrix scaled by λ_IM (eq. 7.9)."""
        p, _ = _as_positions(positions, "positions")
        u = np.asarray(commands, dtype=np.float64).reshape(-1, 3)
        lam = self.input_scaling(p, u)
        idx = self._local(p)[0]
        t = self.tangents[idx]
        par = np.einsum("bd,bd->b", u, t)[:, None] * t
        return par + lam[:, None] * (u - par)

    # ------------------------------------------------------------------ scoring
    def distance(self, poses: npt.ArrayLike) -> NDArray[np.float64]:
        """Distance (m) of poses (B, 4, 4) or positions (B, 3) to the cylinder, shape (B,).

        The projection keeps the orientation, so this is ``Dist(H, project(H))`` of eq. 6.1.
        """
        p, _ = _as_positions(poses, "poses")
        return np.linalg.norm(self.project_positions(p) - p, axis=1)

    def volume(self) -> float:
        """Volume (m³) of the tube: ellipse areas ``π a_1 a_2`` integrated along Γ."""
        area = np.pi * self.semi_axes.prod(axis=1)
        seg = np.linalg.norm(np.diff(self.centers, axis=0), axis=1)
        return float((0.5 * (area[1:] + area[:-1]) * seg).sum())

    def cost(self, poses: npt.ArrayLike, beta: float = 0.4) -> float:
        """Volume cost of eq. 6.3: mean distance to the cylinder plus ``β · volume``.

        The same cost ``sctlearn fit`` gives the CMA-ES volumes (``β`` default 0.4), so a
        generalized cylinder can be ranked beside them.
        """
        return float(np.mean(self.distance(poses)) + beta * self.volume())

    # ------------------------------------------------------------------ output
    def extent(self) -> dict[str, list[float]]:
        """Axis-aligned bounds of the directrix and the largest ellipse radius (metres)."""
        lo = (self.centers - self.semi_axes.max(1)[:, None]).min(0)
        hi = (self.centers + self.semi_axes.max(1)[:, None]).max(0)
        return {"min": lo.tolist(), "max": hi.tolist()}

    def mesh(self, n_ring: int = 32) -> trimesh.Trimesh:
        """A closed triangle mesh of the cylinder (rings of the ellipses, flat end caps)."""
        import trimesh

        g = self.s.shape[0]
        th = np.linspace(0.0, 2 * np.pi, n_ring, endpoint=False)
        circle = np.stack([np.cos(th), np.sin(th)], axis=1)  # (R, 2)
        # y(θ) = c · Q^{-1/2} (cos θ, sin θ) in the transported basis: smooth along Γ
        basis = _transported_basis(self.tangents)  # no twist between consecutive rings
        w, v = np.linalg.eigh(self._plane_forms(basis))
        root = np.einsum("gij,gj,gkj->gik", v, 1.0 / np.sqrt(w), v) * self.std_threshold
        y = np.einsum("gij,rj->gri", root, circle)  # (G, R, 2)
        verts = self.centers[:, None, :] + np.einsum("grk,gkd->grd", y, basis)
        verts = np.concatenate([verts.reshape(-1, 3), self.centers[[0, -1]]])
        r = np.arange(n_ring)
        r1 = (r + 1) % n_ring
        faces = []
        for i in range(g - 1):
            a, b = i * n_ring + r, (i + 1) * n_ring + r
            a1, b1 = i * n_ring + r1, (i + 1) * n_ring + r1
            faces.append(np.stack([a, b1, b], 1))  # outward: rings run counter-clockwise
            faces.append(np.stack([a, a1, b1], 1))  # around t

        start, end = g * n_ring, g * n_ring + 1
        faces.append(np.stack([np.full(n_ring, start), r1, r], 1))
        last = (g - 1) * n_ring
        faces.append(np.stack([np.full(n_ring, end), last + r, last + r1], 1))
        return trimesh.Trimesh(verts, np.concatenate(faces), process=False)

    def export_mesh(self, path: str, n_ring: int = 32) -> None:
        """Write :meth:`mesh` atomically as ``.glb``, ``.ply`` or ``.stl`` (by extension)."""
        from pathlib import Path

        from sctlearn.io.atomic import atomic_path

        ext = Path(path).suffix.lower().lstrip(".")
        if ext not in ("glb", "ply", "stl"):
            raise ModelError(f"{path}: mesh format must be .glb, .ply or .stl")
        mesh = self.mesh(n_ring)
        with atomic_path(path) as tmp:
            mesh.export(str(tmp), file_type=ext)


def _plane_basis(t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal bases (G, 2, 3) of the planes normal to unit ``t`` (G, 3), vectorised.

    ``e1`` is the axis least aligned with the directrix made normal to ``t``; where ``t``
    comes close to that axis, the next axis is used (the ellipse does not depend on the basis).
    """
    order = np.argsort(np.abs(t).max(axis=0))  # axes by their largest alignment with t
    ref = np.eye(3)[order[0]]
    e1 = ref[None] - (t @ ref)[:, None] * t
    n = np.linalg.norm(e1, axis=1)
    weak = n < 0.3
    if np.any(weak):
        alt = np.eye(3)[order[1]]
        e1[weak] = alt[None] - (t[weak] @ alt)[:, None] * t[weak]
        n[weak] = np.linalg.norm(e1[weak], axis=1)
    e1 /= n[:, None]
    return np.stack([e1, np.cross(t, e1)], axis=1)


def _transported_basis(t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal bases (G, 2, 3) of the planes normal to ``t`` (G, 3), parallel-transported
    along the directrix so that consecutive bases do not twist."""
    g = t.shape[0]
    out = np.empty((g, 2, 3))
    ref = np.eye(3)[int(np.argmin(np.abs(t[0])))]
    e1 = ref - np.dot(ref, t[0]) * t[0]
    e1 /= np.linalg.norm(e1)
    for i in range(g):
        e1 = e1 - np.dot(e1, t[i]) * t[i]
        n = np.linalg.norm(e1)
        if n < 1e-9:  # t turned onto e1: restart from the least aligned axis
            ref = np.eye(3)[int(np.argmin(np.abs(t[i])))]
            e1 = ref - np.dot(ref, t[i]) * t[i]
            n = np.linalg.norm(e1)
        e1 = e1 / n
        out[i, 0] = e1
        out[i, 1] = np.cross(t[i], e1)
    return out
