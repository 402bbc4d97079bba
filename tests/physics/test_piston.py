"""Piston mechanics (Eq. 1): friction regularisation, end-stops, rest."""

import math

import numpy as np
import pytest

from pneumo_twin.models.actuation_unit import ActuationUnitModel
from pneumo_twin.models.work_cycle import WorkCycleController
from pneumo_twin.physics.constants import STANDARD_GRAVITY
from pneumo_twin.physics.piston import (STICTION_VELOCITY, end_stop_holds, friction_force,
                                        gravity_force, piston_acceleration, pneumatic_force)


def test_friction_is_coulomb_outside_the_stiction_band_and_zero_at_rest():
    coulomb, viscous = 10.0, 5.0
    assert friction_force(0.0, coulomb, viscous) == 0.0
    fast = 100 * STICTION_VELOCITY
    assert friction_force(fast, coulomb, viscous) == pytest.approx(coulomb + viscous * fast)
    assert friction_force(-fast, coulomb, viscous) == -friction_force(fast, coulomb, viscous)
    velocities = np.linspace(-0.01, 0.01, 101)
    assert np.all(np.diff(friction_force(velocities, coulomb, viscous)) > 0.0)


def test_forces_follow_the_sign_conventions_of_eq1():
    area_alpha, area_beta = 4.9e-4, 4.0e-4
    force = pneumatic_force(6e5, 2e5, area_alpha, area_beta, 1e5)
    assert force == pytest.approx(6e5 * area_alpha - 2e5 * area_beta
                                  - 1e5 * (area_alpha - area_beta))
    assert gravity_force(2.0, 90.0) == pytest.approx(2.0 * STANDARD_GRAVITY)
    assert gravity_force(2.0, 0.0) == 0.0
    assert piston_acceleration(30.0, 10.0, 2.0) == 10.0
    assert end_stop_holds(5.0, +1, 10.0) and end_stop_holds(-10.0, +1, 10.0)
    assert not end_stop_holds(-10.1, +1, 10.0)
    assert end_stop_holds(-50.0, -1, 10.0) and not end_stop_holds(10.1, -1, 10.0)


def _harsh_unit(unit_factory):
    # Light, frictionless, wide open: hard impacts on both end-stops.
    return unit_factory(moving_mass=0.1, coulomb_friction=0.0, viscous_friction=0.0,
                        beta_orifice=2e-8, alpha_orifice=2e-8, dwell_time=0.05, stop_time=0.05)


def test_piston_never_passes_an_end_stop_and_rests_on_it(unit_factory, ambient):
    unit = _harsh_unit(unit_factory)
    supply = 1.0e6
    model = ActuationUnitModel(unit, ambient, supply_pressure=supply)
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    stroke = unit.stroke
    blocks = [model.advance(0.05, controller, supply, ambient.temperature, output_interval=1e-4)
              for _ in range(30)]
    samples = np.concatenate([block.samples for block in blocks])
    position = samples[:, 5]
    assert position.min() >= 0.0 and position.max() <= stroke
    assert np.abs(samples[:, 6]).max() > 3.0            # it really hit the stops fast
    events = [event for block in blocks for event in block.events]
    contacts = [event for event in events if event.kind.endswith("contact")]
    assert len(contacts) >= 4
    for event in events:
        assert 0.0 <= event.state[4] <= stroke
    # Between a forward contact and the backward switch the piston rests on the stop.
    switches = [event.time for event in events if event.kind == "valve_switch"]
    for contact in (event for event in contacts if event.kind == "front_contact"):
        later = [time for time in switches if time > contact.time]
        if not later:
            continue
        resting = (samples[:, 0] > contact.time) & (samples[:, 0] < later[0])
        assert resting.any()
        assert np.all(position[resting] == stroke) and np.all(samples[resting, 6] == 0.0)


def test_a_free_piston_comes_to_rest_under_coulomb_friction(unit_factory, ambient):
    # No pressure difference anywhere (supply at ambient pressure): friction alone stops it.
    unit = unit_factory(coulomb_friction=10.0, viscous_friction=0.0)
    pressure, temperature = ambient.pressure, ambient.temperature
    model = ActuationUnitModel(unit, ambient, supply_pressure=pressure)
    model.reset(supply_pressure=pressure, state=[temperature, pressure, temperature, pressure,
                                                 0.1, 0.05, temperature, pressure, temperature,
                                                 pressure])
    block = model.advance(0.2, 0.0, pressure, temperature, output_interval=1e-3)
    velocity = block.column("velocity")
    position = block.column("position")
    stopping = 0.5 * unit.load.moving_mass * 0.05 ** 2 / 10.0       # distance to stop [m]
    # At rest within the stiction band: the residual creep is far below v_s.
    assert np.abs(velocity[block.time > 0.05]).max() < 0.01 * STICTION_VELOCITY
    assert position[-1] - 0.1 == pytest.approx(stopping, rel=0.05)
    assert np.ptp(position[block.time > 0.05]) < 1e-6


def test_a_load_pulls_the_piston_off_the_forward_stop(unit_factory, ambient):
    # Vertical, 5 kg: 0.5 bar(g) cannot hold the weight, the piston leaves the forward stop.
    unit = unit_factory(incline_deg=90.0, moving_mass=5.0, coulomb_friction=5.0)
    supply = 1.5e5
    model = ActuationUnitModel(unit, ambient, supply_pressure=supply, valve_command=1.0)
    block = model.advance(2.0, 1.0, supply, ambient.temperature, output_interval=1e-3)
    kinds = [event.kind for event in block.events]
    assert kinds[0] == "front_release" and "rear_contact" in kinds
    weight = 5.0 * STANDARD_GRAVITY
    holding = (supply - ambient.pressure) * unit.cylinder.area_alpha
    assert holding < weight - 5.0
    assert block.column("position").min() >= 0.0
    assert math.isclose(block.state[4], 0.0, abs_tol=0.0)
