"""The line coupling's block: the delayed incoming wave must not pump the supply pipes' ringing,
on every grid the default block rule (``coupling.line_coupling_interval``) is applied to."""

import numpy as np
import pytest

from pneumo_twin.models.coupling import line_coupling_interval
from pneumo_twin.models.machine import MachineCoSimulation

DURATION = 1.2          # [s]: the first cycle of every unit and the ringing after it
SETTLED = 0.5           # [s] ringing measured after this


def _run(plant, grid, block=None, wave_hold="first_order"):
    from pneumo_twin.studies.extended_sensitivity import line_ringing

    return line_ringing(plant, duration=DURATION, settled=SETTLED, grid_spacing=grid,
                        coupling_interval=block, wave_hold=wave_hold)


@pytest.mark.slow
@pytest.mark.parametrize("grid", [0.04, 0.01])   # the live grid and the paper's
def test_the_default_block_leaves_the_ringing_and_the_masses_of_half_the_block(plant, grid):
    block, ringing, drawn = _run(plant, grid)
    assert block == pytest.approx(line_coupling_interval(plant.machines[0], grid))
    half, ringing_half, drawn_half = _run(plant, grid, block=block / 2)
    assert half == pytest.approx(block / 2)
    assert np.all(ringing < 1.25 * ringing_half), (ringing, ringing_half)
    for name, mass in drawn.items():        # each unit's air drawn over the run
        assert mass == pytest.approx(drawn_half[name], rel=1.5e-3), name


@pytest.mark.slow
def test_a_held_wave_over_1_ms_pumps_the_ringing_the_ramp_does_not(plant):
    """The mechanism the block rule guards against (reflection 1 - 2 beta exp(-i omega h)): the
    zero-order hold over 1 ms blocks on the 40 mm grid rings at least twice as hard as the
    converged coupling; the default (first-order, 0.5 ms) within 25 % of it."""
    _, held, _ = _run(plant, 0.04, block=1e-3, wave_hold="zero_order")
    _, default, _ = _run(plant, 0.04)
    _, fine, _ = _run(plant, 0.04, block=1.25e-4)
    assert np.all(held > 2.0 * fine), (held, fine)
    assert np.all(default < 1.25 * fine), (default, fine)


def test_an_unknown_wave_hold_is_refused(plant):
    from pneumo_twin.errors import DomainError

    with pytest.raises(DomainError, match="wave_hold"):
        MachineCoSimulation(plant, plant.machines[0], wave_hold="cubic")
