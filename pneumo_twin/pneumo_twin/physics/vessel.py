"""0-D control volume of the supply network: a receiver vessel or a pipe junction node.

Offers:

- ``vessel_pressure``: perfect-gas pressure of the stored air.
- ``vessel_temperature``: temperature from the stored mass and internal energy.
- ``vessel_internal_energy``: internal energy of a stored mass at a temperature.
- ``vessel_rates``: mass and internal-energy balance with in/out enthalpy flows, adiabatic or
  isothermal.
- ``HEAT_EXCHANGE_MODES``: the two limits a vessel may be modelled with.

The balances, for a rigid volume V holding a mass m with internal energy U = m c_v T:

    dm/dt = sum_k q_k
    dU/dt = sum_k q_k h0_k + Qdot

where q_k is a mass flow INTO the vessel (negative when leaving) and h0_k = c_p T0_k is the
stagnation enthalpy it carries: the upstream one, i.e. that of the source for an inflow and the
vessel's own c_p T for an outflow. Adiabatic: Qdot = 0. Isothermal (the limit of an infinite
wall heat exchange): T is held at the wall temperature, so U = m c_v T_wall and Qdot is
whatever heat keeps it there, ``Qdot = c_v T_wall dm/dt - sum_k q_k h0_k``.

Notes
-----
Perfect gas with constant specific heats, uniform state (the kinetic energy of the air inside
the vessel is neglected: an inflowing jet is dissipated into internal energy). Pressures are
absolute [Pa]. The compiled supply-network kernel (:mod:`pneumo_twin.physics.pipe_line`)
integrates these balances (two-stage Heun rule, in step with the pipes) and takes the state
relations from the ``_``-prefixed numba copies here.

References
----------
The paper, Section 4.2 (the 9.6 L vessel) and Eq. 2-9 (the same balances for chambers and
pipes). The textbook filling and emptying of a volume, e.g. P. Beater, "Pneumatic Drives",
Springer 2007, ch. 2.
"""

import math

from numba import njit

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.constants import (GAS_CONSTANT, ISOBARIC_HEAT_CAPACITY,
                                           ISOCHORIC_HEAT_CAPACITY)

__all__ = [
    "HEAT_EXCHANGE_MODES", "vessel_pressure", "vessel_temperature", "vessel_internal_energy",
    "vessel_rates",
]

HEAT_EXCHANGE_MODES = ("adiabatic", "isothermal")
"""Heat-exchange limits of a vessel: no heat exchange, or the gas held at the wall temperature."""


@njit(cache=True, error_model="numpy")
def _vessel_pressure(mass, temperature, volume):
    return mass * GAS_CONSTANT * temperature / volume


@njit(cache=True, error_model="numpy")
def _vessel_temperature(mass, internal_energy):
    return internal_energy / (mass * ISOCHORIC_HEAT_CAPACITY)


def vessel_pressure(mass, temperature, volume):
    """Pressure of the air stored in a rigid volume, ``p = m R T / V``.

    Parameters
    ----------
    mass : float
        Stored air mass m [kg].
    temperature : float
        Gas temperature T [K].
    volume : float
        Internal volume V [m^3], > 0.

    Returns
    -------
    float
        Pressure p, absolute [Pa].

    Examples
    --------
    The paper's 9.6 L vessel at 7.1 bar and 20 degC holds 81 g of air:

    >>> round(vessel_pressure(0.081, 293.15, 9.6e-3) / 1e5, 3)
    7.1
    """
    if not volume > 0.0:
        raise DomainError("volume", volume, "> 0 m^3")
    return float(_vessel_pressure(float(mass), float(temperature), float(volume)))


def vessel_temperature(mass, internal_energy):
    """Gas temperature from the stored mass and internal energy, ``T = U / (m c_v)``.

    Parameters
    ----------
    mass : float
        Stored air mass m [kg], > 0.
    internal_energy : float
        Internal energy U of the stored air [J].

    Returns
    -------
    float
        Temperature T [K].
    """
    if not mass > 0.0:
        raise DomainError("mass", mass, "> 0 kg")
    return float(_vessel_temperature(float(mass), float(internal_energy)))


def vessel_internal_energy(mass, temperature):
    """Internal energy of a stored air mass, ``U = m c_v T`` [J].

    Parameters
    ----------
    mass : float
        Stored air mass m [kg].
    temperature : float
        Gas temperature T [K].

    Returns
    -------
    float
        Internal energy U [J] (zero at T = 0 K, constant c_v).
    """
    return float(mass) * ISOCHORIC_HEAT_CAPACITY * float(temperature)


def vessel_rates(mass_flows_in, flow_temperatures, heat_exchange="adiabatic",
                 wall_temperature=None):
    """Mass and internal-energy rates of a rigid control volume.

    Parameters
    ----------
    mass_flows_in : sequence of float
        Mass flows q_k into the vessel [kg/s], negative when leaving.
    flow_temperatures : sequence of float
        Stagnation temperature T0_k carried by each flow [K]: the source's for an inflow; for an
        outflow the vessel's own temperature (pass ``vessel_temperature(m, U)``).
    heat_exchange : {"adiabatic", "isothermal"}
        Heat-exchange limit.
    wall_temperature : float, optional
        Temperature held in the isothermal limit [K] (required for ``"isothermal"``).

    Returns
    -------
    mass_rate : float
        dm/dt [kg/s].
    internal_energy_rate : float
        dU/dt [W]; in the isothermal limit ``c_v T_wall dm/dt``.
    heat_rate : float
        Qdot, heat flowing into the gas [W]: 0 when adiabatic.

    Notes
    -----
    ``dU/dt = sum q_k c_p T0_k + Qdot`` (module notes); the vessel is rigid, so no work.
    """
    if heat_exchange not in HEAT_EXCHANGE_MODES:
        raise DomainError("heat_exchange", heat_exchange,
                          "one of " + ", ".join(HEAT_EXCHANGE_MODES))
    if len(mass_flows_in) != len(flow_temperatures):
        raise DomainError("flow_temperatures", len(flow_temperatures),
                          f"one per mass flow ({len(mass_flows_in)})")
    mass_rate = float(sum(mass_flows_in))
    enthalpy_rate = float(sum(q * ISOBARIC_HEAT_CAPACITY * t
                              for q, t in zip(mass_flows_in, flow_temperatures)))
    if heat_exchange == "adiabatic":
        return mass_rate, enthalpy_rate, 0.0
    if wall_temperature is None or not math.isfinite(wall_temperature) or wall_temperature <= 0:
        raise DomainError("wall_temperature", wall_temperature, "> 0 K when isothermal")
    energy_rate = ISOCHORIC_HEAT_CAPACITY * wall_temperature * mass_rate
    return mass_rate, energy_rate, energy_rate - enthalpy_rate
