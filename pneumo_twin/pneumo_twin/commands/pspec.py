"""``pneumo-twin pspec RECORD``: the compressor's specific power from a tank-filling record.

Reads a tank-filling CSV (``time_s``, ``tank_pressure_Pa`` absolute, ``electric_power_W``; see
:mod:`pneumo_twin.records`), applies the ISO 1217 tailoring of the paper's Eq. 25-30
(:mod:`pneumo_twin.physics.compressor`) and prints P_spec and e_m versus delivery pressure,
optionally at given pressures (``--at``) and as a PNG plot (``--plot``).

The tank volume and inlet conditions default to the record's ``# tank_volume_m3: ...``,
``# inlet_pressure_Pa: ...`` and ``# inlet_temperature_K: ...`` comments when present.
"""

import json

import numpy as np

from pneumo_twin.commands.common import bounded_int, fail
from pneumo_twin.errors import DomainError
from pneumo_twin.models.measured import specific_energy_problem
from pneumo_twin.physics.compressor import (DEFAULT_DEGREE, DEFAULT_WINDOW, SpecificPowerCurve,
                                            analyse_tank_filling)
from pneumo_twin.physics.constants import (STANDARD_AMBIENT_PRESSURE,
                                           STANDARD_AMBIENT_TEMPERATURE)
from pneumo_twin.physics.energy import JOULES_PER_KWH
from pneumo_twin.records import RecordError, read_tank_filling_record

__all__ = ["add_arguments", "run"]

MAX_POINTS = 10000
"""Most table rows of ``--points`` (a table beyond that is read by no one) [-]."""

_COLUMNS = [  # (key, header, unit of the table, factor from SI)
    ("delivery_pressure_Pa", "p [Pa abs]", 1.0),
    ("inlet_volume_flow_m3_per_s", "q_V1 [L/min]", 6e4),
    ("electric_power_W", "P_real [kW]", 1e-3),
    ("specific_power_J_per_m3", "P_spec [kJ/m^3]", 1e-3),
    ("specific_power_kWh_per_m3", "P_spec [kWh/m^3]", 1.0),
    ("specific_energy_J_per_kg", "e_m [kJ/kg]", 1e-3),
]


def add_arguments(parser):
    parser.add_argument("record", metavar="RECORD", help="tank-filling CSV record")
    parser.add_argument("--tank-volume", type=float, metavar="M3",
                        help="tank volume V [m^3] (default: the record's tank_volume_m3)")
    parser.add_argument("--inlet-pressure", type=float, metavar="PA",
                        help="compressor inlet pressure p_1 [Pa abs] (default: the record's "
                             "inlet_pressure_Pa, else 101325)")
    parser.add_argument("--inlet-temperature", type=float, metavar="K",
                        help="compressor inlet temperature T_1 [K] (default: the record's "
                             "inlet_temperature_K, else 293.15)")
    parser.add_argument("--tank-temperature", type=float, metavar="K",
                        help="tank air temperature T_a [K] of Eq. 27 (default: T_1)")
    parser.add_argument("--window", type=float, default=DEFAULT_WINDOW, metavar="S",
                        help=f"sliding regression window for dp/dt [s] (default "
                             f"{DEFAULT_WINDOW:g})")
    parser.add_argument("--degree", type=bounded_int(1, 4), default=DEFAULT_DEGREE,
                        help=f"degree of the fitted polynomials, 1-4 (default {DEFAULT_DEGREE})")
    parser.add_argument("--points", type=bounded_int(2, MAX_POINTS), default=10,
                        help=f"table rows evenly spaced over the measured range, 2 to "
                             f"{MAX_POINTS} (default 10)")
    parser.add_argument("--at", type=float, action="append", metavar="PA",
                        help="delivery pressure [Pa abs] to evaluate instead; repeatable")
    parser.add_argument("--plot", metavar="PNG", help="write a plot of the record and the curve")
    parser.add_argument("--format", choices=("table", "json", "csv"), default="table")


def _setting(value, record, key, default, name):
    if value is not None:
        return value, "option"
    from_record = record.metadata_float(key)
    if from_record is not None:
        return from_record, "record"
    if default is None:
        fail(f"{record.path}: no {key} comment in the record; give {name}")
    return default, "default"


def plot_format_problem(path):
    """Why matplotlib cannot write a plot to ``path`` (its extension), or None."""
    from pathlib import Path

    try:
        import matplotlib
    except ImportError:
        return "--plot needs matplotlib (pip install matplotlib)"
    matplotlib.use("Agg")
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    extension = Path(path).suffix.lower().lstrip(".")
    if extension not in formats:
        shown = f".{extension}" if extension else "(no extension)"
        return (f"--plot {path}: unsupported image format {shown}; use one of "
                f"{', '.join('.' + f for f in sorted(formats))}")
    return None


def run(args):
    if args.plot:
        problem = plot_format_problem(args.plot)
        if problem:
            fail(problem)
    try:
        record = read_tank_filling_record(args.record)
        volume, volume_from = _setting(args.tank_volume, record, "tank_volume_m3", None,
                                       "--tank-volume")
        p1, _ = _setting(args.inlet_pressure, record, "inlet_pressure_Pa",
                         STANDARD_AMBIENT_PRESSURE, "--inlet-pressure")
        t1, _ = _setting(args.inlet_temperature, record, "inlet_temperature_K",
                         STANDARD_AMBIENT_TEMPERATURE, "--inlet-temperature")
        analysis = analyse_tank_filling(record["time"], record["tank_pressure"],
                                        record["electric_power"], volume, inlet_pressure=p1,
                                        inlet_temperature=t1,
                                        tank_temperature=args.tank_temperature,
                                        window=args.window)
        curve = SpecificPowerCurve.fit(analysis, degree=args.degree,
                                       source=f"the record {record.path}")
        pressures = (np.asarray(args.at, dtype=float) if args.at else
                     np.linspace(*curve.pressure_range, args.points))
        rows = _rows(curve, pressures)
        for row in rows:
            reason = specific_energy_problem(row["specific_energy_J_per_kg"],
                                             row["delivery_pressure_Pa"], p1, t1)
            if reason:
                hint = "--tank-volume" if volume_from == "option" else "the record's tank_volume_m3"
                raise DomainError("e_m", row["specific_energy_J_per_kg"],
                                  f"{reason} at {row['delivery_pressure_Pa']:g} Pa abs; check "
                                  f"{hint} ({volume:g} m^3) and the record's units")
    except (RecordError, DomainError) as error:
        fail(error)
    summary = {
        "record": record.path, "samples": len(record), "points": int(analysis.time.size),
        "tank_volume_m3": volume, "tank_volume_from": volume_from,
        "inlet_pressure_Pa": p1, "inlet_temperature_K": t1,
        "tank_temperature_K": args.tank_temperature if args.tank_temperature else t1,
        "inlet_density_kg_per_m3": curve.inlet_density, "window_s": args.window,
        "degree": args.degree, "pressure_range_Pa": list(curve.pressure_range),
        "fit_residual_rms": curve.residual_rms, "fit_residual_max": curve.residual_max,
    }
    if args.plot:
        try:
            _plot(args.plot, record, curve)
        except OSError as error:
            fail(f"{args.plot}: cannot write the plot: {error.strerror or error}")
    if args.format == "json":
        print(json.dumps({**summary, "curve": rows}, indent=2))
    elif args.format == "csv":
        print(",".join(key for key, _, _ in _COLUMNS))
        for row in rows:
            print(",".join(f"{row[key]:.6g}" for key, _, _ in _COLUMNS))
    else:
        _print_table(summary, rows)
    return 0


def _rows(curve, pressures):
    p_spec = np.atleast_1d(curve.specific_power(pressures))
    e_m = np.atleast_1d(curve.specific_energy(pressures))
    q = np.atleast_1d(curve.inlet_volume_flow(pressures))
    power = np.atleast_1d(curve.electric_power(pressures))
    return [{"delivery_pressure_Pa": float(p), "inlet_volume_flow_m3_per_s": float(qi),
             "electric_power_W": float(w), "specific_power_J_per_m3": float(s),
             "specific_power_kWh_per_m3": float(s) / JOULES_PER_KWH,
             "specific_energy_J_per_kg": float(e)}
            for p, qi, w, s, e in zip(np.atleast_1d(pressures), q, power, p_spec, e_m)]


def _print_table(summary, rows):
    low, high = summary["pressure_range_Pa"]
    print(f"tank-filling record {summary['record']}: {summary['samples']} samples, "
          f"{summary['points']} analysed (window {summary['window_s']:g} s)")
    print(f"tank {summary['tank_volume_m3']:g} m^3 ({summary['tank_volume_from']}), inlet "
          f"{summary['inlet_pressure_Pa']:g} Pa abs, {summary['inlet_temperature_K']:g} K "
          f"(rho_1 = {summary['inlet_density_kg_per_m3']:.4f} kg/m^3), tank air "
          f"{summary['tank_temperature_K']:g} K")
    print(f"measured delivery range {low:.6g} .. {high:.6g} Pa abs; degree-{summary['degree']} "
          f"fit residual {100 * summary['fit_residual_rms']:.2f} % rms, "
          f"{100 * summary['fit_residual_max']:.2f} % max")
    headers = [header for _, header, _ in _COLUMNS]
    widths = [max(len(h), 10) for h in headers]
    print("  ".join(h.rjust(w) for h, w in zip(headers, widths)))
    for row in rows:
        cells = []
        for (key, _, factor), width in zip(_COLUMNS, widths):
            value = row[key] * factor
            cells.append((f"{value:.0f}" if key == "delivery_pressure_Pa" else
                          f"{value:.4f}" if key == "specific_power_kWh_per_m3" else
                          f"{value:.2f}").rjust(width))
        print("  ".join(cells))


def _plot(path, record, curve):
    import matplotlib.pyplot as plt

    analysis = curve.analysis
    fig, (ax_record, ax_curve) = plt.subplots(2, 1, figsize=(8, 8), constrained_layout=True)
    ax_record.plot(record["time"], record["tank_pressure"] / 1e6, ".", ms=2, color="tab:blue",
                   label="tank pressure")
    ax_record.set_xlabel("time t [s]")
    ax_record.set_ylabel("tank pressure p [MPa abs]", color="tab:blue")
    ax_power = ax_record.twinx()
    ax_power.plot(record["time"], record["electric_power"] / 1e3, ".", ms=2, color="tab:red",
                  label="electric power")
    ax_power.set_ylabel("electric power P_real [kW]", color="tab:red")
    ax_record.set_title("tank-filling record")

    p = np.linspace(*curve.pressure_range, 200)
    ax_curve.plot(analysis.delivery_pressure / 1e6, analysis.specific_power / 1e3, ".", ms=3,
                  color="0.6", label=f"Eq. 25-29, {analysis.window:g} s window")
    ax_curve.plot(p / 1e6, curve.specific_power(p) / 1e3, "-", color="k",
                  label=f"fit (residual {100 * curve.residual_rms:.2f} % rms)")
    ax_curve.set_xlabel("delivery pressure p [MPa abs]")
    ax_curve.set_ylabel("specific power P_spec [kJ/m^3]")
    rho1 = curve.inlet_density
    secondary = ax_curve.secondary_yaxis("right", functions=(lambda s: s / rho1,
                                                             lambda e: e * rho1))
    secondary.set_ylabel("specific energy e_m [kJ/kg]")
    ax_curve.set_title("ISO 1217 specific power at inlet conditions")
    ax_curve.legend(loc="upper left")
    ax_curve.grid(True, alpha=0.3)
    fig.savefig(path, dpi=120)
    plt.close(fig)
