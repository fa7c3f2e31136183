"""Field access for Foxglove schemas (``foxglove.PoseInFrame``, ``foxglove.FrameTransform``,
``foxglove.FrameTransforms``) in both protobuf and JSON encodings.

Each ``*_rows`` function turns one decoded message into flat row tuples that
:mod:`sctlearn.io.collect` stacks into arrays once per topic.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "POSE_TYPES",
    "TF_TYPES",
    "pose_row_protobuf",
    "pose_row_json",
    "tf_rows_protobuf",
    "tf_rows_json",
]

POSE_TYPES = frozenset({"foxglove.PoseInFrame"})
TF_TYPES = frozenset({"foxglove.FrameTransform", "foxglove.FrameTransforms"})


def _ns_proto(ts: Any) -> int:
    return int(ts.seconds) * 1_000_000_000 + int(ts.nanos)


def _ns_json(ts: Any) -> int | None:
    if not isinstance(ts, dict):
        return None
    sec = ts.get("sec", ts.get("seconds", 0))
    nsec = ts.get("nsec", ts.get("nanos", ts.get("nanosec", 0)))
    return int(sec) * 1_000_000_000 + int(nsec)


def _xyz(d: Any, default: float = 0.0) -> tuple[float, float, float]:
    d = d or {}
    return (float(d.get("x", default)), float(d.get("y", default)), float(d.get("z", default)))


def _xyzw(d: Any) -> tuple[float, float, float, float]:
    d = d or {}
    return (
        float(d.get("x", 0.0)),
        float(d.get("y", 0.0)),
        float(d.get("z", 0.0)),
        float(d.get("w", 1.0)),
    )


def pose_row_protobuf(m: Any, log_ns: int) -> tuple:
    """``(stamp_ns, log_ns, frame_id, px, py, pz, qx, qy, qz, qw)`` from a PoseInFrame."""
    p, q = m.pose.position, m.pose.orientation
    stamp = _ns_proto(m.timestamp) if m.HasField("timestamp") else log_ns
    return (stamp, log_ns, m.frame_id, p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def pose_row_json(m: dict, log_ns: int) -> tuple:
    """Same as :func:`pose_row_protobuf` for a JSON PoseInFrame."""
    stamp = _ns_json(m.get("timestamp"))
    pose = m.get("pose") or {}
    return (
        log_ns if stamp is None else stamp,
        log_ns,
        str(m.get("frame_id", "")),
        *_xyz(pose.get("position")),
        *_xyzw(pose.get("orientation")),
    )


def _tf_proto(t: Any, log_ns: int) -> tuple:
    p, q = t.translation, t.rotation
    stamp = _ns_proto(t.timestamp) if t.HasField("timestamp") else log_ns
    return (t.parent_frame_id, t.child_frame_id, stamp, log_ns, p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def tf_rows_protobuf(m: Any, log_ns: int) -> list[tuple]:
    """``(parent, child, stamp_ns, log_ns, px, py, pz, qx, qy, qz, qw)`` rows from a
    FrameTransform or FrameTransforms."""
    if hasattr(m, "transforms"):
        return [_tf_proto(t, log_ns) for t in m.transforms]
    return [_tf_proto(m, log_ns)]


def _tf_json(t: dict, log_ns: int) -> tuple:
    stamp = _ns_json(t.get("timestamp"))
    return (
        str(t.get("parent_frame_id", "")),
        str(t.get("child_frame_id", "")),
        log_ns if stamp is None else stamp,
        log_ns,
        *_xyz(t.get("translation")),
        *_xyzw(t.get("rotation")),
    )


def tf_rows_json(m: dict, log_ns: int) -> list[tuple]:
    """Same as :func:`tf_rows_protobuf` for JSON messages."""
    if "transforms" in m:
        return [_tf_json(t, log_ns) for t in m["transforms"]]
    return [_tf_json(m, log_ns)]
