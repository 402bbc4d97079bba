"""The MacCormack-lines study (studies/unit_lines_study.py): the grid study converges (E_c
settles and the line-end pressure history's difference to the finest grid falls as the cells
shrink), and the command refuses a bad case in one line."""

import pytest

from pneumo_twin.config import default_config_path, load_plant
from pneumo_twin.studies import unit_lines_study


@pytest.mark.slow
def test_the_grid_study_converges_on_coarse_grids(tmp_path):
    plant = load_plant(default_config_path())
    study = unit_lines_study.grid_study(plant, cases=("A_331",), spacings=(0.08, 0.04, 0.02),
                                        cache_dir=tmp_path, min_cycles=2, max_cycles=2)
    rows = study["rows"]
    assert [row["grid_spacing_m"] for row in rows] == [0.08, 0.04, 0.02]
    assert abs(rows[0]["E_c_error_pct"]) < 0.1 and abs(rows[1]["E_c_error_pct"]) < 0.1
    assert rows[0]["p_line_alpha_rms_diff_Pa"] > rows[1]["p_line_alpha_rms_diff_Pa"] > 0.0
    assert rows[0]["p_calpha_rms_diff_Pa"] > rows[1]["p_calpha_rms_diff_Pa"] > 0.0
    assert all(abs(row["balance_error_kg"]) < 1e-15 for row in rows)
    again = unit_lines_study.grid_study(plant, cases=("A_331",), spacings=(0.08, 0.04, 0.02),
                                        cache_dir=tmp_path, min_cycles=2, max_cycles=2)  # cached
    assert [row["E_c_J"] for row in again["rows"]] == [row["E_c_J"] for row in rows]


def test_a_bad_case_is_refused_in_one_line(capsys):
    with pytest.raises(SystemExit) as stop:
        unit_lines_study.main(["--cases", "A_9x9", "--output", "unused"])
    assert stop.value.code != 0
    message = capsys.readouterr().err.strip()
    assert len(message.splitlines()) == 1 and "A_9x9" in message
