"""The plant configuration loader: the default plant loads; every bad input is one clear line."""

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pneumo_twin.config import ConfigError, default_config_path, load_plant, load_plant_text
from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import ValveWay

REPO = Path(__file__).resolve().parents[2]
DEFAULT = REPO / "config" / "plant.yaml"


@pytest.fixture(scope="module")
def default_mapping():
    # A JSON round trip unshares the mappings that YAML merge keys (<<: *unit_a) share.
    mapping = json.loads(json.dumps(yaml.safe_load(DEFAULT.read_text())))
    source = mapping["plant"]["compressor"]["specific_power"]
    source["record"] = str((DEFAULT.parent / source["record"]).resolve())
    return mapping


def test_default_plant_is_the_paper_rig():
    plant = load_plant(DEFAULT)
    assert default_config_path().resolve() == DEFAULT.resolve()
    units = [unit for _, unit in plant.units()]
    assert [unit.load_case for unit in units] == ["A", "B", "C"]
    for unit in units:
        assert unit.cylinder.bore == 0.025 and unit.cylinder.max_stroke == 0.3
        assert unit.directional_valve.sonic_conductance == pytest.approx(4.4043e-8)
        assert unit.directional_valve.critical_pressure_ratio == 0.27
    # unit_a is A_331 (s_es = 20 %): its stroke is 80 % of s_max.
    assert units[0].stroke == pytest.approx(0.24)
    assert units[1].load.incline_deg == 90.0
    assert units[2].load.forces[0].force == 100.0
    machine = plant.machines[0]
    assert machine.vessel.volume == pytest.approx(9.6e-3)
    assert machine.inlet_pipe.length == 8.0 and machine.inlet_pipe.inner_diameter == 0.025


def test_values_with_units_are_converted_to_si(default_mapping):
    mapping = copy.deepcopy(default_mapping)
    unit = mapping["plant"]["machines"][0]["units"][0]
    unit["cylinder"]["bore"] = "25 mm"
    unit["cylinder"]["dead_volume_alpha"] = "27 cm^3"
    mapping["plant"]["machines"][0]["supply_pressure"] = "6 bar(g)"
    plant = load_plant_text(yaml.safe_dump(mapping))
    machine, converted = plant.units()[0]
    assert converted.cylinder.bore == pytest.approx(0.025)
    assert converted.cylinder.dead_volume_alpha == pytest.approx(2.7e-5)
    assert machine.supply_pressure == pytest.approx(701325.0)


def _set(mapping, path, value):
    """Set (or delete, for value ``...``) the key at a dotted path with [i] list indices."""
    keys = []
    for part in path.split("."):
        name, _, rest = part.partition("[")
        keys.append(name)
        if rest:
            keys.append(int(rest.rstrip("]")))
    target = mapping
    for key in keys[:-1]:
        target = target[key]
    if value is ...:
        del target[keys[-1]]
    else:
        target[keys[-1]] = value


UNIT = "plant.machines[0].units[0]"

# (change to the default config, key path that the message must name, words of the constraint)
BAD_CHANGES = [
    ("missing key", f"{UNIT}.cylinder.bore", ..., f"{UNIT}.cylinder.bore", "required"),
    ("unknown key", f"{UNIT}.cylinder.colour", "red", f"{UNIT}.cylinder.colour", "unknown key"),
    ("negative volume", f"{UNIT}.cylinder.dead_volume_beta", -2.7e-5,
     f"{UNIT}.cylinder.dead_volume_beta", "> 0 m^3"),
    ("b above 1", f"{UNIT}.directional_valve.critical_pressure_ratio", 1.2,
     f"{UNIT}.directional_valve.critical_pressure_ratio", "in (0, 1)"),
    ("b zero", f"{UNIT}.throttle_alpha.orifice.critical_pressure_ratio", 0.0,
     f"{UNIT}.throttle_alpha.orifice.critical_pressure_ratio", "in (0, 1)"),
    ("m zero", f"{UNIT}.directional_valve.subsonic_index", 0.0,
     f"{UNIT}.directional_valve.subsonic_index", "in (0, 1]"),
    ("m above 1", f"{UNIT}.directional_valve.subsonic_index", 1.5,
     f"{UNIT}.directional_valve.subsonic_index", "in (0, 1]"),
    ("stroke larger than the cylinder", f"{UNIT}.work_cycle", {
        "stroke": 0.35, "dwell_time": 0.1, "forward_velocity_target": 1.0},
     f"{UNIT}.work_cycle.stroke", "<= cylinder.max_stroke"),
    ("negative dwell", f"{UNIT}.work_cycle.dwell_time", -0.1,
     f"{UNIT}.work_cycle.dwell_time", ">= 0 s"),
    ("non-numeric value", f"{UNIT}.load.moving_mass", "heavy",
     f"{UNIT}.load.moving_mass", "a number in kg"),
    ("wrong unit", f"{UNIT}.cylinder.bore", "6 bar", f"{UNIT}.cylinder.bore", "in m, not bar"),
    ("zero mass", f"{UNIT}.load.moving_mass", 0, f"{UNIT}.load.moving_mass", "> 0 kg"),
    ("bad choice", f"{UNIT}.heat_exchange.mode", "polytropic", f"{UNIT}.heat_exchange.mode",
     "one of isothermal, adiabatic, convective"),
    ("end-stop out of range", f"{UNIT}.work_cycle.end_stop_pct", 100.0,
     f"{UNIT}.work_cycle.end_stop_pct", "in [0, 100) %"),
    ("no target and no conductance", f"{UNIT}.work_cycle.forward_velocity_target", ...,
     f"{UNIT}.throttle_beta.orifice.sonic_conductance", "forward_velocity_target"),
    ("negative pressure", "plant.distribution_pressure", -3.0, "plant.distribution_pressure",
     "> 0 Pa"),
    ("list expected", "plant.machines", {"name": "m"}, "plant.machines", "a list of Machine"),
    ("missing record file", "plant.compressor.specific_power.record", "nowhere.csv",
     "plant.compressor.specific_power.record", "an existing file"),
    ("fractional degree", "plant.compressor.specific_power.fit_degree", 2.5,
     "plant.compressor.specific_power.fit_degree", "a whole number"),
    ("unknown friction law", "plant.machines[0].supply_pipe_friction", "colebrook",
     "plant.machines[0].supply_pipe_friction", "one of blasius, haaland, none"),
    ("negative wall coefficient", "plant.machines[0].supply_pipe_heat_exchange",
     {"mode": "convective", "heat_transfer_coefficient": -5.0},
     "plant.machines[0].supply_pipe_heat_exchange.heat_transfer_coefficient", ">= 0"),
]


@pytest.mark.parametrize("label,path,value,key,constraint", BAD_CHANGES,
                         ids=[case[0] for case in BAD_CHANGES])
def test_bad_value_names_key_and_constraint(default_mapping, label, path, value, key, constraint):
    mapping = copy.deepcopy(default_mapping)
    _set(mapping, path, value)
    with pytest.raises(ConfigError) as raised:
        load_plant_text(yaml.safe_dump(mapping), "bad.yaml")
    matching = [line for line in raised.value.problems if f"{key} =" in line]
    assert matching, raised.value.problems
    assert constraint in matching[0]
    assert matching[0].startswith("bad.yaml: ")


def test_every_problem_is_reported_not_just_the_first(default_mapping):
    mapping = copy.deepcopy(default_mapping)
    _set(mapping, f"{UNIT}.cylinder.bore", -1.0)
    _set(mapping, "plant.machines[0].units[2].load.moving_mass", "x")
    with pytest.raises(ConfigError) as raised:
        load_plant_text(yaml.safe_dump(mapping))
    assert len(raised.value.problems) == 2


@pytest.mark.parametrize("text,words", [
    ("", "empty"),
    ("plant: [unclosed\n", "invalid YAML (line"),
    ("machines: []\n", "single key 'plant'"),
])
def test_unusable_documents(text, words):
    with pytest.raises(ConfigError, match=None) as raised:
        load_plant_text(text, "bad.yaml")
    assert words in str(raised.value)


def test_parameter_sets_refuse_bad_values_when_built_in_code():
    with pytest.raises(DomainError, match="critical_pressure_ratio = 1.0: must be in"):
        ValveWay(sonic_conductance=4e-8, critical_pressure_ratio=1.0)
    with pytest.raises(DomainError, match="sonic_conductance"):
        ValveWay(sonic_conductance=-4e-8, critical_pressure_ratio=0.3)


CLI_CASES = [
    ("empty file", "", "empty"),
    ("invalid YAML", "plant: {name: [\n", "invalid YAML"),
    ("negative volume", None, "dead_volume_beta"),
]


@pytest.mark.slow
@pytest.mark.parametrize("label,text,words", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_command_exits_nonzero_with_one_line_and_no_traceback(tmp_path, default_mapping,
                                                              label, text, words):
    if text is None:
        mapping = copy.deepcopy(default_mapping)
        _set(mapping, f"{UNIT}.cylinder.dead_volume_beta", -1.0)
        text = yaml.safe_dump(mapping)
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    result = subprocess.run([sys.executable, "-m", "pneumo_twin", "check", str(path)],
                            capture_output=True, text=True, timeout=60,
                            env={**os.environ, "PYTHONPATH": _pythonpath()})
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and str(path) in lines[0]


@pytest.mark.slow
def test_command_accepts_the_default_plant():
    result = subprocess.run([sys.executable, "-m", "pneumo_twin", "check"],
                            capture_output=True, text=True, timeout=60,
                            env={**os.environ, "PYTHONPATH": _pythonpath()})
    assert result.returncode == 0, result.stderr
    assert "3 actuation unit(s)" in result.stdout


@pytest.mark.slow
def test_missing_file_is_one_line(tmp_path):
    result = subprocess.run([sys.executable, "-m", "pneumo_twin", "check",
                             str(tmp_path / "nope.yaml")], capture_output=True, text=True,
                            timeout=60, env={**os.environ, "PYTHONPATH": _pythonpath()})
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "cannot read" in result.stderr


def _pythonpath():
    return os.pathsep.join([str(REPO / "pneumo_twin"), os.environ.get("PYTHONPATH", "")])


def test_configuration_reference_is_current():
    from pneumo_twin.config_reference import reference_markdown
    committed = (REPO / "docs" / "configuration.md").read_text()
    assert committed == reference_markdown(), (
        "docs/configuration.md is stale: run "
        "`python -m pneumo_twin.config_reference > docs/configuration.md`")
