"""Choked pipe ends: a draw beyond what a pipe end can pass is limited by the sonic face, the
two analytic choked limits, mass conservation while choked, and the line coupling's cap agrees
with the pipe network's."""

import math

import numpy as np
import pytest

from pneumo_twin.physics.components import line_coupled_supply_flow
from pneumo_twin.physics.pipe_line import PipeNetwork, choked_end_flow, sound_speed

R = 287.05
GAMMA = 1.4
CASES = [(5.0e5, 293.15, 0.004), (6.25e5, 293.15, 0.006), (3.0e5, 330.0, 0.005),
         (8.0e5, 273.15, 0.008)]          # (p0 [Pa abs], T0 [K], D [m]), generated spread


def _network(p0, t0, diameter, length, *, reservoir=False, dt=1e-5, friction="none"):
    net = PipeNetwork(dt, design_mach=1.0)
    net.add_pipe("line", length, diameter, friction=friction, initial_pressure=p0,
                 initial_temperature=t0)
    if reservoir:
        net.add_reservoir("tank", p0, t0)
        net.connect_volume("line", "left", "tank")
    column = net.connect_flow("line", "right", inflow_temperature=t0)
    return net, column


@pytest.mark.parametrize("p0, t0, diameter", CASES)
def test_a_draw_from_gas_at_rest_is_limited_to_the_sonic_simple_wave(p0, t0, diameter):
    # Before the expansion wave returns from the closed far end (2 L / a = 17 ms), the end
    # passes rho* a* A = 0.4689 p A / a, whatever more is asked.
    net, column = _network(p0, t0, diameter, 3.0)
    limit = choked_end_flow(p0, t0, diameter)
    demand = 3.0 * limit
    net.advance(200, [demand])                              # 2 ms: the fan settles
    before = net.flow_mass(column)
    net.advance(400, [demand])                              # 4 ms more
    passed = (net.flow_mass(column) - before) / 4e-3
    assert passed == pytest.approx(limit, rel=0.01)
    assert net.flow_backlog(column) > 0.5 * demand * 6e-3   # most of the demand is owed


@pytest.mark.parametrize("p0, t0, diameter", CASES[:2])
def test_a_choked_draw_from_a_reservoir_fed_pipe_is_the_choked_discharge_to_the_atmosphere(
        p0, t0, diameter):
    # Steady, the frictional pipe chokes at its exit (Fanno): an excessive draw passes what the
    # same pipe discharges into the atmosphere, whose face is sonic too; both stay below the
    # frictionless nozzle, q* = A p0 sqrt(gamma / (R T0)) (2 / (gamma + 1))^3.
    rates = []
    for discharge in (False, True):
        net = PipeNetwork(1e-5, design_mach=1.0)
        net.add_pipe("line", 0.3, diameter, initial_pressure=p0, initial_temperature=t0)
        net.add_reservoir("tank", p0, t0)
        net.connect_volume("line", "left", "tank")
        if discharge:
            net.add_reservoir("atmosphere", 1.0e5, t0)
            net.connect_volume("line", "right", "atmosphere")
            net.advance(3000)
        else:
            net.connect_flow("line", "right")
            net.advance(3000, [1.0])
        before = net.reservoir_outflow_mass("tank")
        net.advance(500, None if discharge else [1.0])
        rates.append((net.reservoir_outflow_mass("tank") - before) / 5e-3)
    area = math.pi / 4.0 * diameter ** 2
    nozzle = area * p0 * math.sqrt(GAMMA / (R * t0)) * (2.0 / (GAMMA + 1.0)) ** 3.0
    assert rates[0] == pytest.approx(rates[1], rel=0.01)
    assert 0.5 * nozzle < rates[0] < nozzle


def test_mass_is_conserved_while_choked_and_the_backlog_is_passed_afterwards():
    p0, t0, diameter = 6.0e5, 293.15, 0.004
    net, column = _network(p0, t0, diameter, 1.0, reservoir=True, friction="blasius")
    initial = net.stored_mass()
    rng = np.random.default_rng(7)
    limit = choked_end_flow(p0, t0, diameter)
    demands = np.repeat(rng.uniform(0.2, 3.0, 20) * limit, 100)       # 20 ms, often choked
    net.advance(demands.size, demands[:, None])
    prescribed = float(np.sum(demands)) * net.time_step
    owed = net.flow_backlog(column)
    assert owed > 0.0
    assert net.flow_mass(column) + owed == pytest.approx(prescribed, rel=1e-12)
    balance = (net.reservoir_outflow_mass("tank") - net.flow_mass(column)
               - (net.stored_mass() - initial))
    assert abs(balance) < 1e-12 * prescribed
    net.advance(3000, [0.0])                          # no demand: the end passes what it owes
    assert net.flow_backlog(column) == pytest.approx(0.0, abs=1e-9 * prescribed)
    assert net.flow_mass(column) == pytest.approx(prescribed, rel=1e-9)


@pytest.mark.parametrize("p0, t0, diameter", CASES)
def test_the_line_coupling_passes_the_same_choked_flow_as_the_pipe_end(p0, t0, diameter):
    # Route 1: the unit's line coupling, p_s = p_w - Z q with Z = a / A, capped at the sonic
    # end. Route 2: the pipe network's end face under an excessive draw (the centred fan).
    area = math.pi / 4.0 * diameter ** 2
    impedance = sound_speed(t0) / area
    flow, _, supply = line_coupled_supply_flow(p0, impedance, t0, 1.0e5, t0, 4.0e-7, 0.3)
    net, column = _network(p0, t0, diameter, 3.0)
    net.advance(200, [1.0])
    before = net.flow_mass(column)
    net.advance(400, [1.0])
    network = (net.flow_mass(column) - before) / 4e-3
    assert flow == pytest.approx(choked_end_flow(p0, t0, diameter), rel=1e-12)
    assert flow == pytest.approx(network, rel=0.01)
    assert supply == pytest.approx(p0 - impedance * flow, rel=1e-12)
    unchoked, _, _ = line_coupled_supply_flow(p0, impedance, t0, 1.0e5, t0, 4.0e-9, 0.3)
    assert unchoked < 0.5 * flow                      # a small valve: the root, not the cap


@pytest.mark.slow
def test_a_machine_with_4_mm_supply_pipes_runs_four_cycles_with_its_pipes_choking():
    # A 4 mm pipe cannot feed the SOV 35's supply way (C = 4.4e-8 m^3/(s Pa), a 5.3 mm
    # equivalent orifice): its end chokes while a chamber fills.
    import dataclasses

    from pneumo_twin.config import default_config_path, load_plant
    from pneumo_twin.models.machine import MachineCoSimulation
    from pneumo_twin.models.supply_network import supply_pipe_can_choke

    plant = load_plant(default_config_path())
    machine = plant.machines[0]
    units = tuple(dataclasses.replace(u, supply_pipe=dataclasses.replace(
        u.supply_pipe, inner_diameter=0.004)) for u in machine.units)
    machine = dataclasses.replace(machine, units=units)
    assert all(supply_pipe_can_choke(unit) for unit in units)
    plant = dataclasses.replace(plant, machines=(machine,))
    simulation = MachineCoSimulation(plant, machine, coupling="line")
    largest_backlog = 0.0
    while simulation.completed_cycles() < 4:
        simulation.advance(0.02)
        largest_backlog = max(largest_backlog, float(np.max(simulation.supply.choke_backlog())))
    result = simulation.result()
    per_cycle = min(result.air_masses(name).min() for name in result.unit_names)
    assert abs(result.mass_balance_error) < 1e-12 * per_cycle * 12
    # delivered = drawn to the round-off of one addition per block on the cumulative masses
    blocks = result.duration / result.coupling_interval
    assert abs(result.coupling_error) < 4 * np.finfo(float).eps * blocks * \
        result.regulator_inflow_mass
    assert largest_backlog < 1e-2 * per_cycle   # the line coupling's cap: the pipe rarely owes


def test_supply_pipes_that_can_choke_get_cfl_sub_steps_for_a_sonic_exit():
    import dataclasses

    from pneumo_twin.config import default_config_path, load_plant
    from pneumo_twin.models.coupling import supply_time_step
    from pneumo_twin.models.supply_network import choke_substeps, supply_pipe_can_choke

    machine = load_plant(default_config_path()).machines[0]
    dx = 0.04
    step = supply_time_step(dx, 1e-3)
    assert not any(supply_pipe_can_choke(unit) for unit in machine.units)     # 8 mm
    assert choke_substeps(machine, dx, step, 293.15) == 1
    for bore in (0.004, 0.005):
        narrow = dataclasses.replace(machine, units=tuple(dataclasses.replace(
            u, supply_pipe=dataclasses.replace(u.supply_pipe, inner_diameter=bore))
            for u in machine.units))
        n = choke_substeps(narrow, dx, step, 293.15)
        sonic_exit = 2.0 * math.sqrt(2.0 / (GAMMA + 1.0)) * sound_speed(293.15)   # 2 a*
        assert n > 1 and sonic_exit * (step / n) / dx <= 1.0 < sonic_exit * step / dx
