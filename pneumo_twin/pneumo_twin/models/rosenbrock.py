"""Rodas3 integrator of the actuation-unit model: steps, dense output, end-stop events (numba).

Private to :mod:`pneumo_twin.models.actuation_unit` (through
:mod:`pneumo_twin.models.unit_kernel`).

Offers: ``advance_kernel`` (integrate a block), ``interpolate_state``, ``rewind``, and the
layout of the integrator's memory (``V_*`` vector rows, ``C_*`` scalar slots, ``K_*`` counters,
``STATUS_*`` return codes, ``N_SAMPLE_COLUMNS``).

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

from pneumo_twin.models.unit_rhs import (I_RAMP_PRESSURE, I_RAMP_TIME, I_SUPPLY_PRESSURE,
                                         I_SUPPLY_PRESSURE_RATE, I_VALVE_COMMAND, M_CONTACT,
                                         N_CORE, N_QUADRATURE, N_STATE,
                                         P_COULOMB_FRICTION, P_MAX_STEP, P_RELATIVE_TOLERANCE,
                                         P_STROKE, S_ENERGY_CHAMBER_ALPHA, S_ENERGY_CHAMBER_BETA,
                                         S_ENERGY_PIPE_ALPHA, S_ENERGY_PIPE_BETA,
                                         S_MASS_CHAMBER_ALPHA, S_MASS_CHAMBER_BETA,
                                         S_MASS_PIPE_ALPHA, S_MASS_PIPE_BETA, S_POSITION,
                                         S_VELOCITY, driving_force, paper_state, unit_rhs)

__all__ = ["advance_kernel", "interpolate_state", "rewind", "V_Y", "V_F", "V_Y0", "V_F0", "V_Y1",
           "V_F1", "N_VECTORS", "C_TIME", "C_T0", "C_H", "C_VALID_END", "C_H_NEXT", "C_STALE",
           "C_HAS_DENSE", "C_V_MAX", "C_V_MIN", "C_RESTART", "N_SCALARS", "K_STEPS", "K_REJECTED",
           "K_RHS", "K_JACOBIANS", "N_COUNTERS", "STATUS_END", "STATUS_SWITCH",
           "STATUS_FRONT_CONTACT", "STATUS_REAR_CONTACT", "STATUS_FRONT_RELEASE",
           "STATUS_REAR_RELEASE", "STATUS_FAILED", "N_SAMPLE_COLUMNS"]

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
def inputs_at(inputs, time):
    """Set the supply pressure of ``inputs`` to its value at ``time`` [s] (a ramp over the
    block, ``I_SUPPLY_PRESSURE_RATE``; nothing to do when held)."""
    rate = inputs[I_SUPPLY_PRESSURE_RATE]
    if rate != 0.0:
        inputs[I_SUPPLY_PRESSURE] = inputs[I_RAMP_PRESSURE] + rate * (time - inputs[I_RAMP_TIME])


@njit(cache=True)
def _time_derivative(y, f0, parameters, inputs, mode, windows, f_time, y_work, f_work, flows,
                     counters):
    """df/dt of a ramped supply pressure, ``rate * df/dp`` by a forward difference in p;
    zero when the supply pressure is held. False when the perturbed state is unphysical."""
    rate = inputs[I_SUPPLY_PRESSURE_RATE]
    if rate == 0.0:
        for i in range(N_STATE):
            f_time[i] = 0.0
        return True
    pressure = inputs[I_SUPPLY_PRESSURE]
    delta = 1.4901161193847656e-08 * abs(pressure)
    if rate < 0.0:
        delta = -delta        # towards where the ramp goes: never below a positive pressure
    inputs[I_SUPPLY_PRESSURE] = pressure + delta
    counters[K_RHS] += 1
    ok = unit_rhs(y, parameters, inputs, mode, windows, f_work, flows)
    inputs[I_SUPPLY_PRESSURE] = pressure
    if not ok:
        return False
    for i in range(N_STATE):
        f_time[i] = rate * (f_work[i] - f0[i]) / delta
    return True


@njit(cache=True)
def _rodas3_step(y, f0, f_time, time, h, parameters, inputs, mode, windows, y_new, error,
                 counters, workspace):
    """One Rodas3 step from ``time`` with the Jacobian held in ``workspace`` and the time
    derivative ``f_time`` of the right-hand side (non-autonomous form: gamma_i h f_t added to
    stage i, gamma = (1/2, 3/2, 0, 0); stages 3 and 4 at time + h); fills y_new and the error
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
    for i in range(N_STATE):
        y_work[i] = f0[i] + 0.5 * h * f_time[i]
    _stage(y_work, jac_quad, matrix, pivots, gamma_h, k1)
    for i in range(N_STATE):
        y_work[i] = f0[i] + _C21 * inverse_h * k1[i] + 1.5 * h * f_time[i]
    _stage(y_work, jac_quad, matrix, pivots, gamma_h, k2)
    for i in range(N_STATE):
        y_work[i] = y[i] + 2.0 * k1[i]
    inputs_at(inputs, time + h)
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
        inputs_at(inputs, time)
        if scalars[C_HAS_DENSE] == 1.0 and time >= t0:
            _hermite(vectors[V_Y0], vectors[V_F0], vectors[V_Y1], vectors[V_F1], h,
                     (time - t0) / h, y_work)
            _write_sample(count, time, y_work, parameters, inputs, mode_dense, windows, samples)
        else:
            _write_sample(count, time, vectors[V_Y], parameters, inputs, mode_dense, windows,
                          samples)
        count += 1
        sample_index += 1
    inputs_at(inputs, scalars[C_TIME])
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
    f_time = np.empty(N_STATE)
    workspace = _new_workspace()
    count = 0
    sample_index, count = _write_dense_samples(vectors, scalars, mode_dense, parameters, inputs,
                                               windows, min(t_end, scalars[C_TIME]),
                                               sample_interval, sample_index, samples, count)
    inputs_at(inputs, scalars[C_TIME])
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
        inputs_at(inputs, time)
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
        if not _time_derivative(vectors[V_Y], vectors[V_F], parameters, inputs, mode, windows,
                                f_time, work_vectors[4], work_vectors[5], work_flows, counters):
            return STATUS_FAILED, sample_index, count
        while True:
            norm = np.inf
            if _rodas3_step(vectors[V_Y], vectors[V_F], f_time, time, h, parameters, inputs,
                            mode, windows, y_new, error, counters, workspace):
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
            inputs_at(inputs, event_time)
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
