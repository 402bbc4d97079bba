"""``pneumo-twin plant CONFIG``: start a whole plant twin, in one process or one per node.

Usage::

    pneumo-twin plant [CONFIG] [--processes | --single-process] [--cycles N | --duration S]
                      [--report DIR] [--set TARGET:NAME=VALUE ...]
                      [--record [--record-dir DIR]] [--hmi [PORT]] [--quiet]

Per machine: one ``distribution_node``, one ``actuator_node`` per unit and one
``cycle_controller``; one ``compressor_node`` for the plant; and, in this process, a monitor
node that prints the per-cycle energy table and gathers the report. ``--single-process`` (the
default) runs every node in one executor (``nodes.common.make_executor``: the EventsExecutor,
or ``PNEUMO_TWIN_EXECUTOR=single|multi``); ``--processes`` starts the installed
executables (``lib/pneumo_twin/<node>``, where ``ros2 run`` finds them) with
``--ros-args -r __node:=NAME -p NAME:=VALUE``, from the same configuration; the actuators at a
raised CPU priority (nice -10) where the system allows it, so that other work on the machine
(the distribution's longer network ticks included) delays their ticks less.

Stopping: after N cycles of every unit (``--cycles``), after S seconds of cycling
(``--duration``), or on Ctrl-C / SIGTERM. Child processes get SIGINT (their nodes publish a
last cumulative mass), are waited for with a timeout and then killed; they also get SIGTERM
should this process die (``PR_SET_PDEATHSIG``), so no orphan remains. The report (``--report
DIR``: report.json and PNG plots) is written atomically: a temporary file renamed into place.

``--set TARGET:NAME=VALUE`` sets a node parameter: TARGET is a unit name (its actuator),
``actuators``, ``distribution``, ``compressor`` or ``controller``; VALUE is parsed as YAML
(``3``, ``0.05``, ``true``, ``text``).

Recording (``--record``; on by default in ``pneumo-twin run``): the ``recorder`` node, in its
own process in both modes (so it takes no time from the twin's executor), writes a rosbag2
MCAP bag of every twin topic and ``/diagnostics`` into ``--record-dir`` (default
``<report>/bag``, else ``pneumo_bag_<date-time>``). It starts first, each node waits until it
has matched its publishers before publishing, and it stops after the last node
(:class:`PlantRecording`), so the bag holds every message the nodes published: report.json
compares its counts per topic with the ``published:<topic>`` counts of the nodes' last
diagnostics.

HMIs (``--hmi [PORT]``): the ``hmi_bridge`` node, in a process of its own in both modes (like
the recorder, it takes no time from the twin's executor), serves every twin topic and
``/diagnostics`` on the Foxglove WebSocket protocol at PORT (default 8765) and the plant
dashboard over HTTP (its ``http_port``, default 8080; ``--set hmi:http_port=N``).

Offers: add_arguments, run, PlantRunner, NodeSpec, plant_specs, Monitor, write_report,
PlantRecording, twin_topics.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from pneumo_twin.commands.common import add_config_argument, fail, load_plant_or_exit

__all__ = ["add_arguments", "run", "PlantRunner", "NodeSpec", "plant_specs", "Monitor",
           "write_report", "add_plant_arguments", "main", "execute", "PlantError",
           "PlantRecording", "twin_topics", "published_totals"]

SINGLE_PROCESS_DISTRIBUTION_RATE = 250.0  # [Hz], see PlantRunner
STOP_TIMEOUT = 5.0   # [s] for the children to exit after SIGINT, then SIGKILL
REALTIME_NICE = -10  # CPU priority of the actuator processes, when permitted
RECORDER_NODE = "plant_recorder"
RECORDER_START_TIMEOUT = 30.0  # [s] for the recorder process to build its node (imports)
RECORDER_STOP_TIMEOUT = 15.0   # [s] for it to close the bag after SIGINT, then SIGKILL
RECORDER_DISCOVERY_PERIOD = 0.1  # [s] its graph polling period
OWN_PROCESS_KINDS = ("hmi",)     # nodes in a process of their own in both modes


@dataclass
class NodeSpec:
    """One node of the plant: executable, node name and parameter overrides."""

    kind: str                      # actuator, distribution, compressor, controller
    executable: str
    name: str
    params: dict = field(default_factory=dict)
    machine: str = ""
    unit: str = ""


def plant_specs(plant, config_path, *, cycles=0, settings=(), supply_model=None,
                grid_spacing=None, hmi_port=None):
    """The ``NodeSpec`` s of a plant (configuration order).

    Parameters
    ----------
    plant : Plant
    config_path : str
        Path given to every node's ``config`` parameter.
    cycles : int
        ``cycles`` of every cycle controller (0 = forever).
    settings : sequence of (target, name, value)
        Extra parameters (see the module docstring).
    supply_model, grid_spacing : optional
        Distribution overrides.
    hmi_port : int, optional
        Add the ``hmi_bridge`` (Foxglove WebSocket on this port, dashboard on its
        ``http_port``).
    """
    specs = []
    for machine in plant.machines:
        base = {"config": str(config_path), "machine": machine.name}
        dist = dict(base)
        if supply_model:
            dist["supply_model"] = supply_model
        if grid_spacing:
            dist["grid_spacing"] = float(grid_spacing)
        specs.append(NodeSpec("distribution", "distribution_node",
                              f"{machine.name}_distribution", dist, machine.name))
        for unit in machine.units:
            specs.append(NodeSpec("actuator", "actuator_node",
                                  f"{machine.name}_{unit.name}_actuator",
                                  dict(base, unit=unit.name), machine.name, unit.name))
        specs.append(NodeSpec("controller", "cycle_controller",
                              f"{machine.name}_cycle_controller",
                              dict(base, cycles=int(cycles)), machine.name))
    specs.append(NodeSpec("compressor", "compressor_node", "plant_compressor",
                          {"config": str(config_path)}))
    if hmi_port is not None:
        specs.append(NodeSpec("hmi", "hmi_bridge", "plant_hmi_bridge", {"port": int(hmi_port)}))
    for target, name, value in settings:
        matched = [s for s in specs if target == s.unit or target == s.kind
                   or (target == "actuators" and s.kind == "actuator")]
        if not matched:
            raise ValueError(f"--set {target}:{name}: no node {target!r} (a unit name, "
                             f"actuators, distribution, compressor or controller)")
        for spec in matched:
            spec.params[name] = value
    return specs


def _ros_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_ros_value(v) for v in value) + "]"
    return str(value)


def _child_setup(nice):
    """``preexec_fn`` of a node process: SIGTERM when the parent dies (Linux
    ``PR_SET_PDEATHSIG``), and the CPU priority ``nice`` when allowed."""
    def setup():
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
        except OSError:
            pass
        if nice:
            try:
                os.nice(nice)
            except OSError:       # not permitted: run at the normal priority
                pass
    return setup


# --- the monitor ----------------------------------------------------------------------------

class Monitor:
    """The node that watches the plant: cycle reports, energy, supply pressure, diagnostics.

    Built by :meth:`create` inside an rclpy context; ``print_table`` prints each report as it
    arrives.
    """

    def __init__(self, plant, print_table=True, out=sys.stdout):
        self.plant = plant
        self.print_table = print_table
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
        if self.print_table:
            if not self._header_printed:
                print(f"{'unit':<22} {'cycle':>5} {'period s':>9} {'m_c g':>8} {'E_c J':>8} "
                      f"{'E_ss J':>8} {'E_r':>6} {'t_r':>6} {'v_p m/s':>8}", file=self.out)
                self._header_printed = True
            print(f"{key:<22} {row['cycle_index']:>5} {row['period']:>9.4f} "
                  f"{row['air_mass'] * 1e3:>8.4f} {row['energy']:>8.1f} "
                  f"{row['steady_state_energy']:>8.1f} {row['energy_ratio']:>6.3f} "
                  f"{row['time_ratio']:>6.2f} {row['max_forward_velocity']:>8.3f}",
                  file=self.out, flush=True)

    def on_machine(self, msg):
        row = {"cycle_index": msg.cycle_index, "period": msg.period,
               "units": list(msg.units), "unit_cycle_index": list(msg.unit_cycle_index),
               "unit_air_mass": list(msg.unit_air_mass), "unit_energy": list(msg.unit_energy),
               "air_mass": msg.air_mass, "energy": msg.energy,
               "average_power": msg.average_power, "end_time": _seconds(msg.header.stamp)}
        with self._lock:
            self.machine_energy[msg.machine].append(row)
        if self.print_table:
            print(f"{'machine ' + msg.machine:<22} {msg.cycle_index:>5} {msg.period:>9.4f} "
                  f"{msg.air_mass * 1e3:>8.4f} {msg.energy:>8.1f}  average "
                  f"{msg.average_power:.1f} W", file=self.out, flush=True)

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


def _seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


# --- recording --------------------------------------------------------------------------------

def twin_topics(plant):
    """Every topic of the plant's twin (``nodes.interface``).

    Returns
    -------
    list of (str, type, rclpy.qos.QoSProfile)
        Topic name, message class and the QoS its publishers offer.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from pneumo_msgs.msg import (ActuatorState, CompressorState, CycleReport,
                                 DistributionState, MachineEnergy, PlantEnergy, SupplyDraw,
                                 SupplyPressure, ValveCommand)
    from pneumo_twin.nodes import interface as i

    topics = []
    for machine in plant.machines:
        m = machine.name
        for unit in machine.units:
            u = unit.name
            topics += [(i.valve_command_topic(m, u), ValveCommand, i.COMMAND_QOS),
                       (i.state_topic(m, u), ActuatorState, i.STATE_QOS),
                       (i.supply_draw_topic(m, u), SupplyDraw, i.DRAW_QOS),
                       (i.supply_topic(m, u), SupplyPressure, i.SUPPLY_QOS),
                       (i.cycle_report_topic(m, u), CycleReport, i.REPORT_QOS)]
        topics += [(i.distribution_topic(m), DistributionState, i.STATE_QOS),
                   (i.machine_energy_topic(m), MachineEnergy, i.REPORT_QOS)]
    topics += [(i.PLANT_ENERGY_TOPIC, PlantEnergy, i.REPORT_QOS),
               (i.COMPRESSOR_TOPIC, CompressorState, i.STATE_QOS),
               (i.DIAGNOSTICS_TOPIC, DiagnosticArray, i.DIAGNOSTICS_QOS)]
    return topics


class PlantRecording:
    """The recorder of a plant run: the installed ``recorder`` node in a process of its own.

    :meth:`start` starts it before the twin's nodes; each node then waits, before its first
    message, until the recorder has matched its publishers
    (:func:`pneumo_twin.nodes.common.wait_for_recorder`: ``$PNEUMO_TWIN_RECORDER`` for the
    node processes, :meth:`PlantRunner.start` in one process), so that no first message of a
    volatile topic is lost to discovery. :meth:`stop` (after the last node) sends SIGINT: the
    recorder takes what DDS still holds, closes the bag (summary, footer) and writes
    ``metadata.yaml``.

    Parameters
    ----------
    bag_dir : path
        Bag directory to create (must not exist, or be empty).
    log_path : path
        The recorder's output.
    """

    node_name = RECORDER_NODE

    def __init__(self, bag_dir, log_path):
        self.bag_dir = Path(bag_dir).resolve()
        self.log_path = Path(log_path)
        self.process = None
        self.metadata = None
        self.error = None          # one line when the bag is not whole
        self._exit_reported = False

    def start(self, stopping=None):
        """Start the recorder process and wait until its node runs.

        Raises
        ------
        PlantError
            When it exits or does not start within ``RECORDER_START_TIMEOUT``.
        """
        from ament_index_python.packages import get_package_prefix

        exe = Path(get_package_prefix("pneumo_twin")) / "lib" / "pneumo_twin" / "recorder"
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        args = [str(exe), "--ros-args", "-r", f"__node:={self.node_name}",
                "-p", f"output:={self.bag_dir}",
                "-p", f"discovery_period_s:={RECORDER_DISCOVERY_PERIOD!r}"]
        with open(self.log_path, "w") as log:
            self.process = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=log,
                                            stderr=subprocess.STDOUT,
                                            preexec_fn=_child_setup(0),
                                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
        deadline = time.monotonic() + RECORDER_START_TIMEOUT
        while "recording to " not in self._log():
            code = self.process.poll()
            if code is not None:
                raise PlantError(f"recorder exited with status {code}: "
                                 f"{_tail(self.log_path) or 'no output'}")
            if stopping is not None and stopping.is_set():
                raise PlantError("stopped while the recorder was starting")
            if time.monotonic() > deadline:
                raise PlantError(f"recorder did not start within {RECORDER_START_TIMEOUT:g} s "
                                 f"(see {self.log_path})")
            time.sleep(0.02)

    def _log(self):
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def check(self):
        """One line the first time the recorder is found exited before :meth:`stop`."""
        if self.process is None or self._exit_reported or self.process.poll() is None:
            return None
        self._exit_reported = True
        return (f"recorder exited with status {self.process.returncode} during the run "
                f"({_tail(self.log_path) or 'no output'}); the plant runs on unrecorded; "
                f"`pneumo-twin bag recover {self.bag_dir}` reads what it wrote")

    def stop(self):
        """SIGINT, wait for the bag to be closed (SIGKILL after ``RECORDER_STOP_TIMEOUT``),
        read its ``metadata.yaml``; idempotent."""
        from pneumo_twin.bag.metadata import MetadataError, read_metadata

        if self.process is None or self.metadata is not None or self.error is not None:
            return
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=RECORDER_STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        try:
            self.metadata = read_metadata(self.bag_dir)
        except (OSError, MetadataError) as error:
            self.error = (f"{self.bag_dir}: not closed (recorder status "
                          f"{self.process.returncode}: {error}); `pneumo-twin bag recover "
                          f"{self.bag_dir}` reads what it wrote")

    def summary(self, published):
        """The report's ``bag`` entry: path, counts per topic recorded and published.

        Parameters
        ----------
        published : dict of str to int
            Messages the nodes published per topic (:func:`published_totals`).
        """
        recorded = ({t.name: t.message_count for t in self.metadata.topics}
                    if self.metadata is not None else {})
        short = {name: {"published": count, "recorded": recorded.get(name, 0)}
                 for name, count in sorted(published.items())
                 if recorded.get(name, 0) < count}
        return {"path": str(self.bag_dir), "closed": self.metadata is not None,
                "error": self.error,
                "message_count": self.metadata.message_count if self.metadata else None,
                "duration_s": self.metadata.duration * 1e-9 if self.metadata else None,
                "message_counts": dict(sorted(recorded.items())),
                "published_counts": dict(sorted(published.items())),
                "not_recorded": short}


def published_totals(monitor):
    """Messages published per topic by the plant's nodes: the sum of the ``published:<topic>``
    values of each node's last diagnostics status."""
    from pneumo_twin.nodes.common import PUBLISHED_PREFIX

    totals = {}
    for entry in monitor.diagnostics.values():
        for key, value in entry.get("values", {}).items():
            if key.startswith(PUBLISHED_PREFIX):
                topic = key[len(PUBLISHED_PREFIX):]
                totals[topic] = totals.get(topic, 0) + (_int(value) or 0)
    return totals


# --- running the plant ----------------------------------------------------------------------

class PlantRunner:
    """Start, watch and stop a plant (see the module docstring).

    Parameters
    ----------
    plant : Plant
    config_path : str
    processes : bool
        One process per node (True) or all in this process.
    cycles : int, optional
        Stop after this many cycles of every unit.
    duration : float, optional
        Stop after this long of cycling [s].
    settings : sequence of (target, name, value)
    print_table : bool
    supply_model, grid_spacing : optional
        Distribution overrides.
    record_dir : path, optional
        Record the run into this bag directory (:class:`PlantRecording`).
    """

    def __init__(self, plant, config_path, *, processes=False, cycles=None, duration=None,
                 settings=(), print_table=True, supply_model=None, grid_spacing=None,
                 log_dir=None, out=sys.stdout, record_dir=None, hmi_port=None):
        if not processes:
            # one GIL: shorter distribution ticks keep the actuators' ticks on time
            settings = [("distribution", "rate", SINGLE_PROCESS_DISTRIBUTION_RATE)] \
                + list(settings)
        self.plant = plant
        self.config_path = str(config_path)
        self.processes = processes
        self.cycles = cycles
        self.duration = duration
        self.out = out
        self.specs = plant_specs(plant, self.config_path, cycles=cycles or 0,
                                 settings=settings, supply_model=supply_model,
                                 grid_spacing=grid_spacing, hmi_port=hmi_port)
        self.monitor = Monitor(plant, print_table=print_table, out=out)
        self.children = []
        self.nodes = []
        self.stop_reason = None
        self.started_wall = None
        self.cycling_since = None
        self.log_dir = Path(log_dir) if log_dir else Path(tempfile.mkdtemp(prefix="pneumo-plant-"))
        self.recording = (PlantRecording(record_dir, self.log_dir / "recorder.log")
                          if record_dir else None)
        self.cpu_seconds = {}
        self.cpu_wall = None
        self.context = self.executor = None
        self._stopped = False
        self._stop = threading.Event()

    def request_stop(self, reason):
        if self.stop_reason is None:
            self.stop_reason = reason
        self._stop.set()

    # processes
    def _start_processes(self, kinds=None):
        from ament_index_python.packages import get_package_prefix

        from pneumo_twin.nodes.common import RECORDER_ENV

        lib = Path(get_package_prefix("pneumo_twin")) / "lib" / "pneumo_twin"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in (s for s in self.specs if kinds is None or s.kind in kinds):
            args = [str(lib / spec.executable), "--ros-args", "-r", f"__node:={spec.name}"]
            for name, value in spec.params.items():
                args += ["-p", f"{name}:={_ros_value(value)}"]
            log = open(self.log_dir / f"{spec.name}.log", "w")
            nice = REALTIME_NICE if spec.kind == "actuator" else 0
            env = dict(os.environ, PYTHONUNBUFFERED="1")
            if self.recording is not None:   # each node waits for it before publishing
                env[RECORDER_ENV] = self.recording.node_name
            child = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=log,
                                     stderr=subprocess.STDOUT, preexec_fn=_child_setup(nice),
                                     env=env)
            log.close()
            self.children.append((spec, child))

    def child_cpu_seconds(self):
        """CPU time [s] used so far by each running child, by node name (Linux /proc)."""
        ticks = os.sysconf("SC_CLK_TCK")
        cpu = {}
        for spec, child in self.children:
            try:
                fields = Path(f"/proc/{child.pid}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            cpu[spec.name] = (int(fields[11]) + int(fields[12])) / ticks
        return cpu

    def _stop_processes(self):
        """SIGINT to the producers first (controllers, actuators), then to the consumers, so
        that the compressor and distribution receive the actuators' last cumulative masses;
        SIGKILL whatever has not exited within ``STOP_TIMEOUT``."""
        self.cpu_seconds = self.child_cpu_seconds()
        self.cpu_wall = time.time() - self.started_wall
        deadline = time.monotonic() + STOP_TIMEOUT
        for kinds in (("controller", "actuator"), ("distribution", "compressor"), ("hmi",)):
            group = [(spec, child) for spec, child in self.children if spec.kind in kinds]
            for _, child in group:
                if child.poll() is None:
                    child.send_signal(signal.SIGINT)
            for _, child in group:
                try:
                    child.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    child.kill()
                    child.wait()

    def child_pids(self):
        return [child.pid for _, child in self.children]

    # single process
    def _make_nodes(self, context):
        from rclpy.parameter import Parameter

        from pneumo_twin.nodes.actuator_node import ActuatorNode
        from pneumo_twin.nodes.compressor_node import CompressorNode
        from pneumo_twin.nodes.cycle_controller import CycleController
        from pneumo_twin.nodes.distribution_node import DistributionNode

        classes = {"actuator": ActuatorNode, "distribution": DistributionNode,
                   "compressor": CompressorNode, "controller": CycleController}
        for spec in (s for s in self.specs if s.kind not in OWN_PROCESS_KINDS):
            overrides = [Parameter(name, value=value) for name, value in spec.params.items()]
            self.nodes.append(classes[spec.kind](spec.name, context=context,
                                                 parameter_overrides=overrides))

    def start(self):
        """Start the nodes (and the monitor) in a context of this runner."""
        import rclpy

        from pneumo_twin.errors import ConfigError, DomainError, SimulationError
        from pneumo_twin.nodes.common import NodeStartError, make_executor
        from pneumo_twin.records import RecordError

        self.context = rclpy.Context()
        rclpy.init(context=self.context,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.executor = make_executor(self.context)
        self.started_wall = time.time()
        self.monitor.create(self.context)
        self.executor.add_node(self.monitor.node)
        if self.recording is not None:
            try:
                self.recording.start(self._stop)
            except PlantError:
                self.stop()
                raise
        if self.processes:
            self._start_processes()
        else:
            try:
                self._make_nodes(self.context)
            except (NodeStartError, ConfigError, DomainError, SimulationError,
                    RecordError) as error:
                self.stop()
                raise PlantError(str(error).splitlines()[0]) from None
            if self.recording is not None:
                self._wait_for_recorder()
            for node in self.nodes:
                self.executor.add_node(node)
            self._start_processes(OWN_PROCESS_KINDS)   # the hmi_bridge takes no time from them

    def _wait_for_recorder(self):
        """Hold the (not yet spun) nodes until the recorder matched their publishers."""
        from pneumo_twin.nodes.common import RECORDER_WAIT_TIMEOUT, wait_for_recorder

        deadline = time.monotonic() + RECORDER_WAIT_TIMEOUT
        missing = []
        for node in self.nodes:
            missing += wait_for_recorder(node, self.recording.node_name,
                                         max(0.0, deadline - time.monotonic()), self._stop)
        if missing and not self._stop.is_set():
            print(f"pneumo-twin: warning: the recorder has not subscribed within "
                  f"{RECORDER_WAIT_TIMEOUT:g} s to {', '.join(sorted(set(missing)))}; "
                  "publishing unrecorded", file=sys.stderr)

    def spin_once(self, timeout=0.05):
        """Process what is ready and check the stop conditions."""
        self.executor.spin_once(timeout_sec=timeout)
        self._check()

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def stop(self):
        """Stop every node (producers first), gather the last messages, shut down (once)."""
        if self._stopped or self.context is None:
            return
        self._stopped = True
        context = self.context
        if self.processes:
            self._stop_processes()
        else:
            self.cpu_wall = time.time() - self.started_wall
            # finish(timeout=0): the consumers are in this process and have the last messages
            # at once. A subscriber in another process (the recorder, an HMI) acknowledges up
            # to seconds late; waiting for it, node after node, would stop the draws for longer
            # than their liveliness lease (1 s), and the consumers would report the units
            # lost. It gets the last messages all the same: the writers live on (the spins).
            for kinds in (("controller", "actuator"), ("distribution", "compressor")):
                for spec, node in zip(self.specs, self.nodes):
                    finish = getattr(node, "finish", None)
                    if spec.kind in kinds and finish is not None and context.ok():
                        finish(timeout=0.0)
                        # as a stopped process: nothing after its last draw and diagnostics
                        for timer in node.timers:
                            timer.cancel()
                if context.ok():
                    self.spin_for(0.2)
        if context.ok():
            self.spin_for(0.3)
        for node in [*self.nodes, self.monitor.node]:
            if node is not None:
                self.executor.remove_node(node)
                node.destroy_node()
        self.nodes = []
        self.monitor.node = None
        self.executor.shutdown(timeout_sec=1.0)
        context.try_shutdown()
        if not self.processes and self.children:     # the own-process nodes (hmi_bridge)
            self._stop_processes()
        if self.recording is not None:    # after the last node: the bag holds all they sent
            self.recording.stop()

    def run(self):
        """Run until a stop condition (or SIGINT/SIGTERM); return the monitor."""
        from rclpy.executors import ExternalShutdownException

        previous = {sig: signal.signal(sig, lambda s, f: self.request_stop(
            signal.Signals(s).name)) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            self.start()
            try:
                while not self._stop.is_set():
                    self.spin_once()
            except (KeyboardInterrupt, ExternalShutdownException):
                self.request_stop("SIGINT")
            finally:
                self.stop()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        return self.monitor

    def _check(self):
        monitor = self.monitor
        if self.recording is not None:
            problem = self.recording.check()
            if problem:
                print(f"pneumo-twin: error: {problem}", file=sys.stderr)
        if self.processes:
            for spec, child in self.children:
                code = child.poll()
                if code is not None and not self._stop.is_set():
                    tail = _tail(self.log_dir / f"{spec.name}.log")
                    self.request_stop(f"node {spec.name} exited with status {code}")
                    print(f"pneumo-twin: error: node {spec.name} exited with status {code}"
                          f"{': ' + tail if tail else ''}", file=sys.stderr)
                    return
        if self.cycling_since is None and len(monitor.states_seen) == len(monitor.reports):
            self.cycling_since = time.monotonic()
        if self.cycles and monitor.completed_cycles() >= self.cycles:
            self.request_stop("cycles")
        if self.duration is not None and self.cycling_since is not None \
                and time.monotonic() - self.cycling_since >= self.duration:
            self.request_stop("duration")


class PlantError(RuntimeError):
    """The plant could not start (one line)."""


def _tail(path, lines=3):
    try:
        text = Path(path).read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return " | ".join(text[-lines:])


# --- the report -----------------------------------------------------------------------------

def _atomic_write(path, write):
    """Write ``path`` through a temporary file in the same folder, then rename it."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def report_data(runner):
    """The report of a finished ``PlantRunner`` as a JSON-ready dict."""
    monitor = runner.monitor
    units = {}
    for key, rows in monitor.reports.items():
        machine, unit = key.split("/")
        diag = monitor.diagnostics.get(f"pneumo_twin/{machine}/{unit}/actuator", {})
        values = diag.get("values", {})
        units[key] = {
            "cycles": sorted(rows, key=lambda r: r["cycle_index"]),
            "max_lag_s": _float(values.get("max_lag")),
            "max_tick_delay_s": _float(values.get("max_tick_delay")),
            "overruns": _int(values.get("overruns")),
            "cumulative_mass_kg": _float(values.get("cumulative_mass")),
            "diagnostics_max_level": diag.get("max_level"),
        }
    return _clean({
        "plant": runner.plant.name, "config": runner.config_path,
        "mode": "processes" if runner.processes else "single-process",
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(runner.started_wall)),
        "wall_time_s": time.time() - runner.started_wall,
        "stopped_by": runner.stop_reason,
        "accounting": runner.plant.accounting,
        "units": units,
        "machines": monitor.machine_energy,
        "plant_energy": monitor.plant_energy,
        "compressor": monitor.compressor,
        "diagnostics": {name: {"max_level": d["max_level"], "level": d["level"],
                               "message": d["message"], "problems": d["messages"][-20:],
                               "values": d.get("values", {})}
                        for name, d in monitor.diagnostics.items()},
        "process_cpu_s": runner.cpu_seconds, "process_wall_s": runner.cpu_wall,
        "supply_pressure": {key: {"time_s": times, "pressure_Pa": pressures}
                            for key, (times, pressures) in monitor.supply.items()},
        "held_supply_pressure": {key: {"time_s": times, "pressure_Pa": pressures}
                                 for key, (times, pressures) in monitor.held_supply.items()},
        "bag": (runner.recording.summary(published_totals(monitor))
                if runner.recording is not None else None),
    })


def _float(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _int(text):
    try:
        return int(text)
    except (TypeError, ValueError):
        return None


def write_report(runner, directory, plots=True):
    """Write report.json (and the PNG plots) into ``directory``, each atomically.

    Returns
    -------
    pathlib.Path
        The report.json path.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    data = report_data(runner)
    names = []
    if plots:
        names = _write_plots(data, directory)
    data["plots"] = names
    path = directory / "report.json"
    _atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(data, indent=1)))
    return path


def _write_plots(data, directory):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    units = data["units"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for key, unit in units.items():
        cycles = unit["cycles"]
        if not cycles:
            continue
        index = [c["cycle_index"] for c in cycles]
        line, = ax.plot(index, [c["energy"] for c in cycles], "o-", label=f"{key} E_c")
        ax.plot(index, [c["steady_state_energy"] for c in cycles], "--", color=line.get_color(),
                label=f"{key} E_ss")
    ax.set_xlabel("cycle")
    ax.set_ylabel("electrical energy per cycle [J]")
    ax.set_title(f"{data['plant']}: E_c per cycle ({data['accounting']}) and steady-state E_ss")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _atomic_write(directory / "energy_per_cycle.png",
                  lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)
    written.append("energy_per_cycle.png")

    fig, ax = plt.subplots(figsize=(8, 4.5))
    supply, held = data["supply_pressure"], data["held_supply_pressure"]
    t0 = min((s["time_s"][0] for s in list(supply.values()) + list(held.values())
              if s["time_s"]), default=0.0)
    for key in supply:
        line = None
        if held[key]["time_s"]:
            line, = ax.plot([t - t0 for t in held[key]["time_s"]],
                            [p * 1e-5 for p in held[key]["pressure_Pa"]], lw=1.8,
                            label=f"{key} held by the unit")
        if supply[key]["time_s"]:
            ax.plot([t - t0 for t in supply[key]["time_s"]],
                    [p * 1e-5 for p in supply[key]["pressure_Pa"]], lw=0.5, alpha=0.35,
                    color=line.get_color() if line is not None else None,
                    label=f"{key} at the valve inlet")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("p_s [bar abs]")
    ax.set_title(f"{data['plant']}: supply pressure per unit (thin: network at the valve "
                 f"inlet; thick: filtered, as the unit holds it)", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _atomic_write(directory / "supply_pressure.png",
                  lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)
    written.append("supply_pressure.png")
    return written


# --- the command ----------------------------------------------------------------------------

def add_plant_arguments(parser, default_duration=None, default_record=False):
    """Options shared by ``plant`` and ``run`` (``default_record``: recording on unless
    ``--no-record``)."""
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--processes", action="store_true",
                      help="one process per node (the installed executables)")
    mode.add_argument("--single-process", action="store_true",
                      help="every node in this process (the default)")
    stop = parser.add_mutually_exclusive_group()
    stop.add_argument("--cycles", type=int, metavar="N",
                      help="stop after N work cycles of every unit")
    stop.add_argument("--duration", type=float, metavar="S", default=default_duration,
                      help="stop after S seconds of cycling"
                           + (f" (default {default_duration:g})" if default_duration else ""))
    parser.add_argument("--set", action="append", default=[], metavar="TARGET:NAME=VALUE",
                        help="node parameter; TARGET: a unit, actuators, distribution, "
                             "compressor or controller")
    parser.add_argument("--supply-model", choices=("ideal", "extended"),
                        help="override every machine's supply model")
    parser.add_argument("--grid-spacing", type=float, metavar="M",
                        help="supply pipe cell width [m] (extended supply)")
    parser.add_argument("--record", action=argparse.BooleanOptionalAction, default=None,
                        help="record every twin topic and /diagnostics into a rosbag2 MCAP "
                             "bag (default: " + ("on" if default_record else "off") + ")")
    parser.add_argument("--record-dir", metavar="DIR",
                        help="bag directory to create (implies --record; default "
                             "<report folder>/bag, else pneumo_bag_<date-time>)")
    parser.set_defaults(record_by_default=default_record)
    parser.add_argument("--hmi", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                        help="also start the hmi_bridge: the twin's topics on the Foxglove "
                             "WebSocket protocol at PORT (default 8765) and the plant dashboard "
                             "at http://<host>:8080/ (--set hmi:http_port=N to change)")
    parser.add_argument("--quiet", action="store_true", help="no live table")


def add_arguments(parser):
    add_config_argument(parser)
    add_plant_arguments(parser)
    parser.add_argument("--report", metavar="DIR", help="write report.json and plots into DIR")


def parse_settings(items):
    """``TARGET:NAME=VALUE`` strings -> ``[(target, name, value)]``; ValueError if malformed."""
    import yaml

    settings = []
    for item in items:
        target, sep, rest = item.partition(":")
        name, eq, text = rest.partition("=")
        if not (sep and eq and target and name):
            raise ValueError(f"--set {item!r}: must be TARGET:NAME=VALUE")
        value = yaml.safe_load(text)
        settings.append((target, name, value if value is not None else ""))
    return settings


def record_dir_of(args, report_dir):
    """The bag directory of a run (None: not recorded); exits on a bad one."""
    record = args.record
    if record is None:
        record = bool(getattr(args, "record_by_default", False) or args.record_dir)
    if not record:
        if args.record_dir:
            fail(f"--record-dir {args.record_dir}: recording is off (--no-record)")
        return None
    if args.record_dir:
        path = Path(args.record_dir)
    elif report_dir:
        path = Path(report_dir) / "bag"
    else:
        path = Path(time.strftime("pneumo_bag_%Y_%m_%d-%H_%M_%S"))
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        fail(f"--record-dir {path}: exists and is not an empty directory")
    return path


def start_runner(args, config_path, plant, log_dir=None, record_dir=None):
    """A ``PlantRunner`` from parsed arguments (exits with a one-line error on bad ones)."""
    try:
        settings = parse_settings(args.set)
        runner = PlantRunner(plant, config_path, processes=args.processes, cycles=args.cycles,
                             duration=args.duration, settings=settings,
                             print_table=not args.quiet, supply_model=args.supply_model,
                             grid_spacing=args.grid_spacing, log_dir=log_dir,
                             record_dir=record_dir, hmi_port=getattr(args, "hmi", None))
    except ValueError as error:
        fail(error)
    return runner


def execute(args, config_path, report_dir):
    """Run the plant of ``args``; write the report into ``report_dir`` (if any)."""
    from pneumo_twin.config import default_config_path

    path = config_path or str(default_config_path())
    plant = load_plant_or_exit(path)
    if args.cycles is not None and args.cycles < 1:
        fail(f"--cycles {args.cycles}: must be >= 1")
    if args.duration is not None and not args.duration > 0:
        fail(f"--duration {args.duration}: must be > 0")
    record_dir = record_dir_of(args, report_dir)
    runner = start_runner(args, str(Path(path).resolve()), plant,
                          log_dir=Path(report_dir) / "logs" if report_dir else None,
                          record_dir=record_dir)
    if record_dir is not None:
        print(f"recording to {runner.recording.bag_dir}", file=sys.stderr)
    for spec in (s for s in runner.specs if s.kind == "hmi"):
        print(f"HMI: Foxglove at ws://localhost:{spec.params['port']}, dashboard at "
              f"http://localhost:{spec.params.get('http_port', 8080)}/", file=sys.stderr)
    try:
        runner.run()
    except PlantError as error:
        fail(error)
    if runner.recording is not None:
        _print_bag(runner)
    if report_dir:
        path = write_report(runner, report_dir)
        print(f"report: {path}", file=sys.stderr)
    failed = runner.stop_reason and runner.stop_reason.startswith("node ")
    return 1 if failed else 0


def _print_bag(runner):
    """One line on the bag: messages and topics, and what the nodes published unrecorded."""
    bag = runner.recording.summary(published_totals(runner.monitor))
    if not bag["closed"]:
        print(f"pneumo-twin: error: bag {bag['error']}", file=sys.stderr)
        return
    line = (f"bag: {bag['path']}: {bag['message_count']} messages on "
            f"{len(bag['message_counts'])} topics")
    if bag["not_recorded"]:
        line += "; published but not recorded: " + ", ".join(
            f"{name} {c['published'] - c['recorded']} of {c['published']}"
            for name, c in bag["not_recorded"].items())
    else:
        line += ", every message the nodes published"
    print(line, file=sys.stderr)


def run(args):
    return execute(args, args.config, args.report)


def main(argv=None):
    """``python -m pneumo_twin.commands.plant ...``: the same as ``pneumo-twin plant ...``."""
    from pneumo_twin.cli import main as cli_main

    return cli_main(["plant", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
