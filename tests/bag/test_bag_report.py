"""``bag report``: per-cycle air mass from recorded SupplyDraw + ValveCommand topics recovers
the known masses of a synthetic bag within 0.1 %, and the energy is e_m m_c."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from bagtools import run_module

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]

MASSES_G = [1.20, 1.25, 1.18, 1.30, 1.22]
PERIOD = 0.5  # [s]
T0 = 100.0  # model time of the first sample [s]
LEAD = 0.2033  # first EXTEND after the record starts [s], off the 1 ms sample grid
E_M = 4.5e5  # [J/kg]


def _cumulative(t, starts, masses):
    """Cumulative mass [kg]: each cycle draws its mass over the first 60 % of its period."""
    total = np.zeros_like(t)
    for start, mass in zip(starts, masses):
        x = np.clip((t - start) / (0.6 * PERIOD), 0.0, 1.0)
        total += mass * 0.5 * (1.0 - np.cos(math.pi * x))
    return total


def _stamp(msg, seconds):
    msg.header.stamp.sec = int(seconds)
    msg.header.stamp.nanosec = int(round((seconds - int(seconds)) * 1e9))


@pytest.fixture
def report_bag(tmp_path):
    from rclpy.serialization import serialize_message

    from pneumo_msgs.msg import SupplyDraw, ValveCommand
    from pneumo_twin.bag import write_bag

    masses = [m * 1e-3 for m in MASSES_G]
    starts = [T0 + LEAD + k * PERIOD for k in range(len(masses) + 1)]
    end = starts[-1] + 0.2
    messages = []
    wall = 1_700_000_000 * 10**9

    def add(topic, msg, model_time):
        messages.append((model_time, topic, serialize_message(msg)))

    for unit, with_commands in (("unit_a", True), ("unit_b", False)):
        n, dt = 10, 0.001
        last = T0 + (n - 1) * dt
        while last <= end:
            times = last - (n - 1 - np.arange(n)) * dt
            cycle = int(np.searchsorted(starts, last, side="right"))
            msg = SupplyDraw(machine="m1", unit=unit, cycle_index=cycle, sample_period=dt)
            msg.cumulative_mass = _cumulative(times, starts[:-1], masses).tolist()
            msg.mass_flow = [math.nan] * n
            _stamp(msg, last)
            add(f"/m1/{unit}/supply_draw", msg, last)
            last += n * dt
        if with_commands:
            for k, start in enumerate(starts):
                for command, when in ((ValveCommand.EXTEND, start),
                                      (ValveCommand.RETRACT, start + 0.3)):
                    msg = ValveCommand(unit=unit, command=command, cycle_index=k + 1)
                    _stamp(msg, when)
                    add(f"/m1/{unit}/valve_command", msg, when)
    messages.sort(key=lambda m: m[0])
    path = tmp_path / "report"
    write_bag(path, [("/m1/unit_a/supply_draw", "pneumo_msgs/msg/SupplyDraw"),
                     ("/m1/unit_a/valve_command", "pneumo_msgs/msg/ValveCommand"),
                     ("/m1/unit_b/supply_draw", "pneumo_msgs/msg/SupplyDraw")],
              [(topic, data, wall + int((t - T0) * 1e9)) for t, topic, data in messages])
    return path


def test_cycle_report_recovers_the_masses_from_valve_command_edges(report_bag):
    from pneumo_twin.bag.report import cycle_report

    units, skipped = cycle_report(report_bag)
    assert skipped == []
    by_unit = {u.unit: u for u in units}
    a = by_unit["unit_a"]
    assert a.command_topic == "/m1/unit_a/valve_command"
    assert a.cycles.boundary == "valve_command" and a.cycles.integrated == "cumulative_mass"
    np.testing.assert_allclose(a.cycles.mass * 1e3, MASSES_G, rtol=1e-3)
    np.testing.assert_allclose(a.cycles.duration, PERIOD, atol=1e-6)
    np.testing.assert_allclose(a.cycles.start[0], T0 + LEAD, atol=1e-6)
    np.testing.assert_allclose(a.cycles.energy(E_M), E_M * a.cycles.mass)
    # Without a command topic the draw's cycle_index delimits (one message of resolution).
    b = by_unit["unit_b"]
    assert b.command_topic is None and b.cycles.boundary == "cycle_marker"
    np.testing.assert_allclose(b.cycles.mass * 1e3, MASSES_G, rtol=1e-2)


def test_report_command_json_and_csv(report_bag):
    result = run_module("pneumo_twin.commands.bag", "report", report_bag, "--specific-energy",
                        str(E_M), "--format", "json")
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    report = json.loads(result.stdout)
    rows = [r for r in report["per_cycle"] if r["unit"] == "unit_a"]
    assert [r["cycle"] for r in rows] == [1, 2, 3, 4, 5]
    np.testing.assert_allclose([r["air_mass_g"] for r in rows], MASSES_G, rtol=1e-3)
    np.testing.assert_allclose([r["cycle_energy_J"] for r in rows],
                               [E_M * m * 1e-3 for m in MASSES_G], rtol=1e-3)
    summary = {u["unit"]: u for u in report["units"]}
    assert summary["unit_a"]["boundaries_from"] == "valve_command"
    csv = run_module("pneumo_twin.commands.bag", "report", report_bag, "--specific-energy",
                     str(E_M), "--format", "csv")
    assert csv.returncode == 0
    assert csv.stdout.splitlines()[0] == \
        "machine,unit,cycle,start_s,duration_s,air_mass_g,cycle_energy_J"
    assert len(csv.stdout.splitlines()) == 1 + 2 * len(MASSES_G)


def test_report_with_the_default_plant_config(report_bag):
    result = run_module("pneumo_twin.commands.bag", "report", report_bag, "--format", "json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["specific_energy_J_per_kg"] > 0
    assert "compressor" in report["specific_energy_from"]


def test_report_on_a_bag_without_draw_fails_in_one_line(tmp_path):
    from rclpy.serialization import serialize_message

    from pneumo_msgs.msg import ValveCommand
    from pneumo_twin.bag import write_bag

    write_bag(tmp_path / "nodraw", [("/c", "pneumo_msgs/msg/ValveCommand")],
              [("/c", serialize_message(ValveCommand()), 10**18)])
    result = run_module("pneumo_twin.commands.bag", "report", tmp_path / "nodraw",
                        "--specific-energy", "1e5")
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().startswith("pneumo-twin: error: ")
