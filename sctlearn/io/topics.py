"""Choosing topics by role: an explicit name is checked, otherwise auto-detection by schema.

Real topic names vary by robot (``/tcp_pose_broadcaster/pose``,
``/franka_robot_state_broadcaster/current_pose``, …), so a role is filled from the schema when
exactly one channel fits; several candidates or none raise a :class:`TopicError` that lists
what was found. Channels known to hold no messages are never candidates.
"""

from __future__ import annotations

from sctlearn.errors import TopicError, UnsupportedSchemaError
from sctlearn.io.collect import role_of
from sctlearn.io.mcap_read import ChannelInfo, RecordingIndex

__all__ = [
    "ROLE_TYPES",
    "ROLE_FLAGS",
    "candidates",
    "select_topic",
    "detect_topics",
    "pose_like_topics",
    "MAX_LISTED",
]

ROLE_TYPES = {
    "pose": "geometry_msgs/msg/PoseStamped or foxglove.PoseInFrame",
    "tf": "tf2_msgs/msg/TFMessage or foxglove.FrameTransform(s)",
    "wrench": "geometry_msgs/msg/WrenchStamped",
    "bool": "std_msgs/msg/Bool",
    "joint_state": "sensor_msgs/msg/JointState",
}
ROLE_FLAGS = {
    "pose": "--pose-topic",
    "wrench": "--wrench-topic",
    "bool": "--trigger-topic",
    "joint_state": "--gripper-topic",
}
_ROLE_WORDS = {"pose": "pose", "wrench": "wrench", "bool": "trigger", "joint_state": "gripper"}
#: Name hints used to pick one of several trigger / gripper candidates.
_HINTS = {"bool": ("trigger", "button"), "joint_state": ("gripper", "finger", "hand")}


#: Most topics named in one error message (the rest are counted).
MAX_LISTED = 5
#: Parts of schema names that look like poses, for the "no pose topic" message.
_POSE_LIKE = ("pose", "transform", "odometry", "odom")


def pose_like_topics(index: RecordingIndex, limit: int = MAX_LISTED) -> str:
    """Topics whose schema looks like a pose (``PoseWithCovarianceStamped``, ``Odometry``,
    ``TransformStamped``…) for an error message: at most ``limit`` named, the rest counted;
    says so when none has one."""
    chs = sorted(
        (
            c
            for c in index.channels.values()
            if any(w in (c.schema_name or "").lower() for w in _POSE_LIKE)
        ),
        key=lambda c: c.topic,
    )
    if not chs:
        n = len(index.channels)
        return (
            "the only topic has no pose-like schema"
            if n == 1
            else (f"none of the {n} topics has a pose-like schema")
        )
    more = f" and {len(chs) - limit} more" if len(chs) > limit else ""
    return f"topics with a pose-like schema: {_line(chs[:limit])}{more}"


def _closest_topics(index: RecordingIndex, name: str, role: str) -> str:
    """For an unknown explicit topic: the closest names and the topics that fit the role."""
    import difflib

    close = difflib.get_close_matches(name, sorted(index.channels), n=3, cutoff=0.6)
    fits = [c.topic for c in candidates(index, role)][:MAX_LISTED]
    parts = []
    if close:
        parts.append("did you mean " + " or ".join(close) + "?")
    if fits:
        parts.append(f"{ROLE_TYPES[role]} topics: {', '.join(fits)}")
    else:
        parts.append(f"no topic has {ROLE_TYPES[role]}")
    return "; ".join(parts)


def _line(chs: list[ChannelInfo]) -> str:
    return ", ".join(f"{c.topic} ({c.schema_name})" for c in chs)


def candidates(index: RecordingIndex, role: str) -> list[ChannelInfo]:
    """Channels that can fill ``role`` and may hold messages, sorted by topic."""
    return sorted(
        (c for c in index.channels.values() if role_of(c) == role and c.count != 0),
        key=lambda c: c.topic,
    )


def select_topic(index: RecordingIndex, role: str, explicit: str | None) -> str | None:
    """The topic for ``role``: ``explicit`` (validated) or the auto-detected one.

    ``explicit=""`` disables the role. Auto-detection returns None when nothing fits, except
    that several pose or wrench candidates raise (a wrong guess would silently give wrong
    data). The gripper needs a gripper-like topic name (``gripper``, ``finger``, ``hand``:
    arms publish JointState too); among several triggers a name hint (``trigger``,
    ``button``) decides. No decision there means no topic.

    Raises
    ------
    TopicError
        Unknown explicit topic, or ambiguous pose/wrench candidates (listed).
    UnsupportedSchemaError
        An explicit topic whose schema cannot fill the role.
    """
    where = f"{index.path}: "
    if explicit == "":
        return None
    if explicit is not None:
        info = index.channels.get(explicit)
        if info is None:
            raise TopicError(
                f"{where}no topic {explicit!r} for the {_ROLE_WORDS.get(role, role)}; "
                f"{_closest_topics(index, explicit, role)}"
            )
        if role_of(info) != role:
            what = (
                "a ros2idl schema (not decodable)"
                if info.schema_encoding == "ros2idl"
                else (f"schema {info.schema_name or 'none'} ({info.message_encoding})")
            )
            raise UnsupportedSchemaError(
                f"{where}topic {explicit} has {what}; the {_ROLE_WORDS.get(role, role)} needs "
                f"{ROLE_TYPES[role]}"
            )
        return explicit
    cands = candidates(index, role)
    if role == "joint_state":  # arms publish JointState too: require a gripper-like name
        hinted = [c for c in cands if any(h in c.topic.lower() for h in _HINTS[role])]
        return hinted[0].topic if len(hinted) == 1 else None
    if len(cands) <= 1:
        return cands[0].topic if cands else None
    if role in _HINTS:
        hinted = [c for c in cands if any(h in c.topic.lower() for h in _HINTS[role])]
        if len(hinted) == 1:
            return hinted[0].topic
        if not hinted:
            return None
    raise TopicError(
        f"{where}{len(cands)} candidate {_ROLE_WORDS.get(role, role)} topics: {_line(cands)}; "
        f"choose one with {ROLE_FLAGS.get(role, '--' + role)}"
    )


def detect_topics(index: RecordingIndex, pose_topic: str | None = None) -> dict:
    """Auto-detection for ``sctlearn info``: never raises on ambiguity, returns
    ``{"pose": topic|None, "wrench": …, "bool": …, "joint_state": …, "notes": [...]}``."""
    out: dict = {"notes": []}
    for role, explicit in (
        ("pose", pose_topic),
        ("wrench", None),
        ("bool", None),
        ("joint_state", None),
    ):
        try:
            out[role] = select_topic(index, role, explicit)
        except TopicError as exc:
            if explicit is not None:
                raise
            out[role] = None
            out["notes"].append(str(exc))
    return out
