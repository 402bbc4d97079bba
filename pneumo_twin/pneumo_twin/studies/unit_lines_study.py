"""The valve-to-chamber lines as MacCormack pipes: grid study and comparison with DTVA.

Offers:

- ``LinesSpec``, ``run_lines``: one case run on :class:`~pneumo_twin.models.unit_lines.
  UnitLinesModel` (constant p_s, or behind the machine's Section 4.2 supply), cached in
  ``out/cache/unit_lines/``.
- ``grid_study``: the paper's cases at several cell widths: E_c, the chamber-alpha pressure
  history against the finest grid, the observed convergence order.
- ``comparison``: DTVA (lumped lines, constant p_s), the extended model with lumped lines
  (:mod:`pneumo_twin.studies.extended`), the MacCormack lines at constant p_s and behind the
  supply: position delay, p_cbeta difference, E_c difference.
- ``grid_figure``, ``comparison_figure``; ``main``: ``python -m
  pneumo_twin.studies.unit_lines_study`` writes ``unit_lines.json`` and the figures.

E_c = e_m m_c (Eq. 31) with e_m of the plant's compressor at p_d
(:func:`pneumo_twin.studies.paper_sweep.specific_energy_of`); m_c per accounting:
``chamber_beta_discharge`` (the paper's, the Section 4.2 study's default) or ``supply_port``.
Pressures absolute [Pa]; times [s].
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pneumo_twin import __version__
from pneumo_twin.files import source_digest
from pneumo_twin.models.parameters import Plant
from pneumo_twin.models.unit_lines import TRACE_COLUMNS, simulate_unit_lines
from pneumo_twin.models.work_cycle import simulate_work_cycle
from pneumo_twin.studies.runner import read_cache_entry, write_cache_entry

__all__ = ["LinesSpec", "run_lines", "grid_study", "comparison", "grid_figure",
           "comparison_figure", "main", "GRID_SPACINGS", "CASES", "DEFAULT_CACHE_DIR"]

CASES = ("A_131", "A_231", "A_331")
"""The paper's Section 4.2 cases."""

GRID_SPACINGS = (0.04, 0.02, 0.01, 0.005)
"""Cell widths of the grid study [m], coarse to fine (the last is the reference)."""

COMPARISON_GRID = 0.01
"""Cell width of the comparison: the paper's 10 mm [m]."""

TRACE_STEP = 5e-4
"""Resampling step of the stored last-cycle histories [s]."""

DEFAULT_CACHE_DIR = Path("out") / "cache" / "unit_lines"

_CODE_FILES = ("models/unit_lines.py", "physics/pipe_line/valve_ends.py",
               "physics/pipe_line/_boundary.py", "physics/pipe_line/_maccormack.py",
               "physics/pipe_line/network.py", "physics/chamber.py", "physics/piston.py",
               "models/work_cycle.py")

RECORD_VERSION = 1
"""Version of the ``simulate_lines`` record: raise it when the record's content changes."""


def _code_version():
    root = Path(__file__).resolve().parents[1]
    return f"{__version__}+{source_digest(root, _CODE_FILES)[:12]}+r{RECORD_VERSION}"


@dataclass(frozen=True)
class LinesSpec:
    """One run: ``label`` (paper case), ``supply`` (``ideal``: constant p_s; ``extended``: the
    machine's Section 4.2 supply), ``grid_spacing`` [m], ``line_wall`` (``unit``: the unit's
    heat exchange; ``convective``: h = 20 W/(m^2 K), the supply pipes' wall), cycles."""

    label: str
    plant: Plant
    supply: str = "ideal"
    grid_spacing: float = COMPARISON_GRID
    line_wall: str = "unit"
    min_cycles: int = 4
    max_cycles: int = 12
    tolerance: float = 1e-3

    def canonical(self):
        """What the run depends on, as JSON types."""
        from pneumo_twin.studies.extended import case_machine, parse_case_label

        machine = case_machine(self.plant, parse_case_label(self.label))
        document = {key: getattr(self, key) for key in (
            "label", "supply", "grid_spacing", "line_wall", "min_cycles", "max_cycles",
            "tolerance")}
        document["machine"] = dataclasses.asdict(machine)
        document["ambient"] = dataclasses.asdict(self.plant.ambient)
        document["distribution_pressure"] = self.plant.distribution_pressure
        return document


def _resample(trace, start, end):
    base = np.arange(0.0, end - start, TRACE_STEP)
    time_ = trace[:, 0] - start
    return {"time": base.tolist(),
            **{name: np.interp(base, time_, trace[:, TRACE_COLUMNS.index(name)]).tolist()
               for name in ("position", "chamber_pressure_alpha", "chamber_pressure_beta",
                            "valve_inlet_pressure", "throttle_face_pressure_alpha",
                            "valve_face_pressure_alpha")}}


def simulate_lines(spec: LinesSpec) -> dict:
    """Run ``spec`` and summarise its last cycle (masses [kg], times [s], pressures [Pa])."""
    from pneumo_twin.models.parameters import HeatExchange
    from pneumo_twin.studies.extended import case_machine, parse_case_label

    machine = case_machine(spec.plant, parse_case_label(spec.label))
    unit = machine.units[0]
    if spec.supply == "extended":
        supply = dict(machine=machine,
                      distribution_pressure=spec.plant.distribution_pressure)
    else:
        supply = dict(supply_pressure=machine.supply_pressure,
                      supply_temperature=machine.supply_temperature)
    wall = (None if spec.line_wall == "unit"
            else HeatExchange(mode="convective", heat_transfer_coefficient=20.0))
    started = time.process_time()
    run = simulate_unit_lines(unit, spec.plant.ambient, grid_spacing=spec.grid_spacing,
                              min_cycles=spec.min_cycles, max_cycles=spec.max_cycles,
                              tolerance=spec.tolerance, line_heat_exchange=wall,
                              trace_interval=1e-4, **supply)
    last = run.last
    return {
        "label": spec.label, "supply": spec.supply, "grid_spacing": spec.grid_spacing,
        "line_wall": spec.line_wall, "time_step": run.time_step, "cells": run.cell_count,
        "cycles": len(run.cycles), "periodicity_change": run.mass_change,
        "supply_port_mass": last.supply_port_mass,
        "chamber_beta_discharge_mass": last.chamber_beta_discharge_mass,
        "distribution_mass": last.distribution_mass,
        "forward_motion_time": last.forward_motion_time,
        "backward_motion_time": last.backward_motion_time, "period": last.period,
        "max_forward_velocity": last.max_forward_velocity,
        "start_beta_pressure": last.beta_pressure_at_forward_switch,
        "residual_beta_pressure": last.residual_beta_pressure,
        "cycle_balance_error": last.balance_error,
        "balance_error": run.totals.balance_error,
        "supply_balance_error": run.totals.supply_balance_error,
        "cpu": time.process_time() - started,
        "trace": _resample(run.trace, last.start_time, last.end_time),
    }


def run_lines(specs, *, cache_dir=DEFAULT_CACHE_DIR, use_cache=True, progress=None):
    """Results of ``specs`` (``simulate_lines`` records), through the cache."""
    version = _code_version()
    results = []
    for n, spec in enumerate(specs):
        key = hashlib.sha256(json.dumps({"spec": spec.canonical(), "code": version},
                                        sort_keys=True, default=str).encode()).hexdigest()
        path = None if cache_dir is None else Path(cache_dir) / f"{key}.json"
        record = read_cache_entry(path, version) if (path and use_cache) else None
        if record is None:
            record = simulate_lines(spec)
            if path is not None:
                write_cache_entry(path, key, spec, json.dumps(record), version)
        results.append(record)
        if progress is not None:
            progress(n + 1, len(specs), record)
    return results


def _energy(record_mass, specific_energy):
    return specific_energy * record_mass


def _order(coarse, medium, fine):
    """Observed order from three grids halving the width: log2(|c - m| / |m - f|)."""
    a, b = abs(coarse - medium), abs(medium - fine)
    return math.log2(a / b) if a > 0 and b > 0 else math.nan


def _rms(trace, reference, name):
    base = np.asarray(reference["time"])
    own = np.interp(base, trace["time"], trace[name])
    return float(np.sqrt(np.mean((own - np.asarray(reference[name])) ** 2)))


def grid_study(plant, *, cases=CASES, spacings=GRID_SPACINGS, supply="ideal",
               specific_energy=None, cache_dir=DEFAULT_CACHE_DIR, use_cache=True,
               progress=None, min_cycles=4, max_cycles=12):
    """The cases at each cell width; errors against the finest (the last of ``spacings``).

    ``min_cycles``/``max_cycles`` bound each run (``simulate_unit_lines``).

    Returns
    -------
    dict
        ``rows`` (one per case and width: masses, E_c by both accountings, their error
        against the finest [%], the chamber-alpha pressure RMS difference against the finest
        [Pa], timings), ``orders`` (per case: observed order of E_c and of the p_calpha
        history from the three finest grids... and the three coarsest), ``records``.
    """
    from pneumo_twin.studies.paper_sweep import specific_energy_of

    e_m = specific_energy_of(plant) if specific_energy is None else specific_energy
    specs = [LinesSpec(label, plant, supply=supply, grid_spacing=dx, min_cycles=min_cycles,
                       max_cycles=max_cycles)
             for label in cases for dx in spacings]
    records = run_lines(specs, cache_dir=cache_dir, use_cache=use_cache, progress=progress)
    rows, orders = [], {}
    n = len(spacings)
    for i, label in enumerate(cases):
        group = records[i * n:(i + 1) * n]
        finest = group[-1]
        energies = [e_m * r["chamber_beta_discharge_mass"] for r in group]
        supply_energies = [e_m * r["supply_port_mass"] for r in group]
        rms = [_rms(r["trace"], finest["trace"], "chamber_pressure_alpha") for r in group]
        line_rms = [_rms(r["trace"], finest["trace"], "throttle_face_pressure_alpha")
                    for r in group]
        for r, e, es, err, line_err in zip(group, energies, supply_energies, rms, line_rms):
            rows.append({
                "case": label, "supply": supply, "grid_spacing_m": r["grid_spacing"],
                "time_step_s": r["time_step"], "cells": r["cells"], "cycles": r["cycles"],
                "E_c_J": e, "E_c_supply_port_J": es,
                "E_c_error_pct": 100.0 * (e / energies[-1] - 1.0),
                "E_c_supply_port_error_pct": 100.0 * (es / supply_energies[-1] - 1.0),
                "p_calpha_rms_diff_Pa": err, "p_line_alpha_rms_diff_Pa": line_err,
                "forward_motion_time_s": r["forward_motion_time"],
                "max_forward_velocity_m_s": r["max_forward_velocity"],
                "cpu_s": r["cpu"], "balance_error_kg": r["balance_error"]})
        orders[label] = {
            "E_c": [_order(*energies[k:k + 3]) for k in range(n - 2)],
            "E_c_supply_port": [_order(*supply_energies[k:k + 3]) for k in range(n - 2)],
            "forward_motion_time": [_order(*[r["forward_motion_time"] for r in group[k:k + 3]])
                                    for k in range(n - 2)],
            "p_calpha_history": [math.log2(rms[k] / rms[k + 1]) if rms[k + 1] > 0 else math.nan
                                 for k in range(n - 2)],
            "p_line_alpha_history": [math.log2(line_rms[k] / line_rms[k + 1])
                                     if line_rms[k + 1] > 0 else math.nan
                                     for k in range(n - 2)],
        }
    return {"rows": rows, "orders": orders, "records": records, "specific_energy": e_m}


def _dtva(plant, label):
    from pneumo_twin.studies.extended import case_machine, parse_case_label

    machine = case_machine(plant, parse_case_label(label))
    result = simulate_work_cycle(machine.units[0], plant.ambient,
                                 supply_pressure=machine.supply_pressure,
                                 supply_temperature=machine.supply_temperature,
                                 output_interval=TRACE_STEP)
    samples = {name: result.column(name) for name in ("position", "chamber_pressure_alpha",
                                                      "chamber_pressure_beta")}
    return {
        "supply_port_mass": result.supply_mass,
        "chamber_beta_discharge_mass": result.chamber_beta_discharged_mass,
        "forward_motion_time": result.forward_motion_time, "period": result.period,
        "max_forward_velocity": result.max_forward_velocity,
        "residual_beta_pressure": result.residual_chamber_pressure_beta,
        "trace": {"time": result.time.tolist(),
                  **{k: v.tolist() for k, v in samples.items()}},
    }


def _extended_lumped(plant, labels, grid_spacing, use_cache):
    from pneumo_twin.studies.extended import extended_specs, parse_case_label, run_extended

    built = extended_specs(plant, [parse_case_label(label) for label in labels],
                           grid_spacing=grid_spacing)
    records, _ = run_extended([spec for _, spec in built], use_cache=use_cache, workers=1)
    out = []
    for record in records:
        trace = record["trace"]
        start = trace["cycle_starts"][-1]
        time_ = np.asarray(trace["time"]) - start
        keep = time_ >= -1e-12
        out.append({
            "supply_port_mass": record["supply_port_mass"],
            "chamber_beta_discharge_mass": record["chamber_beta_vented_mass"],
            "forward_motion_time": record["forward_motion_time"], "period": record["period"],
            "max_forward_velocity": record["max_forward_velocity"],
            "residual_beta_pressure": record["residual_beta_pressure"],
            "trace": {"time": time_[keep].tolist(),
                      **{name: np.asarray(trace[name])[keep].tolist()
                         for name in ("position", "chamber_pressure_alpha",
                                      "chamber_pressure_beta")}},
        })
    return out


def _crossing(trace, level):
    """First time the position reaches ``level`` [m] (linear interpolation) [s]."""
    x = np.asarray(trace["position"])
    t = np.asarray(trace["time"])
    above = np.flatnonzero(x >= level)
    if not len(above) or above[0] == 0:
        return math.nan
    k = above[0]
    return float(t[k - 1] + (level - x[k - 1]) * (t[k] - t[k - 1]) / (x[k] - x[k - 1]))


def _at_crossing(trace, level, name):
    """``name`` when the position first reaches ``level`` [m]."""
    when = _crossing(trace, level)
    return float(np.interp(when, trace["time"], trace[name])) if math.isfinite(when) \
        else math.nan


def _first_peak(trace, name, window=0.1):
    """(peak, the minimum after it) of ``name`` in the first ``window`` s [Pa]."""
    t = np.asarray(trace["time"])
    values = np.asarray(trace[name])[t <= window]
    k = int(np.argmax(values))
    return float(values[k]), float(values[k:].min())


def _difference(model, reference, name, end):
    base = np.arange(0.0, end, TRACE_STEP)
    own = np.interp(base, model["trace"]["time"], model["trace"][name])
    ref = np.interp(base, reference["trace"]["time"], reference["trace"][name])
    return float(np.max(np.abs(own - ref))), float(np.sqrt(np.mean((own - ref) ** 2)))


MODELS = ("dtva", "extended_lumped", "lines_ideal", "lines_extended",
          "lines_extended_convective")
"""The models of ``comparison``: DTVA; the extended model (supply network) with DTVA's lumped
lines; MacCormack lines at constant p_s; MacCormack lines behind the supply network, with the
unit's (isothermal) line wall and with a convective one (h = 20 W/(m^2 K))."""


def comparison(plant, *, cases=CASES, grid_spacing=COMPARISON_GRID, specific_energy=None,
               cache_dir=DEFAULT_CACHE_DIR, use_cache=True, progress=None):
    """Each case by the ``MODELS``; differences against DTVA.

    Returns
    -------
    dict
        ``rows``: per case and model, E_c by both accountings and their difference against
        DTVA [%]; E_ss of the steady-state method (chamber-beta accounting, nominal p_s) and
        its overestimation 100 (E_ss - E_c) / E_c [%]; the forward motion time and its
        delay [s]; the delay of the position's half-stroke crossing [s]; the largest and
        RMS p_cbeta difference over the cycle (time from the forward switch) [Pa]; p_cbeta
        at the backward switch and at the half-stroke crossing (its level, the delay left
        out) [Pa]; chamber alpha's first peak (first 0.1 s) and the minimum after it [Pa];
        v_p [m/s];
        ``models``: the records (with traces).
    """
    from pneumo_twin.studies.extended import case_machine, parse_case_label
    from pneumo_twin.studies.paper_sweep import specific_energy_of

    e_m = specific_energy_of(plant) if specific_energy is None else specific_energy
    specs = [LinesSpec(label, plant, supply=supply, grid_spacing=grid_spacing, line_wall=wall)
             for label in cases for supply, wall in (("ideal", "unit"), ("extended", "unit"),
                                                      ("extended", "convective"))]
    lines = run_lines(specs, cache_dir=cache_dir, use_cache=use_cache, progress=progress)
    lumped = _extended_lumped(plant, cases, grid_spacing, use_cache)
    from pneumo_twin.physics.energy import steady_state_air_mass

    rows, models = [], {}
    ambient = plant.ambient
    for i, label in enumerate(cases):
        machine = case_machine(plant, parse_case_label(label))
        stroke = machine.units[0].stroke
        e_ss = e_m * steady_state_air_mass(machine.units[0], machine.supply_pressure,
                                           ambient.pressure, ambient.temperature,
                                           "chamber_beta_discharge")
        by_model = {"dtva": _dtva(plant, label), "extended_lumped": lumped[i],
                    "lines_ideal": lines[3 * i], "lines_extended": lines[3 * i + 1],
                    "lines_extended_convective": lines[3 * i + 2]}
        models[label] = by_model
        ref = by_model["dtva"]
        end = min(m["period"] for m in by_model.values())
        ref_half = _crossing(ref["trace"], 0.5 * stroke)
        for name, record in by_model.items():
            e_c = e_m * record["chamber_beta_discharge_mass"]
            e_sp = e_m * record["supply_port_mass"]
            worst, rms = _difference(record, ref, "chamber_pressure_beta", end)
            rows.append({
                "case": label, "model": name, "E_c_J": e_c, "E_c_supply_port_J": e_sp,
                "E_ss_J": e_ss, "overestimation_pct": 100.0 * (e_ss - e_c) / e_c,
                "E_c_vs_dtva_pct": 100.0 * (record["chamber_beta_discharge_mass"]
                                            / ref["chamber_beta_discharge_mass"] - 1.0),
                "E_c_supply_port_vs_dtva_pct": 100.0 * (record["supply_port_mass"]
                                                        / ref["supply_port_mass"] - 1.0),
                "forward_motion_time_s": record["forward_motion_time"],
                "forward_delay_s": record["forward_motion_time"] - ref["forward_motion_time"],
                "half_stroke_delay_s": _crossing(record["trace"], 0.5 * stroke) - ref_half,
                "p_cbeta_max_diff_Pa": worst, "p_cbeta_rms_diff_Pa": rms,
                "residual_beta_pressure_Pa": record["residual_beta_pressure"],
                "p_cbeta_at_half_stroke_Pa": _at_crossing(record["trace"], 0.5 * stroke,
                                                          "chamber_pressure_beta"),
                "p_calpha_peak_Pa": _first_peak(record["trace"], "chamber_pressure_alpha")[0],
                "p_calpha_after_peak_min_Pa": _first_peak(record["trace"],
                                                          "chamber_pressure_alpha")[1],
                "max_forward_velocity_m_s": record["max_forward_velocity"],
                "period_s": record["period"]})
    return {"rows": rows, "models": models, "specific_energy": e_m,
            "grid_spacing": grid_spacing}


# --- figures ---------------------------------------------------------------------------------

def grid_figure(study, path, *, case="A_331"):
    """Chamber-alpha pressure of ``case``'s last cycle per grid (whole cycle and the first
    80 ms after the forward switch), and E_c's and the history's error against the finest."""
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    records = [r for r in study["records"] if r["label"] == case]
    for record in records:
        t = np.asarray(record["trace"]["time"])
        p = np.asarray(record["trace"]["chamber_pressure_alpha"]) / 1e6
        label = f"{1000 * record['grid_spacing']:g} mm"
        axes[0].plot(t, p, lw=1, label=label)
        window = t <= 0.08
        line = axes[1].plot(1000 * t[window], p[window], lw=1, label=f"{label} chamber")[0]
        face = np.asarray(record["trace"]["throttle_face_pressure_alpha"]) / 1e6
        axes[1].plot(1000 * t[window], face[window], lw=0.8, ls="--", color=line.get_color(),
                     label=f"{label} line end at the throttle")
    axes[0].set(xlabel="time from the forward switch [s]", ylabel="p_calpha [MPa abs]",
                title=f"{case}: chamber alpha, last cycle")
    axes[1].set(xlabel="time from the forward switch [ms]", ylabel="pressure [MPa abs]",
                title="first 80 ms: chamber alpha and line alpha's end")
    for label in sorted({row["case"] for row in study["rows"]}):
        rows = [row for row in study["rows"] if row["case"] == label][:-1]
        dx = [1000 * row["grid_spacing_m"] for row in rows]
        axes[2].loglog(dx, [max(abs(row["E_c_error_pct"]), 1e-6) for row in rows], "o-",
                       label=f"{label} E_c")
        axes[2].loglog(dx, [row["p_calpha_rms_diff_Pa"] / 1e3 for row in rows], "s--",
                       label=f"{label} p_calpha RMS [kPa]")
        axes[2].loglog(dx, [row["p_line_alpha_rms_diff_Pa"] / 1e3 for row in rows], "^:",
                       label=f"{label} line-end RMS [kPa]")
    ref = np.array([10.0, 40.0])
    axes[2].loglog(ref, 0.3 * (ref / 10.0), "k:", lw=1, label="order 1")
    axes[2].loglog(ref, 0.3 * (ref / 10.0) ** 2, "k-.", lw=1, label="order 2")
    axes[2].set(xlabel="cell width [mm]", ylabel="|E_c error| [%] / p_calpha RMS [kPa]",
                title="against the finest grid")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


_STYLES = {"dtva": ("k", "--", "DTVA (lumped lines, constant p_s)"),
           "extended_lumped": ("tab:blue", ":", "extended, lumped lines"),
           "lines_ideal": ("tab:orange", "-", "MacCormack lines, constant p_s"),
           "lines_extended": ("tab:red", "-", "extended, MacCormack lines"),
           "lines_extended_convective": ("tab:purple", "-.",
                                         "extended, MacCormack lines, convective wall")}


def comparison_figure(result, path, *, case="A_331"):
    """x(t), p_cbeta(t) and p_calpha(t) of ``case``'s last cycle by the ``MODELS``."""
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for name, record in result["models"][case].items():
        color, style, label = _STYLES[name]
        t = np.asarray(record["trace"]["time"])
        for axis, key, scale in zip(axes, ("position", "chamber_pressure_beta",
                                           "chamber_pressure_alpha"), (1000.0, 1e-6, 1e-6)):
            axis.plot(t, scale * np.asarray(record["trace"][key]), color=color, ls=style,
                      lw=1.1, label=label)
    axes[0].set(xlabel="time from the forward switch [s]", ylabel="x [mm]",
                title=f"{case}: position")
    axes[1].set(xlabel="time from the forward switch [s]", ylabel="p_cbeta [MPa abs]",
                title="chamber beta")
    axes[2].set(xlabel="time from the forward switch [s]", ylabel="p_calpha [MPa abs]",
                title="chamber alpha")
    for axis in axes:
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


# --- command ---------------------------------------------------------------------------------

def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in ("trace", "records",
                                                                    "models")}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _table(rows, columns):
    head = "| " + " | ".join(columns) + " |\n|" + "---|" * len(columns) + "\n"
    body = []
    for row in rows:
        cells = []
        for column in columns:
            value = row[column]
            cells.append(f"{value:.5g}" if isinstance(value, float) else str(value))
        body.append("| " + " | ".join(cells) + " |")
    return head + "\n".join(body)


def _run_command(plant, args, cases, spacings, figures, progress):
    """The grid study and the comparison the command asked for; their JSON document."""
    document = {}
    if not args.no_grid_study:
        study = grid_study(plant, cases=cases, spacings=spacings, supply=args.grid_supply,
                           use_cache=not args.no_cache, progress=progress)
        grid_figure(study, figures / f"unit_lines_grid_{args.grid_supply}.png",
                    case=cases[-1])
        document["grid_study"] = _strip(study)
        print(_table(study["rows"], ["case", "grid_spacing_m", "cells", "E_c_J",
                                     "E_c_error_pct", "E_c_supply_port_J",
                                     "E_c_supply_port_error_pct", "p_calpha_rms_diff_Pa",
                                     "forward_motion_time_s", "cpu_s"]))
        print(json.dumps(study["orders"], indent=1))
    if not args.no_comparison:
        result = comparison(plant, cases=cases, use_cache=not args.no_cache,
                            progress=progress)
        for case in cases:
            comparison_figure(result, figures / f"unit_lines_compare_{case}.png", case=case)
        document["comparison"] = _strip(result)
        print(_table(result["rows"], ["case", "model", "E_c_J", "E_c_vs_dtva_pct",
                                      "overestimation_pct",
                                      "E_c_supply_port_J", "E_c_supply_port_vs_dtva_pct",
                                      "forward_delay_s", "half_stroke_delay_s",
                                      "p_cbeta_max_diff_Pa", "p_cbeta_rms_diff_Pa",
                                      "p_cbeta_at_half_stroke_Pa",
                                      "residual_beta_pressure_Pa", "p_calpha_peak_Pa",
                                      "p_calpha_after_peak_min_Pa",
                                      "max_forward_velocity_m_s"]))
    return document


def main(argv=None):
    """``python -m pneumo_twin.studies.unit_lines_study [CONFIG] [--output DIR] ...``."""
    from pneumo_twin.commands.common import fail, load_plant_or_exit
    from pneumo_twin.config import default_config_path
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.studies.extended import parse_case_label

    parser = argparse.ArgumentParser(prog="python -m pneumo_twin.studies.unit_lines_study",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", help="plant YAML (default: config/plant.yaml)")
    parser.add_argument("--output", default="out/unit_lines", help="folder of JSON, figures")
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument("--no-grid-study", action="store_true")
    parser.add_argument("--no-comparison", action="store_true")
    parser.add_argument("--grid-supply", default="ideal", choices=("ideal", "extended"))
    parser.add_argument("--grid-spacings", default=",".join(f"{dx:g}" for dx in GRID_SPACINGS),
                        help="cell widths of the grid study [m], coarse to fine")
    parser.add_argument("--no-cache", action="store_true")
    args = parser.parse_args(argv)
    plant = load_plant_or_exit(args.config or default_config_path())
    cases = tuple(c.strip() for c in args.cases.split(",") if c.strip())
    try:
        for case in cases:
            parse_case_label(case)
        spacings = tuple(float(v) for v in args.grid_spacings.split(","))
    except (DomainError, ValueError) as error:
        fail(f"--cases / --grid-spacings: {error}")
    if not cases or len(spacings) < 3 or any(not 0 < dx <= 0.1 for dx in spacings):
        fail(f"--cases {args.cases!r} / --grid-spacings {args.grid_spacings!r}: need a case "
             "and at least three widths in (0, 0.1] m")
    out = Path(args.output)
    figures = out / "figures"
    started = time.perf_counter()

    def progress(done, total, record):
        print(f"[{time.perf_counter() - started:7.1f} s] {done}/{total} {record['label']} "
              f"{record['supply']} {1000 * record['grid_spacing']:g} mm "
              f"(cpu {record['cpu']:.1f} s, {record['cycles']} cycles)", flush=True)

    try:
        document = _run_command(plant, args, cases, spacings, figures, progress)
    except (DomainError, SimulationError) as error:
        fail(str(error))
    out.mkdir(parents=True, exist_ok=True)
    (out / "unit_lines.json").write_text(json.dumps(document, indent=1, default=str))
    print(f"wrote {out / 'unit_lines.json'} and {figures}/ in "
          f"{time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
