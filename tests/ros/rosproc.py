"""A helper subprocess for multi-process ROS tests, with its output collected."""
from __future__ import annotations

import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from collections.abc import Callable, Sequence

import pytest

HERE = Path(__file__).resolve().parent
# Time allowed for DDS discovery between processes (matching pub/sub).
DISCOVERY_TIMEOUT = 10.0


def wait_until(
    predicate: Callable[[], bool],
    timeout: float,
    what: str | Callable[[], str],
    spin: Callable[[], None] | None = None,
) -> None:
    """Poll ``predicate`` (calling ``spin`` between polls); fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            what = what() if callable(what) else what
            pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}", pytrace=False)
        if spin is not None:
            spin()
        else:
            time.sleep(0.02)


class RosProcess:
    """Run ``python tests/ros/<script> args...`` with stdin/stdout/stderr piped."""

    def __init__(self, script: str, args: Sequence[str], env: dict[str, str]) -> None:
        self.cmd = [sys.executable, str(HERE / script), *args]
        self.proc = subprocess.Popen(
            self.cmd, env=env, cwd=HERE, text=True,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )
        self._lines: queue.Queue[str] = queue.Queue()
        self.stdout: list[str] = []
        self._stderr: list[str] = []
        threading.Thread(target=self._pump, args=(self.proc.stdout, True), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.proc.stderr, False), daemon=True).start()

    def _pump(self, stream, is_stdout: bool) -> None:
        for line in stream:
            if is_stdout:
                self.stdout.append(line)
                self._lines.put(line.strip())
            else:
                self._stderr.append(line)

    @property
    def stderr(self) -> str:
        return "".join(self._stderr)

    def describe(self) -> str:
        return (f"helper {' '.join(self.cmd[1:])} (exit {self.proc.poll()})\n"
                f"stdout:\n{''.join(self.stdout)}stderr:\n{self.stderr}")

    def expect_line(self, token: str, timeout: float) -> None:
        """Wait for a stdout line equal to ``token`` or fail the test."""
        deadline = time.monotonic() + timeout
        exited = False
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                pytest.fail(f"no {token!r} within {timeout:.0f} s from {self.describe()}",
                            pytrace=False)
            try:
                if self._lines.get(timeout=min(remaining, 0.1)) == token:
                    return
            except queue.Empty:
                if self.proc.poll() is not None:
                    if exited:  # exited and its output drained: the token never came
                        pytest.fail(f"helper exited before {token!r}: {self.describe()}",
                                    pytrace=False)
                    exited = True

    def finish(self, timeout: float = 10.0) -> int:
        """Close stdin (the helper's signal to exit) and wait for it."""
        try:
            if self.proc.stdin and not self.proc.stdin.closed:
                self.proc.stdin.close()
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            pytest.fail(f"helper did not exit within {timeout:.0f} s: {self.describe()}",
                        pytrace=False)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
