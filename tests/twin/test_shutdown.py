"""Clean shutdown of ``pneumo-twin plant --processes`` (both layouts): SIGTERM leaves no
orphan process and no partial report; a SIGKILLed launcher takes its node processes with it
(PDEATHSIG). A node whose stop hangs: tests/twin/test_stop_signals.py."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from pneumo_twin.nodes.stop_signals import NATIVE_GRACE, STOP_DEADLINE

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
    names = {pid: _node_name(pid) for pid in children}
    left = _survivors(children)
    logs = {name: _log_text(report, name) for name in names.values()}
    assert not left, ("node processes outlived a SIGKILLed launcher: "
                      + "; ".join(f"{names[pid]}: {logs[names[pid]][-2000:]}" for pid in left))
    hard = [name for name, text in logs.items()
            if "no clean stop within" in text or "most recent call first" in text]
    if hard:    # ended by a deadline, not by its clean stop: worth seeing, not a failure
        warnings.warn("clean stop hung, ended by its deadline: " + "; ".join(
            f"{name}: {logs[name][-2000:]}" for name in hard), stacklevel=1)
    assert not (report / "report.json").exists()


def _survivors(children):
    """The node processes still alive once their own deadlines have passed (a node's clean
    stop that hangs is ended by them: nodes/stop_signals.py), SIGKILLed so none is left."""
    deadline = time.monotonic() + STOP_DEADLINE + 2 * NATIVE_GRACE + 8.0
    while [pid for pid in children if _alive(pid)] and time.monotonic() < deadline:
        time.sleep(0.1)
    left = [pid for pid in children if _alive(pid)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    return left


def _node_name(pid):
    try:
        args = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
    except OSError:
        return str(pid)
    return next((arg.split(":=", 1)[1] for arg in args if arg.startswith("__node:=")), str(pid))


def _log_text(report, name):
    try:
        return (report / "logs" / f"{name}.log").read_text(errors="replace")
    except OSError:
        return ""


@pytest.mark.parametrize("layout", sorted(NODES))
def test_a_second_signal_while_stopping_exits_at_once(tmp_path, ros_env, layout):
    report = tmp_path / "report"
    plant = _start(report, ros_env, layout)
    try:
        children = _wait_nodes_ready(plant, report, layout)
        plant.send_signal(signal.SIGINT)
        time.sleep(0.1)                 # inside the ordered stop (about 1-3 s here)
        assert plant.poll() is None, "the first stop ended before the second signal"
        start = time.monotonic()
        plant.send_signal(signal.SIGTERM)
        code = plant.wait(timeout=10)
        elapsed = time.monotonic() - start
        out, err = plant.communicate()
    finally:
        if plant.poll() is None:
            plant.kill()
    assert code == 130, err
    assert "SIGTERM again while stopping: exiting at once" in err, err
    assert "Traceback" not in err, err
    assert elapsed < 5.0             # status and message above tell the forced exit apart
    assert not _survivors(children), "node processes outlived the launcher's forced exit"
    assert not (report / "report.json").exists()
