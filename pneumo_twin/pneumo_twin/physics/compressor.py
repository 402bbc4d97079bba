"""ISO 1217 specific power of the compressed-air supply unit, tailored from a tank filling.

The paper (Section 2.4.1, Eq. 25-30) measures the electric power P_real of the compressor and
the pressure p(t) of its tank while the tank fills; the tank pressure ramp gives the delivered
mass flow, hence the free air delivery q_V1 at inlet conditions, and the ratio is the specific
power requirement P_spec(p) at each delivery pressure. This module implements those equations
on arrays, with the smoothing a noisy real record needs, and a curve fitted to the result.

Offers
------
inlet_density
    rho_1 = p_1 / (R T_1) [kg/m^3].
tank_air_mass
    Eq. 26-27, m_i = p_i V / (R T_a) [kg].
local_linear_regression
    Value and slope of a sampled signal from a sliding least-squares line (window in seconds).
tank_mass_flow
    Eq. 28 with noise handling: q_i = V / (R T_a) dp/dt, dp/dt by local regression [kg/s].
inlet_volume_flow
    Eq. 29, q_V1 = q / rho_1 [m^3/s].
specific_power
    Eq. 25, P_spec = P_real / q_V1 [J/m^3].
specific_energy
    Eq. 30, e_m = P_spec / rho_1 [J/kg].
TankFillingAnalysis, analyse_tank_filling
    The per-sample estimates of Eq. 25-29 from a record.
SpecificPowerCurve
    P_spec(p) and e_m(p): fitted to a tank filling (refusing extrapolation) or constant.
SyntheticCompressor
    A documented compressor law (linear q_V1(p), linear P(p)) that generates tank-filling
    records with measurement noise, to test the recovery.

All pressures are absolute [Pa].

References
----------
.. [1] The reference paper, "A General Assessment Procedure for the Electrical Energy
   Consumption of Pneumatic Actuators in Automatic Machines", Section 2.4.1, Eq. 25-31.
.. [2] ISO 1217:2009, Displacement compressors -- Acceptance tests (specific power
   requirement, volume flow rate at inlet conditions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.validation import as_scalar_or_array, require_positive
from pneumo_twin.physics.constants import (GAS_CONSTANT, STANDARD_AMBIENT_PRESSURE,
                                           STANDARD_AMBIENT_TEMPERATURE)

__all__ = [
    "inlet_density", "tank_air_mass", "local_linear_regression", "tank_mass_flow",
    "inlet_volume_flow", "specific_power", "specific_energy", "TankFillingAnalysis",
    "analyse_tank_filling", "SpecificPowerCurve", "SyntheticCompressor",
    "DEFAULT_WINDOW", "DEFAULT_DEGREE",
]

DEFAULT_WINDOW = 60.0
"""Default width of the sliding regression window [s] (see :func:`tank_mass_flow`)."""

DEFAULT_DEGREE = 2
"""Default degree of the polynomials fitted to q_V1(p) and P_real(p) [-]."""


_scalar = as_scalar_or_array
_positive = require_positive


def inlet_density(inlet_pressure, inlet_temperature):
    """Air density at the compressor inlet rho_1 [kg/m^3].

    Parameters
    ----------
    inlet_pressure : float
        Inlet pressure p_1 [Pa], absolute.
    inlet_temperature : float
        Inlet temperature T_1 [K].

    Returns
    -------
    float
        rho_1 = p_1 / (R T_1) [kg/m^3].

    Notes
    -----
    Perfect gas, dry air (R = 287.05 J/(kg K)); humidity is neglected.

    Examples
    --------
    >>> round(inlet_density(101325.0, 293.15), 4)
    1.2041
    """
    p1 = _positive("inlet_pressure", inlet_pressure, "Pa")
    t1 = _positive("inlet_temperature", inlet_temperature, "K")
    return p1 / (GAS_CONSTANT * t1)


def tank_air_mass(tank_pressure, tank_volume, tank_temperature):
    """Air mass in the compressor tank, paper Eq. 26-27 [kg].

    Parameters
    ----------
    tank_pressure : float or array_like
        Tank pressure p_i [Pa], absolute.
    tank_volume : float
        Tank volume V [m^3].
    tank_temperature : float
        Air temperature in the tank, taken equal to the ambient T_a [K].

    Returns
    -------
    float or numpy.ndarray
        m_i = rho_i V = p_i V / (R T_a) [kg].

    Notes
    -----
    The tank air is assumed at ambient temperature throughout the filling (Eq. 27): the
    compressor's aftercooler and the tank walls are taken to remove the heat of compression.
    """
    volume = _positive("tank_volume", tank_volume, "m^3")
    temperature = _positive("tank_temperature", tank_temperature, "K")
    return _scalar(np.asarray(tank_pressure, dtype=float) * volume
                   / (GAS_CONSTANT * temperature))


def local_linear_regression(time, values, window):
    """Value and slope of a sampled signal by a least-squares line over a sliding window.

    For every sample i whose window ``[t_i - window/2, t_i + window/2]`` lies inside the record,
    a straight line is fitted by least squares to the samples in the window; its value and slope
    at t_i are returned. Samples closer than ``window/2`` to either end get NaN.

    Parameters
    ----------
    time : array_like
        Sample times t_i [s], strictly increasing (the spacing may vary).
    values : array_like
        Samples y_i [any unit], same length as ``time``.
    window : float
        Full width of the window [s]; it must hold at least 3 samples.

    Returns
    -------
    value : numpy.ndarray
        Smoothed y(t_i) [unit of ``values``], NaN where the window is incomplete.
    slope : numpy.ndarray
        dy/dt at t_i [unit of ``values`` / s], NaN where the window is incomplete.

    Notes
    -----
    On uniform sampling the centred line's slope is the exact derivative of any quadratic
    signal (no curvature bias): it is then the first-derivative Savitzky-Golay filter of
    polynomial order 1 or 2. Uneven sampling is accepted; it leaves a curvature bias of
    y'' (t_mean - t_i + E[u^3] / (2 E[u^2])) in the slope (t_mean the mean sample time of the
    window, u = t - t_mean), negligible for a tank filling (y'' / y' ~ 1e-4 1/s).
    The smoothed value is biased by y'' var(t) / 2 (window^2 / 24 times y''). Only complete
    windows are used: a truncated (one-sided) window is biased by the curvature in the slope
    too. Prefix sums make the cost O(n) for any window.
    """
    t = np.asarray(time, dtype=float)
    y = np.asarray(values, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise DomainError("values", f"shape {y.shape}", f"the shape of time {t.shape}, 1-D")
    half = 0.5 * _positive("window", window, "s")
    n = t.size
    value = np.full(n, np.nan)
    slope = np.full(n, np.nan)
    if n < 3:
        return value, slope
    # Prefix sums in times relative to the record start keep the sums well conditioned.
    tr = t - t[0]
    zero = np.zeros(1)
    s_t = np.concatenate([zero, np.cumsum(tr)])
    s_tt = np.concatenate([zero, np.cumsum(tr * tr)])
    s_y = np.concatenate([zero, np.cumsum(y)])
    s_ty = np.concatenate([zero, np.cumsum(tr * y)])
    lo = np.searchsorted(t, t - half, side="left")
    hi = np.searchsorted(t, t + half, side="right")
    complete = (t - half >= t[0]) & (t + half <= t[-1]) & (hi - lo >= 3)
    lo, hi = lo[complete], hi[complete]
    count = hi - lo
    mean_t = (s_t[hi] - s_t[lo]) / count
    mean_y = (s_y[hi] - s_y[lo]) / count
    var_t = (s_tt[hi] - s_tt[lo]) / count - mean_t ** 2
    cov_ty = (s_ty[hi] - s_ty[lo]) / count - mean_t * mean_y
    b = cov_ty / var_t
    slope[complete] = b
    value[complete] = mean_y + b * (tr[complete] - mean_t)
    return value, slope


def tank_mass_flow(time, tank_pressure, tank_volume, tank_temperature, window=DEFAULT_WINDOW):
    """Mass flow delivered into the tank, paper Eq. 28 with noise handling [kg/s].

    Parameters
    ----------
    time : array_like
        Sample times t_i [s], strictly increasing.
    tank_pressure : array_like
        Tank pressure p_i [Pa], absolute.
    tank_volume : float
        Tank volume V [m^3].
    tank_temperature : float
        Tank air temperature T_a [K] (Eq. 27).
    window : float, optional
        Width of the sliding regression window [s], default 60 s.

    Returns
    -------
    pressure : numpy.ndarray
        Smoothed tank pressure at t_i [Pa], absolute; NaN within ``window/2`` of either end.
    mass_flow : numpy.ndarray
        q_i = V / (R T_a) dp/dt at t_i [kg/s]; NaN within ``window/2`` of either end.

    Notes
    -----
    Eq. 28 is the forward difference q_i = V (p_{i+1} - p_i) / (R T_a (t_{i+1} - t_i)). On a
    real record it amplifies the pressure noise: with white noise of standard deviation
    sigma_p its error has standard deviation sqrt(2) sigma_p / dt. For a 0.7 m^3 tank filled at
    about 1 kPa/s, sampled at 1 Hz by a transducer with 0.1 % of a 1.6 MPa full scale
    (sigma_p = 1.6 kPa), that is 2.3 kPa/s, twice the signal. Here dp/dt is instead the slope
    of a least-squares line over a centred window of N samples (:func:`local_linear_regression`),
    whose error has standard deviation sigma_p sqrt(12 / (N (N^2 - 1))) / dt: 12 Pa/s (1.2 %)
    for a 60 s window at 1 Hz, and no curvature bias. The window trades noise (N^-1.5) for
    resolution in delivery pressure (the tank rises window * dp/dt across one window); the
    compressor must be in steady operation across it (paper Section 2.4.1).
    """
    volume = _positive("tank_volume", tank_volume, "m^3")
    temperature = _positive("tank_temperature", tank_temperature, "K")
    pressure, rate = local_linear_regression(time, tank_pressure, window)
    return pressure, rate * volume / (GAS_CONSTANT * temperature)


def inlet_volume_flow(mass_flow, inlet_density):
    """Volume flow rate at compressor inlet conditions q_V1, paper Eq. 29 [m^3/s].

    Parameters
    ----------
    mass_flow : float or array_like
        Delivered mass flow q_i [kg/s].
    inlet_density : float
        Air density at the compressor inlet rho_1 [kg/m^3].

    Returns
    -------
    float or numpy.ndarray
        q_V1,i = q_i / rho_1 [m^3/s].

    Notes
    -----
    The paper's Eq. 29 is typeset with rho_i (the tank density) but its text defines rho_1,
    the density at the compressor inlet; ISO 1217 refers the volume flow to inlet conditions,
    so rho_1 is used. Dividing by the tank density would give the flow at delivery pressure,
    several times smaller.
    """
    rho1 = _positive("inlet_density", inlet_density, "kg/m^3")
    return _scalar(np.asarray(mass_flow, dtype=float) / rho1)


def specific_power(electric_power, inlet_volume_flow):
    """Specific power requirement P_spec, paper Eq. 25 (ISO 1217) [J/m^3].

    Parameters
    ----------
    electric_power : float or array_like
        Electric power absorbed by the compressor unit P_real [W].
    inlet_volume_flow : float or array_like
        Volume flow rate at inlet conditions q_V1 [m^3/s], > 0.

    Returns
    -------
    float or numpy.ndarray
        P_spec = P_real / q_V1 [J/m^3] (power per unit inlet flow = energy per inlet volume).
    """
    return _scalar(np.asarray(electric_power, dtype=float)
                   / np.asarray(inlet_volume_flow, dtype=float))


def specific_energy(specific_power, inlet_density):
    """Electrical energy per unit of compressed air mass e_m, paper Eq. 30 [J/kg].

    Parameters
    ----------
    specific_power : float or array_like
        P_spec [J/m^3] at inlet conditions.
    inlet_density : float
        rho_1 [kg/m^3].

    Returns
    -------
    float or numpy.ndarray
        e_m = P_spec / rho_1 [J/kg].

    Examples
    --------
    The paper's tables use e_m = 405.1 kJ/kg; at rho_1 = 1.2041 kg/m^3 that is
    P_spec = 4.878e5 J/m^3:

    >>> round(specific_energy(4.878e5, inlet_density(101325.0, 293.15)) / 1e3, 1)
    405.1
    """
    rho1 = _positive("inlet_density", inlet_density, "kg/m^3")
    return _scalar(np.asarray(specific_power, dtype=float) / rho1)


@dataclass(frozen=True)
class TankFillingAnalysis:
    """Per-sample estimates of paper Eq. 25-29 from a tank-filling record.

    Every array has one entry per sample whose regression window is complete, in time order.

    Attributes
    ----------
    time : numpy.ndarray
        t_i [s].
    delivery_pressure : numpy.ndarray
        Smoothed tank (delivery) pressure p_i [Pa], absolute.
    mass_flow : numpy.ndarray
        Delivered mass flow q_i [kg/s] (Eq. 28).
    inlet_volume_flow : numpy.ndarray
        q_V1,i [m^3/s] (Eq. 29).
    electric_power : numpy.ndarray
        Smoothed P_real,i [W].
    specific_power : numpy.ndarray
        P_spec,i = P_real,i / q_V1,i [J/m^3] (Eq. 25).
    inlet_pressure : float
        p_1 [Pa], absolute.
    inlet_temperature : float
        T_1 [K].
    window : float
        Regression window [s].
    """

    time: np.ndarray
    delivery_pressure: np.ndarray
    mass_flow: np.ndarray
    inlet_volume_flow: np.ndarray
    electric_power: np.ndarray
    specific_power: np.ndarray
    inlet_pressure: float
    inlet_temperature: float
    window: float

    @property
    def inlet_density(self):
        """rho_1 = p_1 / (R T_1) [kg/m^3]."""
        return inlet_density(self.inlet_pressure, self.inlet_temperature)


def analyse_tank_filling(time, tank_pressure, electric_power, tank_volume, *,
                         inlet_pressure=STANDARD_AMBIENT_PRESSURE,
                         inlet_temperature=STANDARD_AMBIENT_TEMPERATURE,
                         tank_temperature=None, window=DEFAULT_WINDOW):
    """Estimate q_V1 and P_spec at every sample of a tank-filling record (Eq. 25-29).

    Parameters
    ----------
    time : array_like
        Sample times [s], strictly increasing.
    tank_pressure : array_like
        Tank (delivery) pressure [Pa], absolute.
    electric_power : array_like
        Electric power of the compressor unit P_real [W].
    tank_volume : float
        Tank volume V [m^3].
    inlet_pressure : float, optional
        Compressor inlet pressure p_1 [Pa], absolute; default 101325 Pa.
    inlet_temperature : float, optional
        Compressor inlet temperature T_1 [K]; default 293.15 K.
    tank_temperature : float, optional
        Tank air temperature T_a [K] (Eq. 27); default ``inlet_temperature``.
    window : float, optional
        Sliding regression window [s] for dp/dt and for smoothing p and P_real; default 60 s.

    Returns
    -------
    TankFillingAnalysis

    Raises
    ------
    DomainError
        If the record is shorter than two windows, or the tank pressure is not rising (the
        compressor was not delivering: a tank-filling record must hold the filling only).

    Notes
    -----
    p and P_real are smoothed with the same window as dp/dt, so that the three estimates refer
    to the same instants and the delivery pressure (the abscissa of the curve) is not noisy.
    The compressor is assumed in steady operation at each delivery pressure (Section 2.4.1).
    """
    t = np.asarray(time, dtype=float)
    window = _positive("window", window, "s")
    if t.size < 3 or t[-1] - t[0] < 2.0 * window:
        span = float(t[-1] - t[0]) if t.size else 0.0
        raise DomainError("window", window, f"<= half the record duration ({span:g} s): "
                                            f"shorten the window or record longer")
    rho1 = inlet_density(inlet_pressure, inlet_temperature)
    t_tank = inlet_temperature if tank_temperature is None else tank_temperature
    pressure, flow = tank_mass_flow(t, tank_pressure, tank_volume, t_tank, window)
    power, _ = local_linear_regression(t, electric_power, window)
    keep = np.isfinite(flow)
    if not np.any(keep):
        raise DomainError("window", window, "holding at least 3 samples")
    if np.any(flow[keep] <= 0.0):
        first = float(t[keep][np.argmax(flow[keep] <= 0.0)])
        raise DomainError("tank_pressure", f"not rising around t = {first:g} s",
                          "rising throughout: keep only the filling phase of the record")
    q_v1 = inlet_volume_flow(flow[keep], rho1)
    return TankFillingAnalysis(
        time=t[keep], delivery_pressure=pressure[keep], mass_flow=flow[keep],
        inlet_volume_flow=q_v1, electric_power=power[keep],
        specific_power=specific_power(power[keep], q_v1), inlet_pressure=float(inlet_pressure),
        inlet_temperature=float(inlet_temperature), window=window)


@dataclass(frozen=True)
class SpecificPowerCurve:
    """Specific power requirement P_spec(p) of a compressor unit [J/m^3], and e_m(p) [J/kg].

    Build it with :meth:`constant` (a declared P_spec, valid at any delivery pressure) or
    :meth:`fit` (a tank-filling analysis, valid inside the measured pressure range only).

    Attributes
    ----------
    inlet_pressure : float
        p_1 [Pa], absolute.
    inlet_temperature : float
        T_1 [K].
    pressure_range : tuple of float or None
        (p_min, p_max) [Pa], absolute, of the measured range; None for a constant curve.
    constant_value : float or None
        P_spec [J/m^3] of a constant curve.
    flow_coefficients, power_coefficients : tuple of float
        Polynomial coefficients (numpy.polynomial order, lowest first) of q_V1 [m^3/s] and
        P_real [W] in the scaled pressure z = (2 p - p_min - p_max) / (p_max - p_min) [-].
    residual_rms, residual_max : float
        RMS and largest |P_spec,i / P_spec(p_i) - 1| over the analysed samples [-]
        (0 for a constant curve).
    analysis : TankFillingAnalysis or None
        The points the curve was fitted to.
    source : str
        Where the curve comes from (a file name, or ``"constant"``), for messages.
    """

    inlet_pressure: float
    inlet_temperature: float
    pressure_range: tuple[float, float] | None = None
    constant_value: float | None = None
    flow_coefficients: tuple[float, ...] = ()
    power_coefficients: tuple[float, ...] = ()
    residual_rms: float = 0.0
    residual_max: float = 0.0
    analysis: TankFillingAnalysis | None = field(default=None, repr=False, compare=False)
    source: str = "constant"

    @classmethod
    def constant(cls, specific_power, *, inlet_pressure=STANDARD_AMBIENT_PRESSURE,
                 inlet_temperature=STANDARD_AMBIENT_TEMPERATURE, source="constant"):
        """A constant P_spec [J/m^3] (a nameplate or ISO 1217 test value), any pressure."""
        value = _positive("specific_power", specific_power, "J/m^3")
        inlet_density(inlet_pressure, inlet_temperature)  # validates both
        return cls(inlet_pressure=float(inlet_pressure),
                   inlet_temperature=float(inlet_temperature), constant_value=value,
                   source=source)

    @classmethod
    def fit(cls, analysis, *, degree=DEFAULT_DEGREE, source="tank filling"):
        """Fit P_spec(p) to a :class:`TankFillingAnalysis` by polynomial least squares.

        Parameters
        ----------
        analysis : TankFillingAnalysis
            From :func:`analyse_tank_filling` with the same inlet conditions.
        degree : int, optional
            Degree of the polynomials in p, 1 to 4; default 2.
        source : str, optional
            Name of the record, quoted in the extrapolation error.

        Notes
        -----
        q_V1(p) and P_real(p) are each fitted by a polynomial of ``degree`` in p (scaled to
        [-1, 1]) and P_spec(p) = P_real(p) / q_V1(p). Fitting the two smooth, nearly linear
        laws separately keeps the fit linear in the noisy data; averaging the ratio of noisy
        samples instead would be biased upwards by the relative variance of q_V1.
        """
        if not isinstance(degree, int) or isinstance(degree, bool) or not 1 <= degree <= 4:
            raise DomainError("degree", degree, "an integer in [1, 4]")
        p = analysis.delivery_pressure
        if p.size < 2 * (degree + 1):
            raise DomainError("analysis", f"{p.size} points",
                              f"at least {2 * (degree + 1)} points for degree {degree}")
        p_min, p_max = float(np.min(p)), float(np.max(p))
        if not p_max > p_min:
            raise DomainError("delivery_pressure", p_min, "spanning a range of pressures")
        z = (2.0 * p - p_min - p_max) / (p_max - p_min)
        flow = np.polynomial.polynomial.polyfit(z, analysis.inlet_volume_flow, degree)
        power = np.polynomial.polynomial.polyfit(z, analysis.electric_power, degree)
        curve = cls(inlet_pressure=analysis.inlet_pressure,
                    inlet_temperature=analysis.inlet_temperature, pressure_range=(p_min, p_max),
                    flow_coefficients=tuple(float(c) for c in flow),
                    power_coefficients=tuple(float(c) for c in power),
                    analysis=analysis, source=source)
        fitted = curve.specific_power(p)
        if np.any(~np.isfinite(fitted)) or np.any(fitted <= 0.0):
            raise DomainError("degree", degree, "a degree whose fit stays positive over the "
                                                "measured range (try a lower one)")
        relative = analysis.specific_power / fitted - 1.0
        object.__setattr__(curve, "residual_rms", float(np.sqrt(np.mean(relative ** 2))))
        object.__setattr__(curve, "residual_max", float(np.max(np.abs(relative))))
        return curve

    @property
    def inlet_density(self):
        """rho_1 = p_1 / (R T_1) [kg/m^3]."""
        return inlet_density(self.inlet_pressure, self.inlet_temperature)

    @property
    def is_constant(self):
        """True for a constant P_spec [-]."""
        return self.constant_value is not None

    def _scaled(self, delivery_pressure):
        p = np.asarray(delivery_pressure, dtype=float)
        p_min, p_max = self.pressure_range
        tolerance = 1e-9 * p_max
        outside = ~((p >= p_min - tolerance) & (p <= p_max + tolerance))
        if np.any(outside):
            bad = float(np.ravel(p)[np.argmax(np.ravel(outside))])
            raise DomainError("delivery_pressure", bad,
                              f"in [{p_min:.6g}, {p_max:.6g}] Pa (absolute), the pressure range "
                              f"measured by {self.source}; the curve is not extrapolated")
        return (2.0 * p - p_min - p_max) / (p_max - p_min)

    def inlet_volume_flow(self, delivery_pressure):
        """Fitted free air delivery q_V1(p) [m^3/s] at delivery pressure [Pa abs]."""
        if self.is_constant:
            raise DomainError("curve", "constant", "a tank-filling fit to give q_V1(p)")
        z = self._scaled(delivery_pressure)
        return _scalar(np.polynomial.polynomial.polyval(z, self.flow_coefficients))

    def electric_power(self, delivery_pressure):
        """Fitted electric power P_real(p) [W] at delivery pressure [Pa abs]."""
        if self.is_constant:
            raise DomainError("curve", "constant", "a tank-filling fit to give P_real(p)")
        z = self._scaled(delivery_pressure)
        return _scalar(np.polynomial.polynomial.polyval(z, self.power_coefficients))

    def specific_power(self, delivery_pressure):
        """Specific power requirement P_spec at a delivery pressure (Eq. 25) [J/m^3].

        Parameters
        ----------
        delivery_pressure : float or array_like
            Compressor delivery pressure [Pa], absolute.

        Returns
        -------
        float or numpy.ndarray
            P_spec [J/m^3] at inlet conditions.

        Raises
        ------
        DomainError
            For a fitted curve, if a pressure is outside the measured range (no extrapolation).
        """
        if self.is_constant:
            p = np.asarray(delivery_pressure, dtype=float)
            return _scalar(np.full(p.shape, self.constant_value))
        z = self._scaled(delivery_pressure)
        power = np.polynomial.polynomial.polyval(z, self.power_coefficients)
        flow = np.polynomial.polynomial.polyval(z, self.flow_coefficients)
        return _scalar(power / flow)

    def specific_energy(self, delivery_pressure):
        """Electrical energy per unit of air mass e_m = P_spec / rho_1 (Eq. 30) [J/kg].

        Parameters
        ----------
        delivery_pressure : float or array_like
            Compressor delivery pressure [Pa], absolute.

        Returns
        -------
        float or numpy.ndarray
            e_m [J/kg].
        """
        return _scalar(np.asarray(self.specific_power(delivery_pressure))
                       / self.inlet_density)


@dataclass(frozen=True, kw_only=True)
class SyntheticCompressor:
    """A documented compressor law, to generate tank-filling records with a known P_spec(p).

    Free air delivery and electric power are linear in the delivery pressure p (absolute):

        q_V1(p) = flow_at_reference + flow_slope (p - reference_pressure)   [m^3/s]
        P(p)    = power_at_reference + power_slope (p - reference_pressure) [W]

    so P_spec(p) = P(p) / q_V1(p). The defaults describe a 4 kW class piston compressor
    (420 L/min free air at 8 bar abs, losing 12 L/min and drawing 160 W more per bar) whose
    e_m at 8e5 Pa abs is 405.2 kJ/kg, the value behind the paper's tables.

    Attributes
    ----------
    reference_pressure : float
        p_ref [Pa], absolute.
    flow_at_reference : float
        q_V1(p_ref) [m^3/s].
    flow_slope : float
        dq_V1/dp [m^3/(s Pa)], <= 0.
    power_at_reference : float
        P(p_ref) [W].
    power_slope : float
        dP/dp [W/Pa].
    inlet_pressure : float
        p_1 [Pa], absolute.
    inlet_temperature : float
        T_1 [K]; also the tank air temperature (Eq. 27 holds exactly).
    """

    reference_pressure: float = 8.0e5
    flow_at_reference: float = 7.0e-3
    flow_slope: float = -2.0e-9
    power_at_reference: float = 3415.0
    power_slope: float = 1.6e-3
    inlet_pressure: float = STANDARD_AMBIENT_PRESSURE
    inlet_temperature: float = STANDARD_AMBIENT_TEMPERATURE

    def __post_init__(self):
        for name in ("reference_pressure", "flow_at_reference", "power_at_reference",
                     "inlet_pressure", "inlet_temperature"):
            unit = {"reference_pressure": "Pa", "inlet_pressure": "Pa", "power_at_reference": "W",
                    "flow_at_reference": "m^3/s", "inlet_temperature": "K"}[name]
            _positive(name, getattr(self, name), unit)
        if not (math.isfinite(self.flow_slope) and self.flow_slope <= 0.0):
            raise DomainError("flow_slope", self.flow_slope, "<= 0 m^3/(s Pa)")
        if not math.isfinite(self.power_slope):
            raise DomainError("power_slope", self.power_slope, "a finite number W/Pa")

    def describe(self):
        """One line stating the law and its parameters, for record headers [-]."""
        return (f"q_V1(p) = {self.flow_at_reference:g} + ({self.flow_slope:g}) (p - "
                f"{self.reference_pressure:g}) m^3/s; P(p) = {self.power_at_reference:g} + "
                f"({self.power_slope:g}) (p - {self.reference_pressure:g}) W; p absolute in Pa; "
                f"inlet {self.inlet_pressure:g} Pa, {self.inlet_temperature:g} K")

    def inlet_volume_flow(self, delivery_pressure):
        """Free air delivery q_V1(p) [m^3/s] at delivery pressure [Pa abs]."""
        p = np.asarray(delivery_pressure, dtype=float)
        return _scalar(self.flow_at_reference
                       + self.flow_slope * (p - self.reference_pressure))

    def electric_power(self, delivery_pressure):
        """Electric power P(p) [W] at delivery pressure [Pa abs]."""
        p = np.asarray(delivery_pressure, dtype=float)
        return _scalar(self.power_at_reference
                       + self.power_slope * (p - self.reference_pressure))

    def specific_power(self, delivery_pressure):
        """The law's P_spec(p) = P(p) / q_V1(p) [J/m^3]."""
        return _scalar(np.asarray(self.electric_power(delivery_pressure))
                       / self.inlet_volume_flow(delivery_pressure))

    def specific_energy(self, delivery_pressure):
        """The law's e_m(p) = P_spec(p) / rho_1 [J/kg]."""
        rho1 = inlet_density(self.inlet_pressure, self.inlet_temperature)
        return _scalar(np.asarray(self.specific_power(delivery_pressure)) / rho1)

    def tank_pressure(self, time, tank_volume, initial_pressure):
        """Exact tank pressure p(t) [Pa abs] of an isothermal filling from ``initial_pressure``.

        dp/dt = (R T_1 / V) rho_1 q_V1(p), linear in p, so with q_V1 = a - b p:
        p(t) = a/b - (a/b - p_0) exp(-k b t), k = R T_1 rho_1 / V (or p_0 + k a t if b = 0).
        """
        t = np.asarray(time, dtype=float)
        volume = _positive("tank_volume", tank_volume, "m^3")
        rho1 = inlet_density(self.inlet_pressure, self.inlet_temperature)
        k = GAS_CONSTANT * self.inlet_temperature * rho1 / volume
        b = -self.flow_slope
        a = self.flow_at_reference + b * self.reference_pressure
        if b == 0.0:
            return initial_pressure + k * a * t
        p_inf = a / b
        return p_inf - (p_inf - initial_pressure) * np.exp(-k * b * t)

    def filling_time(self, tank_volume, initial_pressure, final_pressure):
        """Time [s] for the tank to rise from ``initial_pressure`` to ``final_pressure`` [Pa abs].

        The inverse of :meth:`tank_pressure`: t = ln((p_inf - p_0) / (p_inf - p_f)) / (k b).
        """
        volume = _positive("tank_volume", tank_volume, "m^3")
        rho1 = inlet_density(self.inlet_pressure, self.inlet_temperature)
        k = GAS_CONSTANT * self.inlet_temperature * rho1 / volume
        b = -self.flow_slope
        a = self.flow_at_reference + b * self.reference_pressure
        if b == 0.0:
            return (final_pressure - initial_pressure) / (k * a)
        p_inf = a / b
        return math.log((p_inf - initial_pressure) / (p_inf - final_pressure)) / (k * b)

    def tank_filling_record(self, *, tank_volume=0.7, initial_pressure=2.01325e5,
                            final_pressure=1.1e6, sample_period=1.0,
                            pressure_full_scale=1.6e6, pressure_noise=1e-3, power_noise=1e-2,
                            seed=1217):
        """A sampled tank filling with Gaussian measurement noise.

        Parameters
        ----------
        tank_volume : float, optional
            V [m^3]; default 0.7 m^3 (the paper's tank).
        initial_pressure, final_pressure : float, optional
            Start and end tank pressure [Pa], absolute; default 1 bar(g) to 1.1 MPa.
        sample_period : float, optional
            [s]; default 1 s.
        pressure_full_scale : float, optional
            Pressure transducer full scale [Pa]; default 1.6 MPa.
        pressure_noise : float, optional
            Pressure noise standard deviation as a fraction of full scale [-]; default 0.1 %.
        power_noise : float, optional
            Power noise standard deviation as a fraction of the reading [-]; default 1 %.
        seed : int, optional
            Seed of the noise generator.

        Returns
        -------
        dict of numpy.ndarray
            ``time`` [s], ``tank_pressure`` [Pa abs], ``electric_power`` [W]: the noisy record;
            ``true_pressure`` [Pa abs] and ``true_power`` [W] without noise.

        Notes
        -----
        The record runs from t = 0 to the last sample before ``final_pressure`` is reached.
        """
        if not final_pressure > initial_pressure:
            raise DomainError("final_pressure", final_pressure,
                              f"> initial_pressure ({initial_pressure:g} Pa)")
        q_end = self.inlet_volume_flow(final_pressure)
        if not q_end > 0.0:
            raise DomainError("final_pressure", final_pressure,
                              "below the pressure at which the free air delivery vanishes")
        period = _positive("sample_period", sample_period, "s")
        duration = self.filling_time(tank_volume, initial_pressure, final_pressure)
        time = np.arange(0.0, duration + 1e-9, period)
        true_pressure = self.tank_pressure(time, tank_volume, initial_pressure)
        true_power = self.electric_power(true_pressure)
        rng = np.random.default_rng(seed)
        pressure = true_pressure + rng.normal(0.0, pressure_noise * pressure_full_scale,
                                              time.size)
        power = true_power * (1.0 + rng.normal(0.0, power_noise, time.size))
        return {"time": time, "tank_pressure": pressure, "electric_power": power,
                "true_pressure": true_pressure, "true_power": true_power}
