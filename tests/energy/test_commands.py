"""``pneumo-twin pspec`` and ``pneumo-twin measure``: output formats, one-line errors."""

import argparse
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from pneumo_twin.commands import measure, pspec
from pneumo_twin.physics.compressor import SyntheticCompressor, inlet_density
from pneumo_twin.records import write_record

REPO = Path(__file__).resolve().parents[2]
RECORD = REPO / "records" / "tank_filling_synthetic.csv"
PLANT = REPO / "config" / "plant.yaml"


def _run(module, argv):
    parser = argparse.ArgumentParser(prog=f"pneumo-twin {module.__name__.rsplit('.', 1)[-1]}")
    module.add_arguments(parser)
    return module.run(parser.parse_args([str(a) for a in argv]))


def _fails(module, argv, capsys):
    with pytest.raises(SystemExit) as info:
        _run(module, argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("pneumo-twin: error: ") for line in lines)
    assert "Traceback" not in err
    return err


def _flow_record(path, masses=(1.2e-3, 1.3e-3, 1.25e-3), period=1.0):
    t = np.arange(0.0, period * (len(masses) + 1) + 0.2, 1e-3)
    flow = np.zeros_like(t)
    command = np.zeros_like(t)
    for k, mass in enumerate(masses + (1e-3,)):
        t0 = 0.1 + k * period
        inside = (t >= t0) & (t < t0 + 0.2)
        flow[inside] = mass / 0.2 * 2 * np.sin(np.pi * (t[inside] - t0) / 0.2) ** 2
        command[(t >= t0) & (t < t0 + 0.5 * period)] = 1.0
    write_record(path, {"time_s": t, "mass_flow_kg_per_s": flow, "valve_command": command},
                 formats={"time_s": ".4f"})
    return path


@pytest.mark.slow
def test_pspec_table_and_plot(tmp_path, capsys):
    png = tmp_path / "pspec.png"
    assert _run(pspec, [RECORD, "--plot", png]) == 0
    out = capsys.readouterr().out
    assert "fit residual" in out and "P_spec [kJ/m^3]" in out and "e_m [kJ/kg]" in out
    assert "tank 0.7 m^3 (record)" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_pspec_json_matches_the_generating_model(capsys):
    assert _run(pspec, [RECORD, "--format", "json", "--at", 5e5, "--at", 8e5]) == 0
    result = json.loads(capsys.readouterr().out)
    model = SyntheticCompressor()
    for row in result["curve"]:
        p = row["delivery_pressure_Pa"]
        assert row["specific_power_J_per_m3"] == pytest.approx(model.specific_power(p), rel=0.01)
        assert row["specific_energy_J_per_kg"] == pytest.approx(
            row["specific_power_J_per_m3"] / inlet_density(101325.0, 293.15))
    assert 0 < result["fit_residual_rms"] < 0.05


def test_pspec_csv_has_one_row_per_point(capsys):
    assert _run(pspec, [RECORD, "--format", "csv", "--points", 5]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("delivery_pressure_Pa,") and len(lines) == 6


def test_pspec_refuses_extrapolation_in_one_line(capsys):
    err = _fails(pspec, [RECORD, "--at", 1.3e6], capsys)
    assert "delivery_pressure = 1300000.0" in err and "not extrapolated" in err


def test_pspec_reports_bad_records_and_options_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,tank_pressure_Pa,electric_power_W\n" +
                   "".join(f"{i},{2e5 + 1e3 * i},{3e3}\n" for i in range(20)).replace(
                       "5,205000.0", "5,oops"))
    err = _fails(pspec, [bad, "--tank-volume", 0.7], capsys)
    assert "line 7 (data row 6), column 'tank_pressure_Pa'" in err
    err = _fails(pspec, [RECORD, "--window", 600], capsys)
    assert "window" in err
    no_volume = tmp_path / "no_volume.csv"
    no_volume.write_text("\n".join(line for line in RECORD.read_text().splitlines()
                                   if "tank_volume_m3" not in line))
    err = _fails(pspec, [no_volume], capsys)
    assert "--tank-volume" in err
    _fails(pspec, [tmp_path / "missing.csv"], capsys)


def test_measure_with_specific_energy(tmp_path, capsys):
    record = _flow_record(tmp_path / "flow.csv")
    assert _run(measure, [record, "--specific-energy", 4e5, "--format", "json"]) == 0
    result = json.loads(capsys.readouterr().out)
    masses = [row["air_mass_g"] for row in result["per_cycle"]]
    assert masses == pytest.approx([1.2, 1.3, 1.25], rel=1e-3)
    for row in result["per_cycle"]:
        assert row["cycle_energy_J"] == pytest.approx(4e5 * row["air_mass_g"] * 1e-3)
    projection = result["projection"]
    assert projection["cycles_per_hour"] == pytest.approx(3600.0, rel=1e-3)
    assert projection["energy_per_year_kWh"] == pytest.approx(
        projection["energy_per_hour_kWh"] * 4000.0)


def test_measure_with_the_default_plant_uses_its_tank_filling_record(tmp_path, capsys):
    record = _flow_record(tmp_path / "flow.csv")
    assert _run(measure, [record]) == 0
    out = capsys.readouterr().out
    printed = float(out.split("e_m = ")[1].split()[0]) * 1e3
    assert printed == pytest.approx(SyntheticCompressor().specific_energy(8.0e5), rel=0.01)
    assert "kWh/year" in out


def test_measure_with_a_tank_filling_compressor(tmp_path, capsys):
    plant = yaml.safe_load(PLANT.read_text())
    (tmp_path / "tank.csv").write_text(RECORD.read_text())  # relative to the config file
    plant["plant"]["compressor"]["specific_power"] = {
        "mode": "tank_filling", "record": "tank.csv", "tank_volume": 0.7}
    plant["plant"]["tariff"] = {"price_per_kWh": 0.25, "currency": "EUR"}
    config = tmp_path / "plant.yaml"
    config.write_text(yaml.safe_dump(plant))
    record = _flow_record(tmp_path / "flow.csv")
    assert _run(measure, [record, config, "--format", "json"]) == 0
    result = json.loads(capsys.readouterr().out)
    expected = SyntheticCompressor().specific_energy(plant["plant"]["distribution_pressure"])
    assert result["specific_energy_J_per_kg"] == pytest.approx(expected, rel=0.01)
    assert result["projection"]["cost_per_year"] == pytest.approx(
        0.25 * result["projection"]["energy_per_year_kWh"])
    # A distribution pressure outside the measured range is refused, naming both.
    plant["plant"]["distribution_pressure"] = 1.3e6
    config.write_text(yaml.safe_dump(plant))
    err = _fails(measure, [record, config], capsys)
    assert "plant.compressor.specific_power" in err and "1300000.0" in err


def test_measure_errors_are_one_line(tmp_path, capsys):
    record = _flow_record(tmp_path / "flow.csv")
    _fails(measure, [record, PLANT, "--specific-energy", 4e5], capsys)
    _fails(measure, [record, "--specific-energy", -1], capsys)
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,mass_flow_kg_per_s,valve_command\n0,0,0\n2,1,1\n1,0,0\n")
    err = _fails(measure, [bad, "--specific-energy", 4e5], capsys)
    assert "line 4 (data row 3), column 'time_s'" in err


@pytest.mark.slow
def test_physics_and_models_import_without_ros_or_numba():
    code = ("import sys; sys.modules['rclpy'] = None; sys.modules['pneumo_msgs'] = None; "
            "import pneumo_twin.physics.compressor, pneumo_twin.physics.energy, "
            "pneumo_twin.models.measured, pneumo_twin.records, pneumo_twin.commands.pspec, "
            "pneumo_twin.commands.measure; "
            "assert 'numba' not in sys.modules, 'the CLI parser would import numba'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO,
                   env={"PYTHONPATH": str(REPO / "pneumo_twin"), "PATH": "/usr/bin:/bin"})


def test_subcommand_lines_work_through_the_cli(monkeypatch, tmp_path, capsys):
    from pneumo_twin import cli
    # The lines to add to pneumo_twin.cli.SUBCOMMANDS, checked through cli.main.
    lines = [
        cli.command("pspec", "compressor specific power P_spec(p) from a tank-filling record"),
        cli.command("measure", "air mass and energy per cycle from a measured flow record"),
    ]
    registered = {command.name for command in cli.SUBCOMMANDS}
    monkeypatch.setattr(cli, "SUBCOMMANDS", cli.SUBCOMMANDS + [
        line for line in lines if line.name not in registered])
    assert cli.main(["pspec", str(RECORD), "--format", "csv", "--points", "3"]) == 0
    assert len(capsys.readouterr().out.strip().splitlines()) == 4
    record = _flow_record(tmp_path / "flow.csv")
    assert cli.main(["measure", str(record), "--specific-energy", "4e5"]) == 0
    with pytest.raises(SystemExit) as info:
        cli.main(["pspec", str(RECORD), "--at", "2e6"])
    assert info.value.code == 2


def test_a_closed_output_pipe_ends_the_command_quietly():
    read_end, write_end = os.pipe()
    os.close(read_end)          # as `pneumo-twin pspec RECORD | head -0`
    try:
        result = subprocess.run([sys.executable, "-m", "pneumo_twin.cli", "pspec", str(RECORD)],
                                stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write_end)
    assert "Traceback" not in result.stderr and result.stderr == ""
    assert result.returncode == 128 + signal.SIGPIPE
