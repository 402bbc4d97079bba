#!/usr/bin/env python3
"""Block study of the line coupling (docs/extended.md, "The block"): how the coupling block and
the hold of the incoming wave change per-cycle air masses, the supply pipes' ringing and the
CPU of a machine.

Run (about 5 min on 2 cores):

    . scripts/env && python scripts/line_block_study.py [--output out/line_block]

Prints three tables (Markdown) and writes them as JSON:

1. Per-cycle air mass (cycles 1-5 of every unit) against a reference (zero-order hold over
   0.125 ms blocks, integrator tolerance 1e-6) for three machines: the default plant, a weak
   supply (regulator C = 1e-8, 6 mm supply pipes) and 4 mm supply pipes.
2. Ringing of the wave pressure at each unit's valve inlet (deviation from its 10 ms moving mean,
   rms after 0.5 s) on the default plant, 40 mm grid.
3. CPU per unit of a 12-unit machine (the default units repeated, extended supply, 40 mm) per
   simulated second, and the integrator's steps: each scheme block by block, and the default
   as the co-simulation runs it, in compiled stretches of quiet blocks.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

SCHEMES = (("zero_order", 1e-3, "held, 1 ms (former)"),
           ("zero_order", 5e-4, "held, 0.5 ms"),
           ("first_order", 1e-3, "ramp, 1 ms"),
           ("first_order", None, "ramp, default block (this version)"))
REFERENCE = ("zero_order", 1.25e-4, 1e-6)
CYCLES = 5


def _plant_variant(name, directory):
    from pneumo_twin.config import default_config_path, load_plant

    source = default_config_path()
    document = yaml.safe_load(source.read_text())
    machine = document["plant"]["machines"][0]
    if name == "weak supply":
        machine["regulator"]["sonic_conductance"] = 1.0e-8
        for unit in machine["units"]:
            unit["supply_pipe"] = {"length": 2.4, "inner_diameter": 0.006}
    elif name == "4 mm pipes":
        for unit in machine["units"]:
            unit["supply_pipe"] = {"length": 2.4, "inner_diameter": 0.004}
    spec = document["plant"]["compressor"]["specific_power"]
    spec["record"] = str((source.parent / spec["record"]).resolve())
    path = Path(directory) / f"{name.replace(' ', '_')}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return load_plant(path)


def _masses(plant, hold, block, tolerance=1e-5):
    from pneumo_twin.models.machine import simulate_machine

    started = time.process_time()
    result = simulate_machine(plant, cycles=CYCLES, coupling_interval=block, wave_hold=hold,
                              relative_tolerance=tolerance)
    masses = {unit: list(result.air_masses(unit, plant.accounting)[:CYCLES])
              for unit in result.unit_names}
    return masses, time.process_time() - started, result.coupling_interval


def accuracy_table(directory):
    rows = []
    for name in ("default plant", "weak supply", "4 mm pipes"):
        plant = _plant_variant(name, directory)
        print(f"{name}: reference ...", file=sys.stderr, flush=True)
        reference, _, _ = _masses(plant, REFERENCE[0], REFERENCE[1], REFERENCE[2])
        for hold, block, label in SCHEMES:
            masses, cpu, interval = _masses(plant, hold, block)
            errors = [abs(a / b - 1.0) for unit in masses
                      for a, b in zip(masses[unit], reference[unit])]
            rows.append({"machine": name, "scheme": label, "block_ms": 1e3 * interval,
                         "max_error_pct": 100 * max(errors),
                         "mean_error_pct": 100 * float(np.mean(errors)), "cpu_s": cpu})
            print(f"  {label}: max {rows[-1]['max_error_pct']:.3f} %", file=sys.stderr,
                  flush=True)
    return rows


def ringing_table():
    from pneumo_twin.config import default_config_path, load_plant
    from pneumo_twin.studies.extended_sensitivity import line_ringing

    plant = load_plant(default_config_path())
    rows = []
    for hold, block, label in (*SCHEMES, ("first_order", 1.25e-4, "ramp, 0.125 ms")):
        interval, ringing, drawn = line_ringing(plant, duration=1.6, settled=0.5,
                                                coupling_interval=block, wave_hold=hold)
        rows.append({"scheme": label, "block_ms": 1e3 * interval,
                     **{f"{unit}_kPa": value / 1e3 for unit, value in zip(drawn, ringing)}})
    return rows


def cpu_table(directory):
    from pneumo_twin.bench.plant_bench import scaled_plant_file
    from pneumo_twin.config import load_plant
    from pneumo_twin.models import unit_kernel as kernel
    from pneumo_twin.models.machine import MachineCoSimulation

    plant = load_plant(scaled_plant_file(12, directory, "extended", machine_units=12))
    rows = []
    # the schemes block by block (as they compare), then the default as it runs: many quiet
    # blocks per compiled call (models/line_stretch.py)
    for hold, block, label, stretches in ([scheme + (False,) for scheme in SCHEMES]
                                          + [SCHEMES[-1][:2] + ("ramp, default block, compiled "
                                                                "stretches", True)]):
        simulation = MachineCoSimulation(plant, plant.machines[0], history_interval=None,
                                         coupling_interval=block, wave_hold=hold,
                                         stretches=stretches)
        simulation.advance(0.3)                     # compiled kernels loaded, cycles started
        before = np.sum([m.counters for m in simulation.models], axis=0)
        started = time.process_time()
        simulation.advance(2.0)
        cpu = time.process_time() - started
        counters = np.sum([m.counters for m in simulation.models], axis=0) - before
        units = len(simulation.models)
        rows.append({"scheme": label, "block_ms": 1e3 * simulation.coupling_interval,
                     "cpu_pct_of_a_core_per_unit": 100 * cpu / 2.0 / units,
                     "steps_per_s_per_unit": counters[kernel.K_STEPS] / 2.0 / units,
                     "rejected_per_s_per_unit": counters[kernel.K_REJECTED] / 2.0 / units})
    return rows


def _markdown(rows):
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        lines.append("| " + " | ".join(f"{v:.3f}" if isinstance(v, float) else str(v)
                                       for v in row.values()) + " |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default="out/line_block", help="directory for the JSON")
    args = parser.parse_args(argv)
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as directory:
        tables = {"cpu": cpu_table(directory), "ringing": ringing_table(),
                  "accuracy": accuracy_table(directory)}
    (output / "line_block_study.json").write_text(json.dumps(tables, indent=2))
    for name, rows in tables.items():
        print(f"\n{name}\n\n{_markdown(rows)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
