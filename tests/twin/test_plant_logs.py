"""The node logs of ``pneumo-twin plant`` without ``--report``: a temporary directory that a
finished run removes and a run with a failed node keeps and names."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(180)]


def _plant(tmp_path, ros_env, *args):
    env = dict(ros_env, TMPDIR=str(tmp_path))
    return subprocess.Popen([sys.executable, "-m", "pneumo_twin.commands.plant", "--quiet",
                             "--no-record", *args], env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _log_dirs(tmp_path):
    return sorted(tmp_path.glob("pneumo-plant-*"))


def test_a_finished_run_leaves_no_temporary_logs(tmp_path, ros_env):
    plant = _plant(tmp_path, ros_env, "--cycles", "1")
    out, err = plant.communicate(timeout=150)
    assert plant.returncode == 0, err
    assert "Traceback" not in err, err
    assert not _log_dirs(tmp_path), [p.name for p in _log_dirs(tmp_path)]


def test_a_run_with_a_failed_node_keeps_its_logs_and_names_them(tmp_path, ros_env):
    plant = _plant(tmp_path, ros_env, "--duration", "60")
    try:
        deadline = time.monotonic() + 60
        machine_log = None
        while time.monotonic() < deadline and machine_log is None:
            logs = [path for directory in _log_dirs(tmp_path)
                    for path in directory.glob("machine_*.log")]
            if logs and "READY" in logs[0].read_text().split():
                machine_log = logs[0]
            assert plant.poll() is None, plant.stderr.read()
            time.sleep(0.1)
        assert machine_log is not None, "the machine node was not READY within 60 s"
        pid = next(int(entry.name) for entry in Path("/proc").iterdir()
                   if entry.name.isdigit() and f"__node:={machine_log.stem}".encode()
                   in _cmdline(entry))
        os.kill(pid, signal.SIGKILL)
        out, err = plant.communicate(timeout=60)
    finally:
        if plant.poll() is None:
            plant.kill()
            plant.wait()
    assert plant.returncode == 1, err
    assert f"node {machine_log.stem} exited with status" in err, err
    assert f"the nodes' logs: {machine_log.parent}" in err, err
    assert machine_log.is_file()


def _cmdline(entry):
    try:
        return (entry / "cmdline").read_bytes()
    except OSError:
        return b""
