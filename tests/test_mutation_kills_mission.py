"""Mission items and files: the edges that mutation testing found untested
(tools/results/mutation.md). A mission item comes back from its MAVLink message, the float
MISSION_ITEM and a MAVLink 1 message included; ``same_as`` tells items apart field by field;
the files put home on the ground, the end item at the path's end (RTL at no position), every
param at 0, the altitude to the millimetre, and say in QGroundControl's terms that the
altitudes are relative to home."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pymap3d
import pytest
from test_mission_export import _mavwp, plan  # noqa: F401 - plan is a fixture

from suav_sitl.errors import UserError
from suav_sitl.scenario import default_scenario_text, parse_scenario
from suav_sitl.sitl.mav import mavlink
from suav_sitl.sitl.mission import (
    ENDS,
    MissionItem,
    export_plan,
    local_to_geodetic,
    mission_from_plan,
)
from suav_sitl.sitl.testing import plan_from_banks, weaving_banks

#: QGroundControl's altitude modes (``QGroundControlQmlGlobal::AltMode``, the values of a
#: plan item's ``AltitudeMode`` and of the mission's ``globalPlanAltitudeMode``): 0 is
#: "Mixed" (each item its own), 1 "Relative" (MAV_FRAME_GLOBAL_RELATIVE_ALT), 2 "Absolute"
#: (MAV_FRAME_GLOBAL), 4 "Terrain frame" (MAV_FRAME_GLOBAL_TERRAIN_ALT).
QGC_MIXED = 0
QGC_ALTITUDE_MODE = {
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT: 1,
    mavlink.MAV_FRAME_GLOBAL: 2,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT: 4,
}


def _wire(message, dialect=mavlink):
    """``message`` as it arrives: packed to bytes and decoded by pymavlink."""
    link = dialect.MAVLink(None, srcSystem=255, srcComponent=190)
    return link.decode(bytearray(message.pack(link)))


def _float_item(frame: int, x: float, y: float):
    return mavlink.MAVLink_mission_item_message(
        1, 1, 4, frame, mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0, x, y, 30.0, 0
    )


def _files(plan, tmp_path, **options):  # noqa: F811
    """The mission, its .waypoints items (mavwp) and its .plan JSON."""
    mission = export_plan(plan, tmp_path / "m.waypoints", "waypoints", **options)
    export_plan(plan, tmp_path / "m.plan", "plan", **options)
    return mission, _mavwp(tmp_path / "m.waypoints"), json.loads((tmp_path / "m.plan").read_text())


# --------------------------------------------------------------------------------------------
# MissionItem and its messages
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("end", [None, *ENDS])
def test_an_item_comes_back_from_its_mission_item_int_message(plan, end):  # noqa: F811
    for item in mission_from_plan(plan, takeoff=True, end=end).wire_items():
        back = MissionItem.from_message(_wire(item.to_message(1, 1)))
        assert back == item
        assert back.mission_type == mavlink.MAV_MISSION_TYPE_MISSION


@pytest.mark.parametrize(
    ("frame", "x", "y", "expected"),
    [
        # Degrees exact in float32 -> degrees * 1e7.
        (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, 39.9375, 116.25, (399_375_000, 1_162_500_000)),
        (mavlink.MAV_FRAME_GLOBAL, -33.8125, -70.5, (-338_125_000, -705_000_000)),
        # Metres -> metres * 1e4.
        (mavlink.MAV_FRAME_LOCAL_NED, 12.5, -3.25, (125_000, -32_500)),
        (mavlink.MAV_FRAME_LOCAL_ENU, -0.0625, 1000.0, (-625, 10_000_000)),
        # Neither: x and y are whole numbers as they stand.
        (mavlink.MAV_FRAME_MISSION, 3.0, -7.0, (3, -7)),
    ],
)
def test_a_float_mission_item_is_converted_to_the_int_scales(frame, x, y, expected):
    item = MissionItem.from_message(_wire(_float_item(frame, x, y)))
    assert (item.x, item.y) == expected
    assert (item.frame, item.seq, item.z) == (frame, 4, 30.0)


def test_a_mavlink_1_item_is_a_mission_item():
    """pymavlink's MAVLink 1 dialect has no ``mission_type`` (an extension field): MAVLink 1
    knows only missions, so the item is MAV_MISSION_TYPE_MISSION."""
    from pymavlink.dialects.v10 import common as mavlink1

    message = mavlink1.MAVLink_mission_item_int_message(
        1, 1, 2, 3, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, 399_300_000, 1_162_800_000, 150.0
    )
    message = _wire(message, mavlink1)
    assert not hasattr(message, "mission_type")
    item = MissionItem.from_message(message)
    assert item.mission_type == mavlink.MAV_MISSION_TYPE_MISSION
    assert (item.seq, item.x, item.y, item.z) == (2, 399_300_000, 1_162_800_000, 150.0)


_CHANGES = {
    "seq": 9,
    "frame": mavlink.MAV_FRAME_GLOBAL_INT,
    "command": mavlink.MAV_CMD_NAV_LOITER_UNLIM,
    "autocontinue": 0,
    "param1": 2.0,
    "param2": 3.0,
    "param3": -4.0,
    "param4": 90.0,
    "x": 399_300_001,
    "y": 1_162_799_999,
    "z": 151.0,
    "mission_type": mavlink.MAV_MISSION_TYPE_FENCE,
}


@pytest.fixture
def item():
    return MissionItem(
        3, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1,
        0.0, 0.0, 0.0, 0.0, 399_300_000, 1_162_800_000, 150.0,
    )  # fmt: skip


def test_every_field_but_current_tells_items_apart(item):
    assert set(_CHANGES) | {"current"} == set(MissionItem.FIELDS)
    assert item.same_as(item) and item.same_as(dataclasses.replace(item))
    for name, value in _CHANGES.items():
        other = dataclasses.replace(item, **{name: value})
        assert not item.same_as(other), name
        assert not other.same_as(item), name


def test_current_is_ignored_unless_asked(item):
    """A downloaded mission is the uploaded one whichever item the vehicle flies now."""
    flying = dataclasses.replace(item, current=1)
    assert item.same_as(flying) and flying.same_as(item)
    assert not item.same_as(flying, ignore_current=False)
    assert item.same_as(item, ignore_current=False)


def test_params_are_compared_as_they_travel(item):
    sent = dataclasses.replace(item, param1=0.1, param4=math.nan, z=150.3)
    back = MissionItem.from_message(_wire(sent.to_message(1, 1)))
    assert back != sent  # float32 on the wire, and NaN != NaN
    assert back.same_as(sent) and sent.same_as(back)
    assert not sent.same_as(dataclasses.replace(sent, param4=0.0))


# --------------------------------------------------------------------------------------------
# Missions and their files
# --------------------------------------------------------------------------------------------


def test_a_mission_cannot_be_changed_once_made(plan):  # noqa: F811
    mission = mission_from_plan(plan)
    with pytest.raises(dataclasses.FrozenInstanceError):
        mission.tolerance = 10.0
    assert hash(mission) == hash(mission_from_plan(plan))


def test_a_local_point_without_a_height_is_on_the_sites_horizontal_plane(scenario):
    """z = 0 by default: on the plane tangent to the ellipsoid at the site, which 1 km away
    is d^2 / 2R = 8 cm above the ellipsoid."""
    lat, lon, height = local_to_geodetic(scenario, 1000.0, -250.0)
    site = scenario.site
    expected = pymap3d.enu2geodetic(-250.0, 1000.0, 0.0, site.latitude_deg, site.longitude_deg, 0)
    assert (float(lat), float(lon)) == pytest.approx(expected[:2], abs=1e-9)
    assert float(height) == pytest.approx(expected[2], abs=1e-6)
    assert float(height) == pytest.approx(math.hypot(1000.0, 250.0) ** 2 / (2 * 6.371e6), rel=0.01)


def test_a_plan_of_one_sample_is_refused(scenario, tmp_path):
    plan = plan_from_banks(scenario, np.zeros(0))  # noqa: F811 - the start, flown for no step
    assert len(plan.x) == 1
    with pytest.raises(UserError, match="fewer than two samples"):
        export_plan(plan, tmp_path / "m.waypoints")
    assert not (tmp_path / "m.waypoints").exists()


def test_home_is_on_the_ground_in_both_files(plan, tmp_path):  # noqa: F811
    mission, wpl, data = _files(plan, tmp_path, takeoff=True)
    assert mission.home.altitude == 0.0
    assert wpl[0].z == 0.0 and wpl[0].frame == mavlink.MAV_FRAME_GLOBAL
    assert data["mission"]["plannedHomePosition"][2] == 0.0
    # The takeoff climbs from there to the flight height.
    assert wpl[1].z == plan.scenario.flight.height


@pytest.mark.parametrize(("end", "height"), [("loiter", 150.0), ("land", 0.0)])
def test_the_end_item_is_at_the_end_of_the_path(plan, tmp_path, end, height):  # noqa: F811
    assert plan.scenario.flight.height == 150.0
    mission, wpl, data = _files(plan, tmp_path, end=end)
    assert len(mission.waypoints) >= 3
    site = plan.scenario.site
    goal = pymap3d.enu2geodetic(
        plan.y[-1], plan.x[-1], 0.0, site.latitude_deg, site.longitude_deg, 0.0
    )
    last = data["mission"]["items"][-1]["params"]
    for x, y, z in ((wpl[-1].x, wpl[-1].y, wpl[-1].z), tuple(last[4:])):
        assert (x, y) == pytest.approx(goal[:2], abs=1e-7)  # MISSION_ITEM_INT's resolution
        assert z == height
    assert (wpl[-1].x, wpl[-1].y) == (wpl[-2].x, wpl[-2].y)  # the last waypoint's point


def test_return_to_launch_carries_no_position(plan, tmp_path):  # noqa: F811
    _, wpl, data = _files(plan, tmp_path, end="rtl")
    assert wpl[-1].command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
    assert (wpl[-1].x, wpl[-1].y, wpl[-1].z) == (0.0, 0.0, 0.0)
    assert data["mission"]["items"][-1]["params"] == [0.0] * 7


@pytest.mark.parametrize("end", ENDS)
def test_items_hold_nowhere_and_leave_radii_and_yaw_to_the_autopilot(plan, tmp_path, end):  # noqa: F811
    """param1-4 are 0 on every item: no hold time, the autopilot's acceptance radius, fly
    through (no pass-by offset), yaw 0 (unused by ArduPlane); for TAKEOFF no pitch, for
    LOITER_UNLIM the default radius, for LAND no abort altitude."""
    mission, wpl, data = _files(plan, tmp_path, takeoff=True, end=end)
    for wp in wpl:
        assert [wp.param1, wp.param2, wp.param3, wp.param4] == [0.0] * 4, wp.seq
    for entry in data["mission"]["items"]:
        assert entry["params"][:4] == [0.0] * 4, entry["doJumpId"]
    for item in mission.wire_items():
        assert (item.param1, item.param2, item.param3, item.param4) == (0.0,) * 4, item.seq


@pytest.fixture(scope="module")
def odd_height_plan():
    text = default_scenario_text()
    assert text.count("height = 150.0 ") == 1
    scenario = parse_scenario(text.replace("height = 150.0 ", "height = 123.4567 "))
    return plan_from_banks(scenario, weaving_banks(scenario, 20.0, seed=3))


def test_the_waypoints_file_writes_altitudes_to_the_millimetre(odd_height_plan, tmp_path):
    """Lengths in the .waypoints file are good to 1 mm, no finer: latitude and longitude to
    8 decimals (MISSION_ITEM_INT's 1e-7 degrees), altitude to 3."""
    _, wpl, data = _files(odd_height_plan, tmp_path, takeoff=True)
    lines = (tmp_path / "m.waypoints").read_text().splitlines()[2:]
    assert lines and all(line.split("\t")[10] == "123.457" for line in lines)
    assert all(wp.z == pytest.approx(123.4567, abs=0.0005) for wp in wpl[1:])
    # The .plan keeps the height as given.
    assert {entry["Altitude"] for entry in data["mission"]["items"]} == {123.4567}


@pytest.mark.parametrize("end", [None, *ENDS])
def test_the_plan_says_its_altitudes_are_relative_to_home(plan, tmp_path, end):  # noqa: F811
    _, _, data = _files(plan, tmp_path, takeoff=True, end=end)
    mission = data["mission"]
    modes = {QGC_ALTITUDE_MODE[entry["frame"]] for entry in mission["items"]}
    assert modes == {QGC_ALTITUDE_MODE[mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT]}
    for entry in mission["items"]:
        assert entry["AltitudeMode"] == QGC_ALTITUDE_MODE[entry["frame"]]
        assert entry["Altitude"] == entry["params"][6]
    # One mode for all the items, so the plan's mode is that one, not "Mixed".
    assert mission["globalPlanAltitudeMode"] == modes.pop() != QGC_MIXED
