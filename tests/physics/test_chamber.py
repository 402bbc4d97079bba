"""Control-volume balances (Eq. 2-9), heat exchange limits (Eq. 14-15), discharge (Eq. 32-33)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pneumo_twin.models.actuation_unit import ActuationUnitModel
from pneumo_twin.physics.chamber import (chamber_pressure_rate, chamber_temperature_rate,
                                         chamber_volumes, isothermal_heat_rate,
                                         isothermal_pressure_rate, pipe_pressure_rate,
                                         pipe_temperature_rate, stored_mass)
from pneumo_twin.physics.constants import (GAS_CONSTANT, HEAT_CAPACITY_RATIO,
                                           ISO6358_REFERENCE_DENSITY,
                                           ISO6358_REFERENCE_TEMPERATURE, ISOCHORIC_HEAT_CAPACITY)
from pneumo_twin.physics.piston import pneumatic_force
from pneumo_twin.physics.valve_flow import mass_flow_iso6358

AREA = math.pi / 4 * 0.025 ** 2
AMBIENT_PRESSURE = 101325.0


def test_adiabatic_closed_chamber_compressed_by_the_piston_turns_work_into_internal_energy():
    # Chamber alpha closed (q = 0, Q = 0), the piston pushed back by 150 N: a gas spring.
    dead_volume, mass, force = 2.7e-5, 0.75, 150.0

    def rhs(t, y):
        temperature, pressure, position, velocity, work = y
        volume = dead_volume + AREA * position
        volume_rate = AREA * velocity
        drive = pneumatic_force(pressure, AMBIENT_PRESSURE, AREA, AREA, AMBIENT_PRESSURE) - force
        return [chamber_temperature_rate(temperature, pressure, volume, volume_rate, 0.0, 0.0, 0.0),
                chamber_pressure_rate(pressure, volume, volume_rate, 0.0, 0.0, 0.0),
                velocity, drive / mass, pressure * volume_rate]

    start = [293.15, 2.0e5, 0.2, 0.0, 0.0]
    solution = solve_ivp(rhs, (0.0, 0.15), start, method="DOP853", rtol=1e-11, atol=1e-12)
    temperature, pressure, position, _, work = solution.y[:, -1]
    gas_mass = stored_mass(start[1], dead_volume + AREA * start[2], start[0])
    energy_change = ISOCHORIC_HEAT_CAPACITY * gas_mass * (temperature - start[0])
    assert np.min(solution.y[2]) < 0.1          # it was compressed substantially
    assert abs(work) > 1.0
    assert energy_change == pytest.approx(-work, rel=1e-4)
    # Closed: the mass stays, and p V^gamma is constant along the adiabat.
    volumes = dead_volume + AREA * solution.y[2]
    masses = stored_mass(solution.y[1], volumes, solution.y[0])
    assert np.allclose(masses, gas_mass, rtol=1e-8)
    invariant = solution.y[1] * volumes ** HEAT_CAPACITY_RATIO
    assert np.allclose(invariant, invariant[0], rtol=1e-7)


def test_pipe_and_chamber_balances_conserve_mass_and_enthalpy():
    # Eq. 8-9 filling a rigid pipe from a 350 K source: the mass from Eq. 4, the energy from Eq. 5.
    volume, flow, source = 7.5e-6, 2e-3, 350.0
    temperature, pressure = 293.15, 1.5e5
    dT = pipe_temperature_rate(temperature, pressure, volume, flow, source, 0.0, 0.0, 0.0)
    dp = pipe_pressure_rate(volume, flow, source, 0.0, 0.0, 0.0)
    mass = stored_mass(pressure, volume, temperature)
    mass_rate = volume / (GAS_CONSTANT * temperature) * dp - mass / temperature * dT
    assert mass_rate == pytest.approx(flow, rel=1e-12)
    energy_rate = volume * dp / (HEAT_CAPACITY_RATIO - 1.0)
    assert energy_rate == pytest.approx(flow * ISOCHORIC_HEAT_CAPACITY * HEAT_CAPACITY_RATIO
                                        * source, rel=1e-12)
    # Isothermal limit: Eq. 2 with dT/dt = 0, and the heat that holds the temperature.
    dp_iso = isothermal_pressure_rate(pressure, volume, 0.0, temperature, flow)
    assert dp_iso * volume / (GAS_CONSTANT * temperature) == pytest.approx(flow, rel=1e-12)
    heat = isothermal_heat_rate(temperature, pressure, 0.0, [flow], [source])
    assert chamber_pressure_rate(pressure, volume, 0.0, flow, source, heat) == pytest.approx(
        dp_iso, rel=1e-12)
    assert chamber_temperature_rate(temperature, pressure, volume, 0.0, flow, source,
                                    heat) == pytest.approx(0.0, abs=1e-9)


def test_sonic_discharge_time_constant_of_eq33():
    # Eq. 32: isothermal chamber emptying through C_eq while choked.
    volume, conductance, temperature, b = 2.7e-5, 5.55e-9, 293.15, 0.3
    tau = volume / (GAS_CONSTANT * conductance * ISO6358_REFERENCE_DENSITY
                    * math.sqrt(ISO6358_REFERENCE_TEMPERATURE * temperature))

    def rhs(t, y):
        outflow = mass_flow_iso6358(y[0], AMBIENT_PRESSURE, temperature, conductance, b)
        return [isothermal_pressure_rate(y[0], volume, 0.0, temperature, -outflow)]

    times = np.linspace(0.0, 0.5 * tau, 11)
    solution = solve_ivp(rhs, (0.0, times[-1]), [7.1e5], t_eval=times, rtol=1e-10, atol=1e-6)
    assert np.all(solution.y[0] * b > AMBIENT_PRESSURE)   # choked all along
    slope = np.polyfit(times, np.log(solution.y[0]), 1)[0]
    assert -1.0 / slope == pytest.approx(tau, rel=0.02)


def test_chamber_at_the_end_stop_discharges_with_tau_pbeta(unit_factory, ambient,
                                                           supply_pressure):
    # The whole model, piston held on the forward end-stop, chamber beta emptying through the
    # beta orifice; a wide directional valve and a tiny pipe make the orifice C_eq.
    conductance = 5.55e-9
    unit = unit_factory(end_stop_pct=10.0, beta_orifice=conductance, valve_conductance=1e-6,
                        pipe_length=1e-3, pipe_diameter=1e-3)
    model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure, valve_command=1.0,
                               relative_tolerance=1e-7)
    stroke = unit.stroke
    temperature = ambient.temperature
    model.reset(valve_command=1.0, supply_pressure=supply_pressure,
                state=[temperature, supply_pressure, temperature, supply_pressure, stroke, 0.0,
                       temperature, supply_pressure, temperature, ambient.pressure])
    block = model.advance(0.08, 1.0, supply_pressure, temperature, output_interval=1e-3)
    assert not block.events                        # the piston stays on the stop
    pressure = block.column("chamber_pressure_beta")
    pipe = block.column("pipe_pressure_beta")
    choked = (pressure * 0.3 > pipe) & (pressure < 0.95 * supply_pressure)
    assert choked.sum() > 20
    slope = np.polyfit(block.time[choked], np.log(pressure[choked]), 1)[0]
    volume = chamber_volumes(stroke, unit.cylinder.area_alpha, unit.cylinder.area_beta,
                             unit.cylinder.dead_volume_alpha, unit.cylinder.dead_volume_beta,
                             unit.cylinder.max_stroke)[1]
    tau = volume / (GAS_CONSTANT * conductance * ISO6358_REFERENCE_DENSITY
                    * math.sqrt(ISO6358_REFERENCE_TEMPERATURE * temperature))
    assert -1.0 / slope == pytest.approx(tau, rel=0.02)
    assert np.all(block.column("position") == stroke)
