"""Figures and tables of the extended-model study (:mod:`pneumo_twin.studies.extended`).

Offers
------
comparison_figure, supply_pressure_figure, grid_figure, FIGURE_NUMBERS
    PNG figures: x(t) and p_cbeta(t), DTVA against extended, per case (paper Figures 22-24);
    p_s(t) at the valve inlet; the grid study.
markdown_report
    The tables of a run as Markdown.

All re-exported by :mod:`pneumo_twin.studies.extended`. Pressures absolute [Pa].
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["FIGURE_NUMBERS", "comparison_figure", "supply_pressure_figure", "grid_figure",
           "markdown_report"]

FIGURE_NUMBERS = {0.0: 22, 10.0: 23, 20.0: 24}
"""The paper's DTVA-against-extended figure of each end-stop position s_es [%]."""


# --- figures ----------------------------------------------------------------------------------

def _periodic_dtva(dtva, cycles=2):
    """The DTVA periodic cycle repeated ``cycles`` times: time [s], x [m], p_cbeta [Pa]."""
    trace = dtva["trace"]
    period = dtva["period"]
    t = np.asarray(trace["time"])
    x = np.asarray(trace["position"])
    p = np.asarray(trace["chamber_pressure_beta"])
    return (np.concatenate([t + n * period for n in range(cycles)]), np.tile(x, cycles),
            np.tile(p, cycles))


def _shade_forward(ax, trace, color="#fff2cc"):
    for start, back in zip(trace["cycle_starts"], trace["backward_switches"]):
        ax.axvspan(start, back, color=color, zorder=0, linewidth=0)


def comparison_figure(row, extended, dtva, path, *, ambient_pressure=101325.0):
    """x(t) and p_cbeta(t) over two periodic cycles, DTVA against extended (Figures 22-24).

    Parameters
    ----------
    row : dict
        The case's :func:`comparison_row`.
    extended : dict
        Its :func:`simulate_extended` record (with a trace).
    dtva : dict
        Its DTVA record (with a one-cycle trace).
    path : str or os.PathLike
        PNG to write.
    ambient_pressure : float
        p_a, absolute [Pa], drawn as a reference line.

    Returns
    -------
    pathlib.Path
    """
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    trace = extended["trace"]
    t_d, x_d, p_d = _periodic_dtva(dtva)
    fig, (ax_x, ax_p) = plt.subplots(2, 1, figsize=(9.0, 6.6), sharex=True)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.9, bottom=0.09, hspace=0.1)
    t_e = np.asarray(trace["time"])
    for ax in (ax_x, ax_p):
        _shade_forward(ax, trace)
    ax_x.plot(t_d, 1e3 * x_d, color="0.15", linestyle="--", linewidth=1.4,
              label="DTVA model (constant p_s = "
                    f"{1e-6 * row['p_s_dtva_Pa']:.3f} MPa; period {row['period_dtva_s']:.4f} s)")
    ax_x.plot(t_e, 1e3 * np.asarray(trace["position"]), color="#d62728", linewidth=1.4,
              label="extended model (regulator, pipes, vessel; period "
                    f"{row['period_extended_s']:.4f} s)")
    ax_p.plot(t_d, 1e-6 * p_d, color="0.15", linestyle="--", linewidth=1.4)
    ax_p.plot(t_e, 1e-6 * np.asarray(trace["chamber_pressure_beta"]), color="#d62728",
              linewidth=1.4)
    ax_p.axhline(1e-6 * ambient_pressure, color="0.5", linewidth=0.7, linestyle=":")
    end = max(t_e[-1], t_d[-1])
    ax_p.text(0.995 * end, 1e-6 * ambient_pressure, "p_a", color="0.4", fontsize=8,
              ha="right", va="bottom")
    ax_x.set_xlim(0.0, end)
    ax_x.set_ylim(-10, 310)
    ax_p.set_ylim(0.0, 0.7)
    ax_x.set_ylabel("piston position x [mm]")
    ax_p.set_ylabel("chamber-beta pressure p_cbeta\n[MPa, absolute]")
    ax_p.set_xlabel("time from the forward switch of a periodic cycle [s]"
                    "  (shaded: valve in forward position, u = 1, extended model)")
    for ax in (ax_x, ax_p):
        ax.grid(True, alpha=0.3)
    ax_x.legend(fontsize=8, loc="center right")
    number = FIGURE_NUMBERS.get(row["end_stop_pct"])
    cf = f" (cf. paper Figure {number})" if number else ""
    fig.suptitle(f"{row['case']}: s_es = {row['end_stop_pct']:g} %, v_p label "
                 f"{row['v_p_label_m_s']:g} m/s, t_d = {row['dwell_s']:g} s: DTVA against "
                 f"extended model{cf}", fontsize=10)
    mass = "chamber-beta discharge" if row["accounting"] == "chamber_beta_discharge" \
        else "supply-port draw"
    ax_x.set_title(f"two periodic cycles; E_c ({mass}): DTVA {row['E_c_dtva_J']:.1f} J, "
                   f"extended {row['E_c_extended_J']:.1f} J ({row['extended_vs_dtva_pct']:+.2f} %)"
                   f"; E_ss = {row['E_ss_J']:.1f} J", fontsize=9)
    return _save(fig, path)


def supply_pressure_figure(rows, extended, path):
    """p_s(t) at the valve inlet over two periodic cycles: one panel per case, and a zoom.

    Each case's panel draws the network's valve-inlet pressure (every
    ``RAW_TRACE_INTERVAL``), the filtered pressure the unit held, the vessel pressure and the
    DTVA model's constant p_s; the last panel zooms on the held and vessel pressures of all
    cases.

    Parameters
    ----------
    rows : list of dict
        :func:`comparison_row` per case.
    extended : list of dict
        The cases' extended records (with traces), aligned with ``rows``.
    path : str or os.PathLike

    Returns
    -------
    pathlib.Path
    """
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    count = len(rows)
    height = 2.25 * (count + 1) + 1.3
    fig, axes = plt.subplots(count + 1, 1, figsize=(9.4, height), squeeze=False)
    fig.subplots_adjust(left=0.1, right=0.97, top=1 - 0.95 / height,
                        bottom=0.55 / height, hspace=0.42)
    zoom = axes[-1, 0]
    handles = None
    for ax, row, record in zip(axes[:-1, 0], rows, extended):
        trace = record["trace"]
        _shade_forward(ax, trace)
        raw_t = np.asarray(trace["raw_time"])
        t = np.asarray(trace["time"])
        ax.plot(raw_t, 1e-6 * np.asarray(trace["supply_pressure"]), color="#1f77b4",
                linewidth=0.6, label="valve inlet (end of the 2.40 m x 8 mm supply pipe)")
        if record["coupling"] == "filter":
            ax.plot(t, 1e-6 * np.asarray(trace["supply_pressure_held"]), color="#d62728",
                    linewidth=1.8, label=f"held by the unit (filtered, "
                                         f"{1e3 * record['supply_filter_time']:g} ms)")
        ax.plot(t, 1e-6 * np.asarray(trace["vessel_pressure"]), color="#2ca02c",
                linewidth=1.2, linestyle="--", label="vessel (9.6 L)")
        ax.axhline(1e-6 * row["p_s_dtva_Pa"], color="0.2", linewidth=0.9, linestyle=":",
                   label="DTVA constant p_s")
        if handles is None:
            handles = ax.get_legend_handles_labels()
        ax.set_xlim(0.0, trace["cycle_end"])
        ax.set_ylabel("p [MPa, absolute]")
        ax.set_title(f"{row['case']} (s_es = {row['end_stop_pct']:g} %): valve inlet min "
                     f"{1e-6 * row['p_s_min_Pa']:.3f}, mean {1e-6 * row['p_s_mean_Pa']:.3f}, "
                     f"max {1e-6 * row['p_s_max_Pa']:.3f} MPa; held by the unit min "
                     f"{1e-6 * row['p_s_held_min_Pa']:.3f}, mean "
                     f"{1e-6 * row['p_s_held_mean_Pa']:.3f} MPa", fontsize=8.5)
        ax.grid(True, alpha=0.3)
        low = min(np.min(trace["supply_pressure"]), np.min(trace["vessel_pressure"]))
        high = max(np.max(trace["supply_pressure"]), row["p_s_dtva_Pa"])
        ax.set_ylim(1e-6 * low - 0.02, 1e-6 * high + 0.02)
    if rows:
        row, trace = rows[-1], extended[-1]["trace"]
        t = np.asarray(trace["time"])
        _shade_forward(zoom, trace)
        held = 1e-6 * np.asarray(trace["supply_pressure_held"])
        vessel = 1e-6 * np.asarray(trace["vessel_pressure"])
        filtered = extended[-1]["coupling"] == "filter"
        zoom.plot(t, held, color="#d62728", linewidth=1.5,
                  label="held by the unit" if filtered else "valve inlet, block ends")
        zoom.plot(t, vessel, color="#2ca02c", linewidth=1.1, linestyle="--", label="vessel")
        zoom.axhline(1e-6 * row["p_s_dtva_Pa"], color="0.2", linewidth=0.9, linestyle=":",
                     label="DTVA constant p_s")
        zoom.set_xlim(0.0, trace["cycle_end"])
        low, high = min(held.min(), vessel.min()), max(held.max(), vessel.max(),
                                                        1e-6 * row["p_s_dtva_Pa"])
        zoom.set_ylim(low - 0.3 * (high - low), high + 0.05 * (high - low))
        held_what = ("the pressure the unit held (the valve-inlet pressure filtered)"
                     if filtered else "the valve-inlet pressure at the end of each coupling "
                                      "block (line coupling: the unit sees p_w - Z q)")
        zoom.set_title(f"{row['case']}, zoom: {held_what} and the vessel pressure",
                       fontsize=8.5)
        zoom.legend(fontsize=7.5, loc="lower right", ncol=3)
    zoom.set_ylabel("p [MPa, absolute]")
    zoom.grid(True, alpha=0.3)
    zoom.set_xlabel("time from the forward switch of a periodic cycle [s]  (shaded: valve in "
                    "forward position, u = 1)")
    if handles:
        fig.legend(*handles, fontsize=7.5, loc="upper center", ncol=4,
                   bbox_to_anchor=(0.53, 1 - 0.38 / height))
    fig.suptitle("Extended model: supply pressure p_s at the directional-valve inlet, two "
                 "periodic cycles", fontsize=10, y=1 - 0.1 / height)
    return _save(fig, path)


def grid_figure(study, path, *, window=0.12):
    """The grid study: valve-inlet pressure after a forward switch per grid, and the mass
    error and network cost against the grid spacing.

    Parameters
    ----------
    study : dict
        A :func:`grid_study` result.
    path : str or os.PathLike
    window : float
        Time after the forward switch drawn in the left panel [s].

    Returns
    -------
    pathlib.Path
    """
    from pneumo_twin.studies.extended_sensitivity import LIVE_TICK
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    fig, (ax_p, ax_e) = plt.subplots(1, 2, figsize=(11.0, 4.4),
                                     gridspec_kw={"width_ratios": [1.25, 1.0]})
    fig.subplots_adjust(left=0.07, right=0.9, top=0.87, bottom=0.13, wspace=0.32)
    colors = ("#9467bd", "#2ca02c", "#ff7f0e", "#1f77b4", "#d62728", "#8c564b")
    for n, (record, row) in enumerate(zip(study["records"], study["rows"])):
        trace = record["trace"]
        start = trace["cycle_starts"][-1]
        t = np.asarray(trace["raw_time"]) - start
        keep = (t >= 0) & (t <= window)
        ax_p.plot(1e3 * t[keep], 1e-6 * np.asarray(trace["supply_pressure"])[keep],
                  color=colors[n % len(colors)], linewidth=1.0,
                  label=f"{1e3 * row['grid_spacing_m']:g} mm ({row['cells']} cells)")
    ax_p.set_xlabel("time from the forward switch [ms]")
    ax_p.set_ylabel("valve-inlet pressure p_s [MPa, absolute]")
    ax_p.set_title(f"{study['case']}: p_s after the forward switch, per grid", fontsize=9)
    ax_p.grid(True, alpha=0.3)
    ax_p.legend(fontsize=8, loc="lower right")
    rows = [row for row in study["rows"]
            if row["grid_spacing_m"] != study["reference_grid_spacing_m"]]
    dx = [1e3 * row["grid_spacing_m"] for row in rows]
    floor = 1e-3
    for key, label, marker in (("error_vs_finest_chamber_beta_pct", "chamber-beta discharge",
                                "o"),
                               ("error_vs_finest_supply_port_pct", "supply-port draw", "s")):
        ax_e.plot(dx, [max(abs(row[key]), floor) for row in rows], marker=marker,
                  label=f"|error| of the {label} mass")
    jitter = max(row["jitter_pct"] for row in study["rows"])
    ax_e.axhline(jitter, color="0.5", linestyle=":", linewidth=0.9,
                 label=f"largest cycle-to-cycle jitter ({jitter:.3f} %)")
    ax_e.axhline(study["limit_pct"], color="#d62728", linestyle="--", linewidth=0.9,
                 label=f"limit for the live grid ({study['limit_pct']:g} %)")
    ax_e.set_xscale("log")
    ax_e.set_yscale("log")
    ax_e.set_xticks(dx)
    ax_e.set_xticklabels([f"{v:g}" for v in dx])
    ax_e.minorticks_off()
    ax_e.set_ylim(floor, 3.0)
    ax_e.set_xlabel("grid spacing [mm]")
    ax_e.set_ylabel(f"|error| vs {1e3 * study['reference_grid_spacing_m']:g} mm [%]")
    ax_e.grid(True, which="both", alpha=0.3)
    if "live_cpu_per_simulated_second" in study["rows"][0]:
        ax_c = ax_e.twinx()
        every = [1e3 * row["grid_spacing_m"] for row in study["rows"]]
        ax_c.plot(every, [row["live_cpu_per_simulated_second"] for row in study["rows"]],
                  color="k", marker="^", linestyle="-.", linewidth=0.9,
                  label="network CPU per simulated second (right axis)")
        ax_c.set_yscale("log")
        costs = [row["live_cpu_per_simulated_second"] for row in study["rows"]]
        ax_c.set_ylim(0.6 * min(costs), 15.0 * max(costs))      # room for the legend
        ax_c.set_ylabel(f"network CPU per simulated second [s/s] (1: real time)\n"
                        f"{study['live_machine']}: {study['live_units']} supply pipes, "
                        f"{1e3 * LIVE_TICK:g} ms ticks")
        lines = ax_e.get_legend_handles_labels()
        more = ax_c.get_legend_handles_labels()
        ax_c.legend(lines[0] + more[0], lines[1] + more[1], fontsize=7, loc="upper right",
                    framealpha=0.95)
        ax_e.set_xticks(every)
        ax_e.set_xticklabels([f"{v:g}" for v in every])
        ax_e.minorticks_off()
    else:
        ax_e.legend(fontsize=7, loc="upper right")
    ax_e.set_title("per-cycle air mass error and network cost", fontsize=9)
    fig.suptitle("Extended model, grid study (CFL-matched time steps, 2 ms coupling)",
                 fontsize=10)
    return _save(fig, path)


# --- report -----------------------------------------------------------------------------------

def _signed(value):
    return "-" if value is None else f"{value:+.3f} %"


def markdown_report(rows, *, grid=None, filters=None):
    """The comparison (and the grid and filter studies) as Markdown tables.

    Parameters
    ----------
    rows : list of dict
        :func:`comparison_row` per case.
    grid : dict, optional
        A :func:`grid_study` result.
    filters : list of dict, optional
        :func:`filter_study` rows.

    Returns
    -------
    str
    """

    accounting = rows[0]["accounting"] if rows else "chamber_beta_discharge"
    e_m = rows[0]["specific_energy_J_per_kg"] if rows else math.nan
    lines = [f"Extended model against DTVA (accounting {accounting}, e_m = {e_m / 1e3:.2f} "
             f"kJ/kg, grid {1e3 * rows[0]['grid_spacing_m']:g} mm, filter "
             f"{1e3 * rows[0]['supply_filter_time_s']:g} ms)" if rows else "", "",
             "| case | m_c ext [g] | m_c DTVA [g] | E_c ext [J] | E_c DTVA [J] | ext vs DTVA "
             "| ext vs DTVA, same path | E_ss [J] | overest. ext [%] | overest. DTVA [%] "
             "| p_s min / mean [MPa] | held p_s min [MPa] | cycles |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(
            f"| {row['case']} | {1e3 * row['air_mass_extended_kg']:.4f} | "
            f"{1e3 * row['air_mass_dtva_kg']:.4f} | {row['E_c_extended_J']:.2f} | "
            f"{row['E_c_dtva_J']:.2f} | {row['extended_vs_dtva_pct']:+.3f} % | "
            f"{_signed(row.get('extended_vs_dtva_cosim_pct'))} | {row['E_ss_J']:.2f} | "
            f"{row['overestimation_pct']:.2f} | "
            f"{row['overestimation_dtva_pct']:.2f} | {1e-6 * row['p_s_min_Pa']:.3f} / "
            f"{1e-6 * row['p_s_mean_Pa']:.3f} | {1e-6 * row['p_s_held_min_Pa']:.3f} | "
            f"{row['cycles_extended']}{'' if row['periodic'] else ' (not periodic)'} |")
    if grid is not None:
        lines += ["", f"Grid study, {grid['case']} (reference "
                      f"{1e3 * grid['reference_grid_spacing_m']:g} mm)", "",
                  "| grid [mm] | dt [us] | cells | m_beta [g] | m_supply [g] | err beta vs 10 mm "
                  "| err supply vs 10 mm | err beta vs finest | err supply vs finest "
                  "| p_s RMS diff [kPa] | network CPU/s (live) | RTF cpu / wall (live) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]

        def pct(value):
            return "-" if value is None else f"{value:+.3f} %"

        for row in grid["rows"]:
            live = (f"{row['live_cpu_per_simulated_second']:.3f} | "
                    f"{row['live_real_time_factor_cpu']:.1f} / "
                    f"{row['live_real_time_factor']:.1f}"
                    if "live_real_time_factor" in row else "- | -")
            lines.append(
                f"| {1e3 * row['grid_spacing_m']:g} | {1e6 * row['time_step_s']:.2f} | "
                f"{row['cells']} | {1e3 * row['chamber_beta_mass_kg']:.5f} | "
                f"{1e3 * row['supply_port_mass_kg']:.5f} | "
                f"{pct(row['error_vs_10mm_chamber_beta_pct'])} | "
                f"{pct(row['error_vs_10mm_supply_port_pct'])} | "
                f"{pct(row['error_vs_finest_chamber_beta_pct'])} | "
                f"{pct(row['error_vs_finest_supply_port_pct'])} | "
                f"{1e-3 * row['p_s_rms_difference_Pa']:.1f} | {live} |")
        chosen = grid["recommended_grid_spacing_m"]
        lines += ["", "recommended live grid: " + (f"{1e3 * chosen:g} mm (coarsest with both "
                  f"mass errors < {grid['limit_pct']:g} % of the finest grid)" if chosen
                  else "none within the limit")]
    if filters:
        lines += ["", "Supply-filter time constant (coupling) against E_c", "",
                  "| case | filter [ms] | m_c [g] | E_c [J] | change vs 100 ms "
                  "| held p_s min [MPa] |", "|---|---|---|---|---|---|"]
        for row in filters:
            change = row["change_vs_default_pct"]
            lines.append(f"| {row['case']} | {1e3 * row['supply_filter_time_s']:g} | "
                         f"{1e3 * row['air_mass_kg']:.4f} | {row['E_c_J']:.2f} | "
                         f"{'-' if change is None else f'{change:+.2f} %'} | "
                         f"{1e-6 * row['p_s_held_min_Pa']:.3f} |")
    return "\n".join(lines)
