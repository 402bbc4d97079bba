"""How much the extended model's result depends on its numerics: the pipe grid and the filter.

Offers
------
grid_study, network_timing, recommended_grid, GRID_STUDY_SPACINGS, LIVE_ERROR_LIMIT_PCT, LIVE_TICK
    The per-cycle air mass of a case on several pipe grids (CFL-matched time steps), its error
    against 10 mm and against the finest grid, and the cost of the supply network's advance
    at each grid (inside the co-simulation, and for the live machine under a replayed draw).
filter_study, FILTER_STUDY_TIMES
    The same cases with other time constants of the ``filter`` coupling's supply-pressure
    filter.

Re-exported by :mod:`pneumo_twin.studies.extended`. All pressures absolute [Pa].
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.coupling import (DEFAULT_COUPLING_INTERVAL, DEFAULT_SUPPLY_FILTER_TIME,
                                         supply_time_step)
from pneumo_twin.studies.extended_cache import DEFAULT_CACHE_DIR, raise_failures, run_extended
from pneumo_twin.studies.extended_cases import (EXTENDED_CASES, PAPER_GRID_SPACING,
                                                parse_case_label)
from pneumo_twin.studies.extended_comparison import accounted_mass
from pneumo_twin.studies.extended_run import (RAW_TRACE_INTERVAL, relative_change,
                                              extended_specs)

__all__ = ["GRID_STUDY_SPACINGS", "LIVE_ERROR_LIMIT_PCT", "LIVE_TICK", "FILTER_STUDY_TIMES",
           "network_timing", "recommended_grid", "grid_study", "filter_study", "line_ringing"]

GRID_STUDY_SPACINGS = (0.04, 0.02, 0.01, 0.005)
"""Grids of the grid study [m], coarse to fine; the finest is the reference."""

FILTER_STUDY_TIMES = (0.01, 0.025, 0.05, 0.1, 0.2)
"""Time constants of the supply-pressure filter in :func:`filter_study` [s]."""

LIVE_ERROR_LIMIT_PCT = 0.5
"""Largest per-cycle air-mass error [%] a live grid may have against the finest grid."""

LIVE_TICK = 0.02
"""Tick of the distribution node [s] (its default rate, 50 Hz): the network advances this
long per call, with one draw value per supply step."""


def network_timing(machine, draw, *, draw_interval, grid_spacing, distribution_pressure,
                   ambient, tick=LIVE_TICK, duration=None, repeats=2):
    """Time a machine's supply network alone under a replayed draw, as the distribution node
    advances it live.

    Parameters
    ----------
    machine : Machine
        Its extended supply (all its units' supply pipes).
    draw : array_like, shape (n,)
        One unit's draw at its valve inlet per block of ``draw_interval`` [kg/s] (a periodic
        record); unit j of the machine gets it shifted by j n / n_units blocks.
    draw_interval : float
        Block length of the record [s] (the coupling interval, the node's sample period).
    grid_spacing : float
        Pipe cell width [m]; the time step is ``supply_time_step(grid_spacing, draw_interval)``.
    distribution_pressure : float
        p_d, absolute [Pa].
    ambient : Ambient
    tick : float
        Network time advanced per call [s], a whole number of ``draw_interval`` (the node's
        tick, 20 ms); the draws are passed per supply step, as the node does.
    duration : float, optional
        Replayed time [s]; default the record's length.
    repeats : int
        Replays; the fastest is reported (the machine is shared: the slowest is noise).

    Returns
    -------
    dict
        ``grid_spacing`` [m], ``time_step`` [s], ``cells``, ``units``, ``simulated`` [s],
        ``wall``, ``cpu`` [s] of the advances (best replay), ``real_time_factor`` =
        simulated / wall [-] (above 1: faster than real time), ``real_time_factor_cpu`` =
        simulated / cpu [-] (the same on an idle core) and ``cpu_per_simulated_second`` =
        cpu / simulated [-].

    Notes
    -----
    The numba kernels are loaded by a short run before the first replay.
    """
    from pneumo_twin.models.supply_network import SupplyNetwork

    draw = np.asarray(draw, dtype=float)
    step = supply_time_step(grid_spacing, draw_interval)
    steps = int(round(draw_interval / step))
    per_tick = max(1, int(round(tick / draw_interval)))
    machine = dataclasses.replace(machine, supply_model="extended")
    count = len(machine.units)
    total = len(draw) if duration is None else int(round(duration / draw_interval))
    ticks = max(1, total // per_tick)
    shifts = [j * len(draw) // count for j in range(count)]
    flows = [np.repeat(np.roll(draw, -shift), steps) for shift in shifts]
    length = len(draw) * steps
    best_wall = best_cpu = math.inf
    cells = 0
    for replay in range(max(1, int(repeats)) + 1):
        supply = SupplyNetwork(machine, distribution_pressure=distribution_pressure,
                               ambient=ambient, grid_spacing=grid_spacing, time_step=step)
        cells = supply.cell_count
        wall = cpu = 0.0
        for n in range(ticks if replay else 2):       # replay 0: warm-up
            first = (n * per_tick * steps) % length
            index = (first + np.arange(per_tick * steps)) % length
            chunk = [flow[index] for flow in flows]
            w, c = time.perf_counter(), time.process_time()
            supply.advance(per_tick * steps * step, chunk)
            wall += time.perf_counter() - w
            cpu += time.process_time() - c
        if replay:
            best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
    simulated = ticks * per_tick * steps * step
    return {"grid_spacing": float(grid_spacing), "time_step": float(step), "cells": int(cells),
            "units": count, "simulated": simulated, "wall": best_wall, "cpu": best_cpu,
            "real_time_factor": simulated / best_wall if best_wall else math.inf,
            "real_time_factor_cpu": simulated / best_cpu if best_cpu else math.inf,
            "cpu_per_simulated_second": best_cpu / simulated}


def _interp_error(trace, reference):
    """RMS and max |difference| of the valve-inlet pressure of the last cycle [Pa]."""
    start = trace["cycle_starts"][-1]
    end = min(trace["cycle_end"] - start,
              reference["cycle_end"] - reference["cycle_starts"][-1])
    base = np.arange(0.0, end, RAW_TRACE_INTERVAL)
    own = np.interp(base, np.asarray(trace["raw_time"]) - start, trace["supply_pressure"])
    ref_start = reference["cycle_starts"][-1]
    theirs = np.interp(base, np.asarray(reference["raw_time"]) - ref_start,
                       reference["supply_pressure"])
    difference = own - theirs
    return float(np.sqrt(np.mean(difference ** 2))), float(np.abs(difference).max())


def recommended_grid(rows, limit_pct=LIVE_ERROR_LIMIT_PCT):
    """The coarsest grid whose per-cycle masses (both accountings) stay within ``limit_pct``
    of the finest grid [m], or None."""
    fine = [row for row in rows if row["error_vs_finest_max_pct"] is not None
            and row["error_vs_finest_max_pct"] < limit_pct]
    return max((row["grid_spacing_m"] for row in fine), default=None)


def grid_study(plant, label="A_331", spacings=GRID_STUDY_SPACINGS, *,
               cache_dir=DEFAULT_CACHE_DIR, use_cache=True, workers=None, progress=None,
               live_machine=None, timing=True, **options):
    """The per-cycle air mass of one case with the extended model on several grids.

    Parameters
    ----------
    plant : Plant
    label : str
        The case (default A_331).
    spacings : sequence of float
        Grids [m]; the finest is the reference, and 0.01 m (the paper's) a second one when
        present. Each runs with its CFL-matched time step
        (:func:`~pneumo_twin.models.coupling.supply_time_step`).
    cache_dir, use_cache, workers, progress
        As :func:`run_extended`.
    live_machine : Machine, optional
        The machine whose network :func:`network_timing` times at each grid under the case's
        replayed draw (default the plant's first machine, as the distribution node runs it).
    timing : bool
        Run :func:`network_timing` (not cached: a measurement).
    **options
        Further :class:`ExtendedSpec` fields.

    Returns
    -------
    dict
        ``case``, ``reference_grid_spacing_m``, ``rows`` (per grid: ``grid_spacing_m``,
        ``time_step_s``, ``cells``, ``cycles``, ``supply_port_mass_kg``,
        ``chamber_beta_mass_kg`` (periodic cycle), ``jitter_pct`` (largest change between the
        last two cycles), ``error_vs_10mm_*_pct`` and ``error_vs_finest_*_pct`` for both
        accountings (signed) and ``error_vs_finest_max_pct`` (largest |.|),
        ``p_s_rms_difference_Pa``, ``p_s_max_difference_Pa`` (valve-inlet pressure of the
        periodic cycle against the finest grid), ``p_s_min_Pa``, ``p_s_max_Pa``, the network
        cost inside the co-simulation ``cosim_network_cpu_per_s``,
        ``cosim_network_real_time_factor``, ``cosim_cpu_per_s`` (whole co-simulation), and
        with ``timing`` the live machine's ``live_*`` figures of :func:`network_timing`),
        ``recommended_grid_spacing_m`` (:func:`recommended_grid`), ``limit_pct``,
        ``records`` (the raw extended records), ``stats``.
    """
    cycle = parse_case_label(label)
    spacings = sorted({float(s) for s in spacings}, reverse=True)
    if not spacings:
        raise DomainError("spacings", spacings, "at least one grid spacing [m]")
    built = [spec for dx in spacings
             for _, spec in extended_specs(plant, [cycle], grid_spacing=dx, **options)]
    records, stats = run_extended(built, cache_dir=cache_dir, use_cache=use_cache,
                                  workers=workers, progress=progress)
    raise_failures(records)
    finest = records[-1]
    paper = next((r for r in records if abs(r["grid_spacing"] - PAPER_GRID_SPACING) < 1e-12),
                 None)
    keys = (("supply_port", "supply_port_mass"), ("chamber_beta", "chamber_beta_vented_mass"))

    def error(record, reference, key):
        if reference is None:
            return None
        return 100.0 * (record[key] / reference[key] - 1.0)

    machine = live_machine if live_machine is not None else plant.machines[0]
    draw = np.asarray(finest["trace"]["draw"][1:])
    rows = []
    for record in records:
        row = {"grid_spacing_m": record["grid_spacing"], "time_step_s": record["time_step"],
               "cells": record["cells"], "cycles": record["cycles"],
               "supply_port_mass_kg": record["supply_port_mass"],
               "chamber_beta_mass_kg": record["chamber_beta_vented_mass"]}
        last, before = record["per_cycle"][-1], record["per_cycle"][-2]
        row["jitter_pct"] = 100.0 * max(relative_change(last[k], before[k]) for k in
                                        ("supply_port_mass", "chamber_beta_vented_mass"))
        for name, key in keys:
            row[f"error_vs_10mm_{name}_pct"] = error(record, paper, key)
            row[f"error_vs_finest_{name}_pct"] = error(record, finest, key)
        row["error_vs_finest_max_pct"] = max(abs(row[f"error_vs_finest_{n}_pct"])
                                             for n, _ in keys)
        rms, worst = _interp_error(record["trace"], finest["trace"])
        row["p_s_rms_difference_Pa"], row["p_s_max_difference_Pa"] = rms, worst
        row["p_s_min_Pa"], row["p_s_max_Pa"] = record["p_s_min"], record["p_s_max"]
        row["cosim_network_cpu_per_s"] = record["network_cpu"] / record["network_simulated"]
        row["cosim_network_real_time_factor"] = (record["network_simulated"]
                                                 / record["network_wall"])
        row["cosim_cpu_per_s"] = record["elapsed_cpu"] / record["duration"]
        if timing:
            live = network_timing(machine, draw, draw_interval=record["coupling_interval"],
                                  grid_spacing=record["grid_spacing"],
                                  distribution_pressure=plant.distribution_pressure,
                                  ambient=plant.ambient)
            row.update({f"live_{k}": v for k, v in live.items() if k != "grid_spacing"})
        rows.append(row)
    return {"case": cycle.label, "reference_grid_spacing_m": finest["grid_spacing"],
            "live_machine": machine.name if timing else None,
            "live_units": len(machine.units) if timing else None,
            "rows": rows, "recommended_grid_spacing_m": recommended_grid(rows),
            "limit_pct": LIVE_ERROR_LIMIT_PCT, "records": records, "stats": stats}


# --- filter study -----------------------------------------------------------------------------

def filter_study(plant, cases=EXTENDED_CASES, filter_times=FILTER_STUDY_TIMES, *,
                 accounting="chamber_beta_discharge", specific_energy=None,
                 grid_spacing=PAPER_GRID_SPACING, cache_dir=DEFAULT_CACHE_DIR, use_cache=True,
                 workers=None, progress=None, **options):
    """E_c of the extended model at several supply-filter time constants.

    Parameters
    ----------
    plant : Plant
    cases : iterable of str
    filter_times : sequence of float
        Time constants of the coupling's valve-inlet pressure filter [s].
    accounting, specific_energy, grid_spacing, cache_dir, use_cache, workers, progress
        As :func:`run_comparison`.

    Returns
    -------
    list of dict
        Per case and time constant: ``case``, ``supply_filter_time_s``, ``air_mass_kg``,
        ``E_c_J``, ``supply_port_mass_kg``, ``p_s_held_min_Pa``, ``change_vs_default_pct``
        (against machine.py's default time constant, None when it is not among them).
    """
    from pneumo_twin.studies.paper_sweep import specific_energy_of

    cycles = [parse_case_label(case) for case in cases]
    if specific_energy is None:
        specific_energy = specific_energy_of(plant)
    built = [(cycle, tau, spec) for cycle in cycles for tau in filter_times
             for _, spec in extended_specs(plant, [cycle], grid_spacing=grid_spacing,
                                           coupling="filter",
                                           coupling_interval=DEFAULT_COUPLING_INTERVAL,
                                           supply_filter_time=float(tau),
                                           **options)]
    records, _ = run_extended([spec for *_, spec in built], cache_dir=cache_dir,
                              use_cache=use_cache, workers=workers, progress=progress)
    raise_failures(records)
    rows = []
    for (cycle, tau, _), record in zip(built, records):
        mass = accounted_mass(record, accounting, "extended")
        rows.append({"case": cycle.label, "supply_filter_time_s": float(tau),
                     "air_mass_kg": mass, "E_c_J": specific_energy * mass,
                     "supply_port_mass_kg": record["supply_port_mass"],
                     "p_s_held_min_Pa": record["p_s_held_min"]})
    for row in rows:
        default = [r for r in rows if r["case"] == row["case"]
                   and abs(r["supply_filter_time_s"] - DEFAULT_SUPPLY_FILTER_TIME) < 1e-12]
        row["change_vs_default_pct"] = (100.0 * (row["E_c_J"] / default[0]["E_c_J"] - 1.0)
                                        if default else None)
    return rows


def line_ringing(plant, *, duration, settled=0.5, grid_spacing=None, coupling_interval=None,
                 wave_hold="first_order"):
    """Ringing of the line coupling's wave pressure at each unit's valve inlet.

    Runs the plant's first machine for ``duration`` [s] and returns ``(block [s], ringing
    [Pa] per unit, drawn mass [kg] per unit name)``: the ringing is the rms deviation of the
    wave pressure from its 10 ms moving mean after ``settled`` [s] (the block study of
    ``docs/extended.md``, "The block").
    """
    from pneumo_twin.models.coupling import DEFAULT_GRID_SPACING
    from pneumo_twin.models.machine import MachineCoSimulation

    simulation = MachineCoSimulation(
        plant, plant.machines[0], history_interval=None, coupling_interval=coupling_interval,
        grid_spacing=DEFAULT_GRID_SPACING if grid_spacing is None else grid_spacing,
        wave_hold=wave_hold)
    waves = []
    while simulation.time < duration - 1e-9:
        simulation.advance(simulation.coupling_interval)
        waves.append(simulation.supply.line_coupling_state()[0].copy())
    waves = np.array(waves)
    times = simulation.coupling_interval * np.arange(1, len(waves) + 1)
    width = max(1, int(round(0.01 / simulation.coupling_interval)))
    kernel = np.ones(width) / width
    ringing = []
    for column in waves.T:
        deviation = (column - np.convolve(column, kernel, mode="same"))[width:-width]
        ringing.append(float(deviation[times[width:-width] > settled].std()))
    drawn = {name: model.totals.supply_mass
             for name, model in zip(simulation.unit_names, simulation.models)}
    return simulation.coupling_interval, np.array(ringing), drawn
