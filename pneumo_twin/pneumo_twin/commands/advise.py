"""``pneumo-twin advise [CONFIG]``: what to change on each actuation unit to save energy.

For every unit (or the ``--unit MACHINE/UNIT`` given) it evaluates by simulated periodic work
cycles the lowest p_s, a lower return-side pressure, the shortest tubes, the smallest ISO bore
and an earlier exhaust switch, then the compatible ones together, under the rules
``--max-slowdown`` (each motion time, default 5 %) and ``--force-margin`` (default 1.5); see
docs/advisor.md. Prints a table (``--format table``), the JSON document or CSV rows, and
writes ``advice.json``, ``advice.csv`` and two figures to ``--output`` (default out/advise).
Cycles are cached in the sweep's cache (``--cache-dir``); progress and timing go to stderr.
"""

import os
import sys
import time
from pathlib import Path

from pneumo_twin.commands.common import add_config_argument, fail, load_plant_or_exit

__all__ = ["add_arguments", "run"]


def add_arguments(parser):
    add_config_argument(parser)
    parser.add_argument("--unit", action="append", dest="units", metavar="MACHINE/UNIT",
                        help="advise this unit only (repeatable; default: every unit)")
    parser.add_argument("--max-slowdown", type=float, default=5.0, metavar="PCT",
                        help="largest growth of each motion time [%%] (default 5)")
    parser.add_argument("--force-margin", type=float, default=1.5, metavar="RATIO",
                        help="required static pneumatic force over static load (default 1.5)")
    parser.add_argument("--dwell-cut", type=float, default=10.0, metavar="PCT",
                        help="dwell shortening the dwell measure evaluates [%%] (default 10)")
    parser.add_argument("--format", choices=("table", "json", "csv"), default="table",
                        help="what to print on stdout (default: the table)")
    parser.add_argument("--output", default=os.path.join("out", "advise"), metavar="DIR",
                        help="folder for advice.json, advice.csv and figures (default "
                             "out/advise)")
    parser.add_argument("--no-cache", action="store_true",
                        help="simulate every cycle again (the cache is refreshed)")
    parser.add_argument("--cache-dir", default=os.path.join("out", "cache", "sweep"),
                        metavar="DIR", help="cycle cache, shared with sweep (default "
                                            "out/cache/sweep)")
    parser.add_argument("--workers", type=int, default=None,
                        help="processes (default: the machine's cores)")
    parser.add_argument("--no-figures", action="store_true", help="write no PNG")


class _Progress:
    """A progress bar on stderr (one line per quarter when stderr is not a terminal)."""

    def __init__(self, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.reported = -1

    def __call__(self, done, total, label):
        if total == 0:
            return
        if done == 0:
            self.reported = -1
        if self.tty:
            filled = int(30 * done / total)
            print(f"\radvise: [{'#' * filled}{'.' * (30 - filled)}] {done}/{total} tasks "
                  f"{label[:50]:<50}", end="\n" if done == total else "", file=self.stream,
                  flush=True)
            return
        quarter = 4 * done // total
        if quarter > self.reported:
            self.reported = quarter
            print(f"advise: {done}/{total} tasks ({label})", file=self.stream, flush=True)


def _settings_or_exit(args):
    from pneumo_twin.advisor.measures import AdvisorSettings
    from pneumo_twin.errors import DomainError

    for flag, value, low, high in (("--max-slowdown", args.max_slowdown, 0.0, 100.0),
                                   ("--dwell-cut", args.dwell_cut, 0.0, 100.0)):
        if not (low <= value <= high) or (flag == "--dwell-cut" and value in (low, high)):
            bounds = "[0, 100]" if flag == "--max-slowdown" else "(0, 100)"
            fail(f"{flag} = {value:g}: must be in {bounds} %")
    if args.workers is not None and args.workers < 1:
        fail(f"--workers = {args.workers}: must be >= 1")
    try:
        return AdvisorSettings(max_slowdown=args.max_slowdown / 100.0,
                               force_margin=args.force_margin,
                               dwell_cut=args.dwell_cut / 100.0)
    except DomainError as error:
        fail(f"--{error.parameter.replace('_', '-')} = {error.value:g}: must be "
             f"{error.constraint}")


def run(args):
    started = time.perf_counter()
    import json

    from pneumo_twin.advisor.plan import advise_plant
    from pneumo_twin.advisor.report import format_table, write_csv
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.records import RecordError

    settings = _settings_or_exit(args)
    plant = load_plant_or_exit(args.config)
    try:
        advice = advise_plant(plant, settings, units=args.units,
                              cache_dir=args.cache_dir, use_cache=not args.no_cache,
                              workers=args.workers, progress=_Progress())
    except (DomainError, RecordError, SimulationError) as error:
        fail(error)
    advised_at = time.perf_counter()
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    document = advice.as_dict()
    (output / "advice.json").write_text(json.dumps(document, indent=1) + "\n",
                                        encoding="utf-8")
    with open(output / "advice.csv", "w", encoding="utf-8", newline="") as stream:
        write_csv(stream, advice)
    figures = []
    if not args.no_figures:
        from pneumo_twin.advisor.figures import energy_bar_figure, tradeoff_figure

        folder = output / "figures"
        if any(not unit.problem for unit in advice.units):
            figures.append(energy_bar_figure(advice, folder / "energy_per_unit.png"))
        if advice.tradeoff and advice.tradeoff["supply_pressure_Pa"]:
            figures.append(tradeoff_figure(
                advice, folder / f"tradeoff_{advice.tradeoff['unit']}.png"))
    if args.format == "json":
        json.dump(document, sys.stdout, indent=1)
        print()
    elif args.format == "csv":
        write_csv(sys.stdout, advice)
    else:
        print(format_table(advice))
    finished = time.perf_counter()
    stats = advice.stats
    cores = os.cpu_count() or 1
    print(f"advise: {len(advice.units)} units, {stats['tasks']} tasks: {stats['simulated']} "
          f"cycles simulated, {stats['cached']} from the cache, on {stats['workers']} "
          f"worker(s) of {cores} cores; wall clock {finished - started:.2f} s (advice "
          f"{advised_at - started:.2f} s, output and {len(figures)} figures "
          f"{finished - advised_at:.2f} s); output in {output}/", file=sys.stderr)
    return 0
