"""Per-cycle air mass and energy of every actuation unit, offline from a recorded bag.

The measured route of :mod:`pneumo_twin.models.measured` applied to the recorded
``pneumo_msgs/msg/SupplyDraw`` topics: each message carries n evenly spaced samples of the
unit's cumulative mass at section E, sample i at ``header.stamp - (n - 1 - i) * sample_period``;
the samples of all messages of a unit form one cumulative-mass record M(t). Cycles start at the
EXTEND rising edges of the unit's recorded ``pneumo_msgs/msg/ValveCommand`` topic (at the
command's ``header.stamp``, the time it takes effect), or, without a command topic, where the
draw's ``cycle_index`` increases (resolution: one message). The mass of a cycle is
M(b_{k+1}) - M(b_k) (:func:`~pneumo_twin.models.measured.cycle_masses`), its energy
E_c = e_m m_c (paper Eq. 31). A bag from a real machine whose flow sensor publishes the same
message type is assessed the same way.

Decoding uses the bag's own schemas (``mcap_ros2``): neither rclpy nor the installed
``pneumo_msgs`` is needed.

Offers
------
UnitCycles
    The cycles of one unit: a :class:`~pneumo_twin.models.measured.CycleMeasurement` and where
    its data came from.
unit_records
    Cumulative-mass records and cycle boundaries of every unit in a bag.
cycle_report
    :class:`UnitCycles` of every unit with at least one complete cycle.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pneumo_twin.bag.reader import BagReader
from pneumo_twin.errors import DomainError
from pneumo_twin.models.measured import CycleMeasurement, cycle_masses, marker_boundaries

__all__ = ["SUPPLY_DRAW_TYPE", "VALVE_COMMAND_TYPE", "EXTEND", "UnitRecord", "UnitCycles",
           "unit_records", "cycle_report"]

SUPPLY_DRAW_TYPE = "pneumo_msgs/msg/SupplyDraw"
VALVE_COMMAND_TYPE = "pneumo_msgs/msg/ValveCommand"
EXTEND = 1
"""``ValveCommand.EXTEND``."""


def _stamp_s(header):
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


@dataclass
class UnitRecord:
    """The recorded data of one actuation unit.

    Attributes
    ----------
    machine, unit : str
    draw_topic : str
    time : numpy.ndarray
        Sample times [s] (header-stamp clock: model time for the twin), increasing.
    cumulative : numpy.ndarray
        Cumulative mass at section E [kg] at ``time``.
    marker_time, marker : numpy.ndarray
        Time [s] of each draw message's last sample and its ``cycle_index``.
    command_topic : str or None
    command_time, command : numpy.ndarray
        ``header.stamp`` [s] and ``command`` of each recorded valve command.
    """

    machine: str
    unit: str
    draw_topic: str
    time: np.ndarray = field(default_factory=lambda: np.empty(0))
    cumulative: np.ndarray = field(default_factory=lambda: np.empty(0))
    marker_time: np.ndarray = field(default_factory=lambda: np.empty(0))
    marker: np.ndarray = field(default_factory=lambda: np.empty(0))
    command_topic: str | None = None
    command_time: np.ndarray = field(default_factory=lambda: np.empty(0))
    command: np.ndarray = field(default_factory=lambda: np.empty(0))

    def boundaries(self):
        """Cycle start times [s] inside the record, and what delimited them.

        Returns
        -------
        tuple
            ``(numpy.ndarray, "valve_command" | "cycle_marker")``.
        """
        t0, t1 = (self.time[0], self.time[-1]) if self.time.size else (np.inf, -np.inf)
        if self.command_topic is not None and self.command.size:
            previous = np.concatenate([[0], self.command[:-1]])
            edges = self.command_time[(self.command == EXTEND) & (previous != EXTEND)]
            return np.unique(edges[(edges >= t0) & (edges <= t1)]), "valve_command"
        edges = marker_boundaries(self.marker_time, self.marker)
        return np.unique(edges[(edges >= t0) & (edges <= t1)]), "cycle_marker"


@dataclass(frozen=True)
class UnitCycles:
    """The complete cycles of one unit found in a bag.

    Attributes
    ----------
    machine, unit : str
    draw_topic : str
    command_topic : str or None
        The valve-command topic that delimited the cycles (None: the draw's cycle_index).
    cycles : CycleMeasurement
        Start [s, header-stamp clock], duration [s] and air mass [kg] of each cycle.
    samples : int
        Cumulative-mass samples of the unit in the bag.
    """

    machine: str
    unit: str
    draw_topic: str
    command_topic: str | None
    cycles: CycleMeasurement
    samples: int


def _append(chunks, key, values):
    chunks.setdefault(key, []).append(values)


def unit_records(reader):
    """The cumulative-mass record and valve commands of every unit of a bag.

    Parameters
    ----------
    reader : BagReader or str or os.PathLike
        The bag (problems it meets are appended to ``reader.problems``).

    Returns
    -------
    list of UnitRecord
        One per (machine, unit) of the SupplyDraw topics, sorted by machine and unit.
    """
    if not isinstance(reader, BagReader):
        reader = BagReader(reader)
    decoders = {}
    draws, markers, commands = {}, {}, {}
    draw_topics = {}
    for message in reader.messages():
        if message.type not in (SUPPLY_DRAW_TYPE, VALVE_COMMAND_TYPE):
            continue
        decode = decoders.get(message.topic)
        if decode is None:
            decode = decoders[message.topic] = reader.decoder(message.topic)
        msg = decode(message.data)
        stamp = _stamp_s(msg.header)
        if message.type == VALVE_COMMAND_TYPE:
            _append(commands, (message.topic, msg.unit), (stamp, int(msg.command)))
            continue
        mass = np.asarray(msg.cumulative_mass, dtype=float)
        if mass.size == 0:
            continue
        n = mass.size
        times = stamp - (n - 1 - np.arange(n)) * float(msg.sample_period)
        key = (msg.machine, msg.unit)
        draw_topics.setdefault(key, message.topic)
        _append(draws, key, (times, mass))
        _append(markers, key, (stamp, int(msg.cycle_index)))
    records = []
    for key in sorted(draws):
        machine, unit = key
        times = np.concatenate([t for t, _ in draws[key]])
        mass = np.concatenate([m for _, m in draws[key]])
        # Time order; a sample sent twice (overlapping messages) keeps its last value.
        order = np.argsort(times, kind="stable")
        times, mass = times[order], mass[order]
        keep = np.concatenate([times[1:] != times[:-1], [True]])
        marker = np.asarray(sorted(markers[key]), dtype=float)
        record = UnitRecord(machine=machine, unit=unit, draw_topic=draw_topics[key],
                            time=times[keep], cumulative=mass[keep],
                            marker_time=marker[:, 0], marker=marker[:, 1])
        candidates = [k for k in commands if k[1] == unit]
        if len(candidates) > 1:
            candidates = [k for k in candidates if k[0].startswith(f"/{machine}/")] or candidates
        if candidates:
            topic_key = sorted(candidates)[0]
            command = np.asarray(sorted(commands[topic_key]), dtype=float)
            record.command_topic = topic_key[0]
            record.command_time, record.command = command[:, 0], command[:, 1]
        records.append(record)
    return records


def _gap_warnings(record, boundaries):
    """One line per cycle boundary that falls in a hole of the record (lost messages)."""
    spacing = np.diff(record.time)
    typical = float(np.median(spacing))
    lines = []
    for edge in boundaries:
        i = int(np.searchsorted(record.time, edge))
        if 0 < i < record.time.size:
            hole = record.time[i] - record.time[i - 1]
            if hole > 3.0 * typical:
                lines.append(f"unit {record.machine}/{record.unit}: the cycle boundary at "
                             f"{edge:.6f} s falls in a {hole:.3g} s hole of the record (lost "
                             "messages); M there is interpolated, the adjacent cycles are "
                             "approximate")
    return lines


def cycle_report(reader):
    """Per-cycle air mass of every unit of a bag (the measured route on the recorded draw).

    Parameters
    ----------
    reader : BagReader or str or os.PathLike

    Returns
    -------
    tuple
        ``(list of UnitCycles, list of str)``: the units with at least one complete cycle, and
        one line for each unit without one and for each cycle boundary inside a hole of the
        record (messages lost or not recorded: the mass there is interpolated).
    """
    results, skipped = [], []
    for record in unit_records(reader):
        if record.time.size < 2:
            skipped.append(f"unit {record.machine}/{record.unit} ({record.draw_topic}): "
                           f"{record.time.size} distinct sample time(s); the header stamps "
                           "do not advance")
            continue
        boundaries, boundary = record.boundaries()
        if boundaries.size < 2:
            skipped.append(f"unit {record.machine}/{record.unit} ({record.draw_topic}): "
                           f"{boundaries.size} cycle start(s) from {boundary} inside its "
                           "record, need 2 for one complete cycle")
            continue
        try:
            masses = cycle_masses(record.time, record.cumulative, boundaries)
        except DomainError as error:
            skipped.append(f"unit {record.machine}/{record.unit}: {error}")
            continue
        skipped.extend(_gap_warnings(record, boundaries))
        cycles = CycleMeasurement(start=boundaries[:-1], duration=np.diff(boundaries),
                                  mass=masses, boundary=boundary, integrated="cumulative_mass")
        results.append(UnitCycles(machine=record.machine, unit=record.unit,
                                  draw_topic=record.draw_topic,
                                  command_topic=record.command_topic if boundary ==
                                  "valve_command" else None,
                                  cycles=cycles, samples=int(record.time.size)))
    return results, skipped
