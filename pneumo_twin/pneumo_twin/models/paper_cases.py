"""The reference paper's case studies as data: load cases A, B, C, three sets of nine cycles each.

Offers
------
LoadCase, LOAD_CASES
    The three load cases of the paper's Section 3 (A: horizontal pick and place; B: vertical,
    gravity against the forward stroke; C: 100 N resistant force from 30 % of the stroke) with
    their levels of end-stop position (index i), velocity label (j) and dwell time (k).
StudySet, STUDY_SETS
    The three sets of nine work cycles of every case: which index is fixed, which ones span
    the rows and the columns of the paper's tables.
CaseCycle, case_cycles
    One work cycle ``X_ijk`` of the paper, and the 81 of them (duplicates included, as the
    paper lists them), optionally for one case and one set.
CONDUCTANCE_PER_LABEL, equivalent_conductance, orifice_conductance
    The beta-throttle regulation that defines a velocity label (Eq. 33 inverted from the
    paper's t_r tables) and the orifice conductance it implies in series with the valve.
case_unit, case_units
    The ``ActuationUnit`` of a work cycle, built with ``dataclasses.replace`` from the default
    plant's unit of that load case.
PAPER_TABLES, paper_value, paper_table, paper_energy_ratio
    The paper's published case-A results (Tables 2-7: E_c [J] and t_r [-]) per cell, and the
    E_r they imply.

How a velocity label becomes a throttle regulation
--------------------------------------------------
The paper names each forward throttle regulation by a velocity ``v_p`` (0.25, 0.5, 1 m/s in
cases A and B; 0.05, 0.1, 0.2 m/s in case C) and reports t_r = t_d / tau_pbeta (Eq. 33) for it.
Tables 3, 5 and 7 reproduce, every cell to the printed 0.01, with V_cbeta,min = 2.70e-5 m^3 at
s_es = 0 and an equivalent discharge conductance (throttle orifice and directional valve in
series) proportional to the label: C_eq = 5.55e-9 m^3/(s Pa) per m/s of v_p. That is how a
case is defined here: the orifice gets the conductance that makes the series combination equal
C_eq(label) (:func:`orifice_conductance`), and the simulated peak forward velocity is an
OUTCOME, reported beside the label, not forced to it. Case C's t_r tables are held back; its
labels follow the same rule by assumption (its stated labels and the rule are all we have).

Case B needs a tighter backward throttle (controlled descent, paper Section 3.2); the default
plant's ``unit_b`` carries it. Every other parameter comes from the plant's unit of the case.

References
----------
.. [1] The reference paper, Section 3 (cases, sets, indices i, j, k; Eq. 32-33), Tables 2-7.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass

from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import ActuationUnit, Machine, Plant

__all__ = [
    "LoadCase", "LOAD_CASES", "StudySet", "STUDY_SETS", "CaseCycle", "case_cycles",
    "CONDUCTANCE_PER_LABEL", "equivalent_conductance", "orifice_conductance", "case_unit",
    "case_units", "PAPER_TABLES", "paper_value", "paper_table", "paper_energy_ratio",
    "INDEX_NAMES",
]

CONDUCTANCE_PER_LABEL = 5.55e-9
"""Equivalent beta discharge conductance per unit of velocity label [m^3/(s Pa) / (m/s)].

Pinned by the paper's t_r tables (Tables 3, 5, 7) through Eq. 33 with V_cbeta,min = 2.70e-5
m^3, rho_0 = 1.185 kg/m^3, T_0 = T = 293.15 K, R = 287.05 J/(kg K)."""

INDEX_NAMES = {"i": "end-stop position", "j": "velocity label", "k": "dwell time"}
"""What each of the paper's three subscripts indexes."""


@dataclass(frozen=True)
class LoadCase:
    """One load case of the paper's Section 3.

    Attributes
    ----------
    name : str
        ``"A"``, ``"B"`` or ``"C"``.
    unit : str
        Name of the default plant's actuation unit that carries its load and regulation.
    description : str
        One line.
    end_stops : tuple of float
        s_es [%] for i = 1, 2, 3.
    velocities : tuple of float
        Velocity labels v_p [m/s] for j = 1, 2, 3.
    dwells : tuple of float
        t_d [s] for k = 1, 2, 3.
    tables : tuple of tuple of int
        The paper's (E_c, t_r) table numbers of sets 1, 2, 3.
    """

    name: str
    unit: str
    description: str
    end_stops: tuple
    velocities: tuple
    dwells: tuple
    tables: tuple

    def levels(self, index: str) -> tuple[float, ...]:
        """The three levels of index ``"i"``, ``"j"`` or ``"k"`` [%, m/s or s]."""
        return {"i": self.end_stops, "j": self.velocities, "k": self.dwells}[index]


LOAD_CASES = {
    "A": LoadCase("A", "unit_a", "horizontal pick and place, inertia only",
                  (0.0, 10.0, 20.0), (0.25, 0.5, 1.0), (0.1, 0.3, 0.5),
                  ((2, 3), (4, 5), (6, 7))),
    "B": LoadCase("B", "unit_b", "vertical pick and place, gravity against the forward "
                                 "stroke, controlled descent",
                  (0.0, 10.0, 20.0), (0.25, 0.5, 1.0), (0.1, 0.3, 0.5),
                  ((8, 9), (10, 11), (12, 13))),
    "C": LoadCase("C", "unit_c", "horizontal, 100 N resistant force from 30 % of the "
                                 "stroke during the forward motion",
                  (0.0, 10.0, 20.0), (0.05, 0.1, 0.2), (0.1, 0.3, 0.5),
                  ((14, 15), (16, 17), (18, 19))),
}
"""The paper's load cases by name (Section 3, 3.2, 3.3)."""


@dataclass(frozen=True)
class StudySet:
    """One set of nine work cycles: one index fixed, the other two span a 3 x 3 table.

    Attributes
    ----------
    number : int
        1, 2 or 3.
    fixed : str
        The fixed index (``"i"``, ``"j"`` or ``"k"``).
    fixed_level : int
        Its value (1 to 3).
    rows, columns : str
        The indices along the table's rows and columns.
    """

    number: int
    fixed: str
    fixed_level: int
    rows: str
    columns: str

    def title(self, case: str) -> str:
        """What the set keeps constant, e.g. ``'piston velocity v_p = 1 m/s'``."""
        level = LOAD_CASES[case].levels(self.fixed)[self.fixed_level - 1]
        return {"i": f"end-stop position s_es = {level:g} %",
                "j": f"velocity label v_p = {level:g} m/s",
                "k": f"dwell time t_d = {level:g} s"}[self.fixed]


STUDY_SETS = (
    StudySet(1, "j", 3, "i", "k"),   # Tables 2/3, 8/9, 14/15: fastest regulation
    StudySet(2, "i", 3, "j", "k"),   # Tables 4/5, 10/11, 16/17: s_es = 20 %
    StudySet(3, "k", 1, "i", "j"),   # Tables 6/7, 12/13, 18/19: t_d = 0.1 s
)
"""The three sets of every case, in the paper's order."""


@dataclass(frozen=True)
class CaseCycle:
    """One work cycle ``X_ijk`` of the paper.

    Attributes
    ----------
    case : str
        Load case ``"A"``, ``"B"`` or ``"C"``.
    set : int
        The set (1 to 3) it is listed in.
    i, j, k : int
        End-stop, velocity and dwell indices (1 to 3).
    end_stop_pct : float
        s_es [%].
    velocity_label : float
        v_p as the paper names the regulation [m/s].
    dwell_time : float
        t_d [s].
    """

    case: str
    set: int
    i: int
    j: int
    k: int
    end_stop_pct: float
    velocity_label: float
    dwell_time: float

    @property
    def label(self) -> str:
        """The paper's name, e.g. ``'A_331'``."""
        return f"{self.case}_{self.i}{self.j}{self.k}"

    @property
    def key(self) -> tuple[str, int, int, int]:
        """(case, i, j, k): equal for the same work cycle listed in two sets."""
        return (self.case, self.i, self.j, self.k)

    def index(self, name: str) -> int:
        """The value of index ``"i"``, ``"j"`` or ``"k"``."""
        return getattr(self, name)


def case_cycles(case: str | None = None, set_number: int | None = None) -> list[CaseCycle]:
    """The paper's work cycles, in table order (set, row, column), duplicates included.

    Parameters
    ----------
    case : str, optional
        ``"A"``, ``"B"`` or ``"C"``; all three if omitted.
    set_number : int, optional
        1, 2 or 3; all three if omitted.

    Returns
    -------
    list of CaseCycle
        27 per case, 81 for the three.
    """
    cases = sorted(LOAD_CASES) if case is None else [case]
    for name in cases:
        if name not in LOAD_CASES:
            raise DomainError("case", name, "one of " + ", ".join(sorted(LOAD_CASES)))
    if set_number is not None and set_number not in (1, 2, 3):
        raise DomainError("set_number", set_number, "1, 2 or 3")
    cycles = []
    for name in cases:
        load_case = LOAD_CASES[name]
        for study in STUDY_SETS:
            if set_number is not None and study.number != set_number:
                continue
            for row in (1, 2, 3):
                for column in (1, 2, 3):
                    index = {study.fixed: study.fixed_level, study.rows: row,
                             study.columns: column}
                    cycles.append(CaseCycle(
                        case=name, set=study.number, i=index["i"], j=index["j"], k=index["k"],
                        end_stop_pct=load_case.end_stops[index["i"] - 1],
                        velocity_label=load_case.velocities[index["j"] - 1],
                        dwell_time=load_case.dwells[index["k"] - 1]))
    return cycles


def equivalent_conductance(velocity_label: float) -> float:
    """Equivalent beta discharge conductance of a velocity label [m^3/(s Pa)].

    Parameters
    ----------
    velocity_label : float
        v_p as the paper names the regulation [m/s].

    Returns
    -------
    float
        C_eq = 5.55e-9 v_p [m^3/(s Pa)], orifice and directional valve in series.

    Examples
    --------
    >>> equivalent_conductance(1.0)
    5.55e-09
    """
    if not (math.isfinite(velocity_label) and velocity_label > 0.0):
        raise DomainError("velocity_label", velocity_label, "> 0 m/s")
    return CONDUCTANCE_PER_LABEL * velocity_label


def orifice_conductance(velocity_label: float, valve_conductance: float) -> float:
    """Sonic conductance of the beta throttle orifice for a velocity label [m^3/(s Pa)].

    Parameters
    ----------
    velocity_label : float
        v_p as the paper names the regulation [m/s].
    valve_conductance : float
        Sonic conductance of the directional valve's exhaust way C_dv [m^3/(s Pa)].

    Returns
    -------
    float
        C_o with 1 / C_eq^2 = 1 / C_o^2 + 1 / C_dv^2, the series rule of
        :func:`pneumo_twin.physics.energy.series_sonic_conductance` solved for the orifice.

    Raises
    ------
    DomainError
        When C_eq(label) >= C_dv: no orifice can make the combination that open.

    Examples
    --------
    >>> round(orifice_conductance(1.0, 4.4043e-8) * 1e9, 4)
    5.5946
    """
    c_eq = equivalent_conductance(velocity_label)
    if not (math.isfinite(valve_conductance) and valve_conductance > c_eq):
        raise DomainError("valve_conductance", valve_conductance,
                          f"> C_eq = {c_eq:.4g} m^3/(s Pa) of the label {velocity_label:g} m/s")
    return 1.0 / math.sqrt(1.0 / c_eq ** 2 - 1.0 / valve_conductance ** 2)


def case_unit(base: ActuationUnit, cycle: CaseCycle) -> ActuationUnit:
    """The actuation unit of one paper work cycle, from the plant's unit of its load case.

    Parameters
    ----------
    base : ActuationUnit
        The default plant's unit of the load case (``LOAD_CASES[case].unit``): cylinder,
        valves, load, backward throttle, pipes, heat exchange, stop time.
    cycle : CaseCycle
        The work cycle.

    Returns
    -------
    ActuationUnit
        ``base`` with s_es and t_d of the cycle, the beta orifice at
        :func:`orifice_conductance` of the label and no velocity targets (the regulation is
        the conductance; the simulated peak velocity is an outcome).
    """
    if not isinstance(base, ActuationUnit):
        raise DomainError("base", type(base).__name__, "an ActuationUnit")
    work_cycle = dataclasses.replace(base.work_cycle, end_stop_pct=cycle.end_stop_pct,
                                     stroke=None, dwell_time=cycle.dwell_time,
                                     forward_velocity_target=None,
                                     backward_velocity_target=None)
    if base.throttle_alpha.orifice.sonic_conductance is None:
        raise DomainError(f"{base.name}.throttle_alpha.orifice.sonic_conductance", None,
                          "> 0 m^3/(s Pa): the paper's cases keep the backward regulation "
                          "constant, give it in the plant")
    conductance = orifice_conductance(cycle.velocity_label,
                                      base.directional_valve.sonic_conductance)
    orifice = dataclasses.replace(base.throttle_beta.orifice, sonic_conductance=conductance)
    throttle = dataclasses.replace(base.throttle_beta, orifice=orifice)
    return dataclasses.replace(base, name=f"{base.name}_{cycle.label}", work_cycle=work_cycle,
                               throttle_beta=throttle)


def case_units(plant: Plant, cycles: Iterable[CaseCycle]
               ) -> list[tuple[CaseCycle, ActuationUnit, Machine]]:
    """``[(CaseCycle, ActuationUnit, Machine)]`` for ``cycles`` from ``plant``'s units.

    Parameters
    ----------
    plant : Plant
        A plant with one unit per load case used (``load_case`` A, B, C); the first unit of
        each load case is taken.
    cycles : iterable of CaseCycle

    Raises
    ------
    DomainError
        When the plant has no unit for a case.
    """
    by_case = {}
    for machine, unit in plant.units():
        by_case.setdefault(unit.load_case, (machine, unit))
    built = []
    for cycle in cycles:
        if cycle.case not in by_case:
            raise DomainError("plant units", sorted(by_case),
                              f"a unit with load_case {cycle.case!r}")
        machine, unit = by_case[cycle.case]
        built.append((cycle, case_unit(unit, cycle), machine))
    return built


# The paper's case-A results, Tables 2-7, as printed. Rows and columns follow STUDY_SETS:
# set 1 (Table 2 E_c [J], Table 3 t_r [-]): rows i = 1..3 (s_es 0/10/20 %), columns
#   k = 1..3 (t_d 0.1/0.3/0.5 s), v_p = 1 m/s (j = 3);
# set 2 (Tables 4/5): rows j = 1..3 (v_p 0.25/0.5/1 m/s), columns k, s_es = 20 % (i = 3);
# set 3 (Tables 6/7): rows i, columns j, t_d = 0.1 s (k = 1).
# Every E_c is e_m m_c with m_c rounded to 0.01 g and e_m = 405.12 kJ/kg (4.0512 J a step).
PAPER_TABLES = {
    ("A", 1): {"E_c": ((510.45, 510.45, 510.45),     # Table 2
                       (494.24, 502.35, 502.35),
                       (469.94, 498.29, 498.29)),
               "t_r": ((2.05, 6.15, 10.25),          # Table 3
                       (1.33, 3.98, 6.63),
                       (0.98, 2.94, 4.90))},
    ("A", 2): {"E_c": ((397.01, 445.63, 473.99),     # Table 4
                       (429.42, 486.14, 498.29),
                       (469.94, 498.29, 498.29)),
               "t_r": ((0.25, 0.74, 1.23),           # Table 5
                       (0.49, 1.47, 2.45),
                       (0.98, 2.94, 4.90))},
    ("A", 3): {"E_c": ((478.04, 494.24, 510.45),     # Table 6
                       (437.53, 465.88, 494.24),
                       (397.01, 429.42, 469.94)),
               "t_r": ((0.51, 1.02, 2.05),           # Table 7
                       (0.33, 0.66, 1.33),
                       (0.25, 0.49, 0.98))},
}
"""Published values per (case, set): ``{"E_c": 3x3 [J], "t_r": 3x3 [-]}``; case A only (the
results of cases B and C are held back: the model predicts them)."""


def paper_table(case: str, set_number: int, quantity: str) -> tuple | None:
    """The paper's 3 x 3 table of ``quantity`` (``"E_c"`` [J] or ``"t_r"`` [-]), or None."""
    entry = PAPER_TABLES.get((case, set_number))
    return None if entry is None else entry[quantity]


def paper_value(cycle: CaseCycle, quantity: str) -> float | None:
    """The paper's value of ``quantity`` (``"E_c"`` [J], ``"t_r"`` [-]) for a work cycle.

    Returns None when the paper's table is not available (cases B and C).
    """
    table = paper_table(cycle.case, cycle.set, quantity)
    if table is None:
        return None
    study = STUDY_SETS[cycle.set - 1]
    return table[cycle.index(study.rows) - 1][cycle.index(study.columns) - 1]


def paper_energy_ratio(cycle: CaseCycle) -> float | None:
    """The paper's E_r of a case-A work cycle, from its tables [-], or None.

    E_r = E_c / E_ss with E_ss the energy of the fully discharged chamber at the same end-stop
    position: the paper's Table 2 at t_d = 0.5 s (k = 3), where p_cbeta has reached p_a for
    every end-stop (paper Section 3.1; t_r >= 4.9).
    """
    energy = paper_value(cycle, "E_c")
    if energy is None:
        return None
    full = PAPER_TABLES[(cycle.case, 1)]["E_c"][cycle.i - 1][2]
    return energy / full
