"""The parameters of the twin's nodes: specs, declaration, range checks and the plant section.

Offers:

- ``Param``: one ROS parameter (name, default, description with unit and range, read-only),
  declared with a ``ParameterDescriptor`` by ``declare_params``; ``params_help`` renders a
  table of them for ``--help``.
- ``PLANT_PARAMS``, ``load_plant_selection``, ``PlantSelection``: the ``config`` /
  ``machine`` / ``unit`` parameters and the plant section they select (one-line
  ``ConfigError`` otherwise).
- ``DIAGNOSTICS_PERIOD_PARAM``, ``LAG_LIMIT_PARAM``, ``RELATIVE_TOLERANCE_PARAM``,
  ``INJECT_DELAY_PARAM``: the parameters several nodes declare alike.
- ``range_check_callback``: an ``add_on_set_parameters_callback`` that refuses read-only and
  out-of-range values with a reason.
- ``NodeStartError``: a node cannot start (bad parameters or configuration; one line).
"""

from __future__ import annotations

import math
from dataclasses import dataclass



__all__ = ["NodeStartError", "Param", "PLANT_PARAMS", "DIAGNOSTICS_PERIOD_PARAM",
           "LAG_LIMIT_PARAM", "RELATIVE_TOLERANCE_PARAM", "INJECT_DELAY_PARAM", "declare_params",
           "params_help", "range_check_callback", "PlantSelection", "load_plant_selection"]


class NodeStartError(ValueError):
    """A node cannot start: bad parameters or configuration (one line, no traceback)."""


@dataclass(frozen=True)
class Param:
    """One ROS parameter of a node.

    ``floats`` / ``integers`` give the allowed closed range; ``read_only`` marks a structural
    value (fixed for the life of the node).
    """

    name: str
    default: object
    description: str
    floats: tuple | None = None
    integers: tuple | None = None
    read_only: bool = True

    def descriptor(self):
        """The ``rcl_interfaces/ParameterDescriptor``."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        descriptor = ParameterDescriptor(description=self.description,
                                         read_only=self.read_only)
        if self.floats is not None:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.floats[0]), to_value=float(self.floats[1]), step=0.0)]
        if self.integers is not None:
            descriptor.integer_range = [IntegerRange(
                from_value=int(self.integers[0]), to_value=int(self.integers[1]), step=1)]
        return descriptor

    def range_text(self):
        if self.floats is not None:
            return f"[{self.floats[0]:g}, {self.floats[1]:g}]"
        if self.integers is not None:
            return f"[{self.integers[0]}, {self.integers[1]}]"
        return ""


PLANT_PARAMS = (
    Param("config", "", "plant YAML file [path]; empty: the embedded default plant "
                        "(config/plant.yaml)"),
    Param("machine", "", "machine name in the plant; empty: the plant's first machine"),
)


DIAGNOSTICS_PERIOD_PARAM = Param("diagnostics_period", 1.0,
                                 "period of the /diagnostics status [s]", floats=(0.1, 60.0),
                                 read_only=False)
"""The ``/diagnostics`` period of every node."""


LAG_LIMIT_PARAM = Param("lag_limit", 5e-3, "lag or tick delay above which a tick is an "
                        "overrun [s]", floats=(1e-4, 1.0), read_only=False)
"""The overrun limit of a node with a real-time tick (``TickStats``)."""


RELATIVE_TOLERANCE_PARAM = Param("relative_tolerance", 1e-5,
                                 "integrator local error tolerance [-]", floats=(1e-9, 1e-2))
"""The unit models' integrator tolerance (actuator and machine nodes)."""


INJECT_DELAY_PARAM = Param("inject_delay", 0.0, "TESTING: busy-wait this long in every tick "
                           "[s] (provokes overruns)", floats=(0.0, 1.0), read_only=False)
"""A test's way to make a real-time tick overrun."""


def declare_params(node, params):
    """Declare ``params`` on ``node``; return ``{name: value}``.

    Raises
    ------
    NodeStartError
        For a value out of range or of the wrong type (the message names the parameter).
    """
    from rclpy.exceptions import (InvalidParameterTypeException,
                                  InvalidParameterValueException, ParameterException)

    values = {}
    for param in params:
        try:
            node.declare_parameter(param.name, param.default, param.descriptor())
        except InvalidParameterValueException:
            given = _override_value(node, param.name)
            raise NodeStartError(f"parameter {param.name} = {given!r}: must be in "
                                 f"{param.range_text()} ({param.description})") from None
        except InvalidParameterTypeException:
            raise NodeStartError(f"parameter {param.name}: must be of type "
                                 f"{type(param.default).__name__} ({param.description})") \
                from None
        except ParameterException as error:
            raise NodeStartError(f"parameter {param.name}: {error}") from None
        values[param.name] = node.get_parameter(param.name).value
    return values


def _override_value(node, name):
    override = getattr(node, "_parameter_overrides", {}).get(name)
    return override.value if override is not None else "?"


def params_help(params):
    """Text table of ``params`` for ``--help``."""
    lines = ["ROS parameters (--ros-args -p NAME:=VALUE, or --params-file FILE):"]
    for param in params:
        kind = type(param.default).__name__
        access = "read-only" if param.read_only else "settable at run time"
        default = param.default if param.default != "" else '""'
        lines.append(f"  {param.name} ({kind}, default {default}, {access}"
                     f"{', range ' + param.range_text() if param.range_text() else ''})")
        lines.append(f"      {param.description}")
    return "\n".join(lines)


def range_check_callback(params, extra_check=None):
    """An ``on_set_parameters`` callback refusing read-only or out-of-range values with a reason.

    ``extra_check(parameter) -> str | None`` may refuse more (the reason) for a parameter.
    """
    from rcl_interfaces.msg import SetParametersResult

    table = {param.name: param for param in params}

    def callback(parameters):
        for parameter in parameters:
            spec = table.get(parameter.name)
            if spec is None:
                continue
            value = parameter.value
            if spec.read_only:
                return SetParametersResult(successful=False,
                                           reason=f"{parameter.name} is read-only")
            bounds = spec.floats or spec.integers
            if bounds is not None:
                if isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not math.isfinite(value):
                    return SetParametersResult(successful=False, reason=(
                        f"{parameter.name} = {value!r}: must be a number in "
                        f"{spec.range_text()}"))
                if not bounds[0] <= value <= bounds[1]:
                    return SetParametersResult(successful=False, reason=(
                        f"{parameter.name} = {value!r}: must be in {spec.range_text()} "
                        f"({spec.description})"))
            if extra_check is not None:
                reason = extra_check(parameter)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    return callback


@dataclass(frozen=True)
class PlantSelection:
    """The plant section a node serves."""

    plant: object
    machine: object
    unit: object
    config_path: str
    config_dir: str


def load_plant_selection(config, machine_name="", unit_name=None):
    """Load the plant and select a machine (and unit).

    Parameters
    ----------
    config : str
        Plant YAML path; empty for the embedded default plant.
    machine_name : str
        Machine name; empty for the first machine.
    unit_name : str, optional
        Unit name (None: no unit selected; empty: refused, a unit must be named).

    Raises
    ------
    ConfigError
        The loader's problems, or an unknown machine or unit (one line each).
    """
    from pathlib import Path

    from pneumo_twin.config import ConfigError, default_config_path, load_plant

    try:
        path = Path(config) if config else default_config_path()
    except FileNotFoundError as error:
        raise ConfigError([str(error)]) from None
    plant = load_plant(path)
    machines = {machine.name: machine for machine in plant.machines}
    if machine_name:
        if machine_name not in machines:
            raise ConfigError([f"{path}: no machine named {machine_name!r}; the plant has: "
                               f"{', '.join(machines)}"])
        machine = machines[machine_name]
    else:
        machine = plant.machines[0]
    unit = None
    if unit_name is not None:
        units = {unit.name: unit for unit in machine.units}
        if unit_name not in units:
            what = f"no actuation unit named {unit_name!r}" if unit_name \
                else "parameter unit is required"
            raise ConfigError([f"{path}: {what}; machine {machine.name} has: "
                               f"{', '.join(units)}"])
        unit = units[unit_name]
    return PlantSelection(plant, machine, unit, str(path), str(path.resolve().parent))
