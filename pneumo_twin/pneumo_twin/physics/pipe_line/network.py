"""The pipe network object: pipes, volumes, reservoirs, valve ways and regulators.

Offers ``PipeNetwork`` (build a topology, then ``advance`` it with the compiled kernel of
:mod:`pneumo_twin.physics.pipe_line._maccormack`), ``NetworkSamples`` and the constants
``END_KINDS``, ``FRICTION_MODELS``, ``PIPE_HEAT_EXCHANGE_MODES``, ``DEFAULT_GRID_SPACING``,
``DEFAULT_TIME_STEP``, ``DEFAULT_DESIGN_MACH``, ``DEFAULT_ARTIFICIAL_VISCOSITY``.
"""

import math
from dataclasses import dataclass

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.pipe_line._boundary import _end_flux
from pneumo_twin.physics.pipe_line._layout import (
    _C_ENER, _C_MOM, _C_RHO, _C_ROWS, _CFL_BROKEN, _CV, _EF_C_A, _EF_COLS, _EF_DPC_A,
    _EF_DPC_B, _EF_C_B, _EF_MASS_A, _EF_MASS_B, _EF_MASS_OUT, _EF_P, _EF_T, _EF_T_IN, _EF_BACKLOG,
    _EI_COLS, _EI_FLOW, _EI_KIND, _EI_PIPE, _EI_REG, _EI_VOL_A, _EI_VOL_B, _END_CLOSED,
    _END_FLOW, _END_ORIFICE, _END_VOLUME, _FRICTION_CODES, _G1, _HEAT_CODES, _OK, _PF_AREA,
    _PF_COLS, _PF_DX, _PF_FRIC_LAM, _PF_FRIC_TURB, _PF_G_LAM, _PF_G_TURB, _PF_HAALAND_A,
    _PF_HEAT, _PF_INV_2D, _PF_KAPPA, _PF_LAMBDA, _PF_RE_COEF, _PF_TR_C0, _PF_TR_C1, _PF_TWALL,
    _PF_WAVE_LIMIT, _PI_COLS, _PROBE_CELL, _PROBE_END, _PROBE_VOLUME, _R, _RF_COLS, _RF_Y,
    _VF_COLS, _VF_ENERGY, _VF_ENERGY_S, _VF_MASS, _VF_MASS_IN, _VF_MASS_S,
    _VF_P, _VF_P_S, _VF_T, _VF_T_S, _VF_TWALL, _VF_VOLUME, _VOL_ADIABATIC, _VOL_ISOTHERMAL,
    _VOL_RESERVOIR)
from pneumo_twin.physics.pipe_line._maccormack import _advance_network
from pneumo_twin.physics.pipe_line.correlations import (_BLASIUS, _RE_LAMINAR, _RE_TURBULENT,
                                                        DEFAULT_CFL_MAX, air_dynamic_viscosity,
                                                        darcy_friction_factor,
                                                        largest_stable_time_step, sound_speed)
from pneumo_twin.physics.valve_flow import check_valve_way
from pneumo_twin.validation import require_choice, require_positive, require_range

__all__ = ["END_KINDS", "FRICTION_MODELS", "PIPE_HEAT_EXCHANGE_MODES", "DEFAULT_GRID_SPACING",
           "DEFAULT_TIME_STEP", "DEFAULT_DESIGN_MACH", "DEFAULT_ARTIFICIAL_VISCOSITY",
           "PipeNetwork", "NetworkSamples"]

DEFAULT_GRID_SPACING = 0.01
"""Grid spacing of the paper's extended model (Section 4.2) [m]."""

DEFAULT_TIME_STEP = 2e-5
"""Time step of the paper's extended model (Section 4.2) [s]."""

DEFAULT_DESIGN_MACH = 0.3
"""Flow Mach number allowed for in the build-time CFL check, ``|u| <= M a`` [-]."""

DEFAULT_ARTIFICIAL_VISCOSITY = 0.5
"""Coefficient kappa of the pressure-switched artificial viscosity [-]."""

FRICTION_MODELS = ("none", "blasius", "haaland")
"""Wall-friction models: none; laminar 64/Re with Blasius or Haaland above Re = 4000."""

PIPE_HEAT_EXCHANGE_MODES = ("adiabatic", "convective", "isothermal")
"""Heat exchange with the wall: none, h (T_wall - T) per wall area, or T held at T_wall."""

END_KINDS = ("closed", "volume", "orifice", "regulator", "flow", "junction")
"""What a pipe end may be coupled to."""


@dataclass(frozen=True)
class NetworkSamples:
    """Probe samples taken by :meth:`PipeNetwork.advance`.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Sample times [s], at the end of the sampled steps.
    pressure : ndarray, shape (n_probes, n)
        Pressure at each probe, absolute [Pa].
    temperature : ndarray, shape (n_probes, n)
        Temperature at each probe [K].
    """

    time: np.ndarray
    pressure: np.ndarray
    temperature: np.ndarray


_SIDES = {"left": 0, "right": 1}


class PipeNetwork:
    """Pipes (MacCormack), 0-D volumes, reservoirs, valve ways and regulators, advanced together.

    Build the topology with ``add_*``/``connect_*``/``join``, optionally ``add_probe``, then
    ``advance``. Every pipe end not connected is closed. The topology is frozen by ``build()``
    (called by the first ``advance``), which also checks the time step against the CFL
    condition of every pipe.

    Parameters
    ----------
    time_step : float
        Time step dt [s] (the paper: 2e-5 s).
    cfl_max : float
        Largest Courant number ``(|u| + a) dt / dx`` accepted [-].
    design_mach : float
        Flow Mach number M allowed for in the build-time check: a pipe is refused when
        ``(1 + M) a(T_max) dt / dx > cfl_max`` [-].
    max_operating_temperature : float, optional
        T_max of the build-time check [K]; default: the highest temperature given to the
        network (initial, wall, reservoir and inflow temperatures).
    artificial_viscosity : float
        Coefficient kappa of the pressure-switched artificial viscosity [-], 0 to disable.

    Notes
    -----
    The scheme, its boundary conditions and its conservation properties are described in the
    module docstring. Cell ``i`` of a pipe of length L with N cells spans
    ``[i L/N, (i+1) L/N]``; the requested grid spacing is rounded to divide L exactly.
    """

    def __init__(self, time_step=DEFAULT_TIME_STEP, *, cfl_max=DEFAULT_CFL_MAX,
                 design_mach=DEFAULT_DESIGN_MACH, max_operating_temperature=None,
                 artificial_viscosity=DEFAULT_ARTIFICIAL_VISCOSITY):
        self.time_step = require_positive("time_step", time_step, "s")
        self.cfl_max = require_positive("cfl_max", cfl_max)
        self.design_mach = require_positive("design_mach", design_mach, allow_zero=True)
        if max_operating_temperature is not None:
            require_positive("max_operating_temperature", max_operating_temperature, "K")
        self.max_operating_temperature = max_operating_temperature
        self.artificial_viscosity = require_positive("artificial_viscosity",
                                                     artificial_viscosity, allow_zero=True)
        self.time = 0.0
        self.step_count = 0
        self._pipes = []
        self._pipe_index = {}
        self._volumes = []
        self._volume_index = {}
        self._ends = {}
        self._regulators = []
        self._flow_ends = []
        self._probes = []
        self._built = False

    # -- topology ---------------------------------------------------------------------------

    def _require_open(self):
        if self._built:
            raise DomainError("network", "built", "not yet built: the topology is frozen by "
                                                  "build() and the first advance()")

    def add_pipe(self, name, length, inner_diameter, *, grid_spacing=DEFAULT_GRID_SPACING,
                 roughness=1.5e-6, friction="blasius", heat_exchange="adiabatic",
                 heat_transfer_coefficient=0.0, wall_temperature=293.15,
                 initial_pressure=101325.0, initial_temperature=293.15, initial_velocity=0.0):
        """Add a pipe discretised in ``round(length / grid_spacing)`` cells (at least 3).

        Parameters
        ----------
        name : str
            Unique pipe name, used in errors.
        length : float
            Pipe length L [m].
        inner_diameter : float
            Inner diameter D [m].
        grid_spacing : float
            Requested cell width dx [m].
        roughness : float
            Absolute wall roughness epsilon [m] (Haaland friction only).
        friction : {"blasius", "haaland", "none"}
            Wall-friction model (``darcy_friction_factor``).
        heat_exchange : {"adiabatic", "convective", "isothermal"}
            Wall heat exchange; "convective" uses ``heat_transfer_coefficient``.
        heat_transfer_coefficient : float
            Wall heat-transfer coefficient h [W/(m^2 K)].
        wall_temperature : float
            Wall temperature T_wall [K]; also sets the viscosity (Sutherland).
        initial_pressure : float
            Initial uniform pressure, absolute [Pa].
        initial_temperature : float
            Initial uniform temperature [K].
        initial_velocity : float
            Initial uniform velocity along +x [m/s].

        Returns
        -------
        str
            The pipe name.
        """
        self._require_open()
        if name in self._pipe_index:
            raise DomainError("name", name, "a pipe name not used yet")
        length = require_positive(f"{name}.length", length, "m")
        diameter = require_positive(f"{name}.inner_diameter", inner_diameter, "m")
        dx_requested = require_positive(f"{name}.grid_spacing", grid_spacing, "m")
        cells = max(3, int(round(length / dx_requested)))
        spec = dict(
            name=name, length=length, diameter=diameter, cells=cells, dx=length / cells,
            roughness=require_positive(f"{name}.roughness", roughness, "m", allow_zero=True),
            friction=require_choice(f"{name}.friction", friction, FRICTION_MODELS),
            heat_exchange=require_choice(f"{name}.heat_exchange", heat_exchange,
                                         PIPE_HEAT_EXCHANGE_MODES),
            h=require_positive(f"{name}.heat_transfer_coefficient", heat_transfer_coefficient,
                               "W/(m^2 K)", allow_zero=True),
            wall_temperature=require_positive(f"{name}.wall_temperature", wall_temperature,
                                              "K"),
            p0=require_positive(f"{name}.initial_pressure", initial_pressure, "Pa"),
            t0=require_positive(f"{name}.initial_temperature", initial_temperature, "K"),
            u0=float(initial_velocity),
        )
        self._pipe_index[name] = len(self._pipes)
        self._pipes.append(spec)
        return name

    def _add_volume(self, name, kind, volume, pressure, temperature, wall_temperature):
        self._require_open()
        if name in self._volume_index:
            raise DomainError("name", name, "a volume name not used yet")
        self._volume_index[name] = len(self._volumes)
        self._volumes.append(dict(name=name, kind=kind, volume=volume, p0=pressure,
                                  t0=temperature, wall_temperature=wall_temperature))
        return name

    def add_volume(self, name, volume, *, heat_exchange="isothermal", initial_pressure=101325.0,
                   initial_temperature=293.15, wall_temperature=None):
        """Add a rigid 0-D volume (a vessel), adiabatic or isothermal.

        Parameters
        ----------
        name : str
            Unique volume name.
        volume : float
            Internal volume V [m^3].
        heat_exchange : {"isothermal", "adiabatic"}
            Heat-exchange limit (:mod:`pneumo_twin.physics.vessel`).
        initial_pressure : float
            Initial pressure, absolute [Pa].
        initial_temperature : float
            Initial temperature [K].
        wall_temperature : float, optional
            Temperature held when isothermal [K]; default ``initial_temperature``.

        Returns
        -------
        str
            The volume name.
        """
        kind = {"adiabatic": _VOL_ADIABATIC, "isothermal": _VOL_ISOTHERMAL}[
            require_choice(f"{name}.heat_exchange", heat_exchange, ("adiabatic", "isothermal"))]
        t0 = require_positive(f"{name}.initial_temperature", initial_temperature, "K")
        wall = t0 if wall_temperature is None else require_positive(
            f"{name}.wall_temperature", wall_temperature, "K")
        if kind == _VOL_ISOTHERMAL:
            t0 = wall
        return self._add_volume(
            name, kind, require_positive(f"{name}.volume", volume, "m^3"),
            require_positive(f"{name}.initial_pressure", initial_pressure, "Pa"), t0, wall)

    def add_reservoir(self, name, pressure, temperature):
        """Add a reservoir of fixed pressure and temperature (plant distribution, ambient).

        Parameters
        ----------
        name : str
            Unique volume name.
        pressure : float
            Pressure, absolute [Pa].
        temperature : float
            Temperature [K].

        Returns
        -------
        str
            The reservoir name; ``reservoir_outflow_mass(name)`` counts what it delivers.
        """
        return self._add_volume(name, _VOL_RESERVOIR, math.inf,
                                require_positive(f"{name}.pressure", pressure, "Pa"),
                                require_positive(f"{name}.temperature", temperature, "K"),
                                float(temperature))

    def _end_key(self, pipe, side):
        if pipe not in self._pipe_index:
            raise DomainError("pipe", pipe, "the name of a pipe of the network")
        key = (self._pipe_index[pipe], _SIDES[require_choice("side", side, tuple(_SIDES))])
        if key in self._ends:
            raise DomainError(f"{pipe}.{side}", self._ends[key]["kind"], "an end not yet "
                                                                         "connected")
        return key

    def _volume(self, name):
        if name not in self._volume_index:
            raise DomainError("volume", name, "the name of a volume or reservoir of the network")
        return self._volume_index[name]

    def connect_volume(self, pipe, side, volume):
        """Open a pipe end directly into a volume or reservoir (no restriction).

        Parameters
        ----------
        pipe : str
            Pipe name.
        side : {"left", "right"}
            The end at x = 0 or at x = L.
        volume : str
            Volume or reservoir name.
        """
        self._require_open()
        key = self._end_key(pipe, side)
        self._ends[key] = dict(kind="volume", vol_a=self._volume(volume))

    def connect_orifice(self, pipe, side, volume, sonic_conductance, critical_pressure_ratio,
                        subsonic_index=0.5, cracking_pressure=0.0):
        """Connect a pipe end to a volume or reservoir through an ISO 6358 valve way.

        Parameters
        ----------
        pipe : str
            Pipe name.
        side : {"left", "right"}
            The end at x = 0 or at x = L.
        volume : str
            Volume or reservoir name.
        sonic_conductance : float
            C [m^3/(s Pa)].
        critical_pressure_ratio : float
            b [-].
        subsonic_index : float
            m [-].
        cracking_pressure : float
            dp_c [Pa], both directions.
        """
        self._require_open()
        key = self._end_key(pipe, side)
        check_valve_way(f"{pipe}.{side}", sonic_conductance, critical_pressure_ratio,
                        subsonic_index, cracking_pressure)
        self._ends[key] = dict(kind="orifice", vol_a=self._volume(volume),
                               way_a=(sonic_conductance, critical_pressure_ratio,
                                      subsonic_index, cracking_pressure))

    def connect_regulator(self, pipe, side, *, supply, relief, set_pressure, sonic_conductance,
                          critical_pressure_ratio, relief_sonic_conductance, proportional_band,
                          time_constant, subsonic_index=0.5, initial_opening=0.0):
        """Feed a pipe end through a relieving pressure regulator.

        Parameters
        ----------
        pipe : str
            Pipe name (the regulator outlet is its end).
        side : {"left", "right"}
            The end at x = 0 or at x = L.
        supply : str
            Reservoir or volume at the regulator inlet (plant distribution p_d).
        relief : str
            Reservoir the relief way vents to (ambient).
        set_pressure, sonic_conductance, critical_pressure_ratio, relief_sonic_conductance, \
proportional_band, time_constant, subsonic_index
            The regulator of :mod:`pneumo_twin.physics.regulator` ([Pa], [m^3/(s Pa)], [-],
            [m^3/(s Pa)], [Pa], [s], [-]).
        initial_opening : float
            Poppet opening y at t = 0, in [-1, 1] [-].
        """
        self._require_open()
        key = self._end_key(pipe, side)
        check_valve_way("regulator", sonic_conductance, critical_pressure_ratio, subsonic_index)
        check_valve_way("regulator.relief", relief_sonic_conductance, critical_pressure_ratio,
                        subsonic_index)
        regulator = dict(
            set_pressure=require_positive("regulator.set_pressure", set_pressure, "Pa"),
            band=require_positive("regulator.proportional_band", proportional_band, "Pa"),
            tau=require_positive("regulator.time_constant", time_constant, "s"),
            c_supply=float(sonic_conductance), c_relief=float(relief_sonic_conductance),
            y0=require_range("regulator.initial_opening", initial_opening, ge=-1.0, le=1.0))
        self._regulators.append(regulator)
        way = (0.0, critical_pressure_ratio, subsonic_index, 0.0)
        self._ends[key] = dict(kind="orifice", vol_a=self._volume(supply),
                               vol_b=self._volume(relief), way_a=way, way_b=way,
                               regulator=len(self._regulators) - 1)

    def connect_flow(self, pipe, side, *, inflow_temperature=293.15):
        """Prescribe the mass flow through a pipe end (given to ``advance``).

        Parameters
        ----------
        pipe : str
            Pipe name.
        side : {"left", "right"}
            The end at x = 0 or at x = L.
        inflow_temperature : float
            Stagnation temperature of a negative (into the pipe) flow [K].

        Returns
        -------
        int
            Column of this flow in the ``flows`` of ``advance``; positive flow LEAVES the pipe.
        """
        self._require_open()
        key = self._end_key(pipe, side)
        self._ends[key] = dict(kind="flow", flow=len(self._flow_ends),
                               t_in=require_positive("inflow_temperature", inflow_temperature,
                                                     "K"))
        self._flow_ends.append(key)
        return len(self._flow_ends) - 1

    def join(self, *ends, volume=None, name=None):
        """Join pipe ends at a junction node (a small adiabatic 0-D volume).

        Parameters
        ----------
        *ends : (str, str)
            Two or more ``(pipe, side)`` pairs.
        volume : float, optional
            Node volume [m^3]; default half a cell of each joined pipe, the least that keeps
            the explicit node update stable at CFL <= 1.
        name : str, optional
            Node name; default ``"junction:" + pipe names``.

        Returns
        -------
        str
            The node (volume) name.
        """
        self._require_open()
        if len(ends) < 2:
            raise DomainError("ends", len(ends), ">= 2 (pipe, side) pairs")
        keys = [self._end_key(pipe, side) for pipe, side in ends]
        specs = [self._pipes[k[0]] for k in keys]
        if volume is None:
            volume = sum(0.5 * math.pi / 4 * s["diameter"] ** 2 * s["dx"] for s in specs)
        name = name or "junction:" + "+".join(s["name"] for s in specs)
        node = self.add_volume(name, volume, heat_exchange="adiabatic",
                               initial_pressure=float(np.mean([s["p0"] for s in specs])),
                               initial_temperature=float(np.mean([s["t0"] for s in specs])))
        for key in keys:
            self._ends[key] = dict(kind="volume", vol_a=self._volume_index[node],
                                   junction=True)
        return node

    def add_probe(self, kind, name, side_or_index=None):
        """Sample a pressure and temperature at every ``sample_every`` steps of ``advance``.

        Parameters
        ----------
        kind : {"end", "volume", "cell"}
            A pipe end face (``name`` a pipe, ``side_or_index`` "left"/"right"), a volume
            (``name``), or a cell (``name`` a pipe, ``side_or_index`` the cell index).
        name : str
            Pipe or volume name.
        side_or_index : str or int
            See ``kind``.

        Returns
        -------
        int
            Row of this probe in the samples.
        """
        self._require_open()
        if kind == "end":
            if name not in self._pipe_index:
                raise DomainError("pipe", name, "the name of a pipe of the network")
            p = self._pipe_index[name]
            side = require_choice("side", side_or_index, tuple(_SIDES))
            self._probes.append((_PROBE_END, 2 * p + _SIDES[side]))
        elif kind == "volume":
            self._probes.append((_PROBE_VOLUME, self._volume(name)))
        elif kind == "cell":
            if name not in self._pipe_index:
                raise DomainError("pipe", name, "the name of a pipe of the network")
            spec = self._pipes[self._pipe_index[name]]
            if not (isinstance(side_or_index, (int, np.integer))
                    and 0 <= side_or_index < spec["cells"]):
                raise DomainError("cell", side_or_index, f"an index in [0, {spec['cells']})")
            self._probes.append((_PROBE_CELL, (self._pipe_index[name], int(side_or_index))))
        else:
            require_choice("kind", kind, ("end", "volume", "cell"))
        return len(self._probes) - 1

    # -- build ------------------------------------------------------------------------------

    def _temperatures(self):
        temps = [s["t0"] for s in self._pipes] + [s["wall_temperature"] for s in self._pipes]
        temps += [v["t0"] for v in self._volumes] + [v["wall_temperature"] for v in self._volumes]
        temps += [spec["t_in"] for spec in self._ends.values() if "t_in" in spec]
        return temps

    def worst_case_wave_speed(self):
        """``(wave speed [m/s], T_max [K])`` of the build-time CFL check,
        ``(1 + M_design) a(T_max)``."""
        t_max = self.max_operating_temperature or max(self._temperatures())
        return (1.0 + self.design_mach) * float(sound_speed(t_max)), t_max

    def build(self):
        """Freeze the topology, pack the compiled arrays and check the CFL condition.

        Raises
        ------
        DomainError
            ``<pipe>.time_step`` when the time step exceeds the largest stable step of a pipe
            for the worst-case wave speed; the message names the pipe, its wave speed and the
            largest stable step.
        """
        if self._built:
            return
        if not self._pipes:
            raise DomainError("pipes", 0, ">= 1 pipe")
        dt = self.time_step
        wave, t_max = self.worst_case_wave_speed()
        for spec in self._pipes:
            dt_max = largest_stable_time_step(spec["dx"], wave, self.cfl_max)
            if dt > dt_max:
                raise DomainError(
                    f"{spec['name']}.time_step", dt,
                    f"<= {dt_max:.4g} s, the largest stable step of pipe '{spec['name']}' "
                    f"(dx = {spec['dx']:.4g} m, worst-case wave speed |u| + a = {wave:.1f} m/s "
                    f"at T = {t_max:.1f} K and Mach {self.design_mach:g}, CFL <= "
                    f"{self.cfl_max:g})")
        n_pipes = len(self._pipes)
        self._first = np.cumsum([0] + [s["cells"] for s in self._pipes])
        n_cells = int(self._first[-1])
        pf = np.zeros((n_pipes, _PF_COLS))
        pi = np.zeros((n_pipes, _PI_COLS), dtype=np.int64)
        cells = np.zeros((_C_ROWS, n_cells))
        for p, s in enumerate(self._pipes):
            d = s["diameter"]
            mu = air_dynamic_viscosity(s["wall_temperature"])
            model = "haaland" if s["friction"] == "haaland" else "blasius"
            f_4000 = darcy_friction_factor(_RE_TURBULENT, s["roughness"] / d, model)
            pf[p] = 0.0
            pf[p, _PF_DX] = s["dx"]
            pf[p, _PF_AREA] = math.pi / 4.0 * d * d
            pf[p, _PF_LAMBDA] = dt / s["dx"]
            slope = (f_4000 - 64.0 / _RE_LAMINAR) / (_RE_TURBULENT - _RE_LAMINAR)
            pf[p, _PF_FRIC_LAM] = 32.0 * mu / (d * d)
            pf[p, _PF_FRIC_TURB] = _BLASIUS / (2.0 * d) * (mu / d) ** 0.25
            pf[p, _PF_TR_C0] = (64.0 / _RE_LAMINAR - slope * _RE_LAMINAR) / (2.0 * d)
            pf[p, _PF_TR_C1] = slope * (d / mu) / (2.0 * d)
            pf[p, _PF_G_LAM] = _RE_LAMINAR * mu / d
            pf[p, _PF_G_TURB] = _RE_TURBULENT * mu / d
            pf[p, _PF_INV_2D] = 0.5 / d
            pf[p, _PF_RE_COEF] = d / mu
            pf[p, _PF_HEAT] = 4.0 * s["h"] / d if s["heat_exchange"] == "convective" else 0.0
            pf[p, _PF_TWALL] = s["wall_temperature"]
            pf[p, _PF_WAVE_LIMIT] = self.cfl_max * s["dx"] / dt
            pf[p, _PF_HAALAND_A] = (s["roughness"] / d / 3.7) ** 1.11
            pf[p, _PF_KAPPA] = self.artificial_viscosity
            pi[p] = (self._first[p], s["cells"], _FRICTION_CODES[s["friction"]],
                     _HEAT_CODES[s["heat_exchange"]])
            rho0 = s["p0"] / (_R * s["t0"])
            sl = slice(self._first[p], self._first[p + 1])
            cells[_C_RHO, sl] = rho0
            cells[_C_MOM, sl] = rho0 * s["u0"]
            cells[_C_ENER, sl] = s["p0"] / _G1 + 0.5 * rho0 * s["u0"] ** 2
        n_vols = len(self._volumes)
        vf = np.zeros((n_vols, _VF_COLS))
        vi = np.zeros(n_vols, dtype=np.int64)
        for v, s in enumerate(self._volumes):
            vi[v] = s["kind"]
            vf[v, _VF_P] = vf[v, _VF_P_S] = s["p0"]
            vf[v, _VF_T] = vf[v, _VF_T_S] = s["t0"]
            vf[v, _VF_TWALL] = s["wall_temperature"]
            if s["kind"] != _VOL_RESERVOIR:
                mass = s["p0"] * s["volume"] / (_R * s["t0"])
                vf[v, _VF_VOLUME] = s["volume"]
                vf[v, _VF_MASS] = vf[v, _VF_MASS_S] = mass
                vf[v, _VF_ENERGY] = vf[v, _VF_ENERGY_S] = mass * _CV * s["t0"]
        ef = np.zeros((2 * n_pipes, _EF_COLS))
        ei = np.full((2 * n_pipes, _EI_COLS), -1, dtype=np.int64)
        for e in range(2 * n_pipes):
            ei[e, _EI_KIND] = _END_CLOSED
            ei[e, _EI_PIPE] = e // 2
        kinds = {"volume": _END_VOLUME, "orifice": _END_ORIFICE, "flow": _END_FLOW}
        for (p, side), spec in self._ends.items():
            e = 2 * p + side
            ei[e, _EI_KIND] = kinds[spec["kind"]]
            ei[e, _EI_VOL_A] = spec.get("vol_a", -1)
            ei[e, _EI_VOL_B] = spec.get("vol_b", -1)
            ei[e, _EI_FLOW] = spec.get("flow", -1)
            ei[e, _EI_REG] = spec.get("regulator", -1)
            ef[e, _EF_T_IN] = spec.get("t_in", 293.15)
            if "way_a" in spec:
                ef[e, _EF_C_A:_EF_DPC_A + 1] = spec["way_a"]
            if "way_b" in spec:
                ef[e, _EF_C_B:_EF_DPC_B + 1] = spec["way_b"]
        rf = np.zeros((max(len(self._regulators), 1), _RF_COLS))
        for r, s in enumerate(self._regulators):
            rf[r] = (s["y0"], s["set_pressure"], s["band"], s["tau"], s["c_supply"],
                     s["c_relief"])
        probes = np.zeros((len(self._probes), 2), dtype=np.int64)
        for j, (kind, index) in enumerate(self._probes):
            if kind == _PROBE_CELL:
                index = self._first[index[0]] + index[1]
            probes[j] = (kind, index)
        self._pf, self._pi, self._cells = pf, pi, cells
        self._ef, self._ei, self._vf, self._vi, self._rf = ef, ei, vf, vi, rf
        self._probe_array = probes
        self._info = np.zeros(4)
        self._built = True
        self._initial_stored_mass = self.stored_mass()

    # -- stepping ---------------------------------------------------------------------------

    @property
    def flow_count(self):
        """Number of prescribed-flow ends (columns of ``flows``)."""
        return len(self._flow_ends)

    @property
    def cell_count(self):
        """Total number of pipe cells."""
        return sum(s["cells"] for s in self._pipes)

    def advance(self, n_steps, flows=None, sample_every=1):
        """Advance the network by ``n_steps`` time steps.

        Parameters
        ----------
        n_steps : int
            Number of steps, >= 0.
        flows : array_like, optional
            Prescribed mass flows [kg/s], positive out of the pipe: shape ``(flow_count,)``
            held over the call, or ``(n_steps, flow_count)`` one row per step. Default zero.
        sample_every : int
            Take the probe samples every this many steps.

        Returns
        -------
        NetworkSamples
            The probe samples of the call.

        Raises
        ------
        DomainError
            When a step would break the CFL condition (``<pipe>.time_step``, naming the wave
            speed and the largest stable step) or when the state turns non-physical. The
            network is left at the last completed step. A prescribed flow beyond what its
            pipe end can pass is not refused: the end chokes (``flow_backlog``).
        """
        self.build()
        n_steps = int(n_steps)
        require_range("n_steps", n_steps, ge=0)
        sample_every = int(sample_every)
        require_range("sample_every", sample_every, ge=1)
        n_flow = len(self._flow_ends)
        if flows is None:
            flows = np.zeros((1, max(n_flow, 1)))
            per_step = False
        else:
            flows = np.asarray(flows, dtype=float)
            if flows.shape == (n_flow,):
                flows = flows.reshape(1, n_flow)
                per_step = False
            elif flows.shape == (n_steps, n_flow):
                per_step = True
            else:
                raise DomainError("flows.shape", flows.shape,
                                  f"({n_flow},) or ({n_steps}, {n_flow})")
            if not np.all(np.isfinite(flows)):
                raise DomainError("flows", "non-finite", "finite mass flows [kg/s]")
            flows = np.ascontiguousarray(flows)
            if n_flow == 0:
                flows = np.zeros((flows.shape[0], 1))
        samples = np.zeros((n_steps // sample_every, len(self._probes), 2))
        t0 = self.time
        rows = tuple(self._cells)                  # views, for the kernel's vector loops
        status, done, taken = _advance_network(
            n_steps, self.time_step, self._pf, self._pi, self._cells, rows, self._ef, self._ei,
            self._vf, self._vi, self._rf, flows, per_step, self._probe_array, sample_every,
            samples, self._info)
        self.step_count += done
        self.time = t0 + done * self.time_step
        if status != _OK:
            self._raise(status, flows[done if per_step else 0])
        times = t0 + self.time_step * sample_every * np.arange(1, taken + 1)
        return NetworkSamples(time=times,
                              pressure=np.ascontiguousarray(samples[:taken, :, 0].T),
                              temperature=np.ascontiguousarray(samples[:taken, :, 1].T))

    # -- what a compiled caller of the stepping kernel needs (models/line_stretch.py) -------

    def kernel_arrays(self):
        """``(time_step, pf, pi, cells, rows, ef, ei, vf, vi, rf, probes, info)``: the arrays
        ``advance`` passes to the stepping kernel, for a compiled caller that steps the network
        itself (``counted_steps`` and ``raise_step_error`` then do the rest of ``advance``)."""
        self.build()
        return (self.time_step, self._pf, self._pi, self._cells, tuple(self._cells), self._ef,
                self._ei, self._vf, self._vi, self._rf, self._probe_array, self._info)

    def end_rows(self, pipes, side):
        """Kernel row of the ``side`` end of each of ``pipes`` (names), an int64 array."""
        self.build()
        return np.array([2 * self._pipe_index[pipe] + _SIDES[side] for pipe in pipes],
                        dtype=np.int64)

    def counted_steps(self, steps_per_call, calls, extra=0):
        """Account for steps a compiled caller made: ``calls`` calls of ``steps_per_call``
        steps, then one of ``extra`` steps (the time as ``advance`` adds it up); returns the
        time [s] the last of the ``calls`` started from."""
        last_start = self.time
        for _ in range(calls):
            last_start = self.time
            self.time = last_start + steps_per_call * self.time_step
        if extra:
            self.time = self.time + extra * self.time_step
        self.step_count += steps_per_call * calls + extra
        return last_start

    def raise_step_error(self, status, flows):
        """Raise the ``DomainError`` of a step the kernel refused with ``status``."""
        self._raise(status, flows)

    def _raise(self, status, flows):
        index = int(self._info[0])
        if status == _CFL_BROKEN:
            spec = self._pipes[index]
            wave = float(self._info[1])
            dt_max = largest_stable_time_step(spec["dx"], wave, self.cfl_max)
            raise DomainError(
                f"{spec['name']}.time_step", self.time_step,
                f"<= {dt_max:.4g} s, the largest stable step of pipe '{spec['name']}' at "
                f"t = {self.time:.6g} s, where its wave speed |u| + a reached {wave:.1f} m/s "
                f"(dx = {spec['dx']:.4g} m, CFL <= {self.cfl_max:g}); the step was refused and "
                f"the network kept at t")
        spec = self._pipes[index]
        raise DomainError(f"{spec['name']}.state", "non-physical",
                          f"finite positive pressure and density at t = {self.time:.6g} s "
                          f"(the network is kept at t)")

    # -- state ------------------------------------------------------------------------------

    def pipe_state(self, name):
        """Cell-centre state of a pipe.

        Returns
        -------
        dict
            ``x`` [m], ``density`` [kg/m^3], ``velocity`` [m/s], ``pressure`` [Pa, absolute],
            ``temperature`` [K], arrays over the cells.
        """
        self.build()
        p = self._pipe_index[name]
        spec = self._pipes[p]
        sl = slice(self._first[p], self._first[p + 1])
        rho = self._cells[_C_RHO, sl].copy()
        u = self._cells[_C_MOM, sl] / rho
        pressure = _G1 * (self._cells[_C_ENER, sl] - 0.5 * rho * u * u)
        return dict(x=(np.arange(spec["cells"]) + 0.5) * spec["dx"], density=rho, velocity=u,
                    pressure=pressure, temperature=pressure / (rho * _R))

    def pipe_mass(self, name):
        """Air mass in a pipe, ``sum rho_i A dx`` [kg]."""
        self.build()
        p = self._pipe_index[name]
        return float(np.sum(self._cells[_C_RHO, self._first[p]:self._first[p + 1]])
                     * self._pf[p, _PF_AREA] * self._pf[p, _PF_DX])

    def volume_state(self, name):
        """``(pressure [Pa, absolute], temperature [K], mass [kg])`` of a volume."""
        self.build()
        v = self._volume(name)
        return (float(self._vf[v, _VF_P]), float(self._vf[v, _VF_T]),
                float(self._vf[v, _VF_MASS]))

    def stored_mass(self):
        """Air mass in all pipes and volumes (reservoirs excluded) [kg]: sum rho_i A dx."""
        self.build()
        if getattr(self, "_cell_volumes", None) is None:     # A dx of every cell [m^3]
            self._cell_volumes = np.repeat(self._pf[:, _PF_AREA] * self._pf[:, _PF_DX],
                                           np.diff(self._first))
            self._stored_volumes = np.flatnonzero(self._vi != _VOL_RESERVOIR)
        return (float(np.dot(self._cells[_C_RHO], self._cell_volumes))
                + float(np.sum(self._vf[self._stored_volumes, _VF_MASS])))

    def reservoir_outflow_mass(self, name):
        """Mass a reservoir has delivered into the network since t = 0 [kg]."""
        self.build()
        return -float(self._vf[self._volume(name), _VF_MASS_IN])

    def end_outflow_mass(self, pipe, side):
        """Mass that has left a pipe through an end since t = 0 [kg] (negative: entered)."""
        self.build()
        return float(self._ef[2 * self._pipe_index[pipe] + _SIDES[side], _EF_MASS_OUT])

    def flow_mass(self, column):
        """Mass that has left through prescribed-flow end ``column`` since t = 0 [kg]."""
        self.build()
        p, side = self._flow_ends[column]
        return float(self._ef[2 * p + side, _EF_MASS_OUT])

    def flow_backlog(self, column):
        """Prescribed mass that the choked end ``column`` has not passed yet [kg].

        A prescribed flow beyond what the pipe end can pass (its face sonic) is limited to
        that choked flow; the rest is demanded on top in the following steps, so that the
        prescribed mass is passed in the end (``flow_mass + flow_backlog`` is the prescribed
        mass since t = 0). Zero while the end never chokes.
        """
        self.build()
        p, side = self._flow_ends[column]
        return float(self._ef[2 * p + side, _EF_BACKLOG])

    def regulator_masses(self, pipe, side):
        """``(supplied, relieved)``: mass the regulator at a pipe end took from its supply and
        vented through its relief way since t = 0 [kg]."""
        self.build()
        e = 2 * self._pipe_index[pipe] + _SIDES[side]
        return -float(self._ef[e, _EF_MASS_A]), float(self._ef[e, _EF_MASS_B])

    def regulator_opening(self, pipe, side):
        """Poppet opening y of the regulator at a pipe end [-]."""
        self.build()
        e = 2 * self._pipe_index[pipe] + _SIDES[side]
        return float(self._rf[self._ei[e, _EI_REG], _RF_Y])

    def end_face_states(self, pipes, side, flows=None):
        """``(pressure [Pa], temperature [K])`` arrays at the ``side`` end faces of ``pipes``
        (a sequence of names), from the current state: ``end_face_state`` of each, at once."""
        self.build()
        row = np.zeros(max(len(self._flow_ends), 1)) if flows is None else np.asarray(
            flows, dtype=float)
        ends = [2 * self._pipe_index[pipe] + _SIDES[side] for pipe in pipes]
        for e in ends:
            _end_flux(e, 2, self._pf, self._pi, self._cells, self._ef, self._ei, self._vf,
                      self._vi, row)
        return self._ef[ends, _EF_P].copy(), self._ef[ends, _EF_T].copy()

    def flow_masses(self):
        """``flow_mass`` of every prescribed-flow end, in column order [kg] (an array)."""
        self.build()
        return self._ef[self._flow_end_rows(), _EF_MASS_OUT].copy()

    def flow_backlogs(self):
        """``flow_backlog`` of every prescribed-flow end, in column order [kg] (an array)."""
        self.build()
        return self._ef[self._flow_end_rows(), _EF_BACKLOG].copy()

    def _flow_end_rows(self):
        rows = getattr(self, "_flow_rows", None)
        if rows is None or len(rows) != len(self._flow_ends):
            rows = np.array([2 * p + side for p, side in self._flow_ends], dtype=np.int64)
            self._flow_rows = rows
        return rows

    def end_face_state(self, pipe, side, flows=None):
        """``(pressure [Pa], temperature [K])`` at a pipe end face, from the current state."""
        self.build()
        e = 2 * self._pipe_index[pipe] + _SIDES[side]
        row = np.zeros(max(len(self._flow_ends), 1)) if flows is None else np.asarray(
            flows, dtype=float)
        _end_flux(e, 2, self._pf, self._pi, self._cells, self._ef, self._ei, self._vf,
                  self._vi, row)
        return float(self._ef[e, _EF_P]), float(self._ef[e, _EF_T])
