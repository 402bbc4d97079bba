"""Fixtures of the HMI bridge tests: the default plant with its hmi_bridge, spun in a thread.

``live_plant`` (one per test package run, shared by the ROS tests of this folder) is the
default plant as ``pneumo-twin plant --hmi`` runs it (``PlantRunner``): the twin's nodes in
this process, the bridge in a process of its own on free ports of 127.0.0.1 (read from its
log), and a DDS node of the test that keeps every CycleReport of
unit_a and every PlantEnergy as rclpy delivers them, for comparison with what the WebSocket
clients decode.
"""
from __future__ import annotations

import re
import sys
import threading
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
for extra in (HERE, HERE.parent / "bag"):
    if str(extra) not in sys.path:
        sys.path.insert(0, str(extra))

START_TIMEOUT = 60.0   # [s] nodes built (imports, target resolution) and every unit cycling
SERVING = re.compile(r"serving on ws://[^:]+:(\d+), dashboard on http://[^:]+:(\d+)/")


class LivePlant:
    """A running plant: ``runner``, the bridge's ``port`` and ``http_port``, ``dds`` (messages
    the test's own subscriptions received, by topic), spun by a thread until :meth:`stop`."""

    def __init__(self, tmp_path):
        from pneumo_twin.plant.runner import PlantRunner
        from pneumo_twin.config import default_config_path, load_plant

        path = default_config_path()
        self.plant = load_plant(path)
        self.units = [(m.name, u.name) for m, u in self.plant.units()]
        self.runner = PlantRunner(self.plant, str(path), processes=False, print_table=False,
                                  log_dir=tmp_path, hmi_port=0, layout="nodes",
                                  settings=[("hmi", "http_port", 0),
                                            ("hmi", "address", "127.0.0.1"),
                                            ("hmi", "discovery_period", 0.2)])
        self.dds = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        self.spin_error = None

    def start(self):
        import rclpy

        from diagnostic_msgs.msg import DiagnosticArray
        from pneumo_msgs.msg import CycleReport, PlantEnergy
        from pneumo_twin.nodes import interface

        self.runner.start()
        self.bridge_log = self.runner.log_dir / "plant_hmi_bridge.log"
        self.actuators = {(spec.machine, spec.unit): built[0]
                          for spec, built in self.runner.nodes if spec.kind == "actuator"}
        node = rclpy.create_node("hmi_test_dds", context=self.runner.context)
        machine, unit = self.units[0]
        self.report_topic = interface.cycle_report_topic(machine, unit)
        for topic, msg_type, qos in (
                (self.report_topic, CycleReport, interface.REPORT_QOS),
                (interface.PLANT_ENERGY_TOPIC, PlantEnergy, interface.REPORT_QOS),
                (interface.DIAGNOSTICS_TOPIC, DiagnosticArray, interface.DIAGNOSTICS_QOS)):
            node.create_subscription(msg_type, topic, lambda m, t=topic: self._keep(t, m), qos)
        self.dds_node = node
        self.runner.executor.add_node(node)
        self._thread = threading.Thread(target=self._spin, name="live-plant-spin", daemon=True)
        self._thread.start()
        self.wait(lambda: SERVING.search(self._bridge_log()), START_TIMEOUT,
                  "the bridge's ports in its log")
        match = SERVING.search(self._bridge_log())
        self.port, self.http_port = int(match.group(1)), int(match.group(2))
        self.wait(lambda: all(len(rows) >= 1 for rows in self.runner.monitor.reports.values()),
                  START_TIMEOUT, "a first cycle report of every unit")

    def _bridge_log(self):
        try:
            return self.bridge_log.read_text(errors="replace")
        except OSError:
            return ""

    def _keep(self, topic, msg):
        with self._lock:
            self.dds.setdefault(topic, []).append((time.time_ns(), msg))

    def received(self, topic):
        with self._lock:
            return list(self.dds.get(topic, []))

    def _spin(self):
        try:
            while not self._stop.is_set():
                self.runner.executor.spin_once(timeout_sec=0.05)
        except Exception as error:   # noqa: BLE001 - reported by wait()
            self.spin_error = error

    def wait(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while not predicate():
            code = next((c.poll() for _, c in self.runner.children if c.poll() is not None),
                        None)
            if code is not None:
                pytest.fail(f"the bridge exited with {code}: {self._bridge_log()[-2000:]}",
                            pytrace=False)
            if self.spin_error is not None:
                pytest.fail(f"the plant's executor failed: {self.spin_error!r}", pytrace=False)
            if time.monotonic() > deadline:
                pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}",
                            pytrace=False)
            time.sleep(0.02)

    def bridge_status(self):
        """``(level, message, {key: value})`` of the bridge's last /diagnostics status as
        received on DDS, or None."""
        for _, array in reversed(self.received("/diagnostics")):
            for status in array.status:
                if status.name == "pneumo_twin/plant/hmi_bridge":
                    level = status.level[0] if isinstance(status.level, bytes) else status.level
                    return level, status.message, {kv.key: kv.value for kv in status.values}
        return None

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(10)
        self.runner.executor.remove_node(self.dds_node)
        self.dds_node.destroy_node()
        self.runner.stop()


@pytest.fixture(scope="module")
def live_plant(tmp_path_factory):
    plant = LivePlant(tmp_path_factory.mktemp("hmi-plant"))
    try:
        plant.start()
    except BaseException:
        plant._stop.set()
        plant.runner.stop()
        raise
    yield plant
    plant.stop()
