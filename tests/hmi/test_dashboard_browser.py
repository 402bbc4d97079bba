"""The dashboard in a real headless Chromium, against the live default plant.

Chromium comes from the system packages: when it is missing the test installs it
(``apt-get install chromium``) and skips, saying why, when that is impossible. It is driven over
the Chrome DevTools protocol with a small WebSocket client: the page must show every unit of
the default plant, with the E_c of the unit's last cycle as DDS carried it, and show the next
cycle's E_c as cycles complete. The screenshot is written to the test's folder, and to
``$PNEUMO_SAVE_FIGURES/dashboard.png`` when that variable names a directory (the docs' figure:
``PNEUMO_SAVE_FIGURES=docs/figures scripts/test tests/hmi/test_dashboard_browser.py``).
"""
from __future__ import annotations

import base64
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900)]

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
                  "--window-size=1280,440", "--remote-debugging-port=0"]
INSTALL_TIMEOUT = 600.0   # [s] apt-get update + install
PAGE_TIMEOUT = 30.0       # [s] for the page to show every unit with a cycle
SCREEN = (1280, 440)      # [px] viewport of the screenshot


def chromium():
    """The Chromium executable, installed with apt-get if missing; skip with the reason."""
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    if shutil.which("apt-get") is None:
        pytest.skip("no Chromium and no apt-get to install it (Debian package chromium)")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    try:
        for command in (["apt-get", "update", "-qq"],
                        ["apt-get", "install", "-y", "-qq", "chromium"]):
            result = subprocess.run(command, env=env, capture_output=True, text=True,
                                    timeout=INSTALL_TIMEOUT, stdin=subprocess.DEVNULL)
            if result.returncode != 0:
                tail = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["?"]
                pytest.skip(f"Chromium cannot be installed: {' '.join(command)} exited "
                            f"{result.returncode}: {tail[0]}")
    except (OSError, subprocess.TimeoutExpired) as error:
        pytest.skip(f"Chromium cannot be installed: {error}")
    path = shutil.which("chromium")
    if path is None:
        pytest.skip("apt-get install chromium succeeded but no chromium is on PATH")
    return path


class DevTools:
    """A minimal Chrome DevTools protocol client over one page's WebSocket."""

    def __init__(self, url):
        from websockets.sync.client import connect

        self.ws = connect(url, max_size=None, open_timeout=10).__enter__()
        self._next = 1

    def call(self, method, timeout=15.0, **params):
        call_id = self._next
        self._next += 1
        self.ws.send(json.dumps({"id": call_id, "method": method, "params": params}))
        deadline = time.monotonic() + timeout
        while True:
            reply = json.loads(self.ws.recv(timeout=max(0.01, deadline - time.monotonic())))
            if reply.get("id") == call_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def evaluate(self, expression):
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def close(self):
        self.ws.close()


@pytest.fixture
def browser(tmp_path):
    exe = chromium()
    process = subprocess.Popen([exe, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
                                "about:blank"], stdin=subprocess.DEVNULL,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        port, deadline = None, time.monotonic() + 30
        while port is None:
            line = process.stderr.readline()
            match = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line)
            if match:
                port = int(match.group(1))
            elif not line and process.poll() is not None:
                pytest.fail(f"chromium exited with {process.returncode}", pytrace=False)
            elif time.monotonic() > deadline:
                pytest.fail("chromium did not open its DevTools port within 30 s",
                            pytrace=False)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            pages = [t for t in json.load(r) if t.get("type") == "page"]
        tools = DevTools(pages[0]["webSocketDebuggerUrl"])
        yield tools
        tools.close()
    finally:
        try:
            os.killpg(process.pid, signal.SIGTERM)   # chromium and its own children
            process.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)
        process.stderr.close()


SHOWN = """!document.getElementById('plant-kwh') ? "null" :
JSON.stringify(Array.from(document.querySelectorAll('[data-unit]')).map(function (c) {
  return {unit: c.getAttribute('data-unit'), cycle: c.querySelector('.cycle').textContent,
          ec: c.querySelector('.ec').textContent, er: c.querySelector('.er').textContent,
          spark: c.querySelector('.spark polyline').getAttribute('points') || ''};
}).concat([{plant: document.getElementById('plant-kwh').textContent,
            status: document.getElementById('connection').textContent}]))"""


def shown(tools):
    """``({unit: what its card shows}, {plant, status})``; nothing before the page loaded."""
    rows = json.loads(tools.evaluate(SHOWN))
    if rows is None:
        return {}, {"plant": "", "status": ""}
    units = {r["unit"]: r for r in rows if "unit" in r}
    return units, rows[-1]


def cycle_of(row):
    match = re.fullmatch(r"cycle (\d+)", row["cycle"])
    return int(match.group(1)) if match else None


def test_dashboard_shows_every_unit_and_follows_the_cycles(live_plant, browser, tmp_path):
    keys = [f"{m}/{u}" for m, u in live_plant.units]
    reports = live_plant.runner.monitor.reports
    browser.call("Emulation.setDeviceMetricsOverride", width=SCREEN[0], height=SCREEN[1],
                 deviceScaleFactor=1, mobile=False)
    browser.call("Page.enable")
    browser.call("Page.navigate", url=f"http://127.0.0.1:{live_plant.http_port}/")

    def wait_for(predicate, what, timeout=PAGE_TIMEOUT):
        deadline = time.monotonic() + timeout
        while True:
            units, plant = shown(browser)
            if predicate(units, plant):
                return units, plant
            if time.monotonic() > deadline:
                pytest.fail(f"the page did not show {what} within {timeout:g} s: {units} "
                            f"{plant}", pytrace=False)
            time.sleep(0.2)

    first, plant = wait_for(lambda u, p: set(keys) <= set(u)
                            and all(cycle_of(u[k]) for k in keys) and p["status"] == "live",
                            "every unit with a cycle")
    assert set(first) == set(keys)          # every unit of the default plant, nothing else
    # later: each unit shows a newer cycle, and its E_c is the one DDS carried for it
    later, plant = wait_for(lambda u, p: all(cycle_of(u[k]) > cycle_of(first[k]) for k in keys),
                            "a newer cycle of every unit")
    for key in keys:
        cycle = cycle_of(later[key])
        live_plant.wait(lambda key=key, cycle=cycle: any(r["cycle_index"] == cycle
                                                         for r in reports[key]), 10,
                        f"cycle {cycle} of {key} on DDS")
        row = next(r for r in reports[key] if r["cycle_index"] == cycle)
        assert later[key]["ec"] == f"{row['energy']:.2f}", (key, later[key], row["energy"])
        assert later[key]["er"] == f"{row['energy_ratio']:.3f}"
        assert len(later[key]["spark"].split()) >= 2        # the sparkline has points
        # the page decoded the report bit for bit (its own CDR reader, from the schema)
        decoded = json.loads(browser.evaluate(
            f"JSON.stringify(pneumoDashboard.units[{json.dumps(key)}].cycles)"))
        energies = {c["index"]: c["energy"] for c in decoded}
        assert energies[cycle] == row["energy"]
        assert all(energies[r["cycle_index"]] == r["energy"] for r in reports[key]
                   if r["cycle_index"] in energies)
    assert float(plant["plant"]) > 0.0                       # kWh since start
    png = base64.b64decode(browser.call("Page.captureScreenshot", format="png")["data"])
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", png[16:24]) == SCREEN
    (tmp_path / "dashboard.png").write_bytes(png)
    target = os.environ.get("PNEUMO_SAVE_FIGURES")
    if target:
        Path(target).mkdir(parents=True, exist_ok=True)
        (Path(target) / "dashboard.png").write_bytes(png)
