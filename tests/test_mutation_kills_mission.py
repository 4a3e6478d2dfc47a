"""Mission items and files: the edges that mutation testing found untested
(tools/results/mutation.md). A mission item comes back from its MAVLink message, the float
MISSION_ITEM and a MAVLink 1 message included; ``same_as`` tells items apart field by field;
the files put home on the ground, the end item at the path's end (RTL at no position), every
param at 0, the altitude to the millimetre, and say in QGroundControl's terms that the
altitudes are relative to home. Decimation below what the plans' paths reach: a sample
behind a segment's start, a segment of no length (a closed loop), a polyline of one or two
vertices, a sample exactly at the tolerance; the defaults left in place (no height, no
takeoff, home the only current item), the sagitta against the arc, and the files' numbers
where the default site hides a digit (whole degrees, the home to 1e-7 degrees)."""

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
    GLOBAL_FRAMES,
    LOCAL_FRAMES,
    Mission,
    MissionItem,
    Waypoint,
    chord_sagitta,
    decimate,
    export_plan,
    geodetic_to_local,
    local_to_geodetic,
    mission_from_plan,
    point_segment_distance,
    polyline_distance,
    qgc_plan_dict,
    waypoints_text,
    write_mission,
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


@pytest.mark.parametrize(
    "mission_type", [mavlink.MAV_MISSION_TYPE_FENCE, mavlink.MAV_MISSION_TYPE_RALLY]
)
def test_a_fence_or_rally_item_comes_back_with_its_mission_type(item, mission_type):
    sent = dataclasses.replace(item, mission_type=mission_type)
    back = MissionItem.from_message(_wire(sent.to_message(1, 1)))
    assert back.mission_type == mission_type
    assert back == sent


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


def test_float_fields_given_as_whole_numbers_are_compared_as_they_travel(item):
    """2^24 + 1 is not a float32: sent as param1 or z, it arrives as 2^24."""
    sent = dataclasses.replace(item, param1=16_777_217, z=2**24 + 1)
    back = MissionItem.from_message(_wire(sent.to_message(1, 1)))
    assert (back.param1, back.z) == (16_777_216.0, 16_777_216.0)
    assert back.same_as(sent) and sent.same_as(back)
    assert not sent.same_as(dataclasses.replace(back, z=16_777_218.0))


def test_params_are_compared_as_they_travel(item):
    sent = dataclasses.replace(item, param1=0.1, param4=math.nan, z=150.3)
    back = MissionItem.from_message(_wire(sent.to_message(1, 1)))
    assert back != sent  # float32 on the wire, and NaN != NaN
    assert back.same_as(sent) and sent.same_as(back)
    assert not sent.same_as(dataclasses.replace(sent, param4=0.0))


# --------------------------------------------------------------------------------------------
# Missions and their files
# --------------------------------------------------------------------------------------------


def test_an_item_cannot_be_changed_once_made(item):
    with pytest.raises(dataclasses.FrozenInstanceError):
        item.z = 10.0
    assert hash(item) == hash(dataclasses.replace(item))


def test_waypoints_are_the_points_of_the_plan_on_the_sites_horizontal_plane(plan):  # noqa: F811
    """A waypoint's latitude and longitude are those of its sample at z = 0 (pymap3d's, to
    1e-11 degrees, 1 mm): a sample taken 1 m above the plane is 1e-9 degrees off 1 km away."""
    mission = mission_from_plan(plan)
    origin = (plan.scenario.site.latitude_deg, plan.scenario.site.longitude_deg, 0.0)
    assert max(math.hypot(w.x, w.y) for w in mission.waypoints) > 900.0
    for w in mission.waypoints:
        lat, lon, _ = pymap3d.enu2geodetic(w.y, w.x, 0.0, *origin)
        assert (w.latitude_deg, w.longitude_deg) == pytest.approx((lat, lon), rel=0, abs=1e-11)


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


def test_a_geodetic_point_without_a_height_is_on_the_ellipsoid(scenario):
    """height = 0 by default: on the ellipsoid, which 1 km from the site lies d^2 / 2R = 8 cm
    below the site's horizontal plane."""
    origin = (scenario.site.latitude_deg, scenario.site.longitude_deg, 0.0)
    lat, lon, _ = pymap3d.enu2geodetic(-250.0, 1000.0, 0.0, *origin)
    x, y, z = geodetic_to_local(scenario, lat, lon)
    east, north, up = pymap3d.geodetic2enu(lat, lon, 0.0, *origin)
    assert (float(x), float(y), float(z)) == pytest.approx((north, east, up), abs=1e-6)
    assert float(z) == pytest.approx(-(math.hypot(1000.0, 250.0) ** 2) / (2 * 6.371e6), rel=0.01)


def test_the_distance_to_a_segment_is_to_its_nearest_point_not_to_its_line():
    a, b = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    points = np.array([[-3.0, 4.0], [5.0, -2.0], [13.0, 4.0]])  # behind a, beside, past b
    assert np.array_equal(point_segment_distance(points, a, b), [5.0, 2.0, 5.0])
    assert np.array_equal(polyline_distance(points, np.array([a, b])), [5.0, 2.0, 5.0])


def test_the_distance_to_a_segment_of_no_length_is_the_distance_to_its_point():
    a = np.array([3.0, -1.0])
    points = np.array([[6.0, 3.0], [3.0, -1.0], [-2.0, 11.0]])
    assert np.array_equal(point_segment_distance(points, a, a.copy()), [5.0, 0.0, 13.0])


def test_the_distance_to_a_polyline_of_one_vertex_is_the_distance_to_that_point():
    points = np.array([[3.0, 4.0], [0.0, 0.0], [-6.0, 8.0]])
    for vertex in ([0.0, 0.0], [[0.0, 0.0]]):
        assert np.array_equal(polyline_distance(points, vertex), [5.0, 0.0, 10.0])
    assert np.array_equal(polyline_distance(points, [[3.0, 0.0]]), [4.0, 3.0, np.hypot(9, 8)])


@pytest.mark.parametrize("frame", sorted(GLOBAL_FRAMES | LOCAL_FRAMES) + [2])  # 2: MISSION
def test_an_item_is_global_in_the_global_frames_only(item, frame):
    """x and y are latitude and longitude in the global frames, and not in the local ones or
    MAV_FRAME_MISSION (whose x, y are plain numbers)."""
    assert mavlink.MAV_FRAME_MISSION == 2
    assert dataclasses.replace(item, frame=frame).is_global is (frame in GLOBAL_FRAMES)


def _waypoint(latitude_deg: float, longitude_deg: float, altitude: float) -> Waypoint:
    return Waypoint(0.0, 0.0, latitude_deg, longitude_deg, altitude, 0)


@pytest.mark.parametrize(
    ("lat", "lon"), [(2.0, 1.0), (-1.0, -2.0), (-33.8125, -70.5), (-1.0, 0.0), (1.0, 179.0)]
)
def test_the_waypoints_file_writes_whole_degrees_north_south_east_and_west(tmp_path, lat, lon):
    """Whole degrees (1, -1, ...) and negative ones (south, west) are written as they are,
    and zero as 0."""
    home, goal = _waypoint(lat, lon, 0.0), _waypoint(lat - 1.0, lon - 1.0, 150.0)
    mission = Mission(home, (goal,), 2.0, 0.0, 25.0)
    (tmp_path / "m.waypoints").write_text(waypoints_text(mission))
    wpl = _mavwp(tmp_path / "m.waypoints")
    assert [(wp.x, wp.y, wp.z) for wp in wpl] == [(lat, lon, 0.0), (lat - 1.0, lon - 1.0, 150.0)]
    assert waypoints_text(mission).splitlines()[1].split("\t")[8:10] == [f"{lat:g}", f"{lon:g}"]


def test_a_sample_just_at_the_tolerance_needs_no_waypoint():
    """Every sample stays within the tolerance, the bound included: (1, 1) lies exactly 1 m
    from the chord from (0, 0) to (2, 0)."""
    points = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    assert decimate(points, 1.0).tolist() == [0, 2]
    assert decimate(points, np.nextafter(1.0, 0.0)).tolist() == [0, 1, 2]


@pytest.mark.parametrize(
    "path",
    [
        [[0.0, 0.0], [-2.0, 0.0], [10.0, 0.0]],  # backs up first, within the tolerance
        [[0.0, 0.0], [4.0, 2.5], [12.0, 0.0], [14.0, -1.0], [9.0, -2.9], [20.0, 0.0]],
        [[0.0, 0.0], [0.0, 0.0], [5.0, 0.0]],
    ],
)
def test_a_path_within_the_tolerance_of_its_chord_needs_no_waypoint_between(path):
    """Every sample within 3 m of the segment from the first to the last sample: only the two
    ends are kept, however far the samples stray from the ends."""
    points = np.array(path)
    assert np.max(point_segment_distance(points, points[0], points[-1])) <= 3.0
    assert decimate(points, 3.0).tolist() == [0, len(points) - 1]


def test_a_closed_path_keeps_its_ends_and_the_far_side():
    """A loop that ends where it started (a chord of no length) is decimated to within the
    tolerance of the loop."""
    angle = np.linspace(0.0, 2.0 * np.pi, 73)
    points = np.column_stack([100.0 * np.sin(angle), 100.0 * (1.0 - np.cos(angle))])
    keep = decimate(points, 2.0)
    assert keep[0] == 0 and keep[-1] == len(points) - 1
    assert 36 in keep  # the far side, 200 m from the start and end
    assert np.max(polyline_distance(points, points[keep])) <= 2.0


def test_the_sagitta_is_the_bulge_of_a_step_flown_at_the_largest_bank(scenario):
    """A step of s = V dT on the tightest turn, R = V^2 / (g tan phi_max), bulges from its
    chord by R (1 - cos(s / 2R)), which is s^2 / 8R to within (s / R)^2."""
    aircraft = scenario.aircraft
    step = aircraft.speed * scenario.flight.dt
    radius = aircraft.speed**2 / (9.80665 * math.tan(aircraft.max_bank))
    bulge = radius * (1.0 - math.cos(step / (2.0 * radius)))
    assert chord_sagitta(scenario) == pytest.approx(bulge, rel=1e-3)


@pytest.mark.parametrize("tolerance", [math.nan, math.inf, -math.inf, "2", None])
def test_a_tolerance_that_is_not_a_finite_number_is_refused(plan, tolerance):  # noqa: F811
    with pytest.raises(UserError, match="tolerance must be a number of metres"):
        mission_from_plan(plan, tolerance)


def test_a_plans_mission_has_no_takeoff_and_no_end_unless_asked(plan):  # noqa: F811
    mission = mission_from_plan(plan)
    assert (mission.takeoff, mission.end) == (False, None)
    commands = [item.command for item in mission.items()]
    assert commands == [mavlink.MAV_CMD_NAV_WAYPOINT] * (1 + len(mission.waypoints))


@pytest.mark.parametrize("end", [None, *ENDS])
def test_home_is_the_only_current_item(plan, tmp_path, end):  # noqa: F811
    """MISSION_ITEM's ``current`` is 1 for home, item 0, and 0 for every other item."""
    mission, wpl, _ = _files(plan, tmp_path, takeoff=True, end=end)
    expected = [1] + [0] * (len(wpl) - 1)
    assert [item.current for item in mission.items()] == expected
    assert [item.current for item in mission.wire_items()] == expected
    assert [wp.current for wp in wpl] == expected


def test_the_plan_keeps_the_home_position_to_a_ten_millionth_of_a_degree():
    """QGroundControl's home, like MISSION_ITEM_INT, is good to 1e-7 degrees (1 cm)."""
    home = _waypoint(60.1234567, -24.7654321, 0.0)
    mission = Mission(home, (_waypoint(60.1244567, -24.7664321, 150.0),), 2.0, 0.0, 25.0)
    planned = qgc_plan_dict(mission)["mission"]["plannedHomePosition"]
    assert planned == [60.1234567, -24.7654321, 0.0]


def test_a_mission_is_written_into_folders_made_for_it(plan, tmp_path):  # noqa: F811
    mission = mission_from_plan(plan)
    path = write_mission(mission, tmp_path / "new" / "deeper" / "m.plan", "plan")
    assert json.loads(path.read_text()) == qgc_plan_dict(mission)


def test_a_plan_of_two_samples_is_a_mission_of_home_and_one_waypoint(scenario, tmp_path):
    plan = plan_from_banks(scenario, np.zeros(1))  # noqa: F811 - the start and one step
    assert len(plan.x) == 2
    mission = export_plan(plan, tmp_path / "m.waypoints")
    assert [w.sample for w in (mission.home, *mission.waypoints)] == [0, 1]
    assert len(_mavwp(tmp_path / "m.waypoints")) == 2


def test_a_mission_that_cannot_be_written_says_why(plan, tmp_path):  # noqa: F811
    """The message gives the system's reason as a phrase, without errno's decoration."""
    mission = mission_from_plan(plan)
    folder = tmp_path / "m.waypoints"
    folder.mkdir()
    with pytest.raises(UserError) as error:
        write_mission(mission, folder, "waypoints")
    assert str(error.value) == f"{folder}: cannot write: Is a directory"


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
