"""One actuation unit advanced to a clock from stamped valve commands: the actuator node's core.

The actuator node (``nodes/actuator_node.py``) runs one unit in real time: a real machine
controller sends stamped valve commands, the supply sends valve-inlet samples, and a timer
advances the model to the clock. Everything between the messages and the model is here, in
plain Python (no ROS), so it is tested without DDS and computes what the offline model
computes for the same commands.

Offers:

- ``StampedCommand``: a valve command and the model time it takes effect at.
- ``CommandQueue``: stamped commands waiting for the model to reach their stamps.
- ``LiveUnit``: the unit's ``ActuationUnitModel`` driven by a ``CommandQueue`` and a
  ``SupplyFilter``, with the unit's cycle accounting (``CycleTracker``); its outputs are
  gathered in a ``UnitOutput`` (the live machine's) until taken.

Commands
--------
A command takes effect at its stamp: ``LiveUnit.advance_to(t)`` advances the model to each
stamp <= t in turn, applies the command there, and goes on to t. Commands are applied in stamp
order, commands with equal stamps in the order they arrived; a command stamped before the model
time (it arrived late) takes effect at the model time, on the next ``advance_to``. A command
equal to the one in force changes nothing. A RETRACT whose ``cycle_index`` is above that of the
last EXTEND while the valve is already retracted is an *end marker*: the controller closes the
cycle without starting another, and its record is completed at that time.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pneumo_twin.models.actuation_unit import SAMPLE_COLUMNS, ActuationUnitModel
from pneumo_twin.models.coupling import (DEFAULT_COUPLING_INTERVAL, DEFAULT_SUPPLY_FILTER_TIME,
                                         SupplyFilter)
from pneumo_twin.models.cycle_records import CycleTracker
from pneumo_twin.models.live_machine import UnitOutput
from pneumo_twin.models.parameters import ActuationUnit, Ambient

__all__ = ["StampedCommand", "CommandQueue", "LiveUnit"]

# the sample columns a draw row is made of
_TIME, _MASS_ALPHA, _MASS_BETA, _FLOW_ALPHA, _FLOW_BETA, _COMMAND = (
    SAMPLE_COLUMNS.index(name) for name in ("time", "supply_mass_alpha", "supply_mass_beta",
                                             "valve_flow_alpha", "valve_flow_beta",
                                             "valve_command"))


@dataclass(frozen=True, order=True)
class StampedCommand:
    """A valve command taking effect at ``time``.

    Attributes
    ----------
    time : float
        Model time of the stamp [s].
    sequence : int
        Arrival number (orders commands of equal stamps).
    command : float
        u [-]: 1 EXTEND, 0 RETRACT.
    cycle_index : int
        The controller's cycle number sent with the command.
    """

    time: float
    sequence: int
    command: float
    cycle_index: int


class CommandQueue:
    """Stamped valve commands waiting for the model to reach their stamps (stamp order; equal
    stamps in arrival order)."""

    def __init__(self) -> None:
        self._items: list[StampedCommand] = []
        self._sequence = 0

    def __len__(self) -> int:
        return len(self._items)

    def push(self, time: float, command: float, cycle_index: int) -> StampedCommand:
        """Queue ``command`` (> 0 EXTEND, else RETRACT) stamped at model time ``time`` [s]."""
        self._sequence += 1
        item = StampedCommand(float(time), self._sequence, 1.0 if command > 0.0 else 0.0,
                              int(cycle_index))
        bisect.insort(self._items, item)
        return item

    def next_time(self) -> float:
        """Stamp of the first queued command [s] (inf when empty)."""
        return self._items[0].time if self._items else math.inf

    def pop_due(self, until: float) -> list[StampedCommand]:
        """The commands stamped at or before ``until`` [s], removed from the queue, in order."""
        index = bisect.bisect_right([item.time for item in self._items], until)
        due, self._items = self._items[:index], self._items[index:]
        return due


def draw_rows(samples: np.ndarray) -> list[tuple[float, float, float]]:
    """``(time [s], cumulative supply-port mass [kg], supply-way flow [kg/s])`` of each row of
    an ``ActuationUnitModel`` sample block (the valve way that is open to the supply)."""
    if not len(samples):
        return []
    cumulative = samples[:, _MASS_ALPHA] + samples[:, _MASS_BETA]
    flows = np.where(samples[:, _COMMAND] > 0.0, samples[:, _FLOW_ALPHA], samples[:, _FLOW_BETA])
    return list(zip(samples[:, _TIME].tolist(), cumulative.tolist(), flows.tolist()))


class LiveUnit:
    """One actuation unit advanced to a clock from stamped commands (see the module notes).

    Parameters
    ----------
    unit : ActuationUnit
        The unit, its velocity targets resolved (``throttle_target.resolve_unit``).
    ambient : Ambient
        Ambient conditions.
    supply_pressure, supply_temperature : float
        Valve-inlet state until the first supply sample, absolute [Pa] and [K].
    supply_filter_time : float
        Time constant of the low-pass filter on the received supply samples [s], 0: none.
    sample_period : float
        Spacing of the cumulative-mass samples (``UnitOutput.draw``) [s].
    relative_tolerance : float
        Integrator local error tolerance [-].
    """

    def __init__(self, unit: ActuationUnit, ambient: Ambient, *, supply_pressure: float,
                 supply_temperature: float,
                 supply_filter_time: float = DEFAULT_SUPPLY_FILTER_TIME,
                 sample_period: float = DEFAULT_COUPLING_INTERVAL,
                 relative_tolerance: float = 1e-5) -> None:
        self.unit = unit
        self.model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure,
                                        supply_temperature=supply_temperature,
                                        valve_command=0.0,
                                        relative_tolerance=relative_tolerance)
        self.filter = SupplyFilter(supply_filter_time, supply_pressure, supply_temperature)
        self.tracker = CycleTracker(unit.name)
        self.commands = CommandQueue()
        self.sample_period = float(sample_period)
        self.command = 0.0
        self.last_row: np.ndarray | None = None
        self._command_cycle = 0
        self._forward_switches = 0
        self._last_supply_time: float | None = None
        self._output = UnitOutput()

    @property
    def time(self) -> float:
        """Model time [s]."""
        return self.model.time

    @property
    def open_cycle_index(self) -> int:
        """Index of the cycle the unit is in (0 before its first forward switch)."""
        return self.tracker.cycle_index + (1 if self.tracker.open else 0)

    # -- inputs ---------------------------------------------------------------------------

    def push_command(self, time: float, command: float, cycle_index: int) -> None:
        """Queue a controller's valve command stamped at model time ``time`` [s]."""
        self.commands.push(time, command, cycle_index)

    def receive_supply(self, last_time: float, sample_period: float,
                       pressures: Sequence[float], temperatures: Sequence[float]) -> None:
        """Feed valve-inlet samples into the supply filter, each held until the next.

        Parameters
        ----------
        last_time : float
            Model time of the last sample [s]; the others lie ``sample_period`` apart before it.
        sample_period : float
            Spacing of the samples [s].
        pressures : sequence of float
            Valve-inlet pressures, absolute [Pa].
        temperatures : sequence of float
            Their temperatures [K]; where shorter than ``pressures``, the filtered temperature
            is held.

        Notes
        -----
        Samples at or before the last one fed are skipped (a repeated or overlapping message
        feeds nothing twice).
        """
        n = len(pressures)
        for i in range(n):
            sample_time = last_time - (n - 1 - i) * sample_period
            if self._last_supply_time is not None and sample_time <= self._last_supply_time:
                continue
            dt = (sample_time - self._last_supply_time if self._last_supply_time is not None
                  else sample_period)
            temperature = temperatures[i] if i < len(temperatures) else self.filter.temperature
            self.filter.update(float(pressures[i]), float(temperature), dt)
            self._last_supply_time = sample_time

    # -- advancing ------------------------------------------------------------------------

    def advance_to(self, target: float) -> None:
        """Advance the model to ``target`` [s], applying the queued commands at their stamps."""
        for item in self.commands.pop_due(target):
            if item.time > self.model.time:
                self._advance_block(item.time - self.model.time)
            self._apply(item.command, item.cycle_index)
        if target > self.model.time:
            self._advance_block(target - self.model.time)

    def _apply(self, command, cycle_index):
        if command > 0.0:
            self._command_cycle = cycle_index
        elif cycle_index > self._command_cycle and command == self.command:
            # End marker: the controller closes the cycle without starting another.
            record = self.tracker.close(self.model.time, self.model.totals)
            if record is not None:
                self._output.records.append(record)
            self._command_cycle = cycle_index
        self.command = command

    def _advance_block(self, duration):
        block = self.model.advance(duration, self.command, float(self.filter.pressure),
                                   float(self.filter.temperature),
                                   output_interval=self.sample_period)
        output = self._output
        if len(block.samples):
            output.draw.extend(draw_rows(block.samples))
            self.last_row = block.samples[-1]
        for event in block.events:
            if event.kind == "valve_switch":
                if event.valve_command > 0.0:
                    self._forward_switches += 1
                output.switches.append((event.time, event.valve_command,
                                        self._forward_switches))
            else:
                output.events.append(event)
        output.records.extend(self.tracker.feed(block.events))

    # -- outputs --------------------------------------------------------------------------

    def take(self) -> UnitOutput:
        """What the unit produced since the last call (then empty again): draw samples,
        end-stop events, valve switches and completed cycles, each in time order."""
        output, self._output = self._output, UnitOutput()
        return output

    def final_draw_row(self) -> tuple[float, float, float]:
        """``(model time [s], cumulative supply-port mass [kg], NaN)``: the last draw sample
        of a unit that stops."""
        return (self.model.time, self.model.totals.supply_mass, math.nan)
