"""The MAVLink link at 30 % datagram loss in both directions: a lockstep flight and a
mission upload complete, by the link's retries (the loss comes from a seeded relay)."""

from __future__ import annotations

import pytest

from suav_sitl.sitl.ground import GroundLink
from suav_sitl.sitl.mav import MODE_GUIDED, mavlink
from suav_sitl.sitl.mission import mission_from_plan
from suav_sitl.sitl.testing import LossyProxy, plan_from_banks, running_sitl, weaving_banks

LOSS = 0.3


@pytest.fixture(scope="module")
def plan(scenario):
    return plan_from_banks(scenario, weaving_banks(scenario, 5.0, seed=3))


def test_a_mission_upload_completes_at_30_percent_loss(scenario, plan):
    items = mission_from_plan(plan).wire_items()
    with running_sitl(scenario, speed=None) as sitl:
        with LossyProxy(sitl.port, drop=LOSS, seed=11) as proxy, GroundLink(proxy.port) as link:
            link.connect(timeout=10.0)
            link.upload_mission(items)
            assert proxy.dropped > 0
        mission = list(sitl.vehicle.mission)
    assert len(mission) == len(items)
    assert all(a.same_as(b) for a, b in zip(mission, items, strict=True))


def test_a_lockstep_flight_completes_at_30_percent_loss(scenario, plan):
    with (
        running_sitl(scenario, speed=None) as sitl,
        LossyProxy(sitl.port, drop=LOSS, seed=12) as proxy,
        GroundLink(proxy.port) as link,
    ):
        link.connect(timeout=10.0)
        result = link.fly(plan, None, guidance="open-loop")
        assert proxy.dropped > 100
    assert result.steps_sent == len(plan.t)
    assert result.repeats > 0
    # Every step is the vehicle's exact record of that step: the flight is the lossless one.
    with running_sitl(scenario, speed=None) as sitl, GroundLink(sitl.port) as link:
        link.connect(timeout=10.0)
        clean = link.fly(plan, None, guidance="open-loop")
    assert result.flown.energy_final == clean.flown.energy_final
    # A record whose exact TUNNEL copy was lost may stand in from the float32 telemetry, so
    # the deviation from the plan agrees to float32, not to the bit.
    assert result.max_deviation == pytest.approx(clean.max_deviation, abs=1e-5)


class _Commands:
    """The ground link's COMMAND_LONGs sent and COMMAND_ACKs received, in order."""

    def __init__(self):
        self.sent: list[tuple[int, int]] = []  # (command, confirmation)
        self.acks: list[tuple[int, int]] = []  # (command, result)

    def on_mavlink(self, event) -> None:
        message = event.message
        if event.direction == "tx" and event.name == "COMMAND_LONG":
            self.sent.append((int(message.command), int(message.confirmation)))
        elif event.direction == "rx" and event.name == "COMMAND_ACK":
            self.acks.append((int(message.command), int(message.result)))


class _FirstSetModesLost:
    """Drops the first ``count`` DO_SET_MODE commands to the vehicle, so that the mode change
    needs its retries whatever the random loss does."""

    def __init__(self, count: int):
        self.left = count
        self.parser = mavlink.MAVLink(None)

    def __call__(self, data: bytes, upstream: bool) -> bool:
        if not upstream or self.left == 0:
            return False
        for message in self.parser.parse_buffer(data) or []:
            if message.get_type() == "COMMAND_LONG" and message.command == SET_MODE:
                self.left -= 1
                return True
        return False


SET_MODE = mavlink.MAV_CMD_DO_SET_MODE


def test_a_realtime_flight_at_4x_completes_at_30_percent_loss(scenario):
    plan = plan_from_banks(scenario, weaving_banks(scenario, 4.0, seed=5))
    commands = _Commands()
    lost = _FirstSetModesLost(1)
    with (
        running_sitl(scenario, speed=4.0) as sitl,
        LossyProxy(sitl.port, drop=LOSS, seed=21, also_drop=lost) as proxy,
        GroundLink(proxy.port) as link,
    ):
        link.connect(timeout=10.0)
        link.add_observer(commands)
        result = link.fly(plan, 4.0, upload=False, guidance="open-loop")
        assert proxy.dropped > 20
        steps, mode, armed = sitl.steps, sitl.vehicle.mode, sitl.vehicle.armed
    # The mode change was acknowledged as accepted after its retries, each resend with its
    # confirmation one higher (MAVLink's COMMAND_LONG.confirmation).
    assert lost.left == 0
    assert (SET_MODE, mavlink.MAV_RESULT_ACCEPTED) in commands.acks
    confirmations = [c for command, c in commands.sent if command == SET_MODE]
    assert len(confirmations) >= 2 and confirmations == list(range(len(confirmations)))
    assert mode == MODE_GUIDED
    # The flight completed: every roll command sent, the vehicle flew the plan's steps and
    # was disarmed, and records came back up to the plan's end.
    assert result.steps_sent == len(plan.t)
    assert steps >= len(plan.t) - 1 and not armed
    assert result.states[-1].t >= plan.t[-1] - 1.0
