"""Helpers of the plant-twin tests: run a plant in this process, read its diagnostics."""
from __future__ import annotations

import time

import pytest

# Time allowed for DDS discovery and the nodes' start (imports, target resolution).
START_TIMEOUT = 30.0


def diag_values(monitor, name):
    """Last ``{key: value}`` of the diagnostics status ``name`` (strings)."""
    entry = monitor.diagnostics.get(name)
    return dict(entry["values"]) if entry else {}


def spin_until(runner, predicate, timeout, what):
    """Spin the runner until ``predicate()``; fail the test after ``timeout`` s, or when a
    node process exits (except those in ``runner.expected_exits``)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}", pytrace=False)
        runner.executor.spin_once(timeout_sec=0.05)
        for spec, child in runner.children:
            code = child.poll()
            if code is not None and spec.name not in getattr(runner, "expected_exits", ()):
                log = (runner.log_dir / f"{spec.name}.log").read_text(errors="replace")
                pytest.fail(f"node {spec.name} exited with {code}:\n{log[-2000:]}",
                            pytrace=False)


def actuator_status(machine, unit):
    return f"pneumo_twin/{machine}/{unit}/actuator"


DISCOVERY_TIMEOUT = 10.0   # [s] for endpoints to match once the nodes are built


def wait_ready(runner, timeout=START_TIMEOUT):
    """Wait until every child process printed READY (node built); fail after ``timeout``."""
    def ready():
        for spec, _child in runner.children:
            try:
                text = (runner.log_dir / f"{spec.name}.log").read_text(errors="replace")
            except OSError:
                return False
            if "READY" not in text.split():
                return False
        return True
    spin_until(runner, ready, timeout, "every node process to print READY")


def wait_for_match(predicate, spin, timeout=DISCOVERY_TIMEOUT, what="a matching endpoint"):
    """Spin until ``predicate()`` (e.g. a publisher count > 0); fail within ``timeout``."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"no {what} within {timeout:.0f} s", pytrace=False)
        spin()


def start_plant(tmp_path, *, cycles=None, settings=(), processes=True, supply_model=None,
                layout="nodes", config=None, record_dir=None):
    """A started ``PlantRunner`` of the default plant (or ``config``) whose actuators all
    publish state; ``layout`` ``nodes`` (one node per unit) or ``composed``."""
    from pneumo_twin.config import default_config_path, load_plant
    from pneumo_twin.plant.runner import PlantRunner

    path = config or default_config_path()
    plant = load_plant(path)
    runner = PlantRunner(plant, str(path), processes=processes, cycles=cycles,
                         settings=list(settings), print_table=False,
                         supply_model=supply_model, log_dir=tmp_path, layout=layout,
                         record_dir=record_dir)
    runner.start()
    try:
        if processes:
            wait_ready(runner)
        spin_until(runner, lambda: len(runner.monitor.states_seen) == len(plant.units()),
                   DISCOVERY_TIMEOUT, "the state of every actuator")
    except BaseException:
        runner.stop()
        raise
    return plant, runner
