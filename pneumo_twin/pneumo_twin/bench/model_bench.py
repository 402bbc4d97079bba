"""Speed of the actuation-unit model against real time and a straightforward scipy baseline.

Offers: ``run(format="table" | "json")``, ``baseline_work_cycle``, ``case_a_unit``.

The case is the paper's case A unit of the default plant (``unit_a``: s_es = 20 %,
t_d = t_s = 0.1 s, isothermal) at v_p = 1 m/s. The model figure is the wall-clock time per
simulated second of ``ActuationUnitModel.advance`` running the work cycle on one core, in
1 s blocks (offline) and in 10 ms blocks (live); the baseline integrates the same equations
(Eq. 1, 6-13, the same laminar regularisation) in the paper's variables with
``scipy.integrate.solve_ivp`` (BDF) and a plain Python right-hand side, phase by phase with
terminal events, the way one would write it first. Numba's warm-up (compilation, or loading
its cache) is timed apart.

Run as ``python -m pneumo_twin.bench.model_bench [--json]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

import numpy as np

__all__ = ["run", "baseline_work_cycle", "case_a_unit"]

_GAS_CONSTANT = 287.05
_GAMMA = 1.4
_RHO0 = 1.185
_T0 = 293.15


def case_a_unit(end_stop_pct=20.0, forward_velocity=1.0, dwell_time=0.1):
    """The default plant's case-A unit with the given work cycle, and the plant's ambient.

    Returns
    -------
    tuple
        ``(ActuationUnit, Ambient, supply_pressure [Pa, absolute], supply_temperature [K])``.
    """
    from pneumo_twin.config import default_config_path, load_plant
    from pneumo_twin.models.parameters import WorkCycle

    plant = load_plant(default_config_path())
    machine, unit = next((m, u) for m, u in plant.units() if u.load_case == "A")
    cycle = WorkCycle(end_stop_pct=end_stop_pct, dwell_time=dwell_time,
                      stop_time=unit.work_cycle.stop_time,
                      forward_velocity_target=forward_velocity)
    unit = dataclasses.replace(unit, work_cycle=cycle)
    return unit, plant.ambient, machine.supply_pressure, machine.supply_temperature


def _flow_function(p_up, p_dw, b, m, cracking, gap):
    r = p_dw / p_up
    r_close = 1.0 - cracking / p_up
    if r >= r_close:
        return 0.0
    if r <= b:
        return 1.0
    span = r_close - b
    g = r_close - r
    delta = min(gap, 0.5 * span)
    if g >= delta:
        return (1.0 - ((r - b) / span) ** 2) ** m
    s = 1.0 - delta / span
    value = (1.0 - s * s) ** m
    slope = 2.0 * m * s * (1.0 - s * s) ** (m - 1.0) / span
    return g * ((2.0 * value / delta - slope) + (slope - value / delta) / delta * g)


def _flow(p_up, p_dw, t_up, way, gap, cracking=0.0):
    c, b, m = way
    return c * _RHO0 * p_up * math.sqrt(_T0 / t_up) * _flow_function(p_up, p_dw, b, m,
                                                                     cracking, gap)


def baseline_work_cycle(unit, ambient, supply_pressure, supply_temperature, cycles=1,
                        method="BDF", rtol=1e-6, gap=1e-3, stiction_velocity=1e-3):
    """Work cycles of the unit with solve_ivp and a plain Python right-hand side (baseline).

    Parameters
    ----------
    unit : ActuationUnit
        Orifice conductances set; isothermal or adiabatic heat exchange.
    ambient : Ambient
        p_a, absolute [Pa], and T_a [K].
    supply_pressure : float
        p_s, absolute [Pa].
    supply_temperature : float
        T_s [K].
    cycles : int
        Cycles to simulate from rest on the rear end-stop.
    method : str
        solve_ivp method ("BDF" or "LSODA").
    rtol : float
        solve_ivp relative tolerance [-].
    gap : float
        Laminar branch width of the flow function [-].
    stiction_velocity : float
        Friction stiction band [m/s].

    Returns
    -------
    dict
        ``simulated_time`` [s], ``supply_mass`` per cycle [kg] (list), ``rhs_calls``.
    """
    from scipy.integrate import solve_ivp

    cyl, load, valve = unit.cylinder, unit.load, unit.directional_valve
    area_a, area_b = cyl.area_alpha, cyl.area_beta
    stroke = unit.stroke
    p_a, t_a = ambient.pressure, ambient.temperature
    valve_way = (valve.sonic_conductance, valve.critical_pressure_ratio, valve.subsonic_index)
    sides = []
    for throttle, pipe in ((unit.throttle_alpha, unit.pipe_alpha),
                           (unit.throttle_beta, unit.pipe_beta)):
        check, orifice = throttle.check_valve, throttle.orifice
        sides.append(((check.sonic_conductance, check.critical_pressure_ratio,
                       check.subsonic_index), check.cracking_pressure,
                      (orifice.sonic_conductance, orifice.critical_pressure_ratio,
                       orifice.subsonic_index), pipe.volume))
    isothermal = unit.heat_exchange.mode == "isothermal"
    c_v = _GAS_CONSTANT / (_GAMMA - 1.0)
    gravity = load.moving_mass * 9.80665 * math.sin(math.radians(load.incline_deg))
    calls = [0]

    def side_rates(u_supplied, t_c, p_c, t_p, p_p, v_c, dv_c, side):
        check, cracking, orifice, v_p = side
        if p_p > p_c:
            q_tv, t_tv = _flow(p_p, p_c, t_p, check, gap, cracking), t_p
        else:
            q_tv, t_tv = -_flow(p_c, p_p, t_c, orifice, gap), t_c
        p_node, t_node = (supply_pressure, supply_temperature) if u_supplied else (p_a, t_a)
        if p_node > p_p:
            q_dv, t_dv = _flow(p_node, p_p, t_node, valve_way, gap), t_node
        else:
            q_dv, t_dv = -_flow(p_p, p_node, t_p, valve_way, gap), t_p
        m_c = p_c * v_c / (_GAS_CONSTANT * t_c)
        m_p = p_p * v_p / (_GAS_CONSTANT * t_p)
        if isothermal:
            dt_c = dt_p = 0.0
            dp_c = (_GAS_CONSTANT * t_c * q_tv - p_c * dv_c) / v_c
            dp_p = _GAS_CONSTANT * t_p * (q_dv - q_tv) / v_p
        else:
            dt_c = _GAMMA * q_tv * t_tv / m_c - dv_c * p_c / (c_v * m_c) - q_tv * t_c / m_c
            dp_c = -_GAMMA * dv_c * p_c / v_c + _GAMMA * _GAS_CONSTANT * q_tv * t_tv / v_c
            dt_p = ((q_tv - q_dv) * t_p / m_p + _GAMMA * q_dv * t_dv / m_p
                    - _GAMMA * q_tv * t_tv / m_p)
            dp_p = _GAMMA * _GAS_CONSTANT * (q_dv * t_dv - q_tv * t_tv) / v_p
        return dt_c, dp_c, dt_p, dp_p, q_dv

    def rhs(t, y, u, locked):
        calls[0] += 1
        x, v = y[4], (0.0 if locked else y[5])
        v_ca = cyl.dead_volume_alpha + area_a * x
        v_cb = cyl.dead_volume_beta + area_b * (cyl.max_stroke - x)
        alpha = side_rates(u > 0, y[0], y[1], y[2], y[3], v_ca, area_a * v, sides[0])
        beta = side_rates(u <= 0, y[6], y[7], y[8], y[9], v_cb, -area_b * v, sides[1])
        if locked:
            acceleration = 0.0
        else:
            drive = y[1] * area_a - y[7] * area_b - p_a * (area_a - area_b) - gravity
            friction = (load.coulomb_friction * math.tanh(v / stiction_velocity)
                        + load.viscous_friction * v)
            acceleration = (drive - friction) / load.moving_mass
        supply = alpha[4] if u > 0 else beta[4]
        return [alpha[0], alpha[1], alpha[2], alpha[3], v, acceleration,
                beta[0], beta[1], beta[2], beta[3], supply]

    def breakaway(direction):
        def event(t, y, u, locked):
            drive = y[1] * area_a - y[7] * area_b - p_a * (area_a - area_b) - gravity
            return direction * drive - load.coulomb_friction
        event.terminal = True
        event.direction = 1
        return event

    def reach(level, direction):
        def event(t, y, u, locked):
            return y[4] - level
        event.terminal = True
        event.direction = direction
        return event

    scale = np.array([t_a, supply_pressure, t_a, supply_pressure, stroke, 1.0, t_a,
                      supply_pressure, t_a, supply_pressure, 1e-3])
    atol = rtol * scale

    def integrate(y, t, duration, u, locked, events=None):
        solution = solve_ivp(rhs, (t, t + duration), y, method=method, rtol=rtol, atol=atol,
                             args=(u, locked), events=events)
        return solution.y[:, -1].copy(), solution.t[-1]

    y = np.array([t_a, p_a, t_a, p_a, 0.0, 0.0, t_a, supply_pressure, t_a, supply_pressure,
                  0.0])
    t = 0.0
    masses = []
    long = 30.0
    for _ in range(cycles):
        supply_start = y[10]
        for u, direction, level, rest in ((1.0, 1.0, stroke, unit.work_cycle.dwell_time),
                                          (0.0, -1.0, 0.0, unit.work_cycle.stop_time)):
            y, t = integrate(y, t, long, u, True, [breakaway(direction)])
            y, t = integrate(y, t, long, u, False, [reach(level, direction)])
            y[4], y[5] = level, 0.0
            y, t = integrate(y, t, rest, u, True)
        masses.append(y[10] - supply_start)
    return {"simulated_time": t, "supply_mass": masses, "rhs_calls": calls[0]}


def _model_speed(unit, ambient, supply_pressure, supply_temperature, block, simulated,
                 repeats):
    from pneumo_twin.models.actuation_unit import ActuationUnitModel
    from pneumo_twin.models.work_cycle import WorkCycleController

    best = math.inf
    for _ in range(repeats):
        model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure,
                                   supply_temperature=supply_temperature)
        controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
        steps = int(round(simulated / block))
        start = time.perf_counter()
        for _ in range(steps):
            model.advance(block, controller, supply_pressure, supply_temperature)
        best = min(best, (time.perf_counter() - start) / simulated)
    return best, model.counters.copy()


def _model_first_cycle_mass(unit, ambient, supply_pressure, supply_temperature):
    from pneumo_twin.models.actuation_unit import ActuationUnitModel
    from pneumo_twin.models.work_cycle import WorkCycleController

    model = ActuationUnitModel(unit, ambient, supply_pressure=supply_pressure,
                               supply_temperature=supply_temperature)
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    starts = []
    while len(starts) < 2:
        block = model.advance(1.0, controller, supply_pressure, supply_temperature)
        starts += [e for e in block.events if e.kind == "valve_switch" and e.valve_command > 0]
    return starts[1].totals.since(starts[0].totals).supply_mass


def run(format="table", simulated_seconds=10.0, repeats=3, file=None):
    """Measure and print the model speed, the baseline speed and their ratio.

    Parameters
    ----------
    format : {"table", "json"}
        A readable table, or one JSON object with ``model_s_per_sim_s``,
        ``baseline_s_per_sim_s``, ``real_time_factor``, ``speedup_vs_baseline``,
        ``warmup_s`` and details.
    simulated_seconds : float
        Simulated time of each model timing run [s].
    repeats : int
        Timing runs; the fastest counts.
    file : file-like, optional
        Where to print (stdout).

    Returns
    -------
    dict
        The figures printed.
    """
    if format not in ("table", "json"):
        from pneumo_twin.errors import DomainError
        raise DomainError("format", format, "'table' or 'json'")
    out = file if file is not None else sys.stdout
    start = time.perf_counter()
    from pneumo_twin.models import unit_kernel
    from pneumo_twin.models.actuation_unit import ActuationUnitModel
    from pneumo_twin.models.throttle_target import resolve_velocity_targets
    from pneumo_twin.models.work_cycle import simulate_work_cycle

    unit, ambient, supply_pressure, supply_temperature = case_a_unit()
    import_s = time.perf_counter() - start
    start = time.perf_counter()
    probe = unit
    if probe.throttle_beta.orifice.sonic_conductance is None:
        probe = dataclasses.replace(probe, throttle_beta=dataclasses.replace(
            probe.throttle_beta, orifice=dataclasses.replace(probe.throttle_beta.orifice,
                                                             sonic_conductance=5e-9)))
    ActuationUnitModel(probe, ambient, supply_pressure=supply_pressure).advance(
        1e-3, 1.0, supply_pressure, supply_temperature, output_interval=1e-4)
    warmup_s = time.perf_counter() - start
    cache_hits = int(sum(unit_kernel.advance_kernel.stats.cache_hits.values()))
    start = time.perf_counter()
    unit = resolve_velocity_targets(unit, ambient, supply_pressure=supply_pressure,
                                    supply_temperature=supply_temperature)
    target_s = time.perf_counter() - start
    cycle = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                supply_temperature=supply_temperature, output_interval=None)
    offline, counters = _model_speed(unit, ambient, supply_pressure, supply_temperature, 1.0,
                                     simulated_seconds, repeats)
    live, _ = _model_speed(unit, ambient, supply_pressure, supply_temperature, 0.01,
                           simulated_seconds, repeats)
    start = time.perf_counter()
    baseline = baseline_work_cycle(unit, ambient, supply_pressure, supply_temperature)
    baseline_wall = time.perf_counter() - start
    baseline_s = baseline_wall / baseline["simulated_time"]
    first = _model_first_cycle_mass(unit, ambient, supply_pressure, supply_temperature)
    figures = {
        "case": "A, s_es = 20 %, v_p = 1 m/s, t_d = 0.1 s, isothermal",
        "model_s_per_sim_s": offline,
        "model_live_s_per_sim_s": live,
        "baseline_s_per_sim_s": baseline_s,
        "real_time_factor": 1.0 / offline,
        "real_time_factor_live": 1.0 / live,
        "speedup_vs_baseline": baseline_s / offline,
        "speedup_vs_baseline_live": baseline_s / live,
        "warmup_s": warmup_s,
        "numba_cache_hit": cache_hits > 0,
        "import_s": import_s,
        "target_search_s": target_s,
        "steps_per_sim_s": float(counters[unit_kernel.K_STEPS]) / simulated_seconds,
        "rejected_per_sim_s": float(counters[unit_kernel.K_REJECTED]) / simulated_seconds,
        "beta_orifice_conductance": unit.throttle_beta.orifice.sonic_conductance,
        "periodic_supply_mass_kg": cycle.supply_mass,
        "first_cycle_supply_mass_kg": first,
        "baseline_first_cycle_supply_mass_kg": baseline["supply_mass"][0],
        "baseline_rhs_calls": baseline["rhs_calls"],
        "baseline_method": "scipy solve_ivp BDF, rtol 1e-6, plain Python rhs",
    }
    if format == "json":
        print(json.dumps(figures, indent=2), file=out)
        return figures
    rows = [
        ("case", figures["case"]),
        ("model, 1 s blocks", f"{offline * 1e3:.3f} ms per simulated s "
                              f"({1.0 / offline:.0f}x real time)"),
        ("model, 10 ms blocks", f"{live * 1e3:.3f} ms per simulated s "
                                f"({1.0 / live:.0f}x real time)"),
        ("baseline", f"{baseline_s * 1e3:.1f} ms per simulated s ({figures['baseline_method']})"),
        ("speed-up vs baseline", f"{baseline_s / offline:.0f}x (1 s blocks), "
                                 f"{baseline_s / live:.0f}x (10 ms blocks)"),
        ("numba warm-up", f"{warmup_s:.2f} s ({'cache hit' if cache_hits else 'compiled'})"),
        ("v_p target search", f"{target_s:.2f} s, C_tv,beta = "
                              f"{unit.throttle_beta.orifice.sonic_conductance:.4g} m^3/(s Pa)"),
        ("steps per simulated s", f"{figures['steps_per_sim_s']:.0f} "
                                  f"({figures['rejected_per_sim_s']:.0f} rejected)"),
        ("supply mass, 1st cycle", f"model {first * 1e3:.5f} g, baseline "
                                   f"{baseline['supply_mass'][0] * 1e3:.5f} g "
                                   f"(periodic: {cycle.supply_mass * 1e3:.5f} g)"),
    ]
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}", file=out)
    return figures


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    run("json" if args.json else "table")
    return 0


if __name__ == "__main__":
    sys.exit(main())
