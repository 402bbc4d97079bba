"""The twin's public ROS 2 interface: topic names and QoS profiles, in one place.

Every node and test takes its topic names and QoS from here, so the interface documented in the
README is the one the code uses. Names are relative to the root namespace; ``machine`` and
``unit`` are the names of the plant configuration (valid ROS name tokens: letters, digits and
underscores, not starting with a digit).

| topic | type | publisher -> subscribers | QoS |
|---|---|---|---|
| ``/<machine>/<unit>/valve_command`` | ValveCommand | machine controller -> actuator | COMMAND |
| ``/<machine>/<unit>/state`` | ActuatorState | actuator -> HMIs, controller | STATE |
| ``/<machine>/<unit>/supply_draw`` | SupplyDraw | actuator -> distribution, compressor | DRAW |
| ``/<machine>/<unit>/supply`` | SupplyPressure | distribution -> actuator | SUPPLY |
| ``/<machine>/<unit>/cycle_report`` | CycleReport | actuator -> compressor, HMIs | REPORT |
| ``/<machine>/distribution`` | DistributionState | distribution -> HMIs | STATE |
| ``/<machine>/energy`` | MachineEnergy | compressor -> HMIs | REPORT |
| ``/plant/energy`` | PlantEnergy | compressor -> HMIs | REPORT |
| ``/plant/compressor`` | CompressorState | compressor -> HMIs | STATE |
| ``/diagnostics`` | diagnostic_msgs/DiagnosticArray | every node | DIAGNOSTICS |

Offers: valve_command_topic, state_topic, supply_draw_topic, supply_topic, cycle_report_topic,
distribution_topic, machine_energy_topic, PLANT_ENERGY_TOPIC, COMPRESSOR_TOPIC,
DIAGNOSTICS_TOPIC, COMMAND_QOS, STATE_QOS, DRAW_QOS, SUPPLY_QOS, REPORT_QOS, DIAGNOSTICS_QOS,
LIVELINESS_LEASE_S.
"""

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

__all__ = [
    "valve_command_topic", "state_topic", "supply_draw_topic", "supply_topic",
    "cycle_report_topic", "distribution_topic", "machine_energy_topic", "PLANT_ENERGY_TOPIC",
    "COMPRESSOR_TOPIC", "DIAGNOSTICS_TOPIC", "COMMAND_QOS", "STATE_QOS", "DRAW_QOS",
    "SUPPLY_QOS", "REPORT_QOS", "DIAGNOSTICS_QOS", "LIVELINESS_LEASE_S",
]

LIVELINESS_LEASE_S = 1.0
"""Liveliness lease of the mass-draw and supply publishers [s]: a peer that stops (crashed,
killed) is reported by its subscribers within this lease, through QoS liveliness events."""


def valve_command_topic(machine, unit):
    """Valve command of one actuation unit, from the machine controller."""
    return f"/{machine}/{unit}/valve_command"


def state_topic(machine, unit):
    """State of one actuation unit (position, pressures, flows)."""
    return f"/{machine}/{unit}/state"


def supply_draw_topic(machine, unit):
    """Cumulative air mass drawn by one actuation unit at its supply port (section E)."""
    return f"/{machine}/{unit}/supply_draw"


def supply_topic(machine, unit):
    """Supply pressure and temperature at one unit's directional-valve inlet."""
    return f"/{machine}/{unit}/supply"


def cycle_report_topic(machine, unit):
    """Report of each completed work cycle of one actuation unit."""
    return f"/{machine}/{unit}/cycle_report"


def distribution_topic(machine):
    """State of a machine's regulator, vessel and pipes."""
    return f"/{machine}/distribution"


def machine_energy_topic(machine):
    """Electrical energy of a machine per machine cycle."""
    return f"/{machine}/energy"


PLANT_ENERGY_TOPIC = "/plant/energy"
COMPRESSOR_TOPIC = "/plant/compressor"
DIAGNOSTICS_TOPIC = "/diagnostics"

# A command is a state: a controller or actuator that (re)starts late gets the current one.
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Streams for HMIs: reliable so that both reliable and best-effort subscribers match.
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)

# The coupling streams carry a liveliness lease so a dead peer is noticed by QoS events.
DRAW_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE,
                      liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))
SUPPLY_QOS = DRAW_QOS

# Reports are rare and must not be lost; late joiners get the recent ones.
REPORT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
