"""The measured route (paper steps 1b-3b) on analytic pulse trains with noise."""

import numpy as np
import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models.measured import (cumulative_mass, marker_boundaries, measure_cycles,
                                         measure_record, rising_edges)
from pneumo_twin.records import RecordError, write_record

RATE = 1000.0  # [Hz]


def pulse_train(n_cycles=12, seed=0, noise=0.01, lead_in=0.37, tail=0.41):
    """Cycles of varying period; in each, a forward and a backward sin^2 pulse of known mass.

    Returns (time, flow, command, marker, starts, masses); ``noise`` is the standard deviation
    of white noise on the flow as a fraction of the largest peak.
    """
    rng = np.random.default_rng(seed)
    periods = rng.uniform(0.8, 1.2, n_cycles)
    starts = lead_in + np.concatenate([[0.0], np.cumsum(periods)])
    t = np.arange(0.0, starts[-1] + tail, 1.0 / RATE)
    flow = np.zeros_like(t)
    command = np.zeros_like(t)
    marker = np.zeros_like(t)
    masses = []
    peaks_f = rng.uniform(5e-3, 8e-3, n_cycles)    # [kg/s]
    peaks_b = rng.uniform(4e-3, 7e-3, n_cycles)
    for k in range(n_cycles):
        t0, half = starts[k], 0.5 * periods[k]
        for t_pulse, peak, width in ((t0, peaks_f[k], 0.25), (t0 + half, peaks_b[k], 0.18)):
            inside = (t >= t_pulse) & (t < t_pulse + width)
            flow[inside] += peak * np.sin(np.pi * (t[inside] - t_pulse) / width) ** 2
        masses.append(peaks_f[k] * 0.25 / 2 + peaks_b[k] * 0.18 / 2)
        command[(t >= t0) & (t < t0 + half)] = 1.0
        marker[t >= t0] = k + 1
    # A partial cycle before the first start: the valve is on and air flows.
    command[t < lead_in - 0.2] = 1.0
    flow[t < 0.1] += 3e-3
    command[t >= starts[-1]] = 1.0  # the next cycle starts, not complete
    marker[t >= starts[-1]] = n_cycles + 1
    flow += rng.normal(0.0, noise * max(peaks_f.max(), peaks_b.max()), t.size)
    return t, flow, command, marker, starts, np.array(masses)


def test_per_cycle_mass_is_recovered_within_1_percent_with_noise():
    t, flow, command, _, starts, masses = pulse_train()
    cycles = measure_cycles(t, mass_flow=flow, valve_command=command)
    assert cycles.count == masses.size
    assert np.allclose(cycles.start, starts[:-1], atol=1.0 / RATE)
    assert np.allclose(cycles.duration, np.diff(starts), atol=2.0 / RATE)
    assert np.max(np.abs(cycles.mass / masses - 1.0)) < 0.01


def test_cycle_marker_gives_the_same_cycles():
    t, flow, _, marker, starts, masses = pulse_train(seed=1)
    cycles = measure_cycles(t, mass_flow=flow, cycle_marker=marker)
    assert cycles.boundary == "cycle_marker" and cycles.count == masses.size
    assert np.max(np.abs(cycles.mass / masses - 1.0)) < 0.01


def test_zero_mean_noise_does_not_bias_the_mass():
    # Heavy noise (20 % of the peak): each cycle scatters, the mean over 200 cycles does not.
    t, flow, command, _, _, masses = pulse_train(n_cycles=200, seed=2, noise=0.2)
    cycles = measure_cycles(t, mass_flow=flow, valve_command=command)
    errors = cycles.mass - masses
    standard_error = np.std(errors) / np.sqrt(errors.size)
    assert np.std(errors) > 3e-3 * np.mean(masses)        # the noise is really there
    assert abs(np.mean(errors)) < 4.0 * standard_error
    # The scatter matches white noise integrated over a cycle: sigma sqrt(T dt).
    sigma = 0.2 * 8e-3
    assert np.std(errors) == pytest.approx(sigma * np.sqrt(1.0 / RATE), rel=0.25)


def test_cumulative_mass_column_gives_the_same_masses():
    t, flow, command, _, _, masses = pulse_train(seed=3, noise=0.0)
    running = cumulative_mass(t, flow)
    rng = np.random.default_rng(3)
    noisy = running + rng.normal(0.0, 2e-6, t.size)  # 2 mg of noise on the published total
    cycles = measure_cycles(t, cumulative=noisy, valve_command=command)
    assert cycles.integrated == "cumulative_mass"
    assert np.max(np.abs(cycles.mass / masses - 1.0)) < 0.01


def test_command_chatter_inside_the_dead_band_adds_no_edges():
    t = np.arange(0.0, 3.0, 1e-3)
    command = ((t % 1.0) < 0.5).astype(float) * 24.0   # 0/24 V, rising at 1 s and 2 s
    command[(t > 1.2) & (t < 1.3)] = 12.0 + 2.0 * np.sin(2e3 * t[(t > 1.2) & (t < 1.3)])
    edges = rising_edges(t, command)
    assert np.allclose(edges, [1.0, 2.0], atol=1e-3)
    # Without hysteresis the chatter around 12 V would count.
    assert rising_edges(t, command, hysteresis=0.0).size > 2


def test_marker_boundaries_accept_counters_and_pulses():
    t = np.arange(6.0)
    assert np.array_equal(marker_boundaries(t, [0, 1, 1, 2, 2, 3]), [1.0, 3.0, 5.0])
    assert np.array_equal(marker_boundaries(t, [0, 1, 0, 0, 1, 0]), [1.0, 4.0])


def test_a_record_without_a_complete_cycle_is_refused():
    t = np.arange(0.0, 1.0, 1e-3)
    with pytest.raises(DomainError, match="at least 2 cycle starts"):
        measure_cycles(t, mass_flow=np.ones_like(t), valve_command=(t > 0.5).astype(float))
    with pytest.raises(DomainError, match="at least 2"):
        measure_cycles(t, mass_flow=np.ones_like(t), valve_command=np.zeros_like(t))
    with pytest.raises(DomainError, match="mass_flow"):
        measure_cycles(t, valve_command=np.zeros_like(t))


def test_measure_record_reads_a_csv_in_grams(tmp_path):
    t, flow, command, _, _, masses = pulse_train(seed=4)
    path = tmp_path / "flow.csv"
    write_record(path, {"time_s": t, "mass_flow_g_per_s": flow * 1e3, "valve_command": command},
                 comments=["synthetic pulse train"], formats={"time_s": ".4f"})
    cycles = measure_record(path)
    assert np.max(np.abs(cycles.mass / masses - 1.0)) < 0.01
    assert np.allclose(cycles.energy(4e5), 4e5 * cycles.mass)


def test_measure_record_names_the_command_column_when_no_cycle_is_complete(tmp_path):
    path = tmp_path / "flow.csv"
    path.write_text("time_s,mass_flow_kg_per_s,valve_command\n0,0,0\n1,1,1\n2,0,1\n")
    with pytest.raises(RecordError) as info:
        measure_record(path)
    assert info.value.column == "valve_command" and "1 cycle start" in str(info.value)
