"""The measured record of one actuation unit: what the paper's rig records (Section 2.3).

A unit record is a CSV file in the format of :mod:`pneumo_twin.records` (``#`` comments,
``# key: value`` metadata, one header line of ``<quantity>_<unit>`` names, one sample per
line, any sample rate, samples may be missing) with the columns

=================================  =====================================================
column                             what
=================================  =====================================================
``time_s`` (``_ms``)               sample time [s], strictly increasing, any origin
``valve_command``                  command of the 5/2 valve, any two levels (0/1, 0/24 V):
                                   high = side alpha supplied (forward stroke)
``position_mm`` (``_m``)           piston position x from the rear end-stop [m]
``chamber_pressure_alpha_<unit>``  p_c,alpha; ``bar``, ``bar_a``, ``Pa``, ``kPa``, ``MPa``
                                   absolute, or ``bar_g``, ``Pa_g``, ``kPa_g``, ``MPa_g``
                                   gauge
``chamber_pressure_beta_<unit>``   p_c,beta, the same units
``supply_pressure_<unit>``         p_s at the directional valve's inlet, the same units
``mass_flow_g_per_s`` (optional)   flow at the supply port (section E) [kg/s]
=================================  =====================================================

Gauge pressures are referred to the record's ``# ambient_pressure_Pa: ...`` line when it has
one, else to the plant's ambient pressure p_a given to the reader, else to 101325 Pa.

Offers
------
UnitRecord
    A validated record in SI units, with the valve's switch times.
read_unit_record
    Read and validate one; every problem is one :class:`~pneumo_twin.records.RecordError`
    line naming the file, the row or column, and the rule.
write_unit_record
    Write one (the synthetic records of ``scripts/make_unit_records.py``).
UNIT_RECORD_QUANTITIES, MIN_ROWS, MIN_ROWS_AFTER_SWITCH, MAX_GAP_PERIODS, POSITION_MARGIN
    The columns and the rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pneumo_twin.models.measured import rising_edges
from pneumo_twin.physics.constants import STANDARD_AMBIENT_PRESSURE
from pneumo_twin.records import Record, RecordError, read_record, write_record

__all__ = ["UnitRecord", "read_unit_record", "write_unit_record", "UNIT_RECORD_QUANTITIES",
           "MIN_ROWS", "MIN_ROWS_AFTER_SWITCH", "MAX_GAP_PERIODS", "POSITION_MARGIN"]

UNIT_RECORD_QUANTITIES = ("time", "valve_command", "position", "chamber_pressure_alpha",
                          "chamber_pressure_beta", "supply_pressure")
"""Required quantities of a unit record (``mass_flow`` is optional)."""

PRESSURES = ("chamber_pressure_alpha", "chamber_pressure_beta", "supply_pressure")

MIN_ROWS = 20
"""Fewest data rows of a unit record [-]."""

MIN_ROWS_AFTER_SWITCH = 10
"""Fewest samples after the valve's first switch (something to compare with) [-]."""

MAX_GAP_PERIODS = 100.0
"""Largest gap between two samples, in median sample periods [-] (dropped samples are fine,
a record glued from two runs is not)."""

POSITION_MARGIN = 0.05
"""Positions must lie in [-margin s, (1 + margin) s] of the configured stroke s [-]."""

HYSTERESIS = 0.1
"""Dead band of the valve-command switching detection, fraction of its range [-]."""


@dataclass(frozen=True)
class UnitRecord:
    """A validated unit record, SI units, pressures absolute.

    Attributes
    ----------
    path : str
        The file.
    time : ndarray
        Sample times [s], strictly increasing (the record's own origin).
    command : ndarray
        The valve command as recorded [unit of the record].
    valve_command : ndarray
        The command read as the model's u: 1 (side alpha supplied) or 0, per sample [-].
    switch_times : ndarray
        Times of the valve switches, the threshold crossing interpolated between the two
        samples around it [s].
    switch_commands : ndarray
        u after each switch, 1 or 0 [-].
    position : ndarray
        x [m].
    chamber_pressure_alpha, chamber_pressure_beta, supply_pressure : ndarray
        p_c,alpha, p_c,beta and p_s, absolute [Pa].
    mass_flow : ndarray or None
        Flow at the supply port [kg/s], when the record has one.
    gauge : dict of str to bool
        Whether each pressure column was written as gauge.
    ambient_pressure : float
        p_a the gauge columns were referred to, absolute [Pa].
    record : Record
        The underlying CSV record (lines, header names, metadata, comments).
    """

    path: str
    time: np.ndarray = field(repr=False)
    command: np.ndarray = field(repr=False)
    valve_command: np.ndarray = field(repr=False)
    switch_times: np.ndarray
    switch_commands: np.ndarray
    position: np.ndarray = field(repr=False)
    chamber_pressure_alpha: np.ndarray = field(repr=False)
    chamber_pressure_beta: np.ndarray = field(repr=False)
    supply_pressure: np.ndarray = field(repr=False)
    mass_flow: np.ndarray | None = field(repr=False)
    gauge: dict
    ambient_pressure: float
    record: Record = field(repr=False)

    def __len__(self):
        return int(self.time.size)

    @property
    def sample_period(self):
        """Median sample period [s]."""
        return float(np.median(np.diff(self.time)))

    @property
    def duration(self):
        """Last minus first sample time [s]."""
        return float(self.time[-1] - self.time[0])

    @property
    def initial_command(self):
        """u before the first switch [-]."""
        return 1.0 - float(self.switch_commands[0])

    @property
    def metadata(self):
        """``# key: value`` comments of the file."""
        return self.record.metadata

    def error(self, problem, *, index=None, quantity=None):
        """A RecordError at data row ``index`` (0-based) and ``quantity``'s column."""
        return self.record.error(problem, index=index, quantity=quantity)


def _switches(record):
    """Switch times and new commands of the valve column (hysteresis, both directions)."""
    t, u = record["time"], record["valve_command"]
    low, high = float(np.min(u)), float(np.max(u))
    if high <= low:
        raise record.error(f"the valve command never switches (it is {low:g} in all "
                           f"{len(record)} rows): a record must hold at least one switch of "
                           f"the directional valve", quantity="valve_command")
    rises = rising_edges(t, u, hysteresis=HYSTERESIS)
    falls = rising_edges(t, -u, hysteresis=HYSTERESIS)
    times = np.concatenate([rises, falls])
    commands = np.concatenate([np.ones(rises.size), np.zeros(falls.size)])
    order = np.argsort(times, kind="stable")
    times, commands = times[order], commands[order]
    if times.size == 0:
        raise record.error(f"the valve command never switches: it stays within the "
                           f"{HYSTERESIS:.0%} dead band around its mid-level "
                           f"{0.5 * (low + high):g}", quantity="valve_command")
    # Samples read as u in {0, 1}: the command in force at each sample time.
    index = np.searchsorted(times, t, side="right")
    initial = 1.0 - commands[0]
    per_sample = np.where(index > 0, commands[np.maximum(index - 1, 0)], initial)
    return times, commands, per_sample


def read_unit_record(path, *, ambient_pressure=None, stroke=None, min_rows=MIN_ROWS):
    """Read and validate a unit record.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (columns in the module docstring).
    ambient_pressure : float, optional
        p_a, absolute [Pa], that gauge columns are referred to, unless the record states its
        own ``# ambient_pressure_Pa: ...``; default 101325 Pa.
    stroke : float, optional
        The unit's configured stroke s [m]; when given, every position must lie in
        [-0.05 s, 1.05 s] (a position in mm written as m, or the wrong unit, shows here).
    min_rows : int, optional
        Fewest data rows [-].

    Returns
    -------
    UnitRecord

    Raises
    ------
    RecordError
        One line naming the file, the line/row and the column, and the rule: unreadable file,
        no header, missing column, unknown or missing unit, a pressure given twice, a cell that
        is not a finite number (NaN, empty), time not strictly increasing, a gap longer than
        ``MAX_GAP_PERIODS`` sample periods, too few rows, a valve that never switches or that
        switches too late to compare anything, a position outside the stroke, an absolute
        pressure <= 0, a supply pressure not above p_a.
    """
    record = read_record(path, required=UNIT_RECORD_QUANTITIES, optional=("mass_flow",),
                         min_rows=min_rows)
    reference = record.metadata_float("ambient_pressure_Pa")
    if reference is None:
        reference = STANDARD_AMBIENT_PRESSURE if ambient_pressure is None else ambient_pressure
    if not (math.isfinite(reference) and reference > 0.0):
        raise RecordError(record.path, f"ambient_pressure_Pa = {reference:g}: must be > 0 Pa")
    gauge = {}
    columns = dict(record.columns)
    for quantity in PRESSURES:
        gauge[quantity] = record.names[quantity].endswith("_g")
        if gauge[quantity]:
            columns[quantity] = columns[quantity] + (reference - STANDARD_AMBIENT_PRESSURE)
            bad = columns[quantity] <= 0.0
            if np.any(bad):
                i = int(np.argmax(bad))
                raise record.error(f"{columns[quantity][i]:g} Pa is not valid: an absolute "
                                   f"pressure must be > 0 Pa (gauge + {reference:g} Pa)",
                                   index=i, quantity=quantity)
    t = record["time"]
    step = np.diff(t)
    period = float(np.median(step))
    if np.any(step > MAX_GAP_PERIODS * period):
        i = int(np.argmax(step > MAX_GAP_PERIODS * period)) + 1
        raise record.error(f"a gap of {step[i - 1]:g} s before this row is more than "
                           f"{MAX_GAP_PERIODS:g} sample periods ({period:g} s): one run per "
                           f"record", index=i, quantity="time")
    supply = columns["supply_pressure"]
    if float(np.median(supply)) <= reference:
        raise record.error(f"the supply pressure (median {np.median(supply):g} Pa abs) is not "
                           f"above the ambient {reference:g} Pa: gauge values need a _g unit "
                           f"suffix (e.g. supply_pressure_bar_g)", quantity="supply_pressure")
    if stroke is not None:
        x = record["position"]
        low, high = -POSITION_MARGIN * stroke, (1.0 + POSITION_MARGIN) * stroke
        bad = (x < low) | (x > high)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise record.error(f"position {x[i]:g} m is outside the unit's stroke: must be in "
                               f"[{low:g}, {high:g}] m (stroke {stroke:g} m +- "
                               f"{POSITION_MARGIN:.0%}); is the unit suffix right?",
                               index=i, quantity="position")
    times, commands, per_sample = _switches(record)
    after = int(np.count_nonzero(t > times[0]))
    if after < MIN_ROWS_AFTER_SWITCH:
        i = int(np.searchsorted(t, times[0]))
        raise record.error(f"the valve first switches at t = {times[0]:g} s, leaving "
                           f"{after} samples after it: need at least {MIN_ROWS_AFTER_SWITCH}",
                           index=min(i, len(record) - 1), quantity="valve_command")
    return UnitRecord(path=record.path, time=t, command=record["valve_command"],
                      valve_command=per_sample, switch_times=times, switch_commands=commands,
                      position=record["position"],
                      chamber_pressure_alpha=columns["chamber_pressure_alpha"],
                      chamber_pressure_beta=columns["chamber_pressure_beta"],
                      supply_pressure=supply, mass_flow=record.columns.get("mass_flow"),
                      gauge=gauge, ambient_pressure=float(reference), record=record)


def write_unit_record(path, *, time, valve_command, position, chamber_pressure_alpha,
                      chamber_pressure_beta, supply_pressure, mass_flow=None, comments=(),
                      ambient_pressure=STANDARD_AMBIENT_PRESSURE):
    """Write a unit record readable by :func:`read_unit_record`.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; its folder must exist.
    time : array_like
        [s].
    valve_command : array_like
        u, 0 or 1 [-].
    position : array_like
        x [m]; written in mm with 2 decimals (0.01 mm).
    chamber_pressure_alpha, chamber_pressure_beta, supply_pressure : array_like
        Absolute [Pa]; written as gauge in bar(g) with 5 decimals (1 Pa), referred to
        ``ambient_pressure``, which the header states.
    mass_flow : array_like, optional
        [kg/s]; written in g/s.
    comments : sequence of str
        Header comment lines (how the record was made).
    ambient_pressure : float
        p_a of the gauge columns, absolute [Pa].
    """
    def gauge(values):
        return (np.asarray(values, dtype=float) - ambient_pressure) / 1e5

    columns = {"time_s": np.asarray(time, dtype=float),
               "valve_command": np.asarray(valve_command, dtype=float),
               "position_mm": np.asarray(position, dtype=float) * 1e3,
               "chamber_pressure_alpha_bar_g": gauge(chamber_pressure_alpha),
               "chamber_pressure_beta_bar_g": gauge(chamber_pressure_beta),
               "supply_pressure_bar_g": gauge(supply_pressure)}
    formats = {"time_s": ".6f", "valve_command": ".0f", "position_mm": ".2f",
               "chamber_pressure_alpha_bar_g": ".5f", "chamber_pressure_beta_bar_g": ".5f",
               "supply_pressure_bar_g": ".5f"}
    if mass_flow is not None:
        columns["mass_flow_g_per_s"] = np.asarray(mass_flow, dtype=float) * 1e3
        formats["mass_flow_g_per_s"] = ".4f"
    write_record(path, columns, comments=[*comments,
                                          f"ambient_pressure_Pa: {ambient_pressure:.6g}"],
                 formats=formats)
