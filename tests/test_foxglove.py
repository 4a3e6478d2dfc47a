"""``docs/foxglove-layout.json``: a Foxglove layout that Foxglove can read and that names only
what our logs hold.

The key sets below are those Foxglove Studio reads, from its source (github.com/foxglove/studio,
release v1.86.0, ``packages/studio-base/src``):

- the layout: ``LayoutData`` in ``context/CurrentLayoutContext/actions.ts``; a panel id is
  ``Type!anything`` (``getPanelTypeFromId`` in ``util/layout.ts``), the tree is
  react-mosaic's (``direction``, ``first``, ``second``, ``splitPercentage``), and a panel's
  title is its config's ``foxglovePanelTitle``;
- the panel types: ``panels/index.ts`` (the Log panel's type is still ``RosOut``);
- Map: ``Config`` in ``panels/Map/config.ts``; the schemas it draws, ``isSupportedSchema`` in
  ``panels/Map/support.ts``;
- 3D: ``RendererConfig`` in ``panels/ThreeDeeRender/IRenderer.ts``, ``CameraState`` in
  ``camera.ts``, frame settings keyed ``frame:<frame id>`` (``renderables/FrameAxes.ts``),
  ``LayerSettingsPose`` (``renderables/Poses.ts``) and ``LayerSettingsGrid``
  (``renderables/Grids.ts``);
- Plot: ``PlotConfig`` and ``PlotPath`` in ``panels/Plot/config.ts``, ``TimestampMethod`` in
  ``util/time.ts``, the message path grammar in ``packages/message-path/src/grammar.ne`` (a
  topic is ``/``-separated names of ``[A-Za-z0-9_-]``, then ``.field`` parts), and plottable
  values in ``panels/Plot/datum.ts`` (numbers and booleans);
- Log: ``Config`` in ``panels/Log/types.ts`` and the schemas of ``panels/Log/index.tsx``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from google.protobuf import descriptor_pb2, descriptor_pool
from google.protobuf.descriptor import FieldDescriptor
from mcap.reader import make_reader

from suav_sitl.plan import Plan
from suav_sitl.record import read_log
from suav_sitl.record.sample_flight import fly_and_record
from suav_sitl.record.steps import BODY_FRAME_ID
from suav_sitl.scenario import default_scenario

ROOT = Path(__file__).resolve().parents[1]
LAYOUT = ROOT / "docs" / "foxglove-layout.json"
PLAN_FILE = ROOT / "tests" / "fixtures" / "default-seed1-plan.json"
#: The panels the issue asks for: 3D, Map, Plot and Log (Foxglove's "RosOut" panel type).
PANEL_TYPES = {"3D", "map", "Plot", "RosOut"}

TITLE = "foxglovePanelTitle"
LAYOUT_KEYS = {"configById", "layout", "globalVariables", "playbackConfig", "userNodes"}
LAYOUT_OPTIONAL_KEYS = {"version"}
MOSAIC_KEYS = {"direction", "first", "second", "splitPercentage"}
CONFIG_KEYS = {
    "map": {
        "center",
        "customTileUrl",
        "disabledTopics",
        "followTopic",
        "layer",
        "topicColors",
        "zoomLevel",
        "maxNativeZoom",
    },
    "3D": {
        "cameraState",
        "followTf",
        "followMode",
        "scene",
        "publish",
        "transforms",
        "topics",
        "layers",
        "imageMode",
    },
    "Plot": {
        "paths",
        "minXValue",
        "maxXValue",
        "minYValue",
        "maxYValue",
        "showLegend",
        "legendDisplay",
        "showPlotValuesInLegend",
        "showXAxisLabels",
        "showYAxisLabels",
        "isSynced",
        "xAxisVal",
        "xAxisPath",
        "followingViewWidth",
        "sidebarDimension",
    },
    "RosOut": {"searchTerms", "minLogLevel", "topicToRender", "nameFilter"},
}
MAP_SCHEMAS = {"foxglove.LocationFix", "foxglove.GeoJSON"}
MAP_LAYERS = {"map", "satellite", "custom"}
CAMERA_KEYS = {
    "distance",
    "perspective",
    "phi",
    "target",
    "targetOffset",
    "targetOrientation",
    "thetaOffset",
    "fovy",
    "near",
    "far",
}
FOLLOW_MODES = {"follow-pose", "follow-position", "follow-none"}
SCENE_KEYS = {
    "enableStats",
    "backgroundColor",
    "labelScaleFactor",
    "ignoreColladaUpAxis",
    "meshUpAxis",
    "transforms",
    "syncCamera",
    "topicsVisible",
}
SCENE_TRANSFORM_KEYS = {
    "editable",
    "showLabel",
    "labelSize",
    "axisScale",
    "lineWidth",
    "lineColor",
    "enablePreloading",
}
POSE_KEYS = {
    "visible",
    "frameLocked",
    "type",
    "axisScale",
    "arrowScale",
    "color",
    "showCovariance",
    "covarianceColor",
}
ENTITY_KEYS = {"visible", "frameLocked", "showOutlines", "color", "selectedIdVariable"}
FRAME_KEYS = {"visible", "frameLocked", "xyzOffset", "rpyCoefficient"}
GRID_KEYS = {
    "visible",
    "frameLocked",
    "label",
    "instanceId",
    "layerId",
    "frameId",
    "size",
    "divisions",
    "lineWidth",
    "color",
    "position",
    "rotation",
}
PLOT_PATH_KEYS = {"value", "enabled", "color", "label", "timestampMethod", "showLine", "lineSize"}
TIMESTAMP_METHODS = {"receiveTime", "headerStamp"}
X_AXIS_VALUES = {"timestamp", "index", "custom", "currentCustom"}
LEGEND_DISPLAYS = {"floating", "top", "left", "none"}
MESSAGE_PATH = re.compile(r"(?P<topic>(?:/[A-Za-z0-9_-]*)+)(?P<fields>(?:\.[A-Za-z0-9_]+)*)")
PLOTTABLE = {
    FieldDescriptor.CPPTYPE_BOOL,
    FieldDescriptor.CPPTYPE_DOUBLE,
    FieldDescriptor.CPPTYPE_FLOAT,
    FieldDescriptor.CPPTYPE_INT32,
    FieldDescriptor.CPPTYPE_INT64,
    FieldDescriptor.CPPTYPE_UINT32,
    FieldDescriptor.CPPTYPE_UINT64,
    FieldDescriptor.CPPTYPE_ENUM,
}


@pytest.fixture(scope="module")
def layout() -> dict:
    return json.loads(LAYOUT.read_text())


@pytest.fixture(scope="module")
def log_path(tmp_path_factory) -> Path:
    plan = Plan.load(PLAN_FILE)
    path = tmp_path_factory.mktemp("foxglove") / "flight.mcap"
    return fly_and_record(path, default_scenario(), plan.samples["bank"][:-1], plan=plan)


@pytest.fixture(scope="module")
def log(log_path):
    return read_log(log_path)


@pytest.fixture(scope="module")
def descriptors(log_path) -> dict:
    """topic -> (schema name, protobuf message descriptor), read from the MCAP's own schemas."""
    with open(log_path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    out = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "protobuf"
        pool = descriptor_pool.DescriptorPool()
        for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            pool.Add(file)
        out[channel.topic] = (schema.name, pool.FindMessageTypeByName(schema.name))
    return out


def _leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def _branches(node) -> list[dict]:
    if isinstance(node, str):
        return []
    return [node, *_branches(node["first"]), *_branches(node["second"])]


def _panels(layout: dict, kind: str) -> list[dict]:
    return [c for k, c in layout["configById"].items() if k.split("!")[0] == kind]


def _paths(layout: dict) -> list[str]:
    """Every topic or message path (``/topic.field``) the layout's panels name."""
    paths = []
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        if kind == "3D":
            paths += list(config["topics"])
        elif kind == "map":
            paths += [config["followTopic"], *config["disabledTopics"], *config["topicColors"]]
        elif kind == "Plot":
            paths += [p["value"] for p in config["paths"]]
        elif kind == "RosOut":
            paths.append(config["topicToRender"])
    return paths


def _frames(log) -> set[str]:
    transforms = log.channels["/tf"]
    return set(transforms["parent_frame_id"]) | set(transforms["child_frame_id"])


def test_layout_has_the_panels_and_lays_them_all_out(layout):
    kinds = {panel_id.split("!")[0] for panel_id in layout["configById"]}
    assert kinds == PANEL_TYPES
    assert sorted(_leaves(layout["layout"])) == sorted(layout["configById"])
    plotted = {p["value"] for c in layout["configById"].values() for p in c.get("paths", [])}
    for path in ("/energy.energy", "/energy.p_in", "/control.bank", "/shadow.in_shadow"):
        assert path in plotted
    assert any(p.startswith("/wind.") for p in plotted)


def test_layout_has_foxgloves_layout_data_and_mosaic_tree(layout):
    assert LAYOUT_KEYS <= set(layout) <= LAYOUT_KEYS | LAYOUT_OPTIONAL_KEYS
    assert set(layout["playbackConfig"]) == {"speed"}
    assert isinstance(layout["globalVariables"], dict) and isinstance(layout["userNodes"], dict)
    leaves = _leaves(layout["layout"])
    assert len(leaves) == len(set(leaves))
    for leaf in leaves:
        kind, bang, name = leaf.partition("!")
        assert bang and name and kind in PANEL_TYPES, leaf
    for branch in _branches(layout["layout"]):
        assert {"direction", "first", "second"} <= set(branch) <= MOSAIC_KEYS
        assert branch["direction"] in {"row", "column"}
        assert 0 < branch.get("splitPercentage", 50) < 100


def test_every_panel_config_has_only_keys_foxglove_reads(layout):
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        assert set(config) <= CONFIG_KEYS[kind] | {TITLE}, panel_id
        assert isinstance(config.get(TITLE, ""), str)


def test_layout_names_only_topics_and_fields_the_log_has(layout, log):
    for path in _paths(layout):
        topic, _, field = path.partition(".")
        assert topic in log.schemas, path
        if field:
            assert field in log.channels[topic], path


def test_plot_paths_name_plottable_fields_of_the_logs_schemas(layout, descriptors):
    for panel in _panels(layout, "Plot"):
        assert panel["xAxisVal"] in X_AXIS_VALUES
        assert panel["legendDisplay"] in LEGEND_DISPLAYS
        for path in panel["paths"]:
            assert set(path) <= PLOT_PATH_KEYS and path["enabled"] is True
            assert path["timestampMethod"] in TIMESTAMP_METHODS
            match = MESSAGE_PATH.fullmatch(path["value"])
            assert match and match["fields"], path["value"]
            _, message = descriptors[match["topic"]]
            *parents, leaf = match["fields"][1:].split(".")
            for name in parents:
                message = message.fields_by_name[name].message_type
            field = message.fields_by_name[leaf]
            assert field.cpp_type in PLOTTABLE, path["value"]
            assert not field.is_repeated, path["value"]


def test_map_panel_follows_a_location_fix_topic(layout, descriptors):
    (panel,) = _panels(layout, "map")
    assert panel["layer"] in MAP_LAYERS
    assert descriptors[panel["followTopic"]][0] == "foxglove.LocationFix"
    for topic in [*panel["disabledTopics"], *panel["topicColors"]]:
        assert descriptors[topic][0] in MAP_SCHEMAS, topic
    assert panel["followTopic"] not in panel["disabledTopics"]
    assert all(re.fullmatch(r"#[0-9a-f]{6}", c) for c in panel["topicColors"].values())


def test_3d_panel_follows_the_body_frame_of_tf(layout, log):
    (panel,) = _panels(layout, "3D")
    assert panel["followTf"] == BODY_FRAME_ID
    assert set(log.channels["/tf"]["child_frame_id"]) == {BODY_FRAME_ID}
    assert panel["followMode"] in FOLLOW_MODES


def test_3d_panel_settings_are_foxgloves(layout, log, descriptors):
    (panel,) = _panels(layout, "3D")
    assert set(panel["cameraState"]) == CAMERA_KEYS
    assert set(panel["scene"]) <= SCENE_KEYS
    assert set(panel["scene"].get("transforms", {})) <= SCENE_TRANSFORM_KEYS
    frames = _frames(log)
    for key, settings in panel["transforms"].items():
        prefix, _, frame = key.partition(":")
        assert prefix == "frame" and frame in frames, key
        assert set(settings) <= FRAME_KEYS
    for layer in panel["layers"].values():
        assert layer["layerId"] == "foxglove.Grid" and set(layer) <= GRID_KEYS
        assert layer["frameId"] in frames
    for topic, settings in panel["topics"].items():  # a topic's layer is off unless visible
        schema = descriptors[topic][0]
        assert schema in {"foxglove.SceneUpdate", "foxglove.PoseInFrame"}, topic
        assert settings["visible"] is True
        if schema == "foxglove.PoseInFrame":
            assert set(settings) <= POSE_KEYS and settings.get("type", "axis") in {"axis", "arrow"}
        else:
            assert set(settings) <= ENTITY_KEYS


def test_log_panel_renders_a_foxglove_log_topic(layout, descriptors):
    (panel,) = _panels(layout, "RosOut")
    assert descriptors[panel["topicToRender"]][0] == "foxglove.Log"
    assert panel["minLogLevel"] in range(6) and panel["searchTerms"] == []
