"""A machine co-simulated against a clock: the live twin's plain-Python core (no ROS).

The live twin runs a machine's actuation units and its supply in one process with exactly the
offline co-simulation (:class:`~pneumo_twin.models.machine.MachineCoSimulation`: the same
blocks, the same coupling, the same cycle accounting), advanced block by block to the clock.
So what the live twin computes is what :func:`~pneumo_twin.models.machine.simulate_machine`
computes, for the same valve commands. The ROS node (``nodes/machine_node.py``) only turns
the outputs gathered here into messages.

The valve commands come from one of two controllers per unit:

- ``WorkCycleController`` (the controller stand-in of a plant without a real controller):
  the configured work cycle, switched on the model's own end-stop events, as offline;
- ``StampedCommands``: the commands of a real machine controller, each applied at its stamp
  (model time), or at the start of the next block when it arrives after its stamp.

Offers:

- ``StampedCommands``: a ``ValveController`` fed with stamped commands.
- ``UnitOutput``: what one unit produced since it was last taken (draw samples, end-stop
  events, valve switches, completed cycles).
- ``LiveMachine``: the co-simulation, its clock pacing and its outputs.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.actuation_unit import SAMPLE_COLUMNS, ActuationUnitModel
from pneumo_twin.models.coupling import DEFAULT_COUPLING_INTERVAL
from pneumo_twin.models.machine import MachineCoSimulation
from pneumo_twin.models.parameters import Machine, Plant
from pneumo_twin.models.supply_network import SupplyBlock
from pneumo_twin.models.work_cycle import WorkCycleController

__all__ = ["StampedCommands", "UnitOutput", "LiveMachine", "CONTROLLERS"]

CONTROLLERS = ("work_cycle", "stamped")
"""``work_cycle``: the configured work cycles played in the process (controller stand-in);
``stamped``: the stamped commands of an external controller."""

_TIME = SAMPLE_COLUMNS.index("time")
_MASS_ALPHA = SAMPLE_COLUMNS.index("supply_mass_alpha")
_MASS_BETA = SAMPLE_COLUMNS.index("supply_mass_beta")
_FLOW_ALPHA = SAMPLE_COLUMNS.index("valve_flow_alpha")
_FLOW_BETA = SAMPLE_COLUMNS.index("valve_flow_beta")
_COMMAND = SAMPLE_COLUMNS.index("valve_command")


class StampedCommands:
    """Valve command u of an external controller, from stamped commands (``ValveController``).

    ``push(time, command, cycle_index)`` queues a command taking effect at ``time`` [s] of model
    time; the model switches exactly there. The command in force is a function of the queue
    alone, so ``rewind`` has nothing to forget. A command whose ``cycle_index`` is above the
    current cycle's while it repeats the command in force is an *end marker*: the controller
    closes the cycle without starting another (``take_end_markers``).
    """

    def __init__(self):
        self._times = []          # sorted switch times [s]
        self._commands = []       # command from that time on
        self._cycle_index = 0
        self._markers = []        # end-marker times [s]
        self._sequence = 0

    def push(self, time: float, command: float, cycle_index: int) -> None:
        """Queue ``command`` (1 EXTEND, 0 RETRACT) from ``time`` [s] on."""
        command = 1.0 if command > 0.0 else 0.0
        current = self.command(time)
        if command > 0.0:
            self._cycle_index = int(cycle_index)
        elif int(cycle_index) > self._cycle_index and command == current:
            self._markers.append(float(time))
            self._cycle_index = int(cycle_index)
            return
        index = bisect.bisect_right(self._times, time)
        self._times.insert(index, float(time))
        self._commands.insert(index, command)
        # a command replaces those queued after it (a controller's newer decision wins)
        del self._times[index + 1:], self._commands[index + 1:]

    def command(self, time: float) -> float:
        """Command u in force at ``time`` [-] (0 before the first command)."""
        index = bisect.bisect_right(self._times, time)
        return self._commands[index - 1] if index else 0.0

    def next_switch_time(self, time: float) -> float:
        """First queued switch after ``time`` [s] (inf if none)."""
        index = bisect.bisect_right(self._times, time)
        return self._times[index] if index < len(self._times) else math.inf

    def on_event(self, kind: str, time: float) -> None:
        """End-stop events do not change an external controller's commands."""

    def rewind(self, time: float) -> None:
        """Nothing to forget: the command is a function of the queue."""

    def next_end_marker(self) -> float:
        """The earliest queued end-marker time [s] (inf if none)."""
        return min(self._markers, default=math.inf)

    def take_end_markers(self, until: float) -> list[float]:
        """The end-marker times <= ``until`` [s], removed from the queue."""
        due = [t for t in self._markers if t <= until]
        self._markers = [t for t in self._markers if t > until]
        return due

    def forget_before(self, time: float) -> None:
        """Drop the switches before the one in force at ``time`` (bounded memory)."""
        index = bisect.bisect_right(self._times, time)
        if index > 1:
            del self._times[:index - 1], self._commands[:index - 1]


@dataclass
class UnitOutput:
    """What one unit produced since the outputs were last taken.

    Attributes
    ----------
    draw : list of (time [s], cumulative supply-port mass [kg], valve supply-way flow [kg/s])
        Samples on the grid k * ``sample_period``.
    events : list of Event
        End-stop contacts and releases.
    switches : list of (time [s], command [-], cycle_index)
        Valve switches (the stand-in controller's commands, to publish).
    records : list of CycleRecord
        Completed work cycles.
    """

    draw: list = field(default_factory=list)
    events: list = field(default_factory=list)
    switches: list = field(default_factory=list)
    records: list = field(default_factory=list)


class LiveMachine:
    """One machine's units and supply co-simulated up to a clock (see the module notes).

    Parameters
    ----------
    plant : Plant
    machine : Machine or str
    controller : {"work_cycle", "stamped"}
        Where the valve commands come from (``CONTROLLERS``).
    start_time : float
        First forward switch of every unit with the ``work_cycle`` controller [s].
    cycles : int, optional
        With the ``work_cycle`` controller, play this many cycles per unit, then hold (the
        last cycle is closed ``stop_time`` after its rear contact); None: without end.
    sample_period : float
        Spacing of the units' output samples (cumulative mass, state) [s].
    block : float, optional
        Coupling block [s]. Default: the offline co-simulation's default for the coupling
        (:func:`~pneumo_twin.models.coupling.line_coupling_interval` for ``line``); with the
        ideal supply (constant p_s, nothing to couple) ``ideal_block``, so that a unit is
        advanced once per block and not once per millisecond (the results do not depend on the
        block length with constant inputs).
    ideal_block : float
        Block of the ideal supply [s].
    **options
        Further :class:`~pneumo_twin.models.machine.MachineCoSimulation` keywords (``coupling``,
        ``grid_spacing``, ``supply_model``, ``units``, ``relative_tolerance``, ...).
    """

    def __init__(self, plant: Plant, machine: Machine | str, *, controller: str = "work_cycle",
                 start_time: float = 0.0, sample_period: float = DEFAULT_COUPLING_INTERVAL,
                 block: float | None = None, ideal_block: float = 0.01,
                 cycles: int | None = None, **options) -> None:
        if controller not in CONTROLLERS:
            raise DomainError("controller", controller, "one of " + ", ".join(CONTROLLERS))
        if isinstance(machine, str):
            matches = [m for m in plant.machines if m.name == machine]
            if not matches:
                raise DomainError("machine", machine,
                                  "one of " + ", ".join(m.name for m in plant.machines))
            machine = matches[0]
        supply_model = options.get("supply_model") or machine.supply_model
        if block is None and supply_model == "ideal":
            block = ideal_block     # else the co-simulation's default for its coupling
        self.controller_kind = controller
        units = machine.units
        if controller == "work_cycle":
            controllers = [WorkCycleController(unit.work_cycle.dwell_time,
                                               unit.work_cycle.stop_time,
                                               start_time=start_time, cycles=cycles)
                           for unit in units]
        else:
            controllers = [StampedCommands() for _ in units]
        self.outputs = [UnitOutput() for _ in units]
        self._forward_switches = [0] * len(units)
        self.simulation = MachineCoSimulation(plant, machine, coupling_interval=block,
                                              controllers=controllers, observer=self._observe,
                                              output_interval=sample_period,
                                              history_interval=None, **options)
        self.sample_period = float(sample_period)
        self.machine = self.simulation.machine
        self.unit_names = self.simulation.unit_names
        self.blocks = 0

    # -- the clock ------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Model time reached [s]."""
        return self.simulation.time

    @property
    def block(self) -> float:
        """Coupling block [s]."""
        return self.simulation.coupling_interval

    def advance_to(self, time: float) -> int:
        """Advance by whole blocks as far as ``time`` [s]; return the blocks run.

        An end marker (the end of the played cycles, or an external controller's) closes the
        open cycle at the end of the block that holds it: near one, the machine advances a
        block at a time.
        """
        simulation = self.simulation
        total = 0
        while True:
            marker = self._next_marker()
            limit = time
            if marker <= time:        # stop at the end of the block that holds it
                limit = min(time, math.ceil(marker / self.block - 1e-9) * self.block)
                limit = max(limit, simulation.time + self.block)
            blocks = simulation.advance_to(limit)
            total += blocks
            if blocks:
                self._close_ended_cycles()
            if blocks == 0 or simulation.time + self.block > time + 1e-9 * self.block:
                break
        self.blocks += total
        for records in simulation.records.values():
            records.clear()       # handed out in the outputs: memory stays bounded
        return total

    def _next_marker(self):
        """Earliest time an end marker may fall at [s]: a queued one, or, for a unit in the
        last of its played cycles, the next block (its end is found by the model's events)."""
        marker = math.inf
        for controller in self.simulation.controllers:
            if isinstance(controller, StampedCommands):
                marker = min(marker, controller.next_end_marker())
            elif controller.cycles is not None and not controller.end_taken \
                    and len(controller.forward_switch_times) >= controller.cycles:
                marker = min(marker, self.time)
        return marker

    def _close_ended_cycles(self):
        now = self.time
        for j, controller in enumerate(self.simulation.controllers):
            for _ in controller.take_end_markers(now):
                record = self.simulation.trackers[j].close(now,
                                                           self.simulation.models[j].totals)
                if record is not None:
                    self.outputs[j].records.append(record)
            if self.controller_kind == "stamped":
                controller.forget_before(now)

    # -- inputs ---------------------------------------------------------------------------

    def push_command(self, index: int, time: float, command: float, cycle_index: int) -> None:
        """Queue an external controller's command for unit ``index`` (``stamped`` only); a
        command stamped before the model time takes effect at the next block."""
        if self.controller_kind != "stamped":
            raise DomainError("controller", self.controller_kind, "stamped (to take commands)")
        self.simulation.controllers[index].push(max(float(time), self.time), command,
                                                cycle_index)

    # -- outputs --------------------------------------------------------------------------

    def _observe(self, index, block, records):
        output = self.outputs[index]
        samples = block.samples
        if len(samples):
            cumulative = samples[:, _MASS_ALPHA] + samples[:, _MASS_BETA]
            flows = np.where(samples[:, _COMMAND] > 0.0, samples[:, _FLOW_ALPHA],
                             samples[:, _FLOW_BETA])
            output.draw.extend(zip(samples[:, _TIME].tolist(), cumulative.tolist(),
                                   flows.tolist()))
        for event in block.events:
            if event.kind == "valve_switch":
                if event.valve_command > 0.0:
                    self._forward_switches[index] += 1
                output.switches.append((event.time, event.valve_command,
                                        self._forward_switches[index]))
            else:
                output.events.append(event)
        output.records.extend(records)

    def take(self, index: int) -> UnitOutput:
        """The ``UnitOutput`` of unit ``index`` since the last call (then empty again)."""
        output = self.outputs[index]
        self.outputs[index] = UnitOutput()
        return output

    def open_cycle_index(self, index: int) -> int:
        """Index of the cycle unit ``index`` is in (0 before its first forward switch)."""
        tracker = self.simulation.trackers[index]
        return tracker.cycle_index + (1 if tracker.open else 0)

    def model(self, index: int) -> ActuationUnitModel:
        """The ``ActuationUnitModel`` of unit ``index``."""
        return self.simulation.models[index]

    def valve_command(self, index: int) -> float:
        """Valve command u in force for unit ``index`` [-]."""
        return float(self.simulation.models[index]._inputs[0])

    def supply_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Per unit ``(valve-inlet pressure [Pa abs], temperature [K])`` of the coupling at the
        model time (the network's at the end of the last block, or the held filtered one)."""
        return self.simulation.supply_pressure, self.simulation._temperature

    def mass_balance_error(self) -> float:
        """Machine mass balance since the start [kg] (0 to round-off; see
        ``MachineResult.mass_balance_error``)."""
        simulation = self.simulation
        block = simulation._last_supply_block
        if block is None:
            return 0.0
        exhausted = sum(model.totals.exhausted_mass for model in simulation.models)
        stored = sum(model.totals.stored_mass - initial for model, initial
                     in zip(simulation.models, simulation._initial_unit_stored))
        return float(block.regulator_inflow_mass - block.regulator_relief_mass - exhausted
                     - (block.stored_mass - simulation._initial_supply_stored) - stored)

    def last_supply_block(self) -> SupplyBlock | None:
        """The supply's ``SupplyBlock`` of the last block (None before the first)."""
        return self.simulation._last_supply_block
