"""Mass flow through a pneumatic valve way after ISO 6358 (paper Eq. 10-11).

Offers:

- ``flow_function_iso6358``: the non-dimensional flow function Phi of Eq. 11, with the laminar
  regularisation near zero pressure difference described below.
- ``mass_flow_iso6358``: the mass flow rate G_n of Eq. 10 from the upstream to the downstream
  port.
- ``signed_mass_flow_iso6358``: the flow between two ports in either direction (reverse flow).
- ``is_choked``: whether a way is in the choked (sonic) branch of Eq. 11.
- ``check_valve_way``: validation of the four ISO 6358 coefficients (raises ``DomainError``).
- ``LAMINAR_RATIO_GAP``: the default width of the regularised branch.

Laminar regularisation
----------------------
For the subsonic index m = 1/2 the flow function of Eq. 11 behaves like
``sqrt(2 g / (1 - b))`` for a small gap ``g = r_c - r`` between the pressure ratio r and the
closing ratio ``r_c = 1 - dp_c / p_up``: its slope is infinite where the flow stops, so a stiff
solver crawls (the Jacobian is unbounded) or chatters between the two flow directions. Below a
gap ``delta`` the flow function is replaced by ``Phi = a g + c g^2`` (linear in the pressure
difference, as a laminar flow is, with a quadratic correction), whose coefficients make the
value and the slope continuous at ``g = delta``:

    a = 2 Phi(delta) / delta - Phi'(delta),    c = (Phi'(delta) - Phi(delta) / delta) / delta.

For every 0 < m <= 1 the blend is monotonic. The default ``delta = 1e-3`` is a pressure
difference of 0.1 % of the upstream pressure (about 700 Pa at a 7.1 bar supply, 100 Pa at the
exhaust), well inside the accuracy of a catalogue conductance; it changes the flow only during
the last per mille of a pressure equalisation, where the mass still to flow is at most
``delta p_up V / (R T)``; its measured effect on the per-cycle air mass is in
``docs/model.md`` ("Laminar branch of the flow function").

References
----------
ISO 6358-1:2013 and ISO 6358-1:2013/Amd.1:2020 (cracking pressure); paper Section 2.2.2.
"""

import math

import numpy as np
from numba import njit

from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import ValveWay
from pneumo_twin.validation import as_scalar_or_array, require_parameter
from pneumo_twin.physics.constants import (ISO6358_REFERENCE_DENSITY,
                                           ISO6358_REFERENCE_TEMPERATURE)

__all__ = [
    "LAMINAR_RATIO_GAP", "flow_function_iso6358", "mass_flow_iso6358",
    "signed_mass_flow_iso6358", "is_choked", "check_valve_way",
]

LAMINAR_RATIO_GAP = 1e-3
"""Default width delta of the laminar branch, as a pressure-ratio gap [-]."""


@njit(cache=True)
def _flow_function(upstream_pressure, downstream_pressure, critical_pressure_ratio,
                   subsonic_index, cracking_pressure, laminar_ratio_gap):
    if upstream_pressure <= 0.0:
        return 0.0
    pressure_ratio = downstream_pressure / upstream_pressure
    closing_ratio = 1.0 - cracking_pressure / upstream_pressure
    if pressure_ratio >= closing_ratio:
        return 0.0
    if pressure_ratio <= critical_pressure_ratio:
        return 1.0
    subsonic_span = closing_ratio - critical_pressure_ratio
    gap = closing_ratio - pressure_ratio
    blend_gap = min(laminar_ratio_gap, 0.5 * subsonic_span)
    if gap >= blend_gap:
        reduced = (pressure_ratio - critical_pressure_ratio) / subsonic_span
        return (1.0 - reduced * reduced) ** subsonic_index
    reduced = 1.0 - blend_gap / subsonic_span
    base = 1.0 - reduced * reduced
    value = base ** subsonic_index
    slope = 2.0 * subsonic_index * reduced * base ** (subsonic_index - 1.0) / subsonic_span
    linear = 2.0 * value / blend_gap - slope
    quadratic = (slope - value / blend_gap) / blend_gap
    return gap * (linear + quadratic * gap)


@njit(cache=True)
def _mass_flow(upstream_pressure, downstream_pressure, upstream_temperature, sonic_conductance,
               critical_pressure_ratio, subsonic_index, cracking_pressure, laminar_ratio_gap):
    flow_function = _flow_function(upstream_pressure, downstream_pressure,
                                   critical_pressure_ratio, subsonic_index, cracking_pressure,
                                   laminar_ratio_gap)
    return (sonic_conductance * ISO6358_REFERENCE_DENSITY * upstream_pressure
            * math.sqrt(ISO6358_REFERENCE_TEMPERATURE / upstream_temperature) * flow_function)


@njit(cache=True)
def _signed_mass_flow(pressure_1, temperature_1, pressure_2, temperature_2, sonic_conductance,
                      critical_pressure_ratio, subsonic_index, cracking_pressure,
                      laminar_ratio_gap):
    """Flow from port 1 to port 2 (negative when reversed) and the temperature it carries."""
    if pressure_1 >= pressure_2:
        return (_mass_flow(pressure_1, pressure_2, temperature_1, sonic_conductance,
                           critical_pressure_ratio, subsonic_index, cracking_pressure,
                           laminar_ratio_gap), temperature_1)
    return (-_mass_flow(pressure_2, pressure_1, temperature_2, sonic_conductance,
                        critical_pressure_ratio, subsonic_index, cracking_pressure,
                        laminar_ratio_gap), temperature_2)


def check_valve_way(name, sonic_conductance, critical_pressure_ratio, subsonic_index=0.5,
                    cracking_pressure=0.0):
    """Validate the ISO 6358 coefficients of one valve way.

    Parameters
    ----------
    name : str
        Name of the way, used as the prefix of the parameter in the error (``"orifice"``).
    sonic_conductance : float
        Sonic conductance C [m^3/(s Pa)], must be > 0.
    critical_pressure_ratio : float
        Critical back-pressure ratio b [-], must be in (0, 1).
    subsonic_index : float
        Subsonic index m [-], must be in (0, 1].
    cracking_pressure : float
        Cracking pressure dp_c [Pa], must be >= 0.

    Notes
    -----
    The ranges are the ones of :class:`~pneumo_twin.models.parameters.ValveWay` (one source).
    b > 0: every real restriction chokes at a finite pressure ratio (b = 0 would be a way
    that never chokes above vacuum), and b < 1 leaves the subsonic branch of Eq. 11 a width.

    Raises
    ------
    DomainError
        Naming ``name.<coefficient>``, the value and its allowed range.
    """
    prefix = f"{name}." if name else ""
    for field_name, value in (("sonic_conductance", sonic_conductance),
                              ("critical_pressure_ratio", critical_pressure_ratio),
                              ("subsonic_index", subsonic_index),
                              ("cracking_pressure", cracking_pressure)):
        require_parameter(ValveWay, field_name, value, prefix + field_name)


def _check_gap(laminar_ratio_gap):
    if not (np.isfinite(laminar_ratio_gap) and 0.0 < laminar_ratio_gap <= 0.1):
        raise DomainError("laminar_ratio_gap", laminar_ratio_gap, "in (0, 0.1]")


def _check_positive(name, value, unit):
    if not np.all(np.isfinite(value) & (np.asarray(value) > 0.0)):
        raise DomainError(name, value, f"> 0 {unit}")


_vector_flow_function = np.vectorize(_flow_function, otypes=[float])
_vector_mass_flow = np.vectorize(_mass_flow, otypes=[float])


_scalar_or_array = as_scalar_or_array


def flow_function_iso6358(upstream_pressure, downstream_pressure, critical_pressure_ratio,
                          subsonic_index=0.5, cracking_pressure=0.0,
                          laminar_ratio_gap=LAMINAR_RATIO_GAP):
    """Non-dimensional ISO 6358 flow function Phi (paper Eq. 11), regularised near r_c.

    Parameters
    ----------
    upstream_pressure : float or array_like
        Pressure at the upstream port p_up, absolute [Pa].
    downstream_pressure : float or array_like
        Pressure at the downstream port p_dw, absolute [Pa].
    critical_pressure_ratio : float
        Critical back-pressure ratio b [-].
    subsonic_index : float
        Subsonic index m [-].
    cracking_pressure : float
        Cracking pressure dp_c [Pa]; the way is closed while p_up - p_dw <= dp_c.
    laminar_ratio_gap : float
        Width delta of the laminar branch below the closing ratio [-] (module notes).

    Returns
    -------
    float or ndarray
        Phi in [0, 1] [-]: 1 in the choked branch r <= b, 0 for r >= 1 - dp_c / p_up.

    Notes
    -----
    Eq. 11 exactly for ``r_c - r >= delta``; the C1 laminar blend of the module notes below.

    Examples
    --------
    >>> flow_function_iso6358(7.1e5, 1.0e5, 0.27)      # choked: r = 0.14 <= b
    1.0
    >>> round(flow_function_iso6358(7.0e5, 6.0e5, 0.27), 4)   # ISO nominal 7 -> 6 bar
    0.5942
    """
    check_valve_way("", 1.0, critical_pressure_ratio, subsonic_index, cracking_pressure)
    _check_gap(laminar_ratio_gap)
    _check_positive("upstream_pressure", upstream_pressure, "Pa")
    return _scalar_or_array(_vector_flow_function(
        upstream_pressure, downstream_pressure, critical_pressure_ratio, subsonic_index,
        cracking_pressure, laminar_ratio_gap))


def mass_flow_iso6358(upstream_pressure, downstream_pressure, upstream_temperature,
                      sonic_conductance, critical_pressure_ratio, subsonic_index=0.5,
                      cracking_pressure=0.0, laminar_ratio_gap=LAMINAR_RATIO_GAP):
    """Mass flow rate through a valve way, upstream to downstream (paper Eq. 10).

    ``q = C p_up rho_0 sqrt(T_0 / T_up) Phi(p_up, p_dw, dp_c, b)``.

    Parameters
    ----------
    upstream_pressure : float or array_like
        Upstream pressure p_up, absolute [Pa].
    downstream_pressure : float or array_like
        Downstream pressure p_dw, absolute [Pa]; a value above p_up gives no flow (use
        ``signed_mass_flow_iso6358`` for the reverse direction).
    upstream_temperature : float or array_like
        Upstream temperature T_up [K].
    sonic_conductance : float
        Sonic conductance C at ISO 6358 reference conditions [m^3/(s Pa)].
    critical_pressure_ratio : float
        Critical back-pressure ratio b [-].
    subsonic_index : float
        Subsonic index m [-].
    cracking_pressure : float
        Cracking pressure dp_c [Pa].
    laminar_ratio_gap : float
        Width delta of the laminar branch [-].

    Returns
    -------
    float or ndarray
        Mass flow rate q >= 0 [kg/s].

    Notes
    -----
    Perfect gas, no leakage; rho_0 = 1.185 kg/m^3 and T_0 = 293.15 K (ISO 6358 reference).

    Examples
    --------
    Choked flow of the paper's directional valve (C = 4.4043e-8 m^3/(s Pa), b = 0.27) from a
    7.1 bar supply to the atmosphere at 20 degC:

    >>> round(mass_flow_iso6358(7.1e5, 101325.0, 293.15, 4.4043e-8, 0.27) * 1e3, 3)
    37.056
    """
    check_valve_way("", sonic_conductance, critical_pressure_ratio, subsonic_index,
                    cracking_pressure)
    _check_gap(laminar_ratio_gap)
    _check_positive("upstream_pressure", upstream_pressure, "Pa")
    _check_positive("upstream_temperature", upstream_temperature, "K")
    return _scalar_or_array(_vector_mass_flow(
        upstream_pressure, downstream_pressure, upstream_temperature, sonic_conductance,
        critical_pressure_ratio, subsonic_index, cracking_pressure, laminar_ratio_gap))


def signed_mass_flow_iso6358(pressure_1, temperature_1, pressure_2, temperature_2,
                             sonic_conductance, critical_pressure_ratio, subsonic_index=0.5,
                             cracking_pressure=0.0, laminar_ratio_gap=LAMINAR_RATIO_GAP):
    """Mass flow rate from port 1 to port 2 of a symmetric way, negative when reversed.

    Parameters
    ----------
    pressure_1, pressure_2 : float
        Port pressures, absolute [Pa].
    temperature_1, temperature_2 : float
        Gas temperatures at the ports [K]; the upstream one enters Eq. 10.
    sonic_conductance : float
        Sonic conductance C [m^3/(s Pa)], the same in both directions.
    critical_pressure_ratio : float
        Critical back-pressure ratio b [-].
    subsonic_index : float
        Subsonic index m [-].
    cracking_pressure : float
        Cracking pressure dp_c [Pa], the same in both directions.
    laminar_ratio_gap : float
        Width delta of the laminar branch [-].

    Returns
    -------
    mass_flow : float
        Flow rate from port 1 to port 2 [kg/s].
    flow_temperature : float
        Temperature of the gas carried by the flow, the upstream one [K].

    Notes
    -----
    Eq. 10 applied with p_up the higher port pressure (paper Section 2.2.2).
    """
    check_valve_way("", sonic_conductance, critical_pressure_ratio, subsonic_index,
                    cracking_pressure)
    _check_gap(laminar_ratio_gap)
    for name, value, unit in (("pressure_1", pressure_1, "Pa"), ("pressure_2", pressure_2, "Pa"),
                              ("temperature_1", temperature_1, "K"),
                              ("temperature_2", temperature_2, "K")):
        _check_positive(name, value, unit)
    flow, temperature = _signed_mass_flow(float(pressure_1), float(temperature_1),
                                          float(pressure_2), float(temperature_2),
                                          float(sonic_conductance), float(critical_pressure_ratio),
                                          float(subsonic_index), float(cracking_pressure),
                                          float(laminar_ratio_gap))
    return float(flow), float(temperature)


def is_choked(upstream_pressure, downstream_pressure, critical_pressure_ratio):
    """Whether a valve way flows in the choked (sonic) branch of Eq. 11.

    Parameters
    ----------
    upstream_pressure : float or array_like
        Upstream pressure p_up, absolute [Pa].
    downstream_pressure : float or array_like
        Downstream pressure p_dw, absolute [Pa].
    critical_pressure_ratio : float
        Critical back-pressure ratio b [-].

    Returns
    -------
    bool or ndarray of bool
        ``p_dw / p_up <= b``.

    Examples
    --------
    >>> is_choked(7.1e5, 1.9e5, 0.27), is_choked(7.1e5, 1.92e5, 0.27)
    (True, False)
    """
    check_valve_way("", 1.0, critical_pressure_ratio)
    _check_positive("upstream_pressure", upstream_pressure, "Pa")
    ratio = np.asarray(downstream_pressure) / np.asarray(upstream_pressure)
    result = ratio <= critical_pressure_ratio
    return bool(result) if result.ndim == 0 else result
