"""The headline figures of docs/results.md and docs/calibration.md are what the code computes.

Each number is parsed from the document and compared with the same quantity recomputed from
the paper sweep (the session's ``full_sweep``, shared with the other study tests), at the
precision the document prints it: a recalibration or a model change that moves a published
figure fails here until the document is regenerated (``pneumo-twin sweep``,
``python scripts/calibrate_case_a.py --check``).
"""

import re
from pathlib import Path

import pytest

from pneumo_twin.studies.paper_sweep import largest_overestimation, threshold_time_ratio

DOCS = Path(__file__).resolve().parents[2] / "docs"


@pytest.fixture(scope="module")
def results_md():
    return (DOCS / "results.md").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def calibration_md():
    return (DOCS / "calibration.md").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def rows_by_label(full_sweep):
    return {row["label"]: row for row in full_sweep.rows}


def _printed(value, text):
    """``value`` rounds to the decimal ``text`` (to the digits printed)."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(value - float(text)) <= 0.5 * 10.0 ** -decimals + 1e-9


def _table_row(document, title):
    line = next(line for line in document.splitlines() if line.startswith(f"| {title}"))
    return [cell.strip() for cell in line.strip("|").split("|")][1:]


def test_every_energy_quoted_for_a_cycle_in_results_is_the_computed_one(results_md,
                                                                        rows_by_label):
    # "A_231 494.68 J", "A_311 397.18 < A_321 ...": a cycle label followed by its E_c.
    quoted = re.findall(r"\b([ABC]_\d{3}) (\d{3}\.\d{2})\b(?! ->)", results_md)
    assert len(quoted) >= 12
    for label, text in quoted:
        assert _printed(rows_by_label[label]["E_c_J"], text), (label, text)
    # "A_311 -> A_313: 397.18 -> 446.46 -> 475.96 J": a row of cycles k = 1, 2, 3.
    chains = re.findall(r"\b([ABC]_\d\d)1 -> [ABC]_\d{3}:?\s+([\d.]+) -> ([\d.]+)(?: -> ([\d.]+))?",
                        results_md)
    assert len(chains) >= 4
    assert chains
    for prefix, *values in chains:
        labels = [f"{prefix}1", f"{prefix}2", f"{prefix}3"] if values[2] else [f"{prefix}1",
                                                                            f"{prefix}3"]
        for label, text in zip(labels, [v for v in values if v]):
            assert _printed(rows_by_label[label]["E_c_J"], text), (label, text)


def test_the_findings_table_of_results(results_md, full_sweep):
    overestimation = _table_row(results_md, "largest overestimation")
    threshold = _table_row(results_md, "E_r = 1 within 0.5 %")
    for column, case in enumerate("ABC"):
        rows = [row for row in full_sweep.rows if row["case"] == case]
        best, percent = largest_overestimation(rows)
        value, label, t_r = re.fullmatch(r"([\d.]+) % \(([ABC]_\d{3}), t_r = ([\d.]+)\)",
                                         overestimation[column]).groups()
        assert _printed(percent, value) and label == best["label"], (case, overestimation)
        assert _printed(best["t_r"], t_r)
        below, above = threshold_time_ratio(rows)
        # "2.05 (next lower t_r of the sets: 1.47, E_r = 0.979)" or "2.05 (1.47: 0.980)"
        above_text, below_text, ratio_text = re.findall(r"\d+\.\d+", threshold[column])
        assert _printed(above, above_text) and _printed(below, below_text), threshold[column]
        ratio = next(row["E_r"] for row in rows if row["t_r"] == below)
        assert _printed(ratio, ratio_text), (case, ratio)


def test_the_headline_of_calibration(calibration_md, full_sweep):
    rows = [row for row in full_sweep.rows if row["case"] == "A"]
    energy, ratio = re.search(r"largest E_c error\s+([\d.]+) % and largest t_r error ([\d.]+) %",
                              calibration_md).groups()
    assert _printed(max(abs(row["E_c_error_pct"]) for row in rows), energy)
    assert _printed(max(abs(row["t_r_error_pct"]) for row in rows), ratio)
    worst = max(rows, key=lambda row: abs(row["E_c_error_pct"]))
    assert f"largest |error| {energy} % ({worst['label']})" in calibration_md


def test_the_residual_table_of_calibration(calibration_md, rows_by_label):
    cells = re.findall(r"^\| (A_\d{3}) \| \d \| \d \| [\d.]+ \| ([\d.]+) \| ([+-][\d.]+) \| \d \|"
                       r" [\d.]+ \| ([\d.]+) \| [+-][\d.]+ \| ([\d.]+) \|", calibration_md, re.M)
    assert len(cells) == 27
    for label, energy, error, t_r, mass in cells:
        row = rows_by_label[label]
        assert _printed(row["E_c_J"], energy) and _printed(row["E_c_error_pct"], error), label
        assert _printed(row["t_r"], t_r) and _printed(row["air_mass_kg"] * 1e3, mass), label
