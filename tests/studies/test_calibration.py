"""The calibrated default plant reproduces the paper's case A (Tables 2-7) within the targets.

The reference values are the PAPER's (pneumo_twin.models.paper_cases.PAPER_TABLES), not model
outputs: E_c within 1 % (about one rounding step of the paper's 0.01 g) and t_r within 3 % in
every cell, with the paper's accounting (air discharged by chamber beta).
"""

import pytest

from pneumo_twin.models.paper_cases import case_cycles, paper_energy_ratio, paper_value

E_C_TARGET = 0.01
T_R_TARGET = 0.03


@pytest.fixture(scope="module")
def case_a(full_sweep):
    rows = [row for row in full_sweep.rows if row["case"] == "A"]
    assert len(rows) == 27
    return rows


def test_every_cell_of_tables_2_to_7_is_within_the_targets(case_a):
    cycles = {(c.set, c.i, c.j, c.k): c for c in case_cycles("A")}
    for row in case_a:
        cycle = cycles[(row["set"], row["i"], row["j"], row["k"])]
        paper_energy, paper_ratio = paper_value(cycle, "E_c"), paper_value(cycle, "t_r")
        assert row["E_c_J"] == pytest.approx(paper_energy, rel=E_C_TARGET), row["label"]
        assert row["t_r"] == pytest.approx(paper_ratio, rel=T_R_TARGET), row["label"]
        assert row["E_c_error_pct"] == pytest.approx(100 * (row["E_c_J"] / paper_energy - 1))


def test_the_fully_discharged_cells_pin_the_supply_pressure(case_a):
    # Table 2, t_d = 0.5 s: 1.26 / 1.24 / 1.23 g at s_es = 0 / 10 / 20 %, to the paper's 0.01 g.
    full = {row["end_stop_pct"]: row["air_mass_kg"] for row in case_a
            if row["set"] == 1 and row["k"] == 3}
    assert [round(full[pct] * 1e5) for pct in (0.0, 10.0, 20.0)] == [126, 124, 123]


def test_the_papers_effects_and_energy_ratios_are_reproduced(case_a):
    cell = {(row["i"], row["j"], row["k"]): row for row in case_a}
    energy = {key: row["E_c_J"] for key, row in cell.items()}
    # (i) dwell: A_231 < A_232 = A_233, A_311 < A_312 < A_313; none along A_13k.
    assert energy[(2, 3, 1)] < energy[(2, 3, 2)] == pytest.approx(energy[(2, 3, 3)], rel=1e-4)
    assert energy[(3, 1, 1)] < energy[(3, 1, 2)] < energy[(3, 1, 3)]
    assert energy[(1, 3, 1)] == pytest.approx(energy[(1, 3, 3)], rel=2e-4)
    # (ii) velocity: A_311 < A_321 < A_331; (iii) end-stop: A_1j1 > A_2j1 > A_3j1.
    assert energy[(3, 1, 1)] < energy[(3, 2, 1)] < energy[(3, 3, 1)]
    for j in (1, 2, 3):
        assert energy[(1, j, 1)] > energy[(2, j, 1)] > energy[(3, j, 1)]
    # E_r against the paper's E_r (E_c over the fully discharged cell, Figure 16).
    for row in case_a:
        cycle = next(c for c in case_cycles("A", row["set"]) if c.label == row["label"])
        assert row["E_r"] == pytest.approx(paper_energy_ratio(cycle), abs=0.01)
    # The paper's largest overestimation of the steady-state method: about 25 % (A_311).
    worst = max(case_a, key=lambda row: row["E_ss_J"] / row["E_c_J"])
    assert worst["label"] == "A_311"
    assert 100 * (worst["E_ss_J"] / worst["E_c_J"] - 1) == pytest.approx(25.0, abs=1.5)
