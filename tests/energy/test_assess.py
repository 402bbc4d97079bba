"""The offline assessment (pneumo-twin assess) and the measured route on a model-made record."""

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pneumo_twin.config import load_plant
from pneumo_twin.models.actuation_unit import SAMPLE_COLUMNS, ActuationUnitModel
from pneumo_twin.models.assessment import assess_plant
from pneumo_twin.models.measured import measure_cycles
from pneumo_twin.models.throttle_target import resolve_velocity_targets
from pneumo_twin.models.work_cycle import WorkCycleController

REPO = Path(__file__).resolve().parents[2]
JSON_KEYS = {"unit", "air_mass_per_cycle_kg", "energy_per_cycle_J",
             "steady_state_energy_per_cycle_J", "energy_ratio", "tau_pbeta_s", "time_ratio"}


@pytest.fixture(scope="module")
def plant():
    return load_plant(REPO / "config" / "plant.yaml")


@pytest.fixture(scope="module")
def assessment(plant):
    return assess_plant(plant, model="dtva")


def test_energy_is_specific_energy_times_mass_and_below_steady_state(plant, assessment):
    for (_, configured), unit in zip(plant.units(), assessment.units):
        assert unit.energy == pytest.approx(unit.specific_energy * unit.air_mass, rel=1e-12)
        assert unit.steady_state_energy == pytest.approx(
            unit.specific_energy * unit.steady_state_mass, rel=1e-12)
        # Transients can only save air against the full-charge, full-discharge estimate.
        assert 0.0 < unit.energy_ratio <= 1.0 + 1e-6
        assert unit.time_ratio == pytest.approx(configured.work_cycle.dwell_time
                                                 / unit.tau_pbeta)
        assert unit.projection.per_year_kwh == pytest.approx(
            unit.energy / 3.6e6 * 3600.0 / unit.period * unit.projection.hours_per_year)


def test_plant_totals_are_sums_of_the_units(assessment):
    totals = assessment.totals()
    assert totals["energy_per_cycle_J"] == pytest.approx(sum(u.energy for u in assessment.units))
    assert totals["energy_per_year_kWh"] == pytest.approx(
        sum(u.projection.per_year_kwh for u in assessment.units))
    assert totals == assessment.totals(assessment.machines[0])  # one machine


def test_paper_accounting_counts_the_chamber_beta_discharge(plant, assessment):
    paper = assess_plant(dataclasses.replace(plant, accounting="chamber_beta_discharge"),
                         model="dtva")
    for ours, theirs in zip(assessment.units, paper.units):
        assert theirs.air_mass == pytest.approx(ours.chamber_beta_discharge_mass, rel=1e-9)
        # Chamber beta discharges about half of what both sides draw at the supply port.
        assert 0.3 < theirs.air_mass / ours.supply_port_mass < 0.7
        assert theirs.energy_ratio <= 1.0 + 1e-6


@pytest.mark.slow
def test_extended_assessment_co_simulates_the_machine(plant, assessment):
    from pneumo_twin.models.assessment import EXTENDED_CYCLES
    from pneumo_twin.models.machine import simulate_machine

    extended = assess_plant(plant)          # auto: the default machine has the extended supply
    simulated = simulate_machine(plant, cycles=EXTENDED_CYCLES)
    for ours, constant in zip(extended.units, assessment.units):
        assert (ours.model, constant.model) == ("extended", "ideal")
        # the steady-state method knows nothing of the supply dynamics
        assert ours.steady_state_energy == constant.steady_state_energy
        assert ours.time_ratio == constant.time_ratio
        # what the co-simulation drew per cycle after the first, on a generous supply close
        # to the constant p_s
        records = simulated.cycles[ours.unit][1:EXTENDED_CYCLES]
        assert ours.air_mass == pytest.approx(
            np.mean([r.supply_port_mass for r in records]), rel=1e-12)
        assert ours.air_mass == pytest.approx(constant.air_mass, rel=0.02)
        assert ours.energy == pytest.approx(ours.specific_energy * ours.air_mass, rel=1e-12)


def test_assessment_refuses_a_bad_model_or_an_incomplete_supply(plant):
    from pneumo_twin.errors import DomainError

    with pytest.raises(DomainError, match="model"):
        assess_plant(plant, model="steady")
    bare = dataclasses.replace(plant, machines=(dataclasses.replace(
        plant.machines[0], supply_model="ideal", regulator=None),))
    with pytest.raises(DomainError, match="regulator"):
        assess_plant(bare, model="extended")


@pytest.mark.slow
def test_assess_command_json_has_the_documented_keys():
    result = subprocess.run([sys.executable, "-m", "pneumo_twin", "assess", "--format", "json"],
                            capture_output=True, text=True, timeout=300,
                            env={**os.environ, "PYTHONPATH": str(REPO / "pneumo_twin")})
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    assert len(document["units"]) == 3
    for unit in document["units"]:
        assert JSON_KEYS <= set(unit)
        assert unit["energy_per_cycle_J"] > 0
    assert document["totals"]["energy_per_cycle_J"] == pytest.approx(
        sum(unit["energy_per_cycle_J"] for unit in document["units"]))


def test_measured_route_recovers_the_model_mass_from_a_noisy_record(plant):
    machine, unit = plant.units()[0]
    unit = resolve_velocity_targets(unit, plant.ambient, supply_pressure=machine.supply_pressure)
    model = ActuationUnitModel(unit, plant.ambient, supply_pressure=machine.supply_pressure)
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    block = model.advance(4.5, controller, machine.supply_pressure, machine.supply_temperature,
                          output_interval=1e-3)
    samples = block.samples
    column = {name: samples[:, SAMPLE_COLUMNS.index(name)] for name in
              ("time", "supply_mass_alpha", "supply_mass_beta", "valve_command")}
    cumulative = column["supply_mass_alpha"] + column["supply_mass_beta"]
    flow = np.gradient(cumulative, column["time"])
    # A flow sensor with white noise of 1 % of the peak flow at 1 kHz.
    noise = np.random.default_rng(6358).normal(0.0, 0.01 * np.max(np.abs(flow)), flow.size)
    measured = measure_cycles(column["time"], mass_flow=flow + noise,
                              valve_command=column["valve_command"])
    # The model's own per-cycle mass between the same forward switches.
    switches = [event.time for event in block.events
                if event.kind == "valve_switch" and event.valve_command > 0.5 and event.time > 0]
    model_mass = np.diff(np.interp(switches, column["time"], cumulative))
    assert len(measured.mass) == len(model_mass) >= 3
    np.testing.assert_allclose(measured.mass, model_mass, rtol=0.01)
