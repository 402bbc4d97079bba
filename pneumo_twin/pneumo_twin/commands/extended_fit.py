"""``pneumo-twin extended --fit-figure-21``: the rig's supply fitted to the paper's Figure 21.

Fits the meter-out conductance of the validation experiment and the effective bore of the
vessel -> valve line to the described chamber-alpha history (peak around 0.4 MPa, dip about
0.2 MPa, slow climb to the nominal supply pressure; :mod:`pneumo_twin.studies.supply_fit`),
for the gauge reading of the described pressures (the fit the table uses) and the absolute
one, printing one stderr line per model evaluation. Then runs the Section 4.2 comparison
(A_131, A_231, A_331 by default: ``--cases``) on the plant with the fitted bore and on the
plant as given, at ``--grid-spacing``.

Writes to ``--output``: ``figure21_fit.json``, ``figure21_fit.md`` (what is printed),
``plant_figure21.yaml`` (the plant with the fitted bore; ``pneumo-twin extended`` reads it)
and ``figures/figure21_fit.png``.
"""

import json
import sys
import time
from pathlib import Path

from pneumo_twin.commands.common import fail

__all__ = ["run_fit"]


class _FitProgress:
    """One stderr line per model evaluation of a fit."""

    def __init__(self, reading):
        self.reading = reading
        self.started = time.perf_counter()

    def __call__(self, evaluation, parameters, features, normalised):
        print(f"figure 21 ({self.reading}): evaluation {evaluation}: C_beta "
              f"{parameters.throttle_beta_conductance:.4g} m^3/(s Pa), bore "
              f"{1e3 * parameters.supply_pipe_diameter:.3f} mm -> peak / dip / final "
              f"{features['peak'] / 1e6:.4f} / {features['dip'] / 1e6:.4f} / "
              f"{features['final'] / 1e6:.4f} MPa, residual / sigma "
              + " ".join(f"{value:+.2f}" for value in normalised)
              + f" ({time.perf_counter() - self.started:.1f} s)", file=sys.stderr, flush=True)


def _plain(fit):
    """A fit without its history, JSON-able."""
    document = {key: value for key, value in fit.items() if key not in ("history",
                                                                        "parameters")}
    document["throttle_beta_conductance"] = fit["parameters"].throttle_beta_conductance
    document["supply_pipe_diameter_m"] = fit["parameters"].supply_pipe_diameter
    return document


def run_fit(args, plant, common, cache_root, started, progress_class):
    """Run the fits and the Section 4.2 tables; write and print them.

    Parameters
    ----------
    args : argparse.Namespace
        ``pneumo-twin extended``'s arguments.
    plant : Plant
    common : dict
        ``cache_dir``, ``use_cache``, ``workers`` of the extended runs.
    cache_root : pathlib.Path
        The cache root (the DTVA runs in ``sweep/``).
    started : float
        ``time.perf_counter()`` at the command's start.
    progress_class : type
        The command's progress printer of extended runs (called with a label).

    Returns
    -------
    int
        0; errors exit with status 2 and one line (``fail``).
    """
    from pneumo_twin.config import default_config_path, load_plant_text
    from pneumo_twin.errors import DomainError, SimulationError
    from pneumo_twin.studies import extended, supply_fit

    cases = [part.strip() for part in args.cases.split(",") if part.strip()]
    try:
        fits = [supply_fit.fit_figure21(plant, reading, progress=_FitProgress(reading))
                for reading in supply_fit.READINGS]
        fitted = fits[0]["parameters"]          # gauge: the reading of the rig's transducers
        assumed_stroke = supply_fit.first_stroke(plant, supply_fit.RigParameters(
            throttle_beta_conductance=supply_fit.case_throttle_conductance(plant),
            supply_pipe_diameter=plant.machines[0].units[0].supply_pipe.inner_diameter))
        fitted_at = time.perf_counter()
        cycles = [extended.parse_case_label(case) for case in cases]
        options = dict(accounting=args.accounting, grid_spacing=args.grid_spacing,
                       dtva_cache_dir=cache_root / "sweep", coupling=args.coupling, **common)
        on_fitted = extended.run_comparison(supply_fit.fitted_plant(plant, fitted), cycles,
                                            progress=progress_class("fitted supply"),
                                            **options)
        on_assumed = extended.run_comparison(plant, cycles,
                                             progress=progress_class("assumed rig"), **options)
    except (DomainError, SimulationError) as error:
        fail(error)
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    config_path = Path(args.config) if args.config else default_config_path()
    yaml_text = supply_fit.fitted_plant_yaml(config_path.read_text(encoding="utf-8"), fitted,
                                             base_dir=config_path.resolve().parent)
    reread = load_plant_text(yaml_text, source=str(output / "plant_figure21.yaml"))
    diameters = {unit.supply_pipe.inner_diameter for unit in reread.machines[0].units}
    if diameters != {fitted.supply_pipe_diameter}:
        fail(f"plant_figure21.yaml: supply bores {sorted(diameters)} read back, "
             f"{fitted.supply_pipe_diameter!r} m written")
    (output / "plant_figure21.yaml").write_text(yaml_text, encoding="utf-8")
    markdown = (f"Figure 21 fit ({supply_fit.FIT_CASE}'s unit, first forward stroke from rest, "
                f"{1e3 * supply_fit.FIT_GRID_SPACING:g} mm grid)\n\n"
                + supply_fit.fit_markdown(fits)
                + f"\n\nSection 4.2 with the fitted supply (gauge reading, bore "
                  f"{1e3 * fitted.supply_pipe_diameter:.2f} mm) and on the rig as given "
                  f"({args.accounting}, {1e3 * args.grid_spacing:g} mm grid, {args.coupling} "
                  f"coupling)\n\n"
                + supply_fit.section_42_markdown(on_fitted.rows, on_assumed.rows))
    written = []
    if not args.no_figures:
        written.append(supply_fit.figure21_figure(fits, output / "figures" / "figure21_fit.png",
                                                  assumed=assumed_stroke))
    document = {"plant": plant.name, "fits": [_plain(fit) for fit in fits],
                "fitted_plant": str(output / "plant_figure21.yaml"),
                "section_42": {"fitted": on_fitted.rows, "assumed": on_assumed.rows,
                               "accounting": args.accounting,
                               "grid_spacing_m": args.grid_spacing},
                "code_version": extended.extended_code_version(),
                "timing": {"fit_wall_s": fitted_at - started,
                           "total_wall_s": time.perf_counter() - started}}
    text = json.dumps(document, indent=1, default=float)
    (output / "figure21_fit.json").write_text(text + "\n", encoding="utf-8")
    (output / "figure21_fit.md").write_text(markdown + "\n", encoding="utf-8")
    print(text if args.format == "json" else markdown)
    print(f"figure 21 fit: {sum(fit['evaluations'] for fit in fits)} model evaluations, "
          f"{fitted_at - started:.1f} s; Section 4.2 tables "
          f"{time.perf_counter() - fitted_at:.1f} s; {len(written)} figure(s); output in "
          f"{output}/", file=sys.stderr)
    return 0
