"""The shipped Foxglove layout (config/foxglove/pneumo-twin.json) refers to what the twin serves.

Its panels read message paths ``/topic.field``: every topic must be a twin topic of the default
plant (served alike by the bridge and found alike in a recorded bag, whose topics and schemas
are the same) and every field a numeric field of that topic's type; every unit of the plant has
its E_c, E_r and supply pressure; the mosaic shows every configured panel exactly once.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

LAYOUT = Path(__file__).resolve().parents[2] / "config" / "foxglove" / "pneumo-twin.json"
NUMERIC = {"float", "double", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
           "uint64", "float32", "float64"}


def mosaic_leaves(node):
    if isinstance(node, str):
        return [node]
    assert set(node) >= {"first", "second", "direction"}, node
    assert node["direction"] in ("row", "column")
    return mosaic_leaves(node["first"]) + mosaic_leaves(node["second"])


def field_type(msg_class, fields):
    """The rosidl type name of ``fields`` (a chain of names) in ``msg_class``."""
    import importlib

    for i, name in enumerate(fields):
        types = msg_class.get_fields_and_field_types()
        assert name in types, f"{msg_class.__name__} has no field {name}"
        kind = types[name]
        if i == len(fields) - 1:
            return kind
        package, _, type_name = kind.partition("/")
        msg_class = getattr(importlib.import_module(f"{package}.msg"), type_name)
    return None


@pytest.fixture(scope="module")
def layout():
    return json.loads(LAYOUT.read_text())


def test_every_panel_is_in_the_mosaic_once(layout):
    leaves = mosaic_leaves(layout["layout"])
    assert sorted(leaves) == sorted(layout["configById"])


def test_every_plotted_path_is_a_numeric_field_of_a_twin_topic(layout):
    from pneumo_twin.plant.recording import twin_topics
    from pneumo_twin.config import default_config_path, load_plant

    plant = load_plant(default_config_path())
    types = {name: msg_type for name, msg_type, _ in twin_topics(plant)}
    plotted = []
    for panel_id, config in layout["configById"].items():
        if panel_id.startswith("Plot!"):
            for path in config["paths"]:
                topic, _, fields = path["value"].partition(".")
                assert topic in types, f"{panel_id}: {topic} is not a twin topic"
                assert field_type(types[topic], fields.split(".")) in NUMERIC, path["value"]
                plotted.append(path["value"])
        elif panel_id.startswith("DiagnosticSummary!"):
            assert config["topicToRender"] == "/diagnostics"
    for machine, unit in plant.units():
        for field in ("cycle_report.energy", "cycle_report.energy_ratio",
                      "state.supply_pressure"):
            assert f"/{machine.name}/{unit.name}/{field}" in plotted
    assert "/plant/energy.average_power" in plotted
    assert "/plant/energy.cumulative_energy_kwh" in plotted


def test_the_layout_is_installed_with_the_package():
    from ament_index_python.packages import get_package_share_directory

    installed = Path(get_package_share_directory("pneumo_twin")) / "config" / "foxglove" / \
        LAYOUT.name
    assert json.loads(installed.read_text()) == json.loads(LAYOUT.read_text())
