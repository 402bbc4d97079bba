"""The default plant as separate ROS processes: agreement with the offline machine model,
exact mass at the compressor with dropped draw messages, real time.

One run serves the three tests (about 15-20 s: five cycles of every unit, unit_c's being
2.7 s long); the offline reference runs after it, so it takes no CPU from the real-time run.
"""
from __future__ import annotations

import pytest

from twinlib import actuator_status, diag_values, spin_until, start_plant

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(240)]

CYCLES = 5
DROP_EVERY = 3          # unit_b publishes only two of every three SupplyDraw messages
LAG_LIMIT = 5e-3        # [s]
AGREEMENT = 0.02        # relative, per cycle


@pytest.fixture(scope="module")
def plant_run(tmp_path_factory):
    plant, runner = start_plant(tmp_path_factory.mktemp("logs"), cycles=CYCLES,
                                settings=[("unit_b", "drop_every_n_draw", DROP_EVERY)])
    try:
        spin_until(runner, lambda: runner.monitor.completed_cycles() >= CYCLES, 120,
                   f"{CYCLES} cycle reports of every unit")
    finally:
        runner.stop()
    return plant, runner


@pytest.fixture(scope="module")
def offline(plant_run):
    from pneumo_twin.models.coupling import DEFAULT_COUPLING_INTERVAL
    from pneumo_twin.models.machine import simulate_machine

    plant, _ = plant_run
    # like for like: the twin holds p_s through the filter, in 2 ms draw samples
    return simulate_machine(plant, cycles=CYCLES, coupling="filter",
                            coupling_interval=DEFAULT_COUPLING_INTERVAL)


def test_cycle_air_mass_agrees_with_the_offline_model(plant_run, offline):
    plant, runner = plant_run
    errors = {}
    for unit in offline.unit_names:
        ros = [row["air_mass"] for row in
               sorted(runner.monitor.reports[f"machine_1/{unit}"],
                      key=lambda r: r["cycle_index"])][:CYCLES]
        reference = offline.air_masses(unit, plant.accounting)[:CYCLES]
        assert len(ros) == CYCLES
        errors[unit] = [r / m - 1.0 for r, m in zip(ros, reference)]
    print("per-cycle air-mass error ROS vs offline [%]:",
          {u: [round(100 * e, 3) for e in es] for u, es in errors.items()})
    worst = max(abs(e) for es in errors.values() for e in es)
    assert worst < AGREEMENT, errors


def test_compressor_mass_is_the_sum_of_the_cumulative_draws_exactly(plant_run):
    _, runner = plant_run
    monitor = runner.monitor
    compressor = diag_values(monitor, "pneumo_twin/plant/compressor")
    total = 0.0
    for unit in ("unit_a", "unit_b", "unit_c"):
        actuator = diag_values(monitor, actuator_status("machine_1", unit))
        final = float(actuator["cumulative_mass"])
        assert final > 1e-3                      # five cycles of a few grams
        assert float(compressor[f"machine_1/{unit}.cumulative_mass"]) == final
        total += final
    dropped = int(diag_values(monitor, actuator_status("machine_1", "unit_b"))["draw_dropped"])
    assert dropped > 10
    assert float(compressor["cumulative_mass"]) == total
    assert monitor.compressor["cumulative_mass"] == total


def test_actuators_keep_real_time(plant_run):
    _, runner = plant_run
    for unit in ("unit_a", "unit_b", "unit_c"):
        values = diag_values(runner.monitor, actuator_status("machine_1", unit))
        ticks = int(values["ticks"])
        model_time = float(values["model_time"])
        print(f"{unit}: lag p50 {float(values['lag_p50']) * 1e3:.2f} ms, p99 "
              f"{float(values['lag_p99']) * 1e3:.2f} ms, max {float(values['max_lag']) * 1e3:.2f}"
              f" ms; tick delay p99 {float(values['tick_delay_p99']) * 1e3:.2f} ms, max "
              f"{float(values['max_tick_delay']) * 1e3:.2f} ms; overruns {values['overruns']} "
              f"of {ticks} ticks in {model_time:.1f} s")
        assert ticks > 900                       # at least 9 s of cycling at 100 Hz
        # The model time is within 5 ms of the clock at the end of 99 % of the ticks, and
        # at most 2 % of the ticks are overruns (lag or tick delay over 5 ms). The largest
        # lag is printed, not asserted: other work on a shared 2-core machine can hold a
        # process off the CPU for longer than that, which the overrun count then shows.
        assert float(values["lag_p99"]) < LAG_LIMIT
        assert float(values["tick_delay_p99"]) < LAG_LIMIT
        assert int(values["overruns"]) <= max(2, ticks // 50)
