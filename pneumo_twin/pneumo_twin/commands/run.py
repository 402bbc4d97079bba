"""``pneumo-twin run [CONFIG]``: the main job, the default plant's twin for a while, with a report.

Starts the plant (default: the embedded ``config/plant.yaml``: one machine, units A/B/C, its
distribution, the compressor and the cycle controller): one process per machine (``--layout
composed``, the default; ``--single-process`` for all in one), or one node per unit
(``--layout nodes``, in one process or with ``--processes`` one per node), for ``--duration``
seconds of cycling (default 20) or ``--cycles``
cycles of every unit; prints a live table of the per-actuator and per-machine energy of every
cycle as it completes, and writes ``out/run-<timestamp>/`` (under ``$PNEUMO_TWIN_ROOT`` when
set, else the working directory; ``--out DIR`` to choose): report.json,
energy_per_cycle.png and supply_pressure.png, each written atomically, and ``bag/``: a rosbag2
MCAP recording of every twin topic and ``/diagnostics`` (``--no-record`` to run without it;
``--record-dir DIR`` to put it elsewhere). report.json names the bag and its message count
per topic, next to what the nodes published.

Offers: add_arguments, run, DEFAULT_DURATION.
"""

import os
import sys
import time
from pathlib import Path

from pneumo_twin.commands.common import add_config_argument
from pneumo_twin.commands.plant import add_plant_arguments, execute

__all__ = ["add_arguments", "run", "DEFAULT_DURATION", "main"]

DEFAULT_DURATION = 20.0
"""Seconds of cycling of the main job when neither --duration nor --cycles is given."""


def add_arguments(parser):
    add_config_argument(parser)
    add_plant_arguments(parser, default_duration=DEFAULT_DURATION, default_record=True)
    parser.add_argument("--out", metavar="DIR",
                        help="report folder (default out/run-<timestamp>/)")


def run(args):
    if args.cycles is not None:
        args.duration = None
    if args.out:
        out = Path(args.out)
    else:
        root = Path(os.environ.get("PNEUMO_TWIN_ROOT") or ".")
        out = root / "out" / time.strftime("run-%Y%m%d-%H%M%S")
    what = f"{args.cycles} cycles" if args.cycles else f"{args.duration:g} s"
    if args.layout == "composed":
        mode = ("all in one process" if args.single_process
                else "one process per machine, units and supply coupled as offline")
    else:
        mode = "one process per node" if args.processes else "one process"
    print(f"pneumo-twin run: {args.config or 'the default plant'}, {what}, {mode}; "
          f"report in {out}", file=sys.stderr)
    return execute(args, args.config, out)


def main(argv=None):
    """``python -m pneumo_twin.commands.run ...``: the same as ``pneumo-twin run ...``."""
    from pneumo_twin.cli import main as cli_main

    return cli_main(["run", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
