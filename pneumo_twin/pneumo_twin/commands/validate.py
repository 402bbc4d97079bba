"""``pneumo-twin validate [CONFIG] --unit [MACHINE/]UNIT RECORD``: a unit's model against a record.

Paper Section 2.3: the unit is simulated with the record's valve switches and its measured
supply pressure p_s as a time-varying boundary condition, once per heat model (``--heat``,
default ``isothermal,adiabatic``, the paper's two limits; ``convective:H`` with H in
W/(m^2 K) too), and compared with the recorded x, p_c,alpha and p_c,beta. Prints the paper's
Table 1 per heat model (t_es error, x_rms [% of the stroke], p_c,alpha,rms and p_c,beta,rms
[% of the full measured range of the chamber pressures]; definitions in docs/records.md), the
time to end-stop of
every motion, the air mass per cycle simulated against the record's own (when it has a flow
column), and the timing; writes overlay plots (measured against simulated x, p_alpha,
p_beta) and ``validation.json`` to ``--output`` (default ``out/validate/``).
"""

import json
import math
import os
import time

from pneumo_twin.commands.common import add_config_argument, fail, load_plant_or_exit

__all__ = ["add_arguments", "run", "resolve_record_unit", "plot_overlay"]


def add_arguments(parser):
    add_config_argument(parser)
    parser.add_argument("record", metavar="RECORD",
                        help="unit record CSV (time, valve_command, position, chamber and "
                             "supply pressures; docs/records.md)")
    parser.add_argument("--unit", required=True, metavar="[MACHINE/]UNIT",
                        help="the actuation unit the record was taken on")
    parser.add_argument("--heat", default="isothermal,adiabatic",
                        help="heat models, comma separated: isothermal, adiabatic, "
                             "convective:H (default: isothermal,adiabatic)")
    parser.add_argument("--output", default=os.path.join("out", "validate"), metavar="DIR",
                        help="folder for plots and validation.json (default: out/validate)")
    parser.add_argument("--no-plot", action="store_true", help="write no plots")


def resolve_record_unit(args):
    """(plant, machine, resolved unit, record) for ``args.config``, ``--unit`` and RECORD;
    exits with one line for a bad plant, unit or record."""
    from pneumo_twin.config import ConfigError, unit_by_name
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.models.throttle_target import resolve_unit
    from pneumo_twin.models.unit_record import read_unit_record
    from pneumo_twin.records import RecordError

    plant = load_plant_or_exit(args.config)
    machine_name, _, unit_name = args.unit.rpartition("/")
    try:
        machine, unit = unit_by_name(plant, unit_name)
    except ConfigError as error:
        fail(error)
    if machine_name and machine.name != machine_name:
        matches = [m for m in plant.machines if m.name == machine_name]
        if not matches:
            fail(f"--unit {args.unit}: no machine named {machine_name!r}; the plant has: "
                 f"{', '.join(m.name for m in plant.machines)}")
        machine = matches[0]
        found = [u for u in machine.units if u.name == unit_name]
        if not found:
            fail(f"--unit {args.unit}: machine {machine_name!r} has no unit {unit_name!r}")
        unit = found[0]
    try:
        record = read_unit_record(args.record, ambient_pressure=plant.ambient.pressure,
                                  stroke=unit.stroke)
    except RecordError as error:
        fail(error)
    try:
        unit = resolve_unit(unit, plant.ambient, supply_pressure=machine.supply_pressure,
                            supply_temperature=machine.supply_temperature)
    except (DomainError, SimulationError) as error:
        fail(f"{args.unit}: {error}")
    return plant, machine, unit, record


def _heats(text):
    heats = [item.strip() for item in text.split(",") if item.strip()]
    if not heats:
        fail(f"--heat = {text!r}: must name at least one heat model")
    return heats


def plot_overlay(path, record, replays, title):
    """Measured against simulated x, p_c,alpha and p_c,beta, one line per replay label.

    ``replays`` maps a label to a Replay; pressures are plotted in bar(g) against the
    record's p_a, x in mm, time from the first sample.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = record.time - record.time[0]
    ambient = record.ambient_pressure
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True, constrained_layout=True)
    series = (("position", 1e3, "x [mm]"),
              ("chamber_pressure_alpha", 1e-5, "p_c,alpha [bar(g)]"),
              ("chamber_pressure_beta", 1e-5, "p_c,beta [bar(g)]"))
    for ax, (name, factor, label) in zip(axes, series):
        offset = 0.0 if name == "position" else ambient
        ax.plot(t, (getattr(record, name) - offset) * factor, color="0.3", lw=2.5,
                alpha=0.5, label="measured")
        for key, replay in replays.items():
            ax.plot(t, (getattr(replay, name) - offset) * factor, lw=1.0, label=key)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[1].plot(t, (record.supply_pressure - ambient) * 1e-5, color="0.6", lw=0.6,
                 label="p_s measured")
    axes[0].legend(loc="best", fontsize=8)
    axes[1].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time from the first sample [s]")
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args):
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.models.record_replay import (cycle_air_masses, modelling_errors,
                                                  replay_record, with_heat_exchange)

    started, cpu_started = time.perf_counter(), time.process_time()
    plant, machine, unit, record = resolve_record_unit(args)
    loaded = time.perf_counter() - started
    heats = _heats(args.heat)
    for heat in heats:
        try:
            with_heat_exchange(unit, heat)
        except DomainError as error:
            fail(f"--heat: {error}")
    print(f"record {record.path}: {len(record)} samples over {record.duration:.3f} s "
          f"(median period {record.sample_period * 1e3:.3g} ms), "
          f"{record.switch_times.size} valve switches; unit {machine.name}/{unit.name}, "
          f"stroke {unit.stroke * 1e3:.1f} mm")
    replays, table = {}, {}
    for heat in heats:
        try:
            replay = replay_record(unit, record, plant.ambient, heat=heat,
                                   supply_temperature=machine.supply_temperature)
        except (DomainError, SimulationError) as error:
            fail(f"{args.unit} ({heat}): {error}")
        replays[heat] = replay
        table[heat] = modelling_errors(record, replay, unit.stroke)
    print()
    print("Table 1 (paper Section 2.3): modelling errors [%]")
    print(f"{'heat exchange':<16} {'t_es':>8} {'x_rms':>8} {'p_ca,rms':>9} {'p_cb,rms':>9}"
          f"   (t_es: 100 (t_exp - t_sim) / t_exp; x: % of stroke; p: % of measured range)")
    for heat, errors in table.items():
        print(f"{heat:<16} {errors.time_to_end_stop_pct:>8.2f} {errors.position_rms_pct:>8.2f} "
              f"{errors.chamber_pressure_alpha_rms_pct:>9.2f} "
              f"{errors.chamber_pressure_beta_rms_pct:>9.2f}")
    first = next(iter(table.values()))
    print(f"full range of the measured chamber pressures: {first.pressure_range / 1e5:.3f} bar")
    print()
    print("time to end-stop per motion [ms]: measured, then simulated per heat model")
    for index, motion in enumerate(first.motions):
        simulated = "  ".join(f"{heat} {_ms(errors.motions[index].simulated)}"
                              for heat, errors in table.items())
        print(f"  {motion.direction:<8} switch at {motion.switch_time:8.4f} s: measured "
              f"{_ms(motion.measured)}; {simulated}")
    masses = {}
    for heat, replay in replays.items():
        starts, measured, simulated = cycle_air_masses(record, replay)
        masses[heat] = (starts, measured, simulated)
    starts, measured, _ = next(iter(masses.values()))
    if starts.size:
        print()
        print("air mass per cycle at the supply port [g]: record's own flow column, then "
              "simulated")
        for k, start in enumerate(starts):
            own = "no flow column" if math.isnan(measured[k]) else f"{measured[k] * 1e3:.4f}"
            sims = "  ".join(f"{heat} {masses[heat][2][k] * 1e3:.4f}" for heat in masses)
            print(f"  cycle {k + 1} from {start:.4f} s: record {own}; {sims}")
    else:
        print("air mass per cycle: the record holds no complete cycle (two forward switches)")
    os.makedirs(args.output, exist_ok=True)
    document = {
        "record": record.path, "unit": f"{machine.name}/{unit.name}", "samples": len(record),
        "stroke_m": unit.stroke,
        "table_1": {heat: errors.as_dict() for heat, errors in table.items()},
        "motions": {heat: [{"direction": m.direction, "switch_time_s": m.switch_time,
                            "t_es_measured_s": _json(m.measured),
                            "t_es_simulated_s": _json(m.simulated)}
                           for m in errors.motions] for heat, errors in table.items()},
        "cycle_air_mass_kg": {heat: {"start_s": s.tolist(),
                                     "record": [_json(v) for v in m],
                                     "simulated": sim.tolist()}
                              for heat, (s, m, sim) in masses.items()},
        "replay_seconds": {heat: replay.elapsed for heat, replay in replays.items()},
    }
    with open(os.path.join(args.output, "validation.json"), "w", encoding="utf-8") as out:
        json.dump(document, out, indent=1)
    written = ["validation.json"]
    if not args.no_plot:
        plot_overlay(os.path.join(args.output, "overlay.png"), record, replays,
                     f"{os.path.basename(record.path)}: unit {unit.name}, recorded p_s as "
                     f"boundary condition")
        written.append("overlay.png")
    total = time.perf_counter() - started
    print()
    print(f"wrote {', '.join(os.path.join(args.output, name) for name in written)}")
    print(f"timing: {total:.2f} s total, {time.process_time() - cpu_started:.2f} s CPU "
          f"(plant, record and target resolution {loaded:.2f} s; "
          + ", ".join(f"{heat} replay {replay.elapsed:.2f} s" for heat, replay in
                      replays.items()) + ")")
    return 0


def _ms(value):
    return "  n/a " if not math.isfinite(value) else f"{value * 1e3:6.1f}"


def _json(value):
    return None if not math.isfinite(value) else float(value)
