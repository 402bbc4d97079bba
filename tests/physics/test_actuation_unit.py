"""The assembled actuation-unit model: equations, conservation, block stepping, domain errors."""

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models import unit_kernel as kernel
from pneumo_twin.models.actuation_unit import ActuationUnitModel
from pneumo_twin.models.parameters import ForceWindow, Load, ValveWay, WorkCycle
from pneumo_twin.models.work_cycle import WorkCycleController, simulate_work_cycle
from pneumo_twin.physics.constants import HEAT_CAPACITY_RATIO, ISOCHORIC_HEAT_CAPACITY
from reference.paper_model import PaperModel, baseline_work_cycle


def _kernel_rhs_in_paper_variables(model, reference, paper, inputs, contact):
    """dy/dt of Eq. 16 from the compiled (mass, internal energy) right-hand side."""
    state = np.zeros(kernel.N_STATE)
    kernel.conservative_state(paper, model.parameters, state)
    mode = np.array([contact], dtype=np.int64)
    rates = np.empty(kernel.N_STATE)
    assert kernel.unit_rhs(state, model.parameters, inputs, mode, model.windows, rates,
                           np.empty(4))
    volume_alpha, rate_alpha, volume_beta, rate_beta = reference.volumes(
        paper[4], 0.0 if contact else paper[5])
    volumes = {0: (volume_alpha, rate_alpha), 2: (model.unit.pipe_alpha.volume, 0.0),
               6: (volume_beta, rate_beta), 8: (model.unit.pipe_beta.volume, 0.0)}
    result = np.empty(10)
    for slot, (volume, volume_rate) in volumes.items():
        mass = state[slot]
        mass_rate, energy_rate = rates[slot], rates[slot + 1]
        temperature, pressure = paper[slot], paper[slot + 1]
        result[slot] = (energy_rate - ISOCHORIC_HEAT_CAPACITY * temperature * mass_rate) / (
            ISOCHORIC_HEAT_CAPACITY * mass)
        result[slot + 1] = ((HEAT_CAPACITY_RATIO - 1.0) * energy_rate
                            - pressure * volume_rate) / volume
    result[4], result[5] = rates[kernel.S_POSITION], rates[kernel.S_VELOCITY]
    forward = inputs[kernel.I_VALVE_COMMAND] > 0.0
    return result, rates[kernel.Q_SUPPLY_ALPHA if forward else kernel.Q_SUPPLY_BETA]


_WINDOWS = (ForceWindow(force=100.0, start_fraction=0.3, end_fraction=1.0, during="forward"),
            ForceWindow(force=-30.0, start_fraction=0.0, end_fraction=0.5, during="always"),
            ForceWindow(force=20.0, start_fraction=0.2, end_fraction=0.6, during="backward"))


# Every input of the compiled right-hand side: heat modes, Eq. 12 with the orifice in parallel,
# a supply line impedance, a block-held external force, force windows and gravity.
@pytest.mark.parametrize("heat, coefficient, parallel, impedance, loaded", [
    ("isothermal", 0.0, False, False, False), ("adiabatic", 0.0, False, False, False),
    ("convective", 40.0, False, False, False), ("isothermal", 0.0, True, True, True),
    ("adiabatic", 0.0, True, False, True), ("convective", 40.0, False, True, True),
    ("convective", 15.0, True, True, False)])
def test_compiled_rhs_is_the_paper_model(unit_factory, ambient, heat, coefficient, parallel,
                                         impedance, loaded):
    unit = unit_factory(heat=heat, heat_transfer_coefficient=coefficient,
                        forces=_WINDOWS if loaded else (), incline_deg=30.0 if loaded else 0.0)
    model = ActuationUnitModel(unit, ambient, orifice_in_parallel=parallel)
    reference = PaperModel(unit, ambient, orifice_in_parallel=parallel)
    generator = np.random.default_rng(7)
    positions = np.concatenate([np.linspace(0.0, unit.stroke, 13),  # window edges and ramps
                                generator.uniform(0.0, unit.stroke, 47)])
    for position in positions:
        isothermal = heat == "isothermal"
        temperatures = (np.full(4, ambient.temperature) if isothermal
                        else generator.uniform(240.0, 360.0, 4))
        pressures = generator.uniform(0.9e5, 7.5e5, 4)
        paper = np.array([temperatures[0], pressures[0], temperatures[1], pressures[1],
                          position, generator.uniform(-2.0, 2.0),
                          temperatures[2], pressures[2], temperatures[3], pressures[3]])
        inputs = np.zeros(kernel.N_INPUTS)  # the kernel does not bounds-check: every slot read
        inputs[kernel.I_VALVE_COMMAND] = float(generator.integers(0, 2))
        inputs[kernel.I_SUPPLY_PRESSURE] = generator.uniform(3e5, 8e5)
        inputs[kernel.I_SUPPLY_TEMPERATURE] = generator.uniform(280.0, 310.0)
        inputs[kernel.I_EXTERNAL_FORCE] = generator.uniform(-80.0, 80.0) if loaded else 0.0
        # Z = a / A of a 4-8 mm supply pipe: 3e6 to 3e7 Pa s/kg.
        if impedance:
            inputs[kernel.I_SUPPLY_IMPEDANCE] = 10.0 ** generator.uniform(6.5, 7.5)
        contact = int(generator.integers(-1, 2))
        expected = reference.rates(paper, inputs[kernel.I_VALVE_COMMAND],
                                   inputs[kernel.I_SUPPLY_PRESSURE],
                                   inputs[kernel.I_SUPPLY_TEMPERATURE], contact=contact,
                                   external_force=inputs[kernel.I_EXTERNAL_FORCE],
                                   supply_impedance=inputs[kernel.I_SUPPLY_IMPEDANCE])
        got, supply_flow = _kernel_rhs_in_paper_variables(model, reference, paper, inputs,
                                                          contact)
        expected, expected_supply = np.array(expected[:10]), expected[10]
        scale = np.abs(expected) + np.array([1.0, 1e3, 1.0, 1e3, 1e-6, 1e-3] + [1.0, 1e3] * 2)
        assert np.all(np.abs(got - expected) <= 1e-9 * scale), (position, got - expected)
        assert supply_flow == pytest.approx(expected_supply, rel=1e-9, abs=1e-15)


def test_the_oracle_sees_each_input(unit_factory, ambient):
    # The inputs the random comparison covers do change the rates (so that test can fail).
    unit = unit_factory(heat="adiabatic", forces=_WINDOWS[:1])
    paper = [300.0, 3e5, 300.0, 5e5, 0.2, 0.5, 300.0, 2e5, 300.0, 1.5e5]
    plain = PaperModel(unit, ambient).rates(paper, 1.0, 7e5, 293.15)
    parallel = PaperModel(unit, ambient, orifice_in_parallel=True).rates(paper, 1.0, 7e5, 293.15)
    assert parallel[1] > plain[1]                   # more inflow into chamber alpha
    lined = PaperModel(unit, ambient).rates(paper, 1.0, 7e5, 293.15, supply_impedance=1e7)
    assert 0.0 < lined[10] < plain[10]              # p_s = p_w - Z q < p_w
    pushed = PaperModel(unit, ambient).rates(paper, 1.0, 7e5, 293.15, external_force=50.0)
    assert pushed[5] == pytest.approx(plain[5] - 50.0 / unit.load.moving_mass)


def _mass_residual(totals_change):
    return (totals_change.supply_mass - totals_change.exhausted_mass
            - totals_change.stored_mass)


@pytest.mark.parametrize("heat", ["isothermal", "adiabatic"])
def test_mass_is_conserved_over_a_cycle_and_a_periodic_run(unit_factory, ambient,
                                                           supply_pressure, heat):
    unit = unit_factory(heat=heat)
    cycle = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure)
    assert cycle.supply_mass > 0.0
    assert abs(cycle.conservation_residual) <= 1e-6 * cycle.supply_mass
    # The whole run from rest, every cycle included, in 10 ms blocks.
    model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure)
    start = model.totals
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    for _ in range(300):
        model.advance(0.01, controller, supply_pressure, ambient.temperature)
    change = model.totals.since(start)
    assert len(controller.forward_switch_times) >= 4
    assert abs(_mass_residual(change)) <= 1e-6 * change.supply_mass
    # Throttle bookkeeping: the net throttle flow is the chamber's mass change.
    assert change.throttle_mass_beta == pytest.approx(change.stored_mass_chamber_beta, abs=1e-12)


def test_blocks_of_10_ms_and_of_1_s_give_the_same_cycle(unit_factory, ambient, supply_pressure):
    unit = unit_factory(end_stop_pct=10.0)
    long_blocks = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                      block_duration=1.0, output_interval=None)
    short_blocks = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                       block_duration=0.01, output_interval=1e-3)
    for name in ("supply_mass", "chamber_beta_discharged_mass", "exhausted_mass_alpha",
                 "max_forward_velocity", "forward_motion_time", "period"):
        assert getattr(short_blocks, name) == pytest.approx(getattr(long_blocks, name), rel=1e-6)


def test_new_inputs_restart_the_integrator_at_the_block_start(unit_factory, ambient,
                                                              supply_pressure):
    unit = unit_factory()
    steady = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure)

    def periodic_mass(pressures):
        model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure)
        controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
        first = model.totals
        starts = []
        for k in range(400):
            block = model.advance(0.01, controller, pressures[k % 2], ambient.temperature)
            starts += [e for e in block.events if e.kind == "valve_switch" and e.valve_command > 0]
        change = model.totals.since(first)
        assert abs(_mass_residual(change)) <= 1e-6 * change.supply_mass
        return starts[-1].totals.since(starts[-2].totals).supply_mass

    # Alternating supply pressures 1 Pa apart rewind the integrator at every block.
    mass = periodic_mass((supply_pressure, supply_pressure + 1.0))
    assert mass == pytest.approx(steady.supply_mass, rel=2e-5)


def test_a_valve_command_held_per_block_drives_the_piston(unit_factory, ambient,
                                                          supply_pressure):
    model = ActuationUnitModel(unit_factory(), ambient, supply_pressure=supply_pressure)
    forward = [model.advance(0.01, 1.0, supply_pressure, ambient.temperature) for _ in range(80)]
    assert any(e.kind == "front_contact" for block in forward for e in block.events)
    assert model.contact == 1 and model.state[4] == model.stroke
    backward = [model.advance(0.01, 0.0, supply_pressure, ambient.temperature) for _ in range(80)]
    assert backward[0].events[0].kind == "valve_switch"
    assert model.contact == -1 and model.state[4] == 0.0


def test_bad_parameters_raise_domain_errors_naming_them(unit_factory, ambient):
    with pytest.raises(DomainError) as error:
        ValveWay(sonic_conductance=-1e-9, critical_pressure_ratio=0.3)
    assert error.value.parameter == "sonic_conductance"
    with pytest.raises(DomainError) as error:
        ValveWay(sonic_conductance=1e-9, critical_pressure_ratio=1.0)
    assert error.value.parameter == "critical_pressure_ratio"
    with pytest.raises(DomainError) as error:
        Load(moving_mass=0.0)
    assert error.value.parameter == "moving_mass"
    with pytest.raises(DomainError) as error:
        WorkCycle(dwell_time=-0.1)
    assert error.value.parameter == "dwell_time"
    with pytest.raises(DomainError, match=r"^work_cycle\.dwell_time = -0\.1: must be >= 0 s$"):
        WorkCycleController(-0.1, 0.1)
    unit = unit_factory()
    open_orifice = dataclasses.replace(unit.throttle_beta.orifice, sonic_conductance=None)
    missing = dataclasses.replace(unit, throttle_beta=dataclasses.replace(
        unit.throttle_beta, orifice=open_orifice),
        work_cycle=dataclasses.replace(unit.work_cycle, forward_velocity_target=1.0))
    with pytest.raises(DomainError) as error:
        ActuationUnitModel(missing, ambient)
    assert error.value.parameter == "throttle_beta.orifice.sonic_conductance"
    model = ActuationUnitModel(unit, ambient)
    with pytest.raises(DomainError, match="^duration"):
        model.advance(-1.0, 1.0, 7e5, 293.15)
    with pytest.raises(DomainError, match="^supply_pressure"):
        model.advance(0.1, 1.0, -7e5, 293.15)
    with pytest.raises(DomainError, match="^relative_tolerance"):
        ActuationUnitModel(unit, ambient, relative_tolerance=0.0)


@pytest.mark.slow
def test_physics_and_models_import_without_ros():
    code = ("import sys; sys.modules['rclpy'] = None; sys.modules['pneumo_msgs'] = None\n"
            "import pneumo_twin.physics.valve_flow, pneumo_twin.physics.components\n"
            "import pneumo_twin.physics.chamber, pneumo_twin.physics.piston\n"
            "import pneumo_twin.models.actuation_unit, pneumo_twin.models.work_cycle\n"
            "import pneumo_twin.models.throttle_target, pneumo_twin.bench.model_bench\n")
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join(path for path in sys.path if path))
    subprocess.run([sys.executable, "-c", code], check=True, env=environment)


@pytest.mark.parametrize("heat", ["isothermal", "adiabatic"])
def test_model_agrees_with_an_independent_scipy_integration(unit_factory, ambient,
                                                            supply_pressure, heat):
    # The oracle (also the bench's baseline): Eq. 6-13 in the paper's variables, solve_ivp (BDF),
    # phase by phase.
    unit = unit_factory(heat=heat)
    reference = baseline_work_cycle(unit, ambient, supply_pressure, ambient.temperature,
                                    rtol=1e-8)["supply_mass"][0]
    model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure,
                               relative_tolerance=1e-7)
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    starts = []
    while len(starts) < 2:
        block = model.advance(0.5, controller, supply_pressure, ambient.temperature)
        starts += [e for e in block.events if e.kind == "valve_switch" and e.valve_command > 0]
    mass = starts[1].totals.since(starts[0].totals).supply_mass
    assert mass == pytest.approx(reference, rel=1e-5)
