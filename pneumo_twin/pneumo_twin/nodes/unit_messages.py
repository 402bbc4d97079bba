"""The messages of one actuation unit (ActuatorState, SupplyDraw, CycleReport), from model values.

Shared by the unit's node in its own process (``actuator_node``) and in a machine process
(``machine_node``), so that both publish the same fields the same way. Pure message mapping:
the figures come from the models (``models/cycle_energy.py`` for the energy of a cycle).

Offers: EVENT_PHASE, phase_of, state_message, draw_message, report_message,
create_unit_publishers.
"""

from __future__ import annotations

import math

from pneumo_msgs.msg import ActuatorState, CycleReport, SupplyDraw, ValveCommand
from pneumo_twin.models.actuation_unit import SAMPLE_COLUMNS
from pneumo_twin.models.cycle_energy import cycle_energy_figures

__all__ = ["EVENT_PHASE", "phase_of", "state_message", "draw_message", "report_message",
           "create_unit_publishers"]

EVENT_PHASE = {"front_contact": ActuatorState.PHASE_DWELL,
               "rear_contact": ActuatorState.PHASE_STOP,
               "front_release": ActuatorState.PHASE_BACKWARD,
               "rear_release": ActuatorState.PHASE_FORWARD}
"""Phase an end-stop event starts."""

_FLOWS = [SAMPLE_COLUMNS.index(name) for name in (
    "valve_flow_alpha", "valve_flow_beta", "throttle_flow_alpha", "throttle_flow_beta")]


def create_unit_publishers(node, machine, unit):
    """``(state, draw, report)`` publishers of a unit's topics on ``node`` (interface QoS),
    counting what they publish (``published:<topic>`` in the diagnostics)."""
    from pneumo_twin.nodes import interface
    from pneumo_twin.nodes.diagnostics import CountingPublisher

    counted = {"publisher_class": CountingPublisher}
    return (node.create_publisher(ActuatorState, interface.state_topic(machine, unit),
                                  interface.STATE_QOS, **counted),
            node.create_publisher(SupplyDraw, interface.supply_draw_topic(machine, unit),
                                  interface.DRAW_QOS, **counted),
            node.create_publisher(CycleReport, interface.cycle_report_topic(machine, unit),
                                  interface.REPORT_QOS, **counted))


def phase_of(command, contact):
    """ActuatorState phase of a valve command u [-] and an end-stop contact (-1, 0, +1)."""
    if command > 0.0:
        return ActuatorState.PHASE_DWELL if contact > 0 else ActuatorState.PHASE_FORWARD
    return ActuatorState.PHASE_STOP if contact < 0 else ActuatorState.PHASE_BACKWARD


def state_message(clock, unit, cycle_index, time, state, command, phase, supply_pressure,
                  supply_temperature, row=None):
    """ActuatorState at model time ``time`` [s].

    Parameters
    ----------
    clock : ModelClock
    unit : str
    cycle_index : int
        The cycle the unit is in.
    state : sequence of float
        y of Eq. 16 (K, Pa absolute, m, m/s).
    command : float
        Valve command u [-].
    phase : int
        ``ActuatorState.PHASE_*``.
    supply_pressure, supply_temperature : float
        p_s [Pa abs] and T_s [K] at the valve inlet.
    row : sequence of float, optional
        A sample row (``SAMPLE_COLUMNS``) giving the valve and throttle flows; NaN without.
    """
    msg = ActuatorState(unit=unit, phase=phase, cycle_index=int(cycle_index))
    clock.to_stamp(time, msg.header.stamp)
    msg.valve_command = ValveCommand.EXTEND if command > 0.0 else ValveCommand.RETRACT
    (msg.chamber_alpha_temperature, msg.chamber_alpha_pressure,
     msg.pipe_alpha_temperature, msg.pipe_alpha_pressure, msg.position, msg.velocity,
     msg.chamber_beta_temperature, msg.chamber_beta_pressure,
     msg.pipe_beta_temperature, msg.pipe_beta_pressure) = (float(v) for v in state)
    msg.supply_pressure = float(supply_pressure)
    msg.supply_temperature = float(supply_temperature)
    if row is None:
        flows = (math.nan,) * 4
    else:
        flows = tuple(float(row[i]) for i in _FLOWS)
    (msg.valve_alpha_mass_flow, msg.valve_beta_mass_flow, msg.throttle_alpha_mass_flow,
     msg.throttle_beta_mass_flow) = flows
    return msg


def draw_message(clock, machine, unit, cycle_index, rows, sample_period):
    """SupplyDraw of the cumulative-mass samples ``rows`` (time [s], mass [kg], flow [kg/s]),
    stamped at the last one."""
    msg = SupplyDraw(machine=machine, unit=unit, cycle_index=int(cycle_index))
    clock.to_stamp(rows[-1][0], msg.header.stamp)
    msg.sample_period = float(sample_period) if len(rows) > 1 else 0.0
    msg.cumulative_mass = [float(r[1]) for r in rows]
    msg.mass_flow = [float(r[2]) for r in rows]
    return msg


def report_message(clock, machine, unit, record, reference):
    """CycleReport of a completed ``CycleRecord`` with its energy figures (Eq. 31, E_r,
    Eq. 33) from ``reference`` (``EnergyReference``)."""
    figures = cycle_energy_figures(record, reference)
    msg = CycleReport(machine=machine, unit=unit, cycle_index=record.cycle_index,
                      period=record.period, accounting=reference.accounting,
                      air_mass=figures["air_mass"], supply_port_mass=record.supply_port_mass,
                      chamber_alpha_discharge_mass=record.chamber_alpha_discharge_mass,
                      chamber_beta_discharge_mass=record.chamber_beta_discharge_mass,
                      specific_energy=reference.specific_energy, energy=figures["energy"],
                      steady_state_energy=figures["steady_state_energy"],
                      energy_ratio=figures["energy_ratio"], tau_pbeta=figures["tau_pbeta"],
                      time_ratio=figures["time_ratio"],
                      forward_motion_time=record.forward_motion_time,
                      dwell_time=record.dwell_time,
                      backward_motion_time=record.backward_motion_time,
                      stop_time=record.stop_time,
                      max_forward_velocity=record.max_forward_velocity,
                      residual_beta_pressure=record.residual_beta_pressure)
    clock.to_stamp(record.end_time, msg.header.stamp)
    clock.to_stamp(record.start_time, msg.cycle_start)
    return msg
