"""Compiled core of the actuation-unit model, under one name.

Private to :mod:`pneumo_twin.models.actuation_unit`, which owns the state and documents the
model; everything here is numba code over flat float arrays, in two modules:

- :mod:`pneumo_twin.models.unit_rhs`: the slot layout, the right-hand side (``unit_rhs``,
  ``driving_force``) and the mapping to and from the paper's state (``paper_state``,
  ``conservative_state``);
- :mod:`pneumo_twin.models.rosenbrock`: the Rodas3 integrator with dense output and end-stop
  events (``advance_kernel``, ``interpolate_state``, ``rewind``) and its memory layout.

Offers: every name of both (``kernel.P_AREA_ALPHA``, ``kernel.advance_kernel``, ...).
"""

from pneumo_twin.models.rosenbrock import (advance_kernel, inputs_at, interpolate_state, rewind,
                                           V_Y, V_F,
                                           V_Y0, V_F0, V_Y1, V_F1, N_VECTORS, C_TIME, C_T0, C_H,
                                           C_VALID_END, C_H_NEXT, C_STALE, C_HAS_DENSE, C_V_MAX,
                                           C_V_MIN, C_RESTART, N_SCALARS, K_STEPS, K_REJECTED,
                                           K_RHS, K_JACOBIANS, N_COUNTERS, STATUS_END,
                                           STATUS_SWITCH, STATUS_FRONT_CONTACT, STATUS_REAR_CONTACT,
                                           STATUS_FRONT_RELEASE, STATUS_REAR_RELEASE, STATUS_FAILED,
                                           N_SAMPLE_COLUMNS)
from pneumo_twin.models.unit_rhs import (unit_rhs, driving_force, paper_state, conservative_state,
                                         P_AREA_ALPHA, P_AREA_BETA, P_DEAD_VOLUME_ALPHA,
                                         P_DEAD_VOLUME_BETA, P_MAX_STROKE, P_STROKE,
                                         P_PIPE_VOLUME_ALPHA, P_PIPE_VOLUME_BETA, P_BORE,
                                         P_PIPE_WALL_AREA_ALPHA, P_PIPE_WALL_AREA_BETA,
                                         P_MOVING_MASS, P_COULOMB_FRICTION, P_VISCOUS_FRICTION,
                                         P_STICTION_VELOCITY, P_GRAVITY_FORCE, P_AMBIENT_PRESSURE,
                                         P_AMBIENT_TEMPERATURE, P_VALVE, P_CHECK_ALPHA,
                                         P_ORIFICE_ALPHA, P_CHECK_BETA, P_ORIFICE_BETA, P_HEAT_MODE,
                                         P_HEAT_TRANSFER_COEFFICIENT, P_LAMINAR_RATIO_GAP,
                                         P_HELD_TEMPERATURE, P_RELATIVE_TOLERANCE, P_MAX_STEP,
                                         P_ORIFICE_IN_PARALLEL, P_FORCE_WINDOW_RAMP, N_PARAMETERS,
                                         HEAT_ADIABATIC, HEAT_ISOTHERMAL, HEAT_CONVECTIVE,
                                         S_MASS_CHAMBER_ALPHA, S_ENERGY_CHAMBER_ALPHA,
                                         S_MASS_PIPE_ALPHA, S_ENERGY_PIPE_ALPHA, S_POSITION,
                                         S_VELOCITY, S_MASS_CHAMBER_BETA, S_ENERGY_CHAMBER_BETA,
                                         S_MASS_PIPE_BETA, S_ENERGY_PIPE_BETA, N_CORE,
                                         Q_SUPPLY_ALPHA, Q_SUPPLY_BETA, Q_EXHAUST_ALPHA,
                                         Q_EXHAUST_BETA, Q_THROTTLE_ALPHA, Q_THROTTLE_BETA,
                                         Q_OUTFLOW_ALPHA, Q_OUTFLOW_BETA, Q_HEAT_ALPHA, Q_HEAT_BETA,
                                         Q_WORK_ALPHA, Q_WORK_BETA, N_STATE, N_QUADRATURE,
                                         I_VALVE_COMMAND, I_SUPPLY_PRESSURE, I_SUPPLY_TEMPERATURE,
                                         I_EXTERNAL_FORCE, I_SUPPLY_IMPEDANCE,
                                         I_SUPPLY_PRESSURE_RATE, I_RAMP_TIME, I_RAMP_PRESSURE,
                                         N_INPUTS, M_CONTACT,
                                         W_FORCE, W_START, W_END, W_PHASE)

__all__ = ["advance_kernel", "inputs_at", "interpolate_state", "rewind", "V_Y", "V_F", "V_Y0",
           "V_F0", "V_Y1",
           "V_F1", "N_VECTORS", "C_TIME", "C_T0", "C_H", "C_VALID_END", "C_H_NEXT", "C_STALE",
           "C_HAS_DENSE", "C_V_MAX", "C_V_MIN", "C_RESTART", "N_SCALARS", "K_STEPS", "K_REJECTED",
           "K_RHS", "K_JACOBIANS", "N_COUNTERS", "STATUS_END", "STATUS_SWITCH",
           "STATUS_FRONT_CONTACT", "STATUS_REAR_CONTACT", "STATUS_FRONT_RELEASE",
           "STATUS_REAR_RELEASE", "STATUS_FAILED", "N_SAMPLE_COLUMNS", "unit_rhs", "driving_force",
           "paper_state", "conservative_state", "P_AREA_ALPHA", "P_AREA_BETA",
           "P_DEAD_VOLUME_ALPHA", "P_DEAD_VOLUME_BETA", "P_MAX_STROKE", "P_STROKE",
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
