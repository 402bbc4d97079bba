"""``pneumo-twin extended [CONFIG]``: the paper's extended model (Section 4.2) against DTVA.

Simulates each case (default A_131, A_231, A_331: the paper's Table 2 first column) twice:
with the extended model (one machine, ONE actuation unit of the case behind the machine's
supply: regulator -> inlet pipe -> vessel -> supply pipe -> directional valve, MacCormack
pipes, run until the per-cycle air mass changes by less than 1e-3) and with the DTVA model
(constant p_s, the machine's nominal; the sweep's runner and cache). Prints per case the air
mass, E_c of both, E_ss of the steady-state method and its overestimation
``100 (E_ss - E_c_extended) / E_c_extended``, and the valve-inlet pressure.

Writes to ``--output`` (default ``out/extended/``): ``extended.json`` (what ``--format json``
prints), ``extended.md`` (the tables), ``figures/extended_<case>.png`` (x(t) and p_cbeta(t),
DTVA against extended, paper Figures 22-24), ``figures/extended_supply_pressure.png`` (p_s(t)
at the valve inlet) and with ``--grid-study`` ``figures/extended_grid.png``.

``--grid-study`` adds the per-cycle air mass of one case (``--grid-case``, default A_331) at
40, 20, 10 and 5 mm (``--grid-spacings``), its error against 10 mm and 5 mm, and the time the
supply network's advance takes at each grid (the default plant's machine, as the distribution
node runs it live). ``--filter-study`` reruns the cases with the coupling's supply filter at
10, 25, 50 and 200 ms.

``--map`` runs only the supply map instead (:mod:`pneumo_twin.studies.supply_map`): one case
(``--map-case``, default A_331) with the regulator's sonic conductance (1e-9 to 1e-6), the
supply-pipe bore (4 to 12 mm) and the vessel volume (0 to 20 L) each varied alone, on a 40 mm
grid (``--map-grid-spacing``); it writes ``supply_map.json``, ``supply_map.md``,
``figures/supply_map.png`` and ``figures/supply_map_ratio.png``. ``--map-2d`` runs the
two-axis map instead (every regulator conductance 1e-9, 3e-9, 1e-8, 1e-7 with every bore 4, 6,
8 mm): ``supply_map_2d.json``, ``supply_map_2d.md``, ``figures/supply_map_2d.png``.

``--fit-figure-21`` fits the rig's unstated supply to the paper's Figure 21 instead and runs
the cases on the fitted supply and on the plant as given
(:mod:`pneumo_twin.commands.extended_fit`): ``figure21_fit.json``, ``figure21_fit.md``,
``plant_figure21.yaml`` and ``figures/figure21_fit.png``.

Results are cached (``<cache-dir>/extended/<hash>.json``; the DTVA runs in
``<cache-dir>/sweep/``, shared with ``pneumo-twin sweep``); ``--no-cache`` reruns. Progress
and timing go to stderr; errors are one line.
"""

import json
import os
import sys
import time
from pathlib import Path

from pneumo_twin.commands.common import add_config_argument, fail, load_plant_or_exit

__all__ = ["add_arguments", "run"]


def _spacings(text):
    try:
        values = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise ValueError(f"--grid-spacings {text!r}: comma-separated cell widths in m") from None
    return values


def add_arguments(parser):
    """Add the options of ``pneumo-twin extended`` to ``parser`` (argparse)."""
    add_config_argument(parser)
    parser.add_argument("--format", choices=("table", "json"), default="table",
                        help="what to print on stdout (default: the Markdown tables)")
    parser.add_argument("--cases", default="A_131,A_231,A_331", metavar="LIST",
                        help="comma-separated paper work cycles X_ijk (default: "
                             "A_131,A_231,A_331)")
    parser.add_argument("--accounting", choices=("supply_port", "chamber_beta_discharge"),
                        default="chamber_beta_discharge",
                        help="air mass per cycle: chamber beta's discharge (default: the "
                             "paper's count, as the sweep) or the supply-port draw")
    parser.add_argument("--grid-spacing", type=float, default=0.01, metavar="M",
                        help="pipe cell width of the extended model [m] (default: the "
                             "paper's 0.01)")
    parser.add_argument("--coupling", choices=("line", "filter"), default="line",
                        help="how the unit sees its supply pipe: wave pressure and impedance "
                             "(line, the default) or the filtered valve-inlet pressure")
    parser.add_argument("--supply-filter-time", type=float, default=None, metavar="S",
                        help="time constant of the filter coupling's valve-inlet pressure "
                             "filter [s] (default: machine.py's, 0.1)")
    parser.add_argument("--output", default=os.path.join("out", "extended"), metavar="DIR",
                        help="folder for the JSON, the tables and the figures "
                             "(default: out/extended)")
    parser.add_argument("--grid-study", action="store_true",
                        help="also run the grid-convergence study")
    parser.add_argument("--grid-case", default="A_331", metavar="X_ijk",
                        help="case of the grid study (default: A_331)")
    parser.add_argument("--grid-spacings", default="0.04,0.02,0.01,0.005", metavar="LIST",
                        help="grids of the study [m], comma-separated; the finest is the "
                             "reference (default: 0.04,0.02,0.01,0.005)")
    parser.add_argument("--filter-study", action="store_true",
                        help="also rerun the cases with the supply filter at 10, 25, 50 and "
                             "200 ms")
    parser.add_argument("--map", action="store_true",
                        help="run the supply map instead: overestimation and DTVA error over "
                             "regulator conductance, supply-pipe bore and vessel volume")
    parser.add_argument("--map-2d", action="store_true",
                        help="run the two-axis supply map instead: weak regulator combined "
                             "with a narrow supply pipe (4, 6, 8 mm x 1e-9 to 1e-7)")
    parser.add_argument("--map-case", default="A_331", metavar="X_ijk",
                        help="case of the supply map (default: A_331)")
    parser.add_argument("--map-grid-spacing", type=float, default=0.04, metavar="M",
                        help="pipe cell width of the supply map [m] (default: 0.04)")
    parser.add_argument("--fit-figure-21", action="store_true",
                        help="fit the rig's unstated supply (and the experiment's throttle) "
                             "to the paper's Figure 21, then the Section 4.2 table with it")
    parser.add_argument("--no-cache", action="store_true",
                        help="simulate everything again (the cache is refreshed)")
    parser.add_argument("--cache-dir", default=os.path.join("out", "cache"), metavar="DIR",
                        help="cache root: DIR/extended and DIR/sweep (default: out/cache)")
    parser.add_argument("--workers", type=int, default=None,
                        help="processes (default: the machine's cores)")
    parser.add_argument("--no-figures", action="store_true", help="write no PNG")


class _Progress:
    """One stderr line per finished extended run."""

    def __init__(self, label):
        self.label = label

    def __call__(self, done, total, result):
        if result is None:
            if total:
                print(f"{self.label}: {total} extended run(s) to simulate", file=sys.stderr,
                      flush=True)
            return
        if "error" in result:
            print(f"{self.label}: {done}/{total} {result['label']}: {result['error']}",
                  file=sys.stderr, flush=True)
            return
        what = ("ideal supply" if result.get("supply_model") == "ideal"
                else f"{1e3 * result['grid_spacing']:g} mm")
        coupling = (f"filter {1e3 * result['supply_filter_time']:g} ms"
                    if result["coupling"] == "filter"
                    else f"line coupling {1e3 * result['coupling_interval']:.3g} ms")
        print(f"{self.label}: {done}/{total} {result['label']} ({what}), {coupling}: "
              f"{result['cycles']} cycles, "
              f"{result['duration']:.2f} s simulated in {result['elapsed']:.1f} s",
              file=sys.stderr, flush=True)


def _strip(records):
    """The records without their time histories (for the JSON document)."""
    return [{key: value for key, value in record.items() if key != "trace"}
            for record in records]


def run(args):
    """Run the comparison (and the studies asked for); print the tables or the JSON.

    Returns
    -------
    int
        0; errors exit with status 2 and one line on stderr (``fail``).
    """
    started = time.perf_counter()
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.models.coupling import DEFAULT_SUPPLY_FILTER_TIME
    from pneumo_twin.records import RecordError
    from pneumo_twin.studies import extended

    plant = load_plant_or_exit(args.config)
    cases = [part.strip() for part in args.cases.split(",") if part.strip()]
    if not cases:
        fail(f"--cases {args.cases!r}: give at least one paper work cycle, e.g. A_331")
    if not (args.grid_spacing > 0 and args.grid_spacing <= 0.5):
        fail(f"--grid-spacing {args.grid_spacing!r}: must be in (0, 0.5] m")
    filter_time = (DEFAULT_SUPPLY_FILTER_TIME if args.supply_filter_time is None
                   else args.supply_filter_time)
    if not 0.0 <= filter_time <= 1.0:
        fail(f"--supply-filter-time {filter_time!r}: must be in [0, 1] s")
    try:
        spacings = _spacings(args.grid_spacings)
    except ValueError as error:
        fail(error)
    if args.grid_study and (not spacings or min(spacings) <= 0 or max(spacings) > 0.5):
        fail(f"--grid-spacings {args.grid_spacings!r}: cell widths in (0, 0.5] m")
    cache_root = Path(args.cache_dir)
    common = {"cache_dir": cache_root / "extended", "use_cache": not args.no_cache,
              "workers": args.workers}
    if args.map_2d:
        return _run_map(args, plant, common, cache_root, started, two_axis=True)
    if args.map:
        return _run_map(args, plant, common, cache_root, started)
    if args.fit_figure_21:
        from pneumo_twin.commands.extended_fit import run_fit

        return run_fit(args, plant, common, cache_root, started, _Progress)
    grid = filters = None
    try:
        cycles = [extended.parse_case_label(case) for case in cases]
        outcome = extended.run_comparison(
            plant, cycles, accounting=args.accounting, grid_spacing=args.grid_spacing,
            dtva_cache_dir=cache_root / "sweep", supply_filter_time=filter_time,
            coupling=args.coupling, progress=_Progress("extended"), **common)
        compared_at = time.perf_counter()
        if args.grid_study:
            grid = extended.grid_study(plant, args.grid_case, spacings,
                                       supply_filter_time=filter_time, coupling=args.coupling,
                                       progress=_Progress("grid study"), **common)
        if args.filter_study:
            times = sorted({*extended.FILTER_STUDY_TIMES, filter_time})
            filters = extended.filter_study(
                plant, [cycle.label for cycle in cycles], times, accounting=args.accounting,
                specific_energy=outcome.specific_energy, grid_spacing=args.grid_spacing,
                progress=_Progress("filter study"), **common)
    except (DomainError, RecordError, SimulationError) as error:
        fail(error)
    simulated_at = time.perf_counter()
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    markdown = extended.markdown_report(outcome.rows, grid=grid, filters=filters)
    document = {
        "plant": plant.name, "accounting": args.accounting,
        "specific_energy_J_per_kg": outcome.specific_energy,
        "grid_spacing_m": args.grid_spacing, "coupling": args.coupling,
        "supply_filter_time_s": filter_time,
        "cycle_tolerance": extended.CYCLE_TOLERANCE,
        "code_version": extended.extended_code_version(),
        "cases": outcome.rows, "stats": outcome.stats,
    }
    if grid is not None:
        document["grid_study"] = {key: value for key, value in grid.items()
                                  if key != "records"}
        document["grid_study"]["records"] = _strip(grid["records"])
    if filters is not None:
        document["filter_study"] = filters
    written = []
    if not args.no_figures:
        folder = output / "figures"
        for row, record, dtva in zip(outcome.rows, outcome.extended, outcome.dtva):
            written.append(extended.comparison_figure(
                row, record, dtva, folder / f"extended_{row['case']}.png",
                ambient_pressure=plant.ambient.pressure))
        written.append(extended.supply_pressure_figure(outcome.rows, outcome.extended,
                                                       folder / "extended_supply_pressure.png"))
        if grid is not None:
            written.append(extended.grid_figure(grid, folder / "extended_grid.png"))
    finished = time.perf_counter()
    document["timing"] = {"comparison_wall_s": compared_at - started,
                          "studies_wall_s": simulated_at - compared_at,
                          "report_wall_s": finished - simulated_at,
                          "total_wall_s": finished - started}
    text = json.dumps(document, indent=1)
    (output / "extended.json").write_text(text + "\n", encoding="utf-8")
    (output / "extended.md").write_text(markdown + "\n", encoding="utf-8")
    if args.format == "json":
        print(text)
    else:
        print(markdown)
    stats = outcome.stats["extended"]
    print(f"extended: {len(outcome.rows)} case(s): {stats['simulated']} extended run(s) "
          f"simulated, {stats['cached']} from the cache; DTVA "
          f"{outcome.stats['dtva']['simulated']} simulated, {outcome.stats['dtva']['cached']} "
          f"cached; wall clock {finished - started:.1f} s (comparison "
          f"{compared_at - started:.1f} s, studies {simulated_at - compared_at:.1f} s, "
          f"{len(written)} figures {finished - simulated_at:.1f} s); output in {output}/",
          file=sys.stderr)
    for row in outcome.rows:
        if not row["periodic"]:
            print(f"extended: warning: {row['case']} not periodic within {row['cycles_extended']}"
                  f" cycles (last change {row['periodicity_change']:.2g})", file=sys.stderr)
    return 0


def _map_figures(plant, rows, folder, two_axis):
    from pneumo_twin.studies import supply_map

    if two_axis:
        return [supply_map.supply_map_2d_figure(rows, folder / "supply_map_2d.png")]
    machine = plant.machines[0]
    defaults = {"regulator_conductance": machine.regulator.sonic_conductance,
                "supply_bore": machine.units[0].supply_pipe.inner_diameter,
                "vessel_volume": machine.vessel.volume}
    return [supply_map.supply_map_figure(rows, folder / "supply_map.png", defaults=defaults),
            supply_map.supply_ratio_figure(rows, folder / "supply_map_ratio.png")]


def _run_map(args, plant, common, cache_root, started, two_axis=False):
    """``--map`` (one axis at a time) or ``--map-2d`` (``two_axis``): the supply map's runs,
    table, JSON and figures."""
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.studies import supply_map

    if not 0.0 < args.map_grid_spacing <= 0.5:
        fail(f"--map-grid-spacing {args.map_grid_spacing!r}: must be in (0, 0.5] m")
    run, table, stem, label, title = (
        (supply_map.run_supply_map_2d, supply_map.map_2d_markdown, "supply_map_2d",
         "supply map 2d", "Two-axis supply map") if two_axis else
        (supply_map.run_supply_map, supply_map.map_markdown, "supply_map", "supply map",
         "Supply map"))
    try:
        rows, stats = run(plant, args.map_case, accounting=args.accounting,
                          grid_spacing=args.map_grid_spacing, coupling=args.coupling,
                          dtva_cache_dir=cache_root / "sweep", progress=_Progress(label),
                          **common)
    except (DomainError, SimulationError) as error:
        fail(error)
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    markdown = (f"{title} of {args.map_case} (accounting {args.accounting}, grid "
                f"{1e3 * args.map_grid_spacing:g} mm, {args.coupling} coupling)\n\n"
                + table(rows))
    document = {"plant": plant.name, "case": args.map_case, "accounting": args.accounting,
                "grid_spacing_m": args.map_grid_spacing, "coupling": args.coupling,
                "dtva_error_limit_pct": supply_map.DTVA_ERROR_LIMIT_PCT, "points": rows,
                "stats": stats}
    written = ([] if args.no_figures
               else _map_figures(plant, rows, output / "figures", two_axis))
    text = json.dumps(document, indent=1)
    (output / f"{stem}.json").write_text(text + "\n", encoding="utf-8")
    (output / f"{stem}.md").write_text(markdown + "\n", encoding="utf-8")
    print(text if args.format == "json" else markdown)
    print(f"{label}: {len(rows)} points: {stats['simulated']} simulated, {stats['cached']} "
          f"from the cache; wall clock {time.perf_counter() - started:.1f} s; "
          f"{len(written)} figures; output in {output}/", file=sys.stderr)
    return 0
