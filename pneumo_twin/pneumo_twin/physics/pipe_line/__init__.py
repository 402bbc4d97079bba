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
  ``rho_f u_f A = q``; beyond the choked capacity of the end (the root lies past sonic
  outflow) the face is sonic and passes that capacity ``rho* a* A``, and the rest of the
  prescribed mass is carried over as a backlog, demanded on top in the next steps (so the
  prescribed mass is passed in the end, and mass is conserved with the backlog counted);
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

Modules
-------
``correlations`` (friction, viscosity, sound speed, CFL limit; plain Python), ``_layout`` (the
kernel's slot constants and compile flags), ``_boundary`` (the compiled pipe-end boundary
conditions), ``_maccormack`` (the compiled scheme and stepping loop), ``network``
(``PipeNetwork``, ``NetworkSamples``). Everything public is re-exported here, except
``valve_ends`` (valve-switched two-way ends, moving volumes and single steps, for a model that
steps the network together with its own mechanics: :mod:`pneumo_twin.models.unit_lines`).
"""

from pneumo_twin.physics.pipe_line.correlations import (CHOKED_END_FLOW_FACTOR, DEFAULT_CFL_MAX,
                                                        air_dynamic_viscosity, choked_end_flow,
                                                        darcy_friction_factor,
                                                        largest_stable_time_step, sound_speed)
from pneumo_twin.physics.pipe_line.network import (DEFAULT_ARTIFICIAL_VISCOSITY,
                                                   DEFAULT_DESIGN_MACH, DEFAULT_GRID_SPACING,
                                                   DEFAULT_TIME_STEP, END_KINDS,
                                                   FRICTION_MODELS, PIPE_HEAT_EXCHANGE_MODES,
                                                   NetworkSamples, PipeNetwork)

__all__ = [
    "END_KINDS", "FRICTION_MODELS", "PIPE_HEAT_EXCHANGE_MODES", "DEFAULT_GRID_SPACING",
    "DEFAULT_TIME_STEP", "DEFAULT_CFL_MAX", "DEFAULT_DESIGN_MACH",
    "DEFAULT_ARTIFICIAL_VISCOSITY", "darcy_friction_factor", "air_dynamic_viscosity",
    "sound_speed", "largest_stable_time_step", "PipeNetwork", "NetworkSamples",
    "CHOKED_END_FLOW_FACTOR", "choked_end_flow",
]
