"""Compiled boundary conditions of the pipe ends: face states, valve ways, end fluxes.

The characteristic boundary conditions of the package docstring (:mod:`pneumo_twin.physics.
pipe_line`): ``_face_state`` (the face on the simple wave through the end cell), ``_way_flow``
(an ISO 6358 way at the face), ``_face_residual`` and ``_solve_face`` (the face velocity that
matches the coupled element), and ``_end_flux`` (the face flux and the flows of one end, added
to the coupled volumes' rates).
"""

import math

from numba import njit

from pneumo_twin.physics.pipe_line._layout import (
    _C_RHO, _C_RHO_S, _CP, _DENSITY_EXPONENT, _EF_B_A, _EF_B_B, _EF_BACKLOG_RATE, _EF_C_A,
    _EF_C_B, _EF_DPC_A, _EF_DPC_B, _EF_F1, _EF_F2, _EF_F3, _EF_M_A, _EF_M_B, _EF_P, _EF_Q,
    _EF_Q_S, _EF_QA, _EF_QA_S, _EF_QB, _EF_QB_S, _EF_T, _EF_T_IN, _EF_U, _EI_FLOW, _EI_KIND,
    _EI_PIPE, _EI_VOL_A, _EI_VOL_B, _END_FLOW, _END_ORIFICE, _END_VOLUME, _G1, _GAMMA, _HALF_G1,
    _JIT, _OK, _PF_AREA, _PI_CELLS, _PI_FIRST, _PRESSURE_EXPONENT, _R, _SONIC_OUT, _TWO_OVER_G1,
    _VF_P, _VF_P_S, _VF_QE, _VF_QE_S, _VF_QM, _VF_QM_S, _VF_T, _VF_T_S)
from pneumo_twin.physics.valve_flow import LAMINAR_RATIO_GAP, _mass_flow

_FACE_VOLUME, _FACE_FLOW, _FACE_ORIFICE = range(3)


@njit(**_JIT)
def _face_state(u, rho_c, p_c, a_c, invariant, t_in):
    """Face pressure, density and temperature at outward face velocity ``u``.

    Pressure and velocity lie on the simple wave through the end cell (the outgoing
    characteristic, ``a' = (gamma - 1) / 2 (J - u)``, ``p_f = p_c (a' / a_c)^(2 gamma /
    (gamma - 1))``), which holds whatever gas sits at the face. The face gas is the cell gas
    (isentropic from it) for an outflow, the inflowing gas for an inflow: stagnation
    temperature ``t_in``, ``T_f = t_in - u^2 / (2 c_p)``.
    """
    ratio = _HALF_G1 * (invariant - u) / a_c
    p_f = p_c * ratio ** _PRESSURE_EXPONENT
    if u >= 0.0:
        rho_f = rho_c * ratio ** _DENSITY_EXPONENT
        t_f = p_f / (rho_f * _R)
    else:
        t_f = t_in - u * u * (0.5 / _CP)
        rho_f = p_f / (_R * t_f)
    return p_f, rho_f, t_f


@njit(**_JIT)
def _way_flow(c, b, m, dpc, p_face, t_face, p_ext, t_ext):
    """Outward flow (pipe face to external port) through one ISO 6358 way [kg/s]."""
    if c <= 0.0:
        return 0.0
    if p_face >= p_ext:
        return _mass_flow(p_face, p_ext, t_face, c, b, m, dpc, LAMINAR_RATIO_GAP)
    return -_mass_flow(p_ext, p_face, t_ext, c, b, m, dpc, LAMINAR_RATIO_GAP)


@njit(**_JIT)
def _face_residual(kind, u, rho_c, p_c, a_c, invariant, t_in, target, area, e, ef, pa, ta,
                   pb, tb):
    """A residual that increases with the outward face velocity u; its root is the face.

    - volume: ``p_vol(u) - p_wave(u)``, p_vol the volume pressure for an outflow, its
      isentropic stagnation-to-static expansion for an inflow;
    - flow: ``rho_f u - G`` (G the prescribed mass flux);
    - orifice: ``A rho_f u - q_ways(p_f, T_f)``.
    """
    p_f, rho_f, t_f = _face_state(u, rho_c, p_c, a_c, invariant, t_in)
    if kind == _FACE_VOLUME:
        if u >= 0.0:
            return pa - p_f
        return pa * math.sqrt((t_f / ta) ** _PRESSURE_EXPONENT) - p_f  # ^(gamma / (gamma - 1))
    if kind == _FACE_FLOW:
        return rho_f * u - target
    qa = _way_flow(ef[e, _EF_C_A], ef[e, _EF_B_A], ef[e, _EF_M_A], ef[e, _EF_DPC_A],
                   p_f, t_f, pa, ta)
    qb = _way_flow(ef[e, _EF_C_B], ef[e, _EF_B_B], ef[e, _EF_M_B], ef[e, _EF_DPC_B],
                   p_f, t_f, pb, tb)
    return area * rho_f * u - qa - qb


@njit(**_JIT)
def _solve_face(kind, u_guess, rho_c, p_c, a_c, invariant, t_in, target, area, e, ef, pa, ta,
                pb, tb):
    """Root of ``_face_residual`` between sonic inflow and sonic outflow.

    Bracketed from a warm start (the previous face velocity) and refined by the Illinois
    method. Returns the face velocity and a flag: 0, or -1/+1 when the root lies beyond sonic
    inflow/outflow and the face is clamped there (choked).
    """
    u_low = -math.sqrt(2.0 * _GAMMA * _R * t_in / (_GAMMA + 1.0))
    u_high = _SONIC_OUT * invariant
    u0 = min(max(u_guess, u_low), u_high)
    r0 = _face_residual(kind, u0, rho_c, p_c, a_c, invariant, t_in, target, area, e, ef, pa,
                        ta, pb, tb)
    if r0 == 0.0:
        return u0, 0
    step = 1e-3 * a_c + 0.05 * abs(u0)
    lo, r_lo, hi, r_hi = u0, r0, u0, r0
    if r0 > 0.0:                      # the root lies below u0
        while True:
            lo = max(hi - step, u_low)
            r_lo = _face_residual(kind, lo, rho_c, p_c, a_c, invariant, t_in, target, area, e,
                                  ef, pa, ta, pb, tb)
            if r_lo <= 0.0:
                break
            if lo <= u_low:
                return u_low, -1
            hi, r_hi = lo, r_lo
            step *= 4.0
    else:                             # the root lies above u0
        while True:
            hi = min(lo + step, u_high)
            r_hi = _face_residual(kind, hi, rho_c, p_c, a_c, invariant, t_in, target, area, e,
                                  ef, pa, ta, pb, tb)
            if r_hi >= 0.0:
                break
            if hi >= u_high:
                return u_high, 1
            lo, r_lo = hi, r_hi
            step *= 4.0
    if r_lo == 0.0:
        return lo, 0
    if r_hi == 0.0:
        return hi, 0
    tolerance = 1e-10 * a_c
    side = 0
    u = lo
    for _ in range(100):
        u = (lo * r_hi - hi * r_lo) / (r_hi - r_lo)
        r = _face_residual(kind, u, rho_c, p_c, a_c, invariant, t_in, target, area, e, ef, pa,
                           ta, pb, tb)
        if r == 0.0:
            break
        if r < 0.0:
            lo, r_lo = u, r
            if side == -1:
                r_hi *= 0.5
            side = -1
        else:
            hi, r_hi = u, r
            if side == 1:
                r_lo *= 0.5
            side = 1
        if hi - lo < tolerance:
            break
    return u, 0


@njit(**_JIT)
def _end_flux(e, stage, pf, pi, cells, ef, ei, vf, vi, flows, state_row=_C_RHO):
    """Face flux of pipe end ``e`` at ``stage`` (0: level n, 1: predicted, 2: probe only), the
    level-n state in the rows ``state_row``.. of ``cells``.

    Writes the x-direction face flux (stages 0, 1), the outward mass flows, the face pressure,
    temperature and velocity, and adds the flows to the coupled volumes' rates. A prescribed
    flow end demands its flow plus its backlog rate; beyond the choked capacity of the end the
    face is sonic and passes that capacity (``_network_step`` carries the rest as backlog).
    Returns a status code (``_OK``).
    """
    p = ei[e, _EI_PIPE]
    right = e & 1
    i = pi[p, _PI_FIRST] + right * (pi[p, _PI_CELLS] - 1)
    row = _C_RHO_S if stage == 1 else state_row
    rho_c = cells[row, i]
    mom_c = cells[row + 1, i]
    ener_c = cells[row + 2, i]
    normal = 1.0 if right else -1.0
    u_c = mom_c / rho_c
    p_c = _G1 * (ener_c - 0.5 * mom_c * u_c)
    a_c = math.sqrt(_GAMMA * p_c / rho_c)
    invariant = normal * u_c + _TWO_OVER_G1 * a_c
    area = pf[p, _PF_AREA]
    kind = ei[e, _EI_KIND]
    vp = _VF_P_S if stage == 1 else _VF_P
    vt = _VF_T_S if stage == 1 else _VF_T
    status = _OK
    u = 0.0
    flag = 0
    t_in = p_c / (rho_c * _R)
    qa = 0.0
    qb = 0.0
    va = ei[e, _EI_VOL_A]
    vb = ei[e, _EI_VOL_B]
    pa = 0.0
    ta = t_in
    pb = 0.0
    tb = t_in
    if va >= 0:
        pa = vf[va, vp]
        ta = vf[va, vt]
    if vb >= 0:
        pb = vf[vb, vp]
        tb = vf[vb, vt]
    if kind == _END_VOLUME:
        t_in = ta
        # outflow in closed form: the face at the volume pressure, isentropic from the cell
        u = invariant - _TWO_OVER_G1 * a_c * (pa / p_c) ** (_G1 / (2.0 * _GAMMA))
        if u > _SONIC_OUT * invariant:
            u = _SONIC_OUT * invariant                  # the pipe end chokes
        elif u < 0.0:                                   # inflow from the volume
            u, _ = _solve_face(_FACE_VOLUME, min(ef[e, _EF_U], 0.0), rho_c, p_c, a_c,
                               invariant, t_in, 0.0, area, e, ef, pa, ta, pb, tb)
            u = min(u, 0.0)
        p_f, rho_f, t_f = _face_state(u, rho_c, p_c, a_c, invariant, t_in)
        qa = area * rho_f * u
    elif kind == _END_ORIFICE:
        if vb >= 0 and pb > pa:
            t_in = tb
        else:
            t_in = ta
        if ef[e, _EF_C_A] > 0.0 or ef[e, _EF_C_B] > 0.0:
            u, _ = _solve_face(_FACE_ORIFICE, ef[e, _EF_U], rho_c, p_c, a_c, invariant, t_in,
                               0.0, area, e, ef, pa, ta, pb, tb)
        p_f, rho_f, t_f = _face_state(u, rho_c, p_c, a_c, invariant, t_in)
        qa = _way_flow(ef[e, _EF_C_A], ef[e, _EF_B_A], ef[e, _EF_M_A], ef[e, _EF_DPC_A],
                       p_f, t_f, pa, ta)
        qb = _way_flow(ef[e, _EF_C_B], ef[e, _EF_B_B], ef[e, _EF_M_B], ef[e, _EF_DPC_B],
                       p_f, t_f, pb, tb)
        q_pipe = area * rho_f * u
        q_ways = qa + qb
        if q_ways != 0.0:
            scale = q_pipe / q_ways       # 1 to round-off; the pipe rules when clamped (choked)
            qa *= scale
            qb *= scale
        else:
            qa = q_pipe
    elif kind == _END_FLOW:
        q = flows[ei[e, _EI_FLOW]] + ef[e, _EF_BACKLOG_RATE]
        t_in = ef[e, _EF_T_IN]
        if q != 0.0:
            u, flag = _solve_face(_FACE_FLOW, ef[e, _EF_U], rho_c, p_c, a_c, invariant, t_in,
                                  q / area, area, e, ef, pa, ta, pb, tb)
        p_f, rho_f, t_f = _face_state(u, rho_c, p_c, a_c, invariant, t_in)
        if q != 0.0 and flag != 0:
            q = area * rho_f * u            # the face is sonic: the pipe passes no more
        qa = q
    else:                                                # closed
        p_f, rho_f, t_f = _face_state(0.0, rho_c, p_c, a_c, invariant, t_in)
    ef[e, _EF_P] = p_f
    ef[e, _EF_T] = t_f
    ef[e, _EF_U] = u
    if stage == 2:
        return status
    h_out = _CP * t_f + 0.5 * u * u          # stagnation enthalpy leaving through the face
    ea = qa * (h_out if qa >= 0.0 else _CP * (ta if kind != _END_FLOW else t_in))
    eb = qb * (h_out if qb >= 0.0 else _CP * tb)
    q_out = qa + qb
    ef[e, _EF_F1] = normal * q_out / area
    ef[e, _EF_F2] = p_f + rho_f * u * u
    ef[e, _EF_F3] = normal * (ea + eb) / area
    if stage == 0:
        ef[e, _EF_Q] = q_out
        ef[e, _EF_QA] = qa
        ef[e, _EF_QB] = qb
        cq, ce = _VF_QM, _VF_QE
    else:
        ef[e, _EF_Q_S] = q_out
        ef[e, _EF_QA_S] = qa
        ef[e, _EF_QB_S] = qb
        cq, ce = _VF_QM_S, _VF_QE_S
    if kind == _END_VOLUME or kind == _END_ORIFICE:
        vf[va, cq] += qa
        vf[va, ce] += ea
        if vb >= 0:
            vf[vb, cq] += qb
            vf[vb, ce] += eb
    return status
