"""The actuator node's core (models/live_unit.py), no ROS: stamped commands take effect at their
stamps whatever the clock's ticks, in stamp order and then arrival order; a late command takes
effect at the model time; duplicates change nothing; a command at a tick's end switches at that
time; the live unit computes what the offline model computes for the same switches; the supply
replay feeds every sample once."""
from __future__ import annotations

import math
import random
import subprocess
import sys

import pytest

from pneumo_twin.config import default_config_path, load_plant
from pneumo_twin.models.actuation_unit import ActuationUnitModel
from pneumo_twin.models.coupling import SupplyFilter, initial_supply_state
from pneumo_twin.models.cycle_records import CycleTracker
from pneumo_twin.models.live_unit import CommandQueue, LiveUnit, draw_rows
from pneumo_twin.models.record_replay import ScheduledValveCommand
from pneumo_twin.models.throttle_target import resolve_unit

SAMPLE_PERIOD = 1e-3


@pytest.fixture(scope="module")
def setting():
    plant = load_plant(default_config_path())
    machine, raw = plant.units()[0]
    unit = resolve_unit(raw, plant.ambient, supply_pressure=machine.supply_pressure,
                        supply_temperature=machine.supply_temperature)
    pressure, temperature = initial_supply_state(machine, plant.ambient)
    return unit, plant.ambient, pressure, temperature


def _live(setting):
    unit, ambient, pressure, temperature = setting
    return LiveUnit(unit, ambient, supply_pressure=pressure, supply_temperature=temperature,
                    supply_filter_time=0.0, sample_period=SAMPLE_PERIOD)


def _commands(rng, cycles):
    """A controller's stamped commands: EXTEND then RETRACT per cycle at random gaps (some
    shorter than a stroke, so that the valve is switched back before the end-stop)."""
    commands, time = [], rng.uniform(0.0, 0.05)
    for cycle in range(1, cycles + 1):
        commands.append((time, 1.0, cycle))
        time += rng.choice([rng.uniform(0.02, 0.15), rng.uniform(0.3, 0.8)])
        commands.append((time, 0.0, cycle))
        time += rng.uniform(0.2, 0.8)
    return commands, time


def _ticks(rng, end, stamps=()):
    """Tick times up to ``end``: random lengths, and some ticks ending exactly at a stamp."""
    times, t = set(), 0.0
    while t < end:
        t += rng.choice([rng.uniform(1e-4, 2e-3), rng.uniform(5e-3, 0.03), rng.uniform(0.05, 0.2)])
        times.add(min(t, end))
    times.update(s for s in stamps if rng.random() < 0.5)
    return sorted(times)


def _play(live, ticks):
    """Advance ``live`` tick by tick; its switches, end-stop events and records."""
    switches, events, records, draw = [], [], [], []
    for t in ticks:
        live.advance_to(t)
        output = live.take()
        switches += output.switches
        events += output.events
        records += output.records
        draw += output.draw
    return switches, events, records, draw


def _offline(setting, switch_times, commands, end):
    """The offline model through the same switches (one controller, one call)."""
    unit, ambient, pressure, temperature = setting
    model = ActuationUnitModel(unit, ambient, supply_pressure=pressure,
                               supply_temperature=temperature, valve_command=0.0)
    block = model.advance(end, ScheduledValveCommand(0.0, switch_times, commands), pressure,
                          temperature, output_interval=SAMPLE_PERIOD)
    tracker = CycleTracker(unit.name)
    return model, block, tracker.feed(block.events)


def _effective_switches(commands):
    """The (time, u) at which the command in force changes, from commands in arrival order
    (of commands at one time, the last one is in force)."""
    final = {}
    for time, command, _ in commands:
        final[time] = command
    switches, current = [], 0.0
    for time in sorted(final):
        if final[time] != current:
            switches.append((time, final[time]))
            current = final[time]
    return switches


def _assert_same_run(live_run, offline_run, switches):
    live_switches, live_events, live_records, _ = live_run
    _, block, offline_records = offline_run
    assert [s[0] for s in live_switches] == pytest.approx([s[0] for s in switches], abs=1e-12)
    assert [s[1] for s in live_switches] == [s[1] for s in switches]
    offline_events = [e for e in block.events if e.kind != "valve_switch"]
    assert [e.kind for e in live_events] == [e.kind for e in offline_events]
    assert [e.time for e in live_events] == pytest.approx([e.time for e in offline_events],
                                                          abs=2e-5)
    assert len(live_records) == len(offline_records)
    for mine, theirs in zip(live_records, offline_records):
        assert mine.start_time == pytest.approx(theirs.start_time, abs=1e-12)
        assert mine.end_time == pytest.approx(theirs.end_time, abs=1e-12)
        assert mine.supply_port_mass == pytest.approx(theirs.supply_port_mass, rel=1e-4)
        assert mine.exhausted_mass == pytest.approx(theirs.exhausted_mass, rel=1e-4,
                                                    abs=1e-9)
    return len(live_records)


def test_queue_orders_by_stamp_then_arrival_and_pops_each_command_once():
    rng = random.Random(11)
    for _ in range(200):
        queue = CommandQueue()
        pushed = []
        for _ in range(rng.randint(0, 30)):
            time = rng.choice([rng.uniform(0.0, 1.0), round(rng.uniform(0.0, 1.0), 1)])
            pushed.append(queue.push(time, rng.choice([0.0, 1.0]), rng.randint(0, 5)))
        assert len(queue) == len(pushed)
        popped, last_cut = [], -math.inf
        for cut in sorted(rng.uniform(-0.1, 1.1) for _ in range(5)) + [math.inf]:
            due = queue.pop_due(cut)
            assert all(last_cut < item.time <= cut for item in due)
            assert queue.next_time() > cut or not len(queue)
            popped += due
            last_cut = cut
        assert popped == sorted(pushed, key=lambda item: (item.time, item.sequence))
        assert len(queue) == 0 and queue.next_time() == math.inf


def test_commands_at_their_stamps_whatever_the_ticks_compute_the_offline_run(setting):
    """Commands pushed in random order, ticks of random lengths (some ending exactly at a
    stamp): the switches fall on the stamps, and events, cycles and masses are the offline
    model's through the same switches."""
    rng = random.Random(5)
    cycles = 0
    for _ in range(8):
        commands, end = _commands(rng, rng.randint(2, 3))
        live = _live(setting)
        for time, command, cycle in rng.sample(commands, len(commands)):
            live.push_command(time, command, cycle)
        run = _play(live, _ticks(rng, end, [c[0] for c in commands]))
        switches = _effective_switches(commands)
        offline = _offline(setting, [s[0] for s in switches], [s[1] for s in switches], end)
        cycles += _assert_same_run(run, offline, switches)
        # the draw samples: the offline samples' grid, none twice or missing at a tick, and
        # the same cumulative supply-port mass
        draw, offline_draw = run[3], draw_rows(offline[1].samples)
        assert [row[0] for row in draw] == pytest.approx([row[0] for row in offline_draw],
                                                         abs=1e-12)
        assert [row[1] for row in draw] == pytest.approx([row[1] for row in offline_draw],
                                                         rel=1e-4, abs=1e-9)
    assert cycles >= 8


def test_a_command_at_a_ticks_end_switches_at_that_time(setting):
    """A command stamped at the end of a tick is in force from there: no switch event yet
    (nothing advanced past it), then a switch at exactly that time in the next tick."""
    live = _live(setting)
    live.push_command(0.1, 1.0, 1)
    live.advance_to(0.1)
    first = live.take()
    assert live.command == 1.0 and not first.switches
    live.advance_to(0.15)
    assert [s[:2] for s in live.take().switches] == [(0.1, 1.0)]
    # pushed at the model time after the tick: switches there, not later
    live.push_command(live.time, 0.0, 1)
    live.advance_to(0.2)
    assert [s[:2] for s in live.take().switches] == [(0.15, 0.0)]


def test_late_commands_take_effect_at_the_model_time(setting):
    """A command stamped before the model time (it arrived late) switches at the model time
    of its arrival; the run is the offline run with the switches there."""
    rng = random.Random(8)
    cycles = late = 0
    for _ in range(6):
        commands, end = _commands(rng, 2)
        live = _live(setting)
        ticks = _ticks(rng, end + 0.1)      # until every command has arrived
        effective = []
        pending = [(time + rng.uniform(0.0, 0.05), (time, command, cycle))
                   for time, command, cycle in commands]
        switches, events, records, draw = [], [], [], []
        for t in ticks:
            # a command arrives at the first tick after its stamp plus a random delay
            while pending and pending[0][0] <= live.time:
                time, command, cycle = pending.pop(0)[1]
                live.push_command(time, command, cycle)
                effective.append((max(time, live.time), command, cycle))
            live.advance_to(t)
            output = live.take()
            switches += output.switches
            events += output.events
            records += output.records
        expected = _effective_switches(effective)
        offline = _offline(setting, [s[0] for s in expected], [s[1] for s in expected],
                           live.time)
        cycles += _assert_same_run((switches, events, records, draw), offline, expected)
        late += sum(time < e[0] for (time, _, _), e in zip(commands, effective))
    assert cycles >= 3 and late >= 6


def test_duplicate_commands_change_nothing(setting):
    """Each command sent twice (the same stamp, or later with the same value and cycle): the
    same switches, events and cycles as the commands sent once."""
    rng = random.Random(3)
    commands, end = _commands(rng, 2)
    once = _live(setting)
    for command in commands:
        once.push_command(*command)
    ticks = _ticks(rng, end)
    reference = _play(once, ticks)
    twice = _live(setting)
    for time, command, cycle in commands:
        twice.push_command(time, command, cycle)
        twice.push_command(time + rng.choice([0.0, rng.uniform(0.0, 0.1)]), command, cycle)
    repeated = _play(twice, ticks)
    assert [s[:2] for s in repeated[0]] == [s[:2] for s in reference[0]]
    assert [e.kind for e in repeated[1]] == [e.kind for e in reference[1]]
    assert [e.time for e in repeated[1]] == pytest.approx([e.time for e in reference[1]],
                                                          rel=1e-9)
    assert [r.supply_port_mass for r in repeated[2]] == pytest.approx(
        [r.supply_port_mass for r in reference[2]], rel=1e-9)


def test_an_end_marker_closes_the_cycle_at_its_stamp(setting):
    """RETRACT with the next cycle index while retracted: the open cycle ends at its stamp,
    with the model's totals there; a repeated marker closes nothing more."""
    live = _live(setting)
    for command in [(0.05, 1.0, 1), (0.6, 0.0, 1), (1.3, 0.0, 2), (1.35, 0.0, 2)]:
        live.push_command(*command)
    _, _, records, _ = _play(live, _ticks(random.Random(1), 1.5, [1.3]))
    assert len(records) == 1 and live.open_cycle_index == 1
    record = records[0]
    assert (record.start_time, record.end_time) == pytest.approx((0.05, 1.3), abs=1e-12)
    offline = _offline(setting, [0.05, 0.6], [1.0, 0.0], 1.3)
    tracker = CycleTracker(record.unit)
    tracker.feed(offline[1].events)
    expected = tracker.close(1.3, offline[0].totals)
    assert record.supply_port_mass == pytest.approx(expected.supply_port_mass, rel=1e-4)
    assert record.stop_time == pytest.approx(expected.stop_time, abs=2e-5)


def test_the_supply_replay_feeds_every_sample_once(setting):
    """Overlapping and repeated SupplyPressure windows feed the filter what the samples fed
    once, in time order, would (each held until the next); a window with fewer temperatures
    than pressures holds the filtered temperature for the rest."""
    unit, ambient, pressure, temperature = setting
    rng = random.Random(4)
    period, tau = 1e-3, 0.004
    for _ in range(20):
        n = rng.randint(5, 40)
        pressures = [pressure * rng.uniform(0.9, 1.05) for _ in range(n)]
        temperatures = [temperature + rng.uniform(-5.0, 5.0) for _ in range(n)]
        live = LiveUnit(unit, ambient, supply_pressure=pressure,
                        supply_temperature=temperature, supply_filter_time=tau)
        expected = SupplyFilter(tau, pressure, temperature)
        for i in range(n):
            expected.update(pressures[i], temperatures[i], period)
        last = -1
        while last < n - 1:       # windows [first, end] overlapping what was sent before
            first = rng.randint(max(0, last - 5), last + 1)
            end = rng.randint(last + 1, min(n - 1, last + 8))
            live.receive_supply(end * period, period, pressures[first:end + 1],
                                temperatures[first:end + 1])
            last = end
        assert live.filter.pressure == pytest.approx(expected.pressure, rel=1e-12)
        assert live.filter.temperature == pytest.approx(expected.temperature, rel=1e-12)
    live = LiveUnit(unit, ambient, supply_pressure=pressure, supply_temperature=temperature,
                    supply_filter_time=tau)
    live.receive_supply(2 * period, period, [0.9 * pressure] * 3, [temperature + 10.0])
    expected = SupplyFilter(tau, pressure, temperature)
    expected.update(0.9 * pressure, temperature + 10.0, period)
    for _ in range(2):
        expected.update(0.9 * pressure, expected.temperature, period)
    assert (live.filter.pressure, live.filter.temperature) == pytest.approx(
        (expected.pressure, expected.temperature), rel=1e-12)


def test_the_live_unit_imports_without_ros():
    code = ("import sys; sys.modules['rclpy'] = None; sys.modules['pneumo_msgs'] = None; "
            "import pneumo_twin.models.live_unit")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
