"""The ``compressor_node``: the plant's electrical energy from every actuation unit's air.

Subscribes every unit's SupplyDraw and CycleReport (every machine of the plant YAML). The
compressor's aggregated mass is the sum, over the units in configuration order, of the last
cumulative mass each unit reported: equal to the sum of the actuators' cumulative draws
exactly, also when draw messages are lost. The electrical energy is that mass times
e_m = P_spec / rho_1, the ISO 1217 specific power at the compressor's delivery pressure (the
plant's ``distribution_pressure``) over the inlet density.

Publishes:

- ``/<machine>/energy`` (MachineEnergy) per machine cycle: a machine cycle closes when every
  live unit of the machine has reported at least one cycle since the previous close; each
  unit's air mass and energy are summed over its cycles in the machine cycle (one each when
  the units are synchronised);
- ``/plant/energy`` (PlantEnergy) at each machine cycle and at ``state_rate``;
- ``/plant/compressor`` (CompressorState) at ``state_rate``;
- ``/diagnostics`` at ~1 Hz; at once at ERROR level, naming the unit, when a unit's draw
  publisher loses liveliness (QoS liveliness event: a killed process is noticed within the
  lease ``interface.LIVELINESS_LEASE_S``). The unit's mass so far stays in the totals and the
  other units are served as before. At WARN level, naming machine and unit, the units of the
  configuration not seen ``missing_grace_s`` after the start (``plant.presence``: a host not
  started, on another domain, or not discovered).

Offers: CompressorNode, PARAMS, main.
"""

from __future__ import annotations

import math
import time
from collections import deque

from rclpy.event_handler import SubscriptionEventCallbacks

from pneumo_msgs.msg import (CompressorState, CycleReport, MachineEnergy, PlantEnergy,
                             SupplyDraw)
from pneumo_twin.models.measured import specific_power_curve
from pneumo_twin.nodes import interface
from pneumo_twin.nodes.clock import ModelClock
from pneumo_twin.nodes.diagnostics import CountingPublisher, Diagnostics, PublisherLiveness
from pneumo_twin.nodes.params import (DIAGNOSTICS_PERIOD_PARAM, Param, declare_params,
                                      load_plant_selection, range_check_callback)
from pneumo_twin.nodes.runtime import TwinNode, node_main, wait_for_delivery
from pneumo_twin.physics.compressor import inlet_density
from pneumo_twin.physics.energy import JOULES_PER_KWH
from pneumo_twin.plant.presence import UnitPresence

__all__ = ["CompressorNode", "PARAMS", "main"]

PARAMS = (
    Param("config", "", "plant YAML file [path]; empty: the embedded default plant "
                        "(config/plant.yaml)"),
    Param("averaging_window", 10.0, "averaging window of the mass flow and power [s]",
          floats=(0.1, 3600.0), read_only=False),
    Param("state_rate", 1.0, "CompressorState and PlantEnergy rate [Hz]",
          floats=(0.01, 100.0), read_only=False),
    DIAGNOSTICS_PERIOD_PARAM,
    Param("missing_grace_s", 30.0, "time after the start before a unit of the configuration "
          "never seen is reported missing [s]", floats=(0.1, 3600.0)),
)


class _Unit:
    def __init__(self, machine, name, logger=None):
        self.machine = machine
        self.name = name
        self.cumulative = 0.0
        self.stamp_ns = -1
        self.messages = 0
        self.liveness = PublisherLiveness(logger, f"unit {machine}/{name}: draw publisher")
        self.pending = []            # CycleReports since the last machine cycle
        self.reports = 0

    @property
    def alive(self):
        """None before the draw publisher is seen, True while alive, False once gone."""
        return self.liveness.alive


class CompressorNode(TwinNode):
    """Plant energy at the compressor (see the module docstring)."""

    DRAIN_ON_STOP = 0.3
    """[s] of messages still taken after SIGINT/SIGTERM (the peers' last draws)."""

    def __init__(self, node_name="compressor_node", **kwargs):
        super().__init__(node_name, **kwargs)
        values = declare_params(self, PARAMS)
        selection = load_plant_selection(values["config"])
        self.plant = selection.plant
        compressor = self.plant.compressor
        self.curve = specific_power_curve(compressor, selection.config_dir)
        self.delivery_pressure = float(self.plant.distribution_pressure)
        self.specific_power = float(self.curve.specific_power(self.delivery_pressure))
        self.specific_energy = float(self.curve.specific_energy(self.delivery_pressure))
        self.inlet_density = float(inlet_density(compressor.inlet_pressure,
                                                 compressor.inlet_temperature))
        self.window = float(values["averaging_window"])
        self.clock = ModelClock(self)
        self.units = {}
        self.machine_units = {}
        self.machine_cycles = {}
        self.latest_machine = {}
        self._history = deque()      # (ROS time [s], aggregated mass [kg])
        self.cumulative_mass = 0.0
        self.draw_subs, self.report_subs = [], []
        self.presence = UnitPresence([(m.name, u.name) for m, u in self.plant.units()],
                                     values["missing_grace_s"], time.monotonic())
        for machine, unit in self.plant.units():
            key = (machine.name, unit.name)
            self.units[key] = _Unit(machine.name, unit.name, self.get_logger())
            self.machine_units.setdefault(machine.name, []).append(unit.name)
            callbacks = SubscriptionEventCallbacks(
                liveliness=lambda info, key=key: self.on_liveliness(key, info))
            self.draw_subs.append(self.create_subscription(
                SupplyDraw, interface.supply_draw_topic(*key),
                lambda msg, key=key: self.on_draw(key, msg), interface.DRAW_QOS,
                event_callbacks=callbacks))
            self.report_subs.append(self.create_subscription(
                CycleReport, interface.cycle_report_topic(*key),
                lambda msg, key=key: self.on_report(key, msg), interface.REPORT_QOS))
        for name in self.machine_units:
            self.machine_cycles[name] = {"index": 0, "closed_ns": None}
        counted = {"publisher_class": CountingPublisher}  # published:<topic> in diagnostics
        self.machine_pubs = {name: self.create_publisher(
            MachineEnergy, interface.machine_energy_topic(name), interface.REPORT_QOS, **counted)
            for name in self.machine_units}
        self.plant_pub = self.create_publisher(PlantEnergy, interface.PLANT_ENERGY_TOPIC,
                                               interface.REPORT_QOS, **counted)
        self.state_pub = self.create_publisher(CompressorState, interface.COMPRESSOR_TOPIC,
                                               interface.STATE_QOS, **counted)
        self.diagnostics = Diagnostics(self, "pneumo_twin/plant/compressor", compressor.name,
                                       values["diagnostics_period"], self.collect_diagnostics)
        self.add_on_set_parameters_callback(range_check_callback(PARAMS))
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.timer = self.create_timer(1.0 / values["state_rate"], self.on_timer)

    def on_parameters_set(self, parameters):
        for parameter in parameters:
            if parameter.name == "averaging_window":
                self.window = float(parameter.value)
            elif parameter.name == "state_rate":
                self.timer.cancel()
                self.destroy_timer(self.timer)
                self.timer = self.create_timer(1.0 / parameter.value, self.on_timer)
            elif parameter.name == "diagnostics_period":
                self.diagnostics.set_period(float(parameter.value))

    # -- mass -----------------------------------------------------------------------------

    def aggregated_mass(self):
        """Sum of the units' last cumulative masses, configuration order [kg]."""
        total = 0.0
        for unit in self.units.values():
            total += unit.cumulative
        return total

    def on_draw(self, key, msg):
        if not msg.cumulative_mass:
            return
        unit = self.units[key]
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        unit.messages += 1
        unit.liveness.seen()
        self.presence.seen(key)
        if stamp < unit.stamp_ns:
            return
        unit.stamp_ns = stamp
        unit.cumulative = float(msg.cumulative_mass[-1])
        self.cumulative_mass = self.aggregated_mass()
        now = self.clock.now_ns() * 1e-9
        self._history.append((now, self.cumulative_mass))
        while len(self._history) > 2 and self._history[1][0] < now - self.window:
            self._history.popleft()

    def mass_flow(self):
        """Aggregated mass flow over the averaging window [kg/s]."""
        if len(self._history) < 2:
            return 0.0
        (t0, m0), (t1, m1) = self._history[0], self._history[-1]
        return (m1 - m0) / (t1 - t0) if t1 > t0 else 0.0

    def on_liveliness(self, key, info):
        change = self.units[key].liveness.update(info)
        if info.alive_count > 0:
            self.presence.seen(key)
        if change is None:
            return
        self.diagnostics.publish()
        if change != "alive":
            self.try_close_machine(key[0])

    # -- energy ---------------------------------------------------------------------------

    def on_report(self, key, msg):
        unit = self.units[key]
        unit.pending.append(msg)
        unit.reports += 1
        self.try_close_machine(key[0])

    def try_close_machine(self, machine):
        units = [self.units[(machine, name)] for name in self.machine_units[machine]]
        live = [u for u in units if u.alive is not False]
        if not live or not all(u.pending for u in live):
            return
        counted = [u for u in units if u.pending]
        state = self.machine_cycles[machine]
        state["index"] += 1
        msg = MachineEnergy(machine=machine, cycle_index=state["index"])
        end_ns = max(_ns(r.header.stamp) for u in counted for r in u.pending)
        start_ns = state["closed_ns"]
        if start_ns is None:
            start_ns = min(_ns(r.cycle_start) for u in counted for r in u.pending)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(end_ns, 1_000_000_000)
        msg.period = (end_ns - start_ns) * 1e-9
        for u in units:
            msg.units.append(u.name)
            msg.unit_cycle_index.append(u.pending[-1].cycle_index if u.pending else 0)
            msg.unit_air_mass.append(float(sum(r.air_mass for r in u.pending)))
            msg.unit_energy.append(float(sum(r.energy for r in u.pending)))
            u.pending = []
        msg.air_mass = float(sum(msg.unit_air_mass))
        msg.energy = float(sum(msg.unit_energy))
        msg.average_power = msg.energy / msg.period if msg.period > 0 else math.nan
        state["closed_ns"] = end_ns
        self.latest_machine[machine] = msg
        self.machine_pubs[machine].publish(msg)
        self.publish_plant()

    def publish_plant(self):
        msg = PlantEnergy(machines=[self.latest_machine[name] for name in self.machine_units
                                    if name in self.latest_machine])
        msg.header.stamp = self.get_clock().now().to_msg()
        power = sum(m.average_power for m in msg.machines if math.isfinite(m.average_power))
        msg.average_power = float(power)
        msg.energy_per_hour = float(power * 3600.0)
        msg.cumulative_mass = self.cumulative_mass
        msg.cumulative_energy = self.specific_energy * self.cumulative_mass
        msg.cumulative_energy_kwh = msg.cumulative_energy / JOULES_PER_KWH
        self.plant_pub.publish(msg)

    def on_timer(self):
        compressor = self.plant.compressor
        msg = CompressorState(name=compressor.name, delivery_pressure=self.delivery_pressure,
                              inlet_pressure=float(compressor.inlet_pressure),
                              inlet_temperature=float(compressor.inlet_temperature),
                              inlet_density=self.inlet_density,
                              specific_power=self.specific_power,
                              specific_energy=self.specific_energy,
                              averaging_window=self.window)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.mass_flow = float(self.mass_flow())
        msg.electrical_power = self.specific_energy * msg.mass_flow
        msg.cumulative_mass = self.cumulative_mass
        msg.cumulative_energy = self.specific_energy * self.cumulative_mass
        msg.cumulative_energy_kwh = msg.cumulative_energy / JOULES_PER_KWH
        msg.stale_units = [f"{u.machine}/{u.name}" for u in self.units.values()
                           if u.alive is False]
        self.state_pub.publish(msg)
        self.publish_plant()

    def collect_diagnostics(self):
        lost = [u for u in self.units.values() if u.liveness.lost]
        ended = [u for u in self.units.values() if u.liveness.ended]
        missing = self.presence.missing(time.monotonic())
        missing_text = (f"not seen within {self.presence.grace_period:g} s of the start: "
                        + ", ".join(f"unit {m}/{u}" for m, u in missing)) if missing else ""
        if lost:
            level = "ERROR"
            message = "; ".join([f"unit {u.machine}/{u.name}: draw publisher lost (liveliness), "
                                 f"its mass so far kept ({u.cumulative:.6g} kg)" for u in lost]
                                + ([missing_text] if missing else []))
        elif missing:
            level = "WARN"
            message = missing_text
        elif ended:
            level = "OK"
            message = (f"serving {len(self.units) - len(ended)} of {len(self.units)} units; "
                       f"{len(ended)} stopped, their masses kept")
        else:
            level = "OK"
            message = f"serving {len(self.units)} units"
        values = {"cumulative_mass": self.cumulative_mass,
                  "specific_energy": self.specific_energy,
                  "lost_units": ",".join(f"{u.machine}/{u.name}" for u in lost),
                  "ended_units": ",".join(f"{u.machine}/{u.name}" for u in ended),
                  "missing_units": ",".join(f"{m}/{u}" for m, u in missing)}
        for u in self.units.values():
            values[f"{u.machine}/{u.name}.cumulative_mass"] = u.cumulative
            values[f"{u.machine}/{u.name}.messages"] = u.messages
            values[f"{u.machine}/{u.name}.alive"] = u.alive
            values[f"{u.machine}/{u.name}.reports"] = u.reports
        return level, message, values

    def finish(self, timeout=1.0):
        """Publish the last state and diagnostics (after the actuators' last draws); wait up
        to ``timeout`` [s] for their delivery."""
        self.on_timer()
        self.diagnostics.publish()
        if timeout > 0:
            wait_for_delivery([self], timeout)


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def main(argv=None):
    """Entry point of ``compressor_node``."""
    return node_main("compressor_node", "Plant electrical energy at the compressor from every "
                     "actuation unit's air draw (see docs/interface.md).", PARAMS,
                     CompressorNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
