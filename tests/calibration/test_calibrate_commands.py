"""``pneumo-twin validate`` and ``calibrate`` end to end on short synthetic records."""

import dataclasses
import datetime
import json

import pytest

from unit_record_cases import make_record
from pneumo_twin.cli import main
from pneumo_twin.config import default_config_path, load_plant, unit_by_name
from pneumo_twin.models.calibration import FITTABLE, unit_value, with_unit_value
from pneumo_twin.models.record_replay import modelling_errors, replay_record

ORIFICE_BETA = FITTABLE["orifice_beta"][0]


@pytest.fixture(scope="module")
def short_record(plant_unit, tmp_path_factory):
    """A 0.8 s record of unit_a with throttle beta's orifice 10 % more open than resolved."""
    plant, machine, unit = plant_unit
    truth = with_unit_value(unit, ORIFICE_BETA, 1.1 * unit_value(unit, ORIFICE_BETA))
    path = tmp_path_factory.mktemp("cmd") / "short.csv"
    record, _ = make_record(path, truth, plant.ambient, switches=(0.05, 0.45), duration=0.8)
    return path, record, truth


def test_validate_prints_and_writes_table_1_per_heat_model(plant_unit, short_record, tmp_path,
                                                           capsys):
    plant, machine, unit = plant_unit
    path, record, _ = short_record
    assert main(["validate", "--unit", "machine_1/unit_a", str(path), "--output",
                 str(tmp_path), "--no-plot"]) == 0
    out = capsys.readouterr().out
    assert "Table 1" in out and "isothermal" in out and "adiabatic" in out
    assert "timing:" in out
    document = json.loads((tmp_path / "validation.json").read_text())
    direct = modelling_errors(record, replay_record(unit, record, plant.ambient,
                                                    heat="adiabatic"), unit.stroke)
    assert document["table_1"]["adiabatic"] == pytest.approx(direct.as_dict())


@pytest.mark.slow
def test_validate_writes_the_overlay_plot(short_record, tmp_path):
    path, _, _ = short_record
    assert main(["validate", "--unit", "unit_a", str(path), "--heat", "adiabatic",
                 "--output", str(tmp_path)]) == 0
    assert (tmp_path / "overlay.png").stat().st_size > 10_000


@pytest.mark.parametrize("arguments,expected", [
    (["--unit", "unit_z"], "no actuation unit named 'unit_z'"),
    (["--unit", "machine_9/unit_a"], "no machine named 'machine_9'"),
    (["--unit", "unit_a", "--heat", "polytropic"], "isothermal, adiabatic or convective:H"),
])
def test_validate_bad_arguments_are_one_line(short_record, tmp_path, capsys, arguments,
                                            expected):
    path, _, _ = short_record
    with pytest.raises(SystemExit) as info:
        main(["validate", *arguments, str(path), "--output", str(tmp_path), "--no-plot"])
    assert info.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0]


def test_validate_bad_record_is_one_line_naming_file_row_and_rule(tmp_path, capsys):
    text = ("time_s,valve_command,position_mm,chamber_pressure_alpha_bar_g,"
            "chamber_pressure_beta_bar_g,supply_pressure_bar_g\n"
            + "".join(f"{k * 1e-3},{int(k > 10)},0,0,5.2,{'nan' if k == 17 else 5.24}\n"
                      for k in range(40)))
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(SystemExit):
        main(["validate", "--unit", "unit_a", str(path), "--output", str(tmp_path)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    assert "bad.csv, line 19 (data row 18), column 'supply_pressure_bar_g'" in lines[0]
    assert "not a finite number" in lines[0]


def test_calibrate_writes_a_commented_plant_copy_that_loads(plant_unit, short_record, tmp_path,
                                                            capsys):
    plant, machine, unit = plant_unit
    path, _, truth = short_record
    assert main(["calibrate", "--unit", "unit_a", str(path), "--fit", "orifice_beta",
                 "--workers", "1", "--output", str(tmp_path), "--no-plot"]) == 0
    out = capsys.readouterr().out
    assert "orifice_beta" in out and "timing: fit" in out
    document = json.loads((tmp_path / "calibration.json").read_text())
    fitted = document["parameters"][0]
    assert fitted["value"] == pytest.approx(unit_value(truth, ORIFICE_BETA), rel=0.01)
    assert abs(fitted["value"] - unit_value(truth, ORIFICE_BETA)) <= 3 * fitted["sigma"]
    copy_path = tmp_path / "plant.yaml"
    text = copy_path.read_text()
    assert f"calibrated {datetime.date.today().isoformat()} on short.csv" in text
    copy = load_plant(copy_path)
    _, calibrated = unit_by_name(copy, "unit_a")
    # the fitted conductance replaces the velocity target that set it
    assert calibrated.work_cycle.forward_velocity_target is None
    assert unit_value(calibrated, ORIFICE_BETA) == pytest.approx(fitted["value"], rel=1e-5)
    # nothing else changed: the copy's unit_a is the resolved original with the fitted value
    original = with_unit_value(unit, ORIFICE_BETA, unit_value(calibrated, ORIFICE_BETA))
    assert calibrated == dataclasses.replace(original, work_cycle=calibrated.work_cycle)
    assert copy.compressor == load_plant(default_config_path()).compressor


def test_calibrate_unknown_parameter_is_one_line(short_record, tmp_path, capsys):
    path, _, _ = short_record
    with pytest.raises(SystemExit):
        main(["calibrate", "--unit", "unit_a", str(path), "--fit", "friction", "--workers",
              "1", "--output", str(tmp_path)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "fit = 'friction': must be one of coulomb_friction" in lines[0]


def test_model_layer_imports_no_ros_and_help_stays_light():
    import subprocess
    import sys

    code = ("import sys; sys.modules['rclpy'] = None; sys.modules['pneumo_msgs'] = None\n"
            "import pneumo_twin.models.unit_record, pneumo_twin.models.record_replay\n"
            "import pneumo_twin.models.calibration\n"
            "import pneumo_twin.commands.validate, pneumo_twin.commands.calibrate\n"
            "from pneumo_twin.cli import build_parser\n"
            "build_parser()\n")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True).returncode == 0
    # building the parser (pneumo-twin --help) loads neither scipy nor numba nor matplotlib
    check = ("import sys\nfrom pneumo_twin.cli import build_parser\nbuild_parser()\n"
             "heavy = [m for m in ('scipy', 'numba', 'matplotlib') if m in sys.modules]\n"
             "assert not heavy, heavy\n")
    result = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
