"""Log times are the flight's real time (the departure in UTC plus t), every suav_sitl
message carries t itself, and logs stamped the old way (t alone, from 1970) read the same."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pandas as pd
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory

from suav_sitl.cli import main
from suav_sitl.errors import UserError
from suav_sitl.plan import SAMPLE_FIELDS
from suav_sitl.record import DOWNLINK, FlightRecorder, read_log
from suav_sitl.record.metadata import log_time_origin
from suav_sitl.record.replay_checks import run_checks
from suav_sitl.record.sample_flight import example_plan
from suav_sitl.record.schemas import MESSAGES, PACKAGE
from suav_sitl.scenario import default_scenario, parse_scenario

SCENARIO = default_scenario()
HEARTBEAT = bytes([0xFD, 9, 0, 0, 0, 1, 1, 0, 0, 0]) + bytes(11)


def _expected_origin_ns(scenario) -> int:
    """The departure in UTC [ns since 1970], worked out here: a paper-clock departure is
    local mean solar time, UTC = t_solar - longitude / 15 deg per hour."""
    site = scenario.site
    days = (site.date - dt.date(1970, 1, 1)).days
    local = site.local_time
    seconds = days * 86400 + local.hour * 3600 + local.minute * 60 + local.second
    offset_us = round(site.longitude_deg / 15.0 * 3600 * 1e6)
    return (seconds * 1_000_000 + local.microsecond - offset_us) * 1000


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    plan = example_plan(SCENARIO)
    samples = plan.samples
    path = tmp_path_factory.mktemp("times") / "flight.mcap"
    with FlightRecorder(path, SCENARIO, plan=plan) as recorder:
        recorder.event(0.0, "departed")
        for k in range(len(samples["t"])):
            recorder.record_step({name: samples[name][k] for name in samples})
            recorder.record_mavlink(float(samples["t"][k]) + 0.01, HEARTBEAT, DOWNLINK)
    return {"path": path, "samples": samples, "plan": plan}


def test_the_first_message_is_stamped_at_the_departure_in_utc(flight):
    origin = _expected_origin_ns(SCENARIO)
    assert log_time_origin(SCENARIO) == origin
    with open(flight["path"], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages(log_time_order=True))
    first = decoded[0][2]
    assert first.log_time == origin and first.publish_time == origin
    t = flight["samples"]["t"]
    poses = [(m, p) for _, c, m, p in decoded if c.topic == "/vehicle/pose"]
    assert len(poses) == len(t)
    for k in (0, len(t) // 2, len(t) - 1):  # the Foxglove stamp inside is the log time
        message, pose = poses[k]
        assert message.log_time == origin + round(t[k] * 1e9)
        assert pose.timestamp.ToNanoseconds() == message.log_time
    transforms = [p for _, c, _, p in decoded if c.topic == "/tf"]
    assert transforms[-1].timestamp.ToNanoseconds() == poses[-1][0].log_time
    log = read_log(flight["path"])
    assert log.log_time_origin == origin
    assert log.metadata["recording"]["log_time_origin"] == str(origin)
    # Beijing's noon, local solar time, is 04:14:52.8 UTC (116.3 deg east).
    assert log.metadata["recording"]["departure_utc"].startswith("2017-03-01T04:14:52")


def test_a_spa_clock_departure_is_its_civil_time_in_utc():
    text = SCENARIO.text.replace('clock = "paper"', 'clock = "spa"\ntimezone = "Asia/Shanghai"')
    assert text != SCENARIO.text
    scenario = parse_scenario(text, "spa.toml")
    site = scenario.site
    local = pd.Timestamp(dt.datetime.combine(site.date, site.local_time), tz="Asia/Shanghai")
    assert log_time_origin(scenario) == local.tz_convert("UTC").value


def test_dates_mcap_cannot_stamp_fall_back_to_t_from_1970():
    for date in ("1969-07-20", "2300-01-01", "0001-01-01"):
        text = SCENARIO.text.replace("2017-03-01", date)
        assert date in text
        assert log_time_origin(parse_scenario(text, "old.toml")) == 0


def test_reading_gives_t_from_departure_from_the_messages_own_field(flight):
    log = read_log(flight["path"])
    samples = flight["samples"]
    for name in SAMPLE_FIELDS:
        np.testing.assert_array_equal(log.samples[name], samples[name], err_msg=name)
    for topic in ("/energy", "/shadow", "/sun", "/control", "/wind"):
        np.testing.assert_array_equal(log.channels[topic]["t"], samples["t"], err_msg=topic)
    np.testing.assert_array_equal(log.mavlink["t"], samples["t"] + 0.01)
    for topic in ("/vehicle/pose", "/vehicle/fix", "/tf"):  # Foxglove's: log time - origin
        np.testing.assert_allclose(log.channels[topic]["t"], samples["t"], rtol=0, atol=1e-9)
    assert log.channels["/plan/path"]["t"][0] == 0.0
    assert log.messages["/scene/buildings"][0][0] == 0.0
    results = {result.name: result.passed for result in run_checks(log)}
    assert results["replay"] is True and results["energy_integral"] is True, results
    assert False not in results.values(), results


def test_log_info_and_the_tlog_use_the_utc_departure(flight, capsys, tmp_path):
    assert main(["log", "info", str(flight["path"])]) == 0
    out = capsys.readouterr().out
    assert "= 2017-03-01T04:14:52.800Z" in out and "older log" not in out
    tlog = tmp_path / "flight.tlog"
    assert main(["log", "export", str(flight["path"]), "--tlog", str(tlog)]) == 0
    first_us = int.from_bytes(tlog.read_bytes()[:8], "big")
    assert first_us * 1000 == _expected_origin_ns(SCENARIO) + 10_000_000  # t = 0.01 s


def test_a_message_whose_t_disagrees_with_its_log_time_is_refused(tmp_path):
    from suav_sitl.record import schemas

    path = tmp_path / "skewed.mcap"
    with FlightRecorder(path, SCENARIO) as recorder:
        origin = recorder.log_time_origin
        channel = recorder._channel("/custom", schemas.Sun)
        message = schemas.Sun(elevation=0.5, t=3.0)
        recorder._add(channel, message.SerializeToString(), origin + 2_000_000_000)
    with pytest.raises(UserError, match="/custom: message 0 has t = 3.0 s but is logged at 2.0"):
        read_log(path)


def _old_style_copy(source, target) -> None:
    """``source`` rewritten as the recorder wrote logs before their times were UTC: every
    log time and top-level timestamp is t from departure (from 1970), the suav_sitl
    messages have no field t, the recording record has no origin and there is no status."""
    own = {f"{PACKAGE}.{name}" for name in MESSAGES}
    log = read_log(source)
    origin = log.log_time_origin
    with open(source, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        messages = list(reader.iter_decoded_messages(log_time_order=False))
    with open(target, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start()
        schema_ids, channel_ids = {}, {}
        for schema in summary.schemas.values():
            files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
            for file in files.file:
                for message_type in file.message_type:
                    if f"{file.package}.{message_type.name}" in own:
                        fields = [f for f in message_type.field if f.name != "t"]
                        del message_type.field[:]
                        message_type.field.extend(fields)
            schema_ids[schema.id] = writer.register_schema(
                schema.name, schema.encoding, files.SerializeToString()
            )
        for channel in summary.channels.values():
            channel_ids[channel.id] = writer.register_channel(
                channel.topic, channel.message_encoding, schema_ids[channel.schema_id]
            )
        for name, values in metadata:
            if name == "status":
                continue
            if name == "recording":
                values.pop("log_time_origin")
                values.pop("departure_utc")
            writer.add_metadata(name, values)
        for schema, channel, message, decoded in messages:
            t_ns = message.log_time - origin
            if schema.name in own:
                decoded.ClearField("t")
            if "timestamp" in decoded.DESCRIPTOR.fields_by_name:
                decoded.timestamp.FromNanoseconds(t_ns)
            data = decoded.SerializeToString()
            writer.add_message(channel_ids[channel.id], t_ns, data, t_ns, message.sequence)
        writer.finish()


def test_an_old_style_log_from_1970_reads_as_before(flight, tmp_path, capsys):
    old_path = tmp_path / "old-style.mcap"
    _old_style_copy(flight["path"], old_path)
    new, old = read_log(flight["path"]), read_log(old_path)
    assert old.log_time_origin == 0 and old.complete and old.status == "completed"
    assert old.channels["/control"]["log_time"][0] == 0
    assert set(old.channels) == set(new.channels)
    for topic, channel in old.channels.items():
        # The old reading: t is the log time in seconds.
        np.testing.assert_array_equal(channel["t"], channel["log_time"] * 1e-9, err_msg=topic)
        np.testing.assert_allclose(channel["t"], new.channels[topic]["t"], rtol=0, atol=1e-9)
        for key, values in channel.items():
            if key in ("t", "log_time", "timestamp"):
                continue
            expected = new.channels[topic][key]
            if values.dtype == object:
                assert [np.asarray(v).tolist() for v in values] == [
                    np.asarray(v).tolist() for v in expected
                ], (topic, key)
            else:
                np.testing.assert_array_equal(values, expected, err_msg=f"{topic} {key}")
    for name in SAMPLE_FIELDS:
        if name == "t":
            np.testing.assert_allclose(old.samples["t"], new.samples["t"], rtol=0, atol=1e-9)
        else:
            np.testing.assert_array_equal(old.samples[name], new.samples[name], err_msg=name)
    for name, values in new.plan.items():
        np.testing.assert_array_equal(old.plan[name], values, err_msg=name)
    assert [t for t, _ in old.messages["/scene/shadows"]] == pytest.approx(
        [t for t, _ in new.messages["/scene/shadows"]], abs=1e-9
    )
    assert [r.passed for r in run_checks(old)] == [r.passed for r in run_checks(new)]
    assert main(["log", "info", str(old_path)]) == 0
    out = capsys.readouterr().out
    assert "2017-03-01T04:14:52.800Z (log times from 1970, an older log)" in out
    tlog_old, tlog_new = tmp_path / "old.tlog", tmp_path / "new.tlog"
    assert main(["log", "export", str(old_path), "--tlog", str(tlog_old)]) == 0
    assert main(["log", "export", str(flight["path"]), "--tlog", str(tlog_new)]) == 0
    assert tlog_old.read_bytes() == tlog_new.read_bytes()  # real UTC stamps from both


def test_a_departure_that_cannot_be_stamped_in_utc_is_one_line_for_a_tlog(tmp_path):
    """Year 1 at 100 deg W shifts before the first datetime: refused, not a traceback."""
    from types import SimpleNamespace

    from suav_sitl.errors import UserError
    from suav_sitl.record.tlog import export_tlog

    site = SimpleNamespace(departure=dt.datetime(1, 1, 1, 0, 30), longitude_deg=100.0)
    log = SimpleNamespace(mavlink={}, scenario=SimpleNamespace(site=site), path="old.mcap")
    with pytest.raises(UserError, match="cannot be stamped in UTC"):
        export_tlog(log, tmp_path / "out.tlog")
    assert not (tmp_path / "out.tlog").exists()
