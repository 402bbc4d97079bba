"""The ``pneumo-twin`` command.

Subcommands are registered from the ``SUBCOMMANDS`` table. Adding one is one
line there; ``command(name, help)`` points at ``pneumo_twin.commands.<name>``::

    command("assess", "electrical energy per cycle of every actuation unit (offline model)"),
    Subcommand("version", "print the version", run=_version),    # any callables

``add_arguments(parser)`` adds the subcommand's options to its argparse
parser; ``run(args) -> int`` does the work and returns the exit code. Both may
be callables or ``"module:function"`` strings; a string's module is imported
only when that subcommand is used (``add_arguments`` is imported to build the
parser, so keep heavy imports such as numba or rclpy inside ``run``).
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from pneumo_twin import __version__

Target = str | Callable


@dataclass(frozen=True)
class Subcommand:
    name: str
    help: str
    run: Target
    add_arguments: Target | None = None


def _resolve(target: Target) -> Callable:
    if callable(target):
        return target
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


def _version(args: argparse.Namespace) -> int:
    print(f"pneumo-twin {__version__}")
    return 0


def command(name: str, help: str) -> Subcommand:
    """The subcommand ``name`` implemented by ``pneumo_twin.commands.<name>`` (its ``run`` and
    ``add_arguments``)."""
    module = f"pneumo_twin.commands.{name}"
    return Subcommand(name, help, run=f"{module}:run", add_arguments=f"{module}:add_arguments")


SUBCOMMANDS: list[Subcommand] = [
    Subcommand("version", "print the version of pneumo-twin", run=_version),
    command("check", "validate a plant configuration and summarise it"),
    command("run", "the main job: the default plant's ROS twin for ~20 s, live energy table, "
                   "report"),
    command("plant", "start a whole plant twin over ROS 2 (one process, or one per node)"),
    command("assess", "electrical energy per cycle of every actuation unit (offline model)"),
    command("sweep", "the paper's case studies: 81 periodic work cycles, tables and figures"),
    command("advise", "energy-saving advice per actuation unit: measures ranked in kWh, money "
                      "and CO2 a year, by simulated cycles"),
    command("extended", "the paper's extended model (Section 4.2) against DTVA: E_c, E_ss, "
                        "overestimation, grid study"),
    command("pspec", "compressor specific power P_spec(p) from a tank-filling record"),
    command("measure", "air mass and energy per cycle from a measured flow record"),
    command("validate", "a unit's model against a measured record (paper Table 1 errors)"),
    command("calibrate", "fit a unit's unknown parameters to a measured record"),
    command("bag", "check, repair and assess recorded bags (info, recover, report)"),
    command("replay", "publish a recorded bag with its original timing"),
    command("bench", "speed benchmarks (model, supply, ...)"),
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pneumo-twin",
        description="Digital twin of pneumatic actuators over ROS 2 Jazzy.",
    )
    parser.add_argument("--version", action="version", version=f"pneumo-twin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for cmd in SUBCOMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        if cmd.add_arguments is not None:
            _resolve(cmd.add_arguments)(p)
        p.set_defaults(_run=cmd.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(_resolve(args._run)(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # The reader of the output went away (``pneumo-twin bag info BAG | head``): stop
        # quietly, as coreutils do, and keep the interpreter's final flush from failing again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
