"""The measured routes: air mass per cycle from a flow record, P_spec from a tank filling.

Paper Section 2.4, steps 1b-3b: with the work cycle configured, a flow meter at section E (the
supply line of the 5/2 directional valve) records the mass flow; the air mass of each cycle is
its integral between cycle boundaries. The boundaries come from the valve command's rising
edges (the start of each forward stroke) or from a cycle-marker column. A record may instead
hold the cumulative mass, which is what the twin's ROS topic publishes.

Offers
------
CycleMeasurement
    Per-cycle start times, durations and air masses of a record.
rising_edges
    Times at which a command signal switches on, with hysteresis [s].
marker_boundaries
    Times at which a cycle-marker signal increases [s].
cumulative_mass
    Trapezoidal running integral of a mass flow [kg].
cycle_masses
    Per-cycle masses from a cumulative mass and boundary times [kg].
measure_cycles
    The measured route on arrays.
measure_record
    The measured route on a CSV record (:mod:`pneumo_twin.records`).
specific_power_curve
    The compressor's :class:`~pneumo_twin.physics.compressor.SpecificPowerCurve` from a
    ``Compressor`` parameter set: constant, or fitted to its tank-filling record.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import Compressor, Plant
from pneumo_twin.physics.compressor import (DEFAULT_DEGREE, DEFAULT_WINDOW, SpecificPowerCurve,
                                            analyse_tank_filling)
from pneumo_twin.physics.energy import cycle_energy
from pneumo_twin.records import RecordError, read_flow_record, read_tank_filling_record

__all__ = ["CycleMeasurement", "rising_edges", "marker_boundaries", "cumulative_mass",
           "cycle_masses", "measure_cycles", "measure_record", "specific_power_curve",
           "plant_specific_energy"]


@dataclass(frozen=True)
class CycleMeasurement:
    """Air mass of each complete cycle of a record.

    Attributes
    ----------
    start : numpy.ndarray
        Cycle start times [s] (a boundary).
    duration : numpy.ndarray
        Cycle durations [s] (to the next boundary).
    mass : numpy.ndarray
        Air mass drawn in each cycle m_c [kg].
    boundary : str
        What delimited the cycles: ``"valve_command"`` or ``"cycle_marker"``.
    integrated : str
        ``"mass_flow"`` (trapezoid of the flow) or ``"cumulative_mass"`` (differences).
    """

    start: np.ndarray
    duration: np.ndarray
    mass: np.ndarray
    boundary: str
    integrated: str

    @property
    def count(self) -> int:
        """Number of complete cycles [-]."""
        return int(self.mass.size)

    @property
    def mean_mass(self) -> float:
        """Mean air mass per cycle [kg]."""
        return float(np.mean(self.mass))

    @property
    def mean_duration(self) -> float:
        """Mean cycle duration [s]."""
        return float(np.mean(self.duration))

    def energy(self, specific_energy: float) -> np.ndarray:
        """E_c of each cycle (Eq. 31) at e_m [J/kg] -> [J]."""
        return np.asarray(cycle_energy(specific_energy, self.mass), dtype=float)


def rising_edges(time: np.ndarray, signal: np.ndarray, threshold: float | None = None,
                 hysteresis: float = 0.1) -> np.ndarray:
    """Times at which ``signal`` switches on [s].

    Parameters
    ----------
    time : array_like
        Sample times [s], strictly increasing.
    signal : array_like
        Command samples (any unit, e.g. 0/1 or 0/24 V).
    threshold : float, optional
        Switching level [unit of ``signal``]; default the midpoint of its range.
    hysteresis : float, optional
        Half-width of the dead band around the threshold, as a fraction of the signal's range
        [-]; a rise counts once the signal exceeds threshold + band after having been below
        threshold - band, so chatter or noise on the command cannot add edges.

    Returns
    -------
    numpy.ndarray
        Edge times [s]: the threshold crossing, interpolated linearly between the two samples
        around it.
    """
    t = np.asarray(time, dtype=float)
    u = np.asarray(signal, dtype=float)
    low_value, high_value = float(np.min(u)), float(np.max(u))
    span = high_value - low_value
    if span <= 0.0:
        return np.empty(0)
    level = 0.5 * (low_value + high_value) if threshold is None else float(threshold)
    band = hysteresis * span
    state = np.where(u >= level + band, 1, np.where(u <= level - band, -1, 0))
    # Carry the last definite state through the dead band.
    definite = np.flatnonzero(state != 0)
    if definite.size == 0:
        return np.empty(0)
    carried_index = np.maximum.accumulate(np.where(state != 0, np.arange(u.size), -1))
    carried = np.where(carried_index >= 0, state[np.maximum(carried_index, 0)], 0)
    rises = np.flatnonzero((carried[1:] == 1) & (carried[:-1] == -1)) + 1
    edges = []
    for i in rises:
        j = i
        while j > 0 and u[j - 1] >= level:  # back to the last sample below the level
            j -= 1
        if j == 0:
            edges.append(t[0])
            continue
        u0, u1 = u[j - 1], u[j]
        fraction = (level - u0) / (u1 - u0) if u1 != u0 else 1.0
        edges.append(t[j - 1] + fraction * (t[j] - t[j - 1]))
    return np.asarray(edges, dtype=float)


def marker_boundaries(time: np.ndarray, marker: np.ndarray) -> np.ndarray:
    """Times of the samples at which a cycle marker increases [s].

    A marker may be a counter (0, 1, 2, ...) or a pulse (0, 1, 0, ...): each increase is a
    cycle start; decreases are ignored.
    """
    t = np.asarray(time, dtype=float)
    m = np.asarray(marker, dtype=float)
    return t[np.flatnonzero(np.diff(m) > 0) + 1]


def cumulative_mass(time: np.ndarray, mass_flow: np.ndarray) -> np.ndarray:
    """Running trapezoidal integral of a mass flow, 0 at the first sample [kg].

    Parameters
    ----------
    time : array_like
        Sample times [s].
    mass_flow : array_like
        Mass flow [kg/s], signed (positive into the actuation unit).

    Notes
    -----
    Linear in the samples, so zero-mean noise on the flow leaves the integral unbiased; a
    constant offset of the flow meter is not removed (it adds offset * duration per cycle).
    """
    t = np.asarray(time, dtype=float)
    q = np.asarray(mass_flow, dtype=float)
    return np.concatenate([[0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t))])


def cycle_masses(time: np.ndarray, cumulative: np.ndarray, boundaries: np.ndarray
                 ) -> np.ndarray:
    """Air mass of each cycle between consecutive boundary times [kg].

    Parameters
    ----------
    time : array_like
        Sample times [s].
    cumulative : array_like
        Cumulative mass at each sample [kg].
    boundaries : array_like
        Cycle boundary times [s], increasing, inside the record.

    Returns
    -------
    numpy.ndarray
        M(b_{k+1}) - M(b_k) for each pair of consecutive boundaries, M interpolated linearly.
    """
    values = np.interp(np.asarray(boundaries, dtype=float), np.asarray(time, dtype=float),
                       np.asarray(cumulative, dtype=float))
    return np.diff(values)


def measure_cycles(time: np.ndarray, *, mass_flow: np.ndarray | None = None,
                   cumulative: np.ndarray | None = None, valve_command: np.ndarray | None = None,
                   cycle_marker: np.ndarray | None = None,
                   threshold: float | None = None) -> CycleMeasurement:
    """The measured route (paper steps 1b-3b) on arrays.

    Parameters
    ----------
    time : array_like
        Sample times [s], strictly increasing.
    mass_flow : array_like, optional
        Mass flow at section E [kg/s]; give it or ``cumulative``.
    cumulative : array_like, optional
        Cumulative mass at section E [kg].
    valve_command : array_like, optional
        Directional valve command u; cycles start at its rising edges.
    cycle_marker : array_like, optional
        Cycle marker; cycles start where it increases. Used when no ``valve_command`` is given.
    threshold : float, optional
        Switching level of ``valve_command`` (default: midpoint of its range).

    Returns
    -------
    CycleMeasurement
        One entry per complete cycle (from one boundary to the next); the partial cycles
        before the first and after the last boundary are dropped.

    Raises
    ------
    DomainError
        Without a flow and a cycle signal, or with fewer than two boundaries.
    """
    t = np.asarray(time, dtype=float)
    if (mass_flow is None) == (cumulative is None):
        raise DomainError("mass_flow", None, "given, or cumulative (exactly one of them)")
    if valve_command is not None:
        boundaries, boundary = rising_edges(t, valve_command, threshold), "valve_command"
    elif cycle_marker is not None:
        boundaries, boundary = marker_boundaries(t, cycle_marker), "cycle_marker"
    else:
        raise DomainError("valve_command", None, "given, or cycle_marker")
    if boundaries.size < 2:
        raise DomainError(boundary, f"{boundaries.size} cycle start(s)",
                          "at least 2 cycle starts (one complete cycle) in the record")
    if mass_flow is not None:
        running, integrated = cumulative_mass(t, mass_flow), "mass_flow"
    else:
        running, integrated = np.asarray(cumulative, dtype=float), "cumulative_mass"
    return CycleMeasurement(start=boundaries[:-1], duration=np.diff(boundaries),
                            mass=cycle_masses(t, running, boundaries), boundary=boundary,
                            integrated=integrated)


def measure_record(path: str | Path, *, threshold: float | None = None) -> CycleMeasurement:
    """The measured route on a CSV flow record.

    Parameters
    ----------
    path : str or os.PathLike
        A record with ``time_s``, ``mass_flow_kg_per_s`` or ``cumulative_mass_kg``, and
        ``valve_command`` or ``cycle_marker`` (see :mod:`pneumo_twin.records`). If both a flow
        and a cumulative mass are present the flow is integrated; if both a command and a
        marker are present the command delimits the cycles.
    threshold : float, optional
        Switching level of the valve command.

    Returns
    -------
    CycleMeasurement

    Raises
    ------
    RecordError
        A bad record, or one without a complete cycle (named at its command column).
    """
    record = read_flow_record(path)
    try:
        return measure_cycles(
            record["time"],
            mass_flow=record.columns.get("mass_flow"),
            cumulative=None if "mass_flow" in record else record["cumulative_mass"],
            valve_command=record.columns.get("valve_command"),
            cycle_marker=None if "valve_command" in record else record["cycle_marker"],
            threshold=threshold)
    except DomainError as error:
        quantity = "valve_command" if "valve_command" in record else "cycle_marker"
        raise RecordError(record.path, f"{error.value}: need {error.constraint}",
                          column=record.names[quantity]) from None


def specific_power_curve(compressor: Compressor, config_dir: str | Path | None = None, *,
                         tank_temperature: float | None = None, window: float | None = None,
                         degree: int | None = None) -> SpecificPowerCurve:
    """The specific power curve of a ``Compressor`` parameter set.

    Parameters
    ----------
    compressor : Compressor
        With ``specific_power`` (a ``SpecificPowerSource``), ``inlet_pressure`` [Pa abs] and
        ``inlet_temperature`` [K].
    config_dir : str or os.PathLike, optional
        Folder of the configuration file, against which a relative ``record`` path is
        resolved (default: the working directory; the plant loader already resolves it).
    tank_temperature : float, optional
        Tank air temperature T_a [K] of the record (Eq. 27); default the source's
        ``tank_temperature``, else the inlet temperature.
    window : float, optional
        Regression window [s] of the tank-filling analysis; default the source's ``window``.
    degree : int, optional
        Polynomial degree of the fit; default the source's ``fit_degree``.

    Returns
    -------
    SpecificPowerCurve

    Raises
    ------
    RecordError
        A bad tank-filling record.
    DomainError
        An analysis that cannot run on the record (too short for the window, pressure not
        rising).
    """
    source = compressor.specific_power
    if source.mode == "constant":
        return SpecificPowerCurve.constant(
            source.specific_power, inlet_pressure=compressor.inlet_pressure,
            inlet_temperature=compressor.inlet_temperature,
            source=f"the constant P_spec of compressor {compressor.name}")
    path = Path(source.record)
    if not path.is_absolute() and config_dir is not None:
        path = Path(config_dir) / path
    record = read_tank_filling_record(path)
    tank_volume = _first_given(source.tank_volume, record.metadata_float("tank_volume_m3"))
    if tank_volume is None:
        raise DomainError("compressor.specific_power.tank_volume", None,
                          f"> 0 m^3: give it, or a '# tank_volume_m3: ...' line in {path}")
    analysis = analyse_tank_filling(
        record["time"], record["tank_pressure"], record["electric_power"], tank_volume,
        inlet_pressure=compressor.inlet_pressure, inlet_temperature=compressor.inlet_temperature,
        tank_temperature=_first_given(tank_temperature, source.tank_temperature),
        window=_first_given(window, source.window, DEFAULT_WINDOW))
    return SpecificPowerCurve.fit(analysis,
                                  degree=_first_given(degree, source.fit_degree, DEFAULT_DEGREE),
                                  source=f"the tank-filling record {path}")


def plant_specific_energy(plant: Plant, config_dir: str | Path | None = None) -> float:
    """e_m = P_spec / rho_1 of the plant's compressor at p_d (paper Eq. 30) [J/kg].

    The compressor's operating point is the plant distribution pressure; every setting of the
    specific power (record, window, fit degree, tank temperature) comes from the plant.

    Raises
    ------
    RecordError, DomainError
        As :func:`specific_power_curve`, and for p_d outside the record's pressure range.
    """
    curve = specific_power_curve(plant.compressor, config_dir)
    return float(curve.specific_energy(plant.distribution_pressure))


def _first_given(*values):
    return next((value for value in values if value is not None), None)
