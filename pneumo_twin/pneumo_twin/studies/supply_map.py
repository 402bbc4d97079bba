"""When does the supply matter? The extended model against DTVA over the supply's parameters.

Offers
------
MAP_REGULATOR_CONDUCTANCES, MAP_SUPPLY_BORES, MAP_VESSEL_VOLUMES, MAP_GRID_SPACING, MAP_CASE
    The axes of the map: the regulator's sonic conductance (1e-9 to 1e-6 m^3/(s Pa)), the
    supply-pipe bore (4 to 12 mm) and the vessel volume (0 to 20 L), each varied alone around
    the plant's machine, on a 40 mm pipe grid, for one case (A_331 by default).
NO_VESSEL_VOLUME
    The volume that stands for "no vessel" (a 10 mL junction between the two pipes) [m^3].
supply_conductance, supply_conductance_ratio, DTVA_ERROR_LIMIT_PCT
    Re-exported from :mod:`pneumo_twin.models.supply_network`: the supply's sonic conductance
    seen from the valve (regulator and supply pipe's choked end in series) and its ratio to
    the directional valve's; the DTVA error the assessment warns about.
map_points, run_supply_map
    The map's specs and their runs (through :func:`~pneumo_twin.studies.extended.run_extended`:
    the extended study's cache, the runner's warm process pool, progress) with, per point,
    E_c of the extended model, of DTVA (the sweep's run of the case, constant p_s) and
    E_ss: the steady-state method's overestimation and DTVA's error.
supply_map_figure, supply_ratio_figure
    The two trends over each axis; DTVA's error over the conductance ratio (the rule of thumb).
map_markdown
    The map as a Markdown table.
MAP_2D_REGULATOR_CONDUCTANCES, MAP_2D_SUPPLY_BORES, map_2d_points, run_supply_map_2d,
supply_map_2d_figure, map_2d_markdown
    The two-axis map: a weak regulator combined with a narrow supply pipe (every pair), its
    figure and table.

The trends the physics predicts (tested): a supply starved far below the valve's demand (weak
regulator, narrow pipe, no vessel) lowers the chamber pressures during the strokes, so the
strokes get longer (the forward motion time rises) and, with the chambers filled to a lower
pressure when the valve switches, the air per cycle and E_c fall; the steady-state method,
which counts the nominal p_s, then overestimates more. A stiff supply (strong regulator, wide
pipe, large vessel) tends to DTVA.

All pressures absolute [Pa]; SI units. The core never prints.
"""

from __future__ import annotations

import dataclasses

from pneumo_twin.errors import DomainError
from pneumo_twin.models.supply_network import (DTVA_ERROR_LIMIT_PCT, supply_conductance,
                                               supply_conductance_ratio)
from pneumo_twin.studies import extended

__all__ = ["MAP_REGULATOR_CONDUCTANCES", "MAP_SUPPLY_BORES", "MAP_VESSEL_VOLUMES",
           "MAP_GRID_SPACING", "MAP_CASE", "NO_VESSEL_VOLUME", "DTVA_ERROR_LIMIT_PCT",
           "MAP_2D_REGULATOR_CONDUCTANCES", "MAP_2D_SUPPLY_BORES", "TWO_AXES",
           "supply_conductance", "supply_conductance_ratio", "map_points", "run_supply_map",
           "map_2d_points", "run_supply_map_2d", "supply_map_figure", "supply_ratio_figure",
           "supply_map_2d_figure", "map_markdown", "map_2d_markdown"]

MAP_REGULATOR_CONDUCTANCES = (1e-9, 1e-8, 3e-8, 1e-7, 1e-6)
"""Regulator sonic conductances of the map [m^3/(s Pa)]."""

MAP_SUPPLY_BORES = (0.004, 0.006, 0.008, 0.012)
"""Supply-pipe inner diameters of the map [m]."""

NO_VESSEL_VOLUME = 1e-5
"""The vessel volume standing for "no vessel": a 10 mL junction of the two pipes [m^3]."""

MAP_VESSEL_VOLUMES = (NO_VESSEL_VOLUME, 2e-3, 9.6e-3, 20e-3)
"""Vessel volumes of the map [m^3] (0, 2, 9.6 and 20 L)."""

MAP_GRID_SPACING = 0.04
"""Pipe grid of the map [m]: the live grid, within 0.32 % of 5 mm on the default plant."""

MAP_CASE = "A_331"
"""The map's case: the most dynamic of the Section 4.2 cases."""

MAP_2D_REGULATOR_CONDUCTANCES = (1e-9, 3e-9, 1e-8, 1e-7)
"""Regulator sonic conductances of the two-axis map [m^3/(s Pa)]."""

MAP_2D_SUPPLY_BORES = (0.004, 0.006, 0.008)
"""Supply-pipe bores of the two-axis map [m]: narrow (chokes) to the plant's."""

TWO_AXES = "regulator_conductance_and_supply_bore"
"""The ``axis`` of a two-axis map row."""

_AXES = ("regulator_conductance", "supply_bore", "vessel_volume")


def _varied(machine, axis, value):
    if axis == "regulator_conductance":
        return dataclasses.replace(machine, regulator=dataclasses.replace(
            machine.regulator, sonic_conductance=float(value)))
    if axis == "supply_bore":
        units = tuple(dataclasses.replace(u, supply_pipe=dataclasses.replace(
            u.supply_pipe, inner_diameter=float(value))) for u in machine.units)
        return dataclasses.replace(machine, units=units)
    if axis == "vessel_volume":
        return dataclasses.replace(machine, vessel=dataclasses.replace(
            machine.vessel, volume=float(value)))
    raise DomainError("axis", axis, "one of " + ", ".join(_AXES))


def map_points(plant, case=MAP_CASE, *, regulator_conductances=MAP_REGULATOR_CONDUCTANCES,
               supply_bores=MAP_SUPPLY_BORES, vessel_volumes=MAP_VESSEL_VOLUMES,
               grid_spacing=MAP_GRID_SPACING, **options):
    """``[(axis, value, ExtendedSpec)]``: each axis varied alone around the plant's machine.

    Parameters
    ----------
    plant : Plant
    case : str
        Paper work cycle.
    regulator_conductances, supply_bores, vessel_volumes : sequence of float
        Axis values [m^3/(s Pa)], [m], [m^3].
    grid_spacing : float
        Pipe grid [m].
    **options
        Further :class:`~pneumo_twin.studies.extended.ExtendedSpec` fields.
    """
    cycle = extended.parse_case_label(case)
    (_, base), = extended.extended_specs(plant, [cycle], grid_spacing=grid_spacing,
                                        trace=False, **options)
    points = []
    for axis, values in zip(_AXES, (regulator_conductances, supply_bores, vessel_volumes)):
        for value in values:
            machine = _varied(base.machine, axis, value)
            one = dataclasses.replace(base.plant, machines=(machine,))
            points.append((axis, float(value), dataclasses.replace(base, plant=one)))
    return points


def run_supply_map(plant, case=MAP_CASE, *, accounting="chamber_beta_discharge",
                   specific_energy=None, cache_dir=extended.DEFAULT_CACHE_DIR,
                   dtva_cache_dir=extended.SWEEP_CACHE_DIR, use_cache=True, workers=None,
                   progress=None, **options):
    """Run the map; one row per point.

    Parameters
    ----------
    plant : Plant
    case : str
    accounting : {"chamber_beta_discharge", "supply_port"}
    specific_energy : float, optional
        e_m [J/kg]; default the plant's compressor at p_d.
    cache_dir, dtva_cache_dir, use_cache, workers, progress
        As :func:`~pneumo_twin.studies.extended.run_comparison`.
    **options
        :func:`map_points` keywords.

    Returns
    -------
    rows : list of dict
        Per point: ``axis``, ``value``, ``conductance_ratio`` [-], the comparison row's
        ``E_c_extended_J``, ``E_c_dtva_J``, ``E_ss_J``, ``overestimation_pct``,
        ``dtva_error_pct`` (= 100 (E_c_DTVA - E_c_extended) / E_c_extended),
        ``forward_motion_time_extended_s``, ``forward_motion_time_dtva_s``, ``p_s_min_Pa``,
        ``vessel_pressure_min_Pa``, ``periodic``, ``cycles_extended``.
    stats : dict
        :func:`~pneumo_twin.studies.extended.run_extended` stats.
    """
    points = map_points(plant, case, **options)
    return _run_points(plant, case, points, accounting=accounting,
                       specific_energy=specific_energy, cache_dir=cache_dir,
                       dtva_cache_dir=dtva_cache_dir, use_cache=use_cache, workers=workers,
                       progress=progress)


def map_2d_points(plant, case=MAP_CASE, *, regulator_conductances=MAP_2D_REGULATOR_CONDUCTANCES,
                  supply_bores=MAP_2D_SUPPLY_BORES, grid_spacing=MAP_GRID_SPACING, **options):
    """``[(axis, (conductance, bore), ExtendedSpec)]``: every regulator conductance combined
    with every supply-pipe bore, the rest of the plant's machine kept.

    Parameters
    ----------
    plant : Plant
    case : str
    regulator_conductances, supply_bores : sequence of float
        [m^3/(s Pa)], [m].
    grid_spacing : float
        Pipe grid [m].
    **options
        Further :class:`~pneumo_twin.studies.extended.ExtendedSpec` fields.
    """
    cycle = extended.parse_case_label(case)
    (_, base), = extended.extended_specs(plant, [cycle], grid_spacing=grid_spacing,
                                        trace=False, **options)
    points = []
    for bore in supply_bores:
        for conductance in regulator_conductances:
            machine = _varied(_varied(base.machine, "supply_bore", bore),
                              "regulator_conductance", conductance)
            one = dataclasses.replace(base.plant, machines=(machine,))
            points.append((TWO_AXES, (float(conductance), float(bore)),
                           dataclasses.replace(base, plant=one)))
    return points


def run_supply_map_2d(plant, case=MAP_CASE, *, accounting="chamber_beta_discharge",
                      specific_energy=None, cache_dir=extended.DEFAULT_CACHE_DIR,
                      dtva_cache_dir=extended.SWEEP_CACHE_DIR, use_cache=True, workers=None,
                      progress=None, **options):
    """Run the two-axis map (regulator conductance x supply bore); one row per point.

    Parameters and returns as :func:`run_supply_map` (``**options``: :func:`map_2d_points`
    keywords); each row's ``value`` is the regulator conductance [m^3/(s Pa)] and its
    ``supply_bore`` the bore [m].
    """
    points = map_2d_points(plant, case, **options)
    rows, stats = _run_points(plant, case, points, accounting=accounting,
                              specific_energy=specific_energy, cache_dir=cache_dir,
                              dtva_cache_dir=dtva_cache_dir, use_cache=use_cache,
                              workers=workers, progress=progress)
    for row, (_, (conductance, bore), _) in zip(rows, points):
        row["value"], row["supply_bore"] = conductance, bore
    return rows, stats


def _run_points(plant, case, points, *, accounting, specific_energy, cache_dir,
                dtva_cache_dir, use_cache, workers, progress):
    from pneumo_twin.studies.paper_sweep import specific_energy_of

    cycle = extended.parse_case_label(case)
    if specific_energy is None:
        specific_energy = specific_energy_of(plant)
    dtva, _ = extended.dtva_records(plant, [cycle], dtva_cache_dir, use_cache, workers)
    records, stats = extended.run_extended([spec for _, _, spec in points],
                                           cache_dir=cache_dir, use_cache=use_cache,
                                           workers=workers, progress=progress)
    extended.raise_failures(records + [dict(dtva[0], label=case)])
    rows = []
    for (axis, value, spec), record in zip(points, records):
        row = extended.comparison_row(cycle, record, dtva[0], accounting=accounting,
                                      specific_energy=specific_energy,
                                      supply_pressure=spec.machine.supply_pressure)
        unit = spec.machine.units[0]
        rows.append({
            "axis": axis, "value": value,
            "conductance_ratio": supply_conductance_ratio(spec.machine, unit),
            "dtva_error_pct": 100.0 * (row["E_c_dtva_J"] - row["E_c_extended_J"])
            / row["E_c_extended_J"],
            **{key: row[key] for key in (
                "E_c_extended_J", "E_c_dtva_J", "E_ss_J", "overestimation_pct",
                "overestimation_dtva_pct", "forward_motion_time_extended_s",
                "forward_motion_time_dtva_s", "p_s_min_Pa", "vessel_pressure_min_Pa",
                "periodic", "cycles_extended", "v_p_simulated_extended_m_s")}})
    return rows, stats


_AXIS_LABELS = {"regulator_conductance": ("regulator sonic conductance [m$^3$/(s Pa)]", 1.0,
                                          True),
                "supply_bore": ("supply-pipe bore [mm]", 1e3, False),
                "vessel_volume": ("vessel volume [L]", 1e3, False)}


def supply_map_figure(rows, path, *, defaults=None):
    """Overestimation of the steady-state method and DTVA's error over each axis (PNG).

    Parameters
    ----------
    rows : list of dict
        :func:`run_supply_map` rows.
    path : path
        The PNG to write.
    defaults : dict, optional
        Axis -> the plant's value, marked on each panel.

    Returns
    -------
    pathlib.Path
    """
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    for ax, axis in zip(axes, _AXES):
        label, scale, log = _AXIS_LABELS[axis]
        chosen = sorted((r for r in rows if r["axis"] == axis), key=lambda r: r["value"])
        x = [r["value"] * scale for r in chosen]
        ax.plot(x, [r["overestimation_pct"] for r in chosen], "o-", color="#c0392b",
                label="steady-state overestimation vs extended")
        ax.plot(x, [r["dtva_error_pct"] for r in chosen], "s-", color="#2471a3",
                label="DTVA error vs extended")
        ax.axhline(DTVA_ERROR_LIMIT_PCT, color="#2471a3", lw=0.8, ls=":")
        ax.axhline(0.0, color="0.5", lw=0.6)
        if defaults and axis in defaults:
            ax.axvline(defaults[axis] * scale, color="0.4", lw=0.8, ls="--")
        if log:
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("E_c error [%] (of the extended model's E_c)")
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle("When does the supply matter? (each axis varied alone; dashed: the plant's "
                 "value; dotted: the 5 % warning)", fontsize=10)
    return _save(fig, path)


def supply_ratio_figure(rows, path):
    """DTVA's error and the overestimation over ``C_supply / C_valve`` for every point (PNG)."""
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    markers = {"regulator_conductance": "o", "supply_bore": "s", "vessel_volume": "^"}
    for axis in _AXES:
        chosen = [r for r in rows if r["axis"] == axis]
        ax.scatter([r["conductance_ratio"] for r in chosen],
                   [r["dtva_error_pct"] for r in chosen], marker=markers[axis],
                   label=f"DTVA error, {axis.replace('_', ' ')} varied")
    ax.axhline(DTVA_ERROR_LIMIT_PCT, color="0.3", lw=0.8, ls=":")
    ax.axhline(-DTVA_ERROR_LIMIT_PCT, color="0.3", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlabel("C_supply / C_valve [-] (regulator and supply pipe in series)")
    ax.set_ylabel("DTVA error in E_c [%]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def map_markdown(rows):
    """The map as a Markdown table."""
    lines = ["| varied | value | C_supply / C_valve | E_c extended [J] | E_c DTVA [J] | "
             "DTVA error [%] | overestimation [%] | forward stroke ext / DTVA [s] | "
             "p_s min [MPa] | vessel min [MPa] | periodic |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        label, scale, log = _AXIS_LABELS[r["axis"]]
        value = f"{r['value']:.0e}" if log else f"{r['value'] * scale:g}"
        lines.append(
            f"| {r['axis'].replace('_', ' ')} | {value} | {r['conductance_ratio']:.3g} | "
            f"{r['E_c_extended_J']:.1f} | {r['E_c_dtva_J']:.1f} | {r['dtva_error_pct']:+.2f} | "
            f"{r['overestimation_pct']:+.2f} | {r['forward_motion_time_extended_s']:.3f} / "
            f"{r['forward_motion_time_dtva_s']:.3f} | {r['p_s_min_Pa'] / 1e6:.3f} | "
            f"{r['vessel_pressure_min_Pa'] / 1e6:.3f} | "
            f"{'yes' if r['periodic'] else 'no'} ({r['cycles_extended']}) |")
    return "\n".join(lines)


def supply_map_2d_figure(rows, path):
    """The two-axis map: DTVA's error, the overestimation and the forward stroke over the
    regulator conductance, one line per supply bore; DTVA's error over ``C_supply / C_valve``
    (PNG)."""
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.2))
    bores = sorted({r["supply_bore"] for r in rows})
    colors = ("#c0392b", "#e67e22", "#2471a3", "#27ae60", "#8e44ad")
    for n, bore in enumerate(bores):
        chosen = sorted((r for r in rows if r["supply_bore"] == bore), key=lambda r: r["value"])
        c = [r["value"] for r in chosen]
        style = dict(color=colors[n % len(colors)], marker="o", label=f"{1e3 * bore:g} mm")
        axes[0].plot(c, [r["dtva_error_pct"] for r in chosen], **style)
        axes[1].plot(c, [r["overestimation_pct"] for r in chosen], **style)
        axes[2].plot(c, [r["forward_motion_time_extended_s"] for r in chosen], **style)
        axes[3].plot([r["conductance_ratio"] for r in chosen],
                     [r["dtva_error_pct"] for r in chosen], ls="none", **style)
    dtva_stroke = rows[0]["forward_motion_time_dtva_s"]
    axes[2].axhline(dtva_stroke, color="0.4", ls="--", lw=0.8, label="DTVA")
    axes[2].set_ylim(min(0.99 * dtva_stroke, axes[2].get_ylim()[0]), axes[2].get_ylim()[1])
    for ax, label in zip(axes, ("DTVA error vs extended [%]",
                                "steady-state overestimation vs extended [%]",
                                "forward stroke, extended [s]", "DTVA error vs extended [%]")):
        ax.set_xscale("log")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[:3]:
        ax.set_xlabel("regulator sonic conductance [m$^3$/(s Pa)]")
    axes[3].set_xlabel("C_supply / C_valve [-] (regulator and pipe in series)")
    for ax in (axes[0], axes[3]):
        ax.axhline(DTVA_ERROR_LIMIT_PCT, color="0.3", lw=0.8, ls=":")
        ax.axhline(-DTVA_ERROR_LIMIT_PCT, color="0.3", lw=0.8, ls=":")
    axes[0].legend(title="supply bore", fontsize=8)
    axes[2].legend(fontsize=8)
    fig.suptitle("Weak regulator and narrow supply pipe combined (dotted: the 5 % warning)",
                 fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def map_2d_markdown(rows):
    """The two-axis map as a Markdown table."""
    lines = ["| regulator C [m^3/(s Pa)] | supply bore [mm] | C_supply / C_valve | "
             "E_c extended [J] | E_c DTVA [J] | DTVA error [%] | overestimation [%] | "
             "forward stroke ext / DTVA [s] | p_s min [MPa] | vessel min [MPa] | periodic |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["supply_bore"], r["value"])):
        lines.append(
            f"| {r['value']:.0e} | {1e3 * r['supply_bore']:g} | {r['conductance_ratio']:.3g} | "
            f"{r['E_c_extended_J']:.1f} | {r['E_c_dtva_J']:.1f} | {r['dtva_error_pct']:+.2f} | "
            f"{r['overestimation_pct']:+.2f} | {r['forward_motion_time_extended_s']:.3f} / "
            f"{r['forward_motion_time_dtva_s']:.3f} | {r['p_s_min_Pa'] / 1e6:.3f} | "
            f"{r['vessel_pressure_min_Pa'] / 1e6:.3f} | "
            f"{'yes' if r['periodic'] else 'no'} ({r['cycles_extended']}) |")
    return "\n".join(lines)
