"""Property and regression tests of sctlearn.se3 (batched pose maths)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sctlearn import se3
from sctlearn.errors import DataError

# Tight tolerances: these are exact identities up to float64 round-off.
ATOL = 1e-9

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
vec3 = arrays(np.float64, (3,), elements=finite)
quat = arrays(np.float64, (4,), elements=st.floats(-1, 1)).filter(
    lambda q: np.linalg.norm(q) > 1e-3
)
# rotation vectors including angles up to (and adversarially near) π
angle = st.one_of(st.floats(0, np.pi), st.just(np.pi), st.floats(np.pi - 1e-6, np.pi), st.just(0.0))
unit = vec3.filter(lambda v: np.linalg.norm(v) > 1e-3).map(lambda v: v / np.linalg.norm(v))


@st.composite
def rotvecs(draw):
    return draw(unit) * draw(angle)


@st.composite
def poses(draw):
    return se3.make_pose(se3.so3_exp(draw(rotvecs())), draw(vec3))


@st.composite
def pose_batches(draw, n=st.integers(1, 6)):
    k = draw(n)
    return np.stack([draw(poses()) for _ in range(k)])


def is_rotation(R, atol=1e-9):
    I = np.eye(3)
    return np.allclose(np.swapaxes(R, -1, -2) @ R, I, atol=atol) and np.allclose(
        np.linalg.det(R), 1.0, atol=atol
    )


@given(vec3, quat)
def test_pq_roundtrip(p, q):
    H = se3.poses_from_pq(p, q)
    p2, q2 = se3.pq_from_poses(H)
    qn = q / np.linalg.norm(q)
    assert np.allclose(p2, p, atol=ATOL)
    # q and -q are the same rotation
    assert min(np.abs(q2 - qn).max(), np.abs(q2 + qn).max()) < 1e-9
    assert q2[3] >= 0


@given(pose_batches())
def test_inverse_and_compose(H):
    I = se3.compose(H, se3.inv(H))
    assert np.allclose(I, np.eye(4), atol=1e-9)
    assert np.allclose(se3.inv(se3.inv(H)), H, atol=1e-9)


@given(poses(), poses(), poses())
def test_compose_reads_in_order(A2B, B2C, C2D):
    assert np.allclose(se3.compose(A2B, B2C, C2D), C2D @ B2C @ A2B, atol=1e-9)
    p = np.array([0.1, -0.2, 0.3])
    direct = se3.transform_points(se3.compose(A2B, B2C), p)
    chained = se3.transform_points(B2C, se3.transform_points(A2B, p))
    assert np.allclose(direct, chained, atol=1e-9)


@given(rotvecs())
def test_so3_exp_log(w):
    R = se3.so3_exp(w)
    assert is_rotation(R)
    w2 = se3.so3_log(R)
    theta = np.linalg.norm(w)
    assert np.isclose(np.linalg.norm(w2), theta, atol=1e-7)
    # at exactly π the axis sign is ambiguous; the rotation must still agree
    assert np.allclose(se3.so3_exp(w2), R, atol=1e-9)
    assert np.isclose(se3.rotation_angle(R), theta, atol=1e-7)


@given(pose_batches())
def test_se3_exp_log(H):
    xi = se3.se3_log(H)
    assert xi.shape == (H.shape[0], 6)
    assert np.allclose(se3.se3_exp(xi), H, atol=1e-7)


def test_se3_exp_known_screw():
    # rotate π/2 about z while translating along z: a screw with pitch
    xi = np.array([0.0, 0.0, 0.5, 0.0, 0.0, np.pi / 2])
    H = se3.se3_exp(xi)
    assert np.allclose(H[:3, 3], [0, 0, 0.5], atol=1e-12)
    assert np.allclose(H[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)


@given(pose_batches())
def test_batched_equals_looped(H):
    G = se3.inv(H)[::-1].copy()
    batched = se3.dist(H, G)
    looped = np.array([se3.dist(a, b) for a, b in zip(H, G, strict=True)])
    assert np.allclose(batched, looped, atol=1e-12)
    assert np.allclose(se3.se3_log(H), [se3.se3_log(h) for h in H], atol=1e-12)
    assert np.allclose(se3.rotation_angle(H), [se3.rotation_angle(h) for h in H], atol=1e-12)


@given(poses(), poses())
def test_dist_is_a_metric_like(HA, HB):
    d = se3.dist(HA, HB)
    assert d >= 0
    assert np.isclose(d, se3.dist(HB, HA), atol=1e-9)
    assert np.isclose(se3.dist(HA, HA), 0.0, atol=1e-7)


def test_dist_eq_6_1_value():
    HA = se3.make_pose(se3.so3_exp([0, 0, 0.5]), [0.3, 0.4, 0.0])
    HB = np.eye(4)
    assert np.isclose(se3.dist(HA, HB), 0.5 + 0.2 * 0.5)
    assert np.isclose(se3.dist(HA, HB, alpha=1.0), 1.0)


@given(poses(), poses(), st.floats(0, 1))
def test_interpolate(HA, HB, s):
    H0 = se3.interpolate(HA, HB, 0.0)
    H1 = se3.interpolate(HA, HB, 1.0)
    assert np.allclose(H0, HA, atol=1e-9)
    assert np.allclose(H1, HB, atol=1e-7)
    Hs = se3.interpolate(HA, HB, s)
    assert is_rotation(Hs[:3, :3])
    # the geodesic: angles add up (shorter arc)
    total = se3.rotation_angle(HB[:3, :3] @ HA[:3, :3].T)
    a = se3.rotation_angle(Hs[:3, :3] @ HA[:3, :3].T)
    assert np.isclose(a, s * total, atol=1e-6)
    assert np.allclose(Hs[:3, 3], (1 - s) * HA[:3, 3] + s * HB[:3, 3], atol=1e-9)


@given(arrays(np.float64, (3,), elements=st.floats(-3, 3)))
def test_euler_roundtrip(rpy):
    R = se3.matrices_from_euler_xyz(rpy)
    rpy2 = se3.euler_xyz_from_matrices(R)
    assert np.allclose(se3.matrices_from_euler_xyz(rpy2), R, atol=1e-9)
    assert -np.pi / 2 - 1e-12 <= rpy2[1] <= np.pi / 2 + 1e-12


def test_euler_extrinsic_xyz_order():
    roll, pitch, yaw = 0.3, -0.2, 1.1
    Rx = se3.so3_exp([roll, 0, 0])
    Ry = se3.so3_exp([0, pitch, 0])
    Rz = se3.so3_exp([0, 0, yaw])
    assert np.allclose(se3.matrices_from_euler_xyz([roll, pitch, yaw]), Rz @ Ry @ Rx)


def test_euler_gimbal_lock():
    for pitch in (np.pi / 2, -np.pi / 2):
        R = se3.matrices_from_euler_xyz([0.4, pitch, 0.9])
        rpy = se3.euler_xyz_from_matrices(R)
        assert rpy[0] == 0.0
        assert np.allclose(se3.matrices_from_euler_xyz(rpy), R, atol=1e-9)


@settings(max_examples=200)
@given(
    poses(),
    poses(),
    st.floats(0.0, 1.0),
    st.floats(0.0, 2.0),
    st.floats(1e-3, 0.1),
)
def test_limit_velocity(H_new, H_prev, v_max, w_max, dt):
    H = se3.limit_velocity(H_new, H_prev, v_max, w_max, dt)
    assert is_rotation(H[:3, :3])
    dp = np.linalg.norm(H[:3, 3] - H_prev[:3, 3])
    dr = se3.rotation_angle(H[:3, :3] @ H_prev[:3, :3].T)
    assert dp <= v_max * dt + 1e-9
    assert dr <= w_max * dt + 1e-7
    # stays on the segment / geodesic from H_prev towards H_new
    d_new = H_new[:3, 3] - H_prev[:3, 3]
    if np.linalg.norm(d_new) > 1e-9 and dp > 1e-9:
        cos = np.dot(H[:3, 3] - H_prev[:3, 3], d_new) / (dp * np.linalg.norm(d_new))
        assert cos > 1 - 1e-6


@given(pose_batches(), st.floats(0.01, 1.0))
def test_limit_velocity_identity_within_limits(H_prev, scale):
    # a small displacement well inside the limits is left exactly as proposed
    xi = np.tile([0.001, -0.002, 0.001, 0.01, 0.0, -0.01], (H_prev.shape[0], 1)) * scale
    H_new = se3.compose(se3.se3_exp(xi), H_prev)
    H = se3.limit_velocity(H_new, H_prev, v_max=0.1, w_max=0.5, dt=0.1)
    assert np.array_equal(H[..., :3, 3], H_new[..., :3, 3])
    assert np.allclose(H, H_new, atol=1e-15)


def test_limit_velocity_batched_equals_looped(rng):
    n = 50
    A = se3.make_pose(se3.so3_exp(rng.normal(size=(n, 3))), rng.normal(size=(n, 3)))
    B = se3.make_pose(se3.so3_exp(rng.normal(size=(n, 3))), rng.normal(size=(n, 3)))
    batched = se3.limit_velocity(A, B, 0.1, 0.5, 0.033)
    looped = np.stack(
        [se3.limit_velocity(a, b, 0.1, 0.5, 0.033) for a, b in zip(A, B, strict=True)]
    )
    assert np.allclose(batched, looped, atol=1e-12)


def test_limit_velocity_rejects_negative():
    with pytest.raises(DataError, match="non-negative"):
        se3.limit_velocity(np.eye(4), np.eye(4), -1.0, 0.5, 0.01)


def test_check_poses_errors():
    with pytest.raises(DataError, match=r"expected shape \(\.\.\., 4, 4\)"):
        se3.check_poses(np.zeros((3, 3)))
    with pytest.raises(DataError, match=r"expected shape \(N, 4, 4\)"):
        se3.check_poses(np.eye(4), batch=True)
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(DataError, match="NaN"):
        se3.check_poses(bad, "ee poses")


def test_zero_quaternion_rejected():
    with pytest.raises(DataError, match="zero-norm"):
        se3.matrices_from_quaternions([0, 0, 0, 0])


def test_rotation_angle_near_pi_is_accurate():
    for eps in (0.0, 1e-9, 1e-6, 1e-4):
        R = se3.so3_exp([0.0, np.pi - eps, 0.0])
        assert np.isclose(se3.rotation_angle(R), np.pi - eps, atol=1e-8)


@given(arrays(np.float64, (3, 3), elements=st.floats(-1, 1)))
def test_orthonormalize(M):
    if abs(np.linalg.det(M)) < 1e-3:
        return
    R = se3.orthonormalize(M)
    assert is_rotation(R, atol=1e-8)


@given(pose_batches(), pose_batches())
def test_relative_angle_matches_log(HA, HB):
    n = min(len(HA), len(HB))
    A, B = HA[:n], HB[:n]
    R_rel = A[:, :3, :3] @ np.swapaxes(B[:, :3, :3], -1, -2)
    ref = np.linalg.norm(se3.so3_log(R_rel), axis=-1)
    assert np.allclose(se3.relative_angle(A, B), ref, atol=1e-7)
    assert np.allclose(se3.rotation_angle(R_rel), ref, atol=1e-7)


# ------------------------------------------------------------------ one set of rotation maps
# se3 holds the maps (numpy), with a scalar path for one rotation (sctlearn._rotations.rot_log1).
# Parity between them, and with scipy's quaternion-based conversion as an independent oracle,
# near 0, in the bulk, across the near-π branch switch (cos θ = −0.9) and at π.
PARITY_ANGLES = [0.0, 1e-12, 1e-7, 1e-6, 1e-3, 0.5, 2.0, 2.69, 2.70, np.pi - 1e-3]
PARITY_ANGLES += [np.pi - 1e-6, np.pi - 1e-9, np.pi]


@pytest.mark.parametrize("theta", PARITY_ANGLES)
def test_so3_log_single_pose_fast_path_parity(theta, rng):
    from scipy.spatial.transform import Rotation

    from sctlearn._rotations import rot_log1

    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    axes[:3] = np.eye(3)  # axis-aligned: B has a zero diagonal entry elsewhere
    R = Rotation.from_rotvec(axes * theta).as_matrix()
    batched = se3.so3_log(R)
    single = np.stack([rot_log1(r) for r in R])
    oracle = Rotation.from_matrix(R).as_rotvec()
    if theta >= np.pi - 1e-9:  # the axis sign is arbitrary at π: compare up to sign
        single = np.where((single * batched).sum(-1, keepdims=True) < 0, -single, single)
        oracle = np.where((oracle * batched).sum(-1, keepdims=True) < 0, -oracle, oracle)
    np.testing.assert_allclose(single, batched, atol=1e-12, rtol=0)
    np.testing.assert_allclose(batched, oracle, atol=1e-12, rtol=0)
    np.testing.assert_allclose(se3.so3_exp(batched), R, atol=1e-12, rtol=0)
    np.testing.assert_allclose(se3.so3_exp(axes * theta), R, atol=1e-12, rtol=0)
    # one vector takes the scalar path: the same numbers as the batch, to the last bit
    one_exp = np.stack([se3.so3_exp(w) for w in axes * theta])
    np.testing.assert_array_equal(one_exp, se3.so3_exp(axes * theta))


def test_euler_matches_scipy(rng):
    from scipy.spatial.transform import Rotation

    rpy = rng.uniform(-np.pi, np.pi, (500, 3))
    expected = Rotation.from_euler("xyz", rpy).as_matrix()
    np.testing.assert_allclose(se3.matrices_from_euler_xyz(rpy), expected, atol=1e-12, rtol=0)


# ------------------------------------------------------------------ rigidity check
def test_check_poses_rigidity_raise_and_warn(rng):
    import warnings

    from sctlearn.errors import DataWarning

    H = se3.make_pose(se3.so3_exp(rng.normal(size=(5, 3))), rng.normal(size=(5, 3)))
    assert se3.check_poses(H, "H", rigid=True) is not None  # rigid: accepted silently
    bad = H.copy()
    bad[3, :3, :3] *= 1.01  # scaled by 1 %
    with pytest.raises(DataError, match=r"^H: not a rigid transform at index 3: .*1 of 5 bad"):
        se3.check_poses(bad, "H", rigid=True)
    with pytest.warns(DataWarning, match="not a rigid transform at index 3"):
        out = se3.check_poses(bad, "H", rigid=True, on_error="warn")
    np.testing.assert_array_equal(out, bad)
    mirrored = H[0].copy()
    mirrored[:3, 0] *= -1.0  # orthonormal but det = -1
    with pytest.raises(DataError, match=r"det R = -1"):
        se3.check_poses(mirrored, "ee", rigid=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        se3.check_poses(bad, "H")  # rigid=False (default): no check, as before
        se3.check_poses(H + 1e-9, "H", rigid=True)  # within the 1e-6 tolerance
    with pytest.raises(DataError, match="on_error must be"):
        se3.check_poses(H, rigid=True, on_error="ignore")


def test_world_warning_is_a_sctlearn_warning():
    from sctlearn.errors import SctlearnWarning, WorldWarning

    assert issubclass(WorldWarning, SctlearnWarning)
