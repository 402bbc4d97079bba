"""Electrical energy of an actuator's work cycle, and the steady-state (geometric) reference.

Offers
------
cycle_energy
    Eq. 31, E_c = e_m m_c [J].
energy_ratio
    E_r = E_c / E_ss [-] (paper Section 4).
joules_to_kwh, JOULES_PER_KWH
    Unit conversion.
EnergyProjection, project_energy, project_energy_for
    Energy (and cost) per hour, shift and year of a cyclic actuator [J, kWh].
chamber_volume_alpha, chamber_volume_beta
    Chamber volumes at piston position x [m^3].
steady_state_side_mass
    Air drawn by one side charged to p_s and discharged to p_a every stroke [kg].
chamber_beta_discharge_mass
    Air the emptying chamber beta discharges when it reaches p_a [kg].
steady_state_air_mass
    The traditional per-cycle air mass of an actuation unit, in either accounting [kg].
series_sonic_conductance
    Equivalent ISO 6358 sonic conductance of elements in series [m^3/(s Pa)].
discharge_time_constant
    Eq. 33, tau_pbeta of the emptying chamber at the end-stop [s].
time_ratio
    t_r = t_d / tau_pbeta [-] (paper Section 3).
unit_time_ratio
    tau_pbeta and t_r of an actuation unit's forward end-stop [s, -].

All pressures are absolute [Pa]. Chamber alpha drives the piston forward (x increasing from the
rear end-stop x = 0 to the configured stroke s); chamber beta drives it back.

References
----------
.. [1] The reference paper, Section 2.4 (Eq. 31), Section 3 (Eq. 32-33), Section 4 (E_r).
.. [2] ISO 6358-1:2013 (sonic conductance, reference conditions rho_0 = 1.185 kg/m^3,
   T_0 = 293.15 K); ISO 6358-3:2014 (flow-rate characteristics of components in series).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.chamber import chamber_volumes
from pneumo_twin.validation import as_scalar_or_array, require_positive
from pneumo_twin.physics.constants import (GAS_CONSTANT, ISO6358_REFERENCE_DENSITY,
                                           ISO6358_REFERENCE_TEMPERATURE)

__all__ = [
    "cycle_energy", "energy_ratio", "joules_to_kwh", "JOULES_PER_KWH", "EnergyProjection",
    "project_energy", "project_energy_for", "chamber_volume_alpha", "chamber_volume_beta",
    "steady_state_side_mass", "chamber_beta_discharge_mass", "steady_state_air_mass",
    "series_sonic_conductance", "discharge_time_constant", "time_ratio", "unit_time_ratio",
    "ACCOUNTINGS",
]

JOULES_PER_KWH = 3.6e6
"""One kilowatt-hour [J]."""

ACCOUNTINGS = ("supply_port", "chamber_beta_discharge")
"""Ways of counting the air mass of a cycle (``Plant.accounting``)."""


_scalar = as_scalar_or_array
_check = require_positive


def cycle_energy(specific_energy, air_mass):
    """Electrical energy to restore the air consumed in one cycle, paper Eq. 31 [J].

    Parameters
    ----------
    specific_energy : float
        e_m = P_spec / rho_1 at the compressor's operating delivery pressure [J/kg].
    air_mass : float or array_like
        Air mass consumed per cycle m_c [kg].

    Returns
    -------
    float or numpy.ndarray
        E_c = e_m m_c [J].

    Notes
    -----
    Valid when the compressor runs in steady state and its tank pressure varies little
    (paper Section 2.4.1): the air is restored at the e_m of that operating point.

    Examples
    --------
    The paper's case A_131 (1.26 g at e_m = 405.12 kJ/kg, Table 2):

    >>> round(cycle_energy(405.12e3, 1.26e-3), 2)
    510.45
    """
    e_m = _check("specific_energy", specific_energy, "J/kg")
    return _scalar(e_m * np.asarray(air_mass, dtype=float))


def energy_ratio(cycle_energy, steady_state_energy):
    """Energy ratio E_r = E_c / E_ss, paper Section 4 [-].

    Parameters
    ----------
    cycle_energy : float or array_like
        E_c [J] of the actual (dynamic or measured) cycle.
    steady_state_energy : float
        E_ss [J], the energy of the same cycle with the chambers fully charged and discharged
        (:func:`steady_state_air_mass` times e_m).

    Returns
    -------
    float or numpy.ndarray
        E_r [-]; 1 when the emptying chamber reaches ambient pressure in the dwell, < 1 when the
        residual air is kept for the return stroke.
    """
    e_ss = _check("steady_state_energy", steady_state_energy, "J")
    return _scalar(np.asarray(cycle_energy, dtype=float) / e_ss)


def joules_to_kwh(energy):
    """Energy in kilowatt-hours [kWh] from joules [J]."""
    return _scalar(np.asarray(energy, dtype=float) / JOULES_PER_KWH)


@dataclass(frozen=True)
class EnergyProjection:
    """Energy of a cyclic actuator projected over production time.

    Attributes
    ----------
    cycle_energy : float
        E_c [J].
    cycle_period : float
        Duration of one work cycle [s].
    shift_hours, hours_per_year : float
        Production hours per shift and per year [h].
    price_per_kwh : float or None
        Electricity price [currency/kWh]; None when no tariff is configured.
    currency : str
        Currency of the price.
    """

    cycle_energy: float
    cycle_period: float
    shift_hours: float
    hours_per_year: float
    price_per_kwh: float | None = None
    currency: str = "EUR"

    @property
    def cycles_per_hour(self):
        """3600 s / cycle period [1/h]."""
        return 3600.0 / self.cycle_period

    @property
    def per_hour(self):
        """Energy per production hour [J]."""
        return self.cycle_energy * self.cycles_per_hour

    @property
    def per_shift(self):
        """Energy per shift [J]."""
        return self.per_hour * self.shift_hours

    @property
    def per_year(self):
        """Energy per year [J]."""
        return self.per_hour * self.hours_per_year

    @property
    def per_hour_kwh(self):
        """Energy per production hour [kWh]."""
        return joules_to_kwh(self.per_hour)

    @property
    def per_shift_kwh(self):
        """Energy per shift [kWh]."""
        return joules_to_kwh(self.per_shift)

    @property
    def per_year_kwh(self):
        """Energy per year [kWh]."""
        return joules_to_kwh(self.per_year)

    def _cost(self, kwh):
        return None if self.price_per_kwh is None else kwh * self.price_per_kwh

    @property
    def cost_per_hour(self):
        """Cost per production hour [currency], None without a tariff."""
        return self._cost(self.per_hour_kwh)

    @property
    def cost_per_shift(self):
        """Cost per shift [currency], None without a tariff."""
        return self._cost(self.per_shift_kwh)

    @property
    def cost_per_year(self):
        """Cost per year [currency], None without a tariff."""
        return self._cost(self.per_year_kwh)

    def as_dict(self):
        """Every quantity, keyed ``name_unit``, for JSON and CSV output."""
        out = {"cycle_energy_J": self.cycle_energy, "cycle_period_s": self.cycle_period,
               "cycles_per_hour": self.cycles_per_hour, "shift_hours_h": self.shift_hours,
               "hours_per_year_h": self.hours_per_year,
               "energy_per_hour_J": self.per_hour, "energy_per_shift_J": self.per_shift,
               "energy_per_year_J": self.per_year, "energy_per_hour_kWh": self.per_hour_kwh,
               "energy_per_shift_kWh": self.per_shift_kwh,
               "energy_per_year_kWh": self.per_year_kwh}
        if self.price_per_kwh is not None:
            out.update({"price_per_kWh": self.price_per_kwh, "currency": self.currency,
                        "cost_per_hour": self.cost_per_hour,
                        "cost_per_shift": self.cost_per_shift,
                        "cost_per_year": self.cost_per_year})
        return out


def project_energy(cycle_energy, *, cycle_period=None, cycles_per_hour=None, shift_hours=8.0,
                   hours_per_year=4000.0, price_per_kwh=None, currency="EUR"):
    """Project the energy of one cycle over an hour, a shift and a year.

    Parameters
    ----------
    cycle_energy : float
        E_c [J].
    cycle_period : float, optional
        Duration of one work cycle [s]; give it or ``cycles_per_hour``.
    cycles_per_hour : float, optional
        Cycle rate [1/h].
    shift_hours : float, optional
        Hours per shift [h], in (0, 24]; default 8 h.
    hours_per_year : float, optional
        Production hours per year [h], in (0, 8784]; default 4000 h.
    price_per_kwh : float, optional
        Electricity price [currency/kWh], >= 0.
    currency : str, optional
        Currency of the price.

    Returns
    -------
    EnergyProjection

    Notes
    -----
    The actuator is assumed to cycle without interruption during production hours.
    """
    energy = _check("cycle_energy", cycle_energy, "J", allow_zero=True)
    if (cycle_period is None) == (cycles_per_hour is None):
        raise DomainError("cycle_period", cycle_period, "given, or cycles_per_hour (one of them)")
    if cycle_period is None:
        period = 3600.0 / _check("cycles_per_hour", cycles_per_hour, "1/h")
    else:
        period = _check("cycle_period", cycle_period, "s")
    shift = _check("shift_hours", shift_hours, "h")
    if shift > 24.0:
        raise DomainError("shift_hours", shift_hours, "in (0, 24] h")
    year = _check("hours_per_year", hours_per_year, "h")
    if year > 8784.0:
        raise DomainError("hours_per_year", hours_per_year, "in (0, 8784] h")
    price = None if price_per_kwh is None else _check("price_per_kwh", price_per_kwh,
                                                      "currency/kWh", allow_zero=True)
    return EnergyProjection(cycle_energy=energy, cycle_period=period, shift_hours=shift,
                            hours_per_year=year, price_per_kwh=price, currency=currency)


def project_energy_for(cycle_energy, cycle_period, operation, tariff=None):
    """:func:`project_energy` with an ``Operation`` and an optional ``Tariff`` parameter set."""
    return project_energy(
        cycle_energy, cycle_period=cycle_period, shift_hours=operation.shift_hours,
        hours_per_year=operation.hours_per_year,
        price_per_kwh=None if tariff is None else tariff.price_per_kWh,
        currency="EUR" if tariff is None else tariff.currency)


def chamber_volume_alpha(cylinder, position):
    """Volume of chamber alpha V_ca(x) = V_dead,alpha + A_alpha x [m^3] (Eq. 2-3 geometry).

    :func:`pneumo_twin.physics.chamber.chamber_volumes` on a ``Cylinder``.

    Parameters
    ----------
    cylinder : Cylinder
        Geometry: dead volumes [m^3], areas [m^2], ``max_stroke`` [m].
    position : float
        Piston position x [m] from the rear end-stop.
    """
    return _volumes_of(cylinder, position)[0]


def chamber_volume_beta(cylinder, position):
    """Volume of chamber beta V_cb(x) = V_dead,beta + A_beta (s_max - x) [m^3].

    :func:`pneumo_twin.physics.chamber.chamber_volumes` on a ``Cylinder``.

    Parameters
    ----------
    cylinder : Cylinder
        Geometry: dead volumes [m^3] (beta's at x = s_max), areas [m^2], ``max_stroke`` [m].
    position : float
        Piston position x [m] from the rear end-stop.
    """
    return _volumes_of(cylinder, position)[1]


def _volumes_of(cylinder, position):
    return chamber_volumes(position, cylinder.area_alpha, cylinder.area_beta,
                           cylinder.dead_volume_alpha, cylinder.dead_volume_beta,
                           cylinder.max_stroke)


def steady_state_side_mass(supply_pressure, ambient_pressure, full_volume, empty_volume,
                           pipe_volume, temperature):
    """Air drawn by one actuator side charged from p_a to p_s while its chamber fills [kg].

    Parameters
    ----------
    supply_pressure, ambient_pressure : float
        p_s and p_a [Pa], absolute.
    full_volume : float
        Chamber volume when charged, at the end of its stroke [m^3].
    empty_volume : float
        Chamber volume when discharged, at the start of its stroke [m^3].
    pipe_volume : float
        Volume of the pipe between directional valve and chamber [m^3].
    temperature : float
        Air temperature T [K].

    Returns
    -------
    float
        m = [p_s (V_full + V_pipe) - p_a (V_empty + V_pipe)] / (R T) [kg].

    Notes
    -----
    Isothermal at T; the side starts at ambient pressure (fully discharged) with its chamber
    at the empty volume and ends at supply pressure with the chamber at the full volume. Dead
    volume and pipe thus count at gauge pressure (p_s - p_a) and the swept volume at absolute
    p_s, as in the catalogue formula "swept volume times compression ratio".
    """
    ps = _check("supply_pressure", supply_pressure, "Pa")
    pa = _check("ambient_pressure", ambient_pressure, "Pa")
    if ps < pa:
        raise DomainError("supply_pressure", supply_pressure, f">= ambient_pressure ({pa:g} Pa)")
    t = _check("temperature", temperature, "K")
    v_full = _check("full_volume", full_volume, "m^3")
    v_empty = _check("empty_volume", empty_volume, "m^3")
    v_pipe = _check("pipe_volume", pipe_volume, "m^3", allow_zero=True)
    return (ps * (v_full + v_pipe) - pa * (v_empty + v_pipe)) / (GAS_CONSTANT * t)


def chamber_beta_discharge_mass(cylinder, stroke, supply_pressure, ambient_pressure,
                                temperature):
    """Air chamber beta discharges when it empties completely in the forward stroke [kg].

    Parameters
    ----------
    cylinder : Cylinder
        Geometry (``dead_volume_beta``, ``area_beta``, ``max_stroke``).
    stroke : float
        Configured stroke s [m]: the forward end-stop position.
    supply_pressure, ambient_pressure : float
        p_s and p_a [Pa], absolute.
    temperature : float
        T [K].

    Returns
    -------
    float
        m = [p_s V_cb(0) - p_a V_cb(s)] / (R T) [kg], V_cb(0) = V_dead,beta + A_beta s_max,
        V_cb(s) = V_cb,min = V_dead,beta + A_beta (s_max - s).

    Notes
    -----
    Isothermal; chamber beta alone (its pipe excluded): it starts the forward stroke at p_s
    with the piston at x = 0 and ends the dwell at p_a with the piston at the end-stop x = s.
    This is the steady-state value of the paper's chamber-beta accounting, so E_r = 1 when the
    chamber is fully discharged at any end-stop position (paper Section 4). The paper's
    fully-discharged entries of Table 2 (1.26, 1.24, 1.23 g at s_es = 0, 10, 20 %) follow from
    it with p_s between 6.244e5 and 6.255e5 Pa abs; (p_s - p_a) V_cb(0) / (R T) would not
    depend on s_es.
    """
    stroke = _check("stroke", stroke, "m")
    if stroke > cylinder.max_stroke * (1 + 1e-12):
        raise DomainError("stroke", stroke, f"<= max_stroke ({cylinder.max_stroke:g} m)")
    ps = _check("supply_pressure", supply_pressure, "Pa")
    pa = _check("ambient_pressure", ambient_pressure, "Pa")
    if ps < pa:
        raise DomainError("supply_pressure", supply_pressure, f">= ambient_pressure ({pa:g} Pa)")
    t = _check("temperature", temperature, "K")
    v_start = chamber_volume_beta(cylinder, 0.0)
    v_end = chamber_volume_beta(cylinder, stroke)
    return (ps * v_start - pa * v_end) / (GAS_CONSTANT * t)


def steady_state_air_mass(unit, supply_pressure, ambient_pressure, temperature,
                          accounting="supply_port"):
    """The traditional steady-state (geometric) air mass per work cycle m_ss [kg].

    Parameters
    ----------
    unit : ActuationUnit
        Cylinder, configured stroke (``unit.stroke``) and the pipes ``pipe_alpha``,
        ``pipe_beta`` between directional valve and chambers.
    supply_pressure, ambient_pressure : float
        p_s and p_a [Pa], absolute.
    temperature : float
        T [K] (isothermal).
    accounting : {"supply_port", "chamber_beta_discharge"}
        ``supply_port``: air drawn at the valve inlet (section E) in one cycle, both sides;
        ``chamber_beta_discharge``: air chamber beta discharges (the paper's tables).

    Returns
    -------
    float
        m_ss [kg].

    Notes
    -----
    ``supply_port`` counts, for each side, the chamber and its pipe (valve to chamber) charged
    from p_a to p_s and later discharged to p_a, isothermally:

    * side alpha charges in the forward stroke, chamber from V_ca(0) = V_dead,alpha to
      V_ca(s) = V_dead,alpha + A_alpha s;
    * side beta charges in the backward stroke, chamber from V_cb(s) = V_dead,beta +
      A_beta (s_max - s) to V_cb(0) = V_dead,beta + A_beta s_max;

    each by :func:`steady_state_side_mass`. The supply pipe upstream of the directional valve
    stays at p_s and is not counted. ``chamber_beta_discharge`` is
    :func:`chamber_beta_discharge_mass`.
    """
    if accounting not in ACCOUNTINGS:
        raise DomainError("accounting", accounting, "one of " + ", ".join(ACCOUNTINGS))
    cylinder, stroke = unit.cylinder, unit.stroke
    if accounting == "chamber_beta_discharge":
        return chamber_beta_discharge_mass(cylinder, stroke, supply_pressure, ambient_pressure,
                                           temperature)
    alpha = steady_state_side_mass(
        supply_pressure, ambient_pressure, full_volume=chamber_volume_alpha(cylinder, stroke),
        empty_volume=chamber_volume_alpha(cylinder, 0.0), pipe_volume=unit.pipe_alpha.volume,
        temperature=temperature)
    beta = steady_state_side_mass(
        supply_pressure, ambient_pressure, full_volume=chamber_volume_beta(cylinder, 0.0),
        empty_volume=chamber_volume_beta(cylinder, stroke), pipe_volume=unit.pipe_beta.volume,
        temperature=temperature)
    return alpha + beta


def series_sonic_conductance(*conductances):
    """Equivalent sonic conductance of ISO 6358 elements in series [m^3/(s Pa)].

    Parameters
    ----------
    *conductances : float
        Sonic conductances C_i [m^3/(s Pa)] of the elements, e.g. the throttle orifice and
        the directional-valve exhaust way.

    Returns
    -------
    float
        C_eq with 1 / C_eq^2 = sum_i 1 / C_i^2 [m^3/(s Pa)].

    Notes
    -----
    For ISO 6358 elements with critical pressure ratio b = 0 and subsonic index m = 1/2 the
    flow law is q = C rho_0 sqrt(T_0 / T) sqrt(p_up^2 - p_dw^2), so at a common isothermal mass
    flow the drops in p^2 add and the combination law above is exact; it is the classical
    series rule for effective areas. ISO 6358-3:2014 gives the general method for components
    in series, which also yields a combined b. With b > 0 the rule is an approximation: solving
    the ISO 6358 law of two elements in series for the choked flow (b = 0.3 orifice, b = 0.27
    valve, p_up = 0.3 to 0.7 MPa into the atmosphere), it understates the combination's
    conductance by under 1 % when the orifice is 8 times smaller than the valve (the paper's
    case) and by about 7 % for equal elements. Isothermal flow is assumed.

    Examples
    --------
    >>> round(series_sonic_conductance(3e-9, 4e-9) * 1e9, 3)
    2.4
    """
    if not conductances:
        raise DomainError("conductances", (), "at least one sonic conductance")
    total = 0.0
    for index, c in enumerate(conductances):
        total += 1.0 / _check(f"conductances[{index}]", c, "m^3/(s Pa)") ** 2
    return 1.0 / math.sqrt(total)


def discharge_time_constant(chamber_volume, sonic_conductance, chamber_temperature=293.15, *,
                            reference_density=ISO6358_REFERENCE_DENSITY,
                            reference_temperature=ISO6358_REFERENCE_TEMPERATURE):
    """Time constant of the emptying chamber at the end-stop tau_pbeta, paper Eq. 33 [s].

    Parameters
    ----------
    chamber_volume : float
        V_cb,min, the chamber volume at the end-stop [m^3].
    sonic_conductance : float
        Equivalent discharge conductance C_eq,beta [m^3/(s Pa)] of throttle orifice and
        directional valve in series (:func:`series_sonic_conductance`).
    chamber_temperature : float, optional
        T_cb [K]; default 293.15 K.
    reference_density, reference_temperature : float, optional
        ISO 6358 rho_0 [kg/m^3] and T_0 [K].

    Returns
    -------
    float
        tau = V_cb,min / (R C_eq rho_0 sqrt(T_0 T_cb)) [s].

    Notes
    -----
    Isothermal discharge through an always-choked orifice (Eq. 32): dp/dt = -p / tau.

    Examples
    --------
    The paper's case A_131 (Table 3, t_r = 2.05 at t_d = 0.1 s):

    >>> round(0.1 / discharge_time_constant(2.70e-5, 5.55e-9), 2)
    2.05
    """
    v = _check("chamber_volume", chamber_volume, "m^3")
    c = _check("sonic_conductance", sonic_conductance, "m^3/(s Pa)")
    t = _check("chamber_temperature", chamber_temperature, "K")
    rho0 = _check("reference_density", reference_density, "kg/m^3")
    t0 = _check("reference_temperature", reference_temperature, "K")
    return v / (GAS_CONSTANT * c * rho0 * math.sqrt(t0 * t))


def time_ratio(dwell_time, time_constant):
    """Non-dimensional dwell t_r = t_d / tau_pbeta, paper Section 3 [-].

    Parameters
    ----------
    dwell_time : float
        t_d [s], >= 0.
    time_constant : float
        tau_pbeta [s] (:func:`discharge_time_constant`).
    """
    t_d = _check("dwell_time", dwell_time, "s", allow_zero=True)
    return t_d / _check("time_constant", time_constant, "s")


def unit_time_ratio(unit, temperature=293.15, *, orifice_conductance=None):
    """tau_pbeta and t_r of an actuation unit at its forward end-stop (Eq. 33).

    Parameters
    ----------
    unit : ActuationUnit
        Uses the cylinder, the configured stroke, ``work_cycle.dwell_time``, the directional
        valve's and ``throttle_beta.orifice``'s sonic conductances.
    temperature : float, optional
        T_cb [K].
    orifice_conductance : float, optional
        Sonic conductance of the beta throttle orifice [m^3/(s Pa)], when the configuration
        leaves it to a velocity target.

    Returns
    -------
    tau : float
        tau_pbeta [s].
    t_r : float
        t_d / tau_pbeta [-].
    """
    orifice = orifice_conductance
    if orifice is None:
        orifice = unit.throttle_beta.orifice.sonic_conductance
    if orifice is None:
        raise DomainError("throttle_beta.orifice.sonic_conductance", None,
                          "> 0 m^3/(s Pa): give orifice_conductance when a velocity target "
                          "sets it")
    c_eq = series_sonic_conductance(orifice, unit.directional_valve.sonic_conductance)
    v_min = chamber_volume_beta(unit.cylinder, unit.stroke)
    tau = discharge_time_constant(v_min, c_eq, temperature)
    return tau, time_ratio(unit.work_cycle.dwell_time, tau)
