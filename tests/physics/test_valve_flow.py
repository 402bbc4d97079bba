"""ISO 6358 valve-way flow (paper Eq. 10-11): branches, cracking, reverse flow, regularisation."""

import math

import numpy as np
import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.constants import ISO6358_REFERENCE_DENSITY, ISO6358_REFERENCE_TEMPERATURE
from pneumo_twin.physics.valve_flow import (LAMINAR_RATIO_GAP, check_valve_way,
                                            flow_function_iso6358, is_choked, mass_flow_iso6358,
                                            signed_mass_flow_iso6358)

CONDUCTANCE = 4.4043e-8   # the paper's directional valve [m^3/(s Pa)]
B = 0.27
P_UP = 7.1e5


def test_choked_flow_is_independent_of_the_downstream_pressure():
    sonic = CONDUCTANCE * ISO6358_REFERENCE_DENSITY * P_UP * math.sqrt(
        ISO6358_REFERENCE_TEMPERATURE / 320.0)
    for downstream in (0.0, 1.0e5, B * P_UP):
        assert mass_flow_iso6358(P_UP, downstream, 320.0, CONDUCTANCE, B) == pytest.approx(
            sonic, rel=1e-12)
        assert is_choked(P_UP, downstream, B)
    just_subsonic = B * P_UP * 1.001
    assert not is_choked(P_UP, just_subsonic, B)
    assert mass_flow_iso6358(P_UP, just_subsonic, 320.0, CONDUCTANCE, B) < sonic


def test_subsonic_branch_is_the_ellipse_of_eq11():
    for ratio in (0.3, 0.5, 0.8, 0.99):
        expected = math.sqrt(1.0 - ((ratio - B) / (1.0 - B)) ** 2)
        assert flow_function_iso6358(P_UP, ratio * P_UP, B) == pytest.approx(expected, rel=1e-12)
    # A subsonic index other than 1/2.
    expected = (1.0 - ((0.6 - 0.4) / 0.6) ** 2) ** 0.7
    assert flow_function_iso6358(1e6, 6e5, 0.4, 0.7) == pytest.approx(expected, rel=1e-12)


def test_flow_is_continuous_at_the_critical_ratio():
    below = flow_function_iso6358(P_UP, B * P_UP * (1 - 1e-9), B)
    above = flow_function_iso6358(P_UP, B * P_UP * (1 + 1e-9), B)
    assert below == 1.0 and above == pytest.approx(1.0, abs=1e-6)


def test_cracking_pressure_closes_the_way_and_shifts_the_ellipse():
    cracking = 2.0e4
    upstream = 5.0e5
    for difference in (0.0, 1.0e4, cracking):
        assert mass_flow_iso6358(upstream, upstream - difference, 293.15, 3e-8, 0.3,
                                 cracking_pressure=cracking) == 0.0
    closing = 1.0 - cracking / upstream
    ratio = 0.8
    expected = math.sqrt(1.0 - ((ratio - 0.3) / (closing - 0.3)) ** 2)
    assert flow_function_iso6358(upstream, ratio * upstream, 0.3,
                                 cracking_pressure=cracking) == pytest.approx(expected, rel=1e-12)
    assert mass_flow_iso6358(upstream, upstream - 1.2 * cracking, 293.15, 3e-8, 0.3,
                             cracking_pressure=cracking) > 0.0


@pytest.mark.parametrize("subsonic_index", [0.5, 0.35, 1.0])
@pytest.mark.parametrize("cracking_pressure", [0.0, 2.0e4])
def test_laminar_branch_is_continuous_in_value_and_slope(subsonic_index, cracking_pressure):
    upstream = 4.0e5
    closing = 1.0 - cracking_pressure / upstream
    gap = LAMINAR_RATIO_GAP

    def phi(g):
        return flow_function_iso6358(upstream, (closing - g) * upstream, B, subsonic_index,
                                     cracking_pressure)

    step = gap * 1e-6
    inside, outside = phi(gap - step), phi(gap + step)
    assert inside == pytest.approx(outside, rel=1e-5)
    slope_inside = (phi(gap - step) - phi(gap - 3 * step)) / (2 * step)
    slope_outside = (phi(gap + 3 * step) - phi(gap + step)) / (2 * step)
    assert slope_inside == pytest.approx(slope_outside, rel=1e-4)
    # Monotonic and linear at zero pressure difference (finite slope, unlike Eq. 11 at m = 1/2).
    gaps = np.linspace(0.0, gap, 201)
    values = np.array([phi(g) for g in gaps])
    assert values[0] == 0.0 and np.all(np.diff(values) > 0.0)
    assert phi(1e-9) / 1e-9 == pytest.approx(phi(2e-9) / 2e-9, rel=1e-6)


def test_regularised_flow_approaches_eq11_outside_the_gap():
    g = 10 * LAMINAR_RATIO_GAP
    exact = math.sqrt(1.0 - ((1.0 - g - B) / (1.0 - B)) ** 2)
    assert flow_function_iso6358(P_UP, (1 - g) * P_UP, B) == pytest.approx(exact, rel=1e-12)


def test_reverse_flow_is_antisymmetric_and_vanishes_at_equal_pressures():
    forward, t_forward = signed_mass_flow_iso6358(6e5, 300.0, 2e5, 280.0, CONDUCTANCE, B)
    backward, t_backward = signed_mass_flow_iso6358(2e5, 280.0, 6e5, 300.0, CONDUCTANCE, B)
    assert forward > 0.0 and backward == -forward
    assert t_forward == t_backward == 300.0
    assert signed_mass_flow_iso6358(3e5, 290.0, 3e5, 300.0, CONDUCTANCE, B)[0] == 0.0


@pytest.mark.parametrize("arguments, parameter", [
    (dict(sonic_conductance=-1e-9, critical_pressure_ratio=0.3), "orifice.sonic_conductance"),
    (dict(sonic_conductance=1e-9, critical_pressure_ratio=1.0), "orifice.critical_pressure_ratio"),
    (dict(sonic_conductance=1e-9, critical_pressure_ratio=0.3, subsonic_index=0.0),
     "orifice.subsonic_index"),
    (dict(sonic_conductance=1e-9, critical_pressure_ratio=0.3, cracking_pressure=-1.0),
     "orifice.cracking_pressure"),
])
def test_bad_coefficients_raise_domain_error(arguments, parameter):
    with pytest.raises(DomainError) as error:
        check_valve_way("orifice", **arguments)
    assert error.value.parameter == parameter
    assert str(error.value).startswith(parameter + " = ")


def test_domain_error_message_names_value_and_range():
    with pytest.raises(DomainError, match=r"^orifice\.sonic_conductance = -1e-09: must be > 0 "
                                          r"m\^3/\(s Pa\)$"):
        check_valve_way("orifice", -1e-9, 0.3)
    with pytest.raises(DomainError, match="sonic_conductance"):
        mass_flow_iso6358(7e5, 1e5, 293.15, -1e-9, 0.3)
    with pytest.raises(DomainError, match="critical_pressure_ratio"):
        mass_flow_iso6358(7e5, 1e5, 293.15, 1e-9, 1.2)


@pytest.mark.parametrize("pipe_pressure", [1.2e5, 4.0e5, 6.2e5, 6.249e5, 6.3e5])
def test_line_coupled_supply_solves_its_pipe_end_relation(pipe_pressure):
    from pneumo_twin.physics.components import (directional_valve_way_flow,
                                                line_coupled_supply_flow)

    wave, impedance, conductance, ratio = 6.25e5, 6.8e6, 4.4043e-8, 0.27
    flow, _, supply = line_coupled_supply_flow(wave, impedance, 293.15, pipe_pressure, 293.15,
                                               conductance, ratio)
    # p_s = p_w - Z q, and q is the Eq. 13 supply-way flow at that p_s
    assert supply == pytest.approx(wave - impedance * flow, rel=1e-12, abs=1e-6)
    held, _ = directional_valve_way_flow(True, supply, 293.15, pipe_pressure, 293.15, 101325.0,
                                         293.15, conductance, ratio)
    assert flow == pytest.approx(held, rel=1e-12, abs=1e-15)
    # the line takes part of the pressure difference: less flow than with p_w held, same sign
    stiff, _ = directional_valve_way_flow(True, wave, 293.15, pipe_pressure, 293.15, 101325.0,
                                          293.15, conductance, ratio)
    assert abs(flow) < abs(stiff) and flow * stiff > 0.0
    no_line, _, held_supply = line_coupled_supply_flow(wave, 0.0, 293.15, pipe_pressure, 293.15,
                                                       conductance, ratio)
    assert (no_line, held_supply) == (stiff, wave)
