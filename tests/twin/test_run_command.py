"""``pneumo-twin run`` (the main job, one process per machine): live table, report.json, plots
and the bag (recording is on by default)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(120)]


def test_run_prints_the_table_and_writes_the_report(tmp_path, ros_env):
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "pneumo_twin.commands.run", "--cycles", "1",
                             "--out", str(out)], env=ros_env, capture_output=True,
                            text=True, timeout=100, stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr
    assert f"bag: {(out / 'bag').resolve()}: " in result.stderr
    assert "every message the nodes published" in result.stderr, result.stderr
    rows = [line.split() for line in result.stdout.splitlines()]
    for unit in ("unit_a", "unit_b", "unit_c"):
        assert any(row[:2] == [f"machine_1/{unit}", "1"] for row in rows), result.stdout
    data = json.loads((out / "report.json").read_text())
    assert data["layout"] == "composed" and data["mode"] == "processes"
    assert data["stopped_by"] == "cycles"
    for unit, entry in data["units"].items():
        cycle = entry["cycles"][0]
        assert cycle["air_mass"] > 1e-3 and cycle["energy"] > 100.0, (unit, cycle)
        assert cycle["energy"] == pytest.approx(cycle["specific_energy"] * cycle["air_mass"])
    assert data["compressor"]["cumulative_mass"] > 0
    for name in ("energy_per_cycle.png", "supply_pressure.png"):
        assert name in data["plots"]
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob("*.tmp"))
    bag = data["bag"]
    assert bag["path"] == str((out / "bag").resolve()) and bag["closed"], bag
    assert (out / "bag" / "metadata.yaml").is_file() and list((out / "bag").glob("*.mcap"))
    assert bag["message_counts"] == bag["published_counts"] and bag["not_recorded"] == {}
    assert bag["message_counts"]["/machine_1/unit_a/cycle_report"] == 1
