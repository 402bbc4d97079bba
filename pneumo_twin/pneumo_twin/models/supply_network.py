"""The machine supply network of the paper's extended model (Section 4.2), and the ideal supply.

Offers:

- ``SupplyNetwork``: plant distribution p_d (constant) -> relieving pressure regulator ->
  inlet pipe -> vessel -> one supply pipe per actuation unit, ending at the unit's
  directional-valve inlet, where the boundary is the unit's supply-port mass flow. The pipes are
  discretised with MacCormack's scheme (:mod:`pneumo_twin.physics.pipe_line`).
- ``IdealSupply``: the constant supply pressure p_s of the paper's Section 3, same interface.
- ``build_supply``: the one of the two a ``Machine`` asks for (``machine.supply_model``).
- ``SupplyBlock``: what ``advance`` returns (valve-inlet pressure and temperature sampled over
  the block, cumulative masses for conservation checks).
- ``supply_pipe_can_choke``, ``choke_substeps``: whether a unit's supply pipe end can choke
  (its valve passes more than the pipe's sonic end), and the time-step division that keeps
  such a pipe within the CFL limit.
- ``supply_conductance``, ``supply_conductance_ratio``, ``dtva_misestimates``: the supply's
  sonic conductance seen from a valve (regulator and supply pipe's choked end in series), its
  ratio to the valve's, and the rule of thumb of when DTVA misestimates E_c.
- ``grid_convergence_study``, ``GridRun``: the network run at several grid spacings with
  CFL-matched time steps under the same draw history.

Both supplies are stateful objects driven by blocks: ``advance(duration, unit_mass_flows)``
holds each unit's draw constant over the block, or takes one value per time step; the draw is
the mass flow INTO the unit's supply port [kg/s] (negative when the unit pushes air back).
The same object serves the distribution ROS node (short blocks at its tick) and the offline
extended model (long blocks, or one step at a time when coupled to the actuation units).

Notes
-----
Pressures absolute [Pa]. Masses are cumulative since construction, so that
``regulator_inflow_mass - regulator_relief_mass - sum(unit_outflow_mass) - (stored_mass -
initial_stored_mass)`` is the conservation error (zero to round-off: the scheme is in flux
form). The supply-network pipes need a heat-exchange choice that ``Machine`` does not carry;
it is a constructor keyword here (default: a convective wall at the ambient temperature).

References
----------
The paper, Section 4.2 and Figure 20 (regulator, 8 m x 25 mm pipe, 9.6 L vessel, 2.40 m x 8 mm
pipe; 10 mm grid, 2e-5 s step).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import Ambient, HeatExchange, Machine
from pneumo_twin.physics.constants import HEAT_CAPACITY_RATIO, ISO6358_REFERENCE_DENSITY
from pneumo_twin.physics.pipe_line import (DEFAULT_ARTIFICIAL_VISCOSITY, DEFAULT_CFL_MAX,
                                           DEFAULT_DESIGN_MACH, DEFAULT_GRID_SPACING,
                                           DEFAULT_TIME_STEP, PipeNetwork, choked_end_flow,
                                           largest_stable_time_step, sound_speed)
from pneumo_twin.physics.valve_flow import mass_flow_iso6358

__all__ = [
    "SupplyBlock", "SupplyNetwork", "IdealSupply", "build_supply", "GridRun",
    "grid_convergence_study", "supply_pipe_can_choke", "choke_substeps", "supply_conductance",
    "supply_conductance_ratio", "dtva_misestimates", "DTVA_ERROR_LIMIT_PCT",
    "DTVA_RELIABLE_CONDUCTANCE_RATIO", "add_regulated_supply",
]


@dataclass(frozen=True)
class SupplyBlock:
    """What a supply returns for one ``advance`` block.

    Attributes
    ----------
    unit_names : tuple of str
        The actuation units, in configuration order (rows of the per-unit arrays).
    time : ndarray, shape (n,)
        Sample times, the end of each time step of the block [s].
    valve_inlet_pressure : ndarray, shape (n_units, n)
        Pressure p_s at each unit's directional-valve inlet, absolute [Pa].
    valve_inlet_temperature : ndarray, shape (n_units, n)
        Temperature T_s there [K].
    regulator_inflow_mass : float
        Mass taken from the plant distribution since construction [kg].
    regulator_relief_mass : float
        Mass vented by the regulator's relief way since construction [kg].
    unit_outflow_mass : ndarray, shape (n_units,)
        Mass delivered to each unit since construction [kg] (with the choke backlog: what the
        unit drew).
    stored_mass : float
        Mass held in the pipes and the vessel at the end of the block, less the choke backlog
        [kg].
    initial_stored_mass : float
        The same at construction [kg].
    """

    unit_names: tuple
    time: np.ndarray
    valve_inlet_pressure: np.ndarray
    valve_inlet_temperature: np.ndarray
    regulator_inflow_mass: float
    regulator_relief_mass: float
    unit_outflow_mass: np.ndarray
    stored_mass: float
    initial_stored_mass: float

    @property
    def mass_balance_error(self) -> float:
        """Inflow - relief - outflow - change of stored mass [kg] (zero to round-off)."""
        return (self.regulator_inflow_mass - self.regulator_relief_mass
                - float(np.sum(self.unit_outflow_mass))
                - (self.stored_mass - self.initial_stored_mass))


def _step_count(duration, time_step):
    if not (isinstance(duration, (int, float, np.floating)) and math.isfinite(duration)
            and duration >= 0.0):
        raise DomainError("duration", duration, ">= 0 s")
    steps = int(round(duration / time_step))
    if abs(steps * time_step - duration) > 1e-9 * max(1.0, duration) + 1e-6 * time_step:
        raise DomainError("duration", duration, f"a whole number of time steps of "
                                                f"{time_step:g} s")
    return steps


def _draw_matrix(unit_names, unit_mass_flows, steps):
    """Unit draws as ``(rows, n_units)``: one row held over the block, or one row per step."""
    n_units = len(unit_names)
    if type(unit_mass_flows) is np.ndarray and unit_mass_flows.shape == (n_units,):
        draws = unit_mass_flows.astype(float).reshape(1, n_units)   # a copy: one held row
        if not np.isfinite(draws).all():
            raise DomainError("unit_mass_flows", "non-finite", "finite mass flows [kg/s]")
        return draws
    if isinstance(unit_mass_flows, dict):
        unknown = sorted(set(unit_mass_flows) - set(unit_names))
        if unknown:
            raise DomainError("unit_mass_flows", unknown[0],
                              "a unit name among " + ", ".join(unit_names))
        columns = [unit_mass_flows.get(name, 0.0) for name in unit_names]
    else:
        columns = list(unit_mass_flows) if isinstance(unit_mass_flows, (list, tuple)) \
            else list(np.atleast_1d(np.asarray(unit_mass_flows, dtype=float)))
        if len(columns) != n_units:
            raise DomainError("unit_mass_flows", f"{len(columns)} entries",
                              f"one per unit ({n_units}), or a mapping unit name -> flow")
    per_step = any(np.ndim(c) == 1 for c in columns)
    rows = steps if per_step else 1
    draws = np.zeros((rows, n_units))
    for j, column in enumerate(columns):
        column = np.asarray(column, dtype=float)
        if column.ndim == 0:
            draws[:, j] = float(column)
        elif column.shape == (steps,):
            draws[:, j] = column
        else:
            raise DomainError(f"unit_mass_flows[{unit_names[j]}]", f"shape {column.shape}",
                              f"a number or one value per time step ({steps},)")
    if not np.all(np.isfinite(draws)):
        raise DomainError("unit_mass_flows", "non-finite", "finite mass flows [kg/s]")
    return draws


_CHOKED_WAVE_SPEED = 2.0 * math.sqrt(2.0 / (HEAT_CAPACITY_RATIO + 1.0))
"""|u| + a of a steady sonic pipe exit over the stagnation sound speed, 2 a* / a_0 [-]."""


def add_regulated_supply(net, machine, distribution_pressure, distribution_temperature,
                         initial_pressure, ambient_temperature, pipe_options,
                         ambient_pressure=None):
    """Add a machine's regulated supply to ``net``: the distribution reservoir at p_d, the
    regulator (relief to the reservoir ``ambient``), the inlet pipe and the vessel at its right
    end (paper Fig. 19: A -> C_n -> vessel).

    Parameters
    ----------
    net : PipeNetwork
    machine : Machine
        Its ``regulator``, ``inlet_pipe`` and ``vessel`` (all given).
    distribution_pressure, distribution_temperature : float
        p_d, absolute [Pa], and its temperature [K].
    initial_pressure, ambient_temperature : float
        Initial pressure of pipe and vessel, absolute [Pa]; ambient (wall) temperature [K].
    pipe_options : dict
        ``PipeNetwork.add_pipe`` keywords of the inlet pipe (grid, friction, heat exchange,
        initial state).
    ambient_pressure : float, optional
        With it, the reservoir ``ambient`` is added here, after the distribution (absolute
        [Pa]); None: the caller has added it.
    """
    regulator = machine.regulator
    net.add_reservoir("distribution", distribution_pressure, distribution_temperature)
    if ambient_pressure is not None:
        net.add_reservoir("ambient", ambient_pressure, ambient_temperature)
    net.add_pipe("inlet_pipe", machine.inlet_pipe.length, machine.inlet_pipe.inner_diameter,
                 roughness=machine.inlet_pipe.roughness, **pipe_options)
    net.add_volume("vessel", machine.vessel.volume, heat_exchange=machine.vessel.heat_exchange,
                   initial_pressure=initial_pressure, initial_temperature=ambient_temperature,
                   wall_temperature=ambient_temperature)
    net.connect_regulator("inlet_pipe", "left", supply="distribution", relief="ambient",
                          set_pressure=regulator.set_pressure,
                          sonic_conductance=regulator.sonic_conductance,
                          critical_pressure_ratio=regulator.critical_pressure_ratio,
                          relief_sonic_conductance=regulator.relief_sonic_conductance,
                          proportional_band=regulator.proportional_band,
                          time_constant=regulator.time_constant)
    net.connect_volume("inlet_pipe", "right", "vessel")


def supply_pipe_can_choke(unit):
    """Whether a unit's supply pipe end can choke: its valve's supply way passes, choked, more
    than the pipe end at the same pressure (``choked_end_flow``); both flows scale with the
    pressure, compared at 293.15 K.

    Parameters
    ----------
    unit : pneumo_twin.models.parameters.ActuationUnit
        A unit with a ``supply_pipe``.

    Returns
    -------
    bool
    """
    temperature = 293.15
    valve = mass_flow_iso6358(1.0e5, 0.0, temperature, unit.directional_valve.sonic_conductance,
                              unit.directional_valve.critical_pressure_ratio)
    return bool(valve > choked_end_flow(1.0e5, temperature, unit.supply_pipe.inner_diameter))


def choke_substeps(machine, grid_spacing, time_step, temperature, cfl_max=DEFAULT_CFL_MAX):
    """Whole sub-steps per ``time_step`` that keep a choked supply pipe within the CFL limit.

    A sonic pipe exit reaches ``|u| + a = 2 a* = 1.83 a_0``, more than the flow a pipe that
    does not choke carries; where a supply pipe can choke (``supply_pipe_can_choke``) the step
    is divided so that ``1.02 * 1.83 a(T) dt / dx <= cfl_max``.

    Parameters
    ----------
    machine : pneumo_twin.models.parameters.Machine
    grid_spacing : float
        Cell width [m].
    time_step : float
        Requested step [s].
    temperature : float
        Highest stagnation temperature of the supply [K].
    cfl_max : float
        Largest Courant number [-].

    Returns
    -------
    int
        >= 1 (1 when no supply pipe can choke, or the step is small enough).
    """
    if not any(unit.supply_pipe is not None and supply_pipe_can_choke(unit)
               for unit in machine.units):
        return 1
    largest = largest_stable_time_step(
        grid_spacing, 1.02 * _CHOKED_WAVE_SPEED * sound_speed(temperature), cfl_max)
    return max(1, math.ceil(time_step / largest * (1.0 - 1e-12)))


DTVA_ERROR_LIMIT_PCT = 5.0
"""DTVA error in E_c beyond which an assessment warns [%]."""

DTVA_RELIABLE_CONDUCTANCE_RATIO = 0.1
"""``C_supply / C_valve`` above which DTVA's E_c is within ``DTVA_ERROR_LIMIT_PCT`` of the
extended model's (the rule of thumb of ``docs/extended.md``, from ``pneumo-twin extended
--map``) [-]."""


def supply_conductance(machine, unit, temperature=293.15):
    """Sonic conductance of a machine's supply as seen from a unit's valve [m^3/(s Pa)].

    The regulator (C_reg) and the supply pipe's choked end (C_pipe, its choked flow
    :func:`~pneumo_twin.physics.pipe_line.choked_end_flow` over ``p rho_0``) in series, by
    the usual rule for ISO 6358 components in series with b about 0.5,
    ``1 / C_supply^2 = 1 / C_reg^2 + 1 / C_pipe^2``.

    Parameters
    ----------
    machine : pneumo_twin.models.parameters.Machine
        With a regulator (extended supply).
    unit : pneumo_twin.models.parameters.ActuationUnit
        With a supply pipe.
    temperature : float
        Temperature of the supply air [K].

    Returns
    -------
    float
        C_supply [m^3/(s Pa)]; ``inf`` for a machine without a regulator (ideal supply).
    """
    if machine.regulator is None or unit.supply_pipe is None:
        return math.inf
    pipe = choked_end_flow(1.0e5, temperature, unit.supply_pipe.inner_diameter) / (
        1.0e5 * ISO6358_REFERENCE_DENSITY)
    regulator = machine.regulator.sonic_conductance
    return 1.0 / math.sqrt(1.0 / regulator ** 2 + 1.0 / pipe ** 2)


def supply_conductance_ratio(machine, unit, temperature=293.15):
    """``C_supply / C_valve`` [-]: the supply's conductance over the unit's directional valve's
    (``supply_conductance``); large for a stiff supply, below 1 for a starved one."""
    return supply_conductance(machine, unit, temperature) / \
        unit.directional_valve.sonic_conductance



def dtva_misestimates(machine, unit, temperature=293.15):
    """Whether a unit's supply is weak enough for DTVA (constant p_s) to misestimate its E_c
    by more than ``DTVA_ERROR_LIMIT_PCT``: ``C_supply / C_valve`` below
    ``DTVA_RELIABLE_CONDUCTANCE_RATIO``. False without an extended supply's parts."""
    if machine.regulator is None or unit.supply_pipe is None:
        return False
    return supply_conductance_ratio(machine, unit, temperature) < \
        DTVA_RELIABLE_CONDUCTANCE_RATIO


class SupplyNetwork:
    """The Section 4.2 supply network of one machine (extended model).

    Parameters
    ----------
    machine : pneumo_twin.models.parameters.Machine
        Its ``regulator``, ``inlet_pipe``, ``vessel`` and every ``unit.supply_pipe`` are used.
    distribution_pressure : float
        Plant distribution pressure p_d at the regulator inlet, absolute [Pa] (held constant).
    ambient : pneumo_twin.models.parameters.Ambient
        Ambient pressure (relief way) and temperature (walls, initial gas).
    distribution_temperature : float, optional
        Temperature of the distribution air [K]; default ``machine.supply_temperature``.
    grid_spacing : float
        Cell width of every pipe [m] (the paper: 10 mm).
    time_step : float
        Time step [s] (the paper: 2e-5 s); refused with a ``DomainError`` naming the pipe when
        it breaks the CFL condition. Divided into ``choke_substeps`` whole steps when a supply
        pipe can choke (``time_step`` then holds the step taken).
    pipe_heat_exchange : pneumo_twin.models.parameters.HeatExchange, optional
        Wall heat exchange of the pipes; default ``machine.supply_pipe_heat_exchange``.
    friction : {"blasius", "haaland", "none"}, optional
        Wall-friction model of the pipes; default ``machine.supply_pipe_friction``.
    initial_pressure : float, optional
        Initial uniform pressure of pipes and vessel [Pa]; default the regulator set point.
    cfl_max, design_mach, artificial_viscosity
        Passed to :class:`~pneumo_twin.physics.pipe_line.PipeNetwork`.

    Notes
    -----
    Topology: reservoir ``distribution`` (p_d) -> regulator -> ``inlet_pipe`` (left end)
    -> ``vessel`` (right end, direct connection) -> ``supply_pipe[<unit>]`` (left end, direct
    connection) -> the unit's draw (right end, prescribed mass flow); relief to the
    reservoir ``ambient``. The regulator starts closed (opening 0).
    """

    def __init__(self, machine: Machine, *, distribution_pressure: float,
                 ambient: Ambient = Ambient(), distribution_temperature: float | None = None,
                 grid_spacing: float = DEFAULT_GRID_SPACING,
                 time_step: float = DEFAULT_TIME_STEP,
                 pipe_heat_exchange: HeatExchange | None = None,
                 friction: str | None = None, initial_pressure: float | None = None,
                 cfl_max: float = DEFAULT_CFL_MAX, design_mach: float = DEFAULT_DESIGN_MACH,
                 artificial_viscosity: float = DEFAULT_ARTIFICIAL_VISCOSITY):
        for key in ("regulator", "inlet_pipe", "vessel"):
            if getattr(machine, key) is None:
                raise DomainError(f"{machine.name}.{key}", None, "given for the extended supply")
        for i, unit in enumerate(machine.units):
            if unit.supply_pipe is None:
                raise DomainError(f"{machine.name}.units[{i}].supply_pipe", None,
                                  "given for the extended supply")
        heat = pipe_heat_exchange or machine.supply_pipe_heat_exchange
        friction = friction or machine.supply_pipe_friction
        regulator = machine.regulator
        t_amb = ambient.temperature
        t_dist = machine.supply_temperature if distribution_temperature is None \
            else distribution_temperature
        p0 = regulator.set_pressure if initial_pressure is None else initial_pressure
        self.machine_name = machine.name
        self.unit_names = tuple(unit.name for unit in machine.units)
        self._units = tuple(machine.units)
        self.distribution_pressure = float(distribution_pressure)
        substeps = choke_substeps(machine, grid_spacing, time_step, max(t_amb, t_dist),
                                  cfl_max)
        time_step = time_step / substeps
        net = PipeNetwork(time_step, cfl_max=cfl_max, design_mach=design_mach,
                          artificial_viscosity=artificial_viscosity)
        pipe_options = dict(grid_spacing=grid_spacing, friction=friction,
                            heat_exchange=heat.mode,
                            heat_transfer_coefficient=heat.heat_transfer_coefficient,
                            wall_temperature=t_amb, initial_pressure=p0,
                            initial_temperature=t_amb)
        add_regulated_supply(net, machine, distribution_pressure, t_dist, p0, t_amb,
                             pipe_options, ambient_pressure=ambient.pressure)
        self._pipe_names = []
        for unit in machine.units:
            name = f"supply_pipe[{unit.name}]"
            net.add_pipe(name, unit.supply_pipe.length, unit.supply_pipe.inner_diameter,
                         roughness=unit.supply_pipe.roughness, **pipe_options)
            net.connect_volume(name, "left", "vessel")
            net.connect_flow(name, "right", inflow_temperature=t_amb)
            net.add_probe("end", name, "right")
            self._pipe_names.append(name)
        net.add_probe("volume", "vessel")
        net.build()
        self.network = net
        self.time_step = net.time_step
        self.initial_stored_mass = net.stored_mass()

    @property
    def time(self) -> float:
        """Simulated time since construction [s]."""
        return self.network.time

    @property
    def cell_count(self) -> int:
        """Number of pipe cells of the network."""
        return self.network.cell_count

    def valve_inlet_state(self, unit_mass_flows: Sequence[float] | Mapping[str, float] | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
        """Current ``(pressure [Pa], temperature [K])`` arrays at the units' valve inlets.

        Parameters
        ----------
        unit_mass_flows : optional
            The draws the face state is evaluated with (as in ``advance``); default zero.
        """
        draws = (np.zeros(len(self.unit_names)) if unit_mass_flows is None
                 else _draw_matrix(self.unit_names, unit_mass_flows, 1)[0])
        return self.network.end_face_states(self._pipe_names, "right", draws)

    def line_coupling_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per unit ``(wave pressure [Pa], temperature [K], impedance [Pa s/kg])`` at its valve
        inlet: the pipe-end state at zero draw (the wave arriving along the supply pipe alone)
        and the pipe's characteristic impedance Z = a / A there, so that the valve inlet sees
        ``p_s = p_w - Z q`` (``physics.components.line_coupled_supply_flow``)."""
        pressure, temperature = self.valve_inlet_state()
        return pressure, temperature, sound_speed(temperature) / self._pipe_areas()

    def _pipe_areas(self):
        """Bores of the units' supply pipes [m^2]."""
        if getattr(self, "_supply_pipe_areas", None) is None:
            self._supply_pipe_areas = np.array([math.pi / 4.0 * unit.supply_pipe.inner_diameter
                                                ** 2 for unit in self._units])
        return self._supply_pipe_areas

    def line_ends(self) -> tuple[np.ndarray, np.ndarray]:
        """``(end rows, bores [m^2])`` of the units' supply pipes at their valves, for a
        compiled caller of ``line_coupling_state`` (``models/line_stretch.py``)."""
        return self.network.end_rows(self._pipe_names, "right"), self._pipe_areas()

    def block_from_samples(self, time, pressure, temperature) -> SupplyBlock:
        """The ``SupplyBlock`` of a block a compiled caller stepped, from the valve-inlet
        ``pressure`` [Pa] and ``temperature`` [K] (``(n_units, steps)``) at ``time`` [s]."""
        return self._block(time, pressure, temperature)

    def vessel_state(self) -> tuple:
        """``(pressure [Pa], temperature [K], mass [kg])`` of the vessel."""
        return self.network.volume_state("vessel")

    def regulator_outlet_state(self) -> tuple:
        """``(pressure [Pa], temperature [K])`` at the regulator outlet (section C_n, the inlet
        pipe's regulator end face)."""
        return self.network.end_face_state("inlet_pipe", "left")

    def advance(self, duration: float,
                unit_mass_flows: Sequence[float] | Mapping[str, float]) -> SupplyBlock:
        """Advance the network by ``duration`` under the units' draws.

        Parameters
        ----------
        duration : float
            Block length [s], a whole number of time steps.
        unit_mass_flows : sequence or mapping
            Per unit (configuration order, or a mapping unit name -> value, missing units
            drawing nothing): the mass flow drawn at its valve inlet [kg/s], a number held
            over the block or an array with one value per time step.

        Returns
        -------
        SupplyBlock
            Valve-inlet pressure and temperature at the end of every step, and the cumulative
            masses.

        Raises
        ------
        DomainError
            Bad arguments; a step breaking the CFL condition (naming the pipe, its wave speed
            and the largest stable step). The network is left at the last completed step. A
            draw above the choked capacity of a supply pipe is limited by it
            (``choke_backlog``).
        """
        steps = _step_count(duration, self.time_step)
        draws = _draw_matrix(self.unit_names, unit_mass_flows, steps)
        samples = self.network.advance(steps, draws[0] if draws.shape[0] == 1 else draws)
        n_units = len(self.unit_names)
        return self._block(samples.time, samples.pressure[:n_units],
                           samples.temperature[:n_units])

    def choke_backlog(self):
        """Per unit, the mass it drew that its choked supply pipe has not passed yet [kg].

        When a supply pipe's end chokes (its face sonic), it passes its choked flow only; the
        rest of the draw is passed in the following steps (``PipeNetwork.flow_backlog``).
        Counted as delivered to the unit and as mass missing from the network, so that the
        balances hold while it is carried.
        """
        return self.network.flow_backlogs()[:len(self.unit_names)]

    def _block(self, time, pressure, temperature):
        supplied, relieved = self.network.regulator_masses("inlet_pipe", "left")
        backlog = self.choke_backlog()
        return SupplyBlock(
            unit_names=self.unit_names, time=time, valve_inlet_pressure=pressure,
            valve_inlet_temperature=temperature, regulator_inflow_mass=supplied,
            regulator_relief_mass=relieved,
            unit_outflow_mass=self.network.flow_masses()[:len(self.unit_names)] + backlog,
            stored_mass=self.network.stored_mass() - float(backlog.sum()),
            initial_stored_mass=self.initial_stored_mass)


class IdealSupply:
    """The ideal supply of the paper's Section 3: constant p_s and T_s at every valve inlet.

    Parameters
    ----------
    unit_names : sequence of str
        The actuation units.
    supply_pressure : float
        p_s, absolute [Pa].
    supply_temperature : float
        T_s [K].
    time_step : float
        Sampling step of ``advance`` [s].

    Notes
    -----
    Same interface as ``SupplyNetwork``: nothing is stored, so the "regulator inflow" is the
    sum of the draws and the stored mass is zero.
    """

    def __init__(self, unit_names: Sequence[str], supply_pressure: float,
                 supply_temperature: float, time_step: float = DEFAULT_TIME_STEP):
        if not (math.isfinite(supply_pressure) and supply_pressure > 0):
            raise DomainError("supply_pressure", supply_pressure, "> 0 Pa")
        if not (math.isfinite(supply_temperature) and supply_temperature > 0):
            raise DomainError("supply_temperature", supply_temperature, "> 0 K")
        if not (math.isfinite(time_step) and time_step > 0):
            raise DomainError("time_step", time_step, "> 0 s")
        self.unit_names = tuple(unit_names)
        self.supply_pressure = float(supply_pressure)
        self.supply_temperature = float(supply_temperature)
        self.time_step = float(time_step)
        self.time = 0.0
        self.initial_stored_mass = 0.0
        self._drawn = np.zeros(len(self.unit_names))

    @classmethod
    def from_machine(cls, machine: Machine, time_step: float = DEFAULT_TIME_STEP) -> IdealSupply:
        """The ideal supply of a ``Machine``: its ``supply_pressure`` and ``supply_temperature``."""
        return cls([unit.name for unit in machine.units], machine.supply_pressure,
                   machine.supply_temperature, time_step)

    def valve_inlet_state(self, unit_mass_flows: Sequence[float] | Mapping[str, float] | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
        """``(pressure [Pa], temperature [K])`` arrays at the valve inlets: p_s and T_s."""
        n = len(self.unit_names)
        return np.full(n, self.supply_pressure), np.full(n, self.supply_temperature)

    def line_coupling_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p_s [Pa], T_s [K], zero impedance)`` per unit: the ideal supply holds p_s."""
        pressure, temperature = self.valve_inlet_state()
        return pressure, temperature, np.zeros(len(self.unit_names))

    def advance(self, duration: float,
                unit_mass_flows: Sequence[float] | Mapping[str, float]) -> SupplyBlock:
        """Advance by ``duration``; see ``SupplyNetwork.advance``."""
        steps = _step_count(duration, self.time_step)
        draws = _draw_matrix(self.unit_names, unit_mass_flows, steps)
        self._drawn += (draws.sum(axis=0) if draws.shape[0] == steps else draws[0] * steps) \
            * self.time_step
        t0 = self.time
        self.time = t0 + steps * self.time_step
        n = len(self.unit_names)
        total = float(self._drawn.sum())
        return SupplyBlock(
            unit_names=self.unit_names, time=t0 + self.time_step * np.arange(1, steps + 1),
            valve_inlet_pressure=np.full((n, steps), self.supply_pressure),
            valve_inlet_temperature=np.full((n, steps), self.supply_temperature),
            regulator_inflow_mass=total, regulator_relief_mass=0.0,
            unit_outflow_mass=self._drawn.copy(), stored_mass=0.0, initial_stored_mass=0.0)


def build_supply(machine: Machine, *, distribution_pressure: float, ambient: Ambient = Ambient(),
                 **options) -> SupplyNetwork | IdealSupply:
    """The supply a machine's ``supply_model`` asks for.

    Parameters
    ----------
    machine : pneumo_twin.models.parameters.Machine
        The machine.
    distribution_pressure : float
        Plant distribution p_d, absolute [Pa] (extended model only).
    ambient : pneumo_twin.models.parameters.Ambient
        Ambient conditions.
    **options
        ``SupplyNetwork`` keywords (extended), or ``time_step`` (ideal).

    Returns
    -------
    SupplyNetwork or IdealSupply
    """
    if machine.supply_model == "extended":
        return SupplyNetwork(machine, distribution_pressure=distribution_pressure,
                             ambient=ambient, **options)
    return IdealSupply.from_machine(machine, options.get("time_step", DEFAULT_TIME_STEP))


# --- grid convergence -----------------------------------------------------------------------

@dataclass(frozen=True)
class GridRun:
    """One grid of ``grid_convergence_study``.

    Attributes
    ----------
    grid_spacing : float
        Requested cell width [m].
    time_step : float
        CFL-matched time step [s].
    cells : int
        Number of pipe cells.
    time : ndarray, shape (n,)
        Times of the common comparison base [s] (every ``draw_time_step``).
    valve_inlet_pressure : ndarray, shape (n_units, n)
        Valve-inlet pressure on that base, absolute [Pa].
    regulator_inflow_per_cycle : ndarray, shape (cycles,)
        Mass taken from the plant distribution in each cycle [kg].
    unit_outflow_per_cycle : ndarray, shape (n_units, cycles)
        Mass delivered to each unit in each cycle [kg].
    stored_mass_change_per_cycle : ndarray, shape (cycles,)
        Change of the mass stored in pipes and vessel over each cycle [kg].
    """

    grid_spacing: float
    time_step: float
    cells: int
    time: np.ndarray
    valve_inlet_pressure: np.ndarray
    regulator_inflow_per_cycle: np.ndarray
    unit_outflow_per_cycle: np.ndarray
    stored_mass_change_per_cycle: np.ndarray


def _resample_draw(draw, draw_time_step, time_step, steps):
    """Per-step draws that carry exactly the mass of a piecewise-constant draw history."""
    cumulative = np.concatenate([[0.0], np.cumsum(draw) * draw_time_step])
    edges = np.arange(len(draw) + 1) * draw_time_step
    mass = np.interp(np.arange(steps + 1) * time_step, edges, cumulative)
    return np.diff(mass) / time_step


def grid_convergence_study(machine: Machine, draw_history: Sequence, *, draw_time_step: float,
                           distribution_pressure: float, ambient: Ambient = Ambient(),
                           cycles: int = 1,
                           grid_spacings=(0.04, 0.02, 0.01),
                           reference_grid_spacing=DEFAULT_GRID_SPACING,
                           reference_time_step: float = DEFAULT_TIME_STEP,
                           **options) -> list[GridRun]:
    """Run the supply network of a machine on several grids under one per-cycle draw history.

    Parameters
    ----------
    machine : pneumo_twin.models.parameters.Machine
        The machine (extended supply parameters).
    draw_history : mapping or sequence
        Per unit (mapping unit name -> array, or arrays in unit order): the mass flow drawn at
        its valve inlet over ONE work cycle [kg/s], piecewise constant over samples of
        ``draw_time_step``; all of the same length. Repeated ``cycles`` times.
    draw_time_step : float
        Sample step of the draw history [s]; the cycle lasts ``len(draw) * draw_time_step``.
    distribution_pressure : float
        Plant distribution p_d, absolute [Pa].
    ambient : pneumo_twin.models.parameters.Ambient
        Ambient conditions.
    cycles : int
        Number of cycles simulated.
    grid_spacings : sequence of float
        Cell widths to run [m]; the paper's 10 mm with 20 and 40 mm by default.
    reference_grid_spacing, reference_time_step : float
        The pair that fixes the Courant number: ``dt = reference_time_step * dx /
        reference_grid_spacing`` (the paper: 10 mm and 2e-5 s).
    **options
        Further ``SupplyNetwork`` keywords (``pipe_heat_exchange``, ``friction``, ...).

    Returns
    -------
    list of GridRun
        One per grid spacing, in the order given.

    Notes
    -----
    Each grid receives, step by step, exactly the mass of the draw history (the draw is
    resampled through its cumulative mass). The valve-inlet pressure is compared on the draw
    samples' time base. With the actuation units coupled (issue 6, later), the per-cycle air
    mass of a case (A_331) will differ between grids; for now the draw is prescribed and the
    grids differ in the pressure they deliver and in the regulator inflow per cycle.
    """
    names = tuple(unit.name for unit in machine.units)
    if isinstance(draw_history, dict):
        columns = [np.asarray(draw_history.get(name, 0.0), dtype=float) for name in names]
    else:
        columns = [np.asarray(c, dtype=float) for c in draw_history]
    lengths = {c.size for c in columns if c.ndim == 1}
    if len(columns) != len(names) or len(lengths) != 1:
        raise DomainError("draw_history", f"{len(columns)} columns",
                          f"one array per unit ({len(names)}), all of one length")
    n_samples = lengths.pop()
    columns = [np.broadcast_to(c, (n_samples,)) for c in columns]
    cycle_time = n_samples * draw_time_step
    cycles = int(cycles)
    if cycles < 1:
        raise DomainError("cycles", cycles, ">= 1")
    runs = []
    for dx in grid_spacings:
        dt = reference_time_step * dx / reference_grid_spacing
        supply = SupplyNetwork(machine, distribution_pressure=distribution_pressure,
                               ambient=ambient, grid_spacing=dx, time_step=dt, **options)
        steps_per_cycle = int(round(cycle_time / dt))
        cycle_draws = np.stack([_resample_draw(c, draw_time_step, dt, steps_per_cycle)
                                for c in columns], axis=1)
        base = np.arange(1, cycles * n_samples + 1) * draw_time_step
        pressures = np.zeros((len(names), cycles * n_samples))
        inflow, outflow, stored = [], [], []
        previous = supply.advance(0.0, [0.0] * len(names))
        for k in range(cycles):
            block = supply.advance(steps_per_cycle * dt, list(cycle_draws.T))
            window = slice(k * n_samples, (k + 1) * n_samples)
            for j in range(len(names)):
                pressures[j, window] = np.interp(base[window], block.time,
                                                 block.valve_inlet_pressure[j])
            inflow.append(block.regulator_inflow_mass - previous.regulator_inflow_mass)
            outflow.append(block.unit_outflow_mass - previous.unit_outflow_mass)
            stored.append(block.stored_mass - previous.stored_mass)
            previous = block
        runs.append(GridRun(grid_spacing=float(dx), time_step=float(dt),
                            cells=supply.cell_count, time=base,
                            valve_inlet_pressure=pressures,
                            regulator_inflow_per_cycle=np.array(inflow),
                            unit_outflow_per_cycle=np.array(outflow).T,
                            stored_mass_change_per_cycle=np.array(stored)))
    return runs
