"""Helpers of the tests across hosts: a network of namespaces that is always removed, processes
started in its hosts, and the observer's lines.

- ``host_network(hosts, multicast)``: a context manager around
  ``pneumo_twin.bench.netns.HostNetwork`` that skips the test with the reason where namespaces
  cannot be made (not root, no ``ip``), removes the leftovers of killed runs first, and, in a
  ``finally``, stops every process started in it and removes every namespace and link it made.
- ``HostProcess``: a process in a host, its output in a log file; SIGINT and a bounded wait to
  stop it, SIGKILL after that.
- ``Observer``: ``observer.py`` in a host, its JSON lines gathered by a thread.
- ``wait_for(predicate, timeout, what)``: fails the test on timeout.
- ``clock_offset_env(directory, offset)``: the environment of a process whose wall clock is
  ``offset`` seconds off (``clock_offset.c``, an LD_PRELOAD shim built with ``cc``).
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from pneumo_twin.bench.netns import HostNetwork, remove_leftovers, unavailable_reason

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
DDS_PROFILES = REPO / "config" / "dds"
STOP_TIMEOUT = 20.0     # [s] for a plant process to stop after SIGINT (its recorder included)


def wait_for(predicate, timeout, what, check=None):
    """Poll ``predicate()`` every 20 ms until true; fail after ``timeout`` [s]. ``check()``
    may fail the test early (a process that exited)."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if check is not None:
            check()
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}", pytrace=False)
        time.sleep(0.02)


class HostProcess:
    """A command run in a host of ``network``, stdout and stderr into ``log``."""

    def __init__(self, network, host, argv, env, log):
        self.log = Path(log)
        self.argv = list(map(str, argv))
        self.interrupted = False
        with open(self.log, "w") as out:
            self.popen = subprocess.Popen(network.command(host, *self.argv), env=env,
                                          stdin=subprocess.DEVNULL, stdout=out,
                                          stderr=subprocess.STDOUT)

    def text(self):
        return self.log.read_text(errors="replace")

    def check_running(self):
        code = self.popen.poll()
        if code is not None:
            pytest.fail(f"{' '.join(self.argv[:4])} exited with {code}:\n{self.text()[-3000:]}",
                        pytrace=False)

    def interrupt(self):
        """SIGINT, once (a second one would end a plant in the middle of its clean stop)."""
        if self.popen.poll() is None and not self.interrupted:
            self.popen.send_signal(signal.SIGINT)
            self.interrupted = True

    def stop(self, timeout=STOP_TIMEOUT):
        """SIGINT (once), wait; SIGKILL after ``timeout`` [s]. Returns the exit status."""
        if self.popen.poll() is None:
            self.interrupt()
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        return self.popen.returncode

    def kill(self):
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.wait()


class Observer(HostProcess):
    """``observer.py CONFIG`` in a host: ``statuses`` (the compressor's diagnostics) and
    ``graphs`` (publisher counts per draw topic), each line as a dict, in arrival order."""

    def __init__(self, network, host, config, env, log):
        super().__init__(network, host, [sys.executable, HERE / "observer.py", config], env,
                         log)
        self.statuses, self.graphs, self.ready = [], [], threading.Event()
        self._thread = None

    def _follow(self):
        with open(self.log) as stream:
            pending = ""
            while True:
                chunk = stream.readline()
                if not chunk:
                    if self.popen.poll() is not None:
                        return
                    time.sleep(0.01)
                    continue
                pending += chunk
                if not pending.endswith("\n"):       # a line still being written
                    continue
                line, pending = pending, ""
                if not line.startswith("{"):
                    continue
                item = json.loads(line)
                if "ready" in item:
                    self.ready.set()
                elif "publishers" in item:
                    self.graphs.append(item)
                else:
                    self.statuses.append(item)

    def start_following(self):
        self._thread = threading.Thread(target=self._follow, daemon=True)
        self._thread.start()
        return self

    def last(self):
        return self.statuses[-1] if self.statuses else None

    def first_after(self, t, predicate):
        """The first status received after monotonic time ``t`` with ``predicate(status)``."""
        for status in list(self.statuses):
            if status["t"] >= t and predicate(status):
                return status
        return None


@contextlib.contextmanager
def host_network(hosts, multicast=True, tag="n"):
    """A ``HostNetwork`` and the processes started in it (``started``: append them), all
    removed on exit, also on failure; skips where namespaces cannot be made."""
    reason = unavailable_reason()
    if reason is not None:
        pytest.skip(f"no network namespaces here: {reason}")
    remove_leftovers()
    network = HostNetwork(hosts, multicast=multicast, tag=tag)
    network.started = []
    network.create()
    try:
        yield network
    finally:
        for process in reversed(network.started):
            process.kill()
        network.remove()


def domain_env(domain_id, profile_env):
    """The environment of a plant process on ``domain_id`` across hosts: SUBNET discovery
    range, UDPv4 only (the namespaces share /dev/shm: Fast DDS's shared-memory transport would
    join them past the network), the profile's variables."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
               FASTDDS_BUILTIN_TRANSPORTS="UDPv4", PYTHONUNBUFFERED="1")
    for name in ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY", "FASTRTPS_DEFAULT_PROFILES_FILE",
                 "ROS_DISCOVERY_SERVER", "PNEUMO_TWIN_RECORDER"):
        env.pop(name, None)
    env.update(profile_env)
    return env


def clock_offset_env(directory, offset):
    """``{LD_PRELOAD, PNEUMO_CLOCK_OFFSET_NS}`` for a process whose CLOCK_REALTIME reads
    ``offset`` [s] off; ``{}`` for 0. Skips the test where no C compiler builds the shim."""
    if not offset:
        return {}
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler (cc) to build the clock-offset shim")
    library = Path(directory) / "clock_offset.so"
    if not library.exists():
        subprocess.run([compiler, "-shared", "-fPIC", "-O2", "-o", str(library),
                        str(HERE / "clock_offset.c"), "-ldl", "-lpthread"], check=True,
                       timeout=60)
    return {"LD_PRELOAD": str(library), "PNEUMO_CLOCK_OFFSET_NS": str(int(offset * 1e9))}
