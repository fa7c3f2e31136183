"""Helpers for the I/O tests: build MCAP files record by record with the plain mcap writer."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2._dynamic import serialize_dynamic

from sctlearn.io.ros2_msgs import SCHEMAS


def cdr_encoder(type_name: str, schema_text: str | None = None) -> Callable[[dict], bytes]:
    """CDR encoder for a ros2msg type (``schema_text`` defaults to ours)."""
    text = schema_text or SCHEMAS[type_name]
    return serialize_dynamic(type_name, text)[type_name]


def pose_fields(p, q) -> dict:
    """``{"position": {x, y, z}, "orientation": {x, y, z, w}}`` (ROS and foxglove alike)."""
    return {
        "position": dict(zip("xyz", map(float, p), strict=True)),
        "orientation": dict(zip("xyzw", map(float, q), strict=True)),
    }


def pose_msg(ns: int, frame: str, p, q) -> dict:
    return {
        "header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": frame},
        "pose": pose_fields(p, q),
    }


def tf_msg(ns: int, parent: str, child: str, p, q) -> dict:
    return {
        "transforms": [
            {
                "header": {
                    "stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9},
                    "frame_id": parent,
                },
                "child_frame_id": child,
                "transform": {
                    "translation": dict(zip("xyz", map(float, p), strict=True)),
                    "rotation": dict(zip("xyzw", map(float, q), strict=True)),
                },
            }
        ]
    }


class RawMcap:
    """Write channels of raw messages with full control over the file layout."""

    def __init__(
        self,
        path: Path,
        *,
        chunked: bool = True,
        summary: bool = True,
        compression: CompressionType = CompressionType.ZSTD,
        chunk_size: int = 1 << 20,
        profile: str = "ros2",
    ) -> None:
        self.path = path
        self.fh = open(path, "wb")
        kw = {}
        if not summary:
            kw = dict(
                index_types=IndexType.NONE,
                repeat_channels=False,
                repeat_schemas=False,
                use_statistics=False,
                use_summary_offsets=False,
            )
        self.w = Writer(
            self.fh, chunk_size=chunk_size, compression=compression, use_chunking=chunked, **kw
        )
        self.w.start(profile=profile, library="sctlearn-tests")
        self.channels: dict[str, int] = {}

    def channel(
        self,
        topic: str,
        schema_name: str,
        schema_encoding: str,
        schema_data: bytes,
        message_encoding: str,
    ) -> int:
        sid = self.w.register_schema(schema_name, schema_encoding, schema_data)
        cid = self.w.register_channel(topic, message_encoding, sid)
        self.channels[topic] = cid
        return cid

    def ros2_channel(
        self,
        topic: str,
        type_name: str,
        schema_name: str | None = None,
        schema_text: str | None = None,
    ) -> int:
        text = schema_text if schema_text is not None else SCHEMAS[type_name]
        return self.channel(topic, schema_name or type_name, "ros2msg", text.encode(), "cdr")

    def json_channel(self, topic: str, schema_name: str) -> int:
        return self.channel(topic, schema_name, "jsonschema", b"{}", "json")

    def add(self, topic: str, log_ns: int, data: bytes | dict) -> None:
        if isinstance(data, dict):
            data = json.dumps(data).encode()
        self.w.add_message(
            self.channels[topic], log_time=int(log_ns), data=data, publish_time=int(log_ns)
        )

    def unsupported_pose_channels(self) -> None:
        """Two PoseStamped topics sctlearn cannot decode: ``/idl_pose`` (a ros2idl schema) and
        ``/fb_pose`` (flatbuffer encoding), one message each."""
        self.channel(
            "/idl_pose", "geometry_msgs/msg/PoseStamped", "ros2idl", b"module x {};", "cdr"
        )
        self.add("/idl_pose", 1_700_000_000_000_000_000, b"\x00\x01\x00\x00")
        self.channel("/fb_pose", "geometry_msgs/msg/PoseStamped", "flatbuffer", b"..", "flatbuffer")
        self.add("/fb_pose", 1_700_000_000_000_000_000, b"1234")

    def poses(self, t_ns, p, q, topic: str = "/pose", frame: str = "world") -> Path:
        """Write a PoseStamped channel (header stamp = log time ``t_ns``) and close the file."""
        self.ros2_channel(topic, "geometry_msgs/msg/PoseStamped")
        enc = cdr_encoder("geometry_msgs/msg/PoseStamped")
        for ns, pi, qi in zip(t_ns, p, q, strict=True):
            self.add(topic, int(ns), enc(pose_msg(int(ns), frame, pi, qi)))
        return self.close()

    def close(self) -> Path:
        self.w.finish()
        self.fh.close()
        return self.path


@pytest.fixture
def raw_mcap(tmp_path) -> Callable[..., RawMcap]:
    def make(name: str = "raw.mcap", **kw) -> RawMcap:
        return RawMcap(tmp_path / name, **kw)

    return make


@pytest.fixture
def unlinked_tf_mcap(tmp_path) -> Path:
    """Five identity poses on /ee_pose with a /tf tree where 'table' hangs under 'world' but
    'mug' under 'camera', which is not linked to 'world'."""
    from sctlearn import se3
    from sctlearn.io import Ros2McapWriter

    n = 5
    t = np.arange(n) * 0.1
    path = tmp_path / "tf.mcap"
    with Ros2McapWriter(path) as w:
        w.write_pose("/ee_pose", t, se3.identity(n))
        w.write_tf(t, "world", "table", se3.identity(n))
        w.write_tf(t, "camera", "mug", se3.identity(n))
    return path


@pytest.fixture
def unit_quats(rng) -> Callable[[int], np.ndarray]:
    def make(n: int) -> np.ndarray:
        q = rng.normal(size=(n, 4))
        return q / np.linalg.norm(q, axis=1, keepdims=True)

    return make


@pytest.fixture
def msgs():
    """The message-building helpers of this module (test modules cannot import conftest)."""
    from types import SimpleNamespace

    return SimpleNamespace(
        cdr_encoder=cdr_encoder, pose_msg=pose_msg, pose_fields=pose_fields, tf_msg=tf_msg
    )
