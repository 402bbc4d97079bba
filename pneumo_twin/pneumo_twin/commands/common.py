"""What every subcommand shares: loading a plant with one-line errors, output formats.

Offers: add_config_argument, load_plant_or_exit, fail.
"""

import sys

from pneumo_twin.config import ConfigError, default_config_path, load_plant

__all__ = ["add_config_argument", "load_plant_or_exit", "fail"]


def add_config_argument(parser):
    """Add the optional positional CONFIG argument (default: the embedded plant)."""
    parser.add_argument("config", nargs="?", metavar="CONFIG",
                        help="plant YAML file (default: the embedded config/plant.yaml)")


def fail(message, code=2):
    """Print ``message`` to stderr as the command's error and exit with ``code``."""
    for line in str(message).splitlines():
        print(f"pneumo-twin: error: {line}", file=sys.stderr)
    raise SystemExit(code)


def load_plant_or_exit(path):
    """The validated plant at ``path`` (or the default); exit 2 with one line per problem."""
    try:
        return load_plant(path if path else default_config_path())
    except ConfigError as error:
        fail(error)
    except FileNotFoundError as error:
        fail(error)
