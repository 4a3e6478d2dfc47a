"""MCAP message records of many rows in one compiled pass: the recorder's batch encoder.

The recorder writes eight protobuf messages per step and one per MAVLink frame. Each has
the same shape every time: fixed fields at fixed places, a timestamp, and at most two
variable byte strings (a shadow caster's fields; a frame's head and data). A
:class:`Layout` spells that shape out once, as a list of segments (constant bytes, a
double from the row, the timestamp field, a byte string of the row's, ...), one list per
message; :func:`encode_rows` then writes the MCAP message records of a whole batch of rows
into one buffer, in a numba loop, where the same work in Python costs a few microseconds
per message. The bytes are those of the one-``struct.pack``-per-message encoders of
:mod:`suav_sitl.record.wire`, which stay the readable reference (the tests hold the two
equal, and the wire encoders equal to the protobuf classes).

A message record is MCAP's: opcode, record length, channel id, sequence, log time and
publish time (both the row's ``log_time``), then the message's bytes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from mcap.opcode import Opcode

from suav_sitl.record.mcapio import MESSAGE_FIXED

#: Segment kinds of a layout (the first column of a compiled program).
_MESSAGE, _CONST, _DOUBLE, _TIMESTAMP, _FLAG, _BYTES, _LENGTH_DELIMITED = range(7)
_OPCODE_MESSAGE = int(Opcode.MESSAGE)
#: The longest timestamp field body: two tags and two varints of at most 10 bytes.
_TIMESTAMP_ROOM = 22


@dataclass(frozen=True)
class Double:
    """A little-endian double, the row's value of column ``name``."""

    name: str


@dataclass(frozen=True)
class Timestamp:
    """A ``google.protobuf.Timestamp`` field with tag ``tag``: the row's log time [ns]."""

    tag: int


@dataclass(frozen=True)
class Flag:
    """One byte, the row's flag (0 or 1)."""


@dataclass(frozen=True)
class Bytes:
    """The row's byte string number ``slot`` (0 or 1), as it is."""

    slot: int


@dataclass(frozen=True)
class LengthDelimited:
    """A length-delimited field with tag ``tag``: the varint length of the row's byte
    string number ``slot``, then the string."""

    tag: int
    slot: int


class Layout:
    """The messages a row becomes: one list of segments (``bytes`` for constant bytes,
    or a :class:`Double`, :class:`Timestamp`, :class:`Flag`, :class:`Bytes` or
    :class:`LengthDelimited`) per message, and the names of the row's columns."""

    def __init__(self, messages: list[list], columns: tuple[str, ...]):
        column = {name: k for k, name in enumerate(columns)}
        pool = bytearray()
        program = []
        for m, segments in enumerate(messages):
            program.append((_MESSAGE, m, 0))
            for segment in segments:
                if isinstance(segment, bytes):
                    program.append((_CONST, len(pool), len(segment)))
                    pool += segment
                elif isinstance(segment, Double):
                    program.append((_DOUBLE, column[segment.name], 0))
                elif isinstance(segment, Timestamp):
                    program.append((_TIMESTAMP, segment.tag, 0))
                elif isinstance(segment, Flag):
                    program.append((_FLAG, 0, 0))
                elif isinstance(segment, Bytes):
                    program.append((_BYTES, segment.slot, 0))
                elif isinstance(segment, LengthDelimited):
                    program.append((_LENGTH_DELIMITED, segment.slot, segment.tag))
                else:
                    raise TypeError(f"not a layout segment: {segment!r}")
        self.columns = tuple(columns)
        self.messages = len(messages)
        self.program = np.array(program, dtype=np.int64).reshape(-1, 3)
        self.pool = np.frombuffer(bytes(pool), dtype=np.uint8)
        room = {_MESSAGE: 1 + 8 + MESSAGE_FIXED, _DOUBLE: 8, _TIMESTAMP: 2 + _TIMESTAMP_ROOM}
        room |= {_FLAG: 1, _BYTES: 0, _LENGTH_DELIMITED: 1 + 10}
        #: At most this many bytes per row, its byte strings aside (constants included).
        self.row_room = len(pool) + sum(room.get(op[0], 0) for op in program)
        #: How many times a row's byte strings are written.
        self.string_uses = sum(op[0] in (_BYTES, _LENGTH_DELIMITED) for op in program)


@dataclass
class Encoded:
    """MCAP message records, back to back in ``data``; ``offsets[i, m]`` is where row i's
    message m starts in it (int64)."""

    data: memoryview
    offsets: np.ndarray
    start_time: int  # the earliest log time [ns] of the records
    end_time: int  # and the latest


def encode_rows(
    layout: Layout,
    values: np.ndarray,
    log_times: np.ndarray,
    channels: np.ndarray,
    sequences: np.ndarray,
    *,
    flags: np.ndarray | None = None,
    strings: tuple[bytes, np.ndarray] | None = None,
) -> Encoded:
    """The MCAP message records of ``len(values)`` rows laid out by ``layout``.

    ``values``: (rows, columns) float64, in ``layout.columns``' order; ``log_times``: the
    rows' log times [ns], int64; message m of every row goes on ``channels[m]``, row i's
    with sequence number ``sequences[m] + i`` (both int64). ``flags``: a uint8 per row, for
    :class:`Flag`; ``strings``: the rows' byte strings for :class:`Bytes` and
    :class:`LengthDelimited`, from :func:`string_table`.
    """
    rows = len(values)
    if flags is None:
        flags = np.zeros(rows, dtype=np.uint8)
    if strings is None:
        pool, lengths = b"", np.zeros((rows, 2), dtype=np.int64)
    else:
        pool, lengths = strings
    _check_shapes(layout, values, log_times, channels, sequences, flags, pool, lengths)
    room = rows * layout.row_room + layout.string_uses * len(pool)
    out = np.empty(room, dtype=np.uint8)
    offsets = np.empty((rows, layout.messages), dtype=np.int64)
    end, start_time, end_time = _encode(
        layout.program,
        layout.pool,
        np.ascontiguousarray(values, dtype=np.float64).view(np.int64),
        log_times,
        flags,
        np.frombuffer(pool, dtype=np.uint8),
        lengths,
        channels,
        sequences,
        out,
        offsets,
    )
    return Encoded(memoryview(out)[:end], offsets, int(start_time), int(end_time))


def _check_shapes(layout, values, log_times, channels, sequences, flags, pool, lengths) -> None:
    """The compiled loop trusts its arrays' sizes: they are checked here."""
    rows = len(values)
    if np.shape(values) != (rows, len(layout.columns)):
        raise ValueError(f"values must be (rows, {len(layout.columns)}), not {np.shape(values)}")
    if log_times.shape != (rows,) or flags.shape != (rows,) or lengths.shape != (rows, 2):
        raise ValueError("log_times, flags and the string lengths must have one entry per row")
    if channels.shape != (layout.messages,) or sequences.shape != (layout.messages,):
        raise ValueError(f"channels and sequences must have {layout.messages} entries")
    # The log times' signs and the string lengths' sum are checked by the loop itself.


def string_table(strings: list[bytes]) -> tuple[bytes, np.ndarray]:
    """The rows' byte strings, two per row (slots 0 and 1) in row order, for
    :func:`encode_rows`: joined, and their lengths, (rows, 2) int64."""
    lengths = np.fromiter(map(len, strings), dtype=np.int64, count=len(strings))
    return b"".join(strings), lengths.reshape(-1, 2)


@numba.njit(cache=True, inline="always")
def _put(out, pos, value, size):
    """``value`` as ``size`` little-endian bytes at ``out[pos]``; the position after."""
    for k in range(size):
        out[pos + k] = (value >> (8 * k)) & 0xFF
    return pos + size


@numba.njit(cache=True, inline="always")
def _varint(out, pos, value):
    """A base-128 varint of a non-negative ``value`` at ``out[pos]``; the position after."""
    while value > 0x7F:
        out[pos] = (value & 0x7F) | 0x80
        value >>= 7
        pos += 1
    out[pos] = value
    return pos + 1


@numba.njit(cache=True, inline="always")
def _copy(out, pos, source, start, length):
    for k in range(length):
        out[pos + k] = source[start + k]
    return pos + length


@numba.njit(cache=True)
def _check_rows(log_times, lengths, pool_size):
    """What ``_check_shapes`` leaves to the compiled loop, which is cheaper here; the
    earliest and latest log times (0 for no rows)."""
    total, start_time, end_time = 0, 0, 0
    if log_times.size:
        start_time = end_time = log_times[0]
    for i in range(log_times.size):
        start_time, end_time = min(start_time, log_times[i]), max(end_time, log_times[i])
        if log_times[i] < 0:
            raise ValueError("log times must not be negative (before 1970)")
        if lengths[i, 0] < 0 or lengths[i, 1] < 0:
            raise ValueError("the string lengths must not be negative")
        total += lengths[i, 0] + lengths[i, 1]
    if total != pool_size:
        raise ValueError("the string lengths do not add up to the string pool")
    return start_time, end_time


@numba.njit(cache=True)
def _encode(
    program, pool, bits, log_times, flags, strings, lengths, channels, sequences, out, offsets
):
    start_time, end_time = _check_rows(log_times, lengths, strings.size)
    timestamp = np.empty(_TIMESTAMP_ROOM, dtype=np.uint8)
    pos = 0
    string = 0  # where the row's first byte string starts in ``strings``
    for i in range(bits.shape[0]):
        starts = (string, string + lengths[i, 0])
        string += lengths[i, 0] + lengths[i, 1]
        log_time = log_times[i]
        # google.protobuf.Timestamp of the log time: seconds (field 1), nanos (field 2).
        timestamp[0] = 0x08
        n = _varint(timestamp, 1, log_time // 1_000_000_000)
        timestamp[n] = 0x10
        n = _varint(timestamp, n + 1, log_time % 1_000_000_000)
        start = -1
        for op in range(program.shape[0]):
            kind, a, b = program[op, 0], program[op, 1], program[op, 2]
            if kind == _MESSAGE:
                if start >= 0:  # the record length of the message before
                    _put(out, start + 1, pos - start - 9, 8)
                start = pos
                offsets[i, a] = pos
                out[pos] = _OPCODE_MESSAGE
                pos = _put(out, pos + 9, channels[a], 2)
                pos = _put(out, pos, sequences[a] + i, 4)
                pos = _put(out, pos, log_time, 8)
                pos = _put(out, pos, log_time, 8)
            elif kind == _CONST:
                pos = _copy(out, pos, pool, a, b)
            elif kind == _DOUBLE:
                pos = _put(out, pos, bits[i, a], 8)
            elif kind == _TIMESTAMP:
                out[pos] = a
                out[pos + 1] = n
                pos = _copy(out, pos + 2, timestamp, 0, n)
            elif kind == _FLAG:
                out[pos] = flags[i]
                pos += 1
            elif kind == _BYTES:
                pos = _copy(out, pos, strings, starts[a], lengths[i, a])
            else:  # _LENGTH_DELIMITED
                out[pos] = b
                pos = _varint(out, pos + 1, lengths[i, a])
                pos = _copy(out, pos, strings, starts[a], lengths[i, a])
        if start >= 0:
            _put(out, start + 1, pos - start - 9, 8)
    return pos, start_time, end_time
