"""The paper's case definitions as data: cycles, indices, the label rule, the published tables."""

import dataclasses
import math

import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models.paper_cases import (CONDUCTANCE_PER_LABEL, LOAD_CASES, PAPER_TABLES,
                                            STUDY_SETS, case_cycles, case_unit, case_units,
                                            equivalent_conductance, orifice_conductance,
                                            paper_energy_ratio, paper_value)
from pneumo_twin.physics.energy import series_sonic_conductance, unit_time_ratio

E_C_STEP = 4.0512  # [J]: 0.01 g at e_m = 405.12 kJ/kg, the paper's rounding


def test_three_sets_of_nine_cycles_per_case_with_the_papers_indices():
    cycles = case_cycles()
    assert len(cycles) == 81
    assert len({cycle.key for cycle in cycles}) == 57   # 19 distinct work cycles per case
    for case in "ABC":
        mine = case_cycles(case)
        assert len(mine) == 27
        set_1, set_2, set_3 = (case_cycles(case, n) for n in (1, 2, 3))
        assert {c.j for c in set_1} == {3} and {c.i for c in set_2} == {3}
        assert {c.k for c in set_3} == {1}
        levels = LOAD_CASES[case]
        for cycle in mine:
            assert cycle.end_stop_pct == levels.end_stops[cycle.i - 1]
            assert cycle.velocity_label == levels.velocities[cycle.j - 1]
            assert cycle.dwell_time == levels.dwells[cycle.k - 1]
    # The paper's example (Section 3): A_131 is s_es = 0 %, v_p = 1 m/s, t_d = 0.1 s.
    a131 = next(c for c in case_cycles("A", 1) if c.label == "A_131")
    assert (a131.end_stop_pct, a131.velocity_label, a131.dwell_time) == (0.0, 1.0, 0.1)
    assert LOAD_CASES["C"].velocities == (0.05, 0.1, 0.2)
    with pytest.raises(DomainError, match="case"):
        case_cycles("D")
    with pytest.raises(DomainError, match="set_number"):
        case_cycles("A", 4)


def test_the_orifice_makes_the_series_conductance_equal_the_label_rule():
    valve = 4.4043e-8
    for label in (0.05, 0.25, 1.0):
        orifice = orifice_conductance(label, valve)
        assert series_sonic_conductance(orifice, valve) == pytest.approx(
            CONDUCTANCE_PER_LABEL * label, rel=1e-12)
        assert equivalent_conductance(label) == pytest.approx(5.55e-9 * label)
    with pytest.raises(DomainError, match="valve_conductance"):
        orifice_conductance(10.0, valve)


def test_case_unit_replaces_only_the_work_cycle_and_the_beta_orifice(plant):
    for cycle, unit, machine in case_units(plant, case_cycles()):
        base = next(u for _, u in plant.units() if u.load_case == cycle.case)
        assert unit.end_stop_pct == pytest.approx(cycle.end_stop_pct)
        assert unit.work_cycle.dwell_time == cycle.dwell_time
        assert unit.work_cycle.forward_velocity_target is None
        assert unit.work_cycle.stop_time == base.work_cycle.stop_time == 0.1
        for name in ("cylinder", "load", "directional_valve", "throttle_alpha", "pipe_alpha",
                     "pipe_beta", "heat_exchange"):
            assert getattr(unit, name) == getattr(base, name)
        assert machine.supply_pressure == pytest.approx(6.25e5)
    with pytest.raises(DomainError, match="ActuationUnit"):
        case_unit("unit_a", case_cycles("A", 1)[0])


def test_case_units_reproduce_the_papers_time_ratios(plant):
    # Tables 3, 5, 7 to the printed 0.01 from Eq. 33 and the label rule.
    for cycle, unit, _ in case_units(plant, case_cycles("A")):
        _, t_r = unit_time_ratio(unit, plant.ambient.temperature)
        assert round(t_r, 2) == pytest.approx(paper_value(cycle, "t_r"), abs=1e-9)


def test_paper_tables_are_the_published_case_a_values():
    assert set(PAPER_TABLES) == {("A", 1), ("A", 2), ("A", 3)}
    for entry in PAPER_TABLES.values():
        for line in entry["E_c"]:
            for value in line:
                assert abs(value / E_C_STEP - round(value / E_C_STEP)) < 0.01
    cells = {c.label: c for c in case_cycles("A", 1)}
    assert paper_value(cells["A_331"], "E_c") == 469.94        # Table 2
    assert paper_value(cells["A_133"], "t_r") == 10.25         # Table 3
    set_2 = {c.label: c for c in case_cycles("A", 2)}
    assert paper_value(set_2["A_312"], "E_c") == 445.63        # Table 4
    set_3 = {c.label: c for c in case_cycles("A", 3)}
    assert paper_value(set_3["A_221"], "t_r") == 0.66          # Table 7
    assert paper_value(case_cycles("B", 1)[0], "E_c") is None  # held back
    # The same cycle listed in two sets has the same published values.
    for cycle in case_cycles("A"):
        for other in case_cycles("A"):
            if cycle.key == other.key:
                assert paper_value(cycle, "E_c") == paper_value(other, "E_c")
    assert paper_energy_ratio(cells["A_133"]) == 1.0
    assert paper_energy_ratio(set_2["A_311"]) == pytest.approx(397.01 / 498.29)
    assert [s.number for s in STUDY_SETS] == [1, 2, 3]
    assert math.isclose(CONDUCTANCE_PER_LABEL, 5.55e-9)
    assert dataclasses.is_dataclass(cells["A_331"])


def test_doctests():
    import doctest

    from pneumo_twin.models import paper_cases

    assert doctest.testmod(paper_cases).failed == 0
