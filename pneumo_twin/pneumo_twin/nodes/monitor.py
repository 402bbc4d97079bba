"""The plant monitor: the node of ``pneumo-twin plant``/``run`` that watches the plant.

It subscribes to every unit's cycle reports, states and supply pressure, the machines' and the
plant's energy, the compressor state and ``/diagnostics``; prints the live per-cycle table and
gathers what the report needs.

Offers: Monitor.
"""

from __future__ import annotations

import os
import sys
import threading
import time

__all__ = ["Monitor"]


class Monitor:
    """The node that watches the plant: cycle reports, energy, supply pressure, diagnostics.

    Built by :meth:`create` inside an rclpy context. ``print_table`` prints the live table:
    a line per completed unit cycle and per machine cycle for a plant of at most
    ``GROUPED_ABOVE`` units; above, a block per machine cycle (the machine's energy and power,
    then the latest cycle of each of its units), so that a plant of tens of units stays
    readable.
    """

    GROUPED_ABOVE = 12
    """Units above which the live table is grouped per machine cycle."""

    def __init__(self, plant, print_table=True, out=sys.stdout):
        self.plant = plant
        self.print_table = print_table
        self.grouped = len(plant.units()) > self.GROUPED_ABOVE
        self.out = out
        self.reports = {f"{m.name}/{u.name}": [] for m, u in plant.units()}
        self.machine_energy = {m.name: [] for m in plant.machines}
        self.plant_energy = None
        self.compressor = None
        self.supply = {key: ([], []) for key in self.reports}
        self.held_supply = {key: ([], []) for key in self.reports}
        self.states_seen = set()
        self.diagnostics = {}
        self.events = []
        self.node = None
        self._header_printed = False
        self.output_closed = False
        self._lock = threading.Lock()

    def create(self, context=None, node_name="plant_monitor"):
        import rclpy

        from diagnostic_msgs.msg import DiagnosticArray
        from pneumo_msgs.msg import (ActuatorState, CompressorState, CycleReport,
                                     MachineEnergy, PlantEnergy, SupplyPressure)
        from pneumo_twin.nodes import interface

        node = rclpy.create_node(node_name, context=context)
        self.node = node
        for machine, unit in self.plant.units():
            key = f"{machine.name}/{unit.name}"
            node.create_subscription(CycleReport,
                                     interface.cycle_report_topic(machine.name, unit.name),
                                     lambda m, key=key: self.on_report(key, m),
                                     interface.REPORT_QOS)
            node.create_subscription(SupplyPressure,
                                     interface.supply_topic(machine.name, unit.name),
                                     lambda m, key=key: self.on_supply(key, m),
                                     interface.SUPPLY_QOS)
            node.create_subscription(ActuatorState,
                                     interface.state_topic(machine.name, unit.name),
                                     lambda m, key=key: self.on_state(key, m),
                                     interface.STATE_QOS)
        for machine in self.plant.machines:
            node.create_subscription(MachineEnergy, interface.machine_energy_topic(machine.name),
                                     self.on_machine, interface.REPORT_QOS)
        node.create_subscription(PlantEnergy, interface.PLANT_ENERGY_TOPIC,
                                 self.on_plant, interface.REPORT_QOS)
        node.create_subscription(CompressorState, interface.COMPRESSOR_TOPIC,
                                 self.on_compressor, interface.STATE_QOS)
        node.create_subscription(DiagnosticArray, interface.DIAGNOSTICS_TOPIC,
                                 self.on_diagnostics, interface.DIAGNOSTICS_QOS)
        return node

    # callbacks
    def on_report(self, key, msg):
        row = {name: getattr(msg, name) for name in (
            "cycle_index", "period", "accounting", "air_mass", "supply_port_mass",
            "chamber_alpha_discharge_mass", "chamber_beta_discharge_mass", "specific_energy",
            "energy", "steady_state_energy", "energy_ratio", "tau_pbeta", "time_ratio",
            "forward_motion_time", "dwell_time", "backward_motion_time", "stop_time",
            "max_forward_velocity", "residual_beta_pressure")}
        row["end_time"] = _seconds(msg.header.stamp)
        row["start_time"] = _seconds(msg.cycle_start)
        with self._lock:
            if any(r["cycle_index"] == row["cycle_index"] for r in self.reports[key]):
                return
            self.reports[key].append(row)
        if self.print_table and not self.grouped:
            if not self._header_printed:
                self._print(_HEADER.format("unit"))
                self._header_printed = True
            self._print(_row(key, row))

    def on_machine(self, msg):
        row = {"cycle_index": msg.cycle_index, "period": msg.period,
               "units": list(msg.units), "unit_cycle_index": list(msg.unit_cycle_index),
               "unit_air_mass": list(msg.unit_air_mass), "unit_energy": list(msg.unit_energy),
               "air_mass": msg.air_mass, "energy": msg.energy,
               "average_power": msg.average_power, "end_time": _seconds(msg.header.stamp)}
        with self._lock:
            self.machine_energy[msg.machine].append(row)
        if self.print_table and not self.grouped:
            self._print(f"{'machine ' + msg.machine:<22} {msg.cycle_index:>5} "
                        f"{msg.period:>9.4f} {msg.air_mass * 1e3:>8.4f} {msg.energy:>8.1f}  "
                        f"average {msg.average_power:.1f} W")
        elif self.print_table:
            self._print_machine_block(msg.machine, row)

    def _print_machine_block(self, machine, row):
        """The machine's cycle and the latest cycle of each of its units (grouped table)."""
        lines = [f"== {machine}: machine cycle {row['cycle_index']}, {row['period']:.2f} s, "
                 f"{row['air_mass'] * 1e3:.2f} g of air, {row['energy'] / 1e3:.2f} kJ, "
                 f"average {row['average_power']:.0f} W", _HEADER.format("  unit")]
        with self._lock:
            for key, rows in self.reports.items():
                name, unit = key.split("/", 1)
                if name == machine and rows:
                    lines.append(_row("  " + unit, rows[-1]))
        self._print("\n".join(lines))

    def _print(self, text):
        """One table line; a closed output (``| head``) ends the table, not the run."""
        if not self.print_table:
            return
        try:
            print(text, file=self.out, flush=True)
        except (BrokenPipeError, ValueError):
            self.print_table = False
            self.output_closed = True
            try:      # Python's final flush of the closed pipe must not fail either
                os.dup2(os.open(os.devnull, os.O_WRONLY), self.out.fileno())
            except (OSError, ValueError, AttributeError):
                pass

    def on_plant(self, msg):
        self.plant_energy = {"average_power": msg.average_power,
                             "energy_per_hour": msg.energy_per_hour,
                             "cumulative_mass": msg.cumulative_mass,
                             "cumulative_energy": msg.cumulative_energy,
                             "cumulative_energy_kwh": msg.cumulative_energy_kwh}

    def on_compressor(self, msg):
        self.compressor = {name: getattr(msg, name) for name in (
            "name", "delivery_pressure", "specific_power", "specific_energy", "mass_flow",
            "electrical_power", "cumulative_mass", "cumulative_energy",
            "cumulative_energy_kwh")}
        self.compressor["stale_units"] = list(msg.stale_units)

    def on_state(self, key, msg):
        self.states_seen.add(key)
        stamp = _seconds(msg.header.stamp)
        times, pressures = self.held_supply[key]
        if not times or stamp - times[-1] >= 0.01:
            times.append(stamp)
            pressures.append(float(msg.supply_pressure))

    def on_supply(self, key, msg):
        end = _seconds(msg.header.stamp)
        times, pressures = self.supply[key]
        if times and end - times[-1] < 0.01:
            return
        times.append(end)
        pressures.append(float(msg.pressure[-1]))

    def on_diagnostics(self, msg):
        for status in msg.status:
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            values = {kv.key: kv.value for kv in status.values}
            entry = self.diagnostics.setdefault(status.name, {"max_level": 0, "messages": []})
            entry["level"] = level
            entry["max_level"] = max(entry["max_level"], level)
            entry["message"] = status.message
            entry["values"] = values
            entry["received"] = time.monotonic()
            if level > 0 and (not entry["messages"] or entry["messages"][-1] != status.message):
                entry["messages"].append(status.message)
                self.events.append((time.monotonic(), status.name, level, status.message))

    def completed_cycles(self):
        """Fewest reported cycles over the units."""
        return min(len(rows) for rows in self.reports.values())


_HEADER = ("{:<22} " + f"{'cycle':>5} {'period s':>9} {'m_c g':>8} {'E_c J':>8} {'E_ss J':>8} "
           f"{'E_r':>6} {'t_r':>6} {'v_p m/s':>8}")
"""Column heads of the live table; ``format(label)`` fills the first one."""


def _row(label, row):
    return (f"{label:<22} {row['cycle_index']:>5} {row['period']:>9.4f} "
            f"{row['air_mass'] * 1e3:>8.4f} {row['energy']:>8.1f} "
            f"{row['steady_state_energy']:>8.1f} {row['energy_ratio']:>6.3f} "
            f"{row['time_ratio']:>6.2f} {row['max_forward_velocity']:>8.3f}")


def _seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9
