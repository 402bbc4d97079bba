"""A unit's model driven by a measured record, and the paper's modelling errors (Table 1).

Paper Section 2.3: the valve commands and the supply pressure p_s recorded on the rig drive the
model (p_s as a time-varying boundary condition), and the simulated x, p_c,alpha and p_c,beta
are compared with the recorded ones.

Offers
------
ScheduledValveCommand
    A ``ValveController`` that switches at given times (the record's switches).
replay_record
    Simulate a unit through a :class:`~pneumo_twin.models.unit_record.UnitRecord`.
Replay
    The simulated traces at the record's sample times.
modelling_errors
    Table 1 of the paper: t_es error, x_rms, p_c,alpha,rms, p_c,beta,rms [%].
ModellingErrors, Motion
    Their values, and the time to end-stop of each motion.
residuals
    The same errors sample by sample, the vector a calibration minimises.
time_to_end_stop
    Time from a valve switch to the end-stop contact of a position trace [s].
cycle_air_masses
    Air mass per cycle of the record's own flow column and of the replay [kg].
SensorModel, synthetic_unit_record
    The transducers of the paper's rig, and a record made by the model through them.

Definitions (paper Section 2.3)
-------------------------------
With N samples of the record, measured x_k, p_z,k and simulated x^_k, p^_z,k at the same
times, s the configured stroke and t_es the time from a valve switch to the end-stop:

- ``t~_es = 100 (t_es,exp - t_es) / t_es,exp`` [%], over every motion of the record whose
  end-stop both traces reach: ``100 (sum t_es,exp - sum t_es) / sum t_es,exp`` (the paper's
  value for a record of one motion);
- ``x~_rms = 100 sqrt(mean_k (x^_k - x_k)^2) / s`` [%];
- ``p~_cz,rms = 100 sqrt(mean_k (p^_z,k - p_z,k)^2) / (p_max - p_min)`` [%], with p_max and
  p_min the highest and lowest measured pressure of either chamber: the full range of the
  pressure variation of the record (both chambers share it, so a chamber that hardly varies
  in a record does not inflate its figure).
"""

from __future__ import annotations

import dataclasses
import math
import time as clock
from dataclasses import dataclass, field

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.actuation_unit import ActuationUnitModel
from pneumo_twin.models.measured import cumulative_mass, cycle_masses, rising_edges
from pneumo_twin.models.parameters import Ambient, HeatExchange

__all__ = ["ScheduledValveCommand", "replay_record", "Replay", "modelling_errors",
           "ModellingErrors", "Motion", "residuals", "pressure_range", "time_to_end_stop",
           "cycle_air_masses",
           "SensorModel", "synthetic_unit_record", "with_heat_exchange", "END_STOP_TOLERANCE"]

END_STOP_TOLERANCE = 0.002
"""A trace has reached its end-stop when it is within this fraction of the stroke of the
position it rests at by the end of the phase [-]."""

_REST_FRACTION = 0.1   # the last 10 % of a phase give its rest position


class ScheduledValveCommand:
    """Valve command u switching at given times (a ``ValveController``; events are ignored).

    Parameters
    ----------
    initial : float
        u before the first switch [-].
    switch_times : array_like
        Switch times [s], increasing.
    commands : array_like
        u after each switch [-].
    """

    def __init__(self, initial, switch_times, commands):
        self.initial = float(initial)
        self.switch_times = np.asarray(switch_times, dtype=float)
        self.commands = np.asarray(commands, dtype=float)

    def command(self, time):
        """u in force at ``time`` [-]."""
        index = int(np.searchsorted(self.switch_times, time, side="right"))
        return self.initial if index == 0 else float(self.commands[index - 1])

    def next_switch_time(self, time):
        """First switch after ``time`` [s], inf if none."""
        index = int(np.searchsorted(self.switch_times, time, side="right"))
        return float(self.switch_times[index]) if index < self.switch_times.size else math.inf

    def on_event(self, kind, time):
        """End-stop events do not change a recorded command."""

    def rewind(self, time):
        """Nothing to forget: the schedule is fixed."""


@dataclass(frozen=True)
class Replay:
    """Simulated traces at the record's sample times.

    Attributes
    ----------
    time : ndarray
        The record's sample times [s].
    position : ndarray
        x [m].
    chamber_pressure_alpha, chamber_pressure_beta : ndarray
        Absolute [Pa].
    supply_mass : ndarray
        Cumulative mass drawn through the supply port since the first sample [kg].
    heat_mode : str
        Heat exchange simulated.
    unit : ActuationUnit
        The parameters simulated.
    elapsed : float
        Wall-clock time of the simulation [s].
    """

    time: np.ndarray = field(repr=False)
    position: np.ndarray = field(repr=False)
    chamber_pressure_alpha: np.ndarray = field(repr=False)
    chamber_pressure_beta: np.ndarray = field(repr=False)
    supply_mass: np.ndarray = field(repr=False)
    heat_mode: str
    unit: object = field(repr=False)
    elapsed: float


def with_heat_exchange(unit, heat):
    """``unit`` with heat exchange ``heat``: None (keep), ``"isothermal"``, ``"adiabatic"``, a
    ``HeatExchange``, or ``"convective:H"`` with H [W/(m^2 K)]."""
    if heat is None:
        return unit
    if isinstance(heat, HeatExchange):
        return dataclasses.replace(unit, heat_exchange=heat)
    mode, _, coefficient = str(heat).partition(":")
    if mode == "convective":
        try:
            value = float(coefficient)
        except ValueError:
            raise DomainError("heat", heat, "convective:H with H >= 0 W/(m^2 K)") from None
        return dataclasses.replace(unit, heat_exchange=HeatExchange(
            mode="convective", heat_transfer_coefficient=value))
    if mode not in ("isothermal", "adiabatic") or coefficient:
        raise DomainError("heat", heat, "isothermal, adiabatic or convective:H")
    return dataclasses.replace(unit, heat_exchange=HeatExchange(mode=mode))


def _initial_state(record, ambient, stroke):
    """y of Eq. 16 at the first sample: the mean of the samples before the first switch
    (at most 10), at rest, pipes at the chamber pressures, every temperature T_a."""
    before = max(1, min(10, int(np.searchsorted(record.time, record.switch_times[0]))))
    x = float(np.clip(np.mean(record.position[:before]), 0.0, stroke))
    p_alpha = float(np.mean(record.chamber_pressure_alpha[:before]))
    p_beta = float(np.mean(record.chamber_pressure_beta[:before]))
    temperature = ambient.temperature
    return np.array([temperature, p_alpha, temperature, p_alpha, x, 0.0,
                     temperature, p_beta, temperature, p_beta])


def replay_record(unit, record, ambient=None, *, heat=None, supply_temperature=None,
                  relative_tolerance=1e-5, orifice_in_parallel=False):
    """Simulate ``unit`` driven by the record's valve switches and supply pressure.

    Parameters
    ----------
    unit : ActuationUnit
        Parameters, orifice conductances resolved.
    record : UnitRecord
        The measured record.
    ambient : Ambient, optional
        p_a, absolute [Pa], and T_a [K].
    heat : str or HeatExchange, optional
        Heat exchange to simulate instead of the unit's (see :func:`with_heat_exchange`).
    supply_temperature : float, optional
        T_s [K]; T_a if omitted.
    relative_tolerance : float
        Integrator tolerance [-].
    orifice_in_parallel : bool
        As ``ActuationUnitModel``.

    Returns
    -------
    Replay

    Notes
    -----
    The valve switches at the record's switch times, each the middle of the two samples
    around the command's edge (the best estimate, within half a sample period). The model
    advances from one sample time to the next in one block, the supply pressure held at the
    mean of the two recorded p_s around it: p_s enters as a piecewise-constant boundary
    condition on the record's own time grid, and a dropped sample makes one longer block. The
    traces are the model's state at the sample times (no interpolation). The initial state
    comes from the samples before the first switch (the piston at rest).
    """
    started = clock.perf_counter()
    ambient = ambient if ambient is not None else Ambient()
    unit = with_heat_exchange(unit, heat)
    supply_temperature = ambient.temperature if supply_temperature is None else supply_temperature
    t, supply = record.time, record.supply_pressure
    controller = ScheduledValveCommand(record.initial_command, record.switch_times,
                                       record.switch_commands)
    model = ActuationUnitModel(unit, ambient, supply_pressure=float(supply[0]),
                               supply_temperature=supply_temperature,
                               valve_command=record.initial_command,
                               relative_tolerance=relative_tolerance,
                               orifice_in_parallel=orifice_in_parallel)
    model.reset(time=float(t[0]), valve_command=record.initial_command,
                supply_pressure=float(supply[0]), supply_temperature=supply_temperature,
                state=_initial_state(record, ambient, model.stroke))
    n = t.size
    x = np.empty(n)
    p_alpha = np.empty(n)
    p_beta = np.empty(n)
    mass = np.empty(n)
    state = model.state
    x[0], p_alpha[0], p_beta[0], mass[0] = state[4], state[1], state[7], 0.0
    held = 0.5 * (supply[:-1] + supply[1:])
    durations = np.diff(t)
    advance = model.advance
    for k in range(n - 1):
        block = advance(float(durations[k]), controller, float(held[k]), supply_temperature)
        y = block.state
        x[k + 1], p_alpha[k + 1], p_beta[k + 1] = y[4], y[1], y[7]
        mass[k + 1] = block.totals_end.supply_mass
    return Replay(time=t, position=x, chamber_pressure_alpha=p_alpha,
                  chamber_pressure_beta=p_beta, supply_mass=mass,
                  heat_mode=unit.heat_exchange.mode, unit=unit,
                  elapsed=clock.perf_counter() - started)


@dataclass(frozen=True)
class Motion:
    """One motion of the record: from a valve switch to the end-stop.

    Attributes
    ----------
    direction : str
        ``"forward"`` (u = 1) or ``"backward"``.
    switch_time : float
        The valve switch [s].
    measured, simulated : float
        Time to end-stop t_es,exp and t_es [s]; NaN when that trace does not reach it.
    """

    direction: str
    switch_time: float
    measured: float
    simulated: float

    @property
    def error_pct(self):
        """100 (t_es,exp - t_es) / t_es,exp [%] (NaN unless both reached the end-stop)."""
        return 100.0 * (self.measured - self.simulated) / self.measured


@dataclass(frozen=True)
class ModellingErrors:
    """The paper's Table 1 for one record and one simulation (module docstring).

    Attributes
    ----------
    time_to_end_stop_pct : float
        t~_es [%] over the motions both traces complete (NaN if none).
    position_rms_pct : float
        x~_rms [% of the stroke].
    chamber_pressure_alpha_rms_pct, chamber_pressure_beta_rms_pct : float
        p~_c,alpha,rms and p~_c,beta,rms [% of the full measured pressure range].
    motions : tuple of Motion
        Every motion of the record.
    stroke : float
        s [m].
    pressure_range : float
        p_max - p_min of the measured chamber pressures, both chambers [Pa].
    """

    time_to_end_stop_pct: float
    position_rms_pct: float
    chamber_pressure_alpha_rms_pct: float
    chamber_pressure_beta_rms_pct: float
    motions: tuple
    stroke: float
    pressure_range: float

    def as_dict(self):
        """The four figures by their Table 1 names [%]."""
        return {"t_es_error_pct": self.time_to_end_stop_pct,
                "x_rms_pct": self.position_rms_pct,
                "p_calpha_rms_pct": self.chamber_pressure_alpha_rms_pct,
                "p_cbeta_rms_pct": self.chamber_pressure_beta_rms_pct}


def time_to_end_stop(time, position, switch_time, end_time, forward, stroke,
                     tolerance=END_STOP_TOLERANCE):
    """Time from a valve switch to the end-stop of one position trace [s].

    Parameters
    ----------
    time, position : array_like
        The trace [s], [m].
    switch_time : float
        The valve switch [s].
    end_time : float
        End of the phase (next switch or end of record) [s].
    forward : bool
        Forward motion (towards x = s) or backward.
    stroke : float
        s [m].
    tolerance : float
        Fraction of the stroke [-].

    Returns
    -------
    float
        The first crossing of ``rest - tolerance s`` (forward; ``rest + tolerance s``
        backward) after the switch, interpolated between samples, minus ``switch_time``;
        ``rest`` is the median position over the last 10 % of the phase. NaN when the trace
        is still moving then (it spans more than ``tolerance s`` there: the phase ended before
        the end-stop), or does not move towards the end-stop by more than 10 tolerances.
    """
    t = np.asarray(time, dtype=float)
    x = np.asarray(position, dtype=float)
    inside = np.flatnonzero((t >= switch_time) & (t <= end_time))
    if inside.size < 3:
        return math.nan
    phase_t, phase_x = t[inside], x[inside]
    tail = phase_t >= end_time - _REST_FRACTION * (end_time - switch_time)
    sign = 1.0 if forward else -1.0
    band = tolerance * stroke
    if np.count_nonzero(tail) < 2 or np.ptp(phase_x[tail]) > band:
        return math.nan          # still moving at the end of the phase: no end-stop reached
    rest = float(np.median(phase_x[tail]))
    if sign * (rest - phase_x[0]) < 10.0 * band:
        return math.nan
    level = sign * rest - band
    reached = np.flatnonzero(sign * phase_x >= level)
    if reached.size == 0:
        return math.nan
    j = int(reached[0])
    if j == 0:
        return float(phase_t[0] - switch_time)
    x0, x1 = sign * phase_x[j - 1], sign * phase_x[j]
    fraction = (level - x0) / (x1 - x0) if x1 != x0 else 1.0
    return float(phase_t[j - 1] + fraction * (phase_t[j] - phase_t[j - 1]) - switch_time)


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


def modelling_errors(record, replay, stroke):
    """Table 1 of the paper for ``replay`` against ``record`` (module docstring).

    Parameters
    ----------
    record : UnitRecord
    replay : Replay
        Simulated at the record's sample times.
    stroke : float
        The configured stroke s [m].

    Returns
    -------
    ModellingErrors
    """
    ends = np.append(record.switch_times[1:], record.time[-1])
    motions = []
    for switch, end, command in zip(record.switch_times, ends, record.switch_commands):
        forward = command > 0.5
        motions.append(Motion(
            "forward" if forward else "backward", float(switch),
            time_to_end_stop(record.time, record.position, switch, end, forward, stroke),
            time_to_end_stop(replay.time, replay.position, switch, end, forward, stroke)))
    both = [m for m in motions if math.isfinite(m.measured) and math.isfinite(m.simulated)]
    measured_total = sum(m.measured for m in both)
    t_es = (100.0 * (measured_total - sum(m.simulated for m in both)) / measured_total
            if both and measured_total > 0 else math.nan)
    full_range = pressure_range(record)
    return ModellingErrors(
        time_to_end_stop_pct=t_es,
        position_rms_pct=100.0 * _rms(replay.position - record.position) / stroke,
        chamber_pressure_alpha_rms_pct=100.0 * _rms(
            replay.chamber_pressure_alpha - record.chamber_pressure_alpha) / full_range,
        chamber_pressure_beta_rms_pct=100.0 * _rms(
            replay.chamber_pressure_beta - record.chamber_pressure_beta) / full_range,
        motions=tuple(motions), stroke=float(stroke), pressure_range=full_range)


def residuals(record, replay, stroke):
    """The Table 1 RMS errors sample by sample: ``[x, p_c,alpha, p_c,beta]`` errors [%].

    Returns
    -------
    ndarray, shape (3, N)
        ``100 (x^_k - x_k) / s``, ``100 (p^_z,k - p_z,k) / (p_max - p_min)``; the RMS of
        each row is ``x~_rms``, ``p~_c,alpha,rms``, ``p~_c,beta,rms``.
    """
    full_range = pressure_range(record)
    return np.vstack([
        100.0 * (replay.position - record.position) / stroke,
        100.0 * (replay.chamber_pressure_alpha - record.chamber_pressure_alpha) / full_range,
        100.0 * (replay.chamber_pressure_beta - record.chamber_pressure_beta) / full_range])


def pressure_range(record):
    """p_max - p_min of the measured chamber pressures, both chambers [Pa] (Table 1's full
    range of pressure variation)."""
    both = np.concatenate([record.chamber_pressure_alpha, record.chamber_pressure_beta])
    return float(np.max(both) - np.min(both))


def cycle_air_masses(record, replay):
    """Air mass per complete cycle: the record's own (its flow column) and the replay's.

    Cycles run from one forward switch (rising valve command) to the next.

    Returns
    -------
    tuple of ndarray
        ``(start times [s], measured [kg], simulated [kg])``; the measured masses are NaN
        without a flow column; empty arrays with fewer than two forward switches.
    """
    starts = rising_edges(record.time, record.command)
    if starts.size < 2:
        return np.empty(0), np.empty(0), np.empty(0)
    simulated = cycle_masses(replay.time, replay.supply_mass, starts)
    if record.mass_flow is None:
        measured = np.full(simulated.size, math.nan)
    else:
        measured = cycle_masses(record.time, cumulative_mass(record.time, record.mass_flow),
                                starts)
    return starts[:-1], measured, simulated


@dataclass(frozen=True)
class SensorModel:
    """The transducers of the paper's rig (Section 2.3) and the recording's defects.

    Attributes
    ----------
    position_resolution : float
        Quantisation of x [m] (FESTO MLO-POT-300: 0.01 mm).
    pressure_full_scale : float
        Range of the gauge pressure transducers [Pa] (FESTO SDE-10: 0-10 bar).
    pressure_noise : float
        Standard deviation of the Gaussian pressure noise, fraction of full scale [-].
    flow_noise : float
        Standard deviation of the flow noise, fraction of the peak flow [-].
    sample_period : float
        [s].
    time_origin : float
        Clock of the recorder at the simulation's t = 0 [s] (the record's times are shifted).
    command_phase : float
        Switch times sit this fraction of a sample period after a sample [-] (the valve
        is commanded between samples).
    dropped_samples : int
        Samples removed at random (not the first or last) [-].
    """

    position_resolution: float = 1e-5
    pressure_full_scale: float = 10e5
    pressure_noise: float = 1e-3
    flow_noise: float = 5e-3
    sample_period: float = 1e-3
    time_origin: float = 0.0137
    command_phase: float = 0.4
    dropped_samples: int = 5

    def describe(self):
        """One line for a record header."""
        return (f"sensors: position quantised to {self.position_resolution * 1e3:g} mm; "
                f"pressures gauge 0-{self.pressure_full_scale / 1e5:g} bar with Gaussian noise "
                f"sd {self.pressure_noise:.1%} of full scale; flow noise sd "
                f"{self.flow_noise:.1%} of peak; sampled every {self.sample_period:g} s, "
                f"clock origin shifted by {self.time_origin:g} s, valve switches "
                f"{self.command_phase:g} sample after a sample, {self.dropped_samples} "
                f"samples dropped at random")


def synthetic_unit_record(unit, ambient=None, *, switch_times, duration, supply_pressure,
                          sensor=SensorModel(), seed=0, supply_temperature=None,
                          relative_tolerance=1e-6):
    """A unit record made by the model through the rig's sensors (``SensorModel``).

    Parameters
    ----------
    unit : ActuationUnit
        The "true" parameters (orifice conductances resolved, heat exchange as wanted).
    ambient : Ambient, optional
    switch_times : sequence of float
        Valve switches after the simulation's t = 0 [s], alternating forward (first) and
        backward; each is moved to ``command_phase`` of a sample period after a sample.
    duration : float
        Record length [s].
    supply_pressure : callable
        ``p_s(t) [Pa abs]`` at the valve inlet, held over sub-blocks of a quarter sample.
    sensor : SensorModel
    seed : int
        Seed of the noise and of the dropped samples.
    supply_temperature : float, optional
        T_s [K].
    relative_tolerance : float
        Integrator tolerance of the "truth" [-].

    Returns
    -------
    dict
        Keyword arguments of :func:`~pneumo_twin.models.unit_record.write_unit_record`
        (absolute pressures [Pa], x [m], flow [kg/s]) plus ``"truth"``: the noise-free
        traces on the full grid.
    """
    ambient = ambient if ambient is not None else Ambient()
    supply_temperature = ambient.temperature if supply_temperature is None else supply_temperature
    dt = sensor.sample_period
    switches = np.array([(math.floor(s / dt) + sensor.command_phase) * dt
                         for s in switch_times])
    commands = np.array([1.0 if i % 2 == 0 else 0.0 for i in range(switches.size)])
    controller = ScheduledValveCommand(0.0, switches, commands)
    model = ActuationUnitModel(unit, ambient, supply_pressure=float(supply_pressure(0.0)),
                               supply_temperature=supply_temperature, valve_command=0.0,
                               relative_tolerance=relative_tolerance)
    n = int(round(duration / dt)) + 1
    substeps = 4
    rows = [model.state]
    masses = [0.0]
    for k in range(n - 1):
        for j in range(substeps):
            middle = (k + (j + 0.5) / substeps) * dt
            block = model.advance(dt / substeps, controller, float(supply_pressure(middle)),
                                  supply_temperature)
        rows.append(block.state)
        masses.append(block.totals_end.supply_mass)
    states = np.array(rows)
    t = np.arange(n) * dt
    truth = {"time": t, "valve_command": np.array([controller.command(v) for v in t]),
             "position": states[:, 4], "chamber_pressure_alpha": states[:, 1],
             "chamber_pressure_beta": states[:, 7],
             "supply_pressure": np.array([supply_pressure(v) for v in t]),
             "supply_mass": np.array(masses)}
    flow = np.gradient(truth["supply_mass"], t)
    rng = np.random.default_rng(seed)
    sd = sensor.pressure_noise * sensor.pressure_full_scale
    measured = {
        "time": t + sensor.time_origin,
        "valve_command": truth["valve_command"],
        "position": np.round(truth["position"] / sensor.position_resolution)
        * sensor.position_resolution,
        "chamber_pressure_alpha": truth["chamber_pressure_alpha"] + rng.normal(0.0, sd, n),
        "chamber_pressure_beta": truth["chamber_pressure_beta"] + rng.normal(0.0, sd, n),
        "supply_pressure": truth["supply_pressure"] + rng.normal(0.0, sd, n),
        "mass_flow": flow + rng.normal(0.0, sensor.flow_noise * float(np.max(np.abs(flow))), n),
    }
    keep = np.ones(n, dtype=bool)
    if sensor.dropped_samples:
        keep[rng.choice(np.arange(1, n - 1), size=sensor.dropped_samples, replace=False)] = False
    measured = {key: value[keep] for key, value in measured.items()}
    measured["truth"] = truth
    return measured
