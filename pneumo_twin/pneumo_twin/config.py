"""Plant configuration: one YAML schema, one loader for every node and command.

The schema is the tree of parameter sets in :mod:`pneumo_twin.models.parameters`: a YAML
mapping per dataclass, a YAML list per tuple, keys named as the fields. Numbers are SI (pressures
absolute [Pa]); a value may also be written as a string with a unit, ``"25 mm"``, ``"6 bar(g)"``
(gauge, converted with the standard atmosphere 101325 Pa), ``"6 bar(a)"``, ``"9.6 L"``. A
pressure in bar must say absolute or gauge; a pressure difference (a cracking pressure, a
proportional band) is written ``"0.2 bar"``.

Offers: load_plant, load_plant_text, plant_from_mapping, default_config_path, unit_by_name,
parse_yaml, ConfigError, MAX_DEPTH, MAX_CONFIG_BYTES.

Every problem is reported (not just the first) as one line
``FILE: KEY.PATH = VALUE: must be CONSTRAINT``, the value shown as a bounded excerpt
(:func:`pneumo_twin.errors.excerpt`). The YAML reader refuses what it would otherwise read
silently in a surprising way, each with its line and column: a key given twice in one mapping
(YAML keeps the last), numbers with underscores (``0_7_5`` is 75 to YAML 1.1), leading zeros
(``010`` is octal 8) or colons (``1:30`` is 90), integers of more than 4300 digits, and nesting
deeper than :data:`MAX_DEPTH`.
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from pathlib import Path

import yaml

from pneumo_twin.errors import ConfigError, DomainError, TextFileError, excerpt, read_text_file
from pneumo_twin.models.parameters import Plant, value_problem

__all__ = ["load_plant", "load_plant_text", "plant_from_mapping", "default_config_path",
           "unit_by_name", "parse_yaml", "ConfigError", "MAX_DEPTH", "MAX_CONFIG_BYTES"]

STANDARD_ATMOSPHERE = 101325.0  # [Pa], reference for gauge values written as "bar(g)"

MAX_DEPTH = 40
"""Deepest nesting of YAML collections accepted (the schema needs 8) [-]."""

MAX_CONFIG_BYTES = 16 * 1024 * 1024
"""Largest configuration file read [B]."""

# Unit written in a value -> (SI unit of the field it may fill, factor, offset, reference).
# reference: "absolute" or "gauge" for a pressure that says which, "unstated" for bar alone
# (refused for an absolute pressure, the only reading for a pressure difference).
_UNITS = {
    "m": ("m", 1.0, 0.0, None), "cm": ("m", 1e-2, 0.0, None), "mm": ("m", 1e-3, 0.0, None),
    "Pa": ("Pa", 1.0, 0.0, None), "kPa": ("Pa", 1e3, 0.0, None),
    "MPa": ("Pa", 1e6, 0.0, None),
    "bar": ("Pa", 1e5, 0.0, "unstated"), "bar(a)": ("Pa", 1e5, 0.0, "absolute"),
    "bara": ("Pa", 1e5, 0.0, "absolute"),
    "bar(g)": ("Pa", 1e5, STANDARD_ATMOSPHERE, "gauge"),
    "barg": ("Pa", 1e5, STANDARD_ATMOSPHERE, "gauge"),
    "m^3": ("m^3", 1.0, 0.0, None), "L": ("m^3", 1e-3, 0.0, None),
    "cm^3": ("m^3", 1e-6, 0.0, None),
    "kg": ("kg", 1.0, 0.0, None), "g": ("kg", 1e-3, 0.0, None),
    "s": ("s", 1.0, 0.0, None), "ms": ("s", 1e-3, 0.0, None), "min": ("s", 60.0, 0.0, None),
    "K": ("K", 1.0, 0.0, None), "degC": ("K", 1.0, 273.15, None),
    "N": ("N", 1.0, 0.0, None), "m/s": ("m/s", 1.0, 0.0, None),
    "mm/s": ("m/s", 1e-3, 0.0, None),
    "J/m^3": ("J/m^3", 1.0, 0.0, None), "kJ/m^3": ("J/m^3", 1e3, 0.0, None),
    "kWh/m^3": ("J/m^3", 3.6e6, 0.0, None),
    "%": ("%", 1.0, 0.0, None), "deg": ("deg", 1.0, 0.0, None), "h": ("h", 1.0, 0.0, None),
}
_NUMBER = r"[-+]?(?:(?:0|[1-9][0-9]*)(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_PLAIN_NUMBER = re.compile(rf"^\s*{_NUMBER}\s*$")
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*(\S+)\s*$")
_DECIMAL_INT = re.compile(r"^[-+]?(?:0|[1-9][0-9]*)$")
_MAX_INT_DIGITS = 4300  # Python's int <-> str limit


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses duplicate keys, ambiguous numbers and deep nesting."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"nesting deeper than {MAX_DEPTH} levels (the plant schema "
                                "needs about 8)", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag.endswith(":merge"):
                    continue
                key = (key_node.tag, key_node.value)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"key {excerpt(key_node.value)} is given twice in one "
                                    f"mapping (first on line {seen[key].line + 1}); YAML would "
                                    "keep the last silently", key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):
        text = str(node.value)
        digits = text.lstrip("+-")
        if len(digits) > _MAX_INT_DIGITS:
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of {len(digits)} digits (more than {_MAX_INT_DIGITS})",
                node.start_mark)
        if not _DECIMAL_INT.match(text):
            raise yaml.constructor.ConstructorError(
                None, None, f"{excerpt(text)} is an ambiguous number (YAML 1.1 reads "
                            "underscores, leading zeros as octal, 0x, 0b and colons as base "
                            "60): write it as a plain decimal number", node.start_mark)
        return int(text)

    def construct_yaml_float(self, node):
        text = str(node.value)
        if "_" in text or ":" in text:
            raise yaml.constructor.ConstructorError(
                None, None, f"{excerpt(text)} is an ambiguous number (YAML 1.1 drops "
                            "underscores and reads colons as base 60): write it as a plain "
                            "decimal number", node.start_mark)
        return super().construct_yaml_float(node)


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _StrictLoader.construct_yaml_int)
_StrictLoader.add_constructor("tag:yaml.org,2002:float", _StrictLoader.construct_yaml_float)


def parse_yaml(text, source="<string>"):
    """The document of a YAML text, read strictly; ConfigError (one line) if it is not valid.

    Refused, each with its line and column: invalid YAML, a key given twice in one mapping,
    ambiguous numbers (underscores, leading zeros, ``0x``, colons), integers of more than 4300
    digits, nesting deeper than :data:`MAX_DEPTH`.
    """
    try:
        return yaml.load(text, Loader=_StrictLoader)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(error, "problem", None) or "invalid YAML"
        raise ConfigError([f"{source}: invalid YAML{where}: {' '.join(problem.split())}"]) \
            from None
    except RecursionError:  # a structure the composer's depth bound does not see
        raise ConfigError([f"{source}: invalid YAML: nesting too deep"]) from None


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
        text = read_text_file(path, max_bytes=MAX_CONFIG_BYTES)
    except TextFileError as error:
        raise ConfigError([str(error)]) from None
    return load_plant_text(text, str(path), base_dir=path.resolve().parent)


def load_plant_text(text, source="<string>", base_dir=None):
    """Validate a plant given as YAML text.

    ``source`` names it in error messages; relative file paths in it (a tank-filling record)
    are resolved against ``base_dir`` (default: the working directory) and must exist.
    """
    document = parse_yaml(text, source)
    if document is None:
        raise ConfigError([f"{source}: the file is empty; it must hold a 'plant' mapping"])
    if not isinstance(document, dict) or set(document) != {"plant"}:
        found = (excerpt(sorted(map(str, document))) if isinstance(document, dict)
                 else type(document).__name__)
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
    """A bad value as shown in a problem line: bounded, one line."""
    return excerpt(value)


def _key(path, key):
    """``path.key``, the key shown as an excerpt unless it is a plain name."""
    plain = isinstance(key, str) and key.isidentifier() and key.isascii()
    return f"{path}.{key if plain else excerpt(key, 40)}"


def _parse_quantity(value, si_unit, difference=False):
    """A number, or a ``"<number> <unit>"`` string converted to ``si_unit``; else a reason.

    ``difference``: the field is a pressure difference (no absolute or gauge reference).
    """
    if isinstance(value, bool):
        return None, "a number"
    if isinstance(value, int):
        try:
            return float(value), None
        except OverflowError:
            return None, f"a finite number in {si_unit}"
    if isinstance(value, float):
        return value, None
    if isinstance(value, str):
        if not value.isascii() or "_" in value:
            return None, (f"a plain decimal number in {si_unit} (no underscores or non-ASCII "
                          "digits)")
        if _PLAIN_NUMBER.match(value) or value.strip().lower().lstrip("+-") in (
                "inf", "infinity", "nan"):
            return float(value), None
        match = _QUANTITY.match(value)
        if match and match.group(2) in _UNITS:
            target, factor, offset, reference = _UNITS[match.group(2)]
            if target != si_unit:
                return None, f"a quantity in {si_unit}, not {match.group(2)}"
            if si_unit == "Pa" and difference and reference in ("absolute", "gauge"):
                return None, (f"a pressure difference in Pa or bar, not {match.group(2)} "
                              "(a difference is neither absolute nor gauge)")
            if si_unit == "Pa" and not difference and reference == "unstated":
                number = match.group(1)
                return None, (f"an absolute or gauge pressure: write \"{number} bar(a)\" "
                              f"(absolute) or \"{number} bar(g)\" (gauge)")
            return float(match.group(1)) * factor + offset, None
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
            problems.append((_key(path, key), mapping[key], f"a known key (unknown key; "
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
        number, reason = _parse_quantity(value, f.metadata.get("unit", "-"),
                                         f.metadata.get("difference", False))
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
