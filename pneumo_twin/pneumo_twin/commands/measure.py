"""``pneumo-twin measure RECORD [CONFIG | --specific-energy J/kg]``: the measured route.

Integrates a mass-flow (or cumulative-mass) record at section E cycle by cycle
(:mod:`pneumo_twin.models.measured`) and prints each cycle's air mass [g] and electrical energy
E_c = e_m m_c [J] (paper Eq. 31), then the energy per hour, shift and year at the mean cycle
period. e_m comes from ``--specific-energy``, or from the plant CONFIG (default: the embedded
plant): its compressor's P_spec at the distribution pressure p_d, divided by rho_1; CONFIG
also gives the operating hours and the tariff.
"""

import json
import sys

import numpy as np

from pneumo_twin.commands.common import fail, specific_energy_or_exit
from pneumo_twin.errors import DomainError
from pneumo_twin.models.measured import measure_record
from pneumo_twin.records import RecordError

__all__ = ["add_arguments", "run"]


def add_arguments(parser):
    parser.add_argument("record", metavar="RECORD",
                        help="CSV with time_s, mass_flow_kg_per_s or cumulative_mass_kg, and "
                             "valve_command or cycle_marker")
    parser.add_argument("config", nargs="?", metavar="CONFIG",
                        help="plant YAML giving e_m, hours and tariff (default: the embedded "
                             "config/plant.yaml)")
    parser.add_argument("--specific-energy", type=float, metavar="J_PER_KG",
                        help="e_m [J/kg] instead of a CONFIG")
    parser.add_argument("--threshold", type=float,
                        help="switching level of valve_command (default: mid-range)")
    parser.add_argument("--format", choices=("table", "json", "csv"), default="table")


def run(args):
    e_m, source, project = specific_energy_or_exit(args.config, args.specific_energy)
    try:
        cycles = measure_record(args.record, threshold=args.threshold)
    except (RecordError, DomainError) as error:
        fail(error)
    excluded = [{"cycle": c.number, "start_s": c.start, "duration_s": c.duration,
                 "reason": c.reason} for c in cycles.excluded]
    for cycle in excluded:
        print(f"pneumo-twin: warning: {args.record}: cycle {cycle['cycle']} (from "
              f"{cycle['start_s']:.6g} s) is not reported: it {cycle['reason']}",
              file=sys.stderr)
    if cycles.count == 0:
        fail(f"{args.record}: no complete cycle without a hole in the record "
             f"({len(excluded)} cycle(s) cross holes)")
    energies = cycles.energy(e_m)
    projection = project(float(np.mean(energies)), cycles.mean_duration)
    rows = [{"cycle": int(i) + 1, "start_s": float(s), "duration_s": float(d),
             "air_mass_g": float(m) * 1e3, "cycle_energy_J": float(e)}
            for i, s, d, m, e in zip(cycles.numbers - 1, cycles.start, cycles.duration,
                                     cycles.mass, energies)]
    summary = {"record": str(args.record), "cycles": cycles.count,
               "boundaries_from": cycles.boundary, "integrated": cycles.integrated,
               "specific_energy_J_per_kg": e_m, "specific_energy_from": source,
               "mean_air_mass_g": cycles.mean_mass * 1e3,
               "std_air_mass_g": float(np.std(cycles.mass)) * 1e3,
               "mean_cycle_energy_J": float(np.mean(energies)),
               "excluded_cycles": excluded, "time_in_holes_s": cycles.lost_time}
    if args.format == "json":
        print(json.dumps({**summary, "projection": projection.as_dict(), "per_cycle": rows},
                         indent=2))
    elif args.format == "csv":
        print("cycle,start_s,duration_s,air_mass_g,cycle_energy_J")
        for row in rows:
            print(f"{row['cycle']},{row['start_s']:.6g},{row['duration_s']:.6g},"
                  f"{row['air_mass_g']:.6g},{row['cycle_energy_J']:.6g}")
    else:
        _print_table(summary, rows, projection)
    return 0


def _print_table(summary, rows, projection):
    print(f"record {summary['record']}: {summary['cycles']} complete cycle(s), boundaries from "
          f"{summary['boundaries_from']}, {summary['integrated']} integrated")
    print(f"e_m = {summary['specific_energy_J_per_kg'] / 1e3:.2f} kJ/kg "
          f"({summary['specific_energy_from']})")
    print(f"{'cycle':>5}  {'start [s]':>10}  {'duration [s]':>12}  {'air mass [g]':>12}  "
          f"{'E_c [J]':>10}")
    for row in rows:
        print(f"{row['cycle']:>5}  {row['start_s']:>10.4f}  {row['duration_s']:>12.4f}  "
              f"{row['air_mass_g']:>12.4f}  {row['cycle_energy_J']:>10.2f}")
    if summary["excluded_cycles"]:
        print(f"{len(summary['excluded_cycles'])} cycle(s) not reported: they cross holes of "
              f"the record ({summary['time_in_holes_s']:.4g} s without samples)")
    print(f"mean {summary['mean_air_mass_g']:.4f} g (sd {summary['std_air_mass_g']:.4f} g), "
          f"E_c {summary['mean_cycle_energy_J']:.2f} J")
    cost = ""
    if projection.price_per_kwh is not None:
        cost = (f"; cost {projection.cost_per_hour:.4g} / {projection.cost_per_shift:.4g} / "
                f"{projection.cost_per_year:.4g} {projection.currency}")
    print(f"at {projection.cycles_per_hour:.1f} cycles/h: {projection.per_hour_kwh:.4g} kWh/h, "
          f"{projection.per_shift_kwh:.4g} kWh/shift ({projection.shift_hours:g} h), "
          f"{projection.per_year_kwh:.4g} kWh/year ({projection.hours_per_year:g} h){cost}")
