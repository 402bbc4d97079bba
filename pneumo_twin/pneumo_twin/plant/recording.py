"""Recording a plant run: the installed ``recorder`` node in a process of its own.

Offers: PlantRecording, twin_topics, RECORDER_NODE.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

from pneumo_twin.plant.supervision import PlantError, child_setup, log_tail

__all__ = ["PlantRecording", "twin_topics", "RECORDER_NODE"]

RECORDER_NODE = "plant_recorder"
RECORDER_START_TIMEOUT = 30.0  # [s] for the recorder process to build its node (imports)
RECORDER_STOP_TIMEOUT = 15.0   # [s] for it to close the bag after SIGINT, then SIGKILL
RECORDER_DISCOVERY_PERIOD = 0.1  # [s] its graph polling period


def twin_topics(plant, layout="nodes"):
    """Every topic of the plant's twin (``nodes.interface``); the ``composed`` layout has no
    SupplyPressure topics (its units and their supply share a process).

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
                       (i.cycle_report_topic(m, u), CycleReport, i.REPORT_QOS)]
            if layout != "composed":
                topics.append((i.supply_topic(m, u), SupplyPressure, i.SUPPLY_QOS))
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
    (:func:`pneumo_twin.nodes.runtime.wait_for_recorder`: ``$PNEUMO_TWIN_RECORDER`` for the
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
                                            preexec_fn=child_setup(0),
                                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
        deadline = time.monotonic() + RECORDER_START_TIMEOUT
        while "recording to " not in self._log():
            code = self.process.poll()
            if code is not None:
                raise PlantError(f"recorder exited with status {code}: "
                                 f"{log_tail(self.log_path) or 'no output'}")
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
                f"({log_tail(self.log_path) or 'no output'}); the plant runs on unrecorded; "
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
