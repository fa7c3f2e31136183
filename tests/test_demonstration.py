"""Tests of the Demonstration data model."""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.errors import DataError, DataWarning, FrameError
from sctlearn.io import Demonstration, clean_samples


def make_demo(rng, n=50):
    t = np.linspace(0.0, 2.0, n)
    p = np.stack([t, 0.5 * t, np.zeros(n)], axis=1)
    R = se3.so3_exp(np.outer(t, [0, 0, 0.3]))
    obj = se3.make_pose(se3.so3_exp([0, 0, np.pi / 2]), [1.0, 0.0, 0.5])
    wrench = np.tile([1.0, 0.0, 0.0, 0.0, 0.0, 0.2], (n, 1))
    return Demonstration(
        t=t,
        poses=se3.make_pose(R, p),
        wrench=wrench,
        gripper=np.linspace(0.08, 0.0, n),
        triggers=[0.5, 1.5],
        objects={"drawer": obj},
    )


def test_object_frame_roundtrip(rng):
    demo = make_demo(rng)
    local = demo.to_object_frame("drawer")
    assert local.frame == "drawer"
    # ee2obj composed with obj2world gives back ee2world
    back = se3.compose(local.poses, demo.objects["drawer"])
    assert np.allclose(back, demo.poses, atol=1e-12)
    # the object sits at the origin of its own frame
    assert np.allclose(local.objects["drawer"], np.eye(4), atol=1e-12)
    # the world x-force points along the object's -y axis (object yawed by +90°)
    assert np.allclose(local.wrench[0, :3], [0.0, -1.0, 0.0], atol=1e-12)
    assert np.isclose(np.linalg.norm(local.wrench[0, 3:]), 0.2)


def test_unknown_object_names_known(rng):
    with pytest.raises(FrameError, match=r"no object 'cup' \(known objects: drawer\)"):
        make_demo(rng).to_object_frame("cup")


def test_resample_uniform_and_slerp(rng):
    demo = make_demo(rng)
    r = demo.resample(100.0)
    assert np.allclose(np.diff(r.t), 0.01)
    assert r.t[0] == demo.t[0] and r.t[-1] <= demo.t[-1] + 1e-12
    # rotation angle grows linearly: 0.3 rad/s
    ang = se3.rotation_angle(r.poses)
    assert np.allclose(ang, 0.3 * (r.t - r.t[0]), atol=1e-9)
    assert np.allclose(r.positions[:, 0], r.t, atol=1e-12)


def test_slice_keeps_triggers_inside(rng):
    demo = make_demo(rng)
    part = demo.slice(0, 25)
    assert part.n == 25
    assert np.allclose(part.triggers, [0.5])
    with pytest.raises(DataError, match="invalid slice"):
        demo.slice(10, 11)


def test_validation_errors():
    t = np.array([0.0, 1.0])
    with pytest.raises(DataError, match="fewer than two samples"):
        Demonstration(t=[0.0], poses=np.eye(4)[None])
    with pytest.raises(DataError, match="not strictly increasing"):
        Demonstration(t=[1.0, 0.0], poses=se3.identity(2))
    with pytest.raises(DataError, match=r"wrench: expected \(2, 6\)"):
        Demonstration(t=t, poses=se3.identity(2), wrench=np.zeros((2, 3)))
    with pytest.raises(DataError, match="3 poses for 2 timestamps"):
        Demonstration(t=t, poses=se3.identity(3))


def test_clean_samples_sorts_and_dedups():
    with pytest.warns(DataWarning) as rec:
        t, order = clean_samples([0.0, 2.0, 1.0, 1.0, 3.0], where="a.mcap")
    msgs = " ".join(str(w.message) for w in rec)
    assert "not sorted" in msgs and "1 duplicate" in msgs and "a.mcap" in msgs
    assert np.array_equal(t, [0.0, 1.0, 2.0, 3.0])
    assert np.array_equal(order, [0, 2, 1, 4])
