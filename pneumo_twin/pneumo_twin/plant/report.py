"""The report of a plant run: report.json and its plots, each written atomically.

Offers: report_data, write_report, published_totals.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from pneumo_twin.files import atomic_write

__all__ = ["report_data", "write_report", "published_totals"]

LEGEND_UNITS = 12
"""Most units whose curves the plots label in a legend (more would hide the curves)."""


def published_totals(monitor):
    """Messages published per topic by the plant's nodes: the sum of the ``published:<topic>``
    values of each node's last diagnostics status."""
    from pneumo_twin.nodes.diagnostics import PUBLISHED_PREFIX

    totals = {}
    for entry in monitor.diagnostics.values():
        for key, value in entry.get("values", {}).items():
            if key.startswith(PUBLISHED_PREFIX):
                topic = key[len(PUBLISHED_PREFIX):]
                totals[topic] = totals.get(topic, 0) + (_int(value) or 0)
    return totals


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def report_data(runner):
    """The report of a finished ``PlantRunner`` as a JSON-ready dict."""
    monitor = runner.monitor
    units = {}
    for key, rows in monitor.reports.items():
        machine, unit = key.split("/")
        diag = monitor.diagnostics.get(f"pneumo_twin/{machine}/{unit}/actuator", {})
        values = diag.get("values", {})
        units[key] = {
            "cycles": sorted(rows, key=lambda r: r["cycle_index"]),
            "max_lag_s": _float(values.get("max_lag")),
            "max_tick_delay_s": _float(values.get("max_tick_delay")),
            "overruns": _int(values.get("overruns")),
            "cumulative_mass_kg": _float(values.get("cumulative_mass")),
            "diagnostics_max_level": diag.get("max_level"),
        }
    return _clean({
        "plant": runner.plant.name, "config": runner.config_path,
        "mode": "processes" if runner.processes else "single-process",
        "layout": runner.layout,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(runner.started_wall)),
        "wall_time_s": time.time() - runner.started_wall,
        "stopped_by": runner.stop_reason,
        "accounting": runner.plant.accounting,
        "units": units,
        "machines": monitor.machine_energy,
        "plant_energy": monitor.plant_energy,
        "compressor": monitor.compressor,
        "diagnostics": {name: {"max_level": d["max_level"], "level": d["level"],
                               "message": d["message"], "problems": d["messages"][-20:],
                               "values": d.get("values", {})}
                        for name, d in monitor.diagnostics.items()},
        "process_cpu_s": runner.cpu_seconds, "process_wall_s": runner.cpu_wall,
        "supply_pressure": {key: {"time_s": times, "pressure_Pa": pressures}
                            for key, (times, pressures) in monitor.supply.items()},
        "held_supply_pressure": {key: {"time_s": times, "pressure_Pa": pressures}
                                 for key, (times, pressures) in monitor.held_supply.items()},
        "bag": (runner.recording.summary(published_totals(monitor))
                if runner.recording is not None else None),
    })


def _float(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _int(text):
    try:
        return int(text)
    except (TypeError, ValueError):
        return None


def write_report(runner, directory, plots=True):
    """Write report.json (and the PNG plots) into ``directory``, each atomically.

    Returns
    -------
    pathlib.Path
        The report.json path.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    data = report_data(runner)
    names = []
    if plots:
        names = _write_plots(data, directory)
    data["plots"] = names
    path = directory / "report.json"
    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(data, indent=1)))
    return path


def _write_plots(data, directory):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    units = data["units"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for key, unit in units.items():
        cycles = unit["cycles"]
        if not cycles:
            continue
        index = [c["cycle_index"] for c in cycles]
        line, = ax.plot(index, [c["energy"] for c in cycles], "o-", label=f"{key} E_c")
        ax.plot(index, [c["steady_state_energy"] for c in cycles], "--", color=line.get_color(),
                label=f"{key} E_ss")
    ax.set_xlabel("cycle")
    ax.set_ylabel("electrical energy per cycle [J]")
    ax.set_title(f"{data['plant']}: E_c per cycle ({data['accounting']}) and steady-state E_ss")
    ax.grid(True, alpha=0.3)
    if len(units) <= LEGEND_UNITS:
        ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_write(directory / "energy_per_cycle.png",
                  lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)
    written.append("energy_per_cycle.png")

    fig, ax = plt.subplots(figsize=(8, 4.5))
    supply, held = data["supply_pressure"], data["held_supply_pressure"]
    t0 = min((s["time_s"][0] for s in list(supply.values()) + list(held.values())
              if s["time_s"]), default=0.0)
    for key in supply:
        line = None
        if held[key]["time_s"]:
            line, = ax.plot([t - t0 for t in held[key]["time_s"]],
                            [p * 1e-5 for p in held[key]["pressure_Pa"]], lw=1.8,
                            label=f"{key} held by the unit")
        if supply[key]["time_s"]:
            ax.plot([t - t0 for t in supply[key]["time_s"]],
                    [p * 1e-5 for p in supply[key]["pressure_Pa"]], lw=0.5, alpha=0.35,
                    color=line.get_color() if line is not None else None,
                    label=f"{key} at the valve inlet")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("p_s [bar abs]")
    if data.get("layout") == "composed":
        what = "at each valve inlet, as the unit sees it (coupled as offline)"
    else:
        what = "thin: network at the valve inlet; thick: filtered, as the unit holds it"
    ax.set_title(f"{data['plant']}: supply pressure per unit ({what})", fontsize=9)
    ax.grid(True, alpha=0.3)
    if len(supply) <= LEGEND_UNITS:
        ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_write(directory / "supply_pressure.png",
                  lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)
    written.append("supply_pressure.png")
    return written
