"""``pneumo-twin sweep [CONFIG]``: the paper's case studies (Section 3) as one command.

Runs the three sets of nine work cycles of each load case A, B, C (81 periodic simulations as
the paper lists them; identical configurations are simulated once) over the machine's cores,
through a result cache (``out/cache/sweep/<hash>.json``: a rerun after an interruption does not
redo finished simulations; ``--no-cache`` runs them all again), and writes to ``--output``
(default ``out/sweep/``):

- ``sweep.csv``: one row per simulation, columns exactly
  ``case,set,i,j,k,end_stop_pct,v_p_m_s,dwell_s,air_mass_kg,E_c_J,E_ss_J,E_r,tau_pbeta_s,t_r``
  (``v_p_m_s`` is the paper's velocity label, i.e. the throttle regulation);
- ``sweep.json``: the rows with more keys (simulated peak velocity, residual pressure, the
  paper's value and the error for case A, ...), the findings, the run statistics;
- ``tables.md``, ``tables.csv``: E_c and t_r in the layout of the paper's Tables 2-19, case A
  beside the paper's values with the error per cell; cases B and C are predictions;
- ``figures/``: E_r against t_r per case (paper Figures 16-18), x(t) and p_cbeta(t) per case
  and set (Figures 7-15), isothermal against adiabatic E_c (Figure 19; six more simulations),
  and with ``--dense`` the dense case-A map;
- with ``--dense N``: ``dense.csv`` (the same columns; ``set`` = 0, ``j`` and ``k`` index the
  grid of labels and dwells) and its findings in ``sweep.json``.

``--format`` chooses what goes to stdout: the Markdown tables, the CSV or the JSON. Progress
and the timing (wall clock, simulations per second per core) go to stderr.
"""

import json
import os
import sys
import time
from pathlib import Path

from pneumo_twin.commands.common import add_config_argument, fail, load_plant_or_exit

__all__ = ["add_arguments", "run"]


def add_arguments(parser):
    add_config_argument(parser)
    parser.add_argument("--case", action="append", choices=("A", "B", "C"), dest="cases",
                        help="load case (repeatable; default: A, B and C)")
    parser.add_argument("--set", action="append", type=int, choices=(1, 2, 3), dest="sets",
                        help="set of nine work cycles (repeatable; default: 1, 2 and 3)")
    parser.add_argument("--accounting", choices=("supply_port", "chamber_beta_discharge"),
                        default="chamber_beta_discharge",
                        help="air mass per cycle: chamber beta's discharge (default: the "
                             "paper's tables) or the supply-port draw (the product default)")
    parser.add_argument("--format", choices=("table", "csv", "json"), default="table",
                        help="what to print on stdout (default: the Markdown tables)")
    parser.add_argument("--output", default=os.path.join("out", "sweep"), metavar="DIR",
                        help="folder for tables and figures (default: out/sweep)")
    parser.add_argument("--no-cache", action="store_true",
                        help="simulate everything again (the cache is refreshed)")
    parser.add_argument("--cache-dir", default=os.path.join("out", "cache", "sweep"),
                        metavar="DIR", help="result cache (default: out/cache/sweep)")
    parser.add_argument("--workers", type=int, default=None,
                        help="processes (default: the machine's cores)")
    parser.add_argument("--dense", nargs="?", type=int, const=20, default=None, metavar="N",
                        help="also run case A on an N x N grid of t_d and v_p per end-stop "
                             "(default N = 20) and draw E_r as a map")
    parser.add_argument("--no-figures", action="store_true", help="write no PNG")


class _Progress:
    """A plain-text progress bar on stderr (one line per quarter when not a terminal)."""

    def __init__(self, label, stream=None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.reported = -1

    def __call__(self, done, total):
        if total == 0:
            return
        if self.tty:
            filled = int(30 * done / total)
            print(f"\r{self.label}: [{'#' * filled}{'.' * (30 - filled)}] {done}/{total} "
                  f"simulations", end="\n" if done == total else "", file=self.stream,
                  flush=True)
            return
        quarter = 4 * done // total
        if quarter > self.reported:
            self.reported = quarter
            print(f"{self.label}: {done}/{total} simulations", file=self.stream, flush=True)


def _findings(rows, cases):
    from pneumo_twin.studies.paper_sweep import largest_overestimation, threshold_time_ratio

    out = {}
    for case in cases:
        mine = [row for row in rows if row["case"] == case]
        if not mine:
            continue
        below, above = threshold_time_ratio(mine)
        worst, value = largest_overestimation(mine)
        out[case] = {"threshold_t_r_below": below, "threshold_t_r_above": above,
                     "largest_overestimation_pct": value,
                     "largest_overestimation_cycle": worst["label"],
                     "largest_overestimation_t_r": worst["t_r"]}
        errors = [abs(row["E_c_error_pct"]) for row in mine if row["E_c_error_pct"] is not None]
        if errors:
            out[case]["max_abs_E_c_error_pct"] = max(errors)
            out[case]["max_abs_t_r_error_pct"] = max(abs(row["t_r_error_pct"]) for row in mine)
    return out


def _paper_points(cycles):
    from pneumo_twin.models.paper_cases import paper_energy_ratio, paper_value

    return [{"end_stop_pct": cycle.end_stop_pct, "t_r": paper_value(cycle, "t_r"),
             "E_r": paper_energy_ratio(cycle)} for cycle in cycles
            if cycle.case == "A" and cycle.set and paper_value(cycle, "t_r") is not None]


def _figure_jobs(output, outcome, heat, dense, findings, cases, sets):
    """``[(function name, args, kwargs)]`` of :mod:`pneumo_twin.studies.figures` to draw."""
    folder = Path(output) / "figures"
    jobs = []
    paper_cycles = [cycle for cycle in outcome.cycles if cycle.set]
    for case in cases:
        rows = [row for row in outcome.rows if row["case"] == case]
        jobs.append(("energy_ratio_figure", (rows, case, folder / f"energy_ratio_{case}.png"),
                     {"paper_rows": _paper_points(paper_cycles) if case == "A" else None,
                      "threshold": findings.get(case, {}).get("threshold_t_r_above")}))
        for number in sets:
            chosen = [(row, result) for row, result in zip(outcome.rows, outcome.results)
                      if row["case"] == case and row["set"] == number]
            jobs.append(("cycle_figure", ([row for row, _ in chosen],
                                          [result for _, result in chosen], case, number,
                                          folder / f"cycle_{case}_set{number}.png"), {}))
    if heat:
        jobs.append(("heat_figure", (heat, folder / "heat_exchange.png"), {}))
    if dense is not None:
        jobs.append(("dense_map_figure", (dense.rows, folder / "dense_energy_ratio_map.png"),
                     {}))
        jobs.append(("dense_collapse_figure",
                     (dense.rows, folder / "dense_energy_ratio_vs_t_r.png"),
                     {"paper_set_rows": [row for row in outcome.rows if row["case"] == "A"]}))
    return jobs


def _draw(job):
    from pneumo_twin.studies import figures

    name, args, kwargs = job
    return getattr(figures, name)(*args, **kwargs)


def _figures(jobs, workers):
    """Draw the figure jobs, over a process pool when there are several cores."""
    import concurrent.futures
    import multiprocessing

    workers = max(1, min(int(workers or os.cpu_count() or 1), len(jobs)))
    if workers == 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [_draw(job) for job in jobs]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401  (loaded once, inherited by the forked workers)

    context = multiprocessing.get_context("fork")
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers,
                                                mp_context=context) as pool:
        return list(pool.map(_draw, jobs))


def _dense_findings(dense):
    from pneumo_twin.studies.paper_sweep import (collapse_spread, largest_overestimation,
                                                 threshold_time_ratio)

    below, above = threshold_time_ratio(dense.rows)
    worst, value = largest_overestimation(dense.rows)
    probes = (0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0)
    found = {"points": len(dense.rows), "threshold_t_r_below": below,
             "threshold_t_r_above": above, "largest_overestimation_pct": value,
             "largest_overestimation_at": {key: worst[key] for key in
                                           ("end_stop_pct", "v_p_m_s", "dwell_s", "t_r")}}
    # Spread of E_r at equal t_r: across velocity labels at one end-stop, and across all.
    per_end_stop = {}
    for end_stop in sorted({row["end_stop_pct"] for row in dense.rows}):
        mine = [row for row in dense.rows if row["end_stop_pct"] == end_stop]
        spread = collapse_spread(mine, t_r_values=probes)
        widest = max(collapse_spread(mine), key=lambda entry: entry["spread"])
        per_end_stop[f"{end_stop:g}"] = {
            "threshold_t_r": threshold_time_ratio(mine),
            "spread_at": {f"{entry['t_r']:g}": entry["spread"] for entry in spread},
            "widest": {"t_r": widest["t_r"], "spread": widest["spread"]}}
    across = collapse_spread(dense.rows, by=(), t_r_values=probes)
    found["per_end_stop"] = per_end_stop
    found["all_end_stops_spread_at"] = {f"{entry['t_r']:g}": entry["spread"]
                                        for entry in across}
    return found


def run(args):
    started = time.perf_counter()
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.records import RecordError
    from pneumo_twin.studies import paper_sweep, tables
    from pneumo_twin.studies.runner import code_version

    plant = load_plant_or_exit(args.config)
    cases = sorted(set(args.cases or ("A", "B", "C")))
    sets = sorted(set(args.sets or (1, 2, 3)))
    cache_dir = args.cache_dir
    try:
        specific_energy = paper_sweep.specific_energy_of(plant)
        heat_specs = []
        if not args.no_figures:
            heat_specs = paper_sweep.heat_specs(plant, cases=cases,
                                                trace_interval=paper_sweep.TRACE_INTERVAL)
        outcome = paper_sweep.run_paper_sweep(
            plant, cases=cases, sets=sets, accounting=args.accounting,
            specific_energy=specific_energy, cache_dir=cache_dir, use_cache=not args.no_cache,
            workers=args.workers, progress=_Progress("sweep"), extra_cycles=heat_specs)
        heat = None
        if heat_specs:
            heat = paper_sweep.heat_comparison(
                [cycle for cycle, _ in heat_specs[:len(heat_specs) // 2]],
                outcome.results[len(outcome.rows):], accounting=args.accounting,
                specific_energy=specific_energy)
        dense = None
        if args.dense is not None:
            dense = paper_sweep.run_dense_sweep(
                plant, points=args.dense, accounting=args.accounting,
                specific_energy=specific_energy, cache_dir=cache_dir,
                use_cache=not args.no_cache, workers=args.workers,
                progress=_Progress("dense"))
    except (DomainError, RecordError, SimulationError) as error:
        fail(error)
    simulated_at = time.perf_counter()
    findings = _findings(outcome.rows, cases)
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    tables.write_csv(output / "sweep.csv", outcome.rows, paper_sweep.CSV_COLUMNS)
    markdown = tables.markdown_tables(outcome.rows, accounting=args.accounting,
                                      specific_energy=specific_energy)
    (output / "tables.md").write_text(markdown + "\n", encoding="utf-8")
    tables.write_csv(output / "tables.csv", tables.table_rows(outcome.rows),
                     tables.TABLE_CSV_COLUMNS)
    document = {
        "plant": plant.name, "accounting": args.accounting,
        "specific_energy_J_per_kg": specific_energy, "code_version": code_version(),
        "columns": list(paper_sweep.CSV_COLUMNS), "rows": outcome.rows,
        "findings": findings, "heat_exchange": heat, "stats": outcome.stats.as_dict(),
    }
    if dense is not None:
        document["dense"] = _dense_findings(dense)
        document["dense_stats"] = dense.stats.as_dict()
        tables.write_csv(output / "dense.csv", dense.rows, paper_sweep.CSV_COLUMNS)
    (output / "sweep.json").write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    written = []
    if not args.no_figures:
        written = _figures(_figure_jobs(output, outcome, heat, dense, findings, cases, sets),
                           args.workers)
    finished = time.perf_counter()
    if args.format == "csv":
        tables.write_csv_stream(sys.stdout, outcome.rows, paper_sweep.CSV_COLUMNS)
    elif args.format == "json":
        json.dump(document, sys.stdout, indent=1)
        print()
    else:
        print(markdown)
        for case, found in findings.items():
            print(f"case {case}: E_r = 1 (within 0.5 %) for t_r >= "
                  f"{found['threshold_t_r_above']:.3g} (largest t_r below: "
                  f"{found['threshold_t_r_below']:.3g}); the steady-state method "
                  f"overestimates by up to {found['largest_overestimation_pct']:.1f} % "
                  f"({found['largest_overestimation_cycle']})")
    _report_timing(outcome.stats, len(outcome.rows), dense, simulated_at - started,
                   finished - simulated_at, finished - started, output, len(written))
    return 0


def _rate_text(stats, cores):
    if not stats.simulated:
        return f"{stats.wall_time:.2f} s wall, nothing to simulate"
    rate = stats.simulated / stats.wall_time / cores
    return (f"{stats.wall_time:.2f} s wall on {stats.workers} worker(s) of {cores} cores = "
            f"{rate:.1f} simulations/s/core")


def _report_timing(stats, listed, dense, simulate_wall, report_wall, total_wall, output,
                   figures):
    cores = os.cpu_count() or 1
    extra = stats.requested - listed
    what = f"{listed} work cycles" + (f" + {extra} for Figure 19" if extra else "")
    print(f"sweep: {what}, {stats.distinct} distinct: "
          f"{stats.simulated} simulated, {stats.cached} from the cache; "
          f"{_rate_text(stats, cores)}", file=sys.stderr)
    if dense is not None:
        d = dense.stats
        print(f"dense: {d.requested} simulations: {d.simulated} simulated, {d.cached} from "
              f"the cache; {_rate_text(d, cores)}", file=sys.stderr)
    print(f"sweep: wall clock {total_wall:.2f} s (simulations {simulate_wall:.2f} s, tables "
          f"and {figures} figures {report_wall:.2f} s); output in {output}/", file=sys.stderr)
