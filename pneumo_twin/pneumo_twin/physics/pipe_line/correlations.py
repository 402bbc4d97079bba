"""Correlations of pipe flow: wall friction, viscosity, speed of sound, the CFL limit.

Offers ``choked_end_flow`` (the most a pipe end can pass, its face sonic, with
``CHOKED_END_FLOW_FACTOR``), ``darcy_friction_factor`` (laminar 64/Re, Blasius or Haaland),
``air_dynamic_viscosity`` (Sutherland), ``sound_speed`` and ``largest_stable_time_step`` (the
CFL condition of the MacCormack scheme), with ``DEFAULT_CFL_MAX``. Plain Python and numpy.

References
----------
S. E. Haaland, J. Fluids Eng. 105 (1983) 89-90. J. D. Anderson, "Computational Fluid
Dynamics: The Basics with Applications", McGraw-Hill 1995, ch. 6 (CFL condition).
"""

import math

import numpy as np

from pneumo_twin.physics.pipe_line._layout import _GAMMA, _R
from pneumo_twin.validation import require_choice, require_positive

__all__ = ["DEFAULT_CFL_MAX", "CHOKED_END_FLOW_FACTOR", "darcy_friction_factor",
           "air_dynamic_viscosity", "sound_speed", "largest_stable_time_step", "choked_end_flow"]

CHOKED_END_FLOW_FACTOR = _GAMMA * (2.0 / (_GAMMA + 1.0)) ** ((_GAMMA + 1.0) / (_GAMMA - 1.0))
"""Choked flow of a pipe end fed by a simple wave from rest over ``p A / a`` [-] (0.4689)."""

DEFAULT_CFL_MAX = 1.0
"""Largest Courant number (|u| + a) dt / dx accepted: MacCormack's linear stability limit [-]."""


_RE_LAMINAR = 2300.0
_RE_TURBULENT = 4000.0
_BLASIUS = 0.3164

_SUTHERLAND_MU_REF = 1.716e-5   # [Pa s] at 273.15 K
_SUTHERLAND_T_REF = 273.15
_SUTHERLAND_S = 110.4


def air_dynamic_viscosity(temperature):
    """Dynamic viscosity of air by Sutherland's law.

    Parameters
    ----------
    temperature : float
        Temperature T [K], > 0.

    Returns
    -------
    float
        mu [Pa s]: ``mu_ref (T / T_ref)^1.5 (T_ref + S) / (T + S)``, mu_ref = 1.716e-5 Pa s,
        T_ref = 273.15 K, S = 110.4 K.

    Examples
    --------
    >>> round(air_dynamic_viscosity(293.15) * 1e6, 2)
    18.13
    """
    require_positive("temperature", temperature, "K")
    return (_SUTHERLAND_MU_REF * (temperature / _SUTHERLAND_T_REF) ** 1.5
            * (_SUTHERLAND_T_REF + _SUTHERLAND_S) / (temperature + _SUTHERLAND_S))


def sound_speed(temperature):
    """Speed of sound of air, ``a = sqrt(gamma R T)`` [m/s].

    Parameters
    ----------
    temperature : float or ndarray
        Temperature T [K].

    Returns
    -------
    float or ndarray
        a [m/s].

    Examples
    --------
    >>> round(sound_speed(293.15), 1)
    343.2
    """
    result = _sound_speed(np.asarray(temperature, dtype=float))
    return float(result) if result.ndim == 0 else result


def _sound_speed(temperature):
    """``sqrt(gamma R T)`` [m/s] of a float or an array as given: ``sound_speed``'s formula, in
    the form the compiled kernels compile."""
    return np.sqrt(_GAMMA * _R * temperature)


def _turbulent_friction_factor(reynolds, relative_roughness, model):
    if model == "blasius":
        return _BLASIUS / math.sqrt(math.sqrt(reynolds))
    term = (relative_roughness / 3.7) ** 1.11 + 6.9 / reynolds
    return 1.0 / (1.8 * math.log10(term)) ** 2


def darcy_friction_factor(reynolds, relative_roughness=0.0, model="blasius"):
    """Darcy friction factor of a circular pipe.

    Parameters
    ----------
    reynolds : float
        Reynolds number ``Re = rho |u| D / mu`` [-], >= 0.
    relative_roughness : float
        Wall roughness over diameter, epsilon / D [-] (Haaland only).
    model : {"blasius", "haaland"}
        Turbulent correlation: Blasius ``0.3164 Re^-0.25`` (smooth pipe) or Haaland
        ``1/sqrt(f) = -1.8 log10((epsilon/D/3.7)^1.11 + 6.9/Re)``.

    Returns
    -------
    float
        f [-]: ``64/Re`` below Re = 2300, the turbulent correlation above Re = 4000, linear in
        Re in between (continuous); ``inf`` at Re = 0.

    Notes
    -----
    The kernel evaluates the same function cell by cell (without ``pow``: Re^0.25 from square
    roots or a Newton iteration), as the momentum sink ``f rho u |u| / (2 D)``; in the laminar
    branch that is ``32 mu u / D^2``, finite at u = 0.

    Examples
    --------
    >>> round(darcy_friction_factor(1.0e3), 4)
    0.064
    >>> round(darcy_friction_factor(1.0e5), 5)
    0.01779
    """
    require_choice("model", model, ("blasius", "haaland"))
    require_positive("reynolds", reynolds, allow_zero=True)
    if reynolds == 0.0:
        return math.inf
    if reynolds < _RE_LAMINAR:
        return 64.0 / reynolds
    if reynolds >= _RE_TURBULENT:
        return _turbulent_friction_factor(reynolds, relative_roughness, model)
    f_low = 64.0 / _RE_LAMINAR
    f_high = _turbulent_friction_factor(_RE_TURBULENT, relative_roughness, model)
    return f_low + (f_high - f_low) * (reynolds - _RE_LAMINAR) / (_RE_TURBULENT - _RE_LAMINAR)


def largest_stable_time_step(grid_spacing, wave_speed, cfl_max=DEFAULT_CFL_MAX):
    """Largest time step allowed by the CFL condition ``(|u| + a) dt / dx <= CFL_max``.

    Parameters
    ----------
    grid_spacing : float
        Cell width dx [m].
    wave_speed : float
        Largest characteristic speed |u| + a [m/s].
    cfl_max : float
        Largest Courant number [-].

    Returns
    -------
    float
        ``CFL_max dx / (|u| + a)`` [s].

    Examples
    --------
    The paper's grid at rest at 20 degC: 10 mm / 343.2 m/s.

    >>> round(largest_stable_time_step(0.01, sound_speed(293.15)) * 1e5, 3)
    2.913
    """
    require_positive("wave_speed", wave_speed, "m/s")
    return float(cfl_max * grid_spacing / wave_speed)


def choked_end_flow(pressure, temperature, inner_diameter):
    """Choked flow of a pipe end drawn from gas at rest: the end face sonic [kg/s].

    An expansion wave from rest (p, T) accelerates the gas along the simple wave,
    ``a' = a - (gamma - 1) u / 2``; the end passes the most when its face is sonic,
    ``u = a' = 2 a / (gamma + 1)``, with the density isentropic from rest:

        q* = rho* a* A = gamma (2 / (gamma + 1))^((gamma + 1) / (gamma - 1)) p A / a

    (0.4689 p A / a for gamma = 1.4; with the characteristic impedance Z = a / A of the line,
    ``q* = 0.4689 p / Z``).

    Parameters
    ----------
    pressure : float
        Pressure of the gas at rest, absolute [Pa].
    temperature : float
        Its temperature [K].
    inner_diameter : float
        Pipe inner diameter D [m].

    Returns
    -------
    float
        q* [kg/s].

    Notes
    -----
    The unsteady limit, before waves reflected at the far end arrive. Fed steadily from a
    reservoir at (p, T) through a frictionless pipe, the sonic exit passes the larger
    ``p A sqrt(gamma / (R T)) (2 / (gamma + 1))^((gamma + 1) / (2 (gamma - 1)))``
    (0.8102 p A / a).

    Examples
    --------
    A 4 mm supply pipe at 6.25 bar and 20 degC:

    >>> round(choked_end_flow(6.25e5, 293.15, 0.004) * 1e3, 2)
    10.73
    """
    area = math.pi / 4.0 * inner_diameter * inner_diameter
    return float(CHOKED_END_FLOW_FACTOR * pressure * area / sound_speed(temperature))
