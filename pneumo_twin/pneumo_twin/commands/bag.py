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


def _problem_dict(problem):
    return {"file": problem.file, "kind": problem.kind, "offset": problem.offset,
            "message": problem.message, "lost": problem.lost,
            "lost_messages": problem.lost_messages, "lost_after_ns": problem.lost_after_ns,
            "lost_before_ns": problem.lost_before_ns}


def _info(args):
    from pneumo_twin.bag.reader import format_time

    reader = _reader(args.bag)
    summary = reader.scan()
    first, last, count = summary.start_ns, summary.end_ns, summary.message_count
    size = sum(p.stat().st_size for p in reader.files)
    duration = (last - first) / 1e9 if count else 0.0
    damage = [p for p in summary.problems if p.kind not in ("schema_rebuilt",)]
    state = ("intact" if not damage else
             "damaged or unfinished: " + ", ".join(sorted({p.kind for p in damage})))
    if args.format == "json":
        print(json.dumps({
            "bag": str(args.bag), "files": [str(p) for p in reader.files], "size_bytes": size,
            "message_count": count, "duration_s": duration,
            "start_ns": first, "end_ns": last, "intact": not damage, "state": state,
            "topics": [{"name": t.name, "type": t.type, "message_count": t.message_count,
                        "serialization_format": t.serialization_format}
                       for t in summary.topics.values()],
            "problems": [_problem_dict(p) for p in summary.problems]}, indent=2))
    else:
        print(f"Files:             {', '.join(p.name for p in reader.files)}")
        print(f"Bag size:          {size / 1e6:.3f} MB")
        print("Storage id:        mcap")
        print(f"Duration:          {duration:.3f} s")
        if count:
            print(f"Start:             {format_time(first)} ({first} ns)")
            print(f"End:               {format_time(last)} ({last} ns)")
        print(f"Messages:          {count} (readable, every chunk CRC-checked)")
        print(f"State:             {state}")
        print("Topic information:")
        for topic in summary.topics.values():
            print(f"  Topic: {topic.name} | Type: {topic.type} | Count: {topic.message_count} "
                  f"| Serialization Format: {topic.serialization_format}")
    _warn(summary.problems)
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
    losses = [p for p in reader.problems if p.lost]
    known = [p.lost_messages for p in losses if p.lost_messages is not None]
    damage = {"damaged": any(p.kind != "schema_rebuilt" for p in reader.problems),
              "losses": len(losses),
              "lost_messages": sum(known) if len(known) == len(losses) else None,
              "lost_messages_at_least": sum(known),
              "excluded_cycles": sum(len(u.cycles.excluded) for u in units),
              "problems": [_problem_dict(p) for p in reader.problems]}
    if not any(u.cycles.count for u in units):
        excluded = damage["excluded_cycles"]
        why = (f"; {excluded} cycle(s) cross lost data" if excluded else "")
        fail(f"{args.bag}: no unit with a complete cycle (need pneumo_msgs/msg/SupplyDraw and "
             f"two cycle starts from ValveCommand EXTEND edges or cycle_index{why})", code=1)
    rows, summaries = [], []
    for result in units:
        cycles = result.cycles
        energies = cycles.energy(e_m)
        for number, start, duration, mass, energy in zip(
                cycles.numbers, cycles.start, cycles.duration, cycles.mass, energies):
            rows.append({"machine": result.machine, "unit": result.unit, "cycle": int(number),
                         "start_s": float(start), "duration_s": float(duration),
                         "air_mass_g": float(mass) * 1e3, "cycle_energy_J": float(energy)})
        summaries.append({"machine": result.machine, "unit": result.unit,
                          "draw_topic": result.draw_topic,
                          "boundaries_from": cycles.boundary,
                          "command_topic": result.command_topic, "cycles": cycles.count,
                          "samples": result.samples,
                          "mean_air_mass_g": cycles.mean_mass * 1e3,
                          "mean_cycle_energy_J": (float(np.mean(energies)) if cycles.count
                                                  else None),
                          "mean_cycle_period_s": cycles.mean_duration if cycles.count else None,
                          "excluded_cycles": [
                              {"cycle": c.number, "start_s": c.start, "duration_s": c.duration,
                               "reason": c.reason} for c in cycles.excluded],
                          "time_lost_s": cycles.lost_time})
    for summary in summaries:
        if summary["mean_air_mass_g"] != summary["mean_air_mass_g"]:  # NaN: nothing reported
            summary["mean_air_mass_g"] = None
    if args.format == "json":
        print(json.dumps({"bag": str(args.bag), "specific_energy_J_per_kg": e_m,
                          "specific_energy_from": source, "damage": damage,
                          "units": summaries, "per_cycle": rows}, indent=2))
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
            line = f"{summary['machine']}/{summary['unit']}: {summary['cycles']} cycle(s) " \
                   f"from {summary['boundaries_from']}"
            if summary["cycles"]:
                line += (f", mean {summary['mean_air_mass_g']:.4f} g, E_c "
                         f"{summary['mean_cycle_energy_J']:.2f} J, period "
                         f"{summary['mean_cycle_period_s']:.4f} s")
            if summary["excluded_cycles"]:
                line += (f"; {len(summary['excluded_cycles'])} cycle(s) not reported: they "
                         f"cross lost data ({summary['time_lost_s']:.4g} s of the record)")
            print(line)
        if damage["damaged"]:
            lost = (f"{damage['lost_messages']} message(s)" if damage["lost_messages"] is not None
                    else f"at least {damage['lost_messages_at_least']} message(s)")
            print(f"DAMAGED BAG: {len(reader.problems)} problem(s), {lost} lost in "
                  f"{damage['losses']} place(s); {damage['excluded_cycles']} cycle(s) across "
                  "them not reported (see the warnings)")
    return 0


def main(argv=None):
    """``python -m pneumo_twin.commands.bag ...``: the same as ``pneumo-twin bag ...``."""
    from pneumo_twin.cli import main as cli_main

    return cli_main(["bag", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
