"""What real files do: Foxglove schemas (JSON, protobuf), old type names, ros2idl, undecodable
channels, no summary, unchunked, empty channels, rosbag2 splits, /tf chains, ambiguity."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from mcap.writer import CompressionType

from sctlearn import se3
from sctlearn.errors import FrameError, TopicError
from sctlearn.io import Ros2McapWriter, load_demonstration
from sctlearn.io.inspect import inspect_recording

T0 = 1_700_000_000_000_000_000  # epoch ns
DT = 10_000_000  # 100 Hz


def _write_poses(raw, msgs, topic, n, p, q, *, schema_name=None, frame="world", lag=0):
    raw.ros2_channel(topic, "geometry_msgs/msg/PoseStamped", schema_name=schema_name)
    enc = msgs.cdr_encoder("geometry_msgs/msg/PoseStamped")
    for i in range(n):
        ns = T0 + i * DT
        raw.add(topic, ns + lag, enc(msgs.pose_msg(ns, frame, p[i], q[i])))


def test_io_foxglove_json(raw_mcap, msgs, rng, unit_quats):
    n = 20
    p, q = rng.normal(size=(n, 3)), unit_quats(n)
    raw = raw_mcap(profile="")
    raw.json_channel("/pose", "foxglove.PoseInFrame")
    raw.json_channel("/tf", "foxglove.FrameTransform")
    for i in range(n):
        ns = T0 + i * DT
        ts = {"sec": ns // 10**9, "nsec": ns % 10**9}
        raw.add(
            "/pose",
            ns + 5,
            {"timestamp": ts, "frame_id": "map", "pose": msgs.pose_fields(p[i], q[i])},
        )
        raw.add(
            "/tf",
            ns,
            {
                "timestamp": ts,
                "parent_frame_id": "map",
                "child_frame_id": "box",
                "translation": {"x": 1.0, "y": 2.0, "z": float(i)},
                "rotation": {"x": 0, "y": 0, "z": 0, "w": 1},
            },
        )
    d = load_demonstration(raw.close())
    np.testing.assert_allclose(d.poses, se3.poses_from_pq(p, q), atol=1e-12)
    np.testing.assert_allclose(d.t, (T0 + np.arange(n) * DT) * 1e-9, atol=1e-6)
    assert d.frame == "map"
    np.testing.assert_allclose(
        d.objects["box"][:, :3, 3], np.c_[np.ones(n), 2 * np.ones(n), np.arange(n)], atol=1e-9
    )


def test_io_foxglove_protobuf(tmp_path, rng, unit_quats):
    n = 15
    p, q = rng.normal(size=(n, 3)), unit_quats(n)
    path = tmp_path / "fox.mcap"
    with Ros2McapWriter(path) as w:
        for i in range(n):
            ns = T0 + i * DT
            m = PoseInFrame(frame_id="odom")
            m.timestamp.seconds, m.timestamp.nanos = ns // 10**9, ns % 10**9
            m.pose.position.x, m.pose.position.y, m.pose.position.z = p[i]
            (
                m.pose.orientation.x,
                m.pose.orientation.y,
                m.pose.orientation.z,
                m.pose.orientation.w,
            ) = q[i]
            w.write_protobuf("/fox_pose", ns * 1e-9, m)
            ft = FrameTransforms()
            tr = ft.transforms.add(parent_frame_id="odom", child_frame_id="lid")
            tr.timestamp.seconds, tr.timestamp.nanos = ns // 10**9, ns % 10**9
            tr.translation.x = 0.5
            tr.rotation.w = 1.0
            w.write_protobuf("/fox_tf", ns * 1e-9, ft)
    d = load_demonstration(path)
    np.testing.assert_allclose(d.poses, se3.poses_from_pq(p, q), atol=1e-12)
    assert d.frame == "odom" and d.source.topics["pose"] == "/fox_pose"
    np.testing.assert_allclose(d.objects["lid"][:, 0, 3], 0.5)


def test_io_old_type_names_without_msg(raw_mcap, rng, unit_quats, msgs):
    n = 10
    p, q = rng.normal(size=(n, 3)), unit_quats(n)
    raw = raw_mcap()
    _write_poses(raw, msgs, "/pose", n, p, q, schema_name="geometry_msgs/PoseStamped")
    d = load_demonstration(raw.close())
    np.testing.assert_allclose(d.poses, se3.poses_from_pq(p, q), atol=1e-12)


def test_io_ros2idl_and_undecodable_channels_are_skipped(raw_mcap, rng, unit_quats, msgs):
    n = 10
    p, q = rng.normal(size=(n, 3)), unit_quats(n)
    raw = raw_mcap()
    _write_poses(raw, msgs, "/pose", n, p, q)
    raw.channel(
        "/idl", "pkg/msg/Thing", "ros2idl", b"module pkg { struct Thing { long a; }; };", "cdr"
    )
    raw.add("/idl", T0, b"\x00\x01\x00\x00\x05\x00\x00\x00")
    # a wrench channel whose bytes are garbage: the read must go on without it
    raw.ros2_channel("/ft", "geometry_msgs/msg/WrenchStamped")
    raw.add("/ft", T0, b"\x00\x01")
    # a channel with an unknown encoding
    raw.channel("/weird", "x", "flatbuffer", b"??", "flatbuffer")
    raw.add("/weird", T0, b"1234")
    path = raw.close()
    d = load_demonstration(path)
    assert d.n == n and d.wrench is None
    assert any("/ft" in note and "could not be decoded" in note for note in d.source.notes)
    info = inspect_recording(path)
    assert any("ros2idl" in w and "/idl" in w for w in info["warnings"])
    assert {t["name"]: t["count"] for t in info["topics"]} == {
        "/pose": n,
        "/idl": 1,
        "/ft": 1,
        "/weird": 1,
    }


@pytest.mark.parametrize(
    "kw",
    [
        {"chunked": False},
        {"summary": False},
        {"chunked": False, "summary": False},
        {"compression": CompressionType.LZ4, "chunk_size": 256},
        {"compression": CompressionType.NONE},
    ],
    ids=["unchunked", "no-summary", "unchunked-no-summary", "lz4-small-chunks", "uncompressed"],
)
def test_io_file_layouts(raw_mcap, rng, unit_quats, kw, msgs):
    n = 25
    p, q = rng.normal(size=(n, 3)), unit_quats(n)
    raw = raw_mcap(**kw)
    _write_poses(raw, msgs, "/pose", n, p, q)
    path = raw.close()
    d = load_demonstration(path)
    np.testing.assert_allclose(d.poses, se3.poses_from_pq(p, q), atol=1e-12)
    info = inspect_recording(path)
    assert info["n_poses"] == n and info["pose_topic"] == "/pose"
    assert info["duration_s"] == pytest.approx((n - 1) * DT * 1e-9)


def test_io_empty_channel_is_not_a_candidate(raw_mcap, rng, unit_quats, msgs):
    n = 8
    p, q = rng.normal(size=(n, 3)), unit_quats(n)
    raw = raw_mcap()
    raw.ros2_channel("/unused_pose", "geometry_msgs/msg/PoseStamped")  # no messages
    _write_poses(raw, msgs, "/pose", n, p, q)
    path = raw.close()
    assert load_demonstration(path).source.topics["pose"] == "/pose"
    counts = {t["name"]: t["count"] for t in inspect_recording(path)["topics"]}
    assert counts["/unused_pose"] == 0


def test_io_rosbag2_directory_with_splits(tmp_path, rng, unit_quats):
    n = 30
    p, q = rng.normal(size=(n, 3)), unit_quats(n)
    bag = tmp_path / "rosbag2_2026_12_13"
    bag.mkdir()
    t = (T0 + np.arange(n) * DT) * 1e-9
    H = se3.poses_from_pq(p, q)
    names = []
    for k, sl in enumerate((slice(0, 12), slice(12, 30))):
        name = f"rosbag2_2026_12_13_{k}.mcap"
        with Ros2McapWriter(bag / name) as w:
            w.write_pose("/tcp_pose_broadcaster/pose", t[sl], H[sl], "base")
        names.append(name)
    (bag / "metadata.yaml").write_text(
        yaml.safe_dump(
            {
                "rosbag2_bagfile_information": {
                    "version": 5,
                    "storage_identifier": "mcap",
                    "relative_file_paths": names,
                }
            }
        )
    )
    d = load_demonstration(bag)
    np.testing.assert_allclose(d.poses, H, atol=1e-12)
    np.testing.assert_allclose(d.t, t, atol=2e-9)
    info = inspect_recording(bag)
    assert info["n_files"] == 2 and info["n_poses"] == n


def _tf_file(raw, msgs, n):
    """world -> base (static) -> link1 -> tool0; world -> drawer; map -> cup (separate tree)."""
    raw.ros2_channel("/tf", "tf2_msgs/msg/TFMessage")
    raw.ros2_channel("/tf_static", "tf2_msgs/msg/TFMessage")
    enc = msgs.cdr_encoder("tf2_msgs/msg/TFMessage")
    ident = [0, 0, 0, 1]
    raw.add("/tf_static", T0, enc(msgs.tf_msg(T0, "world", "base", [0, 0, 0.5], ident)))
    raw.add("/tf_static", T0, enc(msgs.tf_msg(T0, "map", "cup", [3, 0, 0], ident)))
    yaw = np.linspace(0, np.pi / 2, n)
    for i in range(n):
        ns = T0 + i * DT
        qz = [0, 0, np.sin(yaw[i] / 2), np.cos(yaw[i] / 2)]
        raw.add("/tf", ns, enc(msgs.tf_msg(ns, "base", "link1", [0, 0, 0.3], qz)))
        raw.add("/tf", ns, enc(msgs.tf_msg(ns, "link1", "tool0", [0.4, 0, 0], ident)))
        raw.add("/tf", ns, enc(msgs.tf_msg(ns, "world", "drawer", [1.0, 0, 0], ident)))
    return yaw


def test_io_tf_chain_frame_and_object(raw_mcap, msgs):
    n = 12
    raw = raw_mcap()
    yaw = _tf_file(raw, msgs, n)
    d = load_demonstration(raw.close(), frame="tool0", object="drawer")
    # tool0 in world: base at z 0.5, link1 0.3 above, rotated by yaw, tool 0.4 along link1 x
    expect = np.c_[0.4 * np.cos(yaw), 0.4 * np.sin(yaw), np.full(n, 0.8)]
    np.testing.assert_allclose(d.positions, expect, atol=1e-12)
    np.testing.assert_allclose(se3.rotation_angle(d.poses[:, :3, :3]), yaw, atol=1e-9)
    assert d.frame == "world"
    np.testing.assert_allclose(d.objects["drawer"][:, 0, 3], 1.0)
    ee2drawer = d.to_object_frame("drawer").positions
    np.testing.assert_allclose(ee2drawer, expect - [1.0, 0, 0], atol=1e-12)


def test_io_tf_unreachable_object_names_missing_link(raw_mcap, msgs):
    raw = raw_mcap()
    _tf_file(raw, msgs, 5)
    path = raw.close()
    with pytest.raises(
        FrameError,
        match=r"no path from 'cup' to 'world': missing link between 'map' \(root of 'cup'\) "
        r"and 'world'",
    ):
        load_demonstration(path, frame="tool0", object="cup")
    with pytest.raises(FrameError, match=r"'handle' does not appear in the tf tree.*missing link"):
        load_demonstration(path, frame="tool0", object="handle")
    with pytest.raises(FrameError, match=r"--frame|'gripper' does not appear"):
        load_demonstration(path, frame="gripper")


def test_io_pose_topic_ambiguous_lists_candidates(raw_mcap, rng, unit_quats, msgs):
    n = 5
    raw = raw_mcap()
    _write_poses(raw, msgs, "/a/pose", n, rng.normal(size=(n, 3)), unit_quats(n))
    _write_poses(raw, msgs, "/b/pose", n, rng.normal(size=(n, 3)), unit_quats(n))
    path = raw.close()
    with pytest.raises(
        TopicError,
        match=r"2 candidate pose topics: /a/pose \(geometry_msgs/msg/"
        r"PoseStamped\), /b/pose .*--pose-topic",
    ):
        load_demonstration(path)
    assert load_demonstration(path, pose_topic="/b/pose").source.topics["pose"] == "/b/pose"
    info = inspect_recording(path)
    assert info["pose_topic"] is None and any("candidate" in w for w in info["warnings"])


def test_io_header_stamps_differ_from_log_time(raw_mcap, rng, unit_quats, msgs):
    n = 10
    raw = raw_mcap()
    _write_poses(raw, msgs, "/pose", n, rng.normal(size=(n, 3)), unit_quats(n), lag=3_000_000)
    path = raw.close()
    th = load_demonstration(path).t
    tl = load_demonstration(path, time_base="log").t
    np.testing.assert_allclose(tl - th, 3e-3, atol=1e-6)


def test_io_rosbag2_without_metadata_and_folder_of_recordings(tmp_path):
    """A folder without metadata.yaml is a folder of recordings, even when its files are
    named like splits (``<folder>_<N>.mcap``, as ``sctlearn record`` writes them); only
    ``bag=True`` / ``--bag`` reads it as one rosbag2 recording."""
    import json

    from typer.testing import CliRunner

    from sctlearn.cli import app
    from sctlearn.errors import InputFileError
    from sctlearn.io import expand_paths, load_demonstrations

    bag = tmp_path / "bag_x"
    bag.mkdir()
    for k in range(2):
        with Ros2McapWriter(bag / f"bag_x_{k}.mcap") as w:
            w.write_pose("/p", [k + 0.0, k + 0.5], se3.identity(2))
    with pytest.raises(InputFileError, match=r"a folder of 2 recordings, not one rosbag2.*--bag"):
        load_demonstration(bag)
    assert [d.n for d in load_demonstrations(bag)] == [2, 2]
    assert load_demonstration(bag, bag=True).n == 4
    assert [d.n for d in load_demonstrations(bag, bag=True)] == [4]
    assert expand_paths([bag], bag=True) == [bag]
    demos = tmp_path / "demos"
    demos.mkdir()
    for name in ("demo_1.mcap", "demo_2.mcap"):
        with Ros2McapWriter(demos / name) as w:
            w.write_pose("/p", [0.0, 1.0], se3.identity(2))
    with pytest.raises(InputFileError, match=r"a folder of 2 recordings, not one rosbag2"):
        load_demonstration(demos)
    assert len(load_demonstrations([demos, bag])) == 4
    res = CliRunner().invoke(app, ["info", "--json", str(demos)])
    assert [f["path"].rsplit("/", 1)[-1] for f in json.loads(res.stdout)["files"]] == [
        "demo_1.mcap",
        "demo_2.mcap",
    ]
    res = CliRunner().invoke(app, ["info", "--json", "--bag", str(bag)])
    files = json.loads(res.stdout)["files"]
    assert len(files) == 1 and files[0]["n_files"] == 2 and files[0]["n_poses"] == 4
    # with metadata.yaml the folder is a rosbag2 without being told
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    assert [d.n for d in load_demonstrations(bag)] == [4]


def test_io_recorded_folder_is_six_demonstrations(repo_dir):
    """``demos/open_drawer`` (written by ``sctlearn record``: ``open_drawer_NN.mcap``, no
    metadata.yaml) is six demonstrations, not one split rosbag2."""
    import json

    from typer.testing import CliRunner

    from sctlearn.cli import app
    from sctlearn.io import load_demonstrations

    folder = repo_dir / "demos" / "open_drawer"
    demos = load_demonstrations(folder)
    assert len(demos) == 6
    assert [d.source.path.rsplit("/", 1)[-1] for d in demos] == [
        f"open_drawer_{k:02d}.mcap" for k in range(6)
    ]
    assert all(np.all(np.diff(d.t) > 0) for d in demos)
    res = CliRunner().invoke(app, ["info", str(folder)])
    assert res.exit_code == 0, res.output
    assert "splits" not in res.output
    assert sum(f"open_drawer_{k:02d}.mcap" in res.output for k in range(6)) == 6
    doc = json.loads(CliRunner().invoke(app, ["info", "--json", str(folder)]).stdout)
    assert len(doc["files"]) == 6 and all(f["n_files"] == 1 for f in doc["files"])


def test_io_tf_frame_with_parent(raw_mcap, msgs):
    n = 7
    raw = raw_mcap()
    yaw = _tf_file(raw, msgs, n)
    path = raw.close()
    d = load_demonstration(path, frame="base:tool0", objects=[])
    assert d.frame == "base" and d.objects == {}
    expect = np.c_[0.4 * np.cos(yaw), 0.4 * np.sin(yaw), np.full(n, 0.3)]
    np.testing.assert_allclose(d.positions, expect, atol=1e-12)
    assert d.source.topics["pose"] == "/tf:base:tool0"
    with pytest.raises(FrameError, match=r"no path from 'tool0' to 'map': missing link"):
        load_demonstration(path, frame="map:tool0")


def test_io_trigger_shift_with_tf_pose(raw_mcap, msgs):
    """Header time base, end-effector from /tf with 4 ms recorder lag: the Bool trigger
    (log time only) is moved onto the header time base by the same lag."""
    raw = raw_mcap()
    raw.ros2_channel("/tf", "tf2_msgs/msg/TFMessage")
    raw.ros2_channel("/trigger", "std_msgs/msg/Bool")
    enc = msgs.cdr_encoder("tf2_msgs/msg/TFMessage")
    lag = 4_000_000
    for i in range(10):
        ns = T0 + i * DT
        raw.add("/tf", ns + lag, enc(msgs.tf_msg(ns, "world", "tool0", [i, 0, 0], [0, 0, 0, 1])))
    raw.add("/trigger", T0 + 5 * DT + lag, msgs.cdr_encoder("std_msgs/msg/Bool")({"data": True}))
    d = load_demonstration(raw.close(), frame="tool0")
    np.testing.assert_allclose(d.triggers, [(T0 + 5 * DT) * 1e-9], atol=1e-6)
    np.testing.assert_allclose(d.positions[:, 0], np.arange(10))
