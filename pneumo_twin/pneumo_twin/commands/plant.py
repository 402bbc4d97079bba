"""``pneumo-twin plant CONFIG``: start a whole plant twin, in one process or one per node.

Usage::

    pneumo-twin plant [CONFIG] [--layout composed|nodes] [--processes | --single-process]
                      [--cycles N | --duration S]
                      [--report DIR] [--set TARGET:NAME=VALUE ...]
                      [--record [--record-dir DIR]] [--quiet]
                      [--machines NAME[,NAME...]] [--compressor] [--hmi [PORT]]

The command parses the arguments; the plant library (``pneumo_twin.plant``) starts, watches and
stops the nodes (``plant.runner.PlantRunner``), records them (``plant.recording``) and writes
the report (``plant.report``: report.json and PNG plots, written atomically).

``--set TARGET:NAME=VALUE`` sets a node parameter (``plant.specs.parse_settings``).
Across hosts (``--machines``, ``--compressor``): one host starts only the listed machines' nodes
and/or the compressor (``plant.selection``); DDS joins the hosts.
Recording (``--record``; on by default in ``pneumo-twin run``) writes a rosbag2 MCAP bag of
every twin topic and ``/diagnostics`` into ``--record-dir`` (default ``<report>/bag``, else
``pneumo_bag_<date-time>``); report.json compares its counts per topic with what the nodes
published.

HMIs (``--hmi [PORT]``): the ``hmi_bridge`` node, in a process of its own in both modes (like
the recorder, it takes no time from the twin's executor), serves every twin topic and
``/diagnostics`` on the Foxglove WebSocket protocol at PORT (default 8765) and the plant
dashboard over HTTP (its ``http_port``, default 8080; ``--set hmi:http_port=N``).

Offers: add_arguments, add_plant_arguments, run, execute, main.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pneumo_twin.commands.common import (add_config_argument, fail, load_plant_or_exit,
                                        positive_float, positive_int, preflight_problems,
                                        validate_settings)
from pneumo_twin.plant.report import published_totals, write_report
from pneumo_twin.plant.runner import PlantRunner
from pneumo_twin.plant.specs import LAYOUTS, parse_settings
from pneumo_twin.plant.supervision import PlantError

__all__ = ["add_arguments", "add_plant_arguments", "run", "execute", "main"]


def add_plant_arguments(parser, default_duration=None, default_record=False):
    """Options shared by ``plant`` and ``run`` (``default_record``: recording on unless
    ``--no-record``)."""
    parser.add_argument("--layout", choices=LAYOUTS, default="composed",
                        help="composed (default): one process per machine, its units and "
                             "their supply coupled as offline; nodes: one node per unit, "
                             "distribution and controller")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--processes", action="store_true", default=None,
                      help="one process per machine (composed) or per node (nodes layout); "
                           "the default of the composed layout")
    mode.add_argument("--single-process", action="store_true",
                      help="every node in this process (the default of the nodes layout)")
    stop = parser.add_mutually_exclusive_group()
    stop.add_argument("--cycles", type=positive_int, metavar="N",
                      help="stop after N work cycles of every unit")
    stop.add_argument("--duration", type=positive_float, metavar="S", default=default_duration,
                      help="stop after S seconds of cycling"
                           + (f" (default {default_duration:g})" if default_duration else ""))
    parser.add_argument("--set", action="append", default=[], metavar="TARGET:NAME=VALUE",
                        help="node parameter; TARGET: a unit, actuators, distribution, "
                             "compressor or controller")
    parser.add_argument("--supply-model", choices=("ideal", "extended"),
                        help="override every machine's supply model")
    parser.add_argument("--grid-spacing", type=positive_float, metavar="M",
                        help="supply pipe cell width [m] (extended supply)")
    parser.add_argument("--record", action=argparse.BooleanOptionalAction, default=None,
                        help="record every twin topic and /diagnostics into a rosbag2 MCAP "
                             "bag (default: " + ("on" if default_record else "off") + ")")
    parser.add_argument("--record-dir", metavar="DIR",
                        help="bag directory to create (implies --record; default "
                             "<report folder>/bag, else pneumo_bag_<date-time>)")
    parser.set_defaults(record_by_default=default_record)
    parser.add_argument("--machines", metavar="NAME[,NAME...]",
                        help="start only these machines' nodes (actuators, distribution, "
                             "controller); with --compressor also the compressor")
    parser.add_argument("--compressor", action="store_true",
                        help="start the plant's compressor node (alone, without --machines)")
    parser.add_argument("--hmi", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                        help="also start the hmi_bridge: the twin's topics on the Foxglove "
                             "WebSocket protocol at PORT (default 8765) and the plant dashboard "
                             "at http://<host>:8080/ (--set hmi:http_port=N to change)")
    parser.add_argument("--quiet", action="store_true", help="no live table")


def add_arguments(parser):
    add_config_argument(parser)
    add_plant_arguments(parser)
    parser.add_argument("--report", metavar="DIR", help="write report.json and plots into DIR")


def record_dir_of(args, report_dir):
    """The bag directory of a run (None: not recorded); exits on a bad one."""
    record = args.record
    if record is None:
        record = bool(getattr(args, "record_by_default", False) or args.record_dir)
    if not record:
        if args.record_dir:
            fail(f"--record-dir {args.record_dir}: recording is off (--no-record)")
        return None
    if args.record_dir:
        path = Path(args.record_dir)
    elif report_dir:
        path = Path(report_dir) / "bag"
    else:
        path = Path(time.strftime("pneumo_bag_%Y_%m_%d-%H_%M_%S"))
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        fail(f"--record-dir {path}: exists and is not an empty directory")
    return path


def start_runner(args, config_path, plant, log_dir=None, record_dir=None):
    """A ``PlantRunner`` from parsed arguments (exits with a one-line error on bad ones)."""
    from pneumo_twin.plant.selection import parse_machines

    try:
        settings = parse_settings(args.set)
    except ValueError as error:
        fail(error)
    problems = validate_settings(plant, settings, layout=args.layout)
    if problems:
        fail("\n".join(problems))
    try:
        processes = (args.processes if args.processes is not None
                     else args.layout == "composed" and not args.single_process)
        runner = PlantRunner(plant, config_path, processes=processes, cycles=args.cycles,
                             duration=args.duration, settings=settings,
                             print_table=not args.quiet, supply_model=args.supply_model,
                             grid_spacing=args.grid_spacing, log_dir=log_dir,
                             record_dir=record_dir, layout=args.layout,
                             machines=parse_machines(args.machines), compressor=args.compressor,
                             hmi_port=getattr(args, "hmi", None))
    except ValueError as error:
        fail(error)
    return runner


def execute(args, config_path, report_dir):
    """Run the plant of ``args``; write the report into ``report_dir`` (if any)."""
    from pneumo_twin.config import default_config_path

    path = config_path or str(default_config_path())
    plant = load_plant_or_exit(path)
    problems = preflight_problems(plant, path, simulate=False, work=False)
    if problems:
        fail("\n".join(problems))
    record_dir = record_dir_of(args, report_dir)
    runner = start_runner(args, str(Path(path).resolve()), plant,
                          log_dir=Path(report_dir) / "logs" if report_dir else None,
                          record_dir=record_dir)
    if record_dir is not None:
        print(f"recording to {runner.recording.bag_dir}", file=sys.stderr)
    for spec in (s for s in runner.specs if s.kind == "hmi"):
        print(f"HMI: Foxglove at ws://localhost:{spec.params['port']}, dashboard at "
              f"http://localhost:{spec.params.get('http_port', 8080)}/", file=sys.stderr)
    try:
        runner.run()
    except PlantError as error:
        fail(error)
    if runner.recording is not None:
        _print_bag(runner)
    if report_dir:
        path = write_report(runner, report_dir)
        print(f"report: {path}", file=sys.stderr)
    if runner.monitor.output_closed:
        print("pneumo-twin: the live table's output was closed; the run went on to its end",
              file=sys.stderr)
    failed = runner.stop_reason and runner.stop_reason.startswith("node ")
    if failed:
        if runner.temporary_logs:
            print(f"pneumo-twin: the nodes' logs: {runner.log_dir}", file=sys.stderr)
        return 1
    incomplete = runner.recording is not None and (
        runner.recording.metadata is None
        or runner.recording.summary(published_totals(runner.monitor))["not_recorded"])
    runner.discard_temporary_logs()     # read by nothing after this
    if runner.stop_reason in ("SIGINT", "SIGTERM") and incomplete:
        return 130        # interrupted, and the bag does not hold everything (printed above)
    return 0


def _print_bag(runner):
    """One line on the bag: messages and topics, and what the nodes published unrecorded."""
    bag = runner.recording.summary(published_totals(runner.monitor))
    if not bag["closed"]:
        print(f"pneumo-twin: error: bag {bag['error']}", file=sys.stderr)
        return
    line = (f"bag: {bag['path']}: {bag['message_count']} messages on "
            f"{len(bag['message_counts'])} topics")
    if bag["not_recorded"]:
        line += "; published but not recorded: " + ", ".join(
            f"{name} {c['published'] - c['recorded']} of {c['published']}"
            for name, c in bag["not_recorded"].items())
    else:
        line += ", every message the nodes published"
    print(line, file=sys.stderr)


def run(args):
    return execute(args, args.config, args.report)


def main(argv=None):
    """``python -m pneumo_twin.commands.plant ...``: the same as ``pneumo-twin plant ...``."""
    from pneumo_twin.cli import main as cli_main

    return cli_main(["plant", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
