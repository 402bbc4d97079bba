"""What the advisor's searches share: simulated cycles through the study cache, the rules a
setting must keep, and the search for the lowest setting that keeps them.

Offers: Evaluator, NotCached, CycleFailure, TimeRule, static_load, force_margin,
pressure_for_margin, terminal_velocity_bound, lowest_feasible.

Every cycle is a :class:`pneumo_twin.studies.runner.SimulationSpec` run by
:func:`pneumo_twin.studies.runner.run_specs` (one periodic work cycle, cached on disk under its
key), so the advisor shares the sweep's cache and its simulations are exactly the sweep's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from pneumo_twin.physics.piston import gravity_force
from pneumo_twin.studies.runner import (SimulationSpec, code_version, read_cache_entry,
                                        run_specs, spec_key)

__all__ = ["Evaluator", "NotCached", "CycleFailure", "TimeRule", "static_load", "force_margin",
           "pressure_for_margin", "terminal_velocity_bound", "lowest_feasible"]


class NotCached(LookupError):
    """A cycle the cache-only evaluator does not have."""


class CycleFailure(Exception):
    """A cycle that cannot be simulated (a stall, an unreachable velocity target); the message
    is the model's."""


class Evaluator:
    """Periodic work cycles of one machine's units at given supply pressures, through the cache.

    Parameters
    ----------
    ambient : Ambient
        p_a, absolute [Pa], and T_a [K].
    supply_temperature : float
        T_s [K].
    cache_dir : path or None
        The study cache (None: no cache).
    use_cache : bool
        False re-simulates (and refreshes) every cycle once.
    cache_only : bool
        Never simulate: a cycle missing from the cache raises :class:`NotCached`.
    """

    def __init__(self, ambient, supply_temperature, *, cache_dir=None, use_cache=True,
                 cache_only=False):
        self.ambient = ambient
        self.supply_temperature = float(supply_temperature)
        self.cache_dir = None if cache_dir is None else Path(cache_dir)
        self.use_cache = bool(use_cache)
        self.cache_only = bool(cache_only) and self.cache_dir is not None and use_cache
        self.simulated = 0
        self.cached = 0
        self.simulation_time = 0.0
        self._memo = {}

    def cycle(self, unit, supply_pressure, return_supply_pressure=None):
        """The summary record of :func:`pneumo_twin.studies.runner.simulate_spec`.

        Parameters
        ----------
        unit : ActuationUnit
            Velocity targets, if any, are resolved at ``supply_pressure``.
        supply_pressure : float
            p_s, absolute [Pa].
        return_supply_pressure : float, optional
            p_s of the return side alone, absolute [Pa].

        Raises
        ------
        CycleFailure
            The model could not complete the cycle.
        NotCached
            In cache-only mode, for a cycle not in the cache.
        """
        spec = SimulationSpec(unit, self.ambient, float(supply_pressure),
                              self.supply_temperature,
                              return_supply_pressure=(None if return_supply_pressure is None
                                                      else float(return_supply_pressure)))
        key = spec_key(spec)
        if key not in self._memo:
            if self.cache_only:
                record = read_cache_entry(self.cache_dir / f"{key}.json", code_version())
                if record is None:
                    raise NotCached(key)
                self.cached += 1
            else:
                results, stats = run_specs([spec], cache_dir=self.cache_dir,
                                           use_cache=self.use_cache, workers=1)
                record = results[0]
                self.simulated += stats.simulated
                self.cached += stats.cached
                self.simulation_time += stats.simulation_time
            self._memo[key] = record
        record = self._memo[key]
        if "error" in record:
            raise CycleFailure(record["error"])
        return record


@dataclass(frozen=True)
class TimeRule:
    """Each motion time may grow by at most ``max_slowdown`` over the current cycle's.

    Attributes
    ----------
    max_slowdown : float
        Largest relative growth [-].
    forward_motion_time, backward_motion_time : float
        The current periodic cycle's motion times [s].
    """

    max_slowdown: float
    forward_motion_time: float
    backward_motion_time: float

    def changes(self, record):
        """(forward, backward) motion-time change of a cycle record [-]."""
        return (record["forward_motion_time"] / self.forward_motion_time - 1.0,
                record["backward_motion_time"] / self.backward_motion_time - 1.0)

    def slack(self, record):
        """``max_slowdown`` minus the larger change [-]; >= 0 keeps the rule."""
        return self.max_slowdown - max(self.changes(record))

    def broken_by(self, record):
        """Text naming the motion that grows too much, or '' when the rule holds."""
        forward, backward = self.changes(record)
        out = []
        for name, change in (("forward", forward), ("backward", backward)):
            if change > self.max_slowdown:
                out.append(f"{name} motion {100 * change:+.1f} % (> {100 * self.max_slowdown:g} %)")
        return ", ".join(out)


def _window_active(window, direction):
    return window.during == "always" or window.during == direction


def static_load(unit, direction):
    """Largest static force the pneumatic force must overcome over the stroke [N].

    Parameters
    ----------
    unit : ActuationUnit
    direction : {"forward", "backward"}

    Returns
    -------
    float
        Forward: ``max_x [M g sin(incline) + sum of forward force windows at x] + F_Coulomb``;
        backward: the same with gravity and windows reversed (a force opposing the forward
        motion drives the backward one) [N]. May be <= 0 (gravity drives the motion).

    Notes
    -----
    Static: viscous friction and inertia are left to the simulation. Windows are taken as
    steps over [start, end] of the configured stroke (their ramps ignored).
    """
    sign = 1.0 if direction == "forward" else -1.0
    windows = [w for w in unit.load.forces if _window_active(w, direction)]
    edges = sorted({0.0, 1.0} | {w.start_fraction for w in windows}
                   | {w.end_fraction for w in windows})
    probes = edges + [(a + b) / 2.0 for a, b in zip(edges, edges[1:])]
    windows_max = max(sum(w.force for w in windows
                          if w.start_fraction <= probe <= w.end_fraction) * sign
                      for probe in probes)
    gravity = gravity_force(unit.load.moving_mass, unit.load.incline_deg) * sign
    return gravity + windows_max + unit.load.coulomb_friction


def _area(unit, direction):
    cylinder = unit.cylinder
    return cylinder.area_alpha if direction == "forward" else cylinder.area_beta


def force_margin(unit, ambient, pressure, direction):
    """Static pneumatic force at ``pressure`` over :func:`static_load` [-] (inf for no load).

    ``(p - p_a) A / load``: A_alpha forward (chamber beta vented), A_beta backward;
    ``pressure`` absolute [Pa].
    """
    load = static_load(unit, direction)
    force = (pressure - ambient.pressure) * _area(unit, direction)
    return math.inf if load <= 0.0 else force / load


def pressure_for_margin(unit, ambient, margin, direction):
    """Lowest absolute supply pressure [Pa] with :func:`force_margin` >= ``margin``
    (p_a when the static load is <= 0)."""
    load = static_load(unit, direction)
    return ambient.pressure + max(load, 0.0) * margin / _area(unit, direction)


def terminal_velocity_bound(unit, ambient, pressure, direction):
    """Speed no motion can exceed at supply ``pressure`` [m/s] (inf without viscous friction).

    ``((p - p_a) A - F_Coulomb - G) / c_v`` with G the gravity component against the motion:
    the chamber being exhausted stays at or above p_a, the supplied one at or below p, so the
    net force is negative above this speed.
    """
    viscous = unit.load.viscous_friction
    if viscous <= 0.0:
        return math.inf
    sign = 1.0 if direction == "forward" else -1.0
    gravity = gravity_force(unit.load.moving_mass, unit.load.incline_deg) * sign
    force = ((pressure - ambient.pressure) * _area(unit, direction)
             - unit.load.coulomb_friction - gravity)
    return max(force, 0.0) / viscous


def lowest_feasible(slack, low, high, *, relative_tolerance=2.5e-3, max_evaluations=40):
    """The lowest x in [low, high] with ``slack(x) >= 0``, for a slack that grows with x.

    Parameters
    ----------
    slack : callable
        ``slack(x) -> float``; >= 0 feasible. ``slack(high) >= 0`` is the caller's premise.
    low, high : float
        The range.
    relative_tolerance : float
        The boundary is bracketed to ``relative_tolerance * high`` [-].
    max_evaluations : int
        Most evaluations of ``slack`` in the bracketing loop.

    Returns
    -------
    x : float
        ``low`` when it is feasible, else the feasible end of the final bracket: a point
        that keeps the rules with an infeasible one less than the tolerance below it.
    evaluations : int
        Calls of ``slack``.

    Notes
    -----
    The Illinois variant of regula falsi on the bracket [infeasible, feasible], each new point
    kept at least 5 % of the bracket from its ends so that a kink or a jump in the slack (a
    stall) costs no more than bisection.
    """
    value_low = slack(low)
    evaluations = 1
    if value_low >= 0.0:
        return low, evaluations
    a, fa = low, value_low
    b, fb = high, max(slack(high), 0.0)
    evaluations += 1
    side = 0
    while b - a > relative_tolerance * high and evaluations < max_evaluations:
        width = b - a
        c = b - fb * width / (fb - fa) if fa < 0.0 < fb else a + 0.5 * width
        c = min(max(c, a + 0.05 * width), b - 0.05 * width)
        fc = slack(c)
        evaluations += 1
        if fc >= 0.0:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
    return b, evaluations
