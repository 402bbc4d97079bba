"""Shared parameter sets of the physics and model tests: the paper's rig (case A), built here
from the dataclasses so that the tests do not depend on the default configuration file."""

import pytest

from pneumo_twin.models.parameters import (ActuationUnit, Ambient, Cylinder, HeatExchange,
                                           Load, Pipe, ThrottleValve, ValveWay, WorkCycle)

SUPPLY_PRESSURE = 7.1e5      # [Pa abs]
AMBIENT = Ambient(pressure=101325.0, temperature=293.15)
BETA_ORIFICE = 3.2e-9        # [m^3/(s Pa)], v_p close to 1 m/s for case A
ALPHA_ORIFICE = 5.55e-9      # [m^3/(s Pa)]


def make_unit(*, end_stop_pct=20.0, dwell_time=0.1, stop_time=0.1, beta_orifice=BETA_ORIFICE,
              alpha_orifice=ALPHA_ORIFICE, heat="isothermal", heat_transfer_coefficient=0.0,
              cracking_pressure=2.0e4, moving_mass=0.75, coulomb_friction=10.0,
              viscous_friction=5.0, incline_deg=0.0, forces=(), valve_conductance=4.4043e-8,
              pipe_length=0.6, pipe_diameter=0.004, forward_velocity_target=None):
    """Case A of the paper: DGPL-25-300, Metal Work 5/2 valve, 0.6 m pipes."""
    check = ValveWay(sonic_conductance=3.0e-8, critical_pressure_ratio=0.3,
                     cracking_pressure=cracking_pressure)
    pipe = Pipe(length=pipe_length, inner_diameter=pipe_diameter)
    return ActuationUnit(
        name="case_a",
        cylinder=Cylinder(bore=0.025, max_stroke=0.3, dead_volume_alpha=2.7e-5,
                          dead_volume_beta=2.7e-5),
        load=Load(moving_mass=moving_mass, coulomb_friction=coulomb_friction,
                  viscous_friction=viscous_friction, incline_deg=incline_deg,
                  forces=tuple(forces)),
        directional_valve=ValveWay(sonic_conductance=valve_conductance,
                                   critical_pressure_ratio=0.27),
        throttle_alpha=ThrottleValve(check_valve=check, orifice=ValveWay(
            sonic_conductance=alpha_orifice, critical_pressure_ratio=0.3)),
        throttle_beta=ThrottleValve(check_valve=check, orifice=ValveWay(
            sonic_conductance=beta_orifice, critical_pressure_ratio=0.3)),
        pipe_alpha=pipe, pipe_beta=pipe,
        work_cycle=WorkCycle(end_stop_pct=end_stop_pct, dwell_time=dwell_time,
                             stop_time=stop_time,
                             forward_velocity_target=forward_velocity_target),
        heat_exchange=HeatExchange(mode=heat, heat_transfer_coefficient=heat_transfer_coefficient),
    )


@pytest.fixture
def unit_factory():
    """``make_unit(**overrides)``: the case-A unit with some parameters changed."""
    return make_unit


@pytest.fixture
def ambient():
    """Ambient of the rig: 101325 Pa, 293.15 K."""
    return AMBIENT


@pytest.fixture
def supply_pressure():
    """Supply pressure of the rig [Pa abs]."""
    return SUPPLY_PRESSURE
