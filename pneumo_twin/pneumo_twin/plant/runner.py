"""``PlantRunner``: start, watch and stop a plant twin, in one process or several.

Layouts (``plant.specs.LAYOUTS``): ``composed`` (the default) runs each machine as one
``machine_node`` (its units, its distribution and the controller stand-in in one process,
stepped by one timer, coupled as offline); ``nodes`` runs one ``actuator_node`` per unit, one
``distribution_node`` and one ``cycle_controller`` per machine. Both have one
``compressor_node`` for the plant and, in this process, a monitor node (``nodes/monitor.py``)
that prints the per-cycle energy table and gathers the report. In one process every node runs
in one executor (``nodes.runtime.make_executor``); with processes the installed executables
(``lib/pneumo_twin/<node>``, where ``ros2 run`` finds them) run with
``--ros-args -r __node:=NAME -p NAME:=VALUE``, from the same configuration; the actuators and
machines at a raised CPU priority (nice -10) where the system allows it.

Stopping: after N cycles of every unit, after S seconds of cycling, or on request (SIGINT /
SIGTERM in ``run``; a second one while stopping exits at once). Child processes get SIGINT
(their nodes publish a last cumulative mass), are waited for with a timeout and then killed;
they also get SIGTERM should this process die (``PR_SET_PDEATHSIG``), so no orphan remains.

Recording: the ``recorder`` node runs in its own process in both modes (``PlantRecording``); it
starts first, each node waits until it has matched its publishers before publishing, and it
stops after the last node, so the bag holds every message the nodes published.

Offers: PlantRunner, SINGLE_PROCESS_DISTRIBUTION_RATE.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from pneumo_twin.nodes.monitor import Monitor
from pneumo_twin.plant.recording import PlantRecording
from pneumo_twin.plant.specs import plant_specs, ros_value
from pneumo_twin.plant.supervision import (REALTIME_NICE, STOP_TIMEOUT, PlantError,
                                           child_cpu_seconds, child_setup, log_tail)

__all__ = ["PlantRunner", "SINGLE_PROCESS_DISTRIBUTION_RATE"]

SINGLE_PROCESS_DISTRIBUTION_RATE = 250.0  # [Hz], see PlantRunner
_STOP_ORDER = (("controller", "actuator", "machine"), ("distribution", "compressor"), ("hmi",))
OWN_PROCESS_KINDS = ("hmi",)     # nodes in a process of their own in both modes
"""Stopped producers first, so that the consumers receive the units' last cumulative masses."""


class PlantRunner:
    """Start, watch and stop a plant (see the module docstring).

    Parameters
    ----------
    plant : Plant
    config_path : str
    processes : bool
        One process per node, or per composed machine (True), or all in this process.
    layout : {"composed", "nodes"}
        ``plant.specs.LAYOUTS``: one process per machine or one node per unit.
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
                 log_dir=None, out=sys.stdout, record_dir=None, layout="composed",
                 machines=None, compressor=False, hmi_port=None):
        from pneumo_twin.plant.selection import monitored_plant, select_specs

        if not processes and layout == "nodes":
            # one GIL: shorter distribution ticks keep the actuators' ticks on time
            settings = [("distribution", "rate", SINGLE_PROCESS_DISTRIBUTION_RATE)] \
                + list(settings)
        self.plant = plant
        self.config_path = str(config_path)
        self.processes = processes
        self.layout = layout
        self.cycles = cycles
        self.duration = duration
        self.out = out
        self.specs = select_specs(plant_specs(plant, self.config_path, cycles=cycles or 0,
                                              settings=settings, supply_model=supply_model,
                                              grid_spacing=grid_spacing, layout=layout,
                                              hmi_port=hmi_port),
                                  machines, compressor)
        self.monitor = Monitor(monitored_plant(plant, machines), print_table=print_table,
                               out=out)
        self.children = []
        self.nodes = []
        self.stop_reason = None
        self.started_wall = None
        self.cycling_since = None
        self.temporary_logs = not log_dir
        self.log_dir = Path(log_dir) if log_dir else Path(tempfile.mkdtemp(prefix="pneumo-plant-"))
        self.recording = (PlantRecording(record_dir, self.log_dir / "recorder.log")
                          if record_dir else None)
        self.cpu_seconds = {}
        self.cpu_wall = None
        self.context = self.executor = None
        self._stopped = False
        self._stop = threading.Event()
        self._signals_taken = 0

    def request_stop(self, reason):
        if self.stop_reason is None:
            self.stop_reason = reason
        self._stop.set()

    # processes
    def _start_processes(self, kinds=None):
        from ament_index_python.packages import get_package_prefix

        from pneumo_twin.nodes.runtime import RECORDER_ENV

        lib = Path(get_package_prefix("pneumo_twin")) / "lib" / "pneumo_twin"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in (s for s in self.specs if kinds is None or s.kind in kinds):
            args = [str(lib / spec.executable), "--ros-args", "-r", f"__node:={spec.name}"]
            for name, value in spec.params.items():
                args += ["-p", f"{name}:={ros_value(value)}"]
            log = open(self.log_dir / f"{spec.name}.log", "w")
            nice = REALTIME_NICE if spec.kind in ("actuator", "machine") else 0
            env = dict(os.environ, PYTHONUNBUFFERED="1")
            if self.recording is not None:   # each node waits for it before publishing
                env[RECORDER_ENV] = self.recording.node_name
            child = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=log,
                                     stderr=subprocess.STDOUT, preexec_fn=child_setup(nice),
                                     env=env)
            log.close()
            self.children.append((spec, child))

    def child_cpu_seconds(self):
        """CPU time [s] used so far by each running child, by node name (Linux /proc)."""
        cpu = {}
        for spec, child in self.children:
            seconds = child_cpu_seconds(child.pid)
            if seconds is not None:
                cpu[spec.name] = seconds
        return cpu

    def _stop_processes(self):
        """SIGINT to the producers first (controllers, actuators), then to the consumers, so
        that the compressor and distribution receive the actuators' last cumulative masses;
        SIGKILL whatever has not exited within ``STOP_TIMEOUT``."""
        self.cpu_seconds = self.child_cpu_seconds()
        self.cpu_wall = time.time() - self.started_wall
        deadline = time.monotonic() + STOP_TIMEOUT
        for kinds in _STOP_ORDER:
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

    def discard_temporary_logs(self):
        """Remove the node logs of a run given no log directory (a temporary one), once the
        run is over and nothing reads them any more."""
        if self.temporary_logs:
            shutil.rmtree(self.log_dir, ignore_errors=True)

    def child_pids(self):
        return [child.pid for _, child in self.children]

    # single process
    def _make_nodes(self, context):
        from rclpy.parameter import Parameter

        from pneumo_twin.nodes.actuator_node import ActuatorNode
        from pneumo_twin.nodes.compressor_node import CompressorNode
        from pneumo_twin.nodes.cycle_controller import CycleController
        from pneumo_twin.nodes.distribution_node import DistributionNode
        from pneumo_twin.nodes.machine_node import build_machine

        classes = {"actuator": ActuatorNode, "distribution": DistributionNode,
                   "compressor": CompressorNode, "controller": CycleController,
                   "machine": build_machine}
        for spec in (s for s in self.specs if s.kind not in OWN_PROCESS_KINDS):
            overrides = [Parameter(name, value=value) for name, value in spec.params.items()]
            built = classes[spec.kind](spec.name, context=context,
                                       parameter_overrides=overrides)
            self.nodes.append((spec, list(built) if isinstance(built, list) else [built]))

    def start(self):
        """Start the nodes (and the monitor) in a context of this runner."""
        import rclpy

        from pneumo_twin.errors import ConfigError, DomainError, SimulationError
        from pneumo_twin.nodes.params import NodeStartError
        from pneumo_twin.nodes.runtime import RECORDER_ENV, make_executor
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
            if self.recording is not None or os.environ.get(RECORDER_ENV):
                self._wait_for_recorder()
            for node in self._all_nodes():
                self.executor.add_node(node)
            self._start_processes(OWN_PROCESS_KINDS)   # the hmi_bridge takes no time from them

    def _wait_for_recorder(self):
        """Hold the (not yet spun) nodes until the recorder matched their publishers."""
        from pneumo_twin.nodes.runtime import RECORDER_ENV, RECORDER_WAIT_TIMEOUT, wait_for_recorder

        recorder = self.recording.node_name if self.recording else os.environ[RECORDER_ENV]
        deadline = time.monotonic() + RECORDER_WAIT_TIMEOUT
        missing = []
        for node in self._all_nodes():
            missing += wait_for_recorder(node, recorder,
                                         max(0.0, deadline - time.monotonic()), self._stop)
        if missing and not self._stop.is_set():
            print(f"pneumo-twin: warning: the recorder has not subscribed within "
                  f"{RECORDER_WAIT_TIMEOUT:g} s to {', '.join(sorted(set(missing)))}; "
                  "publishing unrecorded", file=sys.stderr)

    def _all_nodes(self):
        return [node for _, nodes in self.nodes for node in nodes]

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
            for kinds in _STOP_ORDER:
                for spec, nodes in self.nodes:
                    if spec.kind not in kinds:
                        continue
                    for node in nodes:      # as a stopped process: no timer after finish
                        for timer in node.timers:
                            timer.cancel()
                    for node in nodes:
                        if context.ok():
                            node.finish(timeout=0.0)
                if context.ok():
                    self.spin_for(0.2)
        if context.ok():
            self.spin_for(0.3)
        for node in [*self._all_nodes(), self.monitor.node]:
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

        previous = {sig: signal.signal(sig, self._on_signal)
                    for sig in (signal.SIGINT, signal.SIGTERM)}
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

    def _on_signal(self, signum, frame):
        """SIGINT/SIGTERM: stop in order; a second one while stopping: exit at once (status
        130, no report), the node processes then stop on their own (``PR_SET_PDEATHSIG``)."""
        name = signal.Signals(signum).name
        self._signals_taken += 1
        if self._signals_taken > 1 and self._stop.is_set():
            print(f"pneumo-twin: {name} again while stopping: exiting at once, without a "
                  "report (the node processes stop on their own)", file=sys.stderr, flush=True)
            os._exit(130)
        self.request_stop(name)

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
                    tail = log_tail(self.log_dir / f"{spec.name}.log")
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
