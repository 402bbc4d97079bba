"""One extended-model run of a case to its periodic cycle (paper Section 4.2).

Offers
------
ExtendedSpec, extended_specs
    What one run depends on (the case's one-unit plant, grid, coupling, periodicity) and the
    specs of several cases.
simulate_extended
    The run: :class:`~pneumo_twin.models.machine.MachineCoSimulation` of the case's machine
    until the per-cycle air mass changes by less than ``cycle_tolerance``, as a JSON-able
    record with the masses of the periodic cycle (the vented chamber-beta mass of the
    paper's accounting among them) and two periodic cycles of x(t), p_cbeta(t), p_s(t).
CYCLE_TOLERANCE, MIN_CYCLES, MAX_CYCLES, RAW_TRACE_INTERVAL
    Periodicity and trace sampling.

This module is the simulation code of the extended study: its source is part of the cache's
code version (:func:`pneumo_twin.studies.extended_cache.extended_code_version`), so a change
here reruns the cached runs. The recording proxies (``_RecordingSupply``, ``_RecordingUnit``)
are where per-block quantities of the co-simulation are taken; a new model component whose
history the study should keep (a valve-to-chamber line, for example) is recorded there and
given an :class:`ExtendedSpec` field when it is optional.

Re-exported by :mod:`pneumo_twin.studies.extended`. All pressures absolute [Pa]; SI units.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.coupling import DEFAULT_COUPLING, DEFAULT_SUPPLY_FILTER_TIME
from pneumo_twin.models.machine import MachineCoSimulation
from pneumo_twin.models.parameters import Plant
from pneumo_twin.studies.extended_cases import PAPER_GRID_SPACING, case_machine

__all__ = ["CYCLE_TOLERANCE", "MIN_CYCLES", "MAX_CYCLES", "RAW_TRACE_INTERVAL", "ExtendedSpec",
           "extended_specs", "simulate_extended", "relative_change"]

CYCLE_TOLERANCE = 1e-3
"""Periodic when the per-cycle air mass (both accountings) changes by less than this [-]."""

MIN_CYCLES = 4
"""Fewest cycles of an extended run (the first starts from rest with the vessel full)."""

MAX_CYCLES = 30
"""Most cycles of an extended run before it is reported as not periodic."""

RAW_TRACE_INTERVAL = 2.5e-4
"""Sampling interval of the stored valve-inlet pressure trace [s] (about 1/100 of the supply
pipe's acoustic period 4 L / a = 28 ms)."""


@dataclass(frozen=True)
class ExtendedSpec:
    """One extended-model run of a case to its periodic cycle.

    Attributes
    ----------
    label : str
        The case, e.g. ``"A_331"``.
    plant : Plant
        A plant whose only machine is the case's (:func:`case_machine`); its ambient and
        distribution pressure p_d [Pa abs] are used.
    grid_spacing : float
        Pipe cell width [m]; the time step is :func:`~pneumo_twin.models.coupling.supply_time_step`
        (Courant 1 at 560 m/s, a divisor of the coupling interval).
    coupling : {"line", "filter"}
        The co-simulation's coupling (:data:`~pneumo_twin.models.coupling.COUPLINGS`).
    coupling_interval : float, optional
        Coupling block [s]; default the coupling's (1 ms line, 2 ms filter).
    supply_filter_time : float
        Time constant of the valve-inlet pressure filter of the ``filter`` coupling [s].
    cycle_tolerance : float
        Periodicity tolerance on the per-cycle air mass [-].
    min_cycles, max_cycles : int
        Fewest and most cycles.
    relative_tolerance : float
        Integrator tolerance of the unit model [-].
    trace : bool
        Store the time histories of the last two cycles.
    """

    label: str
    plant: Plant
    grid_spacing: float = PAPER_GRID_SPACING
    coupling: str = DEFAULT_COUPLING
    coupling_interval: float | None = None
    supply_filter_time: float = DEFAULT_SUPPLY_FILTER_TIME
    cycle_tolerance: float = CYCLE_TOLERANCE
    min_cycles: int = MIN_CYCLES
    max_cycles: int = MAX_CYCLES
    relative_tolerance: float = 1e-5
    trace: bool = True

    @property
    def machine(self):
        """The case's machine (the plant's only one)."""
        return self.plant.machines[0]

    def canonical(self):
        """What the run depends on, as plain JSON types (compressor and tariff left out)."""
        document = {key: getattr(self, key) for key in (
            "label", "grid_spacing", "coupling", "coupling_interval", "supply_filter_time",
            "cycle_tolerance", "min_cycles", "max_cycles", "relative_tolerance", "trace")}
        document["machine"] = dataclasses.asdict(self.machine)
        document["ambient"] = dataclasses.asdict(self.plant.ambient)
        document["distribution_pressure"] = self.plant.distribution_pressure
        return document


def extended_specs(plant, cycles, *, supply_model="extended", **options):
    """``[(CaseCycle, ExtendedSpec)]`` of ``cycles`` from ``plant``.

    Parameters
    ----------
    plant : Plant
    cycles : iterable of CaseCycle
    supply_model : {"extended", "ideal"}
        ``ideal`` runs the same co-simulation with the constant p_s of the machine (the DTVA
        model through machine.py, for a like-for-like accounting).
    **options
        The spec's fields after ``plant``.
    """
    if supply_model not in ("extended", "ideal"):
        raise DomainError("supply_model", supply_model, "extended or ideal")
    built = []
    for cycle in cycles:
        machine = dataclasses.replace(case_machine(plant, cycle), supply_model=supply_model)
        one = dataclasses.replace(plant, machines=(machine,))
        built.append((cycle, ExtendedSpec(label=cycle.label, plant=one, **options)))
    return built


class _RecordingSupply:
    """Wraps a co-simulation's supply: keeps the valve-inlet pressure of every supply step of
    the first unit, the draws, the regulator's cumulative masses, and times ``advance``."""

    def __init__(self, supply):
        self._supply = supply
        self.wall = 0.0
        self.cpu = 0.0
        self.simulated = 0.0
        self.blocks = 0
        self.times, self.pressures = [], []
        self.inflow = [(0.0, 0.0, 0.0)]

    def __getattr__(self, name):
        return getattr(self._supply, name)

    def vessel_pressure(self):
        """Vessel pressure [Pa abs]; the constant p_s of an ideal supply."""
        if hasattr(self._supply, "vessel_state"):
            return float(self._supply.vessel_state()[0])
        return float(self._supply.supply_pressure)

    def advance(self, duration, unit_mass_flows):
        wall, cpu = time.perf_counter(), time.process_time()
        block = self._supply.advance(duration, unit_mass_flows)
        self.wall += time.perf_counter() - wall
        self.cpu += time.process_time() - cpu
        if len(block.time):
            self.simulated += duration
            self.blocks += 1
            self.times.append(np.array(block.time))
            self.pressures.append(np.array(block.valve_inlet_pressure[0]))
            self.inflow.append((float(block.time[-1]), float(block.regulator_inflow_mass),
                                float(block.regulator_relief_mass)))
        return block


class _RecordingUnit:
    """Wraps a co-simulation's unit model: keeps the events of every block (with their exact
    cumulative totals)."""

    def __init__(self, model):
        self._model = model
        self.events = []

    def __getattr__(self, name):
        return getattr(self._model, name)

    def advance(self, *args, **kwargs):
        block = self._model.advance(*args, **kwargs)
        self.events.extend(block.events)
        return block


def _vented_outflow(record, events):
    """Chamber-beta orifice outflow of a cycle from its forward switch to its backward switch
    [kg] (side beta connected to the exhaust), and the forward-switch event; (NaN, None) when
    not found."""
    forward = backward = None
    for event in events:
        if event.kind != "valve_switch" or event.time < record.start_time - 1e-9:
            continue
        if event.valve_command > 0.0 and forward is None:
            forward = event
        elif event.valve_command <= 0.0 and forward is not None:
            backward = event
            break
    if forward is None or backward is None or backward.time > record.end_time + 1e-9:
        return math.nan, forward
    return (backward.totals.chamber_outflow_mass_beta
            - forward.totals.chamber_outflow_mass_beta), forward


def relative_change(new, old):
    """|new - old| / |old| [-] (old floored at 1e-30)."""
    return abs(new - old) / max(abs(old), 1e-30)


def _record_masses(record, events):
    return (record.supply_port_mass, record.chamber_beta_discharge_mass,
            _vented_outflow(record, events)[0])


def simulate_extended(spec):
    """Run one case with the extended model until its cycle is periodic.

    Parameters
    ----------
    spec : ExtendedSpec

    Returns
    -------
    dict
        JSON-able. Masses of the periodic (last) cycle [kg]: ``supply_port_mass``,
        ``chamber_beta_vented_mass`` (orifice outflow of chamber beta from the forward to the
        backward switch), ``chamber_beta_discharge_mass`` (machine.py's cycle record: the
        gross outflow over the whole cycle), ``chamber_beta_recirculated_mass`` (the
        difference), ``chamber_alpha_discharge_mass``, ``exhausted_mass``,
        ``regulator_inflow_mass`` (taken from p_d over that cycle); its ``period``,
        ``forward_motion_time``, ``dwell_time``, ``backward_motion_time``, ``stop_time`` [s],
        ``max_forward_velocity`` [m/s], ``residual_beta_pressure`` (end of dwell) and
        ``start_beta_pressure`` (at the forward switch) [Pa abs]; over that cycle, the
        valve-inlet pressure of the network ``p_s_min``/``p_s_mean``/``p_s_max``, the filtered
        one the unit held ``p_s_held_min``/``p_s_held_mean`` and the vessel's
        ``vessel_pressure_min``/``vessel_pressure_mean`` [Pa abs]; ``per_cycle`` (both
        accountings and the period of every cycle); ``cycles``, ``periodic``,
        ``periodicity_change`` [-]; the machine's ``mass_balance_error`` and
        ``coupling_error`` [kg] over the run; ``grid_spacing`` [m], ``time_step``,
        ``coupling_interval``, ``supply_filter_time`` [s], ``cells``; timing: ``duration``
        (simulated) [s], ``elapsed`` (wall), ``network_wall``, ``network_cpu`` (the network's
        ``advance``) [s]; and with ``spec.trace`` a ``trace`` of the last two cycles (time from
        the forward switch of the first of them: ``time`` [s], ``position`` [m],
        ``chamber_pressure_alpha``, ``chamber_pressure_beta``, ``supply_pressure_held``,
        ``vessel_pressure`` [Pa abs], ``draw`` [kg/s] per coupling block; ``raw_time`` [s],
        ``supply_pressure`` [Pa abs] at the valve inlet every ``RAW_TRACE_INTERVAL``;
        ``cycle_starts``, ``backward_switches`` [s]).

    Raises
    ------
    DomainError, SimulationError
        From the models; a SimulationError when no cycle completes in 60 s of model time.
    """
    started, started_cpu = time.perf_counter(), time.process_time()
    machine = spec.machine
    if len(machine.units) != 1:
        raise DomainError("spec.plant.machines[0].units", len(machine.units), "one unit")
    simulation = MachineCoSimulation(
        spec.plant, machine, units=machine.units, grid_spacing=spec.grid_spacing,
        coupling=spec.coupling, coupling_interval=spec.coupling_interval,
        supply_filter_time=spec.supply_filter_time,
        relative_tolerance=spec.relative_tolerance)
    recorder = _RecordingSupply(simulation.supply)
    simulation.supply = recorder
    model = _RecordingUnit(simulation.models[0])
    simulation.models[0] = model
    name = simulation.unit_names[0]
    interval = simulation.coupling_interval
    state = model.state
    vessel = recorder.vessel_pressure()
    samples = [(0.0, state[4], state[1], state[7], float(simulation.supply_pressure[0]),
                vessel, 0.0)]
    records = simulation.records[name]
    seen, change, periodic = 0, math.inf, False
    previous_supply = model.totals.supply_mass
    while True:
        simulation.advance(interval)
        state = model.state
        supply_mass = model.totals.supply_mass
        samples.append((simulation.time, state[4], state[1], state[7],
                        float(simulation.supply_pressure[0]), recorder.vessel_pressure(),
                        (supply_mass - previous_supply) / interval))
        previous_supply = supply_mass
        if len(records) != seen:
            seen = len(records)
            if seen >= 2:
                change = max(relative_change(a, b) for a, b in
                             zip(_record_masses(records[-1], model.events),
                                 _record_masses(records[-2], model.events)))
            if seen >= spec.min_cycles and change < spec.cycle_tolerance:
                periodic = True
                break
            if seen >= spec.max_cycles:
                break
        if seen == 0 and simulation.time > 60.0:
            raise SimulationError(f"{spec.label}: no work cycle completed in 60 s of model "
                                  f"time (extended model, grid {spec.grid_spacing:g} m)")
    result = simulation.result()
    cycles = result.cycles[name]
    last = cycles[-1]
    exhaust = [_vented_outflow(r, model.events) for r in cycles]
    vented, forward = exhaust[-1]
    blocks = np.array(samples)
    raw_time = np.concatenate(recorder.times)
    raw_pressure = np.concatenate(recorder.pressures)
    inflow = np.array(recorder.inflow)
    # The periodic cycle in whole coupling blocks: from the end of the block before the one
    # holding the forward switch (whose mean draw already carries the switch) to the same
    # point before the next switch.
    low, high = _block_floor(last.start_time, interval), _block_floor(last.end_time, interval)
    window = (raw_time > low) & (raw_time <= high)
    in_cycle = (blocks[:, 0] > low + 1e-12) & (blocks[:, 0] <= high + 1e-12)
    before = blocks[blocks[:, 0] <= last.start_time]

    def over_cycle(cumulative):
        return float(np.interp(last.end_time, inflow[:, 0], cumulative)
                     - np.interp(last.start_time, inflow[:, 0], cumulative))

    record = {
        "label": spec.label,
        "supply_port_mass": last.supply_port_mass,
        "chamber_beta_discharge_mass": last.chamber_beta_discharge_mass,
        "chamber_beta_vented_mass": vented,
        "chamber_beta_recirculated_mass": last.chamber_beta_discharge_mass - vented,
        "chamber_alpha_discharge_mass": last.chamber_alpha_discharge_mass,
        "exhausted_mass": last.exhausted_mass,
        "regulator_inflow_mass": over_cycle(inflow[:, 1]),
        "regulator_relief_mass": over_cycle(inflow[:, 2]),
        "period": last.period, "forward_motion_time": last.forward_motion_time,
        "dwell_time": last.dwell_time, "backward_motion_time": last.backward_motion_time,
        "stop_time": last.stop_time, "max_forward_velocity": last.max_forward_velocity,
        "residual_beta_pressure": last.residual_beta_pressure,
        "start_beta_pressure": (float(forward.state[7]) if forward is not None
                                else float(before[-1, 3])),
        "p_s_min": float(raw_pressure[window].min()),
        "p_s_mean": float(raw_pressure[window].mean()),
        "p_s_max": float(raw_pressure[window].max()),
        "p_s_held_min": float(blocks[in_cycle, 4].min()),
        "p_s_held_mean": float(blocks[in_cycle, 4].mean()),
        "vessel_pressure_min": float(blocks[in_cycle, 5].min()),
        "vessel_pressure_mean": float(blocks[in_cycle, 5].mean()),
        "per_cycle": [{"supply_port_mass": r.supply_port_mass,
                       "chamber_beta_discharge_mass": r.chamber_beta_discharge_mass,
                       "chamber_beta_vented_mass": v, "period": r.period}
                      for r, (v, _) in zip(cycles, exhaust)],
        "cycles": len(cycles), "periodic": periodic,
        "periodicity_change": change if math.isfinite(change) else None,
        "mass_balance_error": result.mass_balance_error,
        "coupling_error": result.coupling_error,
        "regulator_inflow_total": result.regulator_inflow_mass,
        "grid_spacing": spec.grid_spacing, "time_step": result.supply_time_step,
        "coupling_interval": result.coupling_interval,
        "supply_filter_time": result.supply_filter_time,
        "coupling": spec.coupling,
        "supply_model": machine.supply_model,
        "cells": int(getattr(recorder, "cell_count", 0)),
        "duration": result.duration,
        "network_wall": recorder.wall, "network_cpu": recorder.cpu,
        "network_simulated": recorder.simulated,
        "elapsed": time.perf_counter() - started,
        "elapsed_cpu": time.process_time() - started_cpu,
    }
    if spec.trace:
        record["trace"] = _trace(cycles, blocks, raw_time, raw_pressure,
                                 result.supply_time_step, interval)
    return record


def _block_floor(time_, interval):
    """The last coupling-block end at or before ``time_`` [s]."""
    return math.floor(time_ / interval + 1e-9) * interval


def _trace(cycles, blocks, raw_time, raw_pressure, time_step, interval):
    """The last two cycles' histories (whole coupling blocks), time from the forward switch
    of the first of them (the first samples lie up to one block before it)."""
    first, last = (cycles[-2], cycles[-1]) if len(cycles) >= 2 else (cycles[-1], cycles[-1])
    origin = first.start_time
    low, high = _block_floor(origin, interval), _block_floor(last.end_time, interval)
    keep = (blocks[:, 0] >= low - 1e-12) & (blocks[:, 0] <= high + 1e-12)
    chosen = blocks[keep]
    every = max(1, int(round(RAW_TRACE_INTERVAL / time_step)))
    raw_keep = np.nonzero((raw_time > low) & (raw_time <= high + 1e-12))[0][::every]
    columns = {"time": 7, "position": 7, "chamber_pressure_alpha": 1,
               "chamber_pressure_beta": 1, "supply_pressure_held": 1, "vessel_pressure": 1,
               "draw": 9}
    trace = {name: np.round(chosen[:, n] - (origin if name == "time" else 0.0),
                            decimals).tolist()
             for n, (name, decimals) in enumerate(columns.items())}
    trace["raw_time"] = np.round(raw_time[raw_keep] - origin, 7).tolist()
    trace["supply_pressure"] = np.round(raw_pressure[raw_keep], 1).tolist()
    trace["cycle_starts"] = [r.start_time - origin for r in (first, last)]
    trace["cycle_end"] = last.end_time - origin
    trace["backward_switches"] = [r.start_time + r.forward_motion_time + r.dwell_time - origin
                                  for r in (first, last)]
    return trace

