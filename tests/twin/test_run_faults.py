"""Faults around ``pneumo-twin run``: a Ctrl-C at the terminal (SIGINT to the foreground
process group) stops the nodes in order and the bag holds every message they published; a
live table whose output is closed (``| head -n 1``) ends the table, not the run."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def _run(out, env, **options):
    return subprocess.Popen([sys.executable, "-m", "pneumo_twin.commands.run", "--duration",
                             "60", "--out", str(out)], env=env, stdin=subprocess.DEVNULL,
                            text=True, **options)


def _wait_for_cycles(out, process, timeout=90.0):
    """Until the recorder holds a few cycle reports (the plant is running)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert process.poll() is None, "the run ended early"
        logs = out / "logs"
        if logs.is_dir() and any("READY" in p.read_text(errors="replace")
                                 for p in logs.glob("machine_1*.log")):
            return
        time.sleep(0.2)
    pytest.fail("the plant did not start", pytrace=False)


def test_ctrl_c_at_the_terminal_stops_in_order_and_loses_nothing(tmp_path, ros_env):
    out = tmp_path / "run"
    run = _run(out, ros_env, start_new_session=True, stdout=subprocess.DEVNULL,
               stderr=subprocess.PIPE)
    try:
        _wait_for_cycles(out, run)
        time.sleep(3.0)
        os.killpg(run.pid, signal.SIGINT)           # the terminal's Ctrl-C: the whole group
        _, err = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
    assert run.returncode == 0, err
    assert "Traceback" not in err, err
    data = json.loads((out / "report.json").read_text())
    assert data["stopped_by"] == "SIGINT"
    bag = data["bag"]
    assert bag["closed"] and bag["not_recorded"] == {}, bag["not_recorded"]
    assert bag["message_counts"] == bag["published_counts"]


def test_a_closed_table_output_ends_the_table_not_the_run(tmp_path, ros_env):
    out = tmp_path / "run"
    run = subprocess.Popen([sys.executable, "-m", "pneumo_twin.commands.run", "--cycles", "1",
                            "--out", str(out)], env=ros_env, stdin=subprocess.DEVNULL,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = run.stdout.readline()                   # what `| head -n 1` reads
    run.stdout.close()
    _, err = run.communicate(timeout=150)
    assert first.split()[:2] == ["unit", "cycle"]
    assert run.returncode == 0, err
    assert "Traceback" not in err and "FATAL" not in err, err
    assert "output was closed" in err
    data = json.loads((out / "report.json").read_text())
    assert all(len(unit["cycles"]) >= 1 for unit in data["units"].values())
