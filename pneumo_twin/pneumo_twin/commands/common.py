"""What every subcommand shares: loading a plant with one-line errors, argument checks, the
pre-flight of a plant, output formats.

Offers
------
add_config_argument, load_plant_or_exit, fail, warn, specific_energy_or_exit
    Loading and one-line errors.
positive_int, positive_float, bounded_int
    argparse ``type=`` functions that refuse 0, negatives, NaN and inf in one line.
validate_settings, node_parameter_tables
    ``--set TARGET:NAME=VALUE`` against the nodes' declared parameters and ranges.
unit_key, work_problems, simulation_problems, preflight_problems
    The checks ``check`` runs so that ``assess`` and ``run`` do not fail later.
MAX_DWELL_AND_STOP
    Longest dwell + stop of a work cycle the offline model simulates [s].
"""

import argparse
import math
import sys
from pathlib import Path

from pneumo_twin.config import ConfigError, default_config_path, load_plant
from pneumo_twin.errors import excerpt

__all__ = ["add_config_argument", "load_plant_or_exit", "fail", "warn",
           "specific_energy_or_exit", "positive_int", "positive_float", "bounded_int",
           "validate_settings", "node_parameter_tables", "unit_key", "work_problems",
           "simulation_problems", "preflight_problems", "explain_unit_error",
           "explain_simulation_error", "MAX_DWELL_AND_STOP",
           "SPEED_OF_SOUND_LIMIT"]

MAX_DWELL_AND_STOP = 60.0
"""Longest dwell_time + stop_time of a work cycle that ``assess`` simulates [s].

The offline model integrates up to 40 whole cycles to reach the periodic steady state, at about
10 ms of computing and 1 MB of memory per simulated second; the chambers settle well within a
second, so a longer dwell only adds time, not air (assess a shorter one and scale the hours)."""

SPEED_OF_SOUND_LIMIT = 343.0
"""Speed of sound in air at 20 degC [m/s]: no piston driven by air moves faster."""


def add_config_argument(parser):
    """Add the optional positional CONFIG argument (default: the embedded plant)."""
    parser.add_argument("config", nargs="?", metavar="CONFIG",
                        help="plant YAML file (default: the embedded config/plant.yaml)")


def fail(message, code=2):
    """Print ``message`` to stderr as the command's error and exit with ``code``."""
    for line in str(message).splitlines():
        print(f"pneumo-twin: error: {line}", file=sys.stderr)
    raise SystemExit(code)


def warn(message):
    """Print ``message`` to stderr as a warning (one line per line)."""
    for line in str(message).splitlines():
        print(f"pneumo-twin: warning: {line}", file=sys.stderr)


def load_plant_or_exit(path):
    """The validated plant at ``path`` (or the default); exit 2 with one line per problem."""
    try:
        return load_plant(path if path else default_config_path())
    except ConfigError as error:
        fail(error)
    except FileNotFoundError as error:
        fail(error)


# --- argparse types -------------------------------------------------------------------------

def positive_int(text):
    """argparse type: a whole number >= 1 (``--cycles 0`` is refused)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{excerpt(text)}: must be a whole number >= 1") \
            from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}: must be a whole number >= 1")
    return value


def positive_float(text):
    """argparse type: a finite number > 0 (``--grid-spacing 0`` is refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{excerpt(text)}: must be a number > 0") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{excerpt(text)}: must be a finite number > 0")
    return value


def bounded_int(low, high):
    """argparse type factory: a whole number in [low, high] (work a command can finish)."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{excerpt(text)}: must be a whole number in [{low}, {high}]") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value}: must be a whole number in "
                                             f"[{low}, {high}]")
        return value

    parse.__name__ = f"whole number in [{low}, {high}]"
    return parse


# --- node parameters (--set) ----------------------------------------------------------------

_SET_TARGETS = ("actuators", "distribution", "compressor", "controller", "hmi")
_NODE_MODULES = {"actuator": "actuator_node", "distribution": "distribution_node",
                 "compressor": "compressor_node", "controller": "cycle_controller",
                 "machine": "machine_node", "hmi": "hmi_bridge"}
_COMPOSED_UNIT_PARAMS = ("drop_every_n_draw",)   # a unit's own settings of a machine_node
_LAUNCHER_PARAMS = ("config", "machine", "unit", "cycles")  # set by the launcher itself


def node_parameter_tables():
    """``{node kind: the node's declared Param table}`` (imports the node modules: rclpy)."""
    import importlib

    return {kind: importlib.import_module(f"pneumo_twin.nodes.{module}").PARAMS
            for kind, module in _NODE_MODULES.items()}


def _value_problem(param, value):
    """Why ``value`` does not fit ``param`` (its type and declared range), or None."""
    default = param.default
    if isinstance(default, bool):
        return None if isinstance(value, bool) else "true or false"
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            return "a whole number" + (f" in [{param.integers[0]}, {param.integers[1]}]"
                                       if param.integers else "")
        if param.integers and not param.integers[0] <= value <= param.integers[1]:
            return f"in [{param.integers[0]}, {param.integers[1]}]"
        return None
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return "a number" + (f" in {param.range_text()}" if param.floats else "")
        if not math.isfinite(value):
            return "a finite number"
        if param.floats and not param.floats[0] <= value <= param.floats[1]:
            return f"in {param.range_text()}"
        return None
    if isinstance(default, str):
        return None if isinstance(value, str) else "a string"
    return None


def validate_settings(plant, settings, tables=None, layout="nodes"):
    """Problems of ``--set TARGET:NAME=VALUE`` settings, one line each (empty: all valid).

    Parameters
    ----------
    plant : Plant
        The plant whose unit names are targets.
    settings : sequence of (str, str, object)
        ``(target, name, value)`` as parsed from ``--set`` (the value read as YAML).
    tables : dict, optional
        ``{kind: Param table}``; default :func:`node_parameter_tables`.
    layout : {"nodes", "composed"}
        In the ``composed`` layout the actuators', distribution's and controller's settings
        are the machine node's, and a unit's own are ``drop_every_n_draw``.

    Returns
    -------
    list of str
        E.g. ``--set unit_a:nosuch=1: actuator_node has no parameter 'nosuch' (it has: ...)``.
    """
    tables = node_parameter_tables() if tables is None else tables
    units = [unit.name for _, unit in plant.units()]
    problems = []
    for target, name, value in settings:
        if target in units or target == "actuators":
            kind = "actuator"
        elif target in _SET_TARGETS:
            kind = target
        else:
            kind = None
        if kind is not None and layout == "composed" and kind not in ("compressor", "hmi"):
            if target in units:
                params = {p.name: p for p in tables["actuator"]
                          if p.name in _COMPOSED_UNIT_PARAMS}
                if name not in params:
                    problems.append(f"--set {target}:{name}: a unit of a machine_node has no "
                                    f"parameter {name!r} of its own (it has: "
                                    f"{', '.join(params)}; set the machine's with "
                                    "actuators:NAME=VALUE)")
                    continue
                reason = _value_problem(params[name], value)
                if reason:
                    problems.append(f"--set {target}:{name}={excerpt(value)}: must be {reason}")
                continue
            kind = "machine"
        if kind is None:
            problems.append(f"--set {target}:{name}: no node {target!r}; TARGET is a unit name "
                            f"({', '.join(units)}), actuators, distribution, compressor or "
                            "controller")
            continue
        params = {p.name: p for p in tables[kind]}
        node = _NODE_MODULES[kind]
        if name in _LAUNCHER_PARAMS:
            problems.append(f"--set {target}:{name}: {name} is set by the launcher; choose it "
                            "with the command's own arguments")
        elif name not in params:
            known = ", ".join(p for p in params if p not in _LAUNCHER_PARAMS)
            problems.append(f"--set {target}:{name}: {node} has no parameter {name!r} "
                            f"(it has: {known})")
        else:
            reason = _value_problem(params[name], value)
            if reason:
                problems.append(f"--set {target}:{name}={excerpt(value)}: must be {reason}")
    return problems


# --- pre-flight -----------------------------------------------------------------------------

def unit_key(plant, machine, unit):
    """The key path of a unit in the configuration, ``plant.machines[i].units[j]``."""
    i = next(k for k, m in enumerate(plant.machines) if m.name == machine.name)
    j = next(k for k, u in enumerate(machine.units) if u.name == unit.name)
    return f"plant.machines[{i}].units[{j}]"


def work_problems(plant, source):
    """Work cycles the offline model cannot finish in bounded time and memory (one line each)."""
    problems = []
    for machine, unit in plant.units():
        cycle = unit.work_cycle
        if cycle.dwell_time + cycle.stop_time > MAX_DWELL_AND_STOP:
            problems.append(
                f"{source}: {unit_key(plant, machine, unit)}.work_cycle.dwell_time = "
                f"{cycle.dwell_time:g}: must be <= {MAX_DWELL_AND_STOP - cycle.stop_time:g} s "
                f"(dwell + stop <= {MAX_DWELL_AND_STOP:g} s): the offline model simulates up to "
                f"40 whole cycles; the chambers settle within a second, so a longer dwell adds "
                "time, not air")
    return problems


def simulation_problems(plant, source, progress=None):
    """Units whose work cycle cannot be simulated, or gives impossible motion (one line each).

    Resolves every velocity target (the orifice search ``assess`` and the actuator nodes
    run) and simulates each unit's periodic cycle at the machine's p_s once; a target out of
    reach, a stall, or a piston faster than sound is reported with the unit's key path.
    """
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.models.throttle_target import resolve_unit
    from pneumo_twin.models.work_cycle import simulate_work_cycle

    problems = []
    units = plant.units()
    for index, (machine, unit) in enumerate(units):
        key = unit_key(plant, machine, unit)
        if progress:
            progress(index, len(units), f"{machine.name}/{unit.name}")
        try:
            resolved = resolve_unit(unit, plant.ambient, supply_pressure=machine.supply_pressure,
                                    supply_temperature=machine.supply_temperature)
            cycle = simulate_work_cycle(resolved, plant.ambient,
                                        supply_pressure=machine.supply_pressure,
                                        supply_temperature=machine.supply_temperature,
                                        output_interval=None)
        except DomainError as error:
            problems.append(f"{source}: {explain_unit_error(key, unit, machine, error)}")
            continue
        except SimulationError as error:
            problems.append(f"{source}: {key} ({unit.name}): "
                            f"{explain_simulation_error(unit, error)}")
            continue
        fastest = max(cycle.max_forward_velocity, cycle.max_backward_velocity)
        if not (math.isfinite(fastest) and fastest < SPEED_OF_SOUND_LIMIT):
            problems.append(
                f"{source}: {key}.load.moving_mass = {unit.load.moving_mass:g}: must be a real "
                f"load: the simulated piston reaches {fastest:.4g} m/s, faster than sound "
                f"({SPEED_OF_SOUND_LIMIT:g} m/s), which no air-driven piston can")
    if progress:
        progress(len(units), len(units), "done")
    return problems


def explain_simulation_error(unit, error):
    """A SimulationError of a unit, with its name and, for a stiff model, the smallest volume."""
    text = str(error).replace("actuation unit ''", f"actuation unit {unit.name!r}")
    if "underflow" in text:
        volumes = {"cylinder.dead_volume_alpha": unit.cylinder.dead_volume_alpha,
                   "cylinder.dead_volume_beta": unit.cylinder.dead_volume_beta,
                   "pipe_alpha": unit.pipe_alpha.volume, "pipe_beta": unit.pipe_beta.volume}
        if unit.supply_pipe is not None:
            volumes["supply_pipe"] = unit.supply_pipe.volume
        smallest = min(volumes, key=volumes.get)
        text += (f"; the smallest volume of the unit is {smallest} = {volumes[smallest]:.3g} "
                 "m^3: a volume far below a real component's makes the model too stiff to "
                 "integrate")
    return text


def explain_unit_error(key, unit, machine, error):
    """A DomainError of a unit's target search or simulation, in the configuration's terms."""
    if error.parameter == "max_velocity":
        side = "forward" if "orifice beta" in error.constraint else "backward"
        field = f"{side}_velocity_target"
        constraint = error.constraint.split(" for unit")[0]
        try:
            low, high = (float(x) for x in constraint.removeprefix("in [").split("]")[0]
                         .split(", "))
        except ValueError:
            low = high = math.nan
        target = float(error.value)
        where = f"at p_s = {machine.supply_pressure:g} Pa abs"
        if math.isclose(high, target * 1e-3, rel_tol=1e-6):
            return (f"{key}.work_cycle.{field} = {target:g}: cannot be met: unit "
                    f"{unit.name!r} stalls at every throttle setting (the piston reaches no "
                    f"end-stop within 30 s {where}); check the load, the friction and the "
                    "valve conductances")
        if high < target:
            return (f"{key}.work_cycle.{field} = {target:g}: must be <= {high:.4g} m/s: unit "
                    f"{unit.name!r} reaches at most that {where} with its throttle fully open "
                    "(the directional valve, the bore and the supply limit it)")
        if low > target:
            return (f"{key}.work_cycle.{field} = {target:g}: must be >= {low:.4g} m/s: unit "
                    f"{unit.name!r} moves at least that fast {where} with its throttle at the "
                    "narrowest setting searched")
        return (f"{key}.work_cycle.{field} = {target:g}: must be {constraint} m/s, what "
                f"unit {unit.name!r} reaches {where} with its throttle fully closed to fully "
                "open")
    return f"{key} ({unit.name}): {error}"


def preflight_problems(plant, path, *, simulate=True, work=True, progress=None):
    """Everything ``assess`` and ``run`` need beyond the loader's checks (one line each).

    The compressor's e_m at p_d (its tank-filling record read and analysed, p_d inside the
    record's range, e_m physically possible), with ``work`` the work bound of each cycle
    (offline model; the live twin needs none), and with ``simulate`` each unit's target search
    and periodic cycle.
    """
    from pneumo_twin.errors import DomainError
    from pneumo_twin.models.measured import plant_specific_energy
    from pneumo_twin.records import RecordError

    problems = []
    try:
        plant_specific_energy(plant, Path(path).parent)
    except (RecordError, DomainError) as error:
        problems.append(f"{path}: plant.compressor.specific_power: {error}")
    unbounded = work_problems(plant, path) if work else []
    problems.extend(unbounded)
    if simulate and not unbounded:
        problems.extend(simulation_problems(plant, path, progress=progress))
    return problems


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
