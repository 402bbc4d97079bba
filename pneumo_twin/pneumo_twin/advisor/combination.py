"""The combined recommendation of one unit: the compatible measures applied together and the
result re-simulated (never the single savings summed).

Offers: combined_measure.

Order: shorter tubes, then the smallest bore (throttles re-set), then the lowest p_s, then the
lowest return-side p_s, each searched on the unit the previous steps left and under the same
rules against the *current* cycle, so that the combination as a whole keeps them (the single
measures each spend the whole time allowance; together they share it). The dwell belongs to
the process and is left out.
"""

from __future__ import annotations

import dataclasses

from pneumo_twin.advisor.measures import (Outcome, bar_text, mm_text, tube_text, search_bore,
                                          search_return_pressure, search_supply_pressure,
                                          shorter_tubes)
from pneumo_twin.advisor.search import CycleFailure

__all__ = ["combined_measure"]


def combined_measure(evaluator, case, base):
    """The combined recommendation (an :class:`~pneumo_twin.advisor.measures.Outcome`)."""
    steps, evaluations = [], 0
    unit, configured, record = base.unit, case.unit, base.record
    shorter = shorter_tubes(unit)
    if shorter is not None:
        try:
            trial = evaluator.cycle(shorter, case.supply_pressure)
            evaluations += 1
            if not base.rule.broken_by(trial):
                steps.append(f"tubes {tube_text(unit)} -> {tube_text(shorter)}")
                unit, record = shorter, trial
                configured = dataclasses.replace(configured, pipe_alpha=shorter.pipe_alpha,
                                                 pipe_beta=shorter.pipe_beta)
        except CycleFailure:
            pass
    best, _, count = search_bore(evaluator, case, base.rule, configured, base.record,
                                 case.supply_pressure)
    evaluations += count
    if best is not None:
        bore, unit, record = best
        steps.append(f"bore {mm_text(case.unit.cylinder.bore)} -> {mm_text(bore)}")
    pressure, trial, count, _ = search_supply_pressure(evaluator, case, base.rule, unit)
    evaluations += count
    if pressure < case.supply_pressure:
        steps.append(f"p_s {bar_text(case.supply_pressure)} -> {bar_text(pressure)}")
    return_pressure, trial, count, _ = search_return_pressure(evaluator, case, base.rule, unit,
                                                              pressure)
    evaluations += count
    record = trial
    if return_pressure < pressure:
        steps.append(f"return p_s -> {bar_text(return_pressure)}")
    else:
        return_pressure = None
    if not steps:
        return Outcome("combined", "current", "no change", None, True,
                       "no measure keeps the rules", base.unit, case.supply_pressure, None,
                       evaluations)
    return Outcome("combined", "current", "; ".join(steps), record, True,
                   "tubes, bore, p_s and return p_s together, re-simulated", unit, pressure,
                   return_pressure, evaluations)
