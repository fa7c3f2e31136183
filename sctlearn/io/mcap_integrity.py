"""Checksums of an MCAP file, checked on every read path.

The ``mcap`` reader validates chunk CRCs only when it reads through the chunk index; a file
without a ChunkIndex (an unchunked or unindexed recording) falls back to a linear reader that
checks nothing, and the footer's summary CRC is never checked. A flipped byte there gives
silently wrong poses or a renamed topic. :func:`verify_mcap` closes those gaps in one linear
pass:

- the footer's **summary CRC** (schemas, channels, statistics, indexes);
- the **data-section CRC** of the DataEnd record, when the writer computed one;
- every **chunk CRC** (uncompressed data), whatever the index says;

and reports whether any message lies outside every checksum, so the caller can say that
damage to those messages cannot be detected. A checksum of 0 means "not computed" (MCAP
specification) and is not a mismatch.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Chunk, DataEnd, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from sctlearn.errors import InputFileError

__all__ = ["McapIntegrity", "verify_mcap"]

_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_OPCODE = 0x02
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, crc


@dataclass(frozen=True)
class McapIntegrity:
    """What the checksums of one MCAP file cover.

    Attributes
    ----------
    summary_crc : bool
        The footer carried a summary CRC (and it matched).
    data_crc : bool
        The DataEnd record carried a data-section CRC (and it matched).
    chunks : int
        Chunks read; ``chunks_unchecked`` of them had no CRC.
    chunks_unchecked : int
    loose_messages : int
        Messages outside any chunk.
    """

    summary_crc: bool
    data_crc: bool
    chunks: int
    chunks_unchecked: int
    loose_messages: int

    @property
    def messages_covered(self) -> bool:
        """Every message lies under a checksum (data-section CRC or a chunk CRC)."""
        return self.data_crc or (self.loose_messages == 0 and self.chunks_unchecked == 0)

    def note(self, path: str | Path) -> str | None:
        """One line for the user when some message data has no checksum, else None."""
        if self.messages_covered:
            return None
        return (
            f"{path}: the recording has no CRC over its message data, so damage to it cannot "
            "be detected (written without chunk or data-section CRCs)"
        )


def _summary_crc_ok(path: Path, data: bytes) -> bool:
    """Check the footer's summary CRC; True if it was present and matched."""
    if len(data) < len(_MAGIC) + _FOOTER_LEN or data[-len(_MAGIC) :] != _MAGIC:
        return False  # a cut file: the truncation check elsewhere reports it
    pos = len(data) - len(_MAGIC) - _FOOTER_LEN
    opcode, length, summary_start, summary_offset_start, crc = struct.unpack(
        "<BQQQI", data[pos : pos + _FOOTER_LEN]
    )
    if opcode != _FOOTER_OPCODE or length != 20:
        raise InputFileError(f"{path}: corrupt MCAP footer")
    if crc == 0:
        return False
    if summary_start > pos or (summary_start and summary_start < len(_MAGIC)):
        raise InputFileError(f"{path}: corrupt MCAP footer (summary offset out of range)")
    summary = data[summary_start:pos] if summary_start else b""
    actual = zlib.crc32(data[pos : pos + 1 + 8 + 8 + 8], zlib.crc32(summary))
    if actual != crc:
        raise InputFileError(
            f"{path}: corrupt MCAP file (summary CRC mismatch: expected {crc:#010x}, got "
            f"{actual:#010x})"
        )
    return True


def verify_mcap(path: str | Path) -> McapIntegrity:
    """Check every checksum of an MCAP file (a complete, untruncated one).

    Parameters
    ----------
    path
        The ``.mcap`` file.

    Returns
    -------
    McapIntegrity
        What the checksums cover; use :meth:`McapIntegrity.note` to tell the user when some
        message data is not covered.

    Raises
    ------
    InputFileError
        ``PATH: corrupt MCAP file (summary CRC mismatch …)``, ``… (CRC mismatch: …)`` for a
        chunk or the data section, or ``… (ERROR: …)`` for undecodable records.
    """
    p = Path(path)
    data = p.read_bytes()
    summary_ok = _summary_crc_ok(p, data)
    chunks = unchecked = loose = 0
    data_crc = False
    records = StreamReader(io.BytesIO(data), skip_magic=False, validate_crcs=True, emit_chunks=True)
    try:
        for rec in records.records:
            if isinstance(rec, Chunk):
                chunks += 1
                if rec.uncompressed_crc == 0:
                    unchecked += 1
                for _ in breakup_chunk(rec, validate_crc=True):
                    pass
            elif isinstance(rec, Message):
                loose += 1
            elif isinstance(rec, DataEnd):
                data_crc = rec.data_section_crc != 0
    except Exception as exc:  # noqa: BLE001 - CRC, zstd/lz4 and struct errors of a damaged file
        what = type(exc).__name__
        if "CRC" in what:
            raise InputFileError(f"{p}: corrupt MCAP file (CRC mismatch: {exc})") from None
        raise InputFileError(f"{p}: corrupt MCAP file ({what}: {exc})") from None
    return McapIntegrity(summary_ok, data_crc, chunks, unchecked, loose)
