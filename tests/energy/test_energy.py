"""Energy per cycle (Eq. 31), steady-state reference, E_r, tau_pbeta (Eq. 33) and t_r."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from pneumo_twin.config import load_plant
from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import Operation, Pipe, Tariff
from pneumo_twin.physics import energy
from pneumo_twin.physics.constants import GAS_CONSTANT
from pneumo_twin.physics.energy import (JOULES_PER_KWH, chamber_beta_discharge_mass,
                                        chamber_volume_alpha, chamber_volume_beta,
                                        cycle_energy, discharge_time_constant, energy_ratio,
                                        joules_to_kwh, project_energy, project_energy_for,
                                        series_sonic_conductance, steady_state_air_mass,
                                        steady_state_side_mass, time_ratio, unit_time_ratio)

REPO = Path(__file__).resolve().parents[2]
PA, T = 101325.0, 293.15
E_M_PAPER = 405.12e3  # [J/kg]: every E_c of Tables 2-7 is a whole multiple of 0.01 g * e_m


@pytest.fixture(scope="module")
def unit_a():
    plant = load_plant(REPO / "config" / "plant.yaml")
    return plant.units()[0][1]


def _with_end_stop(unit, pct, dwell=None):
    cycle = dataclasses.replace(unit.work_cycle, end_stop_pct=pct,
                                dwell_time=unit.work_cycle.dwell_time if dwell is None else dwell)
    return dataclasses.replace(unit, work_cycle=cycle)


def test_cycle_energy_is_linear_in_mass_and_specific_energy():
    masses = np.array([0.0, 1e-3, 2.5e-3])
    assert np.allclose(cycle_energy(4e5, masses), 4e5 * masses)
    assert cycle_energy(2 * 4e5, 1e-3) == pytest.approx(2 * cycle_energy(4e5, 1e-3))
    with pytest.raises(DomainError, match="specific_energy"):
        cycle_energy(-1.0, 1e-3)


def test_papers_table_2_energies_are_whole_hundredths_of_a_gram():
    table_2_and_4_and_6 = [510.45, 494.24, 502.35, 469.94, 498.29, 397.01, 445.63, 473.99,
                           429.42, 486.14, 478.04, 437.53, 465.88]
    hundredths = np.array(table_2_and_4_and_6) / cycle_energy(E_M_PAPER, 1e-5)
    assert np.allclose(hundredths, np.round(hundredths), atol=0.02)


def test_time_ratio_reproduces_the_papers_table_3(unit_a):
    # Eq. 33 with V_cb,min = 2.70e-5 m^3 and C_eq = 5.55e-9 m^3/(s Pa): t_r = 2.05 at 0.1 s.
    tau = discharge_time_constant(2.70e-5, 5.55e-9, T)
    assert tau == pytest.approx(2.70e-5 / (GAS_CONSTANT * 5.55e-9 * 1.185 * math.sqrt(T * T)))
    assert round(time_ratio(0.1, tau), 2) == 2.05
    # The whole of Table 3 from the rig's geometry: s_es 0/10/20 %, t_d 0.1/0.3/0.5 s.
    c_dv = unit_a.directional_valve.sonic_conductance
    orifice = 1.0 / math.sqrt(1.0 / 5.55e-9 ** 2 - 1.0 / c_dv ** 2)  # C_eq = 5.55e-9 in series
    table_3 = {0.0: (2.05, 6.15, 10.25), 10.0: (1.33, 3.98, 6.63), 20.0: (0.98, 2.94, 4.90)}
    for pct, row in table_3.items():
        for dwell, expected in zip((0.1, 0.3, 0.5), row):
            unit = _with_end_stop(unit_a, pct, dwell)
            _, t_r = unit_time_ratio(unit, T, orifice_conductance=orifice)
            assert round(t_r, 2) == pytest.approx(expected, abs=0.011)


def test_time_constant_scales_with_volume_over_conductance():
    base = discharge_time_constant(3e-5, 6e-9)
    assert discharge_time_constant(6e-5, 6e-9) == pytest.approx(2 * base)
    assert discharge_time_constant(3e-5, 12e-9) == pytest.approx(base / 2)
    assert discharge_time_constant(3e-5, 6e-9, 4 * 293.15) == pytest.approx(base / 2)
    with pytest.raises(DomainError, match="sonic_conductance"):
        discharge_time_constant(3e-5, 0.0)


def test_series_conductance_rule():
    c1, c2 = 5.6e-9, 4.4043e-8
    c_eq = series_sonic_conductance(c1, c2)
    assert c_eq < min(c1, c2)
    assert c_eq == pytest.approx(series_sonic_conductance(c2, c1))
    assert series_sonic_conductance(c1) == pytest.approx(c1, rel=1e-15)
    assert series_sonic_conductance(c1, c1) == pytest.approx(c1 / math.sqrt(2))
    assert series_sonic_conductance(c1, 1e3) == pytest.approx(c1)
    # Exact for b = 0, m = 1/2 elements: the p^2 drops of the elliptic law add up.
    p_up, p_dw = 6e5, 2e5
    p_mid = math.sqrt((c1 ** 2 * p_up ** 2 + c2 ** 2 * p_dw ** 2) / (c1 ** 2 + c2 ** 2))
    q1 = c1 * math.sqrt(p_up ** 2 - p_mid ** 2)
    q2 = c2 * math.sqrt(p_mid ** 2 - p_dw ** 2)
    assert q1 == pytest.approx(q2)
    assert q1 == pytest.approx(c_eq * math.sqrt(p_up ** 2 - p_dw ** 2))
    with pytest.raises(DomainError, match=r"conductances\[1\]"):
        series_sonic_conductance(c1, -1.0)


def test_unit_time_ratio_needs_a_beta_orifice_conductance(unit_a):
    assert unit_a.throttle_beta.orifice.sonic_conductance is None  # set by the v_p target
    with pytest.raises(DomainError, match="throttle_beta.orifice.sonic_conductance"):
        unit_time_ratio(unit_a)


def test_chamber_volumes_follow_the_end_stop_geometry(unit_a):
    cyl = unit_a.cylinder
    assert chamber_volume_alpha(cyl, 0.0) == cyl.dead_volume_alpha
    assert chamber_volume_beta(cyl, cyl.max_stroke) == cyl.dead_volume_beta
    total = chamber_volume_alpha(cyl, 0.1) + chamber_volume_beta(cyl, 0.1)
    assert total == pytest.approx(cyl.dead_volume_alpha + cyl.dead_volume_beta
                                  + cyl.area_alpha * cyl.max_stroke)  # rodless


def test_chamber_beta_discharge_depends_on_the_end_stop_like_the_papers_table_2(unit_a):
    masses = {pct: steady_state_air_mass(_with_end_stop(unit_a, pct), 7.1e5, PA, T,
                                         accounting="chamber_beta_discharge")
              for pct in (0.0, 10.0, 20.0)}
    # Each 10 % of s_max of end-stop leaves A_beta * 0.03 m at p_a in the chamber.
    step = PA * unit_a.cylinder.area_beta * 0.03 / (GAS_CONSTANT * T)
    assert masses[0.0] - masses[10.0] == pytest.approx(step)
    assert masses[10.0] - masses[20.0] == pytest.approx(step)
    # The fully discharged entries of Table 2 (1.26, 1.24, 1.23 g at s_es = 0, 10, 20 %) are all
    # reproduced by one supply pressure.
    paper = {0.0: 1.26, 10.0: 1.24, 20.0: 1.23}

    def matches(p_s):
        return all(round(chamber_beta_discharge_mass(unit_a.cylinder,
                                                     _with_end_stop(unit_a, pct).stroke, p_s,
                                                     PA, T) * 1e3 + 1e-9, 2) == grams
                   for pct, grams in paper.items())
    assert any(matches(p_s) for p_s in np.arange(5e5, 8e5, 100.0))


def test_side_mass_counts_gauge_dead_volume_and_absolute_swept_volume():
    ps, v_dead, v_swept, v_pipe = 6e5, 2e-5, 1.5e-4, 7e-6
    m = steady_state_side_mass(ps, PA, v_dead + v_swept, v_dead, v_pipe, T)
    assert m == pytest.approx(((ps - PA) * (v_dead + v_pipe) + ps * v_swept) / (GAS_CONSTANT * T))
    assert steady_state_side_mass(PA, PA, 1e-4, 1e-4, 1e-5, T) == 0.0
    with pytest.raises(DomainError, match="supply_pressure"):
        steady_state_side_mass(0.5 * PA, PA, 1e-4, 1e-4, 0.0, T)


def test_supply_port_mass_is_both_sides_and_grows_with_the_pipes(unit_a):
    m = steady_state_air_mass(unit_a, 7.1e5, PA, T)
    beta_only = chamber_beta_discharge_mass(unit_a.cylinder, unit_a.stroke, 7.1e5, PA, T)
    assert m > 2 * beta_only * 0.9
    longer = dataclasses.replace(unit_a, pipe_alpha=Pipe(length=1.2, inner_diameter=0.004))
    extra = (7.1e5 - PA) * unit_a.pipe_alpha.volume / (GAS_CONSTANT * T)
    assert steady_state_air_mass(longer, 7.1e5, PA, T) - m == pytest.approx(extra)
    with pytest.raises(DomainError, match="accounting"):
        steady_state_air_mass(unit_a, 7.1e5, PA, T, accounting="nozzle")


def test_energy_ratio_is_at_most_one_when_the_mass_is_at_most_the_steady_state(unit_a):
    m_ss = steady_state_air_mass(unit_a, 7.1e5, PA, T, accounting="chamber_beta_discharge")
    e_ss = cycle_energy(E_M_PAPER, m_ss)
    masses = np.linspace(0.0, m_ss, 7)
    ratios = energy_ratio(cycle_energy(E_M_PAPER, masses), e_ss)
    assert np.all(ratios <= 1.0 + 1e-12) and ratios[-1] == pytest.approx(1.0)
    assert np.allclose(ratios, masses / m_ss)  # e_m cancels
    assert energy_ratio(1.1 * e_ss, e_ss) > 1.0


def test_projection_per_hour_shift_and_year():
    projection = project_energy(500.0, cycle_period=1.0, shift_hours=8.0, hours_per_year=4000.0)
    assert projection.cycles_per_hour == 3600.0
    assert projection.per_hour == pytest.approx(500.0 * 3600.0)
    assert projection.per_hour_kwh == pytest.approx(0.5)
    assert projection.per_shift_kwh == pytest.approx(4.0)
    assert projection.per_year_kwh == pytest.approx(2000.0)
    assert projection.cost_per_year is None and "cost_per_year" not in projection.as_dict()
    same = project_energy(500.0, cycles_per_hour=3600.0)
    assert same.per_year == pytest.approx(projection.per_year)
    assert joules_to_kwh(JOULES_PER_KWH) == 1.0


def test_projection_with_operation_and_tariff():
    projection = project_energy_for(450.0, 1.5, Operation(shift_hours=7.5, hours_per_year=3000.0),
                                    Tariff(price_per_kWh=0.2, currency="EUR"))
    per_year_kwh = 450.0 * (3600.0 / 1.5) * 3000.0 / 3.6e6
    assert projection.per_year_kwh == pytest.approx(per_year_kwh)
    assert projection.per_shift_kwh == pytest.approx(per_year_kwh / 3000.0 * 7.5)
    assert projection.cost_per_year == pytest.approx(0.2 * per_year_kwh)
    assert projection.as_dict()["currency"] == "EUR"


def test_projection_refuses_bad_inputs():
    with pytest.raises(DomainError, match="cycle_period"):
        project_energy(1.0)
    with pytest.raises(DomainError, match="cycle_period"):
        project_energy(1.0, cycle_period=1.0, cycles_per_hour=3600.0)
    with pytest.raises(DomainError, match="shift_hours"):
        project_energy(1.0, cycle_period=1.0, shift_hours=25.0)
    with pytest.raises(DomainError, match="cycle_period"):
        project_energy(1.0, cycle_period=0.0)


def test_doctests():
    import doctest
    assert doctest.testmod(energy).failed == 0
