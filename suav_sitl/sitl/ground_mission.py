"""The ground link's mission client: upload, download and clear (mission type MISSION).

Upload: MISSION_COUNT, then each MISSION_REQUEST(_INT) is answered with the item it asks
for; on a timeout the last message is sent again. The budget is one of time and progress,
not a count of resends: an attempt goes on while the vehicle answers at all (it ends after
:data:`MISSION_RETRIES` timeouts in a row) and asks for a new item at least every
:data:`MISSION_STALL_TIMEOUT`; an upload the vehicle cancels is started again, up to
:data:`UPLOAD_ATTEMPTS` attempts in a row that got no further than the best before.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from suav_sitl.sitl.link import LinkError
from suav_sitl.sitl.mav import VEHICLE_COMPONENT, VEHICLE_SYSTEM, mavlink
from suav_sitl.sitl.mission import MissionItem

if TYPE_CHECKING:
    from suav_sitl.sitl.ground import GroundLink

MISSION_TIMEOUT = 1.5  # [s] mission protocol default timeout (MISSION_COUNT, REQUEST_LIST)
MISSION_ITEM_TIMEOUT = 0.5  # [s] waiting for the next request or item
MISSION_RETRIES = 5
MISSION_STALL_TIMEOUT = 10.0  # [s] an upload attempt that asks for no new item this long ends
UPLOAD_ATTEMPTS = 3

_MISSION = mavlink.MAV_MISSION_TYPE_MISSION


def upload(link: GroundLink, items: list[MissionItem]) -> int:
    """Upload ``items``; returns how many messages were resent. Raises :class:`LinkError`
    when it does not succeed."""
    resent, best, fruitless = 0, -1, 0
    while fruitless < UPLOAD_ATTEMPTS:
        last = mavlink.MAVLink_mission_count_message(
            VEHICLE_SYSTEM, VEHICLE_COMPONENT, len(items), _MISSION
        )
        link.send(last)
        timeout, retries, sent_last = MISSION_TIMEOUT, 0, not items
        asked, progress_at = -1, time.monotonic()
        while True:
            reply = link.wait_for(_mission_reply, timeout)
            if reply is None:
                retries += 1
                if retries > MISSION_RETRIES or time.monotonic() - progress_at > (
                    MISSION_STALL_TIMEOUT
                ):
                    break
                resent += 1
                link.send(last)
                continue
            if reply.get_type() == "MISSION_ACK":
                if reply.type == mavlink.MAV_MISSION_ACCEPTED:
                    if sent_last:
                        return resent
                    continue  # a stale ACK of an earlier upload
                if reply.type == mavlink.MAV_MISSION_OPERATION_CANCELLED:
                    break
                if reply.type == mavlink.MAV_MISSION_DENIED:  # busy with another upload
                    link.idle(MISSION_TIMEOUT)
                    break
                result = mavlink.enums["MAV_MISSION_RESULT"].get(reply.type)
                name = getattr(result, "name", reply.type)
                raise LinkError(f"the vehicle rejected the mission ({name})")
            seq = int(reply.seq)
            if not 0 <= seq < len(items):
                continue
            if seq > asked:
                asked, progress_at = seq, time.monotonic()
            elif time.monotonic() - progress_at > MISSION_STALL_TIMEOUT:
                break
            last = items[seq].to_message(VEHICLE_SYSTEM, VEHICLE_COMPONENT)
            link.send(last)
            sent_last = sent_last or seq == len(items) - 1
            timeout, retries = MISSION_ITEM_TIMEOUT, 0
        fruitless = 0 if asked > best else fruitless + 1
        best = max(best, asked)
    raise LinkError("mission upload failed: the vehicle stopped answering")


def download(link: GroundLink) -> list[MissionItem]:
    """Download the vehicle's mission (MISSION_REQUEST_LIST, then each item)."""
    request = mavlink.MAVLink_mission_request_list_message(
        VEHICLE_SYSTEM, VEHICLE_COMPONENT, _MISSION
    )
    count = None
    for _ in range(MISSION_RETRIES + 1):
        link.send(request)
        reply = link.wait_for(
            lambda m: m.get_type() == "MISSION_COUNT" and m.mission_type == _MISSION,
            MISSION_TIMEOUT,
        )
        if reply is not None:
            count = int(reply.count)
            break
    if count is None:
        raise LinkError("mission download failed: no MISSION_COUNT")
    items = [_download_item(link, seq) for seq in range(count)]
    link.send(
        mavlink.MAVLink_mission_ack_message(
            VEHICLE_SYSTEM, VEHICLE_COMPONENT, mavlink.MAV_MISSION_ACCEPTED, _MISSION
        )
    )
    return items


def _download_item(link: GroundLink, seq: int) -> MissionItem:
    item = None
    for _ in range(MISSION_RETRIES + 1):
        link.send(
            mavlink.MAVLink_mission_request_int_message(
                VEHICLE_SYSTEM, VEHICLE_COMPONENT, seq, _MISSION
            )
        )
        item = link.wait_for(
            lambda m: (
                m.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM")
                and m.seq == seq
                and getattr(m, "mission_type", 0) == _MISSION
            ),
            MISSION_ITEM_TIMEOUT,
        )
        if item is not None:
            break
    if item is None:
        raise LinkError(f"mission download failed at item {seq}")
    return MissionItem.from_message(item)


def clear(link: GroundLink) -> None:
    """MISSION_CLEAR_ALL, until the vehicle acknowledges it."""
    message = mavlink.MAVLink_mission_clear_all_message(VEHICLE_SYSTEM, VEHICLE_COMPONENT, _MISSION)
    for _ in range(MISSION_RETRIES + 1):
        link.send(message)
        if link.wait_for(lambda m: m.get_type() == "MISSION_ACK", MISSION_TIMEOUT):
            return
    raise LinkError("the vehicle did not acknowledge MISSION_CLEAR_ALL")


def _mission_reply(message) -> bool:
    kind = message.get_type()
    if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
        return message.mission_type == _MISSION
    return kind == "MISSION_ACK" and message.mission_type == _MISSION
