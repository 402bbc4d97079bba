"""Physically impossible plants, unbounded work and bad options are refused before any work,
with a reason in the configuration's terms (file, key path, value, why): many generated members
of each class.
"""
from __future__ import annotations

import argparse
import json
import math
import random
from pathlib import Path

import pytest
import yaml

from pneumo_twin.commands.common import (MAX_DWELL_AND_STOP, bounded_int, explain_unit_error,
                                         positive_float, positive_int, preflight_problems,
                                         validate_settings, work_problems)
from pneumo_twin.config import ConfigError, load_plant_text
from pneumo_twin.errors import DomainError
from pneumo_twin.models.measured import specific_energy_problem
from pneumo_twin.physics.constants import GAS_CONSTANT, STANDARD_GRAVITY

REPO = Path(__file__).resolve().parents[2]
DEFAULT = REPO / "config" / "plant.yaml"
RECORD = REPO / "records" / "tank_filling_synthetic.csv"
UNIT = "plant.machines[0].units[{}]"


@pytest.fixture(scope="module")
def default_mapping():
    text = DEFAULT.read_text().replace("../records/", f"{RECORD.parent}/")
    return json.loads(json.dumps(yaml.safe_load(text)))


def _plant(mapping):
    return load_plant_text(yaml.safe_dump(mapping), "plant.yaml")


def _problems(mapping):
    with pytest.raises(ConfigError) as raised:
        _plant(mapping)
    assert all("\n" not in p and p.startswith("plant.yaml: ") for p in raised.value.problems)
    return raised.value.problems


def _copy(mapping):
    return json.loads(json.dumps(mapping))


def test_supply_above_distribution_or_at_ambient_is_refused(default_mapping):
    rng = random.Random(1)
    for _ in range(10):
        mapping = _copy(default_mapping)
        p_d = rng.uniform(3e5, 1e6)
        mapping["plant"]["distribution_pressure"] = p_d
        machine = mapping["plant"]["machines"][0]
        machine["regulator"]["set_pressure"] = p_d * rng.uniform(0.8, 0.99)
        case = rng.randrange(3)
        if case == 0:
            machine["supply_pressure"] = p_d * rng.uniform(1.01, 3.0)
            key, words = "plant.machines[0].supply_pressure", "regulator cannot raise"
        elif case == 1:
            machine["supply_pressure"] = p_d * 0.9
            machine["regulator"]["set_pressure"] = p_d * rng.uniform(1.01, 2.0)
            key, words = "plant.machines[0].regulator.set_pressure", "cannot raise"
        else:
            machine["supply_pressure"] = rng.uniform(1e3, 101325.0)  # gauge written as abs
            key, words = "plant.machines[0].supply_pressure", "bar(g)"
        problems = _problems(mapping)
        assert any(p.startswith(f"plant.yaml: {key} = ") and words in p for p in problems), \
            problems


def test_loads_the_cylinder_cannot_move_are_refused_and_movable_ones_accepted(
        default_mapping):
    rng = random.Random(2)
    refused = accepted = 0
    for _ in range(24):
        mapping = _copy(default_mapping)
        index = rng.randrange(3)
        unit = mapping["plant"]["machines"][0]["units"][index]
        bore = rng.choice([0.001, 0.004, 0.01, 0.025, 0.05])
        unit["cylinder"]["bore"] = bore
        unit["load"] = {"moving_mass": rng.choice([0.1, 1.0, 10.0, 80.0]),
                        "coulomb_friction": rng.choice([0.0, 5.0, 50.0]),
                        "incline_deg": rng.choice([0.0, 45.0, 90.0, -90.0]),
                        "forces": [{"force": rng.choice([0.0, 100.0, 800.0]),
                                    "start_fraction": 0.3, "end_fraction": 1.0,
                                    "during": "forward"}]}
        load = unit["load"]
        p_s = mapping["plant"]["machines"][0]["regulator"]["set_pressure"]
        area = math.pi / 4 * bore ** 2
        gravity = load["moving_mass"] * STANDARD_GRAVITY * math.sin(
            math.radians(load["incline_deg"]))
        forward = (p_s - 101325.0) * area > gravity + load["coulomb_friction"] + \
            load["forces"][0]["force"]
        backward = (p_s - 101325.0) * area > -gravity + load["coulomb_friction"]
        key = f"{UNIT.format(index)}.cylinder.bore"
        if forward and backward:
            _plant(mapping)
            accepted += 1
            continue
        problems = _problems(mapping)
        stroke = "forward" if not forward else "backward"
        assert any(p.startswith(f"plant.yaml: {key} = ") and f"the {stroke} stroke" in p
                   and "cannot move" in p for p in problems), problems
        refused += 1
    assert refused > 5 and accepted > 5


def test_specific_energies_outside_what_a_compressor_can_need_are_refused(default_mapping):
    rng = random.Random(3)
    for _ in range(8):
        p, p1, t1 = rng.uniform(2e5, 1.5e6), rng.uniform(9e4, 1.1e5), rng.uniform(260, 320)
        minimum = GAS_CONSTANT * t1 * math.log(p / p1)
        assert specific_energy_problem(minimum * rng.uniform(1.01, 19.0), p, p1, t1) is None
        assert "isothermal" in specific_energy_problem(minimum * rng.uniform(0, 0.99), p, p1,
                                                       t1)
        assert "efficiency" in specific_energy_problem(minimum * rng.uniform(21, 1e6), p, p1,
                                                       t1)
    # Through the pre-flight: a tank volume off by orders of magnitude, either way.
    for volume in (1e-4, 7e-3, 70.0, 7e8):
        mapping = _copy(default_mapping)
        mapping["plant"]["compressor"]["specific_power"]["tank_volume"] = volume
        problems = preflight_problems(_plant(mapping), "plant.yaml", simulate=False)
        assert len(problems) == 1 and "plant.compressor.specific_power" in problems[0]
        assert "tank_volume" in problems[0], problems
    mapping = _copy(default_mapping)
    mapping["plant"]["distribution_pressure"] = 1.4e6  # beyond the record's range
    problems = preflight_problems(_plant(mapping), "plant.yaml", simulate=False)
    assert len(problems) == 1 and "1400000" in problems[0], problems


def test_cycles_the_offline_model_cannot_finish_are_refused_before_any_work(default_mapping):
    rng = random.Random(4)
    for _ in range(10):
        mapping = _copy(default_mapping)
        index = rng.randrange(3)
        cycle = mapping["plant"]["machines"][0]["units"][index]["work_cycle"]
        cycle["dwell_time"] = rng.choice([MAX_DWELL_AND_STOP + 1, 1e3, 1e7, 3.15e7])
        plant = _plant(mapping)
        problems = work_problems(plant, "plant.yaml")
        assert len(problems) == 1
        assert problems[0].startswith(f"plant.yaml: {UNIT.format(index)}.work_cycle.dwell_time")
        cycle["dwell_time"] = rng.uniform(0, MAX_DWELL_AND_STOP - cycle["stop_time"])
        assert work_problems(_plant(mapping), "plant.yaml") == []


def test_a_target_search_failure_is_told_in_the_configurations_terms(default_mapping):
    plant = _plant(default_mapping)
    machine = plant.machines[0]
    unit = machine.units[1]
    stalled = DomainError("max_velocity", 1.0, "in [0.001, 0.001] for unit '' (orifice beta "
                                               "from 1e-12 to 1e-5 m^3/(s Pa))")
    text = explain_unit_error(UNIT.format(1), unit, machine, stalled)
    assert text.startswith(f"{UNIT.format(1)}.work_cycle.forward_velocity_target = 1: ")
    assert "stalls at every throttle setting" in text and "unit_b" in text
    saturated = DomainError("max_velocity", 1.0, "in [0.5131, 0.5131] for unit '' (orifice "
                                                 "beta from 5.16e-07 to 1.03e-06 m^3/(s Pa))")
    text = explain_unit_error(UNIT.format(1), unit, machine, saturated)
    assert "forward_velocity_target = 1: must be <= 0.5131 m/s" in text
    assert "throttle fully open" in text
    too_slow = DomainError("max_velocity", 0.01, "in [0.05, 2.5] for unit '' (orifice alpha "
                                                 "from 1e-12 to 1e-5 m^3/(s Pa))")
    text = explain_unit_error(UNIT.format(1), unit, machine, too_slow)
    assert "backward_velocity_target = 0.01: must be >= 0.05 m/s" in text


@pytest.mark.parametrize("parse,good,bad", [
    (positive_int, ["1", "7", "100000"], ["0", "-1", "1.5", "1e3", "", "x", "nan"]),
    (positive_float, ["1", "0.001", "1e-9", "5"], ["0", "-0.1", "nan", "inf", "-inf", "x", ""]),
    (bounded_int(2, 10000), ["2", "10", "10000"], ["1", "10001", "1e8", "100000000", "x"]),
])
def test_argument_types_refuse_what_would_be_ignored_or_never_finish(parse, good, bad):
    parser = argparse.ArgumentParser(exit_on_error=False)
    parser.add_argument("--n", type=parse)
    for text in good:
        assert parser.parse_args(["--n", text]).n > 0
    for text in bad:
        with pytest.raises(argparse.ArgumentError, match="must be"):
            parser.parse_args([f"--n={text}"])


class _Param:
    """A stand-in with the attributes of ``nodes.params.Param`` the validation reads."""

    def __init__(self, name, default, floats=None, integers=None):
        self.name, self.default, self.floats, self.integers = name, default, floats, integers

    def range_text(self):
        return f"[{self.floats[0]:g}, {self.floats[1]:g}]" if self.floats else ""


_TABLES = {
    "actuator": [_Param("config", ""), _Param("unit", ""), _Param("rate", 100.0, (1.0, 1000.0)),
                 _Param("drop_every_n_draw", 0, integers=(0, 1000))],
    "distribution": [_Param("grid_spacing", 0.1, (0.01, 1.0)), _Param("supply_model", "")],
    "compressor": [_Param("rate", 10.0, (0.1, 100.0))],
    "controller": [_Param("cycles", 0, integers=(0, 10**9))],
}


def test_set_options_are_checked_against_the_nodes_parameters(default_mapping):
    plant = _plant(default_mapping)
    good = [("unit_a", "rate", 200.0), ("actuators", "rate", 50), ("distribution",
                                                                   "grid_spacing", 0.05),
            ("distribution", "supply_model", "ideal"), ("compressor", "rate", 1.0)]
    assert validate_settings(plant, good, _TABLES) == []
    bad = [("unit_a", "nosuch", 1), ("unit_z", "rate", 1.0), ("actuators", "rate", 0.0),
           ("actuators", "rate", "fast"), ("distribution", "grid_spacing", 0),
           ("compressor", "rate", math.nan), ("unit_b", "drop_every_n_draw", 1.5),
           ("unit_b", "unit", "x"), ("controller", "cycles", 5)]
    problems = validate_settings(plant, bad, _TABLES)
    assert len(problems) == len(bad)
    assert problems[0].startswith("--set unit_a:nosuch: actuator_node has no parameter")
    assert "no node 'unit_z'" in problems[1] and "unit_a" in problems[1]


@pytest.mark.ros
def test_set_options_against_the_real_node_tables(default_mapping):
    plant = _plant(default_mapping)
    assert validate_settings(plant, [("unit_a", "nosuch", 1)])[0].startswith(
        "--set unit_a:nosuch: actuator_node has no parameter 'nosuch'")
    assert validate_settings(plant, [("distribution", "grid_spacing", 0.0)])
    assert validate_settings(plant, [("unit_a", "lag_limit", 0.002)]) == []


@pytest.mark.slow
def test_a_load_that_would_move_faster_than_sound_is_refused(default_mapping):
    """A moving mass of micrograms with a fixed throttle: the model would report a piston at
    thousands of m/s; the pre-flight (and assess) refuse it, naming the mass."""
    rng = random.Random(5)
    mapping = _copy(default_mapping)
    machine = mapping["plant"]["machines"][0]
    machine["supply_model"] = "ideal"
    for key in ("regulator", "inlet_pipe", "vessel"):
        machine.pop(key)
    machine["units"] = machine["units"][:1]
    unit = machine["units"][0]
    unit.pop("supply_pipe")
    unit["work_cycle"].pop("forward_velocity_target")
    unit["throttle_beta"]["orifice"]["sonic_conductance"] = 5.55e-9
    for mass in (rng.uniform(1e-10, 1e-9), rng.uniform(0.5, 2.0)):
        unit["load"]["moving_mass"] = mass
        problems = preflight_problems(_plant(mapping), "plant.yaml")
        if mass < 1e-3:
            assert len(problems) == 1, problems
            assert problems[0].startswith(f"plant.yaml: {UNIT.format(0)}.load.moving_mass = ")
            assert "faster than sound" in problems[0]
        else:
            assert problems == []
