"""Child processes of a plant run: set-up, CPU time, log tail, and the run's one-line error.

Offers: PlantError, child_setup, child_cpu_seconds, log_tail, STOP_TIMEOUT, REALTIME_NICE.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

__all__ = ["PlantError", "child_setup", "child_cpu_seconds", "log_tail", "STOP_TIMEOUT",
           "REALTIME_NICE"]

STOP_TIMEOUT = 5.0   # [s] for the children to exit after SIGINT, then SIGKILL
REALTIME_NICE = -10  # CPU priority of the actuator processes, when permitted


class PlantError(RuntimeError):
    """The plant could not start (one line)."""


def log_tail(path, lines=3):
    try:
        text = Path(path).read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return " | ".join(text[-lines:])


def child_setup(nice):
    """``preexec_fn`` of a node process: a process group of its own (a Ctrl-C at the terminal
    reaches the launcher alone, which stops the nodes in order: producers first, the recorder
    last), SIGTERM when the parent dies (Linux ``PR_SET_PDEATHSIG``), and the CPU priority
    ``nice`` when allowed."""
    def setup():
        os.setpgrp()
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
        except OSError:
            pass
        if nice:
            try:
                os.nice(nice)
            except OSError:       # not permitted: run at the normal priority
                pass
    return setup


def child_cpu_seconds(pid):
    """CPU time [s] used so far by process ``pid`` (user + system, Linux /proc), or None."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
