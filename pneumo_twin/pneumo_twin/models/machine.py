"""Offline co-simulation of one machine: its supply and its actuation units, coupled in blocks.

This is the paper's "extended model" (Section 4.2) run as a whole: the same models, the same
work cycles and the same cycle accounting as the ROS twin, in one process and without ROS.
The coupling (``line`` or ``filter``) is described in :mod:`pneumo_twin.models.coupling`.

Offers:

- ``MachineCoSimulation``: one supply (:func:`~pneumo_twin.models.supply_network.build_supply`)
  and N :class:`~pneumo_twin.models.actuation_unit.ActuationUnitModel` s, each driven by a
  :class:`~pneumo_twin.models.work_cycle.WorkCycleController`, coupled by blocks of
  ``coupling_interval``.
- ``MachineResult``: per-unit per-cycle records, p_s(t) per unit, machine-wide mass balance.
- ``simulate_machine``: build, run for N cycles (or a duration), return the result.

Mass balance of the machine (all since the start, [kg])::

    regulator inflow - relief - sum(units' exhausted mass)
        - (change of mass stored in the supply) - sum(change of mass stored in the units) = 0

to round-off, because each unit conserves its mass, the supply network is in flux form and the
supply delivers each unit exactly its drawn mass (``coupling_error``).

All pressures absolute [Pa].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.actuation_unit import ActuationUnitModel
from pneumo_twin.models.coupling import (COUPLINGS, DEFAULT_COUPLING, DEFAULT_COUPLING_INTERVAL,
                                         DEFAULT_GRID_SPACING, DEFAULT_SUPPLY_FILTER_TIME,
                                         SupplyFilter, initial_supply_state,
                                         line_coupling_interval, supply_time_step)
from pneumo_twin.models.cycle_records import CycleTracker
from pneumo_twin.models.line_stretch import LineStretch
from pneumo_twin.models.parameters import Machine, Plant
from pneumo_twin.models.supply_network import build_supply
from pneumo_twin.models.throttle_target import resolve_machine_units
from pneumo_twin.models.work_cycle import WorkCycleController

__all__ = ["MachineCoSimulation", "MachineResult", "simulate_machine", "WAVE_HOLDS"]

WAVE_HOLDS = ("first_order", "zero_order")
"""How a unit sees the line coupling's wave pressure over a block (``MachineCoSimulation``)."""


# --- the co-simulation ----------------------------------------------------------------------

@dataclass(frozen=True)
class MachineResult:
    """What a machine co-simulation produced.

    Attributes
    ----------
    machine : str
        Machine name.
    unit_names : tuple of str
        Its units, in configuration order.
    cycles : dict
        Unit name -> tuple of ``CycleRecord`` in order.
    time : ndarray, shape (n,)
        Times of the supply-pressure history [s].
    supply_pressure : ndarray, shape (n_units, n)
        p_s held by each unit at its directional-valve inlet (filtered), absolute [Pa].
    duration : float
        Simulated time [s].
    coupling_interval : float
        Coupling block [s].
    supply_model : str
        ``ideal`` or ``extended``.
    grid_spacing : float
        Supply pipe cell width [m] (extended supply).
    supply_time_step : float
        [s].
    supply_filter_time : float
        Time constant of the valve-inlet pressure filter [s].
    regulator_inflow_mass, regulator_relief_mass : float
        Mass in from the distribution and vented by the regulator [kg].
    supply_stored_mass_change : float
        Change of the mass stored in the supply network [kg].
    unit_supply_mass : dict
        Unit -> mass drawn at its supply port (section E), from the unit model [kg].
    unit_delivered_mass : dict
        Unit -> mass the supply delivered to it [kg].
    unit_exhausted_mass : dict
        Unit -> mass exhausted [kg].
    unit_stored_mass_change : dict
        Unit -> change of the mass in its chambers and pipes [kg].
    """

    machine: str
    unit_names: tuple
    cycles: dict = field(repr=False)
    time: np.ndarray = field(repr=False)
    supply_pressure: np.ndarray = field(repr=False)
    duration: float
    coupling_interval: float
    supply_model: str
    grid_spacing: float
    supply_time_step: float
    supply_filter_time: float
    regulator_inflow_mass: float
    regulator_relief_mass: float
    supply_stored_mass_change: float
    unit_supply_mass: dict = field(repr=False)
    unit_delivered_mass: dict = field(repr=False)
    unit_exhausted_mass: dict = field(repr=False)
    unit_stored_mass_change: dict = field(repr=False)

    @property
    def mass_balance_error(self) -> float:
        """Inflow - relief - exhausted - stored changes, whole machine [kg] (0 to round-off)."""
        return (self.regulator_inflow_mass - self.regulator_relief_mass
                - sum(self.unit_exhausted_mass.values()) - self.supply_stored_mass_change
                - sum(self.unit_stored_mass_change.values()))

    @property
    def coupling_error(self) -> float:
        """Mass delivered by the supply minus mass drawn by the units [kg] (0 to round-off)."""
        return (sum(self.unit_delivered_mass.values())
                - sum(self.unit_supply_mass.values()))

    def air_masses(self, unit: str, accounting: str = "supply_port") -> np.ndarray:
        """Per-cycle air masses of ``unit`` [kg], an array in cycle order."""
        return np.array([record.air_mass(accounting) for record in self.cycles[unit]])


class MachineCoSimulation:
    """One machine's supply and actuation units, coupled in blocks (see the module notes).

    Parameters
    ----------
    plant : Plant
        Ambient and distribution pressure p_d (absolute [Pa]).
    machine : Machine or str
        The machine, or its name in ``plant``.
    coupling_interval : float, optional
        Coupling block [s], > 0; rounded to a whole number of supply time steps. Default
        ``DEFAULT_LINE_COUPLING_INTERVAL`` (line coupling) or ``DEFAULT_COUPLING_INTERVAL``
        (filter).
    supply_model : {None, "ideal", "extended"}
        Override of ``machine.supply_model``.
    grid_spacing : float
        Supply pipe cell width [m] (extended supply).
    time_step : float, optional
        Supply time step [s]; default :func:`supply_time_step` of the grid and the coupling.
    units : sequence of ActuationUnit, optional
        The units already resolved (:func:`resolve_machine_units`); resolved here if omitted.
    start_times : sequence of float, optional
        Time of each unit's first forward switch [s]; default 0 for all.
    supply_filter_time : float
        Time constant of the valve-inlet pressure filter [s], >= 0 (``SupplyFilter``).
    history_interval : float or None
        Sampling interval of the p_s history [s]; None for none (a live machine, which runs
        without end).
    relative_tolerance : float
        Integrator tolerance of the unit models [-].
    supply_options : dict, optional
        Further ``SupplyNetwork`` keywords.
    coupling : {"line", "filter"}
        How the units see the supply (``COUPLINGS``); ``supply_filter_time`` applies to
        ``filter`` only.
    controllers : sequence of ValveController, optional
        The valve command of each unit; default a
        :class:`~pneumo_twin.models.work_cycle.WorkCycleController` per unit playing its work
        cycle from its start time (the live twin passes the commands of a real controller).
    observer : callable, optional
        ``observer(index, block, records)`` after every unit block: the unit's index, its
        ``BlockResult`` and the ``CycleRecord`` s the block completed (the live twin publishes
        from it).
    output_interval : float, optional
        Sampling interval of the units' block samples [s]; None for none.
    wave_hold : {"first_order", "zero_order"}
        How a unit sees the line coupling's wave pressure over a block (``WAVE_HOLDS``):
        ``first_order`` (default), linear from the previous block's value to this block's;
        ``zero_order``, this block's value held (the former scheme, kept for the block study
        of ``docs/extended.md``).
    stretches : bool
        Run quiet line-coupled blocks (no valve switch, no end-stop event) many at a time in
        one compiled call (:mod:`pneumo_twin.models.line_stretch`: the same results to
        round-off, in less than half the time); False: every block from Python.

    Raises
    ------
    DomainError
        For a bad interval, a machine not in the plant or a bad supply option.
    """

    def __init__(self, plant: Plant, machine, *, coupling_interval=None,
                 supply_model=None, grid_spacing=DEFAULT_GRID_SPACING, time_step=None,
                 units=None, start_times=None,
                 supply_filter_time=DEFAULT_SUPPLY_FILTER_TIME, history_interval=0.01,
                 relative_tolerance=1e-5, supply_options=None, coupling=DEFAULT_COUPLING,
                 controllers=None, observer=None, output_interval=None,
                 wave_hold="first_order", stretches=True):
        if wave_hold not in WAVE_HOLDS:
            raise DomainError("wave_hold", wave_hold, "one of " + ", ".join(WAVE_HOLDS))
        self.wave_hold = wave_hold
        if isinstance(machine, str):
            machine = _machine_by_name(plant, machine)
        if supply_model is not None and supply_model != machine.supply_model:
            machine = dataclasses.replace(machine, supply_model=supply_model)
        if coupling not in COUPLINGS:
            raise DomainError("coupling", coupling, "one of " + ", ".join(COUPLINGS))
        if coupling_interval is None:
            coupling_interval = line_coupling_interval(machine, grid_spacing) \
                if coupling == "line" \
                else DEFAULT_COUPLING_INTERVAL
        if not (math.isfinite(coupling_interval) and coupling_interval > 0):
            raise DomainError("coupling_interval", coupling_interval, "> 0 s")
        if history_interval is not None and not (math.isfinite(history_interval)
                                                 and history_interval > 0):
            raise DomainError("history_interval", history_interval, "> 0 s or None")
        self.coupling = coupling
        self.plant = plant
        self.machine = machine
        ambient = plant.ambient
        step = (supply_time_step(grid_spacing, coupling_interval) if time_step is None
                else float(time_step))
        options = dict(supply_options or {})
        if machine.supply_model == "extended":
            options.update(grid_spacing=grid_spacing, time_step=step)
        else:
            options = {"time_step": step}
        self.supply = build_supply(machine, distribution_pressure=plant.distribution_pressure,
                                   ambient=ambient, **options)
        self.grid_spacing = float(grid_spacing)
        self.time_step = float(self.supply.time_step)
        self.coupling_steps = max(1, int(round(coupling_interval / self.time_step)))
        self.coupling_interval = self.coupling_steps * self.time_step
        self.units = tuple(units) if units is not None else resolve_machine_units(machine,
                                                                                  ambient)
        if len(self.units) != len(machine.units):
            raise DomainError("units", len(self.units), f"{len(machine.units)} resolved units")
        names = tuple(unit.name for unit in machine.units)
        self.unit_names = names
        starts = [0.0] * len(names) if start_times is None else [float(t) for t in start_times]
        if len(starts) != len(names):
            raise DomainError("start_times", len(starts), f"one per unit ({len(names)})")
        pressure, temperature = initial_supply_state(machine, ambient)
        self._pressure = np.full(len(names), pressure)
        self._temperature = np.full(len(names), temperature)
        self.filter = SupplyFilter(supply_filter_time, self._pressure, self._temperature)
        self.supply_filter_time = float(supply_filter_time)
        self.models = [ActuationUnitModel(unit, ambient, supply_pressure=float(p),
                                          supply_temperature=float(t), valve_command=0.0,
                                          relative_tolerance=relative_tolerance)
                       for unit, p, t in zip(self.units, self._pressure, self._temperature)]
        if controllers is None:
            controllers = [WorkCycleController(unit.work_cycle.dwell_time,
                                               unit.work_cycle.stop_time, start_time=start)
                           for unit, start in zip(self.units, starts)]
        elif len(controllers) != len(names):
            raise DomainError("controllers", len(controllers), f"one per unit ({len(names)})")
        self.controllers = list(controllers)
        self.observer = observer
        self.output_interval = output_interval
        self.trackers = [CycleTracker(name) for name in names]
        self.records = {name: [] for name in names}
        self._initial_unit_stored = [model.totals.stored_mass for model in self.models]
        self._initial_supply_stored = float(self.supply.initial_stored_mass)
        self._history_every = (max(1, int(round(history_interval / self.coupling_interval)))
                               if history_interval is not None else 0)
        self._history_time = [0.0]
        self._history_pressure = [self._pressure.copy()]
        self._blocks = 0
        self._last_supply_block = None
        self._previous_wave = None
        self._stretch = (LineStretch(self) if stretches and coupling == "line"
                         and wave_hold == "first_order"
                         and machine.supply_model == "extended" else None)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._blocks * self.coupling_interval

    @property
    def supply_pressure(self) -> np.ndarray:
        """Per unit, the valve-inlet pressure of the coupling [Pa abs]: the filtered one the
        units hold (``filter``) or the network's at the end of the last block (``line``)."""
        return self._pressure

    def completed_cycles(self) -> int:
        """Fewest completed cycles over the units."""
        return min(len(records) for records in self.records.values())

    def advance_to(self, time: float) -> int:
        """Advance by whole coupling blocks as far as ``time`` [s] (not beyond); return the
        number of blocks run."""
        blocks = int(math.floor((time - self.time) / self.coupling_interval + 1e-9))
        if blocks > 0:
            self._advance_blocks(blocks)
        return max(blocks, 0)

    def advance(self, duration: float) -> None:
        """Advance the machine by ``duration`` [s] (rounded to whole coupling blocks)."""
        if not (math.isfinite(duration) and duration >= 0):
            raise DomainError("duration", duration, ">= 0 s")
        self._advance_blocks(int(round(duration / self.coupling_interval)))

    def _advance_blocks(self, blocks):
        stretch = self._stretch
        while blocks > 0:
            done = stretch.run(blocks) if stretch is not None else 0
            if not done:
                self._advance_block()
                done = 1
            blocks -= done

    def _advance_block(self):
        """One block: the supply's waves (line), every unit, then the supply."""
        interval = self.coupling_interval
        draws = np.zeros(len(self.models))
        end_pressure = None
        if self.coupling == "line":     # the pipes' incoming waves, p_s = p_w - Z q
            wave, temperature, impedance = self.supply.line_coupling_state()
            wave = np.array(wave, dtype=float)
            if self.wave_hold == "zero_order":
                pressure = wave
            else:                       # p_w ramped over the block
                previous = self._previous_wave if self._previous_wave is not None else wave
                pressure, end_pressure = previous, wave
                self._previous_wave = wave
        else:                           # the filtered valve-inlet pressure, held
            pressure, temperature, impedance = (self._pressure, self._temperature,
                                                np.zeros(len(self.models)))
        for j, (model, controller) in enumerate(zip(self.models, self.controllers)):
            block = model.advance(interval, controller, float(pressure[j]),
                                  float(temperature[j]),
                                  supply_impedance=float(impedance[j]),
                                  output_interval=self.output_interval,
                                  supply_pressure_end=(None if end_pressure is None
                                                       else float(end_pressure[j])))
            draws[j] = (block.totals_end.supply_mass - block.totals_start.supply_mass) \
                / interval
            self._observe_unit(j, block)
        self._supply_step(draws)

    def _observe_unit(self, index, block):
        """Feed a unit's ``BlockResult`` to its cycle tracker and the observer."""
        tracker = self.trackers[index]
        completed = tracker.feed(block.events) if block.events else ()
        if completed:
            self.records[tracker.unit_name].extend(completed)
        if self.observer is not None:
            self.observer(index, block, completed)

    def _supply_step(self, draws):
        """The supply over the block under the units' mean ``draws`` [kg/s]."""
        interval = self.coupling_interval
        supply_block = self.supply.advance(interval, draws)
        self._last_supply_block = supply_block
        if self.coupling == "line":
            pressure = supply_block.valve_inlet_pressure[:, -1].copy()
            temperature = supply_block.valve_inlet_temperature[:, -1].copy()
        else:
            pressure, temperature = self.filter.update(
                supply_block.valve_inlet_pressure[:, -1],
                supply_block.valve_inlet_temperature[:, -1], interval)
        self._note_blocks(pressure[np.newaxis], temperature[np.newaxis])

    def _note_blocks(self, pressures, temperatures):
        """Count blocks done, with the valve-inlet state at the end of each (rows) [Pa, K]."""
        for pressure in pressures:
            self._blocks += 1
            if self._history_every and self._blocks % self._history_every == 0:
                self._history_time.append(self.time)
                self._history_pressure.append(pressure.copy())
        self._pressure = pressures[-1].copy()
        self._temperature = temperatures[-1].copy()

    def run(self, cycles: int | None = None, duration: float | None = None,
            max_duration: float = 600.0, chunk: float = 0.1) -> MachineResult:
        """Run until every unit completed ``cycles`` cycles, or for ``duration`` [s].

        Raises
        ------
        DomainError
            When neither or both are given, or ``cycles`` are not reached in ``max_duration``.
        """
        if (cycles is None) == (duration is None):
            raise DomainError("cycles/duration", (cycles, duration), "exactly one given")
        if duration is not None:
            self.advance(duration)
            return self.result()
        if int(cycles) < 1:
            raise DomainError("cycles", cycles, ">= 1")
        while self.completed_cycles() < int(cycles):
            if self.time >= max_duration:
                raise DomainError("cycles", cycles, f"reached within {max_duration:g} s of "
                                                    f"machine time")
            self.advance(chunk)
        return self.result()

    def result(self) -> MachineResult:
        """The ``MachineResult`` so far."""
        supply = self.supply
        block = self._last_supply_block or supply.advance(0.0, [0.0] * len(self.models))
        names = self.unit_names
        delivered = {name: float(mass) for name, mass in zip(names, block.unit_outflow_mass)}
        return MachineResult(
            machine=self.machine.name, unit_names=names,
            cycles={name: tuple(records) for name, records in self.records.items()},
            time=np.array(self._history_time),
            supply_pressure=np.array(self._history_pressure).T.reshape(len(names), -1),
            duration=self.time, coupling_interval=self.coupling_interval,
            supply_model=self.machine.supply_model, grid_spacing=self.grid_spacing,
            supply_time_step=self.time_step, supply_filter_time=self.supply_filter_time,
            regulator_inflow_mass=float(block.regulator_inflow_mass),
            regulator_relief_mass=float(block.regulator_relief_mass),
            supply_stored_mass_change=float(block.stored_mass - self._initial_supply_stored),
            unit_supply_mass={n: m.totals.supply_mass for n, m in zip(names, self.models)},
            unit_delivered_mass=delivered,
            unit_exhausted_mass={n: m.totals.exhausted_mass for n, m in zip(names, self.models)},
            unit_stored_mass_change={n: m.totals.stored_mass - s0 for n, m, s0
                                     in zip(names, self.models, self._initial_unit_stored)})


def _machine_by_name(plant, name):
    for machine in plant.machines:
        if machine.name == name:
            return machine
    raise DomainError("machine", name, "one of " + ", ".join(m.name for m in plant.machines))


def simulate_machine(plant: Plant, machine: Machine | str | None = None, *,
                     cycles: int | None = None, duration: float | None = None,
                     **options) -> MachineResult:
    """Co-simulate a machine of ``plant`` for ``cycles`` cycles per unit, or ``duration`` [s].

    Parameters
    ----------
    plant : Plant
    machine : Machine or str, optional
        Default: the plant's first machine.
    cycles : int, optional
        Run until every unit completed this many cycles (default 5 when no duration).
    duration : float, optional
        Simulated time [s].
    **options
        ``MachineCoSimulation`` keywords.

    Returns
    -------
    MachineResult
    """
    machine = plant.machines[0] if machine is None else machine
    if cycles is None and duration is None:
        cycles = 5
    simulation = MachineCoSimulation(plant, machine, **options)
    return simulation.run(cycles=cycles, duration=duration)
