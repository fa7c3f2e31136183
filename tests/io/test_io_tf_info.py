"""``info`` on /tf-only recordings: tf frames with sample counts and the --frame hint."""

from __future__ import annotations

import json

import numpy as np
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.io import inspect_recording, load_demonstration
from sctlearn.io.tf_tree import TfEdge, TfTree, suggest_ee_frame

T0 = 1_700_000_000_000_000_000  # epoch ns
DT = 20_000_000  # 50 Hz
IDENT = [0, 0, 0, 1]


def _tf_only(raw, msgs, n, chain=("base", "link1", "tool0"), obj="drawer"):
    """world → chain[0] (static) → … → chain[-1] (dynamic); world → obj (dynamic)."""
    raw.ros2_channel("/tf", "tf2_msgs/msg/TFMessage")
    raw.ros2_channel("/tf_static", "tf2_msgs/msg/TFMessage")
    enc = msgs.cdr_encoder("tf2_msgs/msg/TFMessage")
    raw.add("/tf_static", T0, enc(msgs.tf_msg(T0, "world", chain[0], [0, 0, 0.5], IDENT)))
    for i in range(n):
        ns = T0 + i * DT
        for parent, child in zip(chain[:-1], chain[1:], strict=True):
            raw.add("/tf", ns, enc(msgs.tf_msg(ns, parent, child, [0.1 * i, 0, 0.3], IDENT)))
        raw.add("/tf", ns, enc(msgs.tf_msg(ns, "world", obj, [1.0, 0, 0], IDENT)))
    return raw.close()


def test_info_tf_only_lists_frames_and_suggests_frame(raw_mcap, msgs):
    path = _tf_only(raw_mcap(), msgs, 30)
    info = inspect_recording(path)
    assert info["pose_topic"] is None
    assert info["tf_frames"] == [
        {"parent": "base", "child": "link1", "count": 30, "static": False},
        {"parent": "link1", "child": "tool0", "count": 30, "static": False},
        {"parent": "world", "child": "base", "count": 1, "static": True},
        {"parent": "world", "child": "drawer", "count": 30, "static": False},
    ]
    assert info["suggested_frame"] == "tool0"
    res = CliRunner().invoke(app, ["info", str(path)])
    assert res.exit_code == 0, res.output
    out = res.output
    assert "tf frames (parent → child, samples):" in out
    assert "base → link1  30" in out and "world → base  static" in out
    assert "world → drawer  30" in out
    assert "pass --frame tool0" in out
    # the hint works: the suggested frame loads 30 end-effector poses
    d = load_demonstration(path, frame=info["suggested_frame"])
    assert d.n == 30 and d.frame == "world"
    np.testing.assert_allclose(d.positions[-1], [2.9 * 2, 0, 0.5 + 0.6], atol=1e-12)
    doc = json.loads(CliRunner().invoke(app, ["info", "--json", str(path)]).stdout)
    assert doc["files"][0]["suggested_frame"] == "tool0"


def test_info_with_pose_topic_lists_tf_but_no_hint(repo_dir):
    path = repo_dir / "demos" / "samples" / "drawer_demo.mcap"
    info = inspect_recording(path)
    assert info["tf_frames"] == [
        {"parent": "world", "child": "drawer_handle", "count": 425, "static": False}
    ]
    assert info["suggested_frame"] is None  # a pose topic exists; no --frame needed
    res = CliRunner().invoke(app, ["info", str(path)])
    assert "world → drawer_handle  425" in res.output and "--frame" not in res.output


def test_info_tf_hint_without_name_hints_takes_the_deepest_moving_leaf(raw_mcap, msgs):
    path = _tf_only(raw_mcap(), msgs, 5, chain=("arm_base", "link_a", "link_b"), obj="box")
    assert inspect_recording(path)["suggested_frame"] == "link_b"


def test_suggest_ee_frame_rules():
    t = np.arange(3.0)
    H = np.broadcast_to(np.eye(4), (3, 4, 4)).copy()

    def tree(*edges):
        return TfTree([TfEdge(p, c, t, H, static=s) for p, c, s in edges])

    # 'drawer_handle' is not a hand; 'panda_hand' is
    assert suggest_ee_frame(
        tree(
            ("world", "panda_link0", True),
            ("panda_link0", "panda_hand", False),
            ("world", "drawer_handle", False),
        )
    ) == ("panda_hand", ["drawer_handle", "panda_hand"])
    # two end-effector names at the same depth: no single answer, both listed
    assert suggest_ee_frame(
        tree(("world", "left_tool0", False), ("world", "right_tool0", False))
    ) == (None, ["left_tool0", "right_tool0"])
    # only static leaves: nothing moves, nothing to suggest
    assert suggest_ee_frame(tree(("world", "camera", True))) == (None, [])


def _two_moving_leaves(raw, msgs, n):
    """A /tf-only recording: 'left_tool0' and 'right_tool0' both move under 'world'."""
    raw.ros2_channel("/tf", "tf2_msgs/msg/TFMessage")
    enc = msgs.cdr_encoder("tf2_msgs/msg/TFMessage")
    for i in range(n):
        ns = T0 + i * DT
        for child in ("left_tool0", "right_tool0"):
            raw.add("/tf", ns, enc(msgs.tf_msg(ns, "world", child, [i, 0, 0], IDENT)))
    return raw.close()


def test_info_tf_ambiguous_lists_leaves(raw_mcap, msgs):
    path = _two_moving_leaves(raw_mcap(), msgs, 4)
    assert inspect_recording(path)["suggested_frame"] is None
    out = CliRunner().invoke(app, ["info", str(path)]).output
    assert "pass --frame with the end-effector's tf frame (leaves: left_tool0, right_tool0)" in out


def test_load_without_pose_topic_names_the_likely_frame(raw_mcap, msgs):
    import pytest

    from sctlearn.errors import TopicError

    path = _tf_only(raw_mcap(), msgs, 6)
    with pytest.raises(TopicError) as exc:
        load_demonstration(path)
    text = str(exc.value)
    assert text.endswith(
        "pass --pose-topic or --frame tool0 (the likely end-effector frame in /tf)"
    )
    assert "none of the 2 topics has a pose-like schema" in text


def test_load_without_pose_topic_lists_moving_leaves_when_ambiguous(raw_mcap, msgs):
    import pytest

    from sctlearn.errors import TopicError

    with pytest.raises(TopicError, match=r"one of left_tool0, right_tool0\)$"):
        load_demonstration(_two_moving_leaves(raw_mcap(), msgs, 3))
