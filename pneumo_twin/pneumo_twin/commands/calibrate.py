"""``pneumo-twin calibrate [CONFIG] --unit [MACHINE/]UNIT RECORD [--fit NAME,...]``.

Fits the chosen unknowns of one actuation unit (default: Coulomb and viscous friction, both
dead volumes, both throttle orifice conductances; optional: moving mass, valve conductance C
and critical ratio b, check-valve cracking pressures) to a measured unit record, by least
squares of the paper's Table 1 errors sample by sample (:mod:`pneumo_twin.models.calibration`),
within the bounds of each key's range. Prints each value with its standard uncertainty, the
correlation matrix and the parameters the record does not identify, Table 1 before and after,
and the timing; writes to ``--output`` (default ``out/calibrate/``) a calibrated copy of the
plant file (``plant.yaml``, a comment on every fitted key naming the record and the date),
``calibration.json`` and an overlay plot (measured, start, fitted).
"""

import datetime
import json
import math
import os
import sys
import time
from pathlib import Path

from pneumo_twin.commands.common import add_config_argument, fail

__all__ = ["add_arguments", "run", "write_calibrated_plant"]


def add_arguments(parser):
    add_config_argument(parser)
    parser.add_argument("record", metavar="RECORD", help="unit record CSV (docs/records.md)")
    parser.add_argument("--unit", required=True, metavar="[MACHINE/]UNIT",
                        help="the actuation unit the record was taken on")
    parser.add_argument("--fit", metavar="NAME,...",
                        help="parameters to fit (default: coulomb_friction, viscous_friction, "
                             "dead_volume_alpha, dead_volume_beta, orifice_alpha, orifice_beta;"
                             " also moving_mass, valve_conductance, valve_critical_ratio, "
                             "cracking_pressure_alpha, cracking_pressure_beta)")
    parser.add_argument("--heat", default=None,
                        help="heat model of the fit: isothermal, adiabatic or convective:H "
                             "(default: the unit's own)")
    parser.add_argument("--workers", type=int, default=2,
                        help="processes for the finite-difference Jacobian (default 2)")
    parser.add_argument("--max-evaluations", type=int, default=40,
                        help="most residual evaluations of the optimiser (default 40)")
    parser.add_argument("--output", default=os.path.join("out", "calibrate"), metavar="DIR",
                        help="folder for plant.yaml, calibration.json and the plot "
                             "(default: out/calibrate)")
    parser.add_argument("--no-plot", action="store_true", help="write no plot")


def _config_path(config):
    from pneumo_twin.config import default_config_path
    return Path(config) if config else default_config_path()


def _unit_node(document, machine_name, unit_name):
    for machine in document["plant"]["machines"]:
        if machine["name"] == machine_name:
            for unit in machine["units"]:
                if unit["name"] == unit_name:
                    return unit
    raise KeyError(unit_name)


def _set_with_comment(mapping, key, value, comment):
    from ruamel.yaml.comments import CommentedMap

    if isinstance(mapping, CommentedMap):
        mapping.fa.set_block_style()
        mapping[key] = value
        mapping.ca.items.pop(key, None)
        mapping.yaml_add_eol_comment(comment, key)
    else:
        mapping[key] = value


def write_calibrated_plant(config_path, output_path, machine_name, unit_name, fitted, note):
    """A copy of the plant file with the fitted values of one unit, each commented.

    Parameters
    ----------
    config_path : str or os.PathLike
        The plant YAML.
    output_path : str or os.PathLike
        The copy; relative file paths in the plant (a tank-filling record) are rewritten
        relative to it.
    machine_name, unit_name : str
        The unit.
    fitted : list of (str, float, str)
        ``(key path under the unit, value, comment)``; a fitted throttle orifice drops the
        work cycle's velocity target that would otherwise reset it.
    note : str
        A comment line put at the top of the file.

    Returns
    -------
    list of str
        Other units whose values changed with it (they share a YAML anchor with the unit).
    """
    from ruamel.yaml import YAML

    from pneumo_twin.config import load_plant
    from pneumo_twin.models.calibration import unit_value

    yaml = YAML(typ="rt")
    yaml.preserve_quotes = True
    yaml.width = 100
    yaml.indent(mapping=2, sequence=4, offset=2)
    config_path, output_path = Path(config_path), Path(output_path)
    document = yaml.load(config_path.read_text(encoding="utf-8"))
    unit = _unit_node(document, machine_name, unit_name)
    targets = {"throttle_beta.orifice.sonic_conductance": "forward_velocity_target",
               "throttle_alpha.orifice.sonic_conductance": "backward_velocity_target"}
    for path, value, comment in fitted:
        *parents, key = path.split(".")
        node = unit
        for part in parents:
            node = node[part]
        _set_with_comment(node, key, float(f"{value:.6g}"), comment)
        target = targets.get(path)
        if target and target in unit["work_cycle"]:
            del unit["work_cycle"][target]
    source = document["plant"]["compressor"]["specific_power"]
    if source.get("record"):
        resolved = (config_path.resolve().parent / source["record"]).resolve()
        source["record"] = os.path.relpath(resolved, output_path.resolve().parent)
    with open(output_path, "w", encoding="utf-8") as out:
        out.writelines(f"# {line}\n" for line in note.splitlines())
        yaml.dump(document, out)
    before, after = load_plant(config_path), load_plant(output_path)
    changed = []
    for (machine, old), (_, new) in zip(before.units(), after.units()):
        if machine.name == machine_name and old.name == unit_name:
            continue
        if any(unit_value(old, path) != unit_value(new, path) for path, _, _ in fitted):
            changed.append(f"{machine.name}/{old.name}")
    return changed


def run(args):
    from pneumo_twin.commands.validate import plot_overlay, resolve_record_unit
    from pneumo_twin.errors import ConfigError, DomainError, SimulationError
    from pneumo_twin.models.calibration import DEFAULT_FIT, calibrate_unit

    started, cpu_started = time.perf_counter(), time.process_time()
    plant, machine, unit, record = resolve_record_unit(args)
    names = tuple(n.strip() for n in args.fit.split(",") if n.strip()) if args.fit else DEFAULT_FIT
    if args.workers < 1:
        fail(f"--workers = {args.workers}: must be >= 1")

    def progress(count, rms):
        print(f"\r  replay {count:3d}: rms error {rms:8.4f} %", end="", file=sys.stderr,
              flush=True)

    print(f"calibrating {machine.name}/{unit.name} on {record.path} ({len(record)} samples, "
          f"{record.duration:.3f} s): {', '.join(names)}; heat "
          f"{args.heat or unit.heat_exchange.mode}; {args.workers} process(es)")
    pool = None
    try:
        if args.workers > 1:
            from pneumo_twin.studies.runner import process_pool
            pool = process_pool(args.workers)
        result = calibrate_unit(unit, record, names, plant.ambient, heat=args.heat,
                                executor=pool, progress=progress,
                                max_evaluations=args.max_evaluations,
                                supply_temperature=machine.supply_temperature)
    except (DomainError, SimulationError) as error:
        print(file=sys.stderr)
        fail(f"{args.unit}: {error}")
    finally:
        if pool is not None:
            pool.shutdown()
    print(file=sys.stderr)
    _print_result(result)
    os.makedirs(args.output, exist_ok=True)
    stamp = datetime.date.today().isoformat()
    record_name = os.path.basename(record.path)
    fitted = []
    for parameter, value, sigma, flag in zip(result.parameters, result.values, result.sigmas,
                                             result.flags):
        comment = (f"[{parameter.unit}] calibrated {stamp} on {record_name}: +- {sigma:.2g}"
                   + (f" ({flag})" if flag else ""))
        fitted.append((parameter.path, float(value), comment))
    plant_path = os.path.join(args.output, "plant.yaml")
    try:
        shared = write_calibrated_plant(
            _config_path(args.config), plant_path, machine.name, unit.name, fitted,
            f"Calibrated copy: {machine.name}/{unit.name} fitted by pneumo-twin calibrate on "
            f"{record.path} ({stamp}).\n")
    except ConfigError as error:
        fail(f"the calibrated copy {plant_path} does not load: {error}")
    written = [plant_path]
    document = {
        "record": record.path, "unit": f"{machine.name}/{unit.name}",
        "heat": result.unit.heat_exchange.mode,
        "parameters": [{"name": p.name, "key": p.path, "unit": p.unit, "start": p.start,
                        "value": float(v), "sigma": float(s), "lower": p.lower,
                        "upper": p.upper, "identified": bool(i), "flag": f}
                       for p, v, s, i, f in zip(result.parameters, result.values,
                                                result.sigmas, result.identified,
                                                result.flags)],
        "correlation": [[_json(c) for c in row] for row in result.statistics.correlation],
        "autocorrelation_time_samples": result.statistics.autocorrelation_time,
        "table_1_before": result.errors_before.as_dict(),
        "table_1_after": result.errors_after.as_dict(),
        "evaluations": result.evaluations, "fit_seconds": result.elapsed,
    }
    json_path = os.path.join(args.output, "calibration.json")
    with open(json_path, "w", encoding="utf-8") as out:
        json.dump(document, out, indent=1)
    written.append(json_path)
    if not args.no_plot:
        plot_path = os.path.join(args.output, "overlay.png")
        plot_overlay(plot_path, record, {"start": result.replay_before,
                                         "fitted": result.replay_after},
                     f"{record_name}: unit {unit.name} before and after calibration "
                     f"({result.unit.heat_exchange.mode})")
        written.append(plot_path)
    if shared:
        print(f"note: the fitted keys are shared (YAML anchor) with {', '.join(shared)}, "
              f"which the copy changes too")
    print(f"wrote {', '.join(written)}")
    print(f"timing: fit {result.elapsed:.1f} s ({result.evaluations} replays of "
          f"{len(record)} samples, {args.workers} process(es)); total "
          f"{time.perf_counter() - started:.1f} s, {time.process_time() - cpu_started:.1f} s "
          f"CPU in the main process")
    return 0


def _print_result(result):
    print()
    print(f"{'parameter':<24} {'start':>11} {'fitted':>11} {'+- sigma':>10} {'rel':>7}  "
          f"unit        status")
    for p, v, s, flag in zip(result.parameters, result.values, result.sigmas, result.flags):
        relative = s / abs(v) if v else math.inf
        print(f"{p.name:<24} {p.start:>11.4g} {v:>11.4g} {s:>10.2g} {relative:>7.1%}  "
              f"{p.unit:<11} {flag or 'identified'}")
    names = [p.name[:10] for p in result.parameters]
    print()
    print("correlation matrix:")
    print(" " * 25 + " ".join(f"{n:>10}" for n in names))
    for p, row in zip(result.parameters, result.statistics.correlation):
        print(f"  {p.name:<23}" + " ".join(f"{c:>10.3f}" for c in row))
    print(f"(uncertainties: Newey-West sandwich over the residuals' autocorrelation; their "
          f"mean autocorrelation time is {result.statistics.autocorrelation_time:.1f} "
          f"samples)")
    print()
    print("Table 1 [%]     t_es     x_rms  p_ca,rms  p_cb,rms")
    for label, errors in (("start", result.errors_before), ("fitted", result.errors_after)):
        print(f"  {label:<10} {errors.time_to_end_stop_pct:>8.2f} {errors.position_rms_pct:>8.2f}"
              f" {errors.chamber_pressure_alpha_rms_pct:>9.2f} "
              f"{errors.chamber_pressure_beta_rms_pct:>9.2f}")


def _json(value):
    return None if not math.isfinite(value) else float(value)
