"""Shared fixtures of the calibration tests: the default plant's unit_a and short synthetic
records made by the model (module docstring of pneumo_twin.models.record_replay)."""

import pytest

from pneumo_twin.config import default_config_path, load_plant, unit_by_name
from pneumo_twin.models.record_replay import SensorModel, synthetic_unit_record
from pneumo_twin.models.throttle_target import resolve_unit
from pneumo_twin.models.unit_record import read_unit_record, write_unit_record

SAG = 0.3e5   # [Pa] supply pressure sag after each switch


@pytest.fixture(scope="session")
def plant_unit():
    """(plant, machine, unit_a with its velocity target resolved)."""
    plant = load_plant(default_config_path())
    machine, unit = unit_by_name(plant, "unit_a")
    unit = resolve_unit(unit, plant.ambient, supply_pressure=machine.supply_pressure,
                        supply_temperature=machine.supply_temperature)
    return plant, machine, unit


def sagging_supply(nominal, switches):
    """p_s(t) [Pa abs] sagging by SAG after each switch."""
    import math

    def supply_pressure(t):
        return nominal - SAG * sum(math.exp(-(t - s) / 0.08) * (1.0 - math.exp(-(t - s) / 0.01))
                                   for s in switches if t > s)
    return supply_pressure


def make_record(path, unit, ambient, *, switches=(0.05, 0.55, 1.05), duration=1.2,
                supply_pressure=None, seed=1, sensor=SensorModel()):
    """Write a synthetic record of ``unit`` to ``path``; return (UnitRecord, truth traces)."""
    supply = supply_pressure or sagging_supply(6.25e5, switches)
    columns = synthetic_unit_record(unit, ambient, switch_times=switches, duration=duration,
                                    supply_pressure=supply, sensor=sensor, seed=seed)
    truth = columns.pop("truth")
    write_unit_record(path, comments=["test record"], ambient_pressure=ambient.pressure,
                      **columns)
    return read_unit_record(path, ambient_pressure=ambient.pressure, stroke=unit.stroke), truth
