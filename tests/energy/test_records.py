"""CSV records: accepted columns and units, and one RecordError per kind of bad record."""

import numpy as np
import pytest

from pneumo_twin.records import (RecordError, read_flow_record, read_record,
                                 read_tank_filling_record, write_record)

GOOD = """# synthetic: test record
# tank_volume_m3: 0.7
time_s,tank_pressure_Pa,electric_power_W,note
0,2.0e5,2400,a
1,2.1e5,2410,b

2,2.2e5,2420,c
# a comment between rows
3,2.3e5,2430,d
"""


def _write(tmp_path, text, name="record.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(tmp_path, text, **kwargs):
    with pytest.raises(RecordError) as info:
        read_tank_filling_record(_write(tmp_path, text), **kwargs)
    return info.value


def test_good_record_skips_comments_and_blank_lines_and_keeps_metadata(tmp_path):
    record = read_tank_filling_record(_write(tmp_path, GOOD), min_rows=4)
    assert len(record) == 4
    assert np.array_equal(record["time"], [0, 1, 2, 3])
    assert np.array_equal(record.lines, [4, 5, 7, 9])
    assert record.metadata_float("tank_volume_m3") == 0.7
    assert record.names == {"time": "time_s", "tank_pressure": "tank_pressure_Pa",
                            "electric_power": "electric_power_W"}
    assert "note" not in record.columns


def test_units_are_converted_to_si(tmp_path):
    text = "time_ms,tank_pressure_bar_g,electric_power_kW\n0,1,2.4\n500,2,2.5\n1000,3,2.6\n"
    record = read_tank_filling_record(_write(tmp_path, text), min_rows=3)
    assert np.allclose(record["time"], [0, 0.5, 1.0])
    assert np.allclose(record["tank_pressure"], [201325.0, 301325.0, 401325.0])
    assert np.allclose(record["electric_power"], [2400, 2500, 2600])
    text = "time_s,tank_pressure_MPa,electric_power_W\n0,0.2,1\n1,0.3,1\n"
    assert np.allclose(read_tank_filling_record(_write(tmp_path, text), min_rows=2)
                       ["tank_pressure"], [2e5, 3e5])


def test_time_not_increasing_names_line_row_and_column(tmp_path):
    text = GOOD.replace("2,2.2e5,2420,c", "0.5,2.2e5,2420,c")
    error = _error(tmp_path, text, min_rows=2)
    assert (error.line, error.row, error.column) == (7, 3, "time_s")
    assert "record.csv, line 7 (data row 3), column 'time_s'" in str(error)
    assert "increasing" in str(error)
    error = _error(tmp_path, GOOD.replace("3,2.3e5", "2,2.3e5"), min_rows=2)
    assert (error.line, error.row, error.column) == (9, 4, "time_s")


def test_missing_column_names_the_header_and_what_is_needed(tmp_path):
    text = GOOD.replace("electric_power_W", "power")
    error = _error(tmp_path, text, min_rows=2)
    assert error.line == 3 and error.row is None
    assert "missing column" in str(error) and "electric_power_W" in str(error)
    assert "line 3 (header)" in str(error)


def test_negative_absolute_pressure_is_refused(tmp_path):
    error = _error(tmp_path, GOOD.replace("2.1e5", "-2.1e5"), min_rows=2)
    assert (error.line, error.row, error.column) == (5, 2, "tank_pressure_Pa")
    assert "absolute pressure must be > 0 Pa" in str(error)
    # A gauge reading below -1 atm is also a negative absolute pressure.
    text = "time_s,tank_pressure_bar_g,electric_power_W\n0,1,1\n1,-1.5,1\n"
    error = _error(tmp_path, text, min_rows=2)
    assert (error.row, error.column) == (2, "tank_pressure_bar_g")


def test_negative_power_is_refused(tmp_path):
    error = _error(tmp_path, GOOD.replace("2420", "-1"), min_rows=2)
    assert (error.row, error.column) == (3, "electric_power_W")


@pytest.mark.parametrize("cell", ["abc", "", "nan", "inf", "1,2"])
def test_non_numeric_cell_names_its_row_and_column(tmp_path, cell):
    error = _error(tmp_path, GOOD.replace("2410", cell), min_rows=2)
    assert error.line == 5 and error.row == 2
    if cell == "1,2":
        assert "5 cells, the header has 4 columns" in str(error)
    else:
        assert error.column == "electric_power_W"
        assert "not a finite number" in str(error)


def test_short_row_names_the_first_missing_column(tmp_path):
    error = _error(tmp_path, GOOD.replace("1,2.1e5,2410,b", "1,2.1e5"), min_rows=2)
    assert (error.line, error.row, error.column) == (5, 2, "electric_power_W")


def test_too_few_samples_says_how_many_are_needed(tmp_path):
    error = _error(tmp_path, GOOD, min_rows=10)
    assert "only 4 data rows; need at least 10" in str(error)
    assert (error.line, error.row, error.column) == (9, 4, "time_s")


def test_unknown_unit_and_duplicate_quantity_are_refused(tmp_path):
    error = _error(tmp_path, GOOD.replace("tank_pressure_Pa", "tank_pressure_psi"), min_rows=2)
    assert error.column == "tank_pressure_psi" and "tank_pressure_bar_g" in str(error)
    error = _error(tmp_path, GOOD.replace("note", "tank_pressure_bar"), min_rows=2)
    assert error.column == "tank_pressure_bar" and "twice" in str(error)


def test_unreadable_or_empty_file(tmp_path):
    with pytest.raises(RecordError, match="cannot read"):
        read_record(tmp_path / "missing.csv")
    error = _error(tmp_path, "# only comments\n\n")
    assert "no header" in str(error)
    bad = tmp_path / "binary.csv"
    bad.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(RecordError, match="UTF-8"):
        read_record(bad)


def test_flow_record_needs_a_flow_and_a_cycle_signal(tmp_path):
    with pytest.raises(RecordError, match="mass_flow_kg_per_s.*cumulative_mass_kg"):
        read_flow_record(_write(tmp_path, "time_s,valve_command\n0,0\n1,1\n2,0\n"))
    with pytest.raises(RecordError, match="valve_command or cycle_marker"):
        read_flow_record(_write(tmp_path, "time_s,mass_flow_kg_per_s\n0,0\n1,1\n2,0\n"))
    record = read_flow_record(_write(tmp_path, "time_s,cumulative_mass_g,cycle_marker\n"
                                               "0,0,0\n1,1,1\n2,2,1\n"))
    assert np.allclose(record["cumulative_mass"], [0, 1e-3, 2e-3])


def test_write_record_round_trips(tmp_path):
    path = tmp_path / "out.csv"
    write_record(path, {"time_s": [0.0, 1.0, 2.0], "mass_flow_g_per_s": [1.0, 2.0, 3.0],
                        "valve_command": [0, 1, 0]}, comments=["made here", "k: v"])
    record = read_flow_record(path)
    assert record.comments == ["made here", "k: v"] and record.metadata["k"] == "v"
    assert np.allclose(record["mass_flow"], [1e-3, 2e-3, 3e-3])
