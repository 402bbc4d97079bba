"""What every subcommand shares: loading a plant with one-line errors, output formats.

Offers: add_config_argument, load_plant_or_exit, fail, specific_energy_or_exit.
"""

import math
import sys
from pathlib import Path

from pneumo_twin.config import ConfigError, default_config_path, load_plant

__all__ = ["add_config_argument", "load_plant_or_exit", "fail", "specific_energy_or_exit"]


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


def specific_energy_or_exit(config, specific_energy):
    """e_m [J/kg] for a measured record: ``--specific-energy`` or the plant CONFIG's compressor.

    Parameters
    ----------
    config : str or None
        Plant YAML (None: the embedded plant, unless ``specific_energy`` is given).
    specific_energy : float or None
        e_m given on the command line [J/kg].

    Returns
    -------
    tuple
        ``(e_m [J/kg], where it comes from, project)`` with ``project(energy [J], period [s])
        -> EnergyProjection``: the plant's operating hours and tariff, or the defaults.
        Exits with status 2 and one line for both given, e_m <= 0 or an unusable compressor.
    """
    from pneumo_twin.errors import DomainError
    from pneumo_twin.models.measured import plant_specific_energy
    from pneumo_twin.physics.energy import project_energy, project_energy_for
    from pneumo_twin.records import RecordError

    if specific_energy is not None:
        if config:
            fail("give CONFIG or --specific-energy, not both")
        if not (math.isfinite(specific_energy) and specific_energy > 0):
            fail(f"--specific-energy = {specific_energy:g}: must be > 0 J/kg")
        return specific_energy, "--specific-energy", lambda energy, period: project_energy(
            energy, cycle_period=period)
    plant = load_plant_or_exit(config)
    path = Path(config) if config else default_config_path()
    try:
        e_m = plant_specific_energy(plant, path.parent)
    except (RecordError, DomainError) as error:
        fail(f"{path}: plant.compressor.specific_power: {error}")
    source = (f"{path}: compressor {plant.compressor.name} at p_d = "
              f"{plant.distribution_pressure:g} Pa abs")
    return e_m, source, lambda energy, period: project_energy_for(
        energy, period, plant.operation, plant.tariff)
