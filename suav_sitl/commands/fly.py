"""``suav-sitl plan-and-fly``: plan (or load a plan), fly it on a SITL child, compare.

The SITL vehicle runs as a child process (``suav-sitl sitl``) on a free UDP port of
127.0.0.1. It never outlives this command: it is terminated on the way out whatever the
reason (including Ctrl-C), it exits by itself on SIGINT and SIGTERM, on Linux the kernel
kills it when this process dies (PR_SET_PDEATHSIG), and it stops when its parent changes.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING

from suav_sitl.commands.common import scenario_from_args, with_wind_arguments
from suav_sitl.commands.plan import add_planning_arguments
from suav_sitl.commands.sitl import (
    SIGNING_KEY_ENV,
    add_out_argument,
    add_signing_argument,
    add_speed_argument,
    outs_from_args,
    parse_out,
    signing_key_from_args,
    speed_from_args,
)
from suav_sitl.errors import UserError
from suav_sitl.guidance import GUIDANCE_MODES

if TYPE_CHECKING:
    from suav_sitl.plan import Plan

CHILD_START_TIMEOUT = 30.0  # [s] for the child to import and answer
CHILD_STOP_TIMEOUT = 3.0  # [s] before the child is killed


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "plan-and-fly",
        help="plan a path (or load one), fly it on the SITL over MAVLink, compare",
        description="Plan on the scenario (or load --plan), start the SITL vehicle on a free "
        "UDP port, upload the mission, fly the plan in GUIDED with the chosen guidance and "
        "print planned against flown, the wind and the cross-track error.",
    )
    parser.add_argument(
        "--plan",
        default=None,
        metavar="plan.json",
        help="fly this plan, planned before (default: plan on --scenario)",
    )
    add_speed_argument(parser, "lockstep")
    parser.add_argument(
        "--guidance",
        default="track",
        choices=GUIDANCE_MODES,
        help="track: the planned banks plus an L1 correction toward the planned path; "
        "reactive: the plan's RIFDS flow field from wherever the aircraft is; open-loop: "
        "the planned banks as they are",
    )
    parser.add_argument(
        "--port", type=int, default=None, help="UDP port of the SITL (default: a free one)"
    )
    add_out_argument(parser)
    parser.add_argument(
        "--log", default=None, metavar="FILE.mcap", help="record to MCAP (default: no log)"
    )
    parser.add_argument(
        "--tlog",
        default=None,
        metavar="FILE.tlog",
        help="write the ground link's MAVLink as a tlog, MAVProxy's format (default: no tlog)",
    )
    add_signing_argument(parser)
    add_planning_arguments(parser)  # used without --plan (the wind options: with it too)
    parser.set_defaults(func=run)


def _plan(args: argparse.Namespace, scenario) -> Plan:
    try:
        from suav_sitl.commands.plan import plan_from_args
    except ImportError as error:
        raise UserError(f"the planner is not available ({error}); use --plan") from None
    return plan_from_args(args, scenario)


class StopSignals:
    """SIGTERM, SIGINT and SIGHUP for the length of a run, handled without locks.

    The handler only records the signal. The run looks at it at its safe points (between
    MAVLink messages, as an observer of the ground link; while waiting for the child or the
    planner) and then raises ``KeyboardInterrupt`` (SIGINT) or ``SystemExit(128 + signum)``
    from ordinary code, so the clean-up (the child stopped, the log closed) never runs on top
    of code that a handler interrupted while it held a lock.
    """

    SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)

    def __init__(self):
        self.signum: int | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _handler(self, signum, frame) -> None:
        self.signum = signum  # nothing else: see the class docstring

    def check(self) -> None:
        """Raise for a signal that has arrived."""
        if self.signum is None:
            return
        if self.signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + self.signum)

    def on_mavlink(self, event) -> None:
        """Ground-link observer hook: a safe point between two messages."""
        self.check()

    def wait_for(self, work, poll: float = 0.1):
        """``work()`` run in a thread while this thread watches for a signal; its result
        (or its exception)."""
        outcome: dict = {}

        def run() -> None:
            try:
                outcome["value"] = work()
            except BaseException as error:  # noqa: BLE001 - re-raised in the caller
                outcome["error"] = error

        worker = threading.Thread(target=run, name="suav-sitl-plan", daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(poll)
            self.check()
        if "error" in outcome:
            raise outcome["error"]
        return outcome["value"]


def _recorder(args: argparse.Namespace, plan: Plan, air):
    """The ground-link observer that records to the MCAP log (its ``recorder``), or None.
    The log's scenario is ``air``, the one the vehicle flew in; its plan is ``plan``."""
    if args.log is None:
        return None
    try:
        from suav_sitl.record import DOWNLINK, UPLINK, FlightRecorder
    except ImportError as error:
        raise UserError(f"--log is not available: the MCAP recorder is missing ({error})") from None
    recorder = FlightRecorder(args.log, air, source="sitl", plan=plan, seed=plan.seed)
    return _RecorderObserver(recorder, plan, UPLINK, DOWNLINK)


def _tlog(args: argparse.Namespace):
    """The tlog writer (a ground-link observer), or None."""
    if args.tlog is None:
        return None
    from suav_sitl.record.tlog import TlogWriter

    return TlogWriter(args.tlog)


#: In flight, what the vehicle sends is recorded once this many steps are held: the
#: recorder encodes a batch of 8 steps in about the time the vehicle takes to fly one...
DELIVER_STEPS = 8
#: ... or once this long [s] has passed since the last delivery, whatever the steps (a
#: realtime flight, or one whose telemetry has stopped, holds no more than this).
DELIVER_INTERVAL = 0.1


class _RecorderObserver:
    """Feeds the ground link's hooks into a recorder (:class:`suav_sitl.record.Recorder`),
    at the moments the link has to spare.

    What the vehicle sends (and what the link sends) is held, as it came, until the link
    next sends, in flight once :data:`DELIVER_STEPS` steps are held or
    :data:`DELIVER_INTERVAL` has passed: then the vehicle is working on that message (in
    lockstep, flying its step), and the held steps and frames go to the recorder (the
    frames in one ``record_frames`` call), which encodes them at once (``drain``). So the
    recording is done while the link would wait, not between a step's telemetry and the
    next command, and in batches, which the recorder encodes at a fraction of the cost per
    step (see ``tools/results/bench_record.md``). A recorder call that fails loses what it
    was given (one step, one status text, or the frames of one delivery); what comes after
    it stays held, and :meth:`close` delivers it, then closes the log.
    """

    def __init__(self, recorder, plan: Plan, uplink: str, downlink: str):
        self.recorder = recorder
        self.banks = plan.bank
        self.dt = plan.scenario.flight.dt
        self.t0 = 0.0
        self.directions = {"tx": uplink, "rx": downlink}
        self.flying = False
        self._frames: list = []  # the link's MavlinkEvents, as they came
        self._rows: list[tuple] = []  # frames timed (see _time_frames), for record_frames
        self._texts: list[tuple[float, str]] = []  # and the vehicle's status texts
        self._steps: deque = deque()  # the vehicle's TelemetryStates
        self._delivered = time.monotonic()  # when the held messages last went

    def on_flight_start(self, plan, info: dict) -> None:
        steps = self._steps
        while steps:  # a flight before this one that did not end: timed from its t0
            self._record_step(steps.popleft())
        self._time_frames()  # those that came before, from the t0 they came with
        self.t0 = info["first_step"] * self.dt
        self.flying = True

    def on_flight_end(self, result) -> None:
        self.flying = False
        self.deliver()

    def on_mavlink(self, event) -> None:
        self._frames.append(event)
        if event.direction == "tx" and (
            not self.flying
            or len(self._steps) >= DELIVER_STEPS
            or time.monotonic() - self._delivered >= DELIVER_INTERVAL
        ):
            self.deliver()  # the vehicle works on what was just sent

    def on_telemetry(self, state) -> None:
        if self.flying:  # records before the flight (the link's first seconds) are not steps
            self._steps.append(state)

    def deliver(self) -> None:
        """Record the held steps (each taken off as it is recorded: if that raises, the rest
        stay held for :meth:`close`), then the held frames, and have the recorder encode
        them."""
        self._delivered = time.monotonic()
        steps = self._steps
        while steps:
            self._record_step(steps.popleft())
        self._time_frames()
        if self._rows:
            rows, self._rows = self._rows, []
            self.recorder.record_frames(rows)  # if this raises, the frames are lost
        texts = self._texts
        while texts:  # each taken off as it is recorded, as the steps
            t, text = texts[0]
            self.recorder.event(t, text)
            del texts[0]
        self.recorder.drain()

    def _time_frames(self) -> None:
        """The held events as ``record_frames`` takes them, timed from the flight's start
        (NaN and earlier times are 0), and the vehicle's STATUSTEXTs for ``event``."""
        if not self._frames:
            return
        t0, directions, events = self.t0, self.directions, self._frames
        self._frames = []
        rows = [
            (sim_time - t0 if sim_time > t0 else 0.0, raw, directions[side], name, msg_id,
             None, None)
            for side, name, msg_id, sim_time, _, raw, _ in events
        ]  # fmt: skip
        self._rows += rows
        self._texts += [
            (row[0], event.message.text)
            for event, row in zip(events, rows, strict=True)
            if event.name == "STATUSTEXT" and event.direction == "rx"
        ]

    def _record_step(self, state) -> None:
        values = state.values
        t = values["t"] - self.t0
        record = values if t == values["t"] else {**values, "t": t}
        command = state.bank_command  # the roll the vehicle received, before its limit
        if math.isnan(command):
            k = round(t / self.dt)
            command = float(self.banks[k]) if 0 <= k < len(self.banks) else None
        self.recorder.record_step(
            record,
            command,
            latitude=state.latitude_deg,
            longitude=state.longitude_deg,
            altitude=values["z"],
        )

    def close(self) -> None:
        """Deliver what is held (even on an exception's way out), then close the log. A held
        call that fails here is a warning, as a failing hook is for the ground link, so that
        it cannot replace the exception a run is ending with; the calls after it are made."""
        try:
            while True:
                try:
                    self.deliver()
                    break
                except Exception as error:  # noqa: BLE001 - reported; the rest still delivered
                    warnings.warn(f"the flight recorder failed: {error!r}", stacklevel=2)
                    if not (self._steps or self._frames or self._rows or self._texts):
                        break
        finally:
            self.recorder.close()


def _linux_pdeathsig() -> None:  # pragma: no cover - runs in the child before exec
    try:
        import ctypes
        import signal

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001 - best effort; the parent-pid watch remains
        pass


def start_child(
    scenario_file: Path | int,
    port: int,
    speed: str,
    outs: tuple[str, ...] = (),
    signing: str | None = None,
) -> subprocess.Popen:
    """Start the SITL (``python -m suav_sitl.sitl``, i.e. ``suav-sitl sitl``) on ``port``,
    sending to the watch-only ground stations ``outs`` (``udp:HOST:PORT``).

    ``scenario_file`` is a path, or the descriptor of an open (unlinked) file that the child
    inherits and reads as ``/dev/fd/N``. ``signing`` is the ``--signing-key`` text."""
    out_args = [a for out in outs for a in ("--out", out)] or ["--out", "none"]
    fds = (scenario_file,) if isinstance(scenario_file, int) else ()
    if fds:
        scenario_file = Path(f"/dev/fd/{scenario_file}")
    command = [
        sys.executable,
        "-m",
        "suav_sitl.sitl",
        "--scenario",
        str(scenario_file),
        "--port",
        str(port),
        "--speed",
        speed,
        "--quiet",
        "--parent-pid",
        str(os.getpid()),
        *out_args,
        "--out-watch-only",
    ]
    env = None
    if signing is not None:  # by the environment, not the command line that ps shows
        env = {**os.environ, SIGNING_KEY_ENV: signing}
    return subprocess.Popen(
        command,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        pass_fds=fds,
        env=env,
        preexec_fn=_linux_pdeathsig if sys.platform.startswith("linux") else None,
    )


def stop_child(child: subprocess.Popen) -> None:
    """Terminate the child, and kill it if it does not go in time."""
    if child.poll() is None:
        child.terminate()
        try:
            child.wait(CHILD_STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
    if child.stderr is not None:
        child.stderr.close()


def _named(text: str, name: str) -> str:
    """Scenario ``text`` with its ``name`` written out: the child reads it from /dev/fd/N,
    whose stem would otherwise become the name."""
    import json
    import tomllib

    if "name" in tomllib.loads(text):
        return text
    return f"name = {json.dumps(name)}\n{text}"


def _connect(ground, child: subprocess.Popen, stop: StopSignals | None = None) -> None:
    from suav_sitl.sitl.ground import LinkError

    deadline = time.monotonic() + CHILD_START_TIMEOUT
    while time.monotonic() < deadline:
        if stop is not None:
            stop.check()
        if child.poll() is not None:
            lines = (child.stderr.read() or "").strip().splitlines()
            reason = lines[-1] if lines else f"exit status {child.returncode}"
            raise UserError(f"the SITL did not start: {reason.removeprefix('suav-sitl: error: ')}")
        try:
            ground.connect(timeout=0.5)
            return
        except LinkError:
            continue
    raise UserError(f"the SITL did not answer within {CHILD_START_TIMEOUT:g} s")


def run(args: argparse.Namespace) -> int:
    # Only what starting the child needs, before it starts: the rest (the ground link and
    # the compiled physics, most of a second) is imported while the child boots.
    from suav_sitl.plan import Plan
    from suav_sitl.sitl.link import HOST, UdpLink, free_udp_port
    from suav_sitl.sitl.speed import speed_label

    speed = speed_from_args(args)
    outs = tuple(outs_from_args(args))
    for out in outs:
        parse_out(out)  # a bad --out: one line, before anything starts
    if args.port is not None:
        UdpLink.server(args.port, 1, 1).close()  # a busy port: one line, exit status 2
        port = args.port
    else:
        port = free_udp_port()
    plan = scenario = None
    if args.plan is not None:
        if args.scenario is not None:
            raise UserError("give --scenario or --plan, not both (a plan carries its scenario)")
        plan = Plan.load(args.plan)
        # The wind options change the air the plan is flown in, not the plan.
        air = with_wind_arguments(plan.scenario, args)
        scenario_text = air.text
    else:
        air = scenario = scenario_from_args(args)
        scenario_text = scenario.text
    child = ground = recording = tlog = None
    stop = StopSignals()
    try:
        with stop, tempfile.TemporaryFile("w+", encoding="utf-8") as scenario_file:
            # An unlinked file: nothing is left behind, however this process ends.
            scenario_file.write(_named(scenario_text, air.name))
            scenario_file.flush()
            child = start_child(
                scenario_file.fileno(), port, args.speed, outs, args.signing_key
            )  # boots as we plan
            print(
                f"sitl: pid {child.pid} on udp {HOST}:{port}, speed {speed_label(speed)}",
                flush=True,
            )
            from suav_sitl.sitl import ground_flight
            from suav_sitl.sitl.ground import GroundLink

            if plan is None:
                plan = stop.wait_for(lambda: _plan(args, scenario))
            if not plan.feasible:
                print(f"warning: the plan is not feasible ({plan.infeasible_reason}); flying it")
            # The mission and the guidance, made while the child boots (on the other core).
            prepared = stop.wait_for(lambda: ground_flight.prepare(plan, args.guidance))
            recording = _recorder(args, plan, air)
            tlog = _tlog(args)
            observers = [o for o in (stop, recording, tlog) if o is not None]
            ground = GroundLink(port, observers=observers, signing_key=signing_key_from_args(args))
            _connect(ground, child, stop)
            result = ground.fly(plan, speed, guidance=args.guidance, prepared=prepared)
    finally:
        # Unwound last in, first out, each step even if one before it raised: the link, the
        # child, then the log (marked aborted on an exception's way out) and the tlog.
        with contextlib.ExitStack() as cleanup:
            if tlog is not None:
                cleanup.callback(tlog.close)
            if recording is not None:
                cleanup.callback(recording.close)  # delivers what it holds, closes the log
            if child is not None:
                cleanup.callback(stop_child, child)
            if ground is not None:
                cleanup.callback(ground.close)
    steps = result.steps_sent
    print(
        f"flew {steps} steps of dT {plan.scenario.flight.dt:g} s in {result.wall_time:.2f} s "
        f"of wall time ({steps / max(result.wall_time, 1e-9):.0f} steps/s); "
        f"plan: {plan.method} {plan.objective}, {len(plan.t)} steps; guidance {args.guidance}"
    )
    print(result.table())
    for path in (args.log, args.tlog):
        if path:
            print(f"wrote {path}")
    return 0
