"""Control-volume balances of chambers and pipes, and their heat exchange (paper Eq. 2-9, 14-15).

Offers:

- Geometry: ``chamber_volumes``, ``chamber_volume_rates``, ``chamber_wall_area``,
  ``pipe_wall_area``.
- State relations: ``stored_mass``, ``pressure_from_internal_energy``,
  ``temperature_from_internal_energy``, ``internal_energy``.
- The paper's solved balances: ``chamber_temperature_rate`` (Eq. 6), ``chamber_pressure_rate``
  (Eq. 7), ``pipe_temperature_rate`` (Eq. 8), ``pipe_pressure_rate`` (Eq. 9).
- The isothermal limit (temperature held exactly): ``isothermal_pressure_rate``,
  ``isothermal_heat_rate``.
- The same balances in conserved variables (mass and internal energy), which the actuation-unit
  integrator uses: ``internal_energy_rate``.
- Heat exchange (Eq. 14-15): ``convective_heat_rate``; the adiabatic limit is a zero heat
  rate, the isothermal one ``isothermal_heat_rate``.

Notes
-----
Perfect gas, uniform state in each control volume, kinetic and potential energy of the air
neglected (paper Section 2.2.2). Pressures are absolute [Pa]. Every function here is plain
arithmetic on floats or numpy arrays, importable without numba; their compiled twins, for the
actuation-unit kernel, are in :mod:`pneumo_twin.physics._compiled`.

References
----------
The paper, Section 2.2.2 (Eq. 2-9) and 2.2.3 (Eq. 14-15).
"""

import math

from pneumo_twin.physics.constants import (GAS_CONSTANT, HEAT_CAPACITY_RATIO,
                                           ISOBARIC_HEAT_CAPACITY, ISOCHORIC_HEAT_CAPACITY)

__all__ = [
    "chamber_volumes", "chamber_volume_rates", "chamber_wall_area", "pipe_wall_area",
    "stored_mass", "pressure_from_internal_energy", "temperature_from_internal_energy",
    "internal_energy", "chamber_temperature_rate", "chamber_pressure_rate",
    "pipe_temperature_rate", "pipe_pressure_rate", "isothermal_pressure_rate",
    "isothermal_heat_rate", "internal_energy_rate", "convective_heat_rate",
]


def chamber_volumes(position, area_alpha, area_beta, dead_volume_alpha, dead_volume_beta,
                    max_stroke):
    """Volumes of the two chambers of a double-acting cylinder.

    Parameters
    ----------
    position : float or ndarray
        Piston position x from the rear end [m].
    area_alpha, area_beta : float
        Effective piston areas A_alpha and A_beta [m^2].
    dead_volume_alpha : float
        Chamber alpha volume at x = 0 [m^3].
    dead_volume_beta : float
        Chamber beta volume at x = s_max [m^3].
    max_stroke : float
        Maximum stroke s_max [m].

    Returns
    -------
    tuple
        ``(V_calpha, V_cbeta)`` [m^3]: ``V0_alpha + A_alpha x`` and
        ``V0_beta + A_beta (s_max - x)``.

    Notes
    -----
    With a forward end-stop at s < s_max, chamber beta keeps ``A_beta (s_max - s)`` more than
    its dead volume at the end-stop (the paper's V_cbeta,min).
    """
    return (dead_volume_alpha + area_alpha * position,
            dead_volume_beta + area_beta * (max_stroke - position))


def chamber_volume_rates(velocity, area_alpha, area_beta):
    """Time derivatives of the two chamber volumes.

    Parameters
    ----------
    velocity : float or ndarray
        Piston velocity v, positive forward [m/s].
    area_alpha, area_beta : float
        Effective piston areas [m^2].

    Returns
    -------
    tuple
        ``(dV_calpha/dt, dV_cbeta/dt) = (A_alpha v, -A_beta v)`` [m^3/s].
    """
    return area_alpha * velocity, -area_beta * velocity


def chamber_wall_area(volume, bore):
    """Inner wall area of a cylindrical chamber: barrel over its length and the two end faces.

    Parameters
    ----------
    volume : float or ndarray
        Chamber volume, dead volume included [m^3].
    bore : float
        Bore diameter [m].

    Returns
    -------
    float or ndarray
        ``pi bore V / A + 2 A`` with ``A = pi bore^2 / 4`` [m^2].

    Notes
    -----
    The dead volume is counted as an equivalent barrel length V_dead / A.
    """
    face = 0.25 * math.pi * bore * bore
    return math.pi * bore * volume / face + 2.0 * face


def pipe_wall_area(length, inner_diameter):
    """Inner wall area of a pipe ``pi d L`` [m^2].

    Parameters
    ----------
    length : float
        Pipe length L [m].
    inner_diameter : float
        Inner diameter d [m].

    Returns
    -------
    float
        Wall area [m^2].
    """
    return math.pi * inner_diameter * length


def stored_mass(pressure, volume, temperature):
    """Air mass in a control volume ``m = p V / (R T)`` [kg].

    Parameters
    ----------
    pressure : float or ndarray
        Pressure, absolute [Pa].
    volume : float or ndarray
        Volume [m^3].
    temperature : float or ndarray
        Temperature [K].

    Returns
    -------
    float or ndarray
        Mass [kg].
    """
    return pressure * volume / (GAS_CONSTANT * temperature)


def internal_energy(pressure, volume):
    """Internal energy of the air in a control volume ``U = p V / (gamma - 1)`` [J].

    Parameters
    ----------
    pressure : float or ndarray
        Pressure, absolute [Pa].
    volume : float or ndarray
        Volume [m^3].

    Returns
    -------
    float or ndarray
        U = c_v m T [J].
    """
    return pressure * volume / (HEAT_CAPACITY_RATIO - 1.0)


def pressure_from_internal_energy(energy, volume):
    """Pressure from internal energy and volume ``p = (gamma - 1) U / V``, absolute [Pa].

    Parameters
    ----------
    energy : float or ndarray
        Internal energy U [J].
    volume : float or ndarray
        Volume [m^3].

    Returns
    -------
    float or ndarray
        Pressure, absolute [Pa].
    """
    return (HEAT_CAPACITY_RATIO - 1.0) * energy / volume


def temperature_from_internal_energy(energy, mass):
    """Temperature from internal energy and mass ``T = U / (c_v m)`` [K].

    Parameters
    ----------
    energy : float or ndarray
        Internal energy U [J].
    mass : float or ndarray
        Air mass m [kg].

    Returns
    -------
    float or ndarray
        Temperature [K].
    """
    return energy / (ISOCHORIC_HEAT_CAPACITY * mass)


def chamber_temperature_rate(temperature, pressure, volume, volume_rate, throttle_flow,
                             throttle_temperature, heat_rate):
    """Rate of change of the chamber temperature (paper Eq. 6).

    Parameters
    ----------
    temperature : float
        Chamber temperature T_cz [K].
    pressure : float
        Chamber pressure p_cz, absolute [Pa].
    volume : float
        Chamber volume V_cz [m^3].
    volume_rate : float
        dV_cz/dt [m^3/s].
    throttle_flow : float
        q_tvz, positive into the chamber [kg/s].
    throttle_temperature : float
        T_tvz, the temperature the throttle flow carries [K].
    heat_rate : float
        Heat flow into the air Q_cz [W].

    Returns
    -------
    float
        dT_cz/dt [K/s].

    Notes
    -----
    ``dT/dt = Q/(c_v m) + gamma q T_tv / m - p dV/dt / (c_v m) - q T / m``, m = p V / (R T).
    """
    mass = pressure * volume / (GAS_CONSTANT * temperature)
    return (heat_rate / (ISOCHORIC_HEAT_CAPACITY * mass)
            + HEAT_CAPACITY_RATIO * throttle_flow * throttle_temperature / mass
            - volume_rate * pressure / (ISOCHORIC_HEAT_CAPACITY * mass)
            - throttle_flow * temperature / mass)


def chamber_pressure_rate(pressure, volume, volume_rate, throttle_flow, throttle_temperature,
                          heat_rate):
    """Rate of change of the chamber pressure (paper Eq. 7).

    Parameters
    ----------
    pressure : float
        Chamber pressure p_cz, absolute [Pa].
    volume : float
        Chamber volume V_cz [m^3].
    volume_rate : float
        dV_cz/dt [m^3/s].
    throttle_flow : float
        q_tvz, positive into the chamber [kg/s].
    throttle_temperature : float
        T_tvz [K].
    heat_rate : float
        Q_cz [W].

    Returns
    -------
    float
        dp_cz/dt [Pa/s].

    Notes
    -----
    ``dp/dt = (gamma - 1) Q / V - gamma p dV/dt / V + gamma R q T_tv / V``.
    """
    return ((HEAT_CAPACITY_RATIO - 1.0) * heat_rate / volume
            - HEAT_CAPACITY_RATIO * volume_rate * pressure / volume
            + HEAT_CAPACITY_RATIO * GAS_CONSTANT * throttle_flow * throttle_temperature / volume)


def pipe_temperature_rate(temperature, pressure, volume, valve_flow, valve_temperature,
                          throttle_flow, throttle_temperature, heat_rate):
    """Rate of change of the pipe temperature (paper Eq. 8).

    Parameters
    ----------
    temperature : float
        Pipe temperature T_pz [K].
    pressure : float
        Pipe pressure p_pz, absolute [Pa].
    volume : float
        Pipe volume V_pz [m^3].
    valve_flow : float
        q_dvz, positive into the pipe from the directional valve [kg/s].
    valve_temperature : float
        T_dvz [K].
    throttle_flow : float
        q_tvz, positive out of the pipe into the chamber [kg/s].
    throttle_temperature : float
        T_tvz [K].
    heat_rate : float
        Q_pz [W].

    Returns
    -------
    float
        dT_pz/dt [K/s].
    """
    mass = pressure * volume / (GAS_CONSTANT * temperature)
    return (heat_rate / (ISOCHORIC_HEAT_CAPACITY * mass)
            + (throttle_flow - valve_flow) * temperature / mass
            + HEAT_CAPACITY_RATIO * valve_flow * valve_temperature / mass
            - HEAT_CAPACITY_RATIO * throttle_flow * throttle_temperature / mass)


def pipe_pressure_rate(volume, valve_flow, valve_temperature, throttle_flow,
                       throttle_temperature, heat_rate):
    """Rate of change of the pipe pressure (paper Eq. 9).

    Parameters
    ----------
    volume : float
        Pipe volume V_pz [m^3].
    valve_flow : float
        q_dvz, positive into the pipe [kg/s].
    valve_temperature : float
        T_dvz [K].
    throttle_flow : float
        q_tvz, positive out of the pipe into the chamber [kg/s].
    throttle_temperature : float
        T_tvz [K].
    heat_rate : float
        Q_pz [W].

    Returns
    -------
    float
        dp_pz/dt [Pa/s].
    """
    return ((HEAT_CAPACITY_RATIO - 1.0) * heat_rate / volume
            + HEAT_CAPACITY_RATIO * GAS_CONSTANT
            * (valve_flow * valve_temperature - throttle_flow * throttle_temperature) / volume)


def isothermal_pressure_rate(pressure, volume, volume_rate, temperature, net_inflow):
    """Pressure rate of a control volume held at constant temperature (Eq. 2 with dT/dt = 0).

    Parameters
    ----------
    pressure : float
        Pressure, absolute [Pa].
    volume : float
        Volume [m^3].
    volume_rate : float
        dV/dt [m^3/s] (0 for a pipe).
    temperature : float
        The held temperature T [K].
    net_inflow : float
        Net mass flow into the volume [kg/s].

    Returns
    -------
    float
        ``dp/dt = (R T q - p dV/dt) / V`` [Pa/s].

    Notes
    -----
    The isothermal limit of Section 2.2.3: the heat exchange that holds T is
    ``isothermal_heat_rate``.
    """
    return (GAS_CONSTANT * temperature * net_inflow - pressure * volume_rate) / volume


def isothermal_heat_rate(temperature, pressure, volume_rate, inflows, inflow_temperatures):
    """Heat flow into the air that holds a control volume at constant temperature (Eq. 3, 5).

    Parameters
    ----------
    temperature : float
        The held temperature T [K].
    pressure : float
        Pressure, absolute [Pa].
    volume_rate : float
        dV/dt [m^3/s].
    inflows : sequence of float
        Mass flows into the volume, one per port, negative when leaving [kg/s].
    inflow_temperatures : sequence of float
        The temperature each flow carries [K] (the volume's own for an outflow).

    Returns
    -------
    float
        ``Q = c_v T sum(q) + p dV/dt - c_p sum(q T_q)`` [W].
    """
    net = sum(inflows)
    enthalpy = sum(q * t for q, t in zip(inflows, inflow_temperatures))
    return (ISOCHORIC_HEAT_CAPACITY * temperature * net + pressure * volume_rate
            - ISOBARIC_HEAT_CAPACITY * enthalpy)


def internal_energy_rate(heat_rate, enthalpy_inflow, pressure, volume_rate):
    """First law for an open control volume: ``dU/dt = Q + H_in - p dV/dt`` (Eq. 3 and 5).

    Parameters
    ----------
    heat_rate : float
        Heat flow into the air Q [W].
    enthalpy_inflow : float
        Net enthalpy carried in, ``sum(c_p T_q q)`` over the ports [W].
    pressure : float
        Pressure, absolute [Pa].
    volume_rate : float
        dV/dt [m^3/s].

    Returns
    -------
    float
        dU/dt [W].

    Notes
    -----
    With U = p V / (gamma - 1) this is Eq. 3 (chamber) or Eq. 5 (pipe, dV/dt = 0) multiplied
    out; with the mass balance dm/dt = sum(q) it is equivalent to Eq. 6-9.
    """
    return heat_rate + enthalpy_inflow - pressure * volume_rate


def convective_heat_rate(heat_transfer_coefficient, wall_area, wall_temperature,
                         gas_temperature):
    """Convective heat flow from the wall into the air ``Q = h A (T_w - T)`` (Eq. 14-15).

    Parameters
    ----------
    heat_transfer_coefficient : float
        Overall wall heat-transfer coefficient h [W/(m^2 K)]; 0 is the adiabatic limit, and
        h -> infinity tends to the isothermal one.
    wall_area : float
        Heat-exchanging wall area [m^2].
    wall_temperature : float
        Wall temperature, the ambient temperature T_a [K].
    gas_temperature : float
        Temperature of the air T_cz or T_pz [K].

    Returns
    -------
    float
        Heat flow into the air [W].

    Notes
    -----
    A lumped form of Eq. 14-15 with the wall at ambient temperature; h lumps internal
    convection, wall conduction and external convection.
    """
    return heat_transfer_coefficient * wall_area * (wall_temperature - gas_temperature)
