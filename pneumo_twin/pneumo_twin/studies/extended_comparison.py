"""The extended model against DTVA: air mass, E_c, E_ss and the steady-state overestimation.

Offers
------
comparison_row, run_comparison, ComparisonOutcome
    Extended against DTVA (constant p_s, :func:`pneumo_twin.models.work_cycle.simulate_work_cycle`
    through the sweep's runner and cache): air mass, E_c, E_ss and the overestimation of the
    steady-state method ``100 (E_ss - E_c) / E_c``.
dtva_records, accounted_mass
    The sweep's DTVA records of some cases; the air mass a record counts under an accounting.

Re-exported by :mod:`pneumo_twin.studies.extended`, whose docstring gives the accounting.
"""

from __future__ import annotations

from dataclasses import dataclass

from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.paper_cases import CaseCycle
from pneumo_twin.physics.energy import ACCOUNTINGS
from pneumo_twin.studies.extended_cache import DEFAULT_CACHE_DIR, raise_failures, run_extended
from pneumo_twin.studies.extended_cases import (EXTENDED_CASES, PAPER_GRID_SPACING,
                                                parse_case_label)
from pneumo_twin.studies.extended_run import extended_specs
from pneumo_twin.studies.runner import DEFAULT_CACHE_DIR as SWEEP_CACHE_DIR
from pneumo_twin.studies.runner import run_specs

__all__ = ["SWEEP_CACHE_DIR", "comparison_row", "ComparisonOutcome", "run_comparison",
           "dtva_records", "accounted_mass"]


def accounted_mass(record, accounting, kind):
    """The air mass of a record under ``accounting`` [kg]: ``kind`` ``"extended"`` for a
    :func:`~pneumo_twin.studies.extended_run.simulate_extended` record (chamber beta: the
    vented mass), ``"dtva"`` for a sweep record."""
    if kind == "extended":
        return record["chamber_beta_vented_mass" if accounting == "chamber_beta_discharge"
                      else "supply_port_mass"]
    return record["chamber_beta_discharged_mass" if accounting == "chamber_beta_discharge"
                  else "supply_mass"]


def comparison_row(cycle, extended, dtva, *, accounting, specific_energy, supply_pressure,
                   ideal=None):
    """One case: extended against DTVA.

    Parameters
    ----------
    cycle : CaseCycle
    extended : dict
        A :func:`simulate_extended` record.
    dtva : dict
        A :func:`pneumo_twin.studies.runner.simulate_spec` record (constant p_s).
    ideal : dict, optional
        A :func:`simulate_extended` record of the same case with ``supply_model="ideal"``
        (DTVA through the co-simulation, same accounting as the extended run).
    accounting : {"chamber_beta_discharge", "supply_port"}
    specific_energy : float
        e_m [J/kg].
    supply_pressure : float
        The DTVA model's constant p_s (the machine's nominal), absolute [Pa].

    Returns
    -------
    dict
        ``case``, ``E_c_extended_J``, ``E_c_dtva_J``, ``E_ss_J``, ``overestimation_pct``
        (= 100 (E_ss - E_c_extended) / E_c_extended), ``overestimation_dtva_pct``,
        ``extended_vs_dtva_pct`` (= 100 (E_c_extended / E_c_dtva - 1)), with ``ideal``
        ``E_c_dtva_cosim_J``, ``air_mass_dtva_cosim_kg`` and ``extended_vs_dtva_cosim_pct``
        (like for like: same co-simulation and accounting, only the supply differs),
        ``E_c_extended_cycle_record_J`` (with machine.py's cycle-record mass); masses
        ``air_mass_extended_kg``, ``air_mass_dtva_kg``, ``steady_state_mass_kg``,
        ``supply_port_mass_*_kg``, ``chamber_beta_mass_*_kg`` (extended: vented),
        ``chamber_beta_cycle_record_mass_extended_kg``,
        ``chamber_beta_recirculated_mass_extended_kg``, ``regulator_inflow_per_cycle_kg``
        (taken from p_d in the periodic cycle); pressures [Pa abs]
        ``p_s_min_Pa``, ``p_s_mean_Pa``, ``p_s_max_Pa`` (network, valve inlet),
        ``p_s_held_min_Pa``, ``p_s_held_mean_Pa`` (filtered, what the unit held),
        ``vessel_pressure_min_Pa``, ``vessel_pressure_mean_Pa``, ``p_s_dtva_Pa``,
        ``start_beta_pressure_*_Pa``, ``residual_beta_pressure_*_Pa``; times [s]
        ``period_*_s``, ``forward_motion_time_*_s``; ``v_p_simulated_*_m_s``; ``t_r``,
        ``tau_pbeta_s``; the run's ``cycles_extended``, ``periodic``, ``periodicity_change``,
        ``mass_balance_error_kg``, ``grid_spacing_m``, ``time_step_s``,
        ``supply_filter_time_s``, ``coupling_interval_s``.
    """
    if accounting not in ACCOUNTINGS:
        raise DomainError("accounting", accounting, "one of " + ", ".join(ACCOUNTINGS))
    for record in (extended, dtva):
        if "error" in record:
            raise SimulationError(f"{cycle.label}: {record['error']}")
    m_ext = accounted_mass(extended, accounting, "extended")
    m_dtva = accounted_mass(dtva, accounting, "dtva")
    m_ss = dtva["steady_state_mass"][accounting]
    e_ext, e_dtva, e_ss = (specific_energy * m for m in (m_ext, m_dtva, m_ss))
    row = {
        "case": cycle.label, "end_stop_pct": cycle.end_stop_pct,
        "v_p_label_m_s": cycle.velocity_label, "dwell_s": cycle.dwell_time,
        "accounting": accounting, "specific_energy_J_per_kg": specific_energy,
        "air_mass_extended_kg": m_ext, "air_mass_dtva_kg": m_dtva,
        "steady_state_mass_kg": m_ss,
        "E_c_extended_J": e_ext, "E_c_dtva_J": e_dtva, "E_ss_J": e_ss,
        "overestimation_pct": 100.0 * (e_ss - e_ext) / e_ext,
        "overestimation_dtva_pct": 100.0 * (e_ss - e_dtva) / e_dtva,
        "extended_vs_dtva_pct": 100.0 * (e_ext / e_dtva - 1.0),
        "supply_port_mass_extended_kg": extended["supply_port_mass"],
        "supply_port_mass_dtva_kg": dtva["supply_mass"],
        "chamber_beta_mass_extended_kg": extended["chamber_beta_vented_mass"],
        "chamber_beta_mass_dtva_kg": dtva["chamber_beta_discharged_mass"],
        "chamber_beta_cycle_record_mass_extended_kg": extended["chamber_beta_discharge_mass"],
        "chamber_beta_recirculated_mass_extended_kg": extended["chamber_beta_recirculated_mass"],
        "E_c_extended_cycle_record_J": specific_energy * (
            extended["chamber_beta_discharge_mass"] if accounting == "chamber_beta_discharge"
            else extended["supply_port_mass"]),
        "regulator_inflow_per_cycle_kg": extended["regulator_inflow_mass"],
        "p_s_min_Pa": extended["p_s_min"], "p_s_mean_Pa": extended["p_s_mean"],
        "p_s_max_Pa": extended["p_s_max"],
        "p_s_held_min_Pa": extended["p_s_held_min"],
        "p_s_held_mean_Pa": extended["p_s_held_mean"],
        "vessel_pressure_min_Pa": extended["vessel_pressure_min"],
        "vessel_pressure_mean_Pa": extended["vessel_pressure_mean"],
        "p_s_dtva_Pa": supply_pressure,
        "start_beta_pressure_extended_Pa": extended["start_beta_pressure"],
        "start_beta_pressure_dtva_Pa": dtva["start_chamber_pressure_beta"],
        "residual_beta_pressure_extended_Pa": extended["residual_beta_pressure"],
        "residual_beta_pressure_dtva_Pa": dtva["residual_chamber_pressure_beta"],
        "period_extended_s": extended["period"], "period_dtva_s": dtva["period"],
        "forward_motion_time_extended_s": extended["forward_motion_time"],
        "forward_motion_time_dtva_s": dtva["forward_motion_time"],
        "v_p_simulated_extended_m_s": extended["max_forward_velocity"],
        "v_p_simulated_dtva_m_s": dtva["max_forward_velocity"],
        "t_r": dtva["t_r"], "tau_pbeta_s": dtva["tau_pbeta"],
        "cycles_extended": extended["cycles"], "periodic": extended["periodic"],
        "periodicity_change": extended["periodicity_change"],
        "mass_balance_error_kg": extended["mass_balance_error"],
        "grid_spacing_m": extended["grid_spacing"], "time_step_s": extended["time_step"],
        "supply_filter_time_s": extended["supply_filter_time"],
        "coupling": extended["coupling"],
        "coupling_interval_s": extended["coupling_interval"],
        "cached": bool(extended.get("cached", False)),
        "elapsed_s": extended["elapsed"],
    }
    if ideal is not None:
        if "error" in ideal:
            raise SimulationError(f"{cycle.label} (ideal supply): {ideal['error']}")
        m_ideal = accounted_mass(ideal, accounting, "extended")
        row["air_mass_dtva_cosim_kg"] = m_ideal
        row["E_c_dtva_cosim_J"] = specific_energy * m_ideal
        row["extended_vs_dtva_cosim_pct"] = 100.0 * (m_ext / m_ideal - 1.0)
        row["supply_port_mass_dtva_cosim_kg"] = ideal["supply_port_mass"]
    return row


@dataclass(frozen=True)
class ComparisonOutcome:
    """Rows and raw records of :func:`run_comparison`.

    Attributes
    ----------
    rows : list of dict
        :func:`comparison_row` per case.
    cycles : list of CaseCycle
    extended : list of dict
        The extended records, aligned with ``cycles``.
    dtva : list of dict
        The DTVA records (with a one-cycle ``trace``), aligned.
    ideal : list of dict
        The same cases through the co-simulation with the ideal supply, aligned.
    stats : dict
        ``extended`` (:func:`run_extended` stats) and ``dtva`` (the runner's RunStats).
    specific_energy : float
        e_m [J/kg].
    accounting : str
    """

    rows: list
    cycles: list
    extended: list
    dtva: list
    ideal: list
    stats: dict
    specific_energy: float
    accounting: str


def dtva_records(plant, cycles, cache_dir, use_cache, workers):
    """The sweep's DTVA records of ``cycles`` (constant p_s, one-cycle trace) and its RunStats,
    through the sweep's cache ``cache_dir``."""
    from pneumo_twin.studies.paper_sweep import TRACE_INTERVAL, paper_specs

    specs = paper_specs(plant, cycles, trace_interval=TRACE_INTERVAL)
    return run_specs([spec for _, spec in specs], cache_dir=cache_dir, use_cache=use_cache,
                     workers=1)


def run_comparison(plant, cases=EXTENDED_CASES, *, accounting="chamber_beta_discharge",
                   specific_energy=None, grid_spacing=PAPER_GRID_SPACING,
                   cache_dir=DEFAULT_CACHE_DIR, dtva_cache_dir=SWEEP_CACHE_DIR,
                   use_cache=True, workers=None, progress=None, **options):
    """Extended against DTVA for ``cases``.

    Parameters
    ----------
    plant : Plant
        The (calibrated) default plant or any plant with units for the cases' load cases
        and an extended supply on their machine.
    cases : iterable of str or CaseCycle
        Paper work cycles (default :data:`EXTENDED_CASES`).
    accounting : {"chamber_beta_discharge", "supply_port"}
    specific_energy : float, optional
        e_m [J/kg]; default the plant's compressor at p_d
        (:func:`pneumo_twin.studies.paper_sweep.specific_energy_of`).
    grid_spacing : float
        Pipe cell width of the extended model [m].
    cache_dir, dtva_cache_dir : path or None
        Caches of the extended runs and of the DTVA runs (the sweep's, shared with it).
    use_cache, workers, progress
        As :func:`run_extended`.
    **options
        Further :class:`ExtendedSpec` fields (``supply_filter_time``, ``cycle_tolerance``...).

    Returns
    -------
    ComparisonOutcome

    Raises
    ------
    DomainError
        Bad case or accounting; SimulationError when a run fails.
    """
    from pneumo_twin.studies.paper_sweep import specific_energy_of

    if accounting not in ACCOUNTINGS:
        raise DomainError("accounting", accounting, "one of " + ", ".join(ACCOUNTINGS))
    cycles = [case if isinstance(case, CaseCycle) else parse_case_label(case) for case in cases]
    if not cycles:
        raise DomainError("cases", list(cases), "at least one paper work cycle")
    built = extended_specs(plant, cycles, grid_spacing=grid_spacing, **options)
    ideal_specs = [spec for _, spec in extended_specs(plant, cycles, supply_model="ideal",
                                                      grid_spacing=grid_spacing, **options)]
    if specific_energy is None:
        specific_energy = specific_energy_of(plant)
    dtva, dtva_stats = dtva_records(plant, cycles, dtva_cache_dir, use_cache, workers)
    records, stats = run_extended([spec for _, spec in built] + ideal_specs,
                                  cache_dir=cache_dir, use_cache=use_cache, workers=workers,
                                  progress=progress)
    raise_failures(records)
    raise_failures([dict(r, label=c.label) for c, r in zip(cycles, dtva)])
    extended, ideal = records[:len(built)], records[len(built):]
    rows = [comparison_row(cycle, ext, ref, accounting=accounting,
                           specific_energy=specific_energy,
                           supply_pressure=spec.machine.supply_pressure, ideal=same)
            for cycle, (_, spec), ext, ref, same in zip(cycles, built, extended, dtva, ideal)]
    return ComparisonOutcome(rows=rows, cycles=cycles, extended=extended, dtva=dtva,
                             ideal=ideal,
                             stats={"extended": stats, "dtva": dtva_stats.as_dict()},
                             specific_energy=specific_energy, accounting=accounting)
