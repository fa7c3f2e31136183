"""What a recording holds, for ``sctlearn info``: topics with schema, encoding and count,
duration, and the topics auto-detection would pick for each role."""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

from sctlearn.io.load import TABLE_SUFFIXES
from sctlearn.io.mcap_read import RecordingIndex, scan_recording
from sctlearn.io.tf_tree import suggest_ee_frame
from sctlearn.io.topics import candidates, detect_topics

__all__ = ["inspect_recording"]


def inspect_recording(
    path: str | os.PathLike[str],
    *,
    pose_topic: str | None = None,
    allow_truncated: bool = False,
    format: str | None = None,  # noqa: A002 - mirrors --format
    columns: str | None = None,
    rate: float | None = None,
    bag: bool = False,
    key: str | None = None,
) -> dict[str, Any]:
    """Summarise one recording (MCAP file, rosbag2 directory, or table file).

    ``bag=True`` reads a directory without ``metadata.yaml`` as one rosbag2 recording;
    ``key`` names the array of a ``.npz`` / ``.mat`` table.

    Returns
    -------
    dict
        ``{"path", "duration_s", "topics": [{"name", "schema", "encoding",
        "schema_encoding", "count"}], "pose_topic", "wrench_topic", "trigger_topic",
        "gripper_topic", "tf_topics", "tf_frames": [{"parent", "child", "count", "static"}],
        "suggested_frame", "n_poses", "truncated", "n_files", "warnings"}``.
        ``tf_frames`` lists the ``/tf`` edges (``count`` = distinct stamps);
        ``suggested_frame`` is, for a recording without a pose topic, the ``--frame`` that
        likely gives end-effector poses (:func:`~sctlearn.io.tf_tree.suggest_ee_frame`).
        ``count`` is None only when unknown; ambiguous roles are None with a warning. For a
        table file ``topics`` is empty and ``n_demos``, ``has_orientation``, ``has_wrench``
        and ``notes`` describe its demonstrations.
    """
    p = Path(path)
    if p.is_file() and p.suffix.lower() in TABLE_SUFFIXES:
        return _inspect_table(p, format=format, columns=columns, rate=rate, key=key)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        index = scan_recording(p, allow_truncated=allow_truncated, bag=bag)
    found = detect_topics(index, pose_topic)
    notes = list(dict.fromkeys([*index.notes, *found["notes"], *(str(w.message) for w in caught)]))
    pose = found["pose"]
    tf_topics = [c.topic for c in candidates(index, "tf")]
    tf_frames, suggested, tf_notes = _tf_summary(index, tf_topics, want_hint=pose is None)
    notes = list(dict.fromkeys([*notes, *tf_notes]))
    return {
        "path": str(p),
        "duration_s": index.duration_s,
        "topics": [
            {
                "name": c.topic,
                "schema": c.schema_name,
                "encoding": c.message_encoding,
                "schema_encoding": c.schema_encoding,
                "count": c.count,
            }
            for c in sorted(index.channels.values(), key=lambda c: c.topic)
        ],
        "pose_topic": pose,
        "wrench_topic": found["wrench"],
        "trigger_topic": found["bool"],
        "gripper_topic": found["joint_state"],
        "tf_topics": tf_topics,
        "tf_frames": tf_frames,
        "suggested_frame": suggested,
        "n_poses": index.channels[pose].count if pose else None,
        "truncated": index.truncated,
        "n_files": len(index.files),
        "warnings": notes,
    }


def _tf_summary(
    index: RecordingIndex, tf_topics: list[str], *, want_hint: bool
) -> tuple[list[dict[str, Any]], str | None, list[str]]:
    """The ``/tf`` edges (parent, child, sample count, static) and the ``--frame`` hint."""
    if not tf_topics:
        return [], None, []
    from sctlearn.io.load import _Loader

    loader = _Loader(index, "log")
    tree = loader._tree(loader._read(tf_topics, set()), tf_topics)
    frames = [
        {"parent": e.parent, "child": e.child, "count": int(e.t.shape[0]), "static": e.static}
        for e in sorted(tree.edges.values(), key=lambda e: (e.parent, e.child))
    ]
    suggested = suggest_ee_frame(tree)[0] if want_hint else None
    return frames, suggested, [*loader.notes, *tree.notes]


def _inspect_table(p: Path, **kw: Any) -> dict[str, Any]:
    from sctlearn.io.tabular import load_tables

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        demos = load_tables(p, **kw)
    return {
        "path": str(p),
        "duration_s": float(sum(d.duration for d in demos)),
        "topics": [],
        "pose_topic": None,
        "wrench_topic": None,
        "trigger_topic": None,
        "gripper_topic": None,
        "tf_topics": [],
        "tf_frames": [],
        "suggested_frame": None,
        "n_poses": int(sum(d.n for d in demos)),
        "n_demos": len(demos),
        "has_orientation": all(d.has_orientation for d in demos),
        "has_wrench": all(d.has_wrench for d in demos),
        "truncated": False,
        "n_files": 1,
        "notes": list(dict.fromkeys(n for d in demos for n in d.source.notes)),
        "warnings": list(dict.fromkeys(str(w.message) for w in caught)),
    }
