"""Speed of the actuation-unit model against real time and a straightforward scipy baseline.

Offers: ``run(format="table" | "json")``, ``baseline_work_cycle``, ``case_a_unit``.

The case is the paper's case A unit of the default plant (``unit_a``: s_es = 20 %,
t_d = t_s = 0.1 s, isothermal) at v_p = 1 m/s. The model figure is the wall-clock time per
simulated second of ``ActuationUnitModel.advance`` running the work cycle on one core, in
1 s blocks (offline) and in 10 ms blocks (live); the baseline integrates the same equations
(Eq. 1, 6-13, the same laminar regularisation) in the paper's variables with
``scipy.integrate.solve_ivp`` (BDF) and a plain Python right-hand side, phase by phase with
terminal events, the way one would write it first: it is the test suite's oracle,
``tests/reference/paper_model.py``, so the bench needs a source checkout. Numba's warm-up
(compilation, or loading
its cache) is timed apart.

Run as ``python -m pneumo_twin.bench.model_bench [--json]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import math
import sys
import time
from pathlib import Path

__all__ = ["run", "baseline_work_cycle", "case_a_unit"]

_REFERENCE = Path("tests") / "reference" / "paper_model.py"


def case_a_unit(end_stop_pct=20.0, forward_velocity=1.0, dwell_time=0.1):
    """The default plant's case-A unit with the given work cycle, and the plant's ambient.

    Returns
    -------
    tuple
        ``(ActuationUnit, Ambient, supply_pressure [Pa, absolute], supply_temperature [K])``.
    """
    from pneumo_twin.config import default_config_path, load_plant
    from pneumo_twin.models.parameters import WorkCycle

    plant = load_plant(default_config_path())
    machine, unit = next((m, u) for m, u in plant.units() if u.load_case == "A")
    cycle = WorkCycle(end_stop_pct=end_stop_pct, dwell_time=dwell_time,
                      stop_time=unit.work_cycle.stop_time,
                      forward_velocity_target=forward_velocity)
    unit = dataclasses.replace(unit, work_cycle=cycle)
    return unit, plant.ambient, machine.supply_pressure, machine.supply_temperature


def paper_model_module():
    """The test suite's paper-form oracle, ``tests/reference/paper_model.py``, as a module.

    The baseline is the one independent statement of the paper's equations that the tests
    check the compiled model against; the bench times it instead of keeping a second copy.

    Raises
    ------
    DomainError
        When the package does not run from a source checkout (the file is not there).
    """
    for folder in Path(__file__).resolve().parents:
        path = folder / _REFERENCE
        if path.is_file():
            spec = importlib.util.spec_from_file_location("pneumo_twin_paper_model", path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            return module
    from pneumo_twin.errors import DomainError
    raise DomainError("reference", str(_REFERENCE), "a source checkout of pneumo-twin that "
                      "holds it (the bench's baseline lives with the tests)")


def baseline_work_cycle(unit, ambient, supply_pressure, supply_temperature, **options):
    """Work cycles with solve_ivp and the plain Python paper-form right-hand side (baseline).

    ``tests/reference/paper_model.baseline_work_cycle``: same parameters and result.
    """
    return paper_model_module().baseline_work_cycle(unit, ambient, supply_pressure,
                                                    supply_temperature, **options)


def _model_speed(unit, ambient, supply_pressure, supply_temperature, block, simulated,
                 repeats):
    from pneumo_twin.models.actuation_unit import ActuationUnitModel
    from pneumo_twin.models.work_cycle import WorkCycleController

    best = math.inf
    for _ in range(repeats):
        model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure,
                                   supply_temperature=supply_temperature)
        controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
        steps = int(round(simulated / block))
        start = time.perf_counter()
        for _ in range(steps):
            model.advance(block, controller, supply_pressure, supply_temperature)
        best = min(best, (time.perf_counter() - start) / simulated)
    return best, model.counters.copy()


def _model_first_cycle_mass(unit, ambient, supply_pressure, supply_temperature):
    from pneumo_twin.models.actuation_unit import ActuationUnitModel
    from pneumo_twin.models.work_cycle import WorkCycleController

    model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure,
                               supply_temperature=supply_temperature)
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    starts = []
    while len(starts) < 2:
        block = model.advance(1.0, controller, supply_pressure, supply_temperature)
        starts += [e for e in block.events if e.kind == "valve_switch" and e.valve_command > 0]
    return starts[1].totals.since(starts[0].totals).supply_mass


def run(format="table", simulated_seconds=10.0, repeats=3, file=None):
    """Measure and print the model speed, the baseline speed and their ratio.

    Parameters
    ----------
    format : {"table", "json"}
        A readable table, or one JSON object with ``model_s_per_sim_s``,
        ``baseline_s_per_sim_s``, ``real_time_factor``, ``speedup_vs_baseline``,
        ``warmup_s`` and details.
    simulated_seconds : float
        Simulated time of each model timing run [s].
    repeats : int
        Timing runs; the fastest counts.
    file : file-like, optional
        Where to print (stdout).

    Returns
    -------
    dict
        The figures printed.
    """
    if format not in ("table", "json"):
        from pneumo_twin.errors import DomainError
        raise DomainError("format", format, "'table' or 'json'")
    out = file if file is not None else sys.stdout
    start = time.perf_counter()
    from pneumo_twin.models import unit_kernel
    from pneumo_twin.models.actuation_unit import ActuationUnitModel
    from pneumo_twin.models.throttle_target import resolve_velocity_targets
    from pneumo_twin.models.work_cycle import simulate_work_cycle

    unit, ambient, supply_pressure, supply_temperature = case_a_unit()
    import_s = time.perf_counter() - start
    start = time.perf_counter()
    probe = unit
    if probe.throttle_beta.orifice.sonic_conductance is None:
        probe = dataclasses.replace(probe, throttle_beta=dataclasses.replace(
            probe.throttle_beta, orifice=dataclasses.replace(probe.throttle_beta.orifice,
                                                             sonic_conductance=5e-9)))
    ActuationUnitModel(probe, ambient, supply_pressure=supply_pressure).advance(
        1e-3, 1.0, supply_pressure, supply_temperature, output_interval=1e-4)
    warmup_s = time.perf_counter() - start
    cache_hits = int(sum(unit_kernel.advance_kernel.stats.cache_hits.values()))
    start = time.perf_counter()
    unit = resolve_velocity_targets(unit, ambient, supply_pressure=supply_pressure,
                                    supply_temperature=supply_temperature)
    target_s = time.perf_counter() - start
    cycle = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                supply_temperature=supply_temperature, output_interval=None)
    offline, counters = _model_speed(unit, ambient, supply_pressure, supply_temperature, 1.0,
                                     simulated_seconds, repeats)
    live, _ = _model_speed(unit, ambient, supply_pressure, supply_temperature, 0.01,
                           simulated_seconds, repeats)
    start = time.perf_counter()
    baseline = baseline_work_cycle(unit, ambient, supply_pressure, supply_temperature)
    baseline_wall = time.perf_counter() - start
    baseline_s = baseline_wall / baseline["simulated_time"]
    first = _model_first_cycle_mass(unit, ambient, supply_pressure, supply_temperature)
    figures = {
        "case": "A, s_es = 20 %, v_p = 1 m/s, t_d = 0.1 s, isothermal",
        "model_s_per_sim_s": offline,
        "model_live_s_per_sim_s": live,
        "baseline_s_per_sim_s": baseline_s,
        "real_time_factor": 1.0 / offline,
        "real_time_factor_live": 1.0 / live,
        "speedup_vs_baseline": baseline_s / offline,
        "speedup_vs_baseline_live": baseline_s / live,
        "warmup_s": warmup_s,
        "numba_cache_hit": cache_hits > 0,
        "import_s": import_s,
        "target_search_s": target_s,
        "steps_per_sim_s": float(counters[unit_kernel.K_STEPS]) / simulated_seconds,
        "rejected_per_sim_s": float(counters[unit_kernel.K_REJECTED]) / simulated_seconds,
        "beta_orifice_conductance": unit.throttle_beta.orifice.sonic_conductance,
        "periodic_supply_mass_kg": cycle.supply_mass,
        "first_cycle_supply_mass_kg": first,
        "baseline_first_cycle_supply_mass_kg": baseline["supply_mass"][0],
        "baseline_rhs_calls": baseline["rhs_calls"],
        "baseline_method": "scipy solve_ivp BDF, rtol 1e-6, plain Python rhs",
    }
    if format == "json":
        print(json.dumps(figures, indent=2), file=out)
        return figures
    rows = [
        ("case", figures["case"]),
        ("model, 1 s blocks", f"{offline * 1e3:.3f} ms per simulated s "
                              f"({1.0 / offline:.0f}x real time)"),
        ("model, 10 ms blocks", f"{live * 1e3:.3f} ms per simulated s "
                                f"({1.0 / live:.0f}x real time)"),
        ("baseline", f"{baseline_s * 1e3:.1f} ms per simulated s ({figures['baseline_method']})"),
        ("speed-up vs baseline", f"{baseline_s / offline:.0f}x (1 s blocks), "
                                 f"{baseline_s / live:.0f}x (10 ms blocks)"),
        ("numba warm-up", f"{warmup_s:.2f} s ({'cache hit' if cache_hits else 'compiled'})"),
        ("v_p target search", f"{target_s:.2f} s, C_tv,beta = "
                              f"{unit.throttle_beta.orifice.sonic_conductance:.4g} m^3/(s Pa)"),
        ("steps per simulated s", f"{figures['steps_per_sim_s']:.0f} "
                                  f"({figures['rejected_per_sim_s']:.0f} rejected)"),
        ("supply mass, 1st cycle", f"model {first * 1e3:.5f} g, baseline "
                                   f"{baseline['supply_mass'][0] * 1e3:.5f} g "
                                   f"(periodic: {cycle.supply_mass * 1e3:.5f} g)"),
    ]
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}", file=out)
    return figures


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    run("json" if args.json else "table")
    return 0


if __name__ == "__main__":
    sys.exit(main())
