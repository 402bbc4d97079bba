"""Stretches of line-coupled blocks in one compiled call: a machine's units and its supply.

``MachineCoSimulation`` advances a machine block by block: the supply's incoming waves, every
unit over the block (``ActuationUnitModel.advance``), then the supply network under the units'
mean draws (``SupplyNetwork.advance``). With the line coupling on the live grid a block is
0.43 ms, and the Python around each unit's compiled step and around the network's compiled
steps costs more than the steps. ``line_stretch`` runs the same sequence for many blocks in
one call, with the same compiled functions on the same arrays in the same order. Its results
are those of the block-by-block path to round-off: bit for bit where the network's kernels are
compiled without fast-math; with it (the default, ``physics/pipe_line/_layout.py``) LLVM may
reorder their sums differently inside this call, and per-cycle masses agree to about 1e-10
relative (``tests/supply/test_line_stretch.py``).

It runs quiet blocks only, and hands back to the block-by-block path where Python has to act:

- a block in which a unit's valve switches (its controller's next switch falls inside the
  block) is not started (``STRETCH_SWITCH_DUE``);
- a unit that meets an end-stop contact or release (or whose integration fails) stops at that
  instant; the other units finish the block, and the call returns (``STRETCH_EVENT``) for the
  caller to record the event, tell the controller and finish the block of that unit before the
  supply's step;
- non-finite draws or a supply step refused by the network (CFL, non-physical state) return
  before or after the refused step (``STRETCH_BAD_DRAW``, ``STRETCH_NETWORK``) for the caller
  to raise the network's error.

Offers: ``LineStretch`` (the driver ``MachineCoSimulation`` uses), ``line_stretch`` (the
compiled stretch) and its return codes ``STRETCH_*``, ``MAX_STRETCH_BLOCKS``.
"""

import math

import numpy as np
from numba import njit
from numba.typed import List

from pneumo_twin.models.rosenbrock import (C_STALE, C_TIME, N_SAMPLE_COLUMNS, STATUS_END,
                                           STATUS_SWITCH, advance_kernel, interpolate_state)
from pneumo_twin.models.unit_rhs import (I_EXTERNAL_FORCE, I_RAMP_PRESSURE, I_RAMP_TIME,
                                         I_SUPPLY_IMPEDANCE, I_SUPPLY_PRESSURE,
                                         I_SUPPLY_PRESSURE_RATE, I_SUPPLY_TEMPERATURE, N_STATE,
                                         Q_SUPPLY_ALPHA, Q_SUPPLY_BETA)
from pneumo_twin.physics.pipe_line._boundary import _end_flux
from pneumo_twin.physics.pipe_line._layout import _EF_P, _EF_T, _OK
from pneumo_twin.physics.pipe_line._maccormack import _advance_network
from pneumo_twin.physics.pipe_line.correlations import _sound_speed

__all__ = ["LineStretch", "MAX_STRETCH_BLOCKS", "line_stretch", "STRETCH_DONE",
           "STRETCH_SWITCH_DUE", "STRETCH_EVENT", "STRETCH_BAD_DRAW", "STRETCH_NETWORK"]

STRETCH_DONE = 0          # every block done
STRETCH_SWITCH_DUE = 1    # the next block holds a valve switch: not started
STRETCH_EVENT = 2         # units stopped inside the block (``unit_status``): supply not stepped
STRETCH_BAD_DRAW = 3      # a draw is not finite: supply not stepped
STRETCH_NETWORK = 4       # the network refused a step (status in ``network_status[0]``)

_compiled_sound_speed = njit(cache=True)(_sound_speed)


@njit(cache=True)
def line_stretch(n_blocks, interval, times, switch_times, previous_wave, supply_mass,
                 vectors, scalars, modes, modes_dense, parameters, windows, inputs, scales,
                 counters, sample_interval, sample_index, samples, written,
                 steps, time_step, pf, pi, cells, rows, ef, ei, vf, vi, rf, probes, info,
                 ends, areas, zero_flows, flows, network_samples,
                 draws, block_pressure, block_temperature, unit_status, network_status):
    """Advance up to ``n_blocks`` line-coupled blocks of ``interval`` [s] (see the module).

    Per unit j (lists and arrays indexed by unit): ``times[j]`` the unit's block-start time [s]
    (in/out), ``switch_times[j]`` its controller's next switch [s], ``previous_wave[j]`` the
    wave pressure of the previous block [Pa] (in/out, the ramp's start), ``supply_mass[j]``
    its cumulative supply-port mass at ``times[j]`` [kg] (in/out); its integrator memory
    (``vectors`` .. ``counters``, the model's own arrays) and its samples (``samples[j]`` from
    row ``written[j]`` on, at ``sample_interval[j]``, next index ``sample_index[j]``; in/out).

    The network (``steps`` of ``time_step`` per block, its arrays as ``PipeNetwork.advance``
    passes them; ``ends`` the end rows of the units' supply pipes at the valves, ``areas``
    their bores [m^2]) advances under ``draws`` [kg/s]; ``block_pressure[k]`` and
    ``block_temperature[k]`` receive the valve-inlet state at the end of block k, and
    ``network_samples[k % 2]`` the probe samples of block k.

    Returns ``(blocks done, code, network steps done)``; on ``STRETCH_EVENT``
    ``unit_status[j]`` is the kernel status of each unit that stopped inside the block (0 for
    the others, whose ``draws`` are set).
    """
    n_units = times.shape[0]
    wave = previous_wave.copy()
    temperature = previous_wave.copy()
    end_state = np.empty(N_STATE)
    network_steps = 0
    for k in range(n_blocks):
        for j in range(n_units):
            if scalars[j][C_TIME] != times[j] or switch_times[j] < times[j] + interval:
                return k, STRETCH_SWITCH_DUE, network_steps
        # the incoming waves, p_s = p_w - Z q (SupplyNetwork.line_coupling_state)
        for j in range(n_units):
            e = ends[j]
            _end_flux(e, 2, pf, pi, cells, ef, ei, vf, vi, zero_flows)
            wave[j] = ef[e, _EF_P]
            temperature[j] = ef[e, _EF_T]
        stopped = False
        for j in range(n_units):
            unit_status[j] = 0
            start = previous_wave[j]
            end = wave[j]
            impedance = _compiled_sound_speed(temperature[j]) / areas[j]
            memory = scalars[j]
            unit_inputs = inputs[j]
            # ActuationUnitModel.advance with supply_pressure=start, supply_pressure_end=end
            if (temperature[j] != unit_inputs[I_SUPPLY_TEMPERATURE]
                    or impedance != unit_inputs[I_SUPPLY_IMPEDANCE]):
                memory[C_STALE] = 1.0
                unit_inputs[I_SUPPLY_PRESSURE] = start
                unit_inputs[I_SUPPLY_TEMPERATURE] = temperature[j]
                unit_inputs[I_EXTERNAL_FORCE] = 0.0
                unit_inputs[I_SUPPLY_IMPEDANCE] = impedance
            rate = (end - start) / interval
            if rate != unit_inputs[I_SUPPLY_PRESSURE_RATE] or rate != 0.0:
                unit_inputs[I_SUPPLY_PRESSURE_RATE] = rate
                unit_inputs[I_RAMP_TIME] = times[j]
                unit_inputs[I_RAMP_PRESSURE] = start
                unit_inputs[I_SUPPLY_PRESSURE] = start
            end_time = times[j] + interval
            while True:
                status, sample_index[j], count = advance_kernel(
                    vectors[j], memory, modes[j], modes_dense[j], parameters[j], windows[j],
                    unit_inputs, scales[j], end_time, end_time, sample_interval[j],
                    sample_index[j], samples[j, written[j]:], counters[j])
                written[j] += count
                if status == STATUS_END:
                    break
                if status == STATUS_SWITCH:
                    if memory[C_TIME] >= end_time:
                        break
                    continue
                unit_status[j] = status
                break
            if unit_status[j] != 0:
                stopped = True
                continue
            times[j] = end_time
            interpolate_state(vectors[j], memory, modes[j], modes_dense[j], end_time,
                              end_state)
            mass = end_state[Q_SUPPLY_ALPHA] + end_state[Q_SUPPLY_BETA]
            draws[j] = (mass - supply_mass[j]) / interval
            supply_mass[j] = mass
        for j in range(n_units):
            previous_wave[j] = wave[j]
        if stopped:
            return k, STRETCH_EVENT, network_steps
        for j in range(n_units):
            if not math.isfinite(draws[j]):
                return k, STRETCH_BAD_DRAW, network_steps
            flows[0, j] = draws[j]
        block_samples = network_samples[k % 2]
        status, done, taken = _advance_network(steps, time_step, pf, pi, cells, rows, ef, ei,
                                               vf, vi, rf, flows, False, probes, 1,
                                               block_samples, info)
        network_steps += done
        if status != _OK:
            network_status[0] = status
            return k, STRETCH_NETWORK, network_steps
        for j in range(n_units):
            block_pressure[k, j] = block_samples[taken - 1, j, 0]
            block_temperature[k, j] = block_samples[taken - 1, j, 1]
    return n_blocks, STRETCH_DONE, network_steps


MAX_STRETCH_BLOCKS = 256
"""Most blocks of one stretch (bounds its buffers)."""


class LineStretch:
    """Runs stretches of a ``MachineCoSimulation``'s line-coupled blocks through
    ``line_stretch`` and brings the simulation's Python state up to date after each.

    Parameters
    ----------
    simulation : MachineCoSimulation
        Line coupling, first-order hold, extended supply.

    Attributes
    ----------
    blocks_run : int
        Blocks done whole in stretches so far.
    """

    def __init__(self, simulation):
        self.simulation = simulation
        supply = simulation.supply
        self.supply = supply
        self.models = list(simulation.models)
        self.network = supply.network
        self.ends, self.areas = supply.line_ends()
        n_flows = max(self.network.flow_count, 1)
        self.zero_flows = np.zeros(n_flows)
        self.flows = np.zeros((1, n_flows))
        self.steps = simulation.coupling_steps
        n_probes = self.network.kernel_arrays()[10].shape[0]
        self.network_samples = np.zeros((2, self.steps, n_probes, 2))   # odd and even blocks
        self.network_status = np.zeros(1, dtype=np.int64)
        self._memory_ids = None
        self._lists = None
        self.blocks_run = 0         # blocks done whole in stretches

    def _memory_lists(self):
        memories = [model.stretch_memory() for model in self.simulation.models]
        ids = tuple(id(array) for memory in memories for array in memory)
        if ids != self._memory_ids:
            lists = [List() for _ in memories[0]]
            for memory in memories:
                for items, array in zip(lists, memory):
                    items.append(array)
            self._lists, self._memory_ids = lists, ids
        return self._lists

    def run(self, blocks: int) -> int:
        """Advance up to ``blocks`` blocks in a stretch; return how many were done (0: the
        next block must go block by block, as it must when the simulation's supply or a unit
        model was replaced after construction)."""
        simulation = self.simulation
        wave = simulation._previous_wave
        if wave is None or blocks <= 0:
            return 0
        models, controllers = simulation.models, simulation.controllers
        # a supply or unit replaced since (a study's recording wrapper) sees every block
        if simulation.supply is not self.supply or any(
                model is not own for model, own in zip(models, self.models)):
            return 0
        output_interval = simulation.output_interval
        for j, (model, controller) in enumerate(zip(models, controllers)):
            if not model.stretch_ready(controller, float(wave[j]), output_interval):
                return 0
        blocks = min(int(blocks), MAX_STRETCH_BLOCKS)
        n = len(models)
        interval = simulation.coupling_interval
        times = np.array([model.time for model in models])
        switch_times = np.array([controller.next_switch_time(t)
                                 for controller, t in zip(controllers, times)])
        if not np.all(switch_times >= times + interval):
            return 0
        totals_start = [model.totals for model in models]
        supply_mass = np.array([totals.supply_mass for totals in totals_start])
        previous_wave = np.array(wave, dtype=float)
        sample_interval, sample_index = (np.array(values) for values in
                                         zip(*(model.stretch_samples() for model in models)))
        sample_index = sample_index.astype(np.int64)
        rows = (int(blocks * interval / output_interval) + 3 + 2 * blocks
                if output_interval else 0)
        samples = np.empty((n, rows, N_SAMPLE_COLUMNS))
        written = np.zeros(n, dtype=np.int64)
        draws = np.zeros(n)
        block_pressure = np.empty((blocks, n))
        block_temperature = np.empty((blocks, n))
        unit_status = np.zeros(n, dtype=np.int64)
        (time_step, pf, pi, cells, cell_rows, ef, ei, vf, vi, rf, probes,
         info) = self.network.kernel_arrays()
        start_times = times.copy()
        done, code, network_steps = line_stretch(
            blocks, interval, times, switch_times, previous_wave, supply_mass,
            *self._memory_lists(), sample_interval, sample_index, samples, written,
            self.steps, time_step, pf, pi, cells, cell_rows, ef, ei, vf, vi, rf, probes, info,
            self.ends, self.areas, self.zero_flows, self.flows, self.network_samples,
            draws, block_pressure, block_temperature, unit_status, self.network_status)
        if done == 0 and code == STRETCH_SWITCH_DUE:
            return 0
        self.blocks_run += done
        inside = code in (STRETCH_EVENT, STRETCH_BAD_DRAW, STRETCH_NETWORK)
        if code == STRETCH_EVENT:       # finish the block of the units stopped inside it
            for j in np.flatnonzero(unit_status):
                written[j], sample_index[j] = models[j].resume_stretch_block(
                    int(unit_status[j]), controllers[j], float(times[j] + interval),
                    int(sample_index[j]), samples[j], int(written[j]))
                times[j] = times[j] + interval
        last_start = self.network.counted_steps(self.steps, done,
                                                network_steps - self.steps * done)
        for j, model in enumerate(models):
            block = model.end_stretch(float(start_times[j]), float(times[j]),
                                      int(sample_index[j]), samples[j, :written[j]],
                                      totals_start[j], float(previous_wave[j]))
            if code == STRETCH_EVENT and unit_status[j]:
                draws[j] = (block.totals_end.supply_mass - supply_mass[j]) / interval
            simulation._observe_unit(j, block)
        simulation._previous_wave = previous_wave
        if done:
            simulation._note_blocks(block_pressure[:done], block_temperature[:done])
            last = self.network_samples[(done - 1) % 2]     # the last block the supply did
            simulation._last_supply_block = simulation.supply.block_from_samples(
                last_start + time_step * np.arange(1, self.steps + 1),
                np.ascontiguousarray(last[:, :n, 0].T), np.ascontiguousarray(last[:, :n, 1].T))
        if code == STRETCH_NETWORK:
            self.network.raise_step_error(int(self.network_status[0]), self.flows[0])
        if inside:                      # the supply's step of the last block, as block by block
            simulation._supply_step(draws)
            return done + 1
        return done
