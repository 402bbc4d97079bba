"""The advisor's results: rows per measure, per unit and for the plant, as objects, JSON, CSV
and a text table.

Offers: MeasureRow, UnitAdvice, PlantAdvice, measure_row, ROW_KEYS, CSV_COLUMNS, format_table,
write_csv.

Energies per year are at the *current* cycle rate (the same production): a measure that
lengthens the motions by a few per cent is credited with the air it saves per cycle, not with
the cycles it would lose. A saving below ``NO_SAVING_BELOW`` of E_c, or a higher E_c, is a
"no saving" row with zero savings, never a negative one.
"""

from __future__ import annotations

import csv
from dataclasses import asdict, dataclass, field, fields

from pneumo_twin.advisor.catalogue import NO_SAVING_BELOW
from pneumo_twin.advisor.measures import unit_parameters
from pneumo_twin.physics.energy import cycle_energy, project_energy_for

__all__ = ["MeasureRow", "UnitAdvice", "PlantAdvice", "measure_row", "ROW_KEYS", "CSV_COLUMNS",
           "format_table", "write_csv"]

STATUSES = ("saving", "no saving", "infeasible")
"""Row statuses: a saving under the rules; a feasible setting that saves nothing; a measure
the rules exclude."""


@dataclass(frozen=True)
class MeasureRow:
    """One measure of one unit (all figures per the plant's accounting, SI units).

    ``*_per_year`` figures are at the current cycle rate; savings are >= 0.
    """

    machine: str
    unit: str
    measure: str
    setting_before: str
    setting_after: str
    status: str
    feasible: bool
    reason: str
    energy_before_J: float
    energy_after_J: float
    air_mass_before_kg: float
    air_mass_after_kg: float
    saving_per_cycle_J: float
    saving_pct: float
    saving_per_year_kWh: float
    cost_saving_per_year: float
    co2_saving_per_year_kg: float
    forward_time_change_pct: float
    backward_time_change_pct: float
    cycle_period_after_s: float
    simulations: int
    parameters: dict = field(default_factory=dict)

    def as_dict(self):
        """The row as a JSON-able dict (keys: ``ROW_KEYS``)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, document):
        """The inverse of :meth:`as_dict`."""
        return cls(**document)


ROW_KEYS = tuple(f.name for f in fields(MeasureRow))
"""Keys of a row in the JSON output, in order."""

CSV_COLUMNS = tuple(key for key in ROW_KEYS if key != "parameters")
"""Columns of ``--format csv`` (one row per measure and unit)."""


def _air_mass(record, accounting):
    return (record["chamber_beta_discharged_mass"] if accounting == "chamber_beta_discharge"
            else record["supply_mass"])


def measure_row(case, base, outcome, specific_energy, tariff):
    """The :class:`MeasureRow` of an outcome against the current cycle ``base``.

    Parameters
    ----------
    case : UnitCase
    base : Baseline
    outcome : Outcome
    specific_energy : float
        e_m at the compressor's operating point [J/kg].
    tariff : Tariff
        Price, currency and grid CO2 factor.
    """
    plant = case.plant
    before = base.record
    after = outcome.record if outcome.record is not None else before
    mass_before = _air_mass(before, plant.accounting)
    mass_after = _air_mass(after, plant.accounting)
    energy_before = cycle_energy(specific_energy, mass_before)
    energy_after = cycle_energy(specific_energy, mass_after)
    saving = energy_before - energy_after
    if not outcome.feasible:
        status = "infeasible"
    elif outcome.record is None or saving <= NO_SAVING_BELOW * energy_before:
        status = "no saving"
    else:
        status = "saving"
    saving = saving if status == "saving" else 0.0
    projection = project_energy_for(saving, before["period"], plant.operation, tariff)
    forward, backward = base.rule.changes(after)
    parameters = unit_parameters(outcome.unit if outcome.unit is not None else base.unit,
                                 outcome.supply_pressure or case.supply_pressure,
                                 outcome.return_supply_pressure)
    return MeasureRow(
        machine=case.machine.name, unit=case.unit.name, measure=outcome.measure,
        setting_before=outcome.setting_before, setting_after=outcome.setting_after,
        status=status, feasible=outcome.feasible, reason=outcome.reason,
        energy_before_J=energy_before, energy_after_J=energy_after,
        air_mass_before_kg=mass_before, air_mass_after_kg=mass_after,
        saving_per_cycle_J=saving, saving_pct=100.0 * saving / energy_before,
        saving_per_year_kWh=projection.per_year_kwh,
        cost_saving_per_year=projection.cost_per_year,
        co2_saving_per_year_kg=projection.per_year_kwh * tariff.grid_co2_factor,
        forward_time_change_pct=100.0 * forward, backward_time_change_pct=100.0 * backward,
        cycle_period_after_s=after["period"], simulations=outcome.simulations,
        parameters=parameters)


@dataclass(frozen=True)
class UnitAdvice:
    """A unit's current figures and its rows (``problem``: why it has none)."""

    machine: str
    unit: str
    load_case: str
    problem: str
    energy_per_cycle_J: float | None
    air_mass_per_cycle_kg: float | None
    cycle_period_s: float | None
    forward_motion_time_s: float | None
    backward_motion_time_s: float | None
    time_ratio: float | None
    energy_per_year_kWh: float | None
    cost_per_year: float | None
    co2_per_year_kg: float | None
    rows: tuple = ()

    @property
    def combined(self):
        """The combined row, or None."""
        return next((row for row in self.rows if row.measure == "combined"), None)

    def as_dict(self):
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "rows"}
        out["rows"] = [row.as_dict() for row in self.rows]
        return out

    @classmethod
    def from_dict(cls, document):
        document = dict(document)
        document["rows"] = tuple(MeasureRow.from_dict(row) for row in document["rows"])
        return cls(**document)


@dataclass(frozen=True)
class PlantAdvice:
    """The advice for a plant: settings, every unit, the summary, the trade-off curve."""

    plant: str
    accounting: str
    specific_energy_J_per_kg: float
    price_per_kWh: float
    currency: str
    tariff_source: str
    grid_co2_factor_kg_per_kWh: float
    max_slowdown_pct: float
    force_margin: float
    dwell_cut_pct: float
    model: str
    units: tuple = ()
    tradeoff: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    def rows(self):
        """Every row of every unit."""
        return [row for unit in self.units for row in unit.rows]

    def summary(self):
        """Totals over the units: current energy, combined saving, top 10 single measures."""
        current = [u for u in self.units if u.energy_per_year_kWh is not None]
        total = sum(u.energy_per_year_kWh for u in current)
        combined = [u.combined for u in current if u.combined is not None]
        saving = sum(row.saving_per_year_kWh for row in combined)
        singles = sorted((row for row in self.rows()
                          if row.measure != "combined" and row.status == "saving"),
                         key=lambda row: -row.saving_per_year_kWh)
        return {
            "energy_per_year_kWh": total,
            "cost_per_year": sum(u.cost_per_year for u in current),
            "co2_per_year_kg": sum(u.co2_per_year_kg for u in current),
            "combined_saving_per_year_kWh": saving,
            "combined_saving_pct": 100.0 * saving / total if total else 0.0,
            "combined_cost_saving_per_year": sum(r.cost_saving_per_year for r in combined),
            "combined_co2_saving_per_year_kg": sum(r.co2_saving_per_year_kg for r in combined),
            "top_measures": [{"machine": r.machine, "unit": r.unit, "measure": r.measure,
                              "setting_after": r.setting_after,
                              "saving_per_year_kWh": r.saving_per_year_kWh,
                              "cost_saving_per_year": r.cost_saving_per_year}
                             for r in singles[:10]],
        }

    def as_dict(self):
        """The JSON document of ``pneumo-twin advise --format json`` (keys in docs/advisor.md)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("units", "stats")}
        out["units"] = [unit.as_dict() for unit in self.units]
        out["summary"] = self.summary()
        out["stats"] = self.stats
        return out

    @classmethod
    def from_dict(cls, document):
        """The inverse of :meth:`as_dict` (the summary is recomputed, not read)."""
        document = {key: value for key, value in document.items() if key != "summary"}
        document["units"] = tuple(UnitAdvice.from_dict(unit) for unit in document["units"])
        return cls(**document)


_LABELS = {"supply_pressure": "supply pressure", "return_pressure": "return pressure",
           "tubes": "tubes", "bore": "bore", "dwell": "dwell/switching", "combined": "COMBINED"}


def format_table(advice):
    """The advice as text: a header, a block per unit, the plant summary."""
    money = advice.currency
    lines = [
        f"plant {advice.plant}: e_m = {advice.specific_energy_J_per_kg / 1e3:.1f} kJ/kg, "
        f"accounting {advice.accounting}; {advice.model}",
        f"rules: each motion time +{advice.max_slowdown_pct:g} % at most; force margin "
        f"{advice.force_margin:g} (static pneumatic force (p - p_a) A over the largest static "
        f"load: gravity, resistant force windows, Coulomb friction); dwell measure "
        f"-{advice.dwell_cut_pct:g} %",
        f"tariff {advice.price_per_kWh:g} {money}/kWh, {advice.grid_co2_factor_kg_per_kWh:g} "
        f"kg CO2/kWh ({advice.tariff_source}); per year at the current cycle rate",
    ]
    header = (f"  {'measure':<16} {'before -> after':<58} {'E_c [J]':>15} {'air [g]':>13} "
              f"{'kWh/yr':>7} {money + '/yr':>7} {'kgCO2/yr':>8} {'fwd/bwd [%]':>12} "
              f"{'status':<10} reason")
    for unit in advice.units:
        lines.append("")
        if unit.problem:
            lines.append(f"{unit.machine}/{unit.unit} (case {unit.load_case or '-'}): "
                         f"{unit.problem}")
            continue
        lines.append(f"{unit.machine}/{unit.unit} (case {unit.load_case or '-'}): E_c "
                     f"{unit.energy_per_cycle_J:.1f} J/cycle, period {unit.cycle_period_s:.3f} s,"
                     f" t_r {unit.time_ratio:.2f}, {unit.energy_per_year_kWh:.0f} kWh/year, "
                     f"{unit.cost_per_year:.0f} {money}/year, {unit.co2_per_year_kg:.0f} kg "
                     f"CO2/year")
        lines.append(header)
        for row in unit.rows:
            change = (f"{row.setting_before} -> {row.setting_after}"
                      if row.setting_after != row.setting_before
                      else f"{row.setting_before} (unchanged)")
            if row.measure == "combined":
                change = row.setting_after
            lines.append(
                f"  {_LABELS[row.measure]:<16} {change[:58]:<58} "
                f"{row.energy_before_J:6.1f}->{row.energy_after_J:6.1f} "
                f"{1e3 * row.air_mass_before_kg:5.3f}->{1e3 * row.air_mass_after_kg:5.3f} "
                f"{row.saving_per_year_kWh:7.1f} {row.cost_saving_per_year:7.2f} "
                f"{row.co2_saving_per_year_kg:8.1f} "
                f"{row.forward_time_change_pct:+5.1f}/{row.backward_time_change_pct:+5.1f} "
                f"{row.status:<10} {row.reason}")
            if row.measure == "combined" and len(change) > 58:
                lines.append(f"  {'':<16} ({change})")
    summary = advice.summary()
    lines += ["", f"plant: {summary['energy_per_year_kWh']:.0f} kWh/year now "
                  f"({summary['cost_per_year']:.0f} {money}, {summary['co2_per_year_kg']:.0f} "
                  f"kg CO2); combined recommendations save "
                  f"{summary['combined_saving_per_year_kWh']:.0f} kWh/year "
                  f"({summary['combined_saving_pct']:.1f} %, "
                  f"{summary['combined_cost_saving_per_year']:.0f} {money}, "
                  f"{summary['combined_co2_saving_per_year_kg']:.0f} kg CO2)"]
    if summary["top_measures"]:
        lines.append("top single measures:")
        for rank, top in enumerate(summary["top_measures"], start=1):
            lines.append(f"  {rank:2d}. {top['machine']}/{top['unit']} {_LABELS[top['measure']]}"
                         f" -> {top['setting_after']}: {top['saving_per_year_kWh']:.1f} kWh/year,"
                         f" {top['cost_saving_per_year']:.2f} {money}/year")
    return "\n".join(lines)


def write_csv(stream, advice):
    """One CSV row per unit and measure (``CSV_COLUMNS``)."""
    writer = csv.DictWriter(stream, fieldnames=CSV_COLUMNS, extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for row in advice.rows():
        writer.writerow(row.as_dict())
