"""The offline machine co-simulation (models/machine.py): conservation, ideal-supply limit,
cycle cutting, the supply filter. No ROS."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models.coupling import SupplyFilter, supply_time_step
from pneumo_twin.models.cycle_energy import cycle_energy_figures, energy_reference
from pneumo_twin.models.cycle_records import CycleTracker
from pneumo_twin.models.machine import MachineCoSimulation, simulate_machine
from pneumo_twin.models.work_cycle import simulate_work_cycle

pytestmark = pytest.mark.timeout(240)


@pytest.mark.slow
def test_mass_is_conserved_across_units_and_supply(plant, units):
    simulation = MachineCoSimulation(plant, plant.machines[0], units=units,
                                     supply_model="extended")
    result = simulation.run(duration=1.5)
    drawn = sum(result.unit_supply_mass.values())
    assert drawn > 3e-3                                   # the first strokes of three units
    assert result.regulator_inflow_mass > 0
    assert abs(result.coupling_error) < 1e-12 * drawn + 1e-15
    assert abs(result.mass_balance_error) < 1e-10 * result.regulator_inflow_mass
    for name in result.unit_names:                        # each unit on its own
        assert result.unit_delivered_mass[name] == pytest.approx(
            result.unit_supply_mass[name], rel=1e-12, abs=1e-15)


@pytest.mark.slow
def test_ideal_supply_reproduces_simulate_work_cycle(plant, units):
    machine = plant.machines[0]
    result = simulate_machine(plant, machine, cycles=3, supply_model="ideal", units=units)
    assert result.mass_balance_error == pytest.approx(0.0, abs=1e-12)
    for unit, resolved in zip(machine.units, units):
        reference = simulate_work_cycle(resolved, plant.ambient,
                                        supply_pressure=machine.supply_pressure,
                                        supply_temperature=machine.supply_temperature,
                                        output_interval=None)
        last = result.cycles[unit.name][-1]
        assert last.supply_port_mass == pytest.approx(reference.supply_mass, rel=5e-3)
        assert last.chamber_beta_discharge_mass == pytest.approx(
            reference.chamber_beta_discharged_mass, rel=5e-3)
        assert last.period == pytest.approx(reference.period, rel=5e-3)
        assert last.forward_motion_time == pytest.approx(reference.forward_motion_time,
                                                         rel=5e-3)


@pytest.mark.slow
def test_extended_supply_cycles_and_energy(plant, units):
    machine = plant.machines[0]
    result = simulate_machine(plant, machine, cycles=2, units=units)
    curve_e_m = 405e3
    for unit in units:
        records = result.cycles[unit.name]
        assert [r.cycle_index for r in records][:2] == [1, 2]
        record = records[1]
        assert record.dwell_time == pytest.approx(unit.work_cycle.dwell_time, abs=1e-9)
        assert record.stop_time == pytest.approx(unit.work_cycle.stop_time, abs=1e-9)
        figures = cycle_energy_figures(record, energy_reference(plant, machine, unit,
                                                                curve_e_m))
        assert figures["energy"] == pytest.approx(curve_e_m * record.supply_port_mass)
        assert 0.5 < figures["energy_ratio"] < 1.2
        assert figures["tau_pbeta"] > 0 and figures["time_ratio"] > 0
    pressure = result.supply_pressure
    assert pressure.shape[0] == 3 and np.all(pressure > 4e5) and np.all(pressure < 8e5)


def test_cycle_tracker_cuts_cycles_at_forward_switches():
    from pneumo_twin.models.actuation_unit import AirTotals, Event

    def totals(mass):
        return AirTotals(0.0, mass, 0.0, *([0.0] * 14))

    def event(t, kind, command, mass=0.0, velocity=(0.0, 1.0)):
        state = np.zeros(10)
        state[7] = 2e5
        return Event(t, kind, command, state, totals(mass), velocity)

    tracker = CycleTracker("u")
    done = tracker.feed([event(0.0, "valve_switch", 1.0), event(0.3, "front_contact", 1.0),
                         event(0.4, "valve_switch", 0.0), event(0.6, "rear_contact", 0.0),
                         event(0.7, "valve_switch", 1.0, 2e-3)])
    assert len(done) == 1
    record = done[0]
    assert (record.cycle_index, record.period, record.supply_port_mass) == (1, 0.7, 2e-3)
    assert record.forward_motion_time == pytest.approx(0.3)
    assert record.dwell_time == pytest.approx(0.1)
    assert record.backward_motion_time == pytest.approx(0.2)
    assert record.stop_time == pytest.approx(0.1)
    assert record.residual_beta_pressure == 2e5
    closed = tracker.close(0.9, totals(3e-3))
    assert closed.cycle_index == 2 and math.isnan(closed.forward_motion_time)
    assert closed.supply_port_mass == pytest.approx(1e-3)
    assert tracker.close(1.0, totals(3e-3)) is None


def test_supply_filter_and_time_step():
    filt = SupplyFilter(0.1, 6e5, 293.15)
    p, _ = filt.update(5e5, 293.15, 0.1)
    assert p == pytest.approx(6e5 - 1e5 * (1 - math.exp(-1)))
    assert SupplyFilter(0.0, 6e5, 293.15).update(5e5, 290.0, 0.01) == (5e5, 290.0)
    step = supply_time_step(0.02, 2e-3)
    assert step <= 0.02 / 560.0 and (2e-3 / step) == pytest.approx(round(2e-3 / step))
    with pytest.raises(DomainError):
        SupplyFilter(-1.0, 6e5, 293.15)
    with pytest.raises(DomainError):
        supply_time_step(0.0)


def test_bad_arguments(plant):
    with pytest.raises(DomainError, match="machine"):
        MachineCoSimulation(plant, "no_such_machine")
    with pytest.raises(DomainError, match="coupling_interval"):
        MachineCoSimulation(plant, plant.machines[0], coupling_interval=0.0)


def test_models_import_without_rclpy():
    code = ("import sys; sys.modules['rclpy'] = None; sys.modules['pneumo_msgs'] = None; "
            "import pneumo_twin.models.machine")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


@pytest.mark.slow
def test_line_coupling_needs_no_filter_and_converges_with_the_block(plant, units):
    """The units see their supply pipe as wave pressure and impedance (p_s = p_w - Z q): the
    coupling is stable without any filter and the per-cycle masses converge as the block
    (the delay of the incoming wave) shrinks below the default rule's."""
    from pneumo_twin.models.coupling import line_coupling_interval

    default = line_coupling_interval(plant.machines[0])
    masses = {}
    for interval in (default, default / 2):
        result = simulate_machine(plant, cycles=2, units=units, coupling="line",
                                  coupling_interval=interval)
        assert abs(result.coupling_error) < 1e-12
        assert abs(result.mass_balance_error) < 1e-9 * result.regulator_inflow_mass
        pressure = result.supply_pressure
        assert 0.3e6 < pressure.min() and pressure.max() < plant.distribution_pressure
        masses[interval] = {name: np.mean([c.supply_port_mass for c in cycles])
                            for name, cycles in result.cycles.items()}
    for name, mass in masses[default].items():
        assert mass == pytest.approx(masses[default / 2][name], rel=1.5e-3), name


def test_filter_coupling_runs_and_conserves_mass(plant, units):
    """The filter coupling holds one filtered p_s per unit (arrays through the lag)."""
    result = simulate_machine(plant, plant.machines[0], duration=0.2, coupling="filter",
                              units=units)
    assert result.mass_balance_error == pytest.approx(0.0, abs=1e-12)
    assert result.supply_pressure.shape[0] == len(units)
    assert np.all(np.isfinite(result.supply_pressure))
