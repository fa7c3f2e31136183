"""``sctlearn info`` through typer's CliRunner: table, --json shape, errors, warnings."""

from __future__ import annotations

import json

import numpy as np
from typer.testing import CliRunner

from sctlearn import se3
from sctlearn.cli import app
from sctlearn.io import Ros2McapWriter

runner = CliRunner()


def test_io_cli_info_bundled_sample_table(repo_dir):
    res = runner.invoke(app, ["info", str(repo_dir / "demos/samples/drawer_demo.mcap")])
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "8.480 s" in out and "/ee_pose" in out and "geometry_msgs/msg/PoseStamped" in out
    assert "pose: /ee_pose" in out and "trigger: /trigger" in out and "poses: 425" in out


def test_io_cli_info_json_shape(repo_dir):
    res = runner.invoke(app, ["info", "--json", str(repo_dir / "demos/samples/drawer_demo.mcap")])
    assert res.exit_code == 0
    doc = json.loads(res.stdout)
    (f,) = doc["files"]
    for key in (
        "path",
        "duration_s",
        "topics",
        "pose_topic",
        "wrench_topic",
        "trigger_topic",
        "n_poses",
    ):
        assert key in f
    assert f["duration_s"] == 8.48 and f["n_poses"] == 425
    assert f["pose_topic"] == "/ee_pose" and f["wrench_topic"] == "/ee_wrench"
    assert f["trigger_topic"] == "/trigger" and f["gripper_topic"] == "/gripper/joint_states"
    assert {
        "name": "/ee_pose",
        "schema": "geometry_msgs/msg/PoseStamped",
        "encoding": "cdr",
        "count": 425,
    }.items() <= f["topics"][0].items()
    assert set(f["topics"][0]) >= {"name", "schema", "encoding", "count"}


def test_io_cli_info_several_files_and_real_samples(samples_mcap):
    files = [
        str(samples_mcap / n)
        for n in (
            "rosbags_rs_test_bag_mcap.mcap",
            "rerun_simple_protobuf.mcap",
            "rerun_rosbag2_humble_sensor_msgs.mcap",
        )
    ]
    res = runner.invoke(app, ["info", "--json", *files])
    assert res.exit_code == 0
    docs = json.loads(res.stdout)["files"]
    assert [len(d["topics"]) for d in docs] == [94, 2, 32]
    assert docs[1]["pose_topic"] == "pose" and docs[2]["pose_topic"] is None


def test_io_cli_info_missing_file_error_line(tmp_path):
    res = runner.invoke(app, ["info", str(tmp_path / "absent.mcap")])
    assert res.exit_code == 2
    assert res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert lines == [f"error: {tmp_path / 'absent.mcap'}: no such file or directory"]


def test_io_cli_info_not_mcap(tmp_path):
    f = tmp_path / "x.mcap"
    f.write_bytes(b"garbage" * 10)
    res = runner.invoke(app, ["info", str(f)])
    assert res.exit_code == 2 and "not an MCAP file" in res.stderr
    assert "Traceback" not in res.output


def test_io_cli_info_truncated_and_allow(tmp_path):
    n = 400
    t = np.arange(n) * 0.01
    full = tmp_path / "full.mcap"
    with Ros2McapWriter(full, chunk_size=2048) as w:
        w.write_pose("/ee_pose", t, se3.make_pose(None, np.c_[t, t, t]))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    res = runner.invoke(app, ["info", str(cut)])
    assert res.exit_code == 2
    assert res.stderr.startswith("error: ") and "truncated" in res.stderr
    assert "--allow-truncated" in res.stderr
    res = runner.invoke(app, ["info", "--json", "--allow-truncated", str(cut)])
    assert res.exit_code == 0
    doc = json.loads(res.stdout)["files"][0]
    assert doc["truncated"] is True and 0 < doc["n_poses"] < n
    assert "warning: " in res.stderr and "truncated" in res.stderr


def test_io_cli_info_ambiguous_pose_is_a_warning(tmp_path):
    f = tmp_path / "two.mcap"
    with Ros2McapWriter(f) as w:
        w.write_pose("/a", [0.0, 0.1], se3.identity(2))
        w.write_pose("/b", [0.0, 0.1], se3.identity(2))
    res = runner.invoke(app, ["info", "--json", str(f)])
    assert res.exit_code == 0
    doc = json.loads(res.stdout)["files"][0]
    assert doc["pose_topic"] is None and "2 candidate pose topics" in doc["warnings"][0]
    assert "warning: " in res.stderr
    res = runner.invoke(app, ["info", "--json", "--pose-topic", "/b", str(f)])
    assert json.loads(res.stdout)["files"][0]["pose_topic"] == "/b"
    res = runner.invoke(app, ["info", "--pose-topic", "/c", str(f)])
    assert res.exit_code == 2 and "no topic '/c'" in res.stderr


def test_io_cli_info_table(datasets_dir):
    res = runner.invoke(
        app,
        [
            "info",
            "--json",
            "--format",
            "andps",
            str(datasets_dir / "andps_pouring" / "pour_demos.npy"),
        ],
    )
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)["files"][0]
    assert doc["n_demos"] == 4 and doc["n_poses"] == 4987 and doc["topics"] == []
