"""What a plant is made of, as nodes to start: ``NodeSpec``, ``plant_specs``, ``parse_settings``.

``--set TARGET:NAME=VALUE`` sets a node parameter: TARGET is a unit name (its actuator),
``actuators``, ``distribution``, ``compressor`` or ``controller`` (in the ``composed`` layout the
last but one and the units' own settings go to the machine node); VALUE is parsed as YAML
(``3``, ``0.05``, ``true``, ``text``). A name the node does not declare is refused.

Offers: NodeSpec, plant_specs, parse_settings, ros_value, LAYOUTS.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["NodeSpec", "plant_specs", "parse_settings", "ros_value", "LAYOUTS"]


LAYOUTS = ("composed", "nodes")
"""``composed``: one ``machine_node`` per machine (its units, its distribution and the
controller stand-in in one process, stepped by one timer, coupled as offline) and the
compressor; ``nodes``: one node per unit, distribution and controller (each a process with
``--processes``), the units holding their supply pressure through the supply filter."""


@dataclass
class NodeSpec:
    """One node (or composed machine) of the plant: executable, node name, parameters."""

    kind: str                      # machine, actuator, distribution, compressor, controller
    executable: str
    name: str
    params: dict = field(default_factory=dict)
    machine: str = ""
    unit: str = ""


def plant_specs(plant, config_path, *, cycles=0, settings=(), supply_model=None,
                grid_spacing=None, layout="composed", hmi_port=None):
    """The ``NodeSpec`` s of a plant (configuration order).

    Parameters
    ----------
    plant : Plant
    config_path : str
        Path given to every node's ``config`` parameter.
    cycles : int
        ``cycles`` of every cycle controller or machine's stand-in (0 = forever).
    settings : sequence of (target, name, value)
        Extra parameters (see the module docstring). In the ``composed`` layout a unit target
        sets ``<unit>.<name>`` of its machine node, ``actuators``, ``distribution`` and
        ``controller`` the machine nodes' parameters.
    supply_model, grid_spacing : optional
        Supply overrides.
    layout : {"composed", "nodes"}
        See ``LAYOUTS``.
    hmi_port : int, optional
        Add the ``hmi_bridge`` (Foxglove WebSocket on this port, dashboard on its
        ``http_port``).

    Raises
    ------
    ValueError
        For a setting whose target is no node of the plant, in one line (the names and values
        are checked before, by ``commands.common.validate_settings``).
    """
    if layout not in LAYOUTS:
        raise ValueError(f"layout {layout!r}: must be one of {', '.join(LAYOUTS)}")
    specs = []
    for machine in plant.machines:
        base = {"config": str(config_path), "machine": machine.name}
        dist = dict(base)
        if supply_model:
            dist["supply_model"] = supply_model
        if grid_spacing:
            dist["grid_spacing"] = float(grid_spacing)
        if layout == "composed":
            specs.append(NodeSpec("machine", "machine_node", f"{machine.name}_distribution",
                                  dict(dist, cycles=int(cycles)), machine.name))
            continue
        specs.append(NodeSpec("distribution", "distribution_node",
                              f"{machine.name}_distribution", dist, machine.name))
        for unit in machine.units:
            specs.append(NodeSpec("actuator", "actuator_node",
                                  f"{machine.name}_{unit.name}_actuator",
                                  dict(base, unit=unit.name), machine.name, unit.name))
        specs.append(NodeSpec("controller", "cycle_controller",
                              f"{machine.name}_cycle_controller",
                              dict(base, cycles=int(cycles)), machine.name))
    specs.append(NodeSpec("compressor", "compressor_node", "plant_compressor",
                          {"config": str(config_path)}))
    if hmi_port is not None:
        specs.append(NodeSpec("hmi", "hmi_bridge", "plant_hmi_bridge", {"port": int(hmi_port)}))
    units = {unit.name: machine.name for machine, unit in plant.units()}
    for target, name, value in settings:
        key = name
        if layout == "composed" and target in units:
            matched = [s for s in specs if s.kind == "machine" and s.machine == units[target]]
            key = f"{target}.{name}"
        else:
            kinds = {"actuators": "actuator", "distribution": "distribution",
                     "controller": "controller", "compressor": "compressor", "hmi": "hmi"}
            kind = kinds.get(target)
            if layout == "composed" and kind in ("actuator", "distribution", "controller"):
                kind = "machine"
            matched = [s for s in specs if (kind is not None and s.kind == kind)
                       or (layout == "nodes" and target == s.unit)]
        if not matched:
            raise ValueError(f"--set {target}:{name}: no node {target!r} (a unit name, "
                             f"actuators, distribution, compressor or controller)")
        for spec in matched:
            spec.params[key] = value
    return specs


def ros_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(ros_value(v) for v in value) + "]"
    return str(value)


def parse_settings(items):
    """``TARGET:NAME=VALUE`` strings -> ``[(target, name, value)]``; ValueError if malformed.

    VALUE is read by the configuration's strict YAML reader (``config.parse_yaml``: no
    ambiguous numbers such as ``1_000``).
    """
    from pneumo_twin.config import parse_yaml
    from pneumo_twin.errors import ConfigError

    settings = []
    for item in items:
        target, sep, rest = item.partition(":")
        name, eq, text = rest.partition("=")
        if not (sep and eq and target and name):
            raise ValueError(f"--set {item!r}: must be TARGET:NAME=VALUE")
        try:
            value = parse_yaml(text, f"--set {item}")
        except ConfigError as error:
            raise ValueError(str(error).splitlines()[0]) from None
        settings.append((target, name, value if value is not None else ""))
    return settings
