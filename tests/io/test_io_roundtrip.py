"""Round trips: our writer → our reader, our writer → plain mcap reader, and a file written
directly with mcap-ros2-support's writer → our reader."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as PlainRos2Writer

from sctlearn import se3
from sctlearn.io import (
    Demonstration,
    Ros2McapWriter,
    load_demonstration,
    load_demonstrations,
    write_demonstration,
)
from sctlearn.io.ros2_msgs import SCHEMAS


def _random_demo(rng: np.random.Generator, n: int = 40, t0: float = 1000.0) -> Demonstration:
    t = t0 + np.arange(n) * 0.01
    H = se3.make_pose(se3.matrices_from_euler_xyz(rng.normal(size=(n, 3))), rng.normal(size=(n, 3)))
    O = se3.make_pose(se3.matrices_from_euler_xyz(rng.normal(size=(n, 3))), rng.normal(size=(n, 3)))
    return Demonstration(
        t=t,
        poses=H,
        wrench=rng.normal(size=(n, 6)),
        gripper=rng.random(n),
        triggers=np.array([t0 + 0.1, t0 + 0.25]),
        objects={"drawer": O},
    )


def test_io_roundtrip_own_writer_reader(tmp_path, rng):
    d = _random_demo(rng)
    path = write_demonstration(d, tmp_path / "d.mcap")
    e = load_demonstration(path)
    # tolerances: ns rounding of stamps (1e-9 s) and float64 quaternion round trip
    np.testing.assert_allclose(e.t, d.t, atol=2e-9)
    np.testing.assert_allclose(e.poses, d.poses, atol=1e-12)
    np.testing.assert_allclose(e.wrench, d.wrench, atol=0)
    np.testing.assert_allclose(e.gripper, d.gripper, atol=0)
    np.testing.assert_allclose(e.triggers, d.triggers, atol=2e-9)
    np.testing.assert_allclose(e.objects["drawer"], d.objects["drawer"], atol=1e-12)
    assert e.frame == "world"
    assert e.source.topics["pose"] == "/ee_pose"
    # object-centric view works on the loaded demo
    np.testing.assert_allclose(
        e.to_object_frame("drawer").poses, d.to_object_frame("drawer").poses, atol=1e-10
    )


def test_io_roundtrip_log_time_base(tmp_path, rng):
    d = _random_demo(rng)
    e = load_demonstration(write_demonstration(d, tmp_path / "d.mcap"), time_base="log")
    np.testing.assert_allclose(e.t, d.t, atol=2e-9)
    assert e.source.time_base == "log"


def test_io_own_writer_plain_mcap_reader(tmp_path, rng):
    d = _random_demo(rng)
    path = write_demonstration(d, tmp_path / "d.mcap")
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        got = {}
        for schema, channel, _msg, dec in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append((schema.name, dec))
    assert got["/ee_pose"][0][0] == "geometry_msgs/msg/PoseStamped"
    assert len(got["/ee_pose"]) == d.n
    m = got["/ee_pose"][3][1]
    p, q = se3.pq_from_poses(d.poses[3])
    np.testing.assert_allclose([m.pose.position.x, m.pose.position.y, m.pose.position.z], p)
    np.testing.assert_allclose(
        [m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w],
        q,
        atol=1e-15,
    )
    assert m.header.stamp.sec == 1000 and m.header.stamp.nanosec == 30_000_000
    assert m.header.frame_id == "world"
    w = got["/ee_wrench"][5][1]
    assert w.wrench.torque.z == d.wrench[5, 5]
    tf = got["/tf"][0][1].transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == ("world", "drawer")
    assert [m.data for _, m in got["/trigger"]] == [False, True, False, True, False]
    js = got["/gripper/joint_states"][2][1]
    assert list(js.name) == ["gripper"] and js.position[0] == d.gripper[2]


def test_io_plain_ros2_writer_to_our_reader(tmp_path, rng, msgs):
    """File written directly with mcap_ros2.writer.Writer; header stamps differ from log time."""
    n = 30
    t_ns = 5_000_000_000 + np.arange(n) * 20_000_000
    lag_ns = 7_000_000  # log time = header stamp + 7 ms
    p = rng.normal(size=(n, 3))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    path = tmp_path / "plain.mcap"
    with open(path, "wb") as fh, PlainRos2Writer(fh) as w:
        s_pose = w.register_msgdef(
            "geometry_msgs/msg/PoseStamped", SCHEMAS["geometry_msgs/msg/PoseStamped"]
        )
        s_bool = w.register_msgdef("std_msgs/msg/Bool", SCHEMAS["std_msgs/msg/Bool"])
        for i in range(n):
            msg = msgs.pose_msg(int(t_ns[i]), "base_link", p[i], q[i])
            topic = "/franka_robot_state_broadcaster/current_pose"
            w.write_message(topic, s_pose, msg, log_time=int(t_ns[i]) + lag_ns)
        w.write_message("/trigger", s_bool, {"data": True}, log_time=int(t_ns[10]) + lag_ns)
    d = load_demonstration(path)
    np.testing.assert_allclose(d.t, t_ns * 1e-9, atol=2e-9)
    np.testing.assert_allclose(d.poses, se3.poses_from_pq(p, q), atol=1e-12)
    assert d.frame == "base_link"
    # the trigger (no header) is shifted onto the header time base
    np.testing.assert_allclose(d.triggers, [t_ns[10] * 1e-9], atol=2e-9)
    d_log = load_demonstration(path, time_base="log")
    np.testing.assert_allclose(d_log.t, (t_ns + lag_ns) * 1e-9, atol=2e-9)
    np.testing.assert_allclose(d_log.triggers, [(t_ns[10] + lag_ns) * 1e-9], atol=2e-9)


def test_io_load_demonstrations_folder_sorted(tmp_path, rng):
    for name in ("b.mcap", "a.mcap"):
        write_demonstration(_random_demo(rng), tmp_path / name)
    (tmp_path / "notes.md").write_text("not a recording")
    demos = load_demonstrations(tmp_path)
    assert [d.source.path.rsplit("/", 1)[-1] for d in demos] == ["a.mcap", "b.mcap"]


def test_io_resample(tmp_path, rng):
    d = _random_demo(rng)
    e = load_demonstration(write_demonstration(d, tmp_path / "d.mcap"), rate=50.0)
    np.testing.assert_allclose(np.diff(e.t), 0.02, atol=1e-9)
    np.testing.assert_allclose(e.poses[0], d.poses[0], atol=1e-12)
    np.testing.assert_allclose(e.poses[1], d.poses[2], atol=1e-9)  # on an original sample


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_io_compressions(tmp_path, rng, compression):
    d = _random_demo(rng)
    e = load_demonstration(write_demonstration(d, tmp_path / "d.mcap", compression=compression))
    np.testing.assert_allclose(e.poses, d.poses, atol=1e-12)


@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 30),
    t0=st.floats(0, 2e9, allow_nan=False),
    near_pi=st.booleans(),
)
@settings(max_examples=25, deadline=None)
def test_io_roundtrip_property(tmp_path_factory, seed, n, t0, near_pi):
    """Any poses (incl. rotations near pi, epoch-scale times) survive write → read."""
    rng = np.random.default_rng(seed)
    rv = rng.normal(size=(n, 3))
    rv /= np.linalg.norm(rv, axis=1, keepdims=True)
    angle = np.pi - rng.uniform(0, 1e-6, n) if near_pi else rng.uniform(0, np.pi, n)
    H = se3.make_pose(se3.so3_exp(rv * angle[:, None]), rng.normal(scale=10, size=(n, 3)))
    t = t0 + np.cumsum(rng.uniform(1e-3, 0.1, n))
    d = Demonstration(t=t, poses=H)
    path = tmp_path_factory.mktemp("prop") / "p.mcap"
    e = load_demonstration(write_demonstration(d, path))
    # stamps are integer ns: error <= 0.5 ns plus float64 rounding of |t| (<= 2.4e-7 at 2e9)
    np.testing.assert_allclose(e.t, t, rtol=0, atol=1e-9 + 2.3e-16 * np.abs(t).max() * 2)
    np.testing.assert_allclose(e.poses, H, atol=1e-9)


def test_io_writer_rejects_negative_times(tmp_path):
    from sctlearn.errors import DataError

    with pytest.raises(DataError, match=r"MCAP times must be finite and within \[0, 2\*\*31\) s"):
        with Ros2McapWriter(tmp_path / "neg.mcap") as w:
            w.write_pose("/p", [-1.0, 0.0], se3.identity(2))
    assert list(tmp_path.iterdir()) == []  # atomic: no file, no temporary left behind
