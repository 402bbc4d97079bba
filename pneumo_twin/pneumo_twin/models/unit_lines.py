"""An actuation unit whose valve-to-chamber lines are MacCormack pipes (paper Section 4.2).

Offers:

- ``UnitLinesModel``: the actuation unit of :mod:`pneumo_twin.models.actuation_unit` (5/2
  valve, two throttle valves with check valve, cylinder and load, Eq. 1-15) with its two
  valve-to-chamber pipes discretised by MacCormack's scheme instead of one control volume each
  (Eq. 4-5), optionally behind the machine's Section 4.2 supply network; stepped at the pipes'
  time step.
- ``simulate_unit_lines``: the work cycle (``WorkCycleController``) run on it until the cycle
  repeats; ``LinesRun`` and ``LinesCycle`` hold the result.
- ``line_time_step``: the CFL-matched time step of a grid spacing.

DTVA, the default unit model, keeps the lines lumped; this model is what the paper's
extended model does with them.

Formulation
-----------
All the air is in ONE :class:`~pneumo_twin.physics.pipe_line.PipeNetwork`:

    supply --(valve way a)--+                      +--(throttle orifice, way a)--+
                            |== line_z (MacCormack) ==|                             |-- chamber z
    ambient <-(valve way b)-+                      +--(check valve, way b)--------+

for z = alpha, beta. The supply is a reservoir at the constant p_s (the DTVA boundary) or, with
``machine``, the Section 4.2 network of :class:`~pneumo_twin.models.supply_network.
SupplyNetwork` (distribution p_d -> regulator -> inlet pipe -> vessel -> supply pipe) ending
in a small junction node at the valve inlet, from which both supply ways draw. Each line end
is a two-way valve end of :mod:`pneumo_twin.physics.pipe_line.valve_ends`: the face state and
the ISO 6358 flows (Eq. 10-11) are solved together, as at every valve end of the network.

- The 5/2 valve (Eq. 13) opens way a (supply) of the supplied side's valve end and way b
  (exhaust to p_a) of the other, switched at the step boundary that follows the command.
- The throttle valve (Eq. 12) is one-way in each branch: the check valve passes only into the
  chamber, the orifice only out of it (also into it with ``orifice_in_parallel``). The branch
  is chosen per step from the sign of (face pressure - chamber pressure) at the step's start.
  With a cracking pressure this is exact (the flow is nil inside the band); with none, the
  branch lags by one step at the crossing, where both branches pass almost nothing.
- The chambers are 0-D volumes of the network, isothermal (held at T_a) or adiabatic, with a
  convective wall added per step (Eq. 14-15). After each network step the piston (Eq. 1,
  regularised Coulomb and viscous friction, gravity, force windows) is advanced by one
  semi-implicit Euler step (friction linearised implicitly), and each chamber is resized to its
  new volume at constant mass: isentropically if adiabatic, at T_a if isothermal
  (``resize_volume``). End-stops are inelastic: a contact is located inside the step
  (linear interpolation), the piston put on the stop with v = 0, and released when the force
  pulls it away by more than the Coulomb friction (``end_stop_holds``).

Mass conservation: the network moves mass only through face fluxes shared by the two sides of
every face (pipe cells, chambers, node, reservoirs), and the valve switches, branch choices and
volume changes happen between steps and move no mass. Hence, exactly to round-off,

    supply-port mass = exhausted mass + change of stored mass (lines + chambers)

and, with the supply network, distribution inflow - relief = supply-port mass + change of the
network's store. ``LinesTotals.balance_error`` is the residual.

Time step: ``line_time_step``, Courant 1 at |u| + a = ``LINE_WAVE_SPEED`` (a 4 mm line fed by
a larger valve way chokes at its inlet: sonic inflow carries |u| + a = 2 a*); the valve
switches fall on step boundaries (timing error below one step).

Units: SI; pressures absolute [Pa], temperatures [K], masses [kg].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.actuation_unit import PortMasses
from pneumo_twin.models.cycle_records import CycleAirMass
from pneumo_twin.models.parameters import ActuationUnit, Ambient, Machine
from pneumo_twin.models.supply_network import add_regulated_supply
from pneumo_twin.models.work_cycle import WorkCycleController
from pneumo_twin.physics.chamber import chamber_volumes, chamber_wall_area
from pneumo_twin.physics.pipe_line import PipeNetwork
from pneumo_twin.physics.pipe_line._layout import (_EF_C_A, _EF_C_B, _EF_MASS_A, _EF_MASS_B,
                                                   _EF_P, _VF_MASS, _VF_P, _VF_T)
from pneumo_twin.physics.pipe_line.valve_ends import (NetworkStepper, add_volume_heat,
                                                      connect_valve_ways, resize_volume)
from pneumo_twin.physics.piston import (FORCE_WINDOW_RAMP, STICTION_VELOCITY, end_stop_holds,
                                        force_window_weight, friction_force, gravity_force,
                                        pneumatic_force)

__all__ = ["UnitLinesModel", "LinesTotals", "LinesCycle", "LinesRun", "simulate_unit_lines",
           "line_time_step", "LINE_WAVE_SPEED", "TRACE_COLUMNS"]

LINE_WAVE_SPEED = 800.0
"""Largest |u| + a the line time step is sized for [m/s] (sonic inflow 2 a* = 627 m/s at
293 K, with margin)."""

TRACE_COLUMNS = ("time", "position", "velocity", "chamber_pressure_alpha",
                 "chamber_pressure_beta", "valve_face_pressure_alpha",
                 "valve_face_pressure_beta", "throttle_face_pressure_alpha",
                 "throttle_face_pressure_beta", "valve_inlet_pressure", "valve_command")
"""Columns of ``UnitLinesModel.trace``: [s], [m], [m/s], pressures absolute [Pa], u [-]."""

_SIDES = ("alpha", "beta")


def line_time_step(grid_spacing: float, lengths=()) -> float:
    """Time step at ``grid_spacing`` [m]: ``dx / LINE_WAVE_SPEED`` [s], dx the narrowest cell
    of pipes of ``lengths`` [m] (a pipe's width is rounded to divide its length, as in
    ``PipeNetwork.add_pipe``)."""
    if not (math.isfinite(grid_spacing) and grid_spacing > 0.0):
        raise DomainError("grid_spacing", grid_spacing, "> 0 m")
    widths = [length / max(3, int(round(length / grid_spacing))) for length in lengths]
    return min([grid_spacing] + widths) / LINE_WAVE_SPEED


@dataclass(frozen=True)
class LinesTotals(PortMasses):
    """Cumulative air bookkeeping since t = 0 [kg] (positive in the named direction).

    ``supply_mass_*``: through the valve's supply way into line z; ``exhausted_mass_*``: out
    of line z to the ambient; ``throttle_mass_*``: net into chamber z;
    ``chamber_outflow_mass_*``: gross out of chamber z through its orifice;
    ``stored_mass``: lines and chambers now; ``initial_stored_mass``: at t = 0;
    ``distribution_mass``, ``relief_mass``, ``supply_stored_mass``,
    ``supply_initial_stored_mass``: the supply network's (zero for a constant p_s);
    ``supply_network``: whether there is one.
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
    stored_mass: float
    initial_stored_mass: float
    distribution_mass: float = 0.0
    relief_mass: float = 0.0
    supply_stored_mass: float = 0.0
    supply_initial_stored_mass: float = 0.0
    supply_network: bool = False

    @property
    def balance_error(self) -> float:
        """Supply-port mass - exhausted - change of stored mass [kg] (0 to round-off)."""
        return (self.supply_mass - self.exhausted_mass
                - (self.stored_mass - self.initial_stored_mass))

    @property
    def supply_balance_error(self) -> float:
        """Distribution inflow - relief - supply-port mass - change of the supply network's
        store [kg] (0 to round-off; 0 for a constant p_s)."""
        if not self.supply_network:
            return 0.0
        return (self.distribution_mass - self.relief_mass - self.supply_mass
                - (self.supply_stored_mass - self.supply_initial_stored_mass))


class UnitLinesModel:
    """An actuation unit with MacCormack valve-to-chamber lines (module docstring).

    Parameters
    ----------
    unit : ActuationUnit
        Resolved (both orifice conductances set); ``pipe_alpha``/``pipe_beta`` give the lines
        (length, inner diameter), ``heat_exchange`` the chambers' and lines' wall.
    ambient : Ambient
        p_a, absolute [Pa], and T_a [K].
    supply_pressure : float
        Constant p_s at the valve inlet, absolute [Pa]; without ``machine`` the supply, with
        it only the initial pressure of the supplied side (the regulator set point if None).
    supply_temperature : float, optional
        T_s [K]; T_a if omitted.
    machine : Machine, optional
        Put the machine's Section 4.2 supply (regulator, inlet pipe, vessel, the unit's
        ``supply_pipe``) in front of the valve instead of the constant p_s.
    distribution_pressure : float, optional
        p_d at the regulator inlet, absolute [Pa] (needed with ``machine``).
    grid_spacing : float
        Cell width of every pipe [m] (the paper: 10 mm).
    time_step : float, optional
        [s]; default ``line_time_step`` of the grid and the pipes' lengths.
    supply_heat_exchange : HeatExchange, optional
        Wall of the supply network's pipes; default ``machine.supply_pipe_heat_exchange``.
    line_heat_exchange : HeatExchange, optional
        Wall of the two lines; default ``unit.heat_exchange`` (the chambers' and the lumped
        pipes' of DTVA). An isothermal line holds T = T_a in every cell, so its waves travel
        at sqrt(R T) instead of sqrt(gamma R T).
    line_friction : {"blasius", "haaland", "none"}
        Wall friction of the lines.
    stiction_velocity : float
        Stiction band of the regularised Coulomb friction [m/s].
    orifice_in_parallel : bool
        The throttle orifice also passes inflow (False: Eq. 12 as published).
    trace_interval : float, optional
        Sampling interval of ``trace`` [s]; None: no trace.
    """

    def __init__(self, unit: ActuationUnit, ambient: Ambient | None = None, *,
                 supply_pressure: float | None = None, supply_temperature: float | None = None,
                 machine: Machine | None = None, distribution_pressure: float | None = None,
                 grid_spacing: float = 0.01, time_step: float | None = None,
                 supply_heat_exchange=None, line_heat_exchange=None,
                 line_friction: str = "blasius",
                 stiction_velocity: float = STICTION_VELOCITY,
                 orifice_in_parallel: bool = False, trace_interval: float | None = 1e-3):
        ambient = ambient if ambient is not None else Ambient()
        self.unit, self.ambient = unit, ambient
        for name, way in (("throttle_alpha.orifice", unit.throttle_alpha.orifice),
                          ("throttle_beta.orifice", unit.throttle_beta.orifice)):
            if way.sonic_conductance is None:
                raise DomainError(name + ".sonic_conductance", None,
                                  "> 0 m^3/(s Pa) (resolve the velocity target first)")
        t_amb = ambient.temperature
        t_s = t_amb if supply_temperature is None else float(supply_temperature)
        if machine is None and supply_pressure is None:
            raise DomainError("supply_pressure", None, "> 0 Pa (or a machine supply)")
        if machine is not None and distribution_pressure is None:
            raise DomainError("distribution_pressure", None, "> 0 Pa with a machine supply")
        lengths = [unit.pipe_alpha.length, unit.pipe_beta.length]
        if machine is not None and machine.inlet_pipe is not None and unit.supply_pipe:
            lengths += [machine.inlet_pipe.length, unit.supply_pipe.length]
        self.time_step = (line_time_step(grid_spacing, lengths) if time_step is None
                          else float(time_step))
        self.grid_spacing = float(grid_spacing)
        self.orifice_in_parallel = bool(orifice_in_parallel)
        self.stiction_velocity = float(stiction_velocity)
        heat = unit.heat_exchange
        line_heat = line_heat_exchange or heat
        net = PipeNetwork(self.time_step, design_mach=1.2)
        net.add_reservoir("ambient", ambient.pressure, t_amb)
        if machine is None:
            p_initial = float(supply_pressure)
            net.add_reservoir("supply", p_initial, t_s)
            inlet = "supply"
        else:
            p_initial = (machine.regulator.set_pressure if supply_pressure is None
                         else float(supply_pressure))
            inlet = self._add_supply_network(net, machine, unit, ambient, distribution_pressure,
                                             t_s, p_initial, grid_spacing,
                                             supply_heat_exchange)
        self.extended = machine is not None
        self.inlet = inlet
        cylinder = unit.cylinder
        self._stroke = float(unit.stroke)
        volumes = chamber_volumes(0.0, cylinder.area_alpha, cylinder.area_beta,
                                  cylinder.dead_volume_alpha, cylinder.dead_volume_beta,
                                  cylinder.max_stroke)
        chamber_kind = "isothermal" if heat.mode == "isothermal" else "adiabatic"
        valve = unit.directional_valve
        valve_way = (valve.sonic_conductance, valve.critical_pressure_ratio,
                     valve.subsonic_index, 0.0)
        self._valve_conductance = valve.sonic_conductance
        throttles = []
        for side, pipe, throttle, volume, pressure in (
                ("alpha", unit.pipe_alpha, unit.throttle_alpha, volumes[0], ambient.pressure),
                ("beta", unit.pipe_beta, unit.throttle_beta, volumes[1], p_initial)):
            line = f"line_{side}"
            net.add_pipe(line, pipe.length, pipe.inner_diameter, grid_spacing=grid_spacing,
                         roughness=pipe.roughness, friction=line_friction,
                         heat_exchange=line_heat.mode,
                         heat_transfer_coefficient=line_heat.heat_transfer_coefficient,
                         wall_temperature=t_amb, initial_pressure=pressure,
                         initial_temperature=t_amb)
            net.add_volume(f"chamber_{side}", volume, heat_exchange=chamber_kind,
                           initial_pressure=pressure, initial_temperature=t_amb,
                           wall_temperature=t_amb)
            connect_valve_ways(net, line, "left", inlet, valve_way, "ambient", valve_way)
            orifice, check = throttle.orifice, throttle.check_valve
            connect_valve_ways(net, line, "right", f"chamber_{side}",
                               (orifice.sonic_conductance, orifice.critical_pressure_ratio,
                                orifice.subsonic_index, 0.0),
                               f"chamber_{side}",
                               (check.sonic_conductance, check.critical_pressure_ratio,
                                check.subsonic_index, check.cracking_pressure))
            throttles.append((orifice.sonic_conductance, check.sonic_conductance))
        self._throttle = tuple(throttles)
        net.build()
        self.network = net
        self._stepper = NetworkStepper(net)
        index = net._pipe_index
        self._valve_end = tuple(2 * index[f"line_{s}"] for s in _SIDES)
        self._throttle_end = tuple(2 * index[f"line_{s}"] + 1 for s in _SIDES)
        self._chamber = tuple(net._volume_index[f"chamber_{s}"] for s in _SIDES)
        self._inlet_volume = net._volume_index[inlet]
        self._ef, self._vf = net._ef, net._vf
        self._chamber_heat = heat.mode == "convective" and heat.heat_transfer_coefficient > 0.0
        # piston
        load = unit.load
        self._mass = float(load.moving_mass)
        self._coulomb = float(load.coulomb_friction)
        self._viscous = float(load.viscous_friction)
        self._gravity = float(gravity_force(load.moving_mass, load.incline_deg))
        self._windows = tuple((w.force, w.start_fraction * self._stroke,
                               w.end_fraction * self._stroke, w.during)
                              for w in load.forces if w.end_fraction > w.start_fraction)
        self._areas = (float(cylinder.area_alpha), float(cylinder.area_beta))
        self._dead = (float(cylinder.dead_volume_alpha), float(cylinder.dead_volume_beta))
        self._max_stroke = float(cylinder.max_stroke)
        self._bore = float(cylinder.bore)
        self.position, self.velocity, self.contact = 0.0, 0.0, -1
        self.command = 0.0
        self._apply_valve(0.0)
        self._outflow = [0.0, 0.0]
        self._last_mass_a = [0.0, 0.0]
        self._pending = []
        self.velocity_extremes = [0.0, 0.0]
        self.initial_stored_mass = self.stored_mass()
        self._supply_initial = self._supply_stored_mass()
        self._trace_every = (None if trace_interval is None
                             else max(1, int(round(trace_interval / self.time_step))))
        self._trace = []

    # -- construction ---------------------------------------------------------------------

    def _add_supply_network(self, net, machine, unit, ambient, distribution_pressure, t_s,
                            p_initial, grid_spacing, supply_heat_exchange):
        for key in ("regulator", "inlet_pipe", "vessel"):
            if getattr(machine, key) is None:
                raise DomainError(f"{machine.name}.{key}", None, "given for the extended supply")
        if unit.supply_pipe is None:
            raise DomainError(f"{unit.name}.supply_pipe", None, "given for the extended supply")
        heat = supply_heat_exchange or machine.supply_pipe_heat_exchange
        t_amb = ambient.temperature
        options = dict(grid_spacing=grid_spacing, friction=machine.supply_pipe_friction,
                       heat_exchange=heat.mode,
                       heat_transfer_coefficient=heat.heat_transfer_coefficient,
                       wall_temperature=t_amb, initial_pressure=p_initial,
                       initial_temperature=t_amb)
        add_regulated_supply(net, machine, float(distribution_pressure), t_s, p_initial, t_amb,
                             options)
        net.add_pipe("supply_pipe", unit.supply_pipe.length, unit.supply_pipe.inner_diameter,
                     roughness=unit.supply_pipe.roughness, **options)
        net.connect_volume("supply_pipe", "left", "vessel")
        # the valve-inlet node: half a cell of the supply pipe and of each line, as join()
        cell = grid_spacing * math.pi / 4.0
        node = 0.5 * cell * (unit.supply_pipe.inner_diameter ** 2
                             + unit.pipe_alpha.inner_diameter ** 2
                             + unit.pipe_beta.inner_diameter ** 2)
        net.add_volume("valve_inlet", node, heat_exchange="adiabatic",
                       initial_pressure=p_initial, initial_temperature=t_amb)
        net.connect_volume("supply_pipe", "right", "valve_inlet")
        return "valve_inlet"

    # -- state ----------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Model time [s]."""
        return self.network.step_count * self.time_step

    def chamber_pressure(self, side: str) -> float:
        """p_cz, absolute [Pa]."""
        return float(self._vf[self._chamber[_SIDES.index(side)], _VF_P])

    def valve_inlet_pressure(self) -> float:
        """Pressure at the valve inlet (p_s, or the supply node's), absolute [Pa]."""
        return float(self._vf[self._inlet_volume, _VF_P])

    def stored_mass(self) -> float:
        """Mass in the two lines and the two chambers [kg]."""
        net = self.network
        return (net.pipe_mass("line_alpha") + net.pipe_mass("line_beta")
                + sum(float(self._vf[v, _VF_MASS]) for v in self._chamber))

    def _supply_stored_mass(self):
        if not self.extended:
            return 0.0
        return self.network.stored_mass() - self.stored_mass()

    @property
    def totals(self) -> LinesTotals:
        """Cumulative ``LinesTotals`` at ``time``."""
        ef = self._ef
        va, vb = self._valve_end
        ta, tb = self._throttle_end
        extra = {}
        if self.extended:
            supplied, relieved = self.network.regulator_masses("inlet_pipe", "left")
            extra = dict(distribution_mass=supplied, relief_mass=relieved,
                         supply_stored_mass=self._supply_stored_mass(),
                         supply_initial_stored_mass=self._supply_initial,
                         supply_network=True)
        return LinesTotals(
            self.time, -float(ef[va, _EF_MASS_A]), -float(ef[vb, _EF_MASS_A]),
            float(ef[va, _EF_MASS_B]), float(ef[vb, _EF_MASS_B]),
            float(ef[ta, _EF_MASS_A] + ef[ta, _EF_MASS_B]),
            float(ef[tb, _EF_MASS_A] + ef[tb, _EF_MASS_B]),
            self._outflow[0], self._outflow[1], self.stored_mass(), self.initial_stored_mass,
            **extra)

    @property
    def trace(self) -> np.ndarray:
        """Samples so far, columns ``TRACE_COLUMNS``."""
        return np.array(self._trace, dtype=float).reshape(len(self._trace), len(TRACE_COLUMNS))

    def clear_trace(self) -> None:
        """Drop the samples taken so far."""
        self._trace = []

    # -- stepping -------------------------------------------------------------------------

    def _apply_valve(self, command):
        ef, c = self._ef, self._valve_conductance
        supplied = 0 if command > 0.0 else 1
        for k, e in enumerate(self._valve_end):
            ef[e, _EF_C_A] = c if k == supplied else 0.0
            ef[e, _EF_C_B] = 0.0 if k == supplied else c
        self.command = float(command)

    def set_command(self, command: float) -> None:
        """Switch the 5/2 valve from the next step on (u > 0: side alpha supplied)."""
        if command != self.command:
            self._apply_valve(command)
            self.velocity_extremes = [self.velocity, self.velocity]

    def _external_force(self, x):
        force = 0.0
        for magnitude, start, end, during in self._windows:
            if during == "always" or (during == "forward") == (self.command > 0.0):
                force += magnitude * force_window_weight(x, start, end, self._stroke,
                                                         FORCE_WINDOW_RAMP)
        return force

    def step(self) -> list:
        """Advance one time step; returns the end-stop events ``[(kind, time), ...]``."""
        ef, vf = self._ef, self._vf
        # throttle branches from the start-of-step sign of face - chamber pressure
        for k in range(2):
            e = self._throttle_end[k]
            c_orifice, c_check = self._throttle[k]
            if ef[e, _EF_P] > vf[self._chamber[k], _VF_P]:
                ef[e, _EF_C_A] = c_orifice if self.orifice_in_parallel else 0.0
                ef[e, _EF_C_B] = c_check
            else:
                ef[e, _EF_C_A] = c_orifice
                ef[e, _EF_C_B] = 0.0
        t0 = self.time
        self._stepper.step()
        dt = self.time_step
        for k in range(2):
            mass_a = ef[self._throttle_end[k], _EF_MASS_A]
            delta = mass_a - self._last_mass_a[k]
            self._last_mass_a[k] = mass_a
            if delta < 0.0:
                self._outflow[k] -= delta
        # piston (Eq. 1), semi-implicit Euler
        p_alpha = vf[self._chamber[0], _VF_P]
        p_beta = vf[self._chamber[1], _VF_P]
        area_a, area_b = self._areas
        x, v = self.position, self.velocity
        drive = (pneumatic_force(p_alpha, p_beta, area_a, area_b, self.ambient.pressure)
                 - self._gravity - (self._external_force(x) if self._windows else 0.0))
        events = []
        if self.contact != 0:
            if end_stop_holds(drive, self.contact, self._coulomb):
                x_new, v_new = x, 0.0
            else:
                events.append(("front_release" if self.contact > 0 else "rear_release", t0))
                self.contact = 0
        if self.contact == 0:
            friction = float(friction_force(v, self._coulomb, self._viscous,
                                            self.stiction_velocity))
            slope_tanh = math.tanh(v / self.stiction_velocity)
            slope = (self._coulomb / self.stiction_velocity * (1.0 - slope_tanh * slope_tanh)
                     + self._viscous)             # dF_d/dv, for the implicit friction
            v_new = v + dt * (drive - friction) / (self._mass + dt * slope)
            x_new = x + dt * v_new
            if x_new >= self._stroke:
                t_hit = t0 + dt * (self._stroke - x) / (x_new - x)
                x_new, v_new, self.contact = self._stroke, 0.0, 1
                events.append(("front_contact", t_hit))
            elif x_new <= 0.0:
                t_hit = t0 + dt * x / (x - x_new)
                x_new, v_new, self.contact = 0.0, 0.0, -1
                events.append(("rear_contact", t_hit))
            extremes = self.velocity_extremes
            extremes[0] = min(extremes[0], v_new)
            extremes[1] = max(extremes[1], v_new)
        if x_new != x:
            volumes = chamber_volumes(x_new, area_a, area_b, self._dead[0], self._dead[1],
                                      self._max_stroke)
            for k in range(2):
                resize_volume(self.network, f"chamber_{_SIDES[k]}", float(volumes[k]))
        if self._chamber_heat:
            h = self.unit.heat_exchange.heat_transfer_coefficient
            volumes = chamber_volumes(x_new, area_a, area_b, self._dead[0], self._dead[1],
                                      self._max_stroke)
            for k in range(2):
                v_index = self._chamber[k]
                wall = chamber_wall_area(float(volumes[k]), self._bore)
                heat = h * wall * (self.ambient.temperature - vf[v_index, _VF_T]) * dt
                add_volume_heat(self.network, f"chamber_{_SIDES[k]}", heat)
        self.position, self.velocity = x_new, v_new
        if self._trace_every and self.network.step_count % self._trace_every == 0:
            self._trace.append((self.time, x_new, v_new, vf[self._chamber[0], _VF_P],
                                vf[self._chamber[1], _VF_P], ef[self._valve_end[0], _EF_P],
                                ef[self._valve_end[1], _EF_P], ef[self._throttle_end[0], _EF_P],
                                ef[self._throttle_end[1], _EF_P],
                                vf[self._inlet_volume, _VF_P], self.command))
        return events


@dataclass(frozen=True)
class LinesCycle(CycleAirMass):
    """One work cycle of a ``UnitLinesModel`` (from a forward switch to the next).

    Masses [kg], times [s], velocity [m/s], pressures absolute [Pa].
    ``chamber_beta_discharge_mass`` is the gross orifice outflow of chamber beta from the
    forward to the backward switch (the paper's discharged mass); ``balance_error`` the
    cycle's supply - exhausted - stored change [kg].
    """

    index: int
    start_time: float
    end_time: float
    supply_port_mass: float
    chamber_beta_discharge_mass: float
    exhausted_mass: float
    distribution_mass: float
    forward_motion_time: float
    backward_motion_time: float
    max_forward_velocity: float
    beta_pressure_at_forward_switch: float
    residual_beta_pressure: float
    balance_error: float



@dataclass(frozen=True)
class LinesRun:
    """Result of ``simulate_unit_lines``: the cycles, and the trace of the last two.

    ``trace`` has ``TRACE_COLUMNS``, time absolute; ``mass_change`` the relative change of
    the last cycle's supply-port mass against the one before; ``totals`` at the end.
    """

    cycles: tuple
    trace: np.ndarray = field(repr=False)
    mass_change: float
    totals: LinesTotals
    time_step: float
    grid_spacing: float
    cell_count: int

    @property
    def last(self) -> LinesCycle:
        """The last (reported) cycle."""
        return self.cycles[-1]


def simulate_unit_lines(unit: ActuationUnit, ambient: Ambient | None = None, *,
                        min_cycles: int = 4, max_cycles: int = 12, tolerance: float = 1e-3,
                        max_motion_time: float = 10.0, progress=None,
                        **model_options) -> LinesRun:
    """Run the unit's work cycle on a ``UnitLinesModel`` until it repeats.

    Parameters
    ----------
    unit : ActuationUnit
        Resolved; ``unit.work_cycle`` gives t_d and t_s.
    ambient : Ambient, optional
    min_cycles, max_cycles : int
        At least / at most this many cycles (the first starts from rest, u = 0 -> 1 at t = 0).
    tolerance : float
        Stop after ``min_cycles`` once both per-cycle masses (supply port and chamber-beta
        discharge) change by less than this, relative [-].
    max_motion_time : float
        A motion longer than this is a stall [s] (``SimulationError``).
    progress : callable, optional
        ``progress(cycle_index, LinesCycle)`` after each cycle.
    **model_options
        ``UnitLinesModel`` keywords (``supply_pressure``, ``machine``, ``grid_spacing``...).

    Returns
    -------
    LinesRun
    """
    model = UnitLinesModel(unit, ambient, **model_options)
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    cycles = []
    marks = {}                    # forward switch k -> (totals, p_cbeta)
    backward = {}
    trace_start = [0]
    mass_change = math.inf
    peaks = {}
    while True:
        now = model.time
        command = controller.command(now)
        if command != model.command:
            if command <= 0.0:
                peaks[len(controller.backward_switch_times) - 1] = model.velocity_extremes[1]
            model.set_command(command)
            if command > 0.0:
                k = len(controller.forward_switch_times) - 1
                marks[k] = (model.totals, model.chamber_pressure("beta"), now)
                if k >= 1:
                    cycle = _close_cycle(k - 1, marks, backward, peaks, controller)
                    cycles.append(cycle)
                    if progress is not None:
                        progress(k - 1, cycle)
                    if len(cycles) >= 2:
                        prev = cycles[-2]
                        mass_change = max(
                            abs(cycle.supply_port_mass / prev.supply_port_mass - 1.0),
                            abs(cycle.chamber_beta_discharge_mass
                                / prev.chamber_beta_discharge_mass - 1.0))
                    if len(cycles) >= max_cycles or (len(cycles) >= min_cycles
                                                     and mass_change < tolerance):
                        break
                    if len(cycles) >= 2:
                        trace_start.append(len(model._trace))
            else:
                k = len(controller.backward_switch_times) - 1
                backward[k] = (model.totals, model.chamber_pressure("beta"))
        if now - max(controller.forward_switch_times[-1:] + controller.backward_switch_times[-1:]
                     or [0.0]) > max_motion_time + unit.work_cycle.dwell_time \
                + unit.work_cycle.stop_time:
            raise SimulationError(f"unit {unit.name!r}: no end-stop reached within "
                                  f"{max_motion_time:g} s of a switch at t = {now:.4g} s")
        for kind, time in model.step():
            controller.on_event(kind, time)
    trace = model.trace
    keep = trace_start[-2] if len(trace_start) >= 2 else 0
    return LinesRun(tuple(cycles), trace[keep:], mass_change, model.totals, model.time_step,
                    model.grid_spacing, model.network.cell_count)


def _close_cycle(k, marks, backward, peaks, controller):
    start_totals, p_beta_start, start = marks[k]
    end_totals, _, end = marks[k + 1]
    back_totals, p_beta_back = backward[k]
    forward_time = _first_after(controller.front_contact_times, start) - start
    back_switch = controller.backward_switch_times[k]
    backward_time = _first_after(controller.rear_contact_times, back_switch) - back_switch

    def change(name):
        return getattr(end_totals, name) - getattr(start_totals, name)

    stored = end_totals.stored_mass - start_totals.stored_mass
    supply = change("supply_mass_alpha") + change("supply_mass_beta")
    exhausted = change("exhausted_mass_alpha") + change("exhausted_mass_beta")
    return LinesCycle(
        index=k, start_time=start, end_time=end, supply_port_mass=supply,
        chamber_beta_discharge_mass=(back_totals.chamber_outflow_mass_beta
                                     - start_totals.chamber_outflow_mass_beta),
        exhausted_mass=exhausted, distribution_mass=change("distribution_mass"),
        forward_motion_time=forward_time, backward_motion_time=backward_time,
        max_forward_velocity=peaks[k],
        beta_pressure_at_forward_switch=p_beta_start, residual_beta_pressure=p_beta_back,
        balance_error=supply - exhausted - stored)


def _first_after(times, start):
    later = [t for t in times if t >= start]
    return later[0] if later else math.nan
