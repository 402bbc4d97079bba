"""Work cycles of one actuation unit cut from its event stream.

A cycle runs from a forward valve switch to the next; the forward, dwell, backward and stop
durations come from the model's events (``ActuationUnitModel.advance``). The offline machine
co-simulation and the live twin cut cycles with the same ``CycleTracker``, so they count alike.

Offers: CycleRecord, CycleTracker, CycleAirMass.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.energy import ACCOUNTINGS

if TYPE_CHECKING:
    from pneumo_twin.models.actuation_unit import AirTotals, Event

__all__ = ["CycleRecord", "CycleTracker", "CycleAirMass"]


class CycleAirMass:
    """The period and the air mass m_c of a work-cycle record (a dataclass with the fields
    ``start_time``, ``end_time`` [s], ``supply_port_mass`` and ``chamber_beta_discharge_mass``
    [kg]); shared by the records of the unit model and of the pipe-line unit model."""

    __slots__ = ()

    @property
    def period(self) -> float:
        """Cycle duration [s]."""
        return self.end_time - self.start_time

    def air_mass(self, accounting: str = "supply_port") -> float:
        """m_c per the plant's accounting [kg] (``energy.ACCOUNTINGS``): ``supply_port`` (the
        valve inlet, both sides) or ``chamber_beta_discharge`` (the paper's tables)."""
        if accounting == "supply_port":
            return self.supply_port_mass
        if accounting == "chamber_beta_discharge":
            return self.chamber_beta_discharge_mass
        raise DomainError("accounting", accounting, "one of " + ", ".join(ACCOUNTINGS))


@dataclass(frozen=True)
class CycleRecord(CycleAirMass):
    """One completed work cycle of one actuation unit.

    Masses [kg], times [s] (``start_time``/``end_time`` in model time), velocity [m/s],
    pressure absolute [Pa]. NaN where the cycle lacks the phase (for instance no front contact
    when the valve was switched back before the piston reached the end-stop).
    """

    unit: str
    cycle_index: int
    start_time: float
    end_time: float
    supply_port_mass: float
    chamber_alpha_discharge_mass: float
    chamber_beta_discharge_mass: float
    exhausted_mass: float
    forward_motion_time: float
    dwell_time: float
    backward_motion_time: float
    stop_time: float
    max_forward_velocity: float
    residual_beta_pressure: float



class CycleTracker:
    """Cut the event stream of one actuation unit into work cycles.

    Parameters
    ----------
    unit_name : str
        The unit (copied into the records).

    Notes
    -----
    A cycle starts at a forward valve switch (u > 0) and ends at the next one, or at
    :meth:`close` (a controller that stops after its last cycle). Inside it: the first front
    contact gives the forward motion time, the first backward switch the end of the dwell, the
    first rear contact after it the end of the backward motion (contacts after a rebound do not
    count). ``feed`` takes ``Event`` objects of ``ActuationUnitModel.advance`` in time order.
    """

    def __init__(self, unit_name: str):
        self.unit_name = unit_name
        self.cycle_index = 0
        self._start = None
        self._front = self._backward = self._rear = None

    @property
    def open(self) -> bool:
        """True while a cycle has started and not ended."""
        return self._start is not None

    @property
    def start_time(self) -> float:
        """Model time of the open cycle's forward switch [s], NaN if none."""
        return self._start[0] if self._start is not None else math.nan

    def feed(self, events: Iterable[Event]) -> list[CycleRecord]:
        """Consume events; return the ``CycleRecord`` s they complete (a list)."""
        done = []
        for event in events:
            if event.kind == "valve_switch" and event.valve_command > 0.0:
                if self._start is not None:
                    done.append(self._finish(event.time, event.totals))
                self._start = (event.time, event.totals)
                self._front = self._backward = self._rear = None
            elif self._start is None:
                continue
            elif event.kind == "front_contact":
                if self._front is None and self._backward is None:
                    self._front = event
            elif event.kind == "valve_switch":
                if self._backward is None:
                    self._backward = event
            elif event.kind == "rear_contact":
                if self._backward is not None and self._rear is None:
                    self._rear = event
        return done

    def close(self, time: float, totals: AirTotals) -> CycleRecord | None:
        """End the open cycle at ``time`` [s] with cumulative ``totals``; the record or None."""
        if self._start is None:
            return None
        record = self._finish(time, totals)
        self._start = None
        self._front = self._backward = self._rear = None
        return record

    def _finish(self, time, totals):
        start_time, start_totals = self._start
        change = totals.since(start_totals)
        front, backward, rear = self._front, self._backward, self._rear
        nan = math.nan
        forward_time = front.time - start_time if front else nan
        dwell = backward.time - front.time if (front and backward) else nan
        backward_time = rear.time - backward.time if (backward and rear) else nan
        stop = time - rear.time if rear else nan
        if front is not None:
            v_p = front.velocity_range[1]
        elif backward is not None:
            v_p = backward.velocity_range[1]
        else:
            v_p = nan
        # Each chamber discharges while its side is at the exhaust: beta from the forward to
        # the backward switch, alpha from the backward switch to the end of the cycle.
        if backward is not None:
            beta_discharge = backward.totals.since(start_totals).chamber_outflow_mass_beta
            alpha_discharge = totals.since(backward.totals).chamber_outflow_mass_alpha
        else:
            beta_discharge = change.chamber_outflow_mass_beta
            alpha_discharge = nan
        self.cycle_index += 1
        return CycleRecord(
            unit=self.unit_name, cycle_index=self.cycle_index, start_time=float(start_time),
            end_time=float(time), supply_port_mass=change.supply_mass,
            chamber_alpha_discharge_mass=float(alpha_discharge),
            chamber_beta_discharge_mass=float(beta_discharge),
            exhausted_mass=change.exhausted_mass, forward_motion_time=float(forward_time),
            dwell_time=float(dwell), backward_motion_time=float(backward_time),
            stop_time=float(stop), max_forward_velocity=float(v_p),
            residual_beta_pressure=float(backward.state[7]) if backward else nan)
