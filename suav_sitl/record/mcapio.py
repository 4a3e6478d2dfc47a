"""A chunked, indexed MCAP writer whose message path is cheap enough for a lockstep loop.

``mcap.writer.Writer`` spends about 4 us of Python per message (a ``Message`` object, then
six small writes into a ``BytesIO``). A flight writes six to ten messages per 0.1 s step, and
a lockstep SITL step costs only a few hundred microseconds, so that alone would exceed the
10 % recording budget. This writer produces the same file layout as ``mcap.writer.Writer``
(header; schema and channel records; zstd chunks each followed by its message indexes;
metadata records; data end; summary with schemas, channels, statistics, chunk and metadata
indexes and summary offsets; footer), but packs each message record with one
``struct.pack``. Every record other than a message is serialised by the ``mcap`` library's
own record classes, and the tests read the files back with ``mcap``'s readers and
``rerun mcap``.

For logs that must survive SIGKILL, schema, channel and metadata records go to the file at
once (outside chunks), and each chunk is written with a single ``write``. The DataEnd record
holds the CRC-32 of the whole data section (magic included), as ``mcap`` writes it.

With ``compress_in_thread``, a closed chunk is compressed in a thread of its own (zstd and
the CRC-32 run without the GIL, in parallel with the flight loop) and written, still in file
order, by the first call after its compression is done, or by :meth:`ChunkedWriter.wait`.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections import defaultdict, deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

if TYPE_CHECKING:
    from suav_sitl.record.layout import Encoded

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE_HEADER = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
#: A message record's fixed part after its opcode and length: channel, sequence, log time,
#: publish time.
MESSAGE_FIXED = 2 + 4 + 8 + 8
_INDEX_HEADER = struct.Struct("<BQHI")  # opcode, length, channel, records length


class DirectFile:
    """A write-only file with no user-space buffer: each write() reaches the kernel at once."""

    def __init__(self, path: Path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._position = 0

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        total = len(view)
        while len(view):
            written = os.write(self._fd, view)
            view = view[written:]
        self._position += total
        return total

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class _ClosedChunk:
    """A chunk closed by :meth:`ChunkedWriter.flush`: its records, time range [ns] and
    message indexes (channel: log times, offsets; see ``ChunkedWriter._chunk_index``), and
    its compression under way."""

    records: bytes
    start: int
    end: int
    index: dict[int, tuple[np.ndarray, np.ndarray]]
    packed: Future | None = None  # (compressed records, CRC-32 of the records)


def _pack_chunk(compress, records: bytes) -> tuple[bytes, int]:
    """A chunk's compressed records and the CRC-32 of the uncompressed ones."""
    return (compress(records) if compress else records), zlib.crc32(records)


class ChunkedWriter:
    """Write MCAP records to ``stream`` (an object with ``write`` and ``tell``).

    Parameters
    ----------
    chunk_size : a chunk is closed once its uncompressed records exceed this [bytes].
    compression : ``"zstd"``, ``"lz4"`` or ``""`` (none).
    compress_in_thread : compress closed chunks in a thread (see the module docstring).
    """

    def __init__(
        self,
        stream,
        chunk_size: int = 256 * 1024,
        compression: str = "zstd",
        compress_in_thread: bool = False,
    ):
        if compression == "zstd":
            import zstandard

            self._compress = zstandard.ZstdCompressor(level=3).compress
        elif compression == "lz4":
            import lz4.frame

            self._compress = lz4.frame.compress
        elif compression == "":
            self._compress = None
        else:
            raise ValueError(f"unknown compression {compression!r}")
        self._stream = stream
        self._compression = compression
        self.chunk_size = int(chunk_size)
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk = bytearray()
        self._chunk_start = 0
        self._chunk_end = 0
        self._chunk_messages = 0
        self._index_times: dict[int, list[int]] = defaultdict(list)
        self._index_offsets: dict[int, list[int]] = defaultdict(list)
        #: The chunk's batches of records: (channels, log times, offsets, where it begins).
        self._batches: list[tuple[tuple[int, ...], np.ndarray, np.ndarray, int]] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._message_counts: dict[int, int] = defaultdict(int)
        self._message_count = 0
        self._message_start = 0
        self._message_end = 0
        self._metadata_count = 0
        self._finished = False
        self._data_crc = 0  # CRC-32 of everything written before DataEnd
        self._packer = (
            ThreadPoolExecutor(1, thread_name_prefix="mcap-chunks")
            if compress_in_thread and self._compress
            else None
        )
        self._pending: deque[_ClosedChunk] = deque()  # closed, compressing, in file order

    # Records written at once, outside chunks ------------------------------------------------

    def _write_records(self, *records) -> tuple[int, int]:
        self.wait()  # the chunks closed before these records come before them in the file
        builder = RecordBuilder()
        for record in records:
            record.write(builder)
        data = builder.end()
        offset = self._stream.tell()
        self._emit(data)
        return offset, len(data)

    def _emit(self, data: bytes) -> None:
        """Write data-section bytes, and add them to the data section's CRC."""
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._stream.write(data)

    def start(self, profile: str = "", library: str = "") -> None:
        self._emit(MAGIC)
        self._write_records(Header(profile=profile, library=library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = len(self._schemas) + 1
        schema = Schema(id=schema_id, name=name, encoding=encoding, data=data)
        self._schemas[schema_id] = schema
        self._write_records(schema)
        return schema_id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata=None
    ) -> int:
        channel_id = len(self._channels) + 1
        channel = Channel(
            id=channel_id,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata or {}),
        )
        self._channels[channel_id] = channel
        self._write_records(channel)
        return channel_id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset, length = self._write_records(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))
        self._metadata_count += 1

    # Messages, into the chunk in progress ---------------------------------------------------

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        if self._pending:
            self._write_packed()
        chunk = self._chunk
        self._index_times[channel_id].append(log_time)
        self._index_offsets[channel_id].append(len(chunk))
        chunk += _MESSAGE_HEADER.pack(
            Opcode.MESSAGE,
            MESSAGE_FIXED + len(data),
            channel_id,
            sequence,
            log_time,
            publish_time,
        )
        chunk += data
        self._close_message_run(log_time, log_time, 1)

    def _close_message_run(self, start: int, end: int, count: int) -> None:
        """Account ``count`` messages from log time ``start`` to ``end`` to the chunk in
        progress (its time range and size), and close the chunk once it is full."""
        if self._chunk_messages:
            self._chunk_start = min(self._chunk_start, start)
            self._chunk_end = max(self._chunk_end, end)
        else:
            self._chunk_start, self._chunk_end = start, end
        self._chunk_messages += count
        if len(self._chunk) > self.chunk_size:
            self.flush()

    def add_records(
        self, encoded: Encoded, channels: tuple[int, ...], log_times: np.ndarray
    ) -> None:
        """Add message records already encoded (a ``layout.Encoded``): row i's message m is
        on ``channels[m]`` at ``log_times[i]`` (int64). Their message indexes are made when
        the chunk closes, for all its batches at once, from ``log_times`` and
        ``encoded.offsets``, which are kept until then (not copied)."""
        rows = len(log_times)
        if encoded.offsets.shape != (rows, len(channels)):
            raise ValueError(
                f"add_records: offsets of shape {encoded.offsets.shape} for {rows} log times "
                f"and {len(channels)} channels"
            )
        if not rows:
            return
        if self._pending:
            self._write_packed()
        self._batches.append((channels, log_times, encoded.offsets, len(self._chunk)))
        self._chunk += encoded.data
        self._close_message_run(encoded.start_time, encoded.end_time, rows * len(channels))

    def _chunk_index(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """The chunk in progress's message indexes, channel: (log times, offsets), each in
        the messages' order and the channels in the order of their first messages (as the
        messages came); counts them in the summary's statistics."""
        parts: dict[int, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
        by_channels = defaultdict(list)
        for batch in self._batches:
            by_channels[batch[0]].append(batch)
        for channels, batches in by_channels.items():
            times = np.concatenate([b[1] for b in batches])
            offsets = np.concatenate([b[2] for b in batches])
            offsets += np.repeat([b[3] for b in batches], [len(b[1]) for b in batches])[:, None]
            for m, channel in enumerate(channels):
                parts[channel].append((times, offsets[:, m]))
        for channel, times in self._index_times.items():
            offsets = self._index_offsets[channel]
            parts[channel].append((np.array(times, np.int64), np.array(offsets, np.int64)))
        index = {}
        for channel, pieces in parts.items():
            times = np.concatenate([times for times, _ in pieces])
            offsets = np.concatenate([offsets for _, offsets in pieces])
            if len(pieces) > 1:  # one channel written both ways: back in the messages' order
                order = np.argsort(offsets, kind="stable")
                times, offsets = times[order], offsets[order]
            index[channel] = (times, offsets)
        index = dict(sorted(index.items(), key=lambda item: item[1][1][0]))
        for channel, (times, _) in index.items():
            self._message_counts[channel] += len(times)
        return index

    def flush(self) -> None:
        """Close the chunk in progress (if it holds messages) and write it, with its indexes
        (with ``compress_in_thread``: once its compression is done; see :meth:`wait`)."""
        if not self._chunk_messages:
            return
        closed = _ClosedChunk(
            bytes(self._chunk), self._chunk_start, self._chunk_end, self._chunk_index()
        )
        if self._message_count:
            self._message_start = min(self._message_start, self._chunk_start)
            self._message_end = max(self._message_end, self._chunk_end)
        else:
            self._message_start, self._message_end = self._chunk_start, self._chunk_end
        self._message_count += self._chunk_messages
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._index_times = defaultdict(list)
        self._index_offsets = defaultdict(list)
        self._batches = []
        if self._packer is None:
            self._write_chunk(closed, *_pack_chunk(self._compress, closed.records))
            return
        closed.packed = self._packer.submit(_pack_chunk, self._compress, closed.records)
        self._pending.append(closed)
        self._write_packed()

    def wait(self) -> None:
        """Write every closed chunk, waiting for the compression of those still under way."""
        self._write_packed(wait=True)

    def _write_packed(self, wait: bool = False) -> None:
        """Write the closed chunks whose compression is done, in order (all, with ``wait``)."""
        pending = self._pending
        while pending and (wait or pending[0].packed.done()):
            compressed, crc = pending[0].packed.result()  # kept pending if this is interrupted
            self._write_chunk(pending.popleft(), compressed, crc)

    def _write_chunk(self, closed: _ClosedChunk, compressed: bytes, crc: int) -> None:
        """Write a closed chunk and its message indexes, and index it for the summary."""
        chunk = Chunk(
            message_start_time=closed.start,
            message_end_time=closed.end,
            uncompressed_size=len(closed.records),
            uncompressed_crc=crc,
            compression=self._compression,
            data=compressed,
        )
        builder = RecordBuilder()
        chunk.write(builder)
        chunk_bytes = builder.end()
        chunk_offset = self._stream.tell()
        index_offset = chunk_offset + len(chunk_bytes)
        parts = [chunk_bytes]
        index_offsets = {}
        length = 0
        for channel_id, (times, offsets) in closed.index.items():
            entries = np.empty((len(times), 2), dtype="<u8")
            entries[:, 0] = times
            entries[:, 1] = offsets
            body = entries.tobytes()
            head = _INDEX_HEADER.pack(
                Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id, len(body)
            )
            index_offsets[channel_id] = index_offset + length
            parts += (head, body)
            length += len(head) + len(body)
        # One write for the chunk and its indexes: a kill leaves either all of it or a tail
        # that the reader recognises as incomplete.
        self._emit(b"".join(parts))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=closed.start,
                message_end_time=closed.end,
                chunk_start_offset=chunk_offset,
                chunk_length=len(chunk_bytes),
                message_index_offsets=index_offsets,
                message_index_length=length,
                compression=self._compression,
                compressed_size=len(compressed),
                uncompressed_size=len(closed.records),
            )
        )

    # The end ---------------------------------------------------------------------------------

    def finish(self) -> None:
        """Write the last chunk, the summary section and the footer (once)."""
        if self._finished:
            return
        self._finished = True
        try:
            self.flush()
            self.wait()
        finally:
            if self._packer is not None:
                self._packer.shutdown()
        # The data section's CRC guards what the chunks' own CRCs do not: the schema,
        # channel and metadata records between them.
        self._write_records(DataEnd(data_section_crc=self._data_crc))
        summary_start = self._stream.tell()
        builder = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: int, records) -> None:
            start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + start,
                    group_length=builder.count - start,
                )
            )

        statistics = Statistics(
            message_count=self._message_count,
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=0,
            metadata_count=self._metadata_count,
            chunk_count=len(self._chunk_indexes),
            message_start_time=self._message_start,
            message_end_time=self._message_end,
            channel_message_counts=dict(self._message_counts),
        )
        group(Opcode.SCHEMA, self._schemas.values())
        group(Opcode.CHANNEL, self._channels.values())
        group(Opcode.STATISTICS, [statistics])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start),
            crc,
        )
        footer = RecordBuilder()
        Footer(
            summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc
        ).write(footer)
        self._stream.write(summary + footer.end() + MAGIC)
