"""The ``machine_node``: a machine of the plant YAML composed in one process, stepped by one timer.

As a ROS 2 component container holds several nodes, the process holds one rclpy node per
actuation unit (``<machine>_<unit>_actuator``: its state, supply draw, cycle report and
diagnostics), the machine's distribution node (``<machine>_distribution``: the
DistributionState, the machine's real-time figures and the parameters) and, when no real
controller is connected, the controller stand-in (``<machine>_cycle_controller``: the valve
commands it plays). One timer advances the machine's co-simulation
(:class:`~pneumo_twin.models.live_machine.LiveMachine`, which is the offline
:class:`~pneumo_twin.models.machine.MachineCoSimulation`) to the clock, then the nodes
publish what it produced. The units and their supply are coupled inside the process exactly
as offline (``coupling``, default ``line``: no filter, no transport delay), so each unit's
per-cycle air mass is the offline model's.

Valve commands (``controller``):

- ``work_cycle`` (default): the configured work cycles, played in the process on the models'
  own end-stop events (the offline controller); the commands are published on
  ``/<machine>/<unit>/valve_command`` stamped at the switch, for recordings and HMIs;
- ``stamped``: a real controller's ValveCommand messages on the same topics, each applied at its
  stamp (at the next block when it arrives late), EXTEND/RETRACT and the end marker as for
  ``actuator_node``.

Outputs per unit: ``state`` at ``state_rate`` and at every end-stop contact or release (stamped
at the event), ``supply_draw`` at ``draw_rate`` carrying the cumulative supply-port mass on a
grid of ``draw_sample_period`` (a lost message loses no mass), ``cycle_report`` per completed
cycle; per machine ``distribution`` at ``distribution_state_rate``. No SupplyPressure: nothing
crosses a process boundary between the units and their supply; p_s is in each ActuatorState.

Real time: ``lag`` is the clock time at the end of a tick minus the model time reached, the
part of a block the clock is into not counted (the model stops at block ends: 10 ms blocks
with the ideal supply), ``tick_delay`` how much later than one period a tick started; either
above ``lag_limit`` is an overrun, reported at WARN on ``/diagnostics`` with how far behind
the machine runs. A machine that falls behind (a busy host) computes the missed blocks at the
next ticks, at most ``max_catch_up`` per tick: no block, cycle or mass is skipped, only
published late.

Offers: MachineNode, UnitNode, PARAMS, EXTENDED_RATE, IDEAL_RATE, build_machine, main.
"""

from __future__ import annotations

import math
import time

from pneumo_msgs.msg import DistributionState, ValveCommand
from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.models.coupling import COUPLINGS, DEFAULT_COUPLING, DEFAULT_GRID_SPACING
from pneumo_twin.models.cycle_energy import energy_reference
from pneumo_twin.models.live_machine import CONTROLLERS, LiveMachine
from pneumo_twin.models.realtime import TickStats
from pneumo_twin.models.measured import plant_specific_energy
from pneumo_twin.models.throttle_target import resolve_machine_units
from pneumo_twin.nodes import interface
from pneumo_twin.nodes.clock import ModelClock
from pneumo_twin.nodes.diagnostics import CountingPublisher, Diagnostics
from pneumo_twin.nodes.params import (DIAGNOSTICS_PERIOD_PARAM, INJECT_DELAY_PARAM,
                                      LAG_LIMIT_PARAM, PLANT_PARAMS, RELATIVE_TOLERANCE_PARAM,
                                      NodeStartError, Param, declare_params, load_plant_selection,
                                      range_check_callback)
from pneumo_twin.nodes.runtime import TwinNode, node_main, wait_for_delivery
from pneumo_twin.nodes.unit_messages import (EVENT_PHASE, create_unit_publishers, draw_message,
                                             phase_of, report_message, state_message)
from pneumo_twin.warmup import warm_up

__all__ = ["MachineNode", "UnitNode", "PARAMS", "EXTENDED_RATE", "IDEAL_RATE", "build_machine",
           "main"]

EXTENDED_RATE = 500.0
"""Default tick rate of a machine with the extended supply [Hz]."""
IDEAL_RATE = 200.0
"""Default tick rate of a machine with the ideal supply [Hz] (10 ms blocks)."""

PARAMS = PLANT_PARAMS + (
    Param("controller", "work_cycle", "where the valve commands come from: work_cycle (the "
                                      "configured cycles, played here) or stamped (a real "
                                      "controller's ValveCommand topics)"),
    Param("coupling", DEFAULT_COUPLING, "units-to-supply coupling: line (the offline "
                                        "default) or filter (cheaper in longer blocks; "
                                        "see docs/interface.md)"),
    Param("block", 0.0, "coupling block [s]; 0: the offline default of the coupling (line: "
                        "6 grid transits, 0.43 ms on the 40 mm grid, or the shortest supply "
                        "pipe's transit; filter: 2 ms; ideal supply: 10 ms)",
          floats=(0.0, 0.1)),
    Param("supply_model", "", "override of the machine's supply_model: ideal or extended; "
                              "empty: as configured"),
    Param("grid_spacing", DEFAULT_GRID_SPACING, "cell width of the supply pipes [m] "
          "(extended supply)", floats=(0.005, 0.5)),
    Param("rate", 0.0, "tick rate [Hz]: the machine is advanced to the clock this often; 0: "
                       f"{EXTENDED_RATE:g} Hz with the extended supply (0.43 ms blocks: short "
                       f"ticks keep the lag low), {IDEAL_RATE:g} Hz with the ideal supply",
          floats=(0.0, 1000.0)),
    Param("max_catch_up", 0.05, "most model time one tick computes [s]: a machine behind the "
          "clock catches up over several ticks, so that it goes on publishing",
          floats=(1e-3, 10.0), read_only=False),
    Param("state_rate", 25.0, "ActuatorState rate per unit [Hz] (HMIs; end-stop events are "
                              "published besides)", floats=(0.1, 1000.0), read_only=False),
    Param("draw_rate", 10.0, "SupplyDraw rate per unit [Hz] (each message carries the samples "
                             "since the previous one)", floats=(0.1, 1000.0), read_only=False),
    Param("draw_sample_period", 2e-3, "spacing of the cumulative-mass samples in SupplyDraw "
          "[s]", floats=(1e-4, 0.1)),
    Param("distribution_state_rate", 10.0, "DistributionState rate [Hz]",
          floats=(0.1, 1000.0), read_only=False),
    Param("cycles", 0, "work cycles per unit of the work_cycle controller, 0 = without end; "
                       "the last one ends t_s after its rear contact [-]",
          integers=(0, 100_000_000)),
    Param("start_delay", 1.0, "model time of the first forward switch of the work_cycle "
                              "controller [s]", floats=(0.0, 60.0)),
    RELATIVE_TOLERANCE_PARAM,
    LAG_LIMIT_PARAM,
    DIAGNOSTICS_PERIOD_PARAM,
    INJECT_DELAY_PARAM,
)

_LIGHT = {"start_parameter_services": False, "enable_rosout": False}
"""Node options of the per-unit nodes: no parameter services and no rosout publisher (the
machine's distribution node holds the parameters and logs), fewer entities in the wait set."""


class UnitNode(TwinNode):
    """One actuation unit of a machine process: its topics and diagnostics.

    The unit's model is the ``index``-th model of the machine's ``LiveMachine``; the node only
    maps what it produced to messages.
    """

    def __init__(self, machine_node, index, unit, reference, *, context=None):
        machine = machine_node.machine
        super().__init__(f"{machine.name}_{unit.name}_actuator", context=context, **_LIGHT)
        self.machine_node = machine_node
        self.index = index
        self.unit = unit
        self.reference = reference
        self.clock = machine_node.clock
        self.live = machine_node.live
        self.drop_every = 0
        self._draw_rows = []
        self._last_draw = (0.0, 0.0)
        self._last_row = None
        self.draw_messages = 0
        self.draw_dropped = 0
        self.cycles = 0
        m, u = machine.name, unit.name
        self.state_pub, self.draw_pub, self.report_pub = create_unit_publishers(self, m, u)
        if self.live.controller_kind == "stamped":
            self.command_sub = self.create_subscription(
                ValveCommand, interface.valve_command_topic(m, u), self.on_command,
                interface.COMMAND_QOS)
        self.diagnostics = Diagnostics(self, f"pneumo_twin/{m}/{u}/actuator", f"{m}/{u}",
                                       machine_node.diagnostics_period, self.collect_diagnostics)

    def on_command(self, msg):
        """Queue a real controller's command at its stamp (model time)."""
        if (msg.unit and msg.unit != self.unit.name) or not self.clock.started:
            return
        command = 1.0 if msg.command == ValveCommand.EXTEND else 0.0
        self.live.push_command(self.index, self.clock.to_model(msg.header.stamp), command,
                               int(msg.cycle_index))
        self.machine_node.count_from(self.live.time)

    # -- outputs --------------------------------------------------------------------------

    def take(self, output):
        """Publish the events and reports of ``output`` (``UnitOutput``); keep its draws."""
        if output.draw:
            self._draw_rows.extend(output.draw)
        for event in output.events:
            if event.kind in EVENT_PHASE:
                self.state_pub.publish(self._state(event.time, event.state,
                                                   event.valve_command,
                                                   EVENT_PHASE[event.kind]))
        for record in output.records:
            self.report_pub.publish(report_message(self.clock, self.machine_node.machine.name,
                                                   self.unit.name, record, self.reference))
            self.cycles += 1

    def _state(self, time, state, command, phase, row=None):
        pressure, temperature = self.live.supply_state()
        return state_message(self.clock, self.unit.name, self.live.open_cycle_index(self.index),
                             time, state, command, phase, pressure[self.index],
                             temperature[self.index], row)

    def publish_state(self):
        """The state at the model time."""
        model = self.live.model(self.index)
        command = self.live.valve_command(self.index)
        self.state_pub.publish(self._state(model.time, model.state, command,
                                           phase_of(command, model.contact), self._last_row))

    def publish_draw(self, final=False):
        """The cumulative-mass samples since the last message (``final``: never dropped, and
        a last sample at the model time)."""
        rows, self._draw_rows = self._draw_rows, []
        if final:
            model = self.live.model(self.index)
            if not rows or rows[-1][0] < model.time:
                rows.append((model.time, model.totals.supply_mass, math.nan))
        if not rows:
            return
        self._last_draw = (float(rows[-1][0]), float(rows[-1][1]))
        self.draw_messages += 1
        if not final and self.drop_every > 0 and self.draw_messages % self.drop_every == 0:
            self.draw_dropped += 1
            return
        self.draw_pub.publish(draw_message(self.clock, self.machine_node.machine.name,
                                           self.unit.name,
                                           self.live.open_cycle_index(self.index), rows,
                                           self.live.sample_period))

    def collect_diagnostics(self):
        level, message, values = self.machine_node.realtime_status()
        values = dict(values, cumulative_mass=self._last_draw[1],
                      cumulative_mass_time=self._last_draw[0],
                      draw_messages=self.draw_messages, draw_dropped=self.draw_dropped,
                      cycles=self.cycles,
                      supply_pressure=float(self.live.supply_state()[0][self.index]))
        return level, message, values



class ControllerNode(TwinNode):
    """The controller stand-in's topics: the valve commands played in the machine process."""

    def __init__(self, machine_node, *, context=None):
        machine = machine_node.machine
        super().__init__(f"{machine.name}_cycle_controller", context=context, **_LIGHT)
        self.machine_node = machine_node
        self.publishers_by_unit = [
            self.create_publisher(ValveCommand,
                                  interface.valve_command_topic(machine.name, unit.name),
                                  interface.COMMAND_QOS, publisher_class=CountingPublisher)
            for unit in machine.units]
        self.diagnostics = Diagnostics(self, f"pneumo_twin/{machine.name}/cycle_controller",
                                       machine.name, machine_node.diagnostics_period,
                                       self.collect_diagnostics)

    def publish_switches(self, index, switches):
        """ValveCommand of each valve switch (time [s], command, cycle index), at its stamp."""
        unit = self.machine_node.machine.units[index].name
        for switch_time, command, cycle_index in switches:
            msg = ValveCommand(unit=unit, cycle_index=int(cycle_index),
                               command=ValveCommand.EXTEND if command > 0.0
                               else ValveCommand.RETRACT)
            self.machine_node.clock.to_stamp(switch_time, msg.header.stamp)
            self.publishers_by_unit[index].publish(msg)

    def collect_diagnostics(self):
        live = self.machine_node.live
        values = {f"{name}.cycle": live.open_cycle_index(j)
                  for j, name in enumerate(live.unit_names)}
        return "OK", "playing work cycles", values



class MachineNode(TwinNode):
    """A machine composed in one process (see the module docstring): the distribution node,
    the timer and the parameters; ``units`` and ``controller`` are its other nodes."""

    def __init__(self, node_name: str = "machine_node", *, context=None,
                 parameter_overrides=None) -> None:
        super().__init__(node_name, context=context,
                         parameter_overrides=parameter_overrides or [])
        values = declare_params(self, PARAMS)
        selection = load_plant_selection(values["config"], values["machine"])
        self.plant, machine = selection.plant, selection.machine
        for name, allowed in (("controller", CONTROLLERS), ("coupling", COUPLINGS)):
            if values[name] not in allowed:
                raise NodeStartError(f"parameter {name} = {values[name]!r}: must be one of "
                                     + ", ".join(allowed))
        override = values["supply_model"]
        if override and override not in ("ideal", "extended"):
            raise NodeStartError(f"parameter supply_model = {override!r}: must be ideal, "
                                 "extended or empty")
        self.diagnostics_period = float(values["diagnostics_period"])
        extended = (override or machine.supply_model) == "extended"
        rate = values["rate"] or (EXTENDED_RATE if extended else IDEAL_RATE)
        self.period = 1.0 / rate
        self.state_period = 1.0 / values["state_rate"]
        self.draw_period = 1.0 / values["draw_rate"]
        self.distribution_period = 1.0 / values["distribution_state_rate"]
        self.inject_delay = float(values["inject_delay"])
        self.max_catch_up = float(values["max_catch_up"])
        units = resolve_machine_units(machine, self.plant.ambient)
        options = {"coupling": values["coupling"], "units": units,
                   "relative_tolerance": values["relative_tolerance"]}
        if override:
            options["supply_model"] = override
        if (override or machine.supply_model) == "extended":
            options["grid_spacing"] = values["grid_spacing"]
        if values["block"] > 0.0:
            options["block"] = float(values["block"])
        # load the compiled kernels now, not in the first ticks (about 1 s from numba's cache)
        warm_up(supply=extended, clear_stale=False)
        self.live = LiveMachine(self.plant, machine, controller=values["controller"],
                                start_time=values["start_delay"],
                                cycles=int(values["cycles"]) or None,
                                sample_period=values["draw_sample_period"], **options)
        self.machine = self.live.machine
        specific_energy = plant_specific_energy(self.plant, selection.config_dir)
        self.clock = ModelClock(self, start=False)       # origin at the first tick
        self.stats = TickStats(self.period, values["lag_limit"])
        # real-time figures count from the first valve command on (not the start-up)
        self._count_from = (float(values["start_delay"]) if values["controller"] == "work_cycle"
                            else math.inf)
        self._counting = False
        self._due = {"distribution": 0.0}
        self._error = None
        self._cpu = {"integration": 0.0, "publishing": 0.0}   # main-thread CPU [s]
        self.units = [UnitNode(self, j, unit,
                               energy_reference(self.plant, self.machine, unit, specific_energy),
                               context=context)
                      for j, unit in enumerate(units)]
        for unit in self.units:
            phase = unit.index / len(self.units)
            unit.due = {"state": phase * self.state_period, "draw": phase * self.draw_period}
            name = f"{unit.unit.name}.drop_every_n_draw"
            self.declare_parameter(name, 0)
            unit.drop_every = int(self.get_parameter(name).value)
        self.controller = (ControllerNode(self, context=context)
                           if values["controller"] == "work_cycle" else None)
        self.state_pub = self.create_publisher(DistributionState,
                                               interface.distribution_topic(self.machine.name),
                                               interface.STATE_QOS,
                                               publisher_class=CountingPublisher)
        self.diagnostics = Diagnostics(self, f"pneumo_twin/{self.machine.name}/distribution",
                                       self.machine.name, self.diagnostics_period,
                                       self.collect_diagnostics)
        self.add_on_set_parameters_callback(range_check_callback(PARAMS))
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.timer = self.create_timer(self.period, self.on_tick)

    def count_from(self, model_time):
        """Count the real-time figures from ``model_time`` [s] on (at the latest)."""
        self._count_from = min(self._count_from, model_time)

    @property
    def nodes(self):
        """Every node of the machine process (this one first)."""
        return [self, *self.units] + ([self.controller] if self.controller else [])

    def on_parameters_set(self, parameters):
        for parameter in parameters:
            name, value = parameter.name, parameter.value
            if name == "state_rate":
                self.state_period = 1.0 / value
            elif name == "draw_rate":
                self.draw_period = 1.0 / value
            elif name == "distribution_state_rate":
                self.distribution_period = 1.0 / value
            elif name == "lag_limit":
                self.stats.lag_limit = float(value)
            elif name == "inject_delay":
                self.inject_delay = float(value)
            elif name == "max_catch_up":
                self.max_catch_up = float(value)
            elif name == "diagnostics_period":
                self.diagnostics_period = float(value)
                for node in self.nodes:
                    if hasattr(node, "diagnostics"):
                        node.diagnostics.set_period(float(value))
            elif name.endswith(".drop_every_n_draw"):
                for unit in self.units:
                    if name == f"{unit.unit.name}.drop_every_n_draw":
                        unit.drop_every = int(value)

    # -- the tick -------------------------------------------------------------------------

    def on_tick(self):
        start = self.clock.now()
        if start is None:
            return
        if not self._counting and self.live.time >= self._count_from:
            self._counting = True
            self.stats.reset()
        if self.inject_delay > 0.0:
            end = time.perf_counter() + self.inject_delay
            while time.perf_counter() < end:
                pass
        cpu = time.thread_time()
        if self._error is None:
            try:
                self.live.advance_to(min(start, self.live.time + self.max_catch_up))
            except (DomainError, SimulationError) as error:
                self._error = str(error).splitlines()[0]
                self.get_logger().error(f"machine {self.machine.name}: {self._error}; the "
                                        "machine stops here (its masses so far are kept)")
                self.diagnostics.publish()
        published = time.thread_time()
        self._cpu["integration"] += published - cpu
        for unit in self.units:
            output = self.live.take(unit.index)
            if self.controller is not None and output.switches:
                self.controller.publish_switches(unit.index, output.switches)
            unit.take(output)
        model_time = self.live.time
        # Each unit publishes at its own phase of the period (unit j at j / N of it), so that
        # the machine's messages spread over the ticks instead of coming all in one.
        for unit in self.units:
            if model_time >= unit.due["state"]:
                unit.publish_state()
                unit.due["state"] = _next_due(unit.due["state"], model_time, self.state_period)
            if model_time >= unit.due["draw"]:
                unit.publish_draw()
                unit.due["draw"] = _next_due(unit.due["draw"], model_time, self.draw_period)
        if model_time >= self._due["distribution"]:
            self.publish_state()
            self._due["distribution"] = model_time + self.distribution_period * 0.999
        # Lag: the clock at the end of the tick minus the model time it reached, not counting
        # the part of a block the clock is into (the model can only stop at block ends): the
        # tick's own time plus the whole blocks still owed.
        owed = math.floor((start - model_time) / self.live.block + 1e-9) * self.live.block
        lag = self.clock.now() - start + max(owed, 0.0)
        self._cpu["publishing"] += time.thread_time() - published
        if self.stats.record(start, lag) and self._counting:
            if self.stats.overruns == 1 or start - self._last_warned > self.diagnostics_period:
                self._last_warned = start
                self.diagnostics.publish()

    _last_warned = -math.inf

    def realtime_status(self) -> tuple[str, str, dict]:
        """``(level, message, values)`` of the machine's real-time figures."""
        stats = self.stats
        now = self.clock.now() or 0.0
        behind = now - self.live.time
        values = dict(stats.summary(), model_time=self.live.time, behind=behind,
                      blocks=self.live.blocks, block=self.live.block,
                      cpu_integration=self._cpu["integration"],
                      cpu_publishing=self._cpu["publishing"], cpu_main_thread=time.thread_time(),
                      cpu_process=time.process_time(), units=len(self.units))
        if self._error:
            return "ERROR", f"machine stopped: {self._error}", values
        if self._counting and now - stats.last_overrun < self.diagnostics_period:
            return "WARN", (f"behind real time: {behind * 1e3:.1f} ms behind the clock, lag "
                            f"p99 {values['lag_p99'] * 1e3:.2f} ms, max "
                            f"{stats.max_lag * 1e3:.2f} ms, {stats.overruns} overruns of "
                            f"{stats.ticks} ticks"), values
        return "OK", f"real time, {stats.overruns} overruns", values

    # -- the distribution's outputs -------------------------------------------------------

    def publish_state(self):
        msg = DistributionState(machine=self.machine.name)
        self.clock.to_stamp(self.live.time, msg.header.stamp)
        supply = self.live.simulation.supply
        extended = self.machine.supply_model == "extended"
        msg.model = DistributionState.MODEL_EXTENDED if extended else DistributionState.MODEL_IDEAL
        msg.inlet_pressure = float(self.plant.distribution_pressure) if extended else math.nan
        if extended:
            msg.regulator_pressure = float(supply.regulator_outlet_state()[0])
            pressure, temperature, _ = supply.vessel_state()
            msg.vessel_pressure, msg.vessel_temperature = float(pressure), float(temperature)
        else:
            msg.regulator_pressure = msg.vessel_pressure = msg.vessel_temperature = math.nan
        block = self.live.last_supply_block()
        inflow = (float(block.regulator_inflow_mass - block.regulator_relief_mass)
                  if block is not None else 0.0)
        previous = getattr(self, "_last_inflow", None)
        msg.inlet_mass_flow = (float((inflow - previous[1]) / (self.live.time - previous[0]))
                               if previous and self.live.time > previous[0] else 0.0)
        self._last_inflow = (self.live.time, inflow)
        msg.cumulative_inlet_mass = inflow
        msg.stored_mass = float(block.stored_mass) if block is not None else math.nan
        msg.units = list(self.live.unit_names)
        msg.unit_supply_pressure = [float(p) for p in self.live.supply_state()[0]]
        msg.unit_cumulative_mass = [float(self.live.model(j).totals.supply_mass)
                                    for j in range(len(self.units))]
        self.state_pub.publish(msg)

    def collect_diagnostics(self):
        level, message, values = self.realtime_status()
        if level == "OK":
            message = f"serving {len(self.units)} units; " + message
        simulation = self.live.simulation
        values = dict(values, supply_model=self.machine.supply_model,
                      coupling=simulation.coupling)
        if self.live.blocks:
            values["mass_balance_error"] = self.live.mass_balance_error()
        return level, message, values

    def finish(self, timeout: float = 1.0) -> None:
        """The machine's last messages: every unit's last cumulative mass and state, the last
        DistributionState, then every node's diagnostics (their published counts final); wait
        up to ``timeout`` [s] in all for their delivery (0: no wait)."""
        for unit in self.units:
            unit.publish_draw(final=True)
            unit.publish_state()
        self.publish_state()
        for node in self.nodes:
            node.diagnostics.publish()
        if timeout > 0:
            wait_for_delivery(self.nodes, timeout)


def _next_due(due, now, period):
    """The next publication time [s] of a periodic output last due at ``due`` and published at
    ``now``: one period on, or one period after ``now`` when the machine fell behind."""
    following = due + period
    return following if following > now else now + period * 0.999


def build_machine(node_name: str = "machine_node", *, context=None,
                  parameter_overrides=None) -> list[TwinNode]:
    """The nodes of one machine process (the ``MachineNode`` first)."""
    return MachineNode(node_name, context=context,
                       parameter_overrides=parameter_overrides).nodes


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``machine_node``."""
    return node_main("machine_node", "Real-time twin of one machine of the plant YAML: its "
                     "actuation units, their air distribution and (without a real controller) "
                     "its work cycles, composed in one process (see docs/interface.md).",
                     PARAMS, build_machine, argv)


if __name__ == "__main__":
    raise SystemExit(main())
