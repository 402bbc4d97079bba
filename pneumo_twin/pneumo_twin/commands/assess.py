"""``pneumo-twin assess [CONFIG]``: electrical energy per cycle of every actuation unit, offline.

Prints, per unit, the air mass per cycle [g], E_c [J], E_ss [J], E_r, tau_pbeta [s], t_r and the
energy per year [kWh], with totals per machine and for the plant (``--format table``), or the
same as JSON (one object: ``units`` with the keys of
:meth:`pneumo_twin.models.assessment.UnitAssessment.as_dict`, ``machines``, ``plant``) or CSV
(one row per unit).
"""

import csv
import json
import sys

from pneumo_twin.commands.common import add_config_argument, fail, load_plant_or_exit
from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.records import RecordError

__all__ = ["add_arguments", "run"]

CSV_COLUMNS = ("machine", "unit", "load_case", "accounting", "air_mass_per_cycle_kg",
               "energy_per_cycle_J", "steady_state_energy_per_cycle_J", "energy_ratio",
               "tau_pbeta_s", "time_ratio", "cycle_period_s", "max_forward_velocity_m_s",
               "energy_per_year_kWh")


def add_arguments(parser):
    add_config_argument(parser)
    parser.add_argument("--format", choices=("table", "json", "csv"), default="table")
    parser.add_argument("--accounting", choices=("supply_port", "chamber_beta_discharge"),
                        help="override the plant's accounting of the air mass per cycle")
    parser.add_argument("--model", choices=("auto", "ideal", "dtva", "extended"), default="auto",
                        help="supply model: each machine's supply_model (auto, the default), "
                             "constant p_s (ideal; dtva is an alias), or the machine's "
                             "regulator, pipes and "
                             "vessel co-simulated (extended)")


def _progress(done, total, label):
    if sys.stderr.isatty() or done == total:
        end = "\n" if done == total else "\r"
        print(f"assess: [{done}/{total}] {label:<40}", end=end, file=sys.stderr, flush=True)
    else:
        print(f"assess: [{done}/{total}] {label}", file=sys.stderr, flush=True)


def run(args):
    import dataclasses

    from pneumo_twin.models.assessment import assess_plant

    plant = load_plant_or_exit(args.config)
    if args.accounting:
        plant = dataclasses.replace(plant, accounting=args.accounting)
    try:
        result = assess_plant(plant, progress=_progress, model=args.model)
    except (DomainError, RecordError, SimulationError) as error:
        fail(error)
    if args.format == "json":
        document = {
            "plant": plant.name,
            "accounting": plant.accounting,
            "distribution_pressure_Pa": result.distribution_pressure,
            "specific_energy_J_per_kg": result.specific_energy,
            "units": [unit.as_dict() for unit in result.units],
            "machines": {name: result.totals(name) for name in result.machines},
            "totals": result.totals(),
        }
        json.dump(document, sys.stdout, indent=2)
        print()
    elif args.format == "csv":
        writer = csv.DictWriter(sys.stdout, fieldnames=CSV_COLUMNS, extrasaction="ignore",
                                lineterminator="\n")
        writer.writeheader()
        for unit in result.units:
            writer.writerow(unit.as_dict())
    else:
        _print_table(plant, result)
    return 0


def _print_table(plant, result):
    models = {unit.machine: unit.model for unit in result.units}
    described = {"ideal": "DTVA model (constant p_s)",
                 "extended": "extended supply (regulator, pipes, vessel co-simulated)"}
    print(f"plant {plant.name}: e_m = {result.specific_energy / 1e3:.1f} kJ/kg at "
          f"p_d = {result.distribution_pressure / 1e5:.2f} bar abs; accounting "
          f"{plant.accounting}; " + "; ".join(f"{name}: {described[model]}"
                                             for name, model in models.items()))
    header = (f"{'unit':<20} {'case':>4} {'m_c [g]':>8} {'E_c [J]':>8} {'E_ss [J]':>9} "
              f"{'E_r':>6} {'tau_pb [s]':>10} {'t_r':>6} {'v_p [m/s]':>9} {'kWh/year':>9}")
    print(header)
    print("-" * len(header))
    for name in result.machines:
        for unit in (u for u in result.units if u.machine == name):
            print(f"{name + '/' + unit.unit:<20} {unit.load_case or '-':>4} "
                  f"{unit.air_mass * 1e3:8.3f} {unit.energy:8.1f} "
                  f"{unit.steady_state_energy:9.1f} {unit.energy_ratio:6.3f} "
                  f"{unit.tau_pbeta:10.4f} {unit.time_ratio:6.2f} "
                  f"{unit.max_forward_velocity:9.3f} {unit.projection.per_year_kwh:9.1f}")
        _print_total(f"{name} (machine)", result.totals(name))
    if len(result.machines) > 1:
        _print_total("plant", result.totals())
    cost = result.totals().get("cost_per_year")
    if cost is not None:
        print(f"cost per year: {cost:.2f} {plant.tariff.currency}")


def _print_total(label, totals):
    print(f"{label:<20} {'':>4} {totals['air_mass_per_cycle_kg'] * 1e3:8.3f} "
          f"{totals['energy_per_cycle_J']:8.1f} {totals['steady_state_energy_per_cycle_J']:9.1f} "
          f"{totals['energy_ratio']:6.3f} {'':>10} {'':>6} {'':>9} "
          f"{totals['energy_per_year_kWh']:9.1f}")
