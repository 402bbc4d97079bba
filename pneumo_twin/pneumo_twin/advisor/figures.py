"""PNG figures of the advice (matplotlib, Agg backend).

Offers: energy_bar_figure (per unit, current against advised E_c), tradeoff_figure (one unit's
E_c per cycle against its cycle time over p_s). Each writes one PNG and returns its path.
"""

from __future__ import annotations

from pneumo_twin.studies.figures import _pyplot, _save  # the studies' Agg set-up, 120 dpi

__all__ = ["energy_bar_figure", "tradeoff_figure"]


def energy_bar_figure(advice, path):
    """Bars of E_c per cycle [J], current and with the combined recommendation, per unit."""
    plt = _pyplot()
    units = [u for u in advice.units if not u.problem]
    labels = [f"{u.machine}/{u.unit}" for u in units]
    current = [u.energy_per_cycle_J for u in units]
    advised = [u.combined.energy_after_J if u.combined else u.energy_per_cycle_J
               for u in units]
    fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(units) + 2.0), 4.0))
    positions = range(len(units))
    ax.bar([p - 0.2 for p in positions], current, width=0.4, label="current")
    ax.bar([p + 0.2 for p in positions], advised, width=0.4, label="combined recommendation")
    for p, (now, then) in enumerate(zip(current, advised)):
        if now > 0:
            ax.annotate(f"-{100 * (1 - then / now):.0f} %", (p + 0.2, then), ha="center",
                        va="bottom", fontsize=8)
    ax.set_xticks(list(positions))
    ax.set_xticklabels(labels, rotation=30 if len(units) > 4 else 0, ha="right"
                       if len(units) > 4 else "center", fontsize=8)
    ax.set_ylabel("E_c per cycle [J]")
    ax.set_ylim(0.0, 1.2 * max(current + advised, default=1.0))
    ax.set_title(f"{advice.plant}: E_c per cycle, current and advised", fontsize=10)
    ax.legend(fontsize=8, ncol=2, loc="upper center")
    fig.tight_layout()
    return _save(fig, path)


def tradeoff_figure(advice, path):
    """E_c per cycle [J] against the cycle period [s] over p_s for the chosen unit, with the
    current and the advised p_s marked."""
    plt = _pyplot()
    curve = advice.tradeoff
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    pressures = curve["supply_pressure_Pa"]
    ax.plot(curve["cycle_period_s"], curve["energy_per_cycle_J"], "o-", color="#1f77b4")
    for period, energy, pressure in zip(curve["cycle_period_s"], curve["energy_per_cycle_J"],
                                        pressures):
        ax.annotate(f"{pressure / 1e5:.2f}", (period, energy), textcoords="offset points",
                    xytext=(4, 4), fontsize=7)
    unit = next(u for u in advice.units if u.machine == curve["machine"]
                and u.unit == curve["unit"])
    row = next(r for r in unit.rows if r.measure == "supply_pressure")
    ax.plot([unit.cycle_period_s], [unit.energy_per_cycle_J], "s", color="black",
            label="current p_s")
    if row.status == "saving":
        ax.plot([row.cycle_period_after_s], [row.energy_after_J], "*", color="#d62728",
                markersize=12, label=f"advised p_s (+{advice.max_slowdown_pct:g} % motion time)")
    ax.set_xlabel("cycle period [s]")
    ax.set_ylabel("E_c per cycle [J]")
    ax.set_title(f"{curve['machine']}/{curve['unit']}: energy against cycle time over p_s "
                 "[bar abs]", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)
