"""Compiled MacCormack stages of the pipe network and the stepping loop.

``_predictor``/``_corrector`` (with the artificial viscosity and the isothermal-wall limit),
their per-cell helpers, ``_update_volume`` (the 0-D volumes), ``_network_step`` (one step of
the whole network, Heun for the volumes) and ``_advance_network`` (many steps per call, probe
sampling). The scheme is described in the package docstring
(:mod:`pneumo_twin.physics.pipe_line`).
"""

import math

import numpy as np
from numba import njit

from pneumo_twin.physics.pipe_line._boundary import _end_flux
from pneumo_twin.physics.pipe_line._layout import (
    _C_ENER, _C_ENER_N, _C_ENER_S, _C_F2, _C_F2_S, _C_F3, _C_F3_S, _C_MOM, _C_MOM_N, _C_MOM_S,
    _C_P, _C_P_N, _C_RHO, _C_RHO_N, _C_RHO_S, _C_S2, _C_S2_S, _C_S3, _C_S3_S, _CFL_BROKEN, _CV,
    _EF_BACKLOG, _EF_BACKLOG_RATE, _EF_C_A, _EF_C_B, _EF_F1, _EF_F2, _EF_F3, _EF_MASS_A,
    _EF_MASS_B, _EF_MASS_OUT, _EF_P,
    _EF_Q, _EF_Q_S, _EF_QA, _EF_QA_S, _EF_QB, _EF_QB_S, _EF_T, _EI_FLOW, _EI_REG, _G1, _GAMMA,
    _JIT, _OK, _PF_FRIC_LAM, _PF_FRIC_TURB, _PF_G_LAM, _PF_G_TURB, _PF_HAALAND_A, _PF_HEAT,
    _PF_INV_2D, _PF_KAPPA, _PF_LAMBDA, _PF_PRESSURE_SUM, _PF_RE_COEF, _PF_TR_C0, _PF_TR_C1,
    _PF_TWALL, _PF_WAVE_LIMIT, _PI_CELLS, _PI_FIRST, _PI_FRICTION, _PI_HEAT, _PROBE_END,
    _PROBE_VOLUME, _R, _RF_BAND, _RF_C_RELIEF, _RF_C_SUPPLY, _RF_SET, _RF_TAU, _RF_Y,
    _STATE_BROKEN, _VF_ENERGY, _VF_ENERGY_S, _VF_MASS, _VF_MASS_IN, _VF_MASS_S, _VF_P,
    _VF_P_S, _VF_QE, _VF_QE_S, _VF_QM, _VF_QM_S, _VF_T, _VF_T_S, _VF_TWALL, _VF_VOLUME,
    _VOL_ISOTHERMAL, _VOL_RESERVOIR)
from pneumo_twin.physics.lag import first_order_lag
from pneumo_twin.physics.regulator import _opening_target
from pneumo_twin.physics.vessel import _vessel_pressure, _vessel_temperature

# The regulator's poppet: its steady opening and its first-order lag, compiled from the one
# plain-Python implementation of each.
_regulator_opening_target = njit(**_JIT)(_opening_target)
_regulator_opening_lag = njit(**_JIT)(first_order_lag)

# Each step sweeps every pipe twice: ``_predictor`` computes U* and its fluxes and sources,
# ``_corrector`` the new state (corrector, artificial viscosity, isothermal limit) and the
# pressures, fluxes and sources the next step starts from. The corrector of a cell reads the
# old states of its neighbours, so the new state goes to the other of two state buffers, which
# swap roles every step. The sweeps take the rows of ``cells`` as separate arrays (views):
# LLVM then vectorises a loop after checking once that its rows do not overlap (rows of one 2-D
# array of run-time shape would need more checks than it makes). The loops index with unsigned
# integers, for which numba emits no negative-index wraparound.

@njit(**_JIT)
def _pipe_coefficients(p, pf, pi):
    """The constants of ``_cell_fluxes`` for pipe p."""
    return (1.0 if pi[p, _PI_FRICTION] != 0 else 0.0, pf[p, _PF_FRIC_LAM], pf[p, _PF_FRIC_TURB],
            pf[p, _PF_TR_C0], pf[p, _PF_TR_C1], pf[p, _PF_G_LAM], pf[p, _PF_G_TURB],
            pf[p, _PF_HEAT], pf[p, _PF_TWALL])


_QUARTER_ROOT_GUESS = int(1.25 * (1023 - 0.048) * 2 ** 52)


@njit(**_JIT)
def _inverse_fourth_root(x):
    """x^(-1/4) for x > 0 to a few ulp, without sqrt, pow or division: a first guess from the
    bits of x (the exponent quartered, within 3.2 %), then four Newton steps
    ``y <- y (5 - x y^4) / 4``, each turning a relative error e into 2.5 e^2."""
    y = np.int64(_QUARTER_ROOT_GUESS - (np.float64(x).view(np.int64) >> 2)).view(np.float64)
    for _ in range(4):
        y2 = y * y
        y = y * (1.25 - 0.25 * x * y2 * y2)
    return y


@njit(**_JIT)
def _cell_fluxes(r, m, en, inv_r, coefficients, newton_root):
    """Velocity, pressure, fluxes F2, F3 (F1 = rho u is the momentum) and sources S2, S3 of the
    state (r, m, en), ``inv_r = 1 / r``.

    Friction (off, or the Blasius form of ``_pipe_coefficients``) in terms of the mass flux
    g = |rho u|, without division or pow: laminar ``32 mu u / D^2``; Blasius
    ``0.3164 / (2 D) (mu / D)^(1/4) u g^(3/4)``; the transition line ``(c0 + c1 g) u g``.
    ``g^(3/4) = sqrt(g) sqrt(sqrt(g))``, or with ``newton_root`` ``g g^(-1/4)`` by
    ``_inverse_fourth_root``: the predictor's loop waits on the divider (its division and
    square roots), the corrector's on the multiply-add units, so the predictor takes the root
    by Newton's iteration and the corrector by square roots. Haaland pipes get their S2 from
    ``_haaland_friction``.
    """
    on, fric_lam, fric_turb, tr_c0, tr_c1, g_lam, g_turb, heat_coef, t_wall = coefficients
    u = m * inv_r
    pr = _G1 * (en - 0.5 * m * u)
    g = abs(m)
    if newton_root:
        turbulent = fric_turb * u * g * _inverse_fourth_root(g)
    else:
        root = math.sqrt(g)
        turbulent = fric_turb * u * root * math.sqrt(root)
    laminar = fric_lam * u
    transition = (tr_c0 + tr_c1 * g) * u * g
    s2 = -on * (laminar if g < g_lam else (transition if g < g_turb else turbulent))
    s3 = heat_coef * (t_wall - pr * inv_r * (1.0 / _R))
    return u, pr, m * u + pr, u * (en + pr), s2, s3


@njit(**_JIT)
def _store_state(i, r, m, en, state, fluxes, isothermal, e_wall, wave_limit, coefficients):
    """Store the state (r, m, en) of cell i (held at the wall temperature, internal energy
    ``e_wall`` per mass, if ``isothermal``) with its pressure, fluxes and sources.

    Returns (CFL broken, non-physical, pressure) of the cell.
    """
    rho, mom, ener, pres = state
    f2, f3, s2, s3 = fluxes
    inv_r = 1.0 / r
    if isothermal:
        en = r * e_wall + 0.5 * m * m * inv_r
    u, pr, f2[i], f3[i], s2[i], s3[i] = _cell_fluxes(r, m, en, inv_r, coefficients, False)
    rho[i] = r
    mom[i] = m
    ener[i] = en
    pres[i] = pr
    room = wave_limit - abs(u)
    return ((room <= 0.0) | (_GAMMA * pr * inv_r > room * room), not ((pr > 0.0) & (r > 0.0)),
            pr)


@njit(**_JIT)
def _haaland_friction(p, pf, pi, rho, mom, s2):
    """Replace S2 by the Haaland friction in a Haaland pipe (a logarithm per cell: kept out of
    the vector loops)."""
    if pi[p, _PI_FRICTION] != 2:
        return
    fric_lam, tr_c0, tr_c1 = pf[p, _PF_FRIC_LAM], pf[p, _PF_TR_C0], pf[p, _PF_TR_C1]
    g_lam, g_turb, re_coef = pf[p, _PF_G_LAM], pf[p, _PF_G_TURB], pf[p, _PF_RE_COEF]
    haaland_a, inv_2d = pf[p, _PF_HAALAND_A], pf[p, _PF_INV_2D]
    base = np.uint64(pi[p, _PI_FIRST])
    for k in range(pi[p, _PI_CELLS]):
        i = base + np.uint64(k)
        m = mom[i]
        u = m / rho[i]
        g = abs(m)
        if g < g_lam:
            s2[i] = -fric_lam * u
        elif g < g_turb:
            s2[i] = -(tr_c0 + tr_c1 * g) * u * g
        else:
            s2[i] = -u * g * inv_2d / (1.8 * math.log10(haaland_a + 6.9 / (g * re_coef))) ** 2


@njit(**_JIT)
def _level_fluxes(p, pf, pi, state, fluxes):
    """Pressures, fluxes and sources of the state of pipe p, as a step starts from them.

    Returns the numbers of cells breaking the CFL limit and of non-physical cells.
    """
    rho, mom, ener, _ = state
    coefficients = _pipe_coefficients(p, pf, pi)
    wave_limit = pf[p, _PF_WAVE_LIMIT]
    base = np.uint64(pi[p, _PI_FIRST])
    n_cfl = 0
    n_bad = 0
    pressure_sum = 0.0
    for k in range(pi[p, _PI_CELLS]):
        i = base + np.uint64(k)
        cfl, bad, pr = _store_state(i, rho[i], mom[i], ener[i], state, fluxes, False, 0.0,
                                    wave_limit, coefficients)
        n_cfl += cfl
        n_bad += bad
        pressure_sum += pr
    pf[p, _PF_PRESSURE_SUM] = pressure_sum
    _haaland_friction(p, pf, pi, rho, mom, fluxes[2])
    return n_cfl, n_bad


@njit(**_JIT)
def _predict_cell(i, left, right, lam, dt, state, fluxes, predicted, predicted_fluxes,
                  coefficients):
    """``U*_i = U_i - lam (F_right - F_left) + dt S_i`` from the fluxes (F1, F2, F3) of its
    faces; stores U* and its fluxes and sources. Returns 1 for a non-physical U*."""
    rho, mom, ener, _ = state
    _, _, s2, s3 = fluxes
    rho_s, mom_s, ener_s = predicted
    f2_s, f3_s, s2_s, s3_s = predicted_fluxes
    r = rho[i] - lam * (right[0] - left[0])
    m = mom[i] - lam * (right[1] - left[1]) + dt * s2[i]
    en = ener[i] - lam * (right[2] - left[2]) + dt * s3[i]
    _, pr, f2_s[i], f3_s[i], s2_s[i], s3_s[i] = _cell_fluxes(r, m, en, 1.0 / r, coefficients,
                                                              True)
    rho_s[i] = r
    mom_s[i] = m
    ener_s[i] = en
    return not ((pr > 0.0) & (r > 0.0))


@njit(**_JIT)
def _predictor(p, dt, pf, pi, ef, state, fluxes, predicted, predicted_fluxes):
    """Predictor of pipe p: U* and its fluxes and sources; returns the non-physical cells.

    Face i carries F(U_i), the end faces the level-n boundary fluxes.
    """
    mom = state[1]
    f2, f3, _, _ = fluxes
    coefficients = _pipe_coefficients(p, pf, pi)
    lam = pf[p, _PF_LAMBDA]
    n = pi[p, _PI_CELLS]
    first = np.uint64(pi[p, _PI_FIRST])
    last = first + np.uint64(n - 1)
    one = np.uint64(1)
    left = (ef[2 * p, _EF_F1], ef[2 * p, _EF_F2], ef[2 * p, _EF_F3])
    right = (ef[2 * p + 1, _EF_F1], ef[2 * p + 1, _EF_F2], ef[2 * p + 1, _EF_F3])
    n_bad = _predict_cell(first, left, (mom[first + one], f2[first + one], f3[first + one]),
                          lam, dt, state, fluxes, predicted, predicted_fluxes, coefficients)
    n_bad += _predict_cell(last, (mom[last], f2[last], f3[last]), right, lam, dt, state, fluxes,
                           predicted, predicted_fluxes, coefficients)
    for k in range(n - 2):
        i = first + np.uint64(k + 1)
        j = i + one
        n_bad += _predict_cell(i, (mom[i], f2[i], f3[i]), (mom[j], f2[j], f3[j]), lam, dt, state,
                               fluxes, predicted, predicted_fluxes, coefficients)
    _haaland_friction(p, pf, pi, predicted[0], predicted[1], predicted_fluxes[2])
    return n_bad


@njit(**_JIT)
def _corrected(i, left, right, lam, dt, state, predicted, predicted_fluxes):
    """Corrected state ``(U_i + U*_i - lam (F*_right - F*_left) + dt S*_i) / 2`` from the
    predicted fluxes (F1, F2, F3) of its faces."""
    rho, mom, ener, _ = state
    rho_s, mom_s, ener_s = predicted
    _, _, s2_s, s3_s = predicted_fluxes
    return (0.5 * (rho[i] + rho_s[i] - lam * (right[0] - left[0])),
            0.5 * (mom[i] + mom_s[i] - lam * (right[1] - left[1]) + dt * s2_s[i]),
            0.5 * (ener[i] + ener_s[i] - lam * (right[2] - left[2]) + dt * s3_s[i]))


@njit(**_JIT)
def _predicted_face_flux(k, first, last, ef, p, predicted, predicted_fluxes):
    """Flux of face k (between cells k - 1 and k) of pipe p at the predicted level: F(U*_{k-1}),
    or the boundary flux at an end face."""
    if k == first:
        return ef[2 * p, _EF_F1], ef[2 * p, _EF_F2], ef[2 * p, _EF_F3]
    if k == last + np.uint64(1):
        return ef[2 * p + 1, _EF_F1], ef[2 * p + 1, _EF_F2], ef[2 * p + 1, _EF_F3]
    h = k - np.uint64(1)
    return predicted[1][h], predicted_fluxes[0][h], predicted_fluxes[1][h]


@njit(**_JIT)
def _sensor(k, first, last, pres):
    """``nu_k = |p_{k+1} - 2 p_k + p_{k-1}|``; an end cell takes its neighbour's."""
    k = min(max(k, first + np.uint64(1)), last - np.uint64(1))
    return abs(pres[k + np.uint64(1)] - 2.0 * pres[k] + pres[k - np.uint64(1)])


@njit(**_JIT)
def _smoothed(corrected, d_right, d_left):
    """``Uc + d_right - d_left``: a corrected cell with the viscous fluxes of its faces."""
    return (corrected[0] + d_right[0] - d_left[0], corrected[1] + d_right[1] - d_left[1],
            corrected[2] + d_right[2] - d_left[2])


@njit(**_JIT)
def _corrector(p, dt, pf, pi, ef, state, fluxes, predicted, predicted_fluxes, new):
    """Corrector of pipe p with the artificial viscosity and the isothermal-wall limit: the new
    state into ``new``, with its pressures, fluxes and sources (over those of ``state``).

    Face k carries F(U*_{k-1}), the end faces the predicted boundary fluxes. Cell i, corrected
    to Uc_i, receives ``d_{i+1/2} - d_{i-1/2}``, ``d_{i+1/2} = eps_{i+1/2} (Uc_{i+1} - Uc_i)``
    (module docstring; the sensor ``nu_k`` of the level-n pressures, an end cell taking its
    neighbour's; no viscous flux through the end faces). The loop over cell i corrects cell
    i + 1 and carries ``Uc_i``, ``nu_i`` and ``d_{i-1/2}`` over from the previous iteration.
    Returns the numbers of new cells breaking the CFL limit and of non-physical new cells.
    """
    pres = state[3]
    mom_s = predicted[1]
    f2_s, f3_s, _, _ = predicted_fluxes
    coefficients = _pipe_coefficients(p, pf, pi)
    lam = pf[p, _PF_LAMBDA]
    wave_limit = pf[p, _PF_WAVE_LIMIT]
    isothermal = pi[p, _PI_HEAT] == 2
    e_wall = _CV * pf[p, _PF_TWALL]
    n = pi[p, _PI_CELLS]
    gain = pf[p, _PF_KAPPA] * n / (4.0 * pf[p, _PF_PRESSURE_SUM])
    first = np.uint64(pi[p, _PI_FIRST])
    last = first + np.uint64(n - 1)
    one = np.uint64(1)
    no_flux = (0.0, 0.0, 0.0)

    def corrected(k):
        return _corrected(k, _predicted_face_flux(k, first, last, ef, p, predicted,
                                                  predicted_fluxes),
                          _predicted_face_flux(k + one, first, last, ef, p, predicted,
                                               predicted_fluxes),
                          lam, dt, state, predicted, predicted_fluxes)

    def viscous_flux(k, behind, ahead):      # d across face k, between cells k - 1 and k
        eps = min(gain * max(_sensor(k - one, first, last, pres), _sensor(k, first, last, pres)),
                  0.25)
        return (eps * (ahead[0] - behind[0]), eps * (ahead[1] - behind[1]),
                eps * (ahead[2] - behind[2]))

    def finish(i, cell):
        return _store_state(i, cell[0], cell[1], cell[2], new, fluxes, isothermal, e_wall,
                            wave_limit, coefficients)

    uc_first = corrected(first)
    uc = corrected(first + one)
    d_behind = viscous_flux(first + one, uc_first, uc)      # the right face of the first cell
    n_cfl, n_bad, pressure_sum = finish(first, _smoothed(uc_first, d_behind, no_flux))
    sensor = _sensor(first + one, first, last, pres)
    for k in range(n - 3):                   # cells first + 1 .. last - 2
        i = first + np.uint64(k + 1)
        j = i + one
        ahead = _corrected(j, (mom_s[i], f2_s[i], f3_s[i]), (mom_s[j], f2_s[j], f3_s[j]), lam,
                           dt, state, predicted, predicted_fluxes)
        sensor_ahead = abs(pres[j + one] - 2.0 * pres[j] + pres[i])
        eps = min(gain * max(sensor, sensor_ahead), 0.25)
        d_ahead = (eps * (ahead[0] - uc[0]), eps * (ahead[1] - uc[1]), eps * (ahead[2] - uc[2]))
        cfl, bad, pr = finish(i, _smoothed(uc, d_ahead, d_behind))
        n_cfl += cfl
        n_bad += bad
        pressure_sum += pr
        uc = ahead
        sensor = sensor_ahead
        d_behind = d_ahead
    # the last two cells afresh from the rows (LLVM vectorises the loop only if nothing it
    # carries over is used after it)
    uc_before = corrected(last - one - one)
    uc = corrected(last - one)
    uc_last = corrected(last)
    d_behind = viscous_flux(last - one, uc_before, uc)
    d_ahead = viscous_flux(last, uc, uc_last)
    for i, cell in ((last - one, _smoothed(uc, d_ahead, d_behind)),
                    (last, _smoothed(uc_last, no_flux, d_ahead))):
        cfl, bad, pr = finish(i, cell)
        n_cfl += cfl
        n_bad += bad
        pressure_sum += pr
    pf[p, _PF_PRESSURE_SUM] = pressure_sum
    _haaland_friction(p, pf, pi, new[0], new[1], fluxes[2])
    return n_cfl, n_bad


@njit(**_JIT)
def _update_volume(v, vf, vi, mass, energy, dest_mass, dest_energy, dest_p, dest_t):
    kind = vi[v]
    if kind == _VOL_ISOTHERMAL:
        energy = mass * _CV * vf[v, _VF_TWALL]
    vf[v, dest_mass] = mass
    vf[v, dest_energy] = energy
    t = _vessel_temperature(mass, energy)
    vf[v, dest_t] = t
    vf[v, dest_p] = _vessel_pressure(mass, t, vf[v, _VF_VOLUME])



@njit(**_JIT)
def _network_step(dt, pf, pi, cells, state_row, ef, ei, vf, vi, rf, flows, info, state,
                  fluxes, predicted, predicted_fluxes, new):
    """Advance the whole network by one MacCormack step, from ``state`` (rows ``state_row``..
    of ``cells``, with its pressures, fluxes and sources) to ``new``.

    Returns (status, done): a nonzero status with done False refuses the step (the state is
    left at its start); with done True, the step is done but the new state breaks the CFL
    limit or is non-physical, which refuses the next step. On a nonzero status ``info`` holds
    (pipe or end index, wave speed or flow).
    """
    n_pipes = pf.shape[0]
    n_ends = ef.shape[0]
    n_vols = vf.shape[0]
    for e in range(n_ends):
        r = ei[e, _EI_REG]
        if r >= 0:
            y = rf[r, _RF_Y]
            ef[e, _EF_C_A] = rf[r, _RF_C_SUPPLY] * max(y, 0.0)
            ef[e, _EF_C_B] = rf[r, _RF_C_RELIEF] * max(-y, 0.0)
    for v in range(n_vols):
        vf[v, _VF_QM] = 0.0
        vf[v, _VF_QE] = 0.0
        vf[v, _VF_QM_S] = 0.0
        vf[v, _VF_QE_S] = 0.0
    inv_dt = 1.0 / dt
    for e in range(n_ends):
        ef[e, _EF_BACKLOG_RATE] = ef[e, _EF_BACKLOG] * inv_dt
    # level n: boundary fluxes, predictor
    for e in range(n_ends):
        status = _end_flux(e, 0, pf, pi, cells, ef, ei, vf, vi, flows, state_row)
        if status != _OK:
            info[0] = e
            info[1] = flows[ei[e, _EI_FLOW]]
            return status, False
    bad_pipe = -1
    for p in range(n_pipes):
        if _predictor(p, dt, pf, pi, ef, state, fluxes, predicted, predicted_fluxes) > 0:
            if bad_pipe < 0:
                bad_pipe = p
    for v in range(n_vols):
        if vi[v] != _VOL_RESERVOIR:
            _update_volume(v, vf, vi, vf[v, _VF_MASS] + dt * vf[v, _VF_QM],
                           vf[v, _VF_ENERGY] + dt * vf[v, _VF_QE],
                           _VF_MASS_S, _VF_ENERGY_S, _VF_P_S, _VF_T_S)
    # predicted level: boundary fluxes, corrector
    for e in range(n_ends):
        status = _end_flux(e, 1, pf, pi, cells, ef, ei, vf, vi, flows, state_row)
        if status != _OK:
            info[0] = e
            info[1] = flows[ei[e, _EI_FLOW]]
            return status, False
    if bad_pipe >= 0:
        info[0] = bad_pipe
        info[1] = np.nan
        return _STATE_BROKEN, False
    # from here on the step is committed
    status = _OK
    for p in range(n_pipes):
        n_cfl, n_bad = _corrector(p, dt, pf, pi, ef, state, fluxes, predicted,
                                  predicted_fluxes, new)
        if status == _OK and n_bad + n_cfl > 0:
            status = _STATE_BROKEN if n_bad > 0 else _CFL_BROKEN
            info[0] = p
            info[1] = np.nan if n_bad > 0 else _largest_wave_speed(p, pi, new)
    half_dt = 0.5 * dt
    for v in range(n_vols):
        inflow = half_dt * (vf[v, _VF_QM] + vf[v, _VF_QM_S])
        vf[v, _VF_MASS_IN] += inflow
        if vi[v] != _VOL_RESERVOIR:
            _update_volume(v, vf, vi, vf[v, _VF_MASS] + inflow,
                           vf[v, _VF_ENERGY] + half_dt * (vf[v, _VF_QE] + vf[v, _VF_QE_S]),
                           _VF_MASS, _VF_ENERGY, _VF_P, _VF_T)
    for e in range(n_ends):
        ef[e, _EF_MASS_OUT] += half_dt * (ef[e, _EF_Q] + ef[e, _EF_Q_S])
        ef[e, _EF_MASS_A] += half_dt * (ef[e, _EF_QA] + ef[e, _EF_QA_S])
        ef[e, _EF_MASS_B] += half_dt * (ef[e, _EF_QB] + ef[e, _EF_QB_S])
        if ei[e, _EI_FLOW] >= 0:      # prescribed over the step minus passed
            ef[e, _EF_BACKLOG] += dt * flows[ei[e, _EI_FLOW]] - half_dt * (ef[e, _EF_Q]
                                                                        + ef[e, _EF_Q_S])
        r = ei[e, _EI_REG]
        if r >= 0:
            target = _regulator_opening_target(ef[e, _EF_P], rf[r, _RF_SET], rf[r, _RF_BAND])
            rf[r, _RF_Y] = _regulator_opening_lag(rf[r, _RF_Y], target, dt, rf[r, _RF_TAU])
    return status, True


@njit(**_JIT)
def _largest_wave_speed(p, pi, state):
    rho, mom, ener, _ = state
    first = pi[p, _PI_FIRST]
    largest = 0.0
    for i in range(first, first + pi[p, _PI_CELLS]):
        r = rho[i]
        u = mom[i] / r
        pr = _G1 * (ener[i] - 0.5 * r * u * u)
        largest = max(largest, abs(u) + math.sqrt(max(_GAMMA * pr / r, 0.0)))
    return largest


@njit(**_JIT)
def _sample(probes, pf, pi, cells, state_row, ef, ei, vf, vi, flows, out):
    for j in range(probes.shape[0]):
        kind = probes[j, 0]
        index = probes[j, 1]
        if kind == _PROBE_END:
            _end_flux(index, 2, pf, pi, cells, ef, ei, vf, vi, flows, state_row)
            out[j, 0] = ef[index, _EF_P]
            out[j, 1] = ef[index, _EF_T]
        elif kind == _PROBE_VOLUME:
            out[j, 0] = vf[index, _VF_P]
            out[j, 1] = vf[index, _VF_T]
        else:
            r = cells[state_row, index]
            u = cells[state_row + 1, index] / r
            pr = _G1 * (cells[state_row + 2, index] - 0.5 * r * u * u)
            out[j, 0] = pr
            out[j, 1] = pr / (r * _R)


@njit(**_JIT)
def _advance_network(n_steps, dt, pf, pi, cells, rows, ef, ei, vf, vi, rf, flows,
                     per_step_flows, probes, sample_every, samples, info):
    """Advance ``n_steps`` steps; returns (status, steps done, samples taken).

    ``rows`` are the rows of ``cells`` as separate arrays. The state alternates between the
    buffers ``_C_RHO``.. and ``_C_RHO_N``.. from step to step and is left in the first.
    """
    if n_steps == 0:
        return _OK, 0, 0
    a = (rows[_C_RHO], rows[_C_MOM], rows[_C_ENER], rows[_C_P])
    b = (rows[_C_RHO_N], rows[_C_MOM_N], rows[_C_ENER_N], rows[_C_P_N])
    fluxes = (rows[_C_F2], rows[_C_F3], rows[_C_S2], rows[_C_S3])
    predicted = (rows[_C_RHO_S], rows[_C_MOM_S], rows[_C_ENER_S])
    predicted_fluxes = (rows[_C_F2_S], rows[_C_F3_S], rows[_C_S2_S], rows[_C_S3_S])
    status = _OK
    done = 0
    n_samples = 0
    for p in range(pf.shape[0]):
        n_cfl, n_bad = _level_fluxes(p, pf, pi, a, fluxes)
        if n_bad + n_cfl > 0 and status == _OK:
            status = _STATE_BROKEN if n_bad > 0 else _CFL_BROKEN
            info[0] = p
            info[1] = np.nan if n_bad > 0 else _largest_wave_speed(p, pi, a)
    while status == _OK and done < n_steps:
        row = flows[done] if per_step_flows else flows[0]
        if done % 2 == 0:
            status, committed = _network_step(dt, pf, pi, cells, _C_RHO, ef, ei, vf, vi, rf,
                                              row, info, a, fluxes, predicted,
                                              predicted_fluxes, b)
        else:
            status, committed = _network_step(dt, pf, pi, cells, _C_RHO_N, ef, ei, vf, vi, rf,
                                              row, info, b, fluxes, predicted,
                                              predicted_fluxes, a)
        if not committed:
            break
        done += 1
        if done % sample_every == 0:
            _sample(probes, pf, pi, cells, _C_RHO_N if done % 2 else _C_RHO, ef, ei, vf, vi,
                    row, samples[n_samples])
            n_samples += 1
        if done == n_steps:
            status = _OK                      # the next call checks the state again
    if done % 2:
        for k in range(cells.shape[1]):
            cells[_C_RHO, k] = cells[_C_RHO_N, k]
            cells[_C_MOM, k] = cells[_C_MOM_N, k]
            cells[_C_ENER, k] = cells[_C_ENER_N, k]
    return status, done, n_samples
