"""Turn decoded messages into flat rows per role, then into arrays once per topic.

Roles: ``pose`` (PoseStamped, foxglove.PoseInFrame), ``tf`` (TFMessage,
foxglove.FrameTransform(s)), ``wrench`` (WrenchStamped), ``bool`` (std_msgs/Bool) and
``joint_state`` (JointState). :func:`role_of` classifies a channel by its schema;
:func:`row_function` gives the per-message extractor. Each extractor returns a list of rows
so one message may yield several (a TFMessage with many transforms).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sctlearn.io import foxglove
from sctlearn.io.mcap_read import ChannelInfo
from sctlearn.io.ros2_msgs import (
    BOOL_TYPES,
    JOINT_STATE_TYPES,
    POSE_TYPES,
    TF_TYPES,
    WRENCH_TYPES,
)

__all__ = ["ROLES", "role_of", "row_function"]

ROLES = ("pose", "tf", "wrench", "bool", "joint_state")

_ROS2_ROLE = {
    **{t: "pose" for t in POSE_TYPES},
    **{t: "tf" for t in TF_TYPES},
    **{t: "wrench" for t in WRENCH_TYPES},
    **{t: "bool" for t in BOOL_TYPES},
    **{t: "joint_state" for t in JOINT_STATE_TYPES},
}
_FOXGLOVE_ROLE = {
    **{t: "pose" for t in foxglove.POSE_TYPES},
    **{t: "tf" for t in foxglove.TF_TYPES},
}


def role_of(info: ChannelInfo) -> str | None:
    """The role a channel can play, from its schema name and encodings (None: no role)."""
    if info.schema_encoding == "ros2msg" and info.message_encoding == "cdr":
        return _ROS2_ROLE.get(info.type_name)
    if info.message_encoding in ("protobuf", "json"):
        return _FOXGLOVE_ROLE.get(info.schema_name)
    return None


def _ns(stamp: Any) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _ros_pose(m: Any, log_ns: int) -> list[tuple]:
    p, q = m.pose.position, m.pose.orientation
    return [(_ns(m.header.stamp), log_ns, m.header.frame_id, p.x, p.y, p.z, q.x, q.y, q.z, q.w)]


def _ros_tf(m: Any, log_ns: int) -> list[tuple]:
    rows = []
    for ts in m.transforms:
        p, q = ts.transform.translation, ts.transform.rotation
        rows.append(
            (
                ts.header.frame_id,
                ts.child_frame_id,
                _ns(ts.header.stamp),
                log_ns,
                p.x,
                p.y,
                p.z,
                q.x,
                q.y,
                q.z,
                q.w,
            )
        )
    return rows


def _ros_wrench(m: Any, log_ns: int) -> list[tuple]:
    f, tq = m.wrench.force, m.wrench.torque
    return [(_ns(m.header.stamp), log_ns, m.header.frame_id, f.x, f.y, f.z, tq.x, tq.y, tq.z)]


def _ros_bool(m: Any, log_ns: int) -> list[tuple]:
    return [(log_ns, log_ns, bool(m.data))]


def _ros_joint_state(m: Any, log_ns: int) -> list[tuple]:
    return [(_ns(m.header.stamp), log_ns, tuple(m.name), tuple(m.position))]


def _one(fn: Callable[[Any, int], tuple]) -> Callable[[Any, int], list[tuple]]:
    return lambda m, log_ns: [fn(m, log_ns)]


def row_function(info: ChannelInfo) -> Callable[[Any, int], list[tuple]]:
    """Extractor ``(decoded_message, log_ns) -> rows`` for a channel with a role.

    Row layouts (``stamp_ns`` = header stamp, ``log_ns`` = MCAP log time):

    - pose: ``(stamp_ns, log_ns, frame_id, px, py, pz, qx, qy, qz, qw)``
    - tf: ``(parent, child, stamp_ns, log_ns, px, py, pz, qx, qy, qz, qw)``
    - wrench: ``(stamp_ns, log_ns, frame_id, fx, fy, fz, tx, ty, tz)``
    - bool: ``(log_ns, log_ns, value)`` (``std_msgs/Bool`` has no header)
    - joint_state: ``(stamp_ns, log_ns, names, positions)``
    """
    role = role_of(info)
    if info.schema_encoding == "ros2msg":
        return {
            "pose": _ros_pose,
            "tf": _ros_tf,
            "wrench": _ros_wrench,
            "bool": _ros_bool,
            "joint_state": _ros_joint_state,
        }[role]  # type: ignore[index]
    if info.message_encoding == "protobuf":
        return _one(foxglove.pose_row_protobuf) if role == "pose" else foxglove.tf_rows_protobuf
    return _one(foxglove.pose_row_json) if role == "pose" else foxglove.tf_rows_json
