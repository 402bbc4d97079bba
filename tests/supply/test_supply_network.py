"""The Section 4.2 supply network: conservation, interface, ideal variant, grid convergence."""

import json

import numpy as np
import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import HeatExchange
from pneumo_twin.models.supply_network import (IdealSupply, SupplyNetwork, build_supply,
                                               grid_convergence_study)

from supply_cases import AMBIENT, DISTRIBUTION_PRESSURE, SET_PRESSURE


def _network(machine, **options):
    return SupplyNetwork(machine, distribution_pressure=DISTRIBUTION_PRESSURE, ambient=AMBIENT,
                         **options)


def test_open_network_balances_regulator_inflow_against_draws_and_storage(machine):
    supply = _network(machine)
    assert supply.cell_count == 800 + 2 * 240
    steps = 5000
    ramp = np.clip(np.arange(steps) / 500.0, 0.0, 1.0) * 0.02
    throughput = 0.0
    for draws in ([0.015, 0.0], [ramp, 0.005], {"unit_b": -0.004}, [0.0, 0.0]):
        block = supply.advance(0.1, draws)
        throughput = max(throughput, block.regulator_inflow_mass)
        assert block.valve_inlet_pressure.shape == (2, steps)
        assert block.time[0] == pytest.approx(supply.time - 0.1 + 2e-5)
        assert abs(block.mass_balance_error) < 1e-9 * throughput
    assert block.regulator_inflow_mass > 0.0
    drawn = 0.1 * np.array([0.015 + ramp.mean(), 0.005 - 0.004])
    np.testing.assert_allclose(block.unit_outflow_mass, drawn, rtol=1e-9)
    pressure, temperature = supply.valve_inlet_state()
    assert np.all(np.abs(pressure - SET_PRESSURE) < 0.1 * SET_PRESSURE)
    assert np.all(np.abs(temperature - AMBIENT.temperature) < 10.0)


def test_a_draw_lowers_the_inlet_pressure_of_its_unit_first(machine):
    supply = _network(machine, pipe_heat_exchange=HeatExchange(mode="adiabatic"))
    block = supply.advance(0.004, [0.015, 0.0])     # before the wave reaches the vessel
    drop_a = SET_PRESSURE - block.valve_inlet_pressure[0, -1]
    drop_b = SET_PRESSURE - block.valve_inlet_pressure[1, -1]
    # the expansion wave of the draw: about rho a u at the valve inlet, nothing yet at unit b
    rho = SET_PRESSURE / (287.05 * 293.15)
    velocity = 0.015 / (rho * np.pi / 4 * 0.008 ** 2)
    assert drop_a == pytest.approx(rho * 343.2 * velocity, rel=0.25)
    assert abs(drop_b) < 0.01 * drop_a


@pytest.mark.slow
def test_pressure_falls_along_the_flow_path_under_a_steady_draw(machine):
    supply = _network(machine)
    supply.advance(1.0, [0.01, 0.0])
    regulator_pressure, _ = supply.regulator_outlet_state()
    vessel_pressure, _, _ = supply.vessel_state()
    inlet_pressure, _ = supply.valve_inlet_state([0.01, 0.0])
    assert DISTRIBUTION_PRESSURE > regulator_pressure > vessel_pressure > inlet_pressure[0]
    # the regulator's proportional band (2e4 Pa) bounds its droop below the set point
    assert SET_PRESSURE - 2.0e4 < regulator_pressure < SET_PRESSURE


def _drop_at_a_steady_draw(machine, draw=0.01):
    """Vessel pressure minus the mean valve-inlet pressure of unit_a at a steady draw [Pa]."""
    supply = _network(machine)
    supply.advance(1.0, [draw, 0.0])
    block = supply.advance(0.5, [draw, 0.0])        # mean over the residual acoustic ringing
    vessel_pressure, _, _ = supply.vessel_state()
    return vessel_pressure, vessel_pressure - float(np.mean(block.valve_inlet_pressure[0]))


@pytest.mark.slow
def test_the_machine_sets_the_supply_pipes_friction_and_heat_exchange(machine, replace):
    drops = {}
    for friction, heat in (("none", "adiabatic"), ("blasius", "adiabatic"),
                           ("haaland", "isothermal")):
        vessel_pressure, drops[friction] = _drop_at_a_steady_draw(replace(
            machine, supply_pipe_friction=friction,
            supply_pipe_heat_exchange=HeatExchange(mode=heat)))
    # 2.4 m x 8 mm smooth pipe at 10 g/s (Re ~ 9e4): the dynamic head the flow gains plus
    # Darcy-Weisbach f L / D with Blasius' f; Haaland's smooth-pipe f is within a few %
    rho = vessel_pressure / (287.05 * 293.15)
    velocity = 0.01 / (rho * np.pi / 4 * 0.008 ** 2)
    dynamic = rho * velocity ** 2 / 2
    darcy = 0.3164 / (rho * velocity * 0.008 / 1.81e-5) ** 0.25
    assert drops["blasius"] == pytest.approx((1.0 + darcy * 2.40 / 0.008) * dynamic, rel=0.15)
    assert drops["haaland"] == pytest.approx(drops["blasius"], rel=0.15)
    # without friction only the entrance acceleration is left (the ringing is undamped)
    assert abs(drops["none"]) < 0.25 * drops["blasius"]


def test_ideal_supply_has_the_same_interface(machine):
    ideal = IdealSupply.from_machine(machine)
    block = ideal.advance(0.01, {"unit_a": 0.01})
    assert block.unit_names == ("unit_a", "unit_b")
    np.testing.assert_array_equal(block.valve_inlet_pressure, machine.supply_pressure)
    assert block.unit_outflow_mass == pytest.approx([1e-4, 0.0])
    assert block.regulator_inflow_mass == pytest.approx(1e-4)
    assert block.mass_balance_error == pytest.approx(0.0, abs=1e-15)
    assert isinstance(build_supply(machine, distribution_pressure=DISTRIBUTION_PRESSURE),
                      SupplyNetwork)


def test_bad_configuration_and_arguments_are_refused(machine, replace):
    unit = replace(machine.units[0], supply_pipe=None)
    with pytest.raises(DomainError) as error:  # the Machine parameter set refuses it
        replace(machine, units=(unit,))
    assert error.value.parameter == "units[0].supply_pipe"
    with pytest.raises(DomainError) as error:
        _network(machine, time_step=3e-5)
    assert error.value.parameter == "inlet_pipe.time_step" and "'inlet_pipe'" in str(error.value)
    supply = _network(machine)
    with pytest.raises(DomainError) as error:
        supply.advance(0.00003, [0.0, 0.0])
    assert error.value.parameter == "duration"
    with pytest.raises(DomainError):
        supply.advance(0.001, [0.0])
    with pytest.raises(DomainError):
        supply.advance(0.001, {"unit_z": 0.01})
    with pytest.raises(DomainError):
        supply.advance(0.001, [np.zeros(7), 0.0])


def test_coarser_grids_converge_towards_the_fine_one(machine_factory):
    machine = machine_factory(units=("unit_a",))
    dt = 1e-3
    t = np.arange(300) * dt
    draw = 0.015 * np.clip(t / 0.01, 0, 1) * np.clip((0.13 - t) / 0.01, 0, 1)
    runs = grid_convergence_study(machine, [draw], draw_time_step=dt,
                                  distribution_pressure=DISTRIBUTION_PRESSURE, ambient=AMBIENT)
    assert [r.grid_spacing for r in runs] == [0.04, 0.02, 0.01]
    assert [r.time_step for r in runs] == pytest.approx([8e-5, 4e-5, 2e-5])
    fine = runs[-1]
    for run in runs:   # every grid receives exactly the drawn mass of the history
        assert run.unit_outflow_per_cycle[0, 0] == pytest.approx(draw.sum() * dt, rel=1e-12)
    errors = [np.sqrt(np.mean((r.valve_inlet_pressure - fine.valve_inlet_pressure) ** 2))
              for r in runs[:-1]]
    assert errors[1] < errors[0]
    assert errors[0] < 0.05 * SET_PRESSURE


def test_numpy_baseline_runs_the_same_scheme():
    from pneumo_twin.bench.supply_bench import NumpyNetwork, _draws, section_42_network

    kernel = section_42_network()
    baseline = NumpyNetwork(section_42_network())
    draws = _draws(100, kernel.time_step)
    kernel.advance(100, draws)
    baseline.advance(draws)
    for row in range(3):    # density, momentum, energy
        scale = np.abs(kernel._cells[row]).max()
        np.testing.assert_allclose(baseline.cells[row], kernel._cells[row], rtol=1e-10,
                                   atol=1e-10 * scale)
    np.testing.assert_allclose(baseline.vf[:, :5], kernel._vf[:, :5], rtol=1e-10)


def test_bench_reports_its_figures(capsys):
    from pneumo_twin.bench.supply_bench import run

    result = run("json", simulated_seconds=0.01, baseline_steps=10, repeats=1)
    printed = json.loads(capsys.readouterr().out)
    for key in ("cells", "dt_s", "cell_updates_per_s", "real_time_factor",
                "baseline_real_time_factor", "speedup_vs_baseline", "warmup_s"):
        assert key in printed and printed[key] == result[key]
    assert 1100 <= printed["cells"] <= 1200 and printed["dt_s"] == 2e-5
