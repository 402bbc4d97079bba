"""The ``distribution_node``: a machine's air distribution (regulator, vessel, pipes) in real time.

Runs :func:`~pneumo_twin.models.supply_network.build_supply` for one machine (the extended
model, or the ideal constant p_s with ``supply_model: ideal`` or the parameter override) with
the actuation units' draws as boundary conditions, and publishes the valve-inlet pressure of
every unit (SupplyPressure, several samples per message) and the DistributionState.

Draws: each unit's SupplyDraw carries samples of its CUMULATIVE supply-port mass. The node
keeps them as a piecewise-linear history m_j(t) and, at every tick, advances the network to
"now - draw_delay" (the draws of that past are known: the actuators publish every tick) with,
per coupling interval, the flow that follows m_j(t). Where the history does not reach yet (a
late or lost message), m_j is extrapolated with the unit's last flow for at most
``extrapolation_limit``; the difference between what the network delivered and the history is
made up at the rate error / ``correction_time``. So the network delivers exactly the mass the
units reported, also when draw messages are lost (the next message carries the running total),
and a lost message only smears the draw in time. The one exception is the mass a unit drew
before this node received its first sample (discovery matched late, or the node restarted):
the network never saw it happen, so it is not pushed through the pipes afterwards; the
diagnostics report it per unit as ``<unit>.unseen_mass`` (zero when the node was there first).

Dead peer: every draw subscription has a liveliness lease (``interface.DRAW_QOS``); when a
unit's publisher loses liveliness (a killed process) the liveliness event callback reports it
at ERROR level on ``/diagnostics`` at once, naming the unit; the network keeps the mass that
unit drew (no more extrapolation) and goes on serving the others.

Offers: DistributionNode, PARAMS, main.
"""

from __future__ import annotations

import dataclasses

import math

import numpy as np
from rclpy.event_handler import SubscriptionEventCallbacks

from pneumo_msgs.msg import DistributionState, SupplyDraw, SupplyPressure
from pneumo_twin.errors import DomainError
from pneumo_twin.models.coupling import (DEFAULT_COUPLING_INTERVAL, DEFAULT_GRID_SPACING,
                                         supply_time_step)
from pneumo_twin.models.draw_history import DrawHistory
from pneumo_twin.models.supply_network import build_supply
from pneumo_twin.physics.constants import (ISO6358_REFERENCE_DENSITY,
                                           ISO6358_REFERENCE_TEMPERATURE)
from pneumo_twin.nodes import interface
from pneumo_twin.nodes.clock import ModelClock
from pneumo_twin.nodes.diagnostics import CountingPublisher, Diagnostics, PublisherLiveness
from pneumo_twin.nodes.params import (DIAGNOSTICS_PERIOD_PARAM, LAG_LIMIT_PARAM, PLANT_PARAMS,
                                      NodeStartError, Param, declare_params, load_plant_selection,
                                      range_check_callback)
from pneumo_twin.nodes.runtime import TwinNode, node_main

__all__ = ["DistributionNode", "PARAMS", "main"]

PARAMS = PLANT_PARAMS + (
    Param("supply_model", "", "override of the machine's supply_model: ideal or extended; "
                              "empty: as configured"),
    Param("grid_spacing", DEFAULT_GRID_SPACING, "cell width of the supply pipes [m] "
          "(extended supply)", floats=(0.005, 0.5)),
    Param("time_step", 0.0, "supply time step [s]; 0: the largest stable one that divides "
                            "sample_period", floats=(0.0, 1e-3)),
    Param("sample_period", DEFAULT_COUPLING_INTERVAL, "coupling interval: spacing of the "
          "SupplyPressure samples and of the draw steps [s]", floats=(1e-4, 0.05)),
    Param("rate", 50.0, "tick rate [Hz]: the network is advanced and SupplyPressure published "
                        "this often",
          floats=(1.0, 1000.0)),
    Param("state_rate", 10.0, "DistributionState publication rate [Hz]",
          floats=(0.1, 1000.0), read_only=False),
    Param("draw_delay", 0.03, "the network runs this far behind the clock, so that the "
          "units' draws are known [s]", floats=(0.0, 1.0)),
    Param("extrapolation_limit", 0.02, "longest time a unit's last draw is extrapolated past "
          "its last sample [s]", floats=(0.0, 1.0), read_only=False),
    Param("correction_time", 0.05, "time constant of the make-up of the difference between "
          "delivered and reported mass [s]", floats=(1e-3, 10.0), read_only=False),
    dataclasses.replace(LAG_LIMIT_PARAM, default=0.01),
    DIAGNOSTICS_PERIOD_PARAM,
)


def choked_mass_flow(sonic_conductance, upstream_pressure, upstream_temperature):
    """Choked ISO 6358 mass flow C rho0 p_up sqrt(T0 / T_up) (Eq. 10 with Phi = 1) [kg/s]."""
    return (sonic_conductance * ISO6358_REFERENCE_DENSITY * upstream_pressure
            * math.sqrt(ISO6358_REFERENCE_TEMPERATURE / upstream_temperature))


class DistributionNode(TwinNode):
    """A machine's supply in real time (see the module docstring)."""

    DRAIN_ON_STOP = 0.3
    """[s] of messages still taken after SIGINT/SIGTERM (the peers' last draws)."""

    def __init__(self, node_name="distribution_node", **kwargs):
        super().__init__(node_name, **kwargs)
        values = declare_params(self, PARAMS)
        selection = load_plant_selection(values["config"], values["machine"])
        self.plant, machine = selection.plant, selection.machine
        override = values["supply_model"]
        if override:
            if override not in ("ideal", "extended"):
                raise NodeStartError(f"parameter supply_model = {override!r}: must be ideal, "
                                     f"extended or empty")
            if override != machine.supply_model:
                machine = dataclasses.replace(machine, supply_model=override)
        self.machine = machine
        self.sample_period = float(values["sample_period"])
        if machine.supply_model == "extended":
            step = values["time_step"] or supply_time_step(values["grid_spacing"],
                                                           self.sample_period)
        else:                      # nothing to resolve between samples
            step = values["time_step"] or self.sample_period
        steps = self.sample_period / step
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise NodeStartError(f"parameter time_step = {step!r}: must divide sample_period "
                                 f"({self.sample_period!r} s) into whole steps")
        self.steps_per_sample = int(round(steps))
        options = {"time_step": self.sample_period / self.steps_per_sample}
        if machine.supply_model == "extended":
            options["grid_spacing"] = values["grid_spacing"]
        self.supply = build_supply(machine, distribution_pressure=self.plant.distribution_pressure,
                                   ambient=self.plant.ambient, **options)
        # Load the compiled kernels now, not in the first tick.
        build_supply(machine, distribution_pressure=self.plant.distribution_pressure,
                     ambient=self.plant.ambient, **options).advance(
            options["time_step"], [0.0] * len(machine.units))
        self.period = 1.0 / values["rate"]
        self.state_period = 1.0 / values["state_rate"]
        self.extrapolation_limit = float(values["extrapolation_limit"])
        self.correction_time = float(values["correction_time"])
        self.draw_delay = float(values["draw_delay"])
        self.lag_limit = float(values["lag_limit"])
        self.names = tuple(unit.name for unit in machine.units)
        self.draws = {name: DrawHistory(name, PublisherLiveness(
            self.get_logger(), f"unit {name}: draw publisher")) for name in self.names}
        # No unit can draw (or push back) more than its directional valve's choked flow at
        # the distribution pressure (Eq. 10 with Phi = 1): the bound keeps a catch-up of
        # late or lost draws physical, so it cannot break the network's CFL limit.
        self.max_flow = np.array([choked_mass_flow(unit.directional_valve.sonic_conductance,
                                                   self.plant.distribution_pressure,
                                                   machine.supply_temperature)
                                  for unit in machine.units])
        self.clock = ModelClock(self, start=False)   # origin at the first tick
        self.network_time = 0.0         # [s] model time of the network
        self._blocks = 0
        self._pressure, self._temperature = (np.array(a, dtype=float)
                                             for a in self.supply.valve_inlet_state())
        self._last_block = None
        self._inflow_rate = 0.0
        self._state_due = 0.0
        self._last_target = None
        self._error = None
        self._network_errors = 0
        self.stats = {"ticks": 0, "overruns": 0, "max_lag": 0.0, "last_lag": 0.0,
                      "max_tick_delay": 0.0}
        self._overrun_time = -math.inf
        self._drawing = False

        name = machine.name
        counted = {"publisher_class": CountingPublisher}  # published:<topic> in diagnostics
        self.supply_pubs = [self.create_publisher(SupplyPressure,
                                                  interface.supply_topic(name, unit),
                                                  interface.SUPPLY_QOS, **counted)
                            for unit in self.names]
        self.state_pub = self.create_publisher(DistributionState,
                                               interface.distribution_topic(name),
                                               interface.STATE_QOS, **counted)
        self.draw_subs = []
        for index, unit in enumerate(self.names):
            callbacks = SubscriptionEventCallbacks(
                liveliness=lambda info, unit=unit: self.on_liveliness(unit, info))
            self.draw_subs.append(self.create_subscription(
                SupplyDraw, interface.supply_draw_topic(name, unit),
                lambda msg, unit=unit: self.on_draw(unit, msg), interface.DRAW_QOS,
                event_callbacks=callbacks))
        self.diagnostics = Diagnostics(self, f"pneumo_twin/{name}/distribution", name,
                                       values["diagnostics_period"], self.collect_diagnostics)
        self.add_on_set_parameters_callback(range_check_callback(PARAMS))
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.timer = self.create_timer(self.period, self.on_tick)

    def on_parameters_set(self, parameters):
        for parameter in parameters:
            if parameter.name == "state_rate":
                self.state_period = 1.0 / parameter.value
            elif parameter.name == "extrapolation_limit":
                self.extrapolation_limit = float(parameter.value)
            elif parameter.name == "correction_time":
                self.correction_time = float(parameter.value)
            elif parameter.name == "lag_limit":
                self.lag_limit = float(parameter.value)
            elif parameter.name == "diagnostics_period":
                self.diagnostics.set_period(float(parameter.value))

    # -- inputs ---------------------------------------------------------------------------

    def on_draw(self, unit, msg):
        if not msg.cumulative_mass or self.clock.now() is None:
            return
        n = len(msg.cumulative_mass)
        last = self.clock.to_model(msg.header.stamp)
        times = [last - (n - 1 - i) * msg.sample_period for i in range(n)]
        draw = self.draws[unit]
        draw.add(times, msg.cumulative_mass)
        draw.messages += 1
        draw.liveness.seen()
        if not self._drawing:
            # real-time figures count from the first draw on (as the actuators' from the
            # first valve command): start-up stalls are not the node keeping up
            self._drawing = True
            self.stats.update(ticks=0, overruns=0, max_lag=0.0, max_tick_delay=0.0)
            self._overrun_time = -math.inf

    def on_liveliness(self, unit, info):
        if self.draws[unit].liveness.update(info) is not None:
            self.diagnostics.publish()

    # -- the tick -------------------------------------------------------------------------

    def on_tick(self):
        now = self.clock.now()
        if now is None:
            return
        blocks = int(math.floor((now - self.draw_delay - self.network_time)
                                / self.sample_period + 1e-9))
        if blocks < 1:
            return
        delay = 0.0 if self._last_target is None else now - self._last_target - self.period
        self._last_target = now
        try:
            self.advance(blocks)
            self._error = None
        except DomainError as error:
            # The network stays at its last completed step: resume from there; the mass not
            # delivered is made up by the correction of the next ticks.
            self.network_time = float(self.supply.time)
            self._network_errors += 1
            if self._error is None:
                self.get_logger().error(f"supply network: {error}")
            self._error = str(error)
            self.diagnostics.publish_if_changed()
            self.publish_held_supply()
        self.publish_supply(blocks)
        if now >= self._state_due:
            self.publish_state()
            self._state_due = now + self.state_period * 0.999
        lag = self.clock.now() - now
        stats = self.stats
        stats["ticks"] += 1
        stats["last_lag"] = lag
        stats["max_lag"] = max(stats["max_lag"], lag)
        stats["max_tick_delay"] = max(stats["max_tick_delay"], delay)
        if lag > self.lag_limit or delay > self.lag_limit:
            stats["overruns"] += 1
            self._overrun_time = now

    def advance(self, blocks):
        """Advance the network by ``blocks`` coupling intervals under the units' draws."""
        h = self.sample_period
        grid = self.network_time + h * np.arange(blocks + 1)
        delivered = (self._last_block.unit_outflow_mass if self._last_block is not None
                     else np.zeros(len(self.names)))
        flows = []
        for index, name in enumerate(self.names):
            self.draws[name].trim(grid[0])
            target = self.draws[name].target(grid, self.extrapolation_limit)
            per_block = np.diff(target) / h
            per_block += (target[0] - delivered[index]) / max(self.correction_time, blocks * h)
            per_block = np.clip(per_block, -self.max_flow[index], self.max_flow[index])
            flows.append(np.repeat(per_block, self.steps_per_sample))
        inflow_before = (self._last_block.regulator_inflow_mass if self._last_block is not None
                         else 0.0)
        block = self.supply.advance(blocks * h, flows)
        self._last_block = block
        self._inflow_rate = (block.regulator_inflow_mass - inflow_before) / (blocks * h)
        self.network_time = float(self.supply.time)
        self._block_samples = block

    # -- outputs --------------------------------------------------------------------------

    def publish_supply(self, blocks):
        """SupplyPressure of every unit: the valve-inlet samples of the last advance."""
        block = getattr(self, "_block_samples", None)
        if block is None:
            return
        self._block_samples = None
        k = self.steps_per_sample
        pressure = block.valve_inlet_pressure[:, k - 1::k]
        temperature = block.valve_inlet_temperature[:, k - 1::k]
        if pressure.shape[1] == 0:
            return
        self._pressure = pressure[:, -1].copy()
        self._temperature = temperature[:, -1].copy()
        for j, publisher in enumerate(self.supply_pubs):
            msg = SupplyPressure(machine=self.machine.name, unit=self.names[j],
                                 sample_period=self.sample_period if pressure.shape[1] > 1
                                 else 0.0)
            self.clock.to_stamp(self.network_time, msg.header.stamp)
            msg.pressure = pressure[j].tolist()
            msg.temperature = temperature[j].tolist()
            publisher.publish(msg)

    def publish_held_supply(self):
        """SupplyPressure of every unit at the last good network state (after a network
        error), so that the units go on with the pressure they last had."""
        for j, publisher in enumerate(self.supply_pubs):
            msg = SupplyPressure(machine=self.machine.name, unit=self.names[j],
                                 sample_period=0.0)
            self.clock.to_stamp(self.network_time, msg.header.stamp)
            msg.pressure = [float(self._pressure[j])]
            msg.temperature = [float(self._temperature[j])]
            publisher.publish(msg)

    def publish_state(self):
        msg = DistributionState(machine=self.machine.name)
        self.clock.to_stamp(self.network_time, msg.header.stamp)
        extended = self.machine.supply_model == "extended"
        msg.model = DistributionState.MODEL_EXTENDED if extended else DistributionState.MODEL_IDEAL
        msg.inlet_pressure = float(self.plant.distribution_pressure) if extended else math.nan
        if extended:
            msg.regulator_pressure = float(self.supply.regulator_outlet_state()[0])
            p, t, _ = self.supply.vessel_state()
            msg.vessel_pressure, msg.vessel_temperature = float(p), float(t)
        else:
            msg.regulator_pressure = math.nan
            msg.vessel_pressure = msg.vessel_temperature = math.nan
        block = self._last_block
        msg.inlet_mass_flow = float(self._inflow_rate)
        msg.cumulative_inlet_mass = (float(block.regulator_inflow_mass
                                           - block.regulator_relief_mass)
                                     if block is not None else 0.0)
        msg.stored_mass = float(block.stored_mass) if block is not None else math.nan
        msg.units = list(self.names)
        msg.unit_supply_pressure = [float(p) for p in self._pressure]
        msg.unit_cumulative_mass = [float(self.draws[n].last[1]) for n in self.names]
        self.state_pub.publish(msg)

    def collect_diagnostics(self):
        stats = self.stats
        now = self.clock.now() or 0.0
        lost = [n for n in self.names if self.draws[n].liveness.lost]
        ended = [n for n in self.names if self.draws[n].liveness.ended]
        period = float(self.get_parameter("diagnostics_period").value)
        if lost:
            level = "ERROR"
            message = "; ".join(f"unit {n}: draw publisher lost (liveliness), its mass so far "
                                f"kept ({self.draws[n].last[1]:.6g} kg)" for n in lost)
        elif self._error:
            level, message = "ERROR", f"supply network: {self._error}"
        elif now - self._overrun_time < period:
            level = "WARN"
            message = (f"behind real time: max lag {stats['max_lag'] * 1e3:.2f} ms, max tick "
                       f"delay {stats['max_tick_delay'] * 1e3:.2f} ms, {stats['overruns']} "
                       f"overruns")
        elif ended:
            level = "OK"
            message = (f"serving {len(self.names) - len(ended)} of {len(self.names)} units; "
                       f"{len(ended)} stopped, their masses kept")
        else:
            level, message = "OK", f"serving {len(self.names)} units"
        values = {"model_time": self.network_time, "lag": stats["last_lag"],
                  "max_lag": stats["max_lag"], "max_tick_delay": stats["max_tick_delay"],
                  "overruns": stats["overruns"], "supply_model": self.machine.supply_model,
                  "lost_units": ",".join(lost), "ended_units": ",".join(ended),
                  "network_errors": self._network_errors}
        block = self._last_block
        for index, name in enumerate(self.names):
            draw = self.draws[name]
            values[f"{name}.cumulative_mass"] = float(draw.last[1])
            values[f"{name}.delivered_mass"] = (float(block.unit_outflow_mass[index])
                                                if block is not None else 0.0)
            values[f"{name}.unseen_mass"] = draw.unseen_mass
            values[f"{name}.alive"] = draw.alive
            values[f"{name}.messages"] = draw.messages
        if block is not None:
            values["mass_balance_error"] = float(block.mass_balance_error)
        return level, message, values

    def finish(self, timeout=1.0):
        """Publish the last state and diagnostics (after the actuators' last draws); wait up
        to ``timeout`` [s] for the diagnostics' delivery."""
        self.publish_state()
        self.diagnostics.flush(timeout)


def main(argv=None):
    """Entry point of ``distribution_node``."""
    return node_main("distribution_node", "Real-time twin of a machine's air distribution "
                     "(regulator, vessel, pipes) feeding its actuation units (see "
                     "docs/interface.md).", PARAMS, DistributionNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
