"""Valve components of an actuation unit built from ISO 6358 valve ways.

Offers:

- ``throttle_valve_flow``: the throttle valve with built-in check valve (paper Eq. 12).
- ``directional_valve_way_flow``: one 3/2 way of the 5/2 directional valve (paper Eq. 13).
- ``five_two_valve_flows``: the 5/2 valve as two 3/2 ways, side alpha supplied when u > 0,
  side beta when u <= 0.
- ``line_coupled_supply_flow``: the supply way fed by a pipe line seen as a wave pressure and
  a characteristic impedance, p_s = p_w - Z q (transmission-line coupling).

Sign conventions: a throttle flow is positive into the chamber; a directional-valve flow is
positive into the pipe (from the supply or, under suction, from the atmosphere). All pressures
are absolute [Pa].
"""

from numba import njit

from pneumo_twin.physics.pipe_line.correlations import CHOKED_END_FLOW_FACTOR
from pneumo_twin.physics.valve_flow import (LAMINAR_RATIO_GAP, _mass_flow, _signed_mass_flow,
                                            check_valve_way)

__all__ = ["throttle_valve_flow", "directional_valve_way_flow", "five_two_valve_flows",
           "line_coupled_supply_flow"]

_MIN_SUPPLY_FRACTION = 1e-3     # p_s is kept above this fraction of the wave pressure


@njit(cache=True)
def _throttle_valve_flow(pipe_pressure, pipe_temperature, chamber_pressure, chamber_temperature,
                         check_conductance, check_critical_ratio, check_subsonic_index,
                         check_cracking_pressure, orifice_conductance, orifice_critical_ratio,
                         orifice_subsonic_index, laminar_ratio_gap, orifice_in_parallel):
    if pipe_pressure > chamber_pressure:
        inflow = _mass_flow(pipe_pressure, chamber_pressure, pipe_temperature, check_conductance,
                            check_critical_ratio, check_subsonic_index, check_cracking_pressure,
                            laminar_ratio_gap)
        if orifice_in_parallel:
            inflow += _mass_flow(pipe_pressure, chamber_pressure, pipe_temperature,
                                 orifice_conductance, orifice_critical_ratio,
                                 orifice_subsonic_index, 0.0, laminar_ratio_gap)
        return inflow, pipe_temperature
    return (-_mass_flow(chamber_pressure, pipe_pressure, chamber_temperature,
                        orifice_conductance, orifice_critical_ratio, orifice_subsonic_index,
                        0.0, laminar_ratio_gap), chamber_temperature)


@njit(cache=True)
def _directional_way_flow(is_supplied, supply_pressure, supply_temperature, pipe_pressure,
                          pipe_temperature, ambient_pressure, ambient_temperature, conductance,
                          critical_ratio, subsonic_index, laminar_ratio_gap):
    if is_supplied:
        return _signed_mass_flow(supply_pressure, supply_temperature, pipe_pressure,
                                 pipe_temperature, conductance, critical_ratio, subsonic_index,
                                 0.0, laminar_ratio_gap)
    return _signed_mass_flow(ambient_pressure, ambient_temperature, pipe_pressure,
                             pipe_temperature, conductance, critical_ratio, subsonic_index, 0.0,
                             laminar_ratio_gap)


@njit(cache=True)
def _line_coupled_supply_flow(wave_pressure, impedance, supply_temperature, pipe_pressure,
                              pipe_temperature, conductance, critical_ratio, subsonic_index,
                              laminar_ratio_gap):
    """(q, T, p_s) of the supply way with p_s = p_w - Z q: the root of q - f(p_w - Z q) by the
    Illinois method, bracketed by 0 and f(p_w) (f increases with p_s, so the root is unique);
    q limited to the choked flow of the pipe end, ``CHOKED_END_FLOW_FACTOR p_w / Z``."""
    floor = _MIN_SUPPLY_FRACTION * wave_pressure
    flow_at_wave, temperature = _signed_mass_flow(
        wave_pressure, supply_temperature, pipe_pressure, pipe_temperature, conductance,
        critical_ratio, subsonic_index, 0.0, laminar_ratio_gap)
    if impedance <= 0.0 or flow_at_wave == 0.0:
        return flow_at_wave, temperature, wave_pressure
    choked = CHOKED_END_FLOW_FACTOR * wave_pressure / impedance
    if flow_at_wave > choked:
        at_choked, temperature = _signed_mass_flow(
            wave_pressure - impedance * choked, supply_temperature, pipe_pressure,
            pipe_temperature, conductance, critical_ratio, subsonic_index, 0.0,
            laminar_ratio_gap)
        if at_choked >= choked:       # the root lies beyond: the pipe end chokes
            return choked, temperature, wave_pressure - impedance * choked
    low, high = 0.0, flow_at_wave
    residual_low = -flow_at_wave                      # q = 0: p_s = p_w
    supply = max(wave_pressure - impedance * high, floor)
    flow, temperature = _signed_mass_flow(supply, supply_temperature, pipe_pressure,
                                          pipe_temperature, conductance, critical_ratio,
                                          subsonic_index, 0.0, laminar_ratio_gap)
    residual_high = high - flow
    tolerance = 4.0 * 2.220446049250313e-16 * abs(flow_at_wave)
    for _ in range(100):
        if residual_high == 0.0 or abs(high - low) <= tolerance:
            break
        trial = high - residual_high * (high - low) / (residual_high - residual_low)
        supply = max(wave_pressure - impedance * trial, floor)
        flow, temperature = _signed_mass_flow(supply, supply_temperature, pipe_pressure,
                                              pipe_temperature, conductance, critical_ratio,
                                              subsonic_index, 0.0, laminar_ratio_gap)
        residual = trial - flow
        if residual * residual_high < 0.0:
            low, residual_low = high, residual_high
        else:
            residual_low *= 0.5
        high, residual_high = trial, residual
    return flow, temperature, supply        # evaluated at p_s = p_w - Z high


def line_coupled_supply_flow(wave_pressure, impedance, supply_temperature, pipe_pressure,
                             pipe_temperature, sonic_conductance, critical_pressure_ratio,
                             subsonic_index=0.5, laminar_ratio_gap=LAMINAR_RATIO_GAP):
    """Supply way of the directional valve fed by a pipe line (transmission-line coupling).

    The supply pipe's end is seen as its incoming wave and its characteristic impedance: the
    valve-inlet pressure is ``p_s = p_w - Z q`` (linearised simple-wave relation at the pipe
    end, ``dp = -rho a du`` with ``u = q / (rho A)``, so ``Z = a / A``), and the supply-way flow
    of Eq. 13, ``q = f(p_s)``, is solved together with it.

    Parameters
    ----------
    wave_pressure : float
        p_w: the pipe-end pressure at zero draw, from the wave arriving along the pipe,
        absolute [Pa].
    impedance : float
        Z = a / A of the supply pipe [Pa s/kg], >= 0 (0: p_s = p_w held, the ideal supply).
    supply_temperature : float
        T_s [K].
    pipe_pressure, pipe_temperature : float
        Pipe of the supplied side, absolute [Pa] and [K].
    sonic_conductance, critical_pressure_ratio, subsonic_index : float
        The way's ISO 6358 parameters C [m^3/(s Pa)], b [-], m [-].
    laminar_ratio_gap : float
        Width of the laminar branch of the flow function [-].

    Returns
    -------
    mass_flow : float
        q into the pipe [kg/s] (negative: back to the supply).
    flow_temperature : float
        T_s for an inflow, the pipe's temperature for a back-flow [K].
    supply_pressure : float
        p_s = p_w - Z q at the valve inlet, absolute [Pa].

    Notes
    -----
    A pipe end cannot pass more than its choked flow: the simple wave from p_w turns sonic at
    the end face at ``q* = gamma (2 / (gamma + 1))^((gamma + 1) / (gamma - 1)) p_w / Z``
    (``rho* a* A``, :func:`~pneumo_twin.physics.pipe_line.choked_end_flow`). When the way
    could pass more at ``p_s = p_w - Z q*``, the pipe end chokes and ``q = q*``: what the
    network's pipe end then passes too.
    """
    check_valve_way("directional_valve", sonic_conductance, critical_pressure_ratio,
                    subsonic_index)
    flow, temperature, supply = _line_coupled_supply_flow(
        float(wave_pressure), float(impedance), float(supply_temperature),
        float(pipe_pressure), float(pipe_temperature), float(sonic_conductance),
        float(critical_pressure_ratio), float(subsonic_index), float(laminar_ratio_gap))
    return float(flow), float(temperature), float(supply)


def throttle_valve_flow(pipe_pressure, pipe_temperature, chamber_pressure, chamber_temperature,
                        check_valve, orifice, laminar_ratio_gap=LAMINAR_RATIO_GAP,
                        orifice_in_parallel=False):
    """Mass flow through a throttle valve with built-in check valve (paper Eq. 12).

    Parameters
    ----------
    pipe_pressure : float
        Pressure in the pipe p_pz, absolute [Pa].
    pipe_temperature : float
        Temperature in the pipe T_pz [K].
    chamber_pressure : float
        Pressure in the chamber p_cz, absolute [Pa].
    chamber_temperature : float
        Temperature in the chamber T_cz [K].
    check_valve : tuple of float
        ``(sonic_conductance [m^3/(s Pa)], critical_pressure_ratio [-], subsonic_index [-],
        cracking_pressure [Pa])`` of the free-flow way into the chamber.
    orifice : tuple of float
        ``(sonic_conductance [m^3/(s Pa)], critical_pressure_ratio [-], subsonic_index [-])``
        of the adjustable orifice that meters the flow out of the chamber.
    laminar_ratio_gap : float
        Width of the laminar branch of the flow function [-].
    orifice_in_parallel : bool
        False: Eq. 12 as published, the inflow passes the check valve only. True: the orifice
        also passes inflow, in parallel with the check valve (as in the hardware), so a chamber
        fills to the pipe pressure even with a cracking pressure.

    Returns
    -------
    mass_flow : float
        q_tvz, positive into the chamber [kg/s].
    flow_temperature : float
        T_tvz, the temperature of the upstream volume [K].

    Notes
    -----
    Eq. 12: the outflow passes the orifice only (with no cracking pressure); the inflow the
    check valve, plus the orifice when ``orifice_in_parallel``.
    """
    check_valve_way("check_valve", *check_valve)
    check_valve_way("orifice", *orifice)
    flow, temperature = _throttle_valve_flow(
        float(pipe_pressure), float(pipe_temperature), float(chamber_pressure),
        float(chamber_temperature), *map(float, check_valve), *map(float, orifice),
        float(laminar_ratio_gap), bool(orifice_in_parallel))
    return float(flow), float(temperature)


def directional_valve_way_flow(is_supplied, supply_pressure, supply_temperature, pipe_pressure,
                               pipe_temperature, ambient_pressure, ambient_temperature,
                               sonic_conductance, critical_pressure_ratio, subsonic_index=0.5,
                               laminar_ratio_gap=LAMINAR_RATIO_GAP):
    """Mass flow through one 3/2 way of the directional valve (paper Eq. 13).

    Parameters
    ----------
    is_supplied : bool
        True when the way connects the pipe to the supply port, False when it connects it to
        the exhaust (the atmosphere).
    supply_pressure : float
        Supply pressure at the valve inlet p_s, absolute [Pa].
    supply_temperature : float
        Supply temperature T_s [K].
    pipe_pressure : float
        Pressure in the pipe p_pz, absolute [Pa].
    pipe_temperature : float
        Temperature in the pipe T_pz [K].
    ambient_pressure : float
        Ambient pressure p_a, absolute [Pa].
    ambient_temperature : float
        Ambient temperature T_a [K].
    sonic_conductance : float
        Sonic conductance of the way C_dvz [m^3/(s Pa)].
    critical_pressure_ratio : float
        Critical back-pressure ratio b_dvz [-].
    subsonic_index : float
        Subsonic index m [-].
    laminar_ratio_gap : float
        Width of the laminar branch of the flow function [-].

    Returns
    -------
    mass_flow : float
        q_dvz, positive into the pipe [kg/s].
    flow_temperature : float
        T_dvz: T_s or T_a for an inflow, T_pz for an outflow [K].

    Notes
    -----
    The four branches of Eq. 13: supply to pipe, pipe back to supply, pipe to exhaust, and
    suction from the atmosphere when p_pz < p_a.
    """
    check_valve_way("directional_valve", sonic_conductance, critical_pressure_ratio,
                    subsonic_index)
    flow, temperature = _directional_way_flow(
        bool(is_supplied), float(supply_pressure), float(supply_temperature),
        float(pipe_pressure), float(pipe_temperature), float(ambient_pressure),
        float(ambient_temperature), float(sonic_conductance), float(critical_pressure_ratio),
        float(subsonic_index), float(laminar_ratio_gap))
    return float(flow), float(temperature)


def five_two_valve_flows(valve_command, supply_pressure, supply_temperature,
                         pipe_pressure_alpha, pipe_temperature_alpha, pipe_pressure_beta,
                         pipe_temperature_beta, ambient_pressure, ambient_temperature,
                         sonic_conductance, critical_pressure_ratio, subsonic_index=0.5,
                         laminar_ratio_gap=LAMINAR_RATIO_GAP):
    """Flows of the 5/2 directional valve as two 3/2 ways (paper Eq. 13 per side).

    Parameters
    ----------
    valve_command : float
        Logical command u [-]: side alpha is supplied (forward) when u > 0, side beta when
        u <= 0.
    supply_pressure, supply_temperature : float
        Valve inlet p_s, absolute [Pa], and T_s [K].
    pipe_pressure_alpha, pipe_temperature_alpha : float
        Pipe alpha p_palpha, absolute [Pa], and T_palpha [K].
    pipe_pressure_beta, pipe_temperature_beta : float
        Pipe beta p_pbeta, absolute [Pa], and T_pbeta [K].
    ambient_pressure, ambient_temperature : float
        p_a, absolute [Pa], and T_a [K].
    sonic_conductance, critical_pressure_ratio, subsonic_index : float
        C [m^3/(s Pa)], b [-], m [-], the same for every way.
    laminar_ratio_gap : float
        Width of the laminar branch [-].

    Returns
    -------
    tuple of float
        ``(q_dvalpha [kg/s], T_dvalpha [K], q_dvbeta [kg/s], T_dvbeta [K])``, flows positive
        into the pipes.
    """
    forward = valve_command > 0.0
    alpha = directional_valve_way_flow(forward, supply_pressure, supply_temperature,
                                       pipe_pressure_alpha, pipe_temperature_alpha,
                                       ambient_pressure, ambient_temperature, sonic_conductance,
                                       critical_pressure_ratio, subsonic_index,
                                       laminar_ratio_gap)
    beta = directional_valve_way_flow(not forward, supply_pressure, supply_temperature,
                                      pipe_pressure_beta, pipe_temperature_beta,
                                      ambient_pressure, ambient_temperature, sonic_conductance,
                                      critical_pressure_ratio, subsonic_index, laminar_ratio_gap)
    return alpha + beta
