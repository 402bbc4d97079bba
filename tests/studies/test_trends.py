"""Qualitative physics of every load case (A, B, C): the paper's effects (i)-(iii) and E_r.

Monotonicity is checked within the periodicity tolerance of the simulations (1e-4 relative):
fully discharged cycles differ only by that noise.
"""

import dataclasses

import pytest

from pneumo_twin.models.paper_cases import LOAD_CASES, CaseCycle
from pneumo_twin.studies.paper_sweep import paper_specs, result_row
from pneumo_twin.studies.runner import run_specs

NOISE = 2e-4      # [-] relative, twice the periodicity tolerance
E_R_SLACK = 1e-5  # [-]


def _energies(rows, case):
    return {(row["i"], row["j"], row["k"]): row["E_c_J"] for row in rows if row["case"] == case}


@pytest.mark.parametrize("case", ["A", "B", "C"])
@pytest.mark.parametrize("index, sign, effect", [
    (2, +1, "(i) longer dwell, more air"),
    (1, +1, "(ii) wider throttle (higher v_p), more air"),
    (0, -1, "(iii) larger end-stop position, less air"),
])
def test_energy_follows_the_papers_effects(full_sweep, case, index, sign, effect):
    energy = _energies(full_sweep.rows, case)
    compared = 0
    for key, value in energy.items():
        step = list(key)
        step[index] += 1
        following = energy.get(tuple(step))
        if following is not None:
            compared += 1
            assert sign * (following - value) >= -NOISE * value, (case, key, effect)
    assert compared >= 6


@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_energy_ratio_is_at_most_one_and_reaches_one_at_long_dwells(full_sweep, plant, case):
    rows = [row for row in full_sweep.rows if row["case"] == case]
    assert all(0.5 < row["E_r"] <= 1.0 + E_R_SLACK for row in rows)
    # E_r grows with t_r along every dwell series.
    for row in rows:
        for other in rows:
            if (other["i"], other["j"]) == (row["i"], row["j"]) and other["k"] > row["k"]:
                assert other["E_r"] >= row["E_r"] * (1 - NOISE)
    # E_r -> 1 as t_r grows: the widest regulation at s_es = 20 % with ever longer dwells.
    levels = LOAD_CASES[case]
    cycles = [CaseCycle(case=case, set=0, i=3, j=3, k=k, end_stop_pct=20.0,
                        velocity_label=levels.velocities[2], dwell_time=dwell)
              for k, dwell in enumerate((0.5, 1.5, 3.0), start=1)]
    specs = paper_specs(plant, cycles, trace_interval=None)
    results, _ = run_specs([spec for _, spec in specs], cache_dir=None, workers=1)
    long = [result_row(cycle, result, accounting="chamber_beta_discharge",
                       specific_energy=full_sweep.specific_energy)
            for cycle, result in zip(cycles, results)]
    ratios = [row["E_r"] for row in long]
    assert ratios == sorted(ratios) or max(ratios) - min(ratios) < NOISE
    assert long[-1]["t_r"] > 5.0
    assert 1.0 - 1e-3 <= long[-1]["E_r"] <= 1.0 + E_R_SLACK


def test_supply_port_accounting_is_about_twice_the_chamber_beta_discharge(full_sweep):
    for row in full_sweep.rows:
        assert 1.6 < row["supply_port_mass_kg"] / row["chamber_beta_mass_kg"] < 2.6
    assert dataclasses.is_dataclass(full_sweep)
