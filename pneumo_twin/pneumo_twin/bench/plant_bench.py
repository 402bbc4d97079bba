"""Speed of the ROS plant twin: CPU per actuator node at real time, and how many actuation
units this machine keeps in real time, in one process and as one process per node.

Offers: ``run(format="table" | "json")``, ``scaled_plant_file``, ``trial``.

Method
------
A plant of one machine with N actuation units (the default plant's units A, B, C repeated,
renamed ``unit_00``, ``unit_01``, ...; ideal supply, so that the actuator nodes are what is
measured) runs with its distribution, compressor and cycle controller for ``WINDOW`` seconds
of work cycles. A trial keeps real time when, for every actuator, 99 % of the ticks end with
a lag (clock at the end of a tick minus the model time it reached) under 5 ms, 99 % start
less than 5 ms late, and at most 1 % are overruns (lag or tick delay above 5 ms), counted from
the first valve command. The largest lag is reported beside: on this shared machine every
process is now and then held off the CPU for 10-20 ms, all at once, whatever runs. N grows
over ``ONE_PROCESS_COUNTS`` / ``PROCESS_COUNTS`` until a trial fails; the largest passing N is
reported. CPU per unit: the CPU time of each actuator process over the window (processes),
and the whole process's CPU over the window divided by N (one process). The extended supply
of the default plant (3 units, grid 0.02 m) is measured apart: its distribution node's CPU.

The machine is shared and noisy (other work on its 2 cores shows up as lag); the figures are
those of one run. Bounded: about 1.5 to 2 minutes.

Run as ``python -m pneumo_twin.bench.plant_bench [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["run", "scaled_plant_file", "trial", "WINDOW", "LAG_LIMIT"]

WINDOW = 4.0                 # [s] of work cycles measured per trial
LAG_LIMIT = 5e-3             # [s]
OVERRUN_FRACTION = 0.01
ONE_PROCESS_COUNTS = (6, 12, 18, 24)
PROCESS_COUNTS = (6, 12, 18)
ONE_PROCESS_BUDGET = 45.0    # [s] from the start: no new one-process trial after this
TIME_BUDGET = 90.0           # [s] from the start: no new trial at all after this


def scaled_plant_file(count, directory, supply_model="ideal"):
    """Write the default plant with ``count`` units into ``directory``; return its path."""
    import yaml

    from pneumo_twin.config import default_config_path

    source = default_config_path()
    document = yaml.safe_load(source.read_text())
    plant = document["plant"]
    machine = plant["machines"][0]
    base = machine["units"]
    machine["units"] = [dict(base[k % len(base)], name=f"unit_{k:02d}") for k in range(count)]
    machine["supply_model"] = supply_model
    plant["machines"] = [machine]
    record = plant["compressor"]["specific_power"].get("record")
    if record and not Path(record).is_absolute():
        plant["compressor"]["specific_power"]["record"] = str(
            (source.resolve().parent / record).resolve())
    path = Path(directory) / f"plant_{count}_{supply_model}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def trial(count, processes, directory, supply_model="ideal", window=WINDOW):
    """Run one plant of ``count`` units; return its figures (a dict)."""
    from pneumo_twin.plant.runner import PlantRunner
    from pneumo_twin.config import load_plant

    path = scaled_plant_file(count, directory, supply_model)
    plant = load_plant(path)
    runner = PlantRunner(plant, str(path), processes=processes, print_table=False,
                         log_dir=Path(directory) / f"logs_{count}_{int(processes)}")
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
        extended = trial(3, True, directory, supply_model="extended")
        best_one, one = _search(ONE_PROCESS_COUNTS, False, directory,
                                start + ONE_PROCESS_BUDGET)
        best_proc, proc = _search(PROCESS_COUNTS, True, directory, start + TIME_BUDGET)
    per_unit = [t["cpu_per_unit"] for t in proc if "cpu_per_unit" in t]
    result = {
        "cpu_per_unit": min(per_unit) if per_unit else None,
        "cpu_per_unit_one_process": one[0]["cpu_per_unit"] if one else None,
        "max_units_in_real_time_one_process": best_one,
        "max_units_in_real_time_processes": best_proc,
        "lag_limit_ms": LAG_LIMIT * 1e3,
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
    print("plant twin: actuator nodes at real time (lag and tick delay p99 < 5 ms, <= 1 % "
          "overruns), ideal supply")
    print(f"  CPU per actuator node (own process):        {_pct(result['cpu_per_unit'])}")
    print(f"  CPU per unit, all in one process:           "
          f"{_pct(result['cpu_per_unit_one_process'])}")
    print(f"  largest N in real time, one process:        {best_one}")
    print(f"  largest N in real time, one process per node: {best_proc}")
    print(f"  distribution node, extended supply (3 units, 0.02 m grid): "
          f"{_pct(result['distribution_cpu_extended_3_units'])}")
    print(f"{'mode':<12} {'N':>3} {'start s':>8} {'lag p99':>8} {'delay p99':>9} "
          f"{'max lag':>8} {'overruns':>8} {'CPU total':>9} {'real time':>9}")
    nan = float("nan")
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
