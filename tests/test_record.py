"""The flight recorder: every channel round-trips, the file is standard MCAP, nothing is lost."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from suav_sitl import dynamics
from suav_sitl.buildings import gamma
from suav_sitl.cli import main
from suav_sitl.errors import UserError
from suav_sitl.flight_record import record_at
from suav_sitl.plan import SAMPLE_FIELDS, Plan
from suav_sitl.record import (
    DOWNLINK,
    UPLINK,
    FlightRecorder,
    Recorder,
    open_recorder,
    read_log,
    record_plan,
    scene,
    schemas,
    wire,
)
from suav_sitl.record.replay_checks import run_checks
from suav_sitl.record.spool import BackgroundRecorder
from suav_sitl.record.steps import BODY_FRAME_ID, frame_transform
from suav_sitl.record.writer import STEP_TOPICS
from suav_sitl.scenario import default_scenario

SCENARIO = default_scenario()
# A bank profile that turns both ways and hits the limit: commands beyond phi_max get clamped.
N_STEPS = 240
COMMANDS = 1.3 * SCENARIO.aircraft.max_bank * np.sin(np.linspace(0, 3 * np.pi, N_STEPS))


def _plan(samples) -> Plan:
    K = len(SCENARIO.buildings)
    return Plan(
        samples=samples,
        params=np.tile([1.0, 2.0, 0.5], (K, 1)),
        building_names=tuple(b.name for b in SCENARIO.buildings),
        history=np.array([10.0, 9.0, math.inf]),
        cost=9.0,
        feasible=True,
        infeasible_reason="",
        scenario_text=SCENARIO.text,
        scenario_source=SCENARIO.source,
        method="iwoa",
        objective="balanced",
        seed=7,
        pop_size=4,
        max_iter=3,
        extra={"note": "test"},
    )


def _mavlink_frames():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    heartbeat = mavlink.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)
    attitude = mavlink.MAVLink_set_attitude_target_message(
        0, 1, 1, 0b00000111, [1.0, 0.1, 0.0, 0.0], 0.0, 0.0, 0.0, 0.5
    )
    return [
        (0.0, heartbeat.pack(mav), DOWNLINK, "HEARTBEAT", 0, 1, 1),
        (0.05, attitude.pack(gcs), UPLINK, "SET_ATTITUDE_TARGET", 82, 255, 190),
    ], attitude


@pytest.fixture(scope="module", params=["in-process", "background"])
def flight(tmp_path_factory, request):
    """One flight with every channel, written by the recorder in this process, or in its
    writer process (open_recorder(..., background=True)); every test below reads it back."""
    samples = dynamics.fly_banks(SCENARIO, COMMANDS)
    commands = np.append(COMMANDS, 0.0)
    path = tmp_path_factory.mktemp("record") / "flight.mcap"
    frames, attitude = _mavlink_frames()
    custom = schemas.Sun(elevation=0.25, azimuth=1.5, cos_incidence=0.75)
    background = request.param == "background"
    with open_recorder(
        path,
        SCENARIO,
        source="test",
        plan=_plan(samples),
        metadata={"run": "round-trip"},
        background=background,
    ) as recorder:
        assert isinstance(recorder, Recorder)
        assert type(recorder) is (BackgroundRecorder if background else FlightRecorder)
        recorder.record_samples(samples, commands)
        half = len(frames) // 2  # one at a time, and the rest in one call
        for t, data, direction, *_ in frames[:half]:
            recorder.record_mavlink(t, data, direction)
        recorder.record_frames(
            [(t, d, side, None, None, None, None) for t, d, side, *_ in frames[half:]]
        )
        recorder.record_mavlink_message(0.1, attitude, UPLINK)
        recorder.event(1.5, "mission uploaded", level="warning")
        recorder.write_message("/custom/sun", custom, 2.0)
    return {"path": path, "samples": samples, "commands": commands, "frames": frames}


def test_step_channels_round_trip(flight):
    log = read_log(flight["path"])
    assert log.complete and log.problem == ""
    assert log.status == "completed" and not log.aborted and log.abort_reason == ""
    assert log.step_count == N_STEPS + 1
    samples = log.samples
    for name in SAMPLE_FIELDS:  # t too: it is the messages' own field, not the log time
        expected = np.asarray(flight["samples"][name])
        np.testing.assert_array_equal(samples[name], expected, err_msg=name)
    np.testing.assert_array_equal(samples["bank_command"], flight["commands"])
    np.testing.assert_array_equal(samples["bank_limit"], SCENARIO.aircraft.max_bank)
    # The commands went beyond the limit, the flown bank did not.
    assert np.max(np.abs(samples["bank_command"])) > SCENARIO.aircraft.max_bank
    assert np.max(np.abs(samples["bank"])) == pytest.approx(SCENARIO.aircraft.max_bank)
    assert np.any(samples["shadow"]) or np.all(samples["shadow_caster"] == -1)


def test_pose_and_fix_channels(flight):
    log = read_log(flight["path"])
    s = flight["samples"]
    pose = log.channels["/vehicle/pose"]
    assert set(pose["frame_id"]) == {scene.FRAME_ID}
    np.testing.assert_array_equal(pose["pose.position.x"], s["y"])  # enu: x east
    np.testing.assert_array_equal(pose["pose.position.y"], s["x"])  # enu: y north
    np.testing.assert_array_equal(pose["pose.position.z"], s["z"])
    # The stamps are UTC (see test_log_times_are_the_departure_in_utc); t from departure.
    np.testing.assert_allclose(pose["t"], s["t"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(pose["timestamp"], pose["log_time"] * 1e-9, rtol=0, atol=1e-6)
    attitude = log.attitude
    np.testing.assert_allclose(attitude["bank"], s["bank"], atol=1e-12)
    wrapped = np.angle(np.exp(1j * (attitude["heading"] - s["heading"])))
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-12)
    fix = log.channels["/vehicle/fix"]
    lat, lon, alt = pymap3d.enu2geodetic(
        s["y"], s["x"], s["z"], SCENARIO.site.latitude_deg, SCENARIO.site.longitude_deg, 0.0
    )
    np.testing.assert_allclose(fix["latitude"], lat, atol=1e-10)
    np.testing.assert_allclose(fix["longitude"], lon, atol=1e-10)
    np.testing.assert_allclose(fix["altitude"], alt, atol=1e-6)


def test_other_step_channels_are_named_fields(flight):
    log = read_log(flight["path"])
    s = flight["samples"]
    energy = log.channels["/energy"]
    for name in ("p_in", "p_out", "beam", "diffuse", "reflected", "energy"):
        np.testing.assert_array_equal(energy[name], s[name])
    shadow = log.channels["/shadow"]
    names = [SCENARIO.buildings[k].name if k >= 0 else "" for k in s["shadow_caster"]]
    assert list(shadow["caster_name"]) == names
    sun = log.channels["/sun"]
    np.testing.assert_array_equal(sun["elevation"], s["sun_elevation"])
    control = log.channels["/control"]
    np.testing.assert_array_equal(control["heading"], s["heading"])
    assert {log.schemas[t] for t in STEP_TOPICS} == {
        "foxglove.PoseInFrame",
        "foxglove.LocationFix",
        "suav_sitl.Energy",
        "suav_sitl.Shadow",
        "suav_sitl.Sun",
        "suav_sitl.Control",
        "suav_sitl.Wind",
        "foxglove.FrameTransform",
    }


def test_body_frame_transform_follows_the_pose(flight):
    log = read_log(flight["path"])
    assert log.schemas["/tf"] == "foxglove.FrameTransform"
    tf, pose = log.channels["/tf"], log.channels["/vehicle/pose"]
    assert set(tf["parent_frame_id"]) == {scene.FRAME_ID}
    assert set(tf["child_frame_id"]) == {BODY_FRAME_ID}
    np.testing.assert_array_equal(tf["log_time"], pose["log_time"])
    np.testing.assert_array_equal(tf["timestamp"], pose["timestamp"])
    for c in "xyz":
        np.testing.assert_array_equal(tf[f"translation.{c}"], pose[f"pose.position.{c}"])
    for c in "xyzw":
        np.testing.assert_array_equal(tf[f"rotation.{c}"], pose[f"pose.orientation.{c}"])
    # The body's x axis points along the flown heading (north -> east), level when banked.
    q = np.column_stack([tf[f"rotation.{c}"] for c in "xyzw"])
    heading, bank = scene.heading_and_bank(q)
    s = flight["samples"]
    np.testing.assert_allclose(bank, s["bank"], atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (heading - s["heading"]))), 0.0, atol=1e-12)


def test_mavlink_events_and_custom_round_trip(flight):
    log = read_log(flight["path"])
    frames = flight["frames"]
    mav = log.mavlink
    assert len(mav["t"]) == 3
    for k, (t, data, direction, name, msg_id, system, component) in enumerate(frames):
        assert mav["data"][k] == data
        assert mav["direction"][k] == direction
        assert mav["name"][k] == name
        assert (mav["msg_id"][k], mav["system_id"][k], mav["component_id"][k]) == (
            msg_id,
            system,
            component,
        )
        assert mav["t"][k] == pytest.approx(t)
    assert mav["name"][2] == "SET_ATTITUDE_TARGET" and mav["direction"][2] == UPLINK
    parsed = mavlink.MAVLink(None).parse_char(mav["data"][1])
    assert parsed.get_type() == "SET_ATTITUDE_TARGET" and parsed.thrust == pytest.approx(0.5)
    events = log.channels["/events"]
    assert "mission uploaded" in list(events["message"])
    assert 3 in set(events["level"])  # foxglove.Log.WARNING
    custom = log.channels["/custom/sun"]
    assert custom["elevation"][0] == 0.25 and custom["t"][0] == 2.0


def test_plan_and_metadata_round_trip(flight):
    log = read_log(flight["path"])
    plan = log.plan
    for name in SAMPLE_FIELDS:
        np.testing.assert_array_equal(plan[name], flight["samples"][name], err_msg=name)
    info = log.plan_info
    assert info["method"] == "iwoa" and info["objective"] == "balanced"
    assert info["seed"] == "7" and info["feasible"] is True
    assert info["params"][0] == {"building": "T1", "rho": 1.0, "sigma": 2.0, "theta": 0.5}
    assert info["history"][:2] == [10.0, 9.0] and info["extra"] == {"note": "test"}
    assert log.metadata["scenario"]["text"] == SCENARIO.text
    assert log.scenario.buildings == SCENARIO.buildings
    recording = log.metadata["recording"]
    assert recording["source"] == "test" and recording["run"] == "round-trip"
    assert recording["format"] == "suav-sitl.flight-log"
    versions = log.metadata["versions"]
    assert {"python", "suav-sitl", "mcap", "numpy", "pymavlink"} <= set(versions)


def test_scene_channels(flight):
    log = read_log(flight["path"])
    ((t, buildings),) = log.messages["/scene/buildings"]
    assert t == 0.0
    assert [e.id for e in buildings.entities] == [f"building/{b.name}" for b in SCENARIO.buildings]
    for entity, building in zip(buildings.entities, SCENARIO.buildings, strict=True):
        metadata = {kv.key: kv.value for kv in entity.metadata}
        assert json.loads(metadata["exponents"]) == list(building.exponents)
        mesh = entity.triangles[0]
        enu = np.array([[p.x, p.y, p.z] for p in mesh.points])
        x, y, z = scene.enu_to_local(enu)
        np.testing.assert_allclose(gamma(np.column_stack([x, y, z]), [building])[:, 0], 1.0)
        assert len(mesh.indices) % 3 == 0 and max(mesh.indices) < len(mesh.points)
        # The one palette that the rerun view draws with too.
        expected = scene.unit_rgba(scene.PALETTE.building(building, SCENARIO.flight.height))
        c = mesh.color
        assert (c.r, c.g, c.b, c.a) == pytest.approx(expected)
    shadows = log.messages["/scene/shadows"]
    assert shadows[0][0] == 0.0
    by_id = {e.id: e for e in shadows[0][1].entities}
    for building in SCENARIO.buildings:
        casts = building.top > SCENARIO.flight.height
        assert bool(by_id[f"shadow/{building.name}"].triangles) == casts
    assert by_id["sun"].arrows
    ((_, planned),) = log.messages["/plan/scene"]
    line = planned.entities[0].lines[0]
    assert len(line.points) == len(flight["samples"]["t"])


def test_file_is_standard_mcap(flight):
    """mcap's own indexed reader and rerun's MCAP checker accept the file."""
    with open(flight["path"], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        counts = {
            summary.channels[c].topic: n
            for c, n in summary.statistics.channel_message_counts.items()
        }
        assert counts["/vehicle/pose"] == N_STEPS + 1 and counts["/mavlink"] == 3
        assert len(summary.chunk_indexes) >= 1
        poses = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/vehicle/pose"])]
    assert len(poses) == N_STEPS + 1
    assert poses[5].DESCRIPTOR.full_name == "foxglove.PoseInFrame"
    assert poses[5].pose.position.y == flight["samples"]["x"][5]
    rerun = Path(sys.executable).with_name("rerun")
    result = subprocess.run(
        [str(rerun), "mcap", "check", str(flight["path"])], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "/vehicle/pose" in result.stdout


def test_rerun_imports_the_mcap_natively(flight, tmp_path):
    """rerun's own MCAP importer turns the Foxglove channels into archetypes, decodes our
    protobuf channels by reflection, and its output verifies."""
    from rerun.chunk import RrdReader

    rerun = Path(sys.executable).with_name("rerun")
    rrd = tmp_path / "converted.rrd"
    convert = [str(rerun), "mcap", "convert", str(flight["path"]), "-o", str(rrd)]
    result = subprocess.run(convert + ["--timeline-type", "duration"], capture_output=True)
    assert result.returncode == 0, result.stderr[-2000:]
    verify = subprocess.run([str(rerun), "rrd", "verify", str(rrd)], capture_output=True)
    assert verify.returncode == 0, verify.stderr[-2000:]
    columns = set(RrdReader(str(rrd)).store().schema().column_names())
    assert "/vehicle/pose:InstancePoses3D:translations" in columns
    assert any(c.startswith("/vehicle/fix:GeoPoints:") for c in columns)
    assert "/energy:suav_sitl.Energy:message" in columns


def test_record_frames_refuses_what_record_mavlink_refuses_and_copies_what_may_change(tmp_path):
    frame = bytearray(_mavlink_frames()[0][0][1])
    with FlightRecorder(tmp_path / "frames.mcap", SCENARIO) as recorder:
        with pytest.raises(ValueError, match="direction"):
            recorder.record_frames([(0.0, bytes(frame), "sideways", None, None, None, None)])
        with pytest.raises(ValueError, match="7 values"):
            recorder.record_frames([(0.0, bytes(frame), UPLINK)])
        recorder.record_frames([(0.0, frame, UPLINK, None, None, None, None)])
        frame[:] = bytes(len(frame))  # changed after the call: the log keeps what was given
        recorder.record_frames([])
        assert recorder.mavlink_count == 1
        recorder.drain()  # a batch that fails to encode is lost whole: this one on its own
        with pytest.raises(ValueError, match="finite"):
            recorder.record_frames([(math.nan, bytes(frame), UPLINK, None, None, None, None)])
            recorder.drain()
    with pytest.raises(ValueError, match="closed"):
        recorder.record_frames([(0.0, bytes(frame), UPLINK, None, None, None, None)])
    (data,) = read_log(tmp_path / "frames.mcap").mavlink["data"]
    assert data == bytes(_mavlink_frames()[0][0][1])


def test_no_frames_leave_the_log_as_it_was(tmp_path):
    """An empty record_frames queues nothing: the step channels are not registered."""
    with FlightRecorder(tmp_path / "empty.mcap", SCENARIO) as recorder:
        recorder.record_frames([])
    with open(tmp_path / "empty.mcap", "rb") as stream:
        topics = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert "/vehicle/pose" not in topics and "/mavlink" not in topics


def test_the_background_recorder_forwards_the_recorder_s_api():
    """Every call of the Recorder protocol exists on both, with FlightRecorder's docs."""
    for name in ("flush", "write_encoded", "add_metadata", "event", "record_plan"):
        ours, theirs = getattr(BackgroundRecorder, name), getattr(FlightRecorder, name)
        assert ours.__doc__ == theirs.__doc__ and ours.__wrapped__ is theirs
    members = [m for m in dir(Recorder) if not m.startswith("_")]
    for recorder in (FlightRecorder, BackgroundRecorder):
        assert all(hasattr(recorder, m) for m in members), recorder


def test_wire_encoders_match_protobuf():
    rng = np.random.default_rng(3)
    for t_ns in (0, 999_999_999, 1_000_000_000, 3_599_900_000_123, 1_488_341_692_800_000_001):
        ts = wire.timestamp_body(t_ns)
        t = float(rng.uniform(0, 4000))
        stamp = wire.stamp_fields(t, ts)
        v = rng.normal(size=8) * 100
        pose = PoseInFrame.FromString(wire.pose_in_frame(ts, wire.frame_field("enu"), *v[:7]))
        expected = PoseInFrame(frame_id="enu")
        expected.timestamp.FromNanoseconds(t_ns)
        p, q = expected.pose.position, expected.pose.orientation
        p.x, p.y, p.z, q.x, q.y, q.z, q.w = v[:7]
        assert pose == expected
        fix = LocationFix.FromString(
            wire.location_fix(
                ts, wire.frame_field("enu", "fix"), *v[:3], wire.fix_color_field(0.5, 0.25, 1.0)
            )
        )
        assert (fix.latitude, fix.longitude, fix.altitude, fix.frame_id) == (*v[:3], "enu")
        assert (fix.color.r, fix.color.g, fix.color.b, fix.color.a) == (0.5, 0.25, 1.0, 1.0)
        assert fix.timestamp.ToNanoseconds() == t_ns
        energy = schemas.Energy.FromString(wire.energy(stamp, *v[:6]))
        assert [energy.energy, energy.p_in, energy.reflected] == [v[0], v[1], v[5]]
        assert energy.t == t and energy.timestamp.ToNanoseconds() == t_ns
        control = schemas.Control.FromString(wire.control(stamp, *v[:4]))
        assert [control.bank_command, control.bank, control.heading, control.bank_limit] == list(
            v[:4]
        )
        transform = FrameTransform.FromString(frame_transform(ts, *v[:7]))
        expected = FrameTransform(parent_frame_id="enu", child_frame_id=BODY_FRAME_ID)
        expected.timestamp.FromNanoseconds(t_ns)
        p, q = expected.translation, expected.rotation
        p.x, p.y, p.z, q.x, q.y, q.z, q.w = v[:7]
        assert transform == expected
        wind = schemas.Wind.FromString(wire.wind(stamp, *v[:8]))
        assert [getattr(wind, name) for name, _, _ in schemas.MESSAGES["Wind"]] == list(v[:8])
        assert wind.timestamp.ToNanoseconds() == t_ns and wind.t == t
        sun = schemas.Sun.FromString(wire.sun(stamp, *v[:3]))
        assert sun.cos_incidence == v[2] and sun.timestamp.ToNanoseconds() == t_ns
        assert sun.t == t
        for caster, name in ((-1, ""), (0, "T1"), (300, "far")):
            shadow = schemas.Shadow.FromString(
                wire.shadow(stamp, caster >= 0, wire.shadow_tail(caster, name))
            )
            assert (shadow.in_shadow, shadow.caster, shadow.caster_name, shadow.t) == (
                caster >= 0,
                caster,
                name,
                t,
            )
        data = bytes(range(256)) * 2
        frame = schemas.MavlinkFrame.FromString(
            wire.mavlink_frame(stamp, wire.mavlink_head("uplink", "X", 70000, 255, 190), data)
        )
        assert (frame.direction, frame.name, frame.msg_id, frame.data, frame.t) == (
            "uplink",
            "X",
            70000,
            data,
            t,
        )
        assert frame.timestamp.ToNanoseconds() == t_ns


def test_truncated_files_are_read_up_to_the_damage(flight, tmp_path):
    """Any prefix of a log reads without error and gives a prefix of the flight."""
    data = flight["path"].read_bytes()
    samples = flight["samples"]
    small = tmp_path / "small-chunks.mcap"
    with FlightRecorder(small, SCENARIO, chunk_size=4096) as recorder:
        recorder.record_samples(samples)
    data = small.read_bytes()
    steps = []
    cut = tmp_path / "cut.mcap"
    for size in np.linspace(20, len(data) - 1, 40).astype(int):
        cut.write_bytes(data[:size])
        log = read_log(cut)
        assert not log.complete and log.problem
        steps.append(log.step_count)
        if log.step_count:
            np.testing.assert_array_equal(log.samples["x"], samples["x"][: log.step_count])
    assert steps == sorted(steps) and steps[0] == 0 and 0 < steps[-1] <= N_STEPS + 1
    assert len(set(steps)) > 5  # many chunks: a kill loses little


def test_not_a_log(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not mcap at all" * 10)
    with pytest.raises(UserError, match="not an MCAP"):
        read_log(junk)
    with pytest.raises(UserError, match="no such log"):
        read_log(tmp_path / "missing.mcap")


def test_record_plan_writes_a_plan_log(tmp_path):
    samples = dynamics.fly_banks(SCENARIO, COMMANDS[:50])
    path = record_plan(_plan(samples), tmp_path / "plan.mcap")
    log = read_log(path)
    assert log.source == "plan" and log.step_count == 51
    np.testing.assert_array_equal(log.samples["energy"], samples["energy"])
    np.testing.assert_array_equal(log.plan["bank"], samples["bank"])


def test_log_info_cli(flight, capsys):
    assert main(["log", "info", str(flight["path"])]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].endswith("  complete") and "241 steps" in out
    assert "SET_ATTITUDE_TARGET" in out and "/vehicle/pose" in out and "iwoa/balanced" in out
    assert main(["log", "info", str(flight["path"].with_name("nope.mcap"))]) == 2


# --- How the run ended: the status record ---------------------------------------------------------


@pytest.mark.parametrize("background", [False, True], ids=["in-process", "background"])
def test_a_run_that_raises_leaves_a_whole_log_marked_aborted(tmp_path, background, capsys):
    path = tmp_path / "raised.mcap"
    samples = dynamics.fly_banks(SCENARIO, COMMANDS[:30])
    with (
        pytest.raises(ZeroDivisionError),
        open_recorder(path, SCENARIO, background=background) as recorder,
    ):
        recorder.record_samples(samples)
        recorder.flush()
        _ = 1 / 0
    log = read_log(path)
    assert log.complete and log.problem == ""  # a whole MCAP file, footer and all
    assert log.status == "aborted" and log.aborted
    assert log.abort_reason == "ZeroDivisionError: division by zero"
    np.testing.assert_array_equal(log.samples["energy"], samples["energy"])  # nothing lost
    assert main(["log", "info", str(path)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.endswith("  aborted: ZeroDivisionError: division by zero"), first
    # The steps it holds pass the replay check; the log still fails, for the abort.
    assert main(["log", "check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "FAIL  run_completed        aborted: ZeroDivisionError: division by zero" in out
    assert "ok    replay" in out
    assert [r.passed for r in run_checks(log, ["run_completed"])] == [False]
    # Asked for the replay alone, the check passes; the abort is still said.
    assert main(["log", "check", str(path), "--only", "replay"]) == 0
    assert "the run was aborted" in capsys.readouterr().out
    assert main(["log", "check", str(path), "--only", "run_completed"]) == 1


def test_a_completed_run_passes_the_check_that_an_aborted_one_fails(flight, capsys):
    assert main(["log", "check", str(flight["path"]), "--only", "run_completed"]) == 0
    assert "ok    run_completed  completed" in capsys.readouterr().out


def test_a_log_cut_short_cannot_say_whether_its_run_completed(flight, tmp_path):
    data = flight["path"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])  # the writer killed: no status, no footer
    (result,) = run_checks(read_log(cut), ["run_completed"])
    assert result.passed is None and result.detail.startswith("unknown: the file was cut short")


def test_close_in_a_finally_clause_sees_the_exception(tmp_path):
    """A recorder closed by hand on an exception's way out (not a with-block) says so."""
    path = tmp_path / "finally.mcap"
    recorder = FlightRecorder(path, SCENARIO)
    with pytest.raises(KeyboardInterrupt):
        try:
            raise KeyboardInterrupt
        finally:
            recorder.close()
    assert read_log(path).abort_reason == "interrupted by SIGINT"
    recorder = FlightRecorder(path, SCENARIO)
    recorder.mark_aborted("the link was lost")
    recorder.mark_aborted("a later reason")  # the first one stands
    recorder.close()
    assert read_log(path).abort_reason == "the link was lost"


@pytest.mark.parametrize(
    "error, reason",
    [
        (None, ""),
        (SystemExit(0), ""),
        (SystemExit(None), ""),
        (SystemExit(128 + signal.SIGTERM), "interrupted by SIGTERM"),
        (SystemExit(128 + signal.SIGHUP), "interrupted by SIGHUP"),
        (SystemExit(2), "exit status 2"),
        (SystemExit("suav-sitl: error: bad"), "suav-sitl: error: bad"),
        (KeyboardInterrupt(), "interrupted by SIGINT"),
        (UserError("  x.json: no\n  such file "), "UserError: x.json: no"),
        (ValueError(), "ValueError"),
    ],
)
def test_abort_reasons_are_one_line(error, reason):
    from suav_sitl.record.metadata import abort_reason, status_metadata

    assert abort_reason(error) == reason
    status = status_metadata(reason)
    assert status == {"status": "aborted" if reason else "completed", "reason": reason}
    assert len(abort_reason(RuntimeError("x" * 5000))) <= 300


def test_a_damaged_status_record_is_refused(tmp_path):
    """A status other than completed/aborted, or one that contradicts its reason, is one
    line (exit status 2), not a log called complete."""
    from suav_sitl.record.metadata import status_metadata

    for name, status in (
        ("other", {"status": "done", "reason": ""}),
        ("reasonless", {"status": "aborted", "reason": ""}),
        ("contradicted", {"status": "completed", "reason": "boom"}),
    ):
        path = tmp_path / f"{name}.mcap"
        recorder = FlightRecorder(path, SCENARIO)
        recorder._writer.add_metadata("status", status)  # as a damaged file would hold it
        recorder._writer.finish()
        recorder._file.close()
        recorder._closed = True
        recorder._restore_signal_handlers()
        with pytest.raises(UserError, match="metadata 'status'"):
            read_log(path)
        assert main(["log", "info", str(path)]) == 2
    assert status_metadata("  ") == {"status": "completed", "reason": ""}


# --- Nothing lost: signals, in a child process --------------------------------------------------

_CHILD = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from suav_sitl import dynamics
    from suav_sitl.record import open_recorder
    from suav_sitl.scenario import default_scenario

    path, background = sys.argv[1], sys.argv[2] == "background"
    scenario = default_scenario()
    samples = dynamics.fly_banks(scenario, np.full(300, 0.2))
    records = [{k: samples[k][i] for k in samples} for i in range(len(samples["t"]))]
    try:
        # A huge chunk size and flush interval: only what is flushed explicitly reaches the
        # file before the end, so the SIGKILL case knows exactly what must survive.
        with open_recorder(
            path, scenario, chunk_size=1 << 30, flush_interval=1e9, background=background
        ) as rec:
            for record in records[:200]:
                rec.record_step(record)
            rec.flush()
            print("flushed 200", flush=True)
            k = 200
            while True:  # keep writing until a signal arrives
                rec.record_step(records[k % len(records)])
                rec.record_mavlink(0.0, bytes([0xFD, 0, 0, 0, 0, 1, 1, 0, 0, 0]), "downlink")
                k += 1
                if k == 400:
                    print("writing", flush=True)
    except KeyboardInterrupt:
        sys.exit(130)
    """
)


def _run_child(tmp_path, sig, wait_for, mode="in-process"):
    path = tmp_path / f"child-{sig.name}-{mode}.mcap"
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD, str(path), mode],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        lines = []
        while wait_for not in lines:
            line = child.stdout.readline()
            assert line, f"child ended early: {lines}"
            lines.append(line.strip())
        child.send_signal(sig)
        code = child.wait(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    return path, code


@pytest.mark.parametrize("mode", ["in-process", "background"])
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 128 + 15)])
def test_interrupt_finishes_the_file(tmp_path, sig, code, mode):
    path, returncode = _run_child(tmp_path, sig, "writing", mode)
    assert returncode == code
    log = read_log(path)
    assert log.complete, log.problem
    assert log.status == "aborted" and log.abort_reason == f"interrupted by {sig.name}"
    assert log.step_count >= 400
    with open(path, "rb") as stream:  # the summary and index are there too
        summary = make_reader(stream).get_summary()
    assert summary.statistics.channel_message_counts
    assert (
        sum(summary.statistics.channel_message_counts.values()) == summary.statistics.message_count
    )


def test_sigkill_keeps_the_written_chunks(tmp_path):
    path, returncode = _run_child(tmp_path, signal.SIGKILL, "writing")
    assert returncode == -signal.SIGKILL
    log = read_log(path)
    assert not log.complete and log.status == "incomplete"
    # Exactly what was flushed before the kill: the metadata, the scene and 200 steps.
    assert log.step_count == 200
    assert log.metadata["scenario"]["text"] == SCENARIO.text
    assert "/scene/buildings" in log.messages
    expected = dynamics.fly_banks(SCENARIO, np.full(300, 0.2))
    np.testing.assert_array_equal(log.samples["energy"], expected["energy"][:200])


def test_sigkill_of_a_background_recorder_s_owner_keeps_everything_sent(tmp_path):
    """The writer process sees its pipe close and finishes the file."""
    path, returncode = _run_child(tmp_path, signal.SIGKILL, "writing", "background")
    assert returncode == -signal.SIGKILL
    deadline = time.monotonic() + 60
    log = read_log(path)
    while not log.complete and time.monotonic() < deadline:  # the writer may still be at it
        time.sleep(0.2)
        log = read_log(path)
    assert log.complete, log.problem
    assert log.aborted and "without closing the log" in log.abort_reason
    assert log.step_count >= 400  # every step sent before the kill
    expected = dynamics.fly_banks(SCENARIO, np.full(300, 0.2))
    # The child flies the 301 records over and over: each one is in the log.
    np.testing.assert_array_equal(np.unique(log.samples["energy"]), np.unique(expected["energy"]))


# --- Nothing lost, end to end: plan-and-fly --log stopped by a signal ----------------------------


def _fly_until(tmp_path, sig):
    """Fly the example plan in real time with --log; signal once 20 steps are on disk."""
    from suav_sitl.record.sample_flight import example_plan

    plan_file = example_plan(SCENARIO).save(tmp_path / "plan.json")
    log_path = tmp_path / f"flight-{sig.name}.mcap"
    command = [sys.executable, "-m", "suav_sitl", "plan-and-fly", "--plan", str(plan_file)]
    command += ["--speed", "realtime", "--log", str(log_path)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sitl_pid = None
    try:
        line = process.stdout.readline()  # "sitl: pid N on udp ..."
        assert line.startswith("sitl: pid"), line + process.stderr.read()
        sitl_pid = int(line.split()[2])
        while not (log_path.exists() and read_log(log_path).step_count >= 20):
            assert process.poll() is None, process.stderr.read()
            time.sleep(0.2)
        process.send_signal(sig)
        code = process.wait(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        process.stdout.close()
        process.stderr.close()
    return log_path, code, sitl_pid


def _state_checks_pass(log) -> bool:
    """The checks of each logged state on its own hold on a cut-short real-time log."""
    from suav_sitl.record.replay_checks import run_checks

    names = ["no_building_entered", "bank_within_limit", "energy_non_negative", "shadow_flag"]
    results = run_checks(log, names)
    assert all(r.passed for r in results), results
    return True


def _wait_gone(pid, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    os.kill(pid, signal.SIGKILL)  # the SITL child our flight started
    return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_plan_and_fly_interrupted_finishes_its_log(tmp_path, sig):
    log_path, code, sitl_pid = _fly_until(tmp_path, sig)
    # SIGINT: see test_ctrl_c_stops_plan_and_fly_and_its_child.
    assert code in (128 + sig, -sig)
    log = read_log(log_path)
    assert log.complete, log.problem
    # Read as an interrupted run, not as a complete flight.
    assert log.status == "aborted" and log.abort_reason == f"interrupted by {sig.name}"
    assert log.step_count >= 20 and len(log.mavlink["t"]) > 0
    assert _state_checks_pass(log)
    assert _wait_gone(sitl_pid)


def test_plan_and_fly_killed_keeps_its_log(tmp_path):
    log_path, code, sitl_pid = _fly_until(tmp_path, signal.SIGKILL)
    assert code == -signal.SIGKILL
    log = read_log(log_path)
    assert not log.complete and log.status == "incomplete"
    assert log.step_count >= 20
    assert _state_checks_pass(log)
    assert _wait_gone(sitl_pid)


def test_an_older_log_without_a_status_passes_when_the_file_is_whole(flight):
    from dataclasses import replace

    log = read_log(flight["path"])
    older = replace(log, metadata={k: v for k, v in log.metadata.items() if k != "status"})
    (result,) = run_checks(older, ["run_completed"])
    assert result.passed is True and "without a status" in result.detail
    (result,) = run_checks(log, ["run_completed"])
    assert result.passed is True and result.detail == "completed"


def _shadow_scenes(path: Path) -> list[tuple[int, bytes]]:
    """Each ``/scene/shadows`` message of a log: (log time [ns], its bytes)."""
    with open(path, "rb") as stream:
        return [
            (message.log_time, message.data)
            for _, _, message in make_reader(stream).iter_messages(topics=["/scene/shadows"])
        ]


def _count_shadow_drawings(monkeypatch) -> list[int]:
    from suav_sitl.record import scene_messages

    drawn = [0]
    draw = scene_messages.shadows_update

    def counting(*args):
        drawn[0] += 1
        return draw(*args)

    monkeypatch.setattr(scene_messages, "shadows_update", counting)
    return drawn


def _moving_sun(samples, rise: float) -> dict:
    """``samples`` with the sun's elevation raised by up to ``rise`` [rad] over the flight."""
    samples = dict(samples)
    samples["sun_elevation"] = samples["sun_elevation"] + np.linspace(0, rise, len(samples["t"]))
    return samples


def _record_with_and_without_plan(folder: Path, planned, flown, drawn) -> tuple[int, int]:
    """Record ``flown`` to ahead.mcap with a recorder given the plan of ``planned``, and to
    in-flight.mcap with one given no plan; the shadow scenes the first drew when it opened
    and in its step loop."""
    with FlightRecorder(folder / "ahead.mcap", SCENARIO, plan=_plan(planned)) as recorder:
        ahead = drawn[0]
        recorder.record_samples(flown)
        in_flight = drawn[0] - ahead
    with FlightRecorder(folder / "in-flight.mcap", SCENARIO) as recorder:
        recorder.record_samples(flown)
    return ahead, in_flight


def test_the_plans_shadow_scenes_are_drawn_before_the_flight(tmp_path, monkeypatch):
    """A recorder given the plan draws the plan's shadow scenes when it opens; a flight
    under the same suns writes those, byte for byte as if drawn in its step loop, and draws
    none there."""
    samples = _moving_sun(dynamics.fly_banks(SCENARIO, COMMANDS), rise=0.05)
    drawn = _count_shadow_drawings(monkeypatch)
    ahead, in_flight = _record_with_and_without_plan(tmp_path, samples, samples, drawn)
    redraws = len(scene.shadow_redraws(samples["sun_elevation"], samples["sun_azimuth"]))
    assert redraws >= 5  # 0.05 rad of sun at a redraw every 0.5 deg
    assert (ahead, in_flight, drawn[0]) == (redraws, 0, 2 * redraws)
    written = _shadow_scenes(tmp_path / "ahead.mcap")
    assert len(written) == redraws
    assert written == _shadow_scenes(tmp_path / "in-flight.mcap")


def test_a_flight_under_other_suns_draws_its_own_shadows(tmp_path, monkeypatch):
    planned = _moving_sun(dynamics.fly_banks(SCENARIO, COMMANDS), rise=0.05)
    flown = {**planned, "sun_elevation": planned["sun_elevation"] + 1e-3}
    drawn = _count_shadow_drawings(monkeypatch)
    _, in_flight = _record_with_and_without_plan(tmp_path, planned, flown, drawn)
    assert in_flight == len(scene.shadow_redraws(flown["sun_elevation"], flown["sun_azimuth"]))
    assert _shadow_scenes(tmp_path / "ahead.mcap") == _shadow_scenes(tmp_path / "in-flight.mcap")


def test_a_steps_fix_is_the_one_given_and_converted_about_the_site_where_not(tmp_path):
    """``record_step``'s latitude, longitude and altitude: written as given; a missing
    latitude or longitude converted from the local position about the site (the ground at
    height 0), with the altitude too unless given; a missing altitude alone is z."""
    samples = dynamics.fly_banks(SCENARIO, COMMANDS[:40])
    site = SCENARIO.site
    lat, lon, height = pymap3d.enu2geodetic(
        samples["y"], samples["x"], samples["z"], site.latitude_deg, site.longitude_deg, 0.0
    )
    z = samples["z"]
    cases = [  # (the fix given, the fix written at step k)
        ({"latitude": 60.5, "longitude": 24.5, "altitude": 123.0}, lambda k: (60.5, 24.5, 123.0)),
        ({}, lambda k: (lat[k], lon[k], height[k])),
        ({"latitude": 60.5, "longitude": 24.5}, lambda k: (60.5, 24.5, z[k])),
        ({"altitude": 123.0}, lambda k: (lat[k], lon[k], 123.0)),
        ({"latitude": 60.5, "altitude": 123.0}, lambda k: (60.5, lon[k], 123.0)),
    ]
    path = tmp_path / "fixes.mcap"
    with FlightRecorder(path, SCENARIO) as recorder:
        for k in range(len(samples["t"])):
            recorder.record_step(record_at(samples, k), **cases[k % len(cases)][0])
    fix = read_log(path).channels["/vehicle/fix"]
    for k in range(len(samples["t"])):
        latitude, longitude, altitude = cases[k % len(cases)][1](k)
        assert fix["latitude"][k] == pytest.approx(latitude, abs=1e-10), k
        assert fix["longitude"][k] == pytest.approx(longitude, abs=1e-10), k
        assert fix["altitude"][k] == pytest.approx(altitude, abs=1e-6), k


def test_steps_that_give_their_fix_are_not_converted(tmp_path, monkeypatch):
    """``plan-and-fly --log`` gives every step its fix (the vehicle's own): the recorder
    then converts none, in its flight loop."""
    from suav_sitl.geodesy import LocalFrame

    conversions = []
    convert = LocalFrame.to_geodetic
    monkeypatch.setattr(
        LocalFrame, "to_geodetic", lambda *args: conversions.append(1) or convert(*args)
    )
    samples = dynamics.fly_banks(SCENARIO, COMMANDS[:70])
    with FlightRecorder(tmp_path / "given.mcap", SCENARIO) as recorder:
        for k in range(len(samples["t"])):
            recorder.record_step(record_at(samples, k), latitude=60.0, longitude=24.0, altitude=1.0)
    assert conversions == []
    with FlightRecorder(tmp_path / "converted.mcap", SCENARIO) as recorder:
        recorder.record_samples(samples)
    assert len(conversions) >= 1


def test_a_chunk_closed_by_time_is_in_the_file_at_once(tmp_path):
    """The flush every ``flush_interval`` writes its chunk before it returns (its
    compression runs in a thread, but is waited for): what the run recorded is readable
    while it goes on, and an interrupted run loses at most one interval."""
    samples = dynamics.fly_banks(SCENARIO, COMMANDS[:10])
    path = tmp_path / "open.mcap"
    with FlightRecorder(path, SCENARIO, flush_interval=0.0) as recorder:
        for k in range(5):
            recorder.record_step(record_at(samples, k))
            assert read_log(path).step_count == k + 1
    assert read_log(path).step_count == 5
