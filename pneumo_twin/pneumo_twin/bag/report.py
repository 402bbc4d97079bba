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

Damage is carried through: a cycle that overlaps messages lost from the bag (a damaged chunk,
broken framing, a truncated tail; mapped from the reader's log times to the unit's header-stamp
clock through the unit's own draw messages, widened by how far ahead its valve commands are
stamped), or whose boundary falls in a hole of the unit's draw samples, is not reported as a
cycle but listed in ``cycles.excluded`` with the reason: a lost EXTEND would merge two cycles
into one, and a boundary inside a hole is interpolated.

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

from pneumo_twin.bag.reader import BagError, BagReader
from pneumo_twin.errors import DomainError
from pneumo_twin.models.measured import (CycleMeasurement, cycle_masses, marker_boundaries,
                                         record_gaps)

__all__ = ["SUPPLY_DRAW_TYPE", "VALVE_COMMAND_TYPE", "EXTEND", "UnitRecord", "UnitCycles",
           "unit_records", "cycle_report", "HOLE_FACTOR"]

HOLE_FACTOR = 3.0
"""A step between draw samples longer than this many median steps is a hole [-]."""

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
    draw_log, draw_stamp : numpy.ndarray
        Log time [ns] and header stamp [s] of each draw message (the clock map).
    command_log : numpy.ndarray
        Log time [ns] of each recorded valve command.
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
    draw_log: np.ndarray = field(default_factory=lambda: np.empty(0))
    draw_stamp: np.ndarray = field(default_factory=lambda: np.empty(0))
    command_log: np.ndarray = field(default_factory=lambda: np.empty(0))

    def command_lead(self):
        """How far ahead of the unit's clock its commands are stamped, at most [s] (>= 0)."""
        if not (self.command_log.size and self.draw_log.size >= 2):
            return 0.0
        clock = np.interp(self.command_log, self.draw_log, self.draw_stamp)
        return max(0.0, float(np.max(self.command_time - clock)))

    def lost_interval(self, after_ns, before_ns):
        """The unit's stamp interval [s] that a loss between two log times can touch."""
        low, high = -np.inf, np.inf
        if after_ns is not None:
            before = self.draw_stamp[self.draw_log <= after_ns]
            low = float(np.max(before)) if before.size else -np.inf
        if before_ns is not None:
            after = self.draw_stamp[self.draw_log >= before_ns]
            high = float(np.min(after)) if after.size else np.inf
        return low, high + self.command_lead()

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
    draw_topics, clocks = {}, {}
    undecodable = set()
    for message in reader.messages():
        if message.type not in (SUPPLY_DRAW_TYPE, VALVE_COMMAND_TYPE):
            continue
        if message.topic in undecodable:
            continue
        decode = decoders.get(message.topic)
        if decode is None:
            try:
                decode = decoders[message.topic] = reader.decoder(message.topic)
            except BagError as error:
                undecodable.add(message.topic)
                reader.problems.append(_problem(reader, str(error)))
                continue
        try:
            msg = decode(message.data)
        except (ValueError, IndexError, KeyError, TypeError, UnicodeDecodeError,
                OverflowError, MemoryError) as error:
            reader.problems.append(_problem(reader, f"a {message.type} message on "
                                            f"{message.topic} does not decode "
                                            f"({type(error).__name__}): skipped"))
            continue
        stamp = _stamp_s(msg.header)
        if message.type == VALVE_COMMAND_TYPE:
            _append(commands, (message.topic, msg.unit), (stamp, int(msg.command),
                                                          message.log_time))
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
        _append(clocks, key, (message.log_time, stamp))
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
        clock = sorted(clocks[key])
        record = UnitRecord(machine=machine, unit=unit, draw_topic=draw_topics[key],
                            time=times[keep], cumulative=mass[keep],
                            marker_time=marker[:, 0], marker=marker[:, 1],
                            draw_log=np.asarray([c[0] for c in clock], dtype=np.int64),
                            draw_stamp=np.asarray([c[1] for c in clock], dtype=float))
        candidates = [k for k in commands if k[1] == unit]
        if len(candidates) > 1:
            candidates = [k for k in candidates if k[0].startswith(f"/{machine}/")] or candidates
        if candidates:
            topic_key = sorted(candidates)[0]
            command = sorted(commands[topic_key])
            record.command_topic = topic_key[0]
            record.command_time = np.asarray([c[0] for c in command], dtype=float)
            record.command = np.asarray([c[1] for c in command], dtype=float)
            record.command_log = np.asarray([c[2] for c in command], dtype=np.int64)
        records.append(record)
    return records


def _problem(reader, message):
    from pneumo_twin.bag.reader import Problem

    return Problem(str(reader.path), "bad_record", message)


def _boundary_holes(record, boundaries):
    """``(low, high)`` holes of the draw samples that contain a cycle boundary [s]."""
    holes = []
    for low, high in record_gaps(record.time, factor=HOLE_FACTOR):
        if np.any((boundaries > low) & (boundaries < high)):
            holes.append((low, high))
    return holes


def cycle_report(reader):
    """Per-cycle air mass of every unit of a bag (the measured route on the recorded draw).

    Parameters
    ----------
    reader : BagReader or str or os.PathLike

    Returns
    -------
    tuple
        ``(list of UnitCycles, list of str)``: the units with at least one complete cycle
        (cycles that cross lost data are in ``cycles.excluded``, not among the reported
        ones), and one line for each unit without one and for each excluded cycle.
    """
    if not isinstance(reader, BagReader):
        reader = BagReader(reader)
    results, skipped = [], []
    records = unit_records(reader)
    losses = [p for p in reader.problems if p.lost]
    for record in records:
        name = f"unit {record.machine}/{record.unit}"
        if record.time.size < 2:
            skipped.append(f"{name} ({record.draw_topic}): "
                           f"{record.time.size} distinct sample time(s); the header stamps "
                           "do not advance")
            continue
        boundaries, boundary = record.boundaries()
        if boundaries.size < 2:
            skipped.append(f"{name} ({record.draw_topic}): "
                           f"{boundaries.size} cycle start(s) from {boundary} inside its "
                           "record, need 2 for one complete cycle")
            continue
        try:
            masses = cycle_masses(record.time, record.cumulative, boundaries)
        except DomainError as error:
            skipped.append(f"{name}: {error}")
            continue
        cycles = CycleMeasurement(start=boundaries[:-1], duration=np.diff(boundaries),
                                  mass=masses, boundary=boundary, integrated="cumulative_mass")
        lost = [record.lost_interval(p.lost_after_ns, p.lost_before_ns) for p in losses]
        cycles = cycles.without(lost, lambda low, high: (
            f"crosses messages lost from the bag (nothing intact from {low:.6f} s to "
            f"{high:.6f} s)"))
        holes = _boundary_holes(record, boundaries)
        cycles = cycles.without(holes, lambda low, high: (
            f"has a boundary in a {high - low:.3g} s hole of the draw samples ({low:.6f} s to "
            f"{high:.6f} s): its mass there would be interpolated"))
        for cycle in cycles.excluded:
            skipped.append(f"{name}: cycle {cycle.number} (from {cycle.start:.6f} s) is not "
                           f"reported: it {cycle.reason}")
        results.append(UnitCycles(machine=record.machine, unit=record.unit,
                                  draw_topic=record.draw_topic,
                                  command_topic=record.command_topic if boundary ==
                                  "valve_command" else None,
                                  cycles=cycles, samples=int(record.time.size)))
    return results, skipped
