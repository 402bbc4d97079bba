"""The cases of the extended-model study (paper Section 4.2) and the machine each one runs on.

Offers
------
EXTENDED_CASES, PAPER_GRID_SPACING
    The paper's Table 2 first column (A_131, A_231, A_331: s_es 0/10/20 %, v_p label 1 m/s,
    t_d 0.1 s) and its 10 mm pipe grid.
parse_case_label, case_machine
    ``"A_331"`` -> :class:`~pneumo_twin.models.paper_cases.CaseCycle`; the machine of one case:
    the plant's first machine with ONE actuation unit, that case's unit
    (:func:`~pneumo_twin.models.paper_cases.case_unit`), behind the extended supply.

Re-exported by :mod:`pneumo_twin.studies.extended`.
"""

from __future__ import annotations

import dataclasses
import re

from pneumo_twin.errors import DomainError
from pneumo_twin.models.paper_cases import LOAD_CASES, CaseCycle, case_cycles, case_units

__all__ = ["EXTENDED_CASES", "PAPER_GRID_SPACING", "parse_case_label", "case_machine"]

EXTENDED_CASES = ("A_131", "A_231", "A_331")
"""The paper's Table 2 first column, simulated with the extended model in its Section 4.2."""

PAPER_GRID_SPACING = 0.01
"""The paper's pipe grid [m] (Section 4.2: 10 mm, with 2e-5 s)."""

_LABEL = re.compile(r"^([A-Za-z])_?([1-3])([1-3])([1-3])$")


def parse_case_label(label):
    """The paper's work cycle named ``label`` (``"A_331"``; ``"A331"`` also accepted).

    Parameters
    ----------
    label : str
        Load case letter and the indices i (end-stop), j (velocity label), k (dwell), 1 to 3.

    Returns
    -------
    CaseCycle
        With the set of the paper's tables it is first listed in.

    Raises
    ------
    DomainError
        For a malformed label or an unknown load case.
    """
    match = _LABEL.match(str(label).strip())
    if not match:
        raise DomainError("case", label, "a paper work cycle X_ijk, e.g. A_331 (X in "
                                         + ", ".join(sorted(LOAD_CASES)) + ", i, j, k in 1-3)")
    case = match.group(1).upper()
    if case not in LOAD_CASES:
        raise DomainError("case", label, "a load case among " + ", ".join(sorted(LOAD_CASES)))
    i, j, k = (int(match.group(n)) for n in (2, 3, 4))
    for cycle in case_cycles(case):
        if (cycle.i, cycle.j, cycle.k) == (i, j, k):
            return cycle
    load_case = LOAD_CASES[case]     # not in any set (e.g. A_111): a free cycle, set 0
    return CaseCycle(case=case, set=0, i=i, j=j, k=k, end_stop_pct=load_case.end_stops[i - 1],
                     velocity_label=load_case.velocities[j - 1],
                     dwell_time=load_case.dwells[k - 1])


def case_machine(plant, cycle):
    """The machine of one case: one actuation unit behind the machine's extended supply.

    Parameters
    ----------
    plant : Plant
        Its first unit of the cycle's load case gives the unit
        (:func:`~pneumo_twin.models.paper_cases.case_units`); that unit's machine gives the
        regulator, inlet pipe, vessel, nominal p_s and T_s.
    cycle : CaseCycle

    Returns
    -------
    Machine
        ``supply_model="extended"``, ``units=(unit,)``.

    Raises
    ------
    DomainError
        When the plant has no unit of the case, or the machine lacks an extended-supply part.
    """
    _, unit, machine = case_units(plant, [cycle])[0]
    return dataclasses.replace(machine, units=(unit,), supply_model="extended")

