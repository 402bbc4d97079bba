"""m_c of a work-cycle record per the plant's accounting, for both record types (the unit
model's CycleRecord and the pipe-line unit model's LinesCycle share CycleAirMass)."""
from __future__ import annotations

import dataclasses
import math
import random

import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models.cycle_records import CycleRecord
from pneumo_twin.models.unit_lines import LinesCycle
from pneumo_twin.physics.energy import ACCOUNTINGS

RECORDS = (CycleRecord, LinesCycle)


def _record(cls, rng):
    values = {}
    for field in dataclasses.fields(cls):
        if field.default is not dataclasses.MISSING:
            continue
        values[field.name] = ("unit_a" if field.type in ("str", str)
                              else rng.randrange(9) if field.type in ("int", int)
                              else rng.uniform(1e-5, 1e-2))
    values["end_time"] = values["start_time"] + rng.uniform(0.1, 5.0)
    return cls(**values)


@pytest.mark.parametrize("cls", RECORDS, ids=lambda cls: cls.__name__)
def test_each_accounting_reads_its_mass_and_others_are_refused(cls):
    rng = random.Random(7)
    for _ in range(20):
        record = _record(cls, rng)
        masses = {name: record.air_mass(name) for name in ACCOUNTINGS}
        assert masses == {"supply_port": record.supply_port_mass,
                          "chamber_beta_discharge": record.chamber_beta_discharge_mass}
        assert record.air_mass() == record.supply_port_mass
        assert math.isclose(record.period, record.end_time - record.start_time)
        assert record.period > 0
    for wrong in ("nozzle", "", "Supply_Port", "supply-port"):
        with pytest.raises(DomainError, match="accounting"):
            record.air_mass(wrong)
