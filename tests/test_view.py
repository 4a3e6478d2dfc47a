"""``suav-sitl view``: the rerun conversion, its blueprint, and a headless screenshot."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from suav_sitl.cli import main
from suav_sitl.record.rerun_view import BLUEPRINT_ENTITIES, vulkan_missing

EXAMPLE_LOG = Path(__file__).resolve().parents[1] / "logs" / "default-flight.mcap"
RERUN = Path(sys.executable).with_name("rerun")


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    path = tmp_path_factory.mktemp("view") / "flight.rrd"
    assert main(["view", str(EXAMPLE_LOG), "--save", str(path)]) == 0
    return path


def test_saved_view_passes_rerun_verify(rrd):
    result = subprocess.run([str(RERUN), "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_saved_view_holds_the_blueprint_entities(rrd):
    from rerun.chunk import RrdReader

    reader = RrdReader(str(rrd))
    entities = set(reader.store().schema().entity_paths())
    for entity in BLUEPRINT_ENTITIES:
        assert any(e.lstrip("/").startswith(entity) for e in entities), entity
    for name in ("T1", "T2", "L1"):
        assert f"/world/buildings/{name}" in entities


def test_saved_view_has_the_default_blueprint(rrd):
    from rerun.chunk import RrdReader

    reader = RrdReader(str(rrd))
    (blueprint,) = reader.blueprints()
    views = set()
    for chunk in reader.store(store=blueprint).stream().to_chunks():
        batch = chunk.to_record_batch()
        names = {n.rsplit(":", 1)[-1]: n for n in batch.schema.names}
        if "class_identifier" in names and "space_origin" in names:
            kind = batch.column(names["class_identifier"]).to_pylist()[0][0]
            origin = batch.column(names["space_origin"]).to_pylist()[0][0]
            views.add((kind, origin))
    assert views == {
        ("3D", "world"),
        ("TimeSeries", "series/energy"),
        ("TimeSeries", "series/power"),
        ("TimeSeries", "series/bank"),
        ("TimeSeries", "series/shadow"),
        ("TimeSeries", "series/wind"),
        ("TextLog", "log"),
    }


def test_view_of_a_missing_file_is_a_user_error(tmp_path, capsys):
    assert main(["view", str(tmp_path / "none.mcap"), "--save", str(tmp_path / "x.rrd")]) == 2
    assert "no such log" in capsys.readouterr().err


def test_spawn_without_a_display_is_a_user_error(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert main(["view", str(EXAMPLE_LOG)]) == 2
    assert "no display" in capsys.readouterr().err


@pytest.mark.skipif(vulkan_missing() is not None, reason=f"headless rerun: {vulkan_missing()}")
def test_screenshot_renders_the_view(tmp_path):
    from PIL import Image

    png = tmp_path / "view.png"
    assert main(["view", str(EXAMPLE_LOG), "--screenshot", str(png), "--at", "26"]) == 0
    image = np.asarray(Image.open(png).convert("RGB"))
    assert image.shape[0] >= 600 and image.shape[1] >= 800
    # Not a blank window: the buildings' grey and the path's orange are both on it.
    colors = image.reshape(-1, 3).astype(int)
    grey = np.all(np.abs(colors - [150, 156, 170]) < 40, axis=1) & (colors[:, 0] > 100)
    orange = (colors[:, 0] > 200) & (colors[:, 1] > 80) & (colors[:, 1] < 170) & (colors[:, 2] < 60)
    assert grey.mean() > 0.01 and orange.sum() > 200


def test_web_view_serves_the_flight_on_loopback_to_a_real_client(tmp_path):
    """``view --web``: rerun's own client (``rerun download``) connects to the served data
    source while it runs and receives the flight's entities; both ports are loopback only."""
    import socket
    import time
    import urllib.request

    from rerun.chunk import RrdReader

    from suav_sitl.record import read_log
    from suav_sitl.record.rerun_view import _free_tcp_port, serve_web, stop_web_server

    port, grpc_port = _free_tcp_port(), _free_tcp_port()
    url, server = serve_web(read_log(EXAMPLE_LOG), port, grpc_port, folder=tmp_path / "web")
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", grpc_port), 0.5).close()
                break
            except OSError:
                time.sleep(0.2)
        assert server.poll() is None
        assert urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5).status == 200
        with pytest.raises(OSError):  # not on the machine's other addresses
            other = socket.gethostbyname(socket.gethostname())
            if other.startswith("127."):
                raise OSError("no address but loopback to try")
            socket.create_connection((other, grpc_port), 0.5).close()
        out = tmp_path / "got"
        out.mkdir()
        source = url.split("?url=", 1)[1]
        client = subprocess.Popen([str(RERUN), "download", source, "-o", str(out)])
        time.sleep(8)  # the proxy streams on; take what arrived
        client.terminate()
        client.wait(10)
        assert server.poll() is None  # still serving after the client left
        got = next(out.glob("*.rrd"))  # cut off mid-stream: read it chunk by chunk
        with pytest.warns(match="no footer"):
            entities = {chunk.entity_path for chunk in RrdReader(str(got)).stream()}
        for entity in BLUEPRINT_ENTITIES:
            assert any(e.lstrip("/").startswith(entity) for e in entities), entity
    finally:
        stop_web_server(server)
    with pytest.raises(ProcessLookupError):  # nothing of the server's group is left
        os.killpg(server.pid, 0)


def _blueprint_columns(rrd, entity: str) -> dict:
    from rerun.chunk import RrdReader

    reader = RrdReader(str(rrd))
    (blueprint,) = reader.blueprints()
    columns = {}
    for chunk in reader.store(store=blueprint).stream().to_chunks():
        if str(chunk.entity_path).lstrip("/") == entity:
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                columns[name.rsplit(":", 1)[-1]] = batch.column(name).to_pylist()[0]
    return columns


def test_saved_view_opens_looping_over_mid_flight(rrd):
    from suav_sitl.record import read_log

    panel = _blueprint_columns(rrd, "time_panel")
    assert panel["timeline"] == ["sim_time"]
    assert panel["loop_mode"] == [2] and panel["play_state"] == [2]  # selection, playing
    (selection,) = panel["time_selection"]
    t = read_log(EXAMPLE_LOG).channels["/control"]["t"]
    assert t[0] < selection["min"] / 1e9 < selection["max"] / 1e9 < t[-1]
    assert selection["min"] / 1e9 > t[0] + 0.3 * (t[-1] - t[0])


def test_3d_view_title_says_its_frame_against_ours():
    from suav_sitl.record.rerun_view import VIEW_3D_TITLE

    assert "x east, y north" in VIEW_3D_TITLE and "x north" in VIEW_3D_TITLE.split(")")[0]


def test_a_conversion_that_fails_leaves_no_rrd(tmp_path, monkeypatch):
    from suav_sitl.record import read_log, rerun_view

    def broken(log, rec):
        raise KeyError("a field the log lacks")

    monkeypatch.setattr(rerun_view, "log_to_rerun", broken)
    with pytest.raises(KeyError):
        rerun_view.save_rrd(read_log(EXAMPLE_LOG), tmp_path / "v.rrd")
    assert list(tmp_path.iterdir()) == []


def test_the_view_of_an_aborted_run_says_so(tmp_path, capsys):
    from suav_sitl import dynamics
    from suav_sitl.record import FlightRecorder
    from suav_sitl.scenario import default_scenario

    scenario = default_scenario()
    log = tmp_path / "aborted.mcap"
    with FlightRecorder(log, scenario) as recorder:
        recorder.record_samples(dynamics.fly_banks(scenario, np.zeros(20)))
        recorder.mark_aborted("interrupted by SIGTERM")
    assert main(["view", str(log), "--save", str(tmp_path / "aborted.rrd")]) == 0
    out = capsys.readouterr().out
    assert "the run was aborted (interrupted by SIGTERM); showing what it holds" in out
