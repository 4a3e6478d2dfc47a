"""A flight log in rerun: the scene, the paths, the time series and the MAVLink log.

Everything is converted from the log (a :class:`~suav_sitl.record.FlightLog`), in the
``enu`` frame (x east, y north, z up; why, see :data:`VIEW_3D_TITLE`), on the timeline
``sim_time`` (a duration since departure); the flight's own entities are also on ``utc``,
the real time (the departure in UTC plus t). Entities:

- ``world/buildings/<name>``: each building's true superquadric surface (eq. 1) as a mesh;
  ``world/buildings/labels`` names them at their roofs.
- ``world/footprints/obstacles`` and ``world/footprints/context``: an imported city's real
  building outlines as prisms (only when the scenario has footprints).
- ``world/shadows/<name>``: the shadow region each building casts on the flight height,
  updated whenever the logged sun has moved by half a degree.
- ``world/plan/sunlit`` and ``world/plan/shadow``: the planned path (thin), and
  ``world/flight/sunlit``, ``world/flight/shadow``: the flown path (thick), split where the
  aircraft enters and leaves shadow.
- ``world/aircraft``: the aircraft (drawn 20 times its size) at its logged pose.
- ``world/sun``: an arrow from the aircraft toward the sun; grey when the aircraft is in
  shadow, so the building that blocks it can be seen on the arrow's way.
- ``world/wind``: an arrow from the aircraft along the wind there (where the air moves to),
  :data:`~suav_sitl.record.scene.SceneStyle.wind_arrow_scale` (10) m per m/s, labelled with
  the speed; none in still air.
- ``series/energy``, ``series/power``, ``series/bank``, ``series/shadow``, ``series/wind``:
  time series (the wind north, east and up, and the Dryden u, v, w thin, [m/s]).
- ``log/mavlink`` and ``log/events``: every MAVLink frame and the mission events as text;
  the periodic streams are at level DEBUG, which the default view filters out.
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from suav_sitl.record import scene
from suav_sitl.record.metadata import log_time_origin
from suav_sitl.record.reader import FlightLog
from suav_sitl.record.rerun_text import (
    EVENT_LEVEL,
    SHOWN_LEVELS,
    STREAM_LEVEL,
    TIMELINE,
    log_text,
)
from suav_sitl.record.scene import PALETTE, SCENE
from suav_sitl.sun import SunPosition

__all__ = [
    "APPLICATION_ID",
    "BLUEPRINT_ENTITIES",
    "EVENT_LEVEL",
    "SHOWN_LEVELS",
    "STREAM_LEVEL",
    "TIMELINE",
    "WIND_ENTITY",
    "default_blueprint",
    "log_to_rerun",
    "recording",
    "rerun_executable",
    "save_rrd",
    "screenshot",
    "serve_web",
    "spawn",
    "vulkan_missing",
]

APPLICATION_ID = "suav-sitl"

#: The entities the default blueprint shows (tests check that a saved view holds them).
BLUEPRINT_ENTITIES = (
    "world/buildings",
    "world/shadows",
    "world/plan",
    "world/flight",
    "world/aircraft",
    "world/sun",
    "series/energy",
    "series/power",
    "series/bank",
    "series/shadow",
    "series/wind",
    "log/mavlink",
)
#: The wind arrow, drawn only when the log's air moves.
WIND_ENTITY = "world/wind"


#: The 3-D view's title. Rerun's viewer turns its camera about an up axis and labels the
#: axes it draws x, y, z; the scene is drawn in ``enu`` (x east, y north, z up), a right-handed
#: z-up frame, so that "up" is up on screen. The project's local frame (x north, y east) is
#: left-handed seen from above and would draw the city mirrored.
VIEW_3D_TITLE = "flight in ENU: x east, y north, z up (the plan's x north is rerun's y)"

#: The stretch of the flight, as fractions of its duration, that the time panel selects and
#: loops over when the view opens (the aircraft in mid-flight, between the buildings).
MID_FLIGHT = (0.4, 0.6)


def _time_panel(log: FlightLog | None) -> rrb.TimePanel:
    """The time panel on ``sim_time``, playing a loop over the middle of the flight.

    Rerun 0.41's blueprint cannot place the time cursor itself: ``TimePanelBlueprint`` holds
    only ``state``, ``timeline``, ``playback_speed``, ``fps``, ``play_state``, ``loop_mode``
    and ``time_selection``. A selection with ``loop_mode="selection"`` and
    ``play_state="playing"`` brings the cursor into it at once. (A running viewer's cursor is
    set by ``rerun.experimental.ViewerClient.set_time``, as :func:`screenshot` does, or by a
    ``#when=TIMELINE@TIME`` fragment on the data source's URL; neither is in the blueprint.)
    """
    if log is None or log.step_count < 2:
        return rrb.TimePanel(state="collapsed", timeline=TIMELINE)
    t = log.channels["/control"]["t"]
    start, stop = (float(t[0] + f * (t[-1] - t[0])) for f in MID_FLIGHT)
    return rrb.TimePanel(
        state="collapsed",
        timeline=TIMELINE,
        time_selection=rr.encodings.AbsoluteTimeRange(
            min=rr.encodings.TimeInt(seconds=start), max=rr.encodings.TimeInt(seconds=stop)
        ),
        loop_mode="selection",
        play_state="playing",
    )


def default_blueprint(log: FlightLog | None = None) -> rrb.Blueprint:
    """The default layout: the 3-D scene on the left, time series and MAVLink on the right,
    the time panel looping over the middle of the flight (:data:`MID_FLIGHT`)."""
    eye = None
    if log is not None:
        flight = log.scenario.flight
        start = np.array([flight.start[1], flight.start[0]])
        goal = np.array([flight.goal[1], flight.goal[0]])
        middle = 0.5 * (start + goal)
        span = max(float(np.linalg.norm(goal - start)), 200.0)
        across = np.array([goal[1] - start[1], -(goal[0] - start[0])]) / max(span, 1e-9)
        position = middle - 0.55 * span * across - 0.35 * (goal - start)
        eye = rrb.EyeControls3D(
            position=[float(position[0]), float(position[1]), flight.height + 0.75 * span],
            look_target=[float(middle[0]), float(middle[1]), 0.5 * flight.height],
            eye_up=[0.0, 0.0, 1.0],
        )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name=VIEW_3D_TITLE, origin="world", eye_controls=eye),
            rrb.Vertical(
                rrb.TimeSeriesView(name="energy E_total [J]", origin="series/energy"),
                rrb.TimeSeriesView(name="power [W]", origin="series/power"),
                rrb.TimeSeriesView(name="bank [deg]", origin="series/bank"),
                rrb.TimeSeriesView(
                    name="in shadow",
                    origin="series/shadow",
                    axis_y=rrb.ScalarAxis(range=(-0.1, 1.1), zoom_lock=True),
                ),
                rrb.TimeSeriesView(name="wind at the aircraft [m/s]", origin="series/wind"),
                rrb.TextLogView(
                    name="MAVLink and events (DEBUG: the periodic streams)",
                    origin="log",
                    rows=rrb.archetypes.TextLogRows(filter_by_log_level=list(SHOWN_LEVELS)),
                ),
                row_shares=[1, 1, 1, 0.7, 1, 1.3],
            ),
            column_shares=[3, 2],
        ),
        _time_panel(log),
        collapse_panels=True,
    )


def _strips(points: np.ndarray, shadow: np.ndarray) -> tuple[list, list]:
    """Split a path into sunlit and shaded strips (each run shares its end point)."""
    sunlit, shaded = [], []
    for start, stop, value in scene.runs(shadow):
        strip = points[start : min(stop + 1, len(points))]
        if len(strip) >= 2:
            (shaded if value else sunlit).append(strip)
    return sunlit, shaded


def _log_path(rec: rr.RecordingStream, entity: str, points, shadow, width, colors) -> None:
    sunlit, shaded = _strips(points, np.asarray(shadow, dtype=bool))
    rec.log(f"{entity}/sunlit", rr.LineStrips3D(sunlit, radii=width, colors=colors[0]), static=True)
    rec.log(f"{entity}/shadow", rr.LineStrips3D(shaded, radii=width, colors=colors[1]), static=True)


def _mesh(mesh: scene.BuildingMesh | scene.FootprintMesh) -> rr.Mesh3D:
    return rr.Mesh3D(
        vertex_positions=mesh.vertices,
        triangle_indices=mesh.triangles,
        vertex_normals=mesh.normals,
        albedo_factor=mesh.color,
    )


def log_to_rerun(log: FlightLog, rec: rr.RecordingStream) -> None:
    """Send the whole log to a recording stream (see the module docstring for entities)."""
    scenario = log.scenario
    height = scenario.flight.height
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # Buildings, true shape, and their names at the roofs.
    tops = []
    for mesh in scene.building_meshes(scenario):
        building = mesh.building
        rec.log(
            f"world/buildings/{building.name}",
            _mesh(mesh),
            static=True,
        )
        tops.append([building.center[1], building.center[0], building.top + 8.0])
    if tops:
        rec.log(
            "world/buildings/labels",
            rr.Points3D(
                tops,
                radii=0.5,
                labels=[b.name for b in scenario.buildings],
                colors=(255, 255, 255, 255),
                show_labels=True,
            ),
            static=True,
        )
    for mesh in scene.footprint_meshes(scenario):
        kind = "obstacles" if mesh.obstacle else "context"
        rec.log(
            f"world/footprints/{kind}",
            _mesh(mesh),
            static=True,
        )
    flight = scenario.flight
    rec.log(
        "world/start_goal",
        rr.Points3D(
            [[flight.start[1], flight.start[0], height], [flight.goal[1], flight.goal[0], height]],
            radii=6.0,
            labels=["start", "goal"],
            colors=[PALETTE.start, PALETTE.goal],
            show_labels=True,
        ),
        static=True,
    )

    # Planned path.
    plan = log.plan
    if plan is not None:
        points = scene.local_to_enu(plan["x"], plan["y"], plan["z"])
        colors = (PALETTE.plan_sunlit, PALETTE.plan_shadow)
        _log_path(rec, "world/plan", points, plan["shadow"], 1.0, colors)

    if log.step_count:
        _log_flight(log, rec)
    log_text(log, rec)


#: The second timeline of the flight's entities: the real time, in UTC.
UTC_TIMELINE = "utc"


def _utc(log: FlightLog, t) -> np.ndarray | None:
    """The departure in UTC plus ``t`` [s], as datetime64[ns]; None where the departure
    cannot be dated (see ``metadata.log_time_origin``)."""
    origin = log_time_origin(log.scenario)
    if not origin:
        return None
    stamps = origin + np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    return stamps.astype("datetime64[ns]")


def _timelines(log: FlightLog, t: np.ndarray) -> list[rr.TimeColumn]:
    """The time columns of samples at ``t`` [s]: :data:`TIMELINE`, the time since departure,
    and :data:`UTC_TIMELINE`, the real time."""
    columns = [rr.TimeColumn(TIMELINE, duration=t)]
    utc = _utc(log, t)
    if utc is not None:
        columns.append(rr.TimeColumn(UTC_TIMELINE, timestamp=utc))
    return columns


def _set_times(rec: rr.RecordingStream, log: FlightLog, t: float) -> None:
    """Set both timelines of :func:`_timelines` to ``t`` [s]."""
    rec.set_time(TIMELINE, duration=t)
    utc = _utc(log, [t])
    if utc is not None:
        rec.set_time(UTC_TIMELINE, timestamp=utc[0])


def _log_flight(log: FlightLog, rec: rr.RecordingStream) -> None:
    scenario = log.scenario
    samples = log.samples
    t = samples["t"]
    times = _timelines(log, t)
    points = scene.local_to_enu(samples["x"], samples["y"], samples["z"])
    shadow = samples["shadow"]
    colors = (PALETTE.flight_sunlit, PALETTE.flight_shadow)
    _log_path(rec, "world/flight", points, shadow, 2.5, colors)

    # The aircraft at its pose (drawn SCENE.aircraft_scale times its real span).
    vertices, triangles = scene.aircraft_mesh(SCENE.aircraft_span * SCENE.aircraft_scale)
    rec.log(
        "world/aircraft",
        rr.Mesh3D(
            vertex_positions=vertices, triangle_indices=triangles, albedo_factor=PALETTE.aircraft
        ),
        static=True,
    )
    quaternions = scene.attitude_quaternion(samples["heading"], samples["bank"])
    rec.send_columns(
        "world/aircraft",
        indexes=times,
        columns=rr.Transform3D.columns(translation=points, quaternion=quaternions),
    )

    # The sun: an arrow from the aircraft toward it.
    sun = SunPosition(samples["sun_elevation"], samples["sun_azimuth"])
    north_east_up = np.asarray(sun.direction).reshape(-1, 3)
    toward = scene.local_to_enu(north_east_up[:, 0], north_east_up[:, 1], north_east_up[:, 2])
    rec.send_columns(
        "world/sun",
        indexes=times,
        columns=rr.Arrows3D.columns(
            origins=points,
            vectors=SCENE.sun_arrow_length * toward,
            colors=scene.path_colors(shadow, PALETTE.sun, PALETTE.sun_blocked),
            radii=[1.2] * len(t),
        ),
    )

    _log_wind_arrows(rec, times, points, samples)

    # Shadow regions at flight height, whenever the sun has moved enough.
    for k in scene.shadow_redraws(samples["sun_elevation"], samples["sun_azimuth"]):
        _set_times(rec, log, float(t[k]))
        position = SunPosition(samples["sun_elevation"][k], samples["sun_azimuth"][k])
        for building, polygon in scene.shadow_regions(scenario, position):
            entity = f"world/shadows/{building.name}"
            if len(polygon) == 0:
                rec.log(entity, rr.Clear(recursive=True))
                continue
            ring = polygon[:-1].copy()
            ring[:, 2] -= 0.5  # just under the paths, which fly at this height
            rec.log(
                entity,
                rr.Mesh3D(
                    vertex_positions=ring,
                    triangle_indices=scene.fan_triangles(len(ring)),
                    albedo_factor=PALETTE.shadow_fill,
                ),
                rr.LineStrips3D([polygon], radii=0.6, colors=PALETTE.shadow_edge),
            )
    rec.reset_time()

    # Time series.
    series = {
        "series/energy/flown": (samples["energy"], (255, 170, 0, 255)),
        "series/power/p_in": (samples["p_in"], (255, 200, 0, 255)),
        "series/power/p_out": (samples["p_out"], (220, 60, 60, 255)),
        "series/bank/flown": (np.degrees(samples["bank"]), (80, 200, 255, 255)),
        "series/bank/command": (np.degrees(samples["bank_command"]), (160, 160, 160, 255)),
        "series/shadow/in_shadow": (shadow.astype(float), PALETTE.flight_shadow),
        **{f"series/wind/{name}": (samples[field], color) for name, field, color in _WIND_SERIES},
    }
    plan = log.plan
    if plan is not None:
        series["series/energy/planned"] = (plan["energy"], (140, 140, 140, 255))
    for entity, (values, color) in series.items():
        name = entity.rsplit("/", 1)[1]
        # What was planned or commanded is drawn thin over what was flown, which it often
        # equals exactly.
        width = 1.2 if name in ("planned", "command") or name.startswith("turbulence") else 3.0
        rec.log(entity, rr.SeriesLines(colors=color, names=name, widths=width), static=True)
        index = times
        if entity == "series/energy/planned":
            index = _timelines(log, plan["t"])
        rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values))


#: The wind's time series: (name, flight record field, colour).
_WIND_SERIES = (
    ("north", "wind_north", (90, 230, 200, 255)),
    ("east", "wind_east", (230, 120, 220, 255)),
    ("up", "wind_up", (200, 200, 200, 255)),
    ("turbulence_u", "turbulence_u", (40, 150, 130, 255)),
    ("turbulence_v", "turbulence_v", (150, 70, 140, 255)),
    ("turbulence_w", "turbulence_w", (130, 130, 130, 255)),
)


def _log_wind_arrows(rec: rr.RecordingStream, times: list, points: np.ndarray, samples) -> None:
    """The wind at the aircraft as an arrow (see the module docstring); none in still air."""
    vectors = scene.wind_arrows(samples)
    if vectors is None:
        return
    speed = np.hypot(samples["wind_north"], samples["wind_east"])
    per = SCENE.wind_arrow_scale
    rec.send_columns(
        WIND_ENTITY,
        indexes=times,
        columns=rr.Arrows3D.columns(
            origins=points,
            vectors=vectors,
            colors=[PALETTE.wind] * len(points),
            radii=[1.2] * len(points),
            labels=[f"wind {v:.1f} m/s (arrow {per:g} m per m/s)" for v in speed],
        ),
    )


def recording(log: FlightLog) -> rr.RecordingStream:
    """A new, disconnected recording stream for this log."""
    return rr.RecordingStream(APPLICATION_ID, recording_id=f"{APPLICATION_ID}:{log.path.name}")


def save_rrd(log: FlightLog, path: str | Path) -> Path:
    """Convert a log to a ``.rrd`` file with the default blueprint (headless).

    The file is written beside ``path`` and renamed into place when it is whole, so an
    error on the way leaves no partial ``.rrd`` that looks complete."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    try:
        rec = recording(log)
        rec.save(partial, default_blueprint=default_blueprint(log))
        log_to_rerun(log, rec)
        rec.flush()
        rec.disconnect()
        partial.replace(path)
    finally:
        partial.unlink(missing_ok=True)
    return path


def rerun_executable() -> str:
    """The ``rerun`` viewer of this environment (next to the Python running us), or PATH's."""
    beside = Path(sys.executable).with_name("rerun")
    if beside.exists():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        from suav_sitl.errors import UserError

        raise UserError("the rerun viewer executable was not found (pip install rerun-sdk)")
    return found


def spawn(log: FlightLog) -> None:
    """Open the log in a new rerun viewer window (on a free port)."""
    rec = recording(log)
    rr.spawn(
        port=_free_tcp_port(),
        executable_path=rerun_executable(),
        default_blueprint=default_blueprint(log),
        recording=rec,
    )
    log_to_rerun(log, rec)
    rec.flush()


def serve_web(
    log: FlightLog,
    port: int = 9090,
    grpc_port: int | None = None,
    bind: str = "127.0.0.1",
    folder: str | Path | None = None,
):
    """Serve the log to a web viewer on ``bind:port``; returns ``(url, server)``.

    The flight is written to ``folder/flight.rrd`` (a temporary folder by default) and
    served by rerun's own viewer process (``rerun FILE --serve-web``), which hosts the web
    app on ``port`` and the data on gRPC ``grpc_port`` (a free one by default), both bound
    to ``bind``, loopback unless asked. ``server`` is that process (a ``subprocess.Popen``,
    in a process group of its own): the data source lives as long as it runs; stop it with
    :func:`stop_web_server`, which ends the whole group (the ``rerun`` command is a launcher
    whose viewer would outlive it).
    """
    import subprocess
    import tempfile

    folder = Path(folder or tempfile.mkdtemp(prefix="suav-sitl-web-"))
    rrd = save_rrd(log, folder / "flight.rrd")
    grpc_port = grpc_port or _free_tcp_port()
    server = subprocess.Popen(
        [rerun_executable(), str(rrd), "--serve-web", "--bind", bind]
        + ["--port", str(grpc_port), "--web-viewer-port", str(port)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    host = "localhost" if bind in ("127.0.0.1", "::1") else bind
    uri = f"rerun+http://{host}:{grpc_port}/proxy"
    return f"http://{host}:{port}/?url={uri}", server


def stop_web_server(server, timeout: float = 5.0) -> None:
    """Stop a :func:`serve_web` server and every process of its group: SIGTERM, then
    SIGKILL to what is left after ``timeout`` seconds."""
    import os
    import signal

    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(server.pid, sig)
        except ProcessLookupError:
            return  # the whole group is gone
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            server.poll()  # reap the launcher, so that only live processes count
            try:
                os.killpg(server.pid, 0)
            except ProcessLookupError:
                return
            time.sleep(0.05)


def screenshot(
    rrd: str | Path,
    png: str | Path,
    at: float | None = None,
    port: int | None = None,
    settle: float = 3.0,
) -> Path:
    """Render a ``.rrd`` in rerun's headless viewer and save a PNG of the whole window.

    ``at`` puts the time cursor there (s on ``sim_time``) and pauses; by default the viewer
    shows wherever it has got to.

    Needs a Vulkan adapter (a GPU driver, or Mesa's lavapipe software renderer from the
    ``mesa-vulkan-drivers`` package). Raises ``RuntimeError`` when the viewer cannot start.
    """
    from rerun.experimental import ViewerClient

    rrd, png = Path(rrd).resolve(), Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    viewer = ViewerClient.spawn(
        headless=True,
        port=port or _free_tcp_port(),
        hide_welcome_screen=True,
        executable_path=rerun_executable(),
    )
    try:
        viewer.open(str(rrd))
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            state = viewer.get_state()
            if not state.loading and state.active_recording:
                break
            time.sleep(0.2)
        if at is not None:
            viewer.set_time(TIMELINE, duration=float(at), play_state="paused")
        time.sleep(settle)  # let the software renderer paint the meshes
        viewer.save_screenshot(str(png))
    finally:
        viewer.quit()
    return png


_ICD_FOLDERS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")


def vulkan_missing() -> str | None:
    """Why rerun's headless viewer cannot render here, or None when a Vulkan driver is found.

    Looks for the Vulkan loader and at least one installable client driver (ICD) manifest,
    as the loader itself does; Debian's ``mesa-vulkan-drivers`` provides lavapipe.
    """
    import ctypes.util
    import os

    if ctypes.util.find_library("vulkan") is None:
        return "no Vulkan loader (libvulkan) is installed"
    listed = os.environ.get("VK_DRIVER_FILES") or os.environ.get("VK_ICD_FILENAMES")
    if listed:
        manifests = [p for p in listed.split(os.pathsep) if Path(p).exists()]
    else:
        manifests = [m for folder in _ICD_FOLDERS for m in Path(folder).glob("*.json")]
    if not manifests:
        return "no Vulkan driver (ICD) is installed; apt-get install mesa-vulkan-drivers"
    return None


def _free_tcp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]
