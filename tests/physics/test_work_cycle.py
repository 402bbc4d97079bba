"""The work cycle at periodic steady state (paper Section 3-4)."""

import dataclasses

import numpy as np
import pytest

from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.parameters import ForceWindow
from pneumo_twin.models.work_cycle import WorkCycleController, simulate_work_cycle
from pneumo_twin.physics.constants import GAS_CONSTANT
from pneumo_twin.physics.energy import steady_state_air_mass


def test_phases_follow_the_valve_command_and_the_cycle_is_periodic(unit_factory, ambient,
                                                                   supply_pressure):
    unit = unit_factory(dwell_time=0.12, stop_time=0.08)
    cycle = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure, tolerance=1e-5)
    assert cycle.state_change < 1e-5 and cycle.mass_change < 1e-5
    assert cycle.dwell_time == pytest.approx(0.12, abs=1e-12)
    assert cycle.stop_time == pytest.approx(0.08, abs=1e-12)
    assert cycle.period == pytest.approx(cycle.forward_motion_time + cycle.dwell_time
                                         + cycle.backward_motion_time + cycle.stop_time,
                                         abs=1e-12)
    command = cycle.column("valve_command")
    time = cycle.time
    forward_end = cycle.forward_motion_time + cycle.dwell_time
    assert np.all(command[time < forward_end - 1e-9] == 1.0)
    assert np.all(command[time > forward_end + 1e-9] == 0.0)
    position = cycle.column("position")
    assert np.all(position[(time > cycle.forward_motion_time) & (time < forward_end)]
                  == unit.stroke)
    assert np.all(position[time > cycle.period - cycle.stop_time] == 0.0)
    assert cycle.max_forward_velocity == pytest.approx(cycle.column("velocity").max(), rel=1e-2)


def test_chamber_beta_discharge_matches_its_stored_mass(unit_factory, ambient, supply_pressure):
    # Until the end of the dwell chamber beta only empties, through its orifice.
    cycle = simulate_work_cycle(unit_factory(end_stop_pct=10.0), ambient,
                                supply_pressure=supply_pressure)
    start, backward = cycle.events[0], next(e for e in cycle.events
                                            if e.kind == "valve_switch" and e.valve_command == 0)
    released = (start.totals.stored_mass_chamber_beta - backward.totals.stored_mass_chamber_beta)
    outflow = backward.totals.since(start.totals).chamber_outflow_mass_beta
    assert outflow == pytest.approx(released, rel=1e-9)
    # Right after the backward switch chamber beta still vents a little into its pipe, until
    # the pipe pressure overtakes it; the cycle's discharge counts that too (when it does not,
    # the two are equal up to round-off).
    assert (1.0 - 1e-12) * released <= cycle.chamber_beta_discharged_mass <= 1.001 * released
    assert cycle.residual_chamber_pressure_beta == pytest.approx(backward.state[7])
    assert cycle.residual_chamber_pressure_beta > ambient.pressure
    assert 0.0 < cycle.chamber_beta_discharged_mass < cycle.supply_mass


def test_long_dwell_and_stop_reach_the_geometric_full_discharge_mass(unit_factory, ambient,
                                                                     supply_pressure):
    # t_d and t_s far beyond tau_pbeta: both sides fill to p_s and empty to p_a every cycle.
    # No cracking pressure, so that the check valves fill the chambers to p_s exactly.
    unit = unit_factory(end_stop_pct=10.0, dwell_time=1.2, stop_time=1.2, cracking_pressure=0.0)
    cycle = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                output_interval=None)
    assert cycle.residual_chamber_pressure_beta == pytest.approx(ambient.pressure, rel=1e-3)
    cylinder, area = unit.cylinder, unit.cylinder.area_alpha
    stroke, pipe_volume = unit.stroke, unit.pipe_alpha.volume
    # Side alpha: from (p_a, V0_alpha) at the forward switch to (p_s, V0_alpha + A s).
    alpha = (supply_pressure * (cylinder.dead_volume_alpha + area * stroke)
             - ambient.pressure * cylinder.dead_volume_alpha)
    # Side beta: from (p_a, V0_beta + A (s_max - s)) at the backward switch to (p_s, V0 + A s_max).
    beta = (supply_pressure * (cylinder.dead_volume_beta + area * cylinder.max_stroke)
            - ambient.pressure * (cylinder.dead_volume_beta
                                  + area * (cylinder.max_stroke - stroke)))
    pipes = 2 * (supply_pressure - ambient.pressure) * pipe_volume
    expected = (alpha + beta + pipes) / (GAS_CONSTANT * ambient.temperature)
    assert steady_state_air_mass(unit, supply_pressure, ambient.pressure,
                                 ambient.temperature) == pytest.approx(expected, rel=1e-12)
    assert cycle.supply_mass == pytest.approx(expected, rel=0.01)
    # The chamber beta discharge is then the full-charge chamber mass minus its residue.
    discharge = (supply_pressure * (cylinder.dead_volume_beta + area * cylinder.max_stroke)
                 - ambient.pressure * (cylinder.dead_volume_beta
                                       + area * (cylinder.max_stroke - stroke)))
    assert cycle.chamber_beta_discharged_mass == pytest.approx(
        discharge / (GAS_CONSTANT * ambient.temperature), rel=0.01)


def test_a_short_dwell_consumes_less_than_the_geometric_mass(unit_factory, ambient,
                                                             supply_pressure):
    cycle = simulate_work_cycle(unit_factory(end_stop_pct=20.0), ambient,
                                supply_pressure=supply_pressure, output_interval=None)
    assert cycle.supply_mass < 0.97 * steady_state_air_mass(
        cycle.unit, supply_pressure, ambient.pressure, ambient.temperature)


def test_isothermal_consumption_bounds_the_adiabatic_one(unit_factory, ambient,
                                                         supply_pressure):
    masses = {}
    for heat in ("isothermal", "adiabatic"):
        masses[heat] = simulate_work_cycle(unit_factory(heat=heat), ambient,
                                           supply_pressure=supply_pressure,
                                           output_interval=None).supply_mass
    assert masses["isothermal"] >= masses["adiabatic"]
    assert masses["adiabatic"] > 0.8 * masses["isothermal"]


def test_convective_heat_exchange_spans_the_two_limits(unit_factory, ambient, supply_pressure):
    def mass(**heat):
        return simulate_work_cycle(unit_factory(**heat), ambient,
                                   supply_pressure=supply_pressure,
                                   output_interval=None).supply_mass

    adiabatic, isothermal = mass(heat="adiabatic"), mass(heat="isothermal")
    none = mass(heat="convective", heat_transfer_coefficient=0.0)
    moderate = mass(heat="convective", heat_transfer_coefficient=50.0)
    strong = mass(heat="convective", heat_transfer_coefficient=2e4)
    assert none == pytest.approx(adiabatic, rel=1e-6)
    assert adiabatic < moderate < isothermal
    assert strong == pytest.approx(isothermal, rel=0.01)


def test_laminar_regularisation_does_not_change_the_cycle_mass(unit_factory, ambient,
                                                               supply_pressure):
    masses = [simulate_work_cycle(unit_factory(end_stop_pct=10.0), ambient,
                                  supply_pressure=supply_pressure, output_interval=None,
                                  laminar_ratio_gap=gap, relative_tolerance=1e-7)
              for gap in (1e-3, 1e-5)]
    for name in ("supply_mass", "chamber_beta_discharged_mass"):
        assert getattr(masses[0], name) == pytest.approx(getattr(masses[1], name), rel=1e-3)


def test_a_resistant_force_window_slows_the_forward_motion(unit_factory, ambient,
                                                           supply_pressure):
    free = simulate_work_cycle(unit_factory(), ambient, supply_pressure=supply_pressure)
    window = ForceWindow(force=100.0, start_fraction=0.3, end_fraction=1.0, during="forward")
    loaded = simulate_work_cycle(unit_factory(forces=[window]), ambient,
                                 supply_pressure=supply_pressure)
    assert loaded.forward_motion_time > free.forward_motion_time
    assert loaded.backward_motion_time == pytest.approx(free.backward_motion_time, rel=0.05)
    position = loaded.column("position")
    assert position.min() >= 0.0 and position.max() <= loaded.unit.stroke


def test_a_piston_that_cannot_move_is_reported(unit_factory, ambient):
    stall = ForceWindow(force=500.0, during="forward")
    with pytest.raises(SimulationError, match="reached no end-stop"):
        simulate_work_cycle(unit_factory(forces=[stall]), ambient, supply_pressure=4e5,
                            max_motion_time=0.5)


def test_bad_cycle_arguments_raise_domain_errors(unit_factory, ambient):
    with pytest.raises(DomainError, match="^work_cycle.stop_time"):
        WorkCycleController(0.1, -1.0)
    with pytest.raises(DomainError, match="^block_duration"):
        simulate_work_cycle(unit_factory(), ambient, block_duration=0.0)


def test_zero_dwell_and_stop_switch_at_the_contacts(unit_factory, ambient, supply_pressure):
    cycle = simulate_work_cycle(unit_factory(dwell_time=0.0, stop_time=0.0), ambient,
                                supply_pressure=supply_pressure)
    assert cycle.dwell_time == 0.0 and cycle.stop_time == 0.0
    kinds = [event.kind for event in cycle.events]
    assert kinds.index("front_contact") + 1 == kinds.index("valve_switch", 1)
    assert abs(cycle.conservation_residual) <= 1e-6 * cycle.supply_mass


def test_a_time_dependent_external_force_is_applied_block_by_block(unit_factory, ambient,
                                                                   supply_pressure):
    """F_ext(t, x, v) of Eq. 1: a resistant force in the first 0.1 s of every cycle slows
    the forward stroke; the same force as a constant block input gives the same cycle."""
    unit = unit_factory()
    free = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure)
    pushed = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                 external_force=lambda t, x, v: 60.0 if t < 0.1 else 0.0)
    assert pushed.forward_motion_time > free.forward_motion_time
    constant = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                   external_force=lambda t, x, v: 20.0)
    windowed = simulate_work_cycle(
        dataclasses.replace(unit, load=dataclasses.replace(
            unit.load, forces=(ForceWindow(force=20.0),))),
        ambient, supply_pressure=supply_pressure)
    assert constant.supply_mass == pytest.approx(windowed.supply_mass, rel=1e-4)
    assert constant.forward_motion_time == pytest.approx(windowed.forward_motion_time,
                                                         rel=1e-3)
