"""The paper's extended model (Section 4.2) against the DTVA model: the study's public names.

Offers
------
EXTENDED_CASES, PAPER_GRID_SPACING
    The paper's Table 2 first column (A_131, A_231, A_331: s_es 0/10/20 %, v_p label 1 m/s,
    t_d 0.1 s) and its 10 mm pipe grid.
parse_case_label, case_machine
    ``"A_331"`` -> :class:`~pneumo_twin.models.paper_cases.CaseCycle`; the machine of one case:
    the plant's first machine with ONE actuation unit, that case's unit
    (:func:`~pneumo_twin.models.paper_cases.case_unit`), behind the extended supply.
ExtendedSpec, extended_specs, simulate_extended, run_extended
    One extended-model run of a case to its periodic cycle (the per-cycle air mass changes by
    less than ``cycle_tolerance``), as a JSON-able record with two periodic cycles of x(t),
    p_cbeta(t), p_s(t); many of them through a disk cache and a process pool.
comparison_row, run_comparison, ComparisonOutcome
    Extended against DTVA (constant p_s, :func:`pneumo_twin.models.work_cycle.simulate_work_cycle`
    through the sweep's runner and cache): air mass, E_c, E_ss and the overestimation of the
    steady-state method ``100 (E_ss - E_c) / E_c``.
grid_study, network_timing, recommended_grid, GRID_STUDY_SPACINGS, LIVE_ERROR_LIMIT_PCT
    The per-cycle air mass of a case on several pipe grids (CFL-matched time steps), its error
    against 10 mm and against the finest grid, and the cost of the supply network's advance
    at each grid (inside the co-simulation, and for the live machine under a replayed draw).
filter_study, FILTER_STUDY_TIMES
    The same cases with other time constants of the coupling's supply-pressure filter.
comparison_figure, supply_pressure_figure, grid_figure, FIGURE_NUMBERS, markdown_report
    From :mod:`pneumo_twin.studies.extended_report`: the PNG figures (x(t) and
    p_cbeta(t), DTVA against extended, per case, paper Figures 22-24; p_s(t) at the valve
    inlet; the grid study) and the tables of a run as Markdown.

The extended model
------------------
:class:`~pneumo_twin.models.machine.MachineCoSimulation` with the machine's Section 4.2
supply (:class:`~pneumo_twin.models.supply_network.SupplyNetwork`: plant distribution p_d ->
relieving regulator -> 8 m x 25 mm pipe -> 9.6 L vessel -> 2.40 m x 8 mm pipe -> directional
valve, MacCormack pipes) and the unit model (the 0.6 m chamber pipes lumped in it, Eq. 4-5).
Its coupling is :mod:`pneumo_twin.models.coupling`'s: by default ``line`` (the unit sees its
supply pipe's wave pressure and impedance, p_s = p_w - Z q, in blocks of 1 ms), or
``filter`` (each unit holding the valve-inlet pressure through a first-order filter in blocks
of 2 ms; ``filter_study`` shows how much the result depends on its time constant). The supply
map over the supply's parameters is :mod:`pneumo_twin.studies.supply_map`.

Accounting
----------
As the sweep (:mod:`pneumo_twin.studies.paper_sweep`): ``chamber_beta_discharge`` (the
paper's tables) or ``supply_port``; E_c = e_m m_c, E_ss = e_m m_ss with m_ss the steady-state
mass at the machine's nominal p_s (the calibrated 6.25e5 Pa abs): the steady-state method
knows nothing of the supply dynamics.

With the extended supply, ``chamber_beta_discharge`` is chamber beta's orifice outflow while
side beta is connected to the exhaust, from the forward switch to the backward switch
(``chamber_beta_vented_mass``). machine.py's ``CycleRecord.chamber_beta_discharge_mass``
counts the gross orifice outflow over the whole cycle. With a p_s that ripples (the filtered
acoustic swings) the refilling chamber breathes in the backward stroke and the stop: air in
through the check valve, out through the orifice towards the supply
(``chamber_beta_recirculated_mass``, about 3 mg a cycle on the default plant with the 100 ms
filter, 16 mg with 10 ms). That air is not exhausted, so it is not counted. The DTVA runs of
the sweep count the whole cycle; with a constant p_s the two counts differ only by the few
milliseconds of outflow after the backward switch (0.00 to 0.02 %), and the comparison also
runs the DTVA model through the same co-simulation with an ideal supply (``supply_model =
"ideal"``) to compare like with like.

All pressures absolute [Pa]; SI units. The core never prints: progress goes through
``progress(done, total)``.

Modules
-------
This module gathers the study's public names; the code lives in one module per concern:
:mod:`~pneumo_twin.studies.extended_cases` (cases, their machine),
:mod:`~pneumo_twin.studies.extended_run` (one run to its periodic cycle: the simulation code),
:mod:`~pneumo_twin.studies.extended_cache` (cache, code version, process pool),
:mod:`~pneumo_twin.studies.extended_comparison` (against DTVA),
:mod:`~pneumo_twin.studies.extended_sensitivity` (grid and filter studies)
and :mod:`~pneumo_twin.studies.extended_report` (figures, tables).
"""

from __future__ import annotations

from pneumo_twin.studies.extended_cache import (DEFAULT_CACHE_DIR, extended_code_version,
                                                raise_failures, run_extended)
from pneumo_twin.studies.extended_cases import (EXTENDED_CASES, PAPER_GRID_SPACING, case_machine,
                                                parse_case_label)
from pneumo_twin.studies.extended_comparison import (SWEEP_CACHE_DIR, ComparisonOutcome,
                                                     comparison_row, dtva_records,
                                                     run_comparison)
from pneumo_twin.studies.extended_report import (FIGURE_NUMBERS, comparison_figure, grid_figure,
                                                 markdown_report, supply_pressure_figure)
from pneumo_twin.studies.extended_run import (CYCLE_TOLERANCE, MAX_CYCLES, MIN_CYCLES,
                                              RAW_TRACE_INTERVAL, ExtendedSpec, extended_specs,
                                              simulate_extended)
from pneumo_twin.studies.extended_sensitivity import (FILTER_STUDY_TIMES, GRID_STUDY_SPACINGS,
                                                      LIVE_ERROR_LIMIT_PCT, LIVE_TICK,
                                                      filter_study, grid_study, network_timing,
                                                      recommended_grid)

__all__ = [
    "EXTENDED_CASES", "PAPER_GRID_SPACING", "GRID_STUDY_SPACINGS", "FILTER_STUDY_TIMES",
    "LIVE_ERROR_LIMIT_PCT", "LIVE_TICK", "CYCLE_TOLERANCE", "MIN_CYCLES", "MAX_CYCLES",
    "RAW_TRACE_INTERVAL", "FIGURE_NUMBERS", "DEFAULT_CACHE_DIR", "SWEEP_CACHE_DIR",
    "parse_case_label", "case_machine", "ExtendedSpec", "extended_specs", "simulate_extended",
    "extended_code_version", "run_extended", "raise_failures", "comparison_row",
    "ComparisonOutcome", "run_comparison", "dtva_records", "grid_study", "network_timing",
    "recommended_grid", "filter_study", "comparison_figure", "supply_pressure_figure",
    "grid_figure", "markdown_report",
]
