"""The advice for a whole plant: every unit's measures, in parallel, through the study cache.

Offers: advise_plant, advise_unit, tradeoff_curve, MODEL_NOTE.

Work is split into tasks, one per unit and measure (each starts from the unit's current cycle,
a cached simulation after its first use). A first pass runs every task in this process with a
cache-only evaluator: a rerun with everything cached finishes there without loading the
numba kernels. The tasks that miss a cycle then run over the study runner's process pool
(:func:`pneumo_twin.studies.runner.process_pool`), longest first, each worker simulating and
caching its cycles. The core never prints: progress goes through
``progress(done, total, label)``.
"""

from __future__ import annotations

import concurrent.futures
import os
import time
from dataclasses import dataclass

from pneumo_twin.advisor.catalogue import DEFAULT_TARIFF
from pneumo_twin.advisor.combination import combined_measure
from pneumo_twin.advisor.measures import (MEASURES, AdvisorSettings, UnitCannotRun, UnitCase,
                                          baseline, bore_measure, dwell_measure,
                                          return_pressure_measure, supply_pressure_measure,
                                          tube_measure, pressure_floor)
from pneumo_twin.advisor.report import PlantAdvice, UnitAdvice, measure_row
from pneumo_twin.advisor.search import CycleFailure, Evaluator, NotCached
from pneumo_twin.errors import DomainError
from pneumo_twin.physics.energy import cycle_energy, project_energy_for
from pneumo_twin.studies.runner import DEFAULT_CACHE_DIR

__all__ = ["advise_plant", "advise_unit", "tradeoff_curve", "MODEL_NOTE"]

MODEL_NOTE = ("DTVA model per unit (constant p_s at the valve, the machine's supply_pressure; "
              "an extended supply's regulator, pipes and vessel are not simulated)")

_FUNCTIONS = {"supply_pressure": supply_pressure_measure,
              "return_pressure": return_pressure_measure, "tubes": tube_measure,
              "bore": bore_measure, "dwell": dwell_measure, "combined": combined_measure}
_COST = {"combined": 6, "bore": 4, "supply_pressure": 3, "return_pressure": 3, "tubes": 1,
         "dwell": 1, "curve": 2}

TRADEOFF_POINTS = 9
"""Supply pressures of the trade-off curve, from the lowest admissible to the configured."""


@dataclass(frozen=True)
class _Task:
    machine: str
    unit: str
    measure: str


def _case(plant, task, settings):
    machine = next(m for m in plant.machines if m.name == task.machine)
    unit = next(u for u in machine.units if u.name == task.unit)
    return UnitCase(plant, machine, unit, settings)


def tradeoff_curve(evaluator, case, base, points=TRADEOFF_POINTS):
    """E_c-relevant figures over p_s for the trade-off figure: ``{"supply_pressure_Pa": [...],
    "air_mass_kg": [...], "cycle_period_s": [...], "forward_motion_time_s": [...],
    "backward_motion_time_s": [...]}``, throttles fixed as now, from the lowest admissible
    p_s to the configured one (cycles that fail are left out)."""
    low, _ = pressure_floor(case, base.unit, ("forward", "backward"))
    high = case.supply_pressure
    low = min(low, high)
    out = {key: [] for key in ("supply_pressure_Pa", "air_mass_kg", "cycle_period_s",
                               "forward_motion_time_s", "backward_motion_time_s")}
    for k in range(points):
        pressure = low + (high - low) * k / max(points - 1, 1)
        try:
            record = evaluator.cycle(base.unit, pressure)
        except CycleFailure:
            continue
        mass = (record["chamber_beta_discharged_mass"]
                if case.plant.accounting == "chamber_beta_discharge" else record["supply_mass"])
        for key, value in (("supply_pressure_Pa", pressure), ("air_mass_kg", mass),
                           ("cycle_period_s", record["period"]),
                           ("forward_motion_time_s", record["forward_motion_time"]),
                           ("backward_motion_time_s", record["backward_motion_time"])):
            out[key].append(value)
    return out


def _run_task(plant, task, settings, cache_dir, use_cache, cache_only):
    """One task: ``(task, base or problem text, outcome or curve, evaluator counts)``."""
    case = _case(plant, task, settings)
    machine = case.machine
    evaluator = Evaluator(plant.ambient, machine.supply_temperature, cache_dir=cache_dir,
                          use_cache=use_cache, cache_only=cache_only)
    try:
        base = baseline(evaluator, case)
    except UnitCannotRun as error:
        return task, str(error), None, (evaluator.simulated, evaluator.cached,
                                        evaluator.simulation_time)
    if task.measure == "curve":
        result = tradeoff_curve(evaluator, case, base)
    else:
        result = _FUNCTIONS[task.measure](evaluator, case, base)
    return task, base, result, (evaluator.simulated, evaluator.cached,
                                evaluator.simulation_time)


def _pool_task(arguments):
    return _run_task(*arguments, cache_only=False)


def _run_tasks(plant, tasks, settings, *, cache_dir, use_cache, workers, progress, counts,
               label):
    done, pending = {}, []
    total = len(tasks)

    def finish(result):
        task = result[0]
        done[task] = result
        simulated, cached, simulation_time = result[3]
        counts["simulated"] += simulated
        counts["cached"] += cached
        counts["simulation_time"] += simulation_time
        if progress:
            progress(len(done), total, f"{label} {task.machine}/{task.unit} {task.measure}")

    if progress:
        progress(0, total, label)
    for task in tasks:
        if cache_dir is not None and use_cache:
            try:
                finish(_run_task(plant, task, settings, cache_dir, use_cache, True))
                continue
            except NotCached:
                pass
        pending.append(task)
    pending.sort(key=lambda task: -_COST[task.measure])
    workers = max(1, min(int(workers or os.cpu_count() or 1), len(pending) or 1))
    counts["workers"] = max(counts.get("workers", 0), workers if pending else 0)
    if workers == 1:
        for task in pending:
            finish(_run_task(plant, task, settings, cache_dir, use_cache, False))
    elif pending:
        from pneumo_twin.studies.runner import process_pool

        pool = process_pool(workers)
        try:
            futures = [pool.submit(_pool_task, (plant, task, settings, cache_dir, use_cache))
                       for task in pending]
            for future in concurrent.futures.as_completed(futures):
                finish(future.result())
        finally:
            pool.shutdown(cancel_futures=True)
    return [done[task] for task in tasks]


def _unit_advice(case, results, specific_energy, tariff):
    first = results[0]
    unit = case.unit
    if isinstance(first[1], str):
        return UnitAdvice(case.machine.name, unit.name, unit.load_case, first[1], *([None] * 9))
    base = first[1]
    record = base.record
    mass = (record["chamber_beta_discharged_mass"]
            if case.plant.accounting == "chamber_beta_discharge" else record["supply_mass"])
    energy = cycle_energy(specific_energy, mass)
    projection = project_energy_for(energy, record["period"], case.plant.operation, tariff)
    rows = tuple(measure_row(case, base, outcome, specific_energy, tariff)
                 for _, _, outcome, _ in results)
    return UnitAdvice(case.machine.name, unit.name, unit.load_case, "", energy, mass,
                      record["period"], record["forward_motion_time"],
                      record["backward_motion_time"], record["t_r"], projection.per_year_kwh,
                      projection.cost_per_year,
                      projection.per_year_kwh * tariff.grid_co2_factor, rows)


def advise_unit(plant, machine, unit, settings=None, *, specific_energy, cache_dir=None,
                use_cache=True):
    """The :class:`UnitAdvice` of ``unit`` on ``machine`` (alone there), in this process."""
    import dataclasses

    machine = dataclasses.replace(machine, units=(unit,))
    plant = dataclasses.replace(plant, machines=(machine,))
    settings = settings or AdvisorSettings()
    tariff = plant.tariff or DEFAULT_TARIFF
    tasks = [_Task(machine.name, unit.name, measure) for measure in MEASURES]
    counts = {"simulated": 0, "cached": 0, "simulation_time": 0.0}
    results = _run_tasks(plant, tasks, settings, cache_dir=cache_dir, use_cache=use_cache,
                         workers=1, progress=None, counts=counts, label="advise")
    return _unit_advice(UnitCase(plant, machine, unit, settings), results, specific_energy,
                        tariff)


def advise_plant(plant, settings=None, *, units=None, specific_energy=None,
                 cache_dir=DEFAULT_CACHE_DIR, use_cache=True, workers=None, progress=None):
    """Advise every actuation unit of ``plant`` (or the ``units`` named ``MACHINE/UNIT``).

    Parameters
    ----------
    plant : Plant
    settings : AdvisorSettings, optional
    units : sequence of str, optional
        ``"machine/unit"`` names; default every unit.
    specific_energy : float, optional
        e_m [J/kg]; default the plant's compressor at p_d
        (:func:`pneumo_twin.models.measured.plant_specific_energy`).
    cache_dir : path or None
        The study cache (shared with ``pneumo-twin sweep``); None: none.
    use_cache : bool
        False re-simulates every cycle (refreshing the cache).
    workers : int, optional
        Processes; default the machine's cores.
    progress : callable, optional
        ``progress(done, total, label)``.

    Returns
    -------
    PlantAdvice

    Raises
    ------
    DomainError
        An unknown unit name; bad settings.
    """
    started = time.perf_counter()
    settings = settings or AdvisorSettings()
    if specific_energy is None:
        from pneumo_twin.models.measured import plant_specific_energy

        specific_energy = plant_specific_energy(plant)
    tariff = plant.tariff or DEFAULT_TARIFF
    pairs = plant.units()
    if units:
        names = {f"{m.name}/{u.name}": (m, u) for m, u in pairs}
        for name in units:
            if name not in names:
                raise DomainError("--unit", name, "one of " + ", ".join(names))
        pairs = [names[name] for name in dict.fromkeys(units)]
    tasks = [_Task(m.name, u.name, measure) for m, u in pairs for measure in MEASURES]
    counts = {"simulated": 0, "cached": 0, "simulation_time": 0.0}
    options = dict(cache_dir=cache_dir, use_cache=use_cache, workers=workers,
                   progress=progress, counts=counts)
    results = _run_tasks(plant, tasks, settings, label="advise", **options)
    advices = []
    for index, (machine, unit) in enumerate(pairs):
        mine = results[index * len(MEASURES):(index + 1) * len(MEASURES)]
        advices.append(_unit_advice(UnitCase(plant, machine, unit, settings), mine,
                                    specific_energy, tariff))
    tradeoff = {}
    runnable = [a for a in advices if not a.problem]
    if runnable:
        chosen = max(runnable, key=lambda a: a.energy_per_year_kWh)
        curve = _run_tasks(plant, [_Task(chosen.machine, chosen.unit, "curve")], settings,
                           label="trade-off curve", **options)[0][2]
        tradeoff = {"machine": chosen.machine, "unit": chosen.unit,
                    "supply_pressure_Pa": curve["supply_pressure_Pa"],
                    "energy_per_cycle_J": [cycle_energy(specific_energy, m)
                                           for m in curve["air_mass_kg"]],
                    "cycle_period_s": curve["cycle_period_s"],
                    "forward_motion_time_s": curve["forward_motion_time_s"],
                    "backward_motion_time_s": curve["backward_motion_time_s"]}
    extended = ", ".join(dict.fromkeys(m.name for m, _ in pairs if m.supply_model == "extended"))
    model = MODEL_NOTE + (f"; machines with an extended supply: {extended}" if extended else "")
    stats = {"tasks": len(tasks) + (1 if tradeoff else 0), "simulated": counts["simulated"],
             "cached": counts["cached"], "workers": counts.get("workers", 0),
             "simulation_time_s": counts["simulation_time"],
             "wall_time_s": time.perf_counter() - started}
    return PlantAdvice(
        plant=plant.name, accounting=plant.accounting, specific_energy_J_per_kg=specific_energy,
        price_per_kWh=tariff.price_per_kWh, currency=tariff.currency,
        tariff_source="plant.tariff" if plant.tariff else "default: no plant.tariff in the config",
        grid_co2_factor_kg_per_kWh=tariff.grid_co2_factor,
        max_slowdown_pct=100.0 * settings.max_slowdown, force_margin=settings.force_margin,
        dwell_cut_pct=100.0 * settings.dwell_cut, model=model, units=tuple(advices),
        tradeoff=tradeoff, stats=stats)
