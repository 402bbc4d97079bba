"""1-D unsteady compressible flow in pneumatic lines, MacCormack scheme, and pipe networks.

Offers:

- Correlations: ``darcy_friction_factor`` (laminar 64/Re, Blasius or Haaland),
  ``air_dynamic_viscosity`` (Sutherland), ``sound_speed``.
- Stability: ``largest_stable_time_step`` (the CFL condition of the scheme).
- ``PipeNetwork``: pipes discretised with MacCormack's predictor-corrector scheme, coupled at
  their ends to 0-D volumes (vessels, junction nodes), fixed reservoirs (plant distribution,
  ambient), ISO 6358 valve ways, a relieving pressure regulator, another pipe (through a
  junction node), a closed end or a prescribed mass flow. The whole network is advanced by one
  compiled (numba) kernel, many steps per call.
- Constants: ``END_KINDS``, ``FRICTION_MODELS``, ``PIPE_HEAT_EXCHANGE_MODES``,
  ``DEFAULT_GRID_SPACING``, ``DEFAULT_TIME_STEP``, ``DEFAULT_CFL_MAX``, ``DEFAULT_DESIGN_MACH``,
  ``DEFAULT_ARTIFICIAL_VISCOSITY``.

Equations
---------
Conservation of mass, momentum and energy in a rigid pipe of diameter D and area A,
conservative variables ``U = (rho, rho u, rho E)``, ``E = e + u^2/2``, ``p = (gamma - 1) rho e``:

    dU/dt + dF/dx = S,     F = (rho u, rho u^2 + p, u (rho E + p)),
    S = (0, -f rho u |u| / (2 D), (4 h / D) (T_wall - T))

with the Darcy friction factor f (``darcy_friction_factor``) and a wall heat-transfer
coefficient h (adiabatic: h = 0; isothermal wall: the limit h -> inf, applied by holding
T = T_wall after each step). The friction does no work on a fixed wall, so it has no energy
term: its dissipation stays in the gas as internal energy.

MacCormack (1969), forward predictor and backward corrector, written in finite-volume form on
N cells of width dx (cell i between faces i and i+1, lambda = dt/dx):

    U*_i     = U_i - lambda (F(U_{i+1}) - F(U_i)) + dt S(U_i)
    U^{n+1}_i = (U_i + U*_i - lambda (F(U*_i) - F(U*_{i-1})) + dt S(U*_i)) / 2

i.e. the interior face i+1/2 carries the flux ``(F(U_{i+1}) + F(U*_i)) / 2``, second order in
space and time. At each pipe end the face flux of both stages comes from the boundary condition
(below), so the mass leaving the pipe through an end in a step,
``dt A (F_b^n + F_b*)_mass / 2``, is exactly the mass the coupled volume, reservoir or draw
receives in the same step (the volumes are advanced with the same two-stage Heun rule): mass is
conserved to round-off.

A small conservative artificial viscosity (Jameson, Schmidt and Turkel 1981, second-difference
term with a pressure switch) is added after each step for steep fronts (valve switching):

    U_i += d_{i+1/2} - d_{i-1/2},   d_{i+1/2} = eps_{i+1/2} (U_{i+1} - U_i),
    eps_{i+1/2} = min(kappa max(nu_i, nu_{i+1}) / (4 p_mean), 1/4),
    nu_i = |p_{i+1} - 2 p_i + p_{i-1}|

with the level-n pressures and p_mean the mean pressure of the pipe (the classical switch
divides by the local ``p_{i+1} + 2 p_i + p_{i-1}``; the pipe mean saves a division per cell
and differs little, pressures along one pipe differing by tens of per cent at most). It
vanishes on smooth flow (nu is second order in dx) and is interior-only, so it conserves mass,
momentum and energy. ``kappa`` defaults to ``DEFAULT_ARTIFICIAL_VISCOSITY``; 0 disables it.

Stability: ``(|u| + a) dt / dx <= CFL_max`` in every cell. ``PipeNetwork`` refuses a time
step that breaks it for the worst-case wave speed ``(1 + M_design) a(T_max)`` when it is built,
and checks the actual ``|u| + a`` of every cell before every step; a step that would break it
is refused (``DomainError`` naming the pipe, its wave speed and the largest stable step), the
state is left at the last good step.

Boundary conditions. The face pressure and velocity lie on the simple wave through the end cell
(the characteristic arriving from the interior, ``J = u_n + 2 a / (gamma - 1)`` with u_n the
outward velocity: ``p_f = p_c ((gamma - 1) (J - u_f) / (2 a_c))^(2 gamma / (gamma - 1))``);
the gas at the face is the cell's (isentropic from it) for an outflow and the inflowing gas
(its stagnation temperature, ``T_f = T0 - u_f^2 / (2 c_p)``) for an inflow, so that the entropy
of an inflow comes from its source (Benson 1982):

- closed end: u_f = 0 (reflection);
- prescribed mass flow q (positive out of the pipe, e.g. the draw of an actuation unit):
  ``rho_f u_f A = q``; refused (``DomainError``) beyond the choked capacity of the end;
- direct connection to a volume or reservoir (p_v, T_v): outflow at the face pressure p_v
  (sonic if the pipe end chokes); inflow isentropic from the stagnation state (p_v, T_v);
- ISO 6358 valve way(s) between the end and a volume or reservoir (paper Eq. 10-11): the face
  state and the way flow at that face pressure are solved together (a scalar root, Illinois
  method), which keeps the stiff valve characteristic near zero pressure difference stable;
- relieving pressure regulator: two such ways, supply from a reservoir and relief to the
  ambient, with the opening of :mod:`pneumo_twin.physics.regulator` (first-order poppet, held
  over a step and advanced with the face pressure at its end);
- junction of pipes: their ends connected to a small junction node (a 0-D volume, by default
  half a cell of each joined pipe).

Notes
-----
Perfect gas, constant specific heats (R, gamma of :mod:`pneumo_twin.physics.constants`);
friction and heat transfer by quasi-steady correlations; the viscosity of each pipe is
Sutherland's at its wall temperature (constant along the pipe). Pressures absolute [Pa].
The compiled kernel is built with fast-math flags except ``nnan``/``ninf``, so that a NaN state
is still detected by the monitor, and without numba's reference counting (it allocates
nothing). Blasius is valid for 4000 < Re < 1e5; above, it under-predicts f of a smooth tube
(about 8 % at Re = 4e5, a 8 mm supply pipe passing 40 g/s); Haaland, with roughness, is
offered; it costs a logarithm per cell and stage.

References
----------
R. W. MacCormack, "The effect of viscosity in hypervelocity impact cratering", AIAA Paper
69-354, 1969. J. D. Anderson, "Computational Fluid Dynamics: The Basics with Applications",
McGraw-Hill 1995, ch. 6-7 (MacCormack's scheme, artificial viscosity). A. Jameson, W. Schmidt,
E. Turkel, AIAA Paper 81-1259, 1981. R. S. Benson, "The Thermodynamics and Gas Dynamics of
Internal-Combustion Engines", Vol. 1, Clarendon 1982 (characteristic boundary conditions of
pipes with valves and volumes). S. E. Haaland, J. Fluids Eng. 105 (1983) 89-90.
The paper, Section 4.2 (10 mm grid, 2e-5 s step) and refs. 47-50 (transmission lines).
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.constants import (GAS_CONSTANT, HEAT_CAPACITY_RATIO,
                                           ISOBARIC_HEAT_CAPACITY, ISOCHORIC_HEAT_CAPACITY)
from pneumo_twin.physics.regulator import _opening_target
from pneumo_twin.physics.valve_flow import LAMINAR_RATIO_GAP, _mass_flow, check_valve_way
from pneumo_twin.physics.vessel import _vessel_pressure, _vessel_temperature

__all__ = [
    "END_KINDS", "FRICTION_MODELS", "PIPE_HEAT_EXCHANGE_MODES", "DEFAULT_GRID_SPACING",
    "DEFAULT_TIME_STEP", "DEFAULT_CFL_MAX", "DEFAULT_DESIGN_MACH",
    "DEFAULT_ARTIFICIAL_VISCOSITY", "darcy_friction_factor", "air_dynamic_viscosity",
    "sound_speed", "largest_stable_time_step", "PipeNetwork", "NetworkSamples",
]

DEFAULT_GRID_SPACING = 0.01
"""Grid spacing of the paper's extended model (Section 4.2) [m]."""

DEFAULT_TIME_STEP = 2e-5
"""Time step of the paper's extended model (Section 4.2) [s]."""

DEFAULT_CFL_MAX = 1.0
"""Largest Courant number (|u| + a) dt / dx accepted: MacCormack's linear stability limit [-]."""

DEFAULT_DESIGN_MACH = 0.3
"""Flow Mach number allowed for in the build-time CFL check, ``|u| <= M a`` [-]."""

DEFAULT_ARTIFICIAL_VISCOSITY = 0.5
"""Coefficient kappa of the pressure-switched artificial viscosity [-]."""

FRICTION_MODELS = ("none", "blasius", "haaland")
"""Wall-friction models: none; laminar 64/Re with Blasius or Haaland above Re = 4000."""

PIPE_HEAT_EXCHANGE_MODES = ("adiabatic", "convective", "isothermal")
"""Heat exchange with the wall: none, h (T_wall - T) per wall area, or T held at T_wall."""

END_KINDS = ("closed", "volume", "orifice", "regulator", "flow", "junction")
"""What a pipe end may be coupled to."""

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

_RE_LAMINAR = 2300.0
_RE_TURBULENT = 4000.0
_BLASIUS = 0.3164

_SUTHERLAND_MU_REF = 1.716e-5   # [Pa s] at 273.15 K
_SUTHERLAND_T_REF = 273.15
_SUTHERLAND_S = 110.4

# numba fast-math without the no-NaN / no-Inf assumptions (the blow-up monitor needs them).
_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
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
# end floats ef[e, col]
(_EF_C_A, _EF_B_A, _EF_M_A, _EF_DPC_A, _EF_C_B, _EF_B_B, _EF_M_B, _EF_DPC_B, _EF_T_IN,
 _EF_F1, _EF_F2, _EF_F3, _EF_Q, _EF_QA, _EF_QB, _EF_Q_S, _EF_QA_S, _EF_QB_S, _EF_P, _EF_T,
 _EF_U, _EF_MASS_OUT, _EF_MASS_A, _EF_MASS_B) = range(24)
_EF_COLS = 24
# volume kinds and columns
_VOL_ADIABATIC, _VOL_ISOTHERMAL, _VOL_RESERVOIR = range(3)
(_VF_VOLUME, _VF_MASS, _VF_ENERGY, _VF_P, _VF_T, _VF_TWALL, _VF_MASS_S, _VF_ENERGY_S, _VF_P_S,
 _VF_T_S, _VF_QM, _VF_QE, _VF_QM_S, _VF_QE_S, _VF_MASS_IN) = range(15)
_VF_COLS = 15
# regulators rf[r, col]
_RF_Y, _RF_SET, _RF_BAND, _RF_LAG, _RF_C_SUPPLY, _RF_C_RELIEF = range(6)
_RF_COLS = 6
# status codes
_OK, _CFL_BROKEN, _STATE_BROKEN, _FLOW_CHOKED = range(4)
# probes
_PROBE_END, _PROBE_VOLUME, _PROBE_CELL = range(3)


# --- correlations ---------------------------------------------------------------------------

def air_dynamic_viscosity(temperature):
    """Dynamic viscosity of air by Sutherland's law.

    Parameters
    ----------
    temperature : float
        Temperature T [K], > 0.

    Returns
    -------
    float
        mu [Pa s]: ``mu_ref (T / T_ref)^1.5 (T_ref + S) / (T + S)``, mu_ref = 1.716e-5 Pa s,
        T_ref = 273.15 K, S = 110.4 K.

    Examples
    --------
    >>> round(air_dynamic_viscosity(293.15) * 1e6, 2)
    18.13
    """
    if not temperature > 0.0:
        raise DomainError("temperature", temperature, "> 0 K")
    return (_SUTHERLAND_MU_REF * (temperature / _SUTHERLAND_T_REF) ** 1.5
            * (_SUTHERLAND_T_REF + _SUTHERLAND_S) / (temperature + _SUTHERLAND_S))


def sound_speed(temperature):
    """Speed of sound of air, ``a = sqrt(gamma R T)`` [m/s].

    Parameters
    ----------
    temperature : float or ndarray
        Temperature T [K].

    Returns
    -------
    float or ndarray
        a [m/s].

    Examples
    --------
    >>> round(sound_speed(293.15), 1)
    343.2
    """
    result = np.sqrt(_GAMMA * _R * np.asarray(temperature, dtype=float))
    return float(result) if result.ndim == 0 else result


def _turbulent_friction_factor(reynolds, relative_roughness, model):
    if model == "blasius":
        return _BLASIUS / math.sqrt(math.sqrt(reynolds))
    term = (relative_roughness / 3.7) ** 1.11 + 6.9 / reynolds
    return 1.0 / (1.8 * math.log10(term)) ** 2


def darcy_friction_factor(reynolds, relative_roughness=0.0, model="blasius"):
    """Darcy friction factor of a circular pipe.

    Parameters
    ----------
    reynolds : float
        Reynolds number ``Re = rho |u| D / mu`` [-], >= 0.
    relative_roughness : float
        Wall roughness over diameter, epsilon / D [-] (Haaland only).
    model : {"blasius", "haaland"}
        Turbulent correlation: Blasius ``0.3164 Re^-0.25`` (smooth pipe) or Haaland
        ``1/sqrt(f) = -1.8 log10((epsilon/D/3.7)^1.11 + 6.9/Re)``.

    Returns
    -------
    float
        f [-]: ``64/Re`` below Re = 2300, the turbulent correlation above Re = 4000, linear in
        Re in between (continuous); ``inf`` at Re = 0.

    Notes
    -----
    The kernel evaluates the same function cell by cell (without ``pow``: Re^0.25 from square
    roots or a Newton iteration), as the momentum sink ``f rho u |u| / (2 D)``; in the laminar
    branch that is ``32 mu u / D^2``, finite at u = 0.

    Examples
    --------
    >>> round(darcy_friction_factor(1.0e3), 4)
    0.064
    >>> round(darcy_friction_factor(1.0e5), 5)
    0.01779
    """
    if model not in ("blasius", "haaland"):
        raise DomainError("model", model, "one of blasius, haaland")
    if not reynolds >= 0.0:
        raise DomainError("reynolds", reynolds, ">= 0")
    if reynolds == 0.0:
        return math.inf
    if reynolds < _RE_LAMINAR:
        return 64.0 / reynolds
    if reynolds >= _RE_TURBULENT:
        return _turbulent_friction_factor(reynolds, relative_roughness, model)
    f_low = 64.0 / _RE_LAMINAR
    f_high = _turbulent_friction_factor(_RE_TURBULENT, relative_roughness, model)
    return f_low + (f_high - f_low) * (reynolds - _RE_LAMINAR) / (_RE_TURBULENT - _RE_LAMINAR)


def largest_stable_time_step(grid_spacing, wave_speed, cfl_max=DEFAULT_CFL_MAX):
    """Largest time step allowed by the CFL condition ``(|u| + a) dt / dx <= CFL_max``.

    Parameters
    ----------
    grid_spacing : float
        Cell width dx [m].
    wave_speed : float
        Largest characteristic speed |u| + a [m/s].
    cfl_max : float
        Largest Courant number [-].

    Returns
    -------
    float
        ``CFL_max dx / (|u| + a)`` [s].

    Examples
    --------
    The paper's grid at rest at 20 degC: 10 mm / 343.2 m/s.

    >>> round(largest_stable_time_step(0.01, sound_speed(293.15)) * 1e5, 3)
    2.913
    """
    if not wave_speed > 0.0:
        raise DomainError("wave_speed", wave_speed, "> 0 m/s")
    return float(cfl_max * grid_spacing / wave_speed)


# --- compiled kernel: face states of the pipe ends ------------------------------------------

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
    temperature and velocity, and adds the flows to the coupled volumes' rates.
    Returns a status code (``_FLOW_CHOKED`` when a prescribed flow exceeds the choked capacity).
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
        q = flows[ei[e, _EI_FLOW]]
        t_in = ef[e, _EF_T_IN]
        if q != 0.0:
            u, flag = _solve_face(_FACE_FLOW, ef[e, _EF_U], rho_c, p_c, a_c, invariant, t_in,
                                  q / area, area, e, ef, pa, ta, pb, tb)
            if flag != 0:
                status = _FLOW_CHOKED
        p_f, rho_f, t_f = _face_state(u, rho_c, p_c, a_c, invariant, t_in)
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


# --- compiled kernel: the MacCormack stages -------------------------------------------------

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
        r = ei[e, _EI_REG]
        if r >= 0:
            target = _opening_target(ef[e, _EF_P], rf[r, _RF_SET], rf[r, _RF_BAND])
            rf[r, _RF_Y] = target + (rf[r, _RF_Y] - target) * rf[r, _RF_LAG]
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


# --- the network object ---------------------------------------------------------------------

@dataclass(frozen=True)
class NetworkSamples:
    """Probe samples taken by :meth:`PipeNetwork.advance`.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Sample times [s], at the end of the sampled steps.
    pressure : ndarray, shape (n_probes, n)
        Pressure at each probe, absolute [Pa].
    temperature : ndarray, shape (n_probes, n)
        Temperature at each probe [K].
    """

    time: np.ndarray
    pressure: np.ndarray
    temperature: np.ndarray


_SIDES = {"left": 0, "right": 1}


def _positive(name, value, unit):
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
        raise DomainError(name, value, f"> 0 {unit}")
    return float(value)


def _non_negative(name, value, unit):
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value >= 0):
        raise DomainError(name, value, f">= 0 {unit}")
    return float(value)


def _choice(name, value, choices):
    if value not in choices:
        raise DomainError(name, value, "one of " + ", ".join(choices))
    return value


class PipeNetwork:
    """Pipes (MacCormack), 0-D volumes, reservoirs, valve ways and regulators, advanced together.

    Build the topology with ``add_*``/``connect_*``/``join``, optionally ``add_probe``, then
    ``advance``. Every pipe end not connected is closed. The topology is frozen by ``build()``
    (called by the first ``advance``), which also checks the time step against the CFL
    condition of every pipe.

    Parameters
    ----------
    time_step : float
        Time step dt [s] (the paper: 2e-5 s).
    cfl_max : float
        Largest Courant number ``(|u| + a) dt / dx`` accepted [-].
    design_mach : float
        Flow Mach number M allowed for in the build-time check: a pipe is refused when
        ``(1 + M) a(T_max) dt / dx > cfl_max`` [-].
    max_operating_temperature : float, optional
        T_max of the build-time check [K]; default: the highest temperature given to the
        network (initial, wall, reservoir and inflow temperatures).
    artificial_viscosity : float
        Coefficient kappa of the pressure-switched artificial viscosity [-], 0 to disable.

    Notes
    -----
    The scheme, its boundary conditions and its conservation properties are described in the
    module docstring. Cell ``i`` of a pipe of length L with N cells spans
    ``[i L/N, (i+1) L/N]``; the requested grid spacing is rounded to divide L exactly.
    """

    def __init__(self, time_step=DEFAULT_TIME_STEP, *, cfl_max=DEFAULT_CFL_MAX,
                 design_mach=DEFAULT_DESIGN_MACH, max_operating_temperature=None,
                 artificial_viscosity=DEFAULT_ARTIFICIAL_VISCOSITY):
        self.time_step = _positive("time_step", time_step, "s")
        self.cfl_max = _positive("cfl_max", cfl_max, "")
        self.design_mach = _non_negative("design_mach", design_mach, "")
        if max_operating_temperature is not None:
            _positive("max_operating_temperature", max_operating_temperature, "K")
        self.max_operating_temperature = max_operating_temperature
        self.artificial_viscosity = _non_negative("artificial_viscosity", artificial_viscosity,
                                                  "")
        self.time = 0.0
        self.step_count = 0
        self._pipes = []
        self._pipe_index = {}
        self._volumes = []
        self._volume_index = {}
        self._ends = {}
        self._regulators = []
        self._flow_ends = []
        self._probes = []
        self._built = False

    # -- topology ---------------------------------------------------------------------------

    def _require_open(self):
        if self._built:
            raise DomainError("network", "built", "not yet built: the topology is frozen by "
                                                  "build() and the first advance()")

    def add_pipe(self, name, length, inner_diameter, *, grid_spacing=DEFAULT_GRID_SPACING,
                 roughness=1.5e-6, friction="blasius", heat_exchange="adiabatic",
                 heat_transfer_coefficient=0.0, wall_temperature=293.15,
                 initial_pressure=101325.0, initial_temperature=293.15, initial_velocity=0.0):
        """Add a pipe discretised in ``round(length / grid_spacing)`` cells (at least 3).

        Parameters
        ----------
        name : str
            Unique pipe name, used in errors.
        length : float
            Pipe length L [m].
        inner_diameter : float
            Inner diameter D [m].
        grid_spacing : float
            Requested cell width dx [m].
        roughness : float
            Absolute wall roughness epsilon [m] (Haaland friction only).
        friction : {"blasius", "haaland", "none"}
            Wall-friction model (``darcy_friction_factor``).
        heat_exchange : {"adiabatic", "convective", "isothermal"}
            Wall heat exchange; "convective" uses ``heat_transfer_coefficient``.
        heat_transfer_coefficient : float
            Wall heat-transfer coefficient h [W/(m^2 K)].
        wall_temperature : float
            Wall temperature T_wall [K]; also sets the viscosity (Sutherland).
        initial_pressure : float
            Initial uniform pressure, absolute [Pa].
        initial_temperature : float
            Initial uniform temperature [K].
        initial_velocity : float
            Initial uniform velocity along +x [m/s].

        Returns
        -------
        str
            The pipe name.
        """
        self._require_open()
        if name in self._pipe_index:
            raise DomainError("name", name, "a pipe name not used yet")
        length = _positive(f"{name}.length", length, "m")
        diameter = _positive(f"{name}.inner_diameter", inner_diameter, "m")
        dx_requested = _positive(f"{name}.grid_spacing", grid_spacing, "m")
        cells = max(3, int(round(length / dx_requested)))
        spec = dict(
            name=name, length=length, diameter=diameter, cells=cells, dx=length / cells,
            roughness=_non_negative(f"{name}.roughness", roughness, "m"),
            friction=_choice(f"{name}.friction", friction, FRICTION_MODELS),
            heat_exchange=_choice(f"{name}.heat_exchange", heat_exchange,
                                  PIPE_HEAT_EXCHANGE_MODES),
            h=_non_negative(f"{name}.heat_transfer_coefficient", heat_transfer_coefficient,
                            "W/(m^2 K)"),
            wall_temperature=_positive(f"{name}.wall_temperature", wall_temperature, "K"),
            p0=_positive(f"{name}.initial_pressure", initial_pressure, "Pa"),
            t0=_positive(f"{name}.initial_temperature", initial_temperature, "K"),
            u0=float(initial_velocity),
        )
        self._pipe_index[name] = len(self._pipes)
        self._pipes.append(spec)
        return name

    def _add_volume(self, name, kind, volume, pressure, temperature, wall_temperature):
        self._require_open()
        if name in self._volume_index:
            raise DomainError("name", name, "a volume name not used yet")
        self._volume_index[name] = len(self._volumes)
        self._volumes.append(dict(name=name, kind=kind, volume=volume, p0=pressure,
                                  t0=temperature, wall_temperature=wall_temperature))
        return name

    def add_volume(self, name, volume, *, heat_exchange="isothermal", initial_pressure=101325.0,
                   initial_temperature=293.15, wall_temperature=None):
        """Add a rigid 0-D volume (a vessel), adiabatic or isothermal.

        Parameters
        ----------
        name : str
            Unique volume name.
        volume : float
            Internal volume V [m^3].
        heat_exchange : {"isothermal", "adiabatic"}
            Heat-exchange limit (:mod:`pneumo_twin.physics.vessel`).
        initial_pressure : float
            Initial pressure, absolute [Pa].
        initial_temperature : float
            Initial temperature [K].
        wall_temperature : float, optional
            Temperature held when isothermal [K]; default ``initial_temperature``.

        Returns
        -------
        str
            The volume name.
        """
        kind = {"adiabatic": _VOL_ADIABATIC, "isothermal": _VOL_ISOTHERMAL}[
            _choice(f"{name}.heat_exchange", heat_exchange, ("adiabatic", "isothermal"))]
        t0 = _positive(f"{name}.initial_temperature", initial_temperature, "K")
        wall = t0 if wall_temperature is None else _positive(f"{name}.wall_temperature",
                                                             wall_temperature, "K")
        if kind == _VOL_ISOTHERMAL:
            t0 = wall
        return self._add_volume(name, kind, _positive(f"{name}.volume", volume, "m^3"),
                                _positive(f"{name}.initial_pressure", initial_pressure, "Pa"),
                                t0, wall)

    def add_reservoir(self, name, pressure, temperature):
        """Add a reservoir of fixed pressure and temperature (plant distribution, ambient).

        Parameters
        ----------
        name : str
            Unique volume name.
        pressure : float
            Pressure, absolute [Pa].
        temperature : float
            Temperature [K].

        Returns
        -------
        str
            The reservoir name; ``reservoir_outflow_mass(name)`` counts what it delivers.
        """
        return self._add_volume(name, _VOL_RESERVOIR, math.inf,
                                _positive(f"{name}.pressure", pressure, "Pa"),
                                _positive(f"{name}.temperature", temperature, "K"),
                                float(temperature))

    def _end_key(self, pipe, side):
        if pipe not in self._pipe_index:
            raise DomainError("pipe", pipe, "the name of a pipe of the network")
        key = (self._pipe_index[pipe], _SIDES[_choice("side", side, tuple(_SIDES))])
        if key in self._ends:
            raise DomainError(f"{pipe}.{side}", self._ends[key]["kind"], "an end not yet "
                                                                         "connected")
        return key

    def _volume(self, name):
        if name not in self._volume_index:
            raise DomainError("volume", name, "the name of a volume or reservoir of the network")
        return self._volume_index[name]

    def connect_volume(self, pipe, side, volume):
        """Open a pipe end directly into a volume or reservoir (no restriction).

        Parameters
        ----------
        pipe : str
            Pipe name.
        side : {"left", "right"}
            The end at x = 0 or at x = L.
        volume : str
            Volume or reservoir name.
        """
        self._require_open()
        key = self._end_key(pipe, side)
        self._ends[key] = dict(kind="volume", vol_a=self._volume(volume))

    def connect_orifice(self, pipe, side, volume, sonic_conductance, critical_pressure_ratio,
                        subsonic_index=0.5, cracking_pressure=0.0):
        """Connect a pipe end to a volume or reservoir through an ISO 6358 valve way.

        Parameters
        ----------
        pipe : str
            Pipe name.
        side : {"left", "right"}
            The end at x = 0 or at x = L.
        volume : str
            Volume or reservoir name.
        sonic_conductance : float
            C [m^3/(s Pa)].
        critical_pressure_ratio : float
            b [-].
        subsonic_index : float
            m [-].
        cracking_pressure : float
            dp_c [Pa], both directions.
        """
        self._require_open()
        key = self._end_key(pipe, side)
        check_valve_way(f"{pipe}.{side}", sonic_conductance, critical_pressure_ratio,
                        subsonic_index, cracking_pressure)
        self._ends[key] = dict(kind="orifice", vol_a=self._volume(volume),
                               way_a=(sonic_conductance, critical_pressure_ratio,
                                      subsonic_index, cracking_pressure))

    def connect_regulator(self, pipe, side, *, supply, relief, set_pressure, sonic_conductance,
                          critical_pressure_ratio, relief_sonic_conductance, proportional_band,
                          time_constant, subsonic_index=0.5, initial_opening=0.0):
        """Feed a pipe end through a relieving pressure regulator.

        Parameters
        ----------
        pipe : str
            Pipe name (the regulator outlet is its end).
        side : {"left", "right"}
            The end at x = 0 or at x = L.
        supply : str
            Reservoir or volume at the regulator inlet (plant distribution p_d).
        relief : str
            Reservoir the relief way vents to (ambient).
        set_pressure, sonic_conductance, critical_pressure_ratio, relief_sonic_conductance, \
proportional_band, time_constant, subsonic_index
            The regulator of :mod:`pneumo_twin.physics.regulator` ([Pa], [m^3/(s Pa)], [-],
            [m^3/(s Pa)], [Pa], [s], [-]).
        initial_opening : float
            Poppet opening y at t = 0, in [-1, 1] [-].
        """
        self._require_open()
        key = self._end_key(pipe, side)
        check_valve_way("regulator", sonic_conductance, critical_pressure_ratio, subsonic_index)
        check_valve_way("regulator.relief", relief_sonic_conductance, critical_pressure_ratio,
                        subsonic_index)
        regulator = dict(set_pressure=_positive("regulator.set_pressure", set_pressure, "Pa"),
                         band=_positive("regulator.proportional_band", proportional_band, "Pa"),
                         tau=_positive("regulator.time_constant", time_constant, "s"),
                         c_supply=float(sonic_conductance),
                         c_relief=float(relief_sonic_conductance), y0=float(initial_opening))
        if not -1.0 <= regulator["y0"] <= 1.0:
            raise DomainError("regulator.initial_opening", initial_opening, "in [-1, 1]")
        self._regulators.append(regulator)
        way = (0.0, critical_pressure_ratio, subsonic_index, 0.0)
        self._ends[key] = dict(kind="orifice", vol_a=self._volume(supply),
                               vol_b=self._volume(relief), way_a=way, way_b=way,
                               regulator=len(self._regulators) - 1)

    def connect_flow(self, pipe, side, *, inflow_temperature=293.15):
        """Prescribe the mass flow through a pipe end (given to ``advance``).

        Parameters
        ----------
        pipe : str
            Pipe name.
        side : {"left", "right"}
            The end at x = 0 or at x = L.
        inflow_temperature : float
            Stagnation temperature of a negative (into the pipe) flow [K].

        Returns
        -------
        int
            Column of this flow in the ``flows`` of ``advance``; positive flow LEAVES the pipe.
        """
        self._require_open()
        key = self._end_key(pipe, side)
        self._ends[key] = dict(kind="flow", flow=len(self._flow_ends),
                               t_in=_positive("inflow_temperature", inflow_temperature, "K"))
        self._flow_ends.append(key)
        return len(self._flow_ends) - 1

    def join(self, *ends, volume=None, name=None):
        """Join pipe ends at a junction node (a small adiabatic 0-D volume).

        Parameters
        ----------
        *ends : (str, str)
            Two or more ``(pipe, side)`` pairs.
        volume : float, optional
            Node volume [m^3]; default half a cell of each joined pipe, the least that keeps
            the explicit node update stable at CFL <= 1.
        name : str, optional
            Node name; default ``"junction:" + pipe names``.

        Returns
        -------
        str
            The node (volume) name.
        """
        self._require_open()
        if len(ends) < 2:
            raise DomainError("ends", len(ends), ">= 2 (pipe, side) pairs")
        keys = [self._end_key(pipe, side) for pipe, side in ends]
        specs = [self._pipes[k[0]] for k in keys]
        if volume is None:
            volume = sum(0.5 * math.pi / 4 * s["diameter"] ** 2 * s["dx"] for s in specs)
        name = name or "junction:" + "+".join(s["name"] for s in specs)
        node = self.add_volume(name, volume, heat_exchange="adiabatic",
                               initial_pressure=float(np.mean([s["p0"] for s in specs])),
                               initial_temperature=float(np.mean([s["t0"] for s in specs])))
        for key in keys:
            self._ends[key] = dict(kind="volume", vol_a=self._volume_index[node],
                                   junction=True)
        return node

    def add_probe(self, kind, name, side_or_index=None):
        """Sample a pressure and temperature at every ``sample_every`` steps of ``advance``.

        Parameters
        ----------
        kind : {"end", "volume", "cell"}
            A pipe end face (``name`` a pipe, ``side_or_index`` "left"/"right"), a volume
            (``name``), or a cell (``name`` a pipe, ``side_or_index`` the cell index).
        name : str
            Pipe or volume name.
        side_or_index : str or int
            See ``kind``.

        Returns
        -------
        int
            Row of this probe in the samples.
        """
        self._require_open()
        if kind == "end":
            if name not in self._pipe_index:
                raise DomainError("pipe", name, "the name of a pipe of the network")
            p = self._pipe_index[name]
            self._probes.append((_PROBE_END, 2 * p + _SIDES[_choice("side", side_or_index,
                                                                   tuple(_SIDES))]))
        elif kind == "volume":
            self._probes.append((_PROBE_VOLUME, self._volume(name)))
        elif kind == "cell":
            if name not in self._pipe_index:
                raise DomainError("pipe", name, "the name of a pipe of the network")
            spec = self._pipes[self._pipe_index[name]]
            if not (isinstance(side_or_index, (int, np.integer))
                    and 0 <= side_or_index < spec["cells"]):
                raise DomainError("cell", side_or_index, f"an index in [0, {spec['cells']})")
            self._probes.append((_PROBE_CELL, (self._pipe_index[name], int(side_or_index))))
        else:
            _choice("kind", kind, ("end", "volume", "cell"))
        return len(self._probes) - 1

    # -- build ------------------------------------------------------------------------------

    def _temperatures(self):
        temps = [s["t0"] for s in self._pipes] + [s["wall_temperature"] for s in self._pipes]
        temps += [v["t0"] for v in self._volumes] + [v["wall_temperature"] for v in self._volumes]
        temps += [spec["t_in"] for spec in self._ends.values() if "t_in" in spec]
        return temps

    def worst_case_wave_speed(self):
        """``(wave speed [m/s], T_max [K])`` of the build-time CFL check,
        ``(1 + M_design) a(T_max)``."""
        t_max = self.max_operating_temperature or max(self._temperatures())
        return (1.0 + self.design_mach) * float(sound_speed(t_max)), t_max

    def build(self):
        """Freeze the topology, pack the compiled arrays and check the CFL condition.

        Raises
        ------
        DomainError
            ``<pipe>.time_step`` when the time step exceeds the largest stable step of a pipe
            for the worst-case wave speed; the message names the pipe, its wave speed and the
            largest stable step.
        """
        if self._built:
            return
        if not self._pipes:
            raise DomainError("pipes", 0, ">= 1 pipe")
        dt = self.time_step
        wave, t_max = self.worst_case_wave_speed()
        for spec in self._pipes:
            dt_max = largest_stable_time_step(spec["dx"], wave, self.cfl_max)
            if dt > dt_max:
                raise DomainError(
                    f"{spec['name']}.time_step", dt,
                    f"<= {dt_max:.4g} s, the largest stable step of pipe '{spec['name']}' "
                    f"(dx = {spec['dx']:.4g} m, worst-case wave speed |u| + a = {wave:.1f} m/s "
                    f"at T = {t_max:.1f} K and Mach {self.design_mach:g}, CFL <= "
                    f"{self.cfl_max:g})")
        n_pipes = len(self._pipes)
        self._first = np.cumsum([0] + [s["cells"] for s in self._pipes])
        n_cells = int(self._first[-1])
        pf = np.zeros((n_pipes, _PF_COLS))
        pi = np.zeros((n_pipes, _PI_COLS), dtype=np.int64)
        cells = np.zeros((_C_ROWS, n_cells))
        for p, s in enumerate(self._pipes):
            d = s["diameter"]
            mu = air_dynamic_viscosity(s["wall_temperature"])
            model = "haaland" if s["friction"] == "haaland" else "blasius"
            f_4000 = darcy_friction_factor(_RE_TURBULENT, s["roughness"] / d, model)
            pf[p] = 0.0
            pf[p, _PF_DX] = s["dx"]
            pf[p, _PF_AREA] = math.pi / 4.0 * d * d
            pf[p, _PF_LAMBDA] = dt / s["dx"]
            slope = (f_4000 - 64.0 / _RE_LAMINAR) / (_RE_TURBULENT - _RE_LAMINAR)
            pf[p, _PF_FRIC_LAM] = 32.0 * mu / (d * d)
            pf[p, _PF_FRIC_TURB] = _BLASIUS / (2.0 * d) * (mu / d) ** 0.25
            pf[p, _PF_TR_C0] = (64.0 / _RE_LAMINAR - slope * _RE_LAMINAR) / (2.0 * d)
            pf[p, _PF_TR_C1] = slope * (d / mu) / (2.0 * d)
            pf[p, _PF_G_LAM] = _RE_LAMINAR * mu / d
            pf[p, _PF_G_TURB] = _RE_TURBULENT * mu / d
            pf[p, _PF_INV_2D] = 0.5 / d
            pf[p, _PF_RE_COEF] = d / mu
            pf[p, _PF_HEAT] = 4.0 * s["h"] / d if s["heat_exchange"] == "convective" else 0.0
            pf[p, _PF_TWALL] = s["wall_temperature"]
            pf[p, _PF_WAVE_LIMIT] = self.cfl_max * s["dx"] / dt
            pf[p, _PF_HAALAND_A] = (s["roughness"] / d / 3.7) ** 1.11
            pf[p, _PF_KAPPA] = self.artificial_viscosity
            pi[p] = (self._first[p], s["cells"], _FRICTION_CODES[s["friction"]],
                     _HEAT_CODES[s["heat_exchange"]])
            rho0 = s["p0"] / (_R * s["t0"])
            sl = slice(self._first[p], self._first[p + 1])
            cells[_C_RHO, sl] = rho0
            cells[_C_MOM, sl] = rho0 * s["u0"]
            cells[_C_ENER, sl] = s["p0"] / _G1 + 0.5 * rho0 * s["u0"] ** 2
        n_vols = len(self._volumes)
        vf = np.zeros((n_vols, _VF_COLS))
        vi = np.zeros(n_vols, dtype=np.int64)
        for v, s in enumerate(self._volumes):
            vi[v] = s["kind"]
            vf[v, _VF_P] = vf[v, _VF_P_S] = s["p0"]
            vf[v, _VF_T] = vf[v, _VF_T_S] = s["t0"]
            vf[v, _VF_TWALL] = s["wall_temperature"]
            if s["kind"] != _VOL_RESERVOIR:
                mass = s["p0"] * s["volume"] / (_R * s["t0"])
                vf[v, _VF_VOLUME] = s["volume"]
                vf[v, _VF_MASS] = vf[v, _VF_MASS_S] = mass
                vf[v, _VF_ENERGY] = vf[v, _VF_ENERGY_S] = mass * _CV * s["t0"]
        ef = np.zeros((2 * n_pipes, _EF_COLS))
        ei = np.full((2 * n_pipes, _EI_COLS), -1, dtype=np.int64)
        for e in range(2 * n_pipes):
            ei[e, _EI_KIND] = _END_CLOSED
            ei[e, _EI_PIPE] = e // 2
        kinds = {"volume": _END_VOLUME, "orifice": _END_ORIFICE, "flow": _END_FLOW}
        for (p, side), spec in self._ends.items():
            e = 2 * p + side
            ei[e, _EI_KIND] = kinds[spec["kind"]]
            ei[e, _EI_VOL_A] = spec.get("vol_a", -1)
            ei[e, _EI_VOL_B] = spec.get("vol_b", -1)
            ei[e, _EI_FLOW] = spec.get("flow", -1)
            ei[e, _EI_REG] = spec.get("regulator", -1)
            ef[e, _EF_T_IN] = spec.get("t_in", 293.15)
            if "way_a" in spec:
                ef[e, _EF_C_A:_EF_DPC_A + 1] = spec["way_a"]
            if "way_b" in spec:
                ef[e, _EF_C_B:_EF_DPC_B + 1] = spec["way_b"]
        rf = np.zeros((max(len(self._regulators), 1), _RF_COLS))
        for r, s in enumerate(self._regulators):
            rf[r] = (s["y0"], s["set_pressure"], s["band"], math.exp(-dt / s["tau"]),
                     s["c_supply"], s["c_relief"])
        probes = np.zeros((len(self._probes), 2), dtype=np.int64)
        for j, (kind, index) in enumerate(self._probes):
            if kind == _PROBE_CELL:
                index = self._first[index[0]] + index[1]
            probes[j] = (kind, index)
        self._pf, self._pi, self._cells = pf, pi, cells
        self._ef, self._ei, self._vf, self._vi, self._rf = ef, ei, vf, vi, rf
        self._probe_array = probes
        self._info = np.zeros(4)
        self._built = True
        self._initial_stored_mass = self.stored_mass()

    # -- stepping ---------------------------------------------------------------------------

    @property
    def flow_count(self):
        """Number of prescribed-flow ends (columns of ``flows``)."""
        return len(self._flow_ends)

    @property
    def cell_count(self):
        """Total number of pipe cells."""
        return sum(s["cells"] for s in self._pipes)

    def advance(self, n_steps, flows=None, sample_every=1):
        """Advance the network by ``n_steps`` time steps.

        Parameters
        ----------
        n_steps : int
            Number of steps, >= 0.
        flows : array_like, optional
            Prescribed mass flows [kg/s], positive out of the pipe: shape ``(flow_count,)``
            held over the call, or ``(n_steps, flow_count)`` one row per step. Default zero.
        sample_every : int
            Take the probe samples every this many steps.

        Returns
        -------
        NetworkSamples
            The probe samples of the call.

        Raises
        ------
        DomainError
            When a step would break the CFL condition (``<pipe>.time_step``, naming the wave
            speed and the largest stable step), when the state turns non-physical, or when a
            prescribed flow exceeds what the pipe end can pass choked. The network is left
            at the last completed step.
        """
        self.build()
        n_steps = int(n_steps)
        if n_steps < 0:
            raise DomainError("n_steps", n_steps, ">= 0")
        sample_every = int(sample_every)
        if sample_every < 1:
            raise DomainError("sample_every", sample_every, ">= 1")
        n_flow = len(self._flow_ends)
        if flows is None:
            flows = np.zeros((1, max(n_flow, 1)))
            per_step = False
        else:
            flows = np.asarray(flows, dtype=float)
            if flows.shape == (n_flow,):
                flows = flows.reshape(1, n_flow)
                per_step = False
            elif flows.shape == (n_steps, n_flow):
                per_step = True
            else:
                raise DomainError("flows.shape", flows.shape,
                                  f"({n_flow},) or ({n_steps}, {n_flow})")
            if not np.all(np.isfinite(flows)):
                raise DomainError("flows", "non-finite", "finite mass flows [kg/s]")
            flows = np.ascontiguousarray(flows)
            if n_flow == 0:
                flows = np.zeros((flows.shape[0], 1))
        samples = np.zeros((n_steps // sample_every, len(self._probes), 2))
        t0 = self.time
        rows = tuple(self._cells)                  # views, for the kernel's vector loops
        status, done, taken = _advance_network(
            n_steps, self.time_step, self._pf, self._pi, self._cells, rows, self._ef, self._ei,
            self._vf, self._vi, self._rf, flows, per_step, self._probe_array, sample_every,
            samples, self._info)
        self.step_count += done
        self.time = t0 + done * self.time_step
        if status != _OK:
            self._raise(status, flows[done if per_step else 0])
        times = t0 + self.time_step * sample_every * np.arange(1, taken + 1)
        return NetworkSamples(time=times,
                              pressure=np.ascontiguousarray(samples[:taken, :, 0].T),
                              temperature=np.ascontiguousarray(samples[:taken, :, 1].T))

    def _raise(self, status, flows):
        index = int(self._info[0])
        if status == _CFL_BROKEN:
            spec = self._pipes[index]
            wave = float(self._info[1])
            dt_max = largest_stable_time_step(spec["dx"], wave, self.cfl_max)
            raise DomainError(
                f"{spec['name']}.time_step", self.time_step,
                f"<= {dt_max:.4g} s, the largest stable step of pipe '{spec['name']}' at "
                f"t = {self.time:.6g} s, where its wave speed |u| + a reached {wave:.1f} m/s "
                f"(dx = {spec['dx']:.4g} m, CFL <= {self.cfl_max:g}); the step was refused and "
                f"the network kept at t")
        if status == _STATE_BROKEN:
            spec = self._pipes[index]
            raise DomainError(f"{spec['name']}.state", "non-physical",
                              f"finite positive pressure and density at t = {self.time:.6g} s "
                              f"(the network is kept at t)")
        p, side = divmod(index, 2)
        column = self._ends[(p, side)]["flow"]
        raise DomainError(f"flows[{column}]", float(flows[column]),
                          f"within the choked capacity of the {('left', 'right')[side]} end "
                          f"of pipe '{self._pipes[p]['name']}' at t = {self.time:.6g} s")

    # -- state ------------------------------------------------------------------------------

    def pipe_state(self, name):
        """Cell-centre state of a pipe.

        Returns
        -------
        dict
            ``x`` [m], ``density`` [kg/m^3], ``velocity`` [m/s], ``pressure`` [Pa, absolute],
            ``temperature`` [K], arrays over the cells.
        """
        self.build()
        p = self._pipe_index[name]
        spec = self._pipes[p]
        sl = slice(self._first[p], self._first[p + 1])
        rho = self._cells[_C_RHO, sl].copy()
        u = self._cells[_C_MOM, sl] / rho
        pressure = _G1 * (self._cells[_C_ENER, sl] - 0.5 * rho * u * u)
        return dict(x=(np.arange(spec["cells"]) + 0.5) * spec["dx"], density=rho, velocity=u,
                    pressure=pressure, temperature=pressure / (rho * _R))

    def pipe_mass(self, name):
        """Air mass in a pipe, ``sum rho_i A dx`` [kg]."""
        self.build()
        p = self._pipe_index[name]
        return float(np.sum(self._cells[_C_RHO, self._first[p]:self._first[p + 1]])
                     * self._pf[p, _PF_AREA] * self._pf[p, _PF_DX])

    def volume_state(self, name):
        """``(pressure [Pa, absolute], temperature [K], mass [kg])`` of a volume."""
        self.build()
        v = self._volume(name)
        return (float(self._vf[v, _VF_P]), float(self._vf[v, _VF_T]),
                float(self._vf[v, _VF_MASS]))

    def stored_mass(self):
        """Air mass in all pipes and volumes (reservoirs excluded) [kg]."""
        self.build()
        total = sum(self.pipe_mass(s["name"]) for s in self._pipes)
        return total + float(np.sum(self._vf[self._vi != _VOL_RESERVOIR, _VF_MASS]))

    def reservoir_outflow_mass(self, name):
        """Mass a reservoir has delivered into the network since t = 0 [kg]."""
        self.build()
        return -float(self._vf[self._volume(name), _VF_MASS_IN])

    def end_outflow_mass(self, pipe, side):
        """Mass that has left a pipe through an end since t = 0 [kg] (negative: entered)."""
        self.build()
        return float(self._ef[2 * self._pipe_index[pipe] + _SIDES[side], _EF_MASS_OUT])

    def flow_mass(self, column):
        """Mass drawn through prescribed-flow end ``column`` since t = 0 [kg]."""
        self.build()
        p, side = self._flow_ends[column]
        return float(self._ef[2 * p + side, _EF_MASS_OUT])

    def regulator_masses(self, pipe, side):
        """``(supplied, relieved)``: mass the regulator at a pipe end took from its supply and
        vented through its relief way since t = 0 [kg]."""
        self.build()
        e = 2 * self._pipe_index[pipe] + _SIDES[side]
        return -float(self._ef[e, _EF_MASS_A]), float(self._ef[e, _EF_MASS_B])

    def regulator_opening(self, pipe, side):
        """Poppet opening y of the regulator at a pipe end [-]."""
        self.build()
        e = 2 * self._pipe_index[pipe] + _SIDES[side]
        return float(self._rf[self._ei[e, _EI_REG], _RF_Y])

    def end_face_state(self, pipe, side, flows=None):
        """``(pressure [Pa], temperature [K])`` at a pipe end face, from the current state."""
        self.build()
        e = 2 * self._pipe_index[pipe] + _SIDES[side]
        row = np.zeros(max(len(self._flow_ends), 1)) if flows is None else np.asarray(
            flows, dtype=float)
        _end_flux(e, 2, self._pf, self._pi, self._cells, self._ef, self._ei, self._vf,
                  self._vi, row)
        return float(self._ef[e, _EF_P]), float(self._ef[e, _EF_T])
