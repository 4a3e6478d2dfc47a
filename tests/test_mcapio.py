"""The project's MCAP writer: its files read with ``mcap``'s own reader, and compressing
chunks in a thread writes the same file, byte for byte, as compressing them in line."""

from __future__ import annotations

import io

import numpy as np
import pytest
from mcap.reader import make_reader

from suav_sitl.record.mcapio import ChunkedWriter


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
        payloads = [rng.bytes(int(rng.integers(1, 60))) for _ in channels]
        writer.add_step(channels, sequences, 1000 * step, payloads)
        if step % 97 == 0:
            writer.add_metadata(f"m{step}", {"step": str(step)})
        if step % 50 == 0:
            writer.flush()  # a chunk closed by time, as the recorder's flush_interval does
    writer.add_messages(channels[0], [(10**6 + k, b"tail") for k in range(30)], sequences[1])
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
