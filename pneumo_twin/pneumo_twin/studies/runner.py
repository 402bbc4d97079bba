"""Many periodic work-cycle simulations: deduplicated, cached on disk, run in parallel.

Offers
------
SimulationSpec
    Everything a periodic simulation depends on: the actuation unit, the ambient, the supply
    and the solver options.
spec_key, code_version
    The cache key of a spec: a SHA-256 of its full configuration and of the simulation code.
simulate_spec
    One periodic work cycle (:func:`pneumo_twin.models.work_cycle.simulate_work_cycle`) turned
    into a JSON-able record: masses, times, velocities, residual pressures, tau_pbeta, t_r,
    the steady-state masses of both accountings, and optionally a time history.
RunStats, run_specs
    Run a list of specs: identical ones once, finished ones from the cache, the rest over a
    process pool, with a progress callback; the stats count what was simulated.
process_pool
    A warm process pool to reuse over many ``run_specs`` calls (a calibration).
DEFAULT_CACHE_DIR
    ``out/cache/sweep`` (relative to the working directory).

Cache
-----
One JSON file per simulation, ``<cache_dir>/<key>.json``, written atomically as soon as the
simulation finishes, so an interrupted run loses only the simulations in flight. The key
covers every field of the unit (its name excepted), the ambient, p_s, T_s, the solver options
and :func:`code_version` (the package version and a hash of the model's source files): a
change of any parameter or of the model reruns exactly the simulations it affects. Results
are passed through JSON in every case, so a cached result and a fresh one are identical.

Parallelism
-----------
``concurrent.futures.ProcessPoolExecutor`` over the machine's cores. On Linux the pool forks
after the parent has loaded numba's compiled kernels (one tiny warm-up simulation), so the
workers start warm; with another start method each worker warms up in its initializer. The
longest simulations (the narrowest throttles) are submitted first.

The core never prints: progress goes through the ``progress(done, total)`` callback.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import json
import multiprocessing
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pneumo_twin import __version__
from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.files import atomic_write_text, source_digest
from pneumo_twin.models.parameters import ActuationUnit, Ambient
from pneumo_twin.physics.constants import GAS_CONSTANT, ISO6358_REFERENCE_DENSITY
from pneumo_twin.warmup import warm_up

__all__ = ["SimulationSpec", "spec_key", "code_version", "simulate_spec", "RunStats",
           "run_specs", "process_pool", "DEFAULT_CACHE_DIR", "TRACE_COLUMNS"]

DEFAULT_CACHE_DIR = Path("out") / "cache" / "sweep"
"""Default cache folder, relative to the working directory."""

TRACE_COLUMNS = ("time", "position", "velocity", "chamber_pressure_alpha",
                 "chamber_pressure_beta")
"""Columns of a result's ``trace`` (units: s from the cycle start, m, m/s, Pa absolute)."""

# Decimals kept in a stored time history: 0.1 us, 0.1 um, 1 um/s, 0.01 Pa.
_TRACE_DECIMALS = {"time": 7, "position": 7, "velocity": 6, "chamber_pressure_alpha": 2,
                   "chamber_pressure_beta": 2}

# Source files whose content defines the simulation results (relative to the package).
_CODE_FILES = ("models/actuation_unit.py", "models/unit_kernel.py", "models/unit_rhs.py",
               "models/rosenbrock.py", "physics/_compiled.py", "models/work_cycle.py",
               "models/parameters.py", "models/throttle_target.py", "physics/chamber.py",
               "physics/components.py", "physics/constants.py", "physics/piston.py",
               "physics/valve_flow.py", "physics/energy.py", "studies/runner.py",
               "validation.py")
_code_version = None


@dataclass(frozen=True)
class SimulationSpec:
    """One periodic work-cycle simulation.

    Attributes
    ----------
    unit : ActuationUnit
        The unit, its work cycle included (velocity targets are resolved by the run).
    ambient : Ambient
        p_a, absolute [Pa], and T_a [K].
    supply_pressure : float
        Constant p_s at the valve inlet, absolute [Pa].
    supply_temperature : float
        T_s [K].
    orifice_in_parallel : bool
        Throttle orifices also pass inflow; False is the paper's Eq. 12.
    trace_interval : float or None
        Sampling interval of the stored time history [s]; None stores none.
    relative_tolerance : float
        Integrator tolerance [-].
    cycle_tolerance : float
        Periodicity tolerance [-].
    return_supply_pressure : float or None
        p_s of the return side alone (a second regulator), absolute [Pa]; None: the same
        ``supply_pressure`` for both sides.
    """

    unit: ActuationUnit
    ambient: Ambient
    supply_pressure: float
    supply_temperature: float
    orifice_in_parallel: bool = False
    trace_interval: float | None = None
    relative_tolerance: float = 1e-5
    cycle_tolerance: float = 1e-4
    return_supply_pressure: float | None = None

    def canonical(self):
        """The configuration as plain JSON types, the unit's name left out."""
        document = dataclasses.asdict(self)
        document["unit"].pop("name", None)
        return document


def code_version():
    """``'<package version>+<12 hex digits>'``: the hash of the simulation's source files."""
    global _code_version
    if _code_version is None:
        digest = source_digest(Path(__file__).resolve().parents[1], _CODE_FILES)
        _code_version = f"{__version__}+{digest[:12]}"
    return _code_version


def spec_key(spec):
    """Cache key of a spec: SHA-256 hex of its canonical JSON and :func:`code_version`."""
    text = json.dumps({"spec": spec.canonical(), "code": code_version()}, sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def simulate_spec(spec):
    """Simulate one spec to its periodic cycle and summarise it.

    Parameters
    ----------
    spec : SimulationSpec

    Returns
    -------
    dict
        JSON-able: ``chamber_beta_discharged_mass``, ``supply_mass`` [kg];
        ``steady_state_mass`` with both accountings [kg]; ``max_forward_velocity``,
        ``max_backward_velocity`` [m/s]; ``residual_chamber_pressure_beta`` (end of dwell),
        ``start_chamber_pressure_beta`` (forward switch), Pa absolute; ``period`` and the
        four phase durations [s]; ``beta_orifice_conductance`` [m^3/(s Pa)]; ``tau_pbeta``
        [s]; ``t_r`` [-]; ``cycles``; ``elapsed`` (CPU wall time of the run [s]); ``trace``
        (columns ``TRACE_COLUMNS``) when the spec asks for one.

    Raises
    ------
    SimulationError, DomainError
        From the model.
    """
    from pneumo_twin.models.throttle_target import resolve_unit
    from pneumo_twin.models.work_cycle import simulate_work_cycle
    from pneumo_twin.physics.energy import steady_state_air_mass, unit_time_ratio

    started = time.perf_counter()
    unit = resolve_unit(spec.unit, spec.ambient, supply_pressure=spec.supply_pressure,
                        supply_temperature=spec.supply_temperature,
                        relative_tolerance=spec.relative_tolerance,
                        orifice_in_parallel=spec.orifice_in_parallel)
    result = simulate_work_cycle(
        unit, spec.ambient, supply_pressure=spec.supply_pressure,
        supply_temperature=spec.supply_temperature, tolerance=spec.cycle_tolerance,
        output_interval=spec.trace_interval, relative_tolerance=spec.relative_tolerance,
        orifice_in_parallel=spec.orifice_in_parallel,
        return_supply_pressure=spec.return_supply_pressure)
    elapsed = time.perf_counter() - started
    unit = result.unit
    temperature = spec.ambient.temperature
    orifice = unit.throttle_beta.orifice.sonic_conductance
    tau, t_r = unit_time_ratio(unit, temperature, orifice_conductance=orifice)
    steady = {accounting: steady_state_air_mass(unit, spec.supply_pressure,
                                                spec.ambient.pressure, temperature,
                                                accounting=accounting)
              for accounting in ("supply_port", "chamber_beta_discharge")}
    record = {
        "unit": spec.unit.name,
        "chamber_beta_discharged_mass": result.chamber_beta_discharged_mass,
        "supply_mass": result.supply_mass,
        "steady_state_mass": steady,
        "max_forward_velocity": result.max_forward_velocity,
        "max_backward_velocity": result.max_backward_velocity,
        "residual_chamber_pressure_beta": result.residual_chamber_pressure_beta,
        "residual_chamber_pressure_alpha": result.residual_chamber_pressure_alpha,
        "start_chamber_pressure_beta": float(result.events[0].state[7]),
        "period": result.period,
        "forward_motion_time": result.forward_motion_time,
        "dwell_time": result.dwell_time,
        "backward_motion_time": result.backward_motion_time,
        "stop_time": result.stop_time,
        "beta_orifice_conductance": orifice,
        "alpha_orifice_conductance": unit.throttle_alpha.orifice.sonic_conductance,
        "tau_pbeta": tau,
        "t_r": t_r,
        "cycles": result.cycles,
        "conservation_residual": result.conservation_residual,
        "elapsed": elapsed,
    }
    if spec.trace_interval is not None and len(result.samples):
        record["trace"] = {name: np.round(result.column(name), _TRACE_DECIMALS[name]).tolist()
                           for name in TRACE_COLUMNS}
    return record


@dataclass(frozen=True)
class RunStats:
    """What :func:`run_specs` did.

    Attributes
    ----------
    requested : int
        Specs given (duplicates included).
    distinct : int
        Distinct configurations among them.
    cached : int
        Distinct ones read from the cache.
    simulated : int
        Distinct ones simulated in this run.
    failed : int
        Simulations that raised (not cached).
    workers : int
        Processes used for the simulations (1: in-process).
    wall_time : float
        Wall-clock time of the whole call [s].
    simulation_time : float
        Sum of the simulations' own run times [s].
    """

    requested: int
    distinct: int
    cached: int
    simulated: int
    failed: int
    workers: int
    wall_time: float
    simulation_time: float

    def as_dict(self):
        """The stats as a plain dict."""
        return dataclasses.asdict(self)


def _worker(spec, key=None, cache_path=None):
    """Simulate ``spec``; write its cache entry when ``cache_path`` is given (and the run
    succeeded); return the result as JSON text (one serialisation, done in the worker)."""
    try:
        result = simulate_spec(spec)
    except (SimulationError, DomainError) as error:
        return json.dumps({"unit": spec.unit.name, "error": f"{type(error).__name__}: {error}"})
    text = json.dumps(result, separators=(",", ":"))
    if cache_path is not None:
        write_cache_entry(Path(cache_path), key, spec, text, code_version())
    return text


def _warm_up():
    """Load numba's compiled unit kernel (cache) in a worker: ``warmup.warm_up``."""
    warm_up(supply=False, clear_stale=False)


def _estimated_cost(spec):
    """Rough simulated time of a spec [s]: motions at the choked meter-out speed."""
    unit = spec.unit
    speeds = []
    for throttle, area in ((unit.throttle_beta, unit.cylinder.area_beta),
                           (unit.throttle_alpha, unit.cylinder.area_alpha)):
        conductance = throttle.orifice.sonic_conductance or 5e-9
        speeds.append(conductance * ISO6358_REFERENCE_DENSITY * GAS_CONSTANT
                      * spec.ambient.temperature / area)
    cycle = unit.work_cycle
    return (unit.stroke / speeds[0] + unit.stroke / speeds[1] + cycle.dwell_time
            + cycle.stop_time)


def read_cache_entry(path, version):
    """The cached result at ``path``, or None if absent, unreadable or of another ``version``."""
    try:
        with open(path, encoding="utf-8") as handle:
            record = json.load(handle)
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("code_version") != version:
        return None
    return record.get("result")


def write_cache_entry(path, key, spec, result_text, version):
    """Write the cache entry of ``key`` (``result_text`` already JSON) atomically
    (temporary file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    head = json.dumps({"key": key, "code_version": version, "spec": spec.canonical()},
                      separators=(",", ":"), default=str)
    atomic_write_text(path, head[:-1] + ',"result":' + result_text + "}")


def process_pool(workers=None):
    """A process pool whose workers have numba's kernels loaded.

    Parameters
    ----------
    workers : int, optional
        Processes; default ``os.cpu_count()``.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
    """
    workers = max(1, int(workers or os.cpu_count() or 1))
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods:
        _warm_up()  # the forked workers inherit the loaded kernels
        return concurrent.futures.ProcessPoolExecutor(
            max_workers=workers, mp_context=multiprocessing.get_context("fork"))
    return concurrent.futures.ProcessPoolExecutor(max_workers=workers, initializer=_warm_up)


def run_specs(specs, *, cache_dir=DEFAULT_CACHE_DIR, use_cache=True, workers=None,
              progress=None, executor=None):
    """Simulate ``specs`` (each distinct configuration once), through the cache.

    Parameters
    ----------
    specs : sequence of SimulationSpec
    cache_dir : str or os.PathLike or None
        Folder of the result cache; None: no cache at all (neither read nor written).
    use_cache : bool
        False simulates every distinct spec even when a cached result exists (and refreshes
        the cache with the new results).
    workers : int, optional
        Processes; default ``os.cpu_count()``. 1 runs in this process.
    progress : callable, optional
        ``progress(done, total)`` after each finished simulation (total = simulations to
        run) and once before the first.
    executor : concurrent.futures.Executor, optional
        A pool to reuse across calls (e.g. :func:`process_pool`); ``workers`` then only
        sets what the stats report.

    Returns
    -------
    results : list of dict
        One per spec, in order (identical specs share one dict): the records of
        :func:`simulate_spec`, or ``{"unit": ..., "error": message}`` for a failed run.
    stats : RunStats
    """
    started = time.perf_counter()
    specs = list(specs)
    keys = [spec_key(spec) for spec in specs]
    distinct = dict(zip(keys, specs))
    cache = None if cache_dir is None else Path(cache_dir)
    done, todo = {}, []
    for key in distinct:
        cached = (read_cache_entry(cache / f"{key}.json", code_version())
                  if (cache is not None and use_cache) else None)
        if cached is not None:
            done[key] = cached
        else:
            todo.append(key)
    todo.sort(key=lambda key: -_estimated_cost(distinct[key]))
    workers = max(1, int(workers or os.cpu_count() or 1))
    workers = min(workers, max(1, len(todo)))
    failed = 0
    simulation_time = 0.0
    if progress:
        progress(0, len(todo))

    def finish(key, text, count):
        nonlocal failed, simulation_time
        result = json.loads(text)
        done[key] = result
        if "error" in result:
            failed += 1
        else:
            simulation_time += result["elapsed"]
        if progress:
            progress(count, len(todo))

    def arguments(key):
        return distinct[key], key, None if cache is None else str(cache / f"{key}.json")

    if executor is None and workers == 1:
        for count, key in enumerate(todo, start=1):
            finish(key, _worker(*arguments(key)), count)
    elif todo:
        pool = executor if executor is not None else process_pool(workers)
        try:
            futures = {pool.submit(_worker, *arguments(key)): key for key in todo}
            for count, future in enumerate(concurrent.futures.as_completed(futures), start=1):
                finish(futures[future], future.result(), count)
        finally:
            if executor is None:
                pool.shutdown(cancel_futures=True)
    stats = RunStats(requested=len(specs), distinct=len(distinct),
                     cached=len(distinct) - len(todo), simulated=len(todo), failed=failed,
                     workers=workers if todo else 0,
                     wall_time=time.perf_counter() - started, simulation_time=simulation_time)
    return [done[key] for key in keys], stats
