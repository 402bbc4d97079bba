"""The work cycle of an actuation unit, run to periodic steady state (paper Section 3).

Offers:

- ``WorkCycleController``: the valve command of the cycle, a ``ValveController`` driven by the
  model's end-stop events.
- ``simulate_work_cycle``: run cycles through ``ActuationUnitModel.advance`` until the cycle is
  periodic and return the periodic one.
- ``CycleResult``: its time histories, air masses, times and velocities.

The traditional steady-state air mass of a full charge and discharge of both sides (the
denominator of the paper's energy ratio E_r) is
:func:`pneumo_twin.physics.energy.steady_state_air_mass` with ``accounting="supply_port"``.

Phase timing
------------
A cycle starts at the forward switch (u: 0 -> 1) with the piston resting on the rear end-stop
and ends at the next forward switch:

1. forward motion: from the forward switch to the first contact with the forward end-stop
   (x = s); its length is the forward motion time;
2. dwell: u stays 1 for t_d after that contact; then u switches to 0 (backward switch);
3. backward motion: from the backward switch to the first contact with the rear end-stop
   (x = 0); its length is the backward motion time;
4. stop: u stays 0 for t_s after that contact; then the next cycle starts.

The period is the sum of the four. Contacts after a rebound (a release and a new contact in the
same phase) do not restart the dwell or stop timers. The switches are hit exactly by the
integrator, and the contacts are located inside its steps, so the phase timing does not depend
on the block length.

Periodic steady state
---------------------
Cycle k is periodic when, against cycle k - 1, (i) the supply-port mass changed by less than
``tolerance`` relative, and (ii) the state at its start changed by less than ``tolerance`` in
the normalised max-norm (pressures over p_s, temperatures over T_a, position over s, velocity
over 1 m/s).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.actuation_unit import SAMPLE_COLUMNS, ActuationUnitModel, AirTotals
from pneumo_twin.models.parameters import ActuationUnit, Ambient
from pneumo_twin.physics.valve_flow import LAMINAR_RATIO_GAP

__all__ = ["WorkCycleController", "simulate_work_cycle", "CycleResult"]


class WorkCycleController:
    """Valve command u of the forward / dwell / backward / stop cycle (a ``ValveController``).

    Parameters
    ----------
    dwell_time : float
        Dwell t_d at the forward end-stop >= 0 [s].
    stop_time : float
        Stop t_s at the rear end-stop >= 0 [s].
    start_time : float
        Time of the first forward switch [s]; u = 0 before it.
    cycles : int, optional
        Play this many cycles, then keep u = 0: the last cycle ends ``stop_time`` after its
        rear contact (``end_time``), where the next forward switch would have been. None:
        without end.

    Notes
    -----
    The command is a function of the switches and contacts seen so far; ``rewind`` restores
    an earlier history when the model moves its integrator back (see ``ValveController``).
    """

    def __init__(self, dwell_time: float, stop_time: float, start_time: float = 0.0,
                 cycles: int | None = None):
        for name, value in (("work_cycle.dwell_time", dwell_time),
                            ("work_cycle.stop_time", stop_time)):
            if not (math.isfinite(value) and value >= 0.0):
                raise DomainError(name, value, ">= 0 s")
        if cycles is not None and int(cycles) < 1:
            raise DomainError("cycles", cycles, ">= 1 or None")
        self.dwell_time = float(dwell_time)
        self.stop_time = float(stop_time)
        self.cycles = None if cycles is None else int(cycles)
        self._state = {
            "phase": "waiting", "command": 0.0, "next_time": float(start_time),
            "next_command": 1.0, "forward_switch_times": [], "backward_switch_times": [],
            "front_contact_times": [], "rear_contact_times": [], "end_time": math.inf,
        }
        self._history = []
        self._end_taken = False

    @property
    def phase(self) -> str:
        """Current phase: waiting, forward, dwell, backward or stop."""
        return self._state["phase"]

    @property
    def forward_switch_times(self) -> list[float]:
        """Times of the forward switches so far [s]; cycle k starts at entry k."""
        return tuple(self._state["forward_switch_times"])

    @property
    def backward_switch_times(self) -> list[float]:
        """Times of the backward switches so far [s]."""
        return tuple(self._state["backward_switch_times"])

    @property
    def front_contact_times(self) -> list[float]:
        """Times of the forward end-stop contacts that ended a forward motion [s]."""
        return tuple(self._state["front_contact_times"])

    @property
    def rear_contact_times(self) -> list[float]:
        """Times of the rear end-stop contacts that ended a backward motion [s]."""
        return tuple(self._state["rear_contact_times"])

    def _remember(self, time):
        self._history.append((time, {key: list(value) if isinstance(value, list) else value
                                     for key, value in self._state.items()}))

    def _catch_up(self, time):
        state = self._state
        while state["next_time"] <= time:
            switch_time = state["next_time"]
            self._remember(switch_time)
            state["command"] = state["next_command"]
            if state["command"] > 0.0:
                state["phase"] = "forward"
                state["forward_switch_times"].append(switch_time)
            else:
                state["phase"] = "backward"
                state["backward_switch_times"].append(switch_time)
            state["next_time"] = math.inf

    def command(self, time: float) -> float:
        """Command u in force at ``time`` [-]."""
        self._catch_up(time)
        return self._state["command"]

    def next_switch_time(self, time: float) -> float:
        """Next scheduled switch at or after ``time`` [s] (inf while a motion is under way)."""
        self._catch_up(time)
        return self._state["next_time"]

    def on_event(self, kind: str, time: float) -> None:
        """React to an end-stop event of the model: a contact ends a motion phase."""
        self._catch_up(time)
        state = self._state
        if kind == "front_contact" and state["phase"] == "forward":
            self._remember(time)
            state["phase"] = "dwell"
            state["front_contact_times"].append(time)
            state["next_time"] = time + self.dwell_time
            state["next_command"] = 0.0
        elif kind == "rear_contact" and state["phase"] == "backward":
            self._remember(time)
            state["phase"] = "stop"
            state["rear_contact_times"].append(time)
            if self.cycles is not None and len(state["forward_switch_times"]) >= self.cycles:
                state["end_time"] = time + self.stop_time     # no further cycle
            else:
                state["next_time"] = time + self.stop_time
                state["next_command"] = 1.0

    @property
    def end_time(self):
        """End of the last of ``cycles`` cycles [s] (inf until known, or without a limit)."""
        return self._state["end_time"]

    @property
    def end_taken(self):
        """True once ``take_end_markers`` handed the end of the played cycles out."""
        return self._end_taken

    def take_end_markers(self, until):
        """``[end_time]`` once the played cycles ended by ``until`` [s], else ``[]`` (the
        caller closes the last cycle there)."""
        if self._end_taken or self.end_time > until:
            return []
        self._end_taken = True
        return [self.end_time]

    def rewind(self, time: float) -> None:
        """Forget every switch and contact after ``time`` [s]."""
        while self._history and self._history[-1][0] > time:
            self._state = self._history.pop()[1]


@dataclass(frozen=True)
class CycleResult:
    """The periodic work cycle of one actuation unit.

    Time histories are on the sampling grid, with ``time`` relative to the cycle start.
    Masses [kg], energies [J], times [s], velocities [m/s], pressures absolute [Pa].

    Attributes
    ----------
    unit_name : str
        The unit.
    samples : ndarray
        Rows of ``SAMPLE_COLUMNS`` inside the cycle, time made relative to its start.
    events : tuple of Event
        The cycle's events (absolute times), from its forward switch to the next one.
    start_time : float
        Absolute time of the cycle's forward switch [s].
    period, forward_motion_time, dwell_time, backward_motion_time, stop_time : float
        Phase durations [s] (Section "Phase timing" of the module).
    max_forward_velocity : float
        v_p, the largest velocity of the forward motion (impact included) [m/s].
    max_backward_velocity : float
        Largest speed of the backward motion [m/s].
    residual_chamber_pressure_beta : float
        p_cbeta at the end of the dwell (backward switch), absolute [Pa].
    residual_chamber_pressure_alpha : float
        p_calpha at the end of the stop (next forward switch), absolute [Pa].
    totals : AirTotals
        Per-cycle changes: supply-port mass per side, exhausted mass per side, throttle and
        chamber-outflow masses, heat, work, stored-mass changes.
    discharge_totals : AirTotals
        The same changes from the forward switch to the backward switch (forward motion and
        dwell: chamber beta discharging).
    cycles : int
        Cycles simulated, the periodic one included.
    state_change, mass_change : float
        Normalised change of the start state and relative change of the supply-port mass
        against the previous cycle [-].
    supply_pressure, supply_temperature : float
        p_s, absolute [Pa], and T_s [K] of the run.
    unit : ActuationUnit
        The parameters simulated (velocity targets resolved into conductances).
    """

    unit_name: str
    samples: np.ndarray = field(repr=False)
    events: tuple = field(repr=False)
    start_time: float
    period: float
    forward_motion_time: float
    dwell_time: float
    backward_motion_time: float
    stop_time: float
    max_forward_velocity: float
    max_backward_velocity: float
    residual_chamber_pressure_beta: float
    residual_chamber_pressure_alpha: float
    totals: AirTotals = field(repr=False)
    discharge_totals: AirTotals = field(repr=False)
    cycles: int
    state_change: float
    mass_change: float
    supply_pressure: float
    supply_temperature: float
    unit: ActuationUnit = field(repr=False)

    def column(self, name: str) -> np.ndarray:
        """One time history by its name in ``SAMPLE_COLUMNS`` (``time`` relative) [units there]."""
        return self.samples[:, SAMPLE_COLUMNS.index(name)]

    @property
    def time(self) -> np.ndarray:
        """Sample times from the cycle start [s]."""
        return self.samples[:, 0]

    @property
    def supply_mass(self) -> float:
        """Air mass drawn through the directional-valve supply port per cycle (section E) [kg]."""
        return self.totals.supply_mass

    @property
    def exhausted_mass_alpha(self) -> float:
        """Mass exhausted from side alpha per cycle [kg]."""
        return self.totals.exhausted_mass_alpha

    @property
    def exhausted_mass_beta(self) -> float:
        """Mass exhausted from side beta per cycle [kg]."""
        return self.totals.exhausted_mass_beta

    @property
    def chamber_beta_discharged_mass(self) -> float:
        """Mass that left chamber beta through its throttle orifice while it discharged, from
        the forward switch to the backward switch [kg] (the paper's discharged mass).

        Outflow later in the cycle (chamber beta pushing air back to a rippling supply while
        it refills) is not discharged to the ambient and does not count."""
        return self.discharge_totals.chamber_outflow_mass_beta

    @property
    def conservation_residual(self) -> float:
        """Supplied - exhausted - change of stored mass over the cycle [kg] (ideally 0)."""
        totals = self.totals
        return totals.supply_mass - totals.exhausted_mass - totals.stored_mass


def _normalised_state_change(current, previous, supply_pressure, ambient_temperature, stroke):
    scales = np.array([ambient_temperature, supply_pressure, ambient_temperature,
                       supply_pressure, stroke, 1.0, ambient_temperature, supply_pressure,
                       ambient_temperature, supply_pressure])
    return float(np.max(np.abs(current - previous) / scales))


def simulate_work_cycle(unit: ActuationUnit, ambient: Ambient | None = None, *,
                        supply_pressure: float = 7.1e5, supply_temperature: float | None = None,
                        tolerance: float = 1e-4, min_cycles: int = 2, max_cycles: int = 40,
                        output_interval: float | None = 1e-3, block_duration: float = 1.0,
                        max_motion_time: float = 30.0, relative_tolerance: float = 1e-5,
                        laminar_ratio_gap: float = LAMINAR_RATIO_GAP,
                        orifice_in_parallel: bool = False,
                        external_force: Callable[[float, float, float], float] | None = None,
                        force_block_duration: float = 1e-3,
                        return_supply_pressure: float | None = None) -> CycleResult:
    """Run the work cycle until it is periodic and return the periodic cycle.

    Parameters
    ----------
    unit : ActuationUnit
        The actuation unit; ``unit.work_cycle`` gives t_d, t_s and the stroke.
    ambient : Ambient, optional
        p_a, absolute [Pa], and T_a [K]; the standard ambient if omitted.
    supply_pressure : float
        p_s at the valve inlet, absolute [Pa], constant.
    supply_temperature : float, optional
        T_s [K]; T_a if omitted.
    tolerance : float
        Periodicity tolerance on the per-cycle supply mass and the start state [-].
    min_cycles : int
        Least number of cycles simulated (the first from rest never counts as periodic).
    max_cycles : int
        Most cycles before ``SimulationError``.
    output_interval : float or None
        Sampling interval of the time histories [s]; None for none.
    block_duration : float
        Length of the blocks passed to ``ActuationUnitModel.advance`` [s]; the result does not
        depend on it beyond round-off.
    max_motion_time : float
        A motion that has not reached its end-stop after this long is a stall [s].
    relative_tolerance : float
        Integrator tolerance [-].
    laminar_ratio_gap : float
        Width of the laminar branch of the flow function [-].
    orifice_in_parallel : bool
        Throttle orifices also pass inflow (``ActuationUnitModel``); False is Eq. 12.
    external_force : callable, optional
        ``external_force(time_in_cycle [s], position [m], velocity [m/s]) -> force [N]``,
        positive opposing the forward motion, on top of gravity and the force windows (Eq. 1);
        ``time_in_cycle`` counts from the last forward switch. Evaluated at the start of
        every block of ``force_block_duration`` and held over it.
    force_block_duration : float
        Block length used when ``external_force`` is given [s].
    return_supply_pressure : float, optional
        p_s of the return side, absolute [Pa]: the valve inlet pressure while side beta is
        supplied (backward motion and stop), as with a second regulator for the return
        stroke (``ActuationUnitModel.advance``); None: ``supply_pressure`` for both sides.

    Returns
    -------
    CycleResult
        The periodic cycle.

    Raises
    ------
    DomainError
        For bad arguments (negative dwell, non-positive block duration, ...).
    SimulationError
        For a stall or no periodic steady state within ``max_cycles``.

    Notes
    -----
    The unit starts at rest on the rear end-stop with side beta at p_s and side alpha at p_a;
    the first forward switch is at t = 0. See the module notes for the phase timing and the
    periodicity test.
    """
    ambient = ambient if ambient is not None else Ambient()
    supply_temperature = ambient.temperature if supply_temperature is None else supply_temperature
    if not (math.isfinite(block_duration) and block_duration > 0.0):
        raise DomainError("block_duration", block_duration, "> 0 s")
    if not (math.isfinite(tolerance) and 0.0 < tolerance < 1.0):
        raise DomainError("tolerance", tolerance, "in (0, 1)")
    if int(max_cycles) < max(2, int(min_cycles)):
        raise DomainError("max_cycles", max_cycles, f">= max(2, min_cycles = {min_cycles})")
    work_cycle = unit.work_cycle
    controller = WorkCycleController(work_cycle.dwell_time, work_cycle.stop_time)
    model = ActuationUnitModel(unit, ambient, supply_pressure=(
                                   supply_pressure if return_supply_pressure is None
                                   else return_supply_pressure),
                               supply_temperature=supply_temperature, valve_command=0.0,
                               relative_tolerance=relative_tolerance,
                               laminar_ratio_gap=laminar_ratio_gap,
                               orifice_in_parallel=orifice_in_parallel)
    stroke = model.stroke
    blocks, events, starts = [], [], []
    previous = None
    evaluated = 0
    last_progress = 0.0
    phase_limit = max_motion_time + work_cycle.dwell_time + work_cycle.stop_time
    force = 0.0
    if external_force is not None:
        if not (math.isfinite(force_block_duration) and force_block_duration > 0.0):
            raise DomainError("force_block_duration", force_block_duration, "> 0 s")
        block_duration = min(block_duration, force_block_duration)
    while True:
        if external_force is not None:
            cycle_time = model.time - (starts[-1].time if starts else 0.0)
            state = model.state
            force = float(external_force(cycle_time, state[4], state[5]))
        block = model.advance(block_duration, controller, supply_pressure, supply_temperature,
                              output_interval, external_force=force,
                              return_supply_pressure=return_supply_pressure)
        blocks.append(block)
        for event in block.events:
            events.append(event)
            if event.kind == "valve_switch" or event.kind.endswith("contact"):
                last_progress = event.time
            if event.kind == "valve_switch" and event.valve_command > 0.0:
                starts.append(event)
        if model.time - last_progress > phase_limit:
            raise SimulationError(
                f"actuation unit {unit.name!r}: the piston reached no end-stop within "
                f"{max_motion_time:g} s of motion (phase {controller.phase!r} at "
                f"t = {model.time:.6g} s, x = {model.state[4]:.6g} m)")
        while len(starts) > evaluated + 1:
            start, end = starts[evaluated], starts[evaluated + 1]
            cycle_totals = end.totals.since(start.totals)
            evaluated += 1
            if previous is not None:
                previous_start, previous_totals = previous
                mass_change = (abs(cycle_totals.supply_mass - previous_totals.supply_mass)
                               / max(abs(cycle_totals.supply_mass), 1e-300))
                state_change = _normalised_state_change(start.state, previous_start.state,
                                                        supply_pressure, ambient.temperature,
                                                        stroke)
                if (evaluated >= min_cycles and mass_change < tolerance
                        and state_change < tolerance):
                    return _cycle_result(unit, blocks, events, start, end, cycle_totals,
                                         evaluated, state_change, mass_change,
                                         supply_pressure, supply_temperature)
                if evaluated >= max_cycles:
                    raise SimulationError(
                        f"actuation unit {unit.name!r}: no periodic steady state after "
                        f"{evaluated} cycles (mass change {mass_change:.3g}, state change "
                        f"{state_change:.3g}, tolerance {tolerance:g})")
            previous = (start, cycle_totals)
        if starts:
            keep_from = starts[evaluated].time
            blocks = [b for b in blocks if b.end_time >= keep_from]
            events = [e for e in events if e.time >= keep_from]


def _first(events, kind, after):
    for event in events:
        if event.kind == kind and event.time >= after:
            return event
    raise SimulationError(f"no {kind} event after t = {after:.6g} s")


def _cycle_result(unit, blocks, events, start, end, totals, cycles, state_change, mass_change,
                  supply_pressure, supply_temperature):
    first = next(k for k, event in enumerate(events) if event is start)
    last = next(k for k, event in enumerate(events) if event is end)
    cycle_events = tuple(events[first:last + 1])
    front = _first(cycle_events, "front_contact", start.time)
    backward = next(e for e in cycle_events
                    if e.kind == "valve_switch" and e.valve_command <= 0.0)
    rear = _first(cycle_events, "rear_contact", backward.time)
    rows = [block.samples for block in blocks if len(block.samples)]
    samples = np.concatenate(rows) if rows else np.empty((0, len(SAMPLE_COLUMNS)))
    inside = (samples[:, 0] >= start.time) & (samples[:, 0] <= end.time)
    samples = samples[inside].copy()
    samples[:, 0] -= start.time
    return CycleResult(
        unit_name=unit.name, samples=samples, events=cycle_events, start_time=start.time,
        period=end.time - start.time, forward_motion_time=front.time - start.time,
        dwell_time=backward.time - front.time, backward_motion_time=rear.time - backward.time,
        stop_time=end.time - rear.time, max_forward_velocity=front.velocity_range[1],
        max_backward_velocity=-rear.velocity_range[0],
        residual_chamber_pressure_beta=float(backward.state[7]),
        residual_chamber_pressure_alpha=float(end.state[1]), totals=totals,
        discharge_totals=backward.totals.since(start.totals), cycles=cycles,
        state_change=state_change, mass_change=mass_change, supply_pressure=supply_pressure,
        supply_temperature=supply_temperature, unit=unit)
