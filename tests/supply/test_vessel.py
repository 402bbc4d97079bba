"""Vessel filling: the isothermal and adiabatic limits bound the stored mass."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.pipe_line import PipeNetwork
from pneumo_twin.physics.valve_flow import mass_flow_iso6358
from pneumo_twin.physics.vessel import (vessel_internal_energy, vessel_pressure, vessel_rates,
                                        vessel_temperature)

R, GAMMA, CV = 287.05, 1.4, 287.05 / 0.4
VOLUME, P0, T0, P_SUPPLY, T_SUPPLY = 1e-3, 1.0e5, 293.15, 7.0e5, 293.15


def _fill(mode, duration):
    def rates(t, state):
        mass, energy = state
        temperature = vessel_temperature(mass, energy) if mode == "adiabatic" else T0
        pressure = vessel_pressure(mass, temperature, VOLUME)
        q = mass_flow_iso6358(P_SUPPLY, min(pressure, P_SUPPLY), T_SUPPLY, 1e-8, 0.3)
        dm, du, _ = vessel_rates([q], [T_SUPPLY], mode, wall_temperature=T0)
        return [dm, du]

    m0 = P0 * VOLUME / (R * T0)
    solution = solve_ivp(rates, (0.0, duration), [m0, vessel_internal_energy(m0, T0)],
                         rtol=1e-9, atol=1e-12, dense_output=True)
    return m0, solution


def test_isothermal_and_adiabatic_filling_bound_each_other():
    m0, iso = _fill("isothermal", 3.0)
    _, adi = _fill("adiabatic", 3.0)
    for t in np.linspace(0.05, 3.0, 12):
        m_iso, u_iso = iso.sol(t)
        m_adi, u_adi = adi.sol(t)
        t_adi = vessel_temperature(m_adi, u_adi)
        # adiabatic: the energy balance of a rigid volume filled from T_s, in closed form
        assert m_adi * CV * t_adi == pytest.approx(m0 * CV * T0 + (m_adi - m0) * GAMMA * CV
                                                   * T_SUPPLY, rel=1e-7)
        assert T0 < t_adi < GAMMA * T_SUPPLY
        assert vessel_temperature(m_iso, u_iso) == pytest.approx(T0)
        # the hot adiabatic gas reaches a higher pressure, so it takes no more mass (the same
        # while the valve is choked, p < b p_s)
        assert (vessel_pressure(m_adi, t_adi, VOLUME)
                >= vessel_pressure(m_iso, T0, VOLUME) * (1.0 - 1e-9))
        assert m_adi <= m_iso * (1.0 + 1e-9)
    # filled up to the supply: the adiabatic vessel took 1/gamma of the isothermal mass
    m_iso, _ = iso.sol(3.0)
    m_adi, u_adi = adi.sol(3.0)
    assert vessel_pressure(m_adi, vessel_temperature(m_adi, u_adi), VOLUME) > 0.995 * P_SUPPLY
    assert vessel_pressure(m_iso, T0, VOLUME) > 0.995 * P_SUPPLY
    expected_iso = (P_SUPPLY - P0) * VOLUME / (R * T0)
    expected_adi = (P_SUPPLY - P0) * VOLUME / (GAMMA * R * T_SUPPLY)
    assert m_iso - m0 == pytest.approx(expected_iso, rel=0.01)
    assert m_adi - m0 == pytest.approx(expected_adi, rel=0.01)


def test_network_vessel_filling_lies_between_the_limits():
    """The compiled network's vessel (filled through an orifice and a short pipe) obeys the
    same bounds: the adiabatic vessel ends hotter, fuller in pressure, lighter in mass."""
    results = {}
    for mode in ("isothermal", "adiabatic"):
        net = PipeNetwork(2e-5)
        net.add_reservoir("supply", P_SUPPLY, T_SUPPLY)
        net.add_pipe("line", 0.1, 0.008, initial_pressure=P_SUPPLY, heat_exchange="isothermal")
        net.add_volume("vessel", VOLUME, heat_exchange=mode, initial_pressure=P0)
        net.connect_volume("line", "left", "supply")
        net.connect_orifice("line", "right", "vessel", 1e-8, 0.3)
        net.build()
        stored = net.stored_mass()
        net.advance(100_000)
        results[mode] = net.volume_state("vessel")
        assert net.reservoir_outflow_mass("supply") == pytest.approx(
            net.stored_mass() - stored, rel=1e-9)
    (p_iso, t_iso, m_iso), (p_adi, t_adi, m_adi) = results["isothermal"], results["adiabatic"]
    m0 = P0 * VOLUME / (R * T0)
    assert t_iso == pytest.approx(T0) and T0 < t_adi < GAMMA * T_SUPPLY
    assert p_adi > p_iso and m_adi < m_iso
    assert p_iso > 0.99 * P_SUPPLY and p_adi > 0.99 * P_SUPPLY
    assert (m_adi - m0) / (m_iso - m0) == pytest.approx(1.0 / GAMMA, rel=0.02)


def test_vessel_functions_refuse_bad_input():
    with pytest.raises(DomainError):
        vessel_pressure(1.0, 293.15, 0.0)
    with pytest.raises(DomainError):
        vessel_rates([0.1], [293.15], "isothermal")
    with pytest.raises(DomainError):
        vessel_rates([0.1], [293.15], "polytropic")
