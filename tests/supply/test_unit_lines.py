"""The valve-to-chamber lines as MacCormack pipes (models/unit_lines.py, pipe_line/valve_ends.py):
mass conserved to round-off for generated valve histories, supplies and walls; a short, wide
line reproduces DTVA's lumped-pipe cycle; a closed line rings at its quarter-wave period."""

import dataclasses
import math

import numpy as np
import pytest

from pneumo_twin.models.parameters import HeatExchange
from pneumo_twin.models.unit_lines import UnitLinesModel, simulate_unit_lines
from pneumo_twin.models.work_cycle import simulate_work_cycle
from pneumo_twin.physics.pipe_line import PipeNetwork
from pneumo_twin.physics.pipe_line.valve_ends import (NetworkStepper, connect_valve_ways,
                                                      face_pressure, resize_volume,
                                                      set_way_conductances)
from pneumo_twin.studies.extended import case_machine, parse_case_label

R = 287.05
GAMMA = 1.4


@pytest.fixture(scope="module")
def machine_331(plant):
    return case_machine(plant, parse_case_label("A_331"))


HEATS = (HeatExchange(mode="isothermal"), HeatExchange(mode="adiabatic"),
         HeatExchange(mode="convective", heat_transfer_coefficient=30.0))


@pytest.mark.parametrize("seed", range(6))
def test_mass_is_conserved_to_round_off_for_random_valve_histories(plant, machine_331, seed):
    # Generated members: wall model, supply (constant p_s or the Section 4.2 network) and the
    # valve's switching times all drawn at random; supply-port mass = exhausted + change of
    # the store of lines and chambers, and the supply network's own balance, to round-off.
    rng = np.random.default_rng(seed)
    unit = dataclasses.replace(machine_331.units[0], heat_exchange=HEATS[seed % 3])
    extended = seed % 2 == 1
    supply = (dict(machine=machine_331, distribution_pressure=8.0e5) if extended
              else dict(supply_pressure=float(rng.uniform(4e5, 7e5))))
    model = UnitLinesModel(unit, plant.ambient, grid_spacing=0.04, trace_interval=None,
                           **supply)
    switches = np.cumsum(rng.uniform(0.005, 0.06, size=8))
    command = 0.0
    for end in switches:
        command = 1.0 - command
        model.set_command(command)
        while model.time < end:
            model.step()
    totals = model.totals
    assert totals.supply_mass > 1e-4 and totals.exhausted_mass > 1e-5     # air moved
    scale = totals.supply_mass + totals.exhausted_mass + totals.stored_mass
    assert abs(totals.balance_error) < 1e-13 * scale
    assert abs(totals.supply_balance_error) < 1e-13 * (scale + totals.supply_stored_mass)
    # the chambers took what left the lines' throttle ends
    chambers = sum(float(model.network.volume_state(f"chamber_{s}")[2]) for s in
                   ("alpha", "beta"))
    initial = [unit.cylinder.dead_volume_alpha * plant.ambient.pressure,
               (unit.cylinder.dead_volume_beta + unit.cylinder.area_beta
                * unit.cylinder.max_stroke) * (supply.get("supply_pressure")
                                               or machine_331.regulator.set_pressure)]
    chambers_initial = sum(initial) / (R * plant.ambient.temperature)
    assert chambers - chambers_initial == pytest.approx(
        totals.throttle_mass_alpha + totals.throttle_mass_beta, rel=1e-9, abs=1e-15)


def test_a_short_wide_line_reproduces_the_lumped_dtva_cycle(plant, machine_331):
    # Same line volume as the 0.6 m x 4 mm lines, 0.05 m long: the waves cross it in 0.15 ms
    # and it acts as DTVA's lumped pipe (Eq. 4-5). Two routes, one cycle.
    unit = machine_331.units[0]
    pipe = unit.pipe_alpha
    short = dataclasses.replace(pipe, length=0.05,
                                inner_diameter=pipe.inner_diameter * math.sqrt(pipe.length
                                                                               / 0.05))
    unit = dataclasses.replace(unit, pipe_alpha=short, pipe_beta=short)
    dtva = simulate_work_cycle(unit, plant.ambient, supply_pressure=machine_331.supply_pressure)
    run = simulate_unit_lines(unit, plant.ambient, supply_pressure=machine_331.supply_pressure,
                              grid_spacing=0.0125, min_cycles=2, max_cycles=2,
                              trace_interval=None)
    cycle = run.last
    assert cycle.supply_port_mass == pytest.approx(dtva.supply_mass, rel=3e-4)
    assert cycle.chamber_beta_discharge_mass == pytest.approx(
        dtva.chamber_beta_discharged_mass, rel=3e-4)
    assert cycle.forward_motion_time == pytest.approx(dtva.forward_motion_time, rel=1e-3)
    assert cycle.max_forward_velocity == pytest.approx(dtva.max_forward_velocity, rel=1e-3)
    assert cycle.period == pytest.approx(dtva.period, rel=1e-3)


def test_the_real_lines_delay_the_stroke(plant, machine_331):
    # The 0.6 m x 4 mm lines: friction and the waves' transit slow the forward stroke against
    # the lumped pipes of the same volume (the short-line limit above).
    unit = machine_331.units[0]
    dtva = simulate_work_cycle(unit, plant.ambient, supply_pressure=machine_331.supply_pressure)
    run = simulate_unit_lines(unit, plant.ambient, supply_pressure=machine_331.supply_pressure,
                              grid_spacing=0.04, min_cycles=2, max_cycles=2,
                              trace_interval=None)
    assert run.last.forward_motion_time > dtva.forward_motion_time + 0.005
    assert run.last.max_forward_velocity < dtva.max_forward_velocity


@pytest.mark.parametrize("wall, speed", [("adiabatic", math.sqrt(GAMMA * R * 293.15)),
                                         ("isothermal", math.sqrt(R * 293.15))])
def test_a_line_closed_at_the_chamber_rings_at_its_quarter_wave_period(wall, speed):
    # Valve end opened wide onto a reservoir 2 % above the line (an open end), the far end
    # closed: the closed end's pressure rings at 4 L / a (a = sqrt(gamma R T) for an
    # adiabatic wall, sqrt(R T) when the wall holds T).
    length, p0, t0 = 0.6, 5.0e5, 293.15
    dx = 0.005
    net = PipeNetwork(dx / 800.0, design_mach=1.2, artificial_viscosity=0.0)
    net.add_pipe("line", length, 0.004, grid_spacing=dx, friction="none", heat_exchange=wall,
                 wall_temperature=t0, initial_pressure=p0, initial_temperature=t0)
    net.add_reservoir("supply", 1.02 * p0, t0)
    net.add_reservoir("ambient", 1.0e5, t0)
    way = (1e-6, 0.3, 0.5, 0.0)
    connect_valve_ways(net, "line", "left", "supply", way, "ambient", way)
    stepper = NetworkStepper(net)
    set_way_conductances(net, "line", "left", 1e-6, 0.0)
    times, pressures = [], []
    for _ in range(int(0.03 / net.time_step)):
        stepper.step()
        times.append(net.time)
        pressures.append(face_pressure(net, "line", "right"))
    pressure = np.array(pressures) - 1.01 * p0
    times = np.array(times)
    rising = np.flatnonzero((pressure[:-1] < 0.0) & (pressure[1:] >= 0.0))
    crossings = times[rising] - pressure[rising] * (times[rising + 1] - times[rising]) / (
        pressure[rising + 1] - pressure[rising])
    period = np.mean(np.diff(crossings))
    assert len(crossings) >= 3
    assert period == pytest.approx(4.0 * length / speed, rel=0.01)


@pytest.mark.parametrize("kind", ["adiabatic", "isothermal"])
def test_resizing_a_volume_keeps_its_mass_and_follows_its_process(kind):
    net = PipeNetwork(1e-5)
    net.add_pipe("line", 0.1, 0.004)
    net.add_volume("chamber", 2e-5, heat_exchange=kind, initial_pressure=3e5)
    net.connect_volume("line", "right", "chamber")
    net.build()
    p_before, _, m_before = net.volume_state("chamber")
    work = resize_volume(net, "chamber", 1e-5)
    p_after, t_after, m_after = net.volume_state("chamber")
    assert m_after == m_before
    if kind == "adiabatic":
        assert p_after == pytest.approx(p_before * 2.0 ** GAMMA, rel=1e-12)
        assert work == pytest.approx((p_before * 2e-5 - p_after * 1e-5) / (GAMMA - 1.0),
                                     rel=1e-9)
    else:
        assert p_after == pytest.approx(2.0 * p_before, rel=1e-12)
        assert t_after == 293.15
