"""Reading flight logs back: every channel as numpy arrays keyed by field.

The reader walks the file from the start, so it also reads a file whose writer was killed:
every complete chunk is kept, and the damaged tail is reported in ``FlightLog.problem``.
The records are framed by hand (opcode, length) and every record but a message is parsed by
the ``mcap`` library's own record classes; the messages are decoded with the file's own
protobuf schemas (``mcap_protobuf``). A one-hour flight reads in a few seconds.
"""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
from google.protobuf.descriptor import FieldDescriptor
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Metadata, Schema
from mcap_protobuf.decoder import DecoderFactory

from suav_sitl import limits
from suav_sitl.errors import UserError
from suav_sitl.flight_record import FIELDS
from suav_sitl.record import scene
from suav_sitl.record.log_checks import (
    LogFieldError,
    Table,
    check_record,
    decode,
    make_decoder,
    same_as_before,
)
from suav_sitl.record.mcapio import MAGIC
from suav_sitl.record.metadata import ABORTED, COMPLETED, STATUSES
from suav_sitl.record.schemas import OWN_MESSAGES, planned_path_field
from suav_sitl.record.writer import (
    OPTIONAL_STEP_TOPICS,
    STEP_TOPICS,
    TOPIC_CONTROL,
    TOPIC_MAVLINK,
    TOPIC_PLAN,
    TOPIC_POSE,
    TOPIC_SHADOW,
    TOPIC_SUN,
)

_NUMPY_TYPES = {
    FieldDescriptor.CPPTYPE_DOUBLE: np.float64,
    FieldDescriptor.CPPTYPE_FLOAT: np.float32,
    FieldDescriptor.CPPTYPE_INT32: np.int32,
    FieldDescriptor.CPPTYPE_INT64: np.int64,
    FieldDescriptor.CPPTYPE_UINT32: np.uint32,
    FieldDescriptor.CPPTYPE_UINT64: np.uint64,
    FieldDescriptor.CPPTYPE_BOOL: np.bool_,
    FieldDescriptor.CPPTYPE_ENUM: np.int32,
}


@dataclass
class FlightLog:
    """A flight log read into memory.

    Attributes
    ----------
    path : the file.
    channels : topic -> field -> array, one entry per message in time order. Every topic has
        ``t`` (simulation time since departure [s]: a ``suav_sitl`` message's own field
        ``t``, else the log time less :attr:`log_time_origin`) and ``log_time`` [ns since
        the Unix epoch] (any other message field of either name is stored as ``t_`` or
        ``log_time_``). ``timestamp`` fields are the messages' UTC times [s since the epoch]
        (in logs from before the times were UTC: t). Nested fields are joined by dots
        (``pose.position.x``); a ``google.protobuf.Timestamp`` becomes seconds. Repeated
        fields hold one array per message (an object array); strings and bytes are object
        arrays.
    messages : topic -> list of (t [s], decoded message), for the topics whose messages hold
        lists of sub-messages (the ``foxglove.SceneUpdate`` channels).
    metadata : name -> key -> value (strings, as stored).
    schemas : topic -> schema name.
    complete : whether the file ends with its footer.
    problem : what stopped the reading early, if anything ("" when complete).

    How the run ended is :attr:`status` (with :attr:`abort_reason`): a file can be complete
    (footer and all) and yet be the log of an aborted run.
    """

    path: Path
    channels: dict[str, dict[str, np.ndarray]]
    messages: dict[str, list[tuple[float, Any]]]
    metadata: dict[str, dict[str, str]]
    schemas: dict[str, str]
    complete: bool
    problem: str = ""
    _scenario: Any = field(default=None, repr=False)

    @property
    def truncated(self) -> bool:
        return not self.complete

    @property
    def status(self) -> str:
        """How the run that wrote the log ended: ``"completed"``, ``"aborted"`` (see
        :attr:`abort_reason`) or ``"incomplete"`` (the file was cut short, the writer killed).

        From the ``status`` record; a log without one (written before it existed, or cut
        short before it) is ``completed`` when it ends with its footer, else ``incomplete``.
        """
        recorded = self.metadata.get("status", {}).get("status", COMPLETED)
        if recorded == ABORTED:
            return ABORTED
        return COMPLETED if self.complete else INCOMPLETE

    @property
    def aborted(self) -> bool:
        return self.status == ABORTED

    @property
    def abort_reason(self) -> str:
        """Why the run was aborted, in one line ("" unless :attr:`aborted`)."""
        return self.metadata["status"].get("reason", "") if self.aborted else ""

    @property
    def scenario(self):
        """The scenario flown, parsed from the ``scenario`` metadata."""
        if self._scenario is None:
            from suav_sitl.scenario import parse_scenario

            info = self.metadata.get("scenario")
            if info is None:
                raise UserError(f"{self.path}: the log holds no scenario metadata")
            self._scenario = parse_scenario(info["text"], info.get("source", str(self.path)))
        return self._scenario

    @property
    def log_time_origin(self) -> int:
        """The log time of t = 0 [ns since the Unix epoch]: the departure in UTC, or 0 in a
        log from before the times were UTC."""
        return _log_time_origin(self.path, self.metadata)

    @property
    def departure_utc(self):
        """The flight's departure as an aware UTC datetime (from the scenario, so also for
        logs stamped from 1970)."""
        from suav_sitl.record.metadata import departure_utc

        return departure_utc(self.scenario)

    @property
    def source(self) -> str:
        return self.metadata.get("recording", {}).get("source", "")

    @property
    def plan_info(self) -> dict[str, Any]:
        """The ``plan`` metadata with its JSON values decoded; empty when there is none."""
        info = {}
        for key, value in self.metadata.get("plan", {}).items():
            try:
                info[key] = json.loads(value) if key in ("params", "history", "extra") else value
            except (ValueError, RecursionError):
                info[key] = value
        if "feasible" in info:
            info["feasible"] = info["feasible"] == "true"
        return info

    @property
    def plan(self) -> dict[str, np.ndarray] | None:
        """The planned path (the last ``/plan/path`` message), one array per field of the
        flight record (``suav_sitl.flight_record``)."""
        channel = self.channels.get(TOPIC_PLAN)
        if not channel or len(channel["t"]) == 0:
            return None
        path = {}
        for f in FIELDS:
            key = planned_path_field(f.name)
            if key in channel:
                path[f.name] = np.asarray(channel[key][-1])
            elif f.default is not None:  # a log from before the field existed
                path[f.name] = np.full(len(channel[planned_path_field("t")][-1]), f.default)
            else:
                raise UserError(f"{self.path}: the planned path has no {f.name!r}")
        return path

    @property
    def step_count(self) -> int:
        """Number of complete vehicle steps (all step channels present; a log from before
        an optional channel, such as ``/wind``, may lack it)."""
        if any(t not in self.channels for t in STEP_TOPICS if t not in OPTIONAL_STEP_TOPICS):
            return 0
        return min(len(self.channels[t]["t"]) for t in STEP_TOPICS if t in self.channels)

    @property
    def samples(self) -> dict[str, np.ndarray]:
        """The flown flight record (``suav_sitl.flight_record``, each field from the channel
        its ``Field.log`` names), plus ``bank_command`` and ``bank_limit`` (see ``schemas``).

        In the project's local frame (x north, y east, z up); t is the time from departure [s].
        A step cut short by a truncated file is dropped.
        """
        n = self.step_count
        if n == 0:
            raise UserError(f"{self.path}: the log holds no vehicle steps")
        # A log from before a channel existed (the wind) reads its fields' defaults.
        present = [topic for topic in STEP_TOPICS if topic in self.channels]
        ch = Table(
            {
                topic: Table(
                    {k: v[:n] for k, v in self.channels[topic].items()}, f"{self.path}: {topic}"
                )
                for topic in present
            },
            f"{self.path}: channels",
        )
        self._check_aligned(ch)
        pose = ch[TOPIC_POSE]
        enu = np.column_stack([pose[f"pose.position.{c}"] for c in "xyz"])
        ch[TOPIC_POSE] = dict(zip("xyz", scene.enu_to_local(enu), strict=True))
        samples = {}
        for f in FIELDS:
            if f.name == "t":
                values = ch[TOPIC_CONTROL]["t"]
            elif f.log[0] not in ch and f.default is not None:
                values = np.full(n, f.default)
            else:
                values = ch[f.log[0]][f.log[1]]
            samples[f.name] = np.asarray(values, dtype=f.dtype)
        samples["bank_command"] = ch[TOPIC_CONTROL]["bank_command"]
        samples["bank_limit"] = ch[TOPIC_CONTROL]["bank_limit"]
        self._check_positions(samples)
        self._check_finite(samples)
        return samples

    def _check_positions(self, samples: dict[str, np.ndarray]) -> None:
        """Refuse logged positions that are not finite or lie beyond what a scenario allows
        (``limits``): a damaged log, which the checks must not take for a flight."""
        bounds = {"x": limits.MAX_COORDINATE, "y": limits.MAX_COORDINATE, "z": limits.MAX_HEIGHT}
        for name, bound in bounds.items():
            bad = np.flatnonzero(~(np.abs(samples[name]) <= bound))
            if len(bad):
                k = int(bad[0])
                raise UserError(
                    f"{self.path}: step {k}: {name} = {float(samples[name][k])!r} m lies "
                    f"beyond +-{bound:g} m (a damaged log)"
                )

    def _check_finite(self, samples: dict[str, np.ndarray]) -> None:
        """Refuse a logged number that is NaN or infinite: no flight logs one (a damaged
        log), and a NaN compares false with every bound a check would hold it to."""
        for name, values in samples.items():
            if values.dtype.kind != "f":
                continue
            bad = np.flatnonzero(~np.isfinite(values))
            if len(bad):
                k = int(bad[0])
                raise UserError(
                    f"{self.path}: step {k}: {name} = {float(values[k])!r} is not a finite "
                    "number (a damaged log)"
                )

    def _check_aligned(self, channels=None) -> None:
        """Raise :class:`UserError` when a step channel's times differ from ``/control``'s
        over the complete steps (a damaged log)."""
        n = self.step_count
        channels = self.channels if channels is None else channels
        for topic in STEP_TOPICS:
            if n and topic in channels:
                times = channels[topic]["log_time"][:n]
                if not np.array_equal(times, channels[TOPIC_CONTROL]["log_time"][:n]):
                    raise UserError(f"{self.path}: {topic} is not aligned with {TOPIC_CONTROL}")

    @property
    def attitude(self) -> dict[str, np.ndarray]:
        """Heading (wrapped) and bank [rad] recovered from the pose quaternions."""
        pose = self.channels[TOPIC_POSE]
        q = np.column_stack([pose[f"pose.orientation.{c}"] for c in "xyzw"])
        heading, bank = scene.heading_and_bank(q)
        return {"t": pose["t"], "heading": heading, "bank": bank}

    @property
    def mavlink(self) -> dict[str, np.ndarray]:
        """``/mavlink``: t, direction, name, msg_id, system_id, component_id, data (bytes)."""
        return self.channels.get(TOPIC_MAVLINK, {})


_RAW = object()
_TIME_TYPES = ("google.protobuf.Timestamp", "google.protobuf.Duration")


def _is_repeated(fd) -> bool:
    if hasattr(fd, "is_repeated"):
        return bool(fd.is_repeated)
    return fd.label == FieldDescriptor.LABEL_REPEATED  # protobuf < 6


class _Extractor:
    """Pulls the fields of one message type out of decoded messages, one C call a message.

    Every scalar field, nested fields joined by dots, is read with a single
    ``operator.attrgetter`` into a row; the rows are turned into columns at the end.
    """

    def __init__(self, descriptor):
        self.fields: list[tuple[str, str, int]] = []  # (name, kind, first index in the row)
        self.has_nested_lists = False
        self._attrs: list[str] = []
        self._walk(descriptor, "", "")
        self.get = attrgetter(*self._attrs) if self._attrs else (lambda message: ())
        self.rows: list[tuple] = []
        self.times: list[int] = []

    def _add(self, name: str, kind, *attrs: str) -> None:
        if name in ("t", "log_time"):  # reserved for the log time of every channel
            name = f"{name}_"
        self.fields.append((name, kind, len(self._attrs)))
        self._attrs.extend(attrs)

    def _walk(self, descriptor, attr_prefix, prefix):
        for fd in descriptor.fields:
            name = f"{prefix}{fd.name}"
            attr = f"{attr_prefix}{fd.name}"
            repeated = _is_repeated(fd)
            if fd.cpp_type == FieldDescriptor.CPPTYPE_MESSAGE:
                if repeated:
                    self.has_nested_lists = True
                elif fd.message_type.full_name in _TIME_TYPES:
                    self._add(name, "time", f"{attr}.seconds", f"{attr}.nanos")
                else:
                    self._walk(fd.message_type, f"{attr}.", f"{name}.")
            elif repeated:
                self._add(name, "list", attr)
            elif fd.cpp_type == FieldDescriptor.CPPTYPE_STRING:
                self._add(name, "object", attr)
            else:
                self._add(name, _NUMPY_TYPES.get(fd.cpp_type, np.float64), attr)

    def add(self, message, log_time: int) -> None:
        row = self.get(message)
        self.rows.append(row if isinstance(row, tuple) else (row,))
        self.times.append(log_time)

    def arrays(self) -> dict[str, np.ndarray]:
        columns = list(zip(*self.rows, strict=True)) if self.rows else [()] * len(self._attrs)
        out = {}
        for name, kind, index in self.fields:
            values = columns[index]
            if kind == "time":
                seconds = np.asarray(values, dtype=np.float64)
                out[name] = seconds + np.asarray(columns[index + 1], dtype=np.float64) * 1e-9
            elif kind in ("list", "object"):
                array = np.empty(len(values), dtype=object)
                array[:] = [np.asarray(v) for v in values] if kind == "list" else values
                out[name] = array
            else:
                out[name] = np.asarray(values, dtype=kind)
        return out


#: Log times [ns] must fit numpy's int64 (2**63 ns is about 292 years).
_MAX_LOG_TIME = 2**63
#: A message's own t [s] must be less than this, in size, to be a log time (as ns in int64).
_MAX_T = 9e9
_RECORD = struct.Struct("<BQ")  # opcode, length
_MESSAGE = struct.Struct("<HIQQ")  # channel, sequence, log time, publish time
_PARSED = {
    Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel,
    Opcode.METADATA: Metadata,
    Opcode.FOOTER: Footer,
}


class _Records:
    """The records of an MCAP file in order; stops quietly at a damaged or missing tail.

    Yields schema, channel, metadata and footer records (``mcap.records`` objects) and, for
    every message, a tuple (channel id, log time, data). Chunks are opened here, with their
    CRC checked; so is the data section's CRC, where the DataEnd record gives one (a file
    that fails it is read, but not called complete); message index and summary records are
    skipped. Only the reading of records
    is guarded: a failure while decoding a message that was read whole propagates.
    """

    def __init__(self, path: Path):
        self.path = path
        self.problem = ""
        self.bad_magic = False
        self.closed = False  # the footer and the closing magic were read
        self.damaged = ""  # why a file read to its footer is nevertheless damaged

    def __iter__(self) -> Iterator:
        data = memoryview(self.path.read_bytes())
        if bytes(data[: len(MAGIC)]) != MAGIC:
            self.bad_magic, self.problem = True, "bad magic"
            return
        position, size = len(MAGIC), len(data)
        while True:
            if position + _RECORD.size > size:
                self.problem = (
                    "the file ends without its footer"
                    if position == size
                    else ("stopped at an incomplete record")
                )
                return
            opcode, length = _RECORD.unpack_from(data, position)
            start, end = position + _RECORD.size, position + _RECORD.size + length
            if end > size:
                self.problem = "stopped at an incomplete record"
                return
            if opcode == Opcode.CHUNK:
                try:
                    records = self._chunk(data[start:end])
                except Exception as error:  # noqa: BLE001 - a damaged chunk ends the reading
                    self.problem = f"stopped at a damaged chunk ({type(error).__name__})"
                    return
                yield from records
            elif opcode == Opcode.MESSAGE:
                if length < _MESSAGE.size:
                    raise UserError(f"{self.path}: byte {position}: a damaged message record")
                channel, _, log_time, _ = _MESSAGE.unpack_from(data, start)
                yield channel, log_time, bytes(data[start + _MESSAGE.size : end])
            elif opcode == Opcode.DATA_END and length >= 4:
                (crc,) = struct.unpack_from("<I", data, start)
                if crc and zlib.crc32(data[:position]) != crc:
                    self.damaged = "the data section fails its CRC (a damaged file)"
            elif opcode in _PARSED:
                record = self._parsed(opcode, data[start:end], position)
                yield record
                if opcode == Opcode.FOOTER:
                    if bytes(data[end : end + len(MAGIC)]) != MAGIC:
                        self.problem = "the closing magic is missing"
                    else:
                        self.closed = True
                    return
            position = end

    def _parsed(self, opcode: int, body: memoryview, position: int):
        """A schema, channel, metadata or footer record outside a chunk (no CRC guards it),
        with every field checked; a damaged one raises :class:`UserError`."""
        try:
            record = _PARSED[opcode].read(ReadDataStream(BytesIO(bytes(body))))
            check_record(record)
        except Exception as error:  # noqa: BLE001 - any parse failure is a damaged record
            name = Opcode(opcode).name.lower()
            raise UserError(
                f"{self.path}: byte {position}: a damaged {name} record ({type(error).__name__})"
            ) from None
        return record

    @staticmethod
    def _chunk(body: memoryview) -> list:
        chunk = Chunk.read(ReadDataStream(BytesIO(bytes(body))))
        if chunk.compression == "zstd":
            import zstandard

            records = zstandard.decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4":
            import lz4.frame

            records = lz4.frame.decompress(chunk.data)
        elif chunk.compression == "":
            records = chunk.data
        else:
            raise ValueError(f"unknown chunk compression {chunk.compression!r}")
        if chunk.uncompressed_crc and zlib.crc32(records) != chunk.uncompressed_crc:
            raise ValueError("chunk CRC mismatch")
        out = []
        position, size = 0, len(records)
        unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE.unpack_from
        while position < size:
            opcode, length = unpack_record(records, position)
            start = position + 9
            end = start + length
            if opcode == Opcode.MESSAGE:
                channel, _, log_time, _ = unpack_message(records, start)
                out.append((channel, log_time, records[start + 22 : end]))
            elif opcode in _PARSED:
                out.append(_PARSED[opcode].read(ReadDataStream(BytesIO(records[start:end]))))
            position = end
        if position != size:
            raise ValueError("chunk records overrun")
        return out


def _reference(schema_name: str):
    """The descriptor this package writes under ``schema_name``, or None for a foreign
    type."""
    from google.protobuf import descriptor_pool

    from suav_sitl.record import schemas

    for pool in (schemas._POOL, descriptor_pool.Default()):
        try:
            return pool.FindMessageTypeByName(schema_name)
        except KeyError:
            continue
    return None


def _check_fields(path: Path, topic: str, schema_name: str, extractor: _Extractor) -> None:
    """Refuse a channel whose schema names a field (or a field type) that this package's
    message of that name lacks: a renamed or damaged field. Fields may be missing (a log
    from before they existed)."""
    reference = _reference(schema_name)
    if reference is None:
        return
    known = {(name, str(kind)) for name, kind, _ in _Extractor(reference).fields}
    for name, kind, _ in extractor.fields:
        if (name, str(kind)) not in known:
            raise UserError(
                f"{path}: {topic}: schema {schema_name} has a field {name!r} "
                "that this version does not write (a damaged or foreign log)"
            )


#: ``FlightLog.status`` of a file cut short.
INCOMPLETE = "incomplete"


def _log_time_origin(path: Path, metadata: dict) -> int:
    """The log time of t = 0 [ns]: the ``recording`` record's ``log_time_origin``, or 0 in
    a log from before it (stamped at t since departure)."""
    text = metadata.get("recording", {}).get("log_time_origin")
    if text is None:
        return 0
    if not (text.isascii() and text.isdigit()) or int(text) >= _MAX_LOG_TIME:
        raise UserError(
            f"{path}: metadata 'recording': log_time_origin {text!r} is not a log time in ns"
        )
    return int(text)


def _times(path: Path, topic: str, schema_name: str, arrays: dict, origin: int) -> np.ndarray:
    """A channel's ``t`` [s since departure]: a ``suav_sitl`` message's own field ``t``
    (which must agree with its log time), else the log time less ``origin``.

    The field is read where it is (stored by the extractor as ``t_``) and removed from
    ``arrays``; a ``suav_sitl`` message from before the field existed has none."""
    since = arrays["log_time"] - origin
    own = arrays.get("t_") if schema_name in OWN_MESSAGES else None
    if own is None or own.dtype != np.float64:
        return since * 1e-9
    del arrays["t_"]
    finite = np.isfinite(own) & (np.abs(own) < _MAX_T)
    stamped = np.zeros(len(own), np.int64)
    stamped[finite] = np.round(own[finite] * 1e9)
    bad = np.flatnonzero(~finite | (stamped != since))
    if len(bad):
        k = int(bad[0])
        raise UserError(
            f"{path}: {topic}: message {k} has t = {float(own[k])!r} s but is logged at "
            f"{float(since[k] * 1e-9)!r} s after departure (damaged)"
        )
    return own


def _check_status(path: Path, status: Table) -> None:
    """Refuse a ``status`` record that says neither completed nor aborted, or gives a reason
    with completed or none with aborted (damaged)."""
    value, reason = status["status"], status["reason"]
    if value not in STATUSES:
        raise UserError(
            f"{path}: metadata 'status': status {value!r} is not one of "
            f"{', '.join(STATUSES)} (a damaged or foreign log)"
        )
    if (value == ABORTED) != bool(reason):
        raise UserError(
            f"{path}: metadata 'status': status {value!r} with reason {reason!r} (damaged)"
        )


def read_log(path: str | Path) -> FlightLog:
    """Read a flight log written by :class:`~suav_sitl.record.FlightRecorder`.

    A file that was cut short (the writer killed) is read up to its last complete chunk;
    ``FlightLog.complete`` is then False and ``FlightLog.problem`` says what was found.
    Raises :class:`UserError` for a file that is missing or not MCAP at all.
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such log file")
    with open(path, "rb") as stream:
        head = stream.read(len(MAGIC))
    if not MAGIC.startswith(head):
        raise UserError(f"{path}: not an MCAP file")
    # A file cut inside its magic (or before it: a log being opened, or killed before its
    # first write) is an empty, incomplete log.
    if len(head) < len(MAGIC):
        return FlightLog(path, {}, {}, {}, {}, complete=False, problem="the file ends early")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, Any] = {}
    extractors: dict[int, _Extractor] = {}
    nested: dict[int, list] = {}
    raw: dict[int, list] = {}
    metadata: dict[str, dict[str, str]] = {}
    factory = DecoderFactory()
    records = _Records(path)
    for record in records:
        if type(record) is tuple:
            channel_id, log_time, data = record
            if log_time >= _MAX_LOG_TIME:
                raise UserError(f"{path}: a message's log time {log_time} ns is out of range")
            decoder = decoders.get(channel_id)
            if decoder is None:
                if channel_id not in channels:
                    raise UserError(f"{path}: a message on channel {channel_id}, never defined")
                channel = channels[channel_id]
                schema = schemas.get(channel.schema_id)
                decoder = decoders[channel_id] = make_decoder(path, factory, channel, schema, _RAW)
            if decoder is _RAW:  # no protobuf schema: keep the bytes
                raw.setdefault(channel_id, []).append((log_time, data))
                continue
            message = decode(path, channels[channel_id].topic, decoder, data)
            extractor = extractors.get(channel_id)
            if extractor is None:
                extractor = extractors[channel_id] = _Extractor(message.DESCRIPTOR)
                topic, schema = (
                    channels[channel_id].topic,
                    schemas.get(channels[channel_id].schema_id),
                )
                _check_fields(path, topic, schema.name if schema else "", extractor)
            extractor.add(message, log_time)
            if extractor.has_nested_lists:
                nested.setdefault(channel_id, []).append((log_time, message))
        elif isinstance(record, Channel):
            channels[record.id] = same_as_before(path, channels.get(record.id), record)
        elif isinstance(record, Schema):
            schemas[record.id] = same_as_before(path, schemas.get(record.id), record)
        elif isinstance(record, Metadata):
            metadata[record.name] = Table(record.metadata, f"{path}: metadata {record.name!r}")
            if record.name == "status":
                _check_status(path, metadata["status"])
    if records.bad_magic:
        raise UserError(f"{path}: not an MCAP file")
    complete = records.closed and not records.damaged
    problem = "" if complete else records.damaged or records.problem

    origin = _log_time_origin(path, metadata)
    out_channels: dict[str, dict[str, np.ndarray]] = {}
    out_messages: dict[str, list] = {}
    out_schemas: dict[str, str] = {}
    for channel_id, channel in channels.items():
        topic = channel.topic
        schema = schemas.get(channel.schema_id)
        out_schemas[topic] = schema.name if schema else ""
        if channel_id in extractors:
            log_time = np.asarray(extractors[channel_id].times, dtype=np.int64)
            arrays = extractors[channel_id].arrays()
            order = np.argsort(log_time, kind="stable")
            arrays = {k: v[order] for k, v in arrays.items()}
            arrays["log_time"] = log_time[order]
            arrays["t"] = _times(path, topic, out_schemas[topic], arrays, origin)
            out_channels[topic] = Table(arrays, f"{path}: {topic}")
            if channel_id in nested:
                out_messages[topic] = sorted(
                    ((float((t - origin) * 1e-9), m) for t, m in nested[channel_id]),
                    key=lambda item: item[0],
                )
        elif channel_id in raw:
            log_time = np.asarray([r[0] for r in raw[channel_id]], dtype=np.int64)
            data = np.empty(len(log_time), dtype=object)
            data[:] = [r[1] for r in raw[channel_id]]
            out_channels[topic] = Table(
                {"log_time": log_time, "t": (log_time - origin) * 1e-9, "data": data},
                f"{path}: {topic}",
            )
        else:
            out_channels[topic] = Table(
                {"log_time": np.zeros(0, np.int64), "t": np.zeros(0)}, f"{path}: {topic}"
            )
    log = FlightLog(
        path=path,
        channels=Table(out_channels, f"{path}: channels"),
        messages=out_messages,
        metadata=Table(metadata, f"{path}: metadata"),
        schemas=out_schemas,
        complete=complete,
        problem=problem,
    )
    log._check_aligned()  # before any output is made of it
    return log


__all__ = ["FlightLog", "LogFieldError", "read_log", "TOPIC_SHADOW", "TOPIC_SUN"]
