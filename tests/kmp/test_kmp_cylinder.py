"""Generalized cylinder (§7.3.1), λ_IM (eq. 7.9) and meshes: geometry by construction."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from kmp_data import synthetic_demos

from sctlearn.errors import DataError, ModelError
from sctlearn.kmp import KMP
from sctlearn.kmp.cylinder import GeneralizedCylinder, closest_point_on_ellipse


@pytest.fixture
def straight():
    """A straight directrix along x with a diagonal covariance (std 1 cm in y, 2 cm in z)."""
    s = np.linspace(0, 1, 50)
    mu = np.column_stack([0.5 * s, np.zeros(50), np.zeros(50)])
    sigma = np.tile(np.diag([1e-4, 1e-4, 4e-4]), (50, 1, 1))
    return KMP().fit_reference(s, mu, sigma)


@pytest.fixture(scope="module")
def curved():
    """A KMP of the synthetic curved demos (fitted once: the tests only read it)."""
    return KMP().fit(*synthetic_demos(np.random.default_rng(7)))


def test_ellipse_of_a_straight_directrix(straight):
    gc = GeneralizedCylinder(straight, std_threshold=2.0)
    i = 100
    np.testing.assert_allclose(np.abs(gc.tangents[i]), [1, 0, 0], atol=1e-9)
    cov = straight.predict_cov([gc.s[i]])[0]
    expect = 2.0 * np.sqrt(np.sort([cov[1, 1], cov[2, 2]]))
    np.testing.assert_allclose(np.sort(gc.semi_axes[i]), expect, rtol=1e-9)


def test_projection_by_construction(curved, rng):
    gc = GeneralizedCylinder(curved, std_threshold=3.0)
    i = rng.integers(10, 190, 200)
    ang = rng.uniform(0, 2 * np.pi, 200)
    # points on the ellipse surface, shifted a little along the directrix
    y = np.stack([np.cos(ang), np.sin(ang)], 1) * gc.semi_axes[i]
    on = gc.centers[i] + np.einsum("bk,bkd->bd", y, gc.axes[i])
    inside = gc.centers[i] + 0.5 * (on - gc.centers[i])
    outside = gc.centers[i] + 3.0 * (on - gc.centers[i])
    # a point inside is left alone, a projected point is inside, projecting twice is a no-op
    np.testing.assert_allclose(gc.project_positions(inside), inside, atol=1e-12)
    proj = gc.project_positions(outside)
    assert np.all(gc.contains(proj, tol=1e-9))
    np.testing.assert_allclose(gc.project_positions(proj), proj, atol=1e-9)
    assert np.all(np.linalg.norm(proj - outside, axis=1) > 0)
    # projected points lie on the surface, or inside when their closest directrix sample
    # changed on the way (then the ellipse of the new sample holds them)
    m = gc.normalized_radius(proj)
    assert np.all(m <= 1.0 + 1e-9)
    assert np.mean(np.abs(m - 1.0) < 1e-6) > 0.9


def test_closest_point_on_ellipse_against_brute_force(rng):
    a = rng.uniform(0.01, 0.1, (300, 2))
    a[:20, 1] = a[:20, 0] * 1e-3  # nearly degenerate ellipses
    y = rng.normal(0, 0.2, (300, 2)) + np.sign(rng.normal(size=(300, 2))) * a
    out = ((y / a) ** 2).sum(1) > 1
    x = closest_point_on_ellipse(y[out], a[out])
    np.testing.assert_allclose(((x / a[out]) ** 2).sum(1), 1.0, atol=1e-9)
    th = np.linspace(0, 2 * np.pi, 20001)
    for k in np.flatnonzero(out)[:60]:
        pts = np.stack([a[k, 0] * np.cos(th), a[k, 1] * np.sin(th)], 1)
        best = np.linalg.norm(pts - y[k], axis=1).min()
        got = np.linalg.norm(x[list(np.flatnonzero(out)).index(k)] - y[k])
        assert got <= best + 1e-7  # the sampled ellipse has 1e-5 rad steps


def test_batched_equals_looped(curved, rng):
    gc = GeneralizedCylinder(curved, std_threshold=2.0)
    p = gc.centers[rng.integers(0, 201, 50)] + rng.normal(0, 0.03, (50, 3))
    u = rng.normal(size=(50, 3))
    batch = gc.project_positions(p)
    lam = gc.input_scaling(p, u)
    for k in range(50):
        np.testing.assert_allclose(gc.project_positions(p[k : k + 1])[0], batch[k], atol=1e-15)
        assert gc.input_scaling(p[k : k + 1], u[k : k + 1])[0] == lam[k]
    poses = np.tile(np.eye(4), (50, 1, 1))
    poses[:, :3, 3] = p
    out = gc.project(poses)
    np.testing.assert_allclose(out[:, :3, 3], batch, atol=1e-15)
    np.testing.assert_array_equal(out[:, :3, :3], poses[:, :3, :3])


def test_caps_bound_the_ends(straight):
    gc = GeneralizedCylinder(straight, std_threshold=2.0)
    r = gc.semi_axes[0].max()
    far_behind = np.array([[-1.0, 0.0, 0.0]])
    c0, c1 = gc.centers[0], gc.centers[-1]
    got = gc.project_positions(far_behind)[0]
    np.testing.assert_allclose(np.linalg.norm(got - c0), r, rtol=1e-9)
    np.testing.assert_allclose(got[1:], 0.0, atol=1e-9)
    beyond = np.array([[2.0, 0.0, 0.0]])
    got = gc.project_positions(beyond)[0]
    np.testing.assert_allclose(np.linalg.norm(got - c1), gc.semi_axes[-1].max(), rtol=1e-9)
    assert got[0] > c1[0]
    no_caps = GeneralizedCylinder(straight, std_threshold=2.0, caps=False)
    np.testing.assert_allclose(no_caps.project_positions(beyond), beyond, atol=1e-9)
    # along the directrix the motion is free
    mid = np.array([[0.25, 0.0, 0.0], [0.3, 0.001, -0.002]])
    np.testing.assert_allclose(gc.project_positions(mid), mid, atol=1e-12)


def test_input_scaling_eq_7_9(straight):
    gc = GeneralizedCylinder(straight, std_threshold=2.0, lambda_min=0.2)
    i = 100
    a_y = gc.semi_axes[i][np.argmax(np.abs(gc.axes[i][:, 1]))]  # semi-axis along y
    c = gc.centers[i]
    p = np.array([c, c + [0, 0.5 * a_y, 0], c + [0, a_y, 0], c + [0, 2 * a_y, 0]])
    away = np.tile([0.0, 1.0, 0.0], (4, 1))
    lam = gc.input_scaling(p, away)
    # on the directrix 1, half way (1 − 0.2)·0.5 + 0.2, on and beyond the surface λ_min
    np.testing.assert_allclose(lam[1:], [0.6, 0.2, 0.2], atol=1e-9)
    assert lam[0] == 1.0  # no offset: nothing is "away"
    towards = -away
    np.testing.assert_allclose(gc.input_scaling(p, towards), 1.0)
    scaled = gc.scale_commands(p[1:2], [[0.3, 1.0, 0.0]])
    np.testing.assert_allclose(scaled, [[0.3, 0.6, 0.0]], atol=1e-9)  # u∥ untouched


@pytest.mark.parametrize("ext", ["glb", "ply", "stl"])
def test_mesh_export(curved, tmp_path, ext):
    gc = GeneralizedCylinder(curved, std_threshold=3.0, n_samples=60)
    m = gc.mesh(n_ring=24)
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    # the mesh approximates the cylinder: its volume is that of the ellipse areas along Γ
    area = np.pi * gc.semi_axes.prod(1)
    length = np.linalg.norm(np.diff(gc.centers, axis=0), axis=1)
    approx = float((0.5 * (area[1:] + area[:-1]) * length).sum())
    assert 0.9 * approx < m.volume < 1.05 * approx  # polygon rings are slightly smaller
    path = tmp_path / f"gc.{ext}"
    gc.export_mesh(str(path), n_ring=24)
    back = trimesh.load(str(path), force="mesh")
    assert len(back.faces) == len(m.faces)
    with pytest.raises(ModelError, match="mesh format"):
        gc.export_mesh(str(tmp_path / "gc.obj"))


def test_bad_inputs(curved, corr_ref):
    with pytest.raises(ModelError, match="std_threshold must be positive"):
        GeneralizedCylinder(curved, std_threshold=0)
    s, mu, sigma = corr_ref
    two = KMP().fit_reference(s, mu[:, :2], sigma[:, :2, :2])
    with pytest.raises(ModelError, match="3-D positions"):
        GeneralizedCylinder(two)
    gc = GeneralizedCylinder(curved)
    with pytest.raises(DataError, match="NaN"):
        gc.project_positions([[np.nan, 0, 0]])
    with pytest.raises(DataError, match="expected positions"):
        gc.project_positions(np.zeros((3, 2)))


def test_update_follows_an_adaptation(curved):
    gc = GeneralizedCylinder(curved, std_threshold=3.0)
    adapted = curved.copy().add_actions([0.5], [[0.0, 0.0, 1e4]])
    before = gc.centers.copy()
    gc.update(adapted)
    moved = np.linalg.norm(gc.centers - before, axis=1)
    assert moved[100] > 1e-3 and moved[0] < 0.1 * moved[100]


def test_cost_eq_6_3(straight):
    """Distance, volume and the eq. 6.3 cost, by construction on the straight directrix."""
    gc = GeneralizedCylinder(straight, std_threshold=2.0, caps=False)
    c = gc.centers[100]
    a_y = gc.semi_axes[100][np.argmax(np.abs(gc.axes[100][:, 1]))]
    p = np.array([c, c + [0, 2 * a_y, 0]])
    np.testing.assert_allclose(gc.distance(p), [0.0, a_y], rtol=1e-9, atol=1e-12)
    length = np.linalg.norm(gc.centers[-1] - gc.centers[0])
    area = np.pi * gc.semi_axes.prod(1)
    assert gc.volume() == pytest.approx(area.mean() * length, rel=0.02)
    assert gc.cost(p, beta=0.4) == pytest.approx(0.5 * a_y + 0.4 * gc.volume(), rel=1e-9)
