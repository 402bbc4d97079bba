"""The actuation-unit model: 5/2 valve, throttle valves, pipes, cylinder and load (Eq. 1-24).

Offers:

- ``ActuationUnitModel``: the assembled 10-state model of one actuation unit, with block
  stepping (``advance``) for live and offline use alike.
- ``BlockResult``: what happened in one block: sampled time history, events, air totals.
- ``AirTotals``: cumulative air masses (supply port = section E, exhaust per side, throttles,
  chamber outflows), heat and boundary work, and the stored masses, at one instant.
- ``PortMasses``: both sides' supply-port and exhaust masses of such a record.
- ``Event``: a valve switch, an end-stop contact or an end-stop release.
- ``ValveController``: the protocol of a valve command that reacts to events (the work cycle).
- ``SAMPLE_COLUMNS``, ``STATE_NAMES``: the layout of samples and of the state y.

The model
---------
State y = [T_ca, p_ca, T_pa, p_pa, x, v, T_cb, p_cb, T_pb, p_pb] (Eq. 16): temperature and
absolute pressure of chamber and pipe on side alpha, piston position and velocity, the same on
side beta. Flows: Eq. 10-13 (ISO 6358 ways, throttle with check valve, 5/2 valve as two 3/2
ways: alpha supplied when u > 0, beta when u <= 0). Chambers and pipes: Eq. 2-9. Heat
exchange (Eq. 14-15): adiabatic, isothermal (temperature held exactly at the ambient one) or
convective with a heat-transfer coefficient h over the wall areas. Piston: Eq. 1 with
regularised Coulomb and viscous friction, gravity along the incline, force windows, and
inelastic end-stops at x = 0 and x = s.

Integration
-----------
``advance`` integrates a whole block inside compiled code (Rodas3, see
:mod:`pneumo_twin.models.unit_kernel`); the per-volume state is carried as mass and internal
energy, which conserves mass to round-off. Block boundaries do not cut the integrator's steps:
the integrator may run up to one step ahead of the block end and the returned state is its
dense output, so a run in blocks of 10 ms follows the same steps as a run in blocks of 1 s.
When the inputs of a block differ from the previous ones the integrator is moved back to the
block start and restarted. Valve switches requested by a ``ValveController`` are hit exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models import unit_kernel as kernel
from pneumo_twin.models.parameters import ActuationUnit, Ambient
from pneumo_twin.physics import chamber as chamber_physics
from pneumo_twin.physics.piston import FORCE_WINDOW_RAMP, STICTION_VELOCITY, gravity_force
from pneumo_twin.physics.valve_flow import LAMINAR_RATIO_GAP, check_valve_way
from pneumo_twin.validation import require_positive, require_range

__all__ = ["ActuationUnitModel", "BlockResult", "AirTotals", "PortMasses", "Event",
           "ValveController", "SAMPLE_COLUMNS", "STATE_NAMES", "EVENT_KINDS"]

STATE_NAMES = ("T_calpha", "p_calpha", "T_palpha", "p_palpha", "x", "v",
               "T_cbeta", "p_cbeta", "T_pbeta", "p_pbeta")
"""Names of the entries of the state y (Eq. 16), in order."""

SAMPLE_COLUMNS = (
    "time",
    "chamber_temperature_alpha", "chamber_pressure_alpha", "pipe_temperature_alpha",
    "pipe_pressure_alpha", "position", "velocity", "chamber_temperature_beta",
    "chamber_pressure_beta", "pipe_temperature_beta", "pipe_pressure_beta",
    "valve_flow_alpha", "throttle_flow_alpha", "valve_flow_beta", "throttle_flow_beta",
    "valve_command",
    "supply_mass_alpha", "supply_mass_beta", "exhausted_mass_alpha", "exhausted_mass_beta",
    "throttle_mass_alpha", "throttle_mass_beta", "chamber_outflow_mass_alpha",
    "chamber_outflow_mass_beta", "heat_alpha", "heat_beta", "work_alpha", "work_beta",
)
"""Columns of ``BlockResult.samples``: time [s]; y of Eq. 16 (K, Pa absolute, m, m/s); flows
q_dv (into the pipe) and q_tv (into the chamber) [kg/s]; the valve command [-]; cumulative
masses [kg], heat into the air [J] and boundary work p dV [J] since the last reset."""

EVENT_KINDS = ("valve_switch", "front_contact", "rear_contact", "front_release", "rear_release")
"""Kinds of ``Event``."""

_STATUS_EVENT = {
    kernel.STATUS_FRONT_CONTACT: "front_contact",
    kernel.STATUS_REAR_CONTACT: "rear_contact",
    kernel.STATUS_FRONT_RELEASE: "front_release",
    kernel.STATUS_REAR_RELEASE: "rear_release",
}
_HEAT_MODES = {"adiabatic": kernel.HEAT_ADIABATIC, "isothermal": kernel.HEAT_ISOTHERMAL,
               "convective": kernel.HEAT_CONVECTIVE}
_WINDOW_PHASES = {"always": 0.0, "forward": 1.0, "backward": 2.0}


@runtime_checkable
class ValveController(Protocol):
    """A valve command that changes at known times and reacts to the model's events.

    ``command(t)`` is the command u valid from ``t`` on [-]; ``next_switch_time(t)``, asked
    after ``command(t)``, the first time > t at which it changes, ``math.inf`` if none is
    scheduled [s];
    ``on_event(kind, t)`` is called at each end-stop contact or release (kinds in
    ``EVENT_KINDS``) as soon as the integrator finds it, which can be up to one step before
    the end of the block that contains it; ``rewind(t)`` must forget the events after ``t``
    (called when new block inputs force the integrator back to the block start).
    """

    def command(self, time: float) -> float: ...

    def next_switch_time(self, time: float) -> float: ...

    def on_event(self, kind: str, time: float) -> None: ...

    def rewind(self, time: float) -> None: ...


class PortMasses:
    """Both sides' masses through the valve's ports, for air bookkeeping records with the
    fields ``supply_mass_alpha``, ``supply_mass_beta``, ``exhausted_mass_alpha`` and
    ``exhausted_mass_beta`` [kg] (``AirTotals``, ``unit_lines.LinesTotals``)."""

    __slots__ = ()

    @property
    def supply_mass(self) -> float:
        """Mass drawn through the supply port, both sides [kg]."""
        return self.supply_mass_alpha + self.supply_mass_beta

    @property
    def exhausted_mass(self) -> float:
        """Mass exhausted, both sides [kg]."""
        return self.exhausted_mass_alpha + self.exhausted_mass_beta


@dataclass(frozen=True)
class AirTotals(PortMasses):
    """Cumulative air bookkeeping of one actuation unit since the model's last reset.

    Masses [kg], heat and work [J]. ``supply_mass_*`` passed the supply port of the
    directional valve (section E) towards side alpha or beta, net of any back-flow;
    ``exhausted_mass_*`` left through the exhaust port of that side, net of suction;
    ``throttle_mass_*`` is the net flow into the chamber; ``chamber_outflow_mass_*`` the
    gross flow out of the chamber through the throttle orifice; ``heat_*`` the heat into the
    air of chamber and pipe; ``work_*`` the boundary work p dV done by the chamber's air;
    ``stored_mass_*`` the mass in each volume at that instant (m = p V / (R T)).
    """

    time: float
    supply_mass_alpha: float
    supply_mass_beta: float
    exhausted_mass_alpha: float
    exhausted_mass_beta: float
    throttle_mass_alpha: float
    throttle_mass_beta: float
    chamber_outflow_mass_alpha: float
    chamber_outflow_mass_beta: float
    heat_alpha: float
    heat_beta: float
    work_alpha: float
    work_beta: float
    stored_mass_chamber_alpha: float
    stored_mass_pipe_alpha: float
    stored_mass_chamber_beta: float
    stored_mass_pipe_beta: float

    @classmethod
    def from_state(cls, time: float, state: np.ndarray) -> AirTotals:
        """Totals from the 22-slot integrator state at ``time`` [s]."""
        values = state.tolist()     # Python floats
        return cls(float(time), *values[kernel.N_CORE:kernel.N_STATE],
                   values[kernel.S_MASS_CHAMBER_ALPHA], values[kernel.S_MASS_PIPE_ALPHA],
                   values[kernel.S_MASS_CHAMBER_BETA], values[kernel.S_MASS_PIPE_BETA])

    @property
    def stored_mass(self) -> float:
        """Mass in the two chambers and the two pipes [kg]."""
        return (self.stored_mass_chamber_alpha + self.stored_mass_pipe_alpha
                + self.stored_mass_chamber_beta + self.stored_mass_pipe_beta)

    def since(self, earlier: AirTotals) -> AirTotals:
        """Changes from ``earlier`` to these totals, as an ``AirTotals`` of differences.

        ``time`` becomes the elapsed time [s]; ``stored_mass_*`` the change of stored mass.
        """
        return AirTotals(*(getattr(self, name) - getattr(earlier, name)
                           for name in self.__dataclass_fields__))


@dataclass(frozen=True)
class Event:
    """Something that happened at one instant.

    Attributes
    ----------
    time : float
        When [s].
    kind : str
        One of ``EVENT_KINDS``.
    valve_command : float
        Command u from this instant on [-].
    state : ndarray
        y of Eq. 16 right after the event (at a contact: x on the stop, v = 0).
    totals : AirTotals
        Cumulative totals at the event.
    velocity_range : tuple of float
        (min, max) piston velocity since the previous valve switch [m/s]; at a contact it
        includes the impact velocity.
    """

    time: float
    kind: str
    valve_command: float
    state: np.ndarray = field(repr=False)
    totals: AirTotals = field(repr=False)
    velocity_range: tuple


@dataclass(frozen=True)
class BlockResult:
    """What happened during one call of ``ActuationUnitModel.advance``.

    Attributes
    ----------
    start_time, end_time : float
        The block [s].
    samples : ndarray, shape (n, len(SAMPLE_COLUMNS))
        The time history on the grid k * output_interval inside (start, end] (the start time
        included for the first block after a reset); empty without an output interval.
    events : tuple of Event
        Events inside (start, end], in time order.
    totals_start, totals_end : AirTotals
        Cumulative totals at the block start and end.
    state : ndarray
        y of Eq. 16 at the block end.
    """

    start_time: float
    end_time: float
    samples: np.ndarray = field(repr=False)
    events: tuple
    totals_start: AirTotals = field(repr=False)
    totals_end: AirTotals = field(repr=False)
    state: np.ndarray = field(repr=False)

    def column(self, name: str) -> np.ndarray:
        """One sample column by its name in ``SAMPLE_COLUMNS`` (units there)."""
        return self.samples[:, SAMPLE_COLUMNS.index(name)]

    @property
    def time(self):
        """Sample times [s]."""
        return self.samples[:, 0]

    @property
    def change(self) -> AirTotals:
        """Totals accumulated during the block (``totals_end.since(totals_start)``)."""
        return self.totals_end.since(self.totals_start)

    @property
    def supply_mass(self) -> float:
        """Mass drawn through the supply port during the block [kg]."""
        return self.change.supply_mass


_NO_SAMPLES = np.empty((0, kernel.N_SAMPLE_COLUMNS))     # no output interval: nothing written


def _is_command_value(valve_command):
    return isinstance(valve_command, (int, float, np.integer, np.floating))


class ActuationUnitModel:
    """One actuation unit (Eq. 16-24) that keeps its state and advances in blocks.

    Parameters
    ----------
    unit : ActuationUnit
        Parameters; both throttle orifices need a sonic conductance (resolve velocity targets
        first with :func:`pneumo_twin.models.throttle_target.resolve_velocity_targets`).
    ambient : Ambient
        Ambient pressure p_a, absolute [Pa], and temperature T_a [K].
    supply_pressure : float
        Supply pressure p_s at the valve inlet for the initial state, absolute [Pa].
    supply_temperature : float, optional
        Supply temperature T_s [K]; the ambient temperature if omitted.
    valve_command : float
        Initial command u [-]; the unit starts at rest, at the rear end-stop for u <= 0 (side
        beta at p_s, side alpha at p_a) or at the forward end-stop for u > 0.
    relative_tolerance : float
        Local error tolerance of the integrator [-], in (0, 1e-2].
    laminar_ratio_gap : float
        Width of the laminar branch of the ISO 6358 flow function [-].
    stiction_velocity : float
        Stiction band of the regularised Coulomb friction [m/s].
    max_step : float
        Largest integration step [s].
    orifice_in_parallel : bool
        Let the throttle orifice pass inflow in parallel with the check valve (see
        :func:`pneumo_twin.physics.components.throttle_valve_flow`); False is Eq. 12 as
        published, where a chamber fills only to the pipe pressure minus the cracking pressure.
    force_window_ramp : float
        Travel over which a force window sets in and dies out [m]
        (:func:`pneumo_twin.physics.piston.force_window_weight`).

    Notes
    -----
    Isothermal mode holds every temperature at T_a. Convective mode exchanges
    ``h A (T_a - T)`` over the chamber wall (barrel and end faces, dead volume as an equivalent
    length) and the pipe wall.
    Force windows act over [start, end] fractions of the configured stroke, setting in over
    ``force_window_ramp`` across each inner edge; ``during`` is read against the valve command
    (forward: u > 0, backward: u <= 0).

    Raises
    ------
    DomainError
        For a missing orifice conductance, invalid ISO 6358 coefficients or a bad option.
    """

    def __init__(self, unit: ActuationUnit, ambient: Ambient | None = None, *,
                 supply_pressure: float = 7.1e5, supply_temperature: float | None = None,
                 valve_command: float = 0.0, relative_tolerance: float = 1e-5,
                 laminar_ratio_gap: float = LAMINAR_RATIO_GAP,
                 stiction_velocity: float = STICTION_VELOCITY, max_step: float = 0.02,
                 orifice_in_parallel: bool = False,
                 force_window_ramp: float = FORCE_WINDOW_RAMP):
        self.unit = unit
        self.ambient = ambient if ambient is not None else Ambient()
        require_range("relative_tolerance", relative_tolerance, gt=0.0, le=1e-2, unit="-")
        require_range("laminar_ratio_gap", laminar_ratio_gap, gt=0.0, le=0.1, unit="-")
        require_range("stiction_velocity", stiction_velocity, gt=0.0, le=1.0, unit="m/s")
        require_range("max_step", max_step, gt=0.0, le=1.0, unit="s")
        self.relative_tolerance = float(relative_tolerance)
        self.laminar_ratio_gap = float(laminar_ratio_gap)
        self.stiction_velocity = float(stiction_velocity)
        self.orifice_in_parallel = bool(orifice_in_parallel)
        require_range("force_window_ramp", force_window_ramp, gt=0.0, le=0.1, unit="m")
        self.force_window_ramp = float(force_window_ramp)
        self.parameters = self._pack_parameters(max_step)
        self.windows = self._pack_windows()
        self.counters = np.zeros(kernel.N_COUNTERS, dtype=np.int64)
        self.reset(valve_command=valve_command, supply_pressure=supply_pressure,
                   supply_temperature=supply_temperature)

    # -- construction ---------------------------------------------------------------------

    def _pack_parameters(self, max_step):
        unit = self.unit
        cylinder, load = unit.cylinder, unit.load
        parameters = np.zeros(kernel.N_PARAMETERS)
        parameters[kernel.P_AREA_ALPHA] = cylinder.area_alpha
        parameters[kernel.P_AREA_BETA] = cylinder.area_beta
        parameters[kernel.P_DEAD_VOLUME_ALPHA] = cylinder.dead_volume_alpha
        parameters[kernel.P_DEAD_VOLUME_BETA] = cylinder.dead_volume_beta
        parameters[kernel.P_MAX_STROKE] = cylinder.max_stroke
        parameters[kernel.P_STROKE] = unit.stroke
        parameters[kernel.P_PIPE_VOLUME_ALPHA] = unit.pipe_alpha.volume
        parameters[kernel.P_PIPE_VOLUME_BETA] = unit.pipe_beta.volume
        parameters[kernel.P_BORE] = cylinder.bore
        parameters[kernel.P_PIPE_WALL_AREA_ALPHA] = chamber_physics.pipe_wall_area(
            unit.pipe_alpha.length, unit.pipe_alpha.inner_diameter)
        parameters[kernel.P_PIPE_WALL_AREA_BETA] = chamber_physics.pipe_wall_area(
            unit.pipe_beta.length, unit.pipe_beta.inner_diameter)
        parameters[kernel.P_MOVING_MASS] = load.moving_mass
        parameters[kernel.P_COULOMB_FRICTION] = load.coulomb_friction
        parameters[kernel.P_VISCOUS_FRICTION] = load.viscous_friction
        parameters[kernel.P_STICTION_VELOCITY] = self.stiction_velocity
        parameters[kernel.P_GRAVITY_FORCE] = gravity_force(load.moving_mass, load.incline_deg)
        parameters[kernel.P_AMBIENT_PRESSURE] = self.ambient.pressure
        parameters[kernel.P_AMBIENT_TEMPERATURE] = self.ambient.temperature
        ways = (
            ("directional_valve", unit.directional_valve, kernel.P_VALVE, False),
            ("throttle_alpha.check_valve", unit.throttle_alpha.check_valve,
             kernel.P_CHECK_ALPHA, True),
            ("throttle_alpha.orifice", unit.throttle_alpha.orifice, kernel.P_ORIFICE_ALPHA,
             False),
            ("throttle_beta.check_valve", unit.throttle_beta.check_valve, kernel.P_CHECK_BETA,
             True),
            ("throttle_beta.orifice", unit.throttle_beta.orifice, kernel.P_ORIFICE_BETA, False),
        )
        for name, way, slot, with_cracking in ways:
            if way.sonic_conductance is None:
                raise DomainError(name + ".sonic_conductance", None,
                                  "> 0 m^3/(s Pa) (resolve the velocity target first)")
            check_valve_way(name, way.sonic_conductance, way.critical_pressure_ratio,
                            way.subsonic_index, way.cracking_pressure)
            parameters[slot] = way.sonic_conductance
            parameters[slot + 1] = way.critical_pressure_ratio
            parameters[slot + 2] = way.subsonic_index
            if with_cracking:
                parameters[slot + 3] = way.cracking_pressure
        parameters[kernel.P_HEAT_MODE] = _HEAT_MODES[unit.heat_exchange.mode]
        parameters[kernel.P_HEAT_TRANSFER_COEFFICIENT] = (
            unit.heat_exchange.heat_transfer_coefficient)
        parameters[kernel.P_LAMINAR_RATIO_GAP] = self.laminar_ratio_gap
        parameters[kernel.P_HELD_TEMPERATURE] = self.ambient.temperature
        parameters[kernel.P_RELATIVE_TOLERANCE] = self.relative_tolerance
        parameters[kernel.P_MAX_STEP] = max_step
        parameters[kernel.P_ORIFICE_IN_PARALLEL] = 1.0 if self.orifice_in_parallel else 0.0
        parameters[kernel.P_FORCE_WINDOW_RAMP] = self.force_window_ramp
        return parameters

    def _pack_windows(self):
        stroke = self.unit.stroke
        rows = [(window.force, window.start_fraction * stroke, window.end_fraction * stroke,
                 _WINDOW_PHASES[window.during])
                for window in self.unit.load.forces if window.end_fraction > window.start_fraction]
        return np.array(rows, dtype=float).reshape(len(rows), 4)

    def _scales(self, supply_pressure):
        parameters = self.parameters
        pressure = max(supply_pressure, 2.0 * self.ambient.pressure)
        temperature = self.ambient.temperature
        volume_alpha, volume_beta = chamber_physics.chamber_volumes(
            self.stroke, parameters[kernel.P_AREA_ALPHA], parameters[kernel.P_AREA_BETA],
            parameters[kernel.P_DEAD_VOLUME_ALPHA], parameters[kernel.P_DEAD_VOLUME_BETA],
            parameters[kernel.P_MAX_STROKE])
        volume_beta = (parameters[kernel.P_DEAD_VOLUME_BETA]
                       + parameters[kernel.P_AREA_BETA] * parameters[kernel.P_MAX_STROKE])
        volumes = (volume_alpha, parameters[kernel.P_PIPE_VOLUME_ALPHA], volume_beta,
                   parameters[kernel.P_PIPE_VOLUME_BETA])
        scales = np.empty(kernel.N_STATE)
        for slot, volume in zip((kernel.S_MASS_CHAMBER_ALPHA, kernel.S_MASS_PIPE_ALPHA,
                                 kernel.S_MASS_CHAMBER_BETA, kernel.S_MASS_PIPE_BETA), volumes):
            scales[slot] = chamber_physics.stored_mass(pressure, volume, temperature)
            scales[slot + 1] = chamber_physics.internal_energy(pressure, volume)
        scales[kernel.S_POSITION] = self.stroke
        scales[kernel.S_VELOCITY] = 1.0
        total_mass = chamber_physics.stored_mass(pressure, sum(volumes), temperature)
        total_energy = pressure * sum(volumes)
        scales[kernel.Q_SUPPLY_ALPHA:kernel.Q_HEAT_ALPHA] = total_mass
        scales[kernel.Q_HEAT_ALPHA:kernel.N_STATE] = total_energy
        return scales

    # -- state ----------------------------------------------------------------------------

    @property
    def stroke(self) -> float:
        """Configured stroke s [m]."""
        return float(self.unit.stroke)

    @property
    def time(self):
        """Time of the model [s] (the end of the last block)."""
        return self._public_time

    @property
    def state(self) -> np.ndarray:
        """y of Eq. 16 at ``time``: T [K], p absolute [Pa], x [m], v [m/s]."""
        return self._paper(self._state_at(self._public_time))

    @property
    def totals(self) -> AirTotals:
        """Cumulative ``AirTotals`` at ``time``."""
        return self._public_totals

    @property
    def valve_command(self) -> float:
        """The command u in force [-]."""
        return float(self._inputs[kernel.I_VALVE_COMMAND])

    @property
    def contact(self) -> int:
        """-1 resting on the rear end-stop, +1 on the forward one, 0 free [-]."""
        contact = kernel.interpolate_state(self._vectors, self._scalars, self._mode,
                                           self._mode_dense, self._public_time,
                                           np.empty(kernel.N_STATE))
        return int(contact)

    def _state_at(self, time):
        state = np.empty(kernel.N_STATE)
        kernel.interpolate_state(self._vectors, self._scalars, self._mode, self._mode_dense,
                                 time, state)
        return state

    def _paper(self, state):
        paper = np.empty(10)
        kernel.paper_state(state, self.parameters, paper)
        return paper

    def reset(self, *, time: float = 0.0, valve_command: float = 0.0,
              supply_pressure: float = 7.1e5, supply_temperature: float | None = None,
              state: np.ndarray | None = None) -> None:
        """Put the unit at rest, or in a given state, and zero the totals.

        Parameters
        ----------
        time : float
            Model time after the reset [s].
        valve_command : float
            Command u [-] in force from ``time`` on.
        supply_pressure : float
            p_s, absolute [Pa] (the resting state's supplied side is at p_s).
        supply_temperature : float, optional
            T_s [K], the ambient temperature if omitted.
        state : array_like, optional
            y of Eq. 16 (T [K], p absolute [Pa], x [m], v [m/s]); default: at rest on the end-
            stop that ``valve_command`` drives to, supplied side at p_s, the other at p_a,
            every temperature T_a. A position on a stop (x <= 0 or x >= s) starts in contact.
        """
        supply_temperature = (self.ambient.temperature if supply_temperature is None
                              else supply_temperature)
        require_positive("supply_pressure", supply_pressure, "Pa")
        require_positive("supply_temperature", supply_temperature, "K")
        ambient_pressure, ambient_temperature = self.ambient.pressure, self.ambient.temperature
        forward = float(valve_command) > 0.0
        if state is None:
            high, low = supply_pressure, ambient_pressure
            pressure_alpha, pressure_beta = (high, low) if forward else (low, high)
            paper = np.array([ambient_temperature, pressure_alpha, ambient_temperature,
                              pressure_alpha, self.stroke if forward else 0.0, 0.0,
                              ambient_temperature, pressure_beta, ambient_temperature,
                              pressure_beta])
        else:
            paper = np.array(state, dtype=float)
            if paper.shape != (10,):
                raise DomainError("state", state, "a sequence of 10 values (Eq. 16)")
            paper[4] = min(max(paper[4], 0.0), self.stroke)
        if self.parameters[kernel.P_HEAT_MODE] == kernel.HEAT_ISOTHERMAL:
            paper[[0, 2, 6, 8]] = ambient_temperature
        for index in (0, 1, 2, 3, 6, 7, 8, 9):
            require_positive("state." + STATE_NAMES[index], paper[index], "K or Pa")
        contact = -1 if paper[4] <= 0.0 else (1 if paper[4] >= self.stroke else 0)
        if contact:
            paper[5] = 0.0
        self._vectors = np.zeros((kernel.N_VECTORS, kernel.N_STATE))
        kernel.conservative_state(paper, self.parameters, self._vectors[kernel.V_Y])
        self._scalars = np.zeros(kernel.N_SCALARS)
        self._scalars[kernel.C_TIME] = time
        self._scalars[kernel.C_VALID_END] = time
        self._scalars[kernel.C_H_NEXT] = self.parameters[kernel.P_MAX_STEP]
        self._scalars[kernel.C_STALE] = 1.0
        self._scalars[kernel.C_RESTART] = 1.0
        self._mode = np.array([contact], dtype=np.int64)
        self._mode_dense = self._mode.copy()
        self._inputs = np.zeros(kernel.N_INPUTS)
        self._inputs[[kernel.I_VALVE_COMMAND, kernel.I_SUPPLY_PRESSURE,
                      kernel.I_SUPPLY_TEMPERATURE]] = (float(valve_command), supply_pressure,
                                                       supply_temperature)
        self._scales_array = self._scales(supply_pressure)
        self._side_pressures = (float(supply_pressure), float(supply_pressure))
        self._public_time = float(time)
        self._fresh = True
        self._sample_interval = 0.0
        self._sample_index = 0
        self._pending_events = []
        self._reset_velocity_tracker()
        self._public_totals = AirTotals.from_state(time, self._vectors[kernel.V_Y])

    def _reset_velocity_tracker(self):
        velocity = self._vectors[kernel.V_Y, kernel.S_VELOCITY]
        self._scalars[kernel.C_V_MAX] = velocity
        self._scalars[kernel.C_V_MIN] = velocity

    # -- stepping -------------------------------------------------------------------------

    def advance(self, duration: float, valve_command: float | ValveController,
                supply_pressure: float, supply_temperature: float,
                output_interval: float | None = None, external_force: float = 0.0,
                supply_impedance: float = 0.0,
                return_supply_pressure: float | None = None,
                supply_pressure_end: float | None = None) -> BlockResult:
        """Advance the model by one block with the given inputs.

        Parameters
        ----------
        duration : float
            Length of the block >= 0 [s].
        valve_command : float or ValveController
            Command u [-] held over the block, or a controller that switches it at exact
            times and reacts to end-stop events (the work cycle).
        supply_pressure : float
            Supply pressure p_s at the valve inlet over the block, absolute [Pa].
        supply_temperature : float
            Supply temperature T_s over the block [K].
        output_interval : float, optional
            Sampling interval of the returned time history [s]; samples lie on the grid
            k * output_interval. None: no samples (totals and events only).
        external_force : float, optional
            External force held over the block [N], positive opposing the forward motion, on
            top of gravity and the configured force windows (Eq. 1, F_ext). A force that is a
            function of time is applied block by block (short blocks where it varies fast).
        supply_impedance : float, optional
            Characteristic impedance Z = a / A of the supply line [Pa s/kg], >= 0. With Z > 0,
            ``supply_pressure`` is the line's wave pressure p_w and the valve inlet sees
            p_s = p_w - Z q (``physics.components.line_coupled_supply_flow``); 0: p_s held.
        return_supply_pressure : float, optional
            Supply pressure of the return side, absolute [Pa]: the valve inlet is at this
            pressure while u <= 0 (side beta supplied) and at ``supply_pressure`` while u > 0,
            as with a second, ideal regulator feeding the return stroke. Only the supplied
            side sees the valve inlet, so this is a per-side supply pressure; it switches
            exactly with the command. None: ``supply_pressure`` for both sides.
        supply_pressure_end : float, optional
            Supply (or wave) pressure at the block end, absolute [Pa]: the pressure varies
            linearly from ``supply_pressure`` at the block start to this value (a first-order
            hold; the integrator treats the time dependence, non-autonomous Rosenbrock form, and
            stops at the block end). A block that starts where the previous ramp ended
            continues without restarting the step size. None: held over the block.

        Returns
        -------
        BlockResult
            Samples, events and air totals of the block.

        Raises
        ------
        DomainError
            For a negative duration or a non-positive supply pressure or temperature.
        SimulationError
            When the integrator cannot continue (step size underflow).
        """
        if not (math.isfinite(duration) and duration >= 0.0):
            raise DomainError("duration", duration, ">= 0 s")
        require_positive("supply_pressure", supply_pressure, "Pa")
        require_positive("supply_temperature", supply_temperature, "K")
        if return_supply_pressure is not None:
            require_positive("return_supply_pressure", return_supply_pressure, "Pa")
        ramped = supply_pressure_end is not None
        if ramped:
            require_positive("supply_pressure_end", supply_pressure_end, "Pa")
            if return_supply_pressure is not None:
                raise DomainError("supply_pressure_end", supply_pressure_end,
                                  "None with a return_supply_pressure (held per side)")
        side_pressures = (supply_pressure, supply_pressure if return_supply_pressure is None
                          else float(return_supply_pressure))
        controller = None if _is_command_value(valve_command) else valve_command
        if controller is not None and not callable(getattr(controller, "command", None)):
            raise DomainError("valve_command", valve_command, "a number or a ValveController")
        start_time = self._public_time
        end_time = start_time + duration
        totals_start = self._public_totals
        samples = self._sample_buffer(duration, output_interval)
        inputs = self._inputs
        command = controller.command(start_time) if controller else float(valve_command)
        if not math.isfinite(external_force):
            raise DomainError("external_force", external_force, "a finite force in N")
        if not (math.isfinite(supply_impedance) and supply_impedance >= 0.0):
            raise DomainError("supply_impedance", supply_impedance, ">= 0 Pa s/kg")
        supply_changed = (side_pressures != self._side_pressures
                          or supply_temperature != inputs[kernel.I_SUPPLY_TEMPERATURE]
                          or external_force != inputs[kernel.I_EXTERNAL_FORCE]
                          or supply_impedance != inputs[kernel.I_SUPPLY_IMPEDANCE])
        if supply_changed or (controller is None and command != inputs[0]):
            if self._scalars[kernel.C_TIME] > start_time:
                kernel.rewind(self._vectors, self._scalars, self._mode, self._mode_dense,
                              start_time)
                self._pending_events = [event for event in self._pending_events
                                        if event.time <= start_time]
                if controller is not None:
                    controller.rewind(start_time)
                    command = controller.command(start_time)
            self._scalars[kernel.C_STALE] = 1.0
            # A ramp that starts where the last one ended, with temperature and impedance
            # moved a little at the block boundary, keeps its step size (the error control
            # rejects a step that does not fit); a jump of the pressure or command restarts.
            continues = (ramped and side_pressures == self._side_pressures
                         and (controller is not None or command == inputs[0]))
            if not continues:
                self._scalars[kernel.C_RESTART] = 1.0
            self._side_pressures = side_pressures
            inputs[kernel.I_SUPPLY_PRESSURE] = side_pressures[0 if command > 0.0 else 1]
            inputs[kernel.I_SUPPLY_TEMPERATURE] = supply_temperature
            inputs[kernel.I_EXTERNAL_FORCE] = external_force
            inputs[kernel.I_SUPPLY_IMPEDANCE] = supply_impedance
        rate = ((float(supply_pressure_end) - supply_pressure) / duration
                if ramped and duration > 0.0 else 0.0)
        if rate != inputs[kernel.I_SUPPLY_PRESSURE_RATE] or rate != 0.0:
            if self._scalars[kernel.C_TIME] > start_time:    # stepped beyond on the old ramp
                kernel.rewind(self._vectors, self._scalars, self._mode, self._mode_dense,
                              start_time)
                self._pending_events = [event for event in self._pending_events
                                        if event.time <= start_time]
                if controller is not None:
                    controller.rewind(start_time)
                    command = controller.command(start_time)
            inputs[kernel.I_SUPPLY_PRESSURE_RATE] = rate
            inputs[kernel.I_RAMP_TIME] = start_time
            inputs[kernel.I_RAMP_PRESSURE] = supply_pressure
            inputs[kernel.I_SUPPLY_PRESSURE] = supply_pressure
        if command != inputs[0]:
            self._switch(command)
        written = self._run_block(controller, end_time, ramped, samples, 0)
        if ramped:
            self._side_pressures = (float(supply_pressure_end),) * 2
        return self._end_block(start_time, end_time, samples[:written], totals_start)

    def _run_block(self, controller, end_time, ramped, samples, written):
        """Integrate to ``end_time`` [s], switching the valve at the controller's times and
        recording the end-stop events on the way; return the samples written so far."""
        inputs = self._inputs
        while True:
            if controller is not None:
                now = self._scalars[kernel.C_TIME]
                command = controller.command(now)
                if command != inputs[0]:
                    self._switch(command)
                switch_time = controller.next_switch_time(now)
                if switch_time <= now:
                    raise SimulationError(
                        f"actuation unit {self.unit.name!r}: the valve controller schedules a "
                        f"switch at t = {switch_time:.9g} s, not after t = {now:.9g} s")
            else:
                switch_time = math.inf
            if ramped:      # the next block's ramp differs: step to the block end, not beyond
                switch_time = min(switch_time, end_time)
            status, self._sample_index, count = kernel.advance_kernel(
                self._vectors, self._scalars, self._mode, self._mode_dense, self.parameters,
                self.windows, inputs, self._scales_array, end_time, switch_time,
                self._sample_interval, self._sample_index, samples[written:], self.counters)
            written += count
            if status == kernel.STATUS_END:
                return written
            if status == kernel.STATUS_SWITCH:
                # A switch past the block end waits for the next block, whose inputs may
                # still move the integrator back.
                if self._scalars[kernel.C_TIME] >= end_time:
                    return written
                continue
            self._kernel_event(status, controller)

    def _kernel_event(self, status, controller):
        """Record the end-stop event the kernel stopped at and tell the controller; raise
        when the integration failed."""
        if status == kernel.STATUS_FAILED:
            raise SimulationError(
                f"actuation unit {self.unit.name!r}: integration failed at "
                f"t = {self._scalars[kernel.C_TIME]:.9g} s (step size underflow)")
        kind = _STATUS_EVENT[status]
        self._record_event(kind)
        if controller is not None:
            controller.on_event(kind, self._scalars[kernel.C_TIME])

    def _end_block(self, start_time, end_time, samples, totals_start):
        """Close a block (or a stretch of blocks) at ``end_time`` [s]: its events, totals and
        ``BlockResult``."""
        self._public_time = end_time
        self._fresh = False
        events = ()
        if self._pending_events:
            events = tuple(event for event in self._pending_events if event.time <= end_time)
            self._pending_events = [event for event in self._pending_events
                                    if event.time > end_time]
        state = self._state_at(end_time)
        self._public_totals = AirTotals.from_state(end_time, state)
        return BlockResult(start_time, end_time, samples, events, totals_start,
                           self._public_totals, self._paper(state))

    # -- stretches of line-coupled blocks (models/line_stretch.py) ----------------------

    def stretch_ready(self, controller, wave_pressure: float, output_interval) -> bool:
        """Whether the next block can run in a compiled stretch: it continues a ramp that
        ended at ``wave_pressure`` [Pa], the integrator stands at the block start, no event
        waits, the samples keep their interval and the command is the controller's."""
        interval = 0.0 if output_interval is None else float(output_interval)
        now = self._public_time
        return (controller is not None and not self._fresh and not self._pending_events
                and self._side_pressures == (wave_pressure, wave_pressure)
                and self._scalars[kernel.C_TIME] == now
                and self._sample_interval == interval
                and self._inputs[kernel.I_EXTERNAL_FORCE] == 0.0
                and controller.command(now) == self._inputs[0])

    def stretch_memory(self):
        """The integrator arrays a stretch works on, in ``line_stretch``'s order."""
        return (self._vectors, self._scalars, self._mode, self._mode_dense, self.parameters,
                self.windows, self._inputs, self._scales_array, self.counters)

    def stretch_samples(self):
        """``(interval [s], next index)`` of the samples, for a stretch."""
        return self._sample_interval, self._sample_index

    def resume_stretch_block(self, status, controller, end_time, sample_index, samples,
                             written):
        """Finish a block that a stretch stopped inside at an event (kernel ``status``):
        record it, tell the controller and integrate on to ``end_time`` [s] with the samples
        from ``sample_index`` into ``samples`` from row ``written``; return ``(rows written,
        next sample index)``."""
        self._sample_index = int(sample_index)
        self._kernel_event(status, controller)
        written = self._run_block(controller, end_time, True, samples, written)
        return written, self._sample_index

    def end_stretch(self, start_time, end_time, sample_index, samples, totals_start,
                    wave_pressure):
        """Close a stretch of blocks from ``start_time`` to ``end_time`` [s] whose last ramp
        ended at ``wave_pressure`` [Pa]; returns its ``BlockResult``."""
        self._sample_index = int(sample_index)
        self._side_pressures = (float(wave_pressure),) * 2
        return self._end_block(start_time, end_time, samples, totals_start)

    def _switch(self, command):
        self._inputs[kernel.I_VALVE_COMMAND] = command
        self._inputs[kernel.I_SUPPLY_PRESSURE] = self._side_pressures[0 if command > 0.0 else 1]
        self._scalars[kernel.C_STALE] = 1.0
        self._scalars[kernel.C_RESTART] = 1.0
        self._record_event("valve_switch")
        self._reset_velocity_tracker()

    def _record_event(self, kind):
        time = float(self._scalars[kernel.C_TIME])
        state = self._vectors[kernel.V_Y].copy()
        velocity_range = (float(self._scalars[kernel.C_V_MIN]),
                          float(self._scalars[kernel.C_V_MAX]))
        self._pending_events.append(Event(time, kind, float(self._inputs[0]),
                                          self._paper(state), AirTotals.from_state(time, state),
                                          velocity_range))

    def _sample_buffer(self, duration, output_interval):
        if output_interval is None:
            self._sample_interval = 0.0
            return _NO_SAMPLES
        if not (math.isfinite(output_interval) and output_interval > 0.0):
            raise DomainError("output_interval", output_interval, "> 0 s")
        if output_interval != self._sample_interval:
            ratio = self._public_time / output_interval
            if self._fresh:
                self._sample_index = int(math.ceil(ratio - 1e-9))
            else:
                self._sample_index = int(math.floor(ratio + 1e-9)) + 1
            self._sample_interval = float(output_interval)
        rows = int(duration / output_interval) + 3
        return np.empty((rows, kernel.N_SAMPLE_COLUMNS))
