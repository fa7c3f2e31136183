"""Ranking of fitted models within each class (Table 6.1) and the suggested model (§6.5).

Costs of surfaces (eq. 6.2) and volumes (eq. 6.3) are never compared with each other; within
a class, rows are sorted by cost. The thesis leaves the choice to the designer (§6.5 asks for
a DoF-aware criterion); the *suggested* model is the one with the lowest **Bayesian
information criterion**

    BIC = −2 ln L + k ln N,

with k the model's geometric parameters and N the poses. The likelihood is a generative model
of a pose under the constraint, with one noise scale per segment that every model shares
(:func:`selection_noise`):

* along the c_p constrained translational and c_r constrained rotational dimensions, the
  residual between the pose and its projection is Gaussian with the segment's σ_p, σ_r —
  the same for every model, so a model that misses the data pays ``r²/2σ²`` for it, as in
  the articulation models of Sturm et al. (their model selection also scores every model
  with one fixed observation σ: 1 cm by default in their ROS stack);
* along the free dimensions, the projected poses are uniform over the range they cover
  (ranges along the principal axes of the projected positions — arc length for circles —
  and of the projected rotation vectors, each at least ``√(2πe)·σ``, the width of the noise).

So a free dimension costs ``ln(range)`` per pose and a constrained one ``ln(√(2π)σ) + r²/2σ²``.

**The noise scale.** σ_p = max(jitter, κ·D_p) and σ_r = max(jitter, κ·D_r), κ =
:data:`PATH_NOISE_FRACTION` = 2 %: the sample-to-sample jitter of
:func:`sctlearn.fit.specs.noise_estimate`, or κ times the segment's extent D (its range along
the first principal axis of the positions, and of the rotation vectors about their mean),
whichever is larger. The second term is the path's own variation: a hand, or a compliant arm
pulling a handle, strays from the mechanism's path by an amount that grows with the motion
(signal-dependent noise), and it strays *smoothly* — on the real drawer tracks of Sturm et
al. the residual across a straight line is 1.3–3.5 mm RMS with lag-1 autocorrelation
0.82–0.92 while the jitter is 0.5 mm. Scored with the jitter alone, such wobble is "structure"
that a Plane or a 4 m ArcCircle explains; below κ·D it is not evidence for extra freedom.
At the scale of those mechanisms (45 cm) κ·D is 9 mm, about the articulation stack's 1 cm;
on the study's synthetic surface segments (2 mm white noise) 4–17 mm. For κ between 2 %
and 4 %, every set of ``benchmarks/bench_selection.py`` with a documented truth — the Sturm
drawers and doors, 192 synthetic surface segments, two correlated synthetic sets — gets the
same number right, except the sliding cabinet (docs/fit.md).

Volumes (all (3, 3)
DoFs) have a normalised density of positions: uniform inside the solid and a Gaussian
fall-off ``exp(−d²/2σ_v²)`` with the distance d outside it, over
``Z = V + A·σ_v·√(π/2)`` (V the volume, A its surface, lateral plus end caps: the thin-shell
integral of the fall-off), so ``ln L = −N ln Z − Σ d²/2σ_v²``, with
``σ_v = max(σ_p, RMS of d over the poses outside)`` and σ_p the jitter: a solid that leaves
poses centimetres outside pays for the wider shell it needs instead of ``d²/2σ_p²`` per pose.
(Volumes describe the region the poses fill, not a path, so the path term does not apply.)

**Nested models.** A ``CurvedFunnel`` with exponent 1 and neck 0 *is* a ``Cone``, and with
neck = mouth a ``Cylinder``. Between such nested fits the likelihood above is not a usable
test: the poses of a recording are strokes, not independent draws from the solid, and the
two fits come from separate searches, so their ``ln L`` differ by tens of nats on a true cone
(the flexible funnel follows the strokes' scatter). The rule is therefore a test on the
*shape* the extra parameters add: over the heights the poses cover (2nd–98th percentile along
the funnel's axis), the funnel's radius profile is compared with the best straight profile
``r = b (h − h₀)`` (a cone, apex at h₀) and the best constant one (a cylinder), least squares;
when the largest departure is below ``NESTED_SIGMAS = 2`` position-noise σ — a wall no pose
can tell from the nested one's, since a single pose scatters by ±2σ — the funnel's extra
parameters describe noise and the suggestion goes to the nested model (the lower BIC of the
nested models within the band). The departures are in each funnel row (``nested``, metres),
so the step can be checked.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from sctlearn import se3
from sctlearn.constraints import ConstraintModel
from sctlearn.constraints._kernels import perp_basis
from sctlearn.errors import ArgumentError

__all__ = [
    "surface_area",
    "information",
    "suggest",
    "sort_rows",
    "nested_deviation",
    "selection_noise",
    "LIKELIHOOD_DOFS",
    "NESTED_SIGMAS",
    "PATH_NOISE_FRACTION",
]

#: (translational, rotational) free dimensions of each surface model as the likelihood sees
#: them (AxialRotation moves along its circle with the orientation tied to the angle).
LIKELIHOOD_DOFS: dict[str, tuple[int, int]] = {
    "Plane": (2, 3),
    "Planar": (2, 1),
    "Line": (1, 3),
    "Prismatic": (1, 0),
    "ArcCircle": (1, 3),
    "AxialRotation": (1, 0),
}
_GAUSS_WIDTH = float(np.sqrt(2 * np.pi * np.e))
#: κ: the surface likelihood's noise is at least this fraction of the segment's extent
#: (module docstring, "The noise scale")
PATH_NOISE_FRACTION = 0.02
#: a funnel whose profile departs from a nested model's by less than this many position-noise
#: σ over the data's heights is suggested as that nested model (module docstring)
NESTED_SIGMAS = 2.0


def sort_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows ``{"model", "cost", ...}`` sorted by cost (ties by name)."""
    return sorted(rows, key=lambda r: (r["cost"], r["model"]))


def _ranges(X: npt.NDArray[np.float64], k: int, floor: float) -> npt.NDArray[np.float64]:
    """Ranges of points ``(N, d)`` along their ``k`` principal axes, each ≥ ``floor``."""
    if k == 0:
        return np.zeros(0)
    Xc = X - X.mean(axis=0)
    _, _, vt = np.linalg.svd(Xc, full_matrices=False)
    t = Xc @ vt[:k].T
    return np.maximum(np.ptp(t, axis=0), floor)


def _gauss(r2: npt.NDArray[np.float64], dims: int, sigma: float) -> float:
    """Log-likelihood of squared residuals ``r2`` ``(N,)`` of ``dims`` Gaussian axes of scale
    ``sigma``."""
    if dims == 0:
        return 0.0
    n = len(r2)
    return float(-np.sum(r2) / (2 * sigma**2) - n * dims * np.log(np.sqrt(2 * np.pi) * sigma))


def _extent(X: npt.NDArray[np.float64]) -> float:
    """Range of points ``(N, d)`` along their first principal axis."""
    return float(_ranges(X, 1, 0.0)[0]) if len(X) > 1 else 0.0


def _mean_frame_log(R: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Rotation vectors ``(N, 3)`` of rotations ``(N, 3, 3)`` about their chordal mean."""
    return se3.so3_log(R @ np.swapaxes(se3.orthonormalize(R.sum(axis=0)), -1, -2))


def selection_noise(
    poses: npt.ArrayLike,
    sigma_pos: float,
    sigma_rot: float,
    has_orientation: bool = True,
    fraction: float = PATH_NOISE_FRACTION,
) -> tuple[float, float]:
    """The noise scale every surface model of a segment is scored with (module docstring).

    Parameters
    ----------
    poses : (N, 4, 4)
        The segment's poses.
    sigma_pos, sigma_rot : float
        Jitter estimates (m, rad per axis), :func:`sctlearn.fit.specs.noise_estimate`.
    has_orientation : bool
        False: the rotation scale is ``sigma_rot`` unchanged.
    fraction : float
        κ (0: the jitter alone).

    Returns
    -------
    sigma_p, sigma_r : float
        ``max(sigma_pos, κ·D_p)`` and ``max(sigma_rot, κ·D_r)``, D the range along the first
        principal axis of the positions (m) and of the rotation vectors about their mean
        (rad).
    """
    if not fraction >= 0.0:
        raise ArgumentError(f"the path-noise fraction must be >= 0, got {fraction}")
    H = se3.check_poses(poses, "poses", batch=True)
    sp = max(float(sigma_pos), fraction * _extent(H[:, :3, 3]))
    sr = float(sigma_rot)
    if has_orientation:
        sr = max(sr, fraction * _extent(_mean_frame_log(H[:, :3, :3])))
    return sp, sr


def surface_area(model: ConstraintModel) -> float:
    """Surface (m²) of a solid of revolution — lateral ``∫ 2π r √(1 + r'²) dh`` from its radius
    profile (400 intervals) plus both end caps; 0 for other volumes (their fall-off is then
    not normalised)."""
    profile = getattr(type(model), "_profile", None)
    prm = model.get_params()
    if profile is None or "length" not in prm:
        return 0.0
    length = float(prm["length"])
    shape = {k: v for k, v in prm.items() if k not in ("apex", "point", "direction", "length")}
    h = np.linspace(0.0, length, 401)
    try:
        r = np.asarray(profile(h, length, **shape), dtype=np.float64)
    except (NotImplementedError, TypeError):
        return 0.0
    f = 2 * np.pi * r * np.sqrt(1.0 + np.gradient(r, h) ** 2)
    lateral = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(h)))
    return lateral + float(np.pi * (r[0] ** 2 + r[-1] ** 2))


def information(
    model: ConstraintModel,
    poses: npt.ArrayLike,
    sigma_pos: float,
    sigma_rot: float,
    has_orientation: bool = True,
    path_noise_fraction: float = PATH_NOISE_FRACTION,
    scale: tuple[float, float] | None = None,
) -> dict[str, float]:
    """Log-likelihood and BIC of a fitted model on poses ``(N, 4, 4)`` (module docstring).

    Parameters
    ----------
    model : ConstraintModel
        A fitted surface or volume model.
    poses : (N, 4, 4)
    sigma_pos, sigma_rot : float
        Jitter estimates, m and rad per axis (surfaces are scored with
        :func:`selection_noise` of them, volumes with ``sigma_pos``).
    has_orientation : bool
        False: orientation terms are left out (position-only recordings).
    path_noise_fraction : float
        κ of :func:`selection_noise` (surfaces only).
    scale : (float, float), optional
        The segment's :func:`selection_noise`, when the caller scores several models on the
        same poses (then ``path_noise_fraction`` is not used).

    Returns
    -------
    dict
        ``{"loglik", "bic", "k"}`` (nats; BIC is comparable within one class of one segment).
    """
    H = se3.check_poses(poses, "poses", batch=True)
    n = len(H)
    P = model.project(H)
    p, p2 = H[:, :3, 3], P[:, :3, 3]
    R, R2 = H[:, :3, :3], P[:, :3, :3]
    rp2 = np.sum((p - p2) ** 2, axis=1)
    rr2 = se3.relative_angle(R2, R) ** 2
    k = int(getattr(model, "n_params", 0))
    ll = 0.0
    if model.kind == "volume":
        outside = rp2 > 0.0
        sig_v = (
            max(sigma_pos, float(np.sqrt(np.mean(rp2[outside])))) if np.any(outside) else sigma_pos
        )
        z = model.volume() + surface_area(model) * sig_v * np.sqrt(np.pi / 2)
        ll += -n * np.log(max(z, 1e-12)) - float(np.sum(rp2)) / (2 * sig_v**2)
    else:
        sigma_pos, sigma_rot = scale or selection_noise(
            H, sigma_pos, sigma_rot, has_orientation, path_noise_fraction
        )
        t, r = LIKELIHOOD_DOFS.get(model.name, model.dofs)
        floor_p = _GAUSS_WIDTH * sigma_pos
        if model.name in ("ArcCircle", "AxialRotation") and t == 1:
            params = model.get_params()
            c = np.asarray(params.get("center", params.get("axis_point")))
            nrm = np.asarray(params.get("normal", params.get("axis_direction")))
            e1, e2 = perp_basis(nrm)
            ang = np.sort(np.arctan2((p2 - c) @ e2, (p2 - c) @ e1))
            gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
            span = 2 * np.pi - float(np.max(gaps)) if len(ang) > 1 else 0.0
            widths = np.array([max(span * float(params["radius"]), floor_p)])
        else:
            widths = _ranges(p2, t, floor_p)
        ll += -n * float(np.sum(np.log(np.maximum(widths, 1e-12)))) + _gauss(rp2, 3 - t, sigma_pos)
        if has_orientation:
            w = _mean_frame_log(R2)
            widths_r = _ranges(w, r, _GAUSS_WIDTH * sigma_rot)
            ll += -n * float(np.sum(np.log(np.maximum(widths_r, 1e-12)))) + _gauss(
                rr2, 3 - r, sigma_rot
            )
    return {"loglik": float(ll), "bic": float(-2 * ll + k * np.log(max(n, 1))), "k": k}


def nested_deviation(model: ConstraintModel, poses: npt.ArrayLike) -> dict[str, float]:
    """How far a fitted ``CurvedFunnel`` is from the models nested in it (module docstring).

    Parameters
    ----------
    model : ConstraintModel
        A fitted model; only a ``CurvedFunnel`` has nested models.
    poses : (N, 4, 4)
        The segment's poses (they fix the heights compared).

    Returns
    -------
    dict
        ``{"Cone": d, "Cylinder": d}``: the largest departure (m) of the funnel's radius
        profile, over the 2nd–98th percentile of the poses' heights along its axis, from the
        least-squares straight profile ``r = b (h − h₀)`` with ``b > 0`` (a cone with its apex
        at ``h₀``; ``inf`` when the best line does not open along the axis) and from the
        least-squares constant profile (a cylinder). Empty for other models.
    """
    if model.name != "CurvedFunnel":
        return {}
    H = se3.check_poses(poses, "poses", batch=True)
    prm = model.get_params()
    length = float(prm["length"])
    h = (H[:, :3, 3] - np.asarray(prm["apex"])) @ np.asarray(prm["direction"])
    h = h[(h >= 0.0) & (h <= length)]
    lo, hi = np.percentile(h, [2.0, 98.0]) if len(h) >= 2 else (0.0, length)
    hs = np.linspace(lo, hi, 200)
    r = type(model)._profile(  # type: ignore[attr-defined]
        hs,
        length,
        mouth_radius=prm["mouth_radius"],
        neck_radius=prm["neck_radius"],
        exponent=prm["exponent"],
    )
    A = np.stack([hs, np.ones_like(hs)], axis=1)
    (b, c), *_ = np.linalg.lstsq(A, r, rcond=None)
    cone = float(np.max(np.abs(r - np.maximum(A @ (b, c), 0.0)))) if b > 0 else float("inf")
    return {"Cone": cone, "Cylinder": float(np.max(np.abs(r - r.mean())))}


def suggest(rows: Sequence[dict[str, Any]], sigma_pos: float | None = None) -> str | None:
    """Name of the suggested model among ``rows`` (each with ``model`` and ``bic``).

    The lowest BIC (ties: the lower cost); if that row carries ``nested`` departures
    (:func:`nested_deviation`) and ``sigma_pos`` is given, a nested model among ``rows``
    whose departure is below ``NESTED_SIGMAS · sigma_pos`` is suggested instead (the one of
    lowest BIC). None when no row has a BIC (a KMP row has none and is never suggested).
    """
    rows = [r for r in rows if r.get("bic") is not None]
    if not rows:
        return None

    def key(r: dict[str, Any]) -> tuple[float, float, str]:
        return (r["bic"], r["cost"], r["model"])

    choice = min(rows, key=key)
    nested = choice.get("nested") or {}
    if sigma_pos is not None and nested:
        within = [r for r in rows if nested.get(r["model"], np.inf) < NESTED_SIGMAS * sigma_pos]
        if within:
            choice = min(within, key=key)
    return str(choice["model"])
