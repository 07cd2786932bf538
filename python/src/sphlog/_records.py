"""Walking an MCAP file record by record, with the official `mcap` package's record classes.

The engine's logs close a chunk after each frame, so a log cut short (a killed run's
``run.mcap.part``) holds every frame written before the cut in complete chunks. This walker does
not need the summary section at the end of the file: it reads each top-level record only once
its whole length is known to be in the file, and stops, saying why, at the first record that is
not (or whose chunk does not decompress, or fails its CRC), instead of raising from inside the
reader.
"""

from __future__ import annotations

import io
import struct
from dataclasses import dataclass
from typing import BinaryIO, Iterator, List, Optional, Tuple

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

MAGIC = b"\x89MCAP0\r\n"
_HEAD = struct.Struct("<BQ")


class LogError(ValueError):
    """The file cannot be read as an engine log at all (not MCAP, or a frame that does not
    decode); a log that is merely cut short warns instead (:class:`TruncatedLogWarning`)."""


class TruncatedLogWarning(UserWarning):
    """The log ends early (a killed run's ``.part`` file, or a damaged copy): it is read up to its
    last complete record."""


@dataclass
class Stop:
    """Where and why the walk stopped before a proper end of file."""

    offset: int
    size: int
    reason: str


class Walker:
    """Iterate over the records of interest of an open MCAP file, in file order.

    Yields ``(offset, index, record)``: ``offset`` is where the top-level record starts, ``index``
    the record's position inside its chunk (``-1`` for a top-level record). Chunks are opened and
    their records yielded in place of the chunk. After the iteration, :attr:`stop` says where and
    why the file ended early (no footer, an incomplete or damaged record), or is ``None``.
    """

    def __init__(self, f: BinaryIO, size: int) -> None:
        self.f = f
        self.size = size
        self.stop: Optional[Stop] = None

    def _stop(self, offset: int, reason: str) -> None:
        self.stop = Stop(offset, self.size, reason)

    def __iter__(self) -> Iterator[Tuple[int, int, McapRecord]]:
        f, size = self.f, self.size
        f.seek(0)
        if f.read(len(MAGIC)) != MAGIC:
            raise LogError("not an MCAP file (the magic bytes are missing)")
        offset = len(MAGIC)
        while True:
            if offset >= size:
                self._stop(offset, "the file ends without a footer: the log was never closed")
                return
            f.seek(offset)
            head = f.read(_HEAD.size)
            if len(head) < _HEAD.size:
                self._stop(offset, "the file ends inside a record header")
                return
            opcode, length = _HEAD.unpack(head)
            end = offset + _HEAD.size + length
            if end > size:
                there = size - offset - _HEAD.size
                self._stop(offset, f"the file ends inside a {_opcode_name(opcode)} record "
                           f"({length} bytes declared, {there} there)")
                return
            if opcode in _WANTED:
                try:
                    records = _parse(opcode, f.read(length), length)
                except Exception as e:  # a damaged record: whatever the decoder raises
                    self._stop(offset, f"a {_opcode_name(opcode)} record does not decode "
                               f"({type(e).__name__}: {e})")
                    return
                for i, r in records:
                    yield offset, i, r
                if opcode == Opcode.FOOTER:
                    return
            offset = end


_WANTED = (Opcode.CHUNK, Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.METADATA, Opcode.FOOTER)


def read_at(f: BinaryIO, offset: int, index: int) -> McapRecord:
    """The record at ``offset`` (and ``index`` inside its chunk) that :class:`Walker` yielded."""
    f.seek(offset)
    opcode, length = _HEAD.unpack(f.read(_HEAD.size))
    records = _parse(opcode, f.read(length), length)
    for i, r in records:
        if i == index:
            return r
    raise LogError(f"no record {index} at byte {offset}")


def read_chunk(f: BinaryIO, offset: int) -> List[Tuple[int, McapRecord]]:
    """Every record of the chunk (or the one top-level record) at ``offset``."""
    f.seek(offset)
    opcode, length = _HEAD.unpack(f.read(_HEAD.size))
    return _parse(opcode, f.read(length), length)


def _parse(opcode: int, content: bytes, length: int) -> List[Tuple[int, McapRecord]]:
    stream = ReadDataStream(io.BytesIO(content))
    if opcode == Opcode.CHUNK:
        chunk = Chunk.read(stream)
        if chunk.compression not in ("", "zstd", "lz4"):
            raise LogError(f"chunks compressed with `{chunk.compression}` are not supported")
        # A damaged header could declare any size: refuse what no chunk of ours reaches.
        if chunk.uncompressed_size > max(1 << 30, 1000 * len(chunk.data) + (1 << 20)):
            raise LogError(f"a chunk declares {chunk.uncompressed_size} bytes uncompressed from {len(chunk.data)}")
        return list(enumerate(breakup_chunk(chunk, validate_crc=True)))
    if opcode == Opcode.SCHEMA:
        return [(-1, Schema.read(stream))]
    if opcode == Opcode.CHANNEL:
        return [(-1, Channel.read(stream))]
    if opcode == Opcode.MESSAGE:
        return [(-1, Message.read(stream, length))]
    if opcode == Opcode.METADATA:
        return [(-1, Metadata.read(stream))]
    if opcode == Opcode.FOOTER:
        return [(-1, Footer.read(stream))]
    return []


def _opcode_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"unknown (opcode {opcode:#x})"


__all__ = ["LogError", "TruncatedLogWarning", "Stop", "Walker", "read_at", "read_chunk", "MAGIC"]
