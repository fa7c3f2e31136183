"""Every bad input of the readers through the CLI: one ``error:`` line, exit 2, no traceback.

The library-level tests (typed error + message) are in ``test_io_bad_input.py``; here the
same files go through ``sctlearn segment`` (which loads demonstrations with the shared
input options) so the user-facing path is covered too. Warnings (unsorted / duplicate
timestamps, slightly non-unit quaternions, ``--allow-truncated``) print ``warning:`` lines
and the command succeeds.
"""

from __future__ import annotations

import numpy as np
import pytest
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn import se3
from sctlearn.cli import app
from sctlearn.io import Ros2McapWriter

runner = CliRunner()

T0 = 1_700_000_000_000_000_000
DT = 10_000_000


def warned(res, fragment: str) -> None:
    """Assert a successful command printed a ``warning:`` line containing ``fragment``."""
    assert res.exit_code == 0, res.stderr
    assert "error:" not in res.stderr
    assert any(ln.startswith("warning:") and fragment in ln for ln in res.stderr.splitlines()), (
        res.stderr
    )


def segment(path, *args):
    return runner.invoke(app, ["segment", str(path), *args])


def _series(n, rng, unit_quats):
    # a slow straight line (long enough for one segment) with random orientations
    p = np.c_[np.linspace(0, 0.3, n), np.zeros(n), np.zeros(n)]
    return T0 + np.arange(n) * DT, p, unit_quats(n)


def test_io_cli_bad_missing_file(tmp_path):
    one_error(segment(tmp_path / "nope.mcap"), "nope.mcap: no such file or directory")


def test_io_cli_bad_not_mcap(tmp_path):
    f = tmp_path / "fake.mcap"
    f.write_text("not a recording\n" * 10)
    one_error(segment(f), "fake.mcap: not an MCAP file")


def test_io_cli_bad_truncated_and_allow_truncated(tmp_path):
    n = 400
    t = np.arange(n) * 0.01
    full = tmp_path / "full.mcap"
    with Ros2McapWriter(full, chunk_size=2048) as w:
        w.write_pose("/ee_pose", t, se3.make_pose(None, np.c_[t, 0 * t, 0 * t]))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    one_error(segment(cut), "cut.mcap: MCAP file is truncated")
    warned(segment(cut, "--allow-truncated"), "cut.mcap: MCAP file is truncated; recovered")


def test_io_cli_bad_no_pose_topic(samples_mcap):
    one_error(
        segment(samples_mcap / "rerun_rosbag2_humble_sensor_msgs.mcap"),
        "no pose topic",
    )


def test_io_cli_bad_several_pose_candidates(tmp_path):
    f = tmp_path / "two.mcap"
    with Ros2McapWriter(f) as w:
        w.write_pose("/tcp_pose_broadcaster/pose", [0.0, 0.1], se3.identity(2))
        w.write_pose("/franka_robot_state_broadcaster/current_pose", [0.0, 0.1], se3.identity(2))
    line = one_error(segment(f), "2 candidate pose topics")
    assert "/tcp_pose_broadcaster/pose" in line and "/franka_robot_state_broadcaster" in line


def test_io_cli_bad_unsupported_schema_and_encoding(raw_mcap, msgs, rng, unit_quats):
    raw = raw_mcap()
    raw.unsupported_pose_channels()
    raw.ros2_channel("/flag", "std_msgs/msg/Bool")
    raw.add("/flag", T0, msgs.cdr_encoder("std_msgs/msg/Bool")({"data": True}))
    path = raw.poses(*_series(200, rng, unit_quats))
    one_error(segment(path, "--pose-topic", "/idl_pose"), "topic /idl_pose has a ros2idl schema")
    one_error(
        segment(path, "--pose-topic", "/fb_pose"),
        "topic /fb_pose has schema geometry_msgs/msg/PoseStamped (flatbuffer)",
    )
    one_error(segment(path, "--pose-topic", "/flag"), "topic /flag has schema std_msgs/msg/Bool")


@pytest.mark.parametrize(
    ("row", "col", "value", "fragment"),
    [
        (3, "p", np.nan, "topic /pose: NaN or inf in pose at t=1700000000.03"),
        (1, "q", np.inf, "topic /pose: NaN or inf in pose at t=1700000000.01"),
        (2, "q0", 0.0, "topic /pose: zero quaternion at t=1700000000.02"),
        (4, "qs", 1.01, "non-unit (norm 1.01) quaternion at t=1700000000.04"),
    ],
)
def test_io_cli_bad_pose_values(raw_mcap, msgs, rng, unit_quats, row, col, value, fragment):
    t, p, q = _series(200, rng, unit_quats)
    if col == "p":
        p[row, 1] = value
    elif col == "q":
        q[row, 0] = value
    elif col == "q0":
        q[row] = value
    else:
        q[row] *= value
    one_error(segment(raw_mcap().poses(t, p, q)), fragment)


def test_io_cli_warns_slightly_non_unit_quaternion(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(200, rng, unit_quats)
    q[1] *= 1 + 5e-4
    warned(segment(raw_mcap().poses(t, p, q)), "topic /pose: normalised 1 quaternion with")


def test_io_cli_warns_unsorted_timestamps(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(200, rng, unit_quats)
    perm = np.arange(200)
    perm[[1, 2]] = perm[[2, 1]]
    warned(
        segment(raw_mcap().poses(t[perm], p[perm], q[perm])),
        "topic /pose: timestamps not sorted",
    )


def test_io_cli_warns_duplicate_timestamps(raw_mcap, msgs, rng, unit_quats):
    t, p, q = _series(200, rng, unit_quats)
    t[3] = t[2]
    warned(
        segment(raw_mcap().poses(t, p, q)),
        "topic /pose: 1 duplicate timestamps; kept the first",
    )


def test_io_cli_bad_fewer_than_two_samples(samples_mcap):
    one_error(
        segment(samples_mcap / "rerun_simple_protobuf.mcap"),
        "topic pose: fewer than two samples (1)",
    )


def test_io_cli_bad_unreachable_frame_and_object(unlinked_tf_mcap):
    path = unlinked_tf_mcap
    one_error(segment(path, "--object", "mug"), "missing link between 'camera'")
    one_error(segment(path, "--frame", "tool0"), "frame 'tool0' does not appear in the tf tree")


@pytest.mark.parametrize("rate", ["0", "-3"])
def test_io_cli_bad_resampling_rate(repo_dir, tmp_path, rate):
    """``--rate 0`` used to be ignored silently (treated as "no resampling")."""
    mcap = repo_dir / "demos" / "open_drawer" / "open_drawer_00.mcap"
    one_error(segment(mcap, "--rate", rate), f"resample: rate must be positive, got {rate}")
    table = tmp_path / "track.txt"
    table.write_text("t x y z\n" + "".join(f"{0.1 * i:g} {0.01 * i} 0 0\n" for i in range(20)))
    one_error(segment(table, "--rate", rate), "rate must be positive")
