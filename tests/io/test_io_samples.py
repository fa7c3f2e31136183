"""The three real third-party MCAP files of ../shared/samples/mcap and the bundled sample."""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn.errors import TopicError
from sctlearn.io import load_demonstration
from sctlearn.io.inspect import inspect_recording

pytestmark = pytest.mark.shared


def test_io_sample_rosbags_test_bag(samples_mcap):
    """rosbags-written, one chunk, no Statistics; header stamps differ from log time."""
    path = samples_mcap / "rosbags_rs_test_bag_mcap.mcap"
    info = inspect_recording(path)
    assert len(info["topics"]) == 94
    assert all(t["count"] == 2 for t in info["topics"])  # counted without Statistics
    assert info["pose_topic"] == "/test/geometry_msgs/pose_stamped"
    assert info["wrench_topic"] == "/test/geometry_msgs/wrench_stamped"
    assert info["trigger_topic"] == "/test/std_msgs/bool"
    assert info["gripper_topic"] is None  # /test/sensor_msgs/joint_state is not gripper-like
    d = load_demonstration(path)
    assert d.n == 2 and d.frame == "test_frame"
    np.testing.assert_allclose(d.positions, [[1, 2, 3], [1, 2, 3]])
    np.testing.assert_allclose(d.poses[:, :3, :3], np.broadcast_to(np.eye(3), (2, 3, 3)))
    np.testing.assert_allclose(d.wrench[0], [10, 5, 2, 0.1, 0.2, 0.3])
    # header stamps (default) vs log time differ by about 1.4 s in this file
    assert d.t[0] == pytest.approx(1749315324.920854016, abs=1e-6)
    d_log = load_demonstration(path, time_base="log")
    assert d_log.t[0] == pytest.approx(1749315326.303302144, abs=1e-6)
    assert d.triggers.shape == (1,)  # Bool True twice = one rising edge
    # the TFMessage (test_frame -> child_frame) gives an object and an end-effector frame
    np.testing.assert_allclose(d.objects["child_frame"][:, :3, 3], [[1, 2, 3], [1, 2, 3]])
    d_tf = load_demonstration(
        path, frame="child_frame", gripper_topic="/test/sensor_msgs/joint_state"
    )
    assert d_tf.frame == "test_frame" and d_tf.n == 2
    np.testing.assert_allclose(d_tf.gripper, 0.6)  # no finger names: sum of all joints


def test_io_sample_rerun_rosbag2_humble(samples_mcap):
    """A real Humble rosbag2 recording: 32 channels, 4 empty, no end-effector pose."""
    path = samples_mcap / "rerun_rosbag2_humble_sensor_msgs.mcap"
    info = inspect_recording(path)
    assert len(info["topics"]) == 32
    assert sum(t["count"] == 0 for t in info["topics"]) == 4
    assert info["pose_topic"] is None and info["n_poses"] is None
    assert 5.0 < info["duration_s"] < 6.0
    counts = {t["name"]: t["count"] for t in info["topics"]}
    assert counts["/joint_state"] == 15
    with pytest.raises(TopicError, match="no pose topic"):
        load_demonstration(path)


def test_io_sample_rerun_foxglove_protobuf(samples_mcap):
    """profile '', zstd chunks, foxglove.PoseInFrame in protobuf + a JSON channel."""
    path = samples_mcap / "rerun_simple_protobuf.mcap"
    info = inspect_recording(path)
    topics = {t["name"]: t for t in info["topics"]}
    assert topics["pose"]["schema"] == "foxglove.PoseInFrame"
    assert topics["pose"]["encoding"] == "protobuf"
    assert topics["mouse"]["encoding"] == "json" and topics["mouse"]["count"] == 292
    assert info["pose_topic"] == "pose" and info["n_poses"] == 1


def test_io_sample_foxglove_pose_values(samples_mcap):
    """Decode the single PoseInFrame through the reader's own per-channel dispatch."""
    from sctlearn.io.collect import row_function
    from sctlearn.io.mcap_read import ChannelDecoders, iter_messages, scan_recording

    index = scan_recording(samples_mcap / "rerun_simple_protobuf.mcap")
    dec = ChannelDecoders()
    rows = []
    for schema, ch, msg in iter_messages(index, ["pose"]):
        fn = row_function(index.channels[ch.topic])
        rows.extend(fn(dec.get(schema, ch)(msg.data), msg.log_time))
    assert len(rows) == 1
    stamp, _log, frame, *pq = rows[0]
    assert frame == "device" and stamp == 39_427_100_000
    assert pq == [0, 0, 0, 0, 0, 0, 1]


def test_io_bundled_sample(repo_dir):
    path = repo_dir / "demos" / "samples" / "drawer_demo.mcap"
    assert path.stat().st_size < 200_000
    d = load_demonstration(path)
    assert d.n == 425 and d.duration == pytest.approx(8.48)
    assert d.has_wrench and d.gripper is not None
    np.testing.assert_allclose(d.triggers, [3.5, 7.8], atol=1e-9)
    assert list(d.objects) == ["drawer_handle"]
    # the pull is a straight line along -x of 0.25 m in the handle's initial frame
    h0 = d.objects["drawer_handle"][0]
    rel = d.to_object_frame(h0).positions
    assert rel[-1, 0] == pytest.approx(-0.25, abs=0.005)
    assert np.abs(rel[-1, 1:]).max() < 0.005
