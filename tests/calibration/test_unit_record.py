"""Unit records: the format reads back what was written, and every bad record gives one line
naming the file, the row or column, and the rule (many generated members per kind)."""

import numpy as np
import pytest

from pneumo_twin.models.unit_record import (MIN_ROWS, MIN_ROWS_AFTER_SWITCH, read_unit_record,
                                            write_unit_record)
from pneumo_twin.records import RecordError

STROKE = 0.24
HEADER = ("time_s,valve_command,position_mm,chamber_pressure_alpha_bar_g,"
          "chamber_pressure_beta_bar_g,supply_pressure_bar_g")
COLUMNS = HEADER.split(",")


def _rows(n=60, switch=20):
    """A plausible record: rest, then a forward stroke (x in mm, pressures in bar(g))."""
    rows = []
    for k in range(n):
        forward = k >= switch
        x = min(240.0, max(0.0, (k - switch - 3) * 10.0)) if forward else 0.0
        rows.append([f"{k * 1e-3:.6f}", "1" if forward else "0", f"{x:.2f}",
                     "5.2" if forward else "0.0", "0.0" if forward else "5.2", "5.24"])
    return rows


def _text(rows, header=HEADER, comments=("# synthetic test record",)):
    return "\n".join([*comments, header, *(",".join(row) for row in rows)]) + "\n"


def _read(tmp_path, text, name="unit.csv", **kwargs):
    path = tmp_path / name
    path.write_text(text)
    return read_unit_record(path, stroke=STROKE, **kwargs)


def _error(tmp_path, text, **kwargs):
    with pytest.raises(RecordError) as info:
        _read(tmp_path, text, **kwargs)
    message = str(info.value)
    assert "\n" not in message and "unit.csv" in message
    return info.value


def test_written_record_reads_back_in_si_with_its_switches(tmp_path):
    t = np.arange(200) * 1e-3 + 5.0
    command = (t >= 5.0505).astype(float)
    x = np.clip((t - 5.06) * 1.0, 0.0, 0.24)
    p_alpha = np.where(command > 0, 6.0e5, 1.1e5)
    path = tmp_path / "w.csv"
    write_unit_record(path, time=t, valve_command=command, position=x,
                      chamber_pressure_alpha=p_alpha, chamber_pressure_beta=7.1e5 - p_alpha,
                      supply_pressure=np.full(t.size, 6.25e5), mass_flow=np.full(t.size, 1e-3),
                      comments=["test"], ambient_pressure=100000.0)
    record = read_unit_record(path, ambient_pressure=101325.0, stroke=STROKE)
    # gauge columns are referred to the record's own ambient_pressure_Pa line
    assert record.ambient_pressure == 100000.0
    assert np.allclose(record.chamber_pressure_alpha, p_alpha, atol=1.0)
    assert np.allclose(record.supply_pressure, 6.25e5, atol=1.0)
    assert np.allclose(record.position, x, atol=5e-6)   # 0.01 mm resolution of the file
    assert np.allclose(record.mass_flow, 1e-3)
    assert all(record.gauge.values())
    # the switch lies between the two samples around the edge: their middle
    assert record.switch_times == pytest.approx([5.0505])
    assert record.initial_command == 0.0 and record.sample_period == pytest.approx(1e-3)
    assert np.array_equal(record.valve_command, command)


def test_absolute_units_and_gauge_reference_to_the_plant(tmp_path):
    header = ("time_ms,valve_command,position_m,chamber_pressure_alpha_kPa,"
              "chamber_pressure_beta_bar_a,supply_pressure_kPa_g")
    rows = [[f"{k}", "24" if k >= 20 else "0", "0.0", "101.3", "6.3", "524"] for k in range(60)]
    record = _read(tmp_path, _text(rows, header), ambient_pressure=100000.0)
    assert record.time[1] == pytest.approx(1e-3)
    assert record.chamber_pressure_alpha[0] == pytest.approx(101300.0)
    assert record.chamber_pressure_beta[0] == pytest.approx(6.3e5)
    assert record.supply_pressure[0] == pytest.approx(524e3 + 100000.0)   # the plant's p_a
    assert record.gauge == {"chamber_pressure_alpha": False, "chamber_pressure_beta": False,
                            "supply_pressure": True}
    assert record.switch_commands.tolist() == [1.0]          # 0/24 V command


@pytest.mark.parametrize("missing", COLUMNS)
def test_every_missing_column_is_named(tmp_path, missing):
    keep = [i for i, name in enumerate(COLUMNS) if name != missing]
    rows = [[row[i] for i in keep] for row in _rows()]
    header = ",".join(COLUMNS[i] for i in keep)
    error = _error(tmp_path, _text(rows, header))
    assert "missing column" in error.problem and error.line == 2
    assert missing.split("_")[0] in error.problem


@pytest.mark.parametrize("index", range(3, 6))
@pytest.mark.parametrize("unit", ["psi", "", "mbar", "bar_gauge"])
def test_unknown_or_missing_pressure_unit_names_the_column(tmp_path, index, unit):
    names = list(COLUMNS)
    quantity = names[index].rsplit("_bar_g", 1)[0]
    names[index] = quantity + (f"_{unit}" if unit else "")
    text = _text(_rows(), ",".join(names))
    error = _error(tmp_path, text)
    assert error.column == names[index] and error.line == 2
    assert "unit" in error.problem


def test_position_without_a_unit_is_refused(tmp_path):
    error = _error(tmp_path, _text(_rows(), HEADER.replace("position_mm", "position")))
    assert error.column == "position" and "unit" in error.problem


@pytest.mark.parametrize("seed", range(8))
def test_time_going_back_names_its_row(tmp_path, seed):
    rng = np.random.default_rng(seed)
    rows = _rows()
    k = int(rng.integers(1, len(rows)))
    rows[k][0] = rows[k - 1][0] if seed % 2 else f"{float(rows[k - 1][0]) - 1e-4:.6f}"
    error = _error(tmp_path, _text(rows))
    assert (error.row, error.line, error.column) == (k + 1, k + 3, "time_s")
    assert "increasing" in error.problem


@pytest.mark.parametrize("bad", ["nan", "NaN", "", "inf", "-inf", "1,2x", "open"])
@pytest.mark.parametrize("column", range(6))
def test_a_cell_that_is_not_a_finite_number_names_row_and_column(tmp_path, bad, column):
    rows = _rows()
    k = 7 + 5 * column
    rows[k][column] = bad.replace(",", ";")
    error = _error(tmp_path, _text(rows))
    assert (error.row, error.column) == (k + 1, COLUMNS[column])
    assert "finite number" in error.problem


@pytest.mark.parametrize("n", [1, 5, MIN_ROWS - 1])
def test_too_short_a_record_is_refused(tmp_path, n):
    error = _error(tmp_path, _text(_rows(n, switch=0)))
    assert f"at least {MIN_ROWS}" in error.problem


@pytest.mark.parametrize("level", ["0", "1", "24", "0.5"])
def test_a_valve_that_never_switches_is_refused(tmp_path, level):
    rows = _rows()
    for row in rows:
        row[1] = level
    error = _error(tmp_path, _text(rows))
    assert error.column == "valve_command" and "never switches" in error.problem


@pytest.mark.parametrize("switch", [55, 58, 59])
def test_a_switch_too_late_to_compare_is_refused(tmp_path, switch):
    error = _error(tmp_path, _text(_rows(60, switch=switch)))
    assert error.column == "valve_command"
    assert f"at least {MIN_ROWS_AFTER_SWITCH}" in error.problem


@pytest.mark.parametrize("value,row", [("240000", 40), ("-20", 3), ("260", 50)])
def test_a_position_outside_the_stroke_names_its_row(tmp_path, value, row):
    rows = _rows()
    rows[row][2] = value
    error = _error(tmp_path, _text(rows))
    assert (error.row, error.column) == (row + 1, "position_mm")
    assert "stroke" in error.problem


def test_gauge_values_written_as_absolute_are_caught(tmp_path):
    rows = _rows()
    header = HEADER.replace("_bar_g", "_bar")     # 0.0 bar "absolute" at rest: impossible
    error = _error(tmp_path, _text(rows, header))
    assert error.column == "chamber_pressure_alpha_bar" and "absolute pressure" in error.problem
    for row in rows:                              # positive everywhere, yet p_s below p_a
        row[3], row[4], row[5] = "0.5", "0.5", "0.9"
    error = _error(tmp_path, _text(rows, header))
    assert error.column == "supply_pressure_bar" and "_g" in error.problem


def test_a_gap_of_many_periods_names_its_row(tmp_path):
    rows = _rows()
    for row in rows[40:]:
        row[0] = f"{float(row[0]) + 1.0:.6f}"
    error = _error(tmp_path, _text(rows))
    assert (error.row, error.column) == (41, "time_s") and "gap" in error.problem


@pytest.mark.parametrize("cells", [5, 7])
def test_a_row_with_the_wrong_number_of_cells_names_its_line(tmp_path, cells):
    rows = _rows()
    rows[12] = (rows[12] + ["1"])[:cells]
    error = _error(tmp_path, _text(rows))
    assert (error.row, error.line) == (13, 15) and "cells" in error.problem


def test_a_missing_file_is_one_line(tmp_path):
    with pytest.raises(RecordError) as info:
        read_unit_record(tmp_path / "none.csv")
    assert "cannot read" in str(info.value) and "\n" not in str(info.value)
