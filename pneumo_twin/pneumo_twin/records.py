"""Measurement records as CSV files: one reader (and writer) for every measured route.

A record is a text file of comma-separated values:

* lines starting with ``#`` are comments, skipped wherever they are; a comment of the form
  ``# key: value`` (key without spaces) is also kept as metadata, e.g. ``# tank_volume_m3: 0.7``;
* the first other line is the header: one ``<quantity>_<unit>`` name per column;
* every further non-blank line is one sample, one number per column.

Known quantities, their accepted units (suffix after the quantity name) and the SI unit the
reader converts them to:

=====================  ==========================================  ======================
quantity               column names                                converted to
=====================  ==========================================  ======================
``time``               ``time_s``, ``time_ms``, ``time_min``       s, strictly increasing
``tank_pressure``      ``tank_pressure_Pa``, ``_kPa``, ``_MPa``,   Pa absolute, > 0
                       ``_bar`` (all absolute), ``_bar_g`` (gauge,
                       + 101325 Pa, the standard atmosphere)
``electric_power``     ``electric_power_W``, ``_kW``               W, >= 0
``mass_flow``          ``mass_flow_kg_per_s``, ``_g_per_s``        kg/s (signed)
``cumulative_mass``    ``cumulative_mass_kg``, ``_g``              kg
``valve_command``      ``valve_command`` (no unit)                 - (e.g. 0/1 or 0/24 V)
``cycle_marker``       ``cycle_marker`` (no unit)                  - (rises at a new cycle)
``position``           ``position_m``, ``position_mm``             m
``chamber_pressure_*`` ``chamber_pressure_alpha_bar_g``, ...       Pa absolute, > 0
``supply_pressure``    ``_Pa``, ``_kPa``, ``_MPa``, ``_bar``,      Pa absolute, > 0
                       ``_bar_a`` (absolute); ``_Pa_g``, ``_kPa_g``,
                       ``_MPa_g``, ``_bar_g`` (gauge, + 101325 Pa)
=====================  ==========================================  ======================

Other columns are allowed and ignored. Every problem is a :class:`RecordError` naming the file,
the line (1-based, counting comment and header lines), the data row (1-based) and the column.

Offers: RecordError, Record, QUANTITIES, read_record, read_tank_filling_record,
read_flow_record, write_record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pneumo_twin.physics.constants import STANDARD_AMBIENT_PRESSURE

__all__ = ["RecordError", "Record", "QUANTITIES", "read_record", "read_tank_filling_record",
           "read_flow_record", "write_record"]

# Pressures of an actuation-unit record: absolute (bar, bar_a, Pa, kPa, MPa) or gauge (_g,
# + 101325 Pa here; pneumo_twin.models.unit_record re-references gauge to the plant's p_a).
_UNIT_PRESSURES = {"Pa": (1.0, 0.0), "kPa": (1e3, 0.0), "MPa": (1e6, 0.0), "bar": (1e5, 0.0),
                   "bar_a": (1e5, 0.0), "Pa_g": (1.0, STANDARD_AMBIENT_PRESSURE),
                   "kPa_g": (1e3, STANDARD_AMBIENT_PRESSURE),
                   "MPa_g": (1e6, STANDARD_AMBIENT_PRESSURE),
                   "bar_g": (1e5, STANDARD_AMBIENT_PRESSURE)}

# quantity -> (SI unit, {accepted unit suffix: (factor, offset)}, lower bound, bound inclusive)
QUANTITIES = {
    "time": ("s", {"s": (1.0, 0.0), "ms": (1e-3, 0.0), "min": (60.0, 0.0)}, None, None),
    "tank_pressure": ("Pa", {"Pa": (1.0, 0.0), "kPa": (1e3, 0.0), "MPa": (1e6, 0.0),
                             "bar": (1e5, 0.0),
                             "bar_g": (1e5, STANDARD_AMBIENT_PRESSURE)}, 0.0, False),
    "electric_power": ("W", {"W": (1.0, 0.0), "kW": (1e3, 0.0)}, 0.0, True),
    "mass_flow": ("kg/s", {"kg_per_s": (1.0, 0.0), "g_per_s": (1e-3, 0.0)}, None, None),
    "cumulative_mass": ("kg", {"kg": (1.0, 0.0), "g": (1e-3, 0.0)}, None, None),
    "valve_command": ("-", {"": (1.0, 0.0)}, None, None),
    "cycle_marker": ("-", {"": (1.0, 0.0)}, None, None),
    "position": ("m", {"m": (1.0, 0.0), "mm": (1e-3, 0.0)}, None, None),
    "chamber_pressure_alpha": ("Pa", _UNIT_PRESSURES, 0.0, False),
    "chamber_pressure_beta": ("Pa", _UNIT_PRESSURES, 0.0, False),
    "supply_pressure": ("Pa", _UNIT_PRESSURES, 0.0, False),
}
"""Known record quantities: SI unit, accepted unit suffixes (factor, offset), lower bound."""


class RecordError(ValueError):
    """A bad measurement record.

    Attributes
    ----------
    path : str
        The file.
    line : int or None
        1-based line number in the file (comment and header lines counted).
    row : int or None
        1-based data row (None for the header or the whole file).
    column : str or None
        The column name as written in the header.
    problem : str
        What is wrong and what is needed.
    """

    def __init__(self, path, problem, *, line=None, row=None, column=None):
        self.path, self.line, self.row, self.column, self.problem = (
            str(path), line, row, column, problem)
        where = [self.path]
        if line is not None:
            where.append(f"line {line}" + (f" (data row {row})" if row is not None
                                           else " (header)"))
        if column is not None:
            where.append(f"column '{column}'")
        super().__init__(": ".join([", ".join(where), problem]))


@dataclass(frozen=True)
class Record:
    """A validated record: SI columns by quantity, plus where each sample came from.

    Attributes
    ----------
    path : str
        The file.
    columns : dict of str to numpy.ndarray
        SI values by quantity name (``"time"`` [s], ``"tank_pressure"`` [Pa abs], ...).
    names : dict of str to str
        The header name of each quantity's column, e.g. ``{"time": "time_s"}``.
    lines : numpy.ndarray
        1-based file line number of each data row.
    metadata : dict of str to str
        ``# key: value`` comments.
    comments : list of str
        Every comment line, without the leading ``#``.
    """

    path: str
    columns: dict
    names: dict
    lines: np.ndarray
    metadata: dict = field(default_factory=dict)
    comments: list = field(default_factory=list)

    def __len__(self):
        return int(self.lines.size)

    def __getitem__(self, quantity):
        return self.columns[quantity]

    def __contains__(self, quantity):
        return quantity in self.columns

    def error(self, problem, *, index=None, quantity=None):
        """A :class:`RecordError` at data row ``index`` (0-based) and ``quantity``'s column."""
        line = int(self.lines[index]) if index is not None else None
        row = index + 1 if index is not None else None
        column = self.names.get(quantity, quantity) if quantity is not None else None
        return RecordError(self.path, problem, line=line, row=row, column=column)

    def metadata_float(self, key):
        """A metadata value as a float, None if absent; RecordError if not a number."""
        if key not in self.metadata:
            return None
        try:
            value = float(self.metadata[key])
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise RecordError(self.path, f"metadata '{key}: {self.metadata[key]}' is not a "
                                         f"finite number")
        return value


def _parse_name(name):
    """(quantity, unit suffix) of a header name, (None, None) if not a known quantity."""
    for quantity in sorted(QUANTITIES, key=len, reverse=True):
        if name == quantity:
            return quantity, ""
        if name.startswith(quantity + "_"):
            return quantity, name[len(quantity) + 1:]
    return None, None


def _accepted(quantity):
    units = QUANTITIES[quantity][1]
    return ", ".join(quantity + (f"_{u}" if u else "") for u in units)


def read_record(path, *, required=(), optional=(), min_rows=2):
    """Read and validate a CSV record.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.
    required : sequence of str or tuple of str
        Quantities that must be present; a tuple means "one of these" (e.g.
        ``("mass_flow", "cumulative_mass")``).
    optional : sequence of str
        Further quantities read and validated when present.
    min_rows : int, optional
        Fewest data rows accepted [-].

    Returns
    -------
    Record

    Raises
    ------
    RecordError
        Unreadable file; no header; a known quantity with an unknown unit or given twice; a
        missing required column; a row with the wrong number of cells; a non-numeric or
        non-finite cell; a time that does not increase; an absolute pressure <= 0 or a power
        < 0; fewer than ``min_rows`` data rows.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as error:
        raise RecordError(path, f"cannot read: {error.strerror or error}") from None
    except UnicodeDecodeError:
        raise RecordError(path, "not a text (UTF-8) file") from None

    comments, metadata, header, header_line, rows, lines = [], {}, None, None, [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            comment = stripped[1:].strip()
            comments.append(comment)
            key, sep, value = comment.partition(":")
            if sep and key and " " not in key.strip():
                metadata.setdefault(key.strip(), value.strip())
            continue
        cells = [cell.strip().strip('"').strip() for cell in stripped.split(",")]
        if header is None:
            header, header_line = cells, number
        else:
            rows.append(cells)
            lines.append(number)
    if header is None:
        raise RecordError(path, "no header line: the first non-comment line must name the "
                                "columns, e.g. time_s,tank_pressure_Pa,electric_power_W")

    wanted = set(optional)
    for item in required:
        wanted.update(item if isinstance(item, tuple) else (item,))
    found = {}
    for index, name in enumerate(header):
        quantity, unit = _parse_name(name)
        if quantity is None or quantity not in wanted:
            continue
        if unit not in QUANTITIES[quantity][1]:
            raise RecordError(path, f"unknown unit '{unit}' for {quantity}; accepted columns: "
                                    f"{_accepted(quantity)}", line=header_line, column=name)
        if quantity in found:
            raise RecordError(path, f"{quantity} is given twice (also as "
                                    f"'{header[found[quantity]]}')",
                              line=header_line, column=name)
        found[quantity] = index
    for item in required:
        options = item if isinstance(item, tuple) else (item,)
        if not any(q in found for q in options):
            need = " or ".join(_accepted(q) for q in options)
            raise RecordError(path, f"missing column: need {need}; the header has "
                                    f"{', '.join(header)}", line=header_line)

    width = len(header)
    for row, (cells, number) in enumerate(zip(rows, lines), start=1):
        if len(cells) != width:
            column = header[len(cells)] if len(cells) < width else None
            raise RecordError(path, f"{len(cells)} cells, the header has {width} columns",
                              line=number, row=row, column=column)

    line_array = np.asarray(lines, dtype=int)
    names = {quantity: header[index] for quantity, index in found.items()}
    columns = {}
    for quantity, index in found.items():
        cells = [cells[index] for cells in rows]
        try:
            values = np.array(cells, dtype=float)
            bad = np.flatnonzero(~np.isfinite(values))
        except ValueError:
            values, bad = None, None
        if values is None or bad.size:
            for i, cell in enumerate(cells):
                try:
                    number = float(cell)
                except ValueError:
                    number = math.nan
                if not math.isfinite(number):
                    what = "an empty cell" if cell == "" else f"'{cell}'"
                    raise RecordError(path, f"{what} is not a finite number",
                                      line=lines[i], row=i + 1, column=header[index])
        unit = _parse_name(header[index])[1]
        factor, offset = QUANTITIES[quantity][1][unit]
        columns[quantity] = values * factor + offset

    record = Record(path=str(path), columns=columns, names=names, lines=line_array,
                    metadata=metadata, comments=comments)
    _validate(record)
    if len(record) < min_rows:
        time_column = names.get("time", header[0])
        raise RecordError(path, f"only {len(record)} data rows; need at least {min_rows}",
                          line=int(line_array[-1]) if len(record) else header_line,
                          row=len(record) if len(record) else None, column=time_column)
    return record


def _validate(record):
    """Physical checks: increasing time, absolute pressures > 0, powers >= 0."""
    if "time" in record:
        t = record["time"]
        step = np.diff(t)
        if np.any(step <= 0.0):
            i = int(np.argmax(step <= 0.0)) + 1
            raise record.error(f"time {t[i]:g} s does not increase (previous row "
                               f"{t[i - 1]:g} s): samples must be in strictly increasing time",
                               index=i, quantity="time")
    for quantity, values in record.columns.items():
        si_unit, _, bound, inclusive = QUANTITIES[quantity]
        if bound is None:
            continue
        bad = values < bound if inclusive else values <= bound
        if np.any(bad):
            i = int(np.argmax(bad))
            kind = "an absolute pressure" if si_unit == "Pa" else quantity.replace("_", " ")
            relation = ">=" if inclusive else ">"
            raise record.error(f"{values[i]:g} {si_unit} is not valid: {kind} must be "
                               f"{relation} {bound:g} {si_unit}", index=i, quantity=quantity)


def read_tank_filling_record(path, *, min_rows=10):
    """A compressor tank-filling record: ``time``, ``tank_pressure`` [Pa abs], ``electric_power``.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (see the module docstring for its columns).
    min_rows : int, optional
        Fewest data rows accepted [-]; the P_spec analysis also needs the record to last at
        least two regression windows (:func:`pneumo_twin.physics.compressor.analyse_tank_filling`).

    Returns
    -------
    Record
    """
    return read_record(path, required=("time", "tank_pressure", "electric_power"),
                       min_rows=min_rows)


def read_flow_record(path, *, min_rows=3):
    """A flow record at section E: ``time``, a flow or cumulative mass, a cycle signal.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file: ``time_s``, ``mass_flow_kg_per_s`` or ``cumulative_mass_kg``, and
        ``valve_command`` or ``cycle_marker`` (any accepted unit, see the module docstring).
    min_rows : int, optional
        Fewest data rows accepted [-].

    Returns
    -------
    Record
    """
    return read_record(path, required=("time", ("mass_flow", "cumulative_mass"),
                                       ("valve_command", "cycle_marker")),
                       optional=("mass_flow", "cumulative_mass", "valve_command",
                                 "cycle_marker"), min_rows=min_rows)


def write_record(path, columns, *, comments=(), formats=None):
    """Write a record readable by :func:`read_record`.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; its folder must exist.
    columns : dict of str to array_like
        Header name (e.g. ``"time_s"``) to values, all the same length.
    comments : sequence of str, optional
        Lines written first, each prefixed with ``# ``.
    formats : dict of str to str, optional
        ``format()`` spec per column name (default ``".9g"``).
    """
    formats = formats or {}
    names = list(columns)
    arrays = [np.asarray(columns[name]) for name in names]
    lengths = {a.size for a in arrays}
    if len(lengths) != 1:
        raise ValueError(f"columns = {dict(zip(names, (a.size for a in arrays)))}: must all "
                         f"have the same length")
    specs = [formats.get(name, ".9g") for name in names]
    with open(path, "w", encoding="utf-8", newline="\n") as out:
        for comment in comments:
            out.write(f"# {comment}\n")
        out.write(",".join(names) + "\n")
        for row in zip(*arrays):
            out.write(",".join(format(value, spec) for value, spec in zip(row, specs)) + "\n")
