"""The paper's extended model (Section 4.2) against the DTVA model, and its grid study.

Offers
------
EXTENDED_CASES, PAPER_GRID_SPACING
    The paper's Table 2 first column (A_131, A_231, A_331: s_es 0/10/20 %, v_p label 1 m/s,
    t_d 0.1 s) and its 10 mm pipe grid.
parse_case_label, case_machine
    ``"A_331"`` -> :class:`~pneumo_twin.models.paper_cases.CaseCycle`; the machine of one case:
    the plant's first machine with ONE actuation unit, that case's unit
    (:func:`~pneumo_twin.models.paper_cases.case_unit`), behind the extended supply.
ExtendedSpec, extended_specs, simulate_extended, run_extended
    One extended-model run of a case to its periodic cycle (the per-cycle air mass changes by
    less than ``cycle_tolerance``), as a JSON-able record with two periodic cycles of x(t),
    p_cbeta(t), p_s(t); many of them through a disk cache and a process pool.
comparison_row, run_comparison, ComparisonOutcome
    Extended against DTVA (constant p_s, :func:`pneumo_twin.models.work_cycle.simulate_work_cycle`
    through the sweep's runner and cache): air mass, E_c, E_ss and the overestimation of the
    steady-state method ``100 (E_ss - E_c) / E_c``.
grid_study, network_timing, recommended_grid, GRID_STUDY_SPACINGS, LIVE_ERROR_LIMIT_PCT
    The per-cycle air mass of a case on several pipe grids (CFL-matched time steps), its error
    against 10 mm and against the finest grid, and the cost of the supply network's advance
    at each grid (inside the co-simulation, and for the live machine under a replayed draw).
filter_study, FILTER_STUDY_TIMES
    The same cases with other time constants of the coupling's supply-pressure filter.
comparison_figure, supply_pressure_figure, grid_figure, FIGURE_NUMBERS, markdown_report
    Re-exported from :mod:`pneumo_twin.studies.extended_report`: the PNG figures (x(t) and
    p_cbeta(t), DTVA against extended, per case, paper Figures 22-24; p_s(t) at the valve
    inlet; the grid study) and the tables of a run as Markdown.

The extended model
------------------
:class:`~pneumo_twin.models.machine.MachineCoSimulation` with the machine's Section 4.2
supply (:class:`~pneumo_twin.models.supply_network.SupplyNetwork`: plant distribution p_d ->
relieving regulator -> 8 m x 25 mm pipe -> 9.6 L vessel -> 2.40 m x 8 mm pipe -> directional
valve, MacCormack pipes) and the unit model (the 0.6 m chamber pipes lumped in it, Eq. 4-5).
Its coupling is :mod:`pneumo_twin.models.coupling`'s: by default ``line`` (the unit sees its
supply pipe's wave pressure and impedance, p_s = p_w - Z q, in blocks of 1 ms), or
``filter`` (each unit holding the valve-inlet pressure through a first-order filter in blocks
of 2 ms; ``filter_study`` shows how much the result depends on its time constant). The supply
map over the supply's parameters is :mod:`pneumo_twin.studies.supply_map`.

Accounting
----------
As the sweep (:mod:`pneumo_twin.studies.paper_sweep`): ``chamber_beta_discharge`` (the
paper's tables) or ``supply_port``; E_c = e_m m_c, E_ss = e_m m_ss with m_ss the steady-state
mass at the machine's nominal p_s (the calibrated 6.25e5 Pa abs): the steady-state method
knows nothing of the supply dynamics.

With the extended supply, ``chamber_beta_discharge`` is chamber beta's orifice outflow while
side beta is connected to the exhaust, from the forward switch to the backward switch
(``chamber_beta_vented_mass``). machine.py's ``CycleRecord.chamber_beta_discharge_mass``
counts the gross orifice outflow over the whole cycle. With a p_s that ripples (the filtered
acoustic swings) the refilling chamber breathes in the backward stroke and the stop: air in
through the check valve, out through the orifice towards the supply
(``chamber_beta_recirculated_mass``, about 3 mg a cycle on the default plant with the 100 ms
filter, 16 mg with 10 ms). That air is not exhausted, so it is not counted. The DTVA runs of
the sweep count the whole cycle; with a constant p_s the two counts differ only by the few
milliseconds of outflow after the backward switch (0.00 to 0.02 %), and the comparison also
runs the DTVA model through the same co-simulation with an ideal supply (``supply_model =
"ideal"``) to compare like with like.

All pressures absolute [Pa]; SI units. The core never prints: progress goes through
``progress(done, total)``.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import json
import math
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pneumo_twin import __version__
from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.coupling import (DEFAULT_COUPLING, DEFAULT_COUPLING_INTERVAL,
                                         DEFAULT_SUPPLY_FILTER_TIME, supply_time_step)
from pneumo_twin.models.machine import MachineCoSimulation
from pneumo_twin.models.paper_cases import LOAD_CASES, CaseCycle, case_cycles, case_units
from pneumo_twin.models.parameters import Plant
from pneumo_twin.physics.energy import ACCOUNTINGS
from pneumo_twin.studies.runner import DEFAULT_CACHE_DIR as SWEEP_CACHE_DIR
from pneumo_twin.studies.runner import (process_pool, read_cache_entry, run_specs,
                                        write_cache_entry)

__all__ = [
    "EXTENDED_CASES", "PAPER_GRID_SPACING", "GRID_STUDY_SPACINGS", "FILTER_STUDY_TIMES",
    "LIVE_ERROR_LIMIT_PCT", "LIVE_TICK", "CYCLE_TOLERANCE", "MIN_CYCLES", "MAX_CYCLES",
    "FIGURE_NUMBERS",
    "DEFAULT_CACHE_DIR", "parse_case_label", "case_machine", "ExtendedSpec", "extended_specs",
    "simulate_extended", "extended_code_version", "run_extended", "comparison_row",
    "ComparisonOutcome", "run_comparison", "grid_study", "network_timing",
    "recommended_grid", "filter_study", "comparison_figure", "supply_pressure_figure",
    "grid_figure", "markdown_report",
]

EXTENDED_CASES = ("A_131", "A_231", "A_331")
"""The paper's Table 2 first column, simulated with the extended model in its Section 4.2."""

PAPER_GRID_SPACING = 0.01
"""The paper's pipe grid [m] (Section 4.2: 10 mm, with 2e-5 s)."""

GRID_STUDY_SPACINGS = (0.04, 0.02, 0.01, 0.005)
"""Grids of the grid study [m], coarse to fine; the finest is the reference."""

FILTER_STUDY_TIMES = (0.01, 0.025, 0.05, 0.1, 0.2)
"""Time constants of the supply-pressure filter in :func:`filter_study` [s]."""

LIVE_ERROR_LIMIT_PCT = 0.5
"""Largest per-cycle air-mass error [%] a live grid may have against the finest grid."""

CYCLE_TOLERANCE = 1e-3
"""Periodic when the per-cycle air mass (both accountings) changes by less than this [-]."""

MIN_CYCLES = 4
"""Fewest cycles of an extended run (the first starts from rest with the vessel full)."""

MAX_CYCLES = 30
"""Most cycles of an extended run before it is reported as not periodic."""

RAW_TRACE_INTERVAL = 2.5e-4
"""Sampling interval of the stored valve-inlet pressure trace [s] (about 1/100 of the supply
pipe's acoustic period 4 L / a = 28 ms)."""


DEFAULT_CACHE_DIR = Path("out") / "cache" / "extended"
"""Default cache folder of the extended runs, relative to the working directory."""

_LABEL = re.compile(r"^([A-Za-z])_?([1-3])([1-3])([1-3])$")
_CODE_FOLDERS = ("models", "physics")
_code_version = None


# --- cases ------------------------------------------------------------------------------------

def parse_case_label(label):
    """The paper's work cycle named ``label`` (``"A_331"``; ``"A331"`` also accepted).

    Parameters
    ----------
    label : str
        Load case letter and the indices i (end-stop), j (velocity label), k (dwell), 1 to 3.

    Returns
    -------
    CaseCycle
        With the set of the paper's tables it is first listed in.

    Raises
    ------
    DomainError
        For a malformed label or an unknown load case.
    """
    match = _LABEL.match(str(label).strip())
    if not match:
        raise DomainError("case", label, "a paper work cycle X_ijk, e.g. A_331 (X in "
                                         + ", ".join(sorted(LOAD_CASES)) + ", i, j, k in 1-3)")
    case = match.group(1).upper()
    if case not in LOAD_CASES:
        raise DomainError("case", label, "a load case among " + ", ".join(sorted(LOAD_CASES)))
    i, j, k = (int(match.group(n)) for n in (2, 3, 4))
    for cycle in case_cycles(case):
        if (cycle.i, cycle.j, cycle.k) == (i, j, k):
            return cycle
    load_case = LOAD_CASES[case]     # not in any set (e.g. A_111): a free cycle, set 0
    return CaseCycle(case=case, set=0, i=i, j=j, k=k, end_stop_pct=load_case.end_stops[i - 1],
                     velocity_label=load_case.velocities[j - 1],
                     dwell_time=load_case.dwells[k - 1])


def case_machine(plant, cycle):
    """The machine of one case: one actuation unit behind the machine's extended supply.

    Parameters
    ----------
    plant : Plant
        Its first unit of the cycle's load case gives the unit
        (:func:`~pneumo_twin.models.paper_cases.case_units`); that unit's machine gives the
        regulator, inlet pipe, vessel, nominal p_s and T_s.
    cycle : CaseCycle

    Returns
    -------
    Machine
        ``supply_model="extended"``, ``units=(unit,)``.

    Raises
    ------
    DomainError
        When the plant has no unit of the case, or the machine lacks an extended-supply part.
    """
    _, unit, machine = case_units(plant, [cycle])[0]
    return dataclasses.replace(machine, units=(unit,), supply_model="extended")


# --- one extended run -------------------------------------------------------------------------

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


def _relative_change(new, old):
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
                change = max(_relative_change(a, b) for a, b in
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


# --- many runs: cache and pool ----------------------------------------------------------------

_SIMULATION_CODE = (ExtendedSpec, _RecordingSupply, _RecordingUnit, _vented_outflow,
                    _relative_change, _record_masses, simulate_extended, _block_floor, _trace)


def extended_code_version():
    """``'<package version>+<12 hex digits>'``: a hash of every model and physics source and
    of this module's simulation code (a change in machine.py or the supply network reruns
    everything; a change in the figures or tables does not)."""
    import inspect

    global _code_version
    if _code_version is None:
        root = Path(__file__).resolve().parents[1]
        digest = hashlib.sha256()
        files = sorted(p for folder in _CODE_FOLDERS for p in (root / folder).rglob("*.py"))
        for path in files:
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
        for item in _SIMULATION_CODE:
            digest.update(inspect.getsource(item).encode())
        digest.update(repr((RAW_TRACE_INTERVAL,)).encode())
        _code_version = f"{__version__}+{digest.hexdigest()[:12]}"
    return _code_version


def _key(spec):
    text = json.dumps({"spec": spec.canonical(), "code": extended_code_version()},
                      sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _worker(spec, key, cache_path):
    try:
        result = simulate_extended(spec)
    except (SimulationError, DomainError) as error:
        return {"label": spec.label, "error": f"{type(error).__name__}: {error}"}
    result = json.loads(json.dumps(result))     # cached and fresh results alike
    if cache_path is not None:
        write_cache_entry(Path(cache_path), key, spec,
                          json.dumps(result, separators=(",", ":"), default=str),
                          extended_code_version())
    return result


def _cost(spec):
    if spec.machine.supply_model != "extended":
        return 0.0
    return spec.max_cycles / spec.grid_spacing ** 2   # finer grids first


def run_extended(specs, *, cache_dir=DEFAULT_CACHE_DIR, use_cache=True, workers=None,
                 progress=None):
    """Run extended specs (each distinct one once), through the cache, over a process pool.

    Parameters
    ----------
    specs : sequence of ExtendedSpec
    cache_dir : str or os.PathLike or None
        Folder of ``<key>.json`` results; None: no cache.
    use_cache : bool
        False reruns every spec (and refreshes the cache).
    workers : int, optional
        Processes; default ``os.cpu_count()``; 1 runs in this process.
    progress : callable, optional
        ``progress(done, total, result)`` after each finished run (``result`` None for the
        first call, before any run).

    Returns
    -------
    results : list of dict
        One per spec, in order: :func:`simulate_extended` records (``"cached": True`` when
        read from the cache), or ``{"label", "error"}``.
    stats : dict
        ``requested``, ``distinct``, ``cached``, ``simulated``, ``failed``, ``workers``,
        ``wall_time`` [s].
    """
    started = time.perf_counter()
    specs = list(specs)
    keys = [_key(spec) for spec in specs]
    distinct = dict(zip(keys, specs))
    cache = None if cache_dir is None else Path(cache_dir)
    done, todo = {}, []
    for key, spec in distinct.items():
        cached = (read_cache_entry(cache / f"{key}.json", extended_code_version())
                  if (cache and use_cache) else None)
        if cached is not None:
            done[key] = dict(cached, cached=True)
        else:
            todo.append(key)
    todo.sort(key=lambda key: -_cost(distinct[key]))
    workers = max(1, min(int(workers or os.cpu_count() or 1), max(1, len(todo))))
    if progress:
        progress(0, len(todo), None)

    def arguments(key):
        return distinct[key], key, None if cache is None else str(cache / f"{key}.json")

    def finish(key, result, count):
        done[key] = dict(result, cached=False)
        if progress:
            progress(count, len(todo), done[key])

    if workers == 1:
        for count, key in enumerate(todo, start=1):
            finish(key, _worker(*arguments(key)), count)
    elif todo:
        pool = process_pool(workers)        # the runner's warm pool
        try:
            futures = {pool.submit(_worker, *arguments(key)): key for key in todo}
            for count, future in enumerate(concurrent.futures.as_completed(futures), start=1):
                finish(futures[future], future.result(), count)
        finally:
            pool.shutdown(cancel_futures=True)
    failed = sum(1 for key in todo if "error" in done[key])
    stats = {"requested": len(specs), "distinct": len(distinct),
             "cached": len(distinct) - len(todo), "simulated": len(todo), "failed": failed,
             "workers": workers if todo else 0, "wall_time": time.perf_counter() - started}
    return [done[key] for key in keys], stats


def _raise_failures(results):
    failed = [f"{r['label']}: {r['error']}" for r in results if "error" in r]
    if failed:
        raise SimulationError("; ".join(dict.fromkeys(failed)))


# --- extended against DTVA --------------------------------------------------------------------

def _mass(record, accounting, kind):
    if kind == "extended":
        return record["chamber_beta_vented_mass" if accounting == "chamber_beta_discharge"
                      else "supply_port_mass"]
    return record["chamber_beta_discharged_mass" if accounting == "chamber_beta_discharge"
                  else "supply_mass"]


def comparison_row(cycle, extended, dtva, *, accounting, specific_energy, supply_pressure,
                   ideal=None):
    """One case: extended against DTVA.

    Parameters
    ----------
    cycle : CaseCycle
    extended : dict
        A :func:`simulate_extended` record.
    dtva : dict
        A :func:`pneumo_twin.studies.runner.simulate_spec` record (constant p_s).
    ideal : dict, optional
        A :func:`simulate_extended` record of the same case with ``supply_model="ideal"``
        (DTVA through the co-simulation, same accounting as the extended run).
    accounting : {"chamber_beta_discharge", "supply_port"}
    specific_energy : float
        e_m [J/kg].
    supply_pressure : float
        The DTVA model's constant p_s (the machine's nominal), absolute [Pa].

    Returns
    -------
    dict
        ``case``, ``E_c_extended_J``, ``E_c_dtva_J``, ``E_ss_J``, ``overestimation_pct``
        (= 100 (E_ss - E_c_extended) / E_c_extended), ``overestimation_dtva_pct``,
        ``extended_vs_dtva_pct`` (= 100 (E_c_extended / E_c_dtva - 1)), with ``ideal``
        ``E_c_dtva_cosim_J``, ``air_mass_dtva_cosim_kg`` and ``extended_vs_dtva_cosim_pct``
        (like for like: same co-simulation and accounting, only the supply differs),
        ``E_c_extended_cycle_record_J`` (with machine.py's cycle-record mass); masses
        ``air_mass_extended_kg``, ``air_mass_dtva_kg``, ``steady_state_mass_kg``,
        ``supply_port_mass_*_kg``, ``chamber_beta_mass_*_kg`` (extended: vented),
        ``chamber_beta_cycle_record_mass_extended_kg``,
        ``chamber_beta_recirculated_mass_extended_kg``, ``regulator_inflow_per_cycle_kg``
        (taken from p_d in the periodic cycle); pressures [Pa abs]
        ``p_s_min_Pa``, ``p_s_mean_Pa``, ``p_s_max_Pa`` (network, valve inlet),
        ``p_s_held_min_Pa``, ``p_s_held_mean_Pa`` (filtered, what the unit held),
        ``vessel_pressure_min_Pa``, ``vessel_pressure_mean_Pa``, ``p_s_dtva_Pa``,
        ``start_beta_pressure_*_Pa``, ``residual_beta_pressure_*_Pa``; times [s]
        ``period_*_s``, ``forward_motion_time_*_s``; ``v_p_simulated_*_m_s``; ``t_r``,
        ``tau_pbeta_s``; the run's ``cycles_extended``, ``periodic``, ``periodicity_change``,
        ``mass_balance_error_kg``, ``grid_spacing_m``, ``time_step_s``,
        ``supply_filter_time_s``, ``coupling_interval_s``.
    """
    if accounting not in ACCOUNTINGS:
        raise DomainError("accounting", accounting, "one of " + ", ".join(ACCOUNTINGS))
    for record in (extended, dtva):
        if "error" in record:
            raise SimulationError(f"{cycle.label}: {record['error']}")
    m_ext = _mass(extended, accounting, "extended")
    m_dtva = _mass(dtva, accounting, "dtva")
    m_ss = dtva["steady_state_mass"][accounting]
    e_ext, e_dtva, e_ss = (specific_energy * m for m in (m_ext, m_dtva, m_ss))
    row = {
        "case": cycle.label, "end_stop_pct": cycle.end_stop_pct,
        "v_p_label_m_s": cycle.velocity_label, "dwell_s": cycle.dwell_time,
        "accounting": accounting, "specific_energy_J_per_kg": specific_energy,
        "air_mass_extended_kg": m_ext, "air_mass_dtva_kg": m_dtva,
        "steady_state_mass_kg": m_ss,
        "E_c_extended_J": e_ext, "E_c_dtva_J": e_dtva, "E_ss_J": e_ss,
        "overestimation_pct": 100.0 * (e_ss - e_ext) / e_ext,
        "overestimation_dtva_pct": 100.0 * (e_ss - e_dtva) / e_dtva,
        "extended_vs_dtva_pct": 100.0 * (e_ext / e_dtva - 1.0),
        "supply_port_mass_extended_kg": extended["supply_port_mass"],
        "supply_port_mass_dtva_kg": dtva["supply_mass"],
        "chamber_beta_mass_extended_kg": extended["chamber_beta_vented_mass"],
        "chamber_beta_mass_dtva_kg": dtva["chamber_beta_discharged_mass"],
        "chamber_beta_cycle_record_mass_extended_kg": extended["chamber_beta_discharge_mass"],
        "chamber_beta_recirculated_mass_extended_kg": extended["chamber_beta_recirculated_mass"],
        "E_c_extended_cycle_record_J": specific_energy * (
            extended["chamber_beta_discharge_mass"] if accounting == "chamber_beta_discharge"
            else extended["supply_port_mass"]),
        "regulator_inflow_per_cycle_kg": extended["regulator_inflow_mass"],
        "p_s_min_Pa": extended["p_s_min"], "p_s_mean_Pa": extended["p_s_mean"],
        "p_s_max_Pa": extended["p_s_max"],
        "p_s_held_min_Pa": extended["p_s_held_min"],
        "p_s_held_mean_Pa": extended["p_s_held_mean"],
        "vessel_pressure_min_Pa": extended["vessel_pressure_min"],
        "vessel_pressure_mean_Pa": extended["vessel_pressure_mean"],
        "p_s_dtva_Pa": supply_pressure,
        "start_beta_pressure_extended_Pa": extended["start_beta_pressure"],
        "start_beta_pressure_dtva_Pa": dtva["start_chamber_pressure_beta"],
        "residual_beta_pressure_extended_Pa": extended["residual_beta_pressure"],
        "residual_beta_pressure_dtva_Pa": dtva["residual_chamber_pressure_beta"],
        "period_extended_s": extended["period"], "period_dtva_s": dtva["period"],
        "forward_motion_time_extended_s": extended["forward_motion_time"],
        "forward_motion_time_dtva_s": dtva["forward_motion_time"],
        "v_p_simulated_extended_m_s": extended["max_forward_velocity"],
        "v_p_simulated_dtva_m_s": dtva["max_forward_velocity"],
        "t_r": dtva["t_r"], "tau_pbeta_s": dtva["tau_pbeta"],
        "cycles_extended": extended["cycles"], "periodic": extended["periodic"],
        "periodicity_change": extended["periodicity_change"],
        "mass_balance_error_kg": extended["mass_balance_error"],
        "grid_spacing_m": extended["grid_spacing"], "time_step_s": extended["time_step"],
        "supply_filter_time_s": extended["supply_filter_time"],
        "coupling": extended["coupling"],
        "coupling_interval_s": extended["coupling_interval"],
        "cached": bool(extended.get("cached", False)),
        "elapsed_s": extended["elapsed"],
    }
    if ideal is not None:
        if "error" in ideal:
            raise SimulationError(f"{cycle.label} (ideal supply): {ideal['error']}")
        m_ideal = _mass(ideal, accounting, "extended")
        row["air_mass_dtva_cosim_kg"] = m_ideal
        row["E_c_dtva_cosim_J"] = specific_energy * m_ideal
        row["extended_vs_dtva_cosim_pct"] = 100.0 * (m_ext / m_ideal - 1.0)
        row["supply_port_mass_dtva_cosim_kg"] = ideal["supply_port_mass"]
    return row


@dataclass(frozen=True)
class ComparisonOutcome:
    """Rows and raw records of :func:`run_comparison`.

    Attributes
    ----------
    rows : list of dict
        :func:`comparison_row` per case.
    cycles : list of CaseCycle
    extended : list of dict
        The extended records, aligned with ``cycles``.
    dtva : list of dict
        The DTVA records (with a one-cycle ``trace``), aligned.
    ideal : list of dict
        The same cases through the co-simulation with the ideal supply, aligned.
    stats : dict
        ``extended`` (:func:`run_extended` stats) and ``dtva`` (the runner's RunStats).
    specific_energy : float
        e_m [J/kg].
    accounting : str
    """

    rows: list
    cycles: list
    extended: list
    dtva: list
    ideal: list
    stats: dict
    specific_energy: float
    accounting: str


def _dtva_results(plant, cycles, cache_dir, use_cache, workers):
    from pneumo_twin.studies.paper_sweep import TRACE_INTERVAL, paper_specs

    specs = paper_specs(plant, cycles, trace_interval=TRACE_INTERVAL)
    return run_specs([spec for _, spec in specs], cache_dir=cache_dir, use_cache=use_cache,
                     workers=1)


def run_comparison(plant, cases=EXTENDED_CASES, *, accounting="chamber_beta_discharge",
                   specific_energy=None, grid_spacing=PAPER_GRID_SPACING,
                   cache_dir=DEFAULT_CACHE_DIR, dtva_cache_dir=SWEEP_CACHE_DIR,
                   use_cache=True, workers=None, progress=None, **options):
    """Extended against DTVA for ``cases``.

    Parameters
    ----------
    plant : Plant
        The (calibrated) default plant or any plant with units for the cases' load cases
        and an extended supply on their machine.
    cases : iterable of str or CaseCycle
        Paper work cycles (default :data:`EXTENDED_CASES`).
    accounting : {"chamber_beta_discharge", "supply_port"}
    specific_energy : float, optional
        e_m [J/kg]; default the plant's compressor at p_d
        (:func:`pneumo_twin.studies.paper_sweep.specific_energy_of`).
    grid_spacing : float
        Pipe cell width of the extended model [m].
    cache_dir, dtva_cache_dir : path or None
        Caches of the extended runs and of the DTVA runs (the sweep's, shared with it).
    use_cache, workers, progress
        As :func:`run_extended`.
    **options
        Further :class:`ExtendedSpec` fields (``supply_filter_time``, ``cycle_tolerance``...).

    Returns
    -------
    ComparisonOutcome

    Raises
    ------
    DomainError
        Bad case or accounting; SimulationError when a run fails.
    """
    from pneumo_twin.studies.paper_sweep import specific_energy_of

    if accounting not in ACCOUNTINGS:
        raise DomainError("accounting", accounting, "one of " + ", ".join(ACCOUNTINGS))
    cycles = [case if isinstance(case, CaseCycle) else parse_case_label(case) for case in cases]
    if not cycles:
        raise DomainError("cases", list(cases), "at least one paper work cycle")
    built = extended_specs(plant, cycles, grid_spacing=grid_spacing, **options)
    ideal_specs = [spec for _, spec in extended_specs(plant, cycles, supply_model="ideal",
                                                      grid_spacing=grid_spacing, **options)]
    if specific_energy is None:
        specific_energy = specific_energy_of(plant)
    dtva, dtva_stats = _dtva_results(plant, cycles, dtva_cache_dir, use_cache, workers)
    records, stats = run_extended([spec for _, spec in built] + ideal_specs,
                                  cache_dir=cache_dir, use_cache=use_cache, workers=workers,
                                  progress=progress)
    _raise_failures(records)
    _raise_failures([dict(r, label=c.label) for c, r in zip(cycles, dtva)])
    extended, ideal = records[:len(built)], records[len(built):]
    rows = [comparison_row(cycle, ext, ref, accounting=accounting,
                           specific_energy=specific_energy,
                           supply_pressure=spec.machine.supply_pressure, ideal=same)
            for cycle, (_, spec), ext, ref, same in zip(cycles, built, extended, dtva, ideal)]
    return ComparisonOutcome(rows=rows, cycles=cycles, extended=extended, dtva=dtva,
                             ideal=ideal,
                             stats={"extended": stats, "dtva": dtva_stats.as_dict()},
                             specific_energy=specific_energy, accounting=accounting)


# --- grid study -------------------------------------------------------------------------------

LIVE_TICK = 0.02
"""Tick of the distribution node [s] (its default rate, 50 Hz): the network advances this
long per call, with one draw value per supply step."""


def network_timing(machine, draw, *, draw_interval, grid_spacing, distribution_pressure,
                   ambient, tick=LIVE_TICK, duration=None, repeats=2):
    """Time a machine's supply network alone under a replayed draw, as the distribution node
    advances it live.

    Parameters
    ----------
    machine : Machine
        Its extended supply (all its units' supply pipes).
    draw : array_like, shape (n,)
        One unit's draw at its valve inlet per block of ``draw_interval`` [kg/s] (a periodic
        record); unit j of the machine gets it shifted by j n / n_units blocks.
    draw_interval : float
        Block length of the record [s] (the coupling interval, the node's sample period).
    grid_spacing : float
        Pipe cell width [m]; the time step is ``supply_time_step(grid_spacing, draw_interval)``.
    distribution_pressure : float
        p_d, absolute [Pa].
    ambient : Ambient
    tick : float
        Network time advanced per call [s], a whole number of ``draw_interval`` (the node's
        tick, 20 ms); the draws are passed per supply step, as the node does.
    duration : float, optional
        Replayed time [s]; default the record's length.
    repeats : int
        Replays; the fastest is reported (the machine is shared: the slowest is noise).

    Returns
    -------
    dict
        ``grid_spacing`` [m], ``time_step`` [s], ``cells``, ``units``, ``simulated`` [s],
        ``wall``, ``cpu`` [s] of the advances (best replay), ``real_time_factor`` =
        simulated / wall [-] (above 1: faster than real time), ``real_time_factor_cpu`` =
        simulated / cpu [-] (the same on an idle core) and ``cpu_per_simulated_second`` =
        cpu / simulated [-].

    Notes
    -----
    The numba kernels are loaded by a short run before the first replay.
    """
    from pneumo_twin.models.supply_network import SupplyNetwork

    draw = np.asarray(draw, dtype=float)
    step = supply_time_step(grid_spacing, draw_interval)
    steps = int(round(draw_interval / step))
    per_tick = max(1, int(round(tick / draw_interval)))
    machine = dataclasses.replace(machine, supply_model="extended")
    count = len(machine.units)
    total = len(draw) if duration is None else int(round(duration / draw_interval))
    ticks = max(1, total // per_tick)
    shifts = [j * len(draw) // count for j in range(count)]
    flows = [np.repeat(np.roll(draw, -shift), steps) for shift in shifts]
    length = len(draw) * steps
    best_wall = best_cpu = math.inf
    cells = 0
    for replay in range(max(1, int(repeats)) + 1):
        supply = SupplyNetwork(machine, distribution_pressure=distribution_pressure,
                               ambient=ambient, grid_spacing=grid_spacing, time_step=step)
        cells = supply.cell_count
        wall = cpu = 0.0
        for n in range(ticks if replay else 2):       # replay 0: warm-up
            first = (n * per_tick * steps) % length
            index = (first + np.arange(per_tick * steps)) % length
            chunk = [flow[index] for flow in flows]
            w, c = time.perf_counter(), time.process_time()
            supply.advance(per_tick * steps * step, chunk)
            wall += time.perf_counter() - w
            cpu += time.process_time() - c
        if replay:
            best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
    simulated = ticks * per_tick * steps * step
    return {"grid_spacing": float(grid_spacing), "time_step": float(step), "cells": int(cells),
            "units": count, "simulated": simulated, "wall": best_wall, "cpu": best_cpu,
            "real_time_factor": simulated / best_wall if best_wall else math.inf,
            "real_time_factor_cpu": simulated / best_cpu if best_cpu else math.inf,
            "cpu_per_simulated_second": best_cpu / simulated}


def _interp_error(trace, reference):
    """RMS and max |difference| of the valve-inlet pressure of the last cycle [Pa]."""
    start = trace["cycle_starts"][-1]
    end = min(trace["cycle_end"] - start,
              reference["cycle_end"] - reference["cycle_starts"][-1])
    base = np.arange(0.0, end, RAW_TRACE_INTERVAL)
    own = np.interp(base, np.asarray(trace["raw_time"]) - start, trace["supply_pressure"])
    ref_start = reference["cycle_starts"][-1]
    theirs = np.interp(base, np.asarray(reference["raw_time"]) - ref_start,
                       reference["supply_pressure"])
    difference = own - theirs
    return float(np.sqrt(np.mean(difference ** 2))), float(np.abs(difference).max())


def recommended_grid(rows, limit_pct=LIVE_ERROR_LIMIT_PCT):
    """The coarsest grid whose per-cycle masses (both accountings) stay within ``limit_pct``
    of the finest grid [m], or None."""
    fine = [row for row in rows if row["error_vs_finest_max_pct"] is not None
            and row["error_vs_finest_max_pct"] < limit_pct]
    return max((row["grid_spacing_m"] for row in fine), default=None)


def grid_study(plant, label="A_331", spacings=GRID_STUDY_SPACINGS, *,
               cache_dir=DEFAULT_CACHE_DIR, use_cache=True, workers=None, progress=None,
               live_machine=None, timing=True, **options):
    """The per-cycle air mass of one case with the extended model on several grids.

    Parameters
    ----------
    plant : Plant
    label : str
        The case (default A_331).
    spacings : sequence of float
        Grids [m]; the finest is the reference, and 0.01 m (the paper's) a second one when
        present. Each runs with its CFL-matched time step
        (:func:`~pneumo_twin.models.coupling.supply_time_step`).
    cache_dir, use_cache, workers, progress
        As :func:`run_extended`.
    live_machine : Machine, optional
        The machine whose network :func:`network_timing` times at each grid under the case's
        replayed draw (default the plant's first machine, as the distribution node runs it).
    timing : bool
        Run :func:`network_timing` (not cached: a measurement).
    **options
        Further :class:`ExtendedSpec` fields.

    Returns
    -------
    dict
        ``case``, ``reference_grid_spacing_m``, ``rows`` (per grid: ``grid_spacing_m``,
        ``time_step_s``, ``cells``, ``cycles``, ``supply_port_mass_kg``,
        ``chamber_beta_mass_kg`` (periodic cycle), ``jitter_pct`` (largest change between the
        last two cycles), ``error_vs_10mm_*_pct`` and ``error_vs_finest_*_pct`` for both
        accountings (signed) and ``error_vs_finest_max_pct`` (largest |.|),
        ``p_s_rms_difference_Pa``, ``p_s_max_difference_Pa`` (valve-inlet pressure of the
        periodic cycle against the finest grid), ``p_s_min_Pa``, ``p_s_max_Pa``, the network
        cost inside the co-simulation ``cosim_network_cpu_per_s``,
        ``cosim_network_real_time_factor``, ``cosim_cpu_per_s`` (whole co-simulation), and
        with ``timing`` the live machine's ``live_*`` figures of :func:`network_timing`),
        ``recommended_grid_spacing_m`` (:func:`recommended_grid`), ``limit_pct``,
        ``records`` (the raw extended records), ``stats``.
    """
    cycle = parse_case_label(label)
    spacings = sorted({float(s) for s in spacings}, reverse=True)
    if not spacings:
        raise DomainError("spacings", spacings, "at least one grid spacing [m]")
    built = [spec for dx in spacings
             for _, spec in extended_specs(plant, [cycle], grid_spacing=dx, **options)]
    records, stats = run_extended(built, cache_dir=cache_dir, use_cache=use_cache,
                                  workers=workers, progress=progress)
    _raise_failures(records)
    finest = records[-1]
    paper = next((r for r in records if abs(r["grid_spacing"] - PAPER_GRID_SPACING) < 1e-12),
                 None)
    keys = (("supply_port", "supply_port_mass"), ("chamber_beta", "chamber_beta_vented_mass"))

    def error(record, reference, key):
        if reference is None:
            return None
        return 100.0 * (record[key] / reference[key] - 1.0)

    machine = live_machine if live_machine is not None else plant.machines[0]
    draw = np.asarray(finest["trace"]["draw"][1:])
    rows = []
    for record in records:
        row = {"grid_spacing_m": record["grid_spacing"], "time_step_s": record["time_step"],
               "cells": record["cells"], "cycles": record["cycles"],
               "supply_port_mass_kg": record["supply_port_mass"],
               "chamber_beta_mass_kg": record["chamber_beta_vented_mass"]}
        last, before = record["per_cycle"][-1], record["per_cycle"][-2]
        row["jitter_pct"] = 100.0 * max(_relative_change(last[k], before[k]) for k in
                                        ("supply_port_mass", "chamber_beta_vented_mass"))
        for name, key in keys:
            row[f"error_vs_10mm_{name}_pct"] = error(record, paper, key)
            row[f"error_vs_finest_{name}_pct"] = error(record, finest, key)
        row["error_vs_finest_max_pct"] = max(abs(row[f"error_vs_finest_{n}_pct"])
                                             for n, _ in keys)
        rms, worst = _interp_error(record["trace"], finest["trace"])
        row["p_s_rms_difference_Pa"], row["p_s_max_difference_Pa"] = rms, worst
        row["p_s_min_Pa"], row["p_s_max_Pa"] = record["p_s_min"], record["p_s_max"]
        row["cosim_network_cpu_per_s"] = record["network_cpu"] / record["network_simulated"]
        row["cosim_network_real_time_factor"] = (record["network_simulated"]
                                                 / record["network_wall"])
        row["cosim_cpu_per_s"] = record["elapsed_cpu"] / record["duration"]
        if timing:
            live = network_timing(machine, draw, draw_interval=record["coupling_interval"],
                                  grid_spacing=record["grid_spacing"],
                                  distribution_pressure=plant.distribution_pressure,
                                  ambient=plant.ambient)
            row.update({f"live_{k}": v for k, v in live.items() if k != "grid_spacing"})
        rows.append(row)
    return {"case": cycle.label, "reference_grid_spacing_m": finest["grid_spacing"],
            "live_machine": machine.name if timing else None,
            "live_units": len(machine.units) if timing else None,
            "rows": rows, "recommended_grid_spacing_m": recommended_grid(rows),
            "limit_pct": LIVE_ERROR_LIMIT_PCT, "records": records, "stats": stats}


# --- filter study -----------------------------------------------------------------------------

def filter_study(plant, cases=EXTENDED_CASES, filter_times=FILTER_STUDY_TIMES, *,
                 accounting="chamber_beta_discharge", specific_energy=None,
                 grid_spacing=PAPER_GRID_SPACING, cache_dir=DEFAULT_CACHE_DIR, use_cache=True,
                 workers=None, progress=None, **options):
    """E_c of the extended model at several supply-filter time constants.

    Parameters
    ----------
    plant : Plant
    cases : iterable of str
    filter_times : sequence of float
        Time constants of the coupling's valve-inlet pressure filter [s].
    accounting, specific_energy, grid_spacing, cache_dir, use_cache, workers, progress
        As :func:`run_comparison`.

    Returns
    -------
    list of dict
        Per case and time constant: ``case``, ``supply_filter_time_s``, ``air_mass_kg``,
        ``E_c_J``, ``supply_port_mass_kg``, ``p_s_held_min_Pa``, ``change_vs_default_pct``
        (against machine.py's default time constant, None when it is not among them).
    """
    from pneumo_twin.studies.paper_sweep import specific_energy_of

    cycles = [parse_case_label(case) for case in cases]
    if specific_energy is None:
        specific_energy = specific_energy_of(plant)
    built = [(cycle, tau, spec) for cycle in cycles for tau in filter_times
             for _, spec in extended_specs(plant, [cycle], grid_spacing=grid_spacing,
                                           coupling="filter",
                                           coupling_interval=DEFAULT_COUPLING_INTERVAL,
                                           supply_filter_time=float(tau),
                                           **options)]
    records, _ = run_extended([spec for *_, spec in built], cache_dir=cache_dir,
                              use_cache=use_cache, workers=workers, progress=progress)
    _raise_failures(records)
    rows = []
    for (cycle, tau, _), record in zip(built, records):
        mass = _mass(record, accounting, "extended")
        rows.append({"case": cycle.label, "supply_filter_time_s": float(tau),
                     "air_mass_kg": mass, "E_c_J": specific_energy * mass,
                     "supply_port_mass_kg": record["supply_port_mass"],
                     "p_s_held_min_Pa": record["p_s_held_min"]})
    for row in rows:
        default = [r for r in rows if r["case"] == row["case"]
                   and abs(r["supply_filter_time_s"] - DEFAULT_SUPPLY_FILTER_TIME) < 1e-12]
        row["change_vs_default_pct"] = (100.0 * (row["E_c_J"] / default[0]["E_c_J"] - 1.0)
                                        if default else None)
    return rows


# --- figures and tables: studies/extended_report.py -----------------------------------------

from pneumo_twin.studies.extended_report import (FIGURE_NUMBERS, comparison_figure,  # noqa: E402
                                                 grid_figure, markdown_report,
                                                 supply_pressure_figure)
