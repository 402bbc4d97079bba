"""Throttle orifice conductance that achieves a target motion (paper Section 3, regulation).

Offers:

- ``orifice_conductance_for_target``: the sonic conductance of one throttle orifice that gives
  a target maximum velocity, or a target motion time, in the periodic work cycle.
- ``resolve_velocity_targets``: an ``ActuationUnit`` with the work cycle's velocity targets
  turned into orifice conductances.
- ``ThrottleTarget``: the result of one search.
- ``resolve_unit``: ``resolve_velocity_targets`` memoised on the parameters (a unit's name
  aside), the one resolution every caller uses; ``resolve_machine_units``: a machine's units
  resolved at its nominal supply pressure and temperature.

Meter-out regulation: during the forward motion chamber beta exhausts through the orifice of
throttle beta, which therefore sets the forward velocity v_p; the orifice of throttle alpha sets
the backward one. The search is ``scipy.optimize.brentq`` on log C of
``log(achieved / target)``, each evaluation a periodic work cycle
(:func:`pneumo_twin.models.work_cycle.simulate_work_cycle`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from scipy.optimize import brentq

from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.parameters import ActuationUnit, Ambient, Machine
from pneumo_twin.models.work_cycle import CycleResult, simulate_work_cycle
from pneumo_twin.physics.constants import GAS_CONSTANT, ISO6358_REFERENCE_DENSITY

__all__ = ["orifice_conductance_for_target", "resolve_velocity_targets", "resolve_unit",
           "resolve_machine_units", "ThrottleTarget"]

_SMALLEST_CONDUCTANCE = 1e-12
_LARGEST_CONDUCTANCE = 1e-6


@dataclass(frozen=True)
class ThrottleTarget:
    """Result of an orifice-conductance search.

    Attributes
    ----------
    side : str
        ``"beta"`` (forward motion) or ``"alpha"`` (backward motion).
    sonic_conductance : float
        The orifice conductance found [m^3/(s Pa)].
    target : float
        The requested maximum velocity [m/s] or motion time [s].
    achieved : float
        The same quantity in the periodic cycle with that conductance.
    relative_error : float
        ``achieved / target - 1`` [-].
    evaluations : int
        Periodic cycles simulated by the search.
    unit : ActuationUnit
        The unit with the conductance set.
    cycle : CycleResult
        The periodic cycle with that conductance.
    """

    side: str
    sonic_conductance: float
    target: float
    achieved: float
    relative_error: float
    evaluations: int
    unit: ActuationUnit
    cycle: CycleResult


def _with_orifice(unit, side, conductance):
    throttle = unit.throttle_beta if side == "beta" else unit.throttle_alpha
    orifice = dataclasses.replace(throttle.orifice, sonic_conductance=float(conductance))
    throttle = dataclasses.replace(throttle, orifice=orifice)
    return dataclasses.replace(unit, **{f"throttle_{side}": throttle})


def _choked_estimate(unit, ambient, velocity):
    """Conductance whose choked discharge at T_a swallows the swept volume A v [m^3/(s Pa)]."""
    area = unit.cylinder.area_beta
    return area * velocity / (ISO6358_REFERENCE_DENSITY * GAS_CONSTANT * ambient.temperature)


def orifice_conductance_for_target(unit: ActuationUnit, ambient: Ambient | None = None, *,
                                   side: str = "beta", max_velocity: float | None = None,
                                   motion_time: float | None = None,
                                   supply_pressure: float = 7.1e5,
                                   supply_temperature: float | None = None,
                                   tolerance: float = 0.01, relative_tolerance: float = 1e-5,
                                   laminar_ratio_gap: float | None = None,
                                   orifice_in_parallel: bool = False,
                                   cycle_tolerance: float = 1e-4) -> ThrottleTarget:
    """Find the throttle orifice conductance that achieves a target motion.

    Parameters
    ----------
    unit : ActuationUnit
        The unit; the other orifice must have a conductance. A conductance already set on the
        orifice is the first guess, and is kept when it meets the target within a tenth of
        ``tolerance``.
    ambient : Ambient, optional
        p_a, absolute [Pa], and T_a [K].
    side : {"beta", "alpha"}
        The orifice to set: beta meters the forward motion, alpha the backward one.
    max_velocity : float, optional
        Target maximum velocity of that motion [m/s] (v_p for the forward one).
    motion_time : float, optional
        Target motion time of that motion [s] (exactly one of the two targets).
    supply_pressure : float
        p_s, absolute [Pa].
    supply_temperature : float, optional
        T_s [K]; T_a if omitted.
    tolerance : float
        Largest accepted ``|achieved / target - 1|`` [-].
    relative_tolerance : float
        Integrator tolerance [-].
    laminar_ratio_gap : float, optional
        Width of the laminar branch of the flow function [-].
    orifice_in_parallel : bool
        Throttle orifices also pass inflow (``ActuationUnitModel``); False is Eq. 12.
    cycle_tolerance : float
        Periodicity tolerance of each evaluation [-].

    Returns
    -------
    ThrottleTarget
        The conductance, what it achieves, and the periodic cycle.

    Raises
    ------
    DomainError
        For a bad side or target, or a target outside what the unit can reach (the message
        gives the reachable range).
    SimulationError
        When the search does not meet ``tolerance``.
    """
    ambient = ambient if ambient is not None else Ambient()
    if side not in ("beta", "alpha"):
        raise DomainError("side", side, "'beta' or 'alpha'")
    if (max_velocity is None) == (motion_time is None):
        raise DomainError("max_velocity", max_velocity, "given alone: exactly one of "
                                                        "max_velocity and motion_time")
    name, target = (("max_velocity", max_velocity) if max_velocity is not None
                    else ("motion_time", motion_time))
    if not (math.isfinite(target) and target > 0.0):
        raise DomainError(name, target, "> 0")
    options = dict(supply_pressure=supply_pressure, supply_temperature=supply_temperature,
                   relative_tolerance=relative_tolerance, tolerance=cycle_tolerance,
                   output_interval=None, orifice_in_parallel=orifice_in_parallel,
                   )
    if laminar_ratio_gap is not None:
        options["laminar_ratio_gap"] = laminar_ratio_gap
    cycles, values = {}, {}

    def achieved(log_conductance):
        if log_conductance not in values:
            try:
                cycle = simulate_work_cycle(_with_orifice(unit, side,
                                                          math.exp(log_conductance)),
                                            ambient, **options)
            except SimulationError as error:
                if "reached no end-stop" not in str(error):
                    raise
                # Too narrow to finish the motion: as good as infinitely slow for the search.
                cycles[log_conductance] = None
                values[log_conductance] = (target * 1e-3 if max_velocity is not None
                                           else target * 1e3)
                return values[log_conductance]
            if side == "beta":
                velocity, duration = cycle.max_forward_velocity, cycle.forward_motion_time
            else:
                velocity, duration = cycle.max_backward_velocity, cycle.backward_motion_time
            cycles[log_conductance] = cycle
            values[log_conductance] = velocity if max_velocity is not None else duration
        return values[log_conductance]

    def mismatch(log_conductance):
        value = achieved(log_conductance)
        # Increasing in C for both targets: speed grows, motion time shrinks.
        return math.log(value / target) if max_velocity is not None else math.log(target / value)

    current = getattr(unit, f"throttle_{side}").orifice.sonic_conductance
    if current is None:
        velocity_guess = max_velocity if max_velocity is not None else unit.stroke / motion_time
        current = _choked_estimate(unit, ambient, velocity_guess)
    guess = min(max(current, 2 * _SMALLEST_CONDUCTANCE), _LARGEST_CONDUCTANCE / 2)
    low = high = math.log(guess)
    value_low = value_high = mismatch(low)
    if cycles[low] is not None and abs(values[low] / target - 1.0) <= 0.1 * tolerance:
        # The conductance in place already meets the target (a unit resolved before).
        return ThrottleTarget(side, guess, target, values[low], values[low] / target - 1.0, 1,
                              _with_orifice(unit, side, guess), cycles[low])
    factor = math.log(2.0)
    while value_low > 0.0 and low > math.log(_SMALLEST_CONDUCTANCE):
        high, value_high = low, value_low
        low -= factor
        value_low = mismatch(low)
    while value_high < 0.0 and high < math.log(_LARGEST_CONDUCTANCE):
        low, value_low = high, value_high
        high += factor
        value_high = mismatch(high)
    if value_low > 0.0 or value_high < 0.0:
        reachable = sorted(achieved(bound) for bound in (low, high))
        raise DomainError(name, target, f"in [{reachable[0]:.4g}, {reachable[1]:.4g}] for unit "
                                        f"{unit.name!r} (orifice {side} from "
                                        f"{math.exp(low):.3g} to {math.exp(high):.3g} m^3/(s Pa))")
    if value_low == 0.0:
        root = low
    elif value_high == 0.0:
        root = high
    else:
        root = brentq(mismatch, low, high, xtol=1e-5, rtol=1e-9, maxiter=60)
    value = achieved(root)
    error = value / target - 1.0
    if cycles[root] is None:
        raise SimulationError(f"actuation unit {unit.name!r}: orifice {side} search ended on "
                              f"a conductance that stalls the motion")
    if abs(error) > tolerance:
        raise SimulationError(f"actuation unit {unit.name!r}: orifice {side} search reached "
                              f"{name} = {value:.6g} for a target of {target:.6g} "
                              f"({100 * error:+.2f} %)")
    conductance = math.exp(root)
    return ThrottleTarget(side, conductance, target, value, error, len(cycles),
                          _with_orifice(unit, side, conductance), cycles[root])


def resolve_velocity_targets(unit: ActuationUnit, ambient: Ambient | None = None, *,
                             supply_pressure: float = 7.1e5,
                             supply_temperature: float | None = None, tolerance: float = 0.01,
                             relative_tolerance: float = 1e-5,
                             laminar_ratio_gap: float | None = None,
                             orifice_in_parallel: bool = False,
                             max_rounds: int = 4) -> ActuationUnit:
    """The unit with its work cycle's velocity targets turned into orifice conductances.

    Parameters
    ----------
    unit : ActuationUnit
        The unit; ``work_cycle.forward_velocity_target`` sets throttle beta's orifice,
        ``work_cycle.backward_velocity_target`` throttle alpha's.
    ambient : Ambient, optional
        p_a, absolute [Pa], and T_a [K].
    supply_pressure : float
        p_s, absolute [Pa].
    supply_temperature : float, optional
        T_s [K].
    tolerance : float
        Largest accepted relative velocity error [-].
    relative_tolerance : float
        Integrator tolerance [-].
    laminar_ratio_gap : float, optional
        Width of the laminar branch of the flow function [-].
    orifice_in_parallel : bool
        Throttle orifices also pass inflow (``ActuationUnitModel``); False is Eq. 12.
    max_rounds : int
        With both targets, the two searches alternate (each motion depends a little on the
        other orifice through the residual pressures) at most this many times.

    Returns
    -------
    ActuationUnit
        A copy with the conductances set (the unit itself when it has no target).
    """
    ambient = ambient if ambient is not None else Ambient()
    cycle = unit.work_cycle
    targets = [(side, target) for side, target in (("beta", cycle.forward_velocity_target),
                                                   ("alpha", cycle.backward_velocity_target))
               if target is not None]
    if not targets:
        return unit
    for side, target in targets:
        throttle = getattr(unit, f"throttle_{side}")
        if throttle.orifice.sonic_conductance is None:
            unit = _with_orifice(unit, side, _choked_estimate(unit, ambient, target))
    options = dict(supply_pressure=supply_pressure, supply_temperature=supply_temperature,
                   tolerance=tolerance, relative_tolerance=relative_tolerance,
                   laminar_ratio_gap=laminar_ratio_gap, orifice_in_parallel=orifice_in_parallel)
    for _ in range(max_rounds if len(targets) > 1 else 1):
        for side, target in targets:
            result = orifice_conductance_for_target(unit, ambient, side=side,
                                                    max_velocity=target, **options)
            unit = result.unit
        if len(targets) == 1:
            break
        check = simulate_work_cycle(
            unit, ambient, supply_pressure=supply_pressure, supply_temperature=supply_temperature,
            output_interval=None, relative_tolerance=relative_tolerance,
            orifice_in_parallel=orifice_in_parallel,
            **({} if laminar_ratio_gap is None else {"laminar_ratio_gap": laminar_ratio_gap}))
        errors = [check.max_forward_velocity / cycle.forward_velocity_target - 1.0,
                  check.max_backward_velocity / cycle.backward_velocity_target - 1.0]
        if max(abs(e) for e in errors) <= tolerance / 2:
            break
    return unit


def _has_targets(unit):
    cycle = unit.work_cycle
    return (cycle.forward_velocity_target is not None
            or cycle.backward_velocity_target is not None)


class _Memo:
    """A bounded memo of resolved units, keyed by everything but the unit's name."""

    def __init__(self, size=512):
        self.size = size
        self.entries = {}
        self.hits = self.misses = 0

    def get(self, key):
        try:
            value = self.entries.get(key)
        except TypeError:              # an unhashable parameter set (a list somewhere)
            return None
        self.hits += value is not None
        return value

    def put(self, key, value):
        self.misses += 1
        try:
            self.entries[key] = value
        except TypeError:
            return
        while len(self.entries) > self.size:
            del self.entries[next(iter(self.entries))]


_RESOLVED = _Memo()


def resolve_unit(unit: ActuationUnit, ambient: Ambient | None = None, *,
                 supply_pressure: float, supply_temperature: float | None = None,
                 relative_tolerance: float = 1e-5, laminar_ratio_gap: float | None = None,
                 orifice_in_parallel: bool = False) -> ActuationUnit:
    """``unit`` with its work cycle's velocity targets turned into orifice conductances.

    :func:`resolve_velocity_targets` at the given supply, memoised: units that differ only by
    their name are resolved once per process (each search costs a few periodic cycles). A unit
    without targets is returned as it is.

    Parameters
    ----------
    unit : ActuationUnit
    ambient : Ambient, optional
        p_a, absolute [Pa], and T_a [K]; the standard ambient if omitted.
    supply_pressure : float
        p_s the targets are met at, absolute [Pa].
    supply_temperature : float, optional
        T_s [K]; T_a if omitted.
    relative_tolerance, laminar_ratio_gap, orifice_in_parallel
        As :func:`resolve_velocity_targets`.

    Returns
    -------
    ActuationUnit
    """
    if not _has_targets(unit):
        return unit
    ambient = ambient if ambient is not None else Ambient()
    key = (dataclasses.replace(unit, name=""), ambient, float(supply_pressure),
           None if supply_temperature is None else float(supply_temperature),
           float(relative_tolerance), laminar_ratio_gap, bool(orifice_in_parallel))
    resolved = _RESOLVED.get(key)
    if resolved is None:
        resolved = resolve_velocity_targets(unit, ambient, supply_pressure=supply_pressure,
                                            supply_temperature=supply_temperature,
                                            relative_tolerance=relative_tolerance,
                                            laminar_ratio_gap=laminar_ratio_gap,
                                            orifice_in_parallel=orifice_in_parallel)
        _RESOLVED.put(key, resolved)
    return dataclasses.replace(resolved, name=unit.name)


def resolve_machine_units(machine: Machine, ambient: Ambient) -> tuple[ActuationUnit, ...]:
    """Every unit of ``machine`` through :func:`resolve_unit` at the machine's nominal
    ``supply_pressure`` and ``supply_temperature`` (a tuple, configuration order), so that the
    live twin and the offline machine model simulate the same parameters."""
    return tuple(resolve_unit(unit, ambient, supply_pressure=machine.supply_pressure,
                              supply_temperature=machine.supply_temperature)
                 for unit in machine.units)
