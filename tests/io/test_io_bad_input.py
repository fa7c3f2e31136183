"""Every bad input of the readers gives its typed error with a one-line message (or a warning)."""

from __future__ import annotations

import io
import warnings

import numpy as np
import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk

from sctlearn import se3
from sctlearn.errors import (
    ArgumentError,
    DataError,
    DataWarning,
    FrameError,
    InputFileError,
    TopicError,
    TruncatedFileError,
    UnsupportedSchemaError,
)
from sctlearn.io import Ros2McapWriter, load_demonstration
from sctlearn.io.tabular import load_table

T0 = 1_700_000_000_000_000_000
DT = 10_000_000


def _series(n, rng, unit_quats):
    return T0 + np.arange(n) * DT, rng.normal(size=(n, 3)), unit_quats(n)


def test_io_bad_missing_file(tmp_path):
    with pytest.raises(InputFileError, match=r"nope\.mcap: no such file or directory"):
        load_demonstration(tmp_path / "nope.mcap")


def test_io_bad_not_mcap(tmp_path):
    path = tmp_path / "fake.mcap"
    path.write_text("this is a text file, not a recording\n" * 10)
    with pytest.raises(InputFileError, match=r"fake\.mcap: not an MCAP file"):
        load_demonstration(path)


def test_io_bad_empty_directory(tmp_path):
    with pytest.raises(InputFileError, match="holds no .mcap files"):
        load_demonstration(tmp_path)


def _chunked_file(path, n):
    t = np.arange(n) * 0.01
    H = se3.make_pose(None, np.c_[t, np.zeros(n), np.zeros(n)])
    with Ros2McapWriter(path, chunk_size=2048) as w:
        w.write_pose("/ee_pose", t, H)
    return t


def test_io_bad_truncated_mid_chunk(tmp_path):
    n = 600
    full = tmp_path / "full.mcap"
    _chunked_file(full, n)
    data = full.read_bytes()
    with open(full, "rb") as fh:
        reader = make_reader(fh)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        assert len(chunks) >= 4
        k = len(chunks) // 2
        cut = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2  # mid-chunk
        # messages fully before the cut: those in chunks 0..k-1
        n_before = sum(_chunk_count(data, c) for c in chunks[:k])
    cut_path = tmp_path / "crashed.mcap"
    cut_path.write_bytes(data[:cut])
    with pytest.raises(
        TruncatedFileError,
        match=r"crashed\.mcap: MCAP file is truncated .*"
        r"--allow-truncated",
    ):
        load_demonstration(cut_path)
    with pytest.warns(DataWarning, match=r"crashed\.mcap: MCAP file is truncated; recovered"):
        d = load_demonstration(cut_path, allow_truncated=True)
    assert d.n == n_before  # everything before the interrupted chunk, nothing after
    assert n_before > n // 3
    np.testing.assert_allclose(d.positions[:, 0], np.arange(n_before) * 0.01, atol=1e-9)


def _chunk_count(data: bytes, chunk) -> int:

    stream = io.BytesIO(data)
    stream.seek(chunk.chunk_start_offset + 1 + 8)
    c = Chunk.read(ReadDataStream(stream))
    return sum(isinstance(r, Message) for r in breakup_chunk(c))


def test_io_bad_no_pose_topic_says_none_is_pose_like(samples_mcap):
    """32 sensor topics, none pose-like: the message says so instead of listing all 32."""
    path = samples_mcap / "rerun_rosbag2_humble_sensor_msgs.mcap"
    with pytest.raises(TopicError) as exc:
        load_demonstration(path)
    text = str(exc.value)
    assert "no pose topic" in text
    assert "none of the 32 topics has a pose-like schema; pass --pose-topic" in text
    assert "/battery_state" not in text and len(text) < 300


def test_io_bad_no_pose_topic_lists_a_handful_of_pose_like(raw_mcap):
    raw = raw_mcap()
    for k in range(7):
        raw.ros2_channel(f"/odom{k}", "nav_msgs/msg/Odometry", schema_text="")
        raw.add(f"/odom{k}", 1, b"\x00\x01\x00\x00")
    raw.ros2_channel("/pwc", "geometry_msgs/msg/PoseWithCovarianceStamped", schema_text="")
    raw.add("/pwc", 1, b"\x00\x01\x00\x00")
    raw.ros2_channel("/temp", "sensor_msgs/msg/Temperature", schema_text="")
    raw.add("/temp", 1, b"\x00\x01\x00\x00")
    with pytest.raises(TopicError) as exc:
        load_demonstration(raw.close())
    text = str(exc.value)
    assert (
        "topics with a pose-like schema: /odom0 (nav_msgs/msg/Odometry), /odom1 "
        "(nav_msgs/msg/Odometry), /odom2 (nav_msgs/msg/Odometry), /odom3 (nav_msgs/msg/"
        "Odometry), /odom4 (nav_msgs/msg/Odometry) and 3 more; pass --pose-topic"
    ) in text
    assert "/temp" not in text


def test_io_bad_several_pose_candidates(raw_mcap, msgs, rng, unit_quats):
    raw = raw_mcap()
    t, p, q = _series(4, rng, unit_quats)
    enc = msgs.cdr_encoder("geometry_msgs/msg/PoseStamped")
    for topic in ("/tcp_pose_broadcaster/pose", "/franka_robot_state_broadcaster/current_pose"):
        raw.ros2_channel(topic, "geometry_msgs/msg/PoseStamped")
        for i in range(4):
            raw.add(topic, int(t[i]), enc(msgs.pose_msg(int(t[i]), "base", p[i], q[i])))
    with pytest.raises(
        TopicError,
        match=r"2 candidate pose topics: /franka_robot_state_"
        r"broadcaster/current_pose .*, /tcp_pose_broadcaster",
    ):
        load_demonstration(raw.close())


def test_io_bad_unknown_topic(raw_mcap, msgs, rng, unit_quats):
    path = raw_mcap().poses(*_series(3, rng, unit_quats))
    with pytest.raises(
        TopicError,
        match=r"no topic '/ee' for the pose; geometry_msgs/msg/PoseStamped or "
        r"foxglove.PoseInFrame topics: /pose$",
    ):
        load_demonstration(path, pose_topic="/ee")
    with pytest.raises(TopicError, match=r"no topic '/poses' for the pose; did you mean /pose\?"):
        load_demonstration(path, pose_topic="/poses")


def test_io_bad_unsupported_schema_for_role(raw_mcap, msgs, rng, unit_quats):
    raw = raw_mcap()
    raw.ros2_channel("/flag", "std_msgs/msg/Bool")
    raw.add("/flag", T0, msgs.cdr_encoder("std_msgs/msg/Bool")({"data": True}))
    path = raw.poses(*_series(3, rng, unit_quats))
    with pytest.raises(
        UnsupportedSchemaError,
        match=r"topic /flag has schema std_msgs/msg/Bool "
        r"\(cdr\); the pose needs",
    ):
        load_demonstration(path, pose_topic="/flag")


def test_io_bad_unsupported_encoding_and_ros2idl(raw_mcap, msgs, rng, unit_quats):
    raw = raw_mcap()
    raw.unsupported_pose_channels()
    path = raw.poses(*_series(3, rng, unit_quats))
    with pytest.raises(UnsupportedSchemaError, match=r"topic /idl_pose has a ros2idl schema"):
        load_demonstration(path, pose_topic="/idl_pose")
    with pytest.raises(
        UnsupportedSchemaError,
        match=r"topic /fb_pose has schema geometry_msgs/"
        r"msg/PoseStamped \(flatbuffer\)",
    ):
        load_demonstration(path, pose_topic="/fb_pose")
    assert load_demonstration(path).n == 3  # auto-detection ignores both


def test_io_bad_nan_in_pose_names_topic_and_time(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(6, rng, unit_quats)
    p[3, 1] = np.nan
    path = raw_mcap().poses(t, p, q)
    with pytest.raises(
        DataError,
        match=r"topic /pose: NaN or inf in pose at "
        r"t=1700000000\.030000\d* s",
    ):
        load_demonstration(path)


def test_io_bad_inf_in_pose(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(6, rng, unit_quats)
    q[1, 0] = np.inf
    with pytest.raises(DataError, match=r"topic /pose: NaN or inf in pose at t=1700000000\.01"):
        load_demonstration(raw_mcap().poses(t, p, q))


def test_io_bad_zero_quaternion(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(5, rng, unit_quats)
    q[2] = 0.0
    with pytest.raises(DataError, match=r"topic /pose: zero quaternion at t=1700000000\.02"):
        load_demonstration(raw_mcap().poses(t, p, q))


def test_io_bad_far_from_unit_quaternion(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(5, rng, unit_quats)
    q[4] *= 1.01
    with pytest.raises(
        DataError,
        match=r"non-unit \(norm 1\.01\) quaternion at "
        r"t=1700000000\.04.*\|norm-1\| <= 0\.001",
    ):
        load_demonstration(raw_mcap().poses(t, p, q))


def test_io_bad_slightly_non_unit_quaternion_is_normalised(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(5, rng, unit_quats)
    q_bad = q.copy()
    q_bad[1] *= 1 + 5e-4
    with pytest.warns(DataWarning, match=r"topic /pose: normalised 1 quaternion with"):
        d = load_demonstration(raw_mcap().poses(t, p, q_bad))
    np.testing.assert_allclose(d.poses, se3.poses_from_pq(p, q), atol=1e-12)


def test_io_bad_unsorted_timestamps_sorted_with_warning(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(6, rng, unit_quats)
    perm = np.array([0, 2, 1, 3, 5, 4])
    with pytest.warns(
        DataWarning,
        match=r"topic /pose: timestamps not sorted \(2 steps "
        r"backwards\); sorted them",
    ):
        d = load_demonstration(raw_mcap().poses(t[perm], p[perm], q[perm]))
    np.testing.assert_allclose(d.t, t * 1e-9, atol=1e-6)
    np.testing.assert_allclose(d.positions, p, atol=1e-12)


def test_io_bad_duplicate_timestamps_dropped_with_warning(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(6, rng, unit_quats)
    t[3] = t[2]
    with pytest.warns(DataWarning, match=r"topic /pose: 1 duplicate timestamps; kept the first"):
        d = load_demonstration(raw_mcap().poses(t, p, q))
    assert d.n == 5
    np.testing.assert_allclose(d.positions, p[[0, 1, 2, 4, 5]], atol=1e-12)


def test_io_bad_fewer_than_two_samples(samples_mcap):
    # the real Foxglove protobuf sample holds exactly one PoseInFrame
    with pytest.raises(
        DataError,
        match=r"rerun_simple_protobuf\.mcap: topic pose: fewer than "
        r"two samples \(1\)",
    ):
        load_demonstration(samples_mcap / "rerun_simple_protobuf.mcap")


def test_io_bad_fewer_than_two_after_dedup(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(2, rng, unit_quats)
    t[1] = t[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        with pytest.raises(DataError, match="fewer than two samples"):
            load_demonstration(raw_mcap().poses(t, p, q))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (
            {"object": "mug"},
            r"--object 'mug': /tf: no path from 'mug' to 'world': missing link between 'camera'",
        ),
        ({"objects": ["table", "spoon"]}, r"frame 'spoon' does not appear in the tf tree"),
        ({"frame": "tool0"}, r"frame 'tool0' does not appear in the tf tree"),
    ],
)
def test_io_bad_unreachable_frame_and_object(unlinked_tf_mcap, kw, match):
    with pytest.raises(FrameError, match=match):
        load_demonstration(unlinked_tf_mcap, **kw)


def test_io_bad_arguments(tmp_path):
    path = tmp_path / "d.mcap"
    with Ros2McapWriter(path) as w:
        w.write_pose("/ee_pose", [0.0, 0.1], se3.identity(2))
    with pytest.raises(ArgumentError, match="time base must be 'header' or 'log'"):
        load_demonstration(path, time_base="wall")
    with pytest.raises(ArgumentError, match="either a pose topic or --frame"):
        load_demonstration(path, pose_topic="/ee_pose", frame="tool0")


def test_io_bad_table_inputs(tmp_path):
    f = tmp_path / "track.txt"
    f.write_text("0 0 0\n1 0 0\n2 0 0\n")
    with pytest.raises(ArgumentError, match=r"track\.txt: no timestamp column; pass a rate"):
        load_table(f)
    with pytest.raises(ArgumentError, match=r"unknown column name\(s\) \['w'\]"):
        load_table(f, columns="x y w", rate=10)
    g = tmp_path / "nan.csv"
    g.write_text("t,x,y,z\n0,0,0,0\n0.1,nan,0,0\n0.2,1,1,1\n")
    with pytest.raises(DataError, match=r"nan\.csv: NaN or inf in pose at t=0\.1"):
        load_table(g)
    h = tmp_path / "ragged.csv"
    h.write_text("0,0,0\n1,2\n")
    with pytest.raises(DataError, match=r"ragged table \(row 2 has 2 values"):
        load_table(h, rate=1)


def test_io_bad_corrupt_chunk(tmp_path):
    """Damage inside a compressed chunk of an intact-looking file: one error line, no crash."""
    full = tmp_path / "ok.mcap"
    _chunked_file(full, 300)
    data = bytearray(full.read_bytes())
    with open(full, "rb") as fh:
        chunk = make_reader(fh).get_summary().chunk_indexes[1]
    mid = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[mid : mid + 16] = b"\xff" * 16
    bad = tmp_path / "damaged.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match=r"damaged\.mcap: corrupt MCAP file"):
        load_demonstration(bad)


def test_io_bad_not_mcap_hints(tmp_path):
    cases = {
        "old.bag": b"#ROSBAG V2.0\n" + b"\0" * 40,
        "x.db3": b"SQLite format 3\0" + b"\0" * 40,
        "empty.mcap": b"",
    }
    hints = {"old.bag": "ROS 1 bag", "x.db3": "SQLite rosbag2", "empty.mcap": "file is empty"}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(InputFileError, match=f"not an MCAP file .*{hints[name]}"):
            load_demonstration(tmp_path / name)
