"""PNG figures of the paper's case studies (matplotlib, Agg backend).

Offers
------
energy_ratio_figure
    E_r against t_r per end-stop position for one load case (the paper's Figures 16-18), with
    the paper's case-A points when given.
cycle_figure
    Position x(t) and chamber-beta pressure p_cbeta(t) over one periodic cycle for the nine
    work cycles of one set (the paper's Figures 7-15).
heat_figure
    Isothermal against adiabatic E_c (the paper's Figure 19).
dense_map_figure, dense_collapse_figure
    Beyond the paper: E_r over (t_d, v_p label) per end-stop with lines of constant t_r, and
    E_r against t_r for the whole dense grid.
FIGURE_NUMBERS
    The paper's figure number of each (case, set) cycle figure and of each case's E_r figure.

Every function writes one PNG and returns its path; none shows a window.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pneumo_twin.models.paper_cases import STUDY_SETS

__all__ = ["energy_ratio_figure", "cycle_figure", "heat_figure", "dense_map_figure",
           "dense_collapse_figure", "FIGURE_NUMBERS"]

FIGURE_NUMBERS = {
    **{(case, number): 7 + 3 * c + number - 1 for c, case in enumerate("ABC")
       for number in (1, 2, 3)},
    **{(case, "E_r"): 16 + c for c, case in enumerate("ABC")},
}
"""Paper figure numbers: (case, set) -> 7..15, (case, "E_r") -> 16..18."""

_END_STOP_STYLE = {0.0: ("#1f77b4", "o"), 10.0: ("#ff7f0e", "s"), 20.0: ("#2ca02c", "^")}
_DPI = 120


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI)
    _pyplot().close(fig)
    return path


def _distinct(rows):
    seen = {}
    for row in rows:
        seen.setdefault((row["case"], row["i"], row["j"], row["k"]), row)
    return list(seen.values())


def energy_ratio_figure(rows, case, path, *, paper_rows=None, threshold=None):
    """E_r against t_r for one case, grouped by end-stop position (paper Figures 16-18).

    Parameters
    ----------
    rows : list of dict
        Sweep rows; those of ``case`` are drawn (duplicates once).
    case : str
    path : str or os.PathLike
        PNG to write.
    paper_rows : list of dict, optional
        ``{"end_stop_pct", "t_r", "E_r"}`` from the paper's tables, drawn as open markers.
    threshold : float, optional
        A t_r to mark with a vertical line (the threshold above which E_r = 1).

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.8, 4.6))
    fig.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.12)
    points = [row for row in _distinct(rows) if row["case"] == case]
    for end_stop, (color, marker) in _END_STOP_STYLE.items():
        mine = sorted((row["t_r"], row["E_r"]) for row in points
                      if row["end_stop_pct"] == end_stop)
        if mine:
            x, y = zip(*mine)
            ax.plot(x, y, marker=marker, color=color, linestyle="-", linewidth=0.8,
                    markersize=6, label=f"model, s_es = {end_stop:g} %")
        if paper_rows:
            theirs = sorted((row["t_r"], row["E_r"]) for row in paper_rows
                            if row["end_stop_pct"] == end_stop)
            if theirs:
                x, y = zip(*theirs)
                ax.plot(x, y, marker=marker, color=color, linestyle="none", markersize=10,
                        markerfacecolor="none", label=f"paper, s_es = {end_stop:g} %")
    ax.axhline(0.995, color="0.5", linewidth=0.8, linestyle=":")
    ax.text(0.02, 0.9965, "E_r = 0.995", color="0.4", fontsize=8, va="bottom",
            transform=ax.get_yaxis_transform())
    every_t_r = [row["t_r"] for row in points] + [row["t_r"] for row in paper_rows or ()]
    every_e_r = [row["E_r"] for row in points] + [row["E_r"] for row in paper_rows or ()]
    low, high = min(every_t_r) / 1.25, max(every_t_r) * 1.25
    ax.set_xscale("log")
    ax.set_xlim(low, high)
    ticks = [t for t in (0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50) if low <= t <= high]
    ax.set_xticks(ticks)
    ax.set_xticklabels([f"{t:g}" for t in ticks])
    bottom = min(0.75, math.floor(20 * (min(every_e_r) - 0.02)) / 20)
    ax.set_ylim(bottom, 1.02)
    if threshold is not None and math.isfinite(threshold):
        ax.axvline(threshold, color="0.3", linewidth=0.8, linestyle="--")
        left = threshold < high / 3
        ax.text(threshold * (1.06 if left else 0.94), 0.5 * (bottom + 1.0) + 0.06,
                f"E_r >= 0.995 for\nt_r >= {threshold:.3g}", color="0.3", fontsize=8,
                va="center", ha="left" if left else "right")
    ax.set_xlabel("time ratio t_r = t_d / tau_pbeta [-]")
    ax.set_ylabel("energy ratio E_r = E_c / E_ss [-]")
    number = FIGURE_NUMBERS[(case, "E_r")]
    kind = "calibrated" if case == "A" else "prediction"
    ax.set_title(f"Case {case} ({kind}): E_r against t_r (cf. paper Figure {number})",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda n: (not labels[n].startswith("model"), n))
    ax.legend([handles[n] for n in order], [labels[n] for n in order], fontsize=8,
              loc="lower right", ncol=2 if paper_rows else 1)
    return _save(fig, path)


def cycle_figure(rows, results, case, set_number, path):
    """x(t) and p_cbeta(t) over one periodic cycle for the nine cycles of a set (Fig. 7-15).

    Parameters
    ----------
    rows : list of dict
        Sweep rows, aligned with ``results``.
    results : list of dict
        Raw records with a ``trace`` (:func:`pneumo_twin.studies.runner.simulate_spec`).
    case : str
    set_number : int
    path : str or os.PathLike

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    study = STUDY_SETS[set_number - 1]
    chosen = [(row, result) for row, result in zip(rows, results)
              if row["case"] == case and row["set"] == set_number]
    fig, (ax_x, ax_p) = plt.subplots(2, 1, figsize=(10.0, 6.4), sharex=True)
    fig.subplots_adjust(left=0.08, right=0.73, top=0.94, bottom=0.09, hspace=0.08)
    colors = {1: "#1f77b4", 2: "#ff7f0e", 3: "#2ca02c"}
    styles = {1: "-", 2: "--", 3: ":"}
    end = 0.0
    for row, result in chosen:
        trace = result.get("trace")
        if not trace:
            continue
        time = np.asarray(trace["time"])
        end = max(end, time[-1])
        color = colors[row[study.rows]]
        style = styles[row[study.columns]]
        label = (f"{row['label']}: {row['end_stop_pct']:g} %, {row['v_p_m_s']:g} m/s, "
                 f"{row['dwell_s']:g} s")
        ax_x.plot(time, 1e3 * np.asarray(trace["position"]), color=color, linestyle=style,
                  linewidth=1.2, label=label)
        ax_p.plot(time, 1e-6 * np.asarray(trace["chamber_pressure_beta"]), color=color,
                  linestyle=style, linewidth=1.2)
    ax_x.set_ylabel("position x [mm]")
    ax_p.set_ylabel("chamber-beta pressure p_cbeta\n[MPa, absolute]")
    ax_p.set_xlabel("time from the forward switch [s]")
    ax_p.axhline(1e-6 * 101325.0, color="0.5", linewidth=0.7, linestyle=":")
    ax_p.text(end, 1e-6 * 101325.0, "p_a ", color="0.4", fontsize=8, ha="right",
              va="bottom")
    ax_x.set_xlim(0.0, end)
    ax_x.set_ylim(-10, 310)
    ax_p.set_ylim(0.0, 0.7)
    for ax in (ax_x, ax_p):
        ax.grid(True, alpha=0.3)
    number = FIGURE_NUMBERS[(case, set_number)]
    kind = "calibrated" if case == "A" else "prediction"
    ax_x.set_title(f"Case {case} ({kind}), set {set_number}: {study.title(case)} "
                   f"(cf. paper Figure {number})", fontsize=10)
    ax_x.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                title="X_ijk: s_es, v_p label, t_d", title_fontsize=8)
    return _save(fig, path)


def heat_figure(entries, path):
    """Isothermal against adiabatic E_c for a few cycles (paper Figure 19).

    Parameters
    ----------
    entries : list of dict
        ``{"label", "isothermal_E_c_J", "adiabatic_E_c_J", "difference_pct"}``.
    path : str or os.PathLike

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.8, 4.4))
    fig.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.15)
    x = np.arange(len(entries))
    width = 0.36
    iso = [entry["isothermal_E_c_J"] for entry in entries]
    adia = [entry["adiabatic_E_c_J"] for entry in entries]
    bars_iso = ax.bar(x - width / 2, iso, width, label="isothermal", color="#d62728")
    bars_adia = ax.bar(x + width / 2, adia, width, label="adiabatic", color="#1f77b4")
    for bars in (bars_iso, bars_adia):
        for bar in bars:
            ax.text(bar.get_x() + bar.get_width() / 2, bar.get_height(),
                    f"{bar.get_height():.1f}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x)
    ax.set_xticklabels([f"{entry['label']}\n(adiabatic {entry['difference_pct']:+.1f} %)"
                        for entry in entries])
    ax.set_ylabel("compressor energy per cycle E_c [J]")
    ax.set_ylim(0, 1.22 * max(iso + adia))
    ax.set_title("Isothermal against adiabatic chambers and pipes (cf. paper Figure 19)",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper center", ncol=2)
    ax.grid(True, axis="y", alpha=0.3)
    return _save(fig, path)


def _plain_log_ticks(axis, values):
    """Major ticks 1-2-5 within the range of ``values``, plain numbers, no minor labels."""
    from matplotlib.ticker import FixedLocator, NullFormatter

    low, high = min(values), max(values)
    ticks = [m * 10.0 ** e for e in range(-3, 3) for m in (1, 2, 5)
             if low * 0.999 <= m * 10.0 ** e <= high * 1.001]
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(lambda value, _: f"{value:g}")
    axis.set_minor_formatter(NullFormatter())


def _dense_grid(rows, end_stop):
    mine = [row for row in rows if row["end_stop_pct"] == end_stop]
    dwells = sorted({row["dwell_s"] for row in mine})
    velocities = sorted({row["v_p_m_s"] for row in mine})
    ratio = np.full((len(velocities), len(dwells)), np.nan)
    t_r = np.full_like(ratio, np.nan)
    for row in mine:
        j, k = velocities.index(row["v_p_m_s"]), dwells.index(row["dwell_s"])
        ratio[j, k] = row["E_r"]
        t_r[j, k] = row["t_r"]
    return np.array(dwells), np.array(velocities), ratio, t_r


def dense_map_figure(rows, path):
    """E_r over (t_d, v_p label) for each end-stop, with lines of constant t_r.

    Parameters
    ----------
    rows : list of dict
        Rows of the dense sweep (:func:`pneumo_twin.studies.paper_sweep.run_dense_sweep`).
    path : str or os.PathLike

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    end_stops = sorted({row["end_stop_pct"] for row in rows})
    fig, axes = plt.subplots(1, len(end_stops), figsize=(4.2 * len(end_stops) + 1.2, 4.2),
                             sharey=True, constrained_layout=True, squeeze=False)
    lowest = min(row["E_r"] for row in rows)
    levels = np.arange(math.floor(lowest * 40) / 40, 1.0 + 1e-9, 0.025)
    mesh = None
    for ax, end_stop in zip(axes[0], end_stops):
        dwells, velocities, ratio, t_r = _dense_grid(rows, end_stop)
        mesh = ax.contourf(dwells, velocities, np.clip(ratio, levels[0], 1.0), levels=levels,
                           cmap="viridis", extend="min")
        ax.contour(dwells, velocities, ratio, levels=[0.995], colors="white",
                   linewidths=1.5)
        lines = ax.contour(dwells, velocities, t_r, levels=[0.25, 0.5, 1, 2, 4],
                           colors="k", linewidths=0.7, linestyles="--")
        ax.clabel(lines, fmt=lambda v: f"t_r={v:g}", fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        _plain_log_ticks(ax.xaxis, dwells)
        _plain_log_ticks(ax.yaxis, velocities)
        ax.set_xlabel("dwell time t_d [s]")
        ax.set_title(f"s_es = {end_stop:g} %", fontsize=10)
    axes[0][0].set_ylabel("velocity label v_p (regulation) [m/s]")
    colorbar = fig.colorbar(mesh, ax=axes[0].tolist(), shrink=0.9, format="%.2f")
    colorbar.set_ticks([t for t in np.arange(1.0, levels[0] - 1e-9, -0.05)])
    colorbar.set_label("energy ratio E_r [-] (white line: 0.995)")
    fig.suptitle("Case A, dense sweep: E_r over dwell time and throttle regulation "
                 "(dashed: constant t_r)", fontsize=10)
    return _save(fig, path)


def dense_collapse_figure(rows, path, *, paper_set_rows=None):
    """E_r against t_r for every point of the dense sweep, coloured by end-stop position.

    Parameters
    ----------
    rows : list of dict
        Rows of the dense sweep.
    path : str or os.PathLike
    paper_set_rows : list of dict, optional
        The case's rows of the paper's sets, drawn as black-edged markers.

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.2, 4.8))
    fig.subplots_adjust(left=0.11, right=0.97, top=0.93, bottom=0.11)
    for end_stop, (color, marker) in _END_STOP_STYLE.items():
        mine = [row for row in rows if row["end_stop_pct"] == end_stop]
        if not mine:
            continue
        ax.scatter([row["t_r"] for row in mine], [row["E_r"] for row in mine], s=9,
                   color=color, marker=marker, alpha=0.6, linewidths=0,
                   label=f"dense grid, s_es = {end_stop:g} %")
        if paper_set_rows:
            sets = [row for row in _distinct(paper_set_rows) if row["end_stop_pct"] == end_stop]
            ax.scatter([row["t_r"] for row in sets], [row["E_r"] for row in sets], s=40,
                       color=color, marker=marker, edgecolors="k", linewidths=0.8,
                       label=f"paper's cycles, s_es = {end_stop:g} %")
    ax.axhline(0.995, color="0.5", linewidth=0.8, linestyle=":")
    ax.set_xscale("log")
    _plain_log_ticks(ax.xaxis, [row["t_r"] for row in rows])
    ax.set_xlabel("time ratio t_r = t_d / tau_pbeta [-]")
    ax.set_ylabel("energy ratio E_r = E_c / E_ss [-]")
    ax.set_title("Case A, dense sweep: does t_r alone collapse E_r?", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda n: (not labels[n].startswith("dense"), n))
    ax.legend([handles[n] for n in order], [labels[n] for n in order], fontsize=7,
              loc="lower right", ncol=2)
    return _save(fig, path)
