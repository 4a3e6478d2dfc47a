"""The SITL vehicle's side of the MAVLink mission protocol (mission type MISSION).

- Upload: MISSION_COUNT -> MISSION_REQUEST_INT per item -> MISSION_ACK. Out-of-order items
  are dropped and the expected one re-requested; an item not sent within
  :data:`ITEM_TIMEOUT` is re-requested. The budget is one of time and progress: the upload
  is cancelled after :data:`MAX_RETRIES` re-requests in a row with nothing heard from the
  uploader (it is gone), or after :data:`UPLOAD_STALL_TIMEOUT` without a new item (it is
  there but gets nowhere); an uploader still sending on a lossy link keeps its upload. The
  old mission stays until an upload completes; a repeated last item of a finished upload is
  acknowledged again (our final ACK was lost).
- Download: MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST(_INT) -> MISSION_ITEM_INT.
- MISSION_CLEAR_ALL, MISSION_SET_CURRENT, MISSION_CURRENT (1 Hz and on change),
  MISSION_ITEM_REACHED.

Fence and rally plans are empty and cannot be uploaded.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

from suav_sitl.sitl.link import Address
from suav_sitl.sitl.mav import MODE_AUTO, mavlink
from suav_sitl.sitl.mission import MissionItem
from suav_sitl.sitl.peers import Peers
from suav_sitl.sitl.vehicle import StepEvents, Vehicle

ITEM_TIMEOUT = 0.25  # [s] mission-item timeout of the mission protocol
MAX_RETRIES = 5  # re-requests in a row, nothing heard from the uploader, before cancelling
UPLOAD_STALL_TIMEOUT = 10.0  # [s] without a new item before the upload is cancelled
REACK_WINDOW = 3.0  # [s] re-acknowledge a repeated last item of a finished upload
MAX_MISSION_ITEMS = 5000

_MISSION = mavlink.MAV_MISSION_TYPE_MISSION


@dataclass
class _Upload:
    address: Address
    source: tuple[int, int]
    count: int
    items: list = field(default_factory=list)
    deadline: float = 0.0
    retries: int = 0  # re-requests since the uploader was last heard
    progress_at: float = 0.0  # time.monotonic() of the last new item (or of the start)


class MissionProtocol:
    """The vehicle's mission: uploads in progress, downloads, the current item.

    ``upload`` is the upload in progress, if any.
    """

    def __init__(self, vehicle: Vehicle, peers: Peers):
        self.vehicle = vehicle
        self.peers = peers
        self.upload: _Upload | None = None
        self._finished_upload: tuple[tuple[int, int], int, float] | None = None
        self.handlers = {
            "MISSION_COUNT": self.on_count,
            "MISSION_ITEM_INT": self.on_item,
            "MISSION_ITEM": self.on_item,
            "MISSION_REQUEST_LIST": self.on_request_list,
            "MISSION_REQUEST_INT": self.on_request,
            "MISSION_REQUEST": self.on_request,
            "MISSION_CLEAR_ALL": self.on_clear_all,
            "MISSION_SET_CURRENT": self.on_set_current,
        }

    # -- state -----------------------------------------------------------------------------
    def current_message(self):
        """MISSION_CURRENT: the current item, the mission's size and its state."""
        vehicle = self.vehicle
        if not vehicle.mission:
            state = mavlink.MISSION_STATE_NO_MISSION
        elif vehicle.mission_complete and vehicle.armed:
            state = mavlink.MISSION_STATE_COMPLETE
        elif not vehicle.armed:
            state = mavlink.MISSION_STATE_NOT_STARTED
        elif vehicle.guidance_active:
            state = mavlink.MISSION_STATE_ACTIVE
        else:
            state = mavlink.MISSION_STATE_PAUSED
        in_mission = 1 if vehicle.mode == MODE_AUTO else 2
        return mavlink.MAVLink_mission_current_message(
            vehicle.current, len(vehicle.mission), state, in_mission
        )

    def report(self, events: StepEvents) -> None:
        """Tell the peers what a step did to the mission (items reached, completion)."""
        for seq in events.reached:
            self.peers.broadcast(mavlink.MAVLink_mission_item_reached_message(seq))
        if events.current_changed or events.completed:
            self.peers.broadcast(self.current_message())
        if events.completed:
            self.peers.statustext(mavlink.MAV_SEVERITY_INFO, "mission complete, loitering")

    def set_current(self, seq: int) -> bool:
        """Make item ``seq`` the current one; False (with a warning) if there is none."""
        if not self.vehicle.mission or not self.vehicle.set_current(seq):
            self.peers.statustext(mavlink.MAV_SEVERITY_WARNING, f"no mission item {seq}")
            return False
        self.peers.broadcast(self.current_message())
        return True

    def _commit(self, items: tuple) -> None:
        self.vehicle.set_mission(items)
        self.peers.say(f"mission: {len(items)} items")
        self.peers.broadcast(self.current_message())

    def _ack(self, result: int, message, address: Address, mission_type: int = 0) -> None:
        self.peers.send(
            mavlink.MAVLink_mission_ack_message(
                message.get_srcSystem(), message.get_srcComponent(), result, mission_type
            ),
            address,
        )

    # -- upload ----------------------------------------------------------------------------
    @property
    def deadline(self) -> float:
        """When the upload in progress times out (``time.monotonic()``), else infinity."""
        return self.upload.deadline if self.upload is not None else math.inf

    def _request_item(self, upload: _Upload, now: float) -> None:
        upload.deadline = now + ITEM_TIMEOUT
        self.peers.send(
            mavlink.MAVLink_mission_request_int_message(
                upload.source[0], upload.source[1], len(upload.items), _MISSION
            ),
            upload.address,
        )

    def on_count(self, message, address: Address) -> None:
        mission_type = int(getattr(message, "mission_type", 0) or 0)
        source = (message.get_srcSystem(), message.get_srcComponent())
        if mission_type != _MISSION:
            self._ack(mavlink.MAV_MISSION_UNSUPPORTED, message, address, mission_type)
            return
        if self.upload is not None and (self.upload.source, self.upload.address) != (
            source,
            address,
        ):  # another station's upload, even one that uses the same ids from another port
            self._ack(mavlink.MAV_MISSION_DENIED, message, address)
            return
        count = int(message.count)
        if count == 0:
            self.upload = None
            self._commit(())
            self._ack(mavlink.MAV_MISSION_ACCEPTED, message, address)
            return
        if count > MAX_MISSION_ITEMS:
            self.upload = None
            self._ack(mavlink.MAV_MISSION_NO_SPACE, message, address)
            return
        now = time.monotonic()
        self.upload = _Upload(address, source, count, progress_at=now)
        self._request_item(self.upload, now)

    def on_item(self, message, address: Address) -> None:
        mission_type = int(getattr(message, "mission_type", 0) or 0)
        if mission_type != _MISSION:
            return
        source = (message.get_srcSystem(), message.get_srcComponent())
        upload = self.upload
        if upload is None or (upload.source, upload.address) != (source, address):
            finished = self._finished_upload
            if (
                finished is not None
                and finished[0] == (source, address)
                and int(message.seq) == finished[1] - 1
                and time.monotonic() - finished[2] < REACK_WINDOW
            ):  # our final ACK was lost: say it again
                self._ack(mavlink.MAV_MISSION_ACCEPTED, message, address)
            return
        now = time.monotonic()
        upload.retries = 0  # the uploader is there
        if int(message.seq) != len(upload.items):
            self._request_item(upload, now)  # out of order: drop it, ask again
            return
        problem = _message_problem(message)
        item = MissionItem.from_message(message) if problem is None else None
        problem = problem if item is None else _item_problem(item)
        if problem is not None:
            self.upload = None
            self._ack(problem, message, address)
            self.peers.statustext(
                mavlink.MAV_SEVERITY_WARNING, f"mission item {int(message.seq)} rejected"
            )
            return
        upload.items.append(item)
        upload.progress_at = now
        if len(upload.items) < upload.count:
            self._request_item(upload, now)
            return
        self.upload = None
        self._finished_upload = ((source, address), upload.count, now)
        self._commit(tuple(upload.items))
        self._ack(mavlink.MAV_MISSION_ACCEPTED, message, address)

    def check_timeout(self, now: float) -> None:
        """Re-request the expected item of an upload that timed out, or cancel the upload
        (see the module docstring for when)."""
        upload = self.upload
        if upload is None or now < upload.deadline:
            return
        upload.retries += 1
        if upload.retries > MAX_RETRIES or now - upload.progress_at > UPLOAD_STALL_TIMEOUT:
            self.upload = None
            self.peers.send(
                mavlink.MAVLink_mission_ack_message(
                    upload.source[0],
                    upload.source[1],
                    mavlink.MAV_MISSION_OPERATION_CANCELLED,
                    _MISSION,
                ),
                upload.address,
            )
            self.peers.statustext(mavlink.MAV_SEVERITY_WARNING, "mission upload timed out")
            return
        self._request_item(upload, now)

    # -- download, clear, set current ------------------------------------------------------
    def on_request_list(self, message, address: Address) -> None:
        mission_type = int(getattr(message, "mission_type", 0) or 0)
        count = len(self.vehicle.mission) if mission_type == _MISSION else 0
        self.peers.send(
            mavlink.MAVLink_mission_count_message(
                message.get_srcSystem(), message.get_srcComponent(), count, mission_type
            ),
            address,
        )

    def on_request(self, message, address: Address) -> None:
        mission_type = int(getattr(message, "mission_type", 0) or 0)
        seq = int(message.seq)
        mission = self.vehicle.mission if mission_type == _MISSION else ()
        if not 0 <= seq < len(mission):
            self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE, message, address, mission_type)
            return
        item = mission[seq]
        current = 1 if seq == self.vehicle.current else 0
        out = replace(item, current=current)
        self.peers.send(
            out.to_message(message.get_srcSystem(), message.get_srcComponent()), address
        )

    def on_clear_all(self, message, address: Address) -> None:
        mission_type = int(getattr(message, "mission_type", 0) or 0)
        if mission_type in (_MISSION, mavlink.MAV_MISSION_TYPE_ALL):
            self.upload = None
            self._commit(())
        self._ack(mavlink.MAV_MISSION_ACCEPTED, message, address, mission_type)

    def on_set_current(self, message, address: Address) -> None:
        self.set_current(int(message.seq))


#: The largest x or y of a MISSION_ITEM_INT (int32): an item must download as it uploaded.
_INT32_MAX = 2**31 - 1
#: Scale of a float MISSION_ITEM's x and y to MISSION_ITEM_INT's (see MissionItem.from_message).
_FLOAT_SCALES = {"global": 1e7, "local": 1e4}


def _message_problem(message) -> int | None:
    """A MAV_MISSION_RESULT error for a float MISSION_ITEM whose x or y is not finite, or
    does not fit MISSION_ITEM_INT's int32 once scaled; else None."""
    if message.get_type() != "MISSION_ITEM":
        return None
    from suav_sitl.sitl.mission import GLOBAL_FRAMES, LOCAL_FRAMES

    kind = "global" if message.frame in GLOBAL_FRAMES else "local"
    scale = _FLOAT_SCALES[kind] if message.frame in (*GLOBAL_FRAMES, *LOCAL_FRAMES) else 1.0
    for name, error in (
        ("x", mavlink.MAV_MISSION_INVALID_PARAM5_X),
        ("y", mavlink.MAV_MISSION_INVALID_PARAM6_Y),
    ):
        value = float(getattr(message, name))
        if not (math.isfinite(value) and abs(value * scale) <= _INT32_MAX):
            return error
    return None


def _item_problem(item: MissionItem) -> int | None:
    """A MAV_MISSION_RESULT error for an item the vehicle cannot store, else None."""
    if item.frame not in mavlink.enums["MAV_FRAME"]:
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    if item.command not in mavlink.enums["MAV_CMD"]:
        return mavlink.MAV_MISSION_UNSUPPORTED
    for number, name in enumerate(("param1", "param2", "param3", "param4", "z"), start=1):
        value = getattr(item, name)
        if math.isinf(value):  # NaN is allowed ("unchanged")
            return getattr(mavlink, f"MAV_MISSION_INVALID_PARAM{number if number < 5 else 7}")
    if item.is_global:
        if not -900_000_000 <= item.x <= 900_000_000:
            return mavlink.MAV_MISSION_INVALID_PARAM5_X
        if not -1_800_000_000 <= item.y <= 1_800_000_000:
            return mavlink.MAV_MISSION_INVALID_PARAM6_Y
    return None
