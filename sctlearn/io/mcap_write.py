"""Write standard ROS 2 MCAP files (``ros2msg`` schemas, CDR) — readable by ``ros2 bag`` and
Foxglove — from arrays or a :class:`~sctlearn.io.demonstration.Demonstration`.

Header stamps and MCAP log times are both set to the sample time ``t``, so a file we write
reads back the same with either time base. Foxglove protobuf messages (e.g.
``foxglove.SceneUpdate``) can be written into the same file with
:meth:`Ros2McapWriter.write_protobuf`.
"""

from __future__ import annotations

import os
from contextlib import ExitStack
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import numpy.typing as npt
from mcap.writer import CompressionType
from mcap_ros2.writer import Writer as Ros2Writer

from sctlearn import se3
from sctlearn.errors import DataError
from sctlearn.io.atomic import atomic_path
from sctlearn.io.demonstration import Demonstration
from sctlearn.io.ros2_msgs import SCHEMAS

__all__ = ["Ros2McapWriter", "write_demonstration"]

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def _ns(t: npt.ArrayLike) -> np.ndarray:
    """Seconds → integer nanoseconds (int64), rounded.

    MCAP log times are unsigned and ROS 2 stamps have 32-bit seconds, so times must lie in
    ``[0, 2**31)`` s.
    """
    t_arr = np.asarray(t, dtype=np.float64)
    if t_arr.size and (not np.all(np.isfinite(t_arr)) or t_arr.min() < 0 or t_arr.max() >= 2**31):
        raise DataError(
            f"MCAP times must be finite and within [0, 2**31) s, got [{t_arr.min()}, {t_arr.max()}]"
        )
    return np.round(t_arr * 1e9).astype(np.int64)


def _stamp(ns: int, frame_id: str) -> dict[str, Any]:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": frame_id}


def _batch(t: npt.ArrayLike, X: npt.ArrayLike, tail: tuple[int, ...], what: str):
    """Broadcast one sample or a batch to ``(N,)`` times and ``(N, *tail)`` values."""
    t_arr = np.atleast_1d(np.asarray(t, dtype=np.float64))
    X_arr = np.asarray(X, dtype=np.float64)
    if X_arr.shape == tail:
        X_arr = X_arr[None]
    if X_arr.shape[1:] != tail or X_arr.shape[0] != t_arr.shape[0]:
        raise DataError(
            f"{what}: expected {t_arr.shape[0]} samples of shape {tail}, got {X_arr.shape}"
        )
    if not np.all(np.isfinite(X_arr)) or not np.all(np.isfinite(t_arr)):
        raise DataError(f"{what}: contains NaN or inf")
    return t_arr, X_arr


class Ros2McapWriter:
    """A ROS 2 MCAP file being written; use as a context manager.

    The file appears at ``path`` only when the block exits without error (written to a
    temporary file beside it, then renamed).

    Parameters
    ----------
    path : str or PathLike
        Output ``.mcap`` file.
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size : int
        Target chunk size in bytes.

    Examples
    --------
    >>> with Ros2McapWriter("/tmp/x.mcap") as w:          # doctest: +SKIP
    ...     w.write_pose("/ee_pose", t, H, "world")
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        compression: str = "zstd",
        chunk_size: int = 1024 * 1024,
    ) -> None:
        self.path = Path(path)
        self._compression = _COMPRESSION[compression]
        self._chunk_size = chunk_size
        self._stack: ExitStack | None = None
        self._w: Ros2Writer | None = None
        self._schemas: dict[str, Any] = {}
        self._proto_channels: dict[str, int] = {}
        self._proto_schemas: dict[str, int] = {}

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> Ros2McapWriter:
        self._stack = ExitStack()
        tmp = self._stack.enter_context(atomic_path(self.path))
        self._tmp = tmp
        fh = self._stack.enter_context(open(tmp, "wb"))
        self._w = Ros2Writer(fh, chunk_size=self._chunk_size, compression=self._compression)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        assert self._stack is not None and self._w is not None
        try:
            if exc_type is None:
                self._w.finish()
        finally:
            self._stack.__exit__(exc_type, exc, tb)
            self._stack = None
            self._w = None

    @property
    def _writer(self) -> Ros2Writer:
        if self._w is None:
            raise RuntimeError("Ros2McapWriter must be used inside a 'with' block")
        return self._w

    def _schema(self, type_name: str) -> Any:
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_msgdef(type_name, SCHEMAS[type_name])
        return self._schemas[type_name]

    def _write(self, topic: str, type_name: str, msgs: list[dict], ns: np.ndarray) -> None:
        schema = self._schema(type_name)
        w = self._writer
        for msg, n in zip(msgs, ns.tolist(), strict=True):
            w.write_message(topic, schema, msg, log_time=n, publish_time=n)

    # ------------------------------------------------------------------ messages
    def write_pose(
        self, topic: str, t: npt.ArrayLike, H: npt.ArrayLike, frame_id: str = "world"
    ) -> None:
        """``geometry_msgs/msg/PoseStamped`` messages.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times, seconds (header stamp and log time).
        H : ndarray, shape (4, 4) or (N, 4, 4)
            Poses ``ee2frame_id``, metres.
        """
        t_arr, H_arr = _batch(t, H, (4, 4), f"write_pose {topic}")
        p, q = se3.pq_from_poses(H_arr)
        ns = _ns(t_arr)
        msgs = [
            {
                "header": _stamp(n, frame_id),
                "pose": {
                    "position": {"x": pi[0], "y": pi[1], "z": pi[2]},
                    "orientation": {"x": qi[0], "y": qi[1], "z": qi[2], "w": qi[3]},
                },
            }
            for n, pi, qi in zip(ns.tolist(), p.tolist(), q.tolist(), strict=True)
        ]
        self._write(topic, "geometry_msgs/msg/PoseStamped", msgs, ns)

    def write_wrench(
        self, topic: str, t: npt.ArrayLike, W: npt.ArrayLike, frame_id: str = "world"
    ) -> None:
        """``geometry_msgs/msg/WrenchStamped``; ``W`` is ``(6,)`` or ``(N, 6)``
        ``[fx, fy, fz, tx, ty, tz]`` in N and N·m."""
        t_arr, W_arr = _batch(t, W, (6,), f"write_wrench {topic}")
        ns = _ns(t_arr)
        msgs = [
            {
                "header": _stamp(n, frame_id),
                "wrench": {
                    "force": {"x": w[0], "y": w[1], "z": w[2]},
                    "torque": {"x": w[3], "y": w[4], "z": w[5]},
                },
            }
            for n, w in zip(ns.tolist(), W_arr.tolist(), strict=True)
        ]
        self._write(topic, "geometry_msgs/msg/WrenchStamped", msgs, ns)

    def write_bool(self, topic: str, t: npt.ArrayLike, value: Any) -> None:
        """``std_msgs/msg/Bool``; ``t`` and ``value`` scalars or equal-length sequences."""
        t_arr = np.atleast_1d(np.asarray(t, dtype=np.float64))
        v = np.broadcast_to(np.asarray(value, dtype=bool), t_arr.shape)
        ns = _ns(t_arr)
        self._write(topic, "std_msgs/msg/Bool", [{"data": bool(x)} for x in v.tolist()], ns)

    def write_string(self, topic: str, t: npt.ArrayLike, text: str | list[str]) -> None:
        """``std_msgs/msg/String``; ``t`` and ``text`` scalars or equal-length sequences."""
        t_arr = np.atleast_1d(np.asarray(t, dtype=np.float64))
        texts = [text] * t_arr.shape[0] if isinstance(text, str) else list(text)
        if len(texts) != t_arr.shape[0]:
            raise DataError(f"write_string {topic}: {len(texts)} texts for {t_arr.shape[0]} times")
        self._write(topic, "std_msgs/msg/String", [{"data": str(x)} for x in texts], _ns(t_arr))

    def write_joint_state(
        self,
        topic: str,
        t: npt.ArrayLike,
        names: list[str],
        positions: npt.ArrayLike,
        frame_id: str = "",
    ) -> None:
        """``sensor_msgs/msg/JointState``; ``positions`` is ``(J,)`` or ``(N, J)`` for
        ``len(names) == J`` joints."""
        names = list(names)
        t_arr, P = _batch(t, positions, (len(names),), f"write_joint_state {topic}")
        ns = _ns(t_arr)
        msgs = [
            {
                "header": _stamp(n, frame_id),
                "name": names,
                "position": row,
                "velocity": [],
                "effort": [],
            }
            for n, row in zip(ns.tolist(), P.tolist(), strict=True)
        ]
        self._write(topic, "sensor_msgs/msg/JointState", msgs, ns)

    def write_tf(
        self,
        t: npt.ArrayLike,
        parent: str,
        child: str,
        H: npt.ArrayLike,
        static: bool = False,
    ) -> None:
        """``tf2_msgs/msg/TFMessage`` on ``/tf`` (or ``/tf_static``), one transform per message.

        ``H`` is ``child2parent`` ``(4, 4)`` or ``(N, 4, 4)`` (the ROS convention: the
        transform's translation is the child origin in the parent frame).
        """
        t_arr, H_arr = _batch(t, H, (4, 4), f"write_tf {parent}->{child}")
        p, q = se3.pq_from_poses(H_arr)
        ns = _ns(t_arr)
        msgs = [
            {
                "transforms": [
                    {
                        "header": _stamp(n, parent),
                        "child_frame_id": child,
                        "transform": {
                            "translation": {"x": pi[0], "y": pi[1], "z": pi[2]},
                            "rotation": {"x": qi[0], "y": qi[1], "z": qi[2], "w": qi[3]},
                        },
                    }
                ]
            }
            for n, pi, qi in zip(ns.tolist(), p.tolist(), q.tolist(), strict=True)
        ]
        self._write("/tf_static" if static else "/tf", "tf2_msgs/msg/TFMessage", msgs, ns)

    def write_protobuf(self, topic: str, t: float, message: Any) -> None:
        """A protobuf message (e.g. ``foxglove.SceneUpdate`` from foxglove-schemas-protobuf)
        with its FileDescriptorSet schema, log time ``t`` seconds."""
        from mcap_protobuf.schema import register_schema

        raw = self._writer._writer  # the underlying mcap.writer.Writer of mcap-ros2-support
        type_name = type(message).DESCRIPTOR.full_name
        if topic not in self._proto_channels:
            if type_name not in self._proto_schemas:
                self._proto_schemas[type_name] = register_schema(raw, type(message))
            self._proto_channels[topic] = raw.register_channel(
                topic=topic,
                message_encoding="protobuf",
                schema_id=self._proto_schemas[type_name],
            )
        t_arr = np.asarray(t, dtype=np.float64)
        if t_arr.size != 1:
            raise DataError(f"write_protobuf {topic}: one message per call, t must be a scalar")
        n = int(_ns(t_arr.reshape(1))[0])
        raw.add_message(
            channel_id=self._proto_channels[topic],
            log_time=n,
            publish_time=n,
            data=message.SerializeToString(),
        )


def write_demonstration(
    demo: Demonstration,
    path: str | os.PathLike[str],
    *,
    pose_topic: str = "/ee_pose",
    wrench_topic: str = "/ee_wrench",
    trigger_topic: str = "/trigger",
    gripper_topic: str = "/gripper/joint_states",
    world_frame: str = "world",
    compression: str = "zstd",
) -> Path:
    """Write a demonstration as a ROS 2 MCAP file.

    Writes poses (``PoseStamped`` in ``world_frame``), wrench (``WrenchStamped``, if any),
    the trigger as ``std_msgs/Bool`` (sparse: ``False`` at the first sample, ``True`` at each
    trigger time and ``False`` 1 ms later, so each trigger is one rising edge), the gripper
    as a one-joint ``JointState`` named ``gripper``, and each object pose on ``/tf``
    (``world_frame`` → object name).

    Returns
    -------
    Path
        The written file.
    """
    path = Path(path)
    with Ros2McapWriter(path, compression=compression) as w:
        w.write_pose(pose_topic, demo.t, demo.poses, world_frame)
        if demo.wrench is not None:
            w.write_wrench(wrench_topic, demo.t, demo.wrench, world_frame)
        # Sparse trigger: False at the start, True at each press, False 1 ms after it.
        tk = demo.triggers
        t_bool = np.concatenate([[demo.t[0]], tk, tk + 1e-3])
        v_bool = np.concatenate([[False], np.ones(tk.shape[0], bool), np.zeros(tk.shape[0], bool)])
        order = np.argsort(t_bool, kind="stable")
        w.write_bool(trigger_topic, t_bool[order], v_bool[order])
        if demo.gripper is not None:
            w.write_joint_state(gripper_topic, demo.t, ["gripper"], demo.gripper[:, None])
        for name, P in demo.objects.items():
            w.write_tf(demo.t, world_frame, name, P)
    return path
