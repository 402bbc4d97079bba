"""Energy figures of one work cycle: E_c (Eq. 31), E_ss, E_r, tau_pbeta (Eq. 33) and t_r.

Offers: EnergyReference, energy_reference, cycle_energy_figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneumo_twin.models.cycle_records import CycleRecord
from pneumo_twin.models.parameters import ActuationUnit, Machine, Plant
from pneumo_twin.physics.energy import steady_state_air_mass, time_ratio, unit_time_ratio

__all__ = ["EnergyReference", "energy_reference", "cycle_energy_figures"]


@dataclass(frozen=True)
class EnergyReference:
    """What the energy figures of one unit's cycles need.

    Attributes
    ----------
    specific_energy : float
        e_m = P_spec / rho_1 at the compressor's delivery pressure [J/kg].
    accounting : str
        ``supply_port`` or ``chamber_beta_discharge``.
    steady_state_mass : float
        m_ss of the traditional estimate at the nominal p_s, same accounting [kg].
    tau_pbeta : float
        Reference discharge time constant of chamber beta at the front end-stop (Eq. 33) [s].
    dwell_time : float
        Configured t_d [s], for t_r when a cycle has no measured dwell.
    """

    specific_energy: float
    accounting: str
    steady_state_mass: float
    tau_pbeta: float
    dwell_time: float

    @property
    def steady_state_energy(self) -> float:
        """E_ss = e_m m_ss [J]."""
        return self.specific_energy * self.steady_state_mass


def energy_reference(plant: Plant, machine: Machine, unit: ActuationUnit,
                     specific_energy: float) -> EnergyReference:
    """The ``EnergyReference`` of a resolved unit (orifice conductances set).

    Parameters
    ----------
    plant : Plant
        Ambient and accounting.
    machine : Machine
        Nominal supply pressure p_s (``machine.supply_pressure``), absolute [Pa].
    unit : ActuationUnit
        With both orifice conductances (:func:`resolve_machine_units`).
    specific_energy : float
        e_m at the compressor's delivery pressure [J/kg].
    """
    ambient = plant.ambient
    mass = steady_state_air_mass(unit, machine.supply_pressure, ambient.pressure,
                                 ambient.temperature, plant.accounting)
    tau, _ = unit_time_ratio(unit, ambient.temperature)
    return EnergyReference(float(specific_energy), plant.accounting, float(mass), float(tau),
                           float(unit.work_cycle.dwell_time))


def cycle_energy_figures(record: CycleRecord, reference: EnergyReference) -> dict:
    """Energy figures of one cycle (Eq. 31, E_r, Eq. 33).

    Parameters
    ----------
    record : CycleRecord
    reference : EnergyReference

    Returns
    -------
    dict
        ``air_mass`` [kg], ``energy`` E_c [J], ``steady_state_energy`` E_ss [J],
        ``energy_ratio`` E_r [-], ``tau_pbeta`` [s], ``time_ratio`` t_r [-] (measured dwell,
        the configured one when the cycle has none).
    """
    mass = record.air_mass(reference.accounting)
    energy = reference.specific_energy * mass
    e_ss = reference.steady_state_energy
    dwell = record.dwell_time if math.isfinite(record.dwell_time) else reference.dwell_time
    return {
        "air_mass": mass, "energy": energy, "steady_state_energy": e_ss,
        "energy_ratio": energy / e_ss if e_ss > 0 else math.nan,
        "tau_pbeta": reference.tau_pbeta,
        "time_ratio": time_ratio(max(dwell, 0.0), reference.tau_pbeta),
    }
