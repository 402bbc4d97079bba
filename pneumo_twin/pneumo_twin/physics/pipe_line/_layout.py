"""Packed-array layout and compile flags of the compiled pipe-network kernel.

Offers the gas constants the kernel uses (``_GAMMA``, ``_R``, ``_CV``, ``_CP`` and their
combinations), the numba flags ``_JIT``, and the slot constants naming the columns and rows of
the kernel's flat arrays: ``_C_*`` (cell rows), ``_PF_*``/``_PI_*`` (per pipe), ``_EF_*``/
``_EI_*`` (per pipe end), ``_VF_*`` (per volume), ``_RF_*`` (per regulator), status and probe
codes. numba does not check bounds: build arrays with the ``*_COLS``/``*_ROWS`` sizes here.
"""

import os

from pneumo_twin.physics.constants import (GAS_CONSTANT, HEAT_CAPACITY_RATIO,
                                           ISOBARIC_HEAT_CAPACITY, ISOCHORIC_HEAT_CAPACITY)

_GAMMA = HEAT_CAPACITY_RATIO
_R = GAS_CONSTANT
_CV = ISOCHORIC_HEAT_CAPACITY
_CP = ISOBARIC_HEAT_CAPACITY
_G1 = _GAMMA - 1.0
_HALF_G1 = 0.5 * _G1
_TWO_OVER_G1 = 2.0 / _G1


def _exponent(value):
    """An integer when ``value`` is one (gamma = 1.4 gives 5 and 7): numba then multiplies
    instead of calling ``pow``."""
    return int(round(value)) if abs(value - round(value)) < 1e-12 else value


_DENSITY_EXPONENT = _exponent(2.0 / _G1)            # rho_f / rho_c = (a' / a_c)^(2 / (gamma - 1))
_PRESSURE_EXPONENT = _exponent(2.0 * _GAMMA / _G1)  # p_f / p_c = (a' / a_c)^(2 gamma / (gamma - 1))
_SONIC_OUT = _G1 / (_GAMMA + 1.0)        # u_f = a_f = J (gamma - 1) / (gamma + 1)

# numba fast-math without the no-NaN / no-Inf assumptions (the blow-up monitor needs them).
# PNEUMO_TWIN_EXACT_MATH=1 compiles without it (IEEE order of every operation, whoever calls),
# for bit-for-bit comparisons of two routes through the same kernels; use it with its own
# NUMBA_CACHE_DIR.
_FASTMATH = (False if os.environ.get("PNEUMO_TWIN_EXACT_MATH") == "1"
             else {"nsz", "arcp", "contract", "afn", "reassoc"})
# The compiled kernel, without reference counting (numba's private ``_nrt`` option; the kernel
# allocates nothing): counting the references of its array arguments costs numba some 10 ns
# per array and call of a branching function, more than many of the kernel's functions take.
_JIT = dict(cache=True, fastmath=_FASTMATH, error_model="numpy", _nrt=False)

_FRICTION_CODES = {"none": 0, "blasius": 1, "haaland": 2}
_HEAT_CODES = {"adiabatic": 0, "convective": 1, "isothermal": 2}

# --- packed-array layout of the compiled network ----------------------------------------------
# cells[row, i]: the state (rho, rho u, rho E), the predicted state, the pressure, fluxes and
# sources of the state (F1 is the momentum), the other state buffer and its pressure (used within
# ``advance``), the fluxes and sources of the predicted state
(_C_RHO, _C_MOM, _C_ENER, _C_RHO_S, _C_MOM_S, _C_ENER_S, _C_P, _C_F2, _C_F3, _C_S2, _C_S3,
 _C_RHO_N, _C_MOM_N, _C_ENER_N, _C_P_N, _C_F2_S, _C_F3_S, _C_S2_S, _C_S3_S) = range(19)
_C_ROWS = 19
# pipe floats pf[p, col]; the last, the sum of the cell pressures, is kernel scratch
(_PF_DX, _PF_AREA, _PF_LAMBDA, _PF_FRIC_LAM, _PF_FRIC_TURB, _PF_TR_C0, _PF_TR_C1, _PF_G_LAM,
 _PF_G_TURB, _PF_RE_COEF, _PF_HAALAND_A, _PF_INV_2D, _PF_HEAT, _PF_TWALL, _PF_WAVE_LIMIT,
 _PF_KAPPA, _PF_PRESSURE_SUM) = range(17)
_PF_COLS = 17
# pipe ints pi[p, col]
_PI_FIRST, _PI_CELLS, _PI_FRICTION, _PI_HEAT = range(4)
_PI_COLS = 4
# end kinds (ei[e, _EI_KIND]); a junction end is a volume end on a junction node
_END_CLOSED, _END_VOLUME, _END_ORIFICE, _END_FLOW = range(4)
# end ints ei[e, col], e = 2 p (left end, x = 0) or 2 p + 1 (right end, x = L)
_EI_KIND, _EI_PIPE, _EI_VOL_A, _EI_VOL_B, _EI_FLOW, _EI_REG = range(6)
_EI_COLS = 6
# end floats ef[e, col]; a flow end's backlog is the prescribed mass its choked face could not
# pass yet [kg], and its backlog rate the backlog over a step [kg/s], demanded on top
(_EF_C_A, _EF_B_A, _EF_M_A, _EF_DPC_A, _EF_C_B, _EF_B_B, _EF_M_B, _EF_DPC_B, _EF_T_IN,
 _EF_F1, _EF_F2, _EF_F3, _EF_Q, _EF_QA, _EF_QB, _EF_Q_S, _EF_QA_S, _EF_QB_S, _EF_P, _EF_T,
 _EF_U, _EF_MASS_OUT, _EF_MASS_A, _EF_MASS_B, _EF_BACKLOG, _EF_BACKLOG_RATE) = range(26)
_EF_COLS = 26
# volume kinds and columns
_VOL_ADIABATIC, _VOL_ISOTHERMAL, _VOL_RESERVOIR = range(3)
(_VF_VOLUME, _VF_MASS, _VF_ENERGY, _VF_P, _VF_T, _VF_TWALL, _VF_MASS_S, _VF_ENERGY_S, _VF_P_S,
 _VF_T_S, _VF_QM, _VF_QE, _VF_QM_S, _VF_QE_S, _VF_MASS_IN) = range(15)
_VF_COLS = 15
# regulators rf[r, col]: opening y [-], set point [Pa], band [Pa], poppet time constant [s],
# supply and relief conductances [m^3/(s Pa)]
_RF_Y, _RF_SET, _RF_BAND, _RF_TAU, _RF_C_SUPPLY, _RF_C_RELIEF = range(6)
_RF_COLS = 6
# status codes
_OK, _CFL_BROKEN, _STATE_BROKEN, _FLOW_CHOKED = range(4)
# probes
_PROBE_END, _PROBE_VOLUME, _PROBE_CELL = range(3)


