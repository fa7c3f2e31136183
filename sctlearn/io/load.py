"""Load demonstrations from MCAP recordings (files or rosbag2 directories) and tables.

:func:`load_demonstration` reads one recording in a single pass over the selected topics,
dispatching per channel (an undecodable channel becomes a note, never a failed read),
collects flat rows and converts them to arrays once, then checks and repairs the data
(:mod:`sctlearn.io.checks`), samples wrench, gripper and objects at the pose times, and
returns a :class:`~sctlearn.io.demonstration.Demonstration`.
"""

from __future__ import annotations

import logging
import os
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn._wording import plural
from sctlearn.errors import (
    ArgumentError,
    DataError,
    FrameError,
    InputFileError,
    SctlearnError,
    TopicError,
    UnsupportedSchemaError,
)
from sctlearn.io.checks import poses_from_arrays, require_samples
from sctlearn.io.collect import row_function
from sctlearn.io.demonstration import Demonstration, Provenance, clean_samples
from sctlearn.io.mcap_read import (
    ChannelDecoders,
    RecordingIndex,
    is_rosbag2_dir,
    iter_messages,
    scan_recording,
)
from sctlearn.io.tf_tree import TfTree, suggest_ee_frame
from sctlearn.io.topics import candidates, pose_like_topics, select_topic

__all__ = ["load_demonstration", "load_demonstrations", "TABLE_SUFFIXES", "expand_paths"]

log = logging.getLogger(__name__)

#: File name endings read by :mod:`sctlearn.io.tabular`.
TABLE_SUFFIXES = (".csv", ".tsv", ".txt", ".log", ".dat", ".npz", ".npy", ".mat")
TIME_BASES = ("header", "log")
#: Documentation files skipped when a folder is expanded (``SOURCE.txt`` beside the data).
_DOC_NAMES = ("README", "SOURCE", "LICENSE", "NOTICE", "CHANGELOG")


def load_demonstration(
    path: str | os.PathLike[str],
    *,
    pose_topic: str | None = None,
    wrench_topic: str | None = None,
    trigger_topic: str | None = None,
    gripper_topic: str | None = None,
    frame: str | None = None,
    object: str | None = None,  # noqa: A002 - mirrors the --object flag
    objects: Sequence[str] | None = None,
    time_base: str = "header",
    rate: float | None = None,
    columns: str | Sequence[str] | None = None,
    allow_truncated: bool = False,
    format: str | None = None,  # noqa: A002 - mirrors the --format flag
    bag: bool = False,
    key: str | None = None,
) -> Demonstration:
    """Read one demonstration from an MCAP file, a rosbag2 directory or a table.

    Parameters
    ----------
    path
        ``.mcap`` file, rosbag2 directory (``metadata.yaml`` + ``*_N.mcap`` splits; without
        ``metadata.yaml`` only with ``bag=True``), or a table (``.csv``, ``.txt``, ``.log``,
        ``.npz``, ``.npy``, ``.mat``; see
        :func:`sctlearn.io.tabular.load_table`).
    pose_topic
        End-effector pose topic (``PoseStamped`` or ``foxglove.PoseInFrame``). Default:
        the only such topic; several raise :class:`TopicError` listing them.
    wrench_topic, trigger_topic, gripper_topic
        ``WrenchStamped``, ``std_msgs/Bool`` and ``JointState`` topics; auto-detected when
        None, disabled with ``""``. The gripper opening is the sum of the positions of joints
        named like ``finger``/``gripper`` (all joints if none is).
    frame
        Take the end-effector pose from ``/tf`` instead (exclusive with ``pose_topic``):
        ``"tool0"`` is the pose of ``tool0`` in the root of its tf tree, ``"base:tool0"`` its
        pose in ``base``. Sampled at the stamps of the dynamic edges between the two.
    object, objects
        ``/tf`` frames whose poses to attach as objects (expressed in the demonstration
        frame). Default: every frame directly under the demonstration frame that is not on
        the end-effector chain. An unreachable requested frame raises :class:`FrameError`
        naming the missing link.
    time_base
        ``"header"`` (message header stamps, default) or ``"log"`` (MCAP log time).
        ``std_msgs/Bool`` has no header: in header mode its log times are shifted by the
        median (header − log) offset of the pose topic (of the dynamic ``/tf`` stamps when
        the pose comes from ``frame``).
    rate
        If given (Hz), resample the result uniformly (slerp for rotations). For tables
        without a timestamp column it is the file's sample rate.
    columns, format, key
        Column layout / named preset / array name (``.npz``, ``.mat``; the ``--key`` flag)
        for tables (see :mod:`sctlearn.io.tabular`); ``key`` is ignored for MCAP.
    allow_truncated
        Recover the messages before the cut of a truncated MCAP (with a warning) instead of
        raising :class:`TruncatedFileError`.
    bag
        Read a directory without ``metadata.yaml`` as one rosbag2 recording whose ``.mcap``
        files are its splits (the ``--bag`` flag). Default: such a directory is refused
        (it is a folder of separate recordings; see :func:`load_demonstrations`).

    Returns
    -------
    Demonstration
        ``t`` in seconds of the chosen time base, poses ``ee2frame`` where ``frame`` is the
        pose topic's ``frame_id`` (or the tf root).
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such file or directory")
    if p.is_file() and p.suffix.lower() in TABLE_SUFFIXES:
        from sctlearn.io.tabular import load_table

        return load_table(p, columns=columns, rate=rate, format=format, key=key)
    if time_base not in TIME_BASES:
        raise ArgumentError(f"time base must be 'header' or 'log', got {time_base!r}")
    if pose_topic is not None and frame is not None:
        raise ArgumentError("give either a pose topic or --frame (end-effector from /tf), not both")
    index = scan_recording(p, allow_truncated=allow_truncated, bag=bag)
    return _Loader(index, time_base).load(
        pose_topic=pose_topic,
        wrench_topic=wrench_topic,
        trigger_topic=trigger_topic,
        gripper_topic=gripper_topic,
        frame=frame,
        objects=_object_names(object, objects),
        rate=rate,
    )


def _object_names(obj: str | None, objs: Sequence[str] | None) -> list[str] | None:
    if obj is None and objs is None:
        return None
    names = list(objs or [])
    if obj is not None and obj not in names:
        names.insert(0, obj)
    return names


class _Loader:
    """One read of one recording (kept as a class only to share state between steps)."""

    def __init__(self, index: RecordingIndex, time_base: str) -> None:
        self.index = index
        self.time_base = time_base
        self.where = str(index.path)
        self.notes: list[str] = list(index.notes)
        self.topics: dict[str, str] = {}
        self.ref = "world"
        self.tf_offset = 0.0  # median (header - log) of dynamic /tf stamps, s

    # ------------------------------------------------------------------ reading
    def _read(self, topics: Iterable[str], required: set[str]) -> dict[str, list[tuple]]:
        """Rows per topic; an undecodable channel is a note unless it is in ``required``."""
        rows: dict[str, list[tuple]] = {t: [] for t in topics}
        decoders = ChannelDecoders()
        cache: dict[int, tuple[Any, ...]] = {}
        failures: Counter[str] = Counter()
        errors: dict[str, str] = {}
        for schema, ch, msg in iter_messages(self.index, rows):
            entry = cache.get(id(ch))
            if entry is None:
                info = self.index.channels[ch.topic]
                try:
                    dec = decoders.get(schema, ch, self.where)
                except UnsupportedSchemaError as exc:
                    if ch.topic in required:
                        raise
                    self.notes.append(f"{exc}; skipped")
                    dec = None
                entry = (dec, row_function(info), rows[ch.topic], ch)  # keep ch alive
                cache[id(ch)] = entry
            dec, fn, out, _ = entry
            if dec is None:
                continue
            try:
                out.extend(fn(dec(msg.data), msg.log_time))
            except Exception as exc:  # noqa: BLE001 - one bad message never stops the read
                failures[ch.topic] += 1
                errors.setdefault(ch.topic, f"{type(exc).__name__}: {exc}")
        for topic, n in failures.items():
            text = (
                f"{self.where}: topic {topic}: {plural(n, 'message')} could not be decoded "
                f"({errors[topic]})"
            )
            if topic in required and not rows[topic]:
                raise UnsupportedSchemaError(text)
            self.notes.append(text)
        return rows

    def _times(self, stamp_ns: NDArray[np.int64], log_ns: NDArray[np.int64], topic: str):
        if self.time_base == "header":
            if stamp_ns.size and not np.any(stamp_ns):
                self.notes.append(f"topic {topic}: header stamps are all zero; used log time")
                return log_ns * 1e-9
            return stamp_ns * 1e-9
        return log_ns * 1e-9

    # ------------------------------------------------------------------ main
    def load(
        self,
        *,
        pose_topic: str | None,
        wrench_topic: str | None,
        trigger_topic: str | None,
        gripper_topic: str | None,
        frame: str | None,
        objects: list[str] | None,
        rate: float | None,
    ) -> Demonstration:
        idx = self.index
        pose = None if frame is not None else select_topic(idx, "pose", pose_topic)
        if pose is None and frame is None:
            tf_hint = self._tf_hint([c.topic for c in candidates(idx, "tf")])
            raise TopicError(
                f"{self.where}: no pose topic (geometry_msgs/msg/PoseStamped or "
                f"foxglove.PoseInFrame) found; {pose_like_topics(idx)}; pass "
                f"--pose-topic{tf_hint}"
            )
        wrench = select_topic(idx, "wrench", wrench_topic)
        trigger = select_topic(idx, "bool", trigger_topic)
        gripper = select_topic(idx, "joint_state", gripper_topic)
        tf_topics = [c.topic for c in candidates(idx, "tf")]
        if frame is not None and not tf_topics:
            raise FrameError(
                f"{self.where}: --frame {frame!r} needs /tf, but the recording "
                f"has no transform topic; topics found: {idx.topics_line()}"
            )
        if objects and not tf_topics:
            raise FrameError(
                f"{self.where}: object {objects[0]!r} needs /tf, but the "
                f"recording has no transform topic"
            )
        # decoding failures are fatal only for the pose and explicitly requested topics
        explicit = (pose_topic, wrench_topic, trigger_topic, gripper_topic)
        required = {pose} | {t for t in explicit if t}
        required.discard(None)
        selected = [t for t in (pose, wrench, trigger, gripper) if t]
        wanted = selected + [t for t in tf_topics if t not in selected]
        rows = self._read(wanted, required)  # type: ignore[arg-type]
        for role, topic in (
            ("pose", pose),
            ("wrench", wrench),
            ("trigger", trigger),
            ("gripper", gripper),
        ):
            if topic and (role == "trigger" or rows[topic]):  # roles that yielded data
                self.topics[role] = topic
        tree = self._tree(rows, tf_topics) if tf_topics else TfTree()
        self.notes.extend(tree.notes)

        if pose is not None:
            t, H, ref, offset = self._poses(pose, rows[pose])
            self.ref = ref
        else:
            assert frame is not None
            t, H, ref = self._poses_from_tf(tree, frame)
            self.ref = ref
            offset = self.tf_offset
            self.topics["pose"] = f"/tf:{frame}"  # e.g. "/tf:tool0" or "/tf:base:tool0"
        obj = self._objects(tree, ref, t, objects, frame)
        demo = Demonstration(
            t=t,
            poses=H,
            wrench=self._wrench(wrench, rows[wrench], t) if wrench else None,
            gripper=self._gripper(gripper, rows[gripper], t) if gripper else None,
            triggers=self._triggers(rows[trigger], offset) if trigger else np.zeros(0),
            objects=obj,
            frame=ref,
            has_orientation=True,
            source=Provenance(
                path=self.where,
                topics=dict(self.topics),
                time_base=self.time_base,
                notes=tuple(self.notes),
            ),
        )
        for note in self.notes:
            log.info("%s", note)
        return demo.resample(rate) if rate is not None else demo

    def _tf_hint(self, tf_topics: list[str]) -> str:
        """The ``--frame`` part of the "no pose topic" message: the likely end-effector
        frame of /tf when there is one answer (:func:`~sctlearn.io.tf_tree.suggest_ee_frame`)."""
        if not tf_topics:
            return ""
        try:
            tree = self._tree(self._read(tf_topics, set()), tf_topics)
        except SctlearnError:  # a damaged /tf: only the generic hint
            tree = TfTree()
        best, moving = suggest_ee_frame(tree)
        if best is not None:
            return f" or --frame {best} (the likely end-effector frame in /tf)"
        if moving:
            return f" or --frame with the end-effector's /tf frame (one of {', '.join(moving[:5])})"
        return " or --frame to take the end-effector from /tf ('sctlearn info' lists its frames)"

    # ------------------------------------------------------------------ roles
    def _poses(self, topic: str, rows: list[tuple]):
        where = f"{self.where}: topic {topic}"
        require_samples(len(rows), where)
        cols = list(zip(*rows, strict=True))
        stamp = np.asarray(cols[0], dtype=np.int64)
        log_ns = np.asarray(cols[1], dtype=np.int64)
        frames = Counter(cols[2])
        num = np.asarray(cols[3:10], dtype=np.float64).T
        t = self._times(stamp, log_ns, topic)
        H = poses_from_arrays(t, num[:, :3], num[:, 3:], where)
        t, order = clean_samples(t, where)
        require_samples(t.shape[0], where)
        ref = frames.most_common(1)[0][0] or "world"
        if len(frames) > 1:
            self.notes.append(f"{where}: several frame_ids {sorted(frames)}; used {ref!r}")
        offset = float(np.median(stamp - log_ns)) * 1e-9 if self.time_base == "header" else 0.0
        return t, H[order], ref, offset

    def _tree(self, rows: dict[str, list[tuple]], tf_topics: list[str]) -> TfTree:
        all_rows: list[tuple] = []
        static: list[bool] = []
        for topic in tf_topics:
            r = rows.get(topic, [])
            all_rows.extend(r)
            static.extend([topic.endswith("tf_static")] * len(r))
        if not all_rows:
            return TfTree()
        cols = list(zip(*all_rows, strict=True))
        stamp, log_ns = np.asarray(cols[2], np.int64), np.asarray(cols[3], np.int64)
        dyn = ~np.asarray(static, dtype=bool)
        if self.time_base == "header" and dyn.any() and np.any(stamp[dyn]):
            self.tf_offset = float(np.median(stamp[dyn] - log_ns[dyn])) * 1e-9
        t = self._times(stamp, log_ns, "/tf")
        num = np.asarray(cols[4:11], dtype=np.float64).T
        H = poses_from_arrays(t, num[:, :3], num[:, 3:], f"{self.where}: /tf")
        return TfTree.from_rows(cols[0], cols[1], t, H, static)

    def _poses_from_tf(self, tree: TfTree, frame: str):
        """``frame`` is ``child`` (pose in the root of its tree) or ``parent:child``."""
        parent, _, child = frame.rpartition(":")
        try:
            if child not in tree.frames:
                tree._require(child, parent or "the tf root")
            chain = tree.ancestors(child)
            if len(chain) < 2:
                raise FrameError(f"/tf: frame {child!r} is a root (it has no parent)")
            ref = parent or chain[-1]
            path = [f for f in tree.chain(child, ref) if not tree.edges[f].static]
            t_dyn = [tree.edges[f].t for f in path]
            t = np.unique(np.concatenate(t_dyn)) if t_dyn else tree.edges[chain[0]].t[-1:]
            require_samples(t.shape[0], f"{self.where}: /tf frame {child!r}")
            return t, tree.lookup(child, ref, t), ref
        except FrameError as exc:
            raise FrameError(f"{self.where}: {exc}") from None

    def _objects(self, tree: TfTree, ref: str, t, names: list[str] | None, ee: str | None):
        out: dict[str, NDArray[np.float64]] = {}
        if names is None:  # default: frames directly under the demonstration frame
            chain = set(tree.ancestors(ee.rpartition(":")[2])) if ee else set()
            names = sorted(c for c, e in tree.edges.items() if e.parent == ref and c not in chain)
            for name in names:
                out[name] = tree.lookup(name, ref, t)
            return out
        for name in names:
            try:
                out[name] = tree.lookup(name, ref, t)
            except FrameError as exc:
                raise FrameError(f"{self.where}: --object {name!r}: {exc}") from None
        return out

    def _wrench(self, topic: str, rows: list[tuple], t) -> NDArray[np.float64] | None:
        where = f"{self.where}: topic {topic}"
        if not rows:
            self.notes.append(f"{where}: no wrench messages")
            return None
        cols = list(zip(*rows, strict=True))
        tw = self._times(np.asarray(cols[0], np.int64), np.asarray(cols[1], np.int64), topic)
        W = np.asarray(cols[3:9], dtype=np.float64).T
        frames = sorted(set(cols[2]) - {self.ref})
        if frames:
            self.notes.append(
                f"{where}: wrench frame_id {frames} differs from the pose frame {self.ref!r}; "
                "taken as recorded (not rotated)"
            )
        bad = ~np.isfinite(W).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DataError(f"{where}: NaN or inf in wrench at t={tw[i]:.6f} s")
        tw, order = clean_samples(tw, where)
        W = W[order]
        return np.stack([np.interp(t, tw, W[:, k]) for k in range(6)], axis=1)

    def _gripper(self, topic: str, rows: list[tuple], t) -> NDArray[np.float64] | None:
        where = f"{self.where}: topic {topic}"
        if not rows:
            self.notes.append(f"{where}: no gripper messages")
            return None
        tg = self._times(
            np.asarray([r[0] for r in rows], np.int64),
            np.asarray([r[1] for r in rows], np.int64),
            topic,
        )
        names = rows[0][2]
        sel = [i for i, n in enumerate(names) if "finger" in n or "gripper" in n]
        sel = sel or list(range(len(names)))
        keep = [n for i, n in enumerate(names) if i in sel]
        vals = np.array(
            [sum(dict(zip(r[2], r[3], strict=False)).get(n, np.nan) for n in keep) for r in rows],
            dtype=np.float64,
        )
        ok = np.isfinite(vals)
        if ok.sum() == 0:
            self.notes.append(f"{where}: no usable gripper positions")
            return None
        tg, order = clean_samples(tg[ok], where)
        return np.interp(t, tg, vals[ok][order])

    def _triggers(self, rows: list[tuple], offset: float) -> NDArray[np.float64]:
        if not rows:
            return np.zeros(0)
        cols = list(zip(*rows, strict=True))
        tl = np.asarray(cols[0], dtype=np.int64)
        v = np.asarray(cols[2], dtype=bool)
        order = np.argsort(tl, kind="stable")
        tl, v = tl[order], v[order]
        rising = v & ~np.concatenate([[False], v[:-1]])
        return tl[rising] * 1e-9 + offset


def expand_paths(paths: Iterable[str | os.PathLike[str]], *, bag: bool = False) -> list[Path]:
    """Folders → their recordings (``.mcap`` files, rosbag2 sub-directories, tables), sorted.

    A directory is one rosbag2 recording only when it has ``metadata.yaml``, or when it is
    given directly with ``bag=True``; otherwise every file in a folder is its own recording,
    whatever it is called. Documentation files (``README*``, ``SOURCE*``, ``LICENSE*``…) are
    skipped.
    """
    out: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if not p.exists():
            raise InputFileError(f"{p}: no such file or directory")
        if p.is_file() or is_rosbag2_dir(p, bag=bag):
            out.append(p)
            continue
        found = sorted(
            c
            for c in p.iterdir()
            if (
                c.is_file()
                and c.suffix.lower() in (".mcap", *TABLE_SUFFIXES)
                and not c.name.upper().startswith(_DOC_NAMES)
            )
            or is_rosbag2_dir(c)
        )
        if not found:
            raise InputFileError(f"{p}: folder holds no recordings (.mcap, rosbag2, tables)")
        out.extend(found)
    return out


def load_demonstrations(
    paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]], **kw: Any
) -> list[Demonstration]:
    """Load several demonstrations; folders expand to their recordings (sorted).

    Keyword arguments are those of :func:`load_demonstration` (plus ``key`` for ``.npz``
    tables). A folder without ``metadata.yaml`` gives one demonstration per file; with
    ``bag=True`` each folder given is read as one rosbag2 recording. Table files holding
    several demonstrations (``format="lasa"``, ``"figueroa"``,
    ``"andps"``) contribute all of them, in file order.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    from sctlearn.io.tabular import load_tables

    table_kw = {k: kw[k] for k in ("columns", "rate", "format", "key") if kw.get(k) is not None}
    out: list[Demonstration] = []
    for p in expand_paths(paths, bag=bool(kw.get("bag"))):
        if p.is_file() and p.suffix.lower() in TABLE_SUFFIXES:
            out.extend(load_tables(p, **table_kw))  # a table may hold several demos
        else:
            out.append(load_demonstration(p, **kw))
    return out
