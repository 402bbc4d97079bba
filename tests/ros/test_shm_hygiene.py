"""A SIGKILLed participant's Fast DDS shared-memory files are zombies the test session removes
(``fastdds_shm.clean_zombie_shm``, which tests/conftest.py runs after every ROS test); a live
participant's files stay."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fastdds_shm import clean_zombie_shm

SHM = Path("/dev/shm")
PARTICIPANT = """
import rclpy, sys, time
rclpy.init()
node = rclpy.create_node("shm_hygiene_probe")
print("READY", flush=True)
time.sleep(60)
"""


def _lock_files():
    return {path.name for path in SHM.glob("fastrtps_*_el")}


def _start(ros_env):
    before = _lock_files()
    process = subprocess.Popen([sys.executable, "-c", PARTICIPANT], env=ros_env,
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert process.stdout.readline().strip() == "READY"
    deadline = time.monotonic() + 10.0
    while not (_lock_files() - before) and time.monotonic() < deadline:
        time.sleep(0.05)
    return process, _lock_files() - before


@pytest.mark.skipif(not SHM.is_dir(), reason="no /dev/shm")
def test_a_killed_participants_files_are_removed_and_a_live_ones_kept(ros_env):
    live, live_files = _start(ros_env)
    killed, killed_files = _start(ros_env)
    try:
        if not killed_files:
            pytest.skip("this Fast DDS build makes no shared-memory lock files")
        killed.send_signal(signal.SIGKILL)
        killed.wait()
        assert killed_files <= _lock_files(), "a SIGKILLed participant leaves its files"
        clean_zombie_shm()
        assert not (killed_files & _lock_files()), "its zombie files were not removed"
        assert live_files <= _lock_files(), "a live participant's files were removed"
    finally:
        for process in (live, killed):
            if process.poll() is None:
                process.kill()
                process.wait()
