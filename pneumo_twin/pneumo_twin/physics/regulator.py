"""Relieving pressure regulator: set point, ISO 6358 flow characteristic, first-order poppet.

Offers:

- ``regulator_opening_target``: the steady poppet opening demanded by the set-point error.
- ``regulator_opening_update``: one step of the first-order poppet lag (exact for a held target;
  the lag of :mod:`pneumo_twin.physics.lag`).
- ``regulator_mass_flows``: supply-way and relief-way mass flows at a given opening.
- ``regulator_steady_outlet_pressure``: the outlet pressure at which the regulator passes a
  given steady draw (its droop characteristic).

Model
-----
A lumped, proportional (spring-diaphragm) regulator, the textbook form of a direct-acting
pressure regulator (Beater 2007, the section on pressure regulators): the force balance of the
diaphragm against the set-point spring is reduced to a signed poppet opening ``y`` in [-1, 1],

    y*(p_out) = clip((p_set - p_out) / p_band, -1, 1)             (steady opening)
    tau dy/dt = y* - y                                            (poppet lag)

``y > 0`` opens the supply way from the plant distribution p_d to the outlet, a valve way of
ISO 6358 (paper Eq. 10-11) with sonic conductance ``y C`` and critical pressure ratio b;
``y < 0`` opens the relief way from the outlet to the ambient, conductance ``-y C_relief``:

    q_supply = G_n(p_d, p_out, T_d | y C, b)        for y > 0
    q_relief = G_n(p_out, p_a, T_out | -y C_relief, b)   for y < 0

The supply way is fully open at ``p_out = p_set - p_band`` and closes at the set point; the
relief way starts to open above the set point and is fully open at ``p_set + p_band``. At a
steady draw the outlet therefore sits below the set point by a droop that grows with the draw
and stays inside the proportional band while the draw is below the fully open capacity.

Notes
-----
Simplifications, stated honestly: the diaphragm and poppet dynamics (a mass-spring-damper
with flow forces in the references the paper cites, refs. 43-46) are reduced to one first-order
lag of time constant tau; the opening is linear in the set-point error (no hysteresis, no
friction, no dead band between supply and relief, no supply-pressure sensitivity of the set
point); the supply and relief ways share the critical pressure ratio b and the subsonic index
m; the conductance is proportional to the opening (an annular seat whose lift is small against
the seat diameter). The parameters are those of
:class:`pneumo_twin.models.parameters.Regulator`. Pressures are absolute [Pa].

References
----------
P. Beater, "Pneumatic Drives: System Design, Modelling and Control", Springer 2007, the
section on pressure regulators (lumped model of a direct-acting regulator). The paper, Section 4.2
and its refs. 43-46 (pressure-regulator modelling, not reproduced here). ISO 6358-1:2013.
"""

from scipy.optimize import brentq

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.lag import first_order_lag
from pneumo_twin.physics.valve_flow import LAMINAR_RATIO_GAP, _mass_flow, check_valve_way
from pneumo_twin.validation import require_positive, require_range

__all__ = [
    "regulator_opening_target", "regulator_opening_update", "regulator_mass_flows",
    "regulator_steady_outlet_pressure",
]


def _opening_target(outlet_pressure, set_pressure, proportional_band):
    """``clip((p_set - p_out) / p_band, -1, 1)`` unchecked: plain Python, and the function the
    pipe-network kernel compiles (``numba.njit(_opening_target)``)."""
    target = (set_pressure - outlet_pressure) / proportional_band
    return min(1.0, max(-1.0, target))


def regulator_opening_target(outlet_pressure, set_pressure, proportional_band):
    """Steady poppet opening demanded by the set-point error.

    ``y* = clip((p_set - p_out) / p_band, -1, 1)``.

    Parameters
    ----------
    outlet_pressure : float
        Regulator outlet pressure p_out, absolute [Pa].
    set_pressure : float
        Set point p_set, absolute [Pa].
    proportional_band : float
        Pressure drop below the set point that opens the supply way fully, p_band [Pa], > 0.

    Returns
    -------
    float
        y* [-]: 1 supply fully open, 0 both ways closed, -1 relief fully open.

    Examples
    --------
    >>> regulator_opening_target(7.0e5, 7.1e5, 2.0e4)
    0.5
    >>> regulator_opening_target(7.5e5, 7.1e5, 2.0e4)
    -1.0
    """
    require_positive("proportional_band", proportional_band, "Pa")
    return float(_opening_target(float(outlet_pressure), float(set_pressure),
                                 float(proportional_band)))


def regulator_opening_update(opening, target, time_step, time_constant):
    """Advance the first-order poppet lag ``tau dy/dt = y* - y`` by one step.

    Parameters
    ----------
    opening : float
        Opening y at the start of the step [-].
    target : float
        Steady opening y* held over the step [-].
    time_step : float
        Step dt [s], >= 0.
    time_constant : float
        Poppet time constant tau [s], > 0.

    Returns
    -------
    float
        ``y* + (y - y*) exp(-dt / tau)`` [-], exact for a target held over the step.
    """
    require_positive("time_constant", time_constant, "s")
    require_positive("time_step", time_step, "s", allow_zero=True)
    return first_order_lag(opening, target, time_step, time_constant)


def regulator_mass_flows(opening, supply_pressure, supply_temperature, outlet_pressure,
                         outlet_temperature, ambient_pressure, sonic_conductance,
                         critical_pressure_ratio, relief_sonic_conductance, subsonic_index=0.5):
    """Mass flows through the supply and relief ways at a poppet opening.

    Parameters
    ----------
    opening : float
        Poppet opening y in [-1, 1] [-].
    supply_pressure : float
        Plant distribution pressure p_d at the regulator inlet, absolute [Pa].
    supply_temperature : float
        Temperature of the distribution air T_d [K].
    outlet_pressure : float
        Outlet pressure p_out, absolute [Pa].
    outlet_temperature : float
        Outlet gas temperature T_out [K] (upstream of the relief way).
    ambient_pressure : float
        Ambient pressure p_a, absolute [Pa].
    sonic_conductance : float
        Supply-way conductance fully open C [m^3/(s Pa)].
    critical_pressure_ratio : float
        Critical pressure ratio b of both ways [-].
    relief_sonic_conductance : float
        Relief-way conductance fully open C_relief [m^3/(s Pa)].
    subsonic_index : float
        Subsonic index m of both ways [-].

    Returns
    -------
    supply_flow : float
        Flow from the distribution into the outlet [kg/s], >= 0 (0 when p_out >= p_d: the seat
        does not pass reverse flow in this model).
    relief_flow : float
        Flow from the outlet to the ambient [kg/s], >= 0.

    Notes
    -----
    ISO 6358 ways (paper Eq. 10-11) with conductances ``max(y, 0) C`` and
    ``max(-y, 0) C_relief``; the laminar regularisation of
    :mod:`pneumo_twin.physics.valve_flow` near zero pressure difference.
    """
    check_valve_way("regulator", sonic_conductance, critical_pressure_ratio, subsonic_index)
    check_valve_way("regulator.relief", relief_sonic_conductance, critical_pressure_ratio,
                    subsonic_index)
    require_range("opening", opening, ge=-1.0, le=1.0)
    supply = relief = 0.0
    if opening > 0.0 and supply_pressure > outlet_pressure:
        supply = _mass_flow(supply_pressure, outlet_pressure, supply_temperature,
                            opening * sonic_conductance, critical_pressure_ratio,
                            subsonic_index, 0.0, LAMINAR_RATIO_GAP)
    if opening < 0.0 and outlet_pressure > ambient_pressure:
        relief = _mass_flow(outlet_pressure, ambient_pressure, outlet_temperature,
                            -opening * relief_sonic_conductance, critical_pressure_ratio,
                            subsonic_index, 0.0, LAMINAR_RATIO_GAP)
    return float(supply), float(relief)


def regulator_steady_outlet_pressure(draw, supply_pressure, supply_temperature, set_pressure,
                                     proportional_band, sonic_conductance,
                                     critical_pressure_ratio, subsonic_index=0.5):
    """Outlet pressure at which the regulator passes a steady draw (droop characteristic).

    Solves ``q_supply(y*(p_out), p_out) = draw`` for p_out in [p_set - p_band, p_set].

    Parameters
    ----------
    draw : float
        Steady mass flow drawn from the outlet [kg/s], >= 0.
    supply_pressure : float
        Plant distribution pressure p_d, absolute [Pa], > p_set.
    supply_temperature : float
        Distribution air temperature T_d [K].
    set_pressure : float
        Set point p_set, absolute [Pa].
    proportional_band : float
        Proportional band p_band [Pa].
    sonic_conductance : float
        Supply-way conductance fully open C [m^3/(s Pa)].
    critical_pressure_ratio : float
        Critical pressure ratio b [-].
    subsonic_index : float
        Subsonic index m [-].

    Returns
    -------
    float
        Steady outlet pressure p_out, absolute [Pa]; ``p_set`` at zero draw.

    Raises
    ------
    DomainError
        When the draw exceeds the fully open capacity at ``p_set - p_band`` (the outlet would
        fall out of the proportional band).
    """
    require_positive("proportional_band", proportional_band, "Pa")
    require_positive("draw", draw, "kg/s", allow_zero=True)
    if draw == 0.0:
        return float(set_pressure)
    low = set_pressure - proportional_band

    def excess(outlet_pressure):
        opening = regulator_opening_target(outlet_pressure, set_pressure, proportional_band)
        supply, _ = regulator_mass_flows(max(opening, 0.0), supply_pressure, supply_temperature,
                                         outlet_pressure, supply_temperature, 0.0,
                                         sonic_conductance, critical_pressure_ratio,
                                         sonic_conductance, subsonic_index)
        return supply - draw

    capacity = excess(low) + draw
    if not excess(low) > 0.0:
        raise DomainError("draw", draw, f"< {capacity:.4g} kg/s (fully open capacity at "
                                        f"p_set - p_band)")
    return float(brentq(excess, low, set_pressure, xtol=1e-6, rtol=1e-12))
