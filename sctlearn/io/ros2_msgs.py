"""ROS 2 message definitions (``ros2msg`` schema texts) for the messages sctlearn writes.

An MCAP ``ros2msg`` schema is the message's ``.msg`` text followed by the definitions of every
nested type, each introduced by a line of 80 ``=`` and ``MSG: pkg/Type`` — the layout
``ros2 bag record`` produces, so that ``ros2 bag`` and Foxglove read our files as their own.
"""

from __future__ import annotations

__all__ = [
    "SCHEMAS",
    "schema_text",
    "POSE_TYPES",
    "TF_TYPES",
    "WRENCH_TYPES",
    "BOOL_TYPES",
    "JOINT_STATE_TYPES",
    "normalize_type_name",
]

_SEP = "=" * 80

_DEFS: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": ("float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    "geometry_msgs/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\nPose pose\n",
    "geometry_msgs/Transform": "Vector3 translation\nQuaternion rotation\n",
    "geometry_msgs/TransformStamped": (
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
    ),
    "geometry_msgs/Wrench": "Vector3 force\nVector3 torque\n",
    "geometry_msgs/WrenchStamped": "std_msgs/Header header\nWrench wrench\n",
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
    "std_msgs/Bool": "bool data\n",
    "std_msgs/String": "string data\n",
    "sensor_msgs/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n"
    ),
}

#: Nested types of each top-level type, in the order they are appended.
_DEPS: dict[str, tuple[str, ...]] = {
    "geometry_msgs/PoseStamped": (
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
    ),
    "geometry_msgs/WrenchStamped": (
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Wrench",
        "geometry_msgs/Vector3",
    ),
    "tf2_msgs/TFMessage": (
        "geometry_msgs/TransformStamped",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3",
        "geometry_msgs/Quaternion",
    ),
    "std_msgs/Bool": (),
    "std_msgs/String": (),
    "sensor_msgs/JointState": ("std_msgs/Header", "builtin_interfaces/Time"),
}


def normalize_type_name(name: str) -> str:
    """``pkg/msg/Type`` → ``pkg/Type`` (old bags write the short form)."""
    parts = name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return f"{parts[0]}/{parts[2]}"
    return name


def schema_text(short_name: str) -> str:
    """The full ``ros2msg`` schema text of ``short_name`` (``pkg/Type``) with nested types."""
    chunks = [_DEFS[short_name]]
    for dep in _DEPS[short_name]:
        chunks.append(f"{_SEP}\nMSG: {dep}\n{_DEFS[dep]}")
    return "".join(chunks)


#: Full type name (``pkg/msg/Type``) → schema text, for every type the writer registers.
SCHEMAS: dict[str, str] = {
    f"{k.split('/')[0]}/msg/{k.split('/')[1]}": schema_text(k) for k in _DEPS
}

# Short type names recognised by the reader for each role.
POSE_TYPES = frozenset({"geometry_msgs/PoseStamped"})
TF_TYPES = frozenset({"tf2_msgs/TFMessage"})
WRENCH_TYPES = frozenset({"geometry_msgs/WrenchStamped"})
BOOL_TYPES = frozenset({"std_msgs/Bool"})
JOINT_STATE_TYPES = frozenset({"sensor_msgs/JointState"})
