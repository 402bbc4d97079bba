"""MacCormack pipe flow: wave speed and reflection, conservation, steady friction, stability."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.pipe_line import (PipeNetwork, air_dynamic_viscosity,
                                           darcy_friction_factor, largest_stable_time_step,
                                           sound_speed)

R = 287.05
GAMMA = 1.4


def _peak_time(time, signal):
    """Time of the maximum of a sampled pulse, refined by a parabola through three samples."""
    k = int(np.argmax(signal))
    y0, y1, y2 = signal[k - 1], signal[k], signal[k + 1]
    shift = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)
    return time[k] + shift * (time[1] - time[0])


def test_pressure_pulse_travels_at_the_speed_of_sound_and_reflects_at_a_closed_end():
    p0, t0 = 5.0e5, 293.15
    net = PipeNetwork(2e-5)
    net.add_pipe("tube", 3.0, 0.008, friction="none", initial_pressure=p0,
                 initial_temperature=t0)
    near, far = net.add_probe("cell", "tube", 120), net.add_probe("cell", "tube", 220)
    net.build()
    x = net.pipe_state("tube")["x"]
    # a small isentropic Gaussian pulse at x = 0.5 m, at rest: it splits into two halves
    pressure = p0 * (1.0 + 2e-3 * np.exp(-((x - 0.5) / 0.1) ** 2))
    density = p0 / (R * t0) * (pressure / p0) ** (1.0 / GAMMA)
    net._cells[0], net._cells[1], net._cells[2] = density, 0.0, pressure / (GAMMA - 1.0)
    a = math.sqrt(GAMMA * R * t0)
    samples = net.advance(int(2.1 / a / 2e-5))
    t, rise = samples.time, samples.pressure - p0
    x_near, x_far = x[120], x[220]

    def window(travel):
        return (t > (travel - 0.3) / a) & (t < (travel + 0.3) / a)

    direct, far_direct = window(x_near - 0.5), window(x_far - 0.5)
    t_near = _peak_time(t[direct], rise[near][direct])
    t_far = _peak_time(t[far_direct], rise[far][far_direct])
    assert (x_far - x_near) / (t_far - t_near) == pytest.approx(a, rel=0.02)
    # the left-going half reflects at the closed end x = 0 with the same sign (compression)
    late = window(0.5 + x_near)
    t_reflected = _peak_time(t[late], rise[near][late])
    assert t_reflected - t_near == pytest.approx(2.0 * 0.5 / a, rel=0.02)
    assert rise[near][late].max() > 0.8 * rise[near][direct].max() > 0.0
    assert rise[near][late].min() > -0.1 * rise[near][direct].max()


def _closed_network():
    net = PipeNetwork(2e-5)
    net.add_pipe("main", 0.5, 0.025, initial_pressure=6.0e5)
    net.add_pipe("branch", 0.4, 0.008, initial_pressure=4.0e5, friction="haaland",
                 roughness=1e-5)
    net.add_pipe("hot", 0.3, 0.006, initial_pressure=5.0e5, heat_exchange="convective",
                 heat_transfer_coefficient=50.0, wall_temperature=320.0)
    net.add_pipe("cold", 0.2, 0.006, initial_pressure=4.5e5, heat_exchange="isothermal")
    net.add_volume("vessel", 1e-3, heat_exchange="adiabatic", initial_pressure=4.5e5)
    net.add_volume("chamber", 2e-4, heat_exchange="isothermal", initial_pressure=6.0e5)
    net.connect_volume("main", "right", "vessel")
    net.connect_volume("branch", "left", "vessel")
    net.join(("branch", "right"), ("hot", "left"), ("cold", "left"))
    net.connect_orifice("hot", "right", "chamber", 2e-8, 0.3)
    return net


@pytest.mark.slow
def test_mass_is_conserved_in_a_closed_network_of_pipes_and_volumes():
    net = _closed_network()
    net.build()
    initial = net.stored_mass()
    start = [net.volume_state(v)[0] for v in ("vessel", "chamber")]
    for _ in range(10):
        net.advance(10_000)
    assert net.step_count == 100_000
    assert abs(net.stored_mass() / initial - 1.0) < 1e-6
    # and something did flow: the volumes moved towards a common pressure
    end = [net.volume_state(v)[0] for v in ("vessel", "chamber")]
    assert abs(end[0] - end[1]) < 0.2 * abs(start[0] - start[1])


@pytest.mark.slow
def test_steady_pipe_flow_matches_isothermal_darcy_weisbach():
    """p1^2 - p2^2 = G^2 R T (f L / D + 2 ln(p1 / p2)) for isothermal compressible flow in a
    pipe of constant f (Shapiro 1953, vol. 1 ch. 6; Crane TP-410 eq. 1-6)."""
    t, d, q = 293.15, 0.008, 0.012
    net = PipeNetwork(2e-5)
    net.add_pipe("line", 6.0, d, heat_exchange="isothermal", wall_temperature=t,
                 initial_temperature=t, initial_pressure=6.0e5)
    net.add_reservoir("supply", 6.0e5, t)
    net.connect_volume("line", "left", "supply")
    net.connect_flow("line", "right")
    net.advance(60_000, [q])
    state = net.pipe_state("line")
    i1, i2 = 50, 550
    p1, p2 = state["pressure"][i1], state["pressure"][i2]
    length = state["x"][i2] - state["x"][i1]
    assert np.ptp(state["density"] * state["velocity"]) < 1e-2 * q / (math.pi / 4 * d * d)
    g = q / (math.pi / 4 * d * d)
    reynolds = g * d / air_dynamic_viscosity(t)
    assert reynolds > 4000        # the turbulent branch
    f = 0.3164 / reynolds ** 0.25
    p2_expected = brentq(lambda p: p1 ** 2 - p ** 2 - g ** 2 * R * t
                         * (f * length / d + 2.0 * math.log(p1 / p)), 0.3 * p1, p1)
    assert p1 - p2 == pytest.approx(p1 - p2_expected, rel=0.05)


def test_friction_factor_branches():
    assert darcy_friction_factor(1000.0) == pytest.approx(0.064)
    assert darcy_friction_factor(1e5) == pytest.approx(0.3164 / 1e5 ** 0.25)
    # continuous through the transition, rough walls rub more
    assert darcy_friction_factor(2300.0 + 1e-9) == pytest.approx(64 / 2300, rel=1e-6)
    assert darcy_friction_factor(4000.0 - 1e-9) == pytest.approx(darcy_friction_factor(4000.0))
    assert (darcy_friction_factor(1e5, 1e-3, "haaland")
            > darcy_friction_factor(1e5, 0.0, "haaland"))
    with pytest.raises(DomainError):
        darcy_friction_factor(1e5, model="moody")


def test_an_unstable_time_step_is_refused_at_construction():
    net = PipeNetwork(3e-5)
    net.add_pipe("supply_pipe", 2.4, 0.008, initial_temperature=293.15, wall_temperature=293.15)
    with pytest.raises(DomainError) as error:
        net.advance(10)
    message = str(error.value)
    wave = 1.3 * float(sound_speed(293.15))
    largest = largest_stable_time_step(0.01, wave)
    assert error.value.parameter == "supply_pipe.time_step"
    assert "'supply_pipe'" in message and f"{wave:.1f} m/s" in message
    assert f"{largest:.4g} s" in message and largest < 3e-5
    assert net.step_count == 0 and net.time == 0.0
    # the largest stable step named is accepted
    ok = PipeNetwork(largest)
    ok.add_pipe("supply_pipe", 2.4, 0.008)
    ok.advance(10)


def test_a_step_that_would_break_the_cfl_condition_while_running_is_refused():
    # no Mach allowance at build time: the step passes with the fluid at rest ...
    dt = largest_stable_time_step(0.01, float(sound_speed(293.15))) * 0.98
    net = PipeNetwork(dt, design_mach=0.0)
    net.add_pipe("line", 1.0, 0.008, initial_pressure=7e5)
    net.add_reservoir("supply", 7e5, 293.15)
    net.connect_volume("line", "left", "supply")
    net.connect_flow("line", "right")
    # ... and a draw that accelerates the flow breaks it
    with pytest.raises(DomainError) as error:
        net.advance(5000, [0.02])
    assert error.value.parameter == "line.time_step"
    assert "wave speed |u| + a reached" in str(error.value)
    assert 0 < net.step_count < 5000
    # the network is kept, finite, at the start of the refused step: its fastest wave is the
    # one named, beyond the limit, and the largest stable step named is below dt
    state = net.pipe_state("line")
    assert np.all(np.isfinite(state["pressure"])) and np.all(state["pressure"] > 0)
    wave = np.max(np.abs(state["velocity"]) + np.sqrt(GAMMA * state["pressure"]
                                                      / state["density"]))
    assert f"{wave:.1f} m/s" in str(error.value)
    assert wave * dt / 0.01 > 1.0
    assert f"{largest_stable_time_step(0.01, wave):.4g} s" in str(error.value)


def test_a_draw_beyond_the_choked_capacity_is_limited_by_the_sonic_end_not_refused():
    net = PipeNetwork(1e-5, design_mach=1.0)      # a sonic end: |u| + a up to 1.83 a
    net.add_pipe("line", 0.2, 0.004, initial_pressure=2e5)
    net.connect_flow("line", "right")
    net.advance(10, [0.1])
    passed = net.flow_mass(0)
    assert 0.0 < passed < 0.1 * 10 * 1e-5                 # the end passed less than drawn
    assert passed + net.flow_backlog(0) == pytest.approx(0.1 * 10 * 1e-5, rel=1e-12)
