"""The composed layout (one ``machine_node`` process per machine): live = offline, nothing lost.

One run of the default plant serves most tests: five cycles of every unit, unit_b
dropping every third SupplyDraw message, and, from unit_a's second cycle on, busy loops on
both cores at a higher priority than the machine for ``LOAD_S`` (started and stopped by the
test): the machine falls behind the clock, says so on /diagnostics, and catches up. Its
per-cycle air masses are compared with the offline co-simulation (``simulate_machine``, line
coupling, the same start time): the same blocks and the same coupling, so the same numbers.
A second run does the same for a weak supply (a regulator 20 times weaker, 6 mm supply pipes:
p_s falls to about 3.4 bar), recorded: the bag holds every message published. The offline
references run after the live runs, so they take no CPU from them.
"""
from __future__ import annotations

import subprocess
import sys
import time

import pytest
import yaml

from twinlib import actuator_status, diag_values, spin_until, start_plant

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(400)]

CYCLES = 5
DROP_EVERY = 3
AGREEMENT = 3e-3          # relative, per cycle and unit
LOAD_S = 3.0              # [s] of busy loops on both cores
START_DELAY = 1.0         # [s] machine_node's default first forward switch
MACHINE = "machine_1"
DISTRIBUTION = f"pneumo_twin/{MACHINE}/distribution"
COMPRESSOR = "pneumo_twin/plant/compressor"


def _busy_loops(seconds, count=2):
    """``count`` processes spinning for ``seconds`` at nice -19 (above the machine's -10)."""
    code = f"import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end: pass"
    return [subprocess.Popen(["nice", "-n", "-19", sys.executable, "-c", code])
            for _ in range(count)]


def _run(tmp_path, config=None, load=False, record=False):
    # cycles without end (the runner's cycles would stop each unit after its fifth cycle
    # while the others go on; offline, every unit cycles until the last has five)
    plant, runner = start_plant(tmp_path / "logs", layout="composed",
                                config=config,
                                settings=[("unit_b", "drop_every_n_draw", DROP_EVERY)],
                                record_dir=tmp_path / "bag" if record else None)
    loads, window = [], None
    try:
        monitor = runner.monitor
        if load:
            spin_until(runner, lambda: len(monitor.reports[f"{MACHINE}/unit_a"]) >= 2, 120,
                       "two cycles of unit_a")
            started = time.monotonic()
            loads = _busy_loops(LOAD_S)
            for process in loads:
                process.wait(timeout=LOAD_S + 30)
            window = (started, time.monotonic())
        spin_until(runner, lambda: monitor.completed_cycles() >= CYCLES, 240,
                   f"{CYCLES} cycle reports of every unit")
        if load:
            # caught up once its model time is within a few ticks of the clock
            spin_until(runner, lambda: float(diag_values(monitor, DISTRIBUTION).get(
                "behind", "inf")) < 0.05, 120, "the machine to catch up with the clock")
    finally:
        for process in loads:
            if process.poll() is None:
                process.kill()
        runner.stop()
    return plant, runner, window


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("composed"), load=True)


@pytest.fixture(scope="module")
def weak_config(tmp_path_factory):
    """The default plant with a regulator 20 times weaker and 6 mm supply pipes."""
    from pneumo_twin.config import default_config_path

    source = default_config_path()
    document = yaml.safe_load(source.read_text())
    machine = document["plant"]["machines"][0]
    machine["regulator"]["sonic_conductance"] = 1.0e-8
    for unit in machine["units"]:
        unit["supply_pipe"] = {"length": 2.4, "inner_diameter": 0.006}
    spec = document["plant"]["compressor"]["specific_power"]
    spec["record"] = str((source.parent / spec["record"]).resolve())
    path = tmp_path_factory.mktemp("weak") / "weak_supply.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def _offline(plant):
    from pneumo_twin.models.machine import simulate_machine

    machine = plant.machines[0]
    return simulate_machine(plant, cycles=CYCLES,
                            start_times=[START_DELAY] * len(machine.units))


def _errors(plant, runner, offline):
    errors = {}
    for unit in offline.unit_names:
        rows = sorted(runner.monitor.reports[f"{MACHINE}/{unit}"],
                      key=lambda r: r["cycle_index"])[:CYCLES]
        assert [r["cycle_index"] for r in rows] == list(range(1, CYCLES + 1)), unit
        reference = offline.air_masses(unit, plant.accounting)[:CYCLES]
        errors[unit] = [row["air_mass"] / mass - 1.0 for row, mass in zip(rows, reference)]
        times = [r.forward_motion_time for r in offline.cycles[unit][:CYCLES]]
        for row, forward in zip(rows, times):
            assert row["forward_motion_time"] == pytest.approx(forward, rel=AGREEMENT)
    print("per-cycle air mass, live vs offline [%]:",
          {u: [f"{100 * e:+.2e}" for e in es] for u, es in errors.items()})
    return errors


def test_live_cycles_are_the_offline_model_s_under_load(default_run):
    plant, runner, _ = default_run
    errors = _errors(plant, runner, _offline(plant))
    assert max(abs(e) for es in errors.values() for e in es) < AGREEMENT, errors


@pytest.fixture(scope="module")
def weak_run(tmp_path_factory, weak_config):
    return _run(tmp_path_factory.mktemp("weak_run"), config=weak_config, record=True)


def test_weak_supply_live_cycles_are_the_offline_model_s(weak_run):
    plant, runner, _ = weak_run
    offline = _offline(plant)
    assert offline.supply_pressure.min() < 4.0e5       # the supply is weak indeed
    errors = _errors(plant, runner, offline)
    assert max(abs(e) for es in errors.values() for e in es) < AGREEMENT, errors


def test_the_loaded_machine_reports_its_lag_and_catches_up(default_run):
    _, runner, (started, stopped) = default_run
    warnings = [(stamp, message) for stamp, name, level, message in runner.monitor.events
                if name == DISTRIBUTION and level == 1 and "behind real time" in message]
    print("WARN statuses of the machine:", [m for _, m in warnings][:3])
    assert any(started <= stamp <= stopped + 2.0 for stamp, _ in warnings), warnings
    values = diag_values(runner.monitor, DISTRIBUTION)
    assert int(values["overruns"]) > 0
    assert float(values["max_lag"]) > 0.2 * LOAD_S   # fell behind by a good part of the load
    assert float(values["behind"]) < 0.05            # and caught up (the run waited for it)


def test_compressor_mass_is_the_sum_of_the_units_cumulative_draws(default_run):
    _, runner, _ = default_run
    monitor = runner.monitor
    compressor = diag_values(monitor, COMPRESSOR)
    total = 0.0
    for unit in ("unit_a", "unit_b", "unit_c"):
        final = float(diag_values(monitor, actuator_status(MACHINE, unit))["cumulative_mass"])
        assert final > 5e-3                      # five cycles and more of a few grams
        assert float(compressor[f"{MACHINE}/{unit}.cumulative_mass"]) == final
        total += final
    assert int(diag_values(monitor, actuator_status(MACHINE, "unit_b"))["draw_dropped"]) > 2
    assert float(compressor["cumulative_mass"]) == total


def test_the_bag_holds_every_message_the_machine_published(weak_run):
    from pneumo_twin.plant.recording import twin_topics
    from pneumo_twin.plant.report import published_totals

    plant, runner, _ = weak_run
    published = published_totals(runner.monitor)
    recorded = {t.name: t.message_count for t in runner.recording.metadata.topics}
    topics = {name for name, _, _ in twin_topics(plant, layout="composed")}
    assert set(published) == topics == set(recorded)
    for name in topics:
        assert published[name] > 0 and recorded[name] == published[name], \
            (name, published[name], recorded[name])
