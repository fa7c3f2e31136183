"""Property tests of the constraint models: projection satisfies the model, is idempotent,
batched equals looped, degenerate poses give no NaN, models round-trip through dicts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sctlearn import se3
from sctlearn.constraints import (
    ArcCircle,
    AxialRotation,
    Box,
    Cone,
    CurvedFunnel,
    Cylinder,
    Line,
    Planar,
    Plane,
    Prismatic,
    Sphere,
    from_dict,
    get_model_class,
    model_names,
)
from sctlearn.constraints._kernels import axial_decompose, perp_basis
from sctlearn.errors import ModelError

TOL = 1e-9  # exact geometry in float64


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _quat(rng):
    return se3.quaternions_from_matrices(se3.so3_exp(rng.normal(size=3)))


def random_model(name: str, rng: np.random.Generator, projection: str = "inside"):
    c = rng.normal(size=3) * 0.5
    if name == "Plane":
        return Plane(c, _unit(rng))
    if name == "Planar":
        return Planar(c, _unit(rng), _quat(rng))
    if name == "Line":
        rng_ = None if rng.random() < 0.5 else sorted(rng.normal(size=2) * 0.3)
        return Line(c, _unit(rng), rng_)
    if name == "Prismatic":
        rng_ = None if rng.random() < 0.5 else sorted(rng.normal(size=2) * 0.3)
        return Prismatic(c, _unit(rng), _quat(rng), rng_)
    if name == "ArcCircle":
        return ArcCircle(c, _unit(rng), rng.uniform(0.05, 1.0))
    if name == "AxialRotation":
        return AxialRotation(c, _unit(rng), rng.uniform(0.0, 1.0), _quat(rng))
    if name == "Cone":
        return Cone(c, _unit(rng), rng.uniform(0.05, 1.4), rng.uniform(0.05, 1.0), projection)
    if name == "Cylinder":
        return Cylinder(c, _unit(rng), rng.uniform(0.02, 0.5), rng.uniform(0.05, 1.0), projection)
    if name == "CurvedFunnel":
        mouth = rng.uniform(0.05, 0.5)
        return CurvedFunnel(
            c,
            _unit(rng),
            rng.uniform(0.05, 1.0),
            mouth,
            rng.uniform(0, mouth),
            rng.uniform(0.3, 3.0),
            projection,
        )
    if name == "Sphere":
        return Sphere(c, rng.uniform(0.05, 0.8), projection)
    if name == "Box":
        return Box(c, rng.uniform(0.05, 0.8, size=3), _quat(rng), projection)
    raise AssertionError(name)


def adversarial_poses(model, rng: np.random.Generator, n: int = 20):
    """Random poses plus poses on axes, at apexes/centres and near-π rotations."""
    p = rng.normal(size=(n, 3)) * 0.7
    R = se3.so3_exp(rng.normal(size=(n, 3)) * 2.0)
    params = model.get_params()
    specials = []
    for key in ("point", "center", "apex", "axis_point"):
        if key in params:
            base = np.asarray(params[key])
            specials.append(base)
            for dkey in ("direction", "normal", "axis_direction"):
                if dkey in params:
                    d = np.asarray(params[dkey])
                    specials += [base + 0.3 * d, base - 0.2 * d, base + 1e-12 * d]
    if specials:
        ps = np.array(specials)
        p = np.concatenate([p, ps])
        near_pi = se3.so3_exp(_unit(rng)[None] * (np.pi - 1e-9) * np.ones((len(ps), 1)))
        R = np.concatenate([R, near_pi])
    return se3.make_pose(R, p)


def members(model, H):
    """Independent membership check: max violation (m or rad) of projected poses H."""
    p, R = H[:, :3, 3], H[:, :3, :3]
    prm = model.get_params()
    if isinstance(model, (Plane, Planar)):
        n = np.asarray(prm["normal"])
        viol = np.abs((p - prm["point"]) @ n)
        if isinstance(model, Planar) and prm["orientation"] is not None:
            R0 = se3.matrices_from_quaternions(prm["orientation"])
            # R R0ᵀ must be a rotation about n: it leaves n fixed
            viol = viol + np.linalg.norm((R @ R0.T) @ n - n, axis=-1)
        return viol
    if isinstance(model, (Line, Prismatic)):
        d = np.asarray(prm["direction"])
        v = p - prm["point"]
        t = v @ d
        viol = np.linalg.norm(v - t[:, None] * d, axis=-1)
        if prm["range"] is not None:
            lo, hi = prm["range"]
            viol = viol + np.maximum(0, lo - t - 1e-12) + np.maximum(0, t - hi - 1e-12)
        if isinstance(model, Prismatic) and prm["orientation"] is not None:
            R0 = se3.matrices_from_quaternions(prm["orientation"])
            viol = viol + se3.rotation_angle(R @ R0.T)
        return viol
    if isinstance(model, (ArcCircle, AxialRotation)):
        c = np.asarray(prm.get("center", prm.get("axis_point")))
        n = np.asarray(prm.get("normal", prm.get("axis_direction")))
        h, r, u = axial_decompose(p, c, n)
        viol = np.abs(h) + np.abs(r - prm["radius"])
        if isinstance(model, AxialRotation) and prm["orientation"] is not None:
            RL = se3.matrices_from_quaternions(prm["orientation"])
            F = np.stack([u, np.cross(n, u), np.broadcast_to(n, u.shape)], axis=-1)
            dev = se3.rotation_angle(R @ np.swapaxes(F @ RL, -1, -2))
            if prm["radius"] > 0:
                viol = viol + np.where(r > 1e-9, dev, 0.0)
            # in any case the frame's third axis R·R_localᵀ·ẑ is the rotation axis
            viol = viol + np.linalg.norm((R @ RL.T)[:, :, 2] - n, axis=-1)
        return viol
    raise AssertionError


def inside_gap(model, p):
    """Signed amount by which points lie outside the solid (≤ 0 inside), metres."""
    prm = model.get_params()
    if isinstance(model, Sphere):
        return np.linalg.norm(p - prm["center"], axis=-1) - prm["radius"]
    if isinstance(model, Box):
        R = se3.matrices_from_quaternions(prm["orientation"])
        local = (p - prm["center"]) @ R
        return np.max(np.abs(local) - np.asarray(prm["size"]) / 2, axis=-1)
    origin = np.asarray(prm.get("apex", prm.get("point")))
    d = np.asarray(prm["direction"])
    h, r, _ = axial_decompose(p, origin, d)
    L = prm["length"]
    s = np.clip(h, 0, L)
    if isinstance(model, Cone):
        rad = s * np.tan(prm["aperture_angle"])
    elif isinstance(model, Cylinder):
        rad = np.full_like(h, prm["radius"])
    else:
        rad = (
            prm["neck_radius"]
            + (prm["mouth_radius"] - prm["neck_radius"]) * (s / L) ** prm["exponent"]
        )
    return np.maximum.reduce([r - rad, -h, h - L])


SURFACES = ["Plane", "Planar", "Line", "Prismatic", "ArcCircle", "AxialRotation"]
VOLUMES = ["Cone", "Cylinder", "CurvedFunnel", "Sphere", "Box"]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), name=st.sampled_from(SURFACES))
def test_surface_projection_satisfies_and_is_idempotent(seed, name):
    rng = np.random.default_rng(seed)
    m = random_model(name, rng)
    H = adversarial_poses(m, rng)
    P = m.project(H)
    assert np.all(np.isfinite(P))
    assert np.max(members(m, P)) < 1e-7
    np.testing.assert_allclose(m.project(P), P, atol=1e-9)
    assert np.max(m.distance(P)) < 1e-7
    # the projection never moves a pose further than an arbitrary member of the set
    assert np.all(m.distance(H) >= -TOL)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    name=st.sampled_from(VOLUMES),
    projection=st.sampled_from(["surface", "inside", "outside"]),
)
def test_volume_projection_satisfies_and_is_idempotent(seed, name, projection):
    rng = np.random.default_rng(seed)
    m = random_model(name, rng, projection)
    H = adversarial_poses(m, rng)
    P = m.project(H)
    assert np.all(np.isfinite(P))
    # orientation is never changed by volumes
    np.testing.assert_array_equal(P[:, :3, :3], H[:, :3, :3])
    gap = inside_gap(m, P[:, :3, 3])
    # A funnel with exponent < 1 has a wall perpendicular to the axis at its neck
    # (dr/dh → ∞): a rounding error of 1e-17 m in the height becomes up to ~1e-7 m of
    # radius there, so its exactness is 1e-6 m instead of 1e-9 m.
    tol = 1e-6 if name == "CurvedFunnel" else 1e-9
    if projection == "inside":
        assert np.all(gap <= tol)
        # poses already inside are left alone
        was_in = inside_gap(m, H[:, :3, 3]) <= 0
        np.testing.assert_allclose(P[was_in], H[was_in], atol=1e-12)
    elif projection == "outside":
        assert np.all(gap >= -tol)
        was_out = inside_gap(m, H[:, :3, 3]) > 0
        np.testing.assert_allclose(P[was_out], H[was_out], atol=1e-12)
    else:
        assert np.all(np.abs(gap) <= tol)
    np.testing.assert_allclose(m.project(P), P, atol=tol)
    assert np.max(m.distance(P)) < max(1e-7, 10 * tol)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), name=st.sampled_from(SURFACES + VOLUMES))
def test_batched_equals_looped(seed, name):
    rng = np.random.default_rng(seed)
    proj = ["surface", "inside", "outside"][seed % 3]
    m = random_model(name, rng, proj)
    H = adversarial_poses(m, rng, n=8)
    batched = m.project(H)
    looped = np.stack([m.project(h) for h in H])
    np.testing.assert_allclose(batched, looped, atol=1e-12)
    np.testing.assert_allclose(m.distance(H), [m.distance(h) for h in H], atol=1e-12)
    # leading batch dimensions are preserved
    even = H[: len(H) // 2 * 2]
    np.testing.assert_allclose(
        m.project(even.reshape(2, -1, 4, 4)).reshape(-1, 4, 4), batched[: len(even)], atol=1e-12
    )


def test_points_built_on_models_have_zero_distance(rng):
    """Geometry by construction: poses generated on each model lie on it."""
    n = 50
    t = rng.uniform(-1, 1, size=n)
    anyR = se3.so3_exp(rng.normal(size=(n, 3)))
    d = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    e1, e2 = perp_basis(d)
    c = np.array([0.3, -0.2, 0.5])
    on_plane = se3.make_pose(anyR, c + t[:, None] * e1 + rng.uniform(-1, 1, (n, 1)) * e2)
    assert np.max(Plane(c, d).distance(on_plane)) < 1e-12
    on_line = se3.make_pose(anyR, c + t[:, None] * d)
    assert np.max(Line(c, d).distance(on_line)) < 1e-12
    R0 = se3.so3_exp([0.3, -0.2, 0.9])
    q0 = se3.quaternions_from_matrices(R0)
    assert np.max(Prismatic(c, d, q0).distance(se3.make_pose(R0, c + t[:, None] * d))) < 1e-12
    twist = se3.so3_exp(t[:, None] * 3 * d) @ R0
    assert np.max(Planar(c, d, q0).distance(se3.make_pose(twist, on_plane[:, :3, 3]))) < 1e-9
    phi = t * np.pi
    u = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2
    circ = c + 0.4 * u
    assert np.max(ArcCircle(c, d, 0.4).distance(se3.make_pose(anyR, circ))) < 1e-12
    F = np.stack([u, np.cross(d, u), np.broadcast_to(d, u.shape)], axis=-1)
    ax = AxialRotation(c, d, 0.4, q0)
    assert np.max(ax.distance(se3.make_pose(F @ R0, circ))) < 1e-9
    # a rotated reference pose of an axial rotation is on it, and orientation_from_pose inverts
    H_ref = se3.make_pose(R0, c + 0.4 * e1)
    ax2 = AxialRotation(c, d, 0.4, ax.orientation_from_pose(H_ref))
    assert ax2.distance(H_ref) < 1e-9
    cone = Cone(c, d, 0.3, 0.5, "surface")
    h = rng.uniform(0, 0.5, n)
    on_cone = c + h[:, None] * d + (h * np.tan(0.3))[:, None] * u
    assert np.max(cone.distance(se3.make_pose(anyR, on_cone))) < 1e-12
    for proj in ("inside", "outside"):
        assert np.max(Cone(c, d, 0.3, 0.5, proj).distance(se3.make_pose(anyR, on_cone))) < 1e-12


def test_cone_sliding_projection_keeps_height():
    """§4.3.2: a pose outside the cone is pulled in at constant axial height (sliding)."""
    cone = Cone([0, 0, 0], [1, 0, 0], np.deg2rad(20), 1.0, "inside")
    H = se3.make_pose(None, [0.5, 1.0, 0.0])
    P = cone.project(H)
    np.testing.assert_allclose(P[:3, 3], [0.5, 0.5 * np.tan(np.deg2rad(20)), 0.0], atol=1e-12)
    # behind the apex -> the apex; on the axis inside -> unchanged
    np.testing.assert_allclose(cone.project(se3.make_pose(None, [-0.3, 0.2, 0]))[:3, 3], 0)
    np.testing.assert_allclose(cone.project(se3.make_pose(None, [0.3, 0, 0]))[:3, 3], [0.3, 0, 0])


def test_degenerate_poses_on_axes_and_apexes_give_no_nan():
    H = se3.make_pose(se3.so3_exp(np.array([[np.pi, 0, 0], [0, 0, 0]])), np.zeros((2, 3)))
    models = [Cone([0, 0, 0], [0, 0, 1], 0.3, 0.5, p) for p in ("surface", "inside", "outside")] + [
        Cylinder([0, 0, 0], [0, 0, 1], 0.1, 0.5, "surface"),
        CurvedFunnel([0, 0, 0], [0, 0, 1], 0.5, 0.2, 0.0, 2.0, "outside"),
        Sphere([0, 0, 0], 0.2, "surface"),
        Box([0, 0, 0], [0.1, 0.2, 0.3], [0, 0, 0, 1], "outside"),
        ArcCircle([0, 0, 0], [1, 0, 0], 0.2),
        AxialRotation([0, 0, 0], [1, 0, 0], 0.2, [0, 0, 0, 1]),
        AxialRotation([0, 0, 0], [0, 0, 1], 0.2, [0, 0, 0, 1]),
        Planar([0, 0, 0], [1, 0, 0], [0, 0, 0, 1]),
    ]
    for m in models:
        P = m.project(H)
        assert np.all(np.isfinite(P)), m
        assert np.max(m.distance(P)) < 1e-9, m


@pytest.mark.parametrize("name", SURFACES + VOLUMES)
def test_round_trip_through_dict_reproduces_projection(name, rng):
    m = random_model(name, rng, "outside")
    H = adversarial_poses(m, rng)
    m2 = from_dict(m.to_dict())
    np.testing.assert_allclose(m2.project(H), m.project(H), atol=1e-12)
    assert m2.volume() == pytest.approx(m.volume())


def test_volume_formulas_match_numeric_integration():
    funnel = CurvedFunnel([0, 0, 0], [0, 0, 1], 0.5, 0.2, 0.05, 1.7)
    h = np.linspace(0, 0.5, 200001)
    r = 0.05 + 0.15 * (h / 0.5) ** 1.7
    assert funnel.volume() == pytest.approx(np.trapezoid(np.pi * r**2, h), rel=1e-6)
    cone = Cone([0, 0, 0], [0, 0, 1], 0.4, 0.5)
    assert cone.volume() == pytest.approx(np.trapezoid(np.pi * (h * np.tan(0.4)) ** 2, h), rel=1e-6)
    # a funnel with exponent 1 and no neck is the cone of the same mouth
    f1 = CurvedFunnel([0, 0, 0], [0, 0, 1], 0.5, 0.5 * np.tan(0.4), 0.0, 1.0)
    assert f1.volume() == pytest.approx(cone.volume())
    assert Plane().volume() == 0.0


def test_unknown_model_lists_valid_names():
    with pytest.raises(ModelError, match="unknown constraint model 'Cube'.*Plane.*Prismatic"):
        get_model_class("Cube")
    assert get_model_class("axial_rotation") is AxialRotation
    assert len(model_names()) == 11


@pytest.mark.parametrize(
    ("factory", "message"),
    [
        (lambda: Plane([0, 0, 0], [0, 0, 0]), "Plane: normal must be a non-zero vector"),
        (lambda: Line([0, 0], [1, 0, 0]), "Line: point must be 3 finite numbers"),
        (
            lambda: Line([0, 0, 0], [1, 0, 0], [1, 0]),
            r"Line: range must be \[lo, hi\] with lo <= hi",
        ),
        (lambda: Cone([0, 0, 0], [1, 0, 0], 1.6, 0.3), "Cone: aperture_angle must be < pi/2"),
        (lambda: Cone([0, 0, 0], [1, 0, 0], 0.3, -1), "Cone: length must be finite and > 0"),
        (lambda: Cylinder(projection="around"), "Cylinder: projection must be one of"),
        (lambda: Prismatic(orientation=[0, 0, 0, 0]), "Prismatic: orientation must be a non-zero"),
        (lambda: ArcCircle(radius=float("nan")), "ArcCircle: radius must be finite"),
        (
            lambda: from_dict({"model": "Line", "params": {"pointt": [0, 0, 0]}}),
            "Line: bad parameters",
        ),
    ],
)
def test_bad_parameters_raise_model_error(factory, message):
    with pytest.raises(ModelError, match=message):
        factory()
