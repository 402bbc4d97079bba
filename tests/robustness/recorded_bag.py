"""A recorded bag with known cycles, for the damage tests: two units, SupplyDraw and
ValveCommand topics as the twin records them, many small chunks."""
from __future__ import annotations

import math

import numpy as np

PERIOD = 0.5  # [s]
T0 = 100.0  # model time of the first sample [s]
LEAD = 0.2033  # first EXTEND after the record starts [s]
WALL = 1_700_000_000 * 10**9  # log time of T0 [ns]
SAMPLES, DT = 10, 0.001  # samples per SupplyDraw message, their spacing [s]


def masses_g(cycles, unit_index):
    """Known air mass of each cycle [g] (different every cycle, so a merge shows)."""
    k = np.arange(cycles)
    return 1.2 + 0.05 * np.sin(1.3 * k + unit_index) + 0.01 * unit_index


def _cumulative(t, starts, masses):
    total = np.zeros_like(t)
    for start, mass in zip(starts, masses):
        x = np.clip((t - start) / (0.6 * PERIOD), 0.0, 1.0)
        total += mass * 0.5 * (1.0 - np.cos(math.pi * x))
    return total


def _stamp(msg, seconds):
    msg.header.stamp.sec = int(seconds)
    msg.header.stamp.nanosec = int(round((seconds - int(seconds)) * 1e9))


def write_recorded_bag(path, cycles=30, units=("unit_a", "unit_b"), chunk_size=4096):
    """Write the bag at ``path``; returns it. Log time = wall clock at the model time."""
    from rclpy.serialization import serialize_message

    from pneumo_msgs.msg import SupplyDraw, ValveCommand
    from pneumo_twin.bag import write_bag

    starts = [T0 + LEAD + k * PERIOD for k in range(cycles + 1)]
    end = starts[-1] + 0.2
    messages = []
    topics = []
    for index, unit in enumerate(units):
        masses = masses_g(cycles, index) * 1e-3
        draw, command = f"/m1/{unit}/supply_draw", f"/m1/{unit}/valve_command"
        topics += [(draw, "pneumo_msgs/msg/SupplyDraw"),
                   (command, "pneumo_msgs/msg/ValveCommand")]
        last = T0 + (SAMPLES - 1) * DT
        while last <= end:
            times = last - (SAMPLES - 1 - np.arange(SAMPLES)) * DT
            msg = SupplyDraw(machine="m1", unit=unit,
                             cycle_index=int(np.searchsorted(starts, last, side="right")),
                             sample_period=DT)
            msg.cumulative_mass = _cumulative(times, starts[:-1], masses).tolist()
            msg.mass_flow = [math.nan] * SAMPLES
            _stamp(msg, last)
            messages.append((last, draw, serialize_message(msg)))
            last += SAMPLES * DT
        for k, start in enumerate(starts):
            for kind, when in ((ValveCommand.EXTEND, start), (ValveCommand.RETRACT,
                                                              start + 0.3)):
                msg = ValveCommand(unit=unit, command=kind, cycle_index=k + 1)
                _stamp(msg, when)
                messages.append((when, command, serialize_message(msg)))
    messages.sort(key=lambda m: m[0])
    write_bag(path, topics, [(topic, data, WALL + int(round((t - T0) * 1e9)))
                             for t, topic, data in messages], chunk_size=chunk_size)
    return path
