"""Relieving pressure regulator: droop inside the band, relief above the set point, poppet lag."""

import math

import numpy as np
import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models.supply_network import SupplyNetwork
from pneumo_twin.physics.pipe_line import PipeNetwork
from pneumo_twin.physics.regulator import (regulator_mass_flows, regulator_opening_target,
                                           regulator_opening_update,
                                           regulator_steady_outlet_pressure)

from supply_cases import AMBIENT, DISTRIBUTION_PRESSURE, SET_PRESSURE

BAND = 2.0e4
REGULATOR = dict(set_pressure=SET_PRESSURE, sonic_conductance=2.0e-7, critical_pressure_ratio=0.3,
                 relief_sonic_conductance=1.0e-9, proportional_band=BAND, time_constant=5e-3)


def test_opening_follows_the_set_point_error():
    assert regulator_opening_target(SET_PRESSURE, SET_PRESSURE, BAND) == 0.0
    assert regulator_opening_target(SET_PRESSURE - BAND / 4, SET_PRESSURE, BAND) == 0.25
    assert regulator_opening_target(SET_PRESSURE - 2 * BAND, SET_PRESSURE, BAND) == 1.0
    assert regulator_opening_target(SET_PRESSURE + 2 * BAND, SET_PRESSURE, BAND) == -1.0
    supply, relief = regulator_mass_flows(0.5, 8e5, 293.15, 7e5, 293.15, 101325.0, 2e-7, 0.3,
                                          1e-9)
    assert supply > 0.0 and relief == 0.0
    supply, relief = regulator_mass_flows(-0.5, 8e5, 293.15, 7.2e5, 293.15, 101325.0, 2e-7,
                                          0.3, 1e-9)
    # the relief way is choked to the atmosphere: C p rho_0 sqrt(T0/T)
    assert supply == 0.0 and relief == pytest.approx(0.5e-9 * 7.2e5 * 1.185)
    with pytest.raises(DomainError):
        regulator_opening_update(0.0, 1.0, 1e-3, 0.0)


@pytest.mark.slow
def test_steady_outlet_pressure_is_inside_the_band_at_a_draw(machine):
    supply = SupplyNetwork(machine, distribution_pressure=DISTRIBUTION_PRESSURE, ambient=AMBIENT)
    draw = 0.015
    supply.advance(0.8, [draw, 0.0])
    start = supply.advance(0.0, [draw, 0.0]).regulator_inflow_mass
    block = supply.advance(0.2, [draw, 0.0])
    outlet, _ = supply.network.end_face_state("inlet_pipe", "left")
    assert SET_PRESSURE - BAND < outlet < SET_PRESSURE
    expected = regulator_steady_outlet_pressure(draw, DISTRIBUTION_PRESSURE, 293.15,
                                                SET_PRESSURE, BAND, 2e-7, 0.3)
    assert outlet == pytest.approx(expected, abs=0.05 * BAND)
    # steady: the regulator passes the draw, the valve inlet sits below the outlet (pipe loss)
    assert (block.regulator_inflow_mass - start) / 0.2 == pytest.approx(draw, rel=0.01)
    inlet = block.valve_inlet_pressure[0]
    assert np.ptp(inlet) < 0.01 * BAND and inlet[-1] < outlet
    # a larger draw droops further
    assert regulator_steady_outlet_pressure(2 * draw, DISTRIBUTION_PRESSURE, 293.15,
                                            SET_PRESSURE, BAND, 2e-7, 0.3) < expected


def test_relieves_when_the_outlet_is_pressurised_above_the_set_point():
    net = PipeNetwork(2e-5)
    net.add_reservoir("distribution", DISTRIBUTION_PRESSURE, 293.15)
    net.add_reservoir("ambient", AMBIENT.pressure, AMBIENT.temperature)
    net.add_pipe("outlet", 0.5, 0.008, initial_pressure=SET_PRESSURE + 2 * BAND)
    net.add_volume("receiver", 2e-4, initial_pressure=SET_PRESSURE + 2 * BAND)
    net.connect_regulator("outlet", "left", supply="distribution", relief="ambient", **REGULATOR)
    net.connect_volume("outlet", "right", "receiver")
    net.build()
    stored = net.stored_mass()
    pressures = []
    for _ in range(40):
        net.advance(1000)
        pressures.append(net.volume_state("receiver")[0])
    supplied, relieved = net.regulator_masses("outlet", "left")
    assert relieved > 0.0 and supplied < 1e-3 * relieved
    assert relieved - supplied == pytest.approx(stored - net.stored_mass(), rel=1e-9)
    assert net.regulator_opening("outlet", "left") <= 0.0
    # vented down towards the set point, not below it
    assert np.all(np.diff(pressures) <= 1.0)
    assert SET_PRESSURE - 0.01 * BAND < pressures[-1] < SET_PRESSURE + 0.1 * BAND


def test_supply_flow_follows_the_poppet_time_constant():
    """Outlet held at p_set - 2 p_band by a reservoir behind a 3 cm pipe: the opening target is
    1 (fully open) and the supply flow, proportional to the opening at a fixed pressure ratio,
    rises as 1 - exp(-t / tau) from the closed poppet."""
    tau = REGULATOR["time_constant"]
    net = PipeNetwork(2e-5)
    net.add_reservoir("distribution", DISTRIBUTION_PRESSURE, 293.15)
    net.add_reservoir("ambient", AMBIENT.pressure, AMBIENT.temperature)
    net.add_reservoir("load", SET_PRESSURE - 2 * BAND, 293.15)
    net.add_pipe("outlet", 0.03, 0.025, initial_pressure=SET_PRESSURE - 2 * BAND)
    net.connect_regulator("outlet", "left", supply="distribution", relief="ambient", **REGULATOR)
    net.connect_volume("outlet", "right", "load")
    block = 5
    times, supplied = [0.0], [0.0]
    for _ in range(int(10 * tau / 2e-5 / block)):
        net.advance(block)
        times.append(net.time)
        supplied.append(net.regulator_masses("outlet", "left")[0])
    flow = np.diff(supplied) / np.diff(times)
    mid = 0.5 * (np.array(times[1:]) + np.array(times[:-1]))
    final = flow[-10:].mean()
    assert final > 0.0
    assert np.interp(1.0 - math.exp(-1.0), flow / final, mid) == pytest.approx(tau, rel=0.05)
    assert np.interp(1.0 - math.exp(-2.0), flow / final, mid) == pytest.approx(2 * tau, rel=0.05)
