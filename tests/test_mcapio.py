"""The project's MCAP writer: its files read with ``mcap``'s own reader, and compressing
chunks in a thread writes the same file, byte for byte, as compressing them in line."""

from __future__ import annotations

import io

import numpy as np
import pytest
from mcap.reader import make_reader

from suav_sitl.record.layout import Bytes, Double, Layout, encode_rows, string_table
from suav_sitl.record.mcapio import ChunkedWriter

#: Three messages per row: its two byte strings, then its value as a double.
_ROW = Layout([[Bytes(0)], [Bytes(1)], [b"v", Double("v")]], ("v",))
_TAIL = Layout([[b"tail"]], ())


def _add_rows(writer, layout, channels, sequences, log_times, values, strings=None) -> None:
    encoded = encode_rows(
        layout,
        np.asarray(values, dtype=np.float64).reshape(len(log_times), -1),
        np.array(log_times, dtype=np.int64),
        np.array(channels, dtype=np.int64),
        np.array([sequences[c] for c in channels], dtype=np.int64),
        strings=None if strings is None else string_table(strings),
    )
    writer.add_records(encoded, channels, np.array(log_times, dtype=np.int64))
    for channel in channels:
        sequences[channel] += len(log_times)


def _write(compress_in_thread: bool, compression: str = "zstd") -> bytes:
    """A file of three channels, many small chunks, metadata between them."""
    rng = np.random.default_rng(4)
    stream = io.BytesIO()
    writer = ChunkedWriter(
        stream, chunk_size=2048, compression=compression, compress_in_thread=compress_in_thread
    )
    writer.start(profile="", library="test")
    schema = writer.register_schema("s", "jsonschema", b"{}")
    channels = tuple(writer.register_channel(f"/c{k}", "json", schema) for k in range(3))
    sequences = dict.fromkeys(channels, 0)
    for step in range(400):
        payloads = [rng.bytes(int(rng.integers(1, 60))), rng.bytes(int(rng.integers(1, 60)))]
        _add_rows(writer, _ROW, channels, sequences, [1000 * step], [step], payloads)
        if step % 97 == 0:
            writer.add_metadata(f"m{step}", {"step": str(step)})
        if step % 50 == 0:
            writer.flush()  # a chunk closed by time, as the recorder's flush_interval does
    _add_rows(writer, _TAIL, channels[:1], sequences, [10**6 + k for k in range(30)], [])
    writer.finish()
    return stream.getvalue()


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_compressing_in_a_thread_writes_the_same_file(compression):
    in_line = _write(compress_in_thread=False, compression=compression)
    assert _write(compress_in_thread=True, compression=compression) == in_line
    reader = make_reader(io.BytesIO(in_line))
    summary = reader.get_summary()
    assert len(summary.chunk_indexes) > 20
    assert summary.statistics.message_count == 3 * 400 + 30
    assert [m.name for m in reader.iter_metadata()] == [f"m{k}" for k in range(0, 400, 97)]
    messages = list(reader.iter_messages())
    assert len(messages) == 3 * 400 + 30
    first = [m for _, c, m in messages if c.topic == "/c0"]
    assert [m.sequence for m in first] == list(range(430))
    assert [m.log_time for m in first[-30:]] == [10**6 + k for k in range(30)]
    assert {bytes(m.data) for m in first[-30:]} == {b"tail"}
    third = [m for _, c, m in messages if c.topic == "/c2"]
    assert [m.data for m in third[:2]] == [b"v" + np.float64(k).tobytes() for k in range(2)]


def test_a_chunk_reaches_the_stream_once_compressed():
    """A closed chunk is written by the first call after its compression is done, or by
    ``wait``: then the stream holds what the in-line writer's holds."""
    streams = []
    for in_thread in (False, True):
        stream = io.BytesIO()
        writer = ChunkedWriter(stream, compress_in_thread=in_thread)
        writer.start()
        schema = writer.register_schema("s", "jsonschema", b"{}")
        channel = writer.register_channel("/c", "json", schema)
        writer.add_message(channel, 1, b"x" * 100, 1)
        writer.flush()
        writer.wait()
        streams.append(stream.getvalue())
        writer.finish()
    in_line, in_thread = streams
    assert in_thread == in_line and len(in_line) > 150


def _chunks_and_indexes(data: bytes) -> list[tuple[list, list]]:
    """Each chunk's messages, (channel, log time, offset) in the chunk's order, and the
    message index records after it, (channel, [(log time, offset)]) in the file's order."""
    from mcap.records import Chunk, MessageIndex
    from mcap.stream_reader import StreamReader

    out = []
    for record in StreamReader(io.BytesIO(data), emit_chunks=True).records:
        if isinstance(record, Chunk):
            records, messages, pos = record.data, [], 0  # uncompressed (compression "")
            while pos < len(records):
                opcode, length = records[pos], int.from_bytes(records[pos + 1 : pos + 9], "little")
                if opcode == 0x05:
                    channel = int.from_bytes(records[pos + 9 : pos + 11], "little")
                    log_time = int.from_bytes(records[pos + 15 : pos + 23], "little")
                    messages.append((channel, log_time, pos))
                pos += 9 + length
            out.append((messages, []))
        elif isinstance(record, MessageIndex):
            out[-1][1].append((record.channel_id, list(record.records)))
    return out


def test_message_indexes_follow_the_messages_however_they_were_added():
    """Batches and single messages, on the same channel and on others, in one chunk: each
    channel's index lists its messages in order, the channels in the order they came."""
    stream = io.BytesIO()
    writer = ChunkedWriter(stream, chunk_size=10**6, compression="")
    writer.start()
    schema = writer.register_schema("s", "jsonschema", b"{}")
    a, b, c = (writer.register_channel(f"/{n}", "json", schema) for n in "abc")
    sequences = dict.fromkeys((a, b, c), 0)
    writer.add_message(c, 7, b"single", 7)
    _add_rows(writer, _TAIL, (b,), sequences, [5, 3], [])
    _add_rows(writer, _ROW, (a, b, c), sequences, [9], [1.0], [b"x", b"y"])
    writer.add_message(b, 2, b"single", 2)
    _add_rows(writer, _TAIL, (b,), sequences, [8], [])
    writer.flush()
    writer.add_message(a, 11, b"next chunk", 11)
    writer.finish()
    chunks = _chunks_and_indexes(stream.getvalue())
    assert len(chunks) == 2
    for messages, indexes in chunks:
        expected = {}
        for channel, log_time, offset in messages:
            expected.setdefault(channel, []).append((log_time, offset))
        assert indexes == list(expected.items())
    assert [channel for channel, _ in chunks[0][1]] == [c, b, a]
    summary = make_reader(io.BytesIO(stream.getvalue())).get_summary()
    assert summary.statistics.channel_message_counts == {c: 2, b: 5, a: 2}
    assert (summary.statistics.message_start_time, summary.statistics.message_end_time) == (2, 11)


def test_records_whose_offsets_do_not_fit_their_channels_are_refused():
    writer = ChunkedWriter(io.BytesIO(), compression="")
    writer.start()
    schema = writer.register_schema("s", "jsonschema", b"{}")
    channels = tuple(writer.register_channel(f"/{n}", "json", schema) for n in "abc")
    values = np.zeros((1, 1))
    encoded = encode_rows(
        _ROW, values, np.ones(1, np.int64), np.array(channels), np.zeros(3, np.int64),
        strings=string_table([b"x", b"y"]),
    )  # fmt: skip
    with pytest.raises(ValueError, match="offsets of shape"):
        writer.add_records(encoded, channels[:2], np.ones(1, np.int64))
    writer.add_records(encoded, channels, np.ones(1, np.int64))
    writer.finish()
