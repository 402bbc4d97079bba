"""The ``actuator_node``: one actuation unit of the plant YAML, integrated in real time.

The node maps messages to and from a :class:`~pneumo_twin.models.live_unit.LiveUnit` (the
unit's model, its queue of stamped commands and its supply filter, plain Python) whose time is
locked to the node's ROS clock (the wall clock, or ``/clock`` with ``use_sim_time``). A timer
at ``rate`` advances the unit to "now" once per tick, split at the stamp of each valve command
that falls inside the tick (a command stamped in the past is applied on arrival). Inputs:
``/<machine>/<unit>/valve_command`` (ValveCommand) and ``/<machine>/<unit>/supply``
(SupplyPressure, low-pass filtered as in the offline model,
:class:`~pneumo_twin.models.coupling.SupplyFilter`). Outputs:

- ``/<machine>/<unit>/state`` (ActuatorState) at ``state_rate``, and one extra state at each
  end-stop contact or release, stamped at the event (the end-stop sensor a real controller
  reads);
- ``/<machine>/<unit>/supply_draw`` (SupplyDraw) at ``draw_rate``: the CUMULATIVE supply-port
  mass on a grid of ``draw_sample_period``, so a lost message loses no mass; a last message
  on shutdown;
- ``/<machine>/<unit>/cycle_report`` (CycleReport) at the end of every work cycle: at the next
  EXTEND, or at a command whose ``cycle_index`` is above the current cycle's (the end marker
  of a controller that stops);
- ``/diagnostics`` at ~1 Hz: lag behind the clock, overruns (WARN), cumulative mass.

Real time: ``lag`` is the clock time at the end of a tick minus the model time it reached
(the tick's start); ``tick_delay`` how much later than one period after the previous tick a
tick started. A tick with either above ``lag_limit`` is an overrun: counted and reported at
WARN level until ``diagnostics_period`` passes without one. The figures (``max_lag``,
``lag_p50``, ``lag_p99``, ``max_tick_delay``, ``tick_delay_p99``, ``overruns``, ``ticks``)
count from the first valve command on (the start-up of a plant's processes is not counted).

Offers: ActuatorNode, PARAMS, main.
"""

from __future__ import annotations

import time

from rclpy.event_handler import SubscriptionEventCallbacks

from pneumo_msgs.msg import SupplyPressure, ValveCommand
from pneumo_twin.models.coupling import (DEFAULT_COUPLING_INTERVAL, DEFAULT_SUPPLY_FILTER_TIME,
                                         initial_supply_state)
from pneumo_twin.models.cycle_energy import energy_reference
from pneumo_twin.models.live_unit import LiveUnit
from pneumo_twin.models.throttle_target import resolve_unit
from pneumo_twin.models.measured import plant_specific_energy
from pneumo_twin.models.realtime import TickStats
from pneumo_twin.nodes import interface
from pneumo_twin.nodes.unit_messages import (EVENT_PHASE, create_unit_publishers, draw_message,
                                             phase_of, report_message, state_message)
from pneumo_twin.nodes.clock import ModelClock
from pneumo_twin.nodes.diagnostics import Diagnostics, PublisherLiveness
from pneumo_twin.nodes.params import (DIAGNOSTICS_PERIOD_PARAM, INJECT_DELAY_PARAM,
                                      LAG_LIMIT_PARAM, PLANT_PARAMS, RELATIVE_TOLERANCE_PARAM,
                                      Param, declare_params, load_plant_selection,
                                      range_check_callback)
from pneumo_twin.nodes.runtime import TwinNode, node_main
from pneumo_twin.warmup import warm_up

__all__ = ["ActuatorNode", "PARAMS", "main"]

PARAMS = PLANT_PARAMS + (
    Param("unit", "", "actuation unit name in the machine (required)"),
    Param("rate", 100.0, "model tick rate [Hz]: the model is advanced to the clock this often",
          floats=(1.0, 1000.0)),
    Param("state_rate", 100.0, "ActuatorState publication rate [Hz] (at most the tick rate)",
          floats=(0.1, 1000.0), read_only=False),
    Param("draw_rate", 50.0, "SupplyDraw publication rate [Hz] (each message carries the "
          "samples since the previous one)", floats=(1.0, 1000.0)),
    Param("draw_sample_period", DEFAULT_COUPLING_INTERVAL,
          "spacing of the cumulative-mass samples in SupplyDraw [s]", floats=(1e-4, 0.1)),
    Param("supply_filter_time", DEFAULT_SUPPLY_FILTER_TIME,
          "time constant of the low-pass filter on the received supply pressure [s], "
          "0 = none", floats=(0.0, 1.0)),
    RELATIVE_TOLERANCE_PARAM,
    LAG_LIMIT_PARAM,
    DIAGNOSTICS_PERIOD_PARAM,
    Param("drop_every_n_draw", 0, "TESTING: do not publish every n-th SupplyDraw message "
                                  "(0 = publish all) [-]", integers=(0, 1_000_000),
          read_only=False),
    INJECT_DELAY_PARAM,
)

LAG_HISTORY = 6000  # ticks kept for the lag percentiles of the diagnostics (60 s at 100 Hz)


class ActuatorNode(TwinNode):
    """One actuation unit in real time (see the module docstring).

    Raises
    ------
    ConfigError, NodeStartError, DomainError
        For a bad configuration, selection or parameter (one line).
    """

    def __init__(self, node_name="actuator_node", **kwargs):
        super().__init__(node_name, **kwargs)
        values = declare_params(self, PARAMS)
        selection = load_plant_selection(values["config"], values["machine"], values["unit"])
        self.plant, self.machine, raw_unit = (selection.plant, selection.machine,
                                              selection.unit)
        self.unit = resolve_unit(raw_unit, self.plant.ambient,
                                 supply_pressure=self.machine.supply_pressure,
                                 supply_temperature=self.machine.supply_temperature)
        self.specific_energy = plant_specific_energy(self.plant, selection.config_dir)
        self.reference = energy_reference(self.plant, self.machine, self.unit,
                                          self.specific_energy)
        self.period = 1.0 / values["rate"]
        self.state_period = 1.0 / values["state_rate"]
        self.draw_period = float(values["draw_sample_period"])
        self.draw_publish_period = 1.0 / values["draw_rate"]
        self._draw_due = 0.0
        self.lag_limit = float(values["lag_limit"])
        self.drop_every = int(values["drop_every_n_draw"])
        self.inject_delay = float(values["inject_delay"])

        # The unit's model, its command queue and supply filter (plain Python).
        pressure, temperature = initial_supply_state(self.machine, self.plant.ambient)
        self.live = LiveUnit(self.unit, self.plant.ambient, supply_pressure=pressure,
                             supply_temperature=temperature,
                             supply_filter_time=values["supply_filter_time"],
                             sample_period=self.draw_period,
                             relative_tolerance=values["relative_tolerance"])
        self.model = self.live.model
        # Load the compiled kernels now, not in the first tick. A stale cache is cleared by
        # scripts/setup and the test session, not by node processes starting side by side.
        warm_up(supply=False, clear_stale=False)
        self.clock = ModelClock(self)
        self._supply_messages = 0
        self._draw_samples = []       # rows (time, cumulative, flow) not yet published
        self._last_draw = (0.0, 0.0)  # (model time, cumulative mass) of the last sample
        self._draw_messages = 0
        self._draw_dropped = 0
        self._state_due = 0.0
        self.stats = TickStats(self.period, self.lag_limit, history=LAG_HISTORY)
        self.cycles = 0
        self._supply_liveness = PublisherLiveness()
        self._cycling = False

        machine, unit = self.machine.name, self.unit.name
        self.state_pub, self.draw_pub, self.report_pub = create_unit_publishers(self, machine,
                                                                                unit)
        self.command_sub = self.create_subscription(
            ValveCommand, interface.valve_command_topic(machine, unit), self.on_command,
            interface.COMMAND_QOS)
        self.supply_sub = self.create_subscription(
            SupplyPressure, interface.supply_topic(machine, unit), self.on_supply,
            interface.SUPPLY_QOS,
            event_callbacks=SubscriptionEventCallbacks(liveliness=self.on_supply_liveliness))
        self.diagnostics = Diagnostics(self, f"pneumo_twin/{machine}/{unit}/actuator",
                                       f"{machine}/{unit}", values["diagnostics_period"],
                                       self.collect_diagnostics)
        self.add_on_set_parameters_callback(range_check_callback(PARAMS))
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.timer = self.create_timer(self.period, self.on_tick)

    # -- parameters -----------------------------------------------------------------------

    def on_parameters_set(self, parameters):
        for parameter in parameters:
            if parameter.name == "state_rate":
                self.state_period = 1.0 / parameter.value
            elif parameter.name == "lag_limit":
                self.lag_limit = self.stats.lag_limit = float(parameter.value)
            elif parameter.name == "drop_every_n_draw":
                self.drop_every = int(parameter.value)
            elif parameter.name == "inject_delay":
                self.inject_delay = float(parameter.value)
            elif parameter.name == "diagnostics_period":
                self.diagnostics.set_period(float(parameter.value))

    # -- inputs ---------------------------------------------------------------------------

    def on_command(self, msg):
        """Queue a valve command at its stamp (model time)."""
        if msg.unit and msg.unit != self.unit.name:
            return
        if not self.clock.started:
            return
        command = 1.0 if msg.command == ValveCommand.EXTEND else 0.0
        self.live.push_command(self.clock.to_model(msg.header.stamp), command,
                               int(msg.cycle_index))

    def on_supply(self, msg):
        """Filter the received valve-inlet samples (held input between samples)."""
        if not self.clock.started or not msg.pressure:
            return
        self.live.receive_supply(self.clock.to_model(msg.header.stamp), msg.sample_period,
                                 msg.pressure, msg.temperature)
        self._supply_messages += 1

    def on_supply_liveliness(self, info):
        self._supply_liveness.update(info)
        self.diagnostics.publish_if_changed()

    # -- the tick -------------------------------------------------------------------------

    def on_tick(self):
        target = self.clock.now()
        if target is None or target <= self.model.time:
            return
        if self._cycling is False and len(self.live.commands):
            # real-time figures count from the first valve command on
            self._cycling = True
            self.stats.reset()
        if self.inject_delay > 0.0:
            end = time.perf_counter() + self.inject_delay
            while time.perf_counter() < end:
                pass
        self.advance_to(target)
        if target >= self._draw_due:
            self.publish_draw()
            self._draw_due = target + self.draw_publish_period * 0.999
        if target >= self._state_due:
            self.publish_state()
            self._state_due = target + self.state_period * 0.999
        last_overrun = self.stats.last_overrun
        if self.stats.record(target, self.clock.now() - target):
            if last_overrun < target - self.diagnostics_period_s():
                self.diagnostics.publish()

    def diagnostics_period_s(self):
        return float(self.get_parameter("diagnostics_period").value)

    def advance_to(self, target):
        """Advance the unit to ``target`` [s] and publish its events and completed cycles."""
        self.live.advance_to(target)
        output = self.live.take()
        self._draw_samples.extend(output.draw)
        for event in output.events:
            if event.kind in EVENT_PHASE:
                self.publish_event_state(event)
        for record in output.records:
            self.publish_report(record)

    # -- outputs --------------------------------------------------------------------------

    def publish_draw(self):
        """Publish the cumulative-mass samples gathered since the last message."""
        rows, self._draw_samples = self._draw_samples, []
        if not rows:
            return
        self._draw_messages += 1
        if self.drop_every > 0 and self._draw_messages % self.drop_every == 0:
            self._draw_dropped += 1
            self._last_draw = (float(rows[-1][0]), float(rows[-1][1]))
            return
        self._send_draw(rows)

    def _send_draw(self, rows):
        msg = draw_message(self.clock, self.machine.name, self.unit.name,
                           self.live.open_cycle_index, rows, self.draw_period)
        self._last_draw = (float(rows[-1][0]), float(rows[-1][1]))
        self.draw_pub.publish(msg)

    def publish_final_draw(self):
        """Publish the pending samples and one last sample at the model time (never dropped)."""
        rows, self._draw_samples = self._draw_samples, []
        if rows:
            self._send_draw(rows)
        if not rows or rows[-1][0] < self.model.time:
            self._send_draw([self.live.final_draw_row()])

    def _state_msg(self, stamp_time, y, command, phase, row=None):
        supply = self.live.filter
        return state_message(self.clock, self.unit.name, self.live.open_cycle_index, stamp_time,
                             y, command, phase, supply.pressure, supply.temperature, row)

    def publish_state(self):
        """The state at the model time (flows from the last draw sample)."""
        command = self.live.command
        self.state_pub.publish(self._state_msg(
            self.model.time, self.model.state, command, phase_of(command, self.model.contact),
            self.live.last_row))

    def publish_event_state(self, event):
        """The state at an end-stop event, stamped at the event (flows unknown: NaN)."""
        self.state_pub.publish(self._state_msg(event.time, event.state, event.valve_command,
                                               EVENT_PHASE[event.kind]))

    def publish_report(self, record):
        """CycleReport of a completed cycle."""
        self.report_pub.publish(report_message(self.clock, self.machine.name, self.unit.name,
                                               record, self.reference))
        self.cycles += 1

    def collect_diagnostics(self):
        stats = self.stats
        now = self.clock.now() or 0.0
        if now - stats.last_overrun < self.diagnostics_period_s():
            level = "WARN"
            message = (f"behind real time: lag {stats.last_lag * 1e3:.2f} ms, max "
                       f"{stats.max_lag * 1e3:.2f} ms, max tick delay "
                       f"{stats.max_delay * 1e3:.2f} ms, {stats.overruns} overruns")
        elif self._supply_liveness.alive is False:
            level = "WARN"
            message = ("supply publisher " + ("stopped" if self._supply_liveness.ended
                                              else "lost (liveliness)")
                       + ": holding the last supply pressure")
        else:
            level = "OK"
            message = f"real time, {stats.overruns} overruns"
        values = dict(stats.summary(), model_time=self.model.time,
                      cumulative_mass=self._last_draw[1],
                      cumulative_mass_time=self._last_draw[0],
                      draw_messages=self._draw_messages, draw_dropped=self._draw_dropped,
                      cycles=self.cycles, supply_pressure=float(self.live.filter.pressure),
                      supply_messages=self._supply_messages)
        return level, message, values

    def finish(self, timeout=1.0):
        """Publish the last cumulative mass and diagnostics; wait up to ``timeout`` [s] each
        for their delivery (0: no wait)."""
        self.publish_final_draw()
        if timeout > 0:
            self.draw_pub.wait_for_all_acked(_duration(timeout))
        self.diagnostics.flush(timeout)


def _duration(seconds):
    from rclpy.duration import Duration

    return Duration(seconds=seconds)


def main(argv=None):
    """Entry point of ``actuator_node``."""
    return node_main("actuator_node", "Real-time twin of one pneumatic actuation unit of the "
                     "plant YAML (see docs/interface.md).", PARAMS, ActuatorNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
