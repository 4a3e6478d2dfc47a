"""The SITL's MAVLink server: identity, parameters, missions, commands, faults."""

from __future__ import annotations

import math
import random
import socket
import struct
import time

import numpy as np
import pytest

from suav_sitl.cli import main
from suav_sitl.sitl.ground import GroundLink, LinkError
from suav_sitl.sitl.link import HOST, UdpLink
from suav_sitl.sitl.mav import CAPABILITIES, mavlink
from suav_sitl.sitl.mission import MissionItem, mission_from_plan
from suav_sitl.sitl.testing import LossyProxy, plan_from_banks, running_sitl, weaving_banks

MISSION = mavlink.MAV_MISSION_TYPE_MISSION


@pytest.fixture(scope="module")
def mission_items(scenario):
    plan = plan_from_banks(scenario, weaving_banks(scenario, 40.0, seed=5))
    return mission_from_plan(plan).wire_items()


@pytest.fixture()
def sitl(scenario):
    with running_sitl(scenario, speed=None) as server:
        yield server


@pytest.fixture()
def ground(sitl):
    with GroundLink(sitl.port) as link:
        link.connect(timeout=5.0)
        yield link


def _same(a: list[MissionItem], b: list[MissionItem]) -> bool:
    return len(a) == len(b) and all(x.same_as(y) for x, y in zip(a, b, strict=True))


def test_heartbeat_identity_and_autopilot_version(ground):
    beat = ground.heartbeat
    assert (beat.get_srcSystem(), beat.get_srcComponent()) == (1, 1)
    assert beat.type == mavlink.MAV_TYPE_FIXED_WING
    assert beat.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    for command, params in (
        (mavlink.MAV_CMD_REQUEST_MESSAGE, (mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,)),
        (mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, (1,)),
    ):
        ground.messages.pop("AUTOPILOT_VERSION", None)
        assert ground.command(command, *params) == mavlink.MAV_RESULT_ACCEPTED
        version = ground.messages["AUTOPILOT_VERSION"]  # it comes before the ACK
        wanted = (
            mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
            | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        )
        assert version.capabilities & wanted == wanted == CAPABILITIES


def test_commands_are_acknowledged(ground):
    accepted, denied = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED
    assert ground.command(mavlink.MAV_CMD_MISSION_START, 0, 0) == denied  # no mission yet
    assert ground.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 99) == denied  # no such mode
    assert ground.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 10) == accepted  # AUTO
    assert ground.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == 10, 3)
    assert ground.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == accepted
    beat = ground.wait_for(lambda m: m.get_type() == "HEARTBEAT", 3)
    assert beat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert ground.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0) == accepted
    assert ground.command(mavlink.MAV_CMD_NAV_TAKEOFF) == mavlink.MAV_RESULT_UNSUPPORTED
    assert ground.command(mavlink.MAV_CMD_GET_HOME_POSITION) == accepted
    home = ground.messages["HOME_POSITION"]
    assert home.latitude == round(39.93 * 1e7)
    # COMMAND_INT is handled like COMMAND_LONG.
    ground.send(
        mavlink.MAVLink_command_int_message(
            1, 1, 0, mavlink.MAV_CMD_DO_SET_MODE, 0, 0, 1, 15, 0, 0, 0, 0, 0
        )
    )
    ack = ground.wait_for(lambda m: m.get_type() == "COMMAND_ACK", 2.0)
    assert (ack.command, ack.result) == (mavlink.MAV_CMD_DO_SET_MODE, accepted)
    assert (ack.target_system, ack.target_component) == (ground.system, ground.component)


def test_parameters_list_read_and_set(ground, sitl):
    ground.send(mavlink.MAVLink_param_request_list_message(1, 1))
    values = {}
    while (m := ground.wait_for(lambda m: m.get_type() == "PARAM_VALUE", 1.0)) is not None:
        values[m.param_id] = m
        if len(values) == m.param_count:
            break
    assert set(values) == set(sitl.parameters.names()) >= {p.name for p in sitl.vehicle.params}
    assert values["LIM_ROLL_CD"].param_value == pytest.approx(6000.0)

    ground.send(mavlink.MAVLink_param_request_read_message(1, 1, b"WP_RADIUS", -1))
    read = ground.wait_for(lambda m: m.get_type() == "PARAM_VALUE", 2.0)
    assert read.param_id == "WP_RADIUS"
    ground.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 0))
    assert ground.wait_for(lambda m: m.get_type() == "PARAM_VALUE", 2.0).param_index == 0

    ground.send(mavlink.MAVLink_param_set_message(1, 1, b"WP_RADIUS", 12.5, 9))
    echo = ground.wait_for(lambda m: m.get_type() == "PARAM_VALUE", 2.0)
    assert (echo.param_id, echo.param_value) == ("WP_RADIUS", 12.5)
    assert sitl.vehicle.params["WP_RADIUS"] == 12.5
    ground.send(mavlink.MAVLink_param_set_message(1, 1, b"WP_RADIUS", -4.0, 9))
    echo = ground.wait_for(lambda m: m.get_type() == "PARAM_VALUE", 2.0)
    assert echo.param_value == 12.5  # refused: the unchanged value comes back


def test_mission_upload_download_clear_and_current(ground, sitl, mission_items):
    assert ground.upload_mission(mission_items) == 0
    assert _same(ground.download_mission(), mission_items)
    ground.send(mavlink.MAVLink_mission_set_current_message(1, 1, 3))
    current = ground.wait_for(lambda m: m.get_type() == "MISSION_CURRENT" and m.seq == 3, 2.0)
    assert current is not None and current.total == len(mission_items)
    ground.clear_mission()
    assert ground.download_mission() == []
    assert sitl.vehicle.mission == ()


def test_legacy_mission_item_upload_is_converted(ground, mission_items):
    """MISSION_ITEM (float degrees) in, MISSION_ITEM_INT (degrees * 1e7) out."""
    link = ground
    items = mission_items[:4]
    link.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), MISSION))
    for item in items:
        request = link.wait_for(lambda m: m.get_type() == "MISSION_REQUEST_INT", 2.0)
        assert request.seq == item.seq
        link.send(
            mavlink.MAVLink_mission_item_message(
                1, 1, item.seq, item.frame, item.command, item.current, item.autocontinue,
                item.param1, item.param2, item.param3, item.param4,
                item.x * 1e-7, item.y * 1e-7, item.z, MISSION,
            )
        )  # fmt: skip
    ack = link.wait_for(lambda m: m.get_type() == "MISSION_ACK", 2.0)
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED
    back = link.download_mission()
    assert len(back) == len(items)
    for a, b in zip(back, items, strict=True):
        # MISSION_ITEM carries float32 degrees: good to half a float32 step.
        step_x = np.spacing(np.float32(b.x * 1e-7)) * 1e7
        step_y = np.spacing(np.float32(b.y * 1e-7)) * 1e7
        assert abs(a.x - b.x) <= step_x / 2 + 1 and abs(a.y - b.y) <= step_y / 2 + 1


def test_out_of_order_items_are_re_requested_and_bad_items_rejected(ground, sitl, mission_items):
    ground.upload_mission(mission_items)
    before = sitl.vehicle.mission
    new = mission_items[:3]
    ground.send(mavlink.MAVLink_mission_count_message(1, 1, len(new), MISSION))
    assert ground.wait_for(lambda m: m.get_type() == "MISSION_REQUEST_INT", 2.0).seq == 0
    ground.send(new[2].to_message(1, 1))  # out of order: dropped, item 0 asked again
    assert ground.wait_for(lambda m: m.get_type() == "MISSION_REQUEST_INT", 2.0).seq == 0
    bad = MissionItem(**{**new[0].__dict__, "x": 2_000_000_000})  # latitude 200 deg
    ground.send(bad.to_message(1, 1))
    ack = ground.wait_for(lambda m: m.get_type() == "MISSION_ACK", 2.0)
    assert ack.type == mavlink.MAV_MISSION_INVALID_PARAM5_X
    assert sitl.vehicle.mission == before  # the old mission stays


def test_stalled_upload_times_out_with_retries_and_keeps_the_old_mission(
    ground, sitl, mission_items
):
    ground.upload_mission(mission_items)
    before = sitl.vehicle.mission
    ground.send(mavlink.MAVLink_mission_count_message(1, 1, 5, MISSION))
    requests, ack = 0, None
    while ack is None:
        message = ground.wait_for(
            lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK"), 3.0
        )
        assert message is not None
        if message.get_type() == "MISSION_ACK":
            ack = message
        else:
            requests += 1
    assert requests == 6  # the first request and five re-requests
    assert ack.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert sitl.vehicle.mission == before


def test_messages_for_other_systems_are_ignored(ground, sitl):
    ground.send(mavlink.MAVLink_mission_count_message(7, 1, 3, MISSION))
    ground.send(mavlink.MAVLink_command_long_message(1, 42, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert (
        ground.wait_for(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "COMMAND_ACK"), 0.6)
        is None
    )
    assert not sitl.vehicle.armed


def _frame(link: UdpLink, message) -> bytes:
    return link.pack(message)


def _garbage(rng: random.Random, link: UdpLink, items) -> list[bytes]:
    """Thousands of hostile datagrams of many kinds."""
    good = [
        _frame(link, mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)),
        _frame(link, items[1].to_message(1, 1)),
        _frame(link, mavlink.MAVLink_mission_count_message(1, 1, 2, MISSION)),
        _frame(link, mavlink.MAVLink_param_set_message(1, 1, b"WP_RADIUS", 3.0, 9)),
        _frame(link, mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)),
    ]
    out = []
    for i in range(3000):
        kind = i % 6
        base = bytearray(rng.choice(good))
        if kind == 0:  # random bytes, some starting with the MAVLink 2 magic
            data = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 280)))
            out.append(b"\xfd" + data if rng.random() < 0.5 else data)
        elif kind == 1:  # truncated frames
            out.append(bytes(base[: rng.randint(1, len(base) - 1)]))
        elif kind == 2:  # bad checksum
            base[-1] ^= 0xFF
            out.append(bytes(base))
        elif kind == 3:  # a payload byte flipped (bad CRC again, differently)
            base[10 + rng.randrange(max(len(base) - 12, 1))] ^= 1 << rng.randrange(8)
            out.append(bytes(base))
        elif kind == 4:  # unknown message ids (the checksum cannot be right either)
            base[7:10] = rng.randint(60000, 2**24 - 1).to_bytes(3, "little")
            out.append(bytes(base))
        else:  # well-formed, but for other systems or components
            message = rng.choice(
                [
                    mavlink.MAVLink_mission_count_message(9, 1, 4, MISSION),
                    mavlink.MAVLink_mission_clear_all_message(1, 77, MISSION),
                    mavlink.MAVLink_command_long_message(3, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                    mavlink.MAVLink_param_set_message(2, 1, b"WP_RADIUS", 99.0, 9),
                ]
            )
            out.append(_frame(link, message))
    # A flood of valid, harmless requests.
    out += [_frame(link, mavlink.MAVLink_mission_request_list_message(1, 1, MISSION))] * 300
    out += [_frame(link, mavlink.MAVLink_param_request_list_message(1, 1))] * 100
    rng.shuffle(out)
    return out


def test_fuzz_never_stops_the_vehicle_nor_corrupts_its_mission(sitl, mission_items):
    rng = random.Random(1234)
    with GroundLink(sitl.port) as ground, UdpLink.client(sitl.port, 200, 1) as attacker:
        ground.connect(timeout=5.0)
        ground.upload_mission(mission_items)
        radius = sitl.vehicle.params["WP_RADIUS"]
        datagrams = _garbage(rng, attacker, mission_items)
        counters = sitl.link.counters
        start = counters.datagrams_in
        for k, data in enumerate(datagrams):
            attacker.send_frame(data, (HOST, sitl.port))
            if k % 100 == 99:  # let the vehicle keep up, so it reads them all
                for _ in range(200):
                    ground.pump(0.0)
                    attacker.receive(0.0)
                    if counters.datagrams_in - start >= k + 1 - 20:
                        break
                    time.sleep(0.002)
        ground.idle(0.3)
        assert counters.datagrams_in - start >= len(datagrams) - 50
        counters = sitl.link.counters
        assert counters.bad_frames > 1000 and counters.unknown_ids > 100
        assert sitl._thread.is_alive()
        assert not sitl.vehicle.armed  # the armed-looking frames had bad CRCs or targets
        assert sitl.vehicle.params["WP_RADIUS"] == radius
        # The attacker's half-started upload (it never answers) may still hold the vehicle;
        # it times out, then the mission is intact and a new one goes up and down.
        ground.idle(2.0)
        assert _same(ground.download_mission(), mission_items)
        fresh = mission_items[:6]
        ground.upload_mission(fresh)
        assert _same(ground.download_mission(), fresh)
        assert ground.wait_for(lambda m: m.get_type() == "HEARTBEAT", 2.0) is not None


def test_upload_through_a_lossy_link_completes_by_retries(sitl, scenario):
    # Which datagrams the seeded proxy drops depends on how telemetry interleaves with the
    # upload; with 2n + 2 mission datagrams at 30 % loss, the chance that none of them is
    # dropped (and no retry is needed) is 0.7^(2n + 2), below 1e-9 for n = 30.
    plan = plan_from_banks(scenario, weaving_banks(scenario, 60.0, seed=5))
    items = mission_from_plan(plan).wire_items()[:30]
    assert len(items) == 30
    with LossyProxy(sitl.port, drop=0.3, seed=7) as proxy, GroundLink(proxy.port) as ground:
        ground.connect(timeout=5.0)
        requests_before = sitl.link.counters.messages_out
        resent = ground.upload_mission(items)
        assert proxy.dropped > 0
        # Retries happened: the ground resent, or the vehicle re-requested items.
        requests = sitl.link.counters.messages_out - requests_before
        assert resent > 0 or requests > len(items) + 1
        assert _same(list(sitl.vehicle.mission), items)


def test_a_busy_port_is_one_line_and_exit_status_2(capsys):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind((HOST, 0))
        port = holder.getsockname()[1]
        assert main(["sitl", "--port", str(port), "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{port}" in err[0] and "in use" in err[0]


def test_a_garbage_frame_does_not_swallow_the_next_datagram(sitl):
    """Each datagram is parsed alone: a dangling frame start cannot eat the next frame."""
    with UdpLink.client(sitl.port, 250, 190) as client:
        client.send_frame(b"\xfd\x40\x00\x00", (HOST, sitl.port))  # a header promising 64 B
        client.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 1))
        reply = None
        for _ in range(40):
            for message, _ in client.receive(0.05):
                if message.get_type() == "PARAM_VALUE":
                    reply = message
            if reply:
                break
        assert reply is not None and reply.param_index == 1


def test_link_error_when_nobody_answers():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind((HOST, 0))
        with GroundLink(silent.getsockname()[1]) as ground, pytest.raises(LinkError):
            ground.connect(timeout=0.3)


def test_unpacked_record_layout():
    """The exact-record TUNNEL payload fits MAVLink's 128 bytes."""
    from suav_sitl.flight_record import TUNNEL_STRUCT, pack_tunnel, unpack_tunnel

    record = {name: float(i) for i, name in enumerate(["x", "y", "z", "heading", "bank"])}
    record.update(
        sun_elevation=0.7, sun_azimuth=3.1, cos_incidence=0.5, beam=600.0, diffuse=80.0,
        reflected=5.0, p_in=70.0, p_out=60.0, energy=-12.5, shadow=True, shadow_caster=4,
    )  # fmt: skip
    payload = pack_tunnel(17, record, 0.25)
    assert len(payload) == 128 and TUNNEL_STRUCT.size <= 128
    back, command = unpack_tunnel(payload, 0.1)
    assert back["t"] == 17 * 0.1 and command == 0.25
    assert all(back[k] == record[k] for k in record)
    assert struct.calcsize("<i") == 4


def test_realtime_roll_commands_wait_for_their_step(scenario):
    """A command stamped with a later step time is flown from that step, not on arrival."""
    from suav_sitl.sitl.link import free_udp_port
    from suav_sitl.sitl.server import SitlServer

    with SitlServer(scenario, free_udp_port(), speed=1.0) as server:  # not serving: we drive it
        server._set_mode(15)
        server._arm(True)
        server._roll(0.1, 0)  # due now
        server._roll(0.3, 200)  # step 2 (t = 0.2 s)
        server._roll(-0.2, 400)  # step 4
        server._roll(0.5, 99_000)  # another clock: at once
        assert server.vehicle.roll_command == 0.5
        banks = []
        for _ in range(6):
            server._step()
            banks.append(server.vehicle.record["bank"])
    assert banks == pytest.approx([0.5, 0.5, 0.3, 0.3, -0.2, -0.2], abs=1e-9)


@pytest.mark.parametrize("flier_due", [("TUNNEL",), ("TUNNEL", "ATTITUDE")])
def test_a_lockstep_link_gets_its_records_before_the_whole_set_is_built(scenario, flier_due):
    """A lockstep ground link, due its exact records (and little else) at most steps, gets
    them as soon as they are packed, before the whole set is built for an ``--out`` ground
    station that watches (which ``targets()`` lists first). Every message is packed, and
    numbered, once and in the set's order, so each peer sees its sequence numbers rise."""
    from suav_sitl.sitl.link import free_udp_port
    from suav_sitl.sitl.server import SitlServer
    from suav_sitl.sitl.telemetry import TELEMETRY_IDS

    watcher, flier = ("127.0.0.1", 50001), ("127.0.0.1", 50002)
    due = {getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in flier_due}
    with SitlServer(scenario, free_udp_port(), speed=None, outs=(watcher,)) as server:
        server.out.hear(flier)
        assert server.out.targets() == [watcher, flier]
        for msg_id in TELEMETRY_IDS - due:
            server.telemetry.rates.set(flier, msg_id, math.inf)
        sent = []
        server.link.send_frame = lambda frame, address: sent.append((address, frame))
        server.telemetry.send(None, 10.0)
    parser = mavlink.MAVLink(None)
    frames = {watcher: [], flier: []}  # (message id, sequence, frame) as each peer got them
    for address, datagram in sent:
        messages = parser.parse_buffer(datagram) or []
        frames[address] += [(m.get_msgId(), m.get_seq(), bytes(m.get_msgbuf())) for m in messages]
    assert sent[0][0] == flier
    assert len(frames[watcher]) > 10
    assert frames[flier] == [frame for frame in frames[watcher] if frame[0] in due]
    for address, got in frames.items():
        steps = [(b[1] - a[1]) % 256 for a, b in zip(got, got[1:], strict=False)]
        assert all(step == 1 for step in steps) if address == watcher else all(steps), steps


def test_the_vehicle_alone_ends_with_its_status_and_its_output(tmp_path):
    """``python -m suav_sitl.sitl`` ends without the interpreter's teardown (``exit_now``):
    its exit status and everything it printed, to a pipe, are still there."""
    import subprocess
    import sys

    from suav_sitl.sitl.link import free_udp_port

    command = [sys.executable, "-m", "suav_sitl.sitl", "--duration", "0.2", "--out", "none"]
    ran = subprocess.run(
        [*command, "--port", str(free_udp_port())], capture_output=True, text=True, timeout=120
    )
    assert ran.returncode == 0, ran.stderr
    assert ran.stdout.startswith("sitl: ") and "on udp 127.0.0.1:" in ran.stdout
    bad = subprocess.run(
        [*command, "--scenario", str(tmp_path / "missing.toml")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and "missing.toml" in bad.stderr.splitlines()[-1]
