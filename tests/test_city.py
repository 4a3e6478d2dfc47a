"""City import: GeoJSON and OSM footprints -> heights -> superquadric covers -> scenario file.

The test files are written here from polygons in local metres (converted to WGS 84 with the
project's LocalFrame). Gamma is computed in this file from eq. 1 with the yaw, independently
of the library, and point-in-polygon tests use matplotlib's Path.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from suav_sitl.city import import_buildings, import_city
from suav_sitl.cli import main
from suav_sitl.geodesy import LocalFrame
from suav_sitl.scenario import load_scenario

ORIGIN = (60.17, 24.94)
FRAME = LocalFrame(*ORIGIN)


def reference_gamma(points, building):
    """Eq. 1 in the building's frame: u = dx cos(yaw) + dy sin(yaw), v = -dx sin + dy cos."""
    p = np.asarray(points, dtype=float)
    dx, dy, dz = (p[:, i] - building.center[i] for i in range(3))
    c, s = math.cos(building.yaw), math.sin(building.yaw)
    u, v = dx * c + dy * s, -dx * s + dy * c
    (a, b, cz), (d, e, f) = building.axes, building.exponents
    return (u / a) ** (2 * d) + (v / b) ** (2 * e) + (dz / cz) ** (2 * f)


def lonlat_ring(polygon):
    """A closed GeoJSON ring [[lon, lat], ...] of local (x north, y east) points [m]."""
    poly = np.asarray(polygon, dtype=float)
    lat, lon, _ = FRAME.to_geodetic(poly[:, 0], poly[:, 1])
    ring = [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]
    return [*ring, ring[0]]


def feature(polygon, holes=(), fid=None, **properties):
    rings = [lonlat_ring(polygon), *(lonlat_ring(h) for h in holes)]
    f = {"type": "Feature", "properties": properties}
    f["geometry"] = {"type": "Polygon", "coordinates": rings}
    if fid is not None:
        f["id"] = fid
    return f


def write_geojson(tmp_path, features, name="district.geojson"):
    path = tmp_path / name
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def rectangle(center, half_u, half_v, yaw_deg):
    yaw = math.radians(yaw_deg)
    u = np.array([math.cos(yaw), math.sin(yaw)])
    v = np.array([-math.sin(yaw), math.cos(yaw)])
    signs = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    return np.array([np.asarray(center) + su * half_u * u + sv * half_v * v for su, sv in signs])


L_SHAPE = [[0, 0], [40, 0], [40, 15], [15, 15], [15, 40], [0, 40]]
U_SHAPE = [[0, 0], [50, 0], [50, 40], [35, 40], [35, 12], [15, 12], [15, 40], [0, 40]]
SQUARE = [[0, 0], [60, 0], [60, 60], [0, 60]]
COURTYARD = [[15, 15], [15, 45], [45, 45], [45, 15]]


# ---------------------------------------------------------------------------------------------
# Covers contain their footprints
# ---------------------------------------------------------------------------------------------


def test_rotated_rectangle_is_one_rotated_superquadric(tmp_path):
    corners = rectangle((30.0, -20.0), 20.0, 10.0, 30.0)
    path = write_geojson(tmp_path, [feature(corners, height=60)])
    (building,) = import_buildings(path, ORIGIN)
    assert building.kind == "superquadric"
    assert math.degrees(building.yaw) == pytest.approx(30.0, abs=0.01)
    assert min(building.exponents) >= 3
    assert building.center[2] - building.axes[2] <= 0.0 and building.top >= 60.0
    rng = np.random.default_rng(1)
    heights = rng.uniform(0.0, 60.0, 400)
    uv = rng.uniform(-1, 1, (400, 2)) * [20.0, 10.0]
    yaw = math.radians(30.0)
    axis_u, axis_v = (
        np.array([math.cos(yaw), math.sin(yaw)]),
        np.array([-math.sin(yaw), math.cos(yaw)]),
    )
    xy = np.array([30.0, -20.0]) + uv[:, :1] * axis_u + uv[:, 1:] * axis_v
    inside = np.vstack(
        [
            np.column_stack([xy, heights]),
            np.column_stack([corners, np.zeros(4)]),
            np.column_stack([corners, np.full(4, 60.0)]),
        ]
    )
    assert reference_gamma(inside, building).max() <= 1.0
    # 25 % of the half side beyond each edge's middle, and 10 % beyond each corner, at the
    # widest section: outside.
    middles = rectangle((30.0, -20.0), 1.25 * 20.0, 0, 30.0)[[0, 1]]
    sides = rectangle((30.0, -20.0), 0, 1.25 * 10.0, 30.0)[[1, 2]]
    beyond = rectangle((30.0, -20.0), 1.1 * 20.0, 1.1 * 10.0, 30.0)
    outside = np.column_stack([np.vstack([middles, sides, beyond]), np.full(8, building.center[2])])
    assert reference_gamma(outside, building).min() > 1.0


@pytest.mark.parametrize(
    ("shape", "holes"),
    [(L_SHAPE, ()), (U_SHAPE, ()), (SQUARE, (COURTYARD,))],
    ids=["L", "U", "court"],
)
def test_every_point_of_a_footprint_lies_in_one_of_its_superquadrics(tmp_path, shape, holes):
    path = write_geojson(tmp_path, [feature(shape, holes, fid="b", height=80)])
    city = import_city(path, ORIGIN)
    (footprint,) = city.footprints
    assert len(city.buildings) >= 2
    assert footprint.area_ratio <= 1.5
    assert city.report.worst_area_ratio == footprint.area_ratio
    outline = MplPath(footprint.polygon)
    rng = np.random.default_rng(7)
    low, high = footprint.polygon.min(axis=0), footprint.polygon.max(axis=0)
    xy = rng.uniform(low, high, (4000, 2))
    keep = outline.contains_points(xy)
    for hole in footprint.holes:
        keep &= ~MplPath(hole).contains_points(xy)
    xy = np.vstack([xy[keep], footprint.polygon])
    points = np.column_stack([xy, rng.uniform(0.0, 80.0, len(xy))])
    values = np.min([reference_gamma(points, b) for b in city.buildings], axis=0)
    assert values.max() <= 1.0


def test_multipolygon_parts_become_footprints(tmp_path):
    parts = [[lonlat_ring(rectangle((0, 0), 10, 5, 0))], [lonlat_ring(rectangle((50, 0), 8, 8, 0))]]
    f = {"type": "Feature", "id": "m", "properties": {"height": 30}}
    f["geometry"] = {"type": "MultiPolygon", "coordinates": parts}
    city = import_city(write_geojson(tmp_path, [f]), ORIGIN)
    assert [fp.name for fp in city.footprints] == ["m-0", "m-1"]
    assert [b.name for b in city.buildings] == ["m-0", "m-1"]


# ---------------------------------------------------------------------------------------------
# Heights and low buildings
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("properties", "height", "rule"),
    [
        ({"height": "25"}, 25.0, "height"),
        ({"height": "25 m"}, 25.0, "height"),
        ({"height": "25.5m"}, 25.5, "height"),
        ({"height": "82 ft"}, 82 * 0.3048, "height"),
        ({"height": 30, "building:levels": 2}, 30.0, "height"),
        ({"building:levels": "4"}, 12.0, "levels"),
        ({"building:levels": "4", "roof:levels": "1"}, 15.0, "levels"),
        ({"num_floors": 5}, 15.0, "levels"),
        ({"building": "yes"}, 10.0, "default"),
    ],
)
def test_height_rules(tmp_path, properties, height, rule):
    path = write_geojson(tmp_path, [feature(SQUARE, **properties)])
    city = import_city(path, ORIGIN, storey_height=3.0, default_height=10.0)
    (footprint,) = city.footprints
    assert footprint.height == pytest.approx(height)
    assert footprint.height_rule == rule
    assert city.report.height_rules[rule] == 1
    assert sum(city.report.height_rules.values()) == 1


def test_low_buildings_are_context_without_superquadrics(tmp_path):
    low = feature(rectangle((0, 0), 10, 10, 0), fid="low", height=44.9)
    tall = feature(rectangle((100, 0), 10, 10, 0), fid="tall", height=45.0)
    city = import_city(write_geojson(tmp_path, [low, tall]), ORIGIN, flight_height=50, margin=5)
    assert [(f.name, f.obstacle) for f in city.footprints] == [("low", False), ("tall", True)]
    assert [b.name for b in city.buildings] == ["tall"]
    assert city.footprints[0].buildings == ()


def test_bbox_keeps_the_buildings_that_overlap_it(tmp_path):
    near = feature(rectangle((0, 0), 10, 10, 0), fid="near", height=40)
    far = feature(rectangle((3000, 0), 10, 10, 0), fid="far", height=40)
    lat, lon, _ = FRAME.to_geodetic(np.array([-100.0, 100.0]), np.array([-100.0, 100.0]))
    bbox = (lat[0], lon[0], lat[1], lon[1])
    city = import_city(write_geojson(tmp_path, [near, far]), ORIGIN, bbox)
    assert [f.name for f in city.footprints] == ["near"]


# ---------------------------------------------------------------------------------------------
# OpenStreetMap XML (pyosmium)
# ---------------------------------------------------------------------------------------------


def osm_xml(ways, relations=()):
    """OSM XML of ways [(id, local points, tags, closed)] and relations [(id, [(way, role)],
    tags)]; node ids are numbered from 1."""
    nodes, way_lines, node_id = [], [], 0
    ids_of: dict[int, list[int]] = {}
    for way_id, points, tags, closed in ways:
        lat, lon, _ = FRAME.to_geodetic(np.array(points)[:, 0], np.array(points)[:, 1])
        refs = []
        for la, lo in zip(lat, lon, strict=True):
            node_id += 1
            nodes.append(f' <node id="{node_id}" version="1" lat="{la:.7f}" lon="{lo:.7f}"/>')
            refs.append(node_id)
        ids_of[way_id] = refs + refs[:1] if closed else refs
        body = "".join(f'<nd ref="{r}"/>' for r in ids_of[way_id])
        body += "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        way_lines.append(f' <way id="{way_id}" version="1">{body}</way>')
    for rel_id, members, tags in relations:
        body = "".join(f'<member type="way" ref="{w}" role="{role}"/>' for w, role in members)
        body += "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        way_lines.append(f' <relation id="{rel_id}" version="1">{body}</relation>')
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="test">']
    return "\n".join([*lines, *nodes, *way_lines, "</osm>"]) + "\n"


def test_osm_ways_and_multipolygons(tmp_path):
    pytest.importorskip("osmium")
    text = osm_xml(
        [
            (
                10,
                rectangle((0, 0), 20, 10, 30).tolist(),
                {"building": "yes", "height": "82 ft"},
                True,
            ),
            (11, rectangle((200, 0), 10, 10, 0).tolist(), {"building": "yes"}, False),
            (12, SQUARE, {}, True),
            (13, COURTYARD, {}, True),
            (14, rectangle((-200, 0), 5, 5, 0).tolist(), {"building": "no"}, True),
        ],
        [
            (
                20,
                [(12, "outer"), (13, "inner")],
                {"type": "multipolygon", "building": "office", "building:levels": "10"},
            )
        ],
    )
    path = tmp_path / "district.osm"
    path.write_text(text)
    city = import_city(path, ORIGIN)
    names = {f.name: f for f in city.footprints}
    assert set(names) == {"way-10", "relation-20"}
    assert names["way-10"].height == pytest.approx(82 * 0.3048)
    assert len(names["relation-20"].holes) == 1 and names["relation-20"].height == 30.0
    assert city.report.height_rules == {"height": 1, "levels": 1, "default": 0}
    assert "ODbL" in city.report.licence
    assert any("way 11" in w for w in city.report.warnings)


# ---------------------------------------------------------------------------------------------
# Through the CLI: the scenario file, and bad input as one line and status 2
# ---------------------------------------------------------------------------------------------


def start_goal(x_start=-150.0, x_goal=150.0):
    lat, lon, _ = FRAME.to_geodetic(np.array([x_start, x_goal]), np.array([0.0, 80.0]))
    return f"{lat[0]:.7f},{lon[0]:.7f}", f"{lat[1]:.7f},{lon[1]:.7f}"


def run_import(file, *extra, start=None, goal=None, output):
    default_start, default_goal = start_goal()
    args = ["city", "import", str(file), "--start", start or default_start]
    args += ["--goal", goal or default_goal, "-o", str(output), *extra]
    return main(args)


def test_cli_writes_a_scenario_that_loads(tmp_path, capsys):
    features = [
        feature(rectangle((0, 0), 20, 10, 30), fid="r", height=70),
        feature(L_SHAPE, fid="l", **{"building:levels": 30}),
        feature(rectangle((0, 100), 8, 8, 0), fid="low", height=10),
    ]
    path, out = write_geojson(tmp_path, features), tmp_path / "city.toml"
    origin = f"{ORIGIN[0]},{ORIGIN[1]}"
    assert run_import(path, "--origin", origin, "--flight-height", "60", output=out) == 0
    printed = capsys.readouterr().out
    assert "footprints        3: 2 obstacles, 1 context" in printed
    assert "heights           height 2, levels 1, default 0" in printed
    assert "worst area ratio" in printed
    text = out.read_text()
    assert "district.geojson" in text and "Data licence" in text
    data = tomllib.loads(text)
    assert [f["name"] for f in data["footprints"]] == ["r", "l", "low"]
    assert [f["obstacle"] for f in data["footprints"]] == [True, True, False]
    assert len(data["footprints"][0]["polygon"]) == 4  # no repeated last point
    scenario = load_scenario(out)
    assert scenario.site.latitude_deg == pytest.approx(ORIGIN[0])
    assert scenario.flight.height == 60.0
    assert scenario.buildings[0].name == "r"
    assert math.degrees(scenario.buildings[0].yaw) == pytest.approx(30.0, abs=0.01)
    assert {b.kind for b in scenario.buildings} == {"superquadric"}
    assert [f.name for f in scenario.footprints] == ["r", "l", "low"]
    assert [f.obstacle for f in scenario.footprints] == [True, True, False]


def test_courtyards_are_written_and_read_back(tmp_path):
    courtyard = feature(SQUARE, holes=(COURTYARD,), fid="court", height=200)
    path, out = write_geojson(tmp_path, [courtyard]), tmp_path / "court.toml"
    assert run_import(path, "--origin", f"{ORIGIN[0]},{ORIGIN[1]}", output=out) == 0
    (footprint,) = load_scenario(out).footprints
    assert len(footprint.polygon) == 4 and len(footprint.holes) == 1
    hole = np.array(footprint.holes[0])
    expected = np.array(COURTYARD, dtype=float)
    # The hole's corners come back in local metres, as imported (to the written mm).
    assert np.max(np.min(np.hypot(*(hole[:, None, :] - expected[None]).T), axis=0)) < 0.01


def test_cli_osm_header_names_the_licence(tmp_path):
    pytest.importorskip("osmium")
    path, out = tmp_path / "d.osm", tmp_path / "d.toml"
    path.write_text(osm_xml([(1, SQUARE, {"building": "yes", "height": "200"}, True)]))
    assert run_import(path, output=out) == 0
    assert "© OpenStreetMap contributors, ODbL" in out.read_text()


def test_cli_skip_invalid_warns_naming_the_feature(tmp_path, capsys):
    bowtie = feature([[0, 0], [20, 20], [20, 0], [0, 20]], height=30)
    good = feature(rectangle((0, 100), 10, 10, 0), height=30)
    path, out = write_geojson(tmp_path, [bowtie, good]), tmp_path / "s.toml"
    assert run_import(path, "--skip-invalid", "--flight-height", "20", output=out) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "feature 0" in err[0] and "self-intersecting" in err[0]
    assert len(tomllib.loads(out.read_text())["footprints"]) == 1


def _geometry(coordinates, kind="Polygon", **properties):
    return [
        {
            "type": "Feature",
            "properties": properties,
            "geometry": {"type": kind, "coordinates": coordinates},
        }
    ]


BOX = lonlat_ring(rectangle((0, 0), 10, 10, 0))
BAD_CASES = {
    "not-geojson": ("notes.txt", "hello", "not a GeoJSON or OpenStreetMap file"),
    "bad-json": ("d.geojson", "{nope", "invalid JSON"),
    "empty-polygon": ("d.geojson", _geometry([]), "feature 0: empty polygon"),
    "not-closed": ("d.geojson", _geometry([BOX[:-1]]), "feature 0: polygon not closed"),
    "self-intersecting": (
        "d.geojson",
        _geometry([lonlat_ring([[0, 0], [20, 20], [20, 0], [0, 20]])]),
        "feature 0: self-intersecting",
    ),
    "outside-wgs84": (
        "d.geojson",
        _geometry([[[2.7e6, 6.6e6], [2.7e6, 6.7e6], [2.8e6, 6.7e6], [2.7e6, 6.6e6]]]),
        "outside WGS 84",
    ),
    "negative-height": ("d.geojson", _geometry([BOX], height=-3), "height = -3 is negative"),
    "height-not-number": ("d.geojson", _geometry([BOX], height="tall"), "is not a number"),
    "levels-not-number": (
        "d.geojson",
        _geometry([BOX], **{"building:levels": "3;4"}),
        "is not a number",
    ),
    "bad-osm": ("d.osm", "<osm><node", "not a readable OpenStreetMap file"),
}


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_cli_bad_input_is_one_line_and_status_2(tmp_path, capsys, case):
    name, content, problem = BAD_CASES[case]
    if name.endswith(".osm"):
        pytest.importorskip("osmium")
    path, out = tmp_path / name, tmp_path / "s.toml"
    path.write_text(
        content
        if isinstance(content, str)
        else json.dumps({"type": "FeatureCollection", "features": content})
    )
    assert run_import(path, output=out) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("suav-sitl: error: ") and problem in lines[0], lines[0]
    assert str(path) in lines[0]
    assert not out.exists() and captured.out == ""


def test_cli_empty_bbox_start_and_goal_inside(tmp_path, capsys):
    path = write_geojson(tmp_path, [feature(rectangle((0, 0), 30, 30, 0), fid="hall", height=90)])
    out = tmp_path / "s.toml"
    assert run_import(path, "--bbox", "10,10,11,11", output=out) == 2
    assert "no buildings inside bbox 10,10,11,11" in capsys.readouterr().err
    inside = start_goal(0.0)[0]
    for option in ("start", "goal"):
        kwargs = {option: inside}
        origin = f"{ORIGIN[0]},{ORIGIN[1]}"
        assert (
            run_import(path, "--origin", origin, "--flight-height", "60", output=out, **kwargs) == 2
        )
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and f"{option} (" in err[0] and "inside building 'hall'" in err[0]
    assert not out.exists()
    # Under a building lower than the flight height the aircraft is clear of it.
    assert run_import(path, "--origin", f"{ORIGIN[0]},{ORIGIN[1]}", start=inside, output=out) == 0


def test_osm_pbf_reads_like_xml(tmp_path):
    osmium = pytest.importorskip("osmium")
    xml, pbf = tmp_path / "d.osm", tmp_path / "d.osm.pbf"
    xml.write_text(osm_xml([(5, L_SHAPE, {"building": "yes", "building:levels": "20"}, True)]))
    writer = osmium.SimpleWriter(str(pbf))
    for entity in osmium.FileProcessor(str(xml)):
        writer.add(entity)
    writer.close()
    city = import_city(pbf, ORIGIN)
    assert [f.name for f in city.footprints] == ["way-5"]
    assert city.footprints[0].height == 60.0 and len(city.buildings) >= 2


def test_missing_pyosmium_is_one_clear_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(__import__("sys").modules, "osmium", None)
    path, out = tmp_path / "d.osm", tmp_path / "s.toml"
    path.write_text(osm_xml([(1, SQUARE, {"building": "yes"}, True)]))
    assert run_import(path, output=out) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "pip install 'suav-sitl[osm]'" in err[0]


def test_a_roof_of_no_height_is_left_out_with_a_warning(tmp_path, capsys):
    features = [
        feature(rectangle((0, 0), 20, 10, 30), fid="tower", height=200),
        feature(rectangle((0, 100), 8, 8, 0), fid="carport", height=0),
    ]
    path, out = write_geojson(tmp_path, features), tmp_path / "city.toml"
    assert run_import(path, "--origin", f"{ORIGIN[0]},{ORIGIN[1]}", output=out) == 0
    assert "carport" in capsys.readouterr().err
    assert [f.name for f in load_scenario(out).footprints] == ["tower"]


@pytest.mark.parametrize(
    "option",
    [
        ["--margin", "-50"],
        ["--storey-height", "0"],
        ["--default-height", "-1"],
        ["--max-area-ratio", "1.0"],
        ["--flight-height", "0"],
    ],
)
def test_options_out_of_range_get_one_line(tmp_path, capsys, option):
    path = write_geojson(tmp_path, [feature(rectangle((0, 0), 20, 10, 30), height=200)])
    assert run_import(path, *option, output=tmp_path / "city.toml") == 2
    err = capsys.readouterr().err.strip()
    assert "out of range" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "city.toml").exists()


def test_an_output_that_cannot_be_written_gets_one_line(tmp_path, capsys):
    path = write_geojson(tmp_path, [feature(rectangle((0, 0), 20, 10, 30), height=200)])
    assert run_import(path, output=tmp_path / "new" / "city.toml") == 0  # folders are made
    (tmp_path / "a-file").write_text("")
    assert run_import(path, output=tmp_path / "a-file" / "city.toml") == 2
    err = capsys.readouterr().err.strip()
    assert "cannot write" in err and len(err.splitlines()) == 1


def test_the_written_scenario_is_readable_by_others(tmp_path):
    path = write_geojson(tmp_path, [feature(rectangle((0, 0), 20, 10, 30), height=200)])
    out = tmp_path / "city.toml"
    assert run_import(path, output=out) == 0
    assert out.stat().st_mode & 0o044  # not the temporary file's private 0600


def test_no_point_on_the_east_edge_of_a_rings_box_is_inside_it():
    """A ring's inside lies in x_min <= x < x_max (the even-odd rule's half-open box). The
    crossing of a slanted edge can round past the edge's end, and a point at the east-most
    vertex's x, one ulp above it, was then counted inside."""
    from suav_sitl.city.geometry import points_in_ring

    ring = np.array([[-1.783, 15.914], [4.467, -18.971], [-4.649, 22.118]])
    assert not points_in_ring(np.array([[4.467, np.nextafter(-18.971, 0.0)]]), ring)[0]
    assert points_in_ring(ring.mean(axis=0, keepdims=True), ring)[0]  # its centroid is inside
    rng = np.random.default_rng(2)
    for _ in range(2000):
        ring = np.round(rng.uniform(-50.0, 50.0, size=(int(rng.integers(3, 7)), 2)), 3)
        east = int(np.argmax(ring[:, 0]))
        x_max, y_east = ring[east]
        ys = [np.nextafter(y_east, d) for d in (-np.inf, np.inf)]
        ys += list(rng.uniform(ring[:, 1].min(), ring[:, 1].max(), size=8))
        points = np.column_stack([np.full(len(ys), x_max), ys])
        assert not points_in_ring(points, ring).any(), ring.tolist()
