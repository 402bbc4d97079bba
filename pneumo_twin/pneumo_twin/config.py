"""Plant configuration: one YAML schema, one loader for every node and command.

The schema is the tree of parameter sets in :mod:`pneumo_twin.models.parameters`: a YAML
mapping per dataclass, a YAML list per tuple, keys named as the fields. Numbers are SI (pressures
absolute [Pa]); a value may also be written as a string with a unit, ``"25 mm"``, ``"6 bar(g)"``
(gauge, converted with the standard atmosphere 101325 Pa), ``"9.6 L"``.

Offers: load_plant, load_plant_text, plant_from_mapping, default_config_path, unit_by_name,
ConfigError.

Every problem is reported (not just the first) as one line
``FILE: KEY.PATH = VALUE: must be CONSTRAINT``.
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from pathlib import Path

import yaml

from pneumo_twin.errors import ConfigError, DomainError
from pneumo_twin.models.parameters import Plant, value_problem

__all__ = ["load_plant", "load_plant_text", "plant_from_mapping", "default_config_path",
           "unit_by_name", "ConfigError"]

STANDARD_ATMOSPHERE = 101325.0  # [Pa], reference for gauge values written as "bar(g)"

# Unit written in a value -> (SI unit of the field it may fill, factor, offset).
_UNITS = {
    "m": ("m", 1.0, 0.0), "cm": ("m", 1e-2, 0.0), "mm": ("m", 1e-3, 0.0),
    "Pa": ("Pa", 1.0, 0.0), "kPa": ("Pa", 1e3, 0.0), "MPa": ("Pa", 1e6, 0.0),
    "bar": ("Pa", 1e5, 0.0), "bar(a)": ("Pa", 1e5, 0.0),
    "bar(g)": ("Pa", 1e5, STANDARD_ATMOSPHERE), "barg": ("Pa", 1e5, STANDARD_ATMOSPHERE),
    "m^3": ("m^3", 1.0, 0.0), "L": ("m^3", 1e-3, 0.0), "cm^3": ("m^3", 1e-6, 0.0),
    "kg": ("kg", 1.0, 0.0), "g": ("kg", 1e-3, 0.0),
    "s": ("s", 1.0, 0.0), "ms": ("s", 1e-3, 0.0), "min": ("s", 60.0, 0.0),
    "K": ("K", 1.0, 0.0), "degC": ("K", 1.0, 273.15),
    "N": ("N", 1.0, 0.0), "m/s": ("m/s", 1.0, 0.0), "mm/s": ("m/s", 1e-3, 0.0),
    "J/m^3": ("J/m^3", 1.0, 0.0), "kJ/m^3": ("J/m^3", 1e3, 0.0),
    "kWh/m^3": ("J/m^3", 3.6e6, 0.0),
    "%": ("%", 1.0, 0.0), "deg": ("deg", 1.0, 0.0), "h": ("h", 1.0, 0.0),
}
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S+)\s*$")


def default_config_path():
    """Path of the embedded default plant (the paper's test rig) [-]."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "data" / "plant.yaml", here.parents[1] / "config" / "plant.yaml"):
        if candidate.is_file():
            return candidate
    try:
        from ament_index_python.packages import get_package_share_directory
        shared = Path(get_package_share_directory("pneumo_twin")) / "config" / "plant.yaml"
        if shared.is_file():
            return shared
    except (ImportError, LookupError):
        pass
    raise FileNotFoundError("the default config/plant.yaml is not installed")


def load_plant(path):
    """Load and validate a plant YAML file.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file.

    Returns
    -------
    Plant
        The validated parameter tree.

    Raises
    ------
    ConfigError
        With one line per problem (file, key path, bad value, allowed range).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError([f"{path}: cannot read: {error.strerror}"]) from None
    return load_plant_text(text, str(path), base_dir=path.resolve().parent)


def load_plant_text(text, source="<string>", base_dir=None):
    """Validate a plant given as YAML text.

    ``source`` names it in error messages; relative file paths in it (a tank-filling record)
    are resolved against ``base_dir`` (default: the working directory) and must exist.
    """
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(error, "problem", None) or "invalid YAML"
        raise ConfigError([f"{source}: invalid YAML{where}: {problem}"]) from None
    if document is None:
        raise ConfigError([f"{source}: the file is empty; it must hold a 'plant' mapping"])
    if not isinstance(document, dict) or set(document) != {"plant"}:
        found = sorted(document) if isinstance(document, dict) else type(document).__name__
        raise ConfigError([f"{source}: top level = {found}: must be a mapping with the single "
                           f"key 'plant'"])
    return plant_from_mapping(document["plant"], source, "plant", base_dir)


def plant_from_mapping(mapping, source="<mapping>", prefix="plant", base_dir=None):
    """Build a :class:`Plant` from an already parsed mapping, validating every key."""
    problems = []
    plant = _build(Plant, mapping, prefix, problems, Path(base_dir or "."))
    if problems:
        raise ConfigError([f"{source}: {key} = {_show(value)}: must be {constraint}"
                           for key, value, constraint in problems])
    return plant


def unit_by_name(plant, name):
    """The ``(machine, unit)`` whose actuation unit is called ``name``; ConfigError if none."""
    for machine, unit in plant.units():
        if unit.name == name:
            return machine, unit
    names = ", ".join(unit.name for _, unit in plant.units())
    raise ConfigError([f"no actuation unit named {name!r}; the plant has: {names}"])


def _show(value):
    if isinstance(value, float):
        return f"{value:g}"
    return repr(value) if isinstance(value, str) else str(value)


def _parse_quantity(value, si_unit):
    """A number, or a ``"<number> <unit>"`` string converted to ``si_unit``; else a reason."""
    if isinstance(value, bool):
        return None, "a number"
    if isinstance(value, (int, float)):
        return float(value), None
    if isinstance(value, str):
        try:
            return float(value), None
        except ValueError:
            pass
        match = _QUANTITY.match(value)
        if match and match.group(2) in _UNITS:
            target, factor, offset = _UNITS[match.group(2)]
            if target == si_unit:
                return float(match.group(1)) * factor + offset, None
            return None, f"a quantity in {si_unit}, not {match.group(2)}"
    return None, f"a number in {si_unit}"


def _field_kind(annotation):
    """(base type, optional?) of a field annotation such as ``float | None``."""
    optional = False
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        optional = len(args) < len(typing.get_args(annotation))
        annotation = args[0]
    return annotation, optional


def _build(cls, mapping, path, problems, base_dir):
    """Construct ``cls`` from ``mapping``, appending ``(key, value, constraint)`` problems."""
    if not isinstance(mapping, dict):
        problems.append((path, mapping, f"a mapping of {cls.__name__} fields"))
        return None
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in mapping:
        if key not in fields:
            allowed = ", ".join(fields)
            problems.append((f"{path}.{key}", mapping[key], f"a known key (unknown key; "
                                                            f"allowed: {allowed})"))
    kwargs = {}
    start = len(problems)
    for name, f in fields.items():
        key = f"{path}.{name}"
        if name not in mapping:
            required = (f.default is dataclasses.MISSING
                        and f.default_factory is dataclasses.MISSING)
            if required:
                problems.append((key, "<missing>", "given (required key)"))
            continue
        value = _convert(hints[name], f, mapping[name], key, problems, base_dir)
        if value is not None or mapping[name] is None:
            kwargs[name] = value
    if len(problems) > start:
        return None
    try:
        return cls(**kwargs)
    except DomainError as error:
        problems.append((f"{path}.{error.parameter}", error.value, error.constraint))
        return None


def _convert(annotation, f, value, key, problems, base_dir):
    base, optional = _field_kind(annotation)
    if value is None:
        if not optional:
            problems.append((key, None, "given (null is not allowed here)"))
        return None
    if dataclasses.is_dataclass(base):
        return _build(base, value, key, problems, base_dir)
    if typing.get_origin(base) is tuple:
        item_type = typing.get_args(base)[0]
        if not isinstance(value, list):
            problems.append((key, value, f"a list of {item_type.__name__}"))
            return None
        items = [_build(item_type, item, f"{key}[{i}]", problems, base_dir)
                 for i, item in enumerate(value)]
        return tuple(items) if all(item is not None for item in items) else None
    if base is float:
        number, reason = _parse_quantity(value, f.metadata.get("unit", "-"))
        if reason is None:
            reason = value_problem(number, f.metadata)
        if reason is not None:
            problems.append((key, value, reason))
            return None
        return number
    if base is int:
        if isinstance(value, bool) or not isinstance(value, int):
            problems.append((key, value, "a whole number"))
            return None
        reason = value_problem(value, f.metadata)
        if reason is not None:
            problems.append((key, value, reason))
            return None
        return value
    if base is str:
        if not isinstance(value, str):
            problems.append((key, value, "a string"))
            return None
        if "choices" in f.metadata and value not in f.metadata["choices"]:
            problems.append((key, value, "one of " + ", ".join(f.metadata["choices"])))
            return None
        if f.metadata.get("path"):
            resolved = (base_dir / value).resolve()
            if not resolved.is_file():
                problems.append((key, value, f"an existing file (not found: {resolved})"))
                return None
            return str(resolved)
        return value
    raise TypeError(f"unsupported field type {annotation!r} for {key}")
