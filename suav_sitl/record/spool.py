"""The flight recorder in a child process: the flight loop only packs bytes into a pipe.

A lockstep flight sends and receives about twenty MAVLink frames per 0.1 s step, and turning
each into an MCAP message costs a few microseconds of Python; in the ground station's own
loop that alone costs the flight a fifth of its speed. :class:`BackgroundRecorder` has the
API of :class:`~suav_sitl.record.FlightRecorder` (both are a
:class:`~suav_sitl.record.recorder.Recorder`), but ``record_step`` and ``record_mavlink``
only pack their arguments into a buffer (one ``struct.pack``; the step's layout follows the
flight record's fields), every other call is forwarded pickled, and the buffer goes down a
pipe once per step. A child
process (``python -m suav_sitl.record.spool``) runs the real recorder on another core.

What is kept when the flight stops:

- ``close()``, Ctrl-C or SIGTERM in the parent: the child is told to finish and the parent
  waits for the file to be complete.
- The parent killed (SIGKILL): the child reads the end of the pipe and finishes the file, so
  it is complete up to the last step the parent sent (and marked aborted).
- Both killed: the chunks the child had written remain readable, as with the in-process
  recorder.

The log's ``status`` record is the parent's: ``aborted`` when its ``close()`` ran on an
exception's way out (the reason goes down the pipe with the close), and also when the parent
went without closing or the child got SIGTERM.

The child ignores SIGINT (a Ctrl-C in a terminal reaches the whole process group; the parent
handles it) and finishes the file on SIGTERM, at a safe point (never mid-message).
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import pickle
import signal
import struct
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

from suav_sitl.errors import UserError
from suav_sitl.flight_record import FIELDS, NAMES
from suav_sitl.record.recorder import DIRECTIONS, UPLINK, RecorderBase
from suav_sitl.record.writer import FlightRecorder

_HEAD = struct.Struct("<BI")  # operation, payload length
_CODES = {float: "d", int: "q", bool: "?"}
#: A step: the flight record's fields, then the bank command, the bank limit, latitude,
#: longitude and altitude (NaN where not given).
_STEP = struct.Struct("<" + "".join(_CODES[f.dtype] for f in FIELDS) + "ddddd")
_N_FIELDS = len(FIELDS)
_FRAME = struct.Struct("<dqqqBH")  # t, msg_id, system, component, direction, name length
_NONE = -(1 << 62)  # an integer argument that was not given

OP_INIT, OP_STEP, OP_FRAME, OP_CALL, OP_CLOSE = b"ISMCX"
#: Pending bytes after which the buffer goes down the pipe even between steps.
_SEND_AT = 1 << 16
CLOSE_TIMEOUT = 120.0  # [s] for the child to finish the file
#: The reason an aborted log gives when the recorder's owner went without closing it.
_PARENT_GONE = "the recording process ended without closing the log (killed?)"


def _optional(value) -> float:
    return math.nan if value is None else float(value)


def _forwarded(name: str):
    """A method that runs ``FlightRecorder.<name>`` in the child (same signature and docs);
    its arguments are pickled, and go down the pipe at once."""

    @functools.wraps(getattr(FlightRecorder, name))
    def forward(self, *args, **kwargs) -> None:
        self._call_op(OP_CALL, pickle.dumps((name, args, kwargs)))

    return forward


class BackgroundRecorder(RecorderBase):
    """:class:`~suav_sitl.record.FlightRecorder` with the work done in a child process.

    Takes the same arguments (see there); made by ``open_recorder(..., background=True)``.
    ``record_step`` sends the buffered calls to the child; a call that the child fails on
    is reported by the next ``close()``, which raises :class:`~suav_sitl.errors.UserError`
    with the child's last error line.
    """

    def __init__(
        self,
        path: str | Path,
        scenario,
        *,
        handle_signals: bool = True,
        **options: Any,
    ):
        self.path = Path(path)
        self.scenario = scenario
        self._lock = threading.RLock()
        self._buffer = bytearray()
        self._closed = False
        self._busy = 0
        self._pending_signal: int | None = None
        self._previous_handlers: dict[int, Any] = {}
        self._main_ident = threading.main_thread().ident
        self._schema_cache: dict[type, tuple[str, bytes]] = {}
        self._max_bank = float(scenario.aircraft.max_bank)
        self.step_count = 0
        self.mavlink_count = 0
        # The child's stderr goes to a file, not a pipe: a pipe could fill up and block it.
        self._errors = tempfile.TemporaryFile()  # noqa: SIM115 - closed by close()
        self._process = subprocess.Popen(
            [sys.executable, "-m", "suav_sitl.record.spool"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._errors,
        )
        self._pipe = self._process.stdin
        _grow_pipe(self._pipe)
        self._send(OP_INIT, pickle.dumps((str(self.path), scenario, options)))
        self._push()
        # Wait until the child has opened the file: its start-up (imports) must not stall
        # the flight, which would otherwise fill the pipe before the child reads it.
        ready = self._process.stdout.read(1)
        self._process.stdout.close()
        if ready != b"+":
            self.close()
            raise UserError(f"{self.path}: the recorder process did not start")
        if handle_signals:
            self._install_signal_handlers()

    def close(self) -> None:
        """Send what is left, let the child finish the file, and wait for it."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                try:  # the child writes the status: completed, or aborted for this reason
                    self._send(OP_CLOSE, self._closing_reason().encode())
                    self._push()
                    self._pipe.close()
                except (BrokenPipeError, OSError, ValueError):
                    pass
                try:
                    code = self._process.wait(CLOSE_TIMEOUT)
                except subprocess.TimeoutExpired:
                    self._process.kill()
                    code = self._process.wait()
                self._errors.seek(0)
                error = self._errors.read().decode(errors="replace").strip()
                self._errors.close()
                if code != 0:
                    last = error.splitlines()[-1] if error else f"exit status {code}"
                    raise UserError(f"{self.path}: the recorder process failed: {last}")
            finally:
                self._restore_signal_handlers()

    # -- plumbing --------------------------------------------------------------------------
    def _send(self, op: int, payload: bytes) -> None:
        self._buffer += _HEAD.pack(op, len(payload))
        self._buffer += payload

    def _push(self) -> None:
        if self._buffer:
            data, self._buffer = self._buffer, bytearray()
            try:
                self._pipe.write(data)
                self._pipe.flush()
            except (BrokenPipeError, OSError) as error:
                raise UserError(
                    f"{self.path}: the recorder process has gone ({error.__class__.__name__})"
                ) from None

    def _call_op(self, op: int, payload: bytes, push: bool = True) -> None:
        main = threading.get_ident() == self._main_ident
        if main:
            self._busy += 1
        try:
            with self._lock:
                if self._closed:
                    raise ValueError(f"{self.path}: the flight recorder is closed")
                self._send(op, payload)
                if push or len(self._buffer) >= _SEND_AT:
                    self._push()
        finally:
            if main:
                self._busy -= 1
                self._raise_pending()

    # -- the recorder API: the two per-step calls packed by hand, the rest forwarded -------
    def record_step(
        self,
        record,
        bank_command: float | None = None,
        *,
        bank_limit: float | None = None,
        latitude: float | None = None,
        longitude: float | None = None,
        altitude: float | None = None,
    ) -> None:
        """See :meth:`FlightRecorder.record_step`; also sends the buffered calls."""
        payload = _STEP.pack(
            *[record[name] for name in NAMES],
            record["bank"] if bank_command is None else bank_command,
            self._max_bank if bank_limit is None else bank_limit,
            _optional(latitude),
            _optional(longitude),
            _optional(altitude),
        )
        self._call_op(OP_STEP, payload)
        self.step_count += 1

    def record_mavlink(
        self,
        t: float,
        data: bytes,
        direction: str,
        *,
        name: str | None = None,
        msg_id: int | None = None,
        system_id: int | None = None,
        component_id: int | None = None,
    ) -> None:
        """See :meth:`FlightRecorder.record_mavlink`; buffered until the next step."""
        self._check_direction(direction)
        label = b"" if name is None else name.encode()
        payload = (
            _FRAME.pack(
                t,
                _NONE if msg_id is None else msg_id,
                _NONE if system_id is None else system_id,
                _NONE if component_id is None else component_id,
                0 if direction == UPLINK else 1,
                len(label),
            )
            + label
            + bytes(data)
        )
        self._call_op(OP_FRAME, payload, push=False)
        self.mavlink_count += 1

    def write_message(self, topic: str, message, t: float) -> None:
        """See :meth:`FlightRecorder.write_message`; sent serialised, with its schema."""
        cls = type(message)
        schema = self._schema_cache.get(cls)
        if schema is None:
            from mcap_protobuf.schema import build_file_descriptor_set

            schema = (cls.DESCRIPTOR.full_name, build_file_descriptor_set(cls).SerializeToString())
            self._schema_cache[cls] = schema
        self.write_encoded(topic, schema[0], schema[1], message.SerializeToString(), t)

    def drain(self) -> None:
        """Nothing to do: the child encodes what it is sent (see
        :meth:`FlightRecorder.drain`)."""

    flush = _forwarded("flush")
    write_encoded = _forwarded("write_encoded")
    add_metadata = _forwarded("add_metadata")
    event = _forwarded("event")
    record_plan = _forwarded("record_plan")
    record_buildings = _forwarded("record_buildings")


# --------------------------------------------------------------------------------------------
# The child
# --------------------------------------------------------------------------------------------


def _grow_pipe(pipe, size: int = 1 << 20) -> None:
    """Give the pipe room for about a second of a lockstep flight (Linux; else a no-op)."""
    try:
        import fcntl

        fcntl.fcntl(pipe.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), size)
    except (ImportError, OSError):
        pass


def _read_exactly(stream, n: int) -> bytes | None:
    data = stream.read(n)
    return data if len(data) == n else None


def serve(stream, ready=None) -> int:
    """Run a recorder fed by the operations on ``stream`` until OP_CLOSE or the end.

    ``ready``, a binary stream, gets one byte once the file is open.
    """
    head = _read_exactly(stream, _HEAD.size)
    if head is None or head[0] != OP_INIT:
        return 0  # the parent went before it said anything
    path, scenario, options = pickle.loads(_read_exactly(stream, _HEAD.unpack(head)[1]))
    # SIGTERM (where its default is in place) becomes SystemExit at a safe point, which the
    # with-block turns into a finished file marked aborted.
    with FlightRecorder(path, scenario, handle_signals=True, **options) as recorder:
        if ready is not None:
            ready.write(b"+")
            ready.flush()
            ready.close()
        while True:
            head = _read_exactly(stream, _HEAD.size)
            op, length = _HEAD.unpack(head) if head is not None else (OP_CLOSE, 0)
            payload = _read_exactly(stream, length) if length else b""
            if head is None or payload is None:
                # The parent is gone: finish the file with what came.
                recorder.mark_aborted(_PARENT_GONE)
                break
            if op == OP_FRAME:
                t, msg_id, system, component, flag, name_length = _FRAME.unpack_from(payload)
                start = _FRAME.size
                name = payload[start : start + name_length].decode() if name_length else None
                recorder.record_mavlink(
                    t,
                    payload[start + name_length :],
                    DIRECTIONS[flag],
                    name=name,
                    msg_id=None if msg_id == _NONE else msg_id,
                    system_id=None if system == _NONE else system,
                    component_id=None if component == _NONE else component,
                )
            elif op == OP_STEP:
                values = _STEP.unpack(payload)
                command, limit, lat, lon, alt = values[_N_FIELDS:]
                recorder.record_step(
                    dict(zip(NAMES, values[:_N_FIELDS], strict=True)),
                    command,
                    bank_limit=limit,
                    latitude=None if math.isnan(lat) else lat,
                    longitude=None if math.isnan(lon) else lon,
                    altitude=None if math.isnan(alt) else alt,
                )
            elif op == OP_CALL:
                method, args, kwargs = pickle.loads(payload)
                getattr(recorder, method)(*args, **kwargs)
            elif op == OP_CLOSE:
                recorder.mark_aborted(payload.decode(errors="replace"))
                break
            else:
                raise ValueError(f"unknown recorder operation {op!r}")
    return 0


def main() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C for the group
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # the recorder's safe points handle it
    with contextlib.suppress(AttributeError, OSError):
        os.nice(19)  # the flight's processes come first; the writer takes the time they leave
    try:
        return serve(sys.stdin.buffer, sys.stdout.buffer)
    except SystemExit as stop:
        if stop.code == 128 + signal.SIGTERM:
            return 0  # the file is finished, as SIGTERM asks
        raise
    except BaseException as error:
        print(f"suav-sitl recorder: {type(error).__name__}: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    raise SystemExit(main())
