"""The paper's actuation-unit model written out once, in the paper's variables: the oracle.

Offers: ``PaperModel`` (``rhs`` / ``rates``: dy/dt of Eq. 16 from Eq. 1 and 6-15),
``baseline_work_cycle`` (work cycles integrated with ``scipy.integrate.solve_ivp``, phase by
phase with terminal events), ``flow_function``, ``mass_flow``.

This module is deliberately independent of the code it checks: it imports no physics function
and no compiled kernel, only the constants of :mod:`pneumo_twin.physics.constants` (a shared
R or rho_0 is not a shared equation) and the parameter dataclasses it reads. It states the
equations in (T, p), as printed in the paper, where the compiled model integrates mass and
internal energy, so an error in either form shows up as a disagreement.

It covers every input of the compiled right-hand side:

- heat exchange adiabatic (Eq. 6-9 with Q = 0), convective (Eq. 14-15, wall at T_a) or
  isothermal (Eq. 2 and 4 with dT/dt = 0);
- Eq. 12 as published, or with the orifice in parallel with the check valve on inflow;
- Eq. 13 fed at p_s, or through a supply line of impedance Z (p_s = p_w - Z q, solved with
  ``scipy.optimize.brentq``);
- Eq. 1 with gravity, regularised Coulomb and viscous friction, force windows and a block-held
  external force; a piston on an end-stop (contact) keeps x and v.

``pneumo-twin bench model`` times ``baseline_work_cycle`` as its "first way one would write it"
baseline, and ``tests/physics/test_actuation_unit.py`` compares the compiled model with
``PaperModel.rhs`` at random states and with ``baseline_work_cycle`` over a cycle.

References
----------
The paper, Section 2.2 (Eq. 1-24); ISO 6358-1:2013 (Eq. 10-11); the laminar blend of the flow
function near zero pressure difference is the one of :mod:`pneumo_twin.physics.valve_flow`
(stated again here).
"""

import math

import numpy as np

from pneumo_twin.physics.constants import (GAS_CONSTANT, HEAT_CAPACITY_RATIO,
                                           ISO6358_REFERENCE_DENSITY,
                                           ISO6358_REFERENCE_TEMPERATURE, STANDARD_GRAVITY)

__all__ = ["PaperModel", "baseline_work_cycle", "flow_function", "mass_flow"]

R = GAS_CONSTANT
GAMMA = HEAT_CAPACITY_RATIO
C_V = R / (GAMMA - 1.0)
C_P = GAMMA * C_V
MIN_SUPPLY_FRACTION = 1e-3      # the line-coupled p_s is kept above this share of p_w


def flow_function(p_up, p_dw, b, m, cracking, gap):
    """Phi of Eq. 11 (closing ratio 1 - dp_c / p_up), with the C1 laminar blend below ``gap``."""
    if p_up <= 0.0:
        return 0.0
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


def mass_flow(p_up, p_dw, t_up, way, gap, cracking=0.0):
    """Eq. 10: q = C rho_0 p_up sqrt(T_0 / T_up) Phi [kg/s]; ``way`` = (C, b, m)."""
    c, b, m = way
    return (c * ISO6358_REFERENCE_DENSITY * p_up * math.sqrt(ISO6358_REFERENCE_TEMPERATURE / t_up)
            * flow_function(p_up, p_dw, b, m, cracking, gap))


def _way(valve_way):
    return (valve_way.sonic_conductance, valve_way.critical_pressure_ratio,
            valve_way.subsonic_index)


class PaperModel:
    """Eq. 1 and 6-15 for one actuation unit, in y of Eq. 16 (plain Python, slow, obvious).

    Parameters
    ----------
    unit : ActuationUnit
        Orifice conductances set.
    ambient : Ambient
        p_a, absolute [Pa], and T_a [K] (also the wall temperature and the isothermal one).
    laminar_ratio_gap : float
        Width of the laminar branch of the flow function [-].
    stiction_velocity : float
        Width of the friction's stiction band [m/s].
    orifice_in_parallel : bool
        Eq. 12 with the orifice passing inflow too.
    force_window_ramp : float
        Onset width of a force window across its inner edges [m].
    """

    def __init__(self, unit, ambient, *, laminar_ratio_gap=1e-3, stiction_velocity=1e-3,
                 orifice_in_parallel=False, force_window_ramp=1e-3):
        self.unit, self.ambient = unit, ambient
        self.gap = laminar_ratio_gap
        self.stiction_velocity = stiction_velocity
        self.orifice_in_parallel = orifice_in_parallel
        self.ramp = force_window_ramp
        self.calls = 0
        load = unit.load
        self.gravity = load.moving_mass * STANDARD_GRAVITY * math.sin(
            math.radians(load.incline_deg))
        self.sides = []
        for throttle, pipe in ((unit.throttle_alpha, unit.pipe_alpha),
                               (unit.throttle_beta, unit.pipe_beta)):
            self.sides.append((_way(throttle.check_valve), throttle.check_valve.cracking_pressure,
                               _way(throttle.orifice), pipe.volume,
                               math.pi * pipe.inner_diameter * pipe.length))

    def volumes(self, x, v):
        """Eq. 2-3 geometry: (V_ca, dV_ca/dt, V_cb, dV_cb/dt) [m^3, m^3/s]."""
        cyl = self.unit.cylinder
        return (cyl.dead_volume_alpha + cyl.area_alpha * x, cyl.area_alpha * v,
                cyl.dead_volume_beta + cyl.area_beta * (cyl.max_stroke - x), -cyl.area_beta * v)

    # -- flows (Eq. 12-13) ------------------------------------------------------------------

    def throttle_flow(self, p_p, t_p, p_c, t_c, check, cracking, orifice):
        """Eq. 12: (q_tv [kg/s] into the chamber, T_tv [K])."""
        if p_p > p_c:
            inflow = mass_flow(p_p, p_c, t_p, check, self.gap, cracking)
            if self.orifice_in_parallel:
                inflow += mass_flow(p_p, p_c, t_p, orifice, self.gap)
            return inflow, t_p
        return -mass_flow(p_c, p_p, t_c, orifice, self.gap), t_c

    def _port_flow(self, p_node, t_node, p_p, t_p):
        way = _way(self.unit.directional_valve)
        if p_node >= p_p:
            return mass_flow(p_node, p_p, t_node, way, self.gap), t_node
        return -mass_flow(p_p, p_node, t_p, way, self.gap), t_p

    def valve_flow(self, supplied, p_s, t_s, p_p, t_p, impedance=0.0):
        """Eq. 13: (q_dv [kg/s] into the pipe, T_dv [K]); with Z > 0, p_s = p_w - Z q."""
        if not supplied:
            return self._port_flow(self.ambient.pressure, self.ambient.temperature, p_p, t_p)
        q_wave, t_wave = self._port_flow(p_s, t_s, p_p, t_p)
        if impedance <= 0.0 or q_wave == 0.0:
            return q_wave, t_wave
        from scipy.optimize import brentq

        floor = MIN_SUPPLY_FRACTION * p_s

        def residual(q):
            return q - self._port_flow(max(p_s - impedance * q, floor), t_s, p_p, t_p)[0]

        low, high = sorted((0.0, q_wave))
        q = brentq(residual, low, high, xtol=1e-300, rtol=1e-15, maxiter=500)
        # The pipe end passes at most its sonic flow: the simple wave from the state of wave
        # pressure p_w at rest to the sonic exit u = c carries
        # q* = gamma (2 / (gamma + 1))^((gamma + 1) / (gamma - 1)) p_w A / a = 0.4689 p_w / Z.
        gamma = GAMMA
        choked = gamma * (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (gamma - 1.0)) * p_s \
            / impedance
        if q > choked:
            return choked, self._port_flow(p_s - impedance * choked, t_s, p_p, t_p)[1]
        return self._port_flow(max(p_s - impedance * q, floor), t_s, p_p, t_p)

    # -- Eq. 1 ------------------------------------------------------------------------------

    def external_force(self, x, forward, external_force=0.0):
        """F_ext [N], positive opposing the forward motion: gravity, windows, the input."""
        force = self.gravity + external_force
        stroke = self.unit.stroke
        for window in self.unit.load.forces:
            start, end = window.start_fraction * stroke, window.end_fraction * stroke
            if end <= start:
                continue
            phase = window.during
            if phase == "always" or (phase == "forward") == forward:
                rise = 1.0 if start <= 0.0 else min(1.0, max(0.0, (x - start) / self.ramp + 0.5))
                fall = 1.0 if end >= stroke else min(1.0, max(0.0, (end - x) / self.ramp + 0.5))
                force += window.force * rise * fall
        return force

    def drive(self, p_ca, p_cb, x, forward, external_force=0.0):
        """Pressure force minus F_ext, positive forward [N]."""
        cyl, p_a = self.unit.cylinder, self.ambient.pressure
        return (p_ca * cyl.area_alpha - p_cb * cyl.area_beta - p_a * (cyl.area_alpha
                                                                       - cyl.area_beta)
                - self.external_force(x, forward, external_force))

    # -- Eq. 6-9, 14-15 ---------------------------------------------------------------------

    def _side(self, supplied, t_c, p_c, t_p, p_p, v_c, dv_c, side, p_s, t_s, impedance):
        check, cracking, orifice, v_p, pipe_wall = side
        q_tv, t_tv = self.throttle_flow(p_p, t_p, p_c, t_c, check, cracking, orifice)
        q_dv, t_dv = self.valve_flow(supplied, p_s, t_s, p_p, t_p, impedance)
        heat = self.unit.heat_exchange
        if heat.mode == "isothermal":
            return (0.0, (R * t_c * q_tv - p_c * dv_c) / v_c,
                    0.0, R * t_p * (q_dv - q_tv) / v_p, q_dv)
        q_c = q_p = 0.0
        if heat.mode == "convective":
            bore = self.unit.cylinder.bore
            face = math.pi * bore ** 2 / 4.0
            wall = math.pi * bore * v_c / face + 2.0 * face
            h, t_a = heat.heat_transfer_coefficient, self.ambient.temperature
            q_c = h * wall * (t_a - t_c)
            q_p = h * pipe_wall * (t_a - t_p)
        m_c = p_c * v_c / (R * t_c)
        m_p = p_p * v_p / (R * t_p)
        dt_c = (q_c / (C_V * m_c) + GAMMA * q_tv * t_tv / m_c - dv_c * p_c / (C_V * m_c)
                - q_tv * t_c / m_c)                                               # Eq. 6
        dp_c = ((GAMMA - 1.0) * q_c / v_c - GAMMA * dv_c * p_c / v_c
                + GAMMA * R * q_tv * t_tv / v_c)                                  # Eq. 7
        dt_p = (q_p / (C_V * m_p) + (q_tv - q_dv) * t_p / m_p + GAMMA * q_dv * t_dv / m_p
                - GAMMA * q_tv * t_tv / m_p)                                      # Eq. 8
        dp_p = (GAMMA - 1.0) * q_p / v_p + GAMMA * R * (q_dv * t_dv - q_tv * t_tv) / v_p  # Eq. 9
        return dt_c, dp_c, dt_p, dp_p, q_dv

    def rates(self, y, valve_command, supply_pressure, supply_temperature, contact=0,
              external_force=0.0, supply_impedance=0.0):
        """dy/dt of Eq. 16 [K/s, Pa/s, m/s, m/s^2], then the supply-port flow [kg/s].

        Parameters
        ----------
        y : sequence of float
            T_ca, p_ca, T_pa, p_pa, x, v, T_cb, p_cb, T_pb, p_pb (K, Pa absolute, m, m/s).
        valve_command : float
            u: side alpha supplied when u > 0 [-].
        supply_pressure, supply_temperature : float
            p_s (with an impedance: the wave pressure p_w), absolute [Pa]; T_s [K].
        contact : int
            -1 / +1 on the rear / front end-stop (x and v frozen), 0 free.
        external_force : float
            Block-held external force, positive opposing the forward motion [N].
        supply_impedance : float
            Z of the supply line [Pa s/kg], 0 for a held p_s.

        Returns
        -------
        list of float
            The 10 entries of dy/dt, then q into the supplied side's pipe [kg/s].
        """
        self.calls += 1
        t_ca, p_ca, t_pa, p_pa, x, v, t_cb, p_cb, t_pb, p_pb = map(float, y)
        if contact:
            v = 0.0
        v_ca, dv_ca, v_cb, dv_cb = self.volumes(x, v)
        forward = valve_command > 0.0
        alpha = self._side(forward, t_ca, p_ca, t_pa, p_pa, v_ca, dv_ca, self.sides[0],
                           supply_pressure, supply_temperature, supply_impedance)
        beta = self._side(not forward, t_cb, p_cb, t_pb, p_pb, v_cb, dv_cb, self.sides[1],
                          supply_pressure, supply_temperature, supply_impedance)
        if contact:
            acceleration = 0.0
        else:
            load = self.unit.load
            friction = (load.coulomb_friction * math.tanh(v / self.stiction_velocity)
                        + load.viscous_friction * v)
            acceleration = (self.drive(p_ca, p_cb, x, forward, external_force)
                            - friction) / load.moving_mass                          # Eq. 1
        rates = [alpha[0], alpha[1], alpha[2], alpha[3], v, acceleration,
                 beta[0], beta[1], beta[2], beta[3], alpha[4] if forward else beta[4]]
        return rates

    def rhs(self, y, valve_command, supply_pressure, supply_temperature, contact=0,
            external_force=0.0, supply_impedance=0.0):
        """dy/dt of Eq. 16 [K/s, Pa/s, m/s, m/s^2] (``rates`` without the supply flow)."""
        return np.array(self.rates(y, valve_command, supply_pressure, supply_temperature,
                                   contact, external_force, supply_impedance)[:10])


def baseline_work_cycle(unit, ambient, supply_pressure, supply_temperature, cycles=1,
                        method="BDF", rtol=1e-6, gap=1e-3, stiction_velocity=1e-3):
    """Work cycles of the unit with ``solve_ivp`` and ``PaperModel.rhs``, from rest.

    Each stroke is three phases with terminal events: held on the end-stop until the driving
    force exceeds the static friction, free motion until the other end-stop, then the dwell
    (or stop) time held there.

    Parameters
    ----------
    unit : ActuationUnit
        Orifice conductances set.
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

    model = PaperModel(unit, ambient, laminar_ratio_gap=gap, stiction_velocity=stiction_velocity)
    stroke = unit.stroke
    p_a, t_a = ambient.pressure, ambient.temperature
    friction = unit.load.coulomb_friction

    def rhs(t, y, u, locked):
        return model.rates(y[:10], u, supply_pressure, supply_temperature,
                           contact=1 if locked else 0)

    def breakaway(direction):
        def event(t, y, u, locked):
            return direction * model.drive(y[1], y[7], y[4], u > 0.0) - friction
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
    return {"simulated_time": t, "supply_mass": masses, "rhs_calls": model.calls}
