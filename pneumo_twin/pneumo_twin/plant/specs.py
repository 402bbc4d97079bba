"""What a plant is made of, as nodes to start: ``NodeSpec``, ``plant_specs``, ``parse_settings``.

``--set TARGET:NAME=VALUE`` sets a node parameter: TARGET is a unit name (its actuator),
``actuators``, ``distribution``, ``compressor`` or ``controller``; VALUE is parsed as YAML
(``3``, ``0.05``, ``true``, ``text``).

Offers: NodeSpec, plant_specs, parse_settings, ros_value.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["NodeSpec", "plant_specs", "parse_settings", "ros_value"]


@dataclass
class NodeSpec:
    """One node of the plant: executable, node name and parameter overrides."""

    kind: str                      # actuator, distribution, compressor, controller
    executable: str
    name: str
    params: dict = field(default_factory=dict)
    machine: str = ""
    unit: str = ""


def plant_specs(plant, config_path, *, cycles=0, settings=(), supply_model=None,
                grid_spacing=None):
    """The ``NodeSpec`` s of a plant (configuration order).

    Parameters
    ----------
    plant : Plant
    config_path : str
        Path given to every node's ``config`` parameter.
    cycles : int
        ``cycles`` of every cycle controller (0 = forever).
    settings : sequence of (target, name, value)
        Extra parameters (see the module docstring).
    supply_model, grid_spacing : optional
        Distribution overrides.
    """
    specs = []
    for machine in plant.machines:
        base = {"config": str(config_path), "machine": machine.name}
        dist = dict(base)
        if supply_model:
            dist["supply_model"] = supply_model
        if grid_spacing:
            dist["grid_spacing"] = float(grid_spacing)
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
    for target, name, value in settings:
        matched = [s for s in specs if target == s.unit or target == s.kind
                   or (target == "actuators" and s.kind == "actuator")]
        if not matched:
            raise ValueError(f"--set {target}:{name}: no node {target!r} (a unit name, "
                             f"actuators, distribution, compressor or controller)")
        for spec in matched:
            spec.params[name] = value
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
    """``TARGET:NAME=VALUE`` strings -> ``[(target, name, value)]``; ValueError if malformed."""
    import yaml

    settings = []
    for item in items:
        target, sep, rest = item.partition(":")
        name, eq, text = rest.partition("=")
        if not (sep and eq and target and name):
            raise ValueError(f"--set {item!r}: must be TARGET:NAME=VALUE")
        value = yaml.safe_load(text)
        settings.append((target, name, value if value is not None else ""))
    return settings
