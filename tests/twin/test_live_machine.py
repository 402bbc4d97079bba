"""The live twin's plain-Python core (models/live_machine.py, models/realtime.py), no ROS:
advanced to a clock in arbitrary ticks it computes what the offline co-simulation computes;
stamped commands of an external controller reproduce the work-cycle controller's cycles; the
end of the played cycles closes the last one; the tick statistics count what they should."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pneumo_twin.models.live_machine import LiveMachine, StampedCommands
from pneumo_twin.models.machine import simulate_machine
from pneumo_twin.models.realtime import TickStats

CYCLES = 3


def _play(live, ticks, until_cycles=CYCLES):
    """Advance ``live`` in the tick lengths ``ticks`` (cycled) until every unit completed
    ``until_cycles`` cycles; return the records per unit and the draw samples of unit 0."""
    records = {name: [] for name in live.unit_names}
    draws = []
    time, k = 0.0, 0
    while min(len(r) for r in records.values()) < until_cycles:
        time += ticks[k % len(ticks)]
        k += 1
        live.advance_to(time)
        for j, name in enumerate(live.unit_names):
            output = live.take(j)
            records[name] += output.records
            if j == 0:
                draws += output.draw
    return records, draws


def test_live_ticks_compute_the_offline_cycles(plant, units):
    """Arbitrary tick lengths (the clock's), ideal supply: the same blocks as offline, so the
    same per-cycle masses to round-off; the draw samples sum to the cycles' masses."""
    live = LiveMachine(plant, plant.machines[0], supply_model="ideal", units=units,
                       start_time=0.0)
    records, draws = _play(live, [0.0137, 0.0021, 0.05, 0.0009])
    offline = simulate_machine(plant, cycles=CYCLES, supply_model="ideal", units=units,
                               coupling_interval=live.block)
    for name in live.unit_names:
        live_masses = [r.supply_port_mass for r in records[name][:CYCLES]]
        assert live_masses == pytest.approx(list(offline.air_masses(name)[:CYCLES]),
                                            rel=1e-9)
    times = np.array([d[0] for d in draws])
    assert np.all(np.diff(times) > 0)                  # one grid, no sample twice
    assert np.allclose(np.diff(times), live.sample_period, rtol=1e-6)
    cumulative = np.interp([r.end_time for r in records[live.unit_names[0]][:CYCLES]],
                           times, [d[1] for d in draws])
    starts = np.interp([r.start_time for r in records[live.unit_names[0]][:CYCLES]],
                       times, [d[1] for d in draws])
    # (linear interpolation at switches off the sample grid: up to q h / 4 per boundary)
    assert cumulative - starts == pytest.approx(
        [r.supply_port_mass for r in records[live.unit_names[0]][:CYCLES]], rel=1e-2)
    assert live.time - live.sample_period - 1e-9 <= draws[-1][0] <= live.time


def test_stamped_commands_reproduce_the_work_cycle(plant, units):
    """An external controller that sends the switch times the work cycle makes (each command
    ahead of its stamp) gives the same cycles; its end marker closes the last cycle."""
    reference = LiveMachine(plant, plant.machines[0], supply_model="ideal", units=units,
                            start_time=0.0)
    ref_records, _ = _play(reference, [0.01])
    switches = [[] for _ in units]
    for j, controller in enumerate(reference.simulation.controllers):
        for time in controller.forward_switch_times[:CYCLES + 1]:
            switches[j].append((time, 1.0))
        for time in controller.backward_switch_times[:CYCLES]:
            switches[j].append((time, 0.0))
        switches[j].sort()
    live = LiveMachine(plant, plant.machines[0], supply_model="ideal", units=units,
                       controller="stamped")
    for j, commands in enumerate(switches):
        cycle = 0
        for time, command in commands:
            cycle += command > 0.0
            live.push_command(j, time, command, cycle)
    records, _ = _play(live, [0.01])
    for name in live.unit_names:
        assert [r.supply_port_mass for r in records[name][:CYCLES]] == pytest.approx(
            [r.supply_port_mass for r in ref_records[name][:CYCLES]], rel=1e-9)
    # the end marker: a RETRACT with the next cycle index closes the open cycle
    marker = LiveMachine(plant, plant.machines[0], supply_model="ideal", units=units,
                         controller="stamped")
    marker.push_command(0, 0.0, 1.0, 1)
    marker.push_command(0, 0.5, 0.0, 1)
    marker.push_command(0, 1.5, 0.0, 2)          # end of cycle 1, no cycle 2
    marker.advance_to(2.0)
    closed = marker.take(0).records
    assert len(closed) == 1 and closed[0].cycle_index == 1
    assert closed[0].end_time == pytest.approx(1.5, abs=marker.block)


def test_played_cycles_end_where_the_next_would_start(plant, units):
    live = LiveMachine(plant, plant.machines[0], supply_model="ideal", units=units,
                       start_time=0.0, cycles=2)
    records, _ = _play(live, [0.02], until_cycles=2)
    live.advance_to(live.time + 3.0)
    for j, name in enumerate(live.unit_names):
        records[name] += live.take(j).records
        controller = live.simulation.controllers[j]
        assert len(records[name]) == 2 and len(controller.forward_switch_times) == 2
        last = records[name][-1]
        stop = last.end_time - controller.rear_contact_times[-1]
        assert stop == pytest.approx(units[j].work_cycle.stop_time, abs=live.block)


def test_stamped_commands_queue():
    commands = StampedCommands()
    commands.push(1.0, 1.0, 1)
    commands.push(2.0, 0.0, 1)
    assert commands.command(0.5) == 0.0 and commands.command(1.0) == 1.0
    assert commands.next_switch_time(0.0) == 1.0 and commands.next_switch_time(1.5) == 2.0
    assert commands.next_switch_time(2.5) == math.inf
    commands.push(1.5, 0.0, 1)                     # a newer decision replaces the later queue
    assert commands.command(1.7) == 0.0 and commands.next_switch_time(1.5) == math.inf
    commands.push(3.0, 0.0, 2)                     # end marker, not a switch
    assert commands.take_end_markers(2.9) == [] and commands.take_end_markers(3.0) == [3.0]
    assert commands.take_end_markers(10.0) == []


def test_tick_stats():
    stats = TickStats(period=0.01, lag_limit=5e-3, history=100)
    starts = 0.01 * np.arange(200)
    for start, lag in zip(starts, np.where(np.arange(200) % 50 == 0, 0.02, 0.001)):
        stats.record(start, lag)
    assert stats.ticks == 200 and stats.overruns == 4
    assert stats.max_lag == pytest.approx(0.02) and stats.percentile("lag", 50) == 0.001
    assert len(stats.lags) == 100                  # bounded history
    stats.record(2.5, 0.001)                       # 0.51 s after the previous tick started
    assert stats.max_delay == pytest.approx(0.5) and stats.overruns == 5
    stats.reset()
    assert stats.ticks == 0 and math.isnan(stats.percentile("delay", 99))
