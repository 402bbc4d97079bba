"""Fixtures of the calibration tests; the synthetic records are in ``unit_record_cases``."""

import pytest

from pneumo_twin.config import default_config_path, load_plant, unit_by_name
from pneumo_twin.models.throttle_target import resolve_unit


@pytest.fixture(scope="session")
def plant_unit():
    """(plant, machine, unit_a with its velocity target resolved)."""
    plant = load_plant(default_config_path())
    machine, unit = unit_by_name(plant, "unit_a")
    unit = resolve_unit(unit, plant.ambient, supply_pressure=machine.supply_pressure,
                        supply_temperature=machine.supply_temperature)
    return plant, machine, unit
