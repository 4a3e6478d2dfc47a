"""``suav-sitl city import``: a scenario over a real district from GeoJSON or OpenStreetMap."""

from __future__ import annotations

import argparse
import datetime as dt
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from suav_sitl.commands.common import out_argument
from suav_sitl.errors import UserError

if TYPE_CHECKING:
    from suav_sitl.scenario import Scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("city", help="import a real district's buildings")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    run = actions.add_parser(
        "import",
        help="write a scenario over the buildings of a GeoJSON or OSM file",
        description="Read building footprints (GeoJSON Polygon/MultiPolygon features, or OSM "
        "building=* ways and multipolygons), give them heights, cover the tall ones with "
        "superquadrics and write a scenario file.",
    )
    run.add_argument("file", metavar="FILE", help=".geojson, .osm or .osm.pbf")
    run.add_argument(
        "--format",
        choices=("geojson", "osm"),
        default=None,
        help="the file's format (default: from its suffix)",
    )
    run.add_argument("--origin", metavar="LAT,LON", help="local frame origin (default: --start)")
    run.add_argument(
        "--bbox",
        metavar="S,W,N,E",
        help="keep buildings overlapping it [deg] (default: every building)",
    )
    run.add_argument("--start", metavar="LAT,LON", required=True, help="the flight's start [deg]")
    run.add_argument("--goal", metavar="LAT,LON", required=True, help="the flight's goal [deg]")
    run.add_argument(
        "--flight-height",
        type=float,
        default=None,
        metavar="H",
        help="h_0 [m] (default: the default scenario's)",
    )
    run.add_argument(
        "--margin",
        type=float,
        default=None,
        metavar="M",
        help="buildings below H - M are context only [m] (default: 5)",
    )
    run.add_argument(
        "--storey-height",
        type=float,
        default=3.0,
        metavar="M",
        help="height of a storey, for buildings with a level count [m]",
    )
    run.add_argument(
        "--default-height",
        type=float,
        default=None,
        metavar="M",
        help="height of buildings without height or level tags [m] (default: 10)",
    )
    run.add_argument(
        "--max-area-ratio",
        type=float,
        default=None,
        metavar="R",
        help="split covers until covered / footprint area <= R (default: 1.5)",
    )
    run.add_argument(
        "--skip-invalid",
        action="store_true",
        help="skip unusable polygons and heights with a warning",
    )
    run.add_argument(
        "--licence", default=None, help="the data's licence, for the header (default: none)"
    )
    run.add_argument("--name", default=None, help="scenario name (default: FILE's stem)")
    run.add_argument(
        "--date",
        default=None,
        metavar="YYYY-MM-DD",
        help="departure date (default: the default scenario's)",
    )
    run.add_argument(
        "--time",
        default=None,
        metavar="HH:MM",
        help="departure time (default: the default scenario's)",
    )
    run.add_argument(
        "--timezone",
        default=None,
        help="e.g. Europe/Helsinki: the SPA sun (default: none, the paper's solar-time sun)",
    )
    out_argument(
        run,
        "scenario file to write (default: FILE's stem + .toml)",
        None,
        "FILE",
        old="--output",
    )
    run.set_defaults(func=_import)


def _lat_lon(text: str | None, option: str) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise UserError(f"{option} {text!r}: must be LAT,LON in degrees") from None
    if not (-90 < lat < 90 and -180 <= lon <= 180):
        raise UserError(
            f"{option} {text!r}: outside WGS 84 (latitude -90..90, longitude -180..180)"
        )
    return lat, lon


def _bbox(text: str | None):
    if text is None:
        return None
    parts = text.split(",")
    if len(parts) != 4:
        raise UserError(f"--bbox {text!r}: must be S,W,N,E in degrees")
    return parts


def _when(args: argparse.Namespace) -> tuple[dt.date | None, dt.time | None]:
    try:
        date = dt.date.fromisoformat(args.date) if args.date else None
        time = dt.time.fromisoformat(args.time) if args.time else None
    except ValueError as error:
        raise UserError(f"--date/--time: {error}") from None
    return date, time


def _stem(path: Path) -> str:
    name = path.name
    for suffix in (".osm.pbf", ".osm.bz2", ".osm.gz", ".geojson", ".json", ".osm", ".pbf"):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return path.stem


def _import(args: argparse.Namespace) -> int:
    from suav_sitl.city import (
        check_clear,
        city_scenario_text,
        footprints_text,
        import_city,
        write_atomically,
    )
    from suav_sitl.geodesy import LocalFrame
    from suav_sitl.scenario import default_scenario

    start, goal = _lat_lon(args.start, "--start"), _lat_lon(args.goal, "--goal")
    origin = _lat_lon(args.origin, "--origin") or start
    height = default_scenario().flight.height if args.flight_height is None else args.flight_height
    date, time = _when(args)
    options = {
        k: v
        for k, v in {
            "margin": args.margin,
            "default_height": args.default_height,
            "max_area_ratio": args.max_area_ratio,
        }.items()
        if v is not None
    }
    city = import_city(
        args.file,
        origin,
        _bbox(args.bbox),
        format=args.format,
        flight_height=height,
        storey_height=args.storey_height,
        skip_invalid=args.skip_invalid,
        licence=args.licence,
        **options,
    )
    frame = LocalFrame(*origin)
    local = {
        label: tuple(float(v) for v in frame.to_local(*point, 0.0)[:2])
        for label, point in (("start", start), ("goal", goal))
    }
    check_clear(city, local, height)
    path = Path(args.file)
    name = args.name or _stem(path)
    main_text = city_scenario_text(
        city, local["start"], local["goal"], height, name, date, time, args.timezone
    )
    text = main_text + "\n" + footprints_text(city)
    _validate(text, name)
    output = Path(args.out) if args.out else Path(f"{_stem(path)}.toml")
    write_atomically(output, text)
    for warning in city.report.warnings:
        print(f"suav-sitl: warning: {warning}", file=sys.stderr)
    print(_summary(city, output))
    return 0


def _validate(text: str, name: str) -> Scenario:
    """Parse what is about to be written, as the loader will."""
    from suav_sitl.scenario import parse_scenario

    return parse_scenario(text, f"<{name}>")


def _summary(city, output: Path) -> str:
    report = city.report
    rules = ", ".join(f"{rule} {n}" for rule, n in report.height_rules.items())
    low = (
        ""
        if report.flight_height is None
        else (f" (lower than {report.flight_height - report.margin:g} m)")
    )
    worst = (
        f"{report.worst_area_ratio:.2f} ({report.worst_footprint})"
        if report.worst_footprint
        else "none (no obstacles)"
    )
    return "\n".join(
        [
            f"{report.path} ({report.format}): {report.polygons_read} polygons read",
            f"footprints        {len(city.footprints)}: {len(city.obstacles)} obstacles, "
            f"{len(city.context)} context{low}",
            f"superquadrics     {len(city.buildings)}",
            f"heights           {rules}",
            f"worst area ratio  {worst}, bound {report.max_area_ratio:g}",
            f"wrote {output}",
        ]
    )
