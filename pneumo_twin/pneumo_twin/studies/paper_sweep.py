"""The paper's case studies as one sweep: 81 work cycles, their rows, findings and extensions.

Offers
------
CSV_COLUMNS
    The per-simulation columns of ``pneumo-twin sweep --format csv``.
specific_energy_of
    e_m [J/kg] of a plant's compressor at its distribution pressure (Eq. 30), as
    ``pneumo-twin assess`` computes it.
paper_specs
    ``[(CaseCycle, SimulationSpec)]`` for work cycles of the paper (or any CaseCycle).
result_row
    One result row: the CSV columns plus the simulated peak velocity, residual pressure, the
    paper's value and the error (case A) and more.
SweepOutcome, run_paper_sweep
    Build, run (cached, parallel) and tabulate the paper's sets for cases A, B, C.
HEAT_CASES, heat_specs, heat_comparison
    Isothermal against adiabatic E_c for A_331, B_111, C_231 (the paper's Figure 19).
dense_cycles, run_dense_sweep
    Beyond the paper: case A on an N x N grid of t_d and velocity label at each end-stop.
threshold_time_ratio, largest_overestimation, collapse_spread
    The findings: the t_r above which E_r = 1 within a tolerance, the largest overestimation
    of the steady-state method 100 (E_ss - E_c) / E_c, and how far t_r alone collapses E_r.

Energies
--------
E_c = e_m m_c (Eq. 31) with m_c per the accounting: ``chamber_beta_discharge`` (the air
discharged by chamber beta per cycle: what the paper's tables count, and the sweep's default)
or ``supply_port`` (the air drawn at the directional valve's inlet, section E: the product
default). E_ss = e_m m_ss with the steady-state mass of the same accounting
(:func:`pneumo_twin.physics.energy.steady_state_air_mass`), E_r = E_c / E_ss. e_m comes from
the plant's compressor at p_d. The supply is the machine's constant p_s (the paper's DTVA
model of Section 3).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.paper_cases import (LOAD_CASES, CaseCycle, case_cycles, case_units,
                                            paper_value)
from pneumo_twin.physics.energy import ACCOUNTINGS
from pneumo_twin.studies.runner import DEFAULT_CACHE_DIR, SimulationSpec, run_specs

__all__ = ["CSV_COLUMNS", "specific_energy_of", "paper_specs", "result_row", "SweepOutcome",
           "run_paper_sweep", "HEAT_CASES", "heat_comparison", "dense_cycles",
           "run_dense_sweep", "heat_specs", "threshold_time_ratio", "largest_overestimation",
           "collapse_spread", "TRACE_INTERVAL"]

CSV_COLUMNS = ("case", "set", "i", "j", "k", "end_stop_pct", "v_p_m_s", "dwell_s",
               "air_mass_kg", "E_c_J", "E_ss_J", "E_r", "tau_pbeta_s", "t_r")
"""Columns of the per-simulation CSV, in order (``v_p_m_s`` is the paper's velocity label)."""

TRACE_INTERVAL = 2e-3
"""Sampling interval of the stored time histories of the paper's cycles [s]."""

HEAT_CASES = (("A", 3, 3, 1), ("B", 1, 1, 1), ("C", 2, 3, 1))
"""(case, i, j, k) of the paper's Figure 19: A_331, B_111, C_231."""


def specific_energy_of(plant):
    """e_m = P_spec / rho_1 of the plant's compressor at p_d, paper Eq. 30 [J/kg]."""
    from pneumo_twin.models.measured import plant_specific_energy

    return plant_specific_energy(plant)


def paper_specs(plant, cycles, *, trace_interval=TRACE_INTERVAL, heat_mode=None,
                orifice_in_parallel=False):
    """The simulation of each work cycle, built from the plant's unit of its load case.

    Parameters
    ----------
    plant : Plant
        Its units give each load case's parameters (:func:`case_units`), its machines p_s
        and T_s, its ambient p_a and T_a.
    cycles : iterable of CaseCycle
    trace_interval : float or None
        Sampling interval of the stored time history [s].
    heat_mode : str, optional
        Override the units' heat exchange (``"isothermal"``, ``"adiabatic"``).
    orifice_in_parallel : bool
        Throttle orifices also pass inflow (False: the paper's Eq. 12).

    Returns
    -------
    list of (CaseCycle, SimulationSpec)
    """
    built = []
    for cycle, unit, machine in case_units(plant, cycles):
        if heat_mode is not None:
            unit = dataclasses.replace(unit, heat_exchange=dataclasses.replace(
                unit.heat_exchange, mode=heat_mode))
        built.append((cycle, SimulationSpec(
            unit=unit, ambient=plant.ambient, supply_pressure=machine.supply_pressure,
            supply_temperature=machine.supply_temperature,
            orifice_in_parallel=orifice_in_parallel, trace_interval=trace_interval)))
    return built


def _error_pct(model, paper):
    return None if paper is None else 100.0 * (model / paper - 1.0)


def result_row(cycle, result, *, accounting, specific_energy):
    """One row of the sweep: the ``CSV_COLUMNS`` and extra keys.

    Parameters
    ----------
    cycle : CaseCycle
    result : dict
        A record of :func:`pneumo_twin.studies.runner.simulate_spec`.
    accounting : {"chamber_beta_discharge", "supply_port"}
    specific_energy : float
        e_m [J/kg].

    Returns
    -------
    dict
        The CSV columns (SI units: kg, J, s, m/s, %) and ``label``, ``accounting``,
        ``v_p_simulated_m_s`` (the simulated peak forward velocity),
        ``v_back_simulated_m_s``, ``residual_beta_pressure_Pa``, ``start_beta_pressure_Pa``,
        ``period_s``, ``forward_motion_time_s``, ``supply_port_mass_kg``,
        ``chamber_beta_mass_kg``, ``beta_orifice_conductance_m3_s_Pa``, ``cycles`` and, for
        case A, ``paper_E_c_J``, ``paper_t_r``, ``E_c_error_pct``, ``t_r_error_pct`` (None
        where the paper gives nothing).
    """
    if accounting not in ACCOUNTINGS:
        raise DomainError("accounting", accounting, "one of " + ", ".join(ACCOUNTINGS))
    if "error" in result:
        raise SimulationError(f"{cycle.label}: {result['error']}")
    mass = (result["chamber_beta_discharged_mass"] if accounting == "chamber_beta_discharge"
            else result["supply_mass"])
    steady = result["steady_state_mass"][accounting]
    energy = specific_energy * mass
    steady_energy = specific_energy * steady
    paper_energy = paper_value(cycle, "E_c") if cycle.set else None
    paper_ratio = paper_value(cycle, "t_r") if cycle.set else None
    if accounting != "chamber_beta_discharge":
        paper_energy = None  # the paper's E_c counts chamber beta's discharge only
    return {
        "case": cycle.case, "set": cycle.set, "i": cycle.i, "j": cycle.j, "k": cycle.k,
        "end_stop_pct": cycle.end_stop_pct, "v_p_m_s": cycle.velocity_label,
        "dwell_s": cycle.dwell_time, "air_mass_kg": mass, "E_c_J": energy,
        "E_ss_J": steady_energy, "E_r": energy / steady_energy,
        "tau_pbeta_s": result["tau_pbeta"], "t_r": result["t_r"],
        "label": cycle.label, "accounting": accounting,
        "v_p_simulated_m_s": result["max_forward_velocity"],
        "v_back_simulated_m_s": result["max_backward_velocity"],
        "residual_beta_pressure_Pa": result["residual_chamber_pressure_beta"],
        "start_beta_pressure_Pa": result["start_chamber_pressure_beta"],
        "period_s": result["period"], "forward_motion_time_s": result["forward_motion_time"],
        "supply_port_mass_kg": result["supply_mass"],
        "chamber_beta_mass_kg": result["chamber_beta_discharged_mass"],
        "beta_orifice_conductance_m3_s_Pa": result["beta_orifice_conductance"],
        "cycles": result["cycles"],
        "paper_E_c_J": paper_energy, "paper_t_r": paper_ratio,
        "E_c_error_pct": _error_pct(energy, paper_energy),
        "t_r_error_pct": _error_pct(result["t_r"], paper_ratio),
    }


@dataclass(frozen=True)
class SweepOutcome:
    """Rows, raw results and run statistics of a sweep.

    Attributes
    ----------
    rows : list of dict
        :func:`result_row` per work cycle, in the paper's order (duplicates included).
    cycles : list of CaseCycle
    results : list of dict
        The raw records, aligned with ``cycles``.
    stats : RunStats
    specific_energy : float
        e_m [J/kg].
    accounting : str
    """

    rows: list
    cycles: list
    results: list
    stats: object
    specific_energy: float
    accounting: str


def _failures(cycles, results):
    failed = [f"{cycle.label}: {result['error']}" for cycle, result in zip(cycles, results)
              if "error" in result]
    if failed:
        raise SimulationError("; ".join(dict.fromkeys(failed)))


def run_paper_sweep(plant, *, cases=None, sets=None, accounting="chamber_beta_discharge",
                    specific_energy=None, cache_dir=DEFAULT_CACHE_DIR, use_cache=True,
                    workers=None, progress=None, trace_interval=TRACE_INTERVAL,
                    orifice_in_parallel=False, extra_cycles=()):
    """Run the paper's sets of work cycles.

    Parameters
    ----------
    plant : Plant
        The (calibrated) default plant or any plant with units for the cases.
    cases : iterable of str, optional
        Load cases (default A, B, C).
    sets : iterable of int, optional
        Sets (default 1, 2, 3).
    accounting : {"chamber_beta_discharge", "supply_port"}
    specific_energy : float, optional
        e_m [J/kg]; default :func:`specific_energy_of` the plant.
    cache_dir, use_cache, workers, progress
        As :func:`pneumo_twin.studies.runner.run_specs`.
    trace_interval : float or None
        Sampling interval of the stored time histories [s].
    orifice_in_parallel : bool
        Throttle orifices also pass inflow (False: Eq. 12).
    extra_cycles : iterable of (CaseCycle, SimulationSpec)
        More simulations to run in the same pool (their results are in ``results`` after the
        paper's, not in ``rows``).

    Returns
    -------
    SweepOutcome

    Raises
    ------
    SimulationError
        When a simulation fails (all of them are attempted first; the finished ones are
        cached).
    """
    cases = sorted(LOAD_CASES) if cases is None else list(cases)
    sets = (1, 2, 3) if sets is None else list(sets)
    cycles = [cycle for case in cases for set_number in sets
              for cycle in case_cycles(case, set_number)]
    specs = paper_specs(plant, cycles, trace_interval=trace_interval,
                        orifice_in_parallel=orifice_in_parallel)
    extra = list(extra_cycles)
    every = specs + extra
    if specific_energy is None:
        specific_energy = specific_energy_of(plant)
    results, stats = run_specs([spec for _, spec in every], cache_dir=cache_dir,
                               use_cache=use_cache, workers=workers, progress=progress)
    _failures([cycle for cycle, _ in every], results)
    rows = [result_row(cycle, result, accounting=accounting, specific_energy=specific_energy)
            for cycle, result in zip(cycles, results)]
    return SweepOutcome(rows=rows, cycles=cycles + [cycle for cycle, _ in extra],
                        results=results, stats=stats, specific_energy=specific_energy,
                        accounting=accounting)


def _heat_cycle(case, i, j, k):
    load_case = LOAD_CASES[case]
    return CaseCycle(case=case, set=0, i=i, j=j, k=k,
                     end_stop_pct=load_case.end_stops[i - 1],
                     velocity_label=load_case.velocities[j - 1],
                     dwell_time=load_case.dwells[k - 1])


def heat_specs(plant, *, cases=None, trace_interval=None, orifice_in_parallel=False):
    """The simulations of :data:`HEAT_CASES` (of ``cases``), isothermal ones then adiabatic.

    Returns
    -------
    list of (CaseCycle, SimulationSpec)
        The isothermal half first; pass the first half's cycles and all results to
        :func:`heat_comparison`.
    """
    cycles = [_heat_cycle(*entry) for entry in HEAT_CASES
              if cases is None or entry[0] in cases]
    built = []
    for mode in ("isothermal", "adiabatic"):
        built += paper_specs(plant, cycles, trace_interval=trace_interval, heat_mode=mode,
                             orifice_in_parallel=orifice_in_parallel)
    return built


def heat_comparison(cycles, results, *, accounting, specific_energy):
    """Isothermal and adiabatic E_c of a few cycles (the paper's Figure 19).

    Parameters
    ----------
    cycles : list of CaseCycle
        The cycles, once (the isothermal half of :func:`heat_specs`).
    results : list of dict
        Records of the isothermal runs followed by the adiabatic ones, in ``cycles`` order.
    accounting : str
    specific_energy : float
        e_m [J/kg].

    Returns
    -------
    list of dict
        ``{"label", "isothermal_E_c_J", "adiabatic_E_c_J", "isothermal_E_r",
        "adiabatic_E_r", "difference_pct"}`` per cycle; difference = 100 (adiabatic /
        isothermal - 1) [%].
    """
    count = len(cycles)
    if len(results) != 2 * count:
        raise DomainError("results", len(results), f"{2 * count} records (isothermal, "
                                                   f"then adiabatic)")
    _failures(list(cycles) * 2, results)
    out = []
    for index, cycle in enumerate(cycles):
        rows = [result_row(cycle, results[index + offset], accounting=accounting,
                           specific_energy=specific_energy) for offset in (0, count)]
        iso, adia = rows[0]["E_c_J"], rows[1]["E_c_J"]
        out.append({"label": cycle.label, "isothermal_E_c_J": iso, "adiabatic_E_c_J": adia,
                    "isothermal_E_r": rows[0]["E_r"], "adiabatic_E_r": rows[1]["E_r"],
                    "difference_pct": 100.0 * (adia / iso - 1.0)})
    return out


def dense_cycles(points=20, *, dwell_range=(0.01, 0.6), velocity_range=(0.1, 1.2),
                 case="A"):
    """Beyond the paper: an N x N grid of t_d and velocity label at every end-stop.

    Parameters
    ----------
    points : int
        N, points per axis (>= 2).
    dwell_range : (float, float)
        t_d from, to [s]; geometric spacing.
    velocity_range : (float, float)
        Velocity label from, to [m/s]; geometric spacing.
    case : str
        Load case.

    Returns
    -------
    list of CaseCycle
        ``set = 0``; ``i`` the end-stop index, ``j``, ``k`` the grid indices (1-based).
    """
    if int(points) < 2:
        raise DomainError("points", points, ">= 2")
    if case not in LOAD_CASES:
        raise DomainError("case", case, "one of " + ", ".join(sorted(LOAD_CASES)))
    dwells = np.geomspace(*dwell_range, int(points))
    velocities = np.geomspace(*velocity_range, int(points))
    load_case = LOAD_CASES[case]
    return [CaseCycle(case=case, set=0, i=i, j=j, k=k, end_stop_pct=end_stop,
                      velocity_label=float(velocity), dwell_time=float(dwell))
            for i, end_stop in enumerate(load_case.end_stops, start=1)
            for j, velocity in enumerate(velocities, start=1)
            for k, dwell in enumerate(dwells, start=1)]


def run_dense_sweep(plant, *, points=20, accounting="chamber_beta_discharge",
                    specific_energy=None, cache_dir=DEFAULT_CACHE_DIR, use_cache=True,
                    workers=None, progress=None, orifice_in_parallel=False, **grid):
    """Run :func:`dense_cycles` (no time histories) and return a :class:`SweepOutcome`.

    ``grid`` passes ``dwell_range``, ``velocity_range`` and ``case`` to
    :func:`dense_cycles`; the other parameters are those of :func:`run_paper_sweep`.
    """
    cycles = dense_cycles(points, **grid)
    specs = paper_specs(plant, cycles, trace_interval=None,
                        orifice_in_parallel=orifice_in_parallel)
    if specific_energy is None:
        specific_energy = specific_energy_of(plant)
    results, stats = run_specs([spec for _, spec in specs], cache_dir=cache_dir,
                               use_cache=use_cache, workers=workers, progress=progress)
    _failures(cycles, results)
    rows = [result_row(cycle, result, accounting=accounting, specific_energy=specific_energy)
            for cycle, result in zip(cycles, results)]
    return SweepOutcome(rows=rows, cycles=cycles, results=results, stats=stats,
                        specific_energy=specific_energy, accounting=accounting)


def threshold_time_ratio(rows, tolerance=0.005):
    """The t_r above which every row has E_r >= 1 - tolerance.

    Parameters
    ----------
    rows : list of dict
        Rows with ``t_r`` and ``E_r``.
    tolerance : float
        [-], default 0.5 %.

    Returns
    -------
    tuple of float
        ``(below, above)``: the largest t_r with E_r < 1 - tolerance (0 if none) and the
        smallest t_r above it among the rows (inf if none): the threshold lies between.
    """
    points = sorted((row["t_r"], row["E_r"]) for row in rows)
    short = [t_r for t_r, ratio in points if ratio < 1.0 - tolerance]
    below = max(short) if short else 0.0
    above = min((t_r for t_r, _ in points if t_r > below), default=math.inf)
    return below, above


def largest_overestimation(rows):
    """The row with the largest 100 (E_ss - E_c) / E_c [%], and that value."""
    best = max(rows, key=lambda row: row["E_ss_J"] / row["E_c_J"])
    return best, 100.0 * (best["E_ss_J"] / best["E_c_J"] - 1.0)


def collapse_spread(rows, *, by=("end_stop_pct",), curve="v_p_m_s", t_r_values=None):
    """How well t_r alone collapses E_r: the spread of E_r at equal t_r across curves.

    Each curve is E_r against t_r at one value of ``curve`` (a velocity label) within a group
    (``by``: an end-stop position, or ``()`` for all rows together, when the curves are the
    (end-stop, label) pairs); along a curve t_r varies through t_d only. Curves are
    interpolated linearly in log t_r, and at every ``t_r_values`` inside at least two curves'
    ranges the spread max - min of E_r across them is taken.

    Parameters
    ----------
    rows : list of dict
        Rows with ``t_r``, ``E_r`` and the keys named in ``by`` and ``curve``.
    by : tuple of str
        Keys that define a group.
    curve : str
        Key that tells the curves of a group apart.
    t_r_values : array_like, optional
        Where to compare [-]; default 41 geometric values over the rows' range.

    Returns
    -------
    list of dict
        ``{"group": tuple, "t_r", "curves", "E_r_min", "E_r_max", "spread"}`` [-].
    """
    t_r_all = np.array([row["t_r"] for row in rows])
    if t_r_values is None:
        t_r_values = np.geomspace(t_r_all.min(), t_r_all.max(), 41)
    groups = {}
    for row in rows:
        key = tuple(row[name] for name in by)
        label = row[curve] if by else (row["end_stop_pct"], row[curve])
        groups.setdefault(key, {}).setdefault(label, []).append((row["t_r"], row["E_r"]))
    out = []
    for key, curves in sorted(groups.items()):
        prepared = []
        for points in curves.values():
            points.sort()
            x = np.log([p[0] for p in points])
            y = np.array([p[1] for p in points])
            prepared.append((x, y))
        for value in np.asarray(t_r_values, dtype=float):
            at = math.log(value)
            values = [float(np.interp(at, x, y)) for x, y in prepared
                      if x[0] - 1e-12 <= at <= x[-1] + 1e-12]
            if len(values) >= 2:
                out.append({"group": key, "t_r": float(value), "curves": len(values),
                            "E_r_min": min(values), "E_r_max": max(values),
                            "spread": max(values) - min(values)})
    return out
