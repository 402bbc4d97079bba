"""The advisor's single measures, each evaluated by simulated periodic work cycles.

Offers: AdvisorSettings, UnitCase, Baseline, Outcome, UnitCannotRun, MEASURES, baseline,
supply_pressure_measure, return_pressure_measure, tube_measure, bore_measure, dwell_measure,
search_supply_pressure, search_return_pressure, search_bore, shorter_tubes, rebored,
fixed_throttles, pressure_floor, unit_parameters, apply_parameters; bar_text, mm_text,
tube_text (settings as text).

Every measure starts from the unit's current periodic cycle (:func:`baseline`: the configured
unit at its machine's constant p_s, velocity targets resolved into throttle conductances) and
keeps its rules: each motion time grows by at most ``max_slowdown`` (:class:`TimeRule`), and a
measure that lowers a pneumatic force keeps the static force margin
(:func:`pneumo_twin.advisor.search.force_margin`). The throttles stay where the current cycle
has them, except after a bore change, where the velocity-target search re-sets them to the
current peak velocities (:func:`pneumo_twin.models.throttle_target.resolve_unit`, run by the
study runner).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from pneumo_twin.advisor.catalogue import (CYLINDER_BORES, DEFAULT_DWELL_CUT, DEFAULT_FORCE_MARGIN,
                                           DEFAULT_MAX_SLOWDOWN, MIN_REGULATED_GAUGE_PRESSURE,
                                           TUBE_INNER_DIAMETERS, rod_diameter_for,
                                           smaller_bores, valve_effective_diameter)
from pneumo_twin.advisor.search import (CycleFailure, TimeRule, force_margin,
                                        lowest_feasible, pressure_for_margin, static_load,
                                        terminal_velocity_bound)
from pneumo_twin.errors import DomainError

__all__ = ["AdvisorSettings", "UnitCase", "Baseline", "Outcome", "UnitCannotRun", "MEASURES",
           "baseline", "supply_pressure_measure", "return_pressure_measure", "tube_measure",
           "bore_measure", "dwell_measure", "search_supply_pressure", "search_return_pressure",
           "search_bore", "shorter_tubes", "rebored", "fixed_throttles", "unit_parameters",
           "apply_parameters", "pressure_floor", "bar_text", "mm_text", "tube_text"]

MEASURES = ("supply_pressure", "return_pressure", "tubes", "bore", "dwell", "combined")
"""The rows of a unit's advice, in order (``combined``: :mod:`pneumo_twin.advisor.combination`)."""

FULLY_DISCHARGED = 0.01
"""Chamber beta counts as fully discharged when its gauge pressure at the backward switch is
below this fraction of p_s's [-]."""


def bar_text(pressure):
    """``pressure`` [Pa abs] as text in bar abs."""
    return f"{pressure / 1e5:.3f} bar abs"


def mm_text(length):
    """``length`` [m] as text in mm."""
    return f"{length * 1e3:.4g} mm"


@dataclass(frozen=True)
class AdvisorSettings:
    """The advisor's rules.

    Attributes
    ----------
    max_slowdown : float
        Largest growth of each motion time [-], >= 0.
    force_margin : float
        Required static pneumatic force over static load [-], >= 1.
    dwell_cut : float
        Relative shortening of the dwell that the dwell measure evaluates [-], in (0, 1).
    """

    max_slowdown: float = DEFAULT_MAX_SLOWDOWN
    force_margin: float = DEFAULT_FORCE_MARGIN
    dwell_cut: float = DEFAULT_DWELL_CUT

    def __post_init__(self):
        if not (math.isfinite(self.max_slowdown) and 0.0 <= self.max_slowdown <= 1.0):
            raise DomainError("max_slowdown", self.max_slowdown, "in [0, 1] (0 to 100 %)")
        if not (math.isfinite(self.force_margin) and self.force_margin >= 1.0):
            raise DomainError("force_margin", self.force_margin, ">= 1")
        if not (math.isfinite(self.dwell_cut) and 0.0 < self.dwell_cut < 1.0):
            raise DomainError("dwell_cut", self.dwell_cut, "in (0, 1)")


@dataclass(frozen=True)
class UnitCase:
    """One unit to advise: its plant, machine, configured parameters and the rules."""

    plant: object
    machine: object
    unit: object
    settings: AdvisorSettings

    @property
    def ambient(self):
        """The plant's ambient."""
        return self.plant.ambient

    @property
    def supply_pressure(self):
        """The machine's constant p_s, absolute [Pa]."""
        return self.machine.supply_pressure


class UnitCannotRun(Exception):
    """The unit cannot complete its work cycle at its configured p_s (the message says why)."""


@dataclass(frozen=True)
class Baseline:
    """The current periodic cycle: the unit with its throttles fixed, the cycle record, and
    the time rule measured against it."""

    unit: object
    record: dict = field(repr=False)
    rule: TimeRule


@dataclass(frozen=True)
class Outcome:
    """What one measure advises.

    Attributes
    ----------
    measure : str
        One of ``MEASURES``.
    setting_before, setting_after : str
        The setting now and the advised one, as text.
    record : dict or None
        The advised setting's periodic cycle (a :func:`simulate_spec` record); None when
        nothing is advised (the current cycle stands).
    feasible : bool
        Whether the measure can be applied under the rules.
    reason : str
        Why this setting: the rule that binds, or why the measure is not feasible.
    unit : ActuationUnit or None
        The advised unit, throttles fixed.
    supply_pressure, return_supply_pressure : float or None
        The advised p_s and return-side p_s, absolute [Pa] (None: as p_s).
    simulations : int
        Cycles the measure evaluated (cached ones included).
    combinable : bool
        Whether the combination may include it (the dwell is the process's).
    """

    measure: str
    setting_before: str
    setting_after: str
    record: dict | None = field(repr=False)
    feasible: bool
    reason: str
    unit: object = field(default=None, repr=False)
    supply_pressure: float | None = None
    return_supply_pressure: float | None = None
    simulations: int = 0
    combinable: bool = True


def _with_orifices(unit, alpha, beta):
    throttles = {}
    for side, conductance in (("alpha", alpha), ("beta", beta)):
        throttle = getattr(unit, f"throttle_{side}")
        orifice = dataclasses.replace(throttle.orifice, sonic_conductance=float(conductance))
        throttles[f"throttle_{side}"] = dataclasses.replace(throttle, orifice=orifice)
    return dataclasses.replace(unit, **throttles)


def fixed_throttles(unit, record):
    """``unit`` with the throttle conductances of a cycle record and no velocity targets."""
    unit = _with_orifices(unit, record["alpha_orifice_conductance"],
                          record["beta_orifice_conductance"])
    work_cycle = dataclasses.replace(unit.work_cycle, forward_velocity_target=None,
                                     backward_velocity_target=None)
    return dataclasses.replace(unit, work_cycle=work_cycle)


def baseline(evaluator, case):
    """The unit's current periodic cycle at its machine's p_s.

    Raises
    ------
    UnitCannotRun
        When the static pneumatic force at p_s does not exceed the static load in one
        direction, or the model cannot complete the cycle (a stall).
    """
    unit, ambient, pressure = case.unit, case.ambient, case.supply_pressure
    for direction, end in (("forward", "forward"), ("backward", "rear")):
        if force_margin(unit, ambient, pressure, direction) <= 1.0:
            area = (unit.cylinder.area_alpha if direction == "forward"
                    else unit.cylinder.area_beta)
            raise UnitCannotRun(
                f"cannot reach its {end} end-stop at the configured p_s = {bar_text(pressure)}: "
                f"static pneumatic force {(pressure - ambient.pressure) * area:.1f} N <= "
                f"static load {static_load(unit, direction):.1f} N")
    try:
        record = evaluator.cycle(unit, pressure)
    except CycleFailure as error:
        raise UnitCannotRun(f"cannot complete its work cycle at the configured p_s = "
                            f"{bar_text(pressure)}: {error}") from None
    rule = TimeRule(case.settings.max_slowdown, record["forward_motion_time"],
                    record["backward_motion_time"])
    return Baseline(fixed_throttles(unit, record), record, rule)


def _margin_problem(case, unit, pressure, directions):
    """Text for the first direction whose force margin at ``pressure`` is short, or ''."""
    for direction in directions:
        margin = force_margin(unit, case.ambient, pressure, direction)
        if margin < case.settings.force_margin:
            return (f"{direction} force margin at {bar_text(pressure)} is {margin:.2f} "
                    f"(< {case.settings.force_margin:g} required)")
    return ""


def pressure_floor(case, unit, directions):
    """(lowest admissible pressure [Pa abs], what sets it) from the regulator range and the
    force margin of ``directions``."""
    floors = [(case.ambient.pressure + MIN_REGULATED_GAUGE_PRESSURE,
               f"the regulator range (>= {MIN_REGULATED_GAUGE_PRESSURE / 1e5:g} bar(g))")]
    for direction in directions:
        floors.append((pressure_for_margin(unit, case.ambient, case.settings.force_margin,
                                           direction),
                       f"the {direction} force margin {case.settings.force_margin:g}"))
    return max(floors, key=lambda item: item[0])


def _pressure_search(evaluator, rule, high, floor, cycle):
    """Lowest pressure in [floor, high] keeping ``rule``; ``cycle(p)`` simulates one.

    Returns (pressure [Pa], record, evaluations, binding text)."""
    low, floor_reason = floor
    if low >= high:
        return high, cycle(high), 1, (f"no lower pressure: {floor_reason} needs "
                                      f">= {bar_text(low)}")

    def slack(pressure):
        try:
            return rule.slack(cycle(pressure))
        except CycleFailure:
            return -1.0

    pressure, evaluations = lowest_feasible(slack, low, high)
    record = cycle(pressure)
    if pressure == low:
        return pressure, record, evaluations + 1, f"bounded by {floor_reason}"
    if pressure >= high:
        return pressure, record, evaluations + 1, (
            f"no lower pressure keeps the time rule (+{100 * rule.max_slowdown:g} %)")
    forward, backward = rule.changes(record)
    which = "forward" if forward >= backward else "backward"
    return pressure, record, evaluations + 1, (
        f"time rule binds: {which} motion {100 * max(forward, backward):+.1f} % here "
        f"(limit +{100 * rule.max_slowdown:g} %)")


def search_supply_pressure(evaluator, case, rule, unit):
    """Lowest p_s for both sides of fixed-throttle ``unit`` (time rule, both force margins,
    regulator range): (p_s [Pa abs], record, evaluations, reason)."""
    return _pressure_search(evaluator, rule, case.supply_pressure,
                            pressure_floor(case, unit, ("forward", "backward")),
                            lambda pressure: evaluator.cycle(unit, pressure))


def search_return_pressure(evaluator, case, rule, unit, supply_pressure):
    """Lowest return-side p_s with the forward side at ``supply_pressure`` (time rule,
    backward force margin, regulator range): (pressure [Pa abs], record, evaluations,
    reason)."""
    def cycle(pressure):
        return evaluator.cycle(unit, supply_pressure,
                               None if pressure >= supply_pressure else pressure)
    return _pressure_search(evaluator, rule, supply_pressure,
                            pressure_floor(case, unit, ("backward",)), cycle)


def supply_pressure_measure(evaluator, case, base):
    """Measure 1: the lowest p_s of the unit's regulator."""
    before = bar_text(case.supply_pressure)
    problem = _margin_problem(case, base.unit, case.supply_pressure, ("forward", "backward"))
    if problem:
        return Outcome("supply_pressure", before, before, None, False,
                       f"no lower p_s: the {problem}", base.unit, case.supply_pressure)
    pressure, record, evaluations, reason = search_supply_pressure(evaluator, case, base.rule,
                                                                   base.unit)
    return Outcome("supply_pressure", before, bar_text(pressure), record, True, reason, base.unit,
                   pressure, None, evaluations)


def return_pressure_measure(evaluator, case, base):
    """Measure 2: a second regulator for the return side alone."""
    before = f"{bar_text(case.supply_pressure)} (as p_s)"
    problem = _margin_problem(case, base.unit, case.supply_pressure, ("backward",))
    if problem:
        return Outcome("return_pressure", before, before, None, False,
                       f"no lower return pressure: the {problem}", base.unit,
                       case.supply_pressure)
    pressure, record, evaluations, reason = search_return_pressure(
        evaluator, case, base.rule, base.unit, case.supply_pressure)
    lowered = pressure < case.supply_pressure
    return Outcome("return_pressure", before,
                   bar_text(pressure) + " (second regulator)" if lowered else before, record,
                   True, reason, base.unit, case.supply_pressure, pressure if lowered else None,
                   evaluations)


def tube_text(unit):
    """The valve-to-cylinder tubes of ``unit`` as text (length x inner diameter)."""
    pipes = (unit.pipe_alpha, unit.pipe_beta)
    if pipes[0] == pipes[1]:
        return f"{pipes[0].length:.3g} m x {mm_text(pipes[0].inner_diameter)}"
    return " / ".join(f"{p.length:.3g} m x {mm_text(p.inner_diameter)}" for p in pipes)


def shorter_tubes(unit):
    """``unit`` with its valve-to-cylinder tubes at their plausible minimum, or None if they
    are there already.

    Length: ``unit.min_tube_length``. Inner diameter: the smallest common tube
    (``TUBE_INNER_DIAMETERS``) not narrower than the directional valve's effective diameter
    (:func:`valve_effective_diameter`), never wider than now: the model's tubes are lumped
    volumes without a pressure drop, so it cannot judge a tube that throttles more than the
    valve, and none is advised.
    """
    valve_diameter = valve_effective_diameter(unit.directional_valve.sonic_conductance)
    wide_enough = [d for d in TUBE_INNER_DIAMETERS if d >= valve_diameter]
    diameter_floor = wide_enough[0] if wide_enough else valve_diameter
    pipes = {}
    for side in ("alpha", "beta"):
        pipe = getattr(unit, f"pipe_{side}")
        pipes[f"pipe_{side}"] = dataclasses.replace(
            pipe, length=min(pipe.length, unit.min_tube_length),
            inner_diameter=min(pipe.inner_diameter, diameter_floor))
    if all(pipes[f"pipe_{side}"] == getattr(unit, f"pipe_{side}") for side in ("alpha", "beta")):
        return None
    return dataclasses.replace(unit, **pipes)


def tube_measure(evaluator, case, base):
    """Measure 3: valve-to-cylinder tubes at their plausible minimum (valve on the cylinder)."""
    before = tube_text(base.unit)
    shorter = shorter_tubes(base.unit)
    if shorter is None:
        valve = valve_effective_diameter(base.unit.directional_valve.sonic_conductance)
        return Outcome("tubes", before, before, None, True,
                       f"already at the minimum (length {base.unit.min_tube_length:g} m, inner "
                       f"diameter no narrower than the valve's effective {mm_text(valve)})",
                       base.unit, case.supply_pressure)
    try:
        record = evaluator.cycle(shorter, case.supply_pressure)
    except CycleFailure as error:
        return Outcome("tubes", before, tube_text(shorter), None, False, str(error), shorter,
                       case.supply_pressure, None, 1)
    broken = base.rule.broken_by(record)
    return Outcome("tubes", before, tube_text(shorter), record, not broken,
                   f"time rule: {broken}" if broken else
                   "shortest tube of the config (valve on the cylinder)", shorter,
                   case.supply_pressure, None, 1)


def rebored(unit, bore, record):
    """``unit`` with a standard ``bore``, its throttles to be re-set by velocity targets.

    Dead volumes scale with the bore area (same end-cap geometry); a rod cylinder takes the
    standard rod of the new bore (rodless stays rodless). The velocity targets are the
    configured ones, else the peak velocities of ``record`` (the current cycle), so the
    velocity-target search re-sets both throttles to the current motions; the first guesses
    are the current conductances scaled with the swept areas.
    """
    cylinder = unit.cylinder
    ratio = (bore / cylinder.bore) ** 2
    rod = 0.0 if cylinder.rod_diameter == 0.0 else rod_diameter_for(bore)
    new_cylinder = dataclasses.replace(cylinder, bore=bore, rod_diameter=rod,
                                       dead_volume_alpha=cylinder.dead_volume_alpha * ratio,
                                       dead_volume_beta=cylinder.dead_volume_beta * ratio)
    work_cycle = unit.work_cycle
    work_cycle = dataclasses.replace(
        work_cycle,
        forward_velocity_target=(work_cycle.forward_velocity_target
                                 or record["max_forward_velocity"]),
        backward_velocity_target=(work_cycle.backward_velocity_target
                                  or record["max_backward_velocity"]))
    new = dataclasses.replace(unit, cylinder=new_cylinder, work_cycle=work_cycle)
    return _with_orifices(
        new, record["alpha_orifice_conductance"] * new_cylinder.area_alpha / cylinder.area_alpha,
        record["beta_orifice_conductance"] * new_cylinder.area_beta / cylinder.area_beta)


def search_bore(evaluator, case, rule, unit, record, supply_pressure):
    """The smallest standard bore below ``unit``'s that keeps the rules, going down the
    series until one fails (feasibility only shrinks with the bore).

    Parameters
    ----------
    unit : ActuationUnit
        The unit as configured (velocity targets kept).
    record : dict
        Its current cycle (peak velocities for the re-set throttles).

    Returns
    -------
    tuple
        ``(best, stop reason, evaluations)``, ``best = (bore [m], fixed unit, record)`` or
        None when no smaller bore keeps the rules.
    """
    best, evaluations = None, 0
    candidates = smaller_bores(unit.cylinder.bore)
    reason = f"the smallest bore of ISO 6432 / ISO 15552 ({mm_text(CYLINDER_BORES[0])})"
    for bore in candidates:
        candidate = rebored(unit, bore, record)
        problem = _margin_problem(case, candidate, supply_pressure, ("forward", "backward"))
        if problem:
            reason = f"{mm_text(bore)}: {problem}"
            break
        targets = (("forward", candidate.work_cycle.forward_velocity_target),
                   ("backward", candidate.work_cycle.backward_velocity_target))
        slow = [(direction, target, terminal_velocity_bound(candidate, case.ambient,
                                                            supply_pressure, direction))
                for direction, target in targets]
        slow = [item for item in slow if item[1] > item[2]]
        if slow:
            direction, target, bound = slow[0]
            reason = (f"{mm_text(bore)}: the {direction} motion cannot reach {target:.3g} m/s "
                      f"(friction and load limit it to {bound:.3g} m/s)")
            break
        try:
            evaluations += 1
            result = evaluator.cycle(candidate, supply_pressure)
        except CycleFailure as error:
            reason = f"{mm_text(bore)}: {error}"
            break
        broken = rule.broken_by(result)
        if broken:
            reason = f"{mm_text(bore)}: time rule: {broken}"
            break
        best = (bore, fixed_throttles(candidate, result), result)
    return best, reason, evaluations


def bore_measure(evaluator, case, base):
    """Measure 4: the smallest standard bore that keeps the rules."""
    unit = case.unit
    before = f"{mm_text(unit.cylinder.bore)} bore"
    best, reason, evaluations = search_bore(evaluator, case, base.rule, unit, base.record,
                                            case.supply_pressure)
    if not smaller_bores(unit.cylinder.bore):
        return Outcome("bore", before, before, None, True, f"already {reason}", base.unit,
                       case.supply_pressure)
    if best is None:
        return Outcome("bore", before, before, None, False,
                       f"no smaller bore keeps the rules: {reason}", base.unit,
                       case.supply_pressure, None, evaluations)
    bore, fixed, record = best
    return Outcome("bore", before, f"{mm_text(bore)} bore (throttles re-set)", record, True,
                   f"next smaller: {reason}", fixed, case.supply_pressure, None, evaluations)


def dwell_measure(evaluator, case, base):
    """Measure 5: switching the exhaust earlier (a dwell ``dwell_cut`` shorter).

    Where chamber beta is fully discharged within the dwell, the dwell's length does not
    change the air drawn: the row says so (with the simulated figure). The process sets the
    dwell, so the combination leaves it out.
    """
    unit = base.unit
    dwell = unit.work_cycle.dwell_time
    record = base.record
    before = f"t_d {dwell:.4g} s"
    if dwell <= 0.0:
        return Outcome("dwell", before, before, None, True, "no dwell to shorten", unit,
                       case.supply_pressure, combinable=False)
    shorter = dwell * (1.0 - case.settings.dwell_cut)
    new = dataclasses.replace(unit, work_cycle=dataclasses.replace(unit.work_cycle,
                                                                   dwell_time=shorter))
    residual = record["residual_chamber_pressure_beta"]
    gauge_fraction = ((residual - case.ambient.pressure)
                      / (case.supply_pressure - case.ambient.pressure))
    try:
        after = evaluator.cycle(new, case.supply_pressure)
    except CycleFailure as error:
        return Outcome("dwell", before, f"t_d {shorter:.4g} s", None, False, str(error), new,
                       case.supply_pressure, None, 1, combinable=False)
    if gauge_fraction <= FULLY_DISCHARGED:
        reason = (f"chamber beta fully discharged within the dwell (t_r = {record['t_r']:.2f}): "
                  f"dwell changes save nothing")
    else:
        reason = (f"t_r = {record['t_r']:.2f}: chamber beta still at {bar_text(residual)} at the "
                  f"backward switch; switching the exhaust {1e3 * (dwell - shorter):.3g} ms "
                  f"earlier, if the process allows")
    return Outcome("dwell", before, f"t_d {shorter:.4g} s", after, True, reason, new,
                   case.supply_pressure, None, 1, combinable=False)


def unit_parameters(unit, supply_pressure, return_supply_pressure=None):
    """The settings a measure changes, as JSON-able numbers (SI, pressures absolute)."""
    cylinder = unit.cylinder
    return {
        "supply_pressure_Pa": supply_pressure,
        "return_supply_pressure_Pa": return_supply_pressure,
        "bore_m": cylinder.bore,
        "rod_diameter_m": cylinder.rod_diameter,
        "dead_volume_alpha_m3": cylinder.dead_volume_alpha,
        "dead_volume_beta_m3": cylinder.dead_volume_beta,
        "tube_length_alpha_m": unit.pipe_alpha.length,
        "tube_length_beta_m": unit.pipe_beta.length,
        "tube_inner_diameter_alpha_m": unit.pipe_alpha.inner_diameter,
        "tube_inner_diameter_beta_m": unit.pipe_beta.inner_diameter,
        "alpha_orifice_conductance_m3_per_s_Pa": unit.throttle_alpha.orifice.sonic_conductance,
        "beta_orifice_conductance_m3_per_s_Pa": unit.throttle_beta.orifice.sonic_conductance,
        "dwell_time_s": unit.work_cycle.dwell_time,
    }


def apply_parameters(unit, parameters):
    """``unit`` rebuilt with :func:`unit_parameters` (throttles fixed, no velocity targets);
    returns ``(unit, supply_pressure, return_supply_pressure)``."""
    p = parameters
    cylinder = dataclasses.replace(unit.cylinder, bore=p["bore_m"],
                                   rod_diameter=p["rod_diameter_m"],
                                   dead_volume_alpha=p["dead_volume_alpha_m3"],
                                   dead_volume_beta=p["dead_volume_beta_m3"])
    pipes = {f"pipe_{side}": dataclasses.replace(
        getattr(unit, f"pipe_{side}"), length=p[f"tube_length_{side}_m"],
        inner_diameter=p[f"tube_inner_diameter_{side}_m"]) for side in ("alpha", "beta")}
    work_cycle = dataclasses.replace(unit.work_cycle, dwell_time=p["dwell_time_s"],
                                     forward_velocity_target=None,
                                     backward_velocity_target=None)
    new = _with_orifices(unit, p["alpha_orifice_conductance_m3_per_s_Pa"],
                         p["beta_orifice_conductance_m3_per_s_Pa"])
    new = dataclasses.replace(new, cylinder=cylinder, work_cycle=work_cycle, **pipes)
    return new, p["supply_pressure_Pa"], p["return_supply_pressure_Pa"]
