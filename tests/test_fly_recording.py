"""``plan-and-fly --log``'s ground-link observer: what the vehicle sends is recorded once the
link next sends (while the vehicle works), in batches: the steps, then the frames in one
call, then the vehicle's status texts, with the values recording at once would give;
nothing is lost at the end."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from suav_sitl.commands.fly import DELIVER_INTERVAL, DELIVER_STEPS, _RecorderObserver
from suav_sitl.flight_record import FIELDS
from suav_sitl.record.sample_flight import example_plan
from suav_sitl.sitl.ground import MavlinkEvent
from suav_sitl.sitl.ground_telemetry import TelemetryState

PLAN = example_plan()
DT = PLAN.scenario.flight.dt


class CallLog:
    """A recorder that notes every call, in order."""

    def __init__(self):
        self.calls: list[tuple] = []

    def record_mavlink(self, t, data, direction, *, name=None, msg_id=None):
        self.calls.append(("frame", t, data, direction, name, msg_id))

    def record_frames(self, frames):
        for t, data, direction, name, msg_id, system_id, component_id in frames:
            assert system_id is None and component_id is None  # read from the frame
            self.record_mavlink(t, data, direction, name=name, msg_id=msg_id)

    def record_step(self, record, command, *, latitude, longitude, altitude):
        self.calls.append(("step", record["t"], command, latitude, longitude, altitude))

    def event(self, t, text):
        self.calls.append(("event", t, text))

    def drain(self):
        self.calls.append(("drain",))

    def close(self):
        self.calls.append(("close",))


def _event(direction: str, name: str, sim_time: float, raw: bytes = b"\xfd") -> MavlinkEvent:
    message = SimpleNamespace(text=f"{name} text")
    return MavlinkEvent(direction, name, 1, sim_time, 0.0, raw, message)


def _state(t: float, command: float = math.nan) -> TelemetryState:
    values = {f.name: f.dtype(0) for f in FIELDS} | {"t": t, "bank": 0.1}
    return TelemetryState(values, 60.1, 24.9, 0.0, bank_command=command, exact=True)


def _observer() -> tuple[_RecorderObserver, CallLog]:
    recorder = CallLog()
    return _RecorderObserver(recorder, PLAN, "uplink", "downlink"), recorder


def test_received_frames_wait_for_the_next_send_and_keep_their_order():
    observer, recorder = _observer()
    observer.on_mavlink(_event("rx", "HEARTBEAT", 1.0, b"a"))
    observer.on_mavlink(_event("rx", "ATTITUDE", 1.1, b"b"))
    assert recorder.calls == []  # held while the link has work to do
    observer.on_mavlink(_event("tx", "SET_ATTITUDE_TARGET", 1.1, b"c"))
    assert recorder.calls == [
        ("frame", 1.0, b"a", "downlink", "HEARTBEAT", 1),
        ("frame", 1.1, b"b", "downlink", "ATTITUDE", 1),
        ("frame", 1.1, b"c", "uplink", "SET_ATTITUDE_TARGET", 1),
        ("drain",),  # encoded at once, while the vehicle works on what was sent
    ]


def test_in_flight_the_steps_are_delivered_in_batches_after_a_send():
    observer, recorder = _observer()
    observer.on_flight_start(PLAN, {"first_step": 0})
    for k in range(2 * DELIVER_STEPS + 1):
        observer.on_mavlink(_event("tx", "SET_ATTITUDE_TARGET", k * DT))
        if k == DELIVER_STEPS:  # the send after the batch's last step delivers it
            assert [c[0] for c in recorder.calls].count("step") == DELIVER_STEPS
            assert recorder.calls[-1] == ("drain",)
        observer.on_telemetry(_state(k * DT))
        observer.on_mavlink(_event("rx", "ATTITUDE", k * DT))
        if k < DELIVER_STEPS:
            assert recorder.calls == []
    assert recorder.calls.count(("drain",)) == 2
    observer.close()
    kinds = [c[0] for c in recorder.calls]
    assert kinds.count("step") == 2 * DELIVER_STEPS + 1
    assert kinds.count("frame") == 2 * (2 * DELIVER_STEPS + 1)
    steps = [c[1] for c in recorder.calls if c[0] == "step"]
    assert steps == pytest.approx([k * DT for k in range(2 * DELIVER_STEPS + 1)], abs=1e-12)


def test_in_flight_what_is_held_goes_after_a_send_once_the_interval_has_passed():
    """A realtime flight, or one whose telemetry has stopped, holds no more than that."""
    observer, recorder = _observer()
    observer.on_flight_start(PLAN, {"first_step": 0})
    observer.on_mavlink(_event("rx", "HEARTBEAT", 0.0))  # no steps, no telemetry
    observer.on_mavlink(_event("tx", "HEARTBEAT", 0.0))
    assert recorder.calls == []
    observer._delivered -= DELIVER_INTERVAL  # as if that much time had passed
    observer.on_mavlink(_event("tx", "HEARTBEAT", 0.0))
    assert [c[0] for c in recorder.calls] == ["frame", "frame", "frame", "drain"]


def test_times_are_taken_when_the_frame_comes_not_when_it_is_recorded():
    observer, recorder = _observer()
    observer.on_mavlink(_event("rx", "HEARTBEAT", 5.0))  # before the flight: t0 = 0
    observer.on_flight_start(PLAN, {"first_step": 30})  # t0 = 3 s from here on
    observer.on_mavlink(_event("rx", "ATTITUDE", 5.0))
    observer.on_mavlink(_event("rx", "ATTITUDE", math.nan))
    observer.on_mavlink(_event("tx", "SET_ATTITUDE_TARGET", 2.0))
    observer.on_flight_end(None)  # t0 = 3 s still: it is the frames' own
    times = [call[1] for call in recorder.calls if call[0] == "frame"]
    assert times == [5.0, 5.0 - 30 * DT, 0.0, 0.0]  # NaN and before t0: clamped to 0


def test_a_status_text_is_an_event_after_the_frames_it_came_with():
    observer, recorder = _observer()
    observer.on_mavlink(_event("rx", "STATUSTEXT", 2.0))
    observer.on_mavlink(_event("tx", "STATUSTEXT", 2.0))  # our own text: a frame only
    kinds = [call[0] for call in recorder.calls]
    assert kinds == ["frame", "frame", "event", "drain"]
    assert recorder.calls[2] == ("event", 2.0, "STATUSTEXT text")


def test_steps_are_recorded_with_their_command_and_fix_only_while_flying():
    observer, recorder = _observer()
    observer.on_telemetry(_state(0.5))  # before the flight: not a step
    observer.on_flight_start(PLAN, {"first_step": 10})
    observer.on_telemetry(_state(1.0 + 2 * DT, command=0.25))
    observer.on_telemetry(_state(1.0 + 3 * DT))  # no command in the record: the plan's bank
    assert recorder.calls == []
    observer.on_flight_end(None)  # the last step is delivered with the flight's end
    steps = [call for call in recorder.calls if call[0] == "step"]
    assert [s[1] for s in steps] == [(1.0 + 2 * DT) - 10 * DT, (1.0 + 3 * DT) - 10 * DT]
    assert steps[0][2] == 0.25
    assert steps[1][2] == float(PLAN.bank[3])
    assert steps[0][3:] == (60.1, 24.9, 0.0)
    assert recorder.calls[-1] == ("drain",)
    observer.on_telemetry(_state(1.0 + 4 * DT))  # after the flight: not a step
    observer.close()
    assert [c[0] for c in recorder.calls].count("step") == 2


def test_close_delivers_what_is_held_then_closes_even_when_the_flight_failed():
    observer, recorder = _observer()
    observer.on_flight_start(PLAN, {"first_step": 0})
    observer.on_telemetry(_state(0.0))
    observer.on_mavlink(_event("rx", "ATTITUDE", 0.0))
    observer.close()  # e.g. from a finally clause after Ctrl-C
    assert [call[0] for call in recorder.calls] == ["step", "frame", "drain", "close"]


def test_a_logged_lockstep_flight_matches_the_plan(tmp_path):
    """End to end: every step reaches the log, and the replay of the physics agrees."""
    from suav_sitl.cli import main
    from suav_sitl.record import read_log
    from suav_sitl.record.replay_checks import run_checks

    plan_file = PLAN.save(tmp_path / "plan.json")
    log_path = tmp_path / "flight.mcap"
    assert main(["plan-and-fly", "--plan", str(plan_file), "--log", str(log_path)]) == 0
    log = read_log(log_path)
    assert log.status == "completed"
    assert log.step_count == len(PLAN.t)
    # Flown with the track guidance's corrections: the plan's energy to a micro-joule.
    np.testing.assert_allclose(log.samples["energy"], PLAN.samples["energy"], rtol=0, atol=1e-5)
    failed = [check.name for check in run_checks(log) if check.status == "fail"]
    assert failed == []


class FailingAt(CallLog):
    """A recorder that fails once on the step, or the frames, of each given time (a full
    disk, say)."""

    def __init__(self, *times):
        super().__init__()
        self.fail_at = set(times)

    def _fail_at(self, t):
        if t in self.fail_at:
            self.fail_at.discard(t)
            raise OSError(f"no space left on device at t = {t}")

    def record_step(self, record, command, **fix):
        self._fail_at(record["t"])
        super().record_step(record, command, **fix)

    def record_frames(self, frames):
        for frame in frames:
            self._fail_at(frame[0])
        super().record_frames(frames)


def test_a_failing_call_loses_what_it_was_given_and_close_warns_instead_of_raising():
    recorder = FailingAt(DT, 5.0)
    observer = _RecorderObserver(recorder, PLAN, "uplink", "downlink")
    observer.on_flight_start(PLAN, {"first_step": 0})
    for k in range(3):
        observer.on_telemetry(_state(k * DT))
    observer.on_mavlink(_event("rx", "ATTITUDE", 5.0))
    observer._delivered -= DELIVER_INTERVAL  # as if that much time had passed
    with pytest.raises(OSError, match=f"t = {DT}"):  # the link warns and drops the observer
        observer.on_mavlink(_event("tx", "SET_ATTITUDE_TARGET", 5.0))
    assert [c[:2] for c in recorder.calls] == [("step", 0.0)]  # the rest still held
    with pytest.warns(UserWarning, match="t = 5.0"):  # the frames fail while closing
        observer.close()
    assert [c[0:2] for c in recorder.calls] == [("step", 0.0), ("step", 2 * DT), ("close",)]
