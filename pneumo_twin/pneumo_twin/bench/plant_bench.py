"""Capacity of the ROS plant twin: how many actuation units this machine keeps in real time.

Offers: ``run(format="table" | "json")``, ``scaled_plant_file``, ``trial``, ``physics_cost``,
``composed_trial``.

Method
------
Composed layout (the default of ``pneumo-twin plant``): a plant of N actuation units in
machines of at most ``MACHINE_UNITS`` (the default plant's units A, B, C repeated; each
machine with the default machine's supply: extended, on the 40 mm live grid, line coupling as
offline; or the ideal supply), one ``machine_node`` process per machine and the compressor.
N grows (3, 6, 12, 24, ... doubling, no cap) for each machine size of ``MACHINE_SIZES`` (a
machine is one process: smaller machines spread over the cores) until a trial fails real time:
for every machine,
99 % of the ticks end with a lag (clock at the end of a tick minus the model time reached)
under 5 ms, 99 % start less than 5 ms late, and at most 1 % are overruns, over ``WINDOW``
seconds of work cycles after the first valve command. The largest passing N is
``max_units_in_real_time`` (best of the modes measured). ``cpu_per_unit_breakdown`` is measured
in the machine processes over the window, per unit: ``integration`` (the co-simulation of the
units and their supply, main thread), ``publishing`` (messages built and published),
``executor_timers`` (the rest of the main thread: the executor, timers, diagnostics) and
``other`` (the process's other threads: DDS); ``rss_per_unit_mb`` the resident memory of the
machine processes over N.

``extended_physics`` (``physics_cost``): the extended supply's physics alone, offline, in the
same run: a 12-unit machine co-simulated as the live twin runs it, and its network alone; the
units this machine's cores could hold on that CPU, with no ROS at all, bound what any layout
can reach.

Node-per-unit layout (``--layout nodes``, the former default) beside it, ideal supply, in one
process and one process per node (``ONE_PROCESS_COUNTS``, ``PROCESS_COUNTS``), with the keys of
earlier versions of this benchmark.

The machine is shared and noisy (other work on its 2 cores shows up as lag); the figures are
those of one run, with the load average printed beside them.

Run as ``pneumo-twin bench plant [--format json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["run", "scaled_plant_file", "trial", "composed_trial", "physics_cost", "WINDOW",
           "LAG_LIMIT",
           "MACHINE_UNITS", "MACHINE_SIZES"]

WINDOW = 4.0                 # [s] of work cycles measured per trial
LAG_LIMIT = 5e-3             # [s]
OVERRUN_FRACTION = 0.01
ONE_PROCESS_COUNTS = (6, 12, 18, 24)
PROCESS_COUNTS = (6, 12, 18)
ONE_PROCESS_BUDGET = 45.0    # [s] of node-per-unit one-process trials at most
TIME_BUDGET = 90.0           # [s] of node-per-unit trials at most
MACHINE_UNITS = 12           # most units per machine of the composed trials
MACHINE_SIZES = (MACHINE_UNITS, 6)    # machine sizes searched (a machine is one process)
COMPOSED_START = 3           # first N of the composed search (then doubling)
START_TIMEOUT = 120.0        # [s] for a plant's processes to start


def scaled_plant_file(count, directory, supply_model="ideal", machine_units=None):
    """Write the default plant with ``count`` units into ``directory``; return its path.

    The units are the default plant's A, B, C repeated (``unit_00``, ``unit_01``, ...); with
    ``machine_units``, in machines of at most that many units (``m00``, ``m01``, ...), each a
    copy of the default machine (its supply included); else all in one machine.
    """
    import yaml

    from pneumo_twin.config import default_config_path

    source = default_config_path()
    document = yaml.safe_load(source.read_text())
    plant = document["plant"]
    template = plant["machines"][0]
    base = template["units"]
    per_machine = machine_units or count
    machines = []
    for first in range(0, count, per_machine):
        machine = dict(template, supply_model=supply_model,
                       units=[dict(base[k % len(base)], name=f"unit_{k:02d}")
                              for k in range(first, min(count, first + per_machine))])
        if machine_units:
            machine["name"] = f"m{first // per_machine:02d}"
        machines.append(machine)
    plant["machines"] = machines
    record = plant["compressor"]["specific_power"].get("record")
    if record and not Path(record).is_absolute():
        plant["compressor"]["specific_power"]["record"] = str(
            (source.resolve().parent / record).resolve())
    path = Path(directory) / f"plant_{count}_{supply_model}_{per_machine}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def _rss_mb(pid):
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def _machine_values(runner, machine):
    return runner.monitor.diagnostics.get(f"pneumo_twin/{machine}/distribution",
                                          {}).get("values", {})


def composed_trial(count, directory, supply_model="extended", window=WINDOW, record=True,
                   machine_units=MACHINE_UNITS):
    """Run ``count`` units in the composed layout (machines of at most ``machine_units``),
    recorded (``record``); return the figures of the trial (a dict)."""
    from pneumo_twin.config import load_plant
    from pneumo_twin.plant.report import published_totals
    from pneumo_twin.plant.runner import PlantRunner
    from pneumo_twin.plant.supervision import child_cpu_seconds

    path = scaled_plant_file(count, directory, supply_model, machine_units=machine_units)
    plant = load_plant(path)
    names = [m.name for m in plant.machines]
    runner = PlantRunner(plant, str(path), processes=True, print_table=False,
                         log_dir=(Path(directory)
                                  / f"logs_c{count}_{supply_model}_{machine_units}"),
                         layout="composed",
                         record_dir=(Path(directory)
                                     / f"bag_c{count}_{supply_model}_{machine_units}"
                                     if record else None))
    result = {"units": count, "machines": len(names), "layout": "composed",
              "supply_model": supply_model, "machine_units": machine_units}
    started = time.monotonic()
    runner.start()
    try:
        def counting():
            return all(float(_machine_values(runner, m).get("ticks", 0)) > 0
                       and float(_machine_values(runner, m).get("model_time", 0))
                       > 1.2 for m in names)
        while len(runner.monitor.states_seen) < count or not counting():
            if time.monotonic() - started > START_TIMEOUT:
                result["error"] = f"the plant did not start within {START_TIMEOUT:g} s"
                return result
            runner.executor.spin_once(timeout_sec=0.05)
        result["start_s"] = time.monotonic() - started
        recorder = runner.recording.process.pid if record else None
        before = {m: dict(_machine_values(runner, m)) for m in names}
        recorder_cpu = child_cpu_seconds(recorder) if record else None
        t0 = time.monotonic()
        runner.spin_for(window + 1.1)        # diagnostics come once a second
        after = {m: dict(_machine_values(runner, m)) for m in names}
        span = time.monotonic() - t0
        if record:
            result["recorder_cpu"] = (child_cpu_seconds(recorder) - recorder_cpu) / span
        rss = [_rss_mb(child.pid) for spec, child in runner.children if spec.kind == "machine"]
    finally:
        runner.stop()
    if record:
        bag = runner.recording.summary(published_totals(runner.monitor))
        result.update(recorded_messages=bag["message_count"], bag_closed=bag["closed"],
                      not_recorded=sum(c["published"] - c["recorded"]
                                       for c in bag["not_recorded"].values()))
    final = {m: _machine_values(runner, m) for m in names}
    p99 = [float(final[m].get("lag_p99", "nan")) for m in names]
    delays = [float(final[m].get("tick_delay_p99", "nan")) for m in names]
    fractions = [int(final[m].get("overruns", 0)) / max(1, int(final[m].get("ticks", 1)))
                 for m in names]
    behind = [float(final[m].get("behind", "nan")) for m in names]
    result.update(lag_p99_ms=1e3 * max(p99), tick_delay_p99_ms=1e3 * max(delays),
                  max_lag_ms=1e3 * max(float(final[m].get("max_lag", "nan")) for m in names),
                  overruns=sum(int(final[m].get("overruns", 0)) for m in names),
                  worst_overrun_fraction=max(fractions), behind_s=max(behind))
    result["real_time"] = bool(max(p99) < LAG_LIMIT and max(delays) < LAG_LIMIT
                               and max(fractions) <= OVERRUN_FRACTION)
    breakdown = {"integration": 0.0, "publishing": 0.0, "executor_timers": 0.0, "other": 0.0}
    elapsed = 0.0
    for m in names:
        a, b = before[m], after[m]
        if not a or not b:
            continue
        d = {key: float(b[key]) - float(a[key]) for key in
             ("cpu_integration", "cpu_publishing", "cpu_main_thread", "cpu_process")}
        elapsed = max(elapsed, float(b["model_time"]) - float(a["model_time"]))
        breakdown["integration"] += d["cpu_integration"]
        breakdown["publishing"] += d["cpu_publishing"]
        breakdown["executor_timers"] += (d["cpu_main_thread"] - d["cpu_integration"]
                                         - d["cpu_publishing"])
        breakdown["other"] += d["cpu_process"] - d["cpu_main_thread"]
    seconds = elapsed if elapsed > 0 else span
    result["cpu_per_unit_breakdown"] = {k: v / seconds / count for k, v in breakdown.items()}
    result["cpu_per_unit"] = sum(result["cpu_per_unit_breakdown"].values())
    rss = [r for r in rss if r is not None]
    result["rss_per_unit_mb"] = sum(rss) / count if rss else None
    result["rss_per_machine_process_mb"] = sum(rss) / len(rss) if rss else None
    return result


def physics_cost(directory, machine_units=MACHINE_UNITS, duration=2.0):
    """CPU of the extended supply's physics alone, offline (no ROS): a machine of
    ``machine_units`` units (the composed trials' plant) co-simulated as the live twin runs it
    (line coupling, 40 mm, samples every 2 ms, advanced in 5 ms ticks) over ``duration`` [s]
    of work cycles, and its supply network alone (the same steps, no draws).

    Returns a dict: CPU [s] per simulated second of the machine and of its network, per unit,
    and the units that this machine's cores could hold on the physics alone.
    """
    from pneumo_twin.config import load_plant
    from pneumo_twin.models.live_machine import LiveMachine

    path = scaled_plant_file(machine_units, directory, "extended", machine_units=machine_units)
    plant = load_plant(path)
    live = LiveMachine(plant, plant.machines[0], start_time=0.1, sample_period=2e-3)
    tick = 5e-3

    def run(seconds):
        end = live.time + seconds
        while live.time < end - 1e-9:
            live.advance_to(live.time + tick)
            for j in range(machine_units):
                live.take(j)

    run(0.5)                            # the first motions (and any compilation) not timed
    start = time.process_time()
    run(duration)
    machine = (time.process_time() - start) / duration
    network = live.simulation.supply.network
    steps = int(round(duration / network.time_step))
    start = time.process_time()
    network.advance(steps)
    supply = (time.process_time() - start) / duration
    cores = os.cpu_count() or 1
    return {"machine_units": machine_units, "cells": network.cell_count,
            "time_step_s": network.time_step, "block_s": live.block,
            "machine_cpu_per_s": machine, "network_cpu_per_s": supply,
            "cpu_per_unit": machine / machine_units,
            "units_cores_hold_on_physics_alone": cores * machine_units / machine}


def _composed_search(directory, supply_model):
    """Grow N for each machine size of ``MACHINE_SIZES`` until real time fails; return (the
    largest N in real time, the machine size it had, the trials). A trial whose plant is the
    one of a larger size already run (N not above the smaller size) is not run again."""
    trials, best, best_size = [], 0, None
    for size in MACHINE_SIZES:
        count = COMPOSED_START
        while True:
            if count <= size and any(t["units"] == count for t in trials):
                result = next(t for t in trials if t["units"] == count)    # the same plant
            else:
                result = composed_trial(count, directory, supply_model, machine_units=size)
                trials.append(result)
            if not result.get("real_time"):
                break
            if count > best:
                best, best_size = count, size
            count *= 2
    return best, best_size, trials


def trial(count, processes, directory, supply_model="ideal", window=WINDOW):
    """Run one plant of ``count`` units; return its figures (a dict)."""
    from pneumo_twin.plant.runner import PlantRunner
    from pneumo_twin.config import load_plant

    path = scaled_plant_file(count, directory, supply_model)
    plant = load_plant(path)
    runner = PlantRunner(plant, str(path), processes=processes, print_table=False,
                         log_dir=Path(directory) / f"logs_{count}_{int(processes)}",
                         layout="nodes")
    started = time.monotonic()
    runner.start()
    result = {"units": count, "processes": processes, "supply_model": supply_model}
    try:
        deadline = time.monotonic() + 60.0
        while len(runner.monitor.states_seen) < count or _waiting(runner):
            if time.monotonic() > deadline:
                result["error"] = "the nodes did not start within 60 s"
                return result
            runner.executor.spin_once(timeout_sec=0.05)
        result["start_s"] = time.monotonic() - started
        runner.spin_for(1.5)            # the first EXTEND is 1 s after the controller starts
        cpu0, own0, t0 = runner.child_cpu_seconds(), _own_cpu(), time.monotonic()
        runner.spin_for(window)
        cpu1, own1, t1 = runner.child_cpu_seconds(), _own_cpu(), time.monotonic()
    finally:
        runner.stop()
    span = t1 - t0
    lags, p99, delays, overruns, fractions = [], [], [], [], []
    for machine, unit in plant.units():
        values = runner.monitor.diagnostics.get(
            f"pneumo_twin/{machine.name}/{unit.name}/actuator", {}).get("values", {})
        ticks = max(1, int(values.get("ticks", 1)))
        lags.append(float(values.get("max_lag", "nan")))
        p99.append(float(values.get("lag_p99", "nan")))
        delays.append(float(values.get("tick_delay_p99", "nan")))
        overruns.append(int(values.get("overruns", 0)))
        fractions.append(int(values.get("overruns", 0)) / ticks)
    result.update(max_lag_ms=1e3 * max(lags), lag_p99_ms=1e3 * max(p99),
                  tick_delay_p99_ms=1e3 * max(delays), overruns=sum(overruns),
                  worst_overrun_fraction=max(fractions))
    result["real_time"] = bool(max(p99) < LAG_LIMIT and max(delays) < LAG_LIMIT
                               and max(fractions) <= OVERRUN_FRACTION)
    if processes:
        per = {name: (cpu1[name] - cpu0.get(name, 0.0)) / span for name in cpu1}
        actuators = [v for k, v in per.items() if k.endswith("_actuator")]
        result["cpu_per_unit"] = sum(actuators) / max(1, len(actuators))
        result["cpu_other_nodes"] = {k: v for k, v in per.items()
                                     if not k.endswith("_actuator")}
        result["cpu_total"] = sum(per.values()) + (own1 - own0) / span
    else:
        result["cpu_total"] = (own1 - own0) / span
        result["cpu_per_unit"] = result["cpu_total"] / count
    return result


def _waiting(runner):
    controller = runner.monitor.diagnostics.get(
        f"pneumo_twin/{runner.plant.machines[0].name}/cycle_controller")
    return controller is None or controller["message"].startswith("waiting")


def _own_cpu():
    times = os.times()
    return times.user + times.system


def _search(counts, processes, directory, deadline):
    trials, best = [], 0
    for count in counts:
        if time.monotonic() > deadline:
            break
        result = trial(count, processes, directory)
        trials.append(result)
        if not result.get("real_time"):
            break
        best = count
    return best, trials


def run(format="table"):
    """Run the benchmark and print a table (``format="table"``) or one JSON object."""
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="pneumo-plant-bench-") as directory:
        best_ext, size_ext, composed_ext = _composed_search(directory, "extended")
        best_ideal, size_ideal, composed_ideal = _composed_search(directory, "ideal")
        extended = trial(3, True, directory, supply_model="extended")
        physics = physics_cost(directory)
        nodes_start = time.monotonic()
        best_one, one = _search(ONE_PROCESS_COUNTS, False, directory,
                                nodes_start + ONE_PROCESS_BUDGET)
        best_proc, proc = _search(PROCESS_COUNTS, True, directory, nodes_start + TIME_BUDGET)
    per_unit = [t["cpu_per_unit"] for t in proc if "cpu_per_unit" in t]
    modes = {"composed_extended": best_ext, "composed_ideal": best_ideal,
             "nodes_one_process": best_one, "nodes_processes": best_proc}
    best_mode = max(modes, key=modes.get)
    passing = [t for t in composed_ext + composed_ideal if t.get("real_time")]
    reference = max(passing, key=lambda t: t["units"]) if passing else \
        (composed_ext + composed_ideal)[0]
    result = {
        "max_units_in_real_time": modes[best_mode],
        "max_units_in_real_time_mode": best_mode,
        "max_units_in_real_time_composed_extended": best_ext,
        "max_units_in_real_time_composed_ideal": best_ideal,
        "machine_units_composed_extended": size_ext,
        "machine_units_composed_ideal": size_ideal,
        "cpu_per_unit_breakdown": reference.get("cpu_per_unit_breakdown"),
        "cpu_per_unit_breakdown_trial": {k: reference.get(k) for k in
                                         ("units", "machines", "machine_units",
                                          "supply_model")},
        "rss_per_unit_mb": reference.get("rss_per_unit_mb"),
        "trials_composed_extended": composed_ext,
        "trials_composed_ideal": composed_ideal,
        "cpu_per_unit": min(per_unit) if per_unit else None,
        "cpu_per_unit_one_process": one[0]["cpu_per_unit"] if one else None,
        "max_units_in_real_time_one_process": best_one,
        "max_units_in_real_time_processes": best_proc,
        "lag_limit_ms": LAG_LIMIT * 1e3,
        "extended_physics": physics,
        "distribution_cpu_extended_3_units": extended.get("cpu_other_nodes", {}).get(
            "machine_1_distribution"),
        "default_plant_extended_processes": extended,
        "trials_one_process": one,
        "trials_processes": proc,
        "load_average": os.getloadavg(),
        "cores": os.cpu_count(),
        "runtime_s": time.monotonic() - start,
    }
    if format == "json":
        print(json.dumps(result, indent=1))
        return result
    print("plant twin capacity: units in real time (lag and tick delay p99 < 5 ms, <= 1 % "
          "overruns)")
    print(f"  composed, extended supply (40 mm, line coupling): {best_ext}"
          + (f" (machines of {size_ext})" if size_ext else ""))
    print(f"  composed, ideal supply:                           {best_ideal}"
          + (f" (machines of {size_ideal})" if size_ideal else ""))
    print(f"  node per unit, ideal supply, one process:         {best_one}")
    print(f"  node per unit, ideal supply, process per node:    {best_proc}")
    print(f"  extended physics alone (offline, {physics['machine_units']}-unit machine): "
          f"{_pct(physics['cpu_per_unit'])} of a core per unit, network "
          f"{_pct(physics['network_cpu_per_s'])} per machine; {result['cores']} cores hold "
          f"{physics['units_cores_hold_on_physics_alone']:.0f} units on the physics alone")
    b = result["cpu_per_unit_breakdown"] or {}
    print(f"  CPU per unit ({reference.get('units')} units, {reference.get('supply_model')}): "
          + ", ".join(f"{k} {_pct(v)}" for k, v in b.items())
          + f"; RSS per unit {result['rss_per_unit_mb'] or float('nan'):.1f} MB")
    print(f"{'layout':<9} {'supply':<8} {'N':>4} {'per m':>5} {'start s':>8} {'lag p99':>8} "
          f"{'delay p99':>9} {'max lag':>8} {'behind s':>8} {'CPU/unit':>8} {'real time':>9} "
          f"{'bag msgs':>8} {'lost':>5}")
    nan = float("nan")
    for t in composed_ext + composed_ideal:
        print(f"{'composed':<9} {t['supply_model']:<8} {t['units']:>4} "
              f"{t.get('machine_units', MACHINE_UNITS):>5} "
              f"{t.get('start_s', nan):>8.1f} {t.get('lag_p99_ms', nan):>8.2f} "
              f"{t.get('tick_delay_p99_ms', nan):>9.2f} {t.get('max_lag_ms', nan):>8.1f} "
              f"{t.get('behind_s', nan):>8.2f} {_pct(t.get('cpu_per_unit')):>8} "
              f"{str(t.get('real_time')):>9} {t.get('recorded_messages') or 0:>8} "
              f"{t.get('not_recorded', '-'):>5}{'  ' + t['error'] if 'error' in t else ''}")
    print(f"{'mode':<12} {'N':>3} {'start s':>8} {'lag p99':>8} {'delay p99':>9} "
          f"{'max lag':>8} {'overruns':>8} {'CPU total':>9} {'real time':>9}")
    for t in [extended] + one + proc:
        mode = "processes" if t["processes"] else "one process"
        print(f"{mode:<12} {t['units']:>3} {t.get('start_s', nan):>8.1f} "
              f"{t.get('lag_p99_ms', nan):>8.2f} {t.get('tick_delay_p99_ms', nan):>9.2f} "
              f"{t.get('max_lag_ms', nan):>8.2f} {t.get('overruns', 0):>8} "
              f"{_pct(t.get('cpu_total')):>9} {str(t.get('real_time')):>9}"
              f"{'  (' + t['supply_model'] + ')' if t['supply_model'] != 'ideal' else ''}")
    print(f"load average {result['load_average'][0]:.2f} on {result['cores']} cores; "
          f"{result['runtime_s']:.0f} s")
    return result


def _pct(value):
    return "-" if value is None else f"{100 * value:.1f} %"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    run(format="json" if args.json else "table")
    return 0


if __name__ == "__main__":
    sys.exit(main())
