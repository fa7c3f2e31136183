"""Parity of the single-pose fast paths with the batched reference maths of sctlearn.se3."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sctlearn import se3
from sctlearn.sct._fast import (
    euler_to_matrix,
    inv1,
    limit_velocity1,
    limit_velocity_sync1,
    matrix_to_euler,
    renormalize1,
    rot_exp,
    rot_log,
)

finite = st.floats(-3.0, 3.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)


def _pose(p, w):
    return se3.make_pose(se3.so3_exp(w), p)


@settings(max_examples=200, deadline=None)
@given(vec3)
def test_rot_exp_log_match_se3(w: np.ndarray) -> None:
    np.testing.assert_allclose(rot_exp(w), se3.so3_exp(w), atol=1e-12)
    R = se3.so3_exp(w)
    np.testing.assert_allclose(rot_exp(rot_log(R)), R, atol=1e-9)


def test_rot_log_near_pi_and_zero() -> None:
    for ang in (np.pi - 1e-7, np.pi, 1e-10, 0.0):
        w = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5]) * ang
        R = se3.so3_exp(w)
        np.testing.assert_allclose(rot_exp(rot_log(R)), R, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(vec3)
def test_euler_matches_se3(rpy: np.ndarray) -> None:
    np.testing.assert_allclose(euler_to_matrix(rpy), se3.matrices_from_euler_xyz(rpy), atol=1e-12)
    R = se3.matrices_from_euler_xyz(rpy)
    np.testing.assert_allclose(matrix_to_euler(R), se3.euler_xyz_from_matrices(R), atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(vec3, vec3, vec3, vec3, st.floats(0.0, 0.5), st.floats(0.0, 2.0))
def test_limit_velocity_matches_se3(p1, w1, p2, w2, v_max, w_max) -> None:
    A, B = _pose(p1, w1), _pose(p2, w2)
    dt = 1 / 30
    np.testing.assert_allclose(
        limit_velocity1(A, B, v_max, w_max, dt),
        se3.limit_velocity(A, B, v_max, w_max, dt),
        atol=1e-9,
    )


@settings(max_examples=100, deadline=None)
@given(vec3, vec3)
def test_inv1_matches_se3(p, w) -> None:
    H = _pose(p, w)
    np.testing.assert_allclose(inv1(H), se3.inv(H), atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(vec3, vec3, st.floats(1e-12, 1e-6))
def test_renormalize_removes_drift(p, w, eps) -> None:
    H = _pose(p, w)
    drifted = H.copy()
    drifted[:3, :3] *= 1.0 + eps
    drifted[0, 1] += eps
    out = renormalize1(drifted)
    np.testing.assert_allclose(out[:3, :3] @ out[:3, :3].T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(out[:3, :3], se3.orthonormalize(drifted[:3, :3]), atol=1e-10)
    assert renormalize1(H) is H  # exact rotations are returned untouched


@settings(max_examples=200, deadline=None)
@given(vec3, vec3, vec3, vec3, st.floats(0.01, 0.5), st.floats(0.01, 2.0))
def test_synchronized_limit_is_interpolation_with_common_fraction(
    p1, w1, p2, w2, v_max, w_max
) -> None:
    A, B = _pose(p1, w1), _pose(p2, w2)
    dt = 1 / 30
    out = limit_velocity_sync1(A, B, v_max, w_max, dt)
    dp = np.linalg.norm(A[:3, 3] - B[:3, 3])
    dth = se3.rotation_angle(A[:3, :3] @ B[:3, :3].T)
    s = min(1.0, v_max * dt / max(dp, 1e-300), w_max * dt / max(dth, 1e-300))
    np.testing.assert_allclose(out, se3.interpolate(B, A, s), atol=1e-9)
    assert np.linalg.norm(out[:3, 3] - B[:3, 3]) <= v_max * dt + 1e-12


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(vec3, vec3, vec3, vec3), min_size=1, max_size=6))
def test_batched_synchronized_limit_matches_the_single_pose_one(pairs) -> None:
    """se3.limit_velocity(synchronized=True) on a batch == limit_velocity_sync1 per pose."""
    A = np.stack([_pose(p1, w1) for p1, w1, _, _ in pairs])
    B = np.stack([_pose(p2, w2) for _, _, p2, w2 in pairs])
    batched = se3.limit_velocity(A, B, 0.1, 0.5, 1 / 30, synchronized=True)
    looped = np.stack(
        [limit_velocity_sync1(a, b, 0.1, 0.5, 1 / 30) for a, b in zip(A, B, strict=True)]
    )
    np.testing.assert_allclose(batched, looped, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(vec3, vec3, st.floats(0.0, 1e-6)), min_size=1, max_size=6))
def test_batched_renormalize_matches_the_single_pose_one(items) -> None:
    H = np.stack([_pose(p, w) for p, w, _ in items])
    for k, (_, _, eps) in enumerate(items):
        H[k, :3, :3] *= 1.0 + eps
    looped = np.stack([renormalize1(h) for h in H])
    np.testing.assert_allclose(se3.renormalize(H), looped, atol=1e-15)
