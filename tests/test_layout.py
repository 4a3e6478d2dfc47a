"""The recorder's batch encoder writes, record for record, what the one-message-at-a-time
encoders of ``record.wire`` write (each of those is held to the protobuf classes in
test_record.py), with MCAP's message record around each."""

from __future__ import annotations

import math
import struct
from operator import itemgetter

import numpy as np
import pytest

from suav_sitl.flight_record import FIELDS, TOPIC_ENERGY, TOPIC_SUN, WIND_NAMES
from suav_sitl.record import scene, wire
from suav_sitl.record.layout import Bytes, Double, Layout, Timestamp, encode_rows, string_table
from suav_sitl.record.steps import (
    STEP,
    StepEncoder,
    _record_names,
    frame_transform,
    ns,
    queued_step,
)
from suav_sitl.scenario import default_scenario
from suav_sitl.wind import from_direction

SCENARIO = default_scenario()
ORIGIN = 1_750_000_000 * 10**9 + 123
_HEADER = struct.Struct("<BQHIQQ")
#: A record's values for ``wire.energy`` and ``wire.sun``, in their messages' order.
_energy_values = itemgetter(*_record_names(TOPIC_ENERGY, "Energy"))
_sun_values = itemgetter(*_record_names(TOPIC_SUN, "Sun"))


def wind_message_values(record) -> tuple[float, ...]:
    """``suav_sitl.Wind``'s values of a record: the six wind fields, then the horizontal
    speed [m/s] and the direction the wind blows from [rad] (0 in still air)."""
    values = tuple(float(record[name]) for name in WIND_NAMES)
    north, east = values[0], values[1]
    return (*values, math.hypot(north, east), from_direction(north, east))


def records_of(data) -> list[tuple[int, int, int, int, bytes]]:
    """(channel, sequence, log time, publish time, data) of MCAP message records."""
    data, out, pos = bytes(data), [], 0
    while pos < len(data):
        opcode, length, channel, sequence, log_time, publish = _HEADER.unpack_from(data, pos)
        assert opcode == 0x05
        end = pos + 9 + length
        out.append((channel, sequence, log_time, publish, data[pos + _HEADER.size : end]))
        pos = end
    return out


def reference_step(record, command, limit, fix, tails) -> tuple[bytes, ...]:
    """A step's eight messages from the per-message encoders."""
    t = float(record["t"])
    ts = wire.timestamp_body(ORIGIN + ns(t))
    stamp = wire.stamp_fields(t, ts)
    x, y, z = float(record["x"]), float(record["y"]), float(record["z"])
    heading, bank = float(record["heading"]), float(record["bank"])
    half_yaw, half_roll = 0.5 * (math.pi / 2 - heading), 0.5 * bank
    cy, sy = math.cos(half_yaw), math.sin(half_yaw)
    cr, sr = math.cos(half_roll), math.sin(half_roll)
    attitude = (cy * sr, sy * sr, sy * cr, cy * cr)
    caster = int(record["shadow_caster"])
    color = wire.fix_color_field(*scene.unit_rgba(scene.PALETTE.aircraft))
    return (
        wire.pose_in_frame(ts, wire.frame_field(scene.FRAME_ID), y, x, z, *attitude),
        wire.location_fix(ts, wire.frame_field(scene.FRAME_ID, "fix"), *fix, color),
        wire.energy(stamp, *_energy_values(record)),
        wire.shadow(stamp, bool(record["shadow"]), tails.get(caster, wire.shadow_tail(caster, ""))),
        wire.sun(stamp, *_sun_values(record)),
        wire.control(stamp, bank if command is None else command, bank, heading, limit),
        wire.wind(stamp, *wind_message_values(record)),
        frame_transform(ts, y, x, z, *attitude),
    )


def random_record(rng, k: int) -> dict:
    record = {}
    for f in FIELDS:
        if f.dtype is float:
            record[f.name] = float(rng.normal(0.0, 10.0 ** rng.integers(-3, 6)))
        elif f.dtype is bool:
            record[f.name] = bool(rng.integers(0, 2))
        else:
            record[f.name] = int(rng.integers(-1, 12))
    record["t"] = [0.0, 0.268435455, 0.268435456, 1.0, 3599.9, 1e5 + 0.1][k % 6] + k * 1e-3
    record["energy"] = [math.nan, -0.0, math.inf, 1e-300][k % 4] if k % 5 == 0 else 1.0
    record["wind_north"], record["wind_east"] = [(0.0, 0.0), (3.0, -4.0)][k % 2]
    return record


def test_steps_are_written_as_the_per_message_encoders_write_them():
    rng = np.random.default_rng(7)
    encoder = StepEncoder(SCENARIO, shadow_update=0.01, origin=ORIGIN)
    tails = {k: wire.shadow_tail(k, b.name) for k, b in enumerate(SCENARIO.buildings)}
    tails[-1] = wire.shadow_tail(-1, "")
    steps, expected, records = [], [], []
    for k in range(60):
        record = random_record(rng, k)
        record["shadow_caster"] = [-1, 0, 3, 77, 300][k % 5]  # 77, 300: not buildings
        command = None if k % 3 == 0 else float(rng.normal())
        limit = None if k % 4 == 0 else 0.4
        fix = [
            (60.0 + k, 24.0 - k, 50.0 + k),
            (None, None, None),
            (60.0 + k, None, 50.0 + k),
            (60.0 + k, 24.0 - k, None),
            (None, 24.0 - k, None),
        ][k % 5]
        records.append(record)
        steps.append(queued_step(record, command, limit, fix, SCENARIO.aircraft.max_bank))
        if fix[0] is None or fix[1] is None:  # converted about the site, the given kept
            converted = encoder._frame.to_geodetic(*(np.array([record[c]]) for c in "xyz"))
            fix = tuple(c.item() if v is None else v for v, c in zip(fix, converted, strict=True))
        elif fix[2] is None:  # the altitude alone missing: z
            fix = (*fix[:2], record["z"])
        expected.append(
            reference_step(
                record,
                command,
                0.4 if limit is not None else SCENARIO.aircraft.max_bank,
                fix,
                tails,
            )
        )
    channels, sequences = tuple(range(3, 11)), [5, 0, 9, 1, 2, 3, 4, 100]
    encoded, log_times, _ = encoder.encode_steps(steps, channels, sequences)
    got = records_of(encoded.data)
    assert len(got) == 8 * len(steps)
    for i, messages in enumerate(expected):
        t_ns = ORIGIN + ns(records[i]["t"])
        assert log_times[i] == t_ns
        for m, data in enumerate(messages):
            assert got[8 * i + m] == (channels[m], sequences[m] + i, t_ns, t_ns, data), (i, m)
    starts = [0] + [len(_HEADER.pack(5, 0, 0, 0, 0, 0)) + len(r[4]) for r in got]
    assert encoded.offsets.ravel().tolist() == np.cumsum(starts)[:-1].tolist()


def test_frames_are_written_as_the_per_message_encoder_writes_them():
    encoder = StepEncoder(SCENARIO, shadow_update=0.01, origin=ORIGIN)
    v2 = bytes([0xFD, 9, 0, 0, 7, 1, 1, 30, 0, 0]) + bytes(range(9)) + b"cc"
    frames = [
        (0.5, v2, "downlink", None, None, None, None),  # ids from the header
        (0.5, v2, "downlink", "ATTITUDE", 30, 1, 1),
        (0.6, bytes([0xFE, 2, 0, 255, 190, 0, 1, 2, 3, 4]), "uplink", None, None, None, None),
        (0.6, b"junk", "uplink", None, None, None, None),  # not a frame at all
        (7.25, bytes(300), "uplink", "X", 70000, 255, 190),  # a two-byte length
        (1.0 + 2.5e-9, v2, "uplink", None, 30, None, None),  # half a ns: to the even one
    ]
    encoded, log_times = encoder.encode_frames(frames, channel=4, sequence=11)
    got = records_of(encoded.data)
    for i, (t, data, direction, name, msg_id, system, component) in enumerate(frames):
        read = wire.mavlink_header(data)
        msg_id, system, component = (
            r if v is None else v for v, r in zip((msg_id, system, component), read, strict=True)
        )
        head = wire.mavlink_head(
            direction,
            name or wire.mavlink_name(msg_id),
            *(max(v, 0) for v in (msg_id, system, component)),
        )
        t_ns = ORIGIN + ns(t)
        stamp = wire.stamp_fields(t, wire.timestamp_body(t_ns))
        assert log_times[i] == t_ns
        assert got[i] == (4, 11 + i, t_ns, t_ns, wire.mavlink_frame(stamp, head, data))


@pytest.mark.parametrize("log_time", [0, 127, 128, 10**9 - 1, 10**9, 2**63 - 1])
def test_a_timestamp_is_protobuf_s_at_every_varint_length(log_time):
    layout = Layout([[Double("x"), Timestamp(0x0A)]], ("x",))
    encoded = encode_rows(
        layout,
        np.array([[-0.0]]),
        np.array([log_time], dtype=np.int64),
        np.array([2], dtype=np.int64),
        np.array([2**32 - 1], dtype=np.int64),
    )
    ts = wire.timestamp_body(log_time)
    assert records_of(encoded.data) == [
        (2, 2**32 - 1, log_time, log_time, struct.pack("<d", -0.0) + bytes([0x0A, len(ts)]) + ts)
    ]


def test_byte_strings_are_taken_in_order_from_their_pool():
    layout = Layout([[Bytes(1), b"|", Bytes(0)], [Bytes(0)]], ())
    rows = [b"a", b"bcd", b"", b"e", bytes(200), b""]
    encoded = encode_rows(
        layout,
        np.empty((3, 0)),  # three rows of no values
        np.arange(3, dtype=np.int64),
        np.array([1, 2], dtype=np.int64),
        np.array([0, 0], dtype=np.int64),
        strings=string_table(rows),
    )
    data = [r[4] for r in records_of(encoded.data)]
    assert data == [b"bcd|a", b"a", b"e|", b"", b"|" + bytes(200), bytes(200)]


def test_a_layout_refuses_what_is_not_a_segment():
    with pytest.raises(TypeError, match="not a layout segment"):
        Layout([[1.5]], ())


def test_arrays_of_the_wrong_size_are_refused_before_anything_is_written():
    layout = Layout([[Double("x"), Bytes(0)]], ("x",))
    good = dict(
        values=np.zeros((2, 1)),
        log_times=np.zeros(2, dtype=np.int64),
        channels=np.ones(1, dtype=np.int64),
        sequences=np.zeros(1, dtype=np.int64),
        strings=string_table([b"ab", b"", b"c", b""]),
    )
    encode_rows(layout, **good)
    bad = [
        ("values", np.zeros((2, 2)), "values must be"),
        ("log_times", np.zeros(3, dtype=np.int64), "one entry per row"),
        ("log_times", np.array([0, -1]), "negative"),
        ("channels", np.ones(2, dtype=np.int64), "channels and sequences"),
        ("strings", (b"abcd", good["strings"][1]), "add up"),
        ("strings", (b"ab", np.array([[3, -1], [0, 0]])), "must not be negative"),
    ]
    for name, value, message in bad:
        with pytest.raises(ValueError, match=message):
            encode_rows(layout, **(good | {name: value}))


@pytest.mark.parametrize("value", [None, "1.5"])
def test_a_step_value_that_is_not_a_number_is_refused(value):
    encoder = StepEncoder(SCENARIO, shadow_update=0.01, origin=ORIGIN)
    record = random_record(np.random.default_rng(1), 1) | {"energy": value}
    with pytest.raises(TypeError, match="must be numbers"):
        encoder.encode_steps(
            [queued_step(record, None, None, (60.0, 24.0, 1.0), 0.5)],
            tuple(range(8)),
            [0] * 8,
        )


def test_the_shadow_scene_is_redrawn_where_the_sun_has_moved_as_the_steps_come():
    """In batches of any size, at the steps where a step-by-step check redraws it."""
    rng = np.random.default_rng(3)
    suns = np.cumsum(rng.uniform(0.0, 0.006, (60, 2)), axis=0) + [0.5, 2.0]
    suns[17] = math.nan  # never "moved"
    suns[40:] -= 0.3  # a jump back
    expected, last = [], None
    for k, sun in enumerate(suns.tolist()):
        if last is None or scene.sun_moved(last, sun, 0.01):
            last = sun
            expected.append((ORIGIN + ns(k * 0.1), *sun))
    encoder = StepEncoder(SCENARIO, shadow_update=0.01, origin=ORIGIN)
    got, k = [], 0
    for size in (1, 7, 13, 29, 10):
        steps = []
        for _ in range(size):
            record = random_record(rng, k) | {"t": k * 0.1}
            record["sun_elevation"], record["sun_azimuth"] = suns[k]
            steps.append(queued_step(record, None, None, (60.0, 24.0, 1.0), 0.5))
            k += 1
        _, _, shadows = encoder.encode_steps(steps, tuple(range(8)), [0] * 8)
        got += [(t_ns, float(sun.elevation), float(sun.azimuth)) for t_ns, sun in shadows]
    assert k == len(suns)
    assert got == expected


@pytest.mark.parametrize("caster", [math.nan, math.inf, 1e300])
def test_a_shadow_caster_that_is_not_an_index_is_refused(caster):
    encoder = StepEncoder(SCENARIO, shadow_update=0.01, origin=ORIGIN)
    record = random_record(np.random.default_rng(1), 1) | {"shadow_caster": caster}
    with pytest.raises(ValueError, match="shadow_caster"):
        encoder.encode_steps(
            [queued_step(record, None, None, (60.0, 24.0, 1.0), 0.5)], tuple(range(8)), [0] * 8
        )


@pytest.mark.parametrize(
    ("t", "message"), [(math.nan, "finite"), (-math.inf, "finite"), (1e10, "2262"), (-2e9, "1970")]
)
def test_a_time_without_a_log_time_is_refused(t, message):
    encoder = StepEncoder(SCENARIO, shadow_update=0.01, origin=ORIGIN)
    record = random_record(np.random.default_rng(1), 1) | {"t": t}
    with pytest.raises(ValueError, match=message):
        encoder.encode_steps(
            [queued_step(record, None, None, (60.0, 24.0, 1.0), 0.5)], tuple(range(8)), [0] * 8
        )
    with pytest.raises(ValueError, match=message):
        encoder.encode_frames([(t, b"junk", "uplink", None, None, None, None)], 4, 0)


def test_a_queued_step_of_the_wrong_size_is_refused_before_its_fix_is_filled_in():
    """A step that lacks its fix has it filled in at the fix's columns: the size is checked
    first, so the error says what is wrong instead of an index out of range."""
    encoder = StepEncoder(SCENARIO, shadow_update=0.01, origin=ORIGIN)
    short = (STEP, (0.0,) * 5, (None, None, None))
    with pytest.raises(ValueError, match="numbers, not 5"):
        encoder.encode_steps([short], tuple(range(8)), [0] * 8)
