"""Low-level MCAP access: recordings (files or rosbag2 directories), channel listing and
per-channel decoding that never lets one undecodable channel stop a read.

A *recording* is one ``.mcap`` file or a rosbag2 directory (``metadata.yaml`` plus one or
more ``*_N.mcap`` splits, read in order; a directory without ``metadata.yaml`` only when the
caller says so with ``bag=True``). Files without a Summary or Statistics record are
read linearly; truncated files (no closing magic, e.g. a crashed recorder) raise
:class:`~sctlearn.errors.TruncatedFileError` unless ``allow_truncated`` is set, in which case
they are read in file order up to the cut with a :class:`~sctlearn.errors.DataWarning`.
"""

from __future__ import annotations

import json
import logging
import re
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from sctlearn import textfiles
from sctlearn._wording import plural
from sctlearn.errors import (
    DataWarning,
    InputFileError,
    SctlearnError,
    TruncatedFileError,
    UnsupportedSchemaError,
)
from sctlearn.io.mcap_integrity import verify_mcap
from sctlearn.io.ros2_msgs import normalize_type_name

__all__ = [
    "MAGIC",
    "ChannelInfo",
    "RecordingIndex",
    "recording_files",
    "is_recording",
    "is_rosbag2_dir",
    "scan_recording",
    "iter_messages",
    "ChannelDecoders",
]

log = logging.getLogger(__name__)

#: The 8 bytes every MCAP file starts and ends with.
MAGIC = b"\x89MCAP0\r\n"


@dataclass
class ChannelInfo:
    """One topic of a recording (channels of the same topic in several splits are merged)."""

    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    count: int | None = None

    @property
    def type_name(self) -> str:
        """Schema name with ``/msg/`` removed (``geometry_msgs/PoseStamped``)."""
        return normalize_type_name(self.schema_name)


@dataclass
class RecordingIndex:
    """What a recording contains (see :func:`scan_recording`)."""

    path: Path
    files: list[Path]
    channels: dict[str, ChannelInfo] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    truncated: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) * 1e-9

    def topics_line(self) -> str:
        """``/a (pkg/msg/T), /b (...)`` — for error messages."""
        if not self.channels:
            return "none"
        return ", ".join(
            f"{c.topic} ({c.schema_name or 'no schema'})"
            for c in sorted(self.channels.values(), key=lambda c: c.topic)
        )


def _split_key(p: Path) -> tuple[int, str]:
    m = re.search(r"_(\d+)\.mcap$", p.name)
    return (int(m.group(1)) if m else -1, p.name)


def is_rosbag2_dir(path: Path, *, bag: bool = False) -> bool:
    """True for a rosbag2 directory: it has ``metadata.yaml``, or ``bag`` is True (the user
    says it is one, e.g. the splits a crashed recorder left without ``metadata.yaml``) and it
    holds ``.mcap`` files.

    A folder of ``.mcap`` files without ``metadata.yaml`` is otherwise a folder of separate
    recordings, whatever the files are called (``sctlearn record`` writes
    ``<folder>_NN.mcap``, which looks like split names)."""
    if not path.is_dir():
        return False
    if (path / "metadata.yaml").is_file():
        return True
    return bag and any(path.glob("*.mcap"))


def is_recording(path: Path, *, bag: bool = False) -> bool:
    """True for an ``.mcap`` file or a rosbag2 directory (see :func:`is_rosbag2_dir`)."""
    if path.is_dir():
        return is_rosbag2_dir(path, bag=bag)
    return path.suffix.lower() == ".mcap"


def _bag_files(p: Path, meta: Path) -> list[Path]:
    """The split files a rosbag2 ``metadata.yaml`` lists; [] (with a warning) when it is
    damaged, so the caller falls back to the folder's ``.mcap`` files."""
    try:
        info = textfiles.read_yaml(meta) or {}
    except SctlearnError as exc:
        warnings.warn(f"{exc}; using the folder's .mcap files", DataWarning, stacklevel=3)
        return []
    bag_info = info.get("rosbag2_bagfile_information") if isinstance(info, dict) else None
    rel = bag_info.get("relative_file_paths") if isinstance(bag_info, dict) else None
    if rel is None:
        return []
    if not isinstance(rel, list) or not all(isinstance(r, str) and r for r in rel):
        warnings.warn(
            f"{meta}: rosbag2_bagfile_information.relative_file_paths: expected a list of file "
            f"names, got {str(rel)[:60]}; using the folder's .mcap files",
            DataWarning,
            stacklevel=3,
        )
        return []
    # only files inside the bag folder: a name may not climb out of it
    return [p / r for r in rel if ".." not in Path(r).parts and (p / r).is_file()]


def recording_files(path: str | Path, *, bag: bool = False) -> list[Path]:
    """The ``.mcap`` files of a recording, in reading order.

    Parameters
    ----------
    path
        ``.mcap`` file or rosbag2 directory.
    bag
        Read a directory without ``metadata.yaml`` as one rosbag2 recording (its ``.mcap``
        files are splits, ordered by the ``_<N>`` suffix).

    Raises
    ------
    InputFileError
        Missing path, a directory without ``.mcap`` files, or a folder of recordings
        (no ``metadata.yaml`` and ``bag`` False).
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such file or directory")
    if p.is_file():
        return [p]
    files: list[Path] = []
    meta = p / "metadata.yaml"
    if meta.is_file():
        files = _bag_files(p, meta)
    if not files and is_rosbag2_dir(p, bag=bag):
        files = sorted(p.glob("*.mcap"), key=_split_key)
    if not files:
        n = len(list(p.glob("*.mcap")))
        if n:
            raise InputFileError(
                f"{p}: a folder of {plural(n, 'recording')}, not one rosbag2 recording (no "
                "metadata.yaml); load it with load_demonstrations, or pass --bag (bag=True) "
                "to read its .mcap files as the splits of one recording"
            )
        raise InputFileError(f"{p}: directory holds no .mcap files (not a rosbag2 recording)")
    return files


def _check_file(path: Path) -> bool:
    """Validate the magic bytes; return True when the file is truncated (no end magic)."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as fh:
            head = fh.read(len(MAGIC))
            if size >= 2 * len(MAGIC):
                fh.seek(-len(MAGIC), 2)
                tail = fh.read(len(MAGIC))
            else:
                tail = b""
    except IsADirectoryError as exc:
        raise InputFileError(f"{path}: is a directory") from exc
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read ({exc.strerror})") from exc
    if head != MAGIC:
        hint = ""
        if head.startswith(b"#ROSBAG"):
            hint = "; it is a ROS 1 bag: convert it to MCAP first (mcap convert)"
        elif head.startswith(b"SQLite f"):
            hint = "; it is a SQLite rosbag2 (.db3): re-record with -s mcap or convert it"
        elif not head:
            hint = "; the file is empty"
        raise InputFileError(f"{path}: not an MCAP file (missing MCAP magic bytes){hint}")
    return tail != MAGIC


def _truncated_error(path: Path) -> TruncatedFileError:
    return TruncatedFileError(
        f"{path}: MCAP file is truncated (cut before its end, e.g. by a crashed recorder); "
        "pass --allow-truncated (allow_truncated=True) to recover the messages before the cut"
    )


def _corrupt(path: Path, exc: BaseException) -> InputFileError:
    return InputFileError(f"{path}: corrupt MCAP file ({type(exc).__name__}: {exc})")


def _stream(
    path: Path,
    topics: set[str] | None,
    seen: dict[str, tuple[Channel, Schema | None]] | None = None,
    tolerate_cut: bool = True,
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """Messages in file order. With ``tolerate_cut`` a read error (the cut of a truncated
    file) ends the stream; otherwise it raises :class:`InputFileError` (corrupt file).

    ``seen`` (optional) collects every channel met, by topic, with its schema."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as fh:
        records = StreamReader(fh, skip_magic=False, validate_crcs=True).records
        while True:
            try:
                rec = next(records)
            except StopIteration:
                return
            except Exception as exc:  # noqa: BLE001 - zstd/lz4/struct errors at a cut or damage
                if not tolerate_cut:
                    raise _corrupt(path, exc) from exc
                log.info("%s: stream stops at the cut (%s)", path, exc)
                return
            if isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None or (topics is not None and ch.topic not in topics):
                    continue
                yield schemas.get(ch.schema_id), ch, rec
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
                if seen is not None:
                    seen[rec.topic] = (rec, schemas.get(rec.schema_id))


def _info(ch: Channel, schema: Schema | None) -> ChannelInfo:
    return ChannelInfo(
        topic=ch.topic,
        schema_name=schema.name if schema is not None else "",
        schema_encoding=schema.encoding if schema is not None else "",
        message_encoding=ch.message_encoding,
    )


def _merge(index: RecordingIndex, info: ChannelInfo) -> None:
    old = index.channels.get(info.topic)
    if old is None:
        index.channels[info.topic] = info
    elif info.count is not None:
        old.count = info.count if old.count is None else old.count + info.count


def _span(index: RecordingIndex, start: int, end: int) -> None:
    index.start_ns = start if index.start_ns is None else min(index.start_ns, start)
    index.end_ns = end if index.end_ns is None else max(index.end_ns, end)


def scan_recording(
    path: str | Path, allow_truncated: bool = False, *, bag: bool = False
) -> RecordingIndex:
    """List the topics of a recording with message counts and the log-time span.

    Uses the Summary/Statistics records when present, otherwise reads the file once
    (without decoding). ``bag`` as in :func:`recording_files`.

    Raises
    ------
    InputFileError, TruncatedFileError
    """
    p = Path(path)
    files = recording_files(p, bag=bag)
    index = RecordingIndex(path=p, files=files)
    for f in files:
        truncated = _check_file(f)
        if truncated:
            if not allow_truncated:
                raise _truncated_error(f)
            index.truncated = True
        summary = None
        if not truncated:
            # the reader checks chunk CRCs only through a chunk index, and never the summary
            # CRC: check every checksum here, and say when some message data has none
            note = verify_mcap(f).note(f)
            if note:
                index.notes.append(note)
                warnings.warn(note, DataWarning, stacklevel=2)
            try:
                with open(f, "rb") as fh:
                    summary = make_reader(fh).get_summary()
            except Exception as exc:  # noqa: BLE001 - any failure to parse the summary
                raise InputFileError(f"{f}: corrupt MCAP summary ({exc})") from exc
        if summary is not None and summary.statistics is not None:
            st = summary.statistics
            per_topic: dict[str, ChannelInfo] = {}
            for cid, ch in summary.channels.items():
                info = _info(ch, summary.schemas.get(ch.schema_id))
                info.count = st.channel_message_counts.get(cid, 0)
                if ch.topic in per_topic:
                    per_topic[ch.topic].count = (per_topic[ch.topic].count or 0) + info.count
                else:
                    per_topic[ch.topic] = info
            for info in per_topic.values():
                _merge(index, info)
            if st.message_count:
                _span(index, st.message_start_time, st.message_end_time)
            continue
        # No statistics: one linear pass, counting messages per topic.
        counts: dict[str, int] = {}
        seen: dict[str, tuple[Channel, Schema | None]] = {}
        start = end = None
        for _schema, ch, msg in _stream(f, None, seen, tolerate_cut=truncated):
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
            start = msg.log_time if start is None else min(start, msg.log_time)
            end = msg.log_time if end is None else max(end, msg.log_time)
        for topic, (ch, schema) in seen.items():
            info = _info(ch, schema)
            info.count = counts.get(topic, 0)
            _merge(index, info)
        if start is not None and end is not None:
            _span(index, start, end)
    if index.truncated:
        msg = (
            f"{p}: MCAP file is truncated; recovered the messages before the cut "
            "(the interrupted chunk is lost)"
        )
        index.notes.append(msg)
        warnings.warn(msg, DataWarning, stacklevel=2)
    for info in index.channels.values():
        if info.schema_encoding == "ros2idl":
            index.notes.append(
                f"{p}: topic {info.topic} ({info.schema_name}) has a ros2idl schema, which "
                "sctlearn cannot decode; skipped"
            )
    return index


def iter_messages(
    index: RecordingIndex, topics: Iterable[str]
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """Raw messages of ``topics`` from every file of a recording (file order within a split
    for truncated files, index order otherwise)."""
    wanted = set(topics)
    if not wanted:
        return
    for f in index.files:
        if index.truncated and _check_file(f):
            yield from _stream(f, wanted)
            continue
        with open(f, "rb") as fh:
            reader = make_reader(fh, validate_crcs=True)  # damaged chunks fail, not garble
            it = reader.iter_messages(topics=list(wanted), log_time_order=False)
            while True:
                try:
                    item = next(it)
                except StopIteration:
                    break
                except Exception as exc:  # noqa: BLE001 - damaged chunk, bad index, CRC
                    raise _corrupt(f, exc) from exc
                yield item


class ChannelDecoders:
    """Decoders per channel (ROS 2 CDR, protobuf, JSON), built once per schema.

    :meth:`get` raises :class:`~sctlearn.errors.UnsupportedSchemaError` for a channel that
    cannot be decoded; callers decide whether that is fatal (a requested topic) or a note.
    """

    def __init__(self) -> None:
        from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
        from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

        self._ros2 = Ros2DecoderFactory()
        self._proto = ProtobufDecoderFactory()
        self._cache: dict[tuple[int, int], Callable[[bytes], Any]] = {}

    def get(self, schema: Schema | None, channel: Channel, where: str = "") -> Callable:
        key = (id(schema), channel.id)
        dec = self._cache.get(key)
        if dec is not None:
            return dec
        enc = channel.message_encoding
        s_enc = schema.encoding if schema is not None else ""
        name = schema.name if schema is not None else "no schema"
        prefix = f"{where}: " if where else ""
        if s_enc == "ros2idl":
            raise UnsupportedSchemaError(
                f"{prefix}topic {channel.topic} ({name}) has a ros2idl schema; only ros2msg "
                "schemas can be decoded"
            )
        try:
            if enc == "cdr" and s_enc == "ros2msg":
                dec = self._ros2.decoder_for(enc, schema)
            elif enc == "protobuf" and s_enc == "protobuf":
                dec = self._proto.decoder_for(enc, schema)
            elif enc == "json":
                dec = json.loads
            else:
                dec = None
        except Exception as exc:  # noqa: BLE001 - any schema parse failure is "unsupported"
            raise UnsupportedSchemaError(
                f"{prefix}topic {channel.topic}: cannot parse schema {name} ({exc})"
            ) from exc
        if dec is None:
            raise UnsupportedSchemaError(
                f"{prefix}topic {channel.topic}: unsupported encoding {enc!r} with schema "
                f"{name} ({s_enc or 'none'}); supported: cdr+ros2msg, protobuf, json"
            )
        self._cache[key] = dec
        return dec
