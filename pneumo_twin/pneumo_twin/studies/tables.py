"""The sweep's results in the paper's table layout (Tables 2-19), as Markdown and CSV.

Offers
------
grid
    The 3 x 3 rows of one case and set, arranged as the paper's table (rows and columns of
    :data:`pneumo_twin.models.paper_cases.STUDY_SETS`).
markdown_tables
    Every case and set of a sweep: E_c [J], t_r [-] and the simulated peak velocity beside the
    label, with the paper's value and the error per cell for case A; cases B and C are
    predictions (no paper values).
table_rows, TABLE_CSV_COLUMNS
    The same cells in long form, one CSV row per cell and quantity.
write_csv, write_csv_stream
    Write dict rows with given columns to a CSV file or an open stream.
"""

from __future__ import annotations

import csv

from pneumo_twin.models.paper_cases import LOAD_CASES, STUDY_SETS

__all__ = ["grid", "markdown_tables", "table_rows", "TABLE_CSV_COLUMNS", "write_csv",
           "write_csv_stream"]

TABLE_CSV_COLUMNS = ("case", "set", "table", "quantity", "unit", "row_index", "row_level",
                     "column_index", "column_level", "label", "velocity_label_m_s",
                     "model", "paper", "error_pct")
"""Columns of the long-form table CSV."""

_LEVEL_TEXT = {"i": ("s_es", "%"), "j": ("v_p", "m/s"), "k": ("t_d", "s")}
_QUANTITIES = (("E_c", "E_c_J", "J", "paper_E_c_J", "E_c_error_pct", ("{:.2f}", "{:.2f}")),
               ("t_r", "t_r", "-", "paper_t_r", "t_r_error_pct", ("{:.3f}", "{:.2f}")))


def grid(rows, case, set_number):
    """The nine rows of ``case`` and ``set_number`` as a 3 x 3 list (paper's rows, columns).

    Returns None when the rows do not hold that set.
    """
    study = STUDY_SETS[set_number - 1]
    cells = [[None] * 3 for _ in range(3)]
    for row in rows:
        if row["case"] == case and row["set"] == set_number:
            cells[row[study.rows] - 1][row[study.columns] - 1] = row
    if any(cell is None for line in cells for cell in line):
        return None
    return cells


def _level(case, index, value):
    name, unit = _LEVEL_TEXT[index]
    level = LOAD_CASES[case].levels(index)[value - 1]
    return f"{name} = {level:g} {unit}"


def _cell(row, value_key, paper_key, error_key, forms):
    model_form, paper_form = forms
    text = model_form.format(row[value_key])
    if row.get(paper_key) is not None:
        text += f" ({paper_form.format(row[paper_key])}, {row[error_key]:+.2f} %)"
    return text


def markdown_tables(rows, *, accounting="chamber_beta_discharge", specific_energy=None):
    """Markdown of every case and set present in ``rows``, in the paper's layout.

    Parameters
    ----------
    rows : list of dict
        Sweep rows (:func:`pneumo_twin.studies.paper_sweep.result_row`).
    accounting : str
        Named in the heading.
    specific_energy : float, optional
        e_m [J/kg], named in the heading.

    Returns
    -------
    str
    """
    lines = ["# pneumo-twin sweep: the paper's case studies", ""]
    note = f"Accounting `{accounting}`"
    if specific_energy is not None:
        note += f", e_m = {specific_energy / 1e3:.2f} kJ/kg"
    lines += [note + ". Case A cells show `model (paper, error)`, error = 100 (model - paper) "
              "/ paper; cases B and C are predictions (the paper's values are not used).", ""]
    for case in sorted(LOAD_CASES):
        for study in STUDY_SETS:
            cells = grid(rows, case, study.number)
            if cells is None:
                continue
            e_table, t_table = LOAD_CASES[case].tables[study.number - 1]
            lines.append(f"## Case {case}, set {study.number}: {study.title(case)} "
                         f"(paper Tables {e_table}/{t_table})")
            lines.append("")
            header = " | ".join(_level(case, study.columns, c) for c in (1, 2, 3))
            for (name, key, unit, paper_key, error_key, form), number in zip(
                    _QUANTITIES, (e_table, t_table)):
                unit_text = f" [{unit}]" if unit != "-" else " [-]"
                lines.append(f"{name}{unit_text} (layout of the paper's Table {number}):")
                lines.append("")
                lines.append(f"| {study.rows} | {header} |")
                lines.append("|---|---|---|---|")
                for r, line in enumerate(cells, start=1):
                    text = " | ".join(_cell(cell, key, paper_key, error_key, form)
                                      for cell in line)
                    lines.append(f"| {r}: {_level(case, study.rows, r)} | {text} |")
                lines.append("")
            lines.append("Simulated peak forward velocity [m/s] (the label is the regulation, "
                         "C_eq = 5.55e-9 m^3/(s Pa) per m/s):")
            lines.append("")
            lines.append(f"| {study.rows} | {header} |")
            lines.append("|---|---|---|---|")
            for r, line in enumerate(cells, start=1):
                text = " | ".join(f"{cell['v_p_simulated_m_s']:.3f} (label "
                                  f"{cell['v_p_m_s']:g})" for cell in line)
                lines.append(f"| {r}: {_level(case, study.rows, r)} | {text} |")
            lines.append("")
    return "\n".join(lines)


def table_rows(rows):
    """Long-form cells: one dict per cell and quantity (``TABLE_CSV_COLUMNS``)."""
    out = []
    for case in sorted(LOAD_CASES):
        for study in STUDY_SETS:
            cells = grid(rows, case, study.number)
            if cells is None:
                continue
            tables = LOAD_CASES[case].tables[study.number - 1]
            for (name, key, unit, paper_key, error_key, _), number in zip(_QUANTITIES, tables):
                for r, line in enumerate(cells, start=1):
                    for c, cell in enumerate(line, start=1):
                        out.append({
                            "case": case, "set": study.number, "table": number,
                            "quantity": name, "unit": unit, "row_index": f"{study.rows}={r}",
                            "row_level": LOAD_CASES[case].levels(study.rows)[r - 1],
                            "column_index": f"{study.columns}={c}",
                            "column_level": LOAD_CASES[case].levels(study.columns)[c - 1],
                            "label": cell["label"], "velocity_label_m_s": cell["v_p_m_s"],
                            "model": cell[key], "paper": cell.get(paper_key),
                            "error_pct": cell.get(error_key)})
    return out


def write_csv(path, rows, columns):
    """Write ``rows`` (dicts) with exactly ``columns`` to ``path`` (None cells empty)."""
    with open(path, "w", newline="", encoding="utf-8") as handle:
        write_csv_stream(handle, rows, columns)


def write_csv_stream(stream, rows, columns):
    """Write ``rows`` (dicts) with exactly ``columns`` to an open text stream."""
    writer = csv.DictWriter(stream, fieldnames=list(columns), extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: ("" if row.get(key) is None else row[key]) for key in columns})
