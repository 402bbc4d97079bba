"""Right-hand side of the actuation-unit model, in conserved variables (numba).

Private to :mod:`pneumo_twin.models.actuation_unit` (through
:mod:`pneumo_twin.models.unit_kernel`), which owns the state and documents the model.

Offers: the layout constants (``P_*`` parameter slots, ``S_*`` / ``Q_*`` state slots, ``I_*``
input slots, ``M_*`` mode slots, ``W_*`` force-window columns, ``HEAT_*`` modes), ``unit_rhs``,
``driving_force``, ``paper_state``, ``conservative_state``.

Every equation is the physics layer's own function, called through its compiled twin
(:mod:`pneumo_twin.physics._compiled`, :mod:`pneumo_twin.physics.components`): this module
only unpacks the flat arrays and assembles the balances.

State
-----
The integrator carries, per control volume (chamber and pipe of each side), the air mass m
and the internal energy U = c_v m T = p V / (gamma - 1) instead of the paper's (T, p): the
balances of Eq. 2-9 written for (m, U) are linear in the flows, so a Runge-Kutta-type method
keeps the total mass (and the energy of a closed volume) exactly, to round-off, and the
isothermal limit is exact (dU/dt = c_v T dm/dt keeps U / m constant). ``paper_state`` maps the
22-slot state to y = [T_ca, p_ca, T_pa, p_pa, x, v, T_cb, p_cb, T_pb, p_pb] of Eq. 16. Slots
10-21 are quadratures (cumulative masses, heat and work) that do not feed back.
"""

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

__all__ = ["unit_rhs", "driving_force", "paper_state", "conservative_state", "P_AREA_ALPHA",
           "P_AREA_BETA", "P_DEAD_VOLUME_ALPHA", "P_DEAD_VOLUME_BETA", "P_MAX_STROKE", "P_STROKE",
           "P_PIPE_VOLUME_ALPHA", "P_PIPE_VOLUME_BETA", "P_BORE", "P_PIPE_WALL_AREA_ALPHA",
           "P_PIPE_WALL_AREA_BETA", "P_MOVING_MASS", "P_COULOMB_FRICTION", "P_VISCOUS_FRICTION",
           "P_STICTION_VELOCITY", "P_GRAVITY_FORCE", "P_AMBIENT_PRESSURE", "P_AMBIENT_TEMPERATURE",
           "P_VALVE", "P_CHECK_ALPHA", "P_ORIFICE_ALPHA", "P_CHECK_BETA", "P_ORIFICE_BETA",
           "P_HEAT_MODE", "P_HEAT_TRANSFER_COEFFICIENT", "P_LAMINAR_RATIO_GAP",
           "P_HELD_TEMPERATURE", "P_RELATIVE_TOLERANCE", "P_MAX_STEP", "P_ORIFICE_IN_PARALLEL",
           "P_FORCE_WINDOW_RAMP", "N_PARAMETERS", "HEAT_ADIABATIC", "HEAT_ISOTHERMAL",
           "HEAT_CONVECTIVE", "S_MASS_CHAMBER_ALPHA", "S_ENERGY_CHAMBER_ALPHA",
           "S_MASS_PIPE_ALPHA", "S_ENERGY_PIPE_ALPHA", "S_POSITION", "S_VELOCITY",
           "S_MASS_CHAMBER_BETA", "S_ENERGY_CHAMBER_BETA", "S_MASS_PIPE_BETA",
           "S_ENERGY_PIPE_BETA", "N_CORE", "Q_SUPPLY_ALPHA", "Q_SUPPLY_BETA", "Q_EXHAUST_ALPHA",
           "Q_EXHAUST_BETA", "Q_THROTTLE_ALPHA", "Q_THROTTLE_BETA", "Q_OUTFLOW_ALPHA",
           "Q_OUTFLOW_BETA", "Q_HEAT_ALPHA", "Q_HEAT_BETA", "Q_WORK_ALPHA", "Q_WORK_BETA",
           "N_STATE", "N_QUADRATURE", "I_VALVE_COMMAND", "I_SUPPLY_PRESSURE",
           "I_SUPPLY_TEMPERATURE", "I_EXTERNAL_FORCE", "I_SUPPLY_IMPEDANCE",
           "I_SUPPLY_PRESSURE_RATE", "I_RAMP_TIME", "I_RAMP_PRESSURE", "N_INPUTS",
           "M_CONTACT", "W_FORCE", "W_START", "W_END", "W_PHASE"]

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
# A supply pressure that varies linearly over a block (the line coupling's wave pressure):
# I_SUPPLY_PRESSURE = p(I_RAMP_TIME) + I_SUPPLY_PRESSURE_RATE (t - I_RAMP_TIME), set by the
# integrator at every evaluation time (``rosenbrock.inputs_at``); rate 0: held.
I_SUPPLY_PRESSURE_RATE = 5   # dp/dt of the supply (wave) pressure [Pa/s]
I_RAMP_TIME = 6              # time the ramp starts from [s]
I_RAMP_PRESSURE = 7          # supply (wave) pressure at I_RAMP_TIME, absolute [Pa]
N_INPUTS = 8

# Mode slots (int64): contact (-1 rear, 0 free, +1 front).
M_CONTACT = 0

# Force-window columns: force [N], start [m], end [m], phase (0 always, 1 forward, 2 backward).
W_FORCE = 0
W_START = 1
W_END = 2
W_PHASE = 3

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


