"""The SITL vehicle's commands, modes and roll commands.

- Commands (COMMAND_LONG and COMMAND_INT, each answered with COMMAND_ACK): arm/disarm,
  DO_SET_MODE (and the SET_MODE message; MAVProxy's ``mode GUIDED`` sends DO_SET_MODE with
  the custom mode), NAV_RETURN_TO_LAUNCH (RTL) and NAV_LOITER_UNLIM (LOITER) as ArduPlane
  takes them outside a mission, MISSION_START, DO_SET_MISSION_CURRENT, REQUEST_MESSAGE,
  REQUEST_AUTOPILOT_CAPABILITIES (and AUTOPILOT_VERSION_REQUEST), GET_HOME_POSITION,
  SET_MESSAGE_INTERVAL and GET_MESSAGE_INTERVAL (and the older REQUEST_DATA_STREAM message).
- Watch-only ground stations (:meth:`suav_sitl.sitl.peers.Peers.may_command`): what they
  send to change the vehicle is refused (:meth:`Commands.refuse`).
- Roll commands: SET_ATTITUDE_TARGET (roll from the quaternion, unless the type mask ignores
  the attitude). In lockstep each new one flies a step and the telemetry of that step (what
  each peer's rates make due) goes out before the next message is read; a repeat only
  repeats the telemetry (see :mod:`suav_sitl.sitl.clock`).
"""

from __future__ import annotations

import math
import time

from suav_sitl.sitl.clock import Clock
from suav_sitl.sitl.link import Address
from suav_sitl.sitl.mav import (
    MODE_AUTO,
    MODE_GUIDED,
    MODE_LOITER,
    MODE_MANUAL,
    MODE_NAMES,
    MODE_RTL,
    mavlink,
    quaternion_roll,
)
from suav_sitl.sitl.mission_protocol import MissionProtocol
from suav_sitl.sitl.peers import Peers
from suav_sitl.sitl.telemetry import TELEMETRY_IDS, TELEMETRY_PERIOD, Telemetry
from suav_sitl.sitl.vehicle import Vehicle

_ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
_DENIED = mavlink.MAV_RESULT_DENIED
_UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED

#: Commands that only read; every other command changes the vehicle.
READING_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_REQUEST_MESSAGE,
        mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
        mavlink.MAV_CMD_GET_HOME_POSITION,
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
        mavlink.MAV_CMD_GET_MESSAGE_INTERVAL,
    }
)
#: Messages that change the vehicle (besides the commands not in READING_COMMANDS).
CHANGING_MESSAGES = frozenset(
    {
        "SET_MODE",
        "SET_ATTITUDE_TARGET",
        "PARAM_SET",
        "MISSION_COUNT",
        "MISSION_ITEM",
        "MISSION_ITEM_INT",
        "MISSION_CLEAR_ALL",
        "MISSION_SET_CURRENT",
        "MISSION_WRITE_PARTIAL_LIST",
    }
)
#: Commands that switch to a mode, as ArduPlane takes them outside a mission.
_MODE_COMMANDS = {
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: MODE_RTL,
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: MODE_LOITER,
}


def changes_vehicle(message) -> bool:
    """True when ``message`` would change the vehicle (refused from a watch-only peer)."""
    kind = message.get_type()
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        return int(message.command) not in READING_COMMANDS
    return kind in CHANGING_MESSAGES


class Commands:
    """Arms, switches modes, starts the mission and takes roll commands."""

    def __init__(
        self,
        vehicle: Vehicle,
        clock: Clock,
        peers: Peers,
        telemetry: Telemetry,
        missions: MissionProtocol,
    ):
        self.vehicle = vehicle
        self.clock = clock
        self.peers = peers
        self.telemetry = telemetry
        self.missions = missions
        self.handlers = {
            "COMMAND_LONG": self.on_command,
            "COMMAND_INT": self.on_command,
            "SET_MODE": self.on_set_mode,
            "SET_ATTITUDE_TARGET": self.on_set_attitude_target,
            "AUTOPILOT_VERSION_REQUEST": lambda m, a: telemetry.send_autopilot_version(a),
            "REQUEST_DATA_STREAM": self.on_request_data_stream,
        }

    def on_command(self, message, address: Address) -> None:
        command = int(message.command)
        p1, p2 = float(message.param1), float(message.param2)
        cmd = mavlink
        if command == cmd.MAV_CMD_COMPONENT_ARM_DISARM:
            result = self.arm(p1 >= 0.5) if math.isfinite(p1) else _DENIED
        elif command == cmd.MAV_CMD_DO_SET_MODE:
            result = self._set_mode_flags(p1, p2)
        elif command in _MODE_COMMANDS:
            result = self.set_mode(_MODE_COMMANDS[command])
        elif command == cmd.MAV_CMD_MISSION_START:
            result = self._mission_start(p1)
        elif command == cmd.MAV_CMD_DO_SET_MISSION_CURRENT:
            result = (
                _ACCEPTED if math.isfinite(p1) and self.missions.set_current(int(p1)) else _DENIED
            )
        elif command == cmd.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self.telemetry.send_autopilot_version(address)
            result = _ACCEPTED
        elif command == cmd.MAV_CMD_GET_HOME_POSITION:
            self.peers.send(self.telemetry.home_position(), address)
            result = _ACCEPTED
        elif command == cmd.MAV_CMD_REQUEST_MESSAGE:
            result = self._request_message(p1, address)
        elif command == cmd.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_message_interval(p1, p2, address)
        elif command == cmd.MAV_CMD_GET_MESSAGE_INTERVAL:
            result = self._get_message_interval(p1, address)
        else:
            result = _UNSUPPORTED
        self._ack(command, result, message, address)

    def _ack(self, command: int, result: int, message, address: Address) -> None:
        self.peers.send(
            mavlink.MAVLink_command_ack_message(
                command, result, 0, 0, message.get_srcSystem(), message.get_srcComponent()
            ),
            address,
        )

    def _request_message(self, msg_id: float, address: Address) -> int:
        if not math.isfinite(msg_id):
            return _DENIED
        msg_id = int(msg_id)
        send = self.peers.send
        if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self.telemetry.send_autopilot_version(address)
        elif msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            send(self.telemetry.heartbeat(), address)
        elif msg_id == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
            send(self.telemetry.home_position(), address)
        elif msg_id == mavlink.MAVLINK_MSG_ID_MISSION_CURRENT:
            send(self.missions.current_message(), address)
        else:
            wanted = [m for m in self.telemetry.messages() if m.get_msgId() == msg_id]
            if not wanted:
                return _UNSUPPORTED
            for message in wanted:
                send(message, address)
        return _ACCEPTED

    # -- rates ---------------------------------------------------------------------------
    def _set_message_interval(self, msg_id: float, interval_us: float, address: Address) -> int:
        """SET_MESSAGE_INTERVAL: -1 stops, 0 restores the default, else the interval [us]."""
        if not (math.isfinite(msg_id) and math.isfinite(interval_us)):
            return _DENIED
        if int(msg_id) not in TELEMETRY_IDS:
            return _UNSUPPORTED
        if interval_us < 0:
            interval = math.inf
        else:
            interval = None if interval_us == 0 else interval_us * 1e-6
        self.telemetry.rates.set(address, int(msg_id), interval)
        return _ACCEPTED

    def _get_message_interval(self, msg_id: float, address: Address) -> int:
        if not math.isfinite(msg_id) or int(msg_id) not in TELEMETRY_IDS:
            return _UNSUPPORTED
        interval = self.telemetry.rates.interval(address, int(msg_id))
        if interval is None:
            interval = TELEMETRY_PERIOD
        interval_us = -1 if interval == math.inf else round(interval * 1e6)
        self.peers.send(mavlink.MAVLink_message_interval_message(int(msg_id), interval_us), address)
        return _ACCEPTED

    def on_request_data_stream(self, message, address: Address) -> None:
        """REQUEST_DATA_STREAM (no answer, as ArduPilot gives none)."""
        self.telemetry.rates.set_stream(
            address,
            int(message.req_stream_id),
            float(message.req_message_rate),
            bool(message.start_stop),
        )

    # -- watch-only ground stations ------------------------------------------------------
    def refuse(self, message, address: Address) -> None:
        """Answer a watch-only ground station's attempt to change the vehicle: a denied
        COMMAND_ACK or MISSION_ACK, the unchanged parameter, or nothing (a roll command)."""
        kind = message.get_type()
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._ack(int(message.command), _DENIED, message, address)
        elif kind == "SET_MODE":
            self._ack(mavlink.MAVLINK_MSG_ID_SET_MODE, _DENIED, message, address)
        elif kind.startswith("MISSION_"):
            mission_type = getattr(message, "mission_type", mavlink.MAV_MISSION_TYPE_MISSION)
            ack = mavlink.MAVLink_mission_ack_message(
                message.get_srcSystem(),
                message.get_srcComponent(),
                mavlink.MAV_MISSION_DENIED,
                mission_type,
            )
            self.peers.send(ack, address)

    # -- arming and modes ------------------------------------------------------------------
    def arm(self, arm: bool) -> int:
        """Arm (True) or disarm; a MAV_RESULT."""
        vehicle = self.vehicle
        if arm == vehicle.armed:
            return _ACCEPTED
        now = time.monotonic()
        vehicle.armed = arm
        self.clock.clear_schedule()
        if arm:
            self.clock.start(now)
            vehicle.failsafe = False
            vehicle.preview()
            text = f"armed in {MODE_NAMES[vehicle.mode]}"
            self.peers.statustext(mavlink.MAV_SEVERITY_INFO, text)
        else:
            self.peers.statustext(mavlink.MAV_SEVERITY_INFO, "disarmed")
        self.peers.broadcast(self.telemetry.heartbeat())
        return _ACCEPTED

    def set_mode(self, mode: int) -> int:
        """Switch to custom mode ``mode`` (ArduPlane's numbers: MANUAL 0, AUTO 10, RTL 11,
        LOITER 12, GUIDED 15); a MAV_RESULT."""
        vehicle = self.vehicle
        if mode not in MODE_NAMES:
            return _DENIED
        if mode != vehicle.mode:
            vehicle.enter_mode(mode)
            vehicle.failsafe = False
            self.clock.heard_roll(time.monotonic())
            if not vehicle.armed:
                vehicle.preview()
            self.peers.say(f"mode {MODE_NAMES[mode]}")
            self.peers.broadcast(self.telemetry.heartbeat())
        return _ACCEPTED

    def _set_mode_flags(self, base_mode: float, custom_mode: float) -> int:
        if not (math.isfinite(base_mode) and math.isfinite(custom_mode)):
            return _DENIED
        base = int(base_mode)
        if base & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return self.set_mode(int(custom_mode))
        if base & mavlink.MAV_MODE_FLAG_AUTO_ENABLED:
            return self.set_mode(MODE_AUTO)
        if base & mavlink.MAV_MODE_FLAG_GUIDED_ENABLED:
            return self.set_mode(MODE_GUIDED)
        if base & mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED:
            return self.set_mode(MODE_MANUAL)
        return _DENIED

    def on_set_mode(self, message, address: Address) -> None:
        result = self._set_mode_flags(float(message.base_mode), float(message.custom_mode))
        self._ack(mavlink.MAVLINK_MSG_ID_SET_MODE, result, message, address)

    def _mission_start(self, first: float) -> int:
        vehicle = self.vehicle
        if not vehicle.mission:
            return _DENIED
        seq = int(first) if math.isfinite(first) and 0 <= first < len(vehicle.mission) else 0
        vehicle.set_current(seq)
        self.set_mode(MODE_AUTO)
        self.peers.broadcast(self.missions.current_message())
        return _ACCEPTED

    # -- roll ------------------------------------------------------------------------------
    def on_set_attitude_target(self, message, address: Address) -> None:
        vehicle, clock = self.vehicle, self.clock
        now = time.monotonic()
        if not message.type_mask & mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
            roll = quaternion_roll(message.q)
            if math.isfinite(roll):
                clock.roll(roll, int(message.time_boot_ms))
        clock.heard_roll(now)
        resumed = vehicle.failsafe or (clock.lockstep and clock.free_running)
        if resumed and vehicle.armed:
            vehicle.failsafe = False
            if clock.lockstep:
                clock.free_running = False
            self.peers.statustext(mavlink.MAV_SEVERITY_INFO, "roll commands resumed")
        if not clock.lockstep:
            return
        source = (message.get_srcSystem(), message.get_srcComponent())
        if clock.tick(source, int(message.time_boot_ms)):
            self.telemetry.send(None, now)
        else:
            self.telemetry.send(address, now)  # a repeat: the same step again, nothing flown
