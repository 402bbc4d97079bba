"""Compiled stretches of line-coupled blocks (``models/line_stretch.py``) against the
block-by-block path: the same machine, the same controllers, advanced in the same random
chunks, must give the same cycles, events, samples and balances.

The two paths run the same compiled functions. Compiled without fast-math they must agree bit
for bit (``test_stretches_are_bit_for_bit_without_fast_math``, in a process of its own); with
the network's fast-math kernels (the default) LLVM may order their sums differently inside the
stretch, and they agree to round-off, amplified by the integrator's step decisions."""

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

from pneumo_twin.models.live_machine import StampedCommands
from pneumo_twin.models.machine import MachineCoSimulation

DURATION = 1.6          # [s] per case


def _weak(plant):
    """The default machine with 4 mm supply pipes (a supply that sags and rings)."""
    machine = plant.machines[0]
    thin = [dataclasses.replace(u, supply_pipe=dataclasses.replace(u.supply_pipe,
                                                                   inner_diameter=0.004))
            for u in machine.units]
    return dataclasses.replace(plant, machines=(dataclasses.replace(machine, units=thin),))


def _stamped(rng, count, block):
    """Per unit, a controller with random EXTEND/RETRACT switches: some on block boundaries,
    some inside blocks, some closer together than a block."""
    controllers = []
    for _ in range(count):
        controller = StampedCommands()
        time, command, cycle = 0.05, 1.0, 0
        while time < DURATION:
            if command > 0:
                cycle += 1
            controller.push(time, command, cycle)
            kind = rng.integers(3)
            gap = rng.uniform(0.05, 0.4)
            if kind == 0:
                gap = round(gap / block) * block           # on a block boundary
            elif kind == 1:
                gap = rng.uniform(0.1, 0.9) * block        # inside the next block
            time += gap
            command = 1.0 - command
        controllers.append(controller)
    return controllers


def _run(plant, units, stretches, seed, *, controllers=None, start_times=None,
         output_interval=1e-3):
    rng = np.random.default_rng(seed)
    machine = plant.machines[0]
    options = {}
    if controllers is not None:
        options["controllers"] = controllers(np.random.default_rng(seed + 1), len(units))
    simulation = MachineCoSimulation(plant, machine, units=units, start_times=start_times,
                                     output_interval=output_interval, stretches=stretches,
                                     **options)
    blocks = {j: [] for j in range(len(units))}
    simulation.observer = lambda j, block, completed: blocks[j].append(block)
    total = int(DURATION / simulation.coupling_interval)
    while total > 0:
        chunk = min(total, int(rng.integers(1, 40)))
        simulation._advance_blocks(chunk)
        total -= chunk
    return simulation, blocks


def _samples(blocks):
    return np.concatenate([block.samples for block in blocks])


def _events(blocks):
    return [event for block in blocks for event in block.events]


CASES = {
    "default plant, work cycles": dict(),
    "staggered starts": dict(start_times=[0.0, 0.137, 0.291]),
    "stamped commands": dict(controllers=lambda rng, n: _stamped(rng, n, 3e-3 / 7)),
    "no samples": dict(output_interval=None, start_times=[0.02, 0.0, 0.05]),
}


def _compare(plant, units, case, weak, exact):
    """Run ``case`` both ways and compare: bit for bit (``exact``) or to round-off."""
    if weak:
        plant = _weak(plant)
        units = [dataclasses.replace(u, supply_pipe=m.supply_pipe)
                 for u, m in zip(units, plant.machines[0].units)]
    options = CASES[case]
    seed = 11 + 7 * list(CASES).index(case) + 3 * weak
    by_block, blocks_a = _run(plant, units, False, seed, **options)
    stretched, blocks_b = _run(plant, units, True, seed, **options)
    assert by_block._stretch is None and stretched._stretch is not None
    # the stretches did the work: every block but those holding a switch or an event
    assert stretched._stretch.blocks_run > 0.9 * stretched._blocks
    assert stretched.time == by_block.time
    assert sum(len(records) for records in stretched.records.values()) >= 2
    # exact: identical; else round-off, which the integrator's step decisions and the weak
    # supply's ringing amplify (measured: up to 3e-9 of a unit's largest cycle mass, 1e-4 of
    # a sample column)
    mass_tolerance, sample_tolerance, time_tolerance = (0.0, 0.0, 0.0) if exact else \
        (2e-5, 1e-3, 1e-6)
    for j, name in enumerate(stretched.unit_names):
        records_a, records_b = by_block.records[name], stretched.records[name]
        assert len(records_a) == len(records_b), name
        masses_a = np.array([record.air_mass("supply_port") for record in records_a])
        masses_b = np.array([record.air_mass("supply_port") for record in records_b])
        if masses_a.size:       # a cut-short cycle of random commands may draw next to nothing
            assert np.all(np.abs(masses_b - masses_a)
                          <= mass_tolerance * np.abs(masses_a).max()), name
        events_a, events_b = _events(blocks_a[j]), _events(blocks_b[j])
        assert [e.kind for e in events_a] == [e.kind for e in events_b], name
        assert np.all(np.abs(np.subtract([e.time for e in events_a],
                                          [e.time for e in events_b])) <= time_tolerance)
        samples_a, samples_b = _samples(blocks_a[j]), _samples(blocks_b[j])
        assert samples_a.shape == samples_b.shape
        if samples_a.size:
            assert np.array_equal(samples_a[:, 0], samples_b[:, 0])      # the same grid
            scale = np.abs(samples_a).max(axis=0)
            assert np.all(np.abs(samples_a - samples_b) <= sample_tolerance * scale), name
        totals_a, totals_b = by_block.models[j].totals, stretched.models[j].totals
        assert abs(totals_b.supply_mass - totals_a.supply_mass) \
            <= mass_tolerance * totals_a.supply_mass
    result_a, result_b = by_block.result(), stretched.result()
    assert np.all(np.abs(result_b.supply_pressure - result_a.supply_pressure)
                  <= sample_tolerance * result_a.supply_pressure)
    assert abs(result_b.regulator_inflow_mass - result_a.regulator_inflow_mass) \
        <= mass_tolerance * result_a.regulator_inflow_mass
    assert abs(result_b.mass_balance_error) < 1e-12      # [kg], to round-off
    assert abs(result_b.coupling_error) < 1e-12
    network_a, network_b = by_block.supply.network, stretched.supply.network
    assert network_b.step_count == network_a.step_count
    assert network_b.time == network_a.time


@pytest.mark.slow
@pytest.mark.parametrize("weak", [False, True], ids=["default supply", "4 mm supply pipes"])
@pytest.mark.parametrize("case", ["default plant, work cycles", "stamped commands"])
def test_stretches_compute_what_the_blocks_compute_to_round_off(plant, units, case, weak):
    _compare(plant, units, case, weak, exact=False)


@pytest.mark.skipif(os.environ.get("PNEUMO_TWIN_EXACT_MATH") != "1",
                    reason="run by test_stretches_are_bit_for_bit_without_fast_math")
@pytest.mark.parametrize("weak", [False, True], ids=["default supply", "4 mm supply pipes"])
@pytest.mark.parametrize("case", list(CASES))
def test_exact_math_stretches(plant, units, case, weak):
    _compare(plant, units, case, weak, exact=True)


@pytest.mark.slow
def test_stretches_are_bit_for_bit_without_fast_math(tmp_path):
    """Every case, both supplies, in a process that compiles the network without fast-math
    (its own numba cache): the stretches then compute exactly what the blocks compute."""
    environment = dict(os.environ, PNEUMO_TWIN_EXACT_MATH="1",
                       NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           f"{__file__}::test_exact_math_stretches"], env=environment,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert f"{2 * len(CASES)} passed" in done.stdout, done.stdout[-2000:]


def test_the_filter_coupling_the_held_wave_and_the_ideal_supply_go_block_by_block(plant,
                                                                                   units):
    machine = plant.machines[0]
    for options in (dict(coupling="filter"), dict(wave_hold="zero_order"),
                    dict(supply_model="ideal")):
        simulation = MachineCoSimulation(plant, machine, units=units, **options)
        assert simulation._stretch is None, options


def test_a_supply_or_unit_replaced_after_construction_sees_every_block(plant, units):
    """A study that wraps the supply (or a unit) to record it gets every block through the
    wrapper: the stretches never step around it."""
    simulation = MachineCoSimulation(plant, plant.machines[0], units=units)
    supply = simulation.supply
    calls = []

    class Recording:
        def __getattr__(self, name):
            return getattr(supply, name)

        def advance(self, duration, draws):
            calls.append(duration)
            return supply.advance(duration, draws)

    simulation.supply = Recording()
    simulation.advance(40 * simulation.coupling_interval)
    assert len(calls) == 40 and simulation._stretch.blocks_run == 0
