"""The ``cycle_controller``: a machine-controller stand-in that plays the configured work cycles.

For every actuation unit of its machine it publishes ValveCommand on
``/<machine>/<unit>/valve_command``: EXTEND; when the unit's state shows the forward end-stop
reached (position within ``position_tolerance`` of the configured stroke, speed within
``velocity_tolerance`` of 0, as an end-stop sensor would) it sends RETRACT stamped t_d after
the state's stamp; when the rear end-stop is reached, EXTEND stamped t_s later, with
``cycle_index`` incremented. Commands are sent as soon as the end-stop is seen, stamped at the
time they take effect, and the actuator applies them at that stamp. After ``cycles`` cycles
(0 = forever) it sends, t_s after the last rear end-stop, a RETRACT carrying the next
``cycle_index``: the end marker that makes the actuator report the last cycle.

A real controller replaces this node by publishing the same ValveCommand messages.

Every unit starts together: once every unit's valve-command subscription is matched and its
state has been received (``wait_for_units``), the first EXTEND of all units is stamped
``start_delay`` later.

Offers: CycleController, PARAMS, main.
"""

from __future__ import annotations


from pneumo_msgs.msg import ActuatorState, ValveCommand
from pneumo_twin.nodes import interface
from pneumo_twin.nodes.clock import ModelClock
from pneumo_twin.nodes.diagnostics import CountingPublisher, Diagnostics
from pneumo_twin.nodes.params import (DIAGNOSTICS_PERIOD_PARAM, PLANT_PARAMS, NodeStartError,
                                      Param, declare_params, load_plant_selection,
                                      range_check_callback)
from pneumo_twin.nodes.runtime import TwinNode, node_main

__all__ = ["CycleController", "PARAMS", "main"]

PARAMS = PLANT_PARAMS + (
    Param("units", [""], "units to drive (string array); empty: every unit of the machine"),
    Param("cycles", 0, "work cycles per unit, 0 = forever [-]", integers=(0, 100_000_000)),
    Param("position_tolerance", 1e-3, "end-stop sensor window on the position [m]",
          floats=(1e-6, 0.1), read_only=False),
    Param("velocity_tolerance", 1e-2, "end-stop sensor window on the speed [m/s]",
          floats=(1e-6, 1.0), read_only=False),
    Param("start_delay", 1.0, "time from the units being ready to the first EXTEND [s]",
          floats=(0.0, 60.0)),
    Param("wait_for_units", True, "start only when every unit's command subscription is "
                                  "matched and its state received"),
    DIAGNOSTICS_PERIOD_PARAM,
)


class _Unit:
    def __init__(self, unit, publisher):
        self.name = unit.name
        self.stroke = float(unit.stroke)
        self.dwell_time = float(unit.work_cycle.dwell_time)
        self.stop_time = float(unit.work_cycle.stop_time)
        self.publisher = publisher
        self.phase = "waiting"       # waiting, extend, retract, done
        self.command_time = None     # model time the last command takes effect
        self.cycle_index = 0
        self.state_seen = False


class CycleController(TwinNode):
    """Plays the configured work cycles of one machine (see the module docstring)."""

    def __init__(self, node_name="cycle_controller", **kwargs):
        super().__init__(node_name, **kwargs)
        values = declare_params(self, PARAMS)
        selection = load_plant_selection(values["config"], values["machine"])
        self.machine = selection.machine
        wanted = [name for name in values["units"] if name]
        known = {unit.name: unit for unit in self.machine.units}
        unknown = [name for name in wanted if name not in known]
        if unknown:
            raise NodeStartError(f"parameter units: no unit {unknown[0]!r} in machine "
                                 f"{self.machine.name} (has: {', '.join(known)})")
        chosen = [known[name] for name in wanted] if wanted else list(self.machine.units)
        self.cycles = int(values["cycles"])
        self.position_tolerance = float(values["position_tolerance"])
        self.velocity_tolerance = float(values["velocity_tolerance"])
        self.start_delay = float(values["start_delay"])
        self.wait_for_units = bool(values["wait_for_units"])
        self.clock = ModelClock(self)
        self.started_at = None
        self.units = {}
        name = self.machine.name
        for unit in chosen:
            publisher = self.create_publisher(ValveCommand,
                                              interface.valve_command_topic(name, unit.name),
                                              interface.COMMAND_QOS,
                                              publisher_class=CountingPublisher)
            self.units[unit.name] = _Unit(unit, publisher)
        self.state_subs = [self.create_subscription(
            ActuatorState, interface.state_topic(name, unit_name),
            lambda msg, unit_name=unit_name: self.on_state(unit_name, msg), interface.STATE_QOS)
            for unit_name in self.units]
        self.diagnostics = Diagnostics(self, f"pneumo_twin/{name}/cycle_controller", name,
                                       values["diagnostics_period"], self.collect_diagnostics)
        self.add_on_set_parameters_callback(range_check_callback(PARAMS))
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.timer = self.create_timer(0.05, self.on_timer)

    def on_parameters_set(self, parameters):
        for parameter in parameters:
            if parameter.name == "position_tolerance":
                self.position_tolerance = float(parameter.value)
            elif parameter.name == "velocity_tolerance":
                self.velocity_tolerance = float(parameter.value)
            elif parameter.name == "diagnostics_period":
                self.diagnostics.set_period(float(parameter.value))

    @property
    def done(self):
        """True when every unit played its cycles (never with cycles = 0)."""
        return all(unit.phase == "done" for unit in self.units.values())

    def ready(self):
        """True when every unit can be started."""
        if not self.wait_for_units:
            return True
        return all(unit.state_seen and unit.publisher.get_subscription_count() > 0
                   for unit in self.units.values())

    def on_timer(self):
        now = self.clock.now()
        if now is None or self.started_at is not None:
            return
        if self.ready():
            self.started_at = now + self.start_delay
            for unit in self.units.values():
                self.send(unit, ValveCommand.EXTEND, self.started_at, 1)
                unit.phase = "extend"
            self.get_logger().info(f"starting {len(self.units)} units")
            self.diagnostics.publish()

    def send(self, unit, command, model_time, cycle_index):
        msg = ValveCommand(unit=unit.name, command=command, cycle_index=cycle_index)
        self.clock.to_stamp(model_time, msg.header.stamp)
        unit.command_time = model_time
        unit.cycle_index = cycle_index
        unit.publisher.publish(msg)

    def on_state(self, unit_name, msg):
        unit = self.units[unit_name]
        unit.state_seen = True
        if unit.phase in ("waiting", "done") or not self.clock.started:
            return
        stamp = self.clock.to_model(msg.header.stamp)
        if stamp < unit.command_time - 1e-9 or abs(msg.velocity) > self.velocity_tolerance:
            return
        if unit.phase == "extend" and msg.valve_command == ValveCommand.EXTEND \
                and msg.position >= unit.stroke - self.position_tolerance:
            self.send(unit, ValveCommand.RETRACT, stamp + unit.dwell_time, unit.cycle_index)
            unit.phase = "retract"
        elif unit.phase == "retract" and msg.valve_command == ValveCommand.RETRACT \
                and msg.position <= self.position_tolerance:
            if self.cycles and unit.cycle_index >= self.cycles:
                self.send(unit, ValveCommand.RETRACT, stamp + unit.stop_time,
                          unit.cycle_index + 1)
                unit.phase = "done"
                if self.done:
                    self.get_logger().info("all cycles played")
                    self.diagnostics.publish()
            else:
                self.send(unit, ValveCommand.EXTEND, stamp + unit.stop_time,
                          unit.cycle_index + 1)
                unit.phase = "extend"

    def collect_diagnostics(self):
        if self.started_at is None:
            waiting = [u.name for u in self.units.values()
                       if not (u.state_seen and u.publisher.get_subscription_count() > 0)]
            level, message = "OK", f"waiting for units: {', '.join(waiting) or 'none'}"
        elif self.done:
            level, message = "OK", f"done: {self.cycles} cycles per unit"
        else:
            level, message = "OK", "playing work cycles"
        values = {f"{u.name}.cycle": u.cycle_index for u in self.units.values()}
        values.update({f"{u.name}.phase": u.phase for u in self.units.values()})
        return level, message, values

    def finish(self, timeout=1.0):
        """Publish the last diagnostics (its published counts final); wait up to ``timeout``
        [s] for its delivery."""
        self.diagnostics.flush(timeout)


def main(argv=None):
    """Entry point of ``cycle_controller``."""
    return node_main("cycle_controller", "Machine-controller stand-in: plays the configured "
                     "work cycles on the valve-command topics (see docs/interface.md).",
                     PARAMS, CycleController, argv)


if __name__ == "__main__":
    raise SystemExit(main())
