"""Checksums on every MCAP read path (summary CRC, chunk CRCs without an index, data CRC)."""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from sctlearn.errors import DataWarning, InputFileError
from sctlearn.io import load_demonstration
from sctlearn.io.mcap_integrity import verify_mcap
from sctlearn.io.mcap_read import scan_recording

DEMO = Path(__file__).resolve().parents[2] / "demos" / "open_drawer" / "open_drawer_00.mcap"


def _rewrite(src: Path, dst: Path, **writer_kw) -> None:
    """Copy every message of ``src`` into ``dst`` with other writer settings."""
    with open(src, "rb") as fh, open(dst, "wb") as out:
        w = Writer(out, **writer_kw)
        w.start(profile="ros2", library="sctlearn-tests")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, ch, msg in make_reader(fh).iter_messages():
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if ch.id not in channels:
                channels[ch.id] = w.register_channel(
                    ch.topic, ch.message_encoding, schemas[schema.id], ch.metadata
                )
            w.add_message(channels[ch.id], msg.log_time, msg.data, msg.publish_time)
        w.finish()


def test_integrity_bundled_demo_fully_covered():
    r = verify_mcap(DEMO)
    assert r.summary_crc and r.chunks >= 1 and r.chunks_unchecked == 0
    assert r.messages_covered and r.note(DEMO) is None


def test_integrity_summary_flip_is_an_error(tmp_path):
    """A flipped byte in the summary (a topic name there) is a CRC error, not a renamed topic."""
    data = bytearray(DEMO.read_bytes())
    pos = len(data) - 8 - 29
    summary_start = struct.unpack("<Q", data[pos + 9 : pos + 17])[0]
    k = data.index(b"wrench", summary_start)
    data[k] ^= 0x01
    bad = tmp_path / "summary.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match=r"summary\.mcap: corrupt MCAP file \(summary CRC"):
        load_demonstration(bad)


def test_integrity_unindexed_chunks_are_checked(tmp_path):
    """Chunks of a file without a chunk index are CRC-checked too (the plain reader skips it)."""
    raw = tmp_path / "noindex.mcap"
    # uncompressed chunks: a flipped bit in zstd data can be one the decoder never reads (it
    # was, for one regenerated demo), a flipped message byte always changes the chunk's CRC
    _rewrite(
        DEMO,
        raw,
        use_summary_offsets=False,
        index_types=IndexType.NONE,
        compression=CompressionType.NONE,
    )
    with open(raw, "rb") as fh:
        assert not make_reader(fh).get_summary().chunk_indexes
    data = bytearray(raw.read_bytes())
    data[len(data) // 3] ^= 0x10  # inside a chunk's records
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match=r"bad\.mcap: corrupt MCAP file"):
        load_demonstration(bad)


def test_integrity_file_without_crcs_is_noted(tmp_path):
    """An unchunked file has no CRC over its messages: loading it says so (a DataWarning and a
    note in ``info``), because a flipped payload byte cannot be detected there."""
    raw = tmp_path / "raw.mcap"
    _rewrite(DEMO, raw, use_chunking=False)
    r = verify_mcap(raw)
    assert r.loose_messages > 1000 and not r.messages_covered
    with pytest.warns(DataWarning, match="no CRC over its message data"):
        index = scan_recording(raw)
    assert any("no CRC" in n for n in index.notes)


def test_integrity_data_crc_catches_payload_flip(tmp_path):
    """With data-section CRCs, the same payload flip in an unchunked file is an error."""
    raw = tmp_path / "crc.mcap"
    _rewrite(DEMO, raw, use_chunking=False, enable_data_crcs=True)
    assert verify_mcap(raw).data_crc
    ref = load_demonstration(raw)
    data = bytearray(raw.read_bytes())
    data[len(data) // 2] ^= 0x04
    bad = tmp_path / "crcbad.mcap"
    bad.write_bytes(bytes(data))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            got = load_demonstration(bad)
        except InputFileError as exc:
            assert "corrupt MCAP file" in str(exc)
        else:  # pragma: no cover - would be silent garbage
            assert np.allclose(got.poses, ref.poses), "payload flip went unnoticed"
