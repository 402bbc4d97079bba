"""``pneumo-twin bag info|recover|report BAG``: check, repair and assess recorded bags.

``info``
    Files, duration, topics with types and counts, read with every chunk CRC checked; one line
    per problem on stderr (exit 1 when there is any).
``recover``
    Rewrite what is readable of a truncated (recorder killed) or damaged bag into a new, closed
    bag (``BAG_recovered`` by default) with its ``metadata.yaml``, and say how many messages it
    recovered per topic.
``report``
    Per-actuator air mass and energy per cycle, re-computed offline from the recorded
    ``pneumo_msgs/SupplyDraw`` and ``ValveCommand`` topics (:mod:`pneumo_twin.bag.report`);
    e_m [J/kg] from ``--specific-energy`` or a plant CONFIG, as ``pneumo-twin measure`` does.

Every error is one line (``pneumo-twin: error: ...``), never a traceback.
"""

import json
import sys
from pathlib import Path

from pneumo_twin.commands.common import fail

__all__ = ["add_arguments", "run", "main"]


def add_arguments(parser):
    sub = parser.add_subparsers(dest="bag_command", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="summarise a bag and check every chunk",
                          description="Summarise a bag (directory or .mcap) and check every "
                                      "chunk's CRC.")
    info.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    info.add_argument("--format", choices=("table", "json"), default="table")
    recover = sub.add_parser("recover", help="rewrite the readable part of a damaged bag",
                             description="Rewrite every readable message of a truncated or "
                                         "damaged bag into a new, closed bag.")
    recover.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    recover.add_argument("-o", "--output", metavar="DIR",
                         help="bag directory to create (default: BAG_recovered)")
    recover.add_argument("--format", choices=("table", "json"), default="table")
    report = sub.add_parser("report", help="air mass and energy per cycle from a bag",
                            description="Per-actuator air mass and energy per cycle from the "
                                        "recorded SupplyDraw and ValveCommand topics.")
    report.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    report.add_argument("config", nargs="?", metavar="CONFIG",
                        help="plant YAML giving e_m (default: the embedded config/plant.yaml)")
    report.add_argument("--specific-energy", type=float, metavar="J_PER_KG",
                        help="e_m [J/kg] instead of a CONFIG")
    report.add_argument("--format", choices=("table", "json", "csv"), default="table")


def run(args):
    return {"info": _info, "recover": _recover, "report": _report}[args.bag_command](args)


def _reader(path):
    from pneumo_twin.bag.reader import BagError, BagReader

    try:
        return BagReader(path)
    except BagError as error:
        fail(error)


def _warn(problems):
    for problem in problems:
        print(f"pneumo-twin: warning: {problem}", file=sys.stderr)


def _info(args):
    from pneumo_twin.bag.reader import format_time

    reader = _reader(args.bag)
    first, last, count = None, None, 0
    for message in reader.messages():
        count += 1
        first = message.log_time if first is None else min(first, message.log_time)
        last = message.log_time if last is None else max(last, message.log_time)
    size = sum(p.stat().st_size for p in reader.files)
    duration = (last - first) / 1e9 if count else 0.0
    damage = [p for p in reader.problems if p.kind not in ("schema_rebuilt",)]
    if args.format == "json":
        print(json.dumps({
            "bag": str(args.bag), "files": [str(p) for p in reader.files], "size_bytes": size,
            "message_count": count, "duration_s": duration,
            "start_ns": first, "end_ns": last,
            "topics": [{"name": t.name, "type": t.type, "message_count": t.message_count,
                        "serialization_format": t.serialization_format}
                       for t in reader.topics.values()],
            "problems": [{"file": p.file, "kind": p.kind, "offset": p.offset,
                          "message": p.message} for p in reader.problems]}, indent=2))
    else:
        print(f"Files:             {', '.join(p.name for p in reader.files)}")
        print(f"Bag size:          {size / 1e6:.3f} MB")
        print("Storage id:        mcap")
        print(f"Duration:          {duration:.3f} s")
        if count:
            print(f"Start:             {format_time(first)} ({first} ns)")
            print(f"End:               {format_time(last)} ({last} ns)")
        print(f"Messages:          {count} (readable, every chunk CRC-checked)")
        print("Topic information:")
        for topic in reader.topics.values():
            print(f"  Topic: {topic.name} | Type: {topic.type} | Count: {topic.message_count} "
                  f"| Serialization Format: {topic.serialization_format}")
    _warn(reader.problems)
    return 1 if damage else 0


def _recover(args):
    from pneumo_twin.bag.reader import BagError
    from pneumo_twin.bag.recover import recover_bag

    source = Path(args.bag)
    output = Path(args.output) if args.output else source.with_name(
        f"{source.stem if source.is_file() else source.name}_recovered")
    try:
        report = recover_bag(source, output)
    except BagError as error:
        fail(error)
    except FileExistsError as error:
        fail(f"{error}; choose another --output")
    except OSError as error:
        fail(f"{output}: {error.strerror}")
    if args.format == "json":
        print(json.dumps({"bag": str(source), "output": str(report.output),
                          "recovered": report.counts, "total": report.total,
                          "problems": [str(p) for p in report.problems]}, indent=2))
    else:
        print(f"recovered {report.total} message(s) from {source} into {report.output}")
        for topic, count in sorted(report.counts.items()):
            print(f"  {topic}: {count}")
    _warn(report.problems)
    if report.total == 0:
        import shutil

        shutil.rmtree(report.output, ignore_errors=True)
        fail(f"{source}: no readable message; nothing written", code=1)
    return 0


def _report(args):
    import numpy as np

    from pneumo_twin.bag.report import cycle_report

    from pneumo_twin.commands.common import specific_energy_or_exit

    e_m, source, _ = specific_energy_or_exit(args.config, args.specific_energy)
    reader = _reader(args.bag)
    units, skipped = cycle_report(reader)
    _warn(reader.problems)
    for line in skipped:
        print(f"pneumo-twin: warning: {line}", file=sys.stderr)
    if not units:
        fail(f"{args.bag}: no unit with a complete cycle (need pneumo_msgs/msg/SupplyDraw and "
             "two cycle starts from ValveCommand EXTEND edges or cycle_index)", code=1)
    rows, summaries = [], []
    for result in units:
        energies = result.cycles.energy(e_m)
        for i, (start, duration, mass, energy) in enumerate(zip(
                result.cycles.start, result.cycles.duration, result.cycles.mass, energies)):
            rows.append({"machine": result.machine, "unit": result.unit, "cycle": i + 1,
                         "start_s": float(start), "duration_s": float(duration),
                         "air_mass_g": float(mass) * 1e3, "cycle_energy_J": float(energy)})
        summaries.append({"machine": result.machine, "unit": result.unit,
                          "draw_topic": result.draw_topic,
                          "boundaries_from": result.cycles.boundary,
                          "command_topic": result.command_topic, "cycles": result.cycles.count,
                          "samples": result.samples,
                          "mean_air_mass_g": result.cycles.mean_mass * 1e3,
                          "mean_cycle_energy_J": float(np.mean(energies)),
                          "mean_cycle_period_s": result.cycles.mean_duration})
    if args.format == "json":
        print(json.dumps({"bag": str(args.bag), "specific_energy_J_per_kg": e_m,
                          "specific_energy_from": source, "units": summaries,
                          "per_cycle": rows}, indent=2))
    elif args.format == "csv":
        print("machine,unit,cycle,start_s,duration_s,air_mass_g,cycle_energy_J")
        for row in rows:
            print(f"{row['machine']},{row['unit']},{row['cycle']},{row['start_s']:.9g},"
                  f"{row['duration_s']:.6g},{row['air_mass_g']:.6g},"
                  f"{row['cycle_energy_J']:.6g}")
    else:
        print(f"bag {args.bag}: e_m = {e_m / 1e3:.2f} kJ/kg ({source})")
        print(f"{'machine':>10}  {'unit':>10}  {'cycle':>5}  {'start [s]':>14}  "
              f"{'duration [s]':>12}  {'air mass [g]':>12}  {'E_c [J]':>10}")
        for row in rows:
            print(f"{row['machine']:>10}  {row['unit']:>10}  {row['cycle']:>5}  "
                  f"{row['start_s']:>14.4f}  {row['duration_s']:>12.4f}  "
                  f"{row['air_mass_g']:>12.4f}  {row['cycle_energy_J']:>10.2f}")
        for summary in summaries:
            print(f"{summary['machine']}/{summary['unit']}: {summary['cycles']} cycle(s) "
                  f"from {summary['boundaries_from']}, mean {summary['mean_air_mass_g']:.4f} g, "
                  f"E_c {summary['mean_cycle_energy_J']:.2f} J, period "
                  f"{summary['mean_cycle_period_s']:.4f} s")
    return 0


def main(argv=None):
    """``python -m pneumo_twin.commands.bag ...``: the same as ``pneumo-twin bag ...``."""
    from pneumo_twin.cli import main as cli_main

    return cli_main(["bag", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
