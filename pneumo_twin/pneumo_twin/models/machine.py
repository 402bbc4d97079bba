"""Offline co-simulation of one machine: its supply and its actuation units, coupled in blocks.

This is the paper's "extended model" (Section 4.2) run as a whole (issue 6) and the reference
that the ROS twin is compared with: the same models, the same work cycles and the same cycle
accounting, in one process and without ROS.

Offers:

- ``MachineCoSimulation``: one supply (:func:`~pneumo_twin.models.supply_network.build_supply`)
  and N :class:`~pneumo_twin.models.actuation_unit.ActuationUnitModel` s, each driven by a
  :class:`~pneumo_twin.models.work_cycle.WorkCycleController`, coupled by blocks of
  ``coupling_interval``.
- ``MachineResult``: per-unit per-cycle records, p_s(t) per unit, machine-wide mass balance.
- ``simulate_machine``: build, run for N cycles (or a duration), return the result.
- ``CycleTracker`` and ``CycleRecord``: cut the event stream of one unit into work cycles (the
  actuator node uses the same tracker, so the twin and this model count alike).
- ``EnergyReference``, ``energy_reference``, ``cycle_energy_figures``: E_c, E_ss, E_r,
  tau_pbeta, t_r of a cycle record.
- ``resolve_unit``, ``resolve_machine_units``: units with their velocity targets turned into
  conductances; ``initial_supply_state``: p_s and T_s before any draw.
- ``SupplyFilter``: the low-pass filter of the valve-inlet pressure held by the units.
- ``supply_time_step``, ``MAX_WAVE_SPEED``: the supply time step of a grid spacing.
- ``DEFAULT_COUPLING_INTERVAL``, ``DEFAULT_GRID_SPACING``.

Coupling
--------
Block by block: over a block of length ``h`` every unit advances with its supply inputs held;
then the supply advances over the same block with each unit's mean draw,
``(m_E(t + h) - m_E(t)) / h`` (the difference of the unit's cumulative supply-port mass over
the block, so the supply delivers exactly the mass the units drew). ``h`` is a whole number of
supply time steps (rounded to the nearest, at least one). Two ways to hold the supply
(``coupling``):

``line`` (the default; transmission-line coupling, as fluid-power co-simulation couples
components through their lines): a unit holds its supply pipe's *wave pressure* p_w (the
pipe-end pressure at zero draw, i.e. the wave arriving along the pipe) and the pipe's
characteristic impedance Z = a / A, and its valve inlet sees ``p_s = p_w - Z q``, solved with
the supply-way flow q inside every right-hand side
(:func:`~pneumo_twin.physics.components.line_coupled_supply_flow`). The unit's own draw thus
lowers its p_s at once, as the expansion wave it sends up the pipe does, and what it holds
from the network is the incoming wave only, which its own draw does not change to first order
(the Riemann invariant arriving from the interior is constant across the wave the end
sends). So the coupling is stable at any block length, and the block is a delay of the
incoming wave: per-cycle masses at the default 1 ms are within 0.15 % of 0.5 ms.

``filter``: a unit holds the valve-inlet pressure itself, through a first-order low-pass
filter of time constant ``supply_filter_time`` (``SupplyFilter``). Without the filter this
explicit coupling is unstable on the default plant at any block length: the end of a 2.4 m x
8 mm supply pipe answers a step of draw with an acoustic pressure step (``a / A`` = 6.8e6 Pa s/kg
at 293 K), and a directional valve near pressure equalisation changes its flow by more than
``A / a`` per pascal of p_s, so the held-pressure iteration has a gain above one and p_s
alternates block to block. The filter (default 100 ms) keeps the vessel and pipe pressure
drops and removes the acoustic swings; it also makes the coupling tolerant of the 10-40 ms
transport delay of the ROS twin, which uses it: on the default plant a delay of 10 to 40 ms
changes the per-cycle masses by less than 0.2 % with 100 ms, by up to 1.1 % with 50 ms
(``docs/interface.md``). Against ``line`` it misses the acoustic swings, and the per-cycle
supply-port masses of the default machine come out 0.2-0.8 % lower.

Work cycles (see :mod:`pneumo_twin.models.work_cycle`): a cycle runs from a forward switch to
the next; the forward, dwell, backward and stop durations come from the model's events.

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
from pneumo_twin.models.parameters import Plant
from pneumo_twin.models.supply_network import build_supply
from pneumo_twin.models.work_cycle import WorkCycleController
from pneumo_twin.physics.energy import (steady_state_air_mass, time_ratio, unit_time_ratio)

__all__ = [
    "CycleRecord", "CycleTracker", "EnergyReference", "energy_reference",
    "cycle_energy_figures", "resolve_unit", "resolve_machine_units", "initial_supply_state",
    "supply_time_step", "MachineCoSimulation",
    "MachineResult", "simulate_machine", "DEFAULT_COUPLING_INTERVAL", "DEFAULT_GRID_SPACING",
    "MAX_WAVE_SPEED", "DEFAULT_SUPPLY_FILTER_TIME", "SupplyFilter", "COUPLINGS",
    "DEFAULT_COUPLING", "DEFAULT_LINE_COUPLING_INTERVAL", "line_coupling_interval",
]

DEFAULT_COUPLING_INTERVAL = 2e-3
"""Coupling block of the co-simulation [s] (also the SupplyDraw sample period of the twin)."""

COUPLINGS = ("line", "filter")
"""How the units see the supply: ``line``, the supply pipe's wave pressure and impedance,
p_s = p_w - Z q solved with each unit's supply-way flow (transmission-line coupling); ``filter``,
the valve-inlet pressure held over a block through ``SupplyFilter`` (what the ROS twin does
across its transport delay)."""

DEFAULT_COUPLING = "line"

DEFAULT_LINE_COUPLING_INTERVAL = 1e-3
"""Longest coupling block of the line coupling [s]: the wave pressure is held over a block, so
the block is a delay; on the default plant per-cycle masses at 1 ms are within 0.15 % of
0.5 ms (2 ms: up to 1.1 %). See ``line_coupling_interval``."""


def line_coupling_interval(machine):
    """Default block of the line coupling [s]: ``DEFAULT_LINE_COUPLING_INTERVAL``, shortened to
    the one-way wave transit ``L / MAX_WAVE_SPEED`` of the shortest supply pipe.

    The held wave pressure must not lag the pipe's own reflections: a 0.1 m pipe (0.3 ms
    transit) coupled in 1 ms blocks gives 3.7 % too much air per cycle against the constant
    p_s it should approach, 0.03 % in 0.18 ms blocks.
    """
    interval = DEFAULT_LINE_COUPLING_INTERVAL
    if machine.supply_model == "extended":
        pipes = [unit.supply_pipe.length for unit in machine.units if unit.supply_pipe]
        if pipes:
            interval = min(interval, min(pipes) / MAX_WAVE_SPEED)
    return interval

DEFAULT_SUPPLY_FILTER_TIME = 0.1
"""Time constant of the valve-inlet pressure filter between supply and units [s] (see the
module notes)."""

DEFAULT_GRID_SPACING = 0.04
"""Cell width of the supply pipes in the twin [m]: four times the paper's 10 mm, which does not
run in real time on two cores; per-cycle masses within 0.02 % of 5 mm (``docs/extended.md``,
grid study)."""


MAX_WAVE_SPEED = 560.0
"""Largest |u| + a the supply time step is sized for [m/s]: a = 343 m/s at 293 K plus a flow
velocity up to about 217 m/s, which a filling chamber's draw reaches at the end of an 8 mm
supply pipe (the paper's 2e-5 s at 10 mm, Courant 1 at 500 m/s, is refused by the CFL check at
the default plant's unit_c)."""


def supply_time_step(grid_spacing, coupling_interval=DEFAULT_COUPLING_INTERVAL):
    """Largest supply time step <= ``grid_spacing / MAX_WAVE_SPEED`` that divides the coupling
    interval into whole steps [s].

    Parameters
    ----------
    grid_spacing : float
        Supply pipe cell width [m], > 0.
    coupling_interval : float
        Coupling block [s], > 0.
    """
    if not (math.isfinite(grid_spacing) and grid_spacing > 0):
        raise DomainError("grid_spacing", grid_spacing, "> 0 m")
    if not (math.isfinite(coupling_interval) and coupling_interval > 0):
        raise DomainError("coupling_interval", coupling_interval, "> 0 s")
    largest = grid_spacing / MAX_WAVE_SPEED
    return coupling_interval / math.ceil(coupling_interval / largest * (1.0 - 1e-12))


class SupplyFilter:
    """First-order low-pass filter of the valve-inlet pressure and temperature a unit holds.

    Parameters
    ----------
    time_constant : float
        tau [s], >= 0 (0: no filtering).
    pressure : float or ndarray
        Initial pressure, absolute [Pa].
    temperature : float or ndarray
        Initial temperature [K].

    Notes
    -----
    ``update(p, T, dt)`` moves the output by ``1 - exp(-dt / tau)`` of its distance to the
    input, the exact response of the filter to an input held over ``dt``.
    """

    def __init__(self, time_constant, pressure, temperature):
        if not (math.isfinite(time_constant) and time_constant >= 0):
            raise DomainError("supply_filter_time", time_constant, ">= 0 s")
        self.time_constant = float(time_constant)
        self.pressure = np.array(pressure, dtype=float) if np.ndim(pressure) else float(pressure)
        self.temperature = (np.array(temperature, dtype=float) if np.ndim(temperature)
                            else float(temperature))

    def update(self, pressure, temperature, dt):
        """Feed an input held over ``dt`` [s]; return the filtered ``(pressure, temperature)``."""
        if self.time_constant <= 0.0:
            weight = 1.0
        else:
            weight = -math.expm1(-max(dt, 0.0) / self.time_constant)
        self.pressure = self.pressure + weight * (pressure - self.pressure)
        self.temperature = self.temperature + weight * (temperature - self.temperature)
        return self.pressure, self.temperature


# --- cycle records --------------------------------------------------------------------------

@dataclass(frozen=True)
class CycleRecord:
    """One completed work cycle of one actuation unit.

    Masses [kg], times [s] (``start_time``/``end_time`` in model time), velocity [m/s],
    pressure absolute [Pa]. NaN where the cycle lacks the phase (for instance no front contact
    when the valve was switched back before the piston reached the end-stop).
    """

    unit: str
    cycle_index: int
    start_time: float
    end_time: float
    supply_port_mass: float
    chamber_alpha_discharge_mass: float
    chamber_beta_discharge_mass: float
    exhausted_mass: float
    forward_motion_time: float
    dwell_time: float
    backward_motion_time: float
    stop_time: float
    max_forward_velocity: float
    residual_beta_pressure: float

    @property
    def period(self):
        """Cycle duration [s]."""
        return self.end_time - self.start_time

    def air_mass(self, accounting="supply_port"):
        """m_c per the plant's accounting [kg]: ``supply_port`` or ``chamber_beta_discharge``."""
        if accounting == "supply_port":
            return self.supply_port_mass
        if accounting == "chamber_beta_discharge":
            return self.chamber_beta_discharge_mass
        raise DomainError("accounting", accounting, "supply_port or chamber_beta_discharge")


class CycleTracker:
    """Cut the event stream of one actuation unit into work cycles.

    Parameters
    ----------
    unit_name : str
        The unit (copied into the records).

    Notes
    -----
    A cycle starts at a forward valve switch (u > 0) and ends at the next one, or at
    :meth:`close` (a controller that stops after its last cycle). Inside it: the first front
    contact gives the forward motion time, the first backward switch the end of the dwell, the
    first rear contact after it the end of the backward motion (contacts after a rebound do not
    count). ``feed`` takes ``Event`` objects of ``ActuationUnitModel.advance`` in time order.
    """

    def __init__(self, unit_name):
        self.unit_name = unit_name
        self.cycle_index = 0
        self._start = None
        self._front = self._backward = self._rear = None

    @property
    def open(self):
        """True while a cycle has started and not ended."""
        return self._start is not None

    @property
    def start_time(self):
        """Model time of the open cycle's forward switch [s], NaN if none."""
        return self._start[0] if self._start is not None else math.nan

    def feed(self, events):
        """Consume events; return the ``CycleRecord`` s they complete (a list)."""
        done = []
        for event in events:
            if event.kind == "valve_switch" and event.valve_command > 0.0:
                if self._start is not None:
                    done.append(self._finish(event.time, event.totals))
                self._start = (event.time, event.totals)
                self._front = self._backward = self._rear = None
            elif self._start is None:
                continue
            elif event.kind == "front_contact":
                if self._front is None and self._backward is None:
                    self._front = event
            elif event.kind == "valve_switch":
                if self._backward is None:
                    self._backward = event
            elif event.kind == "rear_contact":
                if self._backward is not None and self._rear is None:
                    self._rear = event
        return done

    def close(self, time, totals):
        """End the open cycle at ``time`` [s] with cumulative ``totals``; the record or None."""
        if self._start is None:
            return None
        record = self._finish(time, totals)
        self._start = None
        self._front = self._backward = self._rear = None
        return record

    def _finish(self, time, totals):
        start_time, start_totals = self._start
        change = totals.since(start_totals)
        front, backward, rear = self._front, self._backward, self._rear
        nan = math.nan
        forward_time = front.time - start_time if front else nan
        dwell = backward.time - front.time if (front and backward) else nan
        backward_time = rear.time - backward.time if (backward and rear) else nan
        stop = time - rear.time if rear else nan
        if front is not None:
            v_p = front.velocity_range[1]
        elif backward is not None:
            v_p = backward.velocity_range[1]
        else:
            v_p = nan
        # Each chamber discharges while its side is at the exhaust: beta from the forward to
        # the backward switch, alpha from the backward switch to the end of the cycle.
        if backward is not None:
            beta_discharge = backward.totals.since(start_totals).chamber_outflow_mass_beta
            alpha_discharge = totals.since(backward.totals).chamber_outflow_mass_alpha
        else:
            beta_discharge = change.chamber_outflow_mass_beta
            alpha_discharge = nan
        self.cycle_index += 1
        return CycleRecord(
            unit=self.unit_name, cycle_index=self.cycle_index, start_time=float(start_time),
            end_time=float(time), supply_port_mass=change.supply_mass,
            chamber_alpha_discharge_mass=float(alpha_discharge),
            chamber_beta_discharge_mass=float(beta_discharge),
            exhausted_mass=change.exhausted_mass, forward_motion_time=float(forward_time),
            dwell_time=float(dwell), backward_motion_time=float(backward_time),
            stop_time=float(stop), max_forward_velocity=float(v_p),
            residual_beta_pressure=float(backward.state[7]) if backward else nan)


# --- energy of a cycle ----------------------------------------------------------------------

@dataclass(frozen=True)
class EnergyReference:
    """What the energy figures of one unit's cycles need.

    Attributes
    ----------
    specific_energy : float
        e_m = P_spec / rho_1 at the compressor's delivery pressure [J/kg].
    accounting : str
        ``supply_port`` or ``chamber_beta_discharge``.
    steady_state_mass : float
        m_ss of the traditional estimate at the nominal p_s, same accounting [kg].
    tau_pbeta : float
        Reference discharge time constant of chamber beta at the front end-stop (Eq. 33) [s].
    dwell_time : float
        Configured t_d [s], for t_r when a cycle has no measured dwell.
    """

    specific_energy: float
    accounting: str
    steady_state_mass: float
    tau_pbeta: float
    dwell_time: float

    @property
    def steady_state_energy(self):
        """E_ss = e_m m_ss [J]."""
        return self.specific_energy * self.steady_state_mass


def energy_reference(plant, machine, unit, specific_energy):
    """The ``EnergyReference`` of a resolved unit (orifice conductances set).

    Parameters
    ----------
    plant : Plant
        Ambient and accounting.
    machine : Machine
        Nominal supply pressure p_s (``machine.supply_pressure``), absolute [Pa].
    unit : ActuationUnit
        With both orifice conductances (:func:`resolve_machine_units`).
    specific_energy : float
        e_m at the compressor's delivery pressure [J/kg].
    """
    ambient = plant.ambient
    mass = steady_state_air_mass(unit, machine.supply_pressure, ambient.pressure,
                                 ambient.temperature, plant.accounting)
    tau, _ = unit_time_ratio(unit, ambient.temperature)
    return EnergyReference(float(specific_energy), plant.accounting, float(mass), float(tau),
                           float(unit.work_cycle.dwell_time))


def cycle_energy_figures(record, reference):
    """Energy figures of one cycle (Eq. 31, E_r, Eq. 33).

    Parameters
    ----------
    record : CycleRecord
    reference : EnergyReference

    Returns
    -------
    dict
        ``air_mass`` [kg], ``energy`` E_c [J], ``steady_state_energy`` E_ss [J],
        ``energy_ratio`` E_r [-], ``tau_pbeta`` [s], ``time_ratio`` t_r [-] (measured dwell,
        the configured one when the cycle has none).
    """
    mass = record.air_mass(reference.accounting)
    energy = reference.specific_energy * mass
    e_ss = reference.steady_state_energy
    dwell = record.dwell_time if math.isfinite(record.dwell_time) else reference.dwell_time
    return {
        "air_mass": mass, "energy": energy, "steady_state_energy": e_ss,
        "energy_ratio": energy / e_ss if e_ss > 0 else math.nan,
        "tau_pbeta": reference.tau_pbeta,
        "time_ratio": time_ratio(max(dwell, 0.0), reference.tau_pbeta),
    }


_RESOLVED = {}


def resolve_unit(machine, unit, ambient):
    """``unit`` with its velocity targets turned into orifice conductances.

    Resolved at the machine's nominal ``supply_pressure`` and ``supply_temperature``, so that
    the twin's actuator nodes and this model simulate the same parameters. Units that differ
    only by their name are resolved once per process.
    """
    from pneumo_twin.models.throttle_target import resolve_velocity_targets

    key = (dataclasses.replace(unit, name=""), ambient, machine.supply_pressure,
           machine.supply_temperature)
    try:
        resolved = _RESOLVED.get(key)
    except TypeError:          # an unhashable parameter set: no cache
        key, resolved = None, None
    if resolved is None:
        resolved = resolve_velocity_targets(unit, ambient,
                                            supply_pressure=machine.supply_pressure,
                                            supply_temperature=machine.supply_temperature)
        if key is not None:
            _RESOLVED[key] = resolved
    return dataclasses.replace(resolved, name=unit.name)


def resolve_machine_units(machine, ambient):
    """Every unit of ``machine`` through :func:`resolve_unit` (a tuple, configuration order)."""
    return tuple(resolve_unit(machine, unit, ambient) for unit in machine.units)


def initial_supply_state(machine, ambient):
    """``(pressure [Pa abs], temperature [K])`` at the valve inlets before any draw.

    Ideal supply: ``machine.supply_pressure`` and ``supply_temperature``; extended: the network's
    initial state, the regulator set pressure at the ambient temperature.
    """
    if machine.supply_model == "extended" and machine.regulator is not None:
        return float(machine.regulator.set_pressure), float(ambient.temperature)
    return float(machine.supply_pressure), float(machine.supply_temperature)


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
    def mass_balance_error(self):
        """Inflow - relief - exhausted - stored changes, whole machine [kg] (0 to round-off)."""
        return (self.regulator_inflow_mass - self.regulator_relief_mass
                - sum(self.unit_exhausted_mass.values()) - self.supply_stored_mass_change
                - sum(self.unit_stored_mass_change.values()))

    @property
    def coupling_error(self):
        """Mass delivered by the supply minus mass drawn by the units [kg] (0 to round-off)."""
        return (sum(self.unit_delivered_mass.values())
                - sum(self.unit_supply_mass.values()))

    def air_masses(self, unit, accounting="supply_port"):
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
    history_interval : float
        Sampling interval of the p_s history [s].
    relative_tolerance : float
        Integrator tolerance of the unit models [-].
    supply_options : dict, optional
        Further ``SupplyNetwork`` keywords.
    coupling : {"line", "filter"}
        How the units see the supply (``COUPLINGS``); ``supply_filter_time`` applies to
        ``filter`` only.

    Raises
    ------
    DomainError
        For a bad interval, a machine not in the plant or a bad supply option.
    """

    def __init__(self, plant: Plant, machine, *, coupling_interval=None,
                 supply_model=None, grid_spacing=DEFAULT_GRID_SPACING, time_step=None,
                 units=None, start_times=None,
                 supply_filter_time=DEFAULT_SUPPLY_FILTER_TIME, history_interval=0.01,
                 relative_tolerance=1e-5, supply_options=None, coupling=DEFAULT_COUPLING):
        if isinstance(machine, str):
            machine = _machine_by_name(plant, machine)
        if supply_model is not None and supply_model != machine.supply_model:
            machine = dataclasses.replace(machine, supply_model=supply_model)
        if coupling not in COUPLINGS:
            raise DomainError("coupling", coupling, "one of " + ", ".join(COUPLINGS))
        if coupling_interval is None:
            coupling_interval = line_coupling_interval(machine) if coupling == "line" \
                else DEFAULT_COUPLING_INTERVAL
        if not (math.isfinite(coupling_interval) and coupling_interval > 0):
            raise DomainError("coupling_interval", coupling_interval, "> 0 s")
        if not (math.isfinite(history_interval) and history_interval > 0):
            raise DomainError("history_interval", history_interval, "> 0 s")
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
        self.controllers = [WorkCycleController(unit.work_cycle.dwell_time,
                                                unit.work_cycle.stop_time, start_time=start)
                            for unit, start in zip(self.units, starts)]
        self.trackers = [CycleTracker(name) for name in names]
        self.records = {name: [] for name in names}
        self._initial_unit_stored = [model.totals.stored_mass for model in self.models]
        self._initial_supply_stored = float(self.supply.initial_stored_mass)
        self._history_every = max(1, int(round(history_interval / self.coupling_interval)))
        self._history_time = [0.0]
        self._history_pressure = [self._pressure.copy()]
        self._blocks = 0
        self._last_supply_block = None

    @property
    def time(self):
        """Simulated time [s]."""
        return self._blocks * self.coupling_interval

    @property
    def supply_pressure(self):
        """Per unit, the valve-inlet pressure of the coupling [Pa abs]: the filtered one the
        units hold (``filter``) or the network's at the end of the last block (``line``)."""
        return self._pressure

    def completed_cycles(self):
        """Fewest completed cycles over the units."""
        return min(len(records) for records in self.records.values())

    def advance(self, duration):
        """Advance the machine by ``duration`` [s] (rounded to whole coupling blocks)."""
        if not (math.isfinite(duration) and duration >= 0):
            raise DomainError("duration", duration, ">= 0 s")
        blocks = int(round(duration / self.coupling_interval))
        interval = self.coupling_interval
        draws = np.zeros(len(self.models))
        line = self.coupling == "line"
        held_impedance = np.zeros(len(self.models))
        for _ in range(blocks):
            if line:    # the pipes' incoming waves, p_s = p_w - Z q
                pressure, temperature, impedance = self.supply.line_coupling_state()
            else:       # the filtered valve-inlet pressure, held
                pressure, temperature, impedance = (self._pressure, self._temperature,
                                                    held_impedance)
            for j, (model, controller, tracker) in enumerate(
                    zip(self.models, self.controllers, self.trackers)):
                block = model.advance(interval, controller, float(pressure[j]),
                                      float(temperature[j]),
                                      supply_impedance=float(impedance[j]))
                draws[j] = (block.totals_end.supply_mass - block.totals_start.supply_mass) \
                    / interval
                if block.events:
                    self.records[tracker.unit_name].extend(tracker.feed(block.events))
            supply_block = self.supply.advance(interval, draws)
            self._last_supply_block = supply_block
            if line:
                self._pressure = supply_block.valve_inlet_pressure[:, -1].copy()
                self._temperature = supply_block.valve_inlet_temperature[:, -1].copy()
            else:
                self._pressure, self._temperature = self.filter.update(
                    supply_block.valve_inlet_pressure[:, -1],
                    supply_block.valve_inlet_temperature[:, -1], interval)
            self._blocks += 1
            if self._blocks % self._history_every == 0:
                self._history_time.append(self.time)
                self._history_pressure.append(self._pressure.copy())

    def run(self, cycles=None, duration=None, max_duration=600.0, chunk=0.1):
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

    def result(self):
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


def simulate_machine(plant, machine=None, *, cycles=None, duration=None, **options):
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
