"""Calibration of one actuation unit's unknown parameters against a measured record.

The unknowns a datasheet does not give (friction, dead volumes, throttle settings, ...) are
fitted by least squares (``scipy.optimize.least_squares``, trust-region reflective) of the
sample-by-sample Table 1 errors of :func:`pneumo_twin.models.record_replay.residuals`
(x in % of the stroke, p_c,alpha and p_c,beta in % of their measured range), within bounds
taken from each parameter's range in :mod:`pneumo_twin.models.parameters`.

Offers
------
FITTABLE, DEFAULT_FIT
    The parameters that can be fitted (short name -> key path in the unit) and the default set.
FitParameter
    One of them: key path, scale (log or linear), unit, bounds.
fit_parameters
    The ``FitParameter`` list for names and a unit.
unit_value, with_unit_value
    Read / set a parameter of an ``ActuationUnit`` by key path.
parameter_statistics
    Uncertainties and correlations from the Jacobian at the optimum.
identifiability_flags
    Which fitted parameters the data do not identify, and why.
supply_noise_sensitivity
    The scatter of a fit caused by the errors of the record's drive (p_s, switch times).
ParameterStatistics
    Their values.
calibrate_unit
    The fit on one record.
Calibration
    Its result.

Uncertainty
-----------
At the optimum z* (the fitted variables: ln of positive parameters, an offset over a
reference scale for the others) with Jacobian J and residuals r (n values, p parameters),
``cov(z) = (J^T J)^-1 [sum_c J_c^T Omega_c J_c] (J^T J)^-1``, the Newey-West sandwich: per
channel c (x, p_c,alpha, p_c,beta), Omega_c holds the autocovariance of its residuals up to the
lag where Geyer's initial positive sequence stops, with Bartlett weights. Model error and the
noise of the recorded p_s (which drives the model) make neighbouring residuals alike, so only a
fraction of the samples are independent; ``s^2 (J^T J)^-1`` (white residuals) would give an
uncertainty several times too small. ``autocorrelation_time`` reports the residuals' mean
integrated autocorrelation time tau (samples) as a summary. The recorded p_s drives the model,
and the switch times are known to within a sample interval: input errors the residuals do not
show. :func:`supply_noise_sensitivity` estimates the scatter they cause, added in quadrature.

A parameter is **not identified** when its relative standard uncertainty exceeds
``MAX_RELATIVE_UNCERTAINTY`` or its correlation with another fitted parameter exceeds
``MAX_CORRELATION`` in magnitude, and **at bound** when the fit stopped on a bound (the
uncertainty there is meaningless).
"""

from __future__ import annotations

import dataclasses
import math
import time as clock
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import Ambient
from pneumo_twin.models.record_replay import (modelling_errors, replay_record, residuals,
                                              with_heat_exchange)

__all__ = ["FITTABLE", "DEFAULT_FIT", "FitParameter", "fit_parameters", "unit_value",
           "with_unit_value", "parameter_statistics", "ParameterStatistics", "calibrate_unit",
           "identifiability_flags", "integrated_autocorrelation_time", "supply_noise_level",
           "supply_noise_sensitivity",
           "Calibration", "MAX_RELATIVE_UNCERTAINTY", "MAX_CORRELATION", "LOG_WINDOW"]

MAX_RELATIVE_UNCERTAINTY = 0.25
"""Largest relative standard uncertainty of an identified parameter [-]."""

MAX_CORRELATION = 0.95
"""Largest |correlation| of an identified parameter with another fitted one [-]."""

LOG_WINDOW = 100.0
"""A positive parameter without an upper bound is searched within [v0 / w, v0 w] [-]."""

DIFF_STEP = 1e-2
"""Finite-difference step in the fitted variables [-] (1 % of a positive parameter)."""


def _drive_force(unit, supply_pressure, ambient):
    return (supply_pressure - ambient.pressure) * unit.cylinder.area_alpha


# short name -> (key path in ActuationUnit, scale, fallback upper bound(unit, p_s, ambient))
FITTABLE = {
    "coulomb_friction": ("load.coulomb_friction", "linear", _drive_force),
    "viscous_friction": ("load.viscous_friction", "linear",
                         lambda unit, p, amb: _drive_force(unit, p, amb) / 0.1),
    "dead_volume_alpha": ("cylinder.dead_volume_alpha", "log", None),
    "dead_volume_beta": ("cylinder.dead_volume_beta", "log", None),
    "orifice_alpha": ("throttle_alpha.orifice.sonic_conductance", "log", None),
    "orifice_beta": ("throttle_beta.orifice.sonic_conductance", "log", None),
    "moving_mass": ("load.moving_mass", "log", None),
    "valve_conductance": ("directional_valve.sonic_conductance", "log", None),
    "valve_critical_ratio": ("directional_valve.critical_pressure_ratio", "linear", None),
    "cracking_pressure_alpha": ("throttle_alpha.check_valve.cracking_pressure", "linear",
                                lambda unit, p, amb: 0.5 * (p - amb.pressure)),
    "cracking_pressure_beta": ("throttle_beta.check_valve.cracking_pressure", "linear",
                               lambda unit, p, amb: 0.5 * (p - amb.pressure)),
}
"""Fittable parameters: short name -> (key path, scale, fallback upper bound). The fallback
upper bound of Coulomb friction is the drive force (p_s - p_a) A_alpha (beyond it the piston
never moves), of viscous friction that force over 0.1 m/s, of a cracking pressure half of
p_s - p_a."""

DEFAULT_FIT = ("coulomb_friction", "viscous_friction", "dead_volume_alpha", "dead_volume_beta",
               "orifice_alpha", "orifice_beta")
"""Fitted unless ``--fit`` says otherwise."""


def unit_value(unit, path):
    """The value at dotted ``path`` of ``unit`` (e.g. ``"load.moving_mass"``)."""
    owner = unit
    for part in path.split("."):
        owner = getattr(owner, part)
    return owner


def with_unit_value(unit, path, value):
    """A copy of ``unit`` with the value at dotted ``path`` replaced (validated)."""
    head, _, rest = path.partition(".")
    if not rest:
        return dataclasses.replace(unit, **{head: value})
    return dataclasses.replace(unit, **{head: with_unit_value(getattr(unit, head), rest, value)})


def _field_meta(unit, path):
    parts = path.split(".")
    owner = unit
    for part in parts[:-1]:
        owner = getattr(owner, part)
    return {f.name: f for f in dataclasses.fields(owner)}[parts[-1]].metadata


@dataclass(frozen=True)
class FitParameter:
    """One fitted parameter.

    Attributes
    ----------
    name : str
        Short name (a key of ``FITTABLE``).
    path : str
        Key path in the unit, e.g. ``"load.coulomb_friction"`` (and in the plant YAML under
        the unit).
    unit : str
        SI unit of the value.
    scale : str
        ``"log"``: the fitted variable is ln(v / v0); ``"linear"``: (v - v0) / reference.
    start : float
        v0 [unit].
    lower, upper : float
        Bounds of the value [unit].
    reference : float
        Scale of a linear parameter [unit] (1 for log).
    """

    name: str
    path: str
    unit: str
    scale: str
    start: float
    lower: float
    upper: float
    reference: float

    def value(self, z):
        """The parameter value for the fitted variable ``z`` [unit]."""
        if self.scale == "log":
            return self.start * math.exp(z)
        return self.start + self.reference * z

    def variable(self, value):
        """The fitted variable for ``value`` [-]."""
        if self.scale == "log":
            return math.log(value / self.start)
        return (value - self.start) / self.reference

    def sigma(self, value, sigma_z):
        """Standard uncertainty of the value [unit] from that of the variable."""
        return abs(value) * sigma_z if self.scale == "log" else self.reference * sigma_z


def fit_parameters(names, unit, supply_pressure, ambient=None):
    """``FitParameter`` for each name, start from ``unit``, bounds from the parameter ranges.

    Parameters
    ----------
    names : sequence of str
        Keys of ``FITTABLE``.
    unit : ActuationUnit
        The starting values (orifice conductances resolved).
    supply_pressure : float
        A typical p_s, absolute [Pa] (for the fallback bounds).
    ambient : Ambient, optional

    Raises
    ------
    DomainError
        An unknown name, a repeated one, or a start value outside its range.
    """
    ambient = ambient if ambient is not None else Ambient()
    result = []
    for name in names:
        if name not in FITTABLE:
            raise DomainError("fit", name, "one of " + ", ".join(FITTABLE))
        if any(p.name == name for p in result):
            raise DomainError("fit", name, "named once")
        path, scale, ceiling = FITTABLE[name]
        meta = _field_meta(unit, path)
        bounds, si_unit = meta["bounds"], meta["unit"]
        start = unit_value(unit, path)
        if start is None:
            raise DomainError(path, None, "set (resolve the velocity target first)")
        low = next((b for b in (bounds["gt"], bounds["ge"]) if b is not None), -math.inf)
        high = next((b for b in (bounds["lt"], bounds["le"]) if b is not None), math.inf)
        open_low, open_high = bounds["gt"] is not None, bounds["lt"] is not None
        if scale == "log":
            lower = max(start / LOG_WINDOW, low)
            upper = min(start * LOG_WINDOW, high)
            reference = 1.0
        else:
            if not math.isfinite(high):
                high = ceiling(unit, supply_pressure, ambient)
            span = high - low
            lower = low + (1e-3 * span if open_low else 0.0)
            upper = high - (1e-3 * span if open_high else 0.0)
            reference = max(abs(start), 0.01 * span)
        if not lower <= start <= upper:
            raise DomainError(path, start, f"in [{lower:g}, {upper:g}] {si_unit} to be fitted")
        result.append(FitParameter(name, path, si_unit, scale, float(start), float(lower),
                                   float(upper), float(reference)))
    return result


def _unit_for(unit, parameters, z):
    for parameter, value in zip(parameters, z):
        unit = with_unit_value(unit, parameter.path, parameter.value(float(value)))
    return unit


def _residual_vector(unit, record, ambient, heat, stroke, options):
    replay = replay_record(unit, record, ambient, heat=heat, **options)
    return residuals(record, replay, stroke).ravel()


def _pool_residuals(arguments):
    return _residual_vector(*arguments)


def _autocorrelation(x):
    """Autocorrelation rho_k of a series, k = 0 .. n - 1 [-] (FFT, biased estimator)."""
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    n = x.size
    variance = float(x @ x)
    if n < 4 or variance == 0.0:
        return np.array([1.0])
    spectrum = np.fft.rfft(x, 2 * n)
    return np.fft.irfft(spectrum * np.conj(spectrum))[:n] / variance


def _positive_sequence_lag(rho):
    """Geyer's initial positive sequence: the last lag before the first pair of
    autocorrelations that add up to <= 0."""
    for k in range(1, rho.size - 1, 2):
        if rho[k] + rho[k + 1] <= 0.0:
            return k - 1
    return rho.size - 1


def integrated_autocorrelation_time(series):
    """Integrated autocorrelation time tau = 1 + 2 sum rho_k of a series [samples].

    Geyer's initial positive sequence: the sum stops at the first pair of lags whose
    autocorrelations add up to <= 0; 1 for white noise.
    """
    rho = _autocorrelation(series)
    lag = _positive_sequence_lag(rho)
    return float(1.0 + 2.0 * np.sum(rho[1:lag + 1]))


@dataclass(frozen=True)
class ParameterStatistics:
    """What the Jacobian at the optimum says about the fitted variables.

    Attributes
    ----------
    covariance : ndarray, shape (p, p)
        cov(z), the Newey-West sandwich (module docstring) [-].
    sigma : ndarray
        Standard uncertainty of each variable [-] (inf for a variable the data do not see).
    correlation : ndarray, shape (p, p)
        Correlation matrix [-].
    residual_variance : float
        s^2 [%^2].
    autocorrelation_time : float
        tau [samples].
    supply_noise_sigma : ndarray or None
        The part of ``sigma`` due to the noise of the recorded p_s that drives the model
        (:func:`supply_noise_sensitivity`), once :func:`calibrate_unit` has added it [-].
    """

    covariance: np.ndarray
    sigma: np.ndarray
    correlation: np.ndarray
    residual_variance: float
    autocorrelation_time: float
    supply_noise_sigma: np.ndarray | None = None


def parameter_statistics(jacobian, residual, channels=1, time_series=True):
    """Uncertainties and correlations of least-squares variables (module docstring).

    Parameters
    ----------
    jacobian : ndarray, shape (n, p)
        d residual / d variable at the optimum.
    residual : ndarray, shape (n,)
        Residuals at the optimum.
    channels : int
        The residual vector is this many equal-length time series one after the other; tau is
        their mean weighted by their sums of squares.
    time_series : bool
        False for residuals in no particular order (table cells): ``s^2 (J^T J)^-1``, no
        autocorrelation.

    Returns
    -------
    ParameterStatistics
    """
    jacobian = np.asarray(jacobian, dtype=float)
    residual = np.asarray(residual, dtype=float)
    n, p = jacobian.shape
    variance = float(residual @ residual) / max(n - p, 1)
    parts = np.split(residual, channels)
    blocks = np.split(jacobian, channels)
    weights = np.array([float(part @ part) for part in parts])
    taus = np.array([integrated_autocorrelation_time(part) if time_series else 1.0
                     for part in parts])
    tau = float(weights @ taus / weights.sum()) if weights.sum() > 0 else 1.0
    tau = max(tau, 1.0)
    information = jacobian.T @ jacobian
    seen = np.diag(information) > 0.0
    covariance = np.full((p, p), np.nan)
    if np.any(seen):
        inner = np.linalg.pinv(information[np.ix_(seen, seen)])
        # Newey-West: sum over channels of J_c^T Omega_c J_c, Omega_c the residuals'
        # autocovariance up to the initial-positive-sequence lag, Bartlett weights.
        middle = np.zeros((int(seen.sum()), int(seen.sum())))
        for part, block in zip(parts, blocks):
            rows = block[:, seen]
            rho = _autocorrelation(part)
            lag = _positive_sequence_lag(rho) if time_series else 0
            gamma = rho * float(part @ part) / max(part.size - p / channels, 1.0)
            middle += gamma[0] * (rows.T @ rows)
            for k in range(1, lag + 1):
                weight = 1.0 - k / (lag + 1.0)
                cross = rows[k:].T @ rows[:-k]
                middle += weight * gamma[k] * (cross + cross.T)
        covariance[np.ix_(seen, seen)] = inner @ middle @ inner
    sigma = np.where(seen, np.sqrt(np.abs(np.diag(covariance))), np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance / np.outer(sigma, sigma)
    correlation[~np.isfinite(correlation)] = np.nan
    np.fill_diagonal(correlation, 1.0)
    return ParameterStatistics(covariance, sigma, correlation, variance, tau)


SUPPLY_NOISE_REPLICAS = 4
"""Replays with fresh input errors (p_s noise, switch times) that estimate the fit's
sensitivity to them [-]."""


def supply_noise_level(supply_pressure):
    """Standard deviation of white noise on a sampled p_s [Pa], from its second differences
    (robust: 1.4826 median |d2| / sqrt(6), which a smooth signal barely moves)."""
    second = np.diff(np.asarray(supply_pressure, dtype=float), 2)
    return float(1.4826 * np.median(np.abs(second)) / math.sqrt(6.0))


def supply_noise_sensitivity(unit, record, ambient, jacobian, residual, stroke, options,
                             executor=None, seed=0):
    """Scatter of the fitted variables due to the errors of the model's inputs [-].

    The recorded p_s and valve switches drive the model, so their errors enter the fit as
    input errors, which the residual statistics do not see: the noise of p_s, and the switch
    times, known only to within the sample interval around each edge (the replay takes its
    middle). The record is replayed ``SUPPLY_NOISE_REPLICAS`` times with fresh noise of the
    level :func:`supply_noise_level` finds added to p_s and every switch moved by an
    independent uniform offset within +- half that interval; each change of the residuals
    moves the optimum by ``-J^+ dr``, and the RMS of those moves is returned. A replica
    repeats the effect of the true input errors (doubling the noise variance repeats its
    bias), so this estimates the bias and the scatter they cause.
    """
    rng = np.random.default_rng(seed)
    level = supply_noise_level(record.supply_pressure)
    tasks = []
    for _ in range(SUPPLY_NOISE_REPLICAS):
        index = np.clip(np.searchsorted(record.time, record.switch_times), 1, len(record) - 1)
        interval = record.time[index] - record.time[index - 1]
        noisy = dataclasses.replace(
            record, supply_pressure=record.supply_pressure + rng.normal(0.0, level, len(record)),
            switch_times=record.switch_times + rng.uniform(-0.5, 0.5, index.size) * interval)
        tasks.append((unit, _Remeasured(noisy, record), ambient, None, stroke, options))
    if executor is not None:
        changes = list(executor.map(_pool_residuals, tasks))
    else:
        changes = [_pool_residuals(task) for task in tasks]
    solve = np.linalg.pinv(jacobian)
    moves = np.array([-(solve @ (vector - residual)) for vector in changes])
    return np.sqrt(np.mean(moves ** 2, axis=0))


_DRIVES = ("supply_pressure", "switch_times")


class _Remeasured:
    """A record whose p_s and switch times (the model's drive) are ``driven``'s and whose
    measurements (the comparison) are ``measured``'s."""

    def __init__(self, driven, measured):
        self._driven, self._measured = driven, measured

    def __getattr__(self, name):
        source = self._driven if name in _DRIVES else self._measured
        return getattr(source, name)

    def __len__(self):
        return len(self._measured)

    def __getstate__(self):
        return (self._driven, self._measured)

    def __setstate__(self, state):
        self._driven, self._measured = state


def identifiability_flags(names, values, sigmas, correlation, at_bound=None):
    """Why each fitted parameter is not identified, ``""`` when it is (module docstring).

    Parameters
    ----------
    names : sequence of str
    values, sigmas : array_like
        Fitted values and standard uncertainties [their units].
    correlation : ndarray, shape (p, p)
    at_bound : sequence of bool, optional
        Whether the fit stopped on a bound of each parameter.

    Returns
    -------
    list of str
        ``"at bound"``, ``"not identified: relative uncertainty ..."``, ``"not identified:
        |r| > 0.95 with ..."``, joined by ``"; "``.
    """
    flags = []
    for i in range(len(names)):
        reasons = ["at bound"] if at_bound is not None and at_bound[i] else []
        relative = sigmas[i] / abs(values[i]) if values[i] != 0 else math.inf
        if not math.isfinite(relative) or relative > MAX_RELATIVE_UNCERTAINTY:
            reasons.append(f"not identified: relative uncertainty {relative:.0%}")
        partners = [names[j] for j in range(len(names))
                    if j != i and abs(correlation[i, j]) > MAX_CORRELATION]
        if partners:
            reasons.append(f"not identified: |r| > {MAX_CORRELATION:g} with "
                           f"{', '.join(partners)}")
        flags.append("; ".join(reasons))
    return flags


@dataclass(frozen=True)
class Calibration:
    """The result of :func:`calibrate_unit`.

    Attributes
    ----------
    parameters : list of FitParameter
    values, sigmas : ndarray
        Fitted values and their standard uncertainties [units of the parameters].
    statistics : ParameterStatistics
    identified : ndarray of bool
    flags : list of str
        Per parameter: ``""`` (identified), or why not (``"not identified: ..."``,
        ``"at bound"``).
    unit : ActuationUnit
        The unit with the fitted values.
    errors_before, errors_after : ModellingErrors
        Table 1 with the starting and the fitted values.
    replay_before, replay_after : Replay
    evaluations : int
        Replays simulated.
    elapsed : float
        Wall-clock time [s].
    cost_before, cost_after : float
        RMS of the residual vector [%].
    """

    parameters: list
    values: np.ndarray
    sigmas: np.ndarray
    statistics: ParameterStatistics = field(repr=False)
    identified: np.ndarray
    flags: list
    unit: object = field(repr=False)
    errors_before: object = field(repr=False)
    errors_after: object = field(repr=False)
    replay_before: object = field(repr=False)
    replay_after: object = field(repr=False)
    evaluations: int
    elapsed: float
    cost_before: float
    cost_after: float


def calibrate_unit(unit, record, names=DEFAULT_FIT, ambient=None, *, heat=None,
                   executor=None, progress=None, relative_tolerance=1e-5, max_evaluations=40,
                   supply_temperature=None):
    """Fit ``names`` of ``unit`` to ``record`` by least squares of the Table 1 errors.

    Parameters
    ----------
    unit : ActuationUnit
        Starting values, orifice conductances resolved.
    record : UnitRecord
    names : sequence of str
        Keys of ``FITTABLE``.
    ambient : Ambient, optional
    heat : str, optional
        Heat exchange of the model (:func:`~pneumo_twin.models.record_replay.with_heat_exchange`);
        the unit's own if None.
    executor : concurrent.futures.Executor, optional
        Evaluates the finite-difference columns of the Jacobian in parallel (a process pool).
    progress : callable, optional
        ``progress(evaluations, rms [%])`` after each replay of the fit.
    relative_tolerance : float
        Integrator tolerance [-].
    max_evaluations : int
        Most residual evaluations of the optimiser (Jacobians not counted) [-].
    supply_temperature : float, optional
        T_s [K]; T_a if omitted.

    Returns
    -------
    Calibration
    """
    started = clock.perf_counter()
    ambient = ambient if ambient is not None else Ambient()
    unit = with_heat_exchange(unit, heat)
    parameters = fit_parameters(names, unit, float(np.median(record.supply_pressure)), ambient)
    stroke = unit.stroke
    options = {"relative_tolerance": relative_tolerance,
               "supply_temperature": supply_temperature}
    count = 0
    last = {}

    def evaluate(z):
        nonlocal count
        count += 1
        vector = _residual_vector(_unit_for(unit, parameters, z), record, ambient, None,
                                  stroke, options)
        last["z"], last["r"] = np.array(z, dtype=float), vector
        if progress is not None:
            progress(count, float(np.sqrt(np.mean(vector ** 2))))
        return vector

    def jacobian(z):
        nonlocal count
        z = np.asarray(z, dtype=float)
        base = last["r"] if "z" in last and np.array_equal(last["z"], z) else evaluate(z)
        lower = np.array([p.variable(p.lower) for p in parameters])
        upper = np.array([p.variable(p.upper) for p in parameters])
        steps = []
        for i in range(z.size):
            step = DIFF_STEP if z[i] + DIFF_STEP <= upper[i] else -DIFF_STEP
            if z[i] + step < lower[i]:
                step = DIFF_STEP
            steps.append(step)
        points = []
        for i, step in enumerate(steps):
            point = z.copy()
            point[i] += step
            points.append(point)
        tasks = [(_unit_for(unit, parameters, point), record, ambient, None, stroke, options)
                 for point in points]
        if executor is not None:
            columns = list(executor.map(_pool_residuals, tasks))
        else:
            columns = [_pool_residuals(task) for task in tasks]
        count += len(points)
        return np.column_stack([(column - base) / step
                                for column, step in zip(columns, steps)])

    z0 = np.zeros(len(parameters))
    lower = np.array([p.variable(p.lower) for p in parameters])
    upper = np.array([p.variable(p.upper) for p in parameters])
    before = replay_record(unit, record, ambient, **options)
    errors_before = modelling_errors(record, before, stroke)
    r0 = residuals(record, before, stroke).ravel()
    last["z"], last["r"] = z0.copy(), r0
    solution = least_squares(evaluate, z0, jac=jacobian, bounds=(lower, upper),
                             method="trf", x_scale=1.0, xtol=1e-4, ftol=1e-4,
                             max_nfev=max_evaluations)
    z = solution.x
    jac = jacobian(z)
    base = _residual_vector(_unit_for(unit, parameters, z), record, ambient, None, stroke,
                            options)
    statistics = parameter_statistics(jac, base, channels=3)
    fitted_unit = _unit_for(unit, parameters, z)
    supply_sigma = supply_noise_sensitivity(fitted_unit, record, ambient, jac, base, stroke,
                                            options, executor)
    count += SUPPLY_NOISE_REPLICAS
    total = np.sqrt(statistics.sigma ** 2 + supply_sigma ** 2)
    statistics = dataclasses.replace(statistics, sigma=total, supply_noise_sigma=supply_sigma)
    after = replay_record(fitted_unit, record, ambient, **options)
    values = np.array([p.value(float(v)) for p, v in zip(parameters, z)])
    sigmas = np.array([p.sigma(v, s) for p, v, s in zip(parameters, values, statistics.sigma)])
    at_bound = [min(z[i] - lower[i], upper[i] - z[i]) <= 1e-3 * (upper[i] - lower[i])
                for i in range(z.size)]
    flags = identifiability_flags([p.name for p in parameters], values, sigmas,
                                  statistics.correlation, at_bound)
    identified = [not flag for flag in flags]
    return Calibration(parameters=parameters, values=values, sigmas=sigmas,
                       statistics=statistics, identified=np.array(identified), flags=flags,
                       unit=fitted_unit, errors_before=errors_before,
                       errors_after=modelling_errors(record, after, stroke),
                       replay_before=before, replay_after=after, evaluations=count,
                       elapsed=clock.perf_counter() - started,
                       cost_before=float(np.sqrt(np.mean(r0 ** 2))),
                       cost_after=float(np.sqrt(np.mean(base ** 2))))
