"""``pneumo-twin bench WHAT``: the speed benchmarks, each printing its figures.

Every benchmark measures its subject and its baseline side by side in one run (the machines are
noisy), prints a table or, with ``--format json``, one JSON object.
"""

import importlib

from pneumo_twin.commands.common import fail

# name -> (module with run(format=...), what it measures)
BENCHMARKS = {
    "model": ("pneumo_twin.bench.model_bench",
              "actuation-unit model: seconds per simulated second vs a solve_ivp baseline"),
    "supply": ("pneumo_twin.bench.supply_bench",
               "MacCormack supply network: real-time factor vs a numpy baseline"),
    "plant": ("pneumo_twin.bench.plant_bench",
              "ROS plant twin: CPU per actuator node, units kept in real time"),
    "bag": ("pneumo_twin.bench.bag_bench",
            "MCAP recorder throughput: messages/s and MB/s without drops"),
    "hosts": ("pneumo_twin.bench.hosts_bench",
              "publish-to-receive latency of SupplyDraw and CycleReport across network "
              "namespaces (hosts) vs one host; needs root"),
}


def add_arguments(parser):
    parser.add_argument("what", choices=sorted(BENCHMARKS),
                        help="; ".join(f"{name}: {text}" for name, (_, text)
                                       in sorted(BENCHMARKS.items())))
    parser.add_argument("--format", choices=("table", "json"), default="table")


def run(args):
    module_name, _ = BENCHMARKS[args.what]
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        fail(f"benchmark {args.what} is not available: {error}")
    module.run(format=args.format)
    return 0
