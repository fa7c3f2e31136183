"""Seeded synthetic demonstrations with a known constraint model (ground truth for tests and
benchmarks of the fitter).

Each generator draws a random model of the requested class and ``n_demos`` smooth
demonstrations on (surfaces) or filling (volumes) it, then adds isotropic Gaussian noise of
``noise_pos`` metres per axis to positions and ``noise_rot_deg`` degrees per axis (rotation
vector) to orientations. Where a model leaves orientation free, the demonstrations' orientation
wanders widely (±40° and more) so an orientation-constraining model does not fit them by
accident; where it leaves a translation free, the demonstrations cover a range of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from sctlearn import se3
from sctlearn.constraints import (
    FIT_SURFACES,
    FIT_VOLUMES,
    ArcCircle,
    AxialRotation,
    Cone,
    ConstraintModel,
    CurvedFunnel,
    Cylinder,
    Line,
    Planar,
    Plane,
    Prismatic,
)
from sctlearn.constraints._kernels import perp_basis, radial_frame
from sctlearn.errors import ModelError

Array = NDArray[np.float64]

__all__ = [
    "SyntheticSegment",
    "make_segment",
    "make_approach",
    "with_wobble",
    "make_case",
    "parameter_errors",
    "out_of_limits",
    "ACCURACY_LIMITS",
    "GENERATED",
]

#: the models the generator can make segments for: the nine fitted ones
GENERATED = FIT_SURFACES + FIT_VOLUMES


@dataclass(frozen=True)
class SyntheticSegment:
    """Ground truth and data of one synthetic segment.

    Attributes
    ----------
    truth : ConstraintModel
        The generating model.
    demos : list of (N_i, 4, 4)
        Noisy poses per demonstration.
    clean : list of (N_i, 4, 4)
        The same before noise.
    """

    truth: ConstraintModel
    demos: list[Array]
    clean: list[Array]

    @property
    def poses(self) -> Array:
        """All demonstrations concatenated, ``(N, 4, 4)``."""
        return np.concatenate(self.demos)


def _unit(rng: np.random.Generator) -> Array:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def _rand_rot(rng: np.random.Generator) -> Array:
    return se3.so3_exp(_unit(rng) * rng.uniform(0, np.pi))


def _wander(rng: np.random.Generator, s: Array, amp: float = 0.8) -> Array:
    """Smoothly varying rotations over s ∈ [0, 1] with large excursions (free orientation)."""
    R0 = _rand_rot(rng)
    w1, w2 = _unit(rng) * amp, _unit(rng) * amp
    w = np.outer(np.sin(np.pi * s), w1) + np.outer(s, w2)
    return se3.so3_exp(w) @ R0


def _noisy(
    rng: np.random.Generator, R: Array, p: Array, noise_pos: float, noise_rot_deg: float
) -> tuple[Array, Array]:
    n = len(p)
    clean = se3.make_pose(R, p)
    dR = se3.so3_exp(rng.standard_normal((n, 3)) * np.deg2rad(noise_rot_deg))
    noisy = se3.make_pose(dR @ R, p + rng.standard_normal((n, 3)) * noise_pos)
    return clean, noisy


def _placement(
    random_state: int | np.random.Generator | None,
    model: str,
    have: Sequence[str],
    what: str,
) -> tuple[np.random.Generator, Array, Array, Array, Array]:
    """The generator, a random centre (within ±0.3 m of (0.6, 0, 0.7) m) and a random unit
    axis ``n`` with its perpendicular basis ``e1, e2`` — the start of every generator."""
    rng = (
        random_state
        if isinstance(random_state, np.random.Generator)
        else np.random.default_rng(random_state)
    )
    if model not in have:
        raise ModelError(f"no {what} generator for {model!r} (have: {', '.join(have)})")
    c = rng.uniform(-0.3, 0.3, 3) + np.array([0.6, 0.0, 0.7])
    n = _unit(rng)
    e1, e2 = perp_basis(n)
    return rng, c, n, e1, e2


def make_segment(
    model: str,
    n_demos: int = 5,
    n_per_demo: int = 80,
    noise_pos: float = 0.002,
    noise_rot_deg: float = 1.0,
    random_state: int | np.random.Generator | None = None,
) -> SyntheticSegment:
    """Generate a segment whose true constraint is a random model of class ``model``.

    Parameters
    ----------
    model : str
        One of :data:`GENERATED`.
    n_demos, n_per_demo : int
        Demonstrations and poses per demonstration.
    noise_pos : float
        Position noise, metres per axis (default 2 mm).
    noise_rot_deg : float
        Orientation noise, degrees per axis of the rotation vector (default 1°).
    random_state : int or Generator
    """
    rng, c, n, e1, e2 = _placement(random_state, model, GENERATED, "synthetic")
    R_ref = _rand_rot(rng)
    s = np.linspace(0.0, 1.0, n_per_demo)
    radius = rng.uniform(0.25, 0.5)
    v = {
        "theta": rng.uniform(0.25, 0.6),
        "L": rng.uniform(0.25, 0.45),
        "radius": rng.uniform(0.04, 0.1),
        "mouth": rng.uniform(0.1, 0.18),
        "neck": rng.uniform(0.005, 0.02),
        "k": rng.uniform(1.8, 2.5),
        "az0": rng.uniform(0, 2 * np.pi),
    }
    demos: list[Array] = []
    clean: list[Array] = []
    truth: ConstraintModel
    for i in range(n_demos):
        if model in ("Plane", "Planar"):
            a0, a1 = rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.15, 0.15, 2)
            mid = rng.uniform(-0.15, 0.15, 2)
            uv = np.outer((1 - s) ** 2, a0) + np.outer(2 * s * (1 - s), mid) + np.outer(s**2, a1)
            p = c + uv[:, :1] * e1 + uv[:, 1:] * e2
            if model == "Plane":
                R = _wander(rng, s)
                truth = Plane(c, n)
            else:
                psi = rng.uniform(-1.0, 1.0) + rng.uniform(-1.0, 1.0) * s
                R = se3.so3_exp(np.outer(psi, n)) @ R_ref
                truth = Planar(c, n, se3.quaternions_from_matrices(R_ref))
        elif model in ("Line", "Prismatic"):
            t = rng.uniform(0.0, 0.05) + s * rng.uniform(0.2, 0.35)
            p = c + np.outer(t, n)
            if model == "Line":
                R = _wander(rng, s)
                truth = Line(c, n)
            else:
                R = np.broadcast_to(R_ref, (n_per_demo, 3, 3))
                truth = Prismatic(c, n, se3.quaternions_from_matrices(R_ref))
        elif model in ("ArcCircle", "AxialRotation"):
            phi = rng.uniform(-0.2, 0.2) + s * rng.uniform(1.3, 2.0)
            u = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)
            p = c + radius * u
            if model == "ArcCircle":
                R = _wander(rng, s)
                truth = ArcCircle(c, n, radius)
            else:
                R = radial_frame(u, n) @ R_ref
                truth = AxialRotation(c, n, radius, se3.quaternions_from_matrices(R_ref))
        else:
            # volumes: demonstrations move along the wall of the solid, from the wide end to
            # the narrow one, at azimuths spread around the axis
            az = v["az0"] + 2 * np.pi * i / n_demos + rng.uniform(-0.25, 0.25)
            u = np.cos(az) * e1 + np.sin(az) * e2
            h = v["L"] * (1 - s)
            if model == "Cone":
                r = h * np.tan(v["theta"]) * rng.uniform(0.97, 1.0)
                truth = Cone(c, n, v["theta"], v["L"])
            elif model == "Cylinder":
                r = np.full_like(h, v["radius"]) * rng.uniform(0.97, 1.0)
                truth = Cylinder(c, n, v["radius"], v["L"])
            else:
                r = v["neck"] + (v["mouth"] - v["neck"]) * (h / v["L"]) ** v["k"]
                r = r * rng.uniform(0.97, 1.0)
                truth = CurvedFunnel(c, n, v["L"], v["mouth"], v["neck"], v["k"])
            p = c + np.outer(h, n) + np.outer(r, u)
            R = _wander(rng, s)
        cl, no = _noisy(rng, np.asarray(R), p, noise_pos, noise_rot_deg)
        clean.append(cl)
        demos.append(no)
    return SyntheticSegment(truth=truth, demos=demos, clean=clean)


def with_wobble(
    segment: SyntheticSegment,
    wobble: float = 0.0015,
    correlation: float = 0.9,
    jitter: float = 0.0005,
    random_state: int | np.random.Generator | None = None,
) -> SyntheticSegment:
    """The segment's clean positions with *correlated* noise instead of white noise.

    Real tracks stray from the mechanism's path smoothly (a compliant arm, a hand, a marker
    tracker): each demonstration gets, per axis, a stationary AR(1) process of scale
    ``wobble`` and lag-1 correlation ``correlation`` plus white ``jitter``. Orientations
    keep the segment's noisy ones.

    Parameters
    ----------
    segment : SyntheticSegment
        From :func:`make_segment` or :func:`make_approach`.
    wobble : float
        Stationary standard deviation of the AR(1) part, m per axis.
    correlation : float
        Lag-1 correlation, in [0, 1).
    jitter : float
        White noise, m per axis.
    random_state : int or Generator

    Returns
    -------
    SyntheticSegment
        Same truth and clean poses.
    """
    if not 0.0 <= correlation < 1.0:
        raise ValueError(f"correlation must be in [0, 1), got {correlation}")
    rng = (
        random_state
        if isinstance(random_state, np.random.Generator)
        else np.random.default_rng(random_state)
    )
    demos = []
    for clean, noisy in zip(segment.clean, segment.demos, strict=True):
        n = len(clean)
        step = rng.standard_normal((n, 3)) * wobble * np.sqrt(1.0 - correlation**2)
        step[0] = rng.standard_normal(3) * wobble  # the stationary start
        e = lfilter([1.0], [1.0, -correlation], step, axis=0)  # e[i] = ρ e[i−1] + step[i]
        H = noisy.copy()
        H[:, :3, 3] = clean[:, :3, 3] + e + rng.standard_normal((n, 3)) * jitter
        demos.append(H)
    return SyntheticSegment(truth=segment.truth, demos=demos, clean=segment.clean)


def make_approach(
    model: str,
    n_poses: int = 600,
    strokes: int = 8,
    noise_pos: float = 0.002,
    noise_rot_deg: float = 1.0,
    random_state: int | np.random.Generator | None = None,
) -> SyntheticSegment:
    """One recording of approach motions filling a solid (``Cone``, ``Cylinder`` or
    ``CurvedFunnel``): ``strokes`` strokes from the wide end to the narrow one, slowing down
    at both ends (cosine speed profile). Every other stroke runs along the wall (so the data
    determine the solid), the others inside it at 20–85 % of the radius; azimuths spread
    around the axis. Cone: half-angle 12–22°, 0.3 m long; cylinder: radius 4–8 cm, 0.35 m;
    funnel: mouth 8–14 cm, neck 0.5–2 cm, exponent 1.5–2.5, 0.3 m. Orientation wanders
    freely; noise as :func:`make_segment`. The result is one demonstration of ``n_poses``.
    """
    rng, c, n, e1, e2 = _placement(random_state, model, FIT_VOLUMES, "approach")
    truth: ConstraintModel
    if model == "Cone":
        theta, L = np.deg2rad(rng.uniform(12.0, 22.0)), 0.3
        truth = Cone(c, n, theta, L)
    elif model == "Cylinder":
        rad, L = rng.uniform(0.04, 0.08), 0.35
        truth = Cylinder(c, n, rad, L)
    else:
        L = 0.3
        mouth, neck, k = rng.uniform(0.08, 0.14), rng.uniform(0.005, 0.02), rng.uniform(1.5, 2.5)
        truth = CurvedFunnel(c, n, L, mouth, neck, k)
    per = n_poses // strokes
    parts = []
    for j in range(strokes):
        az = 2 * np.pi * (j + rng.uniform(-0.3, 0.3)) / strokes
        u = np.cos(az) * e1 + np.sin(az) * e2
        s = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0.0, 1.0, per))
        h = L * (1 - s)
        frac = 1.0 if j % 2 == 0 else rng.uniform(0.2, 0.85)
        if model == "Cone":
            r = h * np.tan(theta)
        elif model == "Cylinder":
            r = np.full_like(h, rad)
        else:
            r = neck + (mouth - neck) * (h / L) ** k
        parts.append(c + np.outer(h, n) + np.outer(frac * r, u))
    p = np.concatenate(parts)
    R = _wander(rng, np.linspace(0.0, 1.0, len(p)))
    cl, no = _noisy(rng, R, p, noise_pos, noise_rot_deg)
    return SyntheticSegment(truth=truth, demos=[no], clean=[cl])


def _angle(a: Array, b: Array) -> float:
    """Angle between two lines (sign-agnostic), degrees."""
    c = abs(float(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.rad2deg(np.arccos(min(1.0, c))))


def _line_offset(p_true: Array, p_fit: Array, d_fit: Array) -> float:
    v = p_true - p_fit
    return float(np.linalg.norm(v - (v @ d_fit) * d_fit))


def make_case(model: str, generator: str, seed: int) -> SyntheticSegment:
    """A case of the accuracy study: ``generator`` ``"segment"`` (:func:`make_segment`) or
    ``"approach"`` (:func:`make_approach`), default settings, seeded by ``seed``."""
    if generator == "approach":
        return make_approach(model, random_state=seed)
    return make_segment(model, random_state=seed)


#: Accuracy limits of the study (errors of :func:`parameter_errors`): axis 1°, position
#: 3 mm, radius 3 mm, cone apex 5 mm, aperture 2°, orientation 1°; the cylinder's axis 2°
#: and the funnel's radii 1 cm (:func:`out_of_limits`).
ACCURACY_LIMITS: dict[str, float] = {
    "axis_deg": 1.0,
    "position_m": 0.003,
    "radius_m": 0.003,
    "apex_m": 0.005,
    "aperture_deg": 2.0,
    "orientation_deg": 1.0,
}
_CLASS_LIMITS: dict[str, dict[str, float]] = {
    "Cylinder": {"axis_deg": 2.0},
    "CurvedFunnel": {"radius_m": 0.01},
}


def out_of_limits(model: str, errors: dict[str, float]) -> dict[str, float]:
    """The errors of a fit of class ``model`` above their limit (empty: within limits)."""
    lim = {**ACCURACY_LIMITS, **_CLASS_LIMITS.get(model, {})}
    return {k: v for k, v in errors.items() if v > lim[k]}


def parameter_errors(truth: ConstraintModel, fitted: ConstraintModel) -> dict[str, float]:
    """Errors of a fitted model against the generating one (same class).

    Keys (where they apply): ``axis_deg`` (normal / direction / axis, sign-agnostic),
    ``position_m`` (plane offset, distance of the true axis point from the fitted axis, or
    centre distance), ``radius_m``, ``apex_m``, ``aperture_deg``, ``orientation_deg``.
    """
    t, f = truth.get_params(), fitted.get_params()
    out: dict[str, float] = {}
    if isinstance(truth, (Plane, Planar)):
        n = np.asarray(f["normal"])
        out["axis_deg"] = _angle(np.asarray(t["normal"]), n)
        out["position_m"] = abs(float((np.asarray(t["point"]) - f["point"]) @ n))
    elif isinstance(truth, (Line, Prismatic)):
        d = np.asarray(f["direction"])
        out["axis_deg"] = _angle(np.asarray(t["direction"]), d)
        out["position_m"] = _line_offset(np.asarray(t["point"]), np.asarray(f["point"]), d)
    elif isinstance(truth, (ArcCircle, AxialRotation)):
        kc = "center" if isinstance(truth, ArcCircle) else "axis_point"
        kn = "normal" if isinstance(truth, ArcCircle) else "axis_direction"
        out["axis_deg"] = _angle(np.asarray(t[kn]), np.asarray(f[kn]))
        out["position_m"] = float(np.linalg.norm(np.asarray(t[kc]) - f[kc]))
        out["radius_m"] = abs(float(t["radius"]) - float(f["radius"]))
    elif isinstance(truth, Cone):
        out["axis_deg"] = _angle(np.asarray(t["direction"]), np.asarray(f["direction"]))
        out["apex_m"] = float(np.linalg.norm(np.asarray(t["apex"]) - f["apex"]))
        out["aperture_deg"] = float(np.rad2deg(abs(t["aperture_angle"] - f["aperture_angle"])))
    elif isinstance(truth, Cylinder):
        d = np.asarray(f["direction"])
        out["axis_deg"] = _angle(np.asarray(t["direction"]), d)
        out["position_m"] = _line_offset(np.asarray(t["point"]), np.asarray(f["point"]), d)
        out["radius_m"] = abs(float(t["radius"]) - float(f["radius"]))
    elif isinstance(truth, CurvedFunnel):
        d = np.asarray(f["direction"])
        out["axis_deg"] = _angle(np.asarray(t["direction"]), d)
        out["position_m"] = _line_offset(np.asarray(t["apex"]), np.asarray(f["apex"]), d)
        out["radius_m"] = abs(float(t["mouth_radius"]) - float(f["mouth_radius"]))
    if t.get("orientation") is not None and f.get("orientation") is not None:
        Rt = se3.matrices_from_quaternions(t["orientation"])
        Rf = se3.matrices_from_quaternions(f["orientation"])
        if isinstance(truth, Planar):
            # the reference is defined up to a twist about the normal: compare the normal as
            # seen from the end-effector (the swing)
            out["orientation_deg"] = _angle(
                Rt.T @ np.asarray(t["normal"]), Rf.T @ np.asarray(f["normal"])
            )
        else:
            if (
                isinstance(truth, AxialRotation)
                and float(np.dot(t["axis_direction"], f["axis_direction"])) < 0
            ):
                # a flipped axis flips the radial frame's tangential and axial columns
                Rf = np.diag([1.0, -1.0, -1.0]) @ Rf
            out["orientation_deg"] = float(np.rad2deg(se3.rotation_angle(Rt @ Rf.T)))
    return out
