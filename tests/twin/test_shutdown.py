"""Clean shutdown of ``pneumo-twin plant --processes`` (both layouts): SIGTERM leaves no
orphan process and no partial report; a SIGKILLed launcher takes its node processes with it
(PDEATHSIG)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(120)]

NODES = {"nodes": 6,      # distribution, 3 actuators, controller, compressor
         "composed": 2}   # the machine, the compressor


def _children(pid):
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start(report, env, layout):
    return subprocess.Popen([sys.executable, "-m", "pneumo_twin.commands.plant", "--processes",
                             "--layout", layout, "--quiet", "--report", str(report)], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_nodes_ready(plant, report, layout, timeout=40.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        logs = list((report / "logs").glob("*.log")) if (report / "logs").is_dir() else []
        if len(logs) == NODES[layout] and all("READY" in p.read_text().split() for p in logs):
            return _children(plant.pid)
        assert plant.poll() is None, plant.stderr.read()
        time.sleep(0.1)
    pytest.fail(f"the plant's nodes were not READY within {timeout:.0f} s", pytrace=False)


@pytest.mark.parametrize("layout", sorted(NODES))
def test_sigterm_stops_everything_and_writes_a_whole_report(tmp_path, ros_env, layout):
    report = tmp_path / "report"
    plant = _start(report, ros_env, layout)
    try:
        children = _wait_nodes_ready(plant, report, layout)
        assert len(children) == NODES[layout]
        time.sleep(1.0)
        plant.send_signal(signal.SIGTERM)
        code = plant.wait(timeout=30)
        out, err = plant.communicate()
    finally:
        if plant.poll() is None:
            plant.kill()
    assert code == 0, err
    assert "Traceback" not in err, err
    assert not [pid for pid in children if _alive(pid)], "orphan node processes"
    files = sorted(p.name for p in report.iterdir() if p.is_file())
    assert not [name for name in files if name.endswith(".tmp")], files
    data = json.loads((report / "report.json").read_text())
    assert data["stopped_by"] == "SIGTERM" and data["mode"] == "processes"
    assert data["layout"] == layout
    assert set(data["plots"]) <= set(files)


@pytest.mark.parametrize("layout", sorted(NODES))
def test_killed_launcher_leaves_no_orphans(tmp_path, ros_env, layout):
    report = tmp_path / "report"
    plant = _start(report, ros_env, layout)
    try:
        children = _wait_nodes_ready(plant, report, layout)
    finally:
        plant.kill()
        plant.wait()
    deadline = time.monotonic() + 15.0
    while [pid for pid in children if _alive(pid)] and time.monotonic() < deadline:
        time.sleep(0.1)
    left = [pid for pid in children if _alive(pid)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, "node processes outlived a SIGKILLed launcher"
    assert not (report / "report.json").exists()


def test_a_node_whose_clean_stop_hangs_exits_at_the_deadline(ros_env):
    script = """
import os, signal, sys, threading, time
from pneumo_twin.nodes import common
common.STOP_DEADLINE = 0.5
stop = threading.Event()
signal.signal(signal.SIGTERM, common._stop_handler(stop, "hung_node"))
os.kill(os.getpid(), signal.SIGTERM)
stop.wait(5)
time.sleep(30)          # a clean stop that never returns
"""
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-c", script], env=ros_env, capture_output=True,
                            text=True, timeout=20)
    elapsed = time.monotonic() - start
    assert result.returncode == 3, result.stderr
    assert "hung_node: error: no clean stop within 0.5 s; exiting" in result.stderr
    assert elapsed < 10.0
