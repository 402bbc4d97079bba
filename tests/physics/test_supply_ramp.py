"""A supply (wave) pressure that varies linearly over each block (``supply_pressure_end``): the
non-autonomous Rosenbrock step against the independent oracle, continuity, conservation."""

import numpy as np
import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models import unit_kernel as kernel
from pneumo_twin.models.actuation_unit import ActuationUnitModel
from reference.paper_model import PaperModel

IMPEDANCE = 6.8e6       # a / A of a 8 mm supply pipe [Pa s/kg]
BLOCK = 2.5e-3          # [s]


def _piecewise_linear(knots, time):
    """p(t) through the knots (k * BLOCK, knots[k])."""
    return float(np.interp(time, BLOCK * np.arange(len(knots)), knots))


def _ramped_run(model, knots, temperature, impedance, command=1.0):
    blocks = []
    for start, end in zip(knots, knots[1:]):
        blocks.append(model.advance(BLOCK, command, start, temperature,
                                    supply_impedance=impedance, supply_pressure_end=end))
    return blocks


def _oracle(unit, ambient, paper_start, knots, temperature, impedance, contact):
    """solve_ivp (LSODA, rtol 1e-9) of the paper-form right-hand side with the same p(t)."""
    from scipy.integrate import solve_ivp

    reference = PaperModel(unit, ambient)

    def rhs(time, y):
        return reference.rates(y[:10], 1.0, _piecewise_linear(knots, time), temperature,
                               contact=contact, supply_impedance=impedance)

    duration = BLOCK * (len(knots) - 1)
    y0 = np.append(paper_start, 0.0)
    scale = np.array([300, 1e5, 300, 1e5, 0.1, 1, 300, 1e5, 300, 1e5, 1e-6])
    solution = solve_ivp(rhs, (0.0, duration), y0, method="LSODA", rtol=1e-9,
                         atol=1e-9 * scale,
                         t_eval=BLOCK * np.arange(1, len(knots)))
    return solution.y


# Generated ramps: rising, falling, zig-zag, flat, across a wide pressure range.
RAMPS = [np.array(k) for k in (
    (6.0e5, 6.4e5, 5.8e5, 6.2e5, 6.0e5),
    (7.0e5, 6.5e5, 6.0e5, 5.5e5, 5.0e5),
    (5.0e5, 5.0e5, 6.5e5, 6.5e5, 5.5e5))] + [
    5.5e5 + 1.5e5 * np.random.default_rng(seed).random(5) for seed in range(2)]


@pytest.mark.parametrize("impedance", [0.0, IMPEDANCE])
@pytest.mark.parametrize("knots", RAMPS, ids=lambda k: "-".join(f"{v / 1e5:.2f}" for v in k))
def test_ramped_blocks_are_the_oracle_with_the_same_pressure_history(unit_factory, ambient,
                                                                      knots, impedance):
    unit = unit_factory()
    temperature = ambient.temperature
    # Side beta filled at the highest pressure: the piston stays on its stop for the run.
    model = ActuationUnitModel(unit, ambient, supply_pressure=float(knots.max()),
                               relative_tolerance=1e-7)
    paper_start = model.state.copy()
    contact = model.contact
    blocks = _ramped_run(model, knots, temperature, impedance)
    assert model.contact == contact        # the piston stays on its stop: one phase
    expected = _oracle(unit, ambient, paper_start, knots, temperature, impedance, contact)
    for k, block in enumerate(blocks):
        # chamber and pipe pressures of side alpha (the filling side) and the drawn mass
        for slot in (1, 3):
            assert block.state[slot] == pytest.approx(expected[slot, k], rel=2e-6), (k, slot)
        assert block.totals_end.supply_mass == pytest.approx(expected[10, k], rel=2e-5), k


def test_a_ramp_that_continues_keeps_its_step_size(unit_factory, ambient):
    """Blocks whose ramps join (start where the last ended) integrate as one: far fewer steps
    than the same pressures held per block, and the same result as one long ramp."""
    unit = unit_factory()
    start, end, blocks = 6.0e5, 6.4e5, 40
    pressures = np.linspace(start, end, blocks + 1)

    def run(held):
        model = ActuationUnitModel(unit, ambient, supply_pressure=start)
        for a, b in zip(pressures, pressures[1:]):
            model.advance(0.2 / blocks, 1.0, float(a), ambient.temperature,
                          supply_impedance=IMPEDANCE,
                          supply_pressure_end=None if held else float(b))
        return model

    joined, held = run(False), run(True)
    one = ActuationUnitModel(unit, ambient, supply_pressure=start)
    one.advance(0.2, 1.0, start, ambient.temperature, supply_impedance=IMPEDANCE,
                supply_pressure_end=end)
    assert joined.totals.supply_mass == pytest.approx(one.totals.supply_mass, rel=1e-5)
    assert joined.counters[kernel.K_STEPS] < 0.5 * held.counters[kernel.K_STEPS]


def test_ramped_blocks_conserve_mass_over_a_work_cycle(unit_factory, ambient):
    from pneumo_twin.models.work_cycle import WorkCycleController

    unit = unit_factory()
    model = ActuationUnitModel(unit, ambient, supply_pressure=6.0e5)
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    first = model.totals
    rng = np.random.default_rng(3)
    pressure = 6.0e5
    for _ in range(1500):           # 1.5 s of 1 ms blocks, p_w wandering +-30 kPa
        following = float(np.clip(pressure + rng.normal(0.0, 5e3), 5.7e5, 6.3e5))
        model.advance(1e-3, controller, pressure, ambient.temperature,
                      supply_impedance=IMPEDANCE, supply_pressure_end=following)
        pressure = following
    change = model.totals.since(first)
    residual = change.supply_mass - change.exhausted_mass - (model.totals.stored_mass
                                                             - first.stored_mass)
    assert change.supply_mass > 1e-4                         # it cycled
    assert abs(residual) <= 1e-9 * change.supply_mass


def test_a_ramp_with_a_return_side_pressure_is_refused(unit_factory, ambient):
    model = ActuationUnitModel(unit_factory(), ambient, supply_pressure=6.0e5)
    with pytest.raises(DomainError, match="supply_pressure_end"):
        model.advance(1e-3, 1.0, 6.0e5, ambient.temperature, return_supply_pressure=4e5,
                      supply_pressure_end=6.1e5)
    with pytest.raises(DomainError, match="supply_pressure_end"):
        model.advance(1e-3, 1.0, 6.0e5, ambient.temperature, supply_pressure_end=-1.0)
