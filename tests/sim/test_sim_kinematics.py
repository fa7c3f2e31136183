"""Kinematics, interpolator and boundary tests of the simulated EDAN."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sctlearn import se3
from sctlearn.errors import ArgumentError, WorldError
from sctlearn.sim import robot
from sctlearn.sim.boundaries import Boundaries, Boundary, boundaries_from_yaml
from sctlearn.sim.interpolator import FrameInterpolator


def test_fk_home_is_in_front_of_the_mount():
    H = robot.forward_kinematics(robot.HOME_Q)
    assert H[0, 3] > robot.MOUNT_XYZ[0] + 0.3  # in front of the mount
    # tool z axis points forward (hand approaches objects in front of the user)
    np.testing.assert_allclose(H[:3, 2], [1, 0, 0], atol=1e-3)


def test_fk_zero_config_is_straight_up():
    H = robot.forward_kinematics(np.zeros(8))
    reach = robot.DH_D.sum() + robot.HAND_OFFSET
    np.testing.assert_allclose(H[:3, 3], robot.MOUNT_XYZ + [0, 0, reach], atol=1e-12)


def test_jacobian_matches_finite_differences(rng):
    q = rng.uniform(-1, 1, (5, 8))
    J = robot.jacobian(q)
    eps = 1e-6
    H0 = robot.forward_kinematics(q)
    for i in range(8):
        dq = np.zeros(8)
        dq[i] = eps
        H1 = robot.forward_kinematics(q + dq)
        dp = (H1[:, :3, 3] - H0[:, :3, 3]) / eps
        dw = se3.so3_log(H1[:, :3, :3] @ np.swapaxes(H0[:, :3, :3], -1, -2)) / eps
        np.testing.assert_allclose(J[:, :3, i], dp, atol=1e-5)
        np.testing.assert_allclose(J[:, 3:, i], dw, atol=1e-5)


def test_batched_fk_equals_looped(rng):
    q = rng.uniform(-2, 2, (7, 8))
    batched = robot.forward_kinematics(q)
    for k in range(7):
        np.testing.assert_allclose(batched[k], robot.forward_kinematics(q[k]), atol=1e-14)


def test_controller_tracks_a_line_and_respects_joint_limits():
    c = robot.WholeBodyController()
    R = c.ee2world()[:3, :3]
    p0 = c.ee2world()[:3, 3]
    goal = np.array([0.7, -0.3, 0.6])
    for s in np.linspace(0, 1, 200):
        H = se3.make_pose(R, p0 + s * (goal - p0))
        ee = c.track(H, 1 / 30)
        assert np.all(np.abs(c.q) <= robot.JOINT_LIMITS + 1e-12)
    assert se3.translation_distance(ee, H) < 2e-3


def test_wheelchair_backs_off_when_target_too_close():
    c = robot.WholeBodyController()
    R = c.ee2world()[:3, :3]
    p0 = c.ee2world()[:3, 3]
    goal = np.array([0.3, -0.35, 0.6])  # about 0.1 m from the arm base: inside the band
    for s in np.linspace(0, 1, 300):
        c.track(se3.make_pose(R, p0 + s * (goal - p0)), 1 / 30)
    assert c.chair[0] < -0.1  # the wheelchair drove backwards
    assert abs(c.chair_velocity[0]) <= c.v_chair


def _speeds(seq):
    v = np.linalg.norm(np.diff(seq[:, :3, 3], axis=0), axis=1) * 1000.0
    w = se3.rotation_angle(seq[1:, :3, :3] @ np.swapaxes(seq[:-1, :3, :3], -1, -2)) * 1000.0
    return v, w


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.02, 0.3), st.floats(0.1, 1.0))
def test_interpolator_never_exceeds_limits(seed, v_max, w_max):
    rng = np.random.default_rng(seed)
    fi = FrameInterpolator(np.eye(4), v_max, w_max)
    out = [fi.output]
    prev_lin = fi.linear
    T = np.eye(4)
    for k in range(60):
        if k % 7 == 0:  # jumping targets, including near-π rotations
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            T = se3.make_pose(se3.so3_exp(axis * rng.uniform(0, np.pi - 1e-3)), rng.normal(size=3))
        lin, frame = fi.period(T)
        out.append(frame)
        v_l, w_l = _speeds(np.concatenate([prev_lin[None], lin]))
        prev_lin = lin[-1]
        assert v_l.max() <= v_max * (1 + 1e-9) + 1e-12
        assert w_l.max() <= w_max * (1 + 1e-6) + 1e-9
    seq = np.concatenate([out[0][None]] + out[1:])
    v, w = _speeds(seq)
    assert v.max() <= v_max * (1 + 1e-6)
    assert w.max() <= w_max * (1 + 1e-3)


def test_interpolator_reaches_target_and_uses_sct_period():
    fi = FrameInterpolator(np.eye(4), 0.1, 0.5)
    T = se3.make_pose(np.eye(3), [0.001, 0, 0])  # tiny step: T_q = T_s
    lin, frame = fi.period(T, n=33)
    # the linear part is spread over T_s = 1/30 s, so it reaches the target at sample ~33
    assert lin[15, 0, 3] < 0.001
    np.testing.assert_allclose(lin[-1, :3, 3], [0.001 * min(1, 33 / (1000 / 30)), 0, 0])
    for _ in range(30):
        _, frame = fi.period(T)
    assert se3.dist(frame[-1], T) < 1e-9


def test_interpolator_rejects_bad_limits():
    with pytest.raises(ArgumentError, match="velocity limits"):
        FrameInterpolator(np.eye(4), 0.0, 0.5)


def test_boundaries_project_out_and_signed_distance(rng):
    b = Boundaries(
        [
            Boundary("sphere", np.array([0.0, 0, 1.2]), 0.2),
            Boundary("cylinder", np.array([0.0, 0, 0]), 0.3, np.array([0.0, 1.0])),
            Boundary("plane", np.array([0.0, 0, -0.05]), normal=np.array([0.0, 0, 1])),
        ]
    )
    p = rng.uniform(-0.6, 0.6, (500, 3)) + [0, 0, 0.7]
    q = b.project_out(p)
    assert np.all(b.signed_distance(q) >= -1e-9)
    outside = b.signed_distance(p) >= 0
    np.testing.assert_allclose(q[outside], p[outside])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_velocity_integration_never_crosses_boundaries(seed):
    """Eq. 3.8: pushing straight at (and past) the zones never ends inside them."""
    rng = np.random.default_rng(seed)
    b = boundaries_from_yaml(
        [
            {"type": "cylinder", "center": [0, 0], "radius": 0.32, "z": [0, 1.0]},
            {"type": "sphere", "center": [0.05, 0, 1.2], "radius": 0.18},
        ]
    )
    x = np.array([0.6, rng.uniform(-0.3, 0.3), rng.uniform(0.3, 1.3)])
    for _ in range(300):
        target = np.array([0.0, 0.0, rng.uniform(0.2, 1.3)])
        v = 0.1 * (target - x) / np.linalg.norm(target - x) + rng.normal(0, 0.02, 3)
        x, v_eff = b.integrate_velocity(x, v, 1 / 30)
        assert float(b.signed_distance(x)) >= -1e-9


def test_velocity_integration_stops_only_the_normal_component():
    b = boundaries_from_yaml([{"type": "plane", "point": [0, 0, 0.5], "normal": [0, 0, 1]}])
    x = np.array([0.0, 0.0, 0.5])
    x2, v = b.integrate_velocity(x, np.array([0.1, 0.0, -0.1]), 0.1)
    np.testing.assert_allclose(v, [0.1, 0, 0])
    np.testing.assert_allclose(x2, [0.01, 0, 0.5])


def test_bad_boundary_type_names_the_entry():
    with pytest.raises(WorldError, match=r"boundaries\[0\].*unknown boundary type 'cube'"):
        boundaries_from_yaml([{"type": "cube"}])


def test_fast_rotation_maps_match_se3(rng):
    from sctlearn._rotations import rot_exp, rot_log, rot_log1

    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.r_[
        rng.uniform(0, np.pi, 190),
        [0.0, 1e-9, 1e-5, np.pi - 1e-4, np.pi - 1e-7, np.pi, 3.0, 1e-3, 2.5, 0.1],
    ]
    w = axes * angles[:, None]
    R = se3.so3_exp(w)
    np.testing.assert_allclose(rot_exp(w), R, atol=1e-12)
    ref = se3.so3_log(R)
    batched = rot_log(R)
    for k in range(len(w)):
        one = rot_log1(R[k])
        # near π the vector and its negation describe the same rotation
        np.testing.assert_allclose(rot_exp(one), R[k], atol=1e-7)
        if angles[k] < np.pi - 1e-3:
            np.testing.assert_allclose(one, ref[k], atol=1e-9)
    np.testing.assert_allclose(rot_exp(batched), R, atol=1e-7)


def test_fast_single_configuration_kinematics_match_batched(rng):
    for q in rng.uniform(-2.5, 2.5, (20, 8)):
        F = robot.chain_transforms1(q)
        np.testing.assert_allclose(F, robot.chain_transforms(q), atol=1e-13)
        for idx in (9, robot.ELBOW_INDEX):
            np.testing.assert_allclose(
                robot.jacobian1(F, idx), robot.jacobian(q, point_index=idx), atol=1e-13
            )
        J, Je = robot.jacobians1(F)
        np.testing.assert_array_equal(J, robot.jacobian1(F))
        np.testing.assert_array_equal(Je, robot.jacobian1(F, robot.ELBOW_INDEX)[:3])


def test_controller_caches_follow_joint_and_chair_changes():
    ctrl = robot.WholeBodyController(q=robot.HOME_Q.copy())
    F0 = ctrl._frames()
    ctrl.q[2] += 0.3  # an in-place change must not reuse stale kinematics
    np.testing.assert_allclose(ctrl._frames(), robot.chain_transforms1(ctrl.q), atol=0)
    assert not np.allclose(F0[9], ctrl._frames()[9])
    ctrl.chair[:] = (0.4, -0.2, 0.7)
    np.testing.assert_allclose(ctrl.chair2world(), robot.chair_pose(0.4, -0.2, 0.7), atol=0)
    np.testing.assert_allclose(
        ctrl.ee2world(), robot.chair_pose(0.4, -0.2, 0.7) @ robot.forward_kinematics(ctrl.q)
    )
    target = ctrl.ee2world()
    target[:3, 3] += [0.01, 0.0, -0.01]
    reached = ctrl.track(target, 0.001)
    np.testing.assert_allclose(reached, ctrl.chair2world() @ robot.forward_kinematics(ctrl.q))
