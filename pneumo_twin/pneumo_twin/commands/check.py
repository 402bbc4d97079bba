"""``pneumo-twin check [CONFIG]``: the complete pre-flight of a plant configuration.

Validates the file (every key, unit and range, ROS 2 names, a supply and loads that can work),
reads and analyses the compressor's tank-filling record (e_m at p_d inside the record's range
and physically possible), bounds the work of each cycle, and (unless ``--quick``) resolves
every velocity target and simulates each unit's cycle once, as ``assess`` and the twin's nodes
will. Prints a summary and exits 0, or prints one line per problem and exits 2.
"""

import sys
from pathlib import Path

from pneumo_twin.commands.common import (add_config_argument, fail, load_plant_or_exit,
                                         preflight_problems)

__all__ = ["add_arguments", "run"]


def add_arguments(parser):
    add_config_argument(parser)
    parser.add_argument("--quick", action="store_true",
                        help="skip the simulation of each unit (targets and motion unchecked)")


def _progress(done, total, label):
    if sys.stderr.isatty() and done < total:
        print(f"check: simulating [{done + 1}/{total}] {label:<40}", end="\r", file=sys.stderr,
              flush=True)


def run(args):
    from pneumo_twin.config import default_config_path
    from pneumo_twin.models.measured import plant_specific_energy

    plant = load_plant_or_exit(args.config)
    path = args.config or str(default_config_path())
    problems = preflight_problems(plant, path, simulate=not args.quick, progress=_progress)
    if sys.stderr.isatty():
        print(" " * 60, end="\r", file=sys.stderr)
    if problems:
        fail("\n".join(problems))
    e_m = plant_specific_energy(plant, Path(path).parent)
    print(f"plant {plant.name}: {len(plant.machines)} machine(s), "
          f"{len(plant.units())} actuation unit(s), p_d = {plant.distribution_pressure:.4g} Pa, "
          f"e_m = {e_m / 1e3:.1f} kJ/kg")
    for machine, unit in plant.units():
        cycle = unit.work_cycle
        target = cycle.forward_velocity_target
        print(f"  {machine.name}/{unit.name}: case {unit.load_case or '-'}, "
              f"stroke {unit.stroke:.4g} m (s_es {unit.end_stop_pct:.3g} %), "
              f"v_p target {target if target is not None else '-'} m/s, "
              f"t_d {cycle.dwell_time:g} s, supply {machine.supply_model}")
    print("checked: configuration, compressor record, work bounds"
          + ("" if args.quick else ", targets and motion of every unit"))
    return 0
