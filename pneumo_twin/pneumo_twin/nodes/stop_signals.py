"""SIGINT/SIGTERM of a node process: a clean stop, and an exit in bounded time when it hangs.

Offers: StopSignals, STOP_DEADLINE, NATIVE_GRACE.

A node process stops cleanly on SIGINT or SIGTERM (the launcher's stop, or the kernel's
``PR_SET_PDEATHSIG`` when the launcher dies). The clean stop can hang where Python cannot
help: in a native call that holds the GIL (a DDS participant that never finishes deleting),
or, before Python ran its handler, in a native call that blocks the main thread (Python runs
signal handlers in the main thread only, between bytecodes). ``StopSignals`` therefore takes
the signals twice: by a Python handler, and by a thread of its own that reads the
interpreter's wakeup fd, which the C-level handler writes whichever thread the kernel chose.
The first of the two sets the stop event and arms three deadlines, each for a hang the one
before cannot end:

1. ``STOP_DEADLINE`` after the signal, a Python timer prints "<prog>: error: no clean stop
   within ... s; exiting" and every thread's traceback, and ends the process with status 3
   (needs the GIL);
2. ``NATIVE_GRACE`` later, faulthandler's native watchdog (no GIL) writes every thread's
   traceback to stderr (the node's log) and ends the process with status 1;
3. ``NATIVE_GRACE`` later again, SIGALRM with its default action: the kernel ends the process
   (a hang after the interpreter's finalisation, in a native destructor).

Not covered: a main thread that already held the GIL in a native call that never returns
before the signal came (the process hung before its stop; nothing in it runs Python).
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading

__all__ = ["StopSignals", "STOP_DEADLINE", "NATIVE_GRACE"]

STOP_DEADLINE = 10.0
"""[s] from SIGINT/SIGTERM to the exit with status 3 of a node whose clean stop hangs: a
stopped plant leaves no process behind."""

NATIVE_GRACE = 1.0
"""[s] after ``STOP_DEADLINE`` for the native watchdog (status 1, tracebacks), and as much
again for SIGALRM."""

_WAKE = 0   # the byte that wakes the watcher thread for ``restore`` (no signal has number 0)


class StopSignals:
    """The stop signals of one node process (install once, from the main thread).

    Parameters
    ----------
    stop : threading.Event
        Set at the first SIGINT/SIGTERM; the spin loop checks it.
    prog : str
        Executable name, for the hard-exit message.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, stop, prog):
        self.stop = stop
        self.prog = prog
        self._numbers = frozenset(int(sig) for sig in self.SIGNALS)
        self._lock = threading.Lock()
        self._armed = False
        self._closing = False
        self._thread = None
        self._previous = {}
        self._previous_fd = -1
        self._read_fd = self._write_fd = -1

    @property
    def armed(self):
        """True once a stop signal came (the deadlines run)."""
        return self._armed

    def install(self):
        """Set the handlers and the wakeup fd, start the watcher thread; return self."""
        self._read_fd, self._write_fd = os.pipe()
        os.set_blocking(self._write_fd, False)
        self._previous_fd = signal.set_wakeup_fd(self._write_fd, warn_on_full_buffer=False)
        self._previous = {sig: signal.signal(sig, self._handler) for sig in self.SIGNALS}
        self._thread = threading.Thread(target=self._watch, name=f"{self.prog} stop signals",
                                        daemon=True)
        self._thread.start()
        return self

    def restore(self):
        """Give back the previous handlers and wakeup fd; armed deadlines keep running (they
        also guard the rest of the exit)."""
        if self._thread is None:
            return
        self._closing = True
        signal.set_wakeup_fd(self._previous_fd)
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        try:
            os.write(self._write_fd, bytes([_WAKE]))
        except OSError:
            pass
        self._thread.join(timeout=1.0)
        for fd in (self._read_fd, self._write_fd):
            os.close(fd)
        self._thread = None

    # the two receivers
    def _handler(self, signum, frame):
        self._on_signal()

    def _watch(self):
        while not self._closing:
            try:
                data = os.read(self._read_fd, 64)
            except OSError:
                return
            if not data or self._closing:
                return
            if self._numbers.intersection(data):
                self._on_signal()

    def _on_signal(self):
        with self._lock:
            first = not self._armed
            self._armed = True
        self.stop.set()
        if first:
            self._arm()

    def _arm(self):
        prog, deadline = self.prog, STOP_DEADLINE

        def hard_exit():
            print(f"{prog}: error: no clean stop within {deadline:g} s; exiting",
                  file=sys.stderr, flush=True)
            try:     # where it hung, for the log
                faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
            except (AttributeError, OSError, ValueError):
                pass
            os._exit(3)

        timer = threading.Timer(deadline, hard_exit)
        timer.daemon = True
        timer.start()
        try:
            stream = sys.stderr.fileno()
        except (AttributeError, OSError, ValueError):
            stream = 2
        faulthandler.dump_traceback_later(deadline + NATIVE_GRACE, exit=True, file=stream)
        signal.setitimer(signal.ITIMER_REAL, deadline + 2.0 * NATIVE_GRACE)
