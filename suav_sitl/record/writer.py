"""The flight recorder: one MCAP file per flight, stamped with simulation time.

Channels (topic, schema; all protobuf, see :mod:`suav_sitl.record.schemas` for why):

==================  =========================  =================================================
``/vehicle/pose``   ``foxglove.PoseInFrame``   position and attitude in ``enu`` (see ``scene``)
``/vehicle/fix``    ``foxglove.LocationFix``   WGS-84 latitude, longitude, height [deg, m]
``/energy``         ``suav_sitl.Energy``       E_total, P_in, P_out; beam, diffuse, reflected
``/shadow``         ``suav_sitl.Shadow``       the shadow flag and the casting building
``/sun``            ``suav_sitl.Sun``          elevation, azimuth, cos_incidence
``/control``        ``suav_sitl.Control``      commanded and flown bank, heading
``/wind``           ``suav_sitl.Wind``         the wind at the aircraft (NEU), its turbulence
``/tf``             ``foxglove.FrameTransform`` ``enu`` to the body frame ``aircraft`` (FLU)
``/plan/path``      ``suav_sitl.PlannedPath``  the planned path's per-step record
``/plan/scene``     ``foxglove.SceneUpdate``   the planned path as a line, coloured by shadow
``/scene/buildings`` ``foxglove.SceneUpdate``  the buildings as superquadric meshes
``/scene/shadows``  ``foxglove.SceneUpdate``   shadow regions at flight height, sun arrow
``/mavlink``        ``suav_sitl.MavlinkFrame`` every MAVLink frame: raw bytes, name, direction
``/events``         ``foxglove.Log``           mission events in words
==================  =========================  =================================================

Which field of the flight record (:mod:`suav_sitl.flight_record`) each per-step channel
carries is said there, by ``Field.log``; the scene channels are drawn as
:mod:`suav_sitl.record.scene` describes (:mod:`suav_sitl.record.scene_messages`).

Metadata records: ``recording`` (format, source, frame, time base, departure), ``scenario``
(the TOML text and its file), ``plan`` (method, objective, seed, parameters, cost, ...),
``versions`` (package versions) and, written by ``close``, ``status`` (``completed``, or
``aborted`` with the reason: an exception or a signal ended the run); see
:mod:`suav_sitl.record.metadata`.

Time: every message's ``log_time`` and ``publish_time``, and the ``timestamp`` inside it, is
the flight's real time: the departure in UTC plus the simulation time t since departure, in
nanoseconds since the Unix epoch (``metadata.log_time_origin``; the ``recording`` record
holds the origin as ``log_time_origin``). Every ``suav_sitl`` message also carries t itself,
in seconds, as its field ``t``; the reader takes ``t`` from there, and from the log time less
the origin on the Foxglove channels. Logs written before this were stamped at t alone (from
1970) and read the same.

Speed: ``record_step``, ``record_mavlink`` and ``record_frames`` (many frames in one call)
only queue their arguments; every 32 steps (and at every flush) the queue is encoded in one
batch (:mod:`suav_sitl.record.steps`): the rows of its steps in one compiled loop, and the
MCAP message records of its steps and frames written in one compiled pass
(:mod:`suav_sitl.record.layout`, laid out as the protobuf encoders of
:mod:`suav_sitl.record.wire` write them), into chunks that :mod:`suav_sitl.record.mcapio`
compresses in a thread (zstd runs without the GIL, beside the flight loop) and indexes
when they close. :meth:`FlightRecorder.drain` encodes the queue at a moment of the
caller's choosing: ``plan-and-fly --log`` drains every few steps (or a tenth of a second)
once the vehicle is working on the step just commanded, so the encoding runs while the
ground link would wait.
``open_recorder(..., background=True)`` (:mod:`suav_sitl.record.recorder`) moves that work
into a child process (:mod:`suav_sitl.record.spool`), which pays off where a core is free.

Nothing lost: the file is written through an unbuffered descriptor, so every chunk the
writer emits is in the kernel at once and survives SIGKILL. The queue is encoded and the
chunk in progress closed when it holds ``chunk_size`` bytes or ``flush_interval`` seconds of
wall clock have passed, whichever is first (a chunk closed by its size is written once its
compression, in a thread, is done; one closed by time at once), so a killed realtime flight
loses at most about a second (and ``plan-and-fly --log`` a tenth more, which it holds).
Ctrl-C and SIGTERM raise an exception at the next safe point (never inside a half-written
message or chunk), and the context manager then marks the run aborted and writes the index
and footer.
"""

from __future__ import annotations

import contextlib
import json
import threading
from collections import deque
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from threading import get_ident
from time import monotonic
from typing import Any

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap_protobuf.schema import build_file_descriptor_set

from suav_sitl.flight_record import (
    TOPIC_CONTROL,
    TOPIC_ENERGY,
    TOPIC_POSE,
    TOPIC_SHADOW,
    TOPIC_SUN,
    TOPIC_WIND,
)
from suav_sitl.record import scene, scene_messages, schemas, wire
from suav_sitl.record.mcapio import ChunkedWriter, DirectFile
from suav_sitl.record.metadata import (
    LOG_FORMAT,
    LOG_VERSION,
    log_time_origin,
    package_versions,
    plan_metadata,
    recording_metadata,
    scenario_metadata,
    status_metadata,
)
from suav_sitl.record.recorder import DIRECTIONS, DOWNLINK, UPLINK, RecorderBase
from suav_sitl.record.steps import FRAMES, STEP, StepEncoder, ns, queued_step
from suav_sitl.scenario import Scenario
from suav_sitl.sun import SunPosition

__all__ = [
    "DIRECTIONS",
    "DOWNLINK",
    "LOG_FORMAT",
    "LOG_VERSION",
    "OPTIONAL_STEP_TOPICS",
    "STEP_TOPICS",
    "UPLINK",
    "FlightRecorder",
    "package_versions",
    "record_plan",
]

TOPIC_FIX = "/vehicle/fix"
TOPIC_PLAN = "/plan/path"
TOPIC_PLAN_SCENE = "/plan/scene"
TOPIC_BUILDINGS = "/scene/buildings"
TOPIC_SHADOWS = "/scene/shadows"
TOPIC_MAVLINK = "/mavlink"
TOPIC_EVENTS = "/events"
#: The body frame's transform, so that Foxglove's 3D panel can follow the aircraft.
TOPIC_TRANSFORM = "/tf"
#: The channels written once per vehicle step, all with the same timestamps.
STEP_TOPICS = (
    TOPIC_POSE,
    TOPIC_FIX,
    TOPIC_ENERGY,
    TOPIC_SHADOW,
    TOPIC_SUN,
    TOPIC_CONTROL,
    TOPIC_WIND,
    TOPIC_TRANSFORM,
)
#: The step channels that logs written before them lack (their fields read as defaults).
OPTIONAL_STEP_TOPICS = (TOPIC_WIND, TOPIC_TRANSFORM)
_STEP_CLASSES = (
    PoseInFrame,
    LocationFix,
    schemas.Energy,
    schemas.Shadow,
    schemas.Sun,
    schemas.Control,
    schemas.Wind,
    FrameTransform,
)

#: Queued steps and frames are encoded every this many steps, or when this many entries wait.
_STEP_BATCH = 32
_QUEUE_LIMIT = 4096

#: 256 KiB of uncompressed messages per chunk: a few hundred steps of a lockstep flight.
DEFAULT_CHUNK_SIZE = 256 * 1024
#: Close the chunk in progress after this much wall-clock time [s].
DEFAULT_FLUSH_INTERVAL = 1.0
#: Republish the shadow regions and the sun arrow once the sun has moved this far [rad].
DEFAULT_SHADOW_UPDATE = scene.SCENE.shadow_update
_SIDES = frozenset(DIRECTIONS)
_COMPRESSIONS = {"zstd": "zstd", "lz4": "lz4", "none": ""}
_LEVELS = {
    "debug": Log.DEBUG,
    "info": Log.INFO,
    "warning": Log.WARNING,
    "error": Log.ERROR,
    "fatal": Log.FATAL,
}


class FlightRecorder(RecorderBase):
    """Write one flight to an MCAP file, in this process; use as a context manager.

    Parameters
    ----------
    path : path of the ``.mcap`` file (parent directories are created).
    scenario : the scenario flown; its TOML text goes into the ``scenario`` metadata and its
        buildings into ``/scene/buildings``.
    source : what produced the flight: ``"sitl"`` (a MAVLink SITL flight), ``"plan"`` (a
        plan's own rollout), or a name of your own.
    plan : the :class:`~suav_sitl.plan.Plan` being flown, if any (see :meth:`record_plan`).
    seed : the seed of the run, if not the plan's.
    metadata : extra key/value pairs for the ``recording`` metadata record.
    chunk_size, flush_interval : see the module docstring.
    shadow_update : ``/scene/shadows`` is written at the first step and again whenever the
        sun's elevation or azimuth has moved this far since [rad].
    compression : ``"zstd"``, ``"lz4"`` or ``"none"``.
    handle_signals : in the main thread, turn SIGTERM (and SIGINT, if Python's default
        handler is installed) into an exception at the next safe point, so the file is
        finished; the previous handlers are restored on exit.

    The same recorder in a child process is ``open_recorder(..., background=True)`` (a
    :class:`~suav_sitl.record.spool.BackgroundRecorder`). All ``t`` arguments are
    simulation time since departure [s]. The methods are thread-safe.
    """

    def __init__(
        self,
        path: str | Path,
        scenario: Scenario,
        *,
        source: str = "sitl",
        plan=None,
        seed: int | None = None,
        metadata: Mapping[str, Any] | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_interval: float = DEFAULT_FLUSH_INTERVAL,
        compression: str = "zstd",
        shadow_update: float = DEFAULT_SHADOW_UPDATE,
        handle_signals: bool = True,
    ):
        if compression not in _COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(_COMPRESSIONS)}")
        self.path = Path(path)
        self.scenario = scenario
        self.flush_interval = float(flush_interval)
        self._lock = threading.RLock()
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._closed = False
        self._busy = 0  # writes in progress on the main thread, where signals are handled
        self._main_ident = threading.main_thread().ident
        self._pending_signal: int | None = None
        self._previous_handlers: dict[int, Any] = {}
        self.step_count = 0
        self.mavlink_count = 0
        #: The log time of t = 0, the departure in UTC [ns since the Unix epoch].
        self.log_time_origin = log_time_origin(scenario)
        self._encoder = StepEncoder(scenario, shadow_update, self.log_time_origin)
        self._queue: deque = deque()  # steps and frames not yet encoded (see record_step)
        self._queued_steps = 0
        self._step_channels: tuple[int, ...] | None = None
        #: Shadow scenes drawn ahead of the flight, by sun (elevation, azimuth) [rad].
        self._shadow_scenes: dict[tuple[float, float], SceneUpdate] = {}
        if plan is not None:  # before the log is begun and a signal can interrupt it
            self._draw_shadows_ahead(plan.samples)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = DirectFile(self.path)
        self._writer = ChunkedWriter(
            self._file,
            chunk_size=int(chunk_size),
            compression=_COMPRESSIONS[compression],
            compress_in_thread=True,  # the flight loop does not wait for zstd
        )
        from suav_sitl import __version__

        self._writer.start(profile="", library=f"suav-sitl {__version__}")
        self._last_flush = monotonic()
        if handle_signals:
            self._install_signal_handlers()
        try:
            self.add_metadata("recording", recording_metadata(scenario, source, seed, metadata))
            self.add_metadata("scenario", scenario_metadata(scenario))
            self.add_metadata("versions", package_versions())
            self.record_buildings()
            if plan is not None:
                self.record_plan(plan)
            self.flush()
        except BaseException:
            self.close()  # a log begun is finished (marked aborted), and the handlers restored
            raise

    # ----------------------------------------------------------------------------------------
    # Closing, flushing and the safe points

    def close(self) -> None:
        """Write the ``status`` record (``aborted`` on an exception's way out, or after
        :meth:`mark_aborted`; else ``completed``), the summary, index and footer, and close
        the file. Safe to call twice. A signal that comes meanwhile is raised after it."""
        with self._signals_held(), self._lock:
            if self._closed:
                return
            try:
                self._drain()
            finally:
                # Even when the drain failed (then its error is the reason): the status,
                # the footer and the file's close are still due.
                self._closed = True
                reason = self._closing_reason()
                try:
                    self._writer.add_metadata("status", status_metadata(reason))
                    self._writer.finish()
                finally:
                    self._file.close()
                    self._restore_signal_handlers()

    def drain(self) -> None:
        """Encode the queued steps and frames now, at a moment the caller has to spare (the
        ground link's recorder calls it once the vehicle is working on the next step);
        they are otherwise encoded every few steps, in the call that queues them."""
        if not self._closed:
            self._drain_now()

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the kernel (a signal that comes
        meanwhile is raised after it)."""
        with self._signals_held(), self._lock:
            if not self._closed:
                self._flush_now()

    def _flush_now(self) -> None:
        """Encode the queue, close the chunk in progress and write it (lock held)."""
        self._drain()
        self._writer.flush()
        self._writer.wait()  # on disk now: an interrupted run loses one flush interval
        self._last_flush = monotonic()

    @contextlib.contextmanager
    def _signals_held(self) -> Iterator[None]:
        """Hold a signal that comes to the main thread during the block; raise it after."""
        main = get_ident() == self._main_ident
        if main:
            self._busy += 1
        try:
            yield
        finally:
            if main:
                self._busy -= 1
                self._raise_pending()

    def _enter_write(self) -> None:
        main = get_ident() == self._main_ident
        if main:
            self._busy += 1
        self._lock.acquire()
        if self._closed:
            self._lock.release()
            if main:
                self._busy -= 1
            raise ValueError(f"{self.path}: the flight recorder is closed")

    def _leave_write(self) -> None:
        try:
            if monotonic() - self._last_flush >= self.flush_interval:
                self._flush_now()
        finally:
            self._lock.release()
        if get_ident() == self._main_ident:
            self._busy -= 1
            self._raise_pending()

    def _drain_now(self) -> None:
        self._enter_write()
        try:
            self._drain()
        finally:
            self._leave_write()

    # ----------------------------------------------------------------------------------------
    # Channels and messages

    def _channel(self, topic: str, message_class, schema_data: bytes | None = None) -> int:
        """The channel of ``topic``, registered (with its schema) on first use.

        ``message_class`` is a protobuf class, or its full name when ``schema_data`` (the
        serialised ``FileDescriptorSet``) is given.
        """
        channel = self._channels.get(topic)
        if channel is None:
            name = message_class.DESCRIPTOR.full_name if schema_data is None else message_class
            schema = self._schemas.get(name)
            if schema is None:
                if schema_data is None:
                    schema_data = build_file_descriptor_set(message_class).SerializeToString()
                schema = self._writer.register_schema(
                    name=name, encoding=SchemaEncoding.Protobuf, data=schema_data
                )
                self._schemas[name] = schema
            channel = self._writer.register_channel(
                topic=topic, message_encoding=MessageEncoding.Protobuf, schema_id=schema
            )
            self._channels[topic] = channel
            self._sequence[channel] = 0
        return channel

    def _log_time(self, t: float) -> int:
        """The log time [ns since the Unix epoch] of simulation time ``t`` [s]."""
        return self.log_time_origin + ns(t)

    def _write(self, topic: str, message, t_ns: int) -> None:
        channel = self._channel(topic, type(message))
        self._add(channel, message.SerializeToString(), t_ns)

    def _add(self, channel: int, data: bytes, t_ns: int) -> None:
        sequence = self._sequence[channel]
        self._sequence[channel] = sequence + 1
        self._writer.add_message(channel, t_ns, data, t_ns, sequence)

    def write_message(self, topic: str, message, t: float) -> None:
        """Write any protobuf message on a topic of your own, at simulation time ``t`` [s]
        (a ``suav_sitl`` message's field ``t`` is set to it, in the file only)."""
        name = message.DESCRIPTOR.full_name
        data = _with_t(name, message.SerializeToString(), t)
        self._enter_write()
        try:
            self._add(self._channel(topic, type(message)), data, self._log_time(t))
        finally:
            self._leave_write()

    def write_encoded(
        self, topic: str, schema_name: str, schema_data: bytes, data: bytes, t: float
    ) -> None:
        """Write an already serialised protobuf message of type ``schema_name`` on ``topic``;
        ``schema_data`` is its ``FileDescriptorSet``, used when the topic is new."""
        data = _with_t(schema_name, data, t)
        self._enter_write()
        try:
            self._add(self._channel(topic, schema_name, schema_data), data, self._log_time(t))
        finally:
            self._leave_write()

    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """A metadata record; values are turned into strings (dicts and lists into JSON)."""
        values = {
            str(k): v if isinstance(v, str) else json.dumps(v, default=str) for k, v in data.items()
        }
        self._enter_write()
        try:
            self._writer.add_metadata(name, values)
        finally:
            self._leave_write()

    def event(self, t: float, text: str, level: str = "info", name: str = "suav-sitl") -> None:
        """A line for the event log (``foxglove.Log``): mode changes, mission upload, ..."""
        message = Log(level=_LEVELS.get(level.lower(), Log.UNKNOWN), message=str(text), name=name)
        message.timestamp.FromNanoseconds(self._log_time(t))
        self.write_message(TOPIC_EVENTS, message, t)

    def record_plan(self, plan, t: float = 0.0) -> None:
        """The planned path (``/plan/path``, ``/plan/scene``) and the ``plan`` metadata."""
        t_ns = self._log_time(t)
        path = scene_messages.planned_path(plan, t_ns)
        self._enter_write()
        try:
            self._add(
                self._channel(TOPIC_PLAN, schemas.PlannedPath),
                _with_t(path.DESCRIPTOR.full_name, path.SerializeToString(), t),
                t_ns,
            )
            self._write(
                TOPIC_PLAN_SCENE, scene_messages.planned_path_update(plan.samples, t_ns), t_ns
            )
        finally:
            self._leave_write()
        self.add_metadata("plan", plan_metadata(plan))
        self._draw_shadows_ahead(plan.samples)

    def _draw_shadows_ahead(self, samples: Mapping[str, np.ndarray]) -> None:
        """Draw now the shadow scenes that a flight of ``samples`` redraws (the first one
        imports scipy's hull, about half a second; each takes a few ms): a flight that sees
        the same suns, as a plan's own flight does in lockstep, takes them from here
        instead of drawing them in its step loop."""
        elevation, azimuth = samples["sun_elevation"], samples["sun_azimuth"]
        for k in scene.shadow_redraws(elevation, azimuth, self._encoder.shadow_update):
            sun = SunPosition(np.float64(elevation[k]), np.float64(azimuth[k]))
            key = (float(sun.elevation), float(sun.azimuth))
            if key not in self._shadow_scenes:
                self._shadow_scenes[key] = scene_messages.shadows_update(self.scenario, sun, 0)

    def _shadows_update(self, sun: SunPosition, t_ns: int) -> SceneUpdate:
        """``/scene/shadows`` for ``sun`` at log time ``t_ns``: drawn ahead, else now."""
        update = self._shadow_scenes.get((float(sun.elevation), float(sun.azimuth)))
        if update is None:
            return scene_messages.shadows_update(self.scenario, sun, t_ns)
        return scene_messages.restamp(update, t_ns)

    def record_buildings(self, t: float = 0.0) -> None:
        """The scenario's buildings as superquadric meshes on ``/scene/buildings``."""
        self.write_message(
            TOPIC_BUILDINGS, scene_messages.buildings_update(self.scenario, self._log_time(t)), t
        )

    # ----------------------------------------------------------------------------------------
    # The per-step channels and MAVLink: queued, encoded in batches

    def record_step(
        self,
        record: Mapping[str, Any],
        bank_command: float | None = None,
        *,
        bank_limit: float | None = None,
        latitude: float | None = None,
        longitude: float | None = None,
        altitude: float | None = None,
    ) -> None:
        """One vehicle step: pose, geodetic fix, energy, shadow, sun, control and wind.

        ``record`` holds the fields of the flight record (:mod:`suav_sitl.flight_record`)
        for step k, as ``dynamics.sample`` returns them (``bank`` is the bank flown from
        t_k to t_k+1). ``bank_command`` is the bank this step was commanded before the
        limit: the roll command in effect, or the mission guidance's bank (default:
        ``bank``). ``bank_limit`` is the limit it was clamped to [rad] (default: the
        scenario's phi_max). ``latitude``/``longitude`` [deg] and ``altitude`` [m] default
        to the local position converted about the site (the ground at the site is at
        height 0).
        """
        if self._closed:
            raise ValueError(f"{self.path}: the flight recorder is closed")
        # Queued (the record's values that the messages carry) and encoded in bulk with the
        # frames, every few steps: in a lockstep loop a warm batch costs a fraction of the same
        # work done cold, step by step, between the other process's turns.
        self._queue.append(
            queued_step(
                record,
                bank_command,
                bank_limit,
                (latitude, longitude, altitude),
                self._encoder.max_bank,
            )
        )
        self.step_count += 1
        self._queued_steps += 1
        if (
            self._queued_steps >= _STEP_BATCH
            or monotonic() - self._last_flush >= self.flush_interval
        ):
            self._drain_now()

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
        """One MAVLink frame exactly as sent or received.

        ``direction`` is ``"uplink"`` (ground to vehicle) or ``"downlink"`` (vehicle to
        ground). The message id, system and component are read from the frame's header when
        not given, and the name is looked up in pymavlink's ardupilotmega dialect.
        """
        self._check_direction(direction)
        self._queue_frames([(t, bytes(data), direction, name, msg_id, system_id, component_id)])

    def record_frames(self, frames: Iterable[tuple]) -> None:
        """Many MAVLink frames, in order; each a tuple of :meth:`record_mavlink`'s
        arguments, ``(t, data, direction, name, msg_id, system_id, component_id)``, with
        None for an id to be read from the frame, or a name to be looked up in the dialect.
        One call instead of one per frame: ``plan-and-fly --log`` hands the recorder its
        frames so, a batch at a time."""
        frames = list(frames)
        odd = [f for f in frames if len(f) != 7 or type(f[1]) is not bytes or f[2] not in _SIDES]
        if odd:  # rare: a copy of each data that is not bytes, or the error
            for frame in odd:
                if len(frame) != 7:
                    raise ValueError(f"a frame is a tuple of 7 values, not {len(frame)}")
                self._check_direction(frame[2])
            frames = [(t, bytes(data), *rest) for t, data, *rest in frames]
        self._queue_frames(frames)

    def _queue_frames(self, frames: list[tuple]) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: the flight recorder is closed")
        if not frames:  # nothing to queue (and no channels to register at the drain)
            return
        # Queued as they are and encoded in bulk with the steps: a frame costs the link loop
        # one append. deque.append is atomic, so any thread may call this.
        queue = self._queue
        queue.append((FRAMES, frames))
        self.mavlink_count += len(frames)
        if len(queue) >= _QUEUE_LIMIT:
            self._drain_now()

    def _drain(self) -> None:
        """Encode and write the queued steps and MAVLink frames (lock held)."""
        queue = self._queue
        self._queued_steps = 0
        if not queue:
            return
        entries = [queue.popleft() for _ in range(len(queue))]
        channels = self._step_channels
        if channels is None:  # registered first, even for a batch of frames alone
            channels = self._step_channels = tuple(
                self._channel(topic, cls)
                for topic, cls in zip(STEP_TOPICS, _STEP_CLASSES, strict=True)
            )
        steps = [entry for entry in entries if entry[0] is STEP]
        if steps:
            sequences = [self._sequence[channel] for channel in channels]
            encoded, log_times, shadows = self._encoder.encode_steps(steps, channels, sequences)
            self._writer.add_records(encoded, channels, log_times)
            for channel in channels:
                self._sequence[channel] += len(steps)
            for t_ns, sun in shadows:
                self._write(TOPIC_SHADOWS, self._shadows_update(sun, t_ns), t_ns)
        frames = [frame for entry in entries if entry[0] is FRAMES for frame in entry[1]]
        if frames:
            channel = self._channel(TOPIC_MAVLINK, schemas.MavlinkFrame)
            encoded, log_times = self._encoder.encode_frames(
                frames, channel, self._sequence[channel]
            )
            self._writer.add_records(encoded, (channel,), log_times)
            self._sequence[channel] += len(frames)


def _with_t(schema_name: str, data: bytes, t: float) -> bytes:
    """A serialised message with its field ``t`` set to ``t`` [s] if it is a ``suav_sitl``
    message: protobuf reads the last of a repeated scalar field, so it is appended."""
    return data + wire.stamp_t(t) if schema_name in schemas.OWN_MESSAGES else data


def record_plan(plan, path: str | Path, *, scenario: Scenario | None = None) -> Path:
    """Write a log of a plan alone: its rollout as the flight, its path, its buildings.

    The step channels hold the plan's own per-step record (the planner's rollout through the
    shared dynamics), with the planned bank as the command, so the replay checks run on it.
    """
    scenario = plan.scenario if scenario is None else scenario
    with FlightRecorder(path, scenario, source="plan", plan=plan) as recorder:
        recorder.event(
            0.0,
            f"plan {plan.method}/{plan.objective}: {'feasible' if plan.feasible else 'infeasible'}",
        )
        recorder.record_samples(plan.samples)
    return Path(path)
