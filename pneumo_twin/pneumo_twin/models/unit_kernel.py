"""Compiled core of the actuation-unit model: right-hand side, Rosenbrock integrator, events.

Private to :mod:`pneumo_twin.models.actuation_unit`, which owns the state and documents the
model; everything here is numba code over flat float arrays.

Offers: the layout constants (``P_*`` parameter slots, ``S_*`` / ``Q_*`` state slots, sample
columns), ``unit_rhs``, ``advance_kernel``, ``interpolate_state``, ``rewind``,
``paper_state``, ``conservative_state``.

State
-----
The integrator carries, per control volume (chamber and pipe of each side), the air mass m
and the internal energy U = c_v m T = p V / (gamma - 1) instead of the paper's (T, p): the
balances of Eq. 2-9 written for (m, U) are linear in the flows, so a Runge-Kutta-type method
keeps the total mass (and the energy of a closed volume) exactly, to round-off, and the
isothermal limit is exact (dU/dt = c_v T dm/dt keeps U / m constant). ``paper_state`` maps the
22-slot state to y = [T_ca, p_ca, T_pa, p_pa, x, v, T_cb, p_cb, T_pb, p_pb] of Eq. 16. Slots
10-21 are quadratures (cumulative masses, heat and work) that do not feed back.

Integrator
----------
Rodas3 (Sandu et al. 1997): 4-stage, order 3, L-stable, stiffly accurate Rosenbrock method with
an embedded order-2 solution, finite-difference Jacobian of the 10 dynamic slots, and a cubic
Hermite dense output. End-stop contacts and end-stop releases are located on the dense output
inside the accepted step; the step is cut there and restarted.

References
----------
A. Sandu, J. G. Verwer, et al., Benchmarking stiff ODE solvers for atmospheric chemistry
problems II: Rosenbrock solvers, Atmos. Environ. 31 (1997) 3459-3472 (Rodas3 coefficients).
E. Hairer, G. Wanner, Solving ODEs II, Section IV.7 (Rosenbrock methods, step control).
"""

import math

import numpy as np
from numba import njit

from pneumo_twin.physics._compiled import (_chamber_volume_rates, _chamber_volumes,
                                           _chamber_wall_area, _convective_heat_rate,
                                           _force_window_weight, _friction_force,
                                           _internal_energy, _internal_energy_rate,
                                           _piston_acceleration, _pneumatic_force,
                                           _pressure_from_internal_energy, _stored_mass,
                                           _temperature_from_internal_energy)
from pneumo_twin.physics.components import (_directional_way_flow, _line_coupled_supply_flow,
                                            _throttle_valve_flow)
from pneumo_twin.physics.constants import ISOBARIC_HEAT_CAPACITY, ISOCHORIC_HEAT_CAPACITY

__all__ = ["unit_rhs", "advance_kernel", "interpolate_state", "rewind", "paper_state",
           "conservative_state", "driving_force"]

# Parameter slots.
P_AREA_ALPHA = 0
P_AREA_BETA = 1
P_DEAD_VOLUME_ALPHA = 2
P_DEAD_VOLUME_BETA = 3
P_MAX_STROKE = 4
P_STROKE = 5
P_PIPE_VOLUME_ALPHA = 6
P_PIPE_VOLUME_BETA = 7
P_BORE = 8
P_PIPE_WALL_AREA_ALPHA = 9
P_PIPE_WALL_AREA_BETA = 10
P_MOVING_MASS = 11
P_COULOMB_FRICTION = 12
P_VISCOUS_FRICTION = 13
P_STICTION_VELOCITY = 14
P_GRAVITY_FORCE = 15
P_AMBIENT_PRESSURE = 16
P_AMBIENT_TEMPERATURE = 17
P_VALVE = 18            # directional valve: C, b, m
P_CHECK_ALPHA = 21      # check valve alpha: C, b, m, cracking pressure
P_ORIFICE_ALPHA = 25    # orifice alpha: C, b, m
P_CHECK_BETA = 28
P_ORIFICE_BETA = 32
P_HEAT_MODE = 35
P_HEAT_TRANSFER_COEFFICIENT = 36
P_LAMINAR_RATIO_GAP = 37
P_HELD_TEMPERATURE = 38
P_RELATIVE_TOLERANCE = 39
P_MAX_STEP = 40
P_ORIFICE_IN_PARALLEL = 41
P_FORCE_WINDOW_RAMP = 42
N_PARAMETERS = 43

HEAT_ADIABATIC = 0
HEAT_ISOTHERMAL = 1
HEAT_CONVECTIVE = 2

# State slots: the 10 dynamic ones, then the quadratures.
S_MASS_CHAMBER_ALPHA = 0
S_ENERGY_CHAMBER_ALPHA = 1
S_MASS_PIPE_ALPHA = 2
S_ENERGY_PIPE_ALPHA = 3
S_POSITION = 4
S_VELOCITY = 5
S_MASS_CHAMBER_BETA = 6
S_ENERGY_CHAMBER_BETA = 7
S_MASS_PIPE_BETA = 8
S_ENERGY_PIPE_BETA = 9
N_CORE = 10
Q_SUPPLY_ALPHA = 10
Q_SUPPLY_BETA = 11
Q_EXHAUST_ALPHA = 12
Q_EXHAUST_BETA = 13
Q_THROTTLE_ALPHA = 14
Q_THROTTLE_BETA = 15
Q_OUTFLOW_ALPHA = 16
Q_OUTFLOW_BETA = 17
Q_HEAT_ALPHA = 18
Q_HEAT_BETA = 19
Q_WORK_ALPHA = 20
Q_WORK_BETA = 21
N_STATE = 22
N_QUADRATURE = N_STATE - N_CORE

# Input slots.
I_VALVE_COMMAND = 0
I_SUPPLY_PRESSURE = 1
I_SUPPLY_TEMPERATURE = 2
I_EXTERNAL_FORCE = 3         # block-held external force [N], positive opposing the forward motion
I_SUPPLY_IMPEDANCE = 4       # Z of the supply line [Pa s/kg]: p_s = p_(I_SUPPLY_PRESSURE) - Z q
N_INPUTS = 5

# Mode slots (int64): contact (-1 rear, 0 free, +1 front).
M_CONTACT = 0

# Force-window columns: force [N], start [m], end [m], phase (0 always, 1 forward, 2 backward).
W_FORCE = 0
W_START = 1
W_END = 2
W_PHASE = 3

# Rows of the vector memory and slots of the scalar memory of the integrator.
V_Y = 0            # state at the integrator time
V_F = 1            # its derivative
V_Y0 = 2           # dense output: start of the last step
V_F0 = 3
V_Y1 = 4           # dense output: end of the last step (before any event reset)
V_F1 = 5
N_VECTORS = 6
C_TIME = 0         # integrator time
C_T0 = 1           # dense output start time
C_H = 2            # dense output step length
C_VALID_END = 3    # dense output valid up to here (an event may cut the step)
C_H_NEXT = 4       # proposed next step
C_STALE = 5        # 1: derivative at the integrator time must be recomputed
C_HAS_DENSE = 6
C_V_MAX = 7        # velocity extremes since the last reset of the tracker
C_V_MIN = 8
C_RESTART = 9      # 1: choose a fresh initial step (inputs changed)
N_SCALARS = 10

# Counters.
K_STEPS = 0
K_REJECTED = 1
K_RHS = 2
K_JACOBIANS = 3
N_COUNTERS = 4

# Kernel return codes.
STATUS_END = 0
STATUS_SWITCH = 1
STATUS_FRONT_CONTACT = 2
STATUS_REAR_CONTACT = 3
STATUS_FRONT_RELEASE = 4
STATUS_REAR_RELEASE = 5
STATUS_FAILED = -1

# Sample columns: time, paper state (10), flows (4), command, quadratures (12).
N_SAMPLE_COLUMNS = 1 + 10 + 4 + 1 + N_QUADRATURE

# Rodas3 coefficients in the transformed form of Sandu et al.
_GAMMA = 0.5
_C21 = 4.0
_C31 = 1.0
_C32 = -1.0
_C41 = 1.0
_C42 = -1.0
_C43 = -8.0 / 3.0

_CV = ISOCHORIC_HEAT_CAPACITY
_CP = ISOBARIC_HEAT_CAPACITY


@njit(cache=True)
def _side_rates(mass_chamber, energy_chamber, mass_pipe, energy_pipe, chamber_volume,
                chamber_volume_rate, pipe_volume, pipe_wall_area, is_supplied, check, orifice,
                parameters, inputs):
    gap = parameters[P_LAMINAR_RATIO_GAP]
    ambient_pressure = parameters[P_AMBIENT_PRESSURE]
    ambient_temperature = parameters[P_AMBIENT_TEMPERATURE]
    chamber_pressure = _pressure_from_internal_energy(energy_chamber, chamber_volume)
    chamber_temperature = _temperature_from_internal_energy(energy_chamber, mass_chamber)
    pipe_pressure = _pressure_from_internal_energy(energy_pipe, pipe_volume)
    pipe_temperature = _temperature_from_internal_energy(energy_pipe, mass_pipe)
    throttle_flow, throttle_temperature = _throttle_valve_flow(
        pipe_pressure, pipe_temperature, chamber_pressure, chamber_temperature,
        parameters[check], parameters[check + 1], parameters[check + 2], parameters[check + 3],
        parameters[orifice], parameters[orifice + 1], parameters[orifice + 2], gap,
        parameters[P_ORIFICE_IN_PARALLEL] != 0.0)
    if is_supplied and inputs[I_SUPPLY_IMPEDANCE] > 0.0:
        valve_flow, valve_temperature, _ = _line_coupled_supply_flow(
            inputs[I_SUPPLY_PRESSURE], inputs[I_SUPPLY_IMPEDANCE], inputs[I_SUPPLY_TEMPERATURE],
            pipe_pressure, pipe_temperature, parameters[P_VALVE], parameters[P_VALVE + 1],
            parameters[P_VALVE + 2], gap)
    else:
        valve_flow, valve_temperature = _directional_way_flow(
            is_supplied, inputs[I_SUPPLY_PRESSURE], inputs[I_SUPPLY_TEMPERATURE],
            pipe_pressure, pipe_temperature, ambient_pressure, ambient_temperature,
            parameters[P_VALVE], parameters[P_VALVE + 1], parameters[P_VALVE + 2], gap)
    chamber_mass_rate = throttle_flow
    pipe_mass_rate = valve_flow - throttle_flow
    # Enthalpy carried in, c_p T q per port (the pipe's throttle port carries it out).
    chamber_enthalpy = _CP * throttle_temperature * throttle_flow
    pipe_enthalpy = _CP * valve_temperature * valve_flow - chamber_enthalpy
    heat_mode = parameters[P_HEAT_MODE]
    if heat_mode == HEAT_ISOTHERMAL:
        # U = c_v m T with T held: dU/dt = c_v T dm/dt, and the first law gives the heat.
        held = parameters[P_HELD_TEMPERATURE]
        chamber_energy_rate = _CV * held * chamber_mass_rate
        pipe_energy_rate = _CV * held * pipe_mass_rate
        chamber_heat = chamber_energy_rate - _internal_energy_rate(
            0.0, chamber_enthalpy, chamber_pressure, chamber_volume_rate)
        pipe_heat = pipe_energy_rate - _internal_energy_rate(0.0, pipe_enthalpy, pipe_pressure,
                                                             0.0)
    else:
        chamber_heat = 0.0
        pipe_heat = 0.0
        if heat_mode == HEAT_CONVECTIVE:
            coefficient = parameters[P_HEAT_TRANSFER_COEFFICIENT]
            chamber_heat = _convective_heat_rate(
                coefficient, _chamber_wall_area(chamber_volume, parameters[P_BORE]),
                ambient_temperature, chamber_temperature)
            pipe_heat = _convective_heat_rate(coefficient, pipe_wall_area, ambient_temperature,
                                              pipe_temperature)
        chamber_energy_rate = _internal_energy_rate(chamber_heat, chamber_enthalpy,
                                                    chamber_pressure, chamber_volume_rate)
        pipe_energy_rate = _internal_energy_rate(pipe_heat, pipe_enthalpy, pipe_pressure, 0.0)
    return (chamber_mass_rate, chamber_energy_rate, pipe_mass_rate, pipe_energy_rate,
            valve_flow, throttle_flow, chamber_heat + pipe_heat, chamber_pressure)


@njit(cache=True)
def _external_force(position, parameters, inputs, windows):
    force = parameters[P_GRAVITY_FORCE] + inputs[I_EXTERNAL_FORCE]
    forward = inputs[I_VALVE_COMMAND] > 0.0
    stroke = parameters[P_STROKE]
    for k in range(windows.shape[0]):
        phase = windows[k, W_PHASE]
        if phase == 0.0 or (phase == 1.0 and forward) or (phase == 2.0 and not forward):
            force += windows[k, W_FORCE] * _force_window_weight(
                position, windows[k, W_START], windows[k, W_END], stroke,
                parameters[P_FORCE_WINDOW_RAMP])
    return force


@njit(cache=True)
def _volumes(position, parameters):
    return _chamber_volumes(position, parameters[P_AREA_ALPHA], parameters[P_AREA_BETA],
                            parameters[P_DEAD_VOLUME_ALPHA], parameters[P_DEAD_VOLUME_BETA],
                            parameters[P_MAX_STROKE])


@njit(cache=True)
def _driving_force(pressure_alpha, pressure_beta, position, parameters, inputs, windows):
    pneumatic = _pneumatic_force(pressure_alpha, pressure_beta, parameters[P_AREA_ALPHA],
                                 parameters[P_AREA_BETA], parameters[P_AMBIENT_PRESSURE])
    return pneumatic - _external_force(position, parameters, inputs, windows)


@njit(cache=True)
def driving_force(y, parameters, inputs, mode, windows):
    """Pressure force minus external force on the piston, positive forward [N]."""
    volume_alpha, volume_beta = _volumes(y[S_POSITION], parameters)
    return _driving_force(_pressure_from_internal_energy(y[S_ENERGY_CHAMBER_ALPHA], volume_alpha),
                          _pressure_from_internal_energy(y[S_ENERGY_CHAMBER_BETA], volume_beta),
                          y[S_POSITION], parameters, inputs, windows)


@njit(cache=True)
def unit_rhs(y, parameters, inputs, mode, windows, dydt, flows):
    """Derivative of the 22-slot state; ``flows`` gets q_dva, q_tva, q_dvb, q_tvb [kg/s].

    Returns False when the state is not physical (a mass or an energy <= 0).
    """
    for slot in (S_MASS_CHAMBER_ALPHA, S_ENERGY_CHAMBER_ALPHA, S_MASS_PIPE_ALPHA,
                 S_ENERGY_PIPE_ALPHA, S_MASS_CHAMBER_BETA, S_ENERGY_CHAMBER_BETA,
                 S_MASS_PIPE_BETA, S_ENERGY_PIPE_BETA):
        if not y[slot] > 0.0:
            return False
    position = y[S_POSITION]
    contact = mode[M_CONTACT]
    velocity = 0.0 if contact != 0 else y[S_VELOCITY]
    volume_alpha, volume_beta = _volumes(position, parameters)
    if volume_alpha <= 0.0 or volume_beta <= 0.0:
        return False
    volume_rate_alpha, volume_rate_beta = _chamber_volume_rates(
        velocity, parameters[P_AREA_ALPHA], parameters[P_AREA_BETA])
    forward = inputs[I_VALVE_COMMAND] > 0.0
    (mass_rate_ca, energy_rate_ca, mass_rate_pa, energy_rate_pa, valve_flow_alpha,
     throttle_flow_alpha, heat_alpha, pressure_alpha) = _side_rates(
        y[S_MASS_CHAMBER_ALPHA], y[S_ENERGY_CHAMBER_ALPHA], y[S_MASS_PIPE_ALPHA],
        y[S_ENERGY_PIPE_ALPHA], volume_alpha, volume_rate_alpha,
        parameters[P_PIPE_VOLUME_ALPHA], parameters[P_PIPE_WALL_AREA_ALPHA], forward,
        P_CHECK_ALPHA, P_ORIFICE_ALPHA, parameters, inputs)
    (mass_rate_cb, energy_rate_cb, mass_rate_pb, energy_rate_pb, valve_flow_beta,
     throttle_flow_beta, heat_beta, pressure_beta) = _side_rates(
        y[S_MASS_CHAMBER_BETA], y[S_ENERGY_CHAMBER_BETA], y[S_MASS_PIPE_BETA],
        y[S_ENERGY_PIPE_BETA], volume_beta, volume_rate_beta,
        parameters[P_PIPE_VOLUME_BETA], parameters[P_PIPE_WALL_AREA_BETA], not forward,
        P_CHECK_BETA, P_ORIFICE_BETA, parameters, inputs)
    dydt[S_MASS_CHAMBER_ALPHA] = mass_rate_ca
    dydt[S_ENERGY_CHAMBER_ALPHA] = energy_rate_ca
    dydt[S_MASS_PIPE_ALPHA] = mass_rate_pa
    dydt[S_ENERGY_PIPE_ALPHA] = energy_rate_pa
    dydt[S_MASS_CHAMBER_BETA] = mass_rate_cb
    dydt[S_ENERGY_CHAMBER_BETA] = energy_rate_cb
    dydt[S_MASS_PIPE_BETA] = mass_rate_pb
    dydt[S_ENERGY_PIPE_BETA] = energy_rate_pb
    if contact != 0:
        dydt[S_POSITION] = 0.0
        dydt[S_VELOCITY] = 0.0
    else:
        drive = _driving_force(pressure_alpha, pressure_beta, position, parameters, inputs,
                               windows)
        friction = _friction_force(velocity, parameters[P_COULOMB_FRICTION],
                                   parameters[P_VISCOUS_FRICTION],
                                   parameters[P_STICTION_VELOCITY])
        dydt[S_POSITION] = velocity
        dydt[S_VELOCITY] = _piston_acceleration(drive, friction, parameters[P_MOVING_MASS])
    if forward:
        dydt[Q_SUPPLY_ALPHA] = valve_flow_alpha
        dydt[Q_EXHAUST_ALPHA] = 0.0
        dydt[Q_SUPPLY_BETA] = 0.0
        dydt[Q_EXHAUST_BETA] = -valve_flow_beta
    else:
        dydt[Q_SUPPLY_ALPHA] = 0.0
        dydt[Q_EXHAUST_ALPHA] = -valve_flow_alpha
        dydt[Q_SUPPLY_BETA] = valve_flow_beta
        dydt[Q_EXHAUST_BETA] = 0.0
    dydt[Q_THROTTLE_ALPHA] = throttle_flow_alpha
    dydt[Q_THROTTLE_BETA] = throttle_flow_beta
    dydt[Q_OUTFLOW_ALPHA] = max(-throttle_flow_alpha, 0.0)
    dydt[Q_OUTFLOW_BETA] = max(-throttle_flow_beta, 0.0)
    dydt[Q_HEAT_ALPHA] = heat_alpha
    dydt[Q_HEAT_BETA] = heat_beta
    dydt[Q_WORK_ALPHA] = pressure_alpha * volume_rate_alpha
    dydt[Q_WORK_BETA] = pressure_beta * volume_rate_beta
    flows[0] = valve_flow_alpha
    flows[1] = throttle_flow_alpha
    flows[2] = valve_flow_beta
    flows[3] = throttle_flow_beta
    return True


@njit(cache=True)
def paper_state(y, parameters, out):
    """Fill ``out`` (10) with y of Eq. 16: T_ca, p_ca, T_pa, p_pa, x, v, T_cb, p_cb, T_pb, p_pb."""
    volume_alpha, volume_beta = _volumes(y[S_POSITION], parameters)
    volumes = (volume_alpha, parameters[P_PIPE_VOLUME_ALPHA], volume_beta,
               parameters[P_PIPE_VOLUME_BETA])
    slots = (S_MASS_CHAMBER_ALPHA, S_MASS_PIPE_ALPHA, S_MASS_CHAMBER_BETA, S_MASS_PIPE_BETA)
    paper_slots = (0, 2, 6, 8)
    for k in range(4):
        mass, energy = y[slots[k]], y[slots[k] + 1]
        out[paper_slots[k]] = _temperature_from_internal_energy(energy, mass)
        out[paper_slots[k] + 1] = _pressure_from_internal_energy(energy, volumes[k])
    out[4] = y[S_POSITION]
    out[5] = y[S_VELOCITY]


@njit(cache=True)
def conservative_state(paper, parameters, y):
    """Fill the 10 dynamic slots of ``y`` from y of Eq. 16 (quadratures untouched)."""
    volume_alpha, volume_beta = _volumes(paper[4], parameters)
    volumes = (volume_alpha, parameters[P_PIPE_VOLUME_ALPHA], volume_beta,
               parameters[P_PIPE_VOLUME_BETA])
    slots = (S_MASS_CHAMBER_ALPHA, S_MASS_PIPE_ALPHA, S_MASS_CHAMBER_BETA, S_MASS_PIPE_BETA)
    paper_slots = (0, 2, 6, 8)
    for k in range(4):
        temperature = paper[paper_slots[k]]
        pressure = paper[paper_slots[k] + 1]
        y[slots[k]] = _stored_mass(pressure, volumes[k], temperature)
        y[slots[k] + 1] = _internal_energy(pressure, volumes[k])
    y[S_POSITION] = paper[4]
    y[S_VELOCITY] = paper[5]


@njit(cache=True)
def _lu_factor(matrix, pivots):
    n = matrix.shape[0]
    for k in range(n):
        best = k
        largest = abs(matrix[k, k])
        for i in range(k + 1, n):
            if abs(matrix[i, k]) > largest:
                largest = abs(matrix[i, k])
                best = i
        pivots[k] = best
        if largest == 0.0:
            return False
        if best != k:
            for j in range(n):
                swap = matrix[k, j]
                matrix[k, j] = matrix[best, j]
                matrix[best, j] = swap
        inverse = 1.0 / matrix[k, k]
        for i in range(k + 1, n):
            factor = matrix[i, k] * inverse
            matrix[i, k] = factor
            if factor != 0.0:
                for j in range(k + 1, n):
                    matrix[i, j] -= factor * matrix[k, j]
    return True


@njit(cache=True)
def _lu_solve(matrix, pivots, rhs):
    n = matrix.shape[0]
    for k in range(n):
        p = pivots[k]
        if p != k:
            swap = rhs[k]
            rhs[k] = rhs[p]
            rhs[p] = swap
    for i in range(n):
        total = rhs[i]
        for j in range(i):
            total -= matrix[i, j] * rhs[j]
        rhs[i] = total
    for i in range(n - 1, -1, -1):
        total = rhs[i]
        for j in range(i + 1, n):
            total -= matrix[i, j] * rhs[j]
        rhs[i] = total / matrix[i, i]


# Column pairs of the finite-difference Jacobian: a side-alpha column and a side-beta column share
# one evaluation when neither reaches the other's rows. Masses and pipe energies do not enter
# the piston equation, so only the chamber energies, x and v need evaluations of their own.
_COLUMN_PAIRS = ((S_MASS_CHAMBER_ALPHA, S_MASS_CHAMBER_BETA),
                 (S_MASS_PIPE_ALPHA, S_MASS_PIPE_BETA),
                 (S_ENERGY_PIPE_ALPHA, S_ENERGY_PIPE_BETA),
                 (S_ENERGY_CHAMBER_ALPHA, -1), (S_ENERGY_CHAMBER_BETA, -1),
                 (S_POSITION, -1), (S_VELOCITY, -1))


@njit(cache=True)
def _row_side(row):
    """+1 for a side-alpha row, -1 for a side-beta row, 0 for the piston rows (22 slots)."""
    if row < N_CORE:
        if row < S_POSITION:
            return 1
        if row > S_VELOCITY:
            return -1
        return 0
    return 1 if (row - N_CORE) % 2 == 0 else -1


@njit(cache=True)
def _jacobian(y, f0, parameters, inputs, mode, windows, scales, jac, jac_quad, y_work, f_work,
              flows, counters):
    counters[K_JACOBIANS] += 1
    contact = mode[M_CONTACT]
    for pair in _COLUMN_PAIRS:
        alpha, beta = pair
        if contact != 0 and (alpha == S_POSITION or alpha == S_VELOCITY):
            for i in range(N_CORE):
                jac[i, alpha] = 0.0
            for i in range(N_QUADRATURE):
                jac_quad[i, alpha] = 0.0
            continue
        delta_alpha = 1.4901161193847656e-08 * max(abs(y[alpha]), scales[alpha])
        delta_beta = 0.0
        if beta >= 0:
            delta_beta = 1.4901161193847656e-08 * max(abs(y[beta]), scales[beta])
        for attempt in range(2):
            for i in range(N_STATE):
                y_work[i] = y[i]
            y_work[alpha] += delta_alpha
            if beta >= 0:
                y_work[beta] += delta_beta
            counters[K_RHS] += 1
            if unit_rhs(y_work, parameters, inputs, mode, windows, f_work, flows):
                break
            if attempt == 1:
                return False
            delta_alpha = -delta_alpha
            delta_beta = -delta_beta
        for row in range(N_STATE):
            change = f_work[row] - f0[row]
            side = _row_side(row)
            if beta < 0:
                alpha_entry = change / delta_alpha
                beta_entry = 0.0
            elif side > 0:
                alpha_entry = change / delta_alpha
                beta_entry = 0.0
            elif side < 0:
                alpha_entry = 0.0
                beta_entry = change / delta_beta
            else:
                alpha_entry = 0.0
                beta_entry = 0.0
            if row < N_CORE:
                jac[row, alpha] = alpha_entry
                if beta >= 0:
                    jac[row, beta] = beta_entry
            else:
                jac_quad[row - N_CORE, alpha] = alpha_entry
                if beta >= 0:
                    jac_quad[row - N_CORE, beta] = beta_entry
    return True


@njit(cache=True)
def _stage(rhs_vector, jac_quad, matrix, pivots, gamma_h, stage_out):
    """Solve (I/(gamma h) - J) k = rhs for the dynamic slots; quadrature slots explicitly."""
    for i in range(N_CORE):
        stage_out[i] = rhs_vector[i]
    _lu_solve(matrix, pivots, stage_out[:N_CORE])
    for i in range(N_QUADRATURE):
        total = rhs_vector[N_CORE + i]
        for j in range(N_CORE):
            total += jac_quad[i, j] * stage_out[j]
        stage_out[N_CORE + i] = gamma_h * total


@njit(cache=True)
def _new_workspace():
    return (np.empty((N_CORE, N_CORE)), np.empty((N_QUADRATURE, N_CORE)),
            np.empty((N_CORE, N_CORE)), np.empty(N_CORE, dtype=np.int64),
            np.empty((6, N_STATE)), np.empty(4))


@njit(cache=True)
def _rodas3_step(y, f0, h, parameters, inputs, mode, windows, y_new, error, counters,
                 workspace):
    """One Rodas3 step with the Jacobian held in ``workspace``; fills y_new and the error
    estimate. Returns False when a stage leaves the physical states."""
    jac, jac_quad, matrix, pivots, vectors, flows = workspace
    k1, k2, k3, k4, y_work, f_work = (vectors[0], vectors[1], vectors[2], vectors[3],
                                      vectors[4], vectors[5])
    gamma_h = _GAMMA * h
    for i in range(N_CORE):
        for j in range(N_CORE):
            matrix[i, j] = -jac[i, j]
        matrix[i, i] += 1.0 / gamma_h
    if not _lu_factor(matrix, pivots):
        return False
    inverse_h = 1.0 / h
    _stage(f0, jac_quad, matrix, pivots, gamma_h, k1)
    for i in range(N_STATE):
        y_work[i] = f0[i] + _C21 * inverse_h * k1[i]
    _stage(y_work, jac_quad, matrix, pivots, gamma_h, k2)
    for i in range(N_STATE):
        y_work[i] = y[i] + 2.0 * k1[i]
    counters[K_RHS] += 1
    if not unit_rhs(y_work, parameters, inputs, mode, windows, f_work, flows):
        return False
    for i in range(N_STATE):
        f_work[i] += inverse_h * (_C31 * k1[i] + _C32 * k2[i])
    _stage(f_work, jac_quad, matrix, pivots, gamma_h, k3)
    for i in range(N_STATE):
        y_work[i] = y[i] + 2.0 * k1[i] + k3[i]
    counters[K_RHS] += 1
    if not unit_rhs(y_work, parameters, inputs, mode, windows, f_work, flows):
        return False
    for i in range(N_STATE):
        f_work[i] += inverse_h * (_C41 * k1[i] + _C42 * k2[i] + _C43 * k3[i])
    _stage(f_work, jac_quad, matrix, pivots, gamma_h, k4)
    for i in range(N_STATE):
        y_new[i] = y_work[i] + k4[i]
        error[i] = k4[i]
    return True


@njit(cache=True)
def _error_norm(y, y_new, error, scales, relative_tolerance):
    total = 0.0
    for i in range(N_STATE):
        if i < N_CORE:
            size = scales[i] + max(abs(y[i]), abs(y_new[i]))
        else:
            size = scales[i]
        ratio = error[i] / (relative_tolerance * size)
        total += ratio * ratio
    return math.sqrt(total / N_STATE)


@njit(cache=True)
def _hermite(y0, f0, y1, f1, h, theta, out):
    theta2 = theta * theta
    theta3 = theta2 * theta
    h00 = 2.0 * theta3 - 3.0 * theta2 + 1.0
    h10 = theta3 - 2.0 * theta2 + theta
    h01 = -2.0 * theta3 + 3.0 * theta2
    h11 = theta3 - theta2
    for i in range(y0.shape[0]):
        out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i]


@njit(cache=True)
def _hermite_component(y0, f0, y1, f1, h, theta):
    theta2 = theta * theta
    theta3 = theta2 * theta
    return ((2.0 * theta3 - 3.0 * theta2 + 1.0) * y0 + (theta3 - 2.0 * theta2 + theta) * h * f0
            + (-2.0 * theta3 + 3.0 * theta2) * y1 + (theta3 - theta2) * h * f1)


@njit(cache=True)
def _hermite_turning_points(y0, f0, y1, f1, h):
    """Parameters theta in (0, 1) where the cubic Hermite component has zero slope."""
    # p(theta) = a theta^3 + b theta^2 + c theta + d; p' = 3 a theta^2 + 2 b theta + c.
    a = 2.0 * y0 + h * f0 - 2.0 * y1 + h * f1
    b = -3.0 * y0 - 2.0 * h * f0 + 3.0 * y1 - h * f1
    c = h * f0
    roots = np.full(2, -1.0)
    quad_a = 3.0 * a
    quad_b = 2.0 * b
    if abs(quad_a) < 1e-300:
        if abs(quad_b) > 1e-300:
            roots[0] = -c / quad_b
    else:
        discriminant = quad_b * quad_b - 4.0 * quad_a * c
        if discriminant >= 0.0:
            root = math.sqrt(discriminant)
            first = (-quad_b - root) / (2.0 * quad_a)
            second = (-quad_b + root) / (2.0 * quad_a)
            roots[0] = min(first, second)
            roots[1] = max(first, second)
    return roots


@njit(cache=True)
def _first_crossing(y0, f0, y1, f1, h, level, side, tolerance):
    """First theta in (0, 1] where the Hermite component leaves its side of ``level``:
    ``side * (value - level) < -tolerance``, side = +1 above, -1 below; -1 if it stays."""
    candidates = _hermite_turning_points(y0, f0, y1, f1, h)
    previous = 0.0
    for k in range(3):
        if k < 2:
            theta = candidates[k]
            if not (0.0 < theta < 1.0):
                continue
        else:
            theta = 1.0
        if side * (_hermite_component(y0, f0, y1, f1, h, theta) - level) < -tolerance:
            # Monotonic between two turning points: bisect for the first crossing.
            low = previous
            high = theta
            for _ in range(100):
                middle = 0.5 * (low + high)
                if side * (_hermite_component(y0, f0, y1, f1, h, middle) - level) < -tolerance:
                    high = middle
                else:
                    low = middle
                if high - low < 1e-14:
                    break
            return high
        previous = theta
    return -1.0


@njit(cache=True)
def _velocity_extremes(y0, f0, y1, f1, h, theta_end, scalars):
    v0 = y0[S_VELOCITY]
    v_end = _hermite_component(v0, f0[S_VELOCITY], y1[S_VELOCITY], f1[S_VELOCITY], h, theta_end)
    scalars[C_V_MAX] = max(scalars[C_V_MAX], v0, v_end)
    scalars[C_V_MIN] = min(scalars[C_V_MIN], v0, v_end)
    turning = _hermite_turning_points(v0, f0[S_VELOCITY], y1[S_VELOCITY], f1[S_VELOCITY], h)
    for k in range(2):
        theta = turning[k]
        if 0.0 < theta < theta_end:
            value = _hermite_component(v0, f0[S_VELOCITY], y1[S_VELOCITY], f1[S_VELOCITY], h,
                                       theta)
            scalars[C_V_MAX] = max(scalars[C_V_MAX], value)
            scalars[C_V_MIN] = min(scalars[C_V_MIN], value)


@njit(cache=True)
def _release_crossing(vectors, h, parameters, inputs, mode, windows):
    """theta in (0, 1] where a resting piston starts to leave its end-stop; -1 if it stays."""
    contact = mode[M_CONTACT]
    friction = parameters[P_COULOMB_FRICTION]
    y_work = np.empty(N_STATE)
    if contact * driving_force(vectors[V_Y1], parameters, inputs, mode, windows) >= -friction:
        return -1.0
    low = 0.0
    high = 1.0
    for _ in range(60):
        middle = 0.5 * (low + high)
        _hermite(vectors[V_Y0], vectors[V_F0], vectors[V_Y1], vectors[V_F1], h, middle, y_work)
        if contact * driving_force(y_work, parameters, inputs, mode, windows) >= -friction:
            low = middle
        else:
            high = middle
        if high - low < 1e-13:
            break
    return high


@njit(cache=True)
def _write_sample(row, time, y, parameters, inputs, mode, windows, samples):
    paper = np.empty(10)
    dydt = np.empty(N_STATE)
    flows = np.zeros(4)
    paper_state(y, parameters, paper)
    unit_rhs(y, parameters, inputs, mode, windows, dydt, flows)
    samples[row, 0] = time
    for i in range(10):
        samples[row, 1 + i] = paper[i]
    # The cubic dense output reproduces a resting or just-stopped position to round-off only.
    stroke = parameters[P_STROKE]
    if mode[M_CONTACT] != 0:
        samples[row, 5] = stroke if mode[M_CONTACT] > 0 else 0.0
        samples[row, 6] = 0.0
    else:
        samples[row, 5] = min(max(paper[4], 0.0), stroke)
    for i in range(4):
        samples[row, 11 + i] = flows[i]
    samples[row, 15] = inputs[I_VALVE_COMMAND]
    for i in range(N_QUADRATURE):
        samples[row, 16 + i] = y[N_CORE + i]


@njit(cache=True)
def _write_dense_samples(vectors, scalars, mode_dense, parameters, inputs, windows, t_limit,
                         sample_interval, sample_index, samples, count):
    """Samples on the grid k * interval up to t_limit from the dense output of the last step."""
    if sample_interval <= 0.0:
        return sample_index, count
    y_work = np.empty(N_STATE)
    t0 = scalars[C_T0]
    h = scalars[C_H]
    valid_end = min(scalars[C_VALID_END], t_limit)
    while count < samples.shape[0]:
        time = sample_index * sample_interval
        if time > valid_end:
            break
        if scalars[C_HAS_DENSE] == 1.0 and time >= t0:
            _hermite(vectors[V_Y0], vectors[V_F0], vectors[V_Y1], vectors[V_F1], h,
                     (time - t0) / h, y_work)
            _write_sample(count, time, y_work, parameters, inputs, mode_dense, windows, samples)
        else:
            _write_sample(count, time, vectors[V_Y], parameters, inputs, mode_dense, windows,
                          samples)
        count += 1
        sample_index += 1
    return sample_index, count


@njit(cache=True)
def interpolate_state(vectors, scalars, mode, mode_dense, time, out):
    """The 22-slot state at ``time`` (dense output, or the integrator state at its time).

    Returns the contact mode valid at ``time``.
    """
    if time >= scalars[C_TIME] or scalars[C_HAS_DENSE] == 0.0:
        for i in range(N_STATE):
            out[i] = vectors[V_Y, i]
        return mode[M_CONTACT]
    h = scalars[C_H]
    _hermite(vectors[V_Y0], vectors[V_F0], vectors[V_Y1], vectors[V_F1], h,
             (time - scalars[C_T0]) / h, out)
    if mode_dense[M_CONTACT] != 0:
        out[S_POSITION] = vectors[V_Y0, S_POSITION]
        out[S_VELOCITY] = 0.0
    return mode_dense[M_CONTACT]


@njit(cache=True)
def rewind(vectors, scalars, mode, mode_dense, time):
    """Move the integrator back to ``time`` (inside the last step), e.g. for new inputs."""
    if time >= scalars[C_TIME]:
        scalars[C_STALE] = 1.0
        scalars[C_RESTART] = 1.0
        return
    y = np.empty(N_STATE)
    interpolate_state(vectors, scalars, mode, mode_dense, time, y)
    for i in range(N_STATE):
        vectors[V_Y, i] = y[i]
    for i in range(mode.shape[0]):
        mode[i] = mode_dense[i]
    scalars[C_TIME] = time
    scalars[C_VALID_END] = time
    scalars[C_STALE] = 1.0
    scalars[C_RESTART] = 1.0


@njit(cache=True)
def _initial_step(y, f, scales, relative_tolerance, max_step):
    total = 0.0
    for i in range(N_CORE):
        ratio = f[i] / (relative_tolerance * (scales[i] + abs(y[i])))
        total += ratio * ratio
    norm = math.sqrt(total / N_CORE)
    if norm <= 0.0:
        return max_step
    return min(max_step, max(1e-9, 0.5 / norm))


@njit(cache=True)
def advance_kernel(vectors, scalars, mode, mode_dense, parameters, windows, inputs, scales,
                   t_end, t_switch, sample_interval, sample_index, samples, counters):
    """Integrate until the integrator time reaches ``t_end`` (it may step beyond it), the valve
    switch time ``t_switch`` (never stepped over), or an end-stop contact or release.

    Returns (status, next sample index, number of samples written).
    """
    relative_tolerance = parameters[P_RELATIVE_TOLERANCE]
    max_step = parameters[P_MAX_STEP]
    flows = np.empty(4)
    y_new = np.empty(N_STATE)
    error = np.empty(N_STATE)
    f_new = np.empty(N_STATE)
    workspace = _new_workspace()
    count = 0
    sample_index, count = _write_dense_samples(vectors, scalars, mode_dense, parameters, inputs,
                                               windows, min(t_end, scalars[C_TIME]),
                                               sample_interval, sample_index, samples, count)
    if scalars[C_STALE] == 1.0:
        counters[K_RHS] += 1
        if not unit_rhs(vectors[V_Y], parameters, inputs, mode, windows, vectors[V_F], flows):
            return STATUS_FAILED, sample_index, count
        scalars[C_STALE] = 0.0
    if scalars[C_RESTART] == 1.0:
        scalars[C_H_NEXT] = min(scalars[C_H_NEXT], _initial_step(
            vectors[V_Y], vectors[V_F], scales, relative_tolerance, max_step))
        scalars[C_RESTART] = 0.0
    stroke = parameters[P_STROKE]
    while scalars[C_TIME] < t_end:
        time = scalars[C_TIME]
        if time >= t_switch:
            return STATUS_SWITCH, sample_index, count
        # A piston that rests on a stop may have to leave it at once.
        contact = mode[M_CONTACT]
        if contact != 0 and (contact * driving_force(vectors[V_Y], parameters, inputs, mode,
                                                     windows)
                             < -parameters[P_COULOMB_FRICTION]):
            mode[M_CONTACT] = 0
            vectors[V_Y, S_VELOCITY] = 0.0
            counters[K_RHS] += 1
            unit_rhs(vectors[V_Y], parameters, inputs, mode, windows, vectors[V_F], flows)
            return (STATUS_FRONT_RELEASE if contact > 0 else STATUS_REAR_RELEASE,
                    sample_index, count)
        h = min(scalars[C_H_NEXT], max_step)
        hits_switch = False
        if time + h >= t_switch:
            h = t_switch - time
            hits_switch = True
        jac, jac_quad, _, _, work_vectors, work_flows = workspace
        if not _jacobian(vectors[V_Y], vectors[V_F], parameters, inputs, mode, windows, scales,
                         jac, jac_quad, work_vectors[4], work_vectors[5], work_flows, counters):
            return STATUS_FAILED, sample_index, count
        while True:
            norm = np.inf
            if _rodas3_step(vectors[V_Y], vectors[V_F], h, parameters, inputs, mode, windows,
                            y_new, error, counters, workspace):
                norm = _error_norm(vectors[V_Y], y_new, error, scales, relative_tolerance)
                if norm <= 1.0:
                    counters[K_RHS] += 1
                    if unit_rhs(y_new, parameters, inputs, mode, windows, f_new, flows):
                        break
                    norm = np.inf
            counters[K_REJECTED] += 1
            if norm == np.inf or norm != norm:
                h *= 0.25
            else:
                h *= max(0.2, 0.9 * norm ** (-1.0 / 3.0))
            hits_switch = False
            if h < 1e-14:
                return STATUS_FAILED, sample_index, count
        counters[K_STEPS] += 1
        growth = 5.0 if norm == 0.0 else min(5.0, max(0.2, 0.9 * norm ** (-1.0 / 3.0)))
        scalars[C_H_NEXT] = h * growth
        for i in range(N_STATE):
            vectors[V_Y0, i] = vectors[V_Y, i]
            vectors[V_F0, i] = vectors[V_F, i]
            vectors[V_Y1, i] = y_new[i]
            vectors[V_F1, i] = f_new[i]
        for i in range(mode.shape[0]):
            mode_dense[i] = mode[i]
        scalars[C_T0] = time
        scalars[C_H] = h
        scalars[C_HAS_DENSE] = 1.0
        # Events on the dense output of this step: the earliest wins.
        event = STATUS_END
        theta_event = 2.0
        y0 = vectors[V_Y0]
        f0 = vectors[V_F0]
        if mode[M_CONTACT] == 0:
            theta = _first_crossing(y0[S_POSITION], f0[S_POSITION], y_new[S_POSITION],
                                    f_new[S_POSITION], h, stroke, -1.0, 0.0)
            if theta >= 0.0 and theta < theta_event:
                theta_event = theta
                event = STATUS_FRONT_CONTACT
            theta = _first_crossing(y0[S_POSITION], f0[S_POSITION], y_new[S_POSITION],
                                    f_new[S_POSITION], h, 0.0, 1.0, 0.0)
            if theta >= 0.0 and theta < theta_event:
                theta_event = theta
                event = STATUS_REAR_CONTACT
        else:
            theta = _release_crossing(vectors, h, parameters, inputs, mode, windows)
            if theta >= 0.0:
                theta_event = theta
                event = (STATUS_FRONT_RELEASE if mode[M_CONTACT] > 0
                         else STATUS_REAR_RELEASE)
        if theta_event <= 1.0:
            event_time = time + theta_event * h
            if mode[M_CONTACT] == 0:
                _velocity_extremes(y0, f0, y_new, f_new, h, theta_event, scalars)
            _hermite(y0, f0, y_new, f_new, h, theta_event, vectors[V_Y])
            scalars[C_TIME] = event_time
            scalars[C_VALID_END] = event_time
            if event == STATUS_FRONT_CONTACT:
                mode[M_CONTACT] = 1
                vectors[V_Y, S_POSITION] = stroke
                vectors[V_Y, S_VELOCITY] = 0.0
            elif event == STATUS_REAR_CONTACT:
                mode[M_CONTACT] = -1
                vectors[V_Y, S_POSITION] = 0.0
                vectors[V_Y, S_VELOCITY] = 0.0
            else:
                # Leaving a stop: the dense output holds the resting position to round-off only.
                vectors[V_Y, S_POSITION] = stroke if mode[M_CONTACT] > 0 else 0.0
                vectors[V_Y, S_VELOCITY] = 0.0
                mode[M_CONTACT] = 0
            counters[K_RHS] += 1
            unit_rhs(vectors[V_Y], parameters, inputs, mode, windows, vectors[V_F], flows)
            scalars[C_H_NEXT] = max(min(scalars[C_H_NEXT], h), 1e-9)
            sample_index, count = _write_dense_samples(vectors, scalars, mode_dense, parameters,
                                                       inputs, windows, min(t_end, event_time),
                                                       sample_interval, sample_index, samples,
                                                       count)
            return event, sample_index, count
        if mode[M_CONTACT] == 0:
            _velocity_extremes(y0, f0, y_new, f_new, h, 1.0, scalars)
        for i in range(N_STATE):
            vectors[V_Y, i] = y_new[i]
            vectors[V_F, i] = f_new[i]
        scalars[C_TIME] = t_switch if hits_switch else time + h
        scalars[C_VALID_END] = scalars[C_TIME]
        sample_index, count = _write_dense_samples(vectors, scalars, mode_dense, parameters,
                                                   inputs, windows, min(t_end, scalars[C_TIME]),
                                                   sample_interval, sample_index, samples, count)
    if scalars[C_TIME] >= t_switch:
        return STATUS_SWITCH, sample_index, count
    return STATUS_END, sample_index, count
