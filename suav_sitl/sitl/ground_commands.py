"""The ground link's command client: COMMAND_LONG with retries, modes, arming, roll."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from suav_sitl.sitl.link import LinkError
from suav_sitl.sitl.mav import (
    MODE_NUMBERS,
    ROLL_TYPE_MASK,
    VEHICLE_COMPONENT,
    VEHICLE_SYSTEM,
    mavlink,
    roll_quaternion,
)

if TYPE_CHECKING:
    from suav_sitl.sitl.ground import GroundLink

COMMAND_TIMEOUT = 1.0  # [s] per COMMAND_LONG attempt
COMMAND_RETRIES = 3
INTERVAL_TIMEOUT = 0.2  # [s] per SET_MESSAGE_INTERVAL attempt (best effort, see set_intervals)


def command(
    link: GroundLink,
    command: int,
    *params: float,
    timeout: float = COMMAND_TIMEOUT,
    attempts: int = COMMAND_RETRIES,
) -> int:
    """Send COMMAND_LONG up to ``attempts`` times, each waiting ``timeout`` [s], and return
    the COMMAND_ACK result. As MAVLink specifies, the first transmission has confirmation 0
    and each retransmission one more (up to 255). Raises :class:`LinkError` when no
    acknowledgement comes."""
    values = [float(p) for p in params] + [0.0] * (7 - len(params))
    for attempt in range(attempts):
        confirmation = min(attempt, 255)
        link.send(
            mavlink.MAVLink_command_long_message(
                VEHICLE_SYSTEM, VEHICLE_COMPONENT, command, confirmation, *values
            )
        )
        ack = link.wait_for(_acknowledges(command), timeout)
        if ack is not None:
            return int(ack.result)
    raise LinkError(f"the vehicle did not acknowledge {enum_name('MAV_CMD', command)}")


def set_intervals(link: GroundLink, intervals_us: Mapping[int, int], attempts: int = 3) -> int:
    """SET_MESSAGE_INTERVAL of each message id to its interval [us] (0: the vehicle's
    default), each sent up to ``attempts`` times until acknowledged; returns how many were
    acknowledged as accepted. Best effort: a vehicle that did not take a rate keeps sending
    that message at its default rate, which costs only bandwidth."""
    accepted = 0
    for msg_id, interval_us in intervals_us.items():
        for confirmation in range(attempts):
            link.send(
                mavlink.MAVLink_command_long_message(
                    VEHICLE_SYSTEM,
                    VEHICLE_COMPONENT,
                    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                    confirmation,
                    msg_id,
                    interval_us,
                    0,
                    0,
                    0,
                    0,
                    0,
                )
            )
            ack = link.wait_for(
                _acknowledges(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL), INTERVAL_TIMEOUT
            )
            if ack is not None:
                accepted += int(ack.result) == mavlink.MAV_RESULT_ACCEPTED
                break
    return accepted


def _acknowledges(command: int):
    """A match for ``link.wait_for``: the COMMAND_ACK of ``command``."""
    return lambda m: m.get_type() == "COMMAND_ACK" and m.command == command


def require(link: GroundLink, command_id: int, *params: float, what: str) -> None:
    """Send a command that must be accepted; raises :class:`LinkError` saying ``what``."""
    result = link.command(command_id, *params)
    if result != mavlink.MAV_RESULT_ACCEPTED:
        raise LinkError(f"the vehicle refused to {what} ({enum_name('MAV_RESULT', result)})")


def set_mode(link: GroundLink, mode: str) -> None:
    """Switch to ``mode`` ("MANUAL", "AUTO" or "GUIDED")."""
    require(
        link,
        mavlink.MAV_CMD_DO_SET_MODE,
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        MODE_NUMBERS[mode],
        what=f"switch to {mode}",
    )


def arm(link: GroundLink, armed: bool) -> None:
    """Arm (True) or disarm the vehicle."""
    require(link, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1 if armed else 0, what=_ARMING[armed])


_ARMING = {True: "arm", False: "disarm"}


def roll_message(bank: float, time_boot_ms: int):
    """SET_ATTITUDE_TARGET with the roll ``bank`` [rad] (rates and throttle ignored)."""
    return mavlink.MAVLink_set_attitude_target_message(
        int(time_boot_ms) & 0xFFFFFFFF,
        VEHICLE_SYSTEM,
        VEHICLE_COMPONENT,
        ROLL_TYPE_MASK,
        roll_quaternion(bank),
        0.0,
        0.0,
        0.0,
        0.0,
    )


def enum_name(enum: str, value: int) -> str:
    """The name of ``value`` in the MAVLink enum ``enum`` (the number if it has none)."""
    entry = mavlink.enums[enum].get(value)
    return entry.name if entry is not None else str(value)
