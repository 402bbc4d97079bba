"""``pneumo-twin sweep``: the CSV columns, the output files, the figures, the timing line."""

import argparse
import csv
import io
import json

import pytest

from pneumo_twin.commands import sweep

COLUMNS = ["case", "set", "i", "j", "k", "end_stop_pct", "v_p_m_s", "dwell_s", "air_mass_kg",
           "E_c_J", "E_ss_J", "E_r", "tau_pbeta_s", "t_r"]


def _run(argv, capsys):
    parser = argparse.ArgumentParser()
    sweep.add_arguments(parser)
    code = sweep.run(parser.parse_args(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_csv_has_exactly_the_required_columns(tmp_path, capsys):
    code, out, err = _run(["--case", "A", "--set", "1", "--format", "csv", "--no-figures",
                           "--workers", "1", "--output", str(tmp_path / "out"),
                           "--cache-dir", str(tmp_path / "cache")], capsys)
    assert code == 0
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0] == COLUMNS
    assert len(rows) == 10 and all(len(row) == len(COLUMNS) for row in rows)
    assert [row[:5] for row in rows[1:4]] == [["A", "1", "1", "3", "1"], ["A", "1", "1", "3", "2"],
                                             ["A", "1", "1", "3", "3"]]
    with open(tmp_path / "out" / "sweep.csv", newline="") as handle:
        assert next(csv.reader(handle)) == COLUMNS
    document = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert document["columns"] == COLUMNS and len(document["rows"]) == 9
    assert {"v_p_simulated_m_s", "paper_E_c_J", "E_c_error_pct"} <= set(document["rows"][0])
    tables = (tmp_path / "out" / "tables.md").read_text()
    assert "Table 2" in tables and "Table 3" in tables
    assert "simulations/s/core" in err and "wall clock" in err
    assert "sweep: 9 work cycles, 9 distinct: 9 simulated, 0 from the cache" in err


@pytest.mark.slow
def test_table_format_and_figures(tmp_path, capsys):
    code, out, err = _run(["--case", "A", "--set", "2", "--workers", "1",
                           "--output", str(tmp_path / "out"),
                           "--cache-dir", str(tmp_path / "cache")], capsys)
    assert code == 0
    assert "Case A, set 2" in out and "(paper Tables 4/5)" in out
    assert "469.94" in out  # the paper's A_331 beside the model
    figures = sorted(p.name for p in (tmp_path / "out" / "figures").glob("*.png"))
    assert figures == ["cycle_A_set2.png", "energy_ratio_A.png", "heat_exchange.png"]
    for name in figures:
        assert (tmp_path / "out" / "figures" / name).stat().st_size > 10_000


def test_bad_config_is_one_line(tmp_path, capsys):
    bad = tmp_path / "plant.yaml"
    bad.write_text("plant: {}\n")
    with pytest.raises(SystemExit) as exit_info:
        _run([str(bad), "--format", "csv"], capsys)
    assert exit_info.value.code == 2
