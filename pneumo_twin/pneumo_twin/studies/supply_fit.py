"""The rig's supply from the paper's Figure 21: the unstated parameters fitted to chamber alpha.

The paper (Section 4.2) describes the measured chamber-alpha pressure of its Figure 21, the
experiment of its Section 2.3, as "an initial increase until around 0.4 MPa, a following
decrease at about 0.2 MPa, and a final slow increase until the nominal supply pressure
value". No time axis, no throttle setting and no supply parameter beyond the vessel volume
and the pipe lengths and nominal diameters are given. This module turns that description
into a target of three features and fits the extended model to it with
:func:`scipy.optimize.least_squares`.

Offers
------
FIT_CASE, FIT_WINDOW, FIT_GRID_SPACING, READINGS, DESCRIBED_PEAK, DESCRIBED_DIP, TEXT_RESOLUTION,
NOMINAL_RESOLUTION
    The fitted experiment (the unit of A_131, first forward stroke from rest, 0.6 s window,
    40 mm grid) and the target's numbers.
RigParameters
    The fitted parameters: the validation experiment's meter-out conductance and the
    effective bore of the vessel -> valve line.
figure21_target
    The target features and their standard uncertainties for a reading (gauge or absolute).
first_stroke, alpha_features, coupling_alternation
    The extended model's first forward stroke from rest (time histories), its three
    features (peak before the dip, minimum during the stroke, value at the window's end) and
    the block-to-block alternation of its valve-inlet pressure (a coupling artefact).
fit_figure21
    The least-squares fit, its uncertainties (from the Jacobian, target uncertainties
    propagated), the residual, and the sensitivity of the features to the parameters left
    at their assumed values (regulator, vessel).
case_throttle_conductance
    The meter-out conductance of a case's velocity label (the assumed rig's setting).
fitted_plant, fitted_plant_yaml
    The plant with the fitted supply bore; the same as a plant YAML that the config loader
    reads back.
figure21_figure, fit_markdown, section_42_markdown
    The target against the fitted model (PNG); the fits and the Section 4.2 table with the
    fitted supply next to the assumed rig's, as Markdown.

The fitted cycle
----------------
The first forward stroke after start-up: the supply at rest at its set pressure, the unit
at rest on its rear end-stop (chamber beta at p_s, chamber alpha at p_a). Figure 21 shows
the experiment of Section 2.3, a recorded stroke, and the description ends with chamber
alpha back at the *nominal* supply pressure: the supply is full at the start and at the end,
as in the first stroke from rest (a periodic cycle of a supply weak enough to matter would
start and end below it).

The physics behind the choice of parameters
-------------------------------------------
The DGPL is rodless: both piston faces have the same area, so during the stroke p_alpha
exceeds p_beta only by (friction + inertia) / A (about 0.07 MPa at 1 m/s). At the 1 m/s
regulation of the paper's cases, chamber beta vents with a time constant V / (R T C rho_0)
of about 0.3 s, longer than the stroke, and stays above 0.45 MPa: chamber alpha cannot fall
to 0.2-0.3 MPa, whatever the supply does. The described dip therefore needs a meter-out
throttle several times more open than that regulation (the experiment's own setting, not
given), and a supply line that cannot pass what the fast stroke draws. From a full 9.6 L
vessel (about 70 g of air against about 2.5 g per stroke) the regulator and the vessel do not
shape one stroke; the restriction between vessel and valve does (the 2.40 m line, its
fittings and couplings: the "8 mm" is a nominal size). So the fit frees the throttle and the
line's effective bore; the regulator's conductance and time constant and the vessel are
reported by their (small) effect on the features.

All pressures absolute [Pa]; SI units. The core never prints: progress goes through
``progress(evaluation, parameters, features, residual)``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.machine import MachineCoSimulation
from pneumo_twin.models.work_cycle import WorkCycleController
from pneumo_twin.studies.extended_cases import PAPER_GRID_SPACING, parse_case_label
from pneumo_twin.studies.extended_run import extended_specs

__all__ = ["FIT_CASE", "FIT_WINDOW", "FIT_GRID_SPACING", "READINGS", "DESCRIBED_PEAK",
           "DESCRIBED_DIP", "TEXT_RESOLUTION", "NOMINAL_RESOLUTION", "RigParameters",
           "figure21_target", "first_stroke", "alpha_features", "coupling_alternation",
           "fit_figure21",
           "case_throttle_conductance",
           "fitted_plant", "fitted_plant_yaml", "figure21_figure", "fit_markdown",
           "section_42_markdown"]

FIT_CASE = "A_131"
"""The unit of the fitted experiment: the rig's drive with its full 300 mm stroke (no
end-stop set), as a validation test runs it; its beta orifice is a fitted parameter."""

FIT_WINDOW = 0.6
"""Time from the forward switch over which chamber alpha is followed [s] (the dwell is at
least this long, so the valve stays forward)."""

FIT_GRID_SPACING = 0.04
"""Pipe grid of the fit [m]: the live grid (chamber pressures within 0.5 % of 10 mm)."""

READINGS = ("gauge", "absolute")
"""How the described pressures are read: gauge (the rig's 0-10 bar transducers measure the
pressure above ambient) or absolute."""

DESCRIBED_PEAK = 0.4e6
"""The described first maximum of p_calpha, "around 0.4 MPa" [Pa]."""

DESCRIBED_DIP = 0.2e6
"""The described minimum that follows, "about 0.2 MPa" [Pa]."""

TEXT_RESOLUTION = 0.05e6
"""Standard uncertainty of a value the text gives to one decimal of MPa [Pa]: half its last
digit (the description rounds to 0.1 MPa)."""

NOMINAL_RESOLUTION = 0.01e6
"""Standard uncertainty of "until the nominal supply pressure value" [Pa] (the end of the
slow climb read at the nominal p_s within 0.01 MPa)."""

_FEATURES = ("peak", "dip", "final")
_CONDUCTANCE_UNIT = 1e-9     # log10(C / 1 nm^3/(s Pa)) is the fitted coordinate
_BOUNDS = ((0.0, 2.0e-3), (3.0, 8.0e-3))     # (log10 C/1e-9, bore [m]) lower, upper


@dataclass(frozen=True)
class RigParameters:
    """The unstated parameters fitted to Figure 21.

    Attributes
    ----------
    throttle_beta_conductance : float
        Sonic conductance of the meter-out (beta) orifice in the validation experiment
        [m^3/(s Pa)].
    supply_pipe_diameter : float
        Effective inner diameter of the vessel -> directional valve line [m].
    """

    throttle_beta_conductance: float
    supply_pipe_diameter: float

    def coordinates(self):
        """The fit's coordinates: log10(C / 1e-9) [-] and the bore [m]."""
        return np.array([math.log10(self.throttle_beta_conductance / _CONDUCTANCE_UNIT),
                         self.supply_pipe_diameter])

    @classmethod
    def from_coordinates(cls, theta):
        """The parameters of fit coordinates ``theta`` (see :meth:`coordinates`)."""
        return cls(throttle_beta_conductance=_CONDUCTANCE_UNIT * 10.0 ** float(theta[0]),
                   supply_pipe_diameter=float(theta[1]))


def figure21_target(reading, *, ambient_pressure, nominal_pressure):
    """The described chamber-alpha history as three features with uncertainties.

    Parameters
    ----------
    reading : {"gauge", "absolute"}
        How the text's 0.4 and 0.2 MPa are read.
    ambient_pressure : float
        p_a, absolute [Pa] (added to a gauge reading).
    nominal_pressure : float
        The nominal supply pressure the climb ends at, absolute [Pa] (the machine's p_s).

    Returns
    -------
    dict
        ``values`` and ``sigmas`` (arrays over ``peak``, ``dip``, ``final``, absolute [Pa]),
        ``features`` (their names), ``reading``.
    """
    if reading not in READINGS:
        raise DomainError("reading", reading, "one of " + ", ".join(READINGS))
    offset = ambient_pressure if reading == "gauge" else 0.0
    values = np.array([DESCRIBED_PEAK + offset, DESCRIBED_DIP + offset, nominal_pressure])
    sigmas = np.array([TEXT_RESOLUTION, TEXT_RESOLUTION, NOMINAL_RESOLUTION])
    return {"values": values, "sigmas": sigmas, "features": _FEATURES, "reading": reading}


def case_throttle_conductance(plant, case=FIT_CASE):
    """The beta-orifice conductance of ``case``'s unit: its velocity label's regulation
    [m^3/(s Pa)] (the assumed rig's setting, drawn against the fit)."""
    (_, spec), = extended_specs(plant, [parse_case_label(case)])
    return float(spec.machine.units[0].throttle_beta.orifice.sonic_conductance)


def fitted_plant(plant, parameters):
    """``plant`` with every unit of its first machine fed through the fitted bore.

    Only the supply line is the rig's; the throttle of the fit is the validation experiment's
    setting, not the cases' (their beta orifice follows their velocity label).
    """
    machine = plant.machines[0]
    units = tuple(dataclasses.replace(unit, supply_pipe=dataclasses.replace(
        unit.supply_pipe, inner_diameter=float(parameters.supply_pipe_diameter)))
        for unit in machine.units)
    machine = dataclasses.replace(machine, units=units)
    return dataclasses.replace(plant, machines=(machine, *plant.machines[1:]))


def _stroke_plant(plant, parameters, case, supply_changes):
    (_, spec), = extended_specs(plant, [parse_case_label(case)])
    machine = spec.machine
    unit = machine.units[0]
    unit = dataclasses.replace(
        unit,
        throttle_beta=dataclasses.replace(unit.throttle_beta, orifice=dataclasses.replace(
            unit.throttle_beta.orifice,
            sonic_conductance=float(parameters.throttle_beta_conductance))),
        supply_pipe=dataclasses.replace(unit.supply_pipe,
                                        inner_diameter=float(parameters.supply_pipe_diameter)))
    changes = dict(supply_changes or {})
    regulator = dataclasses.replace(machine.regulator, **{
        key: changes.pop(key) for key in ("sonic_conductance", "time_constant")
        if key in changes})
    vessel = machine.vessel
    if "vessel_volume" in changes:
        vessel = dataclasses.replace(vessel, volume=float(changes.pop("vessel_volume")))
    if changes:
        raise DomainError("supply_changes", sorted(changes),
                          "sonic_conductance, time_constant, vessel_volume")
    machine = dataclasses.replace(machine, units=(unit,), regulator=regulator, vessel=vessel)
    return dataclasses.replace(spec.plant, machines=(machine,)), machine, unit


def first_stroke(plant, parameters, *, case=FIT_CASE, window=FIT_WINDOW,
                 grid_spacing=FIT_GRID_SPACING, supply_changes=None):
    """The extended model's first forward stroke from rest, followed for ``window``.

    Parameters
    ----------
    plant : Plant
        Its unit of the case's load case and that unit's machine (regulator, inlet pipe,
        vessel, supply pipe) give the rig.
    parameters : RigParameters
        The meter-out conductance and the supply bore of the stroke.
    case : str
        Paper work cycle whose unit (stroke) is used.
    window : float
        Time followed from the forward switch [s]; the valve stays forward throughout.
    grid_spacing : float
        Pipe grid [m].
    supply_changes : dict, optional
        ``sonic_conductance``, ``time_constant`` (regulator) or ``vessel_volume`` [m^3]
        changed from the plant's (for the sensitivity of the features to them).

    Returns
    -------
    dict
        Per coupling block (1 ms): ``time`` [s] from the forward switch, ``position`` [m],
        ``chamber_pressure_alpha``, ``chamber_pressure_beta``, ``supply_pressure`` (valve
        inlet), ``vessel_pressure`` [Pa abs]; ``stroke`` [m], ``elapsed`` [s] (wall).
    """
    started = time.perf_counter()
    one, machine, unit = _stroke_plant(plant, parameters, case, supply_changes)
    simulation = MachineCoSimulation(
        one, machine, units=(unit,), grid_spacing=grid_spacing,
        controllers=[WorkCycleController(2.0 * window, unit.work_cycle.stop_time,
                                         start_time=0.0, cycles=1)])
    model = simulation.models[0]
    rows = []
    blocks = int(round(window / simulation.coupling_interval))

    def sample():
        state = model.state
        rows.append((simulation.time, state[4], state[1], state[7],
                     float(simulation.supply_pressure[0]),
                     float(simulation.supply.vessel_state()[0])))

    sample()
    for _ in range(blocks):
        simulation.advance(simulation.coupling_interval)
        sample()
    data = np.array(rows)
    names = ("time", "position", "chamber_pressure_alpha", "chamber_pressure_beta",
             "supply_pressure", "vessel_pressure")
    history = {name: data[:, n] for n, name in enumerate(names)}
    history["stroke"] = unit.stroke
    history["elapsed"] = time.perf_counter() - started
    return history


def alpha_features(history, *, moving_threshold=1e-3):
    """The three described features of a chamber-alpha history.

    Parameters
    ----------
    history : dict
        A :func:`first_stroke` result (or any dict with ``time`` [s], ``position`` [m],
        ``chamber_pressure_alpha`` [Pa] and ``stroke`` [m]).
    moving_threshold : float
        Travel that marks the start of the motion [m].

    Returns
    -------
    dict
        ``dip`` (the minimum of p_calpha from the start of the motion to the forward
        end-stop contact) and its time ``t_dip``; ``peak`` (the maximum before the dip) and
        ``t_peak``; ``final`` (p_calpha at the window's end); ``t_start`` (motion start) and
        ``t_end_stop`` [s]; ``rise_time`` (switch to peak) and ``climb_time`` (dip to 90 % of
        the way back up to ``final``) [s]. Pressures absolute [Pa].
    """
    t = np.asarray(history["time"])
    x = np.asarray(history["position"])
    p = np.asarray(history["chamber_pressure_alpha"])
    moving = np.nonzero(x > moving_threshold)[0]
    if not len(moving):
        raise DomainError("history.position", float(x.max()),
                          f"> {moving_threshold:g} m: the piston never moved")
    start = int(moving[0])
    arrived = np.nonzero(x >= history["stroke"] - 1e-4)[0]
    end = int(arrived[0]) if len(arrived) else len(t) - 1
    dip = start + int(np.argmin(p[start:end + 1]))
    peak = int(np.argmax(p[:dip + 1]))
    final = float(p[-1])
    level = p[dip] + 0.9 * (final - p[dip])
    above = np.nonzero(p[dip:] >= level)[0]
    climb = float(t[dip + above[0]] - t[dip]) if len(above) else math.nan
    return {"peak": float(p[peak]), "t_peak": float(t[peak]), "dip": float(p[dip]),
            "t_dip": float(t[dip]), "final": final, "t_start": float(t[start]),
            "t_end_stop": float(t[end]), "rise_time": float(t[peak]), "climb_time": climb}


def coupling_alternation(history, features):
    """The block-to-block alternation of the valve-inlet pressure [Pa], during the stroke
    (switch to forward end-stop) and after it.

    The RMS of the second difference of p_s over consecutive coupling blocks, divided by 4:
    the amplitude a of a period-two oscillation +-a, and near 0 for a history the blocks
    resolve. A choking supply pipe can make the line coupling alternate between a choked and
    an open block; the chamber pressures average it, the feature values do not show it, so the
    fit reports it.
    """
    p = np.asarray(history["supply_pressure"])
    end = int(np.searchsorted(np.asarray(history["time"]), features["t_end_stop"]))

    def amplitude(part):
        if len(part) < 3:
            return 0.0
        return float(np.sqrt(np.mean((part[2:] - 2.0 * part[1:-1] + part[:-2]) ** 2)) / 4.0)

    return {"stroke": amplitude(p[:end + 1]), "after": amplitude(p[end:])}


def _feature_vector(features):
    return np.array([features[name] for name in _FEATURES])


def _jacobian_uncertainty(jacobian):
    """Standard uncertainties and correlation of the fit coordinates from the Jacobian of the
    normalised residuals (each divided by its target's standard uncertainty)."""
    covariance = np.linalg.pinv(jacobian.T @ jacobian)
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    correlation = covariance / np.outer(sigma, sigma) if np.all(sigma > 0) else None
    return covariance, sigma, correlation


def fit_figure21(plant, reading="gauge", *, start=None, case=FIT_CASE, window=FIT_WINDOW,
                 grid_spacing=FIT_GRID_SPACING, tolerance=1e-3, sensitivity=True,
                 check_grid_spacing=PAPER_GRID_SPACING, progress=None):
    """Fit the meter-out conductance and the supply bore to the described Figure 21.

    Parameters
    ----------
    plant : Plant
    reading : {"gauge", "absolute"}
        How the described pressures are read (:func:`figure21_target`).
    start : RigParameters, optional
        Starting point (default 3e-8 m^3/(s Pa) and 4 mm).
    case, window, grid_spacing
        As :func:`first_stroke`.
    tolerance : float
        ``xtol`` and ``ftol`` of :func:`scipy.optimize.least_squares`.
    sensitivity : bool
        Also evaluate the features with the regulator's conductance / 10, its time constant
        x 10 and the vessel / 10 (the parameters the fit leaves at their assumed values).
    check_grid_spacing : float or None
        A second grid [m] on which the fitted stroke is rerun (default the paper's 10 mm).
    progress : callable, optional
        ``progress(evaluation, parameters, features, normalised_residual)`` after each model
        evaluation.

    Returns
    -------
    dict
        ``reading``, ``case``, ``target`` (values and sigmas [Pa abs]), ``parameters``
        (RigParameters), ``coordinates`` and ``coordinate_sigmas`` (log10(C/1e-9) [-], bore
        [m]), ``correlation``, ``throttle_beta_conductance_range`` (C at -1 / +1 sigma),
        ``supply_pipe_diameter_sigma`` [m], ``features`` (:func:`alpha_features` at the
        fit), ``residual_Pa`` (model - target per feature), ``normalised_residual``,
        ``chi_square`` (sum of squares of the normalised residual), ``degrees_of_freedom``,
        ``evaluations``, ``status`` and ``message`` of the optimiser, ``history`` (the fitted
        stroke), ``coupling_alternation_Pa`` (:func:`coupling_alternation` of it),
        ``check_grid_spacing_m``, ``check_features`` and ``check_coupling_alternation_Pa``
        (the fitted stroke on the check grid),
        ``sensitivity`` (per parameter left out: the change of each feature [Pa]),
        ``elapsed`` [s].
    """
    from scipy.optimize import least_squares

    started = time.perf_counter()
    machine = plant.machines[0]
    target = figure21_target(reading, ambient_pressure=plant.ambient.pressure,
                             nominal_pressure=machine.supply_pressure)
    start = start or RigParameters(throttle_beta_conductance=3e-8, supply_pipe_diameter=4e-3)
    evaluations = []

    def residual(theta):
        parameters = RigParameters.from_coordinates(theta)
        history = first_stroke(plant, parameters, case=case, window=window,
                               grid_spacing=grid_spacing)
        features = alpha_features(history)
        normalised = (_feature_vector(features) - target["values"]) / target["sigmas"]
        evaluations.append((parameters, features, normalised))
        if progress:
            progress(len(evaluations), parameters, features, normalised)
        return normalised

    lower = np.array([_BOUNDS[0][0], _BOUNDS[0][1]])
    upper = np.array([_BOUNDS[1][0], _BOUNDS[1][1]])
    theta0 = np.clip(start.coordinates(), lower, upper)
    result = least_squares(residual, theta0, bounds=(lower, upper), x_scale=[0.3, 5e-4],
                           diff_step=[0.01, 0.01], xtol=tolerance, ftol=tolerance,
                           method="trf")
    parameters = RigParameters.from_coordinates(result.x)
    history = first_stroke(plant, parameters, case=case, window=window,
                           grid_spacing=grid_spacing)
    features = alpha_features(history)
    normalised = (_feature_vector(features) - target["values"]) / target["sigmas"]
    _, sigma, correlation = _jacobian_uncertainty(result.jac)
    log_c, log_sigma = float(result.x[0]), float(sigma[0])
    outcome = {
        "reading": reading, "case": case, "window_s": window, "grid_spacing_m": grid_spacing,
        "target": {"features": list(_FEATURES), "values_Pa": target["values"].tolist(),
                   "sigmas_Pa": target["sigmas"].tolist()},
        "parameters": parameters,
        "coordinates": result.x.tolist(), "coordinate_sigmas": sigma.tolist(),
        "correlation": None if correlation is None else correlation.tolist(),
        "throttle_beta_conductance_range": [
            _CONDUCTANCE_UNIT * 10.0 ** (log_c - log_sigma),
            _CONDUCTANCE_UNIT * 10.0 ** (log_c + log_sigma)],
        "supply_pipe_diameter_sigma_m": float(sigma[1]),
        "features": features,
        "residual_Pa": (_feature_vector(features) - target["values"]).tolist(),
        "normalised_residual": normalised.tolist(),
        "chi_square": float(np.sum(normalised ** 2)),
        "degrees_of_freedom": len(_FEATURES) - len(result.x),
        "evaluations": len(evaluations), "status": int(result.status),
        "message": str(result.message), "history": history,
    }
    outcome["coupling_alternation_Pa"] = coupling_alternation(history, features)
    if check_grid_spacing is not None:
        check = first_stroke(plant, parameters, case=case, window=window,
                             grid_spacing=check_grid_spacing)
        outcome["check_grid_spacing_m"] = float(check_grid_spacing)
        outcome["check_features"] = alpha_features(check)
        outcome["check_coupling_alternation_Pa"] = coupling_alternation(
            check, outcome["check_features"])
    if sensitivity:
        outcome["sensitivity"] = _sensitivity(plant, parameters, features, case=case,
                                              window=window, grid_spacing=grid_spacing)
    outcome["elapsed"] = time.perf_counter() - started
    return outcome


def _sensitivity(plant, parameters, features, **options):
    """Feature changes [Pa] when a parameter the fit leaves alone is changed tenfold."""
    machine = plant.machines[0]
    changes = {
        "regulator sonic conductance / 10": {
            "sonic_conductance": machine.regulator.sonic_conductance / 10.0},
        "regulator time constant x 10": {"time_constant": machine.regulator.time_constant * 10},
        "vessel volume / 10": {"vessel_volume": machine.vessel.volume / 10.0},
    }
    rows = {}
    for name, change in changes.items():
        other = alpha_features(first_stroke(plant, parameters, supply_changes=change,
                                            **options))
        rows[name] = {key: other[key] - features[key] for key in _FEATURES}
    return rows


def fitted_plant_yaml(config_text, parameters, *, machine_index=0, base_dir=None):
    """A plant YAML with the fitted supply bore on every unit of one machine.

    Parameters
    ----------
    config_text : str
        A plant YAML (e.g. ``config/plant.yaml``'s text); anchors and merge keys are
        resolved.
    parameters : RigParameters
    machine_index : int
        The machine whose units' ``supply_pipe.inner_diameter`` is set.
    base_dir : path, optional
        The original file's folder: relative ``record`` paths in it are made absolute, so the
        YAML loads from anywhere.

    Returns
    -------
    str
        YAML that :func:`pneumo_twin.config.load_plant_text` reads.
    """
    from pathlib import Path

    import yaml

    from pneumo_twin.config import parse_yaml

    document = parse_yaml(config_text)

    def absolute_records(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if (key == "record" and isinstance(value, str) and base_dir is not None
                        and not Path(value).is_absolute()):
                    node[key] = str((Path(base_dir) / value).resolve())
                else:
                    absolute_records(value)
        elif isinstance(node, list):
            for value in node:
                absolute_records(value)

    absolute_records(document)
    machine = document["plant"]["machines"][machine_index]
    for unit in machine["units"]:
        pipe = dict(unit.get("supply_pipe") or {})
        pipe["inner_diameter"] = float(parameters.supply_pipe_diameter)
        unit["supply_pipe"] = pipe
    header = ("# The default plant with the vessel -> valve line's effective bore fitted to the\n"
              "# paper's Figure 21 (pneumo-twin extended --fit-figure-21; docs/extended.md).\n"
              f"# Fitted meter-out conductance of that experiment (not a plant setting): "
              f"{parameters.throttle_beta_conductance:.4g} m^3/(s Pa).\n")
    return header + yaml.safe_dump(document, sort_keys=False, default_flow_style=None)


def figure21_figure(fits, path, *, assumed=None):
    """The described target against the fitted model's chamber-alpha history (PNG).

    Parameters
    ----------
    fits : list of dict
        :func:`fit_figure21` results (one per reading); each is drawn with its target's
        features as bands (value +- sigma) at the model's feature times.
    path : path
    assumed : dict, optional
        A :func:`first_stroke` history on the assumed rig (drawn for contrast).

    Returns
    -------
    pathlib.Path
    """
    from pneumo_twin.studies.figures import _pyplot, _save

    plt = _pyplot()
    fig, axes = plt.subplots(1, len(fits), figsize=(6.2 * len(fits), 4.6), squeeze=False)
    for ax, fit in zip(axes[0], fits):
        history, features = fit["history"], fit["features"]
        t = 1e3 * np.asarray(history["time"])
        ax.plot(t, 1e-6 * np.asarray(history["chamber_pressure_alpha"]), color="#c0392b",
                lw=1.6, label="p_calpha, fitted model")
        ax.plot(t, 1e-6 * np.asarray(history["chamber_pressure_beta"]), color="#2471a3",
                lw=1.0, ls="--", label="p_cbeta, fitted model")
        if assumed is not None:
            ax.plot(1e3 * np.asarray(assumed["time"]),
                    1e-6 * np.asarray(assumed["chamber_pressure_alpha"]), color="0.55",
                    lw=1.0, label="p_calpha, assumed rig (1 m/s, 8 mm)")
        values, sigmas = fit["target"]["values_Pa"], fit["target"]["sigmas_Pa"]
        times = (features["t_peak"], features["t_dip"], t[-1] / 1e3)
        for n, (name, value, sigma, when) in enumerate(zip(fit["target"]["features"], values,
                                                           sigmas, times)):
            ax.errorbar([1e3 * when], [1e-6 * value], yerr=[1e-6 * sigma], fmt="ks",
                        capsize=4, label="described (text), +-1 sigma" if n == 0 else None)
            ax.annotate(name, (1e3 * when, 1e-6 * value), textcoords="offset points",
                        xytext=(6, -12), fontsize=8)
        ax.axvline(1e3 * features["t_end_stop"], color="0.5", lw=0.7, ls=":")
        parameters = fit["parameters"]
        ax.set_title(f"{fit['reading']} reading: C_beta = "
                     f"{parameters.throttle_beta_conductance:.3g} m$^3$/(s Pa), supply bore "
                     f"{1e3 * parameters.supply_pipe_diameter:.2f} mm", fontsize=9)
        ax.set_xlabel("time from the forward switch [ms] (dotted: forward end-stop)")
        ax.set_ylabel("pressure [MPa, absolute]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle("Figure 21: the described chamber-alpha history (the text has no time axis: "
                 "the markers sit at the model's times)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def fit_markdown(fits):
    """The fits as Markdown: parameters with uncertainties, features against the target, the
    residual, and the features' sensitivity to the parameters left at their assumed values."""
    lines = ["| reading | C_beta [m^3/(s Pa)] (-1 / +1 sigma) | supply bore [mm] | correlation "
             "| evaluations | chi^2 (dof) |", "|---|---|---|---|---|---|"]
    for fit in fits:
        p, (low, high) = fit["parameters"], fit["throttle_beta_conductance_range"]
        correlation = ("" if fit["correlation"] is None
                       else f"{fit['correlation'][0][1]:+.2f}")
        lines.append(
            f"| {fit['reading']} | {p.throttle_beta_conductance:.3g} ({low:.3g} / {high:.3g}) "
            f"| {1e3 * p.supply_pipe_diameter:.2f} +- "
            f"{1e3 * fit['supply_pipe_diameter_sigma_m']:.2f} | {correlation} | "
            f"{fit['evaluations']} | {fit['chi_square']:.3f} ({fit['degrees_of_freedom']}) |")
    lines += ["", "| reading | feature | target [MPa abs] | sigma [MPa] | model [MPa abs] | "
                  "residual [kPa] | residual / sigma | at [ms] |",
              "|---|---|---|---|---|---|---|---|"]
    for fit in fits:
        features = fit["features"]
        times = {"peak": features["t_peak"], "dip": features["t_dip"], "final": fit["window_s"]}
        for name, value, sigma, residual, normalised in zip(
                fit["target"]["features"], fit["target"]["values_Pa"],
                fit["target"]["sigmas_Pa"], fit["residual_Pa"], fit["normalised_residual"]):
            lines.append(f"| {fit['reading']} | {name} | {value / 1e6:.4f} | {sigma / 1e6:.3f} | "
                         f"{features[name] / 1e6:.4f} | {residual / 1e3:+.1f} | "
                         f"{normalised:+.2f} | {1e3 * times[name]:.0f} |")
    lines += ["", "| reading | motion start [ms] | forward end-stop [ms] | rise to the peak [ms] "
                  "| climb, dip to 90 % [ms] |", "|---|---|---|---|---|"]
    for fit in fits:
        f = fit["features"]
        lines.append(f"| {fit['reading']} | {1e3 * f['t_start']:.0f} | {1e3 * f['t_end_stop']:.0f}"
                     f" | {1e3 * f['rise_time']:.0f} | {1e3 * f['climb_time']:.0f} |")
    if any("check_features" in fit for fit in fits):
        lines += ["", "| reading | grid [mm] | peak / dip / final [MPa abs] | change vs the fit's "
                      "grid [kPa] | p_s block alternation, stroke / after [kPa] |",
                  "|---|---|---|---|---|"]
        for fit in fits:
            if "check_features" not in fit:
                continue
            check, own = fit["check_features"], fit["features"]
            for grid, features, alternation, change in (
                    (fit["grid_spacing_m"], own, fit["coupling_alternation_Pa"], False),
                    (fit["check_grid_spacing_m"], check, fit["check_coupling_alternation_Pa"],
                     True)):
                lines.append(
                    f"| {fit['reading']} | {1e3 * grid:g} | "
                    + " / ".join(f"{features[k] / 1e6:.4f}" for k in _FEATURES) + " | "
                    + (" / ".join(f"{(check[k] - own[k]) / 1e3:+.1f}" for k in _FEATURES)
                       if change else "") + " | "
                    + f"{alternation['stroke'] / 1e3:.1f} / {alternation['after'] / 1e3:.1f} |")
    if any("sensitivity" in fit for fit in fits):
        lines += ["", "| reading | left at its assumed value | change of peak / dip / final "
                      "[kPa] |", "|---|---|---|"]
        for fit in fits:
            for name, change in fit.get("sensitivity", {}).items():
                lines.append(f"| {fit['reading']} | {name} | {change['peak'] / 1e3:+.2f} / "
                             f"{change['dip'] / 1e3:+.2f} / {change['final'] / 1e3:+.2f} |")
    return "\n".join(lines)


def section_42_markdown(fitted_rows, assumed_rows):
    """The Section 4.2 table with the fitted supply next to the assumed rig's (Markdown).

    Parameters
    ----------
    fitted_rows, assumed_rows : list of dict
        :func:`~pneumo_twin.studies.extended_comparison.comparison_row` rows of the same
        cases on the fitted and on the assumed plant.
    """
    lines = ["| case | E_c extended, fitted supply [J] | E_c extended, assumed rig [J] | "
             "E_c DTVA [J] | extended vs DTVA, fitted / assumed | E_ss [J] | "
             "overestimation, fitted [%] | overestimation, assumed [%] | overestimation, "
             "DTVA [%] | p_s min fitted / assumed [MPa] | forward stroke fitted / assumed / "
             "DTVA [s] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    assumed = {row["case"]: row for row in assumed_rows}
    for row in fitted_rows:
        other = assumed[row["case"]]
        lines.append(
            f"| {row['case']} | {row['E_c_extended_J']:.2f} | {other['E_c_extended_J']:.2f} | "
            f"{row['E_c_dtva_J']:.2f} | {row['extended_vs_dtva_pct']:+.2f} / "
            f"{other['extended_vs_dtva_pct']:+.2f} % | {row['E_ss_J']:.2f} | "
            f"**{row['overestimation_pct']:.2f}** | {other['overestimation_pct']:.2f} | "
            f"{row['overestimation_dtva_pct']:.2f} | {row['p_s_min_Pa'] / 1e6:.3f} / "
            f"{other['p_s_min_Pa'] / 1e6:.3f} | {row['forward_motion_time_extended_s']:.3f} / "
            f"{other['forward_motion_time_extended_s']:.3f} / "
            f"{row['forward_motion_time_dtva_s']:.3f} |")
    return "\n".join(lines)
