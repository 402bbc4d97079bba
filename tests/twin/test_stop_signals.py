"""A node process ends in bounded time whatever hangs its stop (nodes/stop_signals.py).

Every kind of hang a clean stop can meet, crossed with every way the stop signal comes
(SIGTERM, SIGINT, the launcher's death through PR_SET_PDEATHSIG): the process is gone within
``STOP_DEADLINE + 2 NATIVE_GRACE`` (plus start-up and slack), and its log says why.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from pneumo_twin.nodes import stop_signals

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

DEADLINE = 0.4    # [s] STOP_DEADLINE in the hung process
GRACE = 0.4       # [s] NATIVE_GRACE in the hung process
SLACK = 6.0       # [s] a loaded machine's start-up and scheduling

NODE = textwrap.dedent("""
    import ctypes, sys, threading, time
    from pneumo_twin.nodes import stop_signals
    stop_signals.STOP_DEADLINE = {deadline}
    stop_signals.NATIVE_GRACE = {grace}
    stop = threading.Event()
    signals = stop_signals.StopSignals(stop, "hung_node").install()
    hang = sys.argv[1]

    def lock_forever(library):
        # the main thread locks a mutex it holds: a futex wait in C that signals do not end;
        # PyDLL keeps the GIL through the call, CDLL releases it
        mutex = ctypes.create_string_buffer(64)     # zeros: PTHREAD_MUTEX_INITIALIZER
        library.pthread_mutex_lock(mutex)
        library.pthread_mutex_lock(mutex)

    print("READY", flush=True)
    if hang == "blocked_before_signal":     # Python cannot run its handler
        lock_forever(ctypes.CDLL(None))
    stop.wait(30)
    print("stopping", flush=True)
    if hang == "python":
        time.sleep(60)
    elif hang == "native":
        lock_forever(ctypes.CDLL(None))
    elif hang == "native_holding_gil":
        lock_forever(ctypes.PyDLL(None))
    elif hang == "at_exit":                 # a native destructor after finalisation
        libc = ctypes.CDLL(None)
        libc.__cxa_atexit(ctypes.cast(libc.pause, ctypes.c_void_p), None, None)
        signals.restore()
        sys.exit(0)
    elif hang == "none":
        signals.restore()
        sys.exit(0)
""")

# the hang -> how the process ends: exit status (None: killed by the kernel), what its log says
HANGS = {
    "none": (0, "stopping"),
    "python": (3, "hung_node: error: no clean stop within"),
    "native": (3, "hung_node: error: no clean stop within"),
    "blocked_before_signal": (3, "hung_node: error: no clean stop within"),
    "native_holding_gil": (1, "most recent call first"),
    "at_exit": (-signal.SIGALRM, "stopping"),
}

PARENT = textwrap.dedent("""
    import subprocess, sys
    from pneumo_twin.plant.supervision import child_setup
    with open(sys.argv[1], "w") as log:
        child = subprocess.Popen([sys.executable, "-c", sys.argv[2], sys.argv[3]],
                                 stdout=log, stderr=subprocess.STDOUT,
                                 preexec_fn=child_setup(0))
    print(child.pid, flush=True)
    child.wait()
""")


def _gone(pid):
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _wait_for(predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return False


def test_the_defaults_bound_a_stop_within_the_launchers_patience():
    """The launcher SIGKILLs a node that is not gone STOP_TIMEOUT after its SIGINT; the node's
    own deadlines sit behind that and are what is left when the launcher is gone."""
    from pneumo_twin.plant.supervision import STOP_TIMEOUT
    assert STOP_TIMEOUT < stop_signals.STOP_DEADLINE
    assert 0 < stop_signals.NATIVE_GRACE < stop_signals.STOP_DEADLINE


@pytest.mark.parametrize("source", ["SIGTERM", "SIGINT", "launcher_killed"])
@pytest.mark.parametrize("hang", sorted(HANGS))
def test_a_hung_stop_ends_in_bounded_time(tmp_path, hang, source):
    code, says = HANGS[hang]
    script = NODE.format(deadline=DEADLINE, grace=GRACE)
    log = tmp_path / "node.log"
    bound = DEADLINE + 2 * GRACE + SLACK
    if source == "launcher_killed":
        parent = subprocess.Popen([sys.executable, "-c", PARENT, str(log), script, hang],
                                  stdout=subprocess.PIPE, text=True)
        pid = int(parent.stdout.readline())
        assert _wait_for(lambda: "READY" in log.read_text(), 30), log.read_text()
        start = time.monotonic()
        parent.kill()
        parent.wait()
        gone = _wait_for(lambda: _gone(pid), bound)
        elapsed = time.monotonic() - start
        if not gone:
            os.kill(pid, signal.SIGKILL)
        assert gone, f"the node outlived its killed launcher by {bound:.0f} s: {log.read_text()}"
    else:
        with open(log, "w") as out:
            node = subprocess.Popen([sys.executable, "-c", script, hang], stdout=out,
                                    stderr=subprocess.STDOUT)
        try:
            assert _wait_for(lambda: "READY" in log.read_text(), 30), log.read_text()
            time.sleep(0.2)     # into the hang that comes before the signal
            start = time.monotonic()
            node.send_signal(getattr(signal, source))
            status = node.wait(timeout=bound)
            elapsed = time.monotonic() - start
        finally:
            if node.poll() is None:
                node.kill()
        assert status == code, log.read_text()
    assert says in log.read_text(), log.read_text()
    assert elapsed < bound
    if code == 3:      # the Python deadline ends it, not the native ones after it
        assert elapsed >= DEADLINE - 0.05
        assert "most recent call first" in log.read_text()    # and says where it hung
