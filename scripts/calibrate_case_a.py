#!/usr/bin/env python
"""Rerun the case-A calibration of the default plant (docs/calibration.md).

Fits the parameters the paper leaves open -- Coulomb friction F_c [N] and viscous friction c
[N s/m], and with ``--with-mass`` the moving mass M [kg], shared by the three units -- so that
the model reproduces the paper's Tables 2, 4, 6 (E_c, chamber-beta accounting): least squares
of the relative E_c errors of the 19 distinct work cycles of case A, within physically
plausible bounds (scipy.optimize.least_squares, trust-region reflective). p_s, the
velocity-label rule and the dead volume are pinned by the paper's tables and are not fitted;
M is not identifiable from them (see ``--profile`` and docs/calibration.md).

    python scripts/calibrate_case_a.py               # fit F_c, c from the config's values
    python scripts/calibrate_case_a.py --check       # only evaluate the config's values
    python scripts/calibrate_case_a.py --with-mass   # fit M too
    python scripts/calibrate_case_a.py --profile     # refit with F_c, then M, held fixed
    python scripts/calibrate_case_a.py CONFIG --workers 2

The uncertainties, correlations and identifiability flags come from the same machinery as
``pneumo-twin calibrate`` (pneumo_twin.models.calibration: parameter_statistics,
identifiability_flags). The residuals differ, and so does the driver: this fit's targets are the
paper's table cells (E_c of periodic work cycles, 19 numbers in no time order), not a measured
time history, so there is no record to replay (calibrate_unit) and the residuals are treated as
independent (no autocorrelation).

Prints the fitted values, the YAML lines to put in config/plant.yaml and the per-cell table
(paper, model, error) of Tables 2-7. Exit status 1 when a cell misses its target (E_c 1 %,
t_r 3 %).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np
from scipy.optimize import least_squares

from pneumo_twin.commands.common import load_plant_or_exit
from pneumo_twin.models.calibration import identifiability_flags, parameter_statistics
from pneumo_twin.models.paper_cases import case_cycles
from pneumo_twin.studies.paper_sweep import paper_specs, result_row, specific_energy_of
from pneumo_twin.studies.runner import process_pool, run_specs

PARAMETERS = ("coulomb_friction", "viscous_friction", "moving_mass")
UNITS = {"coulomb_friction": "N", "viscous_friction": "N s/m", "moving_mass": "kg"}
LOWER = np.array([5.0, 0.0, 0.6])     # a sealed piston and band always rub; 0.4 kg + carriage
UPPER = np.array([40.0, 100.0, 1.2])
E_C_TARGET, T_R_TARGET = 1.0, 3.0     # [%]


def with_load(plant, values):
    """The plant with ``values`` (PARAMETERS order) in every unit's load."""
    changes = dict(zip(PARAMETERS, (float(v) for v in values)))
    machines = []
    for machine in plant.machines:
        units = tuple(dataclasses.replace(unit, load=dataclasses.replace(unit.load, **changes))
                      for unit in machine.units)
        machines.append(dataclasses.replace(machine, units=units))
    return dataclasses.replace(plant, machines=tuple(machines))


def evaluate(plant, values, specific_energy, executor, workers):
    """Rows of case A's 27 cells (duplicates included) for the load ``values``."""
    cycles = case_cycles("A")
    specs = paper_specs(with_load(plant, values), cycles, trace_interval=None)
    results, _ = run_specs([spec for _, spec in specs], cache_dir=None, executor=executor,
                           workers=workers)
    return [result_row(cycle, result, accounting="chamber_beta_discharge",
                       specific_energy=specific_energy)
            for cycle, result in zip(cycles, results)]


def distinct_errors(rows):
    """Relative E_c errors [%] of the distinct work cycles."""
    seen = {}
    for row in rows:
        seen.setdefault((row["i"], row["j"], row["k"]), row["E_c_error_pct"])
    return np.array(list(seen.values()))


def print_table(rows, file=sys.stdout):
    """Per-cell paper / model / error of Tables 2-7."""
    tables = {1: (2, 3), 2: (4, 5), 3: (6, 7)}
    print(f"{'cell':<6} {'set':>3} {'table':>5} {'E_c paper':>9} {'E_c model':>9} "
          f"{'err %':>6} {'table':>5} {'t_r paper':>9} {'t_r model':>9} {'err %':>6} "
          f"{'v_p sim':>7}", file=file)
    for row in rows:
        e_table, t_table = tables[row["set"]]
        print(f"{row['label']:<6} {row['set']:>3} {e_table:>5} {row['paper_E_c_J']:>9.2f} "
              f"{row['E_c_J']:>9.2f} {row['E_c_error_pct']:>+6.2f} {t_table:>5} "
              f"{row['paper_t_r']:>9.2f} {row['t_r']:>9.3f} {row['t_r_error_pct']:>+6.2f} "
              f"{row['v_p_simulated_m_s']:>7.3f}", file=file)


def fit(plant, start, free, specific_energy, pool, workers, lower=LOWER, upper=UPPER):
    """Least-squares fit of the ``free`` parameter indices from ``start``.

    Returns (values, number of evaluations, scipy's OptimizeResult).
    """
    start = np.asarray(start, dtype=float)
    free = list(free)
    count = 0

    def residuals(x):
        nonlocal count
        count += 1
        values = start.copy()
        values[free] = x
        return distinct_errors(evaluate(plant, values, specific_energy, pool, workers))

    result = least_squares(residuals, start[free], bounds=(lower[free], upper[free]),
                           diff_step=0.02, x_scale=np.array([5.0, 10.0, 0.2])[free],
                           xtol=1e-3, ftol=1e-4)
    values = start.copy()
    values[free] = result.x
    return values, count, result


def profile(plant, start, specific_energy, pool, workers):
    """Refit with F_c, then M, held at fixed values: how flat the fit is along each."""
    lower = LOWER.copy()
    lower[0] = 0.0
    grids = {0: (0.0, 5.0, 10.0, 15.0, 20.0), 2: (0.6, 0.75, 0.9, 1.05, 1.2)}
    for held, grid in grids.items():
        free = [index for index in range(3) if index != held]
        for value in grid:
            point = np.array(start, dtype=float)
            point[held] = value
            values, _, _ = fit(plant, point, free, specific_energy, pool, workers, lower=lower)
            errors = distinct_errors(evaluate(plant, values, specific_energy, pool, workers))
            text = ", ".join(f"{PARAMETERS[i]} = {values[i]:.3g}" for i in free)
            print(f"{PARAMETERS[held]} held at {value:g}: {text}; rms "
                  f"{np.sqrt(np.mean(errors ** 2)):.3f} %, max {np.max(np.abs(errors)):.3f} %")


def print_statistics(solution, free, values):
    """Value +- standard uncertainty, correlations and identifiability of the fitted ones."""
    statistics = parameter_statistics(solution.jac, solution.fun, time_series=False)
    names = [PARAMETERS[i] for i in free]
    fitted = np.asarray(values)[free]
    at_bound = [bool(solution.active_mask[k]) for k in range(len(free))]
    flags = identifiability_flags(names, fitted, statistics.sigma, statistics.correlation,
                                  at_bound)
    for name, value, sigma, flag in zip(names, fitted, statistics.sigma, flags):
        print(f"  {name}: {value:.4g} +- {sigma:.2g} [{UNITS[name]}]  {flag or 'identified'}")
    pairs = [(a, b) for a in range(len(free)) for b in range(a + 1, len(free))]
    for i, j in pairs:
        print(f"  correlation {names[i]} / {names[j]}: {statistics.correlation[i, j]:+.3f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", help="plant YAML (default config/plant.yaml)")
    parser.add_argument("--check", action="store_true", help="evaluate, do not fit")
    parser.add_argument("--with-mass", action="store_true", help="fit the moving mass too")
    parser.add_argument("--profile", action="store_true",
                        help="print the fit with F_c, then M, held at a grid of values")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: all)")
    args = parser.parse_args(argv)
    plant = load_plant_or_exit(args.config)
    unit = next(u for _, u in plant.units() if u.load_case == "A")
    start = np.clip([getattr(unit.load, name) for name in PARAMETERS], LOWER, UPPER)
    specific_energy = specific_energy_of(plant)
    started = time.perf_counter()
    evaluations = 0
    with process_pool(args.workers) as pool:
        if args.profile:
            profile(plant, start, specific_energy, pool, args.workers)
        values, solution = start, None
        if not args.check:
            free = [0, 1, 2] if args.with_mass else [0, 1]
            values, evaluations, solution = fit(plant, start, free, specific_energy, pool,
                                                args.workers)
        rows = evaluate(plant, values, specific_energy, pool, args.workers)
    errors = distinct_errors(rows)
    print(f"{'fitted' if not args.check else 'evaluated'} in {time.perf_counter() - started:.1f} s"
          f" ({evaluations + 1} evaluations of 19 distinct cycles); e_m = "
          f"{specific_energy / 1e3:.2f} kJ/kg")
    fitted = set() if args.check else ({0, 1, 2} if args.with_mass else {0, 1})
    for index, (name, value) in enumerate(zip(PARAMETERS, values)):
        how = "fitted on case A" if index in fitted else "held"
        print(f"  {name}: {value:.4g}  # [{UNITS[name]}] {how}")
    if solution is not None:
        print_statistics(solution, free, values)
    print(f"E_c error over the 19 distinct cycles: rms {np.sqrt(np.mean(errors ** 2)):.3f} %, "
          f"max |.| {np.max(np.abs(errors)):.3f} %")
    print_table(rows)
    worst_e = max(abs(row["E_c_error_pct"]) for row in rows)
    worst_t = max(abs(row["t_r_error_pct"]) for row in rows)
    print(f"worst cell: E_c {worst_e:.2f} % (target {E_C_TARGET:g}), t_r {worst_t:.2f} % "
          f"(target {T_R_TARGET:g})")
    return 0 if worst_e <= E_C_TARGET and worst_t <= T_R_TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
