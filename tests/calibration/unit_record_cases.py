"""Synthetic unit records for the calibration tests (module docstring of
pneumo_twin.models.record_replay): a sagging supply pressure and a record writer."""

import math

from pneumo_twin.models.record_replay import SensorModel, synthetic_unit_record
from pneumo_twin.models.unit_record import read_unit_record, write_unit_record

SAG = 0.3e5   # [Pa] supply pressure sag after each switch


def sagging_supply(nominal, switches):
    """p_s(t) [Pa abs] sagging by SAG after each switch."""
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
