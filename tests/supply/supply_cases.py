"""Parameter sets of the supply-network tests: the paper's Section 4.2 machine, built from the
dataclasses (not from the default configuration file). Imported by name, not as ``conftest``,
which another test folder also has."""

from pneumo_twin.models.parameters import (ActuationUnit, Ambient, Cylinder, Load, Machine,
                                           Pipe, Regulator, ThrottleValve, ValveWay, Vessel,
                                           WorkCycle)

AMBIENT = Ambient(pressure=101325.0, temperature=293.15)
DISTRIBUTION_PRESSURE = 8.0e5     # p_d [Pa abs]
SET_PRESSURE = 7.1e5              # regulator set point [Pa abs]


def make_unit(name, supply_pipe=Pipe(length=2.40, inner_diameter=0.008)):
    """A case-A actuation unit whose valve inlet is fed by ``supply_pipe``."""
    check = ValveWay(sonic_conductance=3.0e-8, critical_pressure_ratio=0.3,
                     cracking_pressure=2.0e4)
    orifice = ValveWay(sonic_conductance=5.0e-9, critical_pressure_ratio=0.3)
    pipe = Pipe(length=0.6, inner_diameter=0.004)
    return ActuationUnit(
        name=name,
        cylinder=Cylinder(bore=0.025, max_stroke=0.3, dead_volume_alpha=2.7e-5,
                          dead_volume_beta=2.7e-5),
        load=Load(moving_mass=0.75),
        directional_valve=ValveWay(sonic_conductance=4.4043e-8, critical_pressure_ratio=0.27),
        throttle_alpha=ThrottleValve(check_valve=check, orifice=orifice),
        throttle_beta=ThrottleValve(check_valve=check, orifice=orifice),
        pipe_alpha=pipe, pipe_beta=pipe,
        work_cycle=WorkCycle(end_stop_pct=20.0, dwell_time=0.1),
        supply_pipe=supply_pipe)


def make_machine(units=("unit_a", "unit_b"), vessel_heat_exchange="isothermal", **regulator):
    """The Section 4.2 machine: regulator, 8 m x 25 mm pipe, 9.6 L vessel, 2.40 m x 8 mm
    supply pipes, one per unit."""
    settings = dict(set_pressure=SET_PRESSURE, sonic_conductance=2.0e-7,
                    critical_pressure_ratio=0.3, relief_sonic_conductance=1.0e-9,
                    proportional_band=2.0e4, time_constant=5.0e-3)
    settings.update(regulator)
    return Machine(name="machine_1", units=tuple(make_unit(n) for n in units),
                   supply_model="extended", supply_pressure=SET_PRESSURE,
                   regulator=Regulator(**settings),
                   inlet_pipe=Pipe(length=8.0, inner_diameter=0.025),
                   vessel=Vessel(volume=9.6e-3, heat_exchange=vessel_heat_exchange))

